//! `feel report`: the paper's figures and tables from any results — off-line
//! replay folders, live sessions, or both — as a self-contained
//! `index.html`, `summary.md` and `figures/*.svg|png`. A pure function of
//! its inputs: nothing dated, random or machine-dependent is written.

mod doc;
pub mod inputs;
pub mod palette;
mod plot;
mod png;
pub mod stats;
pub mod study;

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use doc::Block;
use inputs::{Inputs, LiveEpisode};
use serde_json::Value;
use stats::{Mode, Point, Series, SeriesKey};
use thiserror::Error;

/// What can go wrong making a report.
#[derive(Debug, Error)]
pub enum ReportError {
    /// No results were given.
    #[error("no results given: name replay folders (with run.json) or live session files")]
    NoInputs,
    /// A results file or folder is missing or malformed.
    #[error("{path}: {reason}")]
    Input {
        /// The file or folder.
        path: PathBuf,
        /// What is wrong.
        reason: String,
    },
    /// A table could not be read.
    #[error(transparent)]
    Table(#[from] feel_tables::TableError),
    /// A live session could not be read.
    #[error(transparent)]
    Log(#[from] feel_log::LogError),
    /// Results from different models, without `allow_mixed`.
    #[error(
        "the results come from {count} different models ({list}); pass --allow-mixed to report them side by side"
    )]
    MixedModels {
        /// How many.
        count: usize,
        /// Their hashes (shortened) and where each was seen.
        list: String,
    },
    /// A figure could not be drawn.
    #[error("drawing {figure}: {reason}")]
    Plot {
        /// The figure.
        figure: String,
        /// Why.
        reason: String,
    },
    /// Writing the report failed.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
}

/// How to make the report.
#[derive(Debug, Clone)]
pub struct ReportOptions {
    /// Thresholds for confusion matrices and interestingness maps.
    pub at: Vec<f64>,
    /// Live sessions drawn per object in each timeline figure.
    pub timelines_per_object: usize,
    /// Allow results from different models (each model's series apart).
    pub allow_mixed: bool,
    /// PNG scale relative to the SVG size.
    pub png_scale: f32,
    /// The feel version writing the report.
    pub feel_version: String,
}

impl Default for ReportOptions {
    fn default() -> ReportOptions {
        ReportOptions {
            at: vec![0.99],
            timelines_per_object: 1,
            allow_mixed: false,
            png_scale: 2.0,
            feel_version: String::new(),
        }
    }
}

/// What was written.
#[derive(Debug, Clone)]
pub struct Written {
    /// `index.html`.
    pub index: PathBuf,
    /// `summary.md`.
    pub summary: PathBuf,
    /// Figure stems, in report order.
    pub figures: Vec<String>,
}

/// The paper's numbers, as text: (error %, contacts).
pub(crate) fn paper(mode: Mode, policy: &str, threshold: f64) -> Option<(&'static str, &'static str)> {
    let at = |b: f64| (threshold - b).abs() < 1e-9;
    match mode {
        Mode::Offline if at(0.99) => match policy {
            "passive" => Some(("12.5", "≈9")),
            "familiarity" => Some(("5", ">9")),
            "novelty" => Some(("2", "≈9")),
            _ => None,
        },
        Mode::Offline => None,
        Mode::Live => {
            let rt = if at(0.0) {
                "≈2"
            } else if at(0.99) {
                "15–16"
            } else {
                "—"
            };
            let error = match (policy, at(0.0), at(0.5), at(0.99)) {
                ("passive", true, _, _) => "28.5",
                ("passive", _, true, _) => "18.3",
                ("passive", _, _, true) => "10.0",
                ("familiarity", true, _, _) => "24",
                ("familiarity", _, true, _) => "12.2",
                ("familiarity", _, _, true) => "4",
                ("novelty", true, _, _) => "13.3",
                ("novelty", _, true, _) => "9.8",
                ("novelty", _, _, true) => "1",
                _ => return None,
            };
            Some((error, rt))
        }
    }
}

fn pm(mean: f64, sd: f64, digits: usize) -> String {
    if mean.is_finite() { format!("{mean:.digits$} ± {sd:.digits$}") } else { "—".into() }
}

fn ci(p: &Point) -> String {
    format!("{:.1}–{:.1} %", p.error_ci.0, p.error_ci.1)
}

fn short(hash: &str) -> &str {
    feel_log::prefix(hash, 12)
}

struct Figures {
    out: PathBuf,
    scale: f32,
    stems: Vec<String>,
}

impl Figures {
    fn add(
        &mut self,
        stem: String,
        caption: String,
        svg: Result<String, Box<dyn std::error::Error + Send + Sync>>,
    ) -> Result<Block, ReportError> {
        let svg = svg.map_err(|e| ReportError::Plot { figure: stem.clone(), reason: e.to_string() })?;
        let png = png::render(&svg, self.scale)
            .map_err(|reason| ReportError::Plot { figure: stem.clone(), reason })?;
        let dir = self.out.join("figures");
        write(&dir.join(format!("{stem}.svg")), svg.as_bytes())?;
        write(&dir.join(format!("{stem}.png")), &png)?;
        self.stems.push(stem.clone());
        Ok(Block::Figure(stem, caption, svg))
    }
}

fn write(path: &Path, bytes: &[u8]) -> Result<(), ReportError> {
    std::fs::write(path, bytes).map_err(|source| ReportError::Io { path: path.into(), source })
}

fn threshold_slug(threshold: f64) -> String {
    format!("b{threshold:.2}")
}

/// Writes the report for `inputs` into `out`.
pub fn report(inputs: &Inputs, options: &ReportOptions, out: &Path) -> Result<Written, ReportError> {
    let models = inputs.models();
    if models.len() > 1 && !options.allow_mixed {
        let list = models
            .iter()
            .map(|m| {
                let seen = inputs
                    .offline
                    .iter()
                    .filter(|r| &r.model_blake3 == m)
                    .map(|r| r.dir.display().to_string())
                    .chain(
                        inputs
                            .live
                            .iter()
                            .filter(|e| &e.model_blake3 == m)
                            .map(|e| e.path.display().to_string()),
                    )
                    .next()
                    .unwrap_or_default();
                format!("{} in {seen}", short(m))
            })
            .collect::<Vec<_>>()
            .join("; ");
        return Err(ReportError::MixedModels { count: models.len(), list });
    }
    let classes = inputs.classes();
    let all = stats::series(inputs, &classes)?;
    for dir in [out.to_path_buf(), out.join("figures")] {
        std::fs::create_dir_all(&dir).map_err(|source| ReportError::Io { path: dir.clone(), source })?;
    }
    let mut figures = Figures { out: out.to_path_buf(), scale: options.png_scale, stems: Vec::new() };
    let mut blocks = vec![Block::Heading(1, "feel report".into())];
    blocks.push(Block::Text(format!(
        "{} off-line results folder(s), {} live episode(s), {} model(s), classes: {}. Error rates are per object, then mean ± sd over objects (docs/METHOD.md §5); the 95 % interval is the Wilson score interval of the pooled error rate over all episodes of the row.",
        inputs.offline.len(),
        inputs.live.len(),
        models.len(),
        classes.join(", ")
    )));

    let rigs = rig_statement(inputs);
    let paper_world = paper_world(inputs, &classes);
    if paper_world {
        blocks.push(Block::Heading(2, "Beside the paper".into()));
        blocks.push(Block::Text(rigs.clone()));
        comparison(&all, &mut blocks);
    } else {
        blocks.push(Block::Heading(2, "No published reference".into()));
        let hand = if paper_hand(inputs) {
            String::new()
        } else {
            let hands: Vec<String> = input_channels(inputs).iter().map(|c| c.join(", ")).collect();
            format!(" with a hand of channels {}", hands.join("; "))
        };
        blocks.push(Block::Text(format!(
            "The paper's numbers are for a Barrett BH8 hand (channels {}) on its six objects ({}) explored at 30 locations 12° apart with 50 samples per contact; these results are for {} on {}{hand}. There is no published reference for them: the tables and figures below are judged on their own, and no paper values are shown.",
            feel_log::CHANNEL_NAMES.join(", "),
            feel_rig::OBJECT_NAMES.join(", "),
            classes.join(", "),
            protocol_statement(inputs)
        )));
    }
    match inputs.studies.first().filter(|_| paper_world) {
        Some(study) => {
            let mut charts = Vec::new();
            for (stem, caption, chart) in study::charts(study) {
                charts.push(figures.add(stem, caption, plot::bars(&chart))?);
            }
            blocks.extend(study::why_section(study, &rigs, charts));
        }
        None if paper_world => blocks.push(Block::Text(
            "Why ours differ from the paper's: give the report a study folder (feel study; cargo xtask reproduce writes one) for the evidence: readings, draws, placement regimes and diagnostics.".into(),
        )),
        None => {}
    }

    for mode in [Mode::Offline, Mode::Live] {
        let series: Vec<&Series> = all.iter().filter(|s| s.key.mode == mode).collect();
        if series.is_empty() {
            continue;
        }
        let title = mode.title();
        blocks.push(Block::Heading(2, format!("{} results", capitalise(title))));
        let slug = mode.slug();
        let contacts = |p: &Point| (p.threshold, p.contacts_mean, Some(p.contacts_sd));
        let trade = |p: &Point| (p.contacts_mean, p.error_mean, None);
        // The paper's error at its thresholds, as numbers, per series.
        let paper_thresholds: &[f64] = if mode == Mode::Live { &[0.0, 0.5, 0.99] } else { &[0.99] };
        let paper_points: Vec<(usize, f64, f64)> = series
            .iter()
            .filter(|_| paper_world)
            .flat_map(|s| {
                paper_thresholds.iter().filter_map(move |&b| {
                    let (e, _) = paper(mode, &s.key.policy, b)?;
                    Some((s.key.policy_rank, b, e.parse::<f64>().ok()?))
                })
            })
            .collect();
        let mut curves = Vec::new();
        if mode == Mode::Offline {
            curves.push((
                "error_vs_threshold",
                format!(
                    "Error against belief threshold, {title} (paper Fig. 5A): mean over objects (solid), ± sd (shaded){}.",
                    if paper_world { "; the paper's values at β = 0.99 as hollow circles" } else { "" }
                ),
                plot::Curves {
                    title: format!("Error vs belief threshold ({title})"),
                    paper: paper_points.clone(),
                    ..plot::Curves::default_for(&series)
                },
            ));
            curves.push((
                "reaction_time",
                format!(
                    "Reaction time against belief threshold, {title} (paper Fig. 5B): mean contacts to decision over objects (solid), ± sd (shaded)."
                ),
                plot::Curves {
                    title: format!("Reaction time vs belief threshold ({title})"),
                    y_label: "contacts to decision",
                    value: &contacts,
                    y_max: None,
                    ..plot::Curves::default_for(&series)
                },
            ));
        } else {
            // Real-time as the paper shows it: bars at its thresholds.
            let shown: Vec<f64> = paper_thresholds
                .iter()
                .copied()
                .filter(|&b| series.iter().any(|s| s.at(b).is_some()))
                .collect();
            let shown = if shown.is_empty() {
                let mut all: Vec<f64> =
                    series.iter().flat_map(|s| s.points.iter().map(|p| p.threshold)).collect();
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
                    .map(|s| {
                        (s.key.label(), s.key.policy_rank, shown.iter().map(|&b| s.at(b).map(f)).collect())
                    })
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
                    if paper_world { ", the paper's values (hollow circles)" } else { "" }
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
        }
        curves.push((
            "speed_accuracy",
            format!(
                "Speed–accuracy trade-off, {title}: mean error against mean contacts, one point per belief threshold (each curve runs from its lowest threshold, fewest contacts, to its highest, labelled at its end)."
            ),
            plot::Curves {
                title: format!("Speed–accuracy trade-off ({title})"),
                x_label: "mean contacts to decision",
                value: &trade,
                x_range: None,
                label_thresholds: true,
                ..plot::Curves::default_for(&series)
            },
        ));
        for (name, caption, spec) in &curves {
            blocks.push(figures.add(format!("{slug}_{name}"), caption.clone(), plot::curves(spec))?);
        }
        for &threshold in &options.at {
            for s in &series {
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
                        &classes,
                        &point.confusion,
                    ),
                )?);
            }
        }
        if mode == Mode::Offline
            && let Some(table) = diagnostics(inputs, &options.at)?
        {
            blocks.push(Block::Text(
                "Path diagnostics at the report's thresholds (docs/METHOD.md §5): how many distinct locations an episode touched, the share of contacts that returned to a touched location, how often the MAP class changed, and the error among capped episodes.".into(),
            ));
            blocks.push(table);
        }
        let all_maps = maps(inputs, mode, &options.at, &classes, models.len() > 1)?;
        let visit_maps = visits(inputs, mode, &options.at, &classes, models.len() > 1)?;
        // One colour scale per policy, across its thresholds.
        let range_of = |key: &SeriesKey| {
            let values = all_maps
                .iter()
                .filter(|(k, _, _)| k == key)
                .flat_map(|(_, _, panels)| panels.iter().flat_map(|p| p.values.iter().copied()))
                .filter(|v| v.is_finite());
            values.fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| (lo.min(v), hi.max(v)))
        };
        for (key, threshold, panels) in &all_maps {
            let threshold = *threshold;
            blocks.push(figures.add(
                format!("{}_interestingness_{}", key.slug(), threshold_slug(threshold)),
                format!(
                    "Interestingness maps, {}, {title}, β = {threshold:.2} (paper Fig. 7): the {locations}each marker in the direction of fingers 1 and 2) around each object's outline seen from above (the cylinder lies on its side), shaded by the mean interestingness over all steps of episodes on that object; darker is higher; one colour scale for every threshold of this policy.",
                    key.label(),
                    locations =
                        if paper_world { "30 locations (wrist yaw 12° apart; " } else { "protocol's locations (" }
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
        if mode == Mode::Live {
            for (key, threshold, episodes) in
                timeline_groups(inputs, &all, &classes, options.timelines_per_object)
            {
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
                        "Live sessions, {}, β = {threshold:.2}: the posterior over classes after each contact, the threshold (dashed) and the location of each contact (numbers along the top); the first {} session(s) of each object.",
                        key.label(),
                        options.timelines_per_object
                    ),
                    plot::timelines(&format!("Live sessions: {}, β = {threshold:.2}", key.label()), classes, threshold, &panels),
                )?);
            }
        }
        blocks.push(Block::Details(
            format!("Every threshold, {title}: error, interval, contacts, capped"),
            vec![full_table(&series)],
        ));
    }

    blocks.push(Block::Heading(2, "Provenance".into()));
    let mut details = Vec::new();
    provenance(inputs, options, &mut details);
    blocks.push(Block::Details("Versions, options, seeds and hashes of every input".into(), details));

    let summary = out.join("summary.md");
    write(&summary, doc::markdown(&blocks).as_bytes())?;
    let index = out.join("index.html");
    write(&index, doc::html("feel report", &blocks).as_bytes())?;
    Ok(Written { index, summary, figures: figures.stems })
}

/// Which rigs the inputs were recorded on, said plainly.
fn rig_statement(inputs: &Inputs) -> String {
    let rigs = inputs.rigs();
    let list = rigs.iter().map(|(rig, n)| format!("{rig} ({n})")).collect::<Vec<_>>().join(", ");
    let total: usize = rigs.values().sum();
    let paper = "the paper's numbers are from a real Barrett BH8 hand on a positioning table";
    match rigs.keys().map(String::as_str).collect::<Vec<_>>()[..] {
        [] => format!("No input names its rig; {paper}."),
        ["sim"] => format!(
            "Every result here comes from feel's simulator (all {total} recordings and live sessions behind it are rig sim), not from a robot; {paper}."
        ),
        _ => format!("Inputs by rig (recordings or sessions): {list}; {paper}."),
    }
}

/// The paper's protocol: 30 locations 12° apart, 50 samples per contact.
fn paper_protocol(locations: usize, step_deg: f64, samples: usize) -> bool {
    let p = feel_rig_protocol();
    (locations, samples) == (p.0, p.2) && (step_deg - p.1).abs() < 1e-9
}

fn feel_rig_protocol() -> (usize, f64, usize) {
    let p = feel_rig::Protocol::default();
    (p.locations, p.location_step_deg, p.samples_per_contact)
}

/// The protocols of the inputs, in words.
fn protocol_statement(inputs: &Inputs) -> String {
    let mut seen: Vec<String> = Vec::new();
    for (l, step, s) in input_protocols(inputs) {
        let text = format!("{l} locations {step}° apart with {s} samples per contact");
        if !seen.contains(&text) {
            seen.push(text);
        }
    }
    if seen.is_empty() { "an unrecorded protocol".into() } else { seen.join("; ") }
}

/// Each input's protocol (locations, step, samples); results folders written
/// before run.json recorded it are the paper's.
fn input_protocols(inputs: &Inputs) -> Vec<(usize, f64, usize)> {
    let default = feel_rig_protocol();
    let mut out = Vec::new();
    for run in &inputs.offline {
        let p = &run.run["protocol"];
        out.push(
            match (
                p["locations"].as_u64(),
                p["location_step_deg"].as_f64(),
                p["samples_per_contact"].as_u64(),
            ) {
                (Some(l), Some(step), Some(s)) => (l as usize, step, s as usize),
                _ => default,
            },
        );
    }
    for e in &inputs.live {
        out.push((e.locations, e.location_step_deg, e.samples_per_contact));
    }
    out
}

/// Each input's hand channels; results folders whose run.json names none
/// are the BH8's.
fn input_channels(inputs: &Inputs) -> Vec<Vec<String>> {
    let bh8 = || feel_log::CHANNEL_NAMES.map(String::from).to_vec();
    let mut out: Vec<Vec<String>> = Vec::new();
    let offline = inputs.offline.iter().map(|run| {
        run.run["channels"].as_array().map_or_else(bh8, |names| {
            names.iter().map(|n| n.as_str().unwrap_or_default().to_owned()).collect()
        })
    });
    for channels in offline.chain(inputs.live.iter().map(|e| e.channels.clone())) {
        if !out.contains(&channels) {
            out.push(channels);
        }
    }
    out
}

/// True when every input is of the paper's hand, the BH8's five channels.
fn paper_hand(inputs: &Inputs) -> bool {
    input_channels(inputs).iter().all(|c| c.iter().map(String::as_str).eq(feel_log::CHANNEL_NAMES))
}

/// True when the results are comparable with the paper's: its six objects,
/// its protocol, its hand.
fn paper_world(inputs: &Inputs, classes: &[String]) -> bool {
    let six = classes.len() == feel_rig::OBJECT_NAMES.len()
        && feel_rig::OBJECT_NAMES.iter().all(|o| classes.iter().any(|c| c == o));
    six && paper_hand(inputs)
        && input_protocols(inputs).into_iter().all(|(l, step, s)| paper_protocol(l, step, s))
}

fn capitalise(text: &str) -> String {
    let mut chars = text.chars();
    chars.next().map_or_else(String::new, |c| c.to_uppercase().collect::<String>() + chars.as_str())
}

fn comparison(all: &[Series], blocks: &mut Vec<Block>) {
    let header = |first: &str| {
        [
            first,
            "policy",
            "β",
            "episodes",
            "error % (mean ± sd)",
            "95 % CI (pooled)",
            "contacts (mean ± sd)",
            "paper error %",
            "paper contacts",
            "paper vs ours",
        ]
        .map(String::from)
        .to_vec()
    };
    let mut rows = Vec::new();
    for (mode, thresholds) in [(Mode::Offline, vec![0.99]), (Mode::Live, vec![0.0, 0.5, 0.99])] {
        for s in all.iter().filter(|s| s.key.mode == mode) {
            for &b in &thresholds {
                let paper = paper(mode, &s.key.policy, b);
                let Some(p) = s.at(b) else {
                    if let Some((e, c)) = paper {
                        let mut row = vec![mode.title().into(), s.key.label(), format!("{b:.2}")];
                        row.extend(["—", "—", "—", "—", e, c, "—"].map(String::from));
                        rows.push(row);
                    }
                    continue;
                };
                let (e, c) = paper.unwrap_or(("—", "—"));
                let versus = e.parse::<f64>().map_or("—", |paper| study::versus_paper(paper, p.error_ci));
                rows.push(vec![
                    mode.title().into(),
                    s.key.label(),
                    format!("{b:.2}"),
                    p.episodes.to_string(),
                    pm(p.error_mean, p.error_sd, 1),
                    ci(p),
                    pm(p.contacts_mean, p.contacts_sd, 1),
                    e.into(),
                    c.into(),
                    versus.into(),
                ]);
            }
        }
    }
    if rows.is_empty() {
        blocks.push(Block::Text(
            "No results at the paper's thresholds (off-line 0.99; real-time 0.0, 0.5, 0.99).".into(),
        ));
    } else {
        blocks.push(Block::Table(header("mode"), rows));
    }
    blocks.push(Block::Text(
        "Paper (Martinez-Hernandez, Dodd and Prescott, §IV): off-line, smallest error at β = 0.99: passive 12.5 %, familiarity 5 %, novelty 2 %, reaction time up to about 9 contacts (passive, novelty), larger for familiarity. Real-time, at β = 0.0 / 0.5 / 0.99: passive 28.5 / 18.3 / 10.0 %, familiarity 24 / 12.2 / 4 %, novelty 13.3 / 9.8 / 1 %; about 2 contacts at β = 0 and 15–16 at β = 0.99. The paper's figures are from the real robot and give no intervals; infogain is not in the paper.".into(),
    ));
}

fn full_table(series: &[&Series]) -> Block {
    let header = [
        "policy",
        "β",
        "episodes",
        "error % (mean ± sd)",
        "95 % CI (pooled)",
        "contacts (mean ± sd)",
        "capped",
    ]
    .map(String::from)
    .to_vec();
    let rows = series
        .iter()
        .flat_map(|s| {
            s.points.iter().map(|p| {
                vec![
                    s.key.label(),
                    format!("{:.2}", p.threshold),
                    p.episodes.to_string(),
                    pm(p.error_mean, p.error_sd, 2),
                    ci(p),
                    pm(p.contacts_mean, p.contacts_sd, 2),
                    p.capped.to_string(),
                ]
            })
        })
        .collect();
    Block::Table(header, rows)
}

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
                    (table.str("policy")?, table.f64("threshold")?, table.str("class")?);
                let (location, mean, steps) =
                    (table.u32("location")?, table.f64("mean_interestingness")?, table.u64("steps")?);
                for i in 0..policy.len() {
                    if wanted(threshold[i]) {
                        let k = key(&policy[i], &run.model_blake3);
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

/// Distinct locations, revisits, MAP changes and capped error per (policy,
/// β) of the off-line runs whose episodes.parquet has them.
fn diagnostics(inputs: &Inputs, at: &[f64]) -> Result<Option<Block>, ReportError> {
    // (policy, β bits) → (episodes, contacts, distinct, changes, capped, capped wrong)
    let mut cells: BTreeMap<(String, u64), [u64; 6]> = BTreeMap::new();
    let mut order: Vec<(String, u64)> = Vec::new();
    for run in &inputs.offline {
        let t = &run.episodes;
        if !t.has("distinct_locations") || !t.has("map_changes") {
            continue;
        }
        let (policy, threshold) = (t.str("policy")?, t.f64("threshold")?);
        let (contacts, distinct, changes) =
            (t.u32("contacts")?, t.u32("distinct_locations")?, t.u32("map_changes")?);
        let (capped, correct) = (t.bool("capped")?, t.bool("correct")?);
        for i in 0..t.rows() {
            if !at.iter().any(|b| (b - threshold[i]).abs() < 1e-9) {
                continue;
            }
            let key = (policy[i].clone(), threshold[i].to_bits());
            if !cells.contains_key(&key) {
                order.push(key.clone());
            }
            let c = cells.entry(key).or_default();
            c[0] += 1;
            c[1] += u64::from(contacts[i]);
            c[2] += u64::from(distinct[i]);
            c[3] += u64::from(changes[i]);
            c[4] += u64::from(capped[i]);
            c[5] += u64::from(capped[i] && !correct[i]);
        }
    }
    if cells.is_empty() {
        return Ok(None);
    }
    let header = [
        "policy",
        "β",
        "episodes",
        "distinct locations",
        "revisits %",
        "MAP changes",
        "capped",
        "error among capped %",
    ]
    .map(String::from)
    .to_vec();
    let rows = order
        .iter()
        .map(|key| {
            let c = cells[key];
            let per = |x: u64| x as f64 / c[0] as f64;
            vec![
                key.0.clone(),
                format!("{:.2}", f64::from_bits(key.1)),
                c[0].to_string(),
                format!("{:.2}", per(c[2])),
                format!("{:.0}", 100.0 * (c[1] - c[2]) as f64 / c[1] as f64),
                format!("{:.2}", per(c[3])),
                c[4].to_string(),
                if c[4] == 0 { "—".into() } else { format!("{:.1}", 100.0 * c[5] as f64 / c[4] as f64) },
            ]
        })
        .collect();
    Ok(Some(Block::Table(header, rows)))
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
                    (table.str("policy")?, table.f64("threshold")?, table.str("class")?);
                let (location, contacts) = (table.u32("location")?, table.u64("contacts")?);
                for i in 0..policy.len() {
                    if wanted(threshold[i]) {
                        let k = key(&policy[i], &run.model_blake3);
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

fn json_text(value: Option<&Value>) -> String {
    match value {
        None | Some(Value::Null) => "—".into(),
        Some(Value::String(s)) if s.is_empty() => "—".into(),
        Some(Value::String(s)) => s.clone(),
        Some(v) => v.to_string(),
    }
}

fn provenance(inputs: &Inputs, options: &ReportOptions, blocks: &mut Vec<Block>) {
    blocks.push(Block::Text(format!(
        "Report written by feel {}; confusion matrices and maps at β = {}; {} timeline(s) per object; mixed models {}.",
        if options.feel_version.is_empty() { "(unknown version)" } else { &options.feel_version },
        options.at.iter().map(|b| format!("{b:.2}")).collect::<Vec<_>>().join(", "),
        options.timelines_per_object,
        if options.allow_mixed { "allowed" } else { "refused" }
    )));
    for study in &inputs.studies {
        let s = &study.study;
        blocks.push(Block::Heading(3, format!("Study: {}", study.dir.display())));
        let regimes: Vec<String> = s
            .get("regimes")
            .and_then(Value::as_array)
            .into_iter()
            .flatten()
            .map(|r| {
                format!(
                    "{} ({} recordings, rig {}, yaw offset {} rad)",
                    json_text(r.get("name")),
                    r.get("recordings").and_then(Value::as_array).map_or(0, Vec::len),
                    json_text(r.pointer("/rig/kinds")),
                    json_text(r.pointer("/rig/yaw_offset_rad"))
                )
            })
            .collect();
        let fields = [
            ("feel version", json_text(s.get("feel_version"))),
            ("model BLAKE3", json_text(s.pointer("/model/blake3"))),
            ("threshold", json_text(s.get("threshold"))),
            ("episodes per cell", json_text(s.get("repeats"))),
            ("seed", json_text(s.get("seed"))),
            ("cap", json_text(s.get("cap"))),
            ("regimes", regimes.join("; ")),
        ];
        blocks.push(Block::Table(
            vec!["".into(), "value".into()],
            fields.into_iter().map(|(k, v)| vec![k.to_owned(), v]).collect(),
        ));
    }
    for run in &inputs.offline {
        let r = &run.run;
        blocks.push(Block::Heading(3, format!("Off-line results: {}", run.dir.display())));
        let fields = [
            ("feel version", json_text(r.get("feel_version"))),
            ("feel commit", json_text(r.get("feel_commit"))),
            ("model", json_text(r.pointer("/model/path"))),
            ("model BLAKE3", run.model_blake3.clone()),
            ("model options", json_text(r.get("model_options"))),
            ("split", json_text(r.get("split"))),
            ("policies", json_text(r.get("policies"))),
            ("thresholds", json_text(r.get("thresholds"))),
            ("repetitions", json_text(r.get("repeats"))),
            ("seed", json_text(r.get("seed"))),
            ("cap", json_text(r.get("cap"))),
            ("steps kept", json_text(r.get("steps_repeats"))),
            ("exploration", json_text(r.get("exploration"))),
            ("draws", json_text(r.get("draws"))),
        ];
        blocks.push(Block::Table(
            vec!["".into(), "value".into()],
            fields.into_iter().map(|(k, v)| vec![k.to_owned(), v]).collect(),
        ));
        let recordings: Vec<Vec<String>> = r
            .get("recordings")
            .and_then(Value::as_array)
            .map(|list| {
                list.iter()
                    .map(|s| {
                        vec![
                            json_text(s.get("path")),
                            json_text(s.get("object")),
                            json_text(s.get("session")),
                            if s.get("test").and_then(Value::as_bool) == Some(true) {
                                "test"
                            } else {
                                "train"
                            }
                            .into(),
                            json_text(s.get("blake3")),
                        ]
                    })
                    .collect()
            })
            .unwrap_or_default();
        blocks.push(Block::Details(
            format!("{} recordings", recordings.len()),
            vec![Block::Table(
                ["recording", "object", "session", "role", "BLAKE3"].map(String::from).to_vec(),
                recordings,
            )],
        ));
    }
    if !inputs.live.is_empty() {
        blocks.push(Block::Heading(3, "Live sessions".into()));
        let rows: Vec<Vec<String>> = inputs
            .live
            .iter()
            .map(|e| {
                vec![
                    e.path.display().to_string(),
                    e.object.clone(),
                    e.session.to_string(),
                    e.policy.clone(),
                    format!("{:.2}", e.threshold),
                    e.decided_class.clone(),
                    e.steps.len().to_string(),
                    e.rig_kind.clone(),
                    e.feel_version.clone(),
                    short(&e.model_blake3).to_owned(),
                    e.file_blake3.clone(),
                ]
            })
            .collect();
        blocks.push(Block::Details(
            format!("{} live episodes", rows.len()),
            vec![Block::Table(
                [
                    "session file",
                    "object",
                    "session",
                    "policy",
                    "β",
                    "decided",
                    "contacts",
                    "rig",
                    "feel",
                    "model",
                    "file BLAKE3",
                ]
                .map(String::from)
                .to_vec(),
                rows,
            )],
        ));
        let models: Vec<String> = inputs
            .live
            .iter()
            .map(|e| e.model_blake3.clone())
            .collect::<std::collections::BTreeSet<_>>()
            .into_iter()
            .collect();
        blocks.push(Block::Text(format!("Live sessions' model BLAKE3: {}.", models.join(", "))));
    }
}
