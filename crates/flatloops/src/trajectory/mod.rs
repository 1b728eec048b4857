//! Reference trajectories with analytic derivatives up to the 4th order.
//!
//! Every reference returns a [`Jet`]: the value and its first four time
//! derivatives (velocity, acceleration, jerk, snap), all in closed form. The
//! successive-loops controller of the paper form needs up to the second
//! derivative; the realizable quadrotor needs jerk and snap for its attitude
//! feed-forward.

mod path;
mod signal;

pub use path::{EllipseHelix, Hover, Path, SmoothStep};
pub use signal::{Attitude, Signal};

use nalgebra::SVector;

/// A value and its first four time derivatives.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Jet<const D: usize> {
    /// `d[k]` is the k-th time derivative, k = 0..=4.
    pub d: [SVector<f64, D>; 5],
}

impl<const D: usize> Jet<D> {
    /// The jet of a constant.
    pub fn constant(v: SVector<f64, D>) -> Self {
        let z = SVector::zeros();
        Self { d: [v, z, z, z, z] }
    }
    /// Value.
    pub fn value(&self) -> &SVector<f64, D> {
        &self.d[0]
    }
    /// First derivative.
    pub fn vel(&self) -> &SVector<f64, D> {
        &self.d[1]
    }
    /// Second derivative.
    pub fn acc(&self) -> &SVector<f64, D> {
        &self.d[2]
    }
    /// Third derivative.
    pub fn jerk(&self) -> &SVector<f64, D> {
        &self.d[3]
    }
    /// Fourth derivative.
    pub fn snap(&self) -> &SVector<f64, D> {
        &self.d[4]
    }
}

/// Anything that can be sampled as a jet at time `t` \[s\].
pub trait Reference<const D: usize> {
    /// The value and derivatives at `t`.
    fn jet(&self, t: f64) -> Jet<D>;
}
