//! Truncated Taylor series in time: forward-mode differentiation of any
//! order.
//!
//! `Taylor<L>` holds the first `L` normalised Taylor coefficients of a
//! scalar function of time, `cₖ = f⁽ᵏ⁾(t)/k!`, k = 0..L−1. Arithmetic on them
//! is the arithmetic of the series truncated after `L` terms, so every
//! derivative up to order L−1 of any expression built from the operations
//! here is exact to rounding. Products are Cauchy products; quotients,
//! square roots, sines and arctangents use the standard recurrences
//! (Griewank & Walther, *Evaluating Derivatives*, 2nd ed., §13.2).
//!
//! ```
//! use flatloops::chain::{Scalar, Taylor};
//!
//! // f(t) = t² sin t at t = 1, with three derivatives:
//! // f' = 2t sin t + t² cos t, f''' = 6 cos t − 6t sin t − t² cos t.
//! let t = Taylor::<4>::variable(1.0);
//! let f = t * t * t.sin_cos().0;
//! let (s, c) = (1.0f64.sin(), 1.0f64.cos());
//! assert!((f.derivative(1) - (2.0 * s + c)).abs() < 1e-14);
//! assert!((f.derivative(3) - (5.0 * c - 6.0 * s)).abs() < 1e-13);
//! ```

use super::scalar::Scalar;
use crate::math;
use core::ops::{Add, AddAssign, Div, DivAssign, Mul, MulAssign, Neg, Sub, SubAssign};
use num_traits::{One, Zero};

/// The first `L` Taylor coefficients of a scalar function of time
/// (see the module documentation). `L ≥ 1`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Taylor<const L: usize> {
    /// `c[k] = f⁽ᵏ⁾/k!`.
    pub c: [f64; L],
}

/// 1/k! (1/0! = 1/1! = 1 exactly, so values keep their bits).
const INV_FACTORIAL: [f64; 13] = [
    1.0,
    1.0,
    1.0 / 2.0,
    1.0 / 6.0,
    1.0 / 24.0,
    1.0 / 120.0,
    1.0 / 720.0,
    1.0 / 5040.0,
    1.0 / 40320.0,
    1.0 / 362880.0,
    1.0 / 3628800.0,
    1.0 / 39916800.0,
    1.0 / 479001600.0,
];

/// k! for the orders a chain uses (L ≤ 13 keeps this exact in f64).
const FACTORIAL: [f64; 13] = [
    1.0,
    1.0,
    2.0,
    6.0,
    24.0,
    120.0,
    720.0,
    5040.0,
    40320.0,
    362880.0,
    3628800.0,
    39916800.0,
    479001600.0,
];

impl<const L: usize> Taylor<L> {
    /// The series with coefficients `c`.
    #[inline(always)]
    pub const fn new(c: [f64; L]) -> Self {
        Self { c }
    }

    /// The independent variable t at `t0`: value t0, first derivative 1.
    #[inline]
    pub fn variable(t0: f64) -> Self {
        let mut c = [0.0; L];
        c[0] = t0;
        if L > 1 {
            c[1] = 1.0;
        }
        Self { c }
    }

    /// From the value and the time derivatives `d[k] = f⁽ᵏ⁾`; missing
    /// derivatives are zero, extra ones ignored.
    #[inline]
    pub fn from_derivatives(d: &[f64]) -> Self {
        let mut c = [0.0; L];
        for k in 0..L.min(d.len()) {
            c[k] = d[k] * INV_FACTORIAL[k];
        }
        Self { c }
    }

    /// The k-th time derivative f⁽ᵏ⁾ (zero beyond the truncation).
    #[inline(always)]
    pub fn derivative(&self, k: usize) -> f64 {
        if k < L {
            self.c[k] * FACTORIAL[k]
        } else {
            0.0
        }
    }

    /// The series of the time derivative, `ḟ`; its last coefficient is
    /// unknown at this truncation and set to zero.
    #[inline]
    pub fn dot(&self) -> Self {
        let mut c = [0.0; L];
        for k in 0..L - 1 {
            c[k] = (k + 1) as f64 * self.c[k + 1];
        }
        Self { c }
    }

    /// The same function truncated (or zero-extended) to `M` coefficients.
    #[inline]
    pub fn resize<const M: usize>(&self) -> Taylor<M> {
        let mut c = [0.0; M];
        let n = if L < M { L } else { M };
        c[..n].copy_from_slice(&self.c[..n]);
        Taylor { c }
    }

    /// Keeps the coefficients of order `< n`, zeroes the rest.
    #[inline]
    pub fn truncated(mut self, n: usize) -> Self {
        for k in n..L {
            self.c[k] = 0.0;
        }
        self
    }
}

impl<const L: usize> Default for Taylor<L> {
    fn default() -> Self {
        Self { c: [0.0; L] }
    }
}

impl<const L: usize> Add for Taylor<L> {
    type Output = Self;
    #[inline(always)]
    fn add(mut self, o: Self) -> Self {
        for k in 0..L {
            self.c[k] += o.c[k];
        }
        self
    }
}

impl<const L: usize> Sub for Taylor<L> {
    type Output = Self;
    #[inline(always)]
    fn sub(mut self, o: Self) -> Self {
        for k in 0..L {
            self.c[k] -= o.c[k];
        }
        self
    }
}

impl<const L: usize> Neg for Taylor<L> {
    type Output = Self;
    #[inline(always)]
    fn neg(mut self) -> Self {
        for k in 0..L {
            self.c[k] = -self.c[k];
        }
        self
    }
}

impl<const L: usize> Mul for Taylor<L> {
    type Output = Self;
    #[inline(always)]
    fn mul(self, o: Self) -> Self {
        let mut c = [0.0; L];
        for k in 0..L {
            // Starting from the first product (not from 0.0) keeps the sign
            // of a zero value, as f64 multiplication does.
            let mut s = self.c[0] * o.c[k];
            for i in 1..=k {
                s += self.c[i] * o.c[k - i];
            }
            c[k] = s;
        }
        Self { c }
    }
}

impl<const L: usize> Div for Taylor<L> {
    type Output = Self;
    /// `self / o` (o's value ≠ 0): qₖ = (aₖ − Σᵢ₌₁ᵏ bᵢ qₖ₋ᵢ) / b₀.
    #[inline(always)]
    fn div(self, o: Self) -> Self {
        let mut q = [0.0; L];
        // The value is divided exactly (the same bits as f64); the higher
        // coefficients multiply by the reciprocal, one division in all.
        q[0] = self.c[0] / o.c[0];
        if L > 1 {
            let inv = 1.0 / o.c[0];
            for k in 1..L {
                let mut s = self.c[k];
                for i in 1..=k {
                    s -= o.c[i] * q[k - i];
                }
                q[k] = s * inv;
            }
        }
        Self { c: q }
    }
}

impl<const L: usize> Mul<f64> for Taylor<L> {
    type Output = Self;
    #[inline(always)]
    fn mul(mut self, k: f64) -> Self {
        for c in self.c.iter_mut() {
            *c *= k;
        }
        self
    }
}

impl<const L: usize> Div<f64> for Taylor<L> {
    type Output = Self;
    #[inline(always)]
    fn div(mut self, k: f64) -> Self {
        // The value exactly (the same bits as f64), the rest by the reciprocal.
        self.c[0] /= k;
        if L > 1 {
            let inv = 1.0 / k;
            for c in self.c[1..].iter_mut() {
                *c *= inv;
            }
        }
        self
    }
}

impl<const L: usize> Add<f64> for Taylor<L> {
    type Output = Self;
    #[inline(always)]
    fn add(mut self, k: f64) -> Self {
        self.c[0] += k;
        self
    }
}

impl<const L: usize> Sub<f64> for Taylor<L> {
    type Output = Self;
    #[inline(always)]
    fn sub(mut self, k: f64) -> Self {
        self.c[0] -= k;
        self
    }
}

macro_rules! assign_ops {
    ($($tr:ident $m:ident $op:tt),*) => {$(
        impl<const L: usize> $tr for Taylor<L> {
            #[inline(always)]
            fn $m(&mut self, o: Self) {
                *self = *self $op o;
            }
        }
    )*};
}
assign_ops!(AddAssign add_assign +, SubAssign sub_assign -, MulAssign mul_assign *, DivAssign div_assign /);

impl<const L: usize> Zero for Taylor<L> {
    #[inline(always)]
    fn zero() -> Self {
        Self { c: [0.0; L] }
    }
    #[inline(always)]
    fn is_zero(&self) -> bool {
        self.c.iter().all(|&v| v == 0.0)
    }
}

impl<const L: usize> One for Taylor<L> {
    #[inline(always)]
    fn one() -> Self {
        Self::constant(1.0)
    }
}

impl<const L: usize> Scalar for Taylor<L> {
    #[inline(always)]
    fn constant(v: f64) -> Self {
        let mut c = [0.0; L];
        c[0] = v;
        Self { c }
    }

    #[inline(always)]
    fn value(&self) -> f64 {
        self.c[0]
    }

    #[inline]
    fn is_finite(&self) -> bool {
        self.c.iter().all(|v| v.is_finite())
    }

    /// rₖ = (aₖ − Σᵢ₌₁ᵏ⁻¹ rᵢ rₖ₋ᵢ) / (2 r₀).
    #[inline]
    fn sqrt(self) -> Self {
        let mut r = [0.0; L];
        r[0] = math::sqrt(self.c[0]);
        if L > 1 {
            let inv = 0.5 / r[0];
            for k in 1..L {
                let mut s = self.c[k];
                for i in 1..k {
                    s -= r[i] * r[k - i];
                }
                r[k] = s * inv;
            }
        }
        Self { c: r }
    }

    /// k sₖ = Σⱼ₌₁ᵏ j aⱼ cₖ₋ⱼ,  k cₖ = −Σⱼ₌₁ᵏ j aⱼ sₖ₋ⱼ.
    #[inline]
    fn sin_cos_from(self, s0: f64, c0: f64) -> (Self, Self) {
        let mut s = [0.0; L];
        let mut c = [0.0; L];
        s[0] = s0;
        c[0] = c0;
        for k in 1..L {
            let (mut ss, mut cc) = (0.0, 0.0);
            for j in 1..=k {
                let ja = j as f64 * self.c[j];
                ss += ja * c[k - j];
                cc -= ja * s[k - j];
            }
            s[k] = ss / k as f64;
            c[k] = cc / k as f64;
        }
        (Self { c: s }, Self { c })
    }

    /// θ = atan2(y, x) with θ̇ = (x ẏ − y ẋ)/(x² + y²), integrated term by term.
    #[inline]
    fn atan2(self, x: Self) -> Self {
        let y = self;
        let mut out = [0.0; L];
        out[0] = math::atan2(y.c[0], x.c[0]);
        if L > 1 {
            let rate = (x * y.dot() - y * x.dot()) / (x * x + y * y);
            for k in 1..L {
                out[k] = rate.c[k - 1] / k as f64;
            }
        }
        Self { c: out }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Five-point central differences of the first four derivatives.
    fn five_point(f: impl Fn(f64) -> f64, t: f64, h: f64) -> [f64; 4] {
        let (m2, m1, z, p1, p2) = (f(t - 2.0 * h), f(t - h), f(t), f(t + h), f(t + 2.0 * h));
        [
            (m2 - 8.0 * m1 + 8.0 * p1 - p2) / (12.0 * h),
            (-m2 + 16.0 * m1 - 30.0 * z + 16.0 * p1 - p2) / (12.0 * h * h),
            (-m2 + 2.0 * m1 - 2.0 * p1 + p2) / (2.0 * h * h * h),
            (m2 - 4.0 * m1 + 6.0 * z - 4.0 * p1 + p2) / (h * h * h * h),
        ]
    }

    /// A composite of every operation: sqrt, sin/cos, atan2, ·, /, ±.
    fn g<S: Scalar>(t: S) -> S {
        let (s, c) = t.sin_cos();
        let a = s.atan2(c + 2.0);
        (a * (t * t + 1.0).sqrt() - t * 0.5) / (t + 3.0) * 1.5
    }

    #[test]
    fn every_derivative_matches_five_point_differences() {
        for &t0 in &[-1.3, 0.2, 2.5] {
            let j = g(Taylor::<5>::variable(t0));
            assert_eq!(j.value(), g(t0));
            let fd = five_point(g::<f64>, t0, 2e-3);
            let tol = [1e-9, 1e-7, 1e-4, 1e-3];
            for k in 0..4 {
                let d = j.derivative(k + 1);
                assert!(
                    (d - fd[k]).abs() < tol[k] * (1.0 + d.abs()),
                    "order {}: {d} vs {}",
                    k + 1,
                    fd[k]
                );
            }
        }
    }

    #[test]
    fn products_quotients_and_roots_invert_each_other() {
        let a = Taylor::<6>::new([2.0, -0.3, 0.7, 1.1, -0.4, 0.2]);
        let b = Taylor::<6>::new([-1.5, 0.2, 0.1, -0.9, 0.3, 0.6]);
        let q = (a * b) / b;
        let r = (a * a).sqrt();
        for k in 0..6 {
            assert!((q.c[k] - a.c[k]).abs() < 1e-13);
            assert!((r.c[k] - a.c[k]).abs() < 1e-13);
        }
        let (s, c) = a.sin_cos();
        let one = s * s + c * c;
        assert!((one.c[0] - 1.0).abs() < 1e-15);
        assert!(one.c[1..].iter().all(|v| v.abs() < 1e-14));
        let th = s.atan2(c);
        for k in 0..6 {
            assert!((th.c[k] - a.c[k]).abs() < 1e-13, "{k}");
        }
    }

    #[test]
    fn derivative_conversions_round_trip() {
        let j = Taylor::<4>::from_derivatives(&[1.0, 2.0, 6.0, 24.0]);
        assert_eq!(j.c, [1.0, 2.0, 3.0, 4.0]);
        assert_eq!(j.derivative(3), 24.0);
        assert_eq!(j.derivative(7), 0.0);
        assert_eq!(j.dot().c, [2.0, 6.0, 12.0, 0.0]);
        assert_eq!(j.resize::<2>().c, [1.0, 2.0]);
        assert_eq!(j.truncated(2).c, [1.0, 2.0, 0.0, 0.0]);
    }
}
