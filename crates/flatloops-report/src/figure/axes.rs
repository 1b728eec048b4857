//! One panel's axes and lines: ranges, tick labels, legends and the line
//! panels the flight and region-of-attraction figures are made of.

use std::error::Error;

use plotters::coord::Shift;
use plotters::prelude::*;

use super::decimate::simplify;
use super::{DrawResult, PALETTE, REFERENCE};
use crate::font;

pub(super) struct Line {
    pub(super) color: RGBColor,
    pub(super) width: u32,
    pub(super) points: Vec<(f64, f64)>,
}

impl Line {
    pub(super) fn new(color: RGBColor, width: u32, points: Vec<(f64, f64)>) -> Self {
        Line {
            color,
            width,
            points,
        }
    }
}

/// The finite extent of a time column, if it has one of positive length.
pub(super) fn time_range(t: &[f64]) -> Option<(f64, f64)> {
    let (lo, hi) = extent(t.iter().copied().filter(|v| v.is_finite()));
    (hi > lo).then_some((lo, hi))
}

/// The least and the greatest of `values`; (∞, −∞) when there are none.
fn extent(values: impl Iterator<Item = f64>) -> (f64, f64) {
    values.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
        (a.min(v), b.max(v))
    })
}

/// A range covering the values with 5 % margin; never empty.
pub(super) fn padded(values: impl Iterator<Item = f64>) -> (f64, f64) {
    let (lo, hi) = extent(values.filter(|v| v.is_finite()));
    if !lo.is_finite() {
        return (-1.0, 1.0);
    }
    let span = hi - lo;
    if span <= 1e-12 * (1.0 + lo.abs().max(hi.abs())) {
        let d = if lo.abs() > 1e-9 { 0.1 * lo.abs() } else { 1.0 };
        return (lo - d, hi + d);
    }
    (lo - 0.05 * span, hi + 0.05 * span)
}

/// Draws a legend of `items` in a strip across the top of `body`; returns
/// the area below it.
pub(super) fn legend_above<DB: DrawingBackend>(
    body: &DrawingArea<DB, Shift>,
    items: &[(&str, RGBColor)],
) -> Result<DrawingArea<DB, Shift>, Box<dyn Error>>
where
    DB::ErrorType: 'static,
{
    let (area, below) = body.split_vertically(30);
    let style = (font::FAMILY, 15).into_font().color(&BLACK);
    let mut x = 24;
    for (label, color) in items {
        area.draw(&PathElement::new(
            vec![(x, 14), (x + 30, 14)],
            color.stroke_width(3),
        ))?;
        area.draw(&Text::new(label.to_string(), (x + 38, 6), style.clone()))?;
        let w = area
            .estimate_text_size(label, &style)
            .map(|(w, _)| w as i32)
            .unwrap_or(8 * label.len() as i32);
        x += 38 + w + 28;
    }
    Ok(below)
}

pub(super) fn configure_mesh<DB: DrawingBackend, X, Y>(
    chart: &mut ChartContext<'_, DB, Cartesian2d<X, Y>>,
    x_desc: &str,
    y_desc: &str,
    log_y: bool,
    spans: (f64, f64),
) -> DrawResult
where
    DB::ErrorType: 'static,
    X: plotters::coord::ranged1d::Ranged<ValueType = f64>
        + plotters::coord::ranged1d::ValueFormatter<f64>,
    Y: plotters::coord::ranged1d::Ranged<ValueType = f64>
        + plotters::coord::ranged1d::ValueFormatter<f64>,
{
    let xfmt = |v: &f64| tick(snap(*v, spans.0));
    let yfmt = |v: &f64| tick(snap(*v, spans.1));
    let log_fmt = |v: &f64| format!("{:.0e}", 10f64.powf(*v));
    let mut mesh = chart.configure_mesh();
    mesh.x_desc(x_desc)
        .y_desc(y_desc)
        .axis_desc_style((font::FAMILY, 14))
        .label_style((font::FAMILY, 12))
        .light_line_style(RGBColor(242, 242, 242))
        .bold_line_style(RGBColor(215, 215, 215))
        .max_light_lines(4)
        .x_labels(6)
        .y_labels(6)
        .x_label_formatter(&xfmt);
    if log_y {
        mesh.y_label_formatter(&log_fmt);
    } else {
        mesh.y_label_formatter(&yfmt);
    }
    mesh.draw()?;
    Ok(())
}

/// Rounds tick values that are zero up to floating-point noise (relative to
/// the axis span) to exactly zero.
pub(super) fn snap(v: f64, span: f64) -> f64 {
    if v.abs() < 1e-9 * span.abs() {
        0.0
    } else {
        v
    }
}

/// A short tick label: few digits, scientific for very large or small.
pub(super) fn tick(v: f64) -> String {
    let a = v.abs();
    if a == 0.0 || (1e-3..1e5).contains(&a) {
        let s = format!("{v:.4}");
        let s = s.trim_end_matches('0').trim_end_matches('.');
        if s == "-0" {
            "0".into()
        } else {
            s.to_owned()
        }
    } else {
        format!("{v:.1e}")
    }
}

/// A linear panel over the time samples `t`.
pub(super) fn time_panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    title: &str,
    y_desc: &str,
    lines: &[Line],
    t: &[f64],
) -> DrawResult
where
    DB::ErrorType: 'static,
{
    line_panel(
        area,
        title,
        "t [s]",
        y_desc,
        lines,
        false,
        time_range(t),
        None,
        None,
    )
}

/// One panel: title, axes with descriptions, lines. With `log_y` the values
/// are drawn as log10 and the ticks labelled as powers of ten.
pub(super) fn line_panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    title: &str,
    x_desc: &str,
    y_desc: &str,
    lines: &[Line],
    log_y: bool,
    x_range: Option<(f64, f64)>,
    y_range: Option<(f64, f64)>,
    vline: Option<f64>,
) -> DrawResult
where
    DB::ErrorType: 'static,
{
    let transformed: Vec<Vec<(f64, f64)>> = if log_y {
        let peak = lines
            .iter()
            .flat_map(|l| l.points.iter().map(|p| p.1))
            .fold(0.0f64, f64::max);
        let least = lines
            .iter()
            .flat_map(|l| l.points.iter().map(|p| p.1))
            .filter(|&v| v > 0.0)
            .fold(f64::INFINITY, f64::min);
        // Fifteen decades below the peak at most; values under the floor
        // (zero, round-off) end the curve rather than drawing a false plateau.
        let floor = if peak > 0.0 {
            least.max(peak * 1e-15)
        } else {
            1e-15
        };
        lines
            .iter()
            .map(|l| {
                l.points
                    .iter()
                    .filter(|p| p.1 >= floor)
                    .map(|&(t, v)| (t, v.log10()))
                    .collect()
            })
            .collect()
    } else {
        lines.iter().map(|l| l.points.clone()).collect()
    };
    let pts = || transformed.iter().flatten();
    let xr = if let Some(r) = x_range.filter(|r| r.1 > r.0) {
        r
    } else {
        let (lo, hi) = extent(pts().map(|p| p.0));
        if lo.is_finite() && hi > lo {
            (lo, hi)
        } else {
            padded(pts().map(|p| p.0))
        }
    };
    let yr = if let Some(r) = y_range.filter(|r| !log_y && r.1 > r.0) {
        r
    } else if log_y {
        let (lo, hi) = extent(pts().map(|p| p.1));
        if lo.is_finite() {
            (lo.floor(), hi.ceil().max(lo.floor() + 1.0))
        } else {
            (-1.0, 1.0)
        }
    } else {
        padded(pts().map(|p| p.1))
    };
    let mut chart = ChartBuilder::on(area)
        .caption(title, (font::FAMILY, 16))
        .margin(10)
        .x_label_area_size(42)
        .y_label_area_size(72)
        .build_cartesian_2d(xr.0..xr.1, yr.0..yr.1)?;
    configure_mesh(
        &mut chart,
        x_desc,
        y_desc,
        log_y,
        (xr.1 - xr.0, yr.1 - yr.0),
    )?;
    if let Some(x) = vline.filter(|x| (xr.0..=xr.1).contains(x)) {
        chart.draw_series(std::iter::once(PathElement::new(
            vec![(x, yr.0), (x, yr.1)],
            REFERENCE.stroke_width(1),
        )))?;
    }
    let (w, h) = chart.plotting_area().dim_in_pixel();
    let scale = (w as f64 / (xr.1 - xr.0), h as f64 / (yr.1 - yr.0));
    for (l, p) in lines.iter().zip(&transformed) {
        chart.draw_series(LineSeries::new(
            simplify(p, scale, 1.5),
            l.color.stroke_width(l.width),
        ))?;
    }
    Ok(())
}

/// Draws a legend of `names` in the palette's colours (in order) across
/// the top of `body`; returns the area below it.
pub(super) fn palette_legend<DB: DrawingBackend>(
    body: &DrawingArea<DB, Shift>,
    names: &[String],
) -> Result<DrawingArea<DB, Shift>, Box<dyn Error>>
where
    DB::ErrorType: 'static,
{
    let legend: Vec<(&str, RGBColor)> = names
        .iter()
        .enumerate()
        .map(|(i, c)| (c.as_str(), PALETTE[i % PALETTE.len()]))
        .collect();
    legend_above(body, &legend)
}
