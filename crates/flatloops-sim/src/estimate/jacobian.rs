//! Analytic Jacobians of the paper's model `ẋ = F(x, u)` (eq. 19).
//!
//! With `x = [ξ, η, ξ̇, η̇]`, `d = η̇`:
//!
//! ```text
//! F = [ ξ̇ ;  η̇ ;  A(ξ, ξ̇)/m + v ;  η̈ = M⁻¹(η)(τ − c(η, d)) ],     c = C(η, d) d
//! ```
//!
//! The Coriolis torque is differentiated in its Newton–Euler form, equal to
//! the corrected eq. (11) (`rotational` checks the identity):
//!
//! ```text
//! c = Wᵀ h,   h = J g + ω × Jω,   ω = W d,   g = Ẇ(η, d) d
//! ∂h/∂ω = [ω]ₓ J − [Jω]ₓ =: D
//! ∂c/∂d  = Wᵀ (J ∂g/∂d + D W)
//! ∂c/∂ηⱼ = W_jᵀ h + Wᵀ (J ∂g/∂ηⱼ + D W_j d)          W_j = ∂W/∂ηⱼ
//! ```
//!
//! and `M⁻¹` through `∂(M⁻¹r)/∂ηⱼ = M⁻¹(∂r/∂ηⱼ − M_j η̈)`,
//! `M_j = W_jᵀ J W + Wᵀ J W_j`, so
//!
//! ```text
//! ∂η̈/∂ηⱼ = −M⁻¹(∂c/∂ηⱼ + M_j η̈),     ∂η̈/∂d = −M⁻¹ ∂c/∂d,     ∂η̈/∂τ = M⁻¹.
//! ```
//!
//! Nothing depends on ψ, and the translational rows depend only on the drag
//! model: `∂(A/m)/∂ξ = −K/m` (position drag) or `∂(A/m)/∂ξ̇ = −K/m` (velocity
//! drag). Every `M⁻¹` product is a solve through `M⁻¹ = W⁻¹J⁻¹W⁻ᵀ`.

use flatloops::quadrotor::attitude::{skew, w_dot_trig, w_trig, EulerTrig};
use flatloops::quadrotor::paper_form::{Input, PaperModel, Singular, State};
use flatloops::quadrotor::rotational::{coriolis_torque, solve_inertia};
use flatloops::DragModel;
use nalgebra::{Matrix3, SMatrix, Vector3};

/// `∂F/∂x` (12 × 12).
pub type StateJacobian = SMatrix<f64, 12, 12>;
/// `∂F/∂u` (12 × 6).
pub type InputJacobian = SMatrix<f64, 12, 6>;

/// `∂W/∂φ` and `∂W/∂θ` (`W` does not depend on ψ).
pub(crate) fn w_partials(t: &EulerTrig) -> [Matrix3<f64>; 2] {
    let (sphi, cphi, sth, cth) = (t.sphi, t.cphi, t.sth, t.cth);
    [
        Matrix3::new(
            0.0,
            0.0,
            0.0,
            0.0,
            -sphi,
            cphi * cth,
            0.0,
            -cphi,
            -sphi * cth,
        ),
        Matrix3::new(0.0, 0.0, -cth, 0.0, 0.0, -sphi * sth, 0.0, 0.0, -cphi * sth),
    ]
}

/// `g = Ẇ(η, d) d` differentiated: returns `(∂g/∂d, [∂g/∂φ, ∂g/∂θ])`, from
///
/// ```text
/// g₀ = −cθ d₂d₃
/// g₁ = −sφ d₁d₂ + cφcθ d₁d₃ − sφsθ d₂d₃
/// g₂ = −cφ d₁d₂ − sφcθ d₁d₃ − cφsθ d₂d₃
/// ```
fn g_partials(t: &EulerTrig, d: &Vector3<f64>) -> (Matrix3<f64>, [Vector3<f64>; 2]) {
    let (sphi, cphi, sth, cth) = (t.sphi, t.cphi, t.sth, t.cth);
    let (d1, d2, d3) = (d[0], d[1], d[2]);
    let gd = Matrix3::new(
        0.0,
        -cth * d3,
        -cth * d2,
        -sphi * d2 + cphi * cth * d3,
        -sphi * d1 - sphi * sth * d3,
        cphi * cth * d1 - sphi * sth * d2,
        -cphi * d2 - sphi * cth * d3,
        -cphi * d1 - cphi * sth * d3,
        -sphi * cth * d1 - cphi * sth * d2,
    );
    let g_phi = Vector3::new(
        0.0,
        -cphi * d1 * d2 - sphi * cth * d1 * d3 - cphi * sth * d2 * d3,
        sphi * d1 * d2 - cphi * cth * d1 * d3 + sphi * sth * d2 * d3,
    );
    let g_theta = Vector3::new(
        sth * d2 * d3,
        -cphi * sth * d1 * d3 - sphi * cth * d2 * d3,
        sphi * sth * d1 * d3 - cphi * cth * d2 * d3,
    );
    (gd, [g_phi, g_theta])
}

/// `∂F/∂x` and `∂F/∂u` of `model` at `(x, u)`, analytically. Fails where
/// cos θ = 0.
pub fn jacobians(
    model: &PaperModel,
    x: &State,
    u: &Input,
) -> Result<(StateJacobian, InputJacobian), Singular> {
    let v = &model.vehicle;
    let eta = x.fixed_rows::<3>(3).into_owned();
    let d = x.fixed_rows::<3>(9).into_owned();
    let t = EulerTrig::new(&eta);
    let singular = Singular { theta: eta[1] };
    let solve = |b: &Vector3<f64>| solve_inertia(v, &t, b).ok_or(singular);

    let j = Matrix3::from_diagonal(&Vector3::new(v.ixx, v.iyy, v.izz));
    let w = w_trig(&t);
    let wj = w_partials(&t);
    let omega = w * d;
    let jw = j * omega;
    let g = w_dot_trig(&t, &d) * d;
    let h = j * g + omega.cross(&jw);
    let dh = skew(&omega) * j - skew(&jw);
    let (gd, gj) = g_partials(&t, &d);

    let tau = u.fixed_rows::<3>(3).into_owned();
    let eta_ddot = solve(&(tau - coriolis_torque(v, &t, &d)))?;

    let mut a = StateJacobian::zeros();
    for i in 0..6 {
        a[(i, i + 6)] = 1.0;
    }
    let k = [v.kx, v.ky, v.kz];
    let drag_col = match model.drag {
        DragModel::Position => 0,
        DragModel::Velocity => 6,
    };
    for i in 0..3 {
        a[(6 + i, drag_col + i)] = -k[i] / v.mass;
    }
    // ∂η̈/∂η for φ and θ (ψ column stays zero).
    for jj in 0..2 {
        let dc = wj[jj].transpose() * h + w.transpose() * (j * gj[jj] + dh * (wj[jj] * d));
        let dm = wj[jj].transpose() * j * w + w.transpose() * j * wj[jj];
        let col = -solve(&(dc + dm * eta_ddot))?;
        a.fixed_view_mut::<3, 1>(9, 3 + jj).copy_from(&col);
    }
    // ∂η̈/∂η̇.
    let dc_dd = w.transpose() * (j * gd + dh * w);
    for c in 0..3 {
        let col = -solve(&dc_dd.column(c).into_owned())?;
        a.fixed_view_mut::<3, 1>(9, 9 + c).copy_from(&col);
    }

    let mut b = InputJacobian::zeros();
    for i in 0..3 {
        b[(6 + i, i)] = 1.0;
        let col = solve(&Vector3::ith(i, 1.0))?;
        b.fixed_view_mut::<3, 1>(9, 3 + i).copy_from(&col);
    }
    Ok((a, b))
}

#[cfg(test)]
pub(crate) mod tests {
    //! Central differences `(F(x + he) − F(x − he))/2h` have truncation error
    //! `O(h²·|F'''|)` and rounding error `O(ε|F|/h)`; with `h = 1e-5` both are
    //! below 1e-7 relative for the states drawn here, so the analytic
    //! Jacobians must agree to 1e-6 relative.

    use super::*;
    use flatloops::Vehicle;
    use nalgebra::SVector;
    use rand::{Rng, SeedableRng};

    /// A small vehicle with unequal drag and inertias (every term of the
    /// Jacobians non-zero).
    pub(crate) fn vehicle() -> Vehicle {
        Vehicle {
            mass: 1.3,
            gravity: 9.81,
            kx: 0.4,
            ky: 0.7,
            kz: 1.1,
            ixx: 0.8,
            iyy: 1.3,
            izz: 2.1,
        }
    }

    /// Calls `check` on `n` random states in \[−2, 2\] (θ in \[−1.3, 1.3\],
    /// away from ±π/2) for each drag model of [`vehicle`]'s paper form,
    /// drawn from the generator seeded with `seed`, which it is handed for
    /// further draws.
    pub(crate) fn at_random_states<const N: usize>(
        seed: u64,
        n: usize,
        mut check: impl FnMut(&PaperModel, &SVector<f64, N>, &mut rand_chacha::ChaCha8Rng),
    ) {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        for drag in [DragModel::Position, DragModel::Velocity] {
            let model = PaperModel::new(vehicle(), drag);
            for _ in 0..n {
                let mut z = SVector::<f64, N>::from_fn(|_, _| rng.random_range(-2.0..2.0));
                z[4] = rng.random_range(-1.3..1.3);
                check(&model, &z, &mut rng);
            }
        }
    }

    /// Asserts that every column `c` of the analytic Jacobian `an` of `f` at
    /// `z` is within `tol · max(|f(z)|, 1)` (largest entry) of the central
    /// difference `(f(z + h e_c) − f(z − h e_c)) / 2h`; `what` names it in
    /// the message. The estimators' Jacobian tests share it.
    pub(crate) fn assert_central_differences<const M: usize, const N: usize>(
        f: impl Fn(&SVector<f64, N>) -> SVector<f64, M>,
        an: &SMatrix<f64, M, N>,
        z: &SVector<f64, N>,
        (h, tol): (f64, f64),
        what: &str,
    ) {
        let scale = f(z).norm().max(1.0);
        for c in 0..N {
            let mut e = SVector::<f64, N>::zeros();
            e[c] = h;
            let fd = (f(&(z + e)) - f(&(z - e))) / (2.0 * h);
            let err = (fd - an.column(c)).amax();
            assert!(
                err < tol * scale,
                "{what} column {c}: error {err:e} at z = {z}\nfd = {fd}\nan = {}",
                an.column(c)
            );
        }
    }

    fn check(model: &PaperModel, x: &State, u: &Input) {
        let (a, b) = jacobians(model, x, u).unwrap();
        let f = |x: &State, u: &Input| model.derivative(x, u).unwrap();
        let h_tol = (1e-5, 1e-6);
        assert_central_differences(|x| f(x, u), &a, x, h_tol, "∂F/∂x");
        assert_central_differences(|u| f(x, u), &b, u, h_tol, "∂F/∂u");
    }

    #[test]
    fn jacobians_match_central_differences_at_random_states() {
        at_random_states(42, 200, |model, x, rng| {
            let u = Input::from_fn(|_, _| rng.random_range(-3.0..3.0));
            check(model, x, &u);
        });
    }

    #[test]
    fn jacobians_at_rest_and_symmetric_vehicle() {
        // At hover with equal inertias: η̈ = J⁻¹τ, so ∂η̈/∂τ = I/I₀ and the
        // rotational rows vanish.
        let model = PaperModel::new(Vehicle::paper(), DragModel::Position);
        let (a, b) = jacobians(&model, &State::zeros(), &Input::zeros()).unwrap();
        assert!(a.fixed_view::<3, 12>(9, 0).amax() == 0.0);
        let m_inv = b.fixed_view::<3, 3>(9, 3);
        assert!((m_inv - Matrix3::identity() / 10.6).amax() < 1e-15);
        check(
            &model,
            &State::from_fn(|i, _| 0.1 * i as f64),
            &Input::repeat(0.5),
        );
    }
}
