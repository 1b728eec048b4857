//! Flights of the flexible-joint arm (one link or two; see
//! [`flatloops::flexjoint`]) under the four-block successive loops, flown by
//! [`crate::simulate`] as a [`crate::chain`] flight.
//!
//! The reference is one [`Signal`] per joint for the link angles q₁*; the
//! chain needs it with four derivatives, which the signals give exactly.
//!
//! ```
//! use flatloops::chain::SuccessiveLoops;
//! use flatloops::flexjoint::FlexibleJoint;
//! use flatloops::trajectory::Signal;
//! use flatloops_sim::flexjoint::fly_flexible_joint;
//! use flatloops_sim::simulate::{Clock, ControlMode};
//! use nalgebra::Vector1;
//!
//! let arm = FlexibleJoint::single_link();
//! let ctl = SuccessiveLoops::new([3.0, 4.0, 6.0, 8.0].map(Vector1::new)).unwrap();
//! let reference = [Signal::Sine { offset: 0.2, amplitude: 0.3, period: 2.0, phase: 0.0 }];
//! let e0 = [Vector1::new(0.05), Vector1::zeros(), Vector1::zeros(), Vector1::zeros()];
//! let clock = Clock { steps: 3000, step: 1e-3, control: ControlMode::Continuous, steps_per_update: 1 };
//! let mut last = None;
//! let outcome = fly_flexible_joint::<_, 1, 4>(&arm, &ctl, &reference, &e0, &clock, 10, |s| last = Some(*s))
//!     .unwrap();
//! assert!(outcome.is_completed());
//! assert!(last.unwrap().errors[0][0].abs() < 1e-3);
//! ```

use crate::chain::{fly_chain, state_with_errors, BlockStates, ChainSample};
use crate::simulate::{Clock, Outcome};
use flatloops::chain::{vector_jet, ChainError, SuccessiveLoops, Taylor};
use flatloops::flexjoint::{FlexibleJoint, RigidLinks};
use flatloops::trajectory::Signal;
use nalgebra::SVector;

/// The link-angle reference q₁* of N joints with its four derivatives.
pub fn joint_signals<const N: usize>(signals: &[Signal; N], t: f64) -> SVector<Taylor<5>, N> {
    let d = signals.map(|s| s.derivatives(t));
    let jet: [SVector<f64, N>; 5] = core::array::from_fn(|k| SVector::from_fn(|j, _| d[j][k]));
    vector_jet::<N, 5>(&jet)
}

/// Flies the arm from the block errors `e0` = `[q₁ − q₁*, q̇₁ − q̇₁*, q₂ −
/// q₂*, q̇₂ − q̇₂*]` at t = 0 (each setpoint the chain's, given the blocks
/// before it) with `clock`, passing a sample every `every` steps to `sink`.
/// `D` must be `4·N`. The error is the chain's when the initial state
/// cannot be built (a singular block at t = 0).
pub fn fly_flexible_joint<L, const N: usize, const D: usize>(
    arm: &FlexibleJoint<L, N>,
    ctl: &SuccessiveLoops<N, 4>,
    reference: &[Signal; N],
    e0: &BlockStates<N, 4>,
    clock: &Clock,
    every: usize,
    sink: impl FnMut(&ChainSample<N, 4>),
) -> Result<Outcome<BlockStates<N, 4>>, ChainError>
where
    L: RigidLinks<N>,
{
    let signal = |t: f64| joint_signals(reference, t);
    let x0 = state_with_errors(arm, ctl, &signal(0.0), e0)?;
    Ok(fly_chain::<_, N, 4, 5, D>(
        arm, ctl, &signal, x0, clock, every, sink,
    ))
}
