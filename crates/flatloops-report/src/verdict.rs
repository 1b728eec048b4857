//! Lyapunov verdicts checked from a flight's time series: did V stay under
//! its claimed bound, and did it never increase?

use crate::results::FlightSeries;

/// Relative tolerance on `V ≤ bound` (the logged values are rounded).
pub const BOUND_RTOL: f64 = 1e-6;

/// What the time series says about one Lyapunov function.
#[derive(Debug, Clone, PartialEq)]
pub struct Verdict {
    /// `V(t) ≤ bound(t)·(1 + BOUND_RTOL)` at every sample (when the bound
    /// column exists).
    pub bound_held: Option<bool>,
    /// The first time the bound was exceeded.
    pub first_violation: Option<f64>,
    /// The largest ratio V / bound over the flight.
    pub max_ratio: Option<f64>,
    /// `V̇ ≤ 0` at every sample, within a small tolerance (when the
    /// derivative column exists).
    pub decreasing: Option<bool>,
    /// The first time V̇ was positive.
    pub first_increase: Option<f64>,
}

impl Verdict {
    /// A few words for a figure title, e.g. `bound held` or
    /// `bound exceeded at t = 0.12 s`.
    pub fn short(&self) -> String {
        match (self.bound_held, self.first_violation) {
            (Some(true), _) => "bound held".into(),
            (Some(false), Some(t)) => format!("bound exceeded at t = {t:.3} s"),
            (Some(false), None) => "bound exceeded".into(),
            (None, _) => match self.decreasing {
                Some(true) => "never increased".into(),
                Some(false) => "increased".into(),
                None => "no data".into(),
            },
        }
    }
}

/// Checks the function in column `v` against the bound in column `bound`
/// (and `<v>_dot` for the derivative). `None` when column `v` is missing.
pub fn check(s: &FlightSeries, v: &str, bound: &str) -> Option<Verdict> {
    let vv = s.col(v)?;
    let t = s.col("t").unwrap_or(&[]);
    let time = |i: usize| t.get(i).copied().unwrap_or(f64::NAN);
    let (mut bound_held, mut first_violation, mut max_ratio) = (None, None, None);
    if let Some(b) = s.col(bound) {
        let mut held = true;
        let mut ratio = 0.0f64;
        for (i, (&vi, &bi)) in vv.iter().zip(b).enumerate() {
            if !vi.is_finite() || !bi.is_finite() {
                continue;
            }
            if bi > 0.0 {
                ratio = ratio.max(vi / bi);
            }
            if vi > bi * (1.0 + BOUND_RTOL) + 1e-300 {
                if held {
                    first_violation = Some(time(i));
                }
                held = false;
            }
        }
        bound_held = Some(held);
        max_ratio = Some(ratio);
    }
    let (mut decreasing, mut first_increase) = (None, None);
    if let Some(d) = s.col(&format!("{v}_dot")) {
        let mut ok = true;
        for (i, (&di, &vi)) in d.iter().zip(vv).enumerate() {
            if di.is_finite() && di > 1e-9 * (1.0 + vi.abs()) {
                if ok {
                    first_increase = Some(time(i));
                }
                ok = false;
            }
        }
        decreasing = Some(ok);
    }
    Some(Verdict {
        bound_held,
        first_violation,
        max_ratio,
        decreasing,
        first_increase,
    })
}
