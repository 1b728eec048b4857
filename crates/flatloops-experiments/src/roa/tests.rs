use super::*;
use crate::compare::{fly_cells, CompareError};

#[allow(dead_code)]
#[path = "../../tests/common/edits.rs"]
mod edits;

/// Edits of [`spec`] that are refused, and what the error names.
const CASES: &str = include_str!("../../tests/cases/roa.toml");

const DEG_RAD: f64 = core::f64::consts::PI / 180.0;

fn spec(extra: &str) -> String {
    format!(
        r#"
vehicle = "paper"
drag_model = "velocity"
controllers = ["flatness"]
duration = 4.0
seed = 3
directions = 3
path = {{ kind = "hover", position = [0.0, 0.0, 10.0] }}
{extra}
[sizes]
position = [1.0]
attitude_deg = [20.0]
velocity = [2.0]
[convergence]
position = 0.1
attitude_deg = 5.0
window = 1.0
"#
    )
}

fn field_of(text: &str) -> String {
    match RoaSpec::from_toml(text, "r.toml") {
        Err(CompareError::Invalid { field, path, .. }) => {
            assert_eq!(path, "r.toml");
            field
        }
        other => panic!("expected a range error, got {other:?}"),
    }
}

#[test]
fn bad_fields_are_named() {
    let base = spec("");
    assert_eq!(edits::assert_fields(CASES, "invalid", &base, field_of), 8);
    // No size at all.
    let none = base
        .replace("position = [1.0]\n", "")
        .replace("attitude_deg = [20.0]\n", "")
        .replace("velocity = [2.0]\n", "");
    assert_eq!(field_of(&none), "sizes");
    // Unknown keys, in any table, are parse errors naming the key.
    let unknown = edits::check(CASES, "unknown", &base, |_, text| {
        let e = RoaSpec::from_toml(text, "r.toml").unwrap_err();
        assert!(e.to_string().contains("unknown field"), "{e}");
    });
    assert_eq!(unknown, 3);
    // A controller setting out of range names the table and the field.
    let e = RoaSpec::from_toml(
        &(base.replace("controllers = [\"flatness\"]\n", "")
            + "[controllers.flatness]\nk_position = [-1.0, 1.0, 1.0]\n"),
        "r.toml",
    )
    .unwrap_err();
    assert!(e.to_string().contains("k_position"), "{e}");
}

#[test]
fn initial_attitude_offsets_are_checked_in_comparisons_too() {
    let text = r#"
vehicle = "paper"
drag_model = "velocity"
duration = 1.0
[[flights]]
name = "h"
path = { kind = "hover", position = [0.0, 0.0, 10.0] }
initial_attitude = [0.0, 1.5707963267948966, 0.0]
[[disturbances]]
name = "nominal"
"#;
    match CompareSpec::from_toml(text, "c.toml") {
        Err(CompareError::Invalid { field, .. }) => {
            assert_eq!(field, "flights[0].initial_attitude[1]")
        }
        other => panic!("{other:?}"),
    }
    let yaw = text.replace("[0.0, 1.5707963267948966, 0.0]", "[0.0, 0.0, 4.0]");
    match CompareSpec::from_toml(&yaw, "c.toml") {
        Err(CompareError::Invalid { field, .. }) => {
            assert_eq!(field, "flights[0].initial_attitude[2]")
        }
        other => panic!("{other:?}"),
    }
    let v = text.replace(
        "initial_attitude = [0.0, 1.5707963267948966, 0.0]",
        "initial_velocity = [0.0, 101.0, 0.0]",
    );
    match CompareSpec::from_toml(&v, "c.toml") {
        Err(CompareError::Invalid { field, .. }) => {
            assert_eq!(field, "flights[0].initial_velocity[1]")
        }
        other => panic!("{other:?}"),
    }
}

#[test]
fn directions_are_unit_seeded_and_shared_by_every_size() {
    let s = RoaSpec::from_toml(&spec(""), "r.toml").unwrap();
    for axis in Axis::ALL {
        for k in 0..3 {
            let u = s.direction(axis, k);
            let n = (u[0] * u[0] + u[1] * u[1] + u[2] * u[2]).sqrt();
            assert!((n - 1.0).abs() < 1e-12);
            assert_eq!(u, s.direction(axis, k));
        }
        assert_ne!(s.direction(axis, 0), s.direction(axis, 1));
    }
    let mut other = s.clone();
    other.seed = 4;
    assert_ne!(
        s.direction(Axis::Position, 0),
        other.direction(Axis::Position, 0)
    );
    let starts = s.starts();
    assert_eq!(starts.len(), 9);
    for st in &starts {
        let u = s.direction(st.axis, st.direction);
        assert_eq!(st.offset, u.map(|x| st.size * x));
    }
}

/// The first sample of every start is the reference's state plus the
/// offset: position and velocity added, and on a level hover with zero yaw
/// the Euler angles are the attitude offset itself.
#[test]
fn every_offset_reaches_the_initial_state() {
    let s = RoaSpec::from_toml(&spec(""), "r.toml").unwrap();
    let compare = s.compare_spec();
    let starts = s.starts();
    let firsts = fly_cells(&compare, Log::Samples, None, |i, _, flight, _| {
        Ok((i, flight.samples[0]))
    })
    .unwrap();
    for (i, first) in firsts {
        let st = &starts[i];
        let x = &first.state.rigid;
        let (p, v) = (x.position, x.velocity);
        let want = st.offset;
        match st.axis {
            Axis::Position => {
                for k in 0..3 {
                    assert!((p[k] - [0.0, 0.0, 10.0][k] - want[k]).abs() < 1e-12);
                }
            }
            Axis::Velocity => {
                for k in 0..3 {
                    assert!((v[k] - want[k]).abs() < 1e-12);
                }
            }
            Axis::Attitude => {
                let (r, pi, y) = x.attitude.euler_angles();
                for (got, w) in [r, pi, y].into_iter().zip(want) {
                    assert!((got - w * DEG_RAD).abs() < 1e-12, "{got} vs {w}°");
                }
                // The attitude error at t = 0 is the rotation's angle.
                let angle = x.attitude.angle();
                assert!((first.attitude_error - angle).abs() < 1e-9);
            }
        }
    }
}

#[test]
fn the_rule_on_constructed_tails() {
    let c = Convergence {
        position: 0.1,
        attitude_deg: 5.0,
        window: 2.0,
    };
    let tail = |completed, finite, position, attitude_deg: f64| Tail {
        completed,
        finite,
        position,
        attitude: attitude_deg * DEG_RAD,
    };
    assert!(c.converged(&tail(true, true, 0.05, 4.0)));
    assert!(!c.converged(&tail(true, true, 0.1, 4.0)), "strictly below");
    assert!(!c.converged(&tail(true, true, 0.05, 5.0 + 1e-9)));
    assert!(!c.converged(&tail(false, true, 0.0, 0.0)), "stopped");
    assert!(!c.converged(&tail(true, false, 0.0, 0.0)), "non-finite");
}

/// Closed forms: a flight that starts on its (hover) reference stays on it
/// exactly, so it converges with zero error; a flight judged from t = 0
/// (window = duration) sees its initial error, the offset's size, which is
/// above the tolerance, so it cannot converge.
#[test]
fn on_the_path_converges_and_a_window_holding_the_start_does_not() {
    let on_path = r#"
vehicle = "paper"
drag_model = "velocity"
controllers = ["flatness", "pid", "se3", "backstepping", "smc"]
duration = 3.0
[[flights]]
name = "on"
path = { kind = "hover", position = [0.0, 0.0, 10.0] }
[[disturbances]]
name = "nominal"
"#;
    let compare = CompareSpec::from_toml(on_path, "c.toml").unwrap();
    let c = Convergence {
        position: 1e-12,
        attitude_deg: 1e-12,
        window: 3.0,
    };
    let tails = fly_cells(&compare, Log::Samples, None, |_, cell, flight, _| {
        Ok((cell.controller, Tail::of(&flight, 3.0, 3.0)))
    })
    .unwrap();
    for (name, t) in tails {
        assert_eq!((t.position, t.attitude), (0.0, 0.0), "{name}");
        assert!(c.converged(&t), "{name}");
    }

    let mut s = RoaSpec::from_toml(&spec(""), "r.toml").unwrap();
    s.convergence.window = s.duration;
    s.sizes.attitude_deg.clear();
    s.sizes.velocity.clear();
    let r = run_roa(&s, None).unwrap();
    assert_eq!(r.flights.len(), 3);
    for f in &r.flights {
        assert!(f.tail.position >= 1.0 - 1e-12, "{}", f.tail.position);
        assert!(!f.converged);
    }
    // The same flights judged over their last second converge.
    s.convergence.window = 1.0;
    let r = run_roa(&s, None).unwrap();
    assert!(r.flights.iter().all(|f| f.converged), "{:?}", r.flights);
}

#[test]
fn a_stopped_flight_does_not_converge() {
    // A flight stopped by the divergence guard has no tail, whatever its
    // samples were.
    let s = RoaSpec::from_toml(&spec(""), "r.toml").unwrap();
    let compare = s.compare_spec();
    let mut flight = fly_cells(&compare, Log::Samples, None, |_, _, f, _| Ok(f))
        .unwrap()
        .remove(0);
    flight.outcome = flatloops_sim::simulate::Outcome::Stopped(flatloops_sim::simulate::Stopped {
        t: 1.0,
        reason: flatloops_sim::simulate::StopReason::NonFiniteState,
        state: flight.samples[0].state,
    });
    let t = Tail::of(&flight, s.duration, s.convergence.window);
    assert!(!t.completed && t.position.is_infinite());
    assert!(!s.convergence.converged(&t));
}

#[test]
fn tables_count_every_flight_once() {
    let mut s = RoaSpec::from_toml(&spec(""), "r.toml").unwrap();
    s.controllers = Some(ControllerChoice::Names(vec![
        "flatness".into(),
        "smc".into(),
    ]));
    let r = run_roa(&s, None).unwrap();
    assert_eq!(r.flights.len(), 2 * 9);
    let cells = r.cells();
    assert_eq!(cells.len(), 2 * 3);
    assert_eq!(cells.iter().map(|c| c.flights).sum::<usize>(), 18);
    let converged = r.flights.iter().filter(|f| f.converged).count();
    assert_eq!(cells.iter().map(|c| c.converged).sum::<usize>(), converged);
    let csv = r.csv();
    assert_eq!(csv.lines().count(), 1 + 6);
    assert_eq!(r.flights_csv().lines().count(), 1 + 18);
    let md = r.markdown();
    assert!(md.contains("| size | flatness | smc |"), "{md}");
    // The same bits on one thread as on two.
    let one = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap()
        .install(|| run_roa(&s, None).unwrap());
    assert_eq!(one, r);
}
