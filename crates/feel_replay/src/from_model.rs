//! From a trained model and loaded recordings to what replay needs: each
//! test contact's log-likelihood against every class, and the training
//! contacts' for the policies that look ahead.

use feel_model::{Dataset, ModelFile};
use feel_perception::{LogModel, Matrix, PerceptionError};
use feel_policy::{ExplorationOptions, TrainingLikelihoods};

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

/// Which scores against every location to compute for each contact.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Scoring {
    /// Every channel.
    pub everywhere: bool,
    /// The wrist channel left out.
    pub everywhere_without_wrist: bool,
}

impl Scoring {
    /// What `options` need.
    pub fn for_options(options: &ExplorationOptions) -> Scoring {
        Scoring {
            everywhere: options.needs_everywhere(),
            everywhere_without_wrist: options.needs_everywhere_without_wrist(),
        }
    }

    /// Everything any reading or perception may need.
    pub fn all() -> Scoring {
        Scoring { everywhere: true, everywhere_without_wrist: true }
    }
}

/// exp(ℓ − max ℓ): relative likelihoods in (0, 1].
fn relative(log_likelihood: Vec<f64>) -> Vec<f64> {
    let max = log_likelihood.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    log_likelihood.into_iter().map(|l| (l - max).exp()).collect()
}

/// A contact's scores: at its location, and against every location with
/// and without the wrist channel as `scoring` asks.
pub fn score_contact(
    log_model: &LogModel,
    location: usize,
    matrix: &Matrix,
    scoring: Scoring,
    source: ContactRef,
) -> Result<TestContact, PerceptionError> {
    Ok(TestContact {
        source,
        log_likelihood: log_model.contact_log_likelihood(location, matrix)?,
        everywhere: scoring
            .everywhere
            .then(|| log_model.contact_log_likelihood_everywhere(matrix, true).map(relative))
            .transpose()?,
        everywhere_without_wrist: scoring
            .everywhere_without_wrist
            .then(|| log_model.contact_log_likelihood_everywhere(matrix, false).map(relative))
            .transpose()?,
    })
}

/// The test set from `dataset`'s sessions: the model's test sessions, or
/// every session when `all_sessions` (recordings made apart from the model,
/// e.g. in another placement regime). Recording indices index
/// `dataset.sessions`.
pub fn test_set(
    model: &ModelFile,
    log_model: &LogModel,
    dataset: &Dataset,
    scoring: Scoring,
    all_sessions: bool,
) -> Result<TestSet, String> {
    model.check_fits(dataset).map_err(|e| e.to_string())?;
    let (n, locations) = (model.classes.len(), dataset.locations);
    let mut test = vec![vec![Vec::new(); locations]; n];
    let chosen =
        dataset.sessions.iter().enumerate().filter(|(_, s)| all_sessions || model.split.is_test(s.session));
    for (r, session) in chosen {
        let class = model.classes.iter().position(|c| *c == session.object).ok_or_else(|| {
            format!("{}: object {} is not a class of the model", session.path.display(), session.object)
        })?;
        for (index, location, matrix) in &session.contacts {
            let source = ContactRef { recording: r as u32, contact: *index };
            let contact = score_contact(log_model, *location, matrix, scoring, source)
                .map_err(|e| format!("{} contact {index}: {e}", session.path.display()))?;
            test[class][*location].push(contact);
        }
    }
    TestSet::new(&model.classes, test).map_err(|e: ReplayError| e.to_string())
}

/// Precomputes likelihoods. Test contacts come from the model's test
/// sessions; training contacts from its training sessions. `ContactRef`
/// recording indices index `dataset.sessions`.
pub fn likelihoods(
    model: &ModelFile,
    log_model: &LogModel,
    dataset: &Dataset,
    options: &ExplorationOptions,
) -> Result<(TestSet, TrainingLikelihoods), String> {
    let test = test_set(model, log_model, dataset, Scoring::for_options(options), false)?;
    Ok((test, training_likelihoods(model, log_model, dataset)?))
}
