//! The tune spec: what is tuned, on which flights, against which cost, with
//! which budget. See the [module documentation](super) for the format.

use crate::compare::{
    invalid, ActuationSpec, CompareError, CompareSpec, ControllerChoice, DisturbanceSpec,
    FlightSpec,
};
use crate::controllers::{controller_name, set_path, SetMode};
use flatloops::control::ControllerSettings;
use flatloops::params::Preset;
use flatloops::DragModel;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

fn default_seeds() -> Vec<u64> {
    vec![0]
}

/// A set of flights: every flight under every disturbance with every seed.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FlightSet {
    /// The flights (as a compare spec's), at least one.
    pub flights: Vec<FlightSpec>,
    /// The disturbances (as a compare spec's), at least one.
    pub disturbances: Vec<DisturbanceSpec>,
    /// Turbulence seeds, no repeats (default `[0]`).
    #[serde(default = "default_seeds")]
    pub seeds: Vec<u64>,
}

impl FlightSet {
    /// Flights in the set: flights × disturbances × seeds.
    pub fn len(&self) -> usize {
        self.flights.len() * self.disturbances.len() * self.seeds.len()
    }

    /// Whether the set has no flight.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

/// The cost of a flight set: the mean over its flights of
/// `position_rmse + thrust_effort_weight·∫U1²dt/T + torque_effort_weight·∫|τ|²dt/T`
/// for a flight that is ok, and
/// `divergence_penalty·(2 − flown/T)` for one that is not (stopped, not
/// finite, or over the tilt limit plus margin), `T` the duration.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CostSpec {
    /// Weight of the mean squared thrust \[m/N²\], ≥ 0 (default 0).
    #[serde(default)]
    pub thrust_effort_weight: f64,
    /// Weight of the mean squared torque \[m/(N·m)²\], ≥ 0 (default 0).
    #[serde(default)]
    pub torque_effort_weight: f64,
    /// Cost of a failed flight \[m\], > 0: between once and twice this,
    /// less the longer it flew.
    pub divergence_penalty: f64,
}

/// The optimiser. Only Nelder–Mead ([`super::search`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Method {
    /// Nelder–Mead (argmin) on the box transform, with restarts.
    #[default]
    NelderMead,
}

fn default_initial_step() -> f64 {
    0.5
}

fn default_tolerance() -> f64 {
    1e-4
}

/// The optimiser's settings, the same for every controller.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OptimiserSpec {
    /// The method (default `nelder_mead`).
    #[serde(default)]
    pub method: Method,
    /// Training flights per controller: the evaluations are
    /// `budget / training set size` (rounded down).
    pub budget: u64,
    /// First simplex step in the transformed coordinates, in (0, 3]
    /// (default 0.5).
    #[serde(default = "default_initial_step")]
    pub initial_step: f64,
    /// Convergence (standard deviation of the simplex's costs) \[m\], in
    /// [0, 1] (default 1e-4).
    #[serde(default = "default_tolerance")]
    pub tolerance: f64,
}

/// How a parameter's bounds are searched.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Scale {
    /// Uniformly in the logarithm (gains); bounds > 0.
    #[default]
    Log,
    /// Uniformly.
    Linear,
}

/// One tuned setting: its bounds, scale, and whether it is a value or a
/// factor on the hand-set value.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Bound {
    /// Lower bound.
    pub min: f64,
    /// Upper bound, > `min`.
    pub max: f64,
    /// `log` (default) or `linear`.
    #[serde(default)]
    pub scale: Scale,
    /// `false` (default): the setting is set to the value (every element
    /// of an array field); `true`: the hand-set value (each element) is
    /// multiplied by it, which keeps the ratios between the axes.
    #[serde(default)]
    pub factor: bool,
}

/// A tune spec: see the [module documentation](super).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TuneSpec {
    /// Vehicle preset: the controllers' model and the hand-set defaults.
    pub vehicle: Preset,
    /// Drag model of the plant and of the model-based controllers.
    pub drag_model: DragModel,
    /// Duration of every flight \[s\].
    pub duration: f64,
    /// RK4 step \[s\] (default 0.001).
    #[serde(default = "crate::compare::default_step")]
    pub step: f64,
    /// Control period \[s\] (default 0.001).
    #[serde(default = "crate::compare::default_step")]
    pub control_period: f64,
    /// How commands reach the body (default `rotors`).
    #[serde(default)]
    pub actuation: ActuationSpec,
    /// The cost minimised.
    pub cost: CostSpec,
    /// The optimiser and its budget.
    pub optimiser: OptimiserSpec,
    /// The flights the cost is minimised on.
    pub training: FlightSet,
    /// Held-out flights: other paths and other seeds.
    pub validation: FlightSet,
    /// Per controller, the settings tuned (a field's path as
    /// [`set_path`] reads it, quoted: `"k_position"`, `"k_rate[2]"`,
    /// `"limits.tilt_max"`) and their bounds.
    pub controllers: BTreeMap<String, BTreeMap<String, Bound>>,
}

/// The most parameters a controller may tune.
pub const MAX_PARAMETERS: usize = 24;

/// `e` with `prefix` before its field (and the file's label).
fn prefixed(mut e: CompareError, prefix: &str, path: &str) -> CompareError {
    if let CompareError::Invalid { field, .. } = &mut e {
        field.insert_str(0, prefix);
    }
    e.in_file(path)
}

impl TuneSpec {
    /// Parses a spec from TOML text (`path` labels messages) and validates it.
    pub fn from_toml(text: &str, path: &str) -> Result<Self, CompareError> {
        let spec: TuneSpec = toml::from_str(text).map_err(|e| CompareError::Parse {
            path: path.to_string(),
            message: e.to_string(),
        })?;
        spec.validate().map_err(|e| prefixed(e, "", path))?;
        Ok(spec)
    }

    /// Reads, parses and validates a spec file.
    pub fn load(path: &std::path::Path) -> Result<Self, CompareError> {
        let (text, label) = crate::compare::read_labelled(path)?;
        Self::from_toml(&text, &label)
    }

    /// The tuned controllers, in registry order (call on a valid spec).
    pub fn controller_names(&self) -> Vec<&'static str> {
        flatloops::control::CONTROLLER_NAMES
            .iter()
            .copied()
            .filter(|n| self.controllers.contains_key(*n))
            .collect()
    }

    /// The comparison that flies `set` with the tuned controllers' defaults.
    pub fn compare_spec(&self, set: &FlightSet) -> CompareSpec {
        CompareSpec {
            vehicle: self.vehicle,
            drag_model: self.drag_model,
            controllers: Some(ControllerChoice::Names(
                self.controller_names()
                    .iter()
                    .map(|s| s.to_string())
                    .collect(),
            )),
            settings: None,
            duration: self.duration,
            step: self.step,
            control_period: self.control_period,
            actuation: self.actuation,
            flights: set.flights.clone(),
            disturbances: set.disturbances.clone(),
            feedback: None,
            seeds: Some(set.seeds.clone()),
            sensors: None,
            estimator: None,
        }
    }

    /// The hand-set settings of controller `name`: its defaults for the vehicle.
    pub fn hand_set(&self, name: &str) -> Result<ControllerSettings, CompareError> {
        crate::controllers::resolve(name, &self.vehicle.vehicle(), None).map_err(|error| {
            CompareError::Settings {
                path: String::new(),
                error,
            }
        })
    }

    /// Training evaluations per controller: `budget / training set size`.
    pub fn evaluations(&self) -> usize {
        (self.optimiser.budget / self.training.len().max(1) as u64) as usize
    }

    /// Checks every field; the error names the field, its value and what is
    /// allowed.
    pub fn validate(&self) -> Result<(), CompareError> {
        for (label, set) in [
            ("training.", &self.training),
            ("validation.", &self.validation),
        ] {
            let mut c = self.compare_spec(set);
            c.controllers = None;
            // The set's own fields take its name; the timing is the spec's.
            c.validate().map_err(|e| {
                let own = matches!(&e, CompareError::Invalid { field, .. }
                    if ["flights", "disturbances", "seeds"].iter().any(|f| field.starts_with(f)));
                prefixed(e, if own { label } else { "" }, "")
            })?;
            if set.len() > 10_000 {
                return Err(invalid(
                    format!("{label}flights"),
                    set.len(),
                    "at most 10000 flights × disturbances × seeds",
                ));
            }
        }
        for (i, f) in self.validation.flights.iter().enumerate() {
            if self
                .training
                .flights
                .iter()
                .any(|t| t.path == f.path && t.yaw == f.yaw && t.initial_offset == f.initial_offset)
            {
                return Err(invalid(
                    format!("validation.flights[{i}].path"),
                    &f.name,
                    "a flight not in the training set (held-out paths)",
                ));
            }
        }
        for (i, s) in self.validation.seeds.iter().enumerate() {
            if self.training.seeds.contains(s) {
                return Err(invalid(
                    format!("validation.seeds[{i}]"),
                    s,
                    "a seed not in training.seeds (held-out seeds)",
                ));
            }
        }
        let c = &self.cost;
        for (field, v) in [
            ("cost.thrust_effort_weight", c.thrust_effort_weight),
            ("cost.torque_effort_weight", c.torque_effort_weight),
        ] {
            if !(v.is_finite() && (0.0..=1e6).contains(&v)) {
                return Err(invalid(field, v, "in [0, 1e6]"));
            }
        }
        if !(c.divergence_penalty.is_finite()
            && c.divergence_penalty > 0.0
            && c.divergence_penalty <= 1e6)
        {
            return Err(invalid(
                "cost.divergence_penalty",
                c.divergence_penalty,
                "in (0, 1e6] m",
            ));
        }
        let o = &self.optimiser;
        if !(o.initial_step.is_finite() && o.initial_step > 0.0 && o.initial_step <= 3.0) {
            return Err(invalid(
                "optimiser.initial_step",
                o.initial_step,
                "in (0, 3]",
            ));
        }
        if !(o.tolerance.is_finite() && (0.0..=1.0).contains(&o.tolerance)) {
            return Err(invalid("optimiser.tolerance", o.tolerance, "in [0, 1]"));
        }
        if self.controllers.is_empty() {
            return Err(invalid("controllers", "{}", "at least one controller"));
        }
        let mut most = 0;
        for (name, params) in &self.controllers {
            let table = format!("controllers.{name}");
            let name = controller_name(name).map_err(|error| CompareError::Settings {
                path: String::new(),
                error,
            })?;
            if params.is_empty() || params.len() > MAX_PARAMETERS {
                return Err(invalid(table, params.len(), "1 to 24 settings to tune"));
            }
            most = most.max(params.len());
            let hand = self.hand_set(name)?;
            for (path, b) in params {
                let field = format!("{table}.\"{path}\"");
                if let Some((head, _)) = path.split_once('[') {
                    if params.contains_key(head) {
                        return Err(invalid(
                            field,
                            path,
                            "a field tuned whole or by element, not both",
                        ));
                    }
                }
                if !(b.min.is_finite() && b.max.is_finite() && b.min < b.max) {
                    return Err(invalid(
                        format!("{field}.max"),
                        b.max,
                        "finite bounds with min < max",
                    ));
                }
                if b.scale == Scale::Log && b.min <= 0.0 {
                    return Err(invalid(
                        format!("{field}.min"),
                        b.min,
                        "> 0 on a log scale (scale = \"linear\" for others)",
                    ));
                }
                for x in [b.min, b.max] {
                    apply_one(hand, path, b, x).map_err(|error| CompareError::Settings {
                        path: String::new(),
                        error,
                    })?;
                }
            }
        }
        if self.evaluations() < most + 2 {
            return Err(invalid(
                "optimiser.budget",
                o.budget,
                "at least (settings tuned + 2) × the training set's flights",
            ));
        }
        if o.budget > 10_000_000 {
            return Err(invalid("optimiser.budget", o.budget, "at most 1e7 flights"));
        }
        Ok(())
    }
}

/// `settings` with the tuned setting `path` at `x` (a value, or a factor
/// on the setting in `settings`), validated.
pub fn apply_one(
    settings: ControllerSettings,
    path: &str,
    b: &Bound,
    x: f64,
) -> Result<ControllerSettings, crate::controllers::TableError> {
    let mode = if b.factor {
        SetMode::Scale(x)
    } else {
        SetMode::Set(toml::Value::Float(x))
    };
    set_path(settings, path, mode)
}
