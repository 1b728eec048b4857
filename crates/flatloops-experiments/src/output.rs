//! Writing results: CSV time series, JSON summaries and the paper's tables
//! as Markdown and CSV, named and laid out by [`crate::schema`]. The format
//! is documented in `docs/outputs.md`.

use crate::scenario::{Scenario, Simulation};
use crate::schema::atomic::write_atomic_named;
use crate::schema::files;
use crate::schema::verdict::{Lyapunov, LyapunovReport};
use flatloops::quadrotor::State;
use flatloops_sim::flight::{PaperFlight, Sample};
use flatloops_sim::metrics::MetricsReport;
use flatloops_sim::simulate::{ControlMode, Outcome};
use serde::Serialize;
use std::path::{Path, PathBuf};

/// One flown scenario: its samples and metrics, or the reason it stopped.
#[derive(Debug, Clone)]
pub struct ScenarioRun {
    /// The scenario flown.
    pub scenario: Scenario,
    /// Logged samples (up to the failure, if any).
    pub samples: Vec<Sample>,
    /// Metrics over the samples.
    pub metrics: MetricsReport,
    /// Lyapunov verdicts.
    pub lyapunov: LyapunovReport,
    /// How the flight ended.
    pub outcome: Outcome<State>,
}

/// Flies a validated scenario, keeping every sample.
pub fn fly(scenario: &Scenario) -> Result<ScenarioRun, crate::scenario::ScenarioError> {
    let flight = scenario.flight()?;
    Ok(fly_flight(scenario, &flight))
}

/// Flies a prepared flight of `scenario`.
pub fn fly_flight(scenario: &Scenario, flight: &PaperFlight) -> ScenarioRun {
    let mut samples = Vec::with_capacity(flight.timing.steps / flight.timing.steps_per_sample + 2);
    let (paper_rate, cert_rate) = flight.lyapunov_rates();
    let mut lyapunov = Lyapunov::new(paper_rate, cert_rate);
    let (summary, outcome) = flight.run(|s| {
        lyapunov.add(s);
        samples.push(*s);
    });
    ScenarioRun {
        scenario: scenario.clone(),
        samples,
        metrics: summary.metrics.report(),
        lyapunov: lyapunov.report(),
        outcome,
    }
}

/// The CSV time series of a flight (columns in `docs/outputs.md`).
pub fn time_series_csv(r: &ScenarioRun) -> String {
    crate::series::paper_csv(
        &r.samples,
        r.lyapunov.paper.rate,
        r.lyapunov.certificate.rate,
    )
}

#[derive(Serialize)]
struct Conditions {
    vehicle: flatloops::Vehicle,
    plant_vehicle: flatloops::Vehicle,
    drag_model: flatloops::DragModel,
    k1: [f64; 6],
    k2: [f64; 6],
}

#[derive(Serialize)]
struct Results<'a> {
    metrics: &'a MetricsReport,
    lyapunov: &'a LyapunovReport,
}

/// The JSON summary of a flight.
pub fn summary_json(r: &ScenarioRun) -> String {
    let sc = &r.scenario;
    let vehicle = sc.vehicle().unwrap_or_default();
    FlightSummary {
        head: SummaryHead::of(&sc.name, &sc.description, &r.outcome),
        conditions: FlightConditions::of(
            Conditions {
                vehicle,
                plant_vehicle: sc.mismatch.apply(&vehicle),
                drag_model: sc.vehicle.drag_model,
                k1: sc.gains.k1,
                k2: sc.gains.k2,
            },
            &sc.simulation,
            r.metrics.samples,
            &r.outcome,
        ),
        results: Results {
            metrics: &r.metrics,
            lyapunov: &r.lyapunov,
        },
        scenario: sc,
    }
    .json()
}

/// A flight's JSON summary: the head, the conditions, the results `R`
/// (each of its fields in place: metrics, verdicts) and the scenario `S`
/// as read.
#[derive(Serialize)]
pub struct FlightSummary<'a, C, R, S> {
    /// Name, description, version and status.
    #[serde(flatten)]
    pub head: SummaryHead<'a>,
    /// What was flown, and how.
    pub conditions: FlightConditions<C>,
    /// The results.
    #[serde(flatten)]
    pub results: R,
    /// The scenario as read.
    pub scenario: &'a S,
}

impl<C: Serialize, R: Serialize, S: Serialize> FlightSummary<'_, C, R, S> {
    /// The summary as pretty-printed JSON.
    pub fn json(&self) -> String {
        serde_json::to_string_pretty(self).unwrap_or_else(|e| format!("{{\"error\": \"{e}\"}}"))
    }
}

/// A summary's `conditions`: the system's own fields `C`, then the timing.
#[derive(Serialize)]
pub struct FlightConditions<C> {
    /// The system flown: its parameters and gains.
    #[serde(flatten)]
    pub system: C,
    /// The timing and control mode.
    #[serde(flatten)]
    pub timing: TimingConditions,
}

impl<C> FlightConditions<C> {
    /// The conditions of a flight of `system` timed by `sim` that ended as
    /// `outcome`, its metrics taken over `samples` samples.
    pub fn of<S: core::fmt::Debug>(
        system: C,
        sim: &Simulation,
        samples: usize,
        outcome: &Outcome<S>,
    ) -> Self {
        Self {
            system,
            timing: TimingConditions::of(sim, samples, outcome.is_completed()),
        }
    }
}

/// Writes `DIR/flights/<name>.csv` and `.json`; returns the paths.
pub fn write_flight(dir: &Path, r: &ScenarioRun) -> std::io::Result<[PathBuf; 2]> {
    write_flight_files(dir, &r.scenario.name, &time_series_csv(r), &summary_json(r))
}

/// Writes a flight's time series `csv` and summary `json` as
/// `DIR/flights/<name>.csv` and `.json`, each atomically; returns the paths.
pub fn write_flight_files(
    dir: &Path,
    name: &str,
    csv: &str,
    json: &str,
) -> std::io::Result<[PathBuf; 2]> {
    let csv_path = files::flight_csv(dir, name);
    let json_path = files::flight_json(dir, name);
    write_atomic_named(&csv_path, csv.as_bytes())?;
    write_atomic_named(&json_path, json.as_bytes())?;
    Ok([csv_path, json_path])
}

/// The fields a flight's JSON summary starts with: its name, description,
/// the version that flew it and its `status` (`completed`, or `stopped: `
/// and the stop: time, reason, last finite state).
#[derive(Serialize)]
pub struct SummaryHead<'a> {
    name: &'a str,
    description: &'a str,
    version: &'static str,
    status: String,
}

impl<'a> SummaryHead<'a> {
    /// The head of the summary of flight `name` that ended as `outcome`.
    pub fn of<S: core::fmt::Debug>(
        name: &'a str,
        description: &'a str,
        outcome: &Outcome<S>,
    ) -> Self {
        Self {
            name,
            description,
            version: env!("CARGO_PKG_VERSION"),
            status: match outcome {
                Outcome::Completed => "completed".into(),
                Outcome::Stopped(stop) => format!("stopped: {stop}"),
            },
        }
    }
}

/// The fields a flight summary's `conditions` end with: the timing, how
/// the control reaches the plant (and its rate when held), and the samples
/// the metrics are taken over.
#[derive(Serialize)]
pub struct TimingConditions {
    step: f64,
    control: &'static str,
    control_rate_hz: Option<f64>,
    sample_interval: f64,
    duration: f64,
    rmse_samples: String,
}

impl TimingConditions {
    /// The timing of `sim`, with metrics over `samples` samples of a flight
    /// that `completed` or stopped.
    pub fn of(sim: &Simulation, samples: usize, completed: bool) -> Self {
        let (control, control_rate_hz) = match sim.control {
            ControlMode::Continuous => ("continuous (control evaluated at every RK4 stage)", None),
            ControlMode::Held => (
                "held (zero-order hold at the control rate)",
                sim.control_rate,
            ),
        };
        Self {
            step: sim.step,
            control,
            control_rate_hz,
            sample_interval: sim.sample_interval,
            duration: sim.duration,
            rmse_samples: format!(
                "{} samples at t = k·{} s, k = 0..{}, {}",
                samples,
                sim.sample_interval,
                samples.saturating_sub(1),
                if completed {
                    "both ends included"
                } else {
                    "until the flight stopped"
                }
            ),
        }
    }
}

/// The Lyapunov verdicts of `flights` for the terminal: a heading, then one
/// line per flight (the paper's V against eq. 38, the certificate against
/// its proven rate).
pub fn verdicts_text(flights: &[ScenarioRun]) -> String {
    use crate::schema::verdict::Verdict;
    use std::fmt::Write as _;
    let mut out = String::from(
        "Lyapunov: paper V against eq. (38) | certificate V_c against its proven rate\n",
    );
    let verdict = |held: bool| if held { "held" } else { "FAILED" };
    let bound = |v: &Verdict| match (v.first_violation, v.violation_level) {
        (None, _) => "held".to_string(),
        (Some(t), Some(level)) => format!("FAILED from t = {t:.2} s (V/V0 = {level:.1e})"),
        (Some(t), None) => format!("FAILED from t = {t:.2} s"),
    };
    for f in flights {
        let l = &f.lyapunov;
        let _ = writeln!(
            out,
            "  {:<14} paper V: bound {}, max V/bound {:.3e}, eq.(38) {} | certificate (rate {:.3}/s): bound {}, V̇ ≤ −αV {}",
            f.scenario.name,
            bound(&l.paper),
            l.paper.max_bound_ratio,
            verdict(l.paper.derivative_held),
            l.certificate.rate,
            bound(&l.certificate),
            verdict(l.certificate.derivative_held),
        );
    }
    out
}
