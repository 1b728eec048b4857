//! The EKF and the H∞ KF on the vehicle's sensors ([`crate::sensors::suite`]):
//! 21 states ([`super::measure`]), multi-rate corrections in the order the
//! readings were taken.
//!
//! # Why the model drives the prediction
//!
//! The prediction integrates the paper's model under the commanded input
//! (what the flight computer's mixer believes the rotors produce), and the
//! gyro and the accelerometer are measurements, rather than inputs of an
//! IMU mechanisation. The disturbance states are what this filter is for:
//! the force is the difference between the specific force the accelerometer
//! reads and the one the model predicts from the command, the torque the
//! difference between the rotation the gyro sees and the one the model
//! predicts; an IMU-driven filter would integrate the measured specific
//! force and rates directly and could not tell the disturbance from the
//! motion. The cost is that the gyro and the accelerometer are corrections
//! at 1 kHz rather than inputs.
//!
//! # The accelerometer does not correct the attitude
//!
//! Its correction is made with the attitude columns of its Jacobian set to
//! zero (the predicted reading keeps `Rᵀ`): the accelerometer corrects the
//! force, the drag and the velocity, while the attitude is left to the gyro,
//! the position source (through the thrust direction) and the yaw source.
//! The force state lumps inertial forces (wind) with errors that act along
//! the thrust (a wrong mass, a weak rotor); read through the estimated
//! attitude, a vertical force of the second kind looks like a tilt, and
//! with the full Jacobian the paper vehicle, 20 % lighter than its model,
//! lost its attitude within 2 s on this filter's estimate (every controller
//! of `scenarios/compare_rejection.toml`). A multirotor's accelerometer
//! carries little tilt information anyway: in the body frame it reads the
//! thrust and the drag. [`SuiteFilter::with_accelerometer_attitude`] turns
//! the full Jacobian on (the consistency tests check both); the price of
//! leaving it off, where the truth follows the model, is a slightly
//! optimistic covariance (NEES 21.5 instead of 21).
//!
//! # Recursion
//!
//! Per control step: [`SuiteFilter::correct_all`] with the step's readings
//! (the H∞ KF first inflates `P ← (P⁻¹ − θI)⁻¹` once, see
//! `estimate::gaussian`), then the controller, then
//! [`SuiteFilter::predict`] with the thrust and body torque applied over
//! the next step (the model of [`super::measure`]). The
//! process noise is the rigid-body groups and the disturbance densities of
//! [`EstimatorSettings`] and the gyro's bias walk; `R` is the sensors'
//! (each σ floored at [`super::MIN_MEASUREMENT_STD`]).
//!
//! ```
//! use flatloops::control::Wrench;
//! use flatloops::quadrotor::paper_form::{PaperModel, State};
//! use flatloops::{DragModel, Vehicle};
//! use flatloops_sim::estimate::disturbance::DisturbanceStates;
//! use flatloops_sim::estimate::suite::{SuiteFilter, SuiteSetup};
//! use flatloops_sim::estimate::EstimatorSettings;
//! use flatloops_sim::sensors::suite::{Reading, SuitePreset};
//! use nalgebra::Vector3;
//!
//! let model = PaperModel::new(Vehicle::paper(), DragModel::Velocity);
//! let settings = EstimatorSettings {
//!     disturbance: Some(DisturbanceStates::default()),
//!     ..Default::default()
//! };
//! let sensors = SuitePreset::Paper.sensors();
//! let setup = SuiteSetup::new(model, &settings, &sensors, 0.001, State::zeros()).unwrap();
//! let mut f = SuiteFilter::new(&setup).unwrap();
//! // Hovering, level, at the origin: the gyro reads only its bias, the
//! // accelerometer g, the position source the origin.
//! let hover = Wrench { thrust: 400.0, torque: Vector3::zeros() };
//! for k in 0..3000 {
//!     if k % 100 == 0 {
//!         f.correct(&Reading::Position { value: Vector3::zeros(), latency: 0.0 }).unwrap();
//!     }
//!     f.correct(&Reading::Gyro(Vector3::new(0.01, 0.0, 0.0))).unwrap();
//!     f.correct(&Reading::Accelerometer(Vector3::new(0.0, 0.0, 10.0))).unwrap();
//!     f.predict(&hover).unwrap();
//! }
//! // The gyro's reading is its bias, not a rotation.
//! assert!((f.gyro_bias()[0] - 0.01).abs() < 2e-3, "{}", f.gyro_bias());
//! assert!(f.state().amax() < 0.05);
//! ```

use super::disturbance::DisturbanceStates;
use super::dkf::suite::SuiteDkf;
use super::gaussian::Gaussian;
use super::measure::{self, rigid, SuiteMatrix, SuiteState, BIAS, FORCE, SUITE, TORQUE};
use super::{
    bad_setting, finite, EstimateError, EstimatorKind, EstimatorSettings, MIN_MEASUREMENT_STD,
};
use crate::integrate::rk4_step;
use crate::sensors::suite::{Reading, Readings, Resolved};
use flatloops::control::flatness::wrap_pi;
use flatloops::control::Wrench;
use flatloops::quadrotor::paper_form::{PaperModel, State};
use flatloops::DragModel;
use nalgebra::{Matrix3, SMatrix, SVector, Vector3};

/// An EKF or H∞ KF on the sensor suite.
#[derive(Debug, Clone)]
pub struct SuiteFilter {
    model: PaperModel,
    kind: EstimatorKind,
    theta: f64,
    dt: f64,
    /// The discrete process noise, per state (white).
    q_dt: SuiteState,
    /// The transition's diagonal on the disturbance and bias rows.
    decay: SuiteState,
    g: Gaussian<SUITE>,
    r_gyro: Matrix3<f64>,
    r_accel: Matrix3<f64>,
    r_position: Matrix3<f64>,
    r_yaw: SMatrix<f64, 1, 1>,
    /// The accelerometer Jacobian's non-zero columns as flown: the drag
    /// (position or velocity) and the force.
    accel_cols: [usize; 6],
    /// The thrust over the step just ended (for the accelerometer) \[N\].
    thrust: f64,
    x: State,
    accelerometer_attitude: bool,
}

/// A measurement variance from its standard deviation, floored at
/// [`MIN_MEASUREMENT_STD`].
pub(super) fn floor_var(s: f64) -> f64 {
    s.max(MIN_MEASUREMENT_STD).powi(2)
}

/// The gyro Jacobian's non-zero columns: φ, θ (W depends on no ψ), the
/// Euler rates and the bias.
pub const GYRO_COLUMNS: [usize; 8] = [3, 4, 9, 10, 11, BIAS, BIAS + 1, BIAS + 2];
/// The position Jacobian's: position and velocity.
pub const POSITION_COLUMNS: [usize; 6] = [0, 1, 2, 6, 7, 8];
/// The yaw Jacobian's: ψ and ψ̇.
pub const YAW_COLUMNS: [usize; 2] = [5, 11];

/// The accelerometer Jacobian's non-zero columns but the attitude's: the
/// drag's (position or velocity, by the model) and the force's.
fn accelerometer_columns(model: &PaperModel) -> [usize; 6] {
    let d = match model.drag {
        DragModel::Position => 0,
        DragModel::Velocity => 6,
    };
    [d, d + 1, d + 2, FORCE, FORCE + 1, FORCE + 2]
}

/// The columns `cols` of a Jacobian.
#[inline]
fn columns<const M: usize, const C: usize>(
    jac: &SMatrix<f64, M, SUITE>,
    cols: &[usize; C],
) -> SMatrix<f64, M, C> {
    SMatrix::from_fn(|i, k| jac[(i, cols[k])])
}

/// What a filter on the sensor suite is built from, checked: the model,
/// the settings (valid, the disturbance states set), the sensors, the step
/// `dt` \[s\] (finite, > 0) and the rigid-body start `x0` (the
/// disturbances and the bias start at zero). [`SuiteFilter::new`],
/// [`SuiteDkf::new`] and [`SuiteEstimator::new`] take it.
///
/// ```
/// use flatloops::quadrotor::paper_form::{PaperModel, State};
/// use flatloops::{DragModel, Vehicle};
/// use flatloops_sim::estimate::suite::SuiteSetup;
/// use flatloops_sim::estimate::{EstimateError, EstimatorSettings};
/// use flatloops_sim::sensors::suite::SuitePreset;
///
/// let model = PaperModel::new(Vehicle::paper(), DragModel::Velocity);
/// let sensors = SuitePreset::Paper.sensors();
/// // The default settings carry no disturbance states.
/// let e = SuiteSetup::new(model, &EstimatorSettings::default(), &sensors, 0.001, State::zeros());
/// assert!(matches!(e, Err(EstimateError::Setting(s)) if s.field == "disturbance"));
/// ```
#[derive(Debug, Clone, Copy)]
pub struct SuiteSetup {
    pub(crate) model: PaperModel,
    pub(crate) settings: EstimatorSettings,
    pub(crate) sensors: Resolved,
    pub(crate) dt: f64,
    pub(crate) x0: State,
    /// `settings.disturbance`, set.
    pub(crate) disturbance: DisturbanceStates,
}

impl SuiteSetup {
    /// The setup, or the first setting that is off ([`EstimateError::Setting`]
    /// naming it).
    pub fn new(
        model: PaperModel,
        settings: &EstimatorSettings,
        sensors: &Resolved,
        dt: f64,
        x0: State,
    ) -> Result<Self, EstimateError> {
        settings.validate()?;
        let disturbance = settings.disturbance.ok_or_else(|| {
            bad_setting(
                "disturbance",
                "none",
                "set: the filter on the sensor suite carries the force and torque states",
            )
        })?;
        if !(dt.is_finite() && dt > 0.0) {
            return Err(bad_setting("dt", dt, "a finite step > 0 s"));
        }
        Ok(Self {
            model,
            settings: *settings,
            sensors: *sensors,
            dt,
            x0,
            disturbance,
        })
    }
}

impl SuiteFilter {
    /// The EKF or the H∞ KF (by `settings.kind`; the DKF on the vehicle's
    /// sensors is [`SuiteDkf`]).
    pub fn new(setup: &SuiteSetup) -> Result<Self, EstimateError> {
        let (model, dt, x0, d) = (setup.model, setup.dt, setup.x0, setup.disturbance);
        let (settings, sensors) = (&setup.settings, &setup.sensors);
        if settings.kind == EstimatorKind::Dkf {
            return Err(bad_setting(
                "kind",
                "dkf",
                "ekf or hinf (the DKF on the vehicle's sensors is SuiteDkf)",
            ));
        }
        let q = settings.process_noise.diagonal();
        let p0 = settings.initial_std.diagonal();
        let (qd, pd) = (d.step_variance(dt), d.initial_variance());
        let gy = &sensors.gyro;
        let q_var = SuiteState::from_fn(|i, _| match i {
            0..FORCE => q[i] * q[i] * dt,
            FORCE..BIAS => qd[i - FORCE],
            _ => gy.bias_walk.powi(2) * dt,
        });
        let p_var = SuiteState::from_fn(|i, _| match i {
            0..FORCE => p0[i] * p0[i],
            FORCE..BIAS => pd[i - FORCE],
            _ => floor_var(gy.bias_std),
        });
        let mut z = SuiteState::zeros();
        z.fixed_rows_mut::<12>(0).copy_from(&x0);
        let (gyro_std, accel_std) = sensors.imu_std();
        let pn = sensors.position.noise;
        Ok(Self {
            model,
            kind: settings.kind,
            theta: settings.theta,
            dt,
            q_dt: q_var,
            decay: SuiteState::from_fn(|i, _| match i {
                FORCE..BIAS => d.decay(dt),
                _ => 1.0,
            }),
            g: Gaussian {
                z,
                p: SuiteMatrix::from_diagonal(&p_var),
            },
            r_gyro: Matrix3::identity() * floor_var(gyro_std),
            r_accel: Matrix3::identity() * floor_var(accel_std),
            r_position: Matrix3::from_diagonal(&Vector3::from(pn.map(floor_var))),
            r_yaw: SMatrix::<f64, 1, 1>::new(floor_var(sensors.yaw.map_or(1.0, |y| y.noise))),
            accel_cols: accelerometer_columns(&model),
            thrust: model.vehicle.mass * model.vehicle.gravity,
            x: x0,
            accelerometer_attitude: false,
        })
    }

    /// The same filter with the accelerometer's full Jacobian, attitude
    /// columns included (`true`), or without them (`false`, the default;
    /// module documentation).
    pub fn with_accelerometer_attitude(mut self, on: bool) -> Self {
        self.accelerometer_attitude = on;
        self
    }

    /// The rigid-body estimate `[ξ, η, ξ̇, η̇]`.
    #[inline]
    pub fn state(&self) -> &State {
        &self.x
    }

    /// The whole 21-state estimate.
    #[inline]
    pub fn estimate(&self) -> &SuiteState {
        &self.g.z
    }

    /// Its covariance (for the H∞ KF the bound `P`).
    #[inline]
    pub fn covariance(&self) -> &SuiteMatrix {
        &self.g.p
    }

    /// The force (inertial, N) and torque (body, N·m) disturbance estimates.
    #[inline]
    pub fn disturbance(&self) -> (Vector3<f64>, Vector3<f64>) {
        (
            self.g.z.fixed_rows::<3>(FORCE).into_owned(),
            self.g.z.fixed_rows::<3>(TORQUE).into_owned(),
        )
    }

    /// The gyro-bias estimate \[rad/s\].
    #[inline]
    pub fn gyro_bias(&self) -> Vector3<f64> {
        self.g.z.fixed_rows::<3>(BIAS).into_owned()
    }

    /// Which filter this is.
    pub fn kind(&self) -> EstimatorKind {
        self.kind
    }

    /// Time update with the thrust and body torque `w` applied over the
    /// next step.
    pub fn predict(&mut self, w: &Wrench) -> Result<(), EstimateError> {
        let model = self.model;
        let j = measure::jacobian(&model, &self.g.z, w)?;
        let z = rk4_step(
            &mut |_, z: &SuiteState| measure::derivative(&model, z, w),
            0.0,
            &self.g.z,
            self.dt,
        )?;
        self.g
            .propagate::<12>(z, &j, &self.decay, self.dt, &self.q_dt);
        self.thrust = w.thrust;
        self.x = rigid(&self.g.z);
        finite(self.g.z.iter())
    }

    /// One reading's correction; returns its NIS. (The H∞ KF's inflation is
    /// in [`SuiteFilter::correct_all`].) Each is made on the Jacobian's
    /// non-zero columns only ([`GYRO_COLUMNS`], …; the same correction as on
    /// the whole Jacobian, tested).
    pub fn correct(&mut self, reading: &Reading) -> Result<f64, EstimateError> {
        let z = &self.g.z;
        let nis = match *reading {
            Reading::Gyro(y) => {
                let (h, jac) = measure::gyro(z);
                let hc = columns(&jac, &GYRO_COLUMNS);
                self.g
                    .correct_sparse(&(y - h), &hc, &GYRO_COLUMNS, &self.r_gyro)?
            }
            Reading::Accelerometer(y) => {
                let (h, jac) = measure::accelerometer(&self.model, z, self.thrust);
                let nu = y - h;
                // By default the accelerometer does not correct the
                // attitude (module documentation).
                if self.accelerometer_attitude {
                    let mut cols = [0; 9];
                    cols[..3].copy_from_slice(&[3, 4, 5]);
                    cols[3..].copy_from_slice(&self.accel_cols);
                    let hc = columns(&jac, &cols);
                    self.g.correct_sparse(&nu, &hc, &cols, &self.r_accel)?
                } else {
                    let hc = columns(&jac, &self.accel_cols);
                    self.g
                        .correct_sparse(&nu, &hc, &self.accel_cols, &self.r_accel)?
                }
            }
            Reading::Position { value, latency } => {
                let (h, jac) = measure::position(z, latency);
                let hc = columns(&jac, &POSITION_COLUMNS);
                self.g
                    .correct_sparse(&(value - h), &hc, &POSITION_COLUMNS, &self.r_position)?
            }
            Reading::Yaw { value, latency } => {
                let (h, jac) = measure::yaw(z, latency);
                let nu = SVector::<f64, 1>::new(wrap_pi(value - h));
                let hc = columns(&jac, &YAW_COLUMNS);
                self.g.correct_sparse(&nu, &hc, &YAW_COLUMNS, &self.r_yaw)?
            }
        };
        self.x = rigid(&self.g.z);
        finite(self.g.z.iter())?;
        Ok(nis)
    }

    /// The corrections of one control step, in order (after the H∞ KF's
    /// inflation, if any reading came).
    pub fn correct_all(&mut self, readings: &Readings) -> Result<(), EstimateError> {
        if readings.is_empty() {
            return Ok(());
        }
        if self.kind == EstimatorKind::Hinf {
            self.g.inflate(self.theta)?;
        }
        for r in readings.iter() {
            self.correct(r)?;
        }
        Ok(())
    }

    /// `eᵀP⁻¹e` with `e = z − ẑ` (attitude wrapped).
    pub fn nees(&self, truth: &SuiteState) -> Result<f64, EstimateError> {
        let mut e = truth - self.g.z;
        for i in 3..6 {
            e[i] = wrap_pi(e[i]);
        }
        let chol = self.g.p.cholesky().ok_or(EstimateError::Covariance)?;
        Ok(e.dot(&chol.solve(&e)))
    }
}

/// A filter on the sensor suite: the EKF or H∞ KF ([`SuiteFilter`]) or the
/// DKF ([`SuiteDkf`]), by [`EstimatorSettings::kind`].
// Not boxed: a flight builds one and allocates nothing.
#[allow(clippy::large_enum_variant)]
#[derive(Debug, Clone)]
pub enum SuiteEstimator {
    /// The 21-state EKF or H∞ KF.
    Kalman(SuiteFilter),
    /// The DKF's chains.
    Dkf(SuiteDkf),
}

impl SuiteEstimator {
    /// The filter `settings.kind` names.
    pub fn new(setup: &SuiteSetup) -> Result<Self, EstimateError> {
        Ok(match setup.settings.kind {
            EstimatorKind::Dkf => Self::Dkf(SuiteDkf::new(setup)),
            _ => Self::Kalman(SuiteFilter::new(setup)?),
        })
    }

    /// The rigid-body estimate `[ξ, η, ξ̇, η̇]`.
    #[inline]
    pub fn state(&self) -> &State {
        match self {
            Self::Kalman(f) => f.state(),
            Self::Dkf(f) => f.state(),
        }
    }

    /// The force (inertial, N) and torque (body, N·m) estimates.
    #[inline]
    pub fn disturbance(&self) -> (Vector3<f64>, Vector3<f64>) {
        match self {
            Self::Kalman(f) => f.disturbance(),
            Self::Dkf(f) => f.disturbance(),
        }
    }

    /// The gyro-bias estimate \[rad/s\].
    #[inline]
    pub fn gyro_bias(&self) -> Vector3<f64> {
        match self {
            Self::Kalman(f) => f.gyro_bias(),
            Self::Dkf(f) => f.gyro_bias(),
        }
    }

    /// One reading's correction (the H∞ KF's inflation is in
    /// [`SuiteEstimator::correct_all`]).
    #[inline]
    pub fn correct(&mut self, reading: &Reading) -> Result<(), EstimateError> {
        match self {
            Self::Kalman(f) => f.correct(reading).map(|_| ()),
            Self::Dkf(f) => f.correct(reading),
        }
    }

    /// The corrections of one control step, in order.
    #[inline]
    pub fn correct_all(&mut self, readings: &Readings) -> Result<(), EstimateError> {
        match self {
            Self::Kalman(f) => f.correct_all(readings),
            Self::Dkf(f) => f.correct_all(readings),
        }
    }

    /// Time update with the wrench applied over the next step.
    #[inline]
    pub fn predict(&mut self, w: &Wrench) -> Result<(), EstimateError> {
        match self {
            Self::Kalman(f) => f.predict(w),
            Self::Dkf(f) => f.predict(w),
        }
    }
}

#[cfg(test)]
#[path = "suite_tests.rs"]
mod tests;
