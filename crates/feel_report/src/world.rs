//! What the inputs are: their rigs, protocols and hands, in words, and
//! whether they are the paper's world (its objects, protocol and hand).

use crate::inputs::Inputs;
use crate::paper::{feel_rig_protocol, paper_protocol};

/// Which rigs the inputs were recorded on, said plainly.
pub(crate) fn rig_statement(inputs: &Inputs) -> String {
    let rigs = inputs.rigs();
    let list = rigs.iter().map(|(rig, n)| format!("{rig} ({n})")).collect::<Vec<_>>().join(", ");
    let total: usize = rigs.values().sum();
    let paper = "the paper's numbers are from a real Barrett BH8 hand on a positioning table";
    match rigs.keys().map(String::as_str).collect::<Vec<_>>()[..] {
        [] => format!("No input names its rig; {paper}."),
        ["sim"] => format!(
            "Every result here comes from feel's simulator (all {total} recordings and live sessions behind it are rig sim), not from a robot; {paper}."
        ),
        _ => format!("Inputs by rig (recordings or sessions): {list}; {paper}."),
    }
}

/// The protocols of the inputs, in words.
pub(crate) fn protocol_statement(inputs: &Inputs) -> String {
    let mut seen: Vec<String> = Vec::new();
    for (l, step, s) in input_protocols(inputs) {
        let text = format!("{l} locations {step}° apart with {s} samples per contact");
        if !seen.contains(&text) {
            seen.push(text);
        }
    }
    if seen.is_empty() { "an unrecorded protocol".into() } else { seen.join("; ") }
}

/// Each input's protocol (locations, step, samples); results folders written
/// before run.json recorded it are the paper's.
pub(crate) fn input_protocols(inputs: &Inputs) -> Vec<(usize, f64, usize)> {
    let default = feel_rig_protocol();
    let mut out = Vec::new();
    for run in &inputs.offline {
        out.push(
            run.run.protocol.map_or(default, |p| (p.locations, p.location_step_deg, p.samples_per_contact)),
        );
    }
    for e in &inputs.live {
        out.push((e.locations, e.location_step_deg, e.samples_per_contact));
    }
    out
}

/// Each input's hand channels; results folders whose run.json names none
/// are the BH8's.
pub(crate) fn input_channels(inputs: &Inputs) -> Vec<Vec<String>> {
    let bh8 = || feel_log::CHANNEL_NAMES.map(String::from).to_vec();
    let mut out: Vec<Vec<String>> = Vec::new();
    let offline = inputs.offline.iter().map(|run| run.run.channels.clone().unwrap_or_else(bh8));
    for channels in offline.chain(inputs.live.iter().map(|e| e.channels.clone())) {
        if !out.contains(&channels) {
            out.push(channels);
        }
    }
    out
}

/// True when every input is of the paper's hand, the BH8's five channels.
pub(crate) fn paper_hand(inputs: &Inputs) -> bool {
    input_channels(inputs).iter().all(|c| c.iter().map(String::as_str).eq(feel_log::CHANNEL_NAMES))
}

/// True when the results are comparable with the paper's: its six objects,
/// its protocol, its hand.
pub(crate) fn paper_world(inputs: &Inputs, classes: &[String]) -> bool {
    let six = classes.len() == feel_rig::OBJECT_NAMES.len()
        && feel_rig::OBJECT_NAMES.iter().all(|o| classes.iter().any(|c| c == o));
    six && paper_hand(inputs)
        && input_protocols(inputs).into_iter().all(|(l, step, s)| paper_protocol(l, step, s))
}
