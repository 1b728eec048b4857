//! Flatness-based control in successive loops, written once for any
//! two-block strict-feedback system.
//!
//! A system in strict-feedback (triangular) form with two blocks of dimension N,
//!
//! ```text
//! ẋ₁ = f₁(x₁)      + g₁(x₁)·x₂
//! ẋ₂ = f₂(x₁, x₂)  + g₂(x₁, x₂)·u
//! ```
//!
//! is controlled by inverting each block in turn. With setpoint x₁*(t) and its
//! derivatives, and positive diagonal gains K₁, K₂:
//!
//! ```text
//! x₂*  = g₁⁻¹ [ẋ₁* − f₁ − K₁(x₁ − x₁*)]                      (paper eq. 28, corrected)
//! ẋ₂*  = g₁⁻¹ [ẍ₁* − ḟ₁ − ġ₁x₂* − K₁(ẋ₁ − ẋ₁*)],  ẋ₁ = f₁ + g₁x₂   (exact)
//! u    = g₂⁻¹ [ẋ₂* − f₂ − K₂(x₂ − x₂*)]                      (paper eq. 29, corrected)
//! ```
//!
//! The virtual control x₂* of block 1 is the setpoint of block 2. With an
//! exact model the errors e₁ = x₁ − x₁*, e₂ = x₂ − x₂* obey
//! ė₁ = −K₁e₁ + g₁e₂, ė₂ = −K₂e₂ (ERRATA, eq. 30): the cascade converges for any
//! positive gains, although the paper's Lyapunov function need not decrease
//! (see [`crate::lyapunov`]).
//!
//! Two blocks are what the exact derivative of a virtual control needs when
//! only first derivatives of f₁ and g₁ are available. Systems with more
//! blocks compose chains: the realizable quadrotor puts an explicit thrust
//! inversion between a translational and a rotational chain.
//!
//! # Example
//!
//! A double integrator, ẋ₁ = x₂, ẋ₂ = u, is the simplest instance:
//!
//! ```
//! use flatloops::chain::{SetpointJet, StrictFeedback, SuccessiveLoops};
//! use nalgebra::{SMatrix, SVector};
//!
//! struct DoubleIntegrator;
//! impl StrictFeedback<1> for DoubleIntegrator {
//!     fn f1(&self, _: &SVector<f64, 1>) -> SVector<f64, 1> { SVector::zeros() }
//!     fn g1(&self, _: &SVector<f64, 1>) -> SMatrix<f64, 1, 1> { SMatrix::identity() }
//!     fn block1_rate(&self, _: &SVector<f64, 1>, _: &SVector<f64, 1>, _: &SVector<f64, 1>)
//!         -> SVector<f64, 1> { SVector::zeros() }
//!     fn f2(&self, _: &SVector<f64, 1>, _: &SVector<f64, 1>) -> SVector<f64, 1> { SVector::zeros() }
//!     fn g2(&self, _: &SVector<f64, 1>, _: &SVector<f64, 1>) -> SMatrix<f64, 1, 1> { SMatrix::identity() }
//! }
//!
//! let ctl = SuccessiveLoops::new(SVector::from([2.0]), SVector::from([3.0])).unwrap();
//! let sp = SetpointJet { x: SVector::from([1.0]), dx: SVector::zeros(), ddx: SVector::zeros() };
//! let out = ctl.control(&DoubleIntegrator, &SVector::zeros(), &SVector::zeros(), &sp).unwrap();
//! // x₂* = −K₁(0 − 1) = 2, ẋ₂* = −K₁·ẋ₁ = 0, u = −K₂(0 − 2) = 6.
//! assert_eq!(out.x2_star[0], 2.0);
//! assert_eq!(out.u[0], 6.0);
//! ```

use nalgebra::{SMatrix, SVector};

/// A two-block strict-feedback system (see the module documentation).
///
/// Implementors give f₁, g₁, f₂, g₂ and the exact time derivative of block 1's
/// terms along the motion. The solves default to Gaussian elimination; override them where
/// the structure gives a cheaper exact inverse.
pub trait StrictFeedback<const N: usize> {
    /// Drift of block 1, f₁(x₁).
    fn f1(&self, x1: &SVector<f64, N>) -> SVector<f64, N>;
    /// Input matrix of block 1, g₁(x₁).
    fn g1(&self, x1: &SVector<f64, N>) -> SMatrix<f64, N, N>;
    /// `d/dt f₁(x₁) + (d/dt g₁(x₁))·v` along `ẋ₁ = x1_dot`, exactly.
    fn block1_rate(
        &self,
        x1: &SVector<f64, N>,
        x1_dot: &SVector<f64, N>,
        v: &SVector<f64, N>,
    ) -> SVector<f64, N>;
    /// Drift of block 2, f₂(x₁, x₂).
    fn f2(&self, x1: &SVector<f64, N>, x2: &SVector<f64, N>) -> SVector<f64, N>;
    /// Input matrix of block 2, g₂(x₁, x₂).
    fn g2(&self, x1: &SVector<f64, N>, x2: &SVector<f64, N>) -> SMatrix<f64, N, N>;

    /// Solves `g₁(x₁)·y = rhs`; `None` where g₁ is singular.
    fn g1_solve(&self, x1: &SVector<f64, N>, rhs: &SVector<f64, N>) -> Option<SVector<f64, N>> {
        solve(self.g1(x1), *rhs)
    }
    /// Solves `g₂(x₁, x₂)·u = rhs`; `None` where g₂ is singular.
    fn g2_solve(
        &self,
        x1: &SVector<f64, N>,
        x2: &SVector<f64, N>,
        rhs: &SVector<f64, N>,
    ) -> Option<SVector<f64, N>> {
        solve(self.g2(x1, x2), *rhs)
    }
    /// Solves `f₂(x₁, x₂) + g₂(x₁, x₂)·u = w` for the real input u: the last
    /// block's inversion. Defaults to `g₂⁻¹(w − f₂)`; override where the
    /// structure gives it cheaper (the quadrotor: `τ = M w + C η̇`, no solve).
    fn invert_block2(
        &self,
        x1: &SVector<f64, N>,
        x2: &SVector<f64, N>,
        w: &SVector<f64, N>,
    ) -> Option<SVector<f64, N>> {
        self.g2_solve(x1, x2, &(w - self.f2(x1, x2)))
    }
    /// Block 1's velocity `ẋ₁ = f₁ + g₁ x₂`.
    fn block1_velocity(&self, x1: &SVector<f64, N>, x2: &SVector<f64, N>) -> SVector<f64, N> {
        self.f1(x1) + self.g1(x1) * x2
    }
    /// Block 2's velocity `ẋ₂ = f₂ + g₂ u` (the open-loop model).
    fn block2_velocity(
        &self,
        x1: &SVector<f64, N>,
        x2: &SVector<f64, N>,
        u: &SVector<f64, N>,
    ) -> SVector<f64, N> {
        self.f2(x1, x2) + self.g2(x1, x2) * u
    }
}

/// A second-order (mechanical) system `q̈ = f(q, q̇) + g(q, q̇)·u`: the chain
/// with x₁ = q, x₂ = q̇, f₁ = 0 and g₁ = I. Every `SecondOrder` is a
/// [`StrictFeedback`] through the blanket implementation below, so such a
/// system only states its dynamics (the quadrotor's paper form, the two-link
/// arm, and the realizable loop's translational and rotational chains).
pub trait SecondOrder<const N: usize> {
    /// The drift `f(q, q̇)`: q̈ with zero input.
    fn drift(&self, q: &SVector<f64, N>, qd: &SVector<f64, N>) -> SVector<f64, N>;
    /// The input matrix `g(q, q̇)`.
    fn input_matrix(&self, q: &SVector<f64, N>, qd: &SVector<f64, N>) -> SMatrix<f64, N, N>;
    /// Solves `g(q, q̇)·u = rhs`; defaults to Gaussian elimination.
    fn input_solve(
        &self,
        q: &SVector<f64, N>,
        qd: &SVector<f64, N>,
        rhs: &SVector<f64, N>,
    ) -> Option<SVector<f64, N>> {
        solve(self.input_matrix(q, qd), *rhs)
    }
    /// Solves `f + g·u = w` for u; defaults to `g⁻¹(w − f)`.
    fn invert(
        &self,
        q: &SVector<f64, N>,
        qd: &SVector<f64, N>,
        w: &SVector<f64, N>,
    ) -> Option<SVector<f64, N>> {
        self.input_solve(q, qd, &(w - self.drift(q, qd)))
    }
}

impl<const N: usize, T: SecondOrder<N> + ?Sized> StrictFeedback<N> for T {
    #[inline]
    fn f1(&self, _: &SVector<f64, N>) -> SVector<f64, N> {
        SVector::zeros()
    }
    #[inline]
    fn g1(&self, _: &SVector<f64, N>) -> SMatrix<f64, N, N> {
        SMatrix::identity()
    }
    #[inline]
    fn block1_rate(
        &self,
        _: &SVector<f64, N>,
        _: &SVector<f64, N>,
        _: &SVector<f64, N>,
    ) -> SVector<f64, N> {
        SVector::zeros()
    }
    #[inline]
    fn f2(&self, q: &SVector<f64, N>, qd: &SVector<f64, N>) -> SVector<f64, N> {
        self.drift(q, qd)
    }
    #[inline]
    fn g2(&self, q: &SVector<f64, N>, qd: &SVector<f64, N>) -> SMatrix<f64, N, N> {
        self.input_matrix(q, qd)
    }
    #[inline]
    fn g1_solve(&self, _: &SVector<f64, N>, rhs: &SVector<f64, N>) -> Option<SVector<f64, N>> {
        Some(*rhs)
    }
    #[inline]
    fn g2_solve(
        &self,
        q: &SVector<f64, N>,
        qd: &SVector<f64, N>,
        rhs: &SVector<f64, N>,
    ) -> Option<SVector<f64, N>> {
        self.input_solve(q, qd, rhs)
    }
    #[inline]
    fn invert_block2(
        &self,
        q: &SVector<f64, N>,
        qd: &SVector<f64, N>,
        w: &SVector<f64, N>,
    ) -> Option<SVector<f64, N>> {
        self.invert(q, qd, w)
    }
    #[inline]
    fn block1_velocity(&self, _: &SVector<f64, N>, qd: &SVector<f64, N>) -> SVector<f64, N> {
        *qd
    }
}

/// A setpoint for block 1 with its first two time derivatives.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SetpointJet<const N: usize> {
    /// x₁*(t)
    pub x: SVector<f64, N>,
    /// ẋ₁*(t)
    pub dx: SVector<f64, N>,
    /// ẍ₁*(t)
    pub ddx: SVector<f64, N>,
}

/// Everything one step of the successive loops computes.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LoopOutput<const N: usize> {
    /// The real input u.
    pub u: SVector<f64, N>,
    /// Block 1's virtual control, block 2's setpoint, x₂*.
    pub x2_star: SVector<f64, N>,
    /// Its exact time derivative ẋ₂*.
    pub x2_star_dot: SVector<f64, N>,
    /// e₁ = x₁ − x₁*.
    pub e1: SVector<f64, N>,
    /// e₂ = x₂ − x₂*.
    pub e2: SVector<f64, N>,
}

/// Why a control step could not be computed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
pub enum ChainError {
    /// A gain was not a finite positive number.
    #[error("gain K{block}[{index}] must be finite and > 0")]
    BadGain {
        /// 1 or 2.
        block: u8,
        /// Index on the diagonal.
        index: usize,
    },
    /// g₁ or g₂ could not be inverted at the current state.
    #[error("input matrix g{block} is singular at this state")]
    Singular {
        /// 1 or 2.
        block: u8,
    },
}

/// The two-loop controller with positive diagonal gains K₁, K₂.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SuccessiveLoops<const N: usize> {
    k1: SVector<f64, N>,
    k2: SVector<f64, N>,
}

impl<const N: usize> SuccessiveLoops<N> {
    /// Builds the controller from the diagonals of K₁ and K₂, each of which
    /// must be finite and strictly positive.
    pub fn new(k1: SVector<f64, N>, k2: SVector<f64, N>) -> Result<Self, ChainError> {
        for (block, k) in [(1u8, &k1), (2u8, &k2)] {
            if let Some(index) = k.iter().position(|&v| !(v.is_finite() && v > 0.0)) {
                return Err(ChainError::BadGain { block, index });
            }
        }
        Ok(Self { k1, k2 })
    }

    /// Diagonal of K₁.
    pub fn k1(&self) -> &SVector<f64, N> {
        &self.k1
    }

    /// Diagonal of K₂.
    pub fn k2(&self) -> &SVector<f64, N> {
        &self.k2
    }

    /// One evaluation of the control law at state (x₁, x₂) and setpoint `sp`.
    #[inline]
    pub fn control<S: StrictFeedback<N> + ?Sized>(
        &self,
        sys: &S,
        x1: &SVector<f64, N>,
        x2: &SVector<f64, N>,
        sp: &SetpointJet<N>,
    ) -> Result<LoopOutput<N>, ChainError> {
        let e1 = x1 - sp.x;
        let f1 = sys.f1(x1);
        let x2_star = sys
            .g1_solve(x1, &(sp.dx - f1 - self.k1.component_mul(&e1)))
            .ok_or(ChainError::Singular { block: 1 })?;
        let x1_dot = sys.block1_velocity(x1, x2);
        let e1_dot = x1_dot - sp.dx;
        let rate = sys.block1_rate(x1, &x1_dot, &x2_star);
        let x2_star_dot = sys
            .g1_solve(x1, &(sp.ddx - rate - self.k1.component_mul(&e1_dot)))
            .ok_or(ChainError::Singular { block: 1 })?;
        let e2 = x2 - x2_star;
        let u = sys
            .invert_block2(x1, x2, &(x2_star_dot - self.k2.component_mul(&e2)))
            .ok_or(ChainError::Singular { block: 2 })?;
        Ok(LoopOutput {
            u,
            x2_star,
            x2_star_dot,
            e1,
            e2,
        })
    }
}

/// Solves `a·x = b` by Gaussian elimination with partial pivoting (const-generic,
/// no allocation). `None` if a pivot is zero or not finite.
pub fn solve<const N: usize>(
    mut a: SMatrix<f64, N, N>,
    mut b: SVector<f64, N>,
) -> Option<SVector<f64, N>> {
    for col in 0..N {
        let mut piv = col;
        for r in col + 1..N {
            if a[(r, col)].abs() > a[(piv, col)].abs() {
                piv = r;
            }
        }
        let p = a[(piv, col)];
        if p == 0.0 || !p.is_finite() {
            return None;
        }
        if piv != col {
            a.swap_rows(piv, col);
            b.swap_rows(piv, col);
        }
        for r in col + 1..N {
            let f = a[(r, col)] / p;
            for c in col..N {
                a[(r, c)] -= f * a[(col, c)];
            }
            b[r] -= f * b[col];
        }
    }
    for col in (0..N).rev() {
        let mut s = b[col];
        for c in col + 1..N {
            s -= a[(col, c)] * b[c];
        }
        b[col] = s / a[(col, col)];
    }
    Some(b)
}
