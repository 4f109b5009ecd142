use std::path::PathBuf;

use thiserror::Error;

/// What can go wrong on the ROS 2 side.
#[derive(Debug, Error)]
pub enum Ros2Error {
    /// The Zenoh session could not be opened, or a declaration failed.
    #[error("{0}")]
    Zenoh(String),
    /// The rig file is unreadable or wrong.
    #[error("{path}: {reason}")]
    Config {
        /// The rig file.
        path: PathBuf,
        /// What is wrong.
        reason: String,
    },
    /// The simulator refused a command.
    #[error(transparent)]
    Rig(#[from] feel_rig::RigError),
}
