//! Tuning end to end on a tiny spec: the same bits on one thread and on
//! two, never worse than the start on the training set, hand-set flights
//! flown two ways agree, the tuned file flies in a compare spec, and bad
//! specs name their field.

mod common;

use common::edits;
use flatloops_experiments::compare::{CompareError, CompareSpec};
use flatloops_experiments::tune::{
    history_csv, run_tune, tuned_file, validation_csv, write_tune, TuneReport, TuneSpec,
};

/// One-second flights, one training and one held-out, two gains of two
/// controllers, ten evaluations each.
const TINY: &str = include_str!("data/tune_tiny.toml");

/// Edits of the tiny spec that are refused, and what the error names.
const CASES: &str = include_str!("cases/tune.toml");

fn tiny() -> TuneSpec {
    TuneSpec::from_toml(TINY, "tiny.toml").unwrap()
}

fn on_threads(n: usize, spec: &TuneSpec) -> TuneReport {
    common::on_threads(n, || run_tune(spec, None).unwrap())
}

fn bits(r: &TuneReport) -> Vec<u64> {
    r.controllers
        .iter()
        .flat_map(|t| {
            t.history.iter().flat_map(|h| {
                h.values
                    .iter()
                    .copied()
                    .chain([h.score.cost, h.score.position_rmse.unwrap_or(-1.0)])
                    .map(f64::to_bits)
            })
        })
        .collect()
}

#[test]
fn the_same_spec_gives_the_same_bits_on_any_thread_count() {
    let spec = tiny();
    let (a, b) = (on_threads(1, &spec), on_threads(2, &spec));
    assert_eq!(bits(&a), bits(&b));
    assert_eq!(a, b);
    assert_eq!(history_csv(&a), history_csv(&b));
    assert_eq!(validation_csv(&a), validation_csv(&b));
    assert_eq!(tuned_file(&a), tuned_file(&b));
    assert_eq!(a.controllers.len(), 2);
    for t in &a.controllers {
        // The budget: 10 training flights of one flight each.
        assert!(
            t.history.len() <= 10 && t.history.len() >= 4,
            "{}",
            t.history.len()
        );
        // The tuned settings are the best evaluation, no worse than the start.
        let best = t.history[t.best].score.cost;
        assert!(t.history.iter().all(|h| h.score.cost >= best));
        assert!(best <= t.history[0].score.cost);
        assert_eq!(t.training[1], t.history[t.best].score);
        assert_ne!(
            t.tuned, t.hand_set,
            "{}: ten evaluations found nothing",
            t.name
        );
        assert!(t.validation.iter().all(|s| s.cost.is_finite()));
    }
    // Flatness starts at its hand-set gains (a factor of 1 and k_velocity[2]
    // = 4 inside the bounds): the first evaluation and the hand-set training
    // flight are the same flight, flown by two paths.
    let f = &a.controllers[0];
    assert_eq!(f.name, "flatness");
    assert_eq!(f.history[0].values, vec![1.0, 4.0]);
    assert_eq!(f.history[0].score, f.training[0]);
    assert!(f.training[1].cost <= f.training[0].cost);
}

#[test]
fn the_tuned_file_flies_in_a_compare_spec() {
    let spec = tiny();
    let rep = run_tune(&spec, None).unwrap();
    let dir = std::env::temp_dir().join(format!("flatloops-tune-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let paths = write_tune(&dir, &rep, "tiny.toml").unwrap();
    let history = std::fs::read_to_string(&paths[1]).unwrap();
    let evaluations: usize = rep.controllers.iter().map(|t| t.history.len()).sum();
    assert_eq!(history.lines().count(), 1 + evaluations);
    let md = std::fs::read_to_string(&paths[2]).unwrap();
    assert!(md.contains("| flatness | tuned |"), "{md}");
    // A compare spec beside it reads it; its own table wins over the file's.
    let compare = include_str!("fixtures/compare_tuned.toml");
    let path = dir.join("compare.toml");
    std::fs::write(&path, compare).unwrap();
    let c = CompareSpec::load(&path).unwrap();
    assert_eq!(c.settings, None);
    assert_eq!(c.controller_names(), vec!["flatness", "pid", "se3"]);
    for t in &rep.controllers {
        assert_eq!(
            c.controller_settings(t.name).unwrap(),
            t.tuned,
            "{}",
            t.name
        );
    }
    assert_eq!(
        c.controller_settings("se3").unwrap(),
        spec.hand_set("se3").unwrap()
    );
    // The compare runner flies the tuned settings to the validation rows.
    let rows = flatloops_experiments::compare::run_compare(&c)
        .unwrap()
        .rows;
    let val = flatloops_experiments::tune::SetRunner::new(&spec, &spec.validation);
    for (row, t) in rows.iter().zip(&rep.controllers) {
        let r = &val.rows(t.name, &t.tuned).unwrap()[0];
        assert_eq!(row.position_rmse.to_bits(), r.position_rmse.to_bits());
    }
    let own = format!(
        "{}[controllers.flatness]\nk_rate = [9.0, 9.0, 9.0]\n[controllers.pid]\n",
        compare.replace("controllers = [\"flatness\", \"pid\", \"se3\"]\n", "")
    );
    std::fs::write(&path, &own).unwrap();
    let c = CompareSpec::load(&path).unwrap();
    let flatloops::control::ControllerSettings::Flatness(f) =
        c.controller_settings("flatness").unwrap()
    else {
        panic!()
    };
    let flatloops::control::ControllerSettings::Flatness(t) = rep.controllers[0].tuned else {
        panic!()
    };
    assert_eq!(f.k_rate, [9.0; 3]);
    assert_eq!(f.k_position, t.k_position);
    // A settings file for another vehicle, or missing, is refused by name.
    std::fs::write(
        &path,
        compare.replace("vehicle = \"paper\"", "vehicle = \"crazyflie\""),
    )
    .unwrap();
    let e = CompareSpec::load(&path).unwrap_err();
    assert!(
        matches!(&e, CompareError::Invalid { field, .. } if field == "settings"),
        "{e}"
    );
    std::fs::write(&path, compare.replace("tuned.toml", "none.toml")).unwrap();
    let e = CompareSpec::load(&path).unwrap_err().to_string();
    assert!(e.contains("none.toml"), "{e}");
    std::fs::write(
        dir.join("bad.toml"),
        "vehicle = \"paper\"\n[controllers.flatness]\nk_pos = 1.0\n",
    )
    .unwrap();
    std::fs::write(&path, compare.replace("tuned.toml", "bad.toml")).unwrap();
    let e = CompareSpec::load(&path).unwrap_err().to_string();
    assert!(e.contains("bad.toml") && e.contains("k_pos"), "{e}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn bad_specs_name_the_field() {
    let tune = |text: &str| TuneSpec::from_toml(text, "t.toml");
    let invalid = edits::check(CASES, "invalid", TINY, |e, text| match tune(text) {
        Err(CompareError::Invalid { field, path, .. }) => {
            assert_eq!(field, e.field, "{}", e.to);
            assert_eq!(path, "t.toml");
        }
        other => panic!("{}: {other:?}", e.to),
    });
    assert_eq!(invalid, 11);
    // A number is shown in its shortest form, as every other file's errors
    // show it (the tune spec once printed all 309 digits of 1e308).
    let text = TINY.replacen("divergence_penalty = 10.0", "divergence_penalty = 1e308", 1);
    match TuneSpec::from_toml(&text, "t.toml") {
        Err(CompareError::Invalid { value, .. }) => assert_eq!(value, "1e308"),
        other => panic!("{other:?}"),
    }
    // Settings the controller does not have, or out of its range, name the
    // table and the field.
    let settings = edits::check(CASES, "settings", TINY, |e, text| match tune(text) {
        Err(CompareError::Settings { error, path }) => {
            assert_eq!(error.field, e.field, "{}: {error}", e.to);
            assert_eq!(path, "t.toml");
        }
        other => panic!("{}: {other:?}", e.to),
    });
    assert_eq!(settings, 3);
    // Unknown keys anywhere are refused, naming the key.
    let unknown = edits::check(CASES, "unknown", TINY, |e, text| {
        let err = tune(text).unwrap_err();
        assert!(
            matches!(err, CompareError::Parse { .. }) && err.to_string().contains(&e.says[0]),
            "{}: {err}",
            e.to
        );
    });
    assert_eq!(unknown, 6);
}
