//! The recursions every filter with extra states shares, for any state
//! dimension `N` and measurement dimension `M`:
//!
//! ```text
//! propagate:  z⁻ = f_d(z),  Φ = [I + A₁ dt + (A₁ dt)²/2 ; 0 D],  P⁻ = Φ P Φᵀ + Q_d
//!             (A₁ the model Jacobian's first K rows; the states from K on
//!             are random walks, D = I, or Gauss–Markov, D = diag(e^{−βᵢdt}))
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
    /// the continuous model over `dt` and the discrete process noise
    /// `diag(q_d)` (white per state),
    /// for states from `K` on that move only by themselves: each is
    /// multiplied by `decay[i]` (1 for a random walk, `e^{−β dt}` for a
    /// Gauss–Markov state; `z`'s rows from `K` on are the values at the
    /// step's start), so `Φ = [Φ₁ ; 0 D]` with `Φ₁ = [I 0] + A₁dt +
    /// (A₁dt)²/2` formed on the first `K` rows only, and `Φ P Φᵀ` costs
    /// `O(K N²)` instead of `O(N³)` (the same products otherwise). Rows from
    /// `K` on of `a` and entries below `K` of `decay` are not read.
    #[inline]
    pub fn propagate<const K: usize>(
        &mut self,
        mut z: SVector<f64, N>,
        a: &SMatrix<f64, N, N>,
        decay: &SVector<f64, N>,
        dt: f64,
        q_d: &SVector<f64, N>,
    ) {
        // M = Φ P: the first K rows Φ₁P, the others D's rows of P.
        let m_top_t = phi_times_t::<N, K>(a, dt, &self.p.transpose());
        let mut m = self.p;
        for i in K..N {
            let mut row = m.row_mut(i);
            row *= decay[i];
            z[i] *= decay[i];
        }
        m.fixed_rows_mut::<K>(0).copy_from(&m_top_t.transpose());
        // P⁻ = M Φᵀ: the first K columns (Φ₁ Mᵀ)ᵀ, the others M's columns
        // times D.
        let left_t = phi_times_t::<N, K>(a, dt, &m);
        for j in K..N {
            let mut col = m.column_mut(j);
            col *= decay[j];
        }
        m.fixed_columns_mut::<K>(0).copy_from(&left_t);
        self.z = z;
        for i in 0..N {
            m[(i, i)] += q_d[i];
        }
        // Symmetric in place: the mean of each entry and its mirror.
        for j in 0..N {
            for i in 0..j {
                let v = (m[(i, j)] + m[(j, i)]) * 0.5;
                m[(i, j)] = v;
                m[(j, i)] = v;
            }
        }
        self.p = m;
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

/// `(Φ₁ X)ᵀ` from `Xᵀ` (`xt`), for the first `K` rows `Φ₁ = [I 0] + A₁dt +
/// A₁₁A₁dt²/2` of the transition (`A₁` the first `K` rows of `a`, `A₁₁`
/// their first `K` columns), as `X_top + dt (A₁X + (dt/2) A₁₁(A₁X))`,
/// skipping the zero entries of `A₁` (a model Jacobian is sparse: the
/// kinematic rows are a shift, the dynamics rows see a few states each):
/// `O(nnz(A₁)·N)` instead of the `O(K N²)` of forming `Φ₁` and multiplying.
/// Transposed so that every product runs down contiguous columns.
#[inline]
fn phi_times_t<const N: usize, const K: usize>(
    a: &SMatrix<f64, N, N>,
    dt: f64,
    xt: &SMatrix<f64, N, N>,
) -> SMatrix<f64, N, K> {
    let ax = sparse_columns::<K, N, N, N>(a, xt);
    let a2x = sparse_columns::<K, K, K, N>(a, &ax);
    // X_top + (A₁X + A₁₁A₁X dt/2) dt, entry by entry (the first K columns
    // of xt are its first N K entries).
    let half = dt * 0.5;
    let mut out = ax;
    for ((o, x), b) in out
        .as_mut_slice()
        .iter_mut()
        .zip(xt.as_slice())
        .zip(a2x.as_slice())
    {
        *o = x + (*o + b * half) * dt;
    }
    out
}

impl<const N: usize> Gaussian<N> {
    /// The Kalman correction of [`Gaussian::correct`] for a Jacobian whose only
    /// non-zero columns are `cols` (`h_c` holds them): `HP = H_c P[cols, :]`,
    /// `S = HP[:, cols] H_cᵀ + R`, `Kᵀ = S⁻¹HP`, and the Joseph form
    /// `P − KHP − (KHP)ᵀ + KSKᵀ` written as `P − (HP)ᵀKᵀ − K E`, `E = HP − SKᵀ`
    /// (zero but for rounding), evaluated on the upper triangle and mirrored
    /// (it is symmetric for any gain). `O(M C N + M N²/2 · 2)` against the dense
    /// form's `O(M N² · 3)`; the same result to rounding (tested).
    #[inline]
    pub fn correct_sparse<const M: usize, const C: usize>(
        &mut self,
        nu: &SVector<f64, M>,
        h_c: &SMatrix<f64, M, C>,
        cols: &[usize; C],
        r: &SMatrix<f64, M, M>,
    ) -> Result<f64, EstimateError> {
        let mut hp = SMatrix::<f64, M, N>::zeros();
        for (k, &c) in cols.iter().enumerate() {
            for m in 0..M {
                let h = h_c[(m, k)];
                if h != 0.0 {
                    for j in 0..N {
                        hp[(m, j)] += h * self.p[(c, j)];
                    }
                }
            }
        }
        let mut s = *r;
        for (k, &c) in cols.iter().enumerate() {
            for i in 0..M {
                for j in 0..M {
                    s[(i, j)] += hp[(i, c)] * h_c[(j, k)];
                }
            }
        }
        let chol = s.cholesky().ok_or(EstimateError::Covariance)?;
        let kt = chol.solve(&hp);
        let nis = nu.dot(&chol.solve(nu));
        let e = hp - s * kt;
        self.z += kt.transpose() * nu;
        for j in 0..N {
            for i in 0..=j {
                let mut d = 0.0;
                for m in 0..M {
                    d += hp[(m, i)] * kt[(m, j)] + kt[(m, i)] * e[(m, j)];
                }
                let v = self.p[(i, j)] - d;
                self.p[(i, j)] = v;
                self.p[(j, i)] = v;
            }
        }
        Ok(nis)
    }
}

/// `(Σ_c a[i, c] X[c, :])ᵀ` for the rows `i < K` and the columns `c < C` of
/// `a`, skipping its zero entries, from `Xᵀ` (`xt`, `N × R`): column `i` of
/// the result is the sum of the columns `c` of `xt`, each in the order of
/// `c`.
#[inline]
fn sparse_columns<const K: usize, const C: usize, const R: usize, const N: usize>(
    a: &SMatrix<f64, N, N>,
    xt: &SMatrix<f64, N, R>,
) -> SMatrix<f64, N, K> {
    let mut out = SMatrix::<f64, N, K>::zeros();
    // Column-major storage: column j is the slice [j N, (j + 1) N).
    let x = xt.as_slice();
    for (i, col) in out.as_mut_slice().chunks_exact_mut(N).enumerate() {
        for c in 0..C {
            let aic = a[(i, c)];
            if aic != 0.0 {
                let xc = &x[c * N..(c + 1) * N];
                for (o, x) in col.iter_mut().zip(xc) {
                    *o += aic * x;
                }
            }
        }
    }
    out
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
        let q_diag = Vector4::repeat(0.01);
        let q = Matrix4::from_diagonal(&q_diag);
        let dt = 0.1;
        let mut g = Gaussian {
            z: Vector4::zeros(),
            p: p0,
        };
        // Random walks (D = I): the Taylor transition of A.
        g.propagate::<2>(Vector4::zeros(), &a, &Vector4::repeat(1.0), dt, &q_diag);
        let ad = a * dt;
        let phi = Matrix4::identity() + ad + ad * ad * 0.5;
        let dense = phi * p0 * phi.transpose() + q;
        assert!((g.p - dense).amax() < 1e-14, "{} vs {dense}", g.p);
        // Gauss–Markov rows (D = diag(0.8, 0.6)): the top rows' Taylor terms
        // of A with zero bottom rows, the bottom rows D, and the mean's
        // bottom rows decayed.
        let mut gm = Gaussian {
            z: Vector4::zeros(),
            p: p0,
        };
        let decay = Vector4::new(7.0, 7.0, 0.8, 0.6);
        gm.propagate::<2>(Vector4::new(1.0, 2.0, 3.0, 4.0), &a, &decay, dt, &q_diag);
        let mut phi_gm = phi;
        phi_gm[(2, 2)] = 0.8;
        phi_gm[(3, 3)] = 0.6;
        let dense = phi_gm * p0 * phi_gm.transpose() + q;
        assert!((gm.p - dense).amax() < 1e-14, "{} vs {dense}", gm.p);
        assert_eq!(gm.z, Vector4::new(1.0, 2.0, 2.4000000000000004, 2.4));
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

    /// The sparse correction equals the dense Joseph form for a Jacobian
    /// with zero columns, on a random SPD `P` (to 1e-12 relative).
    #[test]
    fn sparse_correction_matches_the_dense_one() {
        use nalgebra::{Matrix3, SMatrix, Vector3};
        let l = SMatrix::<f64, 7, 7>::from_fn(|i, j| ((i * 7 + j) as f64 * 0.37).sin());
        let p0 = l * l.transpose() + SMatrix::<f64, 7, 7>::identity() * 0.1;
        let z0 = SVector::<f64, 7>::from_fn(|i, _| i as f64 * 0.1);
        let cols = [1, 4, 6];
        let hc = Matrix3::new(1.0, 0.0, -0.5, 0.3, 2.0, 0.0, 0.0, 0.7, 1.1);
        let mut h = SMatrix::<f64, 3, 7>::zeros();
        for (k, &c) in cols.iter().enumerate() {
            h.set_column(c, &hc.column(k));
        }
        let r = Matrix3::new(0.2, 0.01, 0.0, 0.01, 0.3, 0.02, 0.0, 0.02, 0.1);
        let nu = Vector3::new(0.1, -0.2, 0.05);
        let mut dense = Gaussian { z: z0, p: p0 };
        let mut sparse = dense.clone();
        let a = dense.correct(&nu, &h, &r).unwrap();
        let b = sparse.correct_sparse(&nu, &hc, &cols, &r).unwrap();
        assert!((a - b).abs() < 1e-12 * a);
        assert!(
            (dense.z - sparse.z).amax() < 1e-12,
            "{} vs {}",
            dense.z,
            sparse.z
        );
        assert!((dense.p - sparse.p).amax() < 1e-12 * p0.amax());
        assert_eq!(sparse.p, sparse.p.transpose());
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
