//! `flatloops`: flatness-based control in successive loops, from the command line.
//!
//! The binary only parses arguments, calls the libraries and prints. Exit
//! status: 0 on success, 1 when a flight stopped early (diverged or singular;
//! finished flights are still written), 2 for a bad scenario file or flag
//! (then nothing is written). A closed stdout (`| head -1`) changes none of
//! this: the command finishes and writes its files (see `say`).

use clap::{Parser, Subcommand};
use std::path::PathBuf;
use std::process::ExitCode;

mod commands;
mod say;

#[derive(Parser)]
#[command(
    name = "flatloops",
    version,
    about = "Flatness-based control in successive loops for quadrotors"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Fly the paper's experiment and write Tables II and III, one CSV and one JSON per flight.
    Reproduce {
        /// Output folder.
        #[arg(long)]
        out: PathBuf,
        /// Folder holding reproduce.toml and its scenarios (default: the built-in copies of scenarios/paper).
        #[arg(long)]
        scenarios: Option<PathBuf>,
        /// Do not draw figures or write report.html.
        #[arg(long)]
        no_report: bool,
    },
    /// Fly every controller over the same flights and disturbances and write one table.
    Compare {
        /// The comparison spec (default: the built-in copy of scenarios/compare.toml).
        spec: Option<PathBuf>,
        /// Output folder.
        #[arg(long)]
        out: PathBuf,
        /// Do not draw figures or write report.html.
        #[arg(long)]
        no_report: bool,
        /// Also write each flight's time series to OUT/flights/compare_<row>_<flight>_<disturbance>_<controller>.csv.
        #[arg(long)]
        series: bool,
    },
    /// Fly every controller from initial errors of growing size and write the fraction that converges.
    Roa {
        /// The region-of-attraction spec (TOML; see crates/flatloops-experiments/src/roa).
        spec: PathBuf,
        /// Output folder: roa.md|csv (fraction converged) and roa_flights.csv (every flight).
        #[arg(long)]
        out: PathBuf,
        /// A file of [controllers.NAME] settings tables (e.g. tuned ones) to fly instead of the spec's.
        #[arg(long)]
        controllers: Option<PathBuf>,
        /// Do not draw figures or write report.html.
        #[arg(long)]
        no_report: bool,
    },
    /// Fly the experiments behind the paper's claims and write claims.md: each claim, its numbers and a verdict.
    Claims {
        /// Output folder: claims.md|csv, the experiments' tables, figures and report.html.
        #[arg(long)]
        out: PathBuf,
        /// Also write the claims page to this file, its links relative to it (e.g. docs/claims.md).
        #[arg(long)]
        page: Option<PathBuf>,
        /// Cut the comparison and the region of attraction down (seconds instead of minutes).
        #[arg(long)]
        quick: bool,
        /// Do not draw figures or write report.html.
        #[arg(long)]
        no_report: bool,
    },
    /// Rebuild the figures and report.html of a results folder.
    Report {
        /// The results folder (as written by reproduce, run or compare).
        dir: PathBuf,
    },
    /// Print timing figures of the paper form on this machine (release build recommended).
    Bench,
    /// Run a sweep (grid or seeded random sample) of flights; resumable: run again to finish it.
    Sweep {
        /// The sweep spec (TOML; see crates/flatloops-experiments/src/sweep).
        spec: PathBuf,
        /// Output folder: results.jsonl (one line per run) and summary.md.
        #[arg(long)]
        out: PathBuf,
        /// Run only the K-th of N disjoint slices, e.g. 2/8 (join them with `merge`).
        #[arg(long)]
        shard: Option<flatloops_experiments::sweep::Shard>,
        /// Worker threads (default: one per core).
        #[arg(long)]
        threads: Option<usize>,
        /// The comparison spec whose vehicle, timing and flights the runs use (default: the built-in scenarios/compare.toml).
        #[arg(long)]
        compare: Option<PathBuf>,
        /// Also write each run's time series to OUT/flights/sweep_<index>.csv.
        #[arg(long)]
        series: bool,
    },
    /// Tune each controller's chosen settings with the same optimiser and budget of training flights, then validate on held-out flights.
    Tune {
        /// The tune spec (TOML; see crates/flatloops-experiments/src/tune).
        spec: PathBuf,
        /// Output folder: tuned.toml, history.csv, validation.md and validation.csv.
        #[arg(long)]
        out: PathBuf,
    },
    /// Join sweep results files (e.g. shards) into one, sorted by run index.
    Merge {
        /// The merged results file.
        out: PathBuf,
        /// The results files to join.
        #[arg(required = true)]
        inputs: Vec<PathBuf>,
    },
    /// Fly one scenario file.
    Run {
        /// The scenario (TOML).
        scenario: PathBuf,
        /// Output folder.
        #[arg(long)]
        out: PathBuf,
        /// Do not draw figures or write report.html.
        #[arg(long)]
        no_report: bool,
    },
}

/// How a command failed, which decides the exit status.
pub enum Failure {
    /// Bad input: exit 2, nothing written.
    Usage(String),
    /// A flight stopped early or a file could not be written: exit 1.
    Run(String),
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Reproduce {
            out,
            scenarios,
            no_report,
        } => commands::reproduce(&out, scenarios.as_deref(), !no_report),
        Command::Run {
            scenario,
            out,
            no_report,
        } => commands::run(&scenario, &out, !no_report),
        Command::Compare {
            spec,
            out,
            no_report,
            series,
        } => commands::compare(spec.as_deref(), &out, !no_report, series),
        Command::Roa {
            spec,
            out,
            controllers,
            no_report,
        } => commands::roa(&spec, &out, controllers.as_deref(), !no_report),
        Command::Claims {
            out,
            page,
            quick,
            no_report,
        } => commands::claims(&out, page.as_deref(), quick, !no_report),
        Command::Report { dir } => commands::report(&dir, "flatloops report"),
        Command::Bench => commands::bench(),
        Command::Sweep {
            spec,
            out,
            shard,
            threads,
            compare,
            series,
        } => commands::sweep(&spec, &out, shard, threads, compare.as_deref(), series),
        Command::Merge { out, inputs } => commands::merge(&out, &inputs),
        Command::Tune { spec, out } => commands::tune(&spec, &out),
    };
    let stream = say::finish();
    match result {
        Err(Failure::Usage(m)) => {
            say::stderr(format_args!("error: {m}\n"));
            ExitCode::from(2)
        }
        Err(Failure::Run(m)) => {
            say::stderr(format_args!("error: {m}\n"));
            ExitCode::from(1)
        }
        Ok(()) => match stream {
            None => ExitCode::SUCCESS,
            Some(m) => {
                say::stderr(format_args!("error: {m}\n"));
                ExitCode::from(1)
            }
        },
    }
}
