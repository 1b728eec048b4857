//! The comparison spec: the shipped default is valid, every out-of-range
//! value is reported with its field's path, and a small comparison flies,
//! renders and is deterministic.

mod common;

use common::assert_compare_fields;
use flatloops_experiments::compare::{run_compare, CompareError, CompareSpec, DEFAULT_SPEC};

const SMALL: &str = r#"
vehicle = "paper"
drag_model = "velocity"
duration = 1.0

[[flights]]
name = "circle"
path = { kind = "helix", center = [0.0, 0.0], semi_axes = [2.0, 2.0], period = 20.0, phase = 0.0, climb_rate = 0.1, start_height = 1.0 }

[[disturbances]]
name = "nominal"

[[disturbances]]
name = "mass+20%"
mass = 20.0
"#;
const CASES: &str = include_str!("cases/compare_spec.toml");

#[test]
fn shipped_default_is_valid() {
    let spec = CompareSpec::from_toml(DEFAULT_SPEC, "scenarios/compare.toml").unwrap();
    assert_eq!(
        spec.controller_names(),
        flatloops::control::CONTROLLER_NAMES
    );
    assert!(spec.flights.iter().any(|f| f.name == "aggressive"));
    assert_eq!(CompareSpec::default_spec(), spec);
}

#[test]
fn bad_values_name_their_field() {
    assert_eq!(assert_compare_fields(SMALL, CASES, "bad_values"), 11);
    // The message names the field, the value and the range.
    let e = CompareSpec::from_toml(&SMALL.replacen("mass = 20.0", "mass = 300.0", 1), "t")
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("disturbances[1].mass") && e.contains("300") && e.contains("[-50, 100]"),
        "{e}"
    );
}

#[test]
fn unknown_and_missing_fields_are_parse_errors() {
    let unknown = SMALL.replacen("duration = 1.0", "duration = 1.0\nspeed = 3.0", 1);
    let e = CompareSpec::from_toml(&unknown, "t").unwrap_err();
    assert!(
        matches!(&e, CompareError::Parse { message, .. } if message.contains("speed")),
        "{e}"
    );
    let missing = SMALL.replacen("drag_model = \"velocity\"", "", 1);
    let e = CompareSpec::from_toml(&missing, "t").unwrap_err();
    assert!(
        matches!(&e, CompareError::Parse { message, .. } if message.contains("drag_model")),
        "{e}"
    );
    let bad_kind = SMALL.replacen("\"paper\"", "\"jumbo\"", 1);
    assert!(matches!(
        CompareSpec::from_toml(&bad_kind, "t"),
        Err(CompareError::Parse { .. })
    ));
}

#[test]
fn small_comparison_flies_renders_and_is_deterministic() {
    let spec = CompareSpec::from_toml(SMALL, "small").unwrap();
    let a = run_compare(&spec).unwrap();
    assert_eq!(a.rows.len(), 2 * flatloops::control::CONTROLLER_NAMES.len());
    for r in &a.rows {
        assert!(r.ok && r.finite && r.completed, "{r:?}");
        assert!(r.position_max < 0.5, "{r:?}");
    }
    // Nominal rows start on the reference and stay close to it.
    for r in a.rows.iter().filter(|r| r.disturbance == "nominal") {
        assert!(r.position_max < 1e-2, "{r:?}");
    }
    let b = common::on_threads(1, || run_compare(&spec).unwrap());
    assert_eq!(a, b, "same bits on one thread and many");
    let md = a.markdown();
    let rows = a.rows.len();
    assert_eq!(
        md.lines().filter(|l| l.starts_with("| circle")).count(),
        rows
    );
    let csv = a.csv();
    assert_eq!(csv.lines().count(), rows + 1);
    assert!(csv.lines().skip(1).all(|l| l.split(',').count() == 21));
    let dir = std::env::temp_dir().join(format!("flatloops-compare-{}", std::process::id()));
    let [m, c] = flatloops_experiments::compare::write_report(&dir, &a).unwrap();
    assert_eq!(std::fs::read_to_string(m).unwrap(), md);
    assert_eq!(std::fs::read_to_string(c).unwrap(), csv);
    let _ = std::fs::remove_dir_all(dir);
}

#[test]
fn hostile_timing_sizes_and_names_are_refused() {
    assert_eq!(assert_compare_fields(SMALL, CASES, "hostile"), 6);
}

/// `run_compare_writing` writes each flight's time series, and the per-axis
/// errors read back from it give the table's position figures: the largest
/// |(x1, x2, x3) − (x1_ref, x2_ref, x3_ref)| over the rows is `position_max`
/// (the control period is one step, so the rows are every step flown).
#[test]
fn compare_series_give_the_per_axis_errors_back() {
    use flatloops_experiments::compare::run_compare_writing;
    let spec = CompareSpec::from_toml(SMALL, "small.toml").unwrap();
    let dir = std::env::temp_dir().join(format!("flatloops-compare-series-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let written = run_compare_writing(&spec, Some(&dir)).unwrap();
    assert_eq!(
        written,
        run_compare(&spec).unwrap(),
        "writing changes nothing"
    );
    let mut names: Vec<String> = std::fs::read_dir(dir.join("flights"))
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.ends_with(".csv"))
        .collect();
    names.sort();
    assert_eq!(names.len(), written.rows.len());
    // Beside each series, its summary with the settings flown.
    for n in &names {
        assert!(
            dir.join("flights")
                .join(n.replace(".csv", ".json"))
                .is_file(),
            "{n}"
        );
    }
    assert_eq!(names[0], "compare_0000_circle_nominal_flatness.csv");
    let n = flatloops::control::CONTROLLER_NAMES.len();
    assert_eq!(
        names[n],
        format!("compare_{n:04}_circle_mass+20%_flatness.csv")
    );
    for (name, row) in names.iter().zip(&written.rows) {
        let text = std::fs::read_to_string(dir.join("flights").join(name)).unwrap();
        let mut lines = text.lines();
        let header: Vec<&str> = lines.next().unwrap().split(',').collect();
        let col = |c: &str| header.iter().position(|h| *h == c).unwrap();
        let (x, r) = (col("x1"), col("x1_ref"));
        let mut max: f64 = 0.0;
        let mut rows = 0;
        for l in lines {
            let v: Vec<f64> = l.split(',').map(|c| c.parse().unwrap()).collect();
            let e = (0..3)
                .map(|i| (v[x + i] - v[r + i]).powi(2))
                .sum::<f64>()
                .sqrt();
            max = max.max(e);
            rows += 1;
        }
        assert_eq!(rows, 1001, "{name}");
        assert!(
            (max - row.position_max).abs() <= 1e-12 * row.position_max,
            "{name}: {max} vs {}",
            row.position_max
        );
    }
    let _ = std::fs::remove_dir_all(dir);
}

/// Every controller of the registry flies in a comparison that does not
/// name its controllers, and takes a `[controllers.<name>]` table.
#[test]
fn every_registry_controller_is_compared_and_takes_a_table() {
    use flatloops::control::CONTROLLER_NAMES;
    let spec = CompareSpec::from_toml(SMALL, "small.toml").unwrap();
    assert_eq!(spec.controller_names(), CONTROLLER_NAMES);
    let tables: String = CONTROLLER_NAMES
        .iter()
        .map(|n| format!("[controllers.{n}]\nlimits = {{ thrust_max_ratio = 1.8 }}\n"))
        .collect();
    let text = format!("{SMALL}\n{tables}").replace("duration = 1.0", "duration = 0.2");
    let spec = CompareSpec::from_toml(&text, "tables.toml").unwrap();
    assert_eq!(spec.controller_names(), CONTROLLER_NAMES);
    let dir = std::env::temp_dir().join(format!("flatloops-compare-tables-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let rep = flatloops_experiments::compare::run_compare_writing(&spec, Some(&dir)).unwrap();
    assert_eq!(rep.rows.len(), 2 * CONTROLLER_NAMES.len());
    for (i, name) in CONTROLLER_NAMES.iter().enumerate() {
        assert_eq!(rep.rows[i].controller, *name);
        assert!(rep.rows[i].ok, "{name}");
        let stem = format!("compare_{i:04}_circle_nominal_{name}");
        let json: serde_json::Value = serde_json::from_str(
            &std::fs::read_to_string(dir.join("flights").join(format!("{stem}.json"))).unwrap(),
        )
        .unwrap();
        assert_eq!(json["settings"][name]["limits"]["thrust_max_ratio"], 1.8);
        assert_eq!(
            json["settings"][name]["limits"]["tilt_max"],
            std::f64::consts::FRAC_PI_4
        );
    }
    let _ = std::fs::remove_dir_all(dir);
}

/// A partial table keeps the defaults of the spec's vehicle, not the paper
/// vehicle's; a table changes the flight.
#[test]
fn tables_merge_over_the_vehicles_defaults() {
    use flatloops::control::ControllerSettings;
    let cf = SMALL.replace("vehicle = \"paper\"", "vehicle = \"crazyflie\"");
    let text = format!("{cf}\n[controllers.pid]\nvel_i_max = 0.25\n");
    let spec = CompareSpec::from_toml(&text, "cf.toml").unwrap();
    assert_eq!(spec.controller_names(), ["pid"]);
    let defaults =
        ControllerSettings::for_vehicle("pid", &flatloops::Vehicle::crazyflie()).unwrap();
    let (ControllerSettings::Pid(s), ControllerSettings::Pid(d)) =
        (spec.controller_settings("pid").unwrap(), defaults)
    else {
        panic!()
    };
    assert_eq!(
        s,
        flatloops::control::pid::PidSettings {
            vel_i_max: 0.25,
            ..d
        }
    );

    let short = SMALL.replace("duration = 1.0", "duration = 0.5");
    let plain = run_compare(
        &CompareSpec::from_toml(&format!("{short}\n[controllers.flatness]\n"), "a").unwrap(),
    )
    .unwrap();
    let stiff = run_compare(
        &CompareSpec::from_toml(
            &format!("{short}\n[controllers.flatness]\nk_position = [4.0, 4.0, 4.0]\n"),
            "b",
        )
        .unwrap(),
    )
    .unwrap();
    let list = run_compare(
        &CompareSpec::from_toml(&format!("controllers = [\"flatness\"]\n{short}"), "c").unwrap(),
    )
    .unwrap();
    assert_eq!(plain.rows, list.rows);
    assert_ne!(plain.rows[0].position_rmse, stiff.rows[0].position_rmse);
}

#[test]
fn bad_controller_tables_name_file_table_and_field() {
    for (table, names) in [
        (
            "[controllers.lqr]\nk = 1.0",
            &[
                "t.toml",
                "[controllers.lqr]",
                "flatness, pid, se3, backstepping",
            ][..],
        ),
        (
            "[controllers.se3]\nkp_gain = 1.0",
            &["t.toml", "[controllers.se3]", "`kp_gain`", "kp, kr, kv, kw"],
        ),
        (
            "[controllers.flatness]\nlimits = { tilt_max = 2.0 }",
            &[
                "t.toml",
                "[controllers.flatness]",
                "`limits.tilt_max`",
                "2",
                "(0, pi/2)",
            ],
        ),
        (
            "[controllers.backstepping]\ncompensate_drag = 1.0",
            &["t.toml", "[controllers.backstepping]", "bool"],
        ),
    ] {
        let e = CompareSpec::from_toml(&format!("{SMALL}\n{table}\n"), "t.toml").unwrap_err();
        assert!(matches!(e, CompareError::Settings { .. }), "{e}");
        let e = e.to_string();
        for n in names {
            assert!(e.contains(n), "{table}: `{n}` not in {e}");
        }
    }
    let e = CompareSpec::from_toml(
        &format!("controllers = [\"pid\", \"lqr\"]\n{SMALL}"),
        "t.toml",
    )
    .unwrap_err();
    assert!(
        e.to_string().contains("lqr") && e.to_string().contains("se3"),
        "{e}"
    );
}

/// The disturbance-rejection set: each file parses, carries the EKF's
/// disturbance states, and flies the controller variants it names.
#[test]
fn shipped_rejection_specs_are_valid() {
    let files = [
        (
            "compare_rejection.toml",
            include_str!("../../../scenarios/compare_rejection.toml"),
            vec!["flatness", "pid", "se3", "smc"],
        ),
        (
            "compare_rejection_plain.toml",
            include_str!("../../../scenarios/compare_rejection_plain.toml"),
            vec!["flatness"],
        ),
        (
            "compare_rejection_integral.toml",
            include_str!("../../../scenarios/compare_rejection_integral.toml"),
            vec!["flatness"],
        ),
        (
            "compare_rejection_dkf.toml",
            include_str!("../../../scenarios/compare_rejection_dkf.toml"),
            vec!["flatness"],
        ),
        (
            "compare_rejection_hinf.toml",
            include_str!("../../../scenarios/compare_rejection_hinf.toml"),
            vec!["flatness"],
        ),
        (
            "compare_rejection_dkf_suite.toml",
            include_str!("../../../scenarios/compare_rejection_dkf_suite.toml"),
            vec!["flatness"],
        ),
        (
            "compare_rejection_dkf_crazyflie.toml",
            include_str!("../../../scenarios/compare_rejection_dkf_crazyflie.toml"),
            vec!["flatness"],
        ),
    ];
    for (name, text, controllers) in files {
        let spec = CompareSpec::from_toml(text, name).unwrap();
        assert_eq!(spec.controller_names(), controllers, "{name}");
        assert!(
            spec.estimator.is_some_and(|e| e.disturbance.is_some()),
            "{name}"
        );
        assert_eq!(spec.disturbances.len(), 8, "{name}");
    }
}
