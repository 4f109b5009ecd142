use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use anyhow::{Context, Result, bail};
use clap::Args;
use feel_model::{Dataset, ModelFile, blake3_hex, expand_inputs};
use feel_policy::{Policy, policy_by_name};
use feel_replay::{Draws, ReplayOptions, Streamed, Tally, likelihoods, replay_streamed};
use feel_results::live::{self, LiveKeys};
use feel_results::paths::shown_path;
use feel_results::replay::ReplayTables;
use feel_results::run::{
    ExplorationJson, FileRef, ModelOptionsJson, ProtocolJson, REPLAY_COMMAND, RecordingRef, RunJson,
    StepsRepeats,
};
use indicatif::{ProgressBar, ProgressStyle};

use crate::args::{EpisodeArgs, PAPER_THRESHOLDS, parse_thresholds, policy_names};
use crate::output::{Partial, refuse_existing};
use crate::perceive::PerceiveArgs;
use crate::{Outcome, usage};

#[derive(Args)]
#[command(
    override_usage = "feel replay --model MODEL --policy POLICY… --out DIR [OPTIONS]\n       feel replay [--model MODEL] --verify SESSION…",
    after_help = "Replay re-runs perception and the exploration policies over recorded contacts, off-line (the paper's §IV-A): it computes episodes, it does not publish messages or play a bag back in time (for that, ros2 bag play or the mcap CLI). Results: episodes.parquet, steps.parquet, interestingness.parquet, visits.parquet, run.json (docs/METHOD.md §5)."
)]
pub struct ReplayArgs {
    /// The model file (its test sessions are replayed). With --verify it may be left out: the model whose BLAKE3 the session recorded is looked for beside the sessions, in their parent folders and in the current folder.
    #[arg(long, short = 'm', required_unless_present = "verify")]
    model: Option<PathBuf>,
    /// Exploration policy: passive, sweep, familiarity, novelty, infogain, or all. Repeatable.
    #[arg(long = "policy", required_unless_present = "verify")]
    policies: Vec<String>,
    /// Instead of replaying: re-derive every decision of these live sessions and check them bit for bit.
    #[arg(long, num_args = 1.., conflicts_with_all = ["policies", "out"])]
    verify: Vec<PathBuf>,
    /// Belief thresholds: values and start:step:end ranges, comma-separated; repeatable.
    #[arg(long = "threshold", visible_alias = "thresholds", default_value = PAPER_THRESHOLDS)]
    thresholds: Vec<String>,
    #[command(flatten)]
    episodes: EpisodeArgs,
    /// Keep every step of the first N repetitions of each policy and threshold in steps.parquet ("all" for every one).
    #[arg(long, default_value = "100")]
    steps_repeats: String,
    /// Recordings to replay instead of the files named in the model (same contents required).
    #[arg(long)]
    recordings: Vec<PathBuf>,
    /// Test on these recordings (every session in them) instead of the model's test sessions: e.g. sessions recorded with the object placed differently (feel record --sim yaw_offset_rad=…).
    #[arg(long, value_name = "PATH")]
    test_recordings: Vec<PathBuf>,
    #[command(flatten)]
    perceive: PerceiveArgs,
    /// How a test contact is drawn at a location: with replacement, or a per-episode permutation.
    #[arg(long, value_enum, default_value = "with-replacement")]
    draws: DrawsArg,
    /// Results folder.
    #[arg(long, short = 'o', required_unless_present = "verify")]
    out: Option<PathBuf>,
    /// Replace the results folder if it exists.
    #[arg(long)]
    force: bool,
}

/// How off-line replay draws test contacts.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum DrawsArg {
    /// Uniformly among the true object's test contacts at the location, each time (default).
    WithReplacement,
    /// A per-episode random permutation of them, recycled when exhausted.
    WithoutReplacement,
}

impl DrawsArg {
    pub fn draws(self) -> Draws {
        match self {
            DrawsArg::WithReplacement => Draws::WithReplacement,
            DrawsArg::WithoutReplacement => Draws::WithoutReplacement,
        }
    }
}

fn verify(args: &ReplayArgs) -> Result<Outcome> {
    let given = args.model.as_ref().map(|path| ModelFile::read(path)).transpose()?;
    let mut found: BTreeMap<String, (ModelFile, Vec<u8>)> = BTreeMap::new();
    let mut lossy = false;
    let sessions = expand_inputs(&args.verify)?;
    for path in &sessions {
        let recording = feel_log::Recording::open(path)?;
        let live = LiveKeys::of(&recording.meta.extra);
        let (model, model_bytes) = match &given {
            Some((model, bytes)) => (model, bytes),
            None => {
                let recorded = live.and_then(|l| l.model_blake3).map(str::to_owned).with_context(|| {
                    format!("{}: not a live exploration session (no {})", path.display(), live::MODEL_BLAKE3)
                })?;
                if !found.contains_key(&recorded) {
                    let model_path = feel_model::find_model(path, &recorded).with_context(|| {
                        format!(
                            "{}: no model with its BLAKE3 {}… beside it, in its parent folders or here; give it with --model",
                            path.display(),
                            feel_log::prefix(&recorded, 16)
                        )
                    })?;
                    eprintln!("{}: model {}", path.display(), model_path.display());
                    found.insert(recorded.clone(), ModelFile::read(&model_path)?);
                }
                let (m, b) = &found[&recorded];
                (m, b)
            }
        };
        let log_model = model.log_model();
        let hash = blake3_hex(model_bytes);
        let Some(policy_name) = live.map(|l| l.policy.to_owned()) else {
            bail!(
                "{}: not a live exploration session (its metadata has no {}; record one with feel explore)",
                path.display(),
                live::POLICY
            );
        };
        let policy = feel_replay::policy_for_model(&policy_name, model, &log_model)
            .with_context(|| format!("{}: policy '{policy_name}'", path.display()))?;
        let checked = feel_explore::verify(&recording, policy.as_ref(), &log_model, &model.classes, &hash)?;
        if recording.is_lossy() {
            lossy = true;
            for problem in &recording.problems {
                eprintln!("warning: {}: {problem}", path.display());
            }
            out!(
                "{}: {checked} decisions re-derived bit for bit, but the recording is incomplete (see the warnings)",
                path.display()
            );
        } else {
            out!("{}: {checked} decisions re-derived bit for bit", path.display());
        }
    }
    out!(
        "{} of {} verified{}",
        sessions.len(),
        sessions.len(),
        if lossy { " (some recordings incomplete)" } else { "" }
    );
    Ok(if lossy { Outcome::DataLoss } else { Outcome::Ok })
}

pub fn run(args: ReplayArgs) -> Result<Outcome> {
    if !args.verify.is_empty() {
        return verify(&args);
    }
    let Some(out) = args.out.clone() else { bail!("--out is required") };
    refuse_existing(&out, args.force)?;
    let inputs = args.model.iter().chain(&args.recordings).chain(&args.test_recordings);
    crate::output::refuse_inputs(&out, &inputs.collect::<Vec<_>>())?;
    let thresholds = parse_thresholds(&args.thresholds.join(","))?;
    let names = policy_names(&args.policies)?;
    let Some(steps_repeats) = StepsRepeats::parse(&args.steps_repeats) else {
        return Err(usage(format!("--steps-repeats '{}': expected a number or all", args.steps_repeats)));
    };
    args.episodes.check()?;
    let Some(model_path) = args.model.clone() else { bail!("--model is required") };
    let (model, model_bytes) = ModelFile::read(&model_path)?;
    // The training recordings' contacts only for a policy that looks ahead
    // over them (infogain); otherwise they are checked by BLAKE3 and read
    // for their metadata.
    let looks_ahead = names.iter().any(|n| policy_by_name(n, None).is_none());
    // The log model (a logarithm of every bin) while the recordings are read.
    let (dataset, log_model) =
        rayon::join(|| model.recordings_for(&args.recordings, looks_ahead), || model.log_model());
    let dataset = dataset?;
    let exploration = args.perceive.options(dataset.locations);
    let (test, training, test_dataset) = if args.test_recordings.is_empty() {
        if let Some(warning) = model.rate_warning(&dataset, |s| model.split.is_test(s.session)) {
            eprintln!("warning: {warning}");
        }
        let (test, training) = if looks_ahead {
            likelihoods(&model, &log_model, &dataset, &exploration)?
        } else {
            let scoring = feel_replay::Scoring::for_options(&exploration);
            let test = feel_replay::test_set(&model, &log_model, &dataset, scoring, false)?;
            (test, feel_policy::TrainingLikelihoods::new(model.classes.len(), Vec::new()))
        };
        (test, training, None)
    } else {
        let test_dataset = Dataset::load(&expand_inputs(&args.test_recordings)?)?;
        if let Some(warning) = model.rate_warning(&test_dataset, |_| true) {
            eprintln!("warning: {warning}");
        }
        let scoring = feel_replay::Scoring::for_options(&exploration);
        let test = feel_replay::test_set(&model, &log_model, &test_dataset, scoring, true)?;
        let training = feel_replay::training_likelihoods(&model, &log_model, &dataset)?;
        (test, training, Some(test_dataset))
    };
    let separate_tests = test_dataset.is_some();
    let dataset = test_dataset.unwrap_or(dataset);
    let boxed: Vec<Box<dyn Policy>> =
        names.iter().filter_map(|n| policy_by_name(n, Some(&training))).collect();
    let policies: Vec<&dyn Policy> = boxed.iter().map(|b| b.as_ref()).collect();
    let options = ReplayOptions {
        thresholds,
        repeats: args.episodes.repeats,
        seed: args.episodes.seed,
        cap: args.episodes.cap,
        steps_below_repetition: steps_repeats.below(),
        exploration,
        draws: args.draws.draws(),
    };

    let total = (policies.len() * options.thresholds.len()) as u64 * u64::from(options.repeats);
    let bar = ProgressBar::new(total).with_style(
        ProgressStyle::with_template("replay [{bar:30}] {pos}/{len} episodes {elapsed} (eta {eta})")
            .unwrap_or_else(|_| ProgressStyle::default_bar())
            .progress_chars("=> "),
    );
    let partial = Partial::folder(&out)?;
    let folder = partial.path().to_path_buf();
    let recordings: Vec<(String, String)> =
        dataset.sessions.iter().map(|s| (shown_path(&s.path), s.blake3.clone())).collect();
    let tables = ReplayTables {
        policies: &names,
        classes: &model.classes,
        recordings: &recordings,
        locations: dataset.locations,
        options: &options,
    };
    // Episodes go to the table and the summary as they are made: memory
    // stays flat however many repetitions run.
    let mut writer = tables.writer(&folder)?;
    let mut tally = Tally::new(names.len(), options.thresholds.len(), model.classes.len());
    let streamed = replay_streamed(&policies, &test, &options, &|n| bar.inc(n), &mut |episodes| {
        for e in &episodes {
            tally.add(e);
        }
        writer.push(episodes)
    });
    let totals = match streamed {
        Ok(totals) => totals,
        Err(Streamed::Replay(e)) => return Err(e.into()),
        Err(Streamed::Sink(e)) => return Err(e.into()),
    };
    bar.finish_and_clear();
    writer.finish(&totals)?;
    let run = RunJson {
        recordings: dataset
            .sessions
            .iter()
            .zip(recordings)
            .map(|(s, (path, blake3))| RecordingRef {
                blake3,
                object: s.object.clone(),
                path,
                rig: Some(s.rig_kind.clone()),
                session: s.session,
                test: separate_tests || model.split.is_test(s.session),
            })
            .collect(),
        split: if separate_tests {
            "the model's training sessions; tested on --test-recordings".to_owned()
        } else {
            model.split.description.clone()
        },
        ..run_json(&names, &model, &model_path, &model_bytes, &dataset, &options, steps_repeats)
    };
    run.write(&folder)?;
    partial.commit()?;

    print_summary(&names, &options, &tally)?;
    out!("results in {}", out.display());
    Ok(Outcome::Ok)
}

/// run.json of a replay but its recordings and split (which the caller
/// knows): every option in the CLI's words.
fn run_json(
    names: &[&str],
    model: &ModelFile,
    model_path: &Path,
    model_bytes: &[u8],
    dataset: &Dataset,
    options: &ReplayOptions,
    steps_repeats: StepsRepeats,
) -> RunJson {
    RunJson {
        cap: options.cap,
        // Another hand's results say its channels (the BH8's say none).
        channels: (model.channels.iter().map(String::as_str).ne(feel_log::CHANNEL_NAMES))
            .then(|| model.channels.clone()),
        classes: model.classes.clone(),
        command: REPLAY_COMMAND.to_owned(),
        draws: options.draws.name().to_owned(),
        exploration: ExplorationJson::of(&options.exploration),
        feel_commit: crate::output::GIT_COMMIT.to_owned(),
        feel_version: env!("CARGO_PKG_VERSION").to_owned(),
        model: FileRef { blake3: blake3_hex(model_bytes), path: shown_path(model_path) },
        model_options: ModelOptionsJson::of(&model.histograms.options, &model.channels),
        policies: names.iter().map(|n| (*n).to_owned()).collect(),
        protocol: Some(ProtocolJson {
            location_step_deg: dataset.location_step_deg,
            locations: dataset.locations,
            samples_per_contact: dataset.samples_per_contact,
        }),
        recordings: Vec::new(),
        repeats: options.repeats,
        seed: options.seed,
        split: String::new(),
        steps_repeats,
        thresholds: options.thresholds.clone(),
    }
}

/// The replay's error and contacts per policy and threshold, as printed.
fn print_summary(names: &[&str], options: &ReplayOptions, tally: &Tally) -> Result<()> {
    out!(
        "reading {}, perception {}, draws {}",
        options.exploration.reading.name(),
        options.exploration.perception.name(),
        options.draws.name()
    );
    out!("policy        β      error % (mean ± sd over objects)   contacts (mean ± sd)   capped");
    for row in tally.rows() {
        out!(
            "{:12} {:>5.2}   {:>6.2} ± {:<6.2}                       {:>6.2} ± {:<6.2}       {:>6}",
            names[row.policy],
            options.thresholds[row.threshold],
            row.error_mean_percent,
            row.error_sd_percent,
            row.contacts_mean,
            row.contacts_sd,
            row.capped
        );
    }
    Ok(())
}
