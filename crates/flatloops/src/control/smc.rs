//! Sliding-mode control with a boundary layer for the four-input
//! quadrotor, the controller of the paper's Remark 1, in the same two
//! loops as the other baselines: position → thrust vector, then attitude →
//! torque.
//!
//! ## The law of one channel
//!
//! For a channel `ë = w − ẍ*` driven by its input through the nominal model,
//! with the error `e`, its rate `ė`, a surface slope λ > 0, a switching gain
//! K > 0 and a boundary layer Φ > 0:
//!
//! ```text
//! s = ė + λ e,     w = ẍ* − λ ė − K sat(s/Φ),     sat(y) = min(1, max(−1, y))
//! ```
//!
//! so that, with an exact model, `ṡ = −K sat(s/Φ)`: outside the layer
//! `|s|` falls at the rate K and reaches it in finite time; inside it
//! `ṡ = −(K/Φ) s`; on `s = 0`, `ė = −λ e`. As Φ → 0 the law becomes the
//! discontinuous `−K sgn(s)`, which a sampled controller turns into
//! chattering. [`sliding`] is this law, shared with the paper form
//! ([`paper_smc`](super::paper_smc)).
//!
//! ## Remark 1: inside the layer it is successive loops
//!
//! Inside the layer, `w = ẍ* − (λ + K/Φ) ė − (λK/Φ) e`; the two loops of
//! successive loops (`x₂* = ẋ* − K₁e`, `w = ẋ₂* − K₂(x₂ − x₂*)`,
//! `ẋ₂* = ẍ* − K₁ė` along the model) give `w = ẍ* − (K₁ + K₂) ė − K₁K₂ e`.
//! The two coincide for every state exactly when
//!
//! ```text
//! λ = K₁,     K/Φ = K₂      (and then s = x₂ − x₂*, the second loop's error)
//! ```
//!
//! which the tests check to round-off along flights; outside the layer the
//! two differ by `K₂ s − K sat(s/Φ)`.
//!
//! ## Translational loop
//!
//! Per axis, `e = p − p_r`, `ė = v − ṗ_r`, the thrust acceleration asked for
//! is `a = p̈_r + g e₃ − A(x)/m − λ∘ė − K∘sat(s/Φ)` (the nominal drag is
//! subtracted by
//! [`NominalModel::body_thrust`](super::baseline::NominalModel::body_thrust),
//! which also applies the baselines' tilt and thrust limiting rule);
//! `U1 = m a·R e₃` and the desired attitude R_d comes from `a/|a|` and ψ_r,
//! as for the other baselines.
//!
//! ## Rotational loop
//!
//! Body frame, on the error quaternion of [`AttitudeError`] (ε, with η ≥ 0)
//! and the rate error `ω_e = ω − w_d`: the surface is `s = ω_e + λ ε` and
//!
//! ```text
//! τ = ω × Jω + J (ẇ_d − λ ε̇ − K∘sat(s/Φ))     ⇒  ṡ = −K∘sat(s/Φ)
//! ```
//!
//! with ε̇ exact along the measured state. On `s = 0`,
//! `ε̇ = −½λ(η ε + ε × ε) = −½λη ε`: the attitude error decays. Inside
//! the layer this is backstepping's torque without its cross term `−Jε`
//! ([`backstepping`](super::backstepping), with K₃ = λ, K₄ = K/Φ), i.e.
//! successive loops on the quaternion error; a test checks that identity.
//!
//! ## Default settings
//!
//! The defaults are the successive-loops defaults mapped through Remark 1
//! (chosen here, for both presets, as the flatness defaults are): position
//! λ = K₁ = 2 1/s, Φ = 1 m/s, K = K₂Φ = 4 m/s² (a switching authority of
//! 0.4 g, above the accelerations the default disturbances cause);
//! attitude λ = 2·10 1/s (ε is half the angle, so the slope of the angle is
//! the flatness K_attitude = 10 1/s), Φ = 1 rad/s, K = K_rate·Φ = 20 rad/s².
//!
//! A non-finite state or reference gives the clamped thrust with zero torque,
//! reported as [`Fallback::NonFinite`](super::flight::Fallback::NonFinite).

use super::baseline::{nominal_model_controller, nominal_model_methods, AttitudeError};
use super::flight::{Command, FlatReference, FlightController, RigidState};
use super::registry::Controller;
use super::settings::{controller_settings, nominal_defaults};
use crate::params::Vehicle;
use nalgebra::{SVector, Vector3};

/// `sat(y) = min(1, max(−1, y))`.
#[inline]
pub fn sat(y: f64) -> f64 {
    y.clamp(-1.0, 1.0)
}

/// The correction of the boundary-layer law per channel (module doc):
/// `s = ė + λe`, and `−λ∘ė − K∘sat(s/Φ)`; the second value is the surface
/// s, the third whether any channel was outside its layer (|s| > Φ).
#[inline]
pub fn sliding<const N: usize>(
    e: &SVector<f64, N>,
    e_dot: &SVector<f64, N>,
    lambda: &SVector<f64, N>,
    k: &SVector<f64, N>,
    phi: &SVector<f64, N>,
) -> (SVector<f64, N>, SVector<f64, N>, bool) {
    let s = e_dot + lambda.component_mul(e);
    let (switching, outside) = switching(&s, k, phi);
    (-lambda.component_mul(e_dot) - switching, s, outside)
}

/// The switching term `K∘sat(s/Φ)` of a surface `s` per channel, and
/// whether any channel was outside its layer (|s| > Φ).
///
/// ```
/// use flatloops::control::smc::switching;
/// use nalgebra::Vector2;
/// let (k, phi) = (Vector2::new(4.0, 1.0), Vector2::new(1.0, 2.0));
/// let (w, outside) = switching(&Vector2::new(0.5, -3.0), &k, &phi);
/// assert_eq!((w, outside), (Vector2::new(2.0, -1.0), true));
/// assert!(!switching(&Vector2::new(0.5, 1.0), &k, &phi).1);
/// ```
#[inline]
pub fn switching<const N: usize>(
    s: &SVector<f64, N>,
    k: &SVector<f64, N>,
    phi: &SVector<f64, N>,
) -> (SVector<f64, N>, bool) {
    let mut outside = false;
    let w = SVector::from_fn(|i, _| {
        let y = s[i] / phi[i];
        outside |= y.abs() > 1.0;
        k[i] * sat(y)
    });
    (w, outside)
}

controller_settings! {
    /// Surface slopes, switching gains and boundary layers of [`SmcController`].
    pub struct SmcSettings {
        /// Position surface slope λ per axis \[1/s\], > 0.
        lambda_position: [f64; 3] = each positive,
        /// Position switching gain K per axis \[m/s²\], > 0.
        k_position: [f64; 3] = each positive,
        /// Position boundary layer Φ per axis \[m/s\], > 0.
        phi_position: [f64; 3] = each positive,
        /// Attitude surface slope λ per body axis \[1/s\], > 0.
        lambda_attitude: [f64; 3] = each positive,
        /// Attitude switching gain K per body axis \[rad/s²\], > 0.
        k_attitude: [f64; 3] = each positive,
        /// Attitude boundary layer Φ per body axis \[rad/s\], > 0.
        phi_attitude: [f64; 3] = each positive,
        ..nominal_model
    }
}

impl SmcSettings {
    /// The defaults of the module doc (the same for every vehicle).
    pub fn for_vehicle(_vehicle: &Vehicle) -> Self {
        nominal_defaults!(Self {
            lambda_position: [2.0; 3],
            k_position: [4.0; 3],
            phi_position: [1.0; 3],
            lambda_attitude: [20.0; 3],
            k_attitude: [20.0; 3],
            phi_attitude: [1.0; 3],
        })
    }
}

/// What one step of [`SmcController`] computed besides the command.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct SmcOutput {
    /// The command.
    pub command: Command,
    /// The thrust acceleration asked for, before drag compensation and
    /// limits: `p̈_r + g e₃ − λ∘ė − K∘sat(s/Φ)` \[m/s²\].
    pub accel_request: Vector3<f64>,
    /// The translational surface s \[m/s\].
    pub s_position: Vector3<f64>,
    /// The rotational surface s \[rad/s\].
    pub s_attitude: Vector3<f64>,
    /// Whether a translational channel was outside its layer.
    pub outside_position: bool,
    /// Whether a rotational channel was outside its layer.
    pub outside_attitude: bool,
    /// The attitude error's vector part ε \[–\].
    pub eps: Vector3<f64>,
}

nominal_model_controller! {
    /// Sliding-mode controller with a boundary layer (module doc).
    pub struct SmcController(SmcSettings) {
        last: SmcOutput,
    }
}

impl SmcController {
    /// What the last [`FlightController::control`] call computed.
    pub fn last(&self) -> &SmcOutput {
        &self.last
    }

    /// One evaluation of the law (no internal state).
    pub fn evaluate(&self, x: &RigidState, r: &FlatReference) -> SmcOutput {
        let g = self.model.vehicle.gravity;
        let p = &r.position.d;
        let v3 = Vector3::from;
        let s = &self.s;

        // Translational loop.
        let (w, s_position, outside_position) = sliding(
            &(x.position - p[0]),
            &(x.velocity - p[1]),
            &v3(s.lambda_position),
            &v3(s.k_position),
            &v3(s.phi_position),
        );
        let accel_request = p[2] + Vector3::new(0.0, 0.0, g) + w;

        // Rotational loop, ε̇ playing ė and ω_e playing the rate error.
        let sp = self.model.setpoint(accel_request, x, r);
        let err = AttitudeError::new(x, &sp);
        let lambda = v3(s.lambda_attitude);
        let s_attitude = err.omega_e + lambda.component_mul(&err.eps);
        let (switching, outside_attitude) =
            switching(&s_attitude, &v3(s.k_attitude), &v3(s.phi_attitude));
        let torque = self.model.torque(
            x,
            err.w_d_dot - lambda.component_mul(&err.eps_dot) - switching,
        );
        SmcOutput {
            command: sp.command(torque),
            accel_request,
            s_position,
            s_attitude,
            outside_position,
            outside_attitude,
            eps: err.eps,
        }
    }
}

impl FlightController for SmcController {
    fn name(&self) -> &'static str {
        Self::NAME
    }

    nominal_model_methods!(last);

    fn control(&mut self, _t: f64, _dt: f64, x: &RigidState, r: &FlatReference) -> Command {
        self.last = self.evaluate(x, r);
        self.last.command
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Inside the layer the law is the two-loop law with λ = K₁, K/Φ = K₂;
    /// outside it the correction is bounded by λ|ė| + K.
    #[test]
    fn channel_law() {
        let (l, k, phi) = (
            SVector::<f64, 2>::new(2.0, 3.0),
            SVector::<f64, 2>::new(4.0, 1.5),
            SVector::<f64, 2>::new(1.0, 0.5),
        );
        let e = SVector::<f64, 2>::new(0.1, -0.05);
        let ed = SVector::<f64, 2>::new(-0.2, 0.1);
        let (w, s, out) = sliding(&e, &ed, &l, &k, &phi);
        assert!(!out);
        for i in 0..2 {
            let k2 = k[i] / phi[i];
            let loops = -(l[i] + k2) * ed[i] - l[i] * k2 * e[i];
            assert!((w[i] - loops).abs() < 1e-15, "{i}: {} {loops}", w[i]);
            assert_eq!(s[i], ed[i] + l[i] * e[i]);
        }
        let (w, _, out) = sliding(&(e * 100.0), &ed, &l, &k, &phi);
        assert!(out);
        assert_eq!(w[0], -l[0] * ed[0] - k[0]);
        assert_eq!(w[1], -l[1] * ed[1] + k[1]);
    }

    #[test]
    fn settings_are_validated() {
        let ok = SmcSettings::default();
        assert!(ok.validate().is_ok());
        let bad = SmcSettings {
            phi_attitude: [1.0, 0.0, 1.0],
            ..ok
        };
        assert_eq!(bad.validate().unwrap_err().field, "phi_attitude[1]");
    }
}
