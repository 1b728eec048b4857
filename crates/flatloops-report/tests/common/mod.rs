//! Synthetic results folders in the format of `docs/outputs.md`, so the
//! report crate is tested without running the simulator.

#![allow(dead_code)]

use std::fmt::Write as _;
use std::fs;
use std::path::{Path, PathBuf};

/// A fresh, empty temporary folder for one test.
pub fn temp_dir(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("flatloops-report-{tag}-{}", std::process::id()));
    let _ = fs::remove_dir_all(&d);
    fs::create_dir_all(&d).unwrap();
    d
}

/// A fresh temporary folder holding one flight, `flights/{stem}.csv`, with
/// the text `csv`.
pub fn one_flight(tag: &str, stem: &str, csv: &str) -> PathBuf {
    let d = temp_dir(tag);
    fs::create_dir_all(d.join("flights")).unwrap();
    fs::write(d.join("flights").join(format!("{stem}.csv")), csv).unwrap();
    d
}

/// Writes one helical flight: the reference is a helix of radius `r`
/// climbing at 0.2 m/s; the actual state starts off the reference and
/// converges as exp(-2t)·cos(3t). `inputs` is 6 (paper form) or 4
/// (realizable form).
pub fn write_flight(dir: &Path, name: &str, inputs: usize, samples: usize, r: f64) {
    let mut h: Vec<String> = vec!["t".into()];
    h.extend((1..=12).map(|i| format!("x{i}")));
    h.extend((1..=12).map(|i| format!("x{i}_ref")));
    h.extend((7..=12).map(|i| format!("x{i}_virt")));
    h.extend((1..=inputs).map(|i| format!("u{i}")));
    for c in [
        "v_paper",
        "v_paper_dot",
        "v_paper_bound",
        "v_cert",
        "v_cert_dot",
        "v_cert_bound",
    ] {
        h.push(c.into());
    }
    let mut s = h.join(",");
    s.push('\n');
    let w = 0.5;
    let tf = 20.0;
    let (mut v0p, mut v0c) = (0.0, 0.0);
    for k in 0..samples {
        let t = tf * k as f64 / (samples - 1) as f64;
        let (c, sn) = ((w * t).cos(), (w * t).sin());
        let p_ref = [r * c, r * sn, 0.2 * t, 0.0, 0.0, 0.3 * t.sin()];
        let v_ref = [-r * w * sn, r * w * c, 0.2, 0.0, 0.0, 0.3 * t.cos()];
        let e = (-2.0 * t).exp() * (3.0 * t).cos();
        let de = (-2.0 * t).exp() * (-2.0 * (3.0 * t).cos() - 3.0 * (3.0 * t).sin());
        let e0 = [0.5, -0.4, 0.3, 0.05, -0.05, 0.1];
        let x: Vec<f64> = (0..6).map(|i| p_ref[i] + e0[i] * e).collect();
        let xd: Vec<f64> = (0..6).map(|i| v_ref[i] + e0[i] * de).collect();
        let virt: Vec<f64> = (0..6).map(|i| v_ref[i] - 2.0 * e0[i] * e).collect();
        let mut row = vec![t];
        row.extend(&x);
        row.extend(&xd);
        row.extend(p_ref);
        row.extend(v_ref);
        row.extend(&virt);
        for j in 0..inputs {
            let base = if inputs == 4 && j == 0 { 400.0 } else { 0.0 };
            row.push(base + (j as f64 + 1.0) * (0.7 * t + j as f64).sin() * (1.0 + 4.0 * e.abs()));
        }
        let e1: f64 = (0..6).map(|i| (e0[i] * e).powi(2)).sum();
        let e2: f64 = (0..6).map(|i| (xd[i] - virt[i]).powi(2)).sum();
        let vp = 0.5 * (e1 + e2);
        let vc = 0.5 * e1 + 0.1 * e2;
        if k == 0 {
            v0p = vp;
            v0c = vc;
        }
        // The paper's bound is a little too fast (exceeded); the certificate's holds.
        let bp = v0p * (-4.2 * t).exp();
        let bc = 1.5 * v0c * (-3.0 * t).exp();
        row.extend([vp, -4.0 * vp, bp, vc, -3.5 * vc, bc]);
        let cells: Vec<String> = row.iter().map(|v| format!("{v:.9e}")).collect();
        s.push_str(&cells.join(","));
        s.push('\n');
    }
    let fdir = dir.join("flights");
    fs::create_dir_all(&fdir).unwrap();
    fs::write(fdir.join(format!("{name}.csv")), s).unwrap();
}

/// A JSON summary with the fields the simulator writes, plus one it does
/// not know about (to check it is ignored gracefully).
pub fn write_summary(dir: &Path, name: &str, mode: &str) {
    let json = format!(
        r#"{{
  "name": "{name}",
  "version": "0.1.0",
  "status": "completed",
  "conditions": {{
    "vehicle": {{"preset": "paper", "m": 40.0, "g": 10.0, "kx": 1.1, "ky": 1.1, "kz": 1.1, "ixx": 10.6}},
    "drag": "position (paper)",
    "gains": {{"k1": [2, 2, 2, 4, 4, 4], "k2": [3, 3, 3, 6, 6, 6]}},
    "step": 0.001,
    "control": "{mode}",
    "control_rate_hz": 1000,
    "sample_interval": 0.01
  }},
  "rmse": [0.001, 0.002, 0.003, 0.0001, 0.0002, 0.0003, 0.01, 0.02, 0.03, 0.001, 0.002, 0.003],
  "peak_u": [1.0, 2.0, 3.0, 4.0, 5.0, 6.0],
  "lyapunov": {{
    "paper": {{"rate": 4.0, "bound_held": false, "derivative_held": true, "max_bound_ratio": 2.1, "first_violation": 0.35}},
    "certificate": {{"rate": 3.0, "bound_held": true, "derivative_held": true, "max_bound_ratio": 0.9, "first_violation": null}}
  }},
  "a_field_from_the_future": {{"nested": [{{"x": 1}}]}}
}}"#
    );
    fs::write(dir.join("flights").join(format!("{name}.json")), json).unwrap();
}

/// Table II as Markdown and CSV, Table III as Markdown only.
pub fn write_tables(dir: &Path) {
    let mut md = String::from("# Table II\n\nTracking RMSE × 10⁻³, disturbance-free.\n\n| test | x1 | x2 | x3 | x4 | x5 | x6 |\n|---|---:|---:|---:|---:|---:|---:|\n");
    let mut csv = String::from("test,x1,x2,x3,x4,x5,x6\n");
    for t in 1..=4 {
        let vals: Vec<String> = (1..=6)
            .map(|i| format!("{:.4}", 0.1 * t as f64 + 0.01 * i as f64))
            .collect();
        let _ = writeln!(md, "| {t} | {} |", vals.join(" | "));
        let _ = writeln!(csv, "{t},{}", vals.join(","));
    }
    fs::write(dir.join("table2.md"), md).unwrap();
    fs::write(dir.join("table2.csv"), csv).unwrap();
    let md3 = "# Table III\n\nΔα = 20 % on Ky.\n\n| test | x1 | x2 |\n|---|---|---|\n| 1 | 0.5 | 0.6 |\n| 2 | 0.7 | 0.8 |\n";
    fs::write(dir.join("table3.md"), md3).unwrap();
}

/// A comparison table: 3 controllers × 3 disturbances × 2 seeds, text and
/// numeric columns in no particular order, plus one unknown text column.
pub fn write_compare(dir: &Path) {
    let mut s = String::from("controller,disturbance,seed,pos_rmse,att_rmse,peak_thrust,note\n");
    for (ci, c) in ["flatness", "pid", "se3"].iter().enumerate() {
        for (di, d) in ["none", "wind 5 m/s", "mass +20%"].iter().enumerate() {
            for seed in 0..2 {
                let _ = writeln!(
                    s,
                    "{c},{d},{seed},{:.5},{:.5},{:.2},ok",
                    0.01 * (1.0 + ci as f64) * (1.0 + di as f64) + 0.001 * seed as f64,
                    0.002 * (3.0 - ci as f64) * (1.0 + 0.5 * di as f64),
                    400.0 + 10.0 * (ci + di) as f64
                );
            }
        }
    }
    fs::write(dir.join("compare.csv"), s).unwrap();
}

/// A complete folder: two flights (paper form with summary, realizable form
/// without), both tables and a comparison.
pub fn full_fixture(tag: &str) -> PathBuf {
    let d = temp_dir(tag);
    write_flight(&d, "test1", 6, 2001, 2.0);
    write_summary(&d, "test1", "continuous");
    write_flight(&d, "real1", 4, 801, 1.0);
    write_tables(&d);
    write_compare(&d);
    d
}
