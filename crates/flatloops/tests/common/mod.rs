//! Helpers shared by the integration tests of the core: vehicles with
//! unequal inertias, finite differences, a fixed-step RK4, the closed-form
//! error solution of the successive loops, and tolerance assertions.
//!
//! Nothing here is a model: every formula under test comes from the crate,
//! every reference value from an independent route (a finite difference, a
//! second derivation, a closed form).

#![allow(dead_code)]

use flatloops::quadrotor::EulerTrig;
use flatloops::Vehicle;
use nalgebra::{Matrix3, SMatrix, SVector, Vector3};

/// A vehicle with three different principal inertias: the printed typos of
/// eq. (11) hide behind (Iyy − Izz) factors when the inertias are equal.
pub fn unequal() -> Vehicle {
    Vehicle {
        ixx: 1.3,
        iyy: 2.1,
        izz: 3.4,
        ..Vehicle::paper()
    }
}

/// A vehicle with the given inertias, the rest as the paper's.
pub fn with_inertia(ixx: f64, iyy: f64, izz: f64) -> Vehicle {
    Vehicle {
        ixx,
        iyy,
        izz,
        ..Vehicle::paper()
    }
}

/// J = diag(Ixx, Iyy, Izz).
pub fn j_matrix(v: &Vehicle) -> Matrix3<f64> {
    Matrix3::from_diagonal(&Vector3::new(v.ixx, v.iyy, v.izz))
}

/// Shorthand for `EulerTrig::new`.
pub fn trig(eta: &Vector3<f64>) -> EulerTrig {
    EulerTrig::new(eta)
}

/// `|a − b| ≤ abs + rel·max(|a|, |b|)`, elementwise, with a message naming the check.
#[track_caller]
pub fn assert_close<const R: usize, const C: usize>(
    expected: &SMatrix<f64, R, C>,
    actual: &SMatrix<f64, R, C>,
    rel: f64,
    abs: f64,
    what: &str,
) {
    for (i, (e, a)) in expected.iter().zip(actual.iter()).enumerate() {
        let tol = abs + rel * e.abs().max(a.abs());
        assert!(
            (e - a).abs() <= tol && e.is_finite() && a.is_finite(),
            "{what}: entry {i}: expected {e}, got {a} (|diff| = {:e}, tol = {tol:e})\nexpected = {expected}\nactual = {actual}",
            (e - a).abs()
        );
    }
}

/// Scalar version of [`assert_close`].
#[track_caller]
pub fn assert_close_f(expected: f64, actual: f64, rel: f64, abs: f64, what: &str) {
    let tol = abs + rel * expected.abs().max(actual.abs());
    assert!(
        (expected - actual).abs() <= tol && expected.is_finite() && actual.is_finite(),
        "{what}: expected {expected}, got {actual} (|diff| = {:e}, tol = {tol:e})",
        (expected - actual).abs()
    );
}

/// Largest absolute entry.
pub fn max_abs<const R: usize, const C: usize>(m: &SMatrix<f64, R, C>) -> f64 {
    m.iter().fold(0.0_f64, |a, v| a.max(v.abs()))
}

/// Central difference `(f(s + h) − f(s − h)) / 2h` of a matrix-valued function.
pub fn central_diff<const R: usize, const C: usize>(
    f: impl Fn(f64) -> SMatrix<f64, R, C>,
    s: f64,
    h: f64,
) -> SMatrix<f64, R, C> {
    (f(s + h) - f(s - h)) / (2.0 * h)
}

/// Scalar central difference.
pub fn central_diff_f(f: impl Fn(f64) -> f64, s: f64, h: f64) -> f64 {
    (f(s + h) - f(s - h)) / (2.0 * h)
}

/// Gradient of a scalar function of a 3-vector by central differences.
pub fn gradient3(f: impl Fn(&Vector3<f64>) -> f64, x: &Vector3<f64>, h: f64) -> Vector3<f64> {
    let mut g = Vector3::zeros();
    for i in 0..3 {
        let mut e = Vector3::zeros();
        e[i] = h;
        g[i] = (f(&(x + e)) - f(&(x - e))) / (2.0 * h);
    }
    g
}

/// One classical RK4 step of `ẏ = f(t, y)` (h may be negative).
pub fn rk4_step<const N: usize>(
    f: &impl Fn(f64, &SVector<f64, N>) -> SVector<f64, N>,
    t: f64,
    y: &SVector<f64, N>,
    h: f64,
) -> SVector<f64, N> {
    let k1 = f(t, y);
    let k2 = f(t + 0.5 * h, &(y + k1 * (0.5 * h)));
    let k3 = f(t + 0.5 * h, &(y + k2 * (0.5 * h)));
    let k4 = f(t + h, &(y + k3 * h));
    y + (k1 + k2 * 2.0 + k3 * 2.0 + k4) * (h / 6.0)
}

/// Integrates `ẏ = f(t, y)` from `t0` over `steps` RK4 steps of size `h`,
/// calling `visit(t, y)` after every step.
pub fn rk4<const N: usize>(
    f: impl Fn(f64, &SVector<f64, N>) -> SVector<f64, N>,
    t0: f64,
    y0: SVector<f64, N>,
    h: f64,
    steps: usize,
    mut visit: impl FnMut(f64, &SVector<f64, N>),
) -> SVector<f64, N> {
    let mut y = y0;
    for i in 0..steps {
        let t = t0 + i as f64 * h;
        y = rk4_step(&f, t, &y, h);
        visit(t + h, &y);
    }
    y
}

/// The closed-form solution of one channel of the ideal error dynamics
/// `ė₁ = −k₁e₁ + e₂`, `ė₂ = −k₂e₂`:
///
/// ```text
/// e₂(t) = e₂(0) e^{−k₂t}
/// e₁(t) = e₁(0) e^{−k₁t} + e₂(0) (e^{−k₂t} − e^{−k₁t}) / (k₁ − k₂)     k₁ ≠ k₂
/// e₁(t) = e₁(0) e^{−kt}  + e₂(0) t e^{−kt}                              k₁ = k₂ = k
/// ```
///
/// The two forms agree in the limit k₂ → k₁; near it the first loses digits
/// to cancellation, so the limit form is used when |k₁ − k₂| is tiny.
/// Returns `(e₁, e₂, ė₁, ė₂)`.
pub fn closed_form(k1: f64, k2: f64, e10: f64, e20: f64, t: f64) -> (f64, f64, f64, f64) {
    let (x1, x2) = ((-k1 * t).exp(), (-k2 * t).exp());
    let e2 = e20 * x2;
    let e1 = if (k1 - k2).abs() < 1e-9 * k1.max(k2) {
        e10 * x1 + e20 * t * x1
    } else {
        e10 * x1 + e20 * (x2 - x1) / (k1 - k2)
    };
    (e1, e2, -k1 * e1 + e2, -k2 * e2)
}
