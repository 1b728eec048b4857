//! # flatloops-report
//!
//! Figures (SVG and PNG) and a self-contained HTML report, drawn from a
//! flatloops results folder as described in `docs/outputs.md`:
//!
//! ```text
//! DIR/flights/<name>.csv   t, x1..x12, x1_ref..x12_ref, x7_virt..x12_virt, u1..uK,
//!                          v_paper, v_paper_dot, v_paper_bound, v_cert, v_cert_dot, v_cert_bound
//! DIR/flights/<name>.json  the run's summary (any shape; scalars are shown as conditions)
//! DIR/table2.md|csv, DIR/table3.md|csv, DIR/compare.csv|md
//! ```
//!
//! The file and column names are those of the output schema,
//! `flatloops_experiments::schema`, so the writers and this reader cannot
//! disagree. Unknown columns and
//! JSON fields are ignored, missing optional files are skipped, and every
//! file written is written atomically (temporary file, then rename).
//!
//! Per flight it draws, like the paper's Figs. 2–9 (setpoint red, actual
//! blue): x1–x6 and x7–x12 against their setpoints (one panel per state,
//! units on the axes), the inputs, the 3-D path and the path from above
//! against the reference, and V(t) on a log scale with the paper's bound and
//! the certificate's bound. From `compare.csv` it draws one grouped-bar chart
//! per numeric column (groups: disturbance; bars: controller).
//!
//! Text in PNG files is drawn with an embedded copy of DejaVu Sans, so no
//! system font is needed.
//!
//! ```
//! use std::fs;
//! # fn main() -> Result<(), Box<dyn std::error::Error>> {
//! let dir = std::env::temp_dir().join(format!("flatloops-report-doc-{}", std::process::id()));
//! fs::create_dir_all(dir.join("flights"))?;
//! let mut csv = String::from("t,x1,x1_ref,v_paper,v_paper_bound\n");
//! for i in 0..50 {
//!     let t = i as f64 * 0.1;
//!     let e = (-t).exp();
//!     csv += &format!("{t},{},{},{},{}\n", t.sin() + 0.1 * e, t.sin(), e * e, 1.2 * e * e);
//! }
//! fs::write(dir.join("flights/demo.csv"), csv)?;
//!
//! let files = flatloops_report::write_figures(&dir)?;
//! assert!(files.iter().any(|f| f.ends_with("figures/demo_lyapunov.svg")));
//! let report = flatloops_report::write_report(&dir, &flatloops_report::ReportOptions::default())?;
//! assert!(fs::read_to_string(report)?.contains("<svg"));
//! # fs::remove_dir_all(&dir)?;
//! # Ok(())
//! # }
//! ```

mod error;
pub mod figure;
pub mod font;
pub mod html;
pub mod results;
pub mod verdict;

use flatloops_experiments::schema::files;
use std::path::{Path, PathBuf};

pub use error::ReportError;
pub use figure::{Figure, FigureKind};
pub use html::ReportOptions;
pub use results::Results;

/// Which figure files to write and how finely to sample the curves.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct FigureOptions {
    /// Write `.svg` files.
    pub svg: bool,
    /// Write `.png` files.
    pub png: bool,
    /// At most about this many points per curve (minimum and maximum of
    /// each bucket are kept, so peaks survive); 0 keeps every sample.
    pub max_points: usize,
}

impl Default for FigureOptions {
    fn default() -> Self {
        FigureOptions {
            svg: true,
            png: true,
            max_points: 800,
        }
    }
}

/// Draws every figure of the results folder `dir` into `dir/figures/`, as
/// `<flight>_<kind>.svg` and `.png` (kinds: `states_1_6`, `states_7_12`,
/// `inputs`, `path_3d`, `path_xy`, `lyapunov`) and `compare_<metric>.svg`
/// and `.png`. Returns the files written, in order.
pub fn write_figures(dir: &Path) -> Result<Vec<PathBuf>, ReportError> {
    write_figures_with(dir, &FigureOptions::default(), |_, _, _| {})
}

/// [`write_figures`] with options and a progress callback, called after each
/// figure with (figures done, figures in total, the file just written).
pub fn write_figures_with(
    dir: &Path,
    opts: &FigureOptions,
    mut progress: impl FnMut(usize, usize, &Path),
) -> Result<Vec<PathBuf>, ReportError> {
    let res = Results::load(dir)?;
    let figures = all_figures(&res, opts.max_points);
    let out_dir = dir.join(files::FIGURES_DIR);
    let mut written = Vec::new();
    for (i, fig) in figures.iter().enumerate() {
        if opts.svg {
            let p = out_dir.join(format!("{}.svg", fig.stem));
            write_atomic(&p, fig.to_svg()?.as_bytes())?;
            written.push(p);
        }
        if opts.png {
            let p = out_dir.join(format!("{}.png", fig.stem));
            write_atomic(&p, &fig.to_png()?)?;
            written.push(p);
        }
        if let Some(p) = written.last() {
            progress(i + 1, figures.len(), p);
        }
    }
    Ok(written)
}

/// Builds `dir/report.html` from the results folder `dir` (see
/// [`html`] for its contents) and returns its path. Figures are drawn again
/// and inlined as SVG, so this does not need [`write_figures`] to have run;
/// when it has, the report links the PNG and SVG files too.
pub fn write_report(dir: &Path, opts: &ReportOptions) -> Result<PathBuf, ReportError> {
    let res = Results::load(dir)?;
    let page = html::render(&res, opts)?;
    let path = dir.join(files::REPORT_HTML);
    write_atomic(&path, page.as_bytes())?;
    Ok(path)
}

/// The schema's atomic writer, its error naming the file.
fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), ReportError> {
    flatloops_experiments::schema::write_atomic(path, bytes).map_err(|e| ReportError::io(path, e))
}

/// Every figure of a results folder: per flight in name order, then the
/// comparison charts, then the region of attraction.
pub fn all_figures(res: &Results, max_points: usize) -> Vec<Figure<'_>> {
    let mut v: Vec<Figure<'_>> = res
        .flights
        .iter()
        .flat_map(|f| Figure::for_flight(f, max_points))
        .collect();
    if let Some(c) = &res.compare {
        v.extend(Figure::for_compare(c));
    }
    v.extend(res.roa().map(Figure::for_roa));
    v
}
