//! The recursions every filter with extra states shares, for any state
//! dimension `N` and measurement dimension `M`:
//!
//! ```text
//! propagate:  z⁻ = f_d(z),  Φ = I + A dt + (A dt)²/2,  P⁻ = Φ P Φᵀ + Q dt
//! inflate:    P ← (P⁻¹ − θ I)⁻¹                            (H∞ KF, θ > 0)
//! correct:    S = H P Hᵀ + R,  K = P Hᵀ S⁻¹,  z += K ν,
//!             P = (I − KH) P (I − KH)ᵀ + K R Kᵀ             (Joseph form)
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
    /// the continuous model over `dt` and the process noise `q_dt`.
    #[inline]
    pub fn propagate(
        &mut self,
        z: SVector<f64, N>,
        a: &SMatrix<f64, N, N>,
        dt: f64,
        q_dt: &SMatrix<f64, N, N>,
    ) {
        let ad = a * dt;
        let phi = SMatrix::<f64, N, N>::identity() + ad + ad * ad * 0.5;
        self.z = z;
        self.p = phi * self.p * phi.transpose() + q_dt;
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
        let ikh = SMatrix::<f64, N, N>::identity() - k * h;
        self.z += k * nu;
        self.p = ikh * self.p * ikh.transpose() + k * r * k.transpose();
        self.p = (self.p + self.p.transpose()) * 0.5;
        Ok(nis)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Matrix2, Vector2};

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
