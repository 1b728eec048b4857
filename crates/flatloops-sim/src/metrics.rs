//! Flight metrics: RMSE per state, peak inputs, and the Lyapunov verdicts.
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

/// Tracks V(t) of the paper's function and of the certificate against their
/// exponential bounds, sample by sample.
#[derive(Debug, Clone)]
pub struct Lyapunov {
    paper_rate: f64,
    cert_rate: f64,
    v0_paper: Option<f64>,
    v0_cert: Option<f64>,
    paper: Verdict,
    cert: Verdict,
}

/// A verdict judges the transient: the samples from t = 0 until V first falls
/// below this fraction of V(0) (the errors have shrunk a hundredfold). After
/// that, round-off and the zero-order hold of a digital controller leave an
/// error floor that no exponential bound describes, and a ratio would only
/// measure that floor. A flight whose V never gets there is judged whole.
pub const VERDICT_WINDOW: f64 = 1e-4;

/// Whether one Lyapunov function met its claimed decay along a flight
/// (over the transient, see [`VERDICT_WINDOW`]).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Verdict {
    /// The decay rate claimed or proven: V(t) ≤ V(0)·e^{−rate·t}.
    pub rate: f64,
    /// V(t) ≤ V(0)·e^{−rate·t} at every sample (to a relative 1e-6).
    pub bound_held: bool,
    /// V̇ ≤ −rate·V at every sample (to a relative 1e-6).
    pub derivative_held: bool,
    /// max over samples of V(t) / (V(0)·e^{−rate·t}); 0 when V(0) = 0 and V stays 0.
    pub max_bound_ratio: f64,
    /// The first sample time at which the bound failed.
    pub first_violation: Option<f64>,
    /// V(t)/V(0) at that sample.
    pub violation_level: Option<f64>,
    /// The time the transient ended (V < [`VERDICT_WINDOW`]·V(0)), if it did.
    pub judged_until: Option<f64>,
}

/// Both verdicts of a flight.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct LyapunovReport {
    /// The paper's V = ½(|e₁|² + |e₂|²) against its eq. (38), rate 2·k_min.
    pub paper: Verdict,
    /// The weighted certificate against its proven rate α.
    pub certificate: Verdict,
}

impl Verdict {
    fn new(rate: f64) -> Self {
        Self {
            rate,
            bound_held: true,
            derivative_held: true,
            max_bound_ratio: 0.0,
            first_violation: None,
            violation_level: None,
            judged_until: None,
        }
    }

    fn add(&mut self, t: f64, v0: f64, v: f64, v_dot: f64) {
        const REL: f64 = 1e-6;
        const ABS: f64 = 1e-24;
        if self.judged_until.is_some() {
            return;
        }
        if v0 > 0.0 && v < VERDICT_WINDOW * v0 {
            self.judged_until = Some(t);
            return;
        }
        if v_dot + self.rate * v > REL * (v_dot.abs() + self.rate * v) + ABS {
            self.derivative_held = false;
        }
        let ratio = if v0 > 0.0 {
            if v > 0.0 {
                ((v / v0).ln() + self.rate * t).exp()
            } else {
                0.0
            }
        } else if v > ABS {
            f64::INFINITY
        } else {
            0.0
        };
        self.max_bound_ratio = self.max_bound_ratio.max(ratio);
        if ratio > 1.0 + REL && self.bound_held {
            self.bound_held = false;
            self.first_violation = Some(t);
            self.violation_level = (v0 > 0.0).then(|| v / v0);
        }
    }
}

impl Lyapunov {
    /// A log for the paper's claimed rate and the certificate's rate.
    pub fn new(paper_rate: f64, cert_rate: f64) -> Self {
        Self {
            paper_rate,
            cert_rate,
            v0_paper: None,
            v0_cert: None,
            paper: Verdict::new(paper_rate),
            cert: Verdict::new(cert_rate),
        }
    }

    /// Adds one sample (the first sample fixes V(0)).
    pub fn add(&mut self, s: &Sample) {
        let v0p = *self.v0_paper.get_or_insert(s.v_paper);
        let v0c = *self.v0_cert.get_or_insert(s.v_cert);
        self.paper.add(s.t, v0p, s.v_paper, s.v_paper_dot);
        self.cert.add(s.t, v0c, s.v_cert, s.v_cert_dot);
    }

    /// The bound `V(0)·e^{−rate·t}` of the paper's function and of the certificate at `t`.
    pub fn bounds(&self, t: f64) -> (f64, f64) {
        (
            self.v0_paper.unwrap_or(0.0) * (-self.paper_rate * t).exp(),
            self.v0_cert.unwrap_or(0.0) * (-self.cert_rate * t).exp(),
        )
    }

    /// The verdicts so far.
    pub fn report(&self) -> LyapunovReport {
        LyapunovReport {
            paper: self.paper,
            certificate: self.cert,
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
