//! The verdict rules, written once and applied to the measured numbers:
//! each is a pure function of counts or values, so each verdict can be
//! reached by constructed numbers in the tests.

use serde::Serialize;

/// A claim's verdict.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Verdict {
    /// The numbers support the claim as stated.
    Holds,
    /// They support it only in part: where and how is stated beside it.
    HoldsWithConditions,
    /// They contradict it.
    DoesNotHold,
}

impl Verdict {
    /// As the claims page writes it.
    pub fn text(self) -> &'static str {
        match self {
            Verdict::Holds => "holds",
            Verdict::HoldsWithConditions => "holds with conditions",
            Verdict::DoesNotHold => "does not hold",
        }
    }
}

/// `held` of `total` cases hold: all → holds, none → does not hold, some →
/// holds with conditions. No case at all does not hold (nothing supports it).
pub fn all_some_none(held: usize, total: usize) -> Verdict {
    if total > 0 && held == total {
        Verdict::Holds
    } else if held == 0 {
        Verdict::DoesNotHold
    } else {
        Verdict::HoldsWithConditions
    }
}

/// Two tests of one claim: both pass → holds, neither → does not hold,
/// one → holds with conditions.
pub fn both(a: bool, b: bool) -> Verdict {
    match (a, b) {
        (true, true) => Verdict::Holds,
        (false, false) => Verdict::DoesNotHold,
        _ => Verdict::HoldsWithConditions,
    }
}

/// "X fails where the method does not": `x_only` cases where X failed and
/// the method succeeded, `method_only` the reverse. X failing alone, the
/// method never alone → holds; X never failing alone → does not hold; both
/// failing alone somewhere → holds with conditions.
pub fn fails_where_method_does_not(x_only: usize, method_only: usize) -> Verdict {
    match (x_only, method_only) {
        (0, _) => Verdict::DoesNotHold,
        (_, 0) => Verdict::Holds,
        _ => Verdict::HoldsWithConditions,
    }
}

/// Relative spread of a column, (max − min) / max; 0 for an empty column
/// or a zero maximum.
pub fn spread(values: &[f64]) -> f64 {
    let max = values.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let min = values.iter().copied().fold(f64::INFINITY, f64::min);
    if values.is_empty() || max <= 0.0 {
        0.0
    } else {
        (max - min) / max
    }
}

/// The paper's row-to-row variation against ours, per column (pairs of
/// spreads, paper first): a column reproduces it when ours is at least half
/// the paper's, misses it when ours is below a tenth. All reproduce →
/// holds; all miss → does not hold; otherwise holds with conditions.
pub fn variation(spreads: &[(f64, f64)]) -> Verdict {
    let reproduced = spreads.iter().filter(|(p, o)| *o >= 0.5 * p).count();
    let missed = spreads.iter().filter(|(p, o)| *o < 0.1 * p).count();
    if !spreads.is_empty() && reproduced == spreads.len() {
        Verdict::Holds
    } else if missed == spreads.len() {
        Verdict::DoesNotHold
    } else {
        Verdict::HoldsWithConditions
    }
}

/// Relative tolerance of "as good as": within 25 % of the larger value...
pub const AS_GOOD_RTOL: f64 = 0.25;
/// ...or within this absolute amount \[m\]: position RMSEs that differ by
/// less than a millimetre (on helices of metres; the exact-model rows are at
/// the 10⁻⁹ m floor of the zero-order hold) are no difference in robustness.
pub const AS_GOOD_ATOL: f64 = 1e-3;
/// Largest gap in fraction converged that still counts as equal: one
/// flight in eight.
pub const FRACTION_TOL: f64 = 0.125;

/// Whether `a` is within [`AS_GOOD_RTOL`] of `b` (relative to the larger)
/// or [`AS_GOOD_ATOL`] (absolute).
pub fn equal_within(a: f64, b: f64) -> bool {
    (a - b).abs() <= AS_GOOD_RTOL * a.abs().max(b.abs()) + AS_GOOD_ATOL
}

/// Whether `a` is no worse than `b`: at most `b` plus the same tolerances.
pub fn no_worse(a: f64, b: f64) -> bool {
    a <= b + AS_GOOD_RTOL * b.abs() + AS_GOOD_ATOL
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_verdict_is_reachable_by_every_rule() {
        use Verdict::*;
        assert_eq!(all_some_none(8, 8), Holds);
        assert_eq!(all_some_none(3, 8), HoldsWithConditions);
        assert_eq!(all_some_none(0, 8), DoesNotHold);
        assert_eq!(all_some_none(0, 0), DoesNotHold);

        assert_eq!(both(true, true), Holds);
        assert_eq!(both(true, false), HoldsWithConditions);
        assert_eq!(both(false, true), HoldsWithConditions);
        assert_eq!(both(false, false), DoesNotHold);

        assert_eq!(fails_where_method_does_not(3, 0), Holds);
        assert_eq!(fails_where_method_does_not(3, 1), HoldsWithConditions);
        assert_eq!(fails_where_method_does_not(0, 0), DoesNotHold);
        assert_eq!(fails_where_method_does_not(0, 5), DoesNotHold);

        // The paper's spread 0.73; ours 0.5, 0.05 and 0.0005 of it.
        assert_eq!(variation(&[(0.73, 0.40), (0.81, 0.41)]), Holds);
        assert_eq!(
            variation(&[(0.73, 0.40), (0.81, 0.0004)]),
            HoldsWithConditions
        );
        assert_eq!(
            variation(&[(0.73, 0.20), (0.81, 0.20)]),
            HoldsWithConditions
        );
        assert_eq!(variation(&[(0.73, 0.0004), (0.81, 0.0002)]), DoesNotHold);
    }

    #[test]
    fn spreads_and_tolerances() {
        assert_eq!(spread(&[0.25, 1.0, 0.5]), 0.75);
        assert_eq!(spread(&[2.0, 2.0]), 0.0);
        assert_eq!(spread(&[]), 0.0);
        assert!(equal_within(1.0, 1.25) && equal_within(1.25, 1.0));
        assert!(!equal_within(1.0, 1.4));
        assert!(equal_within(1e-9, 5e-4), "both below a millimetre");
        assert!(!equal_within(1e-9, 2e-3));
        assert!(no_worse(1.0, 5.0) && no_worse(1.2, 1.0) && !no_worse(1.3, 1.0));
    }
}
