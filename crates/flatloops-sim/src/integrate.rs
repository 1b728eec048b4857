//! Fixed-step RK4 and an adaptive Dormand–Prince 5(4) integrator.
//!
//! Both are generic over a fixed-size state and allocate nothing.

use nalgebra::SVector;

/// One classical Runge–Kutta step of size `h` for `ẋ = f(t, x)`.
///
/// `f` may fail (a singular model); the first error is returned.
#[inline(always)]
pub fn rk4_step<const D: usize, E>(
    f: &mut impl FnMut(f64, &SVector<f64, D>) -> Result<SVector<f64, D>, E>,
    t: f64,
    x: &SVector<f64, D>,
    h: f64,
) -> Result<SVector<f64, D>, E> {
    let k1 = f(t, x)?;
    let k2 = f(t + 0.5 * h, &(x + k1 * (0.5 * h)))?;
    let k3 = f(t + 0.5 * h, &(x + k2 * (0.5 * h)))?;
    let k4 = f(t + h, &(x + k3 * h))?;
    Ok(x + (k1 + (k2 + k3) * 2.0 + k4) * (h / 6.0))
}

/// Settings of the adaptive Dormand–Prince integrator.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DopriSettings {
    /// Relative tolerance per component.
    pub rtol: f64,
    /// Absolute tolerance per component.
    pub atol: f64,
    /// First trial step \[s\].
    pub h0: f64,
    /// Largest number of accepted plus rejected steps.
    pub max_steps: usize,
}

impl Default for DopriSettings {
    fn default() -> Self {
        Self {
            rtol: 1e-10,
            atol: 1e-12,
            h0: 1e-3,
            max_steps: 10_000_000,
        }
    }
}

/// Why the adaptive integrator stopped.
#[derive(Debug, Clone, PartialEq)]
pub enum DopriError<E> {
    /// The right-hand side failed.
    Model(E),
    /// `max_steps` was reached, or the step fell below 1e-14 of the span.
    StepLimit {
        /// Time reached \[s\].
        t: f64,
    },
}

/// Integrates `ẋ = f(t, x)` from `t0` to `t1` with the Dormand–Prince 5(4)
/// pair and standard step control; returns the state at `t1` and the number
/// of accepted steps. Used to check the fixed-step runs.
pub fn dopri5<const D: usize, E>(
    f: &mut impl FnMut(f64, &SVector<f64, D>) -> Result<SVector<f64, D>, E>,
    t0: f64,
    x0: &SVector<f64, D>,
    t1: f64,
    s: &DopriSettings,
) -> Result<(SVector<f64, D>, usize), DopriError<E>> {
    const C: [f64; 7] = [0.0, 0.2, 0.3, 0.8, 8.0 / 9.0, 1.0, 1.0];
    const A: [[f64; 6]; 7] = [
        [0.0; 6],
        [0.2, 0.0, 0.0, 0.0, 0.0, 0.0],
        [3.0 / 40.0, 9.0 / 40.0, 0.0, 0.0, 0.0, 0.0],
        [44.0 / 45.0, -56.0 / 15.0, 32.0 / 9.0, 0.0, 0.0, 0.0],
        [
            19372.0 / 6561.0,
            -25360.0 / 2187.0,
            64448.0 / 6561.0,
            -212.0 / 729.0,
            0.0,
            0.0,
        ],
        [
            9017.0 / 3168.0,
            -355.0 / 33.0,
            46732.0 / 5247.0,
            49.0 / 176.0,
            -5103.0 / 18656.0,
            0.0,
        ],
        [
            35.0 / 384.0,
            0.0,
            500.0 / 1113.0,
            125.0 / 192.0,
            -2187.0 / 6784.0,
            11.0 / 84.0,
        ],
    ];
    // 5th-order weights are A[6]; the error weights are b5 − b4.
    const E: [f64; 7] = [
        71.0 / 57600.0,
        0.0,
        -71.0 / 16695.0,
        71.0 / 1920.0,
        -17253.0 / 339200.0,
        22.0 / 525.0,
        -1.0 / 40.0,
    ];
    let span = t1 - t0;
    let mut t = t0;
    let mut x = *x0;
    let mut h = s.h0.min(span);
    let mut accepted = 0;
    let mut k = [SVector::<f64, D>::zeros(); 7];
    k[0] = f(t, &x).map_err(DopriError::Model)?;
    for _ in 0..s.max_steps {
        if t >= t1 {
            return Ok((x, accepted));
        }
        h = h.min(t1 - t);
        if h < 1e-14 * span.abs() {
            return Err(DopriError::StepLimit { t });
        }
        for i in 1..7 {
            let mut xi = x;
            for j in 0..i {
                if A[i][j] != 0.0 {
                    xi += k[j] * (h * A[i][j]);
                }
            }
            k[i] = f(t + C[i] * h, &xi).map_err(DopriError::Model)?;
        }
        let mut x5 = x;
        for j in 0..6 {
            x5 += k[j] * (h * A[6][j]);
        }
        let mut err = 0.0f64;
        for c in 0..D {
            let mut e = 0.0;
            for j in 0..7 {
                e += E[j] * k[j][c];
            }
            let sc = s.atol + s.rtol * x[c].abs().max(x5[c].abs());
            err = err.max((h * e / sc).abs());
        }
        if err <= 1.0 {
            t += h;
            x = x5;
            k[0] = k[6]; // first-same-as-last
            accepted += 1;
        }
        let factor = if err == 0.0 {
            5.0
        } else {
            (0.9 * err.powf(-0.2)).clamp(0.2, 5.0)
        };
        h *= factor;
    }
    Err(DopriError::StepLimit { t })
}
