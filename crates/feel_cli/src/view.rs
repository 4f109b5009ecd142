use std::path::PathBuf;

use anyhow::Result;
use clap::Args;

use crate::Outcome;

#[derive(Args)]
pub struct ViewArgs {
    /// Recordings and live sessions (.mcap, or folders of them) and replay results folders (with run.json).
    #[arg(required = true)]
    inputs: Vec<PathBuf>,
    /// The .rrd file to write (default: feel.rrd), to open later with `rerun FILE.rrd`; `-`
    /// streams it to standard output, for `feel view … --out - | rerun -`.
    #[arg(short, long, conflicts_with = "spawn")]
    out: Option<PathBuf>,
    /// Start a Rerun viewer (the `rerun` executable on PATH) and stream to it.
    #[arg(long)]
    spawn: bool,
    /// Replace the .rrd file if it exists.
    #[arg(long)]
    force: bool,
    /// Episodes per policy and threshold drawn from replay results.
    #[arg(long, default_value_t = 3)]
    episodes: u32,
}

/// Without the `view` feature (how `cargo xtask reproduce` builds feel, so
/// that it does not wait for Rerun's build): say how to get the viewer.
#[cfg(not(feature = "view"))]
pub fn run(_args: ViewArgs) -> Result<Outcome> {
    anyhow::bail!(
        "this feel was built without the Rerun viewer (cargo xtask reproduce builds it so, to skip Rerun's long \
         first build); build the full feel with `cargo build --release -p feel_cli` and run target/release/feel view"
    )
}

#[cfg(feature = "view")]
pub fn run(args: ViewArgs) -> Result<Outcome> {
    use feel_view::{ViewOptions, ViewTarget, log_inputs, open};
    use std::io::IsTerminal as _;
    let out =
        if args.spawn { None } else { Some(args.out.clone().unwrap_or_else(|| PathBuf::from("feel.rrd"))) };
    let to_stdout = out.as_deref().is_some_and(crate::output::is_stdout);
    if to_stdout && std::io::stdout().is_terminal() {
        return Err(crate::usage(
            "--out -: standard output is a terminal; pipe it to a viewer (feel view … --out - | rerun -) or give an .rrd file",
        ));
    }
    let file = out.as_deref().filter(|_| !to_stdout);
    if let Some(out) = file
        && out.extension().is_none_or(|e| e != "rrd")
    {
        return Err(crate::usage(format!(
            "{}: the output must be an .rrd file (or - for standard output)",
            out.display()
        )));
    }
    if let Some(out) = file {
        crate::output::refuse_existing(out, args.force)?;
    }
    let partial = file.map(crate::output::Partial::new).transpose()?;
    let target = match (&partial, to_stdout) {
        (Some(partial), _) => ViewTarget::File(partial.path()),
        (None, true) => ViewTarget::Stdout,
        (None, false) => ViewTarget::Spawn,
    };
    let rec = open(target).map_err(|e| match e {
        feel_view::ViewError::NoViewer(_) => anyhow::anyhow!("{e} (--out FILE.rrd writes one)"),
        other => other.into(),
    })?;
    let bar = indicatif::ProgressBar::new(0).with_style(
        indicatif::ProgressStyle::with_template("view [{bar:30}] {pos}/{len} inputs {elapsed}")
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar())
            .progress_chars("=> "),
    );
    let logged =
        log_inputs(&rec, &args.inputs, &ViewOptions { episodes: args.episodes }, &mut |done, total| {
            bar.set_length(total as u64);
            bar.set_position(done as u64);
        })?;
    bar.finish_and_clear();
    drop(rec);
    if let Some(partial) = partial {
        partial.commit()?;
    }
    use crate::plural;
    let summary = format!(
        "logged {} ({}, {}, {}) and {}",
        plural(logged.sessions, "session", "sessions"),
        plural(logged.samples, "hand sample", "hand samples"),
        plural(logged.contacts, "contact", "contacts"),
        plural(logged.decisions, "decision", "decisions"),
        plural(logged.episodes, "replay episode", "replay episodes")
    );
    match out {
        // Standard output carries the recording: say it on standard error.
        Some(_) if to_stdout => eprintln!("{summary}; streamed to standard output"),
        Some(out) => {
            out!("{summary}");
            out!("wrote {}; open it with `rerun {}`", out.display(), out.display())
        }
        None => {
            out!("{summary}");
            out!("streamed to the Rerun viewer")
        }
    }
    Ok(Outcome::Ok)
}
