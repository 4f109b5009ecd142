//! The contract every [`Rig`] implementation must keep, as a
//! reusable check. Each implementation's tests call [`check_rig`].

use thiserror::Error;

use crate::{Protocol, Rig, RigError, perform_contact};

/// How a rig broke the contract.
#[derive(Debug, Error)]
pub enum ContractError {
    /// The rig failed to perform a contact.
    #[error(transparent)]
    Rig(#[from] RigError),
    /// A contact at `location` broke the contract.
    #[error("location {location}: {reason}")]
    Breach {
        /// The location touched.
        location: usize,
        /// What was wrong.
        reason: String,
    },
}

/// Drives `rig` through `contacts` contacts at the given locations and checks
/// the contract: stamps strictly increase at the rig's rate with no gaps
/// (each step within a quarter period of the rate: a driver's clock may
/// jitter, but no sample may be missing), the
/// hold window has exactly the protocol's sample count, the wrist is at the
/// commanded yaw during the hold, and the rig holds still while it holds.
/// Returns the first violation.
pub fn check_rig(rig: &mut dyn Rig, locations: &[usize]) -> Result<(), ContractError> {
    let protocol = Protocol::default();
    let period_nanos = 1_000_000_000 / u64::from(rig.rate_hz());
    let mut last_stamp: Option<u64> = None;
    for &location in locations {
        let run = perform_contact(rig, &protocol, location)?;
        let breach = |reason: String| ContractError::Breach { location, reason };
        for sample in &run.samples {
            if let Some(last) = last_stamp
                && sample
                    .stamp_nanos
                    .checked_sub(last)
                    .is_none_or(|step| step.abs_diff(period_nanos) > period_nanos / 4)
            {
                return Err(breach(format!(
                    "stamp {} follows {last}, expected {} (± {})",
                    sample.stamp_nanos,
                    last + period_nanos,
                    period_nanos / 4
                )));
            }
            last_stamp = Some(sample.stamp_nanos);
        }
        let hold = run.hold_samples();
        let hand = rig.hand();
        let joints = hand.joint_count();
        if let Some(bad) =
            run.samples.iter().find(|s| s.hand.position.len() != joints || s.hand.effort.len() != joints)
        {
            return Err(breach(format!(
                "a sample has {} positions and {} efforts, the {} has {joints} joints",
                bad.hand.position.len(),
                bad.hand.effort.len(),
                hand
            )));
        }
        if hold.len() != protocol.samples_per_contact {
            return Err(breach(format!("hold has {} samples", hold.len())));
        }
        let yaw_error = (hold[0].table.yaw_rad - run.yaw_rad).abs();
        if yaw_error > 5f64.to_radians() {
            return Err(breach(format!(
                "wrist at {:.4} rad during hold, commanded {:.4}",
                hold[0].table.yaw_rad, run.yaw_rad
            )));
        }
        // Holding: the table does not move, and no finger travels far (a
        // pressing finger may creep under its force controller).
        let closing = hand.closing_joints();
        for sample in hold {
            let table_moved = (sample.table.z_m - hold[0].table.z_m).abs() > 1e-3
                || (sample.table.yaw_rad - hold[0].table.yaw_rad).abs() > 0.5f64.to_radians();
            if table_moved {
                return Err(breach("the table moved during the hold".into()));
            }
            for (finger, &joint) in closing.iter().enumerate() {
                let moved = (sample.hand.position[joint] - hold[0].hand.position[joint]).abs();
                if moved > hand.hold_tolerance() {
                    return Err(breach(format!(
                        "finger {} ({}) moved {moved:.4} during the hold",
                        finger + 1,
                        hand.joints()[joint]
                    )));
                }
            }
        }
    }
    Ok(())
}
