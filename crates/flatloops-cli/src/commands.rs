//! The subcommands: each loads and validates everything first (so bad input
//! writes nothing), then runs, writes and prints.

use crate::say::{say, sayln};
use crate::Failure;
use flatloops_experiments::flexjoint::FlexScenario;
use flatloops_experiments::output::{fly, write_flight, ScenarioRun};
use flatloops_experiments::reproduce::Experiment;
use flatloops_experiments::scenario::{RunFile, Scenario};
use std::path::Path;

/// A write error of a writer that names the file itself.
fn written(e: std::io::Error) -> Failure {
    Failure::Run(format!("cannot write {e}"))
}

/// `--out` must be a folder or not exist yet, and every file the command
/// may write there must be replaceable (a regular file, or nothing: never a
/// FIFO, a device, a folder or a link to one); checked before anything is
/// flown, so a mistake costs nothing and is left alone.
fn out_folder(out: &Path) -> Result<(), Failure> {
    if out.exists() && !out.is_dir() {
        return Err(Failure::Usage(format!(
            "--out {}: not a folder (allowed: a folder, created if missing)",
            out.display()
        )));
    }
    // The nearest existing folder above it must be a folder, or creating
    // `--out` fails after the flying.
    if let Some(above) = out.ancestors().skip(1).find(|a| a.exists()) {
        if !above.is_dir() {
            return Err(Failure::Usage(format!(
                "--out {}: {} is not a folder (allowed: a folder, created if missing)",
                out.display(),
                above.display()
            )));
        }
    }
    flatloops_experiments::schema::files::check_results_folder(out)
        .map_err(|e| Failure::Usage(format!("--out {}: {e}", out.display())))?;
    // Temporaries left by a killed run or a full disk go now.
    flatloops_experiments::schema::files::sweep_stale_temporaries(out);
    Ok(())
}

/// Writes a flight's files and reports how it ended.
fn finish_flight(out: &Path, r: &ScenarioRun) -> Result<Option<String>, Failure> {
    write_flight(out, r).map_err(written)?;
    Ok(r.outcome
        .result()
        .err()
        .map(|e| format!("flight `{}` stopped: {e}", r.scenario.name)))
}

/// A progress bar on stderr when it is a terminal; hidden otherwise, so
/// piped output stays quiet and parseable.
fn progress_bar(len: u64, what: &str) -> indicatif::ProgressBar {
    use std::io::IsTerminal;
    if !std::io::stderr().is_terminal() {
        return indicatif::ProgressBar::hidden();
    }
    let bar = indicatif::ProgressBar::new(len);
    bar.set_style(
        indicatif::ProgressStyle::with_template(
            "{msg:>10} [{bar:30}] {pos}/{len} {per_sec} eta {eta}",
        )
        .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar())
        .progress_chars("=> "),
    );
    bar.set_message(what.to_string());
    bar
}

/// `flatloops report DIR`: figures and report.html from a results folder.
pub fn report(dir: &Path, command: &str) -> Result<(), Failure> {
    if !dir.is_dir() {
        return Err(Failure::Usage(format!(
            "{} is not a results folder",
            dir.display()
        )));
    }
    flatloops_experiments::schema::files::sweep_stale_temporaries(dir);
    let bar = progress_bar(0, "figures");
    let opts = flatloops_report::FigureOptions::default();
    let figures = flatloops_report::write_figures_with(dir, &opts, |done, total, _| {
        bar.set_length(total as u64);
        bar.set_position(done as u64);
    })
    .map_err(|e| match e {
        // Nothing to report on is a bad argument, like a missing folder.
        flatloops_report::ReportError::Empty { .. } => Failure::Usage(e.to_string()),
        e => Failure::Run(format!("figures: {e}")),
    })?;
    bar.finish_and_clear();
    let ropts = flatloops_report::ReportOptions {
        title: Some(format!("{command}: {}", dir.display())),
        command: Some(command.to_string()),
        version: Some(env!("CARGO_PKG_VERSION").to_string()),
        ..Default::default()
    };
    let page = flatloops_report::write_report(dir, &ropts)
        .map_err(|e| Failure::Run(format!("report: {e}")))?;
    sayln!(
        "wrote {} figure files and {}",
        figures.len(),
        page.display()
    );
    Ok(())
}

/// A comparison's or a region's error: a file that could not be written
/// fails the run (status 1), anything else is bad input (status 2).
fn compare_failure(e: flatloops_experiments::compare::CompareError) -> Failure {
    match e {
        flatloops_experiments::compare::CompareError::Io { .. } => Failure::Run(e.to_string()),
        e => Failure::Usage(e.to_string()),
    }
}

/// `flatloops compare`.
pub fn compare(
    spec: Option<&Path>,
    out: &Path,
    with_report: bool,
    series: bool,
) -> Result<(), Failure> {
    use flatloops_experiments::compare::{run_compare_writing, write_report, CompareSpec};
    out_folder(out)?;
    let spec = match spec {
        Some(p) => CompareSpec::load(p).map_err(|e| Failure::Usage(e.to_string()))?,
        None => CompareSpec::default_spec(),
    };
    let bar = progress_bar(1, "compare");
    bar.enable_steady_tick(std::time::Duration::from_millis(200));
    let rep = run_compare_writing(&spec, series.then_some(out)).map_err(compare_failure)?;
    bar.finish_and_clear();
    write_report(out, &rep).map_err(written)?;
    say!("{}", rep.markdown());
    // Every flight's row is written; those that stopped or went non-finite
    // make the command fail (status 1), as a stopped flight of `run` does.
    finish(out, with_report, "flatloops compare", &rep.stopped())
}

/// `flatloops roa SPEC --out DIR`.
pub fn roa(
    spec: &Path,
    out: &Path,
    controllers: Option<&Path>,
    with_report: bool,
) -> Result<(), Failure> {
    use flatloops_experiments::roa::{run_roa, write_report, RoaSpec};
    let usage = |e: flatloops_experiments::compare::CompareError| Failure::Usage(e.to_string());
    let mut spec = RoaSpec::load(spec).map_err(usage)?;
    if let Some(file) = controllers {
        spec = spec.with_controllers(file).map_err(usage)?;
    }
    out_folder(out)?;
    let bar = progress_bar(0, "roa");
    let progress = |done: usize, total: usize| {
        bar.set_length(total as u64);
        bar.set_position(done as u64);
    };
    let rep = run_roa(&spec, Some(&progress)).map_err(compare_failure)?;
    bar.finish_and_clear();
    write_report(out, &rep).map_err(written)?;
    say!("{}", rep.markdown());
    finish(out, with_report, "flatloops roa", &[])
}

/// `flatloops claims --out DIR`.
pub fn claims(
    out: &Path,
    page: Option<&Path>,
    quick: bool,
    with_report: bool,
) -> Result<(), Failure> {
    use flatloops_experiments::claims::{run_claims, write_claims, ClaimsOptions};
    out_folder(out)?;
    if let Some(p) = page {
        if p.is_dir() {
            return Err(Failure::Usage(format!(
                "--page {}: a folder (allowed: the page's file name)",
                p.display()
            )));
        }
        flatloops_experiments::schema::atomic::check_replaceable(p)
            .map_err(|e| Failure::Usage(format!("--page {}: {e}", p.display())))?;
    }
    let bar = progress_bar(0, "claims");
    let progress = |what: &str, done: usize, total: usize| {
        bar.set_message(what.to_string());
        bar.set_length(total as u64);
        bar.set_position(done as u64);
    };
    let run = run_claims(&ClaimsOptions { quick }, Some(&progress))
        .map_err(|e| Failure::Run(e.to_string()))?;
    bar.finish_and_clear();
    write_claims(out, &run, page).map_err(written)?;
    for c in &run.claims {
        sayln!("{:<18} {:<22} {}", c.label, c.verdict.text(), c.measured);
    }
    finish(out, with_report, "flatloops claims", &[])
}

/// `flatloops reproduce`.
pub fn reproduce(out: &Path, scenarios: Option<&Path>, with_report: bool) -> Result<(), Failure> {
    out_folder(out)?;
    let exp = Experiment::load(scenarios).map_err(|e| Failure::Usage(e.to_string()))?;
    let rep = exp.run().map_err(|e| Failure::Usage(e.to_string()))?;
    let mut stopped = Vec::new();
    for f in &rep.flights {
        stopped.extend(finish_flight(out, f)?);
    }
    rep.write_tables(out).map_err(written)?;
    for table in [&rep.table2, &rep.table3] {
        sayln!("{}", table.text());
    }
    print_verdicts(&rep.flights);
    finish(out, with_report, "flatloops reproduce", &stopped)
}

/// `flatloops run`: a paper-form scenario, or another system by its `kind`.
pub fn run(scenario: &Path, out: &Path, with_report: bool) -> Result<(), Failure> {
    out_folder(out)?;
    match RunFile::load(scenario).map_err(|e| Failure::Usage(e.to_string()))? {
        RunFile::Paper(sc) => run_paper(&sc, out, with_report),
        RunFile::FlexibleJoint(sc) => run_flexible_joint(&sc, out, with_report),
    }
}

/// `flatloops run` of a flexible-joint scenario.
fn run_flexible_joint(sc: &FlexScenario, out: &Path, with_report: bool) -> Result<(), Failure> {
    use flatloops_experiments::flexjoint::{fly, write_flight};
    let r = fly(sc).map_err(|e| Failure::Usage(e.to_string()))?;
    write_flight(out, &r).map_err(written)?;
    let m = &r.metrics;
    sayln!("{}: {}", sc.name, sc.description);
    sayln!("{:>6} {:>14} {:>14}", "state", "RMSE", "final |e|");
    for (i, (rmse, last)) in m.rmse.iter().zip(&m.final_error).enumerate() {
        sayln!("{:>6} {rmse:14.6e} {last:14.6e}", format!("x{}", i + 1));
    }
    let stopped = r.outcome.result().err();
    let stopped = stopped.map(|e| format!("flight `{}` stopped: {e}", sc.name));
    finish(out, with_report, "flatloops run", stopped.as_slice())
}

/// `flatloops run` of a paper-form scenario.
fn run_paper(sc: &Scenario, out: &Path, with_report: bool) -> Result<(), Failure> {
    let r = fly(sc).map_err(|e| Failure::Usage(e.to_string()))?;
    let stopped = finish_flight(out, &r)?;
    let m = &r.metrics;
    sayln!("{}: {}", sc.name, sc.description);
    sayln!("{:>6} {:>14} {:>14}", "state", "RMSE", "RMSE vs x*");
    for i in 0..12 {
        let virt = if i >= 6 {
            format!("{:14.6e}", m.rmse_virtual[i - 6])
        } else {
            String::new()
        };
        sayln!("{:>6} {:14.6e} {virt}", format!("x{}", i + 1), m.rmse[i]);
    }
    print_verdicts(std::slice::from_ref(&r));
    finish(out, with_report, "flatloops run", stopped.as_slice())
}

/// The end of a command that wrote into `out`: the report when asked,
/// where everything went, and status 1 naming the flights that `stopped`.
fn finish(out: &Path, with_report: bool, command: &str, stopped: &[String]) -> Result<(), Failure> {
    if with_report {
        report(out, command)?;
    }
    sayln!("wrote {}", out.display());
    if stopped.is_empty() {
        Ok(())
    } else {
        Err(Failure::Run(stopped.join("\n")))
    }
}

fn print_verdicts(flights: &[ScenarioRun]) {
    say!("{}", flatloops_experiments::output::verdicts_text(flights));
}

/// `flatloops bench`.
pub fn bench() -> Result<(), Failure> {
    let f = flatloops_experiments::bench::measure();
    let exp = Experiment::load(None).map_err(|e| Failure::Usage(e.to_string()))?;
    let t0 = std::time::Instant::now();
    let rep = exp.run().map_err(|e| Failure::Usage(e.to_string()))?;
    let reproduce_s = t0.elapsed().as_secs_f64();
    let steps: usize = rep.flights.iter().map(|f| f.samples.len()).sum();
    sayln!(
        "paper form, {} build, {} threads",
        if cfg!(debug_assertions) {
            "debug"
        } else {
            "release"
        },
        std::thread::available_parallelism().map_or(1, |n| n.get())
    );
    sayln!("  model evaluation                 {:8.1} ns", f.model_ns);
    sayln!("  controller evaluation            {:8.1} ns", f.control_ns);
    sayln!(
        "  control + RK4 step (held)        {:8.1} ns",
        f.step_held_ns
    );
    sayln!(
        "  RK4 step, control at each stage  {:8.1} ns",
        f.step_continuous_ns
    );
    sayln!("  40 s flight at 1 kHz             {:8.2} ms", f.flight_ms);
    sayln!(
        "  reproduce ({} flights, {} samples) {:8.3} s wall",
        rep.flights.len(),
        steps,
        reproduce_s
    );
    Ok(())
}

/// `flatloops sweep`: flies the spec's runs (those of `shard`) into
/// `out/results.jsonl`, skipping runs already there, then writes
/// `out/summary.md` from everything in the file.
pub fn sweep(
    spec_path: &Path,
    out: &Path,
    shard: Option<flatloops_experiments::sweep::Shard>,
    threads: Option<usize>,
    compare: Option<&Path>,
    series: bool,
) -> Result<(), Failure> {
    use flatloops_experiments::compare::CompareSpec;
    use flatloops_experiments::sweep::{sweep_folder, FolderOptions, SweepError, SweepSpec};
    let text = flatloops_experiments::schema::files::read_input(spec_path)
        .map_err(|e| Failure::Usage(format!("{}: {e}", spec_path.display())))?;
    let usage = |e: String| Failure::Usage(format!("{}: {e}", spec_path.display()));
    let spec = SweepSpec::from_toml(&text).map_err(|e| usage(e.to_string()))?;
    let base = match compare {
        Some(p) => CompareSpec::load(p).map_err(|e| Failure::Usage(e.to_string()))?,
        None => CompareSpec::default_spec(),
    };
    out_folder(out)?;
    let options = FolderOptions {
        spec_label: spec_path.display().to_string(),
        base_label: match compare {
            Some(p) => format!("--compare {}", p.display()),
            None => "--compare not given: the built-in one".to_string(),
        },
        threads,
        shard,
        series,
    };
    let bar = progress_bar(0, "sweep");
    let progress = |p: flatloops_experiments::sweep::Progress| {
        bar.set_length(p.total);
        bar.set_position(p.done);
    };
    let done = sweep_folder(&spec, &base, out, &options, Some(&progress)).map_err(|e| match e {
        SweepError::Runs(why) => usage(why),
        SweepError::Mismatch { .. }
        | SweepError::Corrupt { .. }
        | SweepError::InputsChanged { .. }
        | SweepError::Busy { .. } => Failure::Usage(e.to_string()),
        e => Failure::Run(e.to_string()),
    })?;
    bar.finish_and_clear();
    let (rep, all) = (&done.report, &done.results);
    let (results, summary) = (&done.results_path, &done.summary_path);
    let secs = rep.elapsed.as_secs_f64();
    sayln!(
        "{} runs in shard {}: {} already done, {} flown in {:.2} s ({:.1} flights/s)",
        rep.total,
        shard.unwrap_or(flatloops_experiments::sweep::Shard::ALL),
        rep.skipped,
        rep.ran,
        secs,
        rep.ran as f64 / secs.max(1e-9)
    );
    sayln!("wrote {} and {}", results.display(), summary.display());
    // A sweep of which no run flew to the end has no result to show.
    match flatloops_experiments::sweep::nothing_finished(all) {
        None => Ok(()),
        Some(why) => Err(Failure::Run(why)),
    }
}

/// `flatloops merge OUT IN...`.
pub fn merge(out: &Path, inputs: &[std::path::PathBuf]) -> Result<(), Failure> {
    use flatloops_experiments::sweep::SweepError;
    // Arguments that cannot work are bad flags (status 2), found before
    // anything is read or written.
    for p in inputs {
        if !p.is_file() {
            return Err(Failure::Usage(format!(
                "{}: not a results file (allowed: an existing results.jsonl)",
                p.display()
            )));
        }
    }
    if out.is_dir() {
        return Err(Failure::Usage(format!(
            "{}: a folder (allowed: the merged results file's name)",
            out.display()
        )));
    }
    flatloops_experiments::schema::atomic::check_replaceable(out)
        .map_err(|e| Failure::Usage(e.to_string()))?;
    if let Some(parent) = out.parent().filter(|p| !p.as_os_str().is_empty()) {
        flatloops_experiments::schema::atomic::sweep_stale_temporaries(parent);
    }
    let n = flatloops_experiments::sweep::merge(inputs, out).map_err(|e| match e {
        SweepError::Io { .. } => Failure::Run(e.to_string()),
        e => Failure::Usage(e.to_string()),
    })?;
    sayln!("wrote {n} runs to {}", out.display());
    Ok(())
}

/// `flatloops tune SPEC --out DIR`.
pub fn tune(spec_path: &Path, out: &Path) -> Result<(), Failure> {
    use flatloops_experiments::compare::CompareError;
    use flatloops_experiments::tune::{check_tune_folder, run_tune, write_tune, TuneSpec};
    let spec = TuneSpec::load(spec_path).map_err(|e| Failure::Usage(e.to_string()))?;
    out_folder(out)?;
    check_tune_folder(out).map_err(|e| Failure::Usage(format!("--out {}: {e}", out.display())))?;
    let names = spec.controller_names();
    let evaluations = spec.evaluations();
    let bar = progress_bar((names.len() * evaluations) as u64, "tune");
    let done = std::sync::atomic::AtomicU64::new(0);
    // On a terminal a bar; otherwise a line on stderr at each quarter of a
    // controller's evaluations.
    let quarter = evaluations.div_ceil(4).max(1);
    let progress = |p: flatloops_experiments::tune::TuneProgress| {
        bar.set_position(done.fetch_add(1, std::sync::atomic::Ordering::Relaxed) + 1);
        bar.set_message(format!("{} {:.4}", p.controller, p.best_cost));
        if bar.is_hidden() && (p.evaluation % quarter == 0 || p.evaluation == p.evaluations) {
            crate::say::stderr(format_args!(
                "tune {}: {}/{} evaluations, best training cost {:.6}\n",
                p.controller, p.evaluation, p.evaluations, p.best_cost
            ));
        }
    };
    let rep = run_tune(&spec, Some(&progress)).map_err(|e| match e {
        CompareError::Io { .. } => Failure::Run(e.to_string()),
        e => Failure::Usage(e.to_string()),
    })?;
    bar.finish_and_clear();
    let paths = write_tune(out, &rep, &spec_path.display().to_string()).map_err(written)?;
    say!("{}", flatloops_experiments::tune::validation_markdown(&rep));
    sayln!(
        "wrote {}",
        paths
            .iter()
            .map(|p| p.display().to_string())
            .collect::<Vec<_>>()
            .join(", ")
    );
    Ok(())
}
