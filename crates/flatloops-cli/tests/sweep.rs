//! `flatloops sweep` and `flatloops merge` run as processes on a small spec:
//! results are written one line per run, a second run resumes (adds
//! nothing), shards merged equal the whole sweep, and a bad spec exits 2
//! writing nothing.

mod common;

use common::{bin, lines, ok, sweep_cmd, tmp, write_in, SMALL};
use std::path::Path;
use std::process::Output;

fn sweep(spec: &Path, out: &Path, extra: &[&str]) -> Output {
    sweep_cmd(spec, out, extra).output().unwrap()
}

#[test]
fn sweep_writes_resumes_and_shards_merge_to_the_whole() {
    let d = tmp("small");
    let spec = write_in(&d, "small.toml", SMALL);

    let full = d.join("full");
    let stdout = ok(&sweep(&spec, &full, &["--threads", "2"]));
    assert!(stdout.contains("4 flown"), "{stdout}");
    let results = full.join("results.jsonl");
    let first = lines(&results);
    assert_eq!(first.len(), 4);
    for (i, r) in first.iter().enumerate() {
        assert_eq!(r["index"].as_u64(), Some(i as u64));
        assert_eq!(r["status"], "ok", "{r}");
        for m in [
            "pos_rmse",
            "att_rmse",
            "max_pos_err",
            "peak_thrust",
            "max_tilt",
        ] {
            assert!(
                r["metrics"][m].as_f64().is_some_and(f64::is_finite),
                "{m}: {r}"
            );
        }
        assert!((r["metrics"]["flown"].as_f64().unwrap() - 1.0).abs() < 1e-9);
    }
    let summary = std::fs::read_to_string(full.join("summary.md")).unwrap();
    assert!(
        summary.contains("controller=pid, ky=40") && summary.contains("pos_rmse"),
        "{summary}"
    );

    // Again on the same folder: nothing left to fly, nothing added.
    let stdout = ok(&sweep(&spec, &full, &[]));
    assert!(stdout.contains("4 already done, 0 flown"), "{stdout}");
    assert_eq!(
        std::fs::read_to_string(&results).unwrap().lines().count(),
        4
    );
    assert_eq!(lines(&results), first);

    // Two shards on one thread each, merged: the same bits as the whole.
    let (a, b) = (d.join("a"), d.join("b"));
    ok(&sweep(&spec, &a, &["--shard", "1/2", "--threads", "1"]));
    ok(&sweep(&spec, &b, &["--shard", "2/2", "--threads", "1"]));
    assert_eq!(lines(&a.join("results.jsonl")).len(), 2);
    let merged = d.join("merged.jsonl");
    let o = bin()
        .arg("merge")
        .arg(&merged)
        .arg(a.join("results.jsonl"))
        .arg(b.join("results.jsonl"))
        .output()
        .unwrap();
    ok(&o);
    assert_eq!(lines(&merged), first);
    std::fs::remove_dir_all(&d).unwrap();
}

#[test]
fn bad_spec_exits_2_and_writes_nothing() {
    let d = tmp("bad");
    for (text, needle) in [
        // Neither a grid nor a random sample: the sweep's own message.
        ("seed = 1\n", "exactly one of [grid] or [random]"),
        // A parameter no flight reads.
        ("seed = 1\n[grid.parameters]\nmas = [10.0]\n", "`mas`"),
        // A controller that does not exist.
        (
            "seed = 1\n[grid.parameters]\ncontroller = [\"lqr\"]\n",
            "controller",
        ),
        // Out of range.
        ("seed = 1\n[grid.parameters]\nmass = [0.0, 200.0]\n", "mass"),
        // Disturbance axes: out of range, a bad name, a missing partner.
        (
            "seed = 1\n[grid.parameters]\nwind_speed = [5.0, 45.0]\n",
            "run 1: parameter `wind_speed` = 45: allowed in [0, 30] m/s",
        ),
        (
            "seed = 1\n[grid.parameters]\nfeedback = [\"ukf\"]\n",
            "allowed true, ekf, hinf, dkf",
        ),
        (
            "seed = 1\n[grid.parameters]\nfault_rotor = [2.0]\n",
            "`fault_rotor` = 2: allowed only with `fault_fraction`",
        ),
        // Controller settings: an unknown field, a value out of range, an
        // unknown controller's table.
        (
            "seed = 1\n[grid.parameters]\n\"controllers.se3.kp_gain*\" = [2.0]\n",
            "[controllers.se3] `kp_gain`: unknown field (allowed: compensate_disturbance, compensate_drag, kp,",
        ),
        (
            "seed = 1\n[grid.parameters]\n\"controllers.flatness.k_rate[0]\" = [1.0, -3.0]\n",
            "run 1: parameter `controllers.flatness.k_rate[0]` = -3: [controllers.flatness] `k_rate[0]`: -3 is out of range (allowed: finite and > 0)",
        ),
        (
            "seed = 1\n[grid.parameters]\nmass = [0.0]\n[controllers.lqr]\nk = 1.0\n",
            "bad.toml: sweep spec [controllers.lqr] ``: not a controller of the registry (allowed: flatness, pid",
        ),
    ] {
        let spec = write_in(&d, "bad.toml", text);
        let out = d.join("out");
        let o = sweep(&spec, &out, &[]);
        let stderr = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{text}: {stderr}");
        assert!(stderr.contains(needle), "{text}: {stderr}");
        assert!(!out.exists(), "{text}: wrote {}", out.display());
    }
    let o = sweep(&d.join("missing.toml"), &d.join("out"), &["--shard", "3/2"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(!d.join("out").exists());
    std::fs::remove_dir_all(&d).unwrap();
}

#[test]
fn merge_of_a_missing_file_or_into_a_folder_exits_2() {
    let d = tmp("merge-bad");
    let good = write_in(&d, "good.jsonl", "");
    for (out, input) in [
        (d.join("m.jsonl"), d.join("missing.jsonl")),
        (d.to_path_buf(), good.clone()),
    ] {
        let o = bin().arg("merge").arg(&out).arg(&input).output().unwrap();
        let stderr = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{}: {stderr}", out.display());
        assert!(stderr.contains("allowed"), "{stderr}");
    }
    assert!(!d.join("m.jsonl").exists());
    std::fs::remove_dir_all(&d).unwrap();
}

/// Killed half-way (SIGKILL, no chance to clean up) and started again with
/// the same command, a sweep completes the rest: its results equal those of
/// an uninterrupted sweep, with no run lost or repeated.
#[test]
fn killed_sweep_resumes_to_the_uninterrupted_result() {
    let many = format!(
        "seed = 5\n[fixed]\nduration = 5.0\n[random]\nruns = 100\n{}",
        include_str!("fixtures/random_controller_mass.toml")
    );
    let d = tmp("kill");
    let spec = write_in(&d, "spec.toml", many);
    let (killed, whole) = (d.join("killed"), d.join("whole"));
    let results = killed.join("results.jsonl");

    let mut child = bin()
        .arg("sweep")
        .arg(&spec)
        .arg("--out")
        .arg(&killed)
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    let start = std::time::Instant::now();
    loop {
        let n = std::fs::read_to_string(&results).map_or(0, |t| t.lines().count());
        if n >= 5 || start.elapsed().as_secs() > 120 {
            break;
        }
        std::thread::sleep(std::time::Duration::from_millis(5));
    }
    child.kill().unwrap();
    child.wait().unwrap();
    let done_before = std::fs::read_to_string(&results).unwrap().lines().count();
    assert!(
        (1..100).contains(&done_before),
        "the kill must land mid-sweep ({done_before} of 100 done)"
    );

    let out = ok(&sweep(&spec, &killed, &[]));
    assert!(!out.is_empty());
    ok(&sweep(&spec, &whole, &[]));
    let (a, b) = (lines(&results), lines(&whole.join("results.jsonl")));
    assert_eq!(a.len(), 100, "every run exactly once after the resume");
    assert_eq!(a, b, "resumed results equal the uninterrupted ones");
}

#[test]
fn series_writes_every_run_and_the_same_results() {
    let d = tmp("series");
    let spec = write_in(&d, "small.toml", SMALL);
    ok(&sweep(&spec, &d.join("plain"), &[]));
    ok(&sweep(&spec, &d.join("series"), &["--series"]));
    let strip = |p: &Path| -> Vec<serde_json::Value> {
        lines(p)
            .into_iter()
            .map(|mut v| {
                v.as_object_mut().unwrap().remove("elapsed_s");
                v
            })
            .collect()
    };
    assert_eq!(
        strip(&d.join("plain/results.jsonl")),
        strip(&d.join("series/results.jsonl"))
    );
    for i in 0..4 {
        let csv = d.join(format!("series/flights/sweep_{i:06}.csv"));
        let text = std::fs::read_to_string(&csv).unwrap();
        assert!(text.starts_with("t,x1,"), "{}", csv.display());
        assert_eq!(text.lines().count(), 1 + 1001);
    }
}
