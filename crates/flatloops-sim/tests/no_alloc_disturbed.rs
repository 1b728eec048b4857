//! A disturbed flight (Dryden wind, a gust, sensor noise at 100 Hz, a
//! control delay, a rotor fault, the H∞ KF in the loop; or the DKF with
//! disturbance states, compensated by the flatness controller; or the EKF
//! and the DKF on the vehicle's sensors, compensated) allocates only while
//! it is set up (the sample log, the delay line, the gust list): a 1 s and
//! a 3 s flight allocate the same number of times, so the per-step loop
//! allocates nothing.

use flatloops_sim::disturb::Feedback;
use flatloops_sim::estimate::EstimatorSettings;

mod counting;

#[test]
fn disturbed_flight_allocates_only_at_setup() {
    allocations_do_not_grow(Feedback::Hinf, EstimatorSettings::default(), false, false);
}

fn with_disturbance_states() -> EstimatorSettings {
    EstimatorSettings {
        disturbance: Some(flatloops_sim::estimate::disturbance::DisturbanceStates::default()),
        ..EstimatorSettings::default()
    }
}

#[test]
fn dkf_flight_with_compensation_allocates_only_at_setup() {
    allocations_do_not_grow(Feedback::Dkf, with_disturbance_states(), true, false);
}

#[test]
fn flights_on_the_vehicle_sensors_allocate_only_at_setup() {
    for feedback in [Feedback::Ekf, Feedback::Dkf] {
        allocations_do_not_grow(feedback, with_disturbance_states(), true, true);
    }
}

/// Flies 1 s and 3 s with `feedback` on the filter `estimator`, the flatness
/// controller compensating the estimate if `compensate`, on the vehicle's
/// sensors (`paper` preset) if `suite`, else on the Euler-rate sensor.
fn allocations_do_not_grow(
    feedback: Feedback,
    estimator: EstimatorSettings,
    compensate: bool,
    suite: bool,
) {
    use flatloops::control::flatness::{FlatnessController, FlatnessSettings};
    use flatloops::quadrotor::mixer::Airframe;
    use flatloops::trajectory::{Path, Signal};
    use flatloops::{DragModel, Vehicle};
    use flatloops_sim::disturb::{fly_disturbed, DisturbSettings, RotorFault};
    use flatloops_sim::plant::{Actuation, FlatTrajectory, RunSettings, TruthPlant};
    use flatloops_sim::sensors::suite::SensorSuite;
    use flatloops_sim::sensors::SensorSettings;
    use flatloops_sim::wind::{DrydenSettings, Gust, WindSettings};

    let v = Vehicle::paper();
    let actuation = Actuation::Rotors {
        airframe: Airframe::paper(),
        motor_lag: true,
    };
    let plant = TruthPlant::new(v, DragModel::Velocity, actuation).unwrap();
    let r = FlatTrajectory {
        path: Path::Helix(flatloops_sim::bench::circle_helix()),
        yaw: Signal::Constant { value: 0.0 },
    };
    let d = DisturbSettings {
        seed: 3,
        feedback,
        estimator,
        sensors: SensorSettings {
            rate_hz: Some(100.0),
            delay_steps: 2,
            suite: suite.then(SensorSuite::default),
            ..SensorSettings::noisy(0.02, 0.005, 0.01)
        },
        wind: WindSettings {
            constant: [2.0, 0.0, 0.0],
            gusts: vec![Gust {
                start: 0.5,
                duration: 0.5,
                amplitude: [0.0, 1.0, 0.0],
            }],
            dryden: Some(DrydenSettings {
                altitude: 10.0,
                w20: 5.0,
                airspeed: 2.0,
                heading: 0.0,
            }),
        },
        rotor_fault: Some(RotorFault {
            rotor: 3,
            fraction: 0.1,
            time: 0.5,
        }),
    };
    let x0 = plant.initial_state(&r.at(0.0));
    let count = |duration: f64| {
        let settings = RunSettings {
            duration,
            log_every: 1_000_000,
            ..RunSettings::default()
        };
        let mut fs = FlatnessSettings::for_vehicle(&v);
        fs.rejection.compensate = compensate;
        let mut ctl = FlatnessController::new(v, DragModel::Velocity, fs).unwrap();
        let (f, n) = counting::allocations(|| {
            fly_disturbed(&plant, &v, &mut ctl, &|t| r.at(t), &x0, &settings, &d).unwrap()
        });
        assert!(f.outcome.is_completed());
        n
    };
    let short = count(1.0);
    let long = count(3.0);
    assert!(short > 0);
    assert_eq!(short, long, "allocations grow with the flight's length");
}
