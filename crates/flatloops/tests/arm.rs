//! The two-link arm (the paper's Remark 2) as a second instance of the chain.
//!
//! What goes here: the arm's model properties (Ṁ − 2C skew, C from the
//! Lagrangian, G the gradient of the potential, power balance) and the
//! successive-loops controller on it: the output u must make the plant's q̈
//! equal the designed closed loop, and a flight must follow the closed-form
//! error solution.
//!
//! Physics: `L = ½q̇ᵀM(q)q̇ − P(q)` gives `Mq̈ + Cq̇ + G = τ` with
//! `Cq̇ = Ṁq̇ − ½∇_q(q̇ᵀMq̇)` and `G = ∇P`; the total energy E then obeys
//! `Ė = q̇ᵀτ`. With g₁ = I the loops give
//! `q̈ = q̈* − K₁(q̇ − q̇*) − K₂(q̇ − x₂*)`, `x₂* = q̇* − K₁(q − q*)`.

mod common;

use common::*;
use flatloops::arm::TwoLinkArm;
use flatloops::chain::{
    block_rate, derivatives, generic_inverse, values, vector_jet, Blocks, SuccessiveLoops, Taylor,
};
use nalgebra::SVector;
use nalgebra::{Matrix2, Vector2, Vector4};
use proptest::prelude::*;

fn arm() -> TwoLinkArm {
    // Unequal links, off-centre masses, so no term hides behind symmetry.
    TwoLinkArm {
        mass: [1.4, 0.8],
        length: [0.9, 0.7],
        com: [0.35, 0.3],
        inertia: [0.11, 0.05],
        gravity: 9.81,
    }
}

fn potential(a: &TwoLinkArm, q: &Vector2<f64>) -> f64 {
    a.energy(q, &Vector2::zeros())
}

fn v2() -> impl Strategy<Value = Vector2<f64>> {
    (-3.0..3.0f64, -3.0..3.0f64).prop_map(|(a, b)| Vector2::new(a, b))
}

/// q*(t) = [0.8 sin 0.9t, −0.5 + 0.6 cos 1.7t] with exact derivatives.
fn setpoint(t: f64) -> SVector<Taylor<3>, 2> {
    let (s1, c1) = (0.9 * t).sin_cos();
    let (s2, c2) = (1.7 * t).sin_cos();
    vector_jet(&[
        Vector2::new(0.8 * s1, -0.5 + 0.6 * c2),
        Vector2::new(0.72 * c1, -1.02 * s2),
        Vector2::new(-0.648 * s1, -1.734 * c2),
    ])
}

fn loops() -> SuccessiveLoops<2, 2> {
    SuccessiveLoops::new([Vector2::new(2.0, 3.0), Vector2::new(5.0, 1.5)]).unwrap()
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(48))]

    #[test]
    fn m_dot_minus_two_c_is_skew(q in v2(), qd in v2()) {
        let a = arm();
        let m_dot = central_diff(|s| a.inertia_matrix(&(q + qd * s)), 0.0, 1e-6);
        let n = m_dot - a.coriolis_matrix(&q, &qd) * 2.0;
        assert_close(&Matrix2::zeros(), &(n + n.transpose()), 0.0, 1e-8, "Ṁ − 2C skew");
    }

    #[test]
    fn coriolis_and_gravity_from_the_lagrangian(q in v2(), qd in v2()) {
        let a = arm();
        let m_dot = central_diff(|s| a.inertia_matrix(&(q + qd * s)), 0.0, 1e-6);
        let grad = |f: &dyn Fn(&Vector2<f64>) -> f64| {
            let h = 1e-6;
            Vector2::new(
                (f(&(q + Vector2::new(h, 0.0))) - f(&(q - Vector2::new(h, 0.0)))) / (2.0 * h),
                (f(&(q + Vector2::new(0.0, h))) - f(&(q - Vector2::new(0.0, h)))) / (2.0 * h),
            )
        };
        let ke_grad = grad(&|p| qd.dot(&(a.inertia_matrix(p) * qd)));
        assert_close(&(m_dot * qd - ke_grad * 0.5), &(a.coriolis_matrix(&q, &qd) * qd), 1e-7, 1e-7, "Cq̇ from Euler–Lagrange");
        assert_close(&grad(&|p| potential(&a, p)), &a.gravity_torque(&q), 1e-7, 1e-7, "G = ∇P");
        let m = a.inertia_matrix(&q);
        prop_assert!(m.symmetric_eigenvalues().min() > 0.0);
    }

    #[test]
    fn power_balance(q in v2(), qd in v2(), tau in v2()) {
        // Ė = q̇ᵀτ along the dynamics, Ė by a central difference of RK4 steps.
        let a = arm();
        let f = |_t: f64, y: &Vector4<f64>| {
            let [q, qd] = blocks2(y);
            let qdd = a.acceleration(&q, &qd, &tau).unwrap();
            Vector4::new(qd[0], qd[1], qdd[0], qdd[1])
        };
        let y = Vector4::new(q[0], q[1], qd[0], qd[1]);
        let e = |y: &Vector4<f64>| a.energy(&Vector2::new(y[0], y[1]), &Vector2::new(y[2], y[3]));
        // Five-point difference: error ≈ h⁴/30·|E⁽⁵⁾| (the three-point one's
        // h²/6·|E⃛| reached 1.7e-6 at some sampled states, above the tolerance);
        // each RK4 step of ±h, ±2h is accurate to O(h⁵).
        let h = 1e-4;
        let at = |s: f64| e(&rk4_step(&f, 0.0, &y, s));
        let de = (8.0 * (at(h) - at(-h)) - (at(2.0 * h) - at(-2.0 * h))) / (12.0 * h);
        assert_close_f(qd.dot(&tau), de, 1e-6, 1e-6, "Ė = q̇ᵀτ");
    }

    #[test]
    fn control_makes_q_ddot_the_designed_closed_loop(t in 0.0..10.0f64, q in v2(), qd in v2()) {
        let (a, ctl) = (arm(), loops());
        let sp = setpoint(t);
        let out = ctl.control(&a, &[q, qd], &sp).unwrap();
        let (k1, k2) = (ctl.gain(0), ctl.gain(1));
        let (spx, spdx, spddx) = (values(&sp), derivatives(&sp, 1), derivatives(&sp, 2));
        let x2_star = spdx - k1.component_mul(&(q - spx));
        let designed = spddx - k1.component_mul(&(qd - spdx)) - k2.component_mul(&(qd - x2_star));
        assert_close(&x2_star, &out.setpoint(1), 1e-14, 1e-14, "x₂* = q̇* − K₁e₁");
        let qdd = a.acceleration(&q, &qd, &out.u).unwrap();
        assert_close(&designed, &qdd, 1e-9, 1e-9, "q̈ under u");
        // And u is the computed torque M·(designed) + Cq̇ + G.
        let tau = a.inertia_matrix(&q) * designed + a.coriolis_matrix(&q, &qd) * qd + a.gravity_torque(&q);
        assert_close(&tau, &out.u, 1e-9, 1e-9, "u = M q̈_d + Cq̇ + G");
        // The chain's block rate agrees with the arm's own dynamics, and the
        // inversion override with the generic solve.
        assert_close(&qdd, &block_rate(&a, 1, &[q, qd], &out.u), 1e-9, 1e-9, "f₁ + g₁u");
        let w = Vector2::new(0.3, -0.7);
        let generic = generic_inverse(&a, 1, &[q, qd], &w).unwrap();
        assert_close(&generic, &a.invert(1, &[q, qd], &w).unwrap(), 1e-9, 1e-9, "override vs generic");
    }
}

#[test]
fn flight_follows_the_closed_form_errors() {
    let (a, ctl) = (arm(), loops());
    let (k1, k2) = (*ctl.gain(0), *ctl.gain(1));
    let y0 = Vector4::new(1.0, -1.5, 0.0, 2.0);
    let out0 = ctl.control(&a, &blocks2(&y0), &setpoint(0.0)).unwrap();
    let f = |t: f64, y: &Vector4<f64>| {
        let [q, qd] = blocks2(y);
        let u = ctl.control(&a, &[q, qd], &setpoint(t)).unwrap().u;
        let qdd = a.acceleration(&q, &qd, &u).unwrap();
        Vector4::new(qd[0], qd[1], qdd[0], qdd[1])
    };
    let y = rk4(f, 0.0, y0, 2e-3, 4000, |t, y| {
        let e1 = Vector2::new(y[0], y[1]) - values(&setpoint(t));
        let expected = Vector2::from_fn(|i, _| {
            closed_form(k1[i], k2[i], out0.errors[0][i], out0.errors[1][i], t).0
        });
        assert_close(&expected, &e1, 1e-6, 1e-8, "arm e₁(t)");
    });
    let e = Vector2::new(y[0], y[1]) - values(&setpoint(8.0));
    assert!(e.norm() < 1e-4, "tracking error after 8 s: {e}");
}
