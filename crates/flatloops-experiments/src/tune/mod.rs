//! Equal-budget tuning: every controller's chosen settings minimised over
//! the same training flights with the same optimiser and budget, then
//! checked on held-out flights.
//!
//! A [`TuneSpec`] (TOML, see `scenarios/tune.toml`) holds a compare spec's
//! vehicle and timing, a training and a validation [`FlightSet`] (flights
//! and disturbances as in a compare spec, with turbulence seeds), the cost
//! ([`CostSpec`]), the optimiser ([`OptimiserSpec`]) and, per controller,
//! the settings tuned and their bounds ([`Bound`]). [`run_tune`] starts
//! every controller from its hand-set settings (its defaults for the
//! vehicle), runs Nelder–Mead ([`search`]) with the same number of training
//! flights for each, and flies the hand-set and the tuned settings on both
//! sets. The flights are the compare runner's cells ([`crate::compare::Cell`]):
//! the same plant, loop and metrics as `flatloops compare`.
//!
//! The cost of a set is the mean over its flights of
//! `position_rmse + w_U·∫U1²dt/T + w_τ·∫|τ|²dt/T` for a flight that is ok,
//! and `divergence_penalty·(2 − flown/T)` for one that is not (stopped, not
//! finite, or tilted past the limit plus margin): a failed flight costs more
//! than any flown one should, and less the longer it flew.
//!
//! ```toml
//! vehicle = "paper"
//! drag_model = "velocity"
//! duration = 10.0                 # s per flight
//! step = 0.001                    # optional
//! control_period = 0.001          # optional
//! actuation = "rotors"            # optional
//!
//! [cost]
//! thrust_effort_weight = 0.0      # m/N², on the mean of U1² (optional)
//! torque_effort_weight = 0.01     # m/(N·m)², on the mean of |τ|² (optional)
//! divergence_penalty = 10.0       # m
//!
//! [optimiser]
//! method = "nelder_mead"          # optional, the only one
//! budget = 400                    # training flights per controller
//! initial_step = 0.5              # optional, first simplex step (transformed)
//! tolerance = 1e-4                # optional, simplex cost spread to restart at
//!
//! [training]
//! seeds = [1]                     # optional, default [0]
//! [[training.flights]]            # as a compare spec's [[flights]]
//! name = "circle"
//! path = { kind = "helix", center = [0.0, 0.0], semi_axes = [2.0, 2.0], period = 10.0, phase = 0.0, climb_rate = 0.1, start_height = 1.0 }
//! [[training.disturbances]]       # as a compare spec's [[disturbances]]
//! name = "nominal"
//!
//! [validation]                    # other paths, other seeds
//! seeds = [2]
//! [[validation.flights]]
//! name = "ellipse"
//! path = { kind = "helix", center = [0.0, 0.0], semi_axes = [3.0, 2.0], period = 15.0, phase = 0.0, climb_rate = 0.2, start_height = 1.0 }
//! [[validation.disturbances]]
//! name = "mass+20%"
//! mass = 20.0
//!
//! [controllers.flatness]          # the settings tuned, by path (quoted)
//! "k_position" = { min = 0.5, max = 8.0 }               # log scale: every axis this value
//! "k_velocity" = { min = 0.25, max = 4.0, factor = true } # a factor on the hand-set axes
//! "k_rate[2]" = { min = 1.0, max = 60.0 }               # one element
//! "limits.tilt_max" = { min = 0.3, max = 0.9, scale = "linear" }
//! ```
//!
//! An array gain named whole is tuned as one number: set on every axis
//! (`factor = false`, the default) or multiplying the hand-set axes
//! (`factor = true`, which keeps their ratios, e.g. a stiffer z axis);
//! `name[i]` tunes one axis. The same budget (in training flights) and the
//! same optimiser settings hold for every controller; with `d` settings a
//! controller needs at least `d + 2` evaluations.
//!
//! [`write_tune`] writes `tuned.toml` (a [`crate::compare::SettingsFile`]:
//! the tuned fields of each controller, for a compare spec's `settings`
//! key or to paste into a compare or sweep spec's `[controllers.<name>]`),
//! `history.csv` (every evaluation) and `validation.md`/`validation.csv`
//! (hand-set against tuned, on training and held-out flights).
//!
//! ```
//! use flatloops_experiments::tune::{run_tune, TuneSpec};
//! // Flatness's position gain factor over one 1 s flight from an offset.
//! let spec = TuneSpec::from_toml(r#"
//! vehicle = "paper"
//! drag_model = "velocity"
//! duration = 1.0
//! [cost]
//! divergence_penalty = 10.0
//! [optimiser]
//! budget = 6
//! [training]
//! flights = [{ name = "a", path = { kind = "hover", position = [0.0, 0.0, 1.0] }, initial_offset = [0.5, 0.0, 0.0] }]
//! disturbances = [{ name = "nominal" }]
//! [validation]
//! seeds = [1]
//! flights = [{ name = "b", path = { kind = "hover", position = [0.0, 0.0, 1.0] }, initial_offset = [0.0, 0.5, 0.0] }]
//! disturbances = [{ name = "nominal" }]
//! [controllers.flatness]
//! "k_position" = { min = 0.5, max = 2.0, factor = true }
//! "#, "doc.toml").unwrap();
//! let report = run_tune(&spec, None).unwrap();
//! let t = &report.controllers[0];
//! assert!(t.history.len() <= 6);
//! assert!(t.training[1].cost <= t.training[0].cost); // the start is the hand-set point
//! ```
//!
//! The run is a function of the spec: Nelder–Mead draws no random numbers,
//! the turbulence of every flight comes from its set's seeds, and the
//! flights of an evaluation are flown in parallel and summed in a fixed
//! order, so the bits do not depend on the thread count. It is not
//! resumable; a budget of a few hundred flights runs in minutes.

pub mod objective;
pub mod search;
pub mod spec;
mod write;

pub use objective::{Score, SetRunner};
pub use spec::{Bound, CostSpec, FlightSet, Method, OptimiserSpec, Scale, TuneSpec};
pub use write::{
    check_tune_folder, history_csv, tuned_file, validation_csv, validation_markdown, write_tune,
    TUNE_FILES,
};

use crate::compare::CompareError;
use crate::controllers::{to_table, TableError};
use flatloops::control::ControllerSettings;
use rayon::prelude::*;
use search::{minimise, Coordinate, SearchOptions};

/// One evaluation of a controller's settings on the training set.
#[derive(Debug, Clone, PartialEq)]
pub struct HistoryEntry {
    /// The tuned settings' values, in the order of [`Tuned::parameters`].
    pub values: Vec<f64>,
    /// The training set's score.
    pub score: Score,
}

/// One controller's tuning.
#[derive(Debug, Clone, PartialEq)]
pub struct Tuned {
    /// The controller.
    pub name: &'static str,
    /// The tuned settings' paths, in name order.
    pub parameters: Vec<String>,
    /// The hand-set settings (the vehicle's defaults).
    pub hand_set: ControllerSettings,
    /// The best settings found.
    pub tuned: ControllerSettings,
    /// Every evaluation, in order.
    pub history: Vec<HistoryEntry>,
    /// Index of the best evaluation in `history`.
    pub best: usize,
    /// Hand-set and tuned scores on the training set.
    pub training: [Score; 2],
    /// Hand-set and tuned scores on the validation set.
    pub validation: [Score; 2],
}

/// The result of [`run_tune`]: one [`Tuned`] per controller, in registry order.
#[derive(Debug, Clone, PartialEq)]
pub struct TuneReport {
    /// The spec.
    pub spec: TuneSpec,
    /// The controllers.
    pub controllers: Vec<Tuned>,
}

/// Where a tuning is, for a progress display.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TuneProgress<'a> {
    /// The controller that made an evaluation.
    pub controller: &'a str,
    /// Its evaluations so far.
    pub evaluation: usize,
    /// Its evaluations at most.
    pub evaluations: usize,
    /// Its best training cost so far.
    pub best_cost: f64,
}

/// `settings` with the tuned settings `params` at `values`, validated.
pub fn apply(
    settings: ControllerSettings,
    params: &[(String, Bound)],
    values: &[f64],
) -> Result<ControllerSettings, TableError> {
    params
        .iter()
        .zip(values)
        .try_fold(settings, |s, ((path, b), &x)| {
            spec::apply_one(s, path, b, x)
        })
}

/// The number a setting path holds in `settings` (an array field named
/// whole: the mean of its elements), if it is numeric.
pub fn value_at(settings: &ControllerSettings, path: &str) -> Option<f64> {
    let (head, index) = match path.strip_suffix(']').and_then(|p| p.rsplit_once('[')) {
        Some((h, i)) => (h, Some(i.parse::<usize>().ok()?)),
        None => (path, None),
    };
    let table = to_table(settings);
    let mut parts = head.split('.');
    let mut v = table.get(parts.next()?)?;
    for p in parts {
        v = v.as_table()?.get(p)?;
    }
    let num = |v: &toml::Value| v.as_float().or_else(|| v.as_integer().map(|n| n as f64));
    match (v, index) {
        (toml::Value::Array(a), Some(i)) => num(a.get(i)?),
        (toml::Value::Array(a), None) if !a.is_empty() => {
            let xs: Option<Vec<f64>> = a.iter().map(num).collect();
            xs.map(|xs| xs.iter().sum::<f64>() / xs.len() as f64)
        }
        (v, None) => num(v),
        _ => None,
    }
}

/// Tunes every controller of `spec` (in parallel; deterministic), calling
/// `progress` after each evaluation.
pub fn run_tune(
    spec: &TuneSpec,
    progress: Option<&(dyn Fn(TuneProgress) + Sync)>,
) -> Result<TuneReport, CompareError> {
    spec.validate()?;
    let training = SetRunner::new(spec, &spec.training);
    let validation = SetRunner::new(spec, &spec.validation);
    let controllers: Result<Vec<Tuned>, CompareError> = spec
        .controller_names()
        .par_iter()
        .map(|&name| tune_one(spec, name, &training, &validation, progress))
        .collect();
    Ok(TuneReport {
        spec: spec.clone(),
        controllers: controllers?,
    })
}

fn tune_one(
    spec: &TuneSpec,
    name: &'static str,
    training: &SetRunner,
    validation: &SetRunner,
    progress: Option<&(dyn Fn(TuneProgress) + Sync)>,
) -> Result<Tuned, CompareError> {
    let hand = spec.hand_set(name)?;
    let params: Vec<(String, Bound)> = spec.controllers[name]
        .iter()
        .map(|(p, b)| (p.clone(), *b))
        .collect();
    let coordinates: Vec<Coordinate> = params
        .iter()
        .map(|(_, b)| Coordinate {
            min: b.min,
            max: b.max,
            log: b.scale == Scale::Log,
        })
        .collect();
    let start: Vec<f64> = params
        .iter()
        .map(|(p, b)| {
            if b.factor {
                1.0
            } else {
                value_at(&hand, p).unwrap_or(b.min)
            }
        })
        .collect();
    let options = SearchOptions {
        evaluations: spec.evaluations(),
        initial_step: spec.optimiser.initial_step,
        tolerance: spec.optimiser.tolerance,
    };
    let mut history = Vec::new();
    let mut failure = None;
    let mut best_cost = f64::INFINITY;
    let mut cost = |values: &[f64]| -> f64 {
        let score = match apply(hand, &params, values) {
            Ok(s) => match training.score(name, &s) {
                Ok(score) => score,
                Err(e) => {
                    failure.get_or_insert(e);
                    training.unflyable()
                }
            },
            Err(_) => training.unflyable(),
        };
        history.push(HistoryEntry {
            values: values.to_vec(),
            score,
        });
        best_cost = best_cost.min(score.cost);
        if let Some(p) = progress {
            p(TuneProgress {
                controller: name,
                evaluation: history.len(),
                evaluations: options.evaluations,
                best_cost,
            });
        }
        score.cost
    };
    let run = minimise(&coordinates, &start, &options, &mut cost);
    if let Some(e) = failure {
        return Err(e);
    }
    let best = run.best_index();
    let tuned =
        apply(hand, &params, &history[best].values).map_err(|error| CompareError::Settings {
            path: String::new(),
            error,
        })?;
    Ok(Tuned {
        name,
        parameters: params.into_iter().map(|(p, _)| p).collect(),
        hand_set: hand,
        tuned,
        training: [training.score(name, &hand)?, history[best].score],
        validation: [
            validation.score(name, &hand)?,
            validation.score(name, &tuned)?,
        ],
        history,
        best,
    })
}
