//! Per (policy, β): error and reaction time per object, then mean and sd over
//! objects, as the paper reports them (METHOD.md §5).

use crate::EpisodeResult;

/// One line of the summary table.
#[derive(Debug, Clone, PartialEq)]
pub struct Row {
    /// Index into the run's policies.
    pub policy: usize,
    /// Index into the thresholds.
    pub threshold: usize,
    /// Episodes.
    pub episodes: u64,
    /// Mean over objects of the error, %.
    pub error_mean_percent: f64,
    /// Standard deviation over objects of the error, % (n − 1).
    pub error_sd_percent: f64,
    /// Mean over objects of the mean reaction time, contacts.
    pub contacts_mean: f64,
    /// Standard deviation over objects of the mean reaction time (n − 1).
    pub contacts_sd: f64,
    /// Episodes stopped by the cap.
    pub capped: u64,
    /// Error among the capped episodes, % (NaN when none was capped).
    pub capped_error_percent: f64,
    /// Mean distinct locations touched per episode.
    pub distinct_locations_mean: f64,
    /// Fraction of all contacts that returned to a location already touched.
    pub revisit_fraction: f64,
    /// Mean MAP-class changes per episode.
    pub map_changes_mean: f64,
}

/// Mean and sample standard deviation (n − 1; 0 for a single value).
pub fn mean_sd(values: &[f64]) -> (f64, f64) {
    let n = values.len() as f64;
    let mean = values.iter().sum::<f64>() / n;
    let sd = if values.len() > 1 {
        (values.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1.0)).sqrt()
    } else {
        0.0
    };
    (mean, sd)
}

/// Summarises episodes (in any order) over `classes` objects.
pub fn summarise(episodes: &[EpisodeResult], policies: usize, thresholds: usize, classes: usize) -> Vec<Row> {
    let mut tally = Tally::new(policies, thresholds, classes);
    for e in episodes {
        tally.add(e);
    }
    tally.rows()
}

/// One (policy, β, class)'s counts: episodes, wrong, contacts, capped.
type Counts = (u64, u64, u64, u64);

/// What [`summarise`] counts, counted an episode at a time: a replay's
/// summary without keeping its episodes.
#[derive(Debug, Clone)]
pub struct Tally {
    /// [policy][threshold][class] → (episodes, wrong, contacts, capped)
    cells: Vec<Vec<Vec<Counts>>>,
    /// [policy][threshold] → (capped wrong, distinct locations, map changes)
    paths: Vec<Vec<(u64, u64, u64)>>,
}

impl Tally {
    /// Nothing counted yet.
    pub fn new(policies: usize, thresholds: usize, classes: usize) -> Tally {
        Tally {
            cells: vec![vec![vec![(0, 0, 0, 0); classes]; thresholds]; policies],
            paths: vec![vec![(0, 0, 0); thresholds]; policies],
        }
    }

    /// Counts one episode.
    pub fn add(&mut self, e: &EpisodeResult) {
        let cell = &mut self.cells[e.policy][e.threshold][e.true_class];
        let wrong = e.decided_class != e.true_class;
        cell.0 += 1;
        cell.1 += u64::from(wrong);
        cell.2 += e.contacts as u64;
        cell.3 += u64::from(e.capped);
        let path = &mut self.paths[e.policy][e.threshold];
        path.0 += u64::from(e.capped && wrong);
        path.1 += u64::from(e.diagnostics.distinct_locations);
        path.2 += u64::from(e.diagnostics.map_changes);
    }

    /// One row per (policy, β) with episodes, in order.
    pub fn rows(&self) -> Vec<Row> {
        let mut rows = Vec::new();
        for (p, per_threshold) in self.cells.iter().enumerate() {
            for (t, per_class) in per_threshold.iter().enumerate() {
                let seen: Vec<_> = per_class.iter().filter(|c| c.0 > 0).collect();
                if seen.is_empty() {
                    continue;
                }
                let errors: Vec<f64> = seen.iter().map(|c| 100.0 * c.1 as f64 / c.0 as f64).collect();
                let contacts: Vec<f64> = seen.iter().map(|c| c.2 as f64 / c.0 as f64).collect();
                let (error_mean_percent, error_sd_percent) = mean_sd(&errors);
                let (contacts_mean, contacts_sd) = mean_sd(&contacts);
                let episodes: u64 = seen.iter().map(|c| c.0).sum();
                let all_contacts: u64 = seen.iter().map(|c| c.2).sum();
                let capped: u64 = seen.iter().map(|c| c.3).sum();
                let (capped_wrong, distinct, changes) = self.paths[p][t];
                rows.push(Row {
                    policy: p,
                    threshold: t,
                    episodes,
                    error_mean_percent,
                    error_sd_percent,
                    contacts_mean,
                    contacts_sd,
                    capped,
                    capped_error_percent: 100.0 * capped_wrong as f64 / capped as f64,
                    distinct_locations_mean: distinct as f64 / episodes as f64,
                    revisit_fraction: (all_contacts - distinct) as f64 / all_contacts as f64,
                    map_changes_mean: changes as f64 / episodes as f64,
                });
            }
        }
        rows
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn episode(true_class: usize, decided_class: usize, contacts: usize) -> EpisodeResult {
        EpisodeResult {
            policy: 0,
            threshold: 0,
            repetition: 0,
            true_class,
            decided_class,
            contacts,
            capped: contacts == 100,
            first_location: 0,
            diagnostics: crate::Diagnostics {
                distinct_locations: contacts.min(30) as u32,
                map_changes: 1,
                yaw_offset: None,
            },
            steps: None,
        }
    }

    #[test]
    fn mean_and_sd_are_over_objects() {
        // Class 0: 1 of 2 wrong (50 %), contacts 2 and 4 (mean 3).
        // Class 1: 0 of 1 wrong (0 %), contacts 100, capped.
        let rows = summarise(&[episode(0, 1, 2), episode(0, 0, 4), episode(1, 1, 100)], 1, 1, 2);
        let row = &rows[0];
        assert_eq!(row.episodes, 3);
        assert!((row.error_mean_percent - 25.0).abs() < 1e-12);
        assert!((row.error_sd_percent - (2.0f64 * 25.0 * 25.0).sqrt()).abs() < 1e-12);
        assert!((row.contacts_mean - 51.5).abs() < 1e-12);
        assert_eq!(row.capped, 1);
        assert_eq!(row.capped_error_percent, 0.0);
        // Distinct 2, 4, 30 of 106 contacts.
        assert!((row.distinct_locations_mean - 12.0).abs() < 1e-12);
        assert!((row.revisit_fraction - 70.0 / 106.0).abs() < 1e-12);
        assert_eq!(row.map_changes_mean, 1.0);
    }
}
