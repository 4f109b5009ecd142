//! How numbers and names are written in the report's text and tables.

use serde_json::Value;

use crate::stats::Point;

pub(crate) fn pm(mean: f64, sd: f64, digits: usize) -> String {
    if mean.is_finite() { format!("{mean:.digits$} ± {sd:.digits$}") } else { "—".into() }
}

pub(crate) fn ci(p: &Point) -> String {
    format!("{:.1}–{:.1} %", p.error_ci.0, p.error_ci.1)
}

pub(crate) fn short(hash: &str) -> &str {
    feel_log::prefix(hash, 12)
}

pub(crate) fn capitalise(text: &str) -> String {
    let mut chars = text.chars();
    chars.next().map_or_else(String::new, |c| c.to_uppercase().collect::<String>() + chars.as_str())
}

pub(crate) fn json_text(value: Option<&Value>) -> String {
    match value {
        None | Some(Value::Null) => "—".into(),
        Some(Value::String(s)) if s.is_empty() => "—".into(),
        Some(Value::String(s)) => s.clone(),
        Some(v) => v.to_string(),
    }
}
