//! Flights of the two-link arm under the generic successive-loops chain,
//! flown by [`crate::simulate`] as a [`crate::chain`] flight.

use crate::chain::fly_chain;
use crate::simulate::{Clock, ControlMode, Stopped};
use flatloops::arm::TwoLinkArm;
use flatloops::chain::{vector_jet, SuccessiveLoops, Taylor};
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
/// stage, logging every step. A stop (the controller could not invert the
/// arm's inertia) names its time and the last state `[q, q̇]`.
pub fn fly_arm(
    arm: &TwoLinkArm,
    ctl: &SuccessiveLoops<2, 2>,
    reference: &dyn Fn(f64) -> JointSetpoint,
    q0: Vector2<f64>,
    qd0: Vector2<f64>,
    h: f64,
    secs: f64,
) -> Result<Vec<ArmSample>, Stopped<SVector<f64, 4>>> {
    let clock = Clock {
        steps: (secs / h).round() as usize,
        step: h,
        control: ControlMode::Continuous,
        steps_per_update: 1,
    };
    let mut log = Vec::with_capacity(clock.steps + 1);
    let outcome = fly_chain::<_, 2, 2, 3, 4>(arm, ctl, reference, [q0, qd0], &clock, 1, |s| {
        log.push(ArmSample {
            t: s.t,
            q: s.x[0],
            qd: s.x[1],
            tau: s.u,
        })
    });
    outcome
        .map(|[q, qd]| SVector::<f64, 4>::new(q[0], q[1], qd[0], qd[1]))
        .result()?;
    Ok(log)
}
