//! `feel study`'s folder: one row per cell of the grid (regime × perception
//! × draws × reading × policy) in `study.parquet` and `study.csv`, with
//! `study.json` saying how it was run (docs/METHOD.md §5).

use std::path::{Path, PathBuf};

use feel_tables::{ReadTable, Table};
use serde::{Deserialize, Serialize};

use crate::ResultsError;
use crate::run::FileRef;

/// `study.json`.
pub const STUDY_JSON: &str = "study.json";
/// `study.parquet`.
pub const STUDY_PARQUET: &str = "study.parquet";
/// `study.csv`, the same rows.
pub const STUDY_CSV: &str = "study.csv";
/// What `command` says in study.json.
pub const STUDY_COMMAND: &str = "study";
/// The reading of a cell whose policies do not read Eq. 9.
pub const ANY_READING: &str = "any";

/// `study.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StudyJson {
    /// Most contacts per episode.
    pub cap: usize,
    /// `study`.
    pub command: String,
    /// The commit feel was built from.
    pub feel_commit: String,
    /// feel's version.
    pub feel_version: String,
    /// Whether the wrist channel was scored too (never, in a study).
    pub joint_yaw: bool,
    /// The model file.
    pub model: FileRef,
    /// The test sets: the model's own test sessions (`reference`), then each
    /// `--regime`.
    pub regimes: Vec<RegimeJson>,
    /// Episodes per cell.
    pub repeats: u32,
    /// Seed of every episode's stream.
    pub seed: u64,
    /// β of every cell.
    pub threshold: f64,
    /// What-where's yaw offsets, in location steps.
    pub yaw_offsets: Option<Vec<i64>>,
}

/// One test set of a study.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct RegimeJson {
    /// `reference` or the `--regime` name.
    pub name: String,
    /// Its recordings.
    pub recordings: Vec<StudyRecording>,
    /// The rigs they were recorded on and the objects' placements.
    pub rig: RegimeRig,
}

/// One recording of a regime.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct StudyRecording {
    /// Its BLAKE3, hex.
    pub blake3: String,
    /// Object label.
    pub object: String,
    /// Its path ([`crate::paths::shown_path`]).
    pub path: String,
    /// Session number.
    pub session: u32,
}

/// The rigs of a regime's recordings.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct RegimeRig {
    /// The rig kinds, sorted.
    pub kinds: Vec<String>,
    /// The objects' recorded `yaw_offset_rad`, sorted ("0" where none).
    pub yaw_offset_rad: Vec<String>,
}

/// One cell of a study, as study.parquet holds it.
#[derive(Debug, Clone, PartialEq)]
pub struct StudyRow {
    /// `reference` or a regime's name.
    pub regime: String,
    /// `located` or `what-where`.
    pub perception: String,
    /// `with-replacement` or `without-replacement`.
    pub draws: String,
    /// A reading of Eq. 9, or [`ANY_READING`] for policies that do not read it.
    pub reading: String,
    /// Policy.
    pub policy: String,
    /// β.
    pub threshold: f64,
    /// Episodes.
    pub episodes: u64,
    /// Wrong decisions.
    pub wrong: u64,
    /// Error, mean over objects, %.
    pub error_mean: f64,
    /// Error, sd over objects, %.
    pub error_sd: f64,
    /// Contacts to decision, mean over objects.
    pub contacts_mean: f64,
    /// Contacts to decision, sd over objects.
    pub contacts_sd: f64,
    /// Capped episodes.
    pub capped: u64,
    /// Error of the capped episodes, % (null without any).
    pub capped_error: Option<f64>,
    /// Mean distinct locations per episode.
    pub distinct: f64,
    /// Fraction of contacts that revisit a location.
    pub revisits: f64,
    /// Mean MAP-class changes per episode.
    pub map_changes: f64,
    /// What-where: fraction of episodes whose MAP yaw offset is the regime's.
    pub yaw_right: Option<f64>,
    /// The paper's error for this policy at β, where it gives one.
    pub paper_error: Option<f64>,
}

/// study.parquet's columns.
pub mod columns {
    /// The regime.
    pub const REGIME: &str = "regime";
    /// The perception.
    pub const PERCEPTION: &str = "perception";
    /// The draws.
    pub const DRAWS: &str = "draws";
    /// The reading.
    pub const READING: &str = "reading";
    /// The policy.
    pub const POLICY: &str = "policy";
    /// β.
    pub const THRESHOLD: &str = "threshold";
    /// Episodes.
    pub const EPISODES: &str = "episodes";
    /// Wrong decisions.
    pub const WRONG: &str = "wrong";
    /// Error, mean over objects, %.
    pub const ERROR_MEAN: &str = "error_mean_percent";
    /// Error, sd over objects, %.
    pub const ERROR_SD: &str = "error_sd_percent";
    /// Contacts, mean over objects.
    pub const CONTACTS_MEAN: &str = "contacts_mean";
    /// Contacts, sd over objects.
    pub const CONTACTS_SD: &str = "contacts_sd";
    /// Capped episodes.
    pub const CAPPED: &str = "capped";
    /// Error of the capped episodes, %.
    pub const CAPPED_ERROR: &str = "capped_error_percent";
    /// Distinct locations, mean.
    pub const DISTINCT: &str = "distinct_locations_mean";
    /// Revisiting contacts' share.
    pub const REVISITS: &str = "revisit_fraction";
    /// MAP changes, mean.
    pub const MAP_CHANGES: &str = "map_changes_mean";
    /// What-where's right yaw offsets' share.
    pub const YAW_RIGHT: &str = "yaw_offset_right_fraction";
    /// The paper's error, %.
    pub const PAPER_ERROR: &str = "paper_error_percent";
}

use columns as col;

/// A study folder: study.json and its rows.
#[derive(Debug, Clone)]
pub struct StudyFolder {
    /// The folder.
    pub dir: PathBuf,
    /// `study.json`.
    pub study: StudyJson,
    /// `study.parquet`'s rows.
    pub rows: Vec<StudyRow>,
}

fn table(rows: &[StudyRow]) -> Table {
    let strs = |f: fn(&StudyRow) -> &String| rows.iter().map(|r| f(r).clone()).collect();
    let f64s = |f: fn(&StudyRow) -> f64| rows.iter().map(f).collect();
    let opts = |f: fn(&StudyRow) -> Option<f64>| rows.iter().map(f).collect();
    let u64s = |f: fn(&StudyRow) -> u64| rows.iter().map(f).collect();
    let mut t = Table::new();
    t.str(col::REGIME, strs(|r| &r.regime))
        .str(col::PERCEPTION, strs(|r| &r.perception))
        .str(col::DRAWS, strs(|r| &r.draws))
        .str(col::READING, strs(|r| &r.reading))
        .str(col::POLICY, strs(|r| &r.policy))
        .f64(col::THRESHOLD, f64s(|r| r.threshold))
        .u64(col::EPISODES, u64s(|r| r.episodes))
        .u64(col::WRONG, u64s(|r| r.wrong))
        .f64(col::ERROR_MEAN, f64s(|r| r.error_mean))
        .f64(col::ERROR_SD, f64s(|r| r.error_sd))
        .f64(col::CONTACTS_MEAN, f64s(|r| r.contacts_mean))
        .f64(col::CONTACTS_SD, f64s(|r| r.contacts_sd))
        .u64(col::CAPPED, u64s(|r| r.capped))
        .opt_f64(col::CAPPED_ERROR, opts(|r| r.capped_error))
        .f64(col::DISTINCT, f64s(|r| r.distinct))
        .f64(col::REVISITS, f64s(|r| r.revisits))
        .f64(col::MAP_CHANGES, f64s(|r| r.map_changes))
        .opt_f64(col::YAW_RIGHT, opts(|r| r.yaw_right))
        .opt_f64(col::PAPER_ERROR, opts(|r| r.paper_error));
    t
}

impl StudyFolder {
    /// Whether `dir` is a study folder (it holds study.json).
    pub fn is_one(dir: &Path) -> bool {
        dir.join(STUDY_JSON).is_file()
    }

    /// Writes study.parquet, study.csv and study.json into `folder`.
    pub fn write(folder: &Path, study: &StudyJson, rows: &[StudyRow]) -> Result<(), ResultsError> {
        let t = table(rows);
        t.write_parquet(&folder.join(STUDY_PARQUET))?;
        t.write_csv(&folder.join(STUDY_CSV))?;
        let path = folder.join(STUDY_JSON);
        // Strings, numbers and lists always serialise.
        let text = serde_json::to_string_pretty(study).unwrap_or_default() + "\n";
        std::fs::write(&path, text).map_err(|source| ResultsError::Io { path, source })
    }

    /// Reads a folder `feel study` wrote.
    pub fn read(dir: &Path) -> Result<StudyFolder, ResultsError> {
        let json_path = dir.join(STUDY_JSON);
        let bad = |reason: String| ResultsError::Invalid { path: json_path.clone(), reason };
        let text = std::fs::read_to_string(&json_path)
            .map_err(|source| ResultsError::Io { path: json_path.clone(), source })?;
        let value: serde_json::Value =
            serde_json::from_str(&text).map_err(|e| bad(format!("not JSON: {e}")))?;
        if value.get("command").and_then(serde_json::Value::as_str) != Some(STUDY_COMMAND) {
            return Err(bad(format!("not written by feel study (no \"command\": \"{STUDY_COMMAND}\")")));
        }
        let study: StudyJson = serde_json::from_value(value).map_err(|e| bad(e.to_string()))?;
        let t = ReadTable::open(&dir.join(STUDY_PARQUET))?;
        let (regime, perception, draws, reading, policy) = (
            t.str(col::REGIME)?,
            t.str(col::PERCEPTION)?,
            t.str(col::DRAWS)?,
            t.str(col::READING)?,
            t.str(col::POLICY)?,
        );
        let (threshold, episodes, wrong, capped) =
            (t.f64(col::THRESHOLD)?, t.u64(col::EPISODES)?, t.u64(col::WRONG)?, t.u64(col::CAPPED)?);
        let (error_mean, error_sd) = (t.f64(col::ERROR_MEAN)?, t.f64(col::ERROR_SD)?);
        let (contacts_mean, contacts_sd) = (t.f64(col::CONTACTS_MEAN)?, t.f64(col::CONTACTS_SD)?);
        let (distinct, revisits, map_changes) =
            (t.f64(col::DISTINCT)?, t.f64(col::REVISITS)?, t.f64(col::MAP_CHANGES)?);
        let (capped_error, yaw_right, paper_error) =
            (t.opt_f64(col::CAPPED_ERROR)?, t.opt_f64(col::YAW_RIGHT)?, t.opt_f64(col::PAPER_ERROR)?);
        let rows = (0..t.rows())
            .map(|i| StudyRow {
                regime: regime[i].clone(),
                perception: perception[i].clone(),
                draws: draws[i].clone(),
                reading: reading[i].clone(),
                policy: policy[i].clone(),
                threshold: threshold[i],
                episodes: episodes[i],
                wrong: wrong[i],
                error_mean: error_mean[i],
                error_sd: error_sd[i],
                contacts_mean: contacts_mean[i],
                contacts_sd: contacts_sd[i],
                capped: capped[i],
                capped_error: capped_error[i],
                distinct: distinct[i],
                revisits: revisits[i],
                map_changes: map_changes[i],
                yaw_right: yaw_right[i],
                paper_error: paper_error[i],
            })
            .collect();
        Ok(StudyFolder { dir: dir.to_path_buf(), study, rows })
    }

    /// β of every cell.
    pub fn threshold(&self) -> f64 {
        self.study.threshold
    }

    /// The cell with these coordinates (reading [`ANY_READING`] matches
    /// every reading for the policies that do not read Eq. 9).
    pub fn cell(
        &self,
        regime: &str,
        perception: &str,
        draws: &str,
        reading: &str,
        policy: &str,
    ) -> Option<&StudyRow> {
        self.rows.iter().find(|r| {
            r.regime == regime
                && r.perception == perception
                && r.draws == draws
                && r.policy == policy
                && (r.reading == reading || r.reading == ANY_READING)
        })
    }
}
