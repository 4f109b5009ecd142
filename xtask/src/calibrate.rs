//! `cargo xtask calibrate`: is the simulator in the paper's regime? Simulates
//! the reference protocol in memory (6 objects × 10 sessions), trains the
//! default located model on sessions 1–5, and on sessions 6–10 reports the
//! single-contact error per location and how many passive contacts a 0.99
//! posterior takes.

use feel_perception::{Histograms, ModelOptions, Posterior, TrainingContact};
use feel_rig::{OBJECT_NAMES, Protocol, perform_contact};
use feel_sim::{SimOptions, SimRig};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

type Matrix = Vec<[f64; 5]>;

/// contacts[class][session][location]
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
            options.set(name, value)?;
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
    // Passive exploration to a 0.99 posterior.
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    for threshold in [0.5, 0.9, 0.99] {
        let (mut contacts_sum, mut errors, mut capped) = (0usize, 0usize, 0usize);
        let episodes = 3000;
        for _ in 0..episodes {
            let class = rng.random_range(0..classes);
            let mut posterior = Posterior::uniform(classes);
            let mut t = 0;
            loop {
                t += 1;
                let location = rng.random_range(0..locations);
                let session = rng.random_range(0..5);
                posterior.update(&likelihoods[class][session][location]);
                if posterior.decision(threshold).is_some() {
                    break;
                }
                if t == 100 {
                    capped += 1;
                    break;
                }
            }
            contacts_sum += t;
            if posterior.map_class() != class {
                errors += 1;
            }
        }
        println!(
            "passive, threshold {threshold}: error {:.1} %, mean contacts {:.1}, capped {capped}",
            100.0 * errors as f64 / episodes as f64,
            contacts_sum as f64 / episodes as f64
        );
    }
    Ok(())
}
