use std::path::PathBuf;

use anyhow::{Context as _, Result};
use clap::Args;
use feel_log::WriterOptions;
use feel_record::{Pacing, RecordError, RecordOptions, SessionLabel, record_session_watched};
use indicatif::{ProgressBar, ProgressStyle};

use crate::Outcome;
use crate::rig::{RigArgs, Rigs};

#[derive(Args)]
pub struct RecordArgs {
    #[command(flatten)]
    rig: RigArgs,
    /// Object on the base: on the simulator triangle, cylinder, ball1, ball2, box1 or box2; on a
    /// real rig (--rig ros2) any label of letters, digits, '_' and '-' (mug, bottle, …).
    #[arg(long)]
    object: String,
    /// Session number (selects the simulator's placement noise).
    #[arg(long)]
    session: u32,
    /// Seed of the simulator's noise.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Output MCAP file.
    #[arg(long, short = 'o')]
    out: PathBuf,
    /// Replace the output if it exists.
    #[arg(long)]
    force: bool,
    /// Pace the recording to the wall clock instead of running as fast as possible.
    #[arg(long)]
    realtime: bool,
    /// With --realtime: rig seconds per wall second.
    #[arg(long, default_value_t = 1.0, requires = "realtime")]
    speed: f64,
    /// Where the simulator's virtual clock starts, s since the Unix epoch (its stamps count
    /// from 0, 1970-01-01T00:00:00Z, by default; e.g. 1765000000 for late 2025). A real rig
    /// keeps its driver's stamps.
    #[arg(long, default_value_t = 0)]
    stamp_base: u64,
    /// zstd compression level of the chunks (0: zstd's default).
    #[arg(long, default_value_t = 0)]
    compression_level: u32,
    #[command(flatten)]
    tf: TfArgs,
    #[command(flatten)]
    view: crate::live_view::LiveViewArgs,
}

/// The rig's transforms in what a command records.
#[derive(Args)]
pub struct TfArgs {
    /// Rate of `/tf`, the hand's link transforms for 3-D viewers such as Foxglove, Hz (0: no
    /// `/tf`, `/tf_static` or `/robot_description`). The joint states stay at the rig's rate.
    #[arg(long, value_name = "HZ", default_value_t = 10.0)]
    tf_rate: f64,
}

impl TfArgs {
    /// The interval between `/tf` messages, ns (0: none), or a usage error.
    pub fn period_nanos(&self) -> Result<u64> {
        let rate = self.tf_rate;
        if !(rate == 0.0 || (0.01..=10_000.0).contains(&rate)) {
            return Err(crate::UsageError(format!(
                "--tf-rate {rate} Hz: give 0 (no transforms) or a rate from 0.01 to 10000 Hz"
            ))
            .into());
        }
        Ok(if rate == 0.0 { 0 } else { (1e9 / rate).round() as u64 })
    }
}

pub fn run(args: RecordArgs) -> Result<Outcome> {
    let mut rigs = Rigs::new(&args.rig)?;
    rigs.check_object(&args.object)?;
    if !(args.speed.is_finite() && (1e-3..=1e6).contains(&args.speed)) {
        return Err(crate::usage(format!("--speed must be from 0.001 to 1000000, got {}", args.speed)));
    }
    crate::output::refuse_existing(&args.out, args.force)?;
    if let Some(parent) = args.out.parent().filter(|p| !p.as_os_str().is_empty()) {
        std::fs::create_dir_all(parent)
            .with_context(|| format!("{}: creating its folder {}", args.out.display(), parent.display()))?;
    }
    if args.stamp_base != 0 && rigs.kind() != crate::rig::RigKind::Sim {
        return Err(crate::UsageError(
            "--stamp-base sets the simulator's clock; a real rig keeps its driver's stamps".into(),
        )
        .into());
    }
    let stamp_base_nanos = args
        .stamp_base
        .checked_mul(1_000_000_000)
        // A ROS 2 time holds 2^31 − 1 s; leave room for the session itself.
        .filter(|n| *n <= (i32::MAX as u64 - 1_000_000) * 1_000_000_000)
        .ok_or_else(|| {
            crate::UsageError(format!("--stamp-base {} s is beyond what a ROS 2 time holds", args.stamp_base))
        })?;
    let tf_period_nanos = args.tf.period_nanos()?;
    let protocol = rigs.protocol()?;
    let mut rig = rigs.get(&args.object, args.session, args.seed)?;
    let options = RecordOptions {
        writer: WriterOptions { compression_level: args.compression_level, tf_period_nanos },
        pacing: if args.realtime { Pacing::Realtime { speed: args.speed } } else { Pacing::Virtual },
        stamp_base_nanos,
        protocol,
    };
    let label = SessionLabel { object: args.object.clone(), session: args.session, seed: args.seed };
    let bar = ProgressBar::new(options.protocol.locations as u64).with_style(
        ProgressStyle::with_template("{prefix} [{bar:30}] {pos}/{len} contacts {elapsed}")
            .unwrap_or_else(|_| ProgressStyle::default_bar())
            .progress_chars("=> "),
    );
    bar.set_prefix(format!("recording {} session {}", args.object, args.session));
    let mut watcher = args.view.open()?;
    let recorded = record_session_watched(
        rig.as_mut(),
        &label,
        &options,
        &args.out,
        &mut |done, _| bar.set_position(done as u64),
        watcher.watch(),
    );
    bar.finish_and_clear();
    watcher.finish();
    crate::rig::warn_skipped(rig.as_mut());
    let summary = match recorded {
        Ok(summary) => summary,
        // The rig failed part way: what was recorded is in the file.
        Err(
            error @ (RecordError::ContactFailed { contact, .. } | RecordError::WriteFailed { contact, .. }),
        ) if contact > 0 => {
            eprintln!("error: {error}");
            crate::say_if_disk_full(&error);
            return Ok(Outcome::DataLoss);
        }
        Err(error) => {
            return Err(anyhow::Error::new(error).context(format!("recording {}", args.out.display())));
        }
    };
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
