//! Sliding-mode control with a boundary layer on the paper form, and the
//! paper's Remark 1.
//!
//! Per channel, with `e = x₁,₆ − x*₁,₆` and `ė = x₇,₁₂ − ẋ*₁,₆`, the
//! sliding-mode law asks the model's second block for
//!
//! ```text
//! w_smc = ẍ* − λė − K sat(s/Φ),   s = ė + λe
//! ```
//!
//! and successive loops ask it for `w_sl = ẋ₂* − K₂e₂` with `x₂* = ẋ* − K₁e`,
//! `e₂ = x₂ − x₂* = ė + K₁e` and, along the model (block 1 is ẋ₁ = x₂),
//! `ẋ₂* = ẍ* − K₁ė`; so `w_sl = ẍ* − (K₁ + K₂)ė − K₁K₂e`. Inside the layer
//! (|s| ≤ Φ) `w_smc = ẍ* − (λ + K/Φ)ė − (λK/Φ)e`, and the two are the same
//! linear function of (e, ė) for every state if and only if
//!
//! ```text
//! λ + K/Φ = K₁ + K₂  and  λK/Φ = K₁K₂   ⇔   {λ, K/Φ} = {K₁, K₂};
//! ```
//!
//! taking λ = K₁, K = K₂Φ also makes `s = e₂`. Both laws then go through the
//! same inversion `u = ĝ₂⁻¹(w − f̂₂)` (affine in w: `v = w_ξ − A/m`,
//! `τ = M(η)w_η + Cη̇`), so the commands agree to round-off. Outside the
//! layer `u_smc − u_sl = ĝ₂⁻¹(K₂s − K sat(s/Φ))`, i.e. `K₂s − K sign(s)`
//! in the translational channels and `M(η)` times it in the rotational ones.

mod common;

use common::*;
use flatloops::control::{PaperController, PaperSmcController};
use flatloops::quadrotor::paper_form::split;
use flatloops::quadrotor::rotational::inertia_matrix;
use flatloops::quadrotor::{EulerTrig, Input, PaperModel, State};
use flatloops::DragModel;
use nalgebra::{Vector3, Vector6};

const K1: [f64; 6] = [1.0, 1.5, 2.0, 2.5, 3.0, 1.2];
const K2: [f64; 6] = [3.0, 2.0, 4.0, 3.5, 2.5, 5.0];
const H: f64 = 1e-3;

fn model() -> PaperModel {
    PaperModel::new(unequal(), DragModel::Position)
}

/// The plant: the controller's model with Kx, Ky, Kz 40 % higher, so that
/// the errors never vanish.
fn plant() -> PaperModel {
    let mut v = unequal();
    v.kx *= 1.4;
    v.ky *= 1.4;
    v.kz *= 1.4;
    PaperModel::new(v, DragModel::Position)
}

fn loops() -> PaperController {
    PaperController::new(model(), Vector6::from(K1), Vector6::from(K2)).unwrap()
}

/// The sliding-mode controller matched to [`loops`] through Remark 1
/// (λ = K₁, K = K₂Φ) with the boundary layer `phi` on every channel.
fn matched(phi: f64) -> PaperSmcController {
    let k = Vector6::from(K2) * phi;
    PaperSmcController::new(model(), Vector6::from(K1), k, Vector6::repeat(phi)).unwrap()
}

/// An initial error in every state.
fn x0() -> State {
    let mut x = reference().state(0.0);
    x += State::from_fn(|i, _| 0.2 * ((i as f64) * 1.7 + 0.3).sin());
    x
}

/// Flies the plant for `steps` steps under the held law `law`, visiting
/// every (t, x, u).
fn fly(
    steps: usize,
    law: impl Fn(f64, &State) -> Input,
    mut visit: impl FnMut(f64, &State, &Input),
) -> State {
    let p = plant();
    let mut x = x0();
    for i in 0..steps {
        let t = i as f64 * H;
        let u = law(t, &x);
        visit(t, &x, &u);
        x = rk4_step(&|_, y: &State| p.derivative(y, &u).unwrap(), t, &x, H);
    }
    x
}

/// Remark 1's algebra: with a layer wide enough never to be left, the
/// sliding-mode command equals the successive-loops command along the
/// whole flight, to round-off.
#[test]
fn remark_1_inside_the_layer_the_commands_are_equal() {
    let (sl, smc) = (loops(), matched(100.0));
    let mut worst: f64 = 0.0;
    let mut s_max: f64 = 0.0;
    fly(
        10_000,
        |t, x| sl.control(x, &reference().setpoint(t)).unwrap().u,
        |t, x, u| {
            let sp = reference().setpoint(t);
            let o = smc.control(x, &sp).unwrap();
            assert!(!o.outside, "left the layer at t = {t}");
            // s is the second loop's error e₂.
            let e2 = sl.control(x, &sp).unwrap().errors[1];
            assert_close(&e2, &o.s, 1e-12, 1e-13, "s = e2");
            s_max = s_max.max(o.s.amax());
            for i in 0..6 {
                let d = (o.u[i] - u[i]).abs() / (1.0 + u[i].abs());
                worst = worst.max(d);
            }
        },
    );
    println!("Remark 1: max |u_smc - u_sl|/(1 + |u_sl|) = {worst:e} (max |s| = {s_max:.3})");
    assert!(worst < 1e-13, "{worst:e}");
}

/// The same flight with a layer of 0.05: u_smc − u_sl is exactly
/// `ĝ₂⁻¹(K₂s − K sat(s/Φ))` at every state, and the flights themselves
/// differ by what that does.
#[test]
fn remark_1_outside_the_layer_the_difference_is_measured() {
    let phi = 0.05;
    let (sl, smc) = (loops(), matched(phi));
    let (mut worst_formula, mut max_du, mut outside) = (0.0f64, 0.0f64, 0usize);
    let steps = 10_000;
    fly(
        steps,
        |t, x| smc.control(x, &reference().setpoint(t)).unwrap().u,
        |t, x, u| {
            let sp = reference().setpoint(t);
            let o = smc.control(x, &sp).unwrap();
            let u_sl = sl.control(x, &sp).unwrap().u;
            outside += usize::from(o.outside);
            // Δw = K₂s − K sat(s/Φ) per channel.
            let dw = Vector6::from_fn(|i, _| {
                K2[i] * o.s[i] - K2[i] * phi * (o.s[i] / phi).clamp(-1.0, 1.0)
            });
            let (x1, _) = split(x);
            let eta = Vector3::new(x1[3], x1[4], x1[5]);
            let m = inertia_matrix(&unequal(), &EulerTrig::new(&eta));
            let dtau = m * Vector3::new(dw[3], dw[4], dw[5]);
            let du = Vector6::new(dw[0], dw[1], dw[2], dtau[0], dtau[1], dtau[2]);
            let diff = u - u_sl;
            for i in 0..6 {
                worst_formula = worst_formula.max((diff[i] - du[i]).abs() / (1.0 + u_sl[i].abs()));
            }
            max_du = max_du.max(diff.amax());
        },
    );
    assert!(outside > 0, "the layer was never left");
    assert!(worst_formula < 1e-12, "{worst_formula:e}");
    // Tracking of both closed loops over the same flight.
    let rms = |law: &dyn Fn(f64, &State) -> Input| {
        let mut sum = 0.0;
        fly(steps, law, |t, x, _| {
            let r = reference().state(t);
            sum += (x.fixed_rows::<3>(0) - r.fixed_rows::<3>(0)).norm_squared();
        });
        (sum / steps as f64).sqrt()
    };
    let rms_sl = rms(&|t, x| sl.control(x, &reference().setpoint(t)).unwrap().u);
    let rms_smc = rms(&|t, x| smc.control(x, &reference().setpoint(t)).unwrap().u);
    println!(
        "Phi = {phi}: outside the layer {:.1} % of the time, max |u_sl - u_smc| = {max_du:.3}, \
         position RMSE {rms_sl:.4} m (loops) vs {rms_smc:.4} m (sliding mode)",
        100.0 * outside as f64 / steps as f64
    );
    assert!(max_du > 0.1, "{max_du}");
    assert!((rms_smc - rms_sl).abs() > 1e-4, "{rms_sl} {rms_smc}");
}

/// Chattering as Φ → 0: the total variation of the command per second
/// grows as the layer shrinks, at a fixed switching gain, under a 1 kHz
/// held control with a model mismatch; the tracking error shrinks.
#[test]
fn chattering_grows_as_the_layer_shrinks() {
    let k = Vector6::repeat(2.0);
    let steps = 10_000;
    let mut rows = Vec::new();
    for phi in [1.0, 0.1, 0.01, 0.001, 1e-5] {
        let c =
            PaperSmcController::new(model(), Vector6::from(K1), k, Vector6::repeat(phi)).unwrap();
        let (mut tv, mut prev, mut sq, mut n) = (0.0, None::<Input>, 0.0, 0usize);
        fly(
            steps,
            |t, x| c.control(x, &reference().setpoint(t)).unwrap().u,
            |t, x, u| {
                if let Some(p) = prev {
                    tv += (u - p).abs().sum();
                }
                prev = Some(*u);
                if t >= 5.0 {
                    let r = reference().state(t);
                    sq += (x.fixed_rows::<3>(0) - r.fixed_rows::<3>(0)).norm_squared();
                    n += 1;
                }
            },
        );
        let tv_rate = tv / (steps as f64 * H);
        let rms = (sq / n as f64).sqrt();
        println!("Phi = {phi:e}: total variation of u {tv_rate:.2} /s, position RMSE (t >= 5 s) {rms:.2e} m");
        rows.push((tv_rate, rms));
    }
    for w in rows.windows(2) {
        assert!(w[1].0 > w[0].0, "{rows:?}");
    }
    assert!(rows[4].0 > 20.0 * rows[0].0, "{rows:?}");
    assert!(rows[3].1 < rows[0].1, "{rows:?}");
}

#[test]
fn bad_settings_are_refused() {
    let ok = Vector6::repeat(1.0);
    let mut bad = ok;
    bad[4] = 0.0;
    assert!(PaperSmcController::new(model(), ok, ok, bad).is_err());
    assert!(PaperSmcController::new(model(), ok, bad, ok).is_err());
    assert!(PaperSmcController::new(model(), bad, ok, ok).is_err());
}
