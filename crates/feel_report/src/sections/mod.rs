//! The report's sections, in the order they appear: the opening and how
//! the results stand beside the paper (here), then per mode the figures
//! and tables of [`results`], and the provenance.

pub(crate) mod comparison;
pub(crate) mod diagnostics;
pub(crate) mod maps;
pub(crate) mod provenance;
pub(crate) mod results;
pub(crate) mod timelines;

use crate::doc::Block;
use crate::error::ReportError;
use crate::figures::Figures;
use crate::inputs::Inputs;
use crate::options::ReportOptions;
use crate::stats::Series;
use crate::text::short;
use crate::world::{input_channels, paper_hand, protocol_statement};
use crate::{plot, study};

/// What every section reads.
pub(crate) struct Context<'a> {
    /// The results.
    pub(crate) inputs: &'a Inputs,
    /// How to report them.
    pub(crate) options: &'a ReportOptions,
    /// Every class, in first-seen order.
    pub(crate) classes: &'a [String],
    /// Every series.
    pub(crate) all: &'a [Series],
    /// Whether the results are comparable with the paper's.
    pub(crate) paper_world: bool,
    /// Whether they come from more than one model.
    pub(crate) mixed: bool,
    /// Which rigs they were recorded on, in words.
    pub(crate) rigs: String,
}

/// Refuses results of several models unless they are allowed.
pub(crate) fn refuse_mixed(inputs: &Inputs, options: &ReportOptions) -> Result<(), ReportError> {
    let models = inputs.models();
    if models.len() <= 1 || options.allow_mixed {
        return Ok(());
    }
    let list = models
        .iter()
        .map(|m| {
            let seen = inputs
                .offline
                .iter()
                .filter(|r| r.model_blake3() == m)
                .map(|r| feel_results::paths::shown_path(&r.dir))
                .chain(
                    inputs
                        .live
                        .iter()
                        .filter(|e| &e.model_blake3 == m)
                        .map(|e| feel_results::paths::shown_path(&e.path)),
                )
                .next()
                .unwrap_or_default();
            format!("{} in {seen}", short(m))
        })
        .collect::<Vec<_>>()
        .join("; ");
    Err(ReportError::MixedModels { count: models.len(), list })
}

/// The title and what the report is made of.
pub(crate) fn opening(cx: &Context<'_>) -> Vec<Block> {
    let inputs = cx.inputs;
    vec![
        Block::Heading(1, "feel report".into()),
        Block::Text(format!(
            "{} off-line results folder(s), {} live episode(s), {} model(s), classes: {}. Error rates are per object, then mean ± sd over objects (docs/METHOD.md §5); the 95 % interval is the Wilson score interval of the pooled error rate over all episodes of the row.",
            inputs.offline.len(),
            inputs.live.len(),
            inputs.models().len(),
            cx.classes.join(", ")
        )),
    ]
}

/// Beside the paper (its world) or, for another world, why there is no
/// published reference; then why ours differ, from a study.
pub(crate) fn beside_paper(
    cx: &Context<'_>,
    figures: &mut Figures,
    blocks: &mut Vec<Block>,
) -> Result<(), ReportError> {
    if cx.paper_world {
        blocks.push(Block::Heading(2, "Beside the paper".into()));
        blocks.push(Block::Text(cx.rigs.clone()));
        comparison::comparison(cx.all, blocks);
    } else {
        blocks.push(Block::Heading(2, "No published reference".into()));
        let hand = if paper_hand(cx.inputs) {
            String::new()
        } else {
            let hands: Vec<String> = input_channels(cx.inputs).iter().map(|c| c.join(", ")).collect();
            format!(" with a hand of channels {}", hands.join("; "))
        };
        blocks.push(Block::Text(format!(
            "The paper's numbers are for a Barrett BH8 hand (channels {}) on its six objects ({}) explored at 30 locations 12° apart with 50 samples per contact; these results are for {} on {}{hand}. There is no published reference for them: the tables and figures below are judged on their own, and no paper values are shown.",
            feel_log::CHANNEL_NAMES.join(", "),
            feel_rig::OBJECT_NAMES.join(", "),
            cx.classes.join(", "),
            protocol_statement(cx.inputs)
        )));
    }
    match cx.inputs.studies.first().filter(|_| cx.paper_world) {
        Some(study) => {
            let mut charts = Vec::new();
            for (stem, caption, chart) in study::charts(study) {
                charts.push(figures.add(stem, caption, plot::bars(&chart))?);
            }
            blocks.extend(study::why_section(study, &cx.rigs, charts));
        }
        None if cx.paper_world => blocks.push(Block::Text(
            "Why ours differ from the paper's: give the report a study folder (feel study; cargo xtask reproduce writes one) for the evidence: readings, draws, placement regimes and diagnostics.".into(),
        )),
        None => {}
    }
    Ok(())
}
