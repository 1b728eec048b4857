//! Issue 8: the flatness controller's thrust limits were in newtons (a
//! default of 40 N, the paper vehicle's 0.1·m·g) while the baselines' were
//! multiples of the weight, so `FlatnessController::new(Vehicle::crazyflie(),
//! …, FlatnessSettings::default())` was accepted and let a 0.027 kg vehicle
//! ask for 40 N (150 times its weight). Every limit is now a multiple of the
//! weight of the controller's own vehicle: with the default settings a
//! Crazyflie asking for far too much gets exactly 2·m·g.

use flatloops::control::flatness::{FlatnessController, FlatnessSettings};
use flatloops::control::{ControllerSettings, FlatReference, FlightController, RigidState};
use flatloops::trajectory::Jet;
use flatloops::{DragModel, Vehicle};
use nalgebra::{UnitQuaternion, Vector3};

/// Level, 100 m below the reference and falling at 50 m/s: every law asks
/// for far more than the thrust limit (sliding mode's switching term alone
/// is bounded by K, its −λė term is not).
fn far_below() -> (RigidState, FlatReference) {
    let x = RigidState {
        position: Vector3::zeros(),
        velocity: Vector3::new(0.0, 0.0, -50.0),
        attitude: UnitQuaternion::identity(),
        omega: Vector3::zeros(),
    };
    let r = FlatReference {
        position: Jet::constant(Vector3::new(0.0, 0.0, 100.0)),
        yaw: [0.0; 5],
    };
    (x, r)
}

#[test]
fn crazyflie_with_default_flatness_settings_gets_twice_its_weight() {
    let v = Vehicle::crazyflie();
    let mut ctl =
        FlatnessController::new(v, DragModel::Velocity, FlatnessSettings::default()).unwrap();
    let (x, r) = far_below();
    let cmd = ctl.control(0.0, 1e-3, &x, &r);
    let weight = v.mass * v.gravity;
    assert_eq!(cmd.wrench.thrust, 2.0 * weight, "{} N", cmd.wrench.thrust);
}

#[test]
fn every_controller_limits_the_thrust_to_its_vehicle_weight() {
    for v in [Vehicle::paper(), Vehicle::crazyflie()] {
        let weight = v.mass * v.gravity;
        for s in ControllerSettings::all_for_vehicle(&v) {
            for default in [
                s,
                ControllerSettings::for_vehicle(s.name(), &Vehicle::paper()).unwrap(),
            ] {
                let mut ctl = default.build(v, DragModel::Velocity).unwrap();
                let (x, r) = far_below();
                let cmd = ctl.control(0.0, 1e-3, &x, &r);
                let t = cmd.wrench.thrust;
                // NMPC's limit is its rotor box, per rotor in multiples of
                // the weight's share m g / 4: all four at the top.
                let limit = match default {
                    #[cfg(feature = "nmpc")]
                    ControllerSettings::Nmpc(n) => n.limits.thrust_max_ratio * weight,
                    _ => 2.0 * weight,
                };
                assert!(
                    (t - limit).abs() <= 1e-12 * weight,
                    "{}: {t} N for m g = {weight} N",
                    ctl.name()
                );
                assert!(cmd.limited().thrust, "{}: {:?}", ctl.name(), cmd.status);
            }
        }
    }
}
