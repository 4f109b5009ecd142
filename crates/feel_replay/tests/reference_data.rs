#![allow(clippy::unwrap_used)] // test helpers: a failure here is a test failure
//! The off-line engine on the shipped reference recordings against the
//! plain log-space reference (`feel_policy::reference`): every kept step of
//! passive, familiarity and novelty episodes at several β, its posterior
//! and interestingness recomputed from the contacts the step names, within
//! 1e-12; and every choice familiarity and novelty made among the
//! reference's exact ties for the least or most interesting location.

use std::path::PathBuf;

use feel_model::{Dataset, ModelFile, Split, expand_inputs};
use feel_policy::reference::Reference;
use feel_policy::{Reading, policy_by_name};
use feel_replay::{ReplayOptions, likelihoods, replay};

#[test]
fn replayed_steps_agree_with_the_log_space_reference() {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../recordings");
    let dataset = Dataset::load(&expand_inputs(&[root]).unwrap()).unwrap();
    let model =
        ModelFile::train(&dataset, &Default::default(), &Split::sessions(&[1, 2, 3, 4, 5]), "test").unwrap();
    let log_model = model.log_model();
    let (test, training) = likelihoods(&model, &log_model, &dataset, &Default::default()).unwrap();
    let names = ["passive", "familiarity", "novelty"];
    let boxed: Vec<_> = names.iter().map(|n| policy_by_name(n, Some(&training)).unwrap()).collect();
    let policies: Vec<&dyn feel_policy::Policy> = boxed.iter().map(|b| b.as_ref()).collect();
    let options = ReplayOptions {
        thresholds: vec![0.5, 0.9, 0.99],
        repeats: 40,
        seed: 7,
        cap: 100,
        steps_below_repetition: 40,
        ..Default::default()
    };
    let results = replay(&policies, &test, &options, &|_| {}).unwrap();
    let (classes, locations) = (model.classes.len(), dataset.locations);
    let (mut steps, mut choices) = (0, 0);
    for episode in &results.episodes {
        let kept = episode.steps.as_ref().unwrap();
        let mut exact =
            Reference::new(Reading::Located, classes, locations, options.thresholds[episode.threshold]);
        for (i, step) in kept.iter().enumerate() {
            let session = &dataset.sessions[step.source.recording as usize];
            let (_, at, matrix) = session.contacts.iter().find(|c| c.0 == step.source.contact).unwrap();
            assert_eq!(*at, step.location);
            exact.observe(step.location, &log_model.contact_log_likelihood(step.location, matrix).unwrap());
            for (n, (fast, log)) in step.posterior.iter().zip(exact.posterior()).enumerate() {
                assert!(
                    (fast - log.exp()).abs() <= 1e-12,
                    "step {i}: posterior[{n}] {fast} vs {}",
                    log.exp()
                );
            }
            let interestingness = exact.interestingness();
            if let Some(fast) = &step.interestingness {
                for (s, (a, b)) in fast.iter().zip(&interestingness).enumerate() {
                    assert!((a - b).abs() <= 1e-12, "step {i}: interestingness[{s}] {a} vs {b}");
                }
            }
            let name = names[episode.policy];
            if let (Some(next), "familiarity" | "novelty") = (kept.get(i + 1), name) {
                let best = if name == "novelty" {
                    interestingness.iter().copied().fold(f64::NEG_INFINITY, f64::max)
                } else {
                    interestingness.iter().copied().fold(f64::INFINITY, f64::min)
                };
                assert_eq!(
                    interestingness[next.location], best,
                    "step {i}: {name} went to {}, not among the exact ties for {best}",
                    next.location
                );
                choices += 1;
            }
            steps += 1;
        }
    }
    eprintln!("{steps} steps, {choices} choices checked");
    assert!(steps > 2_000 && choices > 1_000, "{steps} steps, {choices} choices");
}
