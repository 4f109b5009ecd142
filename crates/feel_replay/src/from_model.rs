//! From a trained model and loaded recordings to what replay needs: each
//! test contact's log-likelihood against every class, and the training
//! contacts' for the policies that look ahead.

use std::path::PathBuf;

use feel_model::{Dataset, ModelError, ModelFile};
use feel_perception::{LogModel, Matrix, PerceptionError};
use feel_policy::{ExplorationOptions, TrainingLikelihoods};
use thiserror::Error;

use crate::{ContactRef, ReplayError, TestContact, TestSet};

/// Why a model and recordings give no likelihoods.
#[derive(Debug, Error)]
pub enum LikelihoodError {
    /// The recordings do not fit the model (channels, locations, samples).
    #[error(transparent)]
    Model(#[from] ModelError),
    /// A recording's object is not one of the model's classes.
    #[error("{}: object {object} is not a class of the model", path.display())]
    NotAClass {
        /// The recording.
        path: PathBuf,
        /// Its object.
        object: String,
    },
    /// A contact could not be scored.
    #[error("{} contact {contact}: {source}", path.display())]
    Contact {
        /// The recording.
        path: PathBuf,
        /// The contact's index.
        contact: u32,
        /// Why.
        source: PerceptionError,
    },
    /// The test set cannot be replayed.
    #[error(transparent)]
    Replay(#[from] ReplayError),
    /// No policy has this name.
    #[error(transparent)]
    UnknownPolicy(#[from] feel_policy::UnknownPolicy),
}

/// The policy called `name` for a model; a look-ahead policy (infogain)
/// gets the training contacts' likelihoods, read from the model's
/// recordings (checked unchanged).
pub fn policy_for_model(
    name: &str,
    model: &ModelFile,
    log_model: &LogModel,
) -> Result<Box<dyn feel_policy::Policy>, LikelihoodError> {
    if let Some(policy) = feel_policy::policy_by_name(name, None) {
        return Ok(policy);
    }
    let dataset = model.recordings(&[])?;
    let training = training_likelihoods(model, log_model, &dataset)?;
    feel_policy::policy_by_name(name, Some(&training))
        .ok_or_else(|| feel_policy::UnknownPolicy(name.to_owned()).into())
}

/// The class index of a session's object.
fn class_of(model: &ModelFile, session: &feel_model::SessionData) -> Result<usize, LikelihoodError> {
    model.classes.iter().position(|c| *c == session.object).ok_or_else(|| LikelihoodError::NotAClass {
        path: session.path.clone(),
        object: session.object.clone(),
    })
}

fn contact_error(
    session: &feel_model::SessionData,
    contact: u32,
) -> impl FnOnce(PerceptionError) -> LikelihoodError {
    let path = session.path.clone();
    move |source| LikelihoodError::Contact { path, contact, source }
}

/// The log-likelihood of every training contact of `dataset` (the model's
/// training sessions), for the policies that look ahead.
pub fn training_likelihoods(
    model: &ModelFile,
    log_model: &LogModel,
    dataset: &Dataset,
) -> Result<TrainingLikelihoods, LikelihoodError> {
    model.check_fits(dataset)?;
    let n = model.classes.len();
    let mut training = vec![vec![Vec::new(); n]; dataset.locations];
    for session in dataset.sessions.iter().filter(|s| !model.split.is_test(s.session)) {
        let class = class_of(model, session)?;
        for (index, location, matrix) in &session.contacts {
            let log_likelihood = log_model
                .contact_log_likelihood(*location, matrix)
                .map_err(contact_error(session, *index))?;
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
    let mut linear = Vec::with_capacity(log_likelihood.len());
    feel_perception::Relative::of(&log_likelihood, &mut linear);
    linear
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
) -> Result<TestSet, LikelihoodError> {
    model.check_fits(dataset)?;
    let (n, locations) = (model.classes.len(), dataset.locations);
    let mut test = vec![vec![Vec::new(); locations]; n];
    let chosen: Vec<_> = dataset
        .sessions
        .iter()
        .enumerate()
        .filter(|(_, s)| all_sessions || model.split.is_test(s.session))
        .collect();
    // Sessions scored side by side, then filed (and the first error
    // reported) in session order.
    let scored: Vec<Result<(usize, Vec<TestContact>), LikelihoodError>> = {
        use rayon::prelude::*;
        chosen
            .par_iter()
            .with_max_len(1)
            .map(|&(r, session)| {
                let class = class_of(model, session)?;
                let contacts = session
                    .contacts
                    .iter()
                    .map(|(index, location, matrix)| {
                        let source = ContactRef { recording: r as u32, contact: *index };
                        score_contact(log_model, *location, matrix, scoring, source)
                            .map_err(contact_error(session, *index))
                    })
                    .collect::<Result<Vec<_>, _>>()?;
                Ok((class, contacts))
            })
            .collect()
    };
    for (scored, (_, session)) in scored.into_iter().zip(&chosen) {
        let (class, contacts) = scored?;
        for (contact, (_, location, _)) in contacts.into_iter().zip(&session.contacts) {
            test[class][*location].push(contact);
        }
    }
    Ok(TestSet::new(&model.classes, test)?)
}

/// Precomputes likelihoods. Test contacts come from the model's test
/// sessions; training contacts from its training sessions. `ContactRef`
/// recording indices index `dataset.sessions`.
pub fn likelihoods(
    model: &ModelFile,
    log_model: &LogModel,
    dataset: &Dataset,
    options: &ExplorationOptions,
) -> Result<(TestSet, TrainingLikelihoods), LikelihoodError> {
    let test = test_set(model, log_model, dataset, Scoring::for_options(options), false)?;
    Ok((test, training_likelihoods(model, log_model, dataset)?))
}
