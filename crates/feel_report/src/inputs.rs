//! Reading what a report is made from: off-line results folders (`run.json`
//! and its Parquet tables, written by `feel replay`) and live sessions (MCAP
//! files with `/feel/decision`, written by `feel explore`).

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use feel_model::{ModelError, expand_inputs};
use feel_results::live::{self, LiveKeys};
use feel_results::replay::{ResultsFolder, columns as col};
use feel_results::run::RUN_JSON;
use feel_results::study::StudyFolder;
use feel_tables::{ReadTable, Table};

use crate::error::ReportError;

/// One off-line results folder, as `feel replay` writes it.
pub type OfflineRun = ResultsFolder;

/// One decision step of a live episode.
#[derive(Debug, Clone)]
pub struct LiveStep {
    /// Location touched.
    pub location: u8,
    /// Posterior after the contact, one per class.
    pub posterior: Vec<f64>,
    /// Interestingness per location after the contact (empty if unused).
    pub interestingness: Vec<f64>,
}

/// One episode of a live session.
#[derive(Debug, Clone)]
pub struct LiveEpisode {
    /// The session file.
    pub path: PathBuf,
    /// BLAKE3 of the session file.
    pub file_blake3: String,
    /// Ground truth: the object on the rig.
    pub object: String,
    /// Session number.
    pub session: u32,
    /// Episode within the session.
    pub episode: u32,
    /// Policy.
    pub policy: String,
    /// Belief threshold.
    pub threshold: f64,
    /// BLAKE3 of the model that drove it.
    pub model_blake3: String,
    /// Class names.
    pub classes: Vec<String>,
    /// Every step, in order.
    pub steps: Vec<LiveStep>,
    /// Decided class (empty if the episode never finished).
    pub decided_class: String,
    /// Stopped by the cap.
    pub capped: bool,
    /// Rig kind and feel version, from the session metadata.
    pub rig_kind: String,
    /// Locations of the session's protocol.
    pub locations: usize,
    /// Wrist yaw between them, degrees.
    pub location_step_deg: f64,
    /// Samples per contact.
    pub samples_per_contact: usize,
    /// feel version that recorded it.
    pub feel_version: String,
    /// The hand's channels, from the session metadata.
    pub channels: Vec<String>,
}

/// Everything given to a report.
#[derive(Debug, Clone, Default)]
pub struct Inputs {
    /// Off-line results, in the order given.
    pub offline: Vec<OfflineRun>,
    /// Finished live episodes, in the order given (files sorted within a folder).
    pub live: Vec<LiveEpisode>,
    /// Study folders (`feel study`), in the order given.
    pub studies: Vec<StudyFolder>,
}

/// The distinct values, in the order they first appear.
fn first_seen<'a>(values: impl Iterator<Item = &'a String>) -> Vec<String> {
    let mut seen: Vec<String> = Vec::new();
    for value in values {
        if !seen.contains(value) {
            seen.push(value.clone());
        }
    }
    seen
}

fn bad(path: &Path, reason: impl Into<String>) -> ReportError {
    ReportError::Input { path: path.to_path_buf(), reason: reason.into() }
}

impl Inputs {
    /// Reads each path: a results folder (with `run.json`), a folder of live
    /// sessions (`*.mcap`), a `run.json`, or a live session file.
    pub fn load(paths: &[PathBuf]) -> Result<Inputs, ReportError> {
        let mut inputs = Inputs::default();
        if paths.is_empty() {
            return Err(ReportError::NoInputs);
        }
        for path in paths {
            if path.is_dir() {
                if ResultsFolder::is_one(path) {
                    inputs.offline.push(OfflineRun::read(path)?);
                    continue;
                }
                if StudyFolder::is_one(path) {
                    inputs.studies.push(StudyFolder::read(path)?);
                    continue;
                }
                let sessions = sessions_in(path)?;
                for session in sessions {
                    inputs.live.extend(read_live(&session)?);
                }
            } else if path.file_name().is_some_and(|n| n == RUN_JSON) {
                let dir = path.parent().unwrap_or(Path::new("."));
                inputs.offline.push(OfflineRun::read(dir)?);
            } else if path.extension().is_some_and(|e| e == "mcap") {
                inputs.live.extend(read_live(path)?);
            } else if !path.exists() {
                return Err(bad(path, "no such file or folder"));
            } else {
                return Err(bad(path, "not a results folder, run.json or live session (.mcap)"));
            }
        }
        inputs.refuse_counting_twice()?;
        Ok(inputs)
    }

    /// The same episodes twice would narrow every interval: two runs of one
    /// model and seed that share a policy and threshold, or one live session
    /// given twice.
    fn refuse_counting_twice(&self) -> Result<(), ReportError> {
        let cells = |run: &OfflineRun| -> Vec<(String, u64)> {
            run.run.cells().into_iter().map(|(p, t)| (p, t.to_bits())).collect()
        };
        for (i, a) in self.offline.iter().enumerate() {
            for b in &self.offline[..i] {
                if a.model_blake3() != b.model_blake3() || a.run.seed != b.run.seed {
                    continue;
                }
                let theirs = cells(b);
                if let Some((policy, threshold)) = cells(a).into_iter().find(|c| theirs.contains(c)) {
                    return Err(ReportError::CountedTwice {
                        dir: a.dir.clone(),
                        other: b.dir.clone(),
                        seed: a.run.seed,
                        policy,
                        threshold: f64::from_bits(threshold),
                    });
                }
            }
        }
        let mut seen: BTreeMap<&str, &Path> = BTreeMap::new();
        for e in &self.live {
            if let Some(first) = seen.insert(&e.file_blake3, &e.path)
                && first != e.path
            {
                return Err(bad(
                    &e.path,
                    format!("is the same session as {}: it would count twice", first.display()),
                ));
            }
        }
        Ok(())
    }

    /// The rigs every input was recorded on, with how many recordings or
    /// sessions each (off-line runs list their recordings' rigs in run.json;
    /// older ones without it count as `unknown`).
    pub fn rigs(&self) -> BTreeMap<String, usize> {
        // Each recording or session once, by path, whichever inputs name it.
        let mut by_path: BTreeMap<String, String> = BTreeMap::new();
        for run in &self.offline {
            for r in &run.run.recordings {
                by_path.insert(r.path.clone(), r.rig.clone().unwrap_or_else(|| "unknown".to_owned()));
            }
        }
        for e in &self.live {
            by_path.insert(e.path.display().to_string(), e.rig_kind.clone());
        }
        for study in &self.studies {
            for regime in &study.study.regimes {
                let kinds = &regime.rig.kinds;
                let kind = if kinds.len() == 1 { kinds[0].as_str() } else { "mixed" };
                for r in &regime.recordings {
                    by_path.insert(r.path.clone(), kind.to_owned());
                }
            }
        }
        let mut rigs = BTreeMap::new();
        for rig in by_path.into_values() {
            *rigs.entry(rig).or_insert(0) += 1;
        }
        rigs
    }

    /// The distinct models the results came from, in first-seen order.
    pub fn models(&self) -> Vec<String> {
        first_seen(
            self.offline.iter().map(|r| &r.run.model.blake3).chain(self.live.iter().map(|e| &e.model_blake3)),
        )
    }

    /// The class names of every input, in first-seen order.
    pub fn classes(&self) -> Vec<String> {
        first_seen(
            self.offline.iter().flat_map(|r| &r.run.classes).chain(self.live.iter().flat_map(|e| &e.classes)),
        )
    }

    /// The live episodes as a table with `episodes.parquet`'s columns, for
    /// the same aggregation.
    pub fn live_episode_table(&self) -> Result<ReadTable, ReportError> {
        let e = &self.live;
        let mut table = Table::new();
        table
            .str(col::POLICY, e.iter().map(|x| x.policy.clone()).collect())
            .str("model_blake3", e.iter().map(|x| x.model_blake3.clone()).collect())
            .f64(col::THRESHOLD, e.iter().map(|x| x.threshold).collect())
            .str(col::TRUE_CLASS, e.iter().map(|x| x.object.clone()).collect())
            .str(col::DECIDED_CLASS, e.iter().map(|x| x.decided_class.clone()).collect())
            .bool(col::CORRECT, e.iter().map(|x| x.object == x.decided_class).collect())
            .u32(col::CONTACTS, e.iter().map(|x| x.steps.len() as u32).collect())
            .bool(col::CAPPED, e.iter().map(|x| x.capped).collect());
        Ok(table.into_read(Path::new("live sessions"))?)
    }
}

/// The `.mcap` files below a folder that is not a results folder, searched
/// as `feel info` and `feel train` search folders.
pub fn sessions_in(folder: &Path) -> Result<Vec<PathBuf>, ReportError> {
    match expand_inputs(&[folder.to_path_buf()]) {
        Ok(files) => Ok(files),
        Err(ModelError::Mismatch(_)) => Err(bad(
            folder,
            format!(
                "neither a results folder (no {RUN_JSON}) nor a folder of recordings or live sessions (no .mcap files)"
            ),
        )),
        Err(e) => Err(bad(folder, e.to_string())),
    }
}

fn read_live(path: &Path) -> Result<Vec<LiveEpisode>, ReportError> {
    let (recording, file_blake3) = feel_model::open_recording(path)?;
    if recording.decisions.is_empty() {
        return Err(bad(path, "no /feel/decision messages: a recording, not a live exploration session"));
    }
    let meta = &recording.meta;
    let model_blake3 = LiveKeys::of(&meta.extra)
        .and_then(|l| l.model_blake3)
        .map(str::to_owned)
        .ok_or_else(|| bad(path, format!("metadata has no {}", live::MODEL_BLAKE3)))?;
    let mut episodes: BTreeMap<u32, LiveEpisode> = BTreeMap::new();
    for d in &recording.decisions {
        if d.posterior.len() != d.classes.len() {
            return Err(bad(
                path,
                format!(
                    "/feel/decision episode {} step {}: {} posterior values for {} classes",
                    d.episode,
                    d.step,
                    d.posterior.len(),
                    d.classes.len()
                ),
            ));
        }
        let episode = episodes.entry(d.episode).or_insert_with(|| LiveEpisode {
            path: path.to_path_buf(),
            file_blake3: file_blake3.clone(),
            object: meta.object.clone(),
            session: meta.session,
            episode: d.episode,
            policy: d.policy.clone(),
            threshold: d.threshold,
            model_blake3: model_blake3.clone(),
            classes: d.classes.clone(),
            steps: Vec::new(),
            decided_class: String::new(),
            capped: false,
            rig_kind: meta.rig_kind.clone(),
            locations: meta.protocol.locations,
            location_step_deg: meta.protocol.location_step_deg,
            samples_per_contact: meta.protocol.samples_per_contact,
            feel_version: meta.feel_version.clone(),
            channels: meta.channels.names(),
        });
        if d.step as usize != episode.steps.len() + 1 {
            return Err(bad(
                path,
                format!(
                    "/feel/decision episode {}: step {} follows step {}",
                    d.episode,
                    d.step,
                    episode.steps.len()
                ),
            ));
        }
        episode.steps.push(LiveStep {
            location: d.location_index,
            posterior: d.posterior.clone(),
            interestingness: d.interestingness.clone(),
        });
        if d.done {
            episode.decided_class = d.decided_class.clone();
            episode.capped = d.capped;
        }
    }
    // An episode cut short (the session was interrupted) has no decision to report.
    Ok(episodes.into_values().filter(|e| !e.decided_class.is_empty()).collect())
}
