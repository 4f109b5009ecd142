//! Path diagnostics of the off-line runs (docs/METHOD.md §5).

use std::collections::BTreeMap;

use feel_results::replay::columns as col;

use crate::doc::Block;
use crate::error::ReportError;
use crate::inputs::Inputs;

/// Distinct locations, revisits, MAP changes and capped error per (policy,
/// β) of the off-line runs whose episodes.parquet has them.
pub(crate) fn diagnostics(inputs: &Inputs, at: &[f64]) -> Result<Option<Block>, ReportError> {
    // (policy, β bits) → (episodes, contacts, distinct, changes, capped, capped wrong)
    let mut cells: BTreeMap<(String, u64), [u64; 6]> = BTreeMap::new();
    let mut order: Vec<(String, u64)> = Vec::new();
    for run in &inputs.offline {
        let t = &run.episodes;
        if !t.has("distinct_locations") || !t.has("map_changes") {
            continue;
        }
        let (policy, threshold) = (t.str(col::POLICY)?, t.f64(col::THRESHOLD)?);
        let (contacts, distinct, changes) =
            (t.u32(col::CONTACTS)?, t.u32(col::DISTINCT_LOCATIONS)?, t.u32(col::MAP_CHANGES)?);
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
