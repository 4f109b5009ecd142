//! Watching a session as it is written: a recorder and a live exploration
//! tell a [`Watch`] each contact once it is in the file and each decision
//! once it is, so a viewer can show the session while it runs (`feel record
//! --view`, `feel explore --view`). Watching changes nothing written.

use feel_rig::ContactRun;

use crate::{Decision, SessionMeta};

/// Told what a session's writer has written, in order.
pub trait Watch {
    /// The session begins, with its metadata (as written).
    fn session(&mut self, _meta: &SessionMeta) {}
    /// A contact is in the file (its samples and hold window).
    fn contact(&mut self, _run: &ContactRun, _contact_index: u32) {}
    /// A step's decision is in the file, stamped `stamp_nanos`.
    fn decision(&mut self, _stamp_nanos: u64, _decision: &Decision) {}
    /// The session's file is complete.
    fn finished(&mut self) {}
}

/// Watches nothing.
#[derive(Debug, Clone, Copy, Default)]
pub struct NoWatch;

impl Watch for NoWatch {}
