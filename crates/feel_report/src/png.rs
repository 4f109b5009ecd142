//! PNGs are the SVG figures rasterised with resvg, text set in the bundled
//! DejaVu Sans (so they look the same on every machine, with no font
//! library installed).

use std::sync::{Arc, OnceLock};

use resvg::{tiny_skia, usvg};
use thiserror::Error;

/// Why a figure could not be rasterised.
#[derive(Debug, Error)]
pub enum RenderError {
    /// The SVG does not parse.
    #[error("the SVG does not parse: {0}")]
    Svg(#[from] usvg::Error),
    /// The image would be too large or empty.
    #[error("cannot make a {0} x {1} image")]
    Size(u32, u32),
    /// The PNG encoder failed.
    #[error("PNG: {0}")]
    Png(#[from] png::EncodingError),
}

static FONT: &[u8] = include_bytes!("../fonts/DejaVuSans.ttf");

fn options() -> &'static usvg::Options<'static> {
    static OPTIONS: OnceLock<usvg::Options<'static>> = OnceLock::new();
    OPTIONS.get_or_init(|| {
        let mut fonts = usvg::fontdb::Database::new();
        fonts.load_font_data(FONT.to_vec());
        fonts.set_sans_serif_family("DejaVu Sans");
        fonts.set_serif_family("DejaVu Sans");
        fonts.set_monospace_family("DejaVu Sans");
        usvg::Options {
            font_family: "DejaVu Sans".into(),
            fontdb: Arc::new(fonts),
            ..usvg::Options::default()
        }
    })
}

/// Rasterises `svg` at `scale` × its size and encodes it as PNG.
pub fn render(svg: &str, scale: f32) -> Result<Vec<u8>, RenderError> {
    let tree = usvg::Tree::from_str(svg, options())?;
    let size = tree.size().to_int_size();
    let (w, h) = ((size.width() as f32 * scale).ceil() as u32, (size.height() as f32 * scale).ceil() as u32);
    let mut pixmap = tiny_skia::Pixmap::new(w, h).ok_or(RenderError::Size(w, h))?;
    pixmap.fill(tiny_skia::Color::WHITE);
    resvg::render(&tree, tiny_skia::Transform::from_scale(scale, scale), &mut pixmap.as_mut());
    // Opaque (white background): RGB, not RGBA — a quarter fewer bytes to
    // compress — at the encoder's best compression.
    let rgb: Vec<u8> = pixmap.data().chunks_exact(4).flat_map(|p| [p[0], p[1], p[2]]).collect();
    let mut out = Vec::new();
    {
        let mut encoder = png::Encoder::new(&mut out, w, h);
        encoder.set_color(png::ColorType::Rgb);
        encoder.set_depth(png::BitDepth::Eight);
        encoder.set_compression(png::Compression::Best);
        encoder.set_adaptive_filter(png::AdaptiveFilterType::Adaptive);
        let mut writer = encoder.write_header()?;
        writer.write_image_data(&rgb)?;
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn text_is_drawn_with_the_bundled_font() {
        let blank = r#"<svg xmlns="http://www.w3.org/2000/svg" width="80" height="30"></svg>"#;
        let text = r#"<svg xmlns="http://www.w3.org/2000/svg" width="80" height="30"><text x="4" y="20" font-family="sans-serif" font-size="16">β 0.99</text></svg>"#;
        let decode = |png: Vec<u8>| tiny_skia::Pixmap::decode_png(&png).unwrap();
        let blank = decode(render(blank, 1.0).unwrap());
        let text = decode(render(text, 1.0).unwrap());
        assert_eq!((text.width(), text.height()), (80, 30));
        assert!(blank.pixels().iter().all(|p| p.red() == 255));
        let inked = text.pixels().iter().filter(|p| p.red() < 128).count();
        assert!(inked > 40, "only {inked} dark pixels: no glyphs drawn");
    }
}
