//! One contract, every four-input flight controller.
//!
//! Every controller of the registry (`ControllerSettings::all_for_vehicle`,
//! so a controller added to the registry is checked here with nothing else
//! to write), with its default settings for the vehicle, is flown through
//! the same checks on the paper's 40 kg vehicle and on the Crazyflie, with
//! the plant's parameters equal to the controller's model (no mismatch), the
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
//!   finite, and the thrust lies in (0, 2.5 m g];
//! * **reset forgets** — a flight, `reset`, and the same flight again give
//!   the same bits (every command and state), and so does a fresh
//!   controller;
//! * **random inputs** — for 10⁴ random states and references (positions
//!   to ±50 m, speeds to ±30 m/s, any attitude, a quarter of them 10⁻³ to
//!   10⁻⁹ rad from the Euler-angle singularity, body rates to ±30 rad/s,
//!   reference derivatives up to snap), each on one of the two vehicles,
//!   every command is finite with its thrust in (0, 2.5 m g], whatever its
//!   status; a non-finite state, reference position or yaw gives a finite
//!   command reported as a fallback (a non-finite reference jerk a finite
//!   command: not every law reads it);
//! * **continuous-time rule** — the flight loop's continuous mode calls the
//!   controller at every RK4 stage with `dt = 0` after the first stage of a
//!   step: after a held flight, calls with `dt = 0` at other states leave
//!   the next command with `dt > 0` the same to the bit, and repeating a
//!   `dt = 0` call gives the same command.
//!
//! The plant is the truth plant `flatloops_sim::plant::rigid::TruthPlant`
//! with the wrench acting exactly: `ṗ = v`, `m v̇ = U1 R e3 − m g e3 + A`,
//! `q̇ = ½ q ⊗ (0, ω)`, `J ω̇ = τ − ω × Jω`, with the paper's position drag
//! `A = −K p` on the paper vehicle and velocity drag `A = −K v` on the
//! Crazyflie; the quaternion is renormalised after every step.

mod common;

use common::on_reference;
use flatloops::control::baseline::attitude_feed_forward;
use flatloops::control::{
    AnyController, ControllerSettings, Fallback, FlatReference, FlightController, RigidState,
    Status, CONTROLLER_NAMES,
};
use flatloops::trajectory::{EllipseHelix, Hover, Jet, Reference};
use flatloops::{DragModel, Vehicle};
use flatloops_sim::plant::rigid::{rigid_state, Actuation, PlantState, TruthPlant};
use nalgebra::{Quaternion, UnitQuaternion, Vector3};
use proptest::prelude::*;

const DT: f64 = 1e-3;
const HELIX_BOUND: f64 = 0.02;

#[derive(Clone, Copy)]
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

/// Every controller of the registry with its defaults for the case's vehicle.
fn controllers(c: &Case) -> Vec<AnyController> {
    ControllerSettings::all_for_vehicle(&c.vehicle)
        .iter()
        .map(|s| {
            s.build(c.vehicle, c.drag)
                .unwrap_or_else(|e| panic!("{}: {e}", s.name()))
        })
        .collect()
}

#[test]
fn the_registry_is_iterated() {
    for c in cases() {
        let names: Vec<_> = controllers(&c).iter().map(|k| k.name()).collect();
        assert_eq!(names, CONTROLLER_NAMES);
    }
}

/// What a flight measured.
#[derive(Debug)]
struct Flown {
    max_err: f64,
    final_err: f64,
    final_speed_err: f64,
    max_tilt_err: f64,
    /// Every command's and state's bits, folded (FNV-1a).
    bits: u64,
}

fn fold(h: &mut u64, v: f64) {
    for b in v.to_bits().to_le_bytes() {
        *h = (*h ^ u64::from(b)).wrapping_mul(0x0100_0000_01b3);
    }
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
        bits: 0xcbf2_9ce4_8422_2325,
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
        assert_eq!(cmd.status.fallback(), None, "{}: at t = {t}", ctl.name());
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
        for u in [w.thrust, w.torque[0], w.torque[1], w.torque[2]] {
            fold(&mut out.bits, u);
        }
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
        for &c in x.iter() {
            fold(&mut out.bits, c);
        }
    }
    out
}

fn hover_ref(p: [f64; 3]) -> impl Fn(f64) -> FlatReference {
    move |t| FlatReference {
        position: Hover { position: p }.jet(t),
        yaw: [0.0; 5],
    }
}

fn helix(c: &Case) -> EllipseHelix {
    // Radius, period and start height.
    let (a, period, z0) = if c.small {
        (0.5, 5.0, 0.5)
    } else {
        (2.0, 20.0, 1.0)
    };
    EllipseHelix::circle(a, period, 0.1, z0)
}

fn helix_ref(c: &Case) -> impl Fn(f64) -> FlatReference {
    let h = helix(c);
    move |t: f64| FlatReference {
        position: h.jet(t),
        yaw: [0.0; 5],
    }
}

#[test]
fn hover_holds() {
    for c in cases() {
        let r = hover_ref([0.3, -0.2, 1.0]);
        let x0 = on_reference(&c.vehicle, c.drag, &r(0.0));
        for mut ctl in controllers(&c) {
            let f = fly(&c, &mut ctl, &r, x0, 10.0);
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
            let f = fly(&c, &mut ctl, &r, x0, 15.0);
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
        let r = helix_ref(&c);
        let x0 = on_reference(&c.vehicle, c.drag, &r(0.0));
        for mut ctl in controllers(&c) {
            let f = fly(&c, &mut ctl, &r, x0, 20.0);
            println!("helix {} m={}: {f:?}", ctl.name(), c.vehicle.mass);
            assert!(f.max_err < HELIX_BOUND, "{}: {f:?}", ctl.name());
        }
    }
}

/// The helix from 5 cm off, so that integrators and filters fill up.
fn offset_start(c: &Case, r: &dyn Fn(f64) -> FlatReference) -> RigidState {
    let mut x0 = on_reference(&c.vehicle, c.drag, &r(0.0));
    x0.position += Vector3::new(0.05, -0.03, 0.02);
    x0
}

#[test]
fn reset_then_the_same_flight_gives_the_same_bits() {
    for c in cases() {
        let r = helix_ref(&c);
        let x0 = offset_start(&c, &r);
        for (mut ctl, mut fresh) in controllers(&c).into_iter().zip(controllers(&c)) {
            let a = fly(&c, &mut ctl, &r, x0, 2.0);
            // `fly` resets first: the second flight starts from the memory
            // the first one left.
            let b = fly(&c, &mut ctl, &r, x0, 2.0);
            let f = fly(&c, &mut fresh, &r, x0, 2.0);
            assert_eq!(a.bits, b.bits, "{}: reset did not forget", ctl.name());
            assert_eq!(a.bits, f.bits, "{}: differs from a fresh one", ctl.name());
        }
    }
}

fn same_bits(a: &flatloops::control::Command, b: &flatloops::control::Command) -> bool {
    let w = |c: &flatloops::control::Command| {
        [
            c.wrench.thrust,
            c.wrench.torque[0],
            c.wrench.torque[1],
            c.wrench.torque[2],
        ]
        .map(f64::to_bits)
    };
    w(a) == w(b) && a.status == b.status
}

#[test]
fn calls_with_zero_dt_leave_the_memory_as_it_was() {
    for c in cases() {
        let r = helix_ref(&c);
        let x0 = offset_start(&c, &r);
        let plant = TruthPlant::new(c.vehicle, c.drag, Actuation::Wrench).unwrap();
        for mut ctl in controllers(&c) {
            // A held flight of 0.5 s.
            let mut x = PlantState {
                rigid: x0,
                rotors: [0.0; 4],
            }
            .to_vector();
            let mut t = 0.0;
            for _ in 0..500 {
                let cmd = ctl.control(t, DT, &rigid_state(&x), &r(t));
                plant.step(&mut x, &cmd.wrench, t, DT);
                t += DT;
            }
            let s = rigid_state(&x);
            let mut staged = ctl;
            // The three inner RK4 stages: other times, other states.
            let first = staged.control(t, 0.0, &s, &r(t));
            for k in 1..4 {
                let h = 0.5 * DT * f64::from(k);
                let mut y = s;
                y.position += y.velocity * h;
                y.omega *= 1.0 + h;
                staged.control(t + h, 0.0, &y, &r(t + h));
            }
            let again = staged.control(t, 0.0, &s, &r(t));
            assert!(same_bits(&first, &again), "{}: dt = 0 moved", ctl.name());
            let plain = ctl.control(t + DT, DT, &s, &r(t + DT));
            let after = staged.control(t + DT, DT, &s, &r(t + DT));
            assert!(
                same_bits(&plain, &after),
                "{}: calls with dt = 0 changed the next command: {plain:?} vs {after:?}",
                ctl.name()
            );
        }
    }
}

#[test]
fn non_finite_inputs_give_a_finite_reported_fallback() {
    for c in cases() {
        let r = helix_ref(&c)(1.0);
        let x = on_reference(&c.vehicle, c.drag, &r);
        let nan = f64::NAN;
        let mut bad_states = [x; 4];
        bad_states[0].position[1] = nan;
        bad_states[1].velocity[2] = f64::INFINITY;
        bad_states[2].attitude = UnitQuaternion::new_unchecked(Quaternion::new(nan, 0.0, 0.0, 0.0));
        bad_states[3].omega[0] = nan;
        let mut bad_refs = [r; 3];
        bad_refs[0].position.d[0][0] = nan;
        bad_refs[1].yaw[0] = nan;
        // The jerk: not every law reads it, so only finiteness is asked.
        bad_refs[2].position.d[3][2] = nan;
        let inputs = bad_states
            .iter()
            .map(|s| (*s, r, true))
            .chain(bad_refs.iter().enumerate().map(|(i, q)| (x, *q, i < 2)));
        for (s, q, read_by_all) in inputs {
            for mut ctl in controllers(&c) {
                let cmd = ctl.control(1.0, DT, &s, &q);
                let w = cmd.wrench;
                assert!(
                    w.thrust.is_finite() && w.torque.iter().all(|v| v.is_finite()),
                    "{}: {cmd:?} for {s:?}, {q:?}",
                    ctl.name()
                );
                if !read_by_all {
                    continue;
                }
                assert_eq!(
                    cmd.status.fallback(),
                    Some(Fallback::NonFinite),
                    "{}: {cmd:?} for {s:?}, {q:?}",
                    ctl.name()
                );
            }
        }
    }
}

/// A random state and reference.
fn inputs() -> impl Strategy<Value = (bool, RigidState, FlatReference, f64)> {
    let v3 = |a: f64| prop::array::uniform3(-a..a).prop_map(Vector3::from);
    let attitude = prop_oneof![
        3 => (prop::array::uniform4(-1.0..1.0f64)).prop_filter_map("unit", |q| {
            let q = Quaternion::new(q[0], q[1], q[2], q[3]);
            (q.norm() > 1e-3).then(|| UnitQuaternion::from_quaternion(q))
        }),
        // 10⁻³ to 10⁻⁹ rad from θ = ±90° (singular below about 10⁻⁶).
        1 => (-3.2..3.2f64, -9.0..-3.0f64, -3.2..3.2f64, any::<bool>(), any::<bool>())
            .prop_map(|(r, k, y, up, above)| {
                let d = if above { 1.0 } else { -1.0 } * 10f64.powf(k);
                let p = if up { 1.0 } else { -1.0 } * (std::f64::consts::FRAC_PI_2 - d);
                UnitQuaternion::from_euler_angles(r, p, y)
            }),
    ];
    let state = (v3(50.0), v3(30.0), attitude, v3(30.0)).prop_map(|(p, v, q, w)| RigidState {
        position: p,
        velocity: v,
        attitude: q,
        omega: w,
    });
    let reference = (
        (v3(50.0), v3(30.0), v3(30.0), v3(100.0), v3(300.0)),
        prop::array::uniform5(-10.0..10.0f64),
    )
        .prop_map(|((p0, p1, p2, p3, p4), yaw)| FlatReference {
            position: Jet {
                d: [p0, p1, p2, p3, p4],
            },
            yaw,
        });
    let dt = prop_oneof![Just(0.0), Just(DT), 1e-4..2e-2f64];
    (any::<bool>(), state, reference, dt)
}

proptest! {
    // 10⁴ cases, each through every controller: 10⁴ per controller.
    #![proptest_config(ProptestConfig { cases: 10_000, failure_persistence: None, ..ProptestConfig::default() })]

    #[test]
    fn random_states_give_finite_commands((small, x, r, dt) in inputs()) {
        let c = cases()[usize::from(small)];
        let v = c.vehicle;
        for mut ctl in controllers(&c) {
            for t in [0.0, dt] {
                let cmd = ctl.control(t, dt, &x, &r);
                let w = cmd.wrench;
                prop_assert!(
                    w.thrust.is_finite() && w.torque.iter().all(|u| u.is_finite()),
                    "{}: {:?} at {:?}, {:?}", ctl.name(), cmd, x, r
                );
                prop_assert!(
                    w.thrust > 0.0 && w.thrust <= 2.5 * v.mass * v.gravity,
                    "{}: thrust {} ({:?})", ctl.name(), w.thrust, cmd.status
                );
                if let Status::Fallback { reason, .. } = cmd.status {
                    // Finite inputs: only the attitude can be the reason, or
                    // an optimiser stopped at its iteration limit (whose
                    // command is still checked above).
                    prop_assert!(
                        matches!(reason, Fallback::SingularAttitude | Fallback::NotConverged),
                        "{}: {:?}", ctl.name(), reason
                    );
                }
            }
        }
    }
}
