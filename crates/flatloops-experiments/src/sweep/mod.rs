//! Sweeps: thousands of runs over a grid or a seeded random sample of named
//! parameters, in parallel, written as they end, resumable and shardable.
//!
//! The engine knows nothing of quadrotors: it calls a run function
//! `Fn(&RunSpec, seed) -> RunRecord` for each run, so it can fly any
//! controller on any scenario; the run function reads its parameters by name
//! from the [`RunSpec`].
//!
//! * **Deterministic.** Run `i` has seed `run_seed(spec.seed, i) =
//!   splitmix64(splitmix64(seed) ^ i)` ([`flatloops_sim::rng::run_seed`]); random
//!   parameters are drawn from that seed's own stream. A run's result depends
//!   on nothing else, so 1 and N threads give identical bits.
//! * **Written as it ends.** Each finished run is one JSON line ([`RunResult`])
//!   appended with a single `write` and a flush, in completion order.
//! * **Resumable.** Started again on the same file, [`run_sweep`] reads the
//!   finished indices (checking they match the spec), drops a partial last
//!   line, and flies only the rest. Cancelling through
//!   [`SweepOptions::cancel`] lets runs in flight finish.
//! * **Sharded.** [`Shard`] `K/N` holds the runs with `index mod N = K − 1`;
//!   [`merge`] joins shard outputs, sorted by index.
//! * **Summarised.** [`summarize`] gives mean, p50, p95 and max of every
//!   metric per group, and the fractions of runs finite and within limits.
//!
//! ```
//! use flatloops_experiments::sweep::{run_sweep, read_results, RunRecord, SweepOptions, SweepSpec};
//!
//! let spec = SweepSpec::from_toml(
//!     "seed = 1\n[grid]\nrepeats = 2\n[grid.parameters]\ngain = [1.0, 2.0]\n",
//! ).unwrap();
//! let dir = std::env::temp_dir().join(format!("flatloops-doc-{}", std::process::id()));
//! std::fs::create_dir_all(&dir).unwrap();
//! let out = dir.join("results.jsonl");
//! # let _ = std::fs::remove_file(&out);
//! let report = run_sweep(&spec, &out, &SweepOptions::default(), |run, seed| {
//!     let g = run.number("gain").unwrap();
//!     RunRecord::ok([("cost".to_string(), g * (seed % 7) as f64)])
//! }).unwrap();
//! assert_eq!(report.ran, 4);
//! assert_eq!(read_results(&out).unwrap().len(), 4);
//! # std::fs::remove_dir_all(&dir).unwrap();
//! ```

mod engine;
pub mod flights;
mod folder;
mod spec;
mod summary;

pub use engine::{
    merge, read_results, run_sweep, InputDigest, Progress, RunRecord, RunResult, RunStatus, Shard,
    SweepOptions, SweepReport,
};
pub use folder::{sweep_folder, FolderOptions, FolderReport};
pub use spec::{Distribution, GridSpec, ParamValue, RandomSpec, RunSpec, SweepSpec, MAX_RUNS};
pub use summary::{
    is_finite, percentile, summarize, to_markdown, within_limits, GroupSummary, MetricSummary,
};

use std::path::Path;

/// The usual name of a sweep's results file inside its output directory.
pub const RESULTS_FILE: &str = "results.jsonl";
/// Beside the results file: the digests of the inputs it was begun with,
/// which a resume must match (see [`InputDigest`]).
pub const INPUTS_FILE: &str = "results.inputs.json";

/// The summary written beside the results.
pub const SUMMARY_FILE: &str = "summary.md";

/// Writes `out/summary.md` (atomically) for the sweep `spec` read from
/// `label`: the number of runs in `results` and their statistics per group;
/// returns its path.
pub fn write_summary(
    out: &Path,
    label: &str,
    spec: &SweepSpec,
    results: &[RunResult],
) -> std::io::Result<std::path::PathBuf> {
    let nothing = nothing_finished(results)
        .map(|why| format!("**{why}.**\n\n"))
        .unwrap_or_default();
    let md = format!(
        "# Sweep `{label}`\n\n{} runs in {RESULTS_FILE}.\n\n{nothing}{}",
        results.len(),
        to_markdown(&summarize(results, &spec.group_names(), &spec.limits))
    );
    let path = out.join(SUMMARY_FILE);
    crate::schema::atomic::write_atomic_named(&path, md.as_bytes())?;
    Ok(path)
}

/// When runs are there and none of them flew to the end: what became of
/// them (`No run finished: 12 of 12 runs diverged`), for the summary and
/// the command's error; `None` when one finished, or there is none.
pub fn nothing_finished(results: &[RunResult]) -> Option<String> {
    if results.is_empty() || results.iter().any(|r| r.status == RunStatus::Ok) {
        return None;
    }
    let n = results.len();
    let count = |s| results.iter().filter(|r| r.status == s).count();
    let (diverged, failed) = (count(RunStatus::Diverged), count(RunStatus::Failed));
    let what = match (diverged, failed) {
        (d, 0) => format!("{d} of {n} runs diverged"),
        (0, f) => format!("{f} of {n} runs failed"),
        (d, f) => format!("{d} of {n} runs diverged and {f} failed"),
    };
    Some(format!("No run finished: {what}"))
}

/// What can go wrong in a sweep.
#[derive(Debug, thiserror::Error)]
pub enum SweepError {
    /// The spec is not valid TOML for a sweep.
    #[error("sweep spec: {0}")]
    Parse(String),
    /// A spec field has a value that is not allowed.
    #[error("sweep spec field `{field}` = {value}: allowed {allowed}")]
    Spec {
        /// Dotted name of the field.
        field: String,
        /// The value given.
        value: String,
        /// What is allowed.
        allowed: &'static str,
    },
    /// The `--shard` flag is not `K/N` with `1 <= K <= N`.
    #[error("--shard {0}: allowed K/N with 1 <= K <= N, e.g. 2/8")]
    Shard(String),
    /// A `[controllers.<name>]` table names no controller or holds an
    /// unknown field or a value out of range.
    #[error("sweep spec {0}")]
    Controllers(String),
    /// Reading or writing a file failed.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: String,
        /// The error.
        source: std::io::Error,
    },
    /// A results line could not be read.
    #[error("{path}, line {line}: not a sweep result ({reason})")]
    Corrupt {
        /// The file.
        path: String,
        /// 1-based line number.
        line: usize,
        /// The parser's message.
        reason: String,
    },
    /// The results file holds a run that this spec does not have (another
    /// spec wrote it).
    #[error("{path}: run {index} was made by a different sweep spec; use a new output")]
    Mismatch {
        /// The file.
        path: String,
        /// The run's index.
        index: u64,
    },
    /// The results file was begun from other inputs (another spec or base
    /// file, or other contents of one) than this invocation's.
    #[error("{path} was begun with {changed} other than now; resume with the same inputs, or use a new --out")]
    InputsChanged {
        /// The results file.
        path: String,
        /// The inputs that differ, by name, e.g. `the base file (--compare b.toml)`.
        changed: String,
    },
    /// Another process is writing the same results file.
    #[error("{path} is in use by another sweep (one sweep per --out at a time); wait for it, or use another --out")]
    Busy {
        /// The results file.
        path: String,
    },
    /// The runs cannot be flown on the base comparison (a parameter the
    /// flight runner does not read, a value it refuses) or the worker
    /// threads could not be started.
    #[error("sweep runs: {0}")]
    Runs(String),
    /// Two inputs of a merge hold different results for one run.
    #[error("run {index} differs between merged inputs")]
    Conflict {
        /// The run's index.
        index: u64,
    },
}

impl SweepError {
    pub(crate) fn spec(
        field: impl Into<String>,
        value: impl flatloops_sim::setting::Shown,
        allowed: &'static str,
    ) -> Self {
        SweepError::Spec {
            field: field.into(),
            value: value.shown(),
            allowed,
        }
    }

    pub(crate) fn io(path: &Path, source: std::io::Error) -> Self {
        SweepError::Io {
            path: path.display().to_string(),
            source,
        }
    }
}

#[cfg(test)]
mod tests;
