//! Flatness-based control in successive loops, written once for any number
//! of blocks.
//!
//! A system in strict-feedback (triangular) form with B blocks of dimension
//! N ([`Blocks`]; blocks numbered from 0 here, from 1 in the paper),
//!
//! ```text
//! ẋᵢ      = fᵢ(x₀ … xᵢ) + gᵢ(x₀ … xᵢ) · xᵢ₊₁        i < B−1
//! ẋ_{B−1} = f_{B−1}(x₀ … x_{B−1}) + g_{B−1}(·) · u
//! ```
//!
//! is controlled by inverting each block in turn. With the reference x₀*(t)
//! and positive diagonal gains Kᵢ, block i's virtual control
//!
//! ```text
//! xᵢ₊₁* = gᵢ⁻¹ [ẋᵢ* − fᵢ − Kᵢ(xᵢ − xᵢ*)]          (paper eqs. 28–29, corrected)
//! ```
//!
//! is the setpoint of block i + 1, and u comes out of the last block. Block
//! i + 1 needs ẋᵢ₊₁*, block i + 2 needs ẍᵢ₊₁*, and so on: every virtual control
//! is needed with B − 1 − i exact time derivatives. They are computed, not
//! derived by hand: fᵢ and gᵢ are written once, generic over a [`Scalar`],
//! and evaluated on [`Taylor`] jets of the states along the model's own
//! motion (forward-mode Taylor arithmetic; no numerical difference). With an
//! exact model the errors eᵢ = xᵢ − xᵢ* then obey the cascade
//!
//! ```text
//! ėᵢ = −Kᵢeᵢ + gᵢeᵢ₊₁,     ė_{B−1} = −K_{B−1} e_{B−1}
//! ```
//!
//! which converges for any positive gains (ERRATA, eq. 30); the tests of
//! every instance check their simulated errors against its closed form.
//!
//! Each block has one inversion hook, [`Blocks::invert`], whose default is
//! the generic solve and which an instance overrides where the structure
//! gives a cheaper exact form. Where a block's input is not the next block's
//! state but a non-affine function of a real input and of it (the
//! quadrotor's thrust acceleration), an explicit [`Stage`] sits between two
//! chains: [`SuccessiveLoops::through_stage`] carries the derivatives through
//! it.
//!
//! # Example
//!
//! A chain of four integrators, ẋ₀ = x₁, ẋ₁ = x₂, ẋ₂ = x₃, ẋ₃ = u, tracking
//! x₀* = sin t. Only f and g are written; the chain gives u, and a few lines
//! of RK4 fly it from an initial error.
//!
//! ```
//! use flatloops::chain::{vector_jet, Blocks, Gain, Scalar, SuccessiveLoops};
//! use nalgebra::SVector;
//!
//! struct Integrators;
//! impl Blocks<1, 4> for Integrators {
//!     fn drift<S: Scalar>(&self, _: usize, _: &[SVector<S, 1>]) -> SVector<S, 1> {
//!         SVector::zeros()
//!     }
//!     fn gain<S: Scalar>(&self, _: usize, _: &[SVector<S, 1>]) -> Gain<S, 1> {
//!         Gain::Identity
//!     }
//! }
//!
//! let ctl = SuccessiveLoops::new([SVector::from([2.0]); 4]).unwrap();
//! // x₀* = sin t and its first four derivatives.
//! let reference = |t: f64| {
//!     let (s, c) = t.sin_cos();
//!     vector_jet::<1, 5>(&[[s], [c], [-s], [-c], [s]].map(SVector::from))
//! };
//! // ẋ = (x₁, x₂, x₃, u(t, x)), the control evaluated at every RK4 stage.
//! let rate = |t: f64, x: &[f64; 4]| {
//!     let u = ctl.control(&Integrators, &x.map(|v| SVector::from([v])), &reference(t));
//!     [x[1], x[2], x[3], u.unwrap().u[0]]
//! };
//! let (mut t, dt, mut x) = (0.0, 1e-3, [0.5, 0.0, 0.0, 0.0]); // x₀*(0) = 0
//! let add = |x: &[f64; 4], k: &[f64; 4], h: f64| core::array::from_fn(|i| x[i] + h * k[i]);
//! while t < 12.0 - 1e-9 {
//!     let k1 = rate(t, &x);
//!     let k2 = rate(t + dt / 2.0, &add(&x, &k1, dt / 2.0));
//!     let k3 = rate(t + dt / 2.0, &add(&x, &k2, dt / 2.0));
//!     let k4 = rate(t + dt, &add(&x, &k3, dt));
//!     x = core::array::from_fn(|i| x[i] + dt / 6.0 * (k1[i] + 2.0 * (k2[i] + k3[i]) + k4[i]));
//!     t += dt;
//! }
//! // Every block's error has decayed from its start (0.5 in x₀, −2 in x₂:
//! // the virtual controls see the initial error) at the cascade's rate.
//! let out = ctl.control(&Integrators, &x.map(|v| SVector::from([v])), &reference(t)).unwrap();
//! assert!((x[0] - t.sin()).abs() < 1e-6);
//! assert!(out.errors.iter().all(|e| e.norm() < 1e-6));
//! ```

mod blocks;
mod gain;
mod loops;
mod scalar;
mod stage;
mod taylor;

pub use blocks::{block_rate, generic_inverse, Blocks};
pub use gain::{solve, Gain};
pub use loops::{
    derivatives, values, vector_jet, ChainError, ChainOutput, SuccessiveLoops, UpperOutput,
};
pub use scalar::Scalar;
pub use stage::Stage;
pub use taylor::Taylor;
