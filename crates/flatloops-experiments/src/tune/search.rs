//! Minimisation over a box with a budget of cost evaluations: argmin's
//! Nelder–Mead on unbounded coordinates mapped onto the box.
//!
//! Each parameter `x ∈ [min, max]` is searched through an unbounded
//! coordinate `y`: `u = (1 + sin y)/2 ∈ [0, 1]`, then `x = min + u·(max − min)`
//! (linear scale) or `x = min·(max/min)^u` (log scale). Every `y` is a point
//! of the box, so the simplex needs no projection, and on a log scale a
//! step changes a gain by a factor. The first simplex is the start point and
//! one step of `initial_step` along each coordinate. When the simplex has
//! converged (standard deviation of its costs below `tolerance`) and
//! evaluations remain, Nelder–Mead starts again from the best point; it
//! stops when a restart finds nothing better or the evaluations are spent.
//! Nelder–Mead draws no random numbers: the result is a function of the
//! cost function alone.
//!
//! ```
//! use flatloops_experiments::tune::search::{minimise, Coordinate, SearchOptions};
//! let box_ = [Coordinate { min: 0.1, max: 10.0, log: true }; 2];
//! let options = SearchOptions { evaluations: 200, initial_step: 0.5, tolerance: 1e-12 };
//! let run = minimise(&box_, &[1.0, 1.0], &options, &mut |x| (x[0] - 2.0).powi(2) + (x[1] - 0.5).powi(2));
//! let best = run.best();
//! assert!((best.values[0] - 2.0).abs() < 1e-3 && (best.values[1] - 0.5).abs() < 1e-3);
//! assert!(run.evaluations.len() <= 200);
//! ```

use argmin::core::{CostFunction, Error, Executor};
use argmin::solver::neldermead::NelderMead;
use std::cell::RefCell;

/// One searched parameter: its bounds and scale.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Coordinate {
    /// Lower bound.
    pub min: f64,
    /// Upper bound, > `min`.
    pub max: f64,
    /// Searched on a log scale (then `min > 0`).
    pub log: bool,
}

impl Coordinate {
    /// The parameter at the unbounded coordinate `y`.
    pub fn value(&self, y: f64) -> f64 {
        let u = 0.5 * (1.0 + y.sin());
        let x = if self.log {
            self.min * (self.max / self.min).powf(u)
        } else {
            self.min + u * (self.max - self.min)
        };
        x.clamp(self.min, self.max)
    }

    /// The coordinate of `x` clamped into the box (in `[−π/2, π/2]`).
    pub fn coordinate(&self, x: f64) -> f64 {
        let x = x.clamp(self.min, self.max);
        let u = if self.log {
            (x / self.min).ln() / (self.max / self.min).ln()
        } else {
            (x - self.min) / (self.max - self.min)
        };
        (2.0 * u.clamp(0.0, 1.0) - 1.0).asin()
    }
}

/// How long and from where the search runs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SearchOptions {
    /// Cost evaluations at most.
    pub evaluations: usize,
    /// Size of the first simplex in the unbounded coordinates, > 0.
    pub initial_step: f64,
    /// Nelder–Mead's convergence: standard deviation of the simplex's costs.
    pub tolerance: f64,
}

/// One cost evaluation.
#[derive(Debug, Clone, PartialEq)]
pub struct Evaluation {
    /// The parameters, in the box.
    pub values: Vec<f64>,
    /// Their cost.
    pub cost: f64,
}

/// Every evaluation of a [`minimise`] run, in order.
#[derive(Debug, Clone, PartialEq)]
pub struct SearchRun {
    /// The evaluations (the first is the start point).
    pub evaluations: Vec<Evaluation>,
}

impl SearchRun {
    /// The index of the cheapest evaluation (the first of equals).
    pub fn best_index(&self) -> usize {
        let mut best = 0;
        for (i, e) in self.evaluations.iter().enumerate() {
            if e.cost < self.evaluations[best].cost {
                best = i;
            }
        }
        best
    }

    /// The cheapest evaluation.
    pub fn best(&self) -> &Evaluation {
        &self.evaluations[self.best_index()]
    }
}

/// The budget is spent: the error that ends a Nelder–Mead run early.
#[derive(Debug, thiserror::Error)]
#[error("the evaluation budget is spent")]
struct Spent;

/// The cost of a point of the box.
type CostFn<'f> = dyn FnMut(&[f64]) -> f64 + 'f;

struct Problem<'a, 'f> {
    coordinates: &'a [Coordinate],
    options: &'a SearchOptions,
    f: RefCell<&'a mut CostFn<'f>>,
    run: RefCell<SearchRun>,
    /// The coordinates and cost of the best point so far (a restart's
    /// first vertex is not flown again).
    best: RefCell<Option<(Vec<f64>, f64)>>,
}

impl CostFunction for Problem<'_, '_> {
    type Param = Vec<f64>;
    type Output = f64;

    fn cost(&self, y: &Vec<f64>) -> Result<f64, Error> {
        if let Some((by, bc)) = &*self.best.borrow() {
            if by == y {
                return Ok(*bc);
            }
        }
        let mut run = self.run.borrow_mut();
        if run.evaluations.len() >= self.options.evaluations {
            return Err(Spent.into());
        }
        let values: Vec<f64> = self
            .coordinates
            .iter()
            .zip(y)
            .map(|(c, &y)| c.value(y))
            .collect();
        let cost = (self.f.borrow_mut())(&values);
        // A cost that is not a number is the worst cost.
        let cost = if cost.is_nan() { f64::INFINITY } else { cost };
        run.evaluations.push(Evaluation { values, cost });
        let mut best = self.best.borrow_mut();
        if best.as_ref().is_none_or(|(_, bc)| cost < *bc) {
            *best = Some((y.clone(), cost));
        }
        Ok(cost)
    }
}

/// Minimises `f` over the box `coordinates` from `start` (clamped into the
/// box) with at most `options.evaluations` calls of `f`; see the module
/// documentation. `f` is called in a fixed order: the same `f` gives the
/// same run, bit for bit.
pub fn minimise(
    coordinates: &[Coordinate],
    start: &[f64],
    options: &SearchOptions,
    f: &mut dyn FnMut(&[f64]) -> f64,
) -> SearchRun {
    assert_eq!(
        coordinates.len(),
        start.len(),
        "one start value a coordinate"
    );
    let problem = Problem {
        coordinates,
        options,
        f: RefCell::new(f),
        run: RefCell::new(SearchRun {
            evaluations: Vec::new(),
        }),
        best: RefCell::new(None),
    };
    let mut from: Vec<f64> = coordinates
        .iter()
        .zip(start)
        .map(|(c, &x)| c.coordinate(x))
        .collect();
    let n = coordinates.len();
    loop {
        let before = problem.best.borrow().as_ref().map(|(_, c)| *c);
        let used = problem.run.borrow().evaluations.len();
        // A restart needs its simplex and one step more.
        if options.evaluations.saturating_sub(used) < n + 2 && before.is_some() {
            break;
        }
        let mut simplex = vec![from.clone()];
        for i in 0..n {
            let mut v = from.clone();
            v[i] += options.initial_step;
            simplex.push(v);
        }
        let solver = NelderMead::new(simplex)
            .with_sd_tolerance(options.tolerance)
            .expect("a non-negative tolerance");
        let result = Executor::new(&problem, solver)
            .configure(|s| s.max_iters(u64::MAX))
            .run();
        if let Err(e) = result {
            // The budget ended the run; any other error is a bug.
            assert!(e.is::<Spent>(), "Nelder-Mead failed: {e}");
            break;
        }
        let after = problem.best.borrow().as_ref().map(|(y, c)| (y.clone(), *c));
        match (before, after) {
            (Some(b), Some((_, a))) if a >= b => break,
            (_, Some((y, _))) => from = y,
            (_, None) => break,
        }
    }
    problem.run.into_inner()
}

impl CostFunction for &Problem<'_, '_> {
    type Param = Vec<f64>;
    type Output = f64;

    fn cost(&self, y: &Vec<f64>) -> Result<f64, Error> {
        (*self).cost(y)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_transform_maps_onto_the_box_and_back() {
        for c in [
            Coordinate {
                min: 0.1,
                max: 100.0,
                log: true,
            },
            Coordinate {
                min: -2.0,
                max: 3.0,
                log: false,
            },
        ] {
            for x in [c.min, 0.5, 1.7, c.max] {
                let back = c.value(c.coordinate(x));
                assert!(
                    (back - x).abs() <= 1e-12 * x.abs().max(1.0),
                    "{x} -> {back}"
                );
            }
            // Out of the box: clamped; any y lands in the box.
            assert_eq!(c.value(c.coordinate(1e9)), c.max);
            for y in [-1e3, -3.0, 0.0, 2.0, 1e6] {
                let x = c.value(y);
                assert!(x >= c.min && x <= c.max, "{y} -> {x}");
            }
        }
    }

    #[test]
    fn the_budget_is_never_exceeded_and_restarts_do_not_refly_the_best() {
        let c = [Coordinate {
            min: 0.01,
            max: 100.0,
            log: true,
        }; 3];
        for budget in [5, 6, 17, 60] {
            let mut calls = 0;
            let run = minimise(
                &c,
                &[1.0; 3],
                &SearchOptions {
                    evaluations: budget,
                    initial_step: 0.3,
                    tolerance: 1e-3,
                },
                &mut |x| {
                    calls += 1;
                    x.iter().map(|v| (v.ln() - 0.7).powi(2)).sum()
                },
            );
            assert_eq!(calls, run.evaluations.len());
            assert!(calls <= budget, "{calls} > {budget}");
            // The costs recorded are the best-so-far's minimum.
            let best = run.best().cost;
            assert!(run.evaluations.iter().all(|e| e.cost >= best));
        }
    }

    /// J(kp, kd) = ∫ (x² + r·u²) dt of the double integrator ẍ = u with
    /// u = −kp·x − kd·ẋ from x = 1, ẋ = 0, in closed form: x₀ᵀ P x₀ with
    /// AᵀP + PA + Q + KᵀrK = 0 for A = [[0, 1], [−kp, −kd]], Q = diag(1, 0).
    fn pd_cost(kp: f64, kd: f64, r: f64) -> f64 {
        let (q11, q12, q22) = (1.0 + r * kp * kp, r * kp * kd, r * kd * kd);
        let b = q11 / (2.0 * kp);
        let c = (2.0 * b + q22) / (2.0 * kd);
        kp * c + kd * b - q12
    }

    /// The same cost by RK4 over 40 s at 1 ms (the path a flight's cost takes:
    /// simulated, then summed).
    fn pd_cost_simulated(kp: f64, kd: f64, r: f64) -> f64 {
        let (h, mut x, mut v, mut j) = (1e-3, 1.0f64, 0.0f64, 0.0);
        let f = |x: f64, v: f64| {
            let u = -kp * x - kd * v;
            (v, u, x * x + r * u * u)
        };
        for _ in 0..40_000 {
            let k1 = f(x, v);
            let k2 = f(x + 0.5 * h * k1.0, v + 0.5 * h * k1.1);
            let k3 = f(x + 0.5 * h * k2.0, v + 0.5 * h * k2.1);
            let k4 = f(x + h * k3.0, v + h * k3.1);
            x += h / 6.0 * (k1.0 + 2.0 * k2.0 + 2.0 * k3.0 + k4.0);
            v += h / 6.0 * (k1.1 + 2.0 * k2.1 + 2.0 * k3.1 + k4.1);
            j += h / 6.0 * (k1.2 + 2.0 * k2.2 + 2.0 * k3.2 + k4.2);
        }
        j
    }

    #[test]
    fn pd_gains_of_a_double_integrator_reach_the_lqr_optimum() {
        // LQR with Q = diag(1, 0), R = r: K = [1/√r, √(2/√r)]; r = 1/4 gives (2, 2).
        let r: f64 = 0.25;
        let (kp, kd) = (1.0 / r.sqrt(), (2.0 / r.sqrt()).sqrt());
        assert!((kp - 2.0f64).abs() < 1e-12 && (kd - 2.0f64).abs() < 1e-12);
        // The closed form is the simulated cost.
        for (a, b) in [(2.0, 2.0), (0.7, 3.1), (5.0, 0.9)] {
            let (c, s) = (pd_cost(a, b, r), pd_cost_simulated(a, b, r));
            assert!((c - s).abs() < 1e-6 * c, "{a}, {b}: {c} vs {s}");
        }
        let bounds = [Coordinate {
            min: 0.1,
            max: 100.0,
            log: true,
        }; 2];
        // Stated tolerance: 1e-3 relative on each gain, within 300 evaluations.
        for (f, evaluations, tol) in [
            (pd_cost as fn(f64, f64, f64) -> f64, 300, 1e-3),
            (pd_cost_simulated, 300, 1e-3),
        ] {
            let options = SearchOptions {
                evaluations,
                initial_step: 0.5,
                tolerance: 1e-12,
            };
            let run = minimise(&bounds, &[0.5, 8.0], &options, &mut |x| f(x[0], x[1], r));
            let best = run.best();
            assert!(run.evaluations.len() <= evaluations);
            for (got, want) in best.values.iter().zip([kp, kd]) {
                assert!(
                    (got / want - 1.0).abs() < tol,
                    "{:?} vs ({kp}, {kd})",
                    best.values
                );
            }
            // The cost found is the cost at the LQR gains.
            assert!((best.cost - f(kp, kd, r)).abs() < 1e-6 * best.cost);
        }
    }

    #[test]
    fn the_same_function_gives_the_same_bits() {
        let bounds = [Coordinate {
            min: 0.1,
            max: 100.0,
            log: true,
        }; 2];
        let options = SearchOptions {
            evaluations: 80,
            initial_step: 0.5,
            tolerance: 1e-9,
        };
        let go = || {
            minimise(&bounds, &[1.0, 1.0], &options, &mut |x| {
                pd_cost(x[0], x[1], 0.25)
            })
        };
        let (a, b) = (go(), go());
        assert_eq!(a, b);
        let bits = |r: &SearchRun| -> Vec<u64> {
            r.evaluations
                .iter()
                .flat_map(|e| e.values.iter().chain([&e.cost]).map(|v| v.to_bits()))
                .collect()
        };
        assert_eq!(bits(&a), bits(&b));
    }
}
