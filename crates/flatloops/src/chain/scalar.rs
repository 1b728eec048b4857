//! The scalar a block's dynamics are written over: `f64` for values, a
//! [`Taylor`](super::Taylor) jet for values with their time derivatives.
//!
//! A block writes fᵢ and gᵢ once, generic over [`Scalar`]; the chain
//! evaluates them on `f64` where only values are needed and on jets where the
//! next block needs derivatives. A SIMD lane type can implement the same
//! trait later and flow through the same model code.

use crate::math;
use core::fmt::Debug;
use core::ops::{Add, AddAssign, Div, DivAssign, Mul, MulAssign, Neg, Sub, SubAssign};
use num_traits::{One, Zero};

/// A real scalar, or a truncated Taylor series of one in time.
///
/// Every operation is exact to rounding in the value and in each derivative
/// the type carries.
pub trait Scalar:
    nalgebra::Scalar
    + Copy
    + Debug
    + Zero
    + One
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<Output = Self>
    + Div<Output = Self>
    + Neg<Output = Self>
    + Mul<f64, Output = Self>
    + Div<f64, Output = Self>
    + Add<f64, Output = Self>
    + Sub<f64, Output = Self>
    + AddAssign
    + SubAssign
    + MulAssign
    + DivAssign
{
    /// A constant: the value `v`, every derivative zero.
    fn constant(v: f64) -> Self;
    /// The value (the zeroth coefficient).
    fn value(&self) -> f64;
    /// Whether the value and every derivative are finite.
    fn is_finite(&self) -> bool;
    /// `√self` (value > 0 where derivatives are carried).
    fn sqrt(self) -> Self;
    /// `(sin self, cos self)`.
    fn sin_cos(self) -> (Self, Self) {
        let (s, c) = math::sin_cos(self.value());
        self.sin_cos_from(s, c)
    }
    /// `(sin self, cos self)` given the sine `s` and cosine `c` of the value,
    /// so that trigonometric values already known (read off a rotation
    /// matrix, say) cost no further call.
    fn sin_cos_from(self, s: f64, c: f64) -> (Self, Self);
    /// Four-quadrant `atan2(self, x)` (not both values zero).
    fn atan2(self, x: Self) -> Self;
}

impl Scalar for f64 {
    #[inline(always)]
    fn constant(v: f64) -> Self {
        v
    }
    #[inline(always)]
    fn value(&self) -> f64 {
        *self
    }
    #[inline(always)]
    fn is_finite(&self) -> bool {
        f64::is_finite(*self)
    }
    #[inline(always)]
    fn sqrt(self) -> Self {
        math::sqrt(self)
    }
    #[inline(always)]
    fn sin_cos_from(self, s: f64, c: f64) -> (Self, Self) {
        (s, c)
    }
    #[inline(always)]
    fn atan2(self, x: Self) -> Self {
        math::atan2(self, x)
    }
}
