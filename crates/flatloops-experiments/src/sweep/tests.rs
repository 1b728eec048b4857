//! Sweep engine tests: determinism across thread counts, interruption and
//! resumption, sharding and merging, summaries, spec validation.
//!
//! The run function here flies a seeded Dryden turbulence for a few hundred
//! steps and reports statistics of it, so every metric is a float that
//! depends on the run's seed and parameters through real arithmetic: any
//! dependence on scheduling would show up in the bits.

use super::*;
use flatloops_sim::wind::{Dryden, DrydenSettings};
use std::collections::BTreeMap;
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};

fn temp_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("flatloops-sweep-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// A fresh folder `name` and the path of a results file `r.jsonl` in it.
fn results_in(name: &str) -> (PathBuf, PathBuf) {
    let dir = temp_dir(name);
    let out = dir.join("r.jsonl");
    (dir, out)
}

fn flight(run: &RunSpec, seed: u64) -> RunRecord {
    let w20 = run.number("w20").unwrap();
    let airspeed = run.number("airspeed").unwrap_or(5.0);
    let settings = DrydenSettings {
        altitude: 20.0,
        w20,
        airspeed,
        heading: 0.3,
    };
    let mut d = Dryden::new(&settings, 0.01, seed).unwrap();
    let (mut sum, mut peak) = (0.0, 0.0f64);
    for _ in 0..300 {
        let v = d.velocity();
        sum += v.norm_squared();
        peak = peak.max(v.norm());
        d.advance();
    }
    let mut metrics = vec![
        ("rms".to_string(), (sum / 300.0).sqrt()),
        ("peak".to_string(), peak),
    ];
    if run.text("controller") == Some("broken") {
        metrics.push(("nan".to_string(), f64::NAN));
    }
    RunRecord::ok(metrics)
}

/// Three Dryden intensities by two controllers, three repeats each, and a
/// limit on the peak speed.
fn grid_spec() -> SweepSpec {
    SweepSpec::from_toml(
        r#"
seed = 2024
[fixed]
airspeed = 4.0
[grid]
repeats = 3
[grid.parameters]
w20 = [0.0, 7.7, 15.4]
controller = ["paper", "broken"]
[limits]
peak = 3.0
"#,
    )
    .unwrap()
}

/// 40 random runs over the Dryden intensity, the airspeed and the controller.
fn random_spec() -> SweepSpec {
    SweepSpec::from_toml(
        r#"
seed = 7
[random]
runs = 40
[random.parameters.w20]
dist = "uniform"
low = 0.0
high = 15.0
[random.parameters.airspeed]
dist = "loguniform"
low = 1.0
high = 20.0
[random.parameters.controller]
dist = "choice"
values = ["paper", "pid"]
"#,
    )
    .unwrap()
}

/// The file's results, sorted by index, as their JSON lines.
fn sorted_lines(path: &std::path::Path) -> Vec<String> {
    read_results(path)
        .unwrap()
        .iter()
        .map(RunResult::to_line)
        .collect()
}

/// A fresh folder `name` and in it `full.jsonl`: the whole of `spec`,
/// flown uninterrupted on two threads.
fn flown_whole(name: &str, spec: &SweepSpec) -> (PathBuf, PathBuf) {
    let dir = temp_dir(name);
    let full = dir.join("full.jsonl");
    run_in_pool(2, spec, &full);
    (dir, full)
}

fn run_in_pool(threads: usize, spec: &SweepSpec, out: &std::path::Path) -> SweepReport {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap();
    pool.install(|| run_sweep(spec, out, &SweepOptions::default(), flight))
        .unwrap()
}

#[test]
fn grid_enumerates_every_combination() {
    let spec = grid_spec();
    assert_eq!(spec.len(), 18);
    let runs: Vec<RunSpec> = (0..spec.len()).map(|i| spec.run(i)).collect();
    // Last name (w20) fastest, repeats innermost.
    assert_eq!(runs[0].text("controller"), Some("paper"));
    assert_eq!(runs[0].number("w20"), Some(0.0));
    assert_eq!(runs[2].number("w20"), Some(0.0));
    assert_eq!(runs[3].number("w20"), Some(7.7));
    assert_eq!(runs[9].text("controller"), Some("broken"));
    assert!(runs.iter().all(|r| r.number("airspeed") == Some(4.0)));
    let mut seeds: Vec<u64> = runs.iter().map(|r| r.seed).collect();
    seeds.sort();
    seeds.dedup();
    assert_eq!(seeds.len(), 18, "every run has its own seed");
    assert_eq!(runs[5].seed, flatloops_sim::rng::run_seed(2024, 5));
    assert_eq!(spec.group_names(), ["controller", "w20"]);
}

#[test]
fn random_sample_is_seeded_and_in_range() {
    let spec = random_spec();
    for i in 0..spec.len() {
        let r = spec.run(i);
        assert_eq!(r, spec.run(i));
        let w = r.number("w20").unwrap();
        let a = r.number("airspeed").unwrap();
        assert!((0.0..15.0).contains(&w) && (1.0..20.0).contains(&a));
        assert!(matches!(r.text("controller"), Some("paper" | "pid")));
    }
    assert_ne!(spec.run(0).params, spec.run(1).params);
    let mut other = spec.clone();
    other.seed = 8;
    assert_ne!(spec.run(0).params, other.run(0).params);
}

#[test]
fn one_and_two_threads_give_identical_bits() {
    let dir = temp_dir("threads");
    for (name, spec) in [("grid", grid_spec()), ("random", random_spec())] {
        let (a, b) = (
            dir.join(format!("{name}-1.jsonl")),
            dir.join(format!("{name}-2.jsonl")),
        );
        let ra = run_in_pool(1, &spec, &a);
        let rb = run_in_pool(2, &spec, &b);
        assert_eq!((ra.ran, rb.ran), (spec.len(), spec.len()));
        let (la, lb) = (sorted_lines(&a), sorted_lines(&b));
        assert_eq!(la.len() as u64, spec.len());
        assert_eq!(la, lb, "{name}: results differ between 1 and 2 threads");
        // The raw files hold the same lines, in completion order.
        let raw = |p: &PathBuf| {
            let mut v: Vec<String> = std::fs::read_to_string(p)
                .unwrap()
                .lines()
                .map(str::to_string)
                .collect();
            v.sort();
            v
        };
        assert_eq!(raw(&a), raw(&b));
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn interrupted_sweep_resumes_to_the_uninterrupted_result() {
    let spec = random_spec();
    let (dir, full) = flown_whole("resume", &spec);
    let expected = sorted_lines(&full);

    // 1. Cancelled after some runs (as on Ctrl-C), then started again.
    let out = dir.join("cancelled.jsonl");
    let cancel = AtomicBool::new(false);
    let count = AtomicUsize::new(0);
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(2)
        .build()
        .unwrap();
    let first = pool
        .install(|| {
            run_sweep(
                &spec,
                &out,
                &SweepOptions {
                    cancel: Some(&cancel),
                    ..Default::default()
                },
                |r, s| {
                    if count.fetch_add(1, Ordering::SeqCst) >= 10 {
                        cancel.store(true, Ordering::SeqCst);
                    }
                    flight(r, s)
                },
            )
        })
        .unwrap();
    assert!(first.interrupted && first.ran < spec.len(), "{first:?}");
    let partial = sorted_lines(&out).len() as u64;
    assert_eq!(partial, first.ran);
    let second = run_in_pool(2, &spec, &out);
    assert_eq!(second.skipped, first.ran);
    assert_eq!(second.ran, spec.len() - first.ran);
    assert!(!second.interrupted);
    assert_eq!(sorted_lines(&out), expected);
    // Running once more does nothing.
    assert_eq!(run_in_pool(2, &spec, &out).ran, 0);

    // 2. Killed in the middle of writing a line: the partial line is dropped
    //    and that run flown again.
    let out = dir.join("killed.jsonl");
    let text = std::fs::read_to_string(&full).unwrap();
    let cut = text.len() - text.lines().last().unwrap().len() / 2 - 1;
    std::fs::write(&out, &text[..cut]).unwrap();
    let r = run_in_pool(2, &spec, &out);
    assert_eq!(r.ran, 1);
    assert_eq!(sorted_lines(&out), expected);
    assert!(std::fs::read_to_string(&out).unwrap().ends_with('\n'));

    // 3. A subset (one shard) first, then the whole sweep.
    let out = dir.join("subset.jsonl");
    let opts = SweepOptions {
        shard: Some("2/3".parse().unwrap()),
        ..Default::default()
    };
    let sub = run_sweep(&spec, &out, &opts, flight).unwrap();
    let r = run_in_pool(1, &spec, &out);
    assert_eq!(r.skipped, sub.ran);
    assert_eq!(sorted_lines(&out), expected);
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn shards_merge_to_the_full_sweep() {
    let spec = grid_spec();
    let (dir, full) = flown_whole("shards", &spec);
    let mut parts = Vec::new();
    let mut counted = 0;
    for k in 1..=4 {
        let p = dir.join(format!("shard-{k}.jsonl"));
        let opts = SweepOptions {
            shard: Some(Shard::new(k, 4).unwrap()),
            ..Default::default()
        };
        let r = run_sweep(&spec, &p, &opts, flight).unwrap();
        assert!(read_results(&p)
            .unwrap()
            .iter()
            .all(|x| x.index % 4 == k - 1));
        counted += r.ran;
        parts.push(p);
    }
    assert_eq!(
        counted,
        spec.len(),
        "shards are disjoint and cover the sweep"
    );
    let merged = dir.join("merged.jsonl");
    assert_eq!(merge(&parts, &merged).unwrap() as u64, spec.len());
    // The merged file is sorted by index and equals the full sweep's results.
    let merged_text = std::fs::read_to_string(&merged).unwrap();
    assert_eq!(merged_text, sorted_lines(&full).concat());
    // Merging overlapping inputs is fine when they agree …
    assert_eq!(
        merge(&[full.clone(), parts[0].clone()], &dir.join("m2.jsonl")).unwrap() as u64,
        spec.len()
    );
    // … and an error when they do not.
    let other = dir.join("other.jsonl");
    let mut changed = read_results(&parts[0]).unwrap();
    changed[0].metrics.insert("rms".into(), -1.0);
    std::fs::write(&other, changed[0].to_line()).unwrap();
    assert!(matches!(
        merge(&[parts[0].clone(), other], &dir.join("m3.jsonl")),
        Err(SweepError::Conflict { .. })
    ));
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn resuming_with_another_spec_is_refused() {
    let (dir, out) = results_in("mismatch");
    let spec = grid_spec();
    run_sweep(
        &spec,
        &out,
        &SweepOptions {
            shard: Some(Shard::new(1, 5).unwrap()),
            ..Default::default()
        },
        flight,
    )
    .unwrap();
    let mut other = spec.clone();
    other.seed += 1;
    let e = run_sweep(&other, &out, &SweepOptions::default(), flight).unwrap_err();
    assert!(matches!(e, SweepError::Mismatch { index: 0, .. }), "{e}");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_panicking_run_is_recorded_and_the_sweep_goes_on() {
    let (dir, out) = results_in("panic");
    let spec = grid_spec();
    let r = run_sweep(&spec, &out, &SweepOptions::default(), |run, seed| {
        if run.index == 4 {
            panic!("boom at {}", run.index);
        }
        flight(run, seed)
    })
    .unwrap();
    assert_eq!(r.ran, spec.len());
    let results = read_results(&out).unwrap();
    assert_eq!(results[4].status, RunStatus::Failed);
    assert_eq!(results[4].message.as_deref(), Some("panic: boom at 4"));
    assert_eq!(results[3].status, RunStatus::Ok);
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn summary_statistics_per_group() {
    let spec = grid_spec();
    let mk = |index: u64, controller: &str, rms: f64, status| RunResult {
        index,
        seed: 0,
        params: [(
            "controller".to_string(),
            ParamValue::Text(controller.into()),
        )]
        .into(),
        status,
        message: None,
        metrics: [("rms".to_string(), rms)].into(),
    };
    let mut results: Vec<RunResult> = (0..20)
        .map(|i| mk(i, "a", (i + 1) as f64, RunStatus::Ok))
        .collect();
    results.push(mk(20, "b", f64::NAN, RunStatus::Ok));
    results.push(mk(21, "b", 2.0, RunStatus::Ok));
    results.push(mk(22, "b", 1.0, RunStatus::Diverged));
    let limits: BTreeMap<String, f64> = [("rms".to_string(), 10.0)].into();
    let s = summarize(&results, &["controller".to_string()], &limits);
    assert_eq!(s.len(), 2);
    let a = &s[0];
    assert_eq!(a.runs, 20);
    let m = a.metrics["rms"];
    // Values 1..=20: mean 10.5, p50 10.5, p95 at h = 19·0.95 = 18.05 → 19.05.
    assert_eq!((m.count, m.mean, m.p50, m.max), (20, 10.5, 10.5, 20.0));
    assert!((m.p95 - 19.05).abs() < 1e-12);
    assert_eq!(a.finite_fraction, 1.0);
    assert_eq!(a.within_limits_fraction, 0.5);
    let b = &s[1];
    assert_eq!(b.runs, 3);
    assert_eq!(b.metrics["rms"].count, 2);
    assert!((b.finite_fraction - 1.0 / 3.0).abs() < 1e-15);
    assert!((b.within_limits_fraction - 1.0 / 3.0).abs() < 1e-15);
    let md = to_markdown(&s);
    assert!(md.contains("| controller=a | 20 |"));
    // A real sweep's summary uses the spec's groups and limits.
    let (dir, out) = results_in("summary");
    run_sweep(&spec, &out, &SweepOptions::default(), flight).unwrap();
    let s = summarize(
        &read_results(&out).unwrap(),
        &spec.group_names(),
        &spec.limits,
    );
    assert_eq!(s.len(), 6);
    assert!(s.iter().all(|g| g.runs == 3));
    // "broken" reports a NaN metric: never finite.
    for g in &s {
        let broken = g.group["controller"] == ParamValue::Text("broken".into());
        assert_eq!(g.finite_fraction, if broken { 0.0 } else { 1.0 });
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn non_finite_metrics_round_trip_as_null() {
    let r = RunResult {
        index: 3,
        seed: 9,
        params: BTreeMap::new(),
        status: RunStatus::Diverged,
        message: Some("t = 1.2 s: theta = 1.57".into()),
        metrics: [("a".to_string(), f64::INFINITY), ("b".to_string(), 0.1)].into(),
    };
    let line = r.to_line();
    assert!(line.contains("\"a\":null") && line.ends_with('\n'));
    let back: RunResult = serde_json::from_str(&line).unwrap();
    assert!(back.metrics["a"].is_nan());
    assert_eq!(back.metrics["b"], 0.1);
    assert_eq!(back.to_line(), line);
}

#[test]
fn shard_parsing() {
    let s: Shard = "3/8".parse().unwrap();
    assert_eq!(s, Shard { k: 3, n: 8 });
    assert!(s.contains(2) && s.contains(10) && !s.contains(3));
    assert_eq!(s.to_string(), "3/8");
    for bad in ["0/4", "5/4", "1/0", "a/b", "3"] {
        assert!(bad.parse::<Shard>().is_err(), "{bad}");
    }
}

#[test]
fn bad_specs_name_the_field_value_and_allowed() {
    let field = |text: &str| match SweepSpec::from_toml(text) {
        Err(SweepError::Spec { field, .. }) => field,
        other => panic!("expected a field error, got {other:?}"),
    };
    assert_eq!(field("seed = 1\n"), "grid, random");
    assert_eq!(
        field("seed = 1\n[grid.parameters]\nw = []\n"),
        "grid.parameters.w"
    );
    assert_eq!(
        field("seed = 1\n[grid]\nrepeats = 0\n[grid.parameters]\nw = [1]\n"),
        "grid.repeats"
    );
    assert_eq!(
        field("seed = 1\n[random]\nruns = 5\n[random.parameters.w]\ndist = \"uniform\"\nlow = 2\nhigh = 1\n"),
        "random.parameters.w.high"
    );
    assert_eq!(
        field("seed = 1\n[fixed]\nw = 1\n[grid.parameters]\nw = [1]\n"),
        "fixed.w"
    );
    assert_eq!(
        field("seed = 1\ngroup_by = [\"x\"]\n[grid.parameters]\nw = [1]\n"),
        "group_by[0]"
    );
    let e = SweepSpec::from_toml("seed = 1\n[random]\nruns = 0\nparameters = {}\n").unwrap_err();
    assert_eq!(
        e.to_string(),
        "sweep spec field `random.runs` = 0: allowed an integer from 1 to 1000000000"
    );
    // Unknown fields are refused, at the top and inside a distribution.
    assert!(matches!(
        SweepSpec::from_toml("seed = 1\nthreads = 4\n[grid.parameters]\nw = [1]\n"),
        Err(SweepError::Parse(_))
    ));
    assert!(matches!(
        SweepSpec::from_toml(
            "seed = 1\n[random]\nruns = 5\n[random.parameters.w]\ndist = \"normal\"\nmean = 0\nstd = 1\nsigma = 2\n"
        ),
        Err(SweepError::Parse(_))
    ));
}
