//! The rig contract: a hand (the paper's Barrett BH8 by default) on a 4-DoF
//! positioning table, driven through the exploration protocol of the paper
//! (METHOD.md §1).
//!
//! This crate has no I/O. A [`Rig`] executes motion primitives and returns the
//! joint-state samples it produced, stamped by the rig's own clock, so the same
//! protocol code drives a simulator, a recorded data set or real hardware.
//!
//! ```
//! use feel_rig::{Protocol, perform_contact, Rig};
//! # fn demo(rig: &mut dyn Rig) -> Result<(), feel_rig::RigError> {
//! let protocol = Protocol::default();
//! let contact = perform_contact(rig, &protocol, 3)?;
//! assert_eq!(contact.hold_samples().len(), protocol.samples_per_contact);
//! # Ok(()) }
//! ```

mod error;
mod hand;
mod protocol;
mod types;

pub mod bh8;
pub mod contract;
pub mod gripper;
pub mod tree;

pub use error::RigError;
pub use hand::{CustomHand, Hand, HandColumn};
pub use protocol::{ContactRun, Protocol, perform_contact};
pub use types::{
    Bh8State, FINGERS, FingerStop, HandState, OBJECT_NAMES, RigDescription, RigSample, TableState,
    object_index,
};

/// A hand on a positioning table.
///
/// Every primitive returns the samples the rig produced while executing it, at
/// the rig's sampling rate, in stamp order. Stamps come from the rig's clock
/// and increase strictly across calls.
pub trait Rig {
    /// What this rig is, and the parameters that make its output what it is.
    fn description(&self) -> RigDescription;

    /// Joint-state sampling rate.
    fn rate_hz(&self) -> u32;

    /// The hand: the order of the samples' joint readings and the channels
    /// of the contacts' matrices.
    fn hand(&self) -> Hand {
        Hand::Bh8
    }

    /// With the fingers open, move the table so the wrist is at `yaw_rad`, then
    /// bring the hand from home down to the target position above the object.
    fn approach(&mut self, yaw_rad: f64) -> Result<Vec<RigSample>, RigError>;

    /// Close every finger until its strain exceeds the force threshold, or it
    /// reaches its travel limit. Returns why each finger stopped, one per
    /// finger of the hand ([`Hand::closing_joints`]).
    fn close_fingers(&mut self) -> Result<(Vec<RigSample>, Vec<FingerStop>), RigError>;

    /// Hold still on the object for exactly `samples` samples.
    fn hold(&mut self, samples: usize) -> Result<Vec<RigSample>, RigError>;

    /// Open the fingers and return the hand to its home position.
    fn release(&mut self) -> Result<Vec<RigSample>, RigError>;

    /// The object on the base and where it sits, if the rig knows (a
    /// simulator does; a real rig does not), for the recording's robot
    /// description.
    fn scene_object(&self) -> Option<tree::SceneObject> {
        None
    }

    /// What the rig has received and left out since the last call (a state
    /// that does not decode, or holds a value that is not a finite number),
    /// one line per kind with its count, for the user. Empty for a simulator.
    fn take_skipped(&mut self) -> Vec<String> {
        Vec::new()
    }
}
