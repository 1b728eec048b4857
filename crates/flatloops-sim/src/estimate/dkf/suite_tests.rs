//! Tests of the DKF on the sensor suite.

use super::*;
use crate::disturb::rigid_from_paper;
use crate::estimate::disturbance::DisturbanceStates;
use crate::estimate::dkf::discretise;
use crate::estimate::tests::with_disturbance;
use crate::estimate::{EstimatorKind, EstimatorSettings};
use crate::rng::{stream_rng, Stream};
use crate::sensors::suite::{SensorSuite, SuitePreset, SuiteSensors};
use flatloops::quadrotor::attitude::rotation;
use flatloops::{DragModel, Vehicle};
use rand::Rng as _;

fn settings() -> EstimatorSettings {
    with_disturbance(EstimatorKind::Dkf)
}

fn paper() -> PaperModel {
    PaperModel::new(Vehicle::paper(), DragModel::Velocity)
}

/// `tilt_of` inverts `u = s R(φ, θ, ψ) f` for random attitudes, specific
/// forces and scales `s`: given a pitch off the truth, a solution (`R f ∥ u`
/// to 1e-9; the two solutions can both be near); given the true pitch, the
/// truth, to 1e-9. `None` where no pitch is fixed.
#[test]
fn tilt_of_inverts_the_rotation_of_the_specific_force() {
    let mut rng = stream_rng(7, Stream::Process);
    for _ in 0..500 {
        let eta = Vector3::new(
            rng.random_range(-1.2..1.2),
            rng.random_range(-1.2..1.2),
            rng.random_range(-3.1..3.1),
        );
        let f = Vector3::new(
            rng.random_range(-3.0..3.0),
            rng.random_range(-3.0..3.0),
            rng.random_range(5.0..15.0),
        );
        let s = rng.random_range(0.5..2.0);
        let u = rotation(&eta) * f * s;
        let (phi, theta) = tilt_of(&f, &u, eta[2], eta[1] + 0.1).unwrap();
        let r = rotation(&Vector3::new(phi, theta, eta[2])) * f;
        assert!(r.normalize().cross(&u.normalize()).norm() < 1e-9, "{eta:?}");
        let (phi, theta) = tilt_of(&f, &u, eta[2], eta[1]).unwrap();
        assert!(
            (phi - eta[0]).abs() < 1e-9 && (theta - eta[1]).abs() < 1e-9,
            "{eta:?}: ({phi}, {theta})"
        );
    }
    let z = Vector3::z();
    assert!(tilt_of(&Vector3::zeros(), &z, 0.0, 0.0).is_none());
    assert!(tilt_of(&z, &Vector3::y(), 0.0, 0.0).is_none());
    assert!(tilt_of(&z, &Vector3::new(f64::NAN, 0.0, 1.0), 0.0, 0.0).is_none());
}

/// The angle chain's 4-state discretisation: its first three states are the
/// 3-state chain's (the bias does not drive them) to 1e-14, the bias is
/// held (`Φ = 1`, `Γ = 0`) and its noise is `q_b² dt`.
#[test]
fn the_four_state_chain_extends_the_three_state_one() {
    let (dt, beta, qs) = (0.01, 0.5, [0.01, 0.1, 0.3, 0.002]);
    let mut a3 = ChainMatrix::zeros();
    a3[(0, 1)] = 1.0;
    a3[(1, 2)] = 1.0;
    a3[(2, 2)] = -beta;
    let mut a4 = Matrix4::zeros();
    a4.fixed_view_mut::<3, 3>(0, 0).copy_from(&a3);
    let q3 = ChainState::new(qs[0] * qs[0], qs[1] * qs[1], qs[2] * qs[2]);
    let q4 = Vector4::new(q3[0], q3[1], q3[2], qs[3] * qs[3]);
    let (phi3, gamma3, qd3) = discretise::<3, 4, 6>(&a3, &q3, dt);
    let (phi4, gamma4, qd4) = discretise::<4, 5, 8>(&a4, &q4, dt);
    assert!((phi4.fixed_view::<3, 3>(0, 0) - phi3).amax() < 1e-14);
    assert!((gamma4.fixed_rows::<3>(0) - gamma3).amax() < 1e-14);
    assert!((qd4.fixed_view::<3, 3>(0, 0) - qd3).amax() < 1e-14);
    assert_eq!(phi4[(3, 3)], 1.0);
    assert!(phi4.row(3).columns(0, 3).amax() < 1e-15 && gamma4[3] == 0.0);
    assert!((qd4[(3, 3)] - q4[3] * dt).abs() < 1e-15);
    assert!(qd4.row(3).columns(0, 3).amax() < 1e-15);
}

/// At rest on the paper preset's sensors, from an estimate 3° off in roll
/// and pitch: the tilt reading brings η̂ to the truth (the 12-state DKF's
/// chains never see a tilt error on these sensors): within 10 mrad after
/// 20 s, and the misalignment `r̂` back near zero.
#[test]
fn a_tilt_error_is_corrected_from_the_accelerometer() {
    let m = paper();
    let v = m.vehicle;
    let dt = 0.001;
    let suite = SensorSuite {
        preset: SuitePreset::Paper,
        ..Default::default()
    };
    let mut sensors = SuiteSensors::new(&suite, dt, v.gravity, 3).unwrap();
    let mut truth = State::zeros();
    truth[2] = 1.0;
    let mut x0 = truth;
    x0[3] = 0.05;
    x0[4] = -0.05;
    let mut f = SuiteDkf::new(&SuiteSetup::new(m, &settings(), &suite.resolve(), dt, x0).unwrap());
    let hover = Wrench {
        thrust: v.mass * v.gravity,
        torque: Vector3::zeros(),
    };
    let rigid = rigid_from_paper(&truth);
    let mut first = 0.0;
    for k in 0..20_000 {
        f.correct_all(&sensors.sample(&rigid)).unwrap();
        f.predict(&hover).unwrap();
        if k == 999 {
            first = f.state()[3].abs().max(f.state()[4].abs());
        }
    }
    let tilt = f.state()[3].abs().max(f.state()[4].abs());
    eprintln!(
        "tilt error after 1 s {first:e}, after 20 s {tilt:e} rad; r̂ {:?}",
        f.misalignment()
    );
    assert!(tilt < 1e-2, "tilt error {tilt:e} rad after 20 s");
    assert!(tilt < first);
    assert!(f.misalignment().amax() < 0.1, "{:?}", f.misalignment());
    assert!(f.nees(&truth, &sensors.gyro_bias()).unwrap().is_finite());
}

/// A correction that moves η̂ leaves the kinematic chains' acceleration
/// `R(η̂) f + r̂` as it was (the reset), to 1e-12.
#[test]
fn a_yaw_correction_keeps_the_kinematic_acceleration() {
    let m = paper();
    let sensors = SuitePreset::Paper.sensors();
    let mut x0 = State::zeros();
    x0[3] = 0.1;
    x0[4] = -0.2;
    let mut f = SuiteDkf::new(&SuiteSetup::new(m, &settings(), &sensors, 0.001, x0).unwrap());
    f.correct(&Reading::Accelerometer(Vector3::new(1.0, -2.0, 9.0)))
        .unwrap();
    let accel = |f: &SuiteDkf| rotation(&f.eta()) * f.specific_force + f.misalignment();
    let before = accel(&f);
    f.correct(&Reading::Yaw {
        value: 0.3,
        latency: 0.0,
    })
    .unwrap();
    assert!(f.state()[5] > 0.1, "the yaw moved: {}", f.state()[5]);
    assert!((accel(&f) - before).amax() < 1e-12);
}

/// Bad settings name the field.
#[test]
fn bad_settings_name_the_field() {
    let sensors = SuitePreset::Paper.sensors();
    let cases = [
        (
            EstimatorSettings {
                disturbance: None,
                ..settings()
            },
            0.001,
            "disturbance",
        ),
        (
            EstimatorSettings {
                jerk_noise: f64::NAN,
                ..settings()
            },
            0.001,
            "jerk_noise",
        ),
        (settings(), 0.0, "dt"),
    ];
    for (s, dt, field) in cases {
        let e = SuiteSetup::new(paper(), &s, &sensors, dt, State::zeros()).unwrap_err();
        assert!(
            matches!(&e, EstimateError::Setting(s) if s.field == field),
            "{e:?}"
        );
    }
}

/// Consistency at rest on the paper preset (20 runs of 10 s, each its own
/// sensor noise and drawn gyro bias; the filter starts at the truth): the
/// run-averaged NEES of the 15 rigid and bias states and the NIS of the
/// position fixes against the two-sided 95 % χ² bands of the average of 20
/// (NEES mean 14.6, inside [12.7, 17.5] at 80 % of the instants; NIS mean
/// 3.25, inside [2.02, 4.17] at 91 % of the fixes).
#[test]
fn nees_and_nis_at_rest() {
    let m = paper();
    let v = m.vehicle;
    let dt = 0.001;
    let suite = SensorSuite::default();
    let mut truth = State::zeros();
    truth[2] = 1.0;
    let rigid = rigid_from_paper(&truth);
    let hover = Wrench {
        thrust: v.mass * v.gravity,
        torque: Vector3::zeros(),
    };
    // The filter settings of scenarios/compare_rejection.toml but the
    // velocity's process noise, doubled: it must cover the thrust-direction
    // coupling of a tilt error, which the chains leave out (with 0.01 the
    // NEES averages 24.7, with 0.05 9.6).
    let est = EstimatorSettings {
        process_noise: crate::estimate::StateGroups {
            position: 0.001,
            attitude: 0.001,
            velocity: 0.02,
            rates: 0.1,
        },
        initial_std: crate::estimate::StateGroups {
            position: 0.01,
            attitude: 0.005,
            velocity: 0.02,
            rates: 0.01,
        },
        disturbance: Some(DisturbanceStates {
            force_noise: 1.0,
            torque_noise: 0.1,
            force_initial_std: 10.0,
            torque_initial_std: 1.0,
            correlation_time: None,
        }),
        ..settings()
    };
    let (mut nees, mut nis) = (Vec::new(), Vec::new());
    for seed in 0..20 {
        let mut sensors = SuiteSensors::new(&suite, dt, v.gravity, seed).unwrap();
        let mut f = SuiteDkf::new(&SuiteSetup::new(m, &est, &suite.resolve(), dt, truth).unwrap());
        let (mut e, mut n) = (Vec::new(), Vec::new());
        for k in 0..10_000 {
            let readings = sensors.sample(&rigid);
            f.correct_all(&readings).unwrap();
            if readings
                .iter()
                .any(|r| matches!(r, Reading::Position { .. }))
            {
                n.push(f.nis_position());
            }
            if k % 10 == 0 {
                e.push(f.nees(&truth, &sensors.gyro_bias()).unwrap());
            }
            f.predict(&hover).unwrap();
        }
        nees.push(e);
        nis.push(n);
    }
    for (name, dim, inside, series) in [
        ("NEES", 15.0, 0.75, &nees),
        ("NIS position", 3.0, 0.85, &nis),
    ] {
        crate::estimate::tests::assert_in_band(name, series, dim, inside, 0.1 * dim);
    }
}
