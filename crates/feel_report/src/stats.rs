//! Aggregation: per series (mode, policy, model) and belief threshold, the
//! error and reaction time per object, their mean and sd over objects
//! (METHOD.md §5, as `feel replay` prints them), a 95 % interval on the error and
//! the confusion matrix. The grouping itself is polars' (`feel_tables`).

use std::collections::BTreeMap;

use feel_policy::POLICY_NAMES;
use feel_results::replay::columns as col;
use feel_tables::{Agg, ReadTable};

use crate::error::ReportError;
use crate::inputs::Inputs;

/// Off-line replay or live sessions.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Mode {
    /// `feel replay` results (paper IV-A).
    Offline,
    /// `feel explore` sessions (paper IV-B).
    Live,
}

impl Mode {
    /// How the report names it.
    pub fn title(self) -> &'static str {
        match self {
            Mode::Offline => "off-line",
            Mode::Live => "real-time",
        }
    }

    /// For file names.
    pub fn slug(self) -> &'static str {
        match self {
            Mode::Offline => "offline",
            Mode::Live => "realtime",
        }
    }
}

/// A curve of the report: one policy in one mode (and one model, if the
/// results mix models).
#[derive(Debug, Clone, PartialEq, Eq, PartialOrd, Ord)]
pub struct SeriesKey {
    /// Mode.
    pub mode: Mode,
    /// Position of the policy in [`POLICY_NAMES`] (unknown names after).
    pub policy_rank: usize,
    /// Policy name.
    pub policy: String,
    /// Model hash when the results mix models, else empty.
    pub model: String,
}

/// A policy's place in [`POLICY_NAMES`] (unknown names after them): its
/// colour and marker in every figure.
pub fn policy_rank(policy: &str) -> usize {
    POLICY_NAMES.iter().position(|p| *p == policy).unwrap_or(POLICY_NAMES.len())
}

impl SeriesKey {
    /// The key of `policy`'s curve in `mode`; the model is part of it only
    /// when the results mix models.
    pub(crate) fn new(mode: Mode, policy: &str, model: &str, mixed: bool) -> SeriesKey {
        SeriesKey {
            mode,
            policy_rank: policy_rank(policy),
            policy: policy.to_owned(),
            model: if mixed { model.to_owned() } else { String::new() },
        }
    }

    /// Legend label.
    pub fn label(&self) -> String {
        if self.model.is_empty() {
            self.policy.clone()
        } else {
            format!("{} · model {}", self.policy, feel_log::prefix(&self.model, 8))
        }
    }

    /// For file names.
    pub fn slug(&self) -> String {
        if self.model.is_empty() {
            format!("{}_{}", self.mode.slug(), self.policy)
        } else {
            format!("{}_{}_{}", self.mode.slug(), self.policy, feel_log::prefix(&self.model, 8))
        }
    }
}

/// Counts of one (true class, decided class) cell.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
struct Counts {
    episodes: u64,
    contacts: u64,
    capped: u64,
}

/// One belief threshold of one series.
#[derive(Debug, Clone, PartialEq)]
pub struct Point {
    /// Belief threshold β.
    pub threshold: f64,
    /// Episodes.
    pub episodes: u64,
    /// Wrong decisions.
    pub wrong: u64,
    /// Error per object, % (NaN where the object was never the truth).
    pub error_per_class: Vec<f64>,
    /// Mean over objects of the error, %.
    pub error_mean: f64,
    /// Standard deviation over objects of the error, % (n − 1).
    pub error_sd: f64,
    /// 95 % Wilson score interval of the pooled error rate, %.
    pub error_ci: (f64, f64),
    /// Mean over objects of the mean reaction time, contacts.
    pub contacts_mean: f64,
    /// Standard deviation over objects of the mean reaction time (n − 1).
    pub contacts_sd: f64,
    /// Episodes stopped by the cap.
    pub capped: u64,
    /// Episodes per [true class][decided class].
    pub confusion: Vec<Vec<u64>>,
}

/// One series, its points in increasing β.
#[derive(Debug, Clone)]
pub struct Series {
    /// Which curve.
    pub key: SeriesKey,
    /// Per threshold.
    pub points: Vec<Point>,
}

impl Series {
    /// The point at `threshold` (to 1e-9), if the results have it.
    pub fn at(&self, threshold: f64) -> Option<&Point> {
        self.points.iter().find(|p| (p.threshold - threshold).abs() < 1e-9)
    }
}

/// Mean and sd over objects, exactly as `feel replay` prints them (NaN for none).
fn mean_sd(values: &[f64]) -> (f64, f64) {
    if values.is_empty() { (f64::NAN, f64::NAN) } else { feel_replay::mean_sd(values) }
}

/// 95 % Wilson score interval for `k` successes in `n` trials, as fractions.
pub fn wilson(k: u64, n: u64) -> (f64, f64) {
    if n == 0 {
        return (f64::NAN, f64::NAN);
    }
    let z = 1.959_963_984_540_054_f64;
    let (k, n) = (k as f64, n as f64);
    let p = k / n;
    let denominator = 1.0 + z * z / n;
    let centre = (p + z * z / (2.0 * n)) / denominator;
    let half = z * (p * (1.0 - p) / n + z * z / (4.0 * n * n)).sqrt() / denominator;
    ((centre - half).max(0.0), (centre + half).min(1.0))
}

type Cells = BTreeMap<(SeriesKey, u64), BTreeMap<(usize, usize), Counts>>;

fn add_groups(
    cells: &mut Cells,
    grouped: &ReadTable,
    mode: Mode,
    model: Option<&str>,
    mixed: bool,
    classes: &[String],
) -> Result<(), ReportError> {
    let policy = grouped.str(col::POLICY)?;
    let models = match model {
        Some(m) => vec![m.to_owned(); policy.len()],
        None => grouped.str("model_blake3")?,
    };
    let threshold = grouped.f64(col::THRESHOLD)?;
    let truth = grouped.str(col::TRUE_CLASS)?;
    let decided = grouped.str(col::DECIDED_CLASS)?;
    let episodes = grouped.u64("episodes")?;
    let contacts = grouped.u64(col::CONTACTS)?;
    let capped = grouped.u64(col::CAPPED)?;
    let index = |name: &str| {
        classes.iter().position(|c| c == name).ok_or_else(|| ReportError::Input {
            path: grouped.path().to_path_buf(),
            reason: format!("unknown class '{name}'"),
        })
    };
    for i in 0..policy.len() {
        let key = SeriesKey::new(mode, &policy[i], &models[i], mixed);
        // Thresholds are in [0, 1], where the bit patterns order like the values.
        let cell = cells.entry((key, threshold[i].to_bits())).or_default();
        let counts = cell.entry((index(&truth[i])?, index(&decided[i])?)).or_default();
        counts.episodes += episodes[i];
        counts.contacts += contacts[i];
        counts.capped += capped[i];
    }
    Ok(())
}

const AGGS: [Agg<'static>; 3] = [
    Agg::Count("episodes"),
    Agg::Sum { column: col::CONTACTS, out: col::CONTACTS },
    Agg::Sum { column: col::CAPPED, out: col::CAPPED },
];

/// Every series of the inputs, ordered by mode, policy, model.
pub fn series(inputs: &Inputs, classes: &[String]) -> Result<Vec<Series>, ReportError> {
    let mixed = inputs.models().len() > 1;
    let mut cells = Cells::new();
    for run in &inputs.offline {
        let grouped =
            run.episodes.group(&[col::POLICY, col::THRESHOLD, col::TRUE_CLASS, col::DECIDED_CLASS], &AGGS)?;
        add_groups(&mut cells, &grouped, Mode::Offline, Some(run.model_blake3()), mixed, classes)?;
    }
    if !inputs.live.is_empty() {
        let table = inputs.live_episode_table()?;
        let grouped = table.group(
            &["model_blake3", col::POLICY, col::THRESHOLD, col::TRUE_CLASS, col::DECIDED_CLASS],
            &AGGS,
        )?;
        add_groups(&mut cells, &grouped, Mode::Live, None, mixed, classes)?;
    }
    let k = classes.len();
    let mut out: Vec<Series> = Vec::new();
    for ((key, bits), cell) in cells {
        let mut confusion = vec![vec![0u64; k]; k];
        let mut per_class = vec![Counts::default(); k];
        let mut wrong = 0;
        for (&(t, d), c) in &cell {
            confusion[t][d] += c.episodes;
            per_class[t].episodes += c.episodes;
            per_class[t].contacts += c.contacts;
            per_class[t].capped += c.capped;
            if t != d {
                wrong += c.episodes;
            }
        }
        let seen: Vec<usize> = (0..k).filter(|&t| per_class[t].episodes > 0).collect();
        let error_per_class: Vec<f64> = (0..k)
            .map(|t| {
                let n = per_class[t].episodes;
                if n == 0 { f64::NAN } else { 100.0 * (n - confusion[t][t]) as f64 / n as f64 }
            })
            .collect();
        let errors: Vec<f64> = seen.iter().map(|&t| error_per_class[t]).collect();
        let contacts: Vec<f64> =
            seen.iter().map(|&t| per_class[t].contacts as f64 / per_class[t].episodes as f64).collect();
        let (error_mean, error_sd) = mean_sd(&errors);
        let (contacts_mean, contacts_sd) = mean_sd(&contacts);
        let episodes: u64 = per_class.iter().map(|c| c.episodes).sum();
        let (lo, hi) = wilson(wrong, episodes);
        let point = Point {
            threshold: f64::from_bits(bits),
            episodes,
            wrong,
            error_per_class,
            error_mean,
            error_sd,
            error_ci: (100.0 * lo, 100.0 * hi),
            contacts_mean,
            contacts_sd,
            capped: per_class.iter().map(|c| c.capped).sum(),
            confusion,
        };
        match out.last_mut() {
            Some(last) if last.key == key => last.points.push(point),
            _ => out.push(Series { key, points: vec![point] }),
        }
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wilson_matches_a_hand_computed_interval() {
        // 10 of 100: the textbook Wilson interval is 5.52 %–17.44 %.
        let (lo, hi) = wilson(10, 100);
        assert!((lo - 0.0552).abs() < 1e-4 && (hi - 0.1744).abs() < 1e-4, "{lo} {hi}");
        // No errors still leaves an upper bound.
        let (lo, hi) = wilson(0, 30);
        assert_eq!(lo, 0.0);
        assert!((hi - 0.1135).abs() < 1e-3, "{hi}");
    }

    #[test]
    fn mean_sd_uses_n_minus_one() {
        assert_eq!(mean_sd(&[1.0, 3.0]), (2.0, 2f64.sqrt()));
        assert_eq!(mean_sd(&[4.0]), (4.0, 0.0));
    }
}
