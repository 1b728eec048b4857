//! The paper's tables (II and III): RMSE of x1…x12 per row, as Markdown,
//! CSV and text.
//!
//! ```
//! use flatloops_experiments::table::RmseTable;
//! let t = RmseTable {
//!     title: "Table II".into(),
//!     label: "test".into(),
//!     rows: vec![("test1".into(), [1e-3; 12])],
//!     notes: vec![],
//! };
//! assert!(t.csv().starts_with("test,rmse_x1_e-3,"));
//! assert!(t.markdown().contains("| test1 | 1.0000 |"));
//! ```

use std::fmt::Write as _;

/// A table in the paper's layout: RMSE × 10⁻³ of x1…x12 per row.
#[derive(Debug, Clone, PartialEq)]
pub struct RmseTable {
    /// Title line.
    pub title: String,
    /// Header of the row-label column (e.g. "test" or "ΔKy %").
    pub label: String,
    /// Rows: label and RMSE of x1…x12 (in SI units, not scaled).
    pub rows: Vec<(String, [f64; 12])>,
    /// Notes printed under the table.
    pub notes: Vec<String>,
}

impl RmseTable {
    /// Markdown, values × 10³ with four decimals as in the paper.
    pub fn markdown(&self) -> String {
        let mut s = format!("**{}**\n\n| {} |", self.title, self.label);
        for i in 1..=12 {
            let _ = write!(s, " RMSE x{i} |");
        }
        s.push_str("\n|---|");
        s.push_str(&"---:|".repeat(12));
        s.push('\n');
        self.write_rows(
            &mut s,
            |l| format!("| {l} |"),
            |x| format!(" {} |", fmt_scaled(x)),
        );
        for n in &self.notes {
            let _ = write!(s, "\n{n}\n");
        }
        s
    }

    /// CSV with full precision, values × 10³.
    pub fn csv(&self) -> String {
        let mut s = self.label.clone();
        for i in 1..=12 {
            let _ = write!(s, ",rmse_x{i}_e-3");
        }
        s.push('\n');
        self.write_rows(&mut s, str::to_owned, |x| format!(",{:e}", x * 1e3));
        s
    }

    /// A fixed-width rendering for the terminal.
    pub fn text(&self) -> String {
        let mut s = format!("{}\n{:>8}", self.title, self.label);
        for i in 1..=12 {
            let _ = write!(s, " {:>9}", format!("x{i}"));
        }
        s.push('\n');
        self.write_rows(
            &mut s,
            |l| format!("{l:>8}"),
            |x| format!(" {:>9}", fmt_scaled(x)),
        );
        s
    }

    /// One line per row: the label, then the twelve values, as each
    /// rendering writes them.
    fn write_rows(
        &self,
        s: &mut String,
        label: impl Fn(&str) -> String,
        cell: impl Fn(f64) -> String,
    ) {
        for (l, v) in &self.rows {
            s.push_str(&label(l));
            for x in v {
                s.push_str(&cell(*x));
            }
            s.push('\n');
        }
    }
}

/// RMSE × 10³ with four decimals, or scientific notation when that would read 0.0000.
fn fmt_scaled(x: f64) -> String {
    let v = x * 1e3;
    if v != 0.0 && v.abs() < 5e-5 {
        format!("{v:.1e}")
    } else {
        format!("{v:.4}")
    }
}
