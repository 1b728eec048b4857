//! Vehicle parameters and the drag model.
//!
//! All quantities are SI: kilograms, metres, seconds, kg·m² for inertia.
//!
//! The named vehicles are listed once, in [`Preset`]; every controller's
//! default gains are tabled per preset and chosen for a vehicle by
//! [`Preset::nearest`].

use nalgebra::Vector3;

/// How the aerodynamic force `A` of the translational dynamics is modelled.
///
/// The paper prints `A = −K·ξ`, a force proportional to *position* (its
/// eq. (15), see ERRATA); a drag proportional to velocity, `A = −K·ξ̇`, is the
/// physical reading. Which one a scenario uses is always an explicit setting.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(rename_all = "lowercase"))]
pub enum DragModel {
    /// `A = −diag(Kx, Ky, Kz)·[x, y, z]`, as printed in the paper.
    Position,
    /// `A = −diag(Kx, Ky, Kz)·[ẋ, ẏ, ż]`, linear drag on inertial velocity.
    Velocity,
}

impl DragModel {
    /// Which derivative of the position the force depends on: 0 for
    /// [`Position`](Self::Position), 1 for [`Velocity`](Self::Velocity).
    #[inline]
    pub const fn order(self) -> usize {
        match self {
            Self::Position => 0,
            Self::Velocity => 1,
        }
    }
}

/// Rigid-body and aerodynamic parameters of a quadrotor.
///
/// Inertia is diagonal in the body frame, as the paper's eq. (9) assumes.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields))]
pub struct Vehicle {
    /// Mass m \[kg\].
    pub mass: f64,
    /// Gravitational acceleration g \[m/s²\], acting along −z.
    pub gravity: f64,
    /// Aerodynamic coefficient along x, Kx \[N/m or N·s/m, by drag model\].
    pub kx: f64,
    /// Aerodynamic coefficient along y, Ky.
    pub ky: f64,
    /// Aerodynamic coefficient along z, Kz.
    pub kz: f64,
    /// Moment of inertia about body x, Ixx \[kg·m²\].
    pub ixx: f64,
    /// Moment of inertia about body y, Iyy \[kg·m²\].
    pub iyy: f64,
    /// Moment of inertia about body z, Izz \[kg·m²\].
    pub izz: f64,
}

impl Vehicle {
    /// The paper's vehicle (section 4): m = 40 kg, g = 10 m/s²,
    /// Kx = Ky = Kz = 1.1, Ixx = Iyy = Izz = 10.6 kg·m².
    ///
    /// The paper also lists products of inertia of 0.6 kg·m²; its model (eq. 9)
    /// assumes a diagonal inertia and never uses them, so neither does this preset.
    pub const fn paper() -> Self {
        Self {
            mass: 40.0,
            gravity: 10.0,
            kx: 1.1,
            ky: 1.1,
            kz: 1.1,
            ixx: 10.6,
            iyy: 10.6,
            izz: 10.6,
        }
    }

    /// A Crazyflie 2.x class nano quadrotor.
    ///
    /// Mass and inertia from the system identification of J. Förster,
    /// "System Identification of the Crazyflie 2.0 Nano Quadrocopter",
    /// BSc thesis, ETH Zürich, 2015: m = 0.027 kg,
    /// Ixx = 1.395e-5, Iyy = 1.436e-5, Izz = 2.173e-5 kg·m².
    /// Linear drag for the `Velocity` drag model is the rotor-induced drag
    /// identified there, K_aero = diag(10.25, 10.25, 7.74)·10⁻⁷ kg/rad, times the
    /// sum of the four rotor speeds at hover. With the thrust coefficient of
    /// [`Airframe::crazyflie`](crate::quadrotor::mixer::Airframe::crazyflie),
    /// k_f = 1.714·10⁻⁸ N·s², a rotor gives m·g/4 at √(m g / 4 k_f) ≈ 1965 rad/s,
    /// so the sum is ≈ 7.86·10³ rad/s and
    /// Kx = Ky ≈ 8.06·10⁻³, Kz ≈ 6.08·10⁻³ N·s/m.
    pub const fn crazyflie() -> Self {
        Self {
            mass: 0.027,
            gravity: 9.81,
            kx: 8.06e-3,
            ky: 8.06e-3,
            kz: 6.08e-3,
            ixx: 1.395e-5,
            iyy: 1.436e-5,
            izz: 2.173e-5,
        }
    }

    /// The aerodynamic coefficients as `[Kx, Ky, Kz]`.
    pub const fn drag(&self) -> [f64; 3] {
        [self.kx, self.ky, self.kz]
    }

    /// The aerodynamic acceleration `A/m` at position `p` \[m\] and velocity
    /// `v` \[m/s\]: `−(K/m)∘p` or `−(K/m)∘v` by drag model \[m/s²\].
    #[inline]
    pub fn drag_acceleration(
        &self,
        model: DragModel,
        p: &Vector3<f64>,
        v: &Vector3<f64>,
    ) -> Vector3<f64> {
        crate::quadrotor::drag_acceleration(self, model, p, v)
    }

    /// The principal inertias as `[Ixx, Iyy, Izz]`.
    pub const fn inertia(&self) -> [f64; 3] {
        [self.ixx, self.iyy, self.izz]
    }

    /// Checks that every parameter is finite and physically meaningful
    /// (mass, gravity and inertias > 0, drag ≥ 0). Returns the offending
    /// field's name and value on failure.
    pub fn check(&self) -> Result<(), (&'static str, f64)> {
        let positive = [
            ("mass", self.mass),
            ("gravity", self.gravity),
            ("ixx", self.ixx),
            ("iyy", self.iyy),
            ("izz", self.izz),
        ];
        for (name, v) in positive {
            if !(v.is_finite() && v > 0.0) {
                return Err((name, v));
            }
        }
        for (name, v) in [("kx", self.kx), ("ky", self.ky), ("kz", self.kz)] {
            if !(v.is_finite() && v >= 0.0) {
                return Err((name, v));
            }
        }
        Ok(())
    }
}

impl Default for Vehicle {
    fn default() -> Self {
        Self::paper()
    }
}

/// The named vehicles: the parameter sets [`Vehicle::paper`] and
/// [`Vehicle::crazyflie`], and the key under which every controller tables
/// its default gains.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(rename_all = "lowercase"))]
pub enum Preset {
    /// The paper's 40 kg vehicle, [`Vehicle::paper`].
    Paper,
    /// A Crazyflie 2.x class nano quadrotor, [`Vehicle::crazyflie`].
    Crazyflie,
}

impl Preset {
    /// Every preset, lightest last.
    pub const ALL: [Preset; 2] = [Preset::Paper, Preset::Crazyflie];

    /// The preset's parameters.
    pub const fn vehicle(self) -> Vehicle {
        match self {
            Self::Paper => Vehicle::paper(),
            Self::Crazyflie => Vehicle::crazyflie(),
        }
    }

    /// The name in files and tables (`"paper"`, `"crazyflie"`).
    pub const fn name(self) -> &'static str {
        match self {
            Self::Paper => "paper",
            Self::Crazyflie => "crazyflie",
        }
    }

    /// The preset nearest to `vehicle` in mass on a log scale: a vehicle
    /// of a preset's mass, or within a factor of √(40 / 0.027) ≈ 38 of it
    /// (the boundary is √(40 · 0.027) ≈ 1.04 kg), gets that preset's
    /// gains. A non-finite or non-positive mass gets [`Preset::Paper`].
    pub fn nearest(vehicle: &Vehicle) -> Self {
        let boundary = Vehicle::paper().mass * Vehicle::crazyflie().mass;
        // m < √(m_paper · m_cf)  ⇔  m² < m_paper · m_cf (both > 0).
        let m = vehicle.mass;
        if m > 0.0 && m * m < boundary {
            Self::Crazyflie
        } else {
            Self::Paper
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn presets_are_their_vehicles_and_the_nearest_by_mass() {
        for p in Preset::ALL {
            assert_eq!(Preset::nearest(&p.vehicle()), p, "{}", p.name());
        }
        let with_mass = |mass| Vehicle {
            mass,
            ..Vehicle::paper()
        };
        assert_eq!(Preset::nearest(&with_mass(0.5)), Preset::Crazyflie);
        assert_eq!(Preset::nearest(&with_mass(2.0)), Preset::Paper);
        assert_eq!(Preset::nearest(&with_mass(f64::NAN)), Preset::Paper);
    }
}
