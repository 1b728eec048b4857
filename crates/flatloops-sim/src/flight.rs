//! Flights of the paper's fully actuated model (eq. 19) under the
//! successive-loops controller: integration, held or continuous control,
//! per-sample logging and the Lyapunov log.
//!
//! The plant and the controller each hold their own [`PaperModel`], so a
//! parameter mismatch (Table III) is a plant built from other parameters.

use crate::integrate::rk4_step;
use crate::metrics::Metrics;
use flatloops::control::paper::PaperOutput;
use flatloops::control::{PaperController, PaperReference};
use flatloops::lyapunov::{paper_v, paper_v_dot, Certificate};
use flatloops::quadrotor::attitude::is_singular;
use flatloops::quadrotor::paper_form::split;
use flatloops::quadrotor::{Input, PaperModel, State};
use nalgebra::Vector6;

/// How the control is applied to the plant.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ControlMode {
    /// Evaluated at every integrator stage: the continuous-time law that the
    /// paper's analysis assumes.
    Continuous,
    /// Computed at the start of each control period and held (zero-order
    /// hold), as a digital controller does. The period is a whole number of
    /// integration steps.
    Held {
        /// Integration steps per control period (≥ 1).
        steps_per_update: usize,
    },
}

/// Timing of a flight.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Timing {
    /// Number of integration steps; the flight lasts `steps · step`.
    pub steps: usize,
    /// Integration step h \[s\].
    pub step: f64,
    /// How the control is applied.
    pub control: ControlMode,
    /// Integration steps between two metric samples (≥ 1). Samples are taken
    /// at t = 0, Δ, 2Δ, …, up to and including the final time.
    pub steps_per_sample: usize,
}

/// One logged sample.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sample {
    /// Time \[s\].
    pub t: f64,
    /// Plant state.
    pub x: State,
    /// Reference `[x*₁,₆; ẋ*₁,₆]`.
    pub x_ref: State,
    /// Virtual setpoints x*₇,₁₂ at this state.
    pub x_virt: Vector6<f64>,
    /// Input applied at this instant.
    pub u: Input,
    /// Paper's V and V̇.
    pub v_paper: f64,
    /// d/dt of the paper's V along the actual motion.
    pub v_paper_dot: f64,
    /// Certificate V_c and V̇_c.
    pub v_cert: f64,
    /// d/dt of the certificate along the actual motion.
    pub v_cert_dot: f64,
}

/// Why a flight stopped early.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum FlightError {
    /// The Euler-angle model became singular (cos θ = 0) or the controller's
    /// input matrix could not be inverted.
    #[error("singular model at t = {t:.6} s (theta = {theta:.6} rad); state = {state:?}")]
    Singular {
        /// Time \[s\].
        t: f64,
        /// Pitch angle \[rad\].
        theta: f64,
        /// The last finite state.
        state: [f64; 12],
    },
    /// The state or the input became non-finite or grew beyond bounds.
    #[error("flight diverged at t = {t:.6} s ({what}); last finite state = {state:?}")]
    Diverged {
        /// Time \[s\].
        t: f64,
        /// What went wrong.
        what: &'static str,
        /// The last finite state.
        state: [f64; 12],
    },
}

/// A state entry beyond this magnitude is divergence.
const DIVERGED: f64 = 1e9;

/// A flight of the paper form, ready to run.
#[derive(Debug, Clone, Copy)]
pub struct PaperFlight {
    /// The plant (may differ from the controller's model).
    pub plant: PaperModel,
    /// The controller, with its own model and gains.
    pub controller: PaperController,
    /// The reference x*₁,₆(t).
    pub reference: PaperReference,
    /// Initial error `x(0) − [x*₁,₆(0); ẋ*₁,₆(0)]`.
    pub initial_error: State,
    /// Timing.
    pub timing: Timing,
}

/// A flight that stopped early: why, and what it had measured until then.
#[derive(Debug, Clone)]
pub struct Stopped {
    /// The diagnostic.
    pub error: FlightError,
    /// Metrics of the samples before the stop; the final
    /// state is the last finite one.
    pub summary: FlightSummary,
}

/// What a finished flight returns besides its samples.
#[derive(Debug, Clone)]
pub struct FlightSummary {
    /// RMSE and peak metrics.
    pub metrics: Metrics,
    /// Final state.
    pub final_state: State,
}

impl PaperFlight {
    /// The weighted certificate of the controller's gains (its `rate` is the
    /// proven decay rate).
    pub fn certificate(&self) -> Certificate<6> {
        let l = self.controller.loops();
        Certificate::new(&l.gains()[0], &l.gains()[1], Certificate::<6>::DEFAULT_FRACTION)
            .expect("gains are validated positive by SuccessiveLoops::new")
    }

    /// The decay rates of the paper's V (its claim, eq. 38) and of the
    /// certificate.
    pub fn lyapunov_rates(&self) -> (f64, f64) {
        let l = self.controller.loops();
        (
            flatloops::lyapunov::paper_claimed_rate(&l.gains()[0], &l.gains()[1]),
            self.certificate().rate,
        )
    }

    fn control_at(&self, t: f64, x: &State) -> Result<PaperOutput, FlightError> {
        let out = self
            .controller
            .control(x, &self.reference.setpoint(t))
            .map_err(|_| singular(t, x))?;
        if !out.u.iter().all(|v| v.is_finite()) {
            // Not the Euler-angle singularity (that is caught above and in
            // `derivative`): the law overflowed.
            return Err(FlightError::Diverged {
                t,
                what: "non-finite control",
                state: to_array(x),
            });
        }
        Ok(out)
    }

    fn derivative(&self, t: f64, x: &State, u: &Input) -> Result<State, FlightError> {
        if is_singular(x[4].cos()) {
            return Err(singular(t, x));
        }
        self.plant.derivative(x, u).map_err(|_| singular(t, x))
    }

    /// Flies the whole flight, calling `sink` with each sample in time order,
    /// and returns the metrics. Allocates nothing per step.
    ///
    /// A flight that stops early returns [`Stopped`]: the diagnostic and the
    /// metrics of the samples logged until then.
    pub fn run(&self, sink: impl FnMut(&Sample)) -> Result<FlightSummary, Box<Stopped>> {
        let cert = self.certificate();
        let mut summary = FlightSummary {
            metrics: Metrics::new(),
            final_state: self.reference.state(0.0) + self.initial_error,
        };
        match self.integrate(&cert, &mut summary, sink) {
            Ok(()) => Ok(summary),
            Err(error) => Err(Box::new(Stopped { error, summary })),
        }
    }

    /// The time loop; `summary.final_state` holds the current state.
    fn integrate(
        &self,
        cert: &Certificate<6>,
        summary: &mut FlightSummary,
        mut sink: impl FnMut(&Sample),
    ) -> Result<(), FlightError> {
        let h = self.timing.step;
        let mut x = summary.final_state;
        let mut held = Input::zeros();
        for i in 0..=self.timing.steps {
            let t = i as f64 * h;
            let sampled = i % self.timing.steps_per_sample == 0 || i == self.timing.steps;
            let update = match self.timing.control {
                ControlMode::Continuous => true,
                ControlMode::Held { steps_per_update } => i % steps_per_update == 0,
            };
            if update || sampled {
                let out = self.control_at(t, &x)?;
                if update {
                    held = out.u;
                }
                if sampled {
                    let s = self.sample(t, &x, &out, &held, cert)?;
                    summary.metrics.add(&s);
                    sink(&s);
                }
            }
            if i == self.timing.steps {
                break;
            }
            let next = match self.timing.control {
                ControlMode::Continuous => rk4_step(
                    &mut |tt, xx: &State| {
                        let u = self.control_at(tt, xx)?.u;
                        self.derivative(tt, xx, &u)
                    },
                    t,
                    &x,
                    h,
                )?,
                ControlMode::Held { .. } => rk4_step(
                    &mut |tt, xx: &State| self.derivative(tt, xx, &held),
                    t,
                    &x,
                    h,
                )?,
            };
            // θ crossing ±π/2 within the step is the singularity even when
            // no stage landed within |cos θ| < SINGULAR_COS of it.
            if next[4].cos().is_sign_negative() != x[4].cos().is_sign_negative() {
                return Err(FlightError::Singular {
                    t: t + h,
                    theta: next[4],
                    state: to_array(&x),
                });
            }
            if let Some(what) = bad_state(&next) {
                return Err(FlightError::Diverged {
                    t: t + h,
                    what,
                    state: to_array(&x),
                });
            }
            x = next;
            summary.final_state = x;
        }
        Ok(())
    }

    fn sample(
        &self,
        t: f64,
        x: &State,
        out: &PaperOutput,
        u: &Input,
        cert: &Certificate<6>,
    ) -> Result<Sample, FlightError> {
        let sp = self.reference.setpoint(t);
        let xdot = self.derivative(t, x, u)?;
        let (_, x2) = split(x);
        let (_, x2dot) = split(&xdot);
        // ė₁ = ẋ₁ − ẋ₁* = x₂ − ẋ₁*;  ė₂ = ẋ₂ − ẋ₂* along the applied input.
        let e1_dot = x2 - sp.map(|s| s.derivative(1));
        let e2_dot = x2dot - out.setpoint_derivative(1, 1);
        let s = Sample {
            t,
            x: *x,
            x_ref: self.reference.state(t),
            x_virt: out.setpoint(1),
            u: *u,
            v_paper: paper_v(&out.errors[0], &out.errors[1]),
            v_paper_dot: paper_v_dot(&out.errors[0], &out.errors[1], &e1_dot, &e2_dot),
            v_cert: cert.value(&out.errors[0], &out.errors[1]),
            v_cert_dot: cert.rate_of_change(&out.errors[0], &out.errors[1], &e1_dot, &e2_dot),
        };
        // A finite state and input can still overflow V (errors beyond
        // ~1e154): stop rather than log inf or NaN.
        let finite = s
            .x_ref
            .iter()
            .chain(s.x_virt.iter())
            .chain([s.v_paper, s.v_paper_dot, s.v_cert, s.v_cert_dot].iter())
            .all(|v| v.is_finite());
        if !finite {
            return Err(FlightError::Diverged {
                t,
                what: "non-finite reference, setpoint or Lyapunov value",
                state: to_array(x),
            });
        }
        Ok(s)
    }
}

fn singular(t: f64, x: &State) -> FlightError {
    FlightError::Singular {
        t,
        theta: x[4],
        state: to_array(x),
    }
}

fn to_array(x: &State) -> [f64; 12] {
    let mut a = [0.0; 12];
    a.copy_from_slice(x.as_slice());
    a
}

fn bad_state(x: &State) -> Option<&'static str> {
    if !x.iter().all(|v| v.is_finite()) {
        Some("non-finite state")
    } else if x.iter().any(|v| v.abs() > DIVERGED) {
        Some("state beyond 1e9")
    } else {
        None
    }
}
