//! Disturbance states for the EKF: a force on the centre of mass (3,
//! inertial frame, N) and a torque about it (3, body frame, N·m), appended to
//! the paper's 12 states as random walks.
//!
//! # Model
//!
//! With `x = [ξ, η, ξ̇, η̇]`, `d = [F, τ_d]` and the input `u = [v, τ_η]` of
//! the paper's model (eq. 19), the augmented state `z = [x, d]` (18) obeys
//!
//! ```text
//! ẋ = F(x, u + Δu(η, d)),    Δu = [F/m ;  W(η)ᵀ τ_d],    ḋ = w_d
//! ```
//!
//! (the torque enters as `τ_η = Wᵀ(τ_B + τ_d)`, ERRATA eq. 8), with
//! `w_d ~ N(0, diag(q_F², q_τ²))` per second. The Jacobian is
//!
//! ```text
//! ∂ż/∂z = [ A(x, u + Δu) + B_τ·[W_φᵀτ_d, W_θᵀτ_d, 0] (η columns)   B_v/m   B_τ Wᵀ ]
//!         [ 0                                                      0       0     ]
//! ```
//!
//! with `A = ∂F/∂x`, `B = [B_v, B_τ] = ∂F/∂u` of [`super::jacobian`] and
//! `W_j = ∂W/∂ηⱼ` (W does not depend on ψ). The finite-difference test below
//! checks every column.

use super::jacobian::{jacobians, w_partials};
use flatloops::quadrotor::attitude::{w_trig, EulerTrig};
use flatloops::quadrotor::paper_form::{Input, PaperModel, Singular, State};
use nalgebra::{SMatrix, SVector, Vector3};
use serde::{Deserialize, Serialize};

/// Number of augmented states.
pub const AUGMENTED: usize = 18;
/// The augmented state `[ξ, η, ξ̇, η̇, F, τ_d]`.
pub type AugmentedState = SVector<f64, AUGMENTED>;
/// Its covariance (and the augmented Jacobian).
pub type AugmentedMatrix = SMatrix<f64, AUGMENTED, AUGMENTED>;

/// The disturbance states' random walks and initial uncertainty.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct DisturbanceStates {
    /// Random-walk density of the force \[N/√s\], ≥ 0.
    pub force_noise: f64,
    /// Random-walk density of the torque \[N·m/√s\], ≥ 0.
    pub torque_noise: f64,
    /// Initial standard deviation of the force \[N\], > 0 (the estimate starts at 0).
    pub force_initial_std: f64,
    /// Initial standard deviation of the torque \[N·m\], > 0.
    pub torque_initial_std: f64,
    /// Correlation time T \[s\] of a first-order Gauss–Markov model
    /// `ḋ = −d/T + w` (DKF only, [`super::dkf`]); `None` (the default): random
    /// walks `ḋ = w`.
    pub correlation_time: Option<f64>,
}

impl Default for DisturbanceStates {
    /// 1 N/√s and 0.1 N·m/√s random walks; initial 10 N and 1 N·m (for the
    /// paper's 40 kg vehicle: a quarter of its weight, and a torque that
    /// tilts it at 0.1 rad/s²).
    fn default() -> Self {
        Self {
            force_noise: 1.0,
            torque_noise: 0.1,
            force_initial_std: 10.0,
            torque_initial_std: 1.0,
            correlation_time: None,
        }
    }
}

impl DisturbanceStates {
    /// Checks every field; errors name it (`disturbance.force_noise`, …).
    pub fn validate(&self) -> Result<(), super::EstimateError> {
        for (field, v, positive) in [
            ("disturbance.force_noise", self.force_noise, false),
            ("disturbance.torque_noise", self.torque_noise, false),
            (
                "disturbance.force_initial_std",
                self.force_initial_std,
                true,
            ),
            (
                "disturbance.torque_initial_std",
                self.torque_initial_std,
                true,
            ),
        ] {
            if !(v.is_finite() && v <= 1e6) || v < 0.0 || (positive && v == 0.0) {
                return Err(super::EstimateError::Setting {
                    field: field.into(),
                    value: crate::setting::number(v),
                    allowed: if positive {
                        "in (0, 1e6] (N or N·m)"
                    } else {
                        "in [0, 1e6] (N or N·m per square root of a second)"
                    },
                });
            }
        }
        if let Some(t) = self.correlation_time {
            if !(t.is_finite() && t > 0.0 && t <= 1e6) {
                return Err(super::EstimateError::Setting {
                    field: "disturbance.correlation_time".into(),
                    value: crate::setting::number(t),
                    allowed: "in (0, 1e6] s",
                });
            }
        }
        Ok(())
    }

    /// The diagonal of `Q` (per second) over the six disturbance states.
    pub(crate) fn process_variance(&self) -> [f64; 6] {
        let (f, t) = (self.force_noise.powi(2), self.torque_noise.powi(2));
        [f, f, f, t, t, t]
    }

    /// The diagonal of `P₀` over the six disturbance states.
    pub(crate) fn initial_variance(&self) -> [f64; 6] {
        let (f, t) = (
            self.force_initial_std.powi(2),
            self.torque_initial_std.powi(2),
        );
        [f, f, f, t, t, t]
    }
}

/// The 12 rigid-body states of `z`.
#[inline]
pub fn rigid_part(z: &AugmentedState) -> State {
    z.fixed_rows::<12>(0).into_owned()
}

/// The input the paper's model sees with the disturbance of `z`:
/// `u + [F/m ; W(η)ᵀ τ_d]`.
#[inline]
pub fn disturbed_input(model: &PaperModel, z: &AugmentedState, u: &Input) -> Input {
    let eta = z.fixed_rows::<3>(3).into_owned();
    let force = z.fixed_rows::<3>(12).into_owned();
    let torque = z.fixed_rows::<3>(15).into_owned();
    let w = w_trig(&EulerTrig::new(&eta));
    let a = force / model.vehicle.mass;
    let t = w.transpose() * torque;
    u + Input::new(a[0], a[1], a[2], t[0], t[1], t[2])
}

/// `ż` of the augmented model (the disturbances constant).
pub fn augmented_derivative(
    model: &PaperModel,
    z: &AugmentedState,
    u: &Input,
) -> Result<AugmentedState, Singular> {
    let dx = model.derivative(&rigid_part(z), &disturbed_input(model, z, u))?;
    let mut dz = AugmentedState::zeros();
    dz.fixed_rows_mut::<12>(0).copy_from(&dx);
    Ok(dz)
}

/// `∂ż/∂z` of the augmented model, analytically (module documentation).
pub fn augmented_jacobian(
    model: &PaperModel,
    z: &AugmentedState,
    u: &Input,
) -> Result<AugmentedMatrix, Singular> {
    let x = rigid_part(z);
    let (a, b) = jacobians(model, &x, &disturbed_input(model, z, u))?;
    let eta = x.fixed_rows::<3>(3).into_owned();
    let torque: Vector3<f64> = z.fixed_rows::<3>(15).into_owned();
    let t = EulerTrig::new(&eta);
    let w = w_trig(&t);
    let wj = w_partials(&t);
    let b_tau = b.fixed_view::<12, 3>(0, 3).into_owned();
    let mut j = AugmentedMatrix::zeros();
    j.fixed_view_mut::<12, 12>(0, 0).copy_from(&a);
    for k in 0..2 {
        let col = b_tau * (wj[k].transpose() * torque);
        let mut c = j.fixed_view_mut::<12, 1>(0, 3 + k);
        c += col;
    }
    let b_v = b.fixed_view::<12, 3>(0, 0) / model.vehicle.mass;
    j.fixed_view_mut::<12, 3>(0, 12).copy_from(&b_v);
    j.fixed_view_mut::<12, 3>(0, 15)
        .copy_from(&(b_tau * w.transpose()));
    Ok(j)
}

#[cfg(test)]
mod tests {
    //! Central differences with h = 1e-5 against the analytic Jacobian, to
    //! 1e-6 relative (as for the 12-state Jacobians, see `jacobian`).

    use super::*;
    use flatloops::{DragModel, Vehicle};
    use rand::{Rng, SeedableRng};

    #[test]
    fn augmented_jacobian_matches_central_differences() {
        let v = Vehicle {
            mass: 1.3,
            gravity: 9.81,
            kx: 0.4,
            ky: 0.7,
            kz: 1.1,
            ixx: 0.8,
            iyy: 1.3,
            izz: 2.1,
        };
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
        for drag in [DragModel::Position, DragModel::Velocity] {
            let model = PaperModel::new(v, drag);
            for _ in 0..100 {
                let mut z = AugmentedState::from_fn(|_, _| rng.random_range(-2.0..2.0));
                z[4] = rng.random_range(-1.3..1.3);
                let u = Input::from_fn(|_, _| rng.random_range(-3.0..3.0));
                let an = augmented_jacobian(&model, &z, &u).unwrap();
                let f = |z: &AugmentedState| augmented_derivative(&model, z, &u).unwrap();
                let scale = f(&z).norm().max(1.0);
                let h = 1e-5;
                for c in 0..AUGMENTED {
                    let e = AugmentedState::ith(c, h);
                    let fd = (f(&(z + e)) - f(&(z - e))) / (2.0 * h);
                    let err = (fd - an.column(c)).amax();
                    assert!(err < 1e-6 * scale, "column {c}: error {err:e}");
                }
            }
        }
    }

    #[test]
    fn the_force_state_is_an_extra_acceleration() {
        let model = PaperModel::new(Vehicle::paper(), DragModel::Velocity);
        let mut z = AugmentedState::zeros();
        z[12] = 4.0;
        z[14] = -8.0;
        let dz = augmented_derivative(&model, &z, &Input::zeros()).unwrap();
        assert_eq!(dz[6], 4.0 / 40.0);
        assert_eq!(dz[8], -8.0 / 40.0);
        // At η = 0, W = I: a body torque is a generalized torque.
        z[15] = 1.06;
        let dz = augmented_derivative(&model, &z, &Input::zeros()).unwrap();
        assert!((dz[9] - 0.1).abs() < 1e-15);
    }
}
