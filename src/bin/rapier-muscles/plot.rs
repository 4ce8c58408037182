//! Scatter plots in SVG and PNG (plotters, with a bundled DejaVu Sans font).

use anyhow::{anyhow, Context, Result};
use image::codecs::png::PngEncoder;
use image::{ColorType, ImageEncoder};
use plotters::coord::types::RangedCoordf64;
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::{register_font, FontStyle};
use rapier_muscles::analysis::RestKind;
use std::path::Path;
use std::sync::Once;

static FONT: Once = Once::new();

fn ensure_font() {
    FONT.call_once(|| {
        let bytes: &'static [u8] = include_bytes!("../../../assets/fonts/DejaVuSans.ttf");
        let _ = register_font("sans-serif", FontStyle::Normal, bytes);
    });
}

/// One panel of a figure: points coloured by a value in [-1, 1], and optional lines.
pub struct Panel {
    pub title: String,
    pub x_label: String,
    pub y_label: String,
    /// `(x, y, colour value in [-1, 1])`.
    pub points: Vec<(f64, f64, f64)>,
    /// Each point's kind (its marker), parallel to `points`; empty: every point a rest.
    pub kinds: Vec<RestKind>,
    /// Polylines drawn in black.
    pub lines: Vec<Vec<(f64, f64)>>,
    /// What the colour means.
    pub colour_label: String,
    /// The real values the colour's -1 and +1 stand for (the bar's tick labels).
    pub colour_scale: (f64, f64),
}

/// Blue (-1) through grey (0) to red (+1).
fn colour(value: f64) -> RGBColor {
    let v = if value.is_finite() {
        value.clamp(-1.0, 1.0)
    } else {
        0.0
    };
    let grey = 150.0;
    let (r, g, b) = if v < 0.0 {
        let t = -v;
        (
            grey * (1.0 - t) + 30.0 * t,
            grey * (1.0 - t) + 80.0 * t,
            grey * (1.0 - t) + 220.0 * t,
        )
    } else {
        (
            grey * (1.0 - v) + 210.0 * v,
            grey * (1.0 - v) + 40.0 * v,
            grey * (1.0 - v) + 40.0 * v,
        )
    };
    RGBColor(r as u8, g as u8, b as u8)
}

/// An axis label: at most 3 significant decimals, and never `-0`.
fn tick(value: &f64) -> String {
    let text = format!("{:.3}", value);
    let text = text.trim_end_matches('0').trim_end_matches('.').to_string();
    if text == "-0" {
        "0".to_string()
    } else {
        text
    }
}

/// A chart over plain `f64` axes.
type Chart<'a, DB> = ChartContext<'a, DB, Cartesian2d<RangedCoordf64, RangedCoordf64>>;

/// A panel's chart: caption, axes over `x` and `y` with titled, `-0`-free tick labels.
fn frame<'a, DB: DrawingBackend>(
    area: &'a DrawingArea<DB, Shift>,
    [title, x_label, y_label]: [&str; 3],
    x: (f64, f64),
    y: (f64, f64),
) -> Result<Chart<'a, DB>, DrawingAreaErrorKind<DB::ErrorType>> {
    let mut chart = ChartBuilder::on(area)
        .caption(title, ("sans-serif", 18))
        .margin(12)
        .x_label_area_size(42)
        .y_label_area_size(70)
        .build_cartesian_2d(x.0..x.1, y.0..y.1)?;
    chart
        .configure_mesh()
        .x_desc(x_label)
        .y_desc(y_label)
        .x_label_formatter(&tick)
        .y_label_formatter(&tick)
        .label_style(("sans-serif", 13))
        .draw()?;
    Ok(chart)
}

fn bounds(values: impl Iterator<Item = f64>) -> (f64, f64) {
    let (lo, hi) = values
        .filter(|v| v.is_finite())
        .fold((f64::MAX, f64::MIN), |(lo, hi), v| (lo.min(v), hi.max(v)));
    if lo > hi {
        return (-1.0, 1.0);
    }
    let pad = ((hi - lo) * 0.06).max(1e-3);
    (lo - pad, hi + pad)
}

/// A marker's shape and size for each kind: filled circle rest, filled triangle at a limit,
/// hollow circle neutral, bold hollow circle marginal, hollow triangle unstable, cross
/// unconverged.
enum Shape {
    Circle(u32, Option<u32>),
    Triangle(u32, Option<u32>),
    Cross(u32),
}

fn shape(kind: RestKind) -> Shape {
    match kind {
        RestKind::Rest => Shape::Circle(3, None),
        RestKind::AtLimit => Shape::Triangle(5, None),
        RestKind::Neutral => Shape::Circle(4, Some(1)),
        RestKind::Marginal => Shape::Circle(6, Some(2)),
        RestKind::Unstable => Shape::Triangle(5, Some(1)),
        RestKind::Unconverged => Shape::Cross(4),
    }
}

/// `Some(width)`: hollow with that stroke; `None`: filled.
fn style(colour: RGBColor, stroke: Option<u32>) -> ShapeStyle {
    stroke.map_or(colour.filled(), |w| colour.stroke_width(w))
}

/// Draws `points` (x, y, colour value) of one kind onto `chart`.
fn draw_kind<DB: DrawingBackend>(
    chart: &mut Chart<'_, DB>,
    kind: RestKind,
    points: &[(f64, f64, f64)],
) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
    let at = |p: &(f64, f64, f64)| ((p.0, p.1), colour(p.2));
    match shape(kind) {
        Shape::Circle(size, stroke) => chart
            .draw_series(
                points
                    .iter()
                    .map(at)
                    .map(|(xy, c)| Circle::new(xy, size, style(c, stroke))),
            )
            .map(|_| ()),
        Shape::Triangle(size, stroke) => chart
            .draw_series(
                points
                    .iter()
                    .map(at)
                    .map(|(xy, c)| TriangleMarker::new(xy, size, style(c, stroke))),
            )
            .map(|_| ()),
        Shape::Cross(size) => chart
            .draw_series(
                points
                    .iter()
                    .map(at)
                    .map(|(xy, c)| Cross::new(xy, size, c.stroke_width(2))),
            )
            .map(|_| ()),
    }
}

/// Draws one kind's marker at a pixel of `area` (the legend).
fn draw_legend_marker<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    kind: RestKind,
    xy: (i32, i32),
) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
    let grey = RGBColor(90, 90, 90);
    match shape(kind) {
        Shape::Circle(size, stroke) => area.draw(&Circle::new(xy, size, style(grey, stroke))),
        Shape::Triangle(size, stroke) => {
            area.draw(&TriangleMarker::new(xy, size, style(grey, stroke)))
        }
        Shape::Cross(size) => area.draw(&Cross::new(xy, size, grey.stroke_width(2))),
    }
}

/// Width of the strip right of each chart that holds the legend and the colour bar, pixels.
const SIDE_STRIP_PX: u32 = 190;

fn draw<DB: DrawingBackend>(root: DrawingArea<DB, Shift>, panels: &[Panel]) -> Result<()>
where
    DB::ErrorType: 'static,
{
    let err = |e| anyhow!("cannot draw the figure: {e}");
    root.fill(&WHITE).map_err(err)?;
    let areas = root.split_evenly((panels.len(), 1));
    for (area, panel) in areas.iter().zip(panels) {
        let (width, _) = area.dim_in_pixel();
        let (plot_area, side) = area.split_horizontally(width - SIDE_STRIP_PX);
        let xs = panel
            .points
            .iter()
            .map(|p| p.0)
            .chain(panel.lines.iter().flatten().map(|p| p.0));
        let ys = panel
            .points
            .iter()
            .map(|p| p.1)
            .chain(panel.lines.iter().flatten().map(|p| p.1));
        let (x0, x1) = bounds(xs);
        let (y0, y1) = bounds(ys);
        let mut chart = frame(
            &plot_area,
            [&panel.title, &panel.x_label, &panel.y_label],
            (x0, x1),
            (y0, y1),
        )
        .map_err(err)?;
        for line in &panel.lines {
            chart
                .draw_series(LineSeries::new(line.iter().copied(), &BLACK))
                .map_err(err)?;
        }
        let kind_of = |i: usize| panel.kinds.get(i).copied().unwrap_or(RestKind::Rest);
        let mut counts = Vec::new();
        for kind in RestKind::ALL {
            let of_kind: Vec<(f64, f64, f64)> = (0..panel.points.len())
                .filter(|&i| kind_of(i) == kind)
                .map(|i| panel.points[i])
                .collect();
            if !of_kind.is_empty() {
                draw_kind(&mut chart, kind, &of_kind).map_err(err)?;
                counts.push((kind, of_kind.len()));
            }
        }
        let hidden = hidden_points(&panel.points, (x0, x1), (y0, y1));
        side_strip(&side, panel, &counts, hidden).map_err(err)?;
    }
    root.present().map_err(err)?;
    Ok(())
}

/// Points drawn on top of another (within a millionth of the axis spans): hidden under it.
fn hidden_points(points: &[(f64, f64, f64)], x: (f64, f64), y: (f64, f64)) -> usize {
    let cell = |v: f64, (lo, hi): (f64, f64)| ((v - lo) / (hi - lo) * 1e6).round() as i64;
    let mut positions: Vec<(i64, i64)> = points
        .iter()
        .map(|p| (cell(p.0, x), cell(p.1, y)))
        .collect();
    positions.sort_unstable();
    positions.dedup();
    points.len() - positions.len()
}

/// Right of the chart: each kind drawn with its count, the points hidden under others, and a
/// vertical colour bar ticked on the quantity's own scale.
fn side_strip<DB: DrawingBackend>(
    side: &DrawingArea<DB, Shift>,
    panel: &Panel,
    counts: &[(RestKind, usize)],
    hidden: usize,
) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
    let text = ("sans-serif", 13).into_font().color(&BLACK);
    let small = ("sans-serif", 12).into_font().color(&RGBColor(70, 70, 70));
    let mut y = 48;
    if !panel.kinds.is_empty() {
        for &(kind, count) in counts {
            draw_legend_marker(side, kind, (14, y))?;
            side.draw(&Text::new(
                format!("{} ({count})", kind.name()),
                (28, y - 7),
                text.clone(),
            ))?;
            y += 20;
        }
    }
    if hidden > 0 {
        let places = panel.points.len() - hidden;
        for line in [
            format!("{} points at {places} places:", panel.points.len()),
            format!("{hidden} lie on top of others"),
        ] {
            side.draw(&Text::new(line, (6, y), small.clone()))?;
            y += 15;
        }
    }
    colour_bar(side, panel, y + 14)
}

/// A vertical colour bar from `top` (pixels) down, blue (-1) to red (+1), ticked with the
/// real values `panel.colour_scale` maps there, under `panel.colour_label`.
fn colour_bar<DB: DrawingBackend>(
    side: &DrawingArea<DB, Shift>,
    panel: &Panel,
    top: i32,
) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
    let label = ("sans-serif", 12).into_font().color(&RGBColor(70, 70, 70));
    let mut y = top;
    for line in wrap(&format!("colour: {}", panel.colour_label), 26) {
        side.draw(&Text::new(line, (6, y), label.clone()))?;
        y += 15;
    }
    let (_, height) = side.dim_in_pixel();
    let (x0, width) = (12, 18);
    let (bar_top, bar_height) = (y + 8, (height as i32 - y - 60).clamp(60, 200));
    let steps = 50;
    for i in 0..steps {
        // Red (+1) at the top.
        let value = 1.0 - 2.0 * (i as f64 + 0.5) / steps as f64;
        let upper = bar_top + i * bar_height / steps;
        let lower = bar_top + (i + 1) * bar_height / steps;
        side.draw(&Rectangle::new(
            [(x0, upper), (x0 + width, lower)],
            colour(value).filled(),
        ))?;
    }
    let (low, high) = panel.colour_scale;
    let ticks = ("sans-serif", 12).into_font().color(&BLACK);
    for t in 0..=4 {
        let fraction = t as f64 / 4.0;
        let value = high + (low - high) * fraction;
        let at = bar_top + (fraction * bar_height as f64).round() as i32;
        side.draw(&PathElement::new(
            [(x0 + width, at), (x0 + width + 4, at)],
            BLACK,
        ))?;
        side.draw(&Text::new(
            tick(&value),
            (x0 + width + 8, at - 6),
            ticks.clone(),
        ))?;
    }
    Ok(())
}

/// `text` broken at spaces into lines of at most `width` characters.
fn wrap(text: &str, width: usize) -> Vec<String> {
    let mut lines: Vec<String> = Vec::new();
    for word in text.split(' ') {
        match lines.last_mut() {
            Some(line) if line.len() + 1 + word.len() <= width => {
                line.push(' ');
                line.push_str(word);
            }
            _ => lines.push(word.to_string()),
        }
    }
    lines
}

/// Writes the panels stacked vertically to `svg` and `png`.
pub fn write_figure(svg: &Path, png: &Path, panels: &[Panel]) -> Result<()> {
    let size = (760 + SIDE_STRIP_PX, 420 * panels.len() as u32);
    write_both(
        svg,
        png,
        size,
        |root| draw(root, panels),
        |root| draw(root, panels),
    )
}

/// Renders a figure in memory with each backend, then writes the files: I/O errors name the
/// file and the cause (plotters' own file backends report them as a debug dump).
fn write_both(
    svg: &Path,
    png: &Path,
    (width, height): (u32, u32),
    draw_svg: impl FnOnce(DrawingArea<SVGBackend, Shift>) -> Result<()>,
    draw_png: impl FnOnce(DrawingArea<BitMapBackend, Shift>) -> Result<()>,
) -> Result<()> {
    ensure_font();
    let mut text = String::new();
    draw_svg(SVGBackend::with_string(&mut text, (width, height)).into_drawing_area())?;
    std::fs::write(svg, text).with_context(|| format!("cannot write {}", svg.display()))?;
    let mut rgb = vec![0u8; width as usize * height as usize * 3];
    draw_png(BitMapBackend::with_buffer(&mut rgb, (width, height)).into_drawing_area())?;
    let mut encoded = Vec::new();
    PngEncoder::new(&mut encoded)
        .write_image(&rgb, width, height, ColorType::Rgb8)
        .context("cannot encode the PNG image")?;
    std::fs::write(png, encoded).with_context(|| format!("cannot write {}", png.display()))
}

/// One panel of a time series figure: named lines over a shared x axis.
pub struct SeriesPanel {
    pub title: String,
    pub x_label: String,
    pub y_label: String,
    /// `(name, points)`, each drawn in its own colour and named in the legend.
    pub series: Vec<(String, Vec<(f64, f64)>)>,
}

/// Distinct line colours (the series cycle through them).
const PALETTE: [RGBColor; 6] = [
    RGBColor(31, 119, 180),
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(255, 127, 14),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
];

fn draw_series<DB: DrawingBackend>(
    root: DrawingArea<DB, Shift>,
    panels: &[SeriesPanel],
) -> Result<()>
where
    DB::ErrorType: 'static,
{
    let err = |e| anyhow!("cannot draw the figure: {e}");
    root.fill(&WHITE).map_err(err)?;
    let areas = root.split_evenly((panels.len(), 1));
    for (area, panel) in areas.iter().zip(panels) {
        let points = || panel.series.iter().flat_map(|(_, p)| p.iter());
        let (x0, x1) = bounds(points().map(|p| p.0));
        let (y0, y1) = bounds(points().map(|p| p.1));
        let mut chart = frame(
            area,
            [&panel.title, &panel.x_label, &panel.y_label],
            (x0, x1),
            (y0, y1),
        )
        .map_err(err)?;
        for (i, (name, line)) in panel.series.iter().enumerate() {
            let colour = PALETTE[i % PALETTE.len()];
            chart
                .draw_series(LineSeries::new(
                    line.iter().copied(),
                    colour.stroke_width(2),
                ))
                .map_err(err)?
                .label(name.as_str())
                .legend(move |(x, y)| {
                    PathElement::new([(x, y), (x + 18, y)], colour.stroke_width(2))
                });
        }
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .label_font(("sans-serif", 12))
            .draw()
            .map_err(err)?;
    }
    root.present().map_err(err)?;
    Ok(())
}

/// Writes the time series panels stacked vertically to `svg` and `png`.
pub fn write_series_figure(svg: &Path, png: &Path, panels: &[SeriesPanel]) -> Result<()> {
    let size = (900, 360 * panels.len() as u32);
    write_both(
        svg,
        png,
        size,
        |root| draw_series(root, panels),
        |root| draw_series(root, panels),
    )
}
