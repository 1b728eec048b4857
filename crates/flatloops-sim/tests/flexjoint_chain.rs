//! The flexible-joint arm flown by the simulator's chain loop (continuous
//! control, RK4 at h = 1 ms) follows the closed form of the error cascade
//! `ė₃ = −K₃e₃`, `ė₂ = −K₂e₂ + e₃`, `ė₁ = −K₁e₁ + g₁e₂`, `ė₀ = −K₀e₀ + e₁`.
//!
//! For one link g₁ = k/D is a constant and every block error is a sum of
//! exponentials; for two links g₁ = D(q₁)⁻¹K varies, so only e₂ and e₃ are
//! checked against their closed form. At this step RK4's global error on
//! rates of at most 8/s is of order (8h)⁴ ≈ 4e-9 relative; the errors start
//! at 0.1, so 1e-8 absolute is what the integrator allows, and a term of the
//! cascade left out would miss it by orders of magnitude.

use flatloops::chain::SuccessiveLoops;
use flatloops::flexjoint::{FlexibleJoint, TWO_LINK_REFERENCE};
use flatloops::trajectory::Signal;
use flatloops_sim::chain::ChainSample;
use flatloops_sim::flexjoint::fly_flexible_joint;
use flatloops_sim::simulate::{Clock, ControlMode};
use nalgebra::{SVector, Vector1, Vector2};

const TOL: f64 = 1e-8;

/// `ė = −k e + g·next(t)`, `next` a sum of exponentials Σ c·e^{−λt} given as
/// (λ, c) with every λ ≠ k: the solution as (λ, c) terms.
fn driven(k: f64, e0: f64, g: f64, next: &[(f64, f64)]) -> Vec<(f64, f64)> {
    let forced: Vec<(f64, f64)> = next.iter().map(|&(l, c)| (l, g * c / (k - l))).collect();
    let free = e0 - forced.iter().map(|t| t.1).sum::<f64>();
    std::iter::once((k, free)).chain(forced).collect()
}

fn at(terms: &[(f64, f64)], t: f64) -> f64 {
    terms.iter().map(|&(l, c)| c * (-l * t).exp()).sum()
}

fn clock(secs: f64) -> Clock {
    Clock {
        steps: (secs / 1e-3_f64).round() as usize,
        step: 1e-3,
        control: ControlMode::Continuous,
        steps_per_update: 1,
    }
}

#[test]
fn one_link_block_errors_follow_the_closed_form() {
    let arm = FlexibleJoint::single_link();
    let k = [2.0, 3.5, 5.0, 7.0];
    let ctl = SuccessiveLoops::new(k.map(Vector1::new)).unwrap();
    let reference = [Signal::Sine {
        offset: -1.0,
        amplitude: 0.3,
        period: 2.5,
        phase: 0.4,
    }];
    let e0 = [0.1, -0.2, 0.05, 0.3];
    let g1 = arm.stiffness[0] / arm.links.joint_inertia();
    let e3 = driven(k[3], e0[3], 1.0, &[]);
    let e2 = driven(k[2], e0[2], 1.0, &e3);
    let e1 = driven(k[1], e0[1], g1, &e2);
    let e_0 = driven(k[0], e0[0], 1.0, &e1);
    let closed = [e_0, e1, e2, e3];
    let mut worst = 0.0f64;
    let mut samples = 0;
    let outcome = fly_flexible_joint::<_, 1, 4>(
        &arm,
        &ctl,
        &reference,
        &e0.map(Vector1::new),
        &clock(6.0),
        1,
        |s: &ChainSample<1, 4>| {
            samples += 1;
            for (b, terms) in closed.iter().enumerate() {
                worst = worst.max((s.errors[b][0] - at(terms, s.t)).abs());
                // The logged setpoints are the ones the errors are taken from.
                assert_eq!(s.x[b] - s.setpoints[b], s.errors[b]);
            }
        },
    )
    .unwrap();
    assert!(outcome.is_completed());
    assert_eq!(samples, 6001);
    assert!(worst < TOL, "deviation from the closed form {worst:e}");
}

#[test]
fn two_link_motor_errors_follow_the_closed_form_and_tracking_converges() {
    let arm = FlexibleJoint::two_link();
    let k = [
        Vector2::new(3.0, 2.5),
        Vector2::new(4.0, 4.5),
        Vector2::new(6.0, 5.5),
        Vector2::new(8.0, 7.5),
    ];
    let ctl = SuccessiveLoops::new(k).unwrap();
    let reference = TWO_LINK_REFERENCE;
    let e0: [SVector<f64, 2>; 4] = [
        Vector2::new(0.1, -0.1),
        Vector2::new(0.0, 0.2),
        Vector2::new(-0.05, 0.05),
        Vector2::new(0.3, -0.2),
    ];
    let closed: Vec<[Vec<(f64, f64)>; 2]> = (0..2)
        .map(|j| {
            let e3 = driven(k[3][j], e0[3][j], 1.0, &[]);
            let e2 = driven(k[2][j], e0[2][j], 1.0, &e3);
            [e2, e3]
        })
        .collect();
    let mut worst = 0.0f64;
    let mut last = None;
    let outcome = fly_flexible_joint::<_, 2, 8>(
        &arm,
        &ctl,
        &reference,
        &e0,
        &clock(8.0),
        10,
        |s: &ChainSample<2, 4>| {
            for (j, c) in closed.iter().enumerate() {
                for (b, terms) in [2, 3].into_iter().zip(c) {
                    worst = worst.max((s.errors[b][j] - at(terms, s.t)).abs());
                }
            }
            last = Some(*s);
        },
    )
    .unwrap();
    assert!(outcome.is_completed());
    assert!(worst < TOL, "deviation from the closed form {worst:e}");
    let last = last.unwrap();
    assert_eq!(last.t, 8.0);
    assert!(
        last.errors.iter().all(|e| e.amax() < 1e-6),
        "{:?}",
        last.errors
    );
}
