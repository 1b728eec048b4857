//! Geometric tracking control on SE(3): T. Lee, M. Leok, N. H. McClamroch,
//! "Geometric tracking control of a quadrotor UAV on SE(3)", IEEE CDC 2010,
//! with the feed-forward body rate taken from the reference's jerk and
//! snap, as RotorPy (`rotorpy/controllers/quadrotor_control.py`, `SE3Control`)
//! and the Crazyflie firmware (`src/modules/src/controller/controller_lee.c`)
//! fly it.
//!
//! ## Law
//!
//! Frames: inertial z up (e3), `R` body → inertial, Ω in the body frame.
//! With `e_p = p − p_r`, `e_v = v − ṗ_r` and the controller's nominal model
//! (mass m, inertia J, optional drag acceleration `A/m`):
//!
//! ```text
//! a_c  = −k_p∘e_p − k_v∘e_v + p̈_r + g e3 − A(x)/m      (limited: baseline rule)
//! U1   = m a_c · R e3                                  (clamped to the thrust limits)
//! b3c  = a_c/|a_c|,  R_c = [b2c × b3c, b2c, b3c],  b2c ∝ b3c × [cos ψ_r, sin ψ_r, 0]
//! e_R  = ½ vee(R_cᵀR − RᵀR_c),   e_Ω = Ω − RᵀR_c Ω_d
//! τ    = J(−k_R∘e_R − k_Ω∘e_Ω) + Ω × JΩ − J(Ω̂ RᵀR_c Ω_d − RᵀR_c Ω̇_d)
//! ```
//!
//! Lee's gains multiply forces and torques; here they are per unit mass and
//! per unit inertia (RotorPy's convention), so `k_p` is in 1/s², `k_R` in 1/s².
//! Ω_d and Ω̇_d are the body rate and angular acceleration of the
//! reference's own attitude R_r (from `p⃛_r`, `p⁗_r` and the yaw
//! derivatives, see [`attitude_feed_forward`](super::baseline::attitude_feed_forward)); this is exact when the
//! vehicle is on the reference and a feed-forward otherwise.
//!
//! ## Default gains
//!
//! | vehicle | k_p (x, y, z) | k_v (x, y, z) | k_R | k_Ω | source |
//! |---|---|---|---|---|---|
//! | Crazyflie ([`Preset::Crazyflie`]) | 6.5, 6.5, 15 | 4, 4, 9 | 310 | 57 | RotorPy 3.0.0's Crazyflie (below) |
//! | paper 40 kg ([`Preset::Paper`]) | 4, 4, 6 | 4, 4, 5 | 100 | 20 | chosen here: attitude ω_n = 10 rad/s, ζ = 1, keeping torques inside a thrust-to-weight-2 vehicle's authority |
//!
//! The Crazyflie row is RotorPy 3.0.0 (the release on PyPI,
//! `rotorpy/controllers/quadrotor_control.py`, `SE3Control.__init__`):
//! `kp_pos = [6.5, 6.5, 15]`, `kd_pos = [4.0, 4.0, 9]` for every vehicle, and
//! `kp_att = quad_params.get("kp_att", 310)`, `kd_att = quad_params.get("kd_att", 57.0)`,
//! which `rotorpy/vehicles/crazyflie_params.py` sets to 310 and 57.0. The
//! attitude gains k_R = 544, k_Ω = 46.64 are what RotorPy 2.x hard-coded in
//! `SE3Control` for every vehicle, and what 3.0.0 keeps for its Hummingbird
//! (`hummingbird_params.py`); they are not its Crazyflie's. Linearised, the
//! attitude error obeys `s² + k_Ω s + k_R`: poles at −5.9 and −51.1 rad/s
//! for the Crazyflie row (ω_n = 17.6 rad/s, ζ = 1.6). Both rows fly the
//! presets through their rotors with and without motor lag, the Crazyflie
//! also behind RotorPy's 72 ms (`tau_m = 0.072`), in
//! `flatloops-sim/tests/motor_lag.rs`.
//!
//! [`Se3Settings::for_vehicle`] picks the row of the preset nearest to the
//! vehicle ([`Preset::nearest`]). The drag model is the controller's model
//! of the vehicle, given to [`Se3Controller::new`] with it;
//! [`Se3Settings::compensate_drag`] `= false` turns the compensation off, as
//! in Lee et al.
//!
//! A non-finite state or reference gives the clamped thrust with zero torque,
//! reported as [`Fallback::NonFinite`](super::flight::Fallback::NonFinite).

use super::baseline::{nominal_model_controller, nominal_model_methods, vee};
use super::flight::{Command, FlatReference, FlightController, RigidState};
use super::registry::Controller;
use super::settings::{controller_settings, nominal_defaults};
use crate::params::{Preset, Vehicle};
use nalgebra::Vector3;

controller_settings! {
    /// Gains and limits of [`Se3Controller`].
    pub struct Se3Settings {
        /// Position gain k_p per axis \[1/s²\], > 0.
        kp: [f64; 3] = each positive,
        /// Velocity gain k_v per axis \[1/s\], > 0.
        kv: [f64; 3] = each positive,
        /// Attitude gain k_R per body axis \[1/s²\], > 0.
        kr: [f64; 3] = each positive,
        /// Rate gain k_Ω per body axis \[1/s\], > 0.
        kw: [f64; 3] = each positive,
        ..nominal_model
    }
}

impl Se3Settings {
    /// The gains of the module doc's table for the preset nearest to
    /// `vehicle` ([`Preset::nearest`]).
    pub fn for_vehicle(vehicle: &Vehicle) -> Self {
        let (kp, kv, kr, kw) = match Preset::nearest(vehicle) {
            Preset::Paper => ([4.0, 4.0, 6.0], [4.0, 4.0, 5.0], 100.0, 20.0),
            // RotorPy 3.0.0's SE3Control with its Crazyflie parameters.
            Preset::Crazyflie => ([6.5, 6.5, 15.0], [4.0, 4.0, 9.0], 310.0, 57.0),
        };
        nominal_defaults!(Self {
            kp,
            kv,
            kr: [kr; 3],
            kw: [kw; 3],
        })
    }
}

nominal_model_controller! {
    /// Lee–Leok–McClamroch geometric controller (module doc).
    pub struct Se3Controller(Se3Settings) {}
}

impl FlightController for Se3Controller {
    fn name(&self) -> &'static str {
        Self::NAME
    }

    nominal_model_methods!();

    fn control(&mut self, _t: f64, _dt: f64, x: &RigidState, r: &FlatReference) -> Command {
        let g = self.model.vehicle.gravity;
        let p = &r.position.d;
        let e_p = x.position - p[0];
        let e_v = x.velocity - p[1];
        let kp = Vector3::from(self.s.kp);
        let kv = Vector3::from(self.s.kv);
        let a = -kp.component_mul(&e_p) - kv.component_mul(&e_v) + p[2] + Vector3::new(0.0, 0.0, g);
        let sp = self.model.setpoint(a, x, r);
        let (rot, rc) = (&sp.thrust.rotation, &sp.rotation);
        let e_r = vee(&(rc.transpose() * rot - rot.transpose() * rc)) * 0.5;
        let e_w = x.omega - sp.omega;
        let kr = Vector3::from(self.s.kr);
        let kw = Vector3::from(self.s.kw);
        let jw = self.model.j * x.omega;
        let torque = self.model.j * (-kr.component_mul(&e_r) - kw.component_mul(&e_w))
            + x.omega.cross(&jw)
            - self.model.j * (x.omega.cross(&sp.omega) - sp.omega_dot)
            - self.model.torque_estimate();
        sp.command(torque)
    }
}
