//! The cost of a controller's settings on a flight set, flown by the
//! compare runner's cells ([`Cell`]).

use super::spec::{CostSpec, FlightSet, TuneSpec};
use crate::compare::{Cell, CompareError, CompareRow, CompareSpec, Log};
use flatloops::control::ControllerSettings;
use flatloops_sim::disturb::Feedback;
use rayon::prelude::*;

/// A flight set's results for one controller's settings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Score {
    /// The set's cost ([`CostSpec`]) \[m\].
    pub cost: f64,
    /// Mean position RMSE over the flights that are ok \[m\] (`None` if none is).
    pub position_rmse: Option<f64>,
    /// Mean weighted effort term over the flights that are ok \[m\] (`None` if none is).
    pub effort: Option<f64>,
    /// Flights that are not ok.
    pub failed: usize,
    /// Flights in the set.
    pub flights: usize,
}

/// The cost of one flight's `row` under `cost`, for flights of `duration`.
pub fn flight_cost(row: &CompareRow, cost: &CostSpec, duration: f64) -> f64 {
    if row.ok {
        row.position_rmse + effort(row, cost, duration)
    } else {
        let flown = (row.flown / duration).clamp(0.0, 1.0);
        let flown = if flown.is_finite() { flown } else { 0.0 };
        cost.divergence_penalty * (2.0 - flown)
    }
}

fn effort(row: &CompareRow, cost: &CostSpec, duration: f64) -> f64 {
    (cost.thrust_effort_weight * row.thrust_effort + cost.torque_effort_weight * row.torque_effort)
        / duration
}

/// The [`Score`] of `rows` (a set's flights, in its order).
pub fn score(rows: &[CompareRow], cost: &CostSpec, duration: f64) -> Score {
    let n = rows.len();
    let ok: Vec<&CompareRow> = rows.iter().filter(|r| r.ok).collect();
    let mean = |f: &dyn Fn(&CompareRow) -> f64| {
        (!ok.is_empty()).then(|| ok.iter().map(|r| f(r)).sum::<f64>() / ok.len() as f64)
    };
    Score {
        cost: rows
            .iter()
            .map(|r| flight_cost(r, cost, duration))
            .sum::<f64>()
            / n.max(1) as f64,
        position_rmse: mean(&|r| r.position_rmse),
        effort: mean(&|r| effort(r, cost, duration)),
        failed: n - ok.len(),
        flights: n,
    }
}

/// Flies a flight set for any settings of the tuned controllers.
#[derive(Debug, Clone)]
pub struct SetRunner {
    spec: CompareSpec,
    cost: CostSpec,
}

impl SetRunner {
    /// The runner of `set` with the vehicle, timing and cost of `tune`.
    pub fn new(tune: &TuneSpec, set: &FlightSet) -> Self {
        Self {
            spec: tune.compare_spec(set),
            cost: tune.cost,
        }
    }

    /// The rows of every flight of the set flown by controller `name` with
    /// `settings`, in the order flights × disturbances × seeds (in parallel;
    /// the result does not depend on the thread count).
    pub fn rows(
        &self,
        name: &'static str,
        settings: &ControllerSettings,
    ) -> Result<Vec<CompareRow>, CompareError> {
        let spec = &self.spec;
        let nominal = spec.vehicle.vehicle();
        let mut jobs = Vec::new();
        for f in &spec.flights {
            for d in &spec.disturbances {
                for &seed in &spec.seed_axis() {
                    jobs.push((f, d, seed));
                }
            }
        }
        jobs.par_iter()
            .map(|&(f, d, seed)| {
                let mut cell = Cell::of(spec, &nominal, f, d, name, Feedback::True, seed)?;
                cell.settings = *settings;
                cell.fly_row(Log::Summary)
            })
            .collect()
    }

    /// The set's [`Score`] for controller `name` with `settings`.
    pub fn score(
        &self,
        name: &'static str,
        settings: &ControllerSettings,
    ) -> Result<Score, CompareError> {
        Ok(score(
            &self.rows(name, settings)?,
            &self.cost,
            self.spec.duration,
        ))
    }

    /// The score of settings that cannot be flown: every flight failed at
    /// its start.
    pub fn unflyable(&self) -> Score {
        let n =
            self.spec.flights.len() * self.spec.disturbances.len() * self.spec.seed_axis().len();
        Score {
            cost: 2.0 * self.cost.divergence_penalty,
            position_rmse: None,
            effort: None,
            failed: n,
            flights: n,
        }
    }
}
