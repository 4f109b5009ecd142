//! The session writer every importer shares: imported contacts become a
//! feel recording whose hold windows hold exactly the imported matrices.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use feel_log::{
    Channels, Contact, Header, HoldRows, KeptChannel, KeptMarker, KeptMessage, Matrix, Recording,
    SessionMeta, SessionWriter, Time, WriterOptions, valid_label,
};
use std::sync::Arc;

use feel_rig::{
    Bh8State, ContactRun, CustomHand, FINGERS, FingerStop, Hand, HandColumn, HandState, Protocol, RigSample,
    TableState,
};

use crate::ImportError;

/// One imported contact: where, when, and its matrix.
#[derive(Debug, Clone, PartialEq)]
pub struct ImportedContact {
    /// Contact index within the session.
    pub index: u32,
    /// Location.
    pub location: usize,
    /// Wrist yaw, rad.
    pub wrist_yaw_rad: f64,
    /// Stamp of each matrix row, ns.
    pub stamps_nanos: Vec<u64>,
    /// Why each finger stopped (as far as the source says).
    pub finger_stop: [FingerStop; FINGERS],
    /// One row per sample, one column per channel of the session (the
    /// BH8's finger 1–3, spread, wrist yaw for [`write_session`]).
    pub matrix: Matrix,
}

/// A location past 255, which a `/feel/contact` marker cannot hold.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
#[error("location {0} does not fit a uint8")]
pub struct LocationTooLarge(pub usize);

impl ImportedContact {
    /// Its hold window's two `/feel/contact` markers, for a kept recording:
    /// each stamped with the header stamp of the window's first or last
    /// sample, and written at that sample's receive time (`(log, stamp)`).
    pub fn markers(&self, first: (u64, u64), last: (u64, u64)) -> Result<[KeptMarker; 2], LocationTooLarge> {
        let location_index = u8::try_from(self.location).map_err(|_| LocationTooLarge(self.location))?;
        let marker = |phase: u8, (log_time, stamp): (u64, u64)| KeptMarker {
            log_time,
            contact: Contact {
                header: Header { stamp: Time::from_nanos(stamp), frame_id: String::new() },
                contact_index: self.index,
                location_index,
                wrist_yaw_rad: self.wrist_yaw_rad,
                phase,
                finger_stop: self.finger_stop.map(|s| s.code()),
            },
        };
        Ok([marker(Contact::PHASE_START, first), marker(Contact::PHASE_END, last)])
    }
}

/// Everything an imported session's file says about itself.
#[derive(Debug, Clone, PartialEq)]
pub struct ImportedSession {
    /// Object label.
    pub object: String,
    /// Session number.
    pub session: u32,
    /// Where the data came from (a path, a port name), for the metadata.
    pub source: String,
    /// Locations of the protocol.
    pub locations: usize,
    /// Wrist yaw between locations, degrees.
    pub location_step_deg: f64,
    /// The source's sampling rate, Hz.
    pub rate_hz: u32,
    /// Further metadata, keys starting `import.`.
    pub extra: BTreeMap<String, String>,
    /// The matrices' channels, for [`write_session`]; empty: the BH8's five
    /// (f1, f2, f3, spread, yaw).
    pub channel_names: Vec<String>,
    /// The contacts, in order.
    pub contacts: Vec<ImportedContact>,
}

/// `out/OBJECT/session-NN.mcap`, once the label is known to be safe to put
/// in a path (it can never reach outside `out`).
pub fn session_path(out: &Path, object: &str, session: u32) -> Result<PathBuf, ImportError> {
    check_label(object, &out.display().to_string())?;
    Ok(out.join(object).join(format!("session-{session:02}.mcap")))
}

pub(crate) fn check_label(object: &str, source: &str) -> Result<(), ImportError> {
    if valid_label(object) {
        Ok(())
    } else {
        Err(ImportError::Invalid {
            source_name: source.to_owned(),
            reason: format!(
                "object label '{object}' is not 1–64 letters, digits, '_' or '-' starting with a letter or digit"
            ),
        })
    }
}

/// The metadata of an imported session whose matrices are read through
/// `channels`, their rows picked by `hold_rows`.
fn session_meta(
    imported: &ImportedSession,
    channels: Channels,
    hold_rows: HoldRows,
) -> Result<SessionMeta, ImportError> {
    let source = imported.source.as_str();
    let invalid = |reason: String| ImportError::Invalid { source_name: source.to_owned(), reason };
    check_label(&imported.object, source)?;
    let Some(first) = imported.contacts.first() else {
        return Err(invalid("no contacts to write".into()));
    };
    let samples_per_contact = first.matrix.samples();
    if samples_per_contact == 0 {
        return Err(invalid(format!("contact {} has no samples", first.index)));
    }
    if imported.locations == 0 || imported.locations > 256 {
        return Err(invalid(format!("{} locations is not a usable protocol", imported.locations)));
    }
    if !(imported.location_step_deg.is_finite() && imported.location_step_deg > 0.0) {
        return Err(invalid(format!(
            "a step of {}° between locations is not usable",
            imported.location_step_deg
        )));
    }
    Ok(SessionMeta {
        object: imported.object.clone(),
        session: imported.session,
        rig_kind: "import".into(),
        rig_params: BTreeMap::from([("source".to_owned(), source.to_owned())]),
        seed: 0,
        protocol: Protocol {
            locations: imported.locations,
            location_step_deg: imported.location_step_deg,
            samples_per_contact,
        },
        rate_hz: imported.rate_hz.max(1),
        channels,
        hold_rows,
        feel_version: feel_log::FEEL_VERSION.into(),
        extra: imported.extra.clone(),
    })
}

/// Writes imported contacts as a feel session at `out`, then reads it back:
/// the file must give exactly the imported contacts, with nothing wrong. Joints the source
/// does not have (outer links, finger 2's spread, strains, table x/y/z) are
/// NaN in the joint states; the matrices are exactly the imported ones.
pub fn write_session(out: &Path, imported: &ImportedSession) -> Result<(), ImportError> {
    let source = imported.source.as_str();
    let invalid = |reason: String| ImportError::Invalid { source_name: source.to_owned(), reason };
    check_label(&imported.object, source)?;
    let hand = written_hand(imported)?;
    let meta = session_meta(imported, Channels::of_hand(&hand), HoldRows::Every)?;
    let samples_per_contact = meta.protocol.samples_per_contact;
    let yaw = hand.columns().iter().position(|c| c.joint.is_none());
    let mut runs = Vec::with_capacity(imported.contacts.len());
    let mut last_stamp: Option<u64> = None;
    for c in &imported.contacts {
        if c.matrix.channels() != hand.columns().len() {
            return Err(invalid(format!(
                "contact {} has {} channels, the session {}",
                c.index,
                c.matrix.channels(),
                hand.columns().len()
            )));
        }
        if c.matrix.samples() != samples_per_contact || c.stamps_nanos.len() != c.matrix.samples() {
            return Err(invalid(format!(
                "contact {} has {} samples and {} stamps, the first contact {samples_per_contact}",
                c.index,
                c.matrix.samples(),
                c.stamps_nanos.len()
            )));
        }
        if c.location >= imported.locations {
            return Err(invalid(format!(
                "contact {} is at location {}, outside 0..{}",
                c.index, c.location, imported.locations
            )));
        }
        if c.stamps_nanos.windows(2).any(|w| w[1] <= w[0]) {
            return Err(invalid(format!("contact {}: its stamps do not increase", c.index)));
        }
        if c.stamps_nanos.last().is_some_and(|&s| s > i32::MAX as u64 * 1_000_000_000) {
            return Err(invalid(format!("contact {}: stamps after 2^31 s do not fit a ROS 2 time", c.index)));
        }
        if let (Some(last), Some(&first)) = (last_stamp, c.stamps_nanos.first())
            && first <= last
        {
            return Err(invalid(format!("contact {} starts before the previous one ends", c.index)));
        }
        last_stamp = c.stamps_nanos.last().copied();
        let samples: Vec<RigSample> = c
            .matrix
            .rows()
            .zip(&c.stamps_nanos)
            .map(|(row, &stamp_nanos)| RigSample {
                stamp_nanos,
                hand: match hand {
                    Hand::Custom(_) => HandState {
                        position: row
                            .iter()
                            .enumerate()
                            .filter(|(j, _)| Some(*j) != yaw)
                            .map(|(_, v)| *v)
                            .collect(),
                        effort: vec![f64::NAN; row.len() - usize::from(yaw.is_some())],
                    },
                    _ => Bh8State {
                        spread_rad: [row[3], f64::NAN],
                        inner_rad: [row[0], row[1], row[2]],
                        outer_rad: [f64::NAN; FINGERS],
                        strain: [f64::NAN; FINGERS],
                    }
                    .into(),
                },
                table: TableState {
                    x_m: f64::NAN,
                    y_m: f64::NAN,
                    z_m: f64::NAN,
                    yaw_rad: yaw.map_or(f64::NAN, |j| row[j]),
                },
            })
            .collect();
        runs.push((
            ContactRun {
                location: c.location,
                yaw_rad: c.wrist_yaw_rad,
                hold: 0..samples.len(),
                samples,
                finger_stop: c.finger_stop[..hand.closing_joints().len()].to_vec(),
                hand: hand.clone(),
            },
            c.index,
        ));
    }
    if let Some(parent) = out.parent() {
        std::fs::create_dir_all(parent).map_err(|source| ImportError::Io { path: parent.into(), source })?;
    }
    let mut writer = SessionWriter::create(out, &meta, WriterOptions::default())?;
    writer.set_hand(hand);
    for (run, index) in &runs {
        writer.write_contact(run, *index)?;
    }
    writer.finish()?;
    verify_written(out, imported)
}

/// The hand [`write_session`] writes: the BH8 for its five channels (or
/// none named), else one whose joints are the channels (`yaw`: the table's
/// wrist yaw), with no tree and no units (a table does not say them).
fn written_hand(imported: &ImportedSession) -> Result<Hand, ImportError> {
    let names = &imported.channel_names;
    if names.is_empty() || names.iter().map(String::as_str).eq(feel_log::CHANNEL_NAMES) {
        return Ok(Hand::Bh8);
    }
    let invalid = |reason: String| ImportError::Invalid { source_name: imported.source.clone(), reason };
    let joints: Vec<String> = names.iter().filter(|n| *n != feel_log::WRIST_NAME).cloned().collect();
    let mut columns = Vec::with_capacity(names.len());
    for (i, name) in names.iter().enumerate() {
        if !feel_log::channels::valid_channel_name(name) || names[..i].contains(name) {
            return Err(invalid(format!("channel '{name}' is not a usable name, or named twice")));
        }
        columns.push(HandColumn {
            name: name.clone().into(),
            joint: joints.iter().position(|j| j == name),
            effort: false,
            scale: 1.0,
            unit: "".into(),
        });
    }
    if joints.is_empty() {
        return Err(invalid("no hand channel besides the wrist yaw".into()));
    }
    let closing = (0..joints.len().min(FINGERS)).collect();
    Ok(Hand::Custom(Arc::new(CustomHand { joints, columns, closing, hold_tolerance: f64::INFINITY })))
}

/// The rate of samples stamped `stamps_nanos` (in order): one over their
/// median period, Hz; `None` for fewer than two.
pub fn median_rate_hz(stamps_nanos: &[u64]) -> Option<u32> {
    let mut periods: Vec<u64> = stamps_nanos.windows(2).map(|w| w[1].saturating_sub(w[0])).collect();
    periods.sort_unstable();
    let period = (*periods.get(periods.len() / 2)?).max(1);
    Some(((1e9 / period as f64).round() as u32).max(1))
}

/// `n` stamps from `start`, `period` apart.
pub fn evenly_stamped(start: u64, period: u64, n: usize) -> Vec<u64> {
    (0..n as u64).map(|j| start + j * period).collect()
}

/// A source's own topics, as an imported recording keeps them.
#[derive(Debug, Clone, PartialEq)]
pub struct KeptBag {
    /// The channels, as the source declared them.
    pub channels: Vec<KeptChannel>,
    /// Their messages, in the order they are written.
    pub messages: Vec<KeptMessage>,
    /// The hold-window markers, in log-time order.
    pub markers: Vec<KeptMarker>,
    /// Where the matrix's columns are among the channels.
    pub columns: Channels,
}

/// Writes an imported session that keeps its source's topics (`kept`),
/// then reads it back.
pub fn write_kept_session(out: &Path, imported: &ImportedSession, kept: &KeptBag) -> Result<(), ImportError> {
    let meta = session_meta(imported, kept.columns.clone(), HoldRows::EvenlySpaced)?;
    if let Some(parent) = out.parent() {
        std::fs::create_dir_all(parent).map_err(|source| ImportError::Io { path: parent.into(), source })?;
    }
    feel_log::write_kept(out, &meta, &kept.channels, &kept.messages, &kept.markers)?;
    verify_written(out, imported)
}

/// Reads a written session back: it must give exactly the imported
/// contacts, with nothing wrong (a value that is not a number, say).
fn verify_written(out: &Path, imported: &ImportedSession) -> Result<(), ImportError> {
    let recording = Recording::open(out)?;
    let same = recording.contacts.len() == imported.contacts.len()
        && recording.contacts.iter().zip(&imported.contacts).all(|(r, c)| {
            r.contact_index == c.index
                && r.location == c.location
                && r.matrix.channels() == c.matrix.channels()
                && r.matrix.values().len() == c.matrix.values().len()
                && r.matrix.values().iter().zip(c.matrix.values()).all(|(x, y)| x.to_bits() == y.to_bits())
        });
    if !same || !recording.problems.is_empty() {
        return Err(ImportError::Invalid {
            source_name: imported.source.clone(),
            reason: format!(
                "the written file {} reads back as {} contacts, not the {} imported ({})",
                out.display(),
                recording.contacts.len(),
                imported.contacts.len(),
                if recording.problems.is_empty() {
                    "values differ".to_owned()
                } else {
                    recording.problems.join("; ")
                }
            ),
        });
    }
    Ok(())
}
