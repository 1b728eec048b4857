//! Position references: the paper's helices, hover and a smooth step.

use super::{Jet, Reference};
use crate::math::sin_cos_quarter_turns;
use core::f64::consts::TAU;
use nalgebra::Vector3;

/// An ellipse in the horizontal plane with a constant-speed climb (section 4):
///
/// ```text
/// x(t) = cx + a·cos(2πt/T + φ₀)
/// y(t) = cy + b·sin(2πt/T + φ₀)
/// z(t) = z₀ + v_z·t
/// ```
///
/// A circle is `a = b`. The sense of rotation is counter-clockwise for T > 0.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields))]
pub struct EllipseHelix {
    /// Centre `[cx, cy]` \[m\].
    pub center: [f64; 2],
    /// Semi-axes `[a, b]` along x and y \[m\], ≥ 0.
    pub semi_axes: [f64; 2],
    /// Period of one lap T \[s\], > 0.
    pub period: f64,
    /// Phase φ₀ \[rad\].
    pub phase: f64,
    /// Climb rate v_z \[m/s\].
    pub climb_rate: f64,
    /// Height at t = 0, z₀ \[m\].
    pub start_height: f64,
}

impl EllipseHelix {
    /// The ellipse with semi-axes `[a, b]` \[m\] about the origin, starting
    /// on the +x axis (φ₀ = 0): one lap per `period` \[s\], climbing at
    /// `climb_rate` \[m/s\] from `start_height` \[m\].
    ///
    /// ```
    /// use flatloops::trajectory::EllipseHelix;
    /// let h = EllipseHelix::about_origin([6.0, 3.0], 15.0, 0.1, 1.0);
    /// assert_eq!((h.center, h.phase), ([0.0, 0.0], 0.0));
    /// ```
    pub const fn about_origin(
        semi_axes: [f64; 2],
        period: f64,
        climb_rate: f64,
        start_height: f64,
    ) -> Self {
        Self {
            center: [0.0, 0.0],
            semi_axes,
            period,
            phase: 0.0,
            climb_rate,
            start_height,
        }
    }

    /// The circle of `radius` \[m\] about the origin:
    /// [`about_origin`](Self::about_origin) with `a = b = radius`.
    pub const fn circle(radius: f64, period: f64, climb_rate: f64, start_height: f64) -> Self {
        Self::about_origin([radius, radius], period, climb_rate, start_height)
    }
}

impl Reference<3> for EllipseHelix {
    fn jet(&self, t: f64) -> Jet<3> {
        let w = TAU / self.period;
        let arg = w * t + self.phase;
        let mut d = [Vector3::zeros(); 5];
        let turns = sin_cos_quarter_turns(arg);
        let mut wk = 1.0;
        for (k, dk) in d.iter_mut().enumerate() {
            // d^k/dt^k cos(arg) = w^k cos(arg + kπ/2), likewise for sin.
            let (s, c) = turns[k % 4];
            *dk = Vector3::new(self.semi_axes[0] * wk * c, self.semi_axes[1] * wk * s, 0.0);
            wk *= w;
        }
        d[0] += Vector3::new(
            self.center[0],
            self.center[1],
            self.start_height + self.climb_rate * t,
        );
        d[1][2] = self.climb_rate;
        Jet { d }
    }
}

/// Hold a fixed position.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields))]
pub struct Hover {
    /// Position `[x, y, z]` \[m\].
    pub position: [f64; 3],
}

impl Reference<3> for Hover {
    fn jet(&self, _t: f64) -> Jet<3> {
        Jet::constant(Vector3::from(self.position))
    }
}

/// A rest-to-rest move from `from` to `to`, starting at `start` and lasting
/// `duration`, along the 9th-degree polynomial whose velocity, acceleration,
/// jerk and snap vanish at both ends (so its snap is continuous).
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields))]
pub struct SmoothStep {
    /// Start position \[m\].
    pub from: [f64; 3],
    /// End position \[m\].
    pub to: [f64; 3],
    /// Time the move starts \[s\].
    pub start: f64,
    /// Duration of the move \[s\], > 0.
    pub duration: f64,
}

impl SmoothStep {
    /// s(τ) = 126τ⁵ − 420τ⁶ + 540τ⁷ − 315τ⁸ + 70τ⁹ and its τ-derivatives.
    fn profile(tau: f64) -> [f64; 5] {
        const C: [f64; 10] = [0.0, 0.0, 0.0, 0.0, 0.0, 126.0, -420.0, 540.0, -315.0, 70.0];
        let mut out = [0.0; 5];
        for (k, o) in out.iter_mut().enumerate() {
            // k-th derivative of Σ cₙ τⁿ by Horner over the falling factorials.
            let mut acc = 0.0;
            for n in (k..10).rev() {
                let mut f = C[n];
                for j in 0..k {
                    f *= (n - j) as f64;
                }
                acc = acc * tau + f;
            }
            *o = acc;
        }
        out
    }
}

impl Reference<3> for SmoothStep {
    fn jet(&self, t: f64) -> Jet<3> {
        let from = Vector3::from(self.from);
        let delta = Vector3::from(self.to) - from;
        let tau = ((t - self.start) / self.duration).clamp(0.0, 1.0);
        let inside = t > self.start && t < self.start + self.duration;
        let s = Self::profile(tau);
        let mut d = [Vector3::zeros(); 5];
        let mut scale = 1.0;
        for k in 0..5 {
            if k == 0 || inside {
                d[k] = delta * (s[k] * scale);
            }
            scale /= self.duration;
        }
        d[0] += from;
        Jet { d }
    }
}

/// Any of the position references, as a scenario names them.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(tag = "kind", rename_all = "snake_case"))]
pub enum Path {
    /// [`EllipseHelix`].
    Helix(EllipseHelix),
    /// [`Hover`].
    Hover(Hover),
    /// [`SmoothStep`].
    Step(SmoothStep),
}

impl Reference<3> for Path {
    fn jet(&self, t: f64) -> Jet<3> {
        match self {
            Path::Helix(h) => h.jet(t),
            Path::Hover(h) => h.jet(t),
            Path::Step(s) => s.jet(t),
        }
    }
}

impl Path {
    /// What [`Path::check`] allows, for error messages.
    pub const ALLOWED: &'static str = "finite; lengths within ±1e6 m, climb rate within ±1e3 m/s, \
         periods and durations >= 1e-3 s, semi-axes >= 0";

    /// Checks the parameters against [`Path::ALLOWED`]: all finite, lengths
    /// within ±1e6 m, speeds within ±1e3 m/s, periods and durations at least
    /// 1 ms, semi-axes ≥ 0. Returns the field's name and value on failure.
    pub fn check(&self) -> Result<(), (&'static str, f64)> {
        const LENGTH: f64 = 1e6;
        let length = |name: &'static str, v: f64| {
            if v.is_finite() && v.abs() <= LENGTH {
                Ok(())
            } else {
                Err((name, v))
            }
        };
        let time = |name: &'static str, v: f64| {
            if v.is_finite() && v >= 1e-3 {
                Ok(())
            } else {
                Err((name, v))
            }
        };
        match self {
            Path::Helix(h) => {
                length("center[0]", h.center[0])?;
                length("center[1]", h.center[1])?;
                for (n, v) in [
                    ("semi_axes[0]", h.semi_axes[0]),
                    ("semi_axes[1]", h.semi_axes[1]),
                ] {
                    if !(v.is_finite() && (0.0..=LENGTH).contains(&v)) {
                        return Err((n, v));
                    }
                }
                time("period", h.period)?;
                if !(h.phase.is_finite() && h.phase.abs() <= LENGTH) {
                    return Err(("phase", h.phase));
                }
                if !(h.climb_rate.is_finite() && h.climb_rate.abs() <= 1e3) {
                    return Err(("climb_rate", h.climb_rate));
                }
                length("start_height", h.start_height)
            }
            Path::Hover(h) => {
                for v in h.position {
                    length("position", v)?;
                }
                Ok(())
            }
            Path::Step(s) => {
                for v in s.from {
                    length("from", v)?;
                }
                for v in s.to {
                    length("to", v)?;
                }
                if !(s.start.is_finite() && s.start.abs() <= LENGTH) {
                    return Err(("start", s.start));
                }
                time("duration", s.duration)
            }
        }
    }
}
