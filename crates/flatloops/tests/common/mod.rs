//! Helpers shared by the integration tests of the core: vehicles with
//! unequal inertias, finite differences, a fixed-step RK4, the closed-form
//! error solution of the successive loops, closed-form reference signals,
//! a wrapper that checks an instance's inversion hook is the one the chain
//! calls, and tolerance assertions.
//!
//! Nothing here is a model: every formula under test comes from the crate,
//! every reference value from an independent route (a finite difference, a
//! second derivation, a closed form).

#![allow(dead_code)]

use core::cell::Cell;
use core::ops::{Add, Div, Mul, Sub};
use flatloops::chain::{generic_inverse, Blocks, ChainOutput, Gain, Scalar};
use flatloops::quadrotor::EulerTrig;
use flatloops::Vehicle;
use nalgebra::{Matrix3, SMatrix, SVector, Vector2, Vector3};
use proptest::prelude::{prop_assert, TestCaseError};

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

/// The first four entries of `y` as two 2-vectors, `[y₀ y₁]` and
/// `[y₂ y₃]`: the two blocks of a two-link arm's state.
pub fn blocks2<const M: usize>(y: &SVector<f64, M>) -> [Vector2<f64>; 2] {
    [Vector2::new(y[0], y[1]), Vector2::new(y[2], y[3])]
}

/// `[a, b, …]` in scientific notation.
pub fn sci(v: &[f64]) -> String {
    let s: Vec<String> = v.iter().map(|x| format!("{x:.1e}")).collect();
    format!("[{}]", s.join(", "))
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

/// Five-point central differences of the first four derivatives from
/// samples at t − 2h … t + 2h. Truncation errors: h⁴/30·f⁽⁵⁾, h⁴/90·f⁽⁶⁾,
/// h²/4·f⁽⁵⁾, h²/6·f⁽⁶⁾; rounding about 1.5ε|f|/h and 5ε|f|/h² for the
/// first two.
pub fn five_point<T>(s: [T; 5], h: f64) -> [T; 4]
where
    T: Copy + Add<Output = T> + Sub<Output = T> + Mul<f64, Output = T> + Div<f64, Output = T>,
{
    let [m2, m1, z, p1, p2] = s;
    [
        (m2 - m1 * 8.0 + p1 * 8.0 - p2) / (12.0 * h),
        (m1 * 16.0 + p1 * 16.0 - m2 - z * 30.0 - p2) / (12.0 * h * h),
        (m1 * 2.0 + p2 - m2 - p1 * 2.0) / (2.0 * h * h * h),
        (m2 + z * 6.0 + p2 - m1 * 4.0 - p1 * 4.0) / (h * h * h * h),
    ]
}

/// A state RK4 can step: a vector, or a tuple (array) of vectors stepped
/// elementwise.
pub trait OdeState: Copy {
    /// `self + s·b`.
    fn axpy(&self, s: f64, b: &Self) -> Self;
    /// RK4's update `self + (k₁ + 2k₂ + 2k₃ + k₄)·h/6`.
    fn rk4_update(&self, k: [&Self; 4], h: f64) -> Self;
}

impl<const N: usize> OdeState for SVector<f64, N> {
    fn axpy(&self, s: f64, b: &Self) -> Self {
        self + b * s
    }
    fn rk4_update(&self, [k1, k2, k3, k4]: [&Self; 4], h: f64) -> Self {
        self + (k1 + k2 * 2.0 + k3 * 2.0 + k4) * (h / 6.0)
    }
}

impl<T: OdeState, const M: usize> OdeState for [T; M] {
    fn axpy(&self, s: f64, b: &Self) -> Self {
        core::array::from_fn(|i| self[i].axpy(s, &b[i]))
    }
    fn rk4_update(&self, k: [&Self; 4], h: f64) -> Self {
        core::array::from_fn(|i| self[i].rk4_update(k.map(|k| &k[i]), h))
    }
}

/// One classical RK4 step of `ẏ = f(t, y)` (h may be negative).
pub fn rk4_step<Y: OdeState>(f: &impl Fn(f64, &Y) -> Y, t: f64, y: &Y, h: f64) -> Y {
    let k1 = f(t, y);
    let k2 = f(t + 0.5 * h, &y.axpy(0.5 * h, &k1));
    let k3 = f(t + 0.5 * h, &y.axpy(0.5 * h, &k2));
    let k4 = f(t + h, &y.axpy(h, &k3));
    y.rk4_update([&k1, &k2, &k3, &k4], h)
}

/// The state of `ẏ = f(t, y)` after `span` from `(t, y)` (`span` may be
/// negative), in `steps` RK4 steps.
pub fn rk4_flow<Y: OdeState>(
    f: impl Fn(f64, &Y) -> Y,
    t: f64,
    y: &Y,
    span: f64,
    steps: usize,
) -> Y {
    let h = span / steps as f64;
    let mut y = *y;
    for n in 0..steps {
        y = rk4_step(&f, t + n as f64 * h, &y, h);
    }
    y
}

/// Integrates `ẏ = f(t, y)` from `t0` over `steps` RK4 steps of size `h`,
/// calling `visit(t, y)` after every step.
pub fn rk4<Y: OdeState>(
    f: impl Fn(f64, &Y) -> Y,
    t0: f64,
    y0: Y,
    h: f64,
    steps: usize,
    mut visit: impl FnMut(f64, &Y),
) -> Y {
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

/// A closed-form signal `offset + rate·t + Σ a sin(ωt + φ)` with its first
/// four derivatives: d⁽ᵏ⁾/dtᵏ sin(ωt + φ) = ωᵏ sin(ωt + φ + kπ/2).
#[derive(Clone, Copy)]
pub struct Wave {
    pub offset: f64,
    pub rate: f64,
    /// `(a, ω, φ)` of each term.
    pub terms: [(f64, f64, f64); 2],
}

impl Wave {
    pub const fn new(offset: f64, rate: f64, terms: [(f64, f64, f64); 2]) -> Self {
        Self {
            offset,
            rate,
            terms,
        }
    }

    /// The value and the first four derivatives at t.
    pub fn derivatives(&self, t: f64) -> [f64; 5] {
        let mut d = [self.offset + self.rate * t, self.rate, 0.0, 0.0, 0.0];
        for &(a, w, p) in &self.terms {
            let (s, c) = (w * t + p).sin_cos();
            d[0] += a * s;
            d[1] += a * w * c;
            d[2] -= a * w * w * s;
            d[3] -= a * w * w * w * c;
            d[4] += a * w * w * w * w * s;
        }
        d
    }
}

/// The derivatives `d[k]` of a vector of waves.
pub fn wave_derivatives<const N: usize>(w: &[Wave; N], t: f64) -> [SVector<f64, N>; 5] {
    let d: [[f64; 5]; N] = core::array::from_fn(|c| w[c].derivatives(t));
    core::array::from_fn(|k| SVector::from_fn(|c, _| d[c][k]))
}

/// An instance of B blocks behind a wrapper that answers NaN for the last
/// block's drift and gain, which the chain needs only if it bypasses the
/// inversion hook (the drifts and gains of the other blocks enter the
/// states' motion, so they are forwarded), and that forwards `invert` to
/// the instance, counting its calls per block; [`Guarded::tampered`] also
/// adds a constant to the value of one block's inversion, to show that what
/// the hook returns is what the chain uses.
pub struct Guarded<'a, T, const B: usize> {
    pub inner: &'a T,
    pub calls: Cell<[usize; B]>,
    /// `(block, delta)`: `delta` added to that block's inversion.
    pub tamper: Option<(usize, f64)>,
}

impl<'a, T, const B: usize> Guarded<'a, T, B> {
    pub fn new(inner: &'a T) -> Self {
        Self {
            inner,
            calls: Cell::new([0; B]),
            tamper: None,
        }
    }

    /// The wrapper with `delta` added to the value of `block`'s inversion.
    pub fn tampered(inner: &'a T, block: usize, delta: f64) -> Self {
        Self {
            tamper: Some((block, delta)),
            ..Self::new(inner)
        }
    }
}

impl<T: Blocks<N, B>, const N: usize, const B: usize> Blocks<N, B> for Guarded<'_, T, B> {
    fn drift<S: Scalar>(&self, i: usize, x: &[SVector<S, N>]) -> SVector<S, N> {
        if i == B - 1 {
            return SVector::repeat(S::constant(f64::NAN));
        }
        self.inner.drift(i, x)
    }
    fn gain<S: Scalar>(&self, i: usize, x: &[SVector<S, N>]) -> Gain<S, N> {
        if i == B - 1 {
            return Gain::Full(SMatrix::repeat(S::constant(f64::NAN)));
        }
        self.inner.gain(i, x)
    }
    fn invert<S: Scalar>(
        &self,
        i: usize,
        x: &[SVector<S, N>],
        w: &SVector<S, N>,
    ) -> Option<SVector<S, N>> {
        let mut c = self.calls.get();
        c[i] += 1;
        self.calls.set(c);
        let y = self.inner.invert(i, x, w)?;
        Some(match self.tamper {
            Some((block, delta)) if block == i => y.map(|s| s + delta),
            _ => y,
        })
    }
}

/// Every bit of a chain output: the input, each block's error and every
/// coefficient of each setpoint's jet.
pub fn bits<const N: usize, const B: usize>(o: &ChainOutput<N, B>) -> Vec<u64> {
    let mut v: Vec<u64> = o.u.iter().map(|x| x.to_bits()).collect();
    for i in 0..B {
        v.extend(o.errors[i].iter().map(|x| x.to_bits()));
        v.extend(o.setpoints[i].iter().flat_map(|j| j.c.map(f64::to_bits)));
    }
    v
}

/// Each block's inversion hook against [`generic_inverse`], coefficient by
/// coefficient (`coeffs` lists a scalar's: its value, or a jet's
/// coefficients): `|hook − generic| ≤ tol(hook, scale)`, `scale` the
/// largest of 1 and the hook's coefficients in absolute value.
pub fn overrides_match_generic<Sys, S, const N: usize, const B: usize>(
    sys: &Sys,
    x: &[SVector<S, N>; B],
    w: &SVector<S, N>,
    coeffs: impl Fn(&S) -> Vec<f64>,
    tol: fn(f64, f64) -> f64,
) -> Result<(), TestCaseError>
where
    Sys: Blocks<N, B>,
    S: Scalar,
{
    for i in 0..B {
        let a = sys.invert(i, &x[..=i], w).unwrap();
        let b = generic_inverse(sys, i, &x[..=i], w).unwrap();
        let scale = a
            .iter()
            .flat_map(&coeffs)
            .fold(1.0f64, |m, v| m.max(v.abs()));
        for (p, q) in a.iter().zip(b.iter()) {
            for (u, v) in coeffs(p).into_iter().zip(coeffs(q)) {
                prop_assert!(
                    (u - v).abs() <= tol(u, scale),
                    "block {i}: override {u} vs generic {v}"
                );
            }
        }
    }
    Ok(())
}

/// The paper-form reference of the errata and sliding-mode tests: an
/// off-centre ellipse climbing at 0.2 m/s, roll and pitch swinging on their
/// own periods, yaw ramping.
pub fn reference() -> flatloops::control::PaperReference {
    flatloops::control::PaperReference {
        path: flatloops::trajectory::Path::Helix(flatloops::trajectory::EllipseHelix {
            center: [0.5, -0.3],
            phase: 0.4,
            ..flatloops::trajectory::EllipseHelix::about_origin([2.0, 1.5], 12.0, 0.2, 1.0)
        }),
        attitude: flatloops::trajectory::Attitude {
            roll: flatloops::trajectory::Signal::Sine {
                offset: 0.05,
                amplitude: 0.2,
                period: 5.0,
                phase: 0.0,
            },
            pitch: flatloops::trajectory::Signal::Sine {
                offset: -0.1,
                amplitude: 0.15,
                period: 7.0,
                phase: 1.0,
            },
            yaw: flatloops::trajectory::Signal::Ramp {
                offset: 0.3,
                rate: 0.25,
            },
        },
    }
}
