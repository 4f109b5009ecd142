//! `feel rig serve`: the simulator as a ROS 2 node with the topics and
//! commands of a real rig (the rig file's), so the ROS 2 path can be tried,
//! and ROS 2 tools pointed at it, without hardware.
//!
//! By default the simulator steps once per hand command it receives (lock
//! step): a session recorded against it is as fast as the network allows
//! and the same on every run. With `realtime` it steps at its rate whatever
//! arrives, as hardware does, applying the latest commands.

use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use feel_log::{JointState, StringMessage, encode, joint_states, tf_message};
use feel_rig::tree::SceneObject;
use feel_rig::{FINGERS, Hand, Rig, RigError, RigSample};
use feel_sim::{DriveCommand, GripperCommand, GripperRig, SimRig};

use crate::Ros2Error;
use crate::bus::{Bus, Outlet};
use crate::config::RigConfig;
use crate::middleware::Middleware;
use crate::msgs::decode_command;
use crate::node::{FLOAT64_MULTI_ARRAY, JOINT_STATE, RosType, STRING, TF_MESSAGE};

/// How the served simulator keeps time.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Pace {
    /// One step per hand command.
    LockStep,
    /// At the simulator's rate times `speed`, whatever arrives.
    Realtime {
        /// Rig seconds per wall second.
        speed: f64,
    },
}

/// What serving did.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ServeSummary {
    /// Samples published.
    pub samples: u64,
    /// Commands received and applied.
    pub commands: u64,
}

/// The commands a served rig steps under: each finger's (in the rig file's
/// `hand.fingers` order), the spread, and the table's yaw and height.
#[derive(Debug, Clone, PartialEq)]
pub struct Command {
    /// Each finger's position command.
    pub fingers: Vec<f64>,
    /// The spread joints' command, rad.
    pub spread_rad: f64,
    /// Wrist yaw, rad.
    pub table_yaw_rad: f64,
    /// Palm height above the base, m.
    pub table_z_m: f64,
}

/// A simulated rig that steps under joint position commands, as a driver
/// with position controllers does.
pub trait Served {
    /// The hand it carries.
    fn hand(&self) -> Hand;
    /// Joint-state rate, Hz.
    fn rate_hz(&self) -> u32;
    /// Palm height at home, m.
    fn home_z_m(&self) -> f64;
    /// The object on the base, for the robot description.
    fn scene_object(&self) -> Option<SceneObject>;
    /// One sample period under `command`.
    fn drive(&mut self, command: &Command) -> Result<RigSample, RigError>;
}

impl Served for SimRig {
    fn hand(&self) -> Hand {
        Hand::Bh8
    }
    fn rate_hz(&self) -> u32 {
        Rig::rate_hz(self)
    }
    fn home_z_m(&self) -> f64 {
        self.heights_m().0
    }
    fn scene_object(&self) -> Option<SceneObject> {
        Rig::scene_object(self)
    }
    fn drive(&mut self, command: &Command) -> Result<RigSample, RigError> {
        let finger = |f: usize| command.fingers.get(f).copied().unwrap_or(0.0);
        SimRig::drive(
            self,
            &DriveCommand {
                fingers_rad: std::array::from_fn::<f64, FINGERS, _>(finger),
                spread_rad: command.spread_rad,
                table_yaw_rad: command.table_yaw_rad,
                table_z_m: command.table_z_m,
            },
        )
    }
}

impl Served for GripperRig {
    fn hand(&self) -> Hand {
        Hand::Gripper
    }
    fn rate_hz(&self) -> u32 {
        Rig::rate_hz(self)
    }
    fn home_z_m(&self) -> f64 {
        self.heights_m().0
    }
    fn scene_object(&self) -> Option<SceneObject> {
        Rig::scene_object(self)
    }
    /// The first finger's command is both jaws' (they share one drive).
    fn drive(&mut self, command: &Command) -> Result<RigSample, RigError> {
        GripperRig::drive(
            self,
            &GripperCommand {
                half_opening_m: command.fingers.first().copied().unwrap_or(feel_rig::gripper::JAW_MAX_M),
                table_yaw_rad: command.table_yaw_rad,
                table_z_m: command.table_z_m,
            },
        )
    }
}

/// Publishes a sample's joint states: the BH8's under the rig file's joint
/// names, another hand's under its own.
fn publish(
    hand_pub: &dyn Outlet,
    table_pub: &dyn Outlet,
    names: &([String; 8], [String; 4]),
    served: &Hand,
    sample: &RigSample,
) -> Result<(), Ros2Error> {
    let (mut hand, mut table) = joint_states(sample, served);
    if *served == Hand::Bh8 {
        hand.name = names.0.to_vec();
    }
    table.name = names.1.to_vec();
    let encode =
        |m: &JointState| encode(m).map_err(|e| Ros2Error::Zenoh(format!("encoding a joint state: {e}")));
    // The table first: a commander pairing each hand state with the latest
    // table state sees the same instant.
    table_pub.put(encode(&table)?)?;
    hand_pub.put(encode(&hand)?)
}

/// What robot_state_publisher offers beside a robot's joint states, for the
/// served hand (when feel knows its kinematic tree): `/robot_description`
/// and `/tf_static` latched, `/tf` with each joint state. A topic whose type
/// the middleware cannot publish (over rcl, a ROS 2 environment without
/// `tf2_msgs`) is left out, and said.
struct Robot {
    description: Option<(Box<dyn Outlet>, Vec<u8>)>,
    tf_static: Option<(Box<dyn Outlet>, Vec<u8>)>,
    tf: Option<Box<dyn Outlet>>,
    /// Whether the latched messages went out.
    latched: bool,
}

impl Robot {
    fn open(node: &mut dyn Bus, rig: &impl Served, log: &mut dyn FnMut(&str)) -> Robot {
        let hand = rig.hand();
        let object = rig.scene_object();
        let mut robot = Robot { description: None, tf_static: None, tf: None, latched: false };
        let Some(urdf) = hand.urdf(object.as_ref()) else { return robot };
        let mut open = |topic: &str, ty: &RosType, latched: bool| {
            let made = if latched { node.latched_publisher(topic, ty) } else { node.publisher(topic, ty) };
            made.map_err(|e| log(&format!("{topic} not served: {e}"))).ok()
        };
        let description = encode(&StringMessage { data: urdf });
        let fixed = encode(&tf_message(0, &hand.fixed_transforms(object.as_ref())));
        match (description, fixed) {
            (Ok(description), Ok(fixed)) => {
                robot.description = open("/robot_description", &STRING, true).map(|p| (p, description));
                robot.tf_static = open("/tf_static", &TF_MESSAGE, true).map(|p| (p, fixed));
                robot.tf = open("/tf", &TF_MESSAGE, false);
            }
            (Err(e), _) | (_, Err(e)) => log(&format!("the robot description is not served: {e}")),
        }
        robot
    }

    /// The latched messages once, then `/tf` for `sample`.
    fn publish(
        &mut self,
        hand: &Hand,
        sample: &RigSample,
        log: &mut dyn FnMut(&str),
    ) -> Result<(), Ros2Error> {
        if !self.latched {
            self.latched = true;
            for (publisher, message) in self.description.iter().chain(&self.tf_static) {
                publisher.put(message.clone())?;
            }
        }
        if let Some(tf) = &self.tf {
            match encode(&tf_message(sample.stamp_nanos, &hand.moving_transforms(sample))) {
                Ok(bytes) => tf.put(bytes)?,
                Err(e) => log(&format!("/tf: encoding: {e}")),
            }
        }
        Ok(())
    }
}

/// A command with a value that is not a number is malformed like any other:
/// skipped (and said), never applied.
fn all_finite(values: &[f64]) -> Result<(), String> {
    match values.iter().position(|v| !v.is_finite()) {
        Some(i) => Err(format!("value {i} of the command is {}, not a number", values[i])),
        None => Ok(()),
    }
}

/// Applies a hand command (the rig file's command joints) to `command`.
fn apply_hand(config: &RigConfig, values: &[f64], command: &mut Command) -> Result<(), String> {
    all_finite(values)?;
    let joints = &config.hand.command_joints;
    if values.len() != joints.len() {
        return Err(format!(
            "a hand command of {} values for the {} command joints",
            values.len(),
            joints.len()
        ));
    }
    for (joint, &value) in joints.iter().zip(values) {
        match config.hand.fingers.iter().position(|f| f == joint) {
            Some(f) if f < command.fingers.len() => command.fingers[f] = value,
            _ => command.spread_rad = value,
        }
    }
    Ok(())
}

fn apply_table(values: &[f64], command: &mut Command) -> Result<(), String> {
    all_finite(values)?;
    match values {
        [_, _, z, yaw] => {
            command.table_z_m = *z;
            command.table_yaw_rad = *yaw;
            Ok(())
        }
        _ => Err(format!("a table command of {} values, expected x, y, z, yaw", values.len())),
    }
}

/// Serves `rig` over `middleware` until `stop` is set (or `max_samples`
/// have been published).
pub fn serve(
    mut rig: impl Served,
    config: &RigConfig,
    middleware: &Middleware,
    pace: Pace,
    max_samples: Option<u64>,
    stop: &AtomicBool,
    log: &mut dyn FnMut(&str),
) -> Result<ServeSummary, Ros2Error> {
    let mut node = middleware.open("feel_rig_serve")?;
    let hand_pub = node.publisher(&config.hand.state_topic, &JOINT_STATE)?;
    let table_pub = node.publisher(&config.table.state_topic, &JOINT_STATE)?;
    let hand_sub = node.subscriber(&config.hand.command_topic, &FLOAT64_MULTI_ARRAY)?;
    let table_sub = node.subscriber(&config.table.command_topic, &FLOAT64_MULTI_ARRAY)?;
    let mut robot = Robot::open(node.as_mut(), &rig, log);
    let names = config.state_names();
    let served = rig.hand();
    let mut command = Command {
        fingers: vec![config.hand.open_position; config.hand.fingers.len()],
        spread_rad: config.hand.spread_rad,
        table_yaw_rad: 0.0,
        table_z_m: rig.home_z_m(),
    };
    let mut summary = ServeSummary { samples: 0, commands: 0 };
    let period = Duration::from_secs_f64(1.0 / f64::from(rig.rate_hz()));
    let mut started = Instant::now();
    let done = |summary: &ServeSummary| {
        stop.load(Ordering::Relaxed) || max_samples.is_some_and(|m| summary.samples >= m)
    };
    while !done(&summary) {
        // Table commands are applied as they come; the hand's command is the step.
        let drain_table = |command: &mut Command, log: &mut dyn FnMut(&str)| -> Result<(), Ros2Error> {
            while let Some(bytes) = table_sub.try_recv()? {
                match decode_command(&bytes).map_err(|e| e.to_string()).and_then(|v| apply_table(&v, command))
                {
                    Ok(()) => {}
                    Err(e) => log(&format!("{}: ignored: {e}", config.table.command_topic)),
                }
            }
            Ok(())
        };
        let step = match pace {
            Pace::LockStep => match hand_sub.recv_timeout(Duration::from_millis(50))? {
                Some(bytes) => {
                    drain_table(&mut command, log)?;
                    match decode_command(&bytes)
                        .map_err(|e| e.to_string())
                        .and_then(|v| apply_hand(config, &v, &mut command))
                    {
                        Ok(()) => {
                            summary.commands += 1;
                            true
                        }
                        Err(e) => {
                            log(&format!("{}: ignored: {e}", config.hand.command_topic));
                            false
                        }
                    }
                }
                None => false,
            },
            Pace::Realtime { speed } => {
                let due = started + period.mul_f64(summary.samples as f64 / speed);
                if let Some(wait) = due.checked_duration_since(Instant::now()) {
                    std::thread::sleep(wait);
                }
                drain_table(&mut command, log)?;
                while let Some(bytes) = hand_sub.try_recv()? {
                    match decode_command(&bytes)
                        .map_err(|e| e.to_string())
                        .and_then(|v| apply_hand(config, &v, &mut command))
                    {
                        Ok(()) => summary.commands += 1,
                        Err(e) => log(&format!("{}: ignored: {e}", config.hand.command_topic)),
                    }
                }
                true
            }
        };
        if !step {
            continue;
        }
        if summary.samples == 0 {
            // The commander's subscriptions must be known before its first state goes out.
            hand_pub.wait_for_subscriber(Duration::from_secs(5))?;
            table_pub.wait_for_subscriber(Duration::from_secs(5))?;
            // Real time starts with the first state, not before the wait.
            started = Instant::now();
        }
        let sample = rig.drive(&command)?;
        publish(hand_pub.as_ref(), table_pub.as_ref(), &names, &served, &sample)?;
        robot.publish(&served, &sample, log)?;
        summary.samples += 1;
    }
    Ok(summary)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn commands_that_are_not_numbers_are_refused_and_change_nothing() {
        let config = RigConfig::default();
        let mut command =
            Command { fingers: vec![0.1; FINGERS], spread_rad: 1.0, table_yaw_rad: 0.2, table_z_m: 0.18 };
        let before = command.clone();
        let n = config.hand.command_joints.len();
        for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
            let mut values = vec![0.5; n];
            values[1] = bad;
            let err = apply_hand(&config, &values, &mut command).unwrap_err();
            assert!(err.contains("value 1") && err.contains("not a number"), "{err}");
            assert!(apply_table(&[0.0, 0.0, bad, 0.0], &mut command).unwrap_err().contains("value 2"));
            assert_eq!(command, before);
        }
        apply_hand(&config, &vec![0.5; n], &mut command).unwrap();
        assert_ne!(command, before);
    }
}
