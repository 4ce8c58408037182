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

fn draw<DB: DrawingBackend>(root: DrawingArea<DB, Shift>, panels: &[Panel]) -> Result<()>
where
    DB::ErrorType: 'static,
{
    let err = |e| anyhow!("cannot draw the figure: {e}");
    root.fill(&WHITE).map_err(err)?;
    let areas = root.split_evenly((panels.len(), 1));
    for (area, panel) in areas.iter().zip(panels) {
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
            area,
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
        for kind in RestKind::ALL {
            let of_kind: Vec<(f64, f64, f64)> = (0..panel.points.len())
                .filter(|&i| kind_of(i) == kind)
                .map(|i| panel.points[i])
                .collect();
            if of_kind.is_empty() {
                continue;
            }
            let grey = RGBColor(90, 90, 90);
            let series = of_kind.iter().map(|&(x, y, c)| {
                let colour = colour(c);
                match kind {
                    RestKind::Rest => Circle::new((x, y), 3, colour.filled()).into_dyn(),
                    RestKind::AtLimit => TriangleMarker::new((x, y), 5, colour.filled()).into_dyn(),
                    RestKind::Neutral => Circle::new((x, y), 4, colour.stroke_width(1)).into_dyn(),
                    RestKind::Marginal => Circle::new((x, y), 6, colour.stroke_width(2)).into_dyn(),
                    RestKind::Unstable => {
                        TriangleMarker::new((x, y), 5, colour.stroke_width(1)).into_dyn()
                    }
                    RestKind::Unconverged => {
                        Cross::new((x, y), 4, colour.stroke_width(2)).into_dyn()
                    }
                }
            });
            let drawn = chart.draw_series(series).map_err(err)?;
            if panel.kinds.is_empty() {
                continue;
            }
            drawn.label(kind.name()).legend(move |(x, y)| match kind {
                RestKind::Rest => Circle::new((x + 6, y), 3, grey.filled()).into_dyn(),
                RestKind::AtLimit => TriangleMarker::new((x + 6, y), 5, grey.filled()).into_dyn(),
                RestKind::Neutral => Circle::new((x + 6, y), 4, grey.stroke_width(1)).into_dyn(),
                RestKind::Marginal => Circle::new((x + 6, y), 6, grey.stroke_width(2)).into_dyn(),
                RestKind::Unstable => {
                    TriangleMarker::new((x + 6, y), 5, grey.stroke_width(1)).into_dyn()
                }
                RestKind::Unconverged => Cross::new((x + 6, y), 4, grey.stroke_width(2)).into_dyn(),
            });
        }
        if panel.kinds.is_empty() {
            colour_bar(area, &panel.colour_label).map_err(err)?;
            continue;
        }
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperRight)
            .background_style(WHITE.mix(0.85))
            .border_style(RGBColor(160, 160, 160))
            .label_font(("sans-serif", 12))
            .draw()
            .map_err(err)?;
        colour_bar(area, &panel.colour_label).map_err(err)?;
    }
    root.present().map_err(err)?;
    Ok(())
}

/// A horizontal colour bar for the points' value, -1 (blue) to +1 (red), with ticks and
/// `label`, at the bottom left of `area`.
fn colour_bar<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    label: &str,
) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
    // Bottom left, under the tick labels (the axis title is centred).
    let (_, area_height) = area.dim_in_pixel();
    let (x0, y0, width, height) = (14, area_height as i32 - 26, 120, 8);
    let steps = 40;
    for i in 0..steps {
        let value = -1.0 + 2.0 * (i as f64 + 0.5) / steps as f64;
        let left = x0 + i * width / steps;
        let right = x0 + (i + 1) * width / steps;
        area.draw(&Rectangle::new(
            [(left, y0), (right, y0 + height)],
            colour(value).filled(),
        ))?;
    }
    let text = ("sans-serif", 11).into_font().color(&RGBColor(90, 90, 90));
    for (value, x) in [("-1", x0), ("0", x0 + width / 2), ("+1", x0 + width)] {
        area.draw(&Text::new(value, (x - 4, y0 + height + 3), text.clone()))?;
    }
    area.draw(&Text::new(
        format!("colour: {label}"),
        (x0 + width + 12, y0 - 2),
        text,
    ))?;
    Ok(())
}

/// Writes the panels stacked vertically to `svg` and `png`.
pub fn write_figure(svg: &Path, png: &Path, panels: &[Panel]) -> Result<()> {
    let size = (760, 420 * panels.len() as u32);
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
