//! Structure-aware changes to MCAP files, for the readers' fuzz tests
//! (recordings in `feel_log`, bags in `feel_import`): a file's messages are
//! changed and the file written again by the mcap crate, so every CRC and
//! index is valid and each change reaches the reader's decoding.
//!
//! With `FEEL_FUZZ_TALLY=FILE`, [`tally`] appends each case's outcome to
//! FILE, for counting what a fuzz run found.
#![allow(clippy::unwrap_used, clippy::missing_panics_doc)] // test support: a failure here is a test failure

use std::io::Cursor;

use proptest::prelude::*;

/// A change to one message's bytes.
#[derive(Debug, Clone)]
pub enum Mutation {
    /// Cut to this share of its length.
    Truncate(f64),
    /// This byte (at this share of the length) set to a value.
    Byte(f64, u8),
    /// The eight bytes at this share of the length set to this number.
    Number(f64, f64),
}

/// Any [`Mutation`], numbers weighted to the ones readers get wrong (NaN,
/// infinities, values far outside any joint's travel).
pub fn mutation() -> impl Strategy<Value = Mutation> {
    let number = prop_oneof![
        Just(f64::NAN),
        Just(f64::INFINITY),
        Just(1e6),
        Just(-1e300),
        Just(f64::MAX),
        any::<f64>()
    ];
    prop_oneof![
        (0.0..1.0).prop_map(Mutation::Truncate),
        (0.0..1.0, any::<u8>()).prop_map(|(at, v)| Mutation::Byte(at, v)),
        (0.0..1.0, number).prop_map(|(at, v)| Mutation::Number(at, v)),
    ]
}

/// A message [`mutated`] changed.
#[derive(Debug, Clone)]
pub struct Changed {
    /// Its log time, ns.
    pub log_time: u64,
    /// Its bytes, as changed.
    pub data: Vec<u8>,
}

impl Changed {
    /// The times the message may now stand at: its log time and, if its
    /// bytes still hold one, its header stamp (a ROS 2 message's first
    /// field after the CDR encapsulation).
    pub fn times(&self) -> Vec<u64> {
        let mut times = vec![self.log_time];
        if let (Some(sec), Some(nsec)) = (self.data.get(4..8), self.data.get(8..12)) {
            let sec = i32::from_le_bytes(sec.try_into().unwrap());
            let nsec = u32::from_le_bytes(nsec.try_into().unwrap());
            if sec >= 0 {
                times.push(sec as u64 * 1_000_000_000 + u64::from(nsec));
            }
        }
        times
    }
}

/// `bytes` written again by the mcap crate (every CRC and index valid) with
/// the messages at `targets` (shares of the message count) changed; the
/// changed ones.
pub fn mutated(bytes: &[u8], targets: &[(f64, Mutation)]) -> (Vec<u8>, Vec<Changed>) {
    let messages: Vec<_> = mcap::MessageStream::new(bytes).unwrap().map(Result::unwrap).collect();
    let mut writer = mcap::WriteOptions::new().profile("ros2").create(Cursor::new(Vec::new())).unwrap();
    for record in mcap::read::LinearReader::new(bytes).unwrap() {
        if let mcap::records::Record::Metadata(m) = record.unwrap() {
            writer.write_metadata(&m).unwrap();
        }
    }
    let mut datas: Vec<(u64, Vec<u8>)> = messages.iter().map(|m| (m.log_time, m.data.to_vec())).collect();
    let changed = change_messages(&mut datas, targets);
    for (message, (_, data)) in messages.into_iter().zip(datas) {
        let mut message = message;
        message.data = std::borrow::Cow::Owned(data);
        writer.write(&message).unwrap();
    }
    writer.finish().unwrap();
    (writer.into_inner().into_inner(), changed)
}

/// Changes the messages (log time, bytes) at `targets` (shares of their
/// count); returns the changed ones. What [`mutated`] does inside an MCAP
/// file, for messages kept elsewhere (a SQLite bag's rows).
pub fn change_messages(messages: &mut [(u64, Vec<u8>)], targets: &[(f64, Mutation)]) -> Vec<Changed> {
    let picked: Vec<(usize, &Mutation)> = targets
        .iter()
        .map(|(at, m)| (((*at * messages.len() as f64) as usize).min(messages.len() - 1), m))
        .collect();
    let mut changed = Vec::new();
    for (i, (log_time, data)) in messages.iter_mut().enumerate() {
        let original = data.clone();
        for (_, m) in picked.iter().filter(|(p, _)| *p == i) {
            let at = |share: f64, width: usize| {
                ((share * data.len() as f64) as usize).min(data.len().saturating_sub(width))
            };
            match *m {
                Mutation::Truncate(share) => data.truncate((share * data.len() as f64) as usize),
                Mutation::Byte(share, v) if !data.is_empty() => {
                    let k = at(*share, 1);
                    data[k] = *v;
                }
                Mutation::Number(share, v) if data.len() >= 8 => {
                    let k = at(*share, 8);
                    data[k..k + 8].copy_from_slice(&v.to_le_bytes());
                }
                _ => {}
            }
        }
        if *data != original {
            changed.push(Changed { log_time: *log_time, data: data.clone() });
        }
    }
    changed
}

/// Appends `reader\toutcome` to the file `FEEL_FUZZ_TALLY` names, if set.
pub fn tally(reader: &str, outcome: &str) {
    if let Ok(path) = std::env::var("FEEL_FUZZ_TALLY") {
        use std::io::Write;
        let mut file = std::fs::OpenOptions::new().create(true).append(true).open(path).unwrap();
        // One write per line: tests on other threads append to the same file.
        file.write_all(format!("{reader}\t{outcome}\n").as_bytes()).unwrap();
    }
}

/// Cases per fuzz test: `PROPTEST_CASES`, else `default`.
pub fn cases(default: u32) -> u32 {
    std::env::var("PROPTEST_CASES").ok().and_then(|n| n.parse().ok()).unwrap_or(default)
}
