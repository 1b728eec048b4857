//! The recursions every filter with extra states shares, for any state
//! dimension `N` and measurement dimension `M`:
//!
//! ```text
//! propagate:  z⁻ = f_d(z),  Φ = I + A dt + (A dt)²/2,  P⁻ = Φ P Φᵀ + Q dt
//!             (A's rows from K on zero: only Φ's first K rows are formed)
//! inflate:    P ← (P⁻¹ − θ I)⁻¹                            (H∞ KF, θ > 0)
//! correct:    S = H P Hᵀ + R,  K = P Hᵀ S⁻¹,  z += K ν,
//!             P = (I − KH) P (I − KH)ᵀ + K R Kᵀ             (Joseph form,
//!                 evaluated as P − KHP − (KHP)ᵀ + K S Kᵀ)
//! ```
//!
//! `inflate` followed by the Kalman corrections of one step is the H∞ KF's
//! correction `P = (P⁻⁻¹ − θI + Σ HᵢᵀRᵢ⁻¹Hᵢ)⁻¹`, `K = P HᵀR⁻¹` (information
//! adds up, and the Kalman gain on the inflated `P` is `P⁺HᵀR⁻¹`); it exists
//! while `P⁻⁻¹ − θI > 0`, which is stricter than the batch condition (that
//! one includes `HᵀR⁻¹H`). Each correction returns the normalised innovation
//! squared `νᵀS⁻¹ν` (NIS).

use super::EstimateError;
use nalgebra::{SMatrix, SVector};

/// A state estimate and its covariance (or, for the H∞ KF, its bound).
#[derive(Debug, Clone)]
pub(crate) struct Gaussian<const N: usize> {
    pub z: SVector<f64, N>,
    pub p: SMatrix<f64, N, N>,
}

impl<const N: usize> Gaussian<N> {
    /// The time update to the propagated mean `z` with the Jacobian `a` of
    /// the continuous model over `dt` and the process noise `q_dt`, for a
    /// Jacobian whose rows from `K` on are zero (random-walk states): then
    /// `Φ = [Φ₁ ; 0 I]` and only its first `K` rows are formed, and
    /// `Φ P Φᵀ` costs `O(K N²)` instead of `O(N³)` (the same products
    /// otherwise). Rows from `K` on of `a` are not read.
    #[inline]
    pub fn propagate<const K: usize>(
        &mut self,
        z: SVector<f64, N>,
        a: &SMatrix<f64, N, N>,
        dt: f64,
        q_dt: &SMatrix<f64, N, N>,
    ) {
        let top = a.fixed_rows::<K>(0) * dt;
        // (A dt)² = [A₁₁A₁ ; 0] dt², A₁₁ the first K columns of the top rows.
        let sq = top.fixed_columns::<K>(0) * top;
        let mut phi = top + sq * 0.5;
        for i in 0..K {
            phi[(i, i)] += 1.0;
        }
        // M = Φ P: the first K rows Φ₁P, the others P's own.
        let m_top = phi * self.p;
        let mut next = self.p;
        next.fixed_rows_mut::<K>(0).copy_from(&m_top);
        // P⁻ = M Φᵀ: the first K columns M Φ₁ᵀ, the others M's own.
        let left = next * phi.transpose();
        next.fixed_columns_mut::<K>(0).copy_from(&left);
        self.z = z;
        self.p = next + q_dt;
        self.p = (self.p + self.p.transpose()) * 0.5;
    }

    /// `P ← (P⁻¹ − θI)⁻¹`; nothing at θ = 0.
    pub fn inflate(&mut self, theta: f64) -> Result<(), EstimateError> {
        if theta == 0.0 {
            return Ok(());
        }
        let p_inv = self
            .p
            .cholesky()
            .ok_or(EstimateError::Covariance)?
            .inverse();
        let info = p_inv - SMatrix::<f64, N, N>::identity() * theta;
        let info = (info + info.transpose()) * 0.5;
        let chol = info
            .cholesky()
            .ok_or(EstimateError::HInfCondition { theta })?;
        let p = chol.inverse();
        self.p = (p + p.transpose()) * 0.5;
        Ok(())
    }

    /// The Kalman correction with innovation `nu`, measurement Jacobian `h`
    /// and noise covariance `r`; returns the NIS `νᵀS⁻¹ν`.
    #[inline]
    pub fn correct<const M: usize>(
        &mut self,
        nu: &SVector<f64, M>,
        h: &SMatrix<f64, M, N>,
        r: &SMatrix<f64, M, M>,
    ) -> Result<f64, EstimateError> {
        let hp = h * self.p;
        let s = hp * h.transpose() + r;
        let chol = s.cholesky().ok_or(EstimateError::Covariance)?;
        // K = P Hᵀ S⁻¹, as Kᵀ = S⁻¹ H P.
        let k = chol.solve(&hp).transpose();
        let nis = nu.dot(&chol.solve(nu));
        // The Joseph form (I − KH)P(I − KH)ᵀ + KRKᵀ expanded,
        // P − KHP − (KHP)ᵀ + K S Kᵀ: the same for any K, in O(N²M).
        let khp = k * hp;
        self.z += k * nu;
        self.p = self.p - khp - khp.transpose() + k * s * k.transpose();
        self.p = (self.p + self.p.transpose()) * 0.5;
        Ok(nis)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Matrix2, Vector2};

    /// The row-structured propagation and the expanded Joseph form agree
    /// with the dense products.
    #[test]
    fn structured_products_match_the_dense_ones() {
        use nalgebra::{Matrix4, Vector4};
        let mut a = Matrix4::from_fn(|i, j| 0.3 * i as f64 - 0.2 * j as f64 + 0.1);
        for j in 0..4 {
            a[(2, j)] = 0.0;
            a[(3, j)] = 0.0;
        }
        let p0 = Matrix4::from_fn(|i, j| if i == j { 1.0 + i as f64 } else { 0.1 });
        let q = Matrix4::identity() * 0.01;
        let dt = 0.1;
        let mut g = Gaussian {
            z: Vector4::zeros(),
            p: p0,
        };
        g.propagate::<2>(Vector4::zeros(), &a, dt, &q);
        let ad = a * dt;
        let phi = Matrix4::identity() + ad + ad * ad * 0.5;
        let dense = phi * p0 * phi.transpose() + q;
        assert!((g.p - dense).amax() < 1e-14, "{} vs {dense}", g.p);
        let h = SMatrix::<f64, 2, 4>::new(1.0, 0.0, 0.5, 0.0, 0.0, 1.0, 0.0, -0.3);
        let r = Matrix2::new(0.2, 0.01, 0.01, 0.3);
        let before = g.p;
        g.correct(&Vector2::new(0.1, -0.2), &h, &r).unwrap();
        let s = h * before * h.transpose() + r;
        let k = before * h.transpose() * s.try_inverse().unwrap();
        let ikh = Matrix4::identity() - k * h;
        let joseph = ikh * before * ikh.transpose() + k * r * k.transpose();
        assert!((g.p - joseph).amax() < 1e-14);
    }

    /// Inflating and then correcting is the batch information form.
    #[test]
    fn inflate_then_correct_is_the_information_form() {
        let p0 = Matrix2::new(0.5, 0.1, 0.1, 0.3);
        let h = SMatrix::<f64, 1, 2>::new(1.0, 0.5);
        let r = SMatrix::<f64, 1, 1>::new(0.2);
        let nu = SVector::<f64, 1>::new(0.7);
        let theta = 0.4;
        let mut g = Gaussian {
            z: Vector2::zeros(),
            p: p0,
        };
        g.inflate(theta).unwrap();
        g.correct(&nu, &h, &r).unwrap();
        let info = p0.try_inverse().unwrap() - Matrix2::identity() * theta
            + h.transpose() * r.try_inverse().unwrap() * h;
        let p = info.try_inverse().unwrap();
        let k = p * h.transpose() * r.try_inverse().unwrap();
        assert!((g.p - p).amax() < 1e-14, "{} vs {p}", g.p);
        assert!((g.z - k * nu).amax() < 1e-14);
        // Too large a θ: P⁻¹ − θI is indefinite.
        let mut g = Gaussian {
            z: Vector2::zeros(),
            p: p0,
        };
        assert_eq!(
            g.inflate(10.0),
            Err(EstimateError::HInfCondition { theta: 10.0 })
        );
    }
}
