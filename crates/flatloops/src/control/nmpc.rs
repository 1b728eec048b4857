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
//! feed-forward body rate at t ([`attitude_feed_forward`]), and `z_r` the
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
//! the vehicle ([`Preset::nearest`]) with its lower end raised to 0.05 (so
//! the collective thrust is never zero) and its upper end lowered by 2 %
//! (paper 1.96, Crazyflie 2.36 hover shares): a plan exactly on a rotor's
//! limit is above it after `B⁻¹B` by round-off, and the mixer then
//! redistributes collective and yaw by far more than that, PANOC tolerance 10⁻³ on ‖γ·FPR‖ (z is in hover
//! shares: 0.1 % of the hover thrust), 300 iterations, L-BFGS memory 10,
//! warm start on.

pub mod model;

use super::baseline::attitude_feed_forward;
use super::flight::{
    Command, Fallback, FlatReference, FlightController, Limited, RigidState, Status, Wrench,
};
use super::registry::Controller;
use super::settings::{
    each3, field3, non_negative, positive, FlightLimits, Settings, SettingsError,
};
use crate::params::{DragModel, Preset, Vehicle};
use crate::quadrotor::mixer::Airframe;
use model::{RigidBody, State};
use nalgebra::{Vector3, Vector4};
use optimization_engine::constraints::Rectangle;
use optimization_engine::panoc::{PANOCCache, PANOCOptimizer};
use optimization_engine::{Problem, SolverError};
use std::cell::RefCell;

/// The longest horizon, in steps (the plan is held in a fixed array).
pub const MAX_HORIZON: usize = 64;

/// Horizon, weights, rotor box and solver settings of [`NmpcController`].
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields, default))]
pub struct NmpcSettings {
    /// Solve period and prediction step h \[s\], in (0, 0.1].
    pub period: f64,
    /// Horizon N \[steps\], 1 … [`MAX_HORIZON`].
    pub horizon: usize,
    /// Position weight per axis \[1/m²\], ≥ 0.
    pub w_position: [f64; 3],
    /// Velocity weight per axis \[s²/m²\], ≥ 0.
    pub w_velocity: [f64; 3],
    /// Thrust-direction weight on |b₃ − b₃,r|² \[–\], ≥ 0.
    pub w_tilt: f64,
    /// Heading weight on (b₁·n_r)² \[–\], ≥ 0.
    pub w_heading: f64,
    /// Body-rate weight per axis \[s²/rad²\], ≥ 0.
    pub w_rate: [f64; 3],
    /// Input weight on |z − z_r|² (z in hover shares) \[–\], > 0.
    pub w_input: f64,
    /// Factor on the last stage's ℓ \[–\], ≥ 0.
    pub terminal: f64,
    /// Weight of the tilt-limit penalty \[–\], ≥ 0.
    pub w_tilt_limit: f64,
    /// The limits, as for every controller: `tilt_max` \[rad\] is a soft
    /// constraint, `w_tilt_limit·max(0, cos tilt_max − b₃·e₃)²` in ℓ;
    /// `thrust_min_ratio` and `thrust_max_ratio` bound each rotor's thrust in
    /// multiples of its share of the weight m·g/4 (so the collective thrust
    /// in multiples of m·g when all four are equal), the box of the problem.
    pub limits: FlightLimits,
    /// Whether a solve starts from the last plan, shifted \[–\].
    pub warm_start: bool,
    /// PANOC's tolerance on ‖γ·FPR‖ \[–\], > 0.
    pub tolerance: f64,
    /// PANOC's iteration limit, ≥ 1.
    pub max_iterations: usize,
    /// L-BFGS memory, ≥ 1.
    pub lbfgs_memory: usize,
}

impl Default for NmpcSettings {
    fn default() -> Self {
        Self::for_vehicle(&Vehicle::paper())
    }
}

impl NmpcSettings {
    /// The airframe of the preset nearest to `vehicle`.
    fn airframe(vehicle: &Vehicle) -> Airframe {
        match Preset::nearest(vehicle) {
            Preset::Paper => Airframe::paper(),
            Preset::Crazyflie => Airframe::crazyflie(),
        }
    }
}

impl Settings for NmpcSettings {
    /// The defaults of the module doc.
    fn for_vehicle(vehicle: &Vehicle) -> Self {
        let a = Self::airframe(vehicle);
        let share = 0.25 * vehicle.mass * vehicle.gravity;
        Self {
            period: 0.02,
            horizon: 20,
            w_position: [20.0; 3],
            w_velocity: [2.0; 3],
            w_tilt: 1.0,
            w_heading: 1.0,
            w_rate: [0.01; 3],
            w_input: 0.1,
            terminal: 10.0,
            w_tilt_limit: 1e4,
            limits: FlightLimits {
                tilt_max: core::f64::consts::FRAC_PI_4,
                thrust_min_ratio: (a.thrust_min / share).max(0.05),
                thrust_max_ratio: 0.98 * a.thrust_max / share,
            },
            warm_start: true,
            tolerance: 1e-3,
            max_iterations: 300,
            lbfgs_memory: 10,
        }
    }

    fn validate(&self) -> Result<(), SettingsError> {
        if !(self.period > 0.0 && self.period <= 0.1) {
            return Err(SettingsError::new("period", self.period, "in (0, 0.1] s"));
        }
        if !(1..=MAX_HORIZON).contains(&self.horizon) {
            return Err(SettingsError::new(
                "horizon",
                self.horizon as f64,
                "1 ..= 64 steps",
            ));
        }
        each3(field3!(w_position), self.w_position, non_negative)?;
        each3(field3!(w_velocity), self.w_velocity, non_negative)?;
        non_negative("w_tilt", self.w_tilt)?;
        non_negative("w_heading", self.w_heading)?;
        each3(field3!(w_rate), self.w_rate, non_negative)?;
        positive("w_input", self.w_input)?;
        non_negative("terminal", self.terminal)?;
        non_negative("w_tilt_limit", self.w_tilt_limit)?;
        self.limits.validate()?;
        positive("tolerance", self.tolerance)?;
        if self.max_iterations == 0 {
            return Err(SettingsError::new("max_iterations", 0.0, ">= 1"));
        }
        if self.lbfgs_memory == 0 {
            return Err(SettingsError::new("lbfgs_memory", 0.0, ">= 1"));
        }
        Ok(())
    }
}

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

/// The reference over one horizon, sampled at `t + k h`, k = 0 … N.
#[derive(Debug, Clone, Copy)]
struct Horizon {
    p: [Vector3<f64>; MAX_HORIZON + 1],
    v: [Vector3<f64>; MAX_HORIZON + 1],
    b3: [Vector3<f64>; MAX_HORIZON + 1],
    n: [Vector3<f64>; MAX_HORIZON + 1],
    omega: Vector3<f64>,
    z_ref: Vector4<f64>,
}

/// One solve's problem: model, reference, initial state, weights.
struct Plan<'a> {
    ctl: &'a NmpcController,
    x0: State,
    hz: &'a Horizon,
}

impl Plan<'_> {
    /// The stage cost ℓ at step k and its gradient in x.
    #[inline]
    fn stage(&self, k: usize, x: &State) -> (f64, State) {
        let s = &self.ctl.s;
        let hz = self.hz;
        let scale = if k == s.horizon { s.terminal } else { 1.0 };
        let mut g = State::zeros();
        let mut c = 0.0;
        let q = x.fixed_rows::<4>(6).into_owned();
        for i in 0..3 {
            let ep = x[i] - hz.p[k][i];
            let ev = x[3 + i] - hz.v[k][i];
            let ew = x[10 + i] - hz.omega[i];
            c += s.w_position[i] * ep * ep + s.w_velocity[i] * ev * ev + s.w_rate[i] * ew * ew;
            g[i] = 2.0 * s.w_position[i] * ep;
            g[3 + i] = 2.0 * s.w_velocity[i] * ev;
            g[10 + i] = 2.0 * s.w_rate[i] * ew;
        }
        let b3 = RigidBody::b3(&q);
        let eb = b3 - hz.b3[k];
        let hd = RigidBody::b1(&q).dot(&hz.n[k]);
        let over = (self.ctl.cos_tilt_max - b3[2]).max(0.0);
        c += s.w_tilt * eb.norm_squared() + s.w_heading * hd * hd + s.w_tilt_limit * over * over;
        let a3 = eb * (2.0 * s.w_tilt) - Vector3::new(0.0, 0.0, 2.0 * s.w_tilt_limit * over);
        let gq = model::b3_adjoint(&q, &a3)
            + model::b1_adjoint(&q, &(hz.n[k] * (2.0 * s.w_heading * hd)));
        g.fixed_rows_mut::<4>(6).copy_from(&gq);
        (scale * c, g * scale)
    }

    /// The rotor thrusts of step k of `z`.
    #[inline]
    fn thrusts(&self, z: &[f64], k: usize) -> Vector4<f64> {
        Vector4::new(z[4 * k], z[4 * k + 1], z[4 * k + 2], z[4 * k + 3]) * self.ctl.share
    }

    /// The input cost of step k.
    #[inline]
    fn input_cost(&self, z: &[f64], k: usize) -> f64 {
        let d = Vector4::new(z[4 * k], z[4 * k + 1], z[4 * k + 2], z[4 * k + 3]) - self.hz.z_ref;
        self.ctl.s.w_input * d.norm_squared()
    }

    /// The cost of the plan `z` (4N thrusts in hover shares).
    fn cost(&self, z: &[f64]) -> f64 {
        let (m, h) = (&self.ctl.model, self.ctl.s.period);
        let mut x = self.x0;
        let mut c = 0.0;
        for k in 0..self.ctl.s.horizon {
            c += self.input_cost(z, k);
            x = m.step(&x, &self.thrusts(z, k), h);
            c += self.stage(k + 1, &x).0;
        }
        c
    }

    /// The predicted states x₀ … x_N of the plan `z`.
    fn trajectory(&self, z: &[f64], xs: &mut [State; MAX_HORIZON + 1]) {
        let (m, h) = (&self.ctl.model, self.ctl.s.period);
        xs[0] = self.x0;
        for k in 0..self.ctl.s.horizon {
            xs[k + 1] = m.step(&xs[k], &self.thrusts(z, k), h);
        }
    }

    /// The gradient of [`cost`](Self::cost): a forward sweep, then the
    /// adjoint backwards.
    fn gradient(&self, z: &[f64], grad: &mut [f64]) {
        let (m, h, n) = (&self.ctl.model, self.ctl.s.period, self.ctl.s.horizon);
        let mut xs = [State::zeros(); MAX_HORIZON + 1];
        self.trajectory(z, &mut xs);
        let mut lambda = self.stage(n, &xs[n]).1;
        for k in (0..n).rev() {
            let (gx, gf) = m.step_adjoint(&xs[k], &self.thrusts(z, k), h, &lambda);
            let d =
                Vector4::new(z[4 * k], z[4 * k + 1], z[4 * k + 2], z[4 * k + 3]) - self.hz.z_ref;
            let gz = gf * self.ctl.share + d * (2.0 * self.ctl.s.w_input);
            grad[4 * k..4 * k + 4].copy_from_slice(gz.as_slice());
            lambda = gx;
            if k > 0 {
                lambda += self.stage(k, &xs[k]).1;
            }
        }
    }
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

    /// The reference over the horizon (module doc).
    fn horizon_of(&self, r: &FlatReference) -> Horizon {
        let v = &self.model.vehicle;
        let d = &r.position.d;
        let h = self.s.period;
        let mut hz = Horizon {
            p: [Vector3::zeros(); MAX_HORIZON + 1],
            v: [Vector3::zeros(); MAX_HORIZON + 1],
            b3: [Vector3::z(); MAX_HORIZON + 1],
            n: [Vector3::y(); MAX_HORIZON + 1],
            omega: Vector3::zeros(),
            z_ref: Vector4::repeat(1.0),
        };
        let g = Vector3::new(0.0, 0.0, v.gravity);
        let mut thrust0 = v.mass * v.gravity;
        for k in 0..=self.s.horizon {
            let tau = k as f64 * h;
            // Σ d_j τ^j / j! and its derivatives.
            let taylor = |from: usize| {
                let mut acc = Vector3::zeros();
                let mut c = 1.0;
                for (j, dj) in d.iter().enumerate().skip(from) {
                    acc += dj * c;
                    c *= tau / (j + 1 - from) as f64;
                }
                acc
            };
            let (p, vel, a) = (taylor(0), taylor(1), taylor(2));
            let thrust_acc = a + g - v.drag_acceleration(self.drag, &p, &vel);
            let mut psi = 0.0;
            let mut c = 1.0;
            for (j, y) in r.yaw.iter().enumerate() {
                psi += y * c;
                c *= tau / (j + 1) as f64;
            }
            hz.p[k] = p;
            hz.v[k] = vel;
            let n = thrust_acc.norm();
            hz.b3[k] = if n > 1e-9 * v.gravity {
                thrust_acc / n
            } else {
                Vector3::z()
            };
            hz.n[k] = Vector3::new(-psi.sin(), psi.cos(), 0.0);
            if k == 0 {
                thrust0 = v.mass * n;
            }
        }
        hz.omega = attitude_feed_forward(r, v, Some(self.drag)).omega;
        let f = self.inv_allocation * Vector4::new(thrust0, 0.0, 0.0, 0.0) / self.share;
        hz.z_ref = f.map(|c| {
            c.clamp(
                self.s.limits.thrust_min_ratio,
                self.s.limits.thrust_max_ratio,
            )
        });
        hz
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
mod tests {
    use super::*;
    use crate::trajectory::{EllipseHelix, Reference};
    use nalgebra::UnitQuaternion;

    fn setup() -> (NmpcController, RigidState, FlatReference) {
        let v = Vehicle::crazyflie();
        let c = NmpcController::new(
            v,
            DragModel::Velocity,
            NmpcSettings {
                horizon: 6,
                ..NmpcSettings::for_vehicle(&v)
            },
        )
        .unwrap();
        let r = FlatReference {
            position: EllipseHelix::circle(1.0, 5.0, 0.1, 1.0).jet(0.3),
            yaw: [0.2, 0.1, 0.0, 0.0, 0.0],
        };
        let x = RigidState {
            position: r.position.d[0] + Vector3::new(0.1, -0.05, 0.02),
            velocity: Vector3::new(0.2, 0.1, -0.1),
            attitude: UnitQuaternion::from_euler_angles(0.1, -0.05, 0.3),
            omega: Vector3::new(0.5, -0.2, 0.1),
        };
        (c, x, r)
    }

    /// The same, tilted past the tilt limit, so that its penalty acts.
    fn tilted() -> (NmpcController, RigidState, FlatReference) {
        let (mut c, mut x, r) = setup();
        c.s.limits.tilt_max = 0.3;
        c.cos_tilt_max = c.s.limits.tilt_max.cos();
        x.attitude = UnitQuaternion::from_euler_angles(0.5, -0.2, 0.3);
        (c, x, r)
    }

    /// The gradient PANOC is given against central differences of the cost.
    #[test]
    fn cost_gradient_matches_central_differences() {
        for (c, x, r) in [setup(), tilted()] {
            check_gradient(&c, &x, &r);
        }
    }

    fn check_gradient(c: &NmpcController, x: &RigidState, r: &FlatReference) {
        let (x, r) = (*x, *r);
        let n = 4 * c.s.horizon;
        let z: Vec<f64> = (0..n)
            .map(|i| 1.0 + 0.1 * ((i as f64) * 0.77).sin())
            .collect();
        let (_, g) = c.cost_and_gradient(&x, &r, &z);
        for i in 0..n {
            let e = 1e-6;
            let mut zp = z.clone();
            let mut zm = z.clone();
            zp[i] += e;
            zm[i] -= e;
            let fd = (c.cost_and_gradient(&x, &r, &zp).0 - c.cost_and_gradient(&x, &r, &zm).0)
                / (2.0 * e);
            assert!(
                (fd - g[i]).abs() < 1e-6 * (1.0 + fd.abs()),
                "z[{i}]: {fd} vs {}",
                g[i]
            );
        }
    }

    #[test]
    fn settings_are_validated() {
        let ok = NmpcSettings::default();
        assert!(ok.validate().is_ok());
        let cases = [
            (NmpcSettings { horizon: 0, ..ok }, "horizon"),
            (NmpcSettings { horizon: 65, ..ok }, "horizon"),
            (NmpcSettings { period: 0.0, ..ok }, "period"),
            (NmpcSettings { w_input: 0.0, ..ok }, "w_input"),
            (
                NmpcSettings {
                    limits: FlightLimits {
                        thrust_max_ratio: 1.0,
                        ..ok.limits
                    },
                    ..ok
                },
                "limits.thrust_max_ratio",
            ),
            (
                NmpcSettings {
                    max_iterations: 0,
                    ..ok
                },
                "max_iterations",
            ),
            (
                NmpcSettings {
                    limits: FlightLimits {
                        tilt_max: 1.6,
                        ..ok.limits
                    },
                    ..ok
                },
                "limits.tilt_max",
            ),
        ];
        for (s, f) in cases {
            assert_eq!(s.validate().unwrap_err().field, f);
        }
    }
}
