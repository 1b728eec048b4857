//! Flights of any [`FlightController`] on the [`TruthPlant`], flown by
//! [`crate::simulate`].
//!
//! Fixed-step RK4 with one of two timings ([`ControlMode`]):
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
//! [`RunSettings::divergence`], stops it with a [`Stopped`] naming the time,
//! the reason and the last finite state; the samples and summary up to then
//! are kept.
//!
//! Wind, sensor noise, a control delay, rotor faults and flying on a state
//! estimate are added by [`crate::disturb::fly_disturbed`], which runs this
//! same loop.

use super::rigid::{rigid_state, Actuated, PlantState, PlantVector, TruthPlant};
use crate::disturb::Runtime;
use crate::simulate::{
    simulate, Clock, ClosedLoop, ControlMode, Halt, Outcome, Stage, StopReason, Stopped,
};
use crate::wind::wind_force;
use flatloops::control::flatness::{euler_zyx, flat_attitude};
use flatloops::control::{Command, FlatReference, FlightController, Limited, RigidState, Wrench};
use flatloops::trajectory::{Path, Reference, Signal};
use flatloops::{DragModel, Vehicle};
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

/// Settings of a flight.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RunSettings {
    /// Flight duration \[s\], > 0.
    pub duration: f64,
    /// RK4 step \[s\], > 0.
    pub step: f64,
    /// How the control reaches the plant.
    pub control: ControlMode,
    /// Control period \[s\], a whole multiple of the step (held control only).
    pub period: f64,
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
            control: ControlMode::Held,
            period: 1e-3,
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

/// A flight's log, summary and outcome.
#[derive(Debug, Clone, PartialEq)]
pub struct Flight {
    /// Logged samples in time order.
    pub samples: Vec<Sample>,
    /// Aggregates.
    pub summary: Summary,
    /// How it ended.
    pub outcome: Outcome<PlantState>,
}

impl Flight {
    /// The flight if completed, else the stop.
    pub fn completed(self) -> Result<Flight, Box<Stopped<PlantState>>> {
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

/// [`fly`] with the disturbances of `dist`, if any.
pub(crate) fn fly_inner(
    plant: &TruthPlant,
    ctl: &mut dyn FlightController,
    reference: &dyn Fn(f64) -> FlatReference,
    initial: &PlantState,
    settings: &RunSettings,
    dist: Option<&mut Runtime>,
) -> Result<Flight, RunError> {
    let clock = settings.clock()?;
    let x0 = initial.to_vector();
    ctl.reset();
    let mut samples = Vec::with_capacity(clock.steps / settings.log_every + 2);
    let mut system = TruthLoop {
        plant,
        faulted: dist.as_deref().and_then(|d| d.faulted()),
        fault_active: false,
        ctl,
        reference,
        dist,
        log_every: settings.log_every,
        divergence: settings.divergence,
        h: clock.step,
        vehicle: *plant.vehicle(),
        drag: plant.drag(),
        acc: Accumulator::default(),
        flown: 0.0,
        start: Step {
            rigid: initial.rigid,
            reference: reference(0.0),
            error: Vector3::zeros(),
            attitude_error: 0.0,
        },
    };
    let (_, outcome) = simulate(&mut system, &clock, x0, |s| samples.push(*s));
    let finite = outcome.is_completed();
    Ok(Flight {
        samples,
        summary: system.acc.finish(system.flown, finite),
        outcome: outcome.map(|x| PlantState::from_vector(&x)),
    })
}

impl RunSettings {
    /// The simulator's clock, or the setting out of range.
    pub fn clock(&self) -> Result<Clock, RunError> {
        let bad = |field, value, allowed| {
            Err(RunError {
                field,
                value,
                allowed,
            })
        };
        let h = self.step;
        if !(h.is_finite() && h > 0.0) {
            return bad("step", h, "finite and > 0");
        }
        if !(self.duration.is_finite() && self.duration > 0.0) {
            return bad("duration", self.duration, "finite and > 0");
        }
        if self.log_every == 0 {
            return bad("log_every", 0.0, ">= 1");
        }
        if self.divergence.is_nan() || self.divergence <= 0.0 {
            return bad("divergence", self.divergence, "> 0");
        }
        let steps_per_update = match self.control {
            ControlMode::Continuous => 1,
            ControlMode::Held => {
                let period = self.period;
                let n = (period / h).round();
                if !(period.is_finite() && n >= 1.0 && (n * h - period).abs() <= 1e-9 * period) {
                    return bad("period", period, "a positive integer multiple of step");
                }
                n as usize
            }
        };
        Ok(Clock {
            steps: ((self.duration / h).round() as usize).max(1),
            step: h,
            control: self.control,
            steps_per_update,
        })
    }
}

/// What the flight measured at the start of the current step.
#[derive(Debug, Clone, Copy)]
struct Step {
    /// The rigid-body part of the state.
    rigid: RigidState,
    /// The reference at the step's time.
    reference: FlatReference,
    /// Position error p − p_r.
    error: Vector3<f64>,
    /// Attitude error against the flat-output attitude.
    attitude_error: f64,
}

/// A [`FlightController`] on the [`TruthPlant`], with the disturbances,
/// sensors and estimator of a [`Runtime`] if any, as the simulator's closed
/// loop.
struct TruthLoop<'a> {
    plant: &'a TruthPlant,
    /// The plant with a rotor fault and the time it takes over.
    faulted: Option<(f64, TruthPlant)>,
    /// The fault is in force over the current step.
    fault_active: bool,
    ctl: &'a mut dyn FlightController,
    reference: &'a dyn Fn(f64) -> FlatReference,
    dist: Option<&'a mut Runtime>,
    log_every: usize,
    divergence: f64,
    h: f64,
    /// The plant's own vehicle and drag (the flat-output attitude that
    /// every controller is measured against).
    vehicle: Vehicle,
    drag: DragModel,
    acc: Accumulator,
    flown: f64,
    start: Step,
}

impl TruthLoop<'_> {
    /// The plant in force over the current step.
    #[inline]
    fn active(&self) -> &TruthPlant {
        match &self.faulted {
            Some((_, p)) if self.fault_active => p,
            _ => self.plant,
        }
    }

    fn stop(&self, t: f64, reason: StopReason) -> Halt {
        Halt { t, reason }
    }
}

impl ClosedLoop<17> for TruthLoop<'_> {
    type Command = Command;
    type Applied = Actuated;
    type Sample = Sample;

    #[inline]
    fn initial_command(&self) -> Command {
        Command::default()
    }

    #[inline]
    fn begin(&mut self, _k: usize, t: f64, x: &PlantVector) -> Result<(), Halt> {
        // Written field by field, in place: the step's record is large.
        let st = &mut self.start;
        st.rigid = rigid_state(x);
        st.reference = (self.reference)(t);
        st.error = st.rigid.position - st.reference.position.d[0];
        // The reference is evaluated once per step and shared with the
        // controller; only the flat-output attitude is needed here.
        st.attitude_error =
            flat_attitude(&self.vehicle, self.drag, &st.reference).angle_to(&st.rigid.attitude);
        let e = st.error.norm();
        self.acc.record(e, st.attitude_error);
        if e > self.divergence {
            return Err(self.stop(t, StopReason::PositionError { error: e }));
        }
        self.fault_active = matches!(&self.faulted, Some((tf, _)) if t >= *tf);
        Ok(())
    }

    #[inline]
    fn update(&mut self, t: f64, dt: f64, _x: &PlantVector) -> Result<Command, Halt> {
        // Disjoint borrows: the step's record is read in place, not copied.
        let (st, ctl) = (&self.start, &mut *self.ctl);
        let halt = |reason| Halt { t, reason };
        let cmd = match self.dist.as_deref_mut() {
            None => ctl.control(t, dt, &st.rigid, &st.reference),
            Some(d) => {
                let seen = match d.observe(&st.rigid) {
                    Ok(seen) => seen,
                    Err(e) => {
                        return Err(halt(StopReason::Estimator {
                            failure: (&e).into(),
                        }))
                    }
                };
                if let Some(e) = d.disturbance() {
                    ctl.set_disturbance(&e);
                }
                let c = ctl.control(t, dt, &seen, &st.reference);
                if !command_finite(&c) {
                    return Err(halt(StopReason::NonFiniteCommand));
                }
                match d.apply(c) {
                    Ok(a) => a,
                    Err(e) => {
                        return Err(halt(StopReason::Estimator {
                            failure: (&e).into(),
                        }))
                    }
                }
            }
        };
        if !command_finite(&cmd) {
            return Err(halt(StopReason::NonFiniteCommand));
        }
        Ok(cmd)
    }

    #[inline]
    fn actuate(&self, _t: f64, x: &PlantVector, cmd: &Command) -> Actuated {
        self.active().actuate(x, &cmd.wrench)
    }

    #[inline]
    fn derivative(&self, t: f64, x: &PlantVector, act: &Actuated) -> Result<PlantVector, Halt> {
        let active = self.active();
        Ok(
            match self.dist.as_deref().and_then(|d| d.force(t, active)) {
                None => active.derivative_actuated(x, act),
                Some(f) => active.derivative_forced(x, act, &f),
            },
        )
    }

    #[inline]
    fn held_step(
        &self,
        t: f64,
        x: &PlantVector,
        act: &Actuated,
        h: f64,
    ) -> Result<PlantVector, Halt> {
        let active = self.active();
        Ok(match self.dist.as_deref().and_then(|d| d.wind()) {
            None => active.rk4_held(x, act, t, h),
            Some(w) => active.rk4_held_forced(x, act, t, h, |ts| {
                wind_force(active.vehicle(), &w.velocity(ts))
            }),
        })
    }

    #[inline]
    fn stage(
        &mut self,
        t: f64,
        dt: f64,
        x: &PlantVector,
    ) -> Result<Stage<17, Command, Actuated>, Halt> {
        let rs = rigid_state(x);
        let c = self.ctl.control(t, dt, &rs, &(self.reference)(t));
        if !command_finite(&c) {
            return Err(self.stop(t, StopReason::NonFiniteCommand));
        }
        let active = self.active();
        let (mut dx, a) = active.derivative(x, &c.wrench);
        if let Some(f) = self.dist.as_deref().and_then(|d| d.force(t, active)) {
            let acc = f / active.vehicle().mass;
            for i in 0..3 {
                dx[3 + i] += acc[i];
            }
        }
        Ok(Stage {
            derivative: dx,
            command: c,
            applied: a,
        })
    }

    #[inline]
    fn finish_step(&self, x: &mut PlantVector, act: &Actuated) {
        self.active().finish_step(x, act);
    }

    #[inline]
    fn after_step(
        &mut self,
        k: usize,
        t: f64,
        x: &PlantVector,
        cmd: &Command,
        act: &Actuated,
        last: bool,
    ) -> Option<Sample> {
        let st = &self.start;
        self.acc.record_tilt(&st.rigid.attitude);
        let sample = (k % self.log_every == 0 || last).then(|| Sample {
            t,
            state: PlantState::from_vector(x),
            euler: euler_zyx(&st.rigid.attitude),
            reference: st.reference.position.d[0],
            position_error: st.error,
            attitude_error: st.attitude_error,
            command: *cmd,
            actuated: *act,
        });
        if !last {
            if let Some(d) = self.dist.as_deref_mut() {
                d.advance();
            }
            self.acc.record_step(self.h, cmd, act);
            self.flown = (k + 1) as f64 * self.h;
        }
        sample
    }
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
