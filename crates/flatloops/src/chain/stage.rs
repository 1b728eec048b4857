//! An explicit, non-affine inversion stage between two chains.

use super::scalar::Scalar;
use nalgebra::SVector;

/// A stage between an upper chain and a lower one, where the upper chain's
/// last input is not a state of the lower chain but a function of a real
/// input `w ∈ ℝᴾ` and of the lower chain's first state `y`:
/// `z = Φ(w, y)`.
///
/// The quadrotor's thrust inversion (eq. 14) is the example: the velocity
/// block's input is the thrust acceleration `z = (U1/m)·R(η)e₃ − g e₃`, with
/// the real input `w = U1` and the attitude `y = η`. Inverting it gives U1 and
/// the attitude setpoint `(φ_d, θ_d)`, with ψ_d taken from outside.
///
/// Every method is generic over the [`Scalar`], so the chain evaluates them
/// on jets to carry exact time derivatives through the stage.
pub trait Stage<const N: usize, const P: usize> {
    /// What the inversion reports besides its result (limits applied, …).
    type Report: Copy + Default;

    /// The forward map `z = Φ(w, y)`.
    fn forward<S: Scalar>(&self, w: &SVector<S, P>, y: &SVector<S, N>) -> SVector<S, N>;

    /// The inversion: from the upper chain's virtual control `z*` and the
    /// externally given part `free` of the lower chain's setpoint, the real
    /// input `w` and the lower chain's setpoint `y*` with `Φ(w, y*) = z*`
    /// (where no limit applies).
    fn invert<S: Scalar>(
        &self,
        z: &SVector<S, N>,
        free: &SVector<S, N>,
    ) -> (SVector<S, P>, SVector<S, N>, Self::Report);

    /// The real input alone, `w` of [`Stage::invert`]. Override it where `w`
    /// is cheaper than the whole inversion; it must give the same value.
    #[inline]
    fn input<S: Scalar>(&self, z: &SVector<S, N>, free: &SVector<S, N>) -> SVector<S, P> {
        self.invert(z, free).0
    }
}
