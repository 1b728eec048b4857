//! The input matrix gᵢ of a block, with its structure, and the generic solve.

use super::scalar::Scalar;
use nalgebra::{SMatrix, SVector};

/// A block's input matrix gᵢ, stated with its structure so that the chain
/// multiplies and solves with it at the cost the structure allows.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Gain<S: Scalar, const N: usize> {
    /// gᵢ = I (kinematic blocks: ẋᵢ = xᵢ₊₁ + fᵢ).
    Identity,
    /// gᵢ = diag(d).
    Diagonal(SVector<S, N>),
    /// A general square gᵢ.
    Full(SMatrix<S, N, N>),
}

impl<S: Scalar, const N: usize> Gain<S, N> {
    /// `gᵢ · v`.
    #[inline(always)]
    pub fn apply(&self, v: &SVector<S, N>) -> SVector<S, N> {
        match self {
            Gain::Identity => *v,
            Gain::Diagonal(d) => d.component_mul(v),
            Gain::Full(m) => m * v,
        }
    }

    /// Solves `gᵢ · y = rhs`; `None` where gᵢ is singular (a zero or
    /// non-finite pivot).
    #[inline(always)]
    pub fn solve(&self, rhs: &SVector<S, N>) -> Option<SVector<S, N>> {
        match self {
            Gain::Identity => Some(*rhs),
            Gain::Diagonal(d) => {
                let mut y = *rhs;
                for i in 0..N {
                    let p = d[i].value();
                    if p == 0.0 || !p.is_finite() {
                        return None;
                    }
                    y[i] /= d[i];
                }
                Some(y)
            }
            Gain::Full(m) => solve(*m, *rhs),
        }
    }

    /// The matrix itself.
    pub fn matrix(&self) -> SMatrix<S, N, N> {
        match self {
            Gain::Identity => SMatrix::identity(),
            Gain::Diagonal(d) => SMatrix::from_diagonal(d),
            Gain::Full(m) => *m,
        }
    }
}

/// Solves `a·x = b` by Gaussian elimination with partial pivoting on the
/// values (const-generic, no allocation), over any [`Scalar`]: on jets it
/// solves for the value and every derivative at once. `None` if a pivot is
/// zero or not finite.
pub fn solve<S: Scalar, const N: usize>(
    mut a: SMatrix<S, N, N>,
    mut b: SVector<S, N>,
) -> Option<SVector<S, N>> {
    for col in 0..N {
        let mut piv = col;
        for r in col + 1..N {
            if a[(r, col)].value().abs() > a[(piv, col)].value().abs() {
                piv = r;
            }
        }
        let p = a[(piv, col)];
        if p.value() == 0.0 || !p.value().is_finite() {
            return None;
        }
        if piv != col {
            a.swap_rows(piv, col);
            b.swap_rows(piv, col);
        }
        for r in col + 1..N {
            let f = a[(r, col)] / p;
            for c in col..N {
                let t = a[(col, c)];
                a[(r, c)] -= f * t;
            }
            let t = b[col];
            b[r] -= f * t;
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
