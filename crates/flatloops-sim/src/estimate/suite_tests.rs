//! Tests of the filter on the sensor suite.
//!
//! Consistency: when the truth follows the filter's own model (the 21
//! states with the process noise `Q dt`, readings `h(z) + v` with the
//! filter's `R`), the error is close to `N(0, P)` and the innovation of
//! each reading close to `N(0, S)`: over `N` runs the run-averaged NEES
//! lies in the two-sided 95 % band of `χ²(21 N)/N` and the averaged NIS of
//! a three-axis reading in that of `χ²(3 N)/N` at about 95 % of the
//! instants (Bar-Shalom, Li & Kirubarajan, §5.4).

use super::super::measure::{self, SuiteState, BIAS, FORCE, SUITE};
use super::super::tests::{
    assert_in_band, assert_mass_and_wind_found, estimator, mass_and_wind, model, with_disturbance,
    DT,
};
use super::super::{disturbance::DisturbanceStates, EstimatorKind, EstimatorSettings, StateGroups};
use super::*;
use crate::disturb::rigid_from_paper;
use crate::rng::{stream_rng, Stream};
use crate::sensors::suite::{
    Accelerometer, Gyro, PositionSource, Resolved, SensorSuite, SuitePreset, SuiteSensors,
    YawSource,
};
use flatloops::{DragModel, Vehicle};
use rand::Rng as _;
use rand_distr::StandardNormal;

/// The 12- and 18-state tests' settings (`estimator`), the velocity's
/// process noise halved, with disturbance states.
fn settings(kind: EstimatorKind, theta: f64) -> EstimatorSettings {
    let base = estimator(kind, theta);
    EstimatorSettings {
        process_noise: StateGroups {
            velocity: 0.1,
            ..base.process_noise
        },
        disturbance: Some(DisturbanceStates {
            force_noise: 0.1,
            torque_noise: 0.001,
            force_initial_std: 0.5,
            torque_initial_std: 0.001,
            correlation_time: None,
        }),
        ..base
    }
}

/// The suite filters of their own code: the EKF (the H∞ KF's too) and the
/// DKF.
const SUITE_KINDS: [EstimatorKind; 2] = [EstimatorKind::Ekf, EstimatorKind::Dkf];

/// One step of the filter's own model from `z` under `w` (the truth of the
/// consistency runs).
fn model_step(m: &PaperModel, z: &SuiteState, w: &Wrench) -> SuiteState {
    rk4_step(
        &mut |_, z: &SuiteState| measure::derivative(m, z, w),
        0.0,
        z,
        DT,
    )
    .unwrap()
}

/// The sensors of the consistency tests, at the test step of 10 ms: IMU at
/// 100 Hz, position and yaw at 20 Hz with 20 ms latency.
fn sensors() -> Resolved {
    Resolved {
        gyro: Gyro {
            noise_density: 0.002,
            bias_std: 0.01,
            bias_walk: 0.002,
            rate_hz: 100.0,
        },
        accelerometer: Accelerometer {
            noise_density: 0.005,
            rate_hz: 100.0,
        },
        position: PositionSource {
            noise: [0.02, 0.02, 0.03],
            rate_hz: 20.0,
            latency: 0.02,
        },
        yaw: Some(YawSource {
            noise: 0.01,
            rate_hz: 20.0,
            latency: 0.02,
        }),
    }
}

/// A bounded excitation about hover of `model()`.
fn wrench(k: usize) -> Wrench {
    let t = k as f64 * DT;
    let m = model().vehicle;
    Wrench {
        thrust: m.mass * m.gravity * (1.0 + 0.05 * (0.7 * t).sin()),
        torque: Vector3::new(
            0.003 * (1.3 * t).cos(),
            0.003 * (1.1 * t).cos(),
            0.004 * (0.9 * t).cos(),
        ),
    }
}

fn start() -> State {
    let mut x = State::zeros();
    x[2] = 1.0;
    x[6] = 0.3;
    x
}

/// The per-step NEES and the NIS of the position and gyro readings of one
/// run where the truth follows the filter's model.
struct Consistency {
    nees: Vec<f64>,
    nis_position: Vec<f64>,
    nis_gyro: Vec<f64>,
}

fn consistency_run(
    seed: u64,
    steps: usize,
    full: bool,
    correlation_time: Option<f64>,
) -> Consistency {
    let mut s = settings(EstimatorKind::Ekf, 0.0);
    if let Some(d) = &mut s.disturbance {
        d.correlation_time = correlation_time;
    }
    let sn = sensors();
    let m = model();
    let mut f = SuiteFilter::new(&SuiteSetup::new(m, &s, &sn, DT, start()).unwrap())
        .unwrap()
        .with_accelerometer_attitude(full);
    let mut rng = stream_rng(seed, Stream::Process);
    let mut normal = move || -> f64 { rng.sample(StandardNormal) };
    let p0 = f.covariance().diagonal().map(f64::sqrt);
    let q = f.q_dt.map(f64::sqrt);
    let mut z = *f.estimate() + SuiteState::from_fn(|i, _| p0[i] * normal());
    let (gs, as_) = sn.imu_std();
    let pn = sn.position.noise;
    let lat = sn.position.latency;
    let yaw = sn.yaw.unwrap();
    let mut out = Consistency {
        nees: Vec::with_capacity(steps),
        nis_position: vec![],
        nis_gyro: vec![],
    };
    let mut thrust = m.vehicle.mass * m.vehicle.gravity;
    for k in 0..steps {
        if k % 5 == 0 {
            let (h, _) = measure::position(&z, lat);
            let y = h + Vector3::from_fn(|i, _| pn[i] * normal());
            out.nis_position.push(
                f.correct(&Reading::Position {
                    value: y,
                    latency: lat,
                })
                .unwrap(),
            );
            let (h, _) = measure::yaw(&z, yaw.latency);
            f.correct(&Reading::Yaw {
                value: h + yaw.noise * normal(),
                latency: yaw.latency,
            })
            .unwrap();
        }
        if k > 0 {
            let (h, _) = measure::accelerometer(&m, &z, thrust);
            let y = h + Vector3::from_fn(|_, _| as_ * normal());
            f.correct(&Reading::Accelerometer(y)).unwrap();
        }
        let (h, _) = measure::gyro(&z);
        let y = h + Vector3::from_fn(|_, _| gs * normal());
        let Ok(nis) = f.correct(&Reading::Gyro(y)) else {
            panic!("step {k}: P diag {}, z {}", f.covariance().diagonal(), z);
        };
        out.nis_gyro.push(nis);
        let Ok(nees) = f.nees(&z) else {
            let e = f.covariance().symmetric_eigenvalues();
            panic!("step {k}: eigenvalues {e}");
        };
        out.nees.push(nees);
        let w = wrench(k);
        f.predict(&w).unwrap();
        thrust = w.thrust;
        z = model_step(&m, &z, &w);
        // The disturbances' decay over the step (1 for random walks).
        for i in FORCE..BIAS {
            z[i] *= f.decay[i];
        }
        z += SuiteState::from_fn(|i, _| q[i] * normal());
    }
    out
}

/// 50 runs of 300 steps (3 s at 100 Hz; 60 position and yaw readings),
/// the filter with the accelerometer's full Jacobian: the run average
/// inside its band at ≥ 85 % of the instants and its time average within
/// 10 % of the dimension (measured: NEES mean 20.8 of 21, inside at 91 %;
/// NIS of the position 2.94 of 3, 90 %; of the gyro 2.98, 96 %).
#[test]
fn nees_and_nis_are_within_chi_square_bands() {
    check_bands(true, 0.85, None);
}

/// The same runs on the filter as flown (the accelerometer does not correct
/// the attitude): slightly optimistic, so the bound on the fraction inside
/// is 75 % (measured: NEES mean 21.5, inside at 79 %).
#[test]
fn nees_and_nis_of_the_flown_filter_are_near_the_chi_square_bands() {
    check_bands(false, 0.75, None);
}

/// The full-Jacobian runs with Gauss–Markov disturbances, correlation time
/// 0.5 s, the truth's decaying as the filter's model says (measured: NEES
/// mean 20.8, inside at 91 %).
#[test]
fn nees_and_nis_with_gauss_markov_disturbances_are_within_chi_square_bands() {
    check_bands(true, 0.85, Some(0.5));
}

fn check_bands(full: bool, inside: f64, correlation_time: Option<f64>) {
    let runs: Vec<Consistency> = (0..50)
        .map(|s| consistency_run(s, 300, full, correlation_time))
        .collect();
    for (name, dim, series) in [
        (
            "NEES",
            SUITE as f64,
            runs.iter().map(|r| &r.nees).collect::<Vec<_>>(),
        ),
        (
            "NIS position",
            3.0,
            runs.iter().map(|r| &r.nis_position).collect(),
        ),
        ("NIS gyro", 3.0, runs.iter().map(|r| &r.nis_gyro).collect()),
    ] {
        assert_in_band(name, &series, dim, inside, 0.1 * dim);
    }
}

/// At rest, level, hovering: the gyro has a constant bias (its walk off)
/// and white noise, the other sensors are the Crazyflie preset's; the
/// filter starts from a zero bias estimate. The bias converges on every
/// axis (roll and pitch included: the DKF sees them through its tilt
/// reading). The bias drawn is (−0.021, 0.012, 0.031) rad/s; the error
/// after 2, 5 and 10 s is 6.7e-4, 2.1e-4, 1.8e-4 rad/s for the EKF and
/// 1.3e-3, 4.9e-4, 2.2e-4 for the DKF (bound 3e-4).
#[test]
fn gyro_bias_converges_at_rest() {
    SUITE_KINDS.into_iter().for_each(gyro_bias_at_rest);
}

fn gyro_bias_at_rest(kind: EstimatorKind) {
    let cf = Vehicle::crazyflie();
    let m = PaperModel::new(cf, DragModel::Velocity);
    let dt = 0.001;
    let mut sr = SuitePreset::Crazyflie.sensors();
    sr.gyro.bias_walk = 0.0;
    let suite = SensorSuite {
        preset: SuitePreset::Crazyflie,
        gyro: Some(sr.gyro),
        ..Default::default()
    };
    let mut s = SuiteSensors::new(&suite, dt, cf.gravity, 4).unwrap();
    let est = EstimatorSettings {
        process_noise: StateGroups {
            position: 1e-4,
            attitude: 1e-4,
            velocity: 1e-3,
            rates: 1e-3,
        },
        disturbance: Some(DisturbanceStates {
            force_noise: 1e-4,
            torque_noise: 1e-7,
            force_initial_std: 0.01,
            torque_initial_std: 1e-4,
            correlation_time: None,
        }),
        kind,
        ..EstimatorSettings::default()
    };
    let mut x = State::zeros();
    x[2] = 1.0;
    let mut f = SuiteEstimator::new(&SuiteSetup::new(m, &est, &sr, dt, x).unwrap()).unwrap();
    let hover = Wrench {
        thrust: cf.mass * cf.gravity,
        torque: Vector3::zeros(),
    };
    let truth = rigid_from_paper(&x);
    let b = s.gyro_bias();
    let mut err = [0.0; 3];
    for k in 0..10_000 {
        f.correct_all(&s.sample(&truth)).unwrap();
        f.predict(&hover).unwrap();
        if k == 1999 || k == 4999 || k == 9999 {
            err[[1999, 4999, 9999].iter().position(|&i| i == k).unwrap()] =
                (f.gyro_bias() - b).amax();
        }
    }
    eprintln!("{kind:?}: bias {b:?}, error after 2, 5, 10 s: {err:?} rad/s");
    assert!(b.amax() > 5e-3, "the drawn bias is not small: {b:?}");
    assert!(
        err[2] < 3e-4,
        "{kind:?}: bias error {:e} rad/s after 10 s",
        err[2]
    );
    assert!(err[2] < err[0]);
}

/// θ → 0: the H∞ KF's estimates approach the EKF's tenfold per decade of θ.
#[test]
fn hinf_approaches_the_ekf_as_theta_goes_to_zero() {
    let sn = sensors();
    let m = model();
    let run = |kind, theta| {
        let mut f = SuiteFilter::new(
            &SuiteSetup::new(m, &settings(kind, theta), &sn, DT, start()).unwrap(),
        )
        .unwrap();
        let mut rng = stream_rng(8, Stream::Sensors);
        let mut normal = move || -> f64 { rng.sample(StandardNormal) };
        let mut z = *f.estimate();
        z[BIAS] = 0.01;
        z[FORCE] = 0.2;
        let mut out = Vec::with_capacity(200);
        for k in 0..200 {
            let mut r = Readings::default();
            if k % 5 == 0 {
                r.push(Reading::Position {
                    value: measure::position(&z, 0.02).0 + Vector3::from_fn(|_, _| 0.02 * normal()),
                    latency: 0.02,
                });
            }
            r.push(Reading::Gyro(
                measure::gyro(&z).0 + Vector3::from_fn(|_, _| 0.02 * normal()),
            ));
            f.correct_all(&r).unwrap();
            out.push(*f.estimate());
            let w = wrench(k);
            f.predict(&w).unwrap();
            z = model_step(&m, &z, &w);
        }
        out
    };
    let ekf = run(EstimatorKind::Ekf, 0.0);
    let gap = |theta: f64| {
        run(EstimatorKind::Hinf, theta)
            .iter()
            .zip(&ekf)
            .map(|(a, b)| (a - b).amax())
            .fold(0.0, f64::max)
    };
    assert!(gap(0.0) == 0.0);
    let thetas = [1e-2, 1e-3, 1e-4, 1e-5];
    let d: Vec<f64> = thetas.iter().map(|&t| gap(t)).collect();
    eprintln!("suite H∞ − EKF max gap {d:?} for θ = {thetas:?}");
    assert!(d[0] > 0.0);
    for i in 1..d.len() {
        assert!(d[i] < 0.2 * d[i - 1], "gaps {d:?}");
    }
}

/// The paper vehicle hovering level on its model's thrust m g while the
/// truth is 20 % heavier (drag per unit mass kept) in a constant wind force
/// `K w`, w = (4, −3, 1) m/s, with a body torque τ_d that the applied
/// torque −τ_d cancels: the force to find is
/// `d = m g (m/m_t − 1) e₃ + (m/m_t) K w` (as for the 18-state filter in
/// `estimate::tests`), the torque τ_d. Sensors: the paper preset (RTK
/// GNSS at 10 Hz, IMU at 1 kHz), from a zero disturbance estimate, default
/// random walks. Measured: the force within 0.11 N of d = (4.4, −3.3,
/// −65.6) N and the torque within 0.07 N·m over 18–20 s, every force
/// component within 1 N from t = 7.0 s on (bounds 0.5 N, 0.15 N·m, 10 s;
/// with the accelerometer's full Jacobian 1.1 s).
/// Under a mass error and a constant wind the force and torque estimates
/// converge to the true constant ones, for the EKF and the DKF (its force
/// state; what it hands a controller adds the attitude error's thrust,
/// [`SuiteDkf::disturbance`]).
#[test]
fn force_and_torque_estimates_converge_under_a_mass_error_and_a_constant_wind() {
    SUITE_KINDS.into_iter().for_each(force_and_torque_converge);
}

fn force_and_torque_converge(kind: EstimatorKind) {
    let case = mass_and_wind();
    let (model, expected, tau_d) = (case.model, case.expected, case.tau_d);
    let v = model.vehicle;
    let (m, g) = (v.mass, v.gravity);
    let w_filter = Wrench {
        thrust: m * g,
        torque: -tau_d,
    };
    let dt = 0.001;
    let suite = SensorSuite::default();
    let mut sensors = SuiteSensors::new(&suite, dt, g, 5).unwrap();
    let est = with_disturbance(kind);
    let mut x = State::zeros();
    x[2] = 1.0;
    let mut f =
        SuiteEstimator::new(&SuiteSetup::new(model, &est, &suite.resolve(), dt, x).unwrap())
            .unwrap();
    let (mut settle, mut force_sum, mut torque_sum, mut n) =
        (None, Vector3::zeros(), Vector3::zeros(), 0.0);
    for k in 0..20_000 {
        f.correct_all(&sensors.sample(&rigid_from_paper(&x)))
            .unwrap();
        f.predict(&w_filter).unwrap();
        x = case.truth_step(&x, dt);
        let (mut fd, td) = f.disturbance();
        if let SuiteEstimator::Dkf(d) = &f {
            fd = d.force();
        }
        let close = (fd - expected).amax() < 1.0;
        match (close, settle) {
            (true, None) => settle = Some(k),
            (false, _) => settle = None,
            _ => {}
        }
        if k >= 18_000 {
            force_sum += fd;
            torque_sum += td;
            n += 1.0;
        }
    }
    let (force, torque) = (force_sum / n, torque_sum / n);
    let settle = settle.map(|k| k as f64 * dt);
    eprintln!("{kind:?}: force {force:?} vs {expected:?}, torque {torque:?}; within 1 N from {settle:?} s");
    assert_mass_and_wind_found(&format!("{kind:?}"), (force, torque), &expected, &tau_d);
    assert!(
        settle.is_some_and(|t| t < 10.0),
        "{kind:?}: within 1 N from {settle:?} s"
    );
}

#[test]
fn the_suite_filter_needs_the_disturbance_states() {
    let e = SuiteSetup::new(
        model(),
        &EstimatorSettings::default(),
        &sensors(),
        DT,
        start(),
    )
    .unwrap_err();
    assert!(matches!(e, EstimateError::Setting(s) if s.field == "disturbance"));
}

/// Every reading's correction on the Jacobian's non-zero columns equals the
/// dense correction on the whole Jacobian (the accelerometer's attitude
/// columns zeroed as flown, or not), at 50 random states and covariances,
/// to 1e-12 relative; and the columns left out are zero in the Jacobian.
#[test]
fn sparse_corrections_match_the_dense_ones() {
    use rand::SeedableRng;
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
    let sn = sensors();
    for drag in [DragModel::Position, DragModel::Velocity] {
        let m = PaperModel::new(model().vehicle, drag);
        for full in [false, true] {
            for _ in 0..25 {
                let s = settings(EstimatorKind::Ekf, 0.0);
                let mut f = SuiteFilter::new(&SuiteSetup::new(m, &s, &sn, DT, start()).unwrap())
                    .unwrap()
                    .with_accelerometer_attitude(full);
                f.g.z = SuiteState::from_fn(|_, _| rng.random_range(-1.0..1.0));
                let l = SuiteMatrix::from_fn(|_, _| rng.random_range(-0.3..0.3));
                f.g.p = l * l.transpose() + SuiteMatrix::identity() * 0.01;
                f.thrust = rng.random_range(1.0..20.0);
                let v3 = |rng: &mut rand_chacha::ChaCha8Rng| {
                    Vector3::from_fn(|_, _| rng.random_range(-0.5..0.5))
                };
                let readings = [
                    Reading::Gyro(v3(&mut rng)),
                    Reading::Accelerometer(v3(&mut rng)),
                    Reading::Position {
                        value: v3(&mut rng),
                        latency: 0.02,
                    },
                    Reading::Yaw {
                        value: 0.3,
                        latency: 0.02,
                    },
                ];
                for reading in readings {
                    let mut dense = f.g.clone();
                    let z = &f.g.z;
                    let (nis, cols): (f64, Vec<usize>) = match reading {
                        Reading::Gyro(y) => {
                            let (h, jac) = measure::gyro(z);
                            let n = dense.correct(&(y - h), &jac, &f.r_gyro).unwrap();
                            (n, zero_outside(&jac, &GYRO_COLUMNS))
                        }
                        Reading::Accelerometer(y) => {
                            let (h, mut jac) = measure::accelerometer(&m, z, f.thrust);
                            if !full {
                                jac.fixed_view_mut::<3, 3>(0, 3).fill(0.0);
                            }
                            let n = dense.correct(&(y - h), &jac, &f.r_accel).unwrap();
                            let mut cols = f.accel_cols.to_vec();
                            cols.extend([3, 4, 5]);
                            (n, zero_outside(&jac, &cols))
                        }
                        Reading::Position { value, latency } => {
                            let (h, jac) = measure::position(z, latency);
                            let n = dense.correct(&(value - h), &jac, &f.r_position).unwrap();
                            (n, zero_outside(&jac, &POSITION_COLUMNS))
                        }
                        Reading::Yaw { value, latency } => {
                            let (h, jac) = measure::yaw(z, latency);
                            let nu = SVector::<f64, 1>::new(wrap_pi(value - h));
                            let n = dense.correct(&nu, &jac, &f.r_yaw).unwrap();
                            (n, zero_outside(&jac, &YAW_COLUMNS))
                        }
                    };
                    assert!(
                        cols.is_empty(),
                        "{reading:?}: non-zero columns {cols:?} left out"
                    );
                    let mut sparse = f.clone();
                    let n = sparse.correct(&reading).unwrap();
                    assert!((n - nis).abs() < 1e-12 * nis.max(1.0), "{reading:?}");
                    let scale = f.g.p.amax();
                    assert!((sparse.g.z - dense.z).amax() < 1e-12 * z.amax().max(1.0));
                    assert!(
                        (sparse.g.p - dense.p).amax() < 1e-12 * scale,
                        "{reading:?}: {:e}",
                        (sparse.g.p - dense.p).amax()
                    );
                }
            }
        }
    }
}

/// The columns of `jac` outside `cols` that are not zero.
fn zero_outside<const M: usize>(jac: &SMatrix<f64, M, SUITE>, cols: &[usize]) -> Vec<usize> {
    (0..SUITE)
        .filter(|c| !cols.contains(c) && jac.column(*c).iter().any(|v| *v != 0.0))
        .collect()
}

/// Random readings, wrenches and starting states (500 runs of 50 steps, for
/// the EKF and the DKF): every step either keeps a finite estimate and
/// disturbance or returns an error naming the cause, never a NaN. The
/// readings are not those of any motion: components up to 1 (or zero), then
/// also 1e3 and 1e8. On the first set the DKF never stops and the EKF stops
/// in 85 of the 500 runs (its Jacobians follow the nonsense); on the second
/// both stop, [`EstimateError::NonFinite`] among the causes.
#[test]
fn random_inputs_give_a_finite_estimate_or_an_error() {
    SUITE_KINDS.into_iter().for_each(random_inputs);
}

fn random_inputs(kind: EstimatorKind) {
    let m = model();
    let sensors = SuitePreset::Paper.sensors();
    let est = with_disturbance(kind);
    let mut rng = stream_rng(11, Stream::Process);
    for (scales, may_stop) in [(&[0.0, 1.0][..], false), (&[0.0, 1.0, 1e3, 1e8][..], true)] {
        let mut stops = Vec::new();
        for _ in 0..500 {
            let mut x0 = State::zeros();
            for i in 0..12 {
                x0[i] = rng.random_range(-1.0..1.0);
            }
            let mut f =
                SuiteEstimator::new(&SuiteSetup::new(m, &est, &sensors, 0.001, x0).unwrap())
                    .unwrap();
            for _ in 0..50 {
                let scale = scales[rng.random_range(0..scales.len())];
                let v = Vector3::new(
                    rng.random_range(-1.0..1.0),
                    rng.random_range(-1.0..1.0),
                    rng.random_range(-1.0..1.0),
                ) * scale;
                let reading = match rng.random_range(0..4) {
                    0 => Reading::Gyro(v),
                    1 => Reading::Accelerometer(v),
                    2 => Reading::Position {
                        value: v,
                        latency: 0.02,
                    },
                    _ => Reading::Yaw {
                        value: v[0],
                        latency: 0.02,
                    },
                };
                let w = Wrench {
                    thrust: rng.random_range(0.0..800.0),
                    torque: v * 0.01,
                };
                if let Err(e) = f.correct(&reading).and_then(|_| f.predict(&w)) {
                    stops.push(e);
                    break;
                }
                let (force, torque) = f.disturbance();
                assert!(
                    f.state().iter().all(|v| v.is_finite())
                        && force.iter().chain(torque.iter()).all(|v| v.is_finite()),
                    "{:?} after {reading:?}",
                    f.state()
                );
            }
        }
        eprintln!(
            "{kind:?}, scales {scales:?}: {} of 500 runs stopped",
            stops.len()
        );
        if may_stop {
            assert!(
                stops.contains(&EstimateError::NonFinite),
                "{kind:?}: {stops:?}"
            );
        } else if kind == EstimatorKind::Dkf {
            assert!(stops.is_empty(), "{kind:?}: {stops:?}");
        }
    }
}
