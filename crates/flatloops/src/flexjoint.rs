//! Robot arms with elastic joints (Spong's reduced model) as four-block
//! instances of the generic [chain](crate::chain): one link and two links.
//!
//! Each joint is a rigid link driven through a torsional spring of stiffness
//! K by a motor (M. W. Spong, "Modeling and control of elastic joint
//! robots", *J. Dyn. Sys., Meas., Control* 109(4), 1987). The reduced model
//! takes each rotor's kinetic energy to be that of its own spin alone,
//! which drops the inertial coupling between motors and links and leaves
//! the system in strict-feedback form. With the link angles q₁ (joint
//! coordinates), the motor angles q₂ (after the gear, so that q₁ = q₂ when
//! the spring is relaxed) and the motor torques u (on the link side of the
//! gear),
//!
//! ```text
//! D(q₁) q̈₁ + C(q₁, q̇₁) q̇₁ + g(q₁) + K (q₁ − q₂) = 0
//! J q̈₂ − K (q₁ − q₂) = u
//! ```
//!
//! with K = diag(kⱼ) and J = diag(Jⱼ) (motor inertias reflected through the
//! gear). D, C, g are those of the rigid arm ([`RigidLinks`]): a
//! [`SingleLink`], or the two-link planar arm of [`crate::arm`].
//!
//! In strict-feedback form with four blocks of dimension N, the number of
//! links (blocks numbered from 0):
//!
//! ```text
//! block 0   x₀ = q₁    ẋ₀ = x₁                                f₀ = 0, g₀ = I
//! block 1   x₁ = q̇₁    ẋ₁ = −D⁻¹(C q̇₁ + g + K q₁) + D⁻¹K x₂   g₁ = D⁻¹K (full)
//! block 2   x₂ = q₂    ẋ₂ = x₃                                f₂ = 0, g₂ = I
//! block 3   x₃ = q̇₂    ẋ₃ = J⁻¹K (q₁ − q₂) + J⁻¹ u            g₃ = J⁻¹ (diagonal)
//! ```
//!
//! The link angle q₁ is the flat output: the successive loops need the
//! reference q₁* with four derivatives, and the virtual controls q̇₁*, q₂*,
//! q̇₂* with their derivatives come out of the chain's Taylor jets. Two
//! inversions are cheaper than the generic solve and are overridden
//! ([`Blocks::invert`]), both exact:
//!
//! ```text
//! block 1   q₂* = q₁ + K⁻¹ (D w + C q̇₁ + g)      (no inverse of D)
//! block 3   u   = J w − K (q₁ − q₂)              (no solve)
//! ```
//!
//! # Conventions and units
//!
//! SI throughout: angles in rad, rates in rad/s, torques in N·m, stiffness
//! in N·m/rad, inertias in kg·m². Angles are measured from the horizontal
//! with gravity along −y, as in [`crate::arm`]: a single link's gravity
//! torque is `m g l_c cos q₁` (Spong's single-link example measures q₁ from
//! the downward vertical and writes `m g l_c sin q₁`; the two differ by a
//! shift of q₁ by π/2).
//!
//! # Example
//!
//! One control evaluation for the two-link flexible arm holding a fixed
//! pose: at rest with each spring wound up by exactly the gravity torque
//! (q₂ = q₁ + K⁻¹g(q₁)), every error vanishes and the motors' torque is the
//! gravity torque.
//!
//! ```
//! use flatloops::chain::{vector_jet, SuccessiveLoops};
//! use flatloops::flexjoint::FlexibleJoint;
//! use nalgebra::{SVector, Vector2};
//!
//! let arm = FlexibleJoint::two_link();
//! let ctl = SuccessiveLoops::new([Vector2::new(4.0, 4.0); 4]).unwrap();
//! let q = Vector2::new(0.3, -0.5);
//! // The reference q₁* and its first four derivatives: a constant pose.
//! let z = Vector2::zeros();
//! let reference = vector_jet::<2, 5>(&[q, z, z, z, z]);
//! let g = arm.links.gravity_torque(&q);
//! let x: [SVector<f64, 2>; 4] = [q, z, q + g.component_div(&arm.stiffness), z];
//! let out = ctl.control(&arm, &x, &reference).unwrap();
//! assert!(out.errors.iter().all(|e| e.norm() < 1e-12));
//! assert!((out.u - g).norm() < 1e-12);
//! ```

use crate::arm::TwoLinkArm;
use crate::chain::{solve, Blocks, Gain, Scalar};
use crate::math::sin_cos;
use crate::trajectory::Signal;
use nalgebra::{Matrix1, Matrix2, SMatrix, SVector, Vector1, Vector2};

/// The rigid-arm part of a flexible-joint arm: `D(q) q̈ + C(q, q̇) q̇ + g(q)`,
/// written generic over the [`Scalar`] so that the chain can evaluate it on
/// jets.
pub trait RigidLinks<const N: usize> {
    /// The inertia matrix D(q) \[kg·m²\] (symmetric, positive definite).
    fn inertia_matrix<S: Scalar>(&self, q: &SVector<S, N>) -> SMatrix<S, N, N>;

    /// The Coriolis matrix C(q, q̇) \[kg·m²/s\] (Christoffel form, so that
    /// Ḋ − 2C is skew-symmetric).
    fn coriolis_matrix<S: Scalar>(&self, q: &SVector<S, N>, qd: &SVector<S, N>)
        -> SMatrix<S, N, N>;

    /// The gravity torque g(q) = ∇P(q) \[N·m\].
    fn gravity_torque<S: Scalar>(&self, q: &SVector<S, N>) -> SVector<S, N>;

    /// The potential energy P(q) \[J\], zero with every centre of mass at y = 0.
    fn potential_energy(&self, q: &SVector<f64, N>) -> f64;

    /// D(q)⁻¹, `None` where D is singular. The default solves for each
    /// column; an arm with a closed form overrides it.
    #[inline]
    fn inverse_inertia<S: Scalar>(&self, q: &SVector<S, N>) -> Option<SMatrix<S, N, N>> {
        let d = self.inertia_matrix(q);
        let mut inv = SMatrix::<S, N, N>::zeros();
        for j in 0..N {
            let mut e = SVector::<S, N>::zeros();
            e[j] = S::one();
            inv.set_column(j, &solve(d, e)?);
        }
        Some(inv)
    }
}

/// One rigid link on a revolute joint, angle q from the horizontal, gravity
/// along −y: `D = I + m l_c²`, `g(q) = m g l_c cos q`, no Coriolis term.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SingleLink {
    /// Link mass m \[kg\].
    pub mass: f64,
    /// Distance l_c from the joint to the centre of mass \[m\].
    pub com: f64,
    /// Inertia about the centre of mass \[kg·m²\].
    pub inertia: f64,
    /// Gravity \[m/s²\].
    pub gravity: f64,
}

impl SingleLink {
    /// A uniform 1 m, 1 kg rod (the links of [`TwoLinkArm::uniform_rods`]):
    /// D = 1/12 + 1/4 = 1/3 kg·m².
    pub const fn uniform_rod() -> Self {
        Self {
            mass: 1.0,
            com: 0.5,
            inertia: 1.0 / 12.0,
            gravity: 9.81,
        }
    }

    /// The inertia about the joint, I + m l_c² \[kg·m²\].
    #[inline]
    pub fn joint_inertia(&self) -> f64 {
        self.inertia + self.mass * self.com * self.com
    }
}

impl RigidLinks<1> for SingleLink {
    #[inline]
    fn inertia_matrix<S: Scalar>(&self, _q: &Vector1<S>) -> Matrix1<S> {
        Matrix1::new(S::constant(self.joint_inertia()))
    }
    #[inline]
    fn coriolis_matrix<S: Scalar>(&self, _q: &Vector1<S>, _qd: &Vector1<S>) -> Matrix1<S> {
        Matrix1::zeros()
    }
    #[inline]
    fn gravity_torque<S: Scalar>(&self, q: &Vector1<S>) -> Vector1<S> {
        let (_, c) = q[0].sin_cos();
        Vector1::new(c * (self.mass * self.gravity * self.com))
    }
    fn potential_energy(&self, q: &Vector1<f64>) -> f64 {
        let (s, _) = sin_cos(q[0]);
        self.mass * self.gravity * self.com * s
    }
    #[inline]
    fn inverse_inertia<S: Scalar>(&self, _q: &Vector1<S>) -> Option<Matrix1<S>> {
        let d = self.joint_inertia();
        (d != 0.0 && d.is_finite()).then(|| Matrix1::new(S::constant(1.0 / d)))
    }
}

/// The two-link planar arm's M, C, G (see [`crate::arm`]).
impl RigidLinks<2> for TwoLinkArm {
    #[inline]
    fn inertia_matrix<S: Scalar>(&self, q: &Vector2<S>) -> Matrix2<S> {
        TwoLinkArm::inertia_matrix(self, q)
    }
    #[inline]
    fn coriolis_matrix<S: Scalar>(&self, q: &Vector2<S>, qd: &Vector2<S>) -> Matrix2<S> {
        TwoLinkArm::coriolis_matrix(self, q, qd)
    }
    #[inline]
    fn gravity_torque<S: Scalar>(&self, q: &Vector2<S>) -> Vector2<S> {
        TwoLinkArm::gravity_torque(self, q)
    }
    fn potential_energy(&self, q: &Vector2<f64>) -> f64 {
        self.energy(q, &Vector2::zeros())
    }
    /// The symmetric 2×2 inverse in closed form.
    #[inline]
    fn inverse_inertia<S: Scalar>(&self, q: &Vector2<S>) -> Option<Matrix2<S>> {
        let m = TwoLinkArm::inertia_matrix(self, q);
        let det = m[(0, 0)] * m[(1, 1)] - m[(0, 1)] * m[(1, 0)];
        if det.value() == 0.0 || !det.value().is_finite() {
            return None;
        }
        Some(Matrix2::new(m[(1, 1)], -m[(0, 1)], -m[(1, 0)], m[(0, 0)]).map(|v| v / det))
    }
}

/// An arm of N links with elastic joints (Spong's reduced model; see the
/// [module documentation](self)). The block states are
/// `x = [q₁, q̇₁, q₂, q̇₂]`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FlexibleJoint<L, const N: usize> {
    /// The rigid links: D, C, g.
    pub links: L,
    /// Joint stiffnesses, the diagonal of K \[N·m/rad\], > 0.
    pub stiffness: SVector<f64, N>,
    /// Motor inertias reflected through the gear, the diagonal of J
    /// \[kg·m²\], > 0.
    pub motor_inertia: SVector<f64, N>,
}

/// One link on an elastic joint.
pub type FlexibleLink = FlexibleJoint<SingleLink, 1>;

/// The two-link planar arm with elastic joints.
pub type FlexibleTwoLink = FlexibleJoint<TwoLinkArm, 2>;

impl FlexibleJoint<SingleLink, 1> {
    /// A uniform 1 m, 1 kg rod ([`SingleLink::uniform_rod`]) on a joint of
    /// stiffness 100 N·m/rad with a reflected motor inertia of 0.1 kg·m².
    ///
    /// These numbers are chosen here, not taken from a publication: the
    /// elastic modes, √(k/D) ≈ 17 rad/s for the locked motor and √(k/J) ≈
    /// 32 rad/s for the locked link, lie within a decade of the tracking
    /// bandwidth, where the flexibility cannot be ignored.
    pub fn single_link() -> Self {
        Self {
            links: SingleLink::uniform_rod(),
            stiffness: Vector1::new(100.0),
            motor_inertia: Vector1::new(0.1),
        }
    }
}

impl FlexibleJoint<TwoLinkArm, 2> {
    /// The crate's two uniform rods ([`TwoLinkArm::uniform_rods`]) on joints
    /// of stiffness 100 N·m/rad with reflected motor inertias of 0.1 kg·m²
    /// (chosen here, as for [`FlexibleJoint::single_link`]).
    pub fn two_link() -> Self {
        Self {
            links: TwoLinkArm::uniform_rods(),
            stiffness: Vector2::new(100.0, 100.0),
            motor_inertia: Vector2::new(0.1, 0.1),
        }
    }
}

/// The reference the example, the shipped scenario and the tests fly by
/// default: link 1 about 30° above the downward vertical, link 2 bent, each
/// swinging on its own period \[rad\].
pub const TWO_LINK_REFERENCE: [Signal; 2] = [
    Signal::Sine {
        offset: -core::f64::consts::FRAC_PI_2 + 0.5,
        amplitude: 0.3,
        period: 2.5,
        phase: 0.0,
    },
    Signal::Sine {
        offset: 0.6,
        amplitude: 0.4,
        period: 1.7,
        phase: 1.0,
    },
];

impl<L: RigidLinks<N>, const N: usize> FlexibleJoint<L, N> {
    /// Checks that every stiffness and motor inertia is finite and > 0; on
    /// failure, the parameter's name and value.
    pub fn check(&self) -> Result<(), (&'static str, f64)> {
        for (name, v) in [
            ("stiffness", &self.stiffness),
            ("motor_inertia", &self.motor_inertia),
        ] {
            if let Some(&bad) = v.iter().find(|&&k| !(k.is_finite() && k > 0.0)) {
                return Err((name, bad));
            }
        }
        Ok(())
    }

    /// The spring torque on the links, K (q₂ − q₁) \[N·m\].
    #[inline]
    pub fn spring_torque<S: Scalar>(
        &self,
        q1: &SVector<S, N>,
        q2: &SVector<S, N>,
    ) -> SVector<S, N> {
        (q2 - q1).zip_map(&self.stiffness, |d, k| d * k)
    }

    /// The link acceleration `q̈₁ = D⁻¹[K(q₂ − q₁) − C q̇₁ − g]`; `None` where
    /// D is singular.
    #[inline]
    pub fn link_acceleration<S: Scalar>(
        &self,
        q1: &SVector<S, N>,
        q1d: &SVector<S, N>,
        q2: &SVector<S, N>,
    ) -> Option<SVector<S, N>> {
        let rhs = self.spring_torque(q1, q2)
            - self.links.coriolis_matrix(q1, q1d) * q1d
            - self.links.gravity_torque(q1);
        solve(self.links.inertia_matrix(q1), rhs)
    }

    /// The motor acceleration `q̈₂ = J⁻¹[u − K(q₂ − q₁)]`.
    #[inline]
    pub fn motor_acceleration<S: Scalar>(
        &self,
        q1: &SVector<S, N>,
        q2: &SVector<S, N>,
        u: &SVector<S, N>,
    ) -> SVector<S, N> {
        (u - self.spring_torque(q1, q2)).zip_map(&self.motor_inertia, |v, j| v / j)
    }

    /// The rate of the state `x = [q₁, q̇₁, q₂, q̇₂]` under the motor torques
    /// u; `None` where D is singular.
    pub fn state_rate(
        &self,
        x: &[SVector<f64, N>; 4],
        u: &SVector<f64, N>,
    ) -> Option<[SVector<f64, N>; 4]> {
        let [q1, q1d, q2, q2d] = x;
        Some([
            *q1d,
            self.link_acceleration(q1, q1d, q2)?,
            *q2d,
            self.motor_acceleration(q1, q2, u),
        ])
    }

    /// The total energy \[J\]: the links' and motors' kinetic energy, the
    /// potential energy of gravity and of the springs. Along the motion its
    /// rate is the motors' power, `Ė = q̇₂ᵀu`.
    pub fn energy(&self, x: &[SVector<f64, N>; 4]) -> f64 {
        let [q1, q1d, q2, q2d] = x;
        let links = 0.5 * q1d.dot(&(self.links.inertia_matrix(q1) * q1d));
        let motors = 0.5 * q2d.dot(&q2d.component_mul(&self.motor_inertia));
        let d = q1 - q2;
        let springs = 0.5 * d.dot(&d.component_mul(&self.stiffness));
        links + motors + springs + self.links.potential_energy(q1)
    }
}

/// Blocks 0 and 2 are kinematic, block 1 the links' dynamics with the motor
/// angle as input, block 3 the motors' dynamics with the torque as input.
impl<L: RigidLinks<N>, const N: usize> Blocks<N, 4> for FlexibleJoint<L, N> {
    fn drift<S: Scalar>(&self, i: usize, x: &[SVector<S, N>]) -> SVector<S, N> {
        match i {
            // f₁ = −D⁻¹(C q̇₁ + g + K q₁): the link acceleration with q₂ = 0.
            1 => self
                .link_acceleration(&x[0], &x[1], &SVector::zeros())
                .unwrap_or(SVector::repeat(S::constant(f64::NAN))),
            // f₃ = J⁻¹K(q₁ − q₂).
            3 => self.motor_acceleration(&x[0], &x[2], &SVector::zeros()),
            _ => SVector::zeros(),
        }
    }

    fn gain<S: Scalar>(&self, i: usize, x: &[SVector<S, N>]) -> Gain<S, N> {
        match i {
            // g₁ = D⁻¹K: D⁻¹ with its columns scaled by the stiffnesses.
            1 => {
                let mut m = self
                    .links
                    .inverse_inertia(&x[0])
                    .unwrap_or(SMatrix::repeat(S::constant(f64::NAN)));
                for j in 0..N {
                    let k = self.stiffness[j];
                    m.column_mut(j).apply(|v| *v = *v * k);
                }
                Gain::Full(m)
            }
            3 => Gain::Diagonal(self.motor_inertia.map(|j| S::constant(1.0 / j))),
            _ => Gain::Identity,
        }
    }

    fn invert<S: Scalar>(
        &self,
        i: usize,
        x: &[SVector<S, N>],
        w: &SVector<S, N>,
    ) -> Option<SVector<S, N>> {
        match i {
            // D w + C q̇₁ + g + K q₁ = K q₂: q₂ = q₁ + K⁻¹(D w + C q̇₁ + g).
            1 => {
                if self.stiffness.iter().any(|&k| k == 0.0 || !k.is_finite()) {
                    return None;
                }
                let (q1, q1d) = (&x[0], &x[1]);
                let torque = self.links.inertia_matrix(q1) * w
                    + self.links.coriolis_matrix(q1, q1d) * q1d
                    + self.links.gravity_torque(q1);
                Some(q1 + torque.zip_map(&self.stiffness, |t, k| t / k))
            }
            // J w = K(q₁ − q₂) + u: u = J w − K(q₁ − q₂).
            3 => Some(
                w.zip_map(&self.motor_inertia, |v, j| v * j) + self.spring_torque(&x[0], &x[2]),
            ),
            _ => Some(*w),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::chain::Taylor;

    /// The two-link arm's D, C, g without its closed-form inverse, so that
    /// the trait's default column-by-column solve is the one used.
    struct Plain(TwoLinkArm);

    impl RigidLinks<2> for Plain {
        fn inertia_matrix<S: Scalar>(&self, q: &Vector2<S>) -> Matrix2<S> {
            self.0.inertia_matrix(q)
        }
        fn coriolis_matrix<S: Scalar>(&self, q: &Vector2<S>, qd: &Vector2<S>) -> Matrix2<S> {
            self.0.coriolis_matrix(q, qd)
        }
        fn gravity_torque<S: Scalar>(&self, q: &Vector2<S>) -> Vector2<S> {
            self.0.gravity_torque(q)
        }
        fn potential_energy(&self, q: &Vector2<f64>) -> f64 {
            RigidLinks::potential_energy(&self.0, q)
        }
    }

    #[test]
    fn default_inverse_inertia_equals_the_closed_form() {
        let arm = TwoLinkArm::uniform_rods();
        for s in [-2.0, 0.3, 1.9] {
            let q = Vector2::new(
                Taylor::<3>::new([s, 0.4, -0.2]),
                Taylor::new([0.5 - s, 1.1, 0.3]),
            );
            let a = RigidLinks::inverse_inertia(&arm, &q).unwrap();
            let b = Plain(arm).inverse_inertia(&q).unwrap();
            let id = a * arm.inertia_matrix(&q);
            for r in 0..2 {
                for c in 0..2 {
                    for k in 0..3 {
                        assert!((a[(r, c)].c[k] - b[(r, c)].c[k]).abs() < 1e-13);
                        let want = if r == c && k == 0 { 1.0 } else { 0.0 };
                        assert!((id[(r, c)].c[k] - want).abs() < 1e-13);
                    }
                }
            }
        }
    }

    #[test]
    fn presets_pass_the_check_and_bad_values_do_not() {
        assert_eq!(FlexibleJoint::single_link().check(), Ok(()));
        assert_eq!(FlexibleJoint::two_link().check(), Ok(()));
        let mut arm = FlexibleJoint::two_link();
        arm.stiffness[1] = 0.0;
        assert_eq!(arm.check(), Err(("stiffness", 0.0)));
        let mut arm = FlexibleJoint::single_link();
        arm.motor_inertia[0] = f64::INFINITY;
        assert_eq!(arm.check(), Err(("motor_inertia", f64::INFINITY)));
        // A zero stiffness leaves block 1 without an inverse.
        let mut arm = FlexibleJoint::single_link();
        arm.stiffness[0] = 0.0;
        let x = [Vector1::new(0.1), Vector1::new(0.2)];
        assert_eq!(arm.invert(1, &x, &Vector1::new(0.0)), None);
    }
}
