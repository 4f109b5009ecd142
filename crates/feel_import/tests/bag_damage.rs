//! Bags whose messages are changed in ways that keep every checksum valid
//! (an MCAP bag written again by the mcap crate; a SQLite bag's rows
//! changed): the import never panics; it refuses the bag naming it, or keeps
//! contacts that hold only finite values, each hold no change touched
//! exactly as it was.
#![allow(clippy::unwrap_used)] // test helpers: a failure here is a test failure

use std::path::PathBuf;
use std::sync::OnceLock;

use feel_fuzz::{mutated, mutation, tally};
use feel_import::bag::Bag;
use feel_import::rosbag::{RosbagOptions, import_bag};
use feel_import::session::ImportedContact;
use feel_record::{RecordOptions, SessionLabel, record_session};
use feel_rig::Protocol;
use feel_sim::{SimOptions, SimRig};
use proptest::prelude::*;

/// This test's own new folder, removed when the test's thread ends.
fn folder() -> PathBuf {
    std::thread_local! {
        static DIR: tempfile::TempDir =
            tempfile::Builder::new().prefix("feel-bag-damage-").tempdir().unwrap();
    }
    DIR.with(|dir| dir.path().to_path_buf())
}

fn options() -> RosbagOptions {
    RosbagOptions { locations: 6, step_deg: 60.0, ..RosbagOptions::default() }
}

/// A six-contact session as bag bytes, and what its import gives.
fn original() -> &'static (Vec<u8>, Vec<ImportedContact>) {
    static ORIGINAL: OnceLock<(Vec<u8>, Vec<ImportedContact>)> = OnceLock::new();
    ORIGINAL.get_or_init(|| {
        let path = folder().join("original.mcap");
        let protocol = Protocol { locations: 6, location_step_deg: 60.0, ..Protocol::default() };
        let mut rig = SimRig::new("box1", 1, 1, SimOptions::default()).unwrap();
        let label = SessionLabel { object: "box1".into(), session: 1, seed: 1 };
        let options = RecordOptions { protocol, ..RecordOptions::default() };
        record_session(&mut rig, &label, &options, &path, &mut |_, _| {}).unwrap();
        let contacts = import_bag(&Bag::open(&path).unwrap(), &self::options()).unwrap().session.contacts;
        assert_eq!(contacts.len(), 6);
        (std::fs::read(&path).unwrap(), contacts)
    })
}

/// A fresh file for one case.
fn case_path(extension: &str) -> PathBuf {
    use std::sync::atomic::{AtomicUsize, Ordering};
    static CASE: AtomicUsize = AtomicUsize::new(0);
    folder().join(format!("case-{}.{extension}", CASE.fetch_add(1, Ordering::Relaxed)))
}

/// Imports the changed bag at `path` (then removes it) and checks what it
/// gives against the original.
fn check(path: &std::path::Path, changed: &[feel_fuzz::Changed], reader: &str) -> Result<(), TestCaseError> {
    let (_, contacts) = original();
    // A changed message may have moved: its log time and its new stamp.
    let changed: Vec<u64> = changed.iter().flat_map(feel_fuzz::Changed::times).collect();
    let imported = Bag::open(path).and_then(|bag| import_bag(&bag, &options()));
    std::fs::remove_file(path).unwrap();
    match imported {
        Err(e) => {
            let said = e.to_string();
            // Grouped by reason: the text after the file, numbers left out.
            let file = path.file_name().unwrap().to_string_lossy();
            let reason = said.split_once(file.as_ref()).map_or(said.as_str(), |(_, r)| r);
            let reason: String = reason.chars().filter(|c| !c.is_ascii_digit()).take(90).collect();
            tally(reader, &format!("refused:{reason}"));
            prop_assert!(said.contains("case-"), "{said}");
        }
        Ok(import) => {
            let kept = import.session.contacts.len();
            tally(
                reader,
                match (changed.is_empty(), kept == contacts.len(), import.skipped.is_empty()) {
                    (true, _, _) => "unchanged",
                    (false, true, true) => "imported whole, nothing said",
                    (false, true, false) => "imported whole, a part skipped and named",
                    (false, false, false) => "contacts skipped and named",
                    (false, false, true) => "contacts missing without a word",
                },
            );
            for c in &import.session.contacts {
                prop_assert!(c.matrix.values().iter().all(|v| v.is_finite()));
            }
            for c in contacts {
                let (first, last) = (c.stamps_nanos[0], *c.stamps_nanos.last().unwrap());
                // A hold reads the table state before it, and its markers sit at its ends.
                let touched = changed
                    .iter()
                    .any(|t| (first.saturating_sub(100_000_000)..=last + 100_000_000).contains(t));
                if !touched {
                    // Kept contacts are numbered in order: compare all but the number.
                    let kept = import.session.contacts.iter().find(|k| k.stamps_nanos == c.stamps_nanos);
                    let kept = kept.map(|k| ImportedContact { index: c.index, ..k.clone() });
                    prop_assert_eq!(kept.as_ref(), Some(c), "skipped: {:?}", import.skipped);
                }
            }
        }
    }
    Ok(())
}

proptest::proptest! {
    // 256 cases in every test run; PROPTEST_CASES=N for a longer search.
    #![proptest_config(proptest::prelude::ProptestConfig { cases: feel_fuzz::cases(256), ..Default::default() })]

    #[test]
    fn changed_messages_cost_at_most_the_contacts_they_touch(
        targets in proptest::collection::vec((0.0..1.0f64, mutation()), 1..4)
    ) {
        let (bytes, _) = original();
        let (rewritten, changed) = mutated(bytes, &targets);
        let path = case_path("mcap");
        std::fs::write(&path, &rewritten).unwrap();
        check(&path, &changed, "bag")?;
    }

    #[test]
    fn changed_rows_of_a_sqlite_bag_cost_at_most_the_contacts_they_touch(
        targets in proptest::collection::vec((0.0..1.0f64, mutation()), 1..4)
    ) {
        let (bytes, _) = original();
        let mut rows: Vec<(u64, Vec<u8>)> = Vec::new();
        let mut topics: Vec<(String, String)> = Vec::new();
        let mut topic_of: Vec<usize> = Vec::new();
        for message in mcap::MessageStream::new(bytes).unwrap() {
            let message = message.unwrap();
            let name = (message.channel.topic.clone(), message.channel.schema.as_ref().map_or(String::new(), |s| s.name.clone()));
            let t = topics.iter().position(|t| *t == name).unwrap_or_else(|| { topics.push(name); topics.len() - 1 });
            topic_of.push(t);
            rows.push((message.log_time, message.data.to_vec()));
        }
        let changed = feel_fuzz::change_messages(&mut rows, &targets);
        let path = case_path("db3");
        let mut db = rusqlite::Connection::open(&path).unwrap();
        let db = db.transaction().unwrap();
        db.execute_batch(
            "CREATE TABLE topics (id INTEGER PRIMARY KEY, name TEXT, type TEXT, serialization_format TEXT, offered_qos_profiles TEXT);
             CREATE TABLE messages (id INTEGER PRIMARY KEY, topic_id INTEGER, timestamp INTEGER, data BLOB);",
        ).unwrap();
        for (i, (name, type_name)) in topics.iter().enumerate() {
            db.execute("INSERT INTO topics VALUES (?1, ?2, ?3, 'cdr', '')", rusqlite::params![i as i64 + 1, name, type_name]).unwrap();
        }
        for ((time, data), t) in rows.iter().zip(&topic_of) {
            db.execute("INSERT INTO messages (topic_id, timestamp, data) VALUES (?1, ?2, ?3)", rusqlite::params![*t as i64 + 1, *time as i64, data]).unwrap();
        }
        db.commit().unwrap();
        check(&path, &changed, "sqlite bag")?;
    }
}
