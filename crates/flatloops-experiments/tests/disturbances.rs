//! Disturbances, faults and estimate feedback in realizable flights
//! ([`flatloops_sim::disturb::fly_disturbed`]).
//!
//! * **Wind.** With the velocity drag model the wind adds the force `K w`, so
//!   a body held at hover thrust (U1 = m g, no torque) in a constant wind
//!   obeys `m v̇ = −K(v − w)`: from rest, `v(t) = w (1 − e^{−k t/m})` and
//!   `p(t) = p₀ + w (t − (m/k)(1 − e^{−k t/m}))` per axis. RK4 at 1 ms
//!   reproduces it to ~1e-12.
//! * **Rotor fault.** With hover thrust split evenly (f = m g/4 per rotor)
//!   and rotor i losing a fraction p, the produced collective thrust is
//!   `m g (1 − p/4)`, exactly from the first step starting at `t ≥ t_f`.
//! * **Delay.** An open-loop controller whose command depends only on time:
//!   with a delay of N control steps, the command applied at step k is the
//!   undelayed one of step k − N, bit for bit (the hover wrench before).
//! * **Seeds.** Same seed, same bits; another seed, other bits.
//! * **Estimates.** With no noise the EKF-fed flight is the true-state flight
//!   to within a small bound; with noise the EKF- and H∞-fed flights stay
//!   finite and their position error stays below a stated bound.

mod common;

use common::{assert_compare_fields, invalid_compare_field};
use flatloops::control::flatness::{FlatnessController, FlatnessSettings};
use flatloops::control::pid::{PidController, PidSettings};
use flatloops::control::{Command, FlatReference, FlightController, RigidState, Wrench};
use flatloops::quadrotor::mixer::Airframe;
use flatloops::trajectory::{Hover, Path, Signal};
use flatloops::{DragModel, Vehicle};
use flatloops_experiments::compare::{run_compare, CompareError, CompareSpec, NOISE_SPEC};
use flatloops_sim::disturb::{
    fly_disturbed, paper_state, rigid_from_paper, DisturbSettings, Feedback, RotorFault,
};
use flatloops_sim::estimate::EstimatorSettings;
use flatloops_sim::plant::realizable::{fly, Flight, RunSettings};
use flatloops_sim::plant::{Actuation, FlatTrajectory, TruthPlant};
use flatloops_sim::sensors::SensorSettings;
use flatloops_sim::wind::{DrydenSettings, Gust, WindSettings};
use nalgebra::{UnitQuaternion, Vector3};

/// Edits of the noise spec and the fields they are refused for.
const CASES: &str = include_str!("cases/disturbances.toml");

/// A controller that ignores the state: thrust `m g + a sin(ω t)`, a small
/// roll torque `b cos(ω t)`.
struct OpenLoop {
    hover: f64,
    a: f64,
    b: f64,
}

impl OpenLoop {
    /// Hover thrust alone: no modulation, no torque.
    fn holding(hover: f64) -> Self {
        Self {
            hover,
            a: 0.0,
            b: 0.0,
        }
    }
}

impl FlightController for OpenLoop {
    fn name(&self) -> &'static str {
        "open-loop"
    }
    fn reset(&mut self) {}
    fn control(&mut self, t: f64, _dt: f64, _x: &RigidState, _r: &FlatReference) -> Command {
        Command {
            wrench: Wrench {
                thrust: self.hover + self.a * (7.0 * t).sin(),
                torque: Vector3::new(self.b * (7.0 * t).cos(), 0.0, 0.0),
            },
            ..Command::default()
        }
    }
}

fn hover_ref() -> FlatTrajectory {
    FlatTrajectory {
        path: Path::Hover(Hover {
            position: [0.0, 0.0, 1.0],
        }),
        yaw: Signal::Constant { value: 0.0 },
    }
}

fn circle() -> FlatTrajectory {
    FlatTrajectory {
        path: Path::Helix(flatloops_sim::bench::circle_helix()),
        yaw: Signal::Constant { value: 0.0 },
    }
}

fn rotors() -> Actuation {
    Actuation::Rotors {
        airframe: Airframe::paper(),
        motor_lag: false,
    }
}

/// The paper's vehicle and its truth plant with velocity drag.
fn paper_plant(actuation: Actuation) -> (Vehicle, TruthPlant) {
    let v = Vehicle::paper();
    (
        v,
        TruthPlant::new(v, DragModel::Velocity, actuation).unwrap(),
    )
}

fn run(
    plant: &TruthPlant,
    ctl: &mut dyn FlightController,
    r: &FlatTrajectory,
    duration: f64,
    log_every: usize,
    d: &DisturbSettings,
) -> Flight {
    let x0 = plant.initial_state(&r.at(0.0));
    let settings = RunSettings {
        duration,
        log_every,
        ..RunSettings::default()
    };
    fly_disturbed(
        plant,
        &Vehicle::paper(),
        ctl,
        &|t| r.at(t),
        &x0,
        &settings,
        d,
    )
    .unwrap()
}

fn flatness(v: Vehicle) -> FlatnessController {
    FlatnessController::new(v, DragModel::Velocity, FlatnessSettings::for_vehicle(&v)).unwrap()
}

/// A constant wind `w` and nothing else.
fn constant_wind(w: [f64; 3]) -> DisturbSettings {
    DisturbSettings {
        wind: WindSettings {
            constant: w,
            ..WindSettings::default()
        },
        ..DisturbSettings::default()
    }
}

/// Rotor `rotor` losing `fraction` of its thrust from `time` on.
fn fault(rotor: usize, fraction: f64, time: f64) -> DisturbSettings {
    DisturbSettings {
        rotor_fault: Some(RotorFault {
            rotor,
            fraction,
            time,
        }),
        ..DisturbSettings::default()
    }
}

fn noise() -> SensorSettings {
    SensorSettings {
        position_noise: [0.02; 3],
        attitude_noise: [0.005; 3],
        rate_noise: [0.01; 3],
        ..SensorSettings::default()
    }
}

#[test]
fn default_settings_fly_the_plain_flight_bit_for_bit() {
    let (v, plant) = paper_plant(rotors());
    let r = circle();
    let x0 = plant.initial_state(&r.at(0.0));
    let s = RunSettings {
        duration: 2.0,
        ..RunSettings::default()
    };
    let plain = fly(&plant, &mut flatness(v), &|t| r.at(t), &x0, &s).unwrap();
    let nominal = DisturbSettings::default();
    let same = run(&plant, &mut flatness(v), &r, 2.0, 10, &nominal);
    assert_eq!(plain, same);
}

#[test]
fn constant_wind_drives_a_hovering_body_to_the_wind_speed() {
    let (v, plant) = paper_plant(Actuation::Wrench);
    let w = [3.0, -2.0, 0.5];
    let d = constant_wind(w);
    let mut ctl = OpenLoop::holding(v.mass * v.gravity);
    let held = run(&plant, &mut ctl, &hover_ref(), 5.0, 100, &d);
    // The same with the controller evaluated at every RK4 stage.
    let x0 = plant.initial_state(&hover_ref().at(0.0));
    let continuous = RunSettings {
        duration: 5.0,
        log_every: 100,
        control: flatloops_sim::simulate::ControlMode::Continuous,
        ..RunSettings::default()
    };
    let r = hover_ref();
    let cont = fly_disturbed(&plant, &v, &mut ctl, &|t| r.at(t), &x0, &continuous, &d).unwrap();
    let k = v.drag();
    let mut worst: f64 = 0.0;
    for s in held.samples.iter().chain(&cont.samples) {
        for i in 0..3 {
            let rate = k[i] / v.mass;
            let e = (-rate * s.t).exp();
            let vel = w[i] * (1.0 - e);
            let pos = [0.0, 0.0, 1.0][i] + w[i] * (s.t - (1.0 - e) / rate);
            worst = worst
                .max((s.state.rigid.velocity[i] - vel).abs())
                .max((s.state.rigid.position[i] - pos).abs());
        }
    }
    assert!(held.outcome.is_completed() && cont.outcome.is_completed());
    assert!(worst < 1e-9, "wind response off the closed form by {worst}");
}

#[test]
fn pid_holds_position_in_a_constant_wind() {
    // The wind force K w is a constant disturbance: the PID's integrator
    // removes the steady offset; the flatness controller (no integrator) is
    // left with a bounded one. Both are reported.
    let (v, plant) = paper_plant(rotors());
    let d = constant_wind([4.0, 0.0, 0.0]);
    let mut pid = PidController::new(v, DragModel::Velocity, PidSettings::default()).unwrap();
    let f = run(&plant, &mut pid, &hover_ref(), 30.0, 100, &d);
    let last = f.samples.last().unwrap();
    let offset = last.position_error.norm();
    let mut fl = flatness(v);
    let g = run(&plant, &mut fl, &hover_ref(), 30.0, 100, &d);
    let fl_offset = g.samples.last().unwrap().position_error;
    println!(
        "steady offset in a 4 m/s wind: pid {offset:.3e} m, flatness {:?} m (force K w = {} N)",
        fl_offset.as_slice(),
        v.kx * 4.0
    );
    assert!(f.outcome.is_completed() && g.outcome.is_completed());
    assert!(offset < 1e-3, "PID steady offset {offset}");
}

#[test]
fn rotor_fault_removes_the_fraction_of_thrust_from_its_time() {
    let (v, plant) = paper_plant(rotors());
    let mg = v.mass * v.gravity;
    let (p, tf) = (0.25, 0.5);
    let d = fault(2, p, tf);
    let mut ctl = OpenLoop::holding(mg);
    let f = run(&plant, &mut ctl, &hover_ref(), 1.0, 1, &d);
    let mut before = 0;
    let mut after = 0;
    for s in &f.samples {
        let thrust = s.actuated.wrench.thrust;
        if s.t < tf - 1e-12 {
            assert!((thrust - mg).abs() < 1e-9, "t = {}: {thrust}", s.t);
            before += 1;
        } else {
            assert!(
                (thrust - mg * (1.0 - p / 4.0)).abs() < 1e-9,
                "t = {}: {thrust}",
                s.t
            );
            after += 1;
        }
    }
    assert!(before >= 400 && after >= 400);
    // The lost thrust of rotor 2 (rear-left, y > 0) leaves a negative roll
    // torque: the body rolls right after the fault.
    let tau = f.samples.last().unwrap().actuated.wrench.torque;
    assert!(tau[0] < 0.0, "roll torque after the fault {tau:?}");
}

#[test]
fn delay_shifts_the_applied_command_by_n_steps() {
    let (v, plant) = paper_plant(Actuation::Wrench);
    let mg = v.mass * v.gravity;
    let mk = || OpenLoop {
        hover: mg,
        a: 5.0,
        b: 0.5,
    };
    let n = 7;
    let nominal = DisturbSettings::default();
    let base = run(&plant, &mut mk(), &hover_ref(), 0.5, 1, &nominal);
    let d = DisturbSettings {
        sensors: SensorSettings {
            delay_steps: n,
            ..SensorSettings::default()
        },
        ..DisturbSettings::default()
    };
    let late = run(&plant, &mut mk(), &hover_ref(), 0.5, 1, &d);
    assert_eq!(base.samples.len(), late.samples.len());
    let last = late.samples.len() - 1; // the final sample repeats the last command
    for k in 0..last {
        let got = late.samples[k].command.wrench;
        if k < n {
            assert_eq!(got.thrust, mg, "step {k}");
            assert_eq!(got.torque, Vector3::zeros(), "step {k}");
        } else {
            assert_eq!(got, base.samples[k - n].command.wrench, "step {k}");
        }
    }
}

fn noisy(seed: u64, feedback: Feedback) -> DisturbSettings {
    DisturbSettings {
        seed,
        feedback,
        sensors: SensorSettings {
            rate_hz: Some(100.0),
            ..noise()
        },
        wind: WindSettings {
            constant: [1.0, 0.0, 0.0],
            gusts: vec![Gust {
                start: 1.0,
                duration: 1.0,
                amplitude: [0.0, 2.0, 0.0],
            }],
            dryden: Some(DrydenSettings {
                altitude: 10.0,
                w20: 5.0,
                airspeed: 1.0,
                heading: 0.0,
            }),
        },
        ..DisturbSettings::default()
    }
}

#[test]
fn same_seed_same_bits_other_seed_other_bits() {
    let (v, plant) = paper_plant(rotors());
    let r = circle();
    let fly = |seed, feedback| {
        run(
            &plant,
            &mut flatness(v),
            &r,
            3.0,
            10,
            &noisy(seed, feedback),
        )
    };
    let a = fly(1, Feedback::Ekf);
    let b = fly(1, Feedback::Ekf);
    let c = fly(2, Feedback::Ekf);
    assert!(a.outcome.is_completed());
    assert_eq!(a, b);
    assert_ne!(a.samples.last(), c.samples.last());
    // Turbulence alone (true-state feedback) is seeded too.
    let d = fly(1, Feedback::True);
    let e = fly(3, Feedback::True);
    assert_ne!(d.samples.last(), e.samples.last());
}

#[test]
fn paper_state_round_trips() {
    let s = RigidState {
        position: Vector3::new(1.0, -2.0, 3.0),
        velocity: Vector3::new(0.1, 0.2, -0.3),
        attitude: UnitQuaternion::from_euler_angles(0.2, -0.3, 2.5),
        omega: Vector3::new(0.4, -0.1, 0.7),
    };
    let x = paper_state(&s).unwrap();
    assert!((x[3] - 0.2).abs() < 1e-12 && (x[4] + 0.3).abs() < 1e-12);
    assert!((x[5] - 2.5).abs() < 1e-12);
    let back = rigid_from_paper(&x);
    assert!(back.attitude.angle_to(&s.attitude) < 1e-12);
    assert!((back.omega - s.omega).norm() < 1e-12);
    assert_eq!(back.position, s.position);
    assert_eq!(back.velocity, s.velocity);
}

#[test]
fn ekf_without_noise_flies_like_the_true_state() {
    let (v, plant) = paper_plant(rotors());
    let r = circle();
    let nominal = DisturbSettings::default();
    let truth = run(&plant, &mut flatness(v), &r, 10.0, 10, &nominal);
    for fb in [Feedback::Ekf, Feedback::Hinf] {
        let d = DisturbSettings {
            feedback: fb,
            ..DisturbSettings::default()
        };
        let est = run(&plant, &mut flatness(v), &r, 10.0, 10, &d);
        assert!(est.outcome.is_completed());
        let dev = truth
            .samples
            .iter()
            .zip(&est.samples)
            .map(|(a, b)| (a.state.rigid.position - b.state.rigid.position).norm())
            .fold(0.0, f64::max);
        println!(
            "{fb:?}, no noise: max |p_est - p_true| = {dev:.3e} m, estimate RMSE {:.3e} m, \
             tracking RMSE {:.3e} vs {:.3e} m",
            est.summary.estimate_position_rmse,
            est.summary.position_rmse,
            truth.summary.position_rmse
        );
        // Measured 2.8e-7 m: the filter holds the thrust acceleration
        // constant in the inertial frame over a control period, the plant
        // holds it in the body frame while the body turns.
        assert!(dev < 1e-5, "{fb:?}: flights differ by {dev} m");
    }
}

#[test]
fn noisy_estimates_stay_finite_and_bounded() {
    let (v, plant) = paper_plant(rotors());
    let r = circle();
    for fb in [Feedback::Ekf, Feedback::Hinf] {
        for seed in [1, 2] {
            let d = DisturbSettings {
                seed,
                feedback: fb,
                sensors: noise(),
                estimator: EstimatorSettings {
                    theta: 0.3,
                    ..EstimatorSettings::default()
                },
                ..DisturbSettings::default()
            };
            let f = run(&plant, &mut flatness(v), &r, 10.0, 10, &d);
            println!(
                "{fb:?} seed {seed}: pos RMSE {:.3e} m, max {:.3e} m, estimate RMSE {:.3e} m",
                f.summary.position_rmse,
                f.summary.position_max_error,
                f.summary.estimate_position_rmse
            );
            assert!(f.outcome.is_completed() && f.summary.finite);
            assert!(f.summary.position_max_error < 0.05);
        }
    }
}

#[test]
fn noise_spec_validates_and_names_bad_fields() {
    let spec = CompareSpec::from_toml(NOISE_SPEC, "scenarios/compare_noise.toml").unwrap();
    assert_eq!(
        spec.feedback.as_deref(),
        Some(&[Feedback::True, Feedback::Ekf, Feedback::Hinf][..])
    );
    assert!(spec.extended() && !CompareSpec::default_spec().extended());
    assert_eq!(assert_compare_fields(NOISE_SPEC, CASES, "noise_fields"), 14);
    // The estimator is checked once per filter on the feedback axis; every
    // filter takes random-walk and Gauss–Markov disturbance states.
    let markov = NOISE_SPEC.replacen(
        "theta = 1.0",
        "theta = 1.0\ndisturbance = { correlation_time = 2.0 }",
        1,
    );
    let walk = NOISE_SPEC.replacen("theta = 1.0", "theta = 1.0\ndisturbance = {}", 1);
    assert!(CompareSpec::from_toml(&walk, "t.toml").is_ok());
    let axis = "feedback = [\"true\", \"ekf\", \"hinf\"]";
    for to in [axis, "feedback = [\"true\", \"ekf\", \"dkf\"]"] {
        assert!(
            CompareSpec::from_toml(&markov.replacen(axis, to, 1), "t").is_ok(),
            "{to}"
        );
    }
    let bad = markov.replacen("correlation_time = 2.0", "correlation_time = -2.0", 1);
    assert_eq!(
        invalid_compare_field(&bad, axis, axis),
        "estimator.disturbance.correlation_time"
    );
    // Unknown fields are parse errors naming the key.
    let unknown = common::edits::check(CASES, "noise_unknown", NOISE_SPEC, |e, text| {
        match CompareSpec::from_toml(text, "t.toml") {
            Err(CompareError::Parse { message, .. }) => {
                assert!(message.contains("unknown field"), "{message}");
            }
            other => panic!("{}: expected a parse error, got {other:?}", e.to),
        }
    });
    assert_eq!(unknown, 3);
}

#[test]
fn compare_flies_the_feedback_axis() {
    // A short version of the noise spec: rows in the order controllers ×
    // feedback × seeds, the same seeds for every feedback source, the
    // extra columns present, and the estimate error zero only on the truth.
    let text = NOISE_SPEC.replacen(
        "duration = 10.0",
        "controllers = [\"flatness\", \"pid\"]\nduration = 1.0",
        1,
    );
    let spec = CompareSpec::from_toml(&text, "short.toml").unwrap();
    let report = run_compare(&spec).unwrap();
    assert_eq!(report.rows.len(), 2 * 2 * 3 * 2);
    let r = &report.rows;
    assert_eq!(
        (r[0].controller.as_str(), r[0].feedback.as_str(), r[0].seed),
        ("flatness", "true", 1)
    );
    assert_eq!((r[1].feedback.as_str(), r[1].seed), ("true", 2));
    assert_eq!((r[2].feedback.as_str(), r[2].seed), ("ekf", 1));
    assert_eq!((r[5].feedback.as_str(), r[5].seed), ("hinf", 2));
    for row in r {
        assert!(row.ok, "{row:?}");
        assert_eq!(row.estimate_rmse == 0.0, row.feedback == "true", "{row:?}");
    }
    assert!(report
        .csv()
        .starts_with("flight,disturbance,controller,feedback,seed,estimate_rmse_m,"));
    assert!(report
        .markdown()
        .contains("| controller | feedback | seed | est RMSE [m] |"));
    assert!(report.csv().lines().all(|l| l.split(',').count() == 21 + 3));
    let one = common::on_threads(1, || run_compare(&spec).unwrap());
    assert_eq!(one, report, "same bits on one thread and many");
}

#[test]
fn rotors_as_built_scale_the_produced_wrench() {
    // Setpoints f from the nominal mixer; rotors with k_f' = 0.9 k_f,
    // k_m' = 1.2 k_m and arms l' = 0.95 l produce U1' = 0.9 U1,
    // τx' = 0.9·0.95 τx, τz' = (k_m'/k_f) Σ sᵢfᵢ = 1.2 τz.
    use flatloops_sim::plant::RotorTruth;
    let (v, plant) = paper_plant(rotors());
    let af = Airframe::paper();
    let built = Airframe {
        arm_length: 0.95 * af.arm_length,
        thrust_coefficient: 0.9 * af.thrust_coefficient,
        torque_coefficient: 1.2 * af.torque_coefficient,
        ..af
    };
    let truth = plant
        .with_rotor_truth(&RotorTruth {
            airframe: built,
            efficiency: [1.0; 4],
        })
        .unwrap();
    let cmd = Wrench {
        thrust: 400.0,
        torque: Vector3::new(20.0, -10.0, 5.0),
    };
    let x = plant.initial_state(&hover_ref().at(0.0)).to_vector();
    let a = plant.actuate(&x, &cmd).wrench;
    let b = truth.actuate(&x, &cmd).wrench;
    assert!((a.thrust - 400.0).abs() < 1e-9 && (a.torque - cmd.torque).norm() < 1e-9);
    assert!((b.thrust - 0.9 * 400.0).abs() < 1e-9, "{}", b.thrust);
    assert!((b.torque[0] - 0.9 * 0.95 * 20.0).abs() < 1e-9);
    assert!((b.torque[1] + 0.9 * 0.95 * 10.0).abs() < 1e-9);
    assert!((b.torque[2] - 1.2 * 5.0).abs() < 1e-9, "{}", b.torque[2]);
    // A fault on top multiplies rotor 1's share.
    let f = truth.with_rotor_efficiency(0, 0.5).unwrap();
    assert_eq!(f.rotor_truth().unwrap().efficiency, [0.5, 1.0, 1.0, 1.0]);
    assert!(TruthPlant::new(v, DragModel::Velocity, Actuation::Wrench)
        .unwrap()
        .with_rotor_efficiency(0, 0.5)
        .is_err());
}

#[test]
fn bad_disturbance_settings_name_their_field() {
    use flatloops_sim::disturb::DisturbError;
    let (v, plant) = paper_plant(rotors());
    let r = hover_ref();
    let x0 = plant.initial_state(&r.at(0.0));
    let field = |settings: &RunSettings, d: &DisturbSettings| {
        let mut ctl = flatness(v);
        match fly_disturbed(&plant, &v, &mut ctl, &|t| r.at(t), &x0, settings, d) {
            Err(DisturbError::Setting(e)) => e.field,
            other => panic!("expected a setting error, got {other:?}"),
        }
    };
    let held = RunSettings::default();
    let mut d = noisy(1, Feedback::Ekf);
    d.wind.gusts[0].duration = 0.0;
    assert_eq!(field(&held, &d), "wind.gusts[0].duration");
    let mut d = noisy(1, Feedback::Ekf);
    d.sensors.rate_hz = Some(300.0);
    assert_eq!(field(&held, &d), "sensors.rate_hz");
    let mut d = noisy(1, Feedback::Hinf);
    d.estimator.theta = -1.0;
    assert_eq!(field(&held, &d), "estimator.theta");
    assert_eq!(field(&held, &fault(0, 0.1, 0.0)), "rotor_fault.rotor");
    let continuous = RunSettings {
        control: flatloops_sim::simulate::ControlMode::Continuous,
        ..RunSettings::default()
    };
    assert_eq!(field(&continuous, &noisy(1, Feedback::Ekf)), "timing");
}

/// A comparison whose H∞ KF fails in flight (θ = 1 with its measurements at
/// 1 kHz): each such row is "stopped", not "non-finite", and the lines after
/// the table say the filter's H∞ condition failed.
#[test]
fn a_filter_that_fails_in_flight_is_reported_as_a_stop_with_its_cause() {
    let text = NOISE_SPEC
        .replacen("rate_hz = 100.0", "rate_hz = 1000.0", 1)
        .replacen("duration = 10.0", "duration = 0.2", 1)
        .replacen(
            "feedback = [\"true\", \"ekf\", \"hinf\"]",
            "feedback = [\"hinf\"]",
            1,
        )
        .replacen("seeds = [1, 2]", "seeds = [1]", 1)
        .replacen(
            "drag_model = \"velocity\"",
            "drag_model = \"velocity\"\ncontrollers = [\"flatness\", \"pid\"]",
            1,
        );
    assert!(text.contains("rate_hz = 1000.0") && text.contains("feedback = [\"hinf\"]"));
    let spec = CompareSpec::from_toml(&text, "t.toml").unwrap();
    let table = run_compare(&spec).unwrap();
    assert!(!table.rows.is_empty());
    assert!(table.rows.iter().all(|r| !r.completed), "{:?}", table.rows);
    let md = table.markdown();
    assert!(
        md.contains("no (stopped at") && !md.contains("non-finite at"),
        "{md}"
    );
    let stops = table.stopped();
    assert_eq!(stops.len(), table.rows.len());
    assert!(
        stops.iter().all(|l| l.contains("H-infinity condition")),
        "{stops:?}"
    );
}
