//! Rotational dynamics in Euler angles: `M(η) η̈ + C(η, η̇) η̇ = τ_η` (eq. 8).
//!
//! `M = Wᵀ J W` (eq. 9, J = diag(Ixx, Iyy, Izz)) and `C` is the Coriolis matrix
//! of eq. (11) with the errata applied: `c12` carries the extra `− Ixx ψ̇ cθ`
//! and every printed "− −" in `c32`, `c33` is a single minus. With these,
//! `Ṁ − 2C` is skew-symmetric and `C η̇ = Wᵀ(J Ẇ η̇ + ω × J ω)`.
//! `τ_η = Wᵀ τ_body` is the generalized torque (ERRATA, eq. 8).

use super::attitude::{w_dot_trig, w_inv_trig, w_trig, EulerTrig};
use crate::chain::Scalar;
use crate::params::Vehicle;
use nalgebra::{Matrix3, Vector3};

/// `[sin φ, cos φ, sin θ, cos θ]`: the values `M` and `C` depend on.
#[inline]
fn trig4<S: Scalar>(t: &EulerTrig<S>) -> [S; 4] {
    [t.sphi, t.cphi, t.sth, t.cth]
}

/// Inertia matrix `M(η)` of eq. (9).
#[inline]
pub fn inertia_matrix<S: Scalar>(v: &Vehicle, t: &EulerTrig<S>) -> Matrix3<S> {
    let (ixx, iyy, izz) = (v.ixx, v.iyy, v.izz);
    let [sphi, cphi, sth, cth] = trig4(t);
    // Written scalar-first (x·k rather than k·x) so that it is generic over
    // the scalar; the products are the same bits for f64.
    let m13 = sth * (-ixx);
    let m23 = cphi * (iyy - izz) * sphi * cth;
    let z = S::zero();
    Matrix3::new(
        S::constant(ixx),
        z,
        m13,
        z,
        cphi * iyy * cphi + sphi * izz * sphi,
        m23,
        m13,
        m23,
        sth * ixx * sth + sphi * iyy * sphi * cth * cth + cphi * izz * cphi * cth * cth,
    )
}

/// Coriolis matrix `C(η, η̇)` of eq. (11), corrected per ERRATA.
#[inline]
pub fn coriolis_matrix<S: Scalar>(
    v: &Vehicle,
    t: &EulerTrig<S>,
    eta_dot: &Vector3<S>,
) -> Matrix3<S> {
    let (ixx, iyy, izz) = (v.ixx, v.iyy, v.izz);
    let [sphi, cphi, sth, cth] = trig4(t);
    let (dphi, dth, dpsi) = (eta_dot[0], eta_dot[1], eta_dot[2]);
    let (s2phi, c2phi, c2th) = (sphi * sphi, cphi * cphi, cth * cth);
    let a = iyy - izz;

    let c11 = S::zero();
    // ERRATA: the printed c12 lacks the final − Ixx ψ̇ cθ.
    let c12 =
        (dth * cphi * sphi + dpsi * s2phi * cth) * a - dpsi * a * c2phi * cth - dpsi * ixx * cth;
    let c13 = dpsi * (-a) * cphi * sphi * c2th;
    let c21 =
        (dth * cphi * sphi + dpsi * s2phi * cth) * (-a) + dpsi * a * c2phi * cth + dpsi * ixx * cth;
    let c22 = dphi * (-a) * cphi * sphi;
    let c23 =
        dpsi * (-ixx) * sth * cth + dpsi * iyy * s2phi * cth * sth + dpsi * izz * c2phi * sth * cth;
    let c31 = dpsi * a * c2th * sphi * cphi - dth * ixx * cth;
    // ERRATA: "− −" in c32 and c33 is a single minus.
    let c32 = (dth * cphi * sphi * sth + dphi * s2phi * cth) * (-a)
        + dphi * a * c2phi * cth
        + dpsi * ixx * sth * cth
        - dpsi * iyy * s2phi * sth * cth
        - dpsi * izz * c2phi * sth * cth;
    let c33 = dphi * a * cphi * sphi * c2th
        - dth * iyy * s2phi * cth * sth
        - dth * izz * c2phi * cth * sth
        + dth * ixx * cth * sth;
    Matrix3::new(c11, c12, c13, c21, c22, c23, c31, c32, c33)
}

/// The Coriolis/centrifugal torque `C(η, η̇) η̇`, by eq. (11).
#[inline]
pub fn coriolis_torque<S: Scalar>(
    v: &Vehicle,
    t: &EulerTrig<S>,
    eta_dot: &Vector3<S>,
) -> Vector3<S> {
    coriolis_matrix(v, t, eta_dot) * eta_dot
}

/// The same torque by Newton–Euler, `Wᵀ(J Ẇ η̇ + ω × J ω)` with `ω = W η̇`:
/// an independent code path used to check eq. (11).
#[inline]
pub fn coriolis_torque_newton_euler(
    v: &Vehicle,
    t: &EulerTrig,
    eta_dot: &Vector3<f64>,
) -> Vector3<f64> {
    let j = Vector3::new(v.ixx, v.iyy, v.izz);
    let w = w_trig(t);
    let omega = w * eta_dot;
    let jw = j.component_mul(&omega);
    let jwdot = j.component_mul(&(w_dot_trig(t, eta_dot) * eta_dot));
    w.transpose() * (jwdot + omega.cross(&jw))
}

/// Solves `M(η) x = b` through `M⁻¹ = W⁻¹ J⁻¹ W⁻ᵀ` (no matrix factorisation).
/// Returns `None` where cos θ = 0, where M is singular.
#[inline]
pub fn solve_inertia<S: Scalar>(
    v: &Vehicle,
    t: &EulerTrig<S>,
    b: &Vector3<S>,
) -> Option<Vector3<S>> {
    let w_inv = w_inv_trig(t)?;
    let y = w_inv.transpose() * b;
    let y = Vector3::new(y[0] / v.ixx, y[1] / v.iyy, y[2] / v.izz);
    Some(w_inv * y)
}

/// `M(η)⁻¹ = W⁻¹ J⁻¹ W⁻ᵀ` (no matrix factorisation); `None` at the
/// singularity, where M is not invertible.
#[inline]
pub fn inverse_inertia_matrix<S: Scalar>(v: &Vehicle, t: &EulerTrig<S>) -> Option<Matrix3<S>> {
    let w = w_inv_trig(t)?;
    let j_inv = [1.0 / v.ixx, 1.0 / v.iyy, 1.0 / v.izz];
    let mut wj = w;
    for c in 0..3 {
        for r in 0..3 {
            wj[(r, c)] *= S::constant(j_inv[c]);
        }
    }
    Some(wj * w.transpose())
}

/// Euler-angle acceleration `η̈ = M⁻¹(τ_η − C η̇)`: eq. (12) as corrected by
/// ERRATA (the paper prints `−C η̇ + M⁻¹ τ`). `None` where M is singular.
#[inline]
pub fn euler_acceleration(
    v: &Vehicle,
    t: &EulerTrig,
    eta_dot: &Vector3<f64>,
    tau_eta: &Vector3<f64>,
) -> Option<Vector3<f64>> {
    solve_inertia(v, t, &(tau_eta - coriolis_torque(v, t, eta_dot)))
}

/// Generalized torque from body torques, `τ_η = Wᵀ τ_body`.
#[inline]
pub fn generalized_torque(t: &EulerTrig, tau_body: &Vector3<f64>) -> Vector3<f64> {
    w_trig(t).transpose() * tau_body
}

/// Rotational kinetic energy `½ η̇ᵀ M η̇ = ½ ωᵀ J ω`.
#[inline]
pub fn rotational_energy(v: &Vehicle, t: &EulerTrig, eta_dot: &Vector3<f64>) -> f64 {
    0.5 * eta_dot.dot(&(inertia_matrix(v, t) * eta_dot))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn inverse_inertia_times_inertia_is_identity_and_none_at_the_singularity() {
        let v = Vehicle {
            ixx: 9.0,
            iyy: 10.6,
            izz: 14.0,
            ..Vehicle::paper()
        };
        for eta in [[0.3, -1.1, 2.8], [-2.0, 0.4, -0.7], [0.0, 1.5, 0.1]] {
            let t = EulerTrig::new(&Vector3::from(eta));
            let m_inv = inverse_inertia_matrix(&v, &t).unwrap();
            let err = (inertia_matrix(&v, &t) * m_inv - Matrix3::identity())
                .abs()
                .max();
            assert!(err < 1e-12, "{eta:?}: {err:e}");
        }
        let t = EulerTrig::new(&Vector3::new(0.2, core::f64::consts::FRAC_PI_2, 0.0));
        assert!(inverse_inertia_matrix(&v, &t).is_none());
    }
}
