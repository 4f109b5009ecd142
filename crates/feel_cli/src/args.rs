//! Arguments and value parsers more than one command shares.

use anyhow::Result;
use clap::Args;

use crate::usage;

/// Most belief thresholds one run may have.
const MAX_THRESHOLDS: usize = 1000;

/// The paper's thresholds: 0.00, 0.05, …, 0.95 and 0.99.
pub const PAPER_THRESHOLDS: &str = "0:0.05:0.95,0.99";

/// The episodes of an off-line replay (`feel replay`, `feel study`).
#[derive(Args, Clone, Copy, Debug)]
pub struct EpisodeArgs {
    /// Repetitions per policy and threshold (per cell in feel study).
    #[arg(long, default_value_t = 10_000)]
    pub repeats: u32,
    /// Seed of every episode's random stream.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Most contacts per episode; an episode that reaches it decides and counts as capped.
    #[arg(long, default_value_t = 100)]
    pub cap: usize,
}

impl EpisodeArgs {
    /// The bounds every replay-like command puts on repetitions and the cap.
    pub fn check(&self) -> Result<()> {
        if !(1..=10_000_000).contains(&self.repeats) {
            return Err(usage(format!("--repeats {} is not 1 to 10,000,000", self.repeats)));
        }
        check_cap(self.cap)
    }
}

/// The bounds on `--cap`.
pub fn check_cap(cap: usize) -> Result<()> {
    if !(1..=100_000).contains(&cap) {
        return Err(usage(format!("--cap {cap} is not 1 to 100,000")));
    }
    Ok(())
}

/// The policies `--policy` names (`all` for every one), each once.
pub fn policy_names(asked: &[String]) -> Result<Vec<&'static str>> {
    feel_policy::policy_names(asked).map_err(|e| usage(e.to_string()))
}

/// Parses `0:0.05:0.95,0.99`.
pub fn parse_thresholds(text: &str) -> Result<Vec<f64>> {
    let mut values = Vec::new();
    let number = |s: &str| -> Result<f64> {
        s.trim().parse::<f64>().map_err(|_| usage(format!("threshold '{s}' is not a number")))
    };
    for part in text.split(',').map(str::trim).filter(|p| !p.is_empty()) {
        let pieces: Vec<&str> = part.split(':').collect();
        match pieces[..] {
            [single] => values.push(number(single)?),
            [start, step, end] => {
                let (start, step, end) = (number(start)?, number(step)?, number(end)?);
                if step.is_nan() || step <= 0.0 || end < start {
                    return Err(usage(format!(
                        "threshold range '{part}' needs a positive step and end ≥ start"
                    )));
                }
                let count = ((end - start) / step + 1e-9).floor();
                if count.is_nan() || count >= MAX_THRESHOLDS as f64 {
                    return Err(usage(format!(
                        "threshold range '{part}' has {count} steps; at most {MAX_THRESHOLDS} thresholds"
                    )));
                }
                let count = count as u64;
                for i in 0..=count {
                    // Rounded so 0.15 is 0.15, not 0.15000000000000002.
                    values.push(((start + step * i as f64) * 1e10).round() / 1e10);
                }
            }
            _ => return Err(usage(format!("'{part}' is neither a threshold nor a start:step:end range"))),
        }
    }
    if values.is_empty() {
        return Err(usage(format!("no thresholds in '{text}'")));
    }
    if values.len() > MAX_THRESHOLDS {
        return Err(usage(format!("{} thresholds; at most {MAX_THRESHOLDS}", values.len())));
    }
    for &v in &values {
        if !(0.0..1.0).contains(&v) {
            return Err(usage(format!("threshold {v} is outside [0, 1)")));
        }
    }
    values.dedup();
    Ok(values)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paper_thresholds_parse_to_21_values() {
        let t = parse_thresholds(PAPER_THRESHOLDS).unwrap();
        assert_eq!(t.len(), 21);
        assert_eq!(t[3], 0.15);
        assert_eq!(t[19], 0.95);
        assert_eq!(t[20], 0.99);
        assert_eq!(parse_thresholds("0.0, 0.5,0.99").unwrap(), [0.0, 0.5, 0.99]);
        assert!(parse_thresholds("1.0").is_err());
        assert!(parse_thresholds("0:0:1").is_err());
        assert!(parse_thresholds("x").is_err());
    }
}
