//! `cargo xtask bench`: throughput numbers, printed. Never asserted in tests.

use std::path::Path;
use std::time::Instant;

use feel_log::{Recording, WriterOptions};
use feel_record::{RecordOptions, SessionLabel, record_session};
use feel_rig::{OBJECT_NAMES, Protocol, perform_contact};
use feel_sim::{GripperOptions, GripperRig, SimOptions, SimRig};

fn report(name: &str, count: f64, unit: &str, seconds: f64) {
    println!("{name:44} {:>12.0} {unit}/s   ({count} {unit} in {seconds:.3} s)", count / seconds);
}

fn simulate_only(sessions: u32) -> Result<(), String> {
    let protocol = Protocol::default();
    for hand in feel_rig::Hand::ALL {
        let started = Instant::now();
        let mut contacts = 0;
        for object in OBJECT_NAMES {
            for session in 1..=sessions {
                let mut rig: Box<dyn feel_rig::Rig> = match hand {
                    feel_rig::Hand::Gripper => Box::new(
                        GripperRig::new(object, session, 1, SimOptions::default(), GripperOptions::default())
                            .map_err(|e| e.to_string())?,
                    ),
                    _ => Box::new(
                        SimRig::new(object, session, 1, SimOptions::default()).map_err(|e| e.to_string())?,
                    ),
                };
                for location in 0..protocol.locations {
                    perform_contact(rig.as_mut(), &protocol, location).map_err(|e| e.to_string())?;
                    contacts += 1;
                }
            }
        }
        report(
            &format!("simulator only, {hand} (virtual clock)"),
            f64::from(contacts),
            "contacts",
            started.elapsed().as_secs_f64(),
        );
    }
    Ok(())
}

fn record(sessions: u32, level: u32, scratch: &Path) -> Result<u64, String> {
    let started = Instant::now();
    let (mut contacts, mut bytes) = (0, 0);
    for object in OBJECT_NAMES {
        for session in 1..=sessions {
            let path = scratch.join(format!("{object}-{session}-{level}.mcap"));
            let mut rig =
                SimRig::new(object, session, 1, SimOptions::default()).map_err(|e| e.to_string())?;
            let label = SessionLabel { object: object.into(), session, seed: 1 };
            let options = RecordOptions {
                writer: WriterOptions { compression_level: level, ..WriterOptions::default() },
                ..RecordOptions::default()
            };
            let summary = record_session(&mut rig, &label, &options, &path, &mut |_, _| {})
                .map_err(|e| e.to_string())?;
            contacts += summary.contacts;
            bytes += std::fs::metadata(&path).map_err(|e| e.to_string())?.len();
        }
    }
    let seconds = started.elapsed().as_secs_f64();
    report(&format!("record to MCAP, zstd level {level}"), contacts as f64, "contacts", seconds);
    println!("{:44} {:>12.1} KiB per session", "", bytes as f64 / 1024.0 / f64::from(sessions * 6));
    Ok(bytes)
}

fn read_back(scratch: &Path) -> Result<(), String> {
    let files: Vec<_> = std::fs::read_dir(scratch)
        .map_err(|e| e.to_string())?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|e| e == "mcap"))
        .collect();
    let started = Instant::now();
    let (mut contacts, mut bytes) = (0, 0);
    for file in &files {
        let recording = Recording::open(file).map_err(|e| e.to_string())?;
        contacts += recording.contacts.len();
        bytes += std::fs::metadata(file).map_err(|e| e.to_string())?.len();
    }
    let seconds = started.elapsed().as_secs_f64();
    report("read MCAP + segment contacts", contacts as f64, "contacts", seconds);
    report("read MCAP", bytes as f64 / 1e6, "MB", seconds);
    Ok(())
}

/// Where reading a recording's time goes: the file, its hash, the MCAP walk
/// (zstd and CRCs), and the whole reader (messages decoded, contacts cut).
fn decode(root: &Path) -> Result<(), String> {
    use feel_model::expand_inputs;
    let files = expand_inputs(&[root.join("recordings")]).map_err(|e| e.to_string())?;
    let rounds = 5;
    let timed = |what: &str, f: &mut dyn FnMut(&[u8]) -> Result<(), String>| -> Result<(), String> {
        let contents: Vec<Vec<u8>> =
            files.iter().map(std::fs::read).collect::<Result<_, _>>().map_err(|e| e.to_string())?;
        let bytes: usize = contents.iter().map(Vec::len).sum();
        let started = Instant::now();
        for _ in 0..rounds {
            for c in &contents {
                f(c)?;
            }
        }
        let seconds = started.elapsed().as_secs_f64() / f64::from(rounds);
        report(what, bytes as f64 / 1e6, "MB", seconds);
        Ok(())
    };
    timed("decode: BLAKE3 of the file", &mut |b| {
        std::hint::black_box(blake3::hash(b));
        Ok(())
    })?;
    timed("decode: MCAP walk (zstd, every CRC)", &mut |b| {
        feel_log::scan::scan(b, &mut |m| {
            std::hint::black_box(m.data.len());
            Ok(())
        })
        .map(|_| ())
        .map_err(|e| format!("{e:?}"))
    })?;
    timed("decode: whole reader (messages, contacts)", &mut |b| {
        Recording::from_bytes(Path::new("bench.mcap"), b).map(|_| ()).map_err(|e| e.to_string())
    })?;
    timed("decode: reader of a data set (contacts only)", &mut |b| {
        Recording::contacts_from_bytes(Path::new("bench.mcap"), b).map(|_| ()).map_err(|e| e.to_string())
    })?;
    let started = Instant::now();
    let dataset = feel_model::Dataset::load(&files).map_err(|e| e.to_string())?;
    let seconds = started.elapsed().as_secs_f64();
    let bytes: u64 = files.iter().filter_map(|f| std::fs::metadata(f).ok()).map(|m| m.len()).sum();
    report(
        &format!("decode: data set of {} files, end to end", dataset.sessions.len()),
        bytes as f64 / 1e6,
        "MB",
        seconds,
    );
    Ok(())
}

/// Training (MCAP → model) and scoring (contact → log-likelihood of every class).
/// Long for a reason: one measurement after another, in the printed order.
fn perception(root: &Path) -> Result<(), String> {
    use feel_model::{Dataset, ModelFile, Split, expand_inputs};
    use feel_perception::ModelOptions;
    let files = expand_inputs(&[root.join("recordings")]).map_err(|e| e.to_string())?;
    let started = Instant::now();
    let dataset = Dataset::load(&files).map_err(|e| e.to_string())?;
    let read = started.elapsed().as_secs_f64();
    let split = Split::sessions(&[1, 2, 3, 4, 5]);
    let histogram_started = Instant::now();
    let model =
        ModelFile::train(&dataset, &ModelOptions::default(), &split, "bench").map_err(|e| e.to_string())?;
    let histogram = histogram_started.elapsed().as_secs_f64();
    let training_samples: usize = dataset
        .sessions
        .iter()
        .filter(|s| split.train.contains(&s.session))
        .flat_map(|s| s.contacts.iter().map(|c| c.2.samples()))
        .sum();
    let bytes: u64 = files.iter().filter_map(|f| std::fs::metadata(f).ok()).map(|m| m.len()).sum();
    println!(
        "train: read {} files ({:.1} MB) in {read:.3} s, histograms in {histogram:.4} s ({:.1} % of the time is reading)",
        files.len(),
        bytes as f64 / 1e6,
        100.0 * read / (read + histogram)
    );
    report(
        "train, MCAP to model (all 60 files read)",
        training_samples as f64,
        "training samples",
        read + histogram,
    );
    let log_model = model.log_model();
    let contacts: Vec<(usize, &feel_log::Matrix)> =
        dataset.sessions.iter().flat_map(|s| s.contacts.iter().map(|c| (c.1, &c.2))).collect();
    let mut out = vec![0.0; model.classes.len()];
    let rounds = 200;
    let started = Instant::now();
    let mut checksum = 0.0;
    for _ in 0..rounds {
        for (location, matrix) in &contacts {
            log_model.contact_log_likelihood_into(*location, matrix, &mut out).map_err(|e| e.to_string())?;
            checksum += out[0];
        }
    }
    let seconds = started.elapsed().as_secs_f64();
    let scored = (rounds * contacts.len()) as f64;
    report("score a contact against all 6 classes", scored, "contacts", seconds);
    println!(
        "{:44} {:>12.1} ns per sample (50 samples × 5 channels × 6 classes per contact; checksum {checksum:.3})",
        "",
        seconds * 1e9 / (scored * 50.0)
    );
    // Another hand's cost: the same contacts widened to 17 channels (the
    // five and twelve scaled copies, a 16-joint hand and its wrist), trained
    // and scored alike.
    let widen = |m: &feel_log::Matrix| {
        let mut wide = feel_log::Matrix::with_capacity(17, m.samples());
        let mut row = [0.0; 17];
        for r in m.rows() {
            for (c, v) in row.iter_mut().enumerate() {
                *v = r[c % 5] * (1.0 + 0.1 * (c / 5) as f64);
            }
            wide.push_row(&row);
        }
        wide
    };
    let wide: Vec<(usize, usize, feel_log::Matrix)> = dataset
        .sessions
        .iter()
        .filter(|s| split.train.contains(&s.session))
        .flat_map(|s| {
            let class = dataset.class_of(s).unwrap_or(0);
            s.contacts.iter().map(move |c| (class, c.1, widen(&c.2)))
        })
        .collect();
    let training: Vec<feel_perception::TrainingContact<'_>> = wide
        .iter()
        .map(|(class, location, matrix)| feel_perception::TrainingContact {
            class: *class,
            location: *location,
            matrix,
        })
        .collect();
    let wide_model = feel_perception::Histograms::train(
        &ModelOptions::default(),
        dataset.classes.len(),
        dataset.locations,
        &training,
    )
    .map_err(|e| e.to_string())?
    .log_model();
    let wide_contacts: Vec<(usize, feel_log::Matrix)> =
        contacts.iter().map(|(l, m)| (*l, widen(m))).collect();
    let started = Instant::now();
    for _ in 0..rounds {
        for (location, matrix) in &wide_contacts {
            wide_model.contact_log_likelihood_into(*location, matrix, &mut out).map_err(|e| e.to_string())?;
            checksum += out[0];
        }
    }
    let wide_seconds = started.elapsed().as_secs_f64();
    report("score a 17-channel contact against 6 classes", scored, "contacts", wide_seconds);
    println!(
        "{:44} {:>12.2}× the BH8's 5 channels per contact (checksum {checksum:.3})",
        "",
        wide_seconds / seconds
    );
    Ok(())
}

/// A session recorded over ROS 2 (Zenoh on loopback) against `feel rig
/// serve` in lock step: each joint state is one command → state round trip.
fn ros2(root: &Path) -> Result<(), String> {
    use std::process::{Command, Stdio};
    let feel = crate::reproduce::release_feel(root, false)?;
    let port = std::net::TcpListener::bind("127.0.0.1:0")
        .and_then(|l| l.local_addr())
        .map_err(|e| e.to_string())?
        .port();
    let endpoint = format!("tcp/127.0.0.1:{port}");
    let mut served = Command::new(&feel)
        .args(["rig", "serve", "--object", "box1", "--session", "7", "--zenoh-listen", &endpoint])
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .map_err(|e| format!("{}: {e}", feel.display()))?;
    let out = std::env::temp_dir().join(format!("feel-bench-ros2-{}.mcap", std::process::id()));
    let started = Instant::now();
    let status = Command::new(&feel)
        .args([
            "record",
            "--rig",
            "ros2",
            "--zenoh-connect",
            &endpoint,
            "--object",
            "box1",
            "--session",
            "7",
            "--out",
        ])
        .arg(&out)
        .stdout(Stdio::null())
        .status();
    let seconds = started.elapsed().as_secs_f64();
    served.kill().ok();
    served.wait().ok();
    if !status.map_err(|e| e.to_string())?.success() {
        return Err("feel record --rig ros2 failed".into());
    }
    let recording = Recording::open(&out).map_err(|e| e.to_string())?;
    std::fs::remove_file(&out).ok();
    let steps = recording.hand.len() as f64;
    report("ROS 2 rig vs feel rig serve (lock step)", steps, "joint states", seconds);
    println!(
        "{:44} {:>12.0} µs per command → joint-state round trip (30 contacts, connection included)",
        "",
        seconds * 1e6 / steps
    );
    Ok(())
}

/// `cargo xtask bench [record|decode|perception|replay|sweep|infogain|ros2|commands|readings|study|scaling]…`: all sections, or the named ones.
pub fn run(root: &Path, args: &[String]) -> Result<(), String> {
    let wanted = |section: &str| args.is_empty() || args.iter().any(|a| a == section);
    println!(
        "feel benchmarks (release build; replay uses {} threads, the rest one)",
        rayon::current_num_threads()
    );
    if wanted("record") {
        let scratch = std::env::temp_dir().join(format!("feel-bench-{}", std::process::id()));
        std::fs::create_dir_all(&scratch).map_err(|e| e.to_string())?;
        simulate_only(2)?;
        record(2, 0, &scratch)?;
        record(2, 19, &scratch)?;
        read_back(&scratch)?;
        std::fs::remove_dir_all(&scratch).ok();
    }
    if wanted("decode") {
        decode(root)?;
    }
    if wanted("perception") {
        perception(root)?;
    }
    if wanted("ros2") {
        ros2(root)?;
    }
    if wanted("replay") || wanted("sweep") {
        replay_sweep(root, &["passive", "familiarity", "novelty"], 10_000)?;
    }
    if wanted("replay") || wanted("infogain") {
        replay_sweep(root, &["infogain"], 10_000)?;
    }
    if wanted("commands") {
        commands(root)?;
    }
    if wanted("readings") {
        readings(root)?;
    }
    if wanted("study") {
        study(root)?;
    }
    if wanted("scaling") {
        crate::scaling::run()?;
        cli_repeats(root)?;
    }
    Ok(())
}

/// Whole commands as a user runs them (release build, files on disk):
/// `feel info` and `feel train` of the 60 reference recordings, the paper's
/// replay sweep, and `feel view` of a session, a live batch and a replay
/// folder, with the .rrd's size against its inputs'.
///
/// Long for a reason: one timed command after another, each a few lines,
/// in the order the printed table shows them.
fn commands(root: &Path) -> Result<(), String> {
    use std::process::{Command, Stdio};
    let feel = crate::reproduce::release_feel(root, true)?;
    let scratch = std::env::temp_dir().join(format!("feel-bench-commands-{}", std::process::id()));
    std::fs::create_dir_all(&scratch).map_err(|e| e.to_string())?;
    let recordings = root.join("recordings");
    // Arguments: words and paths alike.
    let timed = |what: &str, args: &[&dyn AsRef<std::ffi::OsStr>]| -> Result<f64, String> {
        let started = Instant::now();
        let status = Command::new(&feel)
            .args(args)
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .status()
            .map_err(|e| e.to_string())?;
        let seconds = started.elapsed().as_secs_f64();
        if !status.success() {
            return Err(format!("{what} failed ({status})"));
        }
        println!("{what:44} {seconds:>9.3} s");
        Ok(seconds)
    };
    let model = scratch.join("model.feel");
    let bytes: u64 = feel_model::expand_inputs(std::slice::from_ref(&recordings))
        .map_err(|e| e.to_string())?
        .iter()
        .filter_map(|f| std::fs::metadata(f).ok().map(|m| m.len()))
        .sum();
    let info = timed("feel info recordings/ (60 files)", &[&"info", &recordings])?;
    println!("{:44} {:>9.0} MB/s of MCAP", "", bytes as f64 / 1e6 / info);
    timed("feel train recordings/", &[&"train", &recordings, &"--out", &model])?;
    let tables = scratch.join("tables");
    timed(
        "feel convert recordings/ (3.5 M sample rows)",
        &[&"convert", &recordings, &"--to", &"parquet", &"--out", &tables],
    )?;
    let offline = scratch.join("offline");
    timed(
        "feel replay, the paper's sweep (630,000 ep.)",
        &[
            &"replay",
            &"--model",
            &model,
            &"--policy",
            &"passive",
            &"--policy",
            &"familiarity",
            &"--policy",
            &"novelty",
            &"--steps-repeats",
            &"0",
            &"--out",
            &offline,
        ],
    )?;
    // A live batch of 24 episodes and a small replay, then the view.
    let live = scratch.join("live");
    timed(
        "feel explore, 24 live episodes",
        &[
            &"explore",
            &"--model",
            &model,
            &"--object",
            &"box1",
            &"--object",
            &"ball2",
            &"--policy",
            &"passive",
            &"--policy",
            &"novelty",
            &"--threshold",
            &"0.5,0.99",
            &"--repeats",
            &"3",
            &"--out",
            &live,
        ],
    )?;
    let session = recordings.join("box1/session-07.mcap");
    let replay_small = scratch.join("replay-small");
    timed(
        "feel replay, a small run for the view",
        &[
            &"replay",
            &"--model",
            &model,
            &"--policy",
            &"all",
            &"--threshold",
            &"0.5,0.99",
            &"--repeats",
            &"1000",
            &"--out",
            &replay_small,
        ],
    )?;
    let rrd = scratch.join("view.rrd");
    timed(
        "feel view: a session, 24 live, a replay folder",
        &[&"view", &session, &live, &replay_small, &"--out", &rrd],
    )?;
    let size = |p: &Path| -> u64 {
        if p.is_dir() {
            std::fs::read_dir(p)
                .map(|d| d.flatten().filter_map(|e| e.metadata().ok().map(|m| m.len())).sum())
                .unwrap_or(0)
        } else {
            std::fs::metadata(p).map(|m| m.len()).unwrap_or(0)
        }
    };
    let input = size(&session) + size(&live) + size(&replay_small);
    let output = size(&rrd);
    println!(
        "{:44} {:>9.1} MB .rrd for {:.1} MB of input ({:.2}×)",
        "",
        output as f64 / 1e6,
        input as f64 / 1e6,
        output as f64 / input as f64
    );
    std::fs::remove_dir_all(&scratch).ok();
    Ok(())
}

/// Reference model and data set for the replay benches.
fn reference_model(root: &Path) -> Result<(feel_model::Dataset, feel_model::ModelFile), String> {
    use feel_model::{Dataset, ModelFile, Split, expand_inputs};
    let files = expand_inputs(&[root.join("recordings")]).map_err(|e| e.to_string())?;
    let dataset = Dataset::load(&files).map_err(|e| e.to_string())?;
    let split = Split::sessions(&[1, 2, 3, 4, 5]);
    let model = ModelFile::train(&dataset, &feel_perception::ModelOptions::default(), &split, "bench")
        .map_err(|e| e.to_string())?;
    Ok((dataset, model))
}

/// Per-step cost of each reading and of what-where perception against the
/// located reading: novelty (which reads Eq. 9) at 21 β × 2,000.
fn readings(root: &Path) -> Result<(), String> {
    use feel_policy::{ExplorationOptions, Perception, Reading};
    let (dataset, model) = reference_model(root)?;
    let log_model = model.log_model();
    let test = feel_replay::test_set(&model, &log_model, &dataset, feel_replay::Scoring::all(), false)
        .map_err(|e| e.to_string())?;
    let novelty = feel_policy::policy_by_name("novelty", None).ok_or("no novelty")?;
    let mut thresholds: Vec<f64> = (0..20).map(|i| f64::from(i) * 0.05).collect();
    thresholds.push(0.99);
    let mut cases: Vec<(String, ExplorationOptions)> = Reading::ALL
        .iter()
        .map(|&reading| (reading.name().to_owned(), ExplorationOptions { reading, ..Default::default() }))
        .collect();
    cases.push((
        "located + what-where".into(),
        ExplorationOptions { perception: Perception::what_where(30, 30), ..Default::default() },
    ));
    let mut located_ns = f64::NAN;
    for (name, exploration) in cases {
        let options = feel_replay::ReplayOptions {
            thresholds: thresholds.clone(),
            repeats: 2000,
            seed: 1,
            cap: 100,
            steps_below_repetition: 0,
            exploration,
            draws: feel_replay::Draws::WithReplacement,
        };
        let started = Instant::now();
        let results =
            feel_replay::replay(&[novelty.as_ref()], &test, &options, &|_| {}).map_err(|e| e.to_string())?;
        let seconds = started.elapsed().as_secs_f64();
        let steps: usize = results.episodes.iter().map(|e| e.contacts).sum();
        let ns = seconds * 1e9 / steps as f64;
        if name == "located" {
            located_ns = ns;
        }
        println!(
            "reading {name:22} novelty × 21 β × 2000: {steps} steps in {seconds:.3} s, {ns:.0} ns per step ({:.2}× located)",
            ns / located_ns
        );
    }
    Ok(())
}

/// The whole study grid at β 0.99 (reference regime only: the offset regime
/// doubles it), 10,000 episodes a cell, engine only.
fn study(root: &Path) -> Result<(), String> {
    use feel_policy::{ExplorationOptions, Perception, Reading};
    let (dataset, model) = reference_model(root)?;
    let log_model = model.log_model();
    let started = Instant::now();
    let test = feel_replay::test_set(&model, &log_model, &dataset, feel_replay::Scoring::all(), false)
        .map_err(|e| e.to_string())?;
    let training =
        feel_replay::training_likelihoods(&model, &log_model, &dataset).map_err(|e| e.to_string())?;
    let precompute = started.elapsed().as_secs_f64();
    let boxed: Vec<Box<dyn feel_policy::Policy>> = feel_policy::POLICY_NAMES
        .iter()
        .filter_map(|n| feel_policy::policy_by_name(n, Some(&training)))
        .collect();
    let (free, bound): (Vec<&dyn feel_policy::Policy>, Vec<&dyn feel_policy::Policy>) =
        boxed.iter().map(|b| b.as_ref()).partition(|p| !p.uses_interestingness());
    let started = Instant::now();
    let (mut cells, mut episodes) = (0usize, 0usize);
    for perception in [Perception::Located, Perception::what_where(30, 30)] {
        for draws in [feel_replay::Draws::WithReplacement, feel_replay::Draws::WithoutReplacement] {
            let mut runs: Vec<(Reading, &Vec<&dyn feel_policy::Policy>)> = vec![(Reading::Located, &free)];
            runs.extend(Reading::ALL.iter().map(|&r| (r, &bound)));
            for (reading, policies) in runs {
                let options = feel_replay::ReplayOptions {
                    thresholds: vec![0.99],
                    repeats: 10_000,
                    seed: 1,
                    cap: 100,
                    steps_below_repetition: 0,
                    exploration: ExplorationOptions {
                        reading,
                        joint_wrist: false,
                        perception: perception.clone(),
                    },
                    draws,
                };
                let results =
                    feel_replay::replay(policies, &test, &options, &|_| {}).map_err(|e| e.to_string())?;
                cells += policies.len();
                episodes += results.episodes.len();
            }
        }
    }
    println!(
        "study grid (reference regime) at β 0.99: {cells} cells, {episodes} episodes in {:.2} s (precompute {precompute:.2} s; {} threads)",
        started.elapsed().as_secs_f64(),
        rayon::current_num_threads()
    );
    Ok(())
}

/// The paper's off-line sweep: passive, familiarity, novelty × 21 β × 10,000
/// repetitions, on the reference recordings (episodes only, nothing written).
pub fn replay_sweep(root: &Path, policies: &[&str], repeats: u32) -> Result<(), String> {
    use feel_model::{Dataset, ModelFile, Split, expand_inputs};
    use feel_perception::ModelOptions;
    let files = expand_inputs(&[root.join("recordings")]).map_err(|e| e.to_string())?;
    let dataset = Dataset::load(&files).map_err(|e| e.to_string())?;
    let split = Split::sessions(&[1, 2, 3, 4, 5]);
    let model =
        ModelFile::train(&dataset, &ModelOptions::default(), &split, "bench").map_err(|e| e.to_string())?;
    let log_model = model.log_model();
    let started = Instant::now();
    let (test, training) = feel_replay::likelihoods(&model, &log_model, &dataset, &Default::default())
        .map_err(|e| e.to_string())?;
    let precompute = started.elapsed().as_secs_f64();
    let boxed: Vec<Box<dyn feel_policy::Policy>> = policies
        .iter()
        .map(|p| feel_policy::policy_by_name(p, Some(&training)).ok_or(format!("no policy {p}")))
        .collect::<Result<_, _>>()?;
    let refs: Vec<&dyn feel_policy::Policy> = boxed.iter().map(|b| b.as_ref()).collect();
    let mut thresholds: Vec<f64> = (0..20).map(|i| f64::from(i) * 0.05).collect();
    thresholds.push(0.99);
    let options = feel_replay::ReplayOptions {
        thresholds,
        repeats,
        seed: 1,
        cap: 100,
        steps_below_repetition: 0,
        ..Default::default()
    };
    let started = Instant::now();
    let results = feel_replay::replay(&refs, &test, &options, &|_| {}).map_err(|e| e.to_string())?;
    let seconds = started.elapsed().as_secs_f64();
    let steps: usize = results.episodes.iter().map(|e| e.contacts).sum();
    // A digest of every episode's outcome, to compare builds.
    let digest = results.episodes.iter().fold(0xcbf2_9ce4_8422_2325u64, |h, e| {
        [e.true_class, e.decided_class, e.contacts, e.first_location, usize::from(e.capped)]
            .iter()
            .fold(h, |h, &v| (h ^ v as u64).wrapping_mul(0x100_0000_01b3))
    });
    println!("replay outcome digest {digest:016x}");
    println!(
        "replay {:?} × 21 β × {repeats}: {} episodes, {steps} steps in {seconds:.3} s ({:.0} ns per step; precompute {precompute:.3} s; {} threads)",
        policies,
        results.episodes.len(),
        seconds * 1e9 / steps as f64,
        rayon::current_num_threads()
    );
    Ok(())
}

/// Peak resident memory of process `pid` so far, KiB (Linux), if known.
fn peak_kib(pid: u32) -> Option<u64> {
    let status = std::fs::read_to_string(format!("/proc/{pid}/status")).ok()?;
    status.lines().find(|l| l.starts_with("VmHWM:"))?.split_whitespace().nth(1)?.parse().ok()
}

/// `feel replay --steps-repeats 0` at 10⁴ to 10⁷ repetitions: time and peak
/// memory of the whole command, tables written (peak sampled every 2 ms
/// from /proc; the high-water mark only grows, so the last sample is the
/// peak up to the last 2 ms).
fn cli_repeats(root: &Path) -> Result<(), String> {
    use std::process::{Command, Stdio};
    let feel = crate::reproduce::release_feel(root, false)?;
    let scratch = std::env::temp_dir().join(format!("feel-bench-repeats-{}", std::process::id()));
    std::fs::create_dir_all(&scratch).map_err(|e| e.to_string())?;
    let model = scratch.join("model.feel");
    let status = Command::new(&feel)
        .args(["train"])
        .arg(root.join("recordings"))
        .arg("--out")
        .arg(&model)
        .stdout(Stdio::null())
        .status()
        .map_err(|e| e.to_string())?;
    if !status.success() {
        return Err("feel train failed".into());
    }
    for repeats in [10_000u32, 100_000, 1_000_000, 10_000_000] {
        let out = scratch.join(format!("r{repeats}"));
        let started = Instant::now();
        let mut child = Command::new(&feel)
            .args(["replay", "--model"])
            .arg(&model)
            .args(["--policy", "novelty", "--threshold", "0.99", "--steps-repeats", "0", "--repeats"])
            .arg(repeats.to_string())
            .arg("--out")
            .arg(&out)
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .map_err(|e| e.to_string())?;
        let mut peak = 0;
        let status = loop {
            if let Some(status) = child.try_wait().map_err(|e| e.to_string())? {
                break status;
            }
            peak = peak.max(peak_kib(child.id()).unwrap_or(0));
            std::thread::sleep(std::time::Duration::from_millis(2));
        };
        let seconds = started.elapsed().as_secs_f64();
        if !status.success() {
            return Err(format!("feel replay --repeats {repeats} failed"));
        }
        let bytes = std::fs::metadata(out.join("episodes.parquet")).map(|m| m.len()).unwrap_or(0);
        println!(
            "feel replay novelty β 0.99 × {repeats:>8} rep.  {seconds:>7.3} s  {:>6.0} ns/ep  peak {:>6.1} MiB  episodes.parquet {:.1} MB",
            seconds * 1e9 / f64::from(repeats),
            peak as f64 / 1024.0,
            bytes as f64 / 1e6
        );
        std::fs::remove_dir_all(&out).ok();
    }
    std::fs::remove_dir_all(&scratch).ok();
    Ok(())
}
