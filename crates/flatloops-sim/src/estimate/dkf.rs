//! The derivative-free nonlinear Kalman filter (DKF): the standard linear
//! Kalman recursion on the flat outputs' linear canonical form, with the
//! force and torque disturbances as extra states.
//!
//! # Where it comes from
//!
//! In the paper's line of work a differentially flat system is written, in
//! its flat outputs, in the linear canonical (Brunovsky) form `y⁽ʳ⁾ = v`, the
//! nonlinear terms gathered into the new input `v`; a Kalman filter on that
//! linear form needs no Jacobian (Rigatos' "derivative-free nonlinear Kalman
//! filter"; the paper's ref. \[16\], Limaverde Filho, Fortaleza & Campos,
//! *Int. J. Control* 95(11), 2021, is a variant built on flat inputs). The
//! authors' flatness-based quadrotor work runs it as a disturbance observer:
//! the unknown terms of each output's highest derivative are extra states,
//! and their estimates are compensated in the control input. The paper's
//! own Remark 3 proposes the Jacobian-based H∞ KF instead ([`super`]).
//!
//! # Model
//!
//! For the paper's model (eq. 19) the six flat outputs `ξ = (x, y, z)`,
//! `η = (φ, θ, ψ)` obey, with a force `F` (inertial, N) and a torque `τ_d`
//! (body, N·m) the model leaves out,
//!
//! ```text
//! ξ̈ = −K s/m + v + F/m,                     s = ξ or ξ̇ (the drag model)
//! η̈ = M⁻¹(η)(τ_η − C(η, η̇) η̇) + δ,          δ = M⁻¹Wᵀτ_d = W⁻¹(η) J⁻¹ τ_d
//! ```
//!
//! (`M = WᵀJW`, ERRATA eqs. 8 and 12). Each output is a chain of three
//! states, its value, its rate and its disturbance, driven by a known input
//! `a`:
//!
//! ```text
//! axis i ∈ {x, y, z}:  z = [ξᵢ, ξ̇ᵢ, Fᵢ],   ż = Aᵢ z + e₂ aᵢ + w,   aᵢ = vᵢ
//!     Aᵢ = [0  1  0; −kᵢ/m·[s = ξ]  −kᵢ/m·[s = ξ̇]  1/m; 0  0  −β]
//! angle j ∈ {φ, θ, ψ}: z = [ηⱼ, η̇ⱼ, δⱼ],   ż = A z + e₂ aⱼ + w,    aⱼ = [M⁻¹(τ_η − Cη̇)]ⱼ
//!     A = [0 1 0; 0 0 1; 0 0 −β]
//! ```
//!
//! with `β = 0` (random-walk disturbances) or `β = 1/T`
//! ([`DisturbanceStates::correlation_time`]: first-order Gauss–Markov) and
//! `w` white with density `diag(q_value², q_rate², q_d²)`. The drag is linear
//! in the state and stays in `A`. Everything nonlinear — the thrust direction
//! `R(η)e₃` inside `v` and the rotational dynamics `M⁻¹`, `C` — is a *known
//! input*: `v` is the applied command's thrust acceleration at the estimated
//! attitude (what [`super::Filter::predict`] is given), `aⱼ` is
//! [`PaperModel::derivative`] at the estimate and the applied torque, held
//! over the step. Hence "derivative-free": the six chains are linear and
//! time-invariant, so `Φ = e^{A dt}`, the input column `Γ = ∫₀^dt e^{As} e₂ ds`
//! and `Q_d = ∫₀^dt e^{As} Q e^{Aᵀs} ds` are computed once, exactly (Van
//! Loan's matrix exponentials), and the recursion is
//!
//! ```text
//! predict:  z⁻ = Φ z + Γ a,   P⁻ = Φ P Φᵀ + Q_d
//! correct:  K = P⁻Hᵀ(HP⁻Hᵀ + R)⁻¹,  z = z⁻ + K ν,  P = (I − KH)P⁻(I − KH)ᵀ + KRKᵀ
//! ```
//!
//! with `H = [1 0 0]` (position measured) and `H = [1 0 0; 0 1 0]` (angle
//! and Euler-angle rate measured, [`crate::sensors`]); `ν = y − Hz⁻`, the
//! angle's wrapped to (−π, π]. The chains are independent (diagonal `R` and
//! `Q`), so the 18-state filter is six 3-state filters.
//!
//! What the EKF has and this does not: the covariance does not see how an
//! attitude error tilts the thrust or changes `M⁻¹`, `C` (the known inputs
//! are taken as exact); slowly varying consequences of it land in the
//! disturbance states.
//!
//! # Disturbance out
//!
//! `F̂ = [F̂_x, F̂_y, F̂_z]` directly, and `τ̂ = J W(η̂) δ̂` (body, N·m), the
//! form the EKF's disturbance states have ([`super::disturbance`]), so a
//! controller's compensation takes either. The torque densities and initial
//! standard deviations of the settings become those of `δⱼ` divided by the
//! principal inertia `Jⱼⱼ` (the map at η = 0, W = I). Without disturbance
//! settings the third state of every chain has zero variance and noise: it
//! stays zero, and [`Dkf::disturbance`] is `None`.
//!
//! ```
//! use flatloops::quadrotor::paper_form::{Input, PaperModel, State};
//! use flatloops::{DragModel, Vehicle};
//! use flatloops_sim::estimate::disturbance::DisturbanceStates;
//! use flatloops_sim::estimate::{EstimatorKind, EstimatorSettings, Filter};
//! use flatloops_sim::sensors::{measure_exact, SensorSettings};
//!
//! let model = PaperModel::new(Vehicle::paper(), DragModel::Velocity);
//! let sensors = SensorSettings { position_noise: [0.05; 3], ..Default::default() };
//! let settings = EstimatorSettings {
//!     kind: EstimatorKind::Dkf,
//!     disturbance: Some(DisturbanceStates::default()),
//!     ..Default::default()
//! };
//! let mut f = Filter::with_sensors(model, &settings, &sensors, 0.01, State::zeros()).unwrap();
//! for _ in 0..10 {
//!     f.correct(&measure_exact(&State::zeros())).unwrap();
//!     f.predict(&Input::zeros()).unwrap();
//! }
//! assert!(f.state().norm() < 1e-12);
//! let (force, torque) = f.disturbance().unwrap();
//! assert!(force.norm() < 1e-12 && torque.norm() < 1e-12);
//! ```

use super::disturbance::DisturbanceStates;
use super::{Covariance, EstimateError, EstimatorSettings, MIN_MEASUREMENT_STD};
use crate::sensors::Measurement;
use flatloops::control::flatness::wrap_pi;
use flatloops::quadrotor::attitude::{w_trig, EulerTrig};
use flatloops::quadrotor::paper_form::{Input, PaperModel, State};
use nalgebra::{Const, DimMin, Matrix3, SMatrix, SVector, Vector2, Vector3};

/// A chain's state `[value, rate, disturbance]`.
pub type ChainState = Vector3<f64>;
/// A chain's 3 × 3 matrices (`A`, `Φ`, `Q_d`, `P`).
pub type ChainMatrix = Matrix3<f64>;

/// The exact discretisation of `ż = A z + e₂ a + w` over `dt`, `w` white
/// with density `diag(q)` and `a` held: `(Φ, Γ, Q_d)`, for a chain of `N`
/// states (`N1 = N + 1`, `N2 = 2N`: the sizes of Van Loan's matrices).
///
/// Van Loan (1978): `exp([A e₂; 0 0]·dt) = [Φ Γ; 0 1]` and
/// `exp([−A Q; 0 Aᵀ]·dt) = [· Φ⁻¹Q_d; 0 Φᵀ]`.
///
/// ```
/// use flatloops_sim::estimate::dkf::discretise;
/// use nalgebra::{Matrix3, Vector3};
///
/// // A double integrator with white acceleration noise of density q.
/// let a = Matrix3::new(0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0);
/// let (q, t) = (0.3, 0.1);
/// let (phi, gamma, qd) = discretise::<3, 4, 6>(&a, &Vector3::new(0.0, q, 0.0), t);
/// assert!((phi[(0, 1)] - t).abs() < 1e-15);
/// assert!((gamma[0] - t * t / 2.0).abs() < 1e-15);
/// assert!((qd[(0, 0)] - q * t.powi(3) / 3.0).abs() < 1e-15);
/// ```
pub fn discretise<const N: usize, const N1: usize, const N2: usize>(
    a: &SMatrix<f64, N, N>,
    q: &SVector<f64, N>,
    dt: f64,
) -> (SMatrix<f64, N, N>, SVector<f64, N>, SMatrix<f64, N, N>)
where
    Const<N1>: DimMin<Const<N1>, Output = Const<N1>>,
    Const<N2>: DimMin<Const<N2>, Output = Const<N2>>,
{
    const { assert!(N1 == N + 1 && N2 == 2 * N) };
    let mut m = SMatrix::<f64, N1, N1>::zeros();
    m.fixed_view_mut::<N, N>(0, 0).copy_from(&(a * dt));
    m[(1, N)] = dt;
    let e = m.exp();
    let phi: SMatrix<f64, N, N> = e.fixed_view::<N, N>(0, 0).into_owned();
    let gamma: SVector<f64, N> = e.fixed_view::<N, 1>(0, N).into_owned();
    let mut v = SMatrix::<f64, N2, N2>::zeros();
    v.fixed_view_mut::<N, N>(0, 0).copy_from(&(-a * dt));
    v.fixed_view_mut::<N, N>(0, N)
        .copy_from(&(SMatrix::<f64, N, N>::from_diagonal(q) * dt));
    v.fixed_view_mut::<N, N>(N, N)
        .copy_from(&(a.transpose() * dt));
    let e = v.exp();
    let qd = phi * e.fixed_view::<N, N>(0, N);
    (phi, gamma, (qd + qd.transpose()) * 0.5)
}

/// One flat output's Kalman filter on a chain of `N` states (value, rate,
/// then what the chain adds: a disturbance, a bias): `z⁻ = Φz + Γa`,
/// `P⁻ = ΦPΦᵀ + Q_d`, and the Joseph-form correction with `M` measured
/// combinations of the states.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Chain<const N: usize = 3> {
    /// Transition matrix Φ.
    pub phi: SMatrix<f64, N, N>,
    /// Input column Γ of the known input.
    pub gamma: SVector<f64, N>,
    /// Discrete process noise covariance Q_d.
    pub q: SMatrix<f64, N, N>,
    /// The estimate.
    pub z: SVector<f64, N>,
    /// Its covariance.
    pub p: SMatrix<f64, N, N>,
}

impl<const N: usize> Chain<N> {
    /// Time update with the known input `a` held over the step.
    #[inline]
    pub fn predict(&mut self, a: f64) {
        self.z = self.phi * self.z + self.gamma * a;
        let p = self.phi * self.p * self.phi.transpose() + self.q;
        self.p = (p + p.transpose()) * 0.5;
    }

    /// Measurement update with the innovation `nu = y − H z⁻` of the
    /// measured combinations `H` and their noise variances `r`; returns the
    /// innovation's `νᵀS⁻¹ν`.
    #[inline]
    pub fn correct<const M: usize>(
        &mut self,
        h: &SMatrix<f64, M, N>,
        r: &SVector<f64, M>,
        nu: &SVector<f64, M>,
    ) -> Result<f64, EstimateError> {
        let r = SMatrix::<f64, M, M>::from_diagonal(r);
        let s = h * self.p * h.transpose() + r;
        let chol = s.cholesky().ok_or(EstimateError::Covariance)?;
        let k = chol.solve(&(h * self.p)).transpose();
        let ikh = SMatrix::<f64, N, N>::identity() - k * h;
        self.z += k * nu;
        let p = ikh * self.p * ikh.transpose() + k * r * k.transpose();
        self.p = (p + p.transpose()) * 0.5;
        Ok(nu.dot(&chol.solve(nu)))
    }
}

/// A chain's `(Φ, Γ, Q_d)` and initial covariance from its `A`, noise
/// densities `q` and initial standard deviations `sd`, starting at `z`.
fn chain<const N: usize, const N1: usize, const N2: usize>(
    a: SMatrix<f64, N, N>,
    q: SVector<f64, N>,
    sd: SVector<f64, N>,
    z: SVector<f64, N>,
    dt: f64,
) -> Chain<N>
where
    Const<N1>: DimMin<Const<N1>, Output = Const<N1>>,
    Const<N2>: DimMin<Const<N2>, Output = Const<N2>>,
{
    let (phi, gamma, qd) = discretise::<N, N1, N2>(&a, &q.map(|s| s * s), dt);
    Chain {
        phi,
        gamma,
        q: qd,
        z,
        p: SMatrix::from_diagonal(&sd.map(|s| s * s)),
    }
}

/// `A` of axis `i`'s translational chain `[ξᵢ, ξ̇ᵢ, Fᵢ]`: the drag of the
/// model's drag law and `1/m` on the force, the force decaying at `beta`.
fn motion_matrix(model: &PaperModel, i: usize, beta: f64) -> ChainMatrix {
    let v = &model.vehicle;
    let k = [v.kx, v.ky, v.kz];
    let mut a = ChainMatrix::zeros();
    a[(0, 1)] = 1.0;
    a[(1, model.drag.order())] = -k[i] / v.mass;
    a[(1, 2)] = 1.0 / v.mass;
    a[(2, 2)] = -beta;
    a
}

/// The DKF: three translational and three rotational [`Chain`]s (module
/// documentation). Built by [`super::Filter::new`] with
/// [`super::EstimatorKind::Dkf`].
#[derive(Debug, Clone)]
pub struct Dkf {
    model: PaperModel,
    /// `x, y, z, φ, θ, ψ`.
    chains: [Chain; 6],
    /// Measurement noise variances, measurement order.
    r: Measurement,
    disturbance: bool,
    nis: f64,
}

const H_POSITION: SMatrix<f64, 1, 3> = SMatrix::<f64, 1, 3>::new(1.0, 0.0, 0.0);
const H_ANGLE: SMatrix<f64, 2, 3> = SMatrix::<f64, 2, 3>::new(1.0, 0.0, 0.0, 0.0, 1.0, 0.0);

impl Dkf {
    /// The filter for checked settings (see [`super::Filter::new`]).
    pub(super) fn new(
        model: PaperModel,
        settings: &EstimatorSettings,
        measurement_std: &Measurement,
        dt: f64,
        x0: &State,
    ) -> Self {
        let v = &model.vehicle;
        let d = settings.disturbance;
        let beta = d.and_then(|d| d.correlation_time).map_or(0.0, |t| 1.0 / t);
        let (q, p0) = (&settings.process_noise, &settings.initial_std);
        let (q_f, s_f, q_t, s_t) = d.map_or((0.0, 0.0, 0.0, 0.0), |d: DisturbanceStates| {
            (
                d.force_noise,
                d.force_initial_std,
                d.torque_noise,
                d.torque_initial_std,
            )
        });
        let inertia = [v.ixx, v.iyy, v.izz];
        let chains = core::array::from_fn(|i| {
            if i < 3 {
                chain::<3, 4, 6>(
                    motion_matrix(&model, i, beta),
                    Vector3::new(q.position, q.velocity, q_f),
                    Vector3::new(p0.position, p0.velocity, s_f),
                    Vector3::new(x0[i], x0[6 + i], 0.0),
                    dt,
                )
            } else {
                let j = i - 3;
                let mut a = ChainMatrix::zeros();
                a[(0, 1)] = 1.0;
                a[(1, 2)] = 1.0;
                a[(2, 2)] = -beta;
                chain::<3, 4, 6>(
                    a,
                    Vector3::new(q.attitude, q.rates, q_t / inertia[j]),
                    Vector3::new(p0.attitude, p0.rates, s_t / inertia[j]),
                    Vector3::new(x0[3 + j], x0[9 + j], 0.0),
                    dt,
                )
            }
        });
        Self {
            model,
            chains,
            r: measurement_std.map(|s| s.max(MIN_MEASUREMENT_STD).powi(2)),
            disturbance: d.is_some(),
            nis: 0.0,
        }
    }

    /// The chains `x, y, z, φ, θ, ψ`.
    pub fn chains(&self) -> &[Chain; 6] {
        &self.chains
    }

    /// The 12-state estimate `[ξ, η, ξ̇, η̇]`.
    #[inline]
    pub fn state(&self) -> State {
        let mut x = State::zeros();
        for (i, c) in self.chains.iter().enumerate() {
            x[i] = c.z[0];
            x[6 + i] = c.z[1];
        }
        x
    }

    /// The 12 × 12 covariance of [`Dkf::state`] (block-sparse: each output
    /// correlates only with its own rate).
    #[inline]
    pub fn covariance(&self) -> Covariance {
        let mut p = Covariance::zeros();
        for (i, c) in self.chains.iter().enumerate() {
            let idx = [i, 6 + i];
            for a in 0..2 {
                for b in 0..2 {
                    p[(idx[a], idx[b])] = c.p[(a, b)];
                }
            }
        }
        p
    }

    /// The estimated force (inertial, N) and torque (body, N·m,
    /// `τ̂ = J W(η̂) δ̂`), if the filter carries disturbance states.
    #[inline]
    pub fn disturbance(&self) -> Option<(Vector3<f64>, Vector3<f64>)> {
        if !self.disturbance {
            return None;
        }
        let c = &self.chains;
        let force = Vector3::new(c[0].z[2], c[1].z[2], c[2].z[2]);
        let eta = Vector3::new(c[3].z[0], c[4].z[0], c[5].z[0]);
        let delta = Vector3::new(c[3].z[2], c[4].z[2], c[5].z[2]);
        let v = &self.model.vehicle;
        let j = Matrix3::from_diagonal(&Vector3::new(v.ixx, v.iyy, v.izz));
        Some((force, j * w_trig(&EulerTrig::new(&eta)) * delta))
    }

    /// The normalised innovation squared `νᵀS⁻¹ν` of the last correction
    /// (nine measured components; 0 before the first).
    #[inline]
    pub fn nis(&self) -> f64 {
        self.nis
    }

    /// Time update: the thrust accelerations `u[0..3]` and the angular
    /// accelerations `[M⁻¹(τ_η − Cη̇)]` at the estimate are the known inputs.
    #[inline]
    pub fn predict(&mut self, u: &Input) -> Result<(), EstimateError> {
        let dx = self.model.derivative(&self.state(), u)?;
        for i in 0..3 {
            self.chains[i].predict(u[i]);
            self.chains[3 + i].predict(dx[9 + i]);
        }
        Ok(())
    }

    /// Measurement update with `y = [ξ, η, η̇] + v`.
    #[inline]
    pub fn correct(&mut self, y: &Measurement) -> Result<(), EstimateError> {
        let mut nis = 0.0;
        for i in 0..3 {
            let c = &mut self.chains[i];
            let nu = SVector::<f64, 1>::new(y[i] - c.z[0]);
            nis += c.correct(&H_POSITION, &SVector::<f64, 1>::new(self.r[i]), &nu)?;
            let c = &mut self.chains[3 + i];
            let nu = Vector2::new(wrap_pi(y[3 + i] - c.z[0]), y[6 + i] - c.z[1]);
            let r = Vector2::new(self.r[3 + i], self.r[6 + i]);
            nis += c.correct(&H_ANGLE, &r, &nu)?;
        }
        self.nis = nis;
        Ok(())
    }
}

pub mod suite;

#[cfg(test)]
mod tests;
