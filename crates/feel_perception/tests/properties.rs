//! Invariants of the perception math, over random inputs.
#![allow(clippy::unwrap_used)] // test helpers: a failure here is a test failure

use feel_perception::{Histograms, LogModel, Matrix, ModelOptions, Posterior, TrainingContact};
use proptest::prelude::*;

const CLASSES: usize = 4;
const LOCATIONS: usize = 3;

/// Random training data: for each (class, location) one contact of a few samples.
fn training_data() -> impl Strategy<Value = Vec<Matrix>> {
    let sample = prop::array::uniform5(-2.0f64..2.0);
    let matrix = prop::collection::vec(sample, 1..6).prop_map(|rows| Matrix::from_rows(&rows));
    prop::collection::vec(matrix, CLASSES * LOCATIONS)
}

fn contact() -> impl Strategy<Value = (usize, Matrix)> {
    let matrix = prop::collection::vec(prop::array::uniform5(-3.0f64..3.0), 1..8)
        .prop_map(|rows| Matrix::from_rows(&rows));
    (0..LOCATIONS, matrix)
}

fn train(data: &[Matrix], class_of: &dyn Fn(usize) -> usize, bins: usize) -> LogModel {
    let contacts: Vec<TrainingContact<'_>> = data
        .iter()
        .enumerate()
        .map(|(i, m)| TrainingContact { class: class_of(i / LOCATIONS), location: i % LOCATIONS, matrix: m })
        .collect();
    let options = ModelOptions { bins, ..ModelOptions::default() };
    Histograms::train(&options, CLASSES, LOCATIONS, &contacts).unwrap().log_model()
}

proptest! {
    #[test]
    fn posterior_sums_to_one(likelihoods in prop::collection::vec(prop::collection::vec(-60.0f64..0.0, CLASSES), 0..40)) {
        let mut posterior = Posterior::uniform(CLASSES);
        for l in &likelihoods {
            posterior.update(l);
            let total: f64 = posterior.probabilities().iter().sum();
            prop_assert!((total - 1.0).abs() < 1e-12, "sum {}", total);
        }
    }

    #[test]
    fn permuting_classes_permutes_the_posterior(
        data in training_data(),
        contacts in prop::collection::vec(contact(), 1..6),
        bins in 1usize..20,
        rotation in 1usize..CLASSES,
    ) {
        // Class c of the original is class (c + rotation) % CLASSES of the permuted model.
        let original = train(&data, &|c| c, bins);
        let permuted = train(&data, &|c| (c + rotation) % CLASSES, bins);
        let (mut a, mut b) = (Posterior::uniform(CLASSES), Posterior::uniform(CLASSES));
        for (location, matrix) in &contacts {
            let la = original.contact_log_likelihood(*location, matrix).unwrap();
            let lb = permuted.contact_log_likelihood(*location, matrix).unwrap();
            for c in 0..CLASSES {
                prop_assert_eq!(la[c], lb[(c + rotation) % CLASSES]);
            }
            a.update(&la);
            b.update(&lb);
        }
        let (pa, pb) = (a.probabilities(), b.probabilities());
        for c in 0..CLASSES {
            prop_assert!((pa[c] - pb[(c + rotation) % CLASSES]).abs() < 1e-12);
        }
    }

    #[test]
    fn update_order_does_not_matter(
        data in training_data(),
        contacts in prop::collection::vec(contact(), 1..8),
        shuffle_seed in any::<u64>(),
    ) {
        let model = train(&data, &|c| c, 10);
        let likelihoods: Vec<Vec<f64>> =
            contacts.iter().map(|(s, m)| model.contact_log_likelihood(*s, m).unwrap()).collect();
        let mut order: Vec<usize> = (0..likelihoods.len()).collect();
        // A deterministic shuffle from the seed (Fisher–Yates with an LCG).
        let mut state = shuffle_seed;
        for i in (1..order.len()).rev() {
            state = state.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            order.swap(i, (state >> 33) as usize % (i + 1));
        }
        let (mut forward, mut shuffled) = (Posterior::uniform(CLASSES), Posterior::uniform(CLASSES));
        for l in &likelihoods {
            forward.update(l);
        }
        for &i in &order {
            shuffled.update(&likelihoods[i]);
        }
        let (pf, ps) = (forward.probabilities(), shuffled.probabilities());
        for c in 0..CLASSES {
            prop_assert!((pf[c] - ps[c]).abs() < 1e-12, "{:?} vs {:?}", pf, ps);
        }
    }

    #[test]
    fn likelihood_is_finite_and_at_most_zero(data in training_data(), (location, matrix) in contact()) {
        let model = train(&data, &|c| c, 7);
        for l in model.contact_log_likelihood(location, &matrix).unwrap() {
            prop_assert!(l.is_finite() && l <= 1e-12);
        }
    }

    #[test]
    fn every_value_gets_a_bin(min in -1e3f64..1e3, span in 1e-3f64..1e3, x in prop::num::f64::NORMAL, bins in 1usize..300) {
        let edges = feel_perception::BinEdges::spanning(min, min + span, bins);
        prop_assert!(edges.bin(x) < bins);
        prop_assert_eq!(edges.bin(min), 0);
        prop_assert_eq!(edges.bin(min + span), bins - 1);
    }
}
