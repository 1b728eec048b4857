//! The thrust inversion (eq. 14) as an explicit [`Stage`] between the
//! translational and the rotational chain, with the clamp-and-report rule;
//! written once over the scalar, so that values (the flat-output attitude)
//! and jets (the controller) go through the same code.

use crate::chain::{Scalar, Stage};
use crate::control::flight::Limited;
use crate::math::{sin_cos, sqrt};
use crate::quadrotor::attitude::{rotation_trig, EulerTrig};
use core::cell::Cell;
use nalgebra::{SVector, Vector3};

/// Thrust and tilt limits of the inversion stage.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct InversionLimits {
    /// Largest angle between body z and e₃ \[rad\], in (0, π/2).
    tilt_max: f64,
    /// Its sine and cosine, set with it by [`InversionLimits::new`].
    tilt_sin: f64,
    tilt_cos: f64,
    /// Least collective thrust \[N\].
    pub thrust_min: f64,
    /// Most collective thrust \[N\].
    pub thrust_max: f64,
    /// Below this |T| \[N\] the thrust direction is undefined (see the
    /// controller's documentation).
    pub floor: f64,
}

impl InversionLimits {
    /// The limits: tilt `tilt_max` \[rad\], thrust in `[thrust_min,
    /// thrust_max]` \[N\], the direction undefined below `floor` \[N\].
    pub fn new(tilt_max: f64, thrust_min: f64, thrust_max: f64, floor: f64) -> Self {
        let (s, c) = sin_cos(tilt_max);
        Self::with_trig((tilt_max, s, c), thrust_min, thrust_max, floor)
    }

    /// [`new`](Self::new) with the tilt's sine and cosine given, as
    /// `(tilt_max, sin, cos)`.
    pub(super) const fn with_trig(
        tilt_max: (f64, f64, f64),
        thrust_min: f64,
        thrust_max: f64,
        floor: f64,
    ) -> Self {
        let (tilt_max, tilt_sin, tilt_cos) = tilt_max;
        Self {
            tilt_max,
            tilt_sin,
            tilt_cos,
            thrust_min,
            thrust_max,
            floor,
        }
    }

    /// The largest tilt \[rad\].
    pub fn tilt_max(&self) -> f64 {
        self.tilt_max
    }
}

/// What the inversion reports besides U1 and the attitude setpoint.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct InversionReport {
    /// Desired body z axis b₃ (value).
    pub b3: Vector3<f64>,
    /// Thrust requested before clamping, `b₃·T` \[N\] (|T| when the tilt is free).
    pub thrust_requested: f64,
    /// Which limits were applied.
    pub limited: Limited,
}

/// How b₃ is chosen, decided on values.
#[derive(Debug, Clone, Copy, PartialEq)]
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

/// The thrust inversion of a vehicle of mass `mass` under gravity `gravity`:
/// `z = (U1/m)·R(η)e₃ − g e₃` forward; `T = m(z + g e₃)`, `U1 = b₃·T`,
/// `b₃ = T/|T|` (within the limits) and the ZYX angles with
/// `Rz(−ψ_d)·b₃ = [cφ sθ, −sφ, cφ cθ]` backward:
/// `φ_d = atan2(−(−sψ b₃ₓ + cψ b₃ᵧ), √(a² + b₃z²))`, `θ_d = atan2(a, b₃z)`,
/// `a = cψ b₃ₓ + sψ b₃ᵧ`.
#[derive(Debug, Clone, PartialEq)]
pub struct ThrustInversion {
    /// Mass m \[kg\].
    pub mass: f64,
    /// Gravity g \[m/s²\].
    pub gravity: f64,
    /// The limits.
    pub limits: InversionLimits,
    /// The trigonometric values of the measured attitude, when known: the
    /// forward map then makes no trigonometric call.
    pub at: Option<(Vector3<f64>, EulerTrig<f64>)>,
    /// The last direction decided, by thrust vector: the chain asks for the
    /// same value at every order it carries through the stage.
    memo: Cell<Option<(Vector3<f64>, Direction)>>,
}

/// b₃, U1 and the report for the thrust vector `t`, on any scalar.
struct Thrust<S> {
    b3: Vector3<S>,
    u1: S,
    report: InversionReport,
}

impl ThrustInversion {
    /// The stage of a vehicle of mass `mass` \[kg\] under gravity `gravity`
    /// \[m/s²\] with `limits`; `at` gives the trigonometric values of the
    /// measured attitude where they are known.
    pub fn new(
        mass: f64,
        gravity: f64,
        limits: InversionLimits,
        at: Option<(Vector3<f64>, EulerTrig<f64>)>,
    ) -> Self {
        Self {
            mass,
            gravity,
            limits,
            at,
            memo: Cell::new(None),
        }
    }

    /// How b₃ is chosen.
    #[inline]
    fn direction(&self, t: &Vector3<f64>) -> Direction {
        if let Some((tm, d)) = self.memo.get() {
            if tm == *t {
                return d;
            }
        }
        let out = self.decide(t);
        self.memo.set(Some((*t, out)));
        out
    }

    #[inline]
    fn decide(&self, t: &Vector3<f64>) -> Direction {
        let lim = &self.limits;
        let h = sqrt(t[0] * t[0] + t[1] * t[1]);
        let norm = sqrt(h * h + t[2] * t[2]);
        if !(norm.is_finite() && norm > lim.floor) {
            return Direction::Degenerate;
        }
        // The angle of T from e₃ is at most tilt_max iff cos of it,
        // T_z/|T|, is at least cos tilt_max (cos falls on [0, π]).
        if t[2] >= norm * lim.tilt_cos {
            Direction::Free
        } else if h > lim.floor {
            Direction::Tilted
        } else {
            Direction::Upright
        }
    }

    /// Clamps a collective thrust to the limits; `true` if it was clamped.
    #[inline]
    pub fn clamp(&self, raw: f64) -> (f64, bool) {
        let lim = &self.limits;
        if raw.is_nan() || raw < lim.thrust_min {
            (lim.thrust_min, true)
        } else if raw > lim.thrust_max {
            (lim.thrust_max, true)
        } else {
            (raw, false)
        }
    }

    /// The thrust part of the inversion: b₃ and U1 from `T`, clamped and
    /// reported. A clamped thrust, or a clamped direction, has zero
    /// derivatives.
    #[inline]
    fn thrust<S: Scalar>(&self, t: &Vector3<S>) -> Thrust<S> {
        let tv = t.map(|s| s.value());
        let dir = self.direction(&tv);
        let (one, zero) = (S::one(), S::zero());
        let b3 = match dir {
            Direction::Degenerate | Direction::Upright => Vector3::new(zero, zero, one),
            Direction::Free => {
                let n = (t[0] * t[0] + t[1] * t[1] + t[2] * t[2]).sqrt();
                Vector3::new(t[0] / n, t[1] / n, t[2] / n)
            }
            Direction::Tilted => {
                let (s, c) = (self.limits.tilt_sin, self.limits.tilt_cos);
                let h = (t[0] * t[0] + t[1] * t[1]).sqrt();
                Vector3::new(t[0] / h * s, t[1] / h * s, S::constant(c))
            }
        };
        let mut limited = Limited {
            tilt: matches!(dir, Direction::Tilted | Direction::Upright),
            thrust: false,
        };
        let (u1, thrust_requested) = if let Direction::Degenerate = dir {
            limited.thrust = true;
            (S::constant(self.limits.thrust_min), 0.0)
        } else {
            let raw = b3[0] * t[0] + b3[1] * t[1] + b3[2] * t[2];
            let (u1, clamped) = self.clamp(raw.value());
            limited.thrust = clamped;
            (if clamped { S::constant(u1) } else { raw }, raw.value())
        };
        Thrust {
            report: InversionReport {
                b3: b3.map(|s| s.value()),
                thrust_requested,
                limited,
            },
            b3,
            u1,
        }
    }

    /// The unit thrust direction b₃ that the inversion gives for the thrust
    /// acceleration `z` (within the limits: the same b₃ as
    /// [`Stage::invert`]'s), without the angles.
    #[inline]
    pub fn thrust_direction(&self, z: &Vector3<f64>) -> Vector3<f64> {
        self.thrust(&self.thrust_vector(z)).b3
    }

    /// `T = m(z + g e₃)`.
    #[inline]
    fn thrust_vector<S: Scalar>(&self, z: &Vector3<S>) -> Vector3<S> {
        let mut t = *z;
        t[2] += S::constant(self.gravity);
        t * S::constant(self.mass)
    }
}

impl Stage<3, 1> for ThrustInversion {
    type Report = InversionReport;

    /// `z = (U1/m)·R(η)e₃ − g e₃`.
    #[inline]
    fn forward<S: Scalar>(&self, w: &SVector<S, 1>, eta: &Vector3<S>) -> Vector3<S> {
        let t = EulerTrig::known_or_of(eta, self.at.as_ref());
        // R(η)e₃; the other columns are not computed once inlined.
        let re3 = rotation_trig(&t).column(2).into_owned();
        let mut z = re3 * (w[0] / self.mass);
        z[2] -= S::constant(self.gravity);
        z
    }

    /// U1 and `[φ_d, θ_d, ψ_d]` with ψ_d = `free[2]`.
    #[inline]
    fn invert<S: Scalar>(
        &self,
        z: &Vector3<S>,
        free: &Vector3<S>,
    ) -> (SVector<S, 1>, Vector3<S>, InversionReport) {
        let th = self.thrust(&self.thrust_vector(z));
        let b = th.b3;
        let yaw = free[2];
        let (sy, cy) = yaw.sin_cos();
        let a = cy * b[0] + sy * b[1];
        let bb = cy * b[1] - sy * b[0];
        let phi = (-bb).atan2((a * a + b[2] * b[2]).sqrt());
        let theta = a.atan2(b[2]);
        (
            SVector::from([th.u1]),
            Vector3::new(phi, theta, yaw),
            th.report,
        )
    }

    #[inline]
    fn input<S: Scalar>(&self, z: &Vector3<S>, _free: &Vector3<S>) -> SVector<S, 1> {
        SVector::from([self.thrust(&self.thrust_vector(z)).u1])
    }
}
