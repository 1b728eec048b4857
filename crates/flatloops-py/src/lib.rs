//! # flatloops-py
//!
//! The Python extension `flatloops._flatloops`, wrapped by the Python
//! package `flatloops` (in `python/flatloops`, with its type stubs). It
//! holds no control or physics: every function calls the library crates.
//!
//! * flights: [`flights::run`], [`flights::compare`], [`flights::sweep`]
//!   (TOML text in, numpy arrays and dicts out, the GIL released while
//!   flying; a sweep flies on its own Rust threads);
//! * [`controllers::Controller`]: any controller of the registry, stepped
//!   from Python on numpy states, one at a time or N at once;
//! * [`model`]: vehicles, trajectories, the truth plant's step and the
//!   tracking task behind the Gymnasium environment;
//! * [`errors`]: every bad input is `flatloops.ScenarioError` (field, value,
//!   allowed), never a crash.
//!
//! Built by maturin (`pyproject.toml` beside this crate's manifest, or at
//! the repository's root), which turns on the `extension-module` feature.

mod controllers;
mod convert;
mod errors;
mod flights;
mod model;

use pyo3::prelude::*;

/// The compiled part of the `flatloops` package.
#[pymodule]
fn _flatloops(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    m.add("ScenarioError", py.get_type::<errors::ScenarioError>())?;
    m.add("CONTROLLER_NAMES", controllers::names())?;
    m.add("VERSION", env!("CARGO_PKG_VERSION"))?;
    m.add_function(wrap_pyfunction!(flights::toml_from_json, m)?)?;
    m.add_function(wrap_pyfunction!(flights::run, m)?)?;
    m.add_function(wrap_pyfunction!(flights::compare, m)?)?;
    m.add_function(wrap_pyfunction!(flights::sweep, m)?)?;
    m.add_function(wrap_pyfunction!(model::vehicle, m)?)?;
    m.add_function(wrap_pyfunction!(model::vehicle_names, m)?)?;
    m.add_class::<flights::FlightResult>()?;
    m.add_class::<flights::CompareResult>()?;
    m.add_class::<flights::SweepResult>()?;
    m.add_class::<controllers::Controller>()?;
    m.add_class::<model::Trajectory>()?;
    m.add_class::<model::Plant>()?;
    m.add_class::<model::Task>()?;
    Ok(())
}
