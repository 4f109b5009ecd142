//! The `feel.session` metadata record: ground truth and provenance. The
//! object label lives here and nowhere in the messages perception reads.

use std::collections::BTreeMap;

use feel_rig::Protocol;

use crate::channels::{Channels, ChannelsError, HoldRows};

/// Name of the MCAP metadata record.
pub const SESSION_METADATA: &str = "feel.session";

/// Version of the log format; a reader refuses other versions.
pub const FORMAT_VERSION: u32 = 1;

/// Why a session's metadata is refused.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum MetaError {
    /// A key it needs.
    #[error("metadata has no '{0}'")]
    Missing(String),
    /// A value that does not parse.
    #[error("metadata '{key}' = '{value}' is not a valid value")]
    Invalid {
        /// The key.
        key: String,
        /// Its value.
        value: String,
    },
    /// Its checksum does not match its contents.
    #[error("the metadata is damaged: its checksum is {saved}, its contents give {computed}")]
    Damaged {
        /// The checksum it carries.
        saved: String,
        /// The checksum of its contents.
        computed: String,
    },
    /// Another log format version.
    #[error("log format version {0}; this feel reads version {FORMAT_VERSION}")]
    Version(u32),
    /// No locations, more than 256, or no samples per contact.
    #[error("protocol of {locations} locations and {samples_per_contact} samples per contact is not usable")]
    Protocol {
        /// Its locations.
        locations: usize,
        /// Its samples per contact.
        samples_per_contact: usize,
    },
    /// A step that is not a positive angle, or too many samples per contact.
    #[error(
        "protocol of {location_step_deg}° steps and {samples_per_contact} samples per contact is not usable"
    )]
    Steps {
        /// Its step, degrees.
        location_step_deg: f64,
        /// Its samples per contact.
        samples_per_contact: usize,
    },
    /// An object label feel does not take.
    #[error("object label '{0}' is not 1–64 letters, digits, '_' or '-' starting with a letter or digit")]
    Object(String),
    /// A rate of 0 or over 1 MHz.
    #[error("metadata 'protocol.rate_hz' = {0} is not a usable rate")]
    Rate(u32),
    /// Its channels.
    #[error(transparent)]
    Channels(#[from] ChannelsError),
}

/// What a recording is: object, session, rig, seed, protocol, versions.
#[derive(Debug, Clone, PartialEq)]
pub struct SessionMeta {
    /// Object class name (ground truth).
    pub object: String,
    /// Session number.
    pub session: u32,
    /// Rig kind (`sim`, …).
    pub rig_kind: String,
    /// Rig parameters, sorted.
    pub rig_params: BTreeMap<String, String>,
    /// Seed of the rig's noise.
    pub seed: u64,
    /// The exploration protocol.
    pub protocol: Protocol,
    /// Joint-state rate, Hz.
    pub rate_hz: u32,
    /// Where the matrix's columns are read from (feel's own topics unless
    /// the file was imported).
    pub channels: Channels,
    /// Which of a hold window's samples are the matrix's rows.
    pub hold_rows: HoldRows,
    /// Version of feel that wrote the file.
    pub feel_version: String,
    /// Further sorted key–value pairs (e.g. `explore.policy`), written under
    /// their own names; keys must not collide with the fields above.
    pub extra: BTreeMap<String, String>,
}

/// Keys of [`SessionMeta::extra`] start with one of these.
pub const EXTRA_PREFIXES: [&str; 3] = ["explore.", "import.", "record."];

/// The key of the record's own checksum: CRC-32 of every other pair. MCAP
/// metadata records carry no CRC of their own, and a recorder that is
/// killed never writes the data section's.
pub const CHECKSUM_KEY: &str = "crc32";

/// CRC-32 of the pairs of `map` other than [`CHECKSUM_KEY`], each key and
/// value length-prefixed, in key order.
fn checksum(map: &BTreeMap<String, String>) -> u32 {
    let mut hasher = crc32fast::Hasher::new();
    for (key, value) in map.iter().filter(|(k, _)| *k != CHECKSUM_KEY) {
        for text in [key, value] {
            hasher.update(&(text.len() as u64).to_le_bytes());
            hasher.update(text.as_bytes());
        }
    }
    hasher.finalize()
}

/// True if `label` can name an object class or a file: 1–64 characters of
/// ASCII letters, digits, `_` and `-`, starting with a letter or digit.
pub fn valid_label(label: &str) -> bool {
    let mut chars = label.chars();
    chars.next().is_some_and(|c| c.is_ascii_alphanumeric())
        && label.len() <= 64
        && chars.all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-')
}

impl SessionMeta {
    /// As the flat string map of an MCAP metadata record.
    pub fn to_map(&self) -> BTreeMap<String, String> {
        let mut map = BTreeMap::new();
        map.insert("format_version".into(), FORMAT_VERSION.to_string());
        map.insert("object".into(), self.object.clone());
        map.insert("session".into(), self.session.to_string());
        map.insert("rig".into(), self.rig_kind.clone());
        for (key, value) in &self.rig_params {
            map.insert(format!("rig.{key}"), value.clone());
        }
        map.insert("seed".into(), self.seed.to_string());
        map.insert("protocol.locations".into(), self.protocol.locations.to_string());
        map.insert("protocol.location_step_deg".into(), self.protocol.location_step_deg.to_string());
        map.insert("protocol.samples_per_contact".into(), self.protocol.samples_per_contact.to_string());
        map.insert("protocol.rate_hz".into(), self.rate_hz.to_string());
        if self.hold_rows != HoldRows::Every {
            map.insert("protocol.hold_rows".into(), self.hold_rows.name().into());
        }
        self.channels.to_map(&mut map);
        map.insert("feel_version".into(), self.feel_version.clone());
        for (key, value) in &self.extra {
            map.insert(key.clone(), value.clone());
        }
        let crc = checksum(&map);
        map.insert(CHECKSUM_KEY.into(), format!("{crc:08x}"));
        map
    }

    /// From the metadata map; the error says which key is missing or bad.
    pub fn from_map(map: &BTreeMap<String, String>) -> Result<SessionMeta, MetaError> {
        fn get<'a>(map: &'a BTreeMap<String, String>, key: &str) -> Result<&'a str, MetaError> {
            map.get(key).map(String::as_str).ok_or_else(|| MetaError::Missing(key.to_owned()))
        }
        fn parse<T: std::str::FromStr>(map: &BTreeMap<String, String>, key: &str) -> Result<T, MetaError> {
            let text = get(map, key)?;
            text.parse().map_err(|_| MetaError::Invalid { key: key.to_owned(), value: text.to_owned() })
        }
        if let Some(saved) = map.get(CHECKSUM_KEY) {
            let crc = checksum(map);
            if *saved != format!("{crc:08x}") {
                return Err(MetaError::Damaged { saved: saved.clone(), computed: format!("{crc:08x}") });
            }
        }
        let version: u32 = parse(map, "format_version")?;
        if version != FORMAT_VERSION {
            return Err(MetaError::Version(version));
        }
        let rig_params = map
            .iter()
            .filter_map(|(k, v)| k.strip_prefix("rig.").map(|k| (k.to_owned(), v.clone())))
            .collect();
        let protocol = Protocol {
            locations: parse(map, "protocol.locations")?,
            location_step_deg: parse(map, "protocol.location_step_deg")?,
            samples_per_contact: parse(map, "protocol.samples_per_contact")?,
        };
        if protocol.locations == 0 || protocol.locations > 256 || protocol.samples_per_contact == 0 {
            return Err(MetaError::Protocol {
                locations: protocol.locations,
                samples_per_contact: protocol.samples_per_contact,
            });
        }
        if !(protocol.location_step_deg.is_finite() && protocol.location_step_deg > 0.0)
            || protocol.samples_per_contact > 100_000
        {
            return Err(MetaError::Steps {
                location_step_deg: protocol.location_step_deg,
                samples_per_contact: protocol.samples_per_contact,
            });
        }
        let object = get(map, "object")?;
        if !valid_label(object) {
            return Err(MetaError::Object(object.to_owned()));
        }
        let rate_hz: u32 = parse(map, "protocol.rate_hz")?;
        if rate_hz == 0 || rate_hz > 1_000_000 {
            return Err(MetaError::Rate(rate_hz));
        }
        let hold_rows = match map.get("protocol.hold_rows") {
            None => HoldRows::Every,
            Some(name) => HoldRows::from_name(name).ok_or_else(|| MetaError::Invalid {
                key: "protocol.hold_rows".into(),
                value: name.clone(),
            })?,
        };
        Ok(SessionMeta {
            object: object.to_owned(),
            session: parse(map, "session")?,
            rig_kind: get(map, "rig")?.to_owned(),
            rig_params,
            seed: parse(map, "seed")?,
            protocol,
            rate_hz,
            channels: Channels::from_map(map)?,
            hold_rows,
            feel_version: get(map, "feel_version")?.to_owned(),
            extra: map
                .iter()
                .filter(|(k, _)| EXTRA_PREFIXES.iter().any(|p| k.starts_with(p)))
                .map(|(k, v)| (k.clone(), v.clone()))
                .collect(),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trips_through_the_map() {
        let meta = SessionMeta {
            object: "box1".into(),
            session: 7,
            rig_kind: "sim".into(),
            rig_params: [("spread_rad".to_owned(), "1.0e0".to_owned())].into(),
            seed: 1,
            protocol: Protocol::default(),
            rate_hz: 50,
            channels: Channels::default(),
            hold_rows: HoldRows::Every,
            feel_version: "0.1.0".into(),
            extra: [("explore.policy".to_owned(), "novelty".to_owned())].into(),
        };
        assert_eq!(SessionMeta::from_map(&meta.to_map()).unwrap(), meta);
        // An import's channels and row rule round-trip too; feel's own add no keys.
        assert!(!meta.to_map().keys().any(|k| k.starts_with("channel.") || k == "protocol.hold_rows"));
        let mut imported = meta.clone();
        imported.channels.columns[0].topic = "/bhand/joint_states".into();
        imported.hold_rows = HoldRows::EvenlySpaced;
        assert_eq!(SessionMeta::from_map(&imported.to_map()).unwrap(), imported);
    }

    #[test]
    fn a_changed_value_fails_the_checksum() {
        let meta = SessionMeta {
            object: "box1".into(),
            session: 7,
            rig_kind: "sim".into(),
            rig_params: BTreeMap::new(),
            seed: 1,
            protocol: Protocol::default(),
            rate_hz: 50,
            channels: Channels::default(),
            hold_rows: HoldRows::Every,
            feel_version: "0.1.0".into(),
            extra: BTreeMap::new(),
        };
        let mut map = meta.to_map();
        map.insert("object".into(), "box3".into());
        let err = SessionMeta::from_map(&map).unwrap_err();
        assert!(matches!(err, MetaError::Damaged { .. }), "{err}");
        assert!(err.to_string().contains("metadata is damaged"), "{err}");
        // Files written before the checksum existed still read.
        map.remove(CHECKSUM_KEY);
        assert_eq!(SessionMeta::from_map(&map).unwrap().object, "box3");
    }

    #[test]
    fn unusable_values_are_refused() {
        let meta = SessionMeta {
            object: "box1".into(),
            session: 7,
            rig_kind: "sim".into(),
            rig_params: BTreeMap::new(),
            seed: 1,
            protocol: Protocol::default(),
            rate_hz: 50,
            channels: Channels::default(),
            hold_rows: HoldRows::Every,
            feel_version: "0.1.0".into(),
            extra: BTreeMap::new(),
        };
        for (key, value, expected) in [
            ("object", "", "object label ''"),
            ("object", "../x", "object label '../x'"),
            ("protocol.rate_hz", "0", "not a usable rate"),
            ("session", "-1", "'session' = '-1'"),
        ] {
            let mut map = meta.to_map();
            map.remove(CHECKSUM_KEY);
            map.insert(key.into(), value.into());
            let err = SessionMeta::from_map(&map).unwrap_err();
            assert!(err.to_string().contains(expected), "{key}={value}: {err}");
        }
        assert!(valid_label("ball2") && valid_label("mug_3-b") && !valid_label("a/b") && !valid_label("-x"));
    }

    #[test]
    fn missing_key_is_named() {
        let err = SessionMeta::from_map(&[("format_version".to_owned(), "1".to_owned())].into()).unwrap_err();
        assert_eq!(err, MetaError::Missing("protocol.locations".into()));
        assert!(err.to_string().contains("protocol.locations"), "{err}");
    }
}
