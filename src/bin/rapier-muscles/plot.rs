//! Scatter plots in SVG and PNG (plotters, with a bundled DejaVu Sans font).

use anyhow::{anyhow, Result};
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::{register_font, FontStyle};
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
    let err = |e| anyhow!("plotting failed: {e:?}");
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
        let mut chart = ChartBuilder::on(area)
            .caption(&panel.title, ("sans-serif", 18))
            .margin(12)
            .x_label_area_size(42)
            .y_label_area_size(70)
            .build_cartesian_2d(x0..x1, y0..y1)
            .map_err(err)?;
        chart
            .configure_mesh()
            .x_desc(panel.x_label.as_str())
            .y_desc(panel.y_label.as_str())
            .label_style(("sans-serif", 13))
            .draw()
            .map_err(err)?;
        for line in &panel.lines {
            chart
                .draw_series(LineSeries::new(line.iter().copied(), &BLACK))
                .map_err(err)?;
        }
        chart
            .draw_series(
                panel
                    .points
                    .iter()
                    .map(|&(x, y, c)| Circle::new((x, y), 3, colour(c).filled())),
            )
            .map_err(err)?;
        area.draw(&Text::new(
            format!("colour: {} (blue -1 ... red +1)", panel.colour_label),
            (80, 30),
            ("sans-serif", 12).into_font().color(&RGBColor(90, 90, 90)),
        ))
        .map_err(err)?;
    }
    root.present().map_err(err)?;
    Ok(())
}

/// Writes the panels stacked vertically to `svg` and `png`.
pub fn write_figure(svg: &Path, png: &Path, panels: &[Panel]) -> Result<()> {
    ensure_font();
    let height = 420 * panels.len() as u32;
    draw(
        SVGBackend::new(svg, (760, height)).into_drawing_area(),
        panels,
    )?;
    draw(
        BitMapBackend::new(png, (760, height)).into_drawing_area(),
        panels,
    )?;
    Ok(())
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
    let err = |e| anyhow!("plotting failed: {e:?}");
    root.fill(&WHITE).map_err(err)?;
    let areas = root.split_evenly((panels.len(), 1));
    for (area, panel) in areas.iter().zip(panels) {
        let points = || panel.series.iter().flat_map(|(_, p)| p.iter());
        let (x0, x1) = bounds(points().map(|p| p.0));
        let (y0, y1) = bounds(points().map(|p| p.1));
        let mut chart = ChartBuilder::on(area)
            .caption(&panel.title, ("sans-serif", 18))
            .margin(12)
            .x_label_area_size(42)
            .y_label_area_size(70)
            .build_cartesian_2d(x0..x1, y0..y1)
            .map_err(err)?;
        chart
            .configure_mesh()
            .x_desc(panel.x_label.as_str())
            .y_desc(panel.y_label.as_str())
            .label_style(("sans-serif", 13))
            .draw()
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
    ensure_font();
    let height = 360 * panels.len() as u32;
    draw_series(
        SVGBackend::new(svg, (900, height)).into_drawing_area(),
        panels,
    )?;
    draw_series(
        BitMapBackend::new(png, (900, height)).into_drawing_area(),
        panels,
    )?;
    Ok(())
}
