//! A representative paper-form flight, shared by the benchmarks, the
//! no-allocation tests and the `flatloops bench` figures.

use crate::flight::{PaperFlight, Timing};
use crate::simulate::ControlMode;
use flatloops::control::paper::Setpoint;
use flatloops::control::{PaperController, PaperReference};
use flatloops::quadrotor::{Input, PaperModel, State};
use flatloops::trajectory::{Attitude, EllipseHelix, Path};
use flatloops::{DragModel, Vehicle};
use nalgebra::Vector6;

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
        path: Path::Helix(EllipseHelix::about_origin([6.0, 3.0], 15.0, 0.1, 1.0)),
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
            control: ControlMode::Held,
            steps_per_update: 1,
            steps_per_sample: 10,
        },
    };
    let x = reference.state(0.0) + err;
    let sp = reference.setpoint(0.0);
    let u = controller.control(&x, &sp).expect("regular state").u;
    PaperSetup { flight, x, u, sp }
}

/// The circle of the four-input tests and benchmarks: radius 2 m about the
/// origin, 20 s per lap, climbing 0.1 m/s from 1 m.
///
/// ```
/// let h = flatloops_sim::bench::circle_helix();
/// assert_eq!((h.semi_axes, h.period), ([2.0, 2.0], 20.0));
/// ```
pub fn circle_helix() -> EllipseHelix {
    EllipseHelix::circle(2.0, 20.0, 0.1, 1.0)
}
