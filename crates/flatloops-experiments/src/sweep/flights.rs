//! The quadrotor run function of a sweep: one realizable flight per run.
//!
//! [`FlightRunner`] maps a [`RunSpec`]'s named parameters onto one flight of
//! a base [`CompareSpec`] (the built-in `scenarios/compare.toml` unless
//! given), flown on the rigid-body truth plant as a [`Cell`] with
//! [`Log::Summary`] (no per-step log unless the runner writes time
//! series). Every parameter is optional:
//!
//! | parameter | kind | meaning | default |
//! |---|---|---|---|
//! | `controller` | text | a controller of the registry ([`CONTROLLER_NAMES`]: `flatness`, `pid`, `se3`, `backstepping`, …) | `flatness` |
//! | `controllers.<name>.<field>` | number, text or boolean | sets a setting of controller `<name>` (every element of an array field); `<field>` is a dotted path (`limits.tilt_max`), an element as `k_position[2]` | the base spec's settings |
//! | `controllers.<name>.<field>*` | number | multiplies the setting (every element of an array field) by the value | 1 |
//! | `flight` | text | a flight name of the base spec | its first flight |
//! | `duration` | number | flight duration \[s\], in (0, 3600], a whole number of steps | the base spec's |
//! | `feedback` | text | what the controller sees: `true`, `ekf`, `hinf` or `dkf` | `true` |
//! | `mass` | number | % change of the plant's mass, in \[−50, 100\] | 0 |
//! | `ixx`, `iyy`, `izz` | number | % change of each inertia, in \[−50, 100\] | 0 |
//! | `kx`, `ky`, `kz` | number | % change of each drag coefficient, in \[−100, 500\] | 0 |
//! | `arm_length`, `thrust_coefficient`, `torque_coefficient` | number | % change of the rotors as built, in \[−50, 100\] (rotor actuation) | 0 |
//! | `wind_speed` | number | mean wind \[m/s\], in \[0, 30\], horizontal along `wind_heading` | 0 |
//! | `wind_heading` | number | direction the wind blows towards \[deg\] from +x to +y, in \[−360, 360\] | 0 |
//! | `gust_amplitude` | number | peak of one `1 − cos` gust along `wind_heading` \[m/s\], in \[0, 30\] | 0 (none) |
//! | `gust_start`, `gust_duration` | number | the gust's start in \[0, 3600\] s and length in (0, 60\] s | 5, 2 |
//! | `w20` | number | Dryden turbulence, wind speed at 20 ft \[m/s\], in \[0, 50\]; swept at `max(wind_speed, 1)` m/s | 0 (none) |
//! | `turbulence_altitude` | number | altitude of the Dryden model \[m\], in \[3.048, 304.8\] | 10 |
//! | `pos_noise`, `att_noise`, `rate_noise` | number | sensor noise σ on every axis \[m\], \[rad\], \[rad/s\], in \[0, 10\] | the base spec's `[sensors]` (perfect if none) |
//! | `noise_scale` | number | factor on every noise σ (after the three above), in \[0, 100\] | 1 |
//! | `rate_hz` | number | measurement rate \[Hz\], in (0, 1e6\], a whole number of control periods | the base spec's |
//! | `delay_steps` | number | control delay, whole control steps in \[0, 1000\] | the base spec's |
//! | `fault_fraction` | number | thrust lost by one rotor, in \[0, 1\]; with it a rotor fault | none |
//! | `fault_rotor`, `fault_time` | number | which rotor (1 to 4) and when \[s\], in \[0, 3600\] (need `fault_fraction`) | 1, 0 |
//!
//! A controller's settings start from the base spec's (its
//! `[controllers.<name>]` table over the defaults for its vehicle), then the
//! sweep spec's `[controllers.<name>]` table, then the `controllers.…`
//! parameters that set a value (in name order, so a whole array before one
//! of its elements), then those that scale one. The values are checked by
//! the settings' `validate` for every controller they name, and each run's
//! JSON line records its parameters.
//!
//! Any other parameter name is an error ([`FlightRunner::check`]), so a typo
//! does not silently fly the nominal vehicle; so is a value out of range,
//! named with its run, parameter, value and the allowed range. The base
//! spec's `[estimator]` tunes the filters; its disturbances are not used.
//! The engine's seed of each run drives the turbulence and the sensor noise,
//! so results do not depend on the thread count.
//!
//! Metrics of each run (over every integration step): `pos_rmse` and
//! `max_pos_err` \[m\], `att_rmse` and `max_att_err` \[deg\], `peak_thrust`
//! \[N\], `max_tilt` \[deg\], `saturation_time` \[s\] (any rotor clamped)
//! and `flown` \[s\]; with a `feedback` parameter also `est_rmse` \[m\], the
//! RMS position error of the estimate the controller saw (0 on the true
//! state). A run is [`RunStatus::Ok`] when it flew to the end and stayed
//! finite, [`RunStatus::Diverged`] otherwise; a spec's `[limits]` (e.g.
//! `max_tilt = 50.0`) decide "within limits".

use super::engine::{RunRecord, RunStatus};
use super::spec::{ParamValue, RunSpec, SweepSpec};
use crate::compare::{airframe, ActuationSpec, Cell, CompareSpec, Log};
use crate::controllers::{controller_name, merge_over, set_path, SetMode};
use crate::schema::{files, write_atomic};
use flatloops::control::{ControllerSettings, CONTROLLER_NAMES};
use flatloops_sim::disturb::{DisturbSettings, Feedback, RotorFault};
use flatloops_sim::plant::rigid::RotorTruth;
use flatloops_sim::wind::{DrydenSettings, Gust, WindSettings};

/// The metrics a run may report, by name: what a spec's `[limits]` may
/// name (`est_rmse` only with a `feedback` parameter).
pub const METRICS: [&str; 9] = [
    "pos_rmse",
    "max_pos_err",
    "att_rmse",
    "max_att_err",
    "peak_thrust",
    "max_tilt",
    "saturation_time",
    "flown",
    "est_rmse",
];

/// The parameter names a [`FlightRunner`] reads.
pub const FLIGHT_PARAMETERS: [&str; 30] = [
    "controller",
    "flight",
    "duration",
    "feedback",
    "mass",
    "ixx",
    "iyy",
    "izz",
    "kx",
    "ky",
    "kz",
    "arm_length",
    "thrust_coefficient",
    "torque_coefficient",
    "wind_speed",
    "wind_heading",
    "gust_amplitude",
    "gust_start",
    "gust_duration",
    "w20",
    "turbulence_altitude",
    "pos_noise",
    "att_noise",
    "rate_noise",
    "noise_scale",
    "rate_hz",
    "delay_steps",
    "fault_fraction",
    "fault_rotor",
    "fault_time",
];

/// Names that are easy to reach for but are not parameters, with what to use.
const HINTS: [(&str, &str); 3] = [
    ("inertia", "use ixx, iyy and izz"),
    (
        "wind",
        "use wind_speed, wind_heading, gust_amplitude or w20",
    ),
    (
        "noise",
        "use pos_noise, att_noise, rate_noise or noise_scale",
    ),
];

const DEG: f64 = 180.0 / core::f64::consts::PI;

/// Flies sweep runs as flights of a base comparison spec.
#[derive(Debug, Clone)]
pub struct FlightRunner {
    base: CompareSpec,
    /// Where each run's time series goes, if anywhere.
    series: Option<std::path::PathBuf>,
}

impl Default for FlightRunner {
    /// On the built-in `scenarios/compare.toml`.
    fn default() -> Self {
        Self::new(CompareSpec::default_spec())
    }
}

/// A run's parameters, read and checked.
struct Setup<'a> {
    spec: CompareSpec,
    flight: &'a crate::compare::FlightSpec,
    controller: &'static str,
    settings: ControllerSettings,
    truth: flatloops::Vehicle,
    rotors: Option<RotorTruth>,
    disturb: DisturbSettings,
}

impl FlightRunner {
    /// On `base`: its vehicle preset, drag model, timing, actuation,
    /// flights, sensors and estimator tuning.
    pub fn new(base: CompareSpec) -> Self {
        Self { base, series: None }
    }

    /// The same runner, writing each run's time series (the schema's
    /// four-input form, one row per control period) to
    /// `DIR/flights/sweep_<index>.csv` and its summary with the controller
    /// settings it flew with to `DIR/flights/sweep_<index>.json` as it ends. The metrics are the same
    /// bits as without.
    pub fn with_series(self, dir: &std::path::Path) -> Self {
        Self {
            series: Some(dir.to_owned()),
            ..self
        }
    }

    /// The base spec.
    pub fn base(&self) -> &CompareSpec {
        &self.base
    }

    /// Checks that every parameter of `spec` is one this runner reads and,
    /// for the first 100 000 runs, that each run's values are valid. The
    /// message names the run, the parameter, its value and what is allowed.
    pub fn check(&self, spec: &SweepSpec) -> Result<(), String> {
        let mut names: Vec<&String> = spec.fixed.keys().collect();
        if let Some(g) = &spec.grid {
            names.extend(g.parameters.keys());
        }
        if let Some(r) = &spec.random {
            names.extend(r.parameters.keys());
        }
        for n in names {
            if let Some((_, hint)) = HINTS.iter().find(|(h, _)| h == n) {
                return Err(format!(
                    "sweep parameter `{n}` is not a flight parameter ({hint})"
                ));
            }
            if !FLIGHT_PARAMETERS.contains(&n.as_str()) && !n.starts_with("controllers.") {
                return Err(format!(
                    "sweep parameter `{n}` is not a flight parameter (allowed: {}, \
                     controllers.<name>.<field>, controllers.<name>.<field>*)",
                    FLIGHT_PARAMETERS.join(", ")
                ));
            }
        }
        // A typo in `[limits]` would judge nothing ("within limits" everywhere).
        for name in spec.limits.keys() {
            if !METRICS.contains(&name.as_str()) {
                return Err(format!(
                    "sweep spec field `limits.{name}` is not a metric (allowed: {})",
                    METRICS.join(", ")
                ));
            }
        }
        for i in 0..spec.len().min(100_000) {
            let run = spec.run(i);
            self.setup(&run, 0).map_err(|e| format!("run {i}: {e}"))?;
        }
        Ok(())
    }

    fn setup(&self, run: &RunSpec, seed: u64) -> Result<Setup<'_>, String> {
        let text = |name: &str| -> Result<Option<&str>, String> {
            match run.get(name) {
                None => Ok(None),
                Some(v) => v
                    .as_str()
                    .map(Some)
                    .ok_or_else(|| format!("parameter `{name}` = {v}: allowed a text value")),
            }
        };
        let opt = |name: &str, lo: f64, hi: f64, allowed: &str| -> Result<Option<f64>, String> {
            match run.get(name) {
                None => Ok(None),
                Some(v) => match v.as_f64() {
                    Some(x) if x.is_finite() && x >= lo && x <= hi => Ok(Some(x)),
                    Some(x) => Err(format!(
                        "parameter `{name}` = {}: allowed {allowed}",
                        flatloops_sim::setting::number(x)
                    )),
                    None => Err(format!(
                        "parameter `{name}` = {}: a {}, not a number (allowed a number {allowed})",
                        v.quoted(),
                        v.kind()
                    )),
                },
            }
        };
        let number = |name: &str, lo: f64, hi: f64, allowed: &str| -> Result<f64, String> {
            Ok(opt(name, lo, hi, allowed)?.unwrap_or(0.0))
        };
        let whole = |name: &str, lo: f64, hi: f64, allowed: &str| -> Result<Option<f64>, String> {
            match opt(name, lo, hi, allowed)? {
                Some(x) if x.fract() != 0.0 => {
                    Err(format!("parameter `{name}` = {x}: allowed {allowed}"))
                }
                x => Ok(x),
            }
        };
        let controller = match text("controller")? {
            None => "flatness",
            Some(name) => controller_name(name).map_err(|_| {
                format!(
                    "parameter `controller` = {name}: allowed {}",
                    CONTROLLER_NAMES.join(", ")
                )
            })?,
        };
        let settings = self.settings(run, controller)?;
        let feedback = match text("feedback")? {
            None => Feedback::True,
            Some(name) => Feedback::ALL
                .into_iter()
                .find(|f| f.name() == name)
                .ok_or_else(|| {
                    format!("parameter `feedback` = {name}: allowed true, ekf, hinf, dkf")
                })?,
        };
        let flight = match text("flight")? {
            None => &self.base.flights[0],
            Some(name) => self
                .base
                .flights
                .iter()
                .find(|f| f.name == name)
                .ok_or_else(|| {
                    let names: Vec<&str> =
                        self.base.flights.iter().map(|f| f.name.as_str()).collect();
                    format!(
                        "parameter `flight` = {name}: allowed a flight of the base spec ({})",
                        names.join(", ")
                    )
                })?,
        };
        let mut spec = self.base.clone();
        if run.get("duration").is_some() {
            let allowed = "in (0, 3600] s and a whole number (>= 1) of the base spec's steps";
            let d = number("duration", f64::MIN_POSITIVE, 3600.0, allowed)?;
            // The flight is integrated in whole steps: a duration between
            // two of them would be flown as another and recorded as asked.
            let n = (d / spec.step).round();
            if !(n >= 1.0 && (n * spec.step - d).abs() <= 1e-9 * d) {
                return Err(format!("parameter `duration` = {d}: allowed {allowed}"));
            }
            spec.duration = d;
        }
        let inertia = |n| number(n, -50.0, 100.0, "in [-50, 100] %");
        let drag = |n| number(n, -100.0, 500.0, "in [-100, 500] %");
        let truth = crate::scenario::Mismatch {
            mass: inertia("mass")?,
            ixx: inertia("ixx")?,
            iyy: inertia("iyy")?,
            izz: inertia("izz")?,
            kx: drag("kx")?,
            ky: drag("ky")?,
            kz: drag("kz")?,
        }
        .apply(&spec.vehicle.vehicle());

        // The rotors as built and a rotor fault need rotor actuation.
        let pct = |n| number(n, -50.0, 100.0, "in [-50, 100] %");
        let rotor_change = crate::compare::DisturbanceSpec {
            arm_length: pct("arm_length")?,
            thrust_coefficient: pct("thrust_coefficient")?,
            torque_coefficient: pct("torque_coefficient")?,
            ..Default::default()
        };
        let rotors = rotor_change.rotor_truth(&airframe(spec.vehicle));
        let fraction = opt("fault_fraction", 0.0, 1.0, "in [0, 1]")?;
        let rotor = whole("fault_rotor", 1.0, 4.0, "1, 2, 3 or 4")?;
        let time = opt("fault_time", 0.0, 3600.0, "in [0, 3600] s")?;
        let rotor_fault = match fraction {
            Some(fraction) => Some(RotorFault {
                rotor: rotor.unwrap_or(1.0) as usize,
                fraction,
                time: time.unwrap_or(0.0),
            }),
            None => {
                for (name, v) in [("fault_rotor", rotor), ("fault_time", time)] {
                    if let Some(v) = v {
                        return Err(format!(
                            "parameter `{name}` = {v}: allowed only with `fault_fraction`"
                        ));
                    }
                }
                None
            }
        };
        if spec.actuation == ActuationSpec::Wrench {
            for name in [
                "arm_length",
                "thrust_coefficient",
                "torque_coefficient",
                "fault_fraction",
            ] {
                if let Some(v) = run.get(name) {
                    return Err(format!(
                        "parameter `{name}` = {v}: allowed only when the base spec's actuation \
                         is through rotors (it is `wrench`)"
                    ));
                }
            }
        }

        // Wind: a mean along the heading, one gust along it, Dryden turbulence.
        let speed = number("wind_speed", 0.0, 30.0, "in [0, 30] m/s")?;
        let heading = number("wind_heading", -360.0, 360.0, "in [-360, 360] deg")? / DEG;
        let along = [heading.cos(), heading.sin(), 0.0];
        let mut wind = WindSettings {
            constant: along.map(|c| c * speed),
            ..WindSettings::default()
        };
        let gust = number("gust_amplitude", 0.0, 30.0, "in [0, 30] m/s")?;
        let start = opt("gust_start", 0.0, 3600.0, "in [0, 3600] s")?;
        let length = opt("gust_duration", f64::MIN_POSITIVE, 60.0, "in (0, 60] s")?;
        if gust > 0.0 {
            wind.gusts.push(Gust {
                start: start.unwrap_or(5.0),
                duration: length.unwrap_or(2.0),
                amplitude: along.map(|c| c * gust),
            });
        }
        let w20 = number("w20", 0.0, 50.0, "in [0, 50] m/s")?;
        let altitude = opt(
            "turbulence_altitude",
            3.048,
            304.8,
            "in [3.048, 304.8] m (the low-altitude Dryden model)",
        )?;
        if w20 > 0.0 {
            wind.dryden = Some(DrydenSettings {
                altitude: altitude.unwrap_or(10.0),
                w20,
                airspeed: speed.max(1.0),
                heading,
            });
        }
        if wind.constant == [0.0; 3] && wind.gusts.is_empty() && wind.dryden.is_none() {
            wind = WindSettings::default();
        }

        // Sensors: the base spec's, with noise levels, rate and delay set.
        let mut sensors = spec.sensors.unwrap_or_default();
        let noise = "in [0, 10] (m, rad or rad/s)";
        if let Some(x) = opt("pos_noise", 0.0, 10.0, noise)? {
            sensors.position_noise = [x; 3];
        }
        if let Some(x) = opt("att_noise", 0.0, 10.0, noise)? {
            sensors.attitude_noise = [x; 3];
        }
        if let Some(x) = opt("rate_noise", 0.0, 10.0, noise)? {
            sensors.rate_noise = [x; 3];
        }
        if let Some(k) = opt("noise_scale", 0.0, 100.0, "in [0, 100]")? {
            for v in [
                &mut sensors.position_noise,
                &mut sensors.attitude_noise,
                &mut sensors.rate_noise,
            ] {
                *v = v.map(|s| s * k);
            }
        }
        let rate_allowed = "in (0, 1e6] Hz, its period a whole number of control periods";
        if let Some(r) = opt("rate_hz", f64::MIN_POSITIVE, 1e6, rate_allowed)? {
            sensors.rate_hz = Some(r);
            if sensors.period_steps(spec.control_period).is_err() {
                return Err(format!("parameter `rate_hz` = {r}: allowed {rate_allowed}"));
            }
        }
        if let Some(n) = whole(
            "delay_steps",
            0.0,
            1000.0,
            "a whole number of steps in [0, 1000]",
        )? {
            sensors.delay_steps = n as usize;
        }

        let disturb = DisturbSettings {
            seed,
            wind,
            sensors,
            feedback,
            estimator: spec.estimator.unwrap_or_default(),
            rotor_fault,
        };
        // Everything above is in range; this catches combinations.
        disturb.validate().map_err(|e| e.to_string())?;
        Ok(Setup {
            spec,
            flight,
            controller,
            settings,
            truth,
            rotors,
            disturb,
        })
    }

    /// The settings controller `controller` flies with in `run` (see the
    /// module documentation); every other controller a `controllers.…`
    /// parameter names is checked too.
    fn settings(
        &self,
        run: &RunSpec,
        controller: &'static str,
    ) -> Result<ControllerSettings, String> {
        let mut named: Vec<&str> = vec![controller];
        for key in run.params.keys() {
            if let Some(rest) = key.strip_prefix("controllers.") {
                let name = rest.split('.').next().unwrap_or(rest);
                let name = controller_name(name.trim_end_matches('*'))
                    .map_err(|e| format!("parameter `{key}`: {e}"))?;
                if !named.contains(&name) {
                    named.push(name);
                }
            }
        }
        let mut flown = None;
        for name in named {
            let s = self.settings_of(run, name)?;
            if name == controller {
                flown = Some(s);
            }
        }
        Ok(flown.expect("the flown controller is named first"))
    }

    fn settings_of(&self, run: &RunSpec, name: &'static str) -> Result<ControllerSettings, String> {
        let mut s = self
            .base
            .controller_settings(name)
            .map_err(|e| e.to_string())?;
        let table_key = format!("controllers.{name}");
        if let Some(v) = run.get(&table_key) {
            let table = v
                .as_str()
                .and_then(|t| toml::from_str::<toml::Table>(&format!("t = {t}")).ok())
                .and_then(|mut t| match t.remove("t") {
                    Some(toml::Value::Table(t)) => Some(t),
                    _ => None,
                })
                .ok_or_else(|| {
                    format!("parameter `{table_key}` = {v}: allowed a table as inline TOML")
                })?;
            s = merge_over(s, &table).map_err(|e| format!("parameter `{table_key}`: {e}"))?;
        }
        let prefix = format!("{table_key}.");
        let fields: Vec<(&String, &str)> = run
            .params
            .keys()
            .filter_map(|k| k.strip_prefix(&prefix).map(|p| (k, p)))
            .collect();
        let (scales, sets): (Vec<_>, Vec<_>) =
            fields.into_iter().partition(|(_, p)| p.ends_with('*'));
        for (key, path) in sets.into_iter().chain(scales) {
            let v = &run.params[key];
            let mode = match (path.strip_suffix('*'), v) {
                (Some(_), ParamValue::Number(k)) => SetMode::Scale(*k),
                (Some(_), _) => {
                    return Err(format!(
                        "parameter `{key}` = {v}: allowed a number (the factor)"
                    ))
                }
                (None, ParamValue::Number(x)) => SetMode::Set(toml::Value::Float(*x)),
                (None, ParamValue::Bool(b)) => SetMode::Set(toml::Value::Boolean(*b)),
                (None, ParamValue::Text(t)) => SetMode::Set(toml::Value::String(t.clone())),
            };
            s = set_path(s, path.trim_end_matches('*'), mode)
                .map_err(|e| format!("parameter `{key}` = {v}: {e}"))?;
        }
        Ok(s)
    }

    /// Flies one run; `seed` drives its turbulence and sensor noise.
    pub fn run(&self, run: &RunSpec, seed: u64) -> RunRecord {
        let s = match self.setup(run, seed) {
            Ok(s) => s,
            Err(e) => return RunRecord::failed(e),
        };
        let cell = Cell {
            spec: &s.spec,
            flight: s.flight,
            truth: s.truth,
            rotors: s.rotors,
            disturbance: "sweep",
            controller: s.controller,
            settings: s.settings,
            disturb: s.disturb,
        };
        let log = if self.series.is_some() {
            Log::Samples
        } else {
            Log::Summary
        };
        let flight = match cell.fly(log) {
            Ok(f) => f,
            Err(e) => return RunRecord::failed(e.to_string()),
        };
        // The summary's figures (max_tilt over every step) either way.
        let row = cell.row(&flight, Log::Summary);
        if let Some(dir) = &self.series {
            let name = format!("sweep_{:06}", run.index);
            for (path, text) in [
                (files::flight_csv(dir, &name), cell.series_csv(&flight)),
                (files::flight_json(dir, &name), cell.summary_json(&row)),
            ] {
                if let Err(e) = write_atomic(&path, text.as_bytes()) {
                    return RunRecord::failed(format!("cannot write {}: {e}", path.display()));
                }
            }
        }
        let mut metrics = vec![
            ("pos_rmse".to_string(), row.position_rmse),
            ("max_pos_err".to_string(), row.position_max),
            ("att_rmse".to_string(), row.attitude_rmse * DEG),
            ("max_att_err".to_string(), row.attitude_max * DEG),
            ("peak_thrust".to_string(), row.peak_thrust),
            ("max_tilt".to_string(), row.max_tilt * DEG),
            ("saturation_time".to_string(), row.saturation_time),
            ("flown".to_string(), row.flown),
        ];
        if run.get("feedback").is_some() {
            metrics.push(("est_rmse".to_string(), row.estimate_rmse));
        }
        let mut rec = RunRecord::ok(metrics);
        if !(row.completed && row.finite) {
            rec.status = RunStatus::Diverged;
            rec.message = Some(row.stop.clone().unwrap_or_else(|| {
                format!(
                    "flight stopped at t = {:.3} s (finite: {})",
                    row.flown, row.finite
                )
            }));
        }
        rec
    }
}

#[cfg(test)]
#[path = "flights_tests.rs"]
mod tests;
