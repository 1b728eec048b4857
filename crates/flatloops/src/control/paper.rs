//! The paper's two-loop controller for the fully actuated model, eqs. (28)–(29)
//! with the errata applied:
//!
//! ```text
//! x*₇,₁₂ = ẋ*₁,₆ − K1 (x₁,₆ − x*₁,₆)
//! u      = g₂⁻¹ [ẋ*₇,₁₂ − f₂ − K2 (x₇,₁₂ − x*₇,₁₂)],   ẋ*₇,₁₂ = ẍ*₁,₆ − K1 (x₇,₁₂ − ẋ*₁,₆)
//! ```
//!
//! It is [`SuccessiveLoops`] instantiated on [`PaperModel`] (two blocks).

use crate::chain::{values, vector_jet, ChainError, ChainOutput, SuccessiveLoops, Taylor};
use crate::quadrotor::paper_form::split;
use crate::quadrotor::{PaperModel, State};
use crate::trajectory::{Attitude, Path, Reference};
use nalgebra::{SVector, Vector6};

/// The setpoint x*₁,₆(t) = [position; attitude] of the paper form.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PaperReference {
    /// Position reference.
    pub path: Path,
    /// Roll, pitch and yaw setpoints (unconstrained in the fully actuated model).
    pub attitude: Attitude,
}

impl PaperReference {
    /// x*₁,₆ with its first two derivatives at `t`, as jets.
    pub fn setpoint(&self, t: f64) -> Setpoint {
        let p = self.path.jet(t);
        let a = self.attitude.jet(t);
        let join = |k: usize| {
            let (pk, ak) = (p.d[k], a.d[k]);
            Vector6::new(pk[0], pk[1], pk[2], ak[0], ak[1], ak[2])
        };
        vector_jet(&[join(0), join(1), join(2)])
    }

    /// The reference state [x*₁,₆; ẋ*₁,₆], from which a zero-error flight starts.
    pub fn state(&self, t: f64) -> State {
        let sp = self.setpoint(t);
        let dx = sp.map(|s| s.derivative(1));
        crate::quadrotor::paper_form::join(&values(&sp), &dx)
    }
}

/// The setpoint x*₁,₆ of the paper form with two derivatives.
pub type Setpoint = SVector<Taylor<3>, 6>;

/// What one evaluation of the paper's controller computed: u, the setpoints
/// x*₁,₆ (the reference) and x*₇,₁₂ (block 1's virtual control) with their
/// derivatives, and the errors e₁, e₂.
pub type PaperOutput = ChainOutput<6, 2>;

/// Successive loops on the paper's model, with the controller's own copy of
/// the vehicle parameters (which may differ from the plant's).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PaperController {
    model: PaperModel,
    loops: SuccessiveLoops<6, 2>,
}

impl PaperController {
    /// A controller using `model` as its model of the plant and gains K1, K2
    /// (diagonals, each entry finite and > 0).
    pub fn new(model: PaperModel, k1: Vector6<f64>, k2: Vector6<f64>) -> Result<Self, ChainError> {
        Ok(Self {
            model,
            loops: SuccessiveLoops::new([k1, k2])?,
        })
    }

    /// The controller's model.
    pub fn model(&self) -> &PaperModel {
        &self.model
    }

    /// The two loops and their gains.
    pub fn loops(&self) -> &SuccessiveLoops<6, 2> {
        &self.loops
    }

    /// The control u = [v1, v2, v3, τφ, τθ, τψ] at state `x` for setpoint `sp`.
    #[inline]
    pub fn control(&self, x: &State, sp: &Setpoint) -> Result<PaperOutput, ChainError> {
        let (x1, x2) = split(x);
        self.loops.control(&self.model, &[x1, x2], sp)
    }
}
