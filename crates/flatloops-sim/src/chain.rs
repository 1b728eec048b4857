//! Flights of any instance of the generic successive-loops chain (the
//! two-link arm, the flexible-joint arm, …) with an exact model, flown by
//! [`crate::simulate`]: continuous or held control.
//!
//! The plant is the chain's own block form, `ẋᵢ = fᵢ + gᵢ·xᵢ₊₁` (last
//! block: `·u`); the simulator's state stacks the blocks,
//! `[x₀, x₁, …, x_{B−1}]`, each of dimension N, so `D = N·B`.
//!
//! ```
//! use flatloops::arm::TwoLinkArm;
//! use flatloops::chain::{vector_jet, SuccessiveLoops};
//! use flatloops_sim::chain::fly_chain;
//! use flatloops_sim::simulate::{Clock, ControlMode};
//! use nalgebra::Vector2;
//!
//! let arm = TwoLinkArm::uniform_rods();
//! let ctl = SuccessiveLoops::new([Vector2::new(3.0, 3.0), Vector2::new(6.0, 6.0)]).unwrap();
//! // Hold the pose q* = (0.2, -0.1) from 0.1 rad off.
//! let target = Vector2::new(0.2, -0.1);
//! let z = Vector2::zeros();
//! let reference = move |_t: f64| vector_jet::<2, 3>(&[target, z, z]);
//! let clock = Clock { steps: 2000, step: 1e-3, control: ControlMode::Continuous, steps_per_update: 1 };
//! let x0 = [target + Vector2::new(0.1, 0.1), z];
//! let mut last = None;
//! let outcome = fly_chain::<_, 2, 2, 3, 4>(&arm, &ctl, &reference, x0, &clock, 100, |s| last = Some(*s));
//! assert!(outcome.is_completed());
//! let last = last.unwrap();
//! assert_eq!(last.t, 2.0);
//! assert!(last.errors[0].amax() < 1e-2);
//! ```

use crate::simulate::{simulate, Clock, ClosedLoop, ControlMode, Halt, Outcome, Stage, StopReason};
use flatloops::chain::{block_rate, Blocks, ChainError, ChainOutput, SuccessiveLoops, Taylor};
use nalgebra::SVector;

/// A chain's block states `[x₀, …, x_{B−1}]`.
pub type BlockStates<const N: usize, const B: usize> = [SVector<f64, N>; B];

/// One logged instant of a chain flight.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ChainSample<const N: usize, const B: usize> {
    /// Time \[s\].
    pub t: f64,
    /// The block states xᵢ.
    pub x: BlockStates<N, B>,
    /// The block setpoints xᵢ*: the reference for block 0, block i−1's
    /// virtual control for block i.
    pub setpoints: BlockStates<N, B>,
    /// The block errors eᵢ = xᵢ − xᵢ*.
    pub errors: BlockStates<N, B>,
    /// The input acting on the last block (the held command under held
    /// control).
    pub u: SVector<f64, N>,
}

/// The state whose block errors at time t are `e` for the reference jet
/// `reference` (x₀* and at least B derivatives): block by block, xᵢ = xᵢ* +
/// eᵢ, since xᵢ* depends on x₀ … xᵢ₋₁ only.
pub fn state_with_errors<Sys, const N: usize, const B: usize, const R: usize>(
    sys: &Sys,
    ctl: &SuccessiveLoops<N, B>,
    reference: &SVector<Taylor<R>, N>,
    e: &BlockStates<N, B>,
) -> Result<BlockStates<N, B>, ChainError>
where
    Sys: Blocks<N, B>,
{
    let mut x = [SVector::zeros(); B];
    for i in 0..B {
        x[i] = ctl.control(sys, &x, reference)?.setpoint(i) + e[i];
    }
    Ok(x)
}

/// Flies the chain `sys` under `ctl` from the block states `x0` with
/// `clock`, passing a sample every `every` steps (and the last instant when
/// it falls on one) to `sink`. `D` must be `N·B`. A stop (the controller
/// could not invert a block, or the state or input went non-finite) names
/// its time and the last finite block states.
pub fn fly_chain<Sys, const N: usize, const B: usize, const R: usize, const D: usize>(
    sys: &Sys,
    ctl: &SuccessiveLoops<N, B>,
    reference: &dyn Fn(f64) -> SVector<Taylor<R>, N>,
    x0: BlockStates<N, B>,
    clock: &Clock,
    every: usize,
    sink: impl FnMut(&ChainSample<N, B>),
) -> Outcome<BlockStates<N, B>>
where
    Sys: Blocks<N, B>,
{
    let mut system = ChainLoop::<Sys, N, B, R> {
        sys,
        ctl,
        reference,
        held: clock.control == ControlMode::Held,
        every: every.max(1),
    };
    let (_, outcome) = simulate::<D, _>(&mut system, clock, stack(&x0), sink);
    outcome.map(|x| unstack(&x))
}

fn stack<const N: usize, const B: usize, const D: usize>(x: &BlockStates<N, B>) -> SVector<f64, D> {
    const { assert!(D == N * B, "the state stacks B blocks of dimension N") };
    SVector::from_fn(|k, _| x[k / N][k % N])
}

fn unstack<const N: usize, const B: usize, const D: usize>(
    x: &SVector<f64, D>,
) -> BlockStates<N, B> {
    const { assert!(D == N * B, "the state stacks B blocks of dimension N") };
    core::array::from_fn(|i| SVector::from_fn(|j, _| x[i * N + j]))
}

/// A chain and its controller as the simulator's closed loop.
struct ChainLoop<'a, Sys, const N: usize, const B: usize, const R: usize> {
    sys: &'a Sys,
    ctl: &'a SuccessiveLoops<N, B>,
    reference: &'a dyn Fn(f64) -> SVector<Taylor<R>, N>,
    held: bool,
    every: usize,
}

impl<Sys: Blocks<N, B>, const N: usize, const B: usize, const R: usize>
    ChainLoop<'_, Sys, N, B, R>
{
    fn control(&self, t: f64, x: &BlockStates<N, B>) -> Result<ChainOutput<N, B>, Halt> {
        let halt = |reason| Halt { t, reason };
        let out = self
            .ctl
            .control(self.sys, x, &(self.reference)(t))
            .map_err(|_| halt(StopReason::SingularInput))?;
        if out.u.iter().all(|v| v.is_finite()) {
            Ok(out)
        } else {
            Err(halt(StopReason::NonFiniteCommand))
        }
    }

    /// The block form's rate: `ẋᵢ = fᵢ + gᵢ·xᵢ₊₁`, the last block driven by u.
    fn rate<const D: usize>(&self, x: &SVector<f64, D>, u: &SVector<f64, N>) -> SVector<f64, D> {
        let xb: BlockStates<N, B> = unstack(x);
        let rates: BlockStates<N, B> = core::array::from_fn(|i| {
            let next = if i + 1 < B { &xb[i + 1] } else { u };
            block_rate(self.sys, i, &xb, next)
        });
        stack(&rates)
    }
}

impl<Sys: Blocks<N, B>, const N: usize, const B: usize, const R: usize, const D: usize>
    ClosedLoop<D> for ChainLoop<'_, Sys, N, B, R>
{
    type Command = SVector<f64, N>;
    type Applied = SVector<f64, N>;
    type Sample = ChainSample<N, B>;

    fn initial_command(&self) -> SVector<f64, N> {
        SVector::zeros()
    }

    fn update(&mut self, t: f64, _dt: f64, x: &SVector<f64, D>) -> Result<SVector<f64, N>, Halt> {
        Ok(self.control(t, &unstack(x))?.u)
    }

    fn before_step(
        &mut self,
        k: usize,
        t: f64,
        x: &SVector<f64, D>,
        held: &SVector<f64, N>,
        _due: bool,
    ) -> Result<Option<ChainSample<N, B>>, Halt> {
        if k % self.every != 0 {
            return Ok(None);
        }
        let xb = unstack(x);
        let out = self.control(t, &xb)?;
        Ok(Some(ChainSample {
            t,
            x: xb,
            setpoints: core::array::from_fn(|i| out.setpoint(i)),
            errors: out.errors,
            u: if self.held { *held } else { out.u },
        }))
    }

    fn actuate(&self, _t: f64, _x: &SVector<f64, D>, u: &SVector<f64, N>) -> SVector<f64, N> {
        *u
    }

    fn derivative(
        &self,
        _t: f64,
        x: &SVector<f64, D>,
        u: &SVector<f64, N>,
    ) -> Result<SVector<f64, D>, Halt> {
        Ok(self.rate(x, u))
    }

    fn stage(
        &mut self,
        t: f64,
        _dt: f64,
        x: &SVector<f64, D>,
    ) -> Result<Stage<D, SVector<f64, N>, SVector<f64, N>>, Halt> {
        let u = self.control(t, &unstack(x))?.u;
        Ok(Stage {
            derivative: self.rate(x, &u),
            command: u,
            applied: u,
        })
    }
}
