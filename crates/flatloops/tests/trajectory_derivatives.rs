//! The analytic derivatives of every reference, orders 1 to 4, against
//! central finite differences of the order below.
//!
//! What goes here: one test per reference type (EllipseHelix, Hover,
//! SmoothStep, Signal, Attitude, Path), checking each derivative `d[k+1]`
//! against a finite difference of `d[k]` for k = 0..3, plus the boundary
//! behaviour of pieces that switch (SmoothStep: continuous value and
//! derivatives at its start and end).
//!
//! The difference is the five-point central one,
//! `(8(f(t+h) − f(t−h)) − (f(t+2h) − f(t−2h)))/12h`, with error
//! ≈ h⁴/30·|f⁽⁵⁾| plus rounding ≈ ε|f|/h; h = 1e-4 keeps both far below the
//! 1e-6 relative tolerance for these signals.

mod common;

use common::*;
use flatloops::trajectory::{
    Attitude, EllipseHelix, Hover, Jet, Path, Reference, Signal, SmoothStep,
};
use nalgebra::{SVector, Vector3};
use proptest::prelude::*;

const H: f64 = 1e-4;

/// Checks orders 1..=4 of `r` at `t` against finite differences.
#[track_caller]
fn check_jet<const D: usize>(r: &impl Reference<D>, t: f64, what: &str) {
    let jet = r.jet(t);
    for k in 0..4 {
        let at = |dt: f64| r.jet(t + dt).d[k];
        let fd: SVector<f64, D> =
            ((at(H) - at(-H)) * 8.0 - (at(2.0 * H) - at(-2.0 * H))) / (12.0 * H);
        let scale = (0..5).map(|j| max_abs(&jet.d[j])).fold(1.0, f64::max);
        assert_close(
            &fd,
            &jet.d[k + 1],
            0.0,
            1e-6 * scale,
            &format!("{what}: order {}", k + 1),
        );
    }
}

/// A scalar signal as a 1-D reference, so [`check_jet`] applies.
struct Scalar(Signal);
impl Reference<1> for Scalar {
    fn jet(&self, t: f64) -> Jet<1> {
        let d = self.0.derivatives(t);
        Jet {
            d: core::array::from_fn(|k| SVector::from([d[k]])),
        }
    }
}

fn helix() -> impl Strategy<Value = EllipseHelix> {
    (
        -5.0..5.0f64,
        -5.0..5.0f64,
        0.0..4.0f64,
        0.0..4.0f64,
        2.0..40.0f64,
        -3.2..3.2f64,
        -1.0..1.0f64,
        0.0..5.0f64,
    )
        .prop_map(
            |(cx, cy, a, b, period, phase, climb_rate, z0)| EllipseHelix {
                center: [cx, cy],
                semi_axes: [a, b],
                period,
                phase,
                climb_rate,
                start_height: z0,
            },
        )
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(32))]

    #[test]
    fn ellipse_helix_derivatives(h in helix(), t in -20.0..60.0f64) {
        check_jet(&h, t, "EllipseHelix");
        // And the shape itself: on the ellipse, climbing at the set rate.
        let p = h.jet(t).d[0];
        let w = core::f64::consts::TAU / h.period;
        let arg = w * t + h.phase;
        let expected = Vector3::new(
            h.center[0] + h.semi_axes[0] * arg.cos(),
            h.center[1] + h.semi_axes[1] * arg.sin(),
            h.start_height + h.climb_rate * t,
        );
        assert_close(&expected, &p, 1e-12, 1e-12, "EllipseHelix position");
        prop_assert_eq!(h.jet(t).d[1][2], h.climb_rate);
    }

    #[test]
    fn sine_derivatives(offset in -2.0..2.0f64, amplitude in -2.0..2.0f64, period in 1.0..20.0f64,
                        phase in -3.2..3.2f64, t in -10.0..30.0f64) {
        let s = Signal::Sine { offset, amplitude, period, phase };
        check_jet(&Scalar(s), t, "Signal::Sine");
        let v = offset + amplitude * (core::f64::consts::TAU * t / period + phase).sin();
        assert_close_f(v, s.derivatives(t)[0], 1e-12, 1e-12, "Signal::Sine value");
    }

    #[test]
    fn ramp_and_constant_derivatives(offset in -2.0..2.0f64, rate in -2.0..2.0f64, t in -10.0..30.0f64) {
        let r = Signal::Ramp { offset, rate };
        check_jet(&Scalar(r), t, "Signal::Ramp");
        prop_assert_eq!(r.derivatives(t), [offset + rate * t, rate, 0.0, 0.0, 0.0]);
        let c = Signal::Constant { value: offset };
        check_jet(&Scalar(c), t, "Signal::Constant");
        prop_assert_eq!(c.derivatives(t), [offset, 0.0, 0.0, 0.0, 0.0]);
    }

    #[test]
    fn smooth_step_derivatives_inside(start in -3.0..3.0f64, duration in 0.5..10.0f64, frac in 0.01..0.99f64) {
        let s = SmoothStep { from: [1.0, -2.0, 0.5], to: [-1.5, 3.0, 2.0], start, duration };
        check_jet(&s, start + frac * duration, "SmoothStep");
        // Monotone between the ends, on the segment from `from` to `to`.
        let p = s.jet(start + frac * duration).d[0];
        let lambda = (p[0] - 1.0) / (-2.5);
        prop_assert!((0.0..=1.0).contains(&lambda));
        let on_line = Vector3::from(s.from) + (Vector3::from(s.to) - Vector3::from(s.from)) * lambda;
        assert_close(&on_line, &p, 1e-12, 1e-12, "SmoothStep stays on the segment");
    }

    #[test]
    fn attitude_jet_stacks_its_signals(t in -5.0..20.0f64) {
        let a = Attitude {
            roll: Signal::Sine { offset: 0.1, amplitude: 0.3, period: 4.0, phase: 0.2 },
            pitch: Signal::Ramp { offset: -0.2, rate: 0.05 },
            yaw: Signal::Sine { offset: 0.0, amplitude: 1.0, period: 9.0, phase: -1.0 },
        };
        check_jet(&a, t, "Attitude");
        let j = a.jet(t);
        for k in 0..5 {
            prop_assert_eq!(j.d[k][0], a.roll.derivatives(t)[k]);
            prop_assert_eq!(j.d[k][1], a.pitch.derivatives(t)[k]);
            prop_assert_eq!(j.d[k][2], a.yaw.derivatives(t)[k]);
        }
    }
}

#[test]
fn smooth_step_ends() {
    let s = SmoothStep {
        from: [1.0, -2.0, 0.5],
        to: [-1.5, 3.0, 2.0],
        start: 2.0,
        duration: 3.0,
    };
    let from = Vector3::from(s.from);
    let to = Vector3::from(s.to);
    let end = s.start + s.duration;
    // Outside the move: at rest, at the ends.
    for t in [-10.0, 0.0, s.start, s.start - 1e-9] {
        let j = s.jet(t);
        assert_eq!(j.d[0], from, "before the move");
        for k in 1..5 {
            assert_eq!(j.d[k], Vector3::zeros(), "before the move, order {k}");
        }
    }
    for t in [end, end + 1e-9, 100.0] {
        let j = s.jet(t);
        assert_close(&to, &j.d[0], 1e-15, 0.0, "after the move");
        for k in 1..5 {
            assert_eq!(j.d[k], Vector3::zeros(), "after the move, order {k}");
        }
    }
    // Continuity across both ends, orders 0..4: just inside tends to the
    // value outside. s(τ) has a 5-fold zero at τ = 0 and at τ = 1, so the
    // k-th derivative at distance ε inside is O(ε^{5−k}).
    for eps in [1e-3, 1e-4] {
        for (edge, outside) in [(s.start, from), (end, to)] {
            let inside = if edge == s.start {
                edge + eps
            } else {
                edge - eps
            };
            let j = s.jet(inside);
            // Twice the leading term of s⁽ᵏ⁾ near an end, 126·5!/(5−k)!·τ^{5−k}
            // with τ = ε/T, plus a rounding floor: the polynomial is summed
            // from terms of size ~10³ that cancel near τ = 1.
            let tol = |k: usize| {
                let fact = [120.0, 24.0, 6.0, 2.0, 1.0][k];
                let lead = 2.0 * 126.0 * 120.0 / fact * (eps / s.duration).powi(5 - k as i32);
                (lead + 1e-12) * (to - from).norm() / s.duration.powi(k as i32)
            };
            assert_close(&outside, &j.d[0], 0.0, tol(0), "value at the edge");
            for k in 1..5 {
                assert!(
                    j.d[k].norm() <= tol(k),
                    "order {k} at ε = {eps} inside the edge {edge}: |d| = {:e} > {:e}",
                    j.d[k].norm(),
                    tol(k)
                );
            }
        }
    }
    // Half way by symmetry, with the peak velocity of the 9th-degree profile,
    // s'(½) = 630·(½)⁴·(½)⁴ = 630/256.
    let mid = s.jet(s.start + 0.5 * s.duration);
    assert_close(&((from + to) * 0.5), &mid.d[0], 1e-14, 1e-14, "midpoint");
    assert_close(
        &((to - from) * (630.0 / 256.0 / s.duration)),
        &mid.d[1],
        1e-13,
        1e-14,
        "peak velocity",
    );
}

/// A helix of unequal semi-axes, off the origin, climbing.
const HELIX: EllipseHelix = EllipseHelix {
    center: [0.0, 1.0],
    phase: 0.5,
    ..EllipseHelix::about_origin([2.0, 3.0], 10.0, 0.3, 1.0)
};

#[test]
fn hover_and_path_dispatch() {
    let hover = Hover {
        position: [1.0, 2.0, 3.0],
    };
    let j = hover.jet(7.0);
    assert_eq!(j, Jet::constant(Vector3::new(1.0, 2.0, 3.0)));
    let helix = HELIX;
    let step = SmoothStep {
        from: [0.0; 3],
        to: [1.0; 3],
        start: 1.0,
        duration: 2.0,
    };
    for t in [0.0, 1.7, 2.9, 12.0] {
        assert_eq!(Path::Hover(hover).jet(t), hover.jet(t));
        assert_eq!(Path::Helix(helix).jet(t), helix.jet(t));
        assert_eq!(Path::Step(step).jet(t), step.jet(t));
        check_jet(&Path::Helix(helix), t, "Path::Helix");
    }
}

#[test]
fn bad_reference_parameters_are_named() {
    let helix = HELIX;
    assert_eq!(Path::Helix(helix).check(), Ok(()));
    let bad = EllipseHelix {
        period: 0.0,
        ..helix
    };
    assert_eq!(Path::Helix(bad).check(), Err(("period", 0.0)));
    let bad = EllipseHelix {
        semi_axes: [-1.0, 1.0],
        ..helix
    };
    assert_eq!(Path::Helix(bad).check(), Err(("semi_axes[0]", -1.0)));
    let step = SmoothStep {
        from: [0.0; 3],
        to: [1.0; 3],
        start: 0.0,
        duration: -1.0,
    };
    assert_eq!(Path::Step(step).check(), Err(("duration", -1.0)));
    let sine = Signal::Sine {
        offset: 0.0,
        amplitude: 1.0,
        period: 0.0,
        phase: 0.0,
    };
    assert_eq!(sine.check(), Err(("period", 0.0)));
    assert!(Signal::Ramp {
        offset: f64::NAN,
        rate: 0.0
    }
    .check()
    .is_err());
}
