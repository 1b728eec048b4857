//! The successive-loops chain on a second system (the paper's Remark 2): a
//! two-link planar arm tracking a smooth joint trajectory.
//!
//! Run with `cargo run -p flatloops-sim --example two_link_arm`.

use flatloops::arm::TwoLinkArm;
use flatloops::chain::{values, SuccessiveLoops};
use flatloops_sim::arm::{fly_arm, joint_reference};
use nalgebra::Vector2;

fn main() {
    let arm = TwoLinkArm::uniform_rods();
    let ctl = SuccessiveLoops::new([Vector2::new(3.0, 3.0), Vector2::new(6.0, 6.0)])
        .expect("positive gains");
    let q0 = Vector2::new(0.3, -0.2); // start off the reference
    let log = fly_arm(
        &arm,
        &ctl,
        &joint_reference,
        q0,
        Vector2::zeros(),
        1e-3,
        10.0,
    )
    .expect("arm flight");
    println!(
        "{:>6} {:>12} {:>12} {:>12} {:>12}",
        "t [s]", "q1 err", "q2 err", "tau1 [Nm]", "tau2 [Nm]"
    );
    for s in log.iter().step_by(1000) {
        let sp = values(&joint_reference(s.t));
        println!(
            "{:6.2} {:12.3e} {:12.3e} {:12.4} {:12.4}",
            s.t,
            s.q[0] - sp[0],
            s.q[1] - sp[1],
            s.tau[0],
            s.tau[1]
        );
    }
}
