//! The off-line experiment (paper §IV-A, METHOD.md §5): the rig is the recorded
//! test sessions. A contact at location s of true object n is one of that
//! object's recorded test contacts at s, drawn uniformly with the episode's
//! own random stream. Each contact's log-likelihood against every class is
//! computed once, up front, so an episode step is a few vector operations.
//!
//! Every episode has its own stream derived from (seed, policy, β,
//! repetition); episodes run in parallel over fixed blocks whose results are
//! combined in order, so results are byte-identical for any thread count.
//!
//! No I/O: results are returned as values; the CLI writes them.

mod engine;
mod from_model;
mod summary;

pub use engine::{
    ContactRef, Diagnostics, Draws, EpisodeConfig, EpisodeEnd, EpisodeResult, Interestingness, ReplayError,
    ReplayOptions, ReplayResults, ReplayTotals, Step, StepView, Streamed, TestContact, TestSet, Touch,
    Touched, Visits, episode_rng, replay, replay_streamed, run_episode, run_episode_in,
};
pub use from_model::{
    LikelihoodError, Scoring, likelihoods, policy_for_model, score_contact, test_set, training_likelihoods,
};
pub use summary::{Row, Tally, mean_sd, summarise};
