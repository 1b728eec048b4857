//! State estimation on the paper's 12-state model: an extended Kalman filter,
//! the nonlinear H∞ Kalman filter of the paper's Remark 3, and the
//! derivative-free nonlinear Kalman filter on the flat outputs' canonical
//! form ([`dkf`]).
//!
//! # Model
//!
//! Process `x_{k+1} = f_d(x_k, u_k) + w_k`, `f_d` one RK4 step of size `dt`
//! of `ẋ = F(x, u)` (eq. 19, [`PaperModel::derivative`]), `w_k ~ N(0, Q dt)`
//! with `Q = diag(q²)` set per state group ([`StateGroups`]).
//! Measurement `y_k = H x_k + v_k`, `H` selecting `[ξ, η, η̇]`
//! ([`crate::sensors`]), `v_k ~ N(0, R)`, `R = diag(σ²)` from the sensor
//! settings (each σ floored at [`MIN_MEASUREMENT_STD`] so `R` is invertible).
//!
//! The model is linearised at every step around the current estimate and the
//! last input (Remark 3): `A = ∂F/∂x(x̂_k, u_k)` by the analytic Jacobians of
//! [`jacobian`], `Φ = I + A dt + (A dt)²/2`.
//!
//! # Filters
//!
//! ```text
//! predict:   x̂⁻ = f_d(x̂, u),   P⁻ = Φ P Φᵀ + Q dt                   (both)
//! EKF:       K = P⁻Hᵀ(HP⁻Hᵀ + R)⁻¹,   x̂ = x̂⁻ + K(y − Hx̂⁻),
//!            P = (I − KH)P⁻(I − KH)ᵀ + KRKᵀ                        (Joseph form)
//! H∞ KF:     P = (P⁻⁻¹ − θ I + HᵀR⁻¹H)⁻¹,   K = P HᵀR⁻¹,   x̂ = x̂⁻ + K(y − Hx̂⁻)
//! ```
//!
//! The H∞ form is D. Simon, *Optimal State Estimation* (Wiley, 2006),
//! §11.3, with the weight `S̄ = I`, split into predict and correct: it
//! bounds the ratio of estimation error energy to disturbance energy by
//! `1/θ`, and exists only while `P⁻⁻¹ − θI + HᵀR⁻¹H` is positive definite
//! (checked at every step; [`EstimateError::HInfCondition`] otherwise). At
//! `θ = 0` it is the Kalman filter in information form, so as `θ → 0` the H∞
//! KF approaches the EKF (tested). θ has the units of the inverse squared
//! state error; larger θ inflates `P` and so the gain.
//!
//! Innovations of the attitude channels are wrapped to (−π, π].
//!
//! # Disturbance states (EKF)
//!
//! With [`EstimatorSettings::disturbance`] set, the EKF carries six more
//! states, a force (inertial, N) and a torque (body, N·m) that the model
//! leaves out, as random walks or first-order Gauss–Markov processes
//! ([`disturbance`], [`DisturbanceStates::correlation_time`]): the same
//! recursion on the 18-state model with `H = [H₁₂, 0]`. [`Filter::state`] and
//! [`Filter::covariance`] stay the 12 rigid-body states (and their block);
//! [`Filter::disturbance`] gives the estimate. The H∞ KF carries them too:
//! with them its correction inflates `P ← (P⁻⁻¹ − θI)⁻¹` and then makes the
//! Kalman correction (`estimate::gaussian`), the same `P` and gain as the form
//! above, existing while `P⁻⁻¹ − θI > 0`.
//!
//! # The vehicle's sensors
//!
//! With a sensor suite ([`crate::sensors::suite`]: gyro, accelerometer,
//! position and yaw sources at their own rates) the EKF and the H∞ KF are
//! [`suite::SuiteFilter`], with 21 states (the gyro bias added; the
//! measurement functions and Jacobians are in [`measure`]), and the DKF is
//! [`dkf::suite::SuiteDkf`] (its chains with the gyro bias, and roll and
//! pitch read from the accelerometer); [`suite::SuiteEstimator`] is either.
//!
//! # Derivative-free KF
//!
//! [`EstimatorKind::Dkf`] is the standard linear Kalman recursion on six
//! decoupled chains `[output, rate, disturbance]` of the flat outputs
//! `x, y, z, φ, θ, ψ`, the nonlinear terms entering as known inputs computed
//! from the estimate and the applied command, so no Jacobian is formed
//! ([`dkf`]). With [`EstimatorSettings::disturbance`] its third states are the
//! force and (mapped to the body frame) torque disturbances, as random walks
//! or first-order Gauss–Markov processes
//! ([`DisturbanceStates::correlation_time`]); without, they are
//! held at zero. [`Filter::state`], [`Filter::covariance`] and
//! [`Filter::disturbance`] have the same meaning as for the EKF.
//!
//! # Use in a loop
//!
//! At control step k: `correct(y_k)` when a fresh measurement is there,
//! compute `u_k` from [`Filter::state`], then `predict(u_k)`.
//!
//! ```
//! use flatloops::quadrotor::paper_form::{Input, PaperModel, State};
//! use flatloops::{DragModel, Vehicle};
//! use flatloops_sim::estimate::{EstimatorSettings, Filter};
//! use flatloops_sim::sensors::{measure_exact, SensorSettings};
//!
//! let model = PaperModel::new(Vehicle::paper(), DragModel::Velocity);
//! let sensors = SensorSettings { position_noise: [0.05; 3], ..Default::default() };
//! let mut f = Filter::with_sensors(model, &EstimatorSettings::default(), &sensors, 0.01,
//!                                  State::zeros()).unwrap();
//! let truth = State::zeros();
//! for _ in 0..10 {
//!     f.correct(&measure_exact(&truth)).unwrap();
//!     f.predict(&Input::zeros()).unwrap();
//! }
//! assert!(f.state().norm() < 1e-12);
//! ```

pub mod disturbance;
pub mod dkf;
pub(crate) mod gaussian;
pub mod jacobian;
pub mod measure;
pub mod suite;

use crate::integrate::rk4_step;
use crate::sensors::{
    measurement_matrix, Measurement, MeasurementMatrix, SensorSettings, MEASUREMENT_DIM,
};
use crate::setting::SettingError;
use disturbance::{
    augmented_derivative, augmented_jacobian, rigid_part, AugmentedMatrix, AugmentedState,
    DisturbanceStates, AUGMENTED,
};
use flatloops::control::flatness::wrap_pi;
use flatloops::quadrotor::paper_form::{Input, PaperModel, Singular, State};
use gaussian::Gaussian;
use nalgebra::{SMatrix, Vector3};
use serde::{Deserialize, Serialize};

/// The 12 × 12 state covariance.
pub type Covariance = SMatrix<f64, 12, 12>;

/// The smallest measurement standard deviation the filters assume.
pub const MIN_MEASUREMENT_STD: f64 = 1e-6;

/// Which filter.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum EstimatorKind {
    /// Extended Kalman filter.
    #[default]
    Ekf,
    /// Nonlinear H∞ Kalman filter with attenuation parameter `theta`.
    Hinf,
    /// Derivative-free nonlinear Kalman filter on the flat outputs'
    /// canonical form ([`dkf`]).
    Dkf,
}

/// One value per state group, in the state's units.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StateGroups {
    /// Position ξ \[m\].
    pub position: f64,
    /// Attitude η \[rad\].
    pub attitude: f64,
    /// Velocity ξ̇ \[m/s\].
    pub velocity: f64,
    /// Euler-angle rates η̇ \[rad/s\].
    pub rates: f64,
}

impl StateGroups {
    fn diagonal(&self) -> State {
        State::from_fn(|i, _| match i / 3 {
            0 => self.position,
            1 => self.attitude,
            2 => self.velocity,
            _ => self.rates,
        })
    }

    fn validate(&self, at: &str, positive: bool) -> Result<(), EstimateError> {
        for (name, v) in [
            ("position", self.position),
            ("attitude", self.attitude),
            ("velocity", self.velocity),
            ("rates", self.rates),
        ] {
            if !(v.is_finite() && v <= 1e3) || v < 0.0 || (positive && v == 0.0) {
                return Err(bad_setting(
                    format!("{at}.{name}"),
                    v,
                    if positive {
                        "in (0, 1e3] (the group's unit)"
                    } else {
                        "in [0, 1e3] (the group's unit, per square root of a second)"
                    },
                ));
            }
        }
        Ok(())
    }
}

/// Filter settings.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct EstimatorSettings {
    /// EKF, H∞ KF or DKF.
    pub kind: EstimatorKind,
    /// H∞ attenuation parameter θ ≥ 0 (unused by the EKF).
    pub theta: f64,
    /// Process noise densities `q` per group, per √s (`Q dt = diag(q²) dt`).
    pub process_noise: StateGroups,
    /// Initial standard deviations per group (`P₀ = diag(σ²)`).
    pub initial_std: StateGroups,
    /// Force and torque disturbance states (every filter); `None` (the
    /// default) for the 12-state filter.
    pub disturbance: Option<DisturbanceStates>,
    /// The DKF on the sensor suite only: the random-walk density of the
    /// misalignment acceleration its kinematic chains carry, against which
    /// it reads roll and pitch from the accelerometer ([`dkf::suite`])
    /// \[m/s³/√Hz\].
    pub jerk_noise: f64,
}

impl Default for EstimatorSettings {
    fn default() -> Self {
        Self {
            kind: EstimatorKind::Ekf,
            theta: 0.0,
            process_noise: StateGroups {
                position: 1e-3,
                attitude: 1e-3,
                velocity: 0.1,
                rates: 0.1,
            },
            initial_std: StateGroups {
                position: 0.1,
                attitude: 0.05,
                velocity: 0.2,
                rates: 0.1,
            },
            disturbance: None,
            jerk_noise: 0.3,
        }
    }
}

impl EstimatorSettings {
    /// Checks every field.
    pub fn validate(&self) -> Result<(), EstimateError> {
        if !(self.theta.is_finite() && (0.0..=1e9).contains(&self.theta)) {
            return Err(bad_setting("theta", self.theta, "in [0, 1e9]"));
        }
        self.process_noise.validate("process_noise", false)?;
        self.initial_std.validate("initial_std", true)?;
        if !(self.jerk_noise.is_finite() && self.jerk_noise > 0.0 && self.jerk_noise <= 1e3) {
            return Err(bad_setting(
                "jerk_noise",
                self.jerk_noise,
                "in (0, 1e3] m/s³/√Hz",
            ));
        }
        if let Some(d) = &self.disturbance {
            d.validate()?;
        }
        Ok(())
    }
}

/// What can go wrong in a filter.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum EstimateError {
    /// A bad setting (part `estimator`).
    #[error(transparent)]
    Setting(SettingError),
    /// The model is singular at the estimate (cos θ = 0).
    #[error(transparent)]
    Singular(#[from] Singular),
    /// The H∞ existence condition failed: reduce θ.
    #[error("H-infinity filter condition P^-1 - theta I + H'R^-1 H > 0 fails at theta = {theta}")]
    HInfCondition {
        /// The attenuation parameter.
        theta: f64,
    },
    /// A covariance lost positive definiteness (numerical breakdown).
    #[error("filter covariance is not positive definite")]
    Covariance,
    /// The estimate is no longer finite (a reading or a command far out of
    /// range, or a diverging filter).
    #[error("filter estimate is not finite")]
    NonFinite,
}

/// The error of a bad estimator setting: `field` set to `value`, what is
/// `allowed`.
pub(crate) fn bad_setting(
    field: impl Into<String>,
    value: impl crate::setting::Shown,
    allowed: &'static str,
) -> EstimateError {
    EstimateError::Setting(SettingError::new("estimator", field, value, allowed))
}

/// `Ok` if every value of `values` is finite, else
/// [`EstimateError::NonFinite`]: what every filter checks of its estimate
/// after each update.
#[inline]
pub(crate) fn finite<'a>(values: impl IntoIterator<Item = &'a f64>) -> Result<(), EstimateError> {
    if values.into_iter().all(|v| v.is_finite()) {
        Ok(())
    } else {
        Err(EstimateError::NonFinite)
    }
}

/// An EKF or H∞ KF on the paper's model.
#[derive(Debug, Clone)]
pub struct Filter {
    model: PaperModel,
    kind: EstimatorKind,
    theta: f64,
    dt: f64,
    q_dt: Covariance,
    r: SMatrix<f64, MEASUREMENT_DIM, MEASUREMENT_DIM>,
    r_inv: SMatrix<f64, MEASUREMENT_DIM, MEASUREMENT_DIM>,
    h: MeasurementMatrix,
    x: State,
    p: Covariance,
    /// The 18-state filter when disturbance states are on.
    augmented: Option<Augmented>,
    /// The DKF, which then holds the estimate (`x`, `p` mirror it).
    dkf: Option<dkf::Dkf>,
    /// The NIS of the last correction.
    nis: f64,
}

/// State, covariance and process noise of the 18-state filter.
#[derive(Debug, Clone)]
struct Augmented {
    g: Gaussian<AUGMENTED>,
    /// The discrete process noise, per state (white).
    q_dt: AugmentedState,
    /// The transition's diagonal on the disturbance rows (1 for random walks).
    decay: AugmentedState,
}

impl Filter {
    /// A filter with step `dt` \[s\], measurement noise standard deviations
    /// `measurement_std` (measurement order) and initial estimate `x0`.
    pub fn new(
        model: PaperModel,
        settings: &EstimatorSettings,
        measurement_std: &Measurement,
        dt: f64,
        x0: State,
    ) -> Result<Self, EstimateError> {
        settings.validate()?;
        if !(dt.is_finite() && dt > 0.0) {
            return Err(bad_setting("dt", dt, "a finite step > 0 s"));
        }
        for (i, s) in measurement_std.iter().enumerate() {
            if !(s.is_finite() && *s >= 0.0) {
                return Err(bad_setting(
                    format!("measurement_std[{i}]"),
                    *s,
                    "a finite value >= 0",
                ));
            }
        }
        let r_var = measurement_std.map(|s| s.max(MIN_MEASUREMENT_STD).powi(2));
        let dkf = (settings.kind == EstimatorKind::Dkf)
            .then(|| dkf::Dkf::new(model, settings, measurement_std, dt, &x0));
        let q = settings.process_noise.diagonal();
        let p0 = settings.initial_std.diagonal();
        let augmented = settings.disturbance.filter(|_| dkf.is_none()).map(|d| {
            let (qd, pd) = (d.step_variance(dt), d.initial_variance());
            let q_aug =
                AugmentedState::from_fn(|i, _| if i < 12 { q[i] * q[i] * dt } else { qd[i - 12] });
            let p_aug =
                AugmentedState::from_fn(|i, _| if i < 12 { p0[i] * p0[i] } else { pd[i - 12] });
            let mut z = AugmentedState::zeros();
            z.fixed_rows_mut::<12>(0).copy_from(&x0);
            Augmented {
                g: Gaussian {
                    z,
                    p: AugmentedMatrix::from_diagonal(&p_aug),
                },
                q_dt: q_aug,
                decay: AugmentedState::repeat(d.decay(dt)),
            }
        });
        Ok(Self {
            model,
            kind: settings.kind,
            theta: settings.theta,
            dt,
            q_dt: Covariance::from_diagonal(&q.map(|q| q * q * dt)),
            r: SMatrix::from_diagonal(&r_var),
            r_inv: SMatrix::from_diagonal(&r_var.map(|v| 1.0 / v)),
            h: measurement_matrix(),
            x: x0,
            p: Covariance::from_diagonal(&p0.map(|s| s * s)),
            augmented,
            dkf,
            nis: 0.0,
        })
    }

    /// A filter assuming the noise of `sensors`.
    pub fn with_sensors(
        model: PaperModel,
        settings: &EstimatorSettings,
        sensors: &SensorSettings,
        dt: f64,
        x0: State,
    ) -> Result<Self, EstimateError> {
        Self::new(model, settings, &sensors.noise_std(), dt, x0)
    }

    /// The estimate.
    #[inline]
    pub fn state(&self) -> &State {
        &self.x
    }

    /// The error covariance (for the H∞ KF: its `P`, a bound rather than a
    /// covariance when θ > 0).
    #[inline]
    pub fn covariance(&self) -> &Covariance {
        &self.p
    }

    /// The estimated force (inertial, N) and torque (body, N·m)
    /// disturbances, if the filter carries them.
    #[inline]
    pub fn disturbance(&self) -> Option<(Vector3<f64>, Vector3<f64>)> {
        if let Some(d) = &self.dkf {
            return d.disturbance();
        }
        self.augmented.as_ref().map(|a| {
            (
                a.g.z.fixed_rows::<3>(12).into_owned(),
                a.g.z.fixed_rows::<3>(15).into_owned(),
            )
        })
    }

    /// Which filter this is.
    pub fn kind(&self) -> EstimatorKind {
        self.kind
    }

    /// The normalised innovation squared `νᵀS⁻¹ν` of the last correction,
    /// `S = HP⁻Hᵀ + R` (0 before the first).
    pub fn nis(&self) -> f64 {
        self.nis
    }

    /// Time update with the input `u` applied over the next step
    /// ([`EstimateError::NonFinite`] if the estimate leaves the finite
    /// numbers).
    pub fn predict(&mut self, u: &Input) -> Result<(), EstimateError> {
        self.predict_unchecked(u)?;
        self.check_finite()
    }

    /// Measurement update with a fresh measurement `y`
    /// ([`EstimateError::NonFinite`] as [`Filter::predict`]).
    pub fn correct(&mut self, y: &Measurement) -> Result<(), EstimateError> {
        self.correct_unchecked(y)?;
        self.check_finite()
    }

    /// The estimate's states finite (read as they are, no map applied).
    fn check_finite(&self) -> Result<(), EstimateError> {
        finite(self.x.iter())?;
        if let Some(a) = &self.augmented {
            finite(a.g.z.iter())?;
        }
        if let Some(d) = &self.dkf {
            finite(d.chains().iter().flat_map(|c| c.z.iter()))?;
        }
        Ok(())
    }

    fn predict_unchecked(&mut self, u: &Input) -> Result<(), EstimateError> {
        if let Some(d) = &mut self.dkf {
            d.predict(u)?;
            (self.x, self.p) = (d.state(), d.covariance());
            return Ok(());
        }
        if let Some(aug) = &mut self.augmented {
            let model = self.model;
            let j = augmented_jacobian(&model, &aug.g.z, u)?;
            let z = rk4_step(
                &mut |_, z: &AugmentedState| augmented_derivative(&model, z, u),
                0.0,
                &aug.g.z,
                self.dt,
            )?;
            aug.g.propagate::<12>(z, &j, &aug.decay, self.dt, &aug.q_dt);
            self.x = rigid_part(&aug.g.z);
            self.p = aug.g.p.fixed_view::<12, 12>(0, 0).into_owned();
            return Ok(());
        }
        let (a, _) = jacobian::jacobians(&self.model, &self.x, u)?;
        let model = self.model;
        let x = rk4_step(
            &mut |_, x: &State| model.derivative(x, u),
            0.0,
            &self.x,
            self.dt,
        )?;
        let ad = a * self.dt;
        let phi = Covariance::identity() + ad + ad * ad * 0.5;
        self.x = x;
        self.p = symmetric(&(phi * self.p * phi.transpose() + self.q_dt));
        Ok(())
    }

    fn correct_unchecked(&mut self, y: &Measurement) -> Result<(), EstimateError> {
        if let Some(d) = &mut self.dkf {
            d.correct(y)?;
            (self.x, self.p, self.nis) = (d.state(), d.covariance(), d.nis());
            return Ok(());
        }
        let mut innovation = y - self.h * self.x;
        for i in 3..6 {
            innovation[i] = wrap_pi(innovation[i]);
        }
        if let Some(aug) = &mut self.augmented {
            let mut h = SMatrix::<f64, MEASUREMENT_DIM, AUGMENTED>::zeros();
            h.fixed_view_mut::<MEASUREMENT_DIM, 12>(0, 0)
                .copy_from(&self.h);
            if self.kind == EstimatorKind::Hinf {
                aug.g.inflate(self.theta)?;
            }
            self.nis = aug.g.correct(&innovation, &h, &self.r)?;
            self.x = rigid_part(&aug.g.z);
            self.p = aug.g.p.fixed_view::<12, 12>(0, 0).into_owned();
            return Ok(());
        }
        match self.kind {
            // (the DKF returned above)
            EstimatorKind::Ekf | EstimatorKind::Dkf => {
                let ht = self.h.transpose();
                let s = self.h * self.p * ht + self.r;
                let s_chol = s.cholesky().ok_or(EstimateError::Covariance)?;
                // K = P Hᵀ S⁻¹, as Kᵀ = S⁻¹ H P.
                let k = s_chol.solve(&(self.h * self.p)).transpose();
                self.nis = innovation.dot(&s_chol.solve(&innovation));
                let ikh = Covariance::identity() - k * self.h;
                self.x += k * innovation;
                self.p = symmetric(&(ikh * self.p * ikh.transpose() + k * self.r * k.transpose()));
            }
            EstimatorKind::Hinf => {
                let s = self.h * self.p * self.h.transpose() + self.r;
                let s_chol = s.cholesky().ok_or(EstimateError::Covariance)?;
                self.nis = innovation.dot(&s_chol.solve(&innovation));
                let p_inv = self
                    .p
                    .cholesky()
                    .ok_or(EstimateError::Covariance)?
                    .inverse();
                let ht_rinv = self.h.transpose() * self.r_inv;
                let info = p_inv - Covariance::identity() * self.theta + ht_rinv * self.h;
                let chol = symmetric(&info)
                    .cholesky()
                    .ok_or(EstimateError::HInfCondition { theta: self.theta })?;
                self.p = symmetric(&chol.inverse());
                let k = self.p * ht_rinv;
                self.x += k * innovation;
            }
        }
        Ok(())
    }

    /// Normalised estimation error squared `eᵀP⁻¹e` with `e = x − x̂`
    /// (attitude errors wrapped).
    pub fn nees(&self, truth: &State) -> Result<f64, EstimateError> {
        let mut e = truth - self.x;
        for i in 3..6 {
            e[i] = wrap_pi(e[i]);
        }
        let chol = self.p.cholesky().ok_or(EstimateError::Covariance)?;
        Ok(e.dot(&chol.solve(&e)))
    }
}

#[inline]
fn symmetric(p: &Covariance) -> Covariance {
    (p + p.transpose()) * 0.5
}

#[cfg(test)]
mod tests;
