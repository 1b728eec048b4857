//! Flights of any [`FlightController`] on the [`TruthPlant`].
//!
//! Fixed-step RK4 with one of two timings ([`ControlTiming`]):
//!
//! * **held** — the controller runs every `period` (an integer number of
//!   integration steps) and its command is held in between: a digital
//!   controller, the realistic case;
//! * **continuous** — the controller runs at every RK4 stage, as the
//!   continuous-time analysis assumes. It is then called four times per step;
//!   only the first call of a step passes `dt = step`, the other three pass
//!   `dt = 0`, so a controller with integrators advances them once per step.
//!
//! Metrics are taken at the start of every integration step and at the end
//! of the flight: the position error against the reference and the attitude
//! error (geodesic angle) against the flat-output attitude of the reference
//! ([`flat_state`](flatloops::control::flatness::flat_state) with the plant's parameters), so every controller is
//! measured against the same attitude. A flight never produces NaN: a
//! non-finite command or state, or a position error above
//! [`RunSettings::divergence`], stops it with a [`Diagnostic`] naming the time,
//! the reason and the last finite state; the samples and summary up to then
//! are kept.
//!
//! Wind, sensor noise, a control delay, rotor faults and flying on a state
//! estimate are added by [`crate::disturb::fly_disturbed`], which runs this
//! same loop.

use super::rigid::{rigid_state, Actuated, PlantState, PlantVector, TruthPlant};
use crate::disturb::Runtime;
use flatloops::control::flatness::{euler_zyx, flat_attitude};
use flatloops::control::{Command, FlatReference, FlightController, Limited, Wrench};
use flatloops::trajectory::{Path, Reference, Signal};
use nalgebra::{UnitQuaternion, Vector3};

/// A flat-output reference: a position path and a yaw signal.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FlatTrajectory {
    /// Position reference.
    pub path: Path,
    /// Yaw reference ψ(t) \[rad\].
    pub yaw: Signal,
}

impl FlatTrajectory {
    /// The reference at `t` with derivatives to 4th order.
    pub fn at(&self, t: f64) -> FlatReference {
        FlatReference {
            position: self.path.jet(t),
            yaw: self.yaw.derivatives(t),
        }
    }
}

/// When the controller runs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ControlTiming {
    /// At every RK4 stage.
    Continuous,
    /// Every `period` seconds (a multiple of the integration step), held between.
    Held {
        /// Control period \[s\].
        period: f64,
    },
}

/// Settings of a flight.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RunSettings {
    /// Flight duration \[s\], > 0.
    pub duration: f64,
    /// RK4 step \[s\], > 0.
    pub step: f64,
    /// Control timing.
    pub timing: ControlTiming,
    /// Keep every `log_every`-th step as a [`Sample`] (≥ 1; the final state is
    /// always kept).
    pub log_every: usize,
    /// Stop when the position error exceeds this \[m\].
    pub divergence: f64,
}

impl Default for RunSettings {
    /// 20 s, 1 ms steps, control held at 1 kHz, a sample every 10 ms, stop
    /// beyond 1 km of error.
    fn default() -> Self {
        Self {
            duration: 20.0,
            step: 1e-3,
            timing: ControlTiming::Held { period: 1e-3 },
            log_every: 10,
            divergence: 1e3,
        }
    }
}

/// A flight setting out of range (nothing was flown).
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
#[error("run setting `{field}` = {value} is out of range (allowed: {allowed})")]
pub struct RunError {
    /// The field's name.
    pub field: &'static str,
    /// Its value.
    pub value: f64,
    /// The allowed range.
    pub allowed: &'static str,
}

/// One logged instant.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sample {
    /// Time \[s\].
    pub t: f64,
    /// Plant state.
    pub state: PlantState,
    /// ZYX Euler angles of the attitude \[rad\] (for plots only).
    pub euler: Vector3<f64>,
    /// Reference position \[m\].
    pub reference: Vector3<f64>,
    /// Position error p − p_r \[m\].
    pub position_error: Vector3<f64>,
    /// Attitude error against the flat-output attitude \[rad\].
    pub attitude_error: f64,
    /// The controller's command (in force over the next step).
    pub command: Command,
    /// What the actuators did with it.
    pub actuated: Actuated,
}

/// Aggregates over a flight (over every integration step, not only the logged ones).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Summary {
    /// Time flown \[s\].
    pub duration: f64,
    /// RMS of |p − p_r| \[m\].
    pub position_rmse: f64,
    /// Largest |p − p_r| \[m\].
    pub position_max_error: f64,
    /// |p − p_r| at the end \[m\].
    pub position_final_error: f64,
    /// RMS attitude error \[rad\].
    pub attitude_rmse: f64,
    /// Largest attitude error \[rad\].
    pub attitude_max_error: f64,
    /// Largest collective thrust acting \[N\].
    pub peak_thrust: f64,
    /// Largest |τ| per body axis \[N·m\].
    pub peak_torque: [f64; 3],
    /// ∫ U1² dt \[N²·s\].
    pub thrust_effort: f64,
    /// ∫ |τ|² dt \[N²·m²·s\].
    pub torque_effort: f64,
    /// Time each rotor's request was clamped \[s\].
    pub saturation_time: [f64; 4],
    /// Time any rotor was clamped \[s\].
    pub any_saturation_time: f64,
    /// Time the controller clamped its thrust \[s\].
    pub thrust_limited_time: f64,
    /// Time the controller clamped its tilt \[s\].
    pub tilt_limited_time: f64,
    /// Largest tilt of the body z axis from vertical \[rad\], over every
    /// step flown and the final state (the logged samples' states and more).
    pub max_tilt: f64,
    /// Every state and command stayed finite and the flight was not stopped.
    pub finite: bool,
    /// RMS of |p̂ − p| of the state estimate over the control updates \[m\]
    /// (0 when the controller sees the true state).
    pub estimate_position_rmse: f64,
}

/// Why a flight stopped early.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum StopReason {
    /// The controller returned a non-finite thrust or torque.
    NonFiniteCommand,
    /// The integrated state became non-finite.
    NonFiniteState,
    /// The position error exceeded the divergence limit.
    Diverged {
        /// The error \[m\].
        position_error: f64,
    },
    /// The state estimator failed (singular model, H∞ condition, covariance).
    Estimator,
}

/// A stopped flight: when, why, and the last finite state.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
#[error("flight stopped at t = {t:.6} s: {reason:?}; last finite state = {state:?}")]
pub struct Diagnostic {
    /// Time \[s\].
    pub t: f64,
    /// Why.
    pub reason: StopReason,
    /// The last finite state.
    pub state: PlantState,
}

/// How a flight ended.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Outcome {
    /// Flown to the end.
    Completed,
    /// Stopped early.
    Stopped(Diagnostic),
}

impl Outcome {
    /// Whether the flight was flown to the end.
    pub fn is_completed(&self) -> bool {
        matches!(self, Outcome::Completed)
    }
}

/// A flight's log, summary and outcome.
#[derive(Debug, Clone, PartialEq)]
pub struct Flight {
    /// Logged samples in time order.
    pub samples: Vec<Sample>,
    /// Aggregates.
    pub summary: Summary,
    /// How it ended.
    pub outcome: Outcome,
}

impl Flight {
    /// The flight if completed, else the diagnostic.
    pub fn completed(self) -> Result<Flight, Box<Diagnostic>> {
        match self.outcome {
            Outcome::Completed => Ok(self),
            Outcome::Stopped(d) => Err(Box::new(d)),
        }
    }
}

struct Accumulator {
    s: Summary,
    n: usize,
    pos_sq: f64,
    att_sq: f64,
    min_b3z: f64,
}

impl Default for Accumulator {
    fn default() -> Self {
        Self {
            s: Summary::default(),
            n: 0,
            pos_sq: 0.0,
            att_sq: 0.0,
            min_b3z: 1.0,
        }
    }
}

impl Accumulator {
    fn record(&mut self, e: f64, att: f64) {
        self.n += 1;
        self.pos_sq += e * e;
        self.att_sq += att * att;
        self.s.position_max_error = self.s.position_max_error.max(e);
        self.s.attitude_max_error = self.s.attitude_max_error.max(att);
        self.s.position_final_error = e;
    }

    /// Keeps the smallest z component of the body z axis; the largest tilt
    /// is its arc cosine (taken once, in [`Accumulator::finish`]).
    fn record_tilt(&mut self, q: &UnitQuaternion<f64>) {
        let b3 = q.transform_vector(&Vector3::z());
        self.min_b3z = self.min_b3z.min(b3[2].clamp(-1.0, 1.0));
    }

    fn record_step(&mut self, h: f64, cmd: &Command, act: &Actuated) {
        let w = &act.wrench;
        self.s.peak_thrust = self.s.peak_thrust.max(w.thrust);
        for i in 0..3 {
            self.s.peak_torque[i] = self.s.peak_torque[i].max(w.torque[i].abs());
        }
        self.s.thrust_effort += w.thrust * w.thrust * h;
        self.s.torque_effort += w.torque.norm_squared() * h;
        for i in 0..4 {
            if act.saturated[i] {
                self.s.saturation_time[i] += h;
            }
        }
        if act.saturated.iter().any(|&s| s) {
            self.s.any_saturation_time += h;
        }
        if cmd.limited().thrust {
            self.s.thrust_limited_time += h;
        }
        if cmd.limited().tilt {
            self.s.tilt_limited_time += h;
        }
    }

    fn finish(mut self, duration: f64, finite: bool) -> Summary {
        let n = self.n.max(1) as f64;
        self.s.position_rmse = (self.pos_sq / n).sqrt();
        self.s.attitude_rmse = (self.att_sq / n).sqrt();
        self.s.max_tilt = self.min_b3z.acos();
        self.s.duration = duration;
        self.s.finite = finite;
        self.s
    }
}

fn command_finite(c: &Command) -> bool {
    c.wrench.thrust.is_finite() && c.wrench.torque.iter().all(|v| v.is_finite())
}

/// Flies `ctl` on `plant` along `reference` from `initial` (see the module
/// documentation). Errors only for out-of-range settings; a flight that goes
/// wrong returns normally with [`Outcome::Stopped`].
pub fn fly(
    plant: &TruthPlant,
    ctl: &mut dyn FlightController,
    reference: &dyn Fn(f64) -> FlatReference,
    initial: &PlantState,
    settings: &RunSettings,
) -> Result<Flight, RunError> {
    fly_inner(plant, ctl, reference, initial, settings, None)
}

/// The loop of [`fly`], with the disturbances of `dist` if any.
pub(crate) fn fly_inner(
    plant: &TruthPlant,
    ctl: &mut dyn FlightController,
    reference: &dyn Fn(f64) -> FlatReference,
    initial: &PlantState,
    settings: &RunSettings,
    mut dist: Option<&mut Runtime>,
) -> Result<Flight, RunError> {
    let bad = |field, value, allowed| {
        Err(RunError {
            field,
            value,
            allowed,
        })
    };
    let h = settings.step;
    if !(h.is_finite() && h > 0.0) {
        return bad("step", h, "finite and > 0");
    }
    if !(settings.duration.is_finite() && settings.duration > 0.0) {
        return bad("duration", settings.duration, "finite and > 0");
    }
    if settings.log_every == 0 {
        return bad("log_every", 0.0, ">= 1");
    }
    if settings.divergence.is_nan() || settings.divergence <= 0.0 {
        return bad("divergence", settings.divergence, "> 0");
    }
    let hold = match settings.timing {
        ControlTiming::Continuous => None,
        ControlTiming::Held { period } => {
            let n = (period / h).round();
            if !(period.is_finite() && n >= 1.0 && (n * h - period).abs() <= 1e-9 * period) {
                return bad("period", period, "a positive integer multiple of step");
            }
            Some(n as usize)
        }
    };
    let steps = (settings.duration / h).round() as usize;
    let steps = steps.max(1);

    let vehicle = *plant.vehicle();
    let drag = plant.drag();
    // The reference is evaluated once per step and shared with the
    // controller; only the flat-output attitude is needed here.
    let attitude_error =
        |r: &FlatReference, q: &UnitQuaternion<f64>| flat_attitude(&vehicle, drag, r).angle_to(q);

    ctl.reset();
    let mut x = initial.to_vector();
    let mut acc = Accumulator::default();
    let mut samples = Vec::with_capacity(steps / settings.log_every + 2);
    let mut cmd = Command::default();
    let mut outcome = Outcome::Completed;
    let mut flown = 0.0;

    let stop = |t: f64, reason: StopReason, x: &PlantVector| {
        Outcome::Stopped(Diagnostic {
            t,
            reason,
            state: PlantState::from_vector(x),
        })
    };

    // The plant with a rotor fault and its start time, if any.
    let faulted = dist.as_deref().and_then(|d| d.faulted());

    for k in 0..=steps {
        let t = k as f64 * h;
        let before = PlantState::from_vector(&x);
        let rs = before.rigid;
        let r = reference(t);
        let err = rs.position - r.position.d[0];
        let e = err.norm();
        let att = attitude_error(&r, &rs.attitude);
        acc.record(e, att);
        if e > settings.divergence {
            outcome = stop(t, StopReason::Diverged { position_error: e }, &x);
            break;
        }
        let last = k == steps;
        let active = match &faulted {
            Some((tf, p)) if t >= *tf => p,
            _ => plant,
        };
        // The command in force over the coming step (also logged).
        let (step_cmd, act) = if last {
            (cmd, active.actuate(&x, &cmd.wrench))
        } else {
            match hold {
                Some(n) => {
                    if k % n == 0 {
                        match dist.as_deref_mut() {
                            None => cmd = ctl.control(t, n as f64 * h, &rs, &r),
                            Some(d) => {
                                let Ok(seen) = d.observe(&rs) else {
                                    outcome = stop(t, StopReason::Estimator, &x);
                                    break;
                                };
                                let c = ctl.control(t, n as f64 * h, &seen, &r);
                                if !command_finite(&c) {
                                    outcome = stop(t, StopReason::NonFiniteCommand, &x);
                                    break;
                                }
                                let Ok(a) = d.apply(c) else {
                                    outcome = stop(t, StopReason::Estimator, &x);
                                    break;
                                };
                                cmd = a;
                            }
                        }
                    }
                    if !command_finite(&cmd) {
                        outcome = stop(t, StopReason::NonFiniteCommand, &x);
                        break;
                    }
                    let act = match dist.as_deref() {
                        None => plant.step(&mut x, &cmd.wrench, t, h),
                        Some(d) => d.step(active, &mut x, &cmd.wrench, t, h),
                    };
                    (cmd, act)
                }
                None => {
                    let mut stage = 0usize;
                    let mut first = None;
                    let res = crate::integrate::rk4_step(
                        &mut |ts, s: &PlantVector| {
                            let rs = rigid_state(s);
                            let dt = if stage == 0 { h } else { 0.0 };
                            let c = ctl.control(ts, dt, &rs, &reference(ts));
                            if !command_finite(&c) {
                                return Err(ts);
                            }
                            let (mut dx, a) = active.derivative(s, &c.wrench);
                            if let Some(f) = dist.as_deref().and_then(|d| d.force(ts, active)) {
                                let acc = f / active.vehicle().mass;
                                for i in 0..3 {
                                    dx[3 + i] += acc[i];
                                }
                            }
                            if stage == 0 {
                                first = Some((c, a));
                            }
                            stage += 1;
                            Ok(dx)
                        },
                        t,
                        &x,
                        h,
                    );
                    match res {
                        Ok(next) => {
                            let (c, a) = first.unwrap_or_default();
                            x = next;
                            active.finish_step(&mut x, &a);
                            cmd = c;
                            (c, a)
                        }
                        Err(ts) => {
                            outcome = stop(ts, StopReason::NonFiniteCommand, &x);
                            break;
                        }
                    }
                }
            }
        };
        acc.record_tilt(&rs.attitude);
        if k % settings.log_every == 0 || last {
            samples.push(Sample {
                t,
                state: before,
                euler: euler_zyx(&rs.attitude),
                reference: r.position.d[0],
                position_error: err,
                attitude_error: att,
                command: step_cmd,
                actuated: act,
            });
        }
        if !last {
            if let Some(d) = dist.as_deref_mut() {
                d.advance();
            }
            acc.record_step(h, &step_cmd, &act);
            flown = (k + 1) as f64 * h;
            if !x.iter().all(|v| v.is_finite()) {
                outcome = Outcome::Stopped(Diagnostic {
                    t: t + h,
                    reason: StopReason::NonFiniteState,
                    state: before,
                });
                break;
            }
        }
    }
    let finite = outcome.is_completed();
    Ok(Flight {
        samples,
        summary: acc.finish(flown, finite),
        outcome,
    })
}

/// The wrench that holds `plant` in hover (U1 = m g, no torque).
pub fn hover_wrench(plant: &TruthPlant) -> Wrench {
    let v = plant.vehicle();
    Wrench {
        thrust: v.mass * v.gravity,
        torque: Vector3::zeros(),
    }
}

/// Which limits any logged command ran into, over a whole flight.
pub fn any_limited(flight: &Flight) -> Limited {
    flight
        .samples
        .iter()
        .fold(Limited::default(), |a, s| Limited {
            thrust: a.thrust || s.command.limited().thrust,
            tilt: a.tilt || s.command.limited().tilt,
        })
}
