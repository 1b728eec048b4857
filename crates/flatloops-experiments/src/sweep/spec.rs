//! The sweep specification: which runs a sweep holds, as a grid or a seeded
//! random sample over named parameters.

use super::SweepError;
use flatloops_sim::rng::{run_seed, stream_rng, Stream};
use rand::Rng as _;
use rand_distr::{Distribution as _, Normal};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// The largest number of runs a spec may hold.
pub const MAX_RUNS: u64 = 1_000_000_000;

/// A parameter value: a number, a string (a controller's name, a scenario
/// file) or a boolean.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum ParamValue {
    /// A boolean.
    Bool(bool),
    /// A number (TOML integers are read as numbers too).
    Number(f64),
    /// A string.
    Text(String),
}

impl ParamValue {
    /// The number, if this is one.
    pub fn as_f64(&self) -> Option<f64> {
        match self {
            ParamValue::Number(x) => Some(*x),
            _ => None,
        }
    }

    /// The string, if this is one.
    pub fn as_str(&self) -> Option<&str> {
        match self {
            ParamValue::Text(s) => Some(s),
            _ => None,
        }
    }

    /// The boolean, if this is one.
    pub fn as_bool(&self) -> Option<bool> {
        match self {
            ParamValue::Bool(b) => Some(*b),
            _ => None,
        }
    }
}

impl ParamValue {
    /// What kind of value it is, for messages: `boolean`, `number` or `text`.
    pub fn kind(&self) -> &'static str {
        match self {
            ParamValue::Bool(_) => "boolean",
            ParamValue::Number(_) => "number",
            ParamValue::Text(_) => "text",
        }
    }

    /// The value as a message shows it: text in quotes, so `"10"` is not
    /// taken for the number 10.
    pub fn quoted(&self) -> String {
        match self {
            ParamValue::Text(s) => format!("{s:?}"),
            ParamValue::Number(x) => flatloops_sim::setting::number(*x),
            ParamValue::Bool(b) => b.to_string(),
        }
    }
}

impl std::fmt::Display for ParamValue {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            ParamValue::Bool(b) => write!(f, "{b}"),
            ParamValue::Number(x) => write!(f, "{x}"),
            ParamValue::Text(s) => write!(f, "{s}"),
        }
    }
}

/// A full-factorial grid: every combination of the listed values, each
/// flown `repeats` times with different seeds.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GridSpec {
    /// Values of each parameter.
    pub parameters: BTreeMap<String, Vec<ParamValue>>,
    /// Runs per grid point (≥ 1).
    #[serde(default = "one")]
    pub repeats: u64,
}

fn one() -> u64 {
    1
}

/// A seeded random sample of `runs` parameter sets.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RandomSpec {
    /// Number of runs (≥ 1).
    pub runs: u64,
    /// The distribution of each parameter.
    pub parameters: BTreeMap<String, Distribution>,
}

/// The distribution of one random parameter.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "dist", rename_all = "lowercase", deny_unknown_fields)]
pub enum Distribution {
    /// Uniform on `[low, high)`.
    Uniform {
        /// Lower end.
        low: f64,
        /// Upper end (> low).
        high: f64,
    },
    /// Log-uniform on `[low, high)`, `0 < low < high`.
    LogUniform {
        /// Lower end (> 0).
        low: f64,
        /// Upper end (> low).
        high: f64,
    },
    /// Normal with mean and standard deviation.
    Normal {
        /// Mean.
        mean: f64,
        /// Standard deviation (≥ 0).
        std: f64,
    },
    /// One of the values, each equally likely.
    Choice {
        /// The values (non-empty).
        values: Vec<ParamValue>,
    },
}

impl Distribution {
    fn validate(&self, at: &str) -> Result<(), SweepError> {
        let finite = |name: &str, v: f64| {
            if v.is_finite() {
                Ok(())
            } else {
                Err(SweepError::spec(
                    format!("{at}.{name}"),
                    v,
                    "a finite number",
                ))
            }
        };
        // A range: both ends finite, the low one positive if `positive`,
        // the high one above it.
        let range = |low: f64, high: f64, positive: bool| {
            finite("low", low)?;
            finite("high", high)?;
            if positive && low <= 0.0 {
                return Err(SweepError::spec(format!("{at}.low"), low, "a number > 0"));
            }
            if high <= low {
                return Err(SweepError::spec(
                    format!("{at}.high"),
                    high,
                    "a number greater than low",
                ));
            }
            Ok(())
        };
        match self {
            Distribution::Uniform { low, high } => range(*low, *high, false)?,
            Distribution::LogUniform { low, high } => range(*low, *high, true)?,
            Distribution::Normal { mean, std } => {
                finite("mean", *mean)?;
                if !(std.is_finite() && *std >= 0.0) {
                    return Err(SweepError::spec(
                        format!("{at}.std"),
                        std,
                        "a finite number >= 0",
                    ));
                }
            }
            Distribution::Choice { values } => {
                if values.is_empty() {
                    return Err(SweepError::spec(
                        format!("{at}.values"),
                        "[]",
                        "a non-empty list of values",
                    ));
                }
                for (i, v) in values.iter().enumerate() {
                    check_value(&format!("{at}.values[{i}]"), v)?;
                }
            }
        }
        Ok(())
    }

    fn sample(&self, rng: &mut flatloops_sim::rng::Rng) -> ParamValue {
        match self {
            Distribution::Uniform { low, high } => {
                ParamValue::Number(low + (high - low) * rng.random::<f64>())
            }
            Distribution::LogUniform { low, high } => {
                let (a, b) = (low.ln(), high.ln());
                ParamValue::Number((a + (b - a) * rng.random::<f64>()).exp())
            }
            Distribution::Normal { mean, std } => {
                // Validated: std ≥ 0 and finite.
                let n = Normal::new(*mean, *std).expect("validated normal");
                ParamValue::Number(n.sample(rng))
            }
            Distribution::Choice { values } => values[rng.random_range(0..values.len())].clone(),
        }
    }
}

fn check_value(at: &str, v: &ParamValue) -> Result<(), SweepError> {
    if let ParamValue::Number(x) = v {
        if !x.is_finite() {
            return Err(SweepError::spec(at, x, "a finite number"));
        }
    }
    Ok(())
}

/// A sweep: a seed, parameters held fixed, and either a grid or a random
/// sample. TOML form:
///
/// ```toml
/// seed = 42
/// group_by = ["wind"]              # optional; default: the grid's parameters
/// [fixed]
/// controller = "paper"
/// [grid]
/// repeats = 4
/// [grid.parameters]
/// wind = [0.0, 2.0, 4.0]
/// mass_pct = [-20, 0, 20]
/// [limits]                          # optional: metric -> largest allowed value
/// rmse_position = 0.5
/// [controllers.flatness]            # optional: settings over the defaults
/// k_position = [3.0, 3.0, 3.0]
/// ```
///
/// A `[controllers.<name>]` table is held in every run as the text
/// parameter `controllers.<name>` (the table as inline TOML), so it is
/// recorded with each run and a results file written with another table
/// is refused on resume.
///
/// or, instead of `[grid]`,
///
/// ```toml
/// [random]
/// runs = 10000
/// [random.parameters.mass_pct]
/// dist = "uniform"                 # uniform | loguniform | normal | choice
/// low = -30
/// high = 30
/// ```
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SweepSpec {
    /// The sweep's seed; run `i` has seed [`run_seed`]`(seed, i)`.
    pub seed: u64,
    /// Parameters with one value in every run.
    #[serde(default)]
    pub fixed: BTreeMap<String, ParamValue>,
    /// A grid over parameters.
    #[serde(default)]
    pub grid: Option<GridSpec>,
    /// A random sample over parameters.
    #[serde(default)]
    pub random: Option<RandomSpec>,
    /// Parameters whose values define the summary's groups.
    #[serde(default)]
    pub group_by: Option<Vec<String>>,
    /// Largest allowed value of each named metric ("within limits").
    #[serde(default)]
    pub limits: BTreeMap<String, f64>,
    /// Settings tables per controller (`[controllers.<name>]`), merged over
    /// the base comparison's settings of that controller.
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub controllers: crate::controllers::ControllerTables,
}

/// One run of a sweep: its index, its seed and its parameter values
/// (fixed and varied, by name).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunSpec {
    /// Index within the sweep, `0..spec.len()`.
    pub index: u64,
    /// The run's seed, `run_seed(spec.seed, index)`.
    pub seed: u64,
    /// Parameter values by name.
    pub params: BTreeMap<String, ParamValue>,
}

impl RunSpec {
    /// A parameter value.
    pub fn get(&self, name: &str) -> Option<&ParamValue> {
        self.params.get(name)
    }

    /// A numeric parameter.
    pub fn number(&self, name: &str) -> Option<f64> {
        self.get(name).and_then(ParamValue::as_f64)
    }

    /// A string parameter.
    pub fn text(&self, name: &str) -> Option<&str> {
        self.get(name).and_then(ParamValue::as_str)
    }
}

impl SweepSpec {
    /// Reads a spec from TOML text and validates it.
    pub fn from_toml(text: &str) -> Result<Self, SweepError> {
        let spec: Self = toml::from_str(text).map_err(|e| SweepError::Parse(e.to_string()))?;
        spec.validate()?;
        Ok(spec)
    }

    /// Checks the spec; the error names the field, its value and what is
    /// allowed.
    pub fn validate(&self) -> Result<(), SweepError> {
        match (&self.grid, &self.random) {
            (Some(_), Some(_)) => {
                return Err(SweepError::spec(
                    "grid, random",
                    "both",
                    "exactly one of [grid] or [random]",
                ))
            }
            (None, None) => {
                return Err(SweepError::spec(
                    "grid, random",
                    "neither",
                    "exactly one of [grid] or [random]",
                ))
            }
            _ => {}
        }
        for (name, v) in &self.fixed {
            check_value(&format!("fixed.{name}"), v)?;
        }
        for (name, table) in &self.controllers {
            let key = format!("controllers.{name}");
            if self.fixed.contains_key(&key) {
                return Err(SweepError::spec(
                    format!("fixed.{key}"),
                    key,
                    "a parameter not also given as a [controllers] table",
                ));
            }
            crate::controllers::controller_name(name)
                .and_then(|n| {
                    let d = flatloops::control::ControllerSettings::for_vehicle(
                        n,
                        &flatloops::Vehicle::paper(),
                    )
                    .expect("a registry name");
                    crate::controllers::merge_over(d, table).map(|_| ())
                })
                .map_err(|e| SweepError::Controllers(e.to_string()))?;
        }
        let varied: Vec<&String> = if let Some(g) = &self.grid {
            if g.parameters.is_empty() {
                return Err(SweepError::spec(
                    "grid.parameters",
                    "{}",
                    "at least one parameter",
                ));
            }
            if g.repeats == 0 {
                return Err(SweepError::spec("grid.repeats", 0, "an integer >= 1"));
            }
            let mut total: u64 = g.repeats;
            for (name, values) in &g.parameters {
                let at = format!("grid.parameters.{name}");
                if values.is_empty() {
                    return Err(SweepError::spec(at, "[]", "a non-empty list of values"));
                }
                for (i, v) in values.iter().enumerate() {
                    check_value(&format!("{at}[{i}]"), v)?;
                }
                total = total.saturating_mul(values.len() as u64);
            }
            if total > MAX_RUNS {
                return Err(SweepError::spec(
                    "grid",
                    format!("{total} runs"),
                    "at most 1000000000 runs",
                ));
            }
            g.parameters.keys().collect()
        } else {
            let r = self.random.as_ref().expect("checked above");
            if r.runs == 0 || r.runs > MAX_RUNS {
                return Err(SweepError::spec(
                    "random.runs",
                    r.runs,
                    "an integer from 1 to 1000000000",
                ));
            }
            for (name, d) in &r.parameters {
                d.validate(&format!("random.parameters.{name}"))?;
            }
            r.parameters.keys().collect()
        };
        for name in &varied {
            if self.fixed.contains_key(*name) {
                return Err(SweepError::spec(
                    format!("fixed.{name}"),
                    name,
                    "a parameter that is not also varied",
                ));
            }
        }
        if let Some(g) = &self.group_by {
            for (i, name) in g.iter().enumerate() {
                if !self.fixed.contains_key(name) && !varied.contains(&name) {
                    return Err(SweepError::spec(
                        format!("group_by[{i}]"),
                        name,
                        "the name of a fixed or varied parameter",
                    ));
                }
            }
        }
        for (name, v) in &self.limits {
            if v.is_nan() {
                return Err(SweepError::spec(
                    format!("limits.{name}"),
                    v,
                    "a number (or inf)",
                ));
            }
        }
        Ok(())
    }

    /// Number of runs.
    pub fn len(&self) -> u64 {
        match (&self.grid, &self.random) {
            (Some(g), _) => g
                .parameters
                .values()
                .fold(g.repeats, |n, v| n.saturating_mul(v.len() as u64)),
            (None, Some(r)) => r.runs,
            (None, None) => 0,
        }
    }

    /// Whether the spec holds no run.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The parameter names that define the summary's groups: `group_by`,
    /// else the grid's parameters, else none (one group).
    pub fn group_names(&self) -> Vec<String> {
        if let Some(g) = &self.group_by {
            return g.clone();
        }
        match &self.grid {
            Some(g) => g.parameters.keys().cloned().collect(),
            None => Vec::new(),
        }
    }

    /// Run `index` (`< len()`; the spec must be valid).
    ///
    /// Grid: `index = cell·repeats + repeat`, and the cell is a mixed-radix
    /// number over the parameters in name order, the last name varying
    /// fastest. Random: each parameter drawn in name order from the run's
    /// [`Stream::Parameters`] generator, so run `i` does not depend on any
    /// other run.
    pub fn run(&self, index: u64) -> RunSpec {
        let seed = run_seed(self.seed, index);
        let mut params = self.fixed.clone();
        for (name, table) in &self.controllers {
            params.insert(
                format!("controllers.{name}"),
                ParamValue::Text(toml::Value::Table(table.clone()).to_string()),
            );
        }
        if let Some(g) = &self.grid {
            let mut cell = index / g.repeats;
            for (name, values) in g.parameters.iter().rev() {
                let n = values.len() as u64;
                params.insert(name.clone(), values[(cell % n) as usize].clone());
                cell /= n;
            }
        } else if let Some(r) = &self.random {
            let mut rng = stream_rng(seed, Stream::Parameters);
            for (name, d) in &r.parameters {
                params.insert(name.clone(), d.sample(&mut rng));
            }
        }
        RunSpec {
            index,
            seed,
            params,
        }
    }
}
