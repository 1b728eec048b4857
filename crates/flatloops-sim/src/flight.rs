//! Flights of the paper's fully actuated model (eq. 19) under the
//! successive-loops controller, flown by [`crate::simulate`]: held or
//! continuous control, per-sample logging with the Lyapunov functions.
//!
//! The plant and the controller each hold their own [`PaperModel`], so a
//! parameter mismatch (Table III) is a plant built from other parameters.
//!
//! ```
//! use flatloops_sim::bench::paper_setup;
//! let flight = paper_setup().flight;
//! let mut n = 0;
//! let (summary, outcome) = flight.run(|_| n += 1);
//! assert!(outcome.is_completed());
//! assert_eq!(n, 4001);
//! assert!(summary.metrics.report().rmse[0] < 0.05);
//! ```

use crate::metrics::Metrics;
use crate::simulate::{simulate, Clock, ClosedLoop, ControlMode, Halt, Outcome, Stage, StopReason};
use core::f64::consts::{FRAC_PI_2, PI};
use flatloops::control::paper::PaperOutput;
use flatloops::control::{PaperController, PaperReference};
use flatloops::lyapunov::{paper_v, paper_v_dot, Certificate};
use flatloops::quadrotor::attitude::is_singular;
use flatloops::quadrotor::paper_form::split;
use flatloops::quadrotor::{Input, PaperModel, State};
use nalgebra::Vector6;

/// Timing of a flight.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Timing {
    /// Number of integration steps; the flight lasts `steps · step`.
    pub steps: usize,
    /// Integration step h \[s\].
    pub step: f64,
    /// How the control is applied.
    pub control: ControlMode,
    /// Integration steps per control period (≥ 1; held control only).
    pub steps_per_update: usize,
    /// Integration steps between two metric samples (≥ 1). Samples are taken
    /// at t = 0, Δ, 2Δ, …, up to and including the final time.
    pub steps_per_sample: usize,
}

impl Timing {
    /// The simulator's clock.
    pub fn clock(&self) -> Clock {
        Clock {
            steps: self.steps,
            step: self.step,
            control: self.control,
            steps_per_update: self.steps_per_update,
        }
    }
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

/// What a flight returns besides its samples.
#[derive(Debug, Clone)]
pub struct FlightSummary {
    /// RMSE and peak metrics of the samples logged (until the stop, if any).
    pub metrics: Metrics,
    /// Final state (the last finite one if the flight stopped).
    pub final_state: State,
}

/// The paper form as the simulator's closed loop.
struct PaperLoop<'a> {
    flight: &'a PaperFlight,
    cert: Certificate<6>,
    metrics: Metrics,
    /// The controller's output at this step's held update, kept only when
    /// the step is logged (the output is large; most steps are not).
    updated: Option<PaperOutput>,
    /// The current step is logged.
    sampled: bool,
}

impl PaperFlight {
    /// The weighted certificate of the controller's gains (its `rate` is the
    /// proven decay rate).
    pub fn certificate(&self) -> Certificate<6> {
        let l = self.controller.loops();
        Certificate::new(
            &l.gains()[0],
            &l.gains()[1],
            Certificate::<6>::DEFAULT_FRACTION,
        )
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

    /// Flies the whole flight, calling `sink` with each sample in time order;
    /// returns the metrics of the samples and how the flight ended (a stop
    /// names its time, reason and last finite state). Allocates nothing per
    /// step.
    pub fn run(&self, sink: impl FnMut(&Sample)) -> (FlightSummary, Outcome<State>) {
        let mut system = PaperLoop {
            flight: self,
            cert: self.certificate(),
            metrics: Metrics::new(),
            updated: None,
            sampled: false,
        };
        let x0 = self.reference.state(0.0) + self.initial_error;
        let (final_state, outcome) = simulate(&mut system, &self.timing.clock(), x0, sink);
        let summary = FlightSummary {
            metrics: system.metrics,
            final_state,
        };
        (summary, outcome)
    }
}

fn singular(t: f64, x: &State) -> Halt {
    Halt {
        t,
        reason: StopReason::Singular { theta: x[4] },
    }
}

fn diverged(t: f64, reason: StopReason) -> Halt {
    Halt { t, reason }
}

impl PaperLoop<'_> {
    #[inline(always)]
    fn control_at(&self, t: f64, x: &State) -> Result<PaperOutput, Halt> {
        let f = self.flight;
        let out = f
            .controller
            .control(x, &f.reference.setpoint(t))
            .map_err(|_| singular(t, x))?;
        if !out.u.iter().all(|v| v.is_finite()) {
            // Not the Euler-angle singularity (that is caught above and in
            // `derivative`): the law overflowed.
            return Err(diverged(t, StopReason::NonFiniteCommand));
        }
        Ok(out)
    }

    fn plant_derivative(&self, t: f64, x: &State, u: &Input) -> Result<State, Halt> {
        if is_singular(x[4].cos()) {
            return Err(singular(t, x));
        }
        self.flight
            .plant
            .derivative(x, u)
            .map_err(|_| singular(t, x))
    }

    fn sample(&self, t: f64, x: &State, out: &PaperOutput, u: &Input) -> Result<Sample, Halt> {
        let f = self.flight;
        let cert = &self.cert;
        let sp = f.reference.setpoint(t);
        let xdot = self.plant_derivative(t, x, u)?;
        let (_, x2) = split(x);
        let (_, x2dot) = split(&xdot);
        // ė₁ = ẋ₁ − ẋ₁* = x₂ − ẋ₁*;  ė₂ = ẋ₂ − ẋ₂* along the applied input.
        let e1_dot = x2 - sp.map(|s| s.derivative(1));
        let e2_dot = x2dot - out.setpoint_derivative(1, 1);
        let s = Sample {
            t,
            x: *x,
            x_ref: f.reference.state(t),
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
            return Err(diverged(t, StopReason::NonFiniteLog));
        }
        Ok(s)
    }
}

impl ClosedLoop<12> for PaperLoop<'_> {
    type Command = Input;
    type Applied = Input;
    type Sample = Sample;

    fn initial_command(&self) -> Input {
        Input::zeros()
    }

    fn begin(&mut self, k: usize, _t: f64, _x: &State) -> Result<(), Halt> {
        let timing = &self.flight.timing;
        self.sampled = k % timing.steps_per_sample == 0 || k == timing.steps;
        Ok(())
    }

    fn update(&mut self, t: f64, _dt: f64, x: &State) -> Result<Input, Halt> {
        let out = self.control_at(t, x)?;
        let u = out.u;
        if self.sampled {
            self.updated = Some(out);
        }
        Ok(u)
    }

    fn before_step(
        &mut self,
        k: usize,
        t: f64,
        x: &State,
        held: &Input,
        due: bool,
    ) -> Result<Option<Sample>, Halt> {
        let timing = &self.flight.timing;
        let last = k == timing.steps;
        if !self.sampled {
            return Ok(None);
        }
        let out = match (due && !last, self.updated.take()) {
            (true, Some(out)) => out,
            _ => self.control_at(t, x)?,
        };
        // The input in force: the held one, or the law's own at this instant
        // (continuous control, or a held update due at the final instant).
        let u = if timing.control == ControlMode::Continuous || due {
            out.u
        } else {
            *held
        };
        let s = self.sample(t, x, &out, &u)?;
        self.metrics.add(&s);
        Ok(Some(s))
    }

    fn actuate(&self, _t: f64, _x: &State, u: &Input) -> Input {
        *u
    }

    fn derivative(&self, t: f64, x: &State, u: &Input) -> Result<State, Halt> {
        self.plant_derivative(t, x, u)
    }

    fn stage(&mut self, t: f64, _dt: f64, x: &State) -> Result<Stage<12, Input, Input>, Halt> {
        let u = self.control_at(t, x)?.u;
        Ok(Stage {
            derivative: self.plant_derivative(t, x, &u)?,
            command: u,
            applied: u,
        })
    }

    fn check(&self, t: f64, before: &State, next: &State) -> Result<(), Halt> {
        // θ crossing ±π/2 (mod π) within the step is the singularity even
        // when no stage landed within |cos θ| < SINGULAR_COS of it. The
        // half-turn index of θ − π/2 changes exactly there (no cosine needed).
        let half_turn = |theta: f64| ((theta - FRAC_PI_2) / PI).floor();
        if half_turn(next[4]) != half_turn(before[4]) {
            return Err(Halt {
                t,
                reason: StopReason::Singular { theta: next[4] },
            });
        }
        if !next.iter().all(|v| v.is_finite()) {
            Err(diverged(t, StopReason::NonFiniteState))
        } else if next.iter().any(|v| v.abs() > DIVERGED) {
            Err(diverged(t, StopReason::StateBeyond { bound: DIVERGED }))
        } else {
            Ok(())
        }
    }
}
