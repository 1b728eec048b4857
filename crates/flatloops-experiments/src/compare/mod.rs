//! Every flight controller over the same flights and disturbances, in one
//! table.
//!
//! A [`CompareSpec`] (TOML, see `scenarios/compare.toml`) names a vehicle
//! preset, a drag model, the controllers, the flights (position paths with a
//! yaw signal and an optional initial offset) and the disturbances (plant
//! parameters that differ from the controllers' model by percentages: drag
//! coefficients as in the paper's Table III, mass, inertia). [`run_compare`]
//! flies every (flight, disturbance, controller) on the rigid-body truth
//! plant ([`flatloops_sim::plant`]), in parallel and deterministically (the order
//! and the bits of the result do not depend on the thread count), and
//! returns a [`CompareReport`]: one [`CompareRow`] per flight, rendered by
//! [`CompareReport::markdown`] and [`CompareReport::csv`] and written by
//! [`write_report`].
//!
//! ```toml
//! vehicle = "paper"              # "paper" or "crazyflie": model, airframe and gain presets
//! drag_model = "velocity"        # "position" (as the paper prints it) or "velocity"
//! controllers = ["flatness", "pid"]   # optional; default every controller of the registry
//! duration = 20.0                # s per flight
//! step = 0.001                   # RK4 step, s (optional)
//! control_period = 0.001         # controller period, a whole number of steps (optional)
//! actuation = "rotors"           # "rotors", "rotors_lag" or "wrench" (optional)
//!
//! [[flights]]
//! name = "helix"
//! path = { kind = "helix", center = [0.0, 0.0], semi_axes = [2.0, 2.0], period = 20.0, phase = 0.0, climb_rate = 0.1, start_height = 1.0 }
//! yaw = { kind = "constant", value = 0.0 }   # optional
//! initial_offset = [0.0, 0.0, 0.0]           # optional, m
//! initial_attitude = [0.0, 0.0, 0.0]         # optional, roll, pitch, yaw offsets, rad
//! initial_velocity = [0.0, 0.0, 0.0]         # optional, m/s
//!
//! [[disturbances]]
//! name = "ky+20%"
//! ky = 20.0                      # % change of the plant's Ky; also kx, kz, mass, inertia
//! ```
//!
//! ## Controller settings (optional)
//!
//! Instead of a list of names, `controllers` can be one table per
//! controller: the controllers with a table fly, in registry order, each
//! with its table's fields over its defaults for the vehicle (an empty table
//! flies the defaults; see [`crate::controllers`]). Unknown controllers or
//! fields and out-of-range values are errors naming the file, the table and
//! the field.
//!
//! ```toml
//! [controllers.flatness]
//! k_position = [3.0, 3.0, 2.0]   # 1/s
//! limits = { tilt_max = 0.6 }    # rad; the other limits keep their defaults
//!
//! [controllers.pid]              # the defaults
//! ```
//!
//! A `settings` key names a file of such tables ([`SettingsFile`], as
//! `flatloops tune` writes it), relative to the spec's folder; the flown
//! controllers take its tables, with the spec's own tables merged over them
//! (the spec's fields win). Its vehicle must be the spec's.
//!
//! ```toml
//! settings = "tuned/paper.toml"
//! controllers = ["flatness", "pid"]   # which controllers fly, as without it
//! ```
//!
//! ## Wind, faults, noise and estimate feedback (all optional)
//!
//! A disturbance may also change the rotors as built (`arm_length`,
//! `thrust_coefficient`, `torque_coefficient`, in %, rotor actuation only)
//! and add wind and a rotor fault ([`flatloops_sim::disturb`]). Top-level fields add
//! the feedback axis: every (flight, disturbance, controller) is flown once
//! per feedback source and seed, with the same seeds (turbulence and sensor
//! noise) for every feedback source and controller:
//!
//! ```toml
//! feedback = ["true", "ekf", "hinf"]   # what the controller sees: true, ekf, hinf, dkf (default ["true"])
//! seeds = [1, 2]                       # run seeds (default [0])
//!
//! [sensors]                            # flatloops_sim::sensors::SensorSettings (default perfect)
//! position_noise = [0.02, 0.02, 0.02]  # m, white, per axis; also attitude_noise, rate_noise
//! rate_hz = 100.0                      # measurement rate, sample and hold
//! delay_steps = 2                      # control delay, control steps
//!
//! [estimator]                          # flatloops_sim::estimate::EstimatorSettings (kind from feedback)
//! theta = 1.0                          # H-infinity attenuation parameter
//!
//! [[disturbances]]
//! name = "wind+fault"
//! arm_length = -5.0                    # % change of the rotors' arm length
//! wind = { constant = [3.0, 0.0, 0.0], gusts = [{ start = 5.0, duration = 2.0, amplitude = [0.0, 3.0, 0.0] }], dryden = { altitude = 10.0, w20 = 7.7, airspeed = 3.0 } }
//! rotor_fault = { rotor = 1, fraction = 0.2, time = 8.0 }
//! ```
//!
//! With any of `feedback`, `seeds`, `sensors` or `estimator` given, the
//! tables gain the columns feedback, seed and the RMS position error of the
//! estimate; without them the comparison is exactly the plain one.
//!
//! ## Metrics (per flight, over every integration step)
//!
//! Position RMSE and maximum of |p − p_r|; attitude RMSE and maximum of the
//! angle between the attitude and the reference's flat-output attitude (ZYX
//! yaw, the paper's convention; the baselines construct their heading as Lee
//! et al. do, which differs from it by a second-order amount at large
//! tilt); peak thrust and peak |τ| per axis of the wrench actually applied;
//! control effort ∫U1² dt and ∫|τ|² dt; time any rotor saturated, time the
//! controller clamped thrust or tilt; the largest tilt flown. A flight is
//! **ok** when it completed, stayed finite, and its tilt stayed within the
//! controllers' tilt limit (45°) plus 5°.

mod cell;
mod error;
mod settings_file;
mod spec;
mod table;
mod validate;

pub use cell::{Cell, Log};
pub(crate) use error::invalid;
pub use error::CompareError;
pub use settings_file::SettingsFile;
pub use spec::{
    airframe, build, ActuationSpec, CompareSpec, ControllerChoice, DisturbanceSpec, FlightSpec,
    ATTITUDE_OFFSET_MAX, DEFAULT_SPEC, NOISE_SPEC,
};
pub(crate) use spec::{default_step, read_labelled};
pub(crate) use table::csv_field;

use crate::schema::atomic::write_atomic_named;
use crate::schema::{files, write_atomic};
use flatloops::control::AnyController;
use flatloops_sim::plant::realizable::Flight;
use rayon::prelude::*;
use serde::Serialize;
use std::path::PathBuf;

/// The tilt limit every controller uses by default \[rad\] (45°).
pub const TILT_LIMIT: f64 = core::f64::consts::FRAC_PI_4;
/// Margin above [`TILT_LIMIT`] a flight may reach and still be "ok" \[rad\] (5°).
pub const TILT_MARGIN: f64 = 5.0 * core::f64::consts::PI / 180.0;

/// One flown (flight, disturbance, controller).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CompareRow {
    /// Flight name.
    pub flight: String,
    /// Disturbance name.
    pub disturbance: String,
    /// Controller name.
    pub controller: String,
    /// RMS position error \[m\].
    pub position_rmse: f64,
    /// Largest position error \[m\].
    pub position_max: f64,
    /// RMS attitude error \[rad\].
    pub attitude_rmse: f64,
    /// Largest attitude error \[rad\].
    pub attitude_max: f64,
    /// Peak applied thrust \[N\].
    pub peak_thrust: f64,
    /// Peak applied |τ| per body axis \[N·m\].
    pub peak_torque: [f64; 3],
    /// ∫U1² dt \[N²·s\].
    pub thrust_effort: f64,
    /// ∫|τ|² dt \[N²·m²·s\].
    pub torque_effort: f64,
    /// Time any rotor was saturated \[s\].
    pub saturation_time: f64,
    /// Time the controller clamped its thrust \[s\].
    pub thrust_limited_time: f64,
    /// Time the controller clamped its tilt \[s\].
    pub tilt_limited_time: f64,
    /// Largest tilt of the body z axis from vertical \[rad\] (logged samples).
    pub max_tilt: f64,
    /// Time flown \[s\] (less than the duration if the flight stopped).
    pub flown: f64,
    /// Flown to the end.
    pub completed: bool,
    /// Every state and command stayed finite.
    pub finite: bool,
    /// Completed, finite and within the tilt limit plus margin.
    pub ok: bool,
    /// What the controller saw (`true`, `ekf`, `hinf`, `dkf`).
    pub feedback: String,
    /// The run's seed (turbulence and sensor noise).
    pub seed: u64,
    /// RMS of |p̂ − p| of the estimate the controller saw \[m\] (0 on the true state).
    pub estimate_rmse: f64,
    /// Why the flight is no result, if it is not: when it stopped, why,
    /// and the state there (or which metric went non-finite).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub stop: Option<String>,
}

impl CompareRow {
    /// The row's numeric results by column name (angles in rad).
    pub fn metrics(&self) -> [(&'static str, f64); 16] {
        [
            ("position_rmse", self.position_rmse),
            ("position_max", self.position_max),
            ("attitude_rmse", self.attitude_rmse),
            ("attitude_max", self.attitude_max),
            ("peak_thrust", self.peak_thrust),
            ("peak_torque_x", self.peak_torque[0]),
            ("peak_torque_y", self.peak_torque[1]),
            ("peak_torque_z", self.peak_torque[2]),
            ("thrust_effort", self.thrust_effort),
            ("torque_effort", self.torque_effort),
            ("saturation_time", self.saturation_time),
            ("thrust_limited_time", self.thrust_limited_time),
            ("tilt_limited_time", self.tilt_limited_time),
            ("max_tilt", self.max_tilt),
            ("flown", self.flown),
            ("estimate_rmse", self.estimate_rmse),
        ]
    }
}

/// The result of [`run_compare`]: one row per flight, in the order
/// flights × disturbances × controllers of the spec.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CompareReport {
    /// The spec that was flown.
    pub spec: CompareSpec,
    /// The rows.
    pub rows: Vec<CompareRow>,
}

/// Flies the whole comparison (in parallel with rayon; deterministic).
pub fn run_compare(spec: &CompareSpec) -> Result<CompareReport, CompareError> {
    run_compare_writing(spec, None)
}

/// [`run_compare`], writing each flight's time series into
/// `DIR/flights/<name>.csv` and its summary, with the controller settings
/// it flew with, into `DIR/flights/<name>.json` ([`Cell::summary_json`]) as
/// it ends when `series` is `Some(DIR)` (names from [`Cell::series_name`]).
pub fn run_compare_writing(
    spec: &CompareSpec,
    series: Option<&std::path::Path>,
) -> Result<CompareReport, CompareError> {
    let rows = fly_cells(spec, Log::Samples, None, |index, cell, flight, _| {
        let row = cell.row(&flight, Log::Samples);
        if let Some(dir) = series {
            let name = cell.series_name(index);
            let csv = files::flight_csv(dir, &name);
            let json = files::flight_json(dir, &name);
            for (path, text) in [
                (&csv, cell.series_csv(&flight)),
                (&json, cell.summary_json(&row)),
            ] {
                write_atomic(path, text.as_bytes()).map_err(|e| CompareError::Io {
                    path: path.display().to_string(),
                    message: e.to_string(),
                })?;
            }
        }
        Ok(row)
    })?;
    Ok(CompareReport {
        spec: spec.clone(),
        rows,
    })
}

/// Progress of [`fly_cells`]: called with (cells flown, cells in all)
/// after each cell, from the worker threads.
pub type CellProgress<'a> = &'a (dyn Fn(usize, usize) + Sync);

/// Flies every cell of `spec` (flights × disturbances × controllers ×
/// feedback sources × seeds, in that order) with `log`, in parallel, and
/// returns `each(index, cell, flight, controller)` of every cell in that
/// order (deterministic: neither order nor bits depend on the thread
/// count). The spec is validated and every controller built before anything
/// is flown.
pub fn fly_cells<T: Send>(
    spec: &CompareSpec,
    log: Log,
    progress: Option<CellProgress<'_>>,
    each: impl Fn(usize, &Cell<'_>, Flight, AnyController) -> Result<T, CompareError> + Sync,
) -> Result<Vec<T>, CompareError> {
    spec.validate()?;
    let nominal = spec.vehicle.vehicle();
    // Build every controller once up front so a settings error is reported
    // before anything is flown.
    let controllers = spec.controller_names();
    for &c in &controllers {
        build(spec, c)?;
    }
    let (feedback, seeds) = (spec.feedback_axis(), spec.seed_axis());
    let mut jobs = Vec::new();
    for f in &spec.flights {
        for d in &spec.disturbances {
            for &c in &controllers {
                for &fb in &feedback {
                    for &seed in &seeds {
                        jobs.push((f, d, c, fb, seed));
                    }
                }
            }
        }
    }
    let done = std::sync::atomic::AtomicUsize::new(0);
    jobs.par_iter()
        .enumerate()
        .map(|(index, &(f, d, c, fb, seed))| {
            let cell = Cell::of(spec, &nominal, f, d, c, fb, seed)?;
            let (flight, ctl) = cell.fly_keeping(log)?;
            let out = each(index, &cell, flight, ctl);
            if let Some(p) = progress {
                p(
                    done.fetch_add(1, std::sync::atomic::Ordering::Relaxed) + 1,
                    jobs.len(),
                );
            }
            out
        })
        .collect()
}

/// Writes `compare.md` and `compare.csv` into `dir` (created if missing),
/// each atomically (temporary file, then rename). Returns the two paths.
pub fn write_report(
    dir: &std::path::Path,
    report: &CompareReport,
) -> std::io::Result<[PathBuf; 2]> {
    let md = files::table(dir, files::COMPARE, files::MARKDOWN);
    let csv = files::table(dir, files::COMPARE, files::CSV);
    write_atomic_named(&md, report.markdown().as_bytes())?;
    write_atomic_named(&csv, report.csv().as_bytes())?;
    Ok([md, csv])
}
