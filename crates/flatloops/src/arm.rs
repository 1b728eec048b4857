//! A two-link planar robot arm, the paper's Remark 2 example, as a second
//! instance of the generic chain.
//!
//! `M(q) q̈ + C(q, q̇) q̇ + G(q) = τ` with joint angles q = [q₁, q₂] (q₁ from
//! the horizontal, q₂ relative to link 1), gravity along −y:
//!
//! ```text
//! M = [[α + 2β cos q₂, δ + β cos q₂], [δ + β cos q₂, δ]]
//! C = [[−β sin q₂ q̇₂, −β sin q₂ (q̇₁ + q̇₂)], [β sin q₂ q̇₁, 0]]
//! G = [(m₁l_c1 + m₂l₁) g cos q₁ + m₂l_c2 g cos(q₁+q₂), m₂l_c2 g cos(q₁+q₂)]
//! α = I₁ + I₂ + m₁l_c1² + m₂(l₁² + l_c2²),  β = m₂l₁l_c2,  δ = I₂ + m₂l_c2²
//! ```
//!
//! As a chain: block 1 `q̇ = ω` (f₁ = 0, g₁ = I), block 2
//! `ω̇ = −M⁻¹(Cω + G) + M⁻¹τ`.

use crate::chain::{solve, Blocks, Gain, Scalar};
use crate::math::sin_cos;
use nalgebra::{Matrix2, Vector2};

/// Link parameters (SI units).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TwoLinkArm {
    /// Link masses \[kg\].
    pub mass: [f64; 2],
    /// Link lengths \[m\] (only l₁ enters the dynamics).
    pub length: [f64; 2],
    /// Distance from each joint to its link's centre of mass \[m\].
    pub com: [f64; 2],
    /// Link inertias about their centres of mass \[kg·m²\].
    pub inertia: [f64; 2],
    /// Gravity \[m/s²\].
    pub gravity: f64,
}

impl TwoLinkArm {
    /// Uniform 1 m, 1 kg rods.
    pub const fn uniform_rods() -> Self {
        Self {
            mass: [1.0, 1.0],
            length: [1.0, 1.0],
            com: [0.5, 0.5],
            inertia: [1.0 / 12.0, 1.0 / 12.0],
            gravity: 9.81,
        }
    }

    fn abd(&self) -> (f64, f64, f64) {
        let [m1, m2] = self.mass;
        let [l1, _] = self.length;
        let [c1, c2] = self.com;
        let [i1, i2] = self.inertia;
        (
            i1 + i2 + m1 * c1 * c1 + m2 * (l1 * l1 + c2 * c2),
            m2 * l1 * c2,
            i2 + m2 * c2 * c2,
        )
    }

    /// Inertia matrix M(q).
    pub fn inertia_matrix<S: Scalar>(&self, q: &Vector2<S>) -> Matrix2<S> {
        let (a, b, d) = self.abd();
        let (_, c2) = q[1].sin_cos();
        let off = c2 * b + d;
        Matrix2::new(c2 * (2.0 * b) + a, off, off, S::constant(d))
    }

    /// Coriolis matrix C(q, q̇) (Christoffel form: Ṁ − 2C is skew-symmetric).
    pub fn coriolis_matrix<S: Scalar>(&self, q: &Vector2<S>, qd: &Vector2<S>) -> Matrix2<S> {
        let (_, b, _) = self.abd();
        let (s2, _) = q[1].sin_cos();
        Matrix2::new(
            s2 * (-b) * qd[1],
            s2 * (-b) * (qd[0] + qd[1]),
            s2 * b * qd[0],
            S::zero(),
        )
    }

    /// Gravity torque G(q).
    pub fn gravity_torque<S: Scalar>(&self, q: &Vector2<S>) -> Vector2<S> {
        let [m1, m2] = self.mass;
        let [l1, _] = self.length;
        let [c1, c2] = self.com;
        let g = self.gravity;
        let (_, cq1) = q[0].sin_cos();
        let (_, cq12) = (q[0] + q[1]).sin_cos();
        Vector2::new(
            cq1 * ((m1 * c1 + m2 * l1) * g) + cq12 * (m2 * c2 * g),
            cq12 * (m2 * c2 * g),
        )
    }

    /// Total energy (kinetic + potential, potential zero at y = 0).
    pub fn energy(&self, q: &Vector2<f64>, qd: &Vector2<f64>) -> f64 {
        let [m1, m2] = self.mass;
        let [l1, _] = self.length;
        let [c1, c2] = self.com;
        let (s1, _) = sin_cos(q[0]);
        let (s12, _) = sin_cos(q[0] + q[1]);
        let pot = self.gravity * (m1 * c1 * s1 + m2 * (l1 * s1 + c2 * s12));
        0.5 * qd.dot(&(self.inertia_matrix(q) * qd)) + pot
    }

    /// Joint acceleration `q̈ = M⁻¹(τ − Cq̇ − G)`; `None` if M is singular.
    pub fn acceleration<S: Scalar>(
        &self,
        q: &Vector2<S>,
        qd: &Vector2<S>,
        tau: &Vector2<S>,
    ) -> Option<Vector2<S>> {
        let rhs = tau - self.coriolis_matrix(q, qd) * qd - self.gravity_torque(q);
        solve(self.inertia_matrix(q), rhs)
    }
}

/// Block 0 is kinematic (`q̇ = ω`), block 1 `ω̇ = −M⁻¹(Cω + G) + M⁻¹τ`.
impl Blocks<2, 2> for TwoLinkArm {
    fn drift<S: Scalar>(&self, i: usize, x: &[Vector2<S>]) -> Vector2<S> {
        if i == 0 {
            return Vector2::zeros();
        }
        self.acceleration(&x[0], &x[1], &Vector2::zeros())
            .unwrap_or(Vector2::repeat(S::constant(f64::NAN)))
    }
    fn gain<S: Scalar>(&self, i: usize, x: &[Vector2<S>]) -> Gain<S, 2> {
        if i == 0 {
            return Gain::Identity;
        }
        // M⁻¹ of the symmetric 2×2 M in closed form.
        let m = self.inertia_matrix(&x[0]);
        let det = m[(0, 0)] * m[(1, 1)] - m[(0, 1)] * m[(1, 0)];
        Gain::Full(Matrix2::new(m[(1, 1)], -m[(0, 1)], -m[(1, 0)], m[(0, 0)]).map(|v| v / det))
    }
    fn invert<S: Scalar>(&self, i: usize, x: &[Vector2<S>], w: &Vector2<S>) -> Option<Vector2<S>> {
        if i == 0 {
            return Some(*w);
        }
        // g₁⁻¹ = M(q): τ = M w + C q̇ + G, no inverse.
        let (q, qd) = (&x[0], &x[1]);
        Some(self.inertia_matrix(q) * w + self.coriolis_matrix(q, qd) * qd + self.gravity_torque(q))
    }
}
