//! `flatloops run` on the shipped flexible-joint scenarios: the files it
//! writes, the tracking error converging, and bad files refused (status 2,
//! naming the field, nothing written).

mod common;

use common::*;
use std::path::Path;

/// The time series as (header, rows).
fn series(path: &Path) -> (Vec<String>, Vec<Vec<f64>>) {
    let text = std::fs::read_to_string(path).unwrap();
    let mut lines = text.lines();
    let header = lines.next().unwrap().split(',').map(String::from).collect();
    let rows = lines
        .map(|l| l.split(',').map(|v| v.parse().unwrap()).collect())
        .collect();
    (header, rows)
}

#[test]
fn two_link_scenario_writes_its_files_and_converges() {
    let d = tmp("two");
    let (o, out) = run_text(&d, &shipped("flexible_joint.toml"));
    let text = ok(&o);
    assert!(text.contains("flexible_joint"), "{text}");
    let flights = out.join("flights");
    assert_eq!(
        names(&flights),
        ["flexible_joint.csv", "flexible_joint.json"]
    );
    assert!(out.join("report.html").is_file());
    assert!(names(&out.join("figures")).contains(&"flexible_joint_inputs.svg".to_string()));

    let (header, rows) = series(&flights.join("flexible_joint.csv"));
    assert_eq!(header.len(), 1 + 8 + 8 + 2);
    assert_eq!(header[1], "x1");
    assert_eq!(header[9], "x1_ref");
    assert_eq!(header[18], "u2");
    // 8 s at a sample every 10 ms, both ends.
    assert_eq!(rows.len(), 801);
    assert!(rows.iter().flatten().all(|v| v.is_finite()));
    // The link-angle errors start at the file's 0.1 and −0.1 rad and decay.
    let e = |r: &[f64], j: usize| r[1 + j] - r[9 + j];
    assert!((e(&rows[0], 0) - 0.1).abs() < 1e-12);
    assert!((e(&rows[0], 1) + 0.1).abs() < 1e-12);
    for r in &rows[rows.len() - 100..] {
        for j in 0..8 {
            assert!(e(r, j).abs() < 1e-6, "t = {}: e{j} = {}", r[0], e(r, j));
        }
    }

    let json: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(flights.join("flexible_joint.json")).unwrap(),
    )
    .unwrap();
    assert_eq!(json["status"], "completed");
    assert_eq!(json["conditions"]["parameters"]["links"], 2);
    assert_eq!(json["metrics"]["samples"], 801);
    let final_error = json["metrics"]["final_error"].as_array().unwrap();
    assert_eq!(final_error.len(), 8);
    assert!(final_error.iter().all(|v| v.as_f64().unwrap() < 1e-6));
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn one_link_scenario_with_held_control_converges() {
    let d = tmp("one");
    let text = shipped("flexible_joint_1link.toml").replace("duration = 8.0", "duration = 12.0");
    let (o, out) = run_text(&d, &text);
    ok(&o);
    let (header, rows) = series(&out.join("flights/flexible_joint_1link.csv"));
    assert_eq!(header.len(), 1 + 4 + 4 + 1);
    let e0 = |r: &[f64]| (r[1] - r[5]).abs();
    // Under a 1 kHz hold the error decays to a small floor, not to zero.
    let first = e0(&rows[0]);
    let last = rows[rows.len() - 100..]
        .iter()
        .map(|r| e0(r))
        .fold(0.0, f64::max);
    assert!((first - 0.1).abs() < 1e-12);
    assert!(last < 2e-3, "{last}");
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn bad_files_are_refused_naming_the_field() {
    let base = shipped("flexible_joint.toml");
    for (tag, from, to, field) in [
        ("links", "links = 2", "links = 3", "system.links"),
        (
            "stiffness",
            "stiffness = [100.0, 100.0]",
            "stiffness = [100.0, -1.0]",
            "system.stiffness[1]",
        ),
        ("gain", "k2 = [6.0, 6.0]", "k2 = [6.0]", "gains.k2"),
        (
            "unknown",
            "links = 2",
            "links = 2\ndamping = 1.0",
            "damping",
        ),
        (
            "error",
            "link_angle = [0.1, -0.1]",
            "link_angle = [0.1, 7.0]",
            "initial_error.link_angle[1]",
        ),
        ("step", "step = 0.001", "step = 0.0", "simulation.step"),
        (
            "kind",
            "kind = \"flexible_joint\"",
            "kind = \"rigid\"",
            "kind",
        ),
    ] {
        let d = tmp(&format!("bad-{tag}"));
        let text = base.replace(from, to);
        assert_ne!(text, base, "{tag}");
        let (o, out) = run_text(&d, &text);
        refused(&o, &[field]);
        assert!(!out.exists(), "{tag}: something was written");
        let _ = std::fs::remove_dir_all(&d);
    }
}
