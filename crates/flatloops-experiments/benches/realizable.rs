//! Benchmarks of the four-input quadrotor: each controller's step, and one
//! realizable flight step (controller + mixer + RK4 on the rigid-body truth
//! plant with motor lag).
//!
//! Run with `cargo bench -p flatloops-experiments --bench realizable`.

use divan::black_box;
use flatloops::control::{ControllerSettings, CONTROLLER_NAMES};
use flatloops::control::{FlatReference, FlightController};
use flatloops::quadrotor::mixer::Airframe;
use flatloops::trajectory::{Path, Reference};
use flatloops::{DragModel, Vehicle};
use flatloops_sim::plant::rigid::{rigid_state, Actuation, TruthPlant};

fn main() {
    divan::main();
}

fn reference(t: f64) -> FlatReference {
    let path = Path::Helix(flatloops_sim::bench::circle_helix());
    FlatReference {
        position: path.jet(t),
        yaw: [0.0; 5],
    }
}

fn setup(name: &str) -> (flatloops::control::AnyController, TruthPlant) {
    let v = Vehicle::paper();
    let ctl = ControllerSettings::for_vehicle(name, &v)
        .expect("a registry name")
        .build(v, DragModel::Velocity)
        .expect("preset gains");
    let plant = TruthPlant::new(
        v,
        DragModel::Velocity,
        Actuation::Rotors {
            airframe: Airframe::paper(),
            motor_lag: true,
        },
    )
    .expect("valid vehicle");
    (ctl, plant)
}

#[divan::bench(args = CONTROLLER_NAMES)]
fn controller_step(b: divan::Bencher, name: &str) {
    let (mut ctl, plant) = setup(name);
    let r = reference(0.0);
    let x = rigid_state(&plant.initial_state(&r).to_vector());
    b.bench_local(|| ctl.control(0.0, 1e-3, black_box(&x), black_box(&r)));
}

#[divan::bench(args = CONTROLLER_NAMES)]
fn flight_step_with_mixer(b: divan::Bencher, name: &str) {
    let (mut ctl, plant) = setup(name);
    let r = reference(0.0);
    let mut x = plant.initial_state(&r).to_vector();
    let mut t = 0.0;
    b.bench_local(|| {
        let cmd = ctl.control(t, 1e-3, &rigid_state(&x), &reference(t));
        black_box(plant.step(&mut x, &cmd.wrench, t, 1e-3));
        t += 1e-3;
    });
}
