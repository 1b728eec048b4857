//! The `flatloops bench` figures: wall-clock timings of the paper form's
//! building blocks on whatever machine runs them, reported, never asserted.

use flatloops_sim::bench::{paper_setup, PaperSetup};
use flatloops_sim::integrate::rk4_step;
use std::hint::black_box;
use std::time::Instant;

/// Measured figures, in nanoseconds per operation.
#[derive(Debug, Clone, Copy)]
pub struct Figures {
    /// One model evaluation ẋ = F(x, u).
    pub model_ns: f64,
    /// One controller evaluation.
    pub control_ns: f64,
    /// One control evaluation plus one RK4 step (held control).
    pub step_held_ns: f64,
    /// One RK4 step with the control evaluated at each stage.
    pub step_continuous_ns: f64,
    /// One 40 s flight at 1 kHz, with metrics and Lyapunov log, in milliseconds.
    pub flight_ms: f64,
}

fn per_op(n: usize, mut f: impl FnMut()) -> f64 {
    let t0 = Instant::now();
    for _ in 0..n {
        f();
    }
    t0.elapsed().as_secs_f64() * 1e9 / n as f64
}

/// Times the paper form's building blocks (best of three runs each).
pub fn measure() -> Figures {
    let PaperSetup { flight, x, u, sp } = paper_setup();
    let best = |f: &mut dyn FnMut() -> f64| (0..3).map(|_| f()).fold(f64::INFINITY, f64::min);
    let n = 200_000;
    Figures {
        model_ns: best(&mut || {
            per_op(n, || {
                black_box(flight.plant.derivative(black_box(&x), black_box(&u)).ok());
            })
        }),
        control_ns: best(&mut || {
            per_op(n, || {
                black_box(
                    flight
                        .controller
                        .control(black_box(&x), black_box(&sp))
                        .ok(),
                );
            })
        }),
        step_held_ns: best(&mut || {
            per_op(n, || {
                let u = flight
                    .controller
                    .control(black_box(&x), &sp)
                    .map(|o| o.u)
                    .unwrap_or(u);
                black_box(
                    rk4_step(
                        &mut |_, s| flight.plant.derivative(s, &u),
                        0.0,
                        black_box(&x),
                        1e-3,
                    )
                    .ok(),
                );
            })
        }),
        step_continuous_ns: best(&mut || {
            per_op(n / 4, || {
                black_box(
                    rk4_step(
                        &mut |t, s| {
                            let u = flight
                                .controller
                                .control(s, &flight.reference.setpoint(t))
                                .map(|o| o.u)
                                .unwrap_or(u);
                            flight.plant.derivative(s, &u)
                        },
                        0.0,
                        black_box(&x),
                        1e-3,
                    )
                    .ok(),
                );
            })
        }),
        flight_ms: best(&mut || {
            per_op(5, || {
                black_box(flight.run(|s| {
                    black_box(s);
                }));
            })
        }) / 1e6,
    }
}
