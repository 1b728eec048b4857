//! # flatloops-py
//!
//! The Python extension `flatloops._flatloops`, wrapped by the Python
//! package `flatloops` (in `python/flatloops`, with its type stubs). It
//! holds no control or physics: every function calls the library crates.
//!
//! * flights: `flights::run`, `flights::compare`, `flights::sweep`
//!   (TOML text in, numpy arrays and dicts out, the GIL released while
//!   flying; a sweep flies on its own Rust threads);
//! * `controllers::Controller`: any controller of the registry, stepped
//!   from Python on numpy states, one at a time or N at once;
//! * `model`: vehicles, trajectories, the truth plant's step and the
//!   tracking task behind the Gymnasium environment;
//! * `errors`: every bad input is `flatloops.ScenarioError` (field, value,
//!   allowed), never a crash.
//!
//! Built by maturin (`pyproject.toml` beside this crate's manifest, or at
//! the repository's root), which turns on the `extension-module` feature;
//! tested by the pytest suite in `tests/` (a Rust test binary of this crate
//! would need libpython at run time, so it has none).
//!
//! ```text
//! >>> import flatloops
//! >>> from flatloops.controllers import Flatness
//! >>> r = flatloops.run("scenarios/paper/test1.toml")
//! >>> r.status, r.state.shape
//! ('completed', (4001, 12))
//! >>> ctl = Flatness("crazyflie", k_position=[3.0, 3.0, 2.0])
//! >>> ref = flatloops.Trajectory({"kind": "hover", "position": [0.0, 0.0, 1.0]}).at(0.0)
//! >>> x = flatloops.Plant("crazyflie").initial_state(ref)
//! >>> thrust, torque, status = ctl.control(0.0, x, ref)
//! >>> round(thrust, 5), status
//! (0.26487, 'nominal')
//! ```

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
