//! The figures, drawn with plotters into SVG strings. Colours are the
//! Okabe–Ito palette (distinguishable with the common colour-vision
//! deficiencies) and every series also has its own marker; shaded maps use a
//! single-hue blue scale, as the paper's Fig. 7.

use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use crate::stats::{Point, Series};

type DrawResult<T> = Result<T, Box<dyn std::error::Error + Send + Sync>>;

const FONT: &str = "sans-serif";

fn colour(i: usize) -> RGBColor {
    let (r, g, b) = crate::palette::series(i);
    RGBColor(r, g, b)
}

fn blues(t: f64) -> RGBColor {
    let (r, g, b) = crate::palette::blues(t);
    RGBColor(r, g, b)
}

/// Draws a marker of kind `kind` (circle, triangle, square, diamond, …).
fn marker<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    kind: usize,
    at: (i32, i32),
    size: i32,
    colour: RGBColor,
) -> DrawResult<()>
where
    DB::ErrorType: 'static,
{
    let (x, y) = at;
    let style = colour.filled();
    match kind % 4 {
        0 => area.draw(&Circle::new(at, size, style))?,
        1 => area.draw(&Polygon::new(
            vec![(x, y - size - 1), (x - size - 1, y + size), (x + size + 1, y + size)],
            style,
        ))?,
        2 => area.draw(&Rectangle::new([(x - size, y - size), (x + size, y + size)], style))?,
        _ => area.draw(&Polygon::new(
            vec![(x, y - size - 2), (x + size + 1, y), (x, y + size + 2), (x - size - 1, y)],
            style,
        ))?,
    }
    Ok(())
}

fn svg(
    width: u32,
    height: u32,
    draw: impl FnOnce(&DrawingArea<SVGBackend<'_>, Shift>) -> DrawResult<()>,
) -> DrawResult<String> {
    let mut out = String::new();
    {
        let root = SVGBackend::with_string(&mut out, (width, height)).into_drawing_area();
        root.fill(&WHITE)?;
        draw(&root)?;
        root.present()?;
    }
    Ok(out)
}

/// A curve's point: x, y and the ± sd shaded around y, if any.
pub type XY = (f64, f64, Option<f64>);

/// A line figure: one curve per series (solid), optional ± sd band (shaded).
pub struct Curves<'a> {
    /// Figure title.
    pub title: String,
    /// X axis label, with unit.
    pub x_label: &'a str,
    /// Y axis label, with unit.
    pub y_label: &'a str,
    /// The series.
    pub series: &'a [&'a Series],
    /// Point → (x, y, ±sd) (y ± sd shaded when `Some`).
    pub value: &'a dyn Fn(&Point) -> XY,
    /// X range; `None` to fit the data.
    pub x_range: Option<(f64, f64)>,
    /// Label the first and last point of each curve with its β.
    pub label_thresholds: bool,
    /// Highest y the axis needs (100 for an error in %).
    pub y_max: Option<f64>,
    /// Lowest y a value can take (0 for an error, 1 for contacts to a
    /// decision): a ± sd band is cut there.
    pub y_floor: f64,
    /// The paper's values, drawn as hollow markers: (policy rank, x, y).
    pub paper: Vec<(usize, f64, f64)>,
}

fn error_against_threshold(p: &Point) -> XY {
    (p.threshold, p.error_mean, Some(p.error_sd))
}

impl<'a> Curves<'a> {
    /// Error (%) against belief threshold for `series`: the common case,
    /// which other figures override field by field.
    pub fn default_for(series: &'a [&'a Series]) -> Curves<'a> {
        Curves {
            title: String::new(),
            x_label: "belief threshold β",
            y_label: "error (%)",
            series,
            value: &error_against_threshold,
            x_range: Some((0.0, 1.0)),
            label_thresholds: false,
            y_max: Some(100.0),
            y_floor: 0.0,
            paper: Vec::new(),
        }
    }
}

fn nice_max(value: f64) -> f64 {
    if !value.is_finite() || value <= 0.0 {
        return 1.0;
    }
    let magnitude = 10f64.powf(value.log10().floor());
    // Fine enough steps that the data fill most of the axis.
    for step in [1.0, 1.5, 2.0, 2.5, 3.0, 4.0, 5.0, 6.0, 8.0, 10.0] {
        if step * magnitude >= value {
            return step * magnitude;
        }
    }
    10.0 * magnitude
}

/// Pixels a label's line takes, and a character of it (13 px text).
const LABEL_LINE_PX: i32 = 15;
const LABEL_CHAR_PX: i32 = 8;

/// Moves labels apart: each, in turn from the top, goes to the nearest
/// place (up or down, a line at a time) where it overlaps no label placed
/// before it, inside `top..bottom` (the plot's pixel rows).
fn spread_labels(labels: &mut [(i32, i32, RGBColor, String)], top: i32, bottom: i32) {
    labels.sort_by_key(|l| (l.1, l.0));
    let width = |text: &str| text.chars().count() as i32 * LABEL_CHAR_PX;
    for i in 0..labels.len() {
        let (x, y, w) = (labels[i].0, labels[i].1, width(&labels[i].3));
        let free = |y: i32| {
            (top + LABEL_LINE_PX..=bottom).contains(&y)
                && labels[..i].iter().all(|o| {
                    let overlap_x = x < o.0 + width(&o.3) && o.0 < x + w;
                    !(overlap_x && (y - o.1).abs() < LABEL_LINE_PX)
                })
        };
        let offsets = (0..40).flat_map(|k| [k * LABEL_LINE_PX, -k * LABEL_LINE_PX]);
        if let Some(y) = offsets.map(|d| y + d).find(|&y| free(y)) {
            labels[i].1 = y;
        }
    }
}

/// Error against threshold, contacts against threshold, speed–accuracy.
pub fn curves(spec: &Curves<'_>) -> DrawResult<String> {
    svg(860, 540, |root| {
        let points: Vec<(usize, Vec<XY>)> = spec
            .series
            .iter()
            .map(|s| (s.key.policy_rank, s.points.iter().map(|p| (spec.value)(p)).collect()))
            .collect();
        let finite = |v: &f64| v.is_finite();
        let y_top = points
            .iter()
            .flat_map(|(_, p)| p.iter().map(|(_, y, sd)| y + sd.unwrap_or(0.0)))
            .chain(spec.paper.iter().map(|p| p.2))
            .filter(finite)
            .fold(0.0, f64::max);
        let (x_lo, x_hi) = spec.x_range.unwrap_or_else(|| {
            let hi =
                points.iter().flat_map(|(_, p)| p.iter().map(|q| q.0)).filter(finite).fold(0.0, f64::max);
            (0.0, nice_max(hi * 1.05))
        });
        let y_hi = spec.y_max.map_or(nice_max(y_top * 1.05), |cap| nice_max(y_top * 1.05).min(cap));
        let mut chart = ChartBuilder::on(root)
            .caption(&spec.title, (FONT, 22))
            .margin(16)
            .x_label_area_size(50)
            .y_label_area_size(64)
            .build_cartesian_2d(x_lo..x_hi, 0.0..y_hi)?;
        let y_format = |v: &f64| if y_hi > 10.0 { format!("{v:.0}") } else { format!("{v:.1}") };
        let x_format = |v: &f64| if x_hi > 10.0 { format!("{v:.0}") } else { format!("{v:.1}") };
        chart
            .configure_mesh()
            .y_label_formatter(&y_format)
            .x_label_formatter(&x_format)
            .x_desc(spec.x_label)
            .y_desc(spec.y_label)
            .axis_desc_style((FONT, 16))
            .label_style((FONT, 14))
            // A light grid at the labelled values only: a dense minor grid
            // is noise to the eye and most of a PNG's bytes.
            .max_light_lines(0)
            .bold_line_style(RGBColor(0xe4, 0xe4, 0xe4))
            .draw()?;
        let mut labels: Vec<(i32, i32, RGBColor, String)> = Vec::new();
        let banded = points.iter().filter(|(_, p)| p.iter().filter(|q| q.2.is_some()).count() > 1).count();
        for (series, (rank, pts)) in spec.series.iter().zip(&points) {
            let c = colour(*rank);
            let line: Vec<(f64, f64)> =
                pts.iter().map(|p| (p.0, p.1)).filter(|p| p.0.is_finite() && p.1.is_finite()).collect();
            let kind = *rank;
            chart
                .draw_series(LineSeries::new(line.clone(), c.stroke_width(2)))?
                .label(series.key.label())
                .legend(move |(x, y)| {
                    EmptyElement::at((x, y))
                        + PathElement::new(vec![(-4, 0), (18, 0)], c.stroke_width(2))
                        + match kind % 4 {
                            0 => Circle::new((7, 0), 4, c.filled()).into_dyn(),
                            1 => Polygon::new(vec![(7, -5), (2, 4), (12, 4)], c.filled()).into_dyn(),
                            2 => Rectangle::new([(3, -4), (11, 4)], c.filled()).into_dyn(),
                            _ => Polygon::new(vec![(7, -6), (12, 0), (7, 6), (2, 0)], c.filled()).into_dyn(),
                        }
                });
            // ± sd, cut at what a value can be: shaded for one or two
            // curves; for more, the band's edges as thin dashed lines (shades
            // of several colours overlapping read as one muddy area).
            let floor = spec.y_floor.max(0.0);
            let edge = |sign: f64| -> Vec<(f64, f64)> {
                pts.iter()
                    .filter_map(|&(x, y, sd)| sd.map(|sd| (x, (y + sign * sd).clamp(floor, y_hi))))
                    .filter(|p| p.0.is_finite() && p.1.is_finite())
                    .collect()
            };
            let (upper, mut lower) = (edge(1.0), edge(-1.0));
            if upper.len() > 1 && banded <= 2 {
                lower.reverse();
                let band: Vec<(f64, f64)> = upper.into_iter().chain(lower).collect();
                chart.draw_series(std::iter::once(Polygon::new(band, c.mix(0.14).filled())))?;
            } else if upper.len() > 1 {
                for side in [upper, lower] {
                    chart.draw_series(DashedLineSeries::new(side, 5, 4, c.mix(0.55).stroke_width(1)))?;
                }
            }
            // Markers and labels in backend pixels, so on the whole canvas.
            let area = root;
            for &(x, y) in &line {
                marker(area, kind, chart.backend_coord(&(x, y)), 4, c)?;
            }
            if spec.label_thresholds && !line.is_empty() {
                // Every curve's last threshold (the first is β's lowest, at the left).
                if let Some(p) = series.points.last() {
                    let (x, y) = line[line.len() - 1];
                    let (px, py) = chart.backend_coord(&(x, y));
                    labels.push((px + 8, py - 6, c, format!("β {:.2}", p.threshold)));
                }
            }
        }
        let rows = chart.plotting_area().get_pixel_range().1;
        spread_labels(&mut labels, rows.start, rows.end - 4);
        for (px, py, c, text) in &labels {
            let style = (FONT, 13).into_font().color(c).pos(Pos::new(HPos::Left, VPos::Bottom));
            root.draw(&Text::new(text.clone(), (*px, *py), style))?;
        }
        paper_markers(&mut chart, &spec.paper)?;
        legend(&mut chart)?;
        Ok(())
    })
}

type Chart<'a, DB> = ChartContext<
    'a,
    DB,
    Cartesian2d<plotters::coord::types::RangedCoordf64, plotters::coord::types::RangedCoordf64>,
>;

/// The series legend, upper right, as every line and bar figure has it.
fn legend<'a, DB: DrawingBackend + 'a>(
    chart: &mut Chart<'a, DB>,
) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::UpperRight)
        .background_style(WHITE.mix(0.9))
        .border_style(RGBColor(0x88, 0x88, 0x88))
        .label_font((FONT, 15))
        .draw()
}

/// The paper's values as hollow circles in each policy's colour, with one
/// legend entry.
fn paper_markers<'a, DB: DrawingBackend + 'a>(
    chart: &mut Chart<'a, DB>,
    paper: &[(usize, f64, f64)],
) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
    if paper.is_empty() {
        return Ok(());
    }
    let grey = RGBColor(0x44, 0x44, 0x44);
    chart
        .draw_series(paper.iter().map(|&(rank, x, y)| Circle::new((x, y), 8, colour(rank).stroke_width(3))))?
        .label("paper (real robot)")
        .legend(move |(x, y)| Circle::new((x + 7, y), 6, grey.stroke_width(2)));
    Ok(())
}

/// One series of bars: label, policy rank, per group (value, whisker low,
/// whisker high) or nothing.
pub type BarSeries = (String, usize, Vec<Option<(f64, f64, f64)>>);

/// One bar group per threshold, one bar per series: the error with its 95 %
/// interval as whiskers, and the paper's values as hollow markers.
pub struct Bars<'a> {
    /// Figure title.
    pub title: String,
    /// Y axis label.
    pub y_label: &'a str,
    /// X axis label.
    pub x_label: &'a str,
    /// The groups' labels (thresholds, readings, …).
    pub groups: Vec<String>,
    /// Per series: label, policy rank, and per group (value, whisker low, whisker high).
    pub series: Vec<BarSeries>,
    /// The paper's values: (policy rank, threshold index, value).
    pub paper: Vec<(usize, usize, f64)>,
}

/// Grouped bars with whiskers (the paper's real-time figures).
pub fn bars(spec: &Bars<'_>) -> DrawResult<String> {
    svg(860, 540, |root| {
        let groups = spec.groups.len().max(1);
        let per = spec.series.len().max(1);
        let top = spec
            .series
            .iter()
            .flat_map(|(_, _, v)| v.iter().flatten().map(|b| b.2))
            .chain(spec.paper.iter().map(|p| p.2))
            .filter(|v| v.is_finite())
            .fold(0.0, f64::max);
        let y_hi = nice_max(top * 1.1);
        let mut chart = ChartBuilder::on(root)
            .caption(&spec.title, (FONT, 22))
            .margin(16)
            .x_label_area_size(50)
            .y_label_area_size(64)
            .build_cartesian_2d(0.0..groups as f64, 0.0..y_hi)?;
        let labels = spec.groups.clone();
        let x_format = move |v: &f64| {
            let g = v.floor() as usize;
            if (v - g as f64 - 0.5).abs() < 1e-9 && g < labels.len() {
                labels[g].clone()
            } else {
                String::new()
            }
        };
        chart
            .configure_mesh()
            .x_labels(groups * 2 + 1)
            .x_label_formatter(&x_format)
            .disable_x_mesh()
            .y_desc(spec.y_label)
            .x_desc(spec.x_label)
            .axis_desc_style((FONT, 16))
            .label_style((FONT, 14))
            .max_light_lines(0)
            .bold_line_style(RGBColor(0xe4, 0xe4, 0xe4))
            .draw()?;
        let width = 0.8 / per as f64;
        let x_of = |g: usize, i: usize| g as f64 + 0.1 + width * (i as f64 + 0.5);
        for (i, (label, rank, values)) in spec.series.iter().enumerate() {
            let c = colour(*rank);
            let rects: Vec<_> = values
                .iter()
                .enumerate()
                .filter_map(|(g, v)| v.map(|(y, _, _)| (g, y)))
                .map(|(g, y)| {
                    let x = x_of(g, i);
                    Rectangle::new([(x - width * 0.45, 0.0), (x + width * 0.45, y)], c.mix(0.75).filled())
                })
                .collect();
            chart
                .draw_series(rects)?
                .label(label.clone())
                .legend(move |(x, y)| Rectangle::new([(x, y - 5), (x + 14, y + 5)], c.mix(0.75).filled()));
            for (g, v) in values.iter().enumerate() {
                let Some((_, lo, hi)) = v else { continue };
                let x = x_of(g, i);
                let cap = width * 0.2;
                let black = RGBColor(0x22, 0x22, 0x22).stroke_width(2);
                chart.draw_series(std::iter::once(PathElement::new(vec![(x, *lo), (x, *hi)], black)))?;
                for y in [*lo, *hi] {
                    chart.draw_series(std::iter::once(PathElement::new(
                        vec![(x - cap, y), (x + cap, y)],
                        black,
                    )))?;
                }
            }
        }
        let paper: Vec<(usize, f64, f64)> = spec
            .paper
            .iter()
            .filter_map(|&(rank, g, y)| {
                let i = spec.series.iter().position(|s| s.1 == rank)?;
                Some((rank, x_of(g, i), y))
            })
            .collect();
        paper_markers(&mut chart, &paper)?;
        legend(&mut chart)?;
        Ok(())
    })
}

/// A confusion matrix: rows true class, columns decided class, cells shaded
/// by the row's share and labelled with the count.
pub fn confusion(title: &str, classes: &[String], counts: &[Vec<u64>]) -> DrawResult<String> {
    let k = classes.len();
    svg(620, 600, |root| {
        let mut chart = ChartBuilder::on(root)
            .caption(title, (FONT, 20))
            .margin(14)
            .margin_left(24)
            .x_label_area_size(70)
            .y_label_area_size(90)
            .build_cartesian_2d(0.0..k as f64, 0.0..k as f64)?;
        chart.configure_mesh().disable_mesh().disable_x_axis().disable_y_axis().draw()?;
        let area = root;
        for t in 0..k {
            let total: u64 = counts[t].iter().sum();
            for d in 0..k {
                let share = if total == 0 { 0.0 } else { counts[t][d] as f64 / total as f64 };
                let y = (k - 1 - t) as f64;
                chart.draw_series(std::iter::once(Rectangle::new(
                    [(d as f64, y), (d as f64 + 1.0, y + 1.0)],
                    blues(share).filled(),
                )))?;
                let ink = if share > 0.55 { WHITE } else { BLACK };
                let at = chart.backend_coord(&(d as f64 + 0.5, y + 0.5));
                let style = (FONT, 15).into_font().color(&ink).pos(Pos::new(HPos::Center, VPos::Center));
                area.draw(&Text::new(counts[t][d].to_string(), at, style))?;
            }
        }
        for (i, class) in classes.iter().enumerate() {
            let (x, y) = chart.backend_coord(&(i as f64 + 0.5, 0.0));
            let style = (FONT, 14).into_font().color(&BLACK).pos(Pos::new(HPos::Center, VPos::Top));
            root.draw(&Text::new(class.clone(), (x, y + 8), style))?;
            let (x, y) = chart.backend_coord(&(0.0, (k - 1 - i) as f64 + 0.5));
            let style = (FONT, 14).into_font().color(&BLACK).pos(Pos::new(HPos::Right, VPos::Center));
            root.draw(&Text::new(class.clone(), (x - 8, y), style))?;
        }
        let (x0, y0) = chart.backend_coord(&(k as f64 / 2.0, 0.0));
        let style = (FONT, 16).into_font().color(&BLACK).pos(Pos::new(HPos::Center, VPos::Top));
        root.draw(&Text::new("decided class", (x0, y0 + 34), style))?;
        let (x1, y1) = chart.backend_coord(&(0.0, k as f64 / 2.0));
        let style = (FONT, 16)
            .into_font()
            .transform(FontTransform::Rotate270)
            .color(&BLACK)
            .pos(Pos::new(HPos::Center, VPos::Bottom));
        root.draw(&Text::new("true class", (x1 - 80, y1), style))?;
        Ok(())
    })
}

/// One object's panel of an interestingness map.
pub struct MapPanel {
    /// Object.
    pub object: String,
    /// Outline seen from above, mm.
    pub outline: Vec<[f64; 2]>,
    /// Mean interestingness per location (NaN: no data).
    pub values: Vec<f64>,
}

/// Interestingness maps (Fig. 7): per object, the locations around its
/// outline shaded by mean interestingness; one colour scale for the figure,
/// or `range` when given (so figures of one policy share a scale).
pub fn interestingness(
    title: &str,
    panels: &[MapPanel],
    range: Option<(f64, f64)>,
    scale_label: &str,
) -> DrawResult<String> {
    let columns = 3usize;
    let rows = panels.len().div_ceil(columns).max(1);
    let (panel_w, panel_h) = (300u32, 320u32);
    let bar_w = 110u32;
    let width = panel_w * columns as u32 + bar_w;
    let height = panel_h * rows as u32 + 50;
    let values: Vec<f64> =
        panels.iter().flat_map(|p| p.values.iter().copied()).filter(|v| v.is_finite()).collect();
    // From 0: interestingness is never negative, and a scale from the
    // lowest value would make small differences look large.
    let lo = values.iter().copied().fold(0.0, f64::min);
    let hi = values.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let (lo, hi) = range.unwrap_or((lo, hi));
    let (lo, hi) = if lo.is_finite() && hi > lo { (lo, hi) } else { (lo.min(0.0), lo.max(0.0) + 1.0) };
    let scale = move |v: f64| (v - lo) / (hi - lo);
    svg(width, height, |canvas| {
        let root = canvas.titled(title, (FONT, 22))?;
        let (maps, bar) = root.split_horizontally(panel_w * columns as u32);
        let cells = maps.split_evenly((rows, columns));
        for (panel, area) in panels.iter().zip(&cells) {
            let reach = panel.outline.iter().map(|[x, y]| x.hypot(*y)).fold(0.0, f64::max);
            let ring = reach + 22.0;
            let extent = ring + 24.0;
            let mut chart = ChartBuilder::on(area)
                .caption(&panel.object, (FONT, 18))
                .margin(6)
                .build_cartesian_2d(-extent..extent, -extent..extent)?;
            let mut outline: Vec<(f64, f64)> = panel.outline.iter().map(|[x, y]| (*x, *y)).collect();
            chart.draw_series(std::iter::once(Polygon::new(
                outline.clone(),
                RGBColor(0xdd, 0xdd, 0xdd).filled(),
            )))?;
            if let Some(first) = outline.first().copied() {
                outline.push(first);
            }
            chart.draw_series(std::iter::once(PathElement::new(
                outline,
                RGBColor(0x55, 0x55, 0x55).stroke_width(2),
            )))?;
            let n = panel.values.len();
            // Circles and labels in backend pixels, so on the whole canvas.
            let plot = canvas;
            for (s, &v) in panel.values.iter().enumerate() {
                let theta = 2.0 * std::f64::consts::PI * s as f64 / n as f64;
                let at = chart.backend_coord(&(ring * theta.cos(), ring * theta.sin()));
                if v.is_finite() {
                    plot.draw(&Circle::new(at, 8, blues(scale(v)).filled()))?;
                } else {
                    plot.draw(&Circle::new(at, 8, RGBColor(0xbb, 0xbb, 0xbb).stroke_width(1)))?;
                }
                plot.draw(&Circle::new(at, 8, RGBColor(0x33, 0x33, 0x33).stroke_width(1)))?;
                if s % 5 == 0 {
                    let label =
                        chart.backend_coord(&((ring + 16.0) * theta.cos(), (ring + 16.0) * theta.sin()));
                    let style =
                        (FONT, 12).into_font().color(&BLACK).pos(Pos::new(HPos::Center, VPos::Center));
                    plot.draw(&Text::new(s.to_string(), label, style))?;
                }
            }
        }
        // The colour bar.
        let (bx, by, bh) = (20, 40, (panel_h * rows as u32).saturating_sub(80) as i32);
        let steps = 64;
        for i in 0..steps {
            let t0 = i as f64 / steps as f64;
            let y0 = by + bh - ((i + 1) * bh / steps);
            let y1 = by + bh - (i * bh / steps);
            bar.draw(&Rectangle::new([(bx, y0), (bx + 22, y1)], blues(t0 + 0.5 / steps as f64).filled()))?;
        }
        bar.draw(&Rectangle::new([(bx, by), (bx + 22, by + bh)], BLACK.stroke_width(1)))?;
        for (t, v) in [(0.0, lo), (0.5, (lo + hi) / 2.0), (1.0, hi)] {
            let y = by + bh - (t * f64::from(bh)) as i32;
            let style = (FONT, 12).into_font().color(&BLACK).pos(Pos::new(HPos::Left, VPos::Center));
            bar.draw(&Text::new(format!("{v:.3}"), (bx + 28, y), style))?;
        }
        let style = (FONT, 13).into_font().color(&BLACK).pos(Pos::new(HPos::Left, VPos::Bottom));
        bar.draw(&Text::new(scale_label, (bx - 4, by - 10), style))?;
        Ok(())
    })
}

/// One live episode's panel of a timeline figure.
pub struct TimelinePanel {
    /// Panel title.
    pub title: String,
    /// Posterior per class after each contact ([step][class]).
    pub posterior: Vec<Vec<f64>>,
    /// Location of each contact.
    pub locations: Vec<u8>,
}

/// Timelines of live sessions: the posterior over classes after each
/// contact, the threshold, and the location of each contact along the top.
pub fn timelines(
    title: &str,
    classes: &[String],
    threshold: f64,
    panels: &[TimelinePanel],
) -> DrawResult<String> {
    let columns = panels.len().clamp(1, 3);
    let rows = panels.len().div_ceil(columns).max(1);
    let (panel_w, panel_h) = (390u32, 300u32); // three across fit the page (1180 px) unscaled
    let width = panel_w * columns as u32;
    let height = panel_h * rows as u32 + 70;
    svg(width, height, |canvas| {
        let root = canvas.titled(title, (FONT, 20))?;
        let (legend, body) = root.split_vertically(34);
        let mut x = 12;
        for (n, class) in classes.iter().enumerate() {
            let c = colour(n);
            legend.draw(&PathElement::new(vec![(x, 16), (x + 24, 16)], c.stroke_width(2)))?;
            marker(&legend, n, (x + 12, 16), 4, c)?;
            let style = (FONT, 14).into_font().color(&BLACK).pos(Pos::new(HPos::Left, VPos::Center));
            legend.draw(&Text::new(class.clone(), (x + 30, 16), style))?;
            x += 40 + 9 * class.chars().count() as i32;
        }
        let style = (FONT, 14).into_font().color(&BLACK).pos(Pos::new(HPos::Left, VPos::Center));
        legend.draw(&PathElement::new(vec![(x, 16), (x + 24, 16)], BLACK.stroke_width(1)))?;
        legend.draw(&Text::new(
            format!("threshold β = {threshold:.2}; numbers: location"),
            (x + 30, 16),
            style,
        ))?;
        let cells = body.split_evenly((rows, columns));
        for (panel, area) in panels.iter().zip(&cells) {
            let steps = panel.posterior.len();
            let mut chart = ChartBuilder::on(area)
                .caption(&panel.title, (FONT, 14))
                .margin(8)
                .x_label_area_size(36)
                .y_label_area_size(44)
                .build_cartesian_2d(0.5..steps as f64 + 0.5, 0.0..1.12)?;
            chart
                .configure_mesh()
                .x_desc("contact")
                .y_desc("posterior")
                .axis_desc_style((FONT, 13))
                .label_style((FONT, 12))
                .x_labels(steps.min(10))
                .x_label_formatter(&|v| format!("{v:.0}"))
                .y_labels(6)
                .light_line_style(RGBColor(0xf0, 0xf0, 0xf0))
                .bold_line_style(RGBColor(0xdd, 0xdd, 0xdd))
                .draw()?;
            chart.draw_series(DashedLineSeries::new(
                vec![(0.5, threshold), (steps as f64 + 0.5, threshold)],
                5,
                4,
                BLACK.stroke_width(1),
            ))?;
            // Markers and labels in backend pixels, so on the whole canvas.
            let plot = canvas;
            for n in 0..classes.len() {
                let c = colour(n);
                let line: Vec<(f64, f64)> =
                    panel.posterior.iter().enumerate().map(|(i, p)| ((i + 1) as f64, p[n])).collect();
                chart.draw_series(LineSeries::new(line.clone(), c.stroke_width(2)))?;
                if steps <= 40 {
                    for p in &line {
                        marker(plot, n, chart.backend_coord(p), 3, c)?;
                    }
                }
            }
            let every = steps.div_ceil(15).max(1);
            for (i, location) in panel.locations.iter().enumerate() {
                if i % every == 0 {
                    let at = chart.backend_coord(&((i + 1) as f64, 1.07));
                    let style =
                        (FONT, 12).into_font().color(&BLACK).pos(Pos::new(HPos::Center, VPos::Center));
                    plot.draw(&Text::new(location.to_string(), at, style))?;
                }
            }
        }
        Ok(())
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn blue_scale_runs_from_white_to_dark_blue() {
        assert_eq!(blues(0.0), RGBColor(0xf7, 0xfb, 0xff));
        assert_eq!(blues(1.0), RGBColor(0x08, 0x30, 0x6b));
        assert_eq!(blues(f64::NAN), blues(0.0));
        // Monotone in darkness.
        let lum = |c: RGBColor| u32::from(c.0) + u32::from(c.1) + u32::from(c.2);
        assert!((1..=20).all(|i| lum(blues(f64::from(i) / 20.0)) <= lum(blues(f64::from(i - 1) / 20.0))));
    }

    #[test]
    fn nice_maxima() {
        assert_eq!(nice_max(37.0), 40.0);
        assert_eq!(nice_max(27.5), 30.0);
        assert_eq!(nice_max(73.0), 80.0);
        assert_eq!(nice_max(9.5), 10.0);
        assert_eq!(nice_max(0.0), 1.0);
        assert_eq!(nice_max(1.8), 2.0);
    }
}
