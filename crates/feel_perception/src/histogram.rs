//! The measurement model (METHOD.md §2): uniform bins per channel, histograms of
//! training samples per class (and location), floored log probabilities, and
//! the per-contact log-likelihood of Eq. 4.

use serde::{Deserialize, Serialize};

use crate::{Matrix, PerceptionError};

/// Whether likelihoods depend on the location the contact was made at.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum ModelKind {
    /// P_m(b | n, s): one histogram per class, location and channel (default).
    Located,
    /// P_m(b | n): the paper's Eq. 3 read literally, pooled over locations.
    Pooled,
}

/// The factor in front of Eq. 4's double sum.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum Normalise {
    /// 1 / (M · N_samples) (default, the paper's Eq. 4).
    SamplesTimesChannels,
    /// 1 / N_samples (the first author's MATLAB code).
    Samples,
}

/// Most bins per channel a model may have.
pub const MAX_BINS: usize = 100_000;

/// Most histogram cells a model may have (classes × locations × channels ×
/// bins): 2²⁶, half a GiB as counts, where a model stops being a table one
/// can export, score against or load without thought.
pub const MAX_CELLS: usize = 1 << 26;

/// Most work one smoothed histogram may take (bins × taps, 2·half-width + 1):
/// 10⁷, a few milliseconds; beyond it every contact scored would wait.
pub const MAX_SMOOTHING_WORK: usize = 10_000_000;

/// Checks a model's size: classes × locations × channels × bins within
/// [`MAX_CELLS`].
pub fn check_cells(
    classes: usize,
    locations: usize,
    channels: usize,
    bins: usize,
) -> Result<(), PerceptionError> {
    let cells = classes
        .checked_mul(locations)
        .and_then(|n| n.checked_mul(channels))
        .and_then(|n| n.checked_mul(bins));
    match cells {
        Some(n) if n <= MAX_CELLS => Ok(()),
        _ => Err(PerceptionError::InvalidOptions(format!(
            "{classes} classes × {locations} locations × {channels} channels × {bins} bins is more than {MAX_CELLS} histogram cells: use fewer bins"
        ))),
    }
}

/// Gaussian smoothing of each histogram over its bins, renormalised.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Smoothing {
    /// Standard deviation, in bins.
    pub sigma_bins: f64,
    /// Taps on each side of the centre bin.
    pub half_width: usize,
}

/// Every option of the measurement model (METHOD.md §2–3).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ModelOptions {
    /// Bins per channel.
    pub bins: usize,
    /// Which matrix columns are the model's channels, in order; empty for
    /// every column of the training data.
    pub channels: Vec<usize>,
    /// Located or pooled histograms.
    pub kind: ModelKind,
    /// ε_p: log P is taken of P + ε_p, so empty bins are finite.
    pub floor: f64,
    /// Optional smoothing of each histogram.
    pub smoothing: Option<Smoothing>,
    /// Normalisation of Eq. 4.
    pub normalise: Normalise,
}

impl Default for ModelOptions {
    fn default() -> Self {
        ModelOptions {
            bins: 100,
            channels: Vec::new(),
            kind: ModelKind::Located,
            floor: f64::EPSILON,
            smoothing: None,
            normalise: Normalise::SamplesTimesChannels,
        }
    }
}

impl ModelOptions {
    /// Checks the options make sense on their own.
    pub fn validate(&self) -> Result<(), PerceptionError> {
        let bad = |m: String| Err(PerceptionError::InvalidOptions(m));
        if !(1..=MAX_BINS).contains(&self.bins) {
            return bad(format!("bins must be 1 to {MAX_BINS}, got {}", self.bins));
        }
        for (i, &c) in self.channels.iter().enumerate() {
            if self.channels[..i].contains(&c) {
                return bad(format!("channel {c} is listed twice"));
            }
        }
        if !(self.floor.is_finite() && self.floor > 0.0) {
            return bad(format!("the empty-bin floor must be positive, got {}", self.floor));
        }
        if let Some(s) = self.smoothing {
            if !(s.sigma_bins.is_finite() && s.sigma_bins > 0.0 && s.sigma_bins <= MAX_BINS as f64) {
                return bad(format!(
                    "smoothing sigma must be positive and at most {MAX_BINS} bins, got {}",
                    s.sigma_bins
                ));
            }
            if s.half_width > self.bins {
                return bad(format!(
                    "smoothing taps must be at most the number of bins ({}), got {}",
                    self.bins, s.half_width
                ));
            }
            if self.bins.saturating_mul(2 * s.half_width + 1) > MAX_SMOOTHING_WORK {
                return bad(format!(
                    "{} bins smoothed over {} taps is more than {MAX_SMOOTHING_WORK} operations a histogram: use fewer bins or taps",
                    self.bins,
                    2 * s.half_width + 1
                ));
            }
        }
        Ok(())
    }
}

/// The bins of one channel: `[lo, hi]` in `bins` equal parts.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct BinEdges {
    /// Lower edge: training minimum − δ.
    pub lo: f64,
    /// Upper edge: training maximum + δ.
    pub hi: f64,
    /// Number of bins.
    pub bins: usize,
}

impl BinEdges {
    /// Edges spanning `[min − δ, max + δ]`, δ = 1e-9 · max(1, max − min).
    pub fn spanning(min: f64, max: f64, bins: usize) -> BinEdges {
        let delta = 1e-9 * (max - min).max(1.0);
        BinEdges { lo: min - delta, hi: max + delta, bins }
    }

    /// Bin width w = (hi − lo) / N_bins.
    pub fn width(&self) -> f64 {
        (self.hi - self.lo) / self.bins as f64
    }

    /// b(x) = clamp(⌊(x − lo) / w⌋, 0, N_bins − 1): values outside the range
    /// fall into the nearest end bin.
    pub fn bin(&self, x: f64) -> usize {
        self.bin_of_width(x, self.width())
    }

    /// [`BinEdges::bin`] given the width: ⌊q⌋ ≤ 0 exactly when q < 1 (or q
    /// is NaN), ⌊q⌋ ≥ N − 1 exactly when q ≥ N − 1, and between them ⌊q⌋
    /// is q truncated, so no floor is taken.
    #[inline]
    fn bin_of_width(&self, x: f64, width: f64) -> usize {
        let position = (x - self.lo) / width;
        if position >= (self.bins - 1) as f64 {
            self.bins - 1
        } else if position >= 1.0 {
            position as usize
        } else {
            0
        }
    }

    /// Lower and upper edge of bin `b`.
    pub fn bin_range(&self, b: usize) -> (f64, f64) {
        let w = self.width();
        (self.lo + w * b as f64, self.lo + w * (b + 1) as f64)
    }
}

/// One training contact: its class, location and samples × channels matrix.
#[derive(Debug, Clone, Copy)]
pub struct TrainingContact<'a> {
    /// Class index.
    pub class: usize,
    /// Location index.
    pub location: usize,
    /// Samples × channels.
    pub matrix: &'a Matrix,
}

/// Trained histograms: sample counts per class, location, channel and bin.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Histograms {
    /// The options they were trained with.
    pub options: ModelOptions,
    /// Number of classes.
    pub classes: usize,
    /// Number of locations.
    pub locations: usize,
    /// Bin edges of each selected channel, in `options.channels` order.
    pub edges: Vec<BinEdges>,
    /// Counts, indexed `[class][location][channel][bin]`, flattened.
    pub counts: Vec<u32>,
}

impl Histograms {
    /// Checks the tables agree with the options and with each other (a
    /// model read from a file must not make scoring index out of range).
    pub fn validate(&self) -> Result<(), PerceptionError> {
        let bad = |m: String| Err(PerceptionError::InvalidOptions(m));
        self.options.validate()?;
        if self.options.channels.is_empty() {
            return bad("the model has no channels".into());
        }
        if self.classes == 0 || self.locations == 0 || self.locations > 256 {
            return bad(format!("{} classes and {} locations", self.classes, self.locations));
        }
        check_cells(self.classes, self.locations, self.options.channels.len(), self.options.bins)?;
        if self.edges.len() != self.options.channels.len() {
            return bad(format!(
                "{} bin edges for {} channels",
                self.edges.len(),
                self.options.channels.len()
            ));
        }
        for (c, e) in self.edges.iter().enumerate() {
            if e.bins != self.options.bins || !(e.lo.is_finite() && e.hi.is_finite() && e.hi > e.lo) {
                return bad(format!(
                    "channel {c}: {} bins over [{}, {}], the options say {} bins",
                    e.bins, e.lo, e.hi, self.options.bins
                ));
            }
        }
        let expected = self
            .classes
            .checked_mul(self.locations)
            .and_then(|n| n.checked_mul(self.options.channels.len()))
            .and_then(|n| n.checked_mul(self.options.bins));
        if expected != Some(self.counts.len()) {
            return bad(format!("{} counts, the tables need {expected:?}", self.counts.len()));
        }
        Ok(())
    }

    fn index(&self, class: usize, location: usize, channel: usize, bin: usize) -> usize {
        ((class * self.locations + location) * self.options.channels.len() + channel) * self.options.bins
            + bin
    }

    /// Count of class `class`, location `location`, selected channel
    /// `channel` (an index into `options.channels`), bin `bin`.
    pub fn count(&self, class: usize, location: usize, channel: usize, bin: usize) -> u32 {
        self.counts[self.index(class, location, channel, bin)]
    }

    /// Builds the histograms from training contacts (METHOD.md §2). Bin edges span
    /// all training samples of all classes. Every matrix has the same
    /// columns; the options' channels are among them (every one when the
    /// options name none).
    pub fn train(
        options: &ModelOptions,
        classes: usize,
        locations: usize,
        contacts: &[TrainingContact<'_>],
    ) -> Result<Histograms, PerceptionError> {
        options.validate()?;
        if classes == 0 || locations == 0 {
            return Err(PerceptionError::Training("no classes or no locations".into()));
        }
        let width = contacts.first().map_or(0, |c| c.matrix.channels());
        if let Some((i, c)) = contacts.iter().enumerate().find(|(_, c)| c.matrix.channels() != width) {
            return Err(PerceptionError::Training(format!(
                "contact {i} has {} channels, contact 0 has {width}",
                c.matrix.channels()
            )));
        }
        let mut options = options.clone();
        if options.channels.is_empty() {
            options.channels = (0..width).collect();
        }
        if let Some(&c) = options.channels.iter().find(|&&c| c >= width) {
            return Err(PerceptionError::InvalidOptions(format!(
                "channel {c} does not exist: the matrices have {width} channels (0–{})",
                width.saturating_sub(1)
            )));
        }
        if options.channels.is_empty() && !contacts.is_empty() {
            return Err(PerceptionError::Training("the training matrices have no channels".into()));
        }
        let options = &options;
        check_cells(classes, locations, options.channels.len(), options.bins)?;
        let mut seen = vec![false; classes];
        let mut ranges = vec![(f64::INFINITY, f64::NEG_INFINITY); options.channels.len()];
        for (i, contact) in contacts.iter().enumerate() {
            if contact.class >= classes || contact.location >= locations {
                return Err(PerceptionError::Training(format!(
                    "contact {i}: class {} / location {} outside {classes} classes / {locations} locations",
                    contact.class, contact.location
                )));
            }
            if contact.matrix.is_empty() {
                return Err(PerceptionError::Training(format!("contact {i} has no samples")));
            }
            seen[contact.class] = true;
            for row in contact.matrix.rows() {
                for (range, &c) in ranges.iter_mut().zip(&options.channels) {
                    let x = row[c];
                    if !x.is_finite() {
                        return Err(PerceptionError::Training(format!(
                            "contact {i}: channel {c} value {x} is not finite"
                        )));
                    }
                    range.0 = range.0.min(x);
                    range.1 = range.1.max(x);
                }
            }
        }
        if let Some(missing) = seen.iter().position(|s| !s) {
            return Err(PerceptionError::Training(format!("class {missing} has no training contacts")));
        }
        let edges: Vec<BinEdges> =
            ranges.iter().map(|&(lo, hi)| BinEdges::spanning(lo, hi, options.bins)).collect();
        let mut histograms = Histograms {
            options: options.clone(),
            classes,
            locations,
            edges,
            counts: vec![0; classes * locations * options.channels.len() * options.bins],
        };
        let widths: Vec<f64> = histograms.edges.iter().map(BinEdges::width).collect();
        for contact in contacts {
            for (m, (&c, (edges, &width))) in
                options.channels.iter().zip(histograms.edges.iter().zip(&widths)).enumerate()
            {
                let start = histograms.index(contact.class, contact.location, m, 0);
                let counts = &mut histograms.counts[start..start + options.bins];
                for row in contact.matrix.rows() {
                    counts[edges.bin_of_width(row[c], width)] += 1;
                }
            }
        }
        Ok(histograms)
    }

    /// The floored log probabilities used for scoring.
    pub fn log_model(&self) -> LogModel {
        let o = &self.options;
        let (channels, bins) = (o.channels.len(), o.bins);
        let histogram_locations = match o.kind {
            ModelKind::Located => self.locations,
            ModelKind::Pooled => 1,
        };
        let mut log_p = Vec::with_capacity(self.classes * histogram_locations * channels * bins);
        let mut counts = vec![0.0; bins];
        for n in 0..self.classes {
            for s in 0..histogram_locations {
                for m in 0..channels {
                    counts.iter_mut().for_each(|c| *c = 0.0);
                    let pooled = match o.kind {
                        ModelKind::Located => s..s + 1,
                        ModelKind::Pooled => 0..self.locations,
                    };
                    for location in pooled {
                        for (b, c) in counts.iter_mut().enumerate() {
                            *c += f64::from(self.count(n, location, m, b));
                        }
                    }
                    let probabilities = normalised(&counts, o.smoothing);
                    log_p.extend(probabilities.iter().map(|p| libm::log(p + o.floor)));
                }
            }
        }
        LogModel {
            classes: self.classes,
            locations: self.locations,
            located: o.kind == ModelKind::Located,
            channels: o.channels.clone(),
            wrist: None,
            edges: self.edges.clone(),
            bins,
            normalise: o.normalise,
            log_p,
        }
    }
}

/// Counts → probabilities, optionally smoothed. A histogram with no samples
/// (a class never trained at a location) is uniform: it carries no evidence.
fn normalised(counts: &[f64], smoothing: Option<Smoothing>) -> Vec<f64> {
    let smoothed = match smoothing {
        None => counts.to_vec(),
        Some(s) => {
            let taps: Vec<f64> = (0..=2 * s.half_width)
                .map(|k| {
                    let offset = k as f64 - s.half_width as f64;
                    libm::exp(-offset * offset / (2.0 * s.sigma_bins * s.sigma_bins))
                })
                .collect();
            (0..counts.len())
                .map(|b| {
                    taps.iter()
                        .enumerate()
                        .filter_map(|(k, g)| {
                            let source = (b + k).checked_sub(s.half_width)?;
                            counts.get(source).map(|c| c * g)
                        })
                        .sum()
                })
                .collect()
        }
    };
    let total: f64 = smoothed.iter().sum();
    if total > 0.0 {
        smoothed.iter().map(|c| c / total).collect()
    } else {
        vec![1.0 / counts.len() as f64; counts.len()]
    }
}

/// Floored log probabilities, ready to score contacts (Eq. 4).
#[derive(Debug, Clone, PartialEq)]
pub struct LogModel {
    classes: usize,
    locations: usize,
    located: bool,
    channels: Vec<usize>,
    /// The matrix column of the wrist's yaw, if the hand has one.
    wrist: Option<usize>,
    edges: Vec<BinEdges>,
    bins: usize,
    normalise: Normalise,
    /// `[class][location or 0][channel][bin]`.
    log_p: Vec<f64>,
}

impl LogModel {
    /// The same model, knowing which matrix column is the wrist's yaw (the
    /// one [`LogModel::contact_log_likelihood_everywhere`] can leave out).
    pub fn with_wrist(mut self, wrist: Option<usize>) -> LogModel {
        self.wrist = wrist;
        self
    }

    /// Number of classes.
    pub fn classes(&self) -> usize {
        self.classes
    }

    /// Number of locations.
    pub fn locations(&self) -> usize {
        self.locations
    }

    /// log P_m(b | n, s) for selected channel `m`.
    pub fn log_probability(&self, class: usize, location: usize, m: usize, bin: usize) -> f64 {
        let s = if self.located { location } else { 0 };
        let per_class = if self.located { self.locations } else { 1 };
        self.log_p[((class * per_class + s) * self.channels.len() + m) * self.bins + bin]
    }

    /// Eq. 4: log P(z | n) for every class n, for a contact at `location`:
    /// (1 / (M · N_samples)) Σ_m Σ_j log P_m(b(s_m(j)) | n, s).
    pub fn contact_log_likelihood(
        &self,
        location: usize,
        matrix: &Matrix,
    ) -> Result<Vec<f64>, PerceptionError> {
        let mut out = vec![0.0; self.classes];
        self.contact_log_likelihood_into(location, matrix, &mut out)?;
        Ok(out)
    }

    /// As [`LogModel::contact_log_likelihood`], into `out` (one per class).
    pub fn contact_log_likelihood_into(
        &self,
        location: usize,
        matrix: &Matrix,
        out: &mut [f64],
    ) -> Result<(), PerceptionError> {
        if location >= self.locations {
            return Err(PerceptionError::Contact(format!(
                "location {location} is outside the model's 0..{}",
                self.locations
            )));
        }
        if matrix.is_empty() {
            return Err(PerceptionError::Contact("no samples".into()));
        }
        if out.len() != self.classes {
            return Err(PerceptionError::Contact(format!(
                "{} outputs for {} classes",
                out.len(),
                self.classes
            )));
        }
        // Bins once per sample and channel, then one table walk per class.
        let cells = self.table_cells(matrix, |_| true)?;
        let scale = self.scale(self.channels.len(), matrix.samples());
        walk_side_by_side(|n| self.table(n, location), &cells, out);
        for o in out.iter_mut() {
            *o *= scale;
        }
        Ok(())
    }

    /// Where each sample's value of each selected channel `m` that `used(m)`
    /// keeps falls in a class–location table (`m · bins + b`), sample by
    /// sample; an error names a value that is not finite.
    fn table_cells(
        &self,
        matrix: &Matrix,
        used: impl Fn(usize) -> bool,
    ) -> Result<Vec<usize>, PerceptionError> {
        if let Some(&c) = self.channels.iter().find(|&&c| c >= matrix.channels()) {
            return Err(PerceptionError::Contact(format!(
                "the model reads channel {c}, the contact has {} channels",
                matrix.channels()
            )));
        }
        let mut cells = Vec::with_capacity(matrix.samples() * self.channels.len());
        for (j, row) in matrix.rows().enumerate() {
            for m in (0..self.channels.len()).filter(|&m| used(m)) {
                let c = self.channels[m];
                let x = row[c];
                if !x.is_finite() {
                    return Err(PerceptionError::Contact(format!(
                        "sample {j}, channel {c}: {x} is not finite"
                    )));
                }
                cells.push(m * self.bins + self.edges[m].bin(x));
            }
        }
        Ok(cells)
    }

    /// Eq. 4's factor for `channels` channels and `samples` samples.
    fn scale(&self, channels: usize, samples: usize) -> f64 {
        match self.normalise {
            Normalise::SamplesTimesChannels => 1.0 / (channels * samples) as f64,
            Normalise::Samples => 1.0 / samples as f64,
        }
    }

    /// Class `n`'s log P table at `location` (`m · bins + b`).
    fn table(&self, n: usize, location: usize) -> &[f64] {
        let width = self.channels.len() * self.bins;
        let s = if self.located { location } else { 0 };
        let per_class = if self.located { self.locations } else { 1 };
        &self.log_p[(n * per_class + s) * width..][..width]
    }

    /// Eq. 4 for a contact scored against the histograms of *every*
    /// location s′, as the joint readings and what-where perception need
    /// (METHOD.md §4): `[class][s′]`, flattened. With `wrist` false the
    /// wrist-yaw channel ([`LogModel::with_wrist`]) is left out (and M counts
    /// the channels used), so the score says nothing about where the wrist
    /// was; a hand without one keeps every channel.
    pub fn contact_log_likelihood_everywhere(
        &self,
        matrix: &Matrix,
        wrist: bool,
    ) -> Result<Vec<f64>, PerceptionError> {
        if matrix.is_empty() {
            return Err(PerceptionError::Contact("no samples".into()));
        }
        let keep = |m: usize| wrist || Some(self.channels[m]) != self.wrist;
        let used = (0..self.channels.len()).filter(|&m| keep(m)).count();
        if used == 0 {
            return Err(PerceptionError::Contact("no channel left once the wrist is left out".into()));
        }
        let cells = self.table_cells(matrix, keep)?;
        let scale = self.scale(used, matrix.samples());
        let l = self.locations;
        let mut out = vec![0.0; self.classes * l];
        walk_side_by_side(|t| self.table(t / l, t % l), &cells, &mut out);
        for o in out.iter_mut() {
            *o *= scale;
        }
        Ok(out)
    }
}

/// `sums[t]` = Σ `table(t)[i]` over `cells` in order, from +0.0: a chain of
/// dependent additions each, so eight tables are walked side by side
/// (looked up by `table`, with no list of them made per contact).
fn walk_side_by_side<'t>(table: impl Fn(usize) -> &'t [f64], cells: &[usize], sums: &mut [f64]) {
    /// `R` tables' sums at once, from table `first`.
    fn block<'t, const R: usize>(
        table: &impl Fn(usize) -> &'t [f64],
        first: usize,
        cells: &[usize],
        sums: &mut [f64],
    ) {
        let tables: [&[f64]; R] = std::array::from_fn(|r| table(first + r));
        let mut acc = [0.0; R];
        for &i in cells {
            for (acc, table) in acc.iter_mut().zip(&tables) {
                *acc += table[i];
            }
        }
        sums.copy_from_slice(&acc);
    }
    for (b, sums) in sums.chunks_mut(8).enumerate() {
        let first = b * 8;
        match sums.len() {
            8 => block::<8>(&table, first, cells, sums),
            7 => block::<7>(&table, first, cells, sums),
            6 => block::<6>(&table, first, cells, sums),
            5 => block::<5>(&table, first, cells, sums),
            4 => block::<4>(&table, first, cells, sums),
            3 => block::<3>(&table, first, cells, sums),
            2 => block::<2>(&table, first, cells, sums),
            _ => block::<1>(&table, first, cells, sums),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn options(bins: usize, channels: Vec<usize>) -> ModelOptions {
        ModelOptions { bins, channels, ..ModelOptions::default() }
    }

    fn rows(values: &[f64]) -> Matrix {
        let rows: Vec<[f64; 5]> = values.iter().map(|&v| [v, 0.0, 0.0, 0.0, 0.0]).collect();
        Matrix::from_rows(&rows)
    }

    #[test]
    fn tables_walked_side_by_side_sum_as_one_at_a_time() {
        let mut state = 0x9e37_79b9_7f4a_7c15u64;
        let mut next = || {
            state = state.wrapping_mul(6_364_136_223_846_793_005).wrapping_add(1_442_695_040_888_963_407);
            state >> 11
        };
        let width = 48;
        let cells: Vec<usize> = (0..250).map(|_| (next() % width as u64) as usize).collect();
        for count in 1..20 {
            let owned: Vec<Vec<f64>> = (0..count)
                .map(|_| (0..width).map(|_| -((next() % 1_000_000) as f64) / 7919.0).collect())
                .collect();
            let mut sums = vec![f64::NAN; count];
            walk_side_by_side(|t| &owned[t], &cells, &mut sums);
            for (table, sum) in owned.iter().zip(&sums) {
                let mut one = 0.0;
                for &i in &cells {
                    one += table[i];
                }
                assert_eq!(sum.to_bits(), one.to_bits(), "{count} tables");
            }
        }
    }

    #[test]
    fn bins_follow_the_spec_formula() {
        let edges = BinEdges::spanning(0.0, 3.0, 3);
        let delta = 1e-9 * 3.0;
        assert_eq!(edges.lo, -delta);
        assert_eq!(edges.hi, 3.0 + delta);
        assert_eq!(edges.bin(0.0), 0);
        assert_eq!(edges.bin(0.999), 0);
        assert_eq!(edges.bin(1.0 + 2.0 * delta), 1);
        assert_eq!(edges.bin(3.0), 2);
        // Outside the range: the nearest end bin, not the first.
        assert_eq!(edges.bin(-50.0), 0);
        assert_eq!(edges.bin(50.0), 2);
        // δ uses max(1, range) for small ranges.
        assert_eq!(BinEdges::spanning(0.0, 0.5, 2).lo, -1e-9);
    }

    #[test]
    fn bins_without_floor_equal_the_floor_formula() {
        let by_floor = |edges: &BinEdges, x: f64| {
            let position = ((x - edges.lo) / edges.width()).floor();
            if position <= 0.0 {
                0
            } else if position >= (edges.bins - 1) as f64 {
                edges.bins - 1
            } else {
                position as usize
            }
        };
        let mut state = 0x2545_f491_4f6c_dd1du64;
        let mut next = || {
            state = state.wrapping_mul(6_364_136_223_846_793_005).wrapping_add(1_442_695_040_888_963_407);
            state >> 11
        };
        for bins in [1, 2, 3, 7, 100, 1000] {
            for (min, max) in [(0.0, 3.0), (-2.5, 1e-12), (-1e6, 1e6), (0.1, 0.3)] {
                let edges = BinEdges::spanning(min, max, bins);
                let w = edges.width();
                let mut xs = vec![f64::NAN, f64::INFINITY, f64::NEG_INFINITY, 0.0, -0.0, edges.lo, edges.hi];
                for b in 0..=bins {
                    // Every edge, and the values a few ulps either side of it.
                    let edge = edges.lo + w * b as f64;
                    let mut x = edge;
                    for _ in 0..3 {
                        x = x.next_down();
                    }
                    for _ in 0..7 {
                        xs.push(x);
                        x = x.next_up();
                    }
                }
                let span = edges.hi - edges.lo;
                xs.extend(
                    (0..2000).map(|_| edges.lo - span + 3.0 * span * (next() as f64 / (1u64 << 53) as f64)),
                );
                for x in xs {
                    assert_eq!(edges.bin(x), by_floor(&edges, x), "x {x:e}, {bins} bins over [{min}, {max}]");
                }
            }
        }
    }

    #[test]
    fn counts_and_likelihood_by_hand() {
        // Two classes, one location, one channel, three bins over [0, 3].
        // Class 0 samples: 0.5, 0.5, 1.5, 2.9 → counts 2, 1, 1.
        // Class 1 samples: 0.0, 2.5, 2.6, 3.0 → counts 1, 0, 3.
        let a = rows(&[0.5, 0.5, 1.5, 2.9]);
        let b = rows(&[0.0, 2.5, 2.6, 3.0]);
        let training = [
            TrainingContact { class: 0, location: 0, matrix: &a },
            TrainingContact { class: 1, location: 0, matrix: &b },
        ];
        let h = Histograms::train(&options(3, vec![0]), 2, 1, &training).unwrap();
        assert_eq!((0..3).map(|b| h.count(0, 0, 0, b)).collect::<Vec<_>>(), [2, 1, 1]);
        assert_eq!((0..3).map(|b| h.count(1, 0, 0, b)).collect::<Vec<_>>(), [1, 0, 3]);
        let model = h.log_model();
        // Test contact: 0.2 (bin 0), 1.2 (bin 1). M = 1, N_samples = 2.
        let l = model.contact_log_likelihood(0, &rows(&[0.2, 1.2])).unwrap();
        let eps = f64::EPSILON;
        let expected0 = ((0.5 + eps).ln() + (0.25 + eps).ln()) / 2.0;
        let expected1 = ((0.25 + eps).ln() + (0.0 + eps).ln()) / 2.0;
        assert!((l[0] - expected0).abs() < 1e-12);
        assert!((l[1] - expected1).abs() < 1e-12);
    }

    #[test]
    fn scoring_everywhere_agrees_with_the_located_score_and_can_leave_the_wrist_out() {
        // Two classes, two locations, all five channels, four bins.
        let a = Matrix::from_rows(&[[0.1, 0.2, 0.3, 0.4, 0.0], [0.9, 0.8, 0.7, 0.6, 0.1]]);
        let b = Matrix::from_rows(&[[0.5, 0.5, 0.5, 0.5, 0.9], [0.6, 0.6, 0.6, 0.6, 1.0]]);
        let training = [
            TrainingContact { class: 0, location: 0, matrix: &a },
            TrainingContact { class: 1, location: 1, matrix: &b },
            TrainingContact { class: 0, location: 1, matrix: &b },
        ];
        let model = Histograms::train(&options(4, vec![0, 1, 2, 3, 4]), 2, 2, &training)
            .unwrap()
            .log_model()
            .with_wrist(Some(4));
        let everywhere = model.contact_log_likelihood_everywhere(&a, true).unwrap();
        assert_eq!(everywhere.len(), 4);
        for s in 0..2 {
            let located = model.contact_log_likelihood(s, &a).unwrap();
            for n in 0..2 {
                assert_eq!(everywhere[n * 2 + s].to_bits(), located[n].to_bits(), "n {n} s {s}");
            }
        }
        // Without the wrist: the same as a model trained on channels 0–3 only.
        let no_wrist = Histograms::train(&options(4, vec![0, 1, 2, 3]), 2, 2, &training).unwrap().log_model();
        let without = model.contact_log_likelihood_everywhere(&a, false).unwrap();
        for s in 0..2 {
            let expected = no_wrist.contact_log_likelihood(s, &a).unwrap();
            for n in 0..2 {
                assert!((without[n * 2 + s] - expected[n]).abs() < 1e-12);
            }
        }
        let wrist_only =
            Histograms::train(&options(4, vec![4]), 2, 2, &training).unwrap().log_model().with_wrist(Some(4));
        assert!(wrist_only.contact_log_likelihood_everywhere(&a, false).is_err());
        // A hand without a wrist channel keeps every channel.
        let everywhere_again =
            model.clone().with_wrist(None).contact_log_likelihood_everywhere(&a, false).unwrap();
        assert_eq!(everywhere_again, everywhere);
    }

    #[test]
    fn normalising_by_samples_only_scales_by_the_channel_count() {
        let a = Matrix::from_rows(&[[0.1, 0.2, 0.3, 0.4, 0.5], [0.9, 0.8, 0.7, 0.6, 0.5]]);
        let b = Matrix::from_rows(&[[0.5; 5], [0.6; 5]]);
        let training = [
            TrainingContact { class: 0, location: 0, matrix: &a },
            TrainingContact { class: 1, location: 0, matrix: &b },
        ];
        let both = options(4, vec![0, 1, 2, 3, 4]);
        let per_samples = ModelOptions { normalise: Normalise::Samples, ..both.clone() };
        let l1 = Histograms::train(&both, 2, 1, &training)
            .unwrap()
            .log_model()
            .contact_log_likelihood(0, &a)
            .unwrap();
        let l2 = Histograms::train(&per_samples, 2, 1, &training)
            .unwrap()
            .log_model()
            .contact_log_likelihood(0, &a)
            .unwrap();
        for n in 0..2 {
            assert!((l2[n] - 5.0 * l1[n]).abs() < 1e-12);
        }
    }

    #[test]
    fn pooled_sums_over_locations_located_does_not() {
        // Class 0 at location 0 low values, at location 1 high values.
        let low = rows(&[0.0, 0.1]);
        let high = rows(&[0.9, 1.0]);
        let training = [
            TrainingContact { class: 0, location: 0, matrix: &low },
            TrainingContact { class: 0, location: 1, matrix: &high },
            TrainingContact { class: 1, location: 0, matrix: &high },
            TrainingContact { class: 1, location: 1, matrix: &low },
        ];
        let located = Histograms::train(&options(2, vec![0]), 2, 2, &training).unwrap().log_model();
        let l = located.contact_log_likelihood(0, &low).unwrap();
        assert!(l[0] > l[1]);
        let l = located.contact_log_likelihood(1, &low).unwrap();
        assert!(l[1] > l[0]);
        let pooled_options = ModelOptions { kind: ModelKind::Pooled, ..options(2, vec![0]) };
        let pooled = Histograms::train(&pooled_options, 2, 2, &training).unwrap().log_model();
        let l = pooled.contact_log_likelihood(0, &low).unwrap();
        assert!((l[0] - l[1]).abs() < 1e-12, "pooled: classes identical overall");
        assert!((l[0] - 0.5f64.ln()).abs() < 1e-12);
    }

    #[test]
    fn an_untrained_location_carries_no_evidence() {
        let a = rows(&[0.0, 1.0]);
        let training = [
            TrainingContact { class: 0, location: 0, matrix: &a },
            TrainingContact { class: 1, location: 1, matrix: &a },
        ];
        let model = Histograms::train(&options(2, vec![0]), 2, 2, &training).unwrap().log_model();
        let l = model.contact_log_likelihood(1, &a).unwrap();
        // Class 0 never trained at location 1: uniform 1/2 per bin.
        assert!((l[0] - (0.5 + f64::EPSILON).ln()).abs() < 1e-12);
    }

    #[test]
    fn smoothing_spreads_counts_to_neighbours_and_renormalises() {
        let p = normalised(&[0.0, 4.0, 0.0, 0.0], Some(Smoothing { sigma_bins: 1.0, half_width: 1 }));
        let g = (-0.5f64).exp();
        let total = 4.0 * (1.0 + 2.0 * g);
        assert!((p[0] - 4.0 * g / total).abs() < 1e-12);
        assert!((p[1] - 4.0 / total).abs() < 1e-12);
        assert!((p[2] - 4.0 * g / total).abs() < 1e-12);
        assert_eq!(p[3], 0.0);
        assert!((p.iter().sum::<f64>() - 1.0).abs() < 1e-12);
    }

    #[test]
    fn bad_options_and_data_are_refused() {
        let a = rows(&[0.0]);
        let one = [TrainingContact { class: 0, location: 0, matrix: &a }];
        assert!(Histograms::train(&options(0, vec![0]), 1, 1, &one).is_err());
        let err = Histograms::train(&options(3, vec![5]), 1, 1, &one).unwrap_err();
        assert!(err.to_string().contains("channel 5 does not exist: the matrices have 5 channels"), "{err}");
        assert!(Histograms::train(&options(3, vec![0, 0]), 1, 1, &one).is_err());
        let err = Histograms::train(&options(3, vec![0]), 2, 1, &one).unwrap_err();
        assert!(err.to_string().contains("class 1"), "{err}");
        let nan = rows(&[f64::NAN]);
        let bad = [TrainingContact { class: 0, location: 0, matrix: &nan }];
        assert!(Histograms::train(&options(3, vec![0]), 1, 1, &bad).is_err());
        let model = Histograms::train(&options(3, vec![0]), 1, 1, &one).unwrap().log_model();
        assert!(model.contact_log_likelihood(1, &a).is_err());
        assert!(model.contact_log_likelihood(0, &Matrix::new(5)).is_err());
        // Matrices of another hand: refused in training and in scoring.
        let three = Matrix::from_rows(&[[0.0, 1.0, 2.0]]);
        let mixed = [one[0], TrainingContact { class: 0, location: 0, matrix: &three }];
        let err = Histograms::train(&options(3, vec![0]), 1, 1, &mixed).unwrap_err();
        assert!(err.to_string().contains("contact 1 has 3 channels, contact 0 has 5"), "{err}");
        let wide = Histograms::train(&options(3, vec![4]), 1, 1, &one).unwrap().log_model();
        let err = wide.contact_log_likelihood(0, &three).unwrap_err();
        assert!(err.to_string().contains("channel 4, the contact has 3"), "{err}");
    }

    #[test]
    fn no_channels_named_means_every_channel_of_the_data() {
        let sixteen = Matrix::from_values(16, (0..32).map(f64::from).collect()).unwrap();
        let training = [TrainingContact { class: 0, location: 0, matrix: &sixteen }];
        let h = Histograms::train(&ModelOptions::default(), 1, 1, &training).unwrap();
        assert_eq!(h.options.channels, (0..16).collect::<Vec<_>>());
        assert_eq!(h.edges.len(), 16);
        let l = h.log_model().contact_log_likelihood(0, &sixteen).unwrap();
        assert!(l[0].is_finite());
    }
}
