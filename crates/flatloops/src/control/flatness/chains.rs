//! The two chains of the realizable quadrotor, each a two-block instance of
//! [`Blocks`]: the translational chain (position → velocity, whose input is
//! the thrust acceleration of the [`ThrustInversion`](super::ThrustInversion)
//! stage) and the rotational chain in Euler angles (angles → rates →
//! generalized torque).

use crate::chain::{Blocks, Gain, Scalar};
use crate::params::{DragModel, Vehicle};
use crate::quadrotor::attitude::{is_singular, EulerTrig};
use crate::quadrotor::drag::drag_acceleration;
use crate::quadrotor::rotational::{
    coriolis_torque, inertia_matrix, inverse_inertia_matrix, solve_inertia,
};
use nalgebra::{Matrix3, Vector3};

/// The translational chain `ṗ = v_el`, `v̇_el = A/m + z`, with z the thrust
/// acceleration `(U1/m)·R(η)e₃ − g e₃` of eq. (13): f₀ = 0, g₀ = g₁ = I,
/// f₁ = A/m (+ F̂/m with a force estimate F̂, see [`Translational::disturbance`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Translational {
    /// The vehicle whose mass and drag coefficients enter A/m.
    pub vehicle: Vehicle,
    /// What the aerodynamic force depends on.
    pub drag: DragModel,
    /// Estimated unmodelled acceleration F̂/m \[m/s²\], inertial, taken as
    /// constant over the step; zero without compensation.
    pub disturbance: Vector3<f64>,
}

impl Translational {
    /// The chain of `vehicle` with drag model `drag`.
    pub fn new(vehicle: &Vehicle, drag: DragModel) -> Self {
        Self {
            vehicle: *vehicle,
            drag,
            disturbance: Vector3::zeros(),
        }
    }

    /// `A/m` at position `pos` and velocity `vel`.
    #[inline]
    pub fn drag_acceleration<S: Scalar>(&self, pos: &Vector3<S>, vel: &Vector3<S>) -> Vector3<S> {
        drag_acceleration(&self.vehicle, self.drag, pos, vel)
    }
}

impl Blocks<3, 2> for Translational {
    #[inline(always)]
    fn drift<S: Scalar>(&self, i: usize, x: &[Vector3<S>]) -> Vector3<S> {
        if i == 0 {
            Vector3::zeros()
        } else {
            let a = self.drag_acceleration(&x[0], &x[1]);
            a + self.disturbance.map(S::constant)
        }
    }
    #[inline]
    fn gain<S: Scalar>(&self, _: usize, _: &[Vector3<S>]) -> Gain<S, 3> {
        Gain::Identity
    }
}

/// The translational chain with an integral block in front: `ξ̇ = p`
/// (the reference's block-0 jet is `[0, p_r, ṗ_r, …]`, so that e₀ = ξ is
/// the integral of the position error and ė₀ = p − p_r), then `ṗ = v_el`,
/// `v̇_el = A/m + z` as in [`Translational`]. The chain's virtual controls
/// are `p* = p_r − K₀ξ`, `v_el* = ṗ* − K₁(p − p*)`, and z* as before, with
/// the error dynamics `ė₀ = −K₀e₀ + e₁`, `ė₁ = −K₁e₁ + e₂`, `ė₂ = −K₂e₂`:
/// at an equilibrium under a constant unmodelled force, p = p_r.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct IntegralTranslational(pub Translational);

impl Blocks<3, 3> for IntegralTranslational {
    #[inline]
    fn drift<S: Scalar>(&self, i: usize, x: &[Vector3<S>]) -> Vector3<S> {
        if i == 0 {
            Vector3::zeros()
        } else {
            self.0.drift(i - 1, &x[1..])
        }
    }
    #[inline]
    fn gain<S: Scalar>(&self, _: usize, _: &[Vector3<S>]) -> Gain<S, 3> {
        Gain::Identity
    }
}

/// The rotational chain in Euler angles, `η̇ = η̇`, `η̈ = M⁻¹(τ_η − Cη̇)`
/// (eq. 12 as corrected): f₀ = 0, g₀ = I, f₁ = −M⁻¹Cη̇, g₁ = M⁻¹, input τ_η.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EulerRotational {
    /// The vehicle whose inertias enter M and C.
    pub vehicle: Vehicle,
    /// Trigonometric values of one η, reused when the chain asks at that η.
    cached: Option<(Vector3<f64>, EulerTrig<f64>)>,
}

impl EulerRotational {
    /// The rotational chain of `vehicle`.
    pub const fn new(vehicle: Vehicle) -> Self {
        Self {
            vehicle,
            cached: None,
        }
    }

    /// The same chain with the sines and cosines of `eta` known (read off
    /// the rotation matrix), so that no trigonometric call is made at it.
    pub fn at(self, eta: &Vector3<f64>, t: &EulerTrig) -> Self {
        Self {
            cached: Some((*eta, *t)),
            ..self
        }
    }

    #[inline]
    fn trig<S: Scalar>(&self, eta: &Vector3<S>) -> EulerTrig<S> {
        EulerTrig::known_or_of(eta, self.cached.as_ref())
    }
}

impl Blocks<3, 2> for EulerRotational {
    #[inline]
    fn drift<S: Scalar>(&self, i: usize, x: &[Vector3<S>]) -> Vector3<S> {
        if i == 0 {
            return Vector3::zeros();
        }
        let t = self.trig(&x[0]);
        let c = coriolis_torque(&self.vehicle, &t, &x[1]);
        solve_inertia(&self.vehicle, &t, &c).map_or(Vector3::repeat(S::constant(f64::NAN)), |v| -v)
    }

    #[inline]
    fn gain<S: Scalar>(&self, i: usize, x: &[Vector3<S>]) -> Gain<S, 3> {
        if i == 0 {
            return Gain::Identity;
        }
        // M⁻¹ = W⁻¹ J⁻¹ W⁻ᵀ.
        let t = self.trig(&x[0]);
        Gain::Full(
            inverse_inertia_matrix(&self.vehicle, &t)
                .unwrap_or(Matrix3::repeat(S::constant(f64::NAN))),
        )
    }

    /// Block 1: `τ_η = M(η) w + C(η, η̇) η̇`, a product and no inverse.
    #[inline]
    fn invert<S: Scalar>(&self, i: usize, x: &[Vector3<S>], w: &Vector3<S>) -> Option<Vector3<S>> {
        if i == 0 {
            return Some(*w);
        }
        let t = self.trig(&x[0]);
        if is_singular(t.cth.value()) {
            return None;
        }
        Some(inertia_matrix(&self.vehicle, &t) * w + coriolis_torque(&self.vehicle, &t, &x[1]))
    }
}
