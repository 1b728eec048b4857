//! The comparison figures: a table's grouping into controllers, groups and
//! metrics, and the grouped bars of one metric.

use flatloops_experiments::schema::columns;

use plotters::coord::Shift;
use plotters::prelude::*;

use super::axes::{palette_legend, tick};
use super::{DrawResult, PALETTE};
use crate::font;
use crate::results::NamedTable;

/// How a comparison table is grouped: the controller column, the
/// disturbance column (or columns) and the numeric metric columns.
#[derive(Debug, Clone, Default)]
pub struct Grouping {
    /// The column naming the controller (bars of one colour).
    pub controller: Option<usize>,
    /// Columns that together name the group (usually `disturbance`).
    pub group: Vec<usize>,
    /// Numeric columns, each drawn as one chart.
    pub metrics: Vec<usize>,
}

impl Grouping {
    /// Finds the columns: `controller` and `disturbance` by name (with
    /// `feedback`, if present, as a second group column), otherwise the
    /// first text column is the controller and the other text columns form
    /// the group; every column whose cells all read as numbers (empty cells
    /// allowed, at least one number) is a metric.
    pub fn of(t: &crate::results::Table) -> Self {
        let numeric: Vec<bool> = (0..t.header.len())
            .map(|c| {
                let cells = t
                    .rows
                    .iter()
                    .filter_map(|r| r.get(c))
                    .filter(|s| !s.is_empty());
                let mut any = false;
                for s in cells {
                    if s.parse::<f64>().is_err() {
                        return false;
                    }
                    any = true;
                }
                any
            })
            .collect();
        let controller = t
            .column(columns::CONTROLLER)
            .or_else(|| (0..t.header.len()).find(|&c| !numeric[c]));
        let group = match t.column(columns::DISTURBANCE) {
            Some(d) => core::iter::once(d)
                .chain(t.column(columns::FEEDBACK))
                .collect::<Vec<_>>(),
            None => (0..t.header.len())
                .filter(|&c| !numeric[c] && Some(c) != controller)
                .collect(),
        };
        let metrics = (0..t.header.len())
            .filter(|&c| numeric[c] && Some(c) != controller && !group.contains(&c))
            .filter(|&c| !columns::LABELS.contains(&t.header[c].to_ascii_lowercase().as_str()))
            .collect();
        Grouping {
            controller,
            group,
            metrics,
        }
    }

    /// The mean of metric column `m` per (group, controller), with the group
    /// and controller names in first-seen order.
    pub fn means(
        &self,
        t: &crate::results::Table,
        m: usize,
    ) -> (Vec<String>, Vec<String>, Vec<Vec<Option<f64>>>) {
        let cell = |r: &Vec<String>, c: usize| r.get(c).cloned().unwrap_or_default();
        let gname = |r: &Vec<String>| {
            if self.group.is_empty() {
                "all".to_owned()
            } else {
                self.group
                    .iter()
                    .map(|&c| cell(r, c))
                    .collect::<Vec<_>>()
                    .join(" / ")
            }
        };
        let cname = |r: &Vec<String>| {
            self.controller
                .map_or_else(|| "value".to_owned(), |c| cell(r, c))
        };
        let mut groups: Vec<String> = Vec::new();
        let mut ctrls: Vec<String> = Vec::new();
        for r in &t.rows {
            let (g, c) = (gname(r), cname(r));
            if !groups.contains(&g) {
                groups.push(g);
            }
            if !ctrls.contains(&c) {
                ctrls.push(c);
            }
        }
        let mut sum = vec![vec![(0.0, 0usize); ctrls.len()]; groups.len()];
        for r in &t.rows {
            let Some(v) = r
                .get(m)
                .and_then(|s| s.parse::<f64>().ok())
                .filter(|v| v.is_finite())
            else {
                continue;
            };
            let gi = groups.iter().position(|g| *g == gname(r)).unwrap_or(0);
            let ci = ctrls.iter().position(|c| *c == cname(r)).unwrap_or(0);
            sum[gi][ci].0 += v;
            sum[gi][ci].1 += 1;
        }
        let means = sum
            .into_iter()
            .map(|row| {
                row.into_iter()
                    .map(|(s, n)| (n > 0).then(|| s / n as f64))
                    .collect()
            })
            .collect();
        (groups, ctrls, means)
    }
}

pub(super) fn compare_bars<DB: DrawingBackend>(
    body: &DrawingArea<DB, Shift>,
    t: &NamedTable,
    metric: &str,
) -> DrawResult
where
    DB::ErrorType: 'static,
{
    let g = Grouping::of(&t.table);
    let Some(m) = t.table.column(metric) else {
        return Ok(());
    };
    let (groups, ctrls, means) = g.means(&t.table, m);
    let area = palette_legend(body, &ctrls)?;
    let vals = means.iter().flatten().flatten().copied();
    let lo = vals.clone().fold(0.0f64, f64::min);
    let hi = vals.fold(0.0f64, f64::max);
    let (lo, hi) = if hi > lo {
        (lo * 1.12, hi * 1.12)
    } else {
        (0.0, 1.0)
    };
    let ng = groups.len().max(1) as f64;
    let mut chart = ChartBuilder::on(&area)
        .margin(16)
        .x_label_area_size(60)
        .y_label_area_size(80)
        .build_cartesian_2d(-0.5..ng - 0.5, lo..hi)?;
    let fmt = |v: &f64| tick(*v);
    chart
        .configure_mesh()
        .disable_x_mesh()
        .x_labels(0)
        .x_label_formatter(&|_| String::new())
        .y_desc(metric)
        .x_desc(if g.group.is_empty() {
            String::new()
        } else {
            g.group
                .iter()
                .map(|&c| t.table.header[c].clone())
                .collect::<Vec<_>>()
                .join(" / ")
        })
        .axis_desc_style((font::FAMILY, 14))
        .label_style((font::FAMILY, 12))
        .y_label_formatter(&fmt)
        .max_light_lines(0)
        .light_line_style(RGBColor(238, 238, 238))
        .bold_line_style(RGBColor(215, 215, 215))
        .draw()?;
    let nc = ctrls.len().max(1) as f64;
    let width = 0.8 / nc;
    let value_font = (font::FAMILY, 11).into_font().color(&BLACK);
    let show_values = groups.len() * ctrls.len() <= 30;
    // backend_coord is in whole-image pixels; `area` draws relative to its corner.
    let base = area.get_base_pixel();
    for (gi, row) in means.iter().enumerate() {
        for (ci, v) in row.iter().enumerate() {
            let Some(v) = *v else { continue };
            let x0 = gi as f64 - 0.4 + ci as f64 * width;
            let color = PALETTE[ci % PALETTE.len()];
            chart.draw_series(std::iter::once(Rectangle::new(
                [(x0 + 0.05 * width, 0.0), (x0 + 0.95 * width, v)],
                color.filled(),
            )))?;
            if show_values {
                let (px, py) = chart.backend_coord(&(x0 + 0.1 * width, v));
                let (px, py) = (px - base.0, py - base.1);
                let py = if v >= 0.0 { py - 14 } else { py + 2 };
                area.draw(&Text::new(tick(v), (px, py), value_font.clone()))?;
            }
        }
    }
    let label_font = (font::FAMILY, 14).into_font().color(&BLACK);
    for (gi, name) in groups.iter().enumerate() {
        let (px, py) = chart.backend_coord(&(gi as f64, lo));
        let (px, py) = (px - base.0, py - base.1);
        let w = area
            .estimate_text_size(name, &label_font)
            .map(|(w, _)| w as i32)
            .unwrap_or(0);
        area.draw(&Text::new(
            name.clone(),
            (px - w / 2, py + 8),
            label_font.clone(),
        ))?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::Grouping;
    use crate::results::Table;

    #[test]
    fn feedback_column_splits_the_groups() {
        let t = Table {
            header: [
                "flight",
                "disturbance",
                "controller",
                "feedback",
                "seed",
                "pos",
            ]
            .map(String::from)
            .to_vec(),
            rows: vec![
                ["c", "noise", "pid", "true", "1", "1.0"]
                    .map(String::from)
                    .to_vec(),
                ["c", "noise", "pid", "true", "2", "3.0"]
                    .map(String::from)
                    .to_vec(),
                ["c", "noise", "pid", "ekf", "1", "5.0"]
                    .map(String::from)
                    .to_vec(),
            ],
        };
        let g = Grouping::of(&t);
        assert_eq!(g.group, [1, 3]);
        assert_eq!(g.metrics, [5]);
        let (groups, ctrls, means) = g.means(&t, 5);
        assert_eq!(groups, ["noise / true", "noise / ekf"]);
        assert_eq!(ctrls, ["pid"]);
        assert_eq!(means, [[Some(2.0)], [Some(5.0)]]);
    }
}
