//! `feel recover`: a killed or damaged recording rewritten as a complete
//! MCAP file — summary, chunk and message indexes — holding every message of
//! every intact chunk, so that other tools (the Python `mcap` reader, Rerun's
//! MCAP loader, `ros2 bag`) open it too. Like `mcap recover` and
//! `ros2 bag reindex`.

use std::collections::{BTreeMap, BTreeSet};
use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::Path;

use crate::cdr_read::{self, JointStateView};
use crate::scan::{self, ScanError};
use crate::{CONTACT_TYPE, DECISION_TYPE, JOINT_STATE_TYPE, LogError, SESSION_METADATA, SessionMeta};

/// Whether a message of feel's types decodes (other types are copied as
/// they are).
fn decodes(schema: &str, encoding: &str, data: &[u8]) -> Result<(), cdr_read::CdrError> {
    match (schema, encoding) {
        (JOINT_STATE_TYPE, "cdr") => JointStateView::read(data).map(|_| ()),
        (CONTACT_TYPE, "cdr") => cdr_read::read_contact(data).map(|_| ()),
        (DECISION_TYPE, "cdr") => cdr_read::read_decision(data).map(|_| ()),
        _ => Ok(()),
    }
}

/// What a recovery kept and lost.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct RecoverReport {
    /// Messages written.
    pub messages: u64,
    /// Channels written.
    pub channels: usize,
    /// Damaged parts of the source that were left out, described.
    pub damage: Vec<String>,
    /// The source had no summary (its writer stopped early).
    pub unfinished: bool,
}

impl RecoverReport {
    /// Nothing was lost: the source was merely unindexed, or complete.
    pub fn lossless(&self) -> bool {
        self.damage.is_empty()
    }
}

/// Recovers `bytes` (read from `source`) into a new file at `out`.
pub fn recover(source: &Path, bytes: &[u8], out: &Path) -> Result<RecoverReport, LogError> {
    // First pass: what survives, the declarations, and the messages of
    // feel's types that do not decode (left out: the recovered file holds
    // only what reads back), by (channel, sequence, log time).
    let mut unreadable: BTreeSet<(u16, u32, u64)> = BTreeSet::new();
    // Per topic: how many, and the first one's log time and reason.
    let mut unreadable_on: BTreeMap<String, (usize, u64, String)> = BTreeMap::new();
    let scanned = scan::scan(bytes, &mut |m| {
        if let Err(reason) = decodes(&m.channel.schema_name, &m.channel.message_encoding, m.data) {
            unreadable.insert((m.channel.id, m.sequence, m.log_time));
            unreadable_on.entry(m.channel.topic.clone()).or_insert((0, m.log_time, reason.to_string())).0 +=
                1;
        }
        Ok(())
    })
    .map_err(|e| match e {
        ScanError::NotMcap(reason) => LogError::NotMcap { path: source.into(), reason },
        ScanError::Visit(reason) => LogError::Content { path: source.into(), reason },
    })?;
    let sessions: Vec<_> = scanned.metadata.iter().filter(|m| m.name == SESSION_METADATA).collect();
    let [session] = sessions[..] else {
        return Err(LogError::NotFeel {
            path: source.into(),
            reason: format!(
                "{} readable '{SESSION_METADATA}' records; recover needs exactly one",
                sessions.len()
            ),
        });
    };
    // The ground truth must be intact to be carried over.
    SessionMeta::from_map(&session.map)
        .map_err(|reason| LogError::NotFeel { path: source.into(), reason: reason.to_string() })?;
    let damage = damage_said(&scanned, &unreadable_on);
    let fail = |source| LogError::Write { path: out.into(), source };
    let file = File::create(out).map_err(|source| LogError::Io { path: out.into(), source })?;
    let mut writer = mcap::WriteOptions::new()
        .profile(scanned.profile.clone())
        .library(format!("feel recover (from {})", scanned.library))
        .compression(Some(mcap::Compression::Zstd))
        .compression_threads(0)
        .create(BufWriter::new(file))
        .map_err(fail)?;
    let mut map = session.map.clone();
    // Provenance, under the checksum the metadata already carries: the
    // original record is kept as written, the recovery noted beside it.
    writer
        .write_metadata(&mcap::records::Metadata {
            name: SESSION_METADATA.into(),
            metadata: std::mem::take(&mut map),
        })
        .map_err(fail)?;
    let mut note = BTreeMap::new();
    note.insert("source".to_owned(), source.display().to_string());
    note.insert("source_bytes".to_owned(), bytes.len().to_string());
    note.insert("damage".to_owned(), if damage.is_empty() { "none".to_owned() } else { damage.join("; ") });
    note.insert("unfinished".to_owned(), (scanned.ending != scan::Ending::Finished).to_string());
    writer
        .write_metadata(&mcap::records::Metadata { name: "feel.recover".into(), metadata: note })
        .map_err(fail)?;
    declare_channels(&mut writer, &scanned).map_err(fail)?;
    writer.flush().map_err(fail)?;
    // Second pass: every message that survived, in file order.
    let mut messages = 0;
    let mut failure: Option<mcap::McapError> = None;
    scan::scan(bytes, &mut |m| {
        if unreadable.contains(&(m.channel.id, m.sequence, m.log_time)) {
            return Ok(());
        }
        let header = mcap::records::MessageHeader {
            channel_id: m.channel.id,
            sequence: m.sequence,
            log_time: m.log_time,
            publish_time: m.publish_time,
        };
        if let Err(e) = writer.write_to_known_channel(&header, m.data) {
            failure = Some(e);
            return Err("writing failed".into());
        }
        messages += 1;
        Ok(())
    })
    .map_err(|_| match failure.take() {
        Some(e) => fail(e),
        None => LogError::Content {
            path: source.into(),
            reason: "the second reading differs from the first".into(),
        },
    })?;
    writer.finish().map_err(fail)?;
    let mut sink = writer.into_inner();
    sink.flush().map_err(|source| LogError::Io { path: out.into(), source })?;
    Ok(RecoverReport {
        messages,
        channels: scanned.channels.len(),
        damage,
        unfinished: scanned.ending != scan::Ending::Finished,
    })
}

/// Everything the recovery leaves out, each said once: damaged records,
/// undeclared channels, a cut-off tail, messages that do not decode.
fn damage_said(scanned: &scan::Scan, unreadable_on: &BTreeMap<String, (usize, u64, String)>) -> Vec<String> {
    scanned
        .damage
        .iter()
        .map(|d| format!("offset {} ({} bytes): {}", d.offset, d.skipped_bytes, d.reason))
        .chain(scanned.undeclared.iter().map(|(c, n)| format!("{n} messages on undeclared channel {c}")))
        .chain(
            scanned
                .cut
                .map(|(at, n)| format!("offset {at} ({n} bytes): a record cut off by the end of the file")),
        )
        .chain(unreadable_on.iter().map(|(topic, (n, at, reason))| {
            let what = if *n == 1 { "a message".to_owned() } else { format!("{n} messages") };
            format!(
                "{what} on {topic} that did not decode, left out (the first at log time {at} ns: {reason})"
            )
        }))
        .collect()
}

/// Declares every channel the source declared (in its summary or its data),
/// with its id, each schema once.
fn declare_channels<W: std::io::Write + std::io::Seek>(
    writer: &mut mcap::Writer<W>,
    scanned: &scan::Scan,
) -> Result<(), mcap::McapError> {
    let mut schema_ids: BTreeMap<(String, String, Vec<u8>), u16> = BTreeMap::new();
    for channel in scanned.channels.values() {
        let schema_id = if channel.schema_name.is_empty() {
            0
        } else {
            let key =
                (channel.schema_name.clone(), channel.schema_encoding.clone(), channel.schema_data.clone());
            match schema_ids.get(&key) {
                Some(&id) => id,
                None => {
                    let id = writer.add_schema(
                        &channel.schema_name,
                        &channel.schema_encoding,
                        &channel.schema_data,
                    )?;
                    schema_ids.insert(key, id);
                    id
                }
            }
        };
        writer.add_channel_with_id(
            channel.id,
            schema_id,
            &channel.topic,
            &channel.message_encoding,
            &channel.metadata,
        )?;
    }
    Ok(())
}
