//! Settings of the realizable successive-loops controller.

use crate::control::settings::{controller_settings, each3, non_negative, positive, FlightLimits};
use crate::params::Vehicle;

pub use crate::control::settings::SettingsError;

/// Where the attitude chain's η̇_d, η̈_d come from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(rename_all = "snake_case"))]
pub enum DerivativeMode {
    /// Along the current state, from the model's acceleration and jerk.
    #[default]
    Exact,
    /// From the reference's jerk and snap only.
    FeedForward,
}

/// Rejection of what the model leaves out: both options are off by
/// default, so that the paper's controller is flown unchanged.
///
/// * `compensate` — the force and torque disturbances handed to the
///   controller by [`FlightController::set_disturbance`](crate::control::FlightController::set_disturbance)
///   enter the inversion: the translational chain's drift becomes
///   `(A + F̂)/m` (F̂ inertial, N), so v* is computed against model + estimate,
///   and the body torque is `τ_B = W⁻ᵀτ_η − τ̂` (τ̂ body, N·m).
/// * `k_integral` — the gain K₀ \[1/s\] of an augmented first block
///   `ξ̇ = p − p_r` (the integral of the position error) ahead of the
///   position block, whose virtual control shifts the position setpoint to
///   `p* = p_r − K₀ξ`; zero on every axis turns the block off. ξ is clamped
///   to `±integral_limit` on each axis (anti-windup) and cleared by
///   [`FlightController::reset`](crate::control::FlightController::reset).
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields, default))]
pub struct Rejection {
    /// Use the disturbance estimate in the inversion.
    pub compensate: bool,
    /// K₀ of the integral block \[1/s\], each ≥ 0; all zero = no integral action.
    pub k_integral: [f64; 3],
    /// Bound on each component of ξ = ∫(p − p_r) dt \[m·s\], > 0.
    pub integral_limit: f64,
}

impl Rejection {
    /// Both options off; `integral_limit` = 1 m·s.
    pub const OFF: Self = Self {
        compensate: false,
        k_integral: [0.0; 3],
        integral_limit: 1.0,
    };

    /// Whether the integral block is on (any K₀ > 0).
    pub fn integral(&self) -> bool {
        self.k_integral.iter().any(|&k| k > 0.0)
    }

    /// Checks every field against its allowed range.
    pub fn validate(&self) -> Result<(), SettingsError> {
        const NAMES: [&str; 3] = [
            "rejection.k_integral[0]",
            "rejection.k_integral[1]",
            "rejection.k_integral[2]",
        ];
        each3(NAMES, self.k_integral, non_negative)?;
        if self.integral() && self.k_integral.contains(&0.0) {
            let i = self.k_integral.iter().position(|&k| k == 0.0).unwrap_or(0);
            return Err(SettingsError::new(
                NAMES[i],
                0.0,
                "> 0 on every axis when any axis has integral action",
            ));
        }
        positive("rejection.integral_limit", self.integral_limit)
    }
}

impl Default for Rejection {
    fn default() -> Self {
        Self::OFF
    }
}

controller_settings! {
    /// Settings of the [`FlatnessController`](super::FlatnessController): the documented defaults of
    /// [`FlatnessSettings::for_vehicle`], checked by [`FlatnessSettings::validate`].
    pub struct FlatnessSettings {
        /// K₁ of the translational chain (position) \[1/s\], each > 0.
        k_position: [f64; 3] = each positive,
        /// K₂ of the translational chain (velocity) \[1/s\], each > 0.
        k_velocity: [f64; 3] = each positive,
        /// K₁ of the rotational chain (Euler angles) \[1/s\], each > 0.
        k_attitude: [f64; 3] = each positive,
        /// K₂ of the rotational chain (Euler-angle rates) \[1/s\], each > 0.
        k_rate: [f64; 3] = each positive,
        /// How η̇_d and η̈_d are obtained.
        derivatives: DerivativeMode,
        /// Largest tilt of the body z axis from vertical \[rad\] and the thrust
        /// bounds as multiples of the controller's nominal weight m·g \[–\].
        limits: FlightLimits = validate,
        /// Disturbance compensation and integral action ([`Rejection`]), off by default.
        rejection: Rejection = validate,
    }
}

impl FlatnessSettings {
    /// Defaults for `vehicle`: K_position = 2, K_velocity = 4, K_attitude = 10,
    /// K_rate = 20 (all 1/s, every axis), exact derivatives, tilt_max = 45°,
    /// thrust in `[0.1, 2]·m·g` ([`FlightLimits::DEFAULT`]), no disturbance
    /// compensation and no integral action ([`Rejection::OFF`]). Being relative
    /// to the weight, they are the same for every vehicle.
    pub fn for_vehicle(_vehicle: &Vehicle) -> Self {
        Self {
            k_position: [2.0; 3],
            k_velocity: [4.0; 3],
            k_attitude: [10.0; 3],
            k_rate: [20.0; 3],
            derivatives: DerivativeMode::Exact,
            limits: FlightLimits::DEFAULT,
            rejection: Rejection::OFF,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use core::f64::consts::FRAC_PI_2;

    #[test]
    fn settings_are_validated() {
        let ok = FlatnessSettings::default();
        assert!(ok.validate().is_ok());
        let limits = |l: FlightLimits| FlatnessSettings { limits: l, ..ok };
        let bad = [
            FlatnessSettings {
                k_rate: [1.0, 0.0, 1.0],
                ..ok
            },
            limits(FlightLimits {
                tilt_max: FRAC_PI_2,
                ..ok.limits
            }),
            limits(FlightLimits {
                thrust_min_ratio: -1.0,
                ..ok.limits
            }),
            limits(FlightLimits {
                thrust_max_ratio: 1.0,
                ..ok.limits
            }),
            FlatnessSettings {
                rejection: Rejection {
                    k_integral: [1.0, f64::NAN, 1.0],
                    ..Rejection::OFF
                },
                ..ok
            },
            FlatnessSettings {
                rejection: Rejection {
                    k_integral: [1.0, 1.0, 0.0],
                    ..Rejection::OFF
                },
                ..ok
            },
            FlatnessSettings {
                rejection: Rejection {
                    integral_limit: 0.0,
                    ..Rejection::OFF
                },
                ..ok
            },
        ];
        let fields = [
            "k_rate[1]",
            "limits.tilt_max",
            "limits.thrust_min_ratio",
            "limits.thrust_max_ratio",
            "rejection.k_integral[1]",
            "rejection.k_integral[2]",
            "rejection.integral_limit",
        ];
        for (s, f) in bad.iter().zip(fields) {
            assert_eq!(s.validate().unwrap_err().field, f);
        }
    }
}
