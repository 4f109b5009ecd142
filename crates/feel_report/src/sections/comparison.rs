//! Beside the paper: our numbers at the paper's thresholds, and every
//! threshold's in one table.

use crate::doc::Block;
use crate::paper::paper;
use crate::stats::{Mode, Series};
use crate::study;
use crate::text::{ci, pm};

pub(crate) fn comparison(all: &[Series], blocks: &mut Vec<Block>) {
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

pub(crate) fn full_table(series: &[&Series]) -> Block {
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
