#![allow(clippy::unwrap_used)] // test helpers: a failure here is a test failure
//! Replay is a pure function of its inputs: the same for any thread count,
//! and each episode depends only on (seed, policy, β, repetition).

use feel_policy::{POLICY_NAMES, TrainingLikelihoods, policy_by_name};
use feel_replay::{ContactRef, Draws, ReplayOptions, TestContact, TestSet, replay, summarise};

const CLASSES: usize = 3;
const LOCATIONS: usize = 5;

/// A small synthetic test set: class n is favoured at locations ≥ n.
fn test_set() -> (TestSet, TrainingLikelihoods) {
    let mut contacts = vec![vec![Vec::new(); LOCATIONS]; CLASSES];
    let mut training = vec![vec![Vec::new(); CLASSES]; LOCATIONS];
    for n in 0..CLASSES {
        for s in 0..LOCATIONS {
            for k in 0..3u32 {
                let l: Vec<f64> = (0..CLASSES)
                    .map(|c| {
                        if c == n && s >= n { -1.0 - 0.1 * f64::from(k) } else { -1.3 + 0.05 * f64::from(k) }
                    })
                    .collect();
                training[s][n].push(l.clone());
                let source = ContactRef { recording: n as u32, contact: s as u32 * 3 + k };
                let mut contact = TestContact::located(source, l);
                // Against every (class, location), relative likelihoods: favours its own pair.
                let everywhere: Vec<f64> = (0..CLASSES * LOCATIONS)
                    .map(|i| {
                        let (c, at) = (i / LOCATIONS, i % LOCATIONS);
                        let log = if c == n && at == s {
                            -1.0 - 0.1 * f64::from(k)
                        } else {
                            -1.3 + 0.02 * at as f64
                        };
                        log.exp()
                    })
                    .collect();
                contact.everywhere = Some(everywhere.clone());
                contact.everywhere_without_wrist = Some(everywhere);
                contacts[n][s].push(contact);
            }
        }
    }
    let names: Vec<String> = (0..CLASSES).map(|c| format!("c{c}")).collect();
    (TestSet::new(&names, contacts).unwrap(), TrainingLikelihoods::new(CLASSES, training))
}

fn run(threads: usize, thresholds: Vec<f64>) -> feel_replay::ReplayResults {
    run_with(threads, thresholds, ReplayOptions::default())
}

fn run_with(threads: usize, thresholds: Vec<f64>, other: ReplayOptions) -> feel_replay::ReplayResults {
    let (test, training) = test_set();
    let boxed: Vec<_> = POLICY_NAMES.iter().map(|n| policy_by_name(n, Some(&training)).unwrap()).collect();
    let policies: Vec<&dyn feel_policy::Policy> = boxed.iter().map(|b| b.as_ref()).collect();
    let options =
        ReplayOptions { thresholds, repeats: 700, seed: 42, cap: 30, steps_below_repetition: 50, ..other };
    let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
    pool.install(|| replay(&policies, &test, &options, &|_| {})).unwrap()
}

#[test]
fn results_do_not_depend_on_the_thread_count() {
    let one = run(1, vec![0.0, 0.5, 0.9]);
    let three = run(3, vec![0.0, 0.5, 0.9]);
    assert_eq!(one, three);
    let policies = POLICY_NAMES.len();
    assert_eq!(one.episodes.len(), policies * 3 * 700);
    assert!(one.episodes.iter().filter(|e| e.steps.is_some()).count() == policies * 3 * 50);
    // Interestingness sums are bit-identical too (combined in a fixed order).
    assert_eq!(one.interestingness.len(), 2 * 3);
}

#[test]
fn every_reading_perception_and_draw_is_independent_of_the_thread_count() {
    use feel_policy::{ExplorationOptions, Perception, Reading};
    for reading in Reading::ALL {
        for perception in [Perception::Located, Perception::what_where(2, LOCATIONS)] {
            for draws in [Draws::WithReplacement, Draws::WithoutReplacement] {
                let other = ReplayOptions {
                    exploration: ExplorationOptions {
                        reading,
                        joint_wrist: false,
                        perception: perception.clone(),
                    },
                    draws,
                    ..ReplayOptions::default()
                };
                let one = run_with(1, vec![0.5, 0.9], other.clone());
                let three = run_with(3, vec![0.5, 0.9], other);
                assert_eq!(one, three, "{reading:?} {perception:?} {draws:?}");
                // Sweep never revisits before touching every location.
                let sweep = POLICY_NAMES.iter().position(|p| *p == "sweep").unwrap();
                for e in one.episodes.iter().filter(|e| e.policy == sweep) {
                    assert_eq!(e.diagnostics.distinct_locations as usize, e.contacts.min(LOCATIONS));
                }
            }
        }
    }
}

#[test]
fn an_episode_depends_only_on_its_own_coordinates() {
    // Adding a threshold changes no other threshold's episodes.
    let a = run(2, vec![0.5]);
    let b = run(2, vec![0.0, 0.5]);
    let pick = |r: &feel_replay::ReplayResults, t: usize| {
        r.episodes
            .iter()
            .filter(|e| e.threshold == t)
            .map(|e| (e.policy, e.repetition, e.true_class, e.decided_class, e.contacts, e.first_location))
            .collect::<Vec<_>>()
    };
    assert_eq!(pick(&a, 0), pick(&b, 1));
}

#[test]
fn threshold_zero_decides_after_one_contact_and_higher_thresholds_take_longer() {
    let results = run(2, vec![0.0, 0.9]);
    let rows = summarise(&results.episodes, POLICY_NAMES.len(), 2, CLASSES);
    for row in &rows {
        if row.threshold == 0 {
            assert_eq!(row.contacts_mean, 1.0);
        } else {
            assert!(row.contacts_mean > 1.5, "{row:?}");
        }
    }
    // Every step's posterior sums to one.
    for e in results.episodes.iter().filter_map(|e| e.steps.as_ref()) {
        for s in e {
            assert!((s.posterior.iter().sum::<f64>() - 1.0).abs() < 1e-12);
        }
    }
}

/// A policy as another, except that it says it reads the locations: the
/// engine then keeps every location's belief and reading up to date.
struct ReadsLocations<'a>(&'a dyn feel_policy::Policy);

impl feel_policy::Policy for ReadsLocations<'_> {
    fn name(&self) -> &'static str {
        self.0.name()
    }
    fn uses_interestingness(&self) -> bool {
        self.0.uses_interestingness()
    }
    fn choose(&self, exploration: &feel_policy::Exploration, rng: &mut feel_policy::EpisodeRng) -> usize {
        self.0.choose(exploration, rng)
    }
}

#[test]
fn a_policy_that_reads_no_location_gets_the_episodes_of_a_full_update_from_the_posterior_alone() {
    use feel_policy::{ExplorationOptions, Perception, Reading};
    let (test, training) = test_set();
    let boxed: Vec<_> = ["passive", "sweep", "infogain"]
        .iter()
        .map(|n| policy_by_name(n, Some(&training)).unwrap())
        .collect();
    let alone: Vec<&dyn feel_policy::Policy> = boxed.iter().map(|b| b.as_ref()).collect();
    assert!(alone.iter().all(|p| !p.reads_locations()));
    let wrapped: Vec<ReadsLocations<'_>> = alone.iter().map(|&p| ReadsLocations(p)).collect();
    let full: Vec<&dyn feel_policy::Policy> = wrapped.iter().map(|w| w as &dyn feel_policy::Policy).collect();
    for reading in Reading::ALL {
        for perception in
            [Perception::Located, Perception::what_where(2, LOCATIONS), Perception::what_where(1, LOCATIONS)]
        {
            for draws in [Draws::WithReplacement, Draws::WithoutReplacement] {
                let options = ReplayOptions {
                    exploration: ExplorationOptions {
                        reading,
                        joint_wrist: false,
                        perception: perception.clone(),
                    },
                    draws,
                    thresholds: vec![0.5, 0.9, 0.99],
                    repeats: 200,
                    seed: 11,
                    cap: 30,
                    steps_below_repetition: 200,
                };
                let a = replay(&alone, &test, &options, &|_| {}).unwrap();
                let b = replay(&full, &test, &options, &|_| {}).unwrap();
                assert_eq!(a, b, "{reading:?} {perception:?} {draws:?}");
                let bits = |r: &feel_replay::ReplayResults| -> Vec<u64> {
                    r.episodes
                        .iter()
                        .flat_map(|e| e.steps.iter().flatten())
                        .flat_map(|s| s.posterior.iter().map(|p| p.to_bits()))
                        .collect()
                };
                let (bits_a, bits_b) = (bits(&a), bits(&b));
                assert!(bits_a.len() > 10_000, "{}", bits_a.len());
                assert_eq!(bits_a, bits_b, "{reading:?} {perception:?} {draws:?}");
            }
        }
    }
}

#[test]
fn a_streamed_replay_hands_its_sink_every_episode_in_order_and_stops_at_its_first_error() {
    use feel_replay::{Streamed, replay_streamed};
    let (test, training) = test_set();
    let boxed: Vec<_> = POLICY_NAMES.iter().map(|n| policy_by_name(n, Some(&training)).unwrap()).collect();
    let policies: Vec<&dyn feel_policy::Policy> = boxed.iter().map(|b| b.as_ref()).collect();
    // 40 blocks a (policy, β) cell: batches of 64 blocks span two cells.
    let options = ReplayOptions {
        thresholds: vec![0.5, 0.9],
        repeats: 40 * 256,
        seed: 7,
        cap: 30,
        ..Default::default()
    };
    let whole = replay(&policies, &test, &options, &|_| {}).unwrap();
    for threads in [1, 2] {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        let mut streamed = Vec::new();
        pool.install(|| {
            replay_streamed(&policies, &test, &options, &|_| {}, &mut |batch| {
                streamed.extend(batch);
                Ok::<(), String>(())
            })
        })
        .unwrap();
        assert_eq!(streamed, whole.episodes, "{threads} threads");
        // Each cell's totals count its own episodes' contacts, per class,
        // however the batches cut across cells.
        assert_eq!(whole.visits.len(), policies.len() * 2);
        for visits in &whole.visits {
            for (class, row) in visits.contacts.iter().enumerate() {
                let made: usize = whole
                    .episodes
                    .iter()
                    .filter(|e| {
                        (e.policy, e.threshold, e.true_class) == (visits.policy, visits.threshold, class)
                    })
                    .map(|e| e.contacts)
                    .sum();
                assert_eq!(
                    row.iter().sum::<u64>(),
                    made as u64,
                    "cell {:?}",
                    (visits.policy, visits.threshold)
                );
            }
        }
        // A sink that fails on its third call is not called again, and
        // its error is the replay's.
        let mut calls = 0;
        let failed = pool.install(|| {
            replay_streamed(&policies, &test, &options, &|_| {}, &mut |_| {
                calls += 1;
                if calls == 3 { Err("disk full".to_owned()) } else { Ok(()) }
            })
        });
        assert!(matches!(failed, Err(Streamed::Sink(ref e)) if e == "disk full"), "{threads} threads");
        assert_eq!(calls, 3, "{threads} threads");
    }
}

#[test]
fn a_replay_of_no_repetitions_has_every_cell_s_totals_and_no_episode() {
    let (test, training) = test_set();
    let boxed: Vec<_> = POLICY_NAMES.iter().map(|n| policy_by_name(n, Some(&training)).unwrap()).collect();
    let policies: Vec<&dyn feel_policy::Policy> = boxed.iter().map(|b| b.as_ref()).collect();
    let options = ReplayOptions { thresholds: vec![0.5, 0.9], repeats: 0, cap: 30, ..Default::default() };
    let results = replay(&policies, &test, &options, &|_| {}).unwrap();
    assert!(results.episodes.is_empty());
    let cells: Vec<(usize, usize)> = results.visits.iter().map(|v| (v.policy, v.threshold)).collect();
    let expected: Vec<(usize, usize)> = (0..policies.len()).flat_map(|p| [(p, 0), (p, 1)]).collect();
    assert_eq!(cells, expected);
    assert!(results.visits.iter().all(|v| v.contacts.iter().flatten().all(|&c| c == 0)));
    let interesting = policies.iter().filter(|p| p.uses_interestingness()).count();
    assert_eq!(results.interestingness.len(), interesting * 2);
}
