//! The two quadrotor instances of the chain: the paper's fully actuated form
//! (two blocks of six) and the realizable quadrotor (translational chain →
//! thrust stage → rotational chain), flown in continuous time with an exact
//! model.
//!
//! What goes here: flights from an initial error follow the closed form of
//! the error cascade; the jets of the virtual controls equal five-point
//! differences along the closed-loop flight; the inversion overrides
//! (`PaperModel`'s and `EulerRotational`'s τ = M w + Cη̇) are the hooks the
//! chain calls and agree with the generic solve; likewise the thrust
//! stage's `input`.
//!
//! # What is checked, and why it holds
//!
//! **Paper form.** Blocks x₁ = [ξ; η], x₂ = [ξ̇; η̇], f₁ = 0, g₁ = I; the
//! controller's model is the plant. With the control evaluated at every
//! RK4 stage the errors e₁ = x₁ − x₁*, e₂ = x₂ − x₂* obey, channel by
//! channel, `ė₁ = −k₁e₁ + e₂`, `ė₂ = −k₂e₂`, whose solution is
//! [`closed_form`]. RK4 integrates the state, not the errors, so the only
//! departure is the integrator's truncation error (and round-off).
//!
//! **Realizable quadrotor.** The plant is the controller's own
//! Euler–Lagrange model: `p̈ = A/m + z`, `z = (U1/m)R(η)e₃ − g e₃`,
//! `η̈ = M⁻¹(τ_η − Cη̇)`, `τ_η = Wᵀτ_B`. The translational chain
//! (e_p = p − p_r, e_v = v − x₂*, x₂* = ṗ_r − K_p e_p) gives
//! v* = ẋ₂* − A/m − K_v e_v, so
//!
//! ```text
//! ė_p = −K_p e_p + e_v,    ė_v = −K_v e_v + δ,    δ = z − v*
//! ```
//!
//! where δ, the stage error, vanishes when the attitude is on its setpoint
//! (z = Φ(U1, η_d) = v* when no limit binds). The rotational chain
//! (e_η = η − η_d, e_ω = η̇ − (η̇_d − K_η e_η)) gets η_d, η̇_d, η̈_d as the
//! exact derivatives of η_d(t) = Ψ(v*(t), ψ_r(t)) along the plant's motion
//! (the thrust acceleration on jets of the measured η, η̇), so it is an
//! exact cascade whatever δ is: `ė_η = −K_η e_η + e_ω`, `ė_ω = −K_ω e_ω`.
//!
//! * (a) starting on the attitude setpoint (e_η = e_ω = 0 at t = 0, found
//!   by evaluating the controller: η_d depends on p, v and t only, η̇_d on η
//!   but not on η̇), the rotational errors stay zero, δ stays zero, and the
//!   translational errors follow the two-block closed form;
//! * (b) with rotational errors as well, these follow their closed form,
//!   and the translational ones follow the linear ODE above driven by the
//!   δ measured along the flight, integrated with the flight in one
//!   augmented RK4 state (variation of constants, done numerically).
//!
//! The yaw reference crosses π: the plant's ψ is continuous, the
//! controller measures it in (−π, π] from the quaternion and unwraps ψ_d
//! to within π of it, so e_ψ stays the small error of the closed form.
//!
//! **Jets.** The realizable controller's v̇*, v̈* (`FlatnessOutput::v`) and
//! η̇_d, η̈_d (`eta_d`), and the paper form's ẋ₂* (`setpoint_derivative(1,
//! 1)`), against five-point central differences of their values along the
//! closed-loop flight (the state flown to t ± h, t ± 2h by RK4).
//!
//! **Overrides.** Blocks are numbered from 0 here, as in the code. A
//! wrapper answering NaN for block 1's drift and gain and
//! forwarding `invert` to the instance gives bit-identical chain output:
//! the chain takes block 1 only through the hook. The override is not the
//! default (its bits differ from [`generic_inverse`] on generic states) and
//! equals it to round-off on random states, on values and on jets.
//! Likewise a thrust stage whose whole inversion answers NaN, forwarding
//! `forward` and `input`, leaves the translational chain's output through
//! the stage bit-identical; `input` is the inversion's real input to the
//! bit, inside and outside the limits.

mod common;

use common::{
    bits, closed_form, five_point, max_abs, overrides_match_generic, rk4_flow, rk4_step, sci,
    unequal, wave_derivatives, Guarded, Wave,
};
use core::f64::consts::{PI, TAU};
use flatloops::chain::{
    generic_inverse, vector_jet, Blocks, ChainOutput, Scalar, Stage, SuccessiveLoops, Taylor,
};
use flatloops::control::flatness::{
    quaternion_zyx, DerivativeMode, EulerRotational, FlatnessController, FlatnessOutput,
    FlatnessSettings, InversionLimits, Rejection, ThrustInversion, Translational,
};
use flatloops::control::paper::PaperOutput;
use flatloops::control::{FlatReference, FlightLimits, PaperController, RigidState};
use flatloops::quadrotor::attitude::w_trig;
use flatloops::quadrotor::paper_form::{join, split};
use flatloops::quadrotor::rotational::{euler_acceleration, generalized_torque};
use flatloops::quadrotor::{drag_acceleration, rotation, EulerTrig, PaperModel, State};
use flatloops::trajectory::Jet;
use flatloops::{DragModel, Vehicle};
use nalgebra::{SVector, Vector3, Vector6};
use proptest::prelude::*;

// ---------------------------------------------------------------- helpers

/// RK4 step of the flights.
const DT: f64 = 1e-3;

/// `max |a − b| / (1 + max |a|)`.
fn rel_err<const N: usize>(jet: &SVector<f64, N>, fd: &SVector<f64, N>) -> f64 {
    max_abs(&(jet - fd)) / (1.0 + max_abs(jet))
}

/// The closed form of one cascade per channel, `(e₁, e₂)` at t.
fn cascade<const N: usize>(
    k: &[SVector<f64, N>; 2],
    e0: &[SVector<f64, N>; 2],
    t: f64,
) -> [SVector<f64, N>; 2] {
    let c: [(f64, f64, f64, f64); N] =
        core::array::from_fn(|j| closed_form(k[0][j], k[1][j], e0[0][j], e0[1][j], t));
    [
        SVector::from_fn(|j, _| c[j].0),
        SVector::from_fn(|j, _| c[j].1),
    ]
}

/// Asserts that each block's worst |e − closed form| is within `tol`; the
/// message names the flight (`what`: the drag model, the chain) and the block.
fn assert_blocks_within(worst: &[f64; 2], tol: f64, what: &str) {
    for (i, w) in worst.iter().enumerate() {
        assert!(*w <= tol, "{what} block {i}: {w:e}");
    }
}

/// Off-default parameters, so no term hides behind a round number: three
/// different inertias and drag coefficients.
fn vehicle() -> Vehicle {
    Vehicle {
        kx: 0.9,
        ky: 1.1,
        kz: 1.4,
        ..unequal()
    }
}

// ------------------------------------------------------------ paper form

/// The paper form flown with its own model: `PaperController`, whose model
/// is the plant's `PaperModel`.
struct Paper {
    model: PaperModel,
    ctl: PaperController,
    /// x₁* = [x, y, z, φ, θ, ψ]*(t).
    reference: [Wave; 6],
}

impl Paper {
    fn new(drag: DragModel) -> Self {
        let model = PaperModel::new(vehicle(), drag);
        Self {
            model,
            // Distinct per block and per channel.
            ctl: PaperController::new(
                model,
                Vector6::new(1.2, 1.5, 1.9, 4.0, 4.5, 5.0),
                Vector6::new(2.5, 3.1, 3.7, 8.0, 9.0, 10.0),
            )
            .unwrap(),
            reference: [
                Wave::new(0.5, 0.0, [(1.0, 0.6, 0.0), (0.2, 1.7, 0.4)]),
                Wave::new(-0.3, 0.1, [(0.8, 0.5, 1.0), (0.1, 2.1, 0.0)]),
                Wave::new(2.0, 0.0, [(0.3, 0.9, -0.5), (0.1, 1.3, 0.2)]),
                Wave::new(0.05, 0.0, [(0.15, 1.1, 0.3), (0.05, 2.3, 0.0)]),
                Wave::new(-0.1, 0.0, [(0.2, 0.7, 0.0), (0.05, 1.9, 1.2)]),
                Wave::new(0.4, 0.2, [(0.3, 0.8, 0.0), (0.1, 1.5, -0.6)]),
            ],
        }
    }

    /// x₁* with two derivatives.
    fn setpoint(&self, t: f64) -> SVector<Taylor<3>, 6> {
        vector_jet(&wave_derivatives(&self.reference, t)[..3])
    }

    /// The controller's loops on another system.
    fn control_of(&self, sys: &impl Blocks<6, 2>, t: f64, x: &State) -> ChainOutput<6, 2> {
        let (x1, x2) = split(x);
        self.ctl
            .loops()
            .control(sys, &[x1, x2], &self.setpoint(t))
            .expect("control")
    }

    fn control(&self, t: f64, x: &State) -> PaperOutput {
        self.ctl.control(x, &self.setpoint(t)).expect("control")
    }

    /// The closed loop, control evaluated at (t, x).
    fn rate(&self, t: f64, x: &State) -> State {
        self.model
            .derivative(x, &self.control(t, x).u)
            .expect("regular attitude")
    }

    /// The closed-loop state after `span` (may be negative), in `steps` steps.
    fn flow(&self, t: f64, x: &State, span: f64, steps: usize) -> State {
        rk4_flow(|t, x: &State| self.rate(t, x), t, x, span, steps)
    }

    /// The state with block errors `e` at t (x₂* depends on x₁ only).
    fn state_with_errors(&self, t: f64, e: &[Vector6<f64>; 2]) -> State {
        let x1 = self.control(t, &State::zeros()).setpoint(0) + e[0];
        let x2 = self.control(t, &join(&x1, &Vector6::zeros())).setpoint(1) + e[1];
        join(&x1, &x2)
    }
}

/// Initial errors in position, attitude, velocity and Euler-angle rates.
const PAPER_E0: [[f64; 6]; 2] = [
    [0.3, -0.2, 0.25, 0.1, -0.08, 0.15],
    [-0.4, 0.3, 0.2, 0.3, -0.25, 0.2],
];

/// Both drag models, 6 s: worst |e − closed form| 1.1e-12 (block 1) and
/// 6.2e-12 (block 2), for errors of order 0.4 (tolerance 1e-8).
#[test]
fn paper_form_errors_follow_the_cascade() {
    for drag in [DragModel::Position, DragModel::Velocity] {
        let c = Paper::new(drag);
        let e0 = PAPER_E0.map(Vector6::from);
        let mut x = c.state_with_errors(0.0, &e0);
        let start = c.control(0.0, &x);
        for i in 0..2 {
            assert!(max_abs(&(start.errors[i] - e0[i])) < 1e-14);
        }
        let k = *c.ctl.loops().gains();
        let steps = 6000;
        let mut worst = [0.0f64; 2];
        for n in 1..=steps {
            x = rk4_step(&|t, x: &State| c.rate(t, x), (n - 1) as f64 * DT, &x, DT);
            let t = n as f64 * DT;
            let out = c.control(t, &x);
            let expect = cascade(&k, &e0, t);
            for i in 0..2 {
                worst[i] = worst[i].max(max_abs(&(out.errors[i] - expect[i])));
            }
        }
        eprintln!(
            "paper form, {drag:?} drag: max |e − closed form| per block {}",
            sci(&worst)
        );
        assert_blocks_within(&worst, 1e-8, &format!("{drag:?},"));
    }
}

/// ẋ₂* against five-point differences of x₂* along the flight: worst
/// relative error 8.9e-12 with h = 5e-4 (tolerance 1e-9).
#[test]
fn paper_form_jet_matches_finite_differences() {
    let c = Paper::new(DragModel::Velocity);
    let e0 = PAPER_E0.map(Vector6::from);
    let mut x = c.state_with_errors(0.0, &e0);
    let mut t = 0.0;
    let h = 5e-4;
    let mut worst = 0.0f64;
    for leg in [0.0, 0.3, 1.2] {
        x = c.flow(t, &x, leg, (leg / DT) as usize + 1);
        t += leg;
        let out = c.control(t, &x);
        let samples: [Vector6<f64>; 5] = core::array::from_fn(|m| {
            let s = (m as f64 - 2.0) * h;
            let xs = if s == 0.0 { x } else { c.flow(t, &x, s, 20) };
            c.control(t + s, &xs).setpoint(1)
        });
        let fd = five_point(samples, h)[0];
        let jet = out.setpoint_derivative(1, 1);
        let err = rel_err(&jet, &fd);
        worst = worst.max(err);
        assert!(
            err <= 1e-9,
            "t = {t}: jet {jet} vs difference {fd} ({err:e})"
        );
    }
    eprintln!("paper form: ẋ₂* vs differences, worst relative error {worst:.1e}");
}

// ------------------------------------------------- realizable quadrotor

/// Plant state `[p, v, η, η̇]` (ψ continuous, not wrapped).
type Plant = SVector<f64, 12>;
/// The plant with the translational comparison errors `[ε_p, ε_v]`.
type Augmented = SVector<f64, 18>;

fn part<const M: usize>(y: &SVector<f64, M>, i: usize) -> Vector3<f64> {
    y.fixed_rows::<3>(3 * i).into_owned()
}

/// The realizable controller flying its own model.
struct Quad {
    vehicle: Vehicle,
    drag: DragModel,
    ctl: FlatnessController,
    position: [Wave; 3],
    yaw: Wave,
}

/// One evaluation of the closed loop: the plant's rate, the controller's
/// output and the stage error δ = z − v*.
struct Step {
    rate: Plant,
    out: FlatnessOutput,
    delta: Vector3<f64>,
}

impl Quad {
    fn new(drag: DragModel) -> Self {
        let vehicle = vehicle();
        let settings = FlatnessSettings {
            k_position: [1.1, 1.4, 1.7],
            k_velocity: [2.3, 2.9, 3.4],
            k_attitude: [5.0, 6.0, 7.0],
            k_rate: [9.0, 10.5, 12.0],
            derivatives: DerivativeMode::Exact,
            // Wide enough that no limit binds.
            limits: FlightLimits {
                tilt_max: 80f64.to_radians(),
                thrust_min_ratio: 0.01,
                thrust_max_ratio: 50.0,
            },
            ..FlatnessSettings::default()
        };
        Self {
            vehicle,
            drag,
            ctl: FlatnessController::new(vehicle, drag, settings).unwrap(),
            position: [
                Wave::new(0.5, 0.0, [(1.0, 0.6, 0.0), (0.2, 1.7, 0.4)]),
                Wave::new(-0.3, 0.1, [(0.8, 0.5, 1.0), (0.1, 2.1, 0.0)]),
                Wave::new(2.0, 0.2, [(0.3, 0.9, -0.5), (0.1, 1.3, 0.2)]),
            ],
            // Crosses π near t = 0.7 s.
            yaw: Wave::new(2.95, 0.25, [(0.1, 1.3, 0.0), (0.02, 2.2, 0.5)]),
        }
    }

    fn gains(&self) -> [[Vector3<f64>; 2]; 2] {
        let s = self.ctl.settings();
        [
            [s.k_position.into(), s.k_velocity.into()],
            [s.k_attitude.into(), s.k_rate.into()],
        ]
    }

    fn reference(&self, t: f64) -> FlatReference {
        FlatReference {
            position: Jet {
                d: wave_derivatives(&self.position, t),
            },
            yaw: self.yaw.derivatives(t),
        }
    }

    /// What the controller measures: attitude from the quaternion of η,
    /// body rates ω = W(η)η̇.
    fn measured(y: &Plant) -> RigidState {
        let eta = part(y, 2);
        RigidState {
            position: part(y, 0),
            velocity: part(y, 1),
            attitude: quaternion_zyx(&eta),
            omega: w_trig(&EulerTrig::new(&eta)) * part(y, 3),
        }
    }

    fn evaluate(&self, t: f64, y: &Plant) -> FlatnessOutput {
        self.ctl.evaluate(&Self::measured(y), &self.reference(t))
    }

    /// The closed loop at (t, y); panics if a limit or the singular
    /// fallback was used.
    fn step(&self, t: f64, y: &Plant) -> Step {
        self.step_with(&self.ctl, t, y)
    }

    /// [`Quad::step`] with the controller `ctl` (e.g. one at another ξ).
    fn step_with(&self, ctl: &FlatnessController, t: f64, y: &Plant) -> Step {
        let out = ctl.evaluate(&Self::measured(y), &self.reference(t));
        assert!(
            !out.limited.any() && !out.singular,
            "t = {t}: limited {:?}, singular {}",
            out.limited,
            out.singular
        );
        let (p, v, eta, eta_dot) = (part(y, 0), part(y, 1), part(y, 2), part(y, 3));
        let (m, g) = (self.vehicle.mass, self.vehicle.gravity);
        let z = rotation(&eta) * Vector3::z() * (out.wrench.thrust / m) - Vector3::z() * g;
        let acc = drag_acceleration(&self.vehicle, self.drag, &p, &v) + z;
        let trig = EulerTrig::new(&eta);
        let tau_eta = generalized_torque(&trig, &out.wrench.torque);
        let eta_ddot = euler_acceleration(&self.vehicle, &trig, &eta_dot, &tau_eta).unwrap();
        let mut rate = Plant::zeros();
        for (i, d) in [v, acc, eta_dot, eta_ddot].iter().enumerate() {
            rate.fixed_rows_mut::<3>(3 * i).copy_from(d);
        }
        Step {
            rate,
            out,
            delta: z - out.v[0],
        }
    }

    /// The closed-loop state after `span` (may be negative), in `steps` steps.
    fn flow(&self, t: f64, y: &Plant, span: f64, steps: usize) -> Plant {
        rk4_flow(|t, y: &Plant| self.step(t, y).rate, t, y, span, steps)
    }

    /// The plant state at t with translational errors `tr` = [e_p, e_v]
    /// and rotational errors `rot` = [e_η, e_ω]: p, v from the reference;
    /// η = η_d + e_η (η_d depends on p, v, t only); then η̇ from η̇_d at that
    /// η (which does not depend on η̇).
    fn state_with_errors(&self, t: f64, tr: &[Vector3<f64>; 2], rot: &[Vector3<f64>; 2]) -> Plant {
        let [kp, _] = self.gains()[0];
        let [ka, _] = self.gains()[1];
        let d = wave_derivatives(&self.position, t);
        let mut y = Plant::zeros();
        let p = d[0] + tr[0];
        let v = d[1] - kp.component_mul(&tr[0]) + tr[1];
        y.fixed_rows_mut::<3>(0).copy_from(&p);
        y.fixed_rows_mut::<3>(3).copy_from(&v);
        let eta = self.evaluate(t, &y).eta_d[0] + rot[0];
        y.fixed_rows_mut::<3>(6).copy_from(&eta);
        let eta_dot = self.evaluate(t, &y).eta_d[1] - ka.component_mul(&rot[0]) + rot[1];
        y.fixed_rows_mut::<3>(9).copy_from(&eta_dot);
        let out = self.evaluate(t, &y);
        let got = [out.e_position, out.e_velocity, out.e_attitude, out.e_rate];
        for (want, got) in [tr[0], tr[1], rot[0], rot[1]].iter().zip(got) {
            assert!(max_abs(&(want - got)) < 1e-13, "{want} vs {got}");
        }
        y
    }
}

const TR_E0: [[f64; 3]; 2] = [[0.3, -0.25, 0.2], [-0.4, 0.3, 0.25]];
const ROT_E0: [[f64; 3]; 2] = [[0.08, -0.06, 0.1], [-0.2, 0.15, 0.25]];
const QUAD_STEPS: usize = 5000;

/// (a) On the attitude setpoint at t = 0: over 5 s the rotational errors
/// stay below 3.6e-12 (tolerance 1e-10), δ below 3.5e-12, and the
/// translational errors follow the two-block closed form to 2.5e-13
/// (tolerance 1e-8), both drag models.
#[test]
fn realizable_on_the_attitude_setpoint_follows_the_translational_cascade() {
    for drag in [DragModel::Position, DragModel::Velocity] {
        let c = Quad::new(drag);
        let e0 = TR_E0.map(Vector3::from);
        let mut y = c.state_with_errors(0.0, &e0, &[Vector3::zeros(); 2]);
        let k = c.gains()[0];
        let (mut worst_tr, mut worst_rot, mut worst_delta) = ([0.0f64; 2], 0.0f64, 0.0f64);
        let mut psi_max = f64::MIN;
        for n in 1..=QUAD_STEPS {
            y = rk4_step(
                &|t, y: &Plant| c.step(t, y).rate,
                (n - 1) as f64 * DT,
                &y,
                DT,
            );
            let t = n as f64 * DT;
            let s = c.step(t, &y);
            let expect = cascade(&k, &e0, t);
            let got = [s.out.e_position, s.out.e_velocity];
            for i in 0..2 {
                worst_tr[i] = worst_tr[i].max(max_abs(&(got[i] - expect[i])));
            }
            worst_rot = worst_rot
                .max(max_abs(&s.out.e_attitude))
                .max(max_abs(&s.out.e_rate));
            worst_delta = worst_delta.max(max_abs(&s.delta));
            psi_max = psi_max.max(y[8]);
        }
        eprintln!(
            "realizable (a), {drag:?} drag: max |e − closed form| (p, v) {}, max |e_η|, |e_ω| {worst_rot:.1e}, max |δ| {worst_delta:.1e}",
            sci(&worst_tr)
        );
        assert!(psi_max > PI + 0.5, "the yaw must cross π");
        assert!(
            worst_rot <= 1e-10,
            "{drag:?}: rotational errors {worst_rot:e}"
        );
        assert_blocks_within(&worst_tr, 1e-8, &format!("{drag:?},"));
    }
}

/// (b) With rotational errors too: over 5 s the rotational errors follow
/// their closed form to 2.2e-12 (e_η) and 1.5e-11 (e_ω), and the
/// translational errors follow ė_p = −K_p e_p + e_v, ė_v = −K_v e_v + δ
/// (δ measured, up to 0.88 m/s²) to 8.8e-14, while departing from the
/// δ-free closed form by 6.7e-2 (tolerances 1e-8; both drag models).
#[test]
fn realizable_with_attitude_errors_follows_both_cascades() {
    for drag in [DragModel::Position, DragModel::Velocity] {
        let c = Quad::new(drag);
        let tr0 = TR_E0.map(Vector3::from);
        let rot0 = ROT_E0.map(Vector3::from);
        let y0 = c.state_with_errors(0.0, &tr0, &rot0);
        let [kt, kr] = c.gains();
        // The flight with ε̇_p = −K_p ε_p + ε_v, ε̇_v = −K_v ε_v + δ alongside.
        let f = |t: f64, a: &Augmented| {
            let y: Plant = a.fixed_rows::<12>(0).into_owned();
            let (ep, ev) = (part(a, 4), part(a, 5));
            let s = c.step(t, &y);
            let mut d = Augmented::zeros();
            d.fixed_rows_mut::<12>(0).copy_from(&s.rate);
            d.fixed_rows_mut::<3>(12)
                .copy_from(&(-kt[0].component_mul(&ep) + ev));
            d.fixed_rows_mut::<3>(15)
                .copy_from(&(-kt[1].component_mul(&ev) + s.delta));
            d
        };
        let mut a = Augmented::zeros();
        a.fixed_rows_mut::<12>(0).copy_from(&y0);
        a.fixed_rows_mut::<3>(12).copy_from(&tr0[0]);
        a.fixed_rows_mut::<3>(15).copy_from(&tr0[1]);
        let (mut worst_tr, mut worst_rot) = ([0.0f64; 2], [0.0f64; 2]);
        let (mut worst_delta, mut departure) = (0.0f64, 0.0f64);
        for n in 1..=QUAD_STEPS {
            a = rk4_step(&f, (n - 1) as f64 * DT, &a, DT);
            let t = n as f64 * DT;
            let s = c.step(t, &a.fixed_rows::<12>(0).into_owned());
            let rot = cascade(&kr, &rot0, t);
            let got_rot = [s.out.e_attitude, s.out.e_rate];
            let got_tr = [s.out.e_position, s.out.e_velocity];
            let expect_tr = [part(&a, 4), part(&a, 5)];
            for i in 0..2 {
                worst_rot[i] = worst_rot[i].max(max_abs(&(got_rot[i] - rot[i])));
                worst_tr[i] = worst_tr[i].max(max_abs(&(got_tr[i] - expect_tr[i])));
            }
            worst_delta = worst_delta.max(max_abs(&s.delta));
            let free = cascade(&kt, &tr0, t);
            departure = departure.max(max_abs(&(got_tr[1] - free[1])));
        }
        eprintln!(
            "realizable (b), {drag:?} drag: max |e − closed form| (η, ω) {}, (p, v) vs δ-driven {}, max |δ| {worst_delta:.1e}, departure from the δ-free form {departure:.1e}",
            sci(&worst_rot),
            sci(&worst_tr)
        );
        // The stage error matters, so the δ-driven check is not the δ-free one.
        assert!(worst_delta > 0.1 && departure > 1e-2);
        assert_blocks_within(&worst_rot, 1e-8, &format!("{drag:?}, rotational"));
        assert_blocks_within(&worst_tr, 1e-8, &format!("{drag:?}, translational"));
    }
}

/// v̇*, v̈*, η̇_d, η̈_d against five-point differences of v* and η_d along
/// the flight of (b), at a few times (including one past the yaw's
/// crossing of π). Worst relative errors (to 1 + |jet|): v̇* 2.0e-10,
/// η̇_d 4.5e-11 (h = 1e-3, tolerance 1e-8); v̈* 3.8e-9, η̈_d 2.3e-9
/// (h = 2e-3, tolerance 1e-7).
#[test]
fn realizable_jets_match_finite_differences() {
    let c = Quad::new(DragModel::Velocity);
    let y = c.state_with_errors(0.0, &TR_E0.map(Vector3::from), &ROT_E0.map(Vector3::from));
    jets_match_differences(
        "realizable",
        y,
        |t, y, span, steps| c.flow(t, y, span, steps),
        |t, y| c.evaluate(t, y),
    );
}

/// The integral block (K₀ = 0.6, 0.8, 1.0) off the reference: the plant
/// `[p, v, η, η̇]` and `ξ̇ = p − p_r` flown by the controller at ξ, from
/// the errors of (b) and ξ₀ = (0.2, −0.1, 0.15) m·s (the clamp, 10 m·s,
/// never binds); v̇*, v̈* and η̇_d, η̈_d against five-point differences along
/// that flow, same steps and tolerances as the two-block check. Worst
/// relative errors: v̇* 4.5e-11, η̇_d 1.7e-10, v̈* 3.0e-9, η̈_d 5.5e-9.
#[test]
fn integral_block_jets_match_finite_differences() {
    type Y = SVector<f64, 15>;
    let mut c = Quad::new(DragModel::Velocity);
    let settings = FlatnessSettings {
        rejection: Rejection {
            k_integral: [0.6, 0.8, 1.0],
            integral_limit: 10.0,
            ..Rejection::OFF
        },
        ..*c.ctl.settings()
    };
    c.ctl = FlatnessController::new(c.vehicle, c.drag, settings).unwrap();
    let at = |y: &Y| {
        let mut ctl = c.ctl;
        ctl.set_integral(y.fixed_rows::<3>(12).into_owned());
        ctl
    };
    let plant = |y: &Y| -> Plant { y.fixed_rows::<12>(0).into_owned() };
    let rate = |t: f64, y: &Y| {
        let s = c.step_with(&at(y), t, &plant(y));
        let mut r = Y::zeros();
        r.fixed_rows_mut::<12>(0).copy_from(&s.rate);
        let e = part(y, 0) - c.reference(t).position.d[0];
        r.fixed_rows_mut::<3>(12).copy_from(&e);
        r
    };
    let eval = |t: f64, y: &Y| at(y).evaluate(&Quad::measured(&plant(y)), &c.reference(t));
    // The initial state of (b), set up with the two-block controller.
    let y0 = Quad::new(DragModel::Velocity).state_with_errors(
        0.0,
        &TR_E0.map(Vector3::from),
        &ROT_E0.map(Vector3::from),
    );
    let mut y = Y::zeros();
    y.fixed_rows_mut::<12>(0).copy_from(&y0);
    y.fixed_rows_mut::<3>(12)
        .copy_from(&Vector3::new(0.2, -0.1, 0.15));
    jets_match_differences(
        "integral block",
        y,
        |t, y, span, steps| rk4_flow(rate, t, y, span, steps),
        eval,
    );
}

/// v̇*, v̈* and η̇_d, η̈_d of `eval` against five-point differences of v*
/// and η_d along `flow` (from a state, at a time, over a span, in a number
/// of RK4 steps) from `y` at t = 0, 0.25, 1.15 and 2.25 s (past the yaw's
/// crossing of π): steps h = 1e-3, 2e-3, tolerances 1e-8, 1e-7 per order;
/// prints the worst relative errors, labelled `what`.
fn jets_match_differences<Y: Copy>(
    what: &str,
    mut y: Y,
    flow: impl Fn(f64, &Y, f64, usize) -> Y,
    eval: impl Fn(f64, &Y) -> FlatnessOutput,
) {
    let mut t = 0.0;
    let step = [1e-3, 2e-3];
    let tol = [1e-8, 1e-7];
    let mut worst = [[0.0f64; 2]; 2];
    for leg in [0.0, 0.25, 0.9, 1.1] {
        y = flow(t, &y, leg, (leg / DT) as usize + 1);
        t += leg;
        let out = eval(t, &y);
        for k in 0..2 {
            let h = step[k];
            let samples: [FlatnessOutput; 5] = core::array::from_fn(|m| {
                let s = (m as f64 - 2.0) * h;
                let ys = if s == 0.0 { y } else { flow(t, &y, s, 20) };
                eval(t + s, &ys)
            });
            // ψ_d is unwrapped to within π of the measured ψ, which may
            // jump by 2π between samples: unwrap against the centre.
            let psi = samples[2].eta_d[0][2];
            let eta_d = samples.map(|o| {
                let mut e = o.eta_d[0];
                e[2] -= TAU * ((e[2] - psi) / TAU).round();
                e
            });
            let v = samples.map(|o| o.v[0]);
            let pairs = [
                ("v*", out.v[k + 1], five_point(v, h)[k]),
                ("η_d", out.eta_d[k + 1], five_point(eta_d, h)[k]),
            ];
            for (j, (what, jet, fd)) in pairs.into_iter().enumerate() {
                let err = rel_err(&jet, &fd);
                worst[j][k] = worst[j][k].max(err);
                assert!(
                    err <= tol[k],
                    "t = {t}: {what} derivative {}: jet {jet} vs difference {fd} ({err:e})",
                    k + 1
                );
            }
        }
    }
    eprintln!(
        "{what}: jets vs differences, worst relative error per order: v* {}, η_d {}",
        sci(&worst[0]),
        sci(&worst[1])
    );
}

// ------------------------------------------------------- the overrides

/// Whether block 1's override gives other bits than the generic solve at
/// some of the states `x` (it would not, were the override removed).
fn override_differs_somewhere<Sys: Blocks<N, 2>, const N: usize>(
    sys: &Sys,
    states: &[([SVector<f64, N>; 2], SVector<f64, N>)],
) -> bool {
    states.iter().any(|(x, w)| {
        let a = sys.invert(1, &x[..], w).unwrap();
        let b = generic_inverse(sys, 1, &x[..], w).unwrap();
        a.map(f64::to_bits) != b.map(f64::to_bits)
    })
}

/// A state of N-vectors from a seed.
fn sample<const N: usize>(s: f64, i: usize) -> SVector<f64, N> {
    SVector::from_fn(|j, _| 0.4 * (s * (1.0 + 0.37 * i as f64) + 0.9 * j as f64).sin())
}

#[test]
fn paper_model_override_is_the_one_called() {
    for drag in [DragModel::Position, DragModel::Velocity] {
        let c = Paper::new(drag);
        let mut states = Vec::new();
        for (n, s) in [-0.8, 0.15, 1.7, 2.6].into_iter().enumerate() {
            let t = 0.4 * n as f64;
            let x = join(&sample(s, 0), &sample(s, 1));
            let real = c.control(t, &x);
            let guarded = Guarded::new(&c.model);
            let out = c.control_of(&guarded, t, &x);
            assert_eq!(bits(&real), bits(&out), "output changed behind the wrapper");
            assert_eq!(guarded.calls.get(), [1, 1]);
            let (x1, x2) = split(&x);
            states.push(([x1, x2], sample(s, 2)));
        }
        assert!(override_differs_somewhere(&c.model, &states));
    }
}

#[test]
fn euler_rotational_override_is_the_one_called() {
    let v = vehicle();
    let loops =
        SuccessiveLoops::new([Vector3::new(5.0, 6.0, 7.0), Vector3::new(9.0, 10.5, 12.0)]).unwrap();
    let mut states = Vec::new();
    for s in [-0.8, 0.15, 1.7, 2.6] {
        let x = [sample::<3>(s, 0), sample(s, 1)];
        // A setpoint η_d with two derivatives.
        let sp = vector_jet::<3, 3>(&[sample(s, 2), sample(s, 3), sample(s, 4)]);
        // The controller's way (trigonometric values given) and the plain one.
        let trig = EulerTrig::new(&x[0]);
        for sys in [
            EulerRotational::new(v),
            EulerRotational::new(v).at(&x[0], &trig),
        ] {
            let real = loops.control(&sys, &x, &sp).unwrap();
            let guarded = Guarded::new(&sys);
            let out = loops.control(&guarded, &x, &sp).unwrap();
            assert_eq!(bits(&real), bits(&out), "output changed behind the wrapper");
            assert_eq!(guarded.calls.get(), [1, 1]);
        }
        states.push((x, sample(s, 5)));
    }
    assert!(override_differs_somewhere(
        &EulerRotational::new(v),
        &states
    ));
}

/// The thrust stage of the controller under test.
fn thrust_stage(c: &Quad) -> ThrustInversion {
    let (m, g) = (c.vehicle.mass, c.vehicle.gravity);
    let (thrust_min, thrust_max) = c.ctl.settings().limits.thrust_bounds(m * g);
    let limits = InversionLimits::new(
        c.ctl.settings().limits.tilt_max,
        thrust_min,
        thrust_max,
        1e-9 * m * g,
    );
    ThrustInversion::new(m, g, limits, None)
}

/// Answers NaN for the whole inversion, forwards the forward map and the
/// real input alone (`Stage::input`, the override through which the chain
/// carries the derivatives across the stage).
struct GuardedStage<'a, T>(&'a T);

impl<T: Stage<3, 1>> Stage<3, 1> for GuardedStage<'_, T> {
    type Report = T::Report;
    fn forward<S: Scalar>(&self, w: &SVector<S, 1>, y: &Vector3<S>) -> Vector3<S> {
        self.0.forward(w, y)
    }
    fn invert<S: Scalar>(
        &self,
        _: &Vector3<S>,
        _: &Vector3<S>,
    ) -> (SVector<S, 1>, Vector3<S>, T::Report) {
        let nan = S::constant(f64::NAN);
        (
            SVector::repeat(nan),
            Vector3::repeat(nan),
            T::Report::default(),
        )
    }
    fn input<S: Scalar>(&self, z: &Vector3<S>, free: &Vector3<S>) -> SVector<S, 1> {
        self.0.input(z, free)
    }
}

/// The translational chain through the thrust stage takes the stage only
/// through `forward` and `input`: bit-identical behind the wrapper, along
/// the flight of (b) (the attitude off its setpoint).
#[test]
fn thrust_stage_input_is_the_one_called() {
    let c = Quad::new(DragModel::Velocity);
    let stage = thrust_stage(&c);
    let [kt, _] = c.gains();
    let loops = SuccessiveLoops::new(kt).unwrap();
    let translational = Translational::new(&c.vehicle, c.drag);
    let mut y = c.state_with_errors(0.0, &TR_E0.map(Vector3::from), &ROT_E0.map(Vector3::from));
    let mut t = 0.0;
    for leg in [0.0, 0.3, 0.8] {
        y = c.flow(t, &y, leg, (leg / DT) as usize + 1);
        t += leg;
        let (eta, eta_dot) = (part(&y, 2), part(&y, 3));
        let jet = |a: f64, b: f64| Taylor::<4>::from_derivatives(&[a, b]);
        let eta_jet = Vector3::from_fn(|i, _| jet(eta[i], eta_dot[i]));
        let r = c.reference(t);
        let free = Vector3::new(
            jet(0.0, 0.0),
            jet(0.0, 0.0),
            Taylor::from_derivatives(&r.yaw),
        );
        let reference = vector_jet::<3, 5>(&r.position.d);
        let x = [part(&y, 0), part(&y, 1)];
        let real = loops
            .through_stage(&translational, &stage, &x, &eta_jet, &free, &reference)
            .unwrap();
        let guarded = GuardedStage(&stage);
        let guarded = loops
            .through_stage(&translational, &guarded, &x, &eta_jet, &free, &reference)
            .unwrap();
        let b = |v: &Vector3<Taylor<4>>| v.map(|s| s.c.map(f64::to_bits));
        assert_eq!(b(&real.virtual_input), b(&guarded.virtual_input));
        for i in 0..2 {
            assert_eq!(b(&real.setpoints[i]), b(&guarded.setpoints[i]));
            assert_eq!(
                real.errors[i].map(f64::to_bits),
                guarded.errors[i].map(f64::to_bits)
            );
        }
        // And it is the controller's v* (which reads the trigonometric
        // values off the rotation matrix: differences up to 1e-15).
        let out = c.evaluate(t, &y);
        for k in 0..3 {
            let d = real.virtual_input.map(|s| s.derivative(k));
            assert!(
                max_abs(&(d - out.v[k])) <= 1e-12 * (1.0 + max_abs(&d)),
                "order {k}"
            );
        }
    }
}

/// The tolerance of an override against [`generic_inverse`], relative to
/// the size of the result ([`overrides_match_generic`]).
fn tolerance(_: f64, scale: f64) -> f64 {
    1e-12 * scale
}

fn jet(c: &[f64]) -> Taylor<3> {
    Taylor::new([c[0], c[1], c[2]])
}

/// States with |θ| ≤ 1.2 rad (|1/cos θ| ≤ 2.8): angles in [−1.2, 1.2],
/// everything else in [−3, 3].
fn scaled(v: &[f64], angles: bool) -> Vec<f64> {
    v.iter()
        .map(|&s| if angles { 1.2 * s } else { 3.0 * s })
        .collect()
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    #[test]
    fn paper_model_overrides_equal_the_generic_inverse(
        v in prop::collection::vec(-1.0..1.0f64, 54),
        position_drag in any::<bool>(),
    ) {
        let drag = if position_drag { DragModel::Position } else { DragModel::Velocity };
        let sys = PaperModel::new(vehicle(), drag);
        // x₀ = [ξ; η], x₁ = [ξ̇; η̇], w: six scalars each, as values and as jets.
        let s = [scaled(&v[..9], false), scaled(&v[9..18], true), scaled(&v[18..], false)].concat();
        let x = [Vector6::from_fn(|j, _| s[3 * j]), Vector6::from_fn(|j, _| s[18 + 3 * j])];
        overrides_match_generic(&sys, &x, &Vector6::from_fn(|j, _| s[36 + 3 * j]), |s| vec![*s], tolerance)?;
        let vj = |k: usize| Vector6::from_fn(|j, _| jet(&s[18 * k + 3 * j..]));
        overrides_match_generic(&sys, &[vj(0), vj(1)], &vj(2), |s| s.c.to_vec(), tolerance)?;
    }

    /// `Stage::input` is the real input of `Stage::invert`, to the bit, on
    /// values and on jets, inside and outside the limits (T_z ≤ 0 and
    /// tilts past 80° included).
    #[test]
    fn thrust_stage_input_equals_the_inversion(
        v in prop::collection::vec(-1.0..1.0f64, 12),
    ) {
        let stage = thrust_stage(&Quad::new(DragModel::Position));
        // z up to ±25 m/s² per axis (g = 10), ψ_d up to ±π.
        let z = Vector3::from_fn(|j, _| 25.0 * v[3 * j]);
        let free = Vector3::new(0.0, 0.0, PI * v[9]);
        prop_assert_eq!(stage.input(&z, &free)[0].to_bits(), stage.invert(&z, &free).0[0].to_bits());
        let zj = Vector3::from_fn(|j, _| jet(&[25.0 * v[3 * j], 5.0 * v[3 * j + 1], 5.0 * v[3 * j + 2]]));
        let fj = Vector3::new(jet(&[0.0; 3]), jet(&[0.0; 3]), jet(&[PI * v[9], v[10], v[11]]));
        let (a, b) = (stage.input(&zj, &fj)[0], stage.invert(&zj, &fj).0[0]);
        prop_assert_eq!(a.c.map(f64::to_bits), b.c.map(f64::to_bits));
    }

    #[test]
    fn euler_rotational_overrides_equal_the_generic_inverse(
        v in prop::collection::vec(-1.0..1.0f64, 27),
    ) {
        let sys = EulerRotational::new(vehicle());
        let s = [scaled(&v[..9], true), scaled(&v[9..], false)].concat();
        let x = [Vector3::from_fn(|j, _| s[3 * j]), Vector3::from_fn(|j, _| s[9 + 3 * j])];
        overrides_match_generic(&sys, &x, &Vector3::from_fn(|j, _| s[18 + 3 * j]), |s| vec![*s], tolerance)?;
        let vj = |k: usize| Vector3::from_fn(|j, _| jet(&s[9 * k + 3 * j..]));
        overrides_match_generic(&sys, &[vj(0), vj(1)], &vj(2), |s| s.c.to_vec(), tolerance)?;
    }
}
