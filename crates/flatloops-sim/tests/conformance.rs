//! One contract, every four-input flight controller.
//!
//! Each controller that implements `FlightController` is flown through the
//! same checks on the paper's 40 kg vehicle and on the Crazyflie, with the
//! plant's parameters equal to the controller's model (no mismatch), the
//! control held over 1 ms (1 kHz) and RK4 at 1 ms:
//!
//! * **hover holds** — starting at rest on a hover point, the position error
//!   stays below 1 cm and the tilt below 0.01 rad for 10 s;
//! * **a step converges** — starting at rest at the origin with the
//!   reference a fixed point `s·(1, −1, 0.5)` away (s = 1 m on the paper
//!   vehicle, 0.3 m on the Crazyflie), the error never exceeds 1.2× its
//!   initial value and is below 1 cm (and the speed below 1 cm/s) after 15 s;
//! * **a helix is tracked** — starting on a helix of the paper's kind
//!   (paper vehicle: radius 2 m, period 20 s, climb 0.1 m/s; Crazyflie:
//!   radius 0.5 m, period 5 s, climb 0.1 m/s), the position error stays below
//!   `HELIX_BOUND` = 2 cm for 20 s;
//! * **nothing non-finite** — every state and command of every flight is
//!   finite, and the thrust lies in (0, 2.5 m g].
//!
//! The plant is the truth plant `flatloops_sim::plant::rigid::TruthPlant`
//! with the wrench acting exactly: `ṗ = v`, `m v̇ = U1 R e3 − m g e3 + A`,
//! `q̇ = ½ q ⊗ (0, ω)`, `J ω̇ = τ − ω × Jω`, with the paper's position drag
//! `A = −K p` on the paper vehicle and velocity drag `A = −K v` on the
//! Crazyflie; the quaternion is renormalised after every step.

use flatloops::control::backstepping::{BacksteppingController, BacksteppingSettings};
use flatloops::control::baseline::attitude_feed_forward;
use flatloops::control::flatness::{FlatnessController, FlatnessSettings};
use flatloops::control::pid::{PidController, PidSettings};
use flatloops::control::se3::{Se3Controller, Se3Settings};
use flatloops::control::{FlatReference, FlightController, RigidState};
use flatloops::trajectory::{EllipseHelix, Hover, Reference};
use flatloops::{DragModel, Vehicle};
use flatloops_sim::plant::rigid::{rigid_state, Actuation, PlantState, TruthPlant};
use nalgebra::{UnitQuaternion, Vector3};

const DT: f64 = 1e-3;
const HELIX_BOUND: f64 = 0.02;

/// The state that flies `r` exactly: R from the reference's thrust
/// direction and yaw (Lee's heading construction), ω its body rate.
fn on_reference(v: &Vehicle, drag: DragModel, r: &FlatReference) -> RigidState {
    let ff = attitude_feed_forward(r, v, Some(drag));
    let rot = nalgebra::Rotation3::from_matrix_unchecked(ff.rotation);
    RigidState {
        position: r.position.d[0],
        velocity: r.position.d[1],
        attitude: UnitQuaternion::from_rotation_matrix(&rot),
        omega: ff.omega,
    }
}

struct Case {
    vehicle: Vehicle,
    drag: DragModel,
    small: bool,
}

fn cases() -> [Case; 2] {
    [
        Case {
            vehicle: Vehicle::paper(),
            drag: DragModel::Position,
            small: false,
        },
        Case {
            vehicle: Vehicle::crazyflie(),
            drag: DragModel::Velocity,
            small: true,
        },
    ]
}

fn controllers(c: &Case) -> Vec<Box<dyn FlightController>> {
    let v = c.vehicle;
    let (pid, mut se3, mut bs) = if c.small {
        (
            PidSettings::crazyflie(),
            Se3Settings::crazyflie(),
            BacksteppingSettings::crazyflie(),
        )
    } else {
        (
            PidSettings::paper(),
            Se3Settings::paper(),
            BacksteppingSettings::paper(),
        )
    };
    pid.validate().unwrap();
    se3.drag = Some(c.drag);
    bs.drag = Some(c.drag);
    vec![
        Box::new(FlatnessController::new(v, c.drag, FlatnessSettings::for_vehicle(&v)).unwrap()),
        Box::new(PidController::new(v, pid).unwrap()),
        Box::new(Se3Controller::new(v, se3).unwrap()),
        Box::new(BacksteppingController::new(v, bs).unwrap()),
    ]
}

/// What a flight measured.
#[derive(Debug)]
struct Flown {
    max_err: f64,
    final_err: f64,
    final_speed_err: f64,
    max_tilt_err: f64,
}

fn fly(
    c: &Case,
    ctl: &mut dyn FlightController,
    reference: &dyn Fn(f64) -> FlatReference,
    x0: RigidState,
    t_end: f64,
) -> Flown {
    ctl.reset();
    let v = c.vehicle;
    let plant = TruthPlant::new(v, c.drag, Actuation::Wrench).expect("valid vehicle");
    let mut x = PlantState {
        rigid: x0,
        rotors: [0.0; 4],
    }
    .to_vector();
    let n = (t_end / DT).round() as usize;
    let mut out = Flown {
        max_err: 0.0,
        final_err: 0.0,
        final_speed_err: 0.0,
        max_tilt_err: 0.0,
    };
    for i in 0..n {
        let t = i as f64 * DT;
        let s = rigid_state(&x);
        let r = reference(t);
        let cmd = ctl.control(t, DT, &s, &r);
        let w = cmd.wrench;
        assert!(
            w.thrust.is_finite() && w.torque.iter().all(|c| c.is_finite()),
            "{}: non-finite command at t = {t}",
            ctl.name()
        );
        assert!(
            w.thrust > 0.0 && w.thrust <= 2.5 * v.mass * v.gravity,
            "{}: thrust {} at t = {t}",
            ctl.name(),
            w.thrust
        );
        let e = (s.position - r.position.d[0]).norm();
        out.max_err = out.max_err.max(e);
        out.final_err = e;
        out.final_speed_err = (s.velocity - r.position.d[1]).norm();
        let b3 = s.attitude.transform_vector(&Vector3::z());
        let b3r = attitude_feed_forward(&r, &v, Some(c.drag))
            .rotation
            .column(2)
            .into_owned();
        out.max_tilt_err = out.max_tilt_err.max(b3.dot(&b3r).clamp(-1.0, 1.0).acos());
        plant.step(&mut x, &w, t, DT);
        let qn = x.fixed_rows::<4>(6).norm();
        for k in 6..10 {
            x[k] /= qn;
        }
        assert!(
            x.iter().all(|c| c.is_finite()),
            "{}: non-finite state at t = {t}",
            ctl.name()
        );
    }
    out
}

fn hover_ref(p: [f64; 3]) -> impl Fn(f64) -> FlatReference {
    move |t| FlatReference {
        position: Hover { position: p }.jet(t),
        yaw: [0.0; 5],
    }
}

#[test]
fn hover_holds() {
    for c in cases() {
        let r = hover_ref([0.3, -0.2, 1.0]);
        let x0 = on_reference(&c.vehicle, c.drag, &r(0.0));
        for mut ctl in controllers(&c) {
            let f = fly(&c, ctl.as_mut(), &r, x0, 10.0);
            println!("hover {} m={}: {f:?}", ctl.name(), c.vehicle.mass);
            assert!(f.max_err < 0.01, "{}: {f:?}", ctl.name());
            assert!(f.max_tilt_err < 0.01, "{}: {f:?}", ctl.name());
        }
    }
}

#[test]
fn step_converges() {
    for c in cases() {
        let s = if c.small { 0.3 } else { 1.0 };
        let target = [s, -s, 0.5 * s];
        let r = hover_ref(target);
        let x0 = on_reference(&c.vehicle, c.drag, &hover_ref([0.0; 3])(0.0));
        let e0 = Vector3::from(target).norm();
        for mut ctl in controllers(&c) {
            let f = fly(&c, ctl.as_mut(), &r, x0, 15.0);
            println!("step {} m={}: {f:?}", ctl.name(), c.vehicle.mass);
            assert!(f.max_err <= 1.2 * e0, "{}: {f:?}", ctl.name());
            assert!(f.final_err < 0.01, "{}: {f:?}", ctl.name());
            assert!(f.final_speed_err < 0.01, "{}: {f:?}", ctl.name());
        }
    }
}

#[test]
fn helix_is_tracked() {
    for c in cases() {
        let h = if c.small {
            EllipseHelix {
                center: [0.0, 0.0],
                semi_axes: [0.5, 0.5],
                period: 5.0,
                phase: 0.0,
                climb_rate: 0.1,
                start_height: 0.5,
            }
        } else {
            EllipseHelix {
                center: [0.0, 0.0],
                semi_axes: [2.0, 2.0],
                period: 20.0,
                phase: 0.0,
                climb_rate: 0.1,
                start_height: 1.0,
            }
        };
        let r = move |t: f64| FlatReference {
            position: h.jet(t),
            yaw: [0.0; 5],
        };
        let x0 = on_reference(&c.vehicle, c.drag, &r(0.0));
        for mut ctl in controllers(&c) {
            let f = fly(&c, ctl.as_mut(), &r, x0, 20.0);
            println!("helix {} m={}: {f:?}", ctl.name(), c.vehicle.mass);
            assert!(f.max_err < HELIX_BOUND, "{}: {f:?}", ctl.name());
        }
    }
}
