//! The real-time experiment (paper §IV-B, METHOD.md §5): the exploration loop of
//! [`feel_replay::run_episode`] driving a live rig. Every contact is really
//! performed and recorded with the usual channels, and each step's decision
//! state is recorded on `/feel/decision`, so [`verify`] can re-derive every
//! decision from the recorded contacts, bit for bit.

use std::cell::{Cell, RefCell};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use feel_log::{Decision, Header, LogError, Recording, SessionWriter, Time, WriterOptions};
use feel_perception::LogModel;
use feel_policy::{EpisodeRng, ExplorationOptions, Policy};
use feel_record::{SessionLabel, session_meta};
use feel_replay::{
    ContactRef, EpisodeConfig, EpisodeEnd, Scoring, StepView, TestContact, Touch, Touched, episode_rng,
    run_episode, score_contact,
};
use feel_results::live::LiveMeta;
use feel_rig::{Protocol, Rig, RigError, perform_contact};
use thiserror::Error;

/// What can go wrong exploring or verifying.
#[derive(Debug, Error)]
pub enum ExploreError {
    /// Writing or reading the session failed.
    #[error(transparent)]
    Log(#[from] LogError),
    /// The rig failed; contacts completed before are in the file.
    #[error("rig: {0}")]
    Rig(#[from] RigError),
    /// The contact could not be scored.
    #[error("scoring contact {contact}: {reason}")]
    Score {
        /// Contact index.
        contact: u32,
        /// Why.
        reason: String,
    },
    /// The episode stopped part way (the rig or writing failed): the
    /// contacts completed before are in the file; with none, no file is left.
    #[error(
        "{path}: the episode stopped after {contacts} contact{}: {}; {}",
        if *contacts == 1 { "" } else { "s" },
        feel_log::error_chain(cause.as_ref()),
        if *contacts == 0 { "no file was left" } else { "the file keeps what was completed, with its decisions" }
    )]
    Stopped {
        /// The session.
        path: PathBuf,
        /// Contacts completed.
        contacts: usize,
        /// What stopped it (in the message too: a chain of causes holding
        /// the message's text is said once).
        #[source]
        cause: Box<ExploreError>,
    },
    /// The recorded session does not re-derive.
    #[error("{path}: {reason}")]
    Mismatch {
        /// The session.
        path: PathBuf,
        /// Where and how it differs.
        reason: String,
    },
}

/// One live episode's parameters.
#[derive(Clone)]
pub struct ExploreSpec<'a> {
    /// Ground truth and seed of the rig (the session number also keys the
    /// episode's random stream).
    pub label: SessionLabel,
    /// The policy.
    pub policy: &'a dyn Policy,
    /// Belief threshold.
    pub threshold: f64,
    /// Reading and perception.
    pub exploration: ExplorationOptions,
    /// Most contacts.
    pub cap: usize,
    /// The model's class names.
    pub classes: Vec<String>,
    /// BLAKE3 of the model file, recorded so verification can check it.
    pub model_blake3: String,
    /// The protocol the rig runs (the model's).
    pub protocol: Protocol,
    /// How the file is written (`/tf` rate, compression).
    pub writer: WriterOptions,
}

struct LiveRig<'a, 'w> {
    rig: &'a mut dyn Rig,
    writer: &'a RefCell<SessionWriter<std::io::BufWriter<std::fs::File>>>,
    protocol: Protocol,
    model: &'a LogModel,
    options: &'a ExplorationOptions,
    contacts: u32,
    scored: Option<TestContact>,
    /// Stamp of the last sample written; the step's decision carries it.
    last_stamp: &'a Cell<u64>,
    watch: &'a RefCell<&'w mut dyn feel_log::Watch>,
}

impl Touch for LiveRig<'_, '_> {
    type Error = ExploreError;

    fn touch(&mut self, location: usize, _rng: &mut EpisodeRng) -> Result<Touched<'_>, ExploreError> {
        let run = perform_contact(self.rig, &self.protocol, location)?;
        let index = self.contacts;
        self.writer.borrow_mut().write_contact(&run, index)?;
        self.watch.borrow_mut().contact(&run, index);
        self.contacts += 1;
        if let Some(last) = run.samples.last() {
            self.last_stamp.set(last.stamp_nanos);
        }
        let source = ContactRef { recording: 0, contact: index };
        let scored =
            score_contact(self.model, location, &run.matrix(), Scoring::for_options(self.options), source)
                .map_err(|e| ExploreError::Score { contact: index, reason: e.to_string() })?;
        let scored = self.scored.insert(scored);
        Ok(Touched { evidence: scored.evidence(), source })
    }
}

fn decision(
    spec_policy: &str,
    threshold: f64,
    classes: &[String],
    episode: u32,
    view: &StepView<'_>,
) -> Decision {
    let exploration = view.exploration;
    let options = exploration.options();
    let map = exploration.posterior().map_class();
    Decision {
        header: Header { stamp: Time::from_nanos(0), frame_id: String::new() },
        episode,
        step: view.step as u32,
        contact_index: view.source.contact,
        location_index: view.location as u8,
        policy: spec_policy.into(),
        threshold,
        classes: classes.to_vec(),
        posterior: view.exploration.posterior().probabilities(),
        interestingness: Vec::new(),
        done: view.done.is_some(),
        capped: view.done.is_some_and(|(_, capped)| capped),
        next_location: view.next_location.map_or(-1, |l| l as i16),
        decided_class: view.done.map_or(String::new(), |(c, _)| classes[c].clone()),
        reading: options.reading.name().into(),
        perception: options.perception.name().into(),
        yaw_offset: exploration.yaw_offset(map).map_or(0, |k| k as i16),
    }
}

/// Runs one live episode on `rig` and records it, with its decisions, to `out`.
pub fn explore(
    rig: &mut dyn Rig,
    spec: &ExploreSpec<'_>,
    model: &LogModel,
    out: &Path,
) -> Result<EpisodeEnd, ExploreError> {
    explore_watched(rig, spec, model, out, &mut feel_log::NoWatch)
}

/// [`explore`], telling `watch` each contact and decision once it is in the file.
pub fn explore_watched(
    rig: &mut dyn Rig,
    spec: &ExploreSpec<'_>,
    model: &LogModel,
    out: &Path,
    watch: &mut dyn feel_log::Watch,
) -> Result<EpisodeEnd, ExploreError> {
    let protocol = spec.protocol.clone();
    let mut meta = session_meta(rig, &spec.label, &protocol);
    meta.extra = LiveMeta {
        policy: spec.policy.name().to_owned(),
        threshold: spec.threshold,
        cap: spec.cap,
        model_blake3: spec.model_blake3.clone(),
        exploration: spec.exploration.clone(),
    }
    .to_extra();
    let mut session_writer = SessionWriter::create(out, &meta, spec.writer)?;
    session_writer.set_rig(rig);
    watch.session(&meta);
    let watch = RefCell::new(watch);
    let writer = RefCell::new(session_writer);
    let mut rng = episode_rng(spec.label.seed, spec.policy.name(), spec.threshold, spec.label.session);
    let config = EpisodeConfig {
        policy: spec.policy,
        threshold: spec.threshold,
        cap: spec.cap,
        classes: spec.classes.len(),
        locations: protocol.locations,
        exploration: &spec.exploration,
    };
    let last_stamp = Cell::new(0u64);
    let mut live = LiveRig {
        rig,
        writer: &writer,
        protocol: protocol.clone(),
        model,
        options: &spec.exploration,
        contacts: 0,
        scored: None,
        last_stamp: &last_stamp,
        watch: &watch,
    };
    let mut failure: Option<LogError> = None;
    let uses_interest = spec.policy.uses_interestingness();
    let mut on_step = |view: &StepView<'_>| {
        let mut d = decision(spec.policy.name(), spec.threshold, &spec.classes, LIVE_EPISODE, view);
        if uses_interest {
            d.interestingness = view.exploration.location_interestingness().to_vec();
        }
        // Stamped with the last sample of the step's contact.
        if failure.is_none() {
            match writer.borrow_mut().write_decision(last_stamp.get(), &d) {
                Ok(()) => watch.borrow_mut().decision(last_stamp.get(), &d),
                Err(e) => failure = Some(e),
            }
        }
    };
    let end = run_episode(config, &mut rng, &mut live, &mut on_step);
    let contacts = live.contacts as usize;
    let writer = writer.into_inner();
    let cause = match (end, failure) {
        (Ok(end), None) => {
            writer.finish()?;
            watch.borrow_mut().finished();
            return Ok(end);
        }
        (Ok(_), Some(e)) => ExploreError::from(e),
        (Err(e), _) => {
            // Keep what was recorded. If writing is what failed, the writer
            // cannot finish either: the first error is the one to say.
            match (writer.finish(), e) {
                (Err(finish), e) if !matches!(e, ExploreError::Log(_)) => finish.into(),
                (_, e) => e,
            }
        }
    };
    if contacts == 0 {
        // A file without a single contact holds nothing worth keeping.
        let _ = std::fs::remove_file(out);
    }
    Err(ExploreError::Stopped { path: out.to_path_buf(), contacts, cause: Box::new(cause) })
}

/// A live session is one episode; its decisions carry this episode index.
pub const LIVE_EPISODE: u32 = 0;

/// Names each field of `recorded` that differs from `derived`, with both
/// values (`derived` is what the recording's contacts re-derive).
fn differing_fields(recorded: &Decision, derived: &Decision) -> String {
    let mut out = Vec::new();
    let mut field = |name: &str, recorded: String, derived: String| {
        if recorded != derived {
            out.push(format!("{name} {recorded} (re-derives as {derived})"));
        }
    };
    field("episode", recorded.episode.to_string(), derived.episode.to_string());
    field("step", recorded.step.to_string(), derived.step.to_string());
    field("contact", recorded.contact_index.to_string(), derived.contact_index.to_string());
    field("location", recorded.location_index.to_string(), derived.location_index.to_string());
    field("policy", recorded.policy.clone(), derived.policy.clone());
    field("threshold", format!("{:?}", recorded.threshold), format!("{:?}", derived.threshold));
    field("classes", format!("{:?}", recorded.classes), format!("{:?}", derived.classes));
    field("done", recorded.done.to_string(), derived.done.to_string());
    field("capped", recorded.capped.to_string(), derived.capped.to_string());
    field("next location", recorded.next_location.to_string(), derived.next_location.to_string());
    field("decided class", format!("'{}'", recorded.decided_class), format!("'{}'", derived.decided_class));
    field("reading", recorded.reading.clone(), derived.reading.clone());
    field("perception", recorded.perception.clone(), derived.perception.clone());
    field("yaw offset", recorded.yaw_offset.to_string(), derived.yaw_offset.to_string());
    if out.is_empty() { "header differs".to_owned() } else { out.join(", ") }
}

/// A recorded live session's contacts, touched again in the order its
/// decisions say, each scored afresh.
struct Replayed<'a> {
    decisions: &'a [Decision],
    contacts: &'a BTreeMap<u32, &'a feel_log::ContactWindow>,
    model: &'a LogModel,
    options: &'a ExplorationOptions,
    step: usize,
    scored: Option<TestContact>,
    /// What the reader lost, if anything.
    lost: Option<&'a str>,
}
impl Touch for Replayed<'_> {
    type Error = String;
    fn touch(&mut self, location: usize, _rng: &mut EpisodeRng) -> Result<Touched<'_>, String> {
        let d = self.decisions.get(self.step).ok_or_else(|| match self.lost {
            Some(lost) => format!(
                "step {}: the policy went on to location {location}, but the recording's decisions stop \
                 here: {lost}",
                self.step + 1
            ),
            None => format!(
                "step {}: the policy went on to location {location}, but the recording ends",
                self.step + 1
            ),
        })?;
        if usize::from(d.location_index) != location {
            return Err(format!(
                "step {}: the policy chose location {location}, the recording touched {}",
                self.step + 1,
                d.location_index
            ));
        }
        let contact = self.contacts.get(&d.contact_index).ok_or_else(|| {
            format!("step {}: contact {} is not in the recording", self.step + 1, d.contact_index)
        })?;
        let source = ContactRef { recording: 0, contact: d.contact_index };
        let scored =
            score_contact(self.model, location, &contact.matrix, Scoring::for_options(self.options), source)
                .map_err(|e| e.to_string())?;
        self.step += 1;
        let scored = self.scored.insert(scored);
        Ok(Touched { evidence: scored.evidence(), source })
    }
}

/// Re-derives every decision of a recorded live session from its recorded
/// contacts and checks it matches what was recorded, bit for bit. Returns the
/// number of decisions checked.
pub fn verify(
    recording: &Recording,
    policy: &dyn Policy,
    model: &LogModel,
    classes: &[String],
    model_blake3: &str,
) -> Result<usize, ExploreError> {
    let path = recording.path.clone();
    let mismatch = |reason: String| ExploreError::Mismatch { path: path.clone(), reason };
    let live = LiveMeta::from_extra(&recording.meta.extra).map_err(|e| mismatch(e.to_string()))?;
    if live.model_blake3 != model_blake3 {
        return Err(mismatch(format!(
            "it was explored with the model of blake3 {}…, not this one ({}…)",
            feel_log::prefix(&live.model_blake3, 16),
            feel_log::prefix(model_blake3, 16)
        )));
    }
    if live.policy != policy.name() {
        return Err(mismatch(format!("it was explored with policy {}, not {}", live.policy, policy.name())));
    }
    let (threshold, cap, options) = (live.threshold, live.cap, live.exploration);
    if recording.decisions.is_empty() {
        return Err(mismatch("it holds no /feel/decision messages".into()));
    }
    let contacts: BTreeMap<u32, &feel_log::ContactWindow> =
        recording.contacts.iter().map(|c| (c.contact_index, c)).collect();

    let mut replayed = Replayed {
        decisions: &recording.decisions,
        contacts: &contacts,
        model,
        options: &options,
        step: 0,
        scored: None,
        lost: recording.problems.first().map(String::as_str),
    };
    let mut rng = episode_rng(recording.meta.seed, policy.name(), threshold, recording.meta.session);
    let config = EpisodeConfig {
        policy,
        threshold,
        cap,
        classes: classes.len(),
        locations: recording.meta.protocol.locations,
        exploration: &options,
    };
    let mut first_difference: Option<String> = None;
    let decisions = &recording.decisions;
    let uses_interest = policy.uses_interestingness();
    let mut on_step = |view: &StepView<'_>| {
        if first_difference.is_some() {
            return;
        }
        let Some(recorded) = decisions.get(view.step - 1) else { return };
        let mut derived = decision(policy.name(), threshold, classes, LIVE_EPISODE, view);
        if uses_interest {
            derived.interestingness = view.exploration.location_interestingness().to_vec();
        }
        derived.header = recorded.header.clone();
        if derived != *recorded {
            let field = if derived.posterior != recorded.posterior {
                format!("posterior {:?} re-derives as {:?}", recorded.posterior, derived.posterior)
            } else if derived.interestingness != recorded.interestingness {
                "interestingness differs".to_owned()
            } else {
                format!("the recorded decision's {}", differing_fields(recorded, &derived))
            };
            first_difference = Some(format!("step {}: {field}", view.step));
        }
    };
    let end = run_episode(config, &mut rng, &mut replayed, &mut on_step).map_err(mismatch)?;
    if let Some(difference) = first_difference {
        return Err(mismatch(difference));
    }
    if end.contacts != decisions.len() {
        return Err(mismatch(format!(
            "the episode re-derives as {} steps, the recording has {} decisions",
            end.contacts,
            decisions.len()
        )));
    }
    Ok(decisions.len())
}

#[cfg(test)]
mod tests {
    use super::*;
    use feel_perception::{Histograms, ModelOptions, TrainingContact};
    use feel_policy::policy_by_name;
    use feel_rig::OBJECT_NAMES;
    use feel_sim::{SimOptions, SimRig};

    /// A model trained in memory on one simulated session per object.
    fn model() -> (LogModel, Vec<String>) {
        let protocol = Protocol::default();
        let mut matrices = Vec::new();
        for (class, object) in OBJECT_NAMES.iter().enumerate() {
            let mut rig = SimRig::new(object, 1, 1, SimOptions::default()).unwrap();
            for location in 0..protocol.locations {
                let run = perform_contact(&mut rig, &protocol, location).unwrap();
                matrices.push((class, location, run.matrix()));
            }
        }
        let training: Vec<TrainingContact<'_>> = matrices
            .iter()
            .map(|(class, location, m)| TrainingContact { class: *class, location: *location, matrix: m })
            .collect();
        let h = Histograms::train(&ModelOptions::default(), 6, protocol.locations, &training).unwrap();
        (h.log_model().with_wrist(Some(4)), OBJECT_NAMES.iter().map(|s| (*s).to_owned()).collect())
    }

    #[test]
    fn verification_passes_untouched_and_names_the_step_that_differs() {
        let (model, classes) = model();
        let policy = policy_by_name("novelty", None).unwrap();
        let scratch = tempfile::Builder::new().prefix("feel-explore-").tempdir().unwrap();
        let path = scratch.path().join("explore.mcap");
        let mut rig = SimRig::new("box1", 200, 1, SimOptions::default()).unwrap();
        let spec = ExploreSpec {
            label: SessionLabel { object: "box1".into(), session: 200, seed: 1 },
            policy: policy.as_ref(),
            threshold: 0.99,
            exploration: ExplorationOptions::default(),
            cap: 100,
            classes: classes.clone(),
            model_blake3: "ab".repeat(32),
            protocol: Protocol::default(),
            writer: WriterOptions::default(),
        };
        struct Told(Vec<(u32, u32)>, usize);
        impl feel_log::Watch for Told {
            fn contact(&mut self, _run: &feel_rig::ContactRun, index: u32) {
                self.0.push((index, u32::MAX));
            }
            fn decision(&mut self, _stamp: u64, d: &feel_log::Decision) {
                self.0.push((d.contact_index, d.step));
            }
            fn finished(&mut self) {
                self.1 += 1;
            }
        }
        let mut told = Told(Vec::new(), 0);
        let end = explore_watched(&mut rig, &spec, &model, &path, &mut told).unwrap();
        let recording = Recording::open(&path).unwrap();
        assert_eq!(recording.decisions.len(), end.contacts);
        // Each contact, then its step's decision, as the file has them.
        let expected: Vec<(u32, u32)> = recording
            .decisions
            .iter()
            .flat_map(|d| [(d.contact_index, u32::MAX), (d.contact_index, d.step)])
            .collect();
        assert_eq!((told.0, told.1), (expected, 1));
        assert!(end.contacts >= 3, "needs a few steps to tamper with: {}", end.contacts);
        let hash = "ab".repeat(32);
        assert_eq!(verify(&recording, policy.as_ref(), &model, &classes, &hash).unwrap(), end.contacts);

        let mut tampered = recording.clone();
        tampered.decisions[1].posterior[0] += 1e-15;
        let err = verify(&tampered, policy.as_ref(), &model, &classes, &hash).unwrap_err().to_string();
        assert!(err.contains("step 2") && err.contains("posterior"), "{err}");

        let mut moved = recording.clone();
        moved.decisions[2].location_index = (moved.decisions[2].location_index + 1) % 30;
        let err = verify(&moved, policy.as_ref(), &model, &classes, &hash).unwrap_err().to_string();
        assert!(err.contains("step 2") || err.contains("step 3"), "{err}");

        let mut renumbered = recording.clone();
        renumbered.decisions[1].episode = 7;
        let err = verify(&renumbered, policy.as_ref(), &model, &classes, &hash).unwrap_err().to_string();
        assert!(err.contains("step 2") && err.contains("episode 7 (re-derives as 0)"), "{err}");

        let mut relabelled = recording.clone();
        relabelled.decisions[0].reading = "joint-pair".into();
        let err = verify(&relabelled, policy.as_ref(), &model, &classes, &hash).unwrap_err().to_string();
        assert!(err.contains("step 1") && err.contains("reading joint-pair"), "{err}");

        let passive = policy_by_name("passive", None).unwrap();
        let err = verify(&recording, passive.as_ref(), &model, &classes, &hash).unwrap_err().to_string();
        assert!(err.contains("policy novelty"), "{err}");
    }
}
