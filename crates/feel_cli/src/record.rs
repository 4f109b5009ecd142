use std::path::PathBuf;

use anyhow::{Context, Result, bail};
use clap::{Args, ValueEnum};
use feel_log::WriterOptions;
use feel_record::{Pacing, RecordOptions, SessionLabel, record_session};
use feel_rig::OBJECT_NAMES;
use feel_sim::{SimOptions, SimRig};
use indicatif::{ProgressBar, ProgressStyle};

use crate::Outcome;

#[derive(Clone, Copy, ValueEnum)]
pub enum RigKind {
    /// The built-in BH8 simulator.
    Sim,
}

#[derive(Args)]
pub struct RecordArgs {
    /// Which rig to drive.
    #[arg(long, value_enum, default_value = "sim")]
    rig: RigKind,
    /// Object on the base: triangle, cylinder, ball1, ball2, box1 or box2.
    #[arg(long)]
    object: String,
    /// Session number (selects the simulator's placement noise).
    #[arg(long)]
    session: u32,
    /// Seed of the simulator's noise.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Output MCAP file.
    #[arg(long)]
    out: PathBuf,
    /// Pace the recording to the wall clock instead of running as fast as possible.
    #[arg(long)]
    realtime: bool,
    /// With --realtime: rig seconds per wall second.
    #[arg(long, default_value_t = 1.0, requires = "realtime")]
    speed: f64,
    /// zstd compression level of the chunks (0: zstd's default).
    #[arg(long, default_value_t = 0)]
    compression_level: u32,
}

pub fn run(args: RecordArgs) -> Result<Outcome> {
    if !OBJECT_NAMES.contains(&args.object.as_str()) {
        bail!("unknown object '{}': expected one of {}", args.object, OBJECT_NAMES.join(", "));
    }
    if !(args.speed.is_finite() && args.speed > 0.0) {
        bail!("--speed must be a positive number, got {}", args.speed);
    }
    let mut rig = match args.rig {
        RigKind::Sim => SimRig::new(&args.object, args.session, args.seed, SimOptions::default())?,
    };
    let options = RecordOptions {
        writer: WriterOptions { compression_level: args.compression_level },
        pacing: if args.realtime { Pacing::Realtime { speed: args.speed } } else { Pacing::Virtual },
        ..RecordOptions::default()
    };
    let label = SessionLabel { object: args.object.clone(), session: args.session, seed: args.seed };
    let bar = ProgressBar::new(options.protocol.locations as u64).with_style(
        ProgressStyle::with_template("{prefix} [{bar:30}] {pos}/{len} contacts {elapsed}")
            .unwrap_or_else(|_| ProgressStyle::default_bar())
            .progress_chars("=> "),
    );
    bar.set_prefix(format!("recording {} session {}", args.object, args.session));
    let summary =
        record_session(&mut rig, &label, &options, &args.out, &mut |done, _| bar.set_position(done as u64))
            .with_context(|| format!("recording {}", args.out.display()))?;
    bar.finish_and_clear();
    let bytes = std::fs::metadata(&summary.path).map(|m| m.len()).unwrap_or(0);
    out!(
        "{}: {} session {}, {} contacts, {} samples per channel, {:.1} s of rig time, {:.1} KiB",
        summary.path.display(),
        args.object,
        args.session,
        summary.contacts,
        summary.samples,
        summary.duration_nanos as f64 / 1e9,
        bytes as f64 / 1024.0
    );
    Ok(Outcome::Ok)
}
