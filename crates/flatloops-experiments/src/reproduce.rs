//! The paper's experiment: Table II (eight helical flights with an exact
//! model) and Table III (one flight while the plant's Ky differs from the
//! controller's by 0, 10, …, 60 %).
//!
//! The experiment is described by `scenarios/paper/reproduce.toml`, which names
//! the scenario files of each table. The same files are built into the
//! library, so `reproduce` works from any directory.

use crate::output::{fly, ScenarioRun};
use crate::scenario::{Scenario, ScenarioError};
use crate::schema::atomic::write_atomic_named;
use crate::schema::files;
use crate::table::RmseTable;
use flatloops_sim::simulate::ControlMode;
use rayon::prelude::*;
use serde::Deserialize;
use std::path::{Path, PathBuf};

/// The `reproduce.toml` file.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ReproduceSpec {
    /// Scenario files of Table II, one per row.
    pub table2: Vec<String>,
    /// Table III.
    pub table3: Table3Spec,
}

/// Table III: one base flight, one plant parameter varied.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Table3Spec {
    /// Scenario file of the base flight.
    pub base: String,
    /// Which plant parameter differs (a `[mismatch]` key, e.g. "ky").
    pub parameter: String,
    /// The differences, in percent.
    pub percent: Vec<f64>,
}

/// The built-in copies of `scenarios/paper/*.toml`.
pub const BUILTIN: &[(&str, &str)] = &[
    (
        "reproduce.toml",
        include_str!("../../../scenarios/paper/reproduce.toml"),
    ),
    (
        "test1.toml",
        include_str!("../../../scenarios/paper/test1.toml"),
    ),
    (
        "test2.toml",
        include_str!("../../../scenarios/paper/test2.toml"),
    ),
    (
        "test3.toml",
        include_str!("../../../scenarios/paper/test3.toml"),
    ),
    (
        "test4.toml",
        include_str!("../../../scenarios/paper/test4.toml"),
    ),
    (
        "test5.toml",
        include_str!("../../../scenarios/paper/test5.toml"),
    ),
    (
        "test6.toml",
        include_str!("../../../scenarios/paper/test6.toml"),
    ),
    (
        "test7.toml",
        include_str!("../../../scenarios/paper/test7.toml"),
    ),
    (
        "test8.toml",
        include_str!("../../../scenarios/paper/test8.toml"),
    ),
];

/// Every flight of the experiment, loaded and validated, before anything runs.
#[derive(Debug, Clone)]
pub struct Experiment {
    /// Table II rows.
    pub table2: Vec<Scenario>,
    /// Table III rows, with their mismatch percentages.
    pub table3: Vec<(f64, Scenario)>,
    /// The varied parameter.
    pub parameter: String,
}

/// Reads a file from `dir`, or from the built-in copies when `dir` is `None`.
fn read(dir: Option<&Path>, name: &str) -> Result<(String, String), ScenarioError> {
    match dir {
        Some(d) => {
            let p = d.join(name);
            let text =
                crate::schema::files::read_input(&p).map_err(|source| ScenarioError::Io {
                    path: p.display().to_string(),
                    source,
                })?;
            Ok((p.display().to_string(), text))
        }
        None => BUILTIN
            .iter()
            .find(|(n, _)| *n == name)
            .map(|(n, t)| (format!("<built-in scenarios/paper/{n}>"), t.to_string()))
            .ok_or_else(|| ScenarioError::Io {
                path: name.into(),
                source: std::io::Error::new(
                    std::io::ErrorKind::NotFound,
                    "not a built-in scenario",
                ),
            }),
    }
}

impl Experiment {
    /// Loads `reproduce.toml` and every scenario it names from `dir`
    /// (or the built-in copies), validating all of them.
    pub fn load(dir: Option<&Path>) -> Result<Self, ScenarioError> {
        let (path, text) = read(dir, "reproduce.toml")?;
        let spec: ReproduceSpec = ScenarioError::parse(&text, &path)?;
        let invalid = |field: String, value: String, allowed: &str| {
            ScenarioError::invalid(&path, field, value, allowed)
        };
        // A file name in the scenarios folder: no folders, so a spec cannot
        // reach files elsewhere.
        let load = |field: String, name: &str| {
            let plain =
                !name.is_empty() && name != "." && name != ".." && !name.contains(['/', '\\']);
            if !plain {
                return Err(invalid(
                    field,
                    format!("{name:?}"),
                    "a file name in the scenarios folder (no path)",
                ));
            }
            let (p, t) = read(dir, name)?;
            Scenario::from_toml(&t, &p)
        };
        if spec.table2.is_empty() {
            return Err(invalid(
                "table2".into(),
                "[]".into(),
                "at least one scenario file",
            ));
        }
        if spec.table3.percent.is_empty() {
            return Err(invalid(
                "table3.percent".into(),
                "[]".into(),
                "at least one percentage",
            ));
        }
        let table2 = spec
            .table2
            .iter()
            .enumerate()
            .map(|(i, n)| load(format!("table2[{i}]"), n))
            .collect::<Result<Vec<_>, _>>()?;
        let base = load("table3.base".into(), &spec.table3.base)?;
        let mut table3 = Vec::new();
        for (i, &p) in spec.table3.percent.iter().enumerate() {
            if spec.table3.percent[..i].contains(&p) {
                return Err(invalid(
                    format!("table3.percent[{i}]"),
                    p.to_string(),
                    "each percentage once",
                ));
            }
            let mut s = base.clone();
            if !s.mismatch.set(&spec.table3.parameter, p) {
                return Err(invalid(
                    "table3.parameter".into(),
                    spec.table3.parameter.clone(),
                    "one of mass, kx, ky, kz, ixx, iyy, izz",
                ));
            }
            s.name = format!("table3_{}_{}", spec.table3.parameter, format_percent(p));
            s.description = format!(
                "{} with the plant's {} {:+}% off the controller's",
                base.name, spec.table3.parameter, p
            );
            s.validate(&path)?;
            table3.push((p, s));
        }
        // Each flight writes flights/<name>.csv and .json: two flights of one
        // name would overwrite each other's files.
        for (i, sc) in table2.iter().enumerate() {
            let again = table2[..i].iter().any(|o| o.name == sc.name)
                || table3.iter().any(|(_, o)| o.name == sc.name);
            if again {
                return Err(invalid(
                    format!("table2[{i}]"),
                    format!("{} (name = {:?})", spec.table2[i], sc.name),
                    "a scenario whose name no other flight of the experiment has",
                ));
            }
        }
        Ok(Self {
            table2,
            table3,
            parameter: spec.table3.parameter,
        })
    }

    /// Flies every flight (in parallel) and returns the results in order:
    /// Table II rows, then Table III rows.
    pub fn run(&self) -> Result<Reproduction, ScenarioError> {
        let all: Vec<&Scenario> = self
            .table2
            .iter()
            .chain(self.table3.iter().map(|(_, s)| s))
            .collect();
        let flights = all
            .par_iter()
            .map(|s| fly(s))
            .collect::<Result<Vec<_>, _>>()?;
        let rows = |fs: &[ScenarioRun], label: &dyn Fn(usize) -> String| {
            fs.iter()
                .enumerate()
                .map(|(i, f)| (label(i), f.metrics.rmse))
                .collect::<Vec<_>>()
        };
        let n2 = self.table2.len();
        let first = &self
            .table2
            .first()
            .ok_or_else(|| {
                ScenarioError::invalid("reproduce", "table2", "[]", "at least one scenario")
            })?
            .simulation;
        let control = match first.control {
            ControlMode::Continuous => "continuous-time control".to_string(),
            ControlMode::Held => {
                format!("control held at {} Hz", first.control_rate.unwrap_or(0.0))
            }
        };
        let note = format!(
            "Exact model unless stated; RK4 step {} s, {control}; RMSE over samples every {} s, both ends included; \
             x1–x6 against x*₁,₆, x7–x12 against ẋ*₁,₆. Conditions of each row: `flights/<name>.json`.",
            first.step, first.sample_interval
        );
        let table2 = RmseTable {
            title: "Table II — tracking RMSE × 10⁻³, disturbance-free".into(),
            label: "test".into(),
            rows: rows(&flights[..n2], &|i| self.table2[i].name.clone()),
            notes: vec![note.clone()],
        };
        let table3 = RmseTable {
            title: format!(
                "Table III — tracking RMSE × 10⁻³, plant {} off the controller's",
                self.parameter
            ),
            label: format!("Δ{} %", self.parameter),
            rows: rows(&flights[n2..], &|i| format_percent(self.table3[i].0)),
            notes: vec![note],
        };
        Ok(Reproduction {
            table2,
            table3,
            flights,
        })
    }
}

/// A percentage as it appears in a flight name: `10`, `-20`, `12p5` for 12.5
/// (names hold letters, digits, '-' and '_' only).
fn format_percent(p: f64) -> String {
    if p.fract() == 0.0 {
        format!("{p:.0}")
    } else {
        format!("{p}").replace('.', "p")
    }
}

/// The outcome of [`Experiment::run`].
#[derive(Debug, Clone)]
pub struct Reproduction {
    /// Table II.
    pub table2: RmseTable,
    /// Table III.
    pub table3: RmseTable,
    /// Every flight, Table II rows first.
    pub flights: Vec<ScenarioRun>,
}

impl Reproduction {
    /// Writes `table2.md|csv` and `table3.md|csv` into `dir`, each
    /// atomically; returns the paths written.
    pub fn write_tables(&self, dir: &Path) -> std::io::Result<Vec<PathBuf>> {
        let mut written = Vec::new();
        for (stem, table) in [(files::TABLE2, &self.table2), (files::TABLE3, &self.table3)] {
            for (ext, text) in [
                (files::MARKDOWN, table.markdown()),
                (files::CSV, table.csv()),
            ] {
                let path = files::table(dir, stem, ext);
                write_atomic_named(&path, text.as_bytes())?;
                written.push(path);
            }
        }
        Ok(written)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[allow(dead_code)]
    mod edits {
        include!("../tests/common/edits.rs");
    }

    /// A scenarios folder holding the built-in files and `reproduce.toml` = `spec`.
    fn folder(tag: &str, spec: &str) -> std::path::PathBuf {
        let d =
            std::env::temp_dir().join(format!("flatloops-reproduce-{}-{tag}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).unwrap();
        for (name, text) in BUILTIN {
            std::fs::write(d.join(name), text).unwrap();
        }
        std::fs::write(d.join("reproduce.toml"), spec).unwrap();
        d
    }

    fn rejected(tag: &str, spec: &str) -> (String, String) {
        let d = folder(tag, spec);
        let e = Experiment::load(Some(&d)).expect_err(tag);
        let _ = std::fs::remove_dir_all(&d);
        match e {
            ScenarioError::Invalid { field, value, .. } => (field, value),
            e => panic!("{tag}: {e}"),
        }
    }

    const T3: &str = "[table3]\nbase = \"test6.toml\"\nparameter = \"ky\"\n";

    /// Checks the cases `[[name]]` of the case file on the spec of Table II
    /// of test1 and Table III of test6 at 0 %: each is refused naming the
    /// case's field (and value, where given). Returns how many ran.
    fn assert_rejected(name: &str) -> usize {
        let base = format!("table2 = [\"test1.toml\"]\n{T3}percent = [0.0]\n");
        let cases = include_str!("../tests/cases/reproduce.toml");
        let mut i = 0;
        edits::check(cases, name, &base, |e, text| {
            i += 1;
            let (field, value) = rejected(&format!("{name}{i}"), text);
            assert_eq!(field, e.field, "{}", e.to);
            if let Some(v) = &e.value {
                assert_eq!(&value, v, "{}", e.to);
            }
        })
    }

    #[test]
    fn empty_tables_are_rejected_not_indexed() {
        assert_eq!(assert_rejected("empty"), 2);
    }

    #[test]
    fn flights_that_would_share_files_are_rejected() {
        assert_eq!(assert_rejected("shared"), 2);
    }

    #[test]
    fn names_with_a_path_are_rejected() {
        assert_eq!(assert_rejected("path"), 1);
    }

    #[test]
    fn fractional_percentages_give_valid_flight_names() {
        let d = folder(
            "frac",
            &format!("table2 = [\"test1.toml\"]\n{T3}percent = [12.5, -7.25]\n"),
        );
        let exp = Experiment::load(Some(&d)).unwrap();
        let _ = std::fs::remove_dir_all(&d);
        let names: Vec<&str> = exp.table3.iter().map(|(_, s)| s.name.as_str()).collect();
        assert_eq!(names, ["table3_ky_12p5", "table3_ky_-7p25"]);
    }
}
