use std::path::PathBuf;

use anyhow::Result;
use clap::Subcommand;
use feel_model::ModelFile;
use feel_perception::{ModelKind, Normalise};

use crate::Outcome;

#[derive(Subcommand)]
pub enum ModelCommand {
    /// Print a summary of a model file: options, classes, bins, training inputs.
    Show {
        /// The model file.
        model: PathBuf,
    },
    /// Write the histogram counts as a tidy table
    /// (class, location, channel, bin, bin_lo, bin_hi, count): --parquet FILE, --csv FILE, or both.
    #[command(
        override_usage = "feel model export MODEL --parquet FILE [--csv FILE]\n       feel model export MODEL --csv FILE"
    )]
    Export {
        /// The model file.
        model: PathBuf,
        /// Output Parquet file.
        #[arg(long, required_unless_present = "csv")]
        parquet: Option<PathBuf>,
        /// Output CSV file; `-` writes it to standard output.
        #[arg(long)]
        csv: Option<PathBuf>,
        /// Replace outputs that exist.
        #[arg(long)]
        force: bool,
    },
}

pub fn run(command: ModelCommand) -> Result<Outcome> {
    match command {
        ModelCommand::Show { model: path } => show(&path),
        ModelCommand::Export { model, parquet, csv, force } => {
            if parquet.as_deref().is_some_and(crate::output::is_stdout) {
                return Err(crate::usage(
                    "--parquet -: Parquet is binary; write it to a file (--csv - streams CSV)",
                ));
            }
            for out in parquet.iter().chain(&csv).filter(|p| !crate::output::is_stdout(p)) {
                crate::output::refuse_existing(out, force)?;
            }
            export(&model, parquet.as_deref(), csv.as_deref())
        }
    }
}

fn export(
    path: &std::path::Path,
    parquet: Option<&std::path::Path>,
    csv: Option<&std::path::Path>,
) -> Result<Outcome> {
    let model = ModelFile::load(path)?;
    let table = feel_results::model::export_table(&model);
    let rows = table.rows();
    if let Some(out) = parquet {
        let partial = crate::output::Partial::new(out)?;
        table.write_parquet(partial.path())?;
        partial.commit()?;
        if csv.is_some_and(crate::output::is_stdout) {
            // Standard output carries the CSV.
            eprintln!("{}: {rows} rows", out.display());
        } else {
            out!("{}: {rows} rows", out.display());
        }
    }
    if let Some(out) = csv {
        if crate::output::is_stdout(out) {
            // Whole, then written: a reader that stops early (`| head`) is then a
            // plain broken pipe, not an error inside the CSV writer.
            let mut text = Vec::new();
            table.write_csv_to(std::path::Path::new("standard output"), &mut text)?;
            std::io::Write::write_all(&mut std::io::stdout().lock(), &text)?;
            return Ok(Outcome::Ok);
        }
        let partial = crate::output::Partial::new(out)?;
        table.write_csv(partial.path())?;
        partial.commit()?;
        out!("{}: {rows} rows", out.display());
    }
    Ok(Outcome::Ok)
}

fn show(path: &std::path::Path) -> Result<Outcome> {
    let bytes = feel_log::read_input(path).map_err(|e| anyhow::anyhow!("{}: {e}", path.display()))?;
    let model = ModelFile::from_bytes(path, &bytes)?;
    let h = &model.histograms;
    let o = &h.options;
    out!("{}", path.display());
    out!("  blake3        {}", feel_model::blake3_hex(&bytes));
    // The file's own format (it loaded, so its header is whole).
    let format = ModelFile::format_of(&bytes).unwrap_or_default();
    out!("  feel version  {} (model format {format})", model.feel_version);
    out!("  classes       {}", model.classes.join(", "));
    out!("  locations     {}", h.locations);
    out!(
        "  model         {}, {} bins, floor {:.2e}, normalise {}, smoothing {}",
        match o.kind {
            ModelKind::Located => "located",
            ModelKind::Pooled => "pooled",
        },
        o.bins,
        o.floor,
        match o.normalise {
            Normalise::SamplesTimesChannels => "samples × channels",
            Normalise::Samples => "samples",
        },
        o.smoothing.map_or("off".into(), |s| format!("σ {} bins, ±{} taps", s.sigma_bins, s.half_width))
    );
    out!("  split         train on {}", model.split.description);
    let kept: Vec<_> = model.cut.iter().flatten().collect();
    if kept.is_empty() {
        out!("  kept contacts none (a replay reads its test recordings in full)");
    } else {
        let usable = if model.kept_contacts_usable() {
            "this feel takes them"
        } else {
            "this feel reads the recordings instead"
        };
        out!(
            "  kept contacts {} of {} test recordings, cut by {} ({usable})",
            kept.iter().map(|c| c.contacts.len()).sum::<usize>(),
            kept.len(),
            model.cut_by
        );
    }
    out!(
        "  channels      {} of the hand's {}: {}",
        o.channels.len(),
        model.channels.len(),
        model.channels.join(", ")
    );
    // The BH8's are angles; another hand's are in its own units.
    let unit =
        if model.channels.iter().map(String::as_str).eq(feel_log::CHANNEL_NAMES) { " rad" } else { "" };
    for (m, (&c, edges)) in o.channels.iter().zip(&h.edges).enumerate() {
        let samples: u64 = (0..h.classes)
            .flat_map(|n| (0..h.locations).flat_map(move |s| (0..o.bins).map(move |b| (n, s, b))))
            .map(|(n, s, b)| u64::from(h.count(n, s, m, b)))
            .sum();
        out!(
            "    {:7} [{:.6}, {:.6}]{unit}, bin width {:.6}{unit}, {samples} training samples",
            model.channels[c],
            edges.lo,
            edges.hi,
            edges.width()
        );
    }
    out!("  inputs ({}, ✓ = trained on)", model.inputs.len());
    for input in &model.inputs {
        out!(
            "    {} {:9} session {:>2}  {} contacts  {}  {}",
            if input.trained { "✓" } else { " " },
            input.object,
            input.session,
            input.contacts,
            feel_log::prefix(&input.blake3, 16),
            input.path
        );
    }
    Ok(Outcome::Ok)
}
