//! Live sessions' timelines: the posterior after each contact.

use super::Context;
use crate::doc::Block;
use crate::error::ReportError;
use crate::figures::{Figures, threshold_slug};
use crate::inputs::{Inputs, LiveEpisode};
use crate::plot;
use crate::stats::{Mode, Series, SeriesKey};

/// Live episodes to draw: per live series and threshold, the first `per_object` of each object.
fn timeline_groups<'a>(
    inputs: &'a Inputs,
    all: &[Series],
    classes: &[String],
    per_object: usize,
) -> Vec<(SeriesKey, f64, Vec<&'a LiveEpisode>)> {
    let mut out = Vec::new();
    if per_object == 0 {
        return out;
    }
    for s in all.iter().filter(|s| s.key.mode == Mode::Live) {
        for p in &s.points {
            let mut chosen: Vec<&LiveEpisode> = Vec::new();
            let mut objects: Vec<&str> = Vec::new();
            let mut matching: Vec<&LiveEpisode> = inputs
                .live
                .iter()
                .filter(|e| {
                    e.policy == s.key.policy
                        && e.threshold.to_bits() == p.threshold.to_bits()
                        && (s.key.model.is_empty() || e.model_blake3 == s.key.model)
                })
                .collect();
            let rank = |o: &str| classes.iter().position(|c| c == o).unwrap_or(usize::MAX);
            matching.sort_by(|a, b| {
                (rank(&a.object), a.session, a.episode, &a.path).cmp(&(
                    rank(&b.object),
                    b.session,
                    b.episode,
                    &b.path,
                ))
            });
            for e in matching {
                if objects.iter().filter(|o| **o == e.object).count() < per_object {
                    objects.push(&e.object);
                    chosen.push(e);
                }
            }
            if !chosen.is_empty() {
                out.push((s.key.clone(), p.threshold, chosen));
            }
        }
    }
    out
}

/// The posterior after each contact of the first sessions of each object,
/// per live series and threshold.
pub(crate) fn timeline_figures(
    cx: &Context<'_>,
    figures: &mut Figures,
    blocks: &mut Vec<Block>,
) -> Result<(), ReportError> {
    let per_object = cx.options.timelines_per_object;
    for (key, threshold, episodes) in timeline_groups(cx.inputs, cx.all, cx.classes, per_object) {
        let panels: Vec<plot::TimelinePanel> = episodes
            .iter()
            .map(|e| plot::TimelinePanel {
                title: format!(
                    "{} #{}: {} ({}), {} contact{}{}",
                    e.object,
                    e.session,
                    e.decided_class,
                    if e.decided_class == e.object { "right" } else { "wrong" },
                    e.steps.len(),
                    if e.steps.len() == 1 { "" } else { "s" },
                    if e.capped { ", capped" } else { "" }
                ),
                posterior: e.steps.iter().map(|s| s.posterior.clone()).collect(),
                locations: e.steps.iter().map(|s| s.location).collect(),
            })
            .collect();
        let classes = &episodes[0].classes;
        blocks.push(figures.add(
            format!("{}_timeline_{}", key.slug(), threshold_slug(threshold)),
            format!(
                "Live sessions, {}, β = {threshold:.2}: the posterior over classes after each contact, the threshold (dashed) and the location of each contact (numbers along the top); the first {per_object} session(s) of each object.",
                key.label(),
            ),
            plot::timelines(&format!("Live sessions: {}, β = {threshold:.2}", key.label()), classes, threshold, &panels),
        )?);
    }
    Ok(())
}
