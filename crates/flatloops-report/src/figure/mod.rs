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

mod axes;
mod bars;
mod decimate;
mod flight;
mod roa;

pub use bars::Grouping;
pub use decimate::decimate;
pub use flight::input_name;

use bars::compare_bars;
use flight::{input_grid, FlightPanels};
use roa::roa_lines;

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
