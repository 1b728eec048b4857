//! The aerodynamic force of the paper, `A = −K·ξ` as printed (drag on
//! position) or `A = −K·ξ̇` (drag on velocity), as an acceleration.

use crate::chain::Scalar;
use crate::params::{DragModel, Vehicle};
use nalgebra::Vector3;

/// `A/m = −K·src/m` with `src` the position or the velocity as `drag`
/// says, over any [`Scalar`]: the one place the drag law is written.
#[inline]
pub fn drag_acceleration<S: Scalar>(
    vehicle: &Vehicle,
    drag: DragModel,
    pos: &Vector3<S>,
    vel: &Vector3<S>,
) -> Vector3<S> {
    let src = match drag {
        DragModel::Position => pos,
        DragModel::Velocity => vel,
    };
    let m = vehicle.mass;
    Vector3::new(
        src[0] * (-vehicle.kx) / m,
        src[1] * (-vehicle.ky) / m,
        src[2] * (-vehicle.kz) / m,
    )
}
