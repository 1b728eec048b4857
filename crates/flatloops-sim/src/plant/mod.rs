//! The truth plant for realistic flights, and a runner that flies any
//! [`FlightController`](flatloops::control::FlightController) on it.
//!
//! * [`rigid`] — a singularity-free rigid body: unit quaternion, body rates,
//!   `J ω̇ = τ_B − ω × Jω`, gravity, translational drag (both drag models),
//!   driven by a wrench directly or by four rotors through the mixer with
//!   per-rotor limits and an optional first-order motor lag. The controller's
//!   Euler-angle model is therefore not also the simulator.
//! * [`realizable`] — fixed-step RK4 flights with the control held over a
//!   control period (a digital controller) or evaluated at every RK4 stage
//!   (continuous time), with per-sample logs and a summary.
//!
//! # Example
//!
//! Hover the paper's vehicle on its rotors for one second:
//!
//! ```
//! use flatloops::control::flatness::{FlatnessController, FlatnessSettings};
//! use flatloops::quadrotor::mixer::Airframe;
//! use flatloops::trajectory::{Hover, Path, Signal};
//! use flatloops::{DragModel, Vehicle};
//! use flatloops_sim::plant::realizable::{fly, FlatTrajectory, RunSettings};
//! use flatloops_sim::plant::rigid::{Actuation, TruthPlant};
//!
//! let vehicle = Vehicle::paper();
//! let actuation = Actuation::Rotors { airframe: Airframe::paper(), motor_lag: true };
//! let plant = TruthPlant::new(vehicle, DragModel::Velocity, actuation).unwrap();
//! let mut ctl = FlatnessController::new(
//!     vehicle, DragModel::Velocity, FlatnessSettings::for_vehicle(&vehicle)).unwrap();
//! let reference = FlatTrajectory {
//!     path: Path::Hover(Hover { position: [0.0, 0.0, 1.0] }),
//!     yaw: Signal::Constant { value: 0.0 },
//! };
//! let x0 = plant.initial_state(&reference.at(0.0));
//! let settings = RunSettings { duration: 1.0, ..RunSettings::default() };
//! let flight = fly(&plant, &mut ctl, &|t| reference.at(t), &x0, &settings).unwrap();
//! assert!(flight.outcome.is_completed());
//! assert!(flight.summary.position_max_error < 1e-9);
//! ```

pub mod realizable;
pub mod rigid;

pub use realizable::{fly, FlatTrajectory, Flight, RunSettings, Summary};
pub use rigid::{Actuated, Actuation, PlantState, RotorTruth, TruthPlant};
