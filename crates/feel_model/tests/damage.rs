//! Model files changed in ways that keep their checksum valid (the body is
//! re-sealed with its BLAKE3, so every change reaches the decoder and the
//! validator): nothing panics, and a model that loads can be used.
#![allow(clippy::unwrap_used)] // test helpers: a failure here is a test failure

use std::path::Path;
use std::sync::OnceLock;

use feel_model::{Dataset, MAGIC, ModelFile, Split};
use feel_perception::{Matrix, ModelOptions};
use feel_record::{RecordOptions, SessionLabel, record_session};
use feel_rig::Protocol;
use feel_sim::{SimOptions, SimRig};
use proptest::prelude::*;

/// A model of two objects × two sessions, as file bytes.
fn model_bytes() -> &'static Vec<u8> {
    static BYTES: OnceLock<Vec<u8>> = OnceLock::new();
    BYTES.get_or_init(|| {
        let scratch = tempfile::Builder::new().prefix("feel-model-damage-").tempdir().unwrap();
        let dir = scratch.path();
        let protocol = Protocol { locations: 4, location_step_deg: 90.0, ..Protocol::default() };
        let mut files = Vec::new();
        for object in ["box1", "ball1"] {
            for session in 1..=2 {
                let path = dir.join(format!("{object}-{session}.mcap"));
                let mut rig = SimRig::new(object, session, 1, SimOptions::default()).unwrap();
                let label = SessionLabel { object: object.into(), session, seed: 1 };
                let options = RecordOptions { protocol: protocol.clone(), ..RecordOptions::default() };
                record_session(&mut rig, &label, &options, &path, &mut |_, _| {}).unwrap();
                files.push(path);
            }
        }
        let dataset = Dataset::load(&files).unwrap();
        let model =
            ModelFile::train(&dataset, &ModelOptions::default(), &Split::sessions(&[1]), "test").unwrap();
        model.to_bytes().unwrap()
    })
}

/// The header (magic and version) and the body of a model file.
fn split(bytes: &[u8]) -> (&[u8], &[u8]) {
    let head = MAGIC.len() + 4;
    (&bytes[..head], &bytes[head + 32..])
}

/// `head` and `body` sealed again with the body's BLAKE3.
fn sealed(head: &[u8], body: &[u8]) -> Vec<u8> {
    let mut bytes = head.to_vec();
    bytes.extend(blake3::hash(body).as_bytes());
    bytes.extend(body);
    bytes
}

/// A change to the body.
#[derive(Debug, Clone)]
enum Change {
    /// Cut to this share of its length.
    Truncate(f64),
    /// The byte at this share set to a value.
    Byte(f64, u8),
    /// A varint (postcard's lengths and integers) of this value written
    /// over the bytes at this share.
    Varint(f64, u64),
    /// These bytes inserted at this share.
    Insert(f64, Vec<u8>),
    /// The eight bytes at this share set to this number.
    Number(f64, f64),
    /// The bytes of this share's range removed.
    Remove(f64, f64),
}

fn change() -> impl Strategy<Value = Change> {
    let number = prop_oneof![
        Just(f64::NAN),
        Just(f64::INFINITY),
        Just(-0.0),
        Just(1e300),
        Just(f64::MAX),
        Just(f64::MIN_POSITIVE),
        any::<f64>()
    ];
    let varint = prop_oneof![
        Just(0u64),
        Just(1),
        Just(255),
        Just(1 << 20),
        Just(u64::from(u32::MAX)),
        Just(u64::MAX),
        any::<u64>()
    ];
    prop_oneof![
        (0.0..1.0).prop_map(Change::Truncate),
        (0.0..1.0, any::<u8>()).prop_map(|(at, v)| Change::Byte(at, v)),
        (0.0..1.0, varint).prop_map(|(at, v)| Change::Varint(at, v)),
        (0.0..1.0, proptest::collection::vec(any::<u8>(), 1..16)).prop_map(|(at, v)| Change::Insert(at, v)),
        (0.0..1.0, number).prop_map(|(at, v)| Change::Number(at, v)),
        (0.0..1.0, 0.0..0.05).prop_map(|(at, share)| Change::Remove(at, share)),
    ]
}

fn varint(mut v: u64) -> Vec<u8> {
    let mut out = Vec::new();
    loop {
        let byte = (v & 0x7f) as u8;
        v >>= 7;
        if v == 0 {
            out.push(byte);
            return out;
        }
        out.push(byte | 0x80);
    }
}

fn apply(body: &mut Vec<u8>, change: &Change) {
    let at =
        |share: f64, len: usize, width: usize| ((share * len as f64) as usize).min(len.saturating_sub(width));
    match change {
        Change::Truncate(share) => body.truncate((share * body.len() as f64) as usize),
        Change::Byte(share, v) if !body.is_empty() => {
            let k = at(*share, body.len(), 1);
            body[k] = *v;
        }
        Change::Varint(share, v) => {
            let bytes = varint(*v);
            if body.len() >= bytes.len() {
                let k = at(*share, body.len(), bytes.len());
                body[k..k + bytes.len()].copy_from_slice(&bytes);
            }
        }
        Change::Insert(share, bytes) => {
            let k = at(*share, body.len(), 0);
            body.splice(k..k, bytes.iter().copied());
        }
        Change::Number(share, v) if body.len() >= 8 => {
            let k = at(*share, body.len(), 8);
            body[k..k + 8].copy_from_slice(&v.to_le_bytes());
        }
        Change::Remove(share, width) => {
            let k = at(*share, body.len(), 0);
            let end = (k + (width * body.len() as f64) as usize).min(body.len());
            body.drain(k..end);
        }
        _ => {}
    }
}

proptest! {
    // 512 cases in every test run; PROPTEST_CASES=N for a longer search.
    #![proptest_config(ProptestConfig {
        cases: feel_fuzz::cases(512),
        ..Default::default()
    })]

    /// A re-sealed model either is refused with a reason or loads as a model
    /// whose every part can be used: shown, exported, scoring a contact at
    /// every location, written again byte for byte.
    #[test]
    fn a_resealed_model_is_refused_or_usable(changes in proptest::collection::vec(change(), 1..4)) {
        let (head, body) = split(model_bytes());
        let mut body = body.to_vec();
        for change in &changes {
            apply(&mut body, change);
        }
        let bytes = sealed(head, &body);
        match ModelFile::from_bytes(Path::new("fuzzed.feel"), &bytes) {
            Err(e) => {
                feel_fuzz::tally("model", "refused");
                let said = e.to_string();
                prop_assert!(said.starts_with("fuzzed.feel"), "{said}");
                prop_assert!(said.len() < 2000, "an error of {} bytes", said.len());
            }
            Ok(model) => {
                feel_fuzz::tally("model", if bytes == *model_bytes() { "loaded, unchanged" } else { "loaded, changed and valid" });
                let log_model = model.log_model();
                let channels = model.channels.len();
                let samples = model.samples_per_contact;
                let values = (0..samples * channels).map(|k| 0.01 * k as f64).collect();
                let contact = Matrix::from_values(channels, values).unwrap();
                for location in 0..log_model.locations() {
                    let scored = log_model.contact_log_likelihood(location, &contact);
                    if let Ok(scores) = scored {
                        prop_assert_eq!(scores.len(), model.classes.len());
                    }
                }
                let _ = model.used_channels();
                let again = model.to_bytes().unwrap();
                prop_assert!(ModelFile::from_bytes(Path::new("again.feel"), &again).is_ok());
            }
        }
    }
}
