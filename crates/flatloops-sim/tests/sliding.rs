//! The four-input sliding-mode controller (`smc`) against the other
//! model-based controllers on the truth plant.
//!
//! * Translational loop, Remark 1: with λ = K₁, K/Φ = K₂ and a layer never
//!   left, the thrust acceleration it asks for, less the nominal drag, is
//!   the flatness controller's thrust vector `v* + g e₃` (both are, per axis,
//!   `p̈_r − (K₁ + K₂)ė − K₁K₂e − A(x)/m + g e₃`; see `control::smc`).
//! * Rotational loop: where the position and velocity are on the reference
//!   (so both laws ask for the same thrust direction), the sliding-mode
//!   torque inside its layer is backstepping's with K₃ = λ, K₄ = K/Φ plus
//!   `Jε`: backstepping's cross term `−ε` is what successive loops leave out.
//! * On the nominal circle from an offset start it tracks to the same order
//!   as flatness and backstepping.

mod common;

use common::on_reference;
use flatloops::control::backstepping::{BacksteppingController, BacksteppingSettings};
use flatloops::control::flatness::{FlatnessController, FlatnessSettings};
use flatloops::control::smc::{SmcController, SmcSettings};
use flatloops::control::{ControllerSettings, FlatReference, FlightController, RigidState};
use flatloops::trajectory::{EllipseHelix, Reference};
use flatloops::{DragModel, Vehicle};
use flatloops_sim::plant::rigid::{rigid_state, Actuation, PlantState, TruthPlant};
use nalgebra::{Matrix3, UnitQuaternion, Vector3};

const DT: f64 = 1e-3;

fn circle(t: f64) -> FlatReference {
    FlatReference {
        position: EllipseHelix::circle(2.0, 20.0, 0.1, 1.0).jet(t),
        yaw: [0.0; 5],
    }
}

/// Flies `ctl` on the truth plant (wrench actuation) for `t_end`, calling
/// `visit` with each state and reference; returns the position RMSE.
fn fly(
    v: Vehicle,
    drag: DragModel,
    ctl: &mut dyn FlightController,
    x0: RigidState,
    t_end: f64,
    mut visit: impl FnMut(&RigidState, &FlatReference),
) -> f64 {
    ctl.reset();
    let plant = TruthPlant::new(v, drag, Actuation::Wrench).unwrap();
    let mut x = PlantState {
        rigid: x0,
        rotors: [0.0; 4],
    }
    .to_vector();
    let n = (t_end / DT).round() as usize;
    let mut sq = 0.0;
    for i in 0..n {
        let t = i as f64 * DT;
        let s = rigid_state(&x);
        let r = circle(t);
        visit(&s, &r);
        sq += (s.position - r.position.d[0]).norm_squared();
        let cmd = ctl.control(t, DT, &s, &r);
        plant.step(&mut x, &cmd.wrench, t, DT);
    }
    (sq / n as f64).sqrt()
}

fn offset(v: &Vehicle, drag: DragModel) -> RigidState {
    let mut x0 = on_reference(v, drag, &circle(0.0));
    x0.position += Vector3::new(0.5, -0.5, 0.3);
    x0
}

/// Remark 1: the sliding-mode settings (the defaults for `v` otherwise)
/// whose law is, inside the layer Φ = `phi`, the two loops of gains
/// `[K₁, K₂]`: slope λ = K₁, switching gain K = K₂Φ; for the translational
/// loop from `position`, for the rotational one from `attitude` if given.
fn remark_1(
    v: &Vehicle,
    position: [[f64; 3]; 2],
    attitude: Option<[[f64; 3]; 2]>,
    phi: f64,
) -> SmcSettings {
    let layer = |[k1, k2]: [[f64; 3]; 2]| [k1, k2.map(|k| k * phi), [phi; 3]];
    let mut s = SmcSettings::for_vehicle(v);
    [s.lambda_position, s.k_position, s.phi_position] = layer(position);
    if let Some(gains) = attitude {
        [s.lambda_attitude, s.k_attitude, s.phi_attitude] = layer(gains);
    }
    s
}

#[test]
fn remark_1_translational_request_is_the_flatness_thrust_vector() {
    let (v, drag) = (Vehicle::paper(), DragModel::Position);
    let fs = FlatnessSettings::for_vehicle(&v);
    let phi = 100.0;
    let position = [fs.k_position, fs.k_velocity];
    let smc = SmcController::new(v, drag, remark_1(&v, position, None, phi)).unwrap();
    let mut flat = FlatnessController::new(v, drag, fs).unwrap();
    let mut probe = FlatnessController::new(v, drag, fs).unwrap();
    let mut worst: f64 = 0.0;
    fly(v, drag, &mut flat, offset(&v, drag), 10.0, |x, r| {
        let o = smc.evaluate(x, r);
        assert!(!o.outside_position);
        probe.control(0.0, DT, x, r);
        let thrust_vector = probe.last().v[0] + Vector3::new(0.0, 0.0, v.gravity);
        let request = o.accel_request - v.drag_acceleration(drag, &x.position, &x.velocity);
        worst = worst.max((request - thrust_vector).norm() / thrust_vector.norm());
    });
    println!("four-input Remark 1: max relative difference of the thrust vectors {worst:e}");
    assert!(worst < 1e-13, "{worst:e}");
}

#[test]
fn rotational_loop_is_backstepping_without_its_cross_term() {
    let (v, drag) = (Vehicle::crazyflie(), DragModel::Velocity);
    let bs = BacksteppingSettings::for_vehicle(&v);
    let phi = 1e3;
    let settings = remark_1(&v, [bs.k1, bs.k2], Some([bs.k3, bs.k4]), phi);
    let smc = SmcController::new(v, drag, settings).unwrap();
    let mut back = BacksteppingController::new(v, drag, bs).unwrap();
    let j = Matrix3::from_diagonal(&Vector3::from(v.inertia()));
    for k in 0..50 {
        let t = 0.37 * k as f64;
        let r = circle(t);
        let mut x = on_reference(&v, drag, &r);
        let a = 0.05 * k as f64;
        x.attitude *= UnitQuaternion::from_euler_angles(0.3 * a.sin(), -0.2 * a.cos(), 0.5 * a);
        x.omega += Vector3::new(a.cos(), -0.5, 0.3 * a.sin());
        let o = smc.evaluate(&x, &r);
        assert!(!o.outside_attitude);
        let tb = back.control(t, DT, &x, &r).wrench;
        let expected = tb.torque + j * o.eps;
        let d = (o.command.wrench.torque - expected).norm();
        assert!(
            d <= 1e-12 * expected.norm().max(1e-9),
            "{k}: {d:e} {expected}"
        );
        assert_eq!(o.command.wrench.thrust, tb.thrust);
    }
}

#[test]
fn tracks_the_nominal_circle_as_the_model_based_controllers_do() {
    for (v, drag) in [
        (Vehicle::paper(), DragModel::Velocity),
        (Vehicle::crazyflie(), DragModel::Velocity),
    ] {
        let mut rmse = Vec::new();
        for name in ["smc", "flatness", "backstepping", "se3"] {
            let mut c = ControllerSettings::for_vehicle(name, &v)
                .unwrap()
                .build(v, drag)
                .unwrap();
            let e = fly(v, drag, &mut c, offset(&v, drag), 20.0, |_, _| {});
            rmse.push((name, e));
        }
        println!("circle, m = {}: position RMSE {rmse:?}", v.mass);
        let best = rmse[1..].iter().map(|r| r.1).fold(f64::INFINITY, f64::min);
        let worst = rmse[1..].iter().map(|r| r.1).fold(0.0, f64::max);
        assert!(
            rmse[0].1 < 2.0 * worst && rmse[0].1 > 0.3 * best,
            "{rmse:?}"
        );
    }
}
