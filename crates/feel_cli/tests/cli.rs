//! End-to-end tests of the `feel` binary, at the process boundary.
#![allow(clippy::unwrap_used)] // test helpers: a failure here is a test failure

use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

use feel_log::Recording;

fn feel() -> Command {
    Command::new(env!("CARGO_BIN_EXE_feel"))
}

/// A file in this test's own new folder, removed with everything in it when
/// the test's thread ends (each test runs on a thread of its own).
fn scratch(name: &str) -> PathBuf {
    std::thread_local! {
        static DIR: tempfile::TempDir =
            tempfile::Builder::new().prefix("feel-cli-tests-").tempdir().unwrap();
    }
    DIR.with(|dir| dir.path().join(name))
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
        "contacts   30 contacts at 30 of 30 locations",
        "/hand/joint_states     sensor_msgs/msg/JointState",
        "50.0 Hz",
        "MCAP profile ros2, zstd",
        "problems   none",
    ] {
        assert!(shown.contains(expected), "missing '{expected}' in:\n{shown}");
    }
    // The matrices in text too, without --json.
    let with_matrices = text(&run(feel().args(["info", "--matrices"]).arg(&path)).stdout);
    assert!(with_matrices.contains("contact 29 at location 29"), "{with_matrices}");
    assert_eq!(with_matrices.lines().count(), shown.lines().count() + 30 * 51);

    let json = run(feel().args(["info", "--json", "--matrices"]).arg(&path));
    let value: serde_json::Value = serde_json::from_slice(&json.stdout).unwrap();
    let file = &value[0];
    assert_eq!(file["object"], "triangle");
    assert_eq!(file["contacts"].as_array().unwrap().len(), 30);
    assert_eq!(file["contacts"][0]["matrix"].as_array().unwrap().len(), 50);
    assert_eq!(file["contacts"][0]["matrix"][0].as_array().unwrap().len(), 5);
    assert_eq!(file["feel_version"], env!("CARGO_PKG_VERSION"));
    // The rig for 3-D viewers: one description, one static tree, /tf at 10 Hz.
    for expected in [
        "/robot_description     std_msgs/msg/String                      1 message ",
        "/tf_static             tf2_msgs/msg/TFMessage                   1 message ",
    ] {
        assert!(shown.contains(expected), "missing '{expected}' in:\n{shown}");
    }
    let tf = shown.lines().find(|l| l.trim_start().starts_with("/tf ")).unwrap_or_default();
    assert!(tf.ends_with("10.0 Hz"), "{tf}");
}

#[test]
fn the_tf_rate_is_an_option_and_zero_leaves_the_rig_out() {
    let fast = scratch("tf-25.mcap");
    let none = scratch("tf-0.mcap");
    for (rate, path) in [("25", &fast), ("0", &none)] {
        let output = run(feel()
            .args(["record", "--object", "ball1", "--session", "1", "--tf-rate", rate, "--force", "--out"])
            .arg(path));
        assert!(output.status.success(), "{}", text(&output.stderr));
    }
    let fast_info = text(&run(feel().arg("info").arg(&fast)).stdout);
    let tf = fast_info.lines().find(|l| l.trim_start().starts_with("/tf ")).unwrap_or_default();
    assert!(tf.ends_with("25.0 Hz"), "{fast_info}");
    let none_info = text(&run(feel().arg("info").arg(&none)).stdout);
    let rig_topics =
        none_info.lines().map(str::trim_start).filter(|l| l.starts_with("/tf") || l.starts_with("/robot"));
    assert_eq!(rig_topics.count(), 0, "{none_info}");
    // The contacts are the same either way: the transforms are derived data.
    let matrices = |path: &Path| text(&run(feel().args(["info", "--matrices"]).arg(path)).stdout);
    let body =
        |all: String| all.lines().skip_while(|l| !l.contains("contact 0 at")).collect::<Vec<_>>().join("\n");
    assert_eq!(body(matrices(&fast)), body(matrices(&none)));
    for bad in ["-1", "20000", "nan"] {
        let output = run(feel()
            .args(["record", "--object", "ball1", "--tf-rate", bad, "--out"])
            .arg(scratch("tf-bad.mcap")));
        assert_eq!(output.status.code(), Some(2), "--tf-rate {bad}: {}", text(&output.stderr));
    }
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
    assert_eq!(output.status.code(), Some(2));
    let err = text(&output.stderr);
    assert!(err.contains("unknown object 'teapot'") && err.contains("ball1"), "{err}");
    assert_no_panic(&output);
}

#[test]
fn unwritable_output_names_the_file() {
    // A missing folder is made; one that cannot be (a file is in the way) is named.
    let blocker = scratch("a-file");
    std::fs::write(&blocker, b"not a folder").unwrap();
    let out = blocker.join("box1.mcap");
    let output = record("box1", 1, &out);
    assert_eq!(output.status.code(), Some(1));
    assert!(text(&output.stderr).contains(&out.display().to_string()), "{}", text(&output.stderr));
    let made = scratch("made-for-it").join("deeper").join("box1.mcap");
    assert!(record("box1", 1, &made).status.success());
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
    assert!(record("box2", 2, &dir.join("b.mcap")).status.success());
    // Several files: one line each, then the totals.
    let output = run(feel().arg("info").arg(&dir));
    assert!(output.status.success(), "{}", text(&output.stderr));
    let said = text(&output.stdout);
    assert_eq!(said.lines().count(), 3, "{said}");
    assert!(said.contains("nested/a.mcap  box1 #1  sim  30 contacts at 30 of 30 locations"), "{said}");
    assert!(said.lines().last().unwrap().starts_with("2 files: 60 contacts"), "{said}");
    let long = text(&run(feel().args(["info", "--long"]).arg(&dir)).stdout);
    assert!(long.contains("object     box2") && long.contains("object     box1"), "{long}");
    let empty = scratch("empty-folder");
    std::fs::create_dir_all(&empty).unwrap();
    let output = run(feel().arg("info").arg(&empty));
    assert_eq!(output.status.code(), Some(1));
    assert!(text(&output.stderr).contains("no .mcap files"));
}

fn reference_recordings() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../recordings")
}

#[test]
fn train_show_classify_on_the_reference_recordings() {
    let (a, b) = (scratch("ref-a.feel"), scratch("ref-b.feel"));
    for out in [&a, &b] {
        let output = run(feel().arg("train").arg(reference_recordings()).arg("--out").arg(out));
        assert!(output.status.success(), "{}", text(&output.stderr));
        assert!(text(&output.stdout).contains("trained on sessions 1-5 (30 recordings, 900 contacts"));
    }
    assert_eq!(std::fs::read(&a).unwrap(), std::fs::read(&b).unwrap(), "training is deterministic");

    let show = run(feel().args(["model", "show"]).arg(&a));
    assert!(show.status.success());
    let shown = text(&show.stdout);
    assert!(shown.contains("triangle, cylinder, ball1, ball2, box1, box2"), "{shown}");
    assert!(shown.contains("located, 100 bins"), "{shown}");
    // The file's own format, and the test recordings' contacts it keeps.
    assert!(shown.contains("(model format 5)"), "{shown}");
    assert!(
        shown.contains("kept contacts 900 of 30 test recordings") && shown.contains("this feel takes them"),
        "{shown}"
    );

    let classify = run(feel().arg("classify").arg(&a).arg(reference_recordings()));
    assert!(classify.status.success(), "{}", text(&classify.stderr));
    let report = text(&classify.stdout);
    // 30 test recordings × 30 contacts, scored alone.
    assert!(report.contains("of 900 contacts"), "{report}");
    let error: f64 =
        report.split("error ").nth(1).and_then(|s| s.split(' ').next()).and_then(|s| s.parse().ok()).unwrap();
    // The calibrated regime of the simulator (METHOD.md §7, issue: 20–40 %).
    assert!((20.0..=40.0).contains(&error), "single-contact error {error} %");
    assert_eq!(report.lines().filter(|l| l.trim_start().starts_with(char::is_numeric)).count(), 30);

    // The counts as CSV on standard output, the same bytes as the file.
    let file = scratch("ref-a-counts.csv");
    let output = run(feel().args(["model", "export"]).arg(&a).arg("--force").arg("--csv").arg(&file));
    assert!(output.status.success(), "{}", text(&output.stderr));
    let piped = run(feel().args(["model", "export"]).arg(&a).args(["--csv", "-"]));
    assert!(piped.status.success(), "{}", text(&piped.stderr));
    assert!(piped.stdout.starts_with(b"class,location,channel,bin,bin_lo,bin_hi,count\n"));
    assert_eq!(piped.stdout, std::fs::read(&file).unwrap());
    let binary = run(feel().args(["model", "export"]).arg(&a).args(["--parquet", "-"]));
    assert_eq!(binary.status.code(), Some(2), "{}", text(&binary.stderr));
}

#[test]
fn train_options_and_splits() {
    let out = scratch("kfold.feel");
    let output = run(feel()
        .arg("train")
        .arg(reference_recordings().join("box1"))
        .arg(reference_recordings().join("box2"))
        .args(["--folds", "5", "--fold", "2", "--bins", "40", "--channels", "f1,f2,f3", "--model", "pooled"])
        .arg("--out")
        .arg(&out));
    assert!(output.status.success(), "{}", text(&output.stderr));
    assert!(text(&output.stdout).contains("fold 2 of 5 (test sessions 3-4)"), "{}", text(&output.stdout));
    let shown = text(&run(feel().args(["model", "show"]).arg(&out)).stdout);
    assert!(shown.contains("pooled, 40 bins") && !shown.contains("spread "), "{shown}");
    let classify = run(feel().arg("classify").arg(&out).arg(reference_recordings().join("box1")));
    assert!(classify.status.success(), "{}", text(&classify.stderr));
    assert!(text(&classify.stdout).contains("of 60 contacts"), "{}", text(&classify.stdout));
}

#[test]
fn train_and_classify_refuse_bad_input() {
    let out = scratch("bad.feel");
    // (arguments, message, exit code: 2 for the command line, 1 for the data)
    let cases: [(&[&str], &str, i32); 4] = [
        (&["--train-sessions", "11-12"], "session(s) 11-12", 1),
        (
            &["--channels", "f1,thumb"],
            "the recordings have no channel 'thumb': theirs are f1, f2, f3, spread, yaw",
            2,
        ),
        (&["--bins", "0"], "bins must be 1 to 100000, got 0", 2),
        (&["--folds", "20", "--fold", "1"], "fold 1 of 20", 1),
    ];
    for (args, expected, code) in cases {
        let output = run(feel().arg("train").arg(reference_recordings()).args(args).arg("--out").arg(&out));
        assert_eq!(output.status.code(), Some(code), "{args:?}");
        assert!(text(&output.stderr).contains(expected), "{args:?}: {}", text(&output.stderr));
        assert_no_panic(&output);
    }
    let not_model = scratch("not-a-model.feel");
    std::fs::write(&not_model, "hello").unwrap();
    let output = run(feel().arg("classify").arg(&not_model).arg(reference_recordings()));
    assert_eq!(output.status.code(), Some(1));
    assert!(text(&output.stderr).contains("not a feel model file"), "{}", text(&output.stderr));
    let output = run(feel().args(["model", "show"]).arg(scratch("missing.feel")));
    assert_eq!(output.status.code(), Some(1));
    assert!(text(&output.stderr).contains("missing.feel"));
}

/// A small data set recorded with the binary: 6 objects × sessions 1–3.
/// Recorded once per test process (tests in one process share it).
fn small_set() -> PathBuf {
    static SET: std::sync::OnceLock<PathBuf> = std::sync::OnceLock::new();
    SET.get_or_init(|| {
        let dir = scratch("small-set");
        for object in ["triangle", "cylinder", "ball1", "ball2", "box1", "box2"] {
            for session in 1..=3 {
                let out = dir.join(object).join(format!("session-{session:02}.mcap"));
                std::fs::create_dir_all(out.parent().unwrap()).unwrap();
                let output = record(object, session, &out);
                assert!(output.status.success(), "{}", text(&output.stderr));
            }
        }
        dir
    })
    .clone()
}

fn replay_into(model: &Path, out: &Path, threads: Option<&str>) -> Output {
    let mut command = feel();
    command
        .args(["replay", "--model"])
        .arg(model)
        .args([
            "--policy",
            "all",
            "--thresholds",
            "0:0.45:0.9,0.99",
            "--repeats",
            "300",
            "--steps-repeats",
            "20",
        ])
        .arg("--out")
        .arg(out);
    if let Some(n) = threads {
        command.env("RAYON_NUM_THREADS", n);
    }
    run(&mut command)
}

#[test]
fn record_train_replay_explore_verify() {
    let set = small_set();
    let model = scratch("small.feel");
    let output = run(feel().arg("train").arg(&set).args(["--train-sessions", "1-2", "--out"]).arg(&model));
    assert!(output.status.success(), "{}", text(&output.stderr));

    // Off-line replay, twice with different thread counts: identical bytes.
    let (a, b) = (scratch("replay-a"), scratch("replay-b"));
    let first = replay_into(&model, &a, Some("1"));
    assert!(first.status.success(), "{}", text(&first.stderr));
    assert!(replay_into(&model, &b, None).status.success());
    for file in ["episodes.parquet", "steps.parquet", "interestingness.parquet", "visits.parquet", "run.json"]
    {
        let (x, y) = (std::fs::read(a.join(file)).unwrap(), std::fs::read(b.join(file)).unwrap());
        assert!(!x.is_empty());
        assert_eq!(x, y, "{file} differs between RAYON_NUM_THREADS=1 and the default");
    }
    let summary = text(&first.stdout);
    // 5 policies × 4 thresholds, one summary row each.
    assert_eq!(summary.lines().skip(2).filter(|l| l.contains(" ± ")).count(), 20, "{summary}");
    for policy in ["passive", "sweep", "familiarity", "novelty", "infogain"] {
        assert!(summary.contains(policy), "{summary}");
    }
    let run_json: serde_json::Value =
        serde_json::from_slice(&std::fs::read(a.join("run.json")).unwrap()).unwrap();
    assert_eq!(run_json["repeats"], 300);
    assert_eq!(run_json["thresholds"].as_array().unwrap().len(), 4);
    assert_eq!(run_json["recordings"].as_array().unwrap().len(), 18);

    // Live exploration on the simulator, then verification of every decision.
    let live = scratch("live.mcap");
    let output = run(feel()
        .args(["explore", "--model"])
        .arg(&model)
        .args(["--object", "box2", "--policy", "familiarity", "--threshold", "0.9", "--out"])
        .arg(&live));
    assert!(output.status.success(), "{}", text(&output.stderr));
    let recording = Recording::open(&live).unwrap();
    assert!(!recording.decisions.is_empty());
    assert_eq!(recording.decisions.len(), recording.contacts.len());
    assert!(recording.decisions.last().unwrap().done);
    let verify = run(feel().args(["replay", "--model"]).arg(&model).arg("--verify").arg(&live));
    assert!(verify.status.success(), "{}", text(&verify.stderr));
    assert!(text(&verify.stdout).contains("re-derived bit for bit"));
    assert!(recording.topics["/tf"].messages > 0, "live sessions carry /tf");
    // Without transforms: the same decisions, no rig topics.
    let bare = scratch("live-no-tf.mcap");
    let output = run(feel()
        .args(["explore", "--model"])
        .arg(&model)
        .args([
            "--object",
            "box2",
            "--policy",
            "familiarity",
            "--threshold",
            "0.9",
            "--tf-rate",
            "0",
            "--out",
        ])
        .arg(&bare));
    assert!(output.status.success(), "{}", text(&output.stderr));
    let bare = Recording::open(&bare).unwrap();
    assert!(
        bare.topics.keys().all(|t| !t.starts_with("/tf") && t != "/robot_description"),
        "{:?}",
        bare.topics
    );
    assert_eq!(bare.decisions, recording.decisions);
    // feel info names the live episode's policy and decision, and counts distinct locations.
    let shown = text(&run(feel().arg("info").arg(&live)).stdout);
    let distinct: std::collections::BTreeSet<usize> = recording.contacts.iter().map(|c| c.location).collect();
    let n = recording.contacts.len();
    let expected =
        format!("{n} contact{} at {} of 30 locations", if n == 1 { "" } else { "s" }, distinct.len());
    assert!(shown.contains(&expected), "{expected} in {shown}");
    assert!(shown.contains("live       policy familiarity, β 0.9, reading located"), "{shown}");

    // Infogain live reads the model's training recordings for its look-ahead.
    let lookahead = scratch("live-infogain.mcap");
    let output = run(feel()
        .args(["explore", "--model"])
        .arg(&model)
        .args(["--object", "ball2", "--policy", "infogain", "--threshold", "0.9", "--out"])
        .arg(&lookahead));
    assert!(output.status.success(), "{}", text(&output.stderr));
    let verify = run(feel().args(["replay", "--model"]).arg(&model).arg("--verify").arg(&lookahead));
    assert!(verify.status.success(), "{}", text(&verify.stderr));
    assert!(text(&verify.stdout).contains("re-derived bit for bit"));

    // The paper's real-time batch writes one session per episode and a summary.
    let batch = scratch("batch");
    let output = run(feel()
        .args(["explore", "--model"])
        .arg(&model)
        .args(["--object", "ball1", "--object", "cylinder", "--policy", "passive", "--policy", "novelty"])
        .args(["--threshold", "0.0", "--threshold", "0.5", "--repeat", "2", "--out"])
        .arg(&batch));
    assert!(output.status.success(), "{}", text(&output.stderr));
    assert_eq!(std::fs::read_dir(&batch).unwrap().count(), 2 * 2 * 2 * 2);
    assert_eq!(text(&output.stdout).lines().count(), 1 + 2 * 2);
    let verify = run(feel().args(["replay", "--model"]).arg(&model).arg("--verify").arg(&batch));
    assert!(verify.status.success(), "{}", text(&verify.stderr));
    let said = text(&verify.stdout);
    assert_eq!(said.lines().count(), 16 + 1, "{said}");
    assert!(said.ends_with("16 of 16 verified\n"), "{said}");
    // feel convert of a live batch: rows keyed by file, policy and β; one
    // decisions row per /feel/decision; a manifest; sessions that share a
    // number across files are refused by import, naming them.
    let tables = scratch("batch-tables");
    let output = run(feel().arg("convert").arg(&batch).arg("--out").arg(&tables));
    assert!(output.status.success(), "{}", text(&output.stderr));
    let decisions = feel_tables::ReadTable::open(&tables.join("decisions.parquet")).unwrap();
    let recorded: usize = std::fs::read_dir(&batch)
        .unwrap()
        .map(|e| Recording::open(&e.unwrap().path()).unwrap().decisions.len())
        .sum();
    assert_eq!(decisions.rows(), recorded);
    let files: std::collections::BTreeSet<String> = decisions.str("file").unwrap().into_iter().collect();
    assert_eq!(files.len(), 16);
    let manifest: serde_json::Value =
        serde_json::from_slice(&std::fs::read(tables.join("manifest.json")).unwrap()).unwrap();
    assert_eq!(manifest["inputs"].as_array().unwrap().len(), 16);
    assert_eq!(manifest["inputs"][0]["blake3"].as_str().unwrap().len(), 64);
    let contacts = feel_tables::ReadTable::open(&tables.join("contacts.parquet")).unwrap();
    assert!(contacts.str("policy").unwrap().iter().all(|p| p == "passive" || p == "novelty"));
    let output = run(feel()
        .args(["import", "contacts"])
        .arg(tables.join("contacts.parquet"))
        .arg("--out")
        .arg(scratch("batch-imported")));
    assert_eq!(output.status.code(), Some(1));
    assert!(text(&output.stderr).contains("comes from 4 files"), "{}", text(&output.stderr));

    // Without --model: the model with the sessions' recorded BLAKE3 is found
    // (the batch's parent folder holds small.feel).
    let verify = run(feel().args(["replay", "--verify"]).arg(&batch));
    assert!(verify.status.success(), "{}", text(&verify.stderr));
    assert!(text(&verify.stdout).ends_with("16 of 16 verified\n"));

    // Verifying against another model is refused, naming the model.
    let other = scratch("other.feel");
    assert!(
        run(feel().arg("train").arg(&set).args(["--train-sessions", "1", "--out"]).arg(&other))
            .status
            .success()
    );
    let verify = run(feel().args(["replay", "--model"]).arg(&other).arg("--verify").arg(&live));
    assert_eq!(verify.status.code(), Some(1));
    assert!(text(&verify.stderr).contains("explored with the model"), "{}", text(&verify.stderr));
    // A plain recording is not a live session.
    let verify = run(feel()
        .args(["replay", "--model"])
        .arg(&model)
        .arg("--verify")
        .arg(set.join("box1/session-03.mcap")));
    assert_eq!(verify.status.code(), Some(1));
    assert!(text(&verify.stderr).contains("not a live exploration session"), "{}", text(&verify.stderr));

    report_and_view(&set, &model, &other, &a, &batch, &live);
}

/// `feel report` over off-line results and live sessions, `feel view` into an .rrd.
fn report_and_view(set: &Path, model: &Path, other: &Path, offline: &Path, batch: &Path, live: &Path) {
    let (r1, r2) = (scratch("report-1"), scratch("report-2"));
    for r in [&r1, &r2] {
        let output = run(feel()
            .arg("report")
            .args([offline, batch, live])
            .args(["--at", "0.9,0.99", "--timelines", "2", "--png-scale", "1", "--out"])
            .arg(r));
        assert!(output.status.success(), "{}", text(&output.stderr));
        assert!(text(&output.stdout).contains("index.html"), "{}", text(&output.stdout));
    }
    let names: Vec<String> = std::fs::read_dir(r1.join("figures"))
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    for expected in [
        "offline_error_vs_threshold.svg",
        "offline_error_vs_threshold.png",
        "offline_reaction_time.png",
        "offline_speed_accuracy.svg",
        "offline_infogain_confusion_b0.99.svg",
        "offline_familiarity_interestingness_b0.90.png",
        "realtime_error_bars.svg",
        "realtime_contact_bars.png",
        "offline_familiarity_visits_b0.90.svg",
        "realtime_familiarity_confusion_b0.90.svg",
        "realtime_familiarity_interestingness_b0.90.svg",
        "realtime_passive_timeline_b0.50.png",
        "realtime_novelty_timeline_b0.00.svg",
    ] {
        assert!(names.iter().any(|n| n == expected), "{expected} not in {names:?}");
    }
    for file in names
        .iter()
        .filter(|n| n.ends_with(".svg"))
        .map(|n| format!("figures/{n}"))
        .chain(["summary.md", "index.html"].map(String::from))
    {
        let (x, y) = (std::fs::read(r1.join(&file)).unwrap(), std::fs::read(r2.join(&file)).unwrap());
        assert!(x == y, "{file} differs between two reports of the same results");
    }
    let summary = std::fs::read_to_string(r1.join("summary.md")).unwrap();
    for expected in [
        "## Beside the paper",
        "| real-time | novelty | 0.50 |",
        "| off-line | passive | 0.99 |",
        "28.5",
        "## Provenance",
    ] {
        assert!(summary.contains(expected), "'{expected}' missing from summary.md:\n{summary}");
    }

    // Results of another model are refused unless asked for.
    let elsewhere = scratch("live-other-model.mcap");
    let output = run(feel()
        .args(["explore", "--model"])
        .arg(other)
        .args(["--object", "ball1", "--policy", "passive", "--threshold", "0.5", "--out"])
        .arg(&elsewhere));
    assert!(output.status.success(), "{}", text(&output.stderr));
    let output =
        run(feel().arg("report").arg(offline).arg(&elsewhere).arg("--out").arg(scratch("report-mixed")));
    assert_eq!(output.status.code(), Some(1));
    assert!(text(&output.stderr).contains("--allow-mixed"), "{}", text(&output.stderr));
    let output = run(feel()
        .arg("report")
        .arg(offline)
        .arg(&elsewhere)
        .args(["--allow-mixed", "--out"])
        .arg(scratch("report-mixed")));
    assert!(output.status.success(), "{}", text(&output.stderr));
    // Missing and malformed inputs are clear errors.
    let output = run(feel().arg("report").arg(scratch("no-such-results")).arg("--out").arg(scratch("r-x")));
    assert_eq!(output.status.code(), Some(1));
    assert!(text(&output.stderr).contains("no-such-results: no such file"), "{}", text(&output.stderr));
    let output =
        run(feel().arg("report").arg(set.join("box1/session-03.mcap")).arg("--out").arg(scratch("r-y")));
    assert_eq!(output.status.code(), Some(1));
    assert!(text(&output.stderr).contains("not a live exploration session"), "{}", text(&output.stderr));
    assert_no_panic(&output);

    // feel view: a recording, a live session and replay results in one .rrd.
    let rrd = scratch("view.rrd");
    let output = run(feel()
        .arg("view")
        .arg(set.join("box1/session-03.mcap"))
        .arg(live)
        .arg(offline)
        .args(["--episodes", "1", "--out"])
        .arg(&rrd));
    assert!(output.status.success(), "{}", text(&output.stderr));
    let said = text(&output.stdout);
    assert!(said.contains("logged 2 sessions") && said.contains("20 replay episodes"), "{said}");
    let bytes = std::fs::read(&rrd).unwrap();
    assert!(
        bytes.len() > 10_000 && bytes.starts_with(b"RRF2"),
        "{} bytes, starts {:?}",
        bytes.len(),
        &bytes[..4]
    );
    // --out -: the recording on standard output (a pipe here), the summary on standard error.
    let piped = run(feel().arg("view").arg(set.join("box1/session-03.mcap")).args(["--out", "-"]));
    assert!(piped.status.success(), "{}", text(&piped.stderr));
    assert!(piped.stdout.len() > 10_000 && piped.stdout.starts_with(b"RRF2"), "{} bytes", piped.stdout.len());
    assert!(text(&piped.stderr).contains("logged 1 session ("), "{}", text(&piped.stderr));
    // --spawn without a viewer says how to get one.
    let output = run(feel().arg("view").arg(live).arg("--spawn").env("PATH", ""));
    assert_eq!(output.status.code(), Some(1));
    assert!(text(&output.stderr).contains("pip install rerun-sdk==0.36"), "{}", text(&output.stderr));
    let _ = model;
}

#[test]
fn replay_refuses_bad_options() {
    let model = scratch("bad-options.feel");
    assert!(run(feel().arg("train").arg(reference_recordings()).arg("--out").arg(&model)).status.success());
    // feel's own checks of the command line are usage errors: exit 2.
    let cases: [(&[&str], &str); 4] = [
        (&["--policy", "curiosity"], "unknown policy 'curiosity'"),
        (&["--policy", "novelty", "--thresholds", "0.5,1.2"], "outside [0, 1)"),
        (&["--policy", "novelty", "--thresholds", "0:-1:1"], "positive step"),
        (&["--policy", "novelty", "--repeats", "0"], "--repeats 0 is not 1 to 10,000,000"),
    ];
    for (args, expected) in cases {
        let output =
            run(feel().args(["replay", "--model"]).arg(&model).args(args).arg("--out").arg(scratch("never")));
        assert_eq!(output.status.code(), Some(2), "{args:?}");
        assert!(text(&output.stderr).contains(expected), "{args:?}: {}", text(&output.stderr));
        assert_no_panic(&output);
    }
}

#[test]
fn convert_and_import_round_trip_the_matrices() {
    let source = reference_recordings().join("box1/session-07.mcap");
    let original = Recording::open(&source).unwrap();
    for format in ["parquet", "csv"] {
        let tables = scratch(&format!("tables-{format}"));
        let output = run(feel().arg("convert").arg(&source).args(["--to", format, "--out"]).arg(&tables));
        assert!(output.status.success(), "{}", text(&output.stderr));
        let shown = text(&output.stdout);
        let messages = original.hand.len() * 8 + original.table.len() * 4;
        assert!(shown.contains(&format!("samples.{format}: {messages} rows")), "{shown}");
        assert!(shown.contains(&format!("contacts.{format}: 1500 rows (30 contacts)")), "{shown}");

        let back = scratch(&format!("imported-{format}"));
        let output = run(feel()
            .args(["import", "contacts"])
            .arg(tables.join(format!("contacts.{format}")))
            .arg("--out")
            .arg(&back));
        assert!(output.status.success(), "{}", text(&output.stderr));
        let imported = Recording::open(&back.join("box1/session-07.mcap")).unwrap();
        assert!(imported.problems.is_empty(), "{:?}", imported.problems);
        // A table carries no table x/y/z: no pose, so no NaN transforms either.
        assert!(!imported.topics.contains_key("/tf"), "{:?}", imported.topics.keys());
        assert!(imported.topics.contains_key("/robot_description"));
        assert_eq!(imported.meta.object, "box1");
        assert_eq!(imported.contacts.len(), 30);
        for (a, b) in original.contacts.iter().zip(&imported.contacts) {
            assert_eq!(a.matrix, b.matrix, "{format}: contact {} changed", a.contact_index);
            assert_eq!(
                (a.location, a.start_nanos, a.end_nanos, a.finger_stop),
                (b.location, b.start_nanos, b.end_nanos, b.finger_stop)
            );
        }
    }

    // The paper's layout: one CSV matrix per contact, location in the file name.
    let folder = scratch("matrices/ball2/session-04");
    std::fs::create_dir_all(&folder).unwrap();
    for contact in &original.contacts[..5] {
        let rows: Vec<String> = contact
            .matrix
            .rows()
            .map(|r| r.iter().map(|v| format!("{v:?}")).collect::<Vec<_>>().join(","))
            .collect();
        let body = format!("f1,f2,f3,spread,yaw\n{}\n", rows.join("\n"));
        std::fs::write(folder.join(format!("contact-{:02}.csv", contact.location)), body).unwrap();
    }
    let out = scratch("from-matrices.mcap");
    let output = run(feel().args(["import", "matrices"]).arg(&folder).arg("--out").arg(&out));
    assert!(output.status.success(), "{}", text(&output.stderr));
    let imported = Recording::open(&out).unwrap();
    assert_eq!((imported.meta.object.as_str(), imported.meta.session), ("ball2", 4));
    assert_eq!(imported.contacts.len(), 5);
    for (a, b) in original.contacts.iter().zip(&imported.contacts) {
        assert_eq!(a.matrix, b.matrix);
        assert_eq!(a.location, b.location);
    }
    // Imported sessions train like any other.
    let model = scratch("imported.feel");
    let output = run(feel().arg("train").arg(&out).args(["--train-sessions", "4", "--out"]).arg(&model));
    assert!(output.status.success(), "{}", text(&output.stderr));
}

#[test]
fn import_refuses_bad_tables_and_matrices() {
    let bad = scratch("bad-matrices/box2/session-01");
    std::fs::create_dir_all(&bad).unwrap();
    std::fs::write(bad.join("loc-03.csv"), "1,2,3,4,5\n1,2,3,4\n").unwrap();
    let output = run(feel().args(["import", "matrices"]).arg(&bad).arg("--out").arg(scratch("never.mcap")));
    assert_eq!(output.status.code(), Some(1));
    let err = text(&output.stderr);
    assert!(err.contains("loc-03.csv:2") && err.contains("4 columns, expected 5"), "{err}");
    assert_no_panic(&output);

    let table = scratch("not-contacts.csv");
    std::fs::write(&table, "a,b\n1,2\n").unwrap();
    let output = run(feel().args(["import", "contacts"]).arg(&table).arg("--out").arg(scratch("never")));
    assert_eq!(output.status.code(), Some(1));
    let err = text(&output.stderr);
    assert!(err.contains("not-contacts.csv") && err.contains("no column 'session'"), "{err}");
    assert_no_panic(&output);
}

/// A YARP dump of a hand at 100 Hz (degrees) and a contact port marking two
/// hold windows, as yarpdatadumper writes them.
fn yarp_dump(dir: &Path) -> (PathBuf, PathBuf) {
    let (joints, contacts) = (dir.join("hand"), dir.join("contacts"));
    for d in [&joints, &contacts] {
        std::fs::create_dir_all(d).unwrap();
    }
    std::fs::write(joints.join("info.log"), "Type: Bottle;\n[1700000000.0] /bh8/state:o [connected]\n")
        .unwrap();
    std::fs::write(
        contacts.join("info.log"),
        "Type: Bottle;\n[1700000000.0] /explore/contact:o [connected]\n",
    )
    .unwrap();
    let mut data = String::new();
    // 4 s of samples: value columns spread, f1, f2, f3, (unused), yaw — out of order on purpose.
    for i in 0..400u32 {
        let t = 1_700_000_000.0 + f64::from(i) * 0.01;
        let v = f64::from(i);
        data.push_str(&format!(
            "{i} {t:.6} ({:.3} {:.3} {:.3} {:.3}) 7 {:.3}\n",
            v * 0.1,
            v,
            v + 0.5,
            v + 0.25,
            v * 0.01
        ));
    }
    std::fs::write(joints.join("data.log"), data).unwrap();
    std::fs::write(
        contacts.join("data.log"),
        "0 1700000000.500000 3 start\n1 1700000001.500000 3 end\n2 1700000002.000000 4 0\n3 1700000003.000000 4 1\n",
    )
    .unwrap();
    (joints, contacts)
}

#[test]
fn yarp_dumps_import_as_sessions() {
    let (joints, contacts) = yarp_dump(&scratch("yarp"));
    let import = |out: &Path| {
        run(feel()
            .args(["import", "yarp"])
            .arg(&joints)
            .arg("--contacts")
            .arg(&contacts)
            .args([
                "--columns",
                "f1=1,f2=2,f3=3,spread=0,yaw=5",
                "--object",
                "ball2",
                "--session",
                "4",
                "--out",
            ])
            .arg(out))
    };
    let out = scratch("yarp.mcap");
    let output = import(&out);
    assert!(output.status.success(), "{}", text(&output.stderr));
    assert!(
        text(&output.stdout).contains("2 contacts from 400 joint samples at 100 Hz"),
        "{}",
        text(&output.stdout)
    );
    let recording = Recording::open(&out).unwrap();
    assert_eq!((recording.meta.object.as_str(), recording.meta.session), ("ball2", 4));
    assert!(recording.meta.rig_params["source"].contains("/bh8/state:o"), "{:?}", recording.meta.rig_params);
    assert_eq!(recording.contacts.len(), 2);
    let c = &recording.contacts[0];
    assert_eq!((c.location, c.matrix.samples()), (3, 50));
    // Window 0.5–1.5 s holds samples 50..=150 (101); row k is sample 50 + floor(k·101/50).
    let deg = std::f64::consts::PI / 180.0;
    for (k, row) in c.matrix.rows().enumerate() {
        let i = f64::from(50 + (k as u32 * 101) / 50);
        let expected = [i * deg, (i + 0.5) * deg, (i + 0.25) * deg, i * 0.1 * deg, i * 0.01 * deg];
        for (got, want) in row.iter().zip(expected) {
            assert!((got - want).abs() < 1e-12, "row {k}: {row:?} vs {expected:?}");
        }
    }
    assert_eq!(recording.contacts[1].location, 4);
    // Every line of the dump is kept, each value as dumped.
    assert_eq!((recording.hand_topic.as_str(), recording.hand.len()), ("/yarp/joints", 400));
    assert_eq!(recording.hand.names.len(), 6);
    assert_eq!(recording.hand.position(120, 1), 120.0);
    assert!(recording.meta.extra["import.source_blake3"].len() == 64);
    // An imported session trains like any other (one class, though: just check it reads).
    let info = run(feel().arg("info").arg(&out));
    assert_eq!(info.status.code(), Some(0), "{}", text(&info.stderr));

    // Bad dumps name the file and line.
    std::fs::write(contacts.join("data.log"), "0 1700000000.5 3 start\n1 1700000000.6 3 end\n").unwrap();
    let output = import(&scratch("yarp-bad.mcap"));
    assert_eq!(output.status.code(), Some(1));
    assert!(
        text(&output.stderr).contains("fewer than the protocol's 50 (--samples 50)"),
        "{}",
        text(&output.stderr)
    );
    std::fs::write(joints.join("data.log"), "0 1700000000.0 1 2 3\n").unwrap();
    let output = import(&scratch("yarp-bad.mcap"));
    assert_eq!(output.status.code(), Some(1));
    let err = text(&output.stderr);
    assert!(err.contains("hand/data.log:1") && err.contains("no value column 3 (the line has 3)"), "{err}");
    // A line that cannot be read costs the hold it falls in, named; the rest is imported.
    let (joints, contacts) = yarp_dump(&scratch("yarp-one-bad-line"));
    let data = std::fs::read_to_string(joints.join("data.log")).unwrap();
    let mut lines: Vec<&str> = data.lines().collect();
    lines[120] = "not-a-counter 1.0 2";
    std::fs::write(joints.join("data.log"), lines.join("\n")).unwrap();
    let out = scratch("yarp-one-bad-line.mcap");
    let output = run(feel()
        .args(["import", "yarp"])
        .arg(&joints)
        .arg("--contacts")
        .arg(&contacts)
        .args(["--columns", "f1=1,f2=2,f3=3,spread=0,yaw=5", "--object", "ball2", "--session", "4", "--out"])
        .arg(&out));
    let err = text(&output.stderr);
    assert_eq!(output.status.code(), Some(0), "{err}");
    assert!(
        err.contains("hand/data.log:121: the counter 'not-a-counter' is not a whole number: line left out"),
        "{err}"
    );
    assert!(
        err.contains("the hold window 0")
            && err.contains("holds line 121")
            && err.contains("contact left out"),
        "{err}"
    );
    assert_eq!(Recording::open(&out).unwrap().contacts.len(), 1);
    assert_no_panic(&output);
}

#[test]
fn rosbag_import_by_markers_and_by_joints() {
    let source = reference_recordings().join("box1/session-07.mcap");
    let original = Recording::open(&source).unwrap();
    // A feel recording is a rosbag2 MCAP file: its own markers give the
    // windows, and every hold sample comes back unchanged.
    let by_markers = scratch("rosbag-markers");
    let output = run(feel()
        .args(["import", "rosbag"])
        .arg(&source)
        .args(["--object", "box1", "--session", "7", "--out"])
        .arg(&by_markers));
    assert!(output.status.success(), "{}", text(&output.stderr));
    assert!(
        text(&output.stdout).contains("30 contacts (mcap storage, segmented by markers"),
        "{}",
        text(&output.stdout)
    );
    let imported = Recording::open(&by_markers.join("box1/session-07.mcap")).unwrap();
    assert!(imported.problems.is_empty(), "{:?}", imported.problems);
    assert_eq!(imported.meta.rig_kind, "import");
    assert_eq!(imported.meta.extra.get("import.segment").map(String::as_str), Some("markers"));
    assert_eq!(imported.meta.extra.get("import.source_blake3").map(String::len), Some(64));
    for (a, b) in original.contacts.iter().zip(&imported.contacts) {
        assert_eq!((a.location, &a.matrix, a.finger_stop), (b.location, &b.matrix, b.finger_stop));
    }
    // The joints alone find the same 30 holds, at the same locations.
    let by_joints = scratch("rosbag-joints");
    let output = run(feel()
        .args(["import", "rosbag"])
        .arg(&source)
        .args(["--object", "box1", "--session", "7", "--segment", "joints", "-o"])
        .arg(&by_joints));
    assert!(output.status.success(), "{}", text(&output.stderr));
    let imported = Recording::open(&by_joints.join("box1/session-07.mcap")).unwrap();
    assert_eq!(imported.contacts.len(), 30);
    for (a, b) in original.contacts.iter().zip(&imported.contacts) {
        assert_eq!(a.location, b.location);
        // From the last finger's stop (a few samples before the hold) to the hold's end.
        assert!(
            b.start_nanos <= a.start_nanos && a.start_nanos - b.start_nanos <= 100_000_000,
            "{a:?} {b:?}"
        );
        assert!(b.end_nanos.abs_diff(a.end_nanos) <= 20_000_000, "{} vs {}", b.end_nanos, a.end_nanos);
    }
    // The output exists now: refused without --force.
    let again = run(feel()
        .args(["import", "rosbag"])
        .arg(&source)
        .args(["--object", "box1", "--session", "7", "--out"])
        .arg(&by_markers));
    assert_eq!(again.status.code(), Some(1));
    assert!(text(&again.stderr).contains("exists; give --force"), "{}", text(&again.stderr));
}

#[test]
fn rosbag_import_names_what_is_missing() {
    let source = reference_recordings().join("box1/session-07.mcap");
    let import = |extra: &[&str]| {
        let output = run(feel()
            .args(["import", "rosbag"])
            .arg(&source)
            .args(["--out"])
            .arg(scratch("rosbag-never"))
            .args(extra));
        assert_no_panic(&output);
        output
    };
    let output = import(&["--object", "box1", "--session", "7", "--hand-topic", "/barrett/joint_states"]);
    assert_eq!(output.status.code(), Some(1));
    let err = text(&output.stderr);
    assert!(err.contains("session-07.mcap") && err.contains("no topic /barrett/joint_states"), "{err}");
    assert!(err.contains("/hand/joint_states"), "the topics it has are listed: {err}");
    let output = import(&["--object", "box1", "--session", "7", "--joints", "f1=knuckle,f2=b,f3=c,spread=d"]);
    assert_eq!(output.status.code(), Some(1));
    let err = text(&output.stderr);
    assert!(err.contains("topic /hand/joint_states: no joint 'knuckle' in its messages"), "{err}");
    assert!(err.contains("bh_j12_joint"), "the joints it has are listed: {err}");
    // Usage: exit 2.
    for bad in [
        &["--object", "box1", "--session", "7", "--samples", "0"][..],
        &["--object", "box1", "--session", "7", "--yaw", "table_yaw"],
        &["--object", "box1", "--session", "7", "--joints", "f1=a"],
        &["--object", "../box1", "--session", "7"],
        &[],
    ] {
        let output = import(bad);
        assert!(matches!(output.status.code(), Some(1 | 2)), "{bad:?}: {:?}", output.status);
        assert!(!text(&output.stderr).is_empty());
    }
    assert_eq!(import(&["--object", "box1", "--session", "7", "--samples", "0"]).status.code(), Some(2));
    let err = text(&import(&["--object", "../box1", "--session", "7"]).stderr);
    assert!(err.contains("object label '../box1'"), "{err}");
    // Labels that do not name the bag.
    let labels = scratch("labels.csv");
    std::fs::write(&labels, "bag,object,session\nother.mcap,box1,7\n").unwrap();
    let err = text(&import(&["--labels", labels.to_str().unwrap()]).stderr);
    assert!(err.contains("labels.csv: no row for the bag"), "{err}");
    std::fs::write(&labels, "bag,object,session\nsession-07.mcap,box1,7.5\n").unwrap();
    let err = text(&import(&["--labels", labels.to_str().unwrap()]).stderr);
    assert!(err.contains("labels.csv:2: session '7.5' is not a whole number"), "{err}");
}

fn free_port() -> u16 {
    std::net::TcpListener::bind("127.0.0.1:0").unwrap().local_addr().unwrap().port()
}

/// `feel rig serve` on a free loopback port, killed when dropped.
struct Served(std::process::Child, String);

impl Served {
    fn start(object: &str, session: u32) -> Served {
        Served::with_rig_file(object, session, None)
    }

    fn with_rig_file(object: &str, session: u32, rig: Option<&Path>) -> Served {
        Served::hand(object, session, rig, "bh8")
    }

    fn hand(object: &str, session: u32, rig: Option<&Path>, hand: &str) -> Served {
        let endpoint = format!("tcp/127.0.0.1:{}", free_port());
        let mut command = feel();
        command.args(["rig", "serve", "--hand", hand]);
        command.args(["--object", object, "--session", &session.to_string(), "--zenoh-listen", &endpoint]);
        if let Some(rig) = rig {
            command.arg("--rig-config").arg(rig);
        }
        let child = command.stdout(Stdio::null()).stderr(Stdio::piped()).spawn().unwrap();
        Served(child, endpoint)
    }
}

impl Drop for Served {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

#[test]
fn ros2_rig_records_against_the_served_simulator() {
    let served = Served::start("box1", 7);
    let out = scratch("ros2-box1-07.mcap");
    let output = run(feel()
        .args(["record", "--rig", "ros2", "--zenoh-connect", &served.1])
        .args(["--object", "box1", "--session", "7", "--out"])
        .arg(&out));
    assert!(output.status.success(), "{}", text(&output.stderr));
    let recording = Recording::open(&out).unwrap();
    assert!(recording.problems.is_empty(), "{:?}", recording.problems);
    assert_eq!(recording.meta.rig_kind, "ros2");
    assert_eq!(recording.contacts.len(), 30);
    for (i, contact) in recording.contacts.iter().enumerate() {
        assert_eq!((contact.location, contact.matrix.samples()), (i, 50));
        // The wrist is at the location's yaw; fingers pressed on the box.
        assert!((contact.matrix.row(0)[4] - contact.wrist_yaw_rad).abs() < 0.01);
        assert!(
            contact.finger_stop.iter().all(|s| *s == feel_rig::FingerStop::ForceThreshold),
            "{:?}",
            contact.finger_stop
        );
    }
    // It trains and classifies like any session.
    let model = scratch("ros2.feel");
    let output = run(feel().arg("train").arg(&out).args(["--train-sessions", "7", "--out"]).arg(&model));
    assert!(output.status.success(), "{}", text(&output.stderr));
    // Against the reference model, its contacts score like the simulator's own
    // session of the same object and noise.
    let reference = scratch("reference-for-ros2.feel");
    let output = run(feel().arg("train").arg(reference_recordings()).arg("--out").arg(&reference));
    assert!(output.status.success(), "{}", text(&output.stderr));
    let accuracy = |session: &Path| {
        let classified = run(feel().arg("classify").arg(&reference).arg(session));
        let shown = text(&classified.stdout);
        assert!(classified.status.success(), "{}{}", shown, text(&classified.stderr));
        let value =
            shown.split("single-contact accuracy: ").nth(1).and_then(|r| r.split(' ').next()).unwrap();
        value.parse::<f64>().unwrap()
    };
    let (live, simulated) = (accuracy(&out), accuracy(&reference_recordings().join("box1/session-07.mcap")));
    assert!((live - simulated).abs() <= 30.0, "ROS 2 session {live} % vs simulator session {simulated} %");

    // Live exploration on the ROS 2 rig, its decisions verified afterwards.
    let live = scratch("ros2-live.mcap");
    let output = run(feel()
        .args(["explore", "--rig", "ros2", "--zenoh-connect", &served.1, "--model"])
        .arg(&reference)
        .args(["--object", "box1", "--policy", "novelty", "--threshold", "0.9", "--out"])
        .arg(&live));
    assert!(output.status.success(), "{}", text(&output.stderr));
    let explored = Recording::open(&live).unwrap();
    assert_eq!(explored.meta.rig_kind, "ros2");
    assert!(!explored.decisions.is_empty() && explored.decisions.last().unwrap().done);
    let output = run(feel().args(["replay", "--model"]).arg(&reference).arg("--verify").arg(&live));
    assert!(output.status.success(), "{}{}", text(&output.stdout), text(&output.stderr));
}

#[test]
fn a_real_rig_records_any_object_under_the_rig_files_names_and_protocol() {
    // A lab's rig file: its own table joint names and its own protocol.
    let rig = scratch("lab-rig.toml");
    std::fs::write(
        &rig,
        "[table]\njoints = [\"x\", \"y\", \"z\", \"yaw\"]\n\n[protocol]\nlocations = 10\nlocation_step_deg = 36.0\nsamples_per_contact = 20\n",
    )
    .unwrap();
    let rig_args = |command: &mut Command, served: &Served| {
        command.args(["--rig", "ros2", "--rig-config"]).arg(&rig).args(["--zenoh-connect", &served.1]);
    };
    let data = scratch("lab-world");
    // The simulator has its six objects; a real rig records any label.
    let output =
        run(feel().args(["record", "--object", "mug", "--session", "1", "--out"]).arg(data.join("x.mcap")));
    let err = text(&output.stderr);
    assert_eq!(output.status.code(), Some(2), "{err}");
    assert!(
        err.contains("the simulator has") && err.contains("a real rig (--rig ros2) records any label"),
        "{err}"
    );
    for (label, object) in [("mug", "box1"), ("cup", "ball1")] {
        for session in [1, 2] {
            let served = Served::with_rig_file(object, session, Some(&rig));
            let out = data.join(label).join(format!("session-{session:02}.mcap"));
            let mut command = feel();
            command.arg("record");
            rig_args(&mut command, &served);
            let output =
                run(command.args(["--object", label, "--session", &session.to_string(), "--out"]).arg(&out));
            assert!(output.status.success(), "{}", text(&output.stderr));
            let recording = Recording::open(&out).unwrap();
            assert!(recording.problems.is_empty(), "{:?}", recording.problems);
            assert_eq!(recording.meta.object, label);
            assert_eq!(recording.meta.protocol.locations, 10);
            assert_eq!(recording.meta.protocol.samples_per_contact, 20);
            assert_eq!(recording.contacts.len(), 10);
            for contact in &recording.contacts {
                assert_eq!(contact.matrix.samples(), 20);
                assert!(
                    (contact.matrix.row(0)[4] - (contact.location as f64 * 36f64).to_radians()).abs() < 0.01
                );
            }
        }
    }
    let model = scratch("lab-world.feel");
    let output = run(feel().arg("train").arg(&data).args(["--train-sessions", "1", "--out"]).arg(&model));
    assert!(output.status.success(), "{}", text(&output.stderr));
    // The model's protocol is the lab's: the simulator's paper protocol is refused, naming both.
    let output = run(feel()
        .args(["explore", "--model"])
        .arg(&model)
        .args(["--object", "cup", "--policy", "novelty", "--out"])
        .arg(scratch("lab-world-sim.mcap")));
    let err = text(&output.stderr);
    assert!(!output.status.success(), "{err}");
    assert!(err.contains("10 locations 36° apart") && err.contains("30 locations 12° apart"), "{err}");
    // Live on the lab's rig, and verified afterwards.
    let served = Served::with_rig_file("box1", 3, Some(&rig));
    let live = scratch("lab-world-live.mcap");
    let mut command = feel();
    command.arg("explore");
    rig_args(&mut command, &served);
    let output = run(command
        .arg("--model")
        .arg(&model)
        .args(["--object", "mug", "--policy", "novelty", "--threshold", "0.9", "--out"])
        .arg(&live));
    assert!(output.status.success(), "{}", text(&output.stderr));
    let explored = Recording::open(&live).unwrap();
    assert_eq!((explored.meta.object.as_str(), explored.meta.protocol.locations), ("mug", 10));
    assert!(explored.decisions.last().is_some_and(|d| d.done));
    let output = run(feel().args(["replay", "--model"]).arg(&model).arg("--verify").arg(&live));
    assert!(output.status.success(), "{}{}", text(&output.stdout), text(&output.stderr));
    // classify names a class without test contacts instead of a 0.0 % error.
    let output = run(feel().arg("classify").arg(&model).arg(data.join("mug")));
    let shown = text(&output.stdout);
    assert!(output.status.success(), "{shown}{}", text(&output.stderr));
    assert!(
        shown.lines().any(|l| l.trim_start().starts_with("cup") && l.contains("no test contacts")),
        "{shown}"
    );
}

#[test]
fn ros2_rig_faults_are_clear_and_keep_what_was_recorded() {
    // The driver stops publishing part way: the completed contacts stay, exit 3.
    let mut served = Served::start("ball1", 2);
    let out = scratch("ros2-killed.mcap");
    let record = feel()
        .args(["record", "--rig", "ros2", "--zenoh-connect", &served.1])
        .args(["--object", "ball1", "--session", "2", "--out"])
        .arg(&out)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let started = Instant::now();
    while Recording::open(&out).map_or(0, |r| r.contacts.len()) < 3
        && started.elapsed() < Duration::from_secs(120)
    {
        std::thread::sleep(Duration::from_millis(50));
    }
    served.0.kill().unwrap();
    let output = record.wait_with_output().unwrap();
    let err = text(&output.stderr);
    assert_eq!(output.status.code(), Some(3), "{err}");
    assert!(
        err.contains("no joint state on /hand/joint_states") && err.contains("stopped publishing"),
        "{err}"
    );
    let recording = Recording::open(&out).unwrap();
    assert!(recording.finished);
    assert!(recording.contacts.len() >= 3, "{}", recording.contacts.len());

    // Joint names the rig file does not know: the error lists what the topic has.
    let served = Served::start("ball1", 2);
    let rig = scratch("wrong-joints.toml");
    std::fs::write(&rig, "[hand]\nfingers = [\"knuckle_1\", \"knuckle_2\", \"knuckle_3\"]\n").unwrap();
    let output = run(feel()
        .args(["record", "--rig", "ros2", "--rig-config"])
        .arg(&rig)
        .args(["--zenoh-connect", &served.1, "--object", "ball1", "--session", "2", "--out"])
        .arg(scratch("never-ros2.mcap")));
    let err = text(&output.stderr);
    assert_eq!(output.status.code(), Some(1), "{err}");
    assert!(err.contains("not 'knuckle_1' that the rig file names") && err.contains("bh_j12_joint"), "{err}");
    assert_eq!(err.matches("not 'knuckle_1'").count(), 1, "said once: {err}");
    // Not one contact completed: no file is left to look like a session.
    assert!(err.contains("no file was left") && !scratch("never-ros2.mcap").exists(), "{err}");
    assert_no_panic(&output);
    // A threshold no finger reaches: every finger closes to its travel limit.
    let rig = scratch("never-touches.toml");
    std::fs::write(&rig, "[hand]\nforce_threshold = 1e12\n").unwrap();
    let out = scratch("ros2-travel.mcap");
    let served = Served::start("ball1", 2);
    let mut record = feel()
        .args(["record", "--rig", "ros2", "--rig-config"])
        .arg(&rig)
        .args(["--zenoh-connect", &served.1, "--object", "ball1", "--session", "2", "--out"])
        .arg(&out)
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let started = Instant::now();
    while Recording::open(&out).map_or(0, |r| r.contacts.len()) < 2
        && started.elapsed() < Duration::from_secs(120)
    {
        std::thread::sleep(Duration::from_millis(50));
    }
    record.kill().unwrap();
    let _ = record.wait();
    let recording = Recording::open(&out).unwrap();
    assert!(recording.contacts.len() >= 2);
    for contact in &recording.contacts {
        assert_eq!(contact.finger_stop, [feel_rig::FingerStop::TravelLimit; 3]);
    }
    drop(served);
    // ROS 2 options without the ROS 2 rig are a usage error.
    let output = run(feel()
        .args(["record", "--zenoh-connect", "tcp/127.0.0.1:1", "--object", "box1", "--session", "1", "--out"])
        .arg(scratch("never.mcap")));
    assert_eq!(output.status.code(), Some(2));
    // Over rcl the ROS 2 environment chooses the middleware: no Zenoh endpoints.
    let output = run(feel()
        .args(["record", "--rig", "rcl", "--zenoh-connect", "tcp/127.0.0.1:1", "--object", "box1"])
        .args(["--session", "1", "--out"])
        .arg(scratch("never.mcap")));
    assert_eq!(output.status.code(), Some(2));
    assert!(text(&output.stderr).contains("--zenoh-* go with --rig ros2"), "{}", text(&output.stderr));
}

#[test]
fn a_feel_built_without_rcl_says_how_to_get_the_rcl_rig() {
    if cfg!(feature = "rcl") {
        // With rcl these would start DDS nodes: those run only inside
        // tests/ros2's private network namespace.
        return;
    }
    let out = scratch("never-rcl.mcap");
    let record = ["record", "--rig", "rcl", "--object", "box1", "--session", "1", "--out"];
    let serve = ["rig", "serve", "--middleware", "rcl", "--object", "box1", "--samples", "10"];
    for output in [run(feel().args(record).arg(&out)), run(feel().args(serve))] {
        let err = text(&output.stderr);
        assert_eq!(output.status.code(), Some(2), "{err}");
        assert!(err.contains("built without rcl") && err.contains("--features rcl"), "{err}");
    }
    assert!(!out.exists());
}

#[test]
fn the_simulators_clock_starts_where_it_is_told() {
    let out = scratch("stamp-base.mcap");
    let output = run(feel()
        .args(["record", "--object", "ball1", "--session", "1", "--stamp-base", "1765000000", "--out"])
        .arg(&out));
    assert!(output.status.success(), "{}", text(&output.stderr));
    let recording = Recording::open(&out).unwrap();
    assert_eq!(recording.hand.stamps_nanos[0], 1_765_000_000_000_000_000);
    assert_eq!(
        recording.meta.extra.get("record.stamp_base_nanos").map(String::as_str),
        Some("1765000000000000000")
    );
    let info = text(&run(feel().arg("info").arg(&out)).stdout);
    assert!(info.contains("2025-12-06T05:46:40.000Z to 2025-12-06T05:48:1"), "{info}");
    // The reference recordings start at the epoch.
    let info = text(&run(feel().arg("info").arg(reference_recordings().join("box1/session-07.mcap"))).stdout);
    assert!(info.contains("1970-01-01T00:00:00.000Z to 1970-01-01T00:01:"), "{info}");
    let output = run(feel()
        .args(["record", "--object", "ball1", "--session", "1", "--stamp-base", "99999999999", "--out"])
        .arg(scratch("never.mcap")));
    assert_eq!(output.status.code(), Some(2));
}

/// Offsets of the top-level chunk records of a finished file.
fn chunk_offsets(bytes: &[u8]) -> Vec<usize> {
    let (mut at, mut out) = (8, Vec::new());
    while at + 9 <= bytes.len() {
        let len = u64::from_le_bytes(bytes[at + 1..at + 9].try_into().unwrap()) as usize;
        match bytes[at] {
            0x06 => out.push(at),
            0x0F => break,
            _ => {}
        }
        at += 9 + len;
    }
    out
}

/// A corpus of damaged recordings and live sessions, each through every
/// command that reads them: none panics, each names the file, exit codes as
/// documented (1 refused, 3 read in part).
#[test]
fn damaged_files_through_every_reader() {
    let dir = scratch("corpus");
    std::fs::create_dir_all(&dir).unwrap();
    let set = small_set();
    let plain = std::fs::read(set.join("box1/session-01.mcap")).unwrap();
    let model = scratch("corpus-model.feel");
    let output = run(feel().arg("train").arg(&set).args(["--train-sessions", "1", "--out"]).arg(&model));
    assert!(output.status.success(), "{}", text(&output.stderr));
    let live_path = scratch("corpus-live.mcap");
    let output = run(feel()
        .args(["explore", "--model"])
        .arg(&model)
        .args(["--object", "box1", "--policy", "novelty", "--threshold", "0.9", "--out"])
        .arg(&live_path));
    assert!(output.status.success(), "{}", text(&output.stderr));
    let live = std::fs::read(&live_path).unwrap();

    let mut corpus: Vec<(String, Vec<u8>, bool)> = Vec::new(); // (name, bytes, is a live session)
    for (source, bytes, is_live) in [("plain", &plain, false), ("live", &live, true)] {
        let chunks = chunk_offsets(bytes);
        let mut flip = |name: &str, at: usize| {
            let mut b = bytes.clone();
            b[at] ^= 0x20;
            corpus.push((format!("{source}-{name}.mcap"), b, is_live));
        };
        // Declarations, the robot description's, the description: contact k is chunk k + 3.
        let contact = |k: usize| chunks[k + 3];
        flip("chunk-bit", contact(1) + 80);
        flip("metadata-bit", bytes.windows(4).position(|w| w == b"box1").unwrap() + 2);
        let mut b = bytes.clone();
        b[contact(2) + 1..contact(2) + 9].copy_from_slice(&u64::MAX.to_le_bytes());
        corpus.push((format!("{source}-length.mcap"), b, is_live));
        let mut b = bytes.clone();
        b[contact(0) + 9 + 16..contact(0) + 9 + 24].copy_from_slice(&(1u64 << 62).to_le_bytes());
        corpus.push((format!("{source}-uncompressed-size.mcap"), b, is_live));
        corpus.push((format!("{source}-cut.mcap"), bytes[..contact(3) + 100].to_vec(), is_live));
        corpus.push((format!("{source}-cut-header.mcap"), bytes[..12].to_vec(), is_live));
        corpus.push((format!("{source}-empty.mcap"), Vec::new(), is_live));
    }
    for (name, bytes, _) in &corpus {
        std::fs::write(dir.join(name), bytes).unwrap();
    }
    let check = |output: &Output, name: &str, allowed: &[i32]| {
        assert_no_panic(output);
        let code = output.status.code();
        assert!(
            code.is_some_and(|c| allowed.contains(&c)),
            "{name}: exit {code:?}: {}",
            text(&output.stderr)
        );
        if code != Some(0) {
            let said = text(&output.stderr) + &text(&output.stdout);
            assert!(said.contains(name), "{name}: the file is not named: {said}");
        }
    };
    for (name, _, is_live) in &corpus {
        let path = dir.join(name);
        check(&run(feel().arg("info").arg(&path)), name, &[1, 3]);
        check(&run(feel().args(["info", "--json", "--matrices"]).arg(&path)), name, &[1, 3]);
        check(
            &run(feel()
                .arg("train")
                .arg(&path)
                .args(["--train-sessions", if *is_live { "100" } else { "1" }, "--force", "--out"])
                .arg(scratch("corpus-m.feel"))),
            name,
            &[1, 3],
        );
        check(
            &run(feel().arg("convert").arg(&path).arg("--force").arg("--out").arg(scratch("corpus-tables"))),
            name,
            &[1, 3],
        );
        check(
            &run(feel()
                .args(["import", "rosbag"])
                .arg(&path)
                .args(["--object", "box1", "--session", "1", "--force", "--out"])
                .arg(scratch("corpus-bag"))),
            name,
            &[1, 3],
        );
        let recovered = scratch(&format!("recovered-{name}"));
        let output = run(feel().arg("recover").arg(&path).arg("--force").arg("--out").arg(&recovered));
        check(&output, name, &[0, 1, 3]);
        if output.status.code() == Some(3) {
            // What was recovered reads clean.
            let info = run(feel().arg("info").arg(&recovered));
            assert_eq!(info.status.code(), Some(0), "{name}: {}", text(&info.stdout));
        }
        if *is_live {
            check(
                &run(feel().args(["replay", "--model"]).arg(&model).arg("--verify").arg(&path)),
                name,
                &[1, 3],
            );
            check(
                &run(feel()
                    .arg("report")
                    .arg(&path)
                    .arg("--force")
                    .arg("--out")
                    .arg(scratch("corpus-report"))),
                name,
                &[0, 1, 3],
            );
        }
    }
}

#[test]
fn outputs_are_never_half_written_or_silently_replaced() {
    let set = small_set();
    let model = scratch("outputs-model.feel");
    let train = |extra: &[&str]| {
        run(feel().arg("train").arg(&set).args(["--train-sessions", "1", "--out"]).arg(&model).args(extra))
    };
    assert!(train(&[]).status.success());
    let again = train(&[]);
    assert_eq!(again.status.code(), Some(1));
    assert!(text(&again.stderr).contains("exists; give --force"), "{}", text(&again.stderr));
    assert!(train(&["--force"]).status.success());
    // A failure late in the run leaves nothing behind.
    let never = scratch("never-model.feel");
    let output = run(feel().arg("train").arg(&set).args(["--train-sessions", "99", "--out"]).arg(&never));
    assert_eq!(output.status.code(), Some(1));
    assert!(!never.exists());
    assert!(!scratch(".never-model.feel.partial").exists());
    // The same recording twice would count twice.
    let output = run(feel().arg("train").arg(&set).arg(&set).arg("--out").arg(scratch("twice.feel")));
    assert_eq!(output.status.code(), Some(1));
    assert!(text(&output.stderr).contains("same recording"), "{}", text(&output.stderr));
    // Several episodes need a folder.
    let output = run(feel()
        .args(["explore", "--model"])
        .arg(&model)
        .args(["--object", "box1", "--object", "ball1", "--policy", "passive", "--out"])
        .arg(scratch("two.mcap")));
    assert_eq!(output.status.code(), Some(2), "{}", text(&output.stderr));
    assert!(!scratch("two.mcap").exists());
    // Numeric options out of bounds are usage errors.
    for args in [
        &["--bins", "10000000000"][..],
        &["--smoothing-taps", "1000000000000"],
        &["--bins", "100000", "--smoothing-taps", "100000"],
    ] {
        let output = run(feel().arg("train").arg(&set).args(args).arg("--out").arg(scratch("bounded.feel")));
        assert_eq!(output.status.code(), Some(2), "{args:?}: {}", text(&output.stderr));
    }
    // Options whose product is a model too large to use: refused before any work.
    let output = run(feel()
        .arg("train")
        .arg(reference_recordings())
        .args(["--bins", "100000", "--out"])
        .arg(scratch("huge.feel")));
    let err = text(&output.stderr);
    assert_eq!(output.status.code(), Some(1), "{err}");
    assert!(
        err.contains("6 classes × 30 locations × 5 channels × 100000 bins") && err.contains("cells"),
        "{err}"
    );
    assert!(!scratch("huge.feel").exists());
    let output = run(feel()
        .args(["replay", "--model"])
        .arg(&model)
        .args(["--policy", "passive", "--thresholds", "0:1e-12:0.99", "--out"])
        .arg(scratch("r")));
    assert_eq!(output.status.code(), Some(2), "{}", text(&output.stderr));
    let output = run(feel()
        .args(["explore", "--model"])
        .arg(&model)
        .args(["--object", "box1", "--policy", "passive", "--cap", "0", "--out"])
        .arg(scratch("cap.mcap")));
    assert_eq!(output.status.code(), Some(2), "{}", text(&output.stderr));
    let output = run(feel()
        .args(["record", "--object", "box1", "--session", "1", "--realtime", "--speed", "1e-300", "--out"])
        .arg(scratch("slow.mcap")));
    assert_eq!(output.status.code(), Some(2), "{}", text(&output.stderr));
    let output = run(feel()
        .args(["replay", "--model"])
        .arg(&model)
        .args(["--policy", "teapot", "--out"])
        .arg(scratch("r")));
    assert_eq!(output.status.code(), Some(2), "{}", text(&output.stderr));
}

#[test]
fn two_recorders_of_one_file_the_second_is_refused() {
    let out = scratch("contended.mcap");
    let first = feel()
        .args(["record", "--object", "box2", "--session", "1", "--realtime", "--speed", "20", "--out"])
        .arg(&out)
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let started = Instant::now();
    while !out.exists() && started.elapsed() < Duration::from_secs(10) {
        std::thread::sleep(Duration::from_millis(10));
    }
    std::thread::sleep(Duration::from_millis(200));
    let second =
        run(feel().args(["record", "--object", "box2", "--session", "1", "--force", "--out"]).arg(&out));
    let mut first = first;
    first.kill().unwrap();
    let _ = first.wait();
    assert_eq!(second.status.code(), Some(1), "{}", text(&second.stderr));
    assert!(text(&second.stderr).contains("another process is writing"), "{}", text(&second.stderr));
}

#[test]
fn strict_tables_name_the_row_and_column() {
    let source = reference_recordings().join("box1/session-07.mcap");
    let tables = scratch("strict-tables");
    let output =
        run(feel().arg("convert").arg(&source).args(["--to", "csv", "--force", "--out"]).arg(&tables));
    assert!(output.status.success(), "{}", text(&output.stderr));
    let csv = std::fs::read_to_string(tables.join("contacts.csv")).unwrap();
    let header: Vec<&str> = csv.lines().next().unwrap().split(',').collect();
    let column = |name: &str| header.iter().position(|h| *h == name).unwrap();
    for (name, value, expected) in [
        ("f1", "abc", "column 'f1' row 3: \"abc\" is not a number"),
        ("session", "-1", "column 'session' row 3: -1 is out of range"),
        ("session", "1099511627776", "column 'session' row 3: 1099511627776 is out of range"),
        ("session", "3.7", "column 'session' row 3: 3.7 is not a whole number"),
        ("object", "../x", "object label '../x'"),
    ] {
        let mut lines: Vec<String> = csv.lines().map(str::to_owned).collect();
        let mut fields: Vec<String> = lines[3].split(',').map(str::to_owned).collect();
        fields[column(name)] = value.to_owned();
        lines[3] = fields.join(",");
        let bad = scratch(&format!("bad-{name}.csv"));
        std::fs::write(&bad, lines.join("\n") + "\n").unwrap();
        let output =
            run(feel().args(["import", "contacts"]).arg(&bad).arg("--out").arg(scratch("strict-out")));
        assert_eq!(output.status.code(), Some(1), "{name}={value}");
        assert!(text(&output.stderr).contains(expected), "{name}={value}: {}", text(&output.stderr));
        assert!(!scratch("x").exists() && !Path::new("/tmp/x/session-07.mcap").exists());
    }
}

#[test]
fn readings_what_where_regimes_and_the_study() {
    // Sessions 1–3 of every object; train on 1–2, test on 3; session 3 again
    // with every object rotated one location step on its base.
    let set = scratch("study-set");
    let offset = scratch("study-offset");
    let step = format!("yaw_offset_rad={}", std::f64::consts::TAU / 30.0);
    for object in ["triangle", "cylinder", "ball1", "ball2", "box1", "box2"] {
        for session in 1..=3 {
            let output = record(object, session, &set.join(format!("{object}-{session}.mcap")));
            assert!(output.status.success(), "{}", text(&output.stderr));
        }
        let out = offset.join(format!("{object}-3.mcap"));
        let output = run(feel()
            .args(["record", "--object", object, "--session", "3", "--sim", &step, "--out"])
            .arg(&out));
        assert!(output.status.success(), "{}", text(&output.stderr));
        let meta = Recording::open(&out).unwrap().meta;
        assert_eq!(meta.rig_params["yaw_offset_rad"].parse::<f64>().unwrap(), std::f64::consts::TAU / 30.0);
    }
    // The default regime records no offset parameter at all.
    assert!(
        !Recording::open(&set.join("box1-3.mcap")).unwrap().meta.rig_params.contains_key("yaw_offset_rad")
    );
    let bad = run(feel()
        .args(["record", "--object", "box1", "--session", "1", "--sim", "no_such=1", "--out"])
        .arg(scratch("x.mcap")));
    assert_eq!(bad.status.code(), Some(2), "{}", text(&bad.stderr));
    assert!(text(&bad.stderr).contains("unknown sim parameter 'no_such'"), "{}", text(&bad.stderr));

    let model = scratch("study.feel");
    let output = run(feel().arg("train").arg(&set).args(["--train-sessions", "1-2", "--out"]).arg(&model));
    assert!(output.status.success(), "{}", text(&output.stderr));

    // A reading, what-where perception and draws without replacement, twice
    // with different thread counts: identical bytes, options recorded.
    let replay = |out: &Path, threads: &str| {
        run(feel()
            .args(["replay", "--model"])
            .arg(&model)
            .args(["--policy", "all", "--thresholds", "0.5,0.99", "--repeats", "200"])
            .args(["--reading", "joint-pair", "--perception", "what-where", "--draws", "without-replacement"])
            .arg("--test-recordings")
            .arg(&offset)
            .env("RAYON_NUM_THREADS", threads)
            .arg("--out")
            .arg(out))
    };
    let (a, b) = (scratch("ww-a"), scratch("ww-b"));
    let output = replay(&a, "1");
    assert!(output.status.success(), "{}", text(&output.stderr));
    assert!(replay(&b, "2").status.success());
    for file in ["episodes.parquet", "steps.parquet", "visits.parquet", "run.json"] {
        assert_eq!(std::fs::read(a.join(file)).unwrap(), std::fs::read(b.join(file)).unwrap(), "{file}");
    }
    let run_json: serde_json::Value =
        serde_json::from_slice(&std::fs::read(a.join("run.json")).unwrap()).unwrap();
    assert_eq!(run_json["exploration"]["reading"], "joint-pair");
    assert_eq!(run_json["exploration"]["perception"], "what-where");
    assert_eq!(run_json["draws"], "without-replacement");
    assert_eq!(run_json["model_options"]["bins"], 100, "model options are a JSON object");
    assert!(
        run_json["recordings"].as_array().unwrap().iter().all(|r| r["test"] == true && r["rig"] == "sim")
    );
    let episodes = feel_tables::ReadTable::open(&a.join("episodes.parquet")).unwrap();
    let offsets = episodes.i64("yaw_offset").unwrap();
    assert_eq!(offsets.len(), 5 * 2 * 200);
    let distinct = episodes.u32("distinct_locations").unwrap();
    let contacts = episodes.u32("contacts").unwrap();
    assert!(distinct.iter().zip(&contacts).all(|(d, c)| d <= c && *d >= 1));

    // Live exploration under a reading and what-where, verified bit for bit.
    let live = scratch("ww-live.mcap");
    let output = run(feel()
        .args(["explore", "--model"])
        .arg(&model)
        .args(["--object", "triangle", "--policy", "novelty", "--threshold", "0.9"])
        .args(["--reading", "location-max", "--perception", "what-where", "--out"])
        .arg(&live));
    assert!(output.status.success(), "{}", text(&output.stderr));
    let recording = Recording::open(&live).unwrap();
    assert_eq!(recording.meta.extra["explore.reading"], "location-max");
    assert!(recording.decisions.iter().all(|d| d.reading == "location-max" && d.perception == "what-where"));
    let verify = run(feel().args(["replay", "--model"]).arg(&model).arg("--verify").arg(&live));
    assert!(verify.status.success(), "{}", text(&verify.stderr));

    // The study: 2 regimes × 2 perceptions × 2 draws × (3 + 2 policies × 4 readings).
    let study = scratch("study");
    let regime = format!("offset={}", offset.display());
    let output = run(feel()
        .args(["study", "--model"])
        .arg(&model)
        .args(["--regime", &regime, "--repeats", "60", "--out"])
        .arg(&study));
    assert!(output.status.success(), "{}", text(&output.stderr));
    let table = feel_tables::ReadTable::open(&study.join("study.parquet")).unwrap();
    assert_eq!(table.rows(), 2 * 2 * 2 * (3 + 2 * 4));
    let (policy, reading, distinct) = (
        table.str("policy").unwrap(),
        table.str("reading").unwrap(),
        table.f64("distinct_locations_mean").unwrap(),
    );
    for i in 0..table.rows() {
        if policy[i] == "familiarity" && reading[i] == "located" {
            assert_eq!(
                distinct[i], 1.0,
                "familiarity under the located reading never leaves its first location"
            );
        }
    }
    // The report says where results come from and why they differ.
    let report = scratch("study-report");
    let output = run(feel().arg("report").arg(&a).arg(&study).arg("--out").arg(&report));
    assert!(output.status.success(), "{}", text(&output.stderr));
    let summary = std::fs::read_to_string(report.join("summary.md")).unwrap();
    assert!(summary.contains("## Why results differ from the paper"), "{summary}");
    assert!(summary.contains("comes from feel's simulator"), "{summary}");
    assert!(summary.contains("In the offset regime"), "{summary}");
    assert!(!summary.contains("SPEC"), "{summary}");
}

#[test]
fn the_readmes_sample_inputs_import_as_written() {
    let examples = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples");
    let out = scratch("example-matrices.mcap");
    let output = run(feel()
        .args(["import", "matrices"])
        .arg(examples.join("data/box1/session-03"))
        .arg("--out")
        .arg(&out));
    assert!(output.status.success(), "{}", text(&output.stderr));
    let recording = Recording::open(&out).unwrap();
    assert_eq!(
        (recording.meta.object.as_str(), recording.meta.session, recording.contacts.len()),
        ("box1", 3, 30)
    );
    // The same matrices as the recording they came from, to the digits written.
    let original = Recording::open(&reference_recordings().join("box1/session-03.mcap")).unwrap();
    for (a, b) in recording.contacts.iter().zip(&original.contacts) {
        for (x, y) in a.matrix.values().iter().zip(b.matrix.values()) {
            assert!((x - y).abs() < 1e-8, "{x} vs {y}");
        }
    }
    let out = scratch("example-yarp.mcap");
    let output = run(feel()
        .args(["import", "yarp"])
        .arg(examples.join("dumps/hand"))
        .arg("--contacts")
        .arg(examples.join("dumps/contact"))
        .args(["--columns", "f1=7,f2=8,f3=9,spread=10,yaw=15", "--object", "box1", "--session", "3", "--out"])
        .arg(&out));
    assert!(output.status.success(), "{}", text(&output.stderr));
    assert_eq!(Recording::open(&out).unwrap().contacts.len(), 5);
}

#[test]
fn imports_write_all_or_nothing_and_refuse_values_that_are_not_numbers() {
    // Two bags, the second not readable: the first's session is not left behind.
    let broken = scratch("broken-bag.mcap");
    std::fs::write(&broken, b"not an MCAP file").unwrap();
    let labels = scratch("two-bags.csv");
    std::fs::write(&labels, "bag,object,session\nsession-07.mcap,box1,7\nbroken-bag.mcap,box2,8\n").unwrap();
    let out = scratch("all-or-nothing");
    let output = run(feel()
        .args(["import", "rosbag"])
        .arg(reference_recordings().join("box1/session-07.mcap"))
        .arg(&broken)
        .arg("--labels")
        .arg(&labels)
        .arg("--out")
        .arg(&out));
    let err = text(&output.stderr);
    assert_eq!(output.status.code(), Some(1), "{err}");
    assert!(err.contains("broken-bag.mcap"), "{err}");
    assert!(!out.join("box1/session-07.mcap").exists(), "the first bag's session was left behind");
    assert_no_panic(&output);
    // A matrix value that is not a number: refused, nothing written.
    let folder = scratch("nan-matrices/box1/session-03");
    std::fs::create_dir_all(&folder).unwrap();
    let examples = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples/data/box1/session-03");
    for entry in std::fs::read_dir(&examples).unwrap() {
        let entry = entry.unwrap();
        std::fs::copy(entry.path(), folder.join(entry.file_name())).unwrap();
    }
    let first = folder.join("location-00.csv");
    let text_in = std::fs::read_to_string(&first).unwrap();
    let (head, rest) = text_in.split_once(',').unwrap();
    std::fs::write(&first, format!("NaN,{rest}")).unwrap();
    assert!(head.parse::<f64>().is_ok());
    let out = scratch("nan-matrices.mcap");
    let output = run(feel().args(["import", "matrices"]).arg(&folder).arg("--out").arg(&out));
    let err = text(&output.stderr);
    assert_eq!(output.status.code(), Some(1), "{err}");
    assert!(err.contains("NaN or infinite"), "{err}");
    assert!(!out.exists(), "a file with NaN in a contact was written");
}

#[test]
fn a_temporary_left_by_a_killed_feel_is_replaced_one_in_use_is_not() {
    let out = scratch("stale-partial/model.feel");
    std::fs::create_dir_all(out.parent().unwrap()).unwrap();
    let temporary = out.with_file_name(".model.feel.partial");
    let owner = out.with_file_name(".model.feel.partial.owner");
    let train = || {
        run(feel()
            .arg("train")
            .arg(reference_recordings().join("box1"))
            .args(["--train-sessions", "1-5", "--force", "--out"])
            .arg(&out))
    };
    // Without an owner (or with a live one) the temporary is another feel's.
    std::fs::write(&temporary, b"half a model").unwrap();
    let output = train();
    assert_eq!(output.status.code(), Some(1), "{}", text(&output.stderr));
    assert!(text(&output.stderr).contains("is being written by another feel"), "{}", text(&output.stderr));
    let stat = std::fs::read_to_string("/proc/self/stat").unwrap();
    let start = stat.rsplit_once(')').unwrap().1.split_whitespace().nth(19).unwrap().to_owned();
    std::fs::write(&owner, format!("{} {start}", std::process::id())).unwrap();
    assert_eq!(train().status.code(), Some(1), "a running owner's temporary is left alone");
    // A killed feel's: its process is gone.
    let mut gone = Command::new("true").spawn().unwrap();
    gone.wait().unwrap();
    std::fs::write(&owner, format!("{} 1", gone.id())).unwrap();
    let output = train();
    assert!(output.status.success(), "{}", text(&output.stderr));
    assert!(out.is_file() && !temporary.exists() && !owner.exists());
}

/// YARP dumps of a three-channel hand (no BH8 names: `thumb`, `index`, and
/// the wrist `yaw`), one object at a time, four locations, 100 Hz, degrees:
/// a dump per session, its values set by the object and location.
fn small_hand_dump(dir: &Path, object: usize, session: u32) -> (PathBuf, PathBuf) {
    let (joints, contacts) = (dir.join("hand"), dir.join("contacts"));
    for d in [&joints, &contacts] {
        std::fs::create_dir_all(d).unwrap();
        std::fs::write(d.join("info.log"), "Type: Bottle;\n[1700000000.0] /hand/state:o [connected]\n")
            .unwrap();
    }
    let (mut data, mut marks) = (String::new(), String::new());
    let t0 = 1_700_000_000.0;
    for i in 0..1000u32 {
        let location = i / 250;
        let k = i % 250;
        // Held from sample 100 to 199 of each location's 250 (1 s of 2.5 s).
        let held = (100..200).contains(&k);
        let wobble = f64::from((i * 7 + session * 13) % 11) * 0.05;
        let (thumb, index) = match object {
            0 => (20.0 + 3.0 * f64::from(location), 40.0),
            _ => (35.0 + 2.0 * f64::from(location), 25.0),
        };
        let (thumb, index) = if held { (thumb + wobble, index - wobble) } else { (0.0, 0.0) };
        let yaw = 90.0 * f64::from(location);
        data.push_str(&format!("{i} {:.6} {thumb:.3} {index:.3} {yaw:.3}\n", t0 + f64::from(i) * 0.01));
        if k == 100 || k == 199 {
            let phase = if k == 100 { "start" } else { "end" };
            marks.push_str(&format!(
                "{} {:.6} {location} {phase}\n",
                marks.lines().count(),
                t0 + f64::from(i) * 0.01
            ));
        }
    }
    std::fs::write(joints.join("data.log"), data).unwrap();
    std::fs::write(contacts.join("data.log"), marks).unwrap();
    (joints, contacts)
}

#[test]
fn another_hand_imports_trains_replays_and_is_named_everywhere() {
    let root = scratch("small-hand");
    let set = root.join("set");
    for (object, name) in ["cup", "can"].iter().enumerate() {
        for session in 1..=3u32 {
            let (joints, contacts) =
                small_hand_dump(&root.join(format!("{name}-{session}")), object, session);
            let output = run(feel()
                .args(["import", "yarp"])
                .arg(&joints)
                .arg("--contacts")
                .arg(&contacts)
                .args(["--channels", "thumb=0,index=1,yaw=2", "--locations", "4", "--object", name])
                .args(["--session", &session.to_string(), "--out"])
                .arg(set.join(name).join(format!("session-{session:02}.mcap"))));
            assert_eq!(output.status.code(), Some(0), "{}", text(&output.stderr));
        }
    }
    let recording = Recording::open(&set.join("cup/session-01.mcap")).unwrap();
    assert_eq!(recording.meta.channels.names(), ["thumb", "index", "yaw"]);
    assert_eq!(recording.contacts.len(), 4);
    let c = &recording.contacts[2];
    assert_eq!((c.location, c.matrix.samples(), c.matrix.channels()), (2, 50, 3));
    assert!((c.matrix.row(0)[2] - 180f64.to_radians()).abs() < 1e-9);
    let info = run(feel().arg("info").arg(set.join("cup/session-01.mcap")).arg("--matrices"));
    let said = text(&info.stdout);
    assert!(
        said.contains("channels   3: thumb = /yarp/joints v0") && said.contains("(thumb, index, yaw)"),
        "{said}"
    );

    // Train on sessions 1–2, on every channel and on two of them.
    let model = root.join("hand.feelmodel");
    let output = run(feel().arg("train").arg(&set).args(["--train-sessions", "1-2", "--out"]).arg(&model));
    assert_eq!(output.status.code(), Some(0), "{}", text(&output.stderr));
    assert!(text(&output.stdout).contains("2 classes, 4 locations, 3 channels"), "{}", text(&output.stdout));
    let show = run(feel().args(["model", "show"]).arg(&model));
    let said = text(&show.stdout);
    assert!(said.contains("3 of the hand's 3: thumb, index, yaw"), "{said}");
    assert!(!said.contains(" rad"), "another hand's units are its own: {said}");
    let two = root.join("two.feelmodel");
    let output = run(feel()
        .arg("train")
        .arg(&set)
        .args(["--train-sessions", "1-2", "--channels", "index,thumb", "--out"])
        .arg(&two));
    assert_eq!(output.status.code(), Some(0), "{}", text(&output.stderr));
    assert!(text(&run(feel().args(["model", "show"]).arg(&two)).stdout).contains("2 of the hand's 3"));
    let output =
        run(feel().arg("train").arg(&set).args(["--channels", "f1", "--out"]).arg(root.join("x.feelmodel")));
    assert_eq!(output.status.code(), Some(2));
    assert!(
        text(&output.stderr).contains("no channel 'f1': theirs are thumb, index, yaw"),
        "{}",
        text(&output.stderr)
    );

    // Every policy replays; the held-out session is told apart.
    let classify = run(feel().arg("classify").arg(&model).arg(&set));
    assert_eq!(classify.status.code(), Some(0), "{}", text(&classify.stderr));
    assert!(text(&classify.stdout).contains("100.0"), "{}", text(&classify.stdout));
    let out = root.join("replay");
    let output = run(feel()
        .args(["replay", "--model"])
        .arg(&model)
        .args(["--policy", "all", "--thresholds", "0.9,0.99", "--repeats", "50", "--out"])
        .arg(&out));
    assert_eq!(output.status.code(), Some(0), "{}", text(&output.stderr));
    let report = run(feel().arg("report").arg(&out).arg("--out").arg(root.join("report")));
    assert_eq!(report.status.code(), Some(0), "{}", text(&report.stderr));
    let tables = root.join("tables");
    let output = run(feel().arg("convert").arg(&set).args(["--to", "csv", "--out"]).arg(&tables));
    assert_eq!(output.status.code(), Some(0), "{}", text(&output.stderr));
    let contacts = std::fs::read_to_string(tables.join("contacts.csv")).unwrap();
    let header = contacts.lines().next().unwrap();
    assert!(header.ends_with(",sample,thumb,index,yaw"), "{header}");
    // A hand without efforts or a 3-D model is plotted joint by joint.
    let view =
        run(feel().arg("view").arg(set.join("cup/session-01.mcap")).arg("--out").arg(root.join("hand.rrd")));
    assert_eq!(view.status.code(), Some(0), "{}", text(&view.stderr));
    assert_no_panic(&view);

    // One model reads one set of channels: the BH8's recordings are refused beside these, both named.
    let output = run(feel()
        .arg("train")
        .arg(&set)
        .arg(reference_recordings().join("box1"))
        .arg("--out")
        .arg(root.join("mixed.feelmodel")));
    assert_eq!(output.status.code(), Some(1));
    let err = text(&output.stderr);
    assert!(err.contains("f1, f2, f3, spread, yaw") && err.contains("thumb, index, yaw"), "{err}");
    // This hand's model cannot explore the simulated BH8.
    let output = run(feel()
        .arg("explore")
        .arg("--model")
        .arg(&model)
        .args(["--object", "cup", "--policy", "novelty", "--out"])
        .arg(root.join("live.mcap")));
    assert_ne!(output.status.code(), Some(0));
    let err = text(&output.stderr);
    assert!(err.contains("the model reads the channels thumb, index, yaw, the rig's hand (the BH8) has f1, f2, f3, spread, yaw"), "{err}");
    assert_no_panic(&output);
    // And the BH8's model does not score this hand.
    let bh8 = root.join("bh8.feelmodel");
    assert!(run(feel().arg("train").arg(reference_recordings()).arg("--out").arg(&bh8)).status.success());
    let output = run(feel().arg("classify").arg(&bh8).arg(&set));
    assert_ne!(output.status.code(), Some(0));
    assert!(
        text(&output.stderr).contains(
            "the model reads the channels f1, f2, f3, spread, yaw, the recordings have thumb, index, yaw"
        ),
        "{}",
        text(&output.stderr)
    );
    assert_no_panic(&output);
}

#[test]
fn the_gripper_records_trains_replays_explores_and_views() {
    let root = scratch("gripper");
    let set = root.join("set");
    let objects = ["triangle", "cylinder", "ball1", "ball2", "box1", "box2"];
    for object in objects {
        for session in 1..=2u32 {
            let out = set.join(object).join(format!("session-{session:02}.mcap"));
            let output = run(feel()
                .args(["record", "--hand", "gripper", "--object", object, "--session", &session.to_string()])
                .arg("--out")
                .arg(&out));
            assert_eq!(output.status.code(), Some(0), "{}", text(&output.stderr));
        }
    }
    // The same inputs give the same bytes.
    let again = root.join("again.mcap");
    let output = run(feel()
        .args(["record", "--hand", "gripper", "--object", "box1", "--session", "2", "--out"])
        .arg(&again));
    assert_eq!(output.status.code(), Some(0), "{}", text(&output.stderr));
    assert_eq!(std::fs::read(&again).unwrap(), std::fs::read(set.join("box1/session-02.mcap")).unwrap());

    let recording = Recording::open(&set.join("box1/session-01.mcap")).unwrap();
    assert!(recording.problems.is_empty(), "{:?}", recording.problems);
    assert_eq!(recording.meta.channels.names(), ["width", "yaw"]);
    assert_eq!(recording.hand.names, feel_rig::gripper::JOINTS);
    assert_eq!(recording.meta.rig_params.get("hand").map(String::as_str), Some("gripper"));
    assert_eq!(recording.contacts.len(), 30);
    for c in &recording.contacts {
        assert_eq!((c.matrix.samples(), c.matrix.channels()), (50, 2));
        // box1 is 60 x 80 mm (100 mm across its corners): the jaws close on
        // 56 to 100 mm of it, whatever the yaw.
        let width = c.matrix.row(0)[0];
        assert!((0.05..0.1).contains(&width), "contact {}: width {width}", c.contact_index);
    }
    let info = text(&run(feel().arg("info").arg(set.join("box1/session-01.mcap"))).stdout);
    assert!(
        info.contains("channels   2: width = /hand/joint_states gripper_finger_joint1 × 2 (m); yaw = /table/joint_states table_yaw (rad)"),
        "{info}"
    );

    let model = root.join("gripper.feel");
    let output = run(feel().arg("train").arg(&set).args(["--train-sessions", "1", "--out"]).arg(&model));
    assert_eq!(output.status.code(), Some(0), "{}", text(&output.stderr));
    assert!(text(&output.stdout).contains("6 classes, 30 locations, 2 channels"), "{}", text(&output.stdout));
    let said = text(&run(feel().args(["model", "show"]).arg(&model)).stdout);
    assert!(said.contains("2 of the hand's 2: width, yaw"), "{said}");
    let output = run(feel().arg("classify").arg(&model).arg(&set));
    assert_eq!(output.status.code(), Some(0), "{}", text(&output.stderr));
    assert!(text(&output.stdout).contains("single-contact accuracy"), "{}", text(&output.stdout));
    let results = root.join("results");
    let output = replay_into(&model, &results, None);
    assert_eq!(output.status.code(), Some(0), "{}", text(&output.stderr));
    for policy in ["passive", "familiarity", "novelty"] {
        assert!(text(&output.stdout).contains(policy), "{}", text(&output.stdout));
    }

    // A BH8 model cannot drive the gripper, nor a gripper model the BH8.
    let bh8_model = root.join("bh8.feel");
    let output = run(feel().arg("train").arg(reference_recordings()).arg("--out").arg(&bh8_model));
    assert_eq!(output.status.code(), Some(0), "{}", text(&output.stderr));
    for (model, hand) in [(&bh8_model, "gripper"), (&model, "bh8")] {
        let output = run(feel()
            .args(["explore", "--model"])
            .arg(model)
            .args(["--hand", hand, "--object", "box1", "--policy", "novelty", "--out"])
            .arg(root.join(format!("refused-{hand}.mcap"))));
        assert_eq!(output.status.code(), Some(1), "{}", text(&output.stderr));
        let other = if hand == "bh8" { "gripper" } else { "bh8" };
        assert!(
            text(&output.stderr).contains(&format!("has its channels: --hand {other}")),
            "{}",
            text(&output.stderr)
        );
        assert_no_panic(&output);
    }
    let live = root.join("live.mcap");
    let output = run(feel()
        .args(["explore", "--model"])
        .arg(&model)
        .args([
            "--hand",
            "gripper",
            "--object",
            "ball1",
            "--policy",
            "novelty",
            "--threshold",
            "0.9",
            "--out",
        ])
        .arg(&live));
    assert_eq!(output.status.code(), Some(0), "{}", text(&output.stderr));
    let episode = Recording::open(&live).unwrap();
    assert_eq!(episode.meta.channels.names(), ["width", "yaw"]);
    assert!(!episode.decisions.is_empty());
    let output = run(feel().arg("replay").arg("--model").arg(&model).arg("--verify").arg(&live));
    assert_eq!(output.status.code(), Some(0), "{}{}", text(&output.stdout), text(&output.stderr));

    let report = root.join("report");
    let output = run(feel().arg("report").arg(&results).arg(&live).arg("--out").arg(&report));
    assert_eq!(output.status.code(), Some(0), "{}", text(&output.stderr));
    assert!(report.join("index.html").is_file());
    let summary = std::fs::read_to_string(report.join("summary.md")).unwrap();
    assert!(
        summary.contains("No published reference") && summary.contains("a hand of channels width, yaw"),
        "{summary}"
    );
    let run_json = std::fs::read_to_string(results.join("run.json")).unwrap();
    assert!(run_json.contains("\"channels\": [\n    \"width\",\n    \"yaw\"\n  ]"), "{run_json}");
    let tables = root.join("tables");
    let output =
        run(feel().arg("convert").arg(set.join("box1")).args(["--to", "parquet", "--out"]).arg(&tables));
    assert_eq!(output.status.code(), Some(0), "{}", text(&output.stderr));
    // Its contacts table imports back as the gripper's channels, value for value.
    let back = root.join("back");
    let output =
        run(feel().args(["import", "contacts"]).arg(tables.join("contacts.parquet")).arg("--out").arg(&back));
    assert_eq!(output.status.code(), Some(0), "{}", text(&output.stderr));
    let imported = Recording::open(&back.join("box1/session-01.mcap")).unwrap();
    assert_eq!(imported.meta.channels.names(), ["width", "yaw"]);
    assert_eq!(imported.contacts.len(), recording.contacts.len());
    for (a, b) in imported.contacts.iter().zip(&recording.contacts) {
        assert_eq!(a.matrix, b.matrix, "contact {}", a.contact_index);
    }
    if cfg!(feature = "view") {
        let rrd = root.join("gripper.rrd");
        let output =
            run(feel().arg("view").arg(set.join("box1/session-01.mcap")).arg(&live).arg("--out").arg(&rrd));
        assert_eq!(output.status.code(), Some(0), "{}", text(&output.stderr));
        assert!(std::fs::metadata(&rrd).unwrap().len() > 10_000);
    }

    // The gripper's own parameters, and the BH8's refused on it.
    let output = run(feel()
        .args([
            "record",
            "--hand",
            "gripper",
            "--sim",
            "spread_rad=1",
            "--object",
            "box1",
            "--session",
            "1",
            "--out",
        ])
        .arg(root.join("refused.mcap")));
    assert_eq!(output.status.code(), Some(2), "{}", text(&output.stderr));
    assert!(
        text(&output.stderr).contains("spread_rad: the gripper does not have it"),
        "{}",
        text(&output.stderr)
    );
    let output = run(feel()
        .args(["record", "--hand", "gripper", "--sim", "gripper_force_threshold_n=40", "--object", "box1"])
        .args(["--session", "1", "--out"])
        .arg(root.join("firmer.mcap")));
    assert_eq!(output.status.code(), Some(0), "{}", text(&output.stderr));
    let firmer = Recording::open(&root.join("firmer.mcap")).unwrap();
    assert_eq!(firmer.meta.rig_params.get("gripper_force_threshold_n").map(String::as_str), Some("4e1"));
    let output = run(feel()
        .args(["record", "--hand", "hook", "--object", "box1", "--session", "1", "--out"])
        .arg(root.join("hook.mcap")));
    assert_eq!(output.status.code(), Some(2));
    assert!(
        text(&output.stderr).contains("unknown hand 'hook': the simulator has bh8, gripper"),
        "{}",
        text(&output.stderr)
    );
}

#[test]
fn ros2_rig_records_another_hand_its_rig_file_describes() {
    let rig_file = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../docs/rig-ros2-gripper.toml");
    // The served hand must be the one the file describes.
    let output = run(feel()
        .args(["rig", "serve", "--object", "box1", "--samples", "1", "--rig-config"])
        .arg(&rig_file));
    assert_eq!(output.status.code(), Some(2), "{}", text(&output.stderr));
    assert!(
        text(&output.stderr).contains("--hand bh8: the rig file describes another hand"),
        "{}",
        text(&output.stderr)
    );
    let served = Served::hand("box1", 3, Some(&rig_file), "gripper");
    let out = scratch("ros2-gripper-box1-03.mcap");
    let output = run(feel()
        .args(["record", "--rig", "ros2", "--zenoh-connect", &served.1, "--rig-config"])
        .arg(&rig_file)
        .args(["--object", "box1", "--session", "3", "--out"])
        .arg(&out));
    assert!(output.status.success(), "{}", text(&output.stderr));
    let recording = Recording::open(&out).unwrap();
    assert!(recording.problems.is_empty(), "{:?}", recording.problems);
    assert_eq!((recording.meta.rig_kind.as_str(), recording.contacts.len()), ("ros2", 30));
    assert_eq!(recording.meta.channels.names(), ["width", "yaw"]);
    assert_eq!(recording.hand.names, ["gripper_finger_joint1", "gripper_finger_joint2"]);
    assert!(!recording.topics.contains_key("/robot_description"), "no tree is known for a rig file's hand");
    // The same placements as the simulated gripper's own session: the widths agree to a few mm.
    let simulated = scratch("sim-gripper-box1-03.mcap");
    let output = run(feel()
        .args(["record", "--hand", "gripper", "--object", "box1", "--session", "3", "--out"])
        .arg(&simulated));
    assert!(output.status.success(), "{}", text(&output.stderr));
    let simulated = Recording::open(&simulated).unwrap();
    for (ours, theirs) in recording.contacts.iter().zip(&simulated.contacts) {
        assert!(
            ours.finger_stop.iter().all(|s| *s == feel_rig::FingerStop::ForceThreshold),
            "{:?}",
            ours.finger_stop
        );
        let (a, b) = (ours.matrix.row(0)[0], theirs.matrix.row(0)[0]);
        assert!((a - b).abs() < 0.005, "contact {}: {a} over ROS 2, {b} simulated", ours.contact_index);
        assert!((ours.matrix.row(0)[1] - ours.wrist_yaw_rad).abs() < 0.01);
    }
    let model = scratch("ros2-gripper.feel");
    let output = run(feel().arg("train").arg(&out).args(["--train-sessions", "3", "--out"]).arg(&model));
    assert!(output.status.success(), "{}", text(&output.stderr));
    assert!(text(&output.stdout).contains("2 channels"), "{}", text(&output.stdout));
}

#[test]
fn force_replaces_only_folders_feel_wrote_and_never_an_input() {
    let recording = reference_recordings().join("box1/session-07.mcap");
    let convert =
        |input: &Path, out: &Path| run(feel().arg("convert").arg(input).arg("--force").arg("--out").arg(out));
    // A folder of the user's: its recordings and notes.
    let mine = scratch("force-mine");
    std::fs::create_dir_all(&mine).unwrap();
    std::fs::copy(&recording, mine.join("box1-07.mcap")).unwrap();
    std::fs::write(mine.join("notes.txt"), "mine").unwrap();
    for input in [mine.clone(), recording.clone()] {
        let output = convert(&input, &mine);
        assert_eq!(output.status.code(), Some(1), "{}", text(&output.stderr));
        assert!(text(&output.stderr).contains("a folder feel did not write"), "{}", text(&output.stderr));
    }
    assert_eq!(std::fs::read_to_string(mine.join("notes.txt")).unwrap(), "mine");
    assert!(mine.join("box1-07.mcap").is_file());
    // A folder feel wrote is replaced with --force ...
    let tables = scratch("force-tables");
    for _ in 0..2 {
        let output = convert(&recording, &tables);
        assert!(output.status.success(), "{}", text(&output.stderr));
    }
    assert!(tables.join(".feel-output").is_file() && tables.join("manifest.json").is_file());
    // ... unless it holds an input.
    std::fs::copy(&recording, tables.join("box1-07.mcap")).unwrap();
    let output = convert(&tables.join("box1-07.mcap"), &tables);
    assert_eq!(output.status.code(), Some(1));
    assert!(text(&output.stderr).contains("holds the input"), "{}", text(&output.stderr));
    assert!(tables.join("box1-07.mcap").is_file());
    // A model written over the recording it is trained on.
    let copy = scratch("force-train.mcap");
    std::fs::copy(&recording, &copy).unwrap();
    let output =
        run(feel().arg("train").arg(&copy).args(["--train-sessions", "7", "--force", "--out"]).arg(&copy));
    assert_eq!(output.status.code(), Some(1));
    assert!(text(&output.stderr).contains("both an input and the output"), "{}", text(&output.stderr));
    assert_eq!(std::fs::read(&copy).unwrap(), std::fs::read(&recording).unwrap());
}

#[test]
fn inputs_that_are_not_regular_files_are_refused_without_blocking() {
    let fifo = scratch("input.fifo");
    let made = std::process::Command::new("mkfifo").arg(&fifo).status();
    let mut inputs = vec![PathBuf::from("/dev/zero")];
    if made.is_ok_and(|s| s.success()) {
        inputs.push(fifo);
    }
    for input in inputs {
        for args in [&["info"][..], &["recover", "--out", "/nonexistent-dir/x.mcap"][..]] {
            let mut child = feel()
                .args(&args[..1])
                .arg(&input)
                .args(&args[1..])
                .stdout(std::process::Stdio::piped())
                .stderr(std::process::Stdio::piped())
                .spawn()
                .unwrap();
            let started = std::time::Instant::now();
            while child.try_wait().unwrap().is_none() {
                if started.elapsed() > std::time::Duration::from_secs(60) {
                    child.kill().unwrap();
                    panic!("feel {args:?} {} did not return", input.display());
                }
                std::thread::sleep(std::time::Duration::from_millis(20));
            }
            let output = child.wait_with_output().unwrap();
            let err = text(&output.stderr);
            assert_eq!(output.status.code(), Some(1), "{args:?} {}: {err}", input.display());
            assert!(
                err.contains("not a regular file") && err.contains(&input.display().to_string()),
                "{err}"
            );
        }
    }
}

/// `feel` under a file-size limit of `blocks` of 512 bytes (a write past it fails, as on
/// a full disk; SIGXFSZ ignored so the write returns the error).
fn feel_limited(blocks: u32) -> Command {
    let mut command = Command::new("sh");
    command
        .arg("-c")
        .arg(format!("trap '' XFSZ; ulimit -f {blocks}; exec \"$0\" \"$@\""))
        .arg(env!("CARGO_BIN_EXE_feel"));
    command
}

/// Hidden temporaries (`.NAME.partial`, its owner file) in `dir`.
fn temporaries(dir: &Path) -> Vec<String> {
    std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.contains(".partial"))
        .collect()
}

#[test]
fn a_write_that_fails_names_its_cause_keeps_what_was_recorded_and_leaves_no_temporary() {
    let dir = scratch("limited");
    std::fs::create_dir_all(&dir).unwrap();
    // record: a few contacts fit; the rest fail. The file keeps them, exit 3.
    let out = dir.join("record.mcap");
    let output =
        run(feel_limited(200).args(["record", "--object", "box1", "--session", "1", "--out"]).arg(&out));
    let err = text(&output.stderr);
    assert_eq!(output.status.code(), Some(3), "{err}");
    assert!(err.contains("File too large") && err.contains("ulimit -f"), "{err}");
    assert!(
        err.contains("the file keeps the") && err.contains("feel recover makes a finished copy"),
        "{err}"
    );
    let recovered = dir.join("recovered.mcap");
    let output = run(feel().arg("recover").arg(&out).arg("--out").arg(&recovered));
    assert_eq!(output.status.code(), Some(3), "{}", text(&output.stderr));
    assert!(Recording::open(&recovered).unwrap().contacts.len() >= 2);
    // Under a limit no contact fits: no file is left, exit 1.
    let out = dir.join("nothing.mcap");
    let output =
        run(feel_limited(8).args(["record", "--object", "box1", "--session", "1", "--out"]).arg(&out));
    let err = text(&output.stderr);
    assert_eq!(output.status.code(), Some(1), "{err}");
    assert!(err.contains("no file was left") && !out.exists(), "{err}");
    // Tables (polars writes them): the I/O error, not polars' words for it.
    let output = run(feel_limited(200)
        .arg("convert")
        .arg(reference_recordings().join("box1"))
        .arg("--out")
        .arg(dir.join("tables")));
    let err = text(&output.stderr);
    assert_eq!(output.status.code(), Some(1), "{err}");
    assert!(err.contains("File too large") && !err.contains("thrift"), "{err}");
    assert!(!dir.join("tables").exists());
    // A model.
    let output =
        run(feel_limited(8).arg("train").arg(reference_recordings()).arg("--out").arg(dir.join("m.feel")));
    let err = text(&output.stderr);
    assert_eq!(output.status.code(), Some(1), "{err}");
    assert!(err.contains("File too large") && !dir.join("m.feel").exists(), "{err}");
    assert_eq!(temporaries(&dir), Vec::<String>::new());
    assert_no_panic(&output);
}
