//! Fixed-step RK4 and an adaptive Dormand–Prince 5(4) integrator.
//!
//! Both are generic over a fixed-size state and allocate nothing.

use nalgebra::SVector;

/// One classical Runge–Kutta step of size `h` for `ẋ = f(t, x)`.
///
/// `f` may fail (a singular model); the first error is returned.
#[inline]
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
