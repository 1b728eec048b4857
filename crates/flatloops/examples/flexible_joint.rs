//! Flies the two-link arm with elastic joints (Spong's reduced model) for
//! four seconds under the successive-loops controller and prints the
//! tracking errors, spring deflections and motor torques at a few times.
//!
//! The arm starts at rest, hanging straight down with relaxed springs; the
//! reference for the link angles swings both links about a raised pose.
//! Integration is classical RK4 with a 1 ms step, the control evaluated at
//! every stage (continuous-time control).
//!
//! Run with `cargo run -p flatloops --example flexible_joint`.

use core::f64::consts::FRAC_PI_2;
use flatloops::chain::{vector_jet, SuccessiveLoops};
use flatloops::flexjoint::{FlexibleJoint, TWO_LINK_REFERENCE};
use nalgebra::{SVector, Vector2};

type State = [SVector<f64, 2>; 4];

fn main() {
    let arm = FlexibleJoint::two_link();
    arm.check().expect("parameters");
    // Gains K₀ … K₃ [1/s] for the blocks q₁, q̇₁, q₂, q̇₂.
    let ctl = SuccessiveLoops::new([
        Vector2::new(3.0, 3.0),
        Vector2::new(4.0, 4.0),
        Vector2::new(6.0, 6.0),
        Vector2::new(8.0, 8.0),
    ])
    .expect("positive gains");
    let reference = TWO_LINK_REFERENCE;
    let control = |t: f64, x: &State| {
        let d = reference.map(|s| s.derivatives(t));
        let jet: [SVector<f64, 2>; 5] = core::array::from_fn(|k| Vector2::new(d[0][k], d[1][k]));
        ctl.control(&arm, x, &vector_jet::<2, 5>(&jet))
            .expect("the arm's D(q) is never singular")
    };
    let rate = |t: f64, x: &State| {
        let u = control(t, x).u;
        arm.state_rate(x, &u).expect("D(q) is invertible")
    };

    let hanging = Vector2::new(-FRAC_PI_2, 0.0);
    let z = Vector2::zeros();
    let mut x: State = [hanging, z, hanging, z];
    let dt: f64 = 1e-3;
    let prints: [f64; 8] = [0.0, 0.1, 0.25, 0.5, 1.0, 2.0, 3.0, 4.0];
    let steps = (prints[prints.len() - 1] / dt).round() as usize;

    let (k, j) = (arm.stiffness, arm.motor_inertia);
    println!(
        "two-link arm, elastic joints: K = diag({}, {}) N·m/rad, J = diag({}, {}) kg·m²",
        k[0], k[1], j[0], j[1]
    );
    println!(
        "{:>5}  {:>21}  {:>21}  {:>21}  {:>21}",
        "t [s]", "q₁ − q₁* [rad]", "q̇₂ − q̇₂* [rad/s]", "q₁ − q₂ [rad]", "u [N·m]"
    );
    let mut next = 0;
    let mut peak = 0.0f64;
    for n in 0..=steps {
        let t = n as f64 * dt;
        let out = control(t, &x);
        peak = peak.max(out.u.amax());
        if next < prints.len() && (t - prints[next]).abs() < 0.5 * dt {
            let (e0, e3, d) = (out.errors[0], out.errors[3], x[0] - x[2]);
            println!(
                "{t:>5.2}  {:>10.2e} {:>10.2e}  {:>10.2e} {:>10.2e}  {:>10.2e} {:>10.2e}  {:>10.3} {:>10.3}",
                e0[0], e0[1], e3[0], e3[1], d[0], d[1], out.u[0], out.u[1]
            );
            next += 1;
        }
        if n == steps {
            break;
        }
        // RK4, control at every stage.
        let axpy = |s: f64, k: &State| -> State { core::array::from_fn(|i| x[i] + k[i] * s) };
        let k1 = rate(t, &x);
        let k2 = rate(t + 0.5 * dt, &axpy(0.5 * dt, &k1));
        let k3 = rate(t + 0.5 * dt, &axpy(0.5 * dt, &k2));
        let k4 = rate(t + dt, &axpy(dt, &k3));
        x = core::array::from_fn(|i| {
            x[i] + (k1[i] + k2[i] * 2.0 + k3[i] * 2.0 + k4[i]) * (dt / 6.0)
        });
    }
    println!("peak |u| over the flight: {peak:.2} N·m");
}
