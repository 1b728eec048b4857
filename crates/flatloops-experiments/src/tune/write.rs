//! The files of a tuning: `tuned.toml`, `history.csv`, `validation.md` and
//! `validation.csv`.

use super::{Score, TuneReport, Tuned};
use crate::compare::SettingsFile;
use crate::controllers::{to_table, ControllerTables};
use crate::schema::atomic::{check_replaceable, write_atomic_named};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// The names of the files [`write_tune`] writes, in order.
pub const TUNE_FILES: [&str; 4] = [
    "tuned.toml",
    "history.csv",
    "validation.md",
    "validation.csv",
];

/// The tuned fields of `t`'s settings as a table: each tuned path's
/// top-level field whole (an array with every element), nested tables with
/// only their tuned fields.
fn tuned_table(t: &Tuned) -> toml::Table {
    let full = to_table(&t.tuned);
    let mut out = toml::Table::new();
    for path in &t.parameters {
        let head = path.split('[').next().unwrap_or(path);
        let parts: Vec<&str> = head.split('.').collect();
        let (mut from, mut to) = (&full, &mut out);
        for p in &parts[..parts.len() - 1] {
            from = from[*p].as_table().expect("a nested settings table");
            to = to
                .entry(p.to_string())
                .or_insert_with(|| toml::Value::Table(toml::Table::new()))
                .as_table_mut()
                .expect("a table");
        }
        let last = parts[parts.len() - 1];
        to.insert(last.to_string(), from[last].clone());
    }
    out
}

/// The tuned settings of every controller as a settings file.
pub fn tuned_file(report: &TuneReport) -> SettingsFile {
    SettingsFile {
        vehicle: report.spec.vehicle,
        controllers: report
            .controllers
            .iter()
            .map(|t| (t.name.to_string(), tuned_table(t)))
            .collect::<ControllerTables>(),
    }
}

/// The rows of the validation table: each controller's hand-set then tuned
/// settings (named by `labels`), with their training and validation scores.
fn settings_rows<'a>(
    report: &'a TuneReport,
    labels: [&'a str; 2],
) -> impl Iterator<Item = (&'a Tuned, &'a str, &'a Score, &'a Score)> {
    report.controllers.iter().flat_map(move |t| {
        labels
            .into_iter()
            .enumerate()
            .map(move |(k, label)| (t, label, &t.training[k], &t.validation[k]))
    })
}

fn opt(x: Option<f64>) -> String {
    x.map_or(String::new(), |x| x.to_string())
}

/// Every evaluation: `controller,evaluation,cost,best_cost,position_rmse,effort,failed,flights,parameters`,
/// the parameters as `path=value` joined by `;` (empty RMSE and effort when
/// no flight was ok).
pub fn history_csv(report: &TuneReport) -> String {
    let mut s = String::from(
        "controller,evaluation,cost,best_cost,position_rmse,effort,failed,flights,parameters\n",
    );
    for t in &report.controllers {
        let mut best = f64::INFINITY;
        for (i, h) in t.history.iter().enumerate() {
            best = best.min(h.score.cost);
            let params: Vec<String> = t
                .parameters
                .iter()
                .zip(&h.values)
                .map(|(p, v)| format!("{p}={v}"))
                .collect();
            let _ = writeln!(
                s,
                "{},{},{},{},{},{},{},{},{}",
                t.name,
                i + 1,
                h.score.cost,
                best,
                opt(h.score.position_rmse),
                opt(h.score.effort),
                h.score.failed,
                h.score.flights,
                params.join(";")
            );
        }
    }
    s
}

/// Hand-set against tuned per controller:
/// `controller,settings,evaluations,training_cost,training_position_rmse,training_failed,validation_cost,validation_position_rmse,validation_effort,validation_failed`.
pub fn validation_csv(report: &TuneReport) -> String {
    let mut s = String::from(
        "controller,settings,evaluations,training_cost,training_position_rmse,training_failed,validation_cost,validation_position_rmse,validation_effort,validation_failed\n",
    );
    for (t, label, tr, va) in settings_rows(report, ["hand_set", "tuned"]) {
        let _ = writeln!(
            s,
            "{},{label},{},{},{},{},{},{},{},{}",
            t.name,
            t.history.len(),
            tr.cost,
            opt(tr.position_rmse),
            tr.failed,
            va.cost,
            opt(va.position_rmse),
            opt(va.effort),
            va.failed
        );
    }
    s
}

fn cell(x: Option<f64>) -> String {
    x.map_or("—".to_string(), |x| format!("{x:.4}"))
}

fn failed(s: &Score) -> String {
    format!("{}/{}", s.failed, s.flights)
}

/// The validation table in Markdown, with the cost's definition.
pub fn validation_markdown(report: &TuneReport) -> String {
    let spec = &report.spec;
    let c = &spec.cost;
    let mut s = String::from("# Tuning: hand-set against tuned settings\n\n");
    let _ = writeln!(
        s,
        "Cost per flight: position RMSE + {} · mean U1² + {} · mean |τ|² (m), a failed flight {} · (2 − flown/T); a set's cost is the mean over its flights. Nelder–Mead, {} training flights per controller ({} evaluations of {} flights); validation on {} held-out flights (other paths and seeds).\n",
        c.thrust_effort_weight,
        c.torque_effort_weight,
        c.divergence_penalty,
        spec.optimiser.budget,
        spec.evaluations(),
        spec.training.len(),
        spec.validation.len(),
    );
    s.push_str("| controller | settings | training cost | training RMSE (m) | validation cost | validation RMSE (m) | validation effort (m) | failed (validation) |\n");
    s.push_str("|---|---|---:|---:|---:|---:|---:|---:|\n");
    for (t, label, tr, va) in settings_rows(report, ["hand-set", "tuned"]) {
        let _ = writeln!(
            s,
            "| {} | {label} | {:.4} | {} | {:.4} | {} | {} | {} |",
            t.name,
            tr.cost,
            cell(tr.position_rmse),
            va.cost,
            cell(va.position_rmse),
            cell(va.effort),
            failed(va)
        );
    }
    s.push_str("\nTuned settings:\n\n");
    for t in &report.controllers {
        let values: Vec<String> = t
            .parameters
            .iter()
            .zip(&t.history[t.best].values)
            .map(|(p, v)| format!("`{p}` = {v:.4}"))
            .collect();
        let _ = writeln!(
            s,
            "- {} (best of {} evaluations: {}): {}",
            t.name,
            t.history.len(),
            t.best + 1,
            values.join(", ")
        );
    }
    s
}

/// The files [`write_tune`] writes into `dir`.
pub fn tune_paths(dir: &Path) -> [PathBuf; 4] {
    TUNE_FILES.map(|f| dir.join(f))
}

/// Checks that every file [`write_tune`] would write in `dir` can be
/// replaced (a regular file or nothing).
pub fn check_tune_folder(dir: &Path) -> std::io::Result<()> {
    tune_paths(dir)
        .iter()
        .try_for_each(|p| check_replaceable(p))
}

/// Writes the four files into `dir` (created if missing), each atomically;
/// `source` names the spec in `tuned.toml`'s header. Returns their paths.
pub fn write_tune(dir: &Path, report: &TuneReport, source: &str) -> std::io::Result<[PathBuf; 4]> {
    std::fs::create_dir_all(dir)?;
    let paths = tune_paths(dir);
    let mut header = format!(
        "# Tuned settings written by `flatloops tune {source}`: the tuned fields of\n# each controller over its defaults for the vehicle. A compare spec reads\n# them with `settings = \"<this file>\"`.\n"
    );
    for t in &report.controllers {
        let _ = writeln!(
            header,
            "# {}: training cost {:.4} -> {:.4}, validation cost {:.4} -> {:.4}",
            t.name,
            t.training[0].cost,
            t.training[1].cost,
            t.validation[0].cost,
            t.validation[1].cost
        );
    }
    header.push('\n');
    let texts = [
        tuned_file(report).to_toml(&header),
        history_csv(report),
        validation_markdown(report),
        validation_csv(report),
    ];
    for (p, text) in paths.iter().zip(&texts) {
        write_atomic_named(p, text.as_bytes())?;
    }
    Ok(paths)
}
