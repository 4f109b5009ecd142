//! The paper's numbers and protocol (Martinez-Hernandez, Dodd and Prescott,
//! §IV), the one place the report holds them.

use crate::stats::Mode;

/// The paper's numbers, as text: (error %, contacts).
pub fn paper(mode: Mode, policy: &str, threshold: f64) -> Option<(&'static str, &'static str)> {
    let at = |b: f64| (threshold - b).abs() < 1e-9;
    match mode {
        Mode::Offline if at(0.99) => match policy {
            "passive" => Some(("12.5", "≈9")),
            "familiarity" => Some(("5", ">9")),
            "novelty" => Some(("2", "≈9")),
            _ => None,
        },
        Mode::Offline => None,
        Mode::Live => {
            let rt = if at(0.0) {
                "≈2"
            } else if at(0.99) {
                "15–16"
            } else {
                "—"
            };
            let error = match (policy, at(0.0), at(0.5), at(0.99)) {
                ("passive", true, _, _) => "28.5",
                ("passive", _, true, _) => "18.3",
                ("passive", _, _, true) => "10.0",
                ("familiarity", true, _, _) => "24",
                ("familiarity", _, true, _) => "12.2",
                ("familiarity", _, _, true) => "4",
                ("novelty", true, _, _) => "13.3",
                ("novelty", _, true, _) => "9.8",
                ("novelty", _, _, true) => "1",
                _ => return None,
            };
            Some((error, rt))
        }
    }
}

/// The paper's off-line error at `beta`, %, where it gives one (β 0.99 only).
pub fn paper_error(policy: &str, beta: f64) -> Option<f64> {
    paper(Mode::Offline, policy, beta)?.0.parse().ok()
}

/// The paper's protocol: 30 locations 12° apart, 50 samples per contact.
pub(crate) fn paper_protocol(locations: usize, step_deg: f64, samples: usize) -> bool {
    let p = feel_rig_protocol();
    (locations, samples) == (p.0, p.2) && (step_deg - p.1).abs() < 1e-9
}

pub(crate) fn feel_rig_protocol() -> (usize, f64, usize) {
    let p = feel_rig::Protocol::default();
    (p.locations, p.location_step_deg, p.samples_per_contact)
}
