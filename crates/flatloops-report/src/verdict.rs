//! Lyapunov verdicts checked from a flight's time series, by the one rule of
//! the output schema that the summaries also state
//! ([`flatloops_experiments::schema::verdict`]): over the transient — until
//! V first falls below `VERDICT_WINDOW`·V(0) — did V stay under its bound
//! V(0)·e^{−rate·t}, and did V̇ ≤ −rate·V hold?

use crate::results::FlightSeries;
use flatloops_experiments::schema::columns::{self, LyapunovColumns};
use flatloops_experiments::schema::verdict::Verdict as Rule;

/// What the time series says about one Lyapunov function.
#[derive(Debug, Clone, PartialEq)]
pub struct Verdict {
    /// The rate of the bound column, `ln(bound(0)/bound(t))/t` (None without
    /// a usable bound column).
    pub rate: Option<f64>,
    /// `V(t) ≤ V(0)·e^{−rate·t}` at every judged sample (None without a
    /// bound column).
    pub bound_held: Option<bool>,
    /// The first time the bound was exceeded.
    pub first_violation: Option<f64>,
    /// The largest ratio V / (V(0)·e^{−rate·t}) over the judged samples.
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

/// Checks the function of `cols` (value, derivative and bound columns) by
/// the schema's rule ([`flatloops_experiments::schema::verdict::Verdict`]):
/// V(0) is the first value, the rate that of the bound column,
/// `ln(bound(0)/bound(t))/t`. `None` when the value column is missing.
pub fn check(s: &FlightSeries, cols: LyapunovColumns) -> Option<Verdict> {
    let vv = s.col(cols.value)?;
    let t = s.col(columns::TIME).unwrap_or(&[]);
    let b = s.col(cols.bound);
    let d = s.col(cols.rate);
    let n = vv.len().min(t.len());
    // V(0) of the bound the file states (the writers log V(0)·e^{−rate·t},
    // so this is V's first value), else V's first value.
    let v0 = b
        .and_then(|b| b.first())
        .or(vv.first())
        .copied()
        .filter(|x| x.is_finite())
        .unwrap_or(0.0);
    let rate = b.and_then(|b| {
        let b0 = *b.first()?;
        (0..n.min(b.len()))
            .rev()
            .find(|&i| t[i] > t[0] && b[i] > 0.0 && b[i].is_finite())
            .map(|i| (b0 / b[i]).ln() / (t[i] - t[0]))
            .filter(|r| r.is_finite())
    });
    let Some(rate) = rate else {
        return Some(Verdict {
            rate: None,
            bound_held: None,
            first_violation: None,
            max_ratio: None,
            rate_held: None,
            first_rate_failure: None,
            judged_until: None,
        });
    };
    let mut rule = Rule::new(rate);
    for i in 0..n {
        let vi = vv[i];
        if !vi.is_finite() {
            continue;
        }
        let di = d.and_then(|d| d.get(i)).copied().filter(|x| x.is_finite());
        rule.add(t[i] - t[0], v0, vi, di);
    }
    Some(Verdict {
        rate: Some(rate),
        bound_held: Some(rule.bound_held),
        first_violation: rule.first_violation.map(|x| x + t[0]),
        max_ratio: Some(rule.max_bound_ratio),
        rate_held: d.map(|_| rule.derivative_held),
        first_rate_failure: d.and(rule.first_derivative_failure.map(|x| x + t[0])),
        judged_until: rule.judged_until.map(|x| x + t[0]),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    const COLS: LyapunovColumns = LyapunovColumns {
        value: "v",
        rate: "v_dot",
        bound: "v_bound",
        label: "v",
    };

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
        let v = check(&series(&rows), COLS).unwrap();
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
        let v = check(&series(&rows), COLS).unwrap();
        assert_eq!(v.bound_held, Some(false));
        assert_eq!(v.first_violation, Some(0.1));
        assert_eq!(v.rate_held, Some(false));
        assert_eq!(v.first_rate_failure, Some(0.0));
    }
}
