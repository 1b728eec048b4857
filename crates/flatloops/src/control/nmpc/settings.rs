//! The NMPC controller's settings: horizon, weights, rotor box, solver.

use super::MAX_HORIZON;
use crate::control::settings::{
    each3, field3, non_negative, positive, FlightLimits, Settings, SettingsError,
};
use crate::params::{Preset, Vehicle};
use crate::quadrotor::mixer::Airframe;

/// Horizon, weights, rotor box and solver settings of [`NmpcController`](super::NmpcController).
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields, default))]
pub struct NmpcSettings {
    /// Solve period and prediction step h \[s\], in (0, 0.1].
    pub period: f64,
    /// Horizon N \[steps\], 1 … [`MAX_HORIZON`].
    pub horizon: usize,
    /// Position weight per axis \[1/m²\], ≥ 0.
    pub w_position: [f64; 3],
    /// Velocity weight per axis \[s²/m²\], ≥ 0.
    pub w_velocity: [f64; 3],
    /// Thrust-direction weight on |b₃ − b₃,r|² \[–\], ≥ 0.
    pub w_tilt: f64,
    /// Heading weight on (b₁·n_r)² \[–\], ≥ 0.
    pub w_heading: f64,
    /// Body-rate weight per axis \[s²/rad²\], ≥ 0.
    pub w_rate: [f64; 3],
    /// Input weight on |z − z_r|² (z in hover shares) \[–\], > 0.
    pub w_input: f64,
    /// Factor on the last stage's ℓ \[–\], ≥ 0.
    pub terminal: f64,
    /// Weight of the tilt-limit penalty \[–\], ≥ 0.
    pub w_tilt_limit: f64,
    /// The limits, as for every controller: `tilt_max` \[rad\] is a soft
    /// constraint, `w_tilt_limit·max(0, cos tilt_max − b₃·e₃)²` in ℓ;
    /// `thrust_min_ratio` and `thrust_max_ratio` bound each rotor's thrust in
    /// multiples of its share of the weight m·g/4 (so the collective thrust
    /// in multiples of m·g when all four are equal), the box of the problem.
    pub limits: FlightLimits,
    /// Whether a solve starts from the last plan, shifted \[–\].
    pub warm_start: bool,
    /// PANOC's tolerance on ‖γ·FPR‖ \[–\], > 0.
    pub tolerance: f64,
    /// PANOC's iteration limit, ≥ 1.
    pub max_iterations: usize,
    /// L-BFGS memory, ≥ 1.
    pub lbfgs_memory: usize,
}

impl Default for NmpcSettings {
    fn default() -> Self {
        Self::for_vehicle(&Vehicle::paper())
    }
}

impl NmpcSettings {
    /// The airframe of the preset nearest to `vehicle`.
    pub(super) fn airframe(vehicle: &Vehicle) -> Airframe {
        match Preset::nearest(vehicle) {
            Preset::Paper => Airframe::paper(),
            Preset::Crazyflie => Airframe::crazyflie(),
        }
    }
}

impl Settings for NmpcSettings {
    /// The defaults of the module doc.
    fn for_vehicle(vehicle: &Vehicle) -> Self {
        let a = Self::airframe(vehicle);
        let share = 0.25 * vehicle.mass * vehicle.gravity;
        Self {
            period: 0.02,
            horizon: 20,
            w_position: [20.0; 3],
            w_velocity: [2.0; 3],
            w_tilt: 1.0,
            w_heading: 1.0,
            w_rate: [0.01; 3],
            w_input: 0.1,
            terminal: 10.0,
            w_tilt_limit: 1e4,
            limits: FlightLimits {
                tilt_max: core::f64::consts::FRAC_PI_4,
                thrust_min_ratio: (a.thrust_min / share).max(0.05),
                thrust_max_ratio: 0.98 * a.thrust_max / share,
            },
            warm_start: true,
            tolerance: 1e-3,
            max_iterations: 300,
            lbfgs_memory: 10,
        }
    }

    fn validate(&self) -> Result<(), SettingsError> {
        if !(self.period > 0.0 && self.period <= 0.1) {
            return Err(SettingsError::new("period", self.period, "in (0, 0.1] s"));
        }
        if !(1..=MAX_HORIZON).contains(&self.horizon) {
            return Err(SettingsError::new(
                "horizon",
                self.horizon as f64,
                "1 ..= 64 steps",
            ));
        }
        each3(field3!(w_position), self.w_position, non_negative)?;
        each3(field3!(w_velocity), self.w_velocity, non_negative)?;
        non_negative("w_tilt", self.w_tilt)?;
        non_negative("w_heading", self.w_heading)?;
        each3(field3!(w_rate), self.w_rate, non_negative)?;
        positive("w_input", self.w_input)?;
        non_negative("terminal", self.terminal)?;
        non_negative("w_tilt_limit", self.w_tilt_limit)?;
        self.limits.validate()?;
        positive("tolerance", self.tolerance)?;
        if self.max_iterations == 0 {
            return Err(SettingsError::new("max_iterations", 0.0, ">= 1"));
        }
        if self.lbfgs_memory == 0 {
            return Err(SettingsError::new("lbfgs_memory", 0.0, ">= 1"));
        }
        Ok(())
    }
}
