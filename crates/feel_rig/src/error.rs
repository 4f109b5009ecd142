use thiserror::Error;

/// What can go wrong while driving a rig.
#[derive(Debug, Error)]
pub enum RigError {
    /// The requested object is not one the rig knows.
    #[error("unknown object '{name}': expected one of {expected}")]
    UnknownObject {
        /// The name asked for.
        name: String,
        /// The names the rig knows, comma-separated.
        expected: String,
    },
    /// A command was refused because of its arguments.
    #[error("invalid command: {0}")]
    InvalidCommand(String),
    /// The rig itself failed (hardware fault, geometry failure).
    #[error("rig fault: {0}")]
    Fault(String),
}
