//! One cell of a comparison: a flight of one controller on one plant with
//! its disturbances, flown once, giving its table row and its time series.

use super::{
    airframe, ActuationSpec, CompareError, CompareRow, CompareSpec, DisturbanceSpec, FlightSpec,
    TILT_LIMIT, TILT_MARGIN,
};
use flatloops::control::{AnyController, ControllerSettings};
use flatloops::Vehicle;
use flatloops_sim::disturb::{fly_disturbed, DisturbSettings, Feedback};
use flatloops_sim::plant::realizable::{FlatTrajectory, Flight, RunSettings};
use flatloops_sim::plant::rigid::{Actuation, RotorTruth, TruthPlant};
use flatloops_sim::plant::PlantState;
use flatloops_sim::simulate::{ControlMode, Outcome};
use nalgebra::{UnitQuaternion, Vector3};

/// What a cell's flight keeps.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Log {
    /// A sample every control period: the table's `max_tilt` is taken over
    /// them, and the time series can be written.
    Samples,
    /// The summary only (first and final samples): `max_tilt` is the largest
    /// tilt over every integration step (the same as over the samples when
    /// the control period is one step; every other field is the same bits).
    /// For sweeps of thousands of flights.
    Summary,
}

/// One cell of a comparison: a flight of controller `controller` (built on
/// the nominal model of `spec.vehicle`) on a plant whose vehicle is `truth`
/// and whose rotors as built are `rotors` (if they differ from the preset
/// airframe), with the timing, drag model and actuation of `spec` and the
/// wind, fault, sensors, feedback and seed of `disturb`; `disturbance`
/// labels the row.
#[derive(Debug, Clone)]
pub struct Cell<'a> {
    /// The comparison it belongs to.
    pub spec: &'a CompareSpec,
    /// The flight.
    pub flight: &'a FlightSpec,
    /// The plant's vehicle.
    pub truth: Vehicle,
    /// The plant's rotors as built, if not the preset airframe.
    pub rotors: Option<RotorTruth>,
    /// The row's disturbance label.
    pub disturbance: &'a str,
    /// The controller's name in the registry.
    pub controller: &'static str,
    /// Its settings.
    pub settings: ControllerSettings,
    /// Wind, fault, sensors, feedback and seed.
    pub disturb: DisturbSettings,
}

impl<'a> Cell<'a> {
    /// The cell of [`run_compare`](super::run_compare) for flight `f`, disturbance `d`,
    /// controller `c`, feedback source `feedback` and `seed`.
    pub fn of(
        spec: &'a CompareSpec,
        nominal: &Vehicle,
        f: &'a FlightSpec,
        d: &'a DisturbanceSpec,
        c: &'static str,
        feedback: Feedback,
        seed: u64,
    ) -> Result<Self, CompareError> {
        Ok(Cell {
            spec,
            flight: f,
            truth: d.apply(nominal),
            rotors: d.rotor_truth(&airframe(spec.vehicle)),
            disturbance: &d.name,
            controller: c,
            settings: spec.controller_settings(c)?,
            disturb: spec.disturb_settings(d, feedback, seed),
        })
    }

    fn reference(&self) -> FlatTrajectory {
        FlatTrajectory {
            path: self.flight.path,
            yaw: self.flight.yaw,
        }
    }

    fn plant(&self) -> Result<TruthPlant, CompareError> {
        let spec = self.spec;
        let actuation = match spec.actuation {
            ActuationSpec::Wrench => Actuation::Wrench,
            ActuationSpec::Rotors => Actuation::Rotors {
                airframe: airframe(spec.vehicle),
                motor_lag: false,
            },
            ActuationSpec::RotorsLag => Actuation::Rotors {
                airframe: airframe(spec.vehicle),
                motor_lag: true,
            },
        };
        let mut plant = TruthPlant::new(self.truth, spec.drag_model, actuation)
            .map_err(|e| CompareError::Setup(e.to_string()))?;
        if let Some(r) = &self.rotors {
            plant = plant
                .with_rotor_truth(r)
                .map_err(|e| CompareError::Setup(e.to_string()))?;
        }
        Ok(plant)
    }

    /// The initial state: the reference's flat state at t = 0 with the
    /// flight's position, attitude and velocity offsets.
    fn initial_state(&self, plant: &TruthPlant, reference: &FlatTrajectory) -> PlantState {
        let f = self.flight;
        let mut x0 = plant.initial_state(&reference.at(0.0));
        let [roll, pitch, yaw] = f.initial_attitude;
        x0.rigid.position += Vector3::from(f.initial_offset);
        x0.rigid.velocity += Vector3::from(f.initial_velocity);
        x0.rigid.attitude *= UnitQuaternion::from_euler_angles(roll, pitch, yaw);
        x0
    }

    /// Flies the cell.
    pub fn fly(&self, log: Log) -> Result<Flight, CompareError> {
        self.fly_keeping(log).map(|(flight, _)| flight)
    }

    /// Flies the cell and returns the controller too, as the flight left it
    /// (e.g. for the NMPC's solve statistics).
    pub fn fly_keeping(&self, log: Log) -> Result<(Flight, AnyController), CompareError> {
        let spec = self.spec;
        let nominal = &spec.vehicle.vehicle();
        let plant = self.plant()?;
        let mut ctl = self
            .settings
            .build(*nominal, spec.drag_model)
            .map_err(|e| CompareError::Controller {
                controller: self.controller.to_string(),
                message: e.to_string(),
            })?;
        let reference = self.reference();
        let x0 = self.initial_state(&plant, &reference);
        let settings = RunSettings {
            duration: spec.duration,
            step: spec.step,
            control: ControlMode::Held,
            period: spec.control_period,
            // Without the log only the first and the final state are kept.
            log_every: match log {
                Log::Samples => ((spec.control_period / spec.step).round() as usize).max(1),
                Log::Summary => usize::MAX,
            },
            divergence: 1e3,
        };
        fly_disturbed(
            &plant,
            nominal,
            &mut ctl,
            &|t| reference.at(t),
            &x0,
            &settings,
            &self.disturb,
        )
        .map(|flight| (flight, ctl))
        .map_err(|e| CompareError::Setup(e.to_string()))
    }

    /// The table row of this cell's `flight`, flown with `log`.
    pub fn row(&self, flight: &Flight, log: Log) -> CompareRow {
        let s = &flight.summary;
        let max_tilt = match log {
            Log::Summary => s.max_tilt,
            Log::Samples => flight
                .samples
                .iter()
                .map(|smp| tilt(&smp.state.rigid.attitude))
                .fold(0.0, f64::max),
        };
        let completed = flight.outcome.is_completed();
        let mut row = CompareRow {
            flight: self.flight.name.clone(),
            disturbance: self.disturbance.to_string(),
            controller: self.controller.to_string(),
            position_rmse: s.position_rmse,
            position_max: s.position_max_error,
            attitude_rmse: s.attitude_rmse,
            attitude_max: s.attitude_max_error,
            peak_thrust: s.peak_thrust,
            peak_torque: s.peak_torque,
            thrust_effort: s.thrust_effort,
            torque_effort: s.torque_effort,
            saturation_time: s.any_saturation_time,
            thrust_limited_time: s.thrust_limited_time,
            tilt_limited_time: s.tilt_limited_time,
            max_tilt,
            flown: s.duration,
            completed,
            finite: s.finite,
            ok: false,
            feedback: self.disturb.feedback.name().to_string(),
            seed: self.disturb.seed,
            estimate_rmse: s.estimate_position_rmse,
            stop: None,
        };
        // A metric that is not a number is no result: the row is a stopped
        // flight, and says which metric and where the flight was.
        let bad_metrics: Vec<&str> = row
            .metrics()
            .iter()
            .filter(|(_, v)| !v.is_finite())
            .map(|(n, _)| *n)
            .collect();
        row.finite &= bad_metrics.is_empty();
        row.ok = completed && row.finite && max_tilt <= TILT_LIMIT + TILT_MARGIN;
        row.stop = match &flight.outcome {
            Outcome::Stopped(stop) => Some(stop.to_string()),
            Outcome::Completed if !bad_metrics.is_empty() => Some(format!(
                "flight ended at t = {} s with {} not finite; final state = {:?}",
                flatloops_sim::setting::number(s.duration),
                bad_metrics.join(", "),
                flight.samples.last().map(|smp| smp.state)
            )),
            Outcome::Completed => None,
        };
        row
    }

    /// Flies the cell and returns its row.
    pub fn fly_row(&self, log: Log) -> Result<CompareRow, CompareError> {
        Ok(self.row(&self.fly(log)?, log))
    }

    /// The file stem of this cell's time series: the row's index in the
    /// table, then flight, disturbance, controller (and feedback and seed
    /// with the feedback axis), with characters outside `[A-Za-z0-9._+%=-]`
    /// replaced by `_`.
    pub fn series_name(&self, index: usize) -> String {
        let mut name = format!(
            "compare_{index:04}_{}_{}_{}",
            self.flight.name, self.disturbance, self.controller
        );
        if self.spec.extended() {
            name = format!(
                "{name}_{}_{}",
                self.disturb.feedback.name(),
                self.disturb.seed
            );
        }
        name.chars()
            .map(|c| {
                if c.is_ascii_alphanumeric() || "._+%=-".contains(c) {
                    c
                } else {
                    '_'
                }
            })
            .collect()
    }

    /// The JSON summary of this cell's flight with its table row `row`:
    /// the flight, disturbance, controller, the settings it flew with
    /// (keyed by the controller's name, the form a `[controllers.<name>]`
    /// table takes), what it saw and its metrics, so the flight can be
    /// flown again.
    pub fn summary_json(&self, row: &CompareRow) -> String {
        let v = serde_json::json!({
            "flight": self.flight.name,
            "disturbance": self.disturbance,
            "controller": self.controller,
            "settings": crate::controllers::to_json(&self.settings),
            "vehicle": self.spec.vehicle.name(),
            "drag_model": self.spec.drag_model,
            "feedback": self.disturb.feedback.name(),
            "seed": self.disturb.seed,
            "row": row,
        });
        let mut s = serde_json::to_string_pretty(&v).expect("a summary serializes");
        s.push('\n');
        s
    }

    /// The time series of this cell's `flight` in the schema's four-input
    /// form (see [`crate::series::four_input_csv`]).
    pub fn series_csv(&self, flight: &Flight) -> String {
        let reference = self.reference();
        crate::series::four_input_csv(
            &flight.samples,
            &self.spec.vehicle.vehicle(),
            self.spec.drag_model,
            &|t| reference.at(t),
        )
    }
}

/// The tilt of the body z axis from vertical \[rad\].
fn tilt(q: &nalgebra::UnitQuaternion<f64>) -> f64 {
    let b3 = q.transform_vector(&nalgebra::Vector3::z());
    b3[2].clamp(-1.0, 1.0).acos()
}
