//! `flatloops tune` as a process on a tiny spec: it writes its four files,
//! a second run writes the same bytes, `compare` and `sweep --compare` fly
//! the tuned file through a compare spec's `settings` key, and a bad spec
//! exits 2 naming the field and writing nothing.

mod common;

use common::{assert_edits_refused, bin, compare_cmd, ok, refused, sweep_cmd, tmp, write_in};
use std::path::Path;
use std::process::Output;

/// The library tests' tiny spec: one-second hovers from an offset, two gains
/// of two controllers, ten evaluations each.
const TINY: &str = include_str!("../../flatloops-experiments/tests/data/tune_tiny.toml");

fn tune(spec: &Path, out: &Path) -> Output {
    bin()
        .arg("tune")
        .arg(spec)
        .arg("--out")
        .arg(out)
        .output()
        .unwrap()
}

const FILES: [&str; 4] = [
    "tuned.toml",
    "history.csv",
    "validation.md",
    "validation.csv",
];

#[test]
fn tune_writes_its_files_the_same_twice_and_compare_flies_them() {
    let d = tmp("tune");
    let spec = write_in(&d, "tune.toml", TINY);
    let (a, b) = (d.join("a"), d.join("b"));
    let stdout = ok(&tune(&spec, &a));
    assert!(stdout.contains("| flatness | tuned |"), "{stdout}");
    ok(&tune(&spec, &b));
    for f in FILES {
        let (x, y) = (
            std::fs::read(a.join(f)).unwrap(),
            std::fs::read(b.join(f)).unwrap(),
        );
        assert_eq!(x, y, "{f} differs between two runs");
    }
    let history = std::fs::read_to_string(a.join("history.csv")).unwrap();
    assert!(history.starts_with("controller,evaluation,cost,best_cost,"));
    // A header and at least the first simplex (three points) and one step.
    assert!(history.lines().count() > 4, "{history}");
    // Progress went to stderr (not a terminal here: one line a quarter).
    let o = tune(&spec, &b);
    assert!(
        common::stderr(&o).contains("tune flatness: "),
        "{}",
        common::stderr(&o)
    );

    // A compare spec takes the tuned file by its `settings` key.
    let text = include_str!("../../flatloops-experiments/tests/fixtures/compare_tuned.toml")
        .replace("settings = \"tuned.toml\"", "settings = \"a/tuned.toml\"");
    let compare = write_in(&d, "compare.toml", text);
    let out = d.join("cmp");
    ok(&compare_cmd(&compare, &out, &["--no-report", "--series"])
        .output()
        .unwrap());
    // The flight's summary records the tuned gains.
    let tuned = flatloops_experiments::compare::SettingsFile::load(&a.join("tuned.toml")).unwrap();
    let k = tuned.controllers["flatness"]["k_position"]
        .as_array()
        .unwrap()[0]
        .as_float()
        .unwrap();
    let summary: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(
            out.join("flights")
                .join("compare_0000_offset-2_mass+20%_flatness.json"),
        )
        .unwrap(),
    )
    .unwrap();
    assert_eq!(
        summary["settings"]["flatness"]["k_position"][0].as_f64(),
        Some(k)
    );
    // So does a sweep's base comparison.
    let sweep = write_in(
        &d,
        "sweep.toml",
        "seed = 1\n[grid.parameters]\ncontroller = [\"flatness\"]\n",
    );
    let o = sweep_cmd(
        &sweep,
        &d.join("sw"),
        &["--compare".as_ref(), compare.as_os_str()],
    )
    .output()
    .unwrap();
    ok(&o);
}

#[test]
fn a_bad_tune_spec_exits_2_naming_the_field_and_writes_nothing() {
    let d = tmp("bad");
    let cases = include_str!("cases/tune.toml");
    let refused_edits =
        assert_edits_refused(cases, "bad", TINY, (&d, "tune.toml"), &["tune.toml"], tune);
    assert_eq!(refused_edits.len(), 4);
    let e = refused(
        &tune(&d.join("missing.toml"), &d.join("out")),
        &["missing.toml"],
    );
    assert!(!d.join("out").exists(), "{e}");
}
