//! From a trained model and loaded recordings to what replay needs: each
//! test contact's log-likelihood against every class, and the training
//! contacts' for the policies that look ahead.

use feel_model::{Dataset, ModelFile};
use feel_perception::LogModel;
use feel_policy::TrainingLikelihoods;

use crate::{ContactRef, ReplayError, TestContact, TestSet};

/// The log-likelihood of every training contact of `dataset` (the model's
/// training sessions), for the policies that look ahead.
pub fn training_likelihoods(
    model: &ModelFile,
    log_model: &LogModel,
    dataset: &Dataset,
) -> Result<TrainingLikelihoods, String> {
    model.check_fits(dataset).map_err(|e| e.to_string())?;
    let n = model.classes.len();
    let mut training = vec![vec![Vec::new(); n]; dataset.locations];
    for session in dataset.sessions.iter().filter(|s| !model.split.is_test(s.session)) {
        let class = model.classes.iter().position(|c| *c == session.object).ok_or("class vanished")?;
        for (index, location, matrix) in &session.contacts {
            let log_likelihood = log_model
                .contact_log_likelihood(*location, matrix)
                .map_err(|e| format!("{} contact {index}: {e}", session.path.display()))?;
            training[*location][class].push(log_likelihood);
        }
    }
    Ok(TrainingLikelihoods::new(n, training))
}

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
    for (r, session) in dataset.sessions.iter().enumerate().filter(|(_, s)| model.split.is_test(s.session)) {
        let class = model.classes.iter().position(|c| *c == session.object).ok_or("class vanished")?;
        for (index, location, matrix) in &session.contacts {
            let log_likelihood = log_model
                .contact_log_likelihood(*location, matrix)
                .map_err(|e| format!("{} contact {index}: {e}", session.path.display()))?;
            test[class][*location].push(TestContact {
                source: ContactRef { recording: r as u32, contact: *index },
                log_likelihood,
            });
        }
    }
    let test = TestSet::new(&model.classes, test).map_err(|e: ReplayError| e.to_string())?;
    Ok((test, training_likelihoods(model, log_model, dataset)?))
}
