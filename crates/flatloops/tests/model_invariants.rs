//! Invariants of the quadrotor model (eqs. 2, 4, 8, 9, 11, 12, 19) at random
//! states, each checked against an independent route.
//!
//! What goes here: identities the kinematics and the rotational dynamics must
//! satisfy whatever the state and the inertias: properties of R(η), W(η),
//! M(η) and C(η, η̇), checked by finite differences or by a second
//! derivation, never by re-running the same formula.
//!
//! Physics:
//!
//! * R = Rz(ψ)Ry(θ)Rx(φ) is a rotation, and `RᵀṘ = [ω]×` with the body rate
//!   `ω = W(η)η̇`, which is what makes W the right matrix for this R.
//! * The rotational Lagrangian is `L = ½ωᵀJω = ½η̇ᵀ M η̇` with `M = WᵀJW`, so
//!   `det M = IxxIyyIzz·det(W)² = IxxIyyIzz·cos²θ`.
//! * Euler–Lagrange gives `Mη̈ + Cη̇ = τ_η` with
//!   `Cη̇ = Ṁη̇ − ½∇_η(η̇ᵀMη̇)`; for the Christoffel C, `Ṁ − 2C` is skew.
//!   Newton–Euler gives the same torque as `Wᵀ(JẆη̇ + ω × Jω)`.
//! * τ_η = Wᵀτ_B is the generalized torque: both do the same work,
//!   `τ_ηᵀη̇ = τ_Bᵀω`. With no torque the energy `½ωᵀJω` is conserved.

mod common;

use common::*;
use flatloops::quadrotor::attitude::{
    body_to_euler_rate, euler_rate_to_body, rotation, skew, w_dot_trig, w_inv_trig,
};
use flatloops::quadrotor::rotational::{
    coriolis_matrix, coriolis_torque, coriolis_torque_newton_euler, generalized_torque,
    inertia_matrix, rotational_energy, solve_inertia,
};
use flatloops::quadrotor::{EulerTrig, Input, PaperModel, State};
use flatloops::{DragModel, Vehicle};
use nalgebra::{Matrix3, Vector3};
use proptest::prelude::*;

fn angles() -> impl Strategy<Value = Vector3<f64>> {
    (-3.1..3.1f64, -1.3..1.3f64, -3.1..3.1f64).prop_map(|(a, b, c)| Vector3::new(a, b, c))
}

fn rates() -> impl Strategy<Value = Vector3<f64>> {
    (-3.0..3.0f64, -3.0..3.0f64, -3.0..3.0f64).prop_map(|(a, b, c)| Vector3::new(a, b, c))
}

fn vehicles() -> impl Strategy<Value = Vehicle> {
    (0.3..5.0f64, 0.3..5.0f64, 0.3..5.0f64).prop_map(|(a, b, c)| with_inertia(a, b, c))
}

fn m_of(v: &Vehicle, eta: &Vector3<f64>) -> Matrix3<f64> {
    inertia_matrix(v, &EulerTrig::new(eta))
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(48))]

    #[test]
    fn rotation_is_orthogonal_with_unit_determinant(eta in angles()) {
        let r = rotation(&eta);
        assert_close(&Matrix3::identity(), &(r.transpose() * r), 0.0, 1e-14, "RᵀR = I");
        assert_close_f(1.0, r.determinant(), 0.0, 1e-14, "det R");
    }

    #[test]
    fn rotation_is_rz_ry_rx(eta in angles()) {
        let rx = nalgebra::Rotation3::from_axis_angle(&Vector3::x_axis(), eta[0]);
        let ry = nalgebra::Rotation3::from_axis_angle(&Vector3::y_axis(), eta[1]);
        let rz = nalgebra::Rotation3::from_axis_angle(&Vector3::z_axis(), eta[2]);
        let expected = (rz * ry * rx).into_inner();
        assert_close(&expected, &rotation(&eta), 0.0, 1e-14, "eq. (2) R = Rz Ry Rx");
    }

    #[test]
    fn body_rate_is_w_eta_dot(eta in angles(), eta_dot in rates()) {
        // RᵀṘ = [ω]× with Ṙ by a central difference along η̇.
        let r = rotation(&eta);
        let r_dot = central_diff(|s| rotation(&(eta + eta_dot * s)), 0.0, 1e-6);
        let omega = euler_rate_to_body(&eta) * eta_dot;
        assert_close(&skew(&omega), &(r.transpose() * r_dot), 1e-7, 1e-8, "RᵀṘ = [Wη̇]×");
    }

    #[test]
    fn w_and_its_inverse(eta in angles()) {
        let w = euler_rate_to_body(&eta);
        let w_inv = body_to_euler_rate(&eta).unwrap();
        assert_close(&Matrix3::identity(), &(w * w_inv), 0.0, 1e-12, "W·W⁻¹ = I");
        assert_close(&Matrix3::identity(), &(w_inv * w), 0.0, 1e-12, "W⁻¹·W = I");
        assert_close_f(eta[1].cos(), w.determinant(), 1e-12, 1e-14, "det W = cos θ");
    }

    #[test]
    fn w_dot_matches_finite_difference(eta in angles(), eta_dot in rates()) {
        let fd = central_diff(|s| euler_rate_to_body(&(eta + eta_dot * s)), 0.0, 1e-6);
        let analytic = w_dot_trig(&EulerTrig::new(&eta), &eta_dot);
        assert_close(&fd, &analytic, 1e-7, 1e-8, "Ẇ");
    }

    #[test]
    fn inertia_matrix_is_wt_j_w(v in vehicles(), eta in angles()) {
        let w = euler_rate_to_body(&eta);
        let m = m_of(&v, &eta);
        assert_close(&(w.transpose() * j_matrix(&v) * w), &m, 1e-13, 1e-13, "M = WᵀJW");
        assert_close(&m.transpose(), &m, 0.0, 0.0, "M symmetric");
        let det = v.ixx * v.iyy * v.izz * eta[1].cos().powi(2);
        assert_close_f(det, m.determinant(), 1e-10, 1e-13, "det M = IxxIyyIzz cos²θ");
        prop_assert!(m.symmetric_eigenvalues().min() > 0.0, "M positive definite");
    }

    #[test]
    fn m_dot_minus_two_c_is_skew(v in vehicles(), eta in angles(), eta_dot in rates()) {
        let t = EulerTrig::new(&eta);
        let m_dot = central_diff(|s| m_of(&v, &(eta + eta_dot * s)), 0.0, 1e-6);
        // The same Ṁ analytically, from M = WᵀJW.
        let (w, wd, j) = (euler_rate_to_body(&eta), w_dot_trig(&t, &eta_dot), j_matrix(&v));
        assert_close(&m_dot, &(wd.transpose() * j * w + w.transpose() * j * wd), 1e-7, 1e-8, "Ṁ");
        let n = m_dot - coriolis_matrix(&v, &t, &eta_dot) * 2.0;
        assert_close(&Matrix3::zeros(), &(n + n.transpose()), 0.0, 1e-7, "Ṁ − 2C skew");
    }

    #[test]
    fn coriolis_torque_equals_newton_euler(v in vehicles(), eta in angles(), eta_dot in rates()) {
        let t = EulerTrig::new(&eta);
        let j = j_matrix(&v);
        let w = euler_rate_to_body(&eta);
        let w_dot = central_diff(|s| euler_rate_to_body(&(eta + eta_dot * s)), 0.0, 1e-6);
        let omega = w * eta_dot;
        let ne = w.transpose() * (j * (w_dot * eta_dot) + omega.cross(&(j * omega)));
        let c = coriolis_torque(&v, &t, &eta_dot);
        assert_close(&ne, &c, 1e-7, 1e-7, "Cη̇ = Wᵀ(JẆη̇ + ω×Jω)");
        assert_close(&coriolis_torque_newton_euler(&v, &t, &eta_dot), &c, 1e-12, 1e-12, "crate's Newton–Euler path");
    }

    #[test]
    fn coriolis_torque_from_the_lagrangian(v in vehicles(), eta in angles(), eta_dot in rates()) {
        // Cη̇ = Ṁη̇ − ½∇_η(η̇ᵀM(η)η̇), both by finite differences of M alone.
        let m_dot = central_diff(|s| m_of(&v, &(eta + eta_dot * s)), 0.0, 1e-6);
        let grad = gradient3(|e| eta_dot.dot(&(m_of(&v, e) * eta_dot)), &eta, 1e-6);
        let expected = m_dot * eta_dot - grad * 0.5;
        let c = coriolis_torque(&v, &EulerTrig::new(&eta), &eta_dot);
        assert_close(&expected, &c, 1e-6, 1e-6, "Cη̇ from Euler–Lagrange");
    }

    #[test]
    fn kinetic_energy_in_both_coordinates(v in vehicles(), eta in angles(), eta_dot in rates()) {
        let omega = euler_rate_to_body(&eta) * eta_dot;
        let body = 0.5 * omega.dot(&(j_matrix(&v) * omega));
        let e = rotational_energy(&v, &EulerTrig::new(&eta), &eta_dot);
        assert_close_f(body, e, 1e-12, 1e-12, "½η̇ᵀMη̇ = ½ωᵀJω");
    }

    #[test]
    fn solve_inertia_inverts_m(v in vehicles(), eta in angles(), b in rates()) {
        let t = EulerTrig::new(&eta);
        let x = solve_inertia(&v, &t, &b).unwrap();
        assert_close(&b, &(m_of(&v, &eta) * x), 1e-9, 1e-9, "M·solve(b) = b");
    }

    #[test]
    fn generalized_torque_does_the_same_work(eta in angles(), eta_dot in rates(), tau in rates()) {
        let t = EulerTrig::new(&eta);
        let omega = euler_rate_to_body(&eta) * eta_dot;
        assert_close_f(tau.dot(&omega), generalized_torque(&t, &tau).dot(&eta_dot), 1e-12, 1e-12, "τ_ηᵀη̇ = τ_Bᵀω");
    }
}

#[test]
fn w_inverse_is_none_where_cos_theta_is_zero() {
    let t = EulerTrig {
        sphi: 0.0,
        cphi: 1.0,
        sth: 1.0,
        cth: 0.0,
        spsi: 0.0,
        cpsi: 1.0,
    };
    assert!(w_inv_trig(&t).is_none());
    assert!(solve_inertia(&unequal(), &t, &Vector3::new(1.0, 0.0, 0.0)).is_none());
}

#[test]
fn free_rotation_conserves_energy_and_angular_momentum() {
    // No torque: the whole eq. (12) pipeline (M, C, the solve) must keep
    // ½ωᵀJω and the inertial angular momentum R·Jω constant.
    let v = unequal();
    let model = PaperModel::new(v, DragModel::Velocity);
    let mut x0 = State::zeros();
    x0.fixed_rows_mut::<3>(3)
        .copy_from(&Vector3::new(0.2, -0.3, 0.5));
    x0.fixed_rows_mut::<3>(9)
        .copy_from(&Vector3::new(0.9, -0.6, 0.7));
    let energy = |x: &State| {
        let eta: Vector3<f64> = x.fixed_rows::<3>(3).into_owned();
        let eta_dot: Vector3<f64> = x.fixed_rows::<3>(9).into_owned();
        rotational_energy(&v, &EulerTrig::new(&eta), &eta_dot)
    };
    let momentum = |x: &State| {
        let eta: Vector3<f64> = x.fixed_rows::<3>(3).into_owned();
        let eta_dot: Vector3<f64> = x.fixed_rows::<3>(9).into_owned();
        rotation(&eta) * (j_matrix(&v) * (euler_rate_to_body(&eta) * eta_dot))
    };
    let (e0, l0) = (energy(&x0), momentum(&x0));
    let f = |_t: f64, x: &State| model.derivative(x, &Input::zeros()).unwrap();
    let mut max_theta: f64 = 0.0;
    rk4(f, 0.0, x0, 1e-3, 2000, |_, x| {
        max_theta = max_theta.max(x[4].abs());
        assert_close_f(e0, energy(x), 1e-9, 0.0, "free rotation energy");
        assert_close(
            &l0,
            &momentum(x),
            1e-8,
            1e-10,
            "free rotation angular momentum",
        );
    });
    assert!(max_theta < 1.4, "the run stayed away from the singularity");
}

#[test]
fn translational_rows_of_eq19() {
    let v = Vehicle {
        kx: 1.1,
        ky: 2.2,
        kz: 3.3,
        ..unequal()
    };
    let x = State::from_fn(|i, _| 0.1 * (i as f64 + 1.0));
    let u = Input::new(0.5, -0.4, 0.3, 0.0, 0.0, 0.0);
    let pos = Vector3::new(x[0], x[1], x[2]);
    let vel = Vector3::new(x[6], x[7], x[8]);
    let k = Vector3::new(v.kx, v.ky, v.kz);
    for (drag, src) in [(DragModel::Position, pos), (DragModel::Velocity, vel)] {
        let d = PaperModel::new(v, drag).derivative(&x, &u).unwrap();
        let acc: Vector3<f64> = d.fixed_rows::<3>(6).into_owned();
        let expected = -k.component_mul(&src) / v.mass + u.fixed_rows::<3>(0);
        assert_close(
            &expected,
            &acc,
            1e-14,
            1e-15,
            "eqs. (15)–(16): ξ̈ = −Kξ/m + v",
        );
        let kin: Vector3<f64> = d.fixed_rows::<3>(0).into_owned();
        assert_close(&vel, &kin, 0.0, 0.0, "ξ̇ = V_E");
        let ang: Vector3<f64> = d.fixed_rows::<3>(3).into_owned();
        assert_close(&Vector3::new(x[9], x[10], x[11]), &ang, 0.0, 0.0, "η̇ = ω_E");
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(32))]

    #[test]
    fn eq13_thrust_acceleration_and_eq14_magnitude(eta in angles(), u1 in 0.0..800.0f64) {
        // Eq. (13) as printed, component by component, is (U1/m)·R(η)e₃ − g e₃,
        // and eq. (14): v1² + v2² + (v3 + g)² = U1²/m² (ERRATA: m², not m).
        let v = Vehicle::paper();
        let (m, g) = (v.mass, v.gravity);
        let (sp, cp) = eta[0].sin_cos();
        let (st, ct) = eta[1].sin_cos();
        let (ss, cs) = eta[2].sin_cos();
        let printed = Vector3::new(
            (cs * st * cp + ss * sp) * u1 / m,
            (ss * st * cp - cs * sp) * u1 / m,
            -g + ct * cp * u1 / m,
        );
        let via_r = rotation(&eta) * Vector3::z() * (u1 / m) - Vector3::z() * g;
        assert_close(&printed, &via_r, 1e-13, 1e-13, "eq. (13) = (U1/m)Re₃ − ge₃");
        let n2 = printed[0].powi(2) + printed[1].powi(2) + (printed[2] + g).powi(2);
        assert_close_f(u1 * u1 / (m * m), n2, 1e-12, 1e-12, "eq. (14) with m²");
        assert_close_f(u1, m * n2.sqrt(), 1e-12, 1e-12, "U1 = m·√(v1² + v2² + (v3+g)²)");
    }
}
