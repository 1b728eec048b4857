//! The figures: what each one shows, and drawing it with plotters onto any
//! backend (SVG text or an RGB buffer encoded as PNG).
//!
//! Colours follow the paper's Figs. 2–9: the setpoint in red, the real value
//! in blue.

use flatloops_experiments::schema::{columns, files};
use std::error::Error;

use plotters::coord::Shift;
use plotters::prelude::*;

use crate::font;
use crate::results::{FlightFiles, FlightSeries, NamedTable};

type DrawResult = Result<(), Box<dyn Error>>;

/// Setpoint colour (red, as in the paper).
pub const SETPOINT: RGBColor = RGBColor(214, 39, 40);
/// Actual-value colour (blue, as in the paper).
pub const ACTUAL: RGBColor = RGBColor(31, 119, 180);
/// Colour of secondary reference lines (the reference rate ẋ*).
const REFERENCE: RGBColor = RGBColor(150, 150, 150);
/// Bar colours for the comparison charts (colour-blind-safe palette).
const PALETTE: [RGBColor; 8] = [
    RGBColor(0, 114, 178),
    RGBColor(230, 159, 0),
    RGBColor(0, 158, 115),
    RGBColor(204, 121, 167),
    RGBColor(86, 180, 233),
    RGBColor(213, 94, 0),
    RGBColor(240, 228, 66),
    RGBColor(80, 80, 80),
];

/// State names with their units, x1..x12, in the paper's order.
pub const STATES: [(&str, &str); 12] = [
    ("x", "m"),
    ("y", "m"),
    ("z", "m"),
    ("φ", "rad"),
    ("θ", "rad"),
    ("ψ", "rad"),
    ("dx/dt", "m/s"),
    ("dy/dt", "m/s"),
    ("dz/dt", "m/s"),
    ("dφ/dt", "rad/s"),
    ("dθ/dt", "rad/s"),
    ("dψ/dt", "rad/s"),
];

/// What a figure shows.
#[derive(Debug, Clone, PartialEq)]
pub enum FigureKind {
    /// x1..x6 against their setpoints x*1..6 (paper Figs. 2a, 4a, 6a, 8a).
    Positions,
    /// x7..x12 against the virtual setpoints x*7..12 (paper Figs. 2b, …).
    Velocities,
    /// The inputs u1..uK (paper Figs. 3a, …).
    Inputs,
    /// The 3-D path against the reference (paper Figs. 3b, …).
    Path3d,
    /// The path seen from above (x, y) against the reference.
    PathXy,
    /// V(t) of the paper and of the certificate, with their bounds, log scale.
    Lyapunov,
    /// One metric column of `compare.csv`, bars grouped by disturbance,
    /// one bar per controller.
    Compare {
        /// The metric column, e.g. `pos_rmse`.
        metric: String,
    },
    /// The region of attraction (`roa.csv`): the fraction of flights
    /// converged against the size of the initial error, one panel per kind
    /// of error, one line per controller.
    Roa,
}

impl FigureKind {
    /// The part of the file name naming the kind, e.g. `states_1_6`.
    pub fn slug(&self) -> String {
        match self {
            FigureKind::Positions => "states_1_6".into(),
            FigureKind::Velocities => "states_7_12".into(),
            FigureKind::Inputs => "inputs".into(),
            FigureKind::Path3d => "path_3d".into(),
            FigureKind::PathXy => "path_xy".into(),
            FigureKind::Lyapunov => "lyapunov".into(),
            FigureKind::Compare { metric } => format!("compare_{}", sanitize(metric)),
            FigureKind::Roa => files::ROA_FIGURE.into(),
        }
    }
}

/// One figure ready to draw: its kind, the data it reads, file stem, title,
/// caption and pixel size.
#[derive(Debug, Clone)]
pub struct Figure<'a> {
    /// What it shows.
    pub kind: FigureKind,
    /// File stem, e.g. `test1_states_1_6` or `compare_pos_rmse`.
    pub stem: String,
    /// The title drawn at the top.
    pub title: String,
    /// One sentence saying what is drawn, for the report.
    pub caption: String,
    /// Width and height in pixels (SVG user units and PNG pixels).
    pub size: (u32, u32),
    source: Source<'a>,
    max_points: usize,
    /// The series holds a chain instance's block states (its summary
    /// states their order), not the quadrotor's.
    block_states: bool,
}

#[derive(Debug, Clone)]
enum Source<'a> {
    Flight(&'a FlightSeries),
    Table(&'a NamedTable),
}

/// Replaces characters that do not belong in a file name by `_`.
pub fn sanitize(s: &str) -> String {
    s.chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || c == '-' || c == '_' {
                c
            } else {
                '_'
            }
        })
        .collect()
}

impl<'a> Figure<'a> {
    /// The figures of one flight that its columns allow (a figure whose
    /// columns are all missing is left out).
    pub fn for_flight(flight: &'a FlightFiles, max_points: usize) -> Vec<Figure<'a>> {
        let s = &flight.series;
        let has = |c: &str| s.col(c).is_some();
        let name = &flight.name;
        let blocks = flight
            .summary
            .as_ref()
            .is_some_and(|j| j.pointer("/conditions/state_order").is_some());
        let mut out = Vec::new();
        let mut push = |kind: FigureKind, title: String, caption: &str, size| {
            out.push(Figure {
                stem: format!("{}_{}", sanitize(name), kind.slug()),
                kind,
                title,
                caption: caption.to_owned(),
                size,
                source: Source::Flight(s),
                max_points,
                block_states: blocks,
            })
        };
        if !has(columns::TIME) {
            return Vec::new();
        }
        if columns::STATE[..6].iter().any(|c| has(c)) {
            push(
                FigureKind::Positions,
                format!("{name}: states x1–x6 and their setpoints"),
                "Position and Euler angles (blue) against their setpoints x*1..6 (red).",
                (1200, 760),
            );
        }
        if columns::STATE[6..].iter().any(|c| has(c)) {
            push(
                FigureKind::Velocities,
                format!("{name}: states x7–x12 and their setpoints"),
                "Velocities and Euler-angle rates (blue) against the virtual setpoints x*7..12 of the outer loop (red); grey: the reference rate.",
                (1200, 760),
            );
        }
        let k = s.input_count();
        if k > 0 {
            let (rows, _) = input_grid(k);
            push(
                FigureKind::Inputs,
                format!("{name}: control inputs"),
                "The inputs held at each sample.",
                (1200, 90 + 320 * rows as u32),
            );
        }
        if !blocks && has(columns::STATE[0]) && has(columns::STATE[1]) {
            if has(columns::STATE[2]) {
                push(
                    FigureKind::Path3d,
                    format!("{name}: 3-D path"),
                    "Path in space (blue) against the reference (red); view from azimuth 35°, elevation 25°.",
                    (900, 760),
                );
            }
            push(
                FigureKind::PathXy,
                format!("{name}: path from above (x, y)"),
                "Horizontal path (blue) against the reference (red), equal scales; the dot marks the start.",
                (760, 760),
            );
        }
        if has(columns::V_PAPER.value) || has(columns::V_CERT.value) {
            push(
                FigureKind::Lyapunov,
                format!("{name}: Lyapunov functions"),
                "V(t) on a log scale: left, the paper's V (eq. 32) and its claimed bound V(0)·exp(−2 k_min t); right, the certificate V_c and its bound V_c(0)·exp(−α t).",
                (1200, 520),
            );
        }
        out
    }

    /// The grouped-bar figures of a comparison table: one per numeric
    /// column other than the grouping columns.
    pub fn for_compare(table: &'a NamedTable) -> Vec<Figure<'a>> {
        let g = Grouping::of(&table.table);
        g.metrics
            .iter()
            .map(|&m| {
                let metric = table.table.header[m].clone();
                let kind = FigureKind::Compare {
                    metric: metric.clone(),
                };
                Figure {
                    stem: kind.slug(),
                    kind,
                    title: format!("{metric} by controller and disturbance"),
                    caption: format!(
                        "{metric} from {}.csv: one group per disturbance (and feedback source, if the table has them), one bar per controller (mean over repeated rows).",
                        table.name
                    ),
                    size: (1100, 560),
                    source: Source::Table(table),
                    max_points: 0,
                    block_states: false,
                }
            })
            .collect()
    }

    /// The figure of a region-of-attraction table (`roa.csv`): fraction
    /// converged against the size of the initial error.
    pub fn for_roa(table: &'a NamedTable) -> Figure<'a> {
        Figure {
            stem: FigureKind::Roa.slug(),
            kind: FigureKind::Roa,
            title: "Region of attraction: fraction of flights converged".into(),
            caption: format!(
                "Fraction converged (column `fraction` of {}.csv) against the size of the initial error, one panel per kind of error, one line per controller (wider lines first, so equal values stay visible).",
                table.name
            ),
            size: (1200, 480),
            source: Source::Table(table),
            max_points: 0,
            block_states: false,
        }
    }

    /// Draws the figure as an SVG document.
    pub fn to_svg(&self) -> Result<String, crate::ReportError> {
        font::ensure_registered();
        let mut out = String::new();
        {
            let root = SVGBackend::with_string(&mut out, self.size).into_drawing_area();
            self.draw(&root).map_err(|e| self.err(e))?;
            root.present().map_err(|e| self.err(e.into()))?;
        }
        Ok(out)
    }

    /// Draws the figure as a PNG image (8-bit RGB), returning the file bytes.
    pub fn to_png(&self) -> Result<Vec<u8>, crate::ReportError> {
        font::ensure_registered();
        let (w, h) = self.size;
        let mut rgb = vec![255u8; w as usize * h as usize * 3];
        {
            let root = BitMapBackend::with_buffer(&mut rgb, self.size).into_drawing_area();
            self.draw(&root).map_err(|e| self.err(e))?;
            root.present().map_err(|e| self.err(e.into()))?;
        }
        let mut bytes = Vec::new();
        let png_err = |e: png::EncodingError| crate::ReportError::Png {
            path: format!("{}.png", self.stem).into(),
            message: e.to_string(),
        };
        {
            let mut enc = png::Encoder::new(&mut bytes, w, h);
            enc.set_color(png::ColorType::Rgb);
            enc.set_depth(png::BitDepth::Eight);
            let mut wr = enc.write_header().map_err(png_err)?;
            wr.write_image_data(&rgb).map_err(png_err)?;
            wr.finish().map_err(png_err)?;
        }
        Ok(bytes)
    }

    fn err(&self, e: Box<dyn Error>) -> crate::ReportError {
        crate::ReportError::Plot {
            figure: self.stem.clone(),
            message: e.to_string(),
        }
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult
    where
        DB::ErrorType: 'static,
    {
        root.fill(&WHITE)?;
        let (title_area, body) = root.split_vertically(44);
        title_area.draw(&Text::new(
            self.title.clone(),
            (16, 12),
            (font::FAMILY, 22).into_font().color(&BLACK),
        ))?;
        match (&self.kind, &self.source) {
            (kind, Source::Flight(s)) => FlightPanels {
                body: &body,
                s,
                max_points: self.max_points,
                block_states: self.block_states,
            }
            .draw(kind),
            (FigureKind::Compare { metric }, Source::Table(t)) => compare_bars(&body, t, metric),
            (FigureKind::Roa, Source::Table(t)) => roa_lines(&body, t),
            _ => Ok(()),
        }
    }
}

/// A flight figure's body and what it is drawn from.
struct FlightPanels<'a, DB: DrawingBackend> {
    body: &'a DrawingArea<DB, Shift>,
    s: &'a FlightSeries,
    max_points: usize,
    block_states: bool,
}

impl<DB: DrawingBackend> FlightPanels<'_, DB>
where
    DB::ErrorType: 'static,
{
    fn draw(&self, kind: &FigureKind) -> DrawResult {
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

struct Line {
    color: RGBColor,
    width: u32,
    points: Vec<(f64, f64)>,
}

impl Line {
    fn new(color: RGBColor, width: u32, points: Vec<(f64, f64)>) -> Self {
        Line {
            color,
            width,
            points,
        }
    }
}

/// Indices 0..n thinned to at most `max` evenly spaced ones (always keeping
/// the last); `max == 0` keeps all.
fn stride(n: usize, max: usize) -> Vec<usize> {
    if max == 0 || n <= max {
        return (0..n).collect();
    }
    let step = n.div_ceil(max);
    let mut idx: Vec<usize> = (0..n).step_by(step).collect();
    if idx.last() != Some(&(n - 1)) {
        idx.push(n - 1);
    }
    idx
}

/// Thins a time series to about `max` points, keeping each bucket's minimum
/// and maximum so peaks survive; non-finite points are dropped.
pub fn decimate(t: &[f64], y: &[f64], max: usize) -> Vec<(f64, f64)> {
    let n = t.len().min(y.len());
    let pts = (0..n).filter(|&i| t[i].is_finite() && y[i].is_finite());
    if max == 0 || n <= max {
        return pts.map(|i| (t[i], y[i])).collect();
    }
    let idx: Vec<usize> = pts.collect();
    let buckets = (max / 2).max(1);
    let size = idx.len().div_ceil(buckets).max(1);
    let mut out = Vec::with_capacity(2 * buckets + 2);
    for chunk in idx.chunks(size) {
        let (mut lo, mut hi) = (chunk[0], chunk[0]);
        for &i in chunk {
            if y[i] < y[lo] {
                lo = i;
            }
            if y[i] > y[hi] {
                hi = i;
            }
        }
        let (a, b) = if lo <= hi { (lo, hi) } else { (hi, lo) };
        out.push((t[a], y[a]));
        if b != a {
            out.push((t[b], y[b]));
        }
    }
    if let Some(&last) = idx.last() {
        if out.last() != Some(&(t[last], y[last])) {
            out.push((t[last], y[last]));
        }
    }
    out
}

/// Drops points closer than `min_px` pixels (Manhattan distance, with
/// `scale` pixels per unit on each axis) to the last point kept, always
/// keeping the first and last. Thick lines rasterise cleanly only when
/// their vertices are a little apart.
fn simplify(points: &[(f64, f64)], scale: (f64, f64), min_px: f64) -> Vec<(f64, f64)> {
    let mut out: Vec<(f64, f64)> = Vec::with_capacity(points.len());
    for (i, &p) in points.iter().enumerate() {
        match out.last() {
            Some(&q)
                if i + 1 < points.len()
                    && ((p.0 - q.0) * scale.0).abs() + ((p.1 - q.1) * scale.1).abs() < min_px => {}
            _ => out.push(p),
        }
    }
    out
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
fn input_grid(k: usize) -> (usize, usize) {
    if k <= 3 {
        (1, k)
    } else if k == 4 {
        (2, 2)
    } else {
        (k.div_ceil(3), 3)
    }
}

/// The finite extent of a time column, if it has one of positive length.
fn time_range(t: &[f64]) -> Option<(f64, f64)> {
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
fn padded(values: impl Iterator<Item = f64>) -> (f64, f64) {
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
fn legend_above<DB: DrawingBackend>(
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

fn configure_mesh<DB: DrawingBackend, X, Y>(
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
fn snap(v: f64, span: f64) -> f64 {
    if v.abs() < 1e-9 * span.abs() {
        0.0
    } else {
        v
    }
}

/// A short tick label: few digits, scientific for very large or small.
fn tick(v: f64) -> String {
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
fn time_panel<DB: DrawingBackend>(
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
fn line_panel<DB: DrawingBackend>(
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
fn palette_legend<DB: DrawingBackend>(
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

/// The region-of-attraction panels: per kind of error (`axis`), the
/// `fraction` column against `size`, one line per controller.
fn roa_lines<DB: DrawingBackend>(body: &DrawingArea<DB, Shift>, t: &NamedTable) -> DrawResult
where
    DB::ErrorType: 'static,
{
    let t = &t.table;
    let [controller, axis, size, unit, _, _, fraction] = columns::ROA;
    let (Some(c), Some(a), Some(s), Some(f)) = (
        t.column(controller),
        t.column(axis),
        t.column(size),
        t.column(fraction),
    ) else {
        return Ok(());
    };
    let unit = t.column(unit);
    let cell = |r: &Vec<String>, i: usize| r.get(i).cloned().unwrap_or_default();
    let mut controllers: Vec<String> = Vec::new();
    let mut axes: Vec<String> = Vec::new();
    for r in &t.rows {
        for (list, v) in [(&mut controllers, cell(r, c)), (&mut axes, cell(r, a))] {
            if !list.contains(&v) {
                list.push(v);
            }
        }
    }
    let area = palette_legend(body, &controllers)?;
    let panels = area.split_evenly((1, axes.len().max(1)));
    let n = controllers.len() as u32;
    for (axis, panel) in axes.iter().zip(&panels) {
        let rows = || t.rows.iter().filter(|r| &cell(r, a) == axis);
        let lines: Vec<Line> = controllers
            .iter()
            .enumerate()
            .map(|(i, name)| {
                let points = rows()
                    .filter(|r| &cell(r, c) == name)
                    .filter_map(|r| Some((cell(r, s).parse().ok()?, cell(r, f).parse().ok()?)))
                    .collect();
                Line::new(PALETTE[i % PALETTE.len()], 2 + (n - 1 - i as u32), points)
            })
            .collect();
        let u = rows().next().and_then(|r| unit.map(|u| cell(r, u)));
        let x_desc = match u {
            Some(u) if !u.is_empty() => format!("{axis} offset [{u}]"),
            _ => format!("{axis} offset"),
        };
        line_panel(
            panel,
            axis,
            &x_desc,
            "fraction converged",
            &lines,
            false,
            None,
            Some((-0.05, 1.05)),
            None,
        )?;
    }
    Ok(())
}

/// How a comparison table is grouped: the controller column, the
/// disturbance column (or columns) and the numeric metric columns.
#[derive(Debug, Clone, Default)]
pub struct Grouping {
    /// The column naming the controller (bars of one colour).
    pub controller: Option<usize>,
    /// Columns that together name the group (usually `disturbance`).
    pub group: Vec<usize>,
    /// Numeric columns, each drawn as one chart.
    pub metrics: Vec<usize>,
}

impl Grouping {
    /// Finds the columns: `controller` and `disturbance` by name (with
    /// `feedback`, if present, as a second group column), otherwise the
    /// first text column is the controller and the other text columns form
    /// the group; every column whose cells all read as numbers (empty cells
    /// allowed, at least one number) is a metric.
    pub fn of(t: &crate::results::Table) -> Self {
        let numeric: Vec<bool> = (0..t.header.len())
            .map(|c| {
                let cells = t
                    .rows
                    .iter()
                    .filter_map(|r| r.get(c))
                    .filter(|s| !s.is_empty());
                let mut any = false;
                for s in cells {
                    if s.parse::<f64>().is_err() {
                        return false;
                    }
                    any = true;
                }
                any
            })
            .collect();
        let controller = t
            .column(columns::CONTROLLER)
            .or_else(|| (0..t.header.len()).find(|&c| !numeric[c]));
        let group = match t.column(columns::DISTURBANCE) {
            Some(d) => core::iter::once(d)
                .chain(t.column(columns::FEEDBACK))
                .collect::<Vec<_>>(),
            None => (0..t.header.len())
                .filter(|&c| !numeric[c] && Some(c) != controller)
                .collect(),
        };
        let metrics = (0..t.header.len())
            .filter(|&c| numeric[c] && Some(c) != controller && !group.contains(&c))
            .filter(|&c| !columns::LABELS.contains(&t.header[c].to_ascii_lowercase().as_str()))
            .collect();
        Grouping {
            controller,
            group,
            metrics,
        }
    }

    /// The mean of metric column `m` per (group, controller), with the group
    /// and controller names in first-seen order.
    pub fn means(
        &self,
        t: &crate::results::Table,
        m: usize,
    ) -> (Vec<String>, Vec<String>, Vec<Vec<Option<f64>>>) {
        let cell = |r: &Vec<String>, c: usize| r.get(c).cloned().unwrap_or_default();
        let gname = |r: &Vec<String>| {
            if self.group.is_empty() {
                "all".to_owned()
            } else {
                self.group
                    .iter()
                    .map(|&c| cell(r, c))
                    .collect::<Vec<_>>()
                    .join(" / ")
            }
        };
        let cname = |r: &Vec<String>| {
            self.controller
                .map_or_else(|| "value".to_owned(), |c| cell(r, c))
        };
        let mut groups: Vec<String> = Vec::new();
        let mut ctrls: Vec<String> = Vec::new();
        for r in &t.rows {
            let (g, c) = (gname(r), cname(r));
            if !groups.contains(&g) {
                groups.push(g);
            }
            if !ctrls.contains(&c) {
                ctrls.push(c);
            }
        }
        let mut sum = vec![vec![(0.0, 0usize); ctrls.len()]; groups.len()];
        for r in &t.rows {
            let Some(v) = r
                .get(m)
                .and_then(|s| s.parse::<f64>().ok())
                .filter(|v| v.is_finite())
            else {
                continue;
            };
            let gi = groups.iter().position(|g| *g == gname(r)).unwrap_or(0);
            let ci = ctrls.iter().position(|c| *c == cname(r)).unwrap_or(0);
            sum[gi][ci].0 += v;
            sum[gi][ci].1 += 1;
        }
        let means = sum
            .into_iter()
            .map(|row| {
                row.into_iter()
                    .map(|(s, n)| (n > 0).then(|| s / n as f64))
                    .collect()
            })
            .collect();
        (groups, ctrls, means)
    }
}

fn compare_bars<DB: DrawingBackend>(
    body: &DrawingArea<DB, Shift>,
    t: &NamedTable,
    metric: &str,
) -> DrawResult
where
    DB::ErrorType: 'static,
{
    let g = Grouping::of(&t.table);
    let Some(m) = t.table.column(metric) else {
        return Ok(());
    };
    let (groups, ctrls, means) = g.means(&t.table, m);
    let area = palette_legend(body, &ctrls)?;
    let vals = means.iter().flatten().flatten().copied();
    let lo = vals.clone().fold(0.0f64, f64::min);
    let hi = vals.fold(0.0f64, f64::max);
    let (lo, hi) = if hi > lo {
        (lo * 1.12, hi * 1.12)
    } else {
        (0.0, 1.0)
    };
    let ng = groups.len().max(1) as f64;
    let mut chart = ChartBuilder::on(&area)
        .margin(16)
        .x_label_area_size(60)
        .y_label_area_size(80)
        .build_cartesian_2d(-0.5..ng - 0.5, lo..hi)?;
    let fmt = |v: &f64| tick(*v);
    chart
        .configure_mesh()
        .disable_x_mesh()
        .x_labels(0)
        .x_label_formatter(&|_| String::new())
        .y_desc(metric)
        .x_desc(if g.group.is_empty() {
            String::new()
        } else {
            g.group
                .iter()
                .map(|&c| t.table.header[c].clone())
                .collect::<Vec<_>>()
                .join(" / ")
        })
        .axis_desc_style((font::FAMILY, 14))
        .label_style((font::FAMILY, 12))
        .y_label_formatter(&fmt)
        .max_light_lines(0)
        .light_line_style(RGBColor(238, 238, 238))
        .bold_line_style(RGBColor(215, 215, 215))
        .draw()?;
    let nc = ctrls.len().max(1) as f64;
    let width = 0.8 / nc;
    let value_font = (font::FAMILY, 11).into_font().color(&BLACK);
    let show_values = groups.len() * ctrls.len() <= 30;
    // backend_coord is in whole-image pixels; `area` draws relative to its corner.
    let base = area.get_base_pixel();
    for (gi, row) in means.iter().enumerate() {
        for (ci, v) in row.iter().enumerate() {
            let Some(v) = *v else { continue };
            let x0 = gi as f64 - 0.4 + ci as f64 * width;
            let color = PALETTE[ci % PALETTE.len()];
            chart.draw_series(std::iter::once(Rectangle::new(
                [(x0 + 0.05 * width, 0.0), (x0 + 0.95 * width, v)],
                color.filled(),
            )))?;
            if show_values {
                let (px, py) = chart.backend_coord(&(x0 + 0.1 * width, v));
                let (px, py) = (px - base.0, py - base.1);
                let py = if v >= 0.0 { py - 14 } else { py + 2 };
                area.draw(&Text::new(tick(v), (px, py), value_font.clone()))?;
            }
        }
    }
    let label_font = (font::FAMILY, 14).into_font().color(&BLACK);
    for (gi, name) in groups.iter().enumerate() {
        let (px, py) = chart.backend_coord(&(gi as f64, lo));
        let (px, py) = (px - base.0, py - base.1);
        let w = area
            .estimate_text_size(name, &label_font)
            .map(|(w, _)| w as i32)
            .unwrap_or(0);
        area.draw(&Text::new(
            name.clone(),
            (px - w / 2, py + 8),
            label_font.clone(),
        ))?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::Grouping;
    use crate::results::Table;

    #[test]
    fn feedback_column_splits_the_groups() {
        let t = Table {
            header: [
                "flight",
                "disturbance",
                "controller",
                "feedback",
                "seed",
                "pos",
            ]
            .map(String::from)
            .to_vec(),
            rows: vec![
                ["c", "noise", "pid", "true", "1", "1.0"]
                    .map(String::from)
                    .to_vec(),
                ["c", "noise", "pid", "true", "2", "3.0"]
                    .map(String::from)
                    .to_vec(),
                ["c", "noise", "pid", "ekf", "1", "5.0"]
                    .map(String::from)
                    .to_vec(),
            ],
        };
        let g = Grouping::of(&t);
        assert_eq!(g.group, [1, 3]);
        assert_eq!(g.metrics, [5]);
        let (groups, ctrls, means) = g.means(&t, 5);
        assert_eq!(groups, ["noise / true", "noise / ekf"]);
        assert_eq!(ctrls, ["pid"]);
        assert_eq!(means, [[Some(2.0)], [Some(5.0)]]);
    }
}
