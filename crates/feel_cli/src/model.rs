use std::path::PathBuf;

use anyhow::Result;
use clap::Subcommand;
use feel_model::ModelFile;
use feel_perception::{ModelKind, Normalise};

use crate::Outcome;
use crate::train::CHANNEL_NAMES;

#[derive(Subcommand)]
pub enum ModelCommand {
    /// Print a summary of a model file: options, classes, bins, training inputs.
    Show {
        /// The model file.
        model: PathBuf,
    },
}

pub fn run(command: ModelCommand) -> Result<Outcome> {
    match command {
        ModelCommand::Show { model: path } => show(&path),
    }
}

fn show(path: &std::path::Path) -> Result<Outcome> {
    let bytes = std::fs::read(path).map_err(|e| anyhow::anyhow!("{}: {e}", path.display()))?;
    let model = ModelFile::from_bytes(path, &bytes)?;
    let h = &model.histograms;
    let o = &h.options;
    out!("{}", path.display());
    out!("  blake3        {}", feel_model::blake3_hex(&bytes));
    out!("  feel version  {} (model format {})", model.feel_version, feel_model::FORMAT_VERSION);
    out!("  classes       {}", model.classes.join(", "));
    out!("  locations     {}", h.locations);
    out!(
        "  model         {}, {} bins, floor {:e}, normalise {}, smoothing {}",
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
    out!("  channels");
    for (m, (&c, edges)) in o.channels.iter().zip(&h.edges).enumerate() {
        let samples: u64 = (0..h.classes)
            .flat_map(|n| (0..h.locations).flat_map(move |s| (0..o.bins).map(move |b| (n, s, b))))
            .map(|(n, s, b)| u64::from(h.count(n, s, m, b)))
            .sum();
        out!(
            "    {:7} [{:.6}, {:.6}] bin width {:.6}, {samples} training samples",
            CHANNEL_NAMES[c],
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
            &input.blake3[..16],
            input.path
        );
    }
    Ok(Outcome::Ok)
}
