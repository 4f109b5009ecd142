//! `cargo xtask calibrate`: is the simulator in the paper's regime? Simulates
//! the reference protocol in memory (6 objects × 10 sessions), trains the
//! default located model on sessions 1–5, and on sessions 6–10 reports the
//! single-contact error per location and how many passive contacts a 0.99
//! posterior takes.

use feel_perception::{Histograms, ModelOptions, Posterior, TrainingContact};
use feel_replay::{ContactRef, ReplayOptions, TestContact, TestSet, replay, summarise};
use feel_rig::{OBJECT_NAMES, Protocol, perform_contact};
use feel_sim::{SimOptions, SimRig};

use feel_perception::Matrix;

/// `contacts[class][session][location]`
fn simulate(seed: u64, sessions: u32, options: &SimOptions) -> Result<Vec<Vec<Vec<Matrix>>>, String> {
    let protocol = Protocol::default();
    let mut all = Vec::new();
    for object in OBJECT_NAMES {
        let mut per_session = Vec::new();
        for session in 1..=sessions {
            let mut rig = SimRig::new(object, session, seed, options.clone()).map_err(|e| e.to_string())?;
            let mut matrices = Vec::new();
            for location in 0..protocol.locations {
                let run = perform_contact(&mut rig, &protocol, location).map_err(|e| e.to_string())?;
                matrices.push(run.matrix());
            }
            per_session.push(matrices);
        }
        all.push(per_session);
    }
    Ok(all)
}

/// Fits the simulator's parameters to the reference data set. Long for a
/// reason: the steps of one calibration run in the order they are printed.
pub fn run(args: &[String]) -> Result<(), String> {
    // Arguments: `seed=N` and sim parameter overrides `name=value`.
    let mut seed = 1;
    let mut options = SimOptions::default();
    for arg in args {
        let (name, value) = arg.split_once('=').ok_or_else(|| format!("expected name=value, got '{arg}'"))?;
        let value: f64 = value.parse().map_err(|_| format!("{name}: '{value}' is not a number"))?;
        if name == "seed" {
            seed = value as u64;
        } else {
            options.set(name, value).map_err(|e| e.to_string())?;
        }
    }
    let data = simulate(seed, 10, &options)?;
    let classes = OBJECT_NAMES.len();
    let locations = Protocol::default().locations;
    let mut training = Vec::new();
    for (class, sessions) in data.iter().enumerate() {
        for session in &sessions[..5] {
            for (location, matrix) in session.iter().enumerate() {
                training.push(TrainingContact { class, location, matrix });
            }
        }
    }
    let model = Histograms::train(&ModelOptions::default(), classes, locations, &training)
        .map_err(|e| e.to_string())?
        .log_model();
    // Single-contact confusion on the test sessions.
    let mut confusion = vec![vec![0usize; classes]; classes];
    let mut per_location = vec![(0usize, 0usize); locations];
    let mut likelihoods = Vec::new(); // [class][session][location] -> Vec<f64>
    for (class, sessions) in data.iter().enumerate() {
        let mut per_session = Vec::new();
        for session in &sessions[5..] {
            let mut per_location_l = Vec::new();
            for (location, matrix) in session.iter().enumerate() {
                let l = model.contact_log_likelihood(location, matrix).map_err(|e| e.to_string())?;
                let mut posterior = Posterior::uniform(classes);
                posterior.update(&l);
                let decided = posterior.map_class();
                confusion[class][decided] += 1;
                per_location[location].1 += 1;
                if decided != class {
                    per_location[location].0 += 1;
                }
                per_location_l.push(l);
            }
            per_session.push(per_location_l);
        }
        likelihoods.push(per_session);
    }
    let total: usize = confusion.iter().flatten().sum();
    let wrong: usize = (0..classes).map(|c| confusion[c].iter().sum::<usize>() - confusion[c][c]).sum();
    println!(
        "single-contact error (located model, test sessions 6-10): {:.1} %",
        100.0 * wrong as f64 / total as f64
    );
    println!("confusion (rows true, columns decided):");
    print!("{:>9}", "");
    for name in OBJECT_NAMES {
        print!("{name:>9}");
    }
    println!();
    for (c, row) in confusion.iter().enumerate() {
        print!("{:>9}", OBJECT_NAMES[c]);
        for v in row {
            print!("{v:>9}");
        }
        println!();
    }
    print!("error per location (%):");
    for (l, (w, t)) in per_location.iter().enumerate() {
        if l % 10 == 0 {
            print!("\n  {l:>2}-{:>2}:", l + 9);
        }
        print!(" {:>5.1}", 100.0 * *w as f64 / *t as f64);
    }
    println!();
    // Passive exploration to a 0.99 posterior, with the replay engine itself.
    let mut test = vec![vec![Vec::new(); locations]; classes];
    for (class, sessions) in likelihoods.into_iter().enumerate() {
        for (session, per_location) in sessions.into_iter().enumerate() {
            for (location, log_likelihood) in per_location.into_iter().enumerate() {
                let source = ContactRef { recording: session as u32, contact: location as u32 };
                test[class][location].push(TestContact::located(source, log_likelihood));
            }
        }
    }
    let names: Vec<String> = OBJECT_NAMES.iter().map(|n| (*n).to_owned()).collect();
    let test = TestSet::new(&names, test).map_err(|e| e.to_string())?;
    let passive = feel_policy::policy_by_name("passive", None).ok_or("no passive policy")?;
    let options = ReplayOptions {
        thresholds: vec![0.5, 0.9, 0.99],
        repeats: 3000,
        seed,
        cap: 100,
        steps_below_repetition: 0,
        ..ReplayOptions::default()
    };
    let results = replay(&[passive.as_ref()], &test, &options, &|_| {}).map_err(|e| e.to_string())?;
    for row in summarise(&results.episodes, 1, options.thresholds.len(), classes) {
        println!(
            "passive, threshold {}: error {:.1} % (mean over objects), mean contacts {:.1}, capped {}",
            options.thresholds[row.threshold], row.error_mean_percent, row.contacts_mean, row.capped
        );
    }
    Ok(())
}
