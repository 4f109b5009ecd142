use std::path::PathBuf;

use anyhow::Result;
use clap::Args;

use crate::Outcome;

#[derive(Args)]
pub struct ViewArgs {
    /// Recordings and live sessions (.mcap, or folders of them) and replay results folders (with run.json).
    #[arg(required = true)]
    inputs: Vec<PathBuf>,
    /// The .rrd file to write (default: feel.rrd), to open later with `rerun FILE.rrd`.
    #[arg(long, conflicts_with = "spawn")]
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
    use feel_view::{ViewOptions, log_inputs, open};
    let out =
        if args.spawn { None } else { Some(args.out.clone().unwrap_or_else(|| PathBuf::from("feel.rrd"))) };
    if let Some(out) = &out
        && out.extension().is_none_or(|e| e != "rrd")
    {
        return Err(crate::usage(format!("{}: the output must be an .rrd file", out.display())));
    }
    if let Some(out) = &out {
        crate::output::refuse_existing(out, args.force)?;
    }
    let partial = out.as_deref().map(crate::output::Partial::new).transpose()?;
    let rec = open(partial.as_ref().map(|p| p.path()), args.spawn)?;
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
    out!(
        "logged {} sessions ({} hand samples, {} contacts, {} decisions) and {} replay episodes",
        logged.sessions,
        logged.samples,
        logged.contacts,
        logged.decisions,
        logged.episodes
    );
    match out {
        Some(out) => out!("wrote {}; open it with `rerun {}`", out.display(), out.display()),
        None => out!("streamed to the Rerun viewer"),
    }
    Ok(Outcome::Ok)
}
