//! `feel recover`: a killed or damaged recording as a complete MCAP file.

use std::path::PathBuf;

use anyhow::{Context, Result, bail};
use clap::Args;

use crate::Outcome;

#[derive(Args)]
pub struct RecoverArgs {
    /// The recording (a killed recorder's, or a damaged one).
    file: PathBuf,
    /// The complete MCAP file to write (summary and indexes, every intact contact).
    #[arg(long, short = 'o')]
    out: PathBuf,
    /// Replace the output if it exists.
    #[arg(long)]
    force: bool,
}

pub fn run(args: RecoverArgs) -> Result<Outcome> {
    if args.out.exists() && !args.force {
        bail!("{} exists; give --force to replace it", args.out.display());
    }
    if args.out.canonicalize().ok().is_some_and(|o| Some(o) == args.file.canonicalize().ok()) {
        bail!("{}: recover writes a new file; give another --out", args.file.display());
    }
    let bytes =
        feel_log::read_input(&args.file).with_context(|| format!("reading {}", args.file.display()))?;
    let partial = crate::output::Partial::new(&args.out)?;
    let report = feel_log::recover(&args.file, &bytes, partial.path())?;
    if report.messages == 0 {
        bail!("{}: no intact message to recover", args.file.display());
    }
    // Read back before it takes the final name: a file feel cannot read is
    // never left there.
    let recording = feel_log::Recording::open(partial.path()).with_context(|| {
        format!("{}: the recovered file does not read back; nothing written", args.file.display())
    })?;
    partial.commit()?;
    for damage in &report.damage {
        eprintln!("warning: {}: lost {damage}", args.file.display());
    }
    out!(
        "{}: {} messages on {} channels, {} complete contacts{}",
        args.out.display(),
        report.messages,
        report.channels,
        recording.contacts.len(),
        match (report.lossless(), report.unfinished) {
            (true, true) => " (the source was unfinished; nothing was lost)".to_owned(),
            (true, false) => " (nothing was lost)".to_owned(),
            (false, _) => format!(" ({} damaged parts left out)", report.damage.len()),
        }
    );
    Ok(if report.lossless() { Outcome::Ok } else { Outcome::DataLoss })
}
