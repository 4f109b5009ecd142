//! One module per policy; [`policy_by_name`] is the only list of them.

mod familiarity;
mod infogain;
mod novelty;
mod passive;
mod sweep;

use crate::Policy;

pub use infogain::TrainingLikelihoods;

/// Every policy, in the order `--policy all` runs them.
pub const POLICY_NAMES: [&str; 5] = ["passive", "sweep", "familiarity", "novelty", "infogain"];

/// The policy called `name`. `training` is needed by the policies that look
/// ahead (infogain); `None` makes them unavailable.
pub fn policy_by_name(name: &str, training: Option<&TrainingLikelihoods>) -> Option<Box<dyn Policy>> {
    match name {
        "passive" => Some(Box::new(passive::Passive)),
        "sweep" => Some(Box::new(sweep::Sweep)),
        "familiarity" => Some(Box::new(familiarity::Familiarity)),
        "novelty" => Some(Box::new(novelty::Novelty)),
        "infogain" => training.map(|t| Box::new(infogain::InfoGain::new(t.clone())) as Box<dyn Policy>),
        _ => None,
    }
}
