//! The flat-output map of the quadrotor: the rigid-body state that flies a
//! position-and-yaw reference exactly, through the same thrust inversion the
//! controller uses.

use super::chains::Translational;
use super::thrust::{InversionLimits, ThrustInversion};
use crate::chain::{vector_jet, Scalar, Stage, Taylor};
use crate::control::flight::{FlatReference, RigidState};
use crate::params::{DragModel, Vehicle};
use crate::quadrotor::attitude::{quaternion_zyx, w_trig, EulerTrig};
use core::f64::consts::FRAC_PI_2;
use nalgebra::{UnitQuaternion, Vector3};

/// The stage without limits but a tilt cone of 89.9° (a reference that asks
/// for T_z ≤ 0 gets the attitude on the cone).
fn unlimited(vehicle: &Vehicle) -> ThrustInversion {
    let limits = InversionLimits {
        tilt_max: FRAC_PI_2 * (1.0 - 1.0 / 900.0),
        thrust_min: 0.0,
        thrust_max: f64::MAX,
        floor: 1e-9 * vehicle.mass * vehicle.gravity,
    };
    ThrustInversion::new(vehicle.mass, vehicle.gravity, limits, None)
}

/// `[φ, θ, ψ]` of the flat-output attitude over any scalar: `pos`, `vel`,
/// `acc` are the reference's position, velocity and acceleration.
fn flat_eta<S: Scalar>(
    vehicle: &Vehicle,
    drag: DragModel,
    pos: &Vector3<S>,
    vel: &Vector3<S>,
    acc: &Vector3<S>,
    yaw: S,
) -> Vector3<S> {
    let z = acc - Translational::new(vehicle, drag).drag_acceleration(pos, vel);
    let free = Vector3::new(S::zero(), S::zero(), yaw);
    unlimited(vehicle).invert(&z, &free).1
}

/// The rigid-body state that flies `r` exactly (the flat-output map):
/// position and velocity from the reference; attitude from the thrust
/// direction of `v_r = p̈_r − A(p_r, ṗ_r)/m` and the yaw; body rates
/// `ω = W(η) η̇` from the jerk. No tilt or thrust limit is applied (a
/// reference that asks for T_z ≤ 0 gets the attitude on the 89.9° cone).
pub fn flat_state(vehicle: &Vehicle, drag: DragModel, r: &FlatReference) -> RigidState {
    let d = &r.position.d;
    let e = flat_eta::<Taylor<2>>(
        vehicle,
        drag,
        &vector_jet(&[d[0], d[1]]),
        &vector_jet(&[d[1], d[2]]),
        &vector_jet(&[d[2], d[3]]),
        Taylor::from_derivatives(&r.yaw),
    );
    let eta = e.map(|s| s.value());
    let eta_dot = e.map(|s| s.derivative(1));
    RigidState {
        position: d[0],
        velocity: d[1],
        attitude: quaternion_zyx(&eta),
        omega: w_trig(&EulerTrig::new(&eta)) * eta_dot,
    }
}

/// The attitude of [`flat_state`] alone, computed on values only: the same
/// code on `f64`, so the same bits (tested).
pub fn flat_attitude(vehicle: &Vehicle, drag: DragModel, r: &FlatReference) -> UnitQuaternion<f64> {
    let d = &r.position.d;
    quaternion_zyx(&flat_eta(vehicle, drag, &d[0], &d[1], &d[2], r.yaw[0]))
}
