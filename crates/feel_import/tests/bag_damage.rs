//! Bags whose messages are changed in ways that keep every checksum valid
//! (written again by the mcap crate): the import never panics; it refuses
//! the bag naming it, or keeps contacts that hold only finite values, each
//! hold no change touched exactly as it was.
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

fn folder() -> PathBuf {
    let dir = std::env::temp_dir().join(format!("feel-bag-damage-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir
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

proptest::proptest! {
    // 256 cases in every test run; PROPTEST_CASES=N for a longer search.
    #![proptest_config(proptest::prelude::ProptestConfig { cases: feel_fuzz::cases(256), ..Default::default() })]

    #[test]
    fn changed_messages_cost_at_most_the_contacts_they_touch(
        targets in proptest::collection::vec((0.0..1.0f64, mutation()), 1..4)
    ) {
        use std::sync::atomic::{AtomicUsize, Ordering};
        static CASE: AtomicUsize = AtomicUsize::new(0);
        let (bytes, contacts) = original();
        let (rewritten, changed) = mutated(bytes, &targets);
        // A changed message may have moved: its log time and its new stamp.
        let changed: Vec<u64> = changed.iter().flat_map(feel_fuzz::Changed::times).collect();
        let path = folder().join(format!("case-{}.mcap", CASE.fetch_add(1, Ordering::Relaxed)));
        std::fs::write(&path, &rewritten).unwrap();
        let imported = Bag::open(&path).and_then(|bag| import_bag(&bag, &options()));
        std::fs::remove_file(&path).unwrap();
        match imported {
            Err(e) => {
                let said = e.to_string();
                // Grouped by reason: the text after the file, numbers left out.
                let reason = said.split_once(".mcap").map_or(said.as_str(), |(_, r)| r);
                let reason: String = reason.chars().filter(|c| !c.is_ascii_digit()).take(90).collect();
                tally("bag", &format!("refused:{reason}"));
                proptest::prop_assert!(said.contains("case-"), "{said}");
            }
            Ok(import) => {
                let kept = import.session.contacts.len();
                tally("bag", match (changed.is_empty(), kept == contacts.len(), import.skipped.is_empty()) {
                    (true, _, _) => "unchanged",
                    (false, true, true) => "imported whole, nothing said",
                    (false, true, false) => "imported whole, a part skipped and named",
                    (false, false, false) => "contacts skipped and named",
                    (false, false, true) => "contacts missing without a word",
                });
                for c in &import.session.contacts {
                    proptest::prop_assert!(c.matrix.values().iter().all(|v| v.is_finite()));
                }
                for c in contacts {
                    let (first, last) = (c.stamps_nanos[0], *c.stamps_nanos.last().unwrap());
                    // A hold reads the table state before it, and its markers sit at its ends.
                    let touched = changed.iter().any(|t| (first.saturating_sub(100_000_000)..=last + 100_000_000).contains(t));
                    if !touched {
                        // Kept contacts are numbered in order: compare all but the number.
                        let kept = import.session.contacts.iter().find(|k| k.stamps_nanos == c.stamps_nanos);
                        let kept = kept.map(|k| ImportedContact { index: c.index, ..k.clone() });
                        proptest::prop_assert_eq!(kept.as_ref(), Some(c), "skipped: {:?}", import.skipped);
                    }
                }
            }
        }
    }
}
