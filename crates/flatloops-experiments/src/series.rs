//! Time series of flights as CSV, one row per sample, in the schema's
//! columns ([`crate::schema::columns`]). Both flight kinds write the same
//! form: `t`, the state x1…x12 in the paper's order, its reference
//! x1_ref…x12_ref and the inputs; the paper form adds its virtual setpoints
//! and the Lyapunov columns.
//!
//! ```
//! use flatloops::control::flatness::{FlatnessController, FlatnessSettings};
//! use flatloops::quadrotor::mixer::Airframe;
//! use flatloops::trajectory::{Hover, Path, Signal};
//! use flatloops::{DragModel, Vehicle};
//! use flatloops_experiments::series::four_input_csv;
//! use flatloops_sim::plant::{fly, Actuation, FlatTrajectory, RunSettings, TruthPlant};
//!
//! let vehicle = Vehicle::paper();
//! let actuation = Actuation::Rotors { airframe: Airframe::paper(), motor_lag: false };
//! let plant = TruthPlant::new(vehicle, DragModel::Velocity, actuation).unwrap();
//! let mut ctl = FlatnessController::new(
//!     vehicle, DragModel::Velocity, FlatnessSettings::for_vehicle(&vehicle)).unwrap();
//! let reference = FlatTrajectory {
//!     path: Path::Hover(Hover { position: [0.0, 0.0, 1.0] }),
//!     yaw: Signal::Constant { value: 0.0 },
//! };
//! let x0 = plant.initial_state(&reference.at(0.0));
//! let settings = RunSettings { duration: 0.1, log_every: 10, ..RunSettings::default() };
//! let flight = fly(&plant, &mut ctl, &|t| reference.at(t), &x0, &settings).unwrap();
//! let csv = four_input_csv(&flight.samples, &vehicle, DragModel::Velocity, &|t| reference.at(t));
//! let mut lines = csv.lines();
//! assert!(lines.next().unwrap().ends_with(",x12_ref,u1,u2,u3,u4"));
//! assert_eq!(lines.count(), 11);
//! ```

use crate::schema::columns::{chain_series_header, time_series_header};
use crate::schema::number::Finite;
use flatloops::control::flatness::{euler_zyx, flat_state};
use flatloops::control::{FlatReference, RigidState};
use flatloops::quadrotor::attitude::body_to_euler_rate;
use flatloops::{DragModel, Vehicle};
use flatloops_sim::flight::Sample as PaperSample;
use flatloops_sim::plant::realizable::Sample;
use std::fmt::Write as _;

/// The paper-form series: every column, with the bounds V(0)·e^{−rate·t} of
/// the paper's V at `paper_rate` and of the certificate at `cert_rate`.
pub fn paper_csv(samples: &[PaperSample], paper_rate: f64, cert_rate: f64) -> String {
    let mut out = String::with_capacity(samples.len() * 600);
    out.push_str(&time_series_header(6, true));
    out.push('\n');
    let (v0p, v0c) = samples
        .first()
        .map_or((0.0, 0.0), |s| (s.v_paper, s.v_cert));
    for s in samples {
        let lyapunov = [
            s.v_paper,
            s.v_paper_dot,
            v0p * (-paper_rate * s.t).exp(),
            s.v_cert,
            s.v_cert_dot,
            v0c * (-cert_rate * s.t).exp(),
        ];
        row(
            &mut out,
            s.t,
            s.x.iter()
                .chain(s.x_ref.iter())
                .chain(s.x_virt.iter())
                .chain(s.u.iter())
                .chain(lyapunov.iter()),
        );
    }
    out
}

/// The paper's 12-state `[ξ, η, ξ̇, η̇]` of a rigid-body state; the Euler
/// rates are NaN where the Euler angles are singular (cos θ = 0).
fn twelve_state(s: &RigidState) -> [f64; 12] {
    let eta = euler_zyx(&s.attitude);
    let eta_dot = body_to_euler_rate(&eta).map_or([f64::NAN; 3], |w| (w * s.omega).into());
    let mut x = [0.0; 12];
    x[..3].copy_from_slice(s.position.as_slice());
    x[3..6].copy_from_slice(eta.as_slice());
    x[6..9].copy_from_slice(s.velocity.as_slice());
    x[9..].copy_from_slice(&eta_dot);
    x
}

/// A four-input series: the plant's state as x1…x12 (ZYX Euler angles of
/// its attitude and their rates), the reference's flat-output state for the
/// nominal `vehicle` and `drag` as x1_ref…x12_ref, and the commanded thrust
/// and body torques as u1…u4 = (U1, τx, τy, τz).
pub fn four_input_csv(
    samples: &[Sample],
    vehicle: &Vehicle,
    drag: DragModel,
    reference: &dyn Fn(f64) -> FlatReference,
) -> String {
    let mut out = String::with_capacity(samples.len() * 450);
    out.push_str(&time_series_header(4, false));
    out.push('\n');
    for s in samples {
        let x = twelve_state(&s.state.rigid);
        let r = twelve_state(&flat_state(vehicle, drag, &reference(s.t)));
        let w = &s.command.wrench;
        let u = [w.thrust, w.torque[0], w.torque[1], w.torque[2]];
        row(&mut out, s.t, x.iter().chain(r.iter()).chain(u.iter()));
    }
    out
}

/// One row of a chain flight: `(t, x, x_ref, u)`.
pub type ChainRow<'a> = (f64, &'a [f64], &'a [f64], &'a [f64]);

/// A chain flight's series (the flexible-joint arm): per row `(t, x, x_ref,
/// u)` with `states` entries in x and x_ref and `inputs` in u.
pub fn chain_csv(states: usize, inputs: usize, rows: &[ChainRow<'_>]) -> String {
    let mut out = String::with_capacity(rows.len() * 40 * (2 * states + inputs + 1));
    out.push_str(&chain_series_header(states, inputs));
    out.push('\n');
    for (t, x, x_ref, u) in rows {
        row(&mut out, *t, x.iter().chain(x_ref.iter()).chain(u.iter()));
    }
    out
}

/// One row: the time, then every value (non-finite ones as the schema
/// writes them).
fn row<'a>(out: &mut String, t: f64, values: impl Iterator<Item = &'a f64>) {
    let _ = write!(out, "{t}");
    for v in values {
        let _ = write!(out, ",{:e}", Finite(*v));
    }
    out.push('\n');
}
