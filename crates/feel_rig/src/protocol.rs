use std::ops::Range;

use feel_perception::Matrix;

use crate::{FINGERS, FingerStop, Rig, RigError, RigSample};

/// The exploration protocol (METHOD.md §1): locations around the object, samples per
/// contact and the sampling rate.
#[derive(Debug, Clone, PartialEq)]
pub struct Protocol {
    /// Number of locations (sensorimotor states) in a session.
    pub locations: usize,
    /// Wrist yaw step between consecutive locations, degrees.
    pub location_step_deg: f64,
    /// Samples recorded in each hold window.
    pub samples_per_contact: usize,
}

impl Default for Protocol {
    fn default() -> Self {
        Protocol { locations: 30, location_step_deg: 12.0, samples_per_contact: 50 }
    }
}

impl Protocol {
    /// Commanded wrist yaw of a location, rad.
    pub fn yaw_rad(&self, location: usize) -> f64 {
        (location as f64 * self.location_step_deg).to_radians()
    }
}

/// Everything one contact produced: the samples from leaving home to being back
/// home, which of them form the hold window, and why each finger stopped.
#[derive(Debug, Clone)]
pub struct ContactRun {
    /// Location index the contact was made at.
    pub location: usize,
    /// Commanded wrist yaw, rad.
    pub yaw_rad: f64,
    /// All samples of the contact, in stamp order.
    pub samples: Vec<RigSample>,
    /// Indices into `samples` of the hold window.
    pub hold: Range<usize>,
    /// Why each finger stopped closing.
    pub finger_stop: [FingerStop; FINGERS],
}

impl ContactRun {
    /// The samples of the hold window.
    pub fn hold_samples(&self) -> &[RigSample] {
        &self.samples[self.hold.clone()]
    }

    /// The contact's matrix (METHOD.md §1): one row per hold sample, columns
    /// finger 1, finger 2, finger 3 (inner links), spread (finger 1's spread
    /// joint), wrist yaw. The log reader cuts the same matrix from the file.
    pub fn matrix(&self) -> Matrix {
        let mut matrix = Matrix::with_capacity(5, self.hold.len());
        for s in self.hold_samples() {
            let h = &s.hand;
            matrix.push_row(&[
                h.inner_rad[0],
                h.inner_rad[1],
                h.inner_rad[2],
                h.spread_rad[0],
                s.table.yaw_rad,
            ]);
        }
        matrix
    }
}

/// One contact (METHOD.md §1): from home, move to the target at the location's
/// yaw, close the fingers, hold while sampling, open, return home.
pub fn perform_contact(
    rig: &mut dyn Rig,
    protocol: &Protocol,
    location: usize,
) -> Result<ContactRun, RigError> {
    if location >= protocol.locations {
        return Err(RigError::InvalidCommand(format!(
            "location {location} is outside 0..{}",
            protocol.locations
        )));
    }
    let yaw_rad = protocol.yaw_rad(location);
    let mut samples = rig.approach(yaw_rad)?;
    let (closing, finger_stop) = rig.close_fingers()?;
    samples.extend(closing);
    let hold_start = samples.len();
    let held = rig.hold(protocol.samples_per_contact)?;
    if held.len() != protocol.samples_per_contact {
        return Err(RigError::Fault(format!(
            "hold returned {} samples, expected {}",
            held.len(),
            protocol.samples_per_contact
        )));
    }
    samples.extend(held);
    let hold = hold_start..samples.len();
    samples.extend(rig.release()?);
    Ok(ContactRun { location, yaw_rad, samples, hold, finger_stop })
}
