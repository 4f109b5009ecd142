//! Interestingness maps and visit maps (paper Fig. 7): per series and β, a
//! panel per object of its locations around its outline.

use std::collections::BTreeMap;

use feel_results::replay::columns as col;

use super::Context;
use crate::doc::Block;
use crate::error::ReportError;
use crate::figures::{Figures, threshold_slug};
use crate::inputs::Inputs;
use crate::plot;
use crate::stats::{Mode, SeriesKey};

type MapSums = BTreeMap<(SeriesKey, u64), BTreeMap<String, Vec<(f64, u64)>>>;

/// Interestingness per (series, β): per class, per location (weighted sum, steps).
fn maps(
    inputs: &Inputs,
    mode: Mode,
    at: &[f64],
    classes: &[String],
    mixed: bool,
) -> Result<Vec<(SeriesKey, f64, Vec<plot::MapPanel>)>, ReportError> {
    let key = |policy: &str, model: &str| SeriesKey::new(mode, policy, model, mixed);
    let wanted = |b: f64| at.iter().any(|a| (a - b).abs() < 1e-9);
    let mut sums = MapSums::new();
    let mut add = |k: SeriesKey, b: f64, class: &str, location: usize, value: f64, steps: u64| {
        let per_class = sums.entry((k, b.to_bits())).or_default();
        let cells = per_class.entry(class.to_owned()).or_default();
        if cells.len() <= location {
            cells.resize(location + 1, (0.0, 0));
        }
        if steps > 0 && value.is_finite() {
            cells[location].0 += value * steps as f64;
            cells[location].1 += steps;
        }
    };
    match mode {
        Mode::Offline => {
            for run in &inputs.offline {
                let Some(table) = &run.interestingness else { continue };
                let (policy, threshold, class) =
                    (table.str(col::POLICY)?, table.f64(col::THRESHOLD)?, table.str(col::CLASS)?);
                let (location, mean, steps) = (
                    table.u32(col::LOCATION)?,
                    table.f64(col::MEAN_INTERESTINGNESS)?,
                    table.u64(col::STEPS)?,
                );
                for i in 0..policy.len() {
                    if wanted(threshold[i]) {
                        let k = key(&policy[i], run.model_blake3());
                        add(k, threshold[i], &class[i], location[i] as usize, mean[i], steps[i]);
                    }
                }
            }
        }
        Mode::Live => {
            for e in inputs.live.iter().filter(|e| wanted(e.threshold)) {
                for step in e.steps.iter().filter(|s| !s.interestingness.is_empty()) {
                    for (location, &value) in step.interestingness.iter().enumerate() {
                        add(key(&e.policy, &e.model_blake3), e.threshold, &e.object, location, value, 1);
                    }
                }
            }
        }
    }
    let mut out = Vec::new();
    for ((k, bits), per_class) in sums {
        let panels = map_panels(classes, &per_class, |cells| {
            cells.iter().map(|&(sum, n)| if n == 0 { f64::NAN } else { sum / n as f64 }).collect()
        });
        if panels.iter().any(|p| p.values.iter().any(|v| v.is_finite())) {
            out.push((k, f64::from_bits(bits), panels));
        }
    }
    Ok(out)
}

/// One map panel per class that has cells and an outline, in class order,
/// its per-location values made from the class's cells by `values`.
fn map_panels<C>(
    classes: &[String],
    per_class: &BTreeMap<String, C>,
    values: impl Fn(&C) -> Vec<f64>,
) -> Vec<plot::MapPanel> {
    classes
        .iter()
        .filter_map(|class| {
            let cells = per_class.get(class)?;
            let outline = feel_sim::top_outline_mm(class)?;
            Some(plot::MapPanel { object: class.clone(), outline, values: values(cells) })
        })
        .collect()
}

/// How often each location was touched per (series, β): per class, the
/// share of its contacts at each location (visits.parquet off-line; the
/// decisions' locations live).
fn visits(
    inputs: &Inputs,
    mode: Mode,
    at: &[f64],
    classes: &[String],
    mixed: bool,
) -> Result<Vec<(SeriesKey, f64, Vec<plot::MapPanel>)>, ReportError> {
    let key = |policy: &str, model: &str| SeriesKey::new(mode, policy, model, mixed);
    let wanted = |b: f64| at.iter().any(|a| (a - b).abs() < 1e-9);
    let mut counts: BTreeMap<(SeriesKey, u64), BTreeMap<String, Vec<u64>>> = BTreeMap::new();
    let mut add = |k: SeriesKey, b: f64, class: &str, location: usize, n: u64| {
        let cells = counts.entry((k, b.to_bits())).or_default().entry(class.to_owned()).or_default();
        if cells.len() <= location {
            cells.resize(location + 1, 0);
        }
        cells[location] += n;
    };
    match mode {
        Mode::Offline => {
            for run in &inputs.offline {
                let Some(table) = &run.visits else { continue };
                let (policy, threshold, class) =
                    (table.str(col::POLICY)?, table.f64(col::THRESHOLD)?, table.str(col::CLASS)?);
                let (location, contacts) = (table.u32(col::LOCATION)?, table.u64(col::CONTACTS)?);
                for i in 0..policy.len() {
                    if wanted(threshold[i]) {
                        let k = key(&policy[i], run.model_blake3());
                        add(k, threshold[i], &class[i], location[i] as usize, contacts[i]);
                    }
                }
            }
        }
        Mode::Live => {
            for e in inputs.live.iter().filter(|e| wanted(e.threshold)) {
                // Every location of the protocol has a cell, touched or not.
                add(
                    key(&e.policy, &e.model_blake3),
                    e.threshold,
                    &e.object,
                    e.locations.saturating_sub(1),
                    0,
                );
                for step in &e.steps {
                    add(
                        key(&e.policy, &e.model_blake3),
                        e.threshold,
                        &e.object,
                        usize::from(step.location),
                        1,
                    );
                }
            }
        }
    }
    let mut out = Vec::new();
    for ((k, bits), per_class) in counts {
        let panels = map_panels(classes, &per_class, |cells: &Vec<u64>| {
            let total: u64 = cells.iter().sum();
            cells.iter().map(|&n| if total == 0 { f64::NAN } else { n as f64 / total as f64 }).collect()
        });
        if !panels.is_empty() {
            out.push((k, f64::from_bits(bits), panels));
        }
    }
    Ok(out)
}

/// The interestingness maps of `mode`'s series at the report's thresholds,
/// each followed by its visit map.
pub(crate) fn map_figures(
    cx: &Context<'_>,
    mode: Mode,
    figures: &mut Figures,
    blocks: &mut Vec<Block>,
) -> Result<(), ReportError> {
    let title = mode.title();
    let all_maps = maps(cx.inputs, mode, &cx.options.at, cx.classes, cx.mixed)?;
    let visit_maps = visits(cx.inputs, mode, &cx.options.at, cx.classes, cx.mixed)?;
    // One colour scale per policy, across its thresholds, from 0
    // (interestingness is never negative) to the highest mean.
    let range_of = |key: &SeriesKey| {
        let values = all_maps
            .iter()
            .filter(|(k, _, _)| k == key)
            .flat_map(|(_, _, panels)| panels.iter().flat_map(|p| p.values.iter().copied()))
            .filter(|v| v.is_finite());
        (0.0, values.fold(f64::NEG_INFINITY, f64::max))
    };
    for (key, threshold, panels) in &all_maps {
        let threshold = *threshold;
        blocks.push(figures.add(
            format!("{}_interestingness_{}", key.slug(), threshold_slug(threshold)),
            format!(
                "Interestingness maps, {}, {title}, β = {threshold:.2} (paper Fig. 7): the {locations}each marker in the direction of fingers 1 and 2) around each object's outline seen from above (the cylinder lies on its side), shaded by the mean interestingness over all steps of episodes on that object; white is 0, darker is higher; one colour scale, from 0 to the policy's highest mean, for every threshold of this policy.",
                key.label(),
                locations =
                    if cx.paper_world { "30 locations (wrist yaw 12° apart; " } else { "protocol's locations (" }
            ),
            plot::interestingness(
                &format!("Mean interestingness per location: {} ({title}), β = {threshold:.2}", key.label()),
                panels,
                Some(range_of(key)),
                "mean I",
            ),
        )?);
        if let Some((_, _, touched)) = visit_maps.iter().find(|(k, b, _)| k == key && *b == threshold) {
            blocks.push(figures.add(
                format!("{}_visits_{}", key.slug(), threshold_slug(threshold)),
                format!(
                    "How often each location was touched, {}, {title}, β = {threshold:.2}: the share of all contacts of episodes on that object made at each location (the same layout as the interestingness maps); darker is more often.",
                    key.label()
                ),
                plot::interestingness(
                    &format!("Share of contacts per location: {} ({title}), β = {threshold:.2}", key.label()),
                    touched,
                    None,
                    "share",
                ),
            )?);
        }
    }
    Ok(())
}
