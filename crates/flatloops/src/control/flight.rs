//! The one interface every flight controller of a real (four-input)
//! quadrotor implements, so that every scenario, comparison and sweep can fly
//! any of them.
//!
//! Frames and units: inertial frame z up, gravity along −z; positions in m,
//! velocities in m/s, body rates in rad/s (body frame), thrust in N along the
//! body z axis, torques in N·m about the body axes.

use crate::trajectory::Jet;
use nalgebra::{UnitQuaternion, Vector3};

/// The rigid-body state a flight controller measures (or estimates).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RigidState {
    /// Position of the centre of mass, inertial frame \[m\].
    pub position: Vector3<f64>,
    /// Velocity, inertial frame \[m/s\].
    pub velocity: Vector3<f64>,
    /// Attitude: rotates body vectors into the inertial frame.
    pub attitude: UnitQuaternion<f64>,
    /// Angular velocity in the body frame \[rad/s\].
    pub omega: Vector3<f64>,
}

/// The flat-output reference of a quadrotor: position and yaw with their
/// derivatives up to the 4th order.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FlatReference {
    /// Position jet \[m, m/s, m/s², m/s³, m/s⁴\].
    pub position: Jet<3>,
    /// Yaw ψ and its first four derivatives \[rad, rad/s, …\].
    pub yaw: [f64; 5],
}

/// What a controller asks of the vehicle: collective thrust and body torques.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Wrench {
    /// Collective thrust U1 along body z \[N\].
    pub thrust: f64,
    /// Body torques \[N·m\].
    pub torque: Vector3<f64>,
}

/// Which limits a command ran into (clamped, never NaN).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Limited {
    /// The requested thrust was outside `[min, max]` and was clamped.
    pub thrust: bool,
    /// The requested tilt exceeded the tilt limit and was clamped.
    pub tilt: bool,
}

/// The output of one controller step.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Command {
    /// The wrench to apply.
    pub wrench: Wrench,
    /// Which limits were active.
    pub limited: Limited,
}

/// A flight controller for the four-input quadrotor.
///
/// `control` takes `&mut self` (integrators, filters) and fixed-size values,
/// and allocates nothing.
pub trait FlightController {
    /// A short name for tables ("flatness", "pid", "se3", "backstepping").
    fn name(&self) -> &'static str;
    /// Clears internal state (integrators) before a new flight.
    fn reset(&mut self);
    /// One control step at time `t` \[s\]; `dt` \[s\] is the control period
    /// (used by integrators and filters).
    fn control(&mut self, t: f64, dt: f64, x: &RigidState, r: &FlatReference) -> Command;
}
