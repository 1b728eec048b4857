//! The region of attraction as tables: fraction converged per controller,
//! kind and size (CSV and Markdown), and one row per flight (CSV).

use super::{Axis, RoaReport};
use crate::compare::csv_field;
use crate::schema::atomic::write_atomic_named;
use crate::schema::number::Finite as F;
use crate::schema::{columns, files};
use std::fmt::Write as _;
use std::path::PathBuf;

const DEG: f64 = 180.0 / core::f64::consts::PI;

/// The flights of one controller at one (kind, size).
#[derive(Debug, Clone, PartialEq)]
pub struct RoaCell {
    /// The controller.
    pub controller: String,
    /// The kind of initial error.
    pub axis: Axis,
    /// Its size, in the kind's unit.
    pub size: f64,
    /// Flights flown.
    pub flights: usize,
    /// Flights that converged.
    pub converged: usize,
}

impl RoaCell {
    /// converged / flights.
    pub fn fraction(&self) -> f64 {
        self.converged as f64 / self.flights.max(1) as f64
    }
}

impl RoaReport {
    /// The controllers, in table order.
    pub fn controllers(&self) -> Vec<String> {
        let mut out: Vec<String> = Vec::new();
        for f in &self.flights {
            if !out.contains(&f.controller) {
                out.push(f.controller.clone());
            }
        }
        out
    }

    /// One cell per (controller, kind, size), in the order controller, then
    /// kind, then size as the spec lists them.
    pub fn cells(&self) -> Vec<RoaCell> {
        let mut out = Vec::new();
        for c in self.controllers() {
            for axis in Axis::ALL {
                for &size in self.spec.sizes.of(axis) {
                    let of: Vec<_> = self
                        .flights
                        .iter()
                        .filter(|f| {
                            f.controller == c && f.start.axis == axis && f.start.size == size
                        })
                        .collect();
                    out.push(RoaCell {
                        controller: c.clone(),
                        axis,
                        size,
                        flights: of.len(),
                        converged: of.iter().filter(|f| f.converged).count(),
                    });
                }
            }
        }
        out
    }

    /// The cell of `controller` at (`axis`, `size`), if flown.
    pub fn cell(&self, controller: &str, axis: Axis, size: f64) -> Option<RoaCell> {
        self.cells()
            .into_iter()
            .find(|c| c.controller == controller && c.axis == axis && c.size == size)
    }

    /// The NMPC's solves over every flight, and those that did not
    /// converge, if the NMPC flew.
    pub fn nmpc_solves(&self) -> Option<(usize, usize)> {
        let s: Vec<(usize, usize)> = self.flights.iter().filter_map(|f| f.solves).collect();
        (!s.is_empty()).then(|| s.iter().fold((0, 0), |a, b| (a.0 + b.0, a.1 + b.1)))
    }

    /// The table of [`columns::ROA`] (`controller,axis,size,unit,flights,
    /// converged,fraction`), one line per cell.
    pub fn csv(&self) -> String {
        let mut out = columns::ROA.join(",") + "\n";
        for c in self.cells() {
            let _ = writeln!(
                out,
                "{},{},{},{},{},{},{:.4}",
                c.controller,
                c.axis.name(),
                c.size,
                c.axis.unit(),
                c.flights,
                c.converged,
                c.fraction()
            );
        }
        out
    }

    /// One line per flight: controller, kind, size, direction, the offset,
    /// the window's errors, whether it converged, time flown, largest tilt,
    /// the NMPC's solve counts and why it stopped.
    pub fn flights_csv(&self) -> String {
        let mut out = String::from(
            "controller,axis,size,direction,offset_1,offset_2,offset_3,tail_position_m,\
             tail_attitude_deg,converged,completed,finite,flown_s,max_tilt_deg,solves,\
             solves_not_converged,stop\n",
        );
        for f in &self.flights {
            let s = &f.start;
            let (n, bad) = f.solves.map_or((String::new(), String::new()), |(n, b)| {
                (n.to_string(), b.to_string())
            });
            let stop = f.stop.as_deref().map(csv_field).unwrap_or_default();
            let _ = writeln!(
                out,
                "{},{},{},{},{:.6},{:.6},{:.6},{:.6e},{:.6e},{},{},{},{:.4},{:.4},{n},{bad},{stop}",
                f.controller,
                s.axis.name(),
                s.size,
                s.direction,
                s.offset[0],
                s.offset[1],
                s.offset[2],
                F(f.tail.position),
                F(f.tail.attitude * DEG),
                f.converged,
                f.tail.completed,
                f.tail.finite,
                f.flown,
                F(f.max_tilt * DEG),
            );
        }
        out
    }

    /// The conditions of the run, one paragraph.
    pub fn conditions(&self) -> String {
        let s = &self.spec;
        let c = &s.convergence;
        format!(
            "Vehicle `{:?}`, drag model `{:?}`, actuation `{:?}`, exact model; reference `{}`; \
             {} s per flight, RK4 step {} s, control held over {} s; {} seeded directions per \
             size (seed {}), the same for every size and controller. **Converged**: flew to the \
             end, stayed finite, and over the last {} s the position error stayed below {} m and \
             the attitude error below {}°. Attitude sizes are the norm of the (roll, pitch, yaw) \
             offset, applied in the body frame.",
            s.vehicle,
            s.drag_model,
            s.actuation,
            serde_json::to_string(&s.path).unwrap_or_default(),
            s.duration,
            s.step,
            s.control_period,
            s.directions,
            s.seed,
            c.window,
            c.position,
            c.attitude_deg
        )
    }

    /// The table as Markdown: per kind, one row per size and one column per
    /// controller (converged / flown).
    pub fn markdown(&self) -> String {
        let controllers = self.controllers();
        let cells = self.cells();
        let mut out = format!(
            "# Region of attraction\n\n{}\n\nFraction of flights converged \
             (converged / flown) by the size of the initial error.\n",
            self.conditions()
        );
        for axis in Axis::ALL {
            let sizes = self.spec.sizes.of(axis);
            if sizes.is_empty() {
                continue;
            }
            let _ = write!(
                out,
                "\n**{} offset [{}]**\n\n| size |",
                axis.name(),
                axis.unit()
            );
            for c in &controllers {
                let _ = write!(out, " {c} |");
            }
            out.push_str("\n|---:|");
            out.push_str(&"---:|".repeat(controllers.len()));
            out.push('\n');
            for &size in sizes {
                let _ = write!(out, "| {size} |");
                for c in &controllers {
                    let cell = cells
                        .iter()
                        .find(|x| &x.controller == c && x.axis == axis && x.size == size);
                    match cell {
                        Some(x) => {
                            let _ = write!(out, " {}/{} |", x.converged, x.flights);
                        }
                        None => out.push_str(" |"),
                    }
                }
                out.push('\n');
            }
        }
        if let Some((n, bad)) = self.nmpc_solves() {
            let _ = writeln!(
                out,
                "\nNMPC: {bad} of {n} solves stopped before converging ({:.3} %).",
                100.0 * bad as f64 / n.max(1) as f64
            );
        }
        let stopped = self.flights.iter().filter(|f| f.stop.is_some()).count();
        let _ = writeln!(
            out,
            "\n{stopped} of {} flights stopped early (diverged or singular; counted as not \
             converged). Every flight: `{}.csv`.",
            self.flights.len(),
            files::ROA_FLIGHTS
        );
        out
    }
}

/// Writes `roa.md`, `roa.csv` and `roa_flights.csv` into `dir` (created if
/// missing), each atomically. Returns the paths.
pub fn write_report(dir: &std::path::Path, report: &RoaReport) -> std::io::Result<[PathBuf; 3]> {
    let md = files::table(dir, files::ROA, files::MARKDOWN);
    let csv = files::table(dir, files::ROA, files::CSV);
    let flights = files::table(dir, files::ROA_FLIGHTS, files::CSV);
    write_atomic_named(&md, report.markdown().as_bytes())?;
    write_atomic_named(&csv, report.csv().as_bytes())?;
    write_atomic_named(&flights, report.flights_csv().as_bytes())?;
    Ok([md, csv, flights])
}
