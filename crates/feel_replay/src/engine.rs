use feel_perception::{Belief, Relative, Settled};
use feel_policy::{EpisodeRng, Evidence, Exploration, ExplorationOptions, Policy};
use rand::{RngExt, SeedableRng};
use rayon::prelude::*;
use thiserror::Error;

/// Where a test contact came from: the recording (index into the run's list
/// of inputs) and the contact index within it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ContactRef {
    /// Index of the recording.
    pub recording: u32,
    /// Contact index in that recording.
    pub contact: u32,
}

/// A recorded test contact with its log-likelihood against every class.
#[derive(Debug, Clone, PartialEq)]
pub struct TestContact {
    /// Where it came from.
    pub source: ContactRef,
    /// log P(z | n) for each class n (Eq. 4).
    pub log_likelihood: Vec<f64>,
    /// P(z | n, s′) against every location relative to its maximum,
    /// `[n][s′]`, every channel (the joint readings with the wrist), if
    /// computed.
    pub everywhere: Option<Vec<f64>>,
    /// As `everywhere` with the wrist channel left out (what-where, the
    /// joint readings without the wrist), if computed.
    pub everywhere_without_wrist: Option<Vec<f64>>,
}

impl TestContact {
    /// A contact scored at its own location only.
    pub fn located(source: ContactRef, log_likelihood: Vec<f64>) -> TestContact {
        TestContact { source, log_likelihood, everywhere: None, everywhere_without_wrist: None }
    }

    /// The evidence it carries.
    pub fn evidence(&self) -> Evidence<'_> {
        Evidence {
            located: &self.log_likelihood,
            relative: None,
            after_uniform: None,
            everywhere: self.everywhere.as_deref(),
            everywhere_without_wrist: self.everywhere_without_wrist.as_deref(),
            what_where_start: None,
        }
    }
}

/// How off-line replay draws a test contact at a location (METHOD.md §5).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Draws {
    /// Uniformly among the true object's test contacts there, each time.
    #[default]
    WithReplacement,
    /// A per-episode random permutation of them, recycled when exhausted.
    WithoutReplacement,
}

impl Draws {
    /// The name on the command line and in results.
    pub fn name(self) -> &'static str {
        match self {
            Draws::WithReplacement => "with-replacement",
            Draws::WithoutReplacement => "without-replacement",
        }
    }
}

/// What the recorded rig can return: `[class][location]` → test contacts.
#[derive(Debug, Clone)]
pub struct TestSet {
    classes: usize,
    locations: usize,
    contacts: Vec<Vec<Vec<TestContact>>>,
    /// Per (class, location), `[n · L + s]`: where its contacts start in
    /// `drawn`, and how many there are.
    cells: Vec<(usize, usize)>,
    /// Every contact in (class, location, contact) order, with what a draw
    /// needs of it in reach of one lookup.
    drawn: Vec<Drawn>,
    /// Every contact's log-likelihoods, `classes` values each, from its
    /// [`Drawn::at`].
    located: Vec<f64>,
    /// Every contact's exp(ℓ − max ℓ), as `located` (computed once, here).
    linear: Vec<f64>,
    /// Every contact's belief after a uniform prior, as `located`
    /// ([`Belief::after_uniform`]; NaN where it has none).
    after_uniform: Vec<f64>,
}

/// A test contact as a draw reads it.
#[derive(Debug, Clone, Copy)]
struct Drawn {
    /// Its largest log-likelihood.
    max: f64,
    /// Where its values start in [`TestSet::located`] and [`TestSet::linear`].
    at: usize,
    /// Where it came from.
    source: ContactRef,
    /// The MAP class of its belief after a uniform prior, if it has one.
    after_uniform: Option<usize>,
}

/// What can make a replay impossible.
#[derive(Debug, Error, PartialEq)]
pub enum ReplayError {
    /// Some (class, location) has no test contact to draw.
    #[error(
        "no test contact of {class} at location {location}: every class needs test contacts at every location"
    )]
    MissingContacts {
        /// Class name.
        class: String,
        /// Location index.
        location: usize,
    },
    /// Options that cannot run.
    #[error("invalid replay options: {0}")]
    Options(String),
}

impl TestSet {
    /// From `[class][location]` lists; every list must be non-empty.
    pub fn new(class_names: &[String], contacts: Vec<Vec<Vec<TestContact>>>) -> Result<TestSet, ReplayError> {
        let classes = contacts.len();
        let locations = contacts.first().map_or(0, Vec::len);
        for (n, per_location) in contacts.iter().enumerate() {
            for (s, list) in per_location.iter().enumerate() {
                if list.is_empty() {
                    return Err(ReplayError::MissingContacts {
                        class: class_names.get(n).cloned().unwrap_or_else(|| n.to_string()),
                        location: s,
                    });
                }
            }
            if per_location.len() != locations {
                return Err(ReplayError::Options("classes have different numbers of locations".into()));
            }
        }
        let (mut cells, mut drawn) = (Vec::new(), Vec::new());
        let (mut located, mut linear, mut after_uniform) = (Vec::new(), Vec::new(), Vec::new());
        let mut scratch = Vec::new();
        for list in contacts.iter().flatten() {
            cells.push((drawn.len(), list.len()));
            for c in list {
                if c.log_likelihood.len() != classes {
                    return Err(ReplayError::Options(format!(
                        "contact {} of recording {} is scored against {} classes, not {classes}",
                        c.source.contact,
                        c.source.recording,
                        c.log_likelihood.len()
                    )));
                }
                let max = Relative::of(&c.log_likelihood, &mut scratch);
                let belief = Belief::after_uniform(&c.log_likelihood, Relative { max, linear: &scratch });
                match &belief {
                    Some(belief) => after_uniform.extend_from_slice(belief.probabilities()),
                    None => after_uniform.resize(after_uniform.len() + classes, f64::NAN),
                }
                let map = belief.as_ref().map(Belief::map_class);
                drawn.push(Drawn { max, at: linear.len(), source: c.source, after_uniform: map });
                located.extend_from_slice(&c.log_likelihood);
                linear.extend_from_slice(&scratch);
            }
        }
        Ok(TestSet { classes, locations, contacts, cells, drawn, located, linear, after_uniform })
    }

    /// Number of classes.
    pub fn classes(&self) -> usize {
        self.classes
    }

    /// Number of locations.
    pub fn locations(&self) -> usize {
        self.locations
    }
}

/// Options of a replay run.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct ReplayOptions {
    /// Belief thresholds β.
    pub thresholds: Vec<f64>,
    /// Repetitions per (policy, β).
    pub repeats: u32,
    /// Seed of every episode's stream.
    pub seed: u64,
    /// Maximum contacts per episode.
    pub cap: usize,
    /// Steps are kept for repetitions below this (all: `u32::MAX`).
    pub steps_below_repetition: u32,
    /// Reading and perception.
    pub exploration: ExplorationOptions,
    /// How test contacts are drawn.
    pub draws: Draws,
}

/// One step of an episode: where, which recorded contact, the posterior
/// after it, and the interestingness the policy saw (if it uses it).
#[derive(Debug, Clone, PartialEq)]
pub struct Step {
    /// Location touched.
    pub location: usize,
    /// The recorded contact used.
    pub source: ContactRef,
    /// P(n | z_1..t) after this contact.
    pub posterior: Vec<f64>,
    /// I_t(s) for every location after this contact, if the policy uses it.
    pub interestingness: Option<Vec<f64>>,
}

/// One episode's outcome.
#[derive(Debug, Clone, PartialEq)]
pub struct EpisodeResult {
    /// Index into the run's policies.
    pub policy: usize,
    /// Index into `thresholds`.
    pub threshold: usize,
    /// Repetition number.
    pub repetition: u32,
    /// True class.
    pub true_class: usize,
    /// Decided class.
    pub decided_class: usize,
    /// Contacts made (reaction time).
    pub contacts: usize,
    /// True if the cap stopped it.
    pub capped: bool,
    /// First location.
    pub first_location: usize,
    /// Diagnostics of the path it took.
    pub diagnostics: Diagnostics,
    /// Steps, if kept.
    pub steps: Option<Vec<Step>>,
}

/// What an episode's path looked like (METHOD.md §5).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Diagnostics {
    /// Locations touched at least once.
    pub distinct_locations: u32,
    /// How often the MAP class changed between consecutive contacts.
    pub map_changes: u32,
    /// What-where: the MAP yaw offset (location steps) of the decided class.
    pub yaw_offset: Option<i64>,
}

/// Interestingness summed per (class, location) over every step of every
/// episode, for one (policy, β).
#[derive(Debug, Clone, PartialEq)]
pub struct Interestingness {
    /// Index into the run's policies.
    pub policy: usize,
    /// Index into `thresholds`.
    pub threshold: usize,
    /// `[class][location]` sums of I_t(s).
    pub sum: Vec<Vec<f64>>,
    /// `[class]` steps counted.
    pub steps: Vec<u64>,
}

/// Contacts made per (class, location) over every episode of one
/// (policy, β): how often each location was touched.
#[derive(Debug, Clone, PartialEq)]
pub struct Visits {
    /// Index into the run's policies.
    pub policy: usize,
    /// Index into `thresholds`.
    pub threshold: usize,
    /// `[class][location]` contacts.
    pub contacts: Vec<Vec<u64>>,
}

/// Everything a replay produced, ordered by (policy, β, repetition).
#[derive(Debug, Clone, PartialEq)]
pub struct ReplayResults {
    /// Episodes.
    pub episodes: Vec<EpisodeResult>,
    /// Interestingness per (policy, β), for policies that use it.
    pub interestingness: Vec<Interestingness>,
    /// Contacts per location, for every (policy, β).
    pub visits: Vec<Visits>,
}

fn mix(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

fn name_hash(name: &str) -> u64 {
    // FNV-1a: stable across versions and platforms.
    name.bytes().fold(0xcbf2_9ce4_8422_2325, |h, b| (h ^ u64::from(b)).wrapping_mul(0x0100_0000_01b3))
}

/// The random stream of episode (seed, policy, β, repetition). Adding a
/// policy or a threshold changes no other episode's stream.
pub fn episode_rng(seed: u64, policy: &str, threshold: f64, repetition: u32) -> EpisodeRng {
    repetition_rng(cell_key(seed, policy, threshold), repetition)
}

/// What every episode of (seed, policy, β) mixes its repetition into
/// ([`episode_rng`]): the same for a whole cell, so made once for it.
fn cell_key(seed: u64, policy: &str, threshold: f64) -> u64 {
    mix(mix(mix(seed) ^ name_hash(policy)) ^ threshold.to_bits())
}

/// The stream of `repetition` in the cell of [`cell_key`] `cell`.
fn repetition_rng(cell: u64, repetition: u32) -> EpisodeRng {
    let key = mix(cell ^ u64::from(repetition));
    let mut bytes = [0u8; 16];
    let mut state = key;
    for chunk in bytes.chunks_exact_mut(8) {
        state = mix(state);
        chunk.copy_from_slice(&state.to_le_bytes());
    }
    EpisodeRng::from_seed(bytes)
}

/// Repetitions per parallel block: fixed, so results never depend on threads.
const BLOCK: u32 = 256;

struct Block {
    episodes: Vec<EpisodeResult>,
    sum: Vec<Vec<f64>>,
    steps: Vec<u64>,
    visits: Vec<Vec<u64>>,
    /// Reused by every episode of the block.
    exploration: Exploration,
    /// Reused draw orders (without replacement).
    orders: Vec<(Vec<u32>, usize)>,
}

/// What touching a location produced: the contact's log-likelihood against
/// every class, and where it came from.
#[derive(Debug, Clone, Copy)]
pub struct Touched<'a> {
    /// Its scores (Eq. 4).
    pub evidence: Evidence<'a>,
    /// The contact.
    pub source: ContactRef,
}

/// Anything that can be touched at a location: recorded test contacts
/// (off-line), a live rig (real-time), a recorded live session (verification).
pub trait Touch {
    /// Why touching failed.
    type Error;

    /// Touches `location`; may draw from the episode's stream.
    fn touch(&mut self, location: usize, rng: &mut EpisodeRng) -> Result<Touched<'_>, Self::Error>;
}

/// The state after one step, for whoever records episodes.
pub struct StepView<'a> {
    /// Contacts made so far, from 1.
    pub step: usize,
    /// Location touched.
    pub location: usize,
    /// The contact.
    pub source: ContactRef,
    /// Posterior, beliefs, interestingness after it.
    pub exploration: &'a Exploration,
    /// `Some((decided class, capped))` once the episode is over.
    pub done: Option<(usize, bool)>,
    /// Where the policy goes next, if not done.
    pub next_location: Option<usize>,
}

/// How an episode ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct EpisodeEnd {
    /// Decided class.
    pub decided_class: usize,
    /// Contacts made.
    pub contacts: usize,
    /// True if the cap stopped it.
    pub capped: bool,
    /// First location.
    pub first_location: usize,
    /// Its path.
    pub diagnostics: Diagnostics,
}

/// What defines an episode besides its random stream and what it touches.
#[derive(Clone, Copy)]
pub struct EpisodeConfig<'a> {
    /// The policy choosing locations.
    pub policy: &'a dyn Policy,
    /// Belief threshold β.
    pub threshold: f64,
    /// Most contacts.
    pub cap: usize,
    /// Number of classes.
    pub classes: usize,
    /// Number of locations.
    pub locations: usize,
    /// Reading and perception.
    pub exploration: &'a ExplorationOptions,
}

/// The exploration loop, written once (METHOD.md §3–§5): draw the first location
/// uniformly, then touch → update the posterior → decide (max P > β, or the
/// cap) or let the policy choose the next location.
pub fn run_episode<T: Touch>(
    config: EpisodeConfig<'_>,
    rng: &mut EpisodeRng,
    source: &mut T,
    on_step: &mut dyn FnMut(&StepView<'_>),
) -> Result<EpisodeEnd, T::Error> {
    let mut exploration = Exploration::with_options(
        config.exploration.clone(),
        config.classes,
        config.locations,
        config.threshold,
    );
    run_episode_in(&mut exploration, config, rng, source, on_step)
}

/// [`run_episode`] in a reused exploration state (reset first; made with
/// the same options as `config`): the same episode, without allocating.
pub fn run_episode_in<T: Touch>(
    exploration: &mut Exploration,
    config: EpisodeConfig<'_>,
    rng: &mut EpisodeRng,
    source: &mut T,
    on_step: &mut dyn FnMut(&StepView<'_>),
) -> Result<EpisodeEnd, T::Error> {
    let EpisodeConfig { policy, threshold, cap, classes, locations, exploration: _ } = config;
    let first_location = rng.random_range(0..locations);
    exploration.reset(classes, locations, threshold);
    let exploration = &mut *exploration;
    let mut location = first_location;
    loop {
        let touched = source.touch(location, rng)?;
        let contact = touched.source;
        exploration.observe_evidence(location, touched.evidence);
        let done = match exploration.posterior().decision(threshold) {
            Some(decided) => Some((decided, false)),
            None if exploration.contacts() >= cap => Some((exploration.posterior().map_class(), true)),
            None => None,
        };
        let next_location = done.is_none().then(|| policy.choose(exploration, rng));
        on_step(&StepView {
            step: exploration.contacts(),
            location,
            source: contact,
            exploration,
            done,
            next_location,
        });
        match (done, next_location) {
            (Some((decided_class, capped)), _) => {
                let diagnostics = Diagnostics {
                    distinct_locations: exploration.distinct_locations() as u32,
                    map_changes: exploration.map_changes(),
                    yaw_offset: exploration.yaw_offset(decided_class),
                };
                return Ok(EpisodeEnd {
                    decided_class,
                    contacts: exploration.contacts(),
                    capped,
                    first_location,
                    diagnostics,
                });
            }
            (None, Some(next)) => location = next,
            (None, None) => unreachable!("a step is either done or has a next location"),
        }
    }
}

/// The recorded rig of the off-line mode: a touch at location s returns one
/// of the true object's recorded test contacts at s, drawn uniformly.
struct RecordedRig<'a, 'b> {
    test: &'a TestSet,
    truth: usize,
    draws: Draws,
    /// True if the options read a contact's scores against every location.
    everywhere: bool,
    /// Without replacement: per location, the episode's permutation of its
    /// test contacts (empty until first touched) and the next position.
    orders: &'b mut Vec<(Vec<u32>, usize)>,
    /// What-where: every contact's [`Evidence::what_where_start`], in
    /// [`TestSet::drawn`]'s order.
    starts: &'a Starts,
}

/// Every test contact's [`Evidence::what_where_start`] under a replay's
/// perception, `stride` values each in [`TestSet::drawn`]'s order (none
/// under located perception): worked out once per replay, not once per
/// episode's first contact.
struct Starts {
    values: Vec<f64>,
    stride: usize,
}

impl Starts {
    fn of(test: &TestSet, perception: &feel_policy::Perception) -> Starts {
        let (mut values, mut one) = (Vec::new(), Vec::new());
        if let feel_policy::Perception::WhatWhere { .. } = perception {
            for per_location in &test.contacts {
                for (location, list) in per_location.iter().enumerate() {
                    for contact in list {
                        let Some(table) = contact.everywhere_without_wrist.as_deref() else {
                            return Starts { values: Vec::new(), stride: 0 };
                        };
                        perception.what_where_start(
                            (test.classes, test.locations),
                            location,
                            table,
                            &mut one,
                        );
                        values.extend_from_slice(&one);
                    }
                }
            }
        }
        Starts { values, stride: one.len() }
    }
}

impl Touch for RecordedRig<'_, '_> {
    type Error = std::convert::Infallible;

    // Inlined, as `episode` and `Exploration::observe_evidence` are: a call
    // hands its result or arguments over through memory in pieces that the
    // other side reads back whole, stalling every step.
    #[inline(always)]
    fn touch(&mut self, location: usize, rng: &mut EpisodeRng) -> Result<Touched<'_>, Self::Error> {
        let test = self.test;
        let (first, count) = test.cells[self.truth * test.locations + location];
        let index = match self.draws {
            Draws::WithReplacement => rng.random_range(0..count),
            Draws::WithoutReplacement => {
                let (order, next) = &mut self.orders[location];
                if order.is_empty() {
                    // Fisher–Yates, drawn from the episode's stream.
                    order.extend(0..count as u32);
                    for i in (1..order.len()).rev() {
                        order.swap(i, rng.random_range(0..=i));
                    }
                    *next = 0;
                }
                let index = order[*next % order.len()] as usize;
                *next += 1;
                index
            }
        };
        let drawn = test.drawn[first + index];
        let values = drawn.at..drawn.at + test.classes;
        let (everywhere, everywhere_without_wrist) = if self.everywhere {
            let contact = &test.contacts[self.truth][location][index];
            (contact.everywhere.as_deref(), contact.everywhere_without_wrist.as_deref())
        } else {
            (None, None)
        };
        let after_uniform = drawn
            .after_uniform
            .map(|map| Settled { probabilities: &test.after_uniform[values.clone()], map });
        let stride = self.starts.stride;
        let what_where_start =
            (stride > 0).then(|| &self.starts.values[(first + index) * stride..][..stride]);
        let evidence = Evidence {
            located: &test.located[values.clone()],
            relative: Some(Relative { max: drawn.max, linear: &test.linear[values] }),
            after_uniform,
            everywhere,
            everywhere_without_wrist,
            what_where_start,
        };
        Ok(Touched { evidence, source: drawn.source })
    }
}

#[inline(always)]
fn episode(
    policy: &dyn Policy,
    (policy_index, threshold_index, threshold): (usize, usize, f64),
    (cell, repetition): (u64, u32),
    (test, starts): (&TestSet, &Starts),
    options: &ReplayOptions,
    block: &mut Block,
) -> EpisodeResult {
    let mut rng = repetition_rng(cell, repetition);
    let truth = rng.random_range(0..test.classes);
    let keep_steps = repetition < options.steps_below_repetition;
    let tracks_interest = policy.uses_interestingness();
    let mut steps = keep_steps.then(Vec::new);
    let Block { sum, steps: counted, visits, exploration, orders, .. } = block;
    // Nothing recorded reads the location beliefs of a policy that does not.
    exploration.set_posterior_only(!tracks_interest && !policy.reads_locations());
    if options.draws == Draws::WithoutReplacement {
        for (order, _) in orders.iter_mut() {
            order.clear();
        }
        orders.resize(test.locations, (Vec::new(), 0));
    }
    let everywhere =
        options.exploration.needs_everywhere() || options.exploration.needs_everywhere_without_wrist();
    let mut rig = RecordedRig { test, truth, draws: options.draws, everywhere, orders, starts };
    let (sum, counted, visits) = (&mut sum[truth], &mut counted[truth], &mut visits[truth]);
    let mut on_step = |view: &StepView<'_>| {
        let interestingness = view.exploration.location_interestingness();
        visits[view.location] += 1;
        if tracks_interest {
            for (sum, i) in sum.iter_mut().zip(interestingness) {
                *sum += i;
            }
            *counted += 1;
        }
        if let Some(steps) = steps.as_mut() {
            steps.push(Step {
                location: view.location,
                source: view.source,
                posterior: view.exploration.posterior().probabilities(),
                interestingness: tracks_interest.then(|| interestingness.to_vec()),
            });
        }
    };
    let config = EpisodeConfig {
        policy,
        threshold,
        cap: options.cap,
        classes: test.classes,
        locations: test.locations,
        exploration: &options.exploration,
    };
    let end = run_episode_in(exploration, config, &mut rng, &mut rig, &mut on_step);
    let end = match end {
        Ok(end) => end,
        Err(never) => match never {},
    };
    EpisodeResult {
        policy: policy_index,
        threshold: threshold_index,
        repetition,
        true_class: truth,
        decided_class: end.decided_class,
        contacts: end.contacts,
        capped: end.capped,
        first_location: end.first_location,
        diagnostics: end.diagnostics,
        steps,
    }
}

/// Blocks computed side by side before a [`replay_streamed`] sink is handed
/// them, one block at a time: fixed, so nothing it is handed depends on
/// the thread count.
const BATCH: usize = 64;

/// What a replay sums over its episodes, per (policy, β), in order.
#[derive(Debug, Clone, PartialEq)]
pub struct ReplayTotals {
    /// Interestingness per (policy, β), for policies that use it.
    pub interestingness: Vec<Interestingness>,
    /// Contacts per location, for every (policy, β).
    pub visits: Vec<Visits>,
}

/// Runs every (policy, β, repetition) episode. `progress(done)` is called
/// with the number of episodes finished, from any thread.
pub fn replay(
    policies: &[&dyn Policy],
    test: &TestSet,
    options: &ReplayOptions,
    progress: &(dyn Fn(u64) + Sync),
) -> Result<ReplayResults, ReplayError> {
    let mut episodes = Vec::new();
    let totals = replay_streamed(policies, test, options, progress, &mut |batch| {
        episodes.extend(batch);
        Ok::<(), std::convert::Infallible>(())
    })
    .map_err(|e| match e {
        Streamed::Replay(e) => e,
        Streamed::Sink(never) => match never {},
    })?;
    Ok(ReplayResults { episodes, interestingness: totals.interestingness, visits: totals.visits })
}

/// Why a streamed replay stopped: the replay itself, or its sink.
#[derive(Debug)]
pub enum Streamed<E> {
    /// Options that cannot run.
    Replay(ReplayError),
    /// The sink's error (a table that could not be written, say).
    Sink(E),
}

impl<E> From<ReplayError> for Streamed<E> {
    fn from(e: ReplayError) -> Self {
        Streamed::Replay(e)
    }
}

/// [`replay`] with the episodes handed to `sink` in order, a block of
/// repetitions at a time, as they are made: memory stays flat however many
/// repetitions run. The sink runs on a thread of its own while the next
/// batches of blocks are computed (at most a few ahead of it); its first
/// error stops the replay.
pub fn replay_streamed<E: Send>(
    policies: &[&dyn Policy],
    test: &TestSet,
    options: &ReplayOptions,
    progress: &(dyn Fn(u64) + Sync),
    sink: &mut (dyn FnMut(Vec<EpisodeResult>) -> Result<(), E> + Send),
) -> Result<ReplayTotals, Streamed<E>> {
    if options.cap == 0 {
        return Err(ReplayError::Options("the contact cap must be at least 1".into()).into());
    }
    if let Some(bad) = options.thresholds.iter().find(|b| !(0.0..1.0).contains(*b)) {
        return Err(ReplayError::Options(format!("threshold {bad} is outside [0, 1)")).into());
    }
    if options.exploration.needs_everywhere()
        && test.contacts.iter().flatten().flatten().any(|c| c.everywhere.is_none())
        || options.exploration.needs_everywhere_without_wrist()
            && test.contacts.iter().flatten().flatten().any(|c| c.everywhere_without_wrist.is_none())
    {
        return Err(ReplayError::Options(
            "the reading or perception needs every contact scored at every location".into(),
        )
        .into());
    }
    let mut totals = ReplayTotals { interestingness: Vec::new(), visits: Vec::new() };
    let blocks_per_cell = options.repeats.div_ceil(BLOCK);
    // Every block of every cell, in order: (policy, threshold, block). A cell
    // of no repetitions has one empty block, so that it has its totals. The
    // batches run on across cells: a cell's last blocks are computed beside
    // the next cell's first ones, not waited for.
    let blocks: Vec<(usize, usize, u32)> = (0..policies.len())
        .flat_map(|p| {
            (0..options.thresholds.len())
                .flat_map(move |t| (0..blocks_per_cell.max(1)).map(move |b| (p, t, b)))
        })
        .collect();
    let starts = Starts::of(test, &options.exploration.perception);
    let compute = |batch: &[(usize, usize, u32)]| -> Vec<((usize, usize), Block)> {
        batch
            .par_iter()
            .map(|&(p, t, b)| {
                let threshold = options.thresholds[t];
                let policy = policies[p];
                let mut block = Block {
                    episodes: Vec::new(),
                    sum: vec![vec![0.0; test.locations]; test.classes],
                    steps: vec![0; test.classes],
                    visits: vec![vec![0; test.locations]; test.classes],
                    exploration: Exploration::with_options(
                        options.exploration.clone(),
                        test.classes,
                        test.locations,
                        threshold,
                    ),
                    orders: Vec::new(),
                };
                let end = ((b + 1) * BLOCK).min(options.repeats);
                block.episodes.reserve((end - b * BLOCK) as usize);
                let cell = cell_key(options.seed, policy.name(), threshold);
                for repetition in b * BLOCK..end {
                    let result = episode(
                        policy,
                        (p, t, threshold),
                        (cell, repetition),
                        (test, &starts),
                        options,
                        &mut block,
                    );
                    block.episodes.push(result);
                }
                progress(u64::from(end - b * BLOCK));
                ((p, t), block)
            })
            .collect()
    };
    // The cell being summed: its totals, combined block by block in order.
    let mut cell: Option<(Interestingness, Visits)> = None;
    let finish_cell = |cell: &mut Option<(Interestingness, Visits)>, totals: &mut ReplayTotals| {
        if let Some((total, visits)) = cell.take() {
            if policies[total.policy].uses_interestingness() {
                totals.interestingness.push(total);
            }
            totals.visits.push(visits);
        }
    };
    let (classes, locations) = (test.classes, test.locations);
    let mut deliver = |(p, t): (usize, usize), block: Block| -> Result<(), E> {
        if cell.as_ref().is_some_and(|(c, _)| (c.policy, c.threshold) != (p, t)) {
            finish_cell(&mut cell, &mut totals);
        }
        let (total, visits) = cell.get_or_insert_with(|| {
            (
                Interestingness {
                    policy: p,
                    threshold: t,
                    sum: vec![vec![0.0; locations]; classes],
                    steps: vec![0; classes],
                },
                Visits { policy: p, threshold: t, contacts: vec![vec![0; locations]; classes] },
            )
        });
        for (total_row, row) in visits.contacts.iter_mut().zip(&block.visits) {
            for (a, b) in total_row.iter_mut().zip(row) {
                *a += b;
            }
        }
        for (total_row, row) in total.sum.iter_mut().zip(&block.sum) {
            for (a, b) in total_row.iter_mut().zip(row) {
                *a += b;
            }
        }
        for (a, b) in total.steps.iter_mut().zip(&block.steps) {
            *a += b;
        }
        // A block's episodes as they are: no batch is copied into one.
        sink(block.episodes)
    };
    // The sink runs on a thread of its own, taking the batches in order
    // while the next ones are computed: a row group being written (tens of
    // milliseconds) holds up no computing, and no more than SINK_LAG
    // batches wait for it. Its first error stops the computing.
    let delivered = std::thread::scope(|scope| {
        let (computed, ready) = std::sync::mpsc::sync_channel::<Vec<((usize, usize), Block)>>(SINK_LAG);
        let sink_side = scope.spawn(move || -> Result<(), E> {
            for (at, block) in ready.into_iter().flatten() {
                deliver(at, block)?;
            }
            Ok(())
        });
        for batch in blocks.chunks(BATCH) {
            if computed.send(compute(batch)).is_err() {
                break;
            }
        }
        drop(computed);
        sink_side.join().unwrap_or_else(|panic| std::panic::resume_unwind(panic))
    });
    delivered.map_err(Streamed::Sink)?;
    finish_cell(&mut cell, &mut totals);
    Ok(totals)
}

/// Computed batches a [`replay_streamed`] sink may fall behind by.
const SINK_LAG: usize = 2;
