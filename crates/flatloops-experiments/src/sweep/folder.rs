//! A whole sweep flown into a results folder: the spec's runs on the flights
//! of a base comparison, `results.jsonl` written as runs end (resuming what
//! is there), then `summary.md` from every result in the file.
//!
//! This is what `flatloops sweep` does, as one call for front-ends other than
//! the command line (the Python package): the same runner, the same input
//! digests and the same files, so the same spec gives the same bits.

use super::engine::{
    read_results, run_sweep, InputDigest, Progress, RunResult, SweepOptions, SweepReport,
};
use super::flights::FlightRunner;
use super::{write_summary, Shard, SweepError, SweepSpec, RESULTS_FILE};
use crate::compare::CompareSpec;
use std::path::{Path, PathBuf};

/// The inputs of [`sweep_folder`] besides the spec and the base.
#[derive(Debug, Clone, Default)]
pub struct FolderOptions {
    /// Names the spec in messages and in `summary.md` (a path, or a label).
    pub spec_label: String,
    /// Names the base comparison in messages (a path, or a label).
    pub base_label: String,
    /// Worker threads (`None`: one per core).
    pub threads: Option<usize>,
    /// Only this slice of the runs (`None`: all).
    pub shard: Option<Shard>,
    /// Also write each run's time series to `out/flights/sweep_<index>.csv`.
    pub series: bool,
}

/// What [`sweep_folder`] did and wrote.
#[derive(Debug)]
pub struct FolderReport {
    /// Runs flown, skipped and the wall time.
    pub report: SweepReport,
    /// `out/results.jsonl`.
    pub results_path: PathBuf,
    /// `out/summary.md`.
    pub summary_path: PathBuf,
    /// Every result in the file, sorted by run index.
    pub results: Vec<RunResult>,
}

/// Flies the runs of `spec` on the base comparison `base` into the folder
/// `out` (created if missing), skipping runs already in its results file,
/// and writes its summary. Errors, before anything is flown, name a
/// parameter the runner does not read ([`SweepError::Runs`]), a folder the
/// writers cannot use, or a results file begun from other inputs.
/// `progress`, if given, is called after each run is written.
pub fn sweep_folder(
    spec: &SweepSpec,
    base: &CompareSpec,
    out: &Path,
    options: &FolderOptions,
    progress: Option<&(dyn Fn(Progress) + Sync)>,
) -> Result<FolderReport, SweepError> {
    // What a resume must find unchanged: the spec and the base file, by
    // their parsed contents (comments and layout do not change a result).
    let inputs = [
        InputDigest::of(
            "spec",
            format!("the sweep spec ({})", options.spec_label),
            spec,
        ),
        InputDigest::of(
            "base",
            format!("the base file ({})", options.base_label),
            base,
        ),
    ];
    let runner = if options.series {
        FlightRunner::new(base.clone()).with_series(out)
    } else {
        FlightRunner::new(base.clone())
    };
    runner.check(spec).map_err(SweepError::Runs)?;
    if out.exists() && !out.is_dir() {
        return Err(SweepError::io(
            out,
            std::io::Error::new(std::io::ErrorKind::AlreadyExists, "not a folder"),
        ));
    }
    crate::schema::files::check_results_folder(out).map_err(|e| SweepError::io(out, e))?;
    crate::schema::files::sweep_stale_temporaries(out);
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(options.threads.unwrap_or(0))
        .build()
        .map_err(|e| SweepError::Runs(format!("threads: {e}")))?;
    std::fs::create_dir_all(out).map_err(|e| SweepError::io(out, e))?;
    let results_path = out.join(RESULTS_FILE);
    let run_options = SweepOptions {
        shard: options.shard,
        cancel: None,
        progress,
        inputs: &inputs,
    };
    let report = pool.install(|| {
        run_sweep(spec, &results_path, &run_options, |r, seed| {
            runner.run(r, seed)
        })
    })?;
    let results = read_results(&results_path)?;
    let summary_path = write_summary(out, &options.spec_label, spec, &results)
        .map_err(|e| SweepError::io(out, e))?;
    Ok(FolderReport {
        report,
        results_path,
        summary_path,
        results,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn temp(name: &str) -> PathBuf {
        let dir =
            std::env::temp_dir().join(format!("flatloops-folder-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        dir
    }

    fn short_base() -> CompareSpec {
        let mut base = CompareSpec::default_spec();
        base.duration = 0.5;
        base.flights.truncate(1);
        base.disturbances.truncate(1);
        base
    }

    #[test]
    fn one_thread_and_two_give_the_same_results_and_a_resume_flies_nothing() {
        let spec = SweepSpec::from_toml(
            "seed = 3\n[random]\nruns = 6\n[random.parameters]\nmass = { dist = \"uniform\", low = -10.0, high = 10.0 }\n",
        )
        .unwrap();
        let base = short_base();
        let (a, b) = (temp("a"), temp("b"));
        let one = FolderOptions {
            threads: Some(1),
            ..FolderOptions::default()
        };
        let two = FolderOptions {
            threads: Some(2),
            ..FolderOptions::default()
        };
        let ra = sweep_folder(&spec, &base, &a, &one, None).unwrap();
        let rb = sweep_folder(&spec, &base, &b, &two, None).unwrap();
        assert_eq!(ra.report.ran, 6);
        assert_eq!(ra.results, rb.results);
        assert!(ra.summary_path.is_file());
        let again = sweep_folder(&spec, &base, &a, &one, None).unwrap();
        assert_eq!((again.report.ran, again.report.skipped), (0, 6));
        for d in [a, b] {
            std::fs::remove_dir_all(d).unwrap();
        }
    }

    #[test]
    fn a_parameter_the_runner_does_not_read_is_refused_before_anything_is_written() {
        let spec =
            SweepSpec::from_toml("seed = 1\n[grid]\n[grid.parameters]\nnot_a_parameter = [1.0]\n")
                .unwrap();
        let out = temp("bad");
        let e =
            sweep_folder(&spec, &short_base(), &out, &FolderOptions::default(), None).unwrap_err();
        assert!(
            matches!(e, SweepError::Runs(ref m) if m.contains("not_a_parameter")),
            "{e}"
        );
        assert!(!out.exists());
    }
}
