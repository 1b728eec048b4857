//! The realizable successive-loops controller flying the rigid-body truth
//! plant (four inputs, quaternion attitude, rotors).
//!
//! With the exact model, continuous-time control and zero initial error, the
//! errors of both chains start at zero and obey ė₁ = −K₁e₁ + e₂, ė₂ = −K₂e₂
//! (the translational chain sees the thrust direction the rotational chain
//! tracks exactly), so they stay zero: what is left is RK4's truncation
//! error, O(h⁴).
//!
//! With the control held over a period h (zero-order hold), the command lags
//! the continuous law: over one period the applied thrust acceleration
//! differs from the continuous one by at most h·|d/dt (v* + A/m)| ≈ h·|p⃛_r|
//! on the reference. Each translational channel is the cascade
//! ė₁ = −k₁e₁ + e₂, ė₂ = −k₂e₂ + d(t) whose impulse response
//! (e^{−k₂t} − e^{−k₁t})/(k₁ − k₂) is positive, so its L∞ gain equals its DC
//! gain 1/(k₁k₂), and
//!
//! ```text
//! |e₁|∞ ≤ h · max|p⃛_r| / (k₁ k₂)
//! ```
//!
//! The held torque perturbs the attitude by h·max|η⃛_d|/(k₁ₐk₂ₐ), which tilts
//! the thrust by as much and adds g·(that)/(k₁k₂) to the position error;
//! for the helix below it is five orders of magnitude smaller. The test
//! checks the measured error against the first bound with a factor 2 for
//! the attitude coupling and the unmodelled ripple.

use flatloops::control::flatness::{wrap_pi, DerivativeMode, FlatnessController, FlatnessSettings};
use flatloops::control::FlightController;
use flatloops::quadrotor::mixer::Airframe;
use flatloops::trajectory::{EllipseHelix, Path, Signal, SmoothStep};
use flatloops::{DragModel, Vehicle};
use flatloops_sim::plant::realizable::{fly, FlatTrajectory, Flight, RunSettings};
use flatloops_sim::plant::rigid::{Actuation, PlantState, TruthPlant};
use flatloops_sim::simulate::ControlMode;
use nalgebra::{UnitQuaternion, Vector3};

mod common;

fn helix() -> EllipseHelix {
    flatloops_sim::bench::circle_helix()
}

fn paper_helix() -> FlatTrajectory {
    FlatTrajectory {
        path: Path::Helix(helix()),
        yaw: Signal::Sine {
            offset: 0.0,
            amplitude: 0.3,
            period: 10.0,
            phase: 0.0,
        },
    }
}

/// Flies `ctl` along `r` from `x0`; the flight must complete.
fn fly_completed(
    plant: &TruthPlant,
    ctl: &mut dyn FlightController,
    r: &FlatTrajectory,
    x0: &PlantState,
    run: &RunSettings,
) -> Flight {
    fly(plant, ctl, &|t| r.at(t), x0, run)
        .unwrap()
        .completed()
        .unwrap()
}

fn controller(v: Vehicle, drag: DragModel) -> FlatnessController {
    FlatnessController::new(v, drag, FlatnessSettings::for_vehicle(&v)).unwrap()
}

/// Continuous control, or held over `Held(period)` seconds.
#[derive(Clone, Copy)]
enum Timing {
    Continuous,
    Held(f64),
}

fn settings(timing: Timing) -> RunSettings {
    let (control, period) = match timing {
        Timing::Continuous => (ControlMode::Continuous, 1e-3),
        Timing::Held(p) => (ControlMode::Held, p),
    };
    RunSettings {
        duration: 20.0,
        step: 1e-3,
        control,
        period,
        log_every: 100,
        divergence: 1e3,
    }
}

/// Displaces a state by a position, velocity and attitude error, scaled by `k`.
fn perturbed(x: &PlantState, k: f64) -> PlantState {
    let mut p = *x;
    p.rigid.position += Vector3::new(1.0, -0.8, 0.5) * k;
    p.rigid.velocity += Vector3::new(-0.3, 0.2, 0.1) * k;
    p.rigid.attitude =
        UnitQuaternion::from_euler_angles(0.2 * k, -0.15 * k, 0.3 * k) * p.rigid.attitude;
    p.rigid.omega += Vector3::new(0.1, -0.1, 0.05) * k;
    p
}

#[test]
fn continuous_control_tracks_the_helix_to_1e_6_from_zero_error() {
    for drag in [DragModel::Position, DragModel::Velocity] {
        let v = Vehicle::paper();
        let plant = TruthPlant::new(v, drag, Actuation::Wrench).unwrap();
        let mut ctl = controller(v, drag);
        let r = paper_helix();
        let x0 = plant.initial_state(&r.at(0.0));
        let f = fly_completed(&plant, &mut ctl, &r, &x0, &settings(Timing::Continuous));
        let s = f.summary;
        eprintln!(
            "{drag:?} continuous: max |e_p| = {:e} m, max attitude error = {:e} rad",
            s.position_max_error, s.attitude_max_error
        );
        assert!(s.finite && s.position_max_error <= 1e-6);
        assert!(s.attitude_max_error <= 1e-6);
        assert_eq!(s.tilt_limited_time + s.thrust_limited_time, 0.0);
    }
}

#[test]
fn held_1khz_control_stays_within_the_derived_bound() {
    let v = Vehicle::paper();
    let drag = DragModel::Position;
    let plant = TruthPlant::new(v, drag, Actuation::Wrench).unwrap();
    let mut ctl = controller(v, drag);
    let r = paper_helix();
    let h = 1e-3;
    let x0 = plant.initial_state(&r.at(0.0));
    let f = fly_completed(&plant, &mut ctl, &r, &x0, &settings(Timing::Held(h)));
    // max |p⃛_r| of the helix: a ω³ with ω = 2π/T.
    let w = core::f64::consts::TAU / helix().period;
    let jerk = 2.0 * w * w * w;
    let s = ctl.settings();
    let bound = h * jerk / (s.k_position[0] * s.k_velocity[0]);
    let e = f.summary.position_max_error;
    eprintln!(
        "held 1 kHz: max |e_p| = {e:e} m, rmse = {:e} m, bound h·|p⃛|/(k₁k₂) = {bound:e} m",
        f.summary.position_rmse
    );
    assert!(e <= 2.0 * bound, "{e:e} > 2·{bound:e}");
    // And the continuous-time run is far below it: the error is the hold's.
    assert!(e > 1e-3 * bound);
}

#[test]
fn converges_from_an_initial_error() {
    for mode in [DerivativeMode::Exact, DerivativeMode::FeedForward] {
        let v = common::paper_with_inertia(9.0, 10.6, 14.0);
        let drag = DragModel::Velocity;
        let plant = TruthPlant::new(v, drag, Actuation::Wrench).unwrap();
        let mut st = FlatnessSettings::for_vehicle(&v);
        st.derivatives = mode;
        let mut ctl = FlatnessController::new(v, drag, st).unwrap();
        let r = paper_helix();
        let x0 = perturbed(&plant.initial_state(&r.at(0.0)), 1.0);
        let f = fly_completed(&plant, &mut ctl, &r, &x0, &settings(Timing::Held(1e-3)));
        let s = f.summary;
        eprintln!(
            "{mode:?} from e_p(0) = {:.3} m: final |e_p| = {:e} m, final attitude error {:e} rad, rmse {:.4} m",
            f.samples[0].position_error.norm(),
            s.position_final_error,
            f.samples.last().unwrap().attitude_error,
            s.position_rmse
        );
        assert!(s.position_final_error < 1e-4);
        assert!(f.samples.last().unwrap().attitude_error < 1e-4);
    }
}

#[test]
fn rotor_limits_keep_the_flight_finite_and_report_saturation() {
    let v = Vehicle::paper();
    let drag = DragModel::Velocity;
    // Thrust-to-weight 1.3 and a 4 m move in 2 s: the rotors saturate,
    // the vehicle sags by about 5 m, and recovers once the move is over.
    let airframe = Airframe {
        thrust_max: 130.0,
        ..Airframe::paper()
    };
    let plant = TruthPlant::new(
        v,
        drag,
        Actuation::Rotors {
            airframe,
            motor_lag: true,
        },
    )
    .unwrap();
    // The controller's limits leave the rotors a torque margin: 90 % of the
    // rotors' total thrust, and a tilt at which that still lifts 1.05 m g.
    let mut st = FlatnessSettings::for_vehicle(&v);
    st.limits.thrust_max_ratio = 0.9 * 4.0 * airframe.thrust_max / (v.mass * v.gravity);
    st.limits.tilt_max = (1.05 / st.limits.thrust_max_ratio).acos();
    let mut ctl = FlatnessController::new(v, drag, st).unwrap();
    let r = FlatTrajectory {
        path: Path::Step(SmoothStep {
            from: [0.0, 0.0, 1.0],
            to: [3.0, -2.0, 2.0],
            start: 0.5,
            duration: 2.0,
        }),
        yaw: Signal::Ramp {
            offset: 0.0,
            rate: 0.3,
        },
    };
    let x0 = plant.initial_state(&r.at(0.0));
    let f = fly(
        &plant,
        &mut ctl,
        &|t| r.at(t),
        &x0,
        &settings(Timing::Held(1e-3)),
    )
    .unwrap();
    let s = f.summary;
    eprintln!(
        "rotor limits: saturation per rotor {:?} s, any {:.3} s, tilt limited {:.3} s, \
         thrust limited {:.3} s, peak thrust {:.1} N, final |e_p| {:e} m",
        s.saturation_time,
        s.any_saturation_time,
        s.tilt_limited_time,
        s.thrust_limited_time,
        s.peak_thrust,
        s.position_final_error
    );
    assert!(f.outcome.is_completed() && s.finite);
    assert!(s.any_saturation_time > 0.0);
    assert!(s.saturation_time.iter().any(|&t| t > 0.0));
    assert!(s.peak_thrust <= 4.0 * 130.0 + 1e-9);
    for smp in &f.samples {
        assert!(smp.state.rotors.iter().all(|&f| (0.0..=130.0).contains(&f)));
    }
    assert!(s.position_final_error < 1e-6);
}

/// A controller that breaks after a while.
struct Broken;

impl FlightController for Broken {
    fn name(&self) -> &'static str {
        "broken"
    }
    fn reset(&mut self) {}
    fn control(
        &mut self,
        t: f64,
        _dt: f64,
        _x: &flatloops::control::RigidState,
        _r: &flatloops::control::FlatReference,
    ) -> flatloops::control::Command {
        let mut c = flatloops::control::Command::default();
        c.wrench.thrust = if t < 0.5 { 400.0 } else { f64::NAN };
        c
    }
}

#[test]
fn a_non_finite_command_stops_the_flight_with_a_diagnostic() {
    use flatloops_sim::simulate::{Outcome, StopReason};
    let v = Vehicle::paper();
    for timing in [Timing::Continuous, Timing::Held(1e-2)] {
        let plant = TruthPlant::new(v, DragModel::Velocity, Actuation::Wrench).unwrap();
        let r = paper_helix();
        let x0 = plant.initial_state(&r.at(0.0));
        let f = fly(&plant, &mut Broken, &|t| r.at(t), &x0, &settings(timing)).unwrap();
        let Outcome::Stopped(d) = f.outcome else {
            panic!("not stopped")
        };
        assert_eq!(d.reason, StopReason::NonFiniteCommand);
        assert!((d.t - 0.5).abs() < 1.1e-3, "stopped at {}", d.t);
        assert!(!f.summary.finite);
        assert!(f
            .samples
            .iter()
            .all(|s| s.state.rigid.position.iter().all(|p| p.is_finite())));
        assert!(d.state.rigid.position.iter().all(|p| p.is_finite()));
    }
}

#[test]
fn desired_attitude_derivatives_match_finite_differences_along_the_flight() {
    // Continuous control from an initial error, so that η_d(t) is not the
    // reference's own attitude; log every step and re-evaluate the
    // controller at each logged state. The error is small enough that no
    // limit is touched: the clamped map has a kink on the tilt cone, where a
    // central difference straddling it means nothing.
    let v = common::paper_with_inertia(9.0, 10.6, 14.0);
    let h = 1e-3;
    for drag in [DragModel::Position, DragModel::Velocity] {
        let plant = TruthPlant::new(v, drag, Actuation::Wrench).unwrap();
        let r = paper_helix();
        let x0 = perturbed(&plant.initial_state(&r.at(0.0)), 0.3);
        let mut run = settings(Timing::Continuous);
        run.duration = 3.0;
        run.log_every = 1;
        let mut ctl = controller(v, drag);
        let f = fly_completed(&plant, &mut ctl, &r, &x0, &run);
        assert_eq!(
            f.summary.tilt_limited_time + f.summary.thrust_limited_time,
            0.0
        );
        let mut worst = [0.0f64; 2];
        let mut worst_ff = [0.0f64; 2];
        let mut ff = {
            let mut st = FlatnessSettings::for_vehicle(&v);
            st.derivatives = DerivativeMode::FeedForward;
            FlatnessController::new(v, drag, st).unwrap()
        };
        let eval = |c: &mut FlatnessController, k: usize| {
            let s = &f.samples[k];
            c.control(s.t, h, &s.state.rigid, &r.at(s.t));
            c.last().eta_d
        };
        let mut scale = [0.0f64; 2];
        // Five-point central differences, O(h⁴).
        let fd = |a: &[[Vector3<f64>; 3]; 4], j: usize, i: usize| {
            let d = |u: f64, w: f64| if j == 0 { wrap_pi(u - w) } else { u - w };
            (8.0 * d(a[2][j][i], a[1][j][i]) - d(a[3][j][i], a[0][j][i])) / (12.0 * h)
        };
        for k in 2..f.samples.len() - 2 {
            let a = [
                eval(&mut ctl, k - 2),
                eval(&mut ctl, k - 1),
                eval(&mut ctl, k + 1),
                eval(&mut ctl, k + 2),
            ];
            let z = eval(&mut ctl, k);
            let zf = eval(&mut ff, k);
            for i in 0..3 {
                let (d1, d2) = (fd(&a, 0, i), fd(&a, 1, i));
                worst[0] = worst[0].max((z[1][i] - d1).abs());
                worst[1] = worst[1].max((z[2][i] - d2).abs());
                worst_ff[0] = worst_ff[0].max((zf[1][i] - d1).abs());
                worst_ff[1] = worst_ff[1].max((zf[2][i] - d2).abs());
                scale[0] = scale[0].max(z[1][i].abs());
                scale[1] = scale[1].max(z[2][i].abs());
            }
        }
        eprintln!(
            "{drag:?}: |η̇_d − FD| = {:e}, |η̈_d − FD| = {:e} (exact); feed-forward: {:e}, {:e}; \
             scale max|η̇_d| = {:.3}, max|η̈_d| = {:.3}",
            worst[0], worst[1], worst_ff[0], worst_ff[1], scale[0], scale[1]
        );
        assert!(worst[0] < 1e-7 * (1.0 + scale[0]));
        assert!(worst[1] < 1e-6 * (1.0 + scale[1]));
        // The feed-forward derivatives are not those of η_d(t) off the reference.
        assert!(worst_ff[1] > 100.0 * worst[1]);
    }
}

#[test]
fn crazyflie_on_its_rotors_tracks_a_small_helix() {
    let v = Vehicle::crazyflie();
    let drag = DragModel::Velocity;
    let plant = TruthPlant::new(
        v,
        drag,
        Actuation::Rotors {
            airframe: Airframe::crazyflie(),
            motor_lag: true,
        },
    )
    .unwrap();
    let mut st = FlatnessSettings::for_vehicle(&v);
    st.k_attitude = [20.0; 3];
    st.k_rate = [40.0; 3];
    let mut ctl = FlatnessController::new(v, drag, st).unwrap();
    let r = FlatTrajectory {
        path: Path::Helix(EllipseHelix::circle(0.5, 6.0, 0.05, 0.5)),
        yaw: Signal::Constant { value: 0.0 },
    };
    let x0 = plant.initial_state(&r.at(0.0));
    let mut run = settings(Timing::Held(2e-3));
    run.step = 1e-3;
    run.duration = 12.0;
    let f = fly_completed(&plant, &mut ctl, &r, &x0, &run);
    let s = f.summary;
    eprintln!(
        "Crazyflie, 500 Hz, motor lag {} s (unmodelled): max |e_p| {:e} m, rmse {:e} m, \
         peak thrust {:.4} N, saturation {:?} s",
        Airframe::crazyflie().motor_time_constant,
        s.position_max_error,
        s.position_rmse,
        s.peak_thrust,
        s.saturation_time
    );
    assert!(s.finite && s.position_max_error < 0.02);
}
