//! The paper's claims, each measured by an experiment and given a verdict
//! computed from the numbers by a stated rule ([`rules`]).
//!
//! [`run_claims`] flies three experiments and judges seven claims:
//!
//! * `flatloops reproduce` (the built-in `scenarios/paper`): eq. (38) on the
//!   Table II flights, and Table II's row-to-row variation;
//! * the comparison `scenarios/compare_claims.toml`: every controller over
//!   helices while the plant is off the model (drag, mass, inertia) and
//!   wind, a gust and a rotor fault act;
//! * the region of attraction `scenarios/region_of_attraction.toml`.
//!
//! From the comparison and the region of attraction come Remark 1 (sliding
//! mode), PID's and NMPC's lack of global stability, the method's global
//! stability and Remark 4 (backstepping). [`write_claims`] writes the
//! tables of the three experiments, the flight whose Lyapunov figure backs
//! eq. (38), `claims.csv` (the verdict table) and `claims.md` (the page).
//! With [`ClaimsOptions::quick`] the comparison and the region of
//! attraction are cut down (two flights, three disturbances, two sizes per
//! kind, two directions, short flights): every claim is still judged, on
//! fewer numbers, for tests.
//!
//! ```no_run
//! use flatloops_experiments::claims::{run_claims, write_claims, ClaimsOptions};
//! let run = run_claims(&ClaimsOptions { quick: true }, None).unwrap();
//! assert_eq!(run.claims.len(), 7);
//! write_claims(std::path::Path::new("claims-out"), &run, None).unwrap();
//! ```

pub mod rules;

use crate::compare::{self, csv_field, CompareError, CompareReport, CompareRow, CompareSpec};
use crate::reproduce::{Experiment, Reproduction};
use crate::roa::{self, Axis, RoaFlight, RoaReport, RoaSpec};
use crate::scenario::ScenarioError;
use crate::schema::atomic::write_atomic_named;
use crate::schema::files;
use rules::Verdict;
use serde::Serialize;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// The comparison shipped as `scenarios/compare_claims.toml`.
pub const COMPARE_SPEC: &str = include_str!("../../../../scenarios/compare_claims.toml");
/// The region of attraction shipped as `scenarios/region_of_attraction.toml`.
pub const ROA_SPEC: &str = include_str!("../../../../scenarios/region_of_attraction.toml");

/// The paper's Table II, columns x1, x2, x7 and x8 (RMSE × 10⁻³) of
/// test1…test8, as printed (0.3010 is the paper's number, not log₁₀ 2).
#[allow(clippy::approx_constant)]
pub const PAPER_TABLE2: [(&str, [f64; 8]); 4] = [
    (
        "x1",
        [
            0.1303, 0.2860, 0.0931, 0.1747, 0.3471, 0.1889, 0.3140, 0.2258,
        ],
    ),
    (
        "x2",
        [
            0.1747, 0.2639, 0.4013, 0.0745, 0.3010, 0.1248, 0.1276, 0.0749,
        ],
    ),
    (
        "x7",
        [
            0.1058, 0.2453, 0.0756, 0.0951, 0.3248, 0.1512, 0.2782, 0.1745,
        ],
    ),
    (
        "x8",
        [
            0.0851, 0.3163, 0.5547, 0.0604, 0.4160, 0.0680, 0.0353, 0.0408,
        ],
    ),
];

/// The claims' labels, in the page's order.
pub const LABELS: [&str; 7] = [
    "eq. (38)",
    "Table II",
    "Remark 1",
    "PID",
    "global stability",
    "NMPC",
    "Remark 4",
];

/// How much to fly.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct ClaimsOptions {
    /// Cut the comparison and the region of attraction down (for tests).
    pub quick: bool,
}

/// One judged claim.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Claim {
    /// Short label, e.g. `eq. (38)`.
    pub label: &'static str,
    /// The claim, quoted briefly.
    pub quote: &'static str,
    /// Where the paper makes it.
    pub place: &'static str,
    /// The experiment that measures it.
    pub experiment: &'static str,
    /// The tables that hold its numbers (files of the output folder).
    pub tables: Vec<String>,
    /// The figures (files of the output folder, written by the report).
    pub figures: Vec<String>,
    /// The rule that gives the verdict.
    pub rule: &'static str,
    /// What was measured, the numbers the rule reads.
    pub measured: String,
    /// The verdict.
    pub verdict: Verdict,
}

/// Everything [`run_claims`] flew and judged.
#[derive(Debug, Clone)]
pub struct ClaimsRun {
    /// Tables II and III with their flights.
    pub reproduction: Reproduction,
    /// The comparison.
    pub compare: CompareReport,
    /// The region of attraction.
    pub roa: RoaReport,
    /// The claims, in the page's order.
    pub claims: Vec<Claim>,
    /// Whether the experiments were cut down.
    pub quick: bool,
}

/// An experiment could not be set up.
#[derive(Debug, thiserror::Error)]
pub enum ClaimsError {
    /// The paper's experiment.
    #[error("reproduce: {0}")]
    Reproduce(#[from] ScenarioError),
    /// The comparison or the region of attraction.
    #[error("{0}")]
    Compare(#[from] CompareError),
}

/// Progress of [`run_claims`]: (experiment, flights flown, flights in it).
pub type ClaimsProgress<'a> = &'a (dyn Fn(&str, usize, usize) + Sync);

/// The comparison and the region of attraction flown, cut down when `quick`.
pub fn specs(options: &ClaimsOptions) -> (CompareSpec, RoaSpec) {
    let mut compare = CompareSpec::from_toml(COMPARE_SPEC, "scenarios/compare_claims.toml")
        .expect("the shipped compare_claims.toml is valid (tested)");
    let mut roa = RoaSpec::from_toml(ROA_SPEC, "scenarios/region_of_attraction.toml")
        .expect("the shipped region_of_attraction.toml is valid (tested)");
    if options.quick {
        compare.duration = 4.0;
        compare.flights.retain(|f| f.name != "aggressive");
        compare.disturbances.truncate(3);
        roa.duration = 5.0;
        roa.directions = 2;
        roa.convergence.window = 1.0;
        for sizes in [
            &mut roa.sizes.position,
            &mut roa.sizes.attitude_deg,
            &mut roa.sizes.velocity,
        ] {
            let last = sizes.last().copied();
            sizes.truncate(1);
            sizes.extend(last.filter(|l| Some(l) != sizes.first()));
        }
    }
    (compare, roa)
}

/// Flies the three experiments and judges every claim.
pub fn run_claims(
    options: &ClaimsOptions,
    progress: Option<ClaimsProgress<'_>>,
) -> Result<ClaimsRun, ClaimsError> {
    let (compare_spec, roa_spec) = specs(options);
    let report = |what: &'static str| {
        move |done: usize, total: usize| {
            if let Some(p) = progress {
                p(what, done, total);
            }
        }
    };
    let experiment = Experiment::load(None)?;
    if let Some(p) = progress {
        p("reproduce", 0, 1);
    }
    let reproduction = experiment.run()?;
    let on_compare = report("compare");
    let compare = compare::fly_cells(
        &compare_spec,
        compare::Log::Samples,
        Some(&on_compare),
        |_, cell, flight, _| Ok(cell.row(&flight, compare::Log::Samples)),
    )?;
    let compare = CompareReport {
        spec: compare_spec,
        rows: compare,
    };
    let on_roa = report("roa");
    let roa = roa::run_roa(&roa_spec, Some(&on_roa))?;
    let claims = judge(&reproduction, &compare, &roa);
    Ok(ClaimsRun {
        reproduction,
        compare,
        roa,
        claims,
        quick: options.quick,
    })
}

/// The rows of `controller`, in the comparison's order (flight, then
/// disturbance): aligned across controllers.
fn rows<'a>(c: &'a CompareReport, controller: &str) -> Vec<&'a CompareRow> {
    c.rows
        .iter()
        .filter(|r| r.controller == controller)
        .collect()
}

/// The flights of `controller`, in the region's order (kind, size,
/// direction): aligned across controllers.
fn starts<'a>(r: &'a RoaReport, controller: &str) -> Vec<&'a RoaFlight> {
    r.flights
        .iter()
        .filter(|f| f.controller == controller)
        .collect()
}

/// Cases where `x` failed and flatness did not, and the reverse: rows of
/// the comparison that are not ok, flights of the region that did not
/// converge.
fn failures(c: &CompareReport, r: &RoaReport, x: &str) -> [(usize, usize); 2] {
    let (xs, fs) = (rows(c, x), rows(c, "flatness"));
    let compare = xs.iter().zip(&fs).fold((0, 0), |(a, b), (x, f)| {
        (
            a + usize::from(!x.ok && f.ok),
            b + usize::from(x.ok && !f.ok),
        )
    });
    let (xs, fs) = (starts(r, x), starts(r, "flatness"));
    let region = xs.iter().zip(&fs).fold((0, 0), |(a, b), (x, f)| {
        (
            a + usize::from(!x.converged && f.converged),
            b + usize::from(x.converged && !f.converged),
        )
    });
    [compare, region]
}

/// The largest gap `fraction(a) − fraction(b)` over every (kind, size),
/// with where it is (`position 40 m`).
fn largest_gap(r: &RoaReport, a: &str, b: &str) -> (f64, String) {
    let mut worst = (0.0, String::from("none"));
    for axis in Axis::ALL {
        for &size in r.spec.sizes.of(axis) {
            if let (Some(x), Some(y)) = (r.cell(a, axis, size), r.cell(b, axis, size)) {
                let gap = x.fraction() - y.fraction();
                if gap.abs() > f64::abs(worst.0) {
                    worst = (gap, format!("{} {size} {}", axis.name(), axis.unit()));
                }
            }
        }
    }
    worst
}

/// Judges every claim from the three experiments' numbers.
pub fn judge(rep: &Reproduction, c: &CompareReport, r: &RoaReport) -> Vec<Claim> {
    let t2: Vec<String> = vec![format!("{}.md", files::TABLE2)];
    let cmp = || vec![format!("{}.md", files::COMPARE)];
    let region = || {
        vec![
            format!("{}.md", files::ROA),
            format!("{}.csv", files::ROA_FLIGHTS),
        ]
    };
    let cmp_region = || [cmp(), region()].concat();
    let roa_fig = || format!("{}/{}.svg", files::FIGURES_DIR, files::ROA_FIGURE);
    let rmse_fig = || "figures/compare_position_rmse_m.svg".to_string();
    let n_t2 = rep.table2.rows.len();
    let pct = |x: f64| format!("{:.2} %", 100.0 * x);

    // eq. (38) on the exact-model flights of Table II.
    let t2_flights = &rep.flights[..n_t2];
    let held = t2_flights
        .iter()
        .filter(|f| f.lyapunov.paper.bound_held && f.lyapunov.paper.derivative_held)
        .count();
    let cert = t2_flights
        .iter()
        .filter(|f| f.lyapunov.certificate.bound_held && f.lyapunov.certificate.derivative_held)
        .count();
    let worst = t2_flights
        .iter()
        .map(|f| f.lyapunov.paper.max_bound_ratio)
        .fold(0.0, f64::max);
    let eq38 = Claim {
        label: "eq. (38)",
        quote: "V̇ ≤ −2k_min V … one can demonstrate the exponential convergence of the Lyapunov function V to 0",
        place: "section 3, eqs. (32)–(38)",
        experiment: "`flatloops reproduce`: the eight Table II flights (exact model), V = ½(|e₁|² + |e₂|²) and V̇ at every sample",
        tables: t2.clone(),
        figures: vec![format!("figures/{}_lyapunov.svg", rep.table2.rows[0].0)],
        rule: "holds if V ≤ V(0)·e^(−2k_min t) and V̇ ≤ −2k_min V at every sample of the transient on every flight; does not hold if on none; otherwise holds with conditions",
        measured: format!(
            "held on {held} of {n_t2} flights; V exceeds its bound by up to {worst:.2}× (the cross term e₁ᵀe₂ of the errata); the certificate V_c (its proven rate) held on {cert} of {n_t2}"
        ),
        verdict: rules::all_some_none(held, n_t2),
    };

    // Table II's row-to-row variation.
    let spreads: Vec<(&str, f64, f64)> = PAPER_TABLE2
        .iter()
        .map(|(name, paper)| {
            let k: usize = name[1..].parse::<usize>().expect("x<k>") - 1;
            let ours: Vec<f64> = rep.table2.rows.iter().map(|(_, v)| v[k]).collect();
            (*name, rules::spread(paper), rules::spread(&ours))
        })
        .collect();
    let table2 = Claim {
        label: "Table II",
        quote: "Table II … the accuracy of tracking of setpoints … under an exact dynamic model (RMSE x1 from 0.0931 to 0.3471 ×10⁻³ across test1–test8)",
        place: "section 4, Table II",
        experiment: "`flatloops reproduce`: the eight helices of Table II, exact model, the same initial error",
        tables: t2,
        figures: vec![],
        rule: "per column x1, x2, x7, x8, the spread (max − min)/max over the eight rows: a column reproduces the paper's variation when ours is at least half of the paper's, misses it below a tenth; all reproduce → holds, all miss → does not hold, otherwise holds with conditions",
        measured: spreads
            .iter()
            .map(|(n, p, o)| format!("{n}: paper {}, here {}", pct(*p), pct(*o)))
            .collect::<Vec<_>>()
            .join("; "),
        verdict: rules::variation(&spreads.iter().map(|(_, p, o)| (*p, *o)).collect::<Vec<_>>()),
    };

    // Remark 1: sliding mode with a saturation vs the successive loops.
    let (smc, flat) = (rows(c, "smc"), rows(c, "flatness"));
    let pairs = smc.len();
    let equal = smc
        .iter()
        .zip(&flat)
        .filter(|(s, f)| s.ok && f.ok && rules::equal_within(s.position_rmse, f.position_rmse))
        .count();
    let ratios: Vec<f64> = smc
        .iter()
        .zip(&flat)
        .filter(|(s, f)| s.position_rmse.max(f.position_rmse) > rules::AS_GOOD_ATOL)
        .map(|(s, f)| s.position_rmse / f.position_rmse)
        .collect();
    let (lo, hi) = ratios
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &x| {
            (a.min(x), b.max(x))
        });
    let ratio_range = if ratios.is_empty() {
        "no RMSE above 1 mm".to_string()
    } else {
        format!("RMSE ratio smc/flatness from {lo:.2} to {hi:.2} where either is above 1 mm")
    };
    let (gap, at) = largest_gap(r, "smc", "flatness");
    let remark1 = Claim {
        label: "Remark 1",
        quote: "equally robust to sliding-mode control in which the switching control term has been substituted by a saturation function",
        place: "section 3, Remark 1",
        experiment: "the claims comparison (`smc` against `flatness` over every flight and disturbance) and the region of attraction (the algebraic identity of the two laws inside the boundary layer is tested in `crates/flatloops-sim/tests/sliding.rs`, see `docs/controllers.md`)",
        tables: cmp_region(),
        figures: vec![rmse_fig(), roa_fig()],
        rule: "comparison: on every (flight, disturbance) both ok and position RMSEs within 25 % (or 1 mm); region: fractions converged within 1/8 at every size; both → holds, neither → does not hold, one → holds with conditions",
        measured: format!(
            "comparison: {equal} of {pairs} pairs equal, {ratio_range}; region: largest gap smc − flatness {gap:+.3} ({at})"
        ),
        verdict: rules::both(
            pairs > 0 && equal == pairs,
            gap.abs() <= rules::FRACTION_TOL,
        ),
    };

    // PID, and NMPC: they fail where the method does not.
    let fails = |x: &'static str| {
        let [(cx, cf), (rx, rf)] = failures(c, r, x);
        (
            format!(
                "{x} fails where flatness does not: {cx} comparison rows (not ok) and {rx} region flights (not converged); flatness fails where {x} does not: {cf} rows and {rf} flights"
            ),
            rules::fails_where_method_does_not(cx + rx, cf + rf),
        )
    };
    let (pid_measured, pid_verdict) = fails("pid");
    let fail_rule = "cases (comparison rows not ok: stopped, non-finite or tilted past 50°; region flights not converged) where it fails and flatness does not, against the reverse: only it fails → holds, it never fails alone → does not hold, both fail alone somewhere → holds with conditions";
    let pid = Claim {
        label: "PID",
        quote: "Changes of the operating conditions or exogenous perturbations can destabilize PID control loops (… of proven global stability …, which is not the case for … PID control)",
        place: "section 4, the paragraph before Remark 2",
        experiment: "the claims comparison (drag +100 %, mass ±40 %, inertia ±50 %, wind and gust, a rotor losing 30 %, an offset start) and the region of attraction, `pid` against `flatness`",
        tables: cmp_region(),
        figures: vec![rmse_fig(), roa_fig()],
        rule: fail_rule,
        measured: pid_measured,
        verdict: pid_verdict,
    };

    // Global stability of the method: its region of attraction.
    let mut all = 0;
    let mut conv = 0;
    let mut smallest_failed = false;
    let mut reach = Vec::new();
    for axis in Axis::ALL {
        let sizes = r.spec.sizes.of(axis);
        // The largest size up to which every size converged fully.
        let (mut last_full, mut full) = (None, true);
        for (i, &size) in sizes.iter().enumerate() {
            let Some(cell) = r.cell("flatness", axis, size) else {
                continue;
            };
            all += cell.flights;
            conv += cell.converged;
            full &= cell.converged == cell.flights;
            if full {
                last_full = Some(size);
            }
            smallest_failed |= i == 0 && !full;
        }
        if let Some(last) = sizes.last() {
            let (name, unit) = (axis.name(), axis.unit());
            reach.push(match last_full {
                Some(s) => format!("{name}: all converged up to {s} {unit} (tested to {last})"),
                None => format!("{name}: not all converged at {} {unit}", sizes[0]),
            });
        }
    }
    let global = Claim {
        label: "global stability",
        quote: "its global stability properties are also proven through Lyapunov stability analysis",
        place: "abstract; section 3 (eqs. 30–38); section 5",
        experiment: "the region of attraction of `flatness` with its defaults (tilt limit 45°, rotor thrust limits): hover, initial position, attitude and velocity errors of growing size",
        tables: region(),
        figures: vec![roa_fig()],
        rule: "every flight at every tested size converged → holds (within the tested sizes); a flight at the smallest size of a kind did not → does not hold; otherwise (the region ends inside the tested sizes) holds with conditions",
        measured: format!("{conv} of {all} flights converged; {}", reach.join("; ")),
        verdict: if all > 0 && conv == all {
            Verdict::Holds
        } else if smallest_failed {
            Verdict::DoesNotHold
        } else {
            Verdict::HoldsWithConditions
        },
    };

    let (nmpc_measured, nmpc_verdict) = fails("nmpc");
    let (solves, bad) = r.nmpc_solves().unwrap_or((0, 0));
    let nmpc = Claim {
        label: "NMPC",
        quote: "in NMPC methods the convergence of the iterative search for an optimum is dependent also on empirical selection of controller parameters and on initialization … while also lacking a global stability proof",
        place: "section 4, the paragraph before Remark 2",
        experiment: "the claims comparison and the region of attraction, `nmpc` (hand-set weights, warm start) against `flatness`; the NMPC's solves that stopped before converging",
        tables: cmp_region(),
        figures: vec![rmse_fig(), roa_fig()],
        rule: fail_rule,
        measured: format!(
            "{nmpc_measured}; {bad} of {solves} solves in the region stopped before converging"
        ),
        verdict: nmpc_verdict,
    };

    // Remark 4: the method in place of backstepping.
    let bs = rows(c, "backstepping");
    let as_good = bs
        .iter()
        .zip(&flat)
        .filter(|(b, f)| (f.ok || !b.ok) && rules::no_worse(f.position_rmse, b.position_rmse))
        .count();
    let (gap, at) = largest_gap(r, "backstepping", "flatness");
    let remark4 = Claim {
        label: "Remark 4",
        quote: "The so-called backstepping control … can be completely substituted by the proposed flatness-based control method",
        place: "section 4, Remark 4",
        experiment: "the claims comparison and the region of attraction, `flatness` against `backstepping`",
        tables: cmp_region(),
        figures: vec![rmse_fig(), roa_fig()],
        rule: "comparison: on every (flight, disturbance) flatness is ok wherever backstepping is and its position RMSE is at most backstepping's plus 25 % (or 1 mm); region: flatness's fraction converged at most 1/8 below backstepping's at every size; both → holds, neither → does not hold, one → holds with conditions",
        measured: format!(
            "comparison: flatness as good on {as_good} of {} rows; region: largest gap backstepping − flatness {gap:+.3} ({at})",
            bs.len()
        ),
        verdict: rules::both(
            !bs.is_empty() && as_good == bs.len(),
            gap <= rules::FRACTION_TOL,
        ),
    };
    vec![eq38, table2, remark1, pid, global, nmpc, remark4]
}

impl ClaimsRun {
    /// The verdict table as CSV: claim, place, verdict, measured.
    pub fn csv(&self) -> String {
        let mut out = String::from("claim,place,verdict,measured\n");
        for c in &self.claims {
            let _ = writeln!(
                out,
                "{},{},{},{}",
                csv_field(c.label),
                csv_field(c.place),
                c.verdict.text(),
                csv_field(&c.measured)
            );
        }
        out
    }

    /// The claims page. Links to the tables and figures are relative to the
    /// output folder, prefixed by `prefix` (e.g. `claims/` for a page one
    /// folder above it).
    pub fn markdown(&self, prefix: &str) -> String {
        let mut out = String::from(
            "# The paper's claims, measured\n\n\
             Generated by `flatloops claims --out DIR [--page FILE]`; the repository's copy by \
             `cargo run --release -p flatloops-cli -- claims --out docs/claims --page \
             docs/claims.md` (about a minute in a release build). Every number below is \
             computed by that run from the experiments it flies, and every verdict by the \
             stated rule from those numbers (`crates/flatloops-experiments/src/claims`). The \
             tables are written into DIR; the figures (`DIR/figures/`) and `DIR/report.html` \
             (which leads with this verdict table) are drawn by the same command.\n\n",
        );
        if self.quick {
            out.push_str("**Quick run** (`--quick`): the comparison and the region of attraction are cut down; the verdicts are judged on fewer numbers.\n\n");
        }
        out.push_str("| claim | place in the paper | verdict | measured |\n|---|---|---|---|\n");
        for c in &self.claims {
            let _ = writeln!(
                out,
                "| {} | {} | **{}** | {} |",
                c.label,
                c.place,
                c.verdict.text(),
                c.measured
            );
        }
        let cs = &self.compare.spec;
        let _ = write!(
            out,
            "\n## Experiments\n\n\
             * `flatloops reproduce` (built-in `scenarios/paper`): Tables II and III, the \
             Lyapunov verdicts of every flight.\n\
             * The comparison `scenarios/compare_claims.toml`: {} controllers × {} flights × {} \
             disturbances, {} s each ({}).\n\
             * The region of attraction `scenarios/region_of_attraction.toml`: {}\n\n\
             Controllers fly with their hand-set defaults (`docs/controllers.md`). Tuned \
             settings plug in as `[controllers.NAME]` tables: in the two spec files, or \
             `flatloops roa SPEC --controllers FILE` for the region of attraction.\n",
            cs.controller_names().len(),
            cs.flights.len(),
            cs.disturbances.len(),
            cs.duration,
            cs.flights
                .iter()
                .map(|f| format!("`{}`", f.name))
                .collect::<Vec<_>>()
                .join(", "),
            self.roa.conditions(),
        );
        for c in &self.claims {
            let link = |f: &String| format!("[{f}]({prefix}{f})");
            let _ = write!(
                out,
                "\n## {}: {}\n\n> {}\n\n*{}*\n\n\
                 * **Experiment**: {}\n* **Tables**: {}\n* **Figures**: {}\n\
                 * **Rule**: {}\n* **Measured**: {}\n",
                c.label,
                c.verdict.text(),
                c.quote,
                c.place,
                c.experiment,
                c.tables.iter().map(link).collect::<Vec<_>>().join(", "),
                if c.figures.is_empty() {
                    "none (a table)".to_string()
                } else {
                    c.figures.iter().map(link).collect::<Vec<_>>().join(", ")
                },
                c.rule,
                c.measured
            );
        }
        out
    }
}

/// Writes the run into `dir` (created if missing), each file atomically:
/// Tables II and III, the first Table II flight (its Lyapunov figure backs
/// eq. 38), the comparison, the region of attraction, `claims.csv` and
/// `claims.md`; with `page`, the page also at that path (links relative to
/// it). Returns the paths written.
pub fn write_claims(
    dir: &Path,
    run: &ClaimsRun,
    page: Option<&Path>,
) -> std::io::Result<Vec<PathBuf>> {
    let mut written = run.reproduction.write_tables(dir)?;
    if let Some(f) = run.reproduction.flights.first() {
        written.extend(crate::output::write_flight(dir, f)?);
    }
    written.extend(compare::write_report(dir, &run.compare)?);
    written.extend(roa::write_report(dir, &run.roa)?);
    let csv = files::table(dir, files::CLAIMS, files::CSV);
    write_atomic_named(&csv, run.csv().as_bytes())?;
    let md = files::table(dir, files::CLAIMS, files::MARKDOWN);
    write_atomic_named(&md, run.markdown("").as_bytes())?;
    written.extend([csv, md]);
    if let Some(page) = page {
        let prefix = relative_prefix(page, dir);
        write_atomic_named(page, run.markdown(&prefix).as_bytes())?;
        written.push(page.to_path_buf());
    }
    Ok(written)
}

/// The prefix that leads from the folder of `page` to `dir`: `dir` below
/// that folder as a relative path with a trailing `/`, or `dir` as given.
fn relative_prefix(page: &Path, dir: &Path) -> String {
    let base = page.parent().unwrap_or(Path::new(""));
    let rel = dir.strip_prefix(base).unwrap_or(dir);
    let s = rel.to_string_lossy().replace('\\', "/");
    if s.is_empty() {
        String::new()
    } else {
        format!("{}/", s.trim_end_matches('/'))
    }
}

#[cfg(test)]
mod tests;
