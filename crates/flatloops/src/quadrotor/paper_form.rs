//! The paper's fully actuated quadrotor model, eq. (19), as a two-block chain.
//!
//! State `x = [x, y, z, φ, θ, ψ, ẋ, ẏ, ż, φ̇, θ̇, ψ̇]` (eq. 20), input
//! `u = [v1, v2, v3, τφ, τθ, τψ]` (eq. 21), with `v` the thrust acceleration
//! of eq. (13) and `τ_η` the generalized torque:
//!
//! ```text
//! block 1:  ẋ₁,₆  = x₇,₁₂                                 (f₁ = 0, g₁ = I, eq. 22)
//! block 2:  ẋ₇,₁₂ = [A/m; −M⁻¹ C η̇] + diag(I, M⁻¹)·u      (eq. 23)
//! ```
//!
//! with `A = −K·ξ` (drag on position, as printed) or `A = −K·ξ̇` (on velocity).
//! The paper writes the translational drift as `K_E x_E`, i.e. `A/m`.

use super::attitude::{is_singular, EulerTrig};
use super::drag::drag_acceleration;
use super::rotational::{coriolis_torque, inertia_matrix, inverse_inertia_matrix, solve_inertia};
use crate::chain::{Blocks, Gain, Scalar};
use crate::params::{DragModel, Vehicle};
use nalgebra::{Matrix3, Matrix6, SVector, Vector3, Vector6};

/// The 12-dimensional state of eq. (20).
pub type State = SVector<f64, 12>;
/// The six inputs of eq. (21).
pub type Input = Vector6<f64>;

/// Splits a state into `(x₁,₆, x₇,₁₂)`.
#[inline]
pub fn split(x: &State) -> (Vector6<f64>, Vector6<f64>) {
    (
        x.fixed_rows::<6>(0).into_owned(),
        x.fixed_rows::<6>(6).into_owned(),
    )
}

/// Joins `(x₁,₆, x₇,₁₂)` into a state.
#[inline]
pub fn join(x1: &Vector6<f64>, x2: &Vector6<f64>) -> State {
    let mut x = State::zeros();
    x.fixed_rows_mut::<6>(0).copy_from(x1);
    x.fixed_rows_mut::<6>(6).copy_from(x2);
    x
}

/// The model is singular where cos θ = 0 (M(η) and W⁻¹ are not invertible).
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
#[error("Euler-angle model is singular at theta = {theta} rad (cos theta = 0)")]
pub struct Singular {
    /// The pitch angle at which the model could not be evaluated.
    pub theta: f64,
}

/// The paper's model (eq. 19) for one vehicle and drag model.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PaperModel {
    /// Vehicle parameters.
    pub vehicle: Vehicle,
    /// How the aerodynamic force depends on the state.
    pub drag: DragModel,
}

impl PaperModel {
    /// A model of `vehicle` with the given drag model.
    pub const fn new(vehicle: Vehicle, drag: DragModel) -> Self {
        Self { vehicle, drag }
    }

    /// Aerodynamic acceleration `A/m`.
    #[inline]
    pub fn drag_acceleration(&self, pos: &Vector3<f64>, vel: &Vector3<f64>) -> Vector3<f64> {
        drag_acceleration(&self.vehicle, self.drag, pos, vel)
    }

    /// The state derivative `ẋ = F(x, u)` of eq. (19), with η̈ = M⁻¹(τ − Cη̇)
    /// (eq. 12 as corrected).
    #[inline]
    pub fn derivative(&self, x: &State, u: &Input) -> Result<State, Singular> {
        let pos = x.fixed_rows::<3>(0).into_owned();
        let eta = x.fixed_rows::<3>(3).into_owned();
        let vel = x.fixed_rows::<3>(6).into_owned();
        let eta_dot = x.fixed_rows::<3>(9).into_owned();
        let t = EulerTrig::new(&eta);
        let acc = self.drag_acceleration(&pos, &vel) + u.fixed_rows::<3>(0);
        let tau = u.fixed_rows::<3>(3) - coriolis_torque(&self.vehicle, &t, &eta_dot);
        let eta_ddot = solve_inertia(&self.vehicle, &t, &tau).ok_or(Singular { theta: eta[1] })?;
        let mut d = State::zeros();
        d.fixed_rows_mut::<3>(0).copy_from(&vel);
        d.fixed_rows_mut::<3>(3).copy_from(&eta_dot);
        d.fixed_rows_mut::<3>(6).copy_from(&acc);
        d.fixed_rows_mut::<3>(9).copy_from(&eta_ddot);
        Ok(d)
    }
}

/// `[a; b]` of two 3-vectors.
#[inline]
fn stack<S: Scalar>(a: &Vector3<S>, b: &Vector3<S>) -> Vector6<S> {
    Vector6::new(a[0], a[1], a[2], b[0], b[1], b[2])
}

/// Block 0 is kinematic (f₀ = 0, g₀ = I); block 1 is eq. (23).
impl Blocks<6, 2> for PaperModel {
    #[inline]
    fn drift<S: Scalar>(&self, i: usize, x: &[Vector6<S>]) -> Vector6<S> {
        if i == 0 {
            return Vector6::zeros();
        }
        let pos = x[0].fixed_rows::<3>(0).into_owned();
        let eta = x[0].fixed_rows::<3>(3).into_owned();
        let vel = x[1].fixed_rows::<3>(0).into_owned();
        let eta_dot = x[1].fixed_rows::<3>(3).into_owned();
        let t = EulerTrig::of(&eta);
        let c = coriolis_torque(&self.vehicle, &t, &eta_dot);
        // A NaN here makes the controller's output non-finite, which the
        // simulator reports as a singularity; the exact solve needs cos θ ≠ 0.
        let rot = solve_inertia(&self.vehicle, &t, &c)
            .map_or(Vector3::repeat(S::constant(f64::NAN)), |v| -v);
        stack(
            &drag_acceleration(&self.vehicle, self.drag, &pos, &vel),
            &rot,
        )
    }

    #[inline]
    fn gain<S: Scalar>(&self, i: usize, x: &[Vector6<S>]) -> Gain<S, 6> {
        if i == 0 {
            return Gain::Identity;
        }
        // g₁ = diag(I, M⁻¹), M⁻¹ = W⁻¹ J⁻¹ W⁻ᵀ.
        let eta = x[0].fixed_rows::<3>(3).into_owned();
        let t = EulerTrig::of(&eta);
        let m_inv = inverse_inertia_matrix(&self.vehicle, &t)
            .unwrap_or(Matrix3::repeat(S::constant(f64::NAN)));
        let mut g = Matrix6::identity();
        g.fixed_view_mut::<3, 3>(3, 3).copy_from(&m_inv);
        Gain::Full(g)
    }

    #[inline]
    fn invert<S: Scalar>(&self, i: usize, x: &[Vector6<S>], w: &Vector6<S>) -> Option<Vector6<S>> {
        if i == 0 {
            return Some(*w);
        }
        // [ξ̈; η̈] = w with ξ̈ = A/m + v and η̈ = M⁻¹(τ − Cη̇):
        // v = w_ξ − A/m and τ = M w_η + C η̇ (no inverse, trig once).
        let pos = x[0].fixed_rows::<3>(0).into_owned();
        let eta = x[0].fixed_rows::<3>(3).into_owned();
        let vel = x[1].fixed_rows::<3>(0).into_owned();
        let eta_dot = x[1].fixed_rows::<3>(3).into_owned();
        let t = EulerTrig::of(&eta);
        if is_singular(t.cth.value()) {
            return None;
        }
        let v = w.fixed_rows::<3>(0) - drag_acceleration(&self.vehicle, self.drag, &pos, &vel);
        let tau = inertia_matrix(&self.vehicle, &t) * w.fixed_rows::<3>(3)
            + coriolis_torque(&self.vehicle, &t, &eta_dot);
        Some(stack(&v, &tau))
    }
}
