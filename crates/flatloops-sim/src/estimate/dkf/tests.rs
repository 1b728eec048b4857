//! DKF tests: the discretisation against closed forms, the recursion's
//! steady gain against the closed-form Riccati solutions, NEES and NIS in
//! their χ² bands, and the disturbance estimate under a mass error and wind.

use super::*;
use crate::estimate::tests::{
    assert_in_band, assert_mass_and_wind_found, estimator, fly_mass_and_wind, input,
    mean_disturbance, model, sensor_settings, start_state, track_noise_free, valid_settings,
    ForceTorque, DT,
};
use crate::estimate::{EstimatorKind, Filter};
use crate::integrate::rk4_step;
use crate::rng::{stream_rng, Stream};
use crate::sensors::{measure_exact, Sensors};
use flatloops::quadrotor::paper_form::Singular;
use rand::Rng as _;
use rand_distr::StandardNormal;

fn chain_a(c_pos: f64, c_vel: f64, b: f64, beta: f64) -> ChainMatrix {
    ChainMatrix::new(0.0, 1.0, 0.0, -c_pos, -c_vel, b, 0.0, 0.0, -beta)
}

#[test]
fn discretisation_matches_closed_forms() {
    let t = 0.05;
    // Wiener-process acceleration: [p, v, d], v̇ = b d, ḋ = w (density q).
    // For d' = b d the textbook Q_d is b²q [T⁵/20 T⁴/8 T³/6; … ; T³/6 T²/2 T]
    // (Bar-Shalom et al. §6.2.3); back to d with S = diag(1, 1, 1/b).
    let (b, q) = (0.4, 2.0);
    let (phi, gamma, qd) =
        discretise::<3, 4, 6>(&chain_a(0.0, 0.0, b, 0.0), &Vector3::new(0.0, 0.0, q), t);
    let w = ChainMatrix::new(
        t.powi(5) / 20.0,
        t.powi(4) / 8.0,
        t.powi(3) / 6.0,
        t.powi(4) / 8.0,
        t.powi(3) / 3.0,
        t * t / 2.0,
        t.powi(3) / 6.0,
        t * t / 2.0,
        t,
    ) * (b * b * q);
    let s = ChainMatrix::from_diagonal(&Vector3::new(1.0, 1.0, 1.0 / b));
    let expected = s * w * s;
    for i in 0..3 {
        for j in 0..3 {
            let e = (qd[(i, j)] - expected[(i, j)]).abs();
            assert!(e <= 1e-12 * expected[(i, j)].abs(), "Q_d[{i}{j}] {e:e}");
        }
    }
    let phi_exact = ChainMatrix::new(1.0, t, b * t * t / 2.0, 0.0, 1.0, b * t, 0.0, 0.0, 1.0);
    assert!((phi - phi_exact).amax() < 1e-15);
    assert!((gamma - Vector3::new(t * t / 2.0, t, 0.0)).amax() < 1e-15);

    // Velocity drag c and a Gauss–Markov disturbance of rate β.
    let (c, beta) = (0.8, 0.5);
    let (phi, gamma, qd) =
        discretise::<3, 4, 6>(&chain_a(0.0, c, 1.0, beta), &Vector3::new(0.0, 0.0, q), t);
    let e = (-c * t).exp();
    assert!((phi[(1, 1)] - e).abs() < 1e-15);
    assert!((phi[(0, 1)] - (1.0 - e) / c).abs() < 1e-15);
    assert!((gamma[1] - (1.0 - e) / c).abs() < 1e-15);
    assert!((gamma[0] - (t - (1.0 - e) / c) / c).abs() < 1e-15);
    assert!((phi[(2, 2)] - (-beta * t).exp()).abs() < 1e-15);
    let q_dd = q * (1.0 - (-2.0 * beta * t).exp()) / (2.0 * beta);
    assert!((qd[(2, 2)] - q_dd).abs() < 1e-15 * q_dd.max(1.0));
    // Position drag: p̈ = −c p, a harmonic oscillator of frequency √c.
    let (phi, _, _) = discretise::<3, 4, 6>(&chain_a(c, 0.0, 1.0, 0.0), &Vector3::zeros(), t);
    let wn = c.sqrt();
    assert!((phi[(0, 0)] - (wn * t).cos()).abs() < 1e-15);
    assert!((phi[(0, 1)] - (wn * t).sin() / wn).abs() < 1e-15);
}

/// The chain's gain after `n` steps, read off a unit innovation.
fn gain<const M: usize>(
    c: &mut Chain,
    h: &SMatrix<f64, M, 3>,
    r: &SVector<f64, M>,
    n: usize,
) -> ChainMatrix {
    for _ in 0..n {
        c.predict(0.0);
        c.correct(h, r, &SVector::zeros()).unwrap();
    }
    c.predict(0.0);
    let mut k = ChainMatrix::zeros();
    for m in 0..M {
        let mut probe = *c;
        probe.z = ChainState::zeros();
        let mut unit = SVector::<f64, M>::zeros();
        unit[m] = 1.0;
        probe.correct(h, r, &unit).unwrap();
        k.set_column(m, &probe.z);
    }
    k
}

#[test]
fn steady_gain_matches_the_riccati_closed_forms() {
    // Scalar random walk x⁺ = x + w (var Q), y = x + v (var R): the
    // discrete Riccati equation's prior variance P = (Q + √(Q² + 4QR))/2 and
    // K = P/(P + R). The chain's rate and disturbance have zero variance.
    for (qv, rv) in [(1e-4, 1e-2), (1.0, 0.5), (3.0, 1e-3)] {
        let mut c = Chain {
            phi: ChainMatrix::identity(),
            gamma: ChainState::zeros(),
            q: ChainMatrix::from_diagonal(&Vector3::new(qv, 0.0, 0.0)),
            z: ChainState::zeros(),
            p: ChainMatrix::from_diagonal(&Vector3::new(1.0, 0.0, 0.0)),
        };
        let k = gain(&mut c, &H_POSITION, &SVector::<f64, 1>::new(rv), 5000);
        let p = (qv + (qv * qv + 4.0 * qv * rv).sqrt()) / 2.0;
        let expected = p / (p + rv);
        assert!(
            (k[(0, 0)] - expected).abs() < 1e-12,
            "K {} vs {expected}",
            k[(0, 0)]
        );
        assert_eq!((k[(1, 0)], k[(2, 0)]), (0.0, 0.0));
    }
    // Discrete white-noise acceleration [p, v]: Q = ΓΓᵀσ_w², Γ = [T²/2, T];
    // the steady gain is Kalata's α-β filter, λ = σ_w T²/σ_v,
    // α = −(λ² + 8λ − (λ + 4)√(λ² + 8λ))/8, β = (λ² + 4λ − λ√(λ² + 8λ))/4,
    // K = [α, β/T] (Bar-Shalom et al. §6.5.3).
    let t = 0.1;
    for (sw, sv) in [(0.5, 0.05), (2.0, 0.01), (0.1, 1.0)] {
        let g = Vector3::new(t * t / 2.0, t, 0.0);
        let mut c = Chain {
            phi: chain_a(0.0, 0.0, 0.0, 0.0).map(|x| x * t) + ChainMatrix::identity(),
            gamma: ChainState::zeros(),
            q: g * g.transpose() * (sw * sw),
            z: ChainState::zeros(),
            p: ChainMatrix::from_diagonal(&Vector3::new(1.0, 1.0, 0.0)),
        };
        let k = gain(&mut c, &H_POSITION, &SVector::<f64, 1>::new(sv * sv), 5000);
        let l = sw * t * t / sv;
        let root = (l * l + 8.0 * l).sqrt();
        let alpha = -(l * l + 8.0 * l - (l + 4.0) * root) / 8.0;
        let beta = (l * l + 4.0 * l - l * root) / 4.0;
        assert!(
            (k[(0, 0)] - alpha).abs() < 1e-10,
            "α {} vs {alpha}",
            k[(0, 0)]
        );
        assert!(
            (k[(1, 0)] - beta / t).abs() < 1e-9,
            "β/T {} vs {}",
            k[(1, 0)],
            beta / t
        );
    }
}

fn dkf_settings(correlation_time: Option<f64>) -> EstimatorSettings {
    EstimatorSettings {
        disturbance: Some(DisturbanceStates {
            force_noise: 0.1,
            torque_noise: 0.005,
            force_initial_std: 0.5,
            torque_initial_std: 0.01,
            correlation_time,
        }),
        ..estimator(EstimatorKind::Dkf, 0.0)
    }
}

/// `runs` seeded runs of `steps` steps with the truth following the DKF's
/// own model: the rigid body of `model()` under the excitation `input` (its
/// torques scaled by `torque_scale`), with
/// the force `F` adding `F/m` to ξ̈ and the disturbance `δ` adding to η̈,
/// `F` and `δ` random walks or Gauss–Markov, and after every RK4 step the
/// noise of each chain's `Q_d` (its Cholesky factor). Returns the 18-state
/// NEES and the 9-component NIS after every correction.
fn consistency_runs(
    settings: &EstimatorSettings,
    torque_scale: f64,
    runs: u64,
    steps: usize,
) -> (Vec<Vec<f64>>, Vec<Vec<f64>>) {
    let m = model();
    let beta = settings
        .disturbance
        .and_then(|d| d.correlation_time)
        .map_or(0.0, |t| 1.0 / t);
    type Z = SVector<f64, 18>;
    // z = [x (12), F (3), δ (3)]: chain i (x, y, z, φ, θ, ψ) is
    // (i, 6 + i, 12 + i).
    let idx = |i: usize| [i, 6 + i, 12 + i];
    let derivative = |z: &Z, u: &Input| -> Z {
        let x: State = z.fixed_rows::<12>(0).into_owned();
        let dx = m.derivative(&x, u).unwrap();
        let mut dz = Z::zeros();
        dz.fixed_rows_mut::<12>(0).copy_from(&dx);
        for i in 0..3 {
            dz[6 + i] += z[12 + i] / m.vehicle.mass;
            dz[9 + i] += z[15 + i];
            dz[12 + i] = -beta * z[12 + i];
            dz[15 + i] = -beta * z[15 + i];
        }
        dz
    };
    let (mut nees, mut nis) = (Vec::new(), Vec::new());
    let mut per_chain = [0.0; 6];
    for seed in 0..runs {
        let mut rng = stream_rng(seed, Stream::Process);
        let mut normal = move || -> f64 { rng.sample(StandardNormal) };
        let mut f =
            Filter::with_sensors(m, settings, &sensor_settings(), DT, start_state()).unwrap();
        let chains = *f.dkf.as_ref().unwrap().chains();
        let q_chol: Vec<ChainMatrix> = chains.iter().map(|c| c.q.cholesky().unwrap().l()).collect();
        let mut z = Z::zeros();
        for (i, c) in chains.iter().enumerate() {
            let e = c.p.map(f64::sqrt).diagonal();
            for (k, &s) in idx(i).iter().enumerate() {
                z[s] = c.z[k] + e[k] * normal();
            }
        }
        let mut sensors = Sensors::new(&sensor_settings(), DT, seed).unwrap();
        let (mut e_run, mut s_run) = (Vec::with_capacity(steps), Vec::with_capacity(steps));
        for k in 0..steps {
            let x: State = z.fixed_rows::<12>(0).into_owned();
            f.correct(&sensors.sample(&x).measurement).unwrap();
            let d = f.dkf.as_ref().unwrap();
            let mut total = 0.0;
            for (i, c) in d.chains().iter().enumerate() {
                let ix = idx(i);
                let mut e = Vector3::new(z[ix[0]], z[ix[1]], z[ix[2]]) - c.z;
                if i >= 3 {
                    e[0] = wrap_pi(e[0]);
                }
                let v = e.dot(&c.p.cholesky().unwrap().solve(&e));
                per_chain[i] += v / (runs as f64 * steps as f64);
                total += v;
            }
            e_run.push(total);
            s_run.push(d.nis());
            let mut u = input(k);
            for t in u.fixed_rows_mut::<3>(3).iter_mut() {
                *t *= torque_scale;
            }
            f.predict(&u).unwrap();
            z = rk4_step(
                &mut |_, z: &Z| Ok::<_, Singular>(derivative(z, &u)),
                0.0,
                &z,
                DT,
            )
            .unwrap();
            for (i, l) in q_chol.iter().enumerate() {
                let w = l * Vector3::new(normal(), normal(), normal());
                for (k, &s) in idx(i).iter().enumerate() {
                    z[s] += w[k];
                }
            }
        }
        nees.push(e_run);
        nis.push(s_run);
    }
    eprintln!("time-averaged NEES per chain (x, y, z, φ, θ, ψ): {per_chain:.2?}");
    (nees, nis)
}

/// NEES (18 states) and NIS (9 components) over N = 50 seeded runs of 300
/// steps at 100 Hz, truth following the filter's model, random-walk and
/// Gauss–Markov (T = 2 s) disturbances, the EKF tests' excitation with half
/// its torques: the run average must lie in the two-sided 95 % band
/// χ²(50·n)/50 (n = 18: [16.38, 19.70]; n = 9: [7.86, 10.21]) at ≥ 85 % of
/// the steps, and its time average within 1.5 (NEES) and 0.75 (NIS) of n.
/// Measured: NEES mean 18.36 / 17.91, inside at 88 % / 97 % of the steps;
/// NIS mean 9.06 / 9.01, inside at 95 % / 96 %. With the full torques the
/// attitude reaches θ ≈ 1.1 rad, where `M⁻¹(η)` changes fast and the known
/// input taken at the estimate is no longer nearly exact: the φ and ψ
/// chains' NEES rise to 4.3 and 4.5 (3 expected), the total to 20.9, inside
/// at 82 % of the steps (the 18-state EKF, which linearises `M⁻¹`, stays in
/// its band on the full excitation: `estimate::tests`).
#[test]
fn nees_and_nis_are_within_chi_square_bands() {
    let (runs, steps) = (50, 300);
    for t in [None, Some(2.0)] {
        let (nees, nis) = consistency_runs(&dkf_settings(t), 0.5, runs, steps);
        assert_in_band(&format!("DKF (T = {t:?}) NEES"), &nees, 18.0, 0.85, 1.5);
        assert_in_band(&format!("DKF (T = {t:?}) NIS"), &nis, 9.0, 0.85, 0.75);
    }
}

/// DKF on the EKF test's mass-and-wind case (`estimate::tests::
/// fly_mass_and_wind`): mean over 18–20 s within 0.5 N of the
/// force and 0.15 N·m of the torque (the EKF test's tolerances), and the
/// 1 s running mean of the force within 1 N of it from 9 s on. Measured:
/// force error 0.073 N, torque error 0.067 N·m, within 1 N from 8.49 s;
/// the EKF on the same data 0.073 N, 0.097 N·m, 8.49 s.
#[test]
fn dkf_disturbance_states_find_a_mass_error_and_a_constant_wind() {
    let settle = |est: &[ForceTorque], d: &Vector3<f64>| {
        // The first time from which the 1 s running mean stays within 1 N.
        let mean = |k: usize| est[k - 99..=k].iter().map(|e| e.0).sum::<Vector3<f64>>() / 100.0;
        let mut last_out = 99;
        for k in 99..est.len() {
            if (mean(k) - d).amax() >= 1.0 {
                last_out = k + 1;
            }
        }
        last_out as f64 * DT
    };
    let (dkf, d, tau) = fly_mass_and_wind(EstimatorKind::Dkf);
    let (ekf, _, _) = fly_mass_and_wind(EstimatorKind::Ekf);
    let (fd, td) = mean_disturbance(&dkf[1800..]);
    let (fe, te) = mean_disturbance(&ekf[1800..]);
    let (sd, se) = (settle(&dkf, &d), settle(&ekf, &d));
    eprintln!(
        "force error 18-20 s: DKF {:.3} N, EKF {:.3} N; torque DKF {:.3}, EKF {:.3} N·m; within 1 N from DKF {sd:.2} s, EKF {se:.2} s",
        (fd - d).amax(),
        (fe - d).amax(),
        (td - tau).amax(),
        (te - tau).amax()
    );
    assert_mass_and_wind_found("DKF", (fd, td), &d, &tau);
    assert!(
        sd <= 9.0,
        "the force's 1 s mean within 1 N only from {sd} s"
    );
    assert!(d.amax() > 60.0);
}

#[test]
fn without_disturbance_settings_the_chains_hold_zero() {
    let settings = estimator(EstimatorKind::Dkf, 0.0);
    let mut f =
        Filter::with_sensors(model(), &settings, &sensor_settings(), DT, start_state()).unwrap();
    let mut y = measure_exact(&start_state());
    y[2] += 0.3;
    for k in 0..100 {
        f.correct(&y).unwrap();
        f.predict(&input(k)).unwrap();
    }
    assert!(f.disturbance().is_none());
    assert!(f
        .dkf
        .as_ref()
        .unwrap()
        .chains()
        .iter()
        .all(|c| c.z[2] == 0.0 && c.p[(2, 2)] == 0.0));
    // The filter's 12-state view mirrors the chains.
    let d = f.dkf.as_ref().unwrap();
    assert_eq!(*f.state(), d.state());
    assert_eq!(f.covariance()[(2, 8)], d.chains()[2].p[(0, 1)]);
    assert!(f.nees(&start_state()).unwrap().is_finite());
}

/// From an error of up to 0.3 (m, rad, m/s, rad/s) on exact measurements
/// of the exact model (no disturbance), 10 s at 100 Hz: the estimate ends
/// within 1e-3 of the truth (measured 2.2e-4; the EKF reaches round-off:
/// the DKF holds the angular acceleration at the estimate over a step, and
/// its disturbance states absorb the difference).
#[test]
fn dkf_tracks_the_true_state_without_noise() {
    let err = track_noise_free(&dkf_settings(None), 1000);
    eprintln!("DKF noise-free final error {err:e}");
    assert!(err < 1e-3, "final error {err:e}");
}

#[test]
fn dkf_settings_parse_and_name_the_bad_field() {
    let s = valid_settings(
        "kind = \"dkf\"\n[disturbance]\nforce_noise = 0.5\ncorrelation_time = 3.0\n",
        EstimatorKind::Dkf,
    );
    assert_eq!(s.disturbance.unwrap().correlation_time, Some(3.0));
    assert!(
        toml::from_str::<EstimatorSettings>("kind = \"dkf\"\n[disturbance]\ntau = 1.0\n").is_err()
    );
    let field = |s: EstimatorSettings| match s.validate() {
        Err(EstimateError::Setting(e)) => (e.field, e.value),
        other => panic!("{other:?}"),
    };
    for bad in [0.0, -1.0, f64::NAN, 1e7] {
        let mut s = dkf_settings(Some(bad));
        assert_eq!(field(s).0, "disturbance.correlation_time", "{bad}");
        s.kind = EstimatorKind::Ekf;
        assert_eq!(field(s).0, "disturbance.correlation_time");
    }
    // Gauss–Markov states in every filter.
    for kind in [EstimatorKind::Ekf, EstimatorKind::Hinf] {
        let mut s = dkf_settings(Some(2.0));
        s.kind = kind;
        assert!(s.validate().is_ok(), "{kind:?}");
    }
    let mut bad = dkf_settings(None);
    bad.process_noise.velocity = -0.1;
    assert_eq!(field(bad).0, "process_noise.velocity");
}
