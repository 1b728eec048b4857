//! Wind: a constant mean wind, discrete `1 − cos` gusts and Dryden
//! turbulence, all deterministic for a given seed.
//!
//! # How wind acts on the vehicle
//!
//! Wind is an inertial-frame air velocity `w(t)` \[m/s\]. The aerodynamic
//! force depends on the velocity of the vehicle *relative to the air*:
//!
//! ```text
//! A = −K (ξ̇ − w)          K = diag(Kx, Ky, Kz)        (relative-velocity drag)
//!   = −K ξ̇  +  K w
//! ```
//!
//! so with the `Velocity` drag model the plant's own `−K ξ̇` is kept and the
//! wind adds the external force `K w` ([`wind_force`]); [`relative_drag`]
//! gives the whole `A`. With the paper's `Position` drag model (`A = −K ξ`,
//! no airspeed in it) the same external force `K w` is added: it is the force
//! a vehicle at rest feels in the wind `w`, so a wind of a given strength
//! pushes equally hard under either model.
//!
//! # Gusts
//!
//! The discrete gust of MIL-F-8785C §3.7.4 in the time domain: for
//! `t₀ ≤ t ≤ t₀ + d`, `w(t) = (A/2)(1 − cos(2π (t − t₀)/d))`, zero outside,
//! peak `A` at `t₀ + d/2` ([`Gust::velocity`]). It is a smooth function of time
//! and may be evaluated at every integrator stage.
//!
//! # Dryden turbulence
//!
//! The Dryden forms of MIL-F-8785C (identical to MIL-HDBK-1797 with its
//! `L_v = L_u/2`, `L_w = h/2` re-definition), one-sided spectra over temporal
//! frequency ω ∈ \[0, ∞) with `∫Φ dω = σ²`, airspeed `V`:
//!
//! ```text
//! Φ_u(ω) = σ_u² (2L_u/πV) / (1 + (L_u ω/V)²)
//! Φ_v(ω) = σ_v² (L_v/πV) (1 + 3(L_v ω/V)²) / (1 + (L_v ω/V)²)²      (same for w)
//! H_u(s) = σ_u √(2L_u/πV) · 1/(1 + (L_u/V)s)
//! H_v(s) = σ_v √(L_v/πV) · (1 + √3 (L_v/V)s)/(1 + (L_v/V)s)²
//! ```
//!
//! whose autocorrelations are `R_u(τ) = σ_u² e^{−Vτ/L_u}` and
//! `R_v(τ) = σ_v² (1 − Vτ/2L_v) e^{−Vτ/L_v}`. Low-altitude model
//! (10 ft ≤ h ≤ 1000 ft, h in feet): `L_w = h`, `L_u = L_v = h/(0.177 +
//! 0.000823h)^1.2`, `σ_w = 0.1·W20`, `σ_u = σ_v = σ_w/(0.177 + 0.000823h)^0.4`,
//! with `W20` the wind speed at 20 ft (light 15 kt ≈ 7.7 m/s, moderate 30 kt,
//! severe 45 kt).
//!
//! Each filter is realised in state space (`H_u` first order, `H_v`, `H_w`
//! second order with a double pole at `−V/L`) and **discretised exactly**:
//! the state transition is `e^{AT}` and the driving noise has the exact
//! covariance `Q_d = ∫₀ᵀ e^{Aτ} B q Bᵀ e^{Aᵀτ} dτ` in closed form, and the
//! filters start from their stationary distribution. The sampled turbulence
//! therefore has exactly the Dryden autocorrelation at the sample instants,
//! for any step `T`, and is held constant between samples ([`Wind::advance`]
//! once per step). `u` is along `heading` in the horizontal plane, `v`
//! perpendicular to it (to the left), `w` vertical (+z up).

use crate::rng::{stream_rng, Rng, Stream};
use flatloops::Vehicle;
use nalgebra::{Matrix2, Vector2, Vector3};
use rand::Rng as _;
use rand_distr::StandardNormal;
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;

/// Metres per foot.
const FT: f64 = 0.3048;

/// A bad wind setting: the field, its value and what is allowed.
pub type WindError = crate::setting::SettingError;

crate::setting::bad_setting!("wind");

/// The largest wind speed a setting may give, per axis \[m/s\] (a category
/// 5 hurricane is about 70 m/s).
pub const MAX_SPEED: f64 = 100.0;
const SPEED_ALLOWED: &str = "in [-100, 100] m/s";
const MAX_AIRSPEED: f64 = 1000.0;
const MAX_HEADING: f64 = 1000.0;
/// The largest time a gust may start or last \[s\].
const MAX_TIME: f64 = 1e6;

fn within(x: f64, bound: f64) -> bool {
    x.is_finite() && x.abs() <= bound
}

/// All wind settings of a scenario. The default is calm air.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct WindSettings {
    /// Constant mean wind, inertial frame \[m/s\].
    pub constant: [f64; 3],
    /// Discrete `1 − cos` gusts, added to the mean wind.
    pub gusts: Vec<Gust>,
    /// Dryden turbulence, added to the rest; `None` for none.
    pub dryden: Option<DrydenSettings>,
}

impl WindSettings {
    /// Checks every field; the error names the field, its value and the
    /// allowed range.
    pub fn validate(&self) -> Result<(), WindError> {
        for (i, c) in self.constant.iter().enumerate() {
            if !within(*c, MAX_SPEED) {
                return Err(bad(format!("constant[{i}]"), c, SPEED_ALLOWED));
            }
        }
        for (i, g) in self.gusts.iter().enumerate() {
            g.validate(&format!("gusts[{i}]"))?;
        }
        if let Some(d) = &self.dryden {
            d.validate()?;
        }
        Ok(())
    }
}

/// One discrete gust `w(t) = (A/2)(1 − cos(2π(t − t₀)/d))` on `[t₀, t₀ + d]`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Gust {
    /// Start time t₀ \[s\].
    pub start: f64,
    /// Duration d \[s\] (> 0); the peak is at `start + duration/2`.
    pub duration: f64,
    /// Peak gust velocity A, inertial frame \[m/s\].
    pub amplitude: [f64; 3],
}

impl Gust {
    fn validate(&self, at: &str) -> Result<(), WindError> {
        if !within(self.start, MAX_TIME) {
            return Err(bad(format!("{at}.start"), self.start, "in [-1e6, 1e6] s"));
        }
        if !(within(self.duration, MAX_TIME) && self.duration > 0.0) {
            return Err(bad(
                format!("{at}.duration"),
                self.duration,
                "in (0, 1e6] s",
            ));
        }
        for (i, a) in self.amplitude.iter().enumerate() {
            if !within(*a, MAX_SPEED) {
                return Err(bad(format!("{at}.amplitude[{i}]"), a, SPEED_ALLOWED));
            }
        }
        Ok(())
    }

    /// The gust velocity at time `t`.
    #[inline]
    pub fn velocity(&self, t: f64) -> Vector3<f64> {
        let s = t - self.start;
        if !(0.0..=self.duration).contains(&s) {
            return Vector3::zeros();
        }
        let shape = 0.5 * (1.0 - (2.0 * PI * s / self.duration).cos());
        Vector3::from(self.amplitude) * shape
    }
}

/// Dryden turbulence settings (low-altitude model).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DrydenSettings {
    /// Altitude h \[m\], in the low-altitude range 3.048 m (10 ft) to 304.8 m
    /// (1000 ft).
    pub altitude: f64,
    /// Wind speed at 20 ft, W20 \[m/s\] (≥ 0); sets the intensity σ_w = 0.1·W20.
    pub w20: f64,
    /// Airspeed V \[m/s\] (> 0) at which the frozen turbulence field is swept
    /// past the vehicle. A hovering vehicle sees it at the mean wind speed;
    /// use that, with a floor of about 1 m/s.
    pub airspeed: f64,
    /// Direction of the along-wind (u) axis in the inertial x–y plane \[rad\],
    /// from +x towards +y.
    #[serde(default)]
    pub heading: f64,
}

impl DrydenSettings {
    /// Checks every field.
    pub fn validate(&self) -> Result<(), WindError> {
        if !(self.altitude.is_finite() && (10.0 * FT..=1000.0 * FT).contains(&self.altitude)) {
            return Err(bad(
                "dryden.altitude",
                self.altitude,
                "3.048 to 304.8 m (the low-altitude model, 10 to 1000 ft)",
            ));
        }
        if !(within(self.w20, MAX_SPEED) && self.w20 >= 0.0) {
            return Err(bad("dryden.w20", self.w20, "in [0, 100] m/s"));
        }
        if !(within(self.airspeed, MAX_AIRSPEED) && self.airspeed > 0.0) {
            return Err(bad("dryden.airspeed", self.airspeed, "in (0, 1000] m/s"));
        }
        if !within(self.heading, MAX_HEADING) {
            return Err(bad("dryden.heading", self.heading, "in [-1000, 1000] rad"));
        }
        Ok(())
    }

    /// Intensities and scale lengths of the low-altitude model.
    pub fn parameters(&self) -> DrydenParameters {
        let h_ft = self.altitude / FT;
        let f = 0.177 + 0.000823 * h_ft;
        let sigma_w = 0.1 * self.w20;
        let sigma_u = sigma_w / f.powf(0.4);
        let l_u = self.altitude / f.powf(1.2);
        DrydenParameters {
            sigma: [sigma_u, sigma_u, sigma_w],
            length: [l_u, l_u, self.altitude],
            airspeed: self.airspeed,
        }
    }
}

/// Intensities and scale lengths of the three Dryden components `(u, v, w)`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DrydenParameters {
    /// Standard deviations σ_u, σ_v, σ_w \[m/s\].
    pub sigma: [f64; 3],
    /// Scale lengths L_u, L_v, L_w \[m\].
    pub length: [f64; 3],
    /// Airspeed V \[m/s\].
    pub airspeed: f64,
}

impl DrydenParameters {
    /// The model autocorrelation of component `i` (0 = u, 1 = v, 2 = w) at lag
    /// `tau` \[s\].
    pub fn autocorrelation(&self, i: usize, tau: f64) -> f64 {
        let r = self.airspeed * tau.abs() / self.length[i];
        let s2 = self.sigma[i] * self.sigma[i];
        if i == 0 {
            s2 * (-r).exp()
        } else {
            s2 * (1.0 - 0.5 * r) * (-r).exp()
        }
    }
}

/// `1 − e^{−x} Σ_{k=0}^{n} x^k/k!` (the regularised lower incomplete gamma
/// `P(n+1, x)`), accurate for small `x` too.
fn gamma_tail(n: u32, x: f64) -> f64 {
    if x < 2.0 {
        // e^{−x} Σ_{k>n} x^k/k!: no cancellation.
        let mut term = 1.0;
        for k in 1..=n {
            term *= x / k as f64;
        }
        let mut sum = 0.0;
        let mut k = n + 1;
        loop {
            term *= x / k as f64;
            sum += term;
            if term < 1e-18 * sum || k > n + 60 {
                break;
            }
            k += 1;
        }
        (-x).exp() * sum
    } else {
        let mut term = 1.0;
        let mut sum = 1.0;
        for k in 1..=n {
            term *= x / k as f64;
            sum += term;
        }
        1.0 - (-x).exp() * sum
    }
}

/// First-order Gauss–Markov filter `x_{k+1} = a x_k + s n_k` (exact `H_u`).
#[derive(Debug, Clone)]
struct FirstOrder {
    a: f64,
    s: f64,
    sigma: f64,
    x: f64,
}

impl FirstOrder {
    fn new(sigma: f64, pole: f64, dt: f64) -> Self {
        let a = (-pole * dt).exp();
        let s = sigma * (-(-2.0 * pole * dt).exp_m1()).sqrt();
        Self {
            a,
            s,
            sigma,
            x: 0.0,
        }
    }
}

/// Second-order filter with a double pole (exact `H_v`, `H_w`):
/// state `z = [x, ẋ]` of `ẍ + 2aẋ + a²x = n(t)`, output `a²x + √3 a ẋ`.
#[derive(Debug, Clone)]
struct SecondOrder {
    phi: Matrix2<f64>,
    chol: Matrix2<f64>,
    stationary_std: Vector2<f64>,
    c: Vector2<f64>,
    z: Vector2<f64>,
}

impl SecondOrder {
    fn new(sigma: f64, a: f64, dt: f64) -> Self {
        let e = (-a * dt).exp();
        let phi = Matrix2::new(
            e * (1.0 + a * dt),
            e * dt,
            -e * a * a * dt,
            e * (1.0 - a * dt),
        );
        // Noise intensity q such that var(output) = σ²: var = q·a.
        let q = sigma * sigma / a;
        // I_n = ∫₀ᵀ τⁿ e^{−2aτ} dτ = n!/(2a)^{n+1} · P(n+1, 2aT).
        let b = 2.0 * a;
        let x = b * dt;
        let i0 = gamma_tail(0, x) / b;
        let i1 = gamma_tail(1, x) / (b * b);
        let i2 = 2.0 * gamma_tail(2, x) / (b * b * b);
        // e^{Aτ}B = e^{−aτ}[τ, 1 − aτ]ᵀ.
        let q00 = q * i2;
        let q01 = q * (i1 - a * i2);
        let q11 = q * (i0 - 2.0 * a * i1 + a * a * i2);
        let l00 = q00.sqrt();
        let l10 = if l00 > 0.0 { q01 / l00 } else { 0.0 };
        let l11 = (q11 - l10 * l10).max(0.0).sqrt();
        Self {
            phi,
            chol: Matrix2::new(l00, 0.0, l10, l11),
            // Stationary covariance diag(q/4a³, q/4a).
            stationary_std: Vector2::new((q / (4.0 * a * a * a)).sqrt(), (q / (4.0 * a)).sqrt()),
            c: Vector2::new(a * a, 3f64.sqrt() * a),
            z: Vector2::zeros(),
        }
    }

    #[inline]
    fn output(&self) -> f64 {
        self.c.dot(&self.z)
    }
}

/// Dryden turbulence, sampled every `dt` and held in between.
#[derive(Debug, Clone)]
pub struct Dryden {
    parameters: DrydenParameters,
    heading: (f64, f64),
    u: FirstOrder,
    v: SecondOrder,
    w: SecondOrder,
    rng: Rng,
}

impl Dryden {
    /// Turbulence with step `dt` \[s\], its generator seeded with `seed`; the
    /// filters start in their stationary distribution.
    pub fn new(settings: &DrydenSettings, dt: f64, seed: u64) -> Result<Self, WindError> {
        settings.validate()?;
        check_dt(dt)?;
        let p = settings.parameters();
        let pole = |i: usize| p.airspeed / p.length[i];
        let mut d = Self {
            parameters: p,
            heading: settings.heading.sin_cos(),
            u: FirstOrder::new(p.sigma[0], pole(0), dt),
            v: SecondOrder::new(p.sigma[1], pole(1), dt),
            w: SecondOrder::new(p.sigma[2], pole(2), dt),
            rng: stream_rng(seed, Stream::Wind),
        };
        d.u.x = d.u.sigma * d.normal();
        for k in 0..2 {
            let n = d.normal();
            d.v.z[k] = d.v.stationary_std[k] * n;
        }
        for k in 0..2 {
            let n = d.normal();
            d.w.z[k] = d.w.stationary_std[k] * n;
        }
        Ok(d)
    }

    #[inline]
    fn normal(&mut self) -> f64 {
        self.rng.sample(StandardNormal)
    }

    /// The model's intensities and lengths.
    pub fn parameters(&self) -> &DrydenParameters {
        &self.parameters
    }

    /// The current `(u, v, w)` components in the wind axes \[m/s\].
    #[inline]
    pub fn components(&self) -> Vector3<f64> {
        Vector3::new(self.u.x, self.v.output(), self.w.output())
    }

    /// The current turbulence velocity in the inertial frame \[m/s\].
    #[inline]
    pub fn velocity(&self) -> Vector3<f64> {
        let c = self.components();
        let (s, co) = self.heading;
        Vector3::new(co * c[0] - s * c[1], s * c[0] + co * c[1], c[2])
    }

    /// Advances the turbulence by one step.
    #[inline]
    pub fn advance(&mut self) {
        let n = self.normal();
        self.u.x = self.u.a * self.u.x + self.u.s * n;
        let n = Vector2::new(self.normal(), self.normal());
        self.v.z = self.v.phi * self.v.z + self.v.chol * n;
        let n = Vector2::new(self.normal(), self.normal());
        self.w.z = self.w.phi * self.w.z + self.w.chol * n;
    }
}

fn check_dt(dt: f64) -> Result<(), WindError> {
    if !(dt.is_finite() && dt > 0.0) {
        return Err(bad("dt", dt, "a finite step > 0 s"));
    }
    Ok(())
}

/// The wind of one run: mean + gusts (functions of time) + turbulence (held
/// between steps).
#[derive(Debug, Clone)]
pub struct Wind {
    constant: Vector3<f64>,
    gusts: Vec<Gust>,
    dryden: Option<Dryden>,
}

impl Wind {
    /// The wind of `settings` for a simulation with step `dt` \[s\]; `seed` is
    /// the run's seed (the turbulence uses its [`Stream::Wind`] stream).
    pub fn new(settings: &WindSettings, dt: f64, seed: u64) -> Result<Self, WindError> {
        settings.validate()?;
        check_dt(dt)?;
        let dryden = match &settings.dryden {
            Some(d) => Some(Dryden::new(d, dt, seed)?),
            None => None,
        };
        Ok(Self {
            constant: Vector3::from(settings.constant),
            gusts: settings.gusts.clone(),
            dryden,
        })
    }

    /// Calm air.
    pub fn calm() -> Self {
        Self {
            constant: Vector3::zeros(),
            gusts: Vec::new(),
            dryden: None,
        }
    }

    /// The deterministic part (mean + gusts) at time `t`: smooth in `t`, safe
    /// to evaluate at every integrator stage.
    #[inline]
    pub fn deterministic(&self, t: f64) -> Vector3<f64> {
        self.gusts
            .iter()
            .fold(self.constant, |acc, g| acc + g.velocity(t))
    }

    /// The turbulence currently held (zero without Dryden).
    #[inline]
    pub fn turbulence(&self) -> Vector3<f64> {
        self.dryden
            .as_ref()
            .map_or_else(Vector3::zeros, Dryden::velocity)
    }

    /// The wind velocity at time `t` within the current step \[m/s\].
    #[inline]
    pub fn velocity(&self, t: f64) -> Vector3<f64> {
        self.deterministic(t) + self.turbulence()
    }

    /// Advances the turbulence by one step; call once per step, after the step.
    #[inline]
    pub fn advance(&mut self) {
        if let Some(d) = &mut self.dryden {
            d.advance();
        }
    }
}

/// The external force `K w` \[N\] that a wind `w` adds to the translational
/// dynamics (see the module doc).
#[inline]
pub fn wind_force(vehicle: &Vehicle, wind: &Vector3<f64>) -> Vector3<f64> {
    Vector3::new(
        vehicle.kx * wind[0],
        vehicle.ky * wind[1],
        vehicle.kz * wind[2],
    )
}

/// The relative-velocity drag `A = −K(ξ̇ − w)` \[N\].
#[inline]
pub fn relative_drag(
    vehicle: &Vehicle,
    velocity: &Vector3<f64>,
    wind: &Vector3<f64>,
) -> Vector3<f64> {
    -wind_force(vehicle, &(velocity - wind))
}

#[cfg(test)]
mod tests {
    //! The sampled Dryden process must have the model's variance and
    //! autocorrelation `R(τ)` (the Fourier transform of its spectrum Φ(ω)) at
    //! every lag, because the discretisation is exact. Sample statistics of a
    //! correlated series of `N` samples have a standard error of roughly
    //! `σ²·√(2(1+ρ²)/(N(1−ρ²)))` (ρ the one-step correlation); the
    //! tolerances below are about four of those.

    use super::*;

    fn settings() -> DrydenSettings {
        DrydenSettings {
            altitude: 10.0,
            w20: 15.0,
            airspeed: 20.0,
            heading: 0.0,
        }
    }

    /// Sample autocovariance of `x` at lags `0..=max_lag` (mean assumed 0).
    fn autocovariance(x: &[f64], lag: usize) -> f64 {
        let n = x.len() - lag;
        (0..n).map(|k| x[k] * x[k + lag]).sum::<f64>() / n as f64
    }

    #[test]
    fn low_altitude_parameters() {
        // h = 10 m = 32.808 ft: f = 0.177 + 0.000823·32.808 = 0.20400;
        // L_u = 10/f^1.2, σ_u = 1.5/f^0.4.
        let p = settings().parameters();
        let f: f64 = 0.177 + 0.000823 * (10.0 / 0.3048);
        assert!((p.length[0] - 10.0 / f.powf(1.2)).abs() < 1e-12);
        assert!((p.length[0] - 67.366).abs() < 1e-3, "L_u = {}", p.length[0]);
        assert_eq!(p.length[2], 10.0);
        assert_eq!(p.sigma[2], 1.5);
        assert!((p.sigma[0] - 2.833).abs() < 1e-3, "σ_u = {}", p.sigma[0]);
    }

    #[test]
    fn dryden_variance_and_autocorrelation_match_the_model() {
        let dt = 0.25;
        let n = 200_000;
        let mut d = Dryden::new(&settings(), dt, 11).unwrap();
        let p = *d.parameters();
        let mut series = [vec![], vec![], vec![]];
        for _ in 0..n {
            let c = d.components();
            for i in 0..3 {
                series[i].push(c[i]);
            }
            d.advance();
        }
        for i in 0..3 {
            let s2 = p.sigma[i] * p.sigma[i];
            let var = autocovariance(&series[i], 0);
            eprintln!("Dryden component {i}: variance / σ² = {:.4}", var / s2);
            assert!(
                (var / s2 - 1.0).abs() < 0.05,
                "component {i}: variance {var} vs model {s2}"
            );
            let tc = p.length[i] / p.airspeed;
            for m in [0.5, 1.0, 2.0, 3.0] {
                let lag = (m * tc / dt).round() as usize;
                let r = autocovariance(&series[i], lag) / s2;
                let model = p.autocorrelation(i, lag as f64 * dt) / s2;
                assert!(
                    (r - model).abs() < 0.04,
                    "component {i}, lag {lag}: ρ = {r}, model {model}"
                );
            }
        }
    }

    #[test]
    fn dryden_is_exact_at_a_fine_step_too() {
        // Same statistics at a 1 kHz-like step (exact discretisation): the
        // closed-form noise covariance has no cancellation at small V·T/L.
        let dt = 0.002;
        let mut s = settings();
        s.airspeed = 200.0; // short correlation time keeps the run short
        let mut d = Dryden::new(&s, dt, 5).unwrap();
        let p = *d.parameters();
        let n = 300_000;
        let mut w = Vec::with_capacity(n);
        for _ in 0..n {
            w.push(d.components()[2]);
            d.advance();
        }
        let s2 = p.sigma[2] * p.sigma[2];
        let var = autocovariance(&w, 0);
        assert!((var / s2 - 1.0).abs() < 0.06, "variance {var} vs {s2}");
        // The v/w correlation crosses zero at τ = 2L/V.
        let lag = (2.0 * p.length[2] / p.airspeed / dt).round() as usize;
        let r = autocovariance(&w, lag) / s2;
        assert!(r.abs() < 0.04, "ρ(2L/V) = {r}");
    }

    #[test]
    fn gamma_tail_is_accurate_on_both_branches() {
        // P(3, x) = 1 − e^{−x}(1 + x + x²/2) ≈ x³/6 for small x.
        let x = 1e-4;
        assert!((gamma_tail(2, x) / (x * x * x / 6.0) - 1.0).abs() < 1e-3);
        for x in [0.5f64, 1.9, 2.0, 5.0] {
            let direct = 1.0 - (-x).exp() * (1.0 + x + 0.5 * x * x);
            assert!((gamma_tail(2, x) - direct).abs() < 1e-14, "x = {x}");
            let direct = 1.0 - (-x).exp() * (1.0 + x);
            assert!((gamma_tail(1, x) - direct).abs() < 1e-14, "x = {x}");
        }
    }

    #[test]
    fn gust_shape_is_exact() {
        let g = Gust {
            start: 2.0,
            duration: 4.0,
            amplitude: [3.0, -1.0, 0.5],
        };
        let a = Vector3::new(3.0, -1.0, 0.5);
        assert_eq!(g.velocity(1.999), Vector3::zeros());
        assert_eq!(g.velocity(2.0), Vector3::zeros());
        assert_eq!(g.velocity(6.0001), Vector3::zeros());
        assert!((g.velocity(4.0) - a).norm() < 1e-15, "peak at mid-gust");
        assert!(
            (g.velocity(3.0) - a * 0.5).norm() < 1e-15,
            "half at a quarter"
        );
        assert!(g.velocity(6.0).norm() < 1e-15);
        for k in 0..=40 {
            let t = 2.0 + 0.1 * k as f64;
            let expected = a * (0.5 * (1.0 - (2.0 * PI * (t - 2.0) / 4.0).cos()));
            assert_eq!(g.velocity(t), expected);
        }
    }

    #[test]
    fn wind_is_seeded_and_sums_its_parts() {
        let s = WindSettings {
            constant: [1.0, 0.0, 0.0],
            gusts: vec![Gust {
                start: 0.0,
                duration: 2.0,
                amplitude: [0.0, 2.0, 0.0],
            }],
            dryden: Some(DrydenSettings {
                heading: 0.7,
                ..settings()
            }),
        };
        let mut a = Wind::new(&s, 0.01, 3).unwrap();
        let mut b = Wind::new(&s, 0.01, 3).unwrap();
        let mut c = Wind::new(&s, 0.01, 4).unwrap();
        for k in 0..100 {
            let t = k as f64 * 0.01;
            assert_eq!(a.velocity(t), b.velocity(t));
            assert_eq!(
                a.velocity(t),
                Vector3::new(1.0, 0.0, 0.0) + s.gusts[0].velocity(t) + a.turbulence()
            );
            a.advance();
            b.advance();
            c.advance();
        }
        assert_ne!(a.turbulence(), c.turbulence());
        // Heading rotates (u, v) into the horizontal plane; w stays vertical.
        let d = a.dryden.as_ref().unwrap();
        let (c3, t3) = (d.components(), d.velocity());
        assert!((c3.xy().norm() - t3.xy().norm()).abs() < 1e-12);
        assert_eq!(c3[2], t3[2]);
    }

    #[test]
    fn relative_velocity_drag() {
        let v = Vehicle::paper();
        let w = Vector3::new(2.0, -1.0, 0.5);
        // At rest in wind w the drag pushes along w with K·w.
        assert_eq!(relative_drag(&v, &Vector3::zeros(), &w), wind_force(&v, &w));
        // Moving with the air: no drag.
        assert_eq!(relative_drag(&v, &w, &w), Vector3::zeros());
    }

    #[test]
    fn bad_settings_name_the_field() {
        let s = WindSettings {
            dryden: Some(DrydenSettings {
                altitude: 1000.0,
                ..settings()
            }),
            ..Default::default()
        };
        let e = s.validate().unwrap_err();
        assert_eq!(e.field, "dryden.altitude");
        let s = WindSettings {
            gusts: vec![Gust {
                start: 0.0,
                duration: 0.0,
                amplitude: [0.0; 3],
            }],
            ..Default::default()
        };
        assert_eq!(s.validate().unwrap_err().field, "gusts[0].duration");
        let t: Result<WindSettings, _> = toml::from_str("constant = [1, 0, 0]\nspeed = 3\n");
        assert!(t.unwrap_err().to_string().contains("speed"));
        let t: WindSettings = toml::from_str(
            "constant = [1.0, 0.0, 0.0]\n[[gusts]]\nstart = 1.0\nduration = 2.0\namplitude = [0.0, 3.0, 0.0]\n[dryden]\naltitude = 10.0\nw20 = 7.7\nairspeed = 5.0\n",
        )
        .unwrap();
        assert!(t.validate().is_ok());
    }
}
