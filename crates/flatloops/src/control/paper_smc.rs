//! Sliding-mode control with a boundary layer on the paper's fully actuated
//! model (eq. 19), per channel, the controller of Remark 1:
//!
//! ```text
//! e = x₁,₆ − x*₁,₆,   ė = x₇,₁₂ − ẋ*₁,₆,   s = ė + λ∘e
//! u = ĝ₂⁻¹ [ẍ*₁,₆ − f̂₂ − λ∘ė − K∘sat(s/Φ)]
//! ```
//!
//! with the controller's own model (f̂₂, ĝ₂ of [`PaperModel`], inverted by its
//! exact hook, `v = w_ξ − A/m`, `τ = M w_η + C η̇`). With λ = K₁ and K/Φ = K₂
//! it is [`PaperController`](super::PaperController) wherever no channel
//! leaves its layer (see [`smc`](super::smc) for the algebra).

use super::smc::sliding;
use crate::chain::{Blocks, ChainError, Scalar};
use crate::control::paper::Setpoint;
use crate::quadrotor::paper_form::split;
use crate::quadrotor::{Input, PaperModel, State};
use nalgebra::Vector6;

/// What one evaluation of [`PaperSmcController`] computed.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PaperSmcOutput {
    /// u = [v1, v2, v3, τφ, τθ, τψ].
    pub u: Input,
    /// The surface s = ė + λ∘e.
    pub s: Vector6<f64>,
    /// e = x₁,₆ − x*₁,₆.
    pub e: Vector6<f64>,
    /// Whether any channel was outside its layer (|s| > Φ).
    pub outside: bool,
}

/// The boundary-layer sliding-mode controller of the paper form (module doc).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PaperSmcController {
    model: PaperModel,
    lambda: Vector6<f64>,
    k: Vector6<f64>,
    phi: Vector6<f64>,
}

impl PaperSmcController {
    /// A controller with `model` as its model of the plant, surface slopes
    /// λ \[1/s\], switching gains K (in the units of ẍ) and layers Φ (in the
    /// units of ẋ), per channel; each entry finite and > 0 (else the error
    /// names the vector, 1 for λ, 2 for K, 3 for Φ, and the entry).
    pub fn new(
        model: PaperModel,
        lambda: Vector6<f64>,
        k: Vector6<f64>,
        phi: Vector6<f64>,
    ) -> Result<Self, ChainError> {
        for (block, v) in [lambda, k, phi].iter().enumerate() {
            if let Some(index) = v.iter().position(|&c| !(c.is_finite() && c > 0.0)) {
                return Err(ChainError::BadGain {
                    block: block as u8 + 1,
                    index,
                });
            }
        }
        Ok(Self {
            model,
            lambda,
            k,
            phi,
        })
    }

    /// The controller's model.
    pub fn model(&self) -> &PaperModel {
        &self.model
    }

    /// The control at state `x` for the setpoint `sp` (x*₁,₆ with two
    /// derivatives); `Err` where the model's M(η) is singular.
    #[inline]
    pub fn control(&self, x: &State, sp: &Setpoint) -> Result<PaperSmcOutput, ChainError> {
        let (x1, x2) = split(x);
        let r = sp.map(|c| c.value());
        let r_dot = sp.map(|c| c.derivative(1));
        let r_ddot = sp.map(|c| c.derivative(2));
        let e = x1 - r;
        let (w, s, outside) = sliding(&e, &(x2 - r_dot), &self.lambda, &self.k, &self.phi);
        let u = self
            .model
            .invert(1, &[x1, x2], &(r_ddot + w))
            .ok_or(ChainError::Singular { block: 2 })?;
        Ok(PaperSmcOutput { u, s, e, outside })
    }
}
