//! The one flight loop: fixed-step RK4 over any closed loop of a plant and a
//! controller, with the control held over a control period or evaluated at
//! every RK4 stage, logging to a sink or keeping a summary only. Every
//! flight of the crate — the paper form ([`crate::flight`]), the truth plant
//! on four rotors with its disturbances, sensors and estimators
//! ([`crate::plant::realizable`], [`crate::disturb`]) and the two-link arm
//! ([`crate::arm`]) — is a [`ClosedLoop`] flown by [`simulate`].
//!
//! The loop, for k = 0, 1, …, N at t = k·h:
//!
//! 1. [`ClosedLoop::begin`] (measure the state, check for divergence);
//! 2. with held control, every `steps_per_update` steps (not at t = N·h):
//!    [`ClosedLoop::update`] computes the command held over the period;
//! 3. [`ClosedLoop::before_step`] may log a sample of the state at t;
//! 4. unless k = N, one RK4 step: held, the actuators respond once
//!    ([`ClosedLoop::actuate`]) and [`ClosedLoop::held_step`] integrates
//!    [`ClosedLoop::derivative`] over the four stages; continuous, [`ClosedLoop::stage`] runs the controller
//!    at every stage, the first with `dt = h`, the other three with `dt = 0`;
//!    then [`ClosedLoop::finish_step`];
//! 5. [`ClosedLoop::after_step`] may log a sample of the state at t with the
//!    command and the actuators' response over the step;
//! 6. [`ClosedLoop::check`] judges the new state.
//!
//! Any hook may stop the flight with a [`Halt`] (time and reason); the
//! outcome is then [`Outcome::Stopped`] with the state at the start of that
//! step, the last finite state of the trajectory. The loop allocates nothing; a sink that keeps no
//! sample makes a summary-only flight.
//!
//! ```
//! use flatloops_sim::simulate::{simulate, Clock, ClosedLoop, ControlMode, Halt, Outcome, Stage};
//! use nalgebra::SVector;
//!
//! /// ẋ = u with the proportional law u = −2x: x(t) = x₀ e^{−2t}.
//! struct Decay;
//! impl ClosedLoop<1> for Decay {
//!     type Command = f64;
//!     type Applied = f64;
//!     type Sample = (f64, f64);
//!     fn initial_command(&self) -> f64 { 0.0 }
//!     fn update(&mut self, _t: f64, _dt: f64, x: &SVector<f64, 1>) -> Result<f64, Halt> {
//!         Ok(-2.0 * x[0])
//!     }
//!     fn actuate(&self, _t: f64, _x: &SVector<f64, 1>, u: &f64) -> f64 { *u }
//!     fn derivative(&self, _t: f64, _x: &SVector<f64, 1>, u: &f64) -> Result<SVector<f64, 1>, Halt> {
//!         Ok(SVector::from([*u]))
//!     }
//!     fn stage(&mut self, t: f64, dt: f64, x: &SVector<f64, 1>) -> Result<Stage<1, f64, f64>, Halt> {
//!         let u = self.update(t, dt, x)?;
//!         Ok(Stage { derivative: SVector::from([u]), command: u, applied: u })
//!     }
//!     fn after_step(&mut self, _k: usize, t: f64, x: &SVector<f64, 1>, _c: &f64, _a: &f64, _last: bool) -> Option<(f64, f64)> {
//!         Some((t, x[0]))
//!     }
//! }
//!
//! let clock = Clock { steps: 1000, step: 1e-3, control: ControlMode::Continuous, steps_per_update: 1 };
//! let mut last = (0.0, 0.0);
//! let (x, outcome) = simulate(&mut Decay, &clock, SVector::from([1.0]), |s| last = *s);
//! assert_eq!(outcome, Outcome::Completed);
//! assert!((x[0] - (-2.0f64).exp()).abs() < 1e-12);
//! assert_eq!(last.0, 1.0);
//! ```

use crate::integrate::rk4_step;
use nalgebra::SVector;
use serde::{Deserialize, Serialize};

/// How the control reaches the plant.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ControlMode {
    /// Evaluated at every RK4 stage: the continuous-time law that the
    /// analysis assumes.
    Continuous,
    /// Computed at the start of each control period and held over it
    /// (zero-order hold), as a digital controller does.
    Held,
}

/// The timing of a flight.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Clock {
    /// Number of integration steps; the flight lasts `steps · step`.
    pub steps: usize,
    /// Integration step h \[s\].
    pub step: f64,
    /// How the control reaches the plant.
    pub control: ControlMode,
    /// Integration steps per control period (≥ 1; held control only).
    pub steps_per_update: usize,
}

/// Why a flight stopped early.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum StopReason {
    /// The state became non-finite.
    NonFiniteState,
    /// A state entry grew beyond the bound \[its unit\].
    StateBeyond {
        /// The bound.
        bound: f64,
    },
    /// The controller returned a non-finite command.
    NonFiniteCommand,
    /// A logged quantity (reference, setpoint, Lyapunov value) became
    /// non-finite although the state and the input were finite.
    NonFiniteLog,
    /// The position error exceeded the divergence limit.
    PositionError {
        /// The error \[m\].
        error: f64,
    },
    /// The Euler-angle model is singular (|cos θ| below
    /// `flatloops::quadrotor::attitude::SINGULAR_COS`) or the controller's
    /// input matrix could not be inverted.
    Singular {
        /// Pitch angle (or the angle that made the model singular) \[rad\].
        theta: f64,
    },
    /// The state estimator failed.
    Estimator {
        /// How.
        failure: EstimatorFailure,
    },
    /// The controller could not invert its plant's input matrix.
    SingularInput,
}

/// How a state estimator failed in flight ([`crate::estimate::EstimateError`]
/// without its details).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum EstimatorFailure {
    /// A setting out of range (refused before a flight; kept so that every
    /// error maps to itself).
    Setting,
    /// Its model is singular at the estimate (cos θ = 0).
    Singular,
    /// The H∞ existence condition failed.
    HInfCondition,
    /// A covariance lost positive definiteness.
    Covariance,
    /// The estimate left the finite numbers.
    NonFinite,
}

impl From<&crate::estimate::EstimateError> for EstimatorFailure {
    fn from(e: &crate::estimate::EstimateError) -> Self {
        use crate::estimate::EstimateError as E;
        match e {
            E::Singular(_) => Self::Singular,
            E::HInfCondition { .. } => Self::HInfCondition,
            E::Setting(_) => Self::Setting,
            E::Covariance => Self::Covariance,
            E::NonFinite => Self::NonFinite,
        }
    }
}

impl core::fmt::Display for EstimatorFailure {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.write_str(match self {
            Self::Setting => "a setting is out of range",
            Self::Singular => "its model is singular at the estimate",
            Self::HInfCondition => "the H-infinity condition failed (reduce theta)",
            Self::Covariance => "its covariance is not positive definite",
            Self::NonFinite => "its estimate is not finite",
        })
    }
}

/// The two ways a flight stops.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum StopKind {
    /// Non-finite or unbounded values.
    Diverged,
    /// A model, controller or estimator met a singularity.
    Singular,
}

impl StopReason {
    /// Diverged or singular.
    pub fn kind(&self) -> StopKind {
        match self {
            StopReason::Estimator {
                failure: EstimatorFailure::NonFinite,
            } => StopKind::Diverged,
            StopReason::Singular { .. }
            | StopReason::Estimator { .. }
            | StopReason::SingularInput => StopKind::Singular,
            _ => StopKind::Diverged,
        }
    }
}

impl core::fmt::Display for StopReason {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            StopReason::NonFiniteState => write!(f, "diverged: non-finite state"),
            StopReason::StateBeyond { bound } => write!(f, "diverged: state beyond {bound:e}"),
            StopReason::NonFiniteCommand => write!(f, "diverged: non-finite command"),
            StopReason::NonFiniteLog => write!(
                f,
                "diverged: non-finite reference, setpoint or Lyapunov value"
            ),
            StopReason::PositionError { error } => {
                write!(f, "diverged: position error {error:.6e} m")
            }
            StopReason::Singular { theta } => {
                write!(f, "singular: Euler-angle model at theta = {theta:.6} rad")
            }
            StopReason::Estimator { failure } => {
                let kind = match self.kind() {
                    StopKind::Diverged => "diverged",
                    StopKind::Singular => "singular",
                };
                write!(f, "{kind}: state estimator failed: {failure}")
            }
            StopReason::SingularInput => {
                write!(
                    f,
                    "singular: the controller could not invert the input matrix"
                )
            }
        }
    }
}

/// A flight that stopped early: when, why, and the last finite state.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
#[error("flight stopped at t = {t:.6} s ({reason}); last finite state = {state:?}")]
pub struct Stopped<S: core::fmt::Debug> {
    /// Time \[s\].
    pub t: f64,
    /// Why.
    pub reason: StopReason,
    /// The last finite state.
    pub state: S,
}

impl<S: core::fmt::Debug> Stopped<S> {
    /// The same stop with the state mapped to another form.
    pub fn map<T: core::fmt::Debug>(self, f: impl FnOnce(S) -> T) -> Stopped<T> {
        Stopped {
            t: self.t,
            reason: self.reason,
            state: f(self.state),
        }
    }
}

/// How a flight ended.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Outcome<S: core::fmt::Debug> {
    /// Flown to the end.
    Completed,
    /// Stopped early.
    Stopped(Stopped<S>),
}

impl<S: core::fmt::Debug> Outcome<S> {
    /// Whether the flight was flown to the end.
    pub fn is_completed(&self) -> bool {
        matches!(self, Outcome::Completed)
    }

    /// The outcome with the state mapped to another form.
    pub fn map<T: core::fmt::Debug>(self, f: impl FnOnce(S) -> T) -> Outcome<T> {
        match self {
            Outcome::Completed => Outcome::Completed,
            Outcome::Stopped(s) => Outcome::Stopped(s.map(f)),
        }
    }

    /// `Ok(())` if completed, else the stop.
    pub fn result(self) -> Result<(), Stopped<S>> {
        match self {
            Outcome::Completed => Ok(()),
            Outcome::Stopped(s) => Err(s),
        }
    }
}

/// Why and when a hook stops the flight; the loop adds the state at the
/// start of the current step (the last finite state of the trajectory).
/// Small, so that the hooks' results stay cheap to pass around.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Halt {
    /// Time \[s\].
    pub t: f64,
    /// Why.
    pub reason: StopReason,
}

/// One RK4 stage of continuous control: `ẋ`, and the command and the
/// actuators' response it came from.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Stage<const D: usize, C, A> {
    /// `ẋ` at the stage.
    pub derivative: SVector<f64, D>,
    /// The controller's command at the stage.
    pub command: C,
    /// What acted on the plant.
    pub applied: A,
}

/// A plant, its controller and the parts between them (actuators,
/// disturbances, sensors, estimators, logs), as [`simulate`] flies them.
/// The default hooks do nothing.
pub trait ClosedLoop<const D: usize> {
    /// The controller's output held over a control period.
    type Command: Copy;
    /// What acts on the plant over a step (after the actuators).
    type Applied: Copy;
    /// One logged instant.
    type Sample;

    /// The command before the first update.
    fn initial_command(&self) -> Self::Command;

    /// At the start of step `k` (t = k·h) and at the final instant (k = N),
    /// before any control update.
    fn begin(&mut self, k: usize, t: f64, x: &SVector<f64, D>) -> Result<(), Halt> {
        let _ = (k, t, x);
        Ok(())
    }

    /// A held control update at `t`, for a period of `dt`.
    fn update(&mut self, t: f64, dt: f64, x: &SVector<f64, D>) -> Result<Self::Command, Halt>;

    /// After the update (if any), before the step; may log a sample. `due`
    /// says a held update fell on this step (also at the final instant,
    /// where none is made); `command` is the command in force.
    fn before_step(
        &mut self,
        k: usize,
        t: f64,
        x: &SVector<f64, D>,
        command: &Self::Command,
        due: bool,
    ) -> Result<Option<Self::Sample>, Halt> {
        let _ = (k, t, x, command, due);
        Ok(None)
    }

    /// The actuators' response to `command` at the start of a held step.
    fn actuate(&self, t: f64, x: &SVector<f64, D>, command: &Self::Command) -> Self::Applied;

    /// `ẋ` at an RK4 stage under a held response `applied`.
    fn derivative(
        &self,
        t: f64,
        x: &SVector<f64, D>,
        applied: &Self::Applied,
    ) -> Result<SVector<f64, D>, Halt>;

    /// One RK4 step of size `h` from `x` at `t` under the held response
    /// `applied` (before [`ClosedLoop::finish_step`]). The default integrates
    /// [`ClosedLoop::derivative`]; a loop whose plant cannot fail may
    /// override it to integrate without the error path.
    #[inline]
    fn held_step(
        &self,
        t: f64,
        x: &SVector<f64, D>,
        applied: &Self::Applied,
        h: f64,
    ) -> Result<SVector<f64, D>, Halt> {
        rk4_step(&mut |ts, s| self.derivative(ts, s, applied), t, x, h)
    }

    /// `ẋ` at an RK4 stage of continuous control: the controller runs at
    /// `(t, x)` (`dt` = h at the first stage, 0 at the others).
    fn stage(
        &mut self,
        t: f64,
        dt: f64,
        x: &SVector<f64, D>,
    ) -> Result<Stage<D, Self::Command, Self::Applied>, Halt>;

    /// Bookkeeping on the state after a step (e.g. renormalising a quaternion).
    fn finish_step(&self, x: &mut SVector<f64, D>, applied: &Self::Applied) {
        let _ = (x, applied);
    }

    /// After the step from `x` at `t` (or at the final instant, `last`, with
    /// no step); may log a sample of `x` with the command and response.
    fn after_step(
        &mut self,
        k: usize,
        t: f64,
        x: &SVector<f64, D>,
        command: &Self::Command,
        applied: &Self::Applied,
        last: bool,
    ) -> Option<Self::Sample> {
        let _ = (k, t, x, command, applied, last);
        None
    }

    /// Judges the state `next` reached at `t` from `before`.
    fn check(&self, t: f64, before: &SVector<f64, D>, next: &SVector<f64, D>) -> Result<(), Halt> {
        if next.iter().all(|v| v.is_finite()) {
            Ok(())
        } else {
            let _ = before;
            Err(Halt {
                t,
                reason: StopReason::NonFiniteState,
            })
        }
    }
}

/// Flies `system` from `x0` with `clock` (see the module documentation),
/// passing each sample to `sink` in time order. Returns the last state
/// reached (the last finite one if the flight stopped) and the outcome.
pub fn simulate<const D: usize, L: ClosedLoop<D>>(
    system: &mut L,
    clock: &Clock,
    x0: SVector<f64, D>,
    mut sink: impl FnMut(&L::Sample),
) -> (SVector<f64, D>, Outcome<SVector<f64, D>>) {
    let mut x = x0;
    match fly(system, clock, &mut x, &mut sink) {
        Ok(()) => (x, Outcome::Completed),
        Err(halt) => (
            x,
            Outcome::Stopped(Stopped {
                t: halt.t,
                reason: halt.reason,
                state: x,
            }),
        ),
    }
}

fn fly<const D: usize, L: ClosedLoop<D>>(
    system: &mut L,
    clock: &Clock,
    x: &mut SVector<f64, D>,
    sink: &mut impl FnMut(&L::Sample),
) -> Result<(), Halt> {
    let h = clock.step;
    let n = clock.steps_per_update.max(1);
    let held = clock.control == ControlMode::Held;
    let mut command = system.initial_command();
    for k in 0..=clock.steps {
        let t = k as f64 * h;
        let last = k == clock.steps;
        system.begin(k, t, x)?;
        let due = held && k % n == 0;
        if due && !last {
            command = system.update(t, n as f64 * h, x)?;
        }
        if let Some(s) = system.before_step(k, t, x, &command, due)? {
            sink(&s);
        }
        if last {
            let applied = system.actuate(t, x, &command);
            if let Some(s) = system.after_step(k, t, x, &command, &applied, true) {
                sink(&s);
            }
            break;
        }
        let (mut next, applied) = if held {
            let applied = system.actuate(t, x, &command);
            let next = system.held_step(t, x, &applied, h)?;
            (next, applied)
        } else {
            let mut first = None;
            let next = rk4_step(
                &mut |ts, s| {
                    let dt = if first.is_none() { h } else { 0.0 };
                    let stage = system.stage(ts, dt, s)?;
                    if first.is_none() {
                        first = Some((stage.command, stage.applied));
                    }
                    Ok(stage.derivative)
                },
                t,
                x,
                h,
            )?;
            // RK4 always evaluates its first stage; the fallback is never taken.
            let (c, a) = match first {
                Some(first) => first,
                None => (command, system.actuate(t, x, &command)),
            };
            command = c;
            (next, a)
        };
        system.finish_step(&mut next, &applied);
        if let Some(s) = system.after_step(k, t, x, &command, &applied, false) {
            sink(&s);
        }
        system.check(t + h, x, &next)?;
        *x = next;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::estimate::EstimateError;

    /// Each estimator error maps to its failure; a non-finite estimate is a
    /// divergence, the others singular; the diagnostic says which.
    #[test]
    fn estimator_stops_say_how_the_filter_failed() {
        let theta = flatloops::quadrotor::paper_form::Singular { theta: 1.5 };
        let cases = [
            (
                EstimateError::Singular(theta),
                EstimatorFailure::Singular,
                StopKind::Singular,
                "singular at the estimate",
            ),
            (
                EstimateError::HInfCondition { theta: 1.0 },
                EstimatorFailure::HInfCondition,
                StopKind::Singular,
                "H-infinity",
            ),
            (
                EstimateError::Setting(crate::setting::SettingError::new(
                    "estimator",
                    "theta",
                    -1.0,
                    "in [0, 1e9]",
                )),
                EstimatorFailure::Setting,
                StopKind::Singular,
                "out of range",
            ),
            (
                EstimateError::Covariance,
                EstimatorFailure::Covariance,
                StopKind::Singular,
                "positive definite",
            ),
            (
                EstimateError::NonFinite,
                EstimatorFailure::NonFinite,
                StopKind::Diverged,
                "not finite",
            ),
        ];
        for (error, failure, kind, text) in cases {
            assert_eq!(EstimatorFailure::from(&error), failure);
            let reason = StopReason::Estimator { failure };
            assert_eq!(reason.kind(), kind);
            let shown = reason.to_string();
            assert!(shown.contains(text), "{shown}");
            let prefix = if kind == StopKind::Diverged {
                "diverged:"
            } else {
                "singular:"
            };
            assert!(shown.starts_with(prefix), "{shown}");
        }
    }
}
