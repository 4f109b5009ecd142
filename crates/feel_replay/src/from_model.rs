//! From a trained model and loaded recordings to what replay needs: each
//! test contact's log-likelihood against every class, and the training
//! contacts' for the policies that look ahead.

use feel_model::{Dataset, ModelFile};
use feel_perception::LogModel;
use feel_policy::TrainingLikelihoods;

use crate::{ContactRef, ReplayError, TestContact, TestSet};

/// Precomputes likelihoods. Test contacts come from the model's test
/// sessions; training contacts from its training sessions. `ContactRef`
/// recording indices index `dataset.sessions`.
pub fn likelihoods(
    model: &ModelFile,
    log_model: &LogModel,
    dataset: &Dataset,
) -> Result<(TestSet, TrainingLikelihoods), String> {
    model.check_fits(dataset).map_err(|e| e.to_string())?;
    let (n, locations) = (model.classes.len(), dataset.locations);
    let mut test = vec![vec![Vec::new(); locations]; n];
    let mut training = vec![vec![Vec::new(); n]; locations];
    for (r, session) in dataset.sessions.iter().enumerate() {
        let class = model.classes.iter().position(|c| *c == session.object).ok_or("class vanished")?;
        let is_test = model.split.is_test(session.session);
        for (index, location, matrix) in &session.contacts {
            let log_likelihood = log_model
                .contact_log_likelihood(*location, matrix)
                .map_err(|e| format!("{} contact {index}: {e}", session.path.display()))?;
            if is_test {
                test[class][*location].push(TestContact {
                    source: ContactRef { recording: r as u32, contact: *index },
                    log_likelihood,
                });
            } else {
                training[*location][class].push(log_likelihood);
            }
        }
    }
    let test = TestSet::new(&model.classes, test).map_err(|e: ReplayError| e.to_string())?;
    Ok((test, TrainingLikelihoods::new(n, training)))
}
