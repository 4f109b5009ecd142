//! `cargo xtask reproduce`: the paper's experiments on the shipped recordings
//! and the built-in simulator, with the release build of `feel`:
//! train (sessions 1–5) → off-line replay of every policy (IV-A) → the
//! real-time batch on the simulator (IV-B: β 0.0, 0.5, 0.99), each live
//! session verified → the report (`out/report/index.html`). Everything lands
//! in `out/` (or the folder given).

use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Instant;

fn feel(binary: &Path, args: &[&str]) -> Result<(), String> {
    eprintln!("reproduce: feel {}", args.join(" "));
    let status =
        Command::new(binary).args(args).status().map_err(|e| format!("{}: {e}", binary.display()))?;
    if status.success() { Ok(()) } else { Err(format!("feel {} failed ({status})", args.join(" "))) }
}

/// As [`feel`], without echoing the command or its output (many small runs).
fn feel_quiet(binary: &Path, args: &[&str]) -> Result<(), String> {
    let output =
        Command::new(binary).args(args).output().map_err(|e| format!("{}: {e}", binary.display()))?;
    if output.status.success() {
        Ok(())
    } else {
        Err(format!(
            "feel {} failed ({}): {}",
            args.join(" "),
            output.status,
            String::from_utf8_lossy(&output.stderr).trim()
        ))
    }
}

/// Builds the release `feel` (if it is not up to date) and returns its path;
/// without `view` (Rerun) unless asked, so a first build does not wait for
/// Rerun's.
pub fn release_feel(root: &Path, view: bool) -> Result<PathBuf, String> {
    let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
    eprintln!("building feel (release{})", if view { "" } else { ", without the Rerun viewer" });
    let features: &[&str] = if view { &[] } else { &["--no-default-features"] };
    let status = Command::new(&cargo)
        .args(["build", "--release", "--quiet", "-p", "feel_cli"])
        .args(features)
        .current_dir(root)
        .status()
        .map_err(|e| e.to_string())?;
    if !status.success() {
        return Err("building feel failed".into());
    }
    let target = std::env::var_os("CARGO_TARGET_DIR").map_or_else(|| root.join("target"), PathBuf::from);
    Ok(target.join("release").join("feel"))
}

/// Reproduces the paper's experiments from scratch. Long for a reason: the
/// steps a user reads as the command's output, one after another.
pub fn run(root: &Path, args: &[String]) -> Result<(), String> {
    let started = Instant::now();
    let out = args.first().map_or_else(|| root.join("out"), PathBuf::from);
    let repeats = std::env::var("FEEL_REPRODUCE_REPEATS").unwrap_or_else(|_| "10000".into());
    let binary = release_feel(root, false)?;
    std::fs::create_dir_all(&out).map_err(|e| format!("{}: {e}", out.display()))?;
    let path = |name: &str| out.join(name).display().to_string();
    let recordings = root.join("recordings").display().to_string();
    // A rerun replaces what the last one wrote (feel refuses otherwise).
    feel(&binary, &["train", &recordings, "--force", "--out", &path("model.feel")])?;
    feel(&binary, &["classify", &path("model.feel"), &recordings])?;
    feel(
        &binary,
        &[
            "replay",
            "--model",
            &path("model.feel"),
            "--policy",
            "all",
            "--repeats",
            &repeats,
            "--force",
            "--out",
            &path("offline"),
        ],
    )?;
    let mut live = vec!["explore", "--model"];
    let model = path("model.feel");
    let realtime = path("realtime");
    live.push(&model);
    for object in ["triangle", "cylinder", "ball1", "ball2", "box1", "box2"] {
        live.extend(["--object", object]);
    }
    for policy in ["passive", "familiarity", "novelty"] {
        live.extend(["--policy", policy]);
    }
    live.extend([
        "--threshold",
        "0.0",
        "--threshold",
        "0.5",
        "--threshold",
        "0.99",
        "--repeat",
        "5",
        "--force",
        "--out",
        &realtime,
    ]);
    feel(&binary, &live)?;
    feel(&binary, &["replay", "--model", &model, "--verify", &realtime])?;
    // The offset placement regime: the test sessions recorded again with every
    // object rotated one location step (12°) on its base, then the study.
    let offset = out.join("offset");
    let step_rad = format!("yaw_offset_rad={}", std::f64::consts::TAU / 30.0);
    for object in ["triangle", "cylinder", "ball1", "ball2", "box1", "box2"] {
        for session in 6..=10 {
            let file = offset.join(format!("{object}-{session:02}.mcap")).display().to_string();
            let session = session.to_string();
            let args = [
                "record",
                "--object",
                object,
                "--session",
                &session,
                "--sim",
                &step_rad,
                "--force",
                "--out",
                &file,
            ];
            feel_quiet(&binary, &args)?;
        }
    }
    let regime = format!("offset={}", offset.display());
    feel(
        &binary,
        &[
            "study",
            "--model",
            &model,
            "--regime",
            &regime,
            "--repeats",
            &repeats,
            "--force",
            "--out",
            &path("study"),
        ],
    )?;
    let report = path("report");
    feel(&binary, &["report", &path("offline"), &realtime, &path("study"), "--force", "--out", &report])?;
    println!(
        "reproduce: done in {:.0} s; model, off-line results ({}) and real-time sessions ({}) are in {}",
        started.elapsed().as_secs_f64(),
        path("offline"),
        realtime,
        out.display()
    );
    println!("reproduce: report written to {}", out.join("report").join("index.html").display());
    Ok(())
}
