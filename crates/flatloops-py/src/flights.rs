//! `run`, `compare` and `sweep`: what the command line flies, from Python.
//! Each takes the TOML text of a scenario or spec (the Python package reads
//! files and turns dicts into TOML first), flies with the GIL released, and
//! returns the results as numpy arrays and Python objects.

use crate::errors::{from_compare, from_scenario, from_sweep, parse_error};
use flatloops_experiments::compare::{run_compare_writing, write_report, CompareSpec};
use flatloops_experiments::output::{fly, summary_json, write_flight, ScenarioRun};
use flatloops_experiments::scenario::Scenario;
use flatloops_experiments::sweep::{sweep_folder, FolderOptions, Shard, SweepSpec};
use numpy::ndarray::Array2;
use numpy::{PyArray1, PyArray2};
use pyo3::exceptions::PyOSError;
use pyo3::prelude::*;
use std::path::PathBuf;

/// `json.loads(text)`.
pub fn json_loads<'py>(py: Python<'py>, text: &str) -> PyResult<Bound<'py, PyAny>> {
    py.import("json")?.call_method1("loads", (text,))
}

/// The TOML text of a JSON document (a dict given from Python, as
/// `json.dumps` writes it): a table of the same shape.
#[pyfunction]
pub fn toml_from_json(json: &str) -> PyResult<String> {
    let value: serde_json::Value =
        serde_json::from_str(json).map_err(|e| parse_error(format!("<dict>: {e}")))?;
    if !value.is_object() {
        return Err(parse_error("<dict>: a scenario or spec is a dict".into()));
    }
    toml::to_string(&value).map_err(|e| {
        parse_error(format!(
            "<dict>: cannot be written as TOML ({e}; None is not allowed)"
        ))
    })
}

/// One flown scenario of the paper form.
#[pyclass(frozen, module = "flatloops._flatloops")]
pub struct FlightResult {
    /// The scenario's name.
    #[pyo3(get)]
    name: String,
    /// "completed", or "stopped: <why>".
    #[pyo3(get)]
    status: String,
    /// Sample times (N,) [s].
    #[pyo3(get)]
    time: Py<PyArray1<f64>>,
    /// The state (N, 12), the paper's order [x, y, z, φ, θ, ψ, ẋ, ẏ, ż, φ̇, θ̇, ψ̇].
    #[pyo3(get)]
    state: Py<PyArray2<f64>>,
    /// The reference (N, 12), same order.
    #[pyo3(get)]
    setpoint: Py<PyArray2<f64>>,
    /// The virtual setpoints x*₇..x*₁₂ at each sample (N, 6).
    #[pyo3(get, name = "virtual")]
    virtual_setpoint: Py<PyArray2<f64>>,
    /// The inputs applied (N, 6): [v1, v2, v3, τφ, τθ, τψ].
    #[pyo3(get)]
    inputs: Py<PyArray2<f64>>,
    /// The paper's V (N,).
    #[pyo3(get, name = "V")]
    v: Py<PyArray1<f64>>,
    /// The certificate V_c (N,).
    #[pyo3(get, name = "V_certificate")]
    v_cert: Py<PyArray1<f64>>,
    /// The JSON summary, as the command line writes it, as a dict.
    #[pyo3(get)]
    summary: Py<PyAny>,
    run: ScenarioRun,
}

#[pymethods]
impl FlightResult {
    /// Writes flights/<name>.csv and flights/<name>.json into `out`, as
    /// `flatloops run` does; returns the two paths.
    fn write(&self, py: Python<'_>, out: PathBuf) -> PyResult<(PathBuf, PathBuf)> {
        let [csv, json] = py
            .detach(|| write_flight(&out, &self.run))
            .map_err(|e| PyOSError::new_err(format!("{}: {e}", out.display())))?;
        Ok((csv, json))
    }

    fn __repr__(&self) -> String {
        format!(
            "FlightResult(name={:?}, status={:?}, samples={})",
            self.name,
            self.status,
            self.run.samples.len()
        )
    }
}

fn columns<const N: usize>(rows: impl ExactSizeIterator<Item = [f64; N]>) -> Array2<f64> {
    let n = rows.len();
    let flat: Vec<f64> = rows.flat_map(|r| r.into_iter()).collect();
    Array2::from_shape_vec((n, N), flat).expect("n rows of N")
}

/// Flies a scenario (TOML text; `label` names it in messages).
#[pyfunction]
pub fn run(py: Python<'_>, toml: &str, label: &str) -> PyResult<FlightResult> {
    let sc = Scenario::from_toml(toml, label).map_err(from_scenario)?;
    let r = py.detach(|| fly(&sc)).map_err(from_scenario)?;
    let s = &r.samples;
    let v = |x: &nalgebra::SVector<f64, 12>| -> [f64; 12] { (*x).into() };
    let result = FlightResult {
        name: r.scenario.name.clone(),
        status: match &r.outcome {
            flatloops_sim::simulate::Outcome::Completed => "completed".into(),
            flatloops_sim::simulate::Outcome::Stopped(stop) => format!("stopped: {stop}"),
        },
        time: PyArray1::from_iter(py, s.iter().map(|x| x.t)).unbind(),
        state: PyArray2::from_owned_array(py, columns(s.iter().map(|x| v(&x.x)))).unbind(),
        setpoint: PyArray2::from_owned_array(py, columns(s.iter().map(|x| v(&x.x_ref)))).unbind(),
        virtual_setpoint: PyArray2::from_owned_array(
            py,
            columns(s.iter().map(|x| -> [f64; 6] { x.x_virt.into() })),
        )
        .unbind(),
        inputs: PyArray2::from_owned_array(
            py,
            columns(s.iter().map(|x| -> [f64; 6] { x.u.into() })),
        )
        .unbind(),
        v: PyArray1::from_iter(py, s.iter().map(|x| x.v_paper)).unbind(),
        v_cert: PyArray1::from_iter(py, s.iter().map(|x| x.v_cert)).unbind(),
        summary: json_loads(py, &summary_json(&r))?.unbind(),
        run: r,
    };
    Ok(result)
}

/// A comparison: its rows and tables.
#[pyclass(frozen, module = "flatloops._flatloops")]
pub struct CompareResult {
    /// One dict per (flight, disturbance, controller[, feedback, seed]).
    #[pyo3(get)]
    rows: Py<PyAny>,
    /// The table as Markdown (what `flatloops compare` prints).
    #[pyo3(get)]
    markdown: String,
    /// The table as CSV (compare.csv).
    #[pyo3(get)]
    csv: String,
    /// The rows that stopped or went non-finite, as messages.
    #[pyo3(get)]
    stopped: Vec<String>,
}

#[pymethods]
impl CompareResult {
    fn __repr__(&self, py: Python<'_>) -> PyResult<String> {
        Ok(format!("CompareResult(rows={})", self.rows.bind(py).len()?))
    }
}

/// Flies a comparison (TOML text, or the shipped default when `None`); with
/// `out`, writes compare.md and compare.csv there (and each flight's time
/// series with `series`), as `flatloops compare --no-report` does.
#[pyfunction]
#[pyo3(signature = (toml, label, out=None, series=false))]
pub fn compare(
    py: Python<'_>,
    toml: Option<&str>,
    label: &str,
    out: Option<PathBuf>,
    series: bool,
) -> PyResult<CompareResult> {
    let spec = match toml {
        Some(t) => CompareSpec::from_toml(t, label).map_err(from_compare)?,
        None => CompareSpec::default_spec(),
    };
    let series_dir = if series { out.as_deref() } else { None };
    let rep = py
        .detach(|| run_compare_writing(&spec, series_dir))
        .map_err(from_compare)?;
    if let Some(dir) = &out {
        write_report(dir, &rep)
            .map_err(|e| PyOSError::new_err(format!("{}: {e}", dir.display())))?;
    }
    let rows = serde_json::to_string(&rep.rows).map_err(|e| PyOSError::new_err(e.to_string()))?;
    Ok(CompareResult {
        rows: json_loads(py, &rows)?.unbind(),
        markdown: rep.markdown(),
        csv: rep.csv(),
        stopped: rep.stopped(),
    })
}

/// What a sweep did, and every result in its results file.
#[pyclass(frozen, module = "flatloops._flatloops")]
pub struct SweepResult {
    /// Runs in the shard.
    #[pyo3(get)]
    total: u64,
    /// Runs already in the results file, skipped.
    #[pyo3(get)]
    skipped: u64,
    /// Runs flown now.
    #[pyo3(get)]
    ran: u64,
    /// Wall time of the flying [s].
    #[pyo3(get)]
    elapsed: f64,
    /// out/results.jsonl.
    #[pyo3(get)]
    results_path: PathBuf,
    /// out/summary.md.
    #[pyo3(get)]
    summary_path: PathBuf,
    /// Every result in the file, sorted by run index, one dict each (the
    /// JSON line's fields: index, seed, params, status, metrics, …).
    #[pyo3(get)]
    results: Py<PyAny>,
}

#[pymethods]
impl SweepResult {
    fn __repr__(&self) -> String {
        format!(
            "SweepResult(total={}, ran={}, skipped={}, elapsed={:.3})",
            self.total, self.ran, self.skipped, self.elapsed
        )
    }
}

/// Flies a sweep (TOML text) on a base comparison (TOML text, or the
/// shipped default when `None`) into the folder `out`, with `threads`
/// worker threads (default one per core) and an optional shard `(k, n)`.
#[pyfunction]
#[pyo3(signature = (toml, label, out, base=None, base_label="the built-in compare.toml", threads=None, shard=None, series=false))]
#[allow(clippy::too_many_arguments)]
pub fn sweep(
    py: Python<'_>,
    toml: &str,
    label: &str,
    out: PathBuf,
    base: Option<&str>,
    base_label: &str,
    threads: Option<usize>,
    shard: Option<(u64, u64)>,
    series: bool,
) -> PyResult<SweepResult> {
    let spec = SweepSpec::from_toml(toml).map_err(from_sweep)?;
    let base = match base {
        Some(t) => CompareSpec::from_toml(t, base_label).map_err(from_compare)?,
        None => CompareSpec::default_spec(),
    };
    let shard = match shard {
        None => None,
        Some((k, n)) => Some(Shard::new(k, n).map_err(from_sweep)?),
    };
    let options = FolderOptions {
        spec_label: label.to_string(),
        base_label: base_label.to_string(),
        threads,
        shard,
        series,
    };
    let rep = py
        .detach(|| sweep_folder(&spec, &base, &out, &options, None))
        .map_err(from_sweep)?;
    let lines: Vec<String> = rep.results.iter().map(|r| r.to_line()).collect();
    let results = json_loads(py, &format!("[{}]", lines.join(",")))?;
    Ok(SweepResult {
        total: rep.report.total,
        skipped: rep.report.skipped,
        ran: rep.report.ran,
        elapsed: rep.report.elapsed.as_secs_f64(),
        results_path: rep.results_path,
        summary_path: rep.summary_path,
        results: results.unbind(),
    })
}
