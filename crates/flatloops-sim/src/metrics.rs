//! Flight metrics of the paper form: RMSE per state and peak inputs. (The
//! Lyapunov verdicts are a rule of the output schema, in the experiments
//! crate.)
//!
//! RMSE is taken over the uniformly spaced samples t_k = kΔ, k = 0, 1, …, N,
//! with NΔ the flight's duration (both ends included), as
//! `sqrt(Σ_k e_k² / (N + 1))`. States x1…x6 are compared with their setpoints
//! x*₁,₆(t), x7…x12 with the setpoints' derivatives ẋ*₁,₆(t) and, separately,
//! with the virtual setpoints x*₇,₁₂ of the outer loop.

use crate::flight::Sample;
use serde::Serialize;

/// Accumulated tracking metrics of one flight.
#[derive(Debug, Clone, Default)]
pub struct Metrics {
    n: usize,
    sq_ref: [f64; 12],
    sq_virt: [f64; 6],
    peak_u: [f64; 6],
}

/// The metrics of one flight, ready to print or serialise.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct MetricsReport {
    /// Number of samples the RMSE is taken over.
    pub samples: usize,
    /// RMSE of x1…x12 against x*₁,₆ and ẋ*₁,₆.
    pub rmse: [f64; 12],
    /// RMSE of x7…x12 against the virtual setpoints x*₇,₁₂.
    pub rmse_virtual: [f64; 6],
    /// Peak |u_i| over the samples.
    pub peak_u: [f64; 6],
}

impl Metrics {
    /// Empty accumulator.
    pub fn new() -> Self {
        Self::default()
    }

    /// Adds one sample.
    pub fn add(&mut self, s: &Sample) {
        self.n += 1;
        for i in 0..12 {
            let e = s.x[i] - s.x_ref[i];
            self.sq_ref[i] += e * e;
        }
        for i in 0..6 {
            let e = s.x[6 + i] - s.x_virt[i];
            self.sq_virt[i] += e * e;
            self.peak_u[i] = self.peak_u[i].max(s.u[i].abs());
        }
    }

    /// The finished metrics.
    pub fn report(&self) -> MetricsReport {
        let n = self.n.max(1) as f64;
        MetricsReport {
            samples: self.n,
            rmse: self.sq_ref.map(|v| (v / n).sqrt()),
            rmse_virtual: self.sq_virt.map(|v| (v / n).sqrt()),
            peak_u: self.peak_u,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use flatloops::quadrotor::{Input, State};
    use nalgebra::Vector6;

    fn sample(t: f64, e: f64, u: f64) -> Sample {
        let mut x = State::zeros();
        // x1 off its setpoint by e, x7 off the setpoint's rate by 2e and off
        // the virtual setpoint by 3e.
        x[0] = 1.0 + e;
        x[6] = 0.5 + 2.0 * e;
        let mut x_ref = State::zeros();
        x_ref[0] = 1.0;
        x_ref[6] = 0.5;
        let mut x_virt = Vector6::zeros();
        x_virt[0] = 0.5 - e;
        Sample {
            t,
            x,
            x_ref,
            x_virt,
            u: Input::repeat(u),
            v_paper: 0.0,
            v_paper_dot: 0.0,
            v_cert: 0.0,
            v_cert_dot: 0.0,
        }
    }

    /// RMSE = sqrt(Σ_k e_k² / (N + 1)) over all N + 1 samples, both ends;
    /// x7 against the setpoint's rate, and separately against x*₇.
    #[test]
    fn rmse_is_the_root_mean_square_over_every_sample() {
        let mut m = Metrics::new();
        for (k, (e, u)) in [(1.0, -4.0), (-2.0, 1.0), (2.0, 3.0)].iter().enumerate() {
            m.add(&sample(k as f64, *e, *u));
        }
        let r = m.report();
        assert_eq!(r.samples, 3);
        let three = 3f64.sqrt(); // sqrt((1 + 4 + 4)/3)
        assert!((r.rmse[0] - three).abs() < 1e-15, "{}", r.rmse[0]);
        assert!((r.rmse[6] - 2.0 * three).abs() < 1e-15, "{}", r.rmse[6]);
        assert!((r.rmse_virtual[0] - 3.0 * three).abs() < 1e-15);
        assert!(r.rmse[1..6].iter().chain(&r.rmse[7..]).all(|&v| v == 0.0));
        assert_eq!(r.peak_u, [4.0; 6]);
    }
}
