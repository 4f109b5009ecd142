use std::path::{Path, PathBuf};

use anyhow::{Context, Result};
use clap::Args;
use feel_explore::{ExploreSpec, explore_watched};
use feel_model::{ModelFile, blake3_hex};
use feel_record::SessionLabel;

use crate::args::{check_cap, parse_thresholds, policy_names};
use crate::output::refuse_existing;
use crate::rig::{RigArgs, Rigs};
use crate::{Outcome, usage};

#[derive(Args)]
pub struct ExploreArgs {
    #[command(flatten)]
    rig: RigArgs,
    /// The model file.
    #[arg(long, short = 'm')]
    model: PathBuf,
    /// Object on the base, or all (the model's classes). Repeatable: the batch runs every object.
    #[arg(long = "object", required = true)]
    objects: Vec<String>,
    /// Exploration policy (passive, sweep, familiarity, novelty, infogain, or all). Repeatable.
    #[arg(long = "policy", required = true)]
    policies: Vec<String>,
    /// Belief thresholds: values and start:step:end ranges, comma-separated; repeatable (the paper's real-time batch: 0,0.5,0.99).
    #[arg(long = "threshold", visible_alias = "thresholds", default_value = "0.99")]
    thresholds: Vec<String>,
    /// Episodes per object, policy and threshold.
    #[arg(long = "repeats", visible_alias = "repeat", default_value_t = 1)]
    repeat: u32,
    /// Session number of the first episode; episode r uses session + r (it keys the
    /// simulator's placement noise and the episode's random stream).
    #[arg(long, default_value_t = 100)]
    session: u32,
    /// Seed of the simulator's noise and of every episode's stream.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Most contacts per episode.
    #[arg(long, default_value_t = 100)]
    cap: usize,
    #[command(flatten)]
    perceive: crate::perceive::PerceiveArgs,
    /// Output: an .mcap file for a single episode, else a folder.
    #[arg(long, short = 'o')]
    out: PathBuf,
    #[command(flatten)]
    tf: crate::record::TfArgs,
    /// Replace outputs that exist.
    #[arg(long)]
    force: bool,
    #[command(flatten)]
    view: crate::live_view::LiveViewArgs,
}

pub fn run(args: ExploreArgs) -> Result<Outcome> {
    let (model, model_bytes) = ModelFile::read(&args.model)?;
    let log_model = model.log_model();
    let Plan { names, objects, thresholds, episodes } = plan(&args, &model)?;
    let single = episodes == 1;
    let writer = feel_log::WriterOptions {
        tf_period_nanos: args.tf.period_nanos()?,
        ..feel_log::WriterOptions::default()
    };
    if !single {
        batch_folder(&args.out, episodes)?;
    }
    let hash = blake3_hex(&model_bytes);
    let mut rigs = Rigs::new(&args.rig)?;
    check_hand(&model, &rigs, &args.model)?;
    let protocol = rigs.protocol()?;
    model.check_protocol(&protocol).map_err(|e| anyhow::anyhow!("{}: {e}", args.model.display()))?;
    for object in &objects {
        rigs.check_object(object)?;
    }
    let exploration = args.perceive.options(protocol.locations);
    let mut watcher = args.view.open()?;
    // (policy, threshold) → per object (wrong, episodes, contacts)
    let mut tally = vec![vec![vec![(0u32, 0u32, 0usize); objects.len()]; thresholds.len()]; names.len()];
    let mut done = 0usize;
    for (p, name) in names.iter().enumerate() {
        let policy = feel_replay::policy_for_model(name, &model, &log_model)?;
        for (t, &threshold) in thresholds.iter().enumerate() {
            for (o, object) in objects.iter().enumerate() {
                for r in 0..args.repeat {
                    let session = args.session + r;
                    let out = if single {
                        args.out.clone()
                    } else {
                        args.out.join(format!("{object}-{name}-b{threshold:.2}-s{session:03}.mcap"))
                    };
                    refuse_existing(&out, args.force)?;
                    let mut rig = rigs.get(object, session, args.seed)?;
                    if done == 0
                        && let Some(warning) = model.rate_warning_for(&[rig.rate_hz()])
                    {
                        eprintln!("warning: {warning}");
                    }
                    let spec = ExploreSpec {
                        label: SessionLabel { object: object.clone(), session, seed: args.seed },
                        policy: policy.as_ref(),
                        threshold,
                        exploration: exploration.clone(),
                        cap: args.cap,
                        classes: model.classes.clone(),
                        model_blake3: hash.clone(),
                        protocol: protocol.clone(),
                        writer,
                    };
                    let ended = explore_watched(rig.as_mut(), &spec, &log_model, &out, watcher.watch());
                    crate::rig::warn_skipped(rig.as_mut());
                    let end = match ended {
                        Ok(end) => end,
                        Err(error @ feel_explore::ExploreError::Stopped { contacts, .. }) if contacts > 0 => {
                            eprintln!("error: {error}");
                            crate::say_if_disk_full(&error);
                            return Ok(Outcome::DataLoss);
                        }
                        Err(error) => {
                            return Err(error).with_context(|| format!("exploring into {}", out.display()));
                        }
                    };
                    let decided = &model.classes[end.decided_class];
                    done += 1;
                    let progress = if single { String::new() } else { format!("[{done} of {episodes}] ") };
                    eprintln!(
                        "{progress}{}: {object}, {name}, β {threshold}: decided {decided} after {} contact{}{}",
                        out.display(),
                        end.contacts,
                        if end.contacts == 1 { "" } else { "s" },
                        if end.capped { " (capped)" } else { "" }
                    );
                    let cell = &mut tally[p][t][o];
                    cell.0 += u32::from(decided != object);
                    cell.1 += 1;
                    cell.2 += end.contacts;
                }
            }
        }
    }
    watcher.finish();
    print_tally(&names, &thresholds, &tally)?;
    Ok(Outcome::Ok)
}

/// What a batch explores: its policies, objects and thresholds, and the
/// episodes they make with the repeats.
struct Plan {
    names: Vec<&'static str>,
    objects: Vec<String>,
    thresholds: Vec<f64>,
    episodes: usize,
}

/// The batch the arguments ask for, checked against the model.
fn plan(args: &ExploreArgs, model: &ModelFile) -> Result<Plan> {
    let names = policy_names(&args.policies)?;
    let objects: Vec<String> =
        if args.objects.iter().any(|o| o == "all") { model.classes.clone() } else { args.objects.clone() };
    let thresholds = parse_thresholds(&args.thresholds.join(","))?;
    for object in &objects {
        if !model.classes.contains(object) {
            return Err(usage(format!(
                "object '{object}' is not one of the model's classes ({})",
                model.classes.join(", ")
            )));
        }
    }
    check_cap(args.cap)?;
    let episodes = objects.len() * names.len() * thresholds.len() * args.repeat as usize;
    if episodes == 0 {
        return Err(usage("--repeats must be at least 1"));
    }
    Ok(Plan { names, objects, thresholds, episodes })
}

/// The folder of a batch of `episodes` live sessions, created.
fn batch_folder(out: &Path, episodes: usize) -> Result<()> {
    if out.extension().is_some_and(|e| e == "mcap") {
        return Err(usage(format!(
            "{episodes} episodes need a folder for --out, not the file {}",
            out.display()
        )));
    }
    if out.is_file() {
        return Err(usage(format!(
            "{} is a file; --out names a folder for {episodes} episodes",
            out.display()
        )));
    }
    std::fs::create_dir_all(out).with_context(|| format!("creating {}", out.display()))
}

/// The model reads the rig's hand's channels, or it scores other columns.
fn check_hand(model: &ModelFile, rigs: &Rigs, model_path: &Path) -> Result<()> {
    let hand = rigs.hand()?;
    model
        .check_channels(&feel_log::Channels::of_hand(&hand).names(), &format!("the rig's hand (the {hand})"))
        .with_context(|| {
            // A simulated hand of the model's channels, if there is one.
            let other = feel_rig::Hand::ALL
                .into_iter()
                .find(|h| feel_log::Channels::of_hand(h).names() == model.channels)
                .filter(|_| rigs.kind() == crate::rig::RigKind::Sim);
            format!(
                "{}: a model of another hand replays its recordings (feel replay), it cannot explore this rig{}",
                model_path.display(),
                other.map_or(String::new(), |h| format!(" (the simulated {h} has its channels: --hand {})", h.name()))
            )
        })?;
    Ok(())
}

/// One object's episodes of a (policy, threshold): wrong, episodes, contacts.
type Cell = (u32, u32, usize);

/// Error and contacts per policy and threshold, over every object.
fn print_tally(names: &[&str], thresholds: &[f64], tally: &[Vec<Vec<Cell>>]) -> Result<()> {
    out!("policy        β      error %   mean contacts   episodes");
    for (p, name) in names.iter().enumerate() {
        for (t, threshold) in thresholds.iter().enumerate() {
            let cells = &tally[p][t];
            let episodes: u32 = cells.iter().map(|c| c.1).sum();
            let wrong: u32 = cells.iter().map(|c| c.0).sum();
            let contacts: usize = cells.iter().map(|c| c.2).sum();
            out!(
                "{name:12} {threshold:>5.2}   {:>7.1}   {:>13.2}   {episodes:>8}",
                100.0 * f64::from(wrong) / f64::from(episodes),
                contacts as f64 / f64::from(episodes)
            );
        }
    }
    Ok(())
}
