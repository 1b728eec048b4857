//! The sensors a vehicle carries: a gyro, an accelerometer, a position
//! source (motion capture or GNSS) and optionally a yaw source, each at its
//! own rate, delivered in the order they were taken.
//!
//! # Measurement models (truth side)
//!
//! ```text
//! gyro:           y_g = ω + b + v_g,      b_{j+1} = b_j + σ_b √Δt_g n_j,  b₀ ~ N(0, σ_b0²)
//! accelerometer:  y_a = Rᵀ(q_k) ((ξ̇_k − ξ̇_{k−p})/(p dt) + g e₃) + v_a
//! position:       y_p = ξ(t − L_p) + v_p,  delivered L_p after it was taken
//! yaw:            y_ψ = ψ(t − L_ψ) + v_ψ
//! ```
//!
//! `ω` is the body rate, `q` the attitude, `v` white noise. A sensor given
//! by its noise density `N` (per √Hz) sampled at `f` has the per-sample
//! standard deviation `σ = N √f`. The accelerometer outputs the mean
//! specific force over its sample period (the delta-velocity output of an
//! IMU), in the body frame at the sample instant. The gyro bias starts at a
//! draw from `N(0, σ_b0²)` per axis and walks at each gyro sample.
//!
//! # Timing and order
//!
//! [`SuiteSensors::sample`] is called once per control step; each sensor
//! takes a sample when the step count is a multiple of its period
//! (`1/(rate·dt)` steps, a whole number), the position and yaw sources
//! deliver theirs `latency/dt` steps later (a whole number). The step's
//! [`Readings`] are in the order the samples were taken: the delayed
//! position and yaw first, then the accelerometer (mean over the period
//! just ended), then the gyro; ties keep that order.
//!
//! # Presets and where the numbers come from
//!
//! | sensor | `crazyflie` | `paper` (40 kg vehicle) |
//! |---|---|---|
//! | gyro noise density | 2.44e-4 rad/s/√Hz (0.014 °/s/√Hz, Bosch BMI088 data sheet BST-BMI088-DS001, the Crazyflie 2.1's IMU) | same |
//! | gyro turn-on bias σ | 0.0175 rad/s (the data sheet's ±1 °/s zero-rate offset, taken as 1σ) | same |
//! | gyro bias random walk | 1e-3 rad/s/√s (the PX4 EKF2 default process noise of the gyro bias, `EKF2_GYR_B_NOISE`) | same |
//! | accelerometer noise density | 1.72e-3 m/s²/√Hz (175 µg/√Hz, BMI088 data sheet) | same |
//! | IMU rate | 1 kHz (the Crazyflie firmware's stabilizer loop) | 1 kHz |
//! | position | motion capture: 100 Hz, σ = 1 mm per axis, 10 ms latency (the Crazyswarm setup, Preiss et al., ICRA 2017, streams motion capture at 100 Hz; σ and latency are typical of such systems, assumed) | RTK GNSS: 10 Hz, σ = 1 cm horizontal, 2 cm vertical, 20 ms latency (u-blox ZED-F9P class receiver: 1 cm + 1 ppm CEP horizontal in RTK, taken as σ, vertical twice it; the rate within the receiver's RTK range; the latency assumed) |
//! | yaw | motion capture: 100 Hz, σ = 0.005 rad, 10 ms | dual-antenna GNSS heading: 10 Hz, σ = 0.01 rad, 20 ms (assumed) |
//!
//! ```
//! use flatloops_sim::sensors::suite::{Reading, SensorSuite, SuitePreset, SuiteSensors};
//! use flatloops::control::RigidState;
//! use nalgebra::{UnitQuaternion, Vector3};
//!
//! let suite = SensorSuite { preset: SuitePreset::Crazyflie, ..Default::default() };
//! let mut s = SuiteSensors::new(&suite, 0.001, 9.81, 1).unwrap();
//! let at_rest = RigidState { position: Vector3::zeros(), velocity: Vector3::zeros(),
//!                            attitude: UnitQuaternion::identity(), omega: Vector3::zeros() };
//! let first = s.sample(&at_rest);
//! // The gyro at every step; the accelerometer from the first period on.
//! assert!(matches!(first.iter().last(), Some(Reading::Gyro(_))));
//! let second = s.sample(&at_rest);
//! assert!(second.iter().any(|r| matches!(r, Reading::Accelerometer(_))));
//! ```

use super::{bad, DelayLine, SensorError};
use crate::rng::{stream_rng, Rng, Stream};
use flatloops::control::flatness::euler_zyx;
use flatloops::control::RigidState;
use nalgebra::Vector3;
use rand::Rng as _;
use rand_distr::StandardNormal;
use serde::{Deserialize, Serialize};

/// Which vehicle's sensors the defaults are.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum SuitePreset {
    /// The paper's 40 kg vehicle: MEMS IMU, RTK GNSS, GNSS heading.
    #[default]
    Paper,
    /// A Crazyflie 2.1: BMI088 IMU, motion capture.
    Crazyflie,
}

/// A rate gyro.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Gyro {
    /// White-noise density \[rad/s/√Hz\].
    pub noise_density: f64,
    /// Standard deviation of the turn-on bias, per axis \[rad/s\].
    pub bias_std: f64,
    /// Bias random-walk density \[rad/s/√s\].
    pub bias_walk: f64,
    /// Sample rate \[Hz\].
    pub rate_hz: f64,
}

/// An accelerometer (specific force, body frame).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Accelerometer {
    /// White-noise density \[m/s²/√Hz\].
    pub noise_density: f64,
    /// Sample rate \[Hz\].
    pub rate_hz: f64,
}

/// A position source (motion capture, GNSS).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PositionSource {
    /// Standard deviation per axis \[m\].
    pub noise: [f64; 3],
    /// Sample rate \[Hz\].
    pub rate_hz: f64,
    /// Time from sample to delivery \[s\].
    pub latency: f64,
}

/// A yaw source (motion capture, magnetometer, GNSS heading).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct YawSource {
    /// Standard deviation \[rad\].
    pub noise: f64,
    /// Sample rate \[Hz\].
    pub rate_hz: f64,
    /// Time from sample to delivery \[s\].
    pub latency: f64,
}

/// The sensor suite of a settings file (`[sensors.suite]`): a preset, and
/// any sensor given replacing the preset's whole.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SensorSuite {
    /// The defaults.
    pub preset: SuitePreset,
    /// The gyro (default: the preset's).
    pub gyro: Option<Gyro>,
    /// The accelerometer (default: the preset's).
    pub accelerometer: Option<Accelerometer>,
    /// The position source (default: the preset's).
    pub position: Option<PositionSource>,
    /// The yaw source (default: the preset's).
    pub yaw: Option<YawSource>,
    /// Fly without a yaw source.
    pub no_yaw: bool,
}

/// Every sensor of a suite, presets applied.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Resolved {
    /// The gyro.
    pub gyro: Gyro,
    /// The accelerometer.
    pub accelerometer: Accelerometer,
    /// The position source.
    pub position: PositionSource,
    /// The yaw source, if any.
    pub yaw: Option<YawSource>,
}

const BMI088_GYRO: Gyro = Gyro {
    noise_density: 2.44e-4,
    bias_std: 0.0175,
    bias_walk: 1e-3,
    rate_hz: 1000.0,
};
const BMI088_ACCEL: Accelerometer = Accelerometer {
    noise_density: 1.72e-3,
    rate_hz: 1000.0,
};

impl SuitePreset {
    /// The preset's sensors (module documentation).
    pub const fn sensors(self) -> Resolved {
        match self {
            Self::Crazyflie => Resolved {
                gyro: BMI088_GYRO,
                accelerometer: BMI088_ACCEL,
                position: PositionSource {
                    noise: [1e-3; 3],
                    rate_hz: 100.0,
                    latency: 0.01,
                },
                yaw: Some(YawSource {
                    noise: 0.005,
                    rate_hz: 100.0,
                    latency: 0.01,
                }),
            },
            Self::Paper => Resolved {
                gyro: BMI088_GYRO,
                accelerometer: BMI088_ACCEL,
                position: PositionSource {
                    noise: [0.01, 0.01, 0.02],
                    rate_hz: 10.0,
                    latency: 0.02,
                },
                yaw: Some(YawSource {
                    noise: 0.01,
                    rate_hz: 10.0,
                    latency: 0.02,
                }),
            },
        }
    }
}

/// A whole number of control steps `dt` in `seconds`, or `None`.
fn whole_steps(seconds: f64, dt: f64) -> Option<u64> {
    let p = seconds / dt;
    let n = p.round();
    (n >= 0.0 && (p - n).abs() <= 1e-6 * n.max(1.0)).then_some(n as u64)
}

impl SensorSuite {
    /// The sensors with the preset filled in.
    pub fn resolve(&self) -> Resolved {
        let p = self.preset.sensors();
        Resolved {
            gyro: self.gyro.unwrap_or(p.gyro),
            accelerometer: self.accelerometer.unwrap_or(p.accelerometer),
            position: self.position.unwrap_or(p.position),
            yaw: if self.no_yaw {
                None
            } else {
                self.yaw.or(p.yaw)
            },
        }
    }

    /// Checks every field; errors name it (`suite.gyro.rate_hz`, …). Rates
    /// and latencies are checked against the step in [`Resolved::timing`].
    pub fn validate(&self) -> Result<(), SensorError> {
        let r = self.resolve();
        let density = "a noise density in [0, 1e3] (per square root of a hertz)";
        let std = "a standard deviation in [0, 1e3] (m or rad)";
        let g = &r.gyro;
        let a = &r.accelerometer;
        let p = &r.position;
        let mut checks: Vec<(String, f64, &'static str)> = vec![
            ("gyro.noise_density".into(), g.noise_density, density),
            ("gyro.bias_std".into(), g.bias_std, std),
            ("gyro.bias_walk".into(), g.bias_walk, density),
            (
                "accelerometer.noise_density".into(),
                a.noise_density,
                density,
            ),
        ];
        for (i, s) in p.noise.iter().enumerate() {
            checks.push((format!("position.noise[{i}]"), *s, std));
        }
        if let Some(y) = &r.yaw {
            checks.push(("yaw.noise".into(), y.noise, std));
        }
        for (field, v, allowed) in checks {
            if !(v.is_finite() && (0.0..=1e3).contains(&v)) {
                return Err(bad(format!("suite.{field}"), v, allowed));
            }
        }
        let mut rates = vec![
            ("gyro", g.rate_hz),
            ("accelerometer", a.rate_hz),
            ("position", p.rate_hz),
        ];
        let mut latencies = vec![("position", p.latency)];
        if let Some(y) = &r.yaw {
            rates.push(("yaw", y.rate_hz));
            latencies.push(("yaw", y.latency));
        }
        for (name, v) in rates {
            if !(v.is_finite() && v > 0.0 && v <= 1e6) {
                return Err(bad(
                    format!("suite.{name}.rate_hz"),
                    v,
                    "a rate in (0, 1e6] Hz",
                ));
            }
        }
        for (name, v) in latencies {
            if !(v.is_finite() && (0.0..=1.0).contains(&v)) {
                return Err(bad(
                    format!("suite.{name}.latency"),
                    v,
                    "a latency in [0, 1] s",
                ));
            }
        }
        Ok(())
    }
}

/// Sample periods and latencies in control steps.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Timing {
    /// Gyro period.
    pub gyro: u64,
    /// Accelerometer period.
    pub accelerometer: u64,
    /// Position period and latency.
    pub position: (u64, u64),
    /// Yaw period and latency.
    pub yaw: Option<(u64, u64)>,
}

impl Resolved {
    /// The periods and latencies in steps of `dt`; each must be a whole
    /// number of steps, and each period at least one.
    pub fn timing(&self, dt: f64) -> Result<Timing, SensorError> {
        let period = |name: &str, rate: f64| {
            whole_steps(1.0 / rate, dt).filter(|n| *n >= 1).ok_or_else(|| {
                bad(
                    format!("suite.{name}.rate_hz"),
                    rate,
                    "a rate at most the control rate whose period is a whole number of control steps",
                )
            })
        };
        let latency = |name: &str, l: f64| {
            whole_steps(l, dt).ok_or_else(|| {
                bad(
                    format!("suite.{name}.latency"),
                    l,
                    "a whole number of control steps",
                )
            })
        };
        Ok(Timing {
            gyro: period("gyro", self.gyro.rate_hz)?,
            accelerometer: period("accelerometer", self.accelerometer.rate_hz)?,
            position: (
                period("position", self.position.rate_hz)?,
                latency("position", self.position.latency)?,
            ),
            yaw: match &self.yaw {
                None => None,
                Some(y) => Some((period("yaw", y.rate_hz)?, latency("yaw", y.latency)?)),
            },
        })
    }

    /// Per-sample standard deviations of the gyro and the accelerometer,
    /// `σ = N √f`.
    pub fn imu_std(&self) -> (f64, f64) {
        (
            self.gyro.noise_density * self.gyro.rate_hz.sqrt(),
            self.accelerometer.noise_density * self.accelerometer.rate_hz.sqrt(),
        )
    }
}

/// One sample as the estimator receives it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Reading {
    /// Body rates plus bias \[rad/s\].
    Gyro(Vector3<f64>),
    /// Mean specific force over the accelerometer's period, body frame \[m/s²\].
    Accelerometer(Vector3<f64>),
    /// Position taken `latency` seconds before delivery \[m\].
    Position {
        /// The position.
        value: Vector3<f64>,
        /// Its age at delivery \[s\].
        latency: f64,
    },
    /// Yaw ψ taken `latency` seconds before delivery \[rad\].
    Yaw {
        /// The angle.
        value: f64,
        /// Its age at delivery \[s\].
        latency: f64,
    },
}

/// The readings of one control step, in the order they were taken (at most
/// one of each sensor). Fixed size, no allocation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Readings {
    items: [Reading; 4],
    len: usize,
}

impl Default for Readings {
    fn default() -> Self {
        Self::EMPTY
    }
}

impl Readings {
    const EMPTY: Self = Self {
        items: [Reading::Yaw {
            value: 0.0,
            latency: 0.0,
        }; 4],
        len: 0,
    };

    /// Appends a reading taken after the ones already there. Panics beyond
    /// four.
    pub fn push(&mut self, r: Reading) {
        self.items[self.len] = r;
        self.len += 1;
    }

    /// The readings in time order.
    pub fn iter(&self) -> impl Iterator<Item = &Reading> {
        self.items[..self.len].iter()
    }

    /// Whether there is none.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }
}

/// The truth side of a suite: noise, bias, rates and latencies.
#[derive(Debug, Clone)]
pub struct SuiteSensors {
    timing: Timing,
    dt: f64,
    gravity: f64,
    gyro_std: f64,
    accel_std: f64,
    bias_step: f64,
    bias: Vector3<f64>,
    position_std: [f64; 3],
    yaw_std: f64,
    last_velocity: Vector3<f64>,
    position: DelayLine<Option<Vector3<f64>>>,
    yaw: DelayLine<Option<f64>>,
    step: u64,
    rng: Rng,
}

impl SuiteSensors {
    /// The suite for control step `dt` \[s\] and gravity `gravity`
    /// \[m/s²\]; noise and the turn-on bias from the run's `seed`
    /// ([`Stream::Sensors`]).
    pub fn new(suite: &SensorSuite, dt: f64, gravity: f64, seed: u64) -> Result<Self, SensorError> {
        suite.validate()?;
        if !(dt.is_finite() && dt > 0.0) {
            return Err(bad("dt", dt, "a finite step > 0 s"));
        }
        let r = suite.resolve();
        let timing = r.timing(dt)?;
        let (gyro_std, accel_std) = r.imu_std();
        let mut rng = stream_rng(seed, Stream::Sensors);
        let bias = Vector3::from_fn(|_, _| r.gyro.bias_std * rng.sample::<f64, _>(StandardNormal));
        let (lp, ly) = (timing.position.1, timing.yaw.map_or(0, |y| y.1));
        Ok(Self {
            timing,
            dt,
            gravity,
            gyro_std,
            accel_std,
            bias_step: r.gyro.bias_walk * (timing.gyro as f64 * dt).sqrt(),
            bias,
            position_std: r.position.noise,
            yaw_std: r.yaw.map_or(0.0, |y| y.noise),
            last_velocity: Vector3::zeros(),
            position: DelayLine::new(lp as usize, None),
            yaw: DelayLine::new(ly as usize, None),
            step: 0,
            rng,
        })
    }

    /// The periods and latencies in control steps.
    pub fn timing(&self) -> Timing {
        self.timing
    }

    /// The gyro's true bias now \[rad/s\].
    pub fn gyro_bias(&self) -> Vector3<f64> {
        self.bias
    }

    #[inline]
    fn noise(&mut self, std: f64) -> f64 {
        if std > 0.0 {
            std * self.rng.sample::<f64, _>(StandardNormal)
        } else {
            0.0
        }
    }

    #[inline]
    fn noise3(&mut self, std: [f64; 3]) -> Vector3<f64> {
        Vector3::new(self.noise(std[0]), self.noise(std[1]), self.noise(std[2]))
    }

    /// This control step's readings of the true state `truth`.
    pub fn sample(&mut self, truth: &RigidState) -> Readings {
        let k = self.step;
        self.step += 1;
        let t = self.timing;
        let (gyro_due, accel_due) = (k % t.gyro == 0, k % t.accelerometer == 0);
        let position_due = k % t.position.0 == 0;
        let yaw_due = t.yaw.map(|y| k % y.0 == 0);
        let (lp, ly) = (
            t.position.1 as f64 * self.dt,
            t.yaw.map_or(0.0, |y| y.1 as f64 * self.dt),
        );
        let mut out = Readings::EMPTY;

        let p = if position_due {
            let n = self.noise3(self.position_std);
            Some(truth.position + n)
        } else {
            None
        };
        if let Some(value) = self.position.push(p) {
            out.push(Reading::Position { value, latency: lp });
        }
        if let Some(due) = yaw_due {
            let y = if due {
                let n = self.noise(self.yaw_std);
                Some(euler_zyx(&truth.attitude)[2] + n)
            } else {
                None
            };
            if let Some(value) = self.yaw.push(y) {
                out.push(Reading::Yaw { value, latency: ly });
            }
        }
        if accel_due {
            if k > 0 {
                let span = t.accelerometer as f64 * self.dt;
                let a = (truth.velocity - self.last_velocity) / span
                    + Vector3::new(0.0, 0.0, self.gravity);
                let n = self.noise3([self.accel_std; 3]);
                out.push(Reading::Accelerometer(
                    truth.attitude.inverse_transform_vector(&a) + n,
                ));
            }
            self.last_velocity = truth.velocity;
        }
        if gyro_due {
            let n = self.noise3([self.gyro_std; 3]);
            out.push(Reading::Gyro(truth.omega + self.bias + n));
            let w = self.noise3([self.bias_step; 3]);
            self.bias += w;
        }
        // Time order: taken at t − L_p, t − L_ψ, t − p dt/2, t.
        if let (Some(Reading::Position { latency: a, .. }), Some(Reading::Yaw { latency: b, .. })) =
            (out.items.first().copied(), out.items.get(1).copied())
        {
            if out.len >= 2 && b > a {
                out.items.swap(0, 1);
            }
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::UnitQuaternion;

    fn rest() -> RigidState {
        RigidState {
            position: Vector3::zeros(),
            velocity: Vector3::zeros(),
            attitude: UnitQuaternion::identity(),
            omega: Vector3::zeros(),
        }
    }

    #[test]
    fn rates_latencies_and_time_order() {
        let suite = SensorSuite {
            preset: SuitePreset::Paper,
            yaw: Some(YawSource {
                noise: 0.01,
                rate_hz: 20.0,
                latency: 0.03,
            }),
            ..Default::default()
        };
        let mut s = SuiteSensors::new(&suite, 0.001, 10.0, 3).unwrap();
        let t = s.timing();
        assert_eq!(t.gyro, 1);
        assert_eq!(t.position, (100, 20));
        assert_eq!(t.yaw, Some((50, 30)));
        let (mut positions, mut yaws) = (vec![], vec![]);
        for k in 0..400u64 {
            let r = s.sample(&rest());
            let kinds: Vec<u8> = r
                .iter()
                .map(|r| match r {
                    Reading::Position { .. } => 0,
                    Reading::Yaw { .. } => 1,
                    Reading::Accelerometer(_) => 2,
                    Reading::Gyro(_) => 3,
                })
                .collect();
            // The gyro every step, the accelerometer from step 1 on, and
            // the order of sampling times.
            assert_eq!(*kinds.last().unwrap(), 3);
            assert_eq!(kinds.contains(&2), k > 0, "step {k}");
            let mut times: Vec<f64> = r
                .iter()
                .map(|r| match r {
                    Reading::Position { latency, .. } | Reading::Yaw { latency, .. } => -latency,
                    Reading::Accelerometer(_) => -0.0005,
                    Reading::Gyro(_) => 0.0,
                })
                .collect();
            let sorted = {
                let mut c = times.clone();
                c.sort_by(f64::total_cmp);
                c
            };
            assert_eq!(times, sorted, "step {k}");
            times.clear();
            if kinds.contains(&0) {
                positions.push(k);
            }
            if kinds.contains(&1) {
                yaws.push(k);
            }
        }
        assert_eq!(positions, [20, 120, 220, 320]);
        assert_eq!(yaws, [30, 80, 130, 180, 230, 280, 330, 380]);
    }

    #[test]
    fn accelerometer_reads_the_mean_specific_force_in_the_body_frame() {
        let suite = SensorSuite {
            accelerometer: Some(Accelerometer {
                noise_density: 0.0,
                rate_hz: 500.0,
            }),
            ..Default::default()
        };
        let mut s = SuiteSensors::new(&suite, 0.001, 9.81, 1).unwrap();
        let q = UnitQuaternion::from_euler_angles(0.2, -0.1, 0.7);
        let mut x = RigidState {
            attitude: q,
            ..rest()
        };
        s.sample(&x);
        x.velocity = Vector3::new(0.002, -0.004, 0.001);
        s.sample(&x);
        let r = s.sample(&x);
        let a = r
            .iter()
            .find_map(|r| match r {
                Reading::Accelerometer(a) => Some(*a),
                _ => None,
            })
            .unwrap();
        // Mean acceleration over 2 ms: (1, −2, 0.5) m/s², plus g.
        let expected = q.inverse() * Vector3::new(1.0, -2.0, 0.5 + 9.81);
        assert!((a - expected).amax() < 1e-12, "{a} vs {expected}");
    }

    #[test]
    fn gyro_noise_and_bias_walk_have_the_set_statistics() {
        let gyro = Gyro {
            noise_density: 0.01,
            bias_std: 0.0,
            bias_walk: 0.02,
            rate_hz: 1000.0,
        };
        let suite = SensorSuite {
            gyro: Some(gyro),
            ..Default::default()
        };
        // Across seeds: the bias after 1 s has variance σ_b² · 1 s; the
        // reading minus the bias has variance N² f.
        let (runs, steps) = (400, 1000);
        let (mut walk_sq, mut noise_sq, mut n) = (0.0, 0.0, 0.0);
        for seed in 0..runs {
            let mut s = SuiteSensors::new(&suite, 0.001, 9.81, seed).unwrap();
            for _ in 0..steps {
                let b = s.gyro_bias();
                let g = s
                    .sample(&rest())
                    .iter()
                    .find_map(|r| match r {
                        Reading::Gyro(g) => Some(*g),
                        _ => None,
                    })
                    .unwrap();
                noise_sq += (g - b).norm_squared();
                n += 3.0;
            }
            walk_sq += s.gyro_bias().norm_squared();
        }
        let walk_var = walk_sq / (3.0 * runs as f64);
        let noise_var = noise_sq / n;
        // Standard errors: √(2/1200) ≈ 4 % for the walk, far less for the noise.
        assert!(
            (walk_var / 0.02f64.powi(2) - 1.0).abs() < 0.15,
            "{walk_var}"
        );
        assert!((noise_var / (0.01f64.powi(2) * 1000.0) - 1.0).abs() < 0.02);
    }

    #[test]
    fn bad_suites_name_the_field() {
        let s = SensorSuite {
            gyro: Some(Gyro {
                rate_hz: -5.0,
                ..BMI088_GYRO
            }),
            ..Default::default()
        };
        let e = s.validate().unwrap_err();
        assert_eq!(e.field, "suite.gyro.rate_hz");
        assert!(e.to_string().contains("-5"));
        let s = SensorSuite {
            position: Some(PositionSource {
                noise: [0.1, f64::NAN, 0.1],
                rate_hz: 10.0,
                latency: 0.0,
            }),
            ..Default::default()
        };
        assert_eq!(s.validate().unwrap_err().field, "suite.position.noise[1]");
        let s = SensorSuite {
            yaw: Some(YawSource {
                noise: 0.01,
                rate_hz: 10.0,
                latency: 0.0105,
            }),
            ..Default::default()
        };
        let e = SuiteSensors::new(&s, 0.001, 9.81, 0).unwrap_err();
        assert_eq!(e.field, "suite.yaw.latency");
        let t: Result<SensorSuite, _> = toml::from_str("preset = \"paper\"\nlidar = 1\n");
        assert!(t.is_err());
        let t: SensorSuite = toml::from_str(
            "preset = \"crazyflie\"\nno_yaw = true\nposition = { noise = [0.001, 0.001, 0.002], rate_hz = 200.0, latency = 0.005 }\n",
        )
        .unwrap();
        assert!(t.resolve().yaw.is_none());
        assert_eq!(t.resolve().position.rate_hz, 200.0);
        assert_eq!(t.resolve().gyro, BMI088_GYRO);
    }
}
