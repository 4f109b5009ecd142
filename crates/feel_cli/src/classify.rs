use std::path::PathBuf;

use anyhow::Result;
use clap::{Args, ValueEnum};
use feel_model::{Dataset, Evaluation, ModelFile, expand_inputs, single_contacts};

use crate::Outcome;

#[derive(Clone, Copy, ValueEnum, PartialEq)]
pub enum Sessions {
    /// Sessions the model was not trained on (default).
    Test,
    /// Sessions the model was trained on.
    Train,
    /// Every session given.
    All,
}

#[derive(Args)]
pub struct ClassifyArgs {
    /// The model file.
    model: PathBuf,
    /// Recordings (MCAP files), or folders searched for them.
    #[arg(required = true)]
    recordings: Vec<PathBuf>,
    /// Which sessions to score.
    #[arg(long, value_enum, default_value = "test")]
    sessions: Sessions,
}

fn percent(wrong: u64, total: u64) -> f64 {
    if total == 0 { 0.0 } else { 100.0 * wrong as f64 / total as f64 }
}

pub fn run(args: ClassifyArgs) -> Result<Outcome> {
    let model = ModelFile::load(&args.model)?;
    let which = args.sessions;
    // A test recording of the model's, byte for byte, for its metadata and
    // the contacts the model keeps; a training one in full, scored or not
    // (what the reader finds wrong with it is the exit code's).
    let dataset = Dataset::load_known(&expand_inputs(&args.recordings)?, &model.reads(true))?;
    let log_model = model.log_model();
    let split = model.split.clone();
    let include = move |session: u32| match which {
        Sessions::Test => split.is_test(session),
        Sessions::Train => !split.is_test(session),
        Sessions::All => true,
    };
    if let Some(warning) = model.rate_warning(&dataset, |s| include(s.session)) {
        eprintln!("warning: {warning}");
    }
    let evaluation = single_contacts(&model, &log_model, &dataset, &include)?;
    let confusion = evaluation.confusion();
    let (wrong, total) = Evaluation::errors(&confusion);
    if total == 0 {
        anyhow::bail!(
            "no contacts to score: none of the recordings is a {} session of this model",
            match which {
                Sessions::Test => "test",
                Sessions::Train => "training",
                Sessions::All => "",
            }
        );
    }
    let classes = &evaluation.classes;
    out!(
        "single-contact accuracy: {:.1} % ({} of {total} contacts; error {:.1} %)",
        100.0 - percent(wrong, total),
        total - wrong,
        percent(wrong, total)
    );
    out!("");
    out!("confusion matrix (rows: true class, columns: decided class)");
    out_part!("{:>10}", "");
    for c in classes {
        out_part!("{c:>10}");
    }
    out!("{:>10}", "error %");
    for (t, row) in confusion.iter().enumerate() {
        out_part!("{:>10}", classes[t]);
        for v in row {
            out_part!("{v:>10}");
        }
        let n: u64 = row.iter().sum();
        if n == 0 {
            out!("  no test contacts");
        } else {
            out!("{:>10.1}", percent(n - row[t], n));
        }
    }
    out!("");
    out!("per location (error %, and the most frequent confusion there)");
    out!("{:>8} {:>8}  {}", "location", "error %", "most confused (true → decided: count)");
    for (location, matrix) in evaluation.per_location.iter().enumerate() {
        let (w, n) = Evaluation::errors(matrix);
        let mut worst: Option<(usize, usize, u64)> = None;
        for (t, row) in matrix.iter().enumerate() {
            for (d, &v) in row.iter().enumerate() {
                if t != d && v > 0 && worst.is_none_or(|(_, _, best)| v > best) {
                    worst = Some((t, d, v));
                }
            }
        }
        let confusion = worst.map_or("-".into(), |(t, d, v)| format!("{} → {}: {v}", classes[t], classes[d]));
        if n == 0 {
            out!("{location:>8} {:>8}  no test contacts", "-");
        } else {
            out!("{location:>8} {:>8.1}  {confusion}", percent(w, n));
        }
    }
    Ok(if dataset.sessions.iter().any(|s| !s.problems.is_empty()) { Outcome::DataLoss } else { Outcome::Ok })
}
