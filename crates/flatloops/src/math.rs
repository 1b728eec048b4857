//! Scalar maths that works with and without `std`.
//!
//! In `no_std` builds `f64::sin` and friends are not inherent methods, so they
//! come from `libm`; with `std` the platform's (faster) implementations are used.
//! Both give results within an ulp or two of each other.

/// `(sin x, cos x)`.
#[inline(always)]
pub fn sin_cos(x: f64) -> (f64, f64) {
    #[cfg(feature = "std")]
    {
        x.sin_cos()
    }
    #[cfg(not(feature = "std"))]
    {
        libm::sincos(x)
    }
}

/// `(sin, cos)` of `x + kπ/2` for k = 0, 1, 2, 3 — the k-th derivatives of
/// `sin` and `cos` at `x` — from one `sin_cos` call: the quarter turns are
/// exact sign and swap rules, with no rounding of `x + kπ/2`.
///
/// ```
/// let q = flatloops::math::sin_cos_quarter_turns(0.3);
/// assert_eq!(q[1], (0.3f64.cos(), -0.3f64.sin()));
/// ```
#[inline]
pub fn sin_cos_quarter_turns(x: f64) -> [(f64, f64); 4] {
    let (s, c) = sin_cos(x);
    [(s, c), (c, -s), (-s, -c), (-c, s)]
}

/// Square root.
#[inline(always)]
pub fn sqrt(x: f64) -> f64 {
    #[cfg(feature = "std")]
    {
        x.sqrt()
    }
    #[cfg(not(feature = "std"))]
    {
        libm::sqrt(x)
    }
}

/// Exponential.
#[inline(always)]
pub fn exp(x: f64) -> f64 {
    #[cfg(feature = "std")]
    {
        x.exp()
    }
    #[cfg(not(feature = "std"))]
    {
        libm::exp(x)
    }
}

/// Four-quadrant arctangent of `y / x`.
#[inline(always)]
pub fn atan2(y: f64, x: f64) -> f64 {
    #[cfg(feature = "std")]
    {
        y.atan2(x)
    }
    #[cfg(not(feature = "std"))]
    {
        libm::atan2(y, x)
    }
}

/// Arcsine.
#[inline(always)]
pub fn asin(x: f64) -> f64 {
    #[cfg(feature = "std")]
    {
        x.asin()
    }
    #[cfg(not(feature = "std"))]
    {
        libm::asin(x)
    }
}

/// Absolute value (no `std` needed, but kept here so call sites read alike).
#[inline(always)]
pub fn abs(x: f64) -> f64 {
    f64::abs(x)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quarter_turns_are_the_shifted_sines_and_cosines() {
        for i in 0..200 {
            let x = -20.0 + 0.2 * i as f64;
            for (k, (s, c)) in sin_cos_quarter_turns(x).into_iter().enumerate() {
                let (s0, c0) = sin_cos(x + k as f64 * core::f64::consts::FRAC_PI_2);
                // x + kπ/2 is rounded at |x| ≤ 27: a few ulps of 27.
                assert!(
                    (s - s0).abs() < 2e-14 && (c - c0).abs() < 2e-14,
                    "x {x}, k {k}"
                );
            }
        }
    }
}
