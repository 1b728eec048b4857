//! Benchmarks of one filter step (a correction and a prediction) on the
//! paper vehicle: the 12-state EKF, the 18-state EKF with disturbance
//! states, and the derivative-free KF with and without them.
//!
//! Run with `cargo bench -p flatloops-sim --bench estimate`.

use divan::black_box;
use flatloops::quadrotor::paper_form::{Input, PaperModel, State};
use flatloops::{DragModel, Vehicle};
use flatloops_sim::estimate::disturbance::DisturbanceStates;
use flatloops_sim::estimate::{EstimatorKind, EstimatorSettings, Filter};
use flatloops_sim::sensors::{measure_exact, SensorSettings};

fn main() {
    divan::main();
}

/// A filter at hover 1 m up, slightly tilted and turning, with the
/// sensor noise of `scenarios/compare_rejection.toml`, and its hover input.
fn setup(kind: EstimatorKind, disturbance: bool) -> (Filter, State, Input) {
    let v = Vehicle::paper();
    let model = PaperModel::new(v, DragModel::Velocity);
    let sensors = SensorSettings {
        position_noise: [0.02; 3],
        attitude_noise: [0.005; 3],
        rate_noise: [0.01; 3],
        ..SensorSettings::default()
    };
    let settings = EstimatorSettings {
        kind,
        disturbance: disturbance.then(DisturbanceStates::default),
        ..EstimatorSettings::default()
    };
    let mut x = State::zeros();
    x[2] = 1.0;
    x[3] = 0.05;
    x[4] = -0.03;
    x[11] = 0.1;
    let f = Filter::with_sensors(model, &settings, &sensors, 1e-3, x).unwrap();
    (f, x, Input::new(0.0, 0.0, 0.0, 0.01, -0.02, 0.005))
}

fn kind_of(name: &str) -> EstimatorKind {
    if name == "ekf" {
        EstimatorKind::Ekf
    } else {
        EstimatorKind::Dkf
    }
}

#[divan::bench(args = [("ekf", false), ("ekf", true), ("dkf", false), ("dkf", true)])]
fn correct_and_predict(b: divan::Bencher, (kind, disturbance): (&str, bool)) {
    let (mut f, x, u) = setup(kind_of(kind), disturbance);
    let y = measure_exact(&x);
    b.bench_local(|| {
        f.correct(black_box(&y)).unwrap();
        f.predict(black_box(&u)).unwrap();
    });
}

/// One 100 Hz measurement period at 1 kHz: a correction and ten predictions
/// (the loop of `scenarios/compare_rejection*.toml`).
#[divan::bench(args = [("ekf", false), ("ekf", true), ("dkf", false), ("dkf", true)])]
fn sensor_period_of_ten_steps(b: divan::Bencher, (kind, disturbance): (&str, bool)) {
    let (mut f, x, u) = setup(kind_of(kind), disturbance);
    let y = measure_exact(&x);
    b.bench_local(|| {
        f.correct(black_box(&y)).unwrap();
        for _ in 0..10 {
            f.predict(black_box(&u)).unwrap();
        }
    });
}
