//! The region-of-attraction figure: fraction converged against the size of
//! the initial error.

use flatloops_experiments::schema::columns;

use plotters::coord::Shift;
use plotters::prelude::*;

use super::axes::{line_panel, palette_legend, Line};
use super::{DrawResult, PALETTE};
use crate::results::NamedTable;

/// The region-of-attraction panels: per kind of error (`axis`), the
/// `fraction` column against `size`, one line per controller.
pub(super) fn roa_lines<DB: DrawingBackend>(
    body: &DrawingArea<DB, Shift>,
    t: &NamedTable,
) -> DrawResult
where
    DB::ErrorType: 'static,
{
    let t = &t.table;
    let [controller, axis, size, unit, _, _, fraction] = columns::ROA;
    let (Some(c), Some(a), Some(s), Some(f)) = (
        t.column(controller),
        t.column(axis),
        t.column(size),
        t.column(fraction),
    ) else {
        return Ok(());
    };
    let unit = t.column(unit);
    let cell = |r: &Vec<String>, i: usize| r.get(i).cloned().unwrap_or_default();
    let mut controllers: Vec<String> = Vec::new();
    let mut axes: Vec<String> = Vec::new();
    for r in &t.rows {
        for (list, v) in [(&mut controllers, cell(r, c)), (&mut axes, cell(r, a))] {
            if !list.contains(&v) {
                list.push(v);
            }
        }
    }
    let area = palette_legend(body, &controllers)?;
    let panels = area.split_evenly((1, axes.len().max(1)));
    let n = controllers.len() as u32;
    for (axis, panel) in axes.iter().zip(&panels) {
        let rows = || t.rows.iter().filter(|r| &cell(r, a) == axis);
        let lines: Vec<Line> = controllers
            .iter()
            .enumerate()
            .map(|(i, name)| {
                let points = rows()
                    .filter(|r| &cell(r, c) == name)
                    .filter_map(|r| Some((cell(r, s).parse().ok()?, cell(r, f).parse().ok()?)))
                    .collect();
                Line::new(PALETTE[i % PALETTE.len()], 2 + (n - 1 - i as u32), points)
            })
            .collect();
        let u = rows().next().and_then(|r| unit.map(|u| cell(r, u)));
        let x_desc = match u {
            Some(u) if !u.is_empty() => format!("{axis} offset [{u}]"),
            _ => format!("{axis} offset"),
        };
        line_panel(
            panel,
            axis,
            &x_desc,
            "fraction converged",
            &lines,
            false,
            None,
            Some((-0.05, 1.05)),
            None,
        )?;
    }
    Ok(())
}
