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
            serve(rig, &RigConfig::default(), &zenoh.into(), Pace::LockStep, None, &stop, &mut |_| {})
                .unwrap()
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

/// A driver that answers each hand command with the next of `stamps`
/// (joint names `names`), for fault tests.
fn fake_driver(
    endpoint: String,
    names: Vec<&'static str>,
    stamps: Vec<u64>,
    stop: Arc<AtomicBool>,
) -> std::thread::JoinHandle<()> {
    fake_driver_of(endpoint, names, stamps.into_iter().map(|s| (s, 0.0)).collect(), stop)
}

/// [`fake_driver`] whose each hand state has its first joint at the
/// stamp's value.
fn fake_driver_of(
    endpoint: String,
    names: Vec<&'static str>,
    stamps: Vec<(u64, f64)>,
    stop: Arc<AtomicBool>,
) -> std::thread::JoinHandle<()> {
    use feel_log::{Header, JointState, Time, encode};
    use feel_ros2::node::{FLOAT64_MULTI_ARRAY, JOINT_STATE, Node};
    std::thread::spawn(move || {
        let zenoh = ZenohOptions { connect: vec![], listen: vec![endpoint], ..ZenohOptions::default() };
        let mut node = Node::open(&zenoh, "fake_driver").unwrap();
        let hand = node.publisher("/hand/joint_states", &JOINT_STATE).unwrap();
        let table = node.publisher("/table/joint_states", &JOINT_STATE).unwrap();
        let commands = node.subscriber("/hand_controller/commands", &FLOAT64_MULTI_ARRAY).unwrap();
        let _table_commands = node.subscriber("/table_controller/commands", &FLOAT64_MULTI_ARRAY).unwrap();
        let mut next = stamps.into_iter();
        while !stop.load(Ordering::Relaxed) {
            if commands.recv_timeout(std::time::Duration::from_millis(20)).unwrap().is_none() {
                continue;
            }
            let Some((stamp, first)) = next.next() else { continue };
            let header = Header { stamp: Time::from_nanos(stamp), frame_id: String::new() };
            let state = |name: Vec<String>, n: usize| JointState {
                header: header.clone(),
                name,
                position: vec![0.0; n],
                velocity: vec![],
                effort: vec![0.0; n],
            };
            let table_names: Vec<String> = feel_log::TABLE_JOINTS.map(str::to_owned).to_vec();
            let mut table_state = state(table_names, 4);
            table_state.position[2] = 0.18;
            table.put(encode(&table_state).unwrap()).unwrap();
            let hand_names: Vec<String> = names.iter().map(|s| (*s).to_owned()).collect();
            let n = hand_names.len();
            let mut hand_state = state(hand_names, n);
            hand_state.position[0] = first;
            hand.put(encode(&hand_state).unwrap()).unwrap();
        }
    })
}

#[test]
fn stamps_going_backwards_are_a_fault_naming_them() {
    let endpoint = format!("tcp/127.0.0.1:{}", free_port());
    let stop = Arc::new(AtomicBool::new(false));
    let stamps = vec![0, 20_000_000, 40_000_000, 30_000_000, 60_000_000];
    let driver = fake_driver(endpoint.clone(), feel_log::HAND_JOINTS.to_vec(), stamps, stop.clone());
    let zenoh = ZenohOptions { connect: vec![endpoint], ..ZenohOptions::default() };
    let mut rig = Ros2Rig::connect(RigConfig::default(), zenoh).unwrap();
    let err = feel_rig::Rig::approach(&mut rig, 0.5).unwrap_err().to_string();
    stop.store(true, Ordering::Relaxed);
    driver.join().unwrap();
    assert!(err.contains("the stamp goes backwards (0.030000000 s after 0.040000000 s)"), "{err}");
}

#[test]
fn a_state_that_is_not_a_number_is_left_out_and_counted() {
    let endpoint = format!("tcp/127.0.0.1:{}", free_port());
    let stop = Arc::new(AtomicBool::new(false));
    let ms = 1_000_000;
    let states =
        vec![(0, 0.1), (20 * ms, f64::NAN), (40 * ms, 0.2), (60 * ms, f64::INFINITY), (80 * ms, 0.3)];
    let driver = fake_driver_of(endpoint.clone(), feel_log::HAND_JOINTS.to_vec(), states, stop.clone());
    let zenoh = ZenohOptions { connect: vec![endpoint], ..ZenohOptions::default() };
    let mut rig = Ros2Rig::connect(RigConfig::default(), zenoh).unwrap();
    let held = feel_rig::Rig::hold(&mut rig, 3);
    // Then silence, with nothing left out in the wait: the plain timeout.
    let silent = feel_rig::Rig::hold(&mut rig, 1).unwrap_err().to_string();
    stop.store(true, Ordering::Relaxed);
    driver.join().unwrap();
    let held = held.unwrap();
    let stamps: Vec<u64> = held.iter().map(|s| s.stamp_nanos).collect();
    assert_eq!(stamps, [0, 40 * ms, 80 * ms]);
    assert!(held.iter().all(|s| s.hand.position.iter().all(|v| v.is_finite())));
    let joint = feel_log::HAND_JOINTS[0];
    assert_eq!(
        feel_rig::Rig::take_skipped(&mut rig),
        [
            format!(
                "1 state left out: /hand/joint_states: the position of {joint} is NaN, not a finite number"
            ),
            format!(
                "1 state left out: /hand/joint_states: the position of {joint} is inf, not a finite number"
            ),
        ]
    );
    assert!(silent.contains("stopped publishing"), "{silent}");
    assert!(feel_rig::Rig::take_skipped(&mut rig).is_empty(), "said once");
}

#[test]
fn a_silent_driver_is_a_fault_after_the_timeout() {
    let endpoint = format!("tcp/127.0.0.1:{}", free_port());
    let stop = Arc::new(AtomicBool::new(false));
    // Two states, then silence.
    let driver =
        fake_driver(endpoint.clone(), feel_log::HAND_JOINTS.to_vec(), vec![0, 20_000_000], stop.clone());
    let mut config = RigConfig::default();
    config.timeouts.state_s = 0.3;
    let zenoh = ZenohOptions { connect: vec![endpoint], ..ZenohOptions::default() };
    let mut rig = Ros2Rig::connect(config, zenoh).unwrap();
    let err = feel_rig::Rig::approach(&mut rig, 0.5).unwrap_err().to_string();
    stop.store(true, Ordering::Relaxed);
    driver.join().unwrap();
    assert!(err.contains("no joint state on /hand/joint_states for 0.3 s"), "{err}");
}

#[test]
fn ros2_rig_drives_another_hand_the_rig_file_describes() {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../docs/rig-ros2-gripper.toml");
    let config = RigConfig::read(&path).unwrap();
    let endpoint = format!("tcp/127.0.0.1:{}", free_port());
    let stop = Arc::new(AtomicBool::new(false));
    let server = {
        let (stop, endpoint, config) = (stop.clone(), endpoint.clone(), config.clone());
        std::thread::spawn(move || {
            let rig = feel_sim::GripperRig::new(
                "box1",
                4,
                1,
                SimOptions::default(),
                feel_sim::GripperOptions::default(),
            )
            .unwrap();
            let zenoh = ZenohOptions { connect: vec![], listen: vec![endpoint], ..ZenohOptions::default() };
            serve(rig, &config, &zenoh.into(), Pace::LockStep, None, &stop, &mut |_| {}).unwrap()
        })
    };
    let zenoh = ZenohOptions { connect: vec![endpoint], ..ZenohOptions::default() };
    let mut rig = Ros2Rig::connect(config, zenoh).unwrap();
    let hand = feel_rig::Rig::hand(&rig);
    assert_eq!(hand.joints(), ["gripper_finger_joint1", "gripper_finger_joint2"]);
    assert_eq!(feel_log::Channels::of_hand(&hand).names(), ["width", "yaw"]);
    let checked = feel_rig::contract::check_rig(&mut rig, &[0, 7]);
    // A contact's matrix: the opening the jaws stopped at on box1 (60 x 80 mm), and the yaw.
    let run = feel_rig::perform_contact(&mut rig, &feel_rig::Protocol::default(), 0);
    stop.store(true, Ordering::Relaxed);
    let served = server.join().unwrap();
    checked.unwrap();
    let run = run.unwrap();
    assert_eq!(run.finger_stop, vec![feel_rig::FingerStop::ForceThreshold]);
    let matrix = run.matrix();
    assert_eq!((matrix.samples(), matrix.channels()), (50, 2));
    let width = matrix.row(0)[0];
    assert!((0.07..0.08).contains(&width), "width {width}");
    assert!(run.hold_samples()[0].hand.effort[0] > 20.0);
    assert_eq!(served.samples, served.commands);
}
