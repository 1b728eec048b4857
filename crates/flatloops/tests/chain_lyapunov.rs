//! The generic successive-loops chain and the Lyapunov functions.
//!
//! What goes here: tests of `chain` on a system that is *not* the quadrotor
//! (nontrivial f₁, g₁ and block-1 rate, so nothing hides behind g₁ = I), of
//! the Gaussian `solve`, of gain validation, and of `lyapunov` along the
//! closed-form error solution.
//!
//! Theory checked:
//!
//! * With `x₂* = g₁⁻¹[ẋ₁* − f₁ − K₁e₁]` and `u = g₂⁻¹[ẋ₂* − f₂ − K₂e₂]`, the
//!   plant `ẋ₁ = f₁ + g₁x₂`, `ẋ₂ = f₂ + g₂u` gives exactly
//!   `ė₁ = −K₁e₁ + g₁e₂` and, if ẋ₂* is the true time derivative of x₂*
//!   along the motion, `ė₂ = −K₂e₂`. The latter is checked with ẋ₂* replaced
//!   by a finite difference of x₂* along the closed-loop flight.
//! * Per channel, `ė₁ = −k₁e₁ + e₂`, `ė₂ = −k₂e₂` has the closed form of
//!   `common::closed_form`; the certificate `V_c` must satisfy
//!   `V_c(t) ≤ V_c(0)e^{−αt}` along it for any positive gains (including
//!   4k₁k₂ < 1, where the paper's V can grow).

mod common;

use common::*;
use flatloops::chain::{
    block_rate, derivatives, generic_inverse, solve, values, vector_jet, Blocks, ChainError, Gain,
    Scalar, SuccessiveLoops, Taylor,
};
use flatloops::control::PaperController;
use flatloops::lyapunov::{
    paper_claimed_rate, paper_v, paper_v_dot, paper_valid_rate, Certificate,
};
use flatloops::quadrotor::PaperModel;
use flatloops::DragModel;
use nalgebra::{Matrix2, Matrix3, Matrix4, SMatrix, SVector, Vector2, Vector3, Vector4, Vector6};
use proptest::prelude::*;

// ------------------------------------------------------------------ solve

#[test]
fn solve_known_systems() {
    // Needs a row swap: zero in the first pivot position.
    let a = Matrix3::new(0.0, 2.0, 1.0, 1.0, -1.0, 0.0, 3.0, 0.0, -2.0);
    let x = Vector3::new(1.0, -2.0, 0.5);
    assert_close(
        &x,
        &solve(a, a * x).unwrap(),
        1e-14,
        1e-14,
        "3×3 with pivoting",
    );
    // Hand-solved: 2x + y = 5, x − y = 1 → x = 2, y = 1.
    let s = solve(Matrix2::new(2.0, 1.0, 1.0, -1.0), Vector2::new(5.0, 1.0)).unwrap();
    assert_close(&Vector2::new(2.0, 1.0), &s, 1e-15, 1e-15, "2×2 by hand");
    // Diagonal and 1×1.
    let d = Matrix4::from_diagonal(&Vector4::new(2.0, -4.0, 0.5, 8.0));
    let s = solve(d, Vector4::new(2.0, 2.0, 2.0, 2.0)).unwrap();
    assert_eq!(s, Vector4::new(1.0, -0.5, 4.0, 0.25));
    assert_eq!(
        solve(SMatrix::<f64, 1, 1>::new(4.0), SVector::from([2.0])),
        Some(SVector::from([0.5]))
    );
    // A badly scaled system where partial pivoting matters: without it the
    // first pivot 1e-18 wipes out the answer.
    let a = Matrix2::new(1e-18, 1.0, 1.0, 1.0);
    let s = solve(a, Vector2::new(1.0, 2.0)).unwrap();
    assert_close(&Vector2::new(1.0, 1.0), &s, 1e-12, 1e-12, "tiny pivot");
}

#[test]
fn solve_rejects_singular_and_non_finite() {
    assert_eq!(
        solve(Matrix2::new(1.0, 2.0, 2.0, 4.0), Vector2::new(1.0, 1.0)),
        None
    );
    assert_eq!(solve(Matrix3::zeros(), Vector3::new(1.0, 1.0, 1.0)), None);
    assert_eq!(
        solve(
            Matrix2::new(f64::NAN, 0.0, 0.0, 1.0),
            Vector2::new(1.0, 1.0)
        ),
        None
    );
    assert_eq!(
        solve(
            Matrix2::new(f64::INFINITY, 0.0, 0.0, 1.0),
            Vector2::new(1.0, 1.0)
        ),
        None
    );
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    #[test]
    fn solve_matches_lu(entries in proptest::collection::vec(-3.0..3.0f64, 36), rhs in proptest::collection::vec(-3.0..3.0f64, 6)) {
        // Diagonally dominated so it is well conditioned.
        let a = SMatrix::<f64, 6, 6>::from_iterator(entries) + SMatrix::<f64, 6, 6>::identity() * 20.0;
        let b = SVector::<f64, 6>::from_iterator(rhs);
        let x = solve(a, b).unwrap();
        assert_close(&b, &(a * x), 1e-12, 1e-12, "a·solve(a, b) = b");
        assert_close(&a.lu().solve(&b).unwrap(), &x, 1e-12, 1e-12, "solve vs LU");
    }
}

// ------------------------------------------------------- a generic system

/// A two-state-per-block system with state-dependent f₁, g₁ (not diagonal,
/// not constant), f₂ and g₂; g₁ and g₂ are invertible for |a| ≤ 1.
///
/// ```text
/// x₁ = [a, b]:  f₁ = [sin a, a·b],
///               g₁ = [[2 + cos b, ½a], [0.3 sin a, 2 + b²/(1 + b²)]]
/// x₂ = [p, q]:  f₂ = [0.1p² − sin b, a·q],
///               g₂ = [[1.5 + 0.2 cos p, 0.1], [0.2a, 1 + ½cos²b]]
/// ```
struct Coupled;

impl Blocks<2, 2> for Coupled {
    fn drift<S: Scalar>(&self, i: usize, x: &[Vector2<S>]) -> Vector2<S> {
        let (a, b) = (x[0][0], x[0][1]);
        if i == 0 {
            return Vector2::new(a.sin_cos().0, a * b);
        }
        let (p, q) = (x[1][0], x[1][1]);
        Vector2::new(p * p * 0.1 - b.sin_cos().0, a * q)
    }
    fn gain<S: Scalar>(&self, i: usize, x: &[Vector2<S>]) -> Gain<S, 2> {
        let (a, b) = (x[0][0], x[0][1]);
        if i == 0 {
            return Gain::Full(Matrix2::new(
                b.sin_cos().1 + 2.0,
                a * 0.5,
                a.sin_cos().0 * 0.3,
                b * b / (b * b + 1.0) + 2.0,
            ));
        }
        let p = x[1][0];
        let cb = b.sin_cos().1;
        Gain::Full(Matrix2::new(
            p.sin_cos().1 * 0.2 + 1.5,
            S::constant(0.1),
            a * 0.2,
            cb * cb * 0.5 + 1.0,
        ))
    }
}

/// The same system evaluated on values only, its derivatives dropped: the
/// chain then misses ḟ₁ and ġ₁ in ẋ₂*, which the finite-difference check
/// below must catch.
struct Frozen;

impl Blocks<2, 2> for Frozen {
    fn drift<S: Scalar>(&self, i: usize, x: &[Vector2<S>]) -> Vector2<S> {
        let xv: Vec<Vector2<f64>> = x.iter().map(values).collect();
        Coupled.drift::<f64>(i, &xv).map(S::constant)
    }
    fn gain<S: Scalar>(&self, i: usize, x: &[Vector2<S>]) -> Gain<S, 2> {
        let xv: Vec<Vector2<f64>> = x.iter().map(values).collect();
        Gain::Full(Coupled.gain::<f64>(i, &xv).matrix().map(S::constant))
    }
}

/// x₁*(t) = [0.5 sin 0.7t, 0.3 cos 1.3t + 0.2t] with exact derivatives.
fn setpoint(t: f64) -> SVector<Taylor<3>, 2> {
    let (s1, c1) = (0.7 * t).sin_cos();
    let (s2, c2) = (1.3 * t).sin_cos();
    vector_jet(&[
        Vector2::new(0.5 * s1, 0.3 * c2 + 0.2 * t),
        Vector2::new(0.35 * c1, -0.39 * s2 + 0.2),
        Vector2::new(-0.245 * s1, -0.507 * c2),
    ])
}

fn loops() -> SuccessiveLoops<2, 2> {
    SuccessiveLoops::new([Vector2::new(1.5, 2.5), Vector2::new(3.0, 4.0)]).unwrap()
}

/// The closed-loop vector field on y = [x₁; x₂].
fn closed_loop<S: Blocks<2, 2>>(
    sys: &S,
    ctl: &SuccessiveLoops<2, 2>,
    t: f64,
    y: &Vector4<f64>,
) -> Vector4<f64> {
    let [x1, x2] = blocks2(y);
    let u = ctl.control(sys, &[x1, x2], &setpoint(t)).unwrap().u;
    let (d1, d2) = (
        block_rate(sys, 0, &[x1], &x2),
        block_rate(sys, 1, &[x1, x2], &u),
    );
    Vector4::new(d1[0], d1[1], d2[0], d2[1])
}

/// Time derivatives of (e₁, e₂, x₂*) by finite differences along the closed-loop flight of the
/// *true* plant `Coupled`, controlled through the model `sys`.
fn rates_along_flight<S: Blocks<2, 2>>(
    sys: &S,
    t: f64,
    y: &Vector4<f64>,
) -> (Vector2<f64>, Vector2<f64>, Vector2<f64>) {
    let ctl = loops();
    let f = |t: f64, y: &Vector4<f64>| {
        let [x1, x2] = blocks2(y);
        let u = ctl.control(sys, &[x1, x2], &setpoint(t)).unwrap().u;
        let (d1, d2) = (
            block_rate(&Coupled, 0, &[x1], &x2),
            block_rate(&Coupled, 1, &[x1, x2], &u),
        );
        Vector4::new(d1[0], d1[1], d2[0], d2[1])
    };
    // Five-point central differences, h = 1e-3: truncation ≈ h⁴/30·|f⁽⁵⁾|.
    let h = 1e-3;
    let out = |dt: f64| {
        let y = rk4_step(&f, t, y, dt);
        let o = ctl.control(sys, &blocks2(&y), &setpoint(t + dt)).unwrap();
        [o.errors[0], o.errors[1], o.setpoint(1)]
    };
    let (p1, m1, p2, m2) = (out(h), out(-h), out(2.0 * h), out(-2.0 * h));
    let d = |k: usize| ((p1[k] - m1[k]) * 8.0 - (p2[k] - m2[k])) / (12.0 * h);
    (d(0), d(1), d(2))
}

fn state() -> impl Strategy<Value = (f64, Vector4<f64>)> {
    (
        0.0..10.0f64,
        -1.0..1.0f64,
        -2.0..2.0f64,
        -2.0..2.0f64,
        -2.0..2.0f64,
    )
        .prop_map(|(t, a, b, p, q)| (t, Vector4::new(a, b, p, q)))
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(48))]

    #[test]
    fn generic_chain_gives_the_designed_error_dynamics((t, y) in state()) {
        let ctl = loops();
        let [x1, x2] = blocks2(&y);
        let sp = setpoint(t);
        let out = ctl.control(&Coupled, &[x1, x2], &sp).unwrap();
        let (k1, k2) = (ctl.gain(0), ctl.gain(1));
        prop_assert_eq!(out.errors[0], x1 - values(&sp));
        prop_assert_eq!(out.errors[1], x2 - out.setpoint(1));

        // Exact, from the system's own dynamics at this state.
        let dy = closed_loop(&Coupled, &ctl, t, &y);
        let e1_dot = Vector2::new(dy[0], dy[1]) - derivatives(&sp, 1);
        let designed1 = -k1.component_mul(&out.errors[0]) + Coupled.gain(0, &[x1]).apply(&out.errors[1]);
        assert_close(&designed1, &e1_dot, 1e-12, 1e-12, "ė₁ = −K₁e₁ + g₁e₂");
        let e2_dot = Vector2::new(dy[2], dy[3]) - out.setpoint_derivative(1, 1);
        assert_close(&(-k2.component_mul(&out.errors[1])), &e2_dot, 1e-12, 1e-12, "ė₂ = −K₂e₂ with the crate's ẋ₂*");

        // Along the flight, by finite differences: ẋ₂* is the true derivative.
        let (fd_e1, fd_e2, fd_x2s) = rates_along_flight(&Coupled, t, &y);
        assert_close(&fd_x2s, &out.setpoint_derivative(1, 1), 1e-6, 1e-7, "ẋ₂* vs finite difference of x₂*");
        assert_close(&designed1, &fd_e1, 1e-6, 1e-7, "ė₁ along the flight");
        assert_close(&(-k2.component_mul(&out.errors[1])), &fd_e2, 1e-6, 1e-7, "ė₂ along the flight");
    }
}

#[test]
fn dropped_derivatives_are_caught() {
    // Negative control for the test above: with ḟ₁ and ġ₁ left out (the
    // blocks evaluated on values only), the claimed ẋ₂* no longer matches
    // the finite difference, and ė₂ ≠ −K₂e₂.
    let ctl = loops();
    let (t, y) = (1.0, Vector4::new(0.6, -0.8, 1.2, 0.4));
    let [x1, x2] = blocks2(&y);
    let out = ctl.control(&Frozen, &[x1, x2], &setpoint(t)).unwrap();
    let (_, fd_e2, fd_x2s) = rates_along_flight(&Frozen, t, &y);
    let gap = (fd_x2s - out.setpoint_derivative(1, 1)).norm();
    assert!(gap > 0.1, "a wrong ẋ₂* should be visible, gap {gap:e}");
    let gap2 = (fd_e2 + ctl.gain(1).component_mul(&out.errors[1])).norm();
    assert!(gap2 > 0.1, "ė₂ should miss −K₂e₂, gap {gap2:e}");
}

#[test]
fn generic_chain_flight_matches_the_error_ode() {
    // Fly Coupled for 6 s and integrate the designed error ODE
    // ė₁ = −K₁e₁ + g₁(x₁(t))e₂, ė₂ = −K₂e₂ alongside: they must agree.
    let ctl = loops();
    let (k1, k2) = (*ctl.gain(0), *ctl.gain(1));
    let y0 = Vector4::new(0.6, -0.8, 1.2, 0.4);
    let out0 = ctl
        .control(&Coupled, &blocks2(&y0), &setpoint(0.0))
        .unwrap();
    // Joint state [x₁, x₂, ê₁, ê₂].
    let f = |t: f64, z: &SVector<f64, 8>| {
        let y = Vector4::new(z[0], z[1], z[2], z[3]);
        let dy = closed_loop(&Coupled, &ctl, t, &y);
        let (e1, e2) = (Vector2::new(z[4], z[5]), Vector2::new(z[6], z[7]));
        let de1 = -k1.component_mul(&e1) + Coupled.gain(0, &[Vector2::new(z[0], z[1])]).apply(&e2);
        let de2 = -k2.component_mul(&e2);
        SVector::<f64, 8>::from([dy[0], dy[1], dy[2], dy[3], de1[0], de1[1], de2[0], de2[1]])
    };
    let mut z0 = SVector::<f64, 8>::zeros();
    z0.fixed_rows_mut::<4>(0).copy_from(&y0);
    z0.fixed_rows_mut::<2>(4).copy_from(&out0.errors[0]);
    z0.fixed_rows_mut::<2>(6).copy_from(&out0.errors[1]);
    rk4(f, 0.0, z0, 1e-3, 6000, |t, z| {
        let out = ctl.control(&Coupled, &blocks2(z), &setpoint(t)).unwrap();
        let [e1, e2] = blocks2(&z.fixed_rows::<4>(4).into_owned());
        assert_close(&e1, &out.errors[0], 1e-7, 1e-9, "flown e₁ vs error ODE");
        assert_close(&e2, &out.errors[1], 1e-7, 1e-9, "flown e₂ vs error ODE");
    });
}

#[test]
fn bad_gains_are_rejected() {
    let good = Vector2::new(1.0, 1.0);
    for bad in [0.0, -1.0, f64::NAN, f64::INFINITY, -0.0] {
        let k = Vector2::new(1.0, bad);
        assert_eq!(
            SuccessiveLoops::new([k, good]),
            Err(ChainError::BadGain { block: 1, index: 1 })
        );
        assert_eq!(
            SuccessiveLoops::new([good, k]),
            Err(ChainError::BadGain { block: 2, index: 1 })
        );
    }
    let model = PaperModel::new(unequal(), DragModel::Position);
    let mut k = Vector6::repeat(2.0);
    k[3] = 0.0;
    assert_eq!(
        PaperController::new(model, Vector6::repeat(2.0), k).err(),
        Some(ChainError::BadGain { block: 2, index: 3 })
    );
    assert!(SuccessiveLoops::new([Vector2::new(1e-9, 1e9), good]).is_ok());
}

#[test]
fn singular_input_matrix_is_reported() {
    struct Degenerate;
    impl Blocks<2, 2> for Degenerate {
        fn drift<S: Scalar>(&self, _: usize, _: &[Vector2<S>]) -> Vector2<S> {
            Vector2::zeros()
        }
        fn gain<S: Scalar>(&self, i: usize, x: &[Vector2<S>]) -> Gain<S, 2> {
            let (o, z) = (S::one(), S::zero());
            if i == 0 {
                Gain::Full(Matrix2::new(x[0][0], z, z, o))
            } else {
                Gain::Full(Matrix2::new(o, z, z, x[1][1]))
            }
        }
    }
    let ctl = loops();
    let sp = setpoint(0.0);
    let r = ctl.control(
        &Degenerate,
        &[Vector2::new(0.0, 1.0), Vector2::new(1.0, 1.0)],
        &sp,
    );
    assert_eq!(r.err(), Some(ChainError::Singular { block: 1 }));
    let r = ctl.control(
        &Degenerate,
        &[Vector2::new(1.0, 1.0), Vector2::new(1.0, 0.0)],
        &sp,
    );
    assert_eq!(r.err(), Some(ChainError::Singular { block: 2 }));
}

#[test]
fn paper_model_inversion_override_matches_the_generic_solve() {
    // PaperModel inverts block 1 as v = w_ξ − A/m, τ = M w_η + Cη̇; it must
    // agree with the default g₁⁻¹(w − f₁) by Gaussian elimination.
    let model = PaperModel::new(unequal(), DragModel::Velocity);
    let x1 = Vector6::new(0.1, 0.2, 0.3, 0.4, -0.5, 0.6);
    let x2 = Vector6::new(0.7, -0.8, 0.9, 1.0, -1.1, 1.2);
    let w = Vector6::new(1.0, -2.0, 3.0, -0.5, 0.25, 0.75);
    let x = [x1, x2];
    let structured = model.invert(1, &x, &w).unwrap();
    let generic = generic_inverse(&model, 1, &x, &w).unwrap();
    assert_close(
        &generic,
        &structured,
        1e-12,
        1e-12,
        "PaperModel block-1 inversion",
    );
    assert_close(
        &w,
        &block_rate(&model, 1, &x, &structured),
        1e-12,
        1e-12,
        "f₁ + g₁u = w",
    );
    assert_eq!(block_rate(&model, 0, &x[..1], &x2), x2);
}

// ------------------------------------------------------------- Lyapunov

/// Gain pairs: k₁ = k₂, k₁ ≫ k₂, k₁ ≪ k₂, and two with 4k₁k₂ < 1.
const GAINS: [(f64, f64); 6] = [
    (2.0, 2.0),
    (5.0, 0.3),
    (0.3, 5.0),
    (0.2, 0.5),
    (0.1, 0.1),
    (1.0, 3.0),
];
const INITIAL: [(f64, f64); 5] = [(1.0, 0.0), (0.0, 1.0), (1.0, 1.0), (-0.3, 2.0), (1.0, -0.7)];

#[test]
fn closed_form_solves_the_error_ode() {
    for (k1, k2) in GAINS {
        for (a, b) in INITIAL {
            let f = |_t: f64, e: &Vector2<f64>| Vector2::new(-k1 * e[0] + e[1], -k2 * e[1]);
            rk4(f, 0.0, Vector2::new(a, b), 1e-3, 3000, |t, e| {
                let (e1, e2, _, _) = closed_form(k1, k2, a, b, t);
                assert_close(&Vector2::new(e1, e2), e, 1e-9, 1e-10, "closed form vs RK4");
            });
        }
    }
}

#[test]
fn certificate_decays_at_its_stated_rate() {
    for (k1, k2) in GAINS {
        for rho in [0.1, Certificate::<1>::DEFAULT_FRACTION, 0.9] {
            let (kv1, kv2) = (SVector::from([k1]), SVector::from([k2]));
            let c = Certificate::new(&kv1, &kv2, rho).unwrap();
            assert_close_f(
                2.0 * rho * k1.min(k2),
                c.rate,
                1e-12,
                0.0,
                "α = 2ρ min(k₁, k₂)",
            );
            assert!(c.weight[0] > 0.0 && c.weight[0].is_finite());
            for (a, b) in INITIAL {
                let v0 = c.value(&SVector::from([a]), &SVector::from([b]));
                for i in 0..=400 {
                    let t = i as f64 * 0.025 * (1.0 / k1.min(k2)).max(1.0);
                    let (e1, e2, d1, d2) = closed_form(k1, k2, a, b, t);
                    let (e1, e2, d1, d2) = (
                        SVector::from([e1]),
                        SVector::from([e2]),
                        SVector::from([d1]),
                        SVector::from([d2]),
                    );
                    let v = c.value(&e1, &e2);
                    let bound = v0 * (-c.rate * t).exp();
                    assert!(v <= bound * (1.0 + 1e-12) + 1e-300, "k = ({k1}, {k2}), ρ = {rho}, e(0) = ({a}, {b}), t = {t}: V_c = {v:e} > {bound:e}");
                    // And pointwise: V̇_c ≤ −α V_c.
                    let vd = c.rate_of_change(&e1, &e2, &d1, &d2);
                    assert!(
                        vd <= -c.rate * v + 1e-12 * v.abs() + 1e-300,
                        "V̇_c = {vd:e} > −αV_c = {:e}",
                        -c.rate * v
                    );
                }
            }
        }
    }
}

#[test]
fn certificate_on_several_channels_takes_the_slowest() {
    let k1 = Vector3::new(2.0, 0.2, 5.0);
    let k2 = Vector3::new(2.0, 0.5, 0.3);
    let c = Certificate::new(&k1, &k2, 0.5).unwrap();
    assert_close_f(
        2.0 * 0.5 * 0.2,
        c.rate,
        1e-12,
        0.0,
        "slowest channel sets α",
    );
    let e10 = Vector3::new(1.0, -0.5, 0.3);
    let e20 = Vector3::new(0.4, 1.0, -2.0);
    let v0 = c.value(&e10, &e20);
    for i in 0..=200 {
        let t = i as f64 * 0.1;
        let cf = |j: usize| closed_form(k1[j], k2[j], e10[j], e20[j], t);
        let e1 = Vector3::from_fn(|j, _| cf(j).0);
        let e2 = Vector3::from_fn(|j, _| cf(j).1);
        assert!(c.value(&e1, &e2) <= v0 * (-c.rate * t).exp() * (1.0 + 1e-12));
    }
}

#[test]
fn certificate_rejects_bad_input() {
    let one = SVector::from([1.0]);
    for rho in [0.0, 1.0, -0.5, 1.5, f64::NAN] {
        assert!(Certificate::new(&one, &one, rho).is_none(), "ρ = {rho}");
    }
    for bad in [0.0, -1.0, f64::NAN, f64::INFINITY] {
        assert!(Certificate::new(&SVector::from([bad]), &one, 0.5).is_none());
        assert!(Certificate::new(&one, &SVector::from([bad]), 0.5).is_none());
    }
}

#[test]
fn paper_valid_rate_needs_4_k1_k2_above_1() {
    let v = |a: f64| SVector::from([a]);
    assert_eq!(paper_valid_rate(&v(0.5), &v(0.5)), None, "4k₁k₂ = 1");
    assert_eq!(paper_valid_rate(&v(0.2), &v(0.5)), None, "4k₁k₂ = 0.4");
    assert_eq!(paper_valid_rate(&v(0.1), &v(0.1)), None);
    // One bad channel spoils the whole vector.
    assert_eq!(
        paper_valid_rate(&Vector2::new(2.0, 0.2), &Vector2::new(2.0, 0.5)),
        None
    );
    // λ_min([[2, −½], [−½, 2]]) = 1.5, so the valid rate is 3 (not the claimed 4).
    assert_close_f(
        3.0,
        paper_valid_rate(&v(2.0), &v(2.0)).unwrap(),
        1e-12,
        0.0,
        "valid rate at k = 2",
    );
    assert_eq!(paper_claimed_rate(&v(2.0), &v(2.0)), 4.0);

    // Where 4k₁k₂ < 1 the paper's V grows: e₁ = 1, e₂ = 1/(2k₂) gives
    // V̇ = −k₁ + 1/(4k₂) > 0.
    let (k1, k2) = (0.2, 0.5);
    let (e1, e2) = (v(1.0), v(1.0 / (2.0 * k2)));
    let vd = paper_v_dot(&e1, &e2, &(-e1 * k1 + e2), &(-e2 * k2));
    assert_close_f(
        -k1 + 1.0 / (4.0 * k2),
        vd,
        1e-12,
        0.0,
        "V̇ at the worst direction",
    );
    assert!(vd > 0.0);

    // Where it is Some, the paper's V does decay at that rate.
    for (k1, k2) in GAINS {
        let Some(rate) = paper_valid_rate(&v(k1), &v(k2)) else {
            assert!(4.0 * k1 * k2 <= 1.0);
            continue;
        };
        assert!(4.0 * k1 * k2 > 1.0);
        for (a, b) in INITIAL {
            let v0 = paper_v(&v(a), &v(b));
            for i in 0..=300 {
                let t = i as f64 * 0.02;
                let (e1, e2, _, _) = closed_form(k1, k2, a, b, t);
                assert!(paper_v(&v(e1), &v(e2)) <= v0 * (-rate * t).exp() * (1.0 + 1e-12));
            }
        }
    }
}

#[test]
fn paper_v_and_its_rate() {
    let e1 = Vector3::new(1.0, -2.0, 0.5);
    let e2 = Vector3::new(0.0, 3.0, -1.0);
    assert_close_f(
        0.5 * (5.25 + 10.0),
        paper_v(&e1, &e2),
        1e-15,
        0.0,
        "V = ½(|e₁|² + |e₂|²)",
    );
    let (d1, d2) = (Vector3::new(0.1, 0.2, 0.3), Vector3::new(-1.0, 0.5, 2.0));
    let fd = central_diff_f(|s| paper_v(&(e1 + d1 * s), &(e2 + d2 * s)), 0.0, 1e-6);
    assert_close_f(
        fd,
        paper_v_dot(&e1, &e2, &d1, &d2),
        1e-8,
        1e-9,
        "V̇ = e₁·ė₁ + e₂·ė₂",
    );
    assert_eq!(
        paper_claimed_rate(&Vector3::new(3.0, 1.5, 2.0), &Vector3::new(4.0, 2.5, 0.7)),
        1.4
    );
}
