//! The recorder: drives a [`Rig`] through one session of the protocol (every
//! location in order, METHOD.md §1) and writes it with [`feel_log::SessionWriter`].
//!
//! Each contact is flushed to the file as soon as it is done, so a recorder
//! that is killed loses at most the contact in progress. A rig that fails
//! mid-session still leaves a finished file holding every completed contact.
//!
//! ```no_run
//! use feel_record::{RecordOptions, SessionLabel, record_session};
//! use feel_sim::{SimOptions, SimRig};
//! let mut rig = SimRig::new("box1", 7, 1, SimOptions::default()).unwrap();
//! let label = SessionLabel { object: "box1".into(), session: 7, seed: 1 };
//! let summary = record_session(&mut rig, &label, &RecordOptions::default(),
//!     "box1-07.mcap".as_ref(), &mut |_, _| {}).unwrap();
//! assert_eq!(summary.contacts, 30);
//! ```

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use feel_log::{LogError, SessionMeta, SessionWriter, WriterOptions};
use feel_rig::{Protocol, Rig, RigError, perform_contact};
use thiserror::Error;

/// How the recorder relates the rig clock to the wall clock.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Pacing {
    /// As fast as the rig produces samples (the simulator's virtual clock).
    Virtual,
    /// Samples are written no earlier than their stamp, scaled by `speed`
    /// (1.0: real time).
    Realtime {
        /// Rig seconds per wall second.
        speed: f64,
    },
}

/// Options of a recording.
#[derive(Debug, Clone, PartialEq)]
pub struct RecordOptions {
    /// Locations, samples per contact.
    pub protocol: Protocol,
    /// MCAP writer options.
    pub writer: WriterOptions,
    /// Clock pacing.
    pub pacing: Pacing,
    /// Added to every stamp, ns: where a virtual clock (the simulator's,
    /// which starts at 0, the Unix epoch) starts. Recorded in the metadata
    /// as `record.stamp_base_nanos` when it is not 0.
    pub stamp_base_nanos: u64,
}

impl Default for RecordOptions {
    fn default() -> Self {
        RecordOptions {
            protocol: Protocol::default(),
            writer: WriterOptions::default(),
            pacing: Pacing::Virtual,
            stamp_base_nanos: 0,
        }
    }
}

/// Ground truth and provenance of the session being recorded.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct SessionLabel {
    /// Object class name.
    pub object: String,
    /// Session number.
    pub session: u32,
    /// Seed of the rig's noise.
    pub seed: u64,
}

/// What a recording produced.
#[derive(Debug, Clone, PartialEq)]
pub struct RecordSummary {
    /// The file written.
    pub path: PathBuf,
    /// Contacts recorded.
    pub contacts: usize,
    /// Joint-state samples per channel.
    pub samples: usize,
    /// Rig time from first to last sample, ns.
    pub duration_nanos: u64,
}

/// What can go wrong while recording.
#[derive(Debug, Error)]
pub enum RecordError {
    /// Writing the file failed.
    #[error(transparent)]
    Log(#[from] LogError),
    /// The rig failed before the session started.
    #[error("rig: {0}")]
    Rig(#[from] RigError),
    /// The rig failed during a contact; completed contacts are in the file
    /// (and with none completed, no file is left).
    #[error(
        "{path}: contact {contact} (location {location}) failed: {cause}; {}",
        if *contact == 0 {
            "no contact was completed, so no file was left".to_owned()
        } else {
            format!("the file keeps the {contact} contacts completed before it")
        }
    )]
    ContactFailed {
        /// The file.
        path: PathBuf,
        /// Index of the failed contact.
        contact: usize,
        /// Its location.
        location: usize,
        /// The rig's error (in the message, not a separate cause, so it is said once).
        cause: RigError,
    },
    /// Writing a contact failed (a full disk, say); the contacts completed
    /// before it are in the file, which has no summary (`feel recover`
    /// makes a finished copy); with none completed, no file is left.
    #[error(
        "{path}: writing contact {contact} failed: {}; {}",
        feel_log::error_chain(cause),
        if *contact == 0 {
            "no contact was completed, so no file was left".to_owned()
        } else {
            format!(
                "the file keeps the {contact} contacts completed before it, without its index (feel recover makes a finished copy)"
            )
        }
    )]
    WriteFailed {
        /// The file.
        path: PathBuf,
        /// Index of the contact being written.
        contact: usize,
        /// The writer's error (in the message too: a chain of causes holding
        /// the message's text is said once).
        #[source]
        cause: LogError,
    },
}

pub use feel_log::FEEL_VERSION;

/// The `feel.session` metadata for a session on `rig`.
pub fn session_meta(rig: &dyn Rig, label: &SessionLabel, protocol: &Protocol) -> SessionMeta {
    let description = rig.description();
    SessionMeta {
        object: label.object.clone(),
        session: label.session,
        rig_kind: description.kind,
        rig_params: description.params,
        seed: label.seed,
        protocol: protocol.clone(),
        rate_hz: rig.rate_hz(),
        channels: feel_log::Channels::of_hand(&rig.hand()),
        hold_rows: feel_log::HoldRows::Every,
        feel_version: FEEL_VERSION.into(),
        extra: BTreeMap::new(),
    }
}

/// Records one session: every location of the protocol, in order, into `out`.
/// `progress(done, total)` is called after each contact is safely in the
/// file; `watch` is told the session, each contact and the end.
pub fn record_session(
    rig: &mut dyn Rig,
    label: &SessionLabel,
    options: &RecordOptions,
    out: &Path,
    progress: &mut dyn FnMut(usize, usize),
) -> Result<RecordSummary, RecordError> {
    record_session_watched(rig, label, options, out, progress, &mut feel_log::NoWatch)
}

/// [`record_session`], telling `watch` what is written as it is.
pub fn record_session_watched(
    rig: &mut dyn Rig,
    label: &SessionLabel,
    options: &RecordOptions,
    out: &Path,
    progress: &mut dyn FnMut(usize, usize),
    watch: &mut dyn feel_log::Watch,
) -> Result<RecordSummary, RecordError> {
    let mut meta = session_meta(rig, label, &options.protocol);
    if options.stamp_base_nanos != 0 {
        meta.extra.insert("record.stamp_base_nanos".into(), options.stamp_base_nanos.to_string());
    }
    let mut writer = SessionWriter::create(out, &meta, options.writer)?;
    writer.set_rig(rig);
    watch.session(&meta);
    let started = Instant::now();
    let pace = |stamp_nanos: u64| {
        if let Pacing::Realtime { speed } = options.pacing {
            let due = Duration::from_secs_f64(stamp_nanos as f64 / 1e9 / speed.max(1e-9));
            if let Some(wait) = due.checked_sub(started.elapsed()) {
                std::thread::sleep(wait);
            }
        }
    };
    let total = options.protocol.locations;
    let mut samples = 0;
    let (mut first, mut last) = (None, 0);
    for location in 0..total {
        let mut run = match perform_contact(rig, &options.protocol, location) {
            Ok(run) => run,
            Err(cause) => {
                // Keep what was recorded: close the file properly first. A
                // file without a single contact holds nothing worth keeping.
                writer.finish()?;
                if location == 0 {
                    std::fs::remove_file(out).map_err(|source| LogError::Io { path: out.into(), source })?;
                }
                return Err(RecordError::ContactFailed {
                    path: out.into(),
                    contact: location,
                    location,
                    cause,
                });
            }
        };
        for sample in &mut run.samples {
            sample.stamp_nanos =
                sample.stamp_nanos.checked_add(options.stamp_base_nanos).ok_or_else(|| {
                    RecordError::Rig(RigError::InvalidCommand(format!(
                        "stamp base {} ns overflows the clock",
                        options.stamp_base_nanos
                    )))
                })?;
        }
        let written = writer
            .write_contact_paced(&run, location as u32, &mut |stamp| pace(stamp - options.stamp_base_nanos));
        if let Err(cause) = written {
            // Each completed contact was flushed to the file before this one
            // began; the writer cannot finish after a failed write.
            drop(writer);
            if location == 0 {
                let _ = std::fs::remove_file(out);
            }
            return Err(RecordError::WriteFailed { path: out.into(), contact: location, cause });
        }
        watch.contact(&run, location as u32);
        samples += run.samples.len();
        first = first.or(run.samples.first().map(|s| s.stamp_nanos));
        last = run.samples.last().map_or(last, |s| s.stamp_nanos);
        progress(location + 1, total);
    }
    writer.finish()?;
    watch.finished();
    Ok(RecordSummary {
        path: out.into(),
        contacts: total,
        samples,
        duration_nanos: last - first.unwrap_or(last),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use feel_log::Recording;
    use feel_sim::{SimOptions, SimRig};

    /// A file in this test's own new folder, removed when the test's thread
    /// ends.
    fn temp(name: &str) -> PathBuf {
        std::thread_local! {
            static DIR: tempfile::TempDir =
                tempfile::Builder::new().prefix("feel-record-tests-").tempdir().unwrap();
        }
        DIR.with(|dir| dir.path().join(name))
    }

    /// Counts what a watch is told.
    #[derive(Default)]
    struct Counted {
        sessions: Vec<String>,
        contacts: Vec<(u32, usize, usize)>,
        finished: usize,
    }

    impl feel_log::Watch for Counted {
        fn session(&mut self, meta: &feel_log::SessionMeta) {
            self.sessions.push(meta.object.clone());
        }
        fn contact(&mut self, run: &feel_rig::ContactRun, index: u32) {
            self.contacts.push((index, run.location, run.samples.len()));
        }
        fn finished(&mut self) {
            self.finished += 1;
        }
    }

    #[test]
    fn a_watch_is_told_each_contact_as_written() {
        let path = temp("watched.mcap");
        let mut rig = SimRig::new("box1", 2, 1, SimOptions::default()).unwrap();
        let label = SessionLabel { object: "box1".into(), session: 2, seed: 1 };
        let mut watch = Counted::default();
        let summary = record_session_watched(
            &mut rig,
            &label,
            &RecordOptions::default(),
            &path,
            &mut |_, _| {},
            &mut watch,
        )
        .unwrap();
        assert_eq!(watch.sessions, ["box1"]);
        assert_eq!(watch.finished, 1);
        assert_eq!(watch.contacts.len(), 30);
        assert!(watch.contacts.iter().enumerate().all(|(i, c)| c.0 as usize == i && c.1 == i));
        // The watch saw every sample the file holds.
        assert_eq!(watch.contacts.iter().map(|c| c.2).sum::<usize>(), summary.samples);
        // And watching changed nothing written.
        let plain = temp("unwatched.mcap");
        let mut rig = SimRig::new("box1", 2, 1, SimOptions::default()).unwrap();
        record_session(&mut rig, &label, &RecordOptions::default(), &plain, &mut |_, _| {}).unwrap();
        assert_eq!(std::fs::read(&path).unwrap(), std::fs::read(&plain).unwrap());
    }

    #[test]
    fn records_a_session_that_reads_back() {
        let path = temp("ball2.mcap");
        let mut rig = SimRig::new("ball2", 3, 9, SimOptions::default()).unwrap();
        let label = SessionLabel { object: "ball2".into(), session: 3, seed: 9 };
        let mut calls = Vec::new();
        let summary = record_session(&mut rig, &label, &RecordOptions::default(), &path, &mut |d, t| {
            calls.push((d, t))
        })
        .unwrap();
        assert_eq!(summary.contacts, 30);
        assert_eq!(calls.len(), 30);
        assert_eq!(calls.last(), Some(&(30, 30)));
        let recording = Recording::open(&path).unwrap();
        assert!(recording.finished);
        assert!(recording.problems.is_empty(), "{:?}", recording.problems);
        assert_eq!(recording.meta.object, "ball2");
        assert_eq!(recording.meta.session, 3);
        assert_eq!(recording.meta.rig_kind, "sim");
        assert_eq!(recording.contacts.len(), 30);
        assert_eq!(recording.hand.len(), summary.samples);
        assert_eq!(recording.table.len(), summary.samples);
        for (i, contact) in recording.contacts.iter().enumerate() {
            assert_eq!(contact.location, i);
            assert_eq!(contact.matrix.samples(), 50);
            // Wrist yaw column is the table's reading near the commanded yaw.
            let yaw = contact.matrix.row(0)[4];
            assert!((yaw - contact.wrist_yaw_rad).abs() < 0.01, "contact {i}: {yaw}");
        }
    }

    struct FailingRig {
        inner: SimRig,
        approaches: usize,
    }

    impl Rig for FailingRig {
        fn description(&self) -> feel_rig::RigDescription {
            self.inner.description()
        }
        fn rate_hz(&self) -> u32 {
            self.inner.rate_hz()
        }
        fn approach(&mut self, yaw_rad: f64) -> Result<Vec<feel_rig::RigSample>, RigError> {
            self.approaches += 1;
            if self.approaches == 5 {
                return Err(RigError::Fault("table encoder lost".into()));
            }
            self.inner.approach(yaw_rad)
        }
        fn close_fingers(
            &mut self,
        ) -> Result<(Vec<feel_rig::RigSample>, Vec<feel_rig::FingerStop>), RigError> {
            self.inner.close_fingers()
        }
        fn hold(&mut self, samples: usize) -> Result<Vec<feel_rig::RigSample>, RigError> {
            self.inner.hold(samples)
        }
        fn release(&mut self) -> Result<Vec<feel_rig::RigSample>, RigError> {
            self.inner.release()
        }
    }

    #[test]
    fn a_failing_rig_keeps_the_completed_contacts() {
        let path = temp("failing.mcap");
        let mut rig =
            FailingRig { inner: SimRig::new("box2", 1, 1, SimOptions::default()).unwrap(), approaches: 0 };
        let label = SessionLabel { object: "box2".into(), session: 1, seed: 1 };
        let err =
            record_session(&mut rig, &label, &RecordOptions::default(), &path, &mut |_, _| {}).unwrap_err();
        let message = err.to_string();
        assert!(message.contains("contact 4") && message.contains("table encoder lost"), "{message}");
        let recording = Recording::open(&path).unwrap();
        assert!(recording.finished);
        assert_eq!(recording.contacts.len(), 4);
    }
}
