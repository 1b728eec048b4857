//! Attitude kinematics in ZYX Euler angles η = [φ, θ, ψ].
//!
//! * `R(η) = Rz(ψ)·Ry(θ)·Rx(φ)` maps body vectors to the inertial frame (eq. 2).
//! * `ω = W(η)·η̇` maps Euler-angle rates to body rates; `W⁻¹` is eq. (4)
//!   (whose left side should read (φ̇, θ̇, ψ̇), see ERRATA). det W = cos θ, so
//!   both are singular at θ = ±π/2.

use crate::math::sin_cos;
use nalgebra::{Matrix3, Vector3};

/// Sines and cosines of the three Euler angles, computed once and shared.
#[derive(Debug, Clone, Copy)]
pub struct EulerTrig {
    /// sin φ
    pub sphi: f64,
    /// cos φ
    pub cphi: f64,
    /// sin θ
    pub sth: f64,
    /// cos θ
    pub cth: f64,
    /// sin ψ
    pub spsi: f64,
    /// cos ψ
    pub cpsi: f64,
}

impl EulerTrig {
    /// Evaluates the trigonometric functions of `eta = [φ, θ, ψ]`.
    #[inline]
    pub fn new(eta: &Vector3<f64>) -> Self {
        let (sphi, cphi) = sin_cos(eta[0]);
        let (sth, cth) = sin_cos(eta[1]);
        let (spsi, cpsi) = sin_cos(eta[2]);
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
pub fn rotation_trig(t: &EulerTrig) -> Matrix3<f64> {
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
pub fn w_trig(t: &EulerTrig) -> Matrix3<f64> {
    Matrix3::new(
        1.0,
        0.0,
        -t.sth,
        0.0,
        t.cphi,
        t.sphi * t.cth,
        0.0,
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
    !(cth.abs() >= SINGULAR_COS)
}

/// `W⁻¹(η)` of eq. (4), with `η̇ = W⁻¹ ω`. Returns `None` at the singularity
/// ([`is_singular`]).
#[inline]
pub fn body_to_euler_rate(eta: &Vector3<f64>) -> Option<Matrix3<f64>> {
    w_inv_trig(&EulerTrig::new(eta))
}

/// `W⁻¹(η)` from precomputed trigonometric values; `None` at the singularity.
#[inline]
pub fn w_inv_trig(t: &EulerTrig) -> Option<Matrix3<f64>> {
    if is_singular(t.cth) {
        return None;
    }
    let sec = 1.0 / t.cth;
    let tan = t.sth * sec;
    Some(Matrix3::new(
        1.0,
        t.sphi * tan,
        t.cphi * tan,
        0.0,
        t.cphi,
        -t.sphi,
        0.0,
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
