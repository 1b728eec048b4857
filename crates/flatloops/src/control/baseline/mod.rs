//! Pieces shared by the baseline flight controllers ([`pid`](super::pid),
//! [`se3`](super::se3), [`backstepping`](super::backstepping)): the
//! controller's model of the vehicle ([`NominalModel`]), thrust and tilt
//! limits, the desired attitude from a thrust direction and a yaw, the
//! feed-forward body rate and angular acceleration of a flat reference, and
//! the command with its status.
//!
//! Frames: inertial z up, gravity along −z; `R` rotates body vectors into
//! the inertial frame; body rates are in the body frame.
//!
//! ## Thrust-vector limiting rule
//!
//! A controller asks for a thrust acceleration `a` (the inertial vector
//! `U1·R e3 / m`). Before it is turned into an attitude it is limited, in
//! this order (PX4's priority: altitude before horizontal motion):
//!
//! 1. the vertical component is clamped to
//!    `[thrust_min_ratio·g, thrust_max_ratio·g]` (zero or negative thrust is
//!    never commanded);
//! 2. the horizontal part is scaled down so that the tilt of `a` from the
//!    vertical is at most `tilt_max`;
//! 3. the horizontal part is scaled down so that `|a| ≤ thrust_max_ratio·g`.
//!
//! Step 2 sets [`Limited::tilt`], steps 1 and 3 set [`Limited::thrust`]. The
//! collective thrust finally sent is clamped to
//! `[thrust_min_ratio, thrust_max_ratio]·m·g` as well. Nothing is ever NaN:
//! a non-finite request (from a non-finite state or reference) becomes hover
//! and the command is reported as a [`Fallback::NonFinite`].

use super::flight::{
    Command, Disturbance, Fallback, FlatReference, Limited, RigidState, Status, Wrench,
};
use super::settings::{vehicle_ok, FlightLimits, SettingsError};
use crate::chain::Scalar;
use crate::math::{sin_cos, sqrt};
use crate::params::{DragModel, Vehicle};
use nalgebra::{Matrix3, Vector3};

mod attitude;
pub use attitude::{
    attitude_feed_forward, attitude_from_thrust, rotation, vee, AttitudeError, AttitudeFeedForward,
};

/// The limiting rule of the module doc for a controller's [`FlightLimits`],
/// with the tilt limit's sine and cosine computed once.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ThrustLimiter {
    limits: FlightLimits,
    sin_tilt: f64,
    cos_tilt: f64,
}

impl ThrustLimiter {
    /// The rule for `limits`.
    pub fn new(limits: FlightLimits) -> Self {
        let (sin_tilt, cos_tilt) = sin_cos(limits.tilt_max);
        Self {
            limits,
            sin_tilt,
            cos_tilt,
        }
    }

    /// Applies the limiting rule of the module doc to a thrust acceleration
    /// `a` \[m/s²\] for gravity `g`; returns the limited vector and which limits
    /// were active.
    pub fn limit_thrust_accel(&self, a: Vector3<f64>, g: f64) -> (Vector3<f64>, Limited) {
        let mut lim = Limited::default();
        let a_min = self.limits.thrust_min_ratio * g;
        let a_max = self.limits.thrust_max_ratio * g;
        let mut out = a;
        // Non-finite requests (they cannot come from finite states) become hover.
        if !(out[0].is_finite() && out[1].is_finite() && out[2].is_finite()) {
            lim.thrust = true;
            return (Vector3::new(0.0, 0.0, g), lim);
        }
        if out[2] < a_min {
            out[2] = a_min;
            lim.thrust = true;
        } else if out[2] > a_max {
            out[2] = a_max;
            lim.thrust = true;
        }
        let h = sqrt(out[0] * out[0] + out[1] * out[1]);
        let h_tilt = out[2] * self.sin_tilt / self.cos_tilt;
        let mut h_new = h;
        if h > h_tilt {
            h_new = h_tilt;
            lim.tilt = true;
        }
        let h_thrust = sqrt((a_max * a_max - out[2] * out[2]).max(0.0));
        if h_new > h_thrust {
            h_new = h_thrust;
            lim.thrust = true;
        }
        if h_new < h {
            let k = h_new / h;
            out[0] *= k;
            out[1] *= k;
        }
        (out, lim)
    }

    /// Clamps a collective thrust \[N\] to the limits for mass `m` and
    /// gravity `g`, setting `lim.thrust` when it clamps.
    pub fn clamp_thrust(&self, thrust: f64, m: f64, g: f64, lim: &mut Limited) -> f64 {
        let lo = self.limits.thrust_min_ratio * m * g;
        let hi = self.limits.thrust_max_ratio * m * g;
        if !thrust.is_finite() || thrust < lo {
            lim.thrust = true;
            lo
        } else if thrust > hi {
            lim.thrust = true;
            hi
        } else {
            thrust
        }
    }
}

/// A baseline controller's model of the vehicle: the nominal vehicle, the
/// drag it compensates (its drag model, or none), the limiting rule of its
/// [`FlightLimits`] and the inertia matrix J.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NominalModel {
    /// The nominal vehicle.
    pub vehicle: Vehicle,
    /// The drag compensated: the model's, or none.
    pub drag: Option<DragModel>,
    /// The thrust and tilt limiting rule.
    pub limiter: ThrustLimiter,
    /// J = diag(inertia) \[kg m²\].
    pub j: Matrix3<f64>,
    /// The disturbance estimate compensated (F̂ off the thrust
    /// acceleration, τ̂ off the torque): `None` if the controller does not
    /// compensate, else the last one handed over (zero until then).
    pub estimate: Option<Disturbance>,
}

/// A limited thrust-acceleration request and the thrust along the body axis.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BodyThrust {
    /// The limited thrust acceleration \[m/s²\].
    pub accel: Vector3<f64>,
    /// The collective thrust `m a·R e3`, clamped to the limits \[N\].
    pub thrust: f64,
    /// The state's rotation R (body → inertial).
    pub rotation: Matrix3<f64>,
    /// Which limits were active.
    pub limited: Limited,
    /// Whether the request and the desired yaw were finite.
    pub request_finite: bool,
}

impl NominalModel {
    /// The model `vehicle` (rejected if it fails [`Vehicle::check`]), with
    /// the drag `drag` compensated and the limits `limits`.
    pub fn new(
        vehicle: Vehicle,
        drag: Option<DragModel>,
        limits: FlightLimits,
    ) -> Result<Self, SettingsError> {
        vehicle_ok(&vehicle)?;
        Ok(Self {
            vehicle,
            drag,
            limiter: ThrustLimiter::new(limits),
            j: Matrix3::from_diagonal(&Vector3::from(vehicle.inertia())),
            estimate: None,
        })
    }

    /// The same model compensating the disturbance estimate if `compensate`
    /// (see [`NominalModel::estimate`]).
    pub fn compensating(self, compensate: bool) -> Self {
        Self {
            estimate: compensate.then(Disturbance::default),
            ..self
        }
    }

    /// Keeps `estimate` if the model compensates one (else ignores it): the
    /// body of a compensating controller's
    /// [`FlightController::set_disturbance`](super::flight::FlightController::set_disturbance).
    pub fn set_estimate(&mut self, estimate: &Disturbance) {
        if let Some(e) = &mut self.estimate {
            *e = *estimate;
        }
    }

    /// The body torque estimate τ̂ to take off the command \[N·m\] (zero
    /// without compensation).
    #[inline]
    pub fn torque_estimate(&self) -> Vector3<f64> {
        self.estimate.map_or(Vector3::zeros(), |e| e.torque)
    }

    /// The thrust for a requested thrust acceleration `a` \[m/s²\] before
    /// drag: the compensated drag acceleration at the state `x` (and, when
    /// compensating, the estimated force over the mass F̂/m) is
    /// subtracted, the result limited by the rule of the module doc and
    /// projected on the body axis `R e3`, the thrust clamped; `psi` is the
    /// desired yaw (both checked for being finite).
    pub fn body_thrust(&self, mut a: Vector3<f64>, x: &RigidState, psi: f64) -> BodyThrust {
        let v = &self.vehicle;
        let (m, g) = (v.mass, v.gravity);
        if let Some(model) = self.drag {
            a -= v.drag_acceleration(model, &x.position, &x.velocity);
        }
        if let Some(e) = &self.estimate {
            a -= e.force / m;
        }
        let request_finite = finite_request(&a, psi);
        let (accel, mut limited) = self.limiter.limit_thrust_accel(a, g);
        let rotation = rotation(x);
        let thrust = self.limiter.clamp_thrust(
            m * accel.dot(&rotation.column(2).into_owned()),
            m,
            g,
            &mut limited,
        );
        BodyThrust {
            accel,
            thrust,
            rotation,
            limited,
            request_finite,
        }
    }

    /// The feed-forward of the reference `r` ([`attitude_feed_forward`]) on
    /// this model, with the drag it compensates.
    #[inline]
    pub fn feed_forward(&self, r: &FlatReference) -> AttitudeFeedForward {
        attitude_feed_forward(r, &self.vehicle, self.drag)
    }

    /// The first half of a baseline's step after its translational law:
    /// the thrust for the thrust-acceleration request `a` at the state `x`
    /// ([`NominalModel::body_thrust`], desired yaw ψ_r of `r`), the desired
    /// attitude R_d of the limited thrust direction and ψ_r
    /// ([`attitude_from_thrust`]), and the feed-forward of `r`
    /// ([`NominalModel::feed_forward`]) carried into the body frame by RᵀR_d.
    #[inline(always)]
    pub fn setpoint(&self, a: Vector3<f64>, x: &RigidState, r: &FlatReference) -> AttitudeSetpoint {
        let thrust = self.body_thrust(a, x, r.yaw[0]);
        let accel = &thrust.accel;
        let rotation = attitude_from_thrust(&(accel / accel.norm()), r.yaw[0]);
        let ff = self.feed_forward(r);
        let rtrd = thrust.rotation.transpose() * rotation;
        AttitudeSetpoint {
            thrust,
            rotation,
            omega: rtrd * ff.omega,
            omega_dot: rtrd * ff.omega_dot,
        }
    }

    /// The torque `ω × Jω + J α − τ̂` that gives the body the angular
    /// acceleration `alpha` \[rad/s²\] at the state `x` on this model, less
    /// the torque estimate ([`NominalModel::torque_estimate`]).
    #[inline]
    pub fn torque(&self, x: &RigidState, alpha: Vector3<f64>) -> Vector3<f64> {
        let jw = self.j * x.omega;
        x.omega.cross(&jw) + self.j * alpha - self.torque_estimate()
    }
}

/// What a baseline's attitude loop tracks ([`NominalModel::setpoint`]): the
/// thrust of the translational request, the desired attitude R_d and the
/// reference's own body rate and angular acceleration in the body frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AttitudeSetpoint {
    /// The limited request, its thrust and the state's rotation R.
    pub thrust: BodyThrust,
    /// R_d from the limited thrust direction and the desired yaw.
    pub rotation: Matrix3<f64>,
    /// The desired body rate `w_d = RᵀR_d Ω_d` \[rad/s\].
    pub omega: Vector3<f64>,
    /// The feed-forward angular acceleration `RᵀR_d Ω̇_d` \[rad/s²\].
    pub omega_dot: Vector3<f64>,
}

impl AttitudeSetpoint {
    /// The command of this thrust and `torque` with its status: the active
    /// limits, or, if the request or the torque was not finite, the clamped
    /// thrust with zero torque as a [`Fallback::NonFinite`].
    #[inline]
    pub fn command(&self, torque: Vector3<f64>) -> Command {
        let t = &self.thrust;
        command(
            Wrench {
                thrust: t.thrust,
                torque,
            },
            t.limited,
            t.request_finite,
        )
    }
}

/// Declares a baseline controller built on a [`NominalModel`]: the struct
/// (`Debug`, `Clone`, `Copy`, `PartialEq`) with its model in `model`, its
/// settings in `s` and the fields listed, each starting at its `Default`;
/// `new(vehicle, drag, settings)`, which checks the settings and builds the
/// model from them (a settings type declared with `..nominal_model`,
/// [`controller_settings!`](super::settings::controller_settings)); and
/// `settings()`. The file writes the law; its `FlightController` impl takes
/// `reset` and `set_disturbance` from [`nominal_model_methods!`].
///
/// ```text
/// nominal_model_controller! {
///     /// Sliding-mode controller with a boundary layer (module doc).
///     pub struct SmcController(SmcSettings) {
///         last: SmcOutput,
///     }
/// }
/// ```
macro_rules! nominal_model_controller {
    (
        $(#[$doc:meta])*
        pub struct $name:ident($settings:ident) {
            $($field:ident: $ty:ty),* $(,)?
        }
    ) => {
        $(#[$doc])*
        #[derive(Debug, Clone, Copy, PartialEq)]
        pub struct $name {
            model: $crate::control::baseline::NominalModel,
            s: $settings,
            $($field: $ty,)*
        }

        impl $name {
            /// A controller whose model is `vehicle` with drag model `drag`.
            pub fn new(
                vehicle: $crate::params::Vehicle,
                drag: $crate::params::DragModel,
                settings: $settings,
            ) -> Result<Self, $crate::control::settings::SettingsError> {
                let model = settings.nominal_model(vehicle, drag)?;
                Ok(Self {
                    model,
                    s: settings,
                    $($field: Default::default(),)*
                })
            }

            /// The settings in use.
            pub fn settings(&self) -> &$settings {
                &self.s
            }
        }
    };
}
pub(crate) use nominal_model_controller;

/// The [`FlightController`](super::flight::FlightController) methods of a
/// controller that keeps its [`NominalModel`] in a field `model`
/// ([`nominal_model_controller!`]):
/// `set_disturbance` hands the estimate to the model
/// ([`NominalModel::set_estimate`]), `reset` clears it, after setting each
/// field listed (`nominal_model_methods!(last)`) to its `Default`.
macro_rules! nominal_model_methods {
    ($($field:ident),* $(,)?) => {
        fn reset(&mut self) {
            $(self.$field = Default::default();)*
            self.model.set_estimate(&$crate::control::flight::Disturbance::default());
        }

        fn set_disturbance(&mut self, estimate: &$crate::control::flight::Disturbance) {
            self.model.set_estimate(estimate);
        }
    };
}
pub(crate) use nominal_model_methods;

/// Whether a thrust-acceleration request `a` and the desired yaw `psi` are
/// finite (a non-finite yaw would otherwise pass [`attitude_from_thrust`]'s
/// degenerate-heading rule unnoticed).
#[inline]
pub(crate) fn finite_request(a: &Vector3<f64>, psi: f64) -> bool {
    a.iter().all(|v| v.is_finite()) && psi.is_finite()
}

/// The command of a baseline controller with its status: the law's
/// wrench with the active limits, or, if the request ([`finite_request`])
/// or the torque was not finite (a non-finite state or reference), the clamped thrust with
/// zero torque, reported as a [`Fallback::NonFinite`].
#[inline]
pub(crate) fn command(mut wrench: Wrench, limited: Limited, request_finite: bool) -> Command {
    let torque_finite = wrench.torque.iter().all(|v| v.is_finite());
    if request_finite && torque_finite && wrench.thrust.is_finite() {
        return Command {
            wrench,
            status: Status::from_limits(limited),
        };
    }
    if !torque_finite {
        wrench.torque = Vector3::zeros();
    }
    Command {
        wrench,
        status: Status::Fallback {
            reason: Fallback::NonFinite,
            limited,
        },
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::trajectory::{EllipseHelix, Reference};
    use nalgebra::UnitQuaternion;

    /// Compensation takes F̂/m off the thrust acceleration (so, level, the
    /// thrust changes by −F̂_z exactly) and τ̂ off the torque; a model that
    /// does not compensate ignores the estimate.
    #[test]
    fn compensation_subtracts_the_estimate_only_when_on() {
        let v = Vehicle::paper();
        let x = RigidState {
            position: Vector3::zeros(),
            velocity: Vector3::zeros(),
            attitude: UnitQuaternion::identity(),
            omega: Vector3::zeros(),
        };
        let a = Vector3::new(0.0, 0.0, v.gravity);
        let d = Disturbance {
            force: Vector3::new(0.0, 0.0, 30.0),
            torque: Vector3::new(1.0, -2.0, 3.0),
        };
        let plain = NominalModel::new(v, None, FlightLimits::DEFAULT).unwrap();
        let mut off = plain.compensating(false);
        off.set_estimate(&d);
        assert_eq!(off, plain);
        assert_eq!(off.torque_estimate(), Vector3::zeros());
        let mut on = plain.compensating(true);
        assert_eq!(
            on.body_thrust(a, &x, 0.0).thrust,
            plain.body_thrust(a, &x, 0.0).thrust
        );
        on.set_estimate(&d);
        let hover = plain.body_thrust(a, &x, 0.0).thrust;
        assert!((on.body_thrust(a, &x, 0.0).thrust - (hover - 30.0)).abs() < 1e-12);
        assert_eq!(on.torque_estimate(), d.torque);
    }

    fn reference(t: f64) -> FlatReference {
        let h = EllipseHelix {
            phase: 0.3,
            ..EllipseHelix::about_origin([2.0, 1.5], 4.0, 0.2, 1.0)
        };
        let w = 0.7;
        FlatReference {
            position: h.jet(t),
            yaw: [
                0.5 * (w * t).sin(),
                0.5 * w * (w * t).cos(),
                -0.5 * w * w * (w * t).sin(),
                0.0,
                0.0,
            ],
        }
    }

    /// Ω_r and Ω̇_r against central differences of R_r(t).
    #[test]
    fn feed_forward_matches_finite_differences() {
        let v = Vehicle::paper();
        for drag in [None, Some(DragModel::Position), Some(DragModel::Velocity)] {
            for &t in &[0.0, 0.7, 2.9] {
                let h = 1e-5;
                let f = |t: f64| attitude_feed_forward(&reference(t), &v, drag);
                let (m, p, c) = (f(t - h), f(t + h), f(t));
                let rdot = (p.rotation - m.rotation) / (2.0 * h);
                let omega_fd = vee(&(c.rotation.transpose() * rdot));
                assert!((omega_fd - c.omega).norm() < 1e-7, "{omega_fd} {}", c.omega);
                let od_fd = (p.omega - m.omega) / (2.0 * h);
                assert!(
                    (od_fd - c.omega_dot).norm() < 1e-6,
                    "{od_fd} {}",
                    c.omega_dot
                );
                // R_r is a rotation.
                let e = c.rotation.transpose() * c.rotation - Matrix3::identity();
                assert!(e.norm() < 1e-12);
            }
        }
    }

    #[test]
    fn limiting_rule() {
        let l = ThrustLimiter::new(FlightLimits::default());
        let g = 10.0;
        // Inside: untouched.
        let (a, lim) = l.limit_thrust_accel(Vector3::new(1.0, 2.0, 10.0), g);
        assert_eq!(a, Vector3::new(1.0, 2.0, 10.0));
        assert_eq!(lim, Limited::default());
        // Free fall request: vertical clamped to the minimum, tilt kept ≤ 45°.
        let (a, lim) = l.limit_thrust_accel(Vector3::new(5.0, 0.0, -3.0), g);
        assert_eq!(a[2], 1.0);
        assert!(a[0] <= 1.0 + 1e-12 && lim.thrust && lim.tilt);
        // Far sideways: tilt limit.
        let (a, lim) = l.limit_thrust_accel(Vector3::new(100.0, 0.0, 10.0), g);
        assert!((a[0] - 10.0).abs() < 1e-9 && lim.tilt);
        // Non-finite: hover, flagged.
        let (a, lim) = l.limit_thrust_accel(Vector3::new(f64::NAN, 0.0, 10.0), g);
        assert_eq!(a, Vector3::new(0.0, 0.0, g));
        assert!(lim.thrust);
    }
}
