//! Rotor layout and mixer: from collective thrust and body torques to the
//! four rotor thrusts, and back.
//!
//! Rotor `i` sits at `(xᵢ, yᵢ) = l·(cos αᵢ, sin αᵢ)` in the body frame (x
//! forward, y left, z up) and pushes with thrust `fᵢ ≥ 0` along body +z. Its
//! reaction (drag) torque about body z is `sᵢ κ fᵢ`, with `κ = k_m / k_f` the
//! drag-torque to thrust ratio \[m\] and `sᵢ = +1` for a rotor spinning
//! clockwise seen from above (its reaction turns the body counter-clockwise).
//! The wrench is then linear in the rotor thrusts, `w = B f`:
//!
//! ```text
//! U1 = Σ fᵢ,   τx = Σ yᵢ fᵢ,   τy = −Σ xᵢ fᵢ,   τz = Σ sᵢ κ fᵢ
//! ```
//!
//! | layout | αᵢ (rotors 1..4) | sᵢ |
//! |---|---|---|
//! | [`Layout::X`] | 45°, 135°, 225°, 315° (front-left, rear-left, rear-right, front-right) | +1, −1, +1, −1 |
//! | [`Layout::Plus`] | 0°, 90°, 180°, 270° (front, left, rear, right) | +1, −1, +1, −1 |
//!
//! In both layouts the four rows of B are mutually orthogonal, so the inverse
//! is exact in closed form, `B⁻¹ = Bᵀ diag(1/|rₖ|²)` (no factorisation):
//! where no rotor saturates, `B·(B⁻¹w) = w` to rounding.
//!
//! Saturation rule ([`Mixer::mix`]): where the exact inverse asks a rotor for
//! more (or less) than it can give, the request is desaturated with priority
//! roll/pitch torque > collective thrust > yaw torque, and the rotors whose
//! request was out of range are reported; the wrench actually produced is
//! `B·f` of the thrusts returned ([`Mixer::allocate`]). A first-order motor lag `ḟ = (f_cmd − f)/τ_m` is a
//! parameter of the [`Airframe`]; its state lives in the simulator.

use crate::math::sqrt;
use crate::params::Vehicle;
use nalgebra::{Matrix4, Vector3, Vector4};

/// Where the rotors are, relative to the body axes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(rename_all = "lowercase"))]
pub enum Layout {
    /// Arms at ±45° and ±135° from body x (the Crazyflie's layout).
    X,
    /// Arms along ±x and ±y.
    Plus,
}

impl Layout {
    /// Unit arm directions `(cos αᵢ, sin αᵢ)` and reaction-torque signs sᵢ of
    /// rotors 1..4. The X layout's ±1/√2 are the same number in every entry, so
    /// the rows of B are orthogonal to the last bit.
    pub fn geometry(&self) -> ([[f64; 2]; 4], [f64; 4]) {
        use core::f64::consts::FRAC_1_SQRT_2 as H;
        let d = match self {
            Layout::X => [[H, H], [-H, H], [-H, -H], [H, -H]],
            Layout::Plus => [[1.0, 0.0], [0.0, 1.0], [-1.0, 0.0], [0.0, -1.0]],
        };
        (d, [1.0, -1.0, 1.0, -1.0])
    }
}

/// Rotor-level parameters of a quadrotor, kept next to [`Vehicle`].
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields))]
pub struct Airframe {
    /// Rotor layout.
    pub layout: Layout,
    /// Distance from the centre of mass to each rotor axis, l \[m\].
    pub arm_length: f64,
    /// Thrust coefficient k_f, f = k_f ϖ² \[N/(rad/s)²\] (used to report rotor speeds).
    pub thrust_coefficient: f64,
    /// Drag-torque coefficient k_m, Q = k_m ϖ² \[N·m/(rad/s)²\].
    pub torque_coefficient: f64,
    /// Least thrust a rotor gives \[N\] (0 for rotors that cannot reverse).
    pub thrust_min: f64,
    /// Most thrust a rotor gives \[N\].
    pub thrust_max: f64,
    /// Time constant τ_m of the first-order motor lag \[s\]; the simulator
    /// applies it only when asked to.
    pub motor_time_constant: f64,
}

impl Airframe {
    /// A rotor layout for the paper's 40 kg vehicle ([`Vehicle::paper`]); the
    /// paper gives none, so this one is chosen and stated here:
    ///
    /// * X layout, arm length 1.0 m (the paper's Ixx = 10.6 kg·m² on 40 kg is a
    ///   radius of gyration of 0.51 m, i.e. rotors about 1 m out);
    /// * thrust-to-weight 2: each rotor gives 0 … 200 N (hover 100 N at g = 10);
    /// * κ = k_m/k_f = 0.05 m, typical of propellers of about 0.8 m diameter
    ///   (Q/T ≈ 0.064·D for C_Q/C_T ≈ 0.064), with k_f = 1.25·10⁻³ N/(rad/s)²
    ///   (200 N at 400 rad/s) and k_m = 6.25·10⁻⁵ N·m/(rad/s)²;
    /// * motor time constant 0.05 s.
    pub const fn paper() -> Self {
        Self {
            layout: Layout::X,
            arm_length: 1.0,
            thrust_coefficient: 1.25e-3,
            torque_coefficient: 6.25e-5,
            thrust_min: 0.0,
            thrust_max: 200.0,
            motor_time_constant: 0.05,
        }
    }

    /// A Crazyflie 2.x (pairs with [`Vehicle::crazyflie`]).
    ///
    /// * X layout, arm length 0.046 m (92 mm motor-to-motor diagonal; the value
    ///   of the Bitcraze firmware's power distribution, `ARM_LENGTH`);
    /// * per-rotor thrust 0 … 0.1597 N: the identification of J. Förster,
    ///   "System Identification of the Crazyflie 2.0 Nano Quadrocopter", BSc
    ///   thesis, ETH Zürich, 2015, fits the rotor thrust
    ///   f = 2.130295·10⁻¹¹ c² + 1.032633·10⁻⁶ c + 5.484560·10⁻⁴ N for the
    ///   16-bit command c, and the rotor speed ϖ = 0.04076521 c + 380.8359 rad/s; at c = 65535 this is 0.1597 N at 3052 rad/s;
    /// * k_f = 0.1597 / 3052² = 1.714·10⁻⁸ N/(rad/s)² (the quadratic fit through
    ///   full thrust);
    /// * drag-torque ratio κ = 0.005964552 m from the same thesis (torque =
    ///   0.005964552 f + 1.563383·10⁻⁵ N·m; the offset is dropped), so
    ///   k_m = κ·k_f = 1.022·10⁻¹⁰ N·m/(rad/s)²;
    /// * motor time constant 0.02 s: an assumption of the order of small
    ///   coreless motors, not a value from the thesis.
    pub const fn crazyflie() -> Self {
        Self {
            layout: Layout::X,
            arm_length: 0.046,
            thrust_coefficient: 1.714e-8,
            torque_coefficient: 1.022e-10,
            thrust_min: 0.0,
            thrust_max: 0.1597,
            motor_time_constant: 0.02,
        }
    }

    /// The drag-torque to thrust ratio κ = k_m / k_f \[m\].
    pub fn torque_ratio(&self) -> f64 {
        self.torque_coefficient / self.thrust_coefficient
    }

    /// Rotor speed ϖ = √(f / k_f) \[rad/s\] for a rotor thrust `f` (0 for f ≤ 0).
    pub fn rotor_speed(&self, f: f64) -> f64 {
        if f > 0.0 {
            sqrt(f / self.thrust_coefficient)
        } else {
            0.0
        }
    }

    /// Thrust-to-weight ratio of the airframe on `vehicle`.
    pub fn thrust_to_weight(&self, vehicle: &Vehicle) -> f64 {
        4.0 * self.thrust_max / (vehicle.mass * vehicle.gravity)
    }

    /// Checks every field: arm length, coefficients and τ_m finite and > 0
    /// (τ_m ≥ 0), `0 ≤ thrust_min < thrust_max`. Returns the field's name and
    /// value on failure.
    pub fn check(&self) -> Result<(), (&'static str, f64)> {
        for (name, v) in [
            ("arm_length", self.arm_length),
            ("thrust_coefficient", self.thrust_coefficient),
            ("torque_coefficient", self.torque_coefficient),
            ("thrust_max", self.thrust_max),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return Err((name, v));
            }
        }
        if !(self.motor_time_constant.is_finite() && self.motor_time_constant >= 0.0) {
            return Err(("motor_time_constant", self.motor_time_constant));
        }
        if !(self.thrust_min.is_finite()
            && self.thrust_min >= 0.0
            && self.thrust_min < self.thrust_max)
        {
            return Err(("thrust_min", self.thrust_min));
        }
        Ok(())
    }

    /// The mixer of this airframe.
    pub fn mixer(&self) -> Mixer {
        Mixer::new(self)
    }
}

/// Rotor thrusts after saturation, and which rotors were clamped.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Mixed {
    /// Rotor thrusts \[N\], each within the limits.
    pub thrust: [f64; 4],
    /// `saturated[i]`: rotor i+1's requested thrust was outside the limits.
    pub saturated: [bool; 4],
}

impl Mixed {
    /// Whether any rotor was clamped.
    pub fn any_saturated(&self) -> bool {
        self.saturated.iter().any(|&s| s)
    }
}

/// The allocation matrix B of an [`Airframe`] and its exact inverse.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Mixer {
    b: Matrix4<f64>,
    b_inv: Matrix4<f64>,
    thrust_min: f64,
    thrust_max: f64,
}

impl Mixer {
    /// Builds B and B⁻¹ for `airframe` (see the module documentation).
    pub fn new(airframe: &Airframe) -> Self {
        let (dir, s) = airframe.layout.geometry();
        let l = airframe.arm_length;
        let kappa = airframe.torque_ratio();
        let mut b = Matrix4::zeros();
        for i in 0..4 {
            let (x, y) = (l * dir[i][0], l * dir[i][1]);
            b[(0, i)] = 1.0;
            b[(1, i)] = y;
            b[(2, i)] = -x;
            b[(3, i)] = s[i] * kappa;
        }
        let mut b_inv = b.transpose();
        for k in 0..4 {
            let n2 = b.row(k).norm_squared();
            for i in 0..4 {
                b_inv[(i, k)] /= n2;
            }
        }
        Self {
            b,
            b_inv,
            thrust_min: airframe.thrust_min,
            thrust_max: airframe.thrust_max,
        }
    }

    /// The allocation matrix B, `[U1, τx, τy, τz]ᵀ = B f`.
    pub fn allocation(&self) -> &Matrix4<f64> {
        &self.b
    }

    /// Its exact inverse, `f = B⁻¹ [U1, τx, τy, τz]ᵀ`.
    pub fn inverse(&self) -> &Matrix4<f64> {
        &self.b_inv
    }

    /// Rotor thrusts for a wrench, before saturation.
    #[inline]
    pub fn unsaturated(&self, thrust: f64, torque: &Vector3<f64>) -> [f64; 4] {
        let f = self.b_inv * Vector4::new(thrust, torque[0], torque[1], torque[2]);
        [f[0], f[1], f[2], f[3]]
    }

    /// Rotor thrusts for a wrench within the rotor limits, with the rotors
    /// whose unsaturated request was outside the limits reported.
    ///
    /// Where the exact inverse is out of range, the request is desaturated in
    /// order of priority, roll/pitch torque first, then collective thrust,
    /// then yaw torque:
    ///
    /// 1. the roll/pitch part `f_rp = B⁻¹[0, τx, τy, 0]` is scaled down until
    ///    its spread fits the rotor range;
    /// 2. the collective part (U1/4 per rotor) is moved to the nearest value
    ///    that keeps every rotor in range with f_rp;
    /// 3. the yaw part is added with the largest factor in \[0, 1\] that keeps
    ///    every rotor in range.
    ///
    /// A non-finite request gives every rotor `thrust_min`, all reported.
    #[inline]
    pub fn mix(&self, thrust: f64, torque: &Vector3<f64>) -> Mixed {
        let raw = self.unsaturated(thrust, torque);
        let (lo, hi) = (self.thrust_min, self.thrust_max);
        let mut saturated = [false; 4];
        for i in 0..4 {
            saturated[i] = !(raw[i] >= lo && raw[i] <= hi);
        }
        if !saturated.iter().any(|&s| s) {
            return Mixed {
                thrust: raw,
                saturated,
            };
        }
        if !(thrust.is_finite() && torque.iter().all(|v| v.is_finite())) {
            return Mixed {
                thrust: [lo; 4],
                saturated: [true; 4],
            };
        }
        let col = |k: usize| -> [f64; 4] { core::array::from_fn(|i| self.b_inv[(i, k)]) };
        let (c0, c1, c2, c3) = (col(0), col(1), col(2), col(3));
        let mut rp: [f64; 4] = core::array::from_fn(|i| torque[0] * c1[i] + torque[1] * c2[i]);
        let yaw: [f64; 4] = core::array::from_fn(|i| torque[2] * c3[i]);
        // 1. Roll/pitch spread.
        let (mn, mx) = min_max(&rp);
        let range = hi - lo;
        if mx - mn > range {
            let k = range / (mx - mn);
            rp.iter_mut().for_each(|f| *f *= k);
        }
        // 2. Collective thrust: c0 is uniform (1/4) for both layouts.
        let (mn, mx) = min_max(&rp);
        let c = c0[0];
        let base = (thrust * c).clamp(lo - mn, (hi - mx).max(lo - mn));
        // 3. Yaw with the largest admissible factor.
        let mut lambda: f64 = 1.0;
        for i in 0..4 {
            let f = base + rp[i];
            if yaw[i] > 0.0 {
                lambda = lambda.min((hi - f) / yaw[i]);
            } else if yaw[i] < 0.0 {
                lambda = lambda.min((lo - f) / yaw[i]);
            }
        }
        let lambda = lambda.max(0.0);
        let thrust = core::array::from_fn(|i| (base + rp[i] + lambda * yaw[i]).clamp(lo, hi));
        Mixed { thrust, saturated }
    }

    /// The wrench `(U1, τ)` that rotor thrusts `f` produce, `B f`.
    #[inline]
    pub fn allocate(&self, f: &[f64; 4]) -> (f64, Vector3<f64>) {
        let w = self.b * Vector4::from(*f);
        (w[0], Vector3::new(w[1], w[2], w[3]))
    }
}

fn min_max(f: &[f64; 4]) -> (f64, f64) {
    f.iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| {
            (a.min(v), b.max(v))
        })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn inverse_is_exact_for_both_layouts() {
        for af in [Airframe::paper(), Airframe::crazyflie()] {
            for layout in [Layout::X, Layout::Plus] {
                let m = Airframe { layout, ..af }.mixer();
                let err = (m.allocation() * m.inverse() - Matrix4::identity())
                    .abs()
                    .max();
                assert!(err < 1e-15, "{layout:?}: |B B⁻¹ − I| = {err}");
            }
        }
    }

    #[test]
    fn unsaturated_roundtrip_and_saturation_report() {
        let af = Airframe::paper();
        let m = af.mixer();
        // Hover plus a moderate torque: no rotor saturates.
        let tau = Vector3::new(20.0, -15.0, 3.0);
        let mixed = m.mix(400.0, &tau);
        assert!(!mixed.any_saturated());
        let (u1, t) = m.allocate(&mixed.thrust);
        assert!((u1 - 400.0).abs() < 1e-12 && (t - tau).norm() < 1e-12);
        // A large roll torque drives two rotors to their limits.
        let mixed = m.mix(400.0, &Vector3::new(400.0, 0.0, 0.0));
        assert!(mixed.any_saturated());
        // τx = Σ y f: rotors 1, 2 (y > 0) push harder, rotors 3, 4 go to 0.
        assert_eq!(mixed.saturated, [true, true, true, true]);
        assert_eq!(mixed.thrust, [200.0, 200.0, 0.0, 0.0]);
        // NaN requests are clamped, reported, and never leak out.
        let mixed = m.mix(f64::NAN, &Vector3::zeros());
        assert!(mixed.thrust.iter().all(|f| f.is_finite()));
        assert!(mixed.saturated.iter().all(|&s| s));
    }

    #[test]
    fn desaturation_keeps_roll_pitch_then_thrust_then_yaw() {
        let m = Airframe::paper().mixer();
        // A large yaw request at hover: thrust and roll/pitch kept, yaw reduced.
        let mixed = m.mix(400.0, &Vector3::new(30.0, -20.0, 50.0));
        assert!(mixed.any_saturated());
        let (u1, t) = m.allocate(&mixed.thrust);
        assert!((u1 - 400.0).abs() < 1e-9);
        assert!((t[0] - 30.0).abs() < 1e-9 && (t[1] + 20.0).abs() < 1e-9);
        assert!(t[2] > 0.0 && t[2] < 50.0);
        // Near full thrust, a roll request: roll kept, thrust given up.
        let mixed = m.mix(780.0, &Vector3::new(100.0, 0.0, 0.0));
        let (u1, t) = m.allocate(&mixed.thrust);
        assert!((t[0] - 100.0).abs() < 1e-9 && u1 < 780.0);
        assert!(mixed.thrust.iter().all(|&f| (0.0..=200.0).contains(&f)));
    }

    #[test]
    fn presets_are_valid() {
        assert!(Airframe::paper().check().is_ok());
        assert!(Airframe::crazyflie().check().is_ok());
        let tw = Airframe::paper().thrust_to_weight(&Vehicle::paper());
        assert!((tw - 2.0).abs() < 1e-12);
        let tw = Airframe::crazyflie().thrust_to_weight(&Vehicle::crazyflie());
        assert!(tw > 2.0 && tw < 2.6, "Crazyflie thrust-to-weight {tw}");
        assert!((Airframe::crazyflie().torque_ratio() - 0.005964552).abs() < 1e-5);
        let w = Airframe::paper().rotor_speed(200.0);
        assert!((w - 400.0).abs() < 1e-9);
    }

    /// Each column of B is the wrench of one rotor's unit thrust, computed
    /// here independently as `r × F` with `r = l(cos αᵢ, sin αᵢ, 0)` at the
    /// angles of the module's table and `F = e₃`. The plant uses the same B
    /// as the mixer, so a sign error in B would cancel in every flight.
    #[test]
    fn allocation_columns_are_r_cross_f_at_the_documented_angles() {
        let af = Airframe::paper();
        for (layout, deg) in [
            (Layout::X, [45.0, 135.0, 225.0, 315.0]),
            (Layout::Plus, [0.0, 90.0, 180.0, 270.0]),
        ] {
            let b = *Airframe { layout, ..af }.mixer().allocation();
            let spin = [1.0, -1.0, 1.0, -1.0];
            for i in 0..4 {
                let a: f64 = deg[i] * core::f64::consts::PI / 180.0;
                let (sa, ca) = crate::math::sin_cos(a);
                let r = Vector3::new(ca, sa, 0.0) * af.arm_length;
                let tau = r.cross(&Vector3::z());
                let expected = [1.0, tau[0], tau[1], spin[i] * af.torque_ratio()];
                for k in 0..4 {
                    assert!(
                        (b[(k, i)] - expected[k]).abs() < 1e-12,
                        "{layout:?} rotor {}: row {k} = {}, r × F gives {}",
                        i + 1,
                        b[(k, i)],
                        expected[k]
                    );
                }
            }
        }
    }

    #[test]
    fn yaw_torque_sign_follows_spin() {
        let m = Airframe::paper().mixer();
        // Only rotors 1 and 3 (s = +1) turning: positive yaw torque.
        let (_, t) = m.allocate(&[10.0, 0.0, 10.0, 0.0]);
        assert!(t[2] > 0.0 && t[0].abs() < 1e-12 && t[1].abs() < 1e-12);
    }
}
