use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use anyhow::{Context, Result, bail};
use clap::Args;
use feel_model::{Dataset, ModelFile, blake3_hex, expand_inputs};
use feel_policy::{POLICY_NAMES, Policy, policy_by_name};
use feel_replay::{Draws, ReplayOptions, ReplayResults, likelihoods, replay, summarise};
use feel_tables::Table;
use indicatif::{ProgressBar, ProgressStyle};
use serde_json::json;

use crate::output::{Partial, refuse_existing};
use crate::perceive::{PerceiveArgs, options_json};
use crate::{Outcome, usage};

/// Most belief thresholds one run may have.
const MAX_THRESHOLDS: usize = 1000;

/// The paper's thresholds: 0.00, 0.05, …, 0.95 and 0.99.
const PAPER_THRESHOLDS: &str = "0:0.05:0.95,0.99";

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
    /// Repetitions per policy and threshold.
    #[arg(long, default_value_t = 10_000)]
    repeats: u32,
    /// Seed of every episode's random stream.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Most contacts per episode; an episode that reaches it decides and counts as capped.
    #[arg(long, default_value_t = 100)]
    cap: usize,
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

/// Parses `0:0.05:0.95,0.99`.
pub fn parse_thresholds(text: &str) -> Result<Vec<f64>> {
    let mut values = Vec::new();
    let number = |s: &str| -> Result<f64> {
        s.trim().parse::<f64>().map_err(|_| usage(format!("threshold '{s}' is not a number")))
    };
    for part in text.split(',').map(str::trim).filter(|p| !p.is_empty()) {
        let pieces: Vec<&str> = part.split(':').collect();
        match pieces[..] {
            [single] => values.push(number(single)?),
            [start, step, end] => {
                let (start, step, end) = (number(start)?, number(step)?, number(end)?);
                if step.is_nan() || step <= 0.0 || end < start {
                    return Err(usage(format!(
                        "threshold range '{part}' needs a positive step and end ≥ start"
                    )));
                }
                let count = ((end - start) / step + 1e-9).floor();
                if count.is_nan() || count >= MAX_THRESHOLDS as f64 {
                    return Err(usage(format!(
                        "threshold range '{part}' has {count} steps; at most {MAX_THRESHOLDS} thresholds"
                    )));
                }
                let count = count as u64;
                for i in 0..=count {
                    // Rounded so 0.15 is 0.15, not 0.15000000000000002.
                    values.push(((start + step * i as f64) * 1e10).round() / 1e10);
                }
            }
            _ => return Err(usage(format!("'{part}' is neither a threshold nor a start:step:end range"))),
        }
    }
    if values.is_empty() {
        return Err(usage(format!("no thresholds in '{text}'")));
    }
    if values.len() > MAX_THRESHOLDS {
        return Err(usage(format!("{} thresholds; at most {MAX_THRESHOLDS}", values.len())));
    }
    for &v in &values {
        if !(0.0..1.0).contains(&v) {
            return Err(usage(format!("threshold {v} is outside [0, 1)")));
        }
    }
    values.dedup();
    Ok(values)
}

pub fn policy_names(asked: &[String]) -> Result<Vec<&'static str>> {
    let mut names = Vec::new();
    for name in asked {
        if name == "all" {
            names.extend(POLICY_NAMES);
        } else if let Some(known) = POLICY_NAMES.iter().find(|n| **n == name) {
            names.push(*known);
        } else {
            return Err(usage(format!(
                "unknown policy '{name}': expected {} or all",
                POLICY_NAMES.join(", ")
            )));
        }
    }
    let mut unique = Vec::new();
    for n in names {
        if !unique.contains(&n) {
            unique.push(n);
        }
    }
    Ok(unique)
}

/// The policy called `name`; for a look-ahead policy (infogain) the training
/// contacts are read from the model's recordings (checked unchanged).
pub fn live_policy(
    name: &str,
    model: &ModelFile,
    log_model: &feel_perception::LogModel,
) -> Result<Box<dyn Policy>> {
    if let Some(policy) = policy_by_name(name, None) {
        return Ok(policy);
    }
    let dataset = model_recordings(model, &[])?;
    let training =
        feel_replay::training_likelihoods(model, log_model, &dataset).map_err(anyhow::Error::msg)?;
    policy_by_name(name, Some(&training)).with_context(|| format!("unknown policy '{name}'"))
}

/// The recordings a model was trained and tested on, checked unchanged.
pub fn model_recordings(model: &ModelFile, given: &[PathBuf]) -> Result<Dataset> {
    let files: Vec<PathBuf> = if given.is_empty() {
        model.inputs.iter().map(|i| PathBuf::from(&i.path)).collect()
    } else {
        expand_inputs(given)?
    };
    let dataset = Dataset::load(&files)?;
    for session in &dataset.sessions {
        let known = model.inputs.iter().find(|i| i.object == session.object && i.session == session.session);
        match known {
            Some(input) if input.blake3 == session.blake3 => {}
            Some(input) => bail!(
                "{}: its contents differ from the {} the model was trained with (blake3 {} vs {})",
                session.path.display(),
                input.path,
                feel_log::prefix(&session.blake3, 16),
                feel_log::prefix(&input.blake3, 16)
            ),
            None => bail!(
                "{}: {} session {} is not among the model's recordings",
                session.path.display(),
                session.object,
                session.session
            ),
        }
    }
    Ok(dataset)
}

/// The `.feel` file whose BLAKE3 is `hash`, looked for beside `session`, in
/// its parent folders (up to three) and in the current folder.
fn find_model(session: &Path, hash: &str) -> Option<PathBuf> {
    let mut folders: Vec<PathBuf> = session.ancestors().skip(1).take(4).map(Path::to_path_buf).collect();
    folders.push(PathBuf::from("."));
    for folder in folders {
        let folder = if folder.as_os_str().is_empty() { PathBuf::from(".") } else { folder };
        let Ok(entries) = std::fs::read_dir(&folder) else { continue };
        let mut candidates: Vec<PathBuf> = entries
            .flatten()
            .map(|e| e.path())
            .filter(|p| p.extension().is_some_and(|e| e == "feel"))
            .collect();
        candidates.sort();
        for candidate in candidates {
            if feel_log::read_input(&candidate).is_ok_and(|bytes| blake3_hex(&bytes) == hash) {
                return Some(candidate);
            }
        }
    }
    None
}

fn verify(args: &ReplayArgs) -> Result<Outcome> {
    let given = args.model.as_ref().map(|path| read_model(path)).transpose()?;
    let mut found: BTreeMap<String, (ModelFile, Vec<u8>)> = BTreeMap::new();
    let mut lossy = false;
    let sessions = expand_inputs(&args.verify)?;
    for path in &sessions {
        let recording = feel_log::Recording::open(path)?;
        let (model, model_bytes) = match &given {
            Some((model, bytes)) => (model, bytes),
            None => {
                let recorded =
                    recording.meta.extra.get("explore.model_blake3").cloned().with_context(|| {
                        format!(
                            "{}: not a live exploration session (no explore.model_blake3)",
                            path.display()
                        )
                    })?;
                if !found.contains_key(&recorded) {
                    let model_path = find_model(path, &recorded).with_context(|| {
                        format!(
                            "{}: no model with its BLAKE3 {}… beside it, in its parent folders or here; give it with --model",
                            path.display(),
                            feel_log::prefix(&recorded, 16)
                        )
                    })?;
                    eprintln!("{}: model {}", path.display(), model_path.display());
                    found.insert(recorded.clone(), read_model(&model_path)?);
                }
                let (m, b) = &found[&recorded];
                (m, b)
            }
        };
        let log_model = model.log_model();
        let hash = blake3_hex(model_bytes);
        let Some(policy_name) = recording.meta.extra.get("explore.policy").cloned() else {
            bail!(
                "{}: not a live exploration session (its metadata has no explore.policy; record one with feel explore)",
                path.display()
            );
        };
        let policy = live_policy(&policy_name, model, &log_model)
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

/// The bounds every replay-like command puts on repetitions and the cap.
pub fn check_repeats_and_cap(repeats: u32, cap: usize) -> Result<()> {
    if !(1..=10_000_000).contains(&repeats) {
        return Err(usage(format!("--repeats {repeats} is not 1 to 10,000,000")));
    }
    if !(1..=100_000).contains(&cap) {
        return Err(usage(format!("--cap {cap} is not 1 to 100,000")));
    }
    Ok(())
}

/// A model file and its bytes (whose BLAKE3 results record).
pub fn read_model(path: &Path) -> Result<(ModelFile, Vec<u8>)> {
    let bytes = feel_log::read_input(path).with_context(|| format!("reading {}", path.display()))?;
    let model = ModelFile::from_bytes(path, &bytes)?;
    Ok((model, bytes))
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
    let steps_below = match args.steps_repeats.as_str() {
        "all" => u32::MAX,
        n => n.parse().with_context(|| format!("--steps-repeats '{n}': expected a number or all"))?,
    };
    check_repeats_and_cap(args.repeats, args.cap)?;
    let Some(model_path) = args.model.clone() else { bail!("--model is required") };
    let (model, model_bytes) = read_model(&model_path)?;
    let dataset = model_recordings(&model, &args.recordings)?;
    let log_model = model.log_model();
    let exploration = args.perceive.options(dataset.locations);
    let (test, training, test_dataset) = if args.test_recordings.is_empty() {
        if let Some(warning) = model.rate_warning(&dataset, |s| model.split.is_test(s.session)) {
            eprintln!("warning: {warning}");
        }
        let (test, training) =
            likelihoods(&model, &log_model, &dataset, &exploration).map_err(anyhow::Error::msg)?;
        (test, training, None)
    } else {
        let test_dataset = Dataset::load(&expand_inputs(&args.test_recordings)?)?;
        if let Some(warning) = model.rate_warning(&test_dataset, |_| true) {
            eprintln!("warning: {warning}");
        }
        let scoring = feel_replay::Scoring::for_options(&exploration);
        let test = feel_replay::test_set(&model, &log_model, &test_dataset, scoring, true)
            .map_err(anyhow::Error::msg)?;
        let training =
            feel_replay::training_likelihoods(&model, &log_model, &dataset).map_err(anyhow::Error::msg)?;
        (test, training, Some(test_dataset))
    };
    let separate_tests = test_dataset.is_some();
    let dataset = test_dataset.unwrap_or(dataset);
    let boxed: Vec<Box<dyn Policy>> =
        names.iter().filter_map(|n| policy_by_name(n, Some(&training))).collect();
    let policies: Vec<&dyn Policy> = boxed.iter().map(|b| b.as_ref()).collect();
    let options = ReplayOptions {
        thresholds,
        repeats: args.repeats,
        seed: args.seed,
        cap: args.cap,
        steps_below_repetition: steps_below,
        exploration,
        draws: args.draws.draws(),
    };

    let total = (policies.len() * options.thresholds.len()) as u64 * u64::from(options.repeats);
    let bar = ProgressBar::new(total).with_style(
        ProgressStyle::with_template("replay [{bar:30}] {pos}/{len} episodes {elapsed} (eta {eta})")
            .unwrap_or_else(|_| ProgressStyle::default_bar())
            .progress_chars("=> "),
    );
    let results = replay(&policies, &test, &options, &|n| bar.inc(n))?;
    bar.finish_and_clear();

    let partial = Partial::folder(&out)?;
    let folder = partial.path().to_path_buf();
    write_results(&folder, &names, &model, &dataset, &options, &results)?;
    let mut run = json!({
        "feel_version": env!("CARGO_PKG_VERSION"),
        "feel_commit": crate::output::GIT_COMMIT,
        "command": "replay",
        "model": { "path": crate::output::shown_path(&model_path), "blake3": blake3_hex(&model_bytes) },
        "model_options": serde_json::to_value(&model.histograms.options)?,
        "split": if separate_tests { "the model's training sessions; tested on --test-recordings".to_owned() } else { model.split.description.clone() },
        "policies": names,
        "thresholds": options.thresholds,
        "repeats": options.repeats,
        "seed": options.seed,
        "cap": options.cap,
        "steps_repeats": args.steps_repeats,
        "exploration": options_json(&options.exploration),
        "draws": options.draws.name(),
        "classes": model.classes,
        "protocol": {
            "locations": dataset.locations,
            "location_step_deg": dataset.location_step_deg,
            "samples_per_contact": dataset.samples_per_contact,
        },
        "recordings": dataset.sessions.iter().map(|s| json!({
            "path": crate::output::shown_path(&s.path),
            "blake3": s.blake3,
            "object": s.object,
            "session": s.session,
            "rig": s.rig_kind,
            "test": separate_tests || model.split.is_test(s.session),
        })).collect::<Vec<_>>(),
    });
    // Another hand's results say its channels (the BH8's say none: their
    // run.json keeps its bytes).
    if model.channels.iter().map(String::as_str).ne(feel_log::CHANNEL_NAMES) {
        run["channels"] = json!(model.channels);
    }
    let run_path = folder.join("run.json");
    std::fs::write(&run_path, serde_json::to_string_pretty(&run)? + "\n")
        .with_context(|| format!("writing {}", run_path.display()))?;
    partial.commit()?;

    out!(
        "reading {}, perception {}, draws {}",
        options.exploration.reading.name(),
        options.exploration.perception.name(),
        options.draws.name()
    );
    out!("policy        β      error % (mean ± sd over objects)   contacts (mean ± sd)   capped");
    for row in summarise(&results.episodes, names.len(), options.thresholds.len(), model.classes.len()) {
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
    out!("results in {}", out.display());
    Ok(Outcome::Ok)
}

fn write_results(
    out: &Path,
    names: &[&str],
    model: &ModelFile,
    dataset: &Dataset,
    options: &ReplayOptions,
    results: &ReplayResults,
) -> Result<()> {
    let classes = &model.classes;
    let class_names: Vec<&str> = classes.iter().map(String::as_str).collect();
    let e = &results.episodes;
    // One pass over the episodes (hundreds of thousands of them): a pass per
    // column would read them all again for each.
    let rows = e.len();
    let (mut policy, mut threshold, mut repetition) =
        (Vec::with_capacity(rows), Vec::with_capacity(rows), Vec::with_capacity(rows));
    let (mut true_class, mut decided_class, mut correct) =
        (Vec::with_capacity(rows), Vec::with_capacity(rows), Vec::with_capacity(rows));
    let (mut contacts, mut capped, mut first_location) =
        (Vec::with_capacity(rows), Vec::with_capacity(rows), Vec::with_capacity(rows));
    let (mut distinct, mut map_changes, mut yaw_offset) =
        (Vec::with_capacity(rows), Vec::with_capacity(rows), Vec::with_capacity(rows));
    for x in e {
        policy.push(x.policy);
        threshold.push(options.thresholds[x.threshold]);
        repetition.push(x.repetition);
        true_class.push(x.true_class);
        decided_class.push(x.decided_class);
        correct.push(x.true_class == x.decided_class);
        contacts.push(x.contacts as u32);
        capped.push(x.capped);
        first_location.push(x.first_location as u32);
        distinct.push(x.diagnostics.distinct_locations);
        map_changes.push(x.diagnostics.map_changes);
        yaw_offset.push(x.diagnostics.yaw_offset.unwrap_or(0));
    }
    let mut episodes = Table::new();
    episodes
        .str_of("policy", names, policy.into_iter())
        .f64("threshold", threshold)
        .u32("repetition", repetition)
        .str_of("true_class", &class_names, true_class.into_iter())
        .str_of("decided_class", &class_names, decided_class.into_iter())
        .bool("correct", correct)
        .u32("contacts", contacts)
        .bool("capped", capped)
        .u32("first_location", first_location)
        .u32("distinct_locations", distinct)
        .u32("map_changes", map_changes)
        .str_const("reading", options.exploration.reading.name(), rows)
        .str_const("perception", options.exploration.perception.name(), rows)
        .str_const("draws", options.draws.name(), rows);
    if matches!(options.exploration.perception, feel_policy::Perception::WhatWhere { .. }) {
        episodes.i64("yaw_offset", yaw_offset);
    }
    episodes.write_parquet(&out.join("episodes.parquet"))?;

    // One row per step of the episodes whose steps were kept.
    let kept: Vec<(&feel_replay::EpisodeResult, usize, &feel_replay::Step)> = e
        .iter()
        .filter_map(|x| x.steps.as_ref().map(|s| (x, s)))
        .flat_map(|(x, steps)| steps.iter().enumerate().map(move |(i, s)| (x, i + 1, s)))
        .collect();
    let paths: Vec<String> = dataset.sessions.iter().map(|s| crate::output::shown_path(&s.path)).collect();
    let paths: Vec<&str> = paths.iter().map(String::as_str).collect();
    let hashes: Vec<&str> = dataset.sessions.iter().map(|s| s.blake3.as_str()).collect();
    let mut steps = Table::new();
    steps
        .str_of("policy", names, kept.iter().map(|(x, _, _)| x.policy))
        .f64("threshold", kept.iter().map(|(x, _, _)| options.thresholds[x.threshold]).collect())
        .u32("repetition", kept.iter().map(|(x, _, _)| x.repetition).collect())
        .u32("step", kept.iter().map(|(_, i, _)| *i as u32).collect())
        .u32("location", kept.iter().map(|(_, _, s)| s.location as u32).collect())
        .str_of("recording", &paths, kept.iter().map(|(_, _, s)| s.source.recording as usize))
        .str_of("recording_blake3", &hashes, kept.iter().map(|(_, _, s)| s.source.recording as usize))
        .u32("contact", kept.iter().map(|(_, _, s)| s.source.contact).collect());
    for (n, class) in classes.iter().enumerate() {
        steps.f64(&format!("posterior_{class}"), kept.iter().map(|(_, _, s)| s.posterior[n]).collect());
    }
    for location in 0..dataset.locations {
        steps.opt_f64(
            &format!("interestingness_{location:02}"),
            kept.iter().map(|(_, _, s)| s.interestingness.as_ref().map(|i| i[location])).collect(),
        );
    }
    steps.write_parquet(&out.join("steps.parquet"))?;

    // One row per (policy, β, class, location).
    struct MapRow<'a> {
        policy: &'a str,
        threshold: f64,
        class: &'a str,
        location: u32,
        mean: f64,
        steps: u64,
    }
    let mut rows = Vec::new();
    for block in &results.interestingness {
        for (n, class) in classes.iter().enumerate() {
            for (location, sum) in block.sum[n].iter().enumerate() {
                let steps = block.steps[n];
                rows.push(MapRow {
                    policy: names[block.policy],
                    threshold: options.thresholds[block.threshold],
                    class,
                    location: location as u32,
                    mean: if steps == 0 { f64::NAN } else { sum / steps as f64 },
                    steps,
                });
            }
        }
    }
    let mut interest = Table::new();
    interest
        .str("policy", rows.iter().map(|r| r.policy.to_owned()).collect())
        .f64("threshold", rows.iter().map(|r| r.threshold).collect())
        .str("class", rows.iter().map(|r| r.class.to_owned()).collect())
        .u32("location", rows.iter().map(|r| r.location).collect())
        .f64("mean_interestingness", rows.iter().map(|r| r.mean).collect())
        .u64("steps", rows.iter().map(|r| r.steps).collect());
    interest.write_parquet(&out.join("interestingness.parquet"))?;

    // One row per (policy, β, class, location): how often it was touched.
    let mut visit_rows: Vec<(&str, f64, &str, u32, u64, f64)> = Vec::new();
    for v in &results.visits {
        for (n, class) in classes.iter().enumerate() {
            let total: u64 = v.contacts[n].iter().sum();
            for (location, &count) in v.contacts[n].iter().enumerate() {
                let fraction = if total == 0 { f64::NAN } else { count as f64 / total as f64 };
                let row = (
                    names[v.policy],
                    options.thresholds[v.threshold],
                    class.as_str(),
                    location as u32,
                    count,
                    fraction,
                );
                visit_rows.push(row);
            }
        }
    }
    let mut visits = Table::new();
    visits
        .str("policy", visit_rows.iter().map(|r| r.0.to_owned()).collect())
        .f64("threshold", visit_rows.iter().map(|r| r.1).collect())
        .str("class", visit_rows.iter().map(|r| r.2.to_owned()).collect())
        .u32("location", visit_rows.iter().map(|r| r.3).collect())
        .u64("contacts", visit_rows.iter().map(|r| r.4).collect())
        .f64("fraction", visit_rows.iter().map(|r| r.5).collect());
    visits.write_parquet(&out.join("visits.parquet"))?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paper_thresholds_parse_to_21_values() {
        let t = parse_thresholds(PAPER_THRESHOLDS).unwrap();
        assert_eq!(t.len(), 21);
        assert_eq!(t[3], 0.15);
        assert_eq!(t[19], 0.95);
        assert_eq!(t[20], 0.99);
        assert_eq!(parse_thresholds("0.0, 0.5,0.99").unwrap(), [0.0, 0.5, 0.99]);
        assert!(parse_thresholds("1.0").is_err());
        assert!(parse_thresholds("0:0:1").is_err());
        assert!(parse_thresholds("x").is_err());
    }
}
