//! Disturbances, faults and estimate feedback for realizable flights.
//!
//! [`fly_disturbed`] flies any [`FlightController`] on the [`TruthPlant`]
//! like [`crate::plant::fly`], with [`DisturbSettings`] added, every random
//! quantity drawn from the run's `seed`:
//!
//! * **wind** ([`crate::wind`]): mean, `1 − cos` gusts and Dryden
//!   turbulence, acting as relative-velocity drag, i.e. the external force
//!   `F = K w(t)` with the plant's (true) drag coefficients. Mean and gusts
//!   are evaluated at every RK4 stage; the turbulence is held over an
//!   integration step and advanced once per step.
//! * **rotor fault**: from the first integration step that starts at
//!   `t ≥ time`, rotor `rotor` (1..4) produces only `1 − fraction` of its
//!   thrust and reaction torque ([`TruthPlant::with_rotor_efficiency`]).
//!   The mixer does not know.
//! * **control delay** of `sensors.delay_steps` = N control steps
//!   ([`DelayLine`]): the command applied from control step k on is the one
//!   computed at step k − N; before that, the hover wrench `m g` of the
//!   controller's model.
//! * **feedback** ([`Feedback`]): the controller sees the true state, or
//!   the estimate of an EKF, an H∞ KF or the derivative-free KF
//!   ([`crate::estimate`]) on the paper's 12-state model with the controller's (nominal) parameters, fed by the
//!   noisy, biased, sampled-and-held measurements of `sensors`
//!   ([`crate::sensors`]) of the true state.
//!
//! # One control step with an estimator
//!
//! ```text
//! x_k = [ξ, η = ZYX(q), ξ̇, η̇ = W⁻¹(η) ω]          the true state, Euler form
//! y_k = sensors.sample(x_k)                        fresh every rate_hz, held between
//! if fresh: filter.correct(y_k)
//! x̂_k → RigidState (q̂ = Rz(ψ̂)Ry(θ̂)Rx(φ̂), ω̂ = W(η̂) η̂̇) → controller → c_k
//! a_k = delay.push(c_k)                            applied over the coming period
//! filter.predict(u_k),  u_k = [(U1/m) R(η̂) e₃ − g e₃ ;  W(η̂)ᵀ τ]
//! ```
//!
//! With the vehicle's sensors (`sensors.suite`, [`crate::sensors::suite`])
//! the filter is the 21-state EKF or H∞ KF or the DKF of [`SuiteEstimator`] instead: the step's readings
//! (gyro, accelerometer, delayed position and yaw) are corrected in the
//! order they were taken, and it predicts with the mixer's thrust and body
//! torque directly.
//!
//! With disturbance states in the filter (`estimator.disturbance`), the
//! estimate of the force and torque is handed to the controller before its
//! step ([`FlightController::set_disturbance`]); a controller uses it only
//! if its own settings ask for compensation.
//!
//! where `(U1, τ)` is the applied command after the flight computer's own
//! mixer (nominal airframe, rotor limits), i.e. what it believes the rotors
//! produce: the filter never reads the truth plant's rotor states. The filter
//! step is the control period; it starts at the true initial state.
//! Estimation and sensors need the held timing; wind and rotor faults work
//! with either timing. With [`DisturbSettings::default`] the flight is the
//! one [`crate::plant::fly`] flies, bit for bit. Nothing allocates per step.
//!
//! ```
//! use flatloops::control::pid::{PidController, PidSettings};
//! use flatloops::quadrotor::mixer::Airframe;
//! use flatloops::trajectory::{Hover, Path, Signal};
//! use flatloops::{DragModel, Vehicle};
//! use flatloops_sim::disturb::{fly_disturbed, DisturbSettings, Feedback};
//! use flatloops_sim::plant::{Actuation, FlatTrajectory, RunSettings, TruthPlant};
//! use flatloops_sim::sensors::SensorSettings;
//!
//! let vehicle = Vehicle::paper();
//! let actuation = Actuation::Rotors { airframe: Airframe::paper(), motor_lag: false };
//! let plant = TruthPlant::new(vehicle, DragModel::Velocity, actuation).unwrap();
//! let mut ctl = PidController::new(vehicle, DragModel::Velocity, PidSettings::default()).unwrap();
//! let reference = FlatTrajectory {
//!     path: Path::Hover(Hover { position: [0.0, 0.0, 1.0] }),
//!     yaw: Signal::Constant { value: 0.0 },
//! };
//! let x0 = plant.initial_state(&reference.at(0.0));
//! let settings = RunSettings { duration: 1.0, ..RunSettings::default() };
//! let disturb = DisturbSettings {
//!     seed: 7,
//!     feedback: Feedback::Ekf,
//!     sensors: SensorSettings { position_noise: [0.01; 3], ..Default::default() },
//!     ..Default::default()
//! };
//! let flight = fly_disturbed(&plant, &vehicle, &mut ctl, &|t| reference.at(t), &x0,
//!                            &settings, &disturb).unwrap();
//! assert!(flight.outcome.is_completed());
//! assert!(flight.summary.position_max_error < 0.1);
//! ```

use crate::estimate::suite::{SuiteEstimator, SuiteSetup};
use crate::estimate::{EstimateError, EstimatorKind, EstimatorSettings, Filter};
use crate::plant::realizable::{fly_inner, Flight, RunError, RunSettings};
use crate::plant::rigid::{PlantError, TruthPlant};
use crate::sensors::suite::SuiteSensors;
use crate::sensors::{DelayLine, SensorError, SensorSettings, Sensors};
use crate::setting::SettingError;
use crate::simulate::ControlMode;
use crate::wind::{wind_force, Wind, WindError, WindSettings};
use flatloops::control::flatness::euler_zyx;
use flatloops::control::{
    Command, Disturbance, FlatReference, FlightController, RigidState, Wrench,
};
use flatloops::quadrotor::attitude::{body_to_euler_rate, euler_rate_to_body, rotation};
use flatloops::quadrotor::mixer::Mixer;
use flatloops::quadrotor::paper_form::{Input, PaperModel, Singular, State};
use flatloops::Vehicle;
use nalgebra::{UnitQuaternion, Vector3};
use serde::{Deserialize, Serialize};

/// What the controller sees.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, Serialize, Deserialize)]
pub enum Feedback {
    /// The true state.
    #[default]
    #[serde(rename = "true")]
    True,
    /// The extended Kalman filter's estimate.
    #[serde(rename = "ekf")]
    Ekf,
    /// The nonlinear H∞ Kalman filter's estimate.
    #[serde(rename = "hinf")]
    Hinf,
    /// The derivative-free nonlinear Kalman filter's estimate
    /// ([`crate::estimate::dkf`]).
    #[serde(rename = "dkf")]
    Dkf,
}

impl Feedback {
    /// Every feedback source, in the order of the tables.
    pub const ALL: [Self; 4] = [Self::True, Self::Ekf, Self::Hinf, Self::Dkf];

    /// The name used in tables and specs: `true`, `ekf`, `hinf`, `dkf`.
    pub fn name(self) -> &'static str {
        match self {
            Self::True => "true",
            Self::Ekf => "ekf",
            Self::Hinf => "hinf",
            Self::Dkf => "dkf",
        }
    }

    /// The filter kind, if any.
    pub fn estimator(self) -> Option<EstimatorKind> {
        match self {
            Self::True => None,
            Self::Ekf => Some(EstimatorKind::Ekf),
            Self::Hinf => Some(EstimatorKind::Hinf),
            Self::Dkf => Some(EstimatorKind::Dkf),
        }
    }
}

/// Loss of thrust on one rotor from a given time.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RotorFault {
    /// Which rotor, 1..4 (the mixer's numbering).
    pub rotor: usize,
    /// Fraction of its thrust lost, in \[0, 1\].
    pub fraction: f64,
    /// When the fault starts \[s\], ≥ 0.
    pub time: f64,
}

impl RotorFault {
    /// Checks every field; errors name the field (`rotor_fault.…`).
    pub fn validate(&self) -> Result<(), DisturbError> {
        if !(1..=4).contains(&self.rotor) {
            return Err(bad("rotor_fault.rotor", self.rotor, "1 to 4"));
        }
        if !(self.fraction.is_finite() && (0.0..=1.0).contains(&self.fraction)) {
            return Err(bad("rotor_fault.fraction", self.fraction, "in [0, 1]"));
        }
        if !(self.time.is_finite() && (0.0..=1e6).contains(&self.time)) {
            return Err(bad("rotor_fault.time", self.time, "in [0, 1e6] s"));
        }
        Ok(())
    }
}

/// Everything [`fly_disturbed`] adds to a flight. The default adds nothing.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct DisturbSettings {
    /// The run's seed: turbulence and sensor noise draw from its
    /// [`crate::rng::Stream::Wind`] and [`crate::rng::Stream::Sensors`] streams.
    pub seed: u64,
    /// Wind (default calm).
    pub wind: WindSettings,
    /// Sensor noise, bias, rate and control delay (default perfect, no delay).
    pub sensors: SensorSettings,
    /// What the controller sees (default the true state).
    pub feedback: Feedback,
    /// Filter tuning; its `kind` is ignored (taken from `feedback`).
    pub estimator: EstimatorSettings,
    /// A rotor fault (rotor actuation only).
    pub rotor_fault: Option<RotorFault>,
}

impl DisturbSettings {
    /// Checks every field; errors name it (`wind.gusts[0].duration`,
    /// `sensors.rate_hz`, `estimator.theta`, `rotor_fault.rotor`, …).
    pub fn validate(&self) -> Result<(), DisturbError> {
        self.wind.validate().map_err(|e| within(e, "wind."))?;
        self.sensors.validate().map_err(|e| sensor_error(&e))?;
        self.estimator.validate().map_err(|e| match e {
            EstimateError::Setting(s) => within(s, "estimator."),
            other => DisturbError::Estimator(other),
        })?;
        if let Some(f) = &self.rotor_fault {
            f.validate()?;
        }
        if self.sensors.suite.is_some()
            && self.feedback != Feedback::True
            && self.estimator.disturbance.is_none()
        {
            return Err(bad(
                "estimator.disturbance",
                "none",
                "set with [sensors.suite]: the filter on the vehicle's sensors carries the force and torque states",
            ));
        }
        Ok(())
    }

    /// Whether the controller needs the held timing (an estimator or a delay).
    pub fn needs_held(&self) -> bool {
        self.feedback != Feedback::True || self.sensors.delay_steps > 0
    }
}

/// A disturbed flight could not be set up.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum DisturbError {
    /// A setting out of range (part `disturbance`, the field dotted from
    /// there).
    #[error(transparent)]
    Setting(SettingError),
    /// The runner rejected a setting.
    #[error(transparent)]
    Run(#[from] RunError),
    /// The plant rejected a parameter.
    #[error(transparent)]
    Plant(#[from] PlantError),
    /// The filter could not be set up.
    #[error(transparent)]
    Estimator(EstimateError),
}

fn bad(field: &str, value: impl crate::setting::Shown, allowed: &'static str) -> DisturbError {
    DisturbError::Setting(SettingError::new("disturbance", field, value, allowed))
}

/// A part's setting error as a disturbance setting, its field under
/// `prefix` (`"wind."`, `"estimator."`, …).
fn within(e: SettingError, prefix: &str) -> DisturbError {
    DisturbError::Setting(SettingError {
        part: "disturbance",
        field: format!("{prefix}{}", e.field),
        ..e
    })
}

fn sensor_error(e: &SensorError) -> DisturbError {
    within(e.clone(), "sensors.")
}

/// The paper's 12-state form `[ξ, η, ξ̇, η̇]` of a rigid-body state: ZYX Euler
/// angles of the attitude and `η̇ = W⁻¹(η) ω`. Singular where cos θ = 0.
pub fn paper_state(s: &RigidState) -> Result<State, Singular> {
    let eta = euler_zyx(&s.attitude);
    let w_inv = body_to_euler_rate(&eta).ok_or(Singular { theta: eta[1] })?;
    let eta_dot = w_inv * s.omega;
    let mut x = State::zeros();
    x.fixed_rows_mut::<3>(0).copy_from(&s.position);
    x.fixed_rows_mut::<3>(3).copy_from(&eta);
    x.fixed_rows_mut::<3>(6).copy_from(&s.velocity);
    x.fixed_rows_mut::<3>(9).copy_from(&eta_dot);
    Ok(x)
}

/// The rigid-body state of a 12-state `[ξ, η, ξ̇, η̇]`: `q = Rz(ψ)Ry(θ)Rx(φ)`,
/// `ω = W(η) η̇`.
pub fn rigid_from_paper(x: &State) -> RigidState {
    let eta = x.fixed_rows::<3>(3).into_owned();
    let eta_dot = x.fixed_rows::<3>(9).into_owned();
    RigidState {
        position: x.fixed_rows::<3>(0).into_owned(),
        velocity: x.fixed_rows::<3>(6).into_owned(),
        attitude: UnitQuaternion::from_euler_angles(eta[0], eta[1], eta[2]),
        omega: euler_rate_to_body(&eta) * eta_dot,
    }
}

/// The paper model's input `u = [(U1/m) R(η) e₃ − g e₃ ; W(η)ᵀ τ]` (eq. 13
/// and τ_η = Wᵀ τ_B) of a wrench at the Euler attitude `eta`, for `vehicle`.
pub fn paper_input(w: &Wrench, eta: &Vector3<f64>, vehicle: &Vehicle) -> Input {
    let v = rotation(eta) * Vector3::z() * (w.thrust / vehicle.mass)
        - Vector3::new(0.0, 0.0, vehicle.gravity);
    let tau = euler_rate_to_body(eta).transpose() * w.torque;
    Input::new(v[0], v[1], v[2], tau[0], tau[1], tau[2])
}

/// The per-flight state of the disturbances (allocated once).
pub(crate) struct Runtime {
    faulted: Option<(f64, TruthPlant)>,
    wind: Option<Wind>,
    sensors: Sensors,
    filter: Option<Filter>,
    /// The vehicle's sensors and the filter on them, instead of the two above.
    suite: Option<(SuiteSensors, SuiteEstimator)>,
    delay: DelayLine<Command>,
    model: Vehicle,
    mixer: Option<Mixer>,
    err_sq: f64,
    n: usize,
}

impl Runtime {
    /// The faulted plant and the time it takes over, if any.
    pub(crate) fn faulted(&self) -> Option<(f64, TruthPlant)> {
        self.faulted
    }

    /// The wind force at `t` on `plant` \[N\], `None` in calm air.
    #[inline]
    pub(crate) fn force(&self, t: f64, plant: &TruthPlant) -> Option<Vector3<f64>> {
        self.wind
            .as_ref()
            .map(|w| wind_force(plant.vehicle(), &w.velocity(t)))
    }

    /// The wind, if any.
    #[inline]
    pub(crate) fn wind(&self) -> Option<&Wind> {
        self.wind.as_ref()
    }

    /// After every integration step.
    #[inline]
    pub(crate) fn advance(&mut self) {
        if let Some(w) = &mut self.wind {
            w.advance();
        }
    }

    /// What the controller sees at a control update, given the true state.
    #[inline]
    pub(crate) fn observe(&mut self, truth: &RigidState) -> Result<RigidState, EstimateError> {
        let est = if let Some((s, f)) = &mut self.suite {
            f.correct_all(&s.sample(truth))?;
            f.state()
        } else {
            let Some(f) = &mut self.filter else {
                return Ok(*truth);
            };
            let xt = paper_state(truth)?;
            let y = self.sensors.sample(&xt);
            if y.fresh {
                f.correct(&y.measurement)?;
            }
            f.state()
        };
        self.err_sq += (est.fixed_rows::<3>(0) - truth.position).norm_squared();
        self.n += 1;
        Ok(rigid_from_paper(est))
    }

    /// The command applied from this control update on, given the one just
    /// computed; the filter predicts with it.
    #[inline]
    pub(crate) fn apply(&mut self, c: Command) -> Result<Command, EstimateError> {
        let a = self.delay.push(c);
        if self.suite.is_none() && self.filter.is_none() {
            return Ok(a);
        }
        let w = match &self.mixer {
            None => a.wrench,
            Some(m) => {
                let mixed = m.mix(a.wrench.thrust, &a.wrench.torque);
                let (thrust, torque) = m.allocate(&mixed.thrust);
                Wrench { thrust, torque }
            }
        };
        match (&mut self.suite, &mut self.filter) {
            (Some((_, f)), _) => f.predict(&w)?,
            (None, Some(f)) => {
                let eta = f.state().fixed_rows::<3>(3).into_owned();
                f.predict(&paper_input(&w, &eta, &self.model))?
            }
            (None, None) => {}
        }
        Ok(a)
    }

    /// The filter's force and torque disturbance estimate, if it carries one.
    #[inline]
    pub(crate) fn disturbance(&self) -> Option<Disturbance> {
        let (force, torque) = match &self.suite {
            Some((_, f)) => f.disturbance(),
            None => self.filter.as_ref()?.disturbance()?,
        };
        Some(Disturbance { force, torque })
    }

    /// RMS of |p̂ − p| over the control updates (0 without a filter).
    pub(crate) fn estimate_rmse(&self) -> f64 {
        if self.n == 0 {
            0.0
        } else {
            (self.err_sq / self.n as f64).sqrt()
        }
    }
}

/// Flies `ctl` on `plant` along `reference` from `initial` with the
/// disturbances of `disturb` (see the module documentation). `model` is the
/// controller's model of the vehicle (the filter's model and the hover wrench
/// of the delay line); the plant's own vehicle may differ from it. Errors for
/// out-of-range settings; a flight that goes wrong returns normally with
/// [`crate::simulate::Outcome::Stopped`] (an estimator failure is
/// [`crate::simulate::StopReason::Estimator`], with how it failed).
pub fn fly_disturbed(
    plant: &TruthPlant,
    model: &Vehicle,
    ctl: &mut dyn FlightController,
    reference: &dyn Fn(f64) -> FlatReference,
    initial: &crate::plant::PlantState,
    settings: &RunSettings,
    disturb: &DisturbSettings,
) -> Result<Flight, DisturbError> {
    disturb.validate()?;
    let control_dt = match settings.control {
        ControlMode::Held => settings.period,
        ControlMode::Continuous => {
            if disturb.needs_held() {
                return Err(bad(
                    "timing",
                    "continuous",
                    "held control timing with an estimator or a control delay",
                ));
            }
            settings.step
        }
    };
    let faulted = match &disturb.rotor_fault {
        None => None,
        Some(f) => Some((
            f.time,
            plant.with_rotor_efficiency(f.rotor - 1, 1.0 - f.fraction)?,
        )),
    };
    let wind = if disturb.wind == WindSettings::default() {
        None
    } else {
        Some(
            Wind::new(&disturb.wind, settings.step, disturb.seed)
                .map_err(|e: WindError| within(e, "wind."))?,
        )
    };
    let sensors =
        Sensors::new(&disturb.sensors, control_dt, disturb.seed).map_err(|e| sensor_error(&e))?;
    let (mut filter, mut suite) = (None, None);
    if let Some(kind) = disturb.feedback.estimator() {
        let x0 = paper_state(&initial.rigid)
            .map_err(|e| DisturbError::Estimator(EstimateError::Singular(e)))?;
        let est = EstimatorSettings {
            kind,
            ..disturb.estimator
        };
        let paper = PaperModel::new(*model, plant.drag());
        match &disturb.sensors.suite {
            None => {
                filter = Some(
                    Filter::with_sensors(paper, &est, &disturb.sensors, control_dt, x0)
                        .map_err(DisturbError::Estimator)?,
                )
            }
            Some(s) => {
                let truth = SuiteSensors::new(s, control_dt, plant.vehicle().gravity, disturb.seed)
                    .map_err(|e| sensor_error(&e))?;
                let f = SuiteSetup::new(paper, &est, &s.resolve(), control_dt, x0)
                    .and_then(|setup| SuiteEstimator::new(&setup))
                    .map_err(DisturbError::Estimator)?;
                suite = Some((truth, f));
            }
        }
    }
    let hover = Command {
        wrench: Wrench {
            thrust: model.mass * model.gravity,
            torque: Vector3::zeros(),
        },
        ..Command::default()
    };
    let mut rt = Runtime {
        faulted,
        wind,
        sensors,
        filter,
        suite,
        delay: DelayLine::new(disturb.sensors.delay_steps, hover),
        model: *model,
        mixer: plant.mixer().copied(),
        err_sq: 0.0,
        n: 0,
    };
    let mut flight = fly_inner(plant, ctl, reference, initial, settings, Some(&mut rt))?;
    flight.summary.estimate_position_rmse = rt.estimate_rmse();
    Ok(flight)
}
