//! `cargo xtask bench scaling`: how the off-line engine's cost grows with
//! classes, locations, contacts per episode and repetitions. Each cell runs
//! in a process of its own (this program again, `bench-cell …`), so the
//! peak memory it prints is that cell's alone.

use std::path::Path;
use std::process::Command;
use std::time::Instant;

use feel_policy::{ExplorationOptions, policy_by_name};
use feel_replay::{ContactRef, ReplayOptions, TestContact, TestSet, replay_streamed};

/// One cell: synthetic classes × locations built from the reference test
/// contacts, one policy at one β.
struct Cell {
    classes: usize,
    locations: usize,
    policy: &'static str,
    threshold: f64,
    repeats: u32,
}

impl Cell {
    fn args(&self) -> Vec<String> {
        vec![
            self.classes.to_string(),
            self.locations.to_string(),
            self.policy.to_owned(),
            self.threshold.to_string(),
            self.repeats.to_string(),
        ]
    }

    fn parse(args: &[String]) -> Result<Cell, String> {
        let [classes, locations, policy, threshold, repeats] = args else {
            return Err("bench-cell CLASSES LOCATIONS POLICY BETA REPEATS".into());
        };
        let policy = feel_policy::POLICY_NAMES
            .iter()
            .find(|p| *p == policy)
            .copied()
            .ok_or(format!("no policy {policy}"))?;
        let number = |s: &str| s.parse::<f64>().map_err(|e| format!("{s}: {e}"));
        Ok(Cell {
            classes: number(classes)? as usize,
            locations: number(locations)? as usize,
            policy,
            threshold: number(threshold)?,
            repeats: number(repeats)? as u32,
        })
    }
}

/// A test set of `classes` × `locations` from the reference recordings'
/// test contacts. Synthetic class c is copy c / 6 of object c % 6 at
/// location s % 30: a contact of copy k scores its own object's copies as
/// the real contact scores that object, 0.5 lower per copy away from k, so
/// every class is told apart from its copies by evidence of a real
/// contact's size. 6 × 30 is the reference set itself.
fn synthetic(root: &Path, classes: usize, locations: usize) -> Result<TestSet, String> {
    use feel_model::{Dataset, ModelFile, Split, expand_inputs};
    let files = expand_inputs(&[root.join("recordings")]).map_err(|e| e.to_string())?;
    let dataset = Dataset::load(&files).map_err(|e| e.to_string())?;
    let split = Split::sessions(&[1, 2, 3, 4, 5]);
    let model = ModelFile::train(&dataset, &feel_perception::ModelOptions::default(), &split, "bench")
        .map_err(|e| e.to_string())?;
    let log_model = model.log_model();
    let objects = dataset.classes.len();
    let real_locations = dataset.locations;
    // [object][location] → log-likelihood vectors of the test contacts.
    let mut real = vec![vec![Vec::new(); real_locations]; objects];
    let mut out = vec![0.0; objects];
    for session in dataset.sessions.iter().filter(|s| split.is_test(s.session)) {
        let object = dataset.class_of(session).ok_or("a session of no class")?;
        for (_, location, matrix) in &session.contacts {
            log_model.contact_log_likelihood_into(*location, matrix, &mut out).map_err(|e| e.to_string())?;
            real[object][*location].push(out.clone());
        }
    }
    let mut contacts = vec![vec![Vec::new(); locations]; classes];
    for (c, per_location) in contacts.iter_mut().enumerate() {
        let (object, copy) = (c % objects, c / objects);
        for (s, list) in per_location.iter_mut().enumerate() {
            for (i, scores) in real[object][s % real_locations].iter().enumerate() {
                let log_likelihood: Vec<f64> = (0..classes)
                    .map(|k| scores[k % objects] - 0.5 * (k / objects).abs_diff(copy) as f64)
                    .collect();
                let source = ContactRef { recording: c as u32, contact: (s * 100 + i) as u32 };
                list.push(TestContact::located(source, log_likelihood));
            }
        }
    }
    let names: Vec<String> = (0..classes).map(|c| format!("c{c}")).collect();
    TestSet::new(&names, contacts).map_err(|e| e.to_string())
}

/// Peak resident memory of this process, MiB (Linux), if known.
fn peak_mib() -> Option<f64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kib: f64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kib / 1024.0)
}

/// `bench-cell …`: runs one cell, streaming (episodes counted and dropped,
/// as `feel replay` writes and drops them), and prints one line:
/// seconds, episodes, steps, peak MiB.
pub fn cell(root: &Path, args: &[String]) -> Result<(), String> {
    let cell = Cell::parse(args)?;
    let test = synthetic(root, cell.classes, cell.locations)?;
    let before = peak_mib();
    let policy = policy_by_name(cell.policy, None).ok_or("infogain needs training contacts")?;
    let options = ReplayOptions {
        thresholds: vec![cell.threshold],
        repeats: cell.repeats,
        seed: 1,
        cap: 100,
        steps_below_repetition: 0,
        exploration: ExplorationOptions::default(),
        ..Default::default()
    };
    let (mut episodes, mut steps) = (0u64, 0u64);
    let started = Instant::now();
    replay_streamed(&[policy.as_ref()], &test, &options, &|_| {}, &mut |batch| {
        episodes += batch.len() as u64;
        steps += batch.iter().map(|e| e.contacts as u64).sum::<u64>();
        Ok::<(), String>(())
    })
    .map_err(|e| format!("{e:?}"))?;
    let seconds = started.elapsed().as_secs_f64();
    let show = |m: Option<f64>| m.map_or("n/a".to_owned(), |m| format!("{m:.1}"));
    println!("{seconds} {episodes} {steps} {} {}", show(before), show(peak_mib()));
    Ok(())
}

/// Runs `cell` in a child process; (seconds, episodes, steps, MiB before
/// the replay, peak MiB).
fn measure(cell: &Cell) -> Result<(f64, u64, u64, String, String), String> {
    let exe = std::env::current_exe().map_err(|e| e.to_string())?;
    let output = Command::new(exe).arg("bench-cell").args(cell.args()).output().map_err(|e| e.to_string())?;
    if !output.status.success() {
        return Err(format!("bench-cell failed: {}", String::from_utf8_lossy(&output.stderr)));
    }
    let text = String::from_utf8_lossy(&output.stdout);
    let fields: Vec<&str> = text.split_whitespace().collect();
    let [seconds, episodes, steps, before, peak] = fields[..] else {
        return Err(format!("bench-cell printed '{text}'"));
    };
    let parse = |s: &str| s.parse::<f64>().map_err(|e| format!("{s}: {e}"));
    Ok((parse(seconds)?, parse(episodes)? as u64, parse(steps)? as u64, before.to_owned(), peak.to_owned()))
}

fn print(what: &str, cell: &Cell) -> Result<(), String> {
    let (seconds, episodes, steps, before, peak) = measure(cell)?;
    println!(
        "{what:34} {:>9} ep {:>6.2} contacts/ep  {seconds:>7.3} s  {:>6.0} ns/step  {:>7.0} ns/ep  peak {peak:>6} MiB (test set {before})",
        episodes,
        steps as f64 / episodes as f64,
        seconds * 1e9 / steps as f64,
        seconds * 1e9 / episodes as f64,
    );
    Ok(())
}

/// The scaling grid, printed.
pub fn run() -> Result<(), String> {
    println!(
        "scaling (engine only, streamed; {} threads; each cell its own process, peak = its VmHWM)",
        rayon::current_num_threads()
    );
    for classes in [6, 24, 60] {
        for locations in [30, 60, 120] {
            let cell = Cell { classes, locations, policy: "novelty", threshold: 0.99, repeats: 10_000 };
            print(&format!("novelty β 0.99, {classes} classes × {locations} loc."), &cell)?;
        }
    }
    for threshold in [0.5, 0.9, 0.99, 0.999] {
        let cell = Cell { classes: 6, locations: 30, policy: "novelty", threshold, repeats: 100_000 };
        print(&format!("novelty β {threshold}, 6 × 30"), &cell)?;
    }
    for policy in ["passive", "familiarity"] {
        let cell = Cell { classes: 60, locations: 120, policy, threshold: 0.99, repeats: 10_000 };
        print(&format!("{policy} β 0.99, 60 × 120"), &cell)?;
    }
    for repeats in [10_000, 100_000, 1_000_000, 10_000_000] {
        let cell = Cell { classes: 6, locations: 30, policy: "novelty", threshold: 0.99, repeats };
        print(&format!("novelty β 0.99, 6 × 30, {repeats} rep."), &cell)?;
    }
    Ok(())
}
