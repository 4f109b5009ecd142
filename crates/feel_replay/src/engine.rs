use feel_policy::{EpisodeRng, Exploration, Policy};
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
}

/// What the recorded rig can return: `[class][location]` → test contacts.
#[derive(Debug, Clone)]
pub struct TestSet {
    classes: usize,
    locations: usize,
    contacts: Vec<Vec<Vec<TestContact>>>,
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
        Ok(TestSet { classes, locations, contacts })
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
#[derive(Debug, Clone, PartialEq)]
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
    /// Steps, if kept.
    pub steps: Option<Vec<Step>>,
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

/// Everything a replay produced, ordered by (policy, β, repetition).
#[derive(Debug, Clone, PartialEq)]
pub struct ReplayResults {
    /// Episodes.
    pub episodes: Vec<EpisodeResult>,
    /// Interestingness per (policy, β), for policies that use it.
    pub interestingness: Vec<Interestingness>,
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
    let key = mix(mix(mix(mix(seed) ^ name_hash(policy)) ^ threshold.to_bits()) ^ u64::from(repetition));
    let mut bytes = [0u8; 32];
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
}

/// What touching a location produced: the contact's log-likelihood against
/// every class, and where it came from.
#[derive(Debug, Clone, Copy)]
pub struct Touched<'a> {
    /// log P(z | n) for each class n (Eq. 4).
    pub log_likelihood: &'a [f64],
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
}

/// The exploration loop, written once (SPEC §3–§5): draw the first location
/// uniformly, then touch → update the posterior → decide (max P > β, or the
/// cap) or let the policy choose the next location.
pub fn run_episode<T: Touch>(
    config: EpisodeConfig<'_>,
    rng: &mut EpisodeRng,
    source: &mut T,
    on_step: &mut dyn FnMut(&StepView<'_>),
) -> Result<EpisodeEnd, T::Error> {
    let EpisodeConfig { policy, threshold, cap, classes, locations } = config;
    let first_location = rng.random_range(0..locations);
    let mut exploration = Exploration::new(classes, locations, threshold);
    let mut location = first_location;
    loop {
        let touched = source.touch(location, rng)?;
        let contact = touched.source;
        exploration.observe(location, touched.log_likelihood);
        let done = match exploration.posterior().decision(threshold) {
            Some(decided) => Some((decided, false)),
            None if exploration.contacts() >= cap => Some((exploration.posterior().map_class(), true)),
            None => None,
        };
        let next_location = done.is_none().then(|| policy.choose(&exploration, rng));
        on_step(&StepView {
            step: exploration.contacts(),
            location,
            source: contact,
            exploration: &exploration,
            done,
            next_location,
        });
        match (done, next_location) {
            (Some((decided_class, capped)), _) => {
                return Ok(EpisodeEnd {
                    decided_class,
                    contacts: exploration.contacts(),
                    capped,
                    first_location,
                });
            }
            (None, Some(next)) => location = next,
            (None, None) => unreachable!("a step is either done or has a next location"),
        }
    }
}

/// The recorded rig of the off-line mode: a touch at location s returns one
/// of the true object's recorded test contacts at s, drawn uniformly.
struct RecordedRig<'a> {
    test: &'a TestSet,
    truth: usize,
}

impl Touch for RecordedRig<'_> {
    type Error = std::convert::Infallible;

    fn touch(&mut self, location: usize, rng: &mut EpisodeRng) -> Result<Touched<'_>, Self::Error> {
        let candidates = &self.test.contacts[self.truth][location];
        let drawn = &candidates[rng.random_range(0..candidates.len())];
        Ok(Touched { log_likelihood: &drawn.log_likelihood, source: drawn.source })
    }
}

fn episode(
    policy: &dyn Policy,
    (policy_index, threshold_index, threshold): (usize, usize, f64),
    repetition: u32,
    test: &TestSet,
    options: &ReplayOptions,
    block: &mut Block,
) -> EpisodeResult {
    let mut rng = episode_rng(options.seed, policy.name(), threshold, repetition);
    let truth = rng.random_range(0..test.classes);
    let keep_steps = repetition < options.steps_below_repetition;
    let tracks_interest = policy.uses_interestingness();
    let mut steps = keep_steps.then(Vec::new);
    let mut rig = RecordedRig { test, truth };
    let mut on_step = |view: &StepView<'_>| {
        let interestingness = view.exploration.interestingness();
        if tracks_interest {
            for (sum, i) in block.sum[truth].iter_mut().zip(interestingness) {
                *sum += i;
            }
            block.steps[truth] += 1;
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
    };
    let end = match run_episode(config, &mut rng, &mut rig, &mut on_step) {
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
        steps,
    }
}

/// Runs every (policy, β, repetition) episode. `progress(done)` is called
/// with the number of episodes finished, from any thread.
pub fn replay(
    policies: &[&dyn Policy],
    test: &TestSet,
    options: &ReplayOptions,
    progress: &(dyn Fn(u64) + Sync),
) -> Result<ReplayResults, ReplayError> {
    if options.cap == 0 {
        return Err(ReplayError::Options("the contact cap must be at least 1".into()));
    }
    if let Some(bad) = options.thresholds.iter().find(|b| !(0.0..1.0).contains(*b)) {
        return Err(ReplayError::Options(format!("threshold {bad} is outside [0, 1)")));
    }
    let mut results = ReplayResults { episodes: Vec::new(), interestingness: Vec::new() };
    for (p, policy) in policies.iter().enumerate() {
        for (t, &threshold) in options.thresholds.iter().enumerate() {
            let blocks: Vec<Block> = (0..options.repeats.div_ceil(BLOCK))
                .into_par_iter()
                .map(|b| {
                    let mut block = Block {
                        episodes: Vec::new(),
                        sum: vec![vec![0.0; test.locations]; test.classes],
                        steps: vec![0; test.classes],
                    };
                    let end = ((b + 1) * BLOCK).min(options.repeats);
                    for repetition in b * BLOCK..end {
                        let result =
                            episode(*policy, (p, t, threshold), repetition, test, options, &mut block);
                        block.episodes.push(result);
                    }
                    progress(u64::from(end - b * BLOCK));
                    block
                })
                .collect();
            let mut total = Interestingness {
                policy: p,
                threshold: t,
                sum: vec![vec![0.0; test.locations]; test.classes],
                steps: vec![0; test.classes],
            };
            for block in blocks {
                for (total_row, row) in total.sum.iter_mut().zip(&block.sum) {
                    for (a, b) in total_row.iter_mut().zip(row) {
                        *a += b;
                    }
                }
                for (a, b) in total.steps.iter_mut().zip(&block.steps) {
                    *a += b;
                }
                results.episodes.extend(block.episodes);
            }
            if policy.uses_interestingness() {
                results.interestingness.push(total);
            }
        }
    }
    Ok(results)
}
