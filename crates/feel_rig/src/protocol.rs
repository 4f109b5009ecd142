use std::ops::Range;

use feel_perception::Matrix;

use crate::{FINGERS, FingerStop, Hand, Rig, RigError, RigSample};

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
    /// Why each finger stopped closing, one per finger of the hand
    /// ([`Hand::closing_joints`]).
    pub finger_stop: Vec<FingerStop>,
    /// The hand that made it: the order of the samples' joint readings.
    pub hand: Hand,
}

impl ContactRun {
    /// The samples of the hold window.
    pub fn hold_samples(&self) -> &[RigSample] {
        &self.samples[self.hold.clone()]
    }

    /// The contact's matrix (METHOD.md §1): one row per hold sample, one
    /// column per channel of the hand ([`Hand::columns`]; the BH8's: finger
    /// 1, finger 2, finger 3 (inner links), spread (finger 1's spread joint),
    /// wrist yaw). The log reader cuts the same matrix from the file.
    pub fn matrix(&self) -> Matrix {
        let columns = self.hand.columns();
        let mut matrix = Matrix::with_capacity(columns.len(), self.hold.len());
        let mut row = Vec::with_capacity(columns.len());
        for s in self.hold_samples() {
            row.clear();
            row.extend(columns.iter().map(|c| {
                let read = if c.effort { &s.hand.effort } else { &s.hand.position };
                match c.joint {
                    Some(j) => read.get(j).map_or(f64::NAN, |v| v * c.scale),
                    None => s.table.yaw_rad * c.scale,
                }
            }));
            matrix.push_row(&row);
        }
        matrix
    }

    /// The stops of a contact message's three `finger_stop` slots (fingers
    /// 1–3): a hand with fewer fingers repeats its last finger's, one with
    /// more gives its first three (every finger's reading is in its joint
    /// states).
    pub fn message_stops(&self) -> [FingerStop; FINGERS] {
        let last = self.finger_stop.last().copied().unwrap_or(FingerStop::TravelLimit);
        std::array::from_fn(|i| self.finger_stop.get(i).copied().unwrap_or(last))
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
    let hand = rig.hand();
    let (closing, finger_stop) = rig.close_fingers()?;
    if finger_stop.len() != hand.closing_joints().len() {
        return Err(RigError::Fault(format!(
            "the {hand} closed {} fingers, it has {}",
            finger_stop.len(),
            hand.closing_joints().len()
        )));
    }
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
    Ok(ContactRun { location, yaw_rad, samples, hold, finger_stop, hand })
}
