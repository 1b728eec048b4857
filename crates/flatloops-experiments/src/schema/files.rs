//! File and folder names of a results folder.
//!
//! ```text
//! DIR/flights/<name>.csv    time series (columns in [`super::columns`])
//! DIR/flights/<name>.json   the flight's summary
//! DIR/table2.md|csv, DIR/table3.md|csv    the paper's tables
//! DIR/compare.md|csv        the controller comparison
//! DIR/roa.md|csv, DIR/roa_flights.csv    the region of attraction
//! DIR/claims.md|csv         the claims page and its verdict table
//! DIR/figures/<stem>.svg|png, DIR/report.html    written by the report
//! ```

use std::path::{Path, PathBuf};

/// The folder of per-flight files.
pub const FLIGHTS_DIR: &str = "flights";
/// The folder of figures.
pub const FIGURES_DIR: &str = "figures";
/// The HTML report.
pub const REPORT_HTML: &str = "report.html";
/// Stem of the paper's Table II files.
pub const TABLE2: &str = "table2";
/// Stem of the paper's Table III files.
pub const TABLE3: &str = "table3";
/// Stem of the comparison table files.
pub const COMPARE: &str = "compare";
/// Stem of the region-of-attraction table (fraction converged per
/// controller, kind and size of the initial error).
pub const ROA: &str = "roa";
/// Stem of the region-of-attraction flights (one row per flight; not a
/// table of the report).
pub const ROA_FLIGHTS: &str = "roa_flights";
/// Stem of the region-of-attraction figure (written by the report).
pub const ROA_FIGURE: &str = "roa_fraction";
/// Stem of the claims page and its verdict table.
pub const CLAIMS: &str = "claims";
/// Extension of time series and tables as CSV.
pub const CSV: &str = "csv";
/// Extension of tables as Markdown.
pub const MARKDOWN: &str = "md";
/// Extension of summaries.
pub const JSON: &str = "json";

/// The longest file name (in bytes) that the usual file systems take
/// (Linux, macOS, Windows).
pub const NAME_MAX: usize = 255;

/// The longest file written for a flight named `<name>`, less the name: the
/// figure `figures/<name>_states_7_12.svg` (or `.png`); time series and
/// summaries (`<name>.json`) are shorter, and temporaries have a fixed
/// shorter name ([`super::atomic::TEMPORARY_NAME_MAX`]).
pub const FLIGHT_FILE_SUFFIX_MAX: &str = "_states_7_12.svg";

/// The longest flight name whose files all fit [`NAME_MAX`].
pub const FLIGHT_NAME_MAX: usize = NAME_MAX - FLIGHT_FILE_SUFFIX_MAX.len();

const _: () = assert!(super::atomic::TEMPORARY_NAME_MAX <= NAME_MAX);

/// Checks, before anything is flown, that every file written for a flight
/// named `name` has a name the file system takes; the error is the allowed
/// range, stated for a message.
pub fn check_flight_name_len(name: &str) -> Result<(), String> {
    if name.len() <= FLIGHT_NAME_MAX {
        Ok(())
    } else {
        Err(format!(
            "at most {FLIGHT_NAME_MAX} bytes, so that the longest file written, \
             figures/<name>{FLIGHT_FILE_SUFFIX_MAX}, fits the {NAME_MAX}-byte limit of file names"
        ))
    }
}

/// `DIR/flights/<name>.csv`.
pub fn flight_csv(dir: &Path, name: &str) -> PathBuf {
    dir.join(FLIGHTS_DIR).join(format!("{name}.{CSV}"))
}

/// `DIR/flights/<name>.json`.
pub fn flight_json(dir: &Path, name: &str) -> PathBuf {
    dir.join(FLIGHTS_DIR).join(format!("{name}.{JSON}"))
}

/// `DIR/<stem>.<ext>` for a table.
pub fn table(dir: &Path, stem: &str, ext: &str) -> PathBuf {
    dir.join(format!("{stem}.{ext}"))
}

/// Whether a file stem in the results folder names a table (`table*`,
/// `compare`, `roa` or `claims`).
pub fn is_table_stem(stem: &str) -> bool {
    stem.starts_with("table") || [COMPARE, ROA, CLAIMS].contains(&stem)
}

/// Extensions of the files this tool writes into a results folder.
pub const WRITTEN_EXTENSIONS: [&str; 7] = [CSV, MARKDOWN, JSON, "jsonl", "svg", "png", "html"];

/// Checks, before anything is flown, that the writers can replace every
/// file they may write in the results folder `dir`: its subfolders
/// [`FLIGHTS_DIR`] and [`FIGURES_DIR`] are folders if there, and every
/// entry there with an extension of [`WRITTEN_EXTENSIONS`] is a regular
/// file (see [`super::atomic::check_replaceable`]). A missing `dir` passes.
pub fn check_results_folder(dir: &Path) -> std::io::Result<()> {
    use super::atomic::check_replaceable;
    if !dir.exists() {
        return Ok(());
    }
    let mut folders = vec![dir.to_path_buf()];
    for sub in [FLIGHTS_DIR, FIGURES_DIR] {
        let p = dir.join(sub);
        if std::fs::symlink_metadata(&p).is_ok() {
            if !p.is_dir() {
                return Err(std::io::Error::new(
                    std::io::ErrorKind::AlreadyExists,
                    format!(
                        "{}: not a folder (allowed: a folder, or nothing there)",
                        p.display()
                    ),
                ));
            }
            folders.push(p);
        }
    }
    for folder in folders {
        for e in std::fs::read_dir(&folder)? {
            let path = e?.path();
            let written = path
                .extension()
                .and_then(|x| x.to_str())
                .is_some_and(|x| WRITTEN_EXTENSIONS.contains(&x));
            let hidden = path
                .file_name()
                .and_then(|n| n.to_str())
                .is_some_and(|n| n.starts_with('.'));
            if written && !hidden {
                check_replaceable(&path)?;
            }
        }
    }
    Ok(())
}

/// Removes this tool's stale temporaries (of processes no longer running)
/// from the results folder `dir` and its subfolders [`FLIGHTS_DIR`] and
/// [`FIGURES_DIR`]; see [`super::atomic::sweep_stale_temporaries`]. Returns
/// how many.
pub fn sweep_stale_temporaries(dir: &Path) -> usize {
    [
        dir.to_path_buf(),
        dir.join(FLIGHTS_DIR),
        dir.join(FIGURES_DIR),
    ]
    .iter()
    .map(|d| super::atomic::sweep_stale_temporaries(d))
    .sum()
}

/// The largest input file (scenario, spec) read, in bytes: far above any
/// real one, far below what would exhaust memory.
pub const INPUT_MAX: u64 = 16 << 20;

/// Reads an input file (a scenario or a spec) as text: only a regular file
/// (a FIFO would block, `/dev/zero` never ends), of at most [`INPUT_MAX`]
/// bytes; anything else is an error naming what is there and the limit.
pub fn read_input(path: &Path) -> std::io::Result<String> {
    use std::io::Read;
    let meta = std::fs::metadata(path)?;
    if !meta.is_file() {
        return Err(std::io::Error::new(
            std::io::ErrorKind::InvalidInput,
            "not a regular file (allowed: a regular file of at most 16 MiB)",
        ));
    }
    let too_big = || {
        std::io::Error::new(
            std::io::ErrorKind::InvalidData,
            "larger than 16 MiB (allowed: a regular file of at most 16 MiB)",
        )
    };
    if meta.len() > INPUT_MAX {
        return Err(too_big());
    }
    let mut text = String::new();
    std::fs::File::open(path)?
        .take(INPUT_MAX + 1)
        .read_to_string(&mut text)?;
    if text.len() as u64 > INPUT_MAX {
        return Err(too_big());
    }
    Ok(text)
}
