//! `feel study`: why results differ from the paper, as one grid of off-line
//! replays at one belief threshold (docs/METHOD.md §5): readings × policies ×
//! draws × placement regimes × perception, one row per cell, with the
//! diagnostics that explain each cell.

use std::path::PathBuf;

use anyhow::{Context, Result};
use clap::Args;
use feel_model::{Dataset, blake3_hex, expand_inputs};
use feel_policy::{ExplorationOptions, POLICY_NAMES, Perception, Policy, Reading, policy_by_name};
use feel_replay::{
    Draws, ReplayOptions, Scoring, TestSet, replay, summarise, test_set, training_likelihoods,
};
use feel_tables::Table;
use indicatif::{ProgressBar, ProgressStyle};
use serde_json::json;

use crate::output::{Partial, refuse_existing};
use crate::replay::{check_repeats_and_cap, model_recordings, read_model};
use crate::{Outcome, usage};

#[derive(Args)]
pub struct StudyArgs {
    /// The model file (trained on the reference recordings).
    #[arg(long, short = 'm')]
    model: PathBuf,
    /// Another test set: NAME=PATH, recordings made in another placement regime (repeatable; e.g. offset=out/offset).
    #[arg(long = "regime", value_name = "NAME=PATH")]
    regimes: Vec<String>,
    /// Belief threshold of every cell.
    #[arg(long, default_value_t = 0.99)]
    threshold: f64,
    /// Episodes per cell.
    #[arg(long, default_value_t = 10_000)]
    repeats: u32,
    /// Seed of every episode's random stream.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Most contacts per episode.
    #[arg(long, default_value_t = 100)]
    cap: usize,
    /// What-where: yaw offsets −K..K location steps considered (default: all locations).
    #[arg(long, value_name = "K")]
    yaw_offsets: Option<usize>,
    /// Study folder (study.parquet, study.csv, study.md, study.json).
    #[arg(long, short = 'o')]
    out: PathBuf,
    /// Replace the study folder if it exists.
    #[arg(long)]
    force: bool,
}

/// One replay of the grid: (test set, perception, draws, reading or none for
/// the policies that do not read Eq. 9, policies).
type Run<'a> = (usize, &'a Perception, Draws, Option<Reading>, Vec<&'a dyn Policy>);

/// One cell's coordinates.
struct Cell {
    regime: String,
    perception: &'static str,
    draws: Draws,
    reading: &'static str,
    policy: &'static str,
}

/// One cell's numbers.
struct Measured {
    cell: Cell,
    episodes: u64,
    wrong: u64,
    error_mean: f64,
    error_sd: f64,
    contacts_mean: f64,
    contacts_sd: f64,
    capped: u64,
    capped_error: f64,
    distinct: f64,
    revisits: f64,
    map_changes: f64,
    yaw_right: Option<f64>,
}

pub fn run(args: StudyArgs) -> Result<Outcome> {
    refuse_existing(&args.out, args.force)?;
    let regimes = args.regimes.iter().filter_map(|r| r.split_once('=').map(|(_, path)| PathBuf::from(path)));
    crate::output::refuse_inputs(
        &args.out,
        &std::iter::once(args.model.clone()).chain(regimes).collect::<Vec<_>>(),
    )?;
    if !(0.0..1.0).contains(&args.threshold) {
        return Err(usage(format!("--threshold {} is outside [0, 1)", args.threshold)));
    }
    check_repeats_and_cap(args.repeats, args.cap)?;
    let (model, model_bytes) = read_model(&args.model)?;
    let log_model = model.log_model();
    let reference = model_recordings(&model, &[])?;
    let training = training_likelihoods(&model, &log_model, &reference).map_err(anyhow::Error::msg)?;

    // Test sets: the model's own test sessions, then each regime's recordings.
    let mut sets: Vec<(String, Dataset, TestSet)> = Vec::new();
    let reference_test =
        test_set(&model, &log_model, &reference, Scoring::all(), false).map_err(anyhow::Error::msg)?;
    sets.push(("reference".to_owned(), reference, reference_test));
    for regime in &args.regimes {
        let Some((name, path)) = regime.split_once('=') else {
            return Err(usage(format!("--regime '{regime}': expected NAME=PATH")));
        };
        if name.is_empty() || sets.iter().any(|(n, _, _)| n == name) {
            return Err(usage(format!("--regime '{regime}': the name must be new and not empty")));
        }
        let dataset = Dataset::load(&expand_inputs(&[PathBuf::from(path)])?)?;
        let test = test_set(&model, &log_model, &dataset, Scoring::all(), true)
            .map_err(anyhow::Error::msg)
            .with_context(|| format!("regime {name} ({path})"))?;
        sets.push((name.to_owned(), dataset, test));
    }
    let locations = sets[0].1.locations;
    // Each regime's placement offset, in location steps mod L.
    let l = locations as i64;
    let offsets: Vec<i64> =
        sets.iter().map(|(_, d, _)| expected_offset(d, locations).rem_euclid(l)).collect();
    let perceptions =
        [Perception::Located, Perception::what_where(args.yaw_offsets.unwrap_or(locations), locations)];
    let boxed: Vec<Box<dyn Policy>> =
        POLICY_NAMES.iter().filter_map(|n| policy_by_name(n, Some(&training))).collect();
    let (reading_free, reading_bound): (Vec<&dyn Policy>, Vec<&dyn Policy>) =
        boxed.iter().map(|b| b.as_ref()).partition(|p| !p.uses_interestingness());

    // Every run: (regime, perception, draws, reading or none, policies).
    let mut runs: Vec<Run<'_>> = Vec::new();
    for set in 0..sets.len() {
        for perception in &perceptions {
            for draws in [Draws::WithReplacement, Draws::WithoutReplacement] {
                runs.push((set, perception, draws, None, reading_free.clone()));
                for reading in Reading::ALL {
                    runs.push((set, perception, draws, Some(reading), reading_bound.clone()));
                }
            }
        }
    }
    let total: u64 = runs.iter().map(|r| r.4.len() as u64 * u64::from(args.repeats)).sum();
    let bar = ProgressBar::new(total).with_style(
        ProgressStyle::with_template("study [{bar:30}] {pos}/{len} episodes {elapsed} (eta {eta})")
            .unwrap_or_else(|_| ProgressStyle::default_bar())
            .progress_chars("=> "),
    );
    let mut rows: Vec<Measured> = Vec::new();
    for (set, perception, draws, reading, policies) in runs {
        let (regime, _, test) = &sets[set];
        let options = ReplayOptions {
            thresholds: vec![args.threshold],
            repeats: args.repeats,
            seed: args.seed,
            cap: args.cap,
            steps_below_repetition: 0,
            exploration: ExplorationOptions {
                reading: reading.unwrap_or_default(),
                joint_wrist: false,
                perception: perception.clone(),
            },
            draws,
        };
        let results = replay(&policies, test, &options, &|n| bar.inc(n))?;
        let classes = model.classes.len();
        for row in summarise(&results.episodes, policies.len(), 1, classes) {
            let of_cell: Vec<_> = results.episodes.iter().filter(|e| e.policy == row.policy).collect();
            let wrong = of_cell.iter().filter(|e| e.decided_class != e.true_class).count() as u64;
            let yaw_right = matches!(perception, Perception::WhatWhere { .. }).then(|| {
                of_cell
                    .iter()
                    .filter(|e| e.diagnostics.yaw_offset.is_some_and(|k| k.rem_euclid(l) == offsets[set]))
                    .count() as f64
                    / of_cell.len() as f64
            });
            rows.push(Measured {
                cell: Cell {
                    regime: regime.clone(),
                    perception: perception.name(),
                    draws,
                    reading: reading.map_or("any", Reading::name),
                    policy: policies[row.policy].name(),
                },
                episodes: row.episodes,
                wrong,
                error_mean: row.error_mean_percent,
                error_sd: row.error_sd_percent,
                contacts_mean: row.contacts_mean,
                contacts_sd: row.contacts_sd,
                capped: row.capped,
                capped_error: row.capped_error_percent,
                distinct: row.distinct_locations_mean,
                revisits: row.revisit_fraction,
                map_changes: row.map_changes_mean,
                yaw_right,
            });
        }
    }
    bar.finish_and_clear();

    let partial = Partial::folder(&args.out)?;
    let folder = partial.path().to_path_buf();
    let mut table = Table::new();
    table
        .str("regime", rows.iter().map(|r| r.cell.regime.clone()).collect())
        .str("perception", rows.iter().map(|r| r.cell.perception.to_owned()).collect())
        .str("draws", rows.iter().map(|r| r.cell.draws.name().to_owned()).collect())
        .str("reading", rows.iter().map(|r| r.cell.reading.to_owned()).collect())
        .str("policy", rows.iter().map(|r| r.cell.policy.to_owned()).collect())
        .f64("threshold", rows.iter().map(|_| args.threshold).collect())
        .u64("episodes", rows.iter().map(|r| r.episodes).collect())
        .u64("wrong", rows.iter().map(|r| r.wrong).collect())
        .f64("error_mean_percent", rows.iter().map(|r| r.error_mean).collect())
        .f64("error_sd_percent", rows.iter().map(|r| r.error_sd).collect())
        .f64("contacts_mean", rows.iter().map(|r| r.contacts_mean).collect())
        .f64("contacts_sd", rows.iter().map(|r| r.contacts_sd).collect())
        .u64("capped", rows.iter().map(|r| r.capped).collect())
        .opt_f64(
            "capped_error_percent",
            rows.iter().map(|r| (r.capped > 0).then_some(r.capped_error)).collect(),
        )
        .f64("distinct_locations_mean", rows.iter().map(|r| r.distinct).collect())
        .f64("revisit_fraction", rows.iter().map(|r| r.revisits).collect())
        .f64("map_changes_mean", rows.iter().map(|r| r.map_changes).collect())
        .opt_f64("yaw_offset_right_fraction", rows.iter().map(|r| r.yaw_right).collect())
        .opt_f64(
            "paper_error_percent",
            rows.iter().map(|r| feel_report::study::paper_error(r.cell.policy, args.threshold)).collect(),
        );
    table.write_parquet(&folder.join("study.parquet"))?;
    table.write_csv(&folder.join("study.csv"))?;
    let study = json!({
        "feel_version": env!("CARGO_PKG_VERSION"),
        "feel_commit": crate::output::GIT_COMMIT,
        "command": "study",
        "model": { "path": crate::output::shown_path(&args.model), "blake3": blake3_hex(&model_bytes) },
        "threshold": args.threshold,
        "repeats": args.repeats,
        "seed": args.seed,
        "cap": args.cap,
        "joint_yaw": false,
        "yaw_offsets": match &perceptions[1] { Perception::WhatWhere { offsets } => json!(offsets), Perception::Located => json!(null) },
        "regimes": sets.iter().map(|(name, dataset, _)| json!({
            "name": name,
            "rig": regime_rig(dataset),
            "recordings": dataset.sessions.iter().map(|s| json!({
                "path": crate::output::shown_path(&s.path),
                "blake3": s.blake3,
                "object": s.object,
                "session": s.session,
            })).collect::<Vec<_>>(),
        })).collect::<Vec<_>>(),
    });
    let json_path = folder.join("study.json");
    std::fs::write(&json_path, serde_json::to_string_pretty(&study)? + "\n")
        .with_context(|| format!("writing {}", json_path.display()))?;
    partial.commit()?;

    out!(
        "regime      perception  draws                reading         policy        error %          contacts   distinct  revisits  MAP changes"
    );
    for r in &rows {
        out!(
            "{:11} {:11} {:20} {:15} {:12} {:>6.2} ± {:<6.2} {:>7.2}   {:>7.2}   {:>6.1} %  {:>6.2}",
            r.cell.regime,
            r.cell.perception,
            r.cell.draws.name(),
            r.cell.reading,
            r.cell.policy,
            r.error_mean,
            r.error_sd,
            r.contacts_mean,
            r.distinct,
            100.0 * r.revisits,
            r.map_changes
        );
    }
    out!("{} cells; study in {}", rows.len(), args.out.display());
    Ok(Outcome::Ok)
}

/// The rig the recordings of a regime came from, with the placement
/// parameters that define it.
fn regime_rig(dataset: &Dataset) -> serde_json::Value {
    let kinds: std::collections::BTreeSet<&str> =
        dataset.sessions.iter().map(|s| s.rig_kind.as_str()).collect();
    let offsets: std::collections::BTreeSet<String> = dataset
        .sessions
        .iter()
        .map(|s| s.rig_params.get("yaw_offset_rad").cloned().unwrap_or_else(|| "0".into()))
        .collect();
    json!({ "kinds": kinds, "yaw_offset_rad": offsets })
}

/// The yaw offset (location steps) a regime's objects were placed at: the
/// recorded `yaw_offset_rad` over the protocol's step, rounded; 0 when
/// sessions disagree or none is recorded.
fn expected_offset(dataset: &Dataset, locations: usize) -> i64 {
    let step = std::f64::consts::TAU / locations as f64;
    let offsets: Vec<f64> = dataset
        .sessions
        .iter()
        .map(|s| s.rig_params.get("yaw_offset_rad").and_then(|v| v.parse().ok()).unwrap_or(0.0))
        .collect();
    match offsets.first() {
        Some(&first) if offsets.iter().all(|&o| o == first) => (first / step).round() as i64,
        _ => 0,
    }
}
