use std::path::{Path, PathBuf};

use anyhow::{Result, bail};
use clap::Args;
use feel_log::Recording;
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

/// Expands folders into the `.mcap` files below them, sorted.
pub fn expand_inputs(inputs: &[PathBuf]) -> Result<Vec<PathBuf>> {
    let mut files = Vec::new();
    for input in inputs {
        if input.is_dir() {
            let before = files.len();
            collect_mcap(input, &mut files)?;
            if files.len() == before {
                bail!("{}: folder holds no .mcap files", input.display());
            }
        } else {
            files.push(input.clone());
        }
    }
    Ok(files)
}

fn collect_mcap(dir: &Path, out: &mut Vec<PathBuf>) -> Result<()> {
    let mut entries: Vec<PathBuf> = std::fs::read_dir(dir)
        .map_err(|e| anyhow::anyhow!("{}: {e}", dir.display()))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .collect();
    entries.sort();
    for path in entries {
        if path.is_dir() {
            collect_mcap(&path, out)?;
        } else if path.extension().is_some_and(|e| e == "mcap") {
            out.push(path);
        }
    }
    Ok(())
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
                    print_text(&recording);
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
        println!("{}", Value::Array(reports));
    }
    if failed > 0 {
        bail!("{failed} of {} files could not be read", files.len());
    }
    Ok(if lossy { Outcome::DataLoss } else { Outcome::Ok })
}

fn print_text(recording: &Recording) {
    let meta = &recording.meta;
    println!("{}", recording.path.display());
    println!("  object     {}", meta.object);
    println!("  session    {}", meta.session);
    println!("  rig        {} (seed {})", meta.rig_kind, meta.seed);
    println!(
        "  contacts   {} of {} locations, {} samples each",
        recording.contacts.len(),
        meta.protocol.locations,
        meta.protocol.samples_per_contact
    );
    println!("  duration   {:.2} s", recording.duration_nanos() as f64 / 1e9);
    println!("  channels");
    for (topic, stats) in &recording.topics {
        println!("    {topic:24} {:>7} messages", stats.messages);
    }
    if recording.problems.is_empty() {
        println!("  problems   none");
    } else {
        println!("  problems");
        for problem in &recording.problems {
            println!("    - {problem}");
        }
    }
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
        "channels": recording.topics.iter().map(|(t, s)| (t.clone(), json!(s.messages))).collect::<serde_json::Map<_, _>>(),
        "contacts": contacts,
        "problems": recording.problems,
    })
}
