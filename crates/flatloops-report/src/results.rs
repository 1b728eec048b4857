//! Reading a results folder (`docs/outputs.md`): flights, summaries, tables
//! and the comparison table. Tolerant by design: unknown columns and JSON
//! fields are kept but not required, missing optional files are skipped.

use std::collections::BTreeMap;
use std::fs;
use std::path::{Path, PathBuf};

use crate::ReportError;
use flatloops_experiments::schema::{columns, files};

/// One flight's time series, column by column, as read from
/// `flights/<name>.csv`.
#[derive(Debug, Clone, Default)]
pub struct FlightSeries {
    /// Column names in file order.
    pub columns: Vec<String>,
    /// Values per column, one entry per row (non-numeric cells are NaN).
    pub values: Vec<Vec<f64>>,
}

impl FlightSeries {
    /// The column called `name`, if present.
    pub fn col(&self, name: &str) -> Option<&[f64]> {
        self.columns
            .iter()
            .position(|c| c == name)
            .map(|i| self.values[i].as_slice())
    }

    /// Number of rows.
    pub fn len(&self) -> usize {
        self.values.first().map_or(0, Vec::len)
    }

    /// True when the series has no rows.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The number K of input columns `u1..uK` (consecutive from `u1`).
    pub fn input_count(&self) -> usize {
        (1..)
            .take_while(|&k| {
                columns::INPUT
                    .get(k - 1)
                    .is_some_and(|c| self.col(c).is_some())
            })
            .count()
    }

    /// Reads a CSV file with a header row. Every cell must parse as a number
    /// (`NaN`, `inf` accepted); an empty cell reads as NaN.
    pub fn read_csv(path: &Path) -> Result<Self, ReportError> {
        let csv_err = |message: String| ReportError::Csv {
            path: path.to_owned(),
            message,
        };
        let mut rdr = csv::ReaderBuilder::new()
            .trim(csv::Trim::All)
            .from_path(path)
            .map_err(|e| csv_err(e.to_string()))?;
        let columns: Vec<String> = rdr
            .headers()
            .map_err(|e| csv_err(e.to_string()))?
            .iter()
            .map(str::to_owned)
            .collect();
        let mut values = vec![Vec::new(); columns.len()];
        for (row, rec) in rdr.records().enumerate() {
            let rec = rec.map_err(|e| csv_err(e.to_string()))?;
            for (i, col) in values.iter_mut().enumerate() {
                let cell = rec.get(i).unwrap_or("");
                let v = if cell.is_empty() {
                    f64::NAN
                } else {
                    cell.parse::<f64>().map_err(|_| {
                        csv_err(format!(
                            "row {}, column {}: {cell:?} is not a number",
                            row + 2,
                            columns[i]
                        ))
                    })?
                };
                col.push(v);
            }
        }
        Ok(FlightSeries { columns, values })
    }
}

/// One flight: its name (the file stem), its time series and its JSON
/// summary when present.
#[derive(Debug, Clone)]
pub struct FlightFiles {
    /// The file stem, e.g. `test1`.
    pub name: String,
    /// Path of the CSV file.
    pub csv_path: PathBuf,
    /// The time series.
    pub series: FlightSeries,
    /// Path of the JSON summary, when it exists.
    pub json_path: Option<PathBuf>,
    /// The parsed summary (any shape), when it exists.
    pub summary: Option<serde_json::Value>,
}

/// A table read from a CSV file or a Markdown pipe table: a header and rows
/// of cells, kept as text.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Table {
    /// Column names.
    pub header: Vec<String>,
    /// Rows of cells (each as long as the header or shorter).
    pub rows: Vec<Vec<String>>,
}

impl Table {
    /// Reads a CSV table (header row, then data).
    pub fn read_csv(path: &Path) -> Result<Self, ReportError> {
        let csv_err = |e: csv::Error| ReportError::Csv {
            path: path.to_owned(),
            message: e.to_string(),
        };
        let mut rdr = csv::ReaderBuilder::new()
            .flexible(true)
            .trim(csv::Trim::All)
            .from_path(path)
            .map_err(csv_err)?;
        let header = rdr
            .headers()
            .map_err(csv_err)?
            .iter()
            .map(str::to_owned)
            .collect();
        let mut rows = Vec::new();
        for rec in rdr.records() {
            rows.push(rec.map_err(csv_err)?.iter().map(str::to_owned).collect());
        }
        Ok(Table { header, rows })
    }

    /// Parses the first Markdown pipe table in `text` (header, `---` rule,
    /// rows). Returns `None` when there is none.
    pub fn parse_markdown(text: &str) -> Option<Self> {
        let split = |line: &str| -> Vec<String> {
            let l = line.trim().trim_start_matches('|').trim_end_matches('|');
            l.split('|').map(|c| c.trim().to_owned()).collect()
        };
        let lines: Vec<&str> = text.lines().collect();
        let is_rule = |l: &str| {
            let t = l.trim();
            t.contains('-') && t.chars().all(|c| matches!(c, '|' | '-' | ':' | ' '))
        };
        let start = (0..lines.len().saturating_sub(1))
            .find(|&i| lines[i].contains('|') && is_rule(lines[i + 1]))?;
        let header = split(lines[start]);
        let rows = lines[start + 2..]
            .iter()
            .take_while(|l| l.contains('|'))
            .map(|l| split(l))
            .collect();
        Some(Table { header, rows })
    }

    /// The text outside the table in a Markdown file (title, notes), lines
    /// before and after the table, trimmed.
    pub fn markdown_notes(text: &str) -> Vec<String> {
        text.lines()
            .filter(|l| !l.contains('|'))
            .map(|l| l.trim().trim_start_matches('#').trim().to_owned())
            .filter(|l| !l.is_empty())
            .collect()
    }

    /// Index of the column called `name`.
    pub fn column(&self, name: &str) -> Option<usize> {
        self.header
            .iter()
            .position(|h| h.eq_ignore_ascii_case(name))
    }
}

/// A named table of the folder (`table2`, `table3`, `compare`), with the
/// file it came from and any notes of its Markdown form.
#[derive(Debug, Clone)]
pub struct NamedTable {
    /// The file stem, e.g. `table2`.
    pub name: String,
    /// The file the table was read from.
    pub path: PathBuf,
    /// The table.
    pub table: Table,
    /// Title and notes from the Markdown file, when there is one.
    pub notes: Vec<String>,
}

/// Everything a report is made from.
#[derive(Debug, Clone, Default)]
pub struct Results {
    /// The results folder.
    pub dir: PathBuf,
    /// Flights, sorted by name.
    pub flights: Vec<FlightFiles>,
    /// `table2`, `table3`, any other `table*`, `roa` and `claims` found,
    /// sorted by name.
    pub tables: Vec<NamedTable>,
    /// `compare.csv` (or `compare.md`), when present.
    pub compare: Option<NamedTable>,
}

impl Results {
    /// The region-of-attraction table (`roa`), when the folder has one.
    pub fn roa(&self) -> Option<&NamedTable> {
        self.tables.iter().find(|t| t.name == files::ROA)
    }

    /// The claims' verdict table (`claims`), when the folder has one.
    pub fn claims(&self) -> Option<&NamedTable> {
        self.tables.iter().find(|t| t.name == files::CLAIMS)
    }

    /// Reads the folder `dir`. Only `flights/*.csv`, `table*.csv|md` and
    /// `compare.csv|md` are looked at; anything else is ignored. A flight
    /// JSON without its CSV is ignored; a CSV without its JSON is kept.
    pub fn load(dir: &Path) -> Result<Self, ReportError> {
        if !dir.is_dir() {
            return Err(ReportError::io(
                dir,
                std::io::Error::new(std::io::ErrorKind::NotFound, "not a folder"),
            ));
        }
        let mut res = Results {
            dir: dir.to_owned(),
            ..Default::default()
        };
        let fdir = dir.join(files::FLIGHTS_DIR);
        if fdir.is_dir() {
            for path in sorted_files(&fdir, files::CSV)? {
                let name = stem(&path);
                let series = FlightSeries::read_csv(&path)?;
                let json_path = path.with_extension(files::JSON);
                let (json_path, summary) = if json_path.is_file() {
                    let text = fs::read_to_string(&json_path)
                        .map_err(|e| ReportError::io(&json_path, e))?;
                    let v = serde_json::from_str(&text).map_err(|source| ReportError::Json {
                        path: json_path.clone(),
                        source,
                    })?;
                    (Some(json_path), Some(v))
                } else {
                    (None, None)
                };
                res.flights.push(FlightFiles {
                    name,
                    csv_path: path,
                    series,
                    json_path,
                    summary,
                });
            }
        }
        let mut names: BTreeMap<String, ()> = BTreeMap::new();
        for ext in [files::CSV, files::MARKDOWN] {
            for p in sorted_files(dir, ext)? {
                let s = stem(&p);
                if files::is_table_stem(&s) {
                    names.insert(s, ());
                }
            }
        }
        for name in names.keys() {
            let t = read_named_table(dir, name)?;
            if name == files::COMPARE {
                res.compare = t;
            } else if let Some(t) = t {
                res.tables.push(t);
            }
        }
        if res.flights.is_empty() && res.tables.is_empty() && res.compare.is_none() {
            return Err(ReportError::Empty {
                path: dir.to_owned(),
            });
        }
        Ok(res)
    }
}

/// Reads `DIR/<name>.csv` (preferred, exact values) or `DIR/<name>.md`; the
/// Markdown's notes are kept either way.
fn read_named_table(dir: &Path, name: &str) -> Result<Option<NamedTable>, ReportError> {
    let csv = files::table(dir, name, files::CSV);
    let md = files::table(dir, name, files::MARKDOWN);
    let md_text = if md.is_file() {
        Some(fs::read_to_string(&md).map_err(|e| ReportError::io(&md, e))?)
    } else {
        None
    };
    let notes = md_text
        .as_deref()
        .map(Table::markdown_notes)
        .unwrap_or_default();
    if csv.is_file() {
        return Ok(Some(NamedTable {
            name: name.to_owned(),
            table: Table::read_csv(&csv)?,
            path: csv,
            notes,
        }));
    }
    Ok(md_text
        .as_deref()
        .and_then(Table::parse_markdown)
        .map(|table| NamedTable {
            name: name.to_owned(),
            path: md,
            table,
            notes,
        }))
}

fn stem(p: &Path) -> String {
    p.file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default()
}

/// Regular, non-hidden files of `dir` with extension `ext`, sorted.
fn sorted_files(dir: &Path, ext: &str) -> Result<Vec<PathBuf>, ReportError> {
    let mut out = Vec::new();
    for entry in fs::read_dir(dir).map_err(|e| ReportError::io(dir, e))? {
        let p = entry.map_err(|e| ReportError::io(dir, e))?.path();
        let hidden = p
            .file_name()
            .is_some_and(|n| n.to_string_lossy().starts_with('.'));
        if !hidden && p.is_file() && p.extension().is_some_and(|e| e == ext) {
            out.push(p);
        }
    }
    out.sort();
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn markdown_table_is_parsed_with_notes() {
        let md = "# Table II\n\nRMSE x 1e-3\n\n| test | x1 | x2 |\n|---|---:|---|\n| 1 | 0.5 | 0.7 |\n| 2 | 1 | 2 |\n\nnote\n";
        let t = Table::parse_markdown(md).unwrap();
        assert_eq!(t.header, ["test", "x1", "x2"]);
        assert_eq!(t.rows.len(), 2);
        assert_eq!(t.rows[1], ["2", "1", "2"]);
        assert_eq!(
            Table::markdown_notes(md),
            ["Table II", "RMSE x 1e-3", "note"]
        );
    }
}
