use feel_perception::{Belief, Posterior, Relative, Settled};

/// Which reading of the paper's prediction error (Eq. 9) the interestingness
/// is built on (METHOD.md §4, option `--reading`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Reading {
    /// `e_t(s) = B_t[s][ĉ_t] − β`: the location's own belief in the MAP class.
    #[default]
    Located,
    /// `e_t(s) = max_n B_t[s][n] − β`: the location's own confidence.
    LocationMax,
    /// e_t(s) = P(s′ = s | z_1..t) − β: the location marginal of a joint
    /// posterior over (class, location hypothesis).
    JointMarginal,
    /// e_t(n, s′) = P(n, s′ | z_1..t) − β per pair; the policy chooses a pair
    /// and goes to its location.
    JointPair,
}

impl Reading {
    /// Every reading, in the order studies list them.
    pub const ALL: [Reading; 4] =
        [Reading::Located, Reading::LocationMax, Reading::JointMarginal, Reading::JointPair];

    /// The name on the command line and in results.
    pub fn name(self) -> &'static str {
        match self {
            Reading::Located => "located",
            Reading::LocationMax => "location-max",
            Reading::JointMarginal => "joint-marginal",
            Reading::JointPair => "joint-pair",
        }
    }

    /// The reading called `name`.
    pub fn from_name(name: &str) -> Option<Reading> {
        Reading::ALL.into_iter().find(|r| r.name() == name)
    }

    /// True for the readings built on the joint (class, location) posterior.
    pub fn is_joint(self) -> bool {
        matches!(self, Reading::JointMarginal | Reading::JointPair)
    }
}

/// What the class decision is made on (METHOD.md §3–4, option `--perception`).
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub enum Perception {
    /// Each contact scored at the location it was made (the paper).
    #[default]
    Located,
    /// The object's yaw on the base is unknown: hypotheses (class n, yaw
    /// offset k) over these offsets in location steps; a contact at s under
    /// (n, k) is scored with the histograms of location (s − k) mod L, the
    /// wrist channel left out; decisions on the class marginal.
    WhatWhere {
        /// The offsets k considered.
        offsets: Vec<i64>,
    },
}

impl Perception {
    /// What-where over offsets −K..K (all L locations when `half_width` ≥ L/2).
    pub fn what_where(half_width: usize, locations: usize) -> Perception {
        let offsets = if 2 * half_width + 1 >= locations {
            (0..locations as i64).collect()
        } else {
            (-(half_width as i64)..=half_width as i64).collect()
        };
        Perception::WhatWhere { offsets }
    }

    /// What-where: the hypotheses P(n, k | z), flattened `[k][n]`, that a
    /// uniform start becomes after a contact at `location` scored against
    /// every location by `table` (`[n][s′]`, the wrist channel left out),
    /// then their class sums: `classes · (K + 1)` values in `out`, the bits
    /// of the Bayes step from uniform hypotheses. Empty under located
    /// perception.
    pub fn what_where_start(
        &self,
        (classes, locations): (usize, usize),
        location: usize,
        table: &[f64],
        out: &mut Vec<f64>,
    ) {
        out.clear();
        let Perception::WhatWhere { offsets } = self else { return };
        let k = offsets.len();
        let shifted: Vec<u32> = shifted(offsets, location, locations).collect();
        out.resize(classes * k, 1.0 / (classes * k) as f64);
        let mut sums = vec![0.0; classes];
        what_where_posterior_step(out, (table, locations), &shifted, &mut sums);
        out.extend_from_slice(&sums);
    }

    /// `located` or `what-where`.
    pub fn name(&self) -> &'static str {
        match self {
            Perception::Located => "located",
            Perception::WhatWhere { .. } => "what-where",
        }
    }
}

/// How an episode perceives and reads its beliefs.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct ExplorationOptions {
    /// The reading of Eq. 9.
    pub reading: Reading,
    /// For the joint readings: score with the wrist-yaw channel too.
    pub joint_wrist: bool,
    /// Located or what-where perception.
    pub perception: Perception,
}

impl ExplorationOptions {
    /// True if contacts must come with their score against every location
    /// with the wrist channel ([`Evidence::everywhere`]).
    pub fn needs_everywhere(&self) -> bool {
        self.reading.is_joint() && self.joint_wrist
    }

    /// True if contacts must come with their score against every location
    /// without the wrist channel ([`Evidence::everywhere_without_wrist`]).
    pub fn needs_everywhere_without_wrist(&self) -> bool {
        (self.reading.is_joint() && !self.joint_wrist)
            || matches!(self.perception, Perception::WhatWhere { .. })
    }
}

/// What one contact tells: its Eq. 4 score at the location it was made and,
/// when the options need them, against every location `[class][s′]` as
/// relative likelihoods exp(ℓ − max ℓ) (in (0, 1], so that the joint
/// posteriors update by products, without logarithms).
#[derive(Debug, Clone, Copy, Default)]
pub struct Evidence<'a> {
    /// log P(z | n, s) at the touched location s, per class.
    pub located: &'a [f64],
    /// `located` relative to its maximum ([`Relative::of`]), if computed
    /// already (off-line replay does it once per contact); computed here
    /// otherwise.
    pub relative: Option<Relative<'a>>,
    /// The belief a uniform prior becomes after this contact
    /// ([`Belief::after_uniform`]), if worked out already (off-line replay
    /// does it once per contact): an episode's first contact, and a
    /// location's first, then take it instead of updating.
    pub after_uniform: Option<Settled<'a>>,
    /// P(z | n, s′) / max for every s′, every channel.
    pub everywhere: Option<&'a [f64]>,
    /// P(z | n, s′) / max for every s′, the wrist channel left out.
    pub everywhere_without_wrist: Option<&'a [f64]>,
    /// What-where: the hypotheses a uniform start becomes after this
    /// contact, then their class sums ([`Perception::what_where_start`]),
    /// if worked out already (off-line replay does it once per contact): an
    /// episode's first contact, and a location's first, then take them
    /// instead of updating.
    pub what_where_start: Option<&'a [f64]>,
}

/// The location (s − k) mod L whose histograms score hypothesis offset k
/// for a contact at `location`, for each of `offsets`.
fn shifted(offsets: &[i64], location: usize, locations: usize) -> impl Iterator<Item = u32> + '_ {
    let l = locations as i64;
    offsets.iter().map(move |&o| (location as i64 - o).rem_euclid(l) as u32)
}

/// Multiplies `weights` by `likelihood` and normalises them to sum 1.
fn update_linear(weights: &mut [f64], likelihood: impl Iterator<Item = f64>) {
    let mut sum = 0.0;
    for (w, l) in weights.iter_mut().zip(likelihood) {
        *w *= l;
        sum += *w;
    }
    let scale = 1.0 / sum;
    for w in weights.iter_mut() {
        *w *= scale;
    }
}

/// What-where's Bayes step (METHOD.md §3): the hypotheses `a` and the
/// touched location's state `b`, both flattened `[offset i][class c]`, times
/// each hypothesis's likelihood `table[c · l + shifted[i]]`, normalised to
/// sum 1; then `a_sums[c]` and `b_sums[c]` are their classes' sums over the
/// offsets. The normalisers add in hypothesis order (class, then offset)
/// from 0 and the classes' sums in offset order from −0.0: the bits of
/// multiplying, summing, scaling and summing each class in turn. The two
/// normalisers run side by side, each a chain of dependent additions; the
/// classes' sums run side by side too, a row of offsets at a time.
///
/// `joint`, when the offsets are all L locations: the joint readings'
/// posterior `[class][s′]` and its likelihoods, updated as
/// [`update_linear`] would, its normaliser a third chain beside the others.
fn what_where_step(
    (a, b): (&mut [f64], &mut [f64]),
    (table, l): (&[f64], usize),
    shifted: &[u32],
    (a_sums, b_sums): (&mut [f64], &mut [f64]),
    joint: Option<(&mut [f64], &[f64])>,
) {
    let n = a_sums.len();
    let k = shifted.len();
    let (mut sum_a, mut sum_b) = (0.0, 0.0);
    match joint {
        Some((joint, likelihood)) if k == l => {
            let mut sum_j = 0.0;
            let rows = table.chunks_exact(l).zip(joint.chunks_exact_mut(l)).zip(likelihood.chunks_exact(l));
            for (c, ((row, hj), lj)) in rows.enumerate() {
                let mut j = c;
                for ((&at, w), &wl) in shifted.iter().zip(hj.iter_mut()).zip(lj) {
                    let likelihood = row[at as usize];
                    a[j] *= likelihood;
                    sum_a += a[j];
                    b[j] *= likelihood;
                    sum_b += b[j];
                    *w *= wl;
                    sum_j += *w;
                    j += n;
                }
            }
            let scale = 1.0 / sum_j;
            for w in joint.iter_mut() {
                *w *= scale;
            }
        }
        joint => {
            for (c, row) in table.chunks_exact(l).enumerate().take(n) {
                let mut j = c;
                for &at in shifted {
                    let likelihood = row[at as usize];
                    a[j] *= likelihood;
                    sum_a += a[j];
                    b[j] *= likelihood;
                    sum_b += b[j];
                    j += n;
                }
            }
            if let Some((joint, likelihood)) = joint {
                update_linear(joint, likelihood.iter().copied());
            }
        }
    }
    scale_and_sum_columns([(a, 1.0 / sum_a, a_sums), (b, 1.0 / sum_b, b_sums)]);
}

/// [`what_where_step`] for the hypotheses alone (a posterior-only
/// exploration): the same operations on them, so the same bits.
fn what_where_posterior_step(
    a: &mut [f64],
    (table, l): (&[f64], usize),
    shifted: &[u32],
    a_sums: &mut [f64],
) {
    let n = a_sums.len();
    let mut sum_a = 0.0;
    for (c, row) in table.chunks_exact(l).enumerate().take(n) {
        let mut j = c;
        for &at in shifted {
            a[j] *= row[at as usize];
            sum_a += a[j];
            j += n;
        }
    }
    scale_and_sum_columns([(a, 1.0 / sum_a, a_sums)]);
}

/// For each part `(rows, scale, sums)` of `parts`, its values flattened
/// `[row][column]` with `sums.len()` columns: every value `*= scale`, then
/// `sums[c]` = Σ_rows `rows[r · columns + c]` added in row order from −0.0
/// (as `Iterator::sum`). The parts have as many columns each; up to eight
/// columns of every part are scaled and summed side by side in registers, a
/// row at a time (each sum is a chain of dependent additions).
fn scale_and_sum_columns<const P: usize>(parts: [(&mut [f64], f64, &mut [f64]); P]) {
    /// `R` columns of every part at once, from column `first`.
    fn block<const R: usize, const P: usize>(parts: &mut [(&mut [f64], f64, &mut [f64]); P], first: usize) {
        let mut acc = [[-0.0; R]; P];
        for (part, acc) in parts.iter_mut().zip(&mut acc) {
            let (rows, scale, sums) = part;
            let columns = sums.len();
            for row in rows.chunks_exact_mut(columns) {
                let row: &mut [f64; R] = (&mut row[first..first + R]).try_into().expect("R columns");
                for (x, acc) in row.iter_mut().zip(acc.iter_mut()) {
                    *x *= *scale;
                    *acc += *x;
                }
            }
        }
        for (part, acc) in parts.iter_mut().zip(&acc) {
            part.2[first..first + R].copy_from_slice(acc);
        }
    }
    let mut parts = parts;
    let count = parts[0].2.len();
    let mut first = 0;
    while first < count {
        let r = (count - first).min(8);
        match r {
            8 => block::<8, P>(&mut parts, first),
            7 => block::<7, P>(&mut parts, first),
            6 => block::<6, P>(&mut parts, first),
            5 => block::<5, P>(&mut parts, first),
            4 => block::<4, P>(&mut parts, first),
            3 => block::<3, P>(&mut parts, first),
            2 => block::<2, P>(&mut parts, first),
            _ => block::<1, P>(&mut parts, first),
        }
        first += r;
    }
}

/// `sums[s]` = Σ_c `rows[c · width + s]`, added in row order from 0.
fn sum_rows(sums: &mut Vec<f64>, rows: &[f64], width: usize) {
    sums.clear();
    sums.resize(width, 0.0);
    for row in rows.chunks_exact(width) {
        for (sum, x) in sums.iter_mut().zip(row) {
            *sum += x;
        }
    }
}

/// The state of one episode that policies read (METHOD.md §3–4).
#[derive(Debug, Clone)]
pub struct Exploration {
    options: ExplorationOptions,
    threshold: f64,
    contacts: usize,
    classes: usize,
    locations: usize,
    /// The class posterior the decision is made on.
    posterior: Posterior,
    /// What-where: P(n, k | z), flattened [k][n].
    hypotheses: Vec<f64>,
    /// What-where: the class marginal, reused.
    class_weights: Vec<f64>,
    /// `B_t[s][n]`, as normalised probabilities, flattened `[s][n]`.
    location_beliefs: Vec<f64>,
    /// Located perception: each location's belief, updated by its own
    /// contacts.
    located: Vec<Belief>,
    /// What-where: P(n, k | the location's contacts), flattened [s][k][n].
    location_state: Vec<f64>,
    /// Locations touched since the last reset.
    touched: Vec<usize>,
    /// Joint readings: P(n, s′ | z), flattened `[n][s′]`.
    joint: Vec<f64>,
    /// Contacts per location.
    visits: Vec<u32>,
    /// How often the MAP class changed from one contact to the next.
    map_changes: u32,
    /// e_{t−1} and e_t: per location, or per (n, s′) pair for joint-pair.
    previous_error: Vec<f64>,
    error: Vec<f64>,
    /// I_t, as `error`.
    interestingness: Vec<f64>,
    /// Joint-pair: I_t averaged over classes, per location (for maps).
    location_interestingness: Vec<f64>,
    /// The choices whose e_{t−1} and e_t may differ (touched or re-read at
    /// the last step); every other choice has I_t = e_t².
    changed: Vec<usize>,
    /// This contact's relative likelihood, when the caller has none.
    relative: Vec<f64>,
    /// What-where: (s − k_i) mod L for every location s and offset k_i,
    /// flattened [s][i] (worked out once, not per hypothesis and step).
    shifted: Vec<u32>,
    /// Per-location sums over classes, reused.
    per_location: Vec<f64>,
    /// Only the posterior is kept up to date ([`Exploration::set_posterior_only`]).
    posterior_only: bool,
}

/// The number of choices `reading` reads, and e_0, every choice's error
/// before the first contact.
fn first_error(reading: Reading, classes: usize, locations: usize, threshold: f64) -> (usize, f64) {
    match reading {
        Reading::Located | Reading::LocationMax => (locations, 1.0 / classes as f64 - threshold),
        Reading::JointMarginal => (locations, 1.0 / locations as f64 - threshold),
        Reading::JointPair => (classes * locations, 1.0 / (classes * locations) as f64 - threshold),
    }
}

fn fill(v: &mut Vec<f64>, n: usize, x: f64) {
    v.clear();
    v.resize(n, x);
}

impl Exploration {
    /// Before the first contact, located reading and perception.
    pub fn new(classes: usize, locations: usize, threshold: f64) -> Exploration {
        Exploration::with_options(ExplorationOptions::default(), classes, locations, threshold)
    }

    /// Before the first contact: uniform posterior and beliefs, e_0 the
    /// reading's value under the uniform prior (1/N − β for the per-location
    /// readings, 1/L − β for joint-marginal, 1/(N·L) − β for joint-pair).
    pub fn with_options(
        options: ExplorationOptions,
        classes: usize,
        locations: usize,
        threshold: f64,
    ) -> Exploration {
        let mut e = Exploration {
            options,
            threshold,
            contacts: 0,
            classes,
            locations,
            posterior: Posterior::uniform(classes),
            hypotheses: Vec::new(),
            class_weights: Vec::new(),
            location_beliefs: Vec::new(),
            located: Vec::new(),
            location_state: Vec::new(),
            touched: Vec::new(),
            joint: Vec::new(),
            visits: Vec::new(),
            map_changes: 0,
            previous_error: Vec::new(),
            error: Vec::new(),
            interestingness: Vec::new(),
            location_interestingness: Vec::new(),
            changed: Vec::new(),
            relative: Vec::new(),
            shifted: Vec::new(),
            per_location: Vec::new(),
            posterior_only: false,
        };
        e.reset(classes, locations, threshold);
        e
    }

    /// For a policy that reads nothing per location but the visits
    /// (passive, sweep, infogain): contacts then update the posterior (and,
    /// under what-where perception, the hypotheses it is made of), the visits
    /// and the MAP changes only. The location beliefs, prediction errors,
    /// interestingness and joint readings stay as the last reset left them,
    /// and the posterior takes the same values, bit for bit, as with
    /// everything kept. Takes effect from the next contact; set it before an
    /// episode's first.
    pub fn set_posterior_only(&mut self, on: bool) {
        self.posterior_only = on;
    }

    /// Back to the state before the first contact, keeping the options and
    /// the buffers (an off-line sweep runs hundreds of thousands of episodes).
    pub fn reset(&mut self, classes: usize, locations: usize, threshold: f64) {
        let uniform = 1.0 / classes as f64;
        let (choices, e0) = first_error(self.options.reading, classes, locations, threshold);
        self.contacts = 0;
        self.map_changes = 0;
        self.posterior.reset_uniform(classes);
        // The same shape again: only what the episode touched differs from
        // the start (an untouched location keeps B = 1/N and, under the
        // per-location readings, e = e_0 and I = e_0²).
        let k = match &self.options.perception {
            Perception::Located => 0,
            Perception::WhatWhere { offsets } => offsets.len(),
        };
        let same = classes == self.classes
            && locations == self.locations
            && threshold.to_bits() == self.threshold.to_bits()
            && self.error.len() == choices
            && self.location_beliefs.len() == classes * locations
            && match k {
                0 => self.located.len() == locations,
                k => self.location_state.len() == classes * locations * k,
            };
        self.threshold = threshold;
        self.classes = classes;
        self.locations = locations;
        if same {
            let uniform_pair = if k > 0 { 1.0 / (classes * k) as f64 } else { 0.0 };
            for &s in &self.touched {
                match k {
                    0 => self.located[s].reset_uniform(classes),
                    k => self.location_state[s * classes * k..(s + 1) * classes * k].fill(uniform_pair),
                }
                self.location_beliefs[s * classes..(s + 1) * classes].fill(uniform);
                self.visits[s] = 0;
            }
            if k > 0 {
                self.hypotheses.fill(uniform_pair);
                self.class_weights.fill(uniform);
            }
            if self.options.reading.is_joint() {
                self.joint.fill(1.0 / (classes * locations) as f64);
                self.previous_error.fill(e0);
                self.error.fill(e0);
                self.interestingness.fill(e0 * e0);
                self.location_interestingness.fill(e0 * e0);
            } else {
                for &s in &self.touched {
                    self.previous_error[s] = e0;
                    self.error[s] = e0;
                    self.interestingness[s] = e0 * e0;
                }
            }
            self.touched.clear();
            self.changed.clear();
            return;
        }
        self.touched.clear();
        fill(&mut self.location_beliefs, classes * locations, uniform);
        match &self.options.perception {
            Perception::Located => {
                self.located.clear();
                self.located.resize(locations, Belief::uniform(classes));
                self.location_state.clear();
                self.hypotheses.clear();
            }
            Perception::WhatWhere { offsets } => {
                let k = offsets.len();
                let uniform_pair = 1.0 / (classes * k) as f64;
                if self.shifted.len() != locations * k {
                    self.shifted.clear();
                    for s in 0..locations {
                        self.shifted.extend(shifted(offsets, s, locations));
                    }
                }
                self.located.clear();
                fill(&mut self.location_state, classes * locations * k, uniform_pair);
                fill(&mut self.hypotheses, classes * k, uniform_pair);
                fill(&mut self.class_weights, classes, uniform);
            }
        }
        self.visits.clear();
        self.visits.resize(locations, 0);
        if self.options.reading.is_joint() {
            fill(&mut self.joint, classes * locations, 1.0 / (classes * locations) as f64);
        } else {
            self.joint.clear();
        }
        self.changed.clear();
        fill(&mut self.previous_error, choices, e0);
        fill(&mut self.error, choices, e0);
        fill(&mut self.interestingness, choices, e0 * e0);
        if self.options.reading == Reading::JointPair {
            fill(&mut self.location_interestingness, locations, e0 * e0);
        } else {
            self.location_interestingness.clear();
        }
    }

    /// Adds a contact at `location` with per-class log-likelihood
    /// `log_likelihood` (Eq. 4), for the located reading and perception.
    pub fn observe(&mut self, location: usize, log_likelihood: &[f64]) {
        self.observe_evidence(location, Evidence { located: log_likelihood, ..Evidence::default() });
    }

    /// Adds a contact at `location`: updates the posterior (Eqs. 1, 5), the
    /// location's belief, the joint posterior if the reading needs it, the
    /// prediction errors (Eq. 9) and the interestingness (Eq. 8).
    ///
    /// # Panics
    /// If the options need a score against every location that `evidence`
    /// does not carry (a caller's bug: [`ExplorationOptions::needs_everywhere`]).
    #[inline(always)]
    pub fn observe_evidence(&mut self, location: usize, evidence: Evidence<'_>) {
        let previous_map = self.posterior.map_class();
        self.contacts += 1;
        if self.visits[location] == 0 {
            self.touched.push(location);
        }
        self.visits[location] += 1;
        let (n, l) = (self.classes, self.locations);
        let joint_table = self.options.reading.is_joint().then(|| {
            if self.options.joint_wrist {
                evidence.everywhere.expect("the joint readings need each contact scored at every location")
            } else {
                evidence
                    .everywhere_without_wrist
                    .expect("the joint readings need each contact scored at every location")
            }
        });
        match &self.options.perception {
            Perception::Located => {
                let relative = match evidence.relative {
                    Some(relative) => relative,
                    None => {
                        let max = Relative::of(evidence.located, &mut self.relative);
                        Relative { max, linear: &self.relative }
                    }
                };
                // The posterior before the first contact, and a location's
                // belief before its first, are uniform.
                match evidence.after_uniform {
                    Some(settled) if self.contacts == 1 => self.posterior.start_from(settled),
                    _ => self.posterior.update_relative(evidence.located, relative),
                }
                if self.posterior_only {
                    self.count_map_change(previous_map);
                    return;
                }
                let belief = &mut self.located[location];
                match evidence.after_uniform {
                    Some(settled) if self.visits[location] == 1 => belief.start_from(settled),
                    _ => belief.update(evidence.located, relative),
                }
                self.location_beliefs[location * n..(location + 1) * n]
                    .copy_from_slice(belief.probabilities());
                if let Some(table) = joint_table {
                    update_linear(&mut self.joint, table.iter().copied());
                }
            }
            Perception::WhatWhere { offsets } => {
                let table = evidence
                    .everywhere_without_wrist
                    .expect("what-where perception needs each contact scored at every location");
                let k = offsets.len();
                // The hypotheses before an episode's first contact, and a
                // location's state before its first, are uniform.
                let start =
                    evidence.what_where_start.filter(|s| s.len() == n * (k + 1)).map(|s| s.split_at(n * k));
                let here = location * n * k..(location + 1) * n * k;
                if let Some((state, sums)) = start.filter(|_| self.contacts == 1) {
                    self.hypotheses.copy_from_slice(state);
                    self.class_weights.copy_from_slice(sums);
                    self.posterior.set_from_weights(&self.class_weights);
                    if self.posterior_only {
                        self.count_map_change(previous_map);
                        return;
                    }
                    self.location_state[here].copy_from_slice(state);
                    self.location_beliefs[location * n..(location + 1) * n].copy_from_slice(sums);
                    if let Some(table) = joint_table {
                        update_linear(&mut self.joint, table.iter().copied());
                    }
                    self.count_map_change(previous_map);
                    // The first contact: every choice read afresh.
                    self.read_errors(location, true);
                    return;
                }
                // A location's first contact, but not the episode's: its state
                // is taken, the hypotheses updated alone (unless a joint
                // posterior is updated beside them, as fast as both).
                let first_here = self.visits[location] == 1 && joint_table.is_none();
                if self.posterior_only || start.is_some() && first_here {
                    what_where_posterior_step(
                        &mut self.hypotheses,
                        (table, l),
                        &self.shifted[location * k..(location + 1) * k],
                        &mut self.class_weights,
                    );
                    self.posterior.set_from_weights(&self.class_weights);
                    if self.posterior_only {
                        self.count_map_change(previous_map);
                        return;
                    }
                    if let Some((state, sums)) = start {
                        self.location_state[here].copy_from_slice(state);
                        self.location_beliefs[location * n..(location + 1) * n].copy_from_slice(sums);
                    }
                    let map = self.count_map_change(previous_map);
                    self.read_errors(location, map != previous_map);
                    return;
                }
                // Hypothesis (class, i) scores the histograms of (s − k_i) mod L.
                what_where_step(
                    (&mut self.hypotheses, &mut self.location_state[here]),
                    (table, l),
                    &self.shifted[location * k..(location + 1) * k],
                    (&mut self.class_weights, &mut self.location_beliefs[location * n..(location + 1) * n]),
                    joint_table.map(|table| (&mut self.joint[..], table)),
                );
                self.posterior.set_from_weights(&self.class_weights);
            }
        }
        let map = self.count_map_change(previous_map);
        self.read_errors(location, map != previous_map || self.contacts == 1);
    }

    /// Counts a change of the MAP class from `previous_map` after a second
    /// or later contact; returns the MAP class.
    fn count_map_change(&mut self, previous_map: usize) -> usize {
        let map = self.posterior.map_class();
        if self.contacts > 1 && map != previous_map {
            self.map_changes += 1;
        }
        map
    }

    /// e_t (Eq. 9) and I_t = e_{t−1} · e_t (Eq. 8) after a contact at
    /// `location`. Under the per-location readings only the touched
    /// location's belief changed, and the located reading reads the others
    /// again only when the MAP class changed, and then only those touched
    /// before: an untouched location's belief is still uniform, so its
    /// e = e_0 whatever the MAP class, and I = e_0². The other choices keep
    /// e_t = e_{t−1}, so I_t = e_t², and are left as they are. The values
    /// are those of reading every choice again, bit for bit.
    fn read_errors(&mut self, location: usize, map_changed: bool) {
        let (n, l) = (self.classes, self.locations);
        let beta = self.threshold;
        let map = self.posterior.map_class();
        match self.options.reading {
            Reading::Located if map_changed => {
                self.changed.clear();
                for &s in &self.touched {
                    let (before, now) = (self.error[s], self.location_beliefs[s * n + map] - beta);
                    self.previous_error[s] = before;
                    self.error[s] = now;
                    self.interestingness[s] = before * now;
                    if before.to_bits() != now.to_bits() {
                        self.changed.push(s);
                    }
                }
            }
            Reading::Located | Reading::LocationMax => {
                for &s in &self.changed {
                    let e = self.error[s];
                    self.previous_error[s] = e;
                    self.interestingness[s] = e * e;
                }
                let belief = &self.location_beliefs[location * n..(location + 1) * n];
                let e = match self.options.reading {
                    Reading::LocationMax => belief.iter().copied().fold(f64::NEG_INFINITY, f64::max) - beta,
                    _ => belief[map] - beta,
                };
                self.previous_error[location] = self.error[location];
                self.error[location] = e;
                self.interestingness[location] = self.previous_error[location] * e;
                self.changed.clear();
                self.changed.push(location);
            }
            Reading::JointMarginal | Reading::JointPair => {
                // Every step reads every choice again: nothing to track.
                std::mem::swap(&mut self.previous_error, &mut self.error);
                if self.options.reading == Reading::JointMarginal {
                    // Σ_c P(c, s) in class order, a class's row at a time.
                    sum_rows(&mut self.per_location, &self.joint, l);
                    for (e, m) in self.error.iter_mut().zip(&self.per_location) {
                        *e = m - beta;
                    }
                } else {
                    for (e, j) in self.error.iter_mut().zip(&self.joint) {
                        *e = j - beta;
                    }
                }
                for (i, (prev, now)) in
                    self.interestingness.iter_mut().zip(self.previous_error.iter().zip(&self.error))
                {
                    *i = prev * now;
                }
                if self.options.reading == Reading::JointPair {
                    sum_rows(&mut self.per_location, &self.interestingness, l);
                    for (v, sum) in self.location_interestingness.iter_mut().zip(&self.per_location) {
                        *v = sum / n as f64;
                    }
                }
            }
        }
    }

    /// The options the episode runs under.
    pub fn options(&self) -> &ExplorationOptions {
        &self.options
    }

    /// The belief threshold β.
    pub fn threshold(&self) -> f64 {
        self.threshold
    }

    /// Contacts observed so far.
    pub fn contacts(&self) -> usize {
        self.contacts
    }

    /// Number of locations.
    pub fn locations(&self) -> usize {
        self.locations
    }

    /// Number of classes.
    pub fn classes(&self) -> usize {
        self.classes
    }

    /// The class posterior P(n | z_1..t) the decision is made on.
    pub fn posterior(&self) -> &Posterior {
        &self.posterior
    }

    /// What-where: the most probable yaw offset (location steps) of `class`.
    pub fn yaw_offset(&self, class: usize) -> Option<i64> {
        let Perception::WhatWhere { offsets } = &self.options.perception else { return None };
        let k = offsets.len();
        let n = self.classes;
        let of_class = |i: usize| self.hypotheses[i * n + class];
        let mut best = 0;
        for i in 0..k {
            if of_class(i) > of_class(best) {
                best = i;
            }
        }
        Some(offsets[best])
    }

    /// `B_t[location][·]` as probabilities.
    pub fn location_belief(&self, location: usize) -> &[f64] {
        &self.location_beliefs[location * self.classes..(location + 1) * self.classes]
    }

    /// e_t for every choice (a location, or a (class, location) pair under
    /// joint-pair, flattened `[n][s′]`).
    pub fn prediction_error(&self) -> &[f64] {
        &self.error
    }

    /// I_t for every choice, as [`Exploration::prediction_error`].
    pub fn interestingness(&self) -> &[f64] {
        &self.interestingness
    }

    /// Under the per-location readings, the locations touched since the
    /// reset and I_0 = e_0²: every other location's I_t, bit for bit (its
    /// belief is still uniform), so a choice among them needs only these.
    /// `None` under the joint readings, which read every choice again.
    pub fn untouched_interestingness(&self) -> Option<(&[usize], f64)> {
        if self.options.reading.is_joint() {
            return None;
        }
        let (_, e0) = first_error(self.options.reading, self.classes, self.locations, self.threshold);
        Some((&self.touched, e0 * e0))
    }

    /// I_t per location, for maps: the choices' values, averaged over classes
    /// under joint-pair.
    pub fn location_interestingness(&self) -> &[f64] {
        if self.options.reading == Reading::JointPair {
            &self.location_interestingness
        } else {
            &self.interestingness
        }
    }

    /// The location a choice index stands for.
    pub fn location_of_choice(&self, choice: usize) -> usize {
        choice % self.locations
    }

    /// Contacts made at each location.
    pub fn visits(&self) -> &[u32] {
        &self.visits
    }

    /// Locations touched at least once (each joins the touched list at its
    /// first contact).
    pub fn distinct_locations(&self) -> usize {
        self.touched.len()
    }

    /// How often the MAP class changed between consecutive contacts.
    pub fn map_changes(&self) -> u32 {
        self.map_changes
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ln(p: &[f64]) -> Vec<f64> {
        p.iter().map(|x: &f64| x.ln()).collect()
    }

    #[test]
    fn what_where_step_gives_the_bits_of_the_plain_sums_and_update_linear() {
        // 1 to 19 classes (column blocks of 8 and every remainder), 30 offsets.
        let mut state = 0x2545_f491_4f6c_dd1du64;
        let mut next = || {
            state = state.wrapping_mul(6_364_136_223_846_793_005).wrapping_add(1_442_695_040_888_963_407);
            (state >> 11) as f64 / (1u64 << 53) as f64 + 1e-3
        };
        let (l, k) = (30, 30);
        let shifted: Vec<u32> = (0..k).map(|i| ((17 + l - i) % l) as u32).collect();
        for n in 1..20 {
            let table: Vec<f64> = (0..n * l).map(|_| next()).collect();
            let a: Vec<f64> = (0..n * k).map(|_| next()).collect();
            let b: Vec<f64> = (0..n * k).map(|_| next()).collect();
            // As written, hypothesis (c, i) at [i · n + c]: multiply,
            // normalise in class-then-offset order, then each class's sum.
            let plain = |w: &[f64]| {
                let mut w: Vec<f64> = w
                    .iter()
                    .enumerate()
                    .map(|(j, x)| x * table[(j % n) * l + shifted[j / n] as usize])
                    .collect();
                let mut sum = 0.0;
                for c in 0..n {
                    for i in 0..k {
                        sum += w[i * n + c];
                    }
                }
                let scale = 1.0 / sum;
                w.iter_mut().for_each(|x| *x *= scale);
                let sums: Vec<f64> = (0..n).map(|c| (0..k).map(|i| w[i * n + c]).sum::<f64>()).collect();
                (w, sums)
            };
            let ((a_plain, a_sums_plain), (b_plain, b_sums_plain)) = (plain(&a), plain(&b));
            // The joint posterior alongside (fused when the offsets are all
            // L locations), or not at all.
            let joint: Vec<f64> = (0..n * l).map(|_| next()).collect();
            let joint_likelihood: Vec<f64> = (0..n * l).map(|_| next()).collect();
            let mut joint_plain = joint.clone();
            update_linear(&mut joint_plain, joint_likelihood.iter().copied());
            let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
            for with_joint in [false, true] {
                let (mut a, mut b, mut joint) = (a.clone(), b.clone(), joint.clone());
                let (mut a_sums, mut b_sums) = (vec![0.0; n], vec![0.0; n]);
                what_where_step(
                    (&mut a, &mut b),
                    (&table, l),
                    &shifted,
                    (&mut a_sums, &mut b_sums),
                    with_joint.then_some((&mut joint[..], &joint_likelihood[..])),
                );
                assert_eq!(bits(&a), bits(&a_plain), "{n} classes");
                assert_eq!(bits(&b), bits(&b_plain), "{n} classes");
                assert_eq!(bits(&a_sums), bits(&a_sums_plain), "{n} classes");
                assert_eq!(bits(&b_sums), bits(&b_sums_plain), "{n} classes");
                if with_joint {
                    assert_eq!(bits(&joint), bits(&joint_plain), "{n} classes");
                }
            }
        }
    }

    #[test]
    fn before_any_contact_everything_is_uniform() {
        let e = Exploration::new(4, 3, 0.8);
        assert_eq!(e.prediction_error(), &[0.25 - 0.8; 3]);
        for i in e.interestingness() {
            assert!((i - 0.55 * 0.55).abs() < 1e-15);
        }
        assert_eq!(e.location_belief(2), &[0.25; 4]);
    }

    #[test]
    fn beliefs_are_per_location_and_errors_follow_eq_9() {
        // Two classes, β = 0.5. A contact at location 1 with likelihoods 0.2, 0.6.
        let mut e = Exploration::new(2, 3, 0.5);
        e.observe(1, &ln(&[0.2, 0.6]));
        // Global posterior and B[1]: 0.25, 0.75; MAP ĉ = 1.
        assert!((e.location_belief(1)[1] - 0.75).abs() < 1e-12);
        assert_eq!(e.location_belief(0), &[0.5, 0.5]);
        let err = e.prediction_error();
        assert!((err[1] - 0.25).abs() < 1e-12);
        assert!(err[0].abs() < 1e-12 && err[2].abs() < 1e-12);
        // I_1(s) = e_0(s) · e_1(s), e_0 = 1/2 − 1/2 = 0.
        assert!(e.interestingness().iter().all(|i| i.abs() < 1e-12));

        // A second contact at location 0 favouring class 0 (0.9, 0.1):
        // global ∝ 0.25·0.9, 0.75·0.1 = 0.225, 0.075 → ĉ = 0.
        e.observe(0, &ln(&[0.9, 0.1]));
        assert_eq!(e.posterior().map_class(), 0);
        let err = e.prediction_error().to_vec();
        assert!((err[0] - (0.9 - 0.5)).abs() < 1e-12);
        assert!((err[1] - (0.25 - 0.5)).abs() < 1e-12);
        assert!(err[2].abs() < 1e-12);
        // I_2 = e_1 · e_2: location 1: 0.25 · (−0.25); location 0: 0 · 0.4.
        let i = e.interestingness();
        assert!((i[1] + 0.0625).abs() < 1e-12);
        assert!(i[0].abs() < 1e-12 && i[2].abs() < 1e-12);
    }

    #[test]
    fn interestingness_changes_sign_when_a_belief_crosses_the_threshold() {
        // Three classes, β = 0.6. Location 0 belief in class 0 goes 1/3 → 0.8.
        let mut e = Exploration::new(3, 2, 0.6);
        e.observe(0, &ln(&[0.8, 0.1, 0.1]));
        let e1 = 0.8 - 0.6;
        let e0 = 1.0 / 3.0 - 0.6;
        assert!((e.interestingness()[0] - e0 * e1).abs() < 1e-12);
        assert!(e.interestingness()[0] < 0.0, "crossing β makes I negative");
        // An unexplored location keeps (1/N − β)² > 0.
        assert!((e.interestingness()[1] - e0 * e0).abs() < 1e-12);
        // Touching 0 again in the same direction: both errors above β, I > 0.
        e.observe(0, &ln(&[0.8, 0.1, 0.1]));
        assert!(e.interestingness()[0] > 0.0);
    }
}
