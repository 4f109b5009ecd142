//! The model file: deterministic, versioned, and refused when it does not fit.
#![allow(clippy::unwrap_used)] // test helpers: a failure here is a test failure

use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use feel_model::{Dataset, FORMAT_VERSION, MAGIC, ModelError, ModelFile, Split, expand_inputs};
use feel_perception::{ModelKind, ModelOptions};
use feel_record::{RecordOptions, SessionLabel, record_session};
use feel_rig::Protocol;
use feel_sim::{SimOptions, SimRig};

/// This test's own new folder, removed when the test's thread ends.
fn scratch() -> PathBuf {
    std::thread_local! {
        static DIR: tempfile::TempDir =
            tempfile::Builder::new().prefix("feel-model-tests-").tempdir().unwrap();
    }
    DIR.with(|dir| dir.path().to_path_buf())
}

fn write(dir: &Path, object: &str, session: u32, protocol: Protocol) -> PathBuf {
    let path = dir.join(format!("{object}-{session}-{}.mcap", protocol.locations));
    let mut rig = SimRig::new(object, session, 1, SimOptions::default()).unwrap();
    let label = SessionLabel { object: object.into(), session, seed: 1 };
    let options = RecordOptions { protocol, ..RecordOptions::default() };
    record_session(&mut rig, &label, &options, &path, &mut |_, _| {}).unwrap();
    path
}

/// Two objects × three sessions, recorded once for all tests.
fn recordings() -> &'static Vec<PathBuf> {
    static FILES: OnceLock<Vec<PathBuf>> = OnceLock::new();
    FILES.get_or_init(|| {
        let dir = scratch().join("set");
        std::fs::create_dir_all(&dir).unwrap();
        let mut files = Vec::new();
        for object in ["box1", "ball1"] {
            for session in 1..=3 {
                files.push(write(&dir, object, session, Protocol::default()));
            }
        }
        files
    })
}

fn trained() -> ModelFile {
    let dataset = Dataset::load(recordings()).unwrap();
    ModelFile::train(&dataset, &ModelOptions::default(), &Split::sessions(&[1, 2]), "test").unwrap()
}

#[test]
fn classes_follow_the_paper_order_and_inputs_are_hashed() {
    let model = trained();
    assert_eq!(model.classes, ["ball1", "box1"]);
    assert_eq!(model.inputs.len(), 6);
    assert_eq!(model.inputs.iter().filter(|i| i.trained).count(), 4);
    let first = &model.inputs[0];
    let bytes = std::fs::read(&first.path).unwrap();
    assert_eq!(first.blake3, feel_model::blake3_hex(&bytes));
    assert_eq!(first.blake3.len(), 64);
}

#[test]
fn training_twice_gives_identical_bytes_and_it_round_trips() {
    let (a, b) = (trained().to_bytes().unwrap(), trained().to_bytes().unwrap());
    assert_eq!(a, b);
    let path = scratch().join("model.feel");
    trained().save(&path).unwrap();
    assert_eq!(std::fs::read(&path).unwrap(), a);
    assert_eq!(ModelFile::load(&path).unwrap(), trained());
}

#[test]
fn input_order_does_not_change_the_model() {
    let mut reversed = recordings().clone();
    reversed.reverse();
    let dataset = Dataset::load(&reversed).unwrap();
    let model =
        ModelFile::train(&dataset, &ModelOptions::default(), &Split::sessions(&[2, 1]), "test").unwrap();
    assert_eq!(model.to_bytes().unwrap(), trained().to_bytes().unwrap());
}

#[test]
fn another_format_version_is_refused_by_name() {
    let mut bytes = trained().to_bytes().unwrap();
    bytes[MAGIC.len()..MAGIC.len() + 4].copy_from_slice(&(FORMAT_VERSION + 1).to_le_bytes());
    let err = ModelFile::from_bytes(Path::new("old.feel"), &bytes).unwrap_err().to_string();
    assert!(err.contains("old.feel") && err.contains(&format!("version {}", FORMAT_VERSION + 1)), "{err}");
}

#[test]
fn damaged_or_foreign_files_are_refused() {
    let bytes = trained().to_bytes().unwrap();
    let err = ModelFile::from_bytes(Path::new("m.feel"), &bytes[..bytes.len() / 2]).unwrap_err();
    assert!(err.to_string().contains("damaged"), "{err}");
    let err = ModelFile::from_bytes(Path::new("m.feel"), b"PK\x03\x04 a zip file").unwrap_err();
    assert!(err.to_string().contains("not a feel model file"), "{err}");
    assert!(matches!(ModelFile::load(Path::new("/no/such/model.feel")), Err(ModelError::Io { .. })));
}

#[test]
fn recordings_with_another_protocol_do_not_fit() {
    let other = write(
        &scratch(),
        "box1",
        9,
        Protocol { locations: 15, location_step_deg: 24.0, ..Protocol::default() },
    );
    let dataset = Dataset::load(&[other]).unwrap();
    let err = trained().check_fits(&dataset).unwrap_err().to_string();
    assert!(err.contains("30 locations") && err.contains("15"), "{err}");
    // Mixing protocols in one data set is refused when loading.
    let mut mixed = recordings().clone();
    mixed.push(write(
        &scratch(),
        "ball1",
        9,
        Protocol { locations: 15, location_step_deg: 24.0, ..Protocol::default() },
    ));
    let err = Dataset::load(&mixed).unwrap_err().to_string();
    assert!(err.contains("15 locations"), "{err}");
}

#[test]
fn unknown_objects_and_missing_sessions_are_named() {
    let dataset = Dataset::load(recordings()).unwrap();
    let err = ModelFile::train(&dataset, &ModelOptions::default(), &Split::sessions(&[7]), "t").unwrap_err();
    assert!(err.to_string().contains("session(s) 7"), "{err}");
    // A model of ball1 only (the last three files) cannot score box1.
    let ball_only = Dataset::load(&expand_inputs(&recordings()[3..]).unwrap()).unwrap();
    let model = ModelFile::train(&ball_only, &ModelOptions::default(), &Split::sessions(&[1]), "t").unwrap();
    let err = model.check_fits(&dataset).unwrap_err().to_string();
    assert!(err.contains("'box1'"), "{err}");
}

#[test]
fn options_are_stored_in_the_file() {
    let dataset = Dataset::load(recordings()).unwrap();
    let options =
        ModelOptions { bins: 17, channels: vec![0, 2], kind: ModelKind::Pooled, ..ModelOptions::default() };
    let model = ModelFile::train(&dataset, &options, &Split::sessions(&[1]), "t").unwrap();
    let back = ModelFile::from_bytes(Path::new("m"), &model.to_bytes().unwrap()).unwrap();
    assert_eq!(back.histograms.options, options);
    assert_eq!(back.histograms.edges.len(), 2);
}

#[test]
fn every_byte_flip_is_refused() {
    let bytes = trained().to_bytes().unwrap();
    let path = Path::new("flipped.feel");
    // 300 positions spread over the whole file, each byte changed.
    for k in 0..300 {
        let at = (k * 7919) % bytes.len();
        let mut damaged = bytes.clone();
        damaged[at] ^= 0x5a;
        let err =
            ModelFile::from_bytes(path, &damaged).err().unwrap_or_else(|| panic!("flip at {at} loaded"));
        assert!(err.to_string().contains("flipped.feel"), "{err}");
    }
}

#[test]
fn an_inconsistent_model_is_refused_when_it_loads() {
    let good = trained();
    let resealed =
        |model: &ModelFile| ModelFile::from_bytes(Path::new("odd.feel"), &model.to_bytes().unwrap());
    let mut model = good.clone();
    model.histograms.edges[1].bins = 7;
    let err = resealed(&model).unwrap_err().to_string();
    assert!(err.contains("odd.feel") && err.contains("channel 1: 7 bins"), "{err}");
    let mut model = good.clone();
    model.inputs[0].blake3 = "abc".into();
    let err = resealed(&model).unwrap_err().to_string();
    assert!(err.contains("is 'abc', not 64 hex digits"), "{err}");
    let mut model = good.clone();
    model.histograms.counts.pop();
    assert!(resealed(&model).unwrap_err().to_string().contains("counts"));
    let mut model = good.clone();
    model.classes.push("teapot".into());
    assert!(resealed(&model).unwrap_err().to_string().contains("class names"));
    // A class named with a megabyte, or twice.
    let mut model = good.clone();
    model.classes[0] = "a".repeat(1 << 20);
    let err = resealed(&model).unwrap_err().to_string();
    assert!(err.contains("is not an object label") && err.len() < 400, "{}", feel_log::prefix(&err, 400));
    let mut model = good.clone();
    model.classes[1] = model.classes[0].clone();
    let err = resealed(&model).unwrap_err().to_string();
    assert!(err.contains("is named twice"), "{err}");
    // 100,000 copies of one input are refused on load, before any is read
    // (a path that does not exist would be an I/O error if it were).
    let mut model = good.clone();
    let mut copy = model.inputs[0].clone();
    copy.path = "/nonexistent/session.mcap".into();
    model.inputs = vec![copy; 100_000];
    let err = resealed(&model).unwrap_err().to_string();
    assert!(err.contains("input /nonexistent/session.mcap is named twice"), "{err}");
    // Distinct paths, one recording: its hash twice; one session under two hashes.
    let mut model = good.clone();
    let mut twin = model.inputs[0].clone();
    twin.path.push_str(".copy");
    model.inputs.push(twin.clone());
    let err = resealed(&model).unwrap_err().to_string();
    assert!(err.contains(".copy has the BLAKE3 of an input before it"), "{err}");
    let mut model = good.clone();
    twin.blake3 = "0".repeat(64);
    model.inputs.push(twin);
    let err = resealed(&model).unwrap_err().to_string();
    assert!(err.contains("like an input before it"), "{err}");
    let mut model = good.clone();
    model.inputs = vec![model.inputs[0].clone(); 100_001];
    let err = resealed(&model).unwrap_err().to_string();
    assert!(err.contains("100001 inputs, more than a model holds (100000)"), "{err}");
    let mut model = good;
    model.inputs[0].path = "p".repeat(5000);
    let err = resealed(&model).unwrap_err().to_string();
    assert!(err.contains("5000 bytes long") && err.len() < 400, "{}", feel_log::prefix(&err, 400));
}

#[test]
fn the_same_recording_twice_is_refused_by_name() {
    let first = &recordings()[0];
    let copy = scratch().join("copy-of-first.mcap");
    std::fs::copy(first, &copy).unwrap();
    for files in [vec![first.clone(), first.clone()], vec![first.clone(), copy.clone()]] {
        let err = Dataset::load(&files).unwrap_err().to_string();
        assert!(err.contains(&first.display().to_string()) && err.contains("same recording"), "{err}");
    }
    let err = Dataset::load(&[first.clone(), copy.clone()]).unwrap_err().to_string();
    assert!(err.contains("copy-of-first.mcap"), "{err}");
    // Another recording under the same object and session: which one a
    // split or a model's inputs mean would be ambiguous.
    let meta = feel_log::Recording::open(first).unwrap().meta;
    let again = scratch().join("same-session-seed-2.mcap");
    let mut rig = SimRig::new(&meta.object, meta.session, 2, SimOptions::default()).unwrap();
    let label = SessionLabel { object: meta.object.clone(), session: meta.session, seed: 2 };
    record_session(&mut rig, &label, &RecordOptions::default(), &again, &mut |_, _| {}).unwrap();
    let err = Dataset::load(&[first.clone(), again]).unwrap_err().to_string();
    assert!(
        err.contains("same-session-seed-2.mcap")
            && err.contains("each recording needs its own session number"),
        "{err}"
    );
}

#[test]
fn options_beyond_their_bounds_are_refused() {
    for options in [
        ModelOptions { bins: 10_000_000_000, ..ModelOptions::default() },
        ModelOptions { bins: 0, ..ModelOptions::default() },
        ModelOptions {
            smoothing: Some(feel_perception::Smoothing { sigma_bins: 1.0, half_width: 1_000_000_000_000 }),
            ..ModelOptions::default()
        },
    ] {
        assert!(options.validate().is_err(), "{options:?}");
    }
}

/// A model file of format `version` around `body`.
fn file_of_version(version: u32, body: Vec<u8>) -> Vec<u8> {
    let mut bytes = MAGIC.to_vec();
    bytes.extend(version.to_le_bytes());
    bytes.extend(blake3::hash(&body).as_bytes());
    bytes.extend(body);
    bytes
}

#[test]
fn a_version_2_file_still_loads_and_a_model_records_its_protocol_and_rates() {
    let model = trained();
    assert_eq!((model.location_step_deg, model.training_rates_hz.clone()), (12.0, vec![50]));
    assert!(model.check_protocol(&Protocol::default()).is_ok());
    let other = Protocol { location_step_deg: 10.0, ..Protocol::default() };
    let err = model.check_protocol(&other).unwrap_err().to_string();
    assert!(err.contains("30 locations 12° apart") && err.contains("30 locations 10° apart"), "{err}");
    // The same data at another rate is warned about; at its own, not.
    let dataset = Dataset::load(recordings()).unwrap();
    assert_eq!(model.rate_warning(&dataset, |_| true), None);
    let warning = model.rate_warning_for(&[100]).unwrap();
    assert!(warning.contains("trained on joint states at 50 Hz") && warning.contains("100 Hz"), "{warning}");
    // Version 2: the same body without the step and the rates (postcard
    // encodes a struct as its fields in order, as this tuple does).
    let body = postcard::to_stdvec(&(
        &model.feel_version,
        &model.classes,
        &model.samples_per_contact,
        &model.split,
        &model.inputs,
        &model.histograms,
    ))
    .unwrap();
    let old = ModelFile::from_bytes(Path::new("old.feel"), &file_of_version(2, body.clone())).unwrap();
    assert_eq!(old.histograms, model.histograms);
    assert_eq!((old.location_step_deg, old.training_rates_hz.len()), (12.0, 0));
    assert_eq!(old.rate_warning_for(&[100]), None, "an old model does not know its rate");
    assert_eq!(old.channels, ["f1", "f2", "f3", "spread", "yaw"], "an old model is the BH8's");
    // Version 3: version 2's body, then the step and the rates (version 4's
    // without the channels).
    let mut body = body;
    body.extend(postcard::to_stdvec(&(&model.location_step_deg, &model.training_rates_hz)).unwrap());
    let v3 = ModelFile::from_bytes(Path::new("v3.feel"), &file_of_version(3, body.clone())).unwrap();
    // Version 4: version 3's body, then the channels (version 5's without
    // the contacts it keeps, which a version 4 file's replays read afresh).
    body.extend(postcard::to_stdvec(&model.channels).unwrap());
    let v4 = ModelFile::from_bytes(Path::new("v4.feel"), &file_of_version(4, body)).unwrap();
    let without_contacts = ModelFile { cut_by: String::new(), cut: Vec::new(), ..model.clone() };
    assert!(v3 == without_contacts, "a version 3 file is the same BH8 model, without contacts");
    assert!(v4 == without_contacts, "a version 4 file is the same model, without contacts");
    assert_eq!(FORMAT_VERSION, 5);
}

/// A session's object, number, problems and (contact index, location,
/// matrix values) of each contact.
type Contents = (String, u32, Vec<String>, Vec<(u32, usize, Vec<f64>)>);

/// Each session's [`Contents`].
fn contents(dataset: &Dataset) -> Vec<Contents> {
    dataset
        .sessions
        .iter()
        .map(|s| {
            let contacts = s.contacts.iter().map(|(i, l, m)| (*i, *l, m.values().to_vec())).collect();
            (s.object.clone(), s.session, s.problems.clone(), contacts)
        })
        .collect()
}

#[test]
fn a_model_keeps_its_test_contacts_and_a_replay_of_the_same_bytes_takes_them() {
    let model = trained();
    assert_eq!(model.cut_by, feel_model::cut_by());
    // Kept for the test sessions only (a training session's are in the
    // histograms), each as the reader cut it.
    let full = Dataset::load(recordings()).unwrap();
    assert_eq!(model.cut.len(), model.inputs.len());
    for ((input, cut), session) in model.inputs.iter().zip(&model.cut).zip(&full.sessions) {
        assert_eq!(cut.is_some(), !input.trained, "{}", input.path);
        if let Some(cut) = cut {
            assert_eq!(cut.contacts.len(), session.contacts.len());
            assert_eq!(cut.values.len(), session.contacts.len() * 50 * 5);
        }
    }
    // A replay's recordings: the test sessions' contacts are the full
    // read's, bit for bit; the training sessions' are not read.
    let back = ModelFile::from_bytes(Path::new("m.feel"), &model.to_bytes().unwrap()).unwrap();
    assert!(back == model, "the kept contacts round-trip");
    let replayed = back.recordings_for(&[], false).unwrap();
    let (all, test): (Vec<_>, Vec<_>) = (contents(&full), contents(&replayed));
    for ((a, t), input) in all.iter().zip(&test).zip(&back.inputs) {
        if input.trained {
            assert!(t.3.is_empty(), "{} read for its metadata only", input.path);
        } else {
            assert!(a == t, "{}: the kept contacts are the file's", input.path);
        }
    }
    // They are what the replay takes: changed in the model, they change;
    // kept by another reader, the file is read in full again.
    let mut altered = back.clone();
    let i = altered.inputs.iter().position(|i| !i.trained).unwrap();
    altered.cut[i].as_mut().unwrap().values[0] += 0.5;
    let taken = contents(&altered.recordings_for(&[], false).unwrap());
    assert_eq!(taken[i].3[0].2[0], all[i].3[0].2[0] + 0.5);
    altered.cut_by = "feel 0.0.0 contact cut 0".into();
    let again = contents(&altered.recordings_for(&[], false).unwrap());
    assert!(again[i] == all[i], "another reader's contacts are not taken");
    // With the training contacts (infogain's look-ahead), every session is
    // as the full read's.
    assert!(contents(&back.recordings(&[]).unwrap()) == all);
}

#[test]
fn kept_contacts_that_do_not_fit_the_model_are_refused_when_it_loads() {
    let good = trained();
    let resealed =
        |model: &ModelFile| ModelFile::from_bytes(Path::new("odd.feel"), &model.to_bytes().unwrap());
    let test = good.inputs.iter().position(|i| !i.trained).unwrap();
    let cut = |model: &mut ModelFile| model.cut[test].as_mut().unwrap().clone();
    let mut model = good.clone();
    model.cut.pop();
    let err = resealed(&model).unwrap_err().to_string();
    assert!(err.contains("the contacts of 5 inputs, for 6 inputs"), "{err}");
    let mut model = good.clone();
    let mut fewer = cut(&mut model);
    fewer.contacts.pop();
    model.cut[test] = Some(fewer);
    let err = resealed(&model).unwrap_err().to_string();
    assert!(
        err.contains("holds 30 contacts of 250 values, and the model keeps 29 contacts and 7500 values"),
        "{err}"
    );
    let mut model = good.clone();
    let mut far = cut(&mut model);
    far.contacts[3].1 = 30;
    model.cut[test] = Some(far);
    let err = resealed(&model).unwrap_err().to_string();
    assert!(err.contains("contact 3 is at location 30, not one of 30"), "{err}");
    let mut model = good;
    let mut nan = cut(&mut model);
    nan.values[17] = f64::NAN;
    model.cut[test] = Some(nan);
    let err = resealed(&model).unwrap_err().to_string();
    assert!(err.contains("odd.feel") && err.contains("contacts hold NaN or infinite values"), "{err}");
}
