//! The successive-loops law for B blocks, with exact derivatives of every
//! virtual control from Taylor jets.

use super::blocks::{block_rate, Blocks};
use super::scalar::Scalar;
use super::taylor::Taylor;
use nalgebra::SVector;

/// Why a control step could not be computed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
pub enum ChainError {
    /// A gain was not a finite positive number.
    #[error("gain K{block}[{index}] must be finite and > 0")]
    BadGain {
        /// The block, numbered from 1 as in the paper.
        block: u8,
        /// Index on the diagonal.
        index: usize,
    },
    /// A block's input matrix could not be inverted at the current state.
    #[error("input matrix g{block} is singular at this state")]
    Singular {
        /// The block, numbered from 1 as in the paper.
        block: u8,
    },
}

/// A vector of jets from the value and time derivatives `d[k]` of each
/// component (missing derivatives are zero).
#[inline]
pub fn vector_jet<const N: usize, const L: usize>(d: &[SVector<f64, N>]) -> SVector<Taylor<L>, N> {
    SVector::from_fn(|i, _| {
        let mut c = [0.0; L];
        for k in 0..L.min(d.len()) {
            c[k] = d[k][i];
        }
        Taylor::from_derivatives(&c)
    })
}

/// The values of a vector of jets.
#[inline]
pub fn values<S: Scalar, const N: usize>(v: &SVector<S, N>) -> SVector<f64, N> {
    v.map(|s| s.value())
}

/// The k-th time derivative of a vector of jets.
#[inline]
pub fn derivatives<const N: usize, const L: usize>(
    v: &SVector<Taylor<L>, N>,
    k: usize,
) -> SVector<f64, N> {
    v.map(|s| s.derivative(k))
}

/// The time derivative of a vector of jets (its last coefficient unknown,
/// set to zero).
#[inline]
fn rate_of<const N: usize, const L: usize>(v: &SVector<Taylor<L>, N>) -> SVector<Taylor<L>, N> {
    v.map(|s| s.dot())
}

/// Everything one step of the successive loops computed.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ChainOutput<const N: usize, const B: usize> {
    /// The real input u of the last block.
    pub u: SVector<f64, N>,
    /// `setpoints[i]` = xᵢ*, block i's setpoint with its time derivatives up
    /// to the order the blocks after it need: `setpoints[0]` is the
    /// reference, `setpoints[i + 1]` block i's virtual control.
    pub setpoints: [SVector<Taylor<B>, N>; B],
    /// `errors[i]` = eᵢ = xᵢ − xᵢ*.
    pub errors: [SVector<f64, N>; B],
}

impl<const N: usize, const B: usize> ChainOutput<N, B> {
    /// The value of block i's setpoint xᵢ*.
    #[inline]
    pub fn setpoint(&self, i: usize) -> SVector<f64, N> {
        values(&self.setpoints[i])
    }
    /// The k-th time derivative of block i's setpoint, exact for
    /// k ≤ [`ChainOutput::exact_order`]`(i)` and zero beyond it.
    #[inline]
    pub fn setpoint_derivative(&self, i: usize, k: usize) -> SVector<f64, N> {
        derivatives(&self.setpoints[i], k)
    }

    /// The highest order to which block i's setpoint is carried exactly:
    /// B − 1 for the reference (as far as the jets reach), B − i for block
    /// i's virtual control xᵢ* (i ≥ 1) — what the blocks after it need.
    #[inline]
    pub const fn exact_order(i: usize) -> usize {
        if i == 0 {
            B - 1
        } else {
            B - i
        }
    }
}

/// The virtual control of the last block of a chain that feeds an explicit
/// stage, with the upper chain's setpoints and errors.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct UpperOutput<const N: usize, const B: usize, const L: usize> {
    /// The last block's virtual control with its derivatives.
    pub virtual_input: SVector<Taylor<L>, N>,
    /// `setpoints[i]` = xᵢ* (see [`ChainOutput::setpoints`]).
    pub setpoints: [SVector<Taylor<L>, N>; B],
    /// `errors[i]` = xᵢ − xᵢ*.
    pub errors: [SVector<f64, N>; B],
}

/// The successive-loops controller of a B-block chain with positive
/// diagonal gains K₀ … K_{B−1} (see the [module documentation](super)).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SuccessiveLoops<const N: usize, const B: usize> {
    k: [SVector<f64, N>; B],
}

impl<const N: usize, const B: usize> SuccessiveLoops<N, B> {
    /// Builds the controller from the diagonals of the gains, each of which
    /// must be finite and strictly positive.
    pub fn new(k: [SVector<f64, N>; B]) -> Result<Self, ChainError> {
        for (block, ki) in k.iter().enumerate() {
            if let Some(index) = ki.iter().position(|&v| !(v.is_finite() && v > 0.0)) {
                return Err(ChainError::BadGain {
                    block: block as u8 + 1,
                    index,
                });
            }
        }
        Ok(Self { k })
    }

    /// The gains' diagonals.
    #[inline]
    pub fn gains(&self) -> &[SVector<f64, N>; B] {
        &self.k
    }

    /// The diagonal of block i's feedback gain Kᵢ (blocks numbered from 0;
    /// not the input matrix gᵢ of [`Blocks::gain`]).
    #[inline]
    pub fn gain(&self, i: usize) -> &SVector<f64, N> {
        &self.k[i]
    }

    /// One evaluation of the law at state `x` (`x[i]` = block i's state) for
    /// the reference `reference` = x₀* with at least B derivatives
    /// (`R ≥ B + 1` coefficients).
    ///
    /// xᵢ₊₁* = gᵢ⁻¹[ẋᵢ* − fᵢ − Kᵢ(xᵢ − xᵢ*)] for every block; the time
    /// derivatives of each xᵢ₊₁* come from evaluating the same expression on
    /// Taylor jets of the states along the model's motion, and u comes out
    /// of the last block's inversion on values.
    pub fn control<Sys, const R: usize>(
        &self,
        sys: &Sys,
        x: &[SVector<f64, N>; B],
        reference: &SVector<Taylor<R>, N>,
    ) -> Result<ChainOutput<N, B>, ChainError>
    where
        Sys: Blocks<N, B> + ?Sized,
    {
        const { assert!(R > B, "the reference needs B derivatives") };
        // xᵢ is needed to order B−1−i.
        let mut xs: [SVector<Taylor<B>, N>; B] =
            core::array::from_fn(|i| x[i].map(Taylor::constant));
        let mut known = [0usize; B];
        let target: [usize; B] = core::array::from_fn(|i| B - 1 - i);
        fill_states(sys, &mut xs, &mut known, &target, None);

        let r: SVector<Taylor<B>, N> = reference.map(|s| s.resize());
        let r_dot: SVector<Taylor<B>, N> = reference.map(|s| s.dot().resize());
        let mut setpoints = [r; B];
        let mut errors = [SVector::<f64, N>::zeros(); B];
        let mut unused = SVector::zeros();
        virtual_controls::<Sys, N, B, B, B>(
            &self.k,
            sys,
            &xs,
            &known,
            &r,
            &r_dot,
            B - 1,
            true,
            &mut setpoints,
            &mut errors,
            &mut unused,
        )?;
        let last = B - 1;
        let rate = if last == 0 {
            r_dot
        } else {
            rate_of(&setpoints[last])
        };
        let e = x[last] - values(&setpoints[last]);
        errors[last] = e;
        let w = values(&rate) - e.component_mul(&self.k[last]);
        let u = sys
            .invert(last, &x[..], &w)
            .ok_or(ChainError::Singular { block: B as u8 })?;
        Ok(ChainOutput {
            u,
            setpoints,
            errors,
        })
    }

    /// The upper part of a chain whose last block's input goes through an
    /// explicit stage (see [`Stage`](super::Stage)): the virtual control of
    /// the last block, `z* = g⁻¹[ż_ref − f − K e]`, with its first `L − B`
    /// derivatives, exact along the motion in which the stage turns z* into
    /// its real input and the next chain's state `y` carries it.
    ///
    /// `y` is the next chain's first state with its derivatives along the
    /// motion up to order `L − B − 1`; `free` is the part of the next
    /// chain's setpoint the stage takes from outside (the yaw).
    pub fn through_stage<Sys, St, const P: usize, const L: usize, const R: usize>(
        &self,
        sys: &Sys,
        stage: &St,
        x: &[SVector<f64, N>; B],
        y: &SVector<Taylor<L>, N>,
        free: &SVector<Taylor<L>, N>,
        reference: &SVector<Taylor<R>, N>,
    ) -> Result<UpperOutput<N, B, L>, ChainError>
    where
        Sys: Blocks<N, B> + ?Sized,
        St: super::Stage<N, P> + ?Sized,
    {
        const { assert!(R > L && L > B, "reference and jets too short") };
        let orders = L - B; // z* is needed to this order
        let mut xs: [SVector<Taylor<L>, N>; B] =
            core::array::from_fn(|i| x[i].map(Taylor::constant));
        let mut known = [0usize; B];
        let r: SVector<Taylor<L>, N> = reference.map(|s| s.resize());
        let r_dot: SVector<Taylor<L>, N> = reference.map(|s| s.dot().resize());
        let mut z = SVector::<Taylor<L>, N>::zeros();
        let mut out = UpperOutput {
            virtual_input: SVector::zeros(),
            setpoints: [r; B],
            errors: [SVector::zeros(); B],
        };
        // Order by order: z* to order k needs the states to order k + B−1−i,
        // i.e. z (the stage's output along the motion) to order k − 1, which
        // needs the stage's input, that is z*, to order k − 1.
        for k in 0..=orders {
            let target: [usize; B] = core::array::from_fn(|i| k + B - 1 - i);
            fill_states(sys, &mut xs, &mut known, &target, Some(&z));
            // At step k the jets need k + B coefficients; earlier passes
            // only hand z* to the stage.
            let fin = k == orders;
            let (k_, sys_, xs_, kn, r_, rd) = (&self.k, sys, &xs, &known, &r, &r_dot);
            let (sp, er, vi) = (&mut out.setpoints, &mut out.errors, &mut out.virtual_input);
            match k + B {
                2 => virtual_controls::<Sys, N, B, 2, L>(
                    k_, sys_, xs_, kn, r_, rd, B, fin, sp, er, vi,
                ),
                3 => virtual_controls::<Sys, N, B, 3, L>(
                    k_, sys_, xs_, kn, r_, rd, B, fin, sp, er, vi,
                ),
                4 => virtual_controls::<Sys, N, B, 4, L>(
                    k_, sys_, xs_, kn, r_, rd, B, fin, sp, er, vi,
                ),
                _ => virtual_controls::<Sys, N, B, L, L>(
                    k_, sys_, xs_, kn, r_, rd, B, fin, sp, er, vi,
                ),
            }?;
            if k < orders {
                // z to order k: jets of k + 1 coefficients suffice.
                z = match k {
                    0 => stage_output::<St, N, P, 1, L>(stage, &out.virtual_input, free, y),
                    1 => stage_output::<St, N, P, 2, L>(stage, &out.virtual_input, free, y),
                    2 => stage_output::<St, N, P, 3, L>(stage, &out.virtual_input, free, y),
                    _ => stage_output::<St, N, P, L, L>(stage, &out.virtual_input, free, y),
                };
            }
        }
        Ok(out)
    }
}

/// Fills the Taylor coefficients of the states along the model's motion:
/// coefficient m of xᵢ is coefficient m − 1 of ẋᵢ = fᵢ + gᵢ xᵢ₊₁ over m,
/// up to order `target[i]`; `tail` is the last block's input where it is
/// known (through a stage), to order `target[B−1] − 1`.
fn fill_states<Sys, const N: usize, const B: usize, const L: usize>(
    sys: &Sys,
    xs: &mut [SVector<Taylor<L>, N>; B],
    known: &mut [usize; B],
    target: &[usize; B],
    tail: Option<&SVector<Taylor<L>, N>>,
) where
    Sys: Blocks<N, B> + ?Sized,
{
    let top = target.iter().copied().max().unwrap_or(0).min(L - 1);
    for m in 1..=top {
        for i in 0..B {
            if known[i] >= m || target[i] < m {
                continue;
            }
            let next = match (i + 1 < B, tail) {
                (true, _) => xs[i + 1],
                (false, Some(z)) => *z,
                (false, None) => continue,
            };
            // Coefficient m − 1 of the rate needs jets of m coefficients.
            let rate = match m {
                1 => rate_coefficient::<Sys, N, B, 1, L>(sys, i, xs, &next),
                2 => rate_coefficient::<Sys, N, B, 2, L>(sys, i, xs, &next),
                3 => rate_coefficient::<Sys, N, B, 3, L>(sys, i, xs, &next),
                4 => rate_coefficient::<Sys, N, B, 4, L>(sys, i, xs, &next),
                // Coefficient m − 1 on the caller's jets (the coefficients
                // above it do not reach it).
                _ => block_rate(sys, i, &xs[..=i], &next).map(|s| s.c[m - 1]),
            };
            for c in 0..N {
                xs[i][c].c[m] = over(rate[c], m);
            }
            known[i] = m;
        }
    }
}

/// `v / m`, as a product where 1/m is exact (the same bits as the quotient):
/// a division is several times slower than a product on the control path.
#[inline(always)]
fn over(v: f64, m: usize) -> f64 {
    match m {
        1 => v,
        2 => v * 0.5,
        4 => v * 0.25,
        _ => v / m as f64,
    }
}

/// The top coefficient (order M − 1) of block i's rate, evaluated on jets of
/// M coefficients.
#[inline(always)]
fn rate_coefficient<Sys, const N: usize, const B: usize, const M: usize, const L: usize>(
    sys: &Sys,
    i: usize,
    xs: &[SVector<Taylor<L>, N>; B],
    next: &SVector<Taylor<L>, N>,
) -> SVector<f64, N>
where
    Sys: Blocks<N, B> + ?Sized,
{
    let xm: [SVector<Taylor<M>, N>; B] = core::array::from_fn(|j| xs[j].map(|s| s.resize()));
    let rate = block_rate(sys, i, &xm[..=i], &next.map(|s| s.resize::<M>()));
    rate.map(|s| s.c[M - 1])
}

/// The stage's output `z = Φ(w(z*), y)` evaluated on jets of M coefficients.
#[inline(always)]
fn stage_output<St, const N: usize, const P: usize, const M: usize, const L: usize>(
    stage: &St,
    z_star: &SVector<Taylor<L>, N>,
    free: &SVector<Taylor<L>, N>,
    y: &SVector<Taylor<L>, N>,
) -> SVector<Taylor<L>, N>
where
    St: super::Stage<N, P> + ?Sized,
{
    let r = |v: &SVector<Taylor<L>, N>| v.map(|s| s.resize::<M>());
    let w = stage.input(&r(z_star), &r(free));
    stage.forward(&w, &r(y)).map(|s| s.resize())
}

/// The virtual controls of blocks 0 … `blocks` − 1, evaluated on jets of M
/// coefficients: xᵢ₊₁* = gᵢ⁻¹[ẋᵢ* − fᵢ − Kᵢ(xᵢ − xᵢ*)], each truncated to
/// the order it is exact to. Written into `sp[1..]` and `last` (the virtual
/// control of the last block inverted); with `all`, also into `sp[0]` (the
/// reference) and `errors`. Jets of M coefficients are extended with zeros
/// to the L of the caller.
#[inline]
#[allow(clippy::too_many_arguments)]
fn virtual_controls<Sys, const N: usize, const B: usize, const M: usize, const L: usize>(
    gains: &[SVector<f64, N>; B],
    sys: &Sys,
    xs: &[SVector<Taylor<L>, N>; B],
    known: &[usize; B],
    r: &SVector<Taylor<L>, N>,
    r_dot: &SVector<Taylor<L>, N>,
    blocks: usize,
    all: bool,
    sp: &mut [SVector<Taylor<L>, N>; B],
    errors: &mut [SVector<f64, N>; B],
    last: &mut SVector<Taylor<L>, N>,
) -> Result<(), ChainError>
where
    Sys: Blocks<N, B> + ?Sized,
{
    let down = |v: &SVector<Taylor<L>, N>| v.map(|s| s.resize::<M>());
    let up = |v: &SVector<Taylor<M>, N>| v.map(|s| s.resize::<L>());
    let xm: [SVector<Taylor<M>, N>; B] = core::array::from_fn(|i| down(&xs[i]));
    let mut setpoint = down(r);
    let mut valid = L - 1; // highest exact order of `setpoint`
    if all {
        sp[0] = *r;
    }
    for i in 0..blocks {
        let (rate, rate_valid) = if i == 0 {
            (down(r_dot), L - 1)
        } else {
            (setpoint.map(|s| s.dot()), valid - 1)
        };
        let e = xm[i] - setpoint;
        if all {
            errors[i] = values(&e);
        }
        let w = rate - e.zip_map(&gains[i], |a, k| a * k);
        let next = sys
            .invert(i, &xm[..=i], &w)
            .ok_or(ChainError::Singular { block: i as u8 + 1 })?;
        valid = rate_valid.min(known[i]);
        // Orders beyond the exact ones only ever feed orders beyond the
        // exact ones: zeroed once, when everything is kept.
        setpoint = if all {
            next.map(|s| s.truncated(valid + 1))
        } else {
            next
        };
        if i + 1 == B {
            *last = up(&setpoint);
        } else if all {
            // Earlier passes only hand the last virtual control on.
            sp[i + 1] = up(&setpoint);
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::chain::{Gain, Scalar};
    use crate::math::sin_cos;

    struct Integrators;
    impl Blocks<1, 4> for Integrators {
        fn drift<S: Scalar>(&self, _: usize, _: &[SVector<S, 1>]) -> SVector<S, 1> {
            SVector::zeros()
        }
        fn gain<S: Scalar>(&self, _: usize, _: &[SVector<S, 1>]) -> Gain<S, 1> {
            Gain::Identity
        }
    }

    /// The k-th derivative of sin at t.
    fn dsin(k: usize, t: f64) -> f64 {
        let (s, c) = sin_cos(t);
        [s, c, -s, -c][k % 4]
    }

    #[test]
    fn setpoints_are_exact_to_their_stated_order_and_zero_beyond() {
        // On the reference (zero errors) every virtual control of a chain of
        // integrators is the next derivative of the reference: xᵢ* = sin⁽ⁱ⁾.
        let ctl = SuccessiveLoops::new([SVector::from([1.5]); 4]).unwrap();
        let t = 0.7;
        let d: [SVector<f64, 1>; 5] = core::array::from_fn(|k| SVector::from([dsin(k, t)]));
        let out = ctl
            .control(
                &Integrators,
                &[d[0], d[1], d[2], d[3]],
                &vector_jet::<1, 5>(&d),
            )
            .unwrap();
        for i in 0..4 {
            let top = ChainOutput::<1, 4>::exact_order(i);
            for k in 0..=top {
                let got = out.setpoint_derivative(i, k)[0];
                assert!(
                    (got - dsin(i + k, t)).abs() < 1e-14,
                    "x{i}* order {k}: {got}"
                );
            }
            for k in top + 1..6 {
                assert_eq!(out.setpoint_derivative(i, k)[0], 0.0, "x{i}* order {k}");
            }
        }
        assert!((out.u[0] - dsin(4, t)).abs() < 1e-14);
    }
}
