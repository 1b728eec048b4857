//! The `flatloops` binary run as a process on scenario files.
//!
//! A good file must give tables and files; each bad file must give a message
//! naming the field, exit status 2, and write nothing.

mod common;

use common::{
    assert_edits_refused, assert_out_refused, bin, compare_cmd, compare_in, compare_no_report,
    run_text, tmp,
};
use std::path::Path;

fn good() -> String {
    common::test1_short()
}

#[test]
fn good_scenario_writes_series_and_summary() {
    let d = tmp("good");
    let (o, out) = run_text(&d, &good());
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(
        stdout.contains("x12") && stdout.contains("Lyapunov"),
        "{stdout}"
    );
    let csv = std::fs::read_to_string(out.join("flights/test1.csv")).unwrap();
    let header = csv.lines().next().unwrap();
    assert!(
        header.starts_with("t,x1,x2") && header.ends_with("v_cert_bound"),
        "{header}"
    );
    assert_eq!(csv.lines().count(), 1 + 201, "2 s at 0.01 s, both ends");
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("flights/test1.json")).unwrap())
            .unwrap();
    assert_eq!(json["status"], "completed");
    assert_eq!(json["metrics"]["rmse"].as_array().unwrap().len(), 12);
    assert!(json["conditions"]["control"]
        .as_str()
        .unwrap()
        .starts_with("held"));
}

#[test]
fn reproduce_writes_both_tables() {
    let d = tmp("reproduce");
    let out = d.join("out");
    let o = bin()
        .arg("reproduce")
        .arg("--out")
        .arg(&out)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(stdout.contains("Table II") && stdout.contains("Table III"));
    for f in ["table2.md", "table2.csv", "table3.md", "table3.csv"] {
        assert!(out.join(f).is_file(), "{f}");
    }
    let t2 = std::fs::read_to_string(out.join("table2.csv")).unwrap();
    assert_eq!(t2.lines().count(), 9, "header and eight tests");
    let t3 = std::fs::read_to_string(out.join("table3.csv")).unwrap();
    assert_eq!(t3.lines().count(), 8, "header and 0..60 %");
    let flights = std::fs::read_dir(out.join("flights")).unwrap().count();
    assert_eq!(flights, 2 * 15);
}

fn assert_rejected(name: &str, text: &str, must_mention: &[&str]) {
    let d = tmp(name);
    let (o, out) = run_text(&d, text);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{name}: {err}");
    for m in must_mention {
        assert!(
            err.contains(m),
            "{name}: message {err:?} should mention {m:?}"
        );
    }
    assert!(!out.exists(), "{name}: nothing may be written");
}

#[test]
fn missing_field_is_named() {
    assert_rejected(
        "missing",
        &good().replace("duration = 2.0", ""),
        &["duration"],
    );
}

#[test]
fn wrong_type_is_named() {
    assert_rejected(
        "type",
        &good().replace("step = 0.001", "step = \"fast\""),
        &["step"],
    );
}

#[test]
fn negative_mass_is_named() {
    assert_rejected(
        "mass",
        &good().replace("preset = \"paper\"", "preset = \"paper\"\nmass = -40.0"),
        &["vehicle.mass", "-40", "(0, 1e4] kg"],
    );
}

#[test]
fn non_positive_gain_is_named() {
    assert_rejected(
        "gain",
        &good().replace("k1 = [2.0, 2.0, 2.0", "k1 = [2.0, 0.0, 2.0"),
        &["gains.k1[1]", "(0, 1e6]"],
    );
}

#[test]
fn non_positive_step_is_named() {
    assert_rejected(
        "step",
        &good().replace("step = 0.001", "step = -0.001"),
        &["simulation.step", "> 0"],
    );
}

#[test]
fn nan_is_named() {
    assert_rejected(
        "nan",
        &good().replace("climb_rate = 0.10", "climb_rate = nan"),
        &["trajectory.climb_rate", "NaN"],
    );
}

#[test]
fn unknown_field_is_named() {
    assert_rejected(
        "unknown",
        &good().replace("[gains]", "[gains]\nk3 = 1.0"),
        &["k3"],
    );
}

#[test]
fn sample_interval_not_dividing_the_duration_is_named() {
    // Samples at 0, 0.3, …, 1.8 and a last one at 2.0 would not be the
    // uniform t = kΔ, k = 0..N, that the RMSE and the summary state.
    assert_rejected(
        "interval",
        &good().replace("sample_interval = 0.01", "sample_interval = 0.3"),
        &[
            "simulation.sample_interval",
            "0.3",
            "whole fraction of the duration",
        ],
    );
    assert_rejected(
        "interval-long",
        &good().replace("sample_interval = 0.01", "sample_interval = 100.0"),
        &["simulation.sample_interval", "100"],
    );
}

#[test]
fn too_many_samples_are_refused_not_allocated() {
    // 1e6 s sampled every step is 1e9 samples held in memory: the tool must
    // refuse the file, not abort on a failed allocation.
    assert_rejected(
        "samples",
        &good()
            .replace("duration = 2.0", "duration = 1000000.0")
            .replace("sample_interval = 0.01", "sample_interval = 0.001"),
        &["simulation.sample_interval", "at most 1000000 samples"],
    );
}

#[test]
fn out_that_is_a_file_exits_2_before_flying() {
    assert_out_refused(
        "outfile",
        &good(),
        Path::to_path_buf,
        &["--out", "not a folder"],
    );
}

#[test]
fn bad_flag_exits_2() {
    let o = bin().arg("run").arg("--no-such-flag").output().unwrap();
    assert_eq!(o.status.code(), Some(2));
}

#[test]
fn singular_flight_stops_with_diagnostic_and_status_1() {
    // A pitch setpoint ramping through 90° drives the Euler-angle model into
    // its singularity; the flight must stop, name the time, and write no NaN.
    let text = good().replace(
        "[initial_error]",
        "[attitude]\npitch = { kind = \"ramp\", offset = 1.4, rate = 0.2 }\n\n[initial_error]",
    );
    let d = tmp("singular");
    let (o, out) = run_text(&d, &text);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(err.contains("singular") && err.contains("t = "), "{err}");
    let csv = std::fs::read_to_string(out.join("flights/test1.csv")).unwrap();
    assert!(
        !csv.to_lowercase().contains("nan") && !csv.contains("inf"),
        "no NaN/inf in the output"
    );
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("flights/test1.json")).unwrap())
            .unwrap();
    assert!(json["status"].as_str().unwrap().starts_with("stopped"));
    // The samples end at the stop, not at the scenario's duration.
    let samples = json["conditions"]["rmse_samples"].as_str().unwrap();
    assert!(
        samples.contains("until the flight stopped") && !samples.contains("both ends"),
        "{samples}"
    );
}

#[test]
fn compare_flies_the_default_spec_and_writes_the_table() {
    let d = tmp("compare");
    let out = d.join("out");
    let o = bin()
        .args(["compare", "--no-report", "--out"])
        .arg(&out)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let csv = std::fs::read_to_string(out.join("compare.csv")).unwrap();
    let mut lines = csv.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let ok = header
        .iter()
        .position(|h| *h == "ok")
        .expect("an `ok` column");
    let rows: Vec<&str> = lines.collect();
    assert_eq!(
        rows.len(),
        4 * 8 * 6,
        "flights x disturbances x controllers (six families)"
    );
    for r in rows {
        let v = r.split(',').nth(ok).unwrap();
        assert!(
            v == "true" || v == "yes",
            "a flight did not stay finite and within limits: {r}"
        );
    }
}

#[test]
fn bad_compare_spec_exits_2_and_writes_nothing() {
    let d = tmp("compare-bad");
    let spec = d.join("c.toml");
    let text = common::compare_text().replacen("duration = 20.0", "duration = -1.0", 1);
    std::fs::write(&spec, text).unwrap();
    let out = d.join("out");
    let o = compare_cmd(&spec, &out, &[]).output().unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains("duration"), "{err}");
    assert!(!out.exists());
}

#[test]
fn compare_with_a_flight_that_goes_non_finite_does_not_exit_0() {
    // Semi-axes of 1e300 m are finite and accepted by the spec, but the
    // flight's errors overflow at once. Its row is written (flown 1 ms, not
    // finite); the command must not report success.
    let d = tmp("compare-nonfinite");
    let text = common::compare_text()
        .replacen("duration = 20.0", "duration = 0.05", 1)
        .replacen("semi_axes = [2.0, 2.0]", "semi_axes = [1e300, 2.0]", 1);
    let (o, out) = compare_in(&d, &text, &[]);
    let err = String::from_utf8_lossy(&o.stderr);
    match o.status.code() {
        // Refused as a bad spec: nothing written.
        Some(2) => assert!(!out.exists(), "{err}"),
        // Flown: the stopped flights are named, and the table is kept.
        Some(1) => {
            assert!(err.contains("`circle`") && err.contains("stopped"), "{err}");
            assert!(out.join("compare.csv").exists());
        }
        c => panic!("status {c:?}: {err}"),
    }
}

#[test]
fn absurd_trajectory_size_is_named() {
    assert_rejected(
        "huge",
        &good().replace("semi_axes = [5.0, 5.0]", "semi_axes = [1e300, 5.0]"),
        &["trajectory.semi_axes[0]", "1e6"],
    );
}

#[test]
fn compare_series_writes_each_flight_in_the_time_series_form() {
    let d = tmp("compare-series");
    let (o, out) = compare_in(
        &d,
        "vehicle = \"paper\"\ndrag_model = \"velocity\"\ncontrollers = [\"pid\", \"se3\"]\n\
         duration = 0.5\n[[flights]]\nname = \"hover\"\n\
         path = { kind = \"hover\", position = [0.0, 0.0, 1.0] }\n\
         [[disturbances]]\nname = \"nominal\"\n",
        &["--series"],
    );
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    for name in [
        "compare_0000_hover_nominal_pid",
        "compare_0001_hover_nominal_se3",
    ] {
        let csv = std::fs::read_to_string(out.join("flights").join(format!("{name}.csv"))).unwrap();
        let header = csv.lines().next().unwrap();
        assert!(header.starts_with("t,x1,x2,x3,"), "{header}");
        assert!(header.ends_with("x12_ref,u1,u2,u3,u4"), "{header}");
        assert_eq!(csv.lines().count(), 1 + 501);
    }
}

/// A compare spec's `[controllers.<name>]` tables: a bad one exits 2 naming
/// the file, the table and the field, and writes nothing; a good one flies
/// with the settings, recorded in each flight's JSON summary.
#[test]
fn compare_controller_tables() {
    let d = tmp("compare-tables");
    let base = common::compare_text().replace("duration = 20.0", "duration = 0.2");
    let cases = include_str!("cases/cli.toml");
    let compare = |spec: &Path, out: &Path| compare_no_report(spec, out, &[]);
    let errs = assert_edits_refused(
        cases,
        "controller_tables",
        &base,
        (&d, "spec.toml"),
        &[],
        compare,
    );
    assert_eq!(errs.len(), 3);
    // The Python tests' small Crazyflie comparison, with a table for se3
    // in place of their list of controllers: se3 alone flies.
    let four = "controllers = [\"flatness\", \"pid\", \"se3\", \"backstepping\"]\n";
    let small = include_str!("fixtures/compare_crazyflie.toml");
    assert!(small.contains(four));
    let spec = small.replace(four, "") + "[controllers.se3]\nkp = [5.0, 5.0, 5.0]\n";
    let (o, out) = compare_in(&d, &spec, &["--series"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let json: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(out.join("flights/compare_0000_circle_nominal_se3.json")).unwrap(),
    )
    .unwrap();
    let s = &json["settings"]["se3"];
    assert_eq!(s["kp"], serde_json::json!([5.0, 5.0, 5.0]));
    // The rest are the Crazyflie's defaults, not the paper vehicle's.
    let cf = flatloops::control::ControllerSettings::for_vehicle(
        "se3",
        &flatloops::Vehicle::crazyflie(),
    )
    .unwrap();
    let flatloops::control::ControllerSettings::Se3(cf) = cf else {
        panic!()
    };
    assert_eq!(s["kv"], serde_json::json!(cf.kv));
    std::fs::remove_dir_all(&d).unwrap();
}
