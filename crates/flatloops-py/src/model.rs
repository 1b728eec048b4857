//! Vehicles, trajectories, the truth plant and the tracking task: the parts
//! of a flight a user puts together in a loop of their own.

use crate::controllers::{drag_model, preset};
use crate::convert::{plant_vector, reference_array, rigid_entries};
use crate::errors::{bad_value, scenario_error};
use crate::flights::json_loads;
use flatloops::control::Wrench;
use flatloops::params::Preset;
use flatloops::trajectory::{Path, Signal};
use flatloops_experiments::compare::airframe;
use flatloops_sim::plant::realizable::FlatTrajectory;
use flatloops_sim::plant::rigid::{Actuation, TruthPlant};
use flatloops_sim::sensors::SensorSettings;
use flatloops_sim::task::{ActionMode, TaskSettings, Tracking};
use flatloops_sim::wind::WindSettings;
use nalgebra::Vector3;
use numpy::ndarray::Array3;
use numpy::{AllowTypeChange, PyArray1, PyArray2, PyArray3, PyArrayLike1};
use pyo3::prelude::*;
use serde::Deserialize;

fn from_json<T: for<'de> Deserialize<'de>>(what: &str, json: &str) -> PyResult<T> {
    serde_json::from_str(json).map_err(|e| {
        let message = format!("{what}: {e}");
        let field = crate::errors::parsed_field(&message).map(|f| format!("{what}.{f}"));
        scenario_error(message, field.or_else(|| Some(what.into())), None, None)
    })
}

/// The parameters of a preset vehicle, as a dict (mass [kg], gravity
/// [m/s²], kx, ky, kz, ixx, iyy, izz [kg·m²]) and its airframe.
#[pyfunction]
pub fn vehicle<'py>(
    py: Python<'py>,
    name: &str,
) -> PyResult<(Bound<'py, PyAny>, Bound<'py, PyAny>)> {
    let p = preset(name)?;
    let v =
        serde_json::to_string(&p.vehicle()).map_err(|e| bad_value("vehicle", &e.to_string()))?;
    let a =
        serde_json::to_string(&airframe(p)).map_err(|e| bad_value("airframe", &e.to_string()))?;
    Ok((json_loads(py, &v)?, json_loads(py, &a)?))
}

/// The preset names.
#[pyfunction]
pub fn vehicle_names() -> Vec<&'static str> {
    Preset::ALL.iter().map(|p| p.name()).collect()
}

/// A flat-output reference: a position path and a yaw signal.
#[pyclass(frozen, subclass, module = "flatloops._flatloops")]
pub struct Trajectory {
    inner: FlatTrajectory,
}

#[pymethods]
impl Trajectory {
    /// `Trajectory(path_json, yaw_json=None)`: the path as a scenario's
    /// `[trajectory]` table gives it (`kind` = "helix", "hover" or "step"
    /// and its fields), the yaw as a signal (`kind` = "constant", "ramp" or
    /// "sine"; default a constant 0).
    #[new]
    #[pyo3(signature = (path_json, yaw_json=None))]
    fn new(path_json: &str, yaw_json: Option<&str>) -> PyResult<Self> {
        let path: Path = from_json("path", path_json)?;
        let yaw: Signal = match yaw_json {
            None => Signal::default(),
            Some(j) => from_json("yaw", j)?,
        };
        let bad = |what: &str, (f, v): (&str, f64), allowed: &str| {
            scenario_error(
                format!("{what}.{f} = {v}: allowed {allowed}"),
                Some(format!("{what}.{f}")),
                Some(v.to_string()),
                Some(allowed.into()),
            )
        };
        path.check().map_err(|e| bad("path", e, Path::ALLOWED))?;
        yaw.check()
            .map_err(|e| bad("yaw", e, "finite, periods > 0"))?;
        Ok(Self {
            inner: FlatTrajectory { path, yaw },
        })
    }

    /// The reference at `t` [s]: (5, 4), derivatives 0..4 by [x, y, z, yaw].
    fn at<'py>(&self, py: Python<'py>, t: f64) -> Bound<'py, PyArray2<f64>> {
        PyArray2::from_owned_array(py, reference_array(&self.inner.at(t)))
    }

    /// The references at `times` (N,): (N, 5, 4).
    fn sample<'py>(
        &self,
        py: Python<'py>,
        times: PyArrayLike1<'py, f64, AllowTypeChange>,
    ) -> Bound<'py, PyArray3<f64>> {
        let ts = times.as_array();
        let refs: Vec<_> = ts.iter().map(|&t| self.inner.at(t)).collect();
        let a = Array3::from_shape_fn((refs.len(), 5, 4), |(i, k, j)| {
            if j < 3 {
                refs[i].position.d[k][j]
            } else {
                refs[i].yaw[k]
            }
        });
        PyArray3::from_owned_array(py, a)
    }
}

/// The singularity-free rigid-body plant (quaternion, body rates) on its
/// rotors or driven by a wrench directly. Its state has 17 entries:
/// `[p (3), v (3), q = (w, x, y, z) (4), ω (3), rotor thrusts (4)]`.
#[pyclass(frozen, module = "flatloops._flatloops")]
pub struct Plant {
    inner: TruthPlant,
}

#[pymethods]
impl Plant {
    /// `Plant(vehicle="crazyflie", drag_model="velocity", actuation="rotors")`;
    /// actuation "rotors" (the mixer with per-rotor limits), "rotors_lag"
    /// (and a first-order motor lag) or "wrench".
    #[new]
    #[pyo3(signature = (vehicle="crazyflie", drag_model="velocity", actuation="rotors"))]
    fn new(vehicle: &str, drag_model: &str, actuation: &str) -> PyResult<Self> {
        let p = preset(vehicle)?;
        let drag = crate::controllers::drag_model(drag_model)?;
        let actuation = match actuation {
            "rotors" => Actuation::Rotors {
                airframe: airframe(p),
                motor_lag: false,
            },
            "rotors_lag" => Actuation::Rotors {
                airframe: airframe(p),
                motor_lag: true,
            },
            "wrench" => Actuation::Wrench,
            other => {
                return Err(scenario_error(
                    format!(
                        "actuation `{other}`: allowed \"rotors\", \"rotors_lag\" or \"wrench\""
                    ),
                    Some("actuation".into()),
                    Some(other.into()),
                    Some("\"rotors\", \"rotors_lag\" or \"wrench\"".into()),
                ))
            }
        };
        let inner = TruthPlant::new(p.vehicle(), drag, actuation)
            .map_err(|e| scenario_error(e.to_string(), Some("vehicle".into()), None, None))?;
        Ok(Self { inner })
    }

    /// The state (17,) that flies `reference` ((5, 4)) exactly at its start.
    fn initial_state<'py>(
        &self,
        py: Python<'py>,
        reference: numpy::PyArrayLike2<'py, f64, AllowTypeChange>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let r = crate::convert::reference(reference.as_array())?;
        let x = self.inner.initial_state(&r).to_vector();
        Ok(PyArray1::from_slice(py, x.as_slice()))
    }

    /// One RK4 step of `h` [s] from `state` (17,) at time `t` [s] with the
    /// command `(thrust [N], torque [N·m] (3,))` held; returns the new state.
    fn step<'py>(
        &self,
        py: Python<'py>,
        state: PyArrayLike1<'py, f64, AllowTypeChange>,
        thrust: f64,
        torque: PyArrayLike1<'py, f64, AllowTypeChange>,
        t: f64,
        h: f64,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let mut x = plant_vector(state.as_slice()?)?;
        let tq = torque.as_slice()?;
        if tq.len() != 3 {
            return Err(bad_value("torque", "3 entries [N·m]"));
        }
        if !(h.is_finite() && h > 0.0) {
            return Err(bad_value(&format!("h = {h}"), "a finite step > 0 s"));
        }
        let w = Wrench {
            thrust,
            torque: Vector3::new(tq[0], tq[1], tq[2]),
        };
        self.inner.step(&mut x, &w, t, h);
        Ok(PyArray1::from_slice(py, x.as_slice()))
    }

    /// The 13-entry rigid-body part of a state, quaternion normalised.
    fn rigid<'py>(
        &self,
        py: Python<'py>,
        state: PyArrayLike1<'py, f64, AllowTypeChange>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let s = crate::convert::rigid(state.as_slice()?)?;
        Ok(PyArray1::from_slice(py, &rigid_entries(&s)))
    }
}

/// What a [`Task`] is built from (JSON): every field optional.
#[derive(Deserialize)]
#[serde(deny_unknown_fields, default)]
struct TaskSpec {
    vehicle: String,
    drag_model: String,
    motor_lag: bool,
    path: Option<Path>,
    yaw: Signal,
    duration: Option<f64>,
    step: Option<f64>,
    period: Option<f64>,
    action: String,
    max_error: Option<f64>,
    rate_max: Option<[f64; 3]>,
    rate_gain: Option<[f64; 3]>,
    wind: WindSettings,
    sensors: SensorSettings,
}

impl Default for TaskSpec {
    fn default() -> Self {
        Self {
            vehicle: "crazyflie".into(),
            drag_model: "velocity".into(),
            motor_lag: false,
            path: None,
            yaw: Signal::default(),
            duration: None,
            step: None,
            period: None,
            action: "torque".into(),
            max_error: None,
            rate_max: None,
            rate_gain: None,
            wind: WindSettings::default(),
            sensors: SensorSettings::default(),
        }
    }
}

/// The tracking task of `flatloops_sim::task` (the core of the Gymnasium
/// environment): observation (18,), action (4,) in [−1, 1].
#[pyclass(module = "flatloops._flatloops")]
pub struct Task {
    inner: Tracking,
}

#[pymethods]
impl Task {
    /// `Task(settings_json="{}")`: fields vehicle, drag_model, motor_lag,
    /// path, yaw, duration, step, period, action ("torque" or "body_rate"),
    /// max_error, rate_max, rate_gain, wind, sensors.
    #[new]
    #[pyo3(signature = (settings_json="{}"))]
    fn new(settings_json: &str) -> PyResult<Self> {
        let spec: TaskSpec = from_json("task", settings_json)?;
        let p = preset(&spec.vehicle)?;
        let mut s = TaskSettings::hover(p.vehicle(), airframe(p));
        s.drag = drag_model(&spec.drag_model)?;
        s.motor_lag = spec.motor_lag;
        if let Some(path) = spec.path {
            s.reference.path = path;
        }
        s.reference.yaw = spec.yaw;
        s.duration = spec.duration.unwrap_or(s.duration);
        s.step = spec.step.unwrap_or(s.step);
        s.period = spec.period.unwrap_or(s.period);
        s.max_error = spec.max_error.unwrap_or(s.max_error);
        s.rate_max = spec.rate_max.unwrap_or(s.rate_max);
        s.rate_gain = spec.rate_gain.unwrap_or(s.rate_gain);
        s.wind = spec.wind;
        s.sensors = spec.sensors;
        s.action = match spec.action.as_str() {
            "torque" => ActionMode::Torque,
            "body_rate" => ActionMode::BodyRate,
            other => {
                return Err(scenario_error(
                    format!("action `{other}`: allowed \"torque\" or \"body_rate\""),
                    Some("action".into()),
                    Some(other.into()),
                    Some("\"torque\" or \"body_rate\"".into()),
                ))
            }
        };
        let inner = Tracking::new(s).map_err(|e| {
            scenario_error(
                e.to_string(),
                Some(e.field.clone()),
                Some(e.value.clone()),
                Some(e.allowed.clone()),
            )
        })?;
        Ok(Self { inner })
    }

    /// Starts an episode from the reference's start moved by `offset` [m];
    /// `seed` seeds turbulence and sensor noise. Returns the observation.
    fn reset<'py>(
        &mut self,
        py: Python<'py>,
        seed: u64,
        offset: [f64; 3],
    ) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, &self.inner.reset(seed, offset))
    }

    /// Holds `action` (4,) for one period: `(observation, reward,
    /// terminated, truncated)`.
    #[allow(clippy::type_complexity)]
    fn step<'py>(
        &mut self,
        py: Python<'py>,
        action: PyArrayLike1<'py, f64, AllowTypeChange>,
    ) -> PyResult<(Bound<'py, PyArray1<f64>>, f64, bool, bool)> {
        let a: [f64; 4] = action
            .as_slice()?
            .try_into()
            .map_err(|_| bad_value("action", "4 entries in [-1, 1]"))?;
        let r = self.inner.step(&a);
        Ok((
            PyArray1::from_slice(py, &r.observation),
            r.reward,
            r.terminated,
            r.truncated,
        ))
    }

    /// The true state (13,).
    fn state<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, &rigid_entries(&self.inner.state()))
    }

    /// The reference now, (5, 4).
    fn reference<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        PyArray2::from_owned_array(py, reference_array(&self.inner.reference()))
    }

    /// The time [s].
    #[getter]
    fn time(&self) -> f64 {
        self.inner.time()
    }

    /// The control period [s].
    #[getter]
    fn period(&self) -> f64 {
        self.inner.settings().period
    }

    /// The episode length [s].
    #[getter]
    fn duration(&self) -> f64 {
        self.inner.settings().duration
    }

    /// The bound b of each observation entry (18,): the observation lies in [−b, b].
    fn observation_bound<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, &self.inner.observation_bound())
    }

    /// The thrust at action 1 [N] and the torques at action 1 [N·m].
    #[getter]
    fn ranges(&self) -> (f64, [f64; 3]) {
        let s = self.inner.settings();
        (s.thrust_max, s.torque_max)
    }

    /// The torque-mode action (4,) that commands `thrust` [N] and `torque` [N·m].
    fn action_of<'py>(
        &self,
        py: Python<'py>,
        thrust: f64,
        torque: PyArrayLike1<'py, f64, AllowTypeChange>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let tq = torque.as_slice()?;
        if tq.len() != 3 {
            return Err(bad_value("torque", "3 entries [N·m]"));
        }
        let w = Wrench {
            thrust,
            torque: Vector3::new(tq[0], tq[1], tq[2]),
        };
        Ok(PyArray1::from_slice(py, &self.inner.action_of(&w)))
    }
}
