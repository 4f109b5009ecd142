//! `feel study`: why results differ from the paper, as one grid of off-line
//! replays at one belief threshold (docs/METHOD.md §5): readings × policies ×
//! draws × placement regimes × perception, one row per cell, with the
//! diagnostics that explain each cell.

use std::path::PathBuf;

use anyhow::{Context, Result};
use clap::Args;
use feel_model::{Dataset, ModelFile, blake3_hex, expand_inputs};
use feel_policy::{ExplorationOptions, POLICY_NAMES, Perception, Policy, Reading, policy_by_name};
use feel_replay::{
    Draws, ReplayOptions, Scoring, TestSet, replay, summarise, test_set, training_likelihoods,
};
use feel_results::paths::shown_path;
use feel_results::run::FileRef;
use feel_results::study::{
    ANY_READING, RegimeJson, RegimeRig, STUDY_COMMAND, StudyFolder, StudyJson, StudyRecording, StudyRow,
};
use indicatif::{ProgressBar, ProgressStyle};

use crate::args::EpisodeArgs;
use crate::output::{Partial, refuse_existing};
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
    #[command(flatten)]
    episodes: EpisodeArgs,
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
    args.episodes.check()?;
    let (model, model_bytes) = ModelFile::read(&args.model)?;
    let log_model = model.log_model();
    let reference = model.recordings(&[])?;
    let training = training_likelihoods(&model, &log_model, &reference)?;
    let sets = test_sets(&args.regimes, &model, &log_model, reference)?;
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
    let total: u64 = runs.iter().map(|r| r.4.len() as u64 * u64::from(args.episodes.repeats)).sum();
    let bar = ProgressBar::new(total).with_style(
        ProgressStyle::with_template("study [{bar:30}] {pos}/{len} episodes {elapsed} (eta {eta})")
            .unwrap_or_else(|_| ProgressStyle::default_bar())
            .progress_chars("=> "),
    );
    let grid = Grid { args: &args, sets: &sets, offsets: &offsets, classes: model.classes.len() };
    // The runs side by side (each also spreads its episodes over the
    // threads), so that no thread waits for a run's last block; rows (and
    // the first error) in run order. Each episode's result is its own,
    // whichever thread runs it.
    let cells: Vec<Result<Vec<StudyRow>>> = {
        use rayon::prelude::*;
        runs.into_par_iter().map(|run| grid.cells(run, &|n| bar.inc(n))).collect()
    };
    let mut rows: Vec<StudyRow> = Vec::new();
    for cell in cells {
        rows.extend(cell?);
    }
    bar.finish_and_clear();

    let partial = Partial::folder(&args.out)?;
    let study = StudyJson {
        cap: args.episodes.cap,
        command: STUDY_COMMAND.to_owned(),
        feel_commit: crate::output::GIT_COMMIT.to_owned(),
        feel_version: env!("CARGO_PKG_VERSION").to_owned(),
        joint_yaw: false,
        model: FileRef { blake3: blake3_hex(&model_bytes), path: shown_path(&args.model) },
        regimes: sets.iter().map(|(name, dataset, _)| regime_json(name, dataset)).collect(),
        repeats: args.episodes.repeats,
        seed: args.episodes.seed,
        threshold: args.threshold,
        yaw_offsets: match &perceptions[1] {
            Perception::WhatWhere { offsets } => Some(offsets.clone()),
            Perception::Located => None,
        },
    };
    StudyFolder::write(partial.path(), &study, &rows)?;
    partial.commit()?;
    print_cells(&rows)?;
    out!("{} cells; study in {}", rows.len(), args.out.display());
    Ok(Outcome::Ok)
}

/// The test sets: the model's own test sessions (`reference`), then each
/// `--regime NAME=PATH`'s recordings.
fn test_sets(
    regimes: &[String],
    model: &feel_model::ModelFile,
    log_model: &feel_perception::LogModel,
    reference: Dataset,
) -> Result<Vec<(String, Dataset, TestSet)>> {
    let mut sets: Vec<(String, Dataset, TestSet)> = Vec::new();
    let reference_test = test_set(model, log_model, &reference, Scoring::all(), false)?;
    sets.push(("reference".to_owned(), reference, reference_test));
    for regime in regimes {
        let Some((name, path)) = regime.split_once('=') else {
            return Err(usage(format!("--regime '{regime}': expected NAME=PATH")));
        };
        if name.is_empty() || sets.iter().any(|(n, _, _)| n == name) {
            return Err(usage(format!("--regime '{regime}': the name must be new and not empty")));
        }
        let dataset = Dataset::load(&expand_inputs(&[PathBuf::from(path)])?)?;
        let test = test_set(model, log_model, &dataset, Scoring::all(), true)
            .with_context(|| format!("regime {name} ({path})"))?;
        sets.push((name.to_owned(), dataset, test));
    }
    Ok(sets)
}

/// What every cell of the grid shares.
struct Grid<'a> {
    args: &'a StudyArgs,
    sets: &'a [(String, Dataset, TestSet)],
    /// Each regime's placement offset, in location steps mod L.
    offsets: &'a [i64],
    classes: usize,
}

impl Grid<'_> {
    /// One replay of the grid, a row per policy.
    fn cells(&self, run: Run<'_>, progress: &(dyn Fn(u64) + Sync)) -> Result<Vec<StudyRow>> {
        let (set, perception, draws, reading, policies) = run;
        let args = self.args;
        let (regime, _, test) = &self.sets[set];
        let l = self.sets[0].1.locations as i64;
        let mut rows = Vec::new();
        let options = ReplayOptions {
            thresholds: vec![args.threshold],
            repeats: args.episodes.repeats,
            seed: args.episodes.seed,
            cap: args.episodes.cap,
            steps_below_repetition: 0,
            exploration: ExplorationOptions {
                reading: reading.unwrap_or_default(),
                joint_wrist: false,
                perception: perception.clone(),
            },
            draws,
        };
        let results = replay(&policies, test, &options, progress)?;
        for row in summarise(&results.episodes, policies.len(), 1, self.classes) {
            let of_cell: Vec<_> = results.episodes.iter().filter(|e| e.policy == row.policy).collect();
            let wrong = of_cell.iter().filter(|e| e.decided_class != e.true_class).count() as u64;
            let yaw_right = matches!(perception, Perception::WhatWhere { .. }).then(|| {
                of_cell
                    .iter()
                    .filter(|e| {
                        e.diagnostics.yaw_offset.is_some_and(|k| k.rem_euclid(l) == self.offsets[set])
                    })
                    .count() as f64
                    / of_cell.len() as f64
            });
            let policy = policies[row.policy].name();
            rows.push(StudyRow {
                regime: regime.clone(),
                perception: perception.name().to_owned(),
                draws: draws.name().to_owned(),
                reading: reading.map_or(ANY_READING, Reading::name).to_owned(),
                policy: policy.to_owned(),
                threshold: args.threshold,
                episodes: row.episodes,
                wrong,
                error_mean: row.error_mean_percent,
                error_sd: row.error_sd_percent,
                contacts_mean: row.contacts_mean,
                contacts_sd: row.contacts_sd,
                capped: row.capped,
                capped_error: (row.capped > 0).then_some(row.capped_error_percent),
                distinct: row.distinct_locations_mean,
                revisits: row.revisit_fraction,
                map_changes: row.map_changes_mean,
                yaw_right,
                paper_error: feel_report::paper::paper_error(policy, args.threshold),
            });
        }
        Ok(rows)
    }
}

/// The cells, one line each.
fn print_cells(rows: &[StudyRow]) -> Result<()> {
    out!(
        "regime      perception  draws                reading         policy        error %          contacts   distinct  revisits  MAP changes"
    );
    for r in rows {
        out!(
            "{:11} {:11} {:20} {:15} {:12} {:>6.2} ± {:<6.2} {:>7.2}   {:>7.2}   {:>6.1} %  {:>6.2}",
            r.regime,
            r.perception,
            r.draws,
            r.reading,
            r.policy,
            r.error_mean,
            r.error_sd,
            r.contacts_mean,
            r.distinct,
            100.0 * r.revisits,
            r.map_changes
        );
    }
    Ok(())
}

/// A regime as study.json records it: its recordings and the rig they came
/// from, with the placement parameters that define it.
fn regime_json(name: &str, dataset: &Dataset) -> RegimeJson {
    let kinds: std::collections::BTreeSet<&str> =
        dataset.sessions.iter().map(|s| s.rig_kind.as_str()).collect();
    let offsets: std::collections::BTreeSet<String> = dataset
        .sessions
        .iter()
        .map(|s| s.rig_params.get("yaw_offset_rad").cloned().unwrap_or_else(|| "0".into()))
        .collect();
    RegimeJson {
        name: name.to_owned(),
        recordings: dataset
            .sessions
            .iter()
            .map(|s| StudyRecording {
                blake3: s.blake3.clone(),
                object: s.object.clone(),
                path: shown_path(&s.path),
                session: s.session,
            })
            .collect(),
        rig: RegimeRig {
            kinds: kinds.into_iter().map(str::to_owned).collect(),
            yaw_offset_rad: offsets.into_iter().collect(),
        },
    }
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
