//! Writing results: atomic files, CSV time series, JSON summaries and the
//! paper's tables as Markdown and CSV. The format is documented in
//! `docs/outputs.md`.

use crate::flight::{ControlMode, FlightError, PaperFlight, Sample};
use crate::metrics::{LyapunovReport, MetricsReport};
use crate::scenario::Scenario;
use serde::Serialize;
use std::fmt::Write as _;
use std::io::Write as _;
use std::path::{Path, PathBuf};

/// Writes `bytes` to `path` atomically: a temporary file beside it, then a rename.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    if let Some(dir) = path.parent() {
        std::fs::create_dir_all(dir)?;
    }
    let name = path.file_name().and_then(|n| n.to_str()).unwrap_or("out");
    let tmp = path.with_file_name(format!(".{name}.{}.tmp", std::process::id()));
    {
        let mut f = std::fs::File::create(&tmp)?;
        f.write_all(bytes)?;
        f.sync_all()?;
    }
    std::fs::rename(&tmp, path)
}

/// One flown scenario: its samples and metrics, or the reason it stopped.
#[derive(Debug, Clone)]
pub struct FlightResult {
    /// The scenario flown.
    pub scenario: Scenario,
    /// Logged samples (up to the failure, if any).
    pub samples: Vec<Sample>,
    /// Metrics over the samples.
    pub metrics: MetricsReport,
    /// Lyapunov verdicts.
    pub lyapunov: LyapunovReport,
    /// Why the flight stopped early, if it did.
    pub error: Option<FlightError>,
}

/// Flies a validated scenario, keeping every sample.
pub fn fly(scenario: &Scenario) -> Result<FlightResult, crate::scenario::ScenarioError> {
    let flight = scenario.flight()?;
    Ok(fly_flight(scenario, &flight))
}

/// Flies a prepared flight of `scenario`.
pub fn fly_flight(scenario: &Scenario, flight: &PaperFlight) -> FlightResult {
    let mut samples = Vec::with_capacity(flight.timing.steps / flight.timing.steps_per_sample + 2);
    let (summary, error) = match flight.run(|s| samples.push(*s)) {
        Ok(summary) => (summary, None),
        Err(stopped) => (stopped.summary, Some(stopped.error)),
    };
    FlightResult {
        scenario: scenario.clone(),
        samples,
        metrics: summary.metrics.report(),
        lyapunov: summary.lyapunov.report(),
        error,
    }
}

/// The CSV time series of a flight (columns in `docs/outputs.md`).
pub fn time_series_csv(r: &FlightResult) -> String {
    let mut out = String::with_capacity(r.samples.len() * 600);
    out.push('t');
    for i in 1..=12 {
        let _ = write!(out, ",x{i}");
    }
    for i in 1..=12 {
        let _ = write!(out, ",x{i}_ref");
    }
    for i in 7..=12 {
        let _ = write!(out, ",x{i}_virt");
    }
    for i in 1..=6 {
        let _ = write!(out, ",u{i}");
    }
    out.push_str(",v_paper,v_paper_dot,v_paper_bound,v_cert,v_cert_dot,v_cert_bound\n");
    let (v0p, v0c) = r
        .samples
        .first()
        .map_or((0.0, 0.0), |s| (s.v_paper, s.v_cert));
    let (rp, rc) = (r.lyapunov.paper.rate, r.lyapunov.certificate.rate);
    for s in &r.samples {
        let _ = write!(out, "{}", s.t);
        for v in
            s.x.iter()
                .chain(s.x_ref.iter())
                .chain(s.x_virt.iter())
                .chain(s.u.iter())
        {
            let _ = write!(out, ",{v:e}");
        }
        let _ = writeln!(
            out,
            ",{:e},{:e},{:e},{:e},{:e},{:e}",
            s.v_paper,
            s.v_paper_dot,
            v0p * (-rp * s.t).exp(),
            s.v_cert,
            s.v_cert_dot,
            v0c * (-rc * s.t).exp()
        );
    }
    out
}

#[derive(Serialize)]
struct Conditions<'a> {
    vehicle: flatloops::Vehicle,
    plant_vehicle: flatloops::Vehicle,
    drag_model: flatloops::DragModel,
    k1: [f64; 6],
    k2: [f64; 6],
    step: f64,
    control: &'a str,
    control_rate_hz: Option<f64>,
    sample_interval: f64,
    duration: f64,
    rmse_samples: String,
}

#[derive(Serialize)]
struct Summary<'a> {
    name: &'a str,
    description: &'a str,
    version: &'a str,
    status: String,
    conditions: Conditions<'a>,
    metrics: &'a MetricsReport,
    lyapunov: &'a LyapunovReport,
    scenario: &'a Scenario,
}

/// The JSON summary of a flight.
pub fn summary_json(r: &FlightResult) -> String {
    let sc = &r.scenario;
    let vehicle = sc.vehicle().unwrap_or_default();
    let sim = &sc.simulation;
    let (control, rate) = match sim.control {
        crate::scenario::ControlKind::Continuous => {
            ("continuous (control evaluated at every RK4 stage)", None)
        }
        crate::scenario::ControlKind::Held => (
            "held (zero-order hold at the control rate)",
            sim.control_rate,
        ),
    };
    let summary = Summary {
        name: &sc.name,
        description: &sc.description,
        version: env!("CARGO_PKG_VERSION"),
        status: match &r.error {
            None => "completed".into(),
            Some(e) => format!("stopped: {e}"),
        },
        conditions: Conditions {
            vehicle,
            plant_vehicle: sc.mismatch.apply(&vehicle),
            drag_model: sc.vehicle.drag_model,
            k1: sc.gains.k1,
            k2: sc.gains.k2,
            step: sim.step,
            control,
            control_rate_hz: rate,
            sample_interval: sim.sample_interval,
            duration: sim.duration,
            rmse_samples: format!(
                "{} samples at t = k·{} s, k = 0..{}, {}",
                r.metrics.samples,
                sim.sample_interval,
                r.metrics.samples.saturating_sub(1),
                if r.error.is_some() {
                    "until the flight stopped"
                } else {
                    "both ends included"
                }
            ),
        },
        metrics: &r.metrics,
        lyapunov: &r.lyapunov,
        scenario: sc,
    };
    serde_json::to_string_pretty(&summary).unwrap_or_else(|e| format!("{{\"error\": \"{e}\"}}"))
}

/// Writes `DIR/flights/<name>.csv` and `.json`; returns the paths.
pub fn write_flight(dir: &Path, r: &FlightResult) -> std::io::Result<[PathBuf; 2]> {
    let csv = dir.join("flights").join(format!("{}.csv", r.scenario.name));
    let json = dir
        .join("flights")
        .join(format!("{}.json", r.scenario.name));
    write_atomic(&csv, time_series_csv(r).as_bytes())?;
    write_atomic(&json, summary_json(r).as_bytes())?;
    Ok([csv, json])
}

/// A table in the paper's layout: RMSE × 10⁻³ of x1…x12 per row.
#[derive(Debug, Clone, PartialEq)]
pub struct RmseTable {
    /// Title line.
    pub title: String,
    /// Header of the row-label column (e.g. "test" or "ΔKy %").
    pub label: String,
    /// Rows: label and RMSE of x1…x12 (in SI units, not scaled).
    pub rows: Vec<(String, [f64; 12])>,
    /// Notes printed under the table.
    pub notes: Vec<String>,
}

impl RmseTable {
    /// Markdown, values × 10³ with four decimals as in the paper.
    pub fn markdown(&self) -> String {
        let mut s = format!("**{}**\n\n| {} |", self.title, self.label);
        for i in 1..=12 {
            let _ = write!(s, " RMSE x{i} |");
        }
        s.push_str("\n|---|");
        s.push_str(&"---:|".repeat(12));
        s.push('\n');
        for (label, v) in &self.rows {
            let _ = write!(s, "| {label} |");
            for x in v {
                let _ = write!(s, " {} |", fmt_scaled(*x));
            }
            s.push('\n');
        }
        for n in &self.notes {
            let _ = write!(s, "\n{n}\n");
        }
        s
    }

    /// CSV with full precision, values × 10³.
    pub fn csv(&self) -> String {
        let mut s = self.label.clone();
        for i in 1..=12 {
            let _ = write!(s, ",rmse_x{i}_e-3");
        }
        s.push('\n');
        for (label, v) in &self.rows {
            s.push_str(label);
            for x in v {
                let _ = write!(s, ",{:e}", x * 1e3);
            }
            s.push('\n');
        }
        s
    }

    /// A fixed-width rendering for the terminal.
    pub fn text(&self) -> String {
        let mut s = format!("{}\n{:>8}", self.title, self.label);
        for i in 1..=12 {
            let _ = write!(s, " {:>9}", format!("x{i}"));
        }
        s.push('\n');
        for (label, v) in &self.rows {
            let _ = write!(s, "{label:>8}");
            for x in v {
                let _ = write!(s, " {:>9}", fmt_scaled(*x));
            }
            s.push('\n');
        }
        s
    }
}

/// RMSE × 10³ with four decimals, or scientific notation when that would read 0.0000.
fn fmt_scaled(x: f64) -> String {
    let v = x * 1e3;
    if v != 0.0 && v.abs() < 5e-5 {
        format!("{v:.1e}")
    } else {
        format!("{v:.4}")
    }
}

/// A short description of the control mode for humans.
pub fn describe_control(m: &ControlMode, step: f64) -> String {
    match m {
        ControlMode::Continuous => "continuous-time (evaluated at every RK4 stage)".into(),
        ControlMode::Held { steps_per_update } => {
            format!("held at {:.0} Hz", 1.0 / (*steps_per_update as f64 * step))
        }
    }
}
