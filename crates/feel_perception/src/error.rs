use thiserror::Error;

/// What can go wrong building or applying a measurement model.
#[derive(Debug, Error, PartialEq)]
pub enum PerceptionError {
    /// The options cannot make a model.
    #[error("invalid model options: {0}")]
    InvalidOptions(String),
    /// There is nothing (or not enough) to train on.
    #[error("training data: {0}")]
    Training(String),
    /// A contact does not fit the model.
    #[error("contact does not fit the model: {0}")]
    Contact(String),
}
