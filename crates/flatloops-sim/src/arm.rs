//! Flights of the two-link arm under the generic successive-loops chain.

use crate::integrate::rk4_step;
use flatloops::arm::TwoLinkArm;
use flatloops::chain::{block_rate, vector_jet, ChainError, SuccessiveLoops, Taylor};
use nalgebra::{SVector, Vector2};

/// One logged instant of an arm flight.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ArmSample {
    /// Time \[s\].
    pub t: f64,
    /// Joint angles \[rad\].
    pub q: Vector2<f64>,
    /// Joint rates \[rad/s\].
    pub qd: Vector2<f64>,
    /// Joint torques \[N·m\].
    pub tau: Vector2<f64>,
}

/// A smooth joint reference: q₁* = 0.5 sin(0.8t), q₂* = 0.3 + 0.4 cos(1.1t).
pub fn joint_reference(t: f64) -> JointSetpoint {
    let (w1, w2) = (0.8, 1.1);
    vector_jet(&[
        Vector2::new(0.5 * (w1 * t).sin(), 0.3 + 0.4 * (w2 * t).cos()),
        Vector2::new(0.5 * w1 * (w1 * t).cos(), -0.4 * w2 * (w2 * t).sin()),
        Vector2::new(
            -0.5 * w1 * w1 * (w1 * t).sin(),
            -0.4 * w2 * w2 * (w2 * t).cos(),
        ),
    ])
}

/// A joint setpoint with two derivatives.
pub type JointSetpoint = SVector<Taylor<3>, 2>;

/// Flies the arm from (q0, qd0) with the control evaluated at every RK4
/// stage, logging every step.
pub fn fly_arm(
    arm: &TwoLinkArm,
    ctl: &SuccessiveLoops<2, 2>,
    reference: &dyn Fn(f64) -> JointSetpoint,
    q0: Vector2<f64>,
    qd0: Vector2<f64>,
    h: f64,
    secs: f64,
) -> Result<Vec<ArmSample>, ChainError> {
    let mut x = SVector::<f64, 4>::new(q0[0], q0[1], qd0[0], qd0[1]);
    let n = (secs / h).round() as usize;
    let mut log = Vec::with_capacity(n + 1);
    let split = |x: &SVector<f64, 4>| (Vector2::new(x[0], x[1]), Vector2::new(x[2], x[3]));
    for i in 0..=n {
        let t = i as f64 * h;
        let (q, qd) = split(&x);
        let tau = ctl.control(arm, &[q, qd], &reference(t))?.u;
        log.push(ArmSample { t, q, qd, tau });
        if i == n {
            break;
        }
        x = rk4_step(
            &mut |tt, xx: &SVector<f64, 4>| {
                let (q, qd) = split(xx);
                let u = ctl.control(arm, &[q, qd], &reference(tt))?.u;
                let qdd = block_rate(arm, 1, &[q, qd], &u);
                Ok(SVector::<f64, 4>::new(qd[0], qd[1], qdd[0], qdd[1]))
            },
            t,
            &x,
            h,
        )?;
    }
    Ok(log)
}
