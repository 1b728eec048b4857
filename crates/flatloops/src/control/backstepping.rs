//! Backstepping for the four-input quadrotor: the classic recursive design
//! (Krstić, Kanellakopoulos, Kokotović 1995; for quadrotors e.g. Bouabdallah
//! and Siegwart 2005), position → velocity → thrust vector, then attitude →
//! body rate → torque, each virtual control derived from a Lyapunov function
//! that includes the cross terms (the paper's Remark 4 says successive loops
//! replaces this design; this is the design, so the two can be measured).
//!
//! ## Translational part
//!
//! Frames: inertial z up (e3). With the nominal model
//! `v̇ = a_T − g e3 + A(x)/m`, where `a_T = U1 R e3/m` is the thrust
//! acceleration:
//!
//! ```text
//! e1 = p − p_r                       V1 = ½|e1|²
//! α1 = ṗ_r − K1 e1                   (virtual velocity)   ⇒ ė1 = −K1 e1 + e2
//! e2 = v − α1,  α̇1 = p̈_r − K1 (v − ṗ_r)                  V2 = V1 + ½|e2|²
//! a_T = g e3 − A(x)/m + α̇1 − e1 − K2 e2                  ⇒ ė2 = −e1 − K2 e2
//! V̇2 = −e1ᵀK1e1 − e2ᵀK2e2
//! ```
//!
//! The `− e1` term cancels the cross term `e1ᵀe2` of `V̇1`: this is what
//! distinguishes backstepping from successive loops, whose second loop
//! omits it. `a_T` is limited by the baseline rule (tilt, thrust bounds),
//! `U1 = m a_T·R e3` and the attitude setpoint is `R_d` from `a_T/|a_T|`
//! and ψ_r.
//!
//! ## Rotational part
//!
//! Body frame. `q_e = q_d⁻¹ ⊗ q` = (η, ε) with the sign chosen so η ≥ 0
//! (shortest rotation), `ω_e = ω − w_d`, `w_d = RᵀR_d Ω_d`; then
//! `ε̇ = ½(η ω_e + ε × ω_e)`, `V3 = 2(1 − η)`, `V̇3 = εᵀω_e`:
//!
//! ```text
//! α3 = w_d − K3 ε                    (virtual body rate)   ⇒ V̇3 = −εᵀK3ε + εᵀe4
//! e4 = ω − α3                                             V4 = V3 + ½|e4|²
//! α̇3 = −ω_e × w_d + RᵀR_d Ω̇_d − K3 ε̇          (exact, along the measured state)
//! τ  = ω × Jω + J (α̇3 − ε − K4 e4)                        ⇒ V̇4 = −εᵀK3ε − e4ᵀK4e4
//! ```
//!
//! The setpoint's rate Ω_d and acceleration Ω̇_d are those of the
//! reference's own attitude (from its jerk and snap,
//! [`attitude_feed_forward`](super::baseline::attitude_feed_forward)), the usual hierarchical treatment: exact on
//! the reference, a feed-forward off it. Full backstepping through the
//! thrust direction would need `U̇1` (a dynamic extension); it is not done.
//!
//! ## Default gains (diagonals)
//!
//! | vehicle | K1 | K2 | K3 | K4 |
//! |---|---|---|---|---|
//! | paper 40 kg ([`Preset::Paper`]) | 1.5, 1.5, 2 | 2.5, 2.5, 3 | 16 | 10 |
//! | Crazyflie ([`Preset::Crazyflie`]) | 2, 2, 3 | 2.5, 2.5, 4 | 40 | 25 |
//!
//! Units 1/s. Linearised, the translational error obeys
//! `s² + (k1 + k2)s + k1k2 + 1` and the attitude error
//! `s² + (k3/2 + k4)s + (k3k4 + 1)/2`: natural frequencies ≈ 2 and
//! ≈ 9 rad/s on the paper vehicle (those of the SE(3) row chosen for it),
//! ≈ 2.5 and ≈ 22 rad/s on the Crazyflie (chosen here to match SE(3) with
//! k_R = 544, k_Ω = 46.64, RotorPy 2.x's attitude gains; RotorPy 3.0.0's
//! Crazyflie row, now the SE(3) default, has ω_n = 17.6 rad/s).
//! [`BacksteppingSettings::for_vehicle`] picks the row of the preset nearest
//! to the vehicle ([`Preset::nearest`]); the drag model is the controller's
//! model of the vehicle, given to [`BacksteppingController::new`] with it.
//!
//! A non-finite state or reference gives the clamped thrust with zero torque,
//! reported as [`Fallback::NonFinite`](super::flight::Fallback::NonFinite).

use super::baseline::{nominal_model_controller, nominal_model_methods, AttitudeError};
use super::flight::{Command, FlatReference, FlightController, RigidState};
use super::registry::Controller;
use super::settings::{controller_settings, nominal_defaults};
use crate::params::{Preset, Vehicle};
use nalgebra::Vector3;

controller_settings! {
    /// Gains and limits of [`BacksteppingController`].
    pub struct BacksteppingSettings {
        /// Position gain K1 \[1/s\], > 0.
        k1: [f64; 3] = each positive,
        /// Velocity gain K2 \[1/s\], > 0.
        k2: [f64; 3] = each positive,
        /// Attitude gain K3 \[1/s\], > 0.
        k3: [f64; 3] = each positive,
        /// Body-rate gain K4 \[1/s\], > 0.
        k4: [f64; 3] = each positive,
        ..nominal_model
    }
}

impl BacksteppingSettings {
    /// The gains of the module doc's table for the preset nearest to
    /// `vehicle` ([`Preset::nearest`]).
    pub fn for_vehicle(vehicle: &Vehicle) -> Self {
        let (k1, k2, k3, k4) = match Preset::nearest(vehicle) {
            Preset::Paper => ([1.5, 1.5, 2.0], [2.5, 2.5, 3.0], 16.0, 10.0),
            Preset::Crazyflie => ([2.0, 2.0, 3.0], [2.5, 2.5, 4.0], 40.0, 25.0),
        };
        nominal_defaults!(Self {
            k1,
            k2,
            k3: [k3; 3],
            k4: [k4; 3],
        })
    }
}

nominal_model_controller! {
    /// Recursive backstepping controller (module doc).
    pub struct BacksteppingController(BacksteppingSettings) {}
}

impl BacksteppingController {
    /// The Lyapunov function `V4 = ½|e1|² + ½|e2|² + 2(1 − η) + ½|e4|²` at a
    /// state, with the setpoint this controller would compute there.
    pub fn lyapunov(&self, x: &RigidState, r: &FlatReference) -> f64 {
        let o = self.evaluate(x, r);
        0.5 * (o.e1.norm_squared() + o.e2.norm_squared() + o.e4.norm_squared())
            + 2.0 * (1.0 - o.eta)
    }

    fn evaluate(&self, x: &RigidState, r: &FlatReference) -> Eval {
        let g = self.model.vehicle.gravity;
        let p = &r.position.d;
        let k1 = Vector3::from(self.s.k1);
        let k2 = Vector3::from(self.s.k2);
        let k3 = Vector3::from(self.s.k3);
        let k4 = Vector3::from(self.s.k4);

        // Translational backstepping.
        let e1 = x.position - p[0];
        let alpha1 = p[1] - k1.component_mul(&e1);
        let e2 = x.velocity - alpha1;
        let alpha1_dot = p[2] - k1.component_mul(&(x.velocity - p[1]));
        let a = Vector3::new(0.0, 0.0, g) + alpha1_dot - e1 - k2.component_mul(&e2);

        // Thrust, attitude setpoint with its feed-forward motion, and the error.
        let sp = self.model.setpoint(a, x, r);
        let AttitudeError {
            eta,
            eps,
            eps_dot,
            w_d_dot,
            ..
        } = AttitudeError::new(x, &sp);

        // Rotational backstepping.
        let alpha3 = sp.omega - k3.component_mul(&eps);
        let e4 = x.omega - alpha3;
        let alpha3_dot = w_d_dot - k3.component_mul(&eps_dot);
        let torque = self
            .model
            .torque(x, alpha3_dot - eps - k4.component_mul(&e4));
        Eval {
            command: sp.command(torque),
            e1,
            e2,
            eps,
            eta,
            e4,
        }
    }
}

/// One evaluation: the command and the backstepping errors.
struct Eval {
    command: Command,
    e1: Vector3<f64>,
    e2: Vector3<f64>,
    #[allow(dead_code)]
    eps: Vector3<f64>,
    eta: f64,
    e4: Vector3<f64>,
}

impl FlightController for BacksteppingController {
    fn name(&self) -> &'static str {
        Self::NAME
    }

    nominal_model_methods!();

    fn control(&mut self, _t: f64, _dt: f64, x: &RigidState, r: &FlatReference) -> Command {
        self.evaluate(x, r).command
    }
}
