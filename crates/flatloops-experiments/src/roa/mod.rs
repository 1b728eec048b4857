//! Region of attraction: from how large an initial error each controller
//! gets back to its reference, on a vehicle with limited thrust and tilt.
//!
//! A [`RoaSpec`] (TOML, see `scenarios/region_of_attraction.toml`) names a
//! vehicle, the controllers (names or `[controllers.NAME]` settings tables,
//! as a comparison takes them), one reference (a path and a yaw signal),
//! the error sizes of each kind (position \[m\], attitude \[deg\], velocity
//! \[m/s\]), how many seeded random directions to fly per size, and the
//! convergence rule. Each (kind, size, direction) becomes one flight of a
//! [`CompareSpec`] whose initial state is the reference's plus `size · u`
//! (`u` a unit vector of R³; for attitude, the roll, pitch and yaw offsets),
//! and [`run_roa`] flies every controller over those flights with the
//! comparison's cells ([`crate::compare::fly_cells`]: parallel,
//! deterministic). The directions depend on the seed, the kind and the
//! direction's index only, so every size and every controller flies the
//! same directions.
//!
//! **Converged** ([`Convergence::converged`]): the flight flew to the end,
//! stayed finite, and over its last `window` seconds the position error
//! stayed below `position` and the attitude error (the angle to the
//! reference's flat-output attitude) below `attitude_deg`. A flight that
//! stopped (diverged, singular) did not converge.
//!
//! ```toml
//! vehicle = "paper"
//! drag_model = "velocity"
//! duration = 15.0                 # s per flight
//! seed = 1                        # the directions' seed
//! directions = 8                  # per size, 1 to 1000
//! path = { kind = "hover", position = [0.0, 0.0, 10.0] }
//! # yaw, step, control_period, actuation and controllers as in a comparison
//!
//! [sizes]                         # each list optional, at least one size in all
//! position = [1.0, 5.0, 20.0]     # m, in (0, 100]
//! attitude_deg = [10.0, 45.0, 85.0]   # norm of (roll, pitch, yaw), in (0, 89]
//! velocity = [1.0, 5.0]           # m/s, in (0, 100]
//!
//! [convergence]
//! position = 0.1                  # m
//! attitude_deg = 5.0              # deg
//! window = 2.0                    # s, the last seconds of the flight
//!
//! [controllers.flatness]          # optional settings tables, as in a comparison
//! ```
//!
//! Tuned settings plug in as the `[controllers.NAME]` tables of the spec,
//! or from a settings file as `flatloops tune` writes it
//! ([`RoaSpec::with_controllers`],
//! `flatloops roa SPEC --controllers scenarios/tuned/paper.toml`).
//!
//! ```
//! use flatloops_experiments::roa::{run_roa, RoaSpec};
//! let spec = RoaSpec::from_toml(r#"
//! vehicle = "paper"
//! drag_model = "velocity"
//! controllers = ["flatness"]
//! duration = 6.0
//! seed = 1
//! directions = 2
//! path = { kind = "hover", position = [0.0, 0.0, 10.0] }
//! [sizes]
//! position = [1.0]
//! [convergence]
//! position = 0.1
//! attitude_deg = 5.0
//! window = 1.0
//! "#, "doc.toml").unwrap();
//! let report = run_roa(&spec, None).unwrap();
//! assert_eq!(report.flights.len(), 2);
//! assert_eq!(report.cells()[0].fraction(), 1.0);
//! ```

mod table;

pub use table::{write_report, RoaCell};

use crate::compare::{
    fly_cells, invalid, ActuationSpec, CellProgress, CompareError, CompareSpec, ControllerChoice,
    DisturbanceSpec, FlightSpec, Log, ATTITUDE_OFFSET_MAX,
};
use flatloops::control::AnyController;
use flatloops::params::Preset;
use flatloops::trajectory::{Path, Signal};
use flatloops::DragModel;
use flatloops_sim::plant::realizable::Flight;
use flatloops_sim::rng::{run_seed, stream_rng, Stream};
use serde::{Deserialize, Serialize};

const DEG: f64 = 180.0 / core::f64::consts::PI;

/// The largest attitude size \[deg\]: 89, so that no roll or pitch offset
/// (each at most the size) exceeds [`ATTITUDE_OFFSET_MAX`] (89.4°).
pub const ATTITUDE_SIZE_MAX_DEG: f64 = 89.0;
const _: () = assert!(ATTITUDE_SIZE_MAX_DEG / DEG <= ATTITUDE_OFFSET_MAX);

/// The kind of initial error.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Axis {
    /// Position offset \[m\].
    Position,
    /// Attitude offset: roll, pitch and yaw \[deg\].
    Attitude,
    /// Velocity offset \[m/s\].
    Velocity,
}

impl Axis {
    /// Every kind, in table order.
    pub const ALL: [Axis; 3] = [Axis::Position, Axis::Attitude, Axis::Velocity];

    /// Its name in tables and flight names.
    pub fn name(self) -> &'static str {
        match self {
            Axis::Position => "position",
            Axis::Attitude => "attitude",
            Axis::Velocity => "velocity",
        }
    }

    /// The unit of its sizes.
    pub fn unit(self) -> &'static str {
        match self {
            Axis::Position => "m",
            Axis::Attitude => "deg",
            Axis::Velocity => "m/s",
        }
    }
}

/// The error sizes of each kind (each list optional).
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Sizes {
    /// Position offsets \[m\], each in (0, 100].
    #[serde(default)]
    pub position: Vec<f64>,
    /// Attitude offsets \[deg\]: the norm of (roll, pitch, yaw), each in
    /// (0, [`ATTITUDE_SIZE_MAX_DEG`]].
    #[serde(default)]
    pub attitude_deg: Vec<f64>,
    /// Velocity offsets \[m/s\], each in (0, 100].
    #[serde(default)]
    pub velocity: Vec<f64>,
}

impl Sizes {
    /// The sizes of `axis`, in the file's units.
    pub fn of(&self, axis: Axis) -> &[f64] {
        match axis {
            Axis::Position => &self.position,
            Axis::Attitude => &self.attitude_deg,
            Axis::Velocity => &self.velocity,
        }
    }
}

/// When a flight counts as converged.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Convergence {
    /// Largest position error over the window \[m\], > 0.
    pub position: f64,
    /// Largest attitude error over the window \[deg\], > 0.
    pub attitude_deg: f64,
    /// The window: the last seconds of the flight \[s\], in (0, duration].
    pub window: f64,
}

/// The errors of a flight over its last window, and how it ended.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Tail {
    /// Flew to the end.
    pub completed: bool,
    /// Every state and metric stayed finite.
    pub finite: bool,
    /// Largest |p − p_r| over the window \[m\].
    pub position: f64,
    /// Largest attitude error over the window \[rad\].
    pub attitude: f64,
}

impl Tail {
    /// The tail of `flight` of `duration` seconds: its samples from
    /// `duration − window` on (a flight that stopped early has no tail:
    /// infinite errors).
    pub fn of(flight: &Flight, duration: f64, window: f64) -> Self {
        let completed = flight.outcome.is_completed();
        let from = duration - window - 1e-9;
        let (mut position, mut attitude) = (0.0f64, 0.0f64);
        let mut any = false;
        for s in flight.samples.iter().filter(|s| s.t >= from) {
            position = position.max(s.position_error.norm());
            attitude = attitude.max(s.attitude_error);
            any = true;
        }
        if !(completed && any) {
            (position, attitude) = (f64::INFINITY, f64::INFINITY);
        }
        Tail {
            completed,
            finite: flight.summary.finite && position.is_finite() && attitude.is_finite(),
            position,
            attitude,
        }
    }
}

impl Convergence {
    /// The rule: completed, finite, and both errors strictly below their
    /// tolerances over the window.
    pub fn converged(&self, tail: &Tail) -> bool {
        tail.completed
            && tail.finite
            && tail.position < self.position
            && tail.attitude * DEG < self.attitude_deg
    }
}

/// A region-of-attraction experiment: see the module documentation.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RoaSpec {
    /// Vehicle preset (model, airframe, gains).
    pub vehicle: Preset,
    /// Drag model of the plant and of the model-based controllers.
    pub drag_model: DragModel,
    /// Controllers and their settings, as in a comparison (default every
    /// controller of the registry with its defaults).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub controllers: Option<ControllerChoice>,
    /// Duration of every flight \[s\].
    pub duration: f64,
    /// RK4 step \[s\] (default 0.001).
    #[serde(default = "crate::compare::default_step")]
    pub step: f64,
    /// Control period \[s\] (default 0.001).
    #[serde(default = "crate::compare::default_step")]
    pub control_period: f64,
    /// How commands reach the body (default `rotors`).
    #[serde(default)]
    pub actuation: ActuationSpec,
    /// The reference's position.
    pub path: Path,
    /// The reference's yaw (default constant 0).
    #[serde(default)]
    pub yaw: Signal,
    /// Seed of the directions.
    pub seed: u64,
    /// Random directions per size, 1 to 1000.
    pub directions: usize,
    /// The error sizes.
    pub sizes: Sizes,
    /// The convergence rule.
    pub convergence: Convergence,
}

impl RoaSpec {
    /// Parses a spec from TOML text (`path` labels messages) and validates it.
    pub fn from_toml(text: &str, path: &str) -> Result<Self, CompareError> {
        let spec: RoaSpec = toml::from_str(text).map_err(|e| CompareError::Parse {
            path: path.to_string(),
            message: e.to_string(),
        })?;
        spec.validate().map_err(|e| e.in_file(path))?;
        Ok(spec)
    }

    /// Reads, parses and validates a spec file.
    pub fn load(path: &std::path::Path) -> Result<Self, CompareError> {
        let label = path.display().to_string();
        let text = crate::schema::files::read_input(path).map_err(|e| CompareError::Io {
            path: label.clone(),
            message: e.to_string(),
        })?;
        Self::from_toml(&text, &label)
    }

    /// The same spec flying the controllers of the settings file at `path`
    /// ([`SettingsFile`](crate::compare::SettingsFile), what `flatloops tune`
    /// writes as `tuned.toml`) instead of its own; the file must be for the
    /// spec's vehicle. Validated, errors naming the file, the table and the
    /// field.
    pub fn with_controllers(mut self, path: &std::path::Path) -> Result<Self, CompareError> {
        let label = path.display().to_string();
        let file = crate::compare::SettingsFile::load(path)?;
        if file.vehicle != self.vehicle {
            return Err(CompareError::Invalid {
                path: label,
                field: "vehicle".into(),
                value: file.vehicle.name().to_string(),
                allowed: "the region-of-attraction spec's vehicle",
            });
        }
        self.controllers = Some(ControllerChoice::Tables(file.controllers));
        self.validate().map_err(|e| e.in_file(&label))?;
        Ok(self)
    }

    /// Checks every field; the error names the field, its value and the
    /// allowed range.
    pub fn validate(&self) -> Result<(), CompareError> {
        if !(1..=1000).contains(&self.directions) {
            return Err(invalid("directions", self.directions, "1 to 1000"));
        }
        let mut total = 0;
        for axis in Axis::ALL {
            let (field, max, allowed) = match axis {
                Axis::Position => ("sizes.position", 100.0, "in (0, 100] m"),
                Axis::Attitude => (
                    "sizes.attitude_deg",
                    ATTITUDE_SIZE_MAX_DEG,
                    "in (0, 89] deg",
                ),
                Axis::Velocity => ("sizes.velocity", 100.0, "in (0, 100] m/s"),
            };
            let sizes = self.sizes.of(axis);
            for (i, &v) in sizes.iter().enumerate() {
                if !(v.is_finite() && v > 0.0 && v <= max) {
                    return Err(invalid(format!("{field}[{i}]"), v, allowed));
                }
                if sizes[..i].contains(&v) {
                    return Err(invalid(
                        format!("{field}[{i}]"),
                        v,
                        "each size at most once",
                    ));
                }
            }
            total += sizes.len();
        }
        if total == 0 {
            return Err(invalid("sizes", "{}", "at least one size of any kind"));
        }
        let c = &self.convergence;
        for (field, v, allowed) in [
            ("convergence.position", c.position, "a finite number > 0 m"),
            (
                "convergence.attitude_deg",
                c.attitude_deg,
                "a finite number > 0 deg",
            ),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return Err(invalid(field, v, allowed));
            }
        }
        if !(c.window.is_finite() && c.window > 0.0 && c.window <= self.duration) {
            return Err(invalid(
                "convergence.window",
                c.window,
                "in (0, duration] s",
            ));
        }
        if let Err((field, value)) = self.path.check() {
            return Err(invalid(format!("path.{field}"), value, Path::ALLOWED));
        }
        if let Err((field, value)) = self.yaw.check() {
            return Err(invalid(format!("yaw.{field}"), value, "finite; period > 0"));
        }
        // The rest (timing, controllers) as the comparison checks it, on
        // one flight: the flights are in range by the checks above.
        let mut one = self.compare_spec();
        one.flights.truncate(1);
        one.validate()
    }

    /// The unit direction `k` of `axis`: a standard normal vector of R³ from
    /// the seed's stream for (axis, k), normalised.
    pub fn direction(&self, axis: Axis, k: usize) -> [f64; 3] {
        use rand_distr::{Distribution as _, StandardNormal};
        let index = (axis as u64) << 32 | k as u64;
        let mut rng = stream_rng(run_seed(self.seed, index), Stream::Parameters);
        loop {
            let v: [f64; 3] = core::array::from_fn(|_| StandardNormal.sample(&mut rng));
            let n = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
            if n > 1e-6 {
                return v.map(|x| x / n);
            }
        }
    }

    /// Every flight: (kind, size, direction index, offset in the file's
    /// units), in table order (kind, then size, then direction).
    pub fn starts(&self) -> Vec<Start> {
        let mut out = Vec::new();
        for axis in Axis::ALL {
            for &size in self.sizes.of(axis) {
                for k in 0..self.directions {
                    let offset = self.direction(axis, k).map(|u| size * u);
                    out.push(Start {
                        axis,
                        size,
                        direction: k,
                        offset,
                    });
                }
            }
        }
        out
    }

    /// The comparison that flies every start: one flight per start (named
    /// `<kind>_<size>_<k>`), the exact model, the spec's timing and
    /// controllers.
    pub fn compare_spec(&self) -> CompareSpec {
        let flights = self
            .starts()
            .iter()
            .map(|s| {
                let mut f = FlightSpec {
                    name: s.name(),
                    path: self.path,
                    yaw: self.yaw,
                    initial_offset: [0.0; 3],
                    initial_attitude: [0.0; 3],
                    initial_velocity: [0.0; 3],
                };
                match s.axis {
                    Axis::Position => f.initial_offset = s.offset,
                    Axis::Attitude => f.initial_attitude = s.offset.map(|d| d / DEG),
                    Axis::Velocity => f.initial_velocity = s.offset,
                }
                f
            })
            .collect();
        CompareSpec {
            vehicle: self.vehicle,
            drag_model: self.drag_model,
            controllers: self.controllers.clone(),
            duration: self.duration,
            step: self.step,
            control_period: self.control_period,
            actuation: self.actuation,
            flights,
            disturbances: vec![DisturbanceSpec {
                name: "nominal".into(),
                ..Default::default()
            }],
            feedback: None,
            seeds: None,
            sensors: None,
            estimator: None,
            settings: None,
        }
    }
}

/// One initial error.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Start {
    /// Its kind.
    pub axis: Axis,
    /// Its size, in the kind's unit.
    pub size: f64,
    /// The direction's index.
    pub direction: usize,
    /// The offset, size × direction, in the kind's unit (attitude: roll,
    /// pitch, yaw in degrees).
    pub offset: [f64; 3],
}

impl Start {
    /// The flight's name: `<kind>_<size>_<k>`.
    pub fn name(&self) -> String {
        format!("{}_{}_{}", self.axis.name(), self.size, self.direction)
    }
}

/// One flown start of one controller.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RoaFlight {
    /// The controller.
    pub controller: String,
    /// The initial error.
    pub start: Start,
    /// Its errors over the window.
    pub tail: Tail,
    /// Whether it converged ([`Convergence::converged`]).
    pub converged: bool,
    /// Time flown \[s\].
    pub flown: f64,
    /// Largest tilt \[rad\].
    pub max_tilt: f64,
    /// Why the flight stopped, if it did.
    pub stop: Option<String>,
    /// The NMPC's solves and those that did not converge (NMPC only).
    pub solves: Option<(usize, usize)>,
}

/// The result of [`run_roa`].
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RoaReport {
    /// The spec flown.
    pub spec: RoaSpec,
    /// Every flight, in the order starts × controllers.
    pub flights: Vec<RoaFlight>,
}

/// The NMPC's solve counts of a controller after its flight, if it is one.
fn solves(ctl: &AnyController) -> Option<(usize, usize)> {
    match ctl {
        AnyController::Nmpc(c) => Some((c.stats().solves, c.stats().not_converged)),
        _ => None,
    }
}

/// Flies every start with every controller (parallel, deterministic);
/// `progress` is called with (flights flown, flights in all).
pub fn run_roa(
    spec: &RoaSpec,
    progress: Option<CellProgress<'_>>,
) -> Result<RoaReport, CompareError> {
    spec.validate()?;
    let compare = spec.compare_spec();
    let starts = spec.starts();
    let n_controllers = compare.controller_names().len();
    let flights = fly_cells(
        &compare,
        Log::Samples,
        progress,
        |index, cell, flight, ctl| {
            let tail = Tail::of(&flight, spec.duration, spec.convergence.window);
            let row = cell.row(&flight, Log::Samples);
            Ok(RoaFlight {
                controller: cell.controller.to_string(),
                start: starts[index / n_controllers],
                converged: spec.convergence.converged(&tail),
                tail,
                flown: row.flown,
                max_tilt: row.max_tilt,
                stop: row.stop,
                solves: solves(&ctl),
            })
        },
    )?;
    Ok(RoaReport {
        spec: spec.clone(),
        flights,
    })
}

#[cfg(test)]
mod tests;
