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

/// A policy name that is none of [`POLICY_NAMES`] (nor `all`).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct UnknownPolicy(pub String);

impl std::fmt::Display for UnknownPolicy {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "unknown policy '{}': expected {} or all", self.0, POLICY_NAMES.join(", "))
    }
}

impl std::error::Error for UnknownPolicy {}

/// The policies `asked` names (`all` for every one), each once, in the
/// order first named.
pub fn policy_names(asked: &[String]) -> Result<Vec<&'static str>, UnknownPolicy> {
    let mut names: Vec<&'static str> = Vec::new();
    for name in asked {
        let these: Vec<&'static str> = if name == "all" {
            POLICY_NAMES.to_vec()
        } else {
            vec![*POLICY_NAMES.iter().find(|n| **n == name).ok_or_else(|| UnknownPolicy(name.clone()))?]
        };
        for n in these {
            if !names.contains(&n) {
                names.push(n);
            }
        }
    }
    Ok(names)
}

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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn policy_names_expand_all_once_and_refuse_unknown_ones() {
        let asked = |names: &[&str]| names.iter().map(|n| (*n).to_owned()).collect::<Vec<_>>();
        assert_eq!(policy_names(&asked(&["novelty", "all"])).unwrap()[..2], ["novelty", "passive"]);
        assert_eq!(policy_names(&asked(&["all", "sweep"])).unwrap(), POLICY_NAMES.to_vec());
        let err = policy_names(&asked(&["passive", "greedy"])).unwrap_err();
        assert_eq!(err, UnknownPolicy("greedy".into()));
        assert!(err.to_string().contains("expected passive, sweep"));
    }
}
