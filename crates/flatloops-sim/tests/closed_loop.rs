//! Closed-loop flights of the paper form against the closed-form error dynamics.
//!
//! With an exact model and continuous-time control the errors obey, per
//! channel, ė₁ = −k₁e₁ + e₂, ė₂ = −k₂e₂ (ERRATA, eq. 30), so
//! e₂(t) = e₂(0)e^{−k₂t} and
//! e₁(t) = e₁(0)e^{−k₁t} + e₂(0)(e^{−k₂t} − e^{−k₁t})/(k₁ − k₂).
//! The initial e₂(0) = x₂(0) − x₂*(0) = δv + K₁δp for a state offset (δp, δv).

use flatloops::control::{PaperController, PaperReference};
use flatloops::quadrotor::{PaperModel, State};
use flatloops::trajectory::{Attitude, EllipseHelix, Path, Signal};
use flatloops::{DragModel, Vehicle};
use flatloops_sim::flight::{PaperFlight, Sample, Timing};
use flatloops_sim::simulate::{ControlMode, Outcome, StopKind, StopReason};
use nalgebra::Vector6;

mod common;

fn unequal() -> Vehicle {
    common::paper_with_inertia(8.0, 10.6, 14.0)
}

fn reference() -> PaperReference {
    PaperReference {
        path: Path::Helix(EllipseHelix {
            center: [1.0, -2.0],
            phase: 0.3,
            ..EllipseHelix::about_origin([6.0, 3.0], 15.0, 0.2, 2.0)
        }),
        attitude: Attitude {
            roll: Signal::Sine {
                offset: 0.0,
                amplitude: 0.2,
                period: 7.0,
                phase: 0.0,
            },
            pitch: Signal::Sine {
                offset: 0.1,
                amplitude: 0.15,
                period: 5.0,
                phase: 1.0,
            },
            yaw: Signal::Ramp {
                offset: 0.0,
                rate: 0.1,
            },
        },
    }
}

/// A flight with the control `Held(n)` over n steps or continuous.
#[derive(Clone, Copy)]
enum Control {
    Continuous,
    Held(usize),
}

fn flight(k1: f64, k2: f64, err: State, control: Control, h: f64, secs: f64) -> PaperFlight {
    let (control, steps_per_update) = match control {
        Control::Continuous => (ControlMode::Continuous, 1),
        Control::Held(n) => (ControlMode::Held, n),
    };
    let model = PaperModel::new(unequal(), DragModel::Position);
    let k1v = Vector6::from_fn(|i, _| k1 + 0.1 * i as f64);
    let k2v = Vector6::from_fn(|i, _| k2 + 0.2 * i as f64);
    PaperFlight {
        plant: model,
        controller: PaperController::new(model, k1v, k2v).unwrap(),
        reference: reference(),
        initial_error: err,
        timing: Timing {
            steps: (secs / h).round() as usize,
            step: h,
            control,
            steps_per_update,
            steps_per_sample: 1,
        },
    }
}

fn run(f: &PaperFlight) -> Vec<Sample> {
    let mut v = Vec::new();
    let (_, outcome) = f.run(|s| v.push(*s));
    assert_eq!(outcome, Outcome::Completed);
    v
}

#[test]
fn zero_initial_error_stays_on_reference() {
    let f = flight(2.0, 4.0, State::zeros(), Control::Continuous, 1e-3, 20.0);
    let max = run(&f)
        .iter()
        .map(|s| (s.x - s.x_ref).amax())
        .fold(0.0, f64::max);
    assert!(max <= 1e-9, "max deviation {max:e}");
}

#[test]
fn initial_error_follows_closed_form() {
    let mut err = State::zeros();
    err.fixed_rows_mut::<6>(0)
        .copy_from(&Vector6::new(0.5, -0.3, 0.2, 0.05, -0.04, 0.03));
    err.fixed_rows_mut::<6>(6)
        .copy_from(&Vector6::new(0.1, 0.0, -0.2, 0.02, 0.01, -0.03));
    let f = flight(1.5, 3.0, err, Control::Continuous, 1e-3, 10.0);
    let k1 = f.controller.loops().gain(0);
    let k2 = f.controller.loops().gain(1);
    let e1_0 = err.fixed_rows::<6>(0).into_owned();
    let e2_0 = err.fixed_rows::<6>(6).into_owned() + k1.component_mul(&e1_0);
    let mut worst: f64 = 0.0;
    for s in run(&f) {
        for i in 0..6 {
            let (a, b) = (k1[i], k2[i]);
            let e1 = e1_0[i] * (-a * s.t).exp()
                + e2_0[i] * ((-b * s.t).exp() - (-a * s.t).exp()) / (a - b);
            worst = worst.max((s.x[i] - s.x_ref[i] - e1).abs());
        }
    }
    assert!(worst <= 1e-8, "worst deviation from closed form {worst:e}");
}

#[test]
fn held_control_deviation_shrinks_with_the_period() {
    let mut err = State::zeros();
    err[0] = 0.3;
    err[1] = -0.2;
    let h = 1e-4;
    let base = run(&flight(2.0, 4.0, err, Control::Continuous, h, 5.0));
    let dev = |m: usize| {
        let held = run(&flight(2.0, 4.0, err, Control::Held(m), h, 5.0));
        base.iter()
            .zip(&held)
            .map(|(a, b)| (a.x - b.x).amax())
            .fold(0.0, f64::max)
    };
    let (d1, d2) = (dev(10), dev(20)); // control periods 1 ms and 2 ms
    let ratio = d2 / d1;
    assert!(
        d1 > 0.0 && (1.8..2.2).contains(&ratio),
        "d(1ms) = {d1:e}, d(2ms) = {d2:e}, ratio {ratio}"
    );
}

#[test]
fn ky_mismatch_moves_only_y_and_y_rate() {
    let model = PaperModel::new(unequal(), DragModel::Position);
    let mut plant = model;
    plant.vehicle.ky *= 1.4;
    let mut f = flight(2.0, 4.0, State::zeros(), Control::Continuous, 1e-3, 20.0);
    f.plant = plant;
    f.controller = PaperController::new(
        model,
        *f.controller.loops().gain(0),
        *f.controller.loops().gain(1),
    )
    .unwrap();
    let samples = run(&f);
    let mut max = [0.0f64; 12];
    for s in &samples {
        for i in 0..12 {
            max[i] = max[i].max((s.x[i] - s.x_ref[i]).abs());
        }
    }
    assert!(
        max[1] > 1e-3 && max[7] > 1e-4,
        "y and y-rate must move: {max:?}"
    );
    for i in [0, 2, 3, 4, 5, 6, 8, 9, 10, 11] {
        assert!(max[i] <= 1e-9, "x{} moved by {:e}", i + 1, max[i]);
    }
}

/// A gain of 1e308 passes validation (finite, > 0); the first sample's state
/// and input are finite, but V = ½|e|² overflows. The flight must stop with
/// a diagnostic, and no sample with inf or NaN may reach the log.
#[test]
fn overflowing_lyapunov_value_stops_the_flight_instead_of_logging_inf() {
    let mut err = State::zeros();
    err[0] = 0.05;
    let mut f = flight(2.0, 2.0, err, Control::Held(1), 1e-3, 1.0);
    let mut k1 = Vector6::repeat(2.0);
    k1[0] = 1e308;
    f.controller = PaperController::new(f.plant, k1, Vector6::repeat(2.0)).unwrap();
    let mut logged = Vec::new();
    let stop = f.run(|s| logged.push(*s)).1.result().unwrap_err();
    assert_eq!(
        (stop.t, stop.reason),
        (0.0, StopReason::NonFiniteLog),
        "{stop}"
    );
    for s in &logged {
        let all = [s.v_paper, s.v_paper_dot, s.v_cert, s.v_cert_dot];
        assert!(all.iter().all(|v| v.is_finite()), "logged {all:?}");
    }
}

/// An initial error of 1e308 m is finite and accepted, but the control
/// overflows at t = 0 with θ = 0: the diagnostic must say the flight
/// diverged, not that the model met its θ = ±90° singularity.
#[test]
fn overflowing_control_is_reported_as_divergence_not_singularity() {
    let mut err = State::zeros();
    err[0] = 1e308;
    let f = flight(2.0, 2.0, err, Control::Held(1), 1e-3, 1.0);
    let stop = f.run(|_| {}).1.result().unwrap_err();
    assert_eq!(
        (stop.t, stop.reason),
        (0.0, StopReason::NonFiniteCommand),
        "{stop}"
    );
    assert_eq!(stop.reason.kind(), StopKind::Diverged);
}

/// A pitch reference ramping through 90° drives θ across the singularity
/// between two samples of RK4 stages far from |cos θ| < SINGULAR_COS: the
/// crossing itself stops the flight, as singular, with the state before it.
#[test]
fn pitch_crossing_ninety_degrees_stops_as_singular() {
    let mut f = flight(2.0, 4.0, State::zeros(), Control::Held(1), 1e-3, 3.0);
    f.reference.attitude.pitch = Signal::Ramp {
        offset: 1.4,
        rate: 0.2,
    };
    let (summary, outcome) = f.run(|_| {});
    let stop = outcome.result().unwrap_err();
    assert_eq!(stop.reason.kind(), StopKind::Singular, "{stop}");
    assert!(stop.t > 0.8 && stop.t < 1.0, "{stop}");
    assert!(stop.state[4].cos() > 0.0, "the state before the crossing");
    assert_eq!(summary.final_state, stop.state);
}
