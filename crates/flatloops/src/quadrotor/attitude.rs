//! Attitude kinematics in ZYX Euler angles η = [φ, θ, ψ].
//!
//! * `R(η) = Rz(ψ)·Ry(θ)·Rx(φ)` maps body vectors to the inertial frame (eq. 2).
//! * `ω = W(η)·η̇` maps Euler-angle rates to body rates; `W⁻¹` is eq. (4)
//!   (whose left side should read (φ̇, θ̇, ψ̇), see ERRATA). det W = cos θ, so
//!   both are singular at θ = ±π/2.

use crate::chain::Scalar;
use crate::math::{asin, atan2, sqrt};
use core::f64::consts::{PI, TAU};
use nalgebra::{Matrix3, Rotation3, UnitQuaternion, Vector3};

/// Sines and cosines of the three Euler angles, computed once and shared;
/// over any [`Scalar`], so jets of η give jets of the trigonometric values.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EulerTrig<S = f64> {
    /// sin φ
    pub sphi: S,
    /// cos φ
    pub cphi: S,
    /// sin θ
    pub sth: S,
    /// cos θ
    pub cth: S,
    /// sin ψ
    pub spsi: S,
    /// cos ψ
    pub cpsi: S,
}

impl EulerTrig<f64> {
    /// Evaluates the trigonometric functions of `eta = [φ, θ, ψ]`.
    #[inline]
    pub fn new(eta: &Vector3<f64>) -> Self {
        Self::of(eta)
    }
}

impl<S: Scalar> EulerTrig<S> {
    /// The trigonometric values of `eta` (values and, on jets, derivatives).
    #[inline]
    pub fn of(eta: &Vector3<S>) -> Self {
        Self::from_pairs([eta[0].sin_cos(), eta[1].sin_cos(), eta[2].sin_cos()])
    }

    /// The trigonometric values of `eta`, lifted from `known` when it holds
    /// them for `eta`'s value (no trigonometric call), computed otherwise.
    ///
    /// The computing path is kept out of line: inlined, the optimiser
    /// evaluates its three `sin_cos` calls ahead of the test, on the path
    /// where they are not needed.
    #[inline]
    pub fn known_or_of(eta: &Vector3<S>, known: Option<&(Vector3<f64>, EulerTrig<f64>)>) -> Self {
        match known {
            Some((e, t)) if *e == eta.map(|s| s.value()) => Self::lifted(eta, t),
            _ => Self::of_out_of_line(eta),
        }
    }

    #[cold]
    #[inline(never)]
    fn of_out_of_line(eta: &Vector3<S>) -> Self {
        Self::of(eta)
    }

    /// The trigonometric values of `eta` whose value parts are already known
    /// as `at` (read off a rotation matrix): no trigonometric call.
    #[inline]
    pub fn lifted(eta: &Vector3<S>, at: &EulerTrig<f64>) -> Self {
        Self::from_pairs([
            eta[0].sin_cos_from(at.sphi, at.cphi),
            eta[1].sin_cos_from(at.sth, at.cth),
            eta[2].sin_cos_from(at.spsi, at.cpsi),
        ])
    }

    #[inline]
    fn from_pairs([(sphi, cphi), (sth, cth), (spsi, cpsi)]: [(S, S); 3]) -> Self {
        Self {
            sphi,
            cphi,
            sth,
            cth,
            spsi,
            cpsi,
        }
    }
}

/// Rotation matrix `R(η)` of eq. (2): body → inertial.
#[inline]
pub fn rotation(eta: &Vector3<f64>) -> Matrix3<f64> {
    rotation_trig(&EulerTrig::new(eta))
}

/// `R(η)` from precomputed trigonometric values.
#[inline]
pub fn rotation_trig<S: Scalar>(t: &EulerTrig<S>) -> Matrix3<S> {
    let EulerTrig {
        sphi,
        cphi,
        sth,
        cth,
        spsi,
        cpsi,
    } = *t;
    Matrix3::new(
        cpsi * cth,
        cpsi * sth * sphi - spsi * cphi,
        cpsi * sth * cphi + spsi * sphi,
        spsi * cth,
        spsi * sth * sphi + cpsi * cphi,
        spsi * sth * cphi - cpsi * sphi,
        -sth,
        cth * sphi,
        cth * cphi,
    )
}

/// `W(η)` with `ω = W η̇` (body rates from Euler-angle rates).
#[inline]
pub fn euler_rate_to_body(eta: &Vector3<f64>) -> Matrix3<f64> {
    let t = EulerTrig::new(eta);
    w_trig(&t)
}

/// `W(η)` from precomputed trigonometric values.
#[inline]
pub fn w_trig<S: Scalar>(t: &EulerTrig<S>) -> Matrix3<S> {
    let (o, z) = (S::one(), S::zero());
    Matrix3::new(
        o,
        z,
        -t.sth,
        z,
        t.cphi,
        t.sphi * t.cth,
        z,
        -t.sphi,
        t.cphi * t.cth,
    )
}

/// Below this |cos θ| the Euler-angle model is treated as singular: W⁻¹ and
/// M⁻¹ have entries of order 1/cos θ and 1/cos²θ, so at 1e-6 they reach 1e6
/// and 1e12, where a gain-sized error already costs six digits of the
/// command. Every check of the θ = ±90° singularity (controllers, plants, the
/// flight loop's stop rule) uses this one value.
pub const SINGULAR_COS: f64 = 1e-6;

/// Whether the pitch with cosine `cth` is at the Euler-angle singularity
/// (|cos θ| < [`SINGULAR_COS`], or not a number).
#[inline]
pub fn is_singular(cth: f64) -> bool {
    cth.is_nan() || cth.abs() < SINGULAR_COS
}

/// `W⁻¹(η)` of eq. (4), with `η̇ = W⁻¹ ω`. Returns `None` at the singularity
/// ([`is_singular`]).
#[inline]
pub fn body_to_euler_rate(eta: &Vector3<f64>) -> Option<Matrix3<f64>> {
    w_inv_trig(&EulerTrig::new(eta))
}

/// `W⁻¹(η)` from precomputed trigonometric values; `None` at the singularity.
#[inline]
pub fn w_inv_trig<S: Scalar>(t: &EulerTrig<S>) -> Option<Matrix3<S>> {
    if is_singular(t.cth.value()) {
        return None;
    }
    let (o, z) = (S::one(), S::zero());
    let sec = o / t.cth;
    let tan = t.sth * sec;
    Some(Matrix3::new(
        o,
        t.sphi * tan,
        t.cphi * tan,
        z,
        t.cphi,
        -t.sphi,
        z,
        t.sphi * sec,
        t.cphi * sec,
    ))
}

/// Time derivative `Ẇ(η, η̇)` of `W(η)`.
#[inline]
pub fn w_dot_trig(t: &EulerTrig, eta_dot: &Vector3<f64>) -> Matrix3<f64> {
    let (dphi, dth) = (eta_dot[0], eta_dot[1]);
    Matrix3::new(
        0.0,
        0.0,
        -t.cth * dth,
        0.0,
        -t.sphi * dphi,
        t.cphi * t.cth * dphi - t.sphi * t.sth * dth,
        0.0,
        -t.cphi * dphi,
        -t.sphi * t.cth * dphi - t.cphi * t.sth * dth,
    )
}

/// The skew-symmetric matrix `[v]×` with `[v]× w = v × w`.
#[inline]
pub fn skew(v: &Vector3<f64>) -> Matrix3<f64> {
    Matrix3::new(0.0, -v[2], v[1], v[2], 0.0, -v[0], -v[1], v[0], 0.0)
}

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

/// The attitude whose body z axis is the unit vector `b3` (with `b3_z > 0`)
/// and whose ZYX yaw is ψ, given `(sin ψ, cos ψ)`: the rotation
/// `[b₁ b₂ b₃]` with `b₁ = (y_ψ × b₃)/|y_ψ × b₃|`, `y_ψ = (−sin ψ, cos ψ, 0)`,
/// `b₂ = b₃ × b₁`. It is `R(φ, θ, ψ)` of eq. (2) for the roll and pitch that
/// put `b₃` there (`b₁` lies in the vertical plane of heading ψ, as the
/// ZYX convention's does), without computing φ and θ.
#[inline]
pub fn attitude_of_thrust_direction(b3: &Vector3<f64>, yaw: (f64, f64)) -> UnitQuaternion<f64> {
    let (sy, cy) = yaw;
    let b1 = Vector3::new(-sy, cy, 0.0).cross(b3);
    let b1 = b1 / sqrt(b1.norm_squared());
    let b2 = b3.cross(&b1);
    let r = Matrix3::from_columns(&[b1, b2, *b3]);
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::chain::Taylor;

    #[test]
    fn known_trig_is_lifted_only_for_its_own_angles() {
        // On jets: the lifted values (from a rotation matrix) and the
        // computed ones agree, derivatives included; with the values of
        // another η the known ones must not be used.
        let eta = Vector3::new(0.3, -0.2, 1.1);
        let rate = Vector3::new(0.5, 0.7, -0.4);
        let jets: Vector3<Taylor<3>> = Vector3::from_fn(|i, _| Taylor::new([eta[i], rate[i], 0.2]));
        let (_, at) = euler_zyx_trig(&rotation(&eta));
        let of = EulerTrig::of(&jets);
        let close = |a: &EulerTrig<Taylor<3>>, b: &EulerTrig<Taylor<3>>, tol: f64| {
            let pairs = [
                (a.sphi, b.sphi),
                (a.cphi, b.cphi),
                (a.sth, b.sth),
                (a.cth, b.cth),
                (a.spsi, b.spsi),
                (a.cpsi, b.cpsi),
            ];
            pairs
                .iter()
                .all(|(x, y)| x.c.iter().zip(&y.c).all(|(p, q)| (p - q).abs() <= tol))
        };
        assert!(close(
            &EulerTrig::known_or_of(&jets, Some(&(eta, at))),
            &of,
            1e-15
        ));
        assert!(close(&EulerTrig::known_or_of(&jets, None), &of, 0.0));
        let other = eta + Vector3::new(0.1, 0.0, 0.0);
        let (_, wrong) = euler_zyx_trig(&rotation(&other));
        let got = EulerTrig::known_or_of(&jets, Some(&(other, wrong)));
        assert!(
            close(&got, &of, 0.0),
            "the known values of another η were used"
        );
    }
}
