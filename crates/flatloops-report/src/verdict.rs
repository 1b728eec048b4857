//! Lyapunov verdicts checked from a flight's time series, by the rule the
//! simulator states in its summaries: over the transient — from t = 0 until
//! V first falls below [`WINDOW`]·V(0), after which round-off and a digital
//! controller's hold leave an error floor no exponential describes — did V
//! stay under its bound V(0)·e^{−rate·t}, and did V̇ ≤ −rate·V hold?

use crate::results::FlightSeries;

/// The transient ends when V < WINDOW·V(0).
pub const WINDOW: f64 = 1e-4;
/// Relative tolerance of both tests (the logged values are rounded).
pub const RTOL: f64 = 1e-6;
const ATOL: f64 = 1e-24;

/// What the time series says about one Lyapunov function.
#[derive(Debug, Clone, PartialEq)]
pub struct Verdict {
    /// The rate of the bound column, `ln(bound(0)/bound(t))/t` (None without
    /// a usable bound column).
    pub rate: Option<f64>,
    /// `V(t) ≤ bound(t)·(1 + RTOL)` at every judged sample (None without a
    /// bound column).
    pub bound_held: Option<bool>,
    /// The first time the bound was exceeded.
    pub first_violation: Option<f64>,
    /// The largest ratio V / bound over the judged samples.
    pub max_ratio: Option<f64>,
    /// `V̇ ≤ −rate·V` at every judged sample (None without the derivative
    /// column or a rate).
    pub rate_held: Option<bool>,
    /// The first time it failed.
    pub first_rate_failure: Option<f64>,
    /// When the transient ended (V < WINDOW·V(0)), if it did.
    pub judged_until: Option<f64>,
}

impl Verdict {
    /// A few words for a figure title, e.g. `bound held` or
    /// `bound exceeded at t = 0.120 s`.
    pub fn short(&self) -> String {
        match (self.bound_held, self.first_violation) {
            (Some(true), _) => "bound held".into(),
            (Some(false), Some(t)) => format!("bound exceeded at t = {t:.3} s"),
            (Some(false), None) => "bound exceeded".into(),
            (None, _) => "no bound logged".into(),
        }
    }
}

/// Checks the function in column `v` against the bound in column `bound`
/// and the derivative in `<v>_dot`. `None` when column `v` is missing.
pub fn check(s: &FlightSeries, v: &str, bound: &str) -> Option<Verdict> {
    let vv = s.col(v)?;
    let t = s.col("t").unwrap_or(&[]);
    let b = s.col(bound);
    let d = s.col(&format!("{v}_dot"));
    let n = vv.len().min(t.len());
    let v0 = vv.first().copied().filter(|x| x.is_finite()).unwrap_or(0.0);
    let rate = b.and_then(|b| {
        let b0 = *b.first()?;
        (0..n.min(b.len()))
            .rev()
            .find(|&i| t[i] > t[0] && b[i] > 0.0 && b[i].is_finite())
            .map(|i| (b0 / b[i]).ln() / (t[i] - t[0]))
            .filter(|r| r.is_finite())
    });
    let mut out = Verdict {
        rate,
        bound_held: b.map(|_| true),
        first_violation: None,
        max_ratio: b.map(|_| 0.0),
        rate_held: (d.is_some() && rate.is_some()).then_some(true),
        first_rate_failure: None,
        judged_until: None,
    };
    for i in 0..n {
        let (ti, vi) = (t[i], vv[i]);
        if !vi.is_finite() {
            continue;
        }
        if v0 > 0.0 && vi < WINDOW * v0 {
            out.judged_until = Some(ti);
            break;
        }
        if let Some(bi) = b.and_then(|b| b.get(i)).copied().filter(|x| x.is_finite()) {
            if bi > 0.0 {
                out.max_ratio = out.max_ratio.map(|m| m.max(vi / bi));
            }
            if vi > bi * (1.0 + RTOL) + ATOL && out.bound_held == Some(true) {
                out.bound_held = Some(false);
                out.first_violation = Some(ti);
            }
        }
        if let (Some(di), Some(r)) = (d.and_then(|d| d.get(i)).copied(), rate) {
            if di.is_finite()
                && di + r * vi > RTOL * (di.abs() + r * vi) + ATOL
                && out.rate_held == Some(true)
            {
                out.rate_held = Some(false);
                out.first_rate_failure = Some(ti);
            }
        }
    }
    Some(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn series(rows: &[[f64; 4]]) -> FlightSeries {
        FlightSeries {
            columns: ["t", "v", "v_dot", "v_bound"].map(String::from).to_vec(),
            values: (0..4)
                .map(|c| rows.iter().map(|r| r[c]).collect())
                .collect(),
        }
    }

    #[test]
    fn exact_exponential_holds_and_the_floor_is_not_judged() {
        // V = e^{-2t} until it reaches 1e-5·V(0), then a flat floor far
        // above the bound: judged only up to the window, so it holds.
        let rows: Vec<[f64; 4]> = (0..200)
            .map(|k| {
                let t = 0.05 * k as f64;
                let v = (-2.0 * t).exp().max(1e-5);
                [t, v, -2.0 * v, (-2.0 * t).exp()]
            })
            .collect();
        let v = check(&series(&rows), "v", "v_bound").unwrap();
        assert!((v.rate.unwrap() - 2.0).abs() < 1e-9);
        assert_eq!(v.bound_held, Some(true));
        assert_eq!(v.rate_held, Some(true));
        let tj = v.judged_until.unwrap();
        assert!((tj - 4.65).abs() < 0.06, "{tj}");
    }

    #[test]
    fn slower_decay_fails_both_tests_at_the_first_sample_after_zero() {
        let rows: Vec<[f64; 4]> = (0..50)
            .map(|k| {
                let t = 0.1 * k as f64;
                let v = (-t).exp();
                [t, v, -v, (-2.0 * t).exp()]
            })
            .collect();
        let v = check(&series(&rows), "v", "v_bound").unwrap();
        assert_eq!(v.bound_held, Some(false));
        assert_eq!(v.first_violation, Some(0.1));
        assert_eq!(v.rate_held, Some(false));
        assert_eq!(v.first_rate_failure, Some(0.0));
    }
}
