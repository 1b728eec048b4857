//! Running a sweep: parallel, appended as each run ends, resumable, sharded.

use super::spec::{ParamValue, RunSpec, SweepSpec};
use super::SweepError;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::collections::{BTreeMap, BTreeSet};
use std::fs::OpenOptions;
use std::io::Write;
use std::path::Path;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::Mutex;
use std::time::{Duration, Instant};

/// How a run ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum RunStatus {
    /// Flew to the end.
    #[default]
    Ok,
    /// Stopped early: a non-finite value, a singularity, a limit exceeded.
    Diverged,
    /// Could not run (bad settings, an error, a panic).
    Failed,
}

/// What a run function returns: its status, an optional message and its
/// metrics by name. Non-finite metric values are allowed (written as `null`).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct RunRecord {
    /// How the run ended.
    pub status: RunStatus,
    /// A diagnostic (time and state of a divergence, an error's text).
    pub message: Option<String>,
    /// Metric values by name.
    pub metrics: BTreeMap<String, f64>,
}

impl RunRecord {
    /// A finished run with these metrics.
    pub fn ok(metrics: impl IntoIterator<Item = (String, f64)>) -> Self {
        Self {
            status: RunStatus::Ok,
            message: None,
            metrics: metrics.into_iter().collect(),
        }
    }

    /// A run that could not run, with the reason.
    pub fn failed(message: impl Into<String>) -> Self {
        Self {
            status: RunStatus::Failed,
            message: Some(message.into()),
            metrics: BTreeMap::new(),
        }
    }
}

/// One line of a results file: the run and what it produced.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RunResult {
    /// Index within the sweep.
    pub index: u64,
    /// The run's seed.
    pub seed: u64,
    /// Parameter values by name.
    pub params: BTreeMap<String, ParamValue>,
    /// How the run ended.
    pub status: RunStatus,
    /// A diagnostic, if any.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub message: Option<String>,
    /// Metrics by name; non-finite values are `null` in the file and NaN
    /// when read back.
    #[serde(with = "nan_as_null")]
    pub metrics: BTreeMap<String, f64>,
}

impl RunResult {
    /// The line of the results file, with its newline.
    pub fn to_line(&self) -> String {
        let mut s = serde_json::to_string(self).expect("a run result always serializes");
        s.push('\n');
        s
    }
}

mod nan_as_null {
    use serde::{Deserialize, Deserializer, Serialize, Serializer};
    use std::collections::BTreeMap;

    pub fn serialize<S: Serializer>(m: &BTreeMap<String, f64>, s: S) -> Result<S::Ok, S::Error> {
        let o: BTreeMap<&String, Option<f64>> = m
            .iter()
            .map(|(k, v)| (k, v.is_finite().then_some(*v)))
            .collect();
        o.serialize(s)
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<BTreeMap<String, f64>, D::Error> {
        let o = BTreeMap::<String, Option<f64>>::deserialize(d)?;
        Ok(o.into_iter()
            .map(|(k, v)| (k, v.unwrap_or(f64::NAN)))
            .collect())
    }
}

/// The `K`-th of `N` disjoint slices of a sweep (1-based): run `i` belongs to
/// shard `K/N` when `i mod N = K − 1`. The `N` shards together hold every
/// run once, so a large sweep can be split over machines, e.g. as a Slurm job
/// array `--array=1-N` running `--shard $SLURM_ARRAY_TASK_ID/N`, each to its
/// own output, joined afterwards by [`merge`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Shard {
    /// Which slice, `1..=n`.
    pub k: u64,
    /// How many slices (≥ 1).
    pub n: u64,
}

impl Shard {
    /// The whole sweep, `1/1`.
    pub const ALL: Shard = Shard { k: 1, n: 1 };

    /// Shard `k` of `n`, checked.
    pub fn new(k: u64, n: u64) -> Result<Self, SweepError> {
        if n == 0 || k == 0 || k > n {
            return Err(SweepError::Shard(format!("{k}/{n}")));
        }
        Ok(Self { k, n })
    }

    /// How many of the runs `0..len` belong to this shard.
    ///
    /// ```
    /// use flatloops_experiments::sweep::Shard;
    /// assert_eq!(Shard::new(2, 3).unwrap().count(7), 2); // runs 1 and 4
    /// assert_eq!(Shard::new(1, 3).unwrap().count(1_000_000_000), 333_333_334);
    /// ```
    pub fn count(&self, len: u64) -> u64 {
        let first = self.k - 1;
        if len <= first {
            0
        } else {
            (len - first - 1) / self.n + 1
        }
    }

    /// The runs of `0..len` in this shard, in index order, one at a time.
    pub fn indices(&self, len: u64) -> impl Iterator<Item = u64> {
        let n = self.n;
        (self.k - 1..len).step_by(usize::try_from(n).unwrap_or(usize::MAX))
    }

    /// Whether run `index` belongs to this shard.
    #[inline]
    pub fn contains(&self, index: u64) -> bool {
        index % self.n == self.k - 1
    }
}

impl std::str::FromStr for Shard {
    type Err = SweepError;
    /// Parses `"K/N"`.
    fn from_str(s: &str) -> Result<Self, SweepError> {
        let bad = || SweepError::Shard(s.to_string());
        let (k, n) = s.split_once('/').ok_or_else(bad)?;
        let k = k.trim().parse().map_err(|_| bad())?;
        let n = n.trim().parse().map_err(|_| bad())?;
        Shard::new(k, n)
    }
}

impl std::fmt::Display for Shard {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}/{}", self.k, self.n)
    }
}

/// Progress after each finished run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Progress {
    /// Runs of this shard finished, including those found in the file.
    pub done: u64,
    /// Runs in this shard.
    pub total: u64,
    /// Runs finished by this invocation.
    pub ran: u64,
    /// Time since this invocation started.
    pub elapsed: Duration,
}

impl Progress {
    /// Runs per second in this invocation.
    pub fn rate(&self) -> f64 {
        self.ran as f64 / self.elapsed.as_secs_f64().max(1e-9)
    }

    /// Estimated time to finish the shard at the current rate.
    pub fn eta(&self) -> Option<Duration> {
        let rate = self.rate();
        (self.ran > 0 && rate > 0.0)
            .then(|| Duration::from_secs_f64((self.total - self.done) as f64 / rate))
    }
}

/// One input whose contents change a sweep's results (the spec, the base
/// file), by a name for messages and a digest of its contents. A resume is
/// refused unless every input has the digest the results file was begun
/// with (kept beside it, in [`super::INPUTS_FILE`]).
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct InputDigest {
    /// What the input is, for messages: `the base file (--compare b.toml)`.
    pub name: String,
    /// What kind of input, the key a resume compares under: `spec`, `base`.
    pub role: String,
    /// 64-bit FNV-1a of the contents, in hex.
    pub digest: String,
}

impl InputDigest {
    /// The digest of a parsed input, in the canonical form of its JSON
    /// serialization (so comments and layout in its file do not count).
    pub fn of(role: impl Into<String>, name: impl Into<String>, input: &impl Serialize) -> Self {
        let contents = serde_json::to_vec(input).unwrap_or_else(|e| e.to_string().into_bytes());
        let mut h: u64 = 0xcbf2_9ce4_8422_2325;
        for &b in &contents {
            h ^= u64::from(b);
            h = h.wrapping_mul(0x0000_0100_0000_01b3);
        }
        Self {
            name: name.into(),
            role: role.into(),
            digest: format!("{h:016x}"),
        }
    }
}

/// Compares the digests the results file was begun with to these; writes
/// them when the file holds no run yet (or was begun by a version that kept
/// none).
fn check_inputs(results: &Path, inputs: &[InputDigest], has_runs: bool) -> Result<(), SweepError> {
    let path = results.with_file_name(super::INPUTS_FILE);
    let recorded: Option<Vec<InputDigest>> = if has_runs && path.exists() {
        let text = std::fs::read(&path).map_err(|e| SweepError::io(&path, e))?;
        Some(
            serde_json::from_slice(&text).map_err(|e| SweepError::Corrupt {
                path: path.display().to_string(),
                line: 1,
                reason: e.to_string(),
            })?,
        )
    } else {
        None
    };
    match recorded {
        Some(recorded) => {
            let changed: Vec<&str> = inputs
                .iter()
                .filter(|i| {
                    !recorded
                        .iter()
                        .any(|r| r.role == i.role && r.digest == i.digest)
                })
                .map(|i| i.name.as_str())
                .chain(
                    recorded
                        .iter()
                        .filter(|r| !inputs.iter().any(|i| i.role == r.role))
                        .map(|r| r.name.as_str()),
                )
                .collect();
            if changed.is_empty() {
                Ok(())
            } else {
                Err(SweepError::InputsChanged {
                    path: results.display().to_string(),
                    changed: changed.join(" and "),
                })
            }
        }
        None => {
            let mut text = serde_json::to_string_pretty(inputs).expect("digests serialize");
            text.push('\n');
            crate::schema::write_atomic(&path, text.as_bytes())
                .map_err(|e| SweepError::io(&path, e))
        }
    }
}

/// Options of [`run_sweep`].
#[derive(Clone, Copy, Default)]
pub struct SweepOptions<'a> {
    /// Which slice to run; `None` for all.
    pub shard: Option<Shard>,
    /// Set to stop: runs not yet started are not started, runs in flight are
    /// finished and written. Resuming later completes the sweep.
    pub cancel: Option<&'a AtomicBool>,
    /// Called after each run is written.
    pub progress: Option<&'a (dyn Fn(Progress) + Sync)>,
    /// Every input that changes results besides the spec's runs (whose
    /// seeds and parameters each line records): a resume is refused when
    /// one differs from what the results file was begun with.
    pub inputs: &'a [InputDigest],
}

/// What [`run_sweep`] did.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SweepReport {
    /// Runs in the shard.
    pub total: u64,
    /// Runs already in the results file, skipped.
    pub skipped: u64,
    /// Runs flown and written now.
    pub ran: u64,
    /// Whether it stopped before the shard was complete.
    pub interrupted: bool,
    /// Wall time.
    pub elapsed: Duration,
}

/// Runs a sweep in the current rayon thread pool, appending each run's
/// [`RunResult`] to `results` (JSON lines) as it ends: one `write` of a whole
/// line, then a flush, on a file opened in append mode.
///
/// Resume: runs already in `results` are skipped (after checking that their
/// seed and parameters are this spec's); a last line cut short by an
/// interruption is discarded first. Run `i` is flown as `run(&spec.run(i),
/// seed)` with `seed = run_seed(spec.seed, i)`, so its result does not depend
/// on the thread count, the order of completion, sharding or resuming; lines
/// in the file are in completion order, and [`read_results`] sorts them.
/// A panicking run is recorded as [`RunStatus::Failed`] and the sweep goes on.
pub fn run_sweep<F>(
    spec: &SweepSpec,
    results: &Path,
    options: &SweepOptions<'_>,
    run: F,
) -> Result<SweepReport, SweepError>
where
    F: Fn(&RunSpec, u64) -> RunRecord + Sync,
{
    let start = Instant::now();
    spec.validate()?;
    let shard = options.shard.unwrap_or(Shard::ALL);
    // Opening a FIFO or a device to append would block or write elsewhere.
    crate::schema::atomic::check_replaceable(results).map_err(|e| SweepError::io(results, e))?;
    // One writer per results file: the lock is held until the sweep returns.
    let file = OpenOptions::new()
        .create(true)
        .append(true)
        .open(results)
        .map_err(|e| SweepError::io(results, e))?;
    match file.try_lock() {
        Ok(()) => {}
        Err(std::fs::TryLockError::WouldBlock) => {
            return Err(SweepError::Busy {
                path: results.display().to_string(),
            })
        }
        Err(std::fs::TryLockError::Error(e)) => return Err(SweepError::io(results, e)),
    }
    let (found, valid_len) = read_lines(results)?;
    let mut finished = BTreeSet::new();
    for r in &found {
        if r.index >= spec.len() || spec.run(r.index) != spec_of(r) {
            return Err(SweepError::Mismatch {
                path: results.display().to_string(),
                index: r.index,
            });
        }
        finished.insert(r.index);
    }
    check_inputs(results, options.inputs, !found.is_empty())?;
    // Drop a partial last line (a run cut off mid-write).
    if file
        .metadata()
        .map_err(|e| SweepError::io(results, e))?
        .len()
        != valid_len
    {
        file.set_len(valid_len)
            .map_err(|e| SweepError::io(results, e))?;
    }
    // The runs are never listed: a spec may hold 1e9 of them. The shard's
    // runs are counted, and walked in index order, from the shard alone.
    let total = shard.count(spec.len());
    let skipped = finished.iter().filter(|&&i| shard.contains(i)).count() as u64;
    let pending = shard
        .indices(spec.len())
        .filter(|i| !finished.contains(i))
        .par_bridge();

    let file = Mutex::new(file);
    let write_error: Mutex<Option<SweepError>> = Mutex::new(None);
    let stop = AtomicBool::new(false);
    let ran = AtomicU64::new(0);
    let done = AtomicU64::new(skipped);
    let cancelled = || {
        stop.load(Ordering::Relaxed) || options.cancel.is_some_and(|c| c.load(Ordering::Relaxed))
    };
    pending.for_each(|index| {
        if cancelled() {
            return;
        }
        let rs = spec.run(index);
        let seed = rs.seed;
        let record = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| run(&rs, seed)))
            .unwrap_or_else(|p| {
                let msg = p
                    .downcast_ref::<&str>()
                    .map(|s| s.to_string())
                    .or_else(|| p.downcast_ref::<String>().cloned())
                    .unwrap_or_else(|| "unknown panic".into());
                RunRecord::failed(format!("panic: {msg}"))
            });
        let line = RunResult {
            index,
            seed,
            params: rs.params,
            status: record.status,
            message: record.message,
            metrics: record.metrics,
        }
        .to_line();
        let written = {
            let mut f = file.lock().unwrap_or_else(|e| e.into_inner());
            f.write_all(line.as_bytes()).and_then(|_| f.flush())
        };
        if let Err(e) = written {
            stop.store(true, Ordering::Relaxed);
            write_error
                .lock()
                .unwrap_or_else(|e| e.into_inner())
                .get_or_insert(SweepError::io(results, e));
            return;
        }
        let ran_now = ran.fetch_add(1, Ordering::Relaxed) + 1;
        let done_now = done.fetch_add(1, Ordering::Relaxed) + 1;
        if let Some(p) = options.progress {
            p(Progress {
                done: done_now,
                total,
                ran: ran_now,
                elapsed: start.elapsed(),
            });
        }
    });
    if let Some(e) = write_error.into_inner().unwrap_or_else(|e| e.into_inner()) {
        return Err(e);
    }
    let ran = ran.into_inner();
    Ok(SweepReport {
        total,
        skipped,
        ran,
        interrupted: skipped + ran < total,
        elapsed: start.elapsed(),
    })
}

fn spec_of(r: &RunResult) -> RunSpec {
    RunSpec {
        index: r.index,
        seed: r.seed,
        params: r.params.clone(),
    }
}

/// Reads the complete lines of a results file; returns them and the byte
/// length up to the end of the last complete line.
fn read_lines(path: &Path) -> Result<(Vec<RunResult>, u64), SweepError> {
    let text = std::fs::read(path).map_err(|e| SweepError::io(path, e))?;
    let valid = text.iter().rposition(|&b| b == b'\n').map_or(0, |p| p + 1);
    let mut out = Vec::new();
    for (n, line) in text[..valid].split(|&b| b == b'\n').enumerate() {
        if line.iter().all(u8::is_ascii_whitespace) {
            continue;
        }
        let r: RunResult = serde_json::from_slice(line).map_err(|e| SweepError::Corrupt {
            path: path.display().to_string(),
            line: n + 1,
            reason: e.to_string(),
        })?;
        out.push(r);
    }
    Ok((out, valid as u64))
}

/// All results of a file, sorted by index, duplicates (identical lines)
/// removed. A partial last line is ignored.
pub fn read_results(path: &Path) -> Result<Vec<RunResult>, SweepError> {
    merge_results(&[path])
}

fn merge_results<P: AsRef<Path>>(inputs: &[P]) -> Result<Vec<RunResult>, SweepError> {
    let mut all: BTreeMap<u64, RunResult> = BTreeMap::new();
    for p in inputs {
        let (rs, _) = read_lines(p.as_ref())?;
        for r in rs {
            match all.get(&r.index) {
                Some(prev) if prev.to_line() != r.to_line() => {
                    return Err(SweepError::Conflict { index: r.index });
                }
                Some(_) => {}
                None => {
                    all.insert(r.index, r);
                }
            }
        }
    }
    Ok(all.into_values().collect())
}

/// Joins the results files of shards (or of interrupted runs) into `out`,
/// sorted by index, written atomically (temporary file, then rename; the
/// atomic writer creates its folder if missing). The same run in two inputs must be
/// identical, and every input must end with a whole line. Returns the number of runs.
pub fn merge<P: AsRef<Path>>(inputs: &[P], out: &Path) -> Result<usize, SweepError> {
    // A last line without its newline is a run cut off mid-write (or not a
    // results file at all): merging would drop it unsaid.
    for p in inputs {
        let p = p.as_ref();
        let text = std::fs::read(p).map_err(|e| SweepError::io(p, e))?;
        let cut = text.iter().rposition(|&b| b == b'\n').map_or(0, |i| i + 1);
        if !text[cut..].iter().all(u8::is_ascii_whitespace) {
            return Err(SweepError::Corrupt {
                path: p.display().to_string(),
                line: text[..cut].iter().filter(|&&b| b == b'\n').count() + 1,
                reason: "the last line has no newline: a run cut off mid-write; \
                         finish its sweep (run it again) before merging"
                    .to_string(),
            });
        }
    }
    let all = merge_results(inputs)?;
    let mut buf = String::new();
    for r in &all {
        buf.push_str(&r.to_line());
    }
    crate::schema::write_atomic(out, buf.as_bytes()).map_err(|e| SweepError::io(out, e))?;
    Ok(all.len())
}
