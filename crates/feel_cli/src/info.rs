use std::path::PathBuf;

use anyhow::{Result, bail};
use clap::Args;
use feel_log::Recording;
use feel_model::expand_inputs;
use serde_json::{Value, json};

use crate::Outcome;

#[derive(Args)]
pub struct InfoArgs {
    /// Recordings (MCAP files), or folders searched for them.
    #[arg(required = true)]
    files: Vec<PathBuf>,
    /// Print JSON (one object per file, in a list) instead of text.
    #[arg(long)]
    json: bool,
    /// With --json: include every contact's samples × 5 matrix.
    #[arg(long, requires = "json")]
    matrices: bool,
}

pub fn run(args: InfoArgs) -> Result<Outcome> {
    let files = expand_inputs(&args.files)?;
    let mut lossy = false;
    let mut failed = 0;
    let mut reports = Vec::new();
    for path in &files {
        match Recording::open(path) {
            Ok(recording) => {
                lossy |= recording.is_lossy();
                if args.json {
                    reports.push(to_json(&recording, args.matrices));
                } else {
                    print_text(&recording)?;
                }
            }
            Err(error) => {
                failed += 1;
                eprintln!("error: {error}");
                if args.json {
                    reports.push(json!({ "path": path.display().to_string(), "error": error.to_string() }));
                }
            }
        }
    }
    if args.json {
        out!("{}", Value::Array(reports));
    }
    if failed > 0 {
        bail!("{failed} of {} files could not be read", files.len());
    }
    Ok(if lossy { Outcome::DataLoss } else { Outcome::Ok })
}

fn print_text(recording: &Recording) -> Result<()> {
    let meta = &recording.meta;
    out!("{}", recording.path.display());
    out!("  object     {}", meta.object);
    out!("  session    {}", meta.session);
    out!("  rig        {} (seed {})", meta.rig_kind, meta.seed);
    out!(
        "  contacts   {} of {} locations, {} samples each",
        recording.contacts.len(),
        meta.protocol.locations,
        meta.protocol.samples_per_contact
    );
    let first = recording.topics.values().map(|t| t.first_nanos).min().unwrap_or(0);
    let last = recording.topics.values().map(|t| t.last_nanos).max().unwrap_or(0);
    out!(
        "  duration   {:.2} s, {} to {}",
        recording.duration_nanos() as f64 / 1e9,
        feel_log::utc_text(first),
        feel_log::utc_text(last)
    );
    out!("  channels");
    for (topic, stats) in &recording.topics {
        out!("    {topic:24} {:>7} messages", stats.messages);
    }
    if recording.problems.is_empty() {
        out!("  problems   none");
    } else {
        out!("  problems");
        for problem in &recording.problems {
            out!("    - {problem}");
        }
    }
    Ok(())
}

fn to_json(recording: &Recording, matrices: bool) -> Value {
    let meta = &recording.meta;
    let contacts: Vec<Value> = recording
        .contacts
        .iter()
        .map(|c| {
            let mut v = json!({
                "contact": c.contact_index,
                "location": c.location,
                "wrist_yaw_rad": c.wrist_yaw_rad,
                "start_nanos": c.start_nanos,
                "end_nanos": c.end_nanos,
                "finger_stop": c.finger_stop.iter().map(|s| s.name()).collect::<Vec<_>>(),
            });
            if matrices {
                v["matrix"] = json!(c.matrix);
            }
            v
        })
        .collect();
    json!({
        "path": recording.path.display().to_string(),
        "object": meta.object,
        "session": meta.session,
        "rig": meta.rig_kind,
        "seed": meta.seed,
        "feel_version": meta.feel_version,
        "finished": recording.finished,
        "duration_nanos": recording.duration_nanos(),
        "start_utc": feel_log::utc_text(recording.topics.values().map(|t| t.first_nanos).min().unwrap_or(0)),
        "end_utc": feel_log::utc_text(recording.topics.values().map(|t| t.last_nanos).max().unwrap_or(0)),
        "channels": recording.topics.iter().map(|(t, s)| (t.clone(), json!(s.messages))).collect::<serde_json::Map<_, _>>(),
        "contacts": contacts,
        "problems": recording.problems,
    })
}
