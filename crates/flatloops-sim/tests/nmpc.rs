//! The NMPC controller on the truth plant.
//!
//! * With an exact model (the truth plant through its rotors, no lag, the
//!   nominal airframe) and the plant stepped once per plan step with the
//!   plan's rotor thrusts, the states the plan predicts are the plant's to
//!   round-off over the whole horizon: the prediction is the plant's own
//!   RK4 step with the quaternion renormalised, nothing else.
//! * Every plan of a flight that drives the rotors onto their bounds stays
//!   inside the box.
//! * From a cold start (the reference thrust everywhere) and from a warm
//!   start (the last plan, shifted) the solver reaches the same optimum to
//!   its tolerance.
//! * Settings that cannot be met give a reported status with a finite
//!   command: rotors capped at 1.1 hover shares under a vehicle 20 % heavier
//!   than the model (the box binds: limited, it sinks), and an
//!   iteration limit too small for the tolerance (not converged).

use flatloops::control::nmpc::{NmpcController, NmpcSettings};
use flatloops::control::settings::Settings;
use flatloops::control::{
    Fallback, FlatReference, FlightController, FlightLimits, RigidState, Status,
};
use flatloops::quadrotor::mixer::Airframe;
use flatloops::trajectory::{Hover, Reference};
use flatloops::{DragModel, Vehicle};
use flatloops_sim::plant::rigid::{rigid_state, Actuation, PlantState, PlantVector, TruthPlant};
use nalgebra::{UnitQuaternion, Vector3};

fn point(p: [f64; 3]) -> FlatReference {
    FlatReference {
        position: Hover { position: p }.jet(0.0),
        yaw: [0.3, 0.0, 0.0, 0.0, 0.0],
    }
}

fn hover_at(p: [f64; 3]) -> RigidState {
    RigidState {
        position: Vector3::from(p),
        velocity: Vector3::zeros(),
        attitude: UnitQuaternion::identity(),
        omega: Vector3::zeros(),
    }
}

/// The plant's state vector at `rigid`, no rotor thrust yet.
fn plant_state(rigid: RigidState) -> PlantVector {
    PlantState {
        rigid,
        rotors: [0.0; 4],
    }
    .to_vector()
}

fn cases() -> [(Vehicle, Airframe); 2] {
    [
        (Vehicle::paper(), Airframe::paper()),
        (Vehicle::crazyflie(), Airframe::crazyflie()),
    ]
}

fn plant(v: Vehicle, a: Airframe) -> TruthPlant {
    TruthPlant::new(
        v,
        DragModel::Velocity,
        Actuation::Rotors {
            airframe: a,
            motor_lag: false,
        },
    )
    .unwrap()
}

#[test]
fn the_plan_predicts_the_plant_to_round_off() {
    for (v, a) in cases() {
        let s = NmpcSettings::for_vehicle(&v);
        let mut c = NmpcController::new(v, DragModel::Velocity, s).unwrap();
        let x0 = hover_at([0.0, 0.0, 1.0]);
        let r = point([0.3, -0.2, 1.2]);
        c.control(0.0, s.period, &x0, &r);
        let predicted = c.predict(&x0);
        let p = plant(v, a);
        let mut x = plant_state(x0);
        let mut worst: f64 = 0.0;
        for (k, f) in c.plan().enumerate() {
            let w = c.model().wrench(&f);
            let wrench = flatloops::control::Wrench {
                thrust: w[0],
                torque: Vector3::new(w[1], w[2], w[3]),
            };
            let act = p.step(&mut x, &wrench, k as f64 * s.period, s.period);
            assert!(
                !act.saturated.iter().any(|&b| b),
                "rotor saturated at step {k}"
            );
            let xp = &predicted[k + 1];
            for i in 0..13 {
                let scale = 1.0 + xp[i].abs();
                worst = worst.max((x[i] - xp[i]).abs() / scale);
            }
        }
        println!(
            "m = {}: plan vs plant over {} steps: {worst:e}",
            v.mass, s.horizon
        );
        assert!(worst < 1e-12, "{worst:e}");
        // The move is a real one: the plan goes somewhere.
        let end = predicted.last().unwrap();
        assert!((end.fixed_rows::<3>(0) - x0.position).norm() > 1e-3);
    }
}

#[test]
fn plans_stay_inside_the_rotor_box() {
    for (v, a) in cases() {
        let s = NmpcSettings {
            w_position: [2000.0; 3],
            w_tilt_limit: 0.0,
            ..NmpcSettings::for_vehicle(&v)
        };
        let mut c = NmpcController::new(v, DragModel::Velocity, s).unwrap();
        let p = plant(v, a);
        let r = point([3.0, -2.0, 3.0]);
        let mut x = plant_state(hover_at([0.0, 0.0, 1.0]));
        let share = 0.25 * v.mass * v.gravity;
        let (lo, hi) = (
            s.limits.thrust_min_ratio * share,
            s.limits.thrust_max_ratio * share,
        );
        let mut at_bound = 0;
        let dt = 1e-3;
        for i in 0..3000 {
            let t = i as f64 * dt;
            let cmd = c.control(t, dt, &rigid_state(&x), &r);
            if i % 20 == 0 {
                for f in c.plan() {
                    for &fi in f.iter() {
                        let tol = 1e-12 * hi;
                        assert!(
                            fi >= lo - tol && fi <= hi + tol,
                            "{fi} outside [{lo}, {hi}]"
                        );
                        at_bound += usize::from(fi <= lo + tol || fi >= hi - tol);
                    }
                }
            }
            assert!(cmd.wrench.thrust.is_finite());
            p.step(&mut x, &cmd.wrench, t, dt);
        }
        println!("m = {}: {at_bound} plan entries on a bound", v.mass);
        assert!(at_bound > 0, "the box never bound: the test tests nothing");
    }
}

#[test]
fn cold_and_warm_starts_reach_the_same_optimum() {
    for (v, a) in cases() {
        // Without the tilt penalty, whose kink at the limit (C¹, not C²)
        // slows PANOC from far away.
        let s = NmpcSettings {
            tolerance: 1e-7,
            max_iterations: 5000,
            w_tilt_limit: 0.0,
            ..NmpcSettings::for_vehicle(&v)
        };
        let mut warm = NmpcController::new(v, DragModel::Velocity, s).unwrap();
        let p = plant(v, a);
        let r = point([1.0, 0.5, 1.5]);
        let mut x = plant_state(hover_at([0.0, 0.0, 1.0]));
        let dt = 1e-3;
        let mut t = 0.0;
        for _ in 0..300 {
            let cmd = warm.control(t, dt, &rigid_state(&x), &r);
            p.step(&mut x, &cmd.wrench, t, dt);
            t += dt;
        }
        // One more solve, warm, and the same from cold.
        let xs = rigid_state(&x);
        let t = warm.stats().solves as f64 * s.period;
        let mut cold = warm;
        cold.reset();
        warm.control(t, dt, &xs, &r);
        cold.control(t, dt, &xs, &r);
        let (w, c) = (*warm.last_solve(), *cold.last_solve());
        println!(
            "m = {}: warm {} iterations, cost {:e}; cold {} iterations, cost {:e}",
            v.mass, w.iterations, w.cost, c.iterations, c.cost
        );
        assert!(w.converged && c.converged, "{w:?} {c:?}");
        assert!(
            (w.cost - c.cost).abs() <= 1e-6 * w.cost.abs().max(1e-12),
            "{w:?} {c:?}"
        );
        let share = 0.25 * v.mass * v.gravity;
        let first_w = warm.plan().next().unwrap();
        let first_c = cold.plan().next().unwrap();
        assert!(
            (first_w - first_c).amax() < 1e-3 * share,
            "{first_w} {first_c}"
        );
    }
}

#[test]
fn settings_that_cannot_be_met_are_reported_never_nan() {
    for (v, a) in cases() {
        // Rotors that cannot hold a vehicle 20 % heavier than the model: the
        // box binds, the vehicle sinks.
        let weak = NmpcSettings {
            limits: FlightLimits {
                thrust_max_ratio: 1.1,
                ..NmpcSettings::for_vehicle(&v).limits
            },
            ..NmpcSettings::for_vehicle(&v)
        };
        // Too few iterations for the tolerance.
        let short = NmpcSettings {
            tolerance: 1e-12,
            max_iterations: 1,
            ..NmpcSettings::for_vehicle(&v)
        };
        for (s, what) in [(weak, "weak"), (short, "short")] {
            assert!(s.validate().is_ok());
            let mut c = NmpcController::new(v, DragModel::Velocity, s).unwrap();
            let heavy = Vehicle {
                mass: 1.2 * v.mass,
                ..v
            };
            let p = plant(if what == "weak" { heavy } else { v }, a);
            let r = point([0.0, 0.0, 1.0]);
            let mut x = plant_state(hover_at([0.0, 0.0, 1.0]));
            let dt = 1e-3;
            let mut seen = 0;
            let steps = 1000;
            for i in 0..steps {
                let t = i as f64 * dt;
                let cmd = c.control(t, dt, &rigid_state(&x), &r);
                let w = cmd.wrench;
                assert!(w.thrust.is_finite() && w.torque.iter().all(|u| u.is_finite()));
                match (what, cmd.status) {
                    ("weak", Status::Limited(l)) => seen += usize::from(l.thrust),
                    ("weak", Status::Nominal) => {}
                    (
                        "short",
                        Status::Fallback {
                            reason: Fallback::NotConverged,
                            ..
                        },
                    ) => seen += 1,
                    (_, st) => panic!("{what}: status {st:?} at t = {t}"),
                }
                p.step(&mut x, &w, t, dt);
            }
            if what == "weak" {
                // With at most (1.1/1.2 − 1) g it sinks at least 0.4 m in 1 s.
                assert!(seen > steps / 2, "{what}: {seen} limited of {steps}");
                assert!(rigid_state(&x).position[2] < 0.8, "{what}: did not sink");
            } else {
                assert_eq!(seen, steps, "{what}");
            }
            println!(
                "m = {}, {what}: {} solves, {} not converged",
                v.mass,
                c.stats().solves,
                c.stats().not_converged
            );
        }
    }
}
