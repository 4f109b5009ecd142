//! A rig over ROS 2 topics, through rmw_zenoh (ROS 2's Zenoh middleware),
//! with no ROS installation: [`rig::Ros2Rig`] drives a real hand and table
//! behind ros2_control position controllers; [`serve::serve`] offers the
//! simulator as a ROS 2 node with the same topics. [`node`] is the wire
//! layout; [`config`] the rig file. `docs/ros2.md` documents the interfaces.
//!
//! ```no_run
//! use feel_ros2::{config::RigConfig, node::ZenohOptions, rig::Ros2Rig};
//! use feel_rig::{Protocol, perform_contact};
//! let mut rig = Ros2Rig::connect(RigConfig::default(), ZenohOptions::default()).unwrap();
//! let contact = perform_contact(&mut rig, &Protocol::default(), 0).unwrap();
//! assert_eq!(contact.hold_samples().len(), 50);
//! ```

pub mod bus;
pub mod config;
mod error;
pub mod middleware;
pub mod msgs;
pub mod node;
#[cfg(feature = "rcl")]
pub mod rcl;
pub mod rig;
pub mod serve;

pub use error::Ros2Error;
