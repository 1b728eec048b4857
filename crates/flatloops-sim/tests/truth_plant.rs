//! The rigid-body truth plant against physics and against the Euler–Lagrange
//! model.
//!
//! * Without torque and without forces that act off the centre of mass, the
//!   inertial angular momentum `L = R J ω` is constant: `dL/dt = R(Jω̇ + ω × Jω)
//!   = R τ_B = 0`. With unequal inertias and a spin near the intermediate
//!   axis ω tumbles wildly while L stays put, so the test exercises the
//!   gyroscopic term. The kinetic energy ½ωᵀJω is conserved too.
//! * The quaternion stays a unit quaternion (renormalised every step; the
//!   drift one RK4 step introduces is of order h⁵, so the renormalisation
//!   is tiny).
//! * At U1 = m g with no torque the vehicle hovers (position drag: at the
//!   origin, where A = −K·p vanishes; velocity drag: anywhere).
//! * Along the same open-loop flight, away from θ = ±90° and with unequal
//!   inertias, the plant and the paper's Euler–Lagrange form (eq. 19 with
//!   v = (U1/m)R(η)e₃ − g e₃, τ_η = Wᵀτ_B) give the same position and Euler
//!   angles, and the same η̈ at the same state:
//!   η̈ = W⁻¹(ω̇ − Ẇη̇) from the plant, M⁻¹(τ_η − Cη̇) from the model.

use flatloops::control::flatness::{euler_zyx, quaternion_zyx};
use flatloops::control::{RigidState, Wrench};
use flatloops::quadrotor::attitude::{body_to_euler_rate, w_dot_trig, w_trig};
use flatloops::quadrotor::mixer::Airframe;
use flatloops::quadrotor::{EulerTrig, Input, PaperModel, State};
use flatloops::{DragModel, Vehicle};
use flatloops_sim::disturb::paper_state;
use flatloops_sim::integrate::rk4_step;
use flatloops_sim::plant::rigid::{rigid_state, Actuation, PlantState, TruthPlant};
use nalgebra::{UnitQuaternion, Vector3};

mod common;

fn unequal() -> Vehicle {
    common::paper_with_inertia(8.0, 10.6, 15.0)
}

fn state(
    pos: Vector3<f64>,
    vel: Vector3<f64>,
    q: UnitQuaternion<f64>,
    w: Vector3<f64>,
) -> PlantState {
    PlantState {
        rigid: RigidState {
            position: pos,
            velocity: vel,
            attitude: q,
            omega: w,
        },
        rotors: [0.0; 4],
    }
}

#[test]
fn angular_momentum_and_energy_are_conserved_without_torque() {
    let v = common::paper_with_inertia(1.0, 2.0, 3.0);
    let plant = TruthPlant::new(v, DragModel::Velocity, Actuation::Wrench).unwrap();
    // Spin about the intermediate axis with a small perturbation: it flips.
    let x0 = state(
        Vector3::zeros(),
        Vector3::zeros(),
        quaternion_zyx(&Vector3::new(0.3, -0.2, 1.0)),
        Vector3::new(0.01, 3.0, 0.02),
    );
    let mut x = x0.to_vector();
    let l0 = plant.angular_momentum(&x);
    let j = Vector3::new(1.0, 2.0, 3.0);
    let ke = |x: &flatloops_sim::plant::rigid::PlantVector| {
        let w = x.fixed_rows::<3>(10).into_owned();
        0.5 * w.dot(&j.component_mul(&w))
    };
    let e0 = ke(&x);
    let w = Wrench::default();
    let h = 1e-3;
    let mut min_wy = f64::INFINITY;
    for k in 0..20_000 {
        plant.step(&mut x, &w, k as f64 * h, h);
        min_wy = min_wy.min(x[11]);
        let dl = (plant.angular_momentum(&x) - l0).norm() / l0.norm();
        assert!(dl < 1e-9, "step {k}: |ΔL|/|L| = {dl:e}");
        assert!((ke(&x) - e0).abs() / e0 < 1e-9);
    }
    // It did tumble: the body y rate reversed.
    assert!(min_wy < -2.5, "no flip: min ω_y = {min_wy}");
}

#[test]
fn quaternion_norm_stays_one() {
    let plant = TruthPlant::new(unequal(), DragModel::Velocity, Actuation::Wrench).unwrap();
    let mut x = state(
        Vector3::zeros(),
        Vector3::zeros(),
        UnitQuaternion::identity(),
        Vector3::new(2.0, -1.0, 4.0),
    )
    .to_vector();
    let h = 1e-3;
    let mut worst_raw: f64 = 0.0;
    for k in 0..10_000 {
        let t = k as f64 * h;
        let w = Wrench {
            thrust: 400.0,
            torque: Vector3::new((3.0 * t).sin(), (2.0 * t).cos(), 0.5) * 20.0,
        };
        // The drift of one step before renormalisation.
        let raw = flatloops_sim::integrate::rk4_step(
            &mut |_, s| Ok::<_, ()>(plant.derivative(s, &w).0),
            t,
            &x,
            h,
        )
        .unwrap();
        worst_raw = worst_raw.max((raw.fixed_rows::<4>(6).norm() - 1.0).abs());
        plant.step(&mut x, &w, t, h);
        let n = x.fixed_rows::<4>(6).norm();
        assert!((n - 1.0).abs() < 1e-15, "step {k}: |q| = {n}");
    }
    eprintln!("one-step quaternion norm drift before renormalising: {worst_raw:e}");
    assert!(worst_raw < 1e-10, "one-step drift {worst_raw:e}");
}

#[test]
fn hover_at_mg_stays_put() {
    let v = unequal();
    let hover = Wrench {
        thrust: v.mass * v.gravity,
        torque: Vector3::zeros(),
    };
    for (drag, p) in [
        (DragModel::Position, Vector3::zeros()),
        (DragModel::Velocity, Vector3::new(1.0, -2.0, 3.0)),
    ] {
        for actuation in [
            Actuation::Wrench,
            Actuation::Rotors {
                airframe: Airframe::paper(),
                motor_lag: true,
            },
        ] {
            let plant = TruthPlant::new(v, drag, actuation).unwrap();
            let mut s = state(
                p,
                Vector3::zeros(),
                UnitQuaternion::identity(),
                Vector3::zeros(),
            );
            s.rotors = [v.mass * v.gravity / 4.0; 4];
            let mut x = s.to_vector();
            for k in 0..10_000 {
                plant.step(&mut x, &hover, k as f64 * 1e-3, 1e-3);
            }
            let moved = (x.fixed_rows::<3>(0) - p).norm() + x.fixed_rows::<3>(3).norm();
            assert!(moved < 1e-12, "{drag:?} {actuation:?}: moved {moved:e}");
            assert!(x.fixed_rows::<3>(10).norm() < 1e-12);
        }
    }
}

/// Open-loop inputs: thrust and body torques, smooth in time.
fn inputs(t: f64, v: &Vehicle) -> Wrench {
    Wrench {
        thrust: v.mass * v.gravity * (1.0 + 0.2 * (0.7 * t).sin()),
        torque: Vector3::new(
            6.0 * (1.3 * t).sin(),
            -5.0 * (0.9 * t + 0.4).cos(),
            4.0 * (0.5 * t).sin(),
        ),
    }
}

/// The paper-form input for the same wrench at state `x`.
fn paper_input(x: &State, w: &Wrench, v: &Vehicle) -> Input {
    let eta = x.fixed_rows::<3>(3).into_owned();
    let t = EulerTrig::new(&eta);
    let acc =
        flatloops::quadrotor::attitude::rotation_trig(&t) * Vector3::z() * (w.thrust / v.mass)
            - Vector3::new(0.0, 0.0, v.gravity);
    let tau_eta = w_trig(&t).transpose() * w.torque;
    Input::new(acc[0], acc[1], acc[2], tau_eta[0], tau_eta[1], tau_eta[2])
}

/// For each drag model: the truth plant of `v` driven by a body wrench, and
/// the paper's model of the same vehicle.
fn plants_and_models(v: &Vehicle) -> [(DragModel, TruthPlant, PaperModel); 2] {
    [DragModel::Position, DragModel::Velocity].map(|drag| {
        let plant = TruthPlant::new(*v, drag, Actuation::Wrench).unwrap();
        (drag, plant, PaperModel::new(*v, drag))
    })
}

#[test]
fn euler_acceleration_agrees_with_the_euler_lagrange_form_along_a_flight() {
    let v = unequal();
    for (drag, plant, model) in plants_and_models(&v) {
        let eta0 = Vector3::new(0.2, -0.3, 0.5);
        let omega0 = w_trig(&EulerTrig::new(&eta0)) * Vector3::new(0.3, 0.4, -0.5);
        let mut xp = state(
            Vector3::new(1.0, -1.0, 2.0),
            Vector3::new(0.5, 0.2, -0.1),
            quaternion_zyx(&eta0),
            omega0,
        )
        .to_vector();
        let h = 1e-3;
        let mut max_theta: f64 = 0.0;
        let mut worst: f64 = 0.0;
        for k in 0..5_000 {
            let t = k as f64 * h;
            let w = inputs(t, &v);
            // The plant's state in the paper's coordinates.
            let xm = paper_state(&rigid_state(&xp)).unwrap();
            let eta = xm.fixed_rows::<3>(3).into_owned();
            let eta_dot = xm.fixed_rows::<3>(9).into_owned();
            let tr = EulerTrig::new(&eta);
            let w_inv = body_to_euler_rate(&eta).unwrap();
            let dm = model.derivative(&xm, &paper_input(&xm, &w, &v)).unwrap();
            let dp = plant.derivative(&xp, &w).0;
            let omega_dot = dp.fixed_rows::<3>(10).into_owned();
            let eta_ddot = w_inv * (omega_dot - w_dot_trig(&tr, &eta_dot) * eta_dot);
            let scale = 1.0 + dm.fixed_rows::<3>(9).norm();
            worst = worst.max((eta_ddot - dm.fixed_rows::<3>(9)).norm() / scale);
            worst = worst.max((dp.fixed_rows::<3>(3) - dm.fixed_rows::<3>(6)).norm());
            max_theta = max_theta.max(eta[1].abs());
            plant.step(&mut xp, &w, t, h);
        }
        eprintln!("{drag:?}: max θ {max_theta:.3} rad, worst η̈/acceleration mismatch {worst:e}");
        assert!(max_theta > 0.3 && max_theta < 1.3, "θ range {max_theta}");
        assert!(
            worst < 1e-12,
            "{drag:?}: η̈ / acceleration disagree by {worst:e}"
        );
    }
}

#[test]
fn same_flight_same_trajectory_with_held_inputs() {
    let v = unequal();
    for (drag, plant, model) in plants_and_models(&v) {
        let eta0 = Vector3::new(-0.1, 0.25, -2.0);
        let eta_dot0 = Vector3::new(-0.2, 0.3, 0.6);
        let omega0 = w_trig(&EulerTrig::new(&eta0)) * eta_dot0;
        let p0 = Vector3::new(0.0, 2.0, 1.0);
        let v0 = Vector3::new(-0.3, 0.1, 0.4);
        let mut xp = state(p0, v0, quaternion_zyx(&eta0), omega0).to_vector();
        let mut xm = State::zeros();
        xm.fixed_rows_mut::<3>(0).copy_from(&p0);
        xm.fixed_rows_mut::<3>(3).copy_from(&eta0);
        xm.fixed_rows_mut::<3>(6).copy_from(&v0);
        xm.fixed_rows_mut::<3>(9).copy_from(&eta_dot0);
        let h = 1e-3;
        let (mut worst_pos, mut worst_eta): (f64, f64) = (0.0, 0.0);
        let mut max_theta: f64 = 0.0;
        for k in 0..5_000 {
            let t = k as f64 * h;
            // The same body wrench held over the step in both: in the model
            // it is mapped to (v, τ_η) at each stage's own attitude.
            let w = inputs(t, &v);
            plant.step(&mut xp, &w, t, h);
            xm = rk4_step(
                &mut |_, s: &State| model.derivative(s, &paper_input(s, &w, &v)),
                t,
                &xm,
                h,
            )
            .unwrap();
            max_theta = max_theta.max(xm[4].abs());
            let eta_p = euler_zyx(&rigid_state(&xp).attitude);
            worst_pos = worst_pos.max((xp.fixed_rows::<3>(0) - xm.fixed_rows::<3>(0)).norm());
            let mut de = eta_p - xm.fixed_rows::<3>(3);
            de[2] = flatloops::control::flatness::wrap_pi(de[2]);
            worst_eta = worst_eta.max(de.norm());
        }
        eprintln!("{drag:?}: max θ {max_theta:.3}, |Δp| {worst_pos:e} m, |Δη| {worst_eta:e} rad");
        assert!(max_theta > 0.3 && max_theta < 1.3, "θ range {max_theta}");
        // Two RK4 discretisations of the same ODE in different coordinates:
        // both O(h⁴) accurate, so they agree to ~1e-9 over 5 s.
        assert!(
            worst_pos < 1e-8,
            "{drag:?}: position differs by {worst_pos:e}"
        );
        assert!(
            worst_eta < 1e-8,
            "{drag:?}: Euler angles differ by {worst_eta:e}"
        );
    }
}
