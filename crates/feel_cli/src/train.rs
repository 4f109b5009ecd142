use std::path::PathBuf;

use anyhow::{Context, Result};
use clap::{Args, ValueEnum};
use feel_model::{Dataset, ModelFile, Split, expand_inputs, parse_sessions};
use feel_perception::{ModelKind, ModelOptions, Normalise, Smoothing};

use crate::output::{Partial, refuse_existing};
use crate::{Outcome, usage};

#[derive(Clone, Copy, ValueEnum)]
pub enum KindArg {
    /// One histogram per class, location and channel (default).
    Located,
    /// Histograms pooled over locations (the paper's Eq. 3 read literally).
    Pooled,
}

#[derive(Clone, Copy, ValueEnum)]
pub enum NormaliseArg {
    /// Eq. 4: divide by channels × samples (default).
    SamplesChannels,
    /// Divide by samples only (the first author's MATLAB code).
    Samples,
}

/// The model options, shared by every command that trains.
#[derive(Args)]
pub struct ModelArgs {
    /// Bins per channel.
    #[arg(long, default_value_t = 100)]
    pub bins: usize,
    /// Channels the model reads, comma-separated: names of the recordings' channels (the BH8's f1, f2,
    /// f3, spread, yaw; another hand's own, as `feel info` lists them) or their column numbers from 0
    /// [default: every channel].
    #[arg(long)]
    pub channels: Option<String>,
    /// Located or pooled histograms.
    #[arg(long, value_enum, default_value = "located")]
    pub model: KindArg,
    /// Empty-bin floor ε: log P is taken of P + ε.
    #[arg(long, default_value = "2.220446049250313e-16")]
    pub floor: f64,
    /// Smooth each histogram with a Gaussian of this many taps each side (off by default).
    #[arg(long)]
    pub smoothing_taps: Option<usize>,
    /// Standard deviation of the smoothing, in bins.
    #[arg(long, default_value_t = 1.0, requires = "smoothing_taps")]
    pub smoothing_sigma: f64,
    /// Normalisation of the per-contact log-likelihood.
    #[arg(long, value_enum, default_value = "samples-channels")]
    pub normalise: NormaliseArg,
}

impl ModelArgs {
    /// The channels `--channels` names among the recordings' `names` (all
    /// of them without it), as column indexes.
    pub fn channels_of(&self, names: &[String]) -> Result<Vec<usize>> {
        let Some(list) = &self.channels else {
            return Ok((0..names.len()).collect());
        };
        let mut channels = Vec::new();
        for name in list.split(',').map(str::trim) {
            let index = names
                .iter()
                .position(|n| n == name)
                .or_else(|| name.parse::<usize>().ok().filter(|&i| i < names.len()));
            match index {
                Some(i) if channels.contains(&i) => {
                    return Err(usage(format!("--channels: channel '{name}' is listed twice")));
                }
                Some(i) => channels.push(i),
                None => {
                    return Err(usage(format!(
                        "--channels: the recordings have no channel '{name}': theirs are {} (or 0-{})",
                        names.join(", "),
                        names.len().saturating_sub(1)
                    )));
                }
            }
        }
        Ok(channels)
    }

    /// The options but the channels ([`ModelArgs::channels_of`], known
    /// once the recordings are read).
    pub fn options(&self) -> Result<ModelOptions> {
        if self.channels.as_deref().is_some_and(|c| c.split(',').all(|n| n.trim().is_empty())) {
            return Err(usage("--channels names no channel"));
        }
        let options = ModelOptions {
            bins: self.bins,
            channels: Vec::new(),
            kind: match self.model {
                KindArg::Located => ModelKind::Located,
                KindArg::Pooled => ModelKind::Pooled,
            },
            floor: self.floor,
            smoothing: self
                .smoothing_taps
                .map(|half_width| Smoothing { sigma_bins: self.smoothing_sigma, half_width }),
            normalise: match self.normalise {
                NormaliseArg::SamplesChannels => Normalise::SamplesTimesChannels,
                NormaliseArg::Samples => Normalise::Samples,
            },
        };
        options.validate().map_err(|e| usage(e.to_string()))?;
        Ok(options)
    }
}

/// How to split sessions into training and test.
#[derive(Args)]
pub struct SplitArgs {
    /// Training sessions, e.g. 1-5 or 1,3,5; the others test.
    #[arg(long, default_value = "1-5", conflicts_with = "folds")]
    pub train_sessions: String,
    /// k-fold over sessions: number of folds (with --fold).
    #[arg(long, requires = "fold")]
    pub folds: Option<usize>,
    /// k-fold: which fold (1-based) is held out for testing.
    #[arg(long, requires = "folds")]
    pub fold: Option<usize>,
}

impl SplitArgs {
    pub fn split(&self, dataset: &Dataset) -> Result<Split> {
        match (self.folds, self.fold) {
            (Some(k), Some(i)) => Ok(Split::k_fold(&dataset.session_numbers(), k, i)?),
            _ => Ok(Split::sessions(
                &parse_sessions(&self.train_sessions).map_err(|e| usage(format!("--train-sessions: {e}")))?,
            )),
        }
    }
}

#[derive(Args)]
pub struct TrainArgs {
    /// Recordings (MCAP files), or folders searched for them.
    #[arg(required = true)]
    recordings: Vec<PathBuf>,
    /// Output model file.
    #[arg(long, short = 'o')]
    out: PathBuf,
    /// Replace the model file if it exists.
    #[arg(long)]
    force: bool,
    #[command(flatten)]
    split: SplitArgs,
    #[command(flatten)]
    model: ModelArgs,
}

pub fn run(args: TrainArgs) -> Result<Outcome> {
    let mut options = args.model.options()?;
    refuse_existing(&args.out, args.force)?;
    crate::output::refuse_inputs(&args.out, &args.recordings)?;
    let files = expand_inputs(&args.recordings)?;
    let dataset = Dataset::load(&files)?;
    options.channels = args.model.channels_of(&dataset.channels)?;
    let split = args.split.split(&dataset)?;
    let model = ModelFile::train(&dataset, &options, &split, env!("CARGO_PKG_VERSION"))?;
    let partial = Partial::new(&args.out)?;
    let bytes = model.save(partial.path()).with_context(|| format!("writing {}", args.out.display()))?;
    partial.commit()?;
    let lossy: Vec<&feel_model::SessionData> =
        dataset.sessions.iter().filter(|s| !s.problems.is_empty()).collect();
    for session in &lossy {
        eprintln!("warning: {}: {}", session.path.display(), session.problems.join("; "));
    }
    let trained: Vec<_> = model.inputs.iter().filter(|i| i.trained).collect();
    let contacts: u32 = trained.iter().map(|i| i.contacts).sum();
    out!(
        "{}: {} classes, {} locations, {} channels, trained on {} ({} recordings, {} contacts, {} samples); {} test recordings; {:.1} KiB, blake3 {}",
        args.out.display(),
        model.classes.len(),
        model.histograms.locations,
        model.histograms.options.channels.len(),
        split.description,
        trained.len(),
        contacts,
        u64::from(contacts) * model.samples_per_contact as u64,
        model.inputs.len() - trained.len(),
        bytes.len() as f64 / 1024.0,
        feel_model::blake3_hex(&bytes)
    );
    Ok(if lossy.is_empty() { Outcome::Ok } else { Outcome::DataLoss })
}
