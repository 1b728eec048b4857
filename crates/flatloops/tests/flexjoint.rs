//! The flexible-joint arm (Spong's reduced model) as a four-block instance of
//! the chain, with one link and with two.
//!
//! What goes here: the block form against the model written out here from
//! its equations; the successive-loops controller on it: flights follow the
//! closed form of the error cascade, the virtual controls' jets equal finite
//! differences along the flight, the inversion overrides are the ones the
//! chain calls and agree with the generic solve, tracking converges.
//!
//! Physics: with an exact model and the control evaluated at every RK4
//! stage, the errors eᵢ = xᵢ − xᵢ* obey
//! `ė₃ = −K₃e₃`, `ė₂ = −K₂e₂ + e₃`, `ė₁ = −K₁e₁ + D⁻¹K e₂`, `ė₀ = −K₀e₀ + e₁`.
//! For one link D⁻¹K is a constant and the whole cascade has a closed form
//! (sums of exponentials, [`cascade`]); for two links D⁻¹K depends on q₁,
//! so e₂, e₃ are checked against their closed form and e₀, e₁ against the
//! variation-of-constants solution driven by the closed-form e₂ along the
//! flown q₁(t).

mod common;

use common::{
    bits, five_point, max_abs, overrides_match_generic, rk4_flow, rk4_step, sci, wave_derivatives,
    Guarded, Wave,
};
use flatloops::arm::TwoLinkArm;
use flatloops::chain::{block_rate, vector_jet, Blocks, ChainOutput, SuccessiveLoops, Taylor};
use flatloops::flexjoint::{FlexibleJoint, FlexibleLink, FlexibleTwoLink, RigidLinks, SingleLink};
use nalgebra::{Matrix2, SVector, Vector1, Vector2};
use proptest::prelude::*;

/// Block states `[q₁, q̇₁, q₂, q̇₂]`.
type X<const N: usize> = [SVector<f64, N>; 4];

// ---------------------------------------------------------------- helpers

/// A sum of exponentials Σ c·e^{−λt}, as (λ, c) pairs.
type Exps = Vec<(f64, f64)>;

fn eval(e: &Exps, t: f64) -> f64 {
    e.iter().map(|&(l, c)| c * (-l * t).exp()).sum()
}

/// The closed form of `ė = −k e + g·next(t)` with `next` a sum of
/// exponentials of rates other than k:
/// `e(t) = e^{−kt}e(0) + g Σ c (e^{−λt} − e^{−kt})/(k − λ)`.
fn cascade(k: f64, e0: f64, g: f64, next: &Exps) -> Exps {
    let mut out = vec![(k, e0)];
    for &(l, c) in next {
        assert!((k - l).abs() > 0.1, "the gains must be distinct");
        let a = g * c / (k - l);
        out.push((l, a));
        out[0].1 -= a;
    }
    out
}

/// One instance under test: the chain's system, the plant written out from
/// Spong's equations, the gains and the reference.
struct Case<Sys, const N: usize> {
    sys: Sys,
    plant: fn(&Sys, &X<N>, &SVector<f64, N>) -> X<N>,
    ctl: SuccessiveLoops<N, 4>,
    reference: [Wave; N],
}

impl<Sys: Blocks<N, 4>, const N: usize> Case<Sys, N> {
    /// q₁* and its four derivatives.
    fn reference_derivatives(&self, t: f64) -> [SVector<f64, N>; 5] {
        wave_derivatives(&self.reference, t)
    }
    fn control_of(&self, sys: &impl Blocks<N, 4>, t: f64, x: &X<N>) -> ChainOutput<N, 4> {
        let r = vector_jet::<N, 5>(&self.reference_derivatives(t));
        self.ctl.control(sys, x, &r).expect("control")
    }
    fn control(&self, t: f64, x: &X<N>) -> ChainOutput<N, 4> {
        self.control_of(&self.sys, t, x)
    }
    /// The closed loop, control evaluated at (t, x).
    fn rate(&self, t: f64, x: &X<N>) -> X<N> {
        (self.plant)(&self.sys, x, &self.control(t, x).u)
    }
    /// The closed-loop state after `span`, in `steps` RK4 steps.
    fn flow(&self, t: f64, x: &X<N>, span: f64, steps: usize) -> X<N> {
        rk4_flow(|t, x: &X<N>| self.rate(t, x), t, x, span, steps)
    }
    /// The state with the given block errors at t: block by block, xᵢ =
    /// xᵢ* + eᵢ (xᵢ* depends on x₀ … xᵢ₋₁ only).
    fn state_with_errors(&self, t: f64, e: &X<N>) -> X<N> {
        let mut x = [SVector::zeros(); 4];
        for i in 0..4 {
            x[i] = self.control(t, &x).setpoint(i) + e[i];
        }
        x
    }
}

/// Spong's single link written out: `D q̈₁ = −m g l_c cos q₁ − k(q₁ − q₂)`,
/// `J q̈₂ = u + k(q₁ − q₂)`.
fn plant_one(p: &FlexibleLink, x: &X<1>, u: &Vector1<f64>) -> X<1> {
    let l = &p.links;
    let (k, j) = (p.stiffness[0], p.motor_inertia[0]);
    let (q1, q1d, q2, q2d) = (x[0][0], x[1][0], x[2][0], x[3][0]);
    let d = l.inertia + l.mass * l.com * l.com;
    let q1dd = (-l.mass * l.gravity * l.com * q1.cos() - k * (q1 - q2)) / d;
    let q2dd = (u[0] + k * (q1 - q2)) / j;
    [q1d, q1dd, q2d, q2dd].map(Vector1::new)
}

/// Two links: the rigid arm's `M q̈₁ + C q̇₁ + G = τ` (crate::arm) with the
/// spring torque τ = K(q₂ − q₁), and `J q̈₂ = u + K(q₁ − q₂)`.
fn plant_two(p: &FlexibleTwoLink, x: &X<2>, u: &Vector2<f64>) -> X<2> {
    let (q1, q1d, q2, q2d) = (x[0], x[1], x[2], x[3]);
    let spring = (q2 - q1).component_mul(&p.stiffness);
    let q1dd = p.links.acceleration(&q1, &q1d, &spring).unwrap();
    let q2dd = (u - spring).component_div(&p.motor_inertia);
    [q1d, q1dd, q2d, q2dd]
}

/// Off-default parameters, so no term hides behind a round number.
fn one_link() -> Case<FlexibleLink, 1> {
    Case {
        sys: FlexibleJoint {
            links: SingleLink {
                mass: 1.3,
                com: 0.42,
                inertia: 0.07,
                gravity: 9.81,
            },
            stiffness: Vector1::new(85.0),
            motor_inertia: Vector1::new(0.13),
        },
        plant: plant_one,
        ctl: SuccessiveLoops::new([2.0, 3.0, 4.5, 6.0].map(Vector1::new)).unwrap(),
        reference: [Wave::new(0.3, 0.0, [(0.5, 1.3, 0.2), (0.15, 2.1, -0.7)])],
    }
}

fn two_link() -> Case<FlexibleTwoLink, 2> {
    Case {
        sys: FlexibleJoint {
            links: TwoLinkArm {
                mass: [1.4, 0.8],
                length: [0.9, 0.7],
                com: [0.35, 0.3],
                inertia: [0.11, 0.05],
                gravity: 9.81,
            },
            stiffness: Vector2::new(120.0, 70.0),
            motor_inertia: Vector2::new(0.09, 0.05),
        },
        plant: plant_two,
        ctl: SuccessiveLoops::new([
            Vector2::new(2.0, 2.5),
            Vector2::new(3.0, 3.5),
            Vector2::new(4.5, 5.0),
            Vector2::new(6.0, 7.0),
        ])
        .unwrap(),
        reference: [
            Wave::new(0.4, 0.0, [(0.5, 1.1, 0.0), (0.1, 2.3, 0.5)]),
            Wave::new(-0.6, 0.0, [(0.4, 0.8, 1.0), (0.2, 1.9, 0.0)]),
        ],
    }
}

// ------------------------------------------------------------ the model

#[test]
fn the_blocks_are_spongs_equations() {
    fn check<Sys: Blocks<N, 4>, const N: usize>(
        case: &Case<Sys, N>,
        x: &X<N>,
        u: &SVector<f64, N>,
    ) {
        let rate = (case.plant)(&case.sys, x, u);
        for i in 0..4 {
            let next = if i < 3 { x[i + 1] } else { *u };
            let r = block_rate(&case.sys, i, &x[..=i], &next);
            assert!(
                max_abs(&(r - rate[i])) <= 1e-12 * (1.0 + max_abs(&rate[i])),
                "block {i}: {r} vs {}",
                rate[i]
            );
        }
    }
    let (c1, c2) = (one_link(), two_link());
    for s in [-1.3, 0.2, 2.9] {
        let x1 = [0.4 + s, -1.1 * s, 0.5 - s, 0.3 + s].map(Vector1::new);
        check(&c1, &x1, &Vector1::new(2.0 * s));
        let x2 = [
            Vector2::new(s, 0.7 - s),
            Vector2::new(-s, 2.0 * s),
            Vector2::new(s + 0.03, 0.66 - s),
            Vector2::new(0.5, -s),
        ];
        check(&c2, &x2, &Vector2::new(3.0 * s, -1.0));
        // The library's own state rate is the same model.
        let lib = c2
            .sys
            .state_rate(&x2, &Vector2::new(3.0 * s, -1.0))
            .unwrap();
        let test = plant_two(&c2.sys, &x2, &Vector2::new(3.0 * s, -1.0));
        for i in 0..4 {
            assert!(max_abs(&(lib[i] - test[i])) <= 1e-12 * (1.0 + max_abs(&test[i])));
        }
    }
}

#[test]
fn gravity_is_the_gradient_of_the_potential_and_power_balances() {
    let c = one_link();
    let l = c.sys.links;
    for q in [-2.0, 0.1, 1.4] {
        let h = 1e-5;
        let p = |q: f64| l.potential_energy(&Vector1::new(q));
        let grad = (p(q + h) - p(q - h)) / (2.0 * h);
        assert!((grad - l.gravity_torque(&Vector1::new(q))[0]).abs() < 1e-8);
    }
    // Ė = q̇₂ᵀu under a constant torque, Ė by a five-point difference of
    // RK4 flights of ±h, ±2h (each accurate to O(h⁵)).
    fn power<L: RigidLinks<N>, const N: usize>(
        sys: &FlexibleJoint<L, N>,
        x: &X<N>,
        u: &SVector<f64, N>,
    ) {
        let f = |_t: f64, y: &X<N>| sys.state_rate(y, u).unwrap();
        let h = 1e-4;
        let e = |s: f64| sys.energy(&rk4_step(&f, 0.0, x, s));
        let de = five_point([e(-2.0 * h), e(-h), e(0.0), e(h), e(2.0 * h)], h)[0];
        let p = x[3].dot(u);
        assert!(
            (de - p).abs() < 1e-6 * (1.0 + p.abs()),
            "Ė = {de}, q̇₂ᵀu = {p}"
        );
    }
    let x1 = [0.4, -1.1, 0.5, 0.3].map(Vector1::new);
    power(&c.sys, &x1, &Vector1::new(1.7));
    let c2 = two_link();
    let x2 = [
        Vector2::new(0.3, 0.7),
        Vector2::new(-0.5, 1.2),
        Vector2::new(0.33, 0.66),
        Vector2::new(0.5, -0.8),
    ];
    power(&c2.sys, &x2, &Vector2::new(1.7, -0.4));
}

// ------------------------------------------------ closed-form cascades

/// Continuous-time control at every RK4 stage, dt = 1 ms for 6 s.
const DT: f64 = 1e-3;
const STEPS: usize = 6000;

/// Reports and asserts a flight against its cascade: `worst` the largest
/// |e − closed form| of each block, `scale` its largest |e|; every block
/// within 1e-8.
fn assert_follows_cascade(what: &str, worst: &[f64; 4], scale: &[f64; 4]) {
    eprintln!(
        "{what}: max |e − closed form| per block {}, max |e| {}",
        sci(worst),
        sci(scale)
    );
    for i in 0..4 {
        assert!(worst[i] <= 1e-8, "block {i}: {:e}", worst[i]);
    }
}

#[test]
fn one_link_errors_follow_the_closed_form_cascade() {
    let c = one_link();
    let e0 = [0.3, -0.4, 0.02, 0.5].map(Vector1::new);
    let x0 = c.state_with_errors(0.0, &e0);
    let out0 = c.control(0.0, &x0);
    for i in 0..4 {
        assert!((out0.errors[i] - e0[i]).norm() < 1e-14);
    }
    // g₀ = g₂ = 1, g₁ = k/D constant.
    let l = c.sys.links;
    let g1 = c.sys.stiffness[0] / (l.inertia + l.mass * l.com * l.com);
    let k = (*c.ctl.gains()).map(|k| k[0]);
    let e3 = vec![(k[3], e0[3][0])];
    let e2 = cascade(k[2], e0[2][0], 1.0, &e3);
    let e1 = cascade(k[1], e0[1][0], g1, &e2);
    let e0f = cascade(k[0], e0[0][0], 1.0, &e1);
    let closed = [e0f, e1, e2, e3];

    let mut x = x0;
    let mut worst = [0.0f64; 4];
    let mut scale = [0.0f64; 4];
    for n in 1..=STEPS {
        x = rk4_step(&|t, x| c.rate(t, x), (n - 1) as f64 * DT, &x, DT);
        let t = n as f64 * DT;
        let out = c.control(t, &x);
        for i in 0..4 {
            let expect = eval(&closed[i], t);
            worst[i] = worst[i].max((out.errors[i][0] - expect).abs());
            scale[i] = scale[i].max(expect.abs());
        }
    }
    assert_follows_cascade("one link", &worst, &scale);
}

#[test]
fn two_link_errors_follow_the_cascade() {
    let c = two_link();
    let e0 = [
        Vector2::new(0.3, -0.2),
        Vector2::new(-0.4, 0.25),
        Vector2::new(0.02, -0.015),
        Vector2::new(0.5, -0.3),
    ];
    let x0 = c.state_with_errors(0.0, &e0);
    let k = *c.ctl.gains();
    // e₃, e₂ in closed form, per joint.
    let e3: [Exps; 2] = core::array::from_fn(|j| vec![(k[3][j], e0[3][j])]);
    let e2: [Exps; 2] = core::array::from_fn(|j| cascade(k[2][j], e0[2][j], 1.0, &e3[j]));
    let e2_at = |t: f64| Vector2::new(eval(&e2[0], t), eval(&e2[1], t));
    let e3_at = |t: f64| Vector2::new(eval(&e3[0], t), eval(&e3[1], t));
    // ε₁, ε₀: variation of constants along the flown q₁(t),
    // ε̇₁ = −K₁ε₁ + D(q₁)⁻¹K e₂(t), ε̇₀ = −K₀ε₀ + ε₁, integrated with the
    // flight (entries 4, 5 of the augmented state).
    let arm = c.sys.links;
    let stiff = Matrix2::from_diagonal(&c.sys.stiffness);
    let f = |t: f64, y: &[Vector2<f64>; 6]| {
        let x = [y[0], y[1], y[2], y[3]];
        let r = c.rate(t, &x);
        let g1 = arm.inertia_matrix(&x[0]).try_inverse().unwrap() * stiff;
        let eps1 = -k[1].component_mul(&y[5]) + g1 * e2_at(t);
        let eps0 = -k[0].component_mul(&y[4]) + y[5];
        [r[0], r[1], r[2], r[3], eps0, eps1]
    };
    let mut y = [x0[0], x0[1], x0[2], x0[3], e0[0], e0[1]];
    let mut worst = [0.0f64; 4];
    let mut scale = [0.0f64; 4];
    for n in 1..=STEPS {
        y = rk4_step(&f, (n - 1) as f64 * DT, &y, DT);
        let t = n as f64 * DT;
        let out = c.control(t, &[y[0], y[1], y[2], y[3]]);
        let expect = [y[4], y[5], e2_at(t), e3_at(t)];
        for i in 0..4 {
            worst[i] = worst[i].max(max_abs(&(out.errors[i] - expect[i])));
            scale[i] = scale[i].max(max_abs(&expect[i]));
        }
    }
    assert_follows_cascade("two links", &worst, &scale);
}

// ------------------------------------------------------------ the jets

/// The k-th derivative of every virtual control (k ≤ 4 − i for xᵢ*, all the
/// chain needs) against five-point differences of its value along the
/// closed-loop flight, at a few points of a flight from an initial error.
///
/// Each order has its own step: the first derivative's difference is
/// accurate to h⁴, the third's only to h² and loses ε/h³ to rounding. With
/// these steps the worst relative errors are about 5e-12, 6e-10 and 3e-5.
fn jets_match_differences<Sys: Blocks<N, 4>, const N: usize>(c: &Case<Sys, N>, what: &str) {
    let e0 = [0.2, -0.3, 0.01, 0.2].map(SVector::repeat);
    let mut x = c.state_with_errors(0.0, &e0);
    let mut t = 0.0;
    let step = [2.5e-4, 1e-3, 5e-4];
    let tol = [1e-10, 3e-9, 1e-4];
    let mut worst = [0.0f64; 3];
    for leg in [0.0, 0.35, 1.1] {
        x = c.flow(t, &x, leg, (leg / 1e-3) as usize + 1);
        t += leg;
        let out = c.control(t, &x);
        for k in 1..=3 {
            let h = step[k - 1];
            // The virtual controls at t − 2h … t + 2h along the flight.
            let samples: [ChainOutput<N, 4>; 5] = core::array::from_fn(|m| {
                let s = (m as f64 - 2.0) * h;
                let xs = if s == 0.0 { x } else { c.flow(t, &x, s, 20) };
                c.control(t + s, &xs)
            });
            for i in 1..=4 - k {
                let fd = five_point(samples.map(|o| o.setpoint(i)), h)[k - 1];
                let jet = out.setpoint_derivative(i, k);
                let err = max_abs(&(jet - fd)) / (1.0 + max_abs(&jet));
                worst[k - 1] = worst[k - 1].max(err);
                assert!(
                    err <= tol[k - 1],
                    "{what}, t = {t}: x{i}* derivative {k}: jet {jet} vs difference {fd} ({err:e})"
                );
            }
        }
    }
    eprintln!(
        "{what}: jets vs differences, worst relative error per order {}",
        sci(&worst)
    );
}

#[test]
fn one_and_two_link_jets_match_finite_differences() {
    jets_match_differences(&one_link(), "one link");
    jets_match_differences(&two_link(), "two links");
}

// ------------------------------------------------------- the overrides

fn overrides_are_called<Sys: Blocks<N, 4>, const N: usize>(c: &Case<Sys, N>) {
    for (n, s) in [-0.8, 0.15, 1.7].into_iter().enumerate() {
        let t = 0.4 * n as f64;
        let x: X<N> = core::array::from_fn(|i| {
            SVector::from_fn(|j, _| s * (1.0 + 0.3 * i as f64) - 0.2 * j as f64 + 0.1)
        });
        let real = c.control(t, &x);
        let guarded = Guarded::new(&c.sys);
        let out = c.control_of(&guarded, t, &x);
        assert_eq!(bits(&real), bits(&out), "output changed behind the wrapper");
        assert!(
            guarded.calls.get().iter().all(|&k| k >= 1),
            "{:?}",
            guarded.calls.get()
        );
        // What each block's hook returns is what the chain uses.
        for block in 0..4 {
            let delta = 0.25;
            let tampered = Guarded::tampered(&c.sys, block, delta);
            let out = c.control_of(&tampered, t, &x);
            let (want, got) = if block < 3 {
                (real.setpoint(block + 1), out.setpoint(block + 1))
            } else {
                (real.u, out.u)
            };
            assert_eq!(
                want.map(|v| (v + delta).to_bits()),
                got.map(f64::to_bits),
                "block {block}"
            );
            for i in 0..=block {
                assert_eq!(real.setpoints[i], out.setpoints[i]);
            }
        }
    }
}

#[test]
fn one_and_two_link_overrides_are_the_ones_called() {
    overrides_are_called(&one_link());
    overrides_are_called(&two_link());
}

/// The tolerance of an override against the generic solve, relative to the
/// coefficient ([`overrides_match_generic`]).
fn tolerance(u: f64, _: f64) -> f64 {
    1e-11 * (1.0 + u.abs())
}

fn jet(c: &[f64]) -> Taylor<4> {
    Taylor::new([c[0], c[1], c[2], c[3]])
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    #[test]
    fn one_link_overrides_equal_the_generic_inverse(v in prop::collection::vec(-3.0..3.0f64, 20)) {
        let sys = one_link().sys;
        let x: [Vector1<f64>; 4] = core::array::from_fn(|i| Vector1::new(v[i]));
        overrides_match_generic(&sys, &x, &Vector1::new(v[4]), |s| vec![*s], tolerance)?;
        let xj: [Vector1<Taylor<4>>; 4] = core::array::from_fn(|i| Vector1::new(jet(&v[4 * i..])));
        overrides_match_generic(&sys, &xj, &Vector1::new(jet(&v[16..])), |s| s.c.to_vec(), tolerance)?;
    }

    #[test]
    fn two_link_overrides_equal_the_generic_inverse(v in prop::collection::vec(-3.0..3.0f64, 40)) {
        let sys = two_link().sys;
        let x: [Vector2<f64>; 4] = core::array::from_fn(|i| Vector2::new(v[2 * i], v[2 * i + 1]));
        overrides_match_generic(&sys, &x, &Vector2::new(v[8], v[9]), |s| vec![*s], tolerance)?;
        let vj = |k: usize| Vector2::new(jet(&v[8 * k..]), jet(&v[8 * k + 4..]));
        let xj: [Vector2<Taylor<4>>; 4] = core::array::from_fn(vj);
        overrides_match_generic(&sys, &xj, &vj(4), |s| s.c.to_vec(), tolerance)?;
    }
}

// ------------------------------------------------------------ tracking

#[test]
fn the_references_derivatives_match_finite_differences() {
    let waves = one_link().reference.into_iter().chain(two_link().reference);
    for w in waves {
        for t in [0.0, 0.7, 3.1] {
            let d = w.derivatives(t);
            let h = 1e-2;
            let s: [[f64; 5]; 5] =
                core::array::from_fn(|m| w.derivatives(t + (m as f64 - 2.0) * h));
            // Each derivative against the difference of the one below it,
            // and the 1st–4th against differences of the value.
            let fd_value = five_point(s.map(|d| d[0]), h);
            for k in 1..5 {
                let fd_below = five_point(s.map(|d| d[k - 1]), h)[0];
                assert!(
                    (d[k] - fd_below).abs() < 1e-6,
                    "order {k}: {} vs {fd_below}",
                    d[k]
                );
                let tol = [1e-7, 1e-6, 1e-3, 1e-3][k - 1];
                assert!(
                    (d[k] - fd_value[k - 1]).abs() < tol,
                    "order {k} from the value"
                );
            }
        }
    }
}

/// From rest with relaxed springs, off the reference, the link angle
/// converges onto it.
fn tracking_converges<Sys: Blocks<N, 4>, const N: usize>(c: &Case<Sys, N>, what: &str) -> f64 {
    let x0: X<N> = [SVector::zeros(); 4];
    let t_end = 12.0;
    let x = c.flow(0.0, &x0, t_end, 6000);
    let out = c.control(t_end, &x);
    let e = max_abs(&out.errors[0]);
    let start = max_abs(&c.control(0.0, &x0).errors[0]);
    let all: Vec<f64> = out.errors.iter().map(max_abs).collect();
    eprintln!(
        "{what}: |q₁ − q₁*| from {start:.2} to {e:.1e} in {t_end} s; final |eᵢ| {}",
        sci(&all)
    );
    for i in 0..4 {
        assert!(all[i] < 1e-7, "{what}: e{i} = {}", out.errors[i]);
    }
    e
}

#[test]
fn one_and_two_link_tracking_converges() {
    tracking_converges(&one_link(), "one link");
    tracking_converges(&two_link(), "two links");
}
