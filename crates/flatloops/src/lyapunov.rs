//! Lyapunov functions for the successive-loops error dynamics.
//!
//! With an exact model the errors obey, channel by channel,
//! `ė₁ = −k₁e₁ + e₂`, `ė₂ = −k₂e₂` (ERRATA, eq. 30). The paper's
//! `V = ½(e₁² + e₂²)` (eq. 32) then has
//!
//! ```text
//! V̇ = −k₁e₁² + e₁e₂ − k₂e₂² = −eᵀ Q e,   Q = [[k₁, −½], [−½, k₂]]
//! ```
//!
//! — the cross term `e₁e₂` is missing from the paper's eq. (34). V̇ < 0 needs
//! `4k₁k₂ > 1`, and the valid rate is `V̇ ≤ −2λ_min(Q)·V`, never the paper's
//! `2k_min` (eq. 38) when the cascade is excited.
//!
//! The [`Certificate`] is a weighted form `V_c = ½ Σᵢ (e₁ᵢ² + cᵢ e₂ᵢ²)` that
//! decays for *any* positive gains. With `P = diag(1, c)` and
//! `Q_c = [[k₁, −½], [−½, c k₂]]`, `V̇_c = −eᵀQ_c e ≤ −αV_c` with
//! `α = 2λ_min(P^{-½} Q_c P^{-½}) = 2λ_min([[k₁, −s], [−s, k₂]])`, `s = 1/(2√c)`.
//! Choosing `s` sets `α = 2ρ·min(k₁, k₂)` for a fraction `0 < ρ < 1`: the
//! paper's rate is the limit ρ → 1, which no quadratic form reaches when
//! `k₁ = k₂` (then `e₁ ∝ t·e^{−kt}`).

use crate::math::sqrt;
use nalgebra::SVector;

/// The paper's `V = ½(|e₁|² + |e₂|²)` (eq. 32).
#[inline]
pub fn paper_v<const N: usize>(e1: &SVector<f64, N>, e2: &SVector<f64, N>) -> f64 {
    0.5 * (e1.norm_squared() + e2.norm_squared())
}

/// `V̇` of the paper's function along given error rates.
#[inline]
pub fn paper_v_dot<const N: usize>(
    e1: &SVector<f64, N>,
    e2: &SVector<f64, N>,
    e1_dot: &SVector<f64, N>,
    e2_dot: &SVector<f64, N>,
) -> f64 {
    e1.dot(e1_dot) + e2.dot(e2_dot)
}

/// The rate the paper claims in eq. (38): `V̇ ≤ −2k_min V`.
pub fn paper_claimed_rate<const N: usize>(k1: &SVector<f64, N>, k2: &SVector<f64, N>) -> f64 {
    2.0 * k1.min().min(k2.min())
}

/// Smallest eigenvalue of the symmetric 2×2 matrix `[[a, b], [b, d]]`.
#[inline]
fn lambda_min_2x2(a: f64, b: f64, d: f64) -> f64 {
    let h = 0.5 * (a - d);
    0.5 * (a + d) - sqrt(h * h + b * b)
}

/// The rate that does hold for the paper's V, `2·minᵢ λ_min([[k₁ᵢ, −½], [−½, k₂ᵢ]])`,
/// or `None` if some channel has `4k₁ᵢk₂ᵢ ≤ 1` (then V̇ can be positive).
pub fn paper_valid_rate<const N: usize>(k1: &SVector<f64, N>, k2: &SVector<f64, N>) -> Option<f64> {
    let mut rate = f64::INFINITY;
    for i in 0..N {
        let l = lambda_min_2x2(k1[i], -0.5, k2[i]);
        if l <= 0.0 {
            return None;
        }
        rate = rate.min(2.0 * l);
    }
    Some(rate)
}

/// A quadratic Lyapunov function that provably decays for the given gains.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Certificate<const N: usize> {
    /// Weights cᵢ on the second block's errors.
    pub weight: SVector<f64, N>,
    /// Guaranteed decay rate α: `V_c(t) ≤ V_c(0)·e^{−αt}`.
    pub rate: f64,
}

impl<const N: usize> Certificate<N> {
    /// The default fraction ρ of the best rate `2 min(k₁, k₂)`.
    pub const DEFAULT_FRACTION: f64 = 0.5;

    /// Builds the certificate for positive gains with rate fraction `rho` in (0, 1).
    /// Returns `None` if a gain is not positive or `rho` is out of range.
    pub fn new(k1: &SVector<f64, N>, k2: &SVector<f64, N>, rho: f64) -> Option<Self> {
        if !(rho > 0.0 && rho < 1.0) {
            return None;
        }
        let mut weight = SVector::zeros();
        let mut rate = f64::INFINITY;
        for i in 0..N {
            let (a, b) = (k1[i], k2[i]);
            if !(a > 0.0 && b > 0.0 && a.is_finite() && b.is_finite()) {
                return None;
            }
            // λ_min([[a, −s], [−s, b]]) = ρ·min(a, b)  ⇔  s² = ((a+b)/2 − ρm)² − ((a−b)/2)².
            let m = a.min(b);
            let (u, h) = (0.5 * (a + b) - rho * m, 0.5 * (a - b));
            let s2 = u * u - h * h;
            weight[i] = 1.0 / (4.0 * s2);
            rate = rate.min(2.0 * lambda_min_2x2(a, -sqrt(s2), b));
        }
        Some(Self { weight, rate })
    }

    /// `V_c = ½ Σ (e₁ᵢ² + cᵢ e₂ᵢ²)`.
    #[inline]
    pub fn value(&self, e1: &SVector<f64, N>, e2: &SVector<f64, N>) -> f64 {
        0.5 * (e1.norm_squared() + e2.component_mul(e2).dot(&self.weight))
    }

    /// `V̇_c` along given error rates.
    #[inline]
    pub fn rate_of_change(
        &self,
        e1: &SVector<f64, N>,
        e2: &SVector<f64, N>,
        e1_dot: &SVector<f64, N>,
        e2_dot: &SVector<f64, N>,
    ) -> f64 {
        e1.dot(e1_dot) + e2.component_mul(e2_dot).dot(&self.weight)
    }
}
