use std::path::PathBuf;

use anyhow::Result;
use clap::Args;
use feel_report::{ReportError, ReportOptions, inputs::Inputs, report};

use crate::Outcome;
use crate::args::parse_thresholds;

#[derive(Args)]
pub struct ReportArgs {
    /// Off-line results folders (from feel replay), live session files or folders of them (from feel explore).
    #[arg(required = true)]
    results: Vec<PathBuf>,
    /// Report folder: index.html, summary.md, figures/.
    #[arg(long, short = 'o')]
    out: PathBuf,
    /// Replace the report folder if it exists.
    #[arg(long)]
    force: bool,
    /// Thresholds of the confusion matrices and interestingness maps.
    #[arg(long, default_value = "0.99")]
    at: String,
    /// Live sessions drawn per object in each timeline figure (0 for none).
    #[arg(long, default_value_t = 1)]
    timelines: usize,
    /// Report results from different models side by side (each model's curves apart).
    #[arg(long)]
    allow_mixed: bool,
    /// PNG size relative to the SVG.
    #[arg(long, default_value_t = 2.0)]
    png_scale: f32,
}

pub fn run(args: ReportArgs) -> Result<Outcome> {
    let at = parse_thresholds(&args.at)?;
    if !(0.25..=8.0).contains(&args.png_scale) {
        return Err(crate::usage(format!("--png-scale {} is outside 0.25–8", args.png_scale)));
    }
    crate::output::refuse_existing(&args.out, args.force)?;
    crate::output::refuse_inputs(&args.out, &args.results)?;
    let inputs = Inputs::load(&args.results).map_err(with_flags)?;
    let options = ReportOptions {
        at,
        timelines_per_object: args.timelines,
        allow_mixed: args.allow_mixed,
        png_scale: args.png_scale,
        feel_version: env!("CARGO_PKG_VERSION").to_owned(),
    };
    let partial = crate::output::Partial::folder(&args.out)?;
    let written = report(&inputs, &options, partial.path()).map_err(with_flags)?;
    partial.commit()?;
    let (index, summary) = (args.out.join("index.html"), args.out.join("summary.md"));
    out!(
        "report: {} off-line results, {} live episodes, {} figures",
        inputs.offline.len(),
        inputs.live.len(),
        written.figures.len()
    );
    out!("wrote {} and {}", index.display(), summary.display());
    Ok(Outcome::Ok)
}

/// The library cannot know the flags: say them here.
fn with_flags(e: ReportError) -> anyhow::Error {
    match e {
        ReportError::MixedModels { .. } => anyhow::anyhow!("{e} (--allow-mixed)"),
        ReportError::CountedTwice { .. } => anyhow::anyhow!("{e} (--seed)"),
        other => other.into(),
    }
}
