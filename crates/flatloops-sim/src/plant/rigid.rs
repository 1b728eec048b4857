//! A singularity-free rigid-body quadrotor: the truth plant.
//!
//! State (inertial frame z up, body frame x forward, z along the thrust):
//!
//! ```text
//! ṗ  = v
//! v̇  = (U1/m)·R(q) e₃ − g e₃ + A/m,      A = −K·p  or  A = −K·v   (DragModel)
//! q̇  = ½ q ⊗ (0, ω)                      unit quaternion, body → inertial
//! J ω̇ = τ_B − ω × Jω                     body rates, J = diag(Ixx, Iyy, Izz)
//! ḟᵢ = (f_cmd,ᵢ − fᵢ)/τ_m                rotor thrusts, only with motor lag
//! ```
//!
//! stored as one 17-vector `[p (0..3), v (3..6), q = (w, x, y, z) (6..10),
//! ω (10..13), f (13..17)]`. Nothing here uses Euler angles, so there is no
//! singularity at θ = ±90°. The quaternion is renormalised after every step;
//! within a step, R is taken from the normalised quaternion.
//!
//! With [`Actuation::Rotors`] the commanded wrench goes through the airframe's
//! mixer ([`flatloops::quadrotor::mixer`]): rotor thrusts are clamped to their
//! limits (the clamped rotors are reported in [`Actuated::saturated`]) and, with
//! motor lag, become the setpoints of the rotor states. The wrench that acts on
//! the body is always `B·f` of the thrusts actually produced.
//!
//! # Rotors that differ from the mixer's model, and external forces
//!
//! The mixer is the flight computer's: it assumes the nominal airframe. The
//! rotors as built may differ ([`TruthPlant::with_rotor_truth`]): another arm
//! length `l'`, thrust coefficient `k_f'` and torque coefficient `k_m'`, and a
//! per-rotor efficiency `eᵢ ∈ [0, 1]` (a rotor fault loses `1 − eᵢ` of its
//! thrust). A thrust setpoint `fᵢ` is a rotor speed `ϖᵢ² = fᵢ/k_f` for the
//! flight computer, so rotor i produces the thrust `eᵢ (k_f'/k_f) fᵢ` and the
//! reaction torque `eᵢ (k_m'/k_f) fᵢ`, and the wrench acting is
//!
//! ```text
//! w = B' · (g ⊙ f),    gᵢ = eᵢ k_f'/k_f,    B' = B(l', κ' = k_m'/k_f')
//! ```
//!
//! (the rotor limits stay those of the setpoints: a stronger rotor reaches a
//! higher thrust at the same top speed). Without rotor truth `w = B f`, bit
//! for bit as before. An external force `F(t)` \[N\] (wind) enters through
//! [`TruthPlant::step_forced`] and [`TruthPlant::derivative_forced`] as
//! `v̇ += F/m`.

use flatloops::control::flatness::flat_state;
use flatloops::control::{FlatReference, RigidState, Wrench};
use flatloops::quadrotor::drag_acceleration;
use flatloops::quadrotor::mixer::{Airframe, Mixer};
use flatloops::{DragModel, Vehicle};
use nalgebra::{Quaternion, SVector, UnitQuaternion, Vector3};

/// Dimension of the plant's state vector.
pub const STATE_DIM: usize = 17;
/// The plant's state vector (layout in the module documentation).
pub type PlantVector = SVector<f64, STATE_DIM>;

/// How the command reaches the body.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Actuation {
    /// The commanded thrust and torques act exactly.
    Wrench,
    /// Through four rotors: the airframe's mixer and rotor limits, and the
    /// first-order motor lag of `airframe.motor_time_constant` if `motor_lag`.
    Rotors {
        /// Rotor layout, coefficients and limits.
        airframe: Airframe,
        /// Whether the rotor thrusts follow their commands through the lag.
        motor_lag: bool,
    },
}

/// A plant parameter out of range.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
#[error("plant parameter `{field}` = {value} is out of range")]
pub struct PlantError {
    /// The field's name.
    pub field: &'static str,
    /// Its value.
    pub value: f64,
}

/// The plant's state in named parts.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlantState {
    /// Rigid-body state.
    pub rigid: RigidState,
    /// Rotor thrusts \[N\] (meaningful with motor lag; otherwise the last
    /// thrusts produced).
    pub rotors: [f64; 4],
}

impl PlantState {
    /// Packs into the state vector.
    pub fn to_vector(&self) -> PlantVector {
        let mut x = PlantVector::zeros();
        x.fixed_rows_mut::<13>(0).copy_from(&self.rigid.to_vector());
        for i in 0..4 {
            x[13 + i] = self.rotors[i];
        }
        x
    }

    /// Unpacks a state vector (normalising the quaternion).
    pub fn from_vector(x: &PlantVector) -> Self {
        Self {
            rigid: rigid_state(x),
            rotors: [x[13], x[14], x[15], x[16]],
        }
    }
}

/// The rigid-body part of a state vector, quaternion normalised.
#[inline]
pub fn rigid_state(x: &PlantVector) -> RigidState {
    RigidState {
        position: x.fixed_rows::<3>(0).into_owned(),
        velocity: x.fixed_rows::<3>(3).into_owned(),
        attitude: attitude(x),
        omega: x.fixed_rows::<3>(10).into_owned(),
    }
}

#[inline]
fn attitude(x: &PlantVector) -> UnitQuaternion<f64> {
    UnitQuaternion::new_normalize(Quaternion::new(x[6], x[7], x[8], x[9]))
}

/// What the actuators did with a command.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Actuated {
    /// The wrench acting on the body.
    pub wrench: Wrench,
    /// Rotor thrust setpoints after clamping \[N\] (zeros with [`Actuation::Wrench`]).
    pub rotor_command: [f64; 4],
    /// Which rotors' requests were clamped.
    pub saturated: [bool; 4],
}

/// The rotors as built, where they differ from the airframe the mixer
/// assumes (see the module documentation).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RotorTruth {
    /// The true airframe: its arm length, thrust and torque coefficients are
    /// used (layout and limits are the mixer's).
    pub airframe: Airframe,
    /// Fraction of its thrust each rotor produces, in \[0, 1\] (1 = healthy).
    pub efficiency: [f64; 4],
}

/// The physical allocation: `B'` and the per-rotor gains `g`.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Produce {
    truth: RotorTruth,
    allocation: Mixer,
    gain: [f64; 4],
}

/// The truth plant: vehicle, drag model and actuation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TruthPlant {
    vehicle: Vehicle,
    drag: DragModel,
    actuation: Actuation,
    mixer: Option<Mixer>,
    produce: Option<Produce>,
}

impl TruthPlant {
    /// A plant of `vehicle`; parameters are checked.
    pub fn new(
        vehicle: Vehicle,
        drag: DragModel,
        actuation: Actuation,
    ) -> Result<Self, PlantError> {
        vehicle
            .check()
            .map_err(|(field, value)| PlantError { field, value })?;
        let mixer = match &actuation {
            Actuation::Wrench => None,
            Actuation::Rotors {
                airframe,
                motor_lag,
            } => {
                airframe
                    .check()
                    .map_err(|(field, value)| PlantError { field, value })?;
                if *motor_lag && airframe.motor_time_constant <= 0.0 {
                    return Err(PlantError {
                        field: "motor_time_constant",
                        value: airframe.motor_time_constant,
                    });
                }
                Some(airframe.mixer())
            }
        };
        Ok(Self {
            vehicle,
            drag,
            actuation,
            mixer,
            produce: None,
        })
    }

    /// The same plant with rotors as built `truth` (rotor actuation only; the
    /// arm length and coefficients are checked, efficiencies must lie in
    /// \[0, 1\]).
    pub fn with_rotor_truth(mut self, truth: &RotorTruth) -> Result<Self, PlantError> {
        let Actuation::Rotors { airframe, .. } = self.actuation else {
            return Err(PlantError {
                field: "rotor_truth (needs rotor actuation)",
                value: f64::NAN,
            });
        };
        let built = Airframe {
            layout: airframe.layout,
            thrust_min: airframe.thrust_min,
            thrust_max: airframe.thrust_max,
            motor_time_constant: airframe.motor_time_constant,
            ..truth.airframe
        };
        built
            .check()
            .map_err(|(field, value)| PlantError { field, value })?;
        for e in truth.efficiency {
            if !(e.is_finite() && (0.0..=1.0).contains(&e)) {
                return Err(PlantError {
                    field: "efficiency",
                    value: e,
                });
            }
        }
        let ratio = built.thrust_coefficient / airframe.thrust_coefficient;
        self.produce = Some(Produce {
            truth: RotorTruth {
                airframe: built,
                efficiency: truth.efficiency,
            },
            allocation: built.mixer(),
            gain: core::array::from_fn(|i| truth.efficiency[i] * ratio),
        });
        Ok(self)
    }

    /// The same plant with rotor `rotor` (0-based) producing only `efficiency`
    /// of its thrust, on top of any rotor truth already set.
    pub fn with_rotor_efficiency(self, rotor: usize, efficiency: f64) -> Result<Self, PlantError> {
        let Actuation::Rotors { airframe, .. } = self.actuation else {
            return Err(PlantError {
                field: "rotor_fault (needs rotor actuation)",
                value: f64::NAN,
            });
        };
        if rotor >= 4 {
            return Err(PlantError {
                field: "rotor",
                value: rotor as f64,
            });
        }
        let mut truth = self.rotor_truth().unwrap_or(RotorTruth {
            airframe,
            efficiency: [1.0; 4],
        });
        truth.efficiency[rotor] *= efficiency;
        self.with_rotor_truth(&truth)
    }

    /// The rotors as built, if they differ from the mixer's airframe.
    pub fn rotor_truth(&self) -> Option<RotorTruth> {
        self.produce.map(|p| p.truth)
    }

    /// The wrench the rotor thrust setpoints `f` produce (the mixer's `B f`,
    /// or `B'(g ⊙ f)` with rotor truth).
    #[inline]
    fn produced(&self, m: &Mixer, f: &[f64; 4]) -> (f64, Vector3<f64>) {
        match &self.produce {
            None => m.allocate(f),
            Some(p) => p
                .allocation
                .allocate(&core::array::from_fn(|i| p.gain[i] * f[i])),
        }
    }

    /// The vehicle.
    pub fn vehicle(&self) -> &Vehicle {
        &self.vehicle
    }

    /// The drag model.
    pub fn drag(&self) -> DragModel {
        self.drag
    }

    /// The actuation.
    pub fn actuation(&self) -> &Actuation {
        &self.actuation
    }

    /// The mixer, with rotor actuation.
    pub fn mixer(&self) -> Option<&Mixer> {
        self.mixer.as_ref()
    }

    fn lag(&self) -> Option<f64> {
        match self.actuation {
            Actuation::Rotors {
                airframe,
                motor_lag: true,
            } => Some(airframe.motor_time_constant),
            _ => None,
        }
    }

    /// The state that flies `r` exactly at its start (the flat-output map of
    /// [`flat_state`] with the plant's own parameters), rotors at the thrusts
    /// that produce the matching wrench (U1 from the reference, torque zero).
    pub fn initial_state(&self, r: &FlatReference) -> PlantState {
        let rigid = flat_state(&self.vehicle, self.drag, r);
        let mut rotors = [0.0; 4];
        if let Some(m) = &self.mixer {
            let d = &r.position.d;
            let g = Vector3::new(0.0, 0.0, self.vehicle.gravity);
            let drag = drag_acceleration(&self.vehicle, self.drag, &d[0], &d[1]);
            let u1 = ((d[2] + g - drag) * self.vehicle.mass).norm();
            // Torque of the flat trajectory at t = 0: J ω̇ + ω × Jω is not
            // known without ω̇; the zero-torque split is exact for hover and
            // for references that start with zero angular acceleration.
            rotors = m.mix(u1, &Vector3::zeros()).thrust;
        }
        PlantState { rigid, rotors }
    }

    /// The actuators' response to `cmd` at state `x`.
    #[inline]
    pub fn actuate(&self, x: &PlantVector, cmd: &Wrench) -> Actuated {
        match &self.mixer {
            None => Actuated {
                wrench: *cmd,
                ..Actuated::default()
            },
            Some(m) => {
                let mixed = m.mix(cmd.thrust, &cmd.torque);
                let produced = if self.lag().is_some() {
                    [x[13], x[14], x[15], x[16]]
                } else {
                    mixed.thrust
                };
                let (thrust, torque) = self.produced(m, &produced);
                Actuated {
                    wrench: Wrench { thrust, torque },
                    rotor_command: mixed.thrust,
                    saturated: mixed.saturated,
                }
            }
        }
    }

    /// `ẋ` for command `cmd` (through the actuators), and what they did.
    #[inline]
    pub fn derivative(&self, x: &PlantVector, cmd: &Wrench) -> (PlantVector, Actuated) {
        let act = self.actuate(x, cmd);
        (self.derivative_actuated(x, &act), act)
    }

    /// `ẋ` with the rotor setpoints of `act` already mixed (for a command held
    /// over a step: the mixer runs once, not at every stage). With motor lag
    /// the wrench comes from the rotor states of `x`, otherwise it is
    /// `act.wrench`.
    #[inline]
    pub fn derivative_actuated(&self, x: &PlantVector, act: &Actuated) -> PlantVector {
        match (self.lag(), &self.mixer) {
            (Some(tau), Some(m)) => {
                let (thrust, torque) = self.produced(m, &[x[13], x[14], x[15], x[16]]);
                let mut dx = self.rigid_derivative(x, &Wrench { thrust, torque });
                for i in 0..4 {
                    dx[13 + i] = (act.rotor_command[i] - x[13 + i]) / tau;
                }
                dx
            }
            _ => self.rigid_derivative(x, &act.wrench),
        }
    }

    /// The rigid-body part of `ẋ` under the wrench `w` acting on the body
    /// (rotor entries zero).
    #[inline]
    pub fn rigid_derivative(&self, x: &PlantVector, w: &Wrench) -> PlantVector {
        let v = &self.vehicle;
        let pos = x.fixed_rows::<3>(0).into_owned();
        let vel = x.fixed_rows::<3>(3).into_owned();
        let q = Quaternion::new(x[6], x[7], x[8], x[9]);
        let omega = x.fixed_rows::<3>(10).into_owned();
        let rot = attitude(x);
        let acc = rot * Vector3::z() * (w.thrust / v.mass) - Vector3::new(0.0, 0.0, v.gravity)
            + drag_acceleration(v, self.drag, &pos, &vel);
        let qd = q * Quaternion::from_imag(omega) * 0.5;
        let j = Vector3::new(v.ixx, v.iyy, v.izz);
        let omega_dot = (w.torque - omega.cross(&j.component_mul(&omega))).component_div(&j);
        let mut dx = PlantVector::zeros();
        dx.fixed_rows_mut::<3>(0).copy_from(&vel);
        dx.fixed_rows_mut::<3>(3).copy_from(&acc);
        dx[6] = qd.w;
        dx[7] = qd.i;
        dx[8] = qd.j;
        dx[9] = qd.k;
        dx.fixed_rows_mut::<3>(10).copy_from(&omega_dot);
        dx
    }

    /// Bookkeeping after an integration step: renormalises the quaternion
    /// and, without motor lag, records the rotor thrusts produced.
    #[inline]
    pub fn finish_step(&self, x: &mut PlantVector, act: &Actuated) {
        let n = (x[6] * x[6] + x[7] * x[7] + x[8] * x[8] + x[9] * x[9]).sqrt();
        for i in 6..10 {
            x[i] /= n;
        }
        if self.lag().is_none() {
            for i in 0..4 {
                x[13 + i] = act.rotor_command[i];
            }
        }
    }

    /// One RK4 step of size `h` with `cmd` held, followed by
    /// [`finish_step`](Self::finish_step). Returns what the actuators did at
    /// the start of the step.
    #[inline]
    pub fn step(&self, x: &mut PlantVector, cmd: &Wrench, t: f64, h: f64) -> Actuated {
        let act = self.actuate(x, cmd);
        *x = self.rk4_held(x, &act, t, h);
        self.finish_step(x, &act);
        act
    }

    /// `ẋ` as [`derivative_actuated`](Self::derivative_actuated) with an
    /// external force `force` \[N\] (inertial frame) acting on the body.
    #[inline]
    pub fn derivative_forced(
        &self,
        x: &PlantVector,
        act: &Actuated,
        force: &Vector3<f64>,
    ) -> PlantVector {
        let mut dx = self.derivative_actuated(x, act);
        let a = force / self.vehicle.mass;
        for i in 0..3 {
            dx[3 + i] += a[i];
        }
        dx
    }

    /// One RK4 step as [`step`](Self::step), with the external force
    /// `force(t)` \[N\] evaluated at every stage.
    #[inline]
    pub fn step_forced(
        &self,
        x: &mut PlantVector,
        cmd: &Wrench,
        t: f64,
        h: f64,
        force: impl Fn(f64) -> Vector3<f64>,
    ) -> Actuated {
        let act = self.actuate(x, cmd);
        *x = self.rk4_held_forced(x, &act, t, h, force);
        self.finish_step(x, &act);
        act
    }

    /// The RK4 step of size `h` from `x` with the actuators' response `act`
    /// held, without the bookkeeping of [`finish_step`](Self::finish_step).
    #[inline]
    pub fn rk4_held(&self, x: &PlantVector, act: &Actuated, t: f64, h: f64) -> PlantVector {
        let next = crate::integrate::rk4_step(
            &mut |_t, s: &PlantVector| {
                Ok::<_, core::convert::Infallible>(self.derivative_actuated(s, act))
            },
            t,
            x,
            h,
        );
        match next {
            Ok(n) => n,
            Err(never) => match never {},
        }
    }

    /// [`rk4_held`](Self::rk4_held) with the external force `force(t)` \[N\]
    /// evaluated at every stage.
    #[inline]
    pub fn rk4_held_forced(
        &self,
        x: &PlantVector,
        act: &Actuated,
        t: f64,
        h: f64,
        force: impl Fn(f64) -> Vector3<f64>,
    ) -> PlantVector {
        let next = crate::integrate::rk4_step(
            &mut |ts, s: &PlantVector| {
                Ok::<_, core::convert::Infallible>(self.derivative_forced(s, act, &force(ts)))
            },
            t,
            x,
            h,
        );
        match next {
            Ok(n) => n,
            Err(never) => match never {},
        }
    }

    /// Angular momentum in the inertial frame, `R J ω` \[kg·m²/s\].
    pub fn angular_momentum(&self, x: &PlantVector) -> Vector3<f64> {
        let v = &self.vehicle;
        let omega = x.fixed_rows::<3>(10).into_owned();
        attitude(x) * Vector3::new(v.ixx, v.iyy, v.izz).component_mul(&omega)
    }

    /// Total mechanical energy `½m|v|² + ½ωᵀJω + m g z` \[J\] (conserved
    /// without drag and with zero thrust and torque).
    pub fn energy(&self, x: &PlantVector) -> f64 {
        let v = &self.vehicle;
        let vel = x.fixed_rows::<3>(3);
        let omega = x.fixed_rows::<3>(10).into_owned();
        let j = Vector3::new(v.ixx, v.iyy, v.izz);
        0.5 * v.mass * vel.norm_squared()
            + 0.5 * omega.dot(&j.component_mul(&omega))
            + v.mass * v.gravity * x[2]
    }
}
