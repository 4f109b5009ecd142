//! `feel report`: the paper's figures and tables from any results — off-line
//! replay folders, live sessions, or both — as a self-contained
//! `index.html`, `summary.md` and `figures/*.svg|png`. A pure function of
//! its inputs: nothing dated, random or machine-dependent is written.
//!
//! Modules, each using only those below it: `paper` (the paper's numbers)
//! and `text` at the bottom; `inputs`, `stats`, `world`, `plot`, `figures`
//! and `doc`; `study` (the why section); `sections` (one module per section
//! of the report); and [`report`], which puts the sections in order.

mod doc;
mod error;
mod figures;
pub mod inputs;
mod options;
pub mod palette;
pub mod paper;
mod plot;
mod png;
mod sections;
pub mod stats;
pub mod study;
mod text;
mod world;

use std::path::Path;

pub use error::ReportError;
pub use options::{ReportOptions, Written};

use crate::figures::{Figures, write};
use crate::inputs::Inputs;
use crate::sections::Context;
use crate::stats::Mode;

/// Writes the report for `inputs` into `out`.
pub fn report(inputs: &Inputs, options: &ReportOptions, out: &Path) -> Result<Written, ReportError> {
    sections::refuse_mixed(inputs, options)?;
    let classes = inputs.classes();
    let all = stats::series(inputs, &classes)?;
    for dir in [out.to_path_buf(), out.join("figures")] {
        std::fs::create_dir_all(&dir).map_err(|source| ReportError::Io { path: dir.clone(), source })?;
    }
    let cx = Context {
        inputs,
        options,
        classes: &classes,
        all: &all,
        paper_world: world::paper_world(inputs, &classes),
        mixed: inputs.models().len() > 1,
        rigs: world::rig_statement(inputs),
    };
    let mut figures = Figures { out: out.to_path_buf(), scale: options.png_scale, stems: Vec::new() };
    let mut blocks = sections::opening(&cx);
    sections::beside_paper(&cx, &mut figures, &mut blocks)?;
    for mode in [Mode::Offline, Mode::Live] {
        sections::results::mode_section(&cx, mode, &mut figures, &mut blocks)?;
    }
    blocks.push(doc::Block::Heading(2, "Provenance".into()));
    let mut details = Vec::new();
    sections::provenance::provenance(inputs, options, &mut details);
    blocks.push(doc::Block::Details("Versions, options, seeds and hashes of every input".into(), details));

    let summary = out.join("summary.md");
    write(&summary, doc::markdown(&blocks).as_bytes())?;
    let index = out.join("index.html");
    write(&index, doc::html("feel report", &blocks).as_bytes())?;
    Ok(Written { index, summary, figures: figures.stems })
}
