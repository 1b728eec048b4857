//! Settings of the realizable successive-loops controller, and its entry in
//! the controller registry.

use super::FlatnessController;
use crate::control::registry::Controller;
use crate::control::settings::{each3, field3, inherent_settings, positive, FlightLimits};
use crate::params::{DragModel, Vehicle};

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
    /// How η̇_d and η̈_d are obtained.
    pub derivatives: DerivativeMode,
    /// Largest tilt of the body z axis from vertical \[rad\] and the thrust
    /// bounds as multiples of the controller's nominal weight m·g \[–\].
    pub limits: FlightLimits,
}

impl FlatnessSettings {
    /// Defaults for `vehicle`: K_position = 2, K_velocity = 4, K_attitude = 10,
    /// K_rate = 20 (all 1/s, every axis), exact derivatives, tilt_max = 45°,
    /// thrust in `[0.1, 2]·m·g` ([`FlightLimits::DEFAULT`]). Being relative
    /// to the weight, they are the same for every vehicle.
    pub fn for_vehicle(_vehicle: &Vehicle) -> Self {
        Self {
            k_position: [2.0; 3],
            k_velocity: [4.0; 3],
            k_attitude: [10.0; 3],
            k_rate: [20.0; 3],
            derivatives: DerivativeMode::Exact,
            limits: FlightLimits::DEFAULT,
        }
    }

    /// Checks every field against its allowed range.
    pub fn validate(&self) -> Result<(), SettingsError> {
        each3(field3!(k_position), self.k_position, positive)?;
        each3(field3!(k_velocity), self.k_velocity, positive)?;
        each3(field3!(k_attitude), self.k_attitude, positive)?;
        each3(field3!(k_rate), self.k_rate, positive)?;
        self.limits.validate()
    }
}

impl Default for FlatnessSettings {
    fn default() -> Self {
        Self::for_vehicle(&Vehicle::paper())
    }
}

inherent_settings!(FlatnessSettings);

impl Controller for FlatnessController {
    const NAME: &'static str = "flatness";
    type Settings = FlatnessSettings;

    fn from_settings(
        vehicle: Vehicle,
        drag: DragModel,
        settings: FlatnessSettings,
    ) -> Result<Self, SettingsError> {
        Self::new(vehicle, drag, settings)
    }

    fn settings(&self) -> &FlatnessSettings {
        self.settings()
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
        ];
        let fields = [
            "k_rate[1]",
            "limits.tilt_max",
            "limits.thrust_min_ratio",
            "limits.thrust_max_ratio",
        ];
        for (s, f) in bad.iter().zip(fields) {
            assert_eq!(s.validate().unwrap_err().field, f);
        }
    }
}
