//! The one trait a strict-feedback system implements.

use super::gain::Gain;
use super::scalar::Scalar;
use nalgebra::SVector;

/// A system in strict-feedback form with `B` blocks of dimension `N`:
///
/// ```text
/// ẋᵢ = fᵢ(x₀ … xᵢ) + gᵢ(x₀ … xᵢ) · xᵢ₊₁      i = 0 … B−2
/// ẋ_{B−1} = f_{B−1}(x₀ … x_{B−1}) + g_{B−1}(x₀ … x_{B−1}) · u
/// ```
///
/// (blocks are numbered from 0 in code, from 1 in the papers). Each method
/// is written once, generic over the [`Scalar`]: the chain calls it on
/// `f64` where values suffice and on [`Taylor`](super::Taylor) jets where the
/// next block needs time derivatives. `x` holds the states `x₀ … xᵢ` of the
/// blocks up to and including block `i` (`x.len() == i + 1`).
pub trait Blocks<const N: usize, const B: usize> {
    /// The drift fᵢ(x₀ … xᵢ).
    fn drift<S: Scalar>(&self, i: usize, x: &[SVector<S, N>]) -> SVector<S, N>;

    /// The input matrix gᵢ(x₀ … xᵢ), with its structure.
    fn gain<S: Scalar>(&self, i: usize, x: &[SVector<S, N>]) -> Gain<S, N>;

    /// Block i's inversion: solves `fᵢ + gᵢ·y = w` for its input y (the
    /// next block's state, or u for the last block); `None` where gᵢ is
    /// singular. The default is `gᵢ⁻¹(w − fᵢ)` through [`Gain::solve`];
    /// override it where the structure gives an exact cheaper form (the
    /// quadrotor's `τ = M w + C η̇`).
    #[inline(always)]
    fn invert<S: Scalar>(
        &self,
        i: usize,
        x: &[SVector<S, N>],
        w: &SVector<S, N>,
    ) -> Option<SVector<S, N>> {
        generic_inverse(self, i, x, w)
    }
}

/// Block i's rate `ẋᵢ = fᵢ + gᵢ·next` (`next` = xᵢ₊₁, or u for the last block).
#[inline(always)]
pub fn block_rate<Sys, S, const N: usize, const B: usize>(
    sys: &Sys,
    i: usize,
    x: &[SVector<S, N>],
    next: &SVector<S, N>,
) -> SVector<S, N>
where
    Sys: Blocks<N, B> + ?Sized,
    S: Scalar,
{
    sys.drift(i, x) + sys.gain(i, x).apply(next)
}

/// The default inversion of block i, `gᵢ⁻¹(w − fᵢ)`, whatever the system
/// overrides: tests check each override against it.
#[inline(always)]
pub fn generic_inverse<Sys, S, const N: usize, const B: usize>(
    sys: &Sys,
    i: usize,
    x: &[SVector<S, N>],
    w: &SVector<S, N>,
) -> Option<SVector<S, N>>
where
    Sys: Blocks<N, B> + ?Sized,
    S: Scalar,
{
    sys.gain(i, x).solve(&(w - sys.drift(i, x)))
}
