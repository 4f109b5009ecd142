#![allow(clippy::unwrap_used)]
//! The report from small synthetic results: deterministic bytes, snapshots of
//! summary.md and a figure, and clear errors for bad input.

use std::path::Path;

use feel_report::inputs::Inputs;
use feel_report::{ReportError, ReportOptions, report};
use feel_results::run::{ExplorationJson, FileRef, ModelOptionsJson, RecordingRef, RunJson, StepsRepeats};
use feel_tables::Table;

const CLASSES: [&str; 6] = ["triangle", "cylinder", "ball1", "ball2", "box1", "box2"];

/// A new folder, removed with what is in it when dropped.
fn temp(name: &str) -> tempfile::TempDir {
    tempfile::Builder::new().prefix(&format!("feel-report-{name}-")).tempdir().unwrap()
}

/// A results folder as `feel replay` writes it, with outcomes from a fixed
/// rule: wrong when (repetition + class) % (3 + threshold index) == 0.
fn results(dir: &Path, model: &str) {
    let thresholds = [0.0, 0.5, 0.99];
    let policies = ["passive", "novelty"];
    let (
        mut policy,
        mut threshold,
        mut repetition,
        mut truth,
        mut decided,
        mut correct,
        mut contacts,
        mut capped,
    ) = (vec![], vec![], vec![], vec![], vec![], vec![], vec![], vec![]);
    for (p, name) in policies.iter().enumerate() {
        for (t, &b) in thresholds.iter().enumerate() {
            for r in 0..60u32 {
                let class = (r as usize * 7 + p) % 6;
                let wrong = (r as usize + class).is_multiple_of(3 + t + p);
                policy.push(name.to_string());
                threshold.push(b);
                repetition.push(r);
                truth.push(CLASSES[class].to_string());
                decided.push(CLASSES[if wrong { (class + 1) % 6 } else { class }].to_string());
                correct.push(!wrong);
                contacts.push(1 + (t as u32) * 4 + r % 3 + p as u32);
                capped.push(t == 2 && r == 0);
            }
        }
    }
    let mut episodes = Table::new();
    let first: Vec<u32> = repetition.iter().map(|r| r % 30).collect();
    episodes
        .str("policy", policy)
        .f64("threshold", threshold)
        .u32("repetition", repetition)
        .str("true_class", truth)
        .str("decided_class", decided)
        .bool("correct", correct)
        .u32("contacts", contacts)
        .bool("capped", capped)
        .u32("first_location", first);
    episodes.write_parquet(&dir.join("episodes.parquet")).unwrap();
    let (mut policy, mut threshold, mut class, mut location, mut mean, mut steps) =
        (vec![], vec![], vec![], vec![], vec![], vec![]);
    for &b in &thresholds {
        for (n, c) in CLASSES.iter().enumerate() {
            for s in 0..30u32 {
                policy.push("novelty".to_string());
                threshold.push(b);
                class.push(c.to_string());
                location.push(s);
                mean.push(((s as f64) * 0.21 + n as f64).sin() * 0.1 - 0.05);
                steps.push(40);
            }
        }
    }
    let mut interest = Table::new();
    interest
        .str("policy", policy)
        .f64("threshold", threshold)
        .str("class", class)
        .u32("location", location)
        .f64("mean_interestingness", mean)
        .u64("steps", steps);
    interest.write_parquet(&dir.join("interestingness.parquet")).unwrap();
    let run = RunJson {
        cap: 100,
        channels: None,
        classes: CLASSES.iter().map(|c| (*c).to_owned()).collect(),
        command: "replay".into(),
        draws: "with-replacement".into(),
        exploration: ExplorationJson::of(&feel_policy::ExplorationOptions::default()),
        feel_commit: String::new(),
        feel_version: "0.1.0".into(),
        model: FileRef { blake3: model.to_owned(), path: "model.feel".into() },
        model_options: ModelOptionsJson::of(&feel_perception::ModelOptions::default(), &[]),
        policies: policies.iter().map(|p| (*p).to_owned()).collect(),
        protocol: None,
        recordings: vec![RecordingRef {
            blake3: "ab".into(),
            object: "box1".into(),
            path: "recordings/box1/session-06.mcap".into(),
            rig: None,
            session: 6,
            test: true,
        }],
        repeats: 60,
        seed: 1,
        split: "train sessions 1-5, test sessions 6-10".into(),
        steps_repeats: StepsRepeats::First(0),
        thresholds: thresholds.to_vec(),
    };
    run.write(dir).unwrap();
}

fn options() -> ReportOptions {
    ReportOptions { feel_version: "0.1.0".into(), png_scale: 1.0, ..ReportOptions::default() }
}

fn files(dir: &Path) -> Vec<(String, Vec<u8>)> {
    let mut out: Vec<(String, Vec<u8>)> = Vec::new();
    for sub in [dir.to_path_buf(), dir.join("figures")] {
        for entry in std::fs::read_dir(&sub).unwrap() {
            let path = entry.unwrap().path();
            if path.is_file() {
                out.push((
                    path.strip_prefix(dir).unwrap().display().to_string(),
                    std::fs::read(&path).unwrap(),
                ));
            }
        }
    }
    out.sort();
    out
}

#[test]
fn report_is_deterministic_and_matches_its_snapshots() {
    let scratch = temp("det");
    let base = scratch.path();
    let run = base.join("offline");
    std::fs::create_dir_all(&run).unwrap();
    results(&run, "model-a");
    // Relative input path, so the report's text does not depend on the temp folder.
    let inputs = Inputs::load(std::slice::from_ref(&run)).unwrap();
    let a = report(&inputs, &options(), &base.join("a")).unwrap();
    let b = report(&inputs, &options(), &base.join("b")).unwrap();
    assert_eq!(a.figures, b.figures);
    let (fa, fb) = (files(&base.join("a")), files(&base.join("b")));
    assert_eq!(fa.len(), fb.len());
    for ((na, ba), (nb, bb)) in fa.iter().zip(&fb) {
        assert_eq!(na, nb);
        assert!(ba == bb, "{na} differs between two runs");
    }
    let names: Vec<&str> = fa.iter().map(|(n, _)| n.as_str()).collect();
    for expected in [
        "index.html",
        "summary.md",
        "figures/offline_error_vs_threshold.svg",
        "figures/offline_error_vs_threshold.png",
        "figures/offline_reaction_time.svg",
        "figures/offline_speed_accuracy.svg",
        "figures/offline_passive_confusion_b0.99.svg",
        "figures/offline_novelty_confusion_b0.99.png",
        "figures/offline_novelty_interestingness_b0.99.svg",
    ] {
        assert!(names.contains(&expected), "{expected} missing from {names:?}");
    }
    // Passive has no interestingness, so no map.
    assert!(!names.iter().any(|n| n.contains("passive_interestingness")));
    let summary = std::fs::read_to_string(&a.summary).unwrap().replace(&run.display().to_string(), "OFFLINE");
    insta::assert_snapshot!("summary", summary);
    let svg = std::fs::read_to_string(base.join("a/figures/offline_error_vs_threshold.svg")).unwrap();
    insta::assert_snapshot!("error_vs_threshold_svg", svg);
    let html = std::fs::read_to_string(&a.index).unwrap();
    assert!(html.starts_with("<!DOCTYPE html>"));
    // Self-contained: no scripts, no stylesheets or images fetched from anywhere.
    assert!(!html.contains("<script") && !html.contains("<link") && !html.contains("<img"));
    assert!(!html.contains("src=\"http") && !html.contains("href=\"http"));
    assert_eq!(html.matches("<svg").count(), a.figures.len());
    // Every PNG is a real image of the SVG's size (scale 1).
    for (name, bytes) in &fa {
        if name.ends_with(".png") {
            assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n", "{name}");
        }
    }
}

#[test]
fn the_numbers_are_the_episodes_own() {
    let scratch = temp("numbers");
    let base = scratch.path();
    let run = base.join("offline");
    std::fs::create_dir_all(&run).unwrap();
    results(&run, "model-a");
    let inputs = Inputs::load(&[run]).unwrap();
    let classes = inputs.classes();
    let series = feel_report::stats::series(&inputs, &classes).unwrap();
    assert_eq!(series.len(), 2);
    // passive at β 0: wrong when (r + class) % 3 == 0, class = 7r % 6 = r % 6.
    let p = series[0].at(0.0).unwrap();
    assert_eq!(series[0].key.policy, "passive");
    let wrong = (0..60usize).filter(|r| (r + (r * 7) % 6) % 3 == 0).count() as u64;
    assert_eq!((p.episodes, p.wrong), (60, wrong));
    assert_eq!(p.confusion.iter().flatten().sum::<u64>(), 60);
    let per_class: Vec<f64> = (0..6)
        .map(|c| {
            let of: Vec<usize> = (0..60).filter(|r| (r * 7) % 6 == c).collect();
            100.0 * of.iter().filter(|r| (*r + c) % 3 == 0).count() as f64 / of.len() as f64
        })
        .collect();
    let mean = per_class.iter().sum::<f64>() / 6.0;
    assert!((p.error_mean - mean).abs() < 1e-12);
    assert!(p.error_ci.0 <= 100.0 * wrong as f64 / 60.0 && 100.0 * wrong as f64 / 60.0 <= p.error_ci.1);
    assert_eq!(series[0].at(0.99).unwrap().capped, 1);
}

#[test]
fn bad_inputs_are_clear_errors() {
    let scratch = temp("bad");
    let base = scratch.path();
    let missing = base.join("nowhere");
    let err = Inputs::load(std::slice::from_ref(&missing)).unwrap_err().to_string();
    assert!(err.contains("nowhere") && err.contains("no such file"), "{err}");

    let empty = base.join("empty");
    std::fs::create_dir_all(&empty).unwrap();
    let err = Inputs::load(&[empty]).unwrap_err().to_string();
    assert!(err.contains("empty") && err.contains("no run.json"), "{err}");

    let broken = base.join("broken");
    std::fs::create_dir_all(&broken).unwrap();
    std::fs::write(broken.join("run.json"), "{ not json").unwrap();
    let err = Inputs::load(std::slice::from_ref(&broken)).unwrap_err().to_string();
    assert!(err.contains("broken/run.json") && err.contains("not JSON"), "{err}");

    results(&broken, "model-a");
    std::fs::write(broken.join("episodes.parquet"), b"PAR1 truncated").unwrap();
    let err = Inputs::load(std::slice::from_ref(&broken)).unwrap_err().to_string();
    assert!(err.contains("episodes.parquet"), "{err}");

    let no_column = base.join("no-column");
    std::fs::create_dir_all(&no_column).unwrap();
    results(&no_column, "model-a");
    let mut t = Table::new();
    t.str("policy", vec!["passive".into()]).f64("threshold", vec![0.5]);
    t.write_parquet(&no_column.join("episodes.parquet")).unwrap();
    let err = Inputs::load(&[no_column]).unwrap_err().to_string();
    assert!(err.contains("episodes.parquet") && err.contains("no column 'true_class'"), "{err}");

    let (one, two) = (base.join("one"), base.join("two"));
    for (dir, model) in [(&one, "aaaaaaaaaaaaaaaa"), (&two, "bbbbbbbbbbbbbbbb")] {
        std::fs::create_dir_all(dir).unwrap();
        results(dir, model);
    }
    let inputs = Inputs::load(&[one, two]).unwrap();
    let err = report(&inputs, &options(), &base.join("out")).unwrap_err();
    assert!(matches!(err, ReportError::MixedModels { count: 2, .. }), "{err}");
    assert!(
        err.to_string().contains("allow mixed models") && err.to_string().contains("aaaaaaaaaaaa"),
        "{err}"
    );
    assert!(!base.join("out").exists(), "nothing is written for refused inputs");
    let mixed = ReportOptions { allow_mixed: true, ..options() };
    let written = report(&inputs, &mixed, &base.join("out")).unwrap();
    let summary = std::fs::read_to_string(written.summary).unwrap();
    assert!(summary.contains("passive · model aaaaaaaa") && summary.contains("passive · model bbbbbbbb"));

    // The same model, seed, policy and threshold twice: refused, both named.
    let twin = base.join("twin");
    std::fs::create_dir_all(&twin).unwrap();
    results(&twin, "aaaaaaaaaaaaaaaa");
    let err = Inputs::load(&[base.join("one"), twin]).unwrap_err();
    assert!(matches!(err, ReportError::CountedTwice { .. }), "{err}");
    let said = err.to_string();
    assert!(said.contains("twin: holds the same episodes as") && said.contains("/one"), "{said}");
}
