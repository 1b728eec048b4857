//! Every flight controller over the same flights and disturbances, in one
//! table.
//!
//! A [`CompareSpec`] (TOML, see `scenarios/compare.toml`) names a vehicle
//! preset, a drag model, the controllers, the flights (position paths with a
//! yaw signal and an optional initial offset) and the disturbances (plant
//! parameters that differ from the controllers' model by percentages: drag
//! coefficients as in the paper's Table III, mass, inertia). [`run_compare`]
//! flies every (flight, disturbance, controller) on the rigid-body truth
//! plant ([`flatloops_sim::plant`]), in parallel and deterministically (the order
//! and the bits of the result do not depend on the thread count), and
//! returns a [`CompareReport`]: one [`CompareRow`] per flight, rendered by
//! [`CompareReport::markdown`] and [`CompareReport::csv`] and written by
//! [`write_report`].
//!
//! ```toml
//! vehicle = "paper"              # "paper" or "crazyflie": model, airframe and gain presets
//! drag_model = "velocity"        # "position" (as the paper prints it) or "velocity"
//! controllers = ["flatness", "pid"]   # optional; default every controller of the registry
//! duration = 20.0                # s per flight
//! step = 0.001                   # RK4 step, s (optional)
//! control_period = 0.001         # controller period, a whole number of steps (optional)
//! actuation = "rotors"           # "rotors", "rotors_lag" or "wrench" (optional)
//!
//! [[flights]]
//! name = "helix"
//! path = { kind = "helix", center = [0.0, 0.0], semi_axes = [2.0, 2.0], period = 20.0, phase = 0.0, climb_rate = 0.1, start_height = 1.0 }
//! yaw = { kind = "constant", value = 0.0 }   # optional
//! initial_offset = [0.0, 0.0, 0.0]           # optional, m
//! initial_attitude = [0.0, 0.0, 0.0]         # optional, roll, pitch, yaw offsets, rad
//! initial_velocity = [0.0, 0.0, 0.0]         # optional, m/s
//!
//! [[disturbances]]
//! name = "ky+20%"
//! ky = 20.0                      # % change of the plant's Ky; also kx, kz, mass, inertia
//! ```
//!
//! ## Controller settings (optional)
//!
//! Instead of a list of names, `controllers` can be one table per
//! controller: the controllers with a table fly, in registry order, each
//! with its table's fields over its defaults for the vehicle (an empty table
//! flies the defaults; see [`crate::controllers`]). Unknown controllers or
//! fields and out-of-range values are errors naming the file, the table and
//! the field.
//!
//! ```toml
//! [controllers.flatness]
//! k_position = [3.0, 3.0, 2.0]   # 1/s
//! limits = { tilt_max = 0.6 }    # rad; the other limits keep their defaults
//!
//! [controllers.pid]              # the defaults
//! ```
//!
//! A `settings` key names a file of such tables ([`SettingsFile`], as
//! `flatloops tune` writes it), relative to the spec's folder; the flown
//! controllers take its tables, with the spec's own tables merged over them
//! (the spec's fields win). Its vehicle must be the spec's.
//!
//! ```toml
//! settings = "tuned/paper.toml"
//! controllers = ["flatness", "pid"]   # which controllers fly, as without it
//! ```
//!
//! ## Wind, faults, noise and estimate feedback (all optional)
//!
//! A disturbance may also change the rotors as built (`arm_length`,
//! `thrust_coefficient`, `torque_coefficient`, in %, rotor actuation only)
//! and add wind and a rotor fault ([`flatloops_sim::disturb`]). Top-level fields add
//! the feedback axis: every (flight, disturbance, controller) is flown once
//! per feedback source and seed, with the same seeds (turbulence and sensor
//! noise) for every feedback source and controller:
//!
//! ```toml
//! feedback = ["true", "ekf", "hinf"]   # what the controller sees: true, ekf, hinf, dkf (default ["true"])
//! seeds = [1, 2]                       # run seeds (default [0])
//!
//! [sensors]                            # flatloops_sim::sensors::SensorSettings (default perfect)
//! position_noise = [0.02, 0.02, 0.02]  # m, white, per axis; also attitude_noise, rate_noise
//! rate_hz = 100.0                      # measurement rate, sample and hold
//! delay_steps = 2                      # control delay, control steps
//!
//! [estimator]                          # flatloops_sim::estimate::EstimatorSettings (kind from feedback)
//! theta = 1.0                          # H-infinity attenuation parameter
//!
//! [[disturbances]]
//! name = "wind+fault"
//! arm_length = -5.0                    # % change of the rotors' arm length
//! wind = { constant = [3.0, 0.0, 0.0], gusts = [{ start = 5.0, duration = 2.0, amplitude = [0.0, 3.0, 0.0] }], dryden = { altitude = 10.0, w20 = 7.7, airspeed = 3.0 } }
//! rotor_fault = { rotor = 1, fraction = 0.2, time = 8.0 }
//! ```
//!
//! With any of `feedback`, `seeds`, `sensors` or `estimator` given, the
//! tables gain the columns feedback, seed and the RMS position error of the
//! estimate; without them the comparison is exactly the plain one.
//!
//! ## Metrics (per flight, over every integration step)
//!
//! Position RMSE and maximum of |p − p_r|; attitude RMSE and maximum of the
//! angle between the attitude and the reference's flat-output attitude (ZYX
//! yaw, the paper's convention; the baselines construct their heading as Lee
//! et al. do, which differs from it by a second-order amount at large
//! tilt); peak thrust and peak |τ| per axis of the wrench actually applied;
//! control effort ∫U1² dt and ∫|τ|² dt; time any rotor saturated, time the
//! controller clamped thrust or tilt; the largest tilt flown. A flight is
//! **ok** when it completed, stayed finite, and its tilt stayed within the
//! controllers' tilt limit (45°) plus 5°.

mod cell;
mod table;

pub use cell::{Cell, Log};
pub(crate) use table::csv_field;

use crate::controllers::{ControllerTables, TableError};
use crate::scenario::{percent_factor, Mismatch};
use crate::schema::atomic::write_atomic_named;
use crate::schema::{files, write_atomic};
use flatloops::control::{AnyController, ControllerSettings, CONTROLLER_NAMES};
use flatloops::params::Preset;
use flatloops::quadrotor::mixer::Airframe;
use flatloops::trajectory::{Path, Signal};
use flatloops::{DragModel, Vehicle};
use flatloops_sim::disturb::{DisturbError, DisturbSettings, Feedback, RotorFault};
use flatloops_sim::estimate::{EstimateError, EstimatorSettings};
use flatloops_sim::plant::realizable::Flight;
use flatloops_sim::plant::rigid::RotorTruth;
use flatloops_sim::sensors::SensorSettings;
use flatloops_sim::setting::SettingError;
use flatloops_sim::wind::WindSettings;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::path::PathBuf;

/// The tilt limit every controller uses by default \[rad\] (45°).
pub const TILT_LIMIT: f64 = core::f64::consts::FRAC_PI_4;
/// Margin above [`TILT_LIMIT`] a flight may reach and still be "ok" \[rad\] (5°).
pub const TILT_MARGIN: f64 = 5.0 * core::f64::consts::PI / 180.0;

/// Which controllers a comparison flies and with which settings: the
/// `controllers` key of a spec.
///
/// * absent: every controller of the registry, with its defaults;
/// * a list of names (`controllers = ["flatness", "pid"]`): those, with
///   their defaults;
/// * tables (`[controllers.flatness]` `k_position = [3.0, 3.0, 3.0]`):
///   the controllers that have a table, in registry order, each table
///   merged over that controller's defaults for the spec's vehicle (an empty
///   table flies the defaults); see [`crate::controllers`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum ControllerChoice {
    /// Names, with their defaults.
    Names(Vec<String>),
    /// Settings tables by controller name.
    Tables(ControllerTables),
}

/// The rotor airframe of a vehicle preset.
pub fn airframe(preset: Preset) -> Airframe {
    match preset {
        Preset::Paper => Airframe::paper(),
        Preset::Crazyflie => Airframe::crazyflie(),
    }
}

/// Controller `name` of `spec` with its settings
/// ([`CompareSpec::controller_settings`]), on the nominal model of the spec's
/// vehicle and drag model.
pub fn build(spec: &CompareSpec, name: &str) -> Result<AnyController, CompareError> {
    spec.controller_settings(name)?
        .build(spec.vehicle.vehicle(), spec.drag_model)
        .map_err(|e| CompareError::Controller {
            controller: name.to_string(),
            message: e.to_string(),
        })
}

/// How commands reach the body.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ActuationSpec {
    /// Through the preset airframe's four rotors with their thrust limits.
    #[default]
    Rotors,
    /// As `rotors`, with the first-order motor lag.
    RotorsLag,
    /// The commanded wrench acts exactly (no rotor limits).
    Wrench,
}

/// The largest initial roll or pitch offset \[rad\]: π/2 − 0.01 (89.4°),
/// short of the Euler angles' singularity at ±π/2.
pub const ATTITUDE_OFFSET_MAX: f64 = core::f64::consts::FRAC_PI_2 - 0.01;

/// One flight: a path, a yaw signal and the initial state's offsets from
/// the reference's (position, attitude, velocity).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FlightSpec {
    /// Row label, unique and non-empty.
    pub name: String,
    /// Position reference.
    pub path: Path,
    /// Yaw reference (default constant 0).
    #[serde(default)]
    pub yaw: Signal,
    /// Offset of the initial position from the reference's \[m\] (default 0).
    #[serde(default)]
    pub initial_offset: [f64; 3],
    /// Offset of the initial attitude from the reference's, as ZYX Euler
    /// angles (roll, pitch, yaw) of a rotation applied in the body frame
    /// \[rad\] (default 0): the initial attitude is `q_ref · q(roll, pitch,
    /// yaw)`, so on a level reference with zero yaw the initial Euler angles
    /// are the offsets. Roll and pitch within ±[`ATTITUDE_OFFSET_MAX`], yaw
    /// within ±π.
    #[serde(default, skip_serializing_if = "is_zero3")]
    pub initial_attitude: [f64; 3],
    /// Offset of the initial velocity from the reference's, inertial frame
    /// \[m/s\] (default 0), each within ±100.
    #[serde(default, skip_serializing_if = "is_zero3")]
    pub initial_velocity: [f64; 3],
}

fn is_zero3(v: &[f64; 3]) -> bool {
    *v == [0.0; 3]
}

/// One disturbance: the plant's parameters differ from the controllers'
/// model by these percentages (0 = exact model).
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DisturbanceSpec {
    /// Row label, unique and non-empty.
    pub name: String,
    /// % change of Kx, in [−100, 500].
    #[serde(default)]
    pub kx: f64,
    /// % change of Ky, in [−100, 500] (the paper's Table III varies this).
    #[serde(default)]
    pub ky: f64,
    /// % change of Kz, in [−100, 500].
    #[serde(default)]
    pub kz: f64,
    /// % change of the mass, in [−50, 100].
    #[serde(default)]
    pub mass: f64,
    /// % change of Ixx, Iyy and Izz together, in [−50, 100].
    #[serde(default)]
    pub inertia: f64,
    /// % change of the rotors' arm length, in [−50, 100] (rotor actuation).
    #[serde(default, skip_serializing_if = "is_zero")]
    pub arm_length: f64,
    /// % change of the rotors' thrust coefficient k_f, in [−50, 100].
    #[serde(default, skip_serializing_if = "is_zero")]
    pub thrust_coefficient: f64,
    /// % change of the rotors' torque coefficient k_m, in [−50, 100].
    #[serde(default, skip_serializing_if = "is_zero")]
    pub torque_coefficient: f64,
    /// Wind acting on the plant (default calm).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub wind: Option<WindSettings>,
    /// A rotor fault (rotor actuation).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rotor_fault: Option<RotorFault>,
}

fn is_zero(v: &f64) -> bool {
    *v == 0.0
}

impl DisturbanceSpec {
    /// The plant's vehicle: `nominal` with the percentages applied.
    pub fn apply(&self, nominal: &Vehicle) -> Vehicle {
        Mismatch {
            mass: self.mass,
            kx: self.kx,
            ky: self.ky,
            kz: self.kz,
            ixx: self.inertia,
            iyy: self.inertia,
            izz: self.inertia,
        }
        .apply(nominal)
    }

    /// The rotors as built, if this disturbance changes them: `nominal` with
    /// the arm-length and coefficient percentages applied, all healthy.
    pub fn rotor_truth(&self, nominal: &Airframe) -> Option<RotorTruth> {
        if self.arm_length == 0.0
            && self.thrust_coefficient == 0.0
            && self.torque_coefficient == 0.0
        {
            return None;
        }
        let f = percent_factor;
        Some(RotorTruth {
            airframe: Airframe {
                arm_length: nominal.arm_length * f(self.arm_length),
                thrust_coefficient: nominal.thrust_coefficient * f(self.thrust_coefficient),
                torque_coefficient: nominal.torque_coefficient * f(self.torque_coefficient),
                ..*nominal
            },
            efficiency: [1.0; 4],
        })
    }
}

pub(crate) fn default_step() -> f64 {
    1e-3
}

/// A comparison: see the module documentation for the file format.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CompareSpec {
    /// Vehicle preset (model, airframe, gains).
    pub vehicle: Preset,
    /// Drag model of the plant and of the model-based controllers.
    pub drag_model: DragModel,
    /// Controllers to fly and their settings (default every controller of
    /// the registry with its defaults).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub controllers: Option<ControllerChoice>,
    /// A settings file ([`SettingsFile`], as `flatloops tune` writes it),
    /// relative to the spec's folder: its tables set the flown controllers'
    /// settings under the spec's own tables. [`CompareSpec::from_toml`]
    /// reads it into `controllers`, so a parsed spec holds `None` here.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub settings: Option<String>,
    /// Duration of every flight \[s\], in (0, 3600].
    pub duration: f64,
    /// RK4 step \[s\], in (0, 0.01] (default 0.001).
    #[serde(default = "default_step")]
    pub step: f64,
    /// Control period \[s\], a whole multiple of `step`, ≤ 0.1 (default 0.001).
    #[serde(default = "default_step")]
    pub control_period: f64,
    /// How commands reach the body (default `rotors`).
    #[serde(default)]
    pub actuation: ActuationSpec,
    /// The flights, at least one.
    pub flights: Vec<FlightSpec>,
    /// The disturbances, at least one.
    pub disturbances: Vec<DisturbanceSpec>,
    /// What the controllers see, no repeats (default the true state only).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub feedback: Option<Vec<Feedback>>,
    /// Run seeds, no repeats (default `[0]`): every cell is flown once per seed.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub seeds: Option<Vec<u64>>,
    /// Sensor noise, bias, rate and control delay (default perfect).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sensors: Option<SensorSettings>,
    /// Filter tuning for the `ekf` and `hinf` feedback (default
    /// [`EstimatorSettings::default`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub estimator: Option<EstimatorSettings>,
}

/// A comparison could not be read, is invalid, or could not be set up.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum CompareError {
    /// The TOML did not parse or has unknown or missing fields.
    #[error("{path}: {message}")]
    Parse {
        /// The file (or a label for a string).
        path: String,
        /// The parser's message, with line and column.
        message: String,
    },
    /// The file could not be read.
    #[error("{path}: {message}")]
    Io {
        /// The file.
        path: String,
        /// The cause.
        message: String,
    },
    /// A field is out of its allowed range.
    #[error("{}`{field}` = {value} is out of range (allowed: {allowed})", file_prefix(.path))]
    Invalid {
        /// The file (empty when the spec was not read from one).
        path: String,
        /// The field's path in the spec, e.g. `flights[1].path.period`.
        field: String,
        /// The value as written.
        value: String,
        /// The allowed range.
        allowed: &'static str,
    },
    /// A controller rejected its settings.
    #[error("controller `{controller}`: {message}")]
    Controller {
        /// Which controller.
        controller: String,
        /// Its settings error.
        message: String,
    },
    /// A `[controllers.<name>]` table names no controller, holds an unknown
    /// field, or a value out of range.
    #[error("{path}: {error}")]
    Settings {
        /// The file (empty when the spec was not read from one).
        path: String,
        /// The table, the field and what is allowed.
        error: TableError,
    },
    /// The plant or the runner rejected a parameter.
    #[error("flight setup: {0}")]
    Setup(String),
}

impl CompareError {
    /// The same error naming the file `path` it was found in (settings and
    /// range errors; the others name their file already).
    pub fn in_file(self, path: &str) -> Self {
        match self {
            CompareError::Settings { error, .. } => CompareError::Settings {
                path: path.to_string(),
                error,
            },
            CompareError::Invalid {
                field,
                value,
                allowed,
                ..
            } => CompareError::Invalid {
                path: path.to_string(),
                field,
                value,
                allowed,
            },
            e => e,
        }
    }
}

/// A range error of field `field` (the file is named by the caller).
pub(crate) fn invalid(
    field: impl Into<String>,
    value: impl flatloops_sim::setting::Shown,
    allowed: &'static str,
) -> CompareError {
    CompareError::Invalid {
        path: String::new(),
        field: field.into(),
        value: value.shown(),
        allowed,
    }
}

/// A range error of field `field` when `name` is one of the `earlier`
/// names (a flight's or disturbance's name names its output files).
fn unique_name<'a>(
    field: String,
    name: &str,
    mut earlier: impl Iterator<Item = &'a str>,
    allowed: &'static str,
) -> Result<(), CompareError> {
    if earlier.any(|g| g == name) {
        return Err(invalid(field, name, allowed));
    }
    Ok(())
}

/// The text of the input file `path` and its label for messages.
pub(crate) fn read_labelled(path: &std::path::Path) -> Result<(String, String), CompareError> {
    let label = path.display().to_string();
    let text = crate::schema::files::read_input(path).map_err(|e| CompareError::Io {
        path: label.clone(),
        message: e.to_string(),
    })?;
    Ok((text, label))
}

fn file_prefix(path: &str) -> String {
    if path.is_empty() {
        String::new()
    } else {
        format!("{path}: ")
    }
}

impl CompareSpec {
    /// Parses a spec from TOML text (`path` labels messages, and its folder
    /// is where a `settings` file is looked for) and validates it.
    pub fn from_toml(text: &str, path: &str) -> Result<Self, CompareError> {
        let mut spec: CompareSpec = toml::from_str(text).map_err(|e| CompareError::Parse {
            path: path.to_string(),
            message: e.to_string(),
        })?;
        if let Some(rel) = spec.settings.take() {
            spec.include_settings(path, &rel)?;
        }
        spec.validate().map_err(|e| e.in_file(path))?;
        Ok(spec)
    }

    /// Reads the settings file `rel` (relative to the folder of the spec
    /// file `path`) into `controllers`: every flown controller gets a table,
    /// the file's (if it has one) with the spec's own table merged over it.
    fn include_settings(&mut self, path: &str, rel: &str) -> Result<(), CompareError> {
        let file = std::path::Path::new(path)
            .parent()
            .unwrap_or(std::path::Path::new(""))
            .join(rel);
        let included = SettingsFile::load(&file)?;
        if included.vehicle != self.vehicle {
            return Err(CompareError::Invalid {
                path: path.to_string(),
                field: "settings".into(),
                value: format!("{rel:?} (for vehicle {})", included.vehicle.name()),
                allowed: "a settings file written for the spec's vehicle",
            });
        }
        // Which controllers fly is decided before the tables are filled in.
        if let Some(ControllerChoice::Names(names)) = &self.controllers {
            for n in names {
                crate::controllers::controller_name(n).map_err(|error| CompareError::Settings {
                    path: path.to_string(),
                    error,
                })?;
            }
        }
        let mut tables = ControllerTables::new();
        for name in self.controller_names() {
            let mut t = included.controllers.get(name).cloned().unwrap_or_default();
            if let Some(own) = self.controller_table(name) {
                crate::controllers::overlay(&mut t, own);
            }
            tables.insert(name.to_string(), t);
        }
        self.controllers = Some(ControllerChoice::Tables(tables));
        Ok(())
    }

    /// The controllers flown, in table order: those of `controllers`
    /// (every controller of the registry when it is absent). Call on a
    /// validated spec (a name not in the registry is left out).
    pub fn controller_names(&self) -> Vec<&'static str> {
        match &self.controllers {
            None => CONTROLLER_NAMES.to_vec(),
            Some(ControllerChoice::Names(names)) => names
                .iter()
                .filter_map(|n| crate::controllers::controller_name(n).ok())
                .collect(),
            Some(ControllerChoice::Tables(t)) => CONTROLLER_NAMES
                .iter()
                .copied()
                .filter(|n| t.contains_key(*n))
                .collect(),
        }
    }

    /// The settings table the spec gives controller `name`, if any.
    pub fn controller_table(&self, name: &str) -> Option<&toml::Table> {
        match &self.controllers {
            Some(ControllerChoice::Tables(t)) => t.get(name),
            _ => None,
        }
    }

    /// The settings controller `name` flies with: its table merged over
    /// its defaults for the spec's vehicle ([`crate::controllers::resolve`]).
    pub fn controller_settings(&self, name: &str) -> Result<ControllerSettings, CompareError> {
        crate::controllers::resolve(name, &self.vehicle.vehicle(), self.controller_table(name))
            .map_err(|error| CompareError::Settings {
                path: String::new(),
                error,
            })
    }

    /// Reads, parses and validates a spec file.
    pub fn load(path: &std::path::Path) -> Result<Self, CompareError> {
        let (text, label) = read_labelled(path)?;
        Self::from_toml(&text, &label)
    }

    /// Whether the feedback axis is on (any of `feedback`, `seeds`,
    /// `sensors`, `estimator` given): the tables then show feedback, seed and
    /// the estimate's error.
    pub fn extended(&self) -> bool {
        self.feedback.is_some()
            || self.seeds.is_some()
            || self.sensors.is_some()
            || self.estimator.is_some()
    }

    /// The feedback sources flown (default `[true]`).
    pub fn feedback_axis(&self) -> Vec<Feedback> {
        self.feedback
            .clone()
            .unwrap_or_else(|| vec![Feedback::True])
    }

    /// The seeds flown (default `[0]`).
    pub fn seed_axis(&self) -> Vec<u64> {
        self.seeds.clone().unwrap_or_else(|| vec![0])
    }

    /// The disturbance settings of one cell: the disturbance's wind and fault,
    /// the spec's sensors and estimator, `feedback` and `seed`.
    pub fn disturb_settings(
        &self,
        d: &DisturbanceSpec,
        feedback: Feedback,
        seed: u64,
    ) -> DisturbSettings {
        DisturbSettings {
            seed,
            wind: d.wind.clone().unwrap_or_default(),
            sensors: self.sensors.unwrap_or_default(),
            feedback,
            estimator: self.estimator.unwrap_or_default(),
            rotor_fault: d.rotor_fault,
        }
    }

    /// The default comparison shipped as `scenarios/compare.toml`.
    pub fn default_spec() -> Self {
        Self::from_toml(DEFAULT_SPEC, "scenarios/compare.toml")
            .expect("the shipped compare.toml is valid (tested)")
    }

    /// Checks every field; the error names the field, its value and the
    /// allowed range.
    pub fn validate(&self) -> Result<(), CompareError> {
        let settings = |error| CompareError::Settings {
            path: String::new(),
            error,
        };
        match &self.controllers {
            None => {}
            Some(ControllerChoice::Names(names)) => {
                if names.is_empty() {
                    return Err(invalid("controllers", "[]", "at least one controller"));
                }
                for (i, c) in names.iter().enumerate() {
                    crate::controllers::controller_name(c).map_err(settings)?;
                    if names[..i].contains(c) {
                        return Err(invalid(
                            format!("controllers[{i}]"),
                            c,
                            "each controller at most once",
                        ));
                    }
                }
            }
            Some(ControllerChoice::Tables(t)) => {
                if t.is_empty() {
                    return Err(invalid("controllers", "{}", "at least one controller"));
                }
                for name in t.keys() {
                    self.controller_settings(name)?;
                }
            }
        }
        if !(self.duration.is_finite() && self.duration > 0.0 && self.duration <= 3600.0) {
            return Err(invalid("duration", self.duration, "in (0, 3600] s"));
        }
        if !(self.step.is_finite() && self.step >= 1e-6 && self.step <= 0.01) {
            return Err(invalid("step", self.step, "in [1e-6, 0.01] s"));
        }
        let steps = (self.duration / self.step).round();
        if (steps * self.step - self.duration).abs() > 1e-9 * self.duration || steps > 1e8 {
            return Err(invalid(
                "duration",
                self.duration,
                "a whole number of steps, at most 1e8 of them",
            ));
        }
        let n = (self.control_period / self.step).round();
        if !(self.control_period.is_finite()
            && self.control_period <= 0.1
            && n >= 1.0
            && (n * self.step - self.control_period).abs() <= 1e-9 * self.control_period)
        {
            return Err(invalid(
                "control_period",
                self.control_period,
                "a whole multiple of step, <= 0.1 s",
            ));
        }
        if self.flights.is_empty() {
            return Err(invalid("flights", "[]", "at least one flight"));
        }
        for (i, f) in self.flights.iter().enumerate() {
            if f.name.trim().is_empty() || f.name.starts_with('.') || f.name.contains(['/', '\\']) {
                return Err(invalid(
                    format!("flights[{i}].name"),
                    format!("{:?}", f.name),
                    "a non-empty name without '/' or '\\', not starting with '.'",
                ));
            }
            unique_name(
                format!("flights[{i}].name"),
                &f.name,
                self.flights[..i].iter().map(|g| g.name.as_str()),
                "a name not used by another flight",
            )?;
            if let Err((field, value)) = f.path.check() {
                return Err(invalid(
                    format!("flights[{i}].path.{field}"),
                    value,
                    flatloops::trajectory::Path::ALLOWED,
                ));
            }
            if let Err((field, value)) = f.yaw.check() {
                return Err(invalid(
                    format!("flights[{i}].yaw.{field}"),
                    value,
                    "finite; period > 0",
                ));
            }
            for k in 0..3 {
                let v = f.initial_offset[k];
                if !(v.is_finite() && v.abs() <= 100.0) {
                    return Err(invalid(
                        format!("flights[{i}].initial_offset[{k}]"),
                        v,
                        "in [-100, 100] m",
                    ));
                }
                let v = f.initial_velocity[k];
                if !(v.is_finite() && v.abs() <= 100.0) {
                    return Err(invalid(
                        format!("flights[{i}].initial_velocity[{k}]"),
                        v,
                        "in [-100, 100] m/s",
                    ));
                }
                let (v, max, allowed) = match k {
                    2 => (
                        f.initial_attitude[k],
                        core::f64::consts::PI,
                        "in [-pi, pi] rad (yaw)",
                    ),
                    _ => (
                        f.initial_attitude[k],
                        ATTITUDE_OFFSET_MAX,
                        "in [-(pi/2 - 0.01), pi/2 - 0.01] rad (roll and pitch, short of the Euler singularity)",
                    ),
                };
                if !(v.is_finite() && v.abs() <= max) {
                    return Err(invalid(
                        format!("flights[{i}].initial_attitude[{k}]"),
                        v,
                        allowed,
                    ));
                }
            }
        }
        if self.disturbances.is_empty() {
            return Err(invalid("disturbances", "[]", "at least one disturbance"));
        }
        for (i, d) in self.disturbances.iter().enumerate() {
            if d.name.trim().is_empty() {
                return Err(invalid(
                    format!("disturbances[{i}].name"),
                    "\"\"",
                    "a non-empty name",
                ));
            }
            unique_name(
                format!("disturbances[{i}].name"),
                &d.name,
                self.disturbances[..i].iter().map(|g| g.name.as_str()),
                "a name not used by another disturbance",
            )?;
            for (field, v, lo, hi, allowed) in [
                ("kx", d.kx, -100.0, 500.0, "in [-100, 500] %"),
                ("ky", d.ky, -100.0, 500.0, "in [-100, 500] %"),
                ("kz", d.kz, -100.0, 500.0, "in [-100, 500] %"),
                ("mass", d.mass, -50.0, 100.0, "in [-50, 100] %"),
                ("inertia", d.inertia, -50.0, 100.0, "in [-50, 100] %"),
                ("arm_length", d.arm_length, -50.0, 100.0, "in [-50, 100] %"),
                (
                    "thrust_coefficient",
                    d.thrust_coefficient,
                    -50.0,
                    100.0,
                    "in [-50, 100] %",
                ),
                (
                    "torque_coefficient",
                    d.torque_coefficient,
                    -50.0,
                    100.0,
                    "in [-50, 100] %",
                ),
            ] {
                if !(v.is_finite() && v >= lo && v <= hi) {
                    return Err(invalid(format!("disturbances[{i}].{field}"), v, allowed));
                }
            }
            let rotors = self.actuation != ActuationSpec::Wrench;
            if !rotors && d.rotor_truth(&airframe(self.vehicle)).is_some() {
                return Err(invalid(
                    format!("disturbances[{i}].arm_length"),
                    d.arm_length,
                    "0 unless actuation is through rotors (rotor parameters need rotors)",
                ));
            }
            if let Some(w) = &d.wind {
                w.validate().map_err(|e| CompareError::Invalid {
                    path: String::new(),
                    field: format!("disturbances[{i}].wind.{}", e.field),
                    value: e.value,
                    allowed: e.allowed,
                })?;
            }
            if let Some(f) = &d.rotor_fault {
                if let Err(DisturbError::Setting(SettingError {
                    field,
                    value,
                    allowed,
                    ..
                })) = f.validate()
                {
                    return Err(invalid(
                        format!("disturbances[{i}].{field}"),
                        value,
                        allowed,
                    ));
                }
                if !rotors {
                    return Err(invalid(
                        format!("disturbances[{i}].rotor_fault"),
                        "set",
                        "only with actuation through rotors",
                    ));
                }
            }
        }
        if let Some(fb) = &self.feedback {
            if fb.is_empty() {
                return Err(invalid(
                    "feedback",
                    "[]",
                    "at least one of true, ekf, hinf, dkf",
                ));
            }
            for (i, f) in fb.iter().enumerate() {
                if fb[..i].contains(f) {
                    return Err(invalid(
                        format!("feedback[{i}]"),
                        f.name(),
                        "each feedback source at most once",
                    ));
                }
            }
        }
        if let Some(seeds) = &self.seeds {
            if seeds.is_empty() || seeds.len() > 10_000 {
                return Err(invalid("seeds", "[]", "1 to 10000 seeds"));
            }
            for (i, s) in seeds.iter().enumerate() {
                if seeds[..i].contains(s) {
                    return Err(invalid(format!("seeds[{i}]"), s, "each seed at most once"));
                }
            }
        }
        if let Some(sn) = &self.sensors {
            let sensor = |e: flatloops_sim::sensors::SensorError| CompareError::Invalid {
                path: String::new(),
                field: format!("sensors.{}", e.field),
                value: e.value,
                allowed: e.allowed,
            };
            sn.validate().map_err(sensor)?;
            sn.period_steps(self.control_period).map_err(sensor)?;
            if let Some(suite) = &sn.suite {
                suite
                    .resolve()
                    .timing(self.control_period)
                    .map_err(sensor)?;
                let filtered = self.feedback_axis().iter().any(|f| f.estimator().is_some());
                if filtered && self.estimator.and_then(|e| e.disturbance).is_none() {
                    return Err(invalid(
                        "estimator.disturbance".to_string(),
                        "none",
                        "set with [sensors.suite]: the filter on the vehicle's sensors carries the force and torque states",
                    ));
                }
            }
        }
        if let Some(es) = &self.estimator {
            // Once per filter on the feedback axis (the kind comes from
            // it), once as given if no filter flies.
            let mut kinds: Vec<_> = self
                .feedback_axis()
                .into_iter()
                .filter_map(Feedback::estimator)
                .collect();
            if kinds.is_empty() {
                kinds.push(es.kind);
            }
            for kind in kinds {
                let es = EstimatorSettings { kind, ..*es };
                if let Err(EstimateError::Setting(SettingError {
                    field,
                    value,
                    allowed,
                    ..
                })) = es.validate()
                {
                    return Err(invalid(format!("estimator.{field}"), value, allowed));
                }
            }
        }
        Ok(())
    }
}

/// A file of controller settings tables for one vehicle: what `flatloops
/// tune` writes as `tuned.toml`, and what the `settings` key of a compare
/// spec reads.
///
/// ```toml
/// vehicle = "paper"
///
/// [controllers.flatness]
/// k_position = [2.5, 2.5, 2.5]
/// ```
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SettingsFile {
    /// The vehicle preset the settings are for.
    pub vehicle: Preset,
    /// The settings tables by controller name (fields over the vehicle's defaults).
    pub controllers: ControllerTables,
}

impl SettingsFile {
    /// Parses `text` (`path` labels messages) and checks every table
    /// against the registry and the settings' ranges.
    pub fn from_toml(text: &str, path: &str) -> Result<Self, CompareError> {
        let file: SettingsFile = toml::from_str(text).map_err(|e| CompareError::Parse {
            path: path.to_string(),
            message: e.to_string(),
        })?;
        for (name, t) in &file.controllers {
            crate::controllers::resolve(name, &file.vehicle.vehicle(), Some(t)).map_err(
                |error| CompareError::Settings {
                    path: path.to_string(),
                    error,
                },
            )?;
        }
        Ok(file)
    }

    /// Reads and checks a settings file.
    pub fn load(path: &std::path::Path) -> Result<Self, CompareError> {
        let (text, label) = read_labelled(path)?;
        Self::from_toml(&text, &label)
    }

    /// The file as TOML text, after `header` (comment lines, each with its `#`).
    pub fn to_toml(&self, header: &str) -> String {
        let body = toml::to_string(self).expect("a settings file serializes");
        format!("{header}{body}")
    }
}

/// The spec shipped as `scenarios/compare.toml`.
pub const DEFAULT_SPEC: &str = include_str!("../../../../scenarios/compare.toml");

/// The spec shipped as `scenarios/compare_noise.toml`: true state vs EKF vs
/// H∞ KF feedback under sensor noise, wind and a rotor fault.
pub const NOISE_SPEC: &str = include_str!("../../../../scenarios/compare_noise.toml");

/// One flown (flight, disturbance, controller).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CompareRow {
    /// Flight name.
    pub flight: String,
    /// Disturbance name.
    pub disturbance: String,
    /// Controller name.
    pub controller: String,
    /// RMS position error \[m\].
    pub position_rmse: f64,
    /// Largest position error \[m\].
    pub position_max: f64,
    /// RMS attitude error \[rad\].
    pub attitude_rmse: f64,
    /// Largest attitude error \[rad\].
    pub attitude_max: f64,
    /// Peak applied thrust \[N\].
    pub peak_thrust: f64,
    /// Peak applied |τ| per body axis \[N·m\].
    pub peak_torque: [f64; 3],
    /// ∫U1² dt \[N²·s\].
    pub thrust_effort: f64,
    /// ∫|τ|² dt \[N²·m²·s\].
    pub torque_effort: f64,
    /// Time any rotor was saturated \[s\].
    pub saturation_time: f64,
    /// Time the controller clamped its thrust \[s\].
    pub thrust_limited_time: f64,
    /// Time the controller clamped its tilt \[s\].
    pub tilt_limited_time: f64,
    /// Largest tilt of the body z axis from vertical \[rad\] (logged samples).
    pub max_tilt: f64,
    /// Time flown \[s\] (less than the duration if the flight stopped).
    pub flown: f64,
    /// Flown to the end.
    pub completed: bool,
    /// Every state and command stayed finite.
    pub finite: bool,
    /// Completed, finite and within the tilt limit plus margin.
    pub ok: bool,
    /// What the controller saw (`true`, `ekf`, `hinf`, `dkf`).
    pub feedback: String,
    /// The run's seed (turbulence and sensor noise).
    pub seed: u64,
    /// RMS of |p̂ − p| of the estimate the controller saw \[m\] (0 on the true state).
    pub estimate_rmse: f64,
    /// Why the flight is no result, if it is not: when it stopped, why,
    /// and the state there (or which metric went non-finite).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub stop: Option<String>,
}

impl CompareRow {
    /// The row's numeric results by column name (angles in rad).
    pub fn metrics(&self) -> [(&'static str, f64); 16] {
        [
            ("position_rmse", self.position_rmse),
            ("position_max", self.position_max),
            ("attitude_rmse", self.attitude_rmse),
            ("attitude_max", self.attitude_max),
            ("peak_thrust", self.peak_thrust),
            ("peak_torque_x", self.peak_torque[0]),
            ("peak_torque_y", self.peak_torque[1]),
            ("peak_torque_z", self.peak_torque[2]),
            ("thrust_effort", self.thrust_effort),
            ("torque_effort", self.torque_effort),
            ("saturation_time", self.saturation_time),
            ("thrust_limited_time", self.thrust_limited_time),
            ("tilt_limited_time", self.tilt_limited_time),
            ("max_tilt", self.max_tilt),
            ("flown", self.flown),
            ("estimate_rmse", self.estimate_rmse),
        ]
    }
}

/// The result of [`run_compare`]: one row per flight, in the order
/// flights × disturbances × controllers of the spec.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CompareReport {
    /// The spec that was flown.
    pub spec: CompareSpec,
    /// The rows.
    pub rows: Vec<CompareRow>,
}

/// Flies the whole comparison (in parallel with rayon; deterministic).
pub fn run_compare(spec: &CompareSpec) -> Result<CompareReport, CompareError> {
    run_compare_writing(spec, None)
}

/// [`run_compare`], writing each flight's time series into
/// `DIR/flights/<name>.csv` and its summary, with the controller settings
/// it flew with, into `DIR/flights/<name>.json` ([`Cell::summary_json`]) as
/// it ends when `series` is `Some(DIR)` (names from [`Cell::series_name`]).
pub fn run_compare_writing(
    spec: &CompareSpec,
    series: Option<&std::path::Path>,
) -> Result<CompareReport, CompareError> {
    let rows = fly_cells(spec, Log::Samples, None, |index, cell, flight, _| {
        let row = cell.row(&flight, Log::Samples);
        if let Some(dir) = series {
            let name = cell.series_name(index);
            let csv = files::flight_csv(dir, &name);
            let json = files::flight_json(dir, &name);
            for (path, text) in [
                (&csv, cell.series_csv(&flight)),
                (&json, cell.summary_json(&row)),
            ] {
                write_atomic(path, text.as_bytes()).map_err(|e| CompareError::Io {
                    path: path.display().to_string(),
                    message: e.to_string(),
                })?;
            }
        }
        Ok(row)
    })?;
    Ok(CompareReport {
        spec: spec.clone(),
        rows,
    })
}

/// Progress of [`fly_cells`]: called with (cells flown, cells in all)
/// after each cell, from the worker threads.
pub type CellProgress<'a> = &'a (dyn Fn(usize, usize) + Sync);

/// Flies every cell of `spec` (flights × disturbances × controllers ×
/// feedback sources × seeds, in that order) with `log`, in parallel, and
/// returns `each(index, cell, flight, controller)` of every cell in that
/// order (deterministic: neither order nor bits depend on the thread
/// count). The spec is validated and every controller built before anything
/// is flown.
pub fn fly_cells<T: Send>(
    spec: &CompareSpec,
    log: Log,
    progress: Option<CellProgress<'_>>,
    each: impl Fn(usize, &Cell<'_>, Flight, AnyController) -> Result<T, CompareError> + Sync,
) -> Result<Vec<T>, CompareError> {
    spec.validate()?;
    let nominal = spec.vehicle.vehicle();
    // Build every controller once up front so a settings error is reported
    // before anything is flown.
    let controllers = spec.controller_names();
    for &c in &controllers {
        build(spec, c)?;
    }
    let (feedback, seeds) = (spec.feedback_axis(), spec.seed_axis());
    let mut jobs = Vec::new();
    for f in &spec.flights {
        for d in &spec.disturbances {
            for &c in &controllers {
                for &fb in &feedback {
                    for &seed in &seeds {
                        jobs.push((f, d, c, fb, seed));
                    }
                }
            }
        }
    }
    let done = std::sync::atomic::AtomicUsize::new(0);
    jobs.par_iter()
        .enumerate()
        .map(|(index, &(f, d, c, fb, seed))| {
            let cell = Cell::of(spec, &nominal, f, d, c, fb, seed)?;
            let (flight, ctl) = cell.fly_keeping(log)?;
            let out = each(index, &cell, flight, ctl);
            if let Some(p) = progress {
                p(
                    done.fetch_add(1, std::sync::atomic::Ordering::Relaxed) + 1,
                    jobs.len(),
                );
            }
            out
        })
        .collect()
}

/// Writes `compare.md` and `compare.csv` into `dir` (created if missing),
/// each atomically (temporary file, then rename). Returns the two paths.
pub fn write_report(
    dir: &std::path::Path,
    report: &CompareReport,
) -> std::io::Result<[PathBuf; 2]> {
    let md = files::table(dir, files::COMPARE, files::MARKDOWN);
    let csv = files::table(dir, files::COMPARE, files::CSV);
    write_atomic_named(&md, report.markdown().as_bytes())?;
    write_atomic_named(&csv, report.csv().as_bytes())?;
    Ok([md, csv])
}
