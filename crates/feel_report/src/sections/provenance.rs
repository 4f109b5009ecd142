//! Provenance: versions, options, seeds and hashes of every input.

use serde_json::Value;

use crate::doc::Block;
use crate::inputs::{Inputs, OfflineRun};
use crate::options::ReportOptions;
use crate::study::StudyRun;
use crate::text::{json_text, short};

/// The provenance section's blocks.
pub(crate) fn provenance(inputs: &Inputs, options: &ReportOptions, blocks: &mut Vec<Block>) {
    blocks.push(Block::Text(format!(
        "Report written by feel {}; confusion matrices and maps at β = {}; {} timeline(s) per object; mixed models {}.",
        if options.feel_version.is_empty() { "(unknown version)" } else { &options.feel_version },
        options.at.iter().map(|b| format!("{b:.2}")).collect::<Vec<_>>().join(", "),
        options.timelines_per_object,
        if options.allow_mixed { "allowed" } else { "refused" }
    )));
    for study in &inputs.studies {
        study_provenance(study, blocks);
    }
    for run in &inputs.offline {
        run_provenance(run, blocks);
    }
    if !inputs.live.is_empty() {
        live_provenance(inputs, blocks);
    }
}

/// study.json's fields.
fn study_provenance(study: &StudyRun, blocks: &mut Vec<Block>) {
    // study.json as written: the table shows each field as its JSON.
    let s = &serde_json::to_value(&study.study).unwrap_or_default();
    blocks.push(Block::Heading(3, format!("Study: {}", feel_results::paths::shown_path(&study.dir))));
    let regimes: Vec<String> = s
        .get("regimes")
        .and_then(Value::as_array)
        .into_iter()
        .flatten()
        .map(|r| {
            format!(
                "{} ({} recordings, rig {}, yaw offset {} rad)",
                json_text(r.get("name")),
                r.get("recordings").and_then(Value::as_array).map_or(0, Vec::len),
                json_text(r.pointer("/rig/kinds")),
                json_text(r.pointer("/rig/yaw_offset_rad"))
            )
        })
        .collect();
    let fields = [
        ("feel version", json_text(s.get("feel_version"))),
        ("model BLAKE3", json_text(s.pointer("/model/blake3"))),
        ("threshold", json_text(s.get("threshold"))),
        ("episodes per cell", json_text(s.get("repeats"))),
        ("seed", json_text(s.get("seed"))),
        ("cap", json_text(s.get("cap"))),
        ("regimes", regimes.join("; ")),
    ];
    blocks.push(Block::Table(
        vec!["".into(), "value".into()],
        fields.into_iter().map(|(k, v)| vec![k.to_owned(), v]).collect(),
    ));
}

/// run.json's fields and recordings.
fn run_provenance(run: &OfflineRun, blocks: &mut Vec<Block>) {
    // run.json as written: the table shows each field as its JSON.
    let r = &serde_json::to_value(&run.run).unwrap_or_default();
    blocks
        .push(Block::Heading(3, format!("Off-line results: {}", feel_results::paths::shown_path(&run.dir))));
    let fields = [
        ("feel version", json_text(r.get("feel_version"))),
        ("feel commit", json_text(r.get("feel_commit"))),
        ("model", json_text(r.pointer("/model/path"))),
        ("model BLAKE3", run.model_blake3().to_owned()),
        ("model options", json_text(r.get("model_options"))),
        ("split", json_text(r.get("split"))),
        ("policies", json_text(r.get("policies"))),
        ("thresholds", json_text(r.get("thresholds"))),
        ("repetitions", json_text(r.get("repeats"))),
        ("seed", json_text(r.get("seed"))),
        ("cap", json_text(r.get("cap"))),
        ("steps kept", json_text(r.get("steps_repeats"))),
        ("exploration", json_text(r.get("exploration"))),
        ("draws", json_text(r.get("draws"))),
    ];
    blocks.push(Block::Table(
        vec!["".into(), "value".into()],
        fields.into_iter().map(|(k, v)| vec![k.to_owned(), v]).collect(),
    ));
    let recordings: Vec<Vec<String>> = r
        .get("recordings")
        .and_then(Value::as_array)
        .map(|list| {
            list.iter()
                .map(|s| {
                    vec![
                        json_text(s.get("path")),
                        json_text(s.get("object")),
                        json_text(s.get("session")),
                        if s.get("test").and_then(Value::as_bool) == Some(true) { "test" } else { "train" }
                            .into(),
                        json_text(s.get("blake3")),
                    ]
                })
                .collect()
        })
        .unwrap_or_default();
    blocks.push(Block::Details(
        format!("{} recordings", recordings.len()),
        vec![Block::Table(
            ["recording", "object", "session", "role", "BLAKE3"].map(String::from).to_vec(),
            recordings,
        )],
    ));
}

/// Every live episode with its file's and model's hashes.
fn live_provenance(inputs: &Inputs, blocks: &mut Vec<Block>) {
    blocks.push(Block::Heading(3, "Live sessions".into()));
    let rows: Vec<Vec<String>> = inputs
        .live
        .iter()
        .map(|e| {
            vec![
                feel_results::paths::shown_path(&e.path),
                e.object.clone(),
                e.session.to_string(),
                e.policy.clone(),
                format!("{:.2}", e.threshold),
                e.decided_class.clone(),
                e.steps.len().to_string(),
                e.rig_kind.clone(),
                e.feel_version.clone(),
                short(&e.model_blake3).to_owned(),
                e.file_blake3.clone(),
            ]
        })
        .collect();
    blocks.push(Block::Details(
        format!("{} live episodes", rows.len()),
        vec![Block::Table(
            [
                "session file",
                "object",
                "session",
                "policy",
                "β",
                "decided",
                "contacts",
                "rig",
                "feel",
                "model",
                "file BLAKE3",
            ]
            .map(String::from)
            .to_vec(),
            rows,
        )],
    ));
    let models: Vec<String> = inputs
        .live
        .iter()
        .map(|e| e.model_blake3.clone())
        .collect::<std::collections::BTreeSet<_>>()
        .into_iter()
        .collect();
    blocks.push(Block::Text(format!("Live sessions' model BLAKE3: {}.", models.join(", "))));
}
