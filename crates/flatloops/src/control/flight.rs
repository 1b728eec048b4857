//! The one interface every flight controller of a real (four-input)
//! quadrotor implements, so that every scenario, comparison and sweep can fly
//! any of them.
//!
//! Frames and units: inertial frame z up, gravity along −z; positions in m,
//! velocities in m/s, body rates in rad/s (body frame), thrust in N along the
//! body z axis, torques in N·m about the body axes.

use crate::math::sqrt;
use crate::quadrotor::attitude::SINGULAR_COS;
use crate::trajectory::Jet;
use nalgebra::{SVector, UnitQuaternion, Vector3};

/// The rigid-body state a flight controller measures (or estimates).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RigidState {
    /// Position of the centre of mass, inertial frame \[m\].
    pub position: Vector3<f64>,
    /// Velocity, inertial frame \[m/s\].
    pub velocity: Vector3<f64>,
    /// Attitude: rotates body vectors into the inertial frame.
    pub attitude: UnitQuaternion<f64>,
    /// Angular velocity in the body frame \[rad/s\].
    pub omega: Vector3<f64>,
}

impl RigidState {
    /// The state as one vector `[p, v, q, ω]`: position, velocity, the
    /// attitude quaternion's `w, i, j, k`, body rate (the layout of the
    /// simulation's plant state and of the NMPC prediction).
    ///
    /// ```
    /// use flatloops::control::RigidState;
    /// use nalgebra::{UnitQuaternion, Vector3};
    ///
    /// let x = RigidState {
    ///     position: Vector3::new(1.0, 2.0, 3.0),
    ///     velocity: Vector3::new(4.0, 5.0, 6.0),
    ///     attitude: UnitQuaternion::identity(),
    ///     omega: Vector3::new(7.0, 8.0, 9.0),
    /// };
    /// let v = x.to_vector();
    /// assert_eq!(v.as_slice()[..6], [1.0, 2.0, 3.0, 4.0, 5.0, 6.0]);
    /// assert_eq!(v.as_slice()[6..], [1.0, 0.0, 0.0, 0.0, 7.0, 8.0, 9.0]);
    /// ```
    pub fn to_vector(&self) -> SVector<f64, 13> {
        let q = self.attitude.quaternion();
        let mut s = SVector::<f64, 13>::zeros();
        s.fixed_rows_mut::<3>(0).copy_from(&self.position);
        s.fixed_rows_mut::<3>(3).copy_from(&self.velocity);
        s[6] = q.w;
        s[7] = q.i;
        s[8] = q.j;
        s[9] = q.k;
        s.fixed_rows_mut::<3>(10).copy_from(&self.omega);
        s
    }

    /// Whether every component is finite.
    pub fn is_finite(&self) -> bool {
        let q = &self.attitude.coords;
        self.position.iter().all(|v| v.is_finite())
            && self.velocity.iter().all(|v| v.is_finite())
            && q.iter().all(|v| v.is_finite())
            && self.omega.iter().all(|v| v.is_finite())
    }
}

/// An estimate of the forces the controller's model leaves out, handed to
/// a controller by [`FlightController::set_disturbance`] before its
/// [`FlightController::control`] call.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Disturbance {
    /// Force on the centre of mass, inertial frame \[N\].
    pub force: Vector3<f64>,
    /// Torque about the centre of mass, body frame \[N·m\].
    pub torque: Vector3<f64>,
}

/// The flat-output reference of a quadrotor: position and yaw with their
/// derivatives up to the 4th order.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FlatReference {
    /// Position jet \[m, m/s, m/s², m/s³, m/s⁴\].
    pub position: Jet<3>,
    /// Yaw ψ and its first four derivatives \[rad, rad/s, …\].
    pub yaw: [f64; 5],
}

impl FlatReference {
    /// Whether every derivative is finite.
    pub fn is_finite(&self) -> bool {
        self.position
            .d
            .iter()
            .flat_map(|d| d.iter())
            .all(|v| v.is_finite())
            && self.yaw.iter().all(|v| v.is_finite())
    }
}

/// What a controller asks of the vehicle: collective thrust and body torques.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Wrench {
    /// Collective thrust U1 along body z \[N\].
    pub thrust: f64,
    /// Body torques \[N·m\].
    pub torque: Vector3<f64>,
}

/// Which limits a command ran into (clamped, never NaN).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Limited {
    /// The requested thrust was outside `[min, max]` and was clamped.
    pub thrust: bool,
    /// The requested tilt exceeded the tilt limit and was clamped.
    pub tilt: bool,
}

impl Limited {
    /// Whether any limit was active.
    #[inline]
    pub const fn any(self) -> bool {
        self.thrust || self.tilt
    }
}

/// Why a controller gave up its law for a safe command.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Fallback {
    /// The measured attitude is at a singularity of the controller's
    /// attitude parametrisation (the Euler-angle pitch within
    /// [`SINGULAR_COS`] of ±90°).
    SingularAttitude,
    /// The law produced a non-finite value (from a non-finite state or
    /// reference, or an overflow).
    NonFinite,
    /// An optimisation-based law's solver stopped before its tolerance (at
    /// its iteration limit) or failed; the controller's documentation says
    /// what it then sends (for `nmpc`: the first input of the
    /// solver's best iterate, which satisfies every constraint).
    NotConverged,
}

impl Fallback {
    /// The reason for a fallback at state `x` of a controller on Euler
    /// angles: [`SingularAttitude`](Self::SingularAttitude) if the measured
    /// pitch is singular, [`NonFinite`](Self::NonFinite) otherwise.
    pub fn at(x: &RigidState) -> Self {
        let r = x.attitude.to_rotation_matrix();
        let m = r.matrix();
        let cth = sqrt(m[(2, 1)] * m[(2, 1)] + m[(2, 2)] * m[(2, 2)]);
        // NaN compares false: a non-finite attitude is `NonFinite`.
        if cth < SINGULAR_COS {
            Self::SingularAttitude
        } else {
            Self::NonFinite
        }
    }
}

/// How a command came about: the one command status every controller
/// reports.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Status {
    /// The control law as designed, no limit active.
    #[default]
    Nominal,
    /// The law, with the named limits clamping it.
    Limited(Limited),
    /// The law could not be evaluated as designed; the command is a safe
    /// one (finite thrust inside the limits, a damping or zero torque, or,
    /// for [`Fallback::NotConverged`], a feasible input of the solver).
    Fallback {
        /// Why.
        reason: Fallback,
        /// Which limits the safe command itself ran into.
        limited: Limited,
    },
}

impl Status {
    /// [`Nominal`](Self::Nominal) if no limit was active, else
    /// [`Limited`](Self::Limited).
    #[inline]
    pub const fn from_limits(limited: Limited) -> Self {
        if limited.any() {
            Self::Limited(limited)
        } else {
            Self::Nominal
        }
    }

    /// Which limits were active (in a fallback too).
    #[inline]
    pub const fn limited(&self) -> Limited {
        match *self {
            Self::Nominal => Limited {
                thrust: false,
                tilt: false,
            },
            Self::Limited(l) | Self::Fallback { limited: l, .. } => l,
        }
    }

    /// The reason of a fallback, `None` when the law ran.
    #[inline]
    pub const fn fallback(&self) -> Option<Fallback> {
        match *self {
            Self::Fallback { reason, .. } => Some(reason),
            _ => None,
        }
    }

    /// The status as bit flags, for arrays of statuses: 1 thrust limited,
    /// 2 tilt limited, 4 fallback at a singular attitude, 8 fallback on a
    /// non-finite value, 16 a solver that did not converge; 0 is
    /// [`Nominal`](Self::Nominal).
    ///
    /// ```
    /// use flatloops::control::{Fallback, Limited, Status};
    /// let tilt = Limited { thrust: false, tilt: true };
    /// assert_eq!(Status::Nominal.code(), 0);
    /// assert_eq!(Status::Limited(tilt).code(), 2);
    /// assert_eq!(Status::Fallback { reason: Fallback::NonFinite, limited: tilt }.code(), 10);
    /// assert_eq!(Status::Limited(tilt).describe(), "limited: tilt");
    /// let stalled = Status::Fallback { reason: Fallback::NotConverged, limited: Limited::default() };
    /// assert_eq!((stalled.code(), stalled.describe()), (16, "fallback: not converged"));
    /// ```
    #[inline]
    pub const fn code(&self) -> u8 {
        let l = self.limited();
        let fallback = match self.fallback() {
            None => 0,
            Some(Fallback::SingularAttitude) => 4,
            Some(Fallback::NonFinite) => 8,
            Some(Fallback::NotConverged) => 16,
        };
        (l.thrust as u8) | ((l.tilt as u8) << 1) | fallback
    }

    /// A short description: `nominal`, `limited: thrust`, `limited: tilt`,
    /// `limited: thrust, tilt`, `fallback: singular attitude`,
    /// `fallback: non-finite` or `fallback: not converged` (a fallback's own limits are in
    /// [`code`](Self::code)).
    pub const fn describe(&self) -> &'static str {
        match *self {
            Self::Nominal => "nominal",
            Self::Limited(Limited {
                thrust: true,
                tilt: true,
            }) => "limited: thrust, tilt",
            Self::Limited(Limited { thrust: true, .. }) => "limited: thrust",
            Self::Limited(Limited { tilt: true, .. }) => "limited: tilt",
            Self::Limited(_) => "limited",
            Self::Fallback {
                reason: Fallback::SingularAttitude,
                ..
            } => "fallback: singular attitude",
            Self::Fallback {
                reason: Fallback::NonFinite,
                ..
            } => "fallback: non-finite",
            Self::Fallback {
                reason: Fallback::NotConverged,
                ..
            } => "fallback: not converged",
        }
    }
}

/// The output of one controller step.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Command {
    /// The wrench to apply.
    pub wrench: Wrench,
    /// Nominal, limited (which limits) or fallback (why).
    pub status: Status,
}

impl Command {
    /// Which limits were active (shorthand for `status.limited()`).
    #[inline]
    pub const fn limited(&self) -> Limited {
        self.status.limited()
    }
}

/// A flight controller for the four-input quadrotor.
///
/// `control` takes `&mut self` (integrators, filters) and fixed-size values,
/// and allocates nothing. Its command is finite for every finite state and
/// reference; when the law cannot give one it says so in
/// [`Command::status`] ([`Status::Fallback`]).
///
/// Continuous-time rule: a flight loop that evaluates the control at every
/// integrator stage passes the control period as `dt` at the first stage of
/// a step and `dt = 0` at the others. A call with `dt = 0` leaves the
/// controller's memory (integrators, filters, previous samples) as it was.
pub trait FlightController {
    /// A short name for tables ("flatness", "pid", "se3", "backstepping").
    fn name(&self) -> &'static str;
    /// Clears internal state (integrators) before a new flight.
    fn reset(&mut self);
    /// One control step at time `t` \[s\]; `dt` \[s\] is the control period
    /// (used by integrators and filters).
    fn control(&mut self, t: f64, dt: f64, x: &RigidState, r: &FlatReference) -> Command;
    /// The current estimate of the unmodelled force and torque, kept until
    /// the next call; a controller that does not compensate ignores it (the
    /// default). [`FlightController::reset`] clears it.
    fn set_disturbance(&mut self, _estimate: &Disturbance) {}
}
