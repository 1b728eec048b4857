//! The attitude side of the baselines: the desired attitude of a thrust
//! direction and a yaw, the feed-forward body rate and angular acceleration
//! of a flat reference (differential flatness), and the quaternion attitude
//! error of the body-frame tracking laws.

use super::AttitudeSetpoint;
use crate::chain::{derivatives, values, vector_jet, Scalar, Taylor};
use crate::control::flight::{FlatReference, RigidState};
use crate::math::sin_cos;
use crate::params::{DragModel, Vehicle};
use nalgebra::{Matrix3, Rotation3, UnitQuaternion, Vector3};
use num_traits::Zero;

/// `vee` of the skew-symmetric part of `m`: for `m = [w]×` it returns `w`.
#[inline]
pub fn vee(m: &Matrix3<f64>) -> Vector3<f64> {
    Vector3::new(
        0.5 * (m[(2, 1)] - m[(1, 2)]),
        0.5 * (m[(0, 2)] - m[(2, 0)]),
        0.5 * (m[(1, 0)] - m[(0, 1)]),
    )
}

/// The desired attitude for a thrust direction `b3` (unit, inertial) and
/// yaw `psi` (Lee et al. 2010): `b1c = [cos ψ, sin ψ, 0]`,
/// `b2 = b3 × b1c / |b3 × b1c|`, `b1 = b2 × b3`, `R = [b1 b2 b3]`.
/// Well defined for every tilt below 90°, which the tilt limit guarantees.
pub fn attitude_from_thrust(b3: &Vector3<f64>, psi: f64) -> Matrix3<f64> {
    let (s, c) = sin_cos(psi);
    let b1c = Vector3::new(c, s, 0.0);
    let b2 = b3.cross(&b1c);
    let n = b2.norm();
    let b2 = if n > 1e-9 { b2 / n } else { Vector3::y() };
    let b1 = b2.cross(b3);
    Matrix3::from_columns(&[b1, b2, *b3])
}

/// A vector with its first two time derivatives, as jets.
type Vjet = Vector3<Taylor<3>>;

/// `v/|v|` on jets.
#[inline]
fn unit(v: &Vjet) -> Vjet {
    let r = v.dot(v).sqrt();
    v.map(|c| c / r)
}

/// The value and the first two derivatives of a vector of jets.
#[inline]
fn parts(v: &Vjet) -> [Vector3<f64>; 3] {
    [0, 1, 2].map(|k| derivatives(v, k))
}

/// The reference's own attitude and its feed-forward body rate and angular
/// acceleration, from the reference alone (differential flatness, Mellinger
/// and Kumar 2011).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AttitudeFeedForward {
    /// R_r = [b1 b2 b3] of the reference thrust direction and yaw.
    pub rotation: Matrix3<f64>,
    /// Ω_r = vee(R_rᵀ Ṙ_r), body frame of R_r \[rad/s\].
    pub omega: Vector3<f64>,
    /// Ω̇_r = vee(R_rᵀ R̈_r − Ω̂_r²) \[rad/s²\].
    pub omega_dot: Vector3<f64>,
}

/// The feed-forward of a flat reference: the thrust acceleration along the
/// reference `a_r = p̈_r + g e3 − A_r/m` (with the nominal drag at the
/// reference, or none), its derivatives from the reference's jerk and snap,
/// then R_r from `a_r/|a_r|` and the yaw, and Ω_r, Ω̇_r by differentiating
/// R_r exactly.
pub fn attitude_feed_forward(
    r: &FlatReference,
    vehicle: &Vehicle,
    drag: Option<DragModel>,
) -> AttitudeFeedForward {
    let p = &r.position.d;
    let mut a: Vjet = vector_jet(&[p[2] + Vector3::new(0.0, 0.0, vehicle.gravity), p[3], p[4]]);
    if let Some(model) = drag {
        let k = Vector3::from(vehicle.drag()) / vehicle.mass;
        let o = model.order();
        a += vector_jet::<3, 3>(&[p[o], p[o + 1], p[o + 2]]).zip_map(&k, |c, k| c * k);
    }
    // Keep the direction defined even for a reference in free fall.
    if values(&a).norm() < 1e-9 * vehicle.gravity {
        a = Vector3::new(0.0, 0.0, 1e-9 * vehicle.gravity).map(Taylor::constant);
    }
    let b3 = unit(&a);
    let yaw = Taylor::<3>::from_derivatives(&r.yaw);
    let (s, c) = yaw.sin_cos();
    let b1c = Vector3::new(c, s, Taylor::zero());
    let b2 = unit(&b3.cross(&b1c));
    let b1 = b2.cross(&b3);
    let [b1, b2, b3] = [parts(&b1), parts(&b2), parts(&b3)];
    let rot = Matrix3::from_columns(&[b1[0], b2[0], b3[0]]);
    let rot1 = Matrix3::from_columns(&[b1[1], b2[1], b3[1]]);
    let rot2 = Matrix3::from_columns(&[b1[2], b2[2], b3[2]]);
    let rt = rot.transpose();
    let omega_hat = rt * rot1;
    let omega = vee(&omega_hat);
    let omega_dot = vee(&(rt * rot2 - omega_hat * omega_hat));
    AttitudeFeedForward {
        rotation: rot,
        omega,
        omega_dot,
    }
}

/// The attitude error of a body-frame tracking law (backstepping,
/// sliding mode) towards a desired attitude R_d that moves with the
/// reference's feed-forward rate: `q_e = q_d⁻¹ ⊗ q` = (η, ε) with the sign
/// chosen so η ≥ 0 (shortest rotation), `ω_e = ω − w_d` with the setpoint's
/// `w_d = RᵀR_d Ω_d` ([`AttitudeSetpoint::omega`]),
///
/// ```text
/// ε̇   = ½(η ω_e + ε × ω_e)                    (exact, along the measured state)
/// ẇ_d = −ω_e × w_d + RᵀR_d Ω̇_d                (R_d moving at Ω_d)
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AttitudeError {
    /// Scalar part η ≥ 0 of the error quaternion \[–\].
    pub eta: f64,
    /// Vector part ε of the error quaternion \[–\] (sin of half the angle times the axis).
    pub eps: Vector3<f64>,
    /// ε̇ \[1/s\].
    pub eps_dot: Vector3<f64>,
    /// The body-frame rate ẇ_d of the setpoint's w_d \[rad/s²\].
    pub w_d_dot: Vector3<f64>,
    /// The rate error ω_e = ω − w_d \[rad/s\].
    pub omega_e: Vector3<f64>,
}

impl AttitudeError {
    /// The error of the state `x` towards the setpoint `sp`
    /// ([`NominalModel::setpoint`](super::NominalModel::setpoint)).
    #[inline]
    pub fn new(x: &RigidState, sp: &AttitudeSetpoint) -> Self {
        let qd =
            UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(sp.rotation));
        let w_d = sp.omega;
        let qe = qd.inverse() * x.attitude;
        let sgn = if qe.w >= 0.0 { 1.0 } else { -1.0 };
        let eta = sgn * qe.w;
        let eps = Vector3::new(qe.i, qe.j, qe.k) * sgn;
        let omega_e = x.omega - w_d;
        Self {
            eta,
            eps,
            eps_dot: (omega_e * eta + eps.cross(&omega_e)) * 0.5,
            w_d_dot: -omega_e.cross(&w_d) + sp.omega_dot,
            omega_e,
        }
    }
}

/// The rotation matrix of a state's attitude (body → inertial).
#[inline]
pub fn rotation(x: &RigidState) -> Matrix3<f64> {
    *x.attitude.to_rotation_matrix().matrix()
}
