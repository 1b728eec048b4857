//! Fixtures shared by the simulation tests.

#![allow(dead_code)]

use flatloops::control::baseline::attitude_feed_forward;
use flatloops::control::{FlatReference, RigidState};
use flatloops::{DragModel, Vehicle};
use nalgebra::{Rotation3, UnitQuaternion};

/// The paper's vehicle with other principal inertias `ixx`, `iyy`, `izz`:
/// unequal ones make the gyroscopic and Coriolis terms matter.
pub fn paper_with_inertia(ixx: f64, iyy: f64, izz: f64) -> Vehicle {
    Vehicle {
        ixx,
        iyy,
        izz,
        ..Vehicle::paper()
    }
}

/// The state that flies `r` exactly: R from the reference's thrust
/// direction and yaw (Lee's heading construction), ω its body rate.
pub fn on_reference(v: &Vehicle, drag: DragModel, r: &FlatReference) -> RigidState {
    let ff = attitude_feed_forward(r, v, Some(drag));
    let rot = Rotation3::from_matrix_unchecked(ff.rotation);
    RigidState {
        position: r.position.d[0],
        velocity: r.position.d[1],
        attitude: UnitQuaternion::from_rotation_matrix(&rot),
        omega: ff.omega,
    }
}
