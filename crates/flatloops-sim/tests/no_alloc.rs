//! The hot loop allocates nothing: a counting global allocator watches a
//! controller evaluation plus an RK4 step, repeated, and a whole flight run
//! (whose sink does not allocate).

use flatloops_sim::bench::{paper_setup, PaperSetup};
use flatloops_sim::integrate::rk4_step;

mod counting;

#[test]
fn control_step_and_flight_allocate_nothing() {
    let PaperSetup {
        flight, mut x, sp, ..
    } = paper_setup();
    let (n, allocs) = counting::allocations(|| {
        for _ in 0..1000 {
            let u = flight.controller.control(&x, &sp).unwrap().u;
            x = rk4_step(&mut |_, s| flight.plant.derivative(s, &u), 0.0, &x, 1e-3).unwrap();
        }
        let mut n = 0usize;
        assert!(flight.run(|_| n += 1).1.is_completed());
        n
    });
    assert!(n > 0);
    assert_eq!(allocs, 0, "allocations in the hot loop");
}

/// The four-input loop of `flatloops compare`: each controller's step, the
/// mixer and an RK4 step of the rigid-body plant with rotor lag.
#[test]
fn realizable_step_with_mixer_allocates_nothing() {
    use flatloops::control::backstepping::{BacksteppingController, BacksteppingSettings};
    use flatloops::control::flatness::{FlatnessController, FlatnessSettings};
    use flatloops::control::pid::{PidController, PidSettings};
    use flatloops::control::se3::{Se3Controller, Se3Settings};
    use flatloops::control::{FlatReference, FlightController};
    use flatloops::quadrotor::mixer::Airframe;
    use flatloops::trajectory::Reference;
    use flatloops::{DragModel, Vehicle};
    use flatloops_sim::plant::rigid::{rigid_state, Actuation, TruthPlant};

    let v = Vehicle::paper();
    let drag = DragModel::Velocity;
    let helix = flatloops_sim::bench::circle_helix();
    let reference = |t: f64| FlatReference {
        position: helix.jet(t),
        yaw: [0.0; 5],
    };
    let plant = TruthPlant::new(
        v,
        drag,
        Actuation::Rotors {
            airframe: Airframe::paper(),
            motor_lag: true,
        },
    )
    .unwrap();
    let mut flatness = FlatnessController::new(v, drag, FlatnessSettings::for_vehicle(&v)).unwrap();
    let mut pid = PidController::new(v, DragModel::Velocity, PidSettings::default()).unwrap();
    let mut se3 = Se3Controller::new(v, drag, Se3Settings::default()).unwrap();
    let mut back = BacksteppingController::new(v, drag, BacksteppingSettings::default()).unwrap();
    let controllers: [&mut dyn FlightController; 4] =
        [&mut flatness, &mut pid, &mut se3, &mut back];
    for ctl in controllers {
        let mut x = plant.initial_state(&reference(0.0)).to_vector();
        x[0] += 0.3; // off the reference, so every branch of the laws runs
        let ((), allocs) = counting::allocations(|| {
            for k in 0..2000 {
                let t = k as f64 * 1e-3;
                let cmd = ctl.control(t, 1e-3, &rigid_state(&x), &reference(t));
                plant.step(&mut x, &cmd.wrench, t, 1e-3);
            }
        });
        assert!(x.iter().all(|c| c.is_finite()), "{}", ctl.name());
        assert_eq!(allocs, 0, "{}: allocations in the hot loop", ctl.name());
    }
}
