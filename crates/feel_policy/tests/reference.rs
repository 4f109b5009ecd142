#![allow(clippy::unwrap_used)] // test helpers: a failure here is a test failure
//! The exploration state against a plain log-space reference written from
//! the equations (METHOD.md §3–4): the posterior by log-sum-exp, each
//! location's belief from its own contacts alike, every prediction error
//! and interestingness read again at every step, the platform's exp and ln.
//! On every step of many episodes, with evidence from mild to far beyond
//! floating-point range (so classes fall out of range and come back), the
//! posterior, the beliefs and the interestingness agree within 1e-12, and
//! familiarity's and novelty's choices are among the reference's exact
//! ties for the best, or (rarely, where the reference's own values cannot
//! be told apart) within 1e-12 of it.

use feel_policy::reference::Reference;
use feel_policy::{EpisodeRng, Exploration, ExplorationOptions, Reading, policy_by_name};
use rand::{RngExt, SeedableRng};

/// A contact's log-likelihoods: one class favoured by `scale`, the others
/// spread below it.
fn contact(rng: &mut EpisodeRng, classes: usize, scale: f64) -> Vec<f64> {
    let favoured = rng.random_range(0..classes);
    (0..classes)
        .map(|n| {
            let base = -rng.random_range(0.0..1.0) * scale;
            if n == favoured { base * 0.1 } else { base }
        })
        .collect()
}

fn close(what: &str, step: usize, fast: &[f64], exact: &[f64]) {
    for (i, (a, b)) in fast.iter().zip(exact).enumerate() {
        assert!((a - b).abs() <= 1e-12, "step {step}: {what}[{i}] {a} vs reference {b}");
    }
}

#[test]
fn every_step_agrees_with_the_log_space_reference() {
    let (classes, locations) = (6, 30);
    let mut rng = EpisodeRng::seed_from_u64(2026);
    let mut steps = 0;
    let mut recovered = 0;
    let mut near_ties = 0;
    for episode in 0..1200 {
        let reading = if episode % 3 == 2 { Reading::LocationMax } else { Reading::Located };
        let policy = policy_by_name(if episode % 2 == 0 { "familiarity" } else { "novelty" }, None).unwrap();
        let threshold = [0.0, 0.3, 0.9, 0.999][episode % 4];
        // From weak evidence to a class's log-likelihood thousands below
        // another's: far outside what an f64 probability holds.
        let scale = [0.5, 5.0, 80.0, 900.0, 4000.0][episode % 5];
        let options = ExplorationOptions { reading, ..Default::default() };
        let mut fast = Exploration::with_options(options, classes, locations, threshold);
        let mut exact = Reference::new(reading, classes, locations, threshold);
        let mut location = rng.random_range(0..locations);
        for step in 1..=40 {
            let mut likelihood = contact(&mut rng, classes, scale);
            // Now and then, evidence that brings the least likely class back.
            if step % 7 == 0 {
                let least = (0..classes)
                    .min_by(|&a, &b| exact.posterior()[a].total_cmp(&exact.posterior()[b]))
                    .unwrap();
                likelihood[least] = 0.0;
                recovered += 1;
            }
            fast.observe(location, &likelihood);
            exact.observe(location, &likelihood);
            let posterior: Vec<f64> = exact.posterior().iter().map(|l| l.exp()).collect();
            close("posterior", step, fast.posterior().linear(), &posterior);
            for s in 0..locations {
                let belief: Vec<f64> = exact.beliefs()[s].iter().map(|l| l.exp()).collect();
                close("belief", step, fast.location_belief(s), &belief);
            }
            let interestingness = exact.interestingness();
            close("interestingness", step, fast.interestingness(), &interestingness);
            assert_eq!(fast.posterior().map_class(), exact.map(), "step {step}: MAP class");
            // The choice is among the reference's exact ties for the best.
            let novelty = policy.name() == "novelty";
            let best = interestingness.iter().copied().fold(
                if novelty { f64::NEG_INFINITY } else { f64::INFINITY },
                |a, b| {
                    if novelty { a.max(b) } else { a.min(b) }
                },
            );
            location = policy.choose(&fast, &mut rng);
            let gap = interestingness[location] - best;
            assert!(
                gap.abs() <= 1e-12,
                "step {step}: {} chose {location}, {gap:e} from the reference's best {best}",
                policy.name()
            );
            if interestingness[location] != best {
                // Values the reference itself cannot tell apart (both
                // within rounding of the best, e.g. beliefs at the edge of
                // floating-point range): not an exact tie, not a choice.
                near_ties += 1;
            }
            steps += 1;
        }
    }
    assert_eq!(steps, 1200 * 40);
    assert!(recovered > 0);
    // Outside the exact ties only where the reference's values are within
    // rounding of each other, and rarely.
    assert!(near_ties * 1000 < steps, "{near_ties} of {steps} choices outside the exact ties");
    eprintln!("{near_ties} of {steps} choices among values within 1e-12 of the best, not exactly tied");
}

#[test]
fn a_class_out_of_floating_point_range_comes_back_as_in_log_space() {
    // Class 1 falls 2,000 below class 0 (e^−2000 is no f64), then gains
    // 1,000 a contact: after three it leads, exactly as in log space.
    let mut fast = Exploration::new(2, 1, 0.9);
    let mut exact = Reference::new(Reading::Located, 2, 1, 0.9);
    for likelihood in [[0.0, -2000.0], [-1000.0, 0.0], [-1000.0, 0.0], [-1000.0, 0.0]] {
        fast.observe(0, &likelihood);
        exact.observe(0, &likelihood);
        let posterior: Vec<f64> = exact.posterior().iter().map(|l| l.exp()).collect();
        close("posterior", 0, fast.posterior().linear(), &posterior);
    }
    assert_eq!(fast.posterior().map_class(), 1);
    assert!((fast.posterior().log_probabilities()[0] + 1000.0).abs() < 1e-9);
}

#[test]
fn a_reset_exploration_is_a_fresh_one_bit_for_bit() {
    use feel_perception::{Belief, Relative, Settled};
    use feel_policy::{Evidence, Perception};
    let (classes, locations) = (4, 7);
    let mut rng = EpisodeRng::seed_from_u64(9);
    for reading in Reading::ALL {
        for perception in [
            Perception::Located,
            Perception::what_where(2, locations),
            Perception::what_where(locations, locations),
        ] {
            let options = ExplorationOptions { reading, joint_wrist: false, perception };
            let mut reused = Exploration::with_options(options.clone(), classes, locations, 0.8);
            // Given each contact's belief after a uniform prior where it has
            // one (contacts of scale 3,000 take most out of range).
            let mut settled = Exploration::with_options(options.clone(), classes, locations, 0.8);
            let (mut started, mut not) = (0, 0);
            for episode in 0..30 {
                let mut fresh = Exploration::with_options(options.clone(), classes, locations, 0.8);
                reused.reset(classes, locations, 0.8);
                settled.reset(classes, locations, 0.8);
                let scale = if episode % 3 == 0 { 3000.0 } else { 3.0 };
                for _ in 0..episode % 9 + 1 {
                    let location = rng.random_range(0..locations);
                    let located = contact(&mut rng, classes, scale);
                    let everywhere: Vec<f64> =
                        (0..classes * locations).map(|_| rng.random_range(0.01..1.0)).collect();
                    let evidence = Evidence {
                        located: &located,
                        everywhere: Some(&everywhere),
                        everywhere_without_wrist: Some(&everywhere),
                        ..Evidence::default()
                    };
                    fresh.observe_evidence(location, evidence);
                    reused.observe_evidence(location, evidence);
                    let mut linear = Vec::new();
                    let max = Relative::of(&located, &mut linear);
                    let relative = Relative { max, linear: &linear };
                    let after = Belief::after_uniform(&located, relative);
                    let after_uniform = after
                        .as_ref()
                        .map(|b| Settled { probabilities: b.probabilities(), map: b.map_class() });
                    started += usize::from(after.is_some());
                    not += usize::from(after.is_none());
                    // And what-where's start from uniform hypotheses.
                    let mut start = Vec::new();
                    options.perception.what_where_start(
                        (classes, locations),
                        location,
                        &everywhere,
                        &mut start,
                    );
                    let what_where_start = (!start.is_empty()).then_some(&start[..]);
                    settled.observe_evidence(
                        location,
                        Evidence { relative: Some(relative), after_uniform, what_where_start, ..evidence },
                    );
                    let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
                    assert_eq!(bits(fresh.posterior().linear()), bits(settled.posterior().linear()));
                    assert_eq!(fresh.posterior().map_class(), settled.posterior().map_class());
                    assert_eq!(bits(fresh.interestingness()), bits(settled.interestingness()));
                    assert_eq!(bits(fresh.posterior().linear()), bits(reused.posterior().linear()));
                    assert_eq!(bits(fresh.prediction_error()), bits(reused.prediction_error()));
                    assert_eq!(bits(fresh.interestingness()), bits(reused.interestingness()));
                    assert_eq!(
                        bits(fresh.location_interestingness()),
                        bits(reused.location_interestingness())
                    );
                    assert_eq!(fresh.visits(), reused.visits());
                    // Every untouched location's I is I_0, bit for bit.
                    if let Some((touched, rest)) = reused.untouched_interestingness() {
                        let untouched = (0..locations).filter(|s| !touched.contains(s));
                        assert!(
                            untouched
                                .clone()
                                .all(|s| reused.interestingness()[s].to_bits() == rest.to_bits())
                        );
                        assert_eq!(touched.len(), reused.visits().iter().filter(|&&v| v > 0).count());
                    }
                    for s in 0..locations {
                        assert_eq!(bits(fresh.location_belief(s)), bits(reused.location_belief(s)));
                        assert_eq!(bits(fresh.location_belief(s)), bits(settled.location_belief(s)));
                    }
                }
            }
            assert!(
                started > 50 && not > 10,
                "{started} contacts given their belief after a uniform prior, {not} not"
            );
        }
    }
}
