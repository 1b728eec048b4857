//! Benchmarks of the paper form: model evaluation, controller step, RK4 step
//! (with held and with continuous control), and a whole 40 s flight.
//!
//! Run with `cargo bench -p flatloops-sim --bench paper_form`.

use divan::black_box;
use flatloops_sim::bench::{paper_setup, PaperSetup};
use flatloops_sim::integrate::rk4_step;

fn main() {
    divan::main();
}

#[divan::bench]
fn model_evaluation(b: divan::Bencher) {
    let PaperSetup { flight, x, u, .. } = paper_setup();
    b.bench(|| flight.plant.derivative(black_box(&x), black_box(&u)));
}

#[divan::bench]
fn controller_step(b: divan::Bencher) {
    let PaperSetup { flight, x, sp, .. } = paper_setup();
    b.bench(|| flight.controller.control(black_box(&x), black_box(&sp)));
}

#[divan::bench]
fn rk4_step_held_control(b: divan::Bencher) {
    // One digital-controller period at h = 1 ms: a control evaluation and one RK4 step.
    let PaperSetup { flight, x, sp, .. } = paper_setup();
    b.bench(|| {
        let u = flight.controller.control(black_box(&x), &sp).unwrap().u;
        rk4_step(
            &mut |_, s| flight.plant.derivative(s, &u),
            0.0,
            black_box(&x),
            1e-3,
        )
    });
}

#[divan::bench]
fn rk4_step_continuous_control(b: divan::Bencher) {
    let PaperSetup { flight, x, .. } = paper_setup();
    b.bench(|| {
        rk4_step(
            &mut |t, s| {
                let u = flight
                    .controller
                    .control(s, &flight.reference.setpoint(t))
                    .unwrap()
                    .u;
                flight.plant.derivative(s, &u)
            },
            0.0,
            black_box(&x),
            1e-3,
        )
    });
}

#[divan::bench(sample_count = 10)]
fn flight_40s_1khz(b: divan::Bencher) {
    let PaperSetup { flight, .. } = paper_setup();
    b.bench(|| {
        flight.run(|s| {
            black_box(s);
        })
    });
}
