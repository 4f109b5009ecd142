//! Damaged recordings: every fault is found, named and contained; nothing
//! panics, nothing is allocated beyond what the file holds, and what is
//! intact is kept.
#![allow(clippy::unwrap_used)] // test helpers: a failure here is a test failure

use std::collections::BTreeMap;
use std::io::Cursor;
use std::path::Path;

use feel_log::{LogError, Recording, SessionMeta, SessionWriter, WriterOptions, recover};
use feel_rig::{Bh8State, ContactRun, FingerStop, Hand, Protocol, RigSample, TableState};

const CONTACTS: usize = 6;
const SAMPLES: usize = 5;

fn meta(object: &str) -> SessionMeta {
    SessionMeta {
        object: object.into(),
        session: 3,
        rig_kind: "sim".into(),
        rig_params: BTreeMap::new(),
        seed: 1,
        protocol: Protocol { locations: 30, location_step_deg: 12.0, samples_per_contact: SAMPLES },
        rate_hz: 50,
        channels: feel_log::Channels::default(),
        hold_rows: feel_log::HoldRows::Every,
        feel_version: "0.1.0".into(),
        extra: BTreeMap::new(),
    }
}

fn run(location: usize, first_tick: u64, value: f64) -> ContactRun {
    let samples = (0..SAMPLES as u64 + 4)
        .map(|k| RigSample {
            stamp_nanos: (first_tick + k) * 20_000_000,
            hand: Bh8State {
                spread_rad: [1.0, 1.0],
                inner_rad: [value, value + 0.1, value + 0.2],
                outer_rad: [0.1; 3],
                strain: [600.0; 3],
            }
            .into(),
            table: TableState {
                x_m: 0.0,
                y_m: 0.0,
                z_m: 0.15,
                yaw_rad: (location as f64 * 12.0).to_radians(),
            },
        })
        .collect();
    ContactRun {
        location,
        yaw_rad: (location as f64 * 12.0).to_radians(),
        samples,
        hold: 2..2 + SAMPLES,
        finger_stop: vec![FingerStop::ForceThreshold; 3],
        hand: Hand::Bh8,
    }
}

/// Chunks before the first contact's.
const HEAD: usize = 3;

/// A session of six contacts, one chunk each, and where each chunk starts.
fn session(runs: &[(usize, u32, f64)]) -> Vec<u8> {
    let mut writer = SessionWriter::new(
        Cursor::new(Vec::new()),
        Path::new("mem.mcap"),
        &meta("box1"),
        WriterOptions::default(),
    )
    .unwrap();
    for (i, &(location, index, value)) in runs.iter().enumerate() {
        writer.write_contact(&run(location, i as u64 * 20, value), index).unwrap();
    }
    writer.finish().unwrap().into_inner()
}

fn good() -> Vec<u8> {
    session(&(0..CONTACTS).map(|i| (i, i as u32, 0.5 + i as f64 * 0.1)).collect::<Vec<_>>())
}

/// Offsets of every top-level chunk record (opcode 0x06) in a finished file.
fn chunk_offsets(bytes: &[u8]) -> Vec<usize> {
    let mut at = 8;
    let mut out = Vec::new();
    while at + 9 <= bytes.len() {
        let opcode = bytes[at];
        let len = u64::from_le_bytes(bytes[at + 1..at + 9].try_into().unwrap()) as usize;
        if opcode == 0x06 {
            out.push(at);
        }
        if opcode == 0x0F {
            break;
        }
        at += 9 + len;
    }
    out
}

/// Reads a file in full; the data set's read (no series, buffers reused
/// from the files before) must tell the same about it, whatever the damage.
fn open(bytes: &[u8]) -> Result<Recording, LogError> {
    let path = Path::new("damaged.mcap");
    let full = Recording::from_bytes(path, bytes);
    let contacts = Recording::contacts_from_bytes(path, bytes);
    match (&full, &contacts) {
        (Ok(full), Ok(contacts)) => {
            assert!(contacts.hand.is_empty() && contacts.table.is_empty());
            // As text: a damaged value may be NaN, which equals nothing.
            let told = |r: &Recording| {
                format!(
                    "{:?}",
                    (
                        &r.contacts,
                        &r.problems,
                        &r.notes,
                        &r.topics,
                        &r.file,
                        &r.hand_topic,
                        &r.table_topic,
                        &r.decisions
                    )
                )
            };
            assert_eq!(told(contacts), told(full));
        }
        (Err(full), Err(contacts)) => assert_eq!(full.to_string(), contacts.to_string()),
        _ => panic!("one read refused the file, the other did not: {full:?} / {contacts:?}"),
    }
    full
}

/// `bytes` written again by the mcap crate (every CRC and index valid),
/// each message as `change` leaves it.
fn rewritten(bytes: &[u8], change: &mut dyn FnMut(&mut mcap::Message<'_>)) -> Vec<u8> {
    let mut writer = mcap::WriteOptions::new().profile("ros2").create(Cursor::new(Vec::new())).unwrap();
    for record in mcap::read::LinearReader::new(bytes).unwrap() {
        if let mcap::records::Record::Metadata(m) = record.unwrap() {
            writer.write_metadata(&m).unwrap();
        }
    }
    for message in mcap::MessageStream::new(bytes).unwrap() {
        let mut message = message.unwrap();
        change(&mut message);
        writer.write(&message).unwrap();
    }
    writer.finish().unwrap();
    writer.into_inner().into_inner()
}

#[test]
fn a_flipped_bit_inside_a_chunk_loses_that_contact_only_and_says_so() {
    let bytes = good();
    let chunks = chunk_offsets(&bytes);
    // Declarations, then the robot description's, then the description and
    // /tf_static: contact k is chunk k + HEAD.
    assert_eq!(chunks.len(), CONTACTS + HEAD);
    let mut damaged = bytes.clone();
    let target = chunks[2 + HEAD] + 60; // inside contact 2's compressed records
    damaged[target] ^= 0x10;
    let recording = open(&damaged).unwrap();
    let kept: Vec<u32> = recording.contacts.iter().map(|c| c.contact_index).collect();
    assert_eq!(kept, [0, 1, 3, 4, 5]);
    assert!(recording.is_lossy());
    let problems = recording.problems.join("\n");
    assert!(problems.contains(&format!("damaged data at offset {}", chunks[2 + HEAD])), "{problems}");
    assert!(problems.contains("lost contact 2"), "{problems}");
    assert!(problems.contains("CRC mismatch") || problems.contains("does not decompress"), "{problems}");
    // The intact contacts are exactly the originals.
    let original = open(&bytes).unwrap();
    for c in &recording.contacts {
        assert_eq!(Some(c), original.contacts.iter().find(|o| o.contact_index == c.contact_index));
    }
}

#[test]
fn a_damaged_length_field_is_skipped_to_the_next_intact_chunk() {
    let bytes = good();
    let chunks = chunk_offsets(&bytes);
    let mut damaged = bytes.clone();
    // Contact 1's record length: 2^63, far beyond the file.
    damaged[chunks[1 + HEAD] + 1..chunks[1 + HEAD] + 9].copy_from_slice(&(1u64 << 63).to_le_bytes());
    let recording = open(&damaged).unwrap();
    let kept: Vec<u32> = recording.contacts.iter().map(|c| c.contact_index).collect();
    assert_eq!(kept, [0, 2, 3, 4, 5]);
    let problems = recording.problems.join("\n");
    assert!(problems.contains("declares 9223372036854775808 bytes"), "{problems}");
    assert!(problems.contains("skipped to the next intact chunk"), "{problems}");
    // A chunk header that claims an absurd uncompressed size.
    let mut damaged = bytes.clone();
    let size_at = chunks[3 + HEAD] + 9 + 16;
    damaged[size_at..size_at + 8].copy_from_slice(&u64::MAX.to_le_bytes());
    let recording = open(&damaged).unwrap();
    assert_eq!(recording.contacts.len(), CONTACTS - 1);
    assert!(
        recording.problems.join("\n").contains("more than this reader accepts"),
        "{:?}",
        recording.problems
    );
}

#[test]
fn damaged_metadata_is_an_error_not_a_new_label() {
    let bytes = good();
    let at = bytes.windows(4).position(|w| w == b"box1").unwrap();
    let mut damaged = bytes.clone();
    damaged[at + 3] = b'3'; // box1 → box3
    let err = open(&damaged).unwrap_err().to_string();
    assert!(err.contains("damaged.mcap") && err.contains("metadata is damaged"), "{err}");
}

#[test]
fn a_file_cut_anywhere_never_panics_and_keeps_complete_contacts() {
    let bytes = good();
    let chunks = chunk_offsets(&bytes);
    for cut in (8..bytes.len()).step_by(7) {
        match open(&bytes[..cut]) {
            Ok(recording) => {
                let complete = chunks.iter().skip(HEAD).filter(|&&c| {
                    let len = u64::from_le_bytes(bytes[c + 1..c + 9].try_into().unwrap()) as usize;
                    c + 9 + len <= cut
                });
                assert_eq!(recording.contacts.len(), complete.count(), "cut at {cut}");
                assert!(cut == bytes.len() || recording.is_lossy(), "cut at {cut}");
            }
            Err(e) => assert!(e.to_string().contains("damaged.mcap"), "cut at {cut}: {e}"),
        }
    }
}

#[test]
fn inconsistent_content_is_named() {
    // Contact 2 appears twice; contact 4's markers disagree on its location.
    let runs = [(0, 0, 0.5), (1, 1, 0.6), (2, 2, 0.7), (3, 2, 0.8), (4, 4, 0.9)];
    let recording = open(&session(&runs)).unwrap();
    let problems = recording.problems.join("\n");
    assert!(problems.contains("contact 2 appears twice"), "{problems}");
    assert_eq!(recording.contacts.len(), 4);
    // Two session records: which is the truth is unknown.
    let mut writer = SessionWriter::new(
        Cursor::new(Vec::new()),
        Path::new("two.mcap"),
        &meta("box1"),
        WriterOptions::default(),
    )
    .unwrap();
    writer.write_contact(&run(0, 0, 0.5), 0).unwrap();
    let mut bytes = writer.finish().unwrap().into_inner();
    let first = bytes.windows(12).position(|w| w == b"feel.session").unwrap() - 4 - 9;
    let len = u64::from_le_bytes(bytes[first + 1..first + 9].try_into().unwrap()) as usize;
    let record = bytes[first..first + 9 + len].to_vec();
    bytes.splice(first..first, record);
    let err = open(&bytes).unwrap_err().to_string();
    assert!(err.contains("2 'feel.session' metadata records"), "{err}");
}

#[test]
fn non_finite_values_in_a_hold_cost_that_contact_only() {
    let runs = [(0, 0, 0.5), (1, 1, f64::NAN), (2, 2, 0.7)];
    let recording = open(&session(&runs)).unwrap();
    let problems = recording.problems.join("\n");
    assert!(
        problems.contains("contact 1 (location 1): 15 of its matrix values are NaN or infinite; dropped"),
        "{problems}"
    );
    let kept: Vec<u32> = recording.contacts.iter().map(|c| c.contact_index).collect();
    assert_eq!(kept, [0, 2]);
    assert!(recording.is_lossy());
}

#[test]
fn an_unreadable_message_costs_only_its_contact() {
    let bytes = good();
    let original = open(&bytes).unwrap();
    let hold = original.contacts.iter().find(|c| c.contact_index == 2).unwrap();
    let table_hold = original.contacts.iter().find(|c| c.contact_index == 4).unwrap();
    let mut table_broken = false;
    // The same file written again by the mcap crate (every CRC valid), one
    // hand joint state in contact 2's hold and one table state in contact
    // 4's cut short: their lengths lie.
    let mut broken = None;
    let rewritten = rewritten(&bytes, &mut |message| {
        if broken.is_none()
            && message.channel.topic == "/hand/joint_states"
            && (hold.start_nanos..=hold.end_nanos).contains(&message.log_time)
        {
            message.data = std::borrow::Cow::Owned(message.data[..24].to_vec());
            broken = Some(message.log_time);
        }
        if !table_broken
            && message.channel.topic == "/table/joint_states"
            && (table_hold.start_nanos..=table_hold.end_nanos).contains(&message.log_time)
        {
            message.data = std::borrow::Cow::Owned(message.data[..24].to_vec());
            table_broken = true;
        }
    });
    let recording = open(&rewritten).unwrap();
    let kept: Vec<u32> = recording.contacts.iter().map(|c| c.contact_index).collect();
    assert_eq!(kept, [0, 1, 3, 5]);
    for c in &recording.contacts {
        assert_eq!(Some(c), original.contacts.iter().find(|o| o.contact_index == c.contact_index));
    }
    let problems = recording.problems.join("\n");
    let at = broken.unwrap();
    assert!(
        problems.contains(&format!(
            "a message on /hand/joint_states could not be read (the first at log time {at} ns"
        )),
        "{problems}"
    );
    // The contact whose hold it was in: cut short by it, dropped.
    assert!(
        problems.lines().any(|p| p.starts_with("contact 2 (location 2)") && p.ends_with("dropped")),
        "{problems}"
    );
    assert!(recording.is_lossy());
    // Recovered, the file holds only what decodes: the two messages are
    // left out and said.
    let scratch = tempfile::Builder::new().prefix("feel-log-unreadable-").tempdir().unwrap();
    let dir = scratch.path();
    let out = dir.join("recovered.mcap");
    let report = recover(Path::new("rewritten.mcap"), &rewritten, &out).unwrap();
    assert!(!report.lossless());
    let said = report.damage.join("\n");
    assert!(said.contains("a message on /hand/joint_states that did not decode, left out"), "{said}");
    assert!(said.contains("a message on /table/joint_states that did not decode, left out"), "{said}");
    let recovered = Recording::open(&out).unwrap();
    assert!(!recovered.problems.iter().any(|p| p.contains("could not be read")), "{:?}", recovered.problems);
    let kept: Vec<u32> = recovered.contacts.iter().map(|c| c.contact_index).collect();
    assert_eq!(kept, [0, 1, 3, 5]);
}

/// Where a CDR joint state's first joint name starts (its text, after its
/// length): the stamp, the frame id and the names' count come first.
fn first_name_at(data: &[u8]) -> usize {
    let frame_len = u32::from_le_bytes(data[12..16].try_into().unwrap()) as usize;
    // The names' count is aligned to 4 (offsets from 4, the body's start).
    let count_at = (16 + frame_len).next_multiple_of(4);
    count_at + 8
}

/// A message with other names and a negative stamp is read in full and
/// left out; the next, with the same other names, is compared with that
/// one's bytes, and must still be told apart from the channel's names.
#[test]
fn names_repeated_after_a_message_left_out_are_still_told_apart() {
    let bytes = good();
    let original = open(&bytes).unwrap();
    let hold = original.contacts.iter().find(|c| c.contact_index == 2).unwrap();
    let mut changed: Vec<u64> = Vec::new();
    let both = rewritten(&bytes, &mut |message| {
        if changed.len() < 2
            && message.channel.topic == "/hand/joint_states"
            && (hold.start_nanos..=hold.end_nanos).contains(&message.log_time)
        {
            let mut data = message.data.to_vec();
            let name = first_name_at(&data);
            data[name] = b'Z';
            if changed.is_empty() {
                // Seconds −1.
                data[4..8].copy_from_slice(&(-1i32).to_le_bytes());
            }
            message.data = std::borrow::Cow::Owned(data);
            changed.push(message.log_time);
        }
    });
    let recording = open(&both).unwrap();
    let problems = recording.problems.join("\n");
    assert!(
        problems.contains(&format!(
            "2 messages on /hand/joint_states could not be read (the first at log time {} ns: channel \
             /hand/joint_states: message",
            changed[0]
        )) && problems.contains("has a negative stamp"),
        "{problems}"
    );
    let kept: Vec<u32> = recording.contacts.iter().map(|c| c.contact_index).collect();
    assert_eq!(kept, [0, 1, 3, 4, 5]);
    // Alone, the second message is one whose names differ.
    let second = changed[1];
    let alone = open(&rewritten(&bytes, &mut |message| {
        if message.channel.topic == "/hand/joint_states" && message.log_time == second {
            let mut data = message.data.to_vec();
            let name = first_name_at(&data);
            data[name] = b'Z';
            message.data = std::borrow::Cow::Owned(data);
        }
    }))
    .unwrap();
    assert!(
        alone.problems.iter().any(|p| p.contains(&format!(
            "a message on /hand/joint_states could not be read (the first at log time {} ns",
            second
        )) && p.contains("joint names or efforts differ from the channel's")),
        "{:?}",
        alone.problems
    );
}

#[test]
fn recover_writes_a_complete_file_of_every_intact_contact() {
    let bytes = good();
    let chunks = chunk_offsets(&bytes);
    let scratch = tempfile::Builder::new().prefix("feel-log-recover-").tempdir().unwrap();
    let dir = scratch.path();
    // Killed mid-contact 4, with contact 1 damaged too.
    let mut damaged = bytes[..chunks[4 + HEAD] + 40].to_vec();
    damaged[chunks[1 + HEAD] + 70] ^= 0x01;
    let out = dir.join("recovered.mcap");
    let report = recover(Path::new("killed.mcap"), &damaged, &out).unwrap();
    assert!(!report.lossless() && report.unfinished);
    let recovered = Recording::open(&out).unwrap();
    assert!(recovered.finished, "the recovered file has its summary");
    assert!(recovered.problems.is_empty(), "{:?}", recovered.problems);
    let kept: Vec<u32> = recovered.contacts.iter().map(|c| c.contact_index).collect();
    assert_eq!(kept, [0, 2, 3]);
    assert_eq!(recovered.meta, open(&bytes).unwrap().meta);
    let summary = mcap::read::Summary::read(&std::fs::read(&out).unwrap()).unwrap();
    assert!(summary.is_some_and(|s| !s.chunk_indexes.is_empty()));
}

#[test]
fn markers_that_disagree_on_the_location_drop_the_contact() {
    use feel_log::{Contact, Header, JointState, Time, encode, schema};
    let mut w = mcap::WriteOptions::new().profile("ros2").create(Cursor::new(Vec::new())).unwrap();
    w.write_metadata(&mcap::records::Metadata {
        name: "feel.session".into(),
        metadata: meta("box1").to_map(),
    })
    .unwrap();
    let js = w
        .add_schema(
            "sensor_msgs/msg/JointState",
            "ros2msg",
            schema::ros2msg_schema("sensor_msgs/msg/JointState").unwrap().as_bytes(),
        )
        .unwrap();
    let cs = w
        .add_schema(
            "feel_msgs/msg/Contact",
            "ros2msg",
            schema::ros2msg_schema("feel_msgs/msg/Contact").unwrap().as_bytes(),
        )
        .unwrap();
    let none = BTreeMap::new();
    let hand = w.add_channel(js, feel_log::HAND_TOPIC, "cdr", &none).unwrap();
    let table = w.add_channel(js, feel_log::TABLE_TOPIC, "cdr", &none).unwrap();
    let contact = w.add_channel(cs, feel_log::CONTACT_TOPIC, "cdr", &none).unwrap();
    let put = |w: &mut mcap::Writer<Cursor<Vec<u8>>>, channel: u16, stamp: u64, data: Vec<u8>| {
        let header = mcap::records::MessageHeader {
            channel_id: channel,
            sequence: 0,
            log_time: stamp,
            publish_time: stamp,
        };
        w.write_to_known_channel(&header, &data).unwrap();
    };
    let marker = |stamp: u64, location: u8, phase: u8| Contact {
        header: Header { stamp: Time::from_nanos(stamp), frame_id: String::new() },
        contact_index: 0,
        location_index: location,
        wrist_yaw_rad: 0.0,
        phase,
        finger_stop: [0; 3],
    };
    for k in 0..SAMPLES as u64 {
        let stamp = k * 20_000_000;
        if k == 0 {
            put(&mut w, contact, stamp, encode(&marker(stamp, 3, Contact::PHASE_START)).unwrap());
        }
        let state = |names: &[&str]| JointState {
            header: Header { stamp: Time::from_nanos(stamp), frame_id: String::new() },
            name: names.iter().map(|s| (*s).to_owned()).collect(),
            position: vec![0.5; names.len()],
            velocity: vec![],
            effort: vec![],
        };
        put(&mut w, hand, stamp, encode(&state(&feel_log::HAND_JOINTS)).unwrap());
        put(&mut w, table, stamp, encode(&state(&feel_log::TABLE_JOINTS)).unwrap());
        if k + 1 == SAMPLES as u64 {
            put(&mut w, contact, stamp, encode(&marker(stamp, 4, Contact::PHASE_END)).unwrap());
        }
    }
    w.finish().unwrap();
    let bytes = w.into_inner().into_inner();
    let recording = open(&bytes).unwrap();
    assert!(recording.contacts.is_empty());
    let problems = recording.problems.join("\n");
    assert!(
        problems.contains("contact 0: starts at location 3 but ends at location 4; dropped"),
        "{problems}"
    );
}

#[test]
fn a_joint_named_twice_is_refused_and_a_file_without_markers_is_a_problem() {
    use feel_log::cdr_read::JointStateView;
    use feel_log::{Header, JointSeries, JointState, Time, encode};
    let state = JointState {
        header: Header { stamp: Time::from_nanos(5), frame_id: String::new() },
        name: vec!["a".into(), "b".into(), "a".into()],
        position: vec![1.0, 2.0, 3.0],
        velocity: vec![],
        effort: vec![],
    };
    let bytes = encode(&state).unwrap();
    let err = JointSeries::default().push(5, &JointStateView::read(&bytes).unwrap()).unwrap_err();
    assert!(matches!(&err, feel_log::SeriesError::NamedTwice { joint, .. } if joint == "a"), "{err}");
    assert!(err.to_string().contains("joint 'a' is named twice"), "{err}");
    // Joint states and no hold markers: not a healthy session.
    let mut writer = SessionWriter::new(
        Cursor::new(Vec::new()),
        Path::new("bare.mcap"),
        &meta("box1"),
        WriterOptions::default(),
    )
    .unwrap();
    for sample in run(0, 0, 0.5).samples {
        writer.write_sample(&sample).unwrap();
    }
    let recording = open(&writer.finish().unwrap().into_inner()).unwrap();
    assert!(recording.contacts.is_empty());
    assert!(
        recording.problems.iter().any(|p| p.contains("no /feel/contact markers")),
        "{:?}",
        recording.problems
    );
}

/// `bytes` with a data end record (CRC 0: not computed) inserted at `at`,
/// the footer's offsets moved past it and its summary CRC and the real data
/// end's CRC cleared, as a tool that rewrites the file consistently would.
fn with_inner_data_end(bytes: &[u8], at: usize) -> Vec<u8> {
    let record = [&[0x0F][..], &4u64.to_le_bytes(), &0u32.to_le_bytes()].concat();
    let mut out = [&bytes[..at], &record, &bytes[at..]].concat();
    let n = out.len();
    let field = |out: &[u8], at: usize| u64::from_le_bytes(out[at..at + 8].try_into().unwrap());
    for offset in [n - 28, n - 20] {
        let moved = field(&out, offset) + 13;
        out[offset..offset + 8].copy_from_slice(&moved.to_le_bytes());
    }
    out[n - 12..n - 8].copy_from_slice(&0u32.to_le_bytes());
    let real = field(&out, n - 28) as usize - 13;
    assert_eq!(out[real], 0x0F, "the data end record before the summary");
    out[real + 9..real + 13].copy_from_slice(&0u32.to_le_bytes());
    out
}

#[test]
fn a_data_end_record_inside_the_data_section_is_read_past() {
    let bytes = good();
    let chunks = chunk_offsets(&bytes);
    let original = open(&bytes).unwrap();
    let inner = chunks[HEAD + 2];
    let rewritten = with_inner_data_end(&bytes, inner);
    let recording = open(&rewritten).unwrap();
    assert_eq!(recording.contacts, original.contacts);
    assert!(recording.finished && recording.problems.is_empty(), "{:?}", recording.problems);
    assert_eq!(recording.notes.len(), 1, "{:?}", recording.notes);
    assert!(recording.notes[0].contains(&format!("offset {inner}")), "{:?}", recording.notes);
    // A recorder's file cut before its end: the data records after the
    // inner data end are read too.
    let cut = &rewritten[..chunks[HEAD + 5] + 13];
    let recording = open(cut).unwrap();
    let kept: Vec<u32> = recording.contacts.iter().map(|c| c.contact_index).collect();
    assert_eq!(kept, [0, 1, 2, 3, 4]);
    assert!(!recording.finished);
}

#[test]
fn a_chunk_that_declares_a_bomb_is_refused_before_anything_is_allocated() {
    let bytes = good();
    let chunk = chunk_offsets(&bytes)[HEAD + 1];
    let mut bomb = bytes.clone();
    // The chunk header's uncompressed size: after the two log times.
    let size = chunk + 9 + 16;
    bomb[size..size + 8].copy_from_slice(&(900u64 << 20).to_le_bytes());
    let recording = open(&bomb).unwrap();
    let kept: Vec<u32> = recording.contacts.iter().map(|c| c.contact_index).collect();
    assert_eq!(kept, [0, 2, 3, 4, 5]);
    let problems = recording.problems.join("\n");
    assert!(problems.contains("decompression bomb") && problems.contains("lost contact 1"), "{problems}");
}

#[test]
fn a_value_outside_its_joints_travel_costs_that_contact_and_is_named() {
    // A finger at 1e6 rad (the BH8's inner links travel 0 to 2.44 rad).
    let runs = [(0, 0, 0.5), (1, 1, 1e6), (2, 2, 0.7)];
    let recording = open(&session(&runs)).unwrap();
    let kept: Vec<u32> = recording.contacts.iter().map(|c| c.contact_index).collect();
    assert_eq!(kept, [0, 2]);
    let problems = recording.problems.join("\n");
    assert!(
        problems.contains("contact 1 (location 1), sample 0: channel f1 (bh_j12_joint of /hand/joint_states) reads 1000000, outside its travel 0.0000…2.4435; dropped"),
        "{problems}"
    );
    // At the travel's ends, and a little past them, values are kept.
    let runs = [(0, 0, 0.0), (1, 1, feel_rig::bh8::INNER_MAX_RAD - 0.2 + 0.05)];
    let recording = open(&session(&runs)).unwrap();
    assert_eq!(recording.contacts.len(), 2, "{:?}", recording.problems);
    // Each built-in hand's joints, by name; no range for the yaw or a lab's joint.
    use feel_rig::{Hand, gripper};
    assert_eq!(Hand::joint_channel_range("gripper_finger_joint1"), Some((0.0, 2.0 * gripper::JAW_MAX_M)));
    assert_eq!(Hand::joint_channel_range("bh_j11_joint"), Some((0.0, std::f64::consts::PI)));
    assert_eq!(Hand::joint_channel_range("table_yaw"), None);
    assert_eq!(Hand::joint_channel_range("index_tip"), None);
}

use feel_fuzz::{mutated, mutation, tally};

proptest::proptest! {
    // 512 cases in every test run; PROPTEST_CASES=N for a longer search.
    #![proptest_config(proptest::prelude::ProptestConfig {
        cases: feel_fuzz::cases(512),
        ..Default::default()
    })]

    /// Messages changed in ways that keep every checksum valid: nothing
    /// panics; a contact whose hold and markers no change touched is kept
    /// exactly; no contact kept holds a value that is not a number or lies
    /// outside its joint's travel.
    #[test]
    fn changed_messages_cost_at_most_the_contacts_they_touch(
        targets in proptest::collection::vec((0.0..1.0f64, mutation()), 1..4)
    ) {
        static GOOD: std::sync::OnceLock<(Vec<u8>, Recording)> = std::sync::OnceLock::new();
        let (bytes, original) = GOOD.get_or_init(|| {
            let bytes = good();
            let original = open(&bytes).unwrap();
            (bytes, original)
        });
        let (rewritten, changed) = mutated(bytes, &targets);
        let changed: Vec<u64> = changed.iter().map(|c| c.log_time).collect();
        let Ok(recording) = open(&rewritten) else {
            tally("mcap", "refused");
            return Ok(());
        };
        let lost = recording.contacts.len() < original.contacts.len();
        tally("mcap", match (changed.is_empty(), lost, recording.problems.is_empty()) {
            (true, _, _) => "unchanged",
            (false, false, true) => "read whole, no problem named",
            (false, true, false) => "contacts dropped and named",
            (false, false, false) => "read whole, a problem named",
            (false, true, true) => "contacts missing without a problem",
        });
        for c in &original.contacts {
            // A sample's table state may be the one before the hold.
            let touched = changed.iter().any(|t| (c.start_nanos.saturating_sub(20_000_000)..=c.end_nanos).contains(t));
            let kept = recording.contacts.iter().find(|k| k.contact_index == c.contact_index);
            if !touched {
                proptest::prop_assert_eq!(kept, Some(c), "problems: {:?}", recording.problems);
            }
        }
        for c in &recording.contacts {
            for row in c.matrix.rows() {
                proptest::prop_assert!(row.iter().all(|v| v.is_finite()), "{row:?}");
                for &f in &row[..3] {
                    proptest::prop_assert!((-0.2..=2.6).contains(&f), "{row:?}");
                }
            }
        }
    }
}

#[test]
fn metadata_only_reads_the_labels_of_a_whole_file_and_nothing_of_a_cut_one() {
    let bytes = good();
    let full = open(&bytes).unwrap();
    let labels = Recording::metadata_only(Path::new("good.mcap"), &bytes).unwrap();
    assert_eq!(labels.meta, full.meta);
    assert!(labels.contacts.is_empty() && !full.contacts.is_empty());
    // A file cut short, or with a record's length damaged, is for the full reader.
    assert!(Recording::metadata_only(Path::new("cut.mcap"), &bytes[..bytes.len() / 2]).is_none());
    let mut damaged = bytes.clone();
    let at = chunk_offsets(&bytes)[1] + 1;
    damaged[at..at + 8].copy_from_slice(&u64::MAX.to_le_bytes());
    assert!(Recording::metadata_only(Path::new("damaged.mcap"), &damaged).is_none());
}
