//! Single-contact classification: every contact scored alone.

use feel_perception::{LogModel, argmax};

use crate::{Dataset, ModelError, ModelFile};

/// Confusion counts of single contacts, overall and per location.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Evaluation {
    /// Class names.
    pub classes: Vec<String>,
    /// `[location][true][decided]`.
    pub per_location: Vec<Vec<Vec<u64>>>,
}

impl Evaluation {
    /// `[true][decided]` over all locations.
    pub fn confusion(&self) -> Vec<Vec<u64>> {
        let n = self.classes.len();
        let mut total = vec![vec![0; n]; n];
        for location in &self.per_location {
            for (t, row) in location.iter().enumerate() {
                for (d, v) in row.iter().enumerate() {
                    total[t][d] += v;
                }
            }
        }
        total
    }

    /// (wrong, total) of a confusion matrix.
    pub fn errors(matrix: &[Vec<u64>]) -> (u64, u64) {
        let total: u64 = matrix.iter().flatten().sum();
        let right: u64 = (0..matrix.len()).map(|i| matrix[i][i]).sum();
        (total - right, total)
    }
}

/// Scores every contact of the sessions `include` accepts, alone.
pub fn single_contacts(
    model: &ModelFile,
    log_model: &LogModel,
    dataset: &Dataset,
    include: &dyn Fn(u32) -> bool,
) -> Result<Evaluation, ModelError> {
    model.check_fits(dataset)?;
    let n = model.classes.len();
    let mut per_location = vec![vec![vec![0u64; n]; n]; dataset.locations];
    let mut likelihood = vec![0.0; n];
    for session in dataset.sessions.iter().filter(|s| include(s.session)) {
        let truth = model.classes.iter().position(|c| *c == session.object).unwrap_or(0);
        for (index, location, matrix) in &session.contacts {
            log_model.contact_log_likelihood_into(*location, matrix, &mut likelihood).map_err(|e| {
                ModelError::Mismatch(format!("{} contact {index}: {e}", session.path.display()))
            })?;
            per_location[*location][truth][argmax(&likelihood)] += 1;
        }
    }
    Ok(Evaluation { classes: model.classes.clone(), per_location })
}
