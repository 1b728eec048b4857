//! The quadrotor run function of a sweep: one realizable flight per run.
//!
//! [`FlightRunner`] maps a [`RunSpec`]'s named parameters onto one flight of
//! a base [`CompareSpec`] (the built-in `scenarios/compare.toml` unless
//! given), flown on the rigid-body truth plant by [`fly_vehicle`]:
//!
//! | parameter | kind | meaning | default |
//! |---|---|---|---|
//! | `controller` | text | `flatness`, `pid`, `se3` or `backstepping` | `flatness` |
//! | `flight` | text | a flight name of the base spec | its first flight |
//! | `duration` | number | flight duration \[s\], in (0, 3600], a whole number of steps | the base spec's |
//! | `mass` | number | % change of the plant's mass, in \[−50, 100\] | 0 |
//! | `ixx`, `iyy`, `izz` | number | % change of each inertia, in \[−50, 100\] | 0 |
//! | `kx`, `ky`, `kz` | number | % change of each drag coefficient, in \[−100, 500\] | 0 |
//!
//! Any other parameter name is an error ([`FlightRunner::check`]), so a typo
//! does not silently fly the nominal vehicle.
//!
//! Metrics of each run (over every integration step): `pos_rmse` and
//! `max_pos_err` \[m\], `att_rmse` and `max_att_err` \[deg\], `peak_thrust`
//! \[N\], `max_tilt` \[deg\], `saturation_time` \[s\] (any rotor clamped)
//! and `flown` \[s\]. A run is [`RunStatus::Ok`] when it flew to the end and
//! stayed finite, [`RunStatus::Diverged`] otherwise; a spec's `[limits]`
//! (e.g. `max_tilt = 50.0`) decide "within limits".

use super::engine::{RunRecord, RunStatus};
use super::spec::{RunSpec, SweepSpec};
use crate::compare::{fly_vehicle, CompareSpec, ControllerKind};

/// The parameter names a [`FlightRunner`] reads.
pub const FLIGHT_PARAMETERS: [&str; 10] = [
    "controller",
    "flight",
    "duration",
    "mass",
    "ixx",
    "iyy",
    "izz",
    "kx",
    "ky",
    "kz",
];

const DEG: f64 = 180.0 / core::f64::consts::PI;

/// Flies sweep runs as flights of a base comparison spec.
#[derive(Debug, Clone)]
pub struct FlightRunner {
    base: CompareSpec,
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
    controller: ControllerKind,
    truth: flatloops::Vehicle,
}

impl FlightRunner {
    /// On `base`: its vehicle preset, drag model, timing, actuation and
    /// flights.
    pub fn new(base: CompareSpec) -> Self {
        Self { base }
    }

    /// The base spec.
    pub fn base(&self) -> &CompareSpec {
        &self.base
    }

    /// Checks that every parameter of `spec` is one this runner reads and,
    /// for the first 100 000 runs, that each run's values are valid. The
    /// message names the run, the parameter and what is allowed.
    pub fn check(&self, spec: &SweepSpec) -> Result<(), String> {
        let mut names: Vec<&String> = spec.fixed.keys().collect();
        if let Some(g) = &spec.grid {
            names.extend(g.parameters.keys());
        }
        if let Some(r) = &spec.random {
            names.extend(r.parameters.keys());
        }
        for n in names {
            if !FLIGHT_PARAMETERS.contains(&n.as_str()) {
                return Err(format!(
                    "sweep parameter `{n}` is not a flight parameter (allowed: {})",
                    FLIGHT_PARAMETERS.join(", ")
                ));
            }
        }
        for i in 0..spec.len().min(100_000) {
            let run = spec.run(i);
            self.setup(&run).map_err(|e| format!("run {i}: {e}"))?;
        }
        Ok(())
    }

    fn setup(&self, run: &RunSpec) -> Result<Setup<'_>, String> {
        let text = |name: &str| -> Result<Option<&str>, String> {
            match run.get(name) {
                None => Ok(None),
                Some(v) => v
                    .as_str()
                    .map(Some)
                    .ok_or_else(|| format!("parameter `{name}` = {v}: allowed a text value")),
            }
        };
        let number = |name: &str, lo: f64, hi: f64, allowed: &str| -> Result<f64, String> {
            match run.get(name) {
                None => Ok(0.0),
                Some(v) => match v.as_f64() {
                    Some(x) if x.is_finite() && x >= lo && x <= hi => Ok(x),
                    _ => Err(format!("parameter `{name}` = {v}: allowed {allowed}")),
                },
            }
        };
        let controller = match text("controller")? {
            None => ControllerKind::Flatness,
            Some(name) => ControllerKind::ALL
                .into_iter()
                .find(|c| c.name() == name)
                .ok_or_else(|| {
                    format!(
                        "parameter `controller` = {name}: allowed flatness, pid, se3, backstepping"
                    )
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
        let f = |p: f64| 1.0 + p / 100.0;
        let inertia = |n| number(n, -50.0, 100.0, "in [-50, 100] %").map(f);
        let drag = |n| number(n, -100.0, 500.0, "in [-100, 500] %").map(f);
        let nominal = spec.vehicle.vehicle();
        let truth = flatloops::Vehicle {
            mass: nominal.mass * inertia("mass")?,
            ixx: nominal.ixx * inertia("ixx")?,
            iyy: nominal.iyy * inertia("iyy")?,
            izz: nominal.izz * inertia("izz")?,
            kx: nominal.kx * drag("kx")?,
            ky: nominal.ky * drag("ky")?,
            kz: nominal.kz * drag("kz")?,
            ..nominal
        };
        Ok(Setup {
            spec,
            flight,
            controller,
            truth,
        })
    }

    /// Flies one run (the seed is unused: the flights are deterministic).
    pub fn run(&self, run: &RunSpec, _seed: u64) -> RunRecord {
        let s = match self.setup(run) {
            Ok(s) => s,
            Err(e) => return RunRecord::failed(e),
        };
        let row = match fly_vehicle(&s.spec, s.flight, s.truth, "sweep", s.controller) {
            Ok(row) => row,
            Err(e) => return RunRecord::failed(e.to_string()),
        };
        let mut rec = RunRecord::ok([
            ("pos_rmse".to_string(), row.position_rmse),
            ("max_pos_err".to_string(), row.position_max),
            ("att_rmse".to_string(), row.attitude_rmse * DEG),
            ("max_att_err".to_string(), row.attitude_max * DEG),
            ("peak_thrust".to_string(), row.peak_thrust),
            ("max_tilt".to_string(), row.max_tilt * DEG),
            ("saturation_time".to_string(), row.saturation_time),
            ("flown".to_string(), row.flown),
        ]);
        if !(row.completed && row.finite) {
            rec.status = RunStatus::Diverged;
            rec.message = Some(format!(
                "flight stopped at t = {:.3} s (finite: {})",
                row.flown, row.finite
            ));
        }
        rec
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn spec(text: &str) -> SweepSpec {
        SweepSpec::from_toml(text).unwrap()
    }

    #[test]
    fn short_flights_give_finite_metrics() {
        let s = spec(
            "seed = 3\n[fixed]\nduration = 1.0\n[grid.parameters]\n\
             controller = [\"flatness\", \"pid\", \"se3\", \"backstepping\"]\nky = [0.0, 60.0]\n",
        );
        let r = FlightRunner::default();
        r.check(&s).unwrap();
        for i in 0..s.len() {
            let rec = r.run(&s.run(i), 0);
            assert_eq!(rec.status, RunStatus::Ok, "{:?}", rec.message);
            assert!(rec.metrics.values().all(|v| v.is_finite()), "{rec:?}");
            assert!((rec.metrics["flown"] - 1.0).abs() < 1e-9);
            assert!(rec.metrics["pos_rmse"] < 0.5, "{rec:?}");
        }
    }

    #[test]
    fn nominal_run_matches_compare() {
        use crate::compare::{run_compare, CompareSpec};
        let mut base = CompareSpec::default_spec();
        base.duration = 1.0;
        base.controllers = vec![ControllerKind::Se3];
        base.flights.truncate(1);
        base.disturbances.truncate(1);
        let row = &run_compare(&base).unwrap().rows[0];
        let s = spec("seed = 0\n[fixed]\ncontroller = \"se3\"\n[grid.parameters]\nmass = [0.0]\n");
        let rec = FlightRunner::new(base).run(&s.run(0), 0);
        assert_eq!(rec.metrics["pos_rmse"], row.position_rmse);
        assert_eq!(rec.metrics["peak_thrust"], row.peak_thrust);
    }

    #[test]
    fn shipped_specs_validate() {
        let r = FlightRunner::default();
        for (name, text, runs) in [
            (
                "table3_general",
                include_str!("../../../../scenarios/sweeps/table3_general.toml"),
                256,
            ),
            (
                "robustness_10k",
                include_str!("../../../../scenarios/sweeps/robustness_10k.toml"),
                10_000,
            ),
        ] {
            let s = SweepSpec::from_toml(text).unwrap_or_else(|e| panic!("{name}: {e}"));
            assert_eq!(s.len(), runs, "{name}");
            r.check(&s).unwrap_or_else(|e| panic!("{name}: {e}"));
        }
    }

    #[test]
    fn bad_parameters_are_named() {
        let r = FlightRunner::default();
        let e = r
            .check(&spec("seed = 0\n[grid.parameters]\nmas = [10.0]\n"))
            .unwrap_err();
        assert!(e.contains("`mas`"), "{e}");
        let e = r
            .check(&spec(
                "seed = 0\n[grid.parameters]\ncontroller = [\"lqr\"]\n",
            ))
            .unwrap_err();
        assert!(e.contains("controller") && e.contains("lqr"), "{e}");
        let e = r
            .check(&spec("seed = 0\n[grid.parameters]\nkx = [0.0, 900.0]\n"))
            .unwrap_err();
        assert!(e.contains("run 1") && e.contains("kx"), "{e}");
        let e = r
            .check(&spec("seed = 0\n[grid.parameters]\nflight = [\"loop\"]\n"))
            .unwrap_err();
        assert!(e.contains("circle"), "{e}");
        // 1 ms steps: 1e-300 s and 0.0105 s are not whole numbers of them.
        for d in ["1e-300", "0.0105"] {
            let e = r
                .check(&spec(&format!(
                    "seed = 0\n[grid.parameters]\nduration = [1.0, {d}]\n"
                )))
                .unwrap_err();
            assert!(e.contains("run 1") && e.contains("duration"), "{e}");
        }
    }
}
