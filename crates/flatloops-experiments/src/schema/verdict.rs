//! The Lyapunov verdict rule, written once: the flight summaries apply it to
//! the exact values as they are flown, the report to the logged columns.
//!
//! Over the transient — from t = 0 until V first falls below
//! [`VERDICT_WINDOW`]·V(0) — did V stay under its bound V(0)·e^{−rate·t}, and
//! did V̇ ≤ −rate·V hold, each to a relative [`RTOL`]? After the transient,
//! round-off and the zero-order hold of a digital controller leave an error
//! floor that no exponential bound describes, and a ratio would only measure
//! that floor. A flight whose V never gets there is judged whole.
//!
//! ```
//! use flatloops_experiments::schema::verdict::Verdict;
//! // V = e^{-2t} meets the rate 2 exactly.
//! let mut v = Verdict::new(2.0);
//! for k in 0..100 {
//!     let t = 0.01 * k as f64;
//!     let value = (-2.0 * t).exp();
//!     v.add(t, 1.0, value, Some(-2.0 * value));
//! }
//! assert!(v.bound_held && v.derivative_held);
//! ```

use flatloops_sim::flight::Sample;
use serde::Serialize;

/// A verdict judges the transient: the samples from t = 0 until V first falls
/// below this fraction of V(0) (the errors have shrunk a hundredfold).
pub const VERDICT_WINDOW: f64 = 1e-4;
/// Relative tolerance of both tests.
pub const RTOL: f64 = 1e-6;
/// Absolute floor of both tests (V of order 1e-24 is round-off).
const ATOL: f64 = 1e-24;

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
    /// The first sample time at which V̇ ≤ −rate·V failed.
    #[serde(skip)]
    pub first_derivative_failure: Option<f64>,
}

impl Verdict {
    /// A verdict for `rate` before any sample: everything held.
    pub fn new(rate: f64) -> Self {
        Self {
            rate,
            bound_held: true,
            derivative_held: true,
            max_bound_ratio: 0.0,
            first_violation: None,
            violation_level: None,
            judged_until: None,
            first_derivative_failure: None,
        }
    }

    /// Judges one sample: V = `v` and V̇ = `v_dot` (if known) at `t`, with
    /// V(0) = `v0`. Samples after the transient are ignored.
    pub fn add(&mut self, t: f64, v0: f64, v: f64, v_dot: Option<f64>) {
        if self.judged_until.is_some() {
            return;
        }
        if v0 > 0.0 && v < VERDICT_WINDOW * v0 {
            self.judged_until = Some(t);
            return;
        }
        if let Some(v_dot) = v_dot {
            if v_dot + self.rate * v > RTOL * (v_dot.abs() + self.rate * v) + ATOL {
                self.derivative_held = false;
                self.first_derivative_failure.get_or_insert(t);
            }
        }
        let ratio = if v0 > 0.0 {
            if v > 0.0 {
                ((v / v0).ln() + self.rate * t).exp()
            } else {
                0.0
            }
        } else if v > ATOL {
            f64::INFINITY
        } else {
            0.0
        };
        self.max_bound_ratio = self.max_bound_ratio.max(ratio);
        if ratio > 1.0 + RTOL && self.bound_held {
            self.bound_held = false;
            self.first_violation = Some(t);
            self.violation_level = (v0 > 0.0).then(|| v / v0);
        }
    }
}

/// Both verdicts of a flight.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct LyapunovReport {
    /// The paper's V = ½(|e₁|² + |e₂|²) against its eq. (38), rate 2·k_min.
    pub paper: Verdict,
    /// The weighted certificate against its proven rate α.
    pub certificate: Verdict,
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
        self.paper.add(s.t, v0p, s.v_paper, Some(s.v_paper_dot));
        self.cert.add(s.t, v0c, s.v_cert, Some(s.v_cert_dot));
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

    #[test]
    fn exact_exponential_holds_and_the_floor_is_not_judged() {
        // V = e^{-2t} until it reaches 1e-5·V(0), then a flat floor far
        // above the bound: judged only up to the window, so it holds.
        let mut v = Verdict::new(2.0);
        for k in 0..200 {
            let t = 0.05 * k as f64;
            let value = (-2.0 * t).exp().max(1e-5);
            v.add(t, 1.0, value, Some(-2.0 * value));
        }
        assert!(v.bound_held && v.derivative_held);
        let tj = v.judged_until.unwrap();
        assert!((tj - 4.65).abs() < 0.06, "{tj}");
    }

    #[test]
    fn slower_decay_fails_both_tests() {
        let mut v = Verdict::new(2.0);
        for k in 0..50 {
            let t = 0.1 * k as f64;
            let value = (-t).exp();
            v.add(t, 1.0, value, Some(-value));
        }
        assert!(!v.bound_held && !v.derivative_held);
        assert_eq!(v.first_violation, Some(0.1));
        assert_eq!(v.first_derivative_failure, Some(0.0));
    }

    #[test]
    fn without_a_derivative_only_the_bound_is_judged() {
        let mut v = Verdict::new(2.0);
        for k in 0..10 {
            let t = 0.1 * k as f64;
            v.add(t, 1.0, (-3.0 * t).exp(), None);
        }
        assert!(v.bound_held && v.derivative_held);
        assert_eq!(v.first_derivative_failure, None);
    }
}
