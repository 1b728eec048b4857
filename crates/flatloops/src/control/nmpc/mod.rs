//! Nonlinear model-predictive control of the four-input quadrotor at the
//! rotor level, solved by PANOC (P. Sopasakis, E. Fresk, P. Patrinos,
//! "OpEn: Code generation for embedded nonconvex optimization", IFAC 2020;
//! the `optimization_engine` crate).
//!
//! Needs the core's `nmpc` feature (which needs `std`): the solver keeps its
//! workspace (L-BFGS memory, iterates) in heap vectors, so the controller is
//! not part of the `no_std`, allocation-free build. The workspace is
//! allocated once per thread and problem size and reused by every solve
//! (the solver resets it at the start of each), so the controller itself
//! stays a plain `Copy` value in the one registry, like every other.
//!
//! ## Problem
//!
//! Every `period` seconds, from the measured state x₀ at time t, over N
//! steps of h = `period`, with the rotor thrusts held per step
//! (`z_k` = thrusts in multiples of the hover share m·g/4):
//!
//! ```text
//! min  Σ_{k=1..N} s_k ℓ(x_k, t + k h) + w_u Σ_{k=0..N−1} |z_k − z_r|²
//! s.t. x_{k+1} = RK4_h(x_k, z_k)          (the nominal rigid body, `model`)
//!      z_min ≤ z_k ≤ z_max                 (per rotor, the only constraint)
//! ℓ = Σ w_p,i (p − p_r)ᵢ² + Σ w_v,i (v − ṗ_r)ᵢ² + w_tilt |b₃ − b₃,r|²
//!     + w_heading (b₁·n_r)² + Σ w_rate,i (ω − Ω_r)ᵢ²
//!     + w_tilt_limit max(0, cos tilt_max − b₃·e₃)²
//! ```
//!
//! with `s_k = 1` and `s_N = terminal`. Single shooting: the thrusts are the
//! only unknowns (4N), the box is a projection, PANOC needs the cost and its
//! gradient, computed by one forward sweep and one backward sweep of the
//! exact adjoint of the RK4 step ([`model`]; checked against central
//! differences in the tests). The reference over the horizon is the Taylor
//! polynomial of the flat reference's jet at t (position to the 4th
//! derivative, yaw likewise): the controller sees the reference only at t.
//! `b₃,r` is the direction of `p̈_r + g e₃ − A_r/m`, `n_r = (−sin ψ_r,
//! cos ψ_r, 0)` (so `b₁·n_r = 0` on the heading ψ_r), Ω_r the reference's
//! feed-forward body rate at t ([`attitude_feed_forward`](super::baseline::attitude_feed_forward)), and `z_r` the
//! rotor thrusts of the reference's thrust `m|p̈_r + g e₃ − A_r/m|` at t with
//! no torque.
//!
//! ## Held control, warm start, status
//!
//! The controller solves when called with `dt > 0` at least `period` after
//! its last solve (or with no plan yet), and otherwise sends the plan's
//! input for the time since that solve: a digital controller at
//! 1/`period` Hz inside any faster flight loop. A call with `dt = 0` never
//! changes the plan (with no plan yet it solves and forgets). With
//! `warm_start` a solve starts from the last plan shifted by one step (its
//! last input repeated), otherwise from `z_r` everywhere.
//!
//! Each solve is reported ([`SolveReport`]: iterations, wall time,
//! converged, cost). The command sent is the first input of the solver's
//! result, which always lies inside the box (PANOC returns a projected
//! point); its status is nominal, limited (`thrust`) when a rotor of that
//! input is on a bound, or [`Fallback::NotConverged`] when the solver hit
//! `max_iterations` or failed (a non-finite cost from a wild state): then
//! the first input of its best iterate is sent if it is finite, else the
//! previous plan's next input, else the reference thrust `z_r` with no
//! torque. A non-finite state or reference gives the hover thrust with zero
//! torque, [`Fallback::NonFinite`], and leaves the plan alone.
//!
//! ## Defaults
//!
//! Chosen here (no published set exists for these vehicles): 50 Hz
//! (`period` 0.02 s), N = 20 (0.4 s, two to three times the closed-loop
//! position time constant of the other controllers), `w_p = 20 1/m²`,
//! `w_v = 2 s²/m²`, `w_tilt = 1`, `w_heading = 1`, `w_rate = 0.01 s²`,
//! `w_u = 0.1`, terminal 10, the tilt limit π/4 of the other controllers
//! held softly with the weight 10⁴, the rotor box (`limits`) of the preset airframe nearest
//! the vehicle ([`Preset::nearest`](crate::params::Preset::nearest)) with its lower end raised to 0.05 (so
//! the collective thrust is never zero) and its upper end lowered by 2 %
//! (paper 1.96, Crazyflie 2.36 hover shares): a plan exactly on a rotor's
//! limit is above it after `B⁻¹B` by round-off, and the mixer then
//! redistributes collective and yaw by far more than that, PANOC tolerance 10⁻³ on ‖γ·FPR‖ (z is in hover
//! shares: 0.1 % of the hover thrust), 300 iterations, L-BFGS memory 10,
//! warm start on.

pub mod model;
mod plan;
mod settings;

pub use settings::NmpcSettings;

use super::flight::{
    Command, Fallback, FlatReference, FlightController, Limited, RigidState, Status, Wrench,
};
use super::registry::Controller;
use super::settings::{Settings, SettingsError};
use crate::params::{DragModel, Vehicle};
use model::{RigidBody, State};
use nalgebra::{Vector3, Vector4};
use optimization_engine::constraints::Rectangle;
use optimization_engine::panoc::{PANOCCache, PANOCOptimizer};
use optimization_engine::{Problem, SolverError};
use plan::Plan;
use std::cell::RefCell;

/// The longest horizon, in steps (the plan is held in a fixed array).
pub const MAX_HORIZON: usize = 64;

/// What one solve did.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct SolveReport {
    /// PANOC iterations.
    pub iterations: usize,
    /// Wall time of the solve \[s\].
    pub seconds: f64,
    /// Whether the solver reached its tolerance.
    pub converged: bool,
    /// The cost of the plan (NaN if the solver failed).
    pub cost: f64,
}

/// The solver's workspace with the problem shape it was made for (4N, the
/// L-BFGS memory, the tolerance's bits).
type Workspace = Option<((usize, usize, u64), PANOCCache<f64>)>;

thread_local! {
    /// The solver's workspace, allocated once per thread and problem shape.
    static CACHE: RefCell<Workspace> = const { RefCell::new(None) };
}

/// NMPC controller (module doc).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NmpcController {
    model: RigidBody,
    drag: DragModel,
    s: NmpcSettings,
    /// m·g/4 \[N\].
    share: f64,
    /// cos `tilt_max`.
    cos_tilt_max: f64,
    inv_allocation: nalgebra::Matrix4<f64>,
    /// The plan: 4N thrusts in hover shares.
    plan: [f64; 4 * MAX_HORIZON],
    /// When the plan was made; `None` before the first solve.
    solved_at: Option<f64>,
    /// The status of the plan's solve.
    plan_status: Status,
    last: SolveReport,
    stats: SolveStats,
}

/// Solves since the last reset.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct SolveStats {
    /// Number of solves.
    pub solves: usize,
    /// Solves that did not converge.
    pub not_converged: usize,
    /// Total iterations.
    pub iterations: usize,
    /// Most iterations in one solve.
    pub max_iterations: usize,
    /// Longest solve \[s\].
    pub max_seconds: f64,
    /// Total solve time \[s\].
    pub total_seconds: f64,
}

impl NmpcController {
    /// The settings in use.
    pub fn settings(&self) -> &NmpcSettings {
        &self.s
    }

    /// A controller whose prediction model is `vehicle` with drag model
    /// `drag` and the airframe of the nearest preset.
    pub fn new(
        vehicle: Vehicle,
        drag: DragModel,
        settings: NmpcSettings,
    ) -> Result<Self, SettingsError> {
        settings.validate()?;
        super::settings::vehicle_ok(&vehicle)?;
        let mixer = NmpcSettings::airframe(&vehicle).mixer();
        Ok(Self {
            model: RigidBody {
                vehicle,
                drag,
                allocation: *mixer.allocation(),
            },
            drag,
            s: settings,
            share: 0.25 * vehicle.mass * vehicle.gravity,
            cos_tilt_max: settings.limits.tilt_max.cos(),
            inv_allocation: *mixer.inverse(),
            plan: [0.0; 4 * MAX_HORIZON],
            solved_at: None,
            plan_status: Status::Nominal,
            last: SolveReport::default(),
            stats: SolveStats::default(),
        })
    }

    /// The prediction model.
    pub fn model(&self) -> &RigidBody {
        &self.model
    }

    /// The report of the last solve.
    pub fn last_solve(&self) -> &SolveReport {
        &self.last
    }

    /// Every solve since the last reset.
    pub fn stats(&self) -> &SolveStats {
        &self.stats
    }

    /// The current plan: N rotor-thrust vectors \[N\].
    pub fn plan(&self) -> impl Iterator<Item = Vector4<f64>> + '_ {
        (0..self.s.horizon).map(|k| {
            Vector4::new(
                self.plan[4 * k],
                self.plan[4 * k + 1],
                self.plan[4 * k + 2],
                self.plan[4 * k + 3],
            ) * self.share
        })
    }

    /// The states the plan predicts from `x` (its own x₀), x₀ … x_N.
    pub fn predict(&self, x: &RigidState) -> Vec<State> {
        let mut out = vec![x.to_vector()];
        for f in self.plan() {
            let next = self.model.step(out.last().expect("x0"), &f, self.s.period);
            out.push(next);
        }
        out
    }

    /// The cost of a plan `z` (4N thrusts in hover shares) from `x` for
    /// the reference `r`, and its gradient (for the tests).
    pub fn cost_and_gradient(
        &self,
        x: &RigidState,
        r: &FlatReference,
        z: &[f64],
    ) -> (f64, Vec<f64>) {
        let hz = self.horizon_of(r);
        let plan = Plan {
            ctl: self,
            x0: x.to_vector(),
            hz: &hz,
        };
        let mut g = vec![0.0; 4 * self.s.horizon];
        plan.gradient(z, &mut g);
        (plan.cost(z), g)
    }

    /// One solve from `x` for `r`, starting from `z` (overwritten with the
    /// result); the report.
    fn solve(&self, x: &RigidState, r: &FlatReference, z: &mut [f64]) -> (SolveReport, bool) {
        let hz = self.horizon_of(r);
        let plan = Plan {
            ctl: self,
            x0: x.to_vector(),
            hz: &hz,
        };
        let n = 4 * self.s.horizon;
        let lo = [self.s.limits.thrust_min_ratio; 4 * MAX_HORIZON];
        let hi = [self.s.limits.thrust_max_ratio; 4 * MAX_HORIZON];
        let bounds = Rectangle::new(Some(&lo[..n]), Some(&hi[..n]));
        let df = |u: &[f64], g: &mut [f64]| -> Result<(), SolverError> {
            plan.gradient(u, g);
            Ok(())
        };
        let f = |u: &[f64], c: &mut f64| -> Result<(), SolverError> {
            *c = plan.cost(u);
            Ok(())
        };
        let problem = Problem::new(&bounds, df, f);
        let key = (n, self.s.lbfgs_memory, self.s.tolerance.to_bits());
        let start = std::time::Instant::now();
        let result = CACHE.with(|cell| {
            let mut slot = cell.borrow_mut();
            if slot.as_ref().map(|(k, _)| *k) != Some(key) {
                *slot = Some((
                    key,
                    PANOCCache::new(n, self.s.tolerance, self.s.lbfgs_memory),
                ));
            }
            let (_, cache) = slot.as_mut().expect("just set");
            let mut opt = PANOCOptimizer::new(problem, cache).with_max_iter(self.s.max_iterations);
            opt.solve(&mut z[..n])
        });
        let seconds = start.elapsed().as_secs_f64();
        match result {
            Ok(st) => {
                let finite = z[..n].iter().all(|v| v.is_finite());
                (
                    SolveReport {
                        iterations: st.iterations(),
                        seconds,
                        converged: st.has_converged() && finite,
                        cost: st.cost_value(),
                    },
                    finite,
                )
            }
            Err(_) => (
                SolveReport {
                    iterations: self.s.max_iterations,
                    seconds,
                    converged: false,
                    cost: f64::NAN,
                },
                false,
            ),
        }
    }

    /// The wrench of the plan's input k.
    fn wrench_of(&self, plan: &[f64], k: usize) -> (Wrench, Limited) {
        let z = Vector4::new(
            plan[4 * k],
            plan[4 * k + 1],
            plan[4 * k + 2],
            plan[4 * k + 3],
        );
        let tol = 1e-9 * self.s.limits.thrust_max_ratio;
        let on_bound = z.iter().any(|&c| {
            c <= self.s.limits.thrust_min_ratio + tol || c >= self.s.limits.thrust_max_ratio - tol
        });
        let w = self.model.wrench(&(z * self.share));
        (
            Wrench {
                thrust: w[0],
                torque: Vector3::new(w[1], w[2], w[3]),
            },
            Limited {
                thrust: on_bound,
                tilt: false,
            },
        )
    }

    /// The initial guess of a solve: the last plan shifted by one step, or
    /// the reference thrust everywhere.
    fn initial_guess(&self, hz_ref: &Vector4<f64>) -> [f64; 4 * MAX_HORIZON] {
        let n = self.s.horizon;
        let mut z = [0.0; 4 * MAX_HORIZON];
        if self.s.warm_start && self.solved_at.is_some() {
            z[..4 * (n - 1)].copy_from_slice(&self.plan[4..4 * n]);
            let last: [f64; 4] = self.plan[4 * (n - 1)..4 * n].try_into().expect("4");
            z[4 * (n - 1)..4 * n].copy_from_slice(&last);
        } else {
            for k in 0..n {
                z[4 * k..4 * k + 4].copy_from_slice(hz_ref.as_slice());
            }
        }
        z
    }

    /// Solves at (t, x, r) and returns the new plan, its status and report,
    /// leaving `self` unchanged.
    fn replan(
        &self,
        x: &RigidState,
        r: &FlatReference,
    ) -> ([f64; 4 * MAX_HORIZON], Status, SolveReport) {
        let z_ref = self.horizon_of(r).z_ref;
        let mut z = self.initial_guess(&z_ref);
        let (report, finite) = self.solve(x, r, &mut z);
        if !finite {
            // Keep the previous plan shifted, or the reference thrust.
            let mut keep = self.initial_guess(&z_ref);
            if self.solved_at.is_none() || !self.s.warm_start {
                for k in 0..self.s.horizon {
                    keep[4 * k..4 * k + 4].copy_from_slice(z_ref.as_slice());
                }
            }
            z = keep;
        }
        let (_, limited) = self.wrench_of(&z, 0);
        let status = if report.converged {
            Status::from_limits(limited)
        } else {
            Status::Fallback {
                reason: Fallback::NotConverged,
                limited,
            }
        };
        (z, status, report)
    }
}

impl FlightController for NmpcController {
    fn name(&self) -> &'static str {
        Self::NAME
    }

    fn reset(&mut self) {
        self.solved_at = None;
        self.plan = [0.0; 4 * MAX_HORIZON];
        self.plan_status = Status::Nominal;
        self.last = SolveReport::default();
        self.stats = SolveStats::default();
    }

    fn control(&mut self, t: f64, dt: f64, x: &RigidState, r: &FlatReference) -> Command {
        if !(x.is_finite() && r.is_finite() && t.is_finite()) {
            let v = &self.model.vehicle;
            return Command {
                wrench: Wrench {
                    thrust: v.mass * v.gravity,
                    torque: Vector3::zeros(),
                },
                status: Status::Fallback {
                    reason: Fallback::NonFinite,
                    limited: Limited::default(),
                },
            };
        }
        let h = self.s.period;
        let due = match self.solved_at {
            None => true,
            Some(t0) => t - t0 >= h * (1.0 - 1e-9),
        };
        if due && dt > 0.0 {
            let (plan, status, report) = self.replan(x, r);
            self.plan = plan;
            self.plan_status = status;
            self.solved_at = Some(t);
            self.last = report;
            let s = &mut self.stats;
            s.solves += 1;
            s.not_converged += usize::from(!report.converged);
            s.iterations += report.iterations;
            s.max_iterations = s.max_iterations.max(report.iterations);
            s.max_seconds = s.max_seconds.max(report.seconds);
            s.total_seconds += report.seconds;
        } else if self.solved_at.is_none() {
            // dt = 0 and no plan: solve, send, forget.
            let (plan, status, _) = self.replan(x, r);
            let (wrench, _) = self.wrench_of(&plan, 0);
            return Command { wrench, status };
        }
        let t0 = self.solved_at.expect("planned");
        let k = (((t - t0) / h + 1e-9).floor().max(0.0) as usize).min(self.s.horizon - 1);
        let (wrench, limited) = self.wrench_of(&self.plan, k);
        let status = match self.plan_status {
            Status::Fallback { reason, .. } => Status::Fallback { reason, limited },
            _ => Status::from_limits(limited),
        };
        Command { wrench, status }
    }
}

#[cfg(test)]
mod tests;
