//! Cascaded PID in the PX4 style (`mc_pos_control` → `mc_att_control` →
//! `mc_rate_control`), in SI units.
//!
//! ## Law
//!
//! Frames: inertial z up (e3), `R` body → inertial, ω in the body frame.
//! Five loops, outermost first:
//!
//! ```text
//! position P      v_sp = ṗ_r + K_pp∘(p_r − p)                clamped to vel_max_xy, vel_max_z
//! velocity PID    e_v  = v_sp − v
//!                 a_sp = p̈_r + K_vp∘e_v + I_v + K_vd∘(p̈_r − v̇̂)
//!                 I_v += K_vi∘e_v·dt   (only while the last command was not limited; |I_v,i| ≤ vel_i_max)
//! thrust vector   a = a_sp + g e3 → limited by the baseline rule (tilt ≤ tilt_max, thrust bounds)
//!                 U1 = m|a|,  R_d = [b1 b2 b3] from b3 = a/|a| and ψ_r
//! attitude P      q_e = q⁻¹ ⊗ q_d,  ω_sp = K_att∘(2 sgn(q_e,w) q_e,xyz) + Rᵀe3·ψ̇_r   clamped to rate_max
//! rate PID        e_ω = ω_sp − ω
//!                 α = K_ωp∘e_ω + I_ω − K_ωd∘ω̇̂,   τ = J α
//!                 I_ω += K_ωi∘e_ω·dt   (|I_ω,i| ≤ rate_i_max)
//! ```
//!
//! `v̇̂`, `ω̇̂` are backward differences of the measured velocity and rate,
//! low-passed at `d_cutoff_hz`. As in PX4 the loops know the hover thrust
//! (here `m g` of the nominal model) but no drag and no gyroscopic term;
//! the velocity loop's D acts on the velocity error rate (with the
//! reference acceleration) so it does not fight the acceleration
//! feed-forward, and PX4's yaw-weighted attitude error is replaced by the
//! plain quaternion error. The rate loop outputs an angular acceleration,
//! scaled by the nominal inertia, so the gains are vehicle-size free.
//!
//! Anti-windup: each integrator is clamped to its bound, and the velocity
//! integrator freezes while the thrust vector is limited (conditional
//! integration).
//!
//! ## Default gains
//!
//! | vehicle | K_pp | K_vp | K_vi | K_vd | K_att | K_ωp | K_ωi | K_ωd |
//! |---|---|---|---|---|---|---|---|---|
//! | paper 40 kg ([`Preset::Paper`]) | 1.5 | 3, 3, 4 | 1, 1, 2 | 0.2, 0.2, 0 | 8, 8, 4 | 30, 30, 15 | 5, 5, 3 | 0.3, 0.3, 0 |
//! | Crazyflie ([`Preset::Crazyflie`]) | 2 | 4, 4, 5 | 2, 2, 3 | 0.2, 0.2, 0 | 10, 10, 5 | 50, 50, 25 | 10, 10, 5 | 0.5, 0.5, 0 |
//!
//! Units: K_pp 1/s, K_vp 1/s, K_vi 1/s², K_vd –, K_att 1/s, K_ωp 1/s,
//! K_ωi 1/s², K_ωd –. The gains are chosen here; their ratios follow PX4's defaults (position ≈ ½
//! velocity bandwidth, attitude ≈ ¼ rate bandwidth); the velocity limits
//! are PX4's `MPC_XY_VEL_MAX` = 12 m/s and 3 m/s vertically; `rate_max`
//! is PX4's 220°/s (roll, pitch) and 200°/s (yaw) on the paper vehicle and
//! 600/300°/s on the Crazyflie. [`PidSettings::for_vehicle`] picks the row
//! of the preset nearest to the vehicle ([`Preset::nearest`]).
//!
//! Continuous-time rule: a call with `dt = 0` (the inner stages of a
//! continuous-time flight) integrates nothing and keeps the previous sample
//! of the derivative filters and the anti-windup flag, so the memory
//! advances once per control period.
//!
//! A non-finite state or reference gives the clamped thrust with zero torque,
//! reported as [`Fallback::NonFinite`](super::flight::Fallback::NonFinite),
//! and clears the memory so that one bad sample does not poison the
//! integrators.

use super::baseline::{attitude_from_thrust, command, finite_request, NominalModel};
use super::flight::{Command, FlatReference, FlightController, RigidState, Wrench};
use super::registry::Controller;
use super::settings::{controller_settings, FlightLimits, SettingsError};
use crate::math::{exp, sqrt};
use crate::params::{DragModel, Preset, Vehicle};
use nalgebra::{Rotation3, UnitQuaternion, Vector3};

controller_settings! {
    /// Gains and limits of [`PidController`] (units in the module doc).
    pub struct PidSettings {
        /// Position P gain K_pp per axis \[1/s\], > 0.
        pos_p: [f64; 3] = each positive,
        /// Velocity P gain K_vp \[1/s\], > 0.
        vel_p: [f64; 3] = each positive,
        /// Velocity I gain K_vi \[1/s²\], ≥ 0.
        vel_i: [f64; 3] = each non_negative,
        /// Velocity D gain K_vd \[–\], ≥ 0.
        vel_d: [f64; 3] = each non_negative,
        /// Bound on each velocity integrator \[m/s²\], ≥ 0.
        vel_i_max: f64 = non_negative,
        /// Horizontal speed limit of the velocity setpoint \[m/s\], > 0.
        vel_max_xy: f64 = positive,
        /// Vertical speed limit of the velocity setpoint \[m/s\], > 0.
        vel_max_z: f64 = positive,
        /// Attitude P gain K_att per body axis \[1/s\], > 0.
        att_p: [f64; 3] = each positive,
        /// Body-rate setpoint limit per axis \[rad/s\], > 0.
        rate_max: [f64; 3] = each positive,
        /// Rate P gain K_ωp \[1/s\], > 0.
        rate_p: [f64; 3] = each positive,
        /// Rate I gain K_ωi \[1/s²\], ≥ 0.
        rate_i: [f64; 3] = each non_negative,
        /// Rate D gain K_ωd \[–\], ≥ 0.
        rate_d: [f64; 3] = each non_negative,
        /// Bound on each rate integrator \[rad/s²\], ≥ 0.
        rate_i_max: f64 = non_negative,
        /// Cut-off of the derivative low-pass filters \[Hz\], > 0.
        d_cutoff_hz: f64 = positive,
        /// Thrust (multiples of m·g) and tilt (rad) limits.
        limits: FlightLimits = validate,
    }
}

impl PidSettings {
    /// The gains of the module doc's table for the preset nearest to
    /// `vehicle` ([`Preset::nearest`]).
    pub fn for_vehicle(vehicle: &Vehicle) -> Self {
        match Preset::nearest(vehicle) {
            Preset::Paper => Self::PAPER,
            Preset::Crazyflie => Self::CRAZYFLIE,
        }
    }

    const PAPER: Self = Self {
        pos_p: [1.5; 3],
        vel_p: [3.0, 3.0, 4.0],
        vel_i: [1.0, 1.0, 2.0],
        vel_d: [0.2, 0.2, 0.0],
        vel_i_max: 2.0,
        vel_max_xy: 12.0,
        vel_max_z: 3.0,
        att_p: [8.0, 8.0, 4.0],
        rate_max: [3.84, 3.84, 3.49],
        rate_p: [30.0, 30.0, 15.0],
        rate_i: [5.0, 5.0, 3.0],
        rate_d: [0.3, 0.3, 0.0],
        rate_i_max: 5.0,
        d_cutoff_hz: 30.0,
        limits: FlightLimits::DEFAULT,
    };

    const CRAZYFLIE: Self = Self {
        pos_p: [2.0; 3],
        vel_p: [4.0, 4.0, 5.0],
        vel_i: [2.0, 2.0, 3.0],
        att_p: [10.0, 10.0, 5.0],
        rate_max: [10.47, 10.47, 5.24],
        rate_p: [50.0, 50.0, 25.0],
        rate_i: [10.0, 10.0, 5.0],
        rate_d: [0.5, 0.5, 0.0],
        rate_i_max: 20.0,
        d_cutoff_hz: 50.0,
        // The same speed limits, velocity D gain and bound, and limits.
        ..Self::PAPER
    };
}

/// The loops' memory: integrators and derivative filters.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
struct PidMemory {
    vel_int: Vector3<f64>,
    rate_int: Vector3<f64>,
    prev: Option<(Vector3<f64>, Vector3<f64>)>,
    acc_filt: Vector3<f64>,
    omega_dot_filt: Vector3<f64>,
    limited: bool,
}

/// PX4-style cascaded PID (module doc).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PidController {
    /// The nominal model, no drag compensated.
    model: NominalModel,
    s: PidSettings,
    mem: PidMemory,
    /// `(dt, α(dt))` of the derivative filters for the last period: a
    /// digital controller's period does not change, and `exp` is dear.
    alpha: (f64, f64),
}

impl PidController {
    /// A controller with the nominal model `vehicle` and `settings`.
    /// The loops know the hover thrust and the inertia but no drag, so
    /// `_drag` is not used (it is there for the registry's one constructor).
    pub fn new(
        vehicle: Vehicle,
        _drag: DragModel,
        settings: PidSettings,
    ) -> Result<Self, SettingsError> {
        settings.validate()?;
        Ok(Self {
            model: NominalModel::new(vehicle, None, settings.limits)?,
            s: settings,
            mem: PidMemory::default(),
            alpha: (f64::NAN, 0.0),
        })
    }

    /// The settings in use.
    pub fn settings(&self) -> &PidSettings {
        &self.s
    }

    /// The velocity and rate integrators `(I_v, I_ω)`.
    pub fn integrators(&self) -> (Vector3<f64>, Vector3<f64>) {
        (self.mem.vel_int, self.mem.rate_int)
    }
}

fn clamp_abs(v: Vector3<f64>, max: f64) -> Vector3<f64> {
    v.map(|c| c.clamp(-max, max))
}

impl FlightController for PidController {
    fn name(&self) -> &'static str {
        Self::NAME
    }

    fn reset(&mut self) {
        self.mem = PidMemory::default();
    }

    fn control(&mut self, _t: f64, dt: f64, x: &RigidState, r: &FlatReference) -> Command {
        let s = &self.s;
        let (m, g) = (self.model.vehicle.mass, self.model.vehicle.gravity);
        let p = &r.position.d;
        let dt = if dt.is_finite() && dt > 0.0 { dt } else { 0.0 };

        // Derivative estimates (zero on the first step); a call with dt = 0
        // keeps the previous sample.
        let advance = dt > 0.0;
        if advance {
            if self.alpha.0 != dt {
                let a = 1.0 - exp(-core::f64::consts::TAU * s.d_cutoff_hz * dt);
                self.alpha = (dt, a);
            }
            let alpha = self.alpha.1;
            if let Some((v_prev, w_prev)) = self.mem.prev {
                let acc = (x.velocity - v_prev) / dt;
                let wd = (x.omega - w_prev) / dt;
                self.mem.acc_filt += (acc - self.mem.acc_filt) * alpha;
                self.mem.omega_dot_filt += (wd - self.mem.omega_dot_filt) * alpha;
            }
            self.mem.prev = Some((x.velocity, x.omega));
        }

        // Position P with velocity feed-forward, speed-limited.
        let mut v_sp = p[1] + Vector3::from(s.pos_p).component_mul(&(p[0] - x.position));
        let h = sqrt(v_sp[0] * v_sp[0] + v_sp[1] * v_sp[1]);
        if h > s.vel_max_xy {
            v_sp[0] *= s.vel_max_xy / h;
            v_sp[1] *= s.vel_max_xy / h;
        }
        v_sp[2] = v_sp[2].clamp(-s.vel_max_z, s.vel_max_z);

        // Velocity PID with acceleration feed-forward.
        let e_v = v_sp - x.velocity;
        if !self.mem.limited {
            self.mem.vel_int += Vector3::from(s.vel_i).component_mul(&e_v) * dt;
        }
        self.mem.vel_int = clamp_abs(self.mem.vel_int, s.vel_i_max);
        let a_sp = p[2]
            + Vector3::from(s.vel_p).component_mul(&e_v)
            + self.mem.vel_int
            + Vector3::from(s.vel_d).component_mul(&(p[2] - self.mem.acc_filt));

        // Thrust vector → thrust and attitude setpoint.
        let a_req = a_sp + Vector3::new(0.0, 0.0, g);
        let request_finite = finite_request(&a_req, r.yaw[0]);
        let (a, mut limited) = self.model.limiter.limit_thrust_accel(a_req, g);
        let an = a.norm();
        let thrust = self.model.limiter.clamp_thrust(m * an, m, g, &mut limited);
        let rd = attitude_from_thrust(&(a / an), r.yaw[0]);
        let qd = UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(rd));
        if advance {
            self.mem.limited = limited.any();
        }

        // Attitude P on the quaternion error, yaw-rate feed-forward.
        let qe = x.attitude.inverse() * qd;
        let sgn = if qe.w >= 0.0 { 2.0 } else { -2.0 };
        let e_q = Vector3::new(qe.i, qe.j, qe.k) * sgn;
        let e3_body = x.attitude.inverse_transform_vector(&Vector3::z());
        let mut w_sp = Vector3::from(s.att_p).component_mul(&e_q) + e3_body * r.yaw[1];
        for i in 0..3 {
            w_sp[i] = w_sp[i].clamp(-s.rate_max[i], s.rate_max[i]);
        }

        // Rate PID, D on the measurement.
        let e_w = w_sp - x.omega;
        self.mem.rate_int += Vector3::from(s.rate_i).component_mul(&e_w) * dt;
        self.mem.rate_int = clamp_abs(self.mem.rate_int, s.rate_i_max);
        let alpha_cmd = Vector3::from(s.rate_p).component_mul(&e_w) + self.mem.rate_int
            - Vector3::from(s.rate_d).component_mul(&self.mem.omega_dot_filt);
        let torque = self.model.j * alpha_cmd;
        let cmd = command(Wrench { thrust, torque }, limited, request_finite);
        if cmd.status.fallback().is_some() {
            self.mem = PidMemory::default();
        }
        cmd
    }
}
