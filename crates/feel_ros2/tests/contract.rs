//! The ROS 2 rig keeps the rig contract, driving the served simulator over
//! Zenoh on loopback.
#![allow(clippy::unwrap_used)] // test: a failure here is a test failure

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

use feel_ros2::config::RigConfig;
use feel_ros2::node::ZenohOptions;
use feel_ros2::rig::Ros2Rig;
use feel_ros2::serve::{Pace, serve};
use feel_sim::{SimOptions, SimRig};

fn free_port() -> u16 {
    std::net::TcpListener::bind("127.0.0.1:0").unwrap().local_addr().unwrap().port()
}

#[test]
fn ros2_rig_keeps_the_contract_against_the_served_simulator() {
    let endpoint = format!("tcp/127.0.0.1:{}", free_port());
    let stop = Arc::new(AtomicBool::new(false));
    let server = {
        let (stop, endpoint) = (stop.clone(), endpoint.clone());
        std::thread::spawn(move || {
            let rig = SimRig::new("triangle", 4, 1, SimOptions::default()).unwrap();
            let zenoh = ZenohOptions { connect: vec![], listen: vec![endpoint], ..ZenohOptions::default() };
            serve(rig, &RigConfig::default(), &zenoh, Pace::LockStep, None, &stop, &mut |_| {}).unwrap()
        })
    };
    let zenoh = ZenohOptions { connect: vec![endpoint], ..ZenohOptions::default() };
    let mut rig = Ros2Rig::connect(RigConfig::default(), zenoh).unwrap();
    let checked = feel_rig::contract::check_rig(&mut rig, &[0, 1, 29, 7, 7]);
    stop.store(true, Ordering::Relaxed);
    let served = server.join().unwrap();
    checked.unwrap();
    assert!(served.samples > 5 * 50, "{served:?}");
    assert_eq!(served.samples, served.commands);
}
