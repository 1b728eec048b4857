//! Flatness-based control in successive loops for the real, four-input
//! quadrotor (thrust U1 and three body torques).
//!
//! # The four stages
//!
//! ```text
//! position ──► velocity ──► thrust inversion (eq. 14) ──► attitude ──► rates
//!  └─ translational chain ─┘                          └─ rotational chain ─┘
//! ```
//!
//! 1. **Translational chain** ([`Translational`], a two-block
//!    [`Blocks`](crate::chain::Blocks) run by [`SuccessiveLoops::through_stage`]):
//!    `ṗ = v_el`, `v̇_el = A/m + v`, with
//!    the aerodynamic force `A = −K·p` or `A = −K·v_el` ([`DragModel`]) and the
//!    virtual input `v = (U1/m)·R(η)e₃ − g e₃`, the thrust acceleration of the
//!    paper's eq. (13). The chain gives `v* = g₂⁻¹[ẋ₂* − f₂ − K₂e₂]`.
//! 2. **Thrust inversion** ([`ThrustInversion`], an explicit
//!    [`Stage`]): the thrust vector
//!    `T = m(v* + g e₃)` gives `U1 = |T|` (eq. 14) and the body z axis
//!    `b₃ = T/|T|`; with the desired yaw ψ_d, ZYX angles follow from
//!    `Rz(−ψ_d)·b₃ = [cφ sθ, −sφ, cφ cθ]`:
//!    `φ_d = atan2(−(−sψ b₃ₓ + cψ b₃ᵧ), √(a² + b₃z²))`, `θ_d = atan2(a, b₃z)`,
//!    `a = cψ b₃ₓ + sψ b₃ᵧ`.
//! 3. **Rotational chain** ([`EulerRotational`], run by another [`SuccessiveLoops`]):
//!    `η̇ = η̇`, `η̈ = M⁻¹(τ_η − C η̇)` (eq. 12 as corrected), so
//!    `τ_η = M(η)[ẋ₂* − K₂e₂] + C η̇`;
//! 4. **Body torques**: `τ_B = W⁻ᵀ τ_η` (ERRATA, eq. 8: τ_η = Wᵀτ_B).
//!
//! The only quadrotor-specific step is the algebraic stage (v*, ψ_d) ↦
//! (U1, φ_d, θ_d), which is also where the thrust and tilt limits live; both
//! chains are plain instances of the generic law.
//!
//! # Rejecting what the model leaves out
//!
//! Two options of [`Rejection`], both off by default:
//!
//! * **compensation** — an estimate F̂ (inertial force, N) and τ̂ (body
//!   torque, N·m), handed over each step by
//!   [`FlightController::set_disturbance`], enters the inversion: the
//!   velocity block's drift is `(A + F̂)/m`, so
//!   `v* = ẋ₂* − (A + F̂)/m − K₂e₂`, and `τ_B = W⁻ᵀτ_η − τ̂`. With the exact
//!   constant disturbance the closed loop has the disturbance-free error
//!   dynamics, so the steady error is zero to round-off.
//! * **integral action** — an augmented first block `ξ̇ = p − p_r` with gain
//!   K₀ ([`IntegralTranslational`]), ξ integrated by the controller over its
//!   period (explicit Euler), clamped to `±integral_limit` per axis and
//!   cleared by `reset()`.
//!
//! # Exact derivatives of the desired attitude
//!
//! The rotational chain needs η_d, η̇_d and η̈_d, so the stage needs v*, v̇*
//! and v̈*. With [`DerivativeMode::Exact`] they are the derivatives along the
//! model's motion from the current state: the chain evaluates its blocks on
//! Taylor jets of the states, and the velocity block's input, the thrust
//! acceleration `(U1/m)R(η)e₃ − g e₃`, is carried on jets of the measured
//! attitude (η̇ = W⁻¹ω) and of U1 from the stage's own inversion
//! ([`SuccessiveLoops::through_stage`]). Nothing is differentiated by hand,
//! nothing numerically. With [`DerivativeMode::FeedForward`] the derivatives
//! of v* are replaced by those of the reference's own thrust acceleration
//! `v_r = p̈_r − f₂(p_r, ṗ_r)`, from the reference's jerk and snap only; η_d
//! itself is still computed from v*. On the reference (zero errors) the two
//! modes give the same command; away from it the exact mode keeps the
//! attitude chain's error dynamics exactly linear, the feed-forward mode
//! does not.
//!
//! # Limits: clamp and report
//!
//! Every command is finite. For `T = m(v* + g e₃)`:
//!
//! * **tilt** — if the angle between T and e₃ exceeds `tilt_max` (this
//!   includes `T_z ≤ 0`), b₃ is moved onto the cone of half-angle `tilt_max`
//!   in the same azimuth (straight up if T has no horizontal part), and
//!   [`Limited::tilt`] is set;
//! * **thrust** — `U1 = b₃·T` (|T| when the tilt is not clamped) is clamped to
//!   `[thrust_min, thrust_max]` and [`Limited::thrust`] is set; a clamped
//!   thrust has zero derivative. If |T| is below `1e-9·m·g` (or not finite),
//!   the direction is undefined: b₃ = e₃ with zero derivatives and the thrust
//!   is `thrust_min`, reported as limited;
//! * **singular attitude** — if the *measured* pitch is at the Euler-angle
//!   singularity ([`is_singular`](crate::quadrotor::is_singular): |cos θ| below
//!   [`SINGULAR_COS`](crate::quadrotor::SINGULAR_COS)), where W⁻¹ and M⁻¹ do not exist, the thrust is kept and the
//!   torque is a pure rate damper `τ_B = −J·K_rate·ω`; [`FlatnessOutput::singular`]
//!   is set. The desired attitude itself is never singular, since
//!   `tilt_max < 90°`.
//!
//! # Example
//!
//! ```
//! use flatloops::control::flatness::{flat_state, FlatnessController, FlatnessSettings};
//! use flatloops::control::{FlatReference, FlightController};
//! use flatloops::trajectory::{EllipseHelix, Reference};
//! use flatloops::{DragModel, Vehicle};
//!
//! let vehicle = Vehicle::paper();
//! let settings = FlatnessSettings::for_vehicle(&vehicle);
//! let mut ctl = FlatnessController::new(vehicle, DragModel::Position, settings).unwrap();
//! let helix = EllipseHelix {
//!     center: [0.0, 0.0], semi_axes: [2.0, 2.0], period: 20.0,
//!     phase: 0.0, climb_rate: 0.1, start_height: 1.0,
//! };
//! let r = FlatReference { position: helix.jet(0.0), yaw: [0.0; 5] };
//! let x = flat_state(&vehicle, DragModel::Position, &r); // on the reference
//! let cmd = ctl.control(0.0, 1e-3, &x, &r);
//! assert!(ctl.last().e_position.norm() < 1e-12);
//! assert!(cmd.wrench.thrust > 0.0 && !cmd.limited().tilt);
//! ```

mod chains;
mod flat_output;
mod settings;
#[cfg(test)]
mod tests;
mod thrust;

pub use chains::{EulerRotational, IntegralTranslational, Translational};
pub use flat_output::{flat_attitude, flat_state};
pub use settings::{DerivativeMode, FlatnessSettings, Rejection, SettingsError};
pub use thrust::{InversionLimits, InversionReport, ThrustInversion};
// The attitude helpers live with the attitude kinematics; re-exported here
// where the controller's users have found them.
pub use crate::quadrotor::attitude::{euler_zyx, euler_zyx_trig, quaternion_zyx, wrap_pi};

use crate::chain::{derivatives, vector_jet, Scalar, Stage, SuccessiveLoops, Taylor};
use crate::control::flight::{
    Command, Disturbance, Fallback, FlatReference, FlightController, Limited, RigidState, Status,
    Wrench,
};
use crate::control::registry::Controller;
use crate::control::settings::vehicle_ok;
use crate::params::{DragModel, Vehicle};
use crate::quadrotor::attitude::w_inv_trig;
use nalgebra::Vector3;
use num_traits::Zero;

/// The jet the controller works on: value and three derivatives (the
/// translational chain needs the reference's snap for η̈_d).
type Jet = Taylor<4>;

/// Everything one step of the [`FlatnessController`] computed.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct FlatnessOutput {
    /// The command.
    pub wrench: Wrench,
    /// Which limits were applied.
    pub limited: Limited,
    /// The measured attitude was at the Euler-angle singularity (rate damper used).
    pub singular: bool,
    /// Translational virtual input v* \[m/s²\] and its derivatives as used.
    pub v: [Vector3<f64>; 3],
    /// Thrust requested before clamping \[N\].
    pub thrust_requested: f64,
    /// Measured Euler angles η \[rad\].
    pub eta: Vector3<f64>,
    /// η_d, η̇_d, η̈_d (ψ_d unwrapped to within π of the measured ψ).
    pub eta_d: [Vector3<f64>; 3],
    /// Translational e₁ = p − p_r \[m\].
    pub e_position: Vector3<f64>,
    /// Translational e₂ = v_el − x₂* \[m/s\].
    pub e_velocity: Vector3<f64>,
    /// Rotational e₁ = η − η_d \[rad\] (yaw wrapped).
    pub e_attitude: Vector3<f64>,
    /// Rotational e₂ = η̇ − x₂* \[rad/s\].
    pub e_rate: Vector3<f64>,
    /// Generalized torque τ_η \[N·m\].
    pub tau_eta: Vector3<f64>,
    /// The integral of the position error ξ used in this step \[m·s\]
    /// (zero without integral action).
    pub integral: Vector3<f64>,
}

/// The realizable successive-loops controller (see the module documentation).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FlatnessController {
    vehicle: Vehicle,
    translational: Translational,
    rotational: EulerRotational,
    position_loops: SuccessiveLoops<3, 2>,
    attitude_loops: SuccessiveLoops<3, 2>,
    /// The chain with the integral block, when integral action is on.
    integral_loops: Option<SuccessiveLoops<3, 3>>,
    settings: FlatnessSettings,
    limits: InversionLimits,
    last: FlatnessOutput,
    /// ξ = ∫(p − p_r) dt, clamped \[m·s\].
    integral: Vector3<f64>,
    /// The last estimate handed over by `set_disturbance`.
    disturbance: Disturbance,
}

impl FlatnessController {
    /// A controller whose model is `vehicle` with drag model `drag`.
    pub fn new(
        vehicle: Vehicle,
        drag: DragModel,
        settings: FlatnessSettings,
    ) -> Result<Self, SettingsError> {
        vehicle_ok(&vehicle)?;
        settings.validate()?;
        let v3 = Vector3::from;
        // Gains were validated above, so the chains cannot refuse them.
        let position_loops =
            SuccessiveLoops::new([v3(settings.k_position), v3(settings.k_velocity)])
                .map_err(|_| SettingsError::new("k_position", f64::NAN, "finite and > 0"))?;
        let attitude_loops =
            SuccessiveLoops::new([v3(settings.k_attitude), v3(settings.k_rate)])
                .map_err(|_| SettingsError::new("k_attitude", f64::NAN, "finite and > 0"))?;
        let integral_loops = if settings.rejection.integral() {
            let k = [
                settings.rejection.k_integral,
                settings.k_position,
                settings.k_velocity,
            ];
            Some(
                SuccessiveLoops::new(k.map(v3))
                    .map_err(|_| SettingsError::new("rejection.k_integral", f64::NAN, "> 0"))?,
            )
        } else {
            None
        };
        let (thrust_min, thrust_max) = settings
            .limits
            .thrust_bounds(vehicle.mass * vehicle.gravity);
        Ok(Self {
            vehicle,
            translational: Translational::new(&vehicle, drag),
            rotational: EulerRotational::new(vehicle),
            position_loops,
            attitude_loops,
            integral_loops,
            settings,
            limits: InversionLimits::new(
                settings.limits.tilt_max,
                thrust_min,
                thrust_max,
                1e-9 * vehicle.mass * vehicle.gravity,
            ),
            last: FlatnessOutput::default(),
            integral: Vector3::zeros(),
            disturbance: Disturbance::default(),
        })
    }

    /// The settings.
    pub fn settings(&self) -> &FlatnessSettings {
        &self.settings
    }

    /// The controller's model of the vehicle.
    pub fn vehicle(&self) -> &Vehicle {
        &self.vehicle
    }

    /// The drag model the controller assumes.
    pub fn drag(&self) -> DragModel {
        self.translational.drag
    }

    /// Everything the last [`FlightController::control`] call computed.
    pub fn last(&self) -> &FlatnessOutput {
        &self.last
    }

    /// The disturbance estimate in use (zero unless compensation is on).
    pub fn disturbance(&self) -> Disturbance {
        if self.settings.rejection.compensate {
            self.disturbance
        } else {
            Disturbance::default()
        }
    }

    /// The integral of the position error ξ \[m·s\] (zero without integral action).
    pub fn integral(&self) -> Vector3<f64> {
        self.integral
    }

    /// Sets ξ (each component clamped to `±integral_limit`), e.g. to
    /// resume a flight; ignored without integral action.
    pub fn set_integral(&mut self, xi: Vector3<f64>) {
        if self.integral_loops.is_some() {
            let lim = self.settings.rejection.integral_limit;
            self.integral = xi.map(|v| v.clamp(-lim, lim));
        }
    }

    /// One evaluation of the four stages at the current integral ξ and
    /// disturbance estimate (nothing is changed).
    pub fn evaluate(&self, x: &RigidState, r: &FlatReference) -> FlatnessOutput {
        let rot = x.attitude.to_rotation_matrix();
        let (eta, trig) = euler_zyx_trig(rot.matrix());
        let w_inv = w_inv_trig(&trig);
        let eta_dot = w_inv.map_or(Vector3::zeros(), |w| w * x.omega);
        let stage = ThrustInversion::new(
            self.vehicle.mass,
            self.vehicle.gravity,
            self.limits,
            Some((eta, trig)),
        );

        // Stage 1: the translational chain through the thrust stage, with
        // the attitude moving as η̇ = W⁻¹ω.
        let dist = self.disturbance();
        let translational = Translational {
            disturbance: dist.force / self.vehicle.mass,
            ..self.translational
        };
        let free = Vector3::new(Jet::zero(), Jet::zero(), Taylor::from_derivatives(&r.yaw));
        let upper = match &self.integral_loops {
            None => {
                let y: Vector3<Jet> =
                    Vector3::from_fn(|i, _| Taylor::from_derivatives(&[eta[i], eta_dot[i]]));
                let reference = vector_jet::<3, 5>(&r.position.d);
                self.position_loops
                    .through_stage(
                        &translational,
                        &stage,
                        &[x.position, x.velocity],
                        &y,
                        &free,
                        &reference,
                    )
                    .map(|up| (up.virtual_input, up.errors[0], up.errors[1]))
            }
            Some(loops) => {
                // One block more: jets one order longer, and the integral
                // block's reference [0, p_r, ṗ_r, …] (see IntegralTranslational).
                let y: Vector3<Taylor<5>> =
                    Vector3::from_fn(|i, _| Taylor::from_derivatives(&[eta[i], eta_dot[i]]));
                let free5 = free.map(|s| s.resize::<5>());
                let d = &r.position.d;
                let reference: Vector3<Taylor<6>> = Vector3::from_fn(|i, _| {
                    Taylor::from_derivatives(&[0.0, d[0][i], d[1][i], d[2][i], d[3][i], d[4][i]])
                });
                loops
                    .through_stage(
                        &IntegralTranslational(translational),
                        &stage,
                        &[self.integral, x.position, x.velocity],
                        &y,
                        &free5,
                        &reference,
                    )
                    .map(|up| {
                        let v = up.virtual_input.map(|s| s.resize::<4>());
                        (v, x.position - d[0], up.errors[2])
                    })
            }
        };
        let Ok((mut v, e_position, e_velocity)) = upper else {
            return self.fallback(x, f64::NAN);
        };
        if let DerivativeMode::FeedForward = self.settings.derivatives {
            // v_r = p̈_r − A(p_r, ṗ_r)/m from the reference alone.
            let d = &r.position.d;
            let vr = vector_jet::<3, 4>(&[d[2], d[3], d[4]])
                - self.translational.drag_acceleration(
                    &vector_jet(&[d[0], d[1], d[2]]),
                    &vector_jet(&[d[1], d[2], d[3]]),
                );
            for i in 0..3 {
                v[i].c[1..].copy_from_slice(&vr[i].c[1..]);
            }
        }

        // Stage 2: thrust inversion; η_d is needed to the second derivative.
        let to3 = |v: &Vector3<Jet>| v.map(|s| s.resize::<3>());
        let (w, mut eta_d, report) = stage.invert(&to3(&v), &to3(&free));
        let u1 = w[0].value();
        let Some(w_inv) = w_inv else {
            let mut out = self.fallback(x, u1);
            out.limited = report.limited;
            return out;
        };

        // Stage 3: rotational chain on the measured Euler angles, ψ_d
        // unwrapped to within π of the measured ψ.
        eta_d[2].c[0] = eta[2] + wrap_pi(eta_d[2].c[0] - eta[2]);
        let out_att = match self.attitude_loops.control(
            &self.rotational.at(&eta, &trig),
            &[eta, eta_dot],
            &eta_d,
        ) {
            Ok(o) => o,
            Err(_) => {
                let mut out = self.fallback(x, u1);
                out.limited = report.limited;
                return out;
            }
        };
        let tau_eta = out_att.u;

        // Stage 4: body torques τ_B = W⁻ᵀ τ_η, less the estimated torque.
        let tau_b = w_inv.transpose() * tau_eta - dist.torque;
        let out = FlatnessOutput {
            wrench: Wrench {
                thrust: u1,
                torque: tau_b,
            },
            limited: report.limited,
            singular: false,
            v: [0, 1, 2].map(|k| derivatives(&v, k)),
            thrust_requested: report.thrust_requested,
            eta,
            eta_d: [0, 1, 2].map(|k| derivatives(&eta_d, k)),
            e_position,
            e_velocity,
            e_attitude: out_att.errors[0],
            e_rate: out_att.errors[1],
            tau_eta,
            integral: self.integral,
        };
        if out.wrench.thrust.is_finite() && tau_b.iter().all(|v| v.is_finite()) {
            out
        } else {
            let mut f = self.fallback(x, u1);
            f.limited = out.limited;
            f
        }
    }

    /// The singular/non-finite rule: thrust kept (clamped; `thrust_min` if not
    /// finite), torque a pure rate damper `−J·K_rate·ω` (zero if ω is not finite).
    fn fallback(&self, x: &RigidState, thrust: f64) -> FlatnessOutput {
        let stage =
            ThrustInversion::new(self.vehicle.mass, self.vehicle.gravity, self.limits, None);
        let (u1, clamped) = stage.clamp(thrust);
        let j = Vector3::new(self.vehicle.ixx, self.vehicle.iyy, self.vehicle.izz);
        let damp = -j.component_mul(&Vector3::from(self.settings.k_rate).component_mul(&x.omega));
        let torque = if damp.iter().all(|v| v.is_finite()) {
            damp
        } else {
            Vector3::zeros()
        };
        FlatnessOutput {
            wrench: Wrench { thrust: u1, torque },
            limited: Limited {
                thrust: clamped,
                tilt: false,
            },
            singular: true,
            ..FlatnessOutput::default()
        }
    }
}

impl FlightController for FlatnessController {
    fn name(&self) -> &'static str {
        <Self as Controller>::NAME
    }

    fn reset(&mut self) {
        self.last = FlatnessOutput::default();
        self.integral = Vector3::zeros();
        self.disturbance = Disturbance::default();
    }

    fn set_disturbance(&mut self, estimate: &Disturbance) {
        self.disturbance = *estimate;
    }

    fn control(&mut self, _t: f64, dt: f64, x: &RigidState, r: &FlatReference) -> Command {
        self.last = self.evaluate(x, r);
        if self.integral_loops.is_some() && dt > 0.0 {
            // Explicit Euler over the control period, clamped (anti-windup);
            // a non-finite error leaves ξ as it was.
            let e = x.position - r.position.d[0];
            if e.iter().all(|v| v.is_finite()) {
                let lim = self.settings.rejection.integral_limit;
                self.integral = (self.integral + e * dt).map(|v| v.clamp(-lim, lim));
            }
        }
        let limited = self.last.limited;
        // A non-finite position, velocity or reference position surfaces as
        // a degenerate, thrust-limited thrust vector: only then are the
        // inputs checked.
        let status = if self.last.singular {
            Status::Fallback {
                reason: Fallback::at(x),
                limited,
            }
        } else if limited.thrust && !(x.is_finite() && r.is_finite()) {
            Status::Fallback {
                reason: Fallback::NonFinite,
                limited,
            }
        } else {
            Status::from_limits(limited)
        };
        Command {
            wrench: self.last.wrench,
            status,
        }
    }
}
