//! Reference commands of the registry's controllers, for checking other
//! front-ends (the Python package's tests) against the library bit for bit.
//!
//! Reads one JSON document on stdin:
//!
//! ```json
//! {"controller": "flatness", "vehicle": "crazyflie", "drag_model": "velocity",
//!  "settings": {"k_position": [3.0, 3.0, 2.0]},
//!  "calls": [{"t": 0.0, "dt": 0.001, "state": [13 numbers], "reference": [[x, y, z, yaw] x 5]}]}
//! ```
//!
//! and flies the calls in order on one controller (its memory carried from
//! call to call, as in a flight): the state is `[p, v, q = (w, x, y, z), ω]`
//! (the quaternion normalised as the plant does), the reference's row k the
//! k-th derivative of position and yaw. Writes `{"commands": [{"thrust": …,
//! "torque": […], "status": code}]}` on stdout, every number written so
//! that it reads back to the same bits ([`Status::code`] for the status).
//!
//! ```text
//! cargo run --release -p flatloops-experiments --example controller_commands < calls.json
//! ```
//!
//! [`Status::code`]: flatloops::control::Status::code

use flatloops::control::{FlatReference, FlightController};
use flatloops::params::Preset;
use flatloops::trajectory::Jet;
use flatloops::DragModel;
use flatloops_sim::plant::rigid::{rigid_state, PlantVector};
use nalgebra::Vector3;
use serde::Deserialize;
use std::io::Read;
use std::process::ExitCode;

#[derive(Deserialize)]
struct Call {
    t: f64,
    dt: f64,
    state: [f64; 13],
    reference: [[f64; 4]; 5],
}

#[derive(Deserialize)]
struct Input {
    controller: String,
    vehicle: Preset,
    drag_model: DragModel,
    #[serde(default)]
    settings: Option<toml::Table>,
    calls: Vec<Call>,
}

fn main() -> ExitCode {
    match commands() {
        Ok(out) => {
            println!("{out}");
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::from(2)
        }
    }
}

fn commands() -> Result<String, String> {
    let mut text = String::new();
    std::io::stdin()
        .read_to_string(&mut text)
        .map_err(|e| e.to_string())?;
    let input: Input = serde_json::from_str(&text).map_err(|e| e.to_string())?;
    let vehicle = input.vehicle.vehicle();
    let settings = flatloops_experiments::controllers::resolve(
        &input.controller,
        &vehicle,
        input.settings.as_ref(),
    )
    .map_err(|e| e.to_string())?;
    let mut ctl = settings
        .build(vehicle, input.drag_model)
        .map_err(|e| e.to_string())?;
    let commands: Vec<serde_json::Value> = input
        .calls
        .iter()
        .map(|c| {
            let mut x = PlantVector::zeros();
            x.as_mut_slice()[..13].copy_from_slice(&c.state);
            let r = FlatReference {
                position: Jet {
                    d: core::array::from_fn(|k| {
                        Vector3::new(c.reference[k][0], c.reference[k][1], c.reference[k][2])
                    }),
                },
                yaw: core::array::from_fn(|k| c.reference[k][3]),
            };
            let cmd = ctl.control(c.t, c.dt, &rigid_state(&x), &r);
            serde_json::json!({
                "thrust": cmd.wrench.thrust,
                "torque": [cmd.wrench.torque[0], cmd.wrench.torque[1], cmd.wrench.torque[2]],
                "status": cmd.status.code(),
            })
        })
        .collect();
    serde_json::to_string(&serde_json::json!({ "commands": commands })).map_err(|e| e.to_string())
}
