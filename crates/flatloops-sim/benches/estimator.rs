//! Benchmarks of one filter step for each state set: the 12-state EKF on
//! the paper's measurement, the 18-state EKF with the disturbance states,
//! and the 21-state EKF on the vehicle's sensors (disturbances and gyro
//! bias) against the DKF on the same sensors, prediction and corrections
//! separately, on the paper vehicle at
//! 1 kHz near hover (each iteration starts from a copy of the same filter;
//! the copy is not timed); and the EKF against the derivative-free KF,
//! with and without disturbance states, a correction and a prediction, and
//! one 100 Hz measurement period at 1 kHz (run on, not copied).
//!
//! Run with `cargo bench -p flatloops-sim --bench estimator`.

use divan::black_box;
use flatloops::control::Wrench;
use flatloops::quadrotor::paper_form::{Input, PaperModel, State};
use flatloops::{DragModel, Vehicle};
use flatloops_sim::estimate::disturbance::DisturbanceStates;
use flatloops_sim::estimate::suite::{SuiteEstimator, SuiteSetup};
use flatloops_sim::estimate::{EstimatorKind, EstimatorSettings, Filter};
use flatloops_sim::sensors::suite::{Reading, SuitePreset};
use flatloops_sim::sensors::{measure_exact, SensorSettings};
use nalgebra::Vector3;

const DT: f64 = 0.001;

fn main() {
    divan::main();
}

fn model() -> PaperModel {
    PaperModel::new(Vehicle::paper(), DragModel::Velocity)
}

fn x0() -> State {
    let mut x = State::zeros();
    x[2] = 1.0;
    x[3] = 0.02;
    x[6] = 0.5;
    x[9] = 0.01;
    x
}

/// The filter on the paper's Euler-rate measurement, with the sensor noise
/// of `scenarios/compare_rejection_dkf.toml`.
fn euler_of(kind: EstimatorKind, disturbance: bool) -> Filter {
    let sensors = SensorSettings::noisy(0.02, 0.005, 0.01);
    let settings = EstimatorSettings {
        kind,
        disturbance: disturbance.then(DisturbanceStates::default),
        ..Default::default()
    };
    Filter::with_sensors(model(), &settings, &sensors, DT, x0()).unwrap()
}

fn euler(disturbance: bool) -> Filter {
    euler_of(EstimatorKind::Ekf, disturbance)
}

/// The filter `kind` (`"ekf"` or `"dkf"`) on the `paper` sensor suite.
fn suite(kind: &str) -> SuiteEstimator {
    let settings = EstimatorSettings {
        kind: kind_of(kind),
        disturbance: Some(DisturbanceStates::default()),
        ..Default::default()
    };
    let setup = SuiteSetup::new(model(), &settings, &SuitePreset::Paper.sensors(), DT, x0());
    SuiteEstimator::new(&setup.unwrap()).unwrap()
}

const SUITE_KINDS: [&str; 2] = ["ekf", "dkf"];

fn input() -> Input {
    Input::new(0.1, -0.05, 0.02, 0.01, -0.02, 0.0)
}

fn wrench() -> Wrench {
    Wrench {
        thrust: 401.0,
        torque: Vector3::new(0.1, -0.2, 0.0),
    }
}

#[divan::bench(args = [false, true], name = "euler_predict (disturbance states)")]
fn euler_predict(b: divan::Bencher, disturbance: bool) {
    let f = euler(disturbance);
    let u = input();
    b.with_inputs(|| f.clone())
        .bench_local_refs(|f| f.predict(black_box(&u)).unwrap());
}

#[divan::bench(args = [false, true], name = "euler_correct (disturbance states)")]
fn euler_correct(b: divan::Bencher, disturbance: bool) {
    let f = euler(disturbance);
    let y = measure_exact(&x0()).add_scalar(0.001);
    b.with_inputs(|| f.clone())
        .bench_local_refs(|f| f.correct(black_box(&y)).unwrap());
}

#[divan::bench(args = SUITE_KINDS)]
fn suite_predict(b: divan::Bencher, kind: &str) {
    let f = suite(kind);
    let w = wrench();
    b.with_inputs(|| f.clone())
        .bench_local_refs(|f| f.predict(black_box(&w)).unwrap());
}

/// The gyro and accelerometer corrections of one step (both at 1 kHz).
#[divan::bench(args = SUITE_KINDS)]
fn suite_correct_imu(b: divan::Bencher, kind: &str) {
    let f = suite(kind);
    let g = Reading::Gyro(Vector3::new(0.01, 0.0, 0.01));
    let a = Reading::Accelerometer(Vector3::new(0.1, 0.0, 10.0));
    b.with_inputs(|| f.clone()).bench_local_refs(|f| {
        f.correct(black_box(&g)).unwrap();
        f.correct(black_box(&a)).unwrap()
    });
}

/// The position and yaw corrections (10 Hz on the paper preset).
#[divan::bench(args = SUITE_KINDS)]
fn suite_correct_position_and_yaw(b: divan::Bencher, kind: &str) {
    let f = suite(kind);
    let p = Reading::Position {
        value: Vector3::new(0.0, 0.0, 1.0),
        latency: 0.02,
    };
    let y = Reading::Yaw {
        value: 0.0,
        latency: 0.02,
    };
    b.with_inputs(|| f.clone()).bench_local_refs(|f| {
        f.correct(black_box(&p)).unwrap();
        f.correct(black_box(&y)).unwrap()
    });
}

fn kind_of(name: &str) -> EstimatorKind {
    if name == "ekf" {
        EstimatorKind::Ekf
    } else {
        EstimatorKind::Dkf
    }
}

const KINDS: [(&str, bool); 4] = [("ekf", false), ("ekf", true), ("dkf", false), ("dkf", true)];

/// A correction and then `predictions` predictions, the filter run on.
fn correct_then_predict(b: divan::Bencher, kind: &str, disturbance: bool, predictions: usize) {
    let mut f = euler_of(kind_of(kind), disturbance);
    let (y, u) = (measure_exact(&x0()), input());
    b.bench_local(|| {
        f.correct(black_box(&y)).unwrap();
        for _ in 0..predictions {
            f.predict(black_box(&u)).unwrap();
        }
    });
}

/// A correction and a prediction, the filter run on.
#[divan::bench(args = KINDS)]
fn correct_and_predict(b: divan::Bencher, (kind, disturbance): (&str, bool)) {
    correct_then_predict(b, kind, disturbance, 1);
}

/// One 100 Hz measurement period at 1 kHz: a correction and ten predictions
/// (the loop of `scenarios/compare_rejection_dkf.toml`).
#[divan::bench(args = KINDS)]
fn sensor_period_of_ten_steps(b: divan::Bencher, (kind, disturbance): (&str, bool)) {
    correct_then_predict(b, kind, disturbance, 10);
}
