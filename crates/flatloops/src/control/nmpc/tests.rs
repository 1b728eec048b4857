use super::*;
use crate::control::settings::FlightLimits;
use crate::trajectory::{EllipseHelix, Reference};
use nalgebra::UnitQuaternion;

fn setup() -> (NmpcController, RigidState, FlatReference) {
    let v = Vehicle::crazyflie();
    let c = NmpcController::new(
        v,
        DragModel::Velocity,
        NmpcSettings {
            horizon: 6,
            ..NmpcSettings::for_vehicle(&v)
        },
    )
    .unwrap();
    let r = FlatReference {
        position: EllipseHelix::circle(1.0, 5.0, 0.1, 1.0).jet(0.3),
        yaw: [0.2, 0.1, 0.0, 0.0, 0.0],
    };
    let x = RigidState {
        position: r.position.d[0] + Vector3::new(0.1, -0.05, 0.02),
        velocity: Vector3::new(0.2, 0.1, -0.1),
        attitude: UnitQuaternion::from_euler_angles(0.1, -0.05, 0.3),
        omega: Vector3::new(0.5, -0.2, 0.1),
    };
    (c, x, r)
}

/// The same, tilted past the tilt limit, so that its penalty acts.
fn tilted() -> (NmpcController, RigidState, FlatReference) {
    let (mut c, mut x, r) = setup();
    c.s.limits.tilt_max = 0.3;
    c.cos_tilt_max = c.s.limits.tilt_max.cos();
    x.attitude = UnitQuaternion::from_euler_angles(0.5, -0.2, 0.3);
    (c, x, r)
}

/// The gradient PANOC is given against central differences of the cost.
#[test]
fn cost_gradient_matches_central_differences() {
    for (c, x, r) in [setup(), tilted()] {
        check_gradient(&c, &x, &r);
    }
}

fn check_gradient(c: &NmpcController, x: &RigidState, r: &FlatReference) {
    let (x, r) = (*x, *r);
    let n = 4 * c.s.horizon;
    let z: Vec<f64> = (0..n)
        .map(|i| 1.0 + 0.1 * ((i as f64) * 0.77).sin())
        .collect();
    let (_, g) = c.cost_and_gradient(&x, &r, &z);
    for i in 0..n {
        let e = 1e-6;
        let mut zp = z.clone();
        let mut zm = z.clone();
        zp[i] += e;
        zm[i] -= e;
        let fd =
            (c.cost_and_gradient(&x, &r, &zp).0 - c.cost_and_gradient(&x, &r, &zm).0) / (2.0 * e);
        assert!(
            (fd - g[i]).abs() < 1e-6 * (1.0 + fd.abs()),
            "z[{i}]: {fd} vs {}",
            g[i]
        );
    }
}

#[test]
fn settings_are_validated() {
    let ok = NmpcSettings::default();
    assert!(ok.validate().is_ok());
    let cases = [
        (NmpcSettings { horizon: 0, ..ok }, "horizon"),
        (NmpcSettings { horizon: 65, ..ok }, "horizon"),
        (NmpcSettings { period: 0.0, ..ok }, "period"),
        (NmpcSettings { w_input: 0.0, ..ok }, "w_input"),
        (
            NmpcSettings {
                limits: FlightLimits {
                    thrust_max_ratio: 1.0,
                    ..ok.limits
                },
                ..ok
            },
            "limits.thrust_max_ratio",
        ),
        (
            NmpcSettings {
                max_iterations: 0,
                ..ok
            },
            "max_iterations",
        ),
        (
            NmpcSettings {
                limits: FlightLimits {
                    tilt_max: 1.6,
                    ..ok.limits
                },
                ..ok
            },
            "limits.tilt_max",
        ),
    ];
    for (s, f) in cases {
        assert_eq!(s.validate().unwrap_err().field, f);
    }
}
