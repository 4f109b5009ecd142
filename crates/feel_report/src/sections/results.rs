//! One mode's results (off-line or real-time): error and reaction time
//! against the threshold (paper Fig. 5) or at the paper's thresholds (Fig.
//! 6A–B), the speed–accuracy trade-off, confusion matrices (Fig. 6C–E), path
//! diagnostics, maps (Fig. 7), timelines and the table of every threshold.

use super::{Context, comparison, diagnostics, maps, timelines};
use crate::doc::Block;
use crate::error::ReportError;
use crate::figures::{Figures, threshold_slug};
use crate::paper::paper;
use crate::plot;
use crate::stats::{Mode, Point, Series};
use crate::text::capitalise;

/// The section of `mode`, if any series is of it.
pub(crate) fn mode_section(
    cx: &Context<'_>,
    mode: Mode,
    figures: &mut Figures,
    blocks: &mut Vec<Block>,
) -> Result<(), ReportError> {
    let series: Vec<&Series> = cx.all.iter().filter(|s| s.key.mode == mode).collect();
    if series.is_empty() {
        return Ok(());
    }
    let title = mode.title();
    blocks.push(Block::Heading(2, format!("{} results", capitalise(title))));
    let paper_points = paper_points(cx, mode, &series);
    match mode {
        Mode::Offline => threshold_curves(cx, &series, &paper_points, figures, blocks)?,
        Mode::Live => paper_threshold_bars(cx, &series, &paper_points, figures, blocks)?,
    }
    speed_accuracy(mode, &series, figures, blocks)?;
    confusions(cx, mode, &series, figures, blocks)?;
    if mode == Mode::Offline
        && let Some(table) = diagnostics::diagnostics(cx.inputs, &cx.options.at)?
    {
        blocks.push(Block::Text(
            "Path diagnostics at the report's thresholds (docs/METHOD.md §5): how many distinct locations an episode touched, the share of contacts that returned to a touched location, how often the MAP class changed, and the error among capped episodes.".into(),
        ));
        blocks.push(table);
    }
    maps::map_figures(cx, mode, figures, blocks)?;
    if mode == Mode::Live {
        timelines::timeline_figures(cx, figures, blocks)?;
    }
    blocks.push(Block::Details(
        format!("Every threshold, {title}: error, interval, contacts, capped"),
        vec![comparison::full_table(&series)],
    ));
    Ok(())
}

/// The thresholds the paper reports `mode` at.
fn paper_thresholds(mode: Mode) -> &'static [f64] {
    if mode == Mode::Live { &[0.0, 0.5, 0.99] } else { &[0.99] }
}

/// The paper's error at its thresholds, as numbers, per series: (policy
/// rank, β, error %); none outside the paper's world.
fn paper_points(cx: &Context<'_>, mode: Mode, series: &[&Series]) -> Vec<(usize, f64, f64)> {
    series
        .iter()
        .filter(|_| cx.paper_world)
        .flat_map(|s| {
            paper_thresholds(mode).iter().filter_map(move |&b| {
                let (e, _) = paper(mode, &s.key.policy, b)?;
                Some((s.key.policy_rank, b, e.parse::<f64>().ok()?))
            })
        })
        .collect()
}

/// Off-line: error and reaction time against the threshold (Fig. 5A–B).
fn threshold_curves(
    cx: &Context<'_>,
    series: &[&Series],
    paper_points: &[(usize, f64, f64)],
    figures: &mut Figures,
    blocks: &mut Vec<Block>,
) -> Result<(), ReportError> {
    let title = Mode::Offline.title();
    let slug = Mode::Offline.slug();
    let contacts = |p: &Point| (p.threshold, p.contacts_mean, Some(p.contacts_sd));
    let error = plot::Curves {
        title: format!("Error vs belief threshold ({title})"),
        paper: paper_points.to_vec(),
        ..plot::Curves::default_for(series)
    };
    blocks.push(figures.add(
        format!("{slug}_error_vs_threshold"),
        format!(
            "Error against belief threshold, {title} (paper Fig. 5A): mean over objects (solid), ± sd (shaded; with more than two curves, its edges dashed), cut at 0{}.",
            if cx.paper_world { "; the paper's values at β = 0.99 as hollow circles" } else { "" }
        ),
        plot::curves(&error),
    )?);
    let reaction = plot::Curves {
        title: format!("Reaction time vs belief threshold ({title})"),
        y_label: "contacts to decision",
        value: &contacts,
        y_max: None,
        // Every episode takes at least one contact.
        y_floor: 1.0,
        ..plot::Curves::default_for(series)
    };
    blocks.push(figures.add(
        format!("{slug}_reaction_time"),
        format!(
            "Reaction time against belief threshold, {title} (paper Fig. 5B): mean contacts to decision over objects (solid), ± sd (shaded; with more than two curves, its edges dashed), cut at 1 contact, the fewest an episode takes."
        ),
        plot::curves(&reaction),
    )?);
    Ok(())
}

/// Real-time as the paper shows it: error and contacts as bars at its
/// thresholds (Fig. 6A–B), or at every threshold the sessions have when
/// none is the paper's.
fn paper_threshold_bars(
    cx: &Context<'_>,
    series: &[&Series],
    paper_points: &[(usize, f64, f64)],
    figures: &mut Figures,
    blocks: &mut Vec<Block>,
) -> Result<(), ReportError> {
    let title = Mode::Live.title();
    let slug = Mode::Live.slug();
    let shown: Vec<f64> = paper_thresholds(Mode::Live)
        .iter()
        .copied()
        .filter(|&b| series.iter().any(|s| s.at(b).is_some()))
        .collect();
    let shown = if shown.is_empty() {
        let mut all: Vec<f64> = series.iter().flat_map(|s| s.points.iter().map(|p| p.threshold)).collect();
        all.sort_by(f64::total_cmp);
        all.dedup();
        all
    } else {
        shown
    };
    let group = |b: f64| shown.iter().position(|&x| (x - b).abs() < 1e-9);
    let bar_series = |f: &dyn Fn(&Point) -> (f64, f64, f64)| -> Vec<plot::BarSeries> {
        series
            .iter()
            .map(|s| (s.key.label(), s.key.policy_rank, shown.iter().map(|&b| s.at(b).map(f)).collect()))
            .collect()
    };
    let error_bars = plot::Bars {
        title: format!("Error at the paper's thresholds ({title})"),
        y_label: "error (%)",
        x_label: "belief threshold",
        groups: shown.iter().map(|b| format!("β = {b:.2}")).collect(),
        series: bar_series(&|p: &Point| (p.error_mean, p.error_ci.0, p.error_ci.1)),
        paper: paper_points.iter().filter_map(|&(r, b, y)| Some((r, group(b)?, y))).collect(),
    };
    blocks.push(figures.add(
        format!("{slug}_error_bars"),
        format!(
            "Error of the real-time sessions at each belief threshold (paper Fig. 6A): mean over objects (bars), the 95 % interval of the pooled error (whiskers){}.",
            if cx.paper_world { ", the paper's values (hollow circles)" } else { "" }
        ),
        plot::bars(&error_bars),
    )?);
    let contact_bars = plot::Bars {
        title: format!("Contacts to decision at the paper's thresholds ({title})"),
        y_label: "contacts to decision",
        x_label: "belief threshold",
        groups: shown.iter().map(|b| format!("β = {b:.2}")).collect(),
        series: bar_series(&|p: &Point| {
            (p.contacts_mean, p.contacts_mean - p.contacts_sd, p.contacts_mean + p.contacts_sd)
        }),
        paper: Vec::new(),
    };
    blocks.push(figures.add(
        format!("{slug}_contact_bars"),
        "Contacts to decision of the real-time sessions (paper Fig. 6B): mean over objects (bars) ± sd over objects (whiskers); the paper reports about 2 at β = 0 and 15–16 at β = 0.99.".to_owned(),
        plot::bars(&contact_bars),
    )?);
    Ok(())
}

/// Mean error against mean contacts, one point per threshold.
fn speed_accuracy(
    mode: Mode,
    series: &[&Series],
    figures: &mut Figures,
    blocks: &mut Vec<Block>,
) -> Result<(), ReportError> {
    let title = mode.title();
    let trade = |p: &Point| (p.contacts_mean, p.error_mean, None);
    let spec = plot::Curves {
        title: format!("Speed–accuracy trade-off ({title})"),
        x_label: "mean contacts to decision",
        value: &trade,
        x_range: None,
        label_thresholds: true,
        ..plot::Curves::default_for(series)
    };
    blocks.push(figures.add(
        format!("{}_speed_accuracy", mode.slug()),
        format!(
            "Speed–accuracy trade-off, {title}: mean error against mean contacts, one point per belief threshold (each curve runs from its lowest threshold, fewest contacts, to its highest, labelled at its end)."
        ),
        plot::curves(&spec),
    )?);
    Ok(())
}

/// A confusion matrix per series at each of the report's thresholds.
fn confusions(
    cx: &Context<'_>,
    mode: Mode,
    series: &[&Series],
    figures: &mut Figures,
    blocks: &mut Vec<Block>,
) -> Result<(), ReportError> {
    let title = mode.title();
    for &threshold in &cx.options.at {
        for s in series {
            let Some(point) = s.at(threshold) else { continue };
            blocks.push(figures.add(
                format!("{}_confusion_{}", s.key.slug(), threshold_slug(threshold)),
                format!(
                    "Confusion matrix, {}, {title}, β = {threshold:.2} ({} episodes; rows: true object, columns: decision{}).",
                    s.key.label(),
                    point.episodes,
                    if mode == Mode::Live { "; paper Fig. 6C–E, real-time" } else { "" }
                ),
                plot::confusion(
                    &format!("{} ({title}), β = {threshold:.2}: error {:.1} %", s.key.label(), point.error_mean),
                    cx.classes,
                    &point.confusion,
                ),
            )?);
        }
    }
    Ok(())
}
