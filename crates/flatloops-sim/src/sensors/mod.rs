//! Sensors and delays: what a controller or estimator sees of the true state.
//!
//! # Measurement model
//!
//! The measurement is `y = h(x) + b + v` with
//!
//! ```text
//! h(x) = H x = [ξ, η, η̇]  ∈ ℝ⁹      position [m], ZYX Euler angles [rad],
//!                                     Euler-angle rates [rad/s]
//! b    = constant bias (settings)
//! v    ~ N(0, diag(σ²)), white, independent per sample and channel
//! ```
//!
//! The velocity ξ̇ is not measured: an estimator infers it from the position.
//! "Rates" are the Euler-angle rates of the paper's state; a gyro's body
//! rates ω relate to them by `η̇ = W⁻¹(η) ω`, which a plant with a body-rate
//! truth model applies before calling [`Sensors::sample`].
//!
//! # Timing
//!
//! [`Sensors::sample`] is called once per control step. A new sample is taken
//! every `period = 1/(rate·dt)` steps (which must be a whole number), at steps
//! 0, period, 2·period, …; in between the last sample is held (sample and
//! hold), and [`Sample::fresh`] says which. A control delay of `N` steps is a
//! [`DelayLine`]: the input applied at step k is the one computed at step
//! k − N (the initial value before that). Both allocate nothing per step.
//!
//! # Sensor models
//!
//! This measurement (position, Euler angles and their rates) is the
//! paper's, and the default. [`SensorSettings::suite`] replaces it by the
//! sensors a vehicle carries ([`suite`]: gyro with bias, accelerometer,
//! position source with latency, yaw source), each at its own rate; the
//! noise, bias and rate fields above then do not apply (the control delay
//! does).

pub mod suite;

use crate::rng::{stream_rng, Rng, Stream};
use flatloops::quadrotor::paper_form::State;
use nalgebra::{SMatrix, SVector};
use rand::Rng as _;
use rand_distr::StandardNormal;
use serde::{Deserialize, Serialize};

/// Dimension of the measurement `[ξ, η, η̇]`.
pub const MEASUREMENT_DIM: usize = 9;
/// A measurement `[x, y, z, φ, θ, ψ, φ̇, θ̇, ψ̇]` (m, rad, rad/s).
pub type Measurement = SVector<f64, MEASUREMENT_DIM>;
/// The measurement matrix type `H` (9 × 12).
pub type MeasurementMatrix = SMatrix<f64, MEASUREMENT_DIM, 12>;

/// The state indices that are measured, in measurement order.
pub const MEASURED_STATES: [usize; MEASUREMENT_DIM] = [0, 1, 2, 3, 4, 5, 9, 10, 11];

/// The largest control delay accepted, in steps.
pub const MAX_DELAY_STEPS: usize = 100_000;

/// The noise-free measurement `h(x) = H x`.
#[inline]
pub fn measure_exact(x: &State) -> Measurement {
    Measurement::from_fn(|i, _| x[MEASURED_STATES[i]])
}

/// The measurement matrix `H` with `h(x) = H x`.
pub fn measurement_matrix() -> MeasurementMatrix {
    MeasurementMatrix::from_fn(|i, j| if MEASURED_STATES[i] == j { 1.0 } else { 0.0 })
}

/// A bad sensor setting: the field, its value and what is allowed.
pub type SensorError = crate::setting::SettingError;

crate::setting::bad_setting!("sensor");

/// Allowed noise standard deviations (m, rad or rad/s): `[0, 1e3]`.
pub const NOISE_RANGE: (f64, f64, &str) = (
    0.0,
    1e3,
    "a standard deviation in [0, 1e3] (m, rad or rad/s)",
);
/// Allowed position biases \[m\]: within ±1 km.
pub const POSITION_BIAS_RANGE: (f64, f64, &str) = (-1e3, 1e3, "in [-1e3, 1e3] m");
/// Allowed attitude biases \[rad\]: within ±π.
pub const ATTITUDE_BIAS_RANGE: (f64, f64, &str) = (
    -core::f64::consts::PI,
    core::f64::consts::PI,
    "in [-pi, pi] rad",
);
/// Allowed rate biases \[rad/s\]: within ±100 rad/s.
pub const RATE_BIAS_RANGE: (f64, f64, &str) = (-100.0, 100.0, "in [-100, 100] rad/s");

/// Sensor settings. The default is perfect: no noise, no bias, a sample
/// every step, no delay.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SensorSettings {
    /// Standard deviation of the position noise, per axis \[m\].
    pub position_noise: [f64; 3],
    /// Standard deviation of the attitude noise, per angle \[rad\].
    pub attitude_noise: [f64; 3],
    /// Standard deviation of the rate noise, per rate \[rad/s\].
    pub rate_noise: [f64; 3],
    /// Constant position bias \[m\].
    pub position_bias: [f64; 3],
    /// Constant attitude bias \[rad\].
    pub attitude_bias: [f64; 3],
    /// Constant rate bias \[rad/s\].
    pub rate_bias: [f64; 3],
    /// Measurement rate \[Hz\]; `None` samples at every control step. Its
    /// period must be a whole number of control steps.
    pub rate_hz: Option<f64>,
    /// Control delay N \[steps\]: the input applied at step k was computed at
    /// step k − N.
    pub delay_steps: usize,
    /// The vehicle's own sensors instead of the measurement above
    /// ([`suite`]); `None` (the default) for the paper's.
    pub suite: Option<suite::SensorSuite>,
}

impl SensorSettings {
    /// Perfect sensors but for white noise of standard deviation `position`
    /// \[m\], `attitude` \[rad\] and `rate` \[rad/s\] on every axis (no bias,
    /// a sample every step, no delay).
    ///
    /// ```
    /// use flatloops_sim::sensors::SensorSettings;
    /// let s = SensorSettings::noisy(0.02, 0.005, 0.01);
    /// assert_eq!((s.position_noise, s.attitude_noise), ([0.02; 3], [0.005; 3]));
    /// assert_eq!(s.rate_noise, [0.01; 3]);
    /// assert_eq!((s.rate_bias, s.rate_hz, s.delay_steps), ([0.0; 3], None, 0));
    /// ```
    pub fn noisy(position: f64, attitude: f64, rate: f64) -> Self {
        Self {
            position_noise: [position; 3],
            attitude_noise: [attitude; 3],
            rate_noise: [rate; 3],
            ..Self::default()
        }
    }

    /// Checks every field (noise ≥ 0 and finite, bias finite, delay within
    /// [`MAX_DELAY_STEPS`]). The rate is checked against the step in
    /// [`Sensors::new`].
    pub fn validate(&self) -> Result<(), SensorError> {
        // Physically meaningful ranges: far beyond any real sensor, and
        // small enough that squares and sums of them stay finite.
        let groups = [
            ("position_noise", self.position_noise, NOISE_RANGE),
            ("attitude_noise", self.attitude_noise, NOISE_RANGE),
            ("rate_noise", self.rate_noise, NOISE_RANGE),
            ("position_bias", self.position_bias, POSITION_BIAS_RANGE),
            ("attitude_bias", self.attitude_bias, ATTITUDE_BIAS_RANGE),
            ("rate_bias", self.rate_bias, RATE_BIAS_RANGE),
        ];
        for (name, v, (lo, hi, allowed)) in groups {
            for (i, x) in v.iter().enumerate() {
                if !(x.is_finite() && *x >= lo && *x <= hi) {
                    return Err(bad(format!("{name}[{i}]"), x, allowed));
                }
            }
        }
        if let Some(r) = self.rate_hz {
            if !(r.is_finite() && r > 0.0 && r <= 1e6) {
                return Err(bad("rate_hz", r, "a rate in (0, 1e6] Hz"));
            }
        }
        if self.delay_steps > MAX_DELAY_STEPS {
            return Err(bad("delay_steps", self.delay_steps, "0 to 100000 steps"));
        }
        if let Some(s) = &self.suite {
            s.validate()?;
        }
        Ok(())
    }

    /// Noise standard deviations in measurement order.
    pub fn noise_std(&self) -> Measurement {
        stack(&self.position_noise, &self.attitude_noise, &self.rate_noise)
    }

    /// Biases in measurement order.
    pub fn bias(&self) -> Measurement {
        stack(&self.position_bias, &self.attitude_bias, &self.rate_bias)
    }

    /// The measurement-noise covariance `R = diag(σ²)`.
    pub fn noise_covariance(&self) -> SMatrix<f64, MEASUREMENT_DIM, MEASUREMENT_DIM> {
        SMatrix::from_diagonal(&self.noise_std().map(|s| s * s))
    }

    /// The sample period in control steps for a control step `dt` \[s\].
    pub fn period_steps(&self, dt: f64) -> Result<u64, SensorError> {
        if !(dt.is_finite() && dt > 0.0) {
            return Err(bad("dt", dt, "a finite step > 0 s"));
        }
        let Some(rate) = self.rate_hz else {
            return Ok(1);
        };
        let p = 1.0 / (rate * dt);
        let n = p.round();
        if n < 1.0 || (p - n).abs() > 1e-6 * n {
            return Err(bad(
                "rate_hz",
                rate,
                "a rate at most the control rate whose period is a whole number of control steps",
            ));
        }
        Ok(n as u64)
    }
}

fn stack(a: &[f64; 3], b: &[f64; 3], c: &[f64; 3]) -> Measurement {
    Measurement::from_column_slice(&[a[0], a[1], a[2], b[0], b[1], b[2], c[0], c[1], c[2]])
}

/// One call's output of [`Sensors::sample`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sample {
    /// The measurement available to the controller at this step.
    pub measurement: Measurement,
    /// Whether it was taken at this step (`false`: held from an earlier one).
    pub fresh: bool,
}

/// Noisy, biased, sampled-and-held measurements of the true state.
#[derive(Debug, Clone)]
pub struct Sensors {
    std: Measurement,
    bias: Measurement,
    period: u64,
    step: u64,
    held: Measurement,
    rng: Rng,
}

impl Sensors {
    /// Sensors for a control step `dt` \[s\]; `seed` is the run's seed (the
    /// noise uses its [`Stream::Sensors`] stream).
    pub fn new(settings: &SensorSettings, dt: f64, seed: u64) -> Result<Self, SensorError> {
        settings.validate()?;
        Ok(Self {
            std: settings.noise_std(),
            bias: settings.bias(),
            period: settings.period_steps(dt)?,
            step: 0,
            held: Measurement::zeros(),
            rng: stream_rng(seed, Stream::Sensors),
        })
    }

    /// The sample period in control steps.
    pub fn period(&self) -> u64 {
        self.period
    }

    /// The measurement at this control step of the true state `x`: a new one
    /// every `period` steps (starting with the first call), the held one
    /// otherwise. Noise is drawn only for new samples.
    #[inline]
    pub fn sample(&mut self, x: &State) -> Sample {
        let fresh = self.step % self.period == 0;
        self.step += 1;
        if fresh {
            let mut y = measure_exact(x) + self.bias;
            for i in 0..MEASUREMENT_DIM {
                if self.std[i] > 0.0 {
                    let n: f64 = self.rng.sample(StandardNormal);
                    y[i] += self.std[i] * n;
                }
            }
            self.held = y;
        }
        Sample {
            measurement: self.held,
            fresh,
        }
    }
}

/// A fixed-size delay line of `N` steps: [`DelayLine::push`] returns the
/// value pushed `N` calls earlier (the initial value for the first `N` calls).
/// The buffer is allocated once, in [`DelayLine::new`].
#[derive(Debug, Clone)]
pub struct DelayLine<T> {
    buf: Box<[T]>,
    head: usize,
}

impl<T: Copy> DelayLine<T> {
    /// A delay of `steps` steps, filled with `initial`.
    pub fn new(steps: usize, initial: T) -> Self {
        Self {
            buf: vec![initial; steps].into_boxed_slice(),
            head: 0,
        }
    }

    /// The delay in steps.
    pub fn steps(&self) -> usize {
        self.buf.len()
    }

    /// Pushes this step's value and returns the one from `N` steps ago.
    #[inline]
    pub fn push(&mut self, value: T) -> T {
        if self.buf.is_empty() {
            return value;
        }
        let out = core::mem::replace(&mut self.buf[self.head], value);
        self.head += 1;
        if self.head == self.buf.len() {
            self.head = 0;
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn state(k: f64) -> State {
        State::from_fn(|i, _| k + i as f64 * 0.1)
    }

    #[test]
    fn perfect_sensors_measure_the_state() {
        let mut s = Sensors::new(&SensorSettings::default(), 0.001, 1).unwrap();
        let x = state(1.0);
        let y = s.sample(&x);
        assert!(y.fresh);
        assert_eq!(y.measurement, measurement_matrix() * x);
        assert_eq!(y.measurement, measure_exact(&x));
        assert_eq!(y.measurement[6], x[9]);
    }

    #[test]
    fn noise_and_bias_have_the_set_statistics() {
        let set = SensorSettings {
            position_noise: [0.1, 0.2, 0.3],
            attitude_noise: [0.01, 0.02, 0.03],
            rate_noise: [0.5, 0.0, 1.0],
            position_bias: [1.0, -1.0, 0.0],
            rate_bias: [0.0, 0.25, 0.0],
            ..Default::default()
        };
        let mut s = Sensors::new(&set, 0.01, 9).unwrap();
        let x = state(0.0);
        let n = 40_000;
        let (mut mean, mut sq) = (Measurement::zeros(), Measurement::zeros());
        for _ in 0..n {
            let e = s.sample(&x).measurement - measure_exact(&x);
            mean += e;
            sq += e.component_mul(&e);
        }
        mean /= n as f64;
        sq /= n as f64;
        let (std, bias) = (set.noise_std(), set.bias());
        for i in 0..MEASUREMENT_DIM {
            let var = sq[i] - mean[i] * mean[i];
            // Mean within 5 standard errors; variance within 5 % (its
            // standard error is √(2/n) ≈ 0.7 %).
            assert!(
                (mean[i] - bias[i]).abs() <= 5.0 * std[i] / (n as f64).sqrt() + 1e-12,
                "channel {i}: mean {} vs bias {}",
                mean[i],
                bias[i]
            );
            if std[i] == 0.0 {
                assert!(var.abs() < 1e-20);
            } else {
                assert!((var / (std[i] * std[i]) - 1.0).abs() < 0.05, "channel {i}");
            }
        }
    }

    #[test]
    fn sample_and_hold_at_the_measurement_rate() {
        let set = SensorSettings {
            position_noise: [0.1; 3],
            rate_hz: Some(100.0),
            ..Default::default()
        };
        let mut s = Sensors::new(&set, 0.001, 2).unwrap();
        assert_eq!(s.period(), 10);
        let mut last = Measurement::zeros();
        for k in 0..50 {
            let y = s.sample(&state(k as f64));
            assert_eq!(y.fresh, k % 10 == 0, "step {k}");
            if y.fresh {
                // A new sample of the state at this step.
                assert!((y.measurement[3] - state(k as f64)[3]).abs() < 1e-12);
                assert_ne!(y.measurement, last);
            } else {
                assert_eq!(y.measurement, last);
            }
            last = y.measurement;
        }
        let bad = SensorSettings {
            rate_hz: Some(300.0),
            ..Default::default()
        };
        assert_eq!(bad.period_steps(0.001).unwrap_err().field, "rate_hz");
        let too_fast = SensorSettings {
            rate_hz: Some(2000.0),
            ..Default::default()
        };
        assert!(too_fast.period_steps(0.001).is_err());
    }

    #[test]
    fn sensors_are_seeded() {
        let set = SensorSettings {
            attitude_noise: [0.01; 3],
            ..Default::default()
        };
        let x = state(0.0);
        let mut a = Sensors::new(&set, 0.001, 5).unwrap();
        let mut b = Sensors::new(&set, 0.001, 5).unwrap();
        let mut c = Sensors::new(&set, 0.001, 6).unwrap();
        let ya = a.sample(&x).measurement;
        assert_eq!(ya, b.sample(&x).measurement);
        assert_ne!(ya, c.sample(&x).measurement);
    }

    #[test]
    fn delay_line_delays_by_n_steps() {
        let mut d = DelayLine::new(3, -1i64);
        let out: Vec<i64> = (0..8).map(|k| d.push(k)).collect();
        assert_eq!(out, [-1, -1, -1, 0, 1, 2, 3, 4]);
        let mut z = DelayLine::new(0, 0i64);
        assert_eq!(z.push(7), 7);
        assert_eq!(z.steps(), 0);
    }

    #[test]
    fn bad_settings_name_the_field() {
        let s = SensorSettings {
            rate_noise: [0.0, -0.1, 0.0],
            ..Default::default()
        };
        let e = s.validate().unwrap_err();
        assert_eq!(e.field, "rate_noise[1]");
        assert!(e.to_string().contains("-0.1"));
        let t: Result<SensorSettings, _> = toml::from_str("gps_noise = 1.0\n");
        assert!(t.is_err());
        let t: SensorSettings = toml::from_str(
            "position_noise = [0.02, 0.02, 0.05]\nrate_hz = 100.0\ndelay_steps = 5\n",
        )
        .unwrap();
        assert_eq!(t.delay_steps, 5);
        assert!(t.validate().is_ok());
    }
}
