use std::path::PathBuf;

use anyhow::{Context, Result};
use clap::Args;

use crate::Outcome;

#[derive(Args)]
pub struct LayoutArgs {
    /// The recording or live session (.mcap) the layout is for.
    input: PathBuf,
    /// The layout file to write (import it in Foxglove: Layouts → Import); `-` prints it.
    #[arg(short, long, default_value = "-")]
    out: PathBuf,
    /// Replace the file if it exists.
    #[arg(long)]
    force: bool,
}

pub fn run(args: LayoutArgs) -> Result<Outcome> {
    let recording = feel_log::Recording::open(&args.input)?;
    let text = feel_results::foxglove::layout_text(&recording);
    if crate::output::is_stdout(&args.out) {
        out!("{text}");
        return Ok(Outcome::Ok);
    }
    crate::output::refuse_existing(&args.out, args.force)?;
    let partial = crate::output::Partial::new(&args.out)?;
    std::fs::write(partial.path(), format!("{text}\n"))
        .with_context(|| format!("writing {}", args.out.display()))?;
    partial.commit()?;
    eprintln!("wrote {} (Foxglove: Layouts → Import)", args.out.display());
    Ok(Outcome::Ok)
}
