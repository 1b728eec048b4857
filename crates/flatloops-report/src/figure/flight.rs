//! The panels of one flight's figures: states against setpoints, inputs,
//! paths in space and from above, Lyapunov functions.

use flatloops_experiments::schema::columns;

use plotters::coord::Shift;
use plotters::prelude::*;

use super::axes::{
    configure_mesh, legend_above, line_panel, padded, snap, tick, time_panel, time_range, Line,
};
use super::decimate::{decimate, simplify, stride};
use super::{DrawResult, FigureKind, ACTUAL, REFERENCE, SETPOINT, STATES};
use crate::font;
use crate::results::FlightSeries;

/// A flight figure's body and what it is drawn from.
pub(super) struct FlightPanels<'a, DB: DrawingBackend> {
    pub(super) body: &'a DrawingArea<DB, Shift>,
    pub(super) s: &'a FlightSeries,
    pub(super) max_points: usize,
    pub(super) block_states: bool,
}

impl<DB: DrawingBackend> FlightPanels<'_, DB>
where
    DB::ErrorType: 'static,
{
    pub(super) fn draw(&self, kind: &FigureKind) -> DrawResult {
        match kind {
            FigureKind::Positions => self.states(1),
            FigureKind::Velocities => self.states(7),
            FigureKind::Inputs => self.inputs(),
            FigureKind::Path3d => self.path3d(),
            FigureKind::PathXy => self.path_xy(),
            FigureKind::Lyapunov => self.lyapunov(),
            FigureKind::Compare { .. } | FigureKind::Roa => Ok(()),
        }
    }

    fn states(&self, first: usize) -> DrawResult {
        let (body, s) = (self.body, self.s);
        let t = s.col(columns::TIME).unwrap_or(&[]);
        let virt = first == 7;
        let mut legend = vec![("setpoint", SETPOINT), ("actual", ACTUAL)];
        if virt && columns::VIRTUAL.iter().any(|c| s.col(c).is_some()) {
            legend.push(("reference rate ẋ*", REFERENCE));
        }
        let grid = legend_above(body, &legend)?;
        let panels = grid.split_evenly((2, 3));
        for (j, area) in panels.iter().enumerate() {
            let i = first + j;
            // A chain instance's block states (an arm's angles and rates)
            // have no quadrotor names.
            let (sym, unit) = if self.block_states {
                if s.col(columns::STATE[i - 1]).is_none() {
                    continue;
                }
                (format!("x{i}"), "–")
            } else {
                (STATES[i - 1].0.to_owned(), STATES[i - 1].1)
            };
            let mut lines = Vec::new();
            let set_col = if virt {
                s.col(columns::VIRTUAL[i - 7])
                    .or_else(|| s.col(columns::REFERENCE[i - 1]))
            } else {
                s.col(columns::REFERENCE[i - 1])
            };
            if virt && s.col(columns::VIRTUAL[i - 7]).is_some() {
                if let Some(r) = s.col(columns::REFERENCE[i - 1]) {
                    lines.push(Line::new(REFERENCE, 1, decimate(t, r, self.max_points)));
                }
            }
            if let Some(r) = set_col {
                lines.push(Line::new(SETPOINT, 3, decimate(t, r, self.max_points)));
            }
            if let Some(x) = s.col(columns::STATE[i - 1]) {
                lines.push(Line::new(ACTUAL, 2, decimate(t, x, self.max_points)));
            }
            time_panel(
                area,
                &format!("x{i} = {sym}"),
                &format!("{sym} [{unit}]"),
                &lines,
                t,
            )?;
        }
        Ok(())
    }

    fn inputs(&self) -> DrawResult {
        let (body, s) = (self.body, self.s);
        let t = s.col(columns::TIME).unwrap_or(&[]);
        let k = s.input_count();
        let grid = legend_above(body, &[("input", ACTUAL)])?;
        let panels = grid.split_evenly(input_grid(k));
        for (j, area) in panels.iter().enumerate().take(k) {
            let (name, unit) = input_name(k, j);
            let u = s.col(columns::INPUT[j]).unwrap_or(&[]);
            let lines = [Line::new(ACTUAL, 2, decimate(t, u, self.max_points))];
            let y = if unit.is_empty() {
                name.to_owned()
            } else {
                format!("{name} [{unit}]")
            };
            time_panel(area, &format!("u{} = {name}", j + 1), &y, &lines, t)?;
        }
        Ok(())
    }

    fn path3d(&self) -> DrawResult {
        let (body, s) = (self.body, self.s);
        let area = legend_above(body, &PATH_LEGEND)?;
        let paths = Paths::<3>::of(s, self.max_points / 2);
        let [xr, yr, zr] = paths.ranges;
        // plotters' 3-D frame (X, Y, Z) is right-handed with Y vertical:
        // draw (x, y, z) as (X, Y, Z) = (y, z, x), a cyclic permutation, so
        // the picture is not mirrored (a helix keeps its handedness).
        let to3 = |p: &[f64; 3]| (p[1], p[2], p[0]);
        let mut chart = ChartBuilder::on(&area).margin(20).build_cartesian_3d(
            yr.0..yr.1,
            zr.0..zr.1,
            xr.0..xr.1,
        )?;
        chart.with_projection(|mut p| {
            p.yaw = 0.7;
            p.pitch = 0.45;
            p.scale = 0.8;
            p.into_matrix()
        });
        let xfmt = |v: &f64| tick(snap(*v, xr.1 - xr.0));
        let yfmt = |v: &f64| tick(snap(*v, yr.1 - yr.0));
        let zfmt = |v: &f64| tick(snap(*v, zr.1 - zr.0));
        chart
            .configure_axes()
            .label_style((font::FAMILY, 12).into_font())
            .x_formatter(&yfmt)
            .y_formatter(&zfmt)
            .z_formatter(&xfmt)
            .light_grid_style(RGBColor(235, 235, 235))
            .max_light_lines(3)
            .draw()?;
        // Axis names beyond the edges that carry the tick labels.
        let label = (font::FAMILY, 15).into_font().color(&BLACK);
        let (xs, ys, zs) = (xr.1 - xr.0, yr.1 - yr.0, zr.1 - zr.0);
        for (text, at) in [
            ("y [m]", (0.5 * (yr.0 + yr.1), zr.0, xr.1 + 0.22 * xs)),
            ("x [m]", (yr.1 + 0.22 * ys, zr.0, 0.5 * (xr.0 + xr.1))),
            ("z [m]", (yr.0, zr.1 + 0.06 * zs, xr.1)),
        ] {
            chart.draw_series(std::iter::once(Text::new(text, at, label.clone())))?;
        }
        draw_paths(
            &mut chart,
            paths.reference.iter().map(to3).collect(),
            paths.actual.iter().map(to3).collect(),
        )
    }

    fn path_xy(&self) -> DrawResult {
        let (body, s) = (self.body, self.s);
        let area = legend_above(body, &PATH_LEGEND)?;
        let paths = Paths::<2>::of(s, self.max_points);
        let [xr, yr] = paths.ranges;
        let (actual, reference) = (plane(&paths.actual), plane(&paths.reference));
        // Equal scales: widen the narrower range to the wider span.
        let span = (xr.1 - xr.0).max(yr.1 - yr.0);
        let xc = 0.5 * (xr.0 + xr.1);
        let yc = 0.5 * (yr.0 + yr.1);
        let mut chart = ChartBuilder::on(&area)
            .margin(16)
            .x_label_area_size(50)
            .y_label_area_size(70)
            .build_cartesian_2d(
                xc - span / 2.0..xc + span / 2.0,
                yc - span / 2.0..yc + span / 2.0,
            )?;
        configure_mesh(&mut chart, "x [m]", "y [m]", false, (span, span))?;
        let (w, h) = chart.plotting_area().dim_in_pixel();
        let scale = (w as f64 / span, h as f64 / span);
        // `simplify` keeps the first point: the start dot stays where it was.
        draw_paths(
            &mut chart,
            simplify(&reference, scale, 1.5),
            simplify(&actual, scale, 1.5),
        )
    }

    fn lyapunov(&self) -> DrawResult {
        let (body, s) = (self.body, self.s);
        let t = s.col(columns::TIME).unwrap_or(&[]);
        let grid = legend_above(
            body,
            &[
                ("V(t)", ACTUAL),
                ("bound", SETPOINT),
                ("end of the judged transient (V < 1e-4·V(0))", REFERENCE),
            ],
        )?;
        let panels = grid.split_evenly((1, 2));
        for (area, cols) in panels.iter().zip([columns::V_PAPER, columns::V_CERT]) {
            let (v, b, title) = (cols.value, cols.bound, cols.label);
            let mut lines = Vec::new();
            if let Some(b) = s.col(b) {
                lines.push(Line::new(SETPOINT, 3, decimate(t, b, self.max_points)));
            }
            if let Some(v) = s.col(v) {
                lines.push(Line::new(ACTUAL, 2, decimate(t, v, self.max_points)));
            }
            let verdict = crate::verdict::check(s, cols);
            let title = match &verdict {
                Some(vd) => format!("{title}: {}", vd.short()),
                None => title.to_owned(),
            };
            // A grey vertical line marks the end of the judged transient.
            let marker = verdict.and_then(|vd| vd.judged_until);
            line_panel(
                area,
                &title,
                "t [s]",
                "V (log scale)",
                &lines,
                true,
                time_range(t),
                None,
                marker,
            )?;
        }
        Ok(())
    }
}

/// Name and unit of input j (0-based) of a K-input flight.
pub fn input_name(k: usize, j: usize) -> (&'static str, &'static str) {
    const PAPER: [(&str, &str); 6] = [
        ("v1", "m/s²"),
        ("v2", "m/s²"),
        ("v3", "m/s²"),
        ("τφ", "N·m"),
        ("τθ", "N·m"),
        ("τψ", "N·m"),
    ];
    const REAL: [(&str, &str); 4] = [("U1", "N"), ("τx", "N·m"), ("τy", "N·m"), ("τz", "N·m")];
    match k {
        6 => PAPER[j],
        4 => REAL[j],
        _ => (columns::INPUT.get(j).copied().unwrap_or("u"), ""),
    }
}

/// The legend of the path figures.
const PATH_LEGEND: [(&str, RGBColor); 2] = [("reference", SETPOINT), ("actual", ACTUAL)];

/// A flight's path and its reference over the first `N` positions, each
/// thinned to at most `max` evenly spaced points (finite ones only), and
/// the padded range of each coordinate over both.
struct Paths<const N: usize> {
    actual: Vec<[f64; N]>,
    reference: Vec<[f64; N]>,
    ranges: [(f64, f64); N],
}

impl<const N: usize> Paths<N> {
    fn of(s: &FlightSeries, max: usize) -> Self {
        let path = |names: &[&str]| -> Vec<[f64; N]> {
            let cols: Option<Vec<&[f64]>> = names[..N].iter().map(|c| s.col(c)).collect();
            let Some(cols) = cols else {
                return Vec::new();
            };
            let n = cols.iter().map(|c| c.len()).min().unwrap_or(0);
            stride(n, max)
                .into_iter()
                .map(|i| core::array::from_fn(|k| cols[k][i]))
                .filter(|p: &[f64; N]| p.iter().all(|v| v.is_finite()))
                .collect()
        };
        let actual = path(&columns::STATE);
        let reference = path(&columns::REFERENCE);
        let ranges =
            core::array::from_fn(|k| padded(actual.iter().chain(&reference).map(|p| p[k])));
        Paths {
            actual,
            reference,
            ranges,
        }
    }
}

/// Plane points as plotters draws them.
fn plane(path: &[[f64; 2]]) -> Vec<(f64, f64)> {
    path.iter().map(|p| (p[0], p[1])).collect()
}

/// The reference (red, wide) and the actual path (blue) with a dot at the
/// actual path's start, in any coordinates.
fn draw_paths<DB: DrawingBackend, CT: CoordTranslate<From = P>, P: Clone + 'static>(
    chart: &mut ChartContext<'_, DB, CT>,
    reference: Vec<P>,
    actual: Vec<P>,
) -> DrawResult
where
    DB::ErrorType: 'static,
{
    let start = actual.first().cloned();
    chart.draw_series(LineSeries::new(reference, SETPOINT.stroke_width(3)))?;
    chart.draw_series(LineSeries::new(actual, ACTUAL.stroke_width(2)))?;
    if let Some(p) = start {
        chart.draw_series(std::iter::once(Circle::new(p, 5, ACTUAL.filled())))?;
    }
    Ok(())
}

/// The rows and columns of the inputs figure's panels for `k` inputs.
pub(super) fn input_grid(k: usize) -> (usize, usize) {
    if k <= 3 {
        (1, k)
    } else if k == 4 {
        (2, 2)
    } else {
        (k.div_ceil(3), 3)
    }
}
