//! The options that say how an episode perceives and reads its beliefs
//! (docs/METHOD.md §4), shared by `replay`, `explore` and `study`.

use clap::{Args, ValueEnum};
use feel_policy::{ExplorationOptions, Perception, Reading};

/// The reading of the prediction error (Eq. 9).
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum ReadingArg {
    /// e(s) = B[s][ĉ] − β: the location's own belief in the MAP class (default).
    Located,
    /// e(s) = max_n B[s][n] − β: the location's own confidence.
    LocationMax,
    /// e(s) = P(s′ = s) − β: the location marginal of the joint (class, location) posterior.
    JointMarginal,
    /// e(n, s′) = P(n, s′) − β per pair; the policy chooses a pair and goes to its location.
    JointPair,
}

impl ReadingArg {
    pub fn reading(self) -> Reading {
        match self {
            ReadingArg::Located => Reading::Located,
            ReadingArg::LocationMax => Reading::LocationMax,
            ReadingArg::JointMarginal => Reading::JointMarginal,
            ReadingArg::JointPair => Reading::JointPair,
        }
    }
}

/// What the class decision is made on.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum PerceptionArg {
    /// Each contact scored at the location it was made (the paper; default).
    Located,
    /// Hypotheses (class, object yaw offset); wrist channel left out; decisions on the class marginal.
    WhatWhere,
}

/// on or off.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum Switch {
    On,
    Off,
}

#[derive(Args, Debug, Clone)]
pub struct PerceiveArgs {
    /// Reading of the prediction error, Eq. 9 (docs/METHOD.md §4).
    #[arg(long, value_enum, default_value = "located")]
    pub reading: ReadingArg,
    /// Joint readings: score contacts with the wrist-yaw channel too.
    #[arg(long, value_enum, default_value = "off")]
    pub joint_yaw: Switch,
    /// Perception: located, or what-where when the object's yaw on its base is unknown.
    #[arg(long, value_enum, default_value = "located")]
    pub perception: PerceptionArg,
    /// What-where: yaw offsets −K..K location steps considered (default: all locations).
    #[arg(long, value_name = "K")]
    pub yaw_offsets: Option<usize>,
}

impl PerceiveArgs {
    /// The options, for `locations` locations.
    pub fn options(&self, locations: usize) -> ExplorationOptions {
        ExplorationOptions {
            reading: self.reading.reading(),
            joint_wrist: self.joint_yaw == Switch::On,
            perception: match self.perception {
                PerceptionArg::Located => Perception::Located,
                PerceptionArg::WhatWhere => {
                    Perception::what_where(self.yaw_offsets.unwrap_or(locations), locations)
                }
            },
        }
    }
}
