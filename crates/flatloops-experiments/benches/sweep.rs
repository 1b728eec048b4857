//! Benchmark of one sweep flight: a run of `scenarios/sweeps/robustness_10k.toml`
//! (the circle of `scenarios/compare.toml`, 20 s at 1 kHz on the rigid-body
//! plant with rotors, true-state feedback, mismatched mass, inertia and drag)
//! through [`FlightRunner::run`], summary only, for each controller; and the
//! same flight of 2 s with EKF feedback on noisy sensors.
//!
//! Run with `cargo bench -p flatloops-experiments --bench sweep`. Divide 20 000 steps
//! by the time for steps per second on one core.

use divan::black_box;
use flatloops_experiments::sweep::flights::FlightRunner;
use flatloops_experiments::sweep::{RunSpec, SweepSpec};

fn main() {
    divan::main();
}

const CONTROLLERS: [&str; 4] = ["flatness", "pid", "se3", "backstepping"];

fn run_of(controller: &str, extra: &str) -> RunSpec {
    let text = format!(
        "seed = 1\n[fixed]\nflight = \"circle\"\ncontroller = \"{controller}\"\n{extra}\n\
         [grid.parameters]\nmass = [12.0]\nixx = [-20.0]\niyy = [15.0]\nizz = [25.0]\n\
         kx = [30.0]\nky = [45.0]\nkz = [10.0]\n"
    );
    SweepSpec::from_toml(&text).expect("valid spec").run(0)
}

/// One 20 s flight at 1 kHz (20 000 steps), true-state feedback.
#[divan::bench(args = CONTROLLERS, sample_count = 10, sample_size = 1)]
fn flight_20s(bencher: divan::Bencher, controller: &str) {
    let runner = FlightRunner::default();
    let run = run_of(controller, "");
    bencher.bench_local(|| black_box(runner.run(black_box(&run), 7)));
}

/// One 2 s flight at 1 kHz (2 000 steps) on the EKF's estimate of noisy
/// 100 Hz measurements in Dryden turbulence.
#[divan::bench(args = CONTROLLERS, sample_count = 10, sample_size = 1)]
fn flight_2s_ekf(bencher: divan::Bencher, controller: &str) {
    let runner = FlightRunner::default();
    let run = run_of(
        controller,
        "duration = 2.0\nfeedback = \"ekf\"\npos_noise = 0.02\natt_noise = 0.005\n\
         rate_noise = 0.01\nrate_hz = 100.0\nw20 = 7.7\n",
    );
    bencher.bench_local(|| black_box(runner.run(black_box(&run), 7)));
}
