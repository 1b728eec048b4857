//! The DKF on the vehicle's own sensors ([`crate::sensors::suite`]): the
//! same linear chains as [`super::Dkf`], with the gyro bias as a state and
//! the roll and pitch read from the accelerometer against an acceleration
//! the position source alone gives.
//!
//! # Why a tilt pseudo-measurement
//!
//! The suite has no roll or pitch source. The EKF sees a tilt error through
//! the thrust direction in its Jacobian; the DKF's chains take `R(η̂)e₃` as a
//! known input and cannot. Left alone, the gyro bias on φ and θ is then
//! unobservable and η̂ drifts with it (docs/disturbances.md). The
//! accelerometer measures every force but gravity, `R(η) f_B = ξ̈ + g e₃`
//! exactly, whatever the mass, the drag or the wind; so an acceleration
//! that the position source, not η̂, vouches for fixes the body's tilt.
//! That is a *kinematic* chain per axis, as in a loosely coupled GNSS/INS:
//! driven by the accelerometer's inertial acceleration `R(η̂) f_B − g e₃`,
//! its third state the misalignment `r = (R(η) − R(η̂)) f_B` that the
//! input misses, a random walk of density
//! [`EstimatorSettings::jerk_noise`](crate::estimate::EstimatorSettings::jerk_noise),
//! corrected by the position source only. (The motion chains' own
//! acceleration `v(η̂) + F̂/m` cannot serve: it is built from η̂, and with
//! the accelerometer correcting F̂ it says back what η̂ says.) When a
//! correction moves η̂, `r̂` takes the change of `R(η̂) f_B`, so that the
//! chains' acceleration is what it was (the reset of an error-state
//! filter).
//!
//! # Chains
//!
//! ```text
//! motion    i ∈ {x,y,z}: [ξᵢ, ξ̇ᵢ, Fᵢ]      input vᵢ + r̂ᵢ, v = (U1/m)R(η̂)e₃ − g e₃ (the DKF's, and the misalignment)
//! kinematic i ∈ {x,y,z}: [ξᵢ, ξ̇ᵢ, rᵢ]      input [R(η̂) f_B − g e₃]ᵢ (the last reading held)
//! angle     j ∈ {φ,θ,ψ}: [ηⱼ, η̇ⱼ, δⱼ, βⱼ]  input [M⁻¹(τ_η − Cη̇)]ⱼ at the estimate (as the DKF),
//!                                          β = W⁻¹(η)b the gyro bias in Euler-rate form, a random walk
//! ```
//!
//! # Readings (each a linear function of one chain)
//!
//! ```text
//! gyro           W⁻¹(η̂) y_g = η̇ + β                     angle chains, H = [0 1 0 1]
//! accelerometer  R(η̂)(y_a − (U1/m)e₃) = (F − K s)/m      motion chains (the thrust cancels:
//!                                                          a tilt error enters at second order)
//!                φ_m, θ_m from R(φ, θ, ψ̂) y_a ∥ R(η̂) y_a + r̂   φ and θ chains, H = [1 0 0 0],
//!                                                          at the first accelerometer reading
//!                                                          after each position fix
//! position       ξ − L ξ̇ (motion and kinematic chains)
//! yaw            ψ − L ψ̇
//! ```
//!
//! The tilt reading's variance is `P_r/|y_a|²`, `P_r` the larger horizontal
//! misalignment variance of the kinematic chains (the accelerometer's own
//! noise is on both sides and cancels to first order). It is made once per
//! position fix because `r̂`'s error changes only then; made at the
//! accelerometer's rate, one error would count as a thousand independent
//! ones.
//!
//! # Disturbance out
//!
//! The force handed to a controller is `F̂ + m r̂`: a controller that holds η̂
//! at its target holds the true attitude off it by the estimate's error,
//! and `m r̂` is the thrust that misdirects (the EKF's force state takes the
//! same share, through its joint covariance). [`SuiteDkf::force`] is the
//! force state alone. The torque is `J W(η̂) δ̂`, as the DKF's.
//!
//! What the chains leave out, as in the DKF: the correlations between
//! chains (a tilt error's effect on the thrust direction, the map `W⁻¹`
//! between the body bias and β, taken at the estimate).
//!
//! ```
//! use flatloops::control::Wrench;
//! use flatloops::quadrotor::paper_form::{PaperModel, State};
//! use flatloops::{DragModel, Vehicle};
//! use flatloops_sim::estimate::disturbance::DisturbanceStates;
//! use flatloops_sim::estimate::dkf::suite::SuiteDkf;
//! use flatloops_sim::estimate::suite::SuiteSetup;
//! use flatloops_sim::estimate::{EstimatorKind, EstimatorSettings};
//! use flatloops_sim::sensors::suite::{Reading, SuitePreset};
//! use nalgebra::Vector3;
//!
//! let model = PaperModel::new(Vehicle::paper(), DragModel::Velocity);
//! let settings = EstimatorSettings {
//!     kind: EstimatorKind::Dkf,
//!     disturbance: Some(DisturbanceStates::default()),
//!     ..Default::default()
//! };
//! let sensors = SuitePreset::Paper.sensors();
//! let setup = SuiteSetup::new(model, &settings, &sensors, 0.001, State::zeros()).unwrap();
//! let mut f = SuiteDkf::new(&setup);
//! // Hovering, level, at the origin: the gyro reads only its bias, the
//! // accelerometer g, the position source the origin.
//! let hover = Wrench { thrust: 400.0, torque: Vector3::zeros() };
//! for k in 0..3000 {
//!     if k % 100 == 0 {
//!         f.correct(&Reading::Position { value: Vector3::zeros(), latency: 0.0 }).unwrap();
//!     }
//!     f.correct(&Reading::Accelerometer(Vector3::new(0.0, 0.0, 10.0))).unwrap();
//!     f.correct(&Reading::Gyro(Vector3::new(0.01, 0.0, 0.0))).unwrap();
//!     f.predict(&hover).unwrap();
//! }
//! // The gyro's reading is its bias, not a rotation.
//! assert!((f.gyro_bias()[0] - 0.01).abs() < 2e-3, "{}", f.gyro_bias());
//! assert!(f.state().amax() < 0.05);
//! ```

use super::{chain, motion_matrix, Chain, ChainMatrix, ChainState};
use crate::disturb::paper_input;
use crate::estimate::suite::{floor_var, SuiteSetup};
use crate::estimate::{finite, EstimateError, MIN_MEASUREMENT_STD};
use crate::sensors::suite::{Reading, Readings};
use flatloops::control::flatness::wrap_pi;
use flatloops::control::Wrench;
use flatloops::quadrotor::attitude::{rotation_trig, w_inv_trig, w_trig, EulerTrig};
use flatloops::quadrotor::paper_form::{PaperModel, Singular, State};
use nalgebra::{Matrix3, Matrix4, SMatrix, SVector, Vector3, Vector4};

/// The DKF on the sensor suite (module documentation).
#[derive(Debug, Clone)]
pub struct SuiteDkf {
    model: PaperModel,
    /// `x, y, z`: `[ξ, ξ̇, F]`.
    motion: [Chain<3>; 3],
    /// `x, y, z`: `[ξ, ξ̇, r]`, position source only.
    kinematic: [Chain<3>; 3],
    /// `φ, θ, ψ`: `[η, η̇, δ, β]`.
    angles: [Chain<4>; 3],
    r_gyro: f64,
    r_accel: f64,
    r_position: [f64; 3],
    r_yaw: f64,
    /// The thrust over the step just ended \[N\].
    thrust: f64,
    /// The last accelerometer reading (body, m/s²).
    specific_force: Vector3<f64>,
    /// A position fix has come since the last tilt reading.
    fix: bool,
    /// The motion chains' NIS of the last position fix.
    nis_position: f64,
    x: State,
}

/// Roll and pitch `(φ, θ)` such that `R(φ, θ, ψ) f ∥ u` (`R = Rz Ry Rx`),
/// the pitch of the two solutions the one nearer `theta_near`; `None` where
/// the two directions fix no pitch (`u` along the body y axis after the
/// yaw, or a zero vector).
///
/// With `û = Rz(ψ)ᵀu/|u|` and `f̂ = f/|f|`, `Rx(φ) f̂ = Ry(θ)ᵀ û`: the first
/// component gives `f̂ₓ = ρ cos(θ + α)` (`ρ = |(ûₓ, û_z)|`, `α =
/// atan2(û_z, ûₓ)`), the other two the roll that turns `(f̂_y, f̂_z)` onto
/// them.
///
/// ```
/// use flatloops_sim::estimate::dkf::suite::tilt_of;
/// use flatloops::quadrotor::attitude::rotation;
/// use nalgebra::Vector3;
///
/// let eta = Vector3::new(0.2, -0.3, 1.0);
/// let f = Vector3::new(0.1, -0.2, 9.5);
/// let (phi, theta) = tilt_of(&f, &(rotation(&eta) * f * 2.0), eta[2], 0.0).unwrap();
/// assert!((phi - 0.2).abs() < 1e-12 && (theta + 0.3).abs() < 1e-12);
/// ```
pub fn tilt_of(
    f: &Vector3<f64>,
    u: &Vector3<f64>,
    psi: f64,
    theta_near: f64,
) -> Option<(f64, f64)> {
    let (sp, cp) = psi.sin_cos();
    let u = Vector3::new(cp * u[0] + sp * u[1], -sp * u[0] + cp * u[1], u[2]);
    let (nf, nu) = (f.norm(), u.norm());
    if !(nf > 0.0 && nu > 0.0 && nf.is_finite() && nu.is_finite()) {
        return None;
    }
    let (f, u) = (f / nf, u / nu);
    let rho = u[0].hypot(u[2]);
    if rho < 1e-9 {
        return None;
    }
    let alpha = u[2].atan2(u[0]);
    let c = (f[0] / rho).clamp(-1.0, 1.0).acos();
    let (a, b) = (wrap_pi(c - alpha), wrap_pi(-c - alpha));
    let theta = if wrap_pi(a - theta_near).abs() <= wrap_pi(b - theta_near).abs() {
        a
    } else {
        b
    };
    let (st, ct) = theta.sin_cos();
    let (wy, wz) = (u[1], st * u[0] + ct * u[2]);
    let phi = (f[1] * wz - f[2] * wy).atan2(f[1] * wy + f[2] * wz);
    Some((phi, theta))
}

impl SuiteDkf {
    /// The filter (the disturbances, the bias and the acceleration start
    /// at zero).
    pub fn new(setup: &SuiteSetup) -> Self {
        let (model, dt, x0, d) = (setup.model, setup.dt, setup.x0, setup.disturbance);
        let (settings, sensors) = (&setup.settings, &setup.sensors);
        let v = &model.vehicle;
        let beta = d.correlation_time.map_or(0.0, |t| 1.0 / t);
        let (q, p0) = (&settings.process_noise, &settings.initial_std);
        let inertia = [v.ixx, v.iyy, v.izz];
        let motion = core::array::from_fn(|i| {
            chain::<3, 4, 6>(
                motion_matrix(&model, i, beta),
                ChainState::new(q.position, q.velocity, d.force_noise),
                ChainState::new(p0.position, p0.velocity, d.force_initial_std),
                ChainState::new(x0[i], x0[6 + i], 0.0),
                dt,
            )
        });
        let accel_density = sensors.accelerometer.noise_density;
        let kinematic = core::array::from_fn(|i| {
            let a = ChainMatrix::new(0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0);
            chain::<3, 4, 6>(
                a,
                ChainState::new(
                    q.position,
                    q.velocity.hypot(accel_density),
                    settings.jerk_noise,
                ),
                ChainState::new(p0.position, p0.velocity, p0.attitude * v.gravity),
                ChainState::new(x0[i], x0[6 + i], 0.0),
                dt,
            )
        });
        let gy = &sensors.gyro;
        let angles = core::array::from_fn(|j| {
            let mut a = Matrix4::zeros();
            a[(0, 1)] = 1.0;
            a[(1, 2)] = 1.0;
            a[(2, 2)] = -beta;
            chain::<4, 5, 8>(
                a,
                Vector4::new(
                    q.attitude,
                    q.rates,
                    d.torque_noise / inertia[j],
                    gy.bias_walk,
                ),
                Vector4::new(
                    p0.attitude,
                    p0.rates,
                    d.torque_initial_std / inertia[j],
                    gy.bias_std.max(MIN_MEASUREMENT_STD),
                ),
                Vector4::new(x0[3 + j], x0[9 + j], 0.0, 0.0),
                dt,
            )
        });
        let (gyro_std, accel_std) = sensors.imu_std();
        Self {
            model,
            motion,
            kinematic,
            angles,
            r_gyro: floor_var(gyro_std),
            r_accel: floor_var(accel_std),
            r_position: sensors.position.noise.map(floor_var),
            r_yaw: floor_var(sensors.yaw.map_or(1.0, |y| y.noise)),
            thrust: v.mass * v.gravity,
            specific_force: Vector3::new(0.0, 0.0, v.gravity),
            fix: false,
            nis_position: 0.0,
            x: x0,
        }
    }

    /// The rigid-body estimate `[ξ, η, ξ̇, η̇]`.
    #[inline]
    pub fn state(&self) -> &State {
        &self.x
    }

    /// The motion chains `x, y, z` (`[ξ, ξ̇, F]`).
    pub fn motion(&self) -> &[Chain<3>; 3] {
        &self.motion
    }

    /// The kinematic chains `x, y, z` (`[ξ, ξ̇, r]`).
    pub fn kinematic(&self) -> &[Chain<3>; 3] {
        &self.kinematic
    }

    /// The angle chains `φ, θ, ψ` (`[η, η̇, δ, β]`).
    pub fn angles(&self) -> &[Chain<4>; 3] {
        &self.angles
    }

    fn eta(&self) -> Vector3<f64> {
        Vector3::new(
            self.angles[0].z[0],
            self.angles[1].z[0],
            self.angles[2].z[0],
        )
    }

    /// The rigid-body estimate from the chains, after each update; every
    /// chain's estimate finite ([`EstimateError::NonFinite`] if not).
    fn refresh(&mut self) -> Result<(), EstimateError> {
        for i in 0..3 {
            self.x[i] = self.motion[i].z[0];
            self.x[6 + i] = self.motion[i].z[1];
            self.x[3 + i] = self.angles[i].z[0];
            self.x[9 + i] = self.angles[i].z[1];
        }
        let chains3 = self.motion.iter().chain(&self.kinematic);
        finite(chains3.flat_map(|c| c.z.iter()))?;
        finite(self.angles.iter().flat_map(|c| c.z.iter()))
    }

    /// The kinematic chains' misalignment `r̂ = (R(η) − R(η̂)) f` \[m/s²\].
    #[inline]
    pub fn misalignment(&self) -> Vector3<f64> {
        let k = &self.kinematic;
        Vector3::new(k[0].z[2], k[1].z[2], k[2].z[2])
    }

    /// The force state: the estimated disturbance force (inertial, N).
    #[inline]
    pub fn force(&self) -> Vector3<f64> {
        let m = &self.motion;
        Vector3::new(m[0].z[2], m[1].z[2], m[2].z[2])
    }

    /// The force (inertial, N) a controller must cancel: the force state
    /// plus `m r̂`, the thrust the attitude estimate's error misdirects (a
    /// controller that holds η̂ at its target holds the true attitude off
    /// it by that error); and the torque (body, N·m, `τ̂ = J W(η̂) δ̂`).
    #[inline]
    pub fn disturbance(&self) -> (Vector3<f64>, Vector3<f64>) {
        let force = self.force() + self.misalignment() * self.model.vehicle.mass;
        let a = &self.angles;
        let delta = Vector3::new(a[0].z[2], a[1].z[2], a[2].z[2]);
        let v = &self.model.vehicle;
        let j = Matrix3::from_diagonal(&Vector3::new(v.ixx, v.iyy, v.izz));
        (force, j * w_trig(&EulerTrig::new(&self.eta())) * delta)
    }

    /// The gyro-bias estimate `b̂ = W(η̂) β̂` \[rad/s\].
    #[inline]
    pub fn gyro_bias(&self) -> Vector3<f64> {
        let a = &self.angles;
        w_trig(&EulerTrig::new(&self.eta())) * Vector3::new(a[0].z[3], a[1].z[3], a[2].z[3])
    }

    /// Time update with the thrust and body torque `w` applied over the
    /// next step.
    pub fn predict(&mut self, w: &Wrench) -> Result<(), EstimateError> {
        let eta = self.eta();
        let u = paper_input(w, &eta, &self.model.vehicle);
        let dx = self.model.derivative(&self.x, &u)?;
        let measured = rotation_trig(&EulerTrig::new(&eta)) * self.specific_force
            - Vector3::new(0.0, 0.0, self.model.vehicle.gravity);
        let r = self.misalignment();
        for i in 0..3 {
            self.motion[i].predict(u[i] + r[i]);
            self.kinematic[i].predict(measured[i]);
            self.angles[i].predict(dx[9 + i]);
        }
        self.thrust = w.thrust;
        self.refresh()
    }

    /// One reading's correction.
    pub fn correct(&mut self, reading: &Reading) -> Result<(), EstimateError> {
        let before = self.eta();
        match *reading {
            Reading::Gyro(y) => self.correct_gyro(&y)?,
            Reading::Accelerometer(y) => self.correct_accelerometer(&y)?,
            Reading::Position { value, latency } => {
                let l = latency;
                self.nis_position = 0.0;
                for i in 0..3 {
                    let r = SVector::<f64, 1>::new(self.r_position[i]);
                    let h = SMatrix::<f64, 1, 3>::new(1.0, -l, 0.0);
                    let nu = SVector::<f64, 1>::new(value[i] - (h * self.motion[i].z)[0]);
                    self.nis_position += self.motion[i].correct(&h, &r, &nu)?;
                    let nu = SVector::<f64, 1>::new(value[i] - (h * self.kinematic[i].z)[0]);
                    self.kinematic[i].correct(&h, &r, &nu)?;
                }
                self.fix = true;
            }
            Reading::Yaw { value, latency } => {
                let h = SMatrix::<f64, 1, 4>::new(1.0, -latency, 0.0, 0.0);
                let c = &mut self.angles[2];
                let nu = SVector::<f64, 1>::new(wrap_pi(value - (h * c.z)[0]));
                c.correct(&h, &SVector::<f64, 1>::new(self.r_yaw), &nu)?;
            }
        }
        self.realign(&before);
        self.refresh()
    }

    /// After a correction moved η̂ from `before`: the kinematic chains'
    /// misalignment `r` takes the change of `R(η̂) f` so that their
    /// acceleration `R(η̂) f − g e₃ + r` is what it was (the reset of an
    /// error-state filter).
    fn realign(&mut self, before: &Vector3<f64>) {
        let now = self.eta();
        if now == *before {
            return;
        }
        let f = self.specific_force;
        let d =
            rotation_trig(&EulerTrig::new(&now)) * f - rotation_trig(&EulerTrig::new(before)) * f;
        for (c, d) in self.kinematic.iter_mut().zip(d.iter()) {
            c.z[2] -= d;
        }
    }

    fn correct_gyro(&mut self, y: &Vector3<f64>) -> Result<(), EstimateError> {
        let eta = self.eta();
        let w_inv = w_inv_trig(&EulerTrig::new(&eta)).ok_or(Singular { theta: eta[1] })?;
        let rates = w_inv * y;
        let h = SMatrix::<f64, 1, 4>::new(0.0, 1.0, 0.0, 1.0);
        for (j, c) in self.angles.iter_mut().enumerate() {
            // The reading's noise, mapped by W⁻¹.
            let r = self.r_gyro * w_inv.row(j).norm_squared();
            let nu = SVector::<f64, 1>::new(rates[j] - (h * c.z)[0]);
            c.correct(&h, &SVector::<f64, 1>::new(r), &nu)?;
        }
        Ok(())
    }

    fn correct_accelerometer(&mut self, y: &Vector3<f64>) -> Result<(), EstimateError> {
        let v = self.model.vehicle;
        let eta = self.eta();
        let r = rotation_trig(&EulerTrig::new(&eta));
        let per_mass = r * (y - Vector3::new(0.0, 0.0, self.thrust / v.mass));
        let k = [v.kx, v.ky, v.kz];
        for (i, c) in self.motion.iter_mut().enumerate() {
            let mut h = SMatrix::<f64, 1, 3>::new(0.0, 0.0, 1.0 / v.mass);
            h[self.model.drag.order()] = -k[i] / v.mass;
            let nu = SVector::<f64, 1>::new(per_mass[i] - (h * c.z)[0]);
            c.correct(&h, &SVector::<f64, 1>::new(self.r_accel), &nu)?;
        }
        self.specific_force = *y;
        if !self.fix {
            return Ok(());
        }
        self.fix = false;
        let kin = &self.kinematic;
        let u = r * y + Vector3::new(kin[0].z[2], kin[1].z[2], kin[2].z[2]);
        let Some((phi, theta)) = tilt_of(y, &u, eta[2], eta[1]) else {
            return Ok(());
        };
        let p_r = kin[0].p[(2, 2)].max(kin[1].p[(2, 2)]);
        let r_tilt = SVector::<f64, 1>::new(p_r / y.norm_squared());
        let h = SMatrix::<f64, 1, 4>::new(1.0, 0.0, 0.0, 0.0);
        for (j, m) in [phi, theta].into_iter().enumerate() {
            let c = &mut self.angles[j];
            let nu = SVector::<f64, 1>::new(wrap_pi(m - c.z[0]));
            c.correct(&h, &r_tilt, &nu)?;
        }
        Ok(())
    }

    /// The corrections of one control step, in order.
    pub fn correct_all(&mut self, readings: &Readings) -> Result<(), EstimateError> {
        for r in readings.iter() {
            self.correct(r)?;
        }
        Ok(())
    }

    /// The motion chains' normalised innovation squared `νᵀS⁻¹ν` of the last
    /// position fix (three components; 0 before the first).
    pub fn nis_position(&self) -> f64 {
        self.nis_position
    }

    /// `eᵀP⁻¹e` of the rigid-body states and the bias in Euler-rate form
    /// (`β = W⁻¹(η)b` of the true attitude and bias), per chain block: the
    /// sum over the six chains of the estimate's normalised squared error,
    /// with `e = [ξ, ξ̇]` of the motion chains and `[η, η̇, β]` of the angle
    /// chains (angles wrapped). Its expectation is 15 for a consistent
    /// filter.
    pub fn nees(&self, truth: &State, bias: &Vector3<f64>) -> Result<f64, EstimateError> {
        let eta = truth.fixed_rows::<3>(3).into_owned();
        let w_inv = w_inv_trig(&EulerTrig::new(&eta)).ok_or(Singular { theta: eta[1] })?;
        let beta = w_inv * bias;
        let mut sum = 0.0;
        for i in 0..3 {
            let c = &self.motion[i];
            let e = nalgebra::Vector2::new(truth[i] - c.z[0], truth[6 + i] - c.z[1]);
            let p = c.p.fixed_view::<2, 2>(0, 0).into_owned();
            sum += e.dot(&p.cholesky().ok_or(EstimateError::Covariance)?.solve(&e));
            let c = &self.angles[i];
            let e = Vector3::new(
                wrap_pi(truth[3 + i] - c.z[0]),
                truth[9 + i] - c.z[1],
                beta[i] - c.z[3],
            );
            let idx = [0, 1, 3];
            let p = Matrix3::from_fn(|a, b| c.p[(idx[a], idx[b])]);
            sum += e.dot(&p.cholesky().ok_or(EstimateError::Covariance)?.solve(&e));
        }
        Ok(sum)
    }
}

#[cfg(test)]
#[path = "suite_tests.rs"]
mod tests;
