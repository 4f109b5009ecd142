//! `run.json`: every option of one `feel replay`, in the CLI's words, with
//! the model's and the recordings' BLAKE3 (docs/METHOD.md §5).
//!
//! Fields are written in alphabetical order. An older run.json (model
//! options in the library's names, `steps_repeats` as a string, no
//! protocol or rigs) reads as well.

use std::path::Path;

use feel_perception::{ModelKind, ModelOptions, Normalise};
use feel_policy::{ExplorationOptions, Perception};
use serde::{Deserialize, Serialize};

use crate::ResultsError;

/// The file's name in a results folder.
pub const RUN_JSON: &str = "run.json";

/// What `command` says in a replay's run.json.
pub const REPLAY_COMMAND: &str = "replay";

/// One replay's `run.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunJson {
    /// Most contacts per episode (`--cap`).
    pub cap: usize,
    /// The hand's channels, when not the BH8's five (whose run.json leaves
    /// them out).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub channels: Option<Vec<String>>,
    /// The model's classes, in class order (the order of every posterior).
    pub classes: Vec<String>,
    /// `replay`.
    pub command: String,
    /// `--draws`: with-replacement or without-replacement.
    pub draws: String,
    /// How episodes perceived and read their beliefs.
    pub exploration: ExplorationJson,
    /// The commit feel was built from.
    pub feel_commit: String,
    /// feel's version.
    pub feel_version: String,
    /// The model file.
    pub model: FileRef,
    /// The model's options, in `feel train`'s words.
    pub model_options: ModelOptionsJson,
    /// `--policy`, in order.
    pub policies: Vec<String>,
    /// The recordings' protocol (left out by older run.json: the paper's).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub protocol: Option<ProtocolJson>,
    /// Every recording the model or the test read, in data-set order.
    pub recordings: Vec<RecordingRef>,
    /// `--repeats`.
    pub repeats: u32,
    /// `--seed`.
    pub seed: u64,
    /// Which sessions trained and which tested.
    pub split: String,
    /// `--steps-repeats`: repetitions whose steps steps.parquet keeps.
    pub steps_repeats: StepsRepeats,
    /// `--threshold`, expanded and in order.
    pub thresholds: Vec<f64>,
}

/// A file and its BLAKE3.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct FileRef {
    /// Its BLAKE3, hex.
    pub blake3: String,
    /// Its path ([`crate::paths::shown_path`]).
    pub path: String,
}

/// One recording of a replay.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct RecordingRef {
    /// Its BLAKE3, hex.
    pub blake3: String,
    /// Object label.
    pub object: String,
    /// Its path ([`crate::paths::shown_path`]), as steps.parquet names it.
    pub path: String,
    /// The rig it was recorded on (left out by older run.json).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rig: Option<String>,
    /// Session number.
    pub session: u32,
    /// Whether its contacts were the test's.
    pub test: bool,
}

/// The recordings' protocol.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ProtocolJson {
    /// Wrist yaw between locations, degrees.
    pub location_step_deg: f64,
    /// Locations around the object.
    pub locations: usize,
    /// Samples per contact.
    pub samples_per_contact: usize,
}

/// `--reading`, `--joint-yaw`, `--perception` and the yaw offsets.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct ExplorationJson {
    /// `--joint-yaw` on.
    pub joint_yaw: bool,
    /// located or what-where.
    pub perception: String,
    /// located, location-max, joint-marginal or joint-pair.
    pub reading: String,
    /// What-where's yaw offsets, in location steps (null when located).
    pub yaw_offsets: Option<Vec<i64>>,
}

impl ExplorationJson {
    /// The options in run.json's words.
    pub fn of(options: &ExplorationOptions) -> ExplorationJson {
        ExplorationJson {
            joint_yaw: options.joint_wrist,
            perception: options.perception.name().to_owned(),
            reading: options.reading.name().to_owned(),
            yaw_offsets: match &options.perception {
                Perception::Located => None,
                Perception::WhatWhere { offsets } => Some(offsets.clone()),
            },
        }
    }
}

/// `--model`: located or pooled histograms.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum KindWord {
    /// One histogram per class, location and channel.
    #[serde(rename = "located", alias = "Located")]
    Located,
    /// Pooled over locations.
    #[serde(rename = "pooled", alias = "Pooled")]
    Pooled,
}

/// `--normalise`: samples-channels or samples.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum NormaliseWord {
    /// Divide by channels × samples.
    #[serde(rename = "samples-channels", alias = "SamplesTimesChannels")]
    SamplesChannels,
    /// Divide by samples only.
    #[serde(rename = "samples", alias = "Samples")]
    Samples,
}

/// `--smoothing-taps` and `--smoothing-sigma`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SmoothingJson {
    /// Standard deviation, in bins.
    #[serde(alias = "sigma_bins")]
    pub sigma: f64,
    /// Taps on each side of the centre bin.
    #[serde(alias = "half_width")]
    pub taps: usize,
}

/// The model's options in `feel train`'s words.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ModelOptionsJson {
    /// `--bins`.
    pub bins: usize,
    /// `--channels`: the channels the model reads, by name (an older
    /// run.json's column numbers read as their digits).
    #[serde(deserialize_with = "names_or_numbers")]
    pub channels: Vec<String>,
    /// `--floor`.
    pub floor: f64,
    /// `--model`.
    pub kind: KindWord,
    /// `--normalise`.
    pub normalise: NormaliseWord,
    /// `--smoothing-taps` and `--smoothing-sigma`, or null.
    pub smoothing: Option<SmoothingJson>,
}

impl ModelOptionsJson {
    /// `options` of a model whose training matrices' columns are `columns`.
    pub fn of(options: &ModelOptions, columns: &[String]) -> ModelOptionsJson {
        let channels: Vec<String> = if options.channels.is_empty() {
            columns.to_vec()
        } else {
            options
                .channels
                .iter()
                .map(|&c| columns.get(c).cloned().unwrap_or_else(|| c.to_string()))
                .collect()
        };
        ModelOptionsJson {
            bins: options.bins,
            channels,
            floor: options.floor,
            kind: match options.kind {
                ModelKind::Located => KindWord::Located,
                ModelKind::Pooled => KindWord::Pooled,
            },
            normalise: match options.normalise {
                Normalise::SamplesTimesChannels => NormaliseWord::SamplesChannels,
                Normalise::Samples => NormaliseWord::Samples,
            },
            smoothing: options.smoothing.map(|s| SmoothingJson { sigma: s.sigma_bins, taps: s.half_width }),
        }
    }
}

fn names_or_numbers<'de, D: serde::Deserializer<'de>>(d: D) -> Result<Vec<String>, D::Error> {
    #[derive(Deserialize)]
    #[serde(untagged)]
    enum NameOrNumber {
        Name(String),
        Number(u64),
    }
    let list = Vec::<NameOrNumber>::deserialize(d)?;
    Ok(list
        .into_iter()
        .map(|c| match c {
            NameOrNumber::Name(name) => name,
            NameOrNumber::Number(n) => n.to_string(),
        })
        .collect())
}

/// `--steps-repeats`: a number, or `all`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(try_from = "NumberOrWord", into = "NumberOrWord")]
pub enum StepsRepeats {
    /// The first N repetitions of each policy and threshold.
    First(u32),
    /// Every repetition.
    All,
}

impl StepsRepeats {
    /// The first repetition whose steps are not kept.
    pub fn below(self) -> u32 {
        match self {
            StepsRepeats::First(n) => n,
            StepsRepeats::All => u32::MAX,
        }
    }

    /// Parses `--steps-repeats`: a number or `all`.
    pub fn parse(text: &str) -> Option<StepsRepeats> {
        match text.trim() {
            "all" => Some(StepsRepeats::All),
            n => n.parse().ok().map(StepsRepeats::First),
        }
    }
}

#[derive(Serialize, Deserialize)]
#[serde(untagged)]
enum NumberOrWord {
    Number(u32),
    Word(String),
}

impl TryFrom<NumberOrWord> for StepsRepeats {
    type Error = String;
    fn try_from(value: NumberOrWord) -> Result<Self, String> {
        match value {
            NumberOrWord::Number(n) => Ok(StepsRepeats::First(n)),
            NumberOrWord::Word(w) => StepsRepeats::parse(&w)
                .ok_or_else(|| format!("steps_repeats '{w}': expected a number or all")),
        }
    }
}

impl From<StepsRepeats> for NumberOrWord {
    fn from(value: StepsRepeats) -> Self {
        match value {
            StepsRepeats::First(n) => NumberOrWord::Number(n),
            StepsRepeats::All => NumberOrWord::Word("all".into()),
        }
    }
}

impl RunJson {
    /// The text written: pretty JSON and a newline.
    pub fn to_text(&self) -> String {
        // A struct of strings, numbers and lists always serialises.
        serde_json::to_string_pretty(self).unwrap_or_default() + "\n"
    }

    /// Writes `run.json` into `folder`.
    pub fn write(&self, folder: &Path) -> Result<(), ResultsError> {
        let path = folder.join(RUN_JSON);
        std::fs::write(&path, self.to_text()).map_err(|source| ResultsError::Io { path, source })
    }

    /// Reads `run.json` from `folder`: written by `feel replay`, every field
    /// present and of its type.
    pub fn read(folder: &Path) -> Result<RunJson, ResultsError> {
        let path = folder.join(RUN_JSON);
        let text = std::fs::read_to_string(&path)
            .map_err(|source| ResultsError::Io { path: path.clone(), source })?;
        Self::from_text(&path, &text)
    }

    /// Parses run.json's text (`path` names it in errors).
    pub fn from_text(path: &Path, text: &str) -> Result<RunJson, ResultsError> {
        let bad = |reason: String| ResultsError::Invalid { path: path.to_path_buf(), reason };
        let value: serde_json::Value =
            serde_json::from_str(text).map_err(|e| bad(format!("not JSON: {e}")))?;
        if value.get("command").and_then(serde_json::Value::as_str) != Some(REPLAY_COMMAND) {
            return Err(bad(format!("not written by feel replay (no \"command\": \"{REPLAY_COMMAND}\")")));
        }
        let run: RunJson = serde_json::from_value(value).map_err(|e| bad(e.to_string()))?;
        if run.classes.is_empty() {
            return Err(bad("no classes".into()));
        }
        Ok(run)
    }

    /// Every (policy, threshold) cell the run replayed.
    pub fn cells(&self) -> Vec<(String, f64)> {
        self.policies.iter().flat_map(|p| self.thresholds.iter().map(move |&t| (p.clone(), t))).collect()
    }
}
