//! The NMPC solve along a flight of the default helix (the circle of
//! `scenarios/compare.toml`: 2 m radius, 20 s period, 0.1 m/s climb), for
//! both presets, through the rotors, 1 kHz plant with the controller's own
//! 50 Hz solves, defaults (N = 20, h = 0.02 s).
//!
//! Before the divan benchmarks, `main` flies both presets from the helix
//! and from 0.77 m off it and prints the per-solve median and worst of the
//! iterations and the wall time, and the position RMSE; the benchmark then
//! times single solves at the states met along the flight from the offset
//! (each from the controller as it was there, so warm starts are as in
//! flight).
//!
//! Run with `cargo bench -p flatloops-sim --bench nmpc`.

use divan::black_box;
use flatloops::control::nmpc::{NmpcController, NmpcSettings};
use flatloops::control::settings::Settings;
use flatloops::control::{FlatReference, FlightController, RigidState};
use flatloops::quadrotor::mixer::Airframe;
use flatloops::trajectory::{Path, Reference};
use flatloops::{DragModel, Vehicle};
use flatloops_sim::plant::rigid::{rigid_state, Actuation, TruthPlant};

const DT: f64 = 1e-3;

fn reference(t: f64) -> FlatReference {
    FlatReference {
        position: Path::Helix(flatloops_sim::bench::circle_helix()).jet(t),
        yaw: [0.0; 5],
    }
}

fn preset(name: &str) -> (Vehicle, Airframe) {
    match name {
        "paper" => (Vehicle::paper(), Airframe::paper()),
        _ => (Vehicle::crazyflie(), Airframe::crazyflie()),
    }
}

/// One solve point: the controller just before a solve, and its inputs.
type Point = (NmpcController, f64, RigidState, FlatReference);

/// Flies 20 s from the reference's state moved by `offset` \[m\]; the solve
/// points, the reports and the position RMSE.
fn fly(name: &str, offset: [f64; 3]) -> (Vec<Point>, Vec<(usize, f64, bool)>, f64) {
    let (v, a) = preset(name);
    let mut c = NmpcController::new(v, DragModel::Velocity, NmpcSettings::for_vehicle(&v)).unwrap();
    let plant = TruthPlant::new(
        v,
        DragModel::Velocity,
        Actuation::Rotors {
            airframe: a,
            motor_lag: false,
        },
    )
    .unwrap();
    let mut x0 = plant.initial_state(&reference(0.0));
    x0.rigid.position += nalgebra::Vector3::from(offset);
    let mut x = x0.to_vector();
    let (mut points, mut reports, mut sq) = (Vec::new(), Vec::new(), 0.0);
    let n = 20_000;
    for i in 0..n {
        let t = i as f64 * DT;
        let s = rigid_state(&x);
        let r = reference(t);
        sq += (s.position - r.position.d[0]).norm_squared();
        let before = c;
        let solves = c.stats().solves;
        let cmd = c.control(t, DT, &s, &r);
        if c.stats().solves > solves {
            points.push((before, t, s, r));
            let rep = c.last_solve();
            reports.push((rep.iterations, rep.seconds, rep.converged));
        }
        plant.step(&mut x, &cmd.wrench, t, DT);
    }
    (points, reports, (sq / n as f64).sqrt())
}

fn median_max<T: Copy + PartialOrd>(mut v: Vec<T>) -> (T, T) {
    v.sort_by(|a, b| a.partial_cmp(b).expect("ordered"));
    (v[v.len() / 2], v[v.len() - 1])
}

fn main() {
    println!("| vehicle | start | solves | iterations median / worst | solve time median / worst | not converged | position RMSE |");
    println!("|---|---|---|---|---|---|---|");
    for (name, start, offset) in [
        ("paper", "on the helix", [0.0; 3]),
        ("paper", "0.77 m off", [0.5, -0.5, 0.3]),
        ("crazyflie", "on the helix", [0.0; 3]),
        ("crazyflie", "0.77 m off", [0.5, -0.5, 0.3]),
    ] {
        let (_, reports, rmse) = fly(name, offset);
        let (im, iw) = median_max(reports.iter().map(|r| r.0).collect());
        let (tm, tw) = median_max(reports.iter().map(|r| r.1).collect());
        let nc = reports.iter().filter(|r| !r.2).count();
        println!(
            "| {name} | {start} | {} | {im} / {iw} | {:.3} ms / {:.3} ms | {nc} | {rmse:.2e} m |",
            reports.len(),
            tm * 1e3,
            tw * 1e3
        );
    }
    divan::main();
}

#[divan::bench(args = ["paper", "crazyflie"], sample_count = 200, sample_size = 1)]
fn solve_along_the_helix(b: divan::Bencher, name: &str) {
    let (points, _, _) = fly(name, [0.5, -0.5, 0.3]);
    let mut i = 0;
    b.with_inputs(|| {
        i = (i + 1) % points.len();
        points[i]
    })
    .bench_local_values(|(mut c, t, x, r)| c.control(t, DT, black_box(&x), black_box(&r)));
}
