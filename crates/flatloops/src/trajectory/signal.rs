//! Scalar setpoint signals, used for the attitude and yaw setpoints.

use super::{Jet, Reference};
use crate::math::sin_cos_quarter_turns;
use core::f64::consts::TAU;
use nalgebra::Vector3;

/// A scalar signal of time with analytic derivatives.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(
    feature = "serde",
    serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)
)]
pub enum Signal {
    /// `s(t) = value`.
    Constant {
        /// The constant value.
        value: f64,
    },
    /// `s(t) = offset + rate·t`.
    Ramp {
        /// Value at t = 0.
        offset: f64,
        /// Slope per second.
        rate: f64,
    },
    /// `s(t) = offset + amplitude·sin(2π t / period + phase)`.
    Sine {
        /// Mean value.
        offset: f64,
        /// Amplitude.
        amplitude: f64,
        /// Period \[s\], > 0.
        period: f64,
        /// Phase \[rad\].
        phase: f64,
    },
}

impl Default for Signal {
    fn default() -> Self {
        Signal::Constant { value: 0.0 }
    }
}

impl Signal {
    /// The value and its first four derivatives at `t`.
    pub fn derivatives(&self, t: f64) -> [f64; 5] {
        match *self {
            Signal::Constant { value } => [value, 0.0, 0.0, 0.0, 0.0],
            Signal::Ramp { offset, rate } => [offset + rate * t, rate, 0.0, 0.0, 0.0],
            Signal::Sine {
                offset,
                amplitude,
                period,
                phase,
            } => {
                let w = TAU / period;
                let mut out = [0.0; 5];
                let turns = sin_cos_quarter_turns(w * t + phase);
                let mut wk = amplitude;
                for (k, o) in out.iter_mut().enumerate() {
                    // d^k/dt^k sin(wt + p) = w^k sin(wt + p + kπ/2)
                    let (s, _) = turns[k % 4];
                    *o = wk * s;
                    wk *= w;
                }
                out[0] += offset;
                out
            }
        }
    }

    /// Checks that the signal's parameters are finite (and the period > 0).
    pub fn check(&self) -> Result<(), (&'static str, f64)> {
        let fields: &[(&'static str, f64)] = match self {
            Signal::Constant { value } => &[("value", *value)],
            Signal::Ramp { offset, rate } => &[("offset", *offset), ("rate", *rate)],
            Signal::Sine { period, .. } if !(period.is_finite() && *period > 0.0) => {
                return Err(("period", *period));
            }
            Signal::Sine {
                offset,
                amplitude,
                phase,
                ..
            } => &[
                ("offset", *offset),
                ("amplitude", *amplitude),
                ("phase", *phase),
            ],
        };
        for &(n, v) in fields {
            if !v.is_finite() {
                return Err((n, v));
            }
        }
        Ok(())
    }
}

/// Setpoints for roll, pitch and yaw `[φ*, θ*, ψ*]` \[rad\].
#[derive(Debug, Clone, Copy, PartialEq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields, default))]
pub struct Attitude {
    /// Roll setpoint φ*.
    pub roll: Signal,
    /// Pitch setpoint θ*.
    pub pitch: Signal,
    /// Yaw setpoint ψ*.
    pub yaw: Signal,
}

impl Reference<3> for Attitude {
    fn jet(&self, t: f64) -> Jet<3> {
        let (a, b, c) = (
            self.roll.derivatives(t),
            self.pitch.derivatives(t),
            self.yaw.derivatives(t),
        );
        Jet {
            d: core::array::from_fn(|k| Vector3::new(a[k], b[k], c[k])),
        }
    }
}
