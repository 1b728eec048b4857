//! A tracking task stepped from outside: the rigid-body truth plant on its
//! rotors, a flat-output reference to follow, optional wind and sensors, and
//! a normalised four-channel action held over one control period. It is the
//! core of a reinforcement-learning environment (the Python package's
//! Gymnasium environment wraps it), and a way to fly a policy that is not a
//! [`FlightController`](flatloops::control::FlightController).
//!
//! # Action (4, each in \[−1, 1\])
//!
//! * `a[0]`: collective thrust, `U1 = (a[0] + 1)/2 · thrust_max` \[N\];
//! * `a[1..4]` with [`ActionMode::Torque`]: body torques
//!   `τ_i = a[i+1] · torque_max[i]` \[N·m\];
//! * `a[1..4]` with [`ActionMode::BodyRate`]: body-rate setpoints
//!   `ω*_i = a[i+1] · rate_max[i]` \[rad/s\], tracked by the rate loop
//!   `τ = J·k_rate∘(ω* − ω) + ω × Jω`, evaluated once per control period.
//!
//! Values outside \[−1, 1\] are clamped. The rotors' own limits (the mixer)
//! apply after that, as on every flight of the truth plant.
//!
//! # Observation (18)
//!
//! `[p − p_r (3, m), v − v_r (3, m/s), R row-major (9), ω (3, rad/s)]`:
//! position and velocity errors against the reference in the inertial frame,
//! the body-to-inertial rotation matrix and the body rates, each clipped to
//! [`Tracking::observation_bound`] (±2·`max_error`, ±50 m/s, ±1, ±100 rad/s;
//! a non-finite entry reads 0, on the step that terminates the episode). With
//! [`SensorSettings`] other than perfect, position, attitude and rates are
//! what the sensors give ([`crate::sensors`]: noise, bias, sample and hold,
//! the attitude as ZYX angles and the rates as Euler-angle rates, mapped back
//! to R and ω); the velocity is not sensed and is given exactly.
//!
//! # Reward and end of an episode
//!
//! Per step, `r = −(|p − p_r| + 0.1·|v − v_r| + 0.01·|ω|)·period/0.01`, from
//! the true state after the step (so a 100 Hz task pays its errors once per
//! step, and a faster one proportionally less per step). The episode
//! terminates when the position error exceeds `max_error`, the body turns
//! upside down, or the state is not finite; it is truncated at `duration`.
//!
//! ```
//! use flatloops_sim::task::{Tracking, TaskSettings};
//! let mut task = Tracking::new(TaskSettings::crazyflie_hover()).unwrap();
//! task.reset(7, [0.0; 3]);
//! // Hover thrust, no torque: stays on the reference.
//! let a = task.action_of(&task.hover_wrench());
//! let step = task.step(&a);
//! assert!(!step.terminated && step.reward > -1e-6);
//! ```

use crate::plant::realizable::FlatTrajectory;
use crate::plant::rigid::{rigid_state, Actuation, PlantVector, TruthPlant};
use crate::sensors::{SensorSettings, Sensors, MEASURED_STATES};
use crate::wind::{wind_force, Wind, WindSettings};
use flatloops::control::{FlatReference, RigidState, Wrench};
use flatloops::quadrotor::mixer::Airframe;
use flatloops::trajectory::{Hover, Path, Signal};
use flatloops::{DragModel, Vehicle};
use nalgebra::Vector3;

/// Length of an observation.
pub const OBSERVATION_DIM: usize = 18;
/// Length of an action.
pub const ACTION_DIM: usize = 4;

/// What the last three action channels command.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum ActionMode {
    /// Body torques, as a fraction of `torque_max`.
    #[default]
    Torque,
    /// Body-rate setpoints, as a fraction of `rate_max`, for the task's rate loop.
    BodyRate,
}

/// The settings of a [`Tracking`] task.
#[derive(Debug, Clone, PartialEq)]
pub struct TaskSettings {
    /// The plant's vehicle.
    pub vehicle: Vehicle,
    /// Its rotors.
    pub airframe: Airframe,
    /// Whether the rotors follow their commands with a first-order lag.
    pub motor_lag: bool,
    /// Drag model of the plant.
    pub drag: DragModel,
    /// The reference to track.
    pub reference: FlatTrajectory,
    /// Episode length \[s\], > 0.
    pub duration: f64,
    /// RK4 step \[s\], in (0, 0.01].
    pub step: f64,
    /// Control period \[s\]: one action is held this long; a whole number of steps.
    pub period: f64,
    /// What the action's last three channels command.
    pub action: ActionMode,
    /// Thrust at `a[0] = 1` \[N\], > 0.
    pub thrust_max: f64,
    /// Torque at `a[i] = 1` \[N·m\], each > 0.
    pub torque_max: [f64; 3],
    /// Body rate at `a[i] = 1` \[rad/s\], each > 0 ([`ActionMode::BodyRate`]).
    pub rate_max: [f64; 3],
    /// Rate-loop gain per body axis \[1/s\], each > 0 ([`ActionMode::BodyRate`]).
    pub rate_gain: [f64; 3],
    /// Position error that ends an episode \[m\], > 0.
    pub max_error: f64,
    /// Wind (default calm).
    pub wind: WindSettings,
    /// Sensors (default perfect).
    pub sensors: SensorSettings,
}

impl TaskSettings {
    /// A Crazyflie hovering at 1 m for 5 s at 100 Hz ([`hover`](Self::hover)).
    pub fn crazyflie_hover() -> Self {
        Self::hover(Vehicle::crazyflie(), Airframe::crazyflie())
    }

    /// `vehicle` on `airframe` hovering at 1 m for 5 s at 100 Hz (RK4 at
    /// 1 kHz): torque actions, the thrust range of the four rotors and the
    /// torque range of [`torque_range`], body rates to 10 rad/s with a rate
    /// gain of 20/s, velocity drag, no motor lag, calm air, perfect sensors,
    /// an episode ending at 2 m of position error.
    pub fn hover(vehicle: Vehicle, airframe: Airframe) -> Self {
        Self {
            vehicle,
            airframe,
            motor_lag: false,
            drag: DragModel::Velocity,
            reference: FlatTrajectory {
                path: Path::Hover(Hover {
                    position: [0.0, 0.0, 1.0],
                }),
                yaw: Signal::Constant { value: 0.0 },
            },
            duration: 5.0,
            step: 1e-3,
            period: 1e-2,
            action: ActionMode::Torque,
            thrust_max: 4.0 * airframe.thrust_max,
            torque_max: torque_range(&airframe),
            rate_max: [10.0; 3],
            rate_gain: [20.0; 3],
            max_error: 2.0,
            wind: WindSettings::default(),
            sensors: SensorSettings::default(),
        }
    }

    /// Checks every value; the error names the field, the value and what is allowed.
    pub fn validate(&self) -> Result<(), TaskError> {
        let positive = |field: &'static str, v: f64| {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err(TaskError::new(field, v, "a finite number > 0"))
            }
        };
        positive("duration", self.duration)?;
        positive("thrust_max", self.thrust_max)?;
        positive("max_error", self.max_error)?;
        if !(self.step > 0.0 && self.step <= 0.01) {
            return Err(TaskError::new("step", self.step, "in (0, 0.01] s"));
        }
        self.steps_per_action()?;
        for (name, v) in [
            ("torque_max", self.torque_max),
            ("rate_max", self.rate_max),
            ("rate_gain", self.rate_gain),
        ] {
            for x in v {
                positive(name, x)?;
            }
        }
        self.wind
            .validate()
            .map_err(|e| TaskError::new("wind", e, "valid wind settings"))?;
        self.sensors
            .validate()
            .map_err(|e| TaskError::new("sensors", e, "valid sensor settings"))?;
        self.reference.path.check().map_err(|(f, v)| {
            TaskError::new("reference.path", format!("{f} = {v}"), "a valid path")
        })?;
        Ok(())
    }

    fn steps_per_action(&self) -> Result<usize, TaskError> {
        let r = self.period / self.step;
        let n = r.round();
        if self.period.is_finite() && n >= 1.0 && (r - n).abs() <= 1e-9 * r && n <= 1e6 {
            Ok(n as usize)
        } else {
            Err(TaskError::new(
                "period",
                self.period,
                "a whole number (1 to 10⁶) of steps",
            ))
        }
    }
}

/// The largest torque per body axis the airframe's rotors can give, each
/// rotor anywhere in its thrust range \[N·m\].
pub fn torque_range(airframe: &Airframe) -> [f64; 3] {
    let mixer = airframe.mixer();
    let mut best = [0.0_f64; 3];
    for corner in 0..16u32 {
        let f: [f64; 4] = core::array::from_fn(|i| {
            if corner & (1 << i) != 0 {
                airframe.thrust_max
            } else {
                airframe.thrust_min
            }
        });
        let (_, torque) = mixer.allocate(&f);
        for i in 0..3 {
            best[i] = best[i].max(torque[i].abs());
        }
    }
    best
}

/// A task setting out of range.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("task setting `{field}` = {value}: allowed {allowed}")]
pub struct TaskError {
    /// The setting.
    pub field: String,
    /// Its value.
    pub value: String,
    /// What is allowed.
    pub allowed: String,
}

impl TaskError {
    fn new(field: &str, value: impl ToString, allowed: &str) -> Self {
        Self {
            field: field.into(),
            value: value.to_string(),
            allowed: allowed.into(),
        }
    }
}

/// The result of one [`Tracking::step`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StepResult {
    /// The observation after the step.
    pub observation: [f64; OBSERVATION_DIM],
    /// The step's reward.
    pub reward: f64,
    /// The episode ended (lost the reference, upside down or not finite).
    pub terminated: bool,
    /// The episode reached its duration.
    pub truncated: bool,
    /// The wrench commanded from the action (before the rotors' limits).
    pub wrench: Wrench,
}

/// The tracking task; see the module documentation.
#[derive(Debug, Clone)]
pub struct Tracking {
    settings: TaskSettings,
    plant: TruthPlant,
    steps_per_action: usize,
    x: PlantVector,
    t: f64,
    step_index: usize,
    wind: Option<Wind>,
    sensors: Sensors,
}

impl Tracking {
    /// The task with `settings`, validated; call [`reset`](Self::reset) to start.
    pub fn new(settings: TaskSettings) -> Result<Self, TaskError> {
        settings.validate()?;
        let steps_per_action = settings.steps_per_action()?;
        let plant = TruthPlant::new(
            settings.vehicle,
            settings.drag,
            Actuation::Rotors {
                airframe: settings.airframe,
                motor_lag: settings.motor_lag,
            },
        )
        .map_err(|e| TaskError::new("vehicle", e, "a valid vehicle and airframe"))?;
        let sensors = Sensors::new(&settings.sensors, settings.period, 0)
            .map_err(|e| TaskError::new("sensors", e, "valid sensor settings"))?;
        let x = plant.initial_state(&settings.reference.at(0.0)).to_vector();
        Ok(Self {
            settings,
            plant,
            steps_per_action,
            x,
            t: 0.0,
            step_index: 0,
            wind: None,
            sensors,
        })
    }

    /// Starts an episode: the state that flies the reference exactly at t = 0,
    /// moved by `offset` \[m\]; `seed` seeds the turbulence and the sensor
    /// noise. Returns the first observation.
    pub fn reset(&mut self, seed: u64, offset: [f64; 3]) -> [f64; OBSERVATION_DIM] {
        let s = &self.settings;
        let mut x0 = self.plant.initial_state(&s.reference.at(0.0));
        x0.rigid.position += Vector3::from(offset);
        self.x = x0.to_vector();
        self.t = 0.0;
        self.step_index = 0;
        // Validated in `new`: these cannot fail.
        self.wind = if s.wind == WindSettings::default() {
            None
        } else {
            Wind::new(&s.wind, s.step, seed).ok()
        };
        if let Ok(sensors) = Sensors::new(&s.sensors, s.period, seed) {
            self.sensors = sensors;
        }
        self.observe()
    }

    /// The settings.
    pub fn settings(&self) -> &TaskSettings {
        &self.settings
    }

    /// The time \[s\].
    pub fn time(&self) -> f64 {
        self.t
    }

    /// The true state, quaternion normalised.
    pub fn state(&self) -> RigidState {
        rigid_state(&self.x)
    }

    /// The reference at the current time.
    pub fn reference(&self) -> FlatReference {
        self.settings.reference.at(self.t)
    }

    /// The weight-balancing thrust with zero torque.
    pub fn hover_wrench(&self) -> Wrench {
        let v = &self.settings.vehicle;
        Wrench {
            thrust: v.mass * v.gravity,
            torque: Vector3::zeros(),
        }
    }

    /// The wrench an action commands at the current state.
    pub fn wrench(&self, action: &[f64; ACTION_DIM]) -> Wrench {
        let s = &self.settings;
        let a: [f64; 4] = core::array::from_fn(|i| {
            let v = action[i];
            if v.is_nan() {
                0.0
            } else {
                v.clamp(-1.0, 1.0)
            }
        });
        let thrust = 0.5 * (a[0] + 1.0) * s.thrust_max;
        let torque = match s.action {
            ActionMode::Torque => Vector3::new(
                a[1] * s.torque_max[0],
                a[2] * s.torque_max[1],
                a[3] * s.torque_max[2],
            ),
            ActionMode::BodyRate => {
                let x = self.state();
                let j = Vector3::from(s.vehicle.inertia());
                let target = Vector3::new(
                    a[1] * s.rate_max[0],
                    a[2] * s.rate_max[1],
                    a[3] * s.rate_max[2],
                );
                let e = (target - x.omega).component_mul(&Vector3::from(s.rate_gain));
                j.component_mul(&e) + x.omega.cross(&j.component_mul(&x.omega))
            }
        };
        Wrench { thrust, torque }
    }

    /// The torque-mode action that commands `wrench` (clamped to \[−1, 1\]):
    /// how a [`FlightController`](flatloops::control::FlightController)'s
    /// command becomes an action.
    pub fn action_of(&self, wrench: &Wrench) -> [f64; ACTION_DIM] {
        let s = &self.settings;
        let c = |v: f64| if v.is_nan() { 0.0 } else { v.clamp(-1.0, 1.0) };
        [
            c(2.0 * wrench.thrust / s.thrust_max - 1.0),
            c(wrench.torque[0] / s.torque_max[0]),
            c(wrench.torque[1] / s.torque_max[1]),
            c(wrench.torque[2] / s.torque_max[2]),
        ]
    }

    /// Holds `action` over one control period and returns what followed.
    pub fn step(&mut self, action: &[f64; ACTION_DIM]) -> StepResult {
        let wrench = self.wrench(action);
        let h = self.settings.step;
        for _ in 0..self.steps_per_action {
            match &self.wind {
                None => {
                    self.plant.step(&mut self.x, &wrench, self.t, h);
                }
                Some(w) => {
                    let v = self.settings.vehicle;
                    self.plant
                        .step_forced(&mut self.x, &wrench, self.t, h, |t| {
                            wind_force(&v, &w.velocity(t))
                        });
                }
            }
            if let Some(w) = &mut self.wind {
                w.advance();
            }
            self.step_index += 1;
            self.t = self.step_index as f64 * h;
        }
        let truth = self.state();
        let r = self.reference();
        let ep = (truth.position - r.position.value()).norm();
        let ev = (truth.velocity - r.position.vel()).norm();
        let finite = self.x.iter().all(|v| v.is_finite());
        let upright = truth.attitude.transform_vector(&Vector3::z())[2] > 0.0;
        let reward = -(ep + 0.1 * ev + 0.01 * truth.omega.norm()) * self.settings.period / 0.01;
        let terminated = !finite || !upright || ep > self.settings.max_error;
        let truncated = !terminated && self.t >= self.settings.duration - 0.5 * h;
        StepResult {
            observation: self.observe(),
            reward: if finite { reward } else { -1e3 },
            terminated,
            truncated,
            wrench,
        }
    }

    /// The bound of each observation entry: the observation lies in
    /// `[−b, b]` entry by entry.
    pub fn observation_bound(&self) -> [f64; OBSERVATION_DIM] {
        let mut b = [1.0; OBSERVATION_DIM];
        b[..3].fill(2.0 * self.settings.max_error);
        b[3..6].fill(50.0);
        b[15..].fill(100.0);
        b
    }

    /// The observation of the current state (see the module documentation).
    fn observe(&mut self) -> [f64; OBSERVATION_DIM] {
        let mut seen = self.state();
        if self.settings.sensors != SensorSettings::default() {
            if let Ok(mut paper) = crate::disturb::paper_state(&seen) {
                let y = self.sensors.sample(&paper).measurement;
                for (i, &k) in MEASURED_STATES.iter().enumerate() {
                    paper[k] = y[i];
                }
                let velocity = seen.velocity;
                seen = crate::disturb::rigid_from_paper(&paper);
                seen.velocity = velocity;
            }
        }
        let r = self.reference();
        let ep = seen.position - r.position.value();
        let ev = seen.velocity - r.position.vel();
        let m = seen.attitude.to_rotation_matrix();
        let m = m.matrix();
        let mut o = [0.0; OBSERVATION_DIM];
        o[..3].copy_from_slice(ep.as_slice());
        o[3..6].copy_from_slice(ev.as_slice());
        for i in 0..3 {
            for j in 0..3 {
                o[6 + 3 * i + j] = m[(i, j)];
            }
        }
        o[15..].copy_from_slice(seen.omega.as_slice());
        for (v, b) in o.iter_mut().zip(self.observation_bound()) {
            *v = if v.is_finite() { v.clamp(-b, b) } else { 0.0 };
        }
        o
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use flatloops::control::flatness::{FlatnessController, FlatnessSettings};
    use flatloops::control::FlightController;

    #[test]
    fn the_flatness_controller_as_a_policy_tracks_a_helix_from_an_offset() {
        let mut s = TaskSettings::crazyflie_hover();
        s.reference.path = Path::Helix(flatloops::trajectory::EllipseHelix::circle(
            0.5, 10.0, 0.0, 1.0,
        ));
        s.period = 1e-3;
        let mut task = Tracking::new(s).unwrap();
        let v = Vehicle::crazyflie();
        let mut ctl =
            FlatnessController::new(v, DragModel::Velocity, FlatnessSettings::for_vehicle(&v))
                .unwrap();
        task.reset(1, [0.1, -0.1, 0.0]);
        let last = loop {
            let c = ctl.control(task.time(), 1e-3, &task.state(), &task.reference());
            let step = task.step(&task.action_of(&c.wrench));
            assert!(
                !step.terminated,
                "lost the reference at t = {}",
                task.time()
            );
            if step.truncated {
                break step.observation[..3]
                    .iter()
                    .map(|e| e * e)
                    .sum::<f64>()
                    .sqrt();
            }
        };
        assert!((task.time() - 5.0).abs() < 1e-9);
        assert!(last < 0.02, "final position error {last} m");
    }

    #[test]
    fn zero_thrust_falls_and_terminates() {
        let mut task = Tracking::new(TaskSettings::crazyflie_hover()).unwrap();
        task.reset(0, [0.0; 3]);
        let mut ended = false;
        for _ in 0..500 {
            let step = task.step(&[-1.0, 0.0, 0.0, 0.0]);
            assert!(step.reward < 0.0 || task.time() < 0.05);
            if step.terminated {
                ended = true;
                break;
            }
        }
        assert!(ended, "a free fall of 5 s passes 2 m of error");
    }

    #[test]
    fn the_same_seed_gives_the_same_noisy_episode_and_another_seed_another() {
        let mut s = TaskSettings::crazyflie_hover();
        s.sensors.position_noise = [0.01; 3];
        let mut task = Tracking::new(s).unwrap();
        let run = |task: &mut Tracking, seed| {
            let mut o = vec![task.reset(seed, [0.0; 3])];
            let a = task.action_of(&task.hover_wrench());
            for _ in 0..5 {
                o.push(task.step(&a).observation);
            }
            o
        };
        let a = run(&mut task, 3);
        assert_eq!(a, run(&mut task, 3));
        assert_ne!(a, run(&mut task, 4));
    }

    #[test]
    fn observations_stay_within_their_bounds() {
        let mut task = Tracking::new(TaskSettings::crazyflie_hover()).unwrap();
        task.reset(0, [0.0; 3]);
        let b = task.observation_bound();
        for _ in 0..500 {
            let step = task.step(&[1.0, 1.0, -1.0, 1.0]);
            assert!(step.observation.iter().zip(b).all(|(o, b)| o.abs() <= b));
            if step.terminated {
                return;
            }
        }
        panic!("full thrust and torque should end the episode");
    }

    #[test]
    fn a_bad_setting_names_its_field() {
        let mut s = TaskSettings::crazyflie_hover();
        s.period = 1.5e-3;
        assert_eq!(Tracking::new(s).unwrap_err().field, "period");
        let mut s = TaskSettings::crazyflie_hover();
        s.torque_max[1] = 0.0;
        assert_eq!(Tracking::new(s).unwrap_err().field, "torque_max");
    }

    #[test]
    fn body_rate_actions_hold_a_commanded_rate() {
        let mut s = TaskSettings::crazyflie_hover();
        s.action = ActionMode::BodyRate;
        s.period = 1e-3;
        let mut task = Tracking::new(s).unwrap();
        task.reset(0, [0.0; 3]);
        let hover = task.action_of(&task.hover_wrench())[0];
        for _ in 0..200 {
            task.step(&[hover, 0.0, 0.0, 0.05]);
        }
        let w = task.state().omega;
        assert!((w[2] - 0.5).abs() < 0.01, "yaw rate {w}");
    }
}
