//! The state of a filter on the sensor suite ([`crate::sensors::suite`]) and
//! what each of its sensors should read, with the analytic Jacobians: the
//! part any filter on those sensors shares.
//!
//! # State (21)
//!
//! `z = [ξ, η, ξ̇, η̇, F, τ_d, b]`: the paper's 12 states, the force
//! (inertial, N) and torque (body, N·m) disturbances of [`super::disturbance`]
//! and the gyro bias `b` (rad/s). The bias is a random walk, the
//! disturbances random walks or Gauss–Markov ([`super::disturbance`]: over a
//! step they are held in the rigid rows and decay by themselves, so
//! [`derivative`] and [`jacobian`] hold them constant); the first 18 states
//! move as in [`super::disturbance`], under the input
//!
//! ```text
//! u(η) = [(U1/m) R(η) e₃ − g e₃ ;  W(η)ᵀ τ_B]
//! ```
//!
//! of the thrust `U1` and body torque `τ_B` applied over the step: the
//! thrust acts along the body axis of the *state's* attitude, so that a
//! tilt error shows in the position and velocity (with the paper's input
//! `v`, an inertial acceleration, the attitude would be seen only by the
//! accelerometer and the yaw source). The Jacobian is the one of
//! [`super::disturbance`] at `τ_d + τ_B` plus `∂v/∂η_j = (U1/m) R_j e₃`.
//!
//! # Measurement functions
//!
//! With `R = R(η)` (ZYX), `W = W(η)`, `R_j = ∂R/∂η_j` and `a = (A(ξ, ξ̇) + F)/m`
//! (the drag and the force disturbance per unit mass), the specific force is
//! `(U1/m) R e₃ + a`:
//!
//! ```text
//! gyro            h_g = W η̇ + b            ∂/∂φ,θ = W_j η̇,  ∂/∂η̇ = W,  ∂/∂b = I
//! accelerometer   h_a = (U1/m) e₃ + Rᵀ a   ∂/∂η_j = R_jᵀ a,  ∂/∂F = Rᵀ/m,
//!                                          ∂/∂ξ or ∂/∂ξ̇ = −Rᵀ K/m (drag model)
//! position        h_p = ξ − L ξ̇            (taken L seconds ago, to first order)
//! yaw             h_ψ = ψ − L ψ̇
//! ```
//!
//! The latency is handled by extrapolating the current estimate back by
//! `L` at constant velocity; the neglected term is `½ ξ̈ L²` (0.1 mm at
//! 2 m/s² and 10 ms, 0.4 mm at 20 ms). The finite-difference test below
//! checks every Jacobian.

use super::disturbance::{augmented_derivative, augmented_jacobian, AugmentedState};
use super::jacobian::w_partials;
use flatloops::control::Wrench;
use flatloops::quadrotor::attitude::{rotation_trig, w_trig, EulerTrig};
use flatloops::quadrotor::paper_form::{Input, PaperModel, Singular, State};
use flatloops::DragModel;
use nalgebra::{Matrix3, SMatrix, SVector, Vector3};

/// Number of states.
pub const SUITE: usize = 21;
/// First index of the force, torque and gyro-bias states.
pub const FORCE: usize = 12;
/// First index of the torque disturbance.
pub const TORQUE: usize = 15;
/// First index of the gyro bias.
pub const BIAS: usize = 18;
/// The state `[ξ, η, ξ̇, η̇, F, τ_d, b]`.
pub type SuiteState = SVector<f64, SUITE>;
/// Its covariance and Jacobian.
pub type SuiteMatrix = SMatrix<f64, SUITE, SUITE>;
/// The Jacobian of a three-axis reading.
pub type Jacobian3 = SMatrix<f64, 3, SUITE>;

fn three(z: &SuiteState, at: usize) -> Vector3<f64> {
    z.fixed_rows::<3>(at).into_owned()
}

fn first18(z: &SuiteState) -> AugmentedState {
    z.fixed_rows::<18>(0).into_owned()
}

/// The 12 rigid-body states of `z`.
#[inline]
pub fn rigid(z: &SuiteState) -> State {
    z.fixed_rows::<12>(0).into_owned()
}

/// The first 18 states with `τ_B` added to the torque disturbance, and the
/// thrust input `[(U1/m) R(η) e₃ − g e₃ ; 0]`: the same motion.
fn lumped(model: &PaperModel, z: &SuiteState, w: &Wrench) -> (AugmentedState, Input) {
    let v = &model.vehicle;
    let r = rotation_trig(&EulerTrig::new(&three(z, 3)));
    let a = r.column(2) * (w.thrust / v.mass) - Vector3::new(0.0, 0.0, v.gravity);
    let mut y = first18(z);
    for i in 0..3 {
        y[TORQUE + i] += w.torque[i];
    }
    (y, Input::new(a[0], a[1], a[2], 0.0, 0.0, 0.0))
}

/// `ż` under the thrust and body torque `w` (the disturbances and the bias
/// constant).
pub fn derivative(model: &PaperModel, z: &SuiteState, w: &Wrench) -> Result<SuiteState, Singular> {
    let (y, u) = lumped(model, z, w);
    let d = augmented_derivative(model, &y, &u)?;
    let mut dz = SuiteState::zeros();
    dz.fixed_rows_mut::<18>(0).copy_from(&d);
    Ok(dz)
}

/// `∂ż/∂z`.
pub fn jacobian(model: &PaperModel, z: &SuiteState, w: &Wrench) -> Result<SuiteMatrix, Singular> {
    let (y, u) = lumped(model, z, w);
    let j = augmented_jacobian(model, &y, &u)?;
    let mut out = SuiteMatrix::zeros();
    out.fixed_view_mut::<18, 18>(0, 0).copy_from(&j);
    let t = EulerTrig::new(&three(z, 3));
    let k = w.thrust / model.vehicle.mass;
    for (j, dr) in rotation_partials(&t).iter().enumerate() {
        let mut c = out.fixed_view_mut::<3, 1>(6, 3 + j);
        c += dr.column(2) * k;
    }
    Ok(out)
}

/// `∂R/∂φ`, `∂R/∂θ`, `∂R/∂ψ` of `R = Rz(ψ)Ry(θ)Rx(φ)`.
pub fn rotation_partials(t: &EulerTrig) -> [Matrix3<f64>; 3] {
    let (sf, cf, st, ct, sp, cp) = (t.sphi, t.cphi, t.sth, t.cth, t.spsi, t.cpsi);
    [
        Matrix3::new(
            0.0,
            cp * st * cf + sp * sf,
            -cp * st * sf + sp * cf,
            0.0,
            sp * st * cf - cp * sf,
            -sp * st * sf - cp * cf,
            0.0,
            ct * cf,
            -ct * sf,
        ),
        Matrix3::new(
            -cp * st,
            cp * ct * sf,
            cp * ct * cf,
            -sp * st,
            sp * ct * sf,
            sp * ct * cf,
            -ct,
            -st * sf,
            -st * cf,
        ),
        Matrix3::new(
            -sp * ct,
            -sp * st * sf - cp * cf,
            -sp * st * cf + cp * sf,
            cp * ct,
            cp * st * sf - sp * cf,
            cp * st * cf + sp * sf,
            0.0,
            0.0,
            0.0,
        ),
    ]
}

/// The gyro's reading `W η̇ + b` and its Jacobian.
#[inline]
pub fn gyro(z: &SuiteState) -> (Vector3<f64>, Jacobian3) {
    let t = EulerTrig::new(&three(z, 3));
    let w = w_trig(&t);
    let d = three(z, 9);
    let mut h = Jacobian3::zeros();
    let wj = w_partials(&t);
    for k in 0..2 {
        h.fixed_view_mut::<3, 1>(0, 3 + k).copy_from(&(wj[k] * d));
    }
    h.fixed_view_mut::<3, 3>(0, 9).copy_from(&w);
    h.fixed_view_mut::<3, 3>(0, BIAS)
        .copy_from(&Matrix3::identity());
    (w * d + three(z, BIAS), h)
}

/// The accelerometer's reading `(U1/m) e₃ + Rᵀ(A + F)/m` under the thrust
/// `thrust` = U1 \[N\] and its Jacobian.
#[inline]
pub fn accelerometer(model: &PaperModel, z: &SuiteState, thrust: f64) -> (Vector3<f64>, Jacobian3) {
    let v = &model.vehicle;
    let t = EulerTrig::new(&three(z, 3));
    let r = rotation_trig(&t);
    let a = model.drag_acceleration(&three(z, 0), &three(z, 6)) + three(z, FORCE) / v.mass;
    let rt = r.transpose();
    let mut h = Jacobian3::zeros();
    for (j, dr) in rotation_partials(&t).iter().enumerate() {
        h.fixed_view_mut::<3, 1>(0, 3 + j)
            .copy_from(&(dr.transpose() * a));
    }
    let drag_col = match model.drag {
        DragModel::Position => 0,
        DragModel::Velocity => 6,
    };
    let k = Matrix3::from_diagonal(&Vector3::new(v.kx, v.ky, v.kz)) / v.mass;
    h.fixed_view_mut::<3, 3>(0, drag_col).copy_from(&(-rt * k));
    h.fixed_view_mut::<3, 3>(0, FORCE).copy_from(&(rt / v.mass));
    (rt * a + Vector3::new(0.0, 0.0, thrust / v.mass), h)
}

/// The position `L` seconds ago, `ξ − L ξ̇`, and its Jacobian.
#[inline]
pub fn position(z: &SuiteState, latency: f64) -> (Vector3<f64>, Jacobian3) {
    let mut h = Jacobian3::zeros();
    h.fixed_view_mut::<3, 3>(0, 0)
        .copy_from(&Matrix3::identity());
    h.fixed_view_mut::<3, 3>(0, 6)
        .copy_from(&(Matrix3::identity() * -latency));
    (three(z, 0) - three(z, 6) * latency, h)
}

/// The yaw `L` seconds ago, `ψ − L ψ̇`, and its Jacobian.
#[inline]
pub fn yaw(z: &SuiteState, latency: f64) -> (f64, SMatrix<f64, 1, SUITE>) {
    let mut h = SMatrix::<f64, 1, SUITE>::zeros();
    h[5] = 1.0;
    h[11] = -latency;
    (z[5] - z[11] * latency, h)
}

#[cfg(test)]
mod tests {
    //! Central differences with h = 1e-6 against every analytic Jacobian,
    //! to 1e-7 relative (truncation O(h²), rounding O(ε/h) ≈ 1e-10).

    use super::super::jacobian::tests::{assert_central_differences, at_random_states};
    use super::*;
    use flatloops::Vehicle;
    use rand::Rng;

    /// The analytic Jacobian `an` of the reading `f` at `z` against central
    /// differences.
    fn check<const M: usize>(
        f: impl Fn(&SuiteState) -> SVector<f64, M>,
        an: &SMatrix<f64, M, SUITE>,
        z: &SuiteState,
        what: &str,
    ) {
        assert_central_differences(f, an, z, (1e-6, 1e-7), what);
    }

    #[test]
    fn measurement_and_state_jacobians_match_central_differences() {
        at_random_states(21, 100, |model, z: &SuiteState, rng| {
            let w = Wrench {
                thrust: rng.random_range(0.0..30.0),
                torque: Vector3::from_fn(|_, _| rng.random_range(-3.0..3.0)),
            };
            let lat = rng.random_range(0.0..0.05);
            check(|z| gyro(z).0, &gyro(z).1, z, "gyro");
            check(
                |z| accelerometer(model, z, w.thrust).0,
                &accelerometer(model, z, w.thrust).1,
                z,
                "accelerometer",
            );
            check(|z| position(z, lat).0, &position(z, lat).1, z, "position");
            check(
                |z| SVector::<f64, 1>::new(yaw(z, lat).0),
                &yaw(z, lat).1,
                z,
                "yaw",
            );
            let j = jacobian(model, z, &w).unwrap();
            assert_central_differences(
                |z| derivative(model, z, &w).unwrap(),
                &j,
                z,
                (1e-6, 1e-6),
                "state",
            );
        });
    }

    #[test]
    fn level_hover_reads_gravity_and_the_bias() {
        let model = PaperModel::new(Vehicle::paper(), DragModel::Velocity);
        let mut z = SuiteState::zeros();
        z[BIAS] = 0.01;
        z[BIAS + 2] = -0.02;
        // At hover (thrust m g) the specific force is g up, and the
        // thrust holds the body.
        let hover = Wrench {
            thrust: 400.0,
            torque: Vector3::zeros(),
        };
        let (a, _) = accelerometer(&model, &z, hover.thrust);
        assert_eq!(a, Vector3::new(0.0, 0.0, 10.0));
        assert!(derivative(&model, &z, &hover).unwrap().amax() < 1e-15);
        let (g, _) = gyro(&z);
        assert_eq!(g, Vector3::new(0.01, 0.0, -0.02));
        // A 20 N force along x at yaw π/2 is along −y in the body.
        z[5] = core::f64::consts::FRAC_PI_2;
        z[FORCE] = 20.0;
        let (a, _) = accelerometer(&model, &z, hover.thrust);
        assert!((a - Vector3::new(0.0, -0.5, 10.0)).amax() < 1e-15, "{a}");
    }
}
