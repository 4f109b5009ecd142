//! End-to-end tests of the `feel` binary, at the process boundary.
#![allow(clippy::unwrap_used)] // test helpers: a failure here is a test failure

use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

use feel_log::Recording;

fn feel() -> Command {
    Command::new(env!("CARGO_BIN_EXE_feel"))
}

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("feel-cli-tests-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir.join(name)
}

fn run(command: &mut Command) -> Output {
    command.output().expect("feel runs")
}

fn text(bytes: &[u8]) -> String {
    String::from_utf8_lossy(bytes).into_owned()
}

fn record(object: &str, session: u32, out: &Path) -> Output {
    run(feel().args(["record", "--object", object, "--session", &session.to_string(), "--out"]).arg(out))
}

/// No panics, whatever the input: a panic prints this.
fn assert_no_panic(output: &Output) {
    assert!(!text(&output.stderr).contains("panicked"), "panic: {}", text(&output.stderr));
}

#[test]
fn record_then_info_round_trip() {
    let path = scratch("triangle-2.mcap");
    let output = record("triangle", 2, &path);
    assert!(output.status.success(), "{}", text(&output.stderr));
    let summary = text(&output.stdout);
    assert!(summary.contains("triangle session 2, 30 contacts"), "{summary}");

    let info = run(feel().arg("info").arg(&path));
    assert_eq!(info.status.code(), Some(0), "{}", text(&info.stderr));
    let shown = text(&info.stdout);
    for expected in [
        "object     triangle",
        "session    2",
        "contacts   30 of 30",
        "/hand/joint_states",
        "problems   none",
    ] {
        assert!(shown.contains(expected), "missing '{expected}' in:\n{shown}");
    }

    let json = run(feel().args(["info", "--json", "--matrices"]).arg(&path));
    let value: serde_json::Value = serde_json::from_slice(&json.stdout).unwrap();
    let file = &value[0];
    assert_eq!(file["object"], "triangle");
    assert_eq!(file["contacts"].as_array().unwrap().len(), 30);
    assert_eq!(file["contacts"][0]["matrix"].as_array().unwrap().len(), 50);
    assert_eq!(file["contacts"][0]["matrix"][0].as_array().unwrap().len(), 5);
    assert_eq!(file["feel_version"], env!("CARGO_PKG_VERSION"));
}

#[test]
fn recording_is_byte_identical_for_the_same_inputs() {
    let (a, b) = (scratch("same-a.mcap"), scratch("same-b.mcap"));
    assert!(record("cylinder", 4, &a).status.success());
    assert!(record("cylinder", 4, &b).status.success());
    assert_eq!(std::fs::read(&a).unwrap(), std::fs::read(&b).unwrap());
    let c = scratch("same-c.mcap");
    assert!(record("cylinder", 5, &c).status.success());
    assert_ne!(std::fs::read(&a).unwrap(), std::fs::read(&c).unwrap());
}

#[test]
fn unknown_object_is_a_clear_error() {
    let output = record("teapot", 1, &scratch("teapot.mcap"));
    assert_eq!(output.status.code(), Some(1));
    let err = text(&output.stderr);
    assert!(err.contains("unknown object 'teapot'") && err.contains("ball1"), "{err}");
    assert_no_panic(&output);
}

#[test]
fn unwritable_output_names_the_file() {
    let output = record("box1", 1, Path::new("/nonexistent-folder/box1.mcap"));
    assert_eq!(output.status.code(), Some(1));
    assert!(text(&output.stderr).contains("/nonexistent-folder/box1.mcap"), "{}", text(&output.stderr));
    assert_no_panic(&output);
}

#[test]
fn usage_errors_exit_2() {
    let output = run(feel().args(["record", "--object", "box1"]));
    assert_eq!(output.status.code(), Some(2));
    let output = run(feel().args(["record", "--object", "box1", "--session", "x", "--out", "a.mcap"]));
    assert_eq!(output.status.code(), Some(2));
}

#[test]
fn info_on_bad_files_is_a_clear_error() {
    let missing = scratch("does-not-exist.mcap");
    let output = run(feel().arg("info").arg(&missing));
    assert_eq!(output.status.code(), Some(1));
    assert!(text(&output.stderr).contains("does-not-exist.mcap"), "{}", text(&output.stderr));
    assert_no_panic(&output);

    let not_mcap = scratch("notes.mcap");
    std::fs::write(&not_mcap, "these are not the bytes you are looking for").unwrap();
    let output = run(feel().arg("info").arg(&not_mcap));
    assert_eq!(output.status.code(), Some(1));
    let err = text(&output.stderr);
    assert!(err.contains("notes.mcap") && err.contains("not an MCAP file"), "{err}");
    assert_no_panic(&output);

    let empty = scratch("empty.mcap");
    std::fs::write(&empty, "").unwrap();
    let output = run(feel().arg("info").arg(&empty));
    assert_eq!(output.status.code(), Some(1));
    assert!(text(&output.stderr).contains("empty"), "{}", text(&output.stderr));
}

#[test]
fn truncated_file_recovers_complete_contacts_and_exits_3() {
    let path = scratch("box2-full.mcap");
    assert!(record("box2", 3, &path).status.success());
    let full = Recording::open(&path).unwrap();
    let bytes = std::fs::read(&path).unwrap();
    for fraction in [0.2, 0.5, 0.9] {
        let cut = scratch(&format!("box2-cut-{fraction}.mcap"));
        std::fs::write(&cut, &bytes[..(bytes.len() as f64 * fraction) as usize]).unwrap();
        let output = run(feel().arg("info").arg(&cut));
        assert_no_panic(&output);
        assert_eq!(output.status.code(), Some(3), "{fraction}: {}", text(&output.stderr));
        assert!(text(&output.stdout).contains("no summary"), "{}", text(&output.stdout));
        let recovered = Recording::open(&cut).unwrap();
        assert!(!recovered.finished);
        assert!(!recovered.contacts.is_empty(), "{fraction}: nothing recovered");
        assert!(recovered.contacts.len() < 30);
        // Every recovered contact is exactly what the full file holds.
        assert_eq!(recovered.contacts[..], full.contacts[..recovered.contacts.len()]);
    }
    // Cut inside the header: not readable as feel at all, but no panic.
    let cut = scratch("box2-cut-header.mcap");
    std::fs::write(&cut, &bytes[..40]).unwrap();
    let output = run(feel().arg("info").arg(&cut));
    assert_eq!(output.status.code(), Some(1));
    assert_no_panic(&output);
}

#[test]
fn killed_recorder_keeps_every_completed_contact() {
    let path = scratch("killed.mcap");
    let mut child = feel()
        .args(["record", "--object", "ball1", "--session", "6", "--realtime", "--speed", "30", "--out"])
        .arg(&path)
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    // Wait until a few contacts are safely in the file, then SIGKILL.
    let deadline = Instant::now() + Duration::from_secs(60);
    loop {
        std::thread::sleep(Duration::from_millis(50));
        let done = Recording::open(&path).map(|r| r.contacts.len()).unwrap_or(0);
        if done >= 4 {
            break;
        }
        assert!(Instant::now() < deadline, "recorder made no progress");
        assert!(child.try_wait().unwrap().is_none(), "recorder exited before it was killed");
    }
    child.kill().unwrap(); // SIGKILL
    child.wait().unwrap();

    let recovered = Recording::open(&path).unwrap();
    assert!(!recovered.finished, "a killed recorder cannot have finished the file");
    assert!(recovered.contacts.len() >= 4 && recovered.contacts.len() < 30, "{}", recovered.contacts.len());
    assert_eq!(recovered.meta.object, "ball1");
    let complete = scratch("not-killed.mcap");
    assert!(record("ball1", 6, &complete).status.success());
    let full = Recording::open(&complete).unwrap();
    assert_eq!(recovered.contacts[..], full.contacts[..recovered.contacts.len()]);

    let output = run(feel().arg("info").arg(&path));
    assert_eq!(output.status.code(), Some(3));
    assert_no_panic(&output);
}

#[test]
fn info_reads_folders() {
    let dir = scratch("folder");
    std::fs::create_dir_all(dir.join("nested")).unwrap();
    assert!(record("box1", 1, &dir.join("nested/a.mcap")).status.success());
    let output = run(feel().arg("info").arg(&dir));
    assert!(output.status.success(), "{}", text(&output.stderr));
    assert!(text(&output.stdout).contains("nested/a.mcap"));
    let empty = scratch("empty-folder");
    std::fs::create_dir_all(&empty).unwrap();
    let output = run(feel().arg("info").arg(&empty));
    assert_eq!(output.status.code(), Some(1));
    assert!(text(&output.stderr).contains("no .mcap files"));
}
