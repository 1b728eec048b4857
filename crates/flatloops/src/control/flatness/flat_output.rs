//! The flat-output map of the quadrotor: the rigid-body state that flies a
//! position-and-yaw reference exactly, through the same thrust inversion the
//! controller uses.

use super::chains::Translational;
use super::thrust::{InversionLimits, ThrustInversion};
use crate::chain::{vector_jet, Scalar, Stage, Taylor};
use crate::control::flight::{FlatReference, RigidState};
use crate::math::sin_cos;
use crate::params::{DragModel, Vehicle};
use crate::quadrotor::attitude::{attitude_of_thrust_direction, w_trig, EulerTrig};
use nalgebra::{UnitQuaternion, Vector3};

/// The flat-output map's tilt cone, 89.9° = π/2·(1 − 1/900), with its sine
/// and cosine (the values of `sin_cos`, tested): the map is evaluated at
/// every step of a flight, for the attitude metric.
pub(super) const CONE: (f64, f64, f64) = (
    1.5690509975429023,
    0.9999984769132877,
    0.0017453283658982615,
);

/// The stage without limits but the tilt cone (a reference that asks for
/// T_z ≤ 0 gets the attitude on the cone).
pub(super) fn unlimited(vehicle: &Vehicle) -> ThrustInversion {
    let floor = 1e-9 * vehicle.mass * vehicle.gravity;
    let limits = InversionLimits::with_trig(CONE, 0.0, f64::MAX, floor);
    ThrustInversion::new(vehicle.mass, vehicle.gravity, limits, None)
}

/// The thrust acceleration `v_r = p̈_r − A(p_r, ṗ_r)/m` of the reference,
/// over any scalar: `pos`, `vel`, `acc` are its position, velocity and
/// acceleration.
fn thrust_acceleration<S: Scalar>(
    vehicle: &Vehicle,
    drag: DragModel,
    pos: &Vector3<S>,
    vel: &Vector3<S>,
    acc: &Vector3<S>,
) -> Vector3<S> {
    acc - Translational::new(vehicle, drag).drag_acceleration(pos, vel)
}

/// The rigid-body state that flies `r` exactly (the flat-output map):
/// position and velocity from the reference; attitude from the thrust
/// direction of `v_r = p̈_r − A(p_r, ṗ_r)/m` and the yaw (the values of
/// the inversion on jets: [`flat_attitude`]'s bits, tested); body rates `ω = W(η) η̇` from the jerk, η̇ by the
/// thrust inversion on jets. No tilt or thrust limit is applied (a
/// reference that asks for T_z ≤ 0 gets the attitude on the 89.9° cone).
pub fn flat_state(vehicle: &Vehicle, drag: DragModel, r: &FlatReference) -> RigidState {
    let d = &r.position.d;
    let z = thrust_acceleration::<Taylor<2>>(
        vehicle,
        drag,
        &vector_jet(&[d[0], d[1]]),
        &vector_jet(&[d[1], d[2]]),
        &vector_jet(&[d[2], d[3]]),
    );
    let free = Vector3::new(
        Taylor::<2>::constant(0.0),
        Taylor::constant(0.0),
        Taylor::from_derivatives(&r.yaw),
    );
    let (_, e, report) = unlimited(vehicle).invert(&z, &free);
    let eta = e.map(|s| s.value());
    let eta_dot = e.map(|s| s.derivative(1));
    RigidState {
        position: d[0],
        velocity: d[1],
        attitude: attitude_of_thrust_direction(&report.b3, sin_cos(r.yaw[0])),
        omega: w_trig(&EulerTrig::new(&eta)) * eta_dot,
    }
}

/// The attitude of [`flat_state`]: the thrust inversion's direction b₃ for
/// `v_r` and the reference's yaw, as a rotation
/// ([`attitude_of_thrust_direction`]: no Euler angles, no further
/// trigonometric call than the yaw's).
pub fn flat_attitude(vehicle: &Vehicle, drag: DragModel, r: &FlatReference) -> UnitQuaternion<f64> {
    let d = &r.position.d;
    let z = thrust_acceleration(vehicle, drag, &d[0], &d[1], &d[2]);
    attitude_of_thrust_direction(&unlimited(vehicle).thrust_direction(&z), sin_cos(r.yaw[0]))
}
