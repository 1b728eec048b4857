//! `flatloops roa`: a tiny region-of-attraction spec end to end, settings
//! from a separate file, and bad specs refused with status 2 naming the
//! field, nothing written.

mod common;

use common::{assert_edits_refused, bin, shipped, stderr, tmp, write_in};
use std::path::Path;
use std::process::Output;

/// The shipped paper spec cut down to two controllers, one size of each
/// kind, two directions and 4 s flights.
fn tiny() -> String {
    let s = shipped("region_of_attraction.toml")
        .replace("duration = 15.0", "duration = 4.0")
        .replace("directions = 8", "directions = 2")
        .replace(
            "position = [1.0, 2.0, 5.0, 10.0, 20.0, 40.0]",
            "position = [1.0, 40.0]",
        )
        .replace(
            "attitude_deg = [10.0, 30.0, 50.0, 70.0, 85.0]",
            "attitude_deg = [30.0]",
        )
        .replace("velocity = [1.0, 2.0, 5.0, 10.0, 20.0]", "velocity = [2.0]")
        .replace("window = 2.0", "window = 1.0");
    format!("controllers = [\"flatness\", \"pid\"]\n{s}")
}

/// `flatloops roa SPEC --out OUT` with `extra` arguments.
fn roa(spec: &Path, out: &Path, extra: &[&std::ffi::OsStr]) -> Output {
    bin()
        .arg("roa")
        .arg(spec)
        .arg("--out")
        .arg(out)
        .args(extra)
        .output()
        .unwrap()
}

#[test]
fn a_tiny_spec_writes_tables_figure_and_report() {
    let d = tmp("tiny");
    let spec = write_in(&d, "roa.toml", tiny());
    let out = d.join("out");
    let o = roa(&spec, &out, &[]);
    assert!(o.status.success(), "{}", stderr(&o));
    let csv = std::fs::read_to_string(out.join("roa.csv")).unwrap();
    let lines: Vec<&str> = csv.lines().collect();
    assert_eq!(
        lines[0],
        "controller,axis,size,unit,flights,converged,fraction"
    );
    // Two controllers × (two position sizes, one attitude, one velocity).
    assert_eq!(lines.len(), 1 + 2 * 4);
    // 1 m converges within 3 s; 40 m cannot (the position error after 4 s
    // is tens of metres whatever the controller: the tilt limit bounds the
    // acceleration to g).
    assert!(csv.contains("flatness,position,1,m,2,2,1.0000"), "{csv}");
    assert!(csv.contains("flatness,position,40,m,2,0,0.0000"), "{csv}");
    let flights = std::fs::read_to_string(out.join("roa_flights.csv")).unwrap();
    assert_eq!(flights.lines().count(), 1 + 2 * 4 * 2);
    let md = std::fs::read_to_string(out.join("roa.md")).unwrap();
    assert!(md.contains("| size | flatness | pid |"), "{md}");
    assert!(out.join("figures/roa_fraction.svg").is_file());
    let html = std::fs::read_to_string(out.join("report.html")).unwrap();
    assert!(html.contains("id=\"fig-roa_fraction\""));

    // Settings from a separate file replace the spec's controllers: a
    // flatness controller ten times slower no longer converges from 1 m in
    // 4 s.
    let slow = "vehicle = \"paper\"\n[controllers.flatness]\n\
                k_position = [0.2, 0.2, 0.2]\nk_velocity = [0.4, 0.4, 0.4]\n";
    let tables = write_in(&d, "tuned.toml", slow);
    let out2 = d.join("out2");
    let o = roa(
        &spec,
        &out2,
        &[
            "--controllers".as_ref(),
            tables.as_os_str(),
            "--no-report".as_ref(),
        ],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let csv = std::fs::read_to_string(out2.join("roa.csv")).unwrap();
    assert!(
        !csv.contains("pid"),
        "only the file's controllers fly: {csv}"
    );
    assert!(csv.contains("flatness,position,1,m,2,0,0.0000"), "{csv}");
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn bad_specs_exit_2_naming_the_field_and_write_nothing() {
    let d = tmp("bad");
    let cases = include_str!("cases/roa.toml");
    let refused =
        assert_edits_refused(cases, "bad", &tiny(), (&d, "bad.toml"), &[], |spec, out| {
            roa(spec, out, &[])
        });
    assert_eq!(refused.len(), 4);
    // A settings file with a field no controller has.
    let spec = write_in(&d, "good.toml", tiny());
    let tables = write_in(
        &d,
        "typo.toml",
        "vehicle = \"paper\"\n[controllers.flatness]\nk_pos = [1.0, 1.0, 1.0]\n",
    );
    let out = d.join("out-typo");
    let o = roa(&spec, &out, &["--controllers".as_ref(), tables.as_os_str()]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("typo.toml"), "{}", stderr(&o));
    assert!(stderr(&o).contains("`k_pos`"), "{}", stderr(&o));
    assert!(!out.exists());
    let _ = std::fs::remove_dir_all(&d);
}
