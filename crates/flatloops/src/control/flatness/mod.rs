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
//! 1. **Translational chain** ([`Translational`], a [`StrictFeedback<3>`](crate::chain::StrictFeedback)
//!    run by a [`SuccessiveLoops<3>`]): `ṗ = v_el`, `v̇_el = A/m + v`, with
//!    the aerodynamic force `A = −K·p` or `A = −K·v_el` ([`DragModel`]) and the
//!    virtual input `v = (U1/m)·R(η)e₃ − g e₃`, the thrust acceleration of the
//!    paper's eq. (13). The chain gives `v* = g₂⁻¹[ẋ₂* − f₂ − K₂e₂]`.
//! 2. **Thrust inversion** ([`thrust_inversion`]): the thrust vector
//!    `T = m(v* + g e₃)` gives `U1 = |T|` (eq. 14) and the body z axis
//!    `b₃ = T/|T|`; with the desired yaw ψ_d, ZYX angles follow from
//!    `Rz(−ψ_d)·b₃ = [cφ sθ, −sφ, cφ cθ]`:
//!    `φ_d = atan2(−(−sψ b₃ₓ + cψ b₃ᵧ), √(a² + b₃z²))`, `θ_d = atan2(a, b₃z)`,
//!    `a = cψ b₃ₓ + sψ b₃ᵧ`.
//! 3. **Rotational chain** ([`EulerRotational`], another [`SuccessiveLoops<3>`]):
//!    `η̇ = η̇`, `η̈ = M⁻¹(τ_η − C η̇)` (eq. 12 as corrected), so
//!    `τ_η = M(η)[ẋ₂* − K₂e₂] + C η̇`;
//! 4. **Body torques**: `τ_B = W⁻ᵀ τ_η` (ERRATA, eq. 8: τ_η = Wᵀτ_B).
//!
//! The DESIGN leaves open whether the realizable quadrotor is an explicit
//! inversion stage between two chains or one chain with a general invertible
//! coupling. This module takes the **explicit inversion stage**: both chains
//! are plain instances of the generic two-block law, and the only
//! quadrotor-specific step is the algebraic map (v*, ψ_d) ↦ (U1, φ_d, θ_d),
//! which is also where the thrust and tilt limits live.
//!
//! # Exact derivatives of the desired attitude
//!
//! The rotational chain needs η_d, η̇_d and η̈_d. With
//! [`DerivativeMode::Exact`] they are the derivatives along the current
//! state, in closed form plus forward-mode second-order dual numbers
//! ([`Taylor2`]) through the thrust inversion:
//!
//! ```text
//! a  = (U1/m) R e₃ − g e₃ + f₂                 (the model's acceleration)
//! j  = (U̇1/m) R e₃ + (U1/m) R (ω × e₃) + ḟ₂    (its jerk; U̇1 = b₃·Ṫ, 0 if clamped)
//! v̇* = p⃛_r − K₁(a − p̈_r) − ḟ₂ − K₂(a − p̈_r + K₁(v_el − ṗ_r))
//! v̈* = p⁗_r − K₁(j − p⃛_r) − f̈₂ − K₂(j − p⃛_r + K₁(a − p̈_r))
//! ```
//!
//! with `ḟ₂ = −K v_el/m`, `f̈₂ = −K a/m` (position drag) or `ḟ₂ = −K a/m`,
//! `f̈₂ = −K j/m` (velocity drag). These use only the state and the reference
//! (ω enters through j), never a numerical difference. With
//! [`DerivativeMode::FeedForward`] the derivatives of v* are replaced by
//! those of the reference's own thrust acceleration `v_r = p̈_r − f₂(p_r, ṗ_r)`,
//! from the reference's jerk and snap only; η_d itself is still computed from
//! v*. On the reference (zero errors) the two modes give the same command;
//! away from it the exact mode keeps the attitude chain's error dynamics
//! exactly linear, the feed-forward mode does not.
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
//! * **singular attitude** — if the *measured* pitch is within `cos θ < 1e-6`
//!   of ±90°, where W⁻¹ and M⁻¹ do not exist, the thrust is kept and the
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

use crate::chain::{SecondOrder, SetpointJet, SuccessiveLoops};
use crate::control::flight::{
    Command, Fallback, FlatReference, FlightController, Limited, RigidState, Status, Wrench,
};
use crate::control::registry::Controller;
use crate::control::settings::vehicle_ok;
use crate::math::{asin, atan2, sin_cos, sqrt};
use crate::params::{DragModel, Vehicle};
use crate::quadrotor::attitude::{rotation_trig, w_inv_trig, w_trig, EulerTrig, SINGULAR_COS};
use crate::quadrotor::rotational::{coriolis_torque, inertia_matrix, solve_inertia};
use core::f64::consts::{FRAC_PI_2, PI, TAU};
use core::ops::{Add, Div, Mul, Neg, Sub};
use nalgebra::{Matrix3, Rotation3, UnitQuaternion, Vector3};

mod settings;
pub use settings::{DerivativeMode, FlatnessSettings, SettingsError};

// ---------------------------------------------------------------------------
// Second-order forward-mode dual numbers
// ---------------------------------------------------------------------------

/// A scalar function of time with its first two time derivatives,
/// `(f, ḟ, f̈)`: a truncated Taylor jet. Arithmetic on `Taylor2` is
/// forward-mode differentiation to second order, exact to rounding.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Taylor2 {
    /// f
    pub v: f64,
    /// ḟ
    pub d1: f64,
    /// f̈
    pub d2: f64,
}

impl Taylor2 {
    /// `(v, d1, d2)`.
    #[inline]
    pub const fn new(v: f64, d1: f64, d2: f64) -> Self {
        Self { v, d1, d2 }
    }

    /// A constant (zero derivatives).
    #[inline]
    pub const fn constant(v: f64) -> Self {
        Self::new(v, 0.0, 0.0)
    }

    /// `√self` (self.v > 0).
    #[inline]
    pub fn sqrt(self) -> Self {
        let r = sqrt(self.v);
        let r1 = self.d1 / (2.0 * r);
        let r2 = (self.d2 - 2.0 * r1 * r1) / (2.0 * r);
        Self::new(r, r1, r2)
    }

    /// `(sin self, cos self)`.
    #[inline]
    pub fn sin_cos(self) -> (Self, Self) {
        let (s, c) = sin_cos(self.v);
        let d1s = self.d1 * self.d1;
        (
            Self::new(s, c * self.d1, -s * d1s + c * self.d2),
            Self::new(c, -s * self.d1, -c * d1s - s * self.d2),
        )
    }

    /// Four-quadrant `atan2(y, x)` (not both zero).
    #[inline]
    pub fn atan2(y: Self, x: Self) -> Self {
        let r2 = x.v * x.v + y.v * y.v;
        let n = x.v * y.d1 - y.v * x.d1;
        let n1 = x.v * y.d2 - y.v * x.d2;
        let r21 = 2.0 * (x.v * x.d1 + y.v * y.d1);
        Self::new(atan2(y.v, x.v), n / r2, (n1 * r2 - n * r21) / (r2 * r2))
    }
}

impl Add for Taylor2 {
    type Output = Self;
    #[inline]
    fn add(self, o: Self) -> Self {
        Self::new(self.v + o.v, self.d1 + o.d1, self.d2 + o.d2)
    }
}

impl Sub for Taylor2 {
    type Output = Self;
    #[inline]
    fn sub(self, o: Self) -> Self {
        Self::new(self.v - o.v, self.d1 - o.d1, self.d2 - o.d2)
    }
}

impl Div for Taylor2 {
    type Output = Self;
    /// `self / o` (o.v ≠ 0).
    #[inline]
    fn div(self, o: Self) -> Self {
        let q = self.v / o.v;
        let q1 = (self.d1 - q * o.d1) / o.v;
        let q2 = (self.d2 - 2.0 * q1 * o.d1 - q * o.d2) / o.v;
        Self::new(q, q1, q2)
    }
}

impl Neg for Taylor2 {
    type Output = Self;
    #[inline]
    fn neg(self) -> Self {
        Self::new(-self.v, -self.d1, -self.d2)
    }
}

impl Mul for Taylor2 {
    type Output = Self;
    #[inline]
    fn mul(self, o: Self) -> Self {
        Self::new(
            self.v * o.v,
            self.d1 * o.v + self.v * o.d1,
            self.d2 * o.v + 2.0 * self.d1 * o.d1 + self.v * o.d2,
        )
    }
}

impl Mul<f64> for Taylor2 {
    type Output = Self;
    #[inline]
    fn mul(self, k: f64) -> Self {
        Self::new(self.v * k, self.d1 * k, self.d2 * k)
    }
}

/// Three [`Taylor2`] from a value and two derivative vectors.
#[inline]
fn jet3(v: &Vector3<f64>, d1: &Vector3<f64>, d2: &Vector3<f64>) -> [Taylor2; 3] {
    core::array::from_fn(|i| Taylor2::new(v[i], d1[i], d2[i]))
}

// ---------------------------------------------------------------------------
// Thrust inversion (eq. 14) with the clamp-and-report rule
// ---------------------------------------------------------------------------

/// Thrust and tilt limits of the inversion stage.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct InversionLimits {
    /// Largest angle between body z and e₃ \[rad\], in (0, π/2).
    pub tilt_max: f64,
    /// Least collective thrust \[N\].
    pub thrust_min: f64,
    /// Most collective thrust \[N\].
    pub thrust_max: f64,
    /// Below this |T| \[N\] the thrust direction is undefined (see module doc).
    pub floor: f64,
}

/// What the inversion stage gives the rotational chain.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AttitudeTarget {
    /// φ_d, θ_d, ψ_d with their first two derivatives.
    pub eta: [Taylor2; 3],
    /// Collective thrust U1 (after clamping) with its derivatives.
    pub thrust: Taylor2,
    /// Desired body z axis b₃ (value).
    pub b3: Vector3<f64>,
    /// Thrust requested before clamping, `b₃·T` \[N\] (|T| when the tilt is free).
    pub thrust_requested: f64,
    /// Angle between T and e₃ requested \[rad\] (π when T is degenerate).
    pub tilt_requested: f64,
    /// Which limits were applied.
    pub limited: Limited,
}

/// How b₃ is chosen, decided on values.
#[derive(Clone, Copy)]
enum Direction {
    /// |T| below the floor or not finite: b₃ = e₃.
    Degenerate,
    /// b₃ = T/|T|.
    Free,
    /// b₃ on the tilt cone at T's azimuth.
    Tilted,
    /// Tilt clamped and T vertical (downwards): b₃ = e₃.
    Upright,
}

#[inline]
fn direction(t: &Vector3<f64>, lim: &InversionLimits) -> (Direction, f64) {
    let h = sqrt(t[0] * t[0] + t[1] * t[1]);
    let norm = sqrt(h * h + t[2] * t[2]);
    if !(norm.is_finite() && norm > lim.floor) {
        return (Direction::Degenerate, PI);
    }
    let tilt = atan2(h, t[2]);
    if tilt <= lim.tilt_max {
        (Direction::Free, tilt)
    } else if h > lim.floor {
        (Direction::Tilted, tilt)
    } else {
        (Direction::Upright, tilt)
    }
}

#[inline]
fn clamp_thrust(raw: f64, lim: &InversionLimits) -> (f64, bool) {
    if raw.is_nan() || raw < lim.thrust_min {
        (lim.thrust_min, true)
    } else if raw > lim.thrust_max {
        (lim.thrust_max, true)
    } else {
        (raw, false)
    }
}

/// The value-level part of [`thrust_inversion`]: `(U1, b₃, thrust clamped)`.
/// Cheap: no derivatives, no angles.
#[inline]
pub fn thrust_value(t: &Vector3<f64>, lim: &InversionLimits) -> (f64, Vector3<f64>, bool) {
    let (dir, _) = direction(t, lim);
    let b3 = match dir {
        Direction::Degenerate | Direction::Upright => Vector3::z(),
        Direction::Free => t.normalize(),
        Direction::Tilted => {
            let (s, c) = sin_cos(lim.tilt_max);
            let h = sqrt(t[0] * t[0] + t[1] * t[1]);
            Vector3::new(s * t[0] / h, s * t[1] / h, c)
        }
    };
    if let Direction::Degenerate = dir {
        return (lim.thrust_min, b3, true);
    }
    let (u1, clamped) = clamp_thrust(b3.dot(t), lim);
    (u1, b3, clamped)
}

/// The inversion stage: from the thrust vector `T = m(v + g e₃)` \[N\] and the
/// desired yaw, both as jets, to U1 and (φ_d, θ_d, ψ_d) as jets, with the
/// clamp-and-report rule of the module documentation.
pub fn thrust_inversion(t: &[Taylor2; 3], yaw: Taylor2, lim: &InversionLimits) -> AttitudeTarget {
    let tv = Vector3::new(t[0].v, t[1].v, t[2].v);
    let (dir, tilt_requested) = direction(&tv, lim);
    let one = Taylor2::constant(1.0);
    let zero = Taylor2::constant(0.0);
    let mut limited = Limited::default();
    let b: [Taylor2; 3] = match dir {
        Direction::Degenerate | Direction::Upright => [zero, zero, one],
        Direction::Free => {
            let n = (t[0] * t[0] + t[1] * t[1] + t[2] * t[2]).sqrt();
            [t[0] / n, t[1] / n, t[2] / n]
        }
        Direction::Tilted => {
            let (s, c) = sin_cos(lim.tilt_max);
            let h = (t[0] * t[0] + t[1] * t[1]).sqrt();
            [t[0] / h * s, t[1] / h * s, Taylor2::constant(c)]
        }
    };
    if !matches!(dir, Direction::Free) {
        limited.tilt = !matches!(dir, Direction::Degenerate);
    }
    let (thrust, thrust_requested) = if let Direction::Degenerate = dir {
        limited.thrust = true;
        (Taylor2::constant(lim.thrust_min), 0.0)
    } else {
        let raw = b[0] * t[0] + b[1] * t[1] + b[2] * t[2];
        let (u1, clamped) = clamp_thrust(raw.v, lim);
        limited.thrust = clamped;
        (if clamped { Taylor2::constant(u1) } else { raw }, raw.v)
    };
    let (sy, cy) = yaw.sin_cos();
    let a = cy * b[0] + sy * b[1];
    let bb = cy * b[1] - sy * b[0];
    let phi = Taylor2::atan2(-bb, (a * a + b[2] * b[2]).sqrt());
    let theta = Taylor2::atan2(a, b[2]);
    AttitudeTarget {
        eta: [phi, theta, yaw],
        thrust,
        b3: Vector3::new(b[0].v, b[1].v, b[2].v),
        thrust_requested,
        tilt_requested,
        limited,
    }
}

// ---------------------------------------------------------------------------
// The two chains
// ---------------------------------------------------------------------------

/// The translational chain `ṗ = v_el`, `v̇_el = A/m + v` as a two-block
/// strict-feedback system (f₁ = 0, g₁ = g₂ = I, f₂ = A/m).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Translational {
    /// Mass m \[kg\].
    pub mass: f64,
    /// Aerodynamic coefficients `[Kx, Ky, Kz]`.
    pub k: Vector3<f64>,
    /// What the aerodynamic force depends on.
    pub drag: DragModel,
}

impl Translational {
    /// The chain of `vehicle` with drag model `drag`.
    pub fn new(vehicle: &Vehicle, drag: DragModel) -> Self {
        Self {
            mass: vehicle.mass,
            k: Vector3::from(vehicle.drag()),
            drag,
        }
    }

    /// `A/m = −K·src/m` for the drag model's source (position or velocity).
    #[inline]
    pub fn drag_acceleration(&self, pos: &Vector3<f64>, vel: &Vector3<f64>) -> Vector3<f64> {
        let src = match self.drag {
            DragModel::Position => pos,
            DragModel::Velocity => vel,
        };
        -self.k.component_mul(src) / self.mass
    }

    /// `(f₂, ḟ₂, f̈₂)` along a motion with position derivatives `d[0..4]`.
    #[inline]
    fn drag_jet(&self, d: &[Vector3<f64>; 4]) -> [Vector3<f64>; 3] {
        let s = match self.drag {
            DragModel::Position => 0,
            DragModel::Velocity => 1,
        };
        core::array::from_fn(|k| -self.k.component_mul(&d[s + k]) / self.mass)
    }
}

impl SecondOrder<3> for Translational {
    #[inline]
    fn drift(&self, x1: &Vector3<f64>, x2: &Vector3<f64>) -> Vector3<f64> {
        self.drag_acceleration(x1, x2)
    }
    #[inline]
    fn input_matrix(&self, _: &Vector3<f64>, _: &Vector3<f64>) -> Matrix3<f64> {
        Matrix3::identity()
    }
    #[inline]
    fn input_solve(
        &self,
        _: &Vector3<f64>,
        _: &Vector3<f64>,
        rhs: &Vector3<f64>,
    ) -> Option<Vector3<f64>> {
        Some(*rhs)
    }
}

/// The rotational chain in Euler angles, `η̇ = η̇`, `η̈ = M⁻¹(τ_η − Cη̇)`:
/// f₁ = 0, g₁ = I, f₂ = −M⁻¹Cη̇, g₂ = M⁻¹, input τ_η.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EulerRotational {
    /// The vehicle whose inertias enter M and C.
    pub vehicle: Vehicle,
    /// Trigonometric values of one η, reused when the chain asks at that η.
    cached: Option<(Vector3<f64>, [f64; 6])>,
}

impl EulerRotational {
    /// The rotational chain of `vehicle`.
    pub const fn new(vehicle: Vehicle) -> Self {
        Self {
            vehicle,
            cached: None,
        }
    }

    /// The same chain with the sines and cosines of `eta` precomputed.
    pub fn at(self, eta: &Vector3<f64>, t: &EulerTrig) -> Self {
        Self {
            cached: Some((*eta, [t.sphi, t.cphi, t.sth, t.cth, t.spsi, t.cpsi])),
            ..self
        }
    }

    #[inline]
    fn trig(&self, eta: &Vector3<f64>) -> EulerTrig {
        match self.cached {
            Some((e, c)) if e == *eta => EulerTrig {
                sphi: c[0],
                cphi: c[1],
                sth: c[2],
                cth: c[3],
                spsi: c[4],
                cpsi: c[5],
            },
            _ => EulerTrig::new(eta),
        }
    }
}

impl SecondOrder<3> for EulerRotational {
    #[inline]
    fn drift(&self, x1: &Vector3<f64>, x2: &Vector3<f64>) -> Vector3<f64> {
        let t = self.trig(x1);
        let c = coriolis_torque(&self.vehicle, &t, x2);
        solve_inertia(&self.vehicle, &t, &c).map_or(Vector3::repeat(f64::NAN), |v| -v)
    }
    #[inline]
    fn input_matrix(&self, x1: &Vector3<f64>, _: &Vector3<f64>) -> Matrix3<f64> {
        let t = self.trig(x1);
        inertia_matrix(&self.vehicle, &t)
            .try_inverse()
            .unwrap_or_else(|| Matrix3::repeat(f64::NAN))
    }
    #[inline]
    fn input_solve(
        &self,
        x1: &Vector3<f64>,
        _: &Vector3<f64>,
        rhs: &Vector3<f64>,
    ) -> Option<Vector3<f64>> {
        // g₂⁻¹ = M(η): a product, no inverse.
        let t = self.trig(x1);
        if t.cth.is_nan() || t.cth.abs() < SINGULAR_COS {
            return None;
        }
        Some(inertia_matrix(&self.vehicle, &t) * rhs)
    }
}

// ---------------------------------------------------------------------------
// The controller
// ---------------------------------------------------------------------------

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
}

/// The realizable successive-loops controller (see the module documentation).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FlatnessController {
    vehicle: Vehicle,
    translational: Translational,
    rotational: EulerRotational,
    position_loops: SuccessiveLoops<3>,
    attitude_loops: SuccessiveLoops<3>,
    settings: FlatnessSettings,
    limits: InversionLimits,
    last: FlatnessOutput,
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
        let position_loops = SuccessiveLoops::new(v3(settings.k_position), v3(settings.k_velocity))
            .map_err(|_| SettingsError::new("k_position", f64::NAN, "finite and > 0"))?;
        let attitude_loops = SuccessiveLoops::new(v3(settings.k_attitude), v3(settings.k_rate))
            .map_err(|_| SettingsError::new("k_attitude", f64::NAN, "finite and > 0"))?;
        let (thrust_min, thrust_max) = settings.limits.thrust_bounds(vehicle.mass * vehicle.gravity);
        Ok(Self {
            vehicle,
            translational: Translational::new(&vehicle, drag),
            rotational: EulerRotational::new(vehicle),
            position_loops,
            attitude_loops,
            settings,
            limits: InversionLimits {
                tilt_max: settings.limits.tilt_max,
                thrust_min,
                thrust_max,
                floor: 1e-9 * vehicle.mass * vehicle.gravity,
            },
            last: FlatnessOutput::default(),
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

    /// One evaluation of the four stages at time `t` (no internal state).
    pub fn evaluate(&self, x: &RigidState, r: &FlatReference) -> FlatnessOutput {
        let veh = &self.vehicle;
        let m = veh.mass;
        let g = veh.gravity;
        let tr = &self.translational;
        let (p, vel) = (x.position, x.velocity);
        let d = &r.position.d;

        // Stage 1: translational chain.
        let sp = SetpointJet {
            x: d[0],
            dx: d[1],
            ddx: d[2],
        };
        // g₁ = g₂ = I: the translational chain cannot be singular.
        let out_tr = match self.position_loops.control(tr, &p, &vel, &sp) {
            Ok(o) => o,
            Err(_) => return self.fallback(x, f64::NAN),
        };
        let v = out_tr.u;
        let ge3 = Vector3::new(0.0, 0.0, g);

        // Derivatives of v*.
        let (v1, v2) = match self.settings.derivatives {
            DerivativeMode::Exact => {
                let rot = x.attitude.to_rotation_matrix();
                let re3 = rot.matrix().column(2).into_owned();
                let (u1, b3, clamped) = thrust_value(&((v + ge3) * m), &self.limits);
                let f2 = tr.drag_acceleration(&p, &vel);
                let a = re3 * (u1 / m) - ge3 + f2;
                let (k1, k2) = (self.position_loops.k1(), self.position_loops.k2());
                let fd1 = match tr.drag {
                    DragModel::Position => -tr.k.component_mul(&vel) / m,
                    DragModel::Velocity => -tr.k.component_mul(&a) / m,
                };
                let ea = a - d[2];
                let ev = vel - d[1];
                let v1 = d[3]
                    - k1.component_mul(&ea)
                    - fd1
                    - k2.component_mul(&(ea + k1.component_mul(&ev)));
                let u1_dot = if clamped { 0.0 } else { b3.dot(&v1) * m };
                let j = re3 * (u1_dot / m) + rot * x.omega.cross(&Vector3::z()) * (u1 / m) + fd1;
                let fd2 = match tr.drag {
                    DragModel::Position => -tr.k.component_mul(&a) / m,
                    DragModel::Velocity => -tr.k.component_mul(&j) / m,
                };
                let ej = j - d[3];
                let v2 = d[4]
                    - k1.component_mul(&ej)
                    - fd2
                    - k2.component_mul(&(ej + k1.component_mul(&ea)));
                (v1, v2)
            }
            DerivativeMode::FeedForward => {
                let f = tr.drag_jet(&[d[0], d[1], d[2], d[3]]);
                (d[3] - f[1], d[4] - f[2])
            }
        };

        // Stage 2: thrust inversion.
        let tj = jet3(&((v + ge3) * m), &(v1 * m), &(v2 * m));
        let yaw = Taylor2::new(r.yaw[0], r.yaw[1], r.yaw[2]);
        let target = thrust_inversion(&tj, yaw, &self.limits);
        let u1 = target.thrust.v;

        // Stage 3: rotational chain on the measured Euler angles.
        let rot = x.attitude.to_rotation_matrix();
        let (eta, trig) = euler_zyx_trig(rot.matrix());
        let w_inv = match w_inv_trig(&trig) {
            Some(w) if trig.cth.abs() >= SINGULAR_COS => w,
            _ => {
                let mut out = self.fallback(x, u1);
                out.limited = target.limited;
                return out;
            }
        };
        let eta_dot = w_inv * x.omega;
        let e = &target.eta;
        let psi_d = eta[2] + wrap_pi(e[2].v - eta[2]);
        let sp_att = SetpointJet {
            x: Vector3::new(e[0].v, e[1].v, psi_d),
            dx: Vector3::new(e[0].d1, e[1].d1, e[2].d1),
            ddx: Vector3::new(e[0].d2, e[1].d2, e[2].d2),
        };
        let out_att = match self.attitude_loops.control(
            &self.rotational.at(&eta, &trig),
            &eta,
            &eta_dot,
            &sp_att,
        ) {
            Ok(o) => o,
            Err(_) => {
                let mut out = self.fallback(x, u1);
                out.limited = target.limited;
                return out;
            }
        };
        let tau_eta = out_att.u;

        // Stage 4: body torques τ_B = W⁻ᵀ τ_η.
        let tau_b = w_inv.transpose() * tau_eta;
        let out = FlatnessOutput {
            wrench: Wrench {
                thrust: u1,
                torque: tau_b,
            },
            limited: target.limited,
            singular: false,
            v: [v, v1, v2],
            thrust_requested: target.thrust_requested,
            eta,
            eta_d: [sp_att.x, sp_att.dx, sp_att.ddx],
            e_position: out_tr.e1,
            e_velocity: out_tr.e2,
            e_attitude: out_att.e1,
            e_rate: out_att.e2,
            tau_eta,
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
        let (u1, clamped) = clamp_thrust(thrust, &self.limits);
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
    }

    fn control(&mut self, _t: f64, _dt: f64, x: &RigidState, r: &FlatReference) -> Command {
        self.last = self.evaluate(x, r);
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

// ---------------------------------------------------------------------------
// Attitude helpers and the flat-output map
// ---------------------------------------------------------------------------

/// ZYX Euler angles `[φ, θ, ψ]` of an attitude, with `R = Rz(ψ)Ry(θ)Rx(φ)`;
/// θ ∈ [−π/2, π/2], φ, ψ ∈ (−π, π].
#[inline]
pub fn euler_zyx(q: &UnitQuaternion<f64>) -> Vector3<f64> {
    let r = q.to_rotation_matrix();
    let m = r.matrix();
    let s = (-m[(2, 0)]).clamp(-1.0, 1.0);
    Vector3::new(
        atan2(m[(2, 1)], m[(2, 2)]),
        asin(s),
        atan2(m[(1, 0)], m[(0, 0)]),
    )
}

/// ZYX Euler angles of a rotation matrix and their sines and cosines, the
/// latter read off the matrix (no trigonometric calls): `sθ = −R₃₁`,
/// `cθ = √(R₃₂² + R₃₃²)`, `(sφ, cφ) = (R₃₂, R₃₃)/cθ`, `(sψ, cψ) = (R₂₁, R₁₁)/cθ`.
/// At cθ = 0 the angles of [`euler_zyx`] and trigonometric values from them.
#[inline]
pub fn euler_zyx_trig(m: &Matrix3<f64>) -> (Vector3<f64>, EulerTrig) {
    let sth = (-m[(2, 0)]).clamp(-1.0, 1.0);
    let eta = Vector3::new(
        atan2(m[(2, 1)], m[(2, 2)]),
        asin(sth),
        atan2(m[(1, 0)], m[(0, 0)]),
    );
    let cth = sqrt(m[(2, 1)] * m[(2, 1)] + m[(2, 2)] * m[(2, 2)]);
    if cth.is_nan() || cth <= SINGULAR_COS {
        return (eta, EulerTrig::new(&eta));
    }
    let t = EulerTrig {
        sphi: m[(2, 1)] / cth,
        cphi: m[(2, 2)] / cth,
        sth,
        cth,
        spsi: m[(1, 0)] / cth,
        cpsi: m[(0, 0)] / cth,
    };
    (eta, t)
}

/// The attitude with ZYX Euler angles `eta`.
#[inline]
pub fn quaternion_zyx(eta: &Vector3<f64>) -> UnitQuaternion<f64> {
    let r = rotation_trig(&EulerTrig::new(eta));
    UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(r))
}

/// `x` wrapped to (−π, π].
#[inline]
pub fn wrap_pi(x: f64) -> f64 {
    let y = x - TAU * libm::floor((x + PI) / TAU);
    if y <= -PI {
        y + TAU
    } else {
        y
    }
}

/// The rigid-body state that flies `r` exactly (the flat-output map):
/// position and velocity from the reference; attitude from the thrust
/// direction of `v_r = p̈_r − A(p_r, ṗ_r)/m` and the yaw; body rates
/// `ω = W(η) η̇` from the jerk. No tilt or thrust limit is applied (a
/// reference that asks for T_z ≤ 0 gets the attitude on the 89.9° cone).
pub fn flat_state(vehicle: &Vehicle, drag: DragModel, r: &FlatReference) -> RigidState {
    let d = &r.position.d;
    let e = flat_eta(vehicle, drag, r);
    let eta = Vector3::new(e[0].v, e[1].v, e[2].v);
    let eta_dot = Vector3::new(e[0].d1, e[1].d1, e[2].d1);
    RigidState {
        position: d[0],
        velocity: d[1],
        attitude: quaternion_zyx(&eta),
        omega: w_trig(&EulerTrig::new(&eta)) * eta_dot,
    }
}

/// The attitude of [`flat_state`] alone, the same bits, computed without
/// its derivatives: the value parts of [`thrust_inversion`]'s jets, with the
/// same operations in the same order (tested against [`flat_state`]).
pub fn flat_attitude(vehicle: &Vehicle, drag: DragModel, r: &FlatReference) -> UnitQuaternion<f64> {
    let tr = Translational::new(vehicle, drag);
    let d = &r.position.d;
    let src = match drag {
        DragModel::Position => d[0],
        DragModel::Velocity => d[1],
    };
    let f0 = -tr.k.component_mul(&src) / tr.mass;
    let m = vehicle.mass;
    let t = (d[2] - f0 + Vector3::new(0.0, 0.0, vehicle.gravity)) * m;
    let lim = InversionLimits {
        tilt_max: FRAC_PI_2 * (1.0 - 1.0 / 900.0),
        thrust_min: 0.0,
        thrust_max: f64::MAX,
        floor: 1e-9 * m * vehicle.gravity,
    };
    let (dir, _) = direction(&t, &lim);
    let b = match dir {
        Direction::Degenerate | Direction::Upright => [0.0, 0.0, 1.0],
        Direction::Free => {
            let n = sqrt(t[0] * t[0] + t[1] * t[1] + t[2] * t[2]);
            [t[0] / n, t[1] / n, t[2] / n]
        }
        Direction::Tilted => {
            let (s, c) = sin_cos(lim.tilt_max);
            let h = sqrt(t[0] * t[0] + t[1] * t[1]);
            [t[0] / h * s, t[1] / h * s, c]
        }
    };
    let yaw = r.yaw[0];
    let (sy, cy) = sin_cos(yaw);
    let a = cy * b[0] + sy * b[1];
    let bb = cy * b[1] - sy * b[0];
    let phi = atan2(-bb, sqrt(a * a + b[2] * b[2]));
    let theta = atan2(a, b[2]);
    quaternion_zyx(&Vector3::new(phi, theta, yaw))
}

/// The Euler angles of the flat-output attitude with two time derivatives.
fn flat_eta(vehicle: &Vehicle, drag: DragModel, r: &FlatReference) -> [Taylor2; 3] {
    let tr = Translational::new(vehicle, drag);
    let d = &r.position.d;
    let f = tr.drag_jet(&[d[0], d[1], d[2], d[3]]);
    let m = vehicle.mass;
    let ge3 = Vector3::new(0.0, 0.0, vehicle.gravity);
    let tj = jet3(
        &((d[2] - f[0] + ge3) * m),
        &((d[3] - f[1]) * m),
        &((d[4] - f[2]) * m),
    );
    let lim = InversionLimits {
        tilt_max: FRAC_PI_2 * (1.0 - 1.0 / 900.0),
        thrust_min: 0.0,
        thrust_max: f64::MAX,
        floor: 1e-9 * m * vehicle.gravity,
    };
    thrust_inversion(&tj, Taylor2::new(r.yaw[0], r.yaw[1], r.yaw[2]), &lim).eta
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::trajectory::{EllipseHelix, Jet, Reference};

    fn helix() -> EllipseHelix {
        EllipseHelix {
            center: [0.5, -0.3],
            semi_axes: [3.0, 2.0],
            period: 8.0,
            phase: 0.3,
            climb_rate: 0.4,
            start_height: 1.0,
        }
    }

    fn reference(t: f64) -> FlatReference {
        let (s, c) = sin_cos(0.7 * t);
        FlatReference {
            position: helix().jet(t),
            yaw: [
                0.4 * s + 0.1 * t,
                0.28 * c + 0.1,
                -0.196 * s,
                -0.1372 * c,
                0.09604 * s,
            ],
        }
    }

    fn lim() -> InversionLimits {
        InversionLimits {
            tilt_max: 1.2,
            thrust_min: 1.0,
            thrust_max: 1e4,
            floor: 1e-9,
        }
    }

    #[test]
    fn taylor2_matches_finite_differences() {
        // f(t) = atan2(sin t, 2 + cos t) · √(1 + t²) / (3 + t)
        let f = |t: Taylor2| {
            let (s, c) = t.sin_cos();
            let a = Taylor2::atan2(s, c + Taylor2::constant(2.0));
            (a * (t * t + Taylor2::constant(1.0)).sqrt()) / (t + Taylor2::constant(3.0))
        };
        for &t0 in &[-1.3, 0.2, 2.5] {
            let j = f(Taylor2::new(t0, 1.0, 0.0));
            let h = 1e-4;
            let (fp, f0, fm) = (
                f(Taylor2::constant(t0 + h)).v,
                j.v,
                f(Taylor2::constant(t0 - h)).v,
            );
            assert!((j.d1 - (fp - fm) / (2.0 * h)).abs() < 1e-7);
            assert!((j.d2 - (fp - 2.0 * f0 + fm) / (h * h)).abs() < 1e-5);
        }
    }

    #[test]
    fn inversion_reproduces_the_thrust_vector_and_yaw() {
        for (k, &yaw) in [-2.9, -0.4, 0.0, 1.1, 3.0].iter().enumerate() {
            let t = Vector3::new(30.0 * (k as f64 - 2.0), -12.0 + 7.0 * k as f64, 400.0);
            let tj = jet3(&t, &Vector3::zeros(), &Vector3::zeros());
            let out = thrust_inversion(&tj, Taylor2::constant(yaw), &lim());
            assert_eq!(out.limited, Limited::default());
            let eta = Vector3::new(out.eta[0].v, out.eta[1].v, out.eta[2].v);
            let b3 = crate::quadrotor::rotation(&eta) * Vector3::z();
            assert!((b3 * out.thrust.v - t).norm() < 1e-10 * t.norm());
            assert!((out.thrust.v - t.norm()).abs() < 1e-10 * t.norm());
        }
    }

    #[test]
    fn inversion_derivatives_match_finite_differences() {
        // T(t), ψ(t) smooth; η_d(t) from the inversion vs its jets.
        let tt = |t: f64| {
            let (s, c) = sin_cos(t);
            (
                Vector3::new(80.0 * s, -50.0 * c * c, 400.0 + 30.0 * s * c),
                Vector3::new(80.0 * c, 100.0 * c * s, 30.0 * (c * c - s * s)),
                Vector3::new(-80.0 * s, 100.0 * (c * c - s * s), -120.0 * s * c),
            )
        };
        let yaw = |t: f64| Taylor2::new(0.5 * t * t - 0.3, t, 1.0);
        let at = |t: f64| {
            let (a, b, c) = tt(t);
            thrust_inversion(&jet3(&a, &b, &c), yaw(t), &lim())
        };
        for &t0 in &[0.1, 0.9, 2.0] {
            let h = 1e-4;
            let (p, z, m) = (at(t0 + h), at(t0), at(t0 - h));
            for i in 0..3 {
                let d1 = (p.eta[i].v - m.eta[i].v) / (2.0 * h);
                let d2 = (p.eta[i].v - 2.0 * z.eta[i].v + m.eta[i].v) / (h * h);
                assert!((z.eta[i].d1 - d1).abs() < 1e-7, "η̇[{i}]");
                assert!((z.eta[i].d2 - d2).abs() < 1e-5, "η̈[{i}]");
            }
            let d1 = (p.thrust.v - m.thrust.v) / (2.0 * h);
            assert!((z.thrust.d1 - d1).abs() < 1e-5);
        }
    }

    #[test]
    fn clamp_rules_are_finite_and_reported() {
        let l = InversionLimits {
            tilt_max: 0.5,
            thrust_min: 10.0,
            thrust_max: 100.0,
            floor: 1e-9,
        };
        let cases = [
            (Vector3::new(50.0, 0.0, 20.0), true, false), // too tilted
            (Vector3::new(1.0, 1.0, -30.0), true, true),  // pointing down: b₃·T < min
            (Vector3::new(0.0, 0.0, -30.0), true, true),  // straight down: thrust at min
            (Vector3::new(0.0, 0.0, 0.0), false, true),   // no thrust at all
            (Vector3::new(0.0, 0.0, 500.0), false, true), // too much
            (Vector3::new(f64::NAN, 0.0, 1.0), false, true), // garbage in
        ];
        for (t, tilt, thrust) in cases {
            let tj = jet3(
                &t,
                &Vector3::new(1.0, 2.0, 3.0),
                &Vector3::new(-1.0, 0.5, 2.0),
            );
            let out = thrust_inversion(&tj, Taylor2::new(0.3, 0.1, 0.0), &l);
            assert_eq!(out.limited.tilt, tilt, "{t:?}");
            assert_eq!(out.limited.thrust, thrust, "{t:?}");
            assert!(out.thrust.v >= 10.0 && out.thrust.v <= 100.0);
            let all = out.eta.iter().flat_map(|e| [e.v, e.d1, e.d2]);
            assert!(all
                .chain([out.thrust.d1, out.thrust.d2])
                .all(f64::is_finite));
            let tilt_out = out.b3[2].acos();
            assert!(tilt_out <= 0.5 + 1e-12);
        }
    }

    #[test]
    fn on_the_reference_errors_vanish_and_modes_agree() {
        for drag in [DragModel::Position, DragModel::Velocity] {
            let veh = Vehicle {
                ixx: 9.0,
                iyy: 10.6,
                izz: 14.0,
                ..Vehicle::paper()
            };
            let mut s = FlatnessSettings::for_vehicle(&veh);
            let exact = FlatnessController::new(veh, drag, s).unwrap();
            s.derivatives = DerivativeMode::FeedForward;
            let ff = FlatnessController::new(veh, drag, s).unwrap();
            for &t in &[0.0, 1.3, 5.1] {
                let r = reference(t);
                let x = flat_state(&veh, drag, &r);
                let (a, b) = (exact.evaluate(&x, &r), ff.evaluate(&x, &r));
                assert!(!a.singular && a.limited == Limited::default());
                for e in [a.e_position, a.e_velocity, a.e_attitude, a.e_rate] {
                    assert!(e.norm() < 1e-9, "{e:?}");
                }
                assert!((a.wrench.thrust - b.wrench.thrust).abs() < 1e-9);
                assert!((a.wrench.torque - b.wrench.torque).norm() < 1e-8);
                // The commanded thrust reproduces the reference acceleration.
                let tr = Translational::new(&veh, drag);
                let acc = x.attitude * Vector3::z() * (a.wrench.thrust / veh.mass)
                    - Vector3::new(0.0, 0.0, veh.gravity)
                    + tr.drag_acceleration(&x.position, &x.velocity);
                assert!((acc - r.position.d[2]).norm() < 1e-9);
            }
        }
    }

    #[test]
    fn singular_attitude_gives_a_finite_damping_command() {
        let veh = Vehicle::paper();
        let mut ctl =
            FlatnessController::new(veh, DragModel::Velocity, FlatnessSettings::default()).unwrap();
        let x = RigidState {
            position: Vector3::zeros(),
            velocity: Vector3::zeros(),
            attitude: quaternion_zyx(&Vector3::new(0.2, FRAC_PI_2, 0.0)),
            omega: Vector3::new(0.1, -0.2, 0.3),
        };
        let r = FlatReference {
            position: Jet::constant(Vector3::new(0.0, 0.0, 1.0)),
            yaw: [0.0; 5],
        };
        let cmd = ctl.control(0.0, 1e-3, &x, &r);
        assert!(ctl.last().singular);
        assert!(cmd.wrench.thrust.is_finite());
        assert!(cmd.wrench.torque.iter().all(|v| v.is_finite()));
        assert!(cmd.wrench.torque.dot(&x.omega) < 0.0);
    }

    #[test]
    fn euler_and_quaternion_round_trip() {
        let eta = Vector3::new(0.3, -1.1, 2.8);
        let back = euler_zyx(&quaternion_zyx(&eta));
        assert!((back - eta).norm() < 1e-12);
        assert!((wrap_pi(3.0 * PI + 0.1) - (-PI + 0.1)).abs() < 1e-12);
        assert_eq!(wrap_pi(PI), PI);
    }

    #[test]
    fn flat_attitude_is_the_bits_of_flat_state() {
        // Free, tilted (beyond 89.9 deg: a large horizontal acceleration),
        // upright and degenerate (free fall) thrust directions, both drag
        // models, many yaw angles.
        let mut seed = 0x9e37_79b9_7f4a_7c15_u64;
        let mut next = || {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            (seed >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
        };
        let veh = Vehicle::paper();
        for i in 0..4000 {
            let mut r = reference(0.37 * i as f64);
            for k in 0..5 {
                for j in 0..3 {
                    r.position.d[k][j] += 5.0 * next();
                }
            }
            match i % 4 {
                1 => r.position.d[2] = Vector3::new(1e4 * next(), 1e4 * next(), -veh.gravity),
                2 => r.position.d[2] = Vector3::new(0.0, 0.0, -veh.gravity),
                3 => r.position.d[2] = Vector3::new(1e-14, 0.0, -veh.gravity),
                _ => {}
            }
            r.yaw[0] = 4.0 * next();
            r.yaw[1] = next();
            for drag in [DragModel::Position, DragModel::Velocity] {
                let a = flat_attitude(&veh, drag, &r);
                let b = flat_state(&veh, drag, &r).attitude;
                for (x, y) in a.coords.iter().zip(b.coords.iter()) {
                    assert_eq!(x.to_bits(), y.to_bits(), "{i} {drag:?}: {a:?} vs {b:?}");
                }
            }
        }
    }
}
