//! Rotational dynamics in Euler angles: `M(η) η̈ + C(η, η̇) η̇ = τ_η` (eq. 8).
//!
//! `M = Wᵀ J W` (eq. 9, J = diag(Ixx, Iyy, Izz)) and `C` is the Coriolis matrix
//! of eq. (11) with the errata applied: `c12` carries the extra `− Ixx ψ̇ cθ`
//! and every printed "− −" in `c32`, `c33` is a single minus. With these,
//! `Ṁ − 2C` is skew-symmetric and `C η̇ = Wᵀ(J Ẇ η̇ + ω × J ω)`.
//! `τ_η = Wᵀ τ_body` is the generalized torque (ERRATA, eq. 8).

use super::attitude::{w_dot_trig, w_inv_trig, w_trig, EulerTrig};
use crate::params::Vehicle;
use nalgebra::{Matrix3, Vector3};

/// Inertia matrix `M(η)` of eq. (9).
#[inline]
pub fn inertia_matrix(v: &Vehicle, t: &EulerTrig) -> Matrix3<f64> {
    let (ixx, iyy, izz) = (v.ixx, v.iyy, v.izz);
    let EulerTrig {
        sphi,
        cphi,
        sth,
        cth,
        ..
    } = *t;
    let m13 = -ixx * sth;
    let m23 = (iyy - izz) * cphi * sphi * cth;
    Matrix3::new(
        ixx,
        0.0,
        m13,
        0.0,
        iyy * cphi * cphi + izz * sphi * sphi,
        m23,
        m13,
        m23,
        ixx * sth * sth + iyy * sphi * sphi * cth * cth + izz * cphi * cphi * cth * cth,
    )
}

/// Coriolis matrix `C(η, η̇)` of eq. (11), corrected per ERRATA.
#[inline]
pub fn coriolis_matrix(v: &Vehicle, t: &EulerTrig, eta_dot: &Vector3<f64>) -> Matrix3<f64> {
    let (ixx, iyy, izz) = (v.ixx, v.iyy, v.izz);
    let EulerTrig {
        sphi,
        cphi,
        sth,
        cth,
        ..
    } = *t;
    let (dphi, dth, dpsi) = (eta_dot[0], eta_dot[1], eta_dot[2]);
    let (s2phi, c2phi, c2th) = (sphi * sphi, cphi * cphi, cth * cth);
    let a = iyy - izz;

    let c11 = 0.0;
    // ERRATA: the printed c12 lacks the final − Ixx ψ̇ cθ.
    let c12 =
        a * (dth * cphi * sphi + dpsi * s2phi * cth) - a * dpsi * c2phi * cth - ixx * dpsi * cth;
    let c13 = -a * dpsi * cphi * sphi * c2th;
    let c21 =
        -a * (dth * cphi * sphi + dpsi * s2phi * cth) + a * dpsi * c2phi * cth + ixx * dpsi * cth;
    let c22 = -a * dphi * cphi * sphi;
    let c23 =
        -ixx * dpsi * sth * cth + iyy * dpsi * s2phi * cth * sth + izz * dpsi * c2phi * sth * cth;
    let c31 = a * dpsi * c2th * sphi * cphi - ixx * dth * cth;
    // ERRATA: "− −" in c32 and c33 is a single minus.
    let c32 = -a * (dth * cphi * sphi * sth + dphi * s2phi * cth)
        + a * dphi * c2phi * cth
        + ixx * dpsi * sth * cth
        - iyy * dpsi * s2phi * sth * cth
        - izz * dpsi * c2phi * sth * cth;
    let c33 = a * dphi * cphi * sphi * c2th
        - iyy * dth * s2phi * cth * sth
        - izz * dth * c2phi * cth * sth
        + ixx * dth * cth * sth;
    Matrix3::new(c11, c12, c13, c21, c22, c23, c31, c32, c33)
}

/// The Coriolis/centrifugal torque `C(η, η̇) η̇`, by eq. (11).
#[inline]
pub fn coriolis_torque(v: &Vehicle, t: &EulerTrig, eta_dot: &Vector3<f64>) -> Vector3<f64> {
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
pub fn solve_inertia(v: &Vehicle, t: &EulerTrig, b: &Vector3<f64>) -> Option<Vector3<f64>> {
    let w_inv = w_inv_trig(t)?;
    let y = w_inv.transpose() * b;
    let y = Vector3::new(y[0] / v.ixx, y[1] / v.iyy, y[2] / v.izz);
    Some(w_inv * y)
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
