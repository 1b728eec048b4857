//! Integrator checks: RK4's fourth order, Dormand–Prince against a closed
//! form, and conservation of rotational energy by the Euler-Lagrange model.
//!
//! With no input and no drag the rotational dynamics M(η)η̈ + C(η,η̇)η̇ = 0
//! conserve T = ½ η̇ᵀ M(η) η̇ (Ṁ − 2C is skew-symmetric, so η̇ᵀ(Mη̈ + ½Ṁη̇) = 0).

use flatloops::quadrotor::rotational::rotational_energy;
use flatloops::quadrotor::{EulerTrig, Input, PaperModel, State};
use flatloops::{DragModel, Vehicle};
use flatloops_sim::integrate::{dopri5, rk4_step, DopriSettings};
use nalgebra::{SVector, Vector3};

fn tumbling() -> (PaperModel, State) {
    let v = Vehicle {
        ixx: 6.0,
        iyy: 10.6,
        izz: 15.0,
        kx: 0.0,
        ky: 0.0,
        kz: 0.0,
        ..Vehicle::paper()
    };
    let mut x = State::zeros();
    x[3] = 0.3;
    x[4] = -0.2;
    x[5] = 0.1;
    x[9] = 0.4;
    x[10] = 0.25;
    x[11] = -0.3;
    (PaperModel::new(v, DragModel::Velocity), x)
}

fn energy(m: &PaperModel, x: &State) -> f64 {
    let eta = Vector3::new(x[3], x[4], x[5]);
    rotational_energy(
        &m.vehicle,
        &EulerTrig::new(&eta),
        &Vector3::new(x[9], x[10], x[11]),
    )
}

fn fly_rk4(m: &PaperModel, x0: &State, h: f64, secs: f64) -> State {
    let mut x = *x0;
    let u = Input::zeros();
    let n = (secs / h).round() as usize;
    for i in 0..n {
        x = rk4_step(&mut |_, s: &State| m.derivative(s, &u), i as f64 * h, &x, h).unwrap();
    }
    x
}

#[test]
fn rotational_energy_is_conserved_over_a_long_flight() {
    let (m, x0) = tumbling();
    let e0 = energy(&m, &x0);
    let x = fly_rk4(&m, &x0, 1e-3, 100.0);
    let drift = (energy(&m, &x) - e0).abs() / e0;
    assert!(drift < 1e-9, "relative energy drift {drift:e}");
}

#[test]
fn rk4_error_falls_sixteenfold_when_the_step_halves() {
    let (m, x0) = tumbling();
    let reference = fly_rk4(&m, &x0, 1e-3 / 8.0, 5.0);
    let e1 = (fly_rk4(&m, &x0, 0.02, 5.0) - reference).norm();
    let e2 = (fly_rk4(&m, &x0, 0.01, 5.0) - reference).norm();
    let ratio = e1 / e2;
    assert!(
        (13.0..19.0).contains(&ratio),
        "error ratio {ratio} (e1 = {e1:e}, e2 = {e2:e})"
    );
}

#[test]
fn dopri_matches_rk4_and_a_closed_form() {
    // Harmonic oscillator: x(t) = cos t.
    let mut f = |_t: f64, x: &SVector<f64, 2>| Ok::<_, ()>(SVector::<f64, 2>::new(x[1], -x[0]));
    let (x, steps) = dopri5(
        &mut f,
        0.0,
        &SVector::<f64, 2>::new(1.0, 0.0),
        10.0,
        &DopriSettings::default(),
    )
    .unwrap();
    assert!(
        (x[0] - 10f64.cos()).abs() < 1e-8 && (x[1] + 10f64.sin()).abs() < 1e-8,
        "{x:?}"
    );
    assert!(steps > 10);
    // The tumbling quadrotor: adaptive and fixed-step agree.
    let (m, x0) = tumbling();
    let u = Input::zeros();
    let (xd, _) = dopri5(
        &mut |_, s: &State| m.derivative(s, &u),
        0.0,
        &x0,
        5.0,
        &DopriSettings::default(),
    )
    .unwrap();
    let xr = fly_rk4(&m, &x0, 1e-3, 5.0);
    assert!((xd - xr).amax() < 1e-9, "{:e}", (xd - xr).amax());
}
