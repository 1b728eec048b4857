//! Settings of the realizable successive-loops controller.

use crate::params::Vehicle;
use core::f64::consts::FRAC_PI_2;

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

/// Settings of the [`FlatnessController`]: the documented defaults of
/// [`FlatnessSettings::for_vehicle`], checked by [`FlatnessSettings::validate`].
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields, default))]
pub struct FlatnessSettings {
    /// K₁ of the translational chain (position) \[1/s\], each > 0.
    pub k_position: [f64; 3],
    /// K₂ of the translational chain (velocity) \[1/s\], each > 0.
    pub k_velocity: [f64; 3],
    /// K₁ of the rotational chain (Euler angles) \[1/s\], each > 0.
    pub k_attitude: [f64; 3],
    /// K₂ of the rotational chain (Euler-angle rates) \[1/s\], each > 0.
    pub k_rate: [f64; 3],
    /// Largest tilt of the body z axis from vertical \[rad\], in (0, π/2).
    pub tilt_max: f64,
    /// Least collective thrust \[N\], ≥ 0.
    pub thrust_min: f64,
    /// Most collective thrust \[N\], > `thrust_min`.
    pub thrust_max: f64,
    /// How η̇_d and η̈_d are obtained.
    pub derivatives: DerivativeMode,
}

impl FlatnessSettings {
    /// Defaults for `vehicle`: K_position = 2, K_velocity = 4, K_attitude = 10,
    /// K_rate = 20 (all 1/s, every axis), tilt_max = 45°, thrust in
    /// `[0.1, 2]·m·g`, exact derivatives.
    pub fn for_vehicle(vehicle: &Vehicle) -> Self {
        let w = vehicle.mass * vehicle.gravity;
        Self {
            k_position: [2.0; 3],
            k_velocity: [4.0; 3],
            k_attitude: [10.0; 3],
            k_rate: [20.0; 3],
            tilt_max: core::f64::consts::FRAC_PI_4,
            thrust_min: 0.1 * w,
            thrust_max: 2.0 * w,
            derivatives: DerivativeMode::Exact,
        }
    }

    /// Checks every field against its allowed range.
    pub fn validate(&self) -> Result<(), SettingsError> {
        const GAIN: &str = "finite and > 0";
        let names: [(&[f64; 3], [&'static str; 3]); 4] = [
            (
                &self.k_position,
                ["k_position[0]", "k_position[1]", "k_position[2]"],
            ),
            (
                &self.k_velocity,
                ["k_velocity[0]", "k_velocity[1]", "k_velocity[2]"],
            ),
            (
                &self.k_attitude,
                ["k_attitude[0]", "k_attitude[1]", "k_attitude[2]"],
            ),
            (&self.k_rate, ["k_rate[0]", "k_rate[1]", "k_rate[2]"]),
        ];
        for (k, n) in names {
            for i in 0..3 {
                if !(k[i].is_finite() && k[i] > 0.0) {
                    return Err(SettingsError::new(n[i], k[i], GAIN));
                }
            }
        }
        if !(self.tilt_max > 0.0 && self.tilt_max < FRAC_PI_2) {
            return Err(SettingsError::new(
                "tilt_max",
                self.tilt_max,
                "in (0, pi/2) rad",
            ));
        }
        if !(self.thrust_min.is_finite() && self.thrust_min >= 0.0) {
            return Err(SettingsError::new(
                "thrust_min",
                self.thrust_min,
                "finite and >= 0",
            ));
        }
        if !(self.thrust_max.is_finite() && self.thrust_max > self.thrust_min) {
            return Err(SettingsError::new(
                "thrust_max",
                self.thrust_max,
                "finite and > thrust_min",
            ));
        }
        Ok(())
    }
}

impl Default for FlatnessSettings {
    fn default() -> Self {
        Self::for_vehicle(&Vehicle::paper())
    }
}

/// A setting (or vehicle parameter) outside its allowed range.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
#[error("`{field}` = {value} is out of range (allowed: {allowed})")]
pub struct SettingsError {
    /// The field's name.
    pub field: &'static str,
    /// Its value.
    pub value: f64,
    /// The allowed range, in words.
    pub allowed: &'static str,
}

impl SettingsError {
    pub(crate) const fn new(field: &'static str, value: f64, allowed: &'static str) -> Self {
        Self {
            field,
            value,
            allowed,
        }
    }
}
