//! Filter tests on a small vehicle with unequal inertias and velocity drag.
//!
//! Consistency (NEES): when the truth follows exactly the filter's model,
//! `x_{k+1} = f_d(x_k, u_k) + w_k`, `y_k = Hx_k + v_k`, with the filter's Q
//! and R, the EKF's error `e_k` is close to `N(0, P_k)`, so over `N`
//! independent runs `Σ_runs e_kᵀP_k⁻¹e_k ~ χ²(12N)` at each step k
//! (Bar-Shalom, Li & Kirubarajan, *Estimation with Applications to Tracking
//! and Navigation*, §5.4). The two-sided 95 % interval of the average NEES
//! must then hold at about 95 % of the steps.

use super::*;
use crate::rng::{stream_rng, Stream};
use crate::sensors::{measure_exact, Sensors};
use flatloops::{DragModel, Vehicle};
use nalgebra::Vector3;
use rand::Rng as _;
use rand_distr::StandardNormal;
use std::f64::consts::PI;

pub(crate) const DT: f64 = 0.01;

pub(crate) fn model() -> PaperModel {
    PaperModel::new(
        Vehicle {
            mass: 1.5,
            gravity: 9.81,
            kx: 0.3,
            ky: 0.4,
            kz: 0.5,
            ixx: 0.03,
            iyy: 0.035,
            izz: 0.05,
        },
        DragModel::Velocity,
    )
}

/// A smooth, bounded excitation: accelerations and zero-mean torques.
pub(super) fn input(k: usize) -> Input {
    let t = k as f64 * DT;
    Input::new(
        0.5 * (0.7 * t).sin(),
        0.4 * (0.5 * t).cos(),
        0.3 * t.sin(),
        0.003 * (1.3 * t).cos(),
        0.003 * (1.1 * t).cos(),
        0.004 * (0.9 * t).cos(),
    )
}

pub(super) fn sensor_settings() -> SensorSettings {
    SensorSettings::noisy(0.05, 0.01, 0.02)
}

/// The default settings of filter `kind` with the default disturbance
/// states.
pub(super) fn with_disturbance(kind: EstimatorKind) -> EstimatorSettings {
    EstimatorSettings {
        kind,
        disturbance: Some(DisturbanceStates::default()),
        ..EstimatorSettings::default()
    }
}

pub(super) fn estimator(kind: EstimatorKind, theta: f64) -> EstimatorSettings {
    EstimatorSettings {
        kind,
        theta,
        process_noise: StateGroups {
            position: 0.01,
            attitude: 0.01,
            velocity: 0.2,
            rates: 0.05,
        },
        // The default initial σ, no disturbance states.
        ..EstimatorSettings::default()
    }
}

fn step_truth(x: &State, u: &Input) -> State {
    let m = model();
    rk4_step(&mut |_, x: &State| m.derivative(x, u), 0.0, x, DT).unwrap()
}

pub(super) fn start_state() -> State {
    let mut x = State::zeros();
    x[2] = 1.0;
    x[6] = 0.3;
    x[10] = 0.05;
    x
}

/// χ²(k) quantile at standard-normal quantile z (Wilson–Hilferty; accurate
/// to well under 1 % for k ≥ 100).
pub(crate) fn chi2_quantile(k: f64, z: f64) -> f64 {
    let a = 2.0 / (9.0 * k);
    k * (1.0 - a + z * a.sqrt()).powi(3)
}

/// Runs the truth without noise and a filter from a wrong initial estimate
/// on exact measurements; returns the final error's max norm.
pub(super) fn track_noise_free(settings: &EstimatorSettings, steps: usize) -> f64 {
    let mut truth = start_state();
    let mut x0 = truth;
    for (i, e) in [
        0.2, -0.1, 0.15, 0.05, -0.04, 0.03, 0.3, -0.2, 0.1, 0.1, -0.05, 0.08,
    ]
    .into_iter()
    .enumerate()
    {
        x0[i] += e;
    }
    let mut f = Filter::with_sensors(model(), settings, &sensor_settings(), DT, x0).unwrap();
    for k in 0..steps {
        f.correct(&measure_exact(&truth)).unwrap();
        let u = input(k);
        f.predict(&u).unwrap();
        truth = step_truth(&truth, &u);
    }
    (f.state() - truth).amax()
}

/// The run-averaged NEES of `dim` states over `steps` steps against the
/// two-sided 95 % χ² band of the average of `runs.len()` runs: the band
/// (lo, hi), the fraction of steps inside it and the time-averaged NEES.
pub(super) fn nees_band<R: AsRef<[f64]>>(
    runs: &[R],
    dim: f64,
    steps: usize,
) -> (f64, f64, f64, f64) {
    let n = runs.len() as f64;
    let k = dim * n;
    let (lo, hi) = (chi2_quantile(k, -1.96) / n, chi2_quantile(k, 1.96) / n);
    let (mut inside, mut total) = (0, 0.0);
    for step in 0..steps {
        let avg = runs.iter().map(|r| r.as_ref()[step]).sum::<f64>() / n;
        total += avg;
        if (lo..=hi).contains(&avg) {
            inside += 1;
        }
    }
    (lo, hi, inside as f64 / steps as f64, total / steps as f64)
}

/// Asserts that the run-averaged series of `dim` degrees of freedom
/// ([`nees_band`]) lies in its band at a fraction `inside` of the steps at
/// least, and that its time average is within `mean_tol` of `dim`; prints
/// what it found under `name`.
pub(super) fn assert_in_band<R: AsRef<[f64]>>(
    name: &str,
    runs: &[R],
    dim: f64,
    inside: f64,
    mean_tol: f64,
) {
    let steps = runs[0].as_ref().len();
    let (lo, hi, frac, mean) = nees_band(runs, dim, steps);
    eprintln!("{name}: mean {mean:.3} ({dim} expected), inside [{lo:.2}, {hi:.2}] at {frac:.3}");
    assert!(
        frac >= inside,
        "{name}: inside [{lo:.2}, {hi:.2}] at {frac:.3} of steps (mean {mean:.2})"
    );
    assert!(
        (mean - dim).abs() < mean_tol,
        "{name}: time average {mean:.3}"
    );
}

#[test]
fn filters_track_the_true_state_without_noise() {
    // 10 s at 100 Hz from errors of up to 0.3 (m, rad, m/s, rad/s).
    let ekf = track_noise_free(&estimator(EstimatorKind::Ekf, 0.0), 1000);
    let hinf = track_noise_free(&estimator(EstimatorKind::Hinf, 0.5), 1000);
    eprintln!("noise-free final error: EKF {ekf:e}, H∞ KF {hinf:e}");
    assert!(ekf < 1e-6, "EKF final error {ekf:e}");
    assert!(hinf < 1e-6, "H∞ KF final error {hinf:e}");
}

#[test]
fn filters_stay_exact_from_the_exact_state() {
    let mut truth = start_state();
    let mut f = Filter::with_sensors(
        model(),
        &estimator(EstimatorKind::Ekf, 0.0),
        &sensor_settings(),
        DT,
        truth,
    )
    .unwrap();
    for k in 0..300 {
        f.correct(&measure_exact(&truth)).unwrap();
        f.predict(&input(k)).unwrap();
        truth = step_truth(&truth, &input(k));
        assert!((f.state() - truth).amax() < 1e-12, "step {k}");
    }
}

/// One seeded Monte Carlo run; returns the NEES after each correction.
fn nees_run(settings: &EstimatorSettings, seed: u64, steps: usize) -> Vec<f64> {
    let mut rng = stream_rng(seed, Stream::Process);
    let mut normal = move || -> f64 { rng.sample(StandardNormal) };
    let x_hat = start_state();
    let p0 = settings.initial_std.diagonal();
    let mut truth = x_hat + State::from_fn(|i, _| p0[i] * normal());
    let q_std = settings.process_noise.diagonal() * DT.sqrt();
    let mut sensors = Sensors::new(&sensor_settings(), DT, seed).unwrap();
    let mut f = Filter::with_sensors(model(), settings, &sensor_settings(), DT, x_hat).unwrap();
    let mut out = Vec::with_capacity(steps);
    for k in 0..steps {
        f.correct(&sensors.sample(&truth).measurement).unwrap();
        out.push(f.nees(&truth).unwrap());
        let u = input(k);
        f.predict(&u).unwrap();
        truth = step_truth(&truth, &u) + State::from_fn(|i, _| q_std[i] * normal());
    }
    out
}

#[test]
fn ekf_nees_is_within_chi_square_bounds() {
    let (runs, steps) = (50, 300);
    let settings = estimator(EstimatorKind::Ekf, 0.0);
    let all: Vec<Vec<f64>> = (0..runs).map(|s| nees_run(&settings, s, steps)).collect();
    assert_in_band("NEES", &all, 12.0, 0.85, 1.0);
}

#[test]
fn hinf_is_conservative_and_approaches_the_ekf_as_theta_goes_to_zero() {
    hinf_against_ekf(None);
}

/// The same with the force and torque disturbance states (18 states).
#[test]
fn hinf_with_disturbance_states_approaches_the_ekf_as_theta_goes_to_zero() {
    hinf_against_ekf(Some(DisturbanceStates {
        force_noise: 0.1,
        torque_noise: 0.005,
        force_initial_std: 0.5,
        torque_initial_std: 0.01,
        correlation_time: None,
    }));
}

fn hinf_against_ekf(disturbance: Option<DisturbanceStates>) {
    let steps = 300;
    let run = |kind, theta| {
        let mut rng = stream_rng(3, Stream::Process);
        let mut truth = start_state();
        let mut sensors = Sensors::new(&sensor_settings(), DT, 3).unwrap();
        let mut f = Filter::with_sensors(
            model(),
            &EstimatorSettings {
                disturbance,
                ..estimator(kind, theta)
            },
            &sensor_settings(),
            DT,
            start_state(),
        )
        .unwrap();
        let mut xs = Vec::with_capacity(steps);
        for k in 0..steps {
            f.correct(&sensors.sample(&truth).measurement).unwrap();
            xs.push((*f.state(), f.covariance().trace()));
            f.predict(&input(k)).unwrap();
            truth = step_truth(&truth, &input(k))
                + State::from_fn(|_, _| 0.002 * rng.sample::<f64, _>(StandardNormal));
        }
        xs
    };
    let ekf = run(EstimatorKind::Ekf, 0.0);
    let dist = |theta: f64| {
        let h = run(EstimatorKind::Hinf, theta);
        h.iter()
            .zip(&ekf)
            .map(|(a, b)| (a.0 - b.0).amax())
            .fold(0.0, f64::max)
    };
    // At θ = 0 the information form is the same filter: rounding only.
    assert!(dist(0.0) < 1e-9, "θ = 0: {:e}", dist(0.0));
    // With the disturbance states the existence condition is P⁻¹ − θI > 0
    // before each correction, and the force, seen only through the
    // position, has its bound inflated by about 1/(1 − θλ) per step: θ = 1
    // and θ = 0.1 fail within the 3 s.
    let thetas: &[f64] = match disturbance {
        None => &[1.0, 1e-1, 1e-2, 1e-3, 1e-4],
        Some(_) => &[1e-2, 1e-3, 1e-4, 1e-5],
    };
    let d: Vec<f64> = thetas.iter().map(|&t| dist(t)).collect();
    eprintln!(
        "H∞ − EKF max gap {d:?} for θ = {thetas:?} ({} disturbance states)",
        disturbance.map_or(0, |_| 6)
    );
    for i in 1..d.len() {
        // First order in θ: each decade shrinks the gap about tenfold.
        assert!(d[i] < 0.2 * d[i - 1], "gaps {d:?} for θ = {thetas:?}");
    }
    assert!(d[0] > 0.0);
    // θ > 0 inflates the bound P.
    let h = run(EstimatorKind::Hinf, thetas[0]);
    assert!(h.iter().zip(&ekf).skip(1).all(|(a, b)| a.1 > b.1));
}

#[test]
fn hinf_condition_failure_is_reported() {
    let mut f = Filter::with_sensors(
        model(),
        &estimator(EstimatorKind::Hinf, 1e6),
        &sensor_settings(),
        DT,
        start_state(),
    )
    .unwrap();
    assert_eq!(
        f.correct(&measure_exact(&start_state())),
        Err(EstimateError::HInfCondition { theta: 1e6 })
    );
}

/// `text` parsed as estimator settings, asserted to be of `kind` and valid.
pub(super) fn valid_settings(text: &str, kind: EstimatorKind) -> EstimatorSettings {
    let s: EstimatorSettings = toml::from_str(text).unwrap();
    assert_eq!(s.kind, kind, "{text}");
    assert!(s.validate().is_ok(), "{text}");
    s
}

#[test]
fn settings_parse_and_validate() {
    valid_settings(
        "kind = \"hinf\"\ntheta = 0.1\n[process_noise]\nposition = 0.0\nattitude = 0.0\nvelocity = 0.5\nrates = 0.2\n",
        EstimatorKind::Hinf,
    );
    assert!(toml::from_str::<EstimatorSettings>("gain = 1.0\n").is_err());
    let bad = EstimatorSettings {
        theta: -1.0,
        ..Default::default()
    };
    assert!(matches!(bad.validate(), Err(EstimateError::Setting(e)) if e.field == "theta"));
    let bad = EstimatorSettings {
        initial_std: StateGroups {
            velocity: 0.0,
            ..EstimatorSettings::default().initial_std
        },
        ..Default::default()
    };
    assert!(
        matches!(bad.validate(), Err(EstimateError::Setting(e)) if e.field == "initial_std.velocity")
    );
}

#[test]
fn wrap_angle_range() {
    assert_eq!(wrap_pi(PI), PI);
    assert_eq!(wrap_pi(-PI), PI);
    assert!((wrap_pi(3.0 * PI / 2.0) + PI / 2.0).abs() < 1e-15);
    assert_eq!(wrap_pi(0.25), 0.25);
}

/// The case of the two disturbance-state tests: the paper vehicle's model,
/// the truth 20 % heavier (drag per unit mass kept) in the wind force
/// `K w`, w = (4, −3, 1) m/s, the force `d` the filter must find, the body
/// torque τ_d and the truth's input (thrust m g, level, plus the wind).
pub(crate) struct MassAndWind {
    pub model: PaperModel,
    pub truth_model: PaperModel,
    pub expected: Vector3<f64>,
    pub tau_d: Vector3<f64>,
    pub u_truth: Input,
}

pub(crate) fn mass_and_wind() -> MassAndWind {
    let nominal = Vehicle::paper();
    let (m, mt, g) = (nominal.mass, 1.2 * nominal.mass, nominal.gravity);
    let truth_model = PaperModel::new(
        Vehicle {
            mass: mt,
            kx: 1.2 * nominal.kx,
            ky: 1.2 * nominal.ky,
            kz: 1.2 * nominal.kz,
            ..nominal
        },
        DragModel::Velocity,
    );
    let wind = Vector3::new(4.0, -3.0, 1.0);
    let f_w = Vector3::new(nominal.kx, nominal.ky, nominal.kz).component_mul(&wind) * 1.2;
    // The applied torque −τ_d and the disturbance τ_d cancel.
    let a = Vector3::new(0.0, 0.0, m * g / mt - g) + f_w / mt;
    MassAndWind {
        model: PaperModel::new(nominal, DragModel::Velocity),
        truth_model,
        expected: Vector3::new(0.0, 0.0, m * g * (m / mt - 1.0)) + f_w * (m / mt),
        tau_d: Vector3::new(2.0, -1.5, 1.0),
        u_truth: Input::new(a[0], a[1], a[2], 0.0, 0.0, 0.0),
    }
}

impl MassAndWind {
    /// The truth state `x` one RK4 step of `dt` on, under the truth's input.
    pub(crate) fn truth_step(&self, x: &State, dt: f64) -> State {
        crate::integrate::rk4_step(
            &mut |_, x: &State| self.truth_model.derivative(x, &self.u_truth),
            0.0,
            x,
            dt,
        )
        .unwrap()
    }
}

/// Disturbance states, paper vehicle (m = 40 kg, g = 10 m/s²) held at the
/// model's hover thrust m g with level attitude, while the truth is 20 %
/// heavier (m_t = 48 kg, drag scaled with the mass so that the drag per unit
/// mass is the model's), in a constant wind force F_w = K w (w = (4, −3, 1)
/// m/s) and a body torque τ_d that the applied torque −τ_d cancels. The
/// truth's acceleration is then `A/m + g(m/m_t − 1)e₃ + F_w/m_t`, the model's
/// `A/m + d/m`, so the force the filter must find is the constant
/// `d = m g (m/m_t − 1) e₃ + (m/m_t) F_w = (3.67, −2.75, −65.7) N`, and the
/// torque is τ_d = (2, −1.5, 1) N·m. Sensors: σ = 0.05 m, 0.01 rad,
/// 0.02 rad/s at 100 Hz; default disturbance random walks (1 N/√s,
/// 0.1 N·m/√s) from a zero estimate ([`mass_and_wind`]). Runs filter
/// `kind` for 20 s and returns its force and torque estimates after every
/// step, d and τ_d.
pub(super) fn fly_mass_and_wind(
    kind: EstimatorKind,
) -> (Vec<ForceTorque>, Vector3<f64>, Vector3<f64>) {
    let case = mass_and_wind();
    let (model, expected, tau_d) = (case.model, case.expected, case.tau_d);
    // The filter's input: the model's thrust acceleration (zero) and −τ_d.
    let u_filter = Input::new(0.0, 0.0, 0.0, -tau_d[0], -tau_d[1], -tau_d[2]);

    let sensors = sensor_settings();
    let settings = with_disturbance(kind);
    let mut x = State::zeros();
    x[2] = 1.0;
    let mut f = Filter::with_sensors(model, &settings, &sensors, DT, x).unwrap();
    let mut rng = stream_rng(5, Stream::Sensors);
    let std = sensors.noise_std();
    let mut out = Vec::with_capacity(2000);
    for _ in 0..2000 {
        let y = measure_exact(&x)
            + Measurement::from_fn(|i, _| std[i] * rng.sample::<f64, _>(StandardNormal));
        f.correct(&y).unwrap();
        f.predict(&u_filter).unwrap();
        x = case.truth_step(&x, DT);
        out.push(f.disturbance().unwrap());
    }
    (out, expected, tau_d)
}

/// A force and torque estimate.
pub(super) type ForceTorque = (Vector3<f64>, Vector3<f64>);

/// The mean force and torque of `est`.
pub(super) fn mean_disturbance(est: &[ForceTorque]) -> ForceTorque {
    let n = est.len() as f64;
    let (f, t) = est
        .iter()
        .fold((Vector3::zeros(), Vector3::zeros()), |(f, t), e| {
            (f + e.0, t + e.1)
        });
    (f / n, t / n)
}

/// Asserts the tolerances of the mass-and-wind case ([`mass_and_wind`]) on
/// a mean estimate: the force within 0.5 N of `expected` and the torque
/// within 0.15 N·m of `tau_d`. `what` names the filter in the messages.
pub(super) fn assert_mass_and_wind_found(
    what: &str,
    (force, torque): ForceTorque,
    expected: &Vector3<f64>,
    tau_d: &Vector3<f64>,
) {
    assert!(
        (force - expected).amax() < 0.5,
        "{what}: force {force:?} vs {expected:?}"
    );
    assert!(
        (torque - tau_d).amax() < 0.15,
        "{what}: torque {torque:?} vs {tau_d:?}"
    );
}

/// [`fly_mass_and_wind`] on the EKF. Mean over 18–20 s: the force within 0.5 N
/// of d (measured 0.07 N, 0.1 % of |d|), the torque within 0.15 N·m of τ_d
/// (measured 0.10 N·m); at 10 s the vertical force is still 0.3 N short
/// (the initial error is 6.6 σ₀).
#[test]
fn ekf_disturbance_states_find_a_mass_error_and_a_constant_wind() {
    let (est, expected, tau_d) = fly_mass_and_wind(EstimatorKind::Ekf);
    assert_mass_and_wind_found("EKF", mean_disturbance(&est[1800..]), &expected, &tau_d);
    assert!(expected.amax() > 60.0);
}

#[test]
fn disturbance_states_are_validated() {
    let bad = EstimatorSettings {
        disturbance: Some(DisturbanceStates {
            force_initial_std: 0.0,
            ..DisturbanceStates::default()
        }),
        ..EstimatorSettings::default()
    };
    match bad.validate() {
        Err(EstimateError::Setting(e)) => {
            assert_eq!(e.field, "disturbance.force_initial_std")
        }
        other => panic!("{other:?}"),
    }
    // The H∞ KF carries them too.
    let hinf = with_disturbance(EstimatorKind::Hinf);
    assert!(hinf.validate().is_ok());
}

/// The 18-state EKF's NEES when the truth follows its model: the rigid body
/// of `model()` with the force and torque disturbances as random walks of
/// the filter's own densities (0.1 N/√s, 0.005 N·m/√s), drawn with the
/// rigid-body process noise and the sensors' noise. Over 50 runs of 300
/// steps the average of `eᵀP⁻¹e` (18 states) must lie in the two-sided
/// 95 % χ²(18·50)/50 interval at ≥ 85 % of the steps, and its time average
/// within 1.5 of 18 (measured: mean 17.8, inside at 99 % of the steps).
#[test]
fn ekf_with_disturbance_states_nees_is_within_chi_square_bounds() {
    augmented_nees(None);
}

/// The same with Gauss–Markov disturbances of correlation time 0.5 s (the
/// truth's decaying as the filter's model says; measured: mean 17.8,
/// inside at 99 % of the steps).
#[test]
fn ekf_with_gauss_markov_disturbances_nees_is_within_chi_square_bounds() {
    augmented_nees(Some(0.5));
}

fn augmented_nees(correlation_time: Option<f64>) {
    use super::disturbance::{augmented_derivative, AugmentedState};
    let (runs, steps) = (50, 300);
    let dist = DisturbanceStates {
        force_noise: 0.1,
        torque_noise: 0.005,
        force_initial_std: 0.5,
        torque_initial_std: 0.01,
        correlation_time,
    };
    let settings = EstimatorSettings {
        disturbance: Some(dist),
        ..estimator(EstimatorKind::Ekf, 0.0)
    };
    let m = model();
    let p0 = settings.initial_std.diagonal();
    let pd = dist.initial_variance();
    let sd0 = AugmentedState::from_fn(|i, _| if i < 12 { p0[i] } else { pd[i - 12].sqrt() });
    let mut all = vec![vec![0.0; steps]; runs];
    for (seed, out) in all.iter_mut().enumerate() {
        let mut rng = stream_rng(seed as u64, Stream::Process);
        let mut normal = move || -> f64 { rng.sample(StandardNormal) };
        let x_hat = start_state();
        let mut z = AugmentedState::zeros();
        z.fixed_rows_mut::<12>(0).copy_from(&x_hat);
        z += AugmentedState::from_fn(|i, _| sd0[i] * normal());
        let mut sensors = Sensors::new(&sensor_settings(), DT, seed as u64).unwrap();
        let mut f = Filter::with_sensors(m, &settings, &sensor_settings(), DT, x_hat).unwrap();
        // The truth moves as the filter's model: held disturbance over the
        // step, then its decay and the discrete noise.
        let (sq, decay) = {
            let aug = f.augmented.as_ref().unwrap();
            (aug.q_dt.map(f64::sqrt), aug.decay)
        };
        for (k, nees) in out.iter_mut().enumerate() {
            let x: State = z.fixed_rows::<12>(0).into_owned();
            f.correct(&sensors.sample(&x).measurement).unwrap();
            let aug = f.augmented.as_ref().unwrap();
            let mut e = z - aug.g.z;
            for i in 3..6 {
                e[i] = wrap_pi(e[i]);
            }
            *nees = e.dot(&aug.g.p.cholesky().unwrap().solve(&e));
            let u = input(k);
            f.predict(&u).unwrap();
            z = rk4_step(
                &mut |_, z: &AugmentedState| augmented_derivative(&m, z, &u),
                0.0,
                &z,
                DT,
            )
            .unwrap();
            for i in 12..18 {
                z[i] *= decay[i];
            }
            z += AugmentedState::from_fn(|i, _| sq[i] * normal());
        }
    }
    assert_in_band("NEES (18 states)", &all, 18.0, 0.85, 1.5);
}

/// With Gauss–Markov disturbances and no reading, the disturbance block of
/// `P` follows `P ← e^{−2β dt} P + q²(1 − e^{−2β dt})/(2β)` by itself (the
/// disturbance rows of the transition are `[0, e^{−β dt} I]`): after `n`
/// steps `P_n = a^n P₀ + (1 − a^n) q²/(2β)`, `a = e^{−2β dt}`, which tends
/// to the stationary `q² T/2`.
#[test]
fn gauss_markov_disturbance_variance_follows_its_closed_form() {
    let t = 0.4;
    let dist = DisturbanceStates {
        force_noise: 3.0,
        torque_noise: 0.2,
        force_initial_std: 0.5,
        torque_initial_std: 0.01,
        correlation_time: Some(t),
    };
    let settings = EstimatorSettings {
        disturbance: Some(dist),
        ..estimator(EstimatorKind::Ekf, 0.0)
    };
    let mut f =
        Filter::with_sensors(model(), &settings, &sensor_settings(), DT, start_state()).unwrap();
    let a = (-2.0 * DT / t).exp();
    for n in 1..=400 {
        f.predict(&input(n)).unwrap();
        let p = &f.augmented.as_ref().unwrap().g.p;
        let an = a.powi(n as i32);
        for (i, (q, p0)) in [(3.0, 0.5), (0.2, 0.01)].iter().enumerate() {
            let want = an * p0 * p0 + (1.0 - an) * q * q * t / 2.0;
            let got = p[(12 + 3 * i, 12 + 3 * i)];
            assert!(
                (got - want).abs() < 1e-12 * want,
                "step {n}: {got} vs {want}"
            );
        }
    }
    let p = &f.augmented.as_ref().unwrap().g.p;
    assert!((p[(12, 12)] - 9.0 * t / 2.0).abs() < 1e-6);
}
