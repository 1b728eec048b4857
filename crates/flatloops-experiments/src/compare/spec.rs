//! The comparison spec: what a comparison flies (flights, disturbances,
//! controllers and their settings), read from TOML and checked.

use super::error::CompareError;
use super::SettingsFile;
use crate::controllers::ControllerTables;
use crate::scenario::{percent_factor, Mismatch};
use flatloops::control::{AnyController, ControllerSettings, CONTROLLER_NAMES};
use flatloops::params::Preset;
use flatloops::quadrotor::mixer::Airframe;
use flatloops::trajectory::{Path, Signal};
use flatloops::{DragModel, Vehicle};
use flatloops_sim::disturb::{DisturbSettings, Feedback, RotorFault};
use flatloops_sim::estimate::EstimatorSettings;
use flatloops_sim::plant::rigid::RotorTruth;
use flatloops_sim::sensors::SensorSettings;
use flatloops_sim::wind::WindSettings;
use serde::{Deserialize, Serialize};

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

/// The text of the input file `path` and its label for messages.
pub(crate) fn read_labelled(path: &std::path::Path) -> Result<(String, String), CompareError> {
    let label = path.display().to_string();
    let text = crate::schema::files::read_input(path).map_err(|e| CompareError::Io {
        path: label.clone(),
        message: e.to_string(),
    })?;
    Ok((text, label))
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
}

/// The spec shipped as `scenarios/compare.toml`.
pub const DEFAULT_SPEC: &str = include_str!("../../../../scenarios/compare.toml");

/// The spec shipped as `scenarios/compare_noise.toml`: true state vs EKF vs
/// H∞ KF feedback under sensor noise, wind and a rotor fault.
pub const NOISE_SPEC: &str = include_str!("../../../../scenarios/compare_noise.toml");
