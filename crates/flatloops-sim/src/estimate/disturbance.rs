//! Disturbance states for the EKF: a force on the centre of mass (3,
//! inertial frame, N) and a torque about it (3, body frame, N·m), appended to
//! the paper's 12 states as random walks or first-order Gauss–Markov
//! processes.
//!
//! # Model
//!
//! With `x = [ξ, η, ξ̇, η̇]`, `d = [F, τ_d]` and the input `u = [v, τ_η]` of
//! the paper's model (eq. 19), the augmented state `z = [x, d]` (18) obeys
//!
//! ```text
//! ẋ = F(x, u + Δu(η, d)),    Δu = [F/m ;  W(η)ᵀ τ_d],    ḋ = −β d + w_d
//! ```
//!
//! (the torque enters as `τ_η = Wᵀ(τ_B + τ_d)`, ERRATA eq. 8), with
//! `w_d ~ N(0, diag(q_F², q_τ²))` per second and `β = 1/T` for a
//! correlation time `T` ([`DisturbanceStates::correlation_time`]), `β = 0`
//! for random walks. The Jacobian of the rigid rows is
//!
//! ```text
//! ∂ẋ/∂z = [ A(x, u + Δu) + B_τ·[W_φᵀτ_d, W_θᵀτ_d, 0] (η columns)   B_v/m   B_τ Wᵀ ]
//! ```
//!
//! with `A = ∂F/∂x`, `B = [B_v, B_τ] = ∂F/∂u` of [`super::jacobian`] and
//! `W_j = ∂W/∂ηⱼ` (W does not depend on ψ). The finite-difference test below
//! checks every column.
//!
//! # Discretisation
//!
//! Over a filter step `dt` the rigid states move under the disturbance held
//! at its value at the step's start (one RK4 step of the model above with
//! `ḋ = 0`, [`augmented_derivative`]), and the disturbance itself moves
//! exactly:
//!
//! ```text
//! d_{k+1} = e^{−β dt} d_k + w_k,    Var w_k = q² (1 − e^{−2β dt}) / (2β)   (q² dt at β = 0)
//! ```
//!
//! (`DisturbanceStates::decay` and `step_variance`, crate-internal); the
//! transition's disturbance rows are then `[0, e^{−β dt} I]`, and the held
//! disturbance's effect on the rigid rows differs from the decaying one's
//! by `O(β dt²)`. The stationary variance `q²/(2β) = q² T/2` is the
//! process's spread when it is Gauss–Markov.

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
    /// `ḋ = −d/T + w` (every filter); `None` (the default): random walks
    /// `ḋ = w`.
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
                return Err(super::bad_setting(
                    field,
                    v,
                    if positive {
                        "in (0, 1e6] (N or N·m)"
                    } else {
                        "in [0, 1e6] (N or N·m per square root of a second)"
                    },
                ));
            }
        }
        if let Some(t) = self.correlation_time {
            if !(t.is_finite() && t > 0.0 && t <= 1e6) {
                return Err(super::bad_setting(
                    "disturbance.correlation_time",
                    t,
                    "in (0, 1e6] s",
                ));
            }
        }
        Ok(())
    }

    /// The diagonal of `Q` (per second) over the six disturbance states.
    pub(crate) fn process_variance(&self) -> [f64; 6] {
        let (f, t) = (self.force_noise.powi(2), self.torque_noise.powi(2));
        [f, f, f, t, t, t]
    }

    /// The factor `e^{−dt/T}` by which a Gauss–Markov disturbance decays
    /// over a step `dt` \[s\] (1 for random walks).
    pub(crate) fn decay(&self, dt: f64) -> f64 {
        self.correlation_time.map_or(1.0, |t| (-dt / t).exp())
    }

    /// The variance of the discrete process noise over a step `dt` on the
    /// six disturbance states, `q² (1 − e^{−2dt/T}) T/2` (Gauss–Markov) or
    /// `q² dt` (random walks): module documentation.
    pub(crate) fn step_variance(&self, dt: f64) -> [f64; 6] {
        let scale = match self.correlation_time {
            None => dt,
            // −expm1 keeps the digits when dt ≪ T.
            Some(t) => -(-2.0 * dt / t).exp_m1() * t / 2.0,
        };
        self.process_variance().map(|v| v * scale)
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

    use super::super::jacobian::tests::{assert_central_differences, at_random_states};
    use super::*;
    use flatloops::{DragModel, Vehicle};
    use rand::Rng;

    #[test]
    fn augmented_jacobian_matches_central_differences() {
        at_random_states(11, 100, |model, z: &AugmentedState, rng| {
            let u = Input::from_fn(|_, _| rng.random_range(-3.0..3.0));
            let an = augmented_jacobian(model, z, &u).unwrap();
            let f = |z: &AugmentedState| augmented_derivative(model, z, &u).unwrap();
            assert_central_differences(f, &an, z, (1e-5, 1e-6), "augmented");
        });
    }

    /// The discrete Gauss–Markov step: the decay and the variance against
    /// the integral `∫₀^dt e^{−2βs} q² ds` by the composite Simpson rule,
    /// the random-walk limit as T → ∞, and the stationary variance
    /// `q² T/2` as the fixed point of `P ← e^{−2β dt} P + Var w`.
    #[test]
    fn gauss_markov_step_matches_its_integral_and_its_stationary_variance() {
        let d = DisturbanceStates {
            force_noise: 2.0,
            torque_noise: 0.3,
            correlation_time: Some(0.7),
            ..Default::default()
        };
        for dt in [1e-3, 0.01, 0.3, 2.0] {
            let beta = 1.0 / 0.7;
            assert!((d.decay(dt) - (-beta * dt).exp()).abs() < 1e-15);
            let n = 2000;
            let h = dt / n as f64;
            let simpson: f64 = (0..=n)
                .map(|i| {
                    let w = if i == 0 || i == n {
                        1.0
                    } else if i % 2 == 1 {
                        4.0
                    } else {
                        2.0
                    };
                    w * (-2.0 * beta * i as f64 * h).exp()
                })
                .sum::<f64>()
                * h
                / 3.0;
            let v = d.step_variance(dt);
            for (i, q) in d.process_variance().iter().enumerate() {
                assert!(
                    (v[i] - q * simpson).abs() < 1e-12 * q * dt,
                    "dt {dt}: {}",
                    v[i]
                );
            }
            let a = d.decay(dt).powi(2);
            let stationary = v[0] / (1.0 - a);
            assert!((stationary - 4.0 * 0.7 / 2.0).abs() < 1e-12, "{stationary}");
        }
        let walk = DisturbanceStates::default();
        assert_eq!(walk.decay(0.01), 1.0);
        assert_eq!(walk.step_variance(0.01)[0], 0.01);
        let long = DisturbanceStates {
            correlation_time: Some(1e6),
            ..walk
        };
        assert!((long.step_variance(0.01)[0] - 0.01).abs() < 1e-9);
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
