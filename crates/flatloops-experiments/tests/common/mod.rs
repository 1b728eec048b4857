//! The parsers of every file kind the tool reads, as one function each,
//! and the shipped files of each kind: what the file tests feed and mutate.
#![allow(dead_code)]

pub mod edits;

use flatloops_experiments::compare::{CompareError, CompareSpec, SettingsFile};
use flatloops_experiments::roa::RoaSpec;
use flatloops_experiments::scenario::Scenario;
use flatloops_experiments::sweep::flights::FlightRunner;
use flatloops_experiments::sweep::{RunResult, SweepSpec};
use flatloops_experiments::tune::TuneSpec;
use std::path::Path;

/// A kind of input file.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Kind {
    /// A paper-form scenario (`flatloops run`).
    Scenario,
    /// A comparison spec (`flatloops compare`, `sweep --compare`).
    Compare,
    /// A sweep spec (`flatloops sweep`).
    Sweep,
    /// One line of a results file (`merge`, a resumed `sweep`).
    Results,
    /// A tune spec (`flatloops tune`).
    Tune,
    /// A settings file (`tuned.toml`, a compare spec's `settings`).
    Settings,
    /// A region-of-attraction spec (`flatloops roa`).
    Roa,
}

pub const KINDS: [Kind; 7] = [
    Kind::Scenario,
    Kind::Compare,
    Kind::Sweep,
    Kind::Results,
    Kind::Tune,
    Kind::Settings,
    Kind::Roa,
];

/// Parses and validates `text` as a file of `kind`, as the command does
/// before it flies: the message, or `Ok`. A sweep spec is also checked
/// against the built-in base comparison (its parameters, metrics and the
/// values of its first runs; of a random sample, its first 200) when it
/// holds at most 2000 runs.
pub fn parse(kind: Kind, text: &str) -> Result<(), String> {
    match kind {
        Kind::Scenario => Scenario::from_toml(text, "s.toml")
            .map(|_| ())
            .map_err(|e| e.to_string()),
        // As if in scenarios/, where a `settings` file is looked for.
        Kind::Compare => {
            CompareSpec::from_toml(text, &scenarios().join("c.toml").display().to_string())
                .map(|_| ())
                .map_err(|e| e.to_string())
        }
        Kind::Tune => TuneSpec::from_toml(text, "t.toml")
            .map(|_| ())
            .map_err(|e| e.to_string()),
        Kind::Settings => SettingsFile::from_toml(text, "s.toml")
            .map(|_| ())
            .map_err(|e| e.to_string()),
        Kind::Sweep => {
            let mut spec = SweepSpec::from_toml(text).map_err(|e| e.to_string())?;
            // The same checks on fewer runs: a random sample's first 200.
            if let Some(r) = &mut spec.random {
                r.runs = r.runs.min(200);
            }
            if spec.len() <= 2000 {
                FlightRunner::default().check(&spec)?;
            }
            Ok(())
        }
        Kind::Results => serde_json::from_str::<RunResult>(text)
            .map(|_| ())
            .map_err(|e| e.to_string()),
        Kind::Roa => RoaSpec::from_toml(text, "r.toml")
            .map(|_| ())
            .map_err(|e| e.to_string()),
    }
}

fn scenarios() -> &'static Path {
    Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../../scenarios"))
}

/// The shipped files of `kind` as (name, text); for results, lines of the
/// forms a sweep writes.
pub fn shipped(kind: Kind) -> Vec<(String, String)> {
    let read_dir = |dir: &Path, keep: &dyn Fn(&str) -> bool| {
        let mut v: Vec<(String, String)> = std::fs::read_dir(dir)
            .unwrap()
            .map(|e| e.unwrap().path())
            .filter(|p| {
                p.extension().is_some_and(|x| x == "toml")
                    && keep(p.file_name().unwrap().to_str().unwrap())
            })
            .map(|p| {
                (
                    p.display().to_string(),
                    std::fs::read_to_string(&p).unwrap(),
                )
            })
            .collect();
        v.sort();
        v
    };
    match kind {
        Kind::Scenario => read_dir(&scenarios().join("paper"), &|n| n != "reproduce.toml"),
        Kind::Compare => read_dir(scenarios(), &|n| n.starts_with("compare")),
        Kind::Sweep => read_dir(&scenarios().join("sweeps"), &|_| true),
        Kind::Tune => read_dir(scenarios(), &|n| n.starts_with("tune")),
        Kind::Settings => read_dir(&scenarios().join("tuned"), &|_| true),
        Kind::Roa => read_dir(scenarios(), &|n| n.starts_with("region_of_attraction")),
        Kind::Results => vec![
            (
                "ok line".into(),
                r#"{"index":3,"seed":42,"params":{"controller":"pid","mass":10.0,"noisy":true},"status":"ok","metrics":{"pos_rmse":0.01,"max_tilt":null}}"#.into(),
            ),
            (
                "diverged line".into(),
                r#"{"index":0,"seed":1,"params":{},"status":"diverged","message":"stopped at t = 1 s","metrics":{}}"#.into(),
            ),
        ],
    }
}

/// `f`'s value, run on a pool of `threads` threads (of rayon: what the
/// runs of a comparison, tune or sweep are spread over).
pub fn on_threads<T: Send>(threads: usize, f: impl FnOnce() -> T + Send) -> T {
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap()
        .install(f)
}

/// The field a comparison spec's validation names for the spec `text`;
/// panics on any other outcome.
pub fn invalid_field_of(text: &str) -> String {
    match CompareSpec::from_toml(text, "t.toml") {
        Err(CompareError::Invalid { field, .. }) => field,
        other => panic!("expected an Invalid error, got {other:?}"),
    }
}

/// The field a comparison spec's validation names when the first `from` in
/// `base` (which must be there) becomes `to`; panics on any other outcome.
pub fn invalid_compare_field(base: &str, from: &str, to: &str) -> String {
    assert!(base.contains(from), "{from} not found");
    invalid_field_of(&base.replacen(from, to, 1))
}

/// Asserts, for each case of `[[name]]` in the case file `cases`, that
/// `base` so edited is refused naming the case's field
/// ([`invalid_field_of`]); returns how many cases ran.
pub fn assert_compare_fields(base: &str, cases: &str, name: &str) -> usize {
    edits::assert_fields(cases, name, base, invalid_field_of)
}
