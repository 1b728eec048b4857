//! Shared set-up for benchmarks and the `flatloops bench` figures.
//!
//! Timings here are wall-clock on whatever machine runs them; they are
//! reported as figures, never asserted.

use crate::flight::{ControlMode, PaperFlight, Timing};
use crate::integrate::rk4_step;
use flatloops::control::paper::Setpoint;
use flatloops::control::{PaperController, PaperReference};
use flatloops::quadrotor::{Input, PaperModel, State};
use flatloops::trajectory::{Attitude, EllipseHelix, Path};
use flatloops::{DragModel, Vehicle};
use nalgebra::Vector6;
use std::hint::black_box;
use std::time::Instant;

/// A representative paper-form flight and one state along it.
pub struct PaperSetup {
    /// 40 s helix at 1 kHz held control, h = 1 ms, sampled every 10 ms.
    pub flight: PaperFlight,
    /// A state off the reference.
    pub x: State,
    /// The input at that state.
    pub u: Input,
    /// The setpoint at t = 0.
    pub sp: Setpoint,
}

/// Builds the [`PaperSetup`].
pub fn paper_setup() -> PaperSetup {
    let vehicle = Vehicle {
        ixx: 8.0,
        iyy: 10.6,
        izz: 14.0,
        ..Vehicle::paper()
    };
    let model = PaperModel::new(vehicle, DragModel::Position);
    let controller = PaperController::new(model, Vector6::repeat(2.0), Vector6::repeat(2.0))
        .expect("positive gains");
    let reference = PaperReference {
        path: Path::Helix(EllipseHelix {
            center: [0.0, 0.0],
            semi_axes: [6.0, 3.0],
            period: 15.0,
            phase: 0.0,
            climb_rate: 0.1,
            start_height: 1.0,
        }),
        attitude: Attitude::default(),
    };
    let mut err = State::zeros();
    err[0] = 0.05;
    err[1] = -0.04;
    err[3] = 0.02;
    err[10] = 0.01;
    let flight = PaperFlight {
        plant: model,
        controller,
        reference,
        initial_error: err,
        timing: Timing {
            steps: 40_000,
            step: 1e-3,
            control: ControlMode::Held {
                steps_per_update: 1,
            },
            steps_per_sample: 10,
        },
    };
    let x = reference.state(0.0) + err;
    let sp = reference.setpoint(0.0);
    let u = controller.control(&x, &sp).expect("regular state").u;
    PaperSetup { flight, x, u, sp }
}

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
                black_box(
                    flight
                        .run(|s| {
                            black_box(s);
                        })
                        .ok(),
                );
            })
        }) / 1e6,
    }
}
