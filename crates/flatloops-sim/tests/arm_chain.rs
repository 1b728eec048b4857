//! The generic chain on the two-link arm converges as the closed form says:
//! with q̃ = q − q*, e₂ = q̇ − q̇₂*, q̃(t) = q̃(0)e^{−k₁t} + e₂(0)(e^{−k₂t} − e^{−k₁t})/(k₁ − k₂).

use flatloops::arm::TwoLinkArm;
use flatloops::chain::{derivatives, values, SuccessiveLoops};
use flatloops_sim::arm::{fly_arm, joint_reference};
use nalgebra::Vector2;

#[test]
fn arm_tracking_error_follows_the_closed_form() {
    let arm = TwoLinkArm::uniform_rods();
    let (k1, k2) = (Vector2::new(3.0, 2.0), Vector2::new(6.0, 5.0));
    let ctl = SuccessiveLoops::new([k1, k2]).unwrap();
    let q0 = Vector2::new(0.3, -0.2);
    let qd0 = Vector2::new(0.0, 0.1);
    let log = fly_arm(&arm, &ctl, &joint_reference, q0, qd0, 1e-3, 8.0).unwrap();
    let sp0 = joint_reference(0.0);
    let e1_0 = q0 - values(&sp0);
    let e2_0 = qd0 - (derivatives(&sp0, 1) - k1.component_mul(&e1_0));
    let mut worst: f64 = 0.0;
    for s in &log {
        let sp = values(&joint_reference(s.t));
        for i in 0..2 {
            let (a, b) = (k1[i], k2[i]);
            let e = e1_0[i] * (-a * s.t).exp()
                + e2_0[i] * ((-b * s.t).exp() - (-a * s.t).exp()) / (a - b);
            worst = worst.max((s.q[i] - sp[i] - e).abs());
        }
    }
    assert!(worst < 1e-8, "deviation from closed form {worst:e}");
    let last = log.last().unwrap();
    assert!((last.q - values(&joint_reference(last.t))).amax() < 1e-6);
}
