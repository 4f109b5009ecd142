//! The study folder `feel study` writes (study.json + study.parquet) and the
//! report section generated from it: why results differ from the paper. Every
//! number in the section is read from the study; the sentences only choose
//! which cells to compare.

use std::path::{Path, PathBuf};

use feel_tables::ReadTable;
use serde_json::Value;

use crate::ReportError;
use crate::doc::Block;
use crate::stats::wilson;

/// One cell of a study.
#[derive(Debug, Clone, PartialEq)]
pub struct StudyRow {
    /// `reference` or a regime's name.
    pub regime: String,
    /// `located` or `what-where`.
    pub perception: String,
    /// `with-replacement` or `without-replacement`.
    pub draws: String,
    /// A reading of Eq. 9, or `any` for policies that do not read it.
    pub reading: String,
    /// Policy.
    pub policy: String,
    /// Episodes.
    pub episodes: u64,
    /// Wrong decisions.
    pub wrong: u64,
    /// Error, mean over objects, %.
    pub error_mean: f64,
    /// Error, sd over objects, %.
    pub error_sd: f64,
    /// Contacts to decision, mean over objects.
    pub contacts_mean: f64,
    /// Capped episodes.
    pub capped: u64,
    /// Mean distinct locations per episode.
    pub distinct: f64,
    /// Fraction of contacts that revisit a location.
    pub revisits: f64,
    /// Mean MAP-class changes per episode.
    pub map_changes: f64,
    /// What-where: fraction of episodes whose MAP yaw offset is the regime's.
    pub yaw_right: Option<f64>,
}

/// A study folder.
#[derive(Debug, Clone)]
pub struct StudyRun {
    /// The folder.
    pub dir: PathBuf,
    /// `study.json`.
    pub study: Value,
    /// `study.parquet`'s rows.
    pub rows: Vec<StudyRow>,
}

fn bad(path: &Path, reason: impl Into<String>) -> ReportError {
    ReportError::Input { path: path.to_path_buf(), reason: reason.into() }
}

impl StudyRun {
    /// Reads a folder `feel study` wrote.
    pub fn read(dir: &Path) -> Result<StudyRun, ReportError> {
        let json_path = dir.join("study.json");
        let text = std::fs::read_to_string(&json_path).map_err(|e| bad(&json_path, e.to_string()))?;
        let study: Value =
            serde_json::from_str(&text).map_err(|e| bad(&json_path, format!("not JSON: {e}")))?;
        if study.get("command").and_then(Value::as_str) != Some("study") {
            return Err(bad(&json_path, "not written by feel study (no \"command\": \"study\")"));
        }
        let t = ReadTable::open(&dir.join("study.parquet"))?;
        let (regime, perception, draws, reading, policy) =
            (t.str("regime")?, t.str("perception")?, t.str("draws")?, t.str("reading")?, t.str("policy")?);
        let (episodes, wrong, capped) = (t.u64("episodes")?, t.u64("wrong")?, t.u64("capped")?);
        let (error_mean, error_sd, contacts_mean) =
            (t.f64("error_mean_percent")?, t.f64("error_sd_percent")?, t.f64("contacts_mean")?);
        let (distinct, revisits, map_changes) =
            (t.f64("distinct_locations_mean")?, t.f64("revisit_fraction")?, t.f64("map_changes_mean")?);
        let yaw_right = t.opt_f64("yaw_offset_right_fraction")?;
        let rows = (0..t.rows())
            .map(|i| StudyRow {
                regime: regime[i].clone(),
                perception: perception[i].clone(),
                draws: draws[i].clone(),
                reading: reading[i].clone(),
                policy: policy[i].clone(),
                episodes: episodes[i],
                wrong: wrong[i],
                error_mean: error_mean[i],
                error_sd: error_sd[i],
                contacts_mean: contacts_mean[i],
                capped: capped[i],
                distinct: distinct[i],
                revisits: revisits[i],
                map_changes: map_changes[i],
                yaw_right: yaw_right[i],
            })
            .collect();
        Ok(StudyRun { dir: dir.to_path_buf(), study, rows })
    }

    fn threshold(&self) -> f64 {
        self.study.get("threshold").and_then(Value::as_f64).unwrap_or(f64::NAN)
    }

    /// The cell with these coordinates (reading `any` matches every reading
    /// for the policies that do not read Eq. 9).
    fn cell(
        &self,
        regime: &str,
        perception: &str,
        draws: &str,
        reading: &str,
        policy: &str,
    ) -> Option<&StudyRow> {
        self.rows.iter().find(|r| {
            r.regime == regime
                && r.perception == perception
                && r.draws == draws
                && r.policy == policy
                && (r.reading == reading || r.reading == "any")
        })
    }
}

/// The paper's off-line error at `beta`, %, where it gives one (β 0.99 only).
pub fn paper_error(policy: &str, beta: f64) -> Option<f64> {
    crate::paper(crate::stats::Mode::Offline, policy, beta)?.0.parse().ok()
}

/// ", against the paper's 5 %" where the paper gives a value at this β, else nothing.
fn paper_clause(policy: &str, beta: f64) -> String {
    paper_error(policy, beta).map_or_else(String::new, |error| format!(" against the paper's {error} %"))
}

/// Where the paper's value lies against our pooled 95 % interval.
pub fn versus_paper(paper: f64, interval: (f64, f64)) -> &'static str {
    if paper < interval.0 {
        "paper better (lower error)"
    } else if paper > interval.1 {
        "ours better (paper's error higher)"
    } else {
        "paper inside our 95 % CI"
    }
}

fn ci(row: &StudyRow) -> (f64, f64) {
    let (lo, hi) = wilson(row.wrong, row.episodes);
    (100.0 * lo, 100.0 * hi)
}

fn cells_table(study: &StudyRun, rows: &[&StudyRow]) -> Block {
    let header = [
        "regime",
        "perception",
        "draws",
        "reading",
        "policy",
        "error % (mean ± sd)",
        "95 % CI (pooled)",
        "contacts",
        "distinct locations",
        "revisits %",
        "MAP changes",
        "capped",
        "paper error %",
        "paper vs ours",
    ]
    .map(String::from)
    .to_vec();
    let beta = study.threshold();
    let body = rows
        .iter()
        .map(|r| {
            let interval = ci(r);
            let paper = paper_error(&r.policy, beta);
            vec![
                r.regime.clone(),
                r.perception.clone(),
                r.draws.clone(),
                r.reading.clone(),
                r.policy.clone(),
                format!("{:.1} ± {:.1}", r.error_mean, r.error_sd),
                format!("{:.1}–{:.1} %", interval.0, interval.1),
                format!("{:.1}", r.contacts_mean),
                format!("{:.2}", r.distinct),
                format!("{:.0}", 100.0 * r.revisits),
                format!("{:.2}", r.map_changes),
                r.capped.to_string(),
                paper.map_or("—".into(), |p| format!("{p}")),
                paper.map_or("—".into(), |p| versus_paper(p, interval).to_owned()),
            ]
        })
        .collect();
    Block::Table(header, body)
}

/// The section "Why results differ from the paper", from one study, with
/// its `figures` between the findings and the tables.
pub fn why_section(study: &StudyRun, rigs: &str, figures: Vec<Block>) -> Vec<Block> {
    let mut blocks = vec![Block::Heading(2, "Why results differ from the paper".into())];
    let beta = study.threshold();
    blocks.push(Block::Text(format!(
        "From the study in {} ({} cells at β = {beta:.2}, {} episodes each; docs/METHOD.md §5). {rigs}",
        study.dir.display(),
        study.rows.len(),
        study.rows.first().map_or(0, |r| r.episodes),
    )));
    let (wr, wor) = ("with-replacement", "without-replacement");
    let base = |policy: &str, reading: &str| study.cell("reference", "located", wr, reading, policy);
    let mut findings = Vec::new();

    // 1. Familiarity under the paper's reading stays where it started.
    if let Some(f) = base("familiarity", "located") {
        let why = if f.distinct == 1.0 {
            "it never leaves its first location: after one contact at s₀, I(s₀) ≤ (1/N − β)², the value of every untouched location, so argmin I stays at s₀ (docs/METHOD.md §4)"
        } else {
            "after one contact at s₀, I(s₀) ≤ (1/N − β)², the value of every untouched location (docs/METHOD.md §4)"
        };
        let mut text = format!(
            "Familiarity under the located reading touches {:.2} distinct locations per episode ({:.0} % of its contacts revisit): {why}. Its error is {:.1} %{}.",
            f.distinct,
            100.0 * f.revisits,
            f.error_mean,
            paper_clause("familiarity", beta)
        );
        let best = ["location-max", "joint-marginal", "joint-pair"]
            .iter()
            .filter_map(|r| base("familiarity", r))
            .min_by(|a, b| a.error_mean.total_cmp(&b.error_mean));
        if let Some(b) = best {
            text.push_str(&format!(
                " Under the {} reading it visits {:.2} locations and errs {:.1} %.",
                b.reading, b.distinct, b.error_mean
            ));
        }
        findings.push(text);
    }

    // 2. Novelty revisits; sweeping without repeats is what helps.
    if let (Some(n), Some(s), Some(p)) =
        (base("novelty", "located"), base("sweep", "located"), base("passive", "located"))
    {
        let mut text = format!(
            "Novelty under the located reading revisits: {:.0} % of its contacts return to a touched location and the MAP class changes {:.2} times per episode; it errs {:.1} % in {:.1} contacts. Passive errs {:.1} % in {:.1}; the sweep control (random order, no repeats) {:.1} % in {:.1}.",
            100.0 * n.revisits,
            n.map_changes,
            n.error_mean,
            n.contacts_mean,
            p.error_mean,
            p.contacts_mean,
            s.error_mean,
            s.contacts_mean
        );
        if let Some(m) = base("novelty", "location-max") {
            if m.revisits < 0.05 {
                text.push_str(&format!(
                    " Under location-max, novelty sweeps untouched locations ({:.0} % revisits) and errs {:.1} % — as the sweep does: its gain comes from not resampling.",
                    100.0 * m.revisits,
                    m.error_mean
                ));
            } else {
                text.push_str(&format!(
                    " Under location-max, novelty revisits {:.0} % of the time and errs {:.1} %.",
                    100.0 * m.revisits,
                    m.error_mean
                ));
            }
        }
        findings.push(text);
    }

    // 3. Draws: resampling the same recorded contact.
    if let (Some(a), Some(b)) =
        (base("passive", "located"), study.cell("reference", "located", wor, "located", "passive"))
    {
        findings.push(format!(
            "Drawing test contacts without replacement changes passive's error from {:.1} % to {:.1} % ({:.1} to {:.1} contacts).",
            a.error_mean, b.error_mean, a.contacts_mean, b.contacts_mean
        ));
    }

    // 4. Placement regimes: the paper's regime may have had the object moved.
    let regimes: Vec<&str> = {
        let mut seen: Vec<&str> = Vec::new();
        for r in &study.rows {
            if r.regime != "reference" && !seen.contains(&r.regime.as_str()) {
                seen.push(&r.regime);
            }
        }
        seen
    };
    for regime in regimes {
        let cell = |perception: &str, policy: &str| study.cell(regime, perception, wr, "located", policy);
        if let (Some(ref_p), Some(p), Some(ww)) =
            (base("passive", "located"), cell("located", "passive"), cell("what-where", "passive"))
        {
            let mut text = format!(
                "In the {regime} regime (objects placed differently from training), passive errs {:.1} % in {:.1} contacts ({}reference placement: {:.1} %). What-where perception, which does not trust the placement, brings it to {:.1} %",
                p.error_mean,
                p.contacts_mean,
                match crate::paper(crate::stats::Mode::Offline, "passive", beta) {
                    Some((error, contacts)) => format!("paper: {error} % in {contacts} contacts; "),
                    None => String::new(),
                },
                ref_p.error_mean,
                ww.error_mean
            );
            if let Some(y) = ww.yaw_right {
                text.push_str(&format!(
                    " and names the exact offset in {:.0} % of episodes (symmetric objects admit several: the balls any, the triangle every 120°, the cylinder on its side and the boxes every 180°)",
                    100.0 * y
                ));
            }
            text.push('.');
            if let (Some(f), Some(n)) = (cell("located", "familiarity"), cell("located", "novelty")) {
                text.push_str(&format!(
                    " Familiarity errs {:.1} %, novelty {:.1} % there.",
                    f.error_mean, n.error_mean
                ));
            }
            findings.push(text);
        }
    }
    if findings.is_empty() {
        blocks.push(Block::Text(
            "The study holds none of the cells these comparisons need (reference regime, located perception, with-replacement draws).".into(),
        ));
    }
    for f in findings {
        blocks.push(Block::Text(f));
    }
    blocks.extend(figures);

    // The paper's policies, every reading, reference and other regimes.
    let main: Vec<&StudyRow> = study
        .rows
        .iter()
        .filter(|r| {
            r.draws == wr && matches!(r.policy.as_str(), "passive" | "sweep" | "familiarity" | "novelty")
        })
        .collect();
    blocks.push(Block::Text(
        "The paper's policies and the sweep control, with-replacement draws, every reading and regime:"
            .into(),
    ));
    blocks.push(cells_table(study, &main));
    let all: Vec<&StudyRow> = study.rows.iter().collect();
    blocks.push(Block::Details("Every cell of the study".into(), vec![cells_table(study, &all)]));
    blocks
}

/// The policies the study's figures show.
const CHART_POLICIES: [&str; 4] = ["passive", "sweep", "familiarity", "novelty"];

/// One series of bars per chart policy over `groups`, the cell of each group
/// found by `cell`: the error with its pooled 95 % interval; policies with no
/// cell at all are left out.
fn bar_series<'s>(
    groups: usize,
    cell: impl Fn(usize, &str) -> Option<&'s StudyRow>,
) -> Vec<crate::plot::BarSeries> {
    CHART_POLICIES
        .iter()
        .map(|p| {
            let values = (0..groups)
                .map(|g| {
                    cell(g, p).map(|r| {
                        let (lo, hi) = ci(r);
                        (r.error_mean, lo, hi)
                    })
                })
                .collect::<Vec<_>>();
            ((*p).to_owned(), crate::stats::policy_rank(p), values)
        })
        .filter(|(_, _, v)| v.iter().any(Option::is_some))
        .collect()
}

/// The study's figures: (file stem, caption, chart).
pub fn charts(study: &StudyRun) -> Vec<(String, String, crate::plot::Bars<'static>)> {
    let beta = study.threshold();
    let mut out = Vec::new();
    let paper_for = |groups: usize| -> Vec<(usize, usize, f64)> {
        CHART_POLICIES
            .iter()
            .filter_map(|p| paper_error(p, beta).map(|e| (crate::stats::policy_rank(p), e)))
            .flat_map(|(r, e)| (0..groups).map(move |g| (r, g, e)))
            .collect()
    };

    // Error by reading, reference placement, located perception.
    let readings = ["located", "location-max", "joint-marginal", "joint-pair"];
    let by_reading = bar_series(readings.len(), |g, p| {
        study.cell("reference", "located", "with-replacement", readings[g], p)
    });
    if !by_reading.is_empty() {
        out.push((
            "study_readings".to_owned(),
            format!(
                "Error at β = {beta:.2} under each reading of the prediction error (Eq. 9), reference placement, located perception, draws with replacement: mean over objects (bars), 95 % interval of the pooled error (whiskers), the paper's values (hollow circles). Passive and sweep do not read Eq. 9: their bars repeat."
            ),
            crate::plot::Bars {
                title: format!("Error by reading of Eq. 9 (study, β = {beta:.2})"),
                y_label: "error (%)",
                x_label: "reading",
                groups: readings.iter().map(|r| (*r).to_owned()).collect(),
                series: by_reading,
                paper: paper_for(readings.len()),
            },
        ));
    }

    // Error by placement regime and perception, the paper's reading.
    let mut cells: Vec<(String, String)> = Vec::new();
    for r in &study.rows {
        let key = (r.regime.clone(), r.perception.clone());
        if !cells.contains(&key) {
            cells.push(key);
        }
    }
    let by_regime = bar_series(cells.len(), |g, p| {
        let (regime, perception) = &cells[g];
        study.cell(regime, perception, "with-replacement", "located", p)
    });
    if cells.len() > 1 && !by_regime.is_empty() {
        out.push((
            "study_regimes".to_owned(),
            format!(
                "Error at β = {beta:.2} by placement regime and perception (located reading, draws with replacement): mean over objects (bars), 95 % interval of the pooled error (whiskers), the paper's values (hollow circles)."
            ),
            crate::plot::Bars {
                title: format!("Error by placement and perception (study, β = {beta:.2})"),
                y_label: "error (%)",
                x_label: "placement regime / perception",
                groups: cells.iter().map(|(r, p)| format!("{r} / {p}")).collect(),
                series: by_regime,
                paper: paper_for(cells.len()),
            },
        ));
    }
    out
}
