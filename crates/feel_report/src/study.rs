//! The study folder `feel study` writes (study.json + study.parquet) and the
//! report section generated from it: why results differ from the paper. Every
//! number in the section is read from the study; the sentences only choose
//! which cells to compare.

use crate::doc::Block;
use crate::paper::paper_error;
use crate::stats::wilson;

pub use feel_results::study::StudyRow;

/// A study folder, as `feel study` writes it.
pub type StudyRun = feel_results::study::StudyFolder;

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
        feel_results::paths::shown_path(&study.dir),
        study.rows.len(),
        study.rows.first().map_or(0, |r| r.episodes),
    )));
    let wr = WR;
    let mut findings = Vec::new();
    familiarity_finding(study, &mut findings);
    novelty_finding(study, &mut findings);
    draws_finding(study, &mut findings);
    regime_findings(study, &mut findings);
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

/// The draws of most cells.
const WR: &str = "with-replacement";
/// The other draws.
const WOR: &str = "without-replacement";

/// Familiarity under the paper's reading stays where it started.
fn familiarity_finding(study: &StudyRun, findings: &mut Vec<String>) {
    let beta = study.threshold();
    let wr = WR;
    let base = |policy: &str, reading: &str| study.cell("reference", "located", wr, reading, policy);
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
}

/// Novelty revisits; sweeping without repeats is what helps.
fn novelty_finding(study: &StudyRun, findings: &mut Vec<String>) {
    let wr = WR;
    let base = |policy: &str, reading: &str| study.cell("reference", "located", wr, reading, policy);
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
}

/// Draws: resampling the same recorded contact.
fn draws_finding(study: &StudyRun, findings: &mut Vec<String>) {
    let (wr, wor) = (WR, WOR);
    let base = |policy: &str, reading: &str| study.cell("reference", "located", wr, reading, policy);
    if let (Some(a), Some(b)) =
        (base("passive", "located"), study.cell("reference", "located", wor, "located", "passive"))
    {
        findings.push(format!(
        "Drawing test contacts without replacement changes passive's error from {:.1} % to {:.1} % ({:.1} to {:.1} contacts).",
        a.error_mean, b.error_mean, a.contacts_mean, b.contacts_mean
    ));
    }
}

/// Placement regimes: the paper's regime may have had the object moved.
fn regime_findings(study: &StudyRun, findings: &mut Vec<String>) {
    let beta = study.threshold();
    let wr = WR;
    let base = |policy: &str, reading: &str| study.cell("reference", "located", wr, reading, policy);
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
                match crate::paper::paper(crate::stats::Mode::Offline, "passive", beta) {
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
