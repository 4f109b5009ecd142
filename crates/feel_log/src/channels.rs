//! Where the contact matrix's columns are read from, and which of a hold
//! window's samples become its rows.
//!
//! A recording made by feel keeps its joint states on `/hand/joint_states`
//! and `/table/joint_states` with feel's joint names, and its hold windows
//! hold exactly the protocol's samples. A recording imported from a lab's bag
//! keeps the bag's own topics, joint names and rate: its metadata then names
//! the topic and joint of every column ([`Channels`]) and how rows are picked
//! from a window holding more samples than the protocol asks for
//! ([`HoldRows`]). Both rules live here ([`Columns::cut`]), so an importer
//! and the reader cut the same matrix.

use std::collections::BTreeMap;

use crate::{JointSeries, MATRIX_COLUMNS, TABLE_TOPIC};

/// Short names of the matrix's columns, as the metadata and `--joints` say them.
pub const CHANNEL_NAMES: [&str; 5] = ["f1", "f2", "f3", "spread", "yaw"];

/// Where one column of the matrix comes from.
#[derive(Debug, Clone, PartialEq)]
pub struct ChannelSource {
    /// The `sensor_msgs/msg/JointState` topic.
    pub topic: String,
    /// The joint's name in that topic's messages.
    pub joint: String,
    /// Multiplies every position read (1 for radians, π/180 for degrees).
    pub scale: f64,
}

/// The sources of the matrix's five columns: fingers 1–3, spread, wrist yaw.
#[derive(Debug, Clone, PartialEq)]
pub struct Channels {
    /// One per column, in [`CHANNEL_NAMES`] order.
    pub columns: [ChannelSource; 5],
}

impl Default for Channels {
    /// feel's own topics and joint names.
    fn default() -> Self {
        Channels {
            columns: std::array::from_fn(|i| ChannelSource {
                topic: if i < 4 { crate::HAND_TOPIC } else { TABLE_TOPIC }.to_owned(),
                joint: MATRIX_COLUMNS[i].to_owned(),
                scale: 1.0,
            }),
        }
    }
}

impl Channels {
    /// The hand's topic (where fingers 1–3 are read).
    pub fn hand_topic(&self) -> &str {
        &self.columns[0].topic
    }

    /// The wrist yaw's topic.
    pub fn yaw_topic(&self) -> &str {
        &self.columns[4].topic
    }

    /// The distinct topics the columns are read from.
    pub fn topics(&self) -> Vec<&str> {
        let mut topics: Vec<&str> = Vec::new();
        for c in &self.columns {
            if !topics.contains(&c.topic.as_str()) {
                topics.push(&c.topic);
            }
        }
        topics
    }

    /// The metadata pairs (`channel.f1.topic`, …); none for feel's own
    /// channels, so files with them keep their bytes.
    pub fn to_map(&self, map: &mut BTreeMap<String, String>) {
        if *self == Channels::default() {
            return;
        }
        for (name, c) in CHANNEL_NAMES.iter().zip(&self.columns) {
            map.insert(format!("channel.{name}.topic"), c.topic.clone());
            map.insert(format!("channel.{name}.joint"), c.joint.clone());
            map.insert(format!("channel.{name}.scale"), c.scale.to_string());
        }
    }

    /// From the metadata; feel's own channels where it names none.
    pub fn from_map(map: &BTreeMap<String, String>) -> Result<Channels, String> {
        if !map.keys().any(|k| k.starts_with("channel.")) {
            return Ok(Channels::default());
        }
        let mut columns = Channels::default().columns;
        for (name, c) in CHANNEL_NAMES.iter().zip(&mut columns) {
            let get = |field: &str| {
                let key = format!("channel.{name}.{field}");
                map.get(&key).cloned().ok_or_else(|| format!("metadata has no '{key}'"))
            };
            c.topic = get("topic")?;
            c.joint = get("joint")?;
            let scale = get("scale")?;
            c.scale = scale.parse::<f64>().ok().filter(|s| s.is_finite() && *s != 0.0).ok_or_else(|| {
                format!("metadata 'channel.{name}.scale' = '{scale}' is not a usable factor")
            })?;
            if c.topic.is_empty() || c.joint.is_empty() {
                return Err(format!("metadata names no topic or joint for channel {name}"));
            }
        }
        Ok(Channels { columns })
    }
}

/// Which samples of a hold window become the matrix's rows.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum HoldRows {
    /// Every sample: the window holds exactly the protocol's samples (feel's
    /// own recordings).
    #[default]
    Every,
    /// A window of `n` ≥ `s` samples gives rows `k·n/s` for `k` in `0..s`
    /// (integer division): evenly spaced, the first sample always kept; at
    /// the protocol's own rate that is every sample. For imports, whose
    /// sources keep their own rate.
    EvenlySpaced,
}

impl HoldRows {
    /// The metadata value (`protocol.hold_rows`).
    pub fn name(self) -> &'static str {
        match self {
            HoldRows::Every => "every",
            HoldRows::EvenlySpaced => "evenly-spaced",
        }
    }

    /// Inverse of [`HoldRows::name`].
    pub fn from_name(name: &str) -> Option<HoldRows> {
        match name {
            "every" => Some(HoldRows::Every),
            "evenly-spaced" => Some(HoldRows::EvenlySpaced),
            _ => None,
        }
    }

    /// Indices (from the window's first sample) of the rows of a window of
    /// `held` samples, for `samples` rows; the error says why there are none.
    pub fn pick(self, held: usize, samples: usize) -> Result<Vec<usize>, String> {
        match self {
            HoldRows::Every if held == samples => Ok((0..held).collect()),
            HoldRows::Every => Err(format!("hold window has {held} hand samples, expected {samples}")),
            HoldRows::EvenlySpaced if held >= samples && samples > 0 => {
                Ok((0..samples).map(|k| k * held / samples).collect())
            }
            HoldRows::EvenlySpaced => {
                Err(format!("hold window has {held} hand samples, fewer than the protocol's {samples}"))
            }
        }
    }
}

/// One column's series and joint, found in a recording's joint states.
struct Column<'a> {
    topic: &'a str,
    series: &'a JointSeries,
    joint: usize,
    scale: f64,
}

/// A hold window's rows, cut from the joint states.
#[derive(Debug, Clone, PartialEq)]
pub struct HoldCut {
    /// Index in the hand series of the window's first and last samples.
    pub window: (usize, usize),
    /// Stamp of each row, ns.
    pub stamps_nanos: Vec<u64>,
    /// One row per picked sample, columns as [`CHANNEL_NAMES`].
    pub matrix: Vec<[f64; 5]>,
}

/// A column the joint states do not have.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct MissingJoint {
    /// The column's topic.
    pub topic: String,
    /// The joint it names.
    pub joint: String,
    /// The joints that topic has (none: no such topic).
    pub has: Vec<String>,
}

/// The matrix's columns found in joint states by topic, once for all the
/// hold windows cut from them.
pub struct Columns<'a> {
    hand: &'a JointSeries,
    columns: Vec<Column<'a>>,
}

impl<'a> Columns<'a> {
    /// Finds every column of `channels` in `series` (joint states by topic).
    pub fn find(
        channels: &'a Channels,
        series: &'a [(String, JointSeries)],
    ) -> Result<Columns<'a>, MissingJoint> {
        let by_topic = |topic: &str| series.iter().find(|(t, _)| t == topic).map(|(_, s)| s);
        let mut columns = Vec::with_capacity(5);
        for c in &channels.columns {
            let s = by_topic(&c.topic);
            match s.and_then(|s| s.joint(&c.joint).map(|j| (s, j))) {
                Some((series, joint)) => {
                    columns.push(Column { topic: &c.topic, series, joint, scale: c.scale })
                }
                None => {
                    return Err(MissingJoint {
                        topic: c.topic.clone(),
                        joint: c.joint.clone(),
                        has: s.map(|s| s.names.clone()).unwrap_or_default(),
                    });
                }
            }
        }
        Ok(Columns { hand: columns[0].series, columns })
    }

    /// The hand's joint states (where fingers 1–3 are read).
    pub fn hand(&self) -> &'a JointSeries {
        self.hand
    }

    /// Column `column` (scaled) at hand sample `sample`, for a column on the
    /// hand's own topic (fingers 1–3 always are).
    pub fn hand_value(&self, column: usize, sample: usize) -> f64 {
        let c = &self.columns[column];
        c.series.position(sample, c.joint) * c.scale
    }

    /// Cuts the matrix of the hold window stamped `start_nanos..=end_nanos`
    /// (both inclusive). Rows are the hand topic's samples picked by `rows`;
    /// a column on another topic is read at the same stamp (feel's own
    /// recordings, [`HoldRows::Every`]) or, for an import, at the nearest
    /// stamp of its topic.
    pub fn cut(
        &self,
        start_nanos: u64,
        end_nanos: u64,
        samples: usize,
        rows: HoldRows,
    ) -> Result<HoldCut, String> {
        let hand = self.hand;
        // feel's own recordings write every column at the hand's stamps; an
        // import's sources keep their own clocks.
        let exact = rows == HoldRows::Every;
        let first = hand.stamps_nanos.partition_point(|&s| s < start_nanos);
        let last = hand.stamps_nanos.partition_point(|&s| s <= end_nanos);
        let picked = rows.pick(last.saturating_sub(first), samples)?;
        let mut matrix = Vec::with_capacity(picked.len());
        let mut stamps_nanos = Vec::with_capacity(picked.len());
        for k in picked {
            let i = first + k;
            let stamp = hand.stamps_nanos[i];
            let mut row = [0.0; 5];
            for (value, c) in row.iter_mut().zip(&self.columns) {
                let at = if std::ptr::eq(c.series, hand) {
                    i
                } else if exact {
                    c.series.at(stamp).ok_or_else(|| format!("no {} sample at stamp {stamp}", c.topic))?
                } else {
                    nearest(&c.series.stamps_nanos, stamp).ok_or_else(|| format!("no {} samples", c.topic))?
                };
                *value = c.series.position(at, c.joint) * c.scale;
            }
            matrix.push(row);
            stamps_nanos.push(stamp);
        }
        Ok(HoldCut { window: (first, last.saturating_sub(1)), stamps_nanos, matrix })
    }
}

/// Index of the stamp nearest `stamp` in sorted `stamps` (the earlier of two
/// equally near).
pub fn nearest(stamps: &[u64], stamp: u64) -> Option<usize> {
    if stamps.is_empty() {
        return None;
    }
    let i = stamps.partition_point(|&s| s < stamp);
    if i == 0 {
        return Some(0);
    }
    if i == stamps.len() {
        return Some(i - 1);
    }
    Some(if stamps[i] - stamp < stamp - stamps[i - 1] { i } else { i - 1 })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rows_are_evenly_spaced_and_every_sample_at_the_protocols_rate() {
        assert_eq!(HoldRows::EvenlySpaced.pick(4, 4).unwrap(), vec![0, 1, 2, 3]);
        assert_eq!(HoldRows::EvenlySpaced.pick(100, 50).unwrap(), (0..50).map(|k| 2 * k).collect::<Vec<_>>());
        assert_eq!(HoldRows::EvenlySpaced.pick(7, 3).unwrap(), vec![0, 2, 4]);
        assert!(HoldRows::EvenlySpaced.pick(3, 4).unwrap_err().contains("fewer than"));
        assert!(HoldRows::Every.pick(51, 50).unwrap_err().contains("51 hand samples, expected 50"));
        assert_eq!(HoldRows::from_name(HoldRows::EvenlySpaced.name()), Some(HoldRows::EvenlySpaced));
    }

    #[test]
    fn nearest_picks_the_closer_stamp() {
        let stamps = [10, 20, 30];
        assert_eq!(nearest(&stamps, 0), Some(0));
        assert_eq!(nearest(&stamps, 14), Some(0));
        assert_eq!(nearest(&stamps, 15), Some(0));
        assert_eq!(nearest(&stamps, 16), Some(1));
        assert_eq!(nearest(&stamps, 99), Some(2));
        assert_eq!(nearest(&[], 5), None);
    }

    /// A series of `names` at `stamps`, every joint at `value(k)`.
    fn series(names: &[&str], stamps: &[u64], value: impl Fn(usize) -> f64) -> JointSeries {
        let mut series = JointSeries::default();
        for (k, &stamp) in stamps.iter().enumerate() {
            let state = crate::JointState {
                header: crate::Header { stamp: crate::Time::from_nanos(stamp), frame_id: String::new() },
                name: names.iter().map(|n| (*n).to_owned()).collect(),
                position: vec![value(k); names.len()],
                velocity: vec![],
                effort: vec![],
            };
            let bytes = crate::encode(&state).unwrap();
            series.push(stamp, &crate::cdr_read::JointStateView::read(&bytes).unwrap()).unwrap();
        }
        series
    }

    #[test]
    fn feels_own_rows_need_the_tables_stamp_an_imports_take_the_nearest() {
        // feel's topic and joint names, the table on a clock 3 ms behind the hand's.
        let hand_stamps: Vec<u64> = (0..4).map(|k| 1_000_000_000 + k * 10_000_000).collect();
        let table_stamps: Vec<u64> = hand_stamps.iter().map(|s| s - 3_000_000).collect();
        let all = vec![
            (crate::HAND_TOPIC.to_owned(), series(&crate::HAND_JOINTS, &hand_stamps, |k| k as f64)),
            (TABLE_TOPIC.to_owned(), series(&crate::TABLE_JOINTS, &table_stamps, |k| 10.0 + k as f64)),
        ];
        let (start, end) = (hand_stamps[0], hand_stamps[3]);
        let channels = Channels::default();
        let columns = Columns::find(&channels, &all).unwrap();
        let err = columns.cut(start, end, 4, HoldRows::Every).unwrap_err();
        assert!(err.contains("no /table/joint_states sample at stamp"), "{err}");
        let cut = columns.cut(start, end, 4, HoldRows::EvenlySpaced).unwrap();
        let yaws: Vec<f64> = cut.matrix.iter().map(|r| r[4]).collect();
        assert_eq!(yaws, [10.0, 11.0, 12.0, 13.0]);
        assert_eq!(cut.window, (0, 3));
        let mut lab = Channels::default();
        lab.columns[4].joint = "yaw".into();
        let missing = Columns::find(&lab, &all).err().unwrap();
        assert_eq!(
            (missing.topic.as_str(), missing.joint.as_str(), missing.has.len()),
            (TABLE_TOPIC, "yaw", 4)
        );
    }

    #[test]
    fn channels_round_trip_and_feels_own_write_nothing() {
        let mut map = BTreeMap::new();
        Channels::default().to_map(&mut map);
        assert!(map.is_empty());
        assert_eq!(Channels::from_map(&map).unwrap(), Channels::default());
        let mut lab = Channels::default();
        lab.columns[0].topic = "/bhand/joint_states".into();
        lab.columns[4].joint = "yaw".into();
        lab.columns[4].scale = std::f64::consts::PI / 180.0;
        lab.to_map(&mut map);
        assert_eq!(Channels::from_map(&map).unwrap(), lab);
        map.remove("channel.spread.joint");
        assert!(Channels::from_map(&map).unwrap_err().contains("channel.spread.joint"));
    }
}
