//! Tests of the sweep's flight runner.

use super::*;

#[allow(dead_code)]
mod edits {
    include!("../../tests/common/edits.rs");
}

fn spec(text: &str) -> SweepSpec {
    SweepSpec::from_toml(text).unwrap()
}

#[test]
fn short_flights_give_finite_metrics() {
    let s = spec(
        "seed = 3\n[fixed]\nduration = 1.0\n[grid.parameters]\n\
         controller = [\"flatness\", \"pid\", \"se3\", \"backstepping\"]\nky = [0.0, 60.0]\n",
    );
    let r = FlightRunner::default();
    r.check(&s).unwrap();
    for i in 0..s.len() {
        let rec = r.run(&s.run(i), 0);
        assert_eq!(rec.status, RunStatus::Ok, "{:?}", rec.message);
        assert!(rec.metrics.values().all(|v| v.is_finite()), "{rec:?}");
        assert!((rec.metrics["flown"] - 1.0).abs() < 1e-9);
        assert!(rec.metrics["pos_rmse"] < 0.5, "{rec:?}");
    }
}

#[test]
fn nominal_run_matches_compare() {
    use crate::compare::{run_compare, CompareSpec};
    let mut base = CompareSpec::default_spec();
    base.duration = 1.0;
    base.controllers = Some(crate::compare::ControllerChoice::Names(vec!["se3".into()]));
    base.flights.truncate(1);
    base.disturbances.truncate(1);
    let row = &run_compare(&base).unwrap().rows[0];
    let s = spec("seed = 0\n[fixed]\ncontroller = \"se3\"\n[grid.parameters]\nmass = [0.0]\n");
    let rec = FlightRunner::new(base).run(&s.run(0), 0);
    assert_eq!(rec.metrics["pos_rmse"], row.position_rmse);
    assert_eq!(rec.metrics["peak_thrust"], row.peak_thrust);
}

#[test]
fn shipped_specs_validate() {
    let r = FlightRunner::default();
    let known = [
        ("table3_general.toml", 256),
        ("robustness_10k.toml", 10_000),
        ("wind.toml", 288),
        ("noise.toml", 180),
        ("gains.toml", 32),
    ];
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenarios/sweeps");
    let mut seen = Vec::new();
    for entry in std::fs::read_dir(&dir).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().and_then(|e| e.to_str()) != Some("toml") {
            continue;
        }
        let name = path.file_name().unwrap().to_str().unwrap().to_string();
        let text = std::fs::read_to_string(&path).unwrap();
        let s = SweepSpec::from_toml(&text).unwrap_or_else(|e| panic!("{name}: {e}"));
        r.check(&s).unwrap_or_else(|e| panic!("{name}: {e}"));
        if let Some((_, runs)) = known.iter().find(|(n, _)| *n == name) {
            assert_eq!(s.len(), *runs, "{name}");
        }
        seen.push(name);
    }
    for (n, _) in known {
        assert!(seen.iter().any(|s| s == n), "{n} is not shipped");
    }
}

fn short(base_duration: f64) -> FlightRunner {
    let mut base = CompareSpec::default_spec();
    base.duration = base_duration;
    FlightRunner::new(base)
}

#[test]
fn summary_flight_is_the_compare_cell() {
    let mut base = CompareSpec::default_spec();
    base.duration = 1.0;
    let truth = flatloops::Vehicle {
        mass: 0.6,
        ..base.vehicle.vehicle()
    };
    for c in CONTROLLER_NAMES {
        let d = DisturbSettings {
            seed: 5,
            wind: WindSettings {
                constant: [2.0, 0.0, 0.0],
                ..Default::default()
            },
            ..Default::default()
        };
        let cell = Cell {
            spec: &base,
            flight: &base.flights[2],
            truth,
            rotors: None,
            disturbance: "x",
            controller: c,
            settings: base.controller_settings(c).unwrap(),
            disturb: d,
        };
        let a = cell.fly_row(Log::Samples).unwrap();
        let b = cell.fly_row(Log::Summary).unwrap();
        assert_eq!(a, b, "{c}");
        assert!(a.max_tilt > 0.0);
    }
}

#[test]
fn series_are_written_and_change_no_metric() {
    let dir = std::env::temp_dir().join(format!("flatloops-sweep-series-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let mut base = CompareSpec::default_spec();
    base.duration = 0.5;
    let spec = SweepSpec::from_toml(
        "seed = 3\n[fixed]\nflight = \"circle\"\n[grid.parameters]\nmass = [10.0]\n",
    )
    .unwrap();
    let run = spec.run(0);
    let plain = FlightRunner::new(base.clone()).run(&run, 3);
    let written = FlightRunner::new(base).with_series(&dir).run(&run, 3);
    assert_eq!(plain, written);
    let csv = std::fs::read_to_string(dir.join("flights/sweep_000000.csv")).unwrap();
    assert!(csv.starts_with("t,x1,"));
    assert_eq!(csv.lines().count(), 1 + 501);
    let _ = std::fs::remove_dir_all(dir);
}

#[test]
fn every_disturbance_axis_reaches_the_flight() {
    let r = short(1.0);
    let base = r
        .run(
            &spec("seed = 0\n[grid.parameters]\nmass = [0.0]\n").run(0),
            1,
        )
        .metrics["pos_rmse"];
    for p in [
        "wind_speed = [8.0]",
        "gust_amplitude = [8.0]\ngust_start = 0.2",
        "w20 = [15.0]",
        "arm_length = [-20.0]",
        "thrust_coefficient = [-20.0]",
        "torque_coefficient = [50.0]",
        "fault_fraction = [0.3]\nfault_rotor = 2\nfault_time = 0.5",
        "delay_steps = [20.0]",
        "feedback = [\"ekf\"]\npos_noise = 0.05\nrate_hz = 100.0",
        "feedback = [\"hinf\"]\npos_noise = 0.05",
        "feedback = [\"dkf\"]\npos_noise = 0.05",
        "feedback = [\"ekf\"]\npos_noise = 0.01\nnoise_scale = 5.0",
    ] {
        let (grid, fixed) = p.split_once('\n').unwrap_or((p, ""));
        let s = spec(&format!(
            "seed = 0\n[fixed]\n{fixed}\n[grid.parameters]\n{grid}\n"
        ));
        r.check(&s).unwrap_or_else(|e| panic!("{p}: {e}"));
        let rec = r.run(&s.run(0), 1);
        assert_eq!(rec.status, RunStatus::Ok, "{p}: {:?}", rec.message);
        let e = rec.metrics["pos_rmse"];
        assert!(e.is_finite() && e != base, "{p}: {e} vs {base}");
        if p.starts_with("feedback") {
            assert!(rec.metrics["est_rmse"] > 0.0, "{p}");
        }
    }
}

#[test]
fn the_seed_drives_noise_and_turbulence() {
    let r = short(1.0);
    let s = spec(
        "seed = 0\n[fixed]\npos_noise = 0.02\nw20 = 7.7\n\
         [grid.parameters]\nfeedback = [\"ekf\"]\n",
    );
    let run = s.run(0);
    let a = r.run(&run, 7);
    assert_eq!(a, r.run(&run, 7));
    assert_ne!(a.metrics["pos_rmse"], r.run(&run, 8).metrics["pos_rmse"]);
    // Without noise or turbulence the seed does nothing.
    let calm = spec("seed = 0\n[grid.parameters]\nwind_speed = [3.0]\n").run(0);
    assert_eq!(r.run(&calm, 7), r.run(&calm, 8));
}

#[test]
fn noisy_sweeps_are_the_same_bits_on_one_thread_and_two() {
    use crate::sweep::{read_results, run_sweep, SweepOptions};
    let r = short(0.5);
    let s = spec(
        "seed = 9\n[fixed]\npos_noise = 0.03\natt_noise = 0.01\n\
         [random]\nruns = 8\n\
         [random.parameters.feedback]\ndist = \"choice\"\nvalues = [\"true\", \"ekf\", \"hinf\"]\n\
         [random.parameters.w20]\ndist = \"uniform\"\nlow = 0.0\nhigh = 10.0\n",
    );
    r.check(&s).unwrap();
    let dir = std::env::temp_dir().join(format!("flatloops-flights-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let mut outs = Vec::new();
    for threads in [1, 2] {
        let out = dir.join(format!("t{threads}.jsonl"));
        let _ = std::fs::remove_file(&out);
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| {
            run_sweep(&s, &out, &SweepOptions::default(), |run, seed| {
                r.run(run, seed)
            })
        })
        .unwrap();
        let mut v = read_results(&out).unwrap();
        v.sort_by_key(|x| x.index);
        outs.push(v.iter().map(|x| x.to_line()).collect::<Vec<_>>());
    }
    std::fs::remove_dir_all(&dir).unwrap();
    assert_eq!(outs[0].len(), 8);
    assert_eq!(outs[0], outs[1]);
}

#[test]
fn bad_parameters_are_named() {
    let r = FlightRunner::default();
    let base = "seed = 0\n[grid.parameters]";
    let cases = include_str!("../../tests/cases/sweep_flights.toml");
    let checked = edits::check(cases, "bad_parameters", base, |c, text| {
        let e = r.check(&spec(text)).unwrap_err();
        for n in &c.says {
            assert!(e.contains(n), "{}: `{n}` not in {e}", c.to);
        }
    });
    assert_eq!(checked, 15);
    let mut wrench = CompareSpec::default_spec();
    wrench.actuation = ActuationSpec::Wrench;
    let e = FlightRunner::new(wrench)
        .check(&spec("seed = 0\n[grid.parameters]\narm_length = [5.0]\n"))
        .unwrap_err();
    assert!(e.contains("arm_length") && e.contains("rotors"), "{e}");
}

/// Every controller of the registry is selectable, takes a
/// `[controllers.<name>]` table from the sweep spec, and flies.
#[test]
fn every_registry_controller_is_selectable_and_takes_a_table() {
    let names: Vec<String> = CONTROLLER_NAMES.iter().map(|n| format!("{n:?}")).collect();
    let tables: String = CONTROLLER_NAMES
        .iter()
        .map(|n| format!("[controllers.{n}]\nlimits = {{ tilt_max = 0.7 }}\n"))
        .collect();
    let s = spec(&format!(
        "seed = 1\n[fixed]\nduration = 0.2\n[grid.parameters]\ncontroller = [{}]\n{tables}",
        names.join(", ")
    ));
    let dir = std::env::temp_dir().join(format!("flatloops-sweep-all-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let r = FlightRunner::default().with_series(&dir);
    r.check(&s).unwrap();
    assert_eq!(s.len(), CONTROLLER_NAMES.len() as u64);
    for i in 0..s.len() {
        let run = s.run(i);
        let rec = r.run(&run, run.seed);
        assert_eq!(rec.status, RunStatus::Ok, "{:?}", rec.message);
        let json: serde_json::Value = serde_json::from_str(
            &std::fs::read_to_string(files::flight_json(&dir, &format!("sweep_{i:06}"))).unwrap(),
        )
        .unwrap();
        let name = CONTROLLER_NAMES[i as usize];
        assert_eq!(json["controller"], name);
        assert_eq!(json["settings"][name]["limits"]["tilt_max"], 0.7);
    }
    let _ = std::fs::remove_dir_all(dir);
}

/// A swept gain reaches the controller: recorded in the flight's
/// settings and changing its error.
#[test]
fn swept_gains_reach_the_controller() {
    let r = short(1.0);
    let s = spec(
        "seed = 0\n[fixed]\nflight = \"circle\"\n\"controllers.flatness.k_velocity[2]\" = 5.0\n\
         [grid.parameters]\n\"controllers.flatness.k_position*\" = [0.5, 1.0, 2.0]\n",
    );
    r.check(&s).unwrap();
    let mut rmse = Vec::new();
    for i in 0..s.len() {
        let run = s.run(i);
        let setup = r.setup(&run, 0).unwrap();
        let ControllerSettings::Flatness(f) = setup.settings else {
            panic!("{:?}", setup.settings)
        };
        let k = [1.0, 2.0, 4.0][i as usize];
        assert_eq!((f.k_position, f.k_velocity), ([k; 3], [4.0, 4.0, 5.0]));
        rmse.push(r.run(&run, 0).metrics["pos_rmse"]);
    }
    assert!(rmse[0] != rmse[1] && rmse[1] != rmse[2], "{rmse:?}");
    // The sweep spec's table sits under the parameters; a parameter sets
    // a whole array before one of its elements, and scales come last.
    let s = spec(
        "seed = 0\n[fixed]\n\"controllers.pid.pos_p[0]\" = 3.0\n\"controllers.pid.pos_p*\" = 2.0\n\
         [grid.parameters]\n\"controllers.pid.pos_p\" = [1.0]\ncontroller = [\"pid\"]\n\
         [controllers.pid]\npos_p = [9.0, 9.0, 9.0]\nvel_i_max = 0.5\n",
    );
    let ControllerSettings::Pid(p) = r.setup(&s.run(0), 0).unwrap().settings else {
        panic!()
    };
    assert_eq!((p.pos_p, p.vel_i_max), ([6.0, 2.0, 2.0], 0.5));
}

#[test]
fn bad_controller_settings_are_named() {
    let r = FlightRunner::default();
    for (text, names) in [
        (
            "[grid.parameters]\n\"controllers.flatness.k_pos\" = [1.0]",
            &["run 0", "controllers.flatness.k_pos", "k_position"][..],
        ),
        (
            "[grid.parameters]\n\"controllers.flatness.k_rate[1]\" = [1.0, -1.0]",
            &["run 1", "k_rate[1]", "-1", "> 0"],
        ),
        (
            "[grid.parameters]\n\"controllers.lqr.k\" = [1.0]",
            &["controllers.lqr.k", "flatness, pid"],
        ),
        (
            "[grid.parameters]\n\"controllers.se3.kp*\" = [\"big\"]",
            &["controllers.se3.kp*", "big", "factor"],
        ),
        (
            "[grid.parameters]\nmass = [0.0]\n[controllers.se3]\nlimits = { tilt_max = 3.0 }",
            &["controllers.se3", "limits.tilt_max", "3", "pi/2"],
        ),
    ] {
        let e = match SweepSpec::from_toml(&format!("seed = 0\n{text}\n")) {
            Ok(s) => r.check(&s).unwrap_err(),
            Err(e) => e.to_string(),
        };
        for n in names {
            assert!(e.contains(n), "{text}: `{n}` not in {e}");
        }
    }
    for (text, names) in [
        (
            "[controllers.lqr]\nk = 1.0",
            &["[controllers.lqr]", "flatness, pid"][..],
        ),
        (
            "[controllers.pid]\nvel_p_gain = 1.0",
            &["[controllers.pid]", "vel_p_gain", "vel_p"],
        ),
    ] {
        let e = SweepSpec::from_toml(&format!(
            "seed = 0\n[grid.parameters]\nmass = [0.0]\n{text}\n"
        ))
        .unwrap_err()
        .to_string();
        for n in names {
            assert!(e.contains(n), "{text}: `{n}` not in {e}");
        }
    }
}

/// Resume refuses a results file written with another controller table.
#[test]
fn resume_refuses_another_controller_table() {
    use crate::sweep::{run_sweep, SweepError, SweepOptions};
    let r = short(0.2);
    let text = |k: f64| {
        format!(
            "seed = 0\n[grid.parameters]\n\"controllers.flatness.k_rate*\" = [1.0, 1.5]\n\
             [controllers.flatness]\nk_position = [{k}, {k}, {k}]\n"
        )
    };
    let dir = std::env::temp_dir().join(format!("flatloops-resume-ctl-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let out = dir.join("results.jsonl");
    let _ = std::fs::remove_file(&out);
    let fly = |s: &SweepSpec| {
        run_sweep(s, &out, &SweepOptions::default(), |run, seed| {
            r.run(run, seed)
        })
    };
    let a = spec(&text(2.0));
    assert_eq!(fly(&a).unwrap().ran, 2);
    assert_eq!(fly(&a).unwrap().skipped, 2);
    let e = fly(&spec(&text(3.0))).unwrap_err();
    assert!(matches!(e, SweepError::Mismatch { .. }), "{e}");
    let _ = std::fs::remove_dir_all(dir);
}
