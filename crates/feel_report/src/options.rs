//! How to make a report, and what it wrote.

use std::path::PathBuf;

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
