use super::*;
use crate::chain::Taylor;
use crate::math::sin_cos;
use crate::quadrotor::attitude::quaternion_zyx;
use crate::trajectory::{EllipseHelix, Jet, Reference};
use core::f64::consts::{FRAC_PI_2, PI};

type J3 = Taylor<3>;

/// Three jets from a value and two derivative vectors.
fn jet3(v: &Vector3<f64>, d1: &Vector3<f64>, d2: &Vector3<f64>) -> Vector3<J3> {
    Vector3::from_fn(|i, _| J3::from_derivatives(&[v[i], d1[i], d2[i]]))
}

/// The stage with m = 1 and g = 0, so that T = z.
fn stage(limits: InversionLimits) -> ThrustInversion {
    ThrustInversion::new(1.0, 0.0, limits, None)
}

fn yaw_jet(v: f64, d1: f64, d2: f64) -> Vector3<J3> {
    Vector3::new(J3::zero(), J3::zero(), J3::from_derivatives(&[v, d1, d2]))
}

fn helix() -> EllipseHelix {
    EllipseHelix {
        center: [0.5, -0.3],
        phase: 0.3,
        ..EllipseHelix::about_origin([3.0, 2.0], 8.0, 0.4, 1.0)
    }
}

fn reference(t: f64) -> FlatReference {
    let (s, c) = sin_cos(0.7 * t);
    FlatReference {
        position: helix().jet(t),
        yaw: [
            0.4 * s + 0.1 * t,
            0.28 * c + 0.1,
            -0.196 * s,
            -0.1372 * c,
            0.09604 * s,
        ],
    }
}

fn lim() -> InversionLimits {
    InversionLimits::new(1.2, 1.0, 1e4, 1e-9)
}

#[test]
fn inversion_reproduces_the_thrust_vector_and_yaw() {
    for (k, &yaw) in [-2.9, -0.4, 0.0, 1.1, 3.0].iter().enumerate() {
        let t = Vector3::new(30.0 * (k as f64 - 2.0), -12.0 + 7.0 * k as f64, 400.0);
        let tj = jet3(&t, &Vector3::zeros(), &Vector3::zeros());
        let (w, eta, report) = stage(lim()).invert(&tj, &yaw_jet(yaw, 0.0, 0.0));
        assert_eq!(report.limited, Limited::default());
        let eta = eta.map(|s| s.value());
        let b3 = crate::quadrotor::rotation(&eta) * Vector3::z();
        let u1 = w[0].value();
        assert!((b3 * u1 - t).norm() < 1e-10 * t.norm());
        assert!((u1 - t.norm()).abs() < 1e-10 * t.norm());
        // The forward map takes U1 and η_d back to T.
        let back = stage(lim()).forward(&nalgebra::SVector::from([u1]), &eta);
        assert!((back - t).norm() < 1e-10 * t.norm());
    }
}

#[test]
fn inversion_derivatives_match_finite_differences() {
    // T(t), ψ(t) smooth; η_d(t) from the inversion vs its jets.
    let tt = |t: f64| {
        let (s, c) = sin_cos(t);
        (
            Vector3::new(80.0 * s, -50.0 * c * c, 400.0 + 30.0 * s * c),
            Vector3::new(80.0 * c, 100.0 * c * s, 30.0 * (c * c - s * s)),
            Vector3::new(-80.0 * s, 100.0 * (c * c - s * s), -120.0 * s * c),
        )
    };
    let at = |t: f64| {
        let (a, b, c) = tt(t);
        let (w, eta, _) =
            stage(lim()).invert(&jet3(&a, &b, &c), &yaw_jet(0.5 * t * t - 0.3, t, 1.0));
        (w[0], eta)
    };
    for &t0 in &[0.1, 0.9, 2.0] {
        let h = 1e-4;
        let (p, z, m) = (at(t0 + h), at(t0), at(t0 - h));
        for i in 0..3 {
            let d1 = (p.1[i].value() - m.1[i].value()) / (2.0 * h);
            let d2 = (p.1[i].value() - 2.0 * z.1[i].value() + m.1[i].value()) / (h * h);
            assert!((z.1[i].derivative(1) - d1).abs() < 1e-7, "η̇[{i}]");
            assert!((z.1[i].derivative(2) - d2).abs() < 1e-5, "η̈[{i}]");
        }
        let d1 = (p.0.value() - m.0.value()) / (2.0 * h);
        assert!((z.0.derivative(1) - d1).abs() < 1e-5);
    }
}

#[test]
fn clamp_rules_are_finite_and_reported() {
    let l = InversionLimits::new(0.5, 10.0, 100.0, 1e-9);
    let cases = [
        (Vector3::new(50.0, 0.0, 20.0), true, false), // too tilted
        (Vector3::new(1.0, 1.0, -30.0), true, true),  // pointing down: b₃·T < min
        (Vector3::new(0.0, 0.0, -30.0), true, true),  // straight down: thrust at min
        (Vector3::new(0.0, 0.0, 0.0), false, true),   // no thrust at all
        (Vector3::new(0.0, 0.0, 500.0), false, true), // too much
        (Vector3::new(f64::NAN, 0.0, 1.0), false, true), // garbage in
    ];
    for (t, tilt, thrust) in cases {
        let tj = jet3(
            &t,
            &Vector3::new(1.0, 2.0, 3.0),
            &Vector3::new(-1.0, 0.5, 2.0),
        );
        let (w, eta, report) = stage(l).invert(&tj, &yaw_jet(0.3, 0.1, 0.0));
        assert_eq!(report.limited.tilt, tilt, "{t:?}");
        assert_eq!(report.limited.thrust, thrust, "{t:?}");
        let u1 = w[0];
        assert!(u1.value() >= 10.0 && u1.value() <= 100.0);
        assert!(eta.iter().chain([&u1]).all(|e| e.is_finite()));
        let tilt_out = report.b3[2].acos();
        assert!(tilt_out <= 0.5 + 1e-12);
    }
}

#[test]
fn on_the_reference_errors_vanish_and_modes_agree() {
    for drag in [DragModel::Position, DragModel::Velocity] {
        let veh = Vehicle {
            ixx: 9.0,
            iyy: 10.6,
            izz: 14.0,
            ..Vehicle::paper()
        };
        let mut s = FlatnessSettings::for_vehicle(&veh);
        let exact = FlatnessController::new(veh, drag, s).unwrap();
        s.derivatives = DerivativeMode::FeedForward;
        let ff = FlatnessController::new(veh, drag, s).unwrap();
        for &t in &[0.0, 1.3, 5.1] {
            let r = reference(t);
            let x = flat_state(&veh, drag, &r);
            let (a, b) = (exact.evaluate(&x, &r), ff.evaluate(&x, &r));
            assert!(!a.singular && a.limited == Limited::default());
            for e in [a.e_position, a.e_velocity, a.e_attitude, a.e_rate] {
                assert!(e.norm() < 1e-9, "{e:?}");
            }
            assert!((a.wrench.thrust - b.wrench.thrust).abs() < 1e-9);
            assert!((a.wrench.torque - b.wrench.torque).norm() < 1e-8);
            // The commanded thrust reproduces the reference acceleration.
            let tr = Translational::new(&veh, drag);
            let acc = x.attitude * Vector3::z() * (a.wrench.thrust / veh.mass)
                - Vector3::new(0.0, 0.0, veh.gravity)
                + tr.drag_acceleration(&x.position, &x.velocity);
            assert!((acc - r.position.d[2]).norm() < 1e-9);
        }
    }
}

#[test]
fn singular_attitude_gives_a_finite_damping_command() {
    let veh = Vehicle::paper();
    let mut ctl =
        FlatnessController::new(veh, DragModel::Velocity, FlatnessSettings::default()).unwrap();
    let x = RigidState {
        position: Vector3::zeros(),
        velocity: Vector3::zeros(),
        attitude: quaternion_zyx(&Vector3::new(0.2, FRAC_PI_2, 0.0)),
        omega: Vector3::new(0.1, -0.2, 0.3),
    };
    let r = FlatReference {
        position: Jet::constant(Vector3::new(0.0, 0.0, 1.0)),
        yaw: [0.0; 5],
    };
    let cmd = ctl.control(0.0, 1e-3, &x, &r);
    assert!(ctl.last().singular);
    assert!(cmd.wrench.thrust.is_finite());
    assert!(cmd.wrench.torque.iter().all(|v| v.is_finite()));
    assert!(cmd.wrench.torque.dot(&x.omega) < 0.0);
}

#[test]
fn euler_and_quaternion_round_trip() {
    let eta = Vector3::new(0.3, -1.1, 2.8);
    let back = euler_zyx(&quaternion_zyx(&eta));
    assert!((back - eta).norm() < 1e-12);
    assert!((wrap_pi(3.0 * PI + 0.1) - (-PI + 0.1)).abs() < 1e-12);
    assert_eq!(wrap_pi(PI), PI);
}

/// Uniform numbers in [−1, 1) from a xorshift generator seeded with `seed`.
fn uniform(mut seed: u64) -> impl FnMut() -> f64 {
    move || {
        seed ^= seed << 13;
        seed ^= seed >> 7;
        seed ^= seed << 17;
        (seed >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
    }
}

#[test]
fn flat_attitude_is_the_rotation_of_the_inversion_angles() {
    // Two paths: the attitude built from b₃ and the yaw, and the ZYX
    // rotation of the inversion's own φ_d, θ_d (eq. 14) with ψ; free,
    // tilted (beyond 89.9 deg: a large horizontal acceleration), upright
    // and degenerate (free fall) thrust directions, both drag models, many
    // yaw angles. flat_state, whose b₃ comes from the inversion on jets,
    // carries the same bits.
    let mut next = uniform(0x9e37_79b9_7f4a_7c15_u64);
    let veh = Vehicle::paper();
    for i in 0..4000 {
        let mut r = reference(0.37 * i as f64);
        for k in 0..5 {
            for j in 0..3 {
                r.position.d[k][j] += 5.0 * next();
            }
        }
        match i % 4 {
            1 => r.position.d[2] = Vector3::new(1e4 * next(), 1e4 * next(), -veh.gravity),
            2 => r.position.d[2] = Vector3::new(0.0, 0.0, -veh.gravity),
            3 => r.position.d[2] = Vector3::new(1e-14, 0.0, -veh.gravity),
            _ => {}
        }
        r.yaw[0] = 4.0 * next();
        r.yaw[1] = next();
        for drag in [DragModel::Position, DragModel::Velocity] {
            let a = flat_attitude(&veh, drag, &r);
            assert_eq!(a, flat_state(&veh, drag, &r).attitude);
            let d = &r.position.d;
            let z = d[2] - Translational::new(&veh, drag).drag_acceleration(&d[0], &d[1]);
            let stage = super::flat_output::unlimited(&veh);
            let eta = stage.invert(&z, &Vector3::new(0.0, 0.0, r.yaw[0])).1;
            let b = quaternion_zyx(&eta);
            let gap = (a.coords - b.coords)
                .norm()
                .min((a.coords + b.coords).norm());
            assert!(gap < 1e-14, "{i} {drag:?}: {a:?} vs {b:?}");
        }
    }
}

/// The integral block at ξ = 0 on the reference: p* = p_r with all its
/// derivatives (the errors and their derivatives along the model's motion
/// vanish), so the three-block chain gives the two-block chain's command,
/// v*, v̇*, v̈*, η_d, η̇_d and η̈_d, to 1e-12 relative; with ξ ≠ 0 the
/// position setpoint moves and the command differs. (Regression: jets of
/// five coefficients once took the wrong coefficient of the rate for the
/// fourth-order state, and v̈* was off by a term ∝ K₀.)
#[test]
fn integral_block_on_the_reference_is_the_plain_law() {
    let veh = Vehicle::paper();
    for drag in [DragModel::Position, DragModel::Velocity] {
        let plain = FlatnessController::new(veh, drag, FlatnessSettings::default()).unwrap();
        let s = FlatnessSettings {
            rejection: Rejection {
                k_integral: [0.5, 0.7, 0.9],
                ..Rejection::OFF
            },
            ..FlatnessSettings::default()
        };
        let mut ctl = FlatnessController::new(veh, drag, s).unwrap();
        for t in [0.0, 1.3, 4.1] {
            let r = reference(t);
            let x = flat_state(&veh, drag, &r);
            let (a, b) = (plain.evaluate(&x, &r), ctl.evaluate(&x, &r));
            for k in 0..3 {
                let d = (a.v[k] - b.v[k]).amax() / (1.0 + a.v[k].amax());
                assert!(d < 1e-12, "v derivative {k} at t = {t}: {d:e}");
                let d = (a.eta_d[k] - b.eta_d[k]).amax() / (1.0 + a.eta_d[k].amax());
                assert!(d < 1e-12, "eta_d derivative {k} at t = {t}: {d:e}");
            }
            assert!((a.wrench.thrust - b.wrench.thrust).abs() < 1e-9);
            assert!((a.wrench.torque - b.wrench.torque).amax() < 1e-9);
        }
        let r = reference(1.0);
        let x = flat_state(&veh, drag, &r);
        ctl.integral = Vector3::new(0.01, -0.02, 0.03);
        let (a, b) = (plain.evaluate(&x, &r), ctl.evaluate(&x, &r));
        assert!((a.v[0] - b.v[0]).amax() > 1e-3);
    }
}

/// ξ integrates the position error over the control period, a call with
/// dt = 0 leaves it, it is clamped to ±integral_limit, and reset clears it.
#[test]
fn integral_state_follows_the_period_rule() {
    let veh = Vehicle::paper();
    let s = FlatnessSettings {
        rejection: Rejection {
            k_integral: [1.0; 3],
            integral_limit: 0.05,
            ..Rejection::OFF
        },
        ..FlatnessSettings::default()
    };
    let mut ctl = FlatnessController::new(veh, DragModel::Velocity, s).unwrap();
    let r = reference(0.0);
    let mut x = flat_state(&veh, DragModel::Velocity, &r);
    x.position += Vector3::new(0.1, -0.2, 0.3);
    ctl.control(0.0, 0.0, &x, &r);
    assert_eq!(ctl.integral(), Vector3::zeros());
    ctl.control(0.0, 0.1, &x, &r);
    assert!((ctl.integral() - Vector3::new(0.01, -0.02, 0.03)).amax() < 1e-15);
    for _ in 0..10 {
        ctl.control(0.0, 0.1, &x, &r);
    }
    assert_eq!(ctl.integral(), Vector3::new(0.05, -0.05, 0.05));
    ctl.reset();
    assert_eq!(ctl.integral(), Vector3::zeros());
}

#[test]
fn flat_output_cone_is_its_angle_with_its_sine_and_cosine() {
    let (t, s, c) = super::flat_output::CONE;
    assert_eq!(t, FRAC_PI_2 * (1.0 - 1.0 / 900.0));
    let (s0, c0) = sin_cos(t);
    assert!(
        (s - s0).abs() <= f64::EPSILON && (c - c0).abs() <= 1e-18,
        "{s} {c} vs {s0} {c0}"
    );
}

#[test]
fn tilt_decision_is_the_angle_of_the_thrust_from_the_vertical() {
    // The stage decides "tilt limited" from T_z ≥ |T| cos(tilt_max); the
    // same decision from the angle itself, atan2(|T_xy|, T_z) > tilt_max,
    // away from the boundary, over directions of every quadrant.
    let (m, g) = (2.0, 9.81);
    let mut next = uniform(0x2545_f491_4f6c_dd1d_u64);
    for tilt_max in [0.2, 0.785, 1.2, 1.5] {
        let stage =
            ThrustInversion::new(m, g, InversionLimits::new(tilt_max, 0.0, 1e9, 1e-9), None);
        for _ in 0..2000 {
            let t = Vector3::new(40.0 * next(), 40.0 * next(), 40.0 * next());
            let angle = (t[0].hypot(t[1])).atan2(t[2]);
            if (angle - tilt_max).abs() < 1e-9 {
                continue;
            }
            let z = t / m - Vector3::new(0.0, 0.0, g);
            let report = stage.invert(&z, &Vector3::zeros()).2;
            assert_eq!(report.limited.tilt, angle > tilt_max, "{t:?} at {tilt_max}");
        }
    }
}
