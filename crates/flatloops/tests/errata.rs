//! One test per (T) item of `paper/ERRATA.md`: each shows that the form
//! printed in the paper fails a check that the implemented (corrected) form
//! passes. The misprinted forms are written out here, in the tests only.
//!
//! What goes here: a regression test for every misprint the crate corrects,
//! named after the equation. The check must be one that the printed form
//! fails, so each test asserts both halves: corrected passes, printed fails.
//!
//! Physics used as the independent reference:
//!
//! * Eq. (11): for the Christoffel-symbol C of a Lagrangian `½η̇ᵀM(η)η̇`,
//!   `Ṁ − 2C` is skew-symmetric, and `Cη̇ = Wᵀ(JẆη̇ + ω × Jω)` with `ω = Wη̇`
//!   (Newton–Euler, `J ω̇ + ω × Jω = τ_B`, with `ω̇ = Ẇη̇ + Wη̈` and
//!   `τ_η = Wᵀτ_B`, premultiplied by Wᵀ). Ṁ comes from a finite difference of
//!   M(η) along η̇. The printed c12 is off by `Ixx ψ̇ cθ`, the "− −" of c32 and
//!   c33 read as plus by `2Iyy ψ̇ s²φ sθ cθ` and `2Izz θ̇ c²φ cθ sθ`; all need
//!   unequal inertias and nonzero rates to show.
//! * Eq. (12): Newton–Euler gives `η̈ = W⁻¹(J⁻¹(τ_B − ω × Jω) − Ẇη̇)`.
//! * Eqs. (28)–(29): with an exact model the corrected law gives
//!   `ė₁ = −K₁e₁ + e₂`, `ė₂ = −K₂e₂`; using a setpoint where its derivative
//!   belongs leaves a forcing term `x* − ẋ*`.
//! * Eqs. (34)–(38): along those dynamics the paper's V has
//!   `V̇ = −e₁ᵀK₁e₁ + e₁ᵀe₂ − e₂ᵀK₂e₂`, and for k₁ = k₂ = k one channel has
//!   `e₁(t) = (e₁(0) + e₂(0)t)e^{−kt}`, so `V(t)/(V(0)e^{−2kt})` grows like t².

mod common;

use common::*;
use flatloops::chain::{derivatives, values, Blocks};
use flatloops::control::PaperController;
use flatloops::lyapunov::{paper_claimed_rate, paper_v, paper_v_dot};
use flatloops::quadrotor::attitude::{body_to_euler_rate, euler_rate_to_body};
use flatloops::quadrotor::paper_form::split;
use flatloops::quadrotor::rotational::{coriolis_matrix, euler_acceleration, inertia_matrix};
use flatloops::quadrotor::{EulerTrig, Input, PaperModel, State};
use flatloops::{DragModel, Vehicle};
use nalgebra::{Matrix3, Vector3, Vector6};

// ---------------------------------------------------------------- eq. (11)

/// How to read the printed eq. (11).
#[derive(Clone, Copy)]
struct Reading {
    /// Add the missing `− Ixx ψ̇ cθ` to c12.
    fix_c12: bool,
    /// Read the "− −" of c32 as a single minus (true) or as a plus (false).
    c32_single_minus: bool,
    /// The same for c33.
    c33_single_minus: bool,
}

const AS_CORRECTED: Reading = Reading {
    fix_c12: true,
    c32_single_minus: true,
    c33_single_minus: true,
};

/// C(η, η̇) typed in from the printed eq. (11), entry by entry, with the
/// chosen reading of its misprints.
fn printed_c(v: &Vehicle, eta: &Vector3<f64>, eta_dot: &Vector3<f64>, r: Reading) -> Matrix3<f64> {
    let (ixx, iyy, izz) = (v.ixx, v.iyy, v.izz);
    let (sp, cp) = eta[0].sin_cos();
    let (st, ct) = eta[1].sin_cos();
    let (dp, dt, dpsi) = (eta_dot[0], eta_dot[1], eta_dot[2]);
    let c11 = 0.0;
    let mut c12 =
        (iyy - izz) * (dt * cp * sp + dpsi * sp * sp * ct) + (izz - iyy) * dpsi * cp * cp * ct;
    if r.fix_c12 {
        c12 -= ixx * dpsi * ct;
    }
    let c13 = (izz - iyy) * dpsi * cp * sp * ct * ct;
    let c21 = (izz - iyy) * (dt * cp * sp + dpsi * sp * sp * ct)
        + (iyy - izz) * dpsi * cp * cp * ct
        + ixx * dpsi * ct;
    let c22 = (izz - iyy) * dp * cp * sp;
    let c23 =
        -ixx * dpsi * st * ct + iyy * dpsi * sp * sp * ct * st + izz * dpsi * cp * cp * st * ct;
    let c31 = (iyy - izz) * dpsi * ct * ct * sp * cp - ixx * dt * ct;
    // "+ Ixx ψ̇ sθ cθ − − Iyy ψ̇ s²φ sθ cθ − Izz ψ̇ c²φ sθ cθ"
    let s32 = if r.c32_single_minus { -1.0 } else { 1.0 };
    let c32 = (izz - iyy) * (dt * cp * sp * st + dp * sp * sp * ct)
        + (iyy - izz) * dp * cp * cp * ct
        + ixx * dpsi * st * ct
        + s32 * iyy * dpsi * sp * sp * st * ct
        - izz * dpsi * cp * cp * st * ct;
    // "− Iyy θ̇ s²φ cθ sθ − − Izz θ̇ c²φ cθ sθ + Ixx θ̇ cθ sθ"
    let s33 = if r.c33_single_minus { -1.0 } else { 1.0 };
    let c33 = (iyy - izz) * dp * cp * sp * ct * ct - iyy * dt * sp * sp * ct * st
        + s33 * izz * dt * cp * cp * ct * st
        + ixx * dt * ct * st;
    Matrix3::new(c11, c12, c13, c21, c22, c23, c31, c32, c33)
}

/// Ṁ along η̇ by a central finite difference of the crate's M(η).
fn m_dot_fd(v: &Vehicle, eta: &Vector3<f64>, eta_dot: &Vector3<f64>) -> Matrix3<f64> {
    central_diff(
        |s| inertia_matrix(v, &EulerTrig::new(&(eta + eta_dot * s))),
        0.0,
        1e-6,
    )
}

/// Largest entry of `N + Nᵀ` for `N = Ṁ − 2C`: zero iff `Ṁ − 2C` is skew.
fn skew_defect(v: &Vehicle, eta: &Vector3<f64>, eta_dot: &Vector3<f64>, c: &Matrix3<f64>) -> f64 {
    let n = m_dot_fd(v, eta, eta_dot) - c * 2.0;
    max_abs(&(n + n.transpose()))
}

/// `Wᵀ(J Ẇη̇ + ω × Jω)`, with Ẇη̇ by a finite difference of W along η̇.
fn newton_euler_torque(v: &Vehicle, eta: &Vector3<f64>, eta_dot: &Vector3<f64>) -> Vector3<f64> {
    let j = j_matrix(v);
    let w = euler_rate_to_body(eta);
    let w_dot = central_diff(|s| euler_rate_to_body(&(eta + eta_dot * s)), 0.0, 1e-6);
    let omega = w * eta_dot;
    w.transpose() * (j * (w_dot * eta_dot) + omega.cross(&(j * omega)))
}

/// States where every misprint shows: φ, θ away from 0 and π/2, all rates nonzero.
fn test_states() -> [(Vector3<f64>, Vector3<f64>); 3] {
    [
        (Vector3::new(0.3, -0.4, 0.7), Vector3::new(0.5, -0.8, 1.1)),
        (Vector3::new(-1.1, 0.9, -2.0), Vector3::new(-1.3, 0.6, -0.7)),
        (Vector3::new(2.4, 0.2, 0.1), Vector3::new(0.2, 1.7, 2.3)),
    ]
}

#[test]
fn eq11_printed_entries_match_the_crate_once_corrected() {
    // Guards the transcription above: with the errata applied the printed
    // matrix is the crate's, entry for entry.
    for v in [unequal(), Vehicle::paper()] {
        for (eta, eta_dot) in test_states() {
            let lib = coriolis_matrix(&v, &EulerTrig::new(&eta), &eta_dot);
            let typed = printed_c(&v, &eta, &eta_dot, AS_CORRECTED);
            assert_close(&lib, &typed, 1e-12, 1e-12, "eq. (11) with errata vs crate");
        }
    }
}

#[test]
fn eq11_corrected_c_passes_both_checks() {
    for v in [unequal(), with_inertia(4.0, 0.7, 2.2)] {
        for (eta, eta_dot) in test_states() {
            let c = coriolis_matrix(&v, &EulerTrig::new(&eta), &eta_dot);
            let d = skew_defect(&v, &eta, &eta_dot, &c);
            assert!(d < 1e-7, "corrected C: Ṁ − 2C not skew, defect {d:e}");
            assert_close(
                &newton_euler_torque(&v, &eta, &eta_dot),
                &(c * eta_dot),
                1e-8,
                1e-8,
                "corrected Cη̇ vs Newton–Euler",
            );
        }
    }
}

#[test]
fn eq11_c12_as_printed_breaks_skew_symmetry_and_newton_euler() {
    let reading = Reading {
        fix_c12: false,
        ..AS_CORRECTED
    };
    // The errata's note: this typo does not hide behind (Iyy − Izz), so it
    // shows with the paper's equal inertias too.
    for v in [unequal(), Vehicle::paper()] {
        for (eta, eta_dot) in test_states() {
            let c = printed_c(&v, &eta, &eta_dot, reading);
            let expected_gap = v.ixx * eta_dot[2].abs() * eta[1].cos();
            let d = skew_defect(&v, &eta, &eta_dot, &c);
            // (Ṁ − 2C) + (Ṁ − 2C)ᵀ picks up 2·Ixx ψ̇ cθ at (1, 2) and (2, 1).
            assert_close_f(2.0 * expected_gap, d, 1e-6, 1e-7, "printed c12 skew defect");
            assert!(
                d > 0.1,
                "printed c12 should break skew symmetry, defect {d:e}"
            );
            let gap = newton_euler_torque(&v, &eta, &eta_dot) - c * eta_dot;
            assert_close_f(
                expected_gap * eta_dot[1].abs(),
                gap.norm(),
                1e-6,
                1e-7,
                "printed c12: Newton–Euler gap is Ixx ψ̇ θ̇ cθ in the φ row",
            );
            assert!(
                gap.norm() > 0.05,
                "printed c12 should disagree with Newton–Euler"
            );
        }
    }
}

#[test]
fn eq11_double_minus_read_as_plus_breaks_c32_and_c33() {
    let v = unequal();
    for (which, reading) in [
        (
            "c32",
            Reading {
                c32_single_minus: false,
                ..AS_CORRECTED
            },
        ),
        (
            "c33",
            Reading {
                c33_single_minus: false,
                ..AS_CORRECTED
            },
        ),
    ] {
        for (eta, eta_dot) in test_states() {
            let c = printed_c(&v, &eta, &eta_dot, reading);
            let d = skew_defect(&v, &eta, &eta_dot, &c);
            assert!(
                d > 0.05,
                "{which} with '− −' read as plus should break skew symmetry, defect {d:e}"
            );
            let gap = (newton_euler_torque(&v, &eta, &eta_dot) - c * eta_dot).norm();
            assert!(
                gap > 0.01,
                "{which} with '− −' read as plus should disagree with Newton–Euler, gap {gap:e}"
            );
        }
    }
}

// ---------------------------------------------------------------- eq. (12)

/// η̈ by Newton–Euler for body torque τ_B.
fn newton_euler_eta_ddot(
    v: &Vehicle,
    eta: &Vector3<f64>,
    eta_dot: &Vector3<f64>,
    tau_b: &Vector3<f64>,
) -> Vector3<f64> {
    let j = j_matrix(v);
    let w = euler_rate_to_body(eta);
    let w_dot = central_diff(|s| euler_rate_to_body(&(eta + eta_dot * s)), 0.0, 1e-6);
    let omega = w * eta_dot;
    let omega_dot = j.try_inverse().unwrap() * (tau_b - omega.cross(&(j * omega)));
    body_to_euler_rate(eta).unwrap() * (omega_dot - w_dot * eta_dot)
}

#[test]
fn eq12_corrected_form_agrees_with_newton_euler_printed_does_not() {
    let v = unequal();
    let model = PaperModel::new(v, DragModel::Position);
    let tau_b = Vector3::new(0.7, -1.2, 0.4);
    for (eta, eta_dot) in test_states() {
        let t = EulerTrig::new(&eta);
        let tau_eta = euler_rate_to_body(&eta).transpose() * tau_b;
        let reference = newton_euler_eta_ddot(&v, &eta, &eta_dot, &tau_b);

        let corrected = euler_acceleration(&v, &t, &eta_dot, &tau_eta).unwrap();
        assert_close(&reference, &corrected, 1e-7, 1e-7, "η̈ = M⁻¹(τ − Cη̇)");

        // The full model of eq. (19) uses the same law.
        let mut x = State::zeros();
        x.fixed_rows_mut::<3>(3).copy_from(&eta);
        x.fixed_rows_mut::<3>(9).copy_from(&eta_dot);
        let mut u = Input::zeros();
        u.fixed_rows_mut::<3>(3).copy_from(&tau_eta);
        let d = model.derivative(&x, &u).unwrap();
        let model_eta_ddot: Vector3<f64> = d.fixed_rows::<3>(9).into_owned();
        assert_close(&reference, &model_eta_ddot, 1e-7, 1e-7, "PaperModel η̈");

        let m = inertia_matrix(&v, &t);
        let c = coriolis_matrix(&v, &t, &eta_dot);
        let printed = -c * eta_dot + m.try_inverse().unwrap() * tau_eta;
        let gap = (printed - reference).norm();
        assert!(
            gap > 0.1,
            "printed eq. (12) should differ from Newton–Euler, gap {gap:e}"
        );
    }
}

// ------------------------------------------------------- eqs. (28)–(29)

fn controller() -> PaperController {
    let model = PaperModel::new(unequal(), DragModel::Position);
    let k1 = Vector6::new(1.0, 1.5, 2.0, 2.5, 3.0, 1.2);
    let k2 = Vector6::new(3.0, 2.0, 4.0, 3.5, 2.5, 5.0);
    PaperController::new(model, k1, k2).unwrap()
}

/// A state off the reference at time `t`: every error nonzero.
fn perturbed(t: f64) -> State {
    let mut x = reference().state(t);
    let dx = State::from_fn(|i, _| 0.1 * ((i as f64) * 1.7 + 0.3).sin());
    x += dx;
    x
}

/// Control laws under test: `u(t, x)`, plus `(e₁, e₂)` as that law defines them.
type Law<'a> = dyn Fn(f64, &State) -> (Input, Vector6<f64>, Vector6<f64>) + 'a;

/// The crate's law (eqs. 28–29 corrected).
fn corrected_law(
    ctl: &PaperController,
) -> impl Fn(f64, &State) -> (Input, Vector6<f64>, Vector6<f64>) + '_ {
    move |t, x| {
        let out = ctl.control(x, &reference().setpoint(t)).unwrap();
        (out.u, out.errors[0], out.errors[1])
    }
}

/// Eq. (28) as printed: x₂* = x₁* − K₁e₁ (setpoint where its derivative
/// belongs); eq. (29) then with the exact derivative of that x₂*.
fn printed_eq28_law(
    ctl: &PaperController,
) -> impl Fn(f64, &State) -> (Input, Vector6<f64>, Vector6<f64>) + '_ {
    move |t, x| {
        let sp = reference().setpoint(t);
        let (sp_x, sp_dx) = (values(&sp), derivatives(&sp, 1));
        let (x1, x2) = split(x);
        let (k1, k2) = (ctl.loops().gain(0), ctl.loops().gain(1));
        let m = ctl.model();
        let e1 = x1 - sp_x;
        let x2_star = sp_x - k1.component_mul(&e1);
        let x2_star_dot = sp_dx - k1.component_mul(&(x2 - sp_dx));
        let e2 = x2 - x2_star;
        let rhs = x2_star_dot - m.drift(1, &[x1, x2]) - k2.component_mul(&e2);
        (m.gain(1, &[x1, x2]).solve(&rhs).unwrap(), e1, e2)
    }
}

/// Eq. (29) as printed: u = g₂⁻¹[x₂* − f₂ − K₂e₂], with the corrected x₂*.
fn printed_eq29_law(
    ctl: &PaperController,
) -> impl Fn(f64, &State) -> (Input, Vector6<f64>, Vector6<f64>) + '_ {
    move |t, x| {
        let out = ctl.control(x, &reference().setpoint(t)).unwrap();
        let (x1, x2) = split(x);
        let m = ctl.model();
        let rhs = out.setpoint(1)
            - m.drift(1, &[x1, x2])
            - ctl.loops().gain(1).component_mul(&out.errors[1]);
        (
            m.gain(1, &[x1, x2]).solve(&rhs).unwrap(),
            out.errors[0],
            out.errors[1],
        )
    }
}

/// `(ė₁, ė₂)` of a law at (t, x), by central differences of its own e₁, e₂
/// along the closed-loop motion (two RK4 steps of ±h).
fn error_rates(
    ctl: &PaperController,
    law: &Law,
    t: f64,
    x: &State,
) -> (Vector6<f64>, Vector6<f64>) {
    let model = ctl.model();
    let f = |t: f64, x: &State| model.derivative(x, &law(t, x).0).unwrap();
    let h = 1e-4;
    let fwd = rk4_step(&f, t, x, h);
    let bwd = rk4_step(&f, t, x, -h);
    let (_, e1p, e2p) = law(t + h, &fwd);
    let (_, e1m, e2m) = law(t - h, &bwd);
    ((e1p - e1m) / (2.0 * h), (e2p - e2m) / (2.0 * h))
}

/// A law's errors and their rates ([`error_rates`]) at `perturbed(t)`.
struct ErrorDynamics {
    t: f64,
    e1: Vector6<f64>,
    e2: Vector6<f64>,
    e1_dot: Vector6<f64>,
    e2_dot: Vector6<f64>,
}

/// [`ErrorDynamics`] of `law` at the test times 0, 1.3 and 4.7 s.
fn error_dynamics(ctl: &PaperController, law: &Law) -> [ErrorDynamics; 3] {
    [0.0, 1.3, 4.7].map(|t| {
        let x = perturbed(t);
        let (_, e1, e2) = law(t, &x);
        let (e1_dot, e2_dot) = error_rates(ctl, law, t, &x);
        ErrorDynamics {
            t,
            e1,
            e2,
            e1_dot,
            e2_dot,
        }
    })
}

#[test]
fn eq28_29_corrected_law_gives_the_designed_error_dynamics() {
    let ctl = controller();
    let (k1, k2) = (*ctl.loops().gain(0), *ctl.loops().gain(1));
    for ErrorDynamics {
        e1,
        e2,
        e1_dot,
        e2_dot,
        ..
    } in error_dynamics(&ctl, &corrected_law(&ctl))
    {
        assert_close(
            &(-k1.component_mul(&e1) + e2),
            &e1_dot,
            1e-6,
            1e-7,
            "ė₁ = −K₁e₁ + e₂ (eq. 30 corrected)",
        );
        assert_close(
            &(-k2.component_mul(&e2)),
            &e2_dot,
            1e-6,
            1e-7,
            "ė₂ = −K₂e₂ (eq. 31)",
        );
    }
}

#[test]
fn eq28_printed_setpoint_instead_of_derivative_breaks_e1_dynamics() {
    let ctl = controller();
    let k1 = *ctl.loops().gain(0);
    for ErrorDynamics {
        t, e1, e2, e1_dot, ..
    } in error_dynamics(&ctl, &printed_eq28_law(&ctl))
    {
        let designed = -k1.component_mul(&e1) + e2;
        // The printed law leaves the forcing x₁* − ẋ₁* in ė₁.
        let sp = reference().setpoint(t);
        assert_close(
            &(designed + values(&sp) - derivatives(&sp, 1)),
            &e1_dot,
            1e-6,
            1e-7,
            "printed eq. (28): forced ė₁",
        );
        let gap = (e1_dot - designed).norm();
        assert!(
            gap > 0.5,
            "printed eq. (28) should not give ė₁ = −K₁e₁ + e₂, gap {gap:e}"
        );
    }
}

#[test]
fn eq29_printed_setpoint_instead_of_derivative_breaks_e2_dynamics() {
    let ctl = controller();
    let k2 = *ctl.loops().gain(1);
    for ErrorDynamics { e2, e2_dot, .. } in error_dynamics(&ctl, &printed_eq29_law(&ctl)) {
        let gap = (e2_dot + k2.component_mul(&e2)).norm();
        assert!(
            gap > 0.5,
            "printed eq. (29) should not give ė₂ = −K₂e₂, gap {gap:e}"
        );
    }
}

/// Flies `law` for `duration` from `perturbed(0)` and returns the final |e₁|,
/// checking e₁(t) against `expect` (if given) on the way.
fn fly(
    ctl: &PaperController,
    law: &Law,
    duration: f64,
    expect: Option<&dyn Fn(f64) -> Vector6<f64>>,
) -> f64 {
    let model = ctl.model();
    let f = |t: f64, x: &State| model.derivative(x, &law(t, x).0).unwrap();
    let h = 0.01;
    let steps = (duration / h).round() as usize;
    let x = rk4(f, 0.0, perturbed(0.0), h, steps, |t, x| {
        if let Some(e) = expect {
            let (_, e1, _) = law(t, x);
            assert_close(&e(t), &e1, 1e-6, 1e-7, "flown e₁ vs closed form");
        }
    });
    law(duration, &x).1.norm()
}

#[test]
fn eq28_29_closed_loop_flight_corrected_converges_printed_does_not() {
    let ctl = controller();
    let (k1, k2) = (*ctl.loops().gain(0), *ctl.loops().gain(1));
    let corrected = corrected_law(&ctl);
    let (_, e10, e20) = corrected(0.0, &perturbed(0.0));
    let closed =
        move |t: f64| Vector6::from_fn(|i, _| closed_form(k1[i], k2[i], e10[i], e20[i], t).0);
    let final_corrected = fly(&ctl, &corrected, 8.0, Some(&closed));
    assert!(
        final_corrected < 1e-3,
        "corrected law should converge, |e₁(8)| = {final_corrected:e}"
    );

    let printed: [(&str, &Law, f64); 2] = [
        ("28", &printed_eq28_law(&ctl), 0.3),
        ("29", &printed_eq29_law(&ctl), 0.1),
    ];
    for (eq, law, least) in printed {
        let last = fly(&ctl, law, 8.0, None);
        assert!(
            last > least,
            "printed eq. ({eq}) should leave a tracking error, |e₁(8)| = {last:e}"
        );
    }
}

// ------------------------------------------------------- eqs. (34)–(38)

#[test]
fn eq34_vdot_has_the_cross_term_the_paper_drops() {
    let ctl = controller();
    let (k1, k2) = (*ctl.loops().gain(0), *ctl.loops().gain(1));
    let law = corrected_law(&ctl);
    let mut largest_cross: f64 = 0.0;
    for t in [0.0, 1.3, 4.7] {
        let x = perturbed(t);
        let (_, e1, e2) = law(t, &x);
        let (e1_dot, e2_dot) = error_rates(&ctl, &law, t, &x);
        let measured = paper_v_dot(&e1, &e2, &e1_dot, &e2_dot);
        // V̇ by differencing V itself along the flight.
        let model = ctl.model();
        let f = |t: f64, x: &State| model.derivative(x, &law(t, x).0).unwrap();
        let h = 1e-4;
        let v_at = |t: f64, x: &State| {
            let (_, a, b) = law(t, x);
            paper_v(&a, &b)
        };
        let fd = (v_at(t + h, &rk4_step(&f, t, &x, h)) - v_at(t - h, &rk4_step(&f, t, &x, -h)))
            / (2.0 * h);
        assert_close_f(fd, measured, 1e-6, 1e-8, "paper_v_dot vs dV/dt");

        let quad = -e1.dot(&k1.component_mul(&e1)) - e2.dot(&k2.component_mul(&e2));
        let cross = e1.dot(&e2);
        assert_close_f(
            quad + cross,
            measured,
            1e-6,
            1e-8,
            "V̇ = −e₁ᵀK₁e₁ + e₁ᵀe₂ − e₂ᵀK₂e₂",
        );
        largest_cross = largest_cross.max(cross.abs());
        assert!(
            (measured - quad).abs() > 1e-3,
            "the paper's eq. (34) V̇ = −e₁ᵀK₁e₁ − e₂ᵀK₂e₂ should miss by e₁ᵀe₂ = {cross:e}"
        );
    }
    assert!(largest_cross > 1e-2);
}

/// `V(t) / (V(0) e^{−2k_min t})` for one channel with K₁ = K₂ = k, from the closed form.
fn excess_factor(k: f64, e10: f64, e20: f64, t: f64) -> f64 {
    let (e1, e2, _, _) = closed_form(k, k, e10, e20, t);
    let v = 0.5 * (e1 * e1 + e2 * e2);
    let v0 = 0.5 * (e10 * e10 + e20 * e20);
    let rate = paper_claimed_rate(&Vector6::repeat(k), &Vector6::repeat(k));
    v / (v0 * (-rate * t).exp())
}

#[test]
fn eq38_claimed_rate_fails_for_k1_equal_k2_equal_2() {
    let k = 2.0;
    assert_eq!(
        paper_claimed_rate(&Vector6::repeat(k), &Vector6::repeat(k)),
        4.0
    );

    // The k₁ = k₂ closed form is the limit of the k₁ ≠ k₂ one, and solves the ODE.
    for t in [0.3, 1.0, 2.5] {
        let near = closed_form(k * (1.0 + 1e-6), k, 0.4, 1.0, t).0;
        let limit = closed_form(k, k, 0.4, 1.0, t).0;
        assert_close_f(limit, near, 1e-5, 1e-9, "k₁ → k₂ limit of the closed form");
    }
    let f =
        |_t: f64, e: &nalgebra::Vector2<f64>| nalgebra::Vector2::new(-k * e[0] + e[1], -k * e[1]);
    let e6 = rk4(
        f,
        0.0,
        nalgebra::Vector2::new(0.4, 1.0),
        1e-3,
        6000,
        |_, _| {},
    );
    let (a, b, _, _) = closed_form(k, k, 0.4, 1.0, 6.0);
    assert_close(
        &nalgebra::Vector2::new(a, b),
        &e6,
        1e-8,
        1e-14,
        "closed form vs RK4 at t = 6",
    );

    // With e₁(0) = 0, e₂(0) = 1 the factor is exactly 1 + t²: above 1 at
    // once, and unbounded. It passes 35 at t = √34 ≈ 5.83 s.
    for t in [0.1, 1.0, 3.0, 5.0, 6.0] {
        assert_close_f(
            1.0 + t * t,
            excess_factor(k, 0.0, 1.0, t),
            1e-12,
            0.0,
            "factor 1 + t²",
        );
        assert!(excess_factor(k, 0.0, 1.0, t) > 1.0);
    }
    assert!(excess_factor(k, 0.0, 1.0, 34f64.sqrt() - 1e-3) < 35.0);
    assert!(excess_factor(k, 0.0, 1.0, 34f64.sqrt() + 1e-3) > 35.0);

    // Over a 6 s flight, the worst initial direction does a little worse:
    // λ_max([[1, T], [T, 1 + T²]]) at T = 6 is ≈ 37.97.
    let worst = (0..=720)
        .map(|i| {
            let a = i as f64 * core::f64::consts::PI / 720.0;
            (0..=600)
                .map(|j| excess_factor(k, a.cos(), a.sin(), j as f64 * 0.01))
                .fold(0.0, f64::max)
        })
        .fold(0.0, f64::max);
    let tt = 6.0_f64;
    let lam = 0.5 * ((tt * tt + 2.0) + ((tt * tt + 2.0).powi(2) - 4.0).sqrt());
    assert_close_f(lam, worst, 1e-3, 0.0, "worst factor over 6 s");
    assert!(worst > 35.0);

    // The same holds through the crate's V on a six-channel error.
    let (e1, e2, _, _) = closed_form(k, k, 0.0, 1.0, 3.0);
    let v = paper_v(&Vector6::repeat(e1), &Vector6::repeat(e2));
    let v0 = paper_v(&Vector6::zeros(), &Vector6::repeat(1.0));
    assert!(v > v0 * (-4.0_f64 * 3.0).exp() * 9.9);
}
