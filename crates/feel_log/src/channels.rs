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

use feel_perception::Matrix;

use crate::{JointSeries, MATRIX_COLUMNS, TABLE_TOPIC};

/// The BH8's channels, the columns of its matrix, as the metadata and
/// `--joints` say them.
pub const CHANNEL_NAMES: [&str; 5] = ["f1", "f2", "f3", "spread", "yaw"];

/// The unit of every BH8 channel (joint angles, after `--unit deg`'s factor).
pub const BH8_UNIT: &str = "rad";

/// The channel name that marks a hand's wrist yaw: the one channel a
/// location's score can leave out (METHOD.md §4).
pub const WRIST_NAME: &str = "yaw";

/// Most channels a hand may have.
pub const MAX_CHANNELS: usize = 256;

/// Which of a joint's values a channel reads.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum JointValue {
    /// `position` (default).
    #[default]
    Position,
    /// `effort`: a torque or force, or a strain gauge.
    Effort,
}

impl JointValue {
    /// The name in a channel's description.
    pub fn name(self) -> &'static str {
        match self {
            JointValue::Position => "position",
            JointValue::Effort => "effort",
        }
    }

    /// Inverse of [`JointValue::name`].
    pub fn from_name(name: &str) -> Option<JointValue> {
        match name {
            "position" => Some(JointValue::Position),
            "effort" => Some(JointValue::Effort),
            _ => None,
        }
    }
}

/// Where one column of the matrix comes from.
#[derive(Debug, Clone, PartialEq)]
pub struct ChannelSource {
    /// The channel's name (`f1`, `index_tip`, `width`, …).
    pub name: String,
    /// The `sensor_msgs/msg/JointState` topic.
    pub topic: String,
    /// The joint's name in that topic's messages.
    pub joint: String,
    /// The value read.
    pub value: JointValue,
    /// Multiplies every value read (1 for radians, π/180 for degrees).
    pub scale: f64,
    /// The unit of the channel's values, after the factor (`rad`, `m`, `N`);
    /// empty when the source did not say.
    pub unit: String,
}

impl ChannelSource {
    /// `NAME=TOPIC:JOINT`, with `:effort`, `*SCALE` and `@UNIT` when they
    /// are not the defaults: the form [`Channels::parse`] reads.
    pub fn describe(&self) -> String {
        let mut text = format!("{}={}:{}", self.name, self.topic, self.joint);
        if self.value != JointValue::Position {
            text.push(':');
            text.push_str(self.value.name());
        }
        if self.scale != 1.0 {
            text.push_str(&format!("*{}", self.scale));
        }
        if !self.unit.is_empty() {
            text.push_str(&format!("@{}", self.unit));
        }
        text
    }
}

/// Whether `unit` can name a channel's unit: 1–16 printable ASCII
/// characters, none of them a space, `,`, `#`, `*`, `@` or `=`.
pub fn valid_unit(unit: &str) -> bool {
    (1..=16).contains(&unit.len()) && unit.bytes().all(|b| b.is_ascii_graphic() && !b",#*@=".contains(&b))
}

/// The hand's channels: the sources of the matrix's columns, in order. The
/// BH8's are fingers 1–3, spread and wrist yaw.
#[derive(Debug, Clone, PartialEq)]
pub struct Channels {
    /// One per column.
    pub columns: Vec<ChannelSource>,
}

impl Default for Channels {
    /// The BH8 on feel's own topics and joint names.
    fn default() -> Self {
        let [f1, f2, f3, spread, yaw] = MATRIX_COLUMNS;
        Channels::bh8(crate::HAND_TOPIC, [f1, f2, f3, spread], TABLE_TOPIC, yaw, 1.0)
    }
}

impl Channels {
    /// A hand's channels on feel's own topics, as feel's rigs record them:
    /// its joints on `/hand/joint_states`, the wrist yaw on the table's.
    pub fn of_hand(hand: &feel_rig::Hand) -> Channels {
        let joints = hand.joints();
        let columns = hand
            .columns()
            .into_iter()
            .map(|c| {
                let (topic, joint) = match c.joint {
                    Some(j) => (crate::HAND_TOPIC, joints[j]),
                    None => (TABLE_TOPIC, crate::TABLE_JOINTS[3]),
                };
                ChannelSource {
                    name: c.name.into_owned(),
                    topic: topic.to_owned(),
                    joint: joint.to_owned(),
                    value: if c.effort { JointValue::Effort } else { JointValue::Position },
                    scale: c.scale,
                    unit: c.unit.into_owned(),
                }
            })
            .collect();
        Channels { columns }
    }
}

/// Whether `name` can name a channel: 1–64 ASCII letters, digits, `_` or
/// `-`, starting with a letter (it becomes a column header and a metadata key).
pub fn valid_channel_name(name: &str) -> bool {
    (1..=64).contains(&name.len())
        && name.starts_with(|c: char| c.is_ascii_alphabetic())
        && name.bytes().all(|b| b.is_ascii_alphanumeric() || b == b'_' || b == b'-')
}

impl Channels {
    /// The BH8's five channels: fingers 1–3 and the spread, `joints`, on
    /// `hand_topic`, the wrist's yaw `yaw_joint` on `yaw_topic`, every value
    /// a position times `scale`.
    pub fn bh8(
        hand_topic: &str,
        joints: [&str; 4],
        yaw_topic: &str,
        yaw_joint: &str,
        scale: f64,
    ) -> Channels {
        let source = |i: usize| ChannelSource {
            name: CHANNEL_NAMES[i].to_owned(),
            topic: if i < 4 { hand_topic } else { yaw_topic }.to_owned(),
            joint: joints.get(i).copied().unwrap_or(yaw_joint).to_owned(),
            value: JointValue::Position,
            scale,
            unit: BH8_UNIT.to_owned(),
        };
        Channels { columns: (0..5).map(source).collect() }
    }

    /// Checks the list: 1 to [`MAX_CHANNELS`] channels, valid and distinct
    /// names, a topic and a joint each, usable factors.
    pub fn new(columns: Vec<ChannelSource>) -> Result<Channels, ChannelsError> {
        if columns.is_empty() || columns.len() > MAX_CHANNELS {
            return Err(ChannelsError::Count(columns.len()));
        }
        for (i, c) in columns.iter().enumerate() {
            if !valid_channel_name(&c.name) {
                return Err(ChannelsError::BadName(crate::prefix(&c.name, 64).to_owned()));
            }
            if columns[..i].iter().any(|o| o.name == c.name) {
                return Err(ChannelsError::NamedTwice(c.name.clone()));
            }
            if c.topic.is_empty() || c.joint.is_empty() {
                return Err(ChannelsError::NoSource(c.name.clone()));
            }
            if !(c.scale.is_finite() && c.scale != 0.0) {
                return Err(ChannelsError::BadScale { name: c.name.clone(), scale: c.scale });
            }
        }
        Ok(Channels { columns })
    }

    /// Number of channels (the matrix's columns).
    pub fn len(&self) -> usize {
        self.columns.len()
    }

    /// True when there are none (never, for a checked list).
    pub fn is_empty(&self) -> bool {
        self.columns.is_empty()
    }

    /// The channels' names, in column order.
    pub fn names(&self) -> Vec<String> {
        self.columns.iter().map(|c| c.name.clone()).collect()
    }

    /// True for the BH8's channel names in order (on any topics).
    pub fn are_bh8(&self) -> bool {
        self.columns.iter().map(|c| c.name.as_str()).eq(CHANNEL_NAMES)
    }

    /// The column of the wrist's yaw (the channel named [`WRIST_NAME`]), if
    /// the hand has one.
    pub fn wrist(&self) -> Option<usize> {
        wrist_column(&self.names())
    }

    /// The hand's topic (where the first channel is read; the rows follow
    /// its samples).
    pub fn hand_topic(&self) -> &str {
        &self.columns[0].topic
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

    /// Reads channels from `NAME=[TOPIC:]JOINT[:effort][*SCALE]` items,
    /// separated by commas or new lines (`#` starts a comment). A topic
    /// starts with `/`; without one the channel is read from
    /// `default_topic`. `*deg` is π/180.
    pub fn parse(spec: &str, default_topic: &str) -> Result<Channels, ChannelsError> {
        let mut columns = Vec::new();
        for item in spec
            .lines()
            .map(|line| line.split('#').next().unwrap_or(""))
            .flat_map(|line| line.split(','))
            .map(str::trim)
            .filter(|item| !item.is_empty())
        {
            columns.push(parse_item(item, default_topic)?);
        }
        Channels::new(columns)
    }

    /// The items [`Channels::parse`] reads back, one per channel.
    pub fn describe(&self) -> Vec<String> {
        self.columns.iter().map(ChannelSource::describe).collect()
    }

    /// The metadata pairs (`channels`, `channel.f1.topic`, …); none for the
    /// BH8 on feel's own topics, so files with them keep their bytes.
    pub fn to_map(&self, map: &mut BTreeMap<String, String>) {
        if *self == Channels::default() {
            return;
        }
        if !self.are_bh8() {
            map.insert("channels".into(), self.names().join(","));
        }
        for c in &self.columns {
            let name = &c.name;
            map.insert(format!("channel.{name}.topic"), c.topic.clone());
            map.insert(format!("channel.{name}.joint"), c.joint.clone());
            map.insert(format!("channel.{name}.scale"), c.scale.to_string());
            if c.value != JointValue::Position {
                map.insert(format!("channel.{name}.value"), c.value.name().to_owned());
            }
            // The BH8's are radians unless said otherwise: its files keep their keys.
            if !(c.unit.is_empty() || self.are_bh8() && c.unit == BH8_UNIT) {
                map.insert(format!("channel.{name}.unit"), c.unit.clone());
            }
        }
    }

    /// From the metadata; the BH8 on feel's own topics where it names none,
    /// the BH8's names where it lists no `channels`.
    pub fn from_map(map: &BTreeMap<String, String>) -> Result<Channels, ChannelsError> {
        if !map.keys().any(|k| k.starts_with("channel.") || k == "channels") {
            return Ok(Channels::default());
        }
        let names: Vec<String> = match map.get("channels") {
            Some(list) => list.split(',').map(|n| n.trim().to_owned()).collect(),
            None => CHANNEL_NAMES.iter().map(|n| (*n).to_owned()).collect(),
        };
        let mut columns = Vec::with_capacity(names.len());
        let names_so_far = names.clone();
        for name in names {
            let get = |field: &str| {
                let key = format!("channel.{name}.{field}");
                map.get(&key).cloned().ok_or(ChannelsError::MissingKey(key))
            };
            let scale = get("scale")?;
            let scale =
                scale.parse::<f64>().ok().filter(|s| s.is_finite() && *s != 0.0).ok_or_else(|| {
                    ChannelsError::BadMetadata {
                        key: format!("channel.{name}.scale"),
                        value: scale.clone(),
                        what: "a usable factor",
                    }
                })?;
            let value = match map.get(&format!("channel.{name}.value")) {
                None => JointValue::Position,
                Some(v) => JointValue::from_name(v).ok_or_else(|| ChannelsError::BadMetadata {
                    key: format!("channel.{name}.value"),
                    value: v.clone(),
                    what: "position or effort",
                })?,
            };
            let unit = match map.get(&format!("channel.{name}.unit")) {
                Some(unit) if valid_unit(unit) => unit.clone(),
                Some(unit) => {
                    return Err(ChannelsError::BadMetadata {
                        key: format!("channel.{name}.unit"),
                        value: crate::prefix(unit, 32).to_owned(),
                        what: "a unit",
                    });
                }
                None if CHANNEL_NAMES.iter().eq(names_so_far.iter()) => BH8_UNIT.to_owned(),
                None => String::new(),
            };
            columns.push(ChannelSource {
                topic: get("topic")?,
                joint: get("joint")?,
                value,
                scale,
                unit,
                name,
            });
        }
        Channels::new(columns).map_err(|e| ChannelsError::Metadata(Box::new(e)))
    }
}

/// Why a list of channels is refused.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ChannelsError {
    /// None, or more than [`MAX_CHANNELS`].
    #[error("a hand needs 1 to {MAX_CHANNELS} channels, got {0}")]
    Count(usize),
    /// A name that is not 1–64 letters, digits, `_` or `-` (its first 64 characters).
    #[error("channel name '{0}' is not usable: 1–64 letters, digits, '_' or '-', starting with a letter")]
    BadName(String),
    /// A name given twice.
    #[error("channel '{0}' is named twice")]
    NamedTwice(String),
    /// A channel without a topic or a joint.
    #[error("channel '{0}' names no topic or no joint")]
    NoSource(String),
    /// A zero or non-finite factor.
    #[error("channel '{name}': {scale} is not a usable factor")]
    BadScale {
        /// The channel.
        name: String,
        /// Its factor.
        scale: f64,
    },
    /// An item not of the form `NAME=[TOPIC:]JOINT[:effort][*SCALE][@UNIT]`.
    #[error("channel '{0}': expected NAME=[TOPIC:]JOINT[:effort][*SCALE][@UNIT]")]
    Syntax(String),
    /// An item's unit that is not one.
    #[error(
        "channel '{item}': '{unit}' is not a unit (1–16 characters, no spaces, ',', '#', '*', '@' or '=')"
    )]
    BadUnit {
        /// The item.
        item: String,
        /// Its unit.
        unit: String,
    },
    /// An item's factor that is not a finite non-zero number.
    #[error("channel '{item}': '{factor}' is not a usable factor")]
    BadFactor {
        /// The item.
        item: String,
        /// Its factor.
        factor: String,
    },
    /// A metadata key the channels need.
    #[error("metadata has no '{0}'")]
    MissingKey(String),
    /// A metadata value that is not what its key holds.
    #[error("metadata '{key}' = '{value}' is not {what}")]
    BadMetadata {
        /// The key.
        key: String,
        /// Its value.
        value: String,
        /// What it should be.
        what: &'static str,
    },
    /// The metadata's channels, read, are refused.
    #[error("metadata channels: {0}")]
    Metadata(Box<ChannelsError>),
}

/// The column of the channel named [`WRIST_NAME`] among `names`.
pub fn wrist_column<S: AsRef<str>>(names: &[S]) -> Option<usize> {
    names.iter().position(|n| n.as_ref() == WRIST_NAME)
}

/// One `NAME=[TOPIC:]JOINT[:effort][*SCALE]` item.
fn parse_item(item: &str, default_topic: &str) -> Result<ChannelSource, ChannelsError> {
    let usage = || ChannelsError::Syntax(item.to_owned());
    let (name, source) = item.split_once('=').ok_or_else(usage)?;
    let (source, mut unit) = match source.rsplit_once('@') {
        Some((source, unit)) if valid_unit(unit.trim()) => (source, unit.trim().to_owned()),
        Some((_, unit)) => {
            return Err(ChannelsError::BadUnit { item: item.to_owned(), unit: unit.to_owned() });
        }
        None => (source, String::new()),
    };
    let (source, scale) = match source.rsplit_once('*') {
        Some((source, "deg")) => {
            if unit.is_empty() {
                unit = BH8_UNIT.to_owned();
            }
            (source, std::f64::consts::PI / 180.0)
        }
        Some((source, factor)) => (
            source,
            factor.trim().parse::<f64>().ok().filter(|f| f.is_finite() && *f != 0.0).ok_or_else(|| {
                ChannelsError::BadFactor { item: item.to_owned(), factor: factor.to_owned() }
            })?,
        ),
        None => (source, 1.0),
    };
    let (source, value) = match source.rsplit_once(':') {
        Some((rest, v)) if JointValue::from_name(v.trim()).is_some() => {
            (rest, JointValue::from_name(v.trim()).unwrap_or_default())
        }
        _ => (source, JointValue::Position),
    };
    let (topic, joint) = match source.trim().strip_prefix('/') {
        Some(_) => source.trim().split_once(':').ok_or_else(usage)?,
        None => (default_topic, source),
    };
    Ok(ChannelSource {
        name: name.trim().to_owned(),
        topic: topic.trim().to_owned(),
        joint: joint.trim().to_owned(),
        value,
        scale,
        unit,
    })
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
    value: JointValue,
    scale: f64,
}

impl Column<'_> {
    /// The column's value at sample `at` of its series, scaled.
    fn read(&self, at: usize) -> f64 {
        let raw = match self.value {
            JointValue::Position => self.series.position(at, self.joint),
            JointValue::Effort => self.series.effort(at, self.joint),
        };
        raw * self.scale
    }
}

/// A hold window's rows, cut from the joint states.
#[derive(Debug, Clone, PartialEq)]
pub struct HoldCut {
    /// Index in the hand series of the window's first and last samples.
    pub window: (usize, usize),
    /// Stamp of each row, ns.
    pub stamps_nanos: Vec<u64>,
    /// One row per picked sample, one column per channel.
    pub matrix: Matrix,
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
    /// The joint is there but the channel reads efforts its messages lack.
    pub no_efforts: bool,
}

impl MissingJoint {
    /// What is missing, after the topic's name.
    pub fn reason(&self) -> String {
        if self.no_efforts {
            format!("carries no efforts, and a channel reads joint '{}'s effort", self.joint)
        } else {
            format!("has no joint '{}'", self.joint)
        }
    }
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
        let mut columns = Vec::with_capacity(channels.len());
        for c in &channels.columns {
            let s = by_topic(&c.topic);
            match s.and_then(|s| s.joint(&c.joint).map(|j| (s, j))) {
                Some((series, _)) if c.value == JointValue::Effort && series.efforts.is_empty() => {
                    return Err(MissingJoint {
                        topic: c.topic.clone(),
                        joint: c.joint.clone(),
                        has: series.names.clone(),
                        no_efforts: true,
                    });
                }
                Some((series, joint)) => {
                    columns.push(Column { topic: &c.topic, series, joint, value: c.value, scale: c.scale })
                }
                None => {
                    return Err(MissingJoint {
                        topic: c.topic.clone(),
                        joint: c.joint.clone(),
                        has: s.map(|s| s.names.clone()).unwrap_or_default(),
                        no_efforts: false,
                    });
                }
            }
        }
        let Some(hand) = columns.first().map(|c| c.series) else {
            return Err(MissingJoint {
                topic: String::new(),
                joint: String::new(),
                has: Vec::new(),
                no_efforts: false,
            });
        };
        Ok(Columns { hand, columns })
    }

    /// The hand's joint states (where the first channel is read).
    pub fn hand(&self) -> &'a JointSeries {
        self.hand
    }

    /// Whether column `column` is read from the hand's own joint states.
    pub fn on_hand_topic(&self, column: usize) -> bool {
        self.columns.get(column).is_some_and(|c| std::ptr::eq(c.series, self.hand))
    }

    /// Column `column` (scaled) at hand sample `sample`, for a column on the
    /// hand's own topic ([`Columns::on_hand_topic`]).
    pub fn hand_value(&self, column: usize, sample: usize) -> f64 {
        self.columns[column].read(sample)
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
        let mut matrix = Matrix::with_capacity(self.columns.len(), picked.len());
        let mut stamps_nanos = Vec::with_capacity(picked.len());
        let mut row = vec![0.0; self.columns.len()];
        for k in picked {
            let i = first + k;
            let stamp = hand.stamps_nanos[i];
            for (value, c) in row.iter_mut().zip(&self.columns) {
                let at = if std::ptr::eq(c.series, hand) {
                    i
                } else if exact {
                    c.series.at(stamp).ok_or_else(|| format!("no {} sample at stamp {stamp}", c.topic))?
                } else {
                    nearest(&c.series.stamps_nanos, stamp).ok_or_else(|| format!("no {} samples", c.topic))?
                };
                *value = c.read(at);
            }
            matrix.push_row(&row);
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
        let yaws: Vec<f64> = cut.matrix.column(4).collect();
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
        assert!(Channels::from_map(&map).unwrap_err().to_string().contains("channel.spread.joint"));
    }

    #[test]
    fn any_hands_channels_parse_describe_and_round_trip() {
        let spec = "# a gripper on its own topic\n\
                    left=/gripper/joint_states:finger_left*2, right=finger_right:position\n\
                    grip=/gripper/joint_states:finger_left:effort\n\
                    yaw=/table/joint_states:yaw*deg";
        let channels = Channels::parse(spec, "/gripper/joint_states").unwrap();
        assert_eq!(channels.names(), ["left", "right", "grip", "yaw"]);
        assert_eq!(channels.columns[0].scale, 2.0);
        assert_eq!(channels.columns[1].topic, "/gripper/joint_states");
        assert_eq!(channels.columns[2].value, JointValue::Effort);
        assert_eq!(channels.columns[3].scale, std::f64::consts::PI / 180.0);
        assert_eq!(channels.wrist(), Some(3));
        assert!(!channels.are_bh8());
        let again = Channels::parse(&channels.describe().join(","), "/unused").unwrap();
        assert_eq!(again, channels);
        let mut map = BTreeMap::new();
        channels.to_map(&mut map);
        assert_eq!(map.get("channels").map(String::as_str), Some("left,right,grip,yaw"));
        assert_eq!(map.get("channel.grip.value").map(String::as_str), Some("effort"));
        assert!(!map.contains_key("channel.left.value"));
        assert_eq!(Channels::from_map(&map).unwrap(), channels);
        for (bad, says) in [
            ("", "1 to 256 channels"),
            ("a=j,a=k", "named twice"),
            ("1a=j", "not usable"),
            ("a", "expected NAME="),
            ("a=j*0", "not a usable factor"),
            ("a=/topic", "expected NAME="),
        ] {
            let err = Channels::parse(bad, "/hand").unwrap_err().to_string();
            assert!(err.contains(says), "{bad}: {err}");
        }
        let sixteen: Vec<String> = (0..16).map(|j| format!("j{j}=joint_{j}")).collect();
        let hand = Channels::parse(&sixteen.join(","), "/allegro/joint_states").unwrap();
        assert_eq!((hand.len(), hand.wrist()), (16, None));
    }

    #[test]
    fn units_are_said_read_back_and_checked() {
        let channels = Channels::parse(
            "width=gripper_finger_joint1*2@m, force=gripper_finger_joint1:effort@N, yaw=/t:y*deg",
            "/hand",
        )
        .unwrap();
        let units: Vec<&str> = channels.columns.iter().map(|c| c.unit.as_str()).collect();
        assert_eq!(units, ["m", "N", "rad"]);
        assert_eq!(channels.columns[0].describe(), "width=/hand:gripper_finger_joint1*2@m");
        let mut map = BTreeMap::new();
        channels.to_map(&mut map);
        assert_eq!(map.get("channel.force.unit").map(String::as_str), Some("N"));
        assert_eq!(Channels::from_map(&map).unwrap(), channels);
        // The BH8's are radians without a key; a unit the metadata garbles is named.
        let mut bh8 = BTreeMap::new();
        Channels::bh8("/h", ["a", "b", "c", "d"], "/t", "y", 1.0).to_map(&mut bh8);
        assert!(!bh8.keys().any(|k| k.ends_with(".unit")), "{bh8:?}");
        assert!(Channels::from_map(&bh8).unwrap().columns.iter().all(|c| c.unit == "rad"));
        map.insert("channel.width.unit".into(), "m s".into());
        assert!(
            Channels::from_map(&map)
                .unwrap_err()
                .to_string()
                .contains("'channel.width.unit' = 'm s' is not a unit")
        );
        let err = Channels::parse("width=j@metres per second", "/hand").unwrap_err();
        assert!(matches!(&err, ChannelsError::BadUnit { unit, .. } if unit == "metres per second"), "{err}");
        assert!(err.to_string().contains("is not a unit"), "{err}");
    }
}
