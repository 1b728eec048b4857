//! Flights of the two-link arm under the generic successive-loops chain,
//! flown by [`crate::simulate`].

use crate::simulate::{simulate, Clock, ClosedLoop, ControlMode, Halt, Stage, StopReason, Stopped};
use flatloops::arm::TwoLinkArm;
use flatloops::chain::{block_rate, vector_jet, SuccessiveLoops, Taylor};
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
    let x0 = SVector::<f64, 4>::new(q0[0], q0[1], qd0[0], qd0[1]);
    let clock = Clock {
        steps: (secs / h).round() as usize,
        step: h,
        control: ControlMode::Continuous,
        steps_per_update: 1,
    };
    let mut log = Vec::with_capacity(clock.steps + 1);
    let mut system = ArmLoop {
        arm,
        ctl,
        reference,
    };
    let (_, outcome) = simulate(&mut system, &clock, x0, |s| log.push(*s));
    outcome.result()?;
    Ok(log)
}

/// The arm and its chain as the simulator's closed loop.
struct ArmLoop<'a> {
    arm: &'a TwoLinkArm,
    ctl: &'a SuccessiveLoops<2, 2>,
    reference: &'a dyn Fn(f64) -> JointSetpoint,
}

fn split(x: &SVector<f64, 4>) -> (Vector2<f64>, Vector2<f64>) {
    (Vector2::new(x[0], x[1]), Vector2::new(x[2], x[3]))
}

impl ArmLoop<'_> {
    fn torque(&self, t: f64, x: &SVector<f64, 4>) -> Result<Vector2<f64>, Halt> {
        let (q, qd) = split(x);
        match self.ctl.control(self.arm, &[q, qd], &(self.reference)(t)) {
            Ok(out) => Ok(out.u),
            Err(_) => Err(Halt {
                t,
                reason: StopReason::SingularInput,
            }),
        }
    }
}

impl ClosedLoop<4> for ArmLoop<'_> {
    type Command = Vector2<f64>;
    type Applied = Vector2<f64>;
    type Sample = ArmSample;

    fn initial_command(&self) -> Vector2<f64> {
        Vector2::zeros()
    }

    fn update(&mut self, t: f64, _dt: f64, x: &SVector<f64, 4>) -> Result<Vector2<f64>, Halt> {
        self.torque(t, x)
    }

    fn before_step(
        &mut self,
        _k: usize,
        t: f64,
        x: &SVector<f64, 4>,
        _held: &Vector2<f64>,
        _due: bool,
    ) -> Result<Option<ArmSample>, Halt> {
        let (q, qd) = split(x);
        let tau = self.torque(t, x)?;
        Ok(Some(ArmSample { t, q, qd, tau }))
    }

    fn actuate(&self, _t: f64, _x: &SVector<f64, 4>, tau: &Vector2<f64>) -> Vector2<f64> {
        *tau
    }

    fn derivative(
        &self,
        _t: f64,
        x: &SVector<f64, 4>,
        tau: &Vector2<f64>,
    ) -> Result<SVector<f64, 4>, Halt> {
        let (q, qd) = split(x);
        let qdd = block_rate(self.arm, 1, &[q, qd], tau);
        Ok(SVector::<f64, 4>::new(qd[0], qd[1], qdd[0], qdd[1]))
    }

    fn stage(
        &mut self,
        t: f64,
        _dt: f64,
        x: &SVector<f64, 4>,
    ) -> Result<Stage<4, Vector2<f64>, Vector2<f64>>, Halt> {
        let tau = self.torque(t, x)?;
        Ok(Stage {
            derivative: self.derivative(t, x, &tau)?,
            command: tau,
            applied: tau,
        })
    }
}
