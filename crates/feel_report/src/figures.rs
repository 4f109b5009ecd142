//! A figure and its caption as one step: the SVG and PNG written, the block
//! that shows them returned.

use std::path::{Path, PathBuf};

use crate::doc::Block;
use crate::error::ReportError;
use crate::png;

pub(crate) struct Figures {
    pub(crate) out: PathBuf,
    pub(crate) scale: f32,
    pub(crate) stems: Vec<String>,
}

impl Figures {
    pub(crate) fn add(
        &mut self,
        stem: String,
        caption: String,
        svg: Result<String, Box<dyn std::error::Error + Send + Sync>>,
    ) -> Result<Block, ReportError> {
        let svg = svg.map_err(|e| ReportError::Plot { figure: stem.clone(), reason: e.to_string() })?;
        let png = png::render(&svg, self.scale)
            .map_err(|e| ReportError::Plot { figure: stem.clone(), reason: e.to_string() })?;
        let dir = self.out.join("figures");
        write(&dir.join(format!("{stem}.svg")), svg.as_bytes())?;
        write(&dir.join(format!("{stem}.png")), &png)?;
        self.stems.push(stem.clone());
        Ok(Block::Figure(stem, caption, svg))
    }
}

pub(crate) fn write(path: &Path, bytes: &[u8]) -> Result<(), ReportError> {
    std::fs::write(path, bytes).map_err(|source| ReportError::Io { path: path.into(), source })
}

pub(crate) fn threshold_slug(threshold: f64) -> String {
    format!("b{threshold:.2}")
}
