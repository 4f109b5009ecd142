//! The metadata of a live session (`feel explore`): the `explore.*` keys of
//! its `feel.session` record, which say how its episode explored, so
//! `feel replay --verify` can re-derive every decision and `feel report`,
//! `feel info`, `feel convert` and `feel view` can name it.

use std::collections::BTreeMap;

use feel_policy::{ExplorationOptions, Perception, Reading};
use thiserror::Error;

/// The policy's name.
pub const POLICY: &str = "explore.policy";
/// The belief threshold β, as Rust's `{:?}` writes an f64 (every bit kept).
pub const THRESHOLD: &str = "explore.threshold";
/// Most contacts of the episode.
pub const CAP: &str = "explore.cap";
/// BLAKE3 of the model that drove it.
pub const MODEL_BLAKE3: &str = "explore.model_blake3";
/// What the episode's random stream is seeded from.
pub const STREAM: &str = "explore.stream";
/// The reading of the prediction error.
pub const READING: &str = "explore.reading";
/// Whether the wrist channel was scored too.
pub const JOINT_WRIST: &str = "explore.joint_wrist";
/// located or what-where.
pub const PERCEPTION: &str = "explore.perception";
/// What-where's yaw offsets, comma-separated.
pub const YAW_OFFSETS: &str = "explore.yaw_offsets";

/// Every key this module writes.
pub const KEYS: [&str; 9] =
    [POLICY, THRESHOLD, CAP, MODEL_BLAKE3, STREAM, READING, JOINT_WRIST, PERCEPTION, YAW_OFFSETS];

/// What [`STREAM`] says: the episode's stream is seeded from these.
const STREAM_TEXT: &str = "seed, policy, threshold, session";

/// What is wrong with a live session's metadata.
#[derive(Debug, Clone, PartialEq, Eq, Error)]
pub enum MetaError {
    /// A key is missing.
    #[error("no '{0}' in its metadata: not a live exploration session")]
    Missing(&'static str),
    /// A value does not parse.
    #[error("bad {key} '{value}'")]
    Bad {
        /// The key.
        key: &'static str,
        /// Its value.
        value: String,
    },
    /// A name feel does not know.
    #[error("unknown {key} '{value}'")]
    Unknown {
        /// The key.
        key: &'static str,
        /// Its value.
        value: String,
    },
}

/// How a live session explored.
#[derive(Debug, Clone, PartialEq)]
pub struct LiveMeta {
    /// The policy's name.
    pub policy: String,
    /// β.
    pub threshold: f64,
    /// Most contacts.
    pub cap: usize,
    /// BLAKE3 of the model, hex.
    pub model_blake3: String,
    /// Reading, wrist channel, perception.
    pub exploration: ExplorationOptions,
}

impl LiveMeta {
    /// The metadata keys and values.
    pub fn to_extra(&self) -> BTreeMap<String, String> {
        let mut extra = BTreeMap::from([
            (POLICY.to_owned(), self.policy.clone()),
            (THRESHOLD.to_owned(), format!("{:?}", self.threshold)),
            (CAP.to_owned(), self.cap.to_string()),
            (MODEL_BLAKE3.to_owned(), self.model_blake3.clone()),
            (STREAM.to_owned(), STREAM_TEXT.to_owned()),
            (READING.to_owned(), self.exploration.reading.name().to_owned()),
            (JOINT_WRIST.to_owned(), self.exploration.joint_wrist.to_string()),
            (PERCEPTION.to_owned(), self.exploration.perception.name().to_owned()),
        ]);
        if let Perception::WhatWhere { offsets } = &self.exploration.perception {
            let text: Vec<String> = offsets.iter().map(i64::to_string).collect();
            extra.insert(YAW_OFFSETS.to_owned(), text.join(","));
        }
        extra
    }

    /// Reads the keys back; every one [`LiveMeta::to_extra`] writes must be
    /// there but the exploration's, which a session recorded before they
    /// existed lacks (it read as the located reading and perception).
    pub fn from_extra(extra: &BTreeMap<String, String>) -> Result<LiveMeta, MetaError> {
        let get = |key: &'static str| extra.get(key).ok_or(MetaError::Missing(key));
        let bad = |key: &'static str, value: &String| MetaError::Bad { key, value: value.clone() };
        let (threshold, cap) = (get(THRESHOLD)?, get(CAP)?);
        Ok(LiveMeta {
            policy: get(POLICY)?.clone(),
            threshold: threshold.parse().map_err(|_| bad(THRESHOLD, threshold))?,
            cap: cap.parse().map_err(|_| bad(CAP, cap))?,
            model_blake3: get(MODEL_BLAKE3)?.clone(),
            exploration: exploration_of(extra)?,
        })
    }
}

/// The exploration options the keys record.
pub fn exploration_of(extra: &BTreeMap<String, String>) -> Result<ExplorationOptions, MetaError> {
    let mut options = ExplorationOptions::default();
    if let Some(r) = extra.get(READING) {
        options.reading =
            Reading::from_name(r).ok_or_else(|| MetaError::Unknown { key: READING, value: r.clone() })?;
    }
    if let Some(w) = extra.get(JOINT_WRIST) {
        options.joint_wrist = w.parse().map_err(|_| MetaError::Bad { key: JOINT_WRIST, value: w.clone() })?;
    }
    match extra.get(PERCEPTION).map(String::as_str) {
        None | Some("located") => {}
        Some("what-where") => {
            let text = extra.get(YAW_OFFSETS).ok_or(MetaError::Missing(YAW_OFFSETS))?;
            let offsets = text
                .split(',')
                .map(|k| k.trim().parse::<i64>())
                .collect::<Result<Vec<_>, _>>()
                .map_err(|_| MetaError::Bad { key: YAW_OFFSETS, value: text.clone() })?;
            options.perception = Perception::WhatWhere { offsets };
        }
        Some(other) => return Err(MetaError::Unknown { key: PERCEPTION, value: other.to_owned() }),
    }
    Ok(options)
}

/// What a session's metadata says of its exploration as text, for listing
/// and naming sessions: present or not, never refused.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct LiveKeys<'a> {
    /// The policy: a session without one is a recording, not a live session.
    pub policy: &'a str,
    /// β as recorded.
    pub threshold: Option<&'a str>,
    /// The reading (located when not recorded).
    pub reading: &'a str,
    /// The perception (located when not recorded).
    pub perception: &'a str,
    /// The model's BLAKE3.
    pub model_blake3: Option<&'a str>,
}

impl LiveKeys<'_> {
    /// The keys of a live session; `None` for a recording.
    pub fn of(extra: &BTreeMap<String, String>) -> Option<LiveKeys<'_>> {
        let get = |k: &str| extra.get(k).map(String::as_str);
        Some(LiveKeys {
            policy: get(POLICY)?,
            threshold: get(THRESHOLD),
            reading: get(READING).unwrap_or("located"),
            perception: get(PERCEPTION).unwrap_or("located"),
            model_blake3: get(MODEL_BLAKE3),
        })
    }

    /// β as a number, when recorded as one.
    pub fn threshold_value(&self) -> Option<f64> {
        self.threshold.and_then(|t| t.parse().ok())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn live_metadata_round_trips_every_option() {
        let mut meta = LiveMeta {
            policy: "novelty".into(),
            threshold: 0.1 + 0.2,
            cap: 100,
            model_blake3: "ab".repeat(32),
            exploration: ExplorationOptions::default(),
        };
        assert_eq!(LiveMeta::from_extra(&meta.to_extra()).unwrap(), meta);
        meta.exploration = ExplorationOptions {
            reading: Reading::JointPair,
            joint_wrist: true,
            perception: Perception::WhatWhere { offsets: vec![-1, 0, 1] },
        };
        let extra = meta.to_extra();
        assert_eq!(extra[THRESHOLD], "0.30000000000000004");
        assert!(extra.keys().all(|k| KEYS.contains(&k.as_str())));
        assert_eq!(LiveMeta::from_extra(&extra).unwrap(), meta);
        let keys = LiveKeys::of(&extra).unwrap();
        assert_eq!(
            (keys.policy, keys.reading, keys.threshold_value()),
            ("novelty", "joint-pair", Some(meta.threshold))
        );
    }

    #[test]
    fn missing_or_bad_keys_are_named() {
        let mut extra = LiveMeta {
            policy: "passive".into(),
            threshold: 0.5,
            cap: 3,
            model_blake3: String::new(),
            exploration: ExplorationOptions::default(),
        }
        .to_extra();
        extra.insert(CAP.into(), "many".into());
        assert_eq!(LiveMeta::from_extra(&extra).unwrap_err().to_string(), "bad explore.cap 'many'");
        extra.remove(POLICY);
        let missing = LiveMeta::from_extra(&extra).unwrap_err().to_string();
        assert!(missing.contains("no 'explore.policy'"), "{missing}");
        assert_eq!(LiveKeys::of(&extra), None);
        extra.insert(PERCEPTION.into(), "what-where".into());
        assert_eq!(exploration_of(&extra).unwrap_err(), MetaError::Missing(YAW_OFFSETS));
        extra.insert(PERCEPTION.into(), "sideways".into());
        assert_eq!(exploration_of(&extra).unwrap_err().to_string(), "unknown explore.perception 'sideways'");
    }
}
