//! `scenarios/compare_rejection.toml` on the vehicle's sensors: the same
//! bits on one thread and on several, and bad sensor-suite or estimator
//! values reported with their field, value and what is allowed.

mod common;

use common::assert_compare_fields;
use flatloops_experiments::compare::{run_compare, CompareError, CompareSpec};

const SPEC: &str = include_str!("../../../scenarios/compare_rejection.toml");

/// Edits of the spec that are refused, and the fields named.
const CASES: &str = include_str!("cases/rejection_spec.toml");

/// The shipped spec shortened to 2 s per flight (every disturbance,
/// controller, feedback and seed; the gust at 5 s does not start).
fn short() -> CompareSpec {
    let text = SPEC.replacen("duration = 20.0", "duration = 2.0", 1);
    assert_ne!(text, SPEC);
    CompareSpec::from_toml(&text, "compare_rejection.toml").unwrap()
}

#[test]
fn the_rejection_spec_gives_the_same_bits_on_one_thread_and_on_several() {
    let spec = short();
    let one = common::on_threads(1, || run_compare(&spec).unwrap());
    let several = common::on_threads(3, || run_compare(&spec).unwrap());
    assert_eq!(one, several);
    assert_eq!(one.csv(), several.csv());
    // The estimate is flown: every EKF row has an estimate error.
    let ekf: Vec<_> = one.rows.iter().filter(|r| r.feedback == "ekf").collect();
    assert_eq!(ekf.len(), one.rows.len() / 2);
    assert!(ekf.iter().all(|r| r.estimate_rmse > 0.0));
}

#[test]
fn bad_suite_and_estimator_values_name_their_field() {
    assert_eq!(assert_compare_fields(SPEC, CASES, "suite_and_estimator"), 7);
    // The filter on the suite needs the disturbance states.
    let i = SPEC.find("disturbance = {").unwrap();
    let j = i + SPEC[i..].find('\n').unwrap();
    let without = format!("{}{}", &SPEC[..i], &SPEC[j..]);
    match CompareSpec::from_toml(&without, "t.toml") {
        Err(CompareError::Invalid {
            field,
            value,
            allowed,
            ..
        }) => {
            assert_eq!(field, "estimator.disturbance");
            assert_eq!(value, "none");
            assert!(allowed.contains("force and torque"));
        }
        other => panic!("{other:?}"),
    }
}

/// `scenarios/compare_rejection_dkf_suite.toml` (the DKF on the vehicle's
/// sensors), shortened to 2 s: the same bits on one thread and on several,
/// and every flight completes with an estimate error.
#[test]
fn the_dkf_suite_spec_gives_the_same_bits_on_one_thread_and_on_several() {
    let full = include_str!("../../../scenarios/compare_rejection_dkf_suite.toml");
    let text = full.replacen("duration = 20.0", "duration = 2.0", 1);
    assert_ne!(text, full);
    let spec = CompareSpec::from_toml(&text, "compare_rejection_dkf_suite.toml").unwrap();
    let on = |n| common::on_threads(n, || run_compare(&spec).unwrap());
    let (one, several) = (on(1), on(3));
    assert_eq!(one, several);
    assert_eq!(one.csv(), several.csv());
    let dkf: Vec<_> = one.rows.iter().filter(|r| r.feedback == "dkf").collect();
    assert_eq!(dkf.len(), one.rows.len() / 2);
    assert!(dkf.iter().all(|r| r.estimate_rmse > 0.0 && r.ok));
}
