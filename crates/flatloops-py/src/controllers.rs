//! The registry's controllers as one Python class, `Controller`, which the
//! package subclasses once per registry name (`flatloops.controllers`).

use crate::convert::{floats, reference, reference_of, rigid};
use crate::errors::{bad_value, scenario_error};
use crate::flights::json_loads;
use flatloops::control::{AnyController, Command, FlightController, CONTROLLER_NAMES};
use flatloops::params::Preset;
use flatloops::DragModel;
use numpy::ndarray::{Array1, Array2, Axis};
use numpy::{
    AllowTypeChange, PyArray1, PyArray2, PyArrayLike1, PyArrayLike2, PyArrayLikeDyn,
    PyReadwriteArray1,
};
use pyo3::prelude::*;

/// A preset by name.
pub fn preset(name: &str) -> PyResult<Preset> {
    Preset::ALL
        .into_iter()
        .find(|p| p.name() == name)
        .ok_or_else(|| {
            scenario_error(
                format!("vehicle `{name}`: allowed \"paper\" or \"crazyflie\""),
                Some("vehicle".into()),
                Some(name.into()),
                Some("\"paper\" or \"crazyflie\"".into()),
            )
        })
}

/// A drag model by name.
pub fn drag_model(name: &str) -> PyResult<DragModel> {
    match name {
        "velocity" => Ok(DragModel::Velocity),
        "position" => Ok(DragModel::Position),
        _ => Err(scenario_error(
            format!("drag_model `{name}`: allowed \"velocity\" or \"position\""),
            Some("drag_model".into()),
            Some(name.into()),
            Some("\"velocity\" or \"position\"".into()),
        )),
    }
}

/// A flight controller of the registry on a preset vehicle.
#[pyclass(subclass, module = "flatloops._flatloops")]
#[derive(Clone)]
pub struct Controller {
    ctl: AnyController,
    /// The controller's registry name.
    #[pyo3(get)]
    name: &'static str,
    /// The control period passed as `dt` when a call gives none [s].
    #[pyo3(get)]
    period: f64,
    preset: Preset,
}

fn status_codes(cmds: &[Command]) -> Vec<u8> {
    cmds.iter().map(|c| c.status.code()).collect()
}

#[pymethods]
impl Controller {
    /// `Controller(name, vehicle="crazyflie", settings_json=None,
    /// drag_model="velocity", period=0.001)`: controller `name` on the
    /// preset `vehicle`, its settings the JSON object `settings_json`
    /// merged over its defaults for that vehicle.
    #[new]
    #[pyo3(signature = (name, vehicle="crazyflie", settings_json=None, drag_model="velocity", period=0.001))]
    fn new(
        name: &str,
        vehicle: &str,
        settings_json: Option<&str>,
        drag_model: &str,
        period: f64,
    ) -> PyResult<Self> {
        let p = preset(vehicle)?;
        let drag = crate::controllers::drag_model(drag_model)?;
        if !(period.is_finite() && period > 0.0) {
            return Err(scenario_error(
                format!("period = {period}: allowed a finite number > 0 s"),
                Some("period".into()),
                Some(period.to_string()),
                Some("a finite number > 0 s".into()),
            ));
        }
        let table: Option<toml::Table> = match settings_json {
            None => None,
            Some(j) => Some(
                toml::Table::try_from(
                    serde_json::from_str::<serde_json::Value>(j)
                        .map_err(|e| bad_value("settings", &e.to_string()))?,
                )
                .map_err(|e| bad_value("settings", &format!("a table of settings ({e})")))?,
            ),
        };
        let settings =
            flatloops_experiments::controllers::resolve(name, &p.vehicle(), table.as_ref())
                .map_err(|e| {
                    let field = if e.field.is_empty() {
                        format!("controllers.{}", e.table)
                    } else {
                        format!("controllers.{}.{}", e.table, e.field)
                    };
                    scenario_error(e.to_string(), Some(field), None, Some(e.message.clone()))
                })?;
        let ctl = settings.build(p.vehicle(), drag).map_err(|e| {
            scenario_error(
                format!("controller `{name}`: {e}"),
                Some(format!("controllers.{name}.{}", e.field)),
                None,
                None,
            )
        })?;
        Ok(Self {
            name: ctl.name(),
            ctl,
            period,
            preset: p,
        })
    }

    /// The vehicle preset's name.
    #[getter]
    fn vehicle(&self) -> &'static str {
        self.preset.name()
    }

    /// The settings in use, as a dict (the form of a `[controllers.<name>]` table).
    #[getter]
    fn settings<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let j = flatloops_experiments::controllers::to_json(&self.ctl.settings());
        let inner = j.get(self.name).cloned().unwrap_or(j);
        json_loads(py, &inner.to_string())
    }

    /// Clears the controller's memory (integrators, filters) for a new flight.
    fn reset(&mut self) {
        self.ctl.reset();
    }

    /// One control step at time `t` [s] at `state` (13 or 17 entries) for
    /// `reference` ((5, 4)); `dt` defaults to the period. Returns
    /// `(thrust [N], torque [N·m] (3,), status)`.
    #[pyo3(signature = (t, state, reference, dt=None))]
    fn control<'py>(
        &mut self,
        py: Python<'py>,
        t: f64,
        state: &Bound<'py, PyAny>,
        reference: &Bound<'py, PyAny>,
        dt: Option<f64>,
    ) -> PyResult<(f64, Bound<'py, PyArray1<f64>>, &'static str)> {
        let x = rigid(&floats(state)?)?;
        let r = reference_of(reference)?;
        let c = self.ctl.control(t, dt.unwrap_or(self.period), &x, &r);
        Ok((
            c.wrench.thrust,
            PyArray1::from_slice(py, c.wrench.torque.as_slice()),
            c.status.describe(),
        ))
    }

    /// [`control`](Self::control) writing `[thrust, τx, τy, τz]` into
    /// `out` (a float64 array of 4) and returning the status as bit flags
    /// (as [`control_many`](Self::control_many)): the call for tight loops,
    /// which allocates nothing.
    #[pyo3(signature = (t, state, reference, out, dt=None))]
    fn control_into<'py>(
        &mut self,
        t: f64,
        state: &Bound<'py, PyAny>,
        reference: &Bound<'py, PyAny>,
        mut out: PyReadwriteArray1<'py, f64>,
        dt: Option<f64>,
    ) -> PyResult<u8> {
        let x = rigid(&floats(state)?)?;
        let r = reference_of(reference)?;
        let out = out.as_slice_mut()?;
        if out.len() != 4 {
            return Err(bad_value(
                "out",
                "a float64 array of 4 [thrust, τx, τy, τz]",
            ));
        }
        let c = self.ctl.control(t, dt.unwrap_or(self.period), &x, &r);
        out[0] = c.wrench.thrust;
        out[1..].copy_from_slice(c.wrench.torque.as_slice());
        Ok(c.status.code())
    }

    /// Seconds per call of the same step in a Rust loop of `n` calls on a
    /// copy of this controller (the figure the Python call is compared
    /// with in docs/performance.md).
    fn time_rust_step(
        &self,
        py: Python<'_>,
        t: f64,
        state: PyArrayLike1<'_, f64, AllowTypeChange>,
        reference: PyArrayLike2<'_, f64, AllowTypeChange>,
        n: u32,
    ) -> PyResult<f64> {
        let x = rigid(state.as_slice()?)?;
        let r = crate::convert::reference(reference.as_array())?;
        let (mut ctl, dt) = (self.ctl, self.period);
        Ok(py.detach(|| {
            let start = std::time::Instant::now();
            for _ in 0..n {
                std::hint::black_box(ctl.control(
                    std::hint::black_box(t),
                    dt,
                    std::hint::black_box(&x),
                    std::hint::black_box(&r),
                ));
            }
            start.elapsed().as_secs_f64() / f64::from(n.max(1))
        }))
    }

    /// The commands at N states: `states` (N, 13) or (N, 17), `references`
    /// (5, 4) for all or (N, 5, 4) one each. Each state is evaluated by a
    /// copy of the controller as it is now, with `dt` (default the period);
    /// the controller itself is left unchanged. Returns `(thrust (N,),
    /// torque (N, 3), status (N,) uint8)`, the status as bit flags (1 thrust
    /// limited, 2 tilt limited, 4 fallback at a singular attitude, 8
    /// fallback on a non-finite value, 16 a solver that did not converge).
    #[pyo3(signature = (t, states, references, dt=None))]
    #[allow(clippy::type_complexity)]
    fn control_many<'py>(
        &self,
        py: Python<'py>,
        t: f64,
        states: PyArrayLike2<'py, f64, AllowTypeChange>,
        references: PyArrayLikeDyn<'py, f64, AllowTypeChange>,
        dt: Option<f64>,
    ) -> PyResult<(
        Bound<'py, PyArray1<f64>>,
        Bound<'py, PyArray2<f64>>,
        Bound<'py, PyArray1<u8>>,
    )> {
        let xs = states.as_array();
        let n = xs.nrows();
        let width = xs.ncols();
        if width != 13 && width != 17 {
            rigid(&vec![0.0; width])?;
        }
        let mut buf = [0.0; 17];
        let rigid_states = xs
            .axis_iter(Axis(0))
            .map(|row| {
                for (b, v) in buf.iter_mut().zip(row.iter()) {
                    *b = *v;
                }
                rigid(&buf[..width])
            })
            .collect::<PyResult<Vec<_>>>()?;
        let rs = references.as_array();
        let refs = match rs.ndim() {
            2 => vec![reference(
                rs.view()
                    .into_dimensionality()
                    .map_err(|e| bad_value("references", &e.to_string()))?,
            )?],
            3 if rs.shape()[0] == n => rs
                .axis_iter(Axis(0))
                .map(|r| {
                    reference(
                        r.into_dimensionality()
                            .map_err(|e| bad_value("references", &e.to_string()))?,
                    )
                })
                .collect::<PyResult<Vec<_>>>()?,
            _ => {
                return Err(bad_value(
                    &format!("references of shape {:?}", rs.shape()),
                    "(5, 4), or (N, 5, 4) with N the number of states",
                ))
            }
        };
        let dt = dt.unwrap_or(self.period);
        let ctl = self.ctl;
        let cmds: Vec<Command> = py.detach(|| {
            rigid_states
                .iter()
                .enumerate()
                .map(|(i, x)| {
                    let mut c = ctl;
                    c.control(t, dt, x, &refs[if refs.len() == 1 { 0 } else { i }])
                })
                .collect()
        });
        let thrust = Array1::from_iter(cmds.iter().map(|c| c.wrench.thrust));
        let torque = Array2::from_shape_fn((n, 3), |(i, j)| cmds[i].wrench.torque[j]);
        Ok((
            PyArray1::from_owned_array(py, thrust),
            PyArray2::from_owned_array(py, torque),
            PyArray1::from_vec(py, status_codes(&cmds)),
        ))
    }

    /// A copy with the same settings and memory.
    fn copy(&self) -> Self {
        self.clone()
    }

    fn __repr__(&self) -> String {
        format!("{}(vehicle={:?})", self.name, self.preset.name())
    }
}

/// The registry's names, in table order.
pub fn names() -> Vec<&'static str> {
    CONTROLLER_NAMES.to_vec()
}
