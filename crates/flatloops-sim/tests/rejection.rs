//! Disturbance rejection in the realizable successive-loops controller:
//! compensation of a disturbance estimate and integral action.
//!
//! All flights hover at p_r = (0, 0, 1) m with the default gains
//! K₁ = 2, K₂ = 4 (1/s), on the wrench-actuated plant (the commanded thrust
//! and torques act exactly).
//!
//! **Steady error without rejection.** A constant unmodelled acceleration
//! a_d leaves the translational channel at ė₁ = −K₁e₁ + e₂,
//! ė₂ = −K₂e₂ + a_d, whose equilibrium is `e₁ = a_d/(K₁K₂)`:
//!
//! * constant wind w on the velocity-drag plant: the force is `F = K w`
//!   (relative-velocity drag, K the plant's drag coefficients), so
//!   `e₁ = K w/(m K₁ K₂)`;
//! * true mass m_t = 1.2 m against the model m: at hover the applied thrust
//!   U1 = m(v* + g) gives `p̈ = (m/m_t)(v* + g) − g`, zero when
//!   v* = g(m_t/m − 1); with v* = −K₁K₂e₁ at rest,
//!   `e_z = −g(m_t/m − 1)/(K₁K₂) = −0.2 g/8`.
//!
//! **Compensation with the exact estimate.** With F̂ = K w the model plus
//! the estimate is the plant, so the error dynamics are the disturbance-free
//! ones and the hover error decays to round-off. Under the mass error the
//! equivalent force depends on the thrust, but at hover it is the constant
//! `F̂ = (m − m_t) g e₃` (the model's thrust balance then equals the
//! plant's), so the steady error is again zero to round-off. A constant body
//! torque τ_d added to the command is compensated by τ̂ = τ_d exactly.
//!
//! **Integral action.** With the block ξ̇ = p − p_r in front (gain K₀), the
//! equilibrium has ξ̇ = 0, i.e. p = p_r, and ξ = −a_d/(K₀K₁K₂); the error
//! dynamics have poles −K₀, −K₁, −K₂. With the clamp |ξ| ≤ L active at the
//! equilibrium the chain still takes ξ̇ = p − p_r in its exact derivatives
//! (ṗ* = ṗ_r − K₀e), so with a = g(m_t/m − 1) the steady error solves
//! `−K₀(K₁ + K₂)e − K₁K₂(e − K₀L) = a`, i.e.
//! `e_z = (K₀K₁K₂L − a)/(K₁K₂ + K₀(K₁ + K₂))`.

use flatloops::control::backstepping::BacksteppingSettings;
use flatloops::control::flatness::{
    DerivativeMode, FlatnessController, FlatnessSettings, Rejection,
};
use flatloops::control::se3::Se3Settings;
use flatloops::control::smc::SmcSettings;
use flatloops::control::{
    Command, ControllerSettings, Disturbance, FlatReference, FlightController, RigidState,
};
use flatloops::trajectory::{Hover, Path, Signal};
use flatloops::{DragModel, Vehicle};
use flatloops_sim::disturb::{fly_disturbed, DisturbSettings};
use flatloops_sim::plant::realizable::{fly, FlatTrajectory, Flight, RunSettings};
use flatloops_sim::plant::rigid::{Actuation, TruthPlant};
use flatloops_sim::simulate::ControlMode;
use flatloops_sim::wind::WindSettings;
use nalgebra::Vector3;

const WIND: [f64; 3] = [4.0, -3.0, 1.0];
const TORQUE: [f64; 3] = [2e-3, -1.5e-3, 1e-3];
const K1K2: f64 = 8.0;

fn hover() -> FlatTrajectory {
    FlatTrajectory {
        path: Path::Hover(Hover {
            position: [0.0, 0.0, 1.0],
        }),
        yaw: Signal::Constant { value: 0.0 },
    }
}

/// A controller fed a fixed estimate, with a fixed body torque added to its
/// command (what a torque disturbance on the wrench-actuated plant amounts
/// to). Records the largest |ξ| seen (`integral` reads it; zero for a
/// controller without one).
struct Fed<C> {
    inner: C,
    model: Vehicle,
    estimate: Disturbance,
    torque: Vector3<f64>,
    integral: fn(&C) -> f64,
    max_integral: f64,
}

impl<C: FlightController> FlightController for Fed<C> {
    fn name(&self) -> &'static str {
        "fed"
    }
    fn reset(&mut self) {
        self.inner.reset();
    }
    fn control(&mut self, t: f64, dt: f64, x: &RigidState, r: &FlatReference) -> Command {
        self.inner.set_disturbance(&self.estimate);
        let mut c = self.inner.control(t, dt, x, r);
        c.wrench.torque += self.torque;
        let xi = (self.integral)(&self.inner);
        self.max_integral = self.max_integral.max(xi);
        c
    }
}

fn fed(
    model: Vehicle,
    rejection: Rejection,
    estimate: Disturbance,
    torque: [f64; 3],
) -> Fed<FlatnessController> {
    let settings = FlatnessSettings {
        rejection,
        ..FlatnessSettings::for_vehicle(&model)
    };
    Fed {
        inner: FlatnessController::new(model, DragModel::Velocity, settings).unwrap(),
        model,
        estimate,
        torque: Vector3::from(torque),
        integral: |c| c.integral().amax(),
        max_integral: 0.0,
    }
}

/// Hover for `duration` on `plant` under the constant wind `wind`
/// (continuous-time control, so nothing but the disturbance and RK4 acts).
fn fly_hover<C: FlightController>(
    plant: &TruthPlant,
    ctl: &mut Fed<C>,
    wind: [f64; 3],
    duration: f64,
) -> Flight {
    let settings = RunSettings {
        duration,
        control: ControlMode::Continuous,
        ..RunSettings::default()
    };
    let disturb = DisturbSettings {
        wind: WindSettings {
            constant: wind,
            ..WindSettings::default()
        },
        ..DisturbSettings::default()
    };
    let model = ctl.model;
    fly_hover_under(plant, &model, ctl, &settings, &disturb)
}

/// Hover on `plant` with `ctl` (designed for `model`) under `settings` and
/// `disturb`, from the reference's initial state; the flight must complete.
fn fly_hover_under(
    plant: &TruthPlant,
    model: &Vehicle,
    ctl: &mut dyn FlightController,
    settings: &RunSettings,
    disturb: &DisturbSettings,
) -> Flight {
    let reference = hover();
    let x0 = plant.initial_state(&reference.at(0.0));
    let f = fly_disturbed(
        plant,
        model,
        ctl,
        &|t| reference.at(t),
        &x0,
        settings,
        disturb,
    )
    .unwrap();
    assert!(f.outcome.is_completed());
    f
}

fn final_error(f: &Flight) -> Vector3<f64> {
    let s = f.samples.last().unwrap();
    s.state.rigid.position - Vector3::new(0.0, 0.0, 1.0)
}

fn plant(vehicle: Vehicle) -> TruthPlant {
    TruthPlant::new(vehicle, DragModel::Velocity, Actuation::Wrench).unwrap()
}

fn heavy() -> (Vehicle, Vehicle) {
    let model = Vehicle::paper();
    let truth = Vehicle {
        mass: 1.2 * model.mass,
        ..model
    };
    (model, truth)
}

/// Wind and torque: without compensation the error is the closed form
/// K w/(m K₁K₂) to 1e-6 m with feed-forward derivatives (with exact ones
/// the model's derivatives of v* assume an acceleration the wind cancels,
/// and the horizontal error is about twice as large); with the exact
/// estimate it is below 1e-10 m after 20 s (transients decay as e^{−2t}).
#[test]
fn exact_estimate_removes_the_steady_error_of_wind_and_torque() {
    let v = Vehicle::paper();
    let p = plant(v);
    let k = Vector3::new(v.kx, v.ky, v.kz);
    let force = k.component_mul(&Vector3::from(WIND));

    let mut plain = fed(v, Rejection::OFF, Disturbance::default(), [0.0; 3]);
    plain.inner = FlatnessController::new(
        v,
        DragModel::Velocity,
        FlatnessSettings {
            derivatives: DerivativeMode::FeedForward,
            ..FlatnessSettings::for_vehicle(&v)
        },
    )
    .unwrap();
    let e = final_error(&fly_hover(&p, &mut plain, WIND, 20.0));
    let expected = force / (v.mass * K1K2);
    assert!((e - expected).amax() < 1e-6, "plain {e:?} vs {expected:?}");
    assert!(expected.amax() > 1e-2, "the disturbance is not negligible");

    let estimate = Disturbance {
        force,
        torque: Vector3::from(TORQUE),
    };
    let on = Rejection {
        compensate: true,
        ..Rejection::OFF
    };
    let mut comp = fed(v, on, estimate, TORQUE);
    let e = final_error(&fly_hover(&p, &mut comp, WIND, 20.0));
    assert!(e.amax() < 1e-10, "compensated {e:?}");

    // The torque alone, uncompensated, does leave an error (so the check
    // above is not vacuous).
    let mut torque_only = fed(
        v,
        on,
        Disturbance {
            force,
            ..Disturbance::default()
        },
        TORQUE,
    );
    let e = final_error(&fly_hover(&p, &mut torque_only, WIND, 20.0));
    assert!(
        e.amax() > 1e-7,
        "torque disturbance without its estimate {e:?}"
    );
}

/// Mass 20 % above the model: plain −0.2 g/(K₁K₂) = −0.245 m to 1e-6 m;
/// with F̂ = (m − m_t) g e₃ below 1e-10 m after 20 s.
#[test]
fn exact_estimate_removes_the_steady_error_of_a_mass_error() {
    let (model, truth) = heavy();
    let p = plant(truth);
    let mut plain = fed(model, Rejection::OFF, Disturbance::default(), [0.0; 3]);
    let e = final_error(&fly_hover(&p, &mut plain, [0.0; 3], 20.0));
    let expected = -0.2 * model.gravity / K1K2;
    assert!((e.z - expected).abs() < 1e-6, "plain {e:?} vs {expected}");

    let estimate = Disturbance {
        force: Vector3::new(0.0, 0.0, (model.mass - truth.mass) * model.gravity),
        torque: Vector3::zeros(),
    };
    let on = Rejection {
        compensate: true,
        ..Rejection::OFF
    };
    let mut comp = fed(model, on, estimate, [0.0; 3]);
    let e = final_error(&fly_hover(&p, &mut comp, [0.0; 3], 20.0));
    assert!(e.amax() < 1e-10, "compensated {e:?}");
}

/// Integral action, K₀ = 1/s, control held at 1 kHz: the 20 % mass error's
/// 0.245 m is below 1 mm from t = 10 s on (poles −1, −2, −4), and the
/// integral settles at ξ = −0.2 g/(K₀K₁K₂).
#[test]
fn integral_action_removes_the_steady_error_of_a_mass_error() {
    let (model, truth) = heavy();
    let p = plant(truth);
    let integral = Rejection {
        k_integral: [1.0; 3],
        ..Rejection::OFF
    };
    let mut ctl = fed(model, integral, Disturbance::default(), [0.0; 3]);
    let reference = hover();
    let x0 = p.initial_state(&reference.at(0.0));
    let settings = RunSettings {
        duration: 20.0,
        ..RunSettings::default()
    };
    let f = fly(&p, &mut ctl, &|t| reference.at(t), &x0, &settings).unwrap();
    assert!(f.outcome.is_completed());
    let worst_late = f
        .samples
        .iter()
        .filter(|s| s.t >= 10.0)
        .map(|s| (s.state.rigid.position - Vector3::new(0.0, 0.0, 1.0)).norm())
        .fold(0.0, f64::max);
    assert!(worst_late < 1e-3, "error after 10 s: {worst_late}");
    let xi = ctl.inner.integral();
    let expected = -0.2 * model.gravity / K1K2;
    assert!(
        (xi.z - expected).abs() < 1e-3,
        "ξ = {xi:?}, expected {expected}"
    );
    // Early on the error is the uncompensated size: the test is not vacuous.
    let early = f
        .samples
        .iter()
        .map(|s| (s.state.rigid.position.z - 1.0).abs())
        .fold(0.0, f64::max);
    assert!(early > 0.05, "largest error {early}");
}

/// Anti-windup: with the clamp L = 0.02 m·s, |ξ| never exceeds L, and the
/// steady error is the clamped closed form of the module documentation to
/// 1e-6 m (−0.131 m against the unclamped 0); `reset`
/// clears ξ.
#[test]
fn integral_is_clamped_and_reset() {
    let (model, truth) = heavy();
    let p = plant(truth);
    let limit = 0.02;
    let integral = Rejection {
        k_integral: [1.0; 3],
        integral_limit: limit,
        ..Rejection::OFF
    };
    let mut ctl = fed(model, integral, Disturbance::default(), [0.0; 3]);
    let e = final_error(&fly_hover(&p, &mut ctl, [0.0; 3], 20.0));
    assert!(ctl.max_integral <= limit, "max |ξ| = {}", ctl.max_integral);
    assert_eq!(ctl.inner.integral().z, -limit);
    let a = 0.2 * model.gravity;
    // K₀ = 1: K₀K₁K₂ = K₁K₂ and K₀(K₁ + K₂) = 6.
    let expected = (K1K2 * limit - a) / (K1K2 + 6.0);
    assert!((e.z - expected).abs() < 1e-6, "{e:?} vs {expected}");
    ctl.reset();
    assert_eq!(ctl.inner.integral(), Vector3::zeros());
}

/// The flight loop hands the EKF's and the DKF's disturbance estimate to
/// the controller: hovering on the filter (σ = 1 cm, 0.01 rad, 0.02 rad/s at
/// 100 Hz) with the mass 20 % off and the 4 m/s wind, the last 5 s of a 30 s
/// flight stay within 2 cm of the setpoint with compensation (plain: the
/// 0.25 m of the mass error), and compensation without disturbance states
/// changes nothing.
#[test]
fn filter_disturbance_estimates_reach_the_controller() {
    use flatloops_sim::disturb::Feedback;
    use flatloops_sim::estimate::disturbance::DisturbanceStates;
    use flatloops_sim::estimate::EstimatorSettings;
    use flatloops_sim::sensors::SensorSettings;
    let (model, truth) = heavy();
    let p = plant(truth);
    let settings = RunSettings {
        duration: 30.0,
        ..RunSettings::default()
    };
    let run = |feedback: Feedback, compensate: bool, states: bool| {
        let on = Rejection {
            compensate,
            ..Rejection::OFF
        };
        let mut ctl = fed(model, on, Disturbance::default(), [0.0; 3]);
        let disturb = DisturbSettings {
            seed: 3,
            wind: WindSettings {
                constant: WIND,
                ..WindSettings::default()
            },
            sensors: SensorSettings {
                rate_hz: Some(100.0),
                ..SensorSettings::noisy(0.01, 0.01, 0.02)
            },
            feedback,
            estimator: EstimatorSettings {
                disturbance: states.then(DisturbanceStates::default),
                ..EstimatorSettings::default()
            },
            ..DisturbSettings::default()
        };
        // The bare controller: its estimate comes from the loop alone.
        let f = fly_hover_under(&p, &model, &mut ctl.inner, &settings, &disturb);
        f.samples
            .iter()
            .filter(|s| s.t >= 25.0)
            .map(|s| (s.state.rigid.position - Vector3::new(0.0, 0.0, 1.0)).norm())
            .fold(0.0, f64::max)
    };
    for fb in [Feedback::Ekf, Feedback::Dkf] {
        let (plain, compensated, without_states) = (
            run(fb, false, true),
            run(fb, true, true),
            run(fb, true, false),
        );
        eprintln!(
            "{}: last 5 s within {plain:.4} m plain, {compensated:.4} m compensated",
            fb.name()
        );
        assert!(plain > 0.2, "{}: plain {plain}", fb.name());
        assert!(
            compensated < 0.02,
            "{}: compensated {compensated}",
            fb.name()
        );
        assert!(
            (without_states - run(fb, false, false)).abs() < 1e-12,
            "{}: {without_states}",
            fb.name()
        );
    }
}

/// The baselines' compensation option (SE(3), backstepping, sliding mode):
/// under a 20 % mass error, a 4 m/s wind and a body torque, each leaves a
/// steady hover error without it (> 1 cm: none has an integrator) and,
/// fed the exact estimate F̂ = K w + (m − m_t) g e₃, τ̂ = τ_d, none is left
/// after 30 s (< 1e-8 m): the model plus the estimate is the plant at hover.
#[test]
fn baselines_compensating_the_exact_estimate_hover_without_steady_error() {
    let (model, truth) = heavy();
    let p = plant(truth);
    let k = Vector3::new(model.kx, model.ky, model.kz);
    let estimate = Disturbance {
        force: k.component_mul(&Vector3::from(WIND))
            + Vector3::new(0.0, 0.0, (model.mass - truth.mass) * model.gravity),
        torque: Vector3::from(TORQUE),
    };
    for name in ["se3", "backstepping", "smc"] {
        let build = |on: bool| {
            let settings = match ControllerSettings::for_vehicle(name, &model).unwrap() {
                ControllerSettings::Se3(s) => ControllerSettings::Se3(Se3Settings {
                    compensate_disturbance: on,
                    ..s
                }),
                ControllerSettings::Backstepping(s) => {
                    ControllerSettings::Backstepping(BacksteppingSettings {
                        compensate_disturbance: on,
                        ..s
                    })
                }
                ControllerSettings::Smc(s) => ControllerSettings::Smc(SmcSettings {
                    compensate_disturbance: on,
                    ..s
                }),
                other => panic!("{} has no compensation option", other.name()),
            };
            Fed {
                inner: settings.build(model, DragModel::Velocity).unwrap(),
                model,
                estimate,
                torque: Vector3::from(TORQUE),
                integral: |_| 0.0,
                max_integral: 0.0,
            }
        };
        let e_off = final_error(&fly_hover(&p, &mut build(false), WIND, 30.0));
        assert!(
            e_off.amax() > 1e-2,
            "{name} without compensation: {e_off:?}"
        );
        let e_on = final_error(&fly_hover(&p, &mut build(true), WIND, 30.0));
        assert!(e_on.amax() < 1e-8, "{name} compensating: {e_on:?}");
    }
}

/// A filter that fails in flight stops it with how it failed: the H∞ KF at
/// θ = 1 with its measurements at 1 kHz loses its existence condition
/// within a few steps (docs/disturbances.md), and the stop says so.
#[test]
fn an_estimator_failure_stops_the_flight_with_its_cause() {
    use flatloops_sim::disturb::Feedback;
    use flatloops_sim::estimate::EstimatorSettings;
    use flatloops_sim::sensors::SensorSettings;
    use flatloops_sim::simulate::{EstimatorFailure, Outcome, StopKind, StopReason};
    let v = Vehicle::paper();
    let p = plant(v);
    let mut ctl =
        FlatnessController::new(v, DragModel::Velocity, FlatnessSettings::for_vehicle(&v)).unwrap();
    let settings = RunSettings {
        duration: 1.0,
        ..RunSettings::default()
    };
    let disturb = DisturbSettings {
        feedback: Feedback::Hinf,
        estimator: EstimatorSettings {
            theta: 1.0,
            ..EstimatorSettings::default()
        },
        sensors: SensorSettings {
            rate_hz: Some(1000.0),
            ..SensorSettings::noisy(0.02, 0.005, 0.01)
        },
        ..DisturbSettings::default()
    };
    let reference = hover();
    let x0 = p.initial_state(&reference.at(0.0));
    let f = fly_disturbed(
        &p,
        &v,
        &mut ctl,
        &|t| reference.at(t),
        &x0,
        &settings,
        &disturb,
    )
    .unwrap();
    let Outcome::Stopped(stop) = f.outcome else {
        panic!("the flight completed: {:?}", f.outcome);
    };
    assert_eq!(
        stop.reason,
        StopReason::Estimator {
            failure: EstimatorFailure::HInfCondition
        }
    );
    assert!(stop.t < 0.1, "stopped at {} s", stop.t);
    assert_eq!(stop.reason.kind(), StopKind::Singular);
    assert!(
        stop.reason.to_string().contains("H-infinity condition"),
        "{}",
        stop.reason
    );
}
