//! The hand-set defaults of every controller fly both presets through their
//! rotors, with and without a first-order motor lag: the airframe's own
//! time constant, and for the Crazyflie also RotorPy's 72 ms
//! (`rotorpy/vehicles/crazyflie_params.py`, `tau_m = 0.072`).
//!
//! Each flight starts 0.77 m off the helix; the error measured is the RMS
//! over the second half, once the start is forgotten.

use flatloops::control::baseline::attitude_feed_forward;
use flatloops::control::se3::Se3Settings;
use flatloops::control::{ControllerSettings, FlatReference, FlightController, RigidState};
use flatloops::quadrotor::mixer::Airframe;
use flatloops::trajectory::{EllipseHelix, Reference};
use flatloops::{DragModel, Vehicle};
use flatloops_sim::plant::rigid::{rigid_state, Actuation, PlantState, TruthPlant};
use nalgebra::UnitQuaternion;

const DT: f64 = 1e-3;

/// Flies `ctl` on a helix of radius `a` and period `period` from the
/// reference's state moved by (0.5, −0.5, 0.3) m, through the rotors of `airframe` (with its lag if
/// `lag`); the position RMSE over the second half of `t_end`, or infinity if the flight left
/// the finite numbers.
fn rmse(
    v: Vehicle,
    airframe: Airframe,
    lag: bool,
    ctl: &mut dyn FlightController,
    (a, period): (f64, f64),
    t_end: f64,
) -> f64 {
    let drag = DragModel::Velocity;
    let helix = EllipseHelix::circle(a, period, 0.1, 1.0);
    let r = |t: f64| FlatReference {
        position: helix.jet(t),
        yaw: [0.0; 5],
    };
    let ff = attitude_feed_forward(&r(0.0), &v, Some(drag));
    let x0 = RigidState {
        position: r(0.0).position.d[0] + nalgebra::Vector3::new(0.5, -0.5, 0.3),
        velocity: r(0.0).position.d[1],
        attitude: UnitQuaternion::from_rotation_matrix(
            &nalgebra::Rotation3::from_matrix_unchecked(ff.rotation),
        ),
        omega: ff.omega,
    };
    let plant = TruthPlant::new(
        v,
        drag,
        Actuation::Rotors {
            airframe,
            motor_lag: lag,
        },
    )
    .unwrap();
    let mut x = PlantState {
        rigid: x0,
        rotors: [0.25 * v.mass * v.gravity; 4],
    }
    .to_vector();
    ctl.reset();
    let n = (t_end / DT).round() as usize;
    let mut sq = 0.0;
    for i in 0..n {
        let t = i as f64 * DT;
        let s = rigid_state(&x);
        if !s.is_finite() || (s.position - r(t).position.d[0]).norm() > 100.0 {
            return f64::INFINITY;
        }
        if t >= 0.5 * t_end {
            sq += (s.position - r(t).position.d[0]).norm_squared();
        }
        let cmd = ctl.control(t, DT, &s, &r(t));
        plant.step(&mut x, &cmd.wrench, t, DT);
    }
    (sq / (n - n / 2) as f64).sqrt()
}

/// The cases: (preset vehicle, airframe with the lag's time constant,
/// helix radius and period).
fn cases() -> Vec<(&'static str, Vehicle, Airframe, (f64, f64))> {
    let cf = Airframe::crazyflie();
    vec![
        ("paper", Vehicle::paper(), Airframe::paper(), (2.0, 20.0)),
        ("crazyflie", Vehicle::crazyflie(), cf, (1.0, 10.0)),
        (
            "crazyflie, 72 ms",
            Vehicle::crazyflie(),
            Airframe {
                motor_time_constant: 0.072,
                ..cf
            },
            (1.0, 10.0),
        ),
    ]
}

#[test]
fn se3_defaults_track_with_and_without_motor_lag() {
    for (name, v, airframe, helix) in cases() {
        for lag in [false, true] {
            let mut c = ControllerSettings::Se3(Se3Settings::for_vehicle(&v))
                .build(v, DragModel::Velocity)
                .unwrap();
            let e = rmse(v, airframe, lag, &mut c, helix, 20.0);
            println!("se3 on {name}, lag {lag}: RMSE {e:.4} m");
            assert!(e < 0.05, "se3 on {name}, lag {lag}: RMSE {e} m");
        }
    }
}

/// Both of RotorPy's attitude gain sets, 3.0.0's Crazyflie (310, 57) and
/// 2.x's (544, 46.64), track a 1 m helix flown in 3 s behind a 72 ms lag.
#[test]
fn rotorpy_attitude_gains_track_behind_a_72_ms_lag() {
    let (_, v, airframe, _) = cases().remove(2);
    for (kr, kw) in [(310.0, 57.0), (544.0, 46.64)] {
        let s = Se3Settings {
            kr: [kr; 3],
            kw: [kw; 3],
            ..Se3Settings::for_vehicle(&v)
        };
        let mut c = ControllerSettings::Se3(s)
            .build(v, DragModel::Velocity)
            .unwrap();
        let e = rmse(v, airframe, true, &mut c, (1.0, 3.0), 20.0);
        println!("se3 k_R = {kr}, k_W = {kw}, 1 m in 3 s behind 72 ms: RMSE {e:e} m");
        assert!(e < 0.01, "{kr} {kw}: {e}");
    }
}

/// Every controller's defaults, for the record (and each must at least
/// stay finite and near the path without lag).
#[test]
fn every_default_through_the_rotors() {
    for (name, v, airframe, helix) in cases() {
        for lag in [false, true] {
            for s in ControllerSettings::all_for_vehicle(&v) {
                let mut c = s.build(v, DragModel::Velocity).unwrap();
                let e = rmse(v, airframe, lag, &mut c, helix, 20.0);
                println!("{} on {name}, lag {lag}: RMSE {e:.4} m", s.name());
                if !lag {
                    assert!(e < 0.1, "{} on {name}: RMSE {e} m", s.name());
                }
            }
        }
    }
}
