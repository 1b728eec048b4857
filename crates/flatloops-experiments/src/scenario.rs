//! Scenario files: one TOML file describes one flight of the paper form.
//!
//! ```toml
//! name = "test1"
//! description = "circle, r = 5 m, 20 s per lap, climbing 0.1 m/s"
//!
//! [vehicle]
//! preset = "paper"          # or "crazyflie"; any field below overrides it
//! # mass = 40.0
//! drag_model = "position"   # "position" (as the paper prints it) or "velocity"
//!
//! [trajectory]
//! kind = "helix"            # "helix", "hover" or "step"
//! center = [0.0, 0.0]
//! semi_axes = [5.0, 5.0]
//! period = 20.0
//! phase = 0.0
//! climb_rate = 0.1
//! start_height = 1.0
//!
//! [attitude]                # optional; each axis defaults to a constant 0
//! yaw = { kind = "ramp", offset = 0.0, rate = 0.05 }
//!
//! [initial_error]           # optional; x(0) − x*(0)
//! position = [0.05, -0.05, 0.0]
//!
//! [gains]                   # diagonals of K1 and K2, each entry > 0
//! k1 = [2.0, 2.0, 2.0, 2.0, 2.0, 2.0]
//! k2 = [4.0, 4.0, 4.0, 4.0, 4.0, 4.0]
//!
//! [simulation]
//! duration = 40.0           # s
//! step = 0.001              # RK4 step, s
//! control = "held"          # "held" (digital, at control_rate) or "continuous"
//! control_rate = 1000.0     # Hz; the period must be a whole number of steps
//! sample_interval = 0.01    # s between metric samples; a whole number of steps
//!                           # dividing the duration, at most 1e6 samples
//!
//! [mismatch]                # optional; the plant's parameters differ from the
//! ky = 10.0                 # controller's by these percentages
//! ```

use core::f64::consts::TAU;
use flatloops::control::{PaperController, PaperReference};
use flatloops::params::Preset;
use flatloops::quadrotor::{PaperModel, State};
use flatloops::trajectory::{Attitude, Path};
use flatloops::{DragModel, Vehicle};
use flatloops_sim::flight::{PaperFlight, Timing};
use flatloops_sim::setting::number;
use flatloops_sim::simulate::ControlMode;
use nalgebra::Vector6;
use serde::{Deserialize, Serialize};

/// A scenario could not be read or is invalid.
#[derive(Debug, thiserror::Error)]
pub enum ScenarioError {
    /// The file could not be read.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: String,
        /// The cause.
        source: std::io::Error,
    },
    /// The TOML did not parse or did not match the schema (missing field,
    /// wrong type, unknown field).
    #[error("{path}: {message}")]
    Parse {
        /// The file.
        path: String,
        /// The parser's message, naming the field and line.
        message: String,
    },
    /// A field that must be given (or come from a preset) is not there.
    #[error("{path}: field `{field}` is missing: {hint}")]
    Missing {
        /// The file.
        path: String,
        /// Dotted field name, e.g. `vehicle.mass`.
        field: String,
        /// How to give it.
        hint: String,
    },
    /// A value is out of its allowed range.
    #[error("{path}: field `{field}` = {value} is invalid: must be {allowed}")]
    Invalid {
        /// The file.
        path: String,
        /// Dotted field name, e.g. `simulation.step`.
        field: String,
        /// The value found.
        value: String,
        /// What is allowed.
        allowed: String,
    },
}

impl ScenarioError {
    /// The [`ScenarioError::Invalid`] of the file `path`: `field` = `value`,
    /// which must be `allowed`.
    ///
    /// ```
    /// use flatloops_experiments::scenario::ScenarioError;
    /// let e = ScenarioError::invalid("a.toml", "simulation.step", "0", "> 0");
    /// assert_eq!(e.to_string(), "a.toml: field `simulation.step` = 0 is invalid: must be > 0");
    /// ```
    pub fn invalid(
        path: &str,
        field: impl Into<String>,
        value: impl Into<String>,
        allowed: impl Into<String>,
    ) -> Self {
        Self::Invalid {
            path: path.into(),
            field: field.into(),
            value: value.into(),
            allowed: allowed.into(),
        }
    }

    /// Parses the TOML `text` of the file `path` into `T`; a parser error
    /// becomes [`ScenarioError::Parse`].
    pub(crate) fn parse<T: serde::de::DeserializeOwned>(text: &str, path: &str) -> Result<T, Self> {
        toml::from_str(text).map_err(|e| Self::Parse {
            path: path.into(),
            message: e.to_string(),
        })
    }
}

/// The `[vehicle]` table: a preset and/or explicit parameters.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct VehicleSpec {
    /// Named starting point; without it every parameter must be given.
    pub preset: Option<Preset>,
    /// Drag model (required: it is never a silent default).
    pub drag_model: DragModel,
    /// Mass \[kg\].
    pub mass: Option<f64>,
    /// Gravity \[m/s²\].
    pub gravity: Option<f64>,
    /// Kx.
    pub kx: Option<f64>,
    /// Ky.
    pub ky: Option<f64>,
    /// Kz.
    pub kz: Option<f64>,
    /// Ixx \[kg·m²\].
    pub ixx: Option<f64>,
    /// Iyy \[kg·m²\].
    pub iyy: Option<f64>,
    /// Izz \[kg·m²\].
    pub izz: Option<f64>,
}

/// The `[initial_error]` table, `x(0) − x*(0)`, each part defaulting to zero.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct InitialError {
    /// Position error \[m\].
    pub position: [f64; 3],
    /// Euler-angle error \[rad\].
    pub attitude: [f64; 3],
    /// Velocity error \[m/s\].
    pub velocity: [f64; 3],
    /// Euler-rate error \[rad/s\].
    pub rates: [f64; 3],
}

/// The `[gains]` table.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Gains {
    /// Diagonal of K1.
    pub k1: [f64; 6],
    /// Diagonal of K2.
    pub k2: [f64; 6],
}

/// The `[simulation]` table.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Simulation {
    /// Duration \[s\].
    pub duration: f64,
    /// RK4 step \[s\].
    pub step: f64,
    /// How the control is applied.
    pub control: ControlMode,
    /// Control rate \[Hz\] for `held` (ignored for `continuous`).
    pub control_rate: Option<f64>,
    /// Metric sample interval \[s\].
    pub sample_interval: f64,
}

/// The `[mismatch]` table: plant parameter = controller parameter × (1 + p/100).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Mismatch {
    /// Mass change \[%\].
    pub mass: f64,
    /// Kx change \[%\].
    pub kx: f64,
    /// Ky change \[%\].
    pub ky: f64,
    /// Kz change \[%\].
    pub kz: f64,
    /// Ixx change \[%\].
    pub ixx: f64,
    /// Iyy change \[%\].
    pub iyy: f64,
    /// Izz change \[%\].
    pub izz: f64,
}

impl Mismatch {
    /// The entries as `(name, percent)`.
    pub fn entries(&self) -> [(&'static str, f64); 7] {
        [
            ("mass", self.mass),
            ("kx", self.kx),
            ("ky", self.ky),
            ("kz", self.kz),
            ("ixx", self.ixx),
            ("iyy", self.iyy),
            ("izz", self.izz),
        ]
    }

    /// Sets one entry by name; `false` if the name is unknown.
    pub fn set(&mut self, name: &str, percent: f64) -> bool {
        let slot = match name {
            "mass" => &mut self.mass,
            "kx" => &mut self.kx,
            "ky" => &mut self.ky,
            "kz" => &mut self.kz,
            "ixx" => &mut self.ixx,
            "iyy" => &mut self.iyy,
            "izz" => &mut self.izz,
            _ => return false,
        };
        *slot = percent;
        true
    }

    /// Applies the changes to `v`.
    ///
    /// ```
    /// use flatloops_experiments::scenario::Mismatch;
    /// let v = flatloops::Vehicle::paper();
    /// let m = Mismatch { ky: 20.0, ..Mismatch::default() };
    /// assert_eq!(m.apply(&v).ky, v.ky * 1.2);
    /// assert_eq!(m.apply(&v).kx, v.kx);
    /// ```
    pub fn apply(&self, v: &Vehicle) -> Vehicle {
        let f = percent_factor;
        Vehicle {
            mass: v.mass * f(self.mass),
            kx: v.kx * f(self.kx),
            ky: v.ky * f(self.ky),
            kz: v.kz * f(self.kz),
            ixx: v.ixx * f(self.ixx),
            iyy: v.iyy * f(self.iyy),
            izz: v.izz * f(self.izz),
            ..*v
        }
    }
}

/// The factor `1 + p/100` of a change by `p` percent: the one place a
/// percentage becomes a parameter change.
///
/// ```
/// assert_eq!(flatloops_experiments::scenario::percent_factor(-50.0), 0.5);
/// ```
#[inline]
pub fn percent_factor(percent: f64) -> f64 {
    1.0 + percent / 100.0
}

/// One scenario file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scenario {
    /// Name, used for output file names (letters, digits, `-`, `_`).
    pub name: String,
    /// Free text.
    #[serde(default)]
    pub description: String,
    /// The vehicle.
    pub vehicle: VehicleSpec,
    /// The position reference.
    pub trajectory: Path,
    /// Attitude setpoints.
    #[serde(default)]
    pub attitude: Attitude,
    /// Initial error.
    #[serde(default)]
    pub initial_error: InitialError,
    /// Gains.
    pub gains: Gains,
    /// Timing.
    pub simulation: Simulation,
    /// Plant-vs-controller parameter differences.
    #[serde(default)]
    pub mismatch: Mismatch,
}

/// The largest vehicle parameters a scenario may give (a heavy-lift
/// multicopter is a few hundred kg; gravity within a few g of Earth's).
const VEHICLE_RANGES: [(&str, f64, f64, &str); 8] = [
    ("mass", 0.0, 1e4, "in (0, 1e4] kg"),
    ("gravity", 0.0, 100.0, "in (0, 100] m/s^2"),
    ("kx", 0.0, 1e4, "in [0, 1e4]"),
    ("ky", 0.0, 1e4, "in [0, 1e4]"),
    ("kz", 0.0, 1e4, "in [0, 1e4]"),
    ("ixx", 0.0, 1e4, "in (0, 1e4] kg m^2"),
    ("iyy", 0.0, 1e4, "in (0, 1e4] kg m^2"),
    ("izz", 0.0, 1e4, "in (0, 1e4] kg m^2"),
];

fn vehicle_field(v: &Vehicle, name: &str) -> f64 {
    match name {
        "mass" => v.mass,
        "gravity" => v.gravity,
        "kx" => v.kx,
        "ky" => v.ky,
        "kz" => v.kz,
        "ixx" => v.ixx,
        "iyy" => v.iyy,
        _ => v.izz,
    }
}

/// Checks a vehicle (the controller's, or the plant's after `[mismatch]`)
/// against [`VEHICLE_RANGES`]: drag coefficients may be 0, everything else
/// must be > 0. Returns the field, its value and what is allowed.
fn check_vehicle(v: &Vehicle) -> Result<(), (&'static str, f64, &'static str)> {
    for (name, lo, hi, allowed) in VEHICLE_RANGES {
        let x = vehicle_field(v, name);
        let above = if name.starts_with('k') {
            x >= lo
        } else {
            x > lo
        };
        if !(x.is_finite() && above && x <= hi) {
            return Err((name, x, allowed));
        }
    }
    Ok(())
}

/// The allowed `[mismatch]` percentage of a parameter: a drag coefficient
/// may drop to 0 (-100 %), the mass and inertias may not; none may grow
/// more than tenfold.
fn mismatch_range(name: &str) -> (f64, f64, &'static str) {
    if name.starts_with('k') {
        (-100.0, 1000.0, "in [-100, 1000] (percent)")
    } else {
        (-100.0, 1000.0, "in (-100, 1000] (percent)")
    }
}

/// How close a ratio must be to a whole number.
const WHOLE: f64 = 1e-6;

/// Most metric samples per flight (each is held in memory and is one CSV row).
pub const MAX_SAMPLES: usize = 1_000_000;

fn whole_multiple(ratio: f64) -> Option<usize> {
    let r = ratio.round();
    ((ratio - r).abs() <= WHOLE * ratio.max(1.0) && r >= 1.0).then_some(r as usize)
}

/// Checks a flight name (it names output files); on failure, the value
/// found and what is allowed.
pub fn check_name(name: &str) -> Result<(), (String, String)> {
    if name.is_empty()
        || !name
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || c == '-' || c == '_')
    {
        return Err((
            format!("{name:?}"),
            "non-empty, of letters, digits, '-' and '_'".to_string(),
        ));
    }
    crate::schema::files::check_flight_name_len(name)
        .map_err(|allowed| (format!("{} bytes long", name.len()), allowed))
}

impl Simulation {
    /// Checks the timing; on failure, the field (within `[simulation]`),
    /// the value found and what is allowed.
    pub fn check(&self) -> Result<(), (&'static str, String, &'static str)> {
        if !(self.step.is_finite() && self.step > 0.0) {
            return Err(("step", number(self.step), "finite and > 0"));
        }
        if !(self.duration.is_finite() && self.duration > 0.0) {
            return Err(("duration", number(self.duration), "finite and > 0"));
        }
        if whole_multiple(self.duration / self.step).is_none() {
            return Err((
                "duration",
                number(self.duration),
                "a whole number (>= 1) of steps",
            ));
        }
        if self.duration / self.step > 1e9 {
            return Err(("duration", number(self.duration), "at most 1e9 steps"));
        }
        if !(self.sample_interval.is_finite() && self.sample_interval > 0.0)
            || whole_multiple(self.sample_interval / self.step).is_none()
        {
            return Err((
                "sample_interval",
                number(self.sample_interval),
                "> 0 and a whole number of steps",
            ));
        }
        // The metrics are taken at t = kΔ, k = 0..N with NΔ the duration, and
        // every sample is kept in memory and written to the CSV.
        match whole_multiple(self.duration / self.sample_interval) {
            None => {
                return Err((
                    "sample_interval",
                    number(self.sample_interval),
                    "a whole fraction of the duration (duration = N·sample_interval, N >= 1)",
                ))
            }
            Some(n) if n > MAX_SAMPLES => {
                return Err((
                    "sample_interval",
                    number(self.sample_interval),
                    "at most 1000000 samples over the duration",
                ))
            }
            Some(_) => {}
        }
        if self.control == ControlMode::Held {
            let rate = self.control_rate.ok_or_else(|| {
                (
                    "control_rate",
                    "none".to_string(),
                    "given (Hz) when control = \"held\"",
                )
            })?;
            if !(rate.is_finite() && rate > 0.0)
                || whole_multiple(1.0 / (rate * self.step)).is_none()
            {
                return Err((
                    "control_rate",
                    number(rate),
                    "> 0 Hz with a period that is a whole number of steps",
                ));
            }
        }
        Ok(())
    }

    /// The flight's timing in steps (call after [`Simulation::check`]).
    pub fn timing(&self) -> Timing {
        let step_count = |x: f64| whole_multiple(x / self.step).unwrap_or(1);
        Timing {
            steps: step_count(self.duration),
            step: self.step,
            control: self.control,
            steps_per_update: match self.control {
                ControlMode::Continuous => 1,
                ControlMode::Held => step_count(1.0 / self.control_rate.unwrap_or(1.0 / self.step)),
            },
            steps_per_sample: step_count(self.sample_interval),
        }
    }
}

impl Scenario {
    /// Parses TOML text; `path` names the source in messages.
    pub fn from_toml(text: &str, path: &str) -> Result<Self, ScenarioError> {
        let s: Scenario = ScenarioError::parse(text, path)?;
        s.validate(path)?;
        Ok(s)
    }

    /// Reads and validates a scenario file.
    pub fn load(path: &std::path::Path) -> Result<Self, ScenarioError> {
        match RunFile::load(path)? {
            RunFile::Paper(s) => Ok(s),
            RunFile::FlexibleJoint(_) => Err(ScenarioError::Invalid {
                path: path.display().to_string(),
                field: "kind".into(),
                value: "\"flexible_joint\"".into(),
                allowed: "absent: a paper-form scenario is needed here".into(),
            }),
        }
    }

    /// The controller's vehicle (preset with overrides); a parameter with
    /// neither is a [`ScenarioError::Missing`] (`path` names the file).
    pub fn vehicle_in(&self, path: &str) -> Result<Vehicle, ScenarioError> {
        let v = &self.vehicle;
        let base = v.preset.map(Preset::vehicle);
        let pick = |name: &str, o: Option<f64>, b: Option<f64>| {
            o.or(b).ok_or_else(|| ScenarioError::Missing {
                path: path.to_string(),
                field: format!("vehicle.{name}"),
                hint: "give it, or a `preset`".to_string(),
            })
        };
        Ok(Vehicle {
            mass: pick("mass", v.mass, base.map(|b| b.mass))?,
            gravity: pick("gravity", v.gravity, base.map(|b| b.gravity))?,
            kx: pick("kx", v.kx, base.map(|b| b.kx))?,
            ky: pick("ky", v.ky, base.map(|b| b.ky))?,
            kz: pick("kz", v.kz, base.map(|b| b.kz))?,
            ixx: pick("ixx", v.ixx, base.map(|b| b.ixx))?,
            iyy: pick("iyy", v.iyy, base.map(|b| b.iyy))?,
            izz: pick("izz", v.izz, base.map(|b| b.izz))?,
        })
    }

    /// The controller's vehicle (preset with overrides), or `None` when a
    /// parameter has neither (see [`Scenario::vehicle_in`]).
    pub fn vehicle(&self) -> Option<Vehicle> {
        self.vehicle_in("").ok()
    }

    /// Checks every value; the error names the field, the value and what is allowed.
    pub fn validate(&self, path: &str) -> Result<(), ScenarioError> {
        let bad = |field: &str, value: String, allowed: &str| {
            ScenarioError::invalid(path, field, value, allowed)
        };
        check_name(&self.name).map_err(|(value, allowed)| bad("name", value, &allowed))?;
        let vehicle = self.vehicle_in(path)?;
        check_vehicle(&vehicle)
            .map_err(|(f, v, allowed)| bad(&format!("vehicle.{f}"), number(v), allowed))?;
        for (name, p) in self.mismatch.entries() {
            let (lo, hi, allowed) = mismatch_range(name);
            let ok = p.is_finite()
                && p <= hi
                && if name.starts_with('k') {
                    p >= lo
                } else {
                    p > lo
                };
            if !ok {
                return Err(bad(&format!("mismatch.{name}"), number(p), allowed));
            }
        }
        // The plant flies the controller's vehicle changed by `[mismatch]`:
        // it must be a vehicle too.
        let plant = self.mismatch.apply(&vehicle);
        check_vehicle(&plant).map_err(|(f, v, allowed)| {
            let p = self
                .mismatch
                .entries()
                .iter()
                .find(|(n, _)| *n == f)
                .map_or(0.0, |e| e.1);
            bad(
                &format!("vehicle.{f}"),
                format!(
                    "{} with mismatch.{f} = {} (the plant's {f} = {})",
                    number(vehicle_field(&vehicle, f)),
                    number(p),
                    number(v)
                ),
                &format!("{allowed}, for the controller's vehicle and the plant's alike"),
            )
        })?;
        self.trajectory.check().map_err(|(f, v)| {
            bad(
                &format!("trajectory.{f}"),
                number(v),
                flatloops::trajectory::Path::ALLOWED,
            )
        })?;
        for (axis, sig) in [
            ("roll", &self.attitude.roll),
            ("pitch", &self.attitude.pitch),
            ("yaw", &self.attitude.yaw),
        ] {
            sig.check().map_err(|(f, v)| {
                bad(
                    &format!("attitude.{axis}.{f}"),
                    number(v),
                    "finite (period > 0)",
                )
            })?;
        }
        let ie = &self.initial_error;
        for (name, arr, bound, allowed) in [
            ("position", ie.position, 1e3, "in [-1e3, 1e3] m"),
            ("attitude", ie.attitude, TAU, "in [-2pi, 2pi] rad"),
            ("velocity", ie.velocity, 1e3, "in [-1e3, 1e3] m/s"),
            ("rates", ie.rates, 1e3, "in [-1e3, 1e3] rad/s"),
        ] {
            for (i, v) in arr.iter().enumerate() {
                if !(v.is_finite() && v.abs() <= bound) {
                    return Err(bad(
                        &format!("initial_error.{name}[{i}]"),
                        number(*v),
                        allowed,
                    ));
                }
            }
        }
        for (name, k) in [("k1", self.gains.k1), ("k2", self.gains.k2)] {
            for (i, v) in k.iter().enumerate() {
                if !(v.is_finite() && *v > 0.0 && *v <= 1e6) {
                    return Err(bad(
                        &format!("gains.{name}[{i}]"),
                        number(*v),
                        "in (0, 1e6]",
                    ));
                }
            }
        }
        self.simulation
            .check()
            .map_err(|(f, v, allowed)| bad(&format!("simulation.{f}"), v, allowed))?;
        Ok(())
    }

    /// Builds the flight (call after [`Scenario::validate`]).
    pub fn flight(&self) -> Result<PaperFlight, ScenarioError> {
        let path = self.name.clone();
        let invalid = |field: &str, value: String, allowed: &str| {
            ScenarioError::invalid(&path, field, value, allowed)
        };
        let vehicle = self.vehicle_in(&path)?;
        let drag: DragModel = self.vehicle.drag_model;
        let model = PaperModel::new(vehicle, drag);
        let plant = PaperModel::new(self.mismatch.apply(&vehicle), drag);
        let controller = PaperController::new(
            model,
            Vector6::from(self.gains.k1),
            Vector6::from(self.gains.k2),
        )
        .map_err(|e| invalid("gains", format!("{e}"), "finite and > 0"))?;
        let ie = &self.initial_error;
        let mut err = State::zeros();
        for i in 0..3 {
            err[i] = ie.position[i];
            err[3 + i] = ie.attitude[i];
            err[6 + i] = ie.velocity[i];
            err[9 + i] = ie.rates[i];
        }
        Ok(PaperFlight {
            plant,
            controller,
            reference: PaperReference {
                path: self.trajectory,
                attitude: self.attitude,
            },
            initial_error: err,
            timing: self.simulation.timing(),
        })
    }
}

/// A file `flatloops run` flies: a paper-form scenario (no `kind`), or
/// another system named by its `kind`.
#[derive(Debug, Clone, PartialEq)]
pub enum RunFile {
    /// A paper-form scenario ([`Scenario`]).
    Paper(Scenario),
    /// `kind = "flexible_joint"`: the flexible-joint arm
    /// ([`crate::flexjoint`]).
    FlexibleJoint(crate::flexjoint::FlexScenario),
}

impl RunFile {
    /// Parses and validates TOML text; `path` names the source in messages.
    pub fn from_toml(text: &str, path: &str) -> Result<Self, ScenarioError> {
        let kind = toml::from_str::<toml::Table>(text)
            .ok()
            .and_then(|t| t.get("kind").cloned());
        match kind {
            None => Scenario::from_toml(text, path).map(RunFile::Paper),
            Some(toml::Value::String(k)) if k == "flexible_joint" => {
                crate::flexjoint::FlexScenario::from_toml(text, path).map(RunFile::FlexibleJoint)
            }
            Some(k) => Err(ScenarioError::Invalid {
                path: path.into(),
                field: "kind".into(),
                value: k.to_string(),
                allowed: "\"flexible_joint\", or absent for a paper-form scenario".into(),
            }),
        }
    }

    /// Reads and validates a file.
    pub fn load(path: &std::path::Path) -> Result<Self, ScenarioError> {
        let p = path.display().to_string();
        let text = crate::schema::files::read_input(path).map_err(|source| ScenarioError::Io {
            path: p.clone(),
            source,
        })?;
        Self::from_toml(&text, &p)
    }
}
