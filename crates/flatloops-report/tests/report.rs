//! `report.html`: one self-contained file holding the conditions, tables,
//! verdicts and every figure of a results folder, checked as text here and
//! in a real browser in `browser.rs`.

mod common;

use std::fs;

use flatloops_report::{all_figures, write_figures, write_report, ReportOptions, Results};

#[test]
fn report_is_self_contained_and_holds_every_table_figure_and_link() {
    let dir = common::full_fixture("report");
    write_figures(&dir).unwrap();
    let opts = ReportOptions {
        version: Some("9.9.9-test".into()),
        command: Some("flatloops reproduce --out results".into()),
        ..ReportOptions::default()
    };
    let path = write_report(&dir, &opts).unwrap();
    assert_eq!(path, dir.join("report.html"));
    let html = fs::read_to_string(&path).unwrap();

    // Self-contained: no scripts, no external style sheets or images, no
    // network address other than the SVG namespace.
    assert!(html.starts_with("<!DOCTYPE html>"));
    for bad in ["<script", "<link", "<img", "<iframe", "@import", "url("] {
        assert!(!html.contains(bad), "report contains {bad:?}");
    }
    let without_ns = html.replace("http://www.w3.org/2000/svg", "");
    let without_ns = without_ns.replace("http://www.w3.org/1999/xlink", "");
    assert!(!without_ns.contains("http://") && !without_ns.contains("https://"));

    // Every figure inline, once, with its caption and file links.
    let res = Results::load(&dir).unwrap();
    for f in all_figures(&res, 0) {
        let id = format!("<figure class=\"plot\" id=\"fig-{}\">", f.stem);
        assert_eq!(html.matches(&id).count(), 1, "{id}");
        assert!(html.contains(&format!("href=\"figures/{}.png\"", f.stem)));
    }
    assert_eq!(html.matches("<svg").count(), 2 * 6 + 3);

    // Tables: overview, conditions, Table II (CSV), Table III (Markdown),
    // compare.
    for id in ["flights", "conditions", "table2", "table3", "compare"] {
        assert!(html.contains(&format!("id=\"table-{id}\"")), "table {id}");
    }
    assert!(html.contains("Tracking RMSE × 10⁻³, disturbance-free."));
    assert!(html.contains("<td>0.1100</td>"), "Table II cell");
    assert!(html.contains("wind 5 m/s"));

    // Conditions from the JSON summary, unknown fields shown harmlessly.
    for s in [
        "conditions.vehicle.m",
        "conditions.drag",
        "position (paper)",
        "conditions.gains.k1",
        "[2, 2, 2, 4, 4, 4]",
        "conditions.step",
        "0.001",
        "conditions.control",
        "continuous",
        "version",
        "a_field_from_the_future.nested[0].x",
    ] {
        assert!(html.contains(s), "conditions lack {s:?}");
    }
    assert!(html.contains("9.9.9-test") && html.contains("flatloops reproduce --out results"));

    // Verdicts: the paper's bound fails in the fixture, the certificate's holds,
    // and the summary's own claim is shown beside the check.
    assert!(html.contains("<span class=\"bad\">exceeded</span>"));
    assert!(html.contains("<span class=\"ok\">held</span>"));
    assert!(html.contains("[summary: not held]") && html.contains("[summary: held]"));

    // Links to the data beside the report.
    for l in [
        "flights/test1.csv",
        "flights/test1.json",
        "flights/real1.csv",
        "table2.csv",
        "table3.md",
        "compare.csv",
    ] {
        assert!(html.contains(&format!("href=\"{l}\"")), "link {l}");
    }
    assert!(
        !html.contains("href=\"flights/real1.json\""),
        "no summary for real1"
    );
    fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn report_without_figures_or_flights_still_has_the_tables() {
    let dir = common::temp_dir("tables-only");
    common::write_tables(&dir);
    let opts = ReportOptions {
        figures: false,
        ..ReportOptions::default()
    };
    let html = fs::read_to_string(write_report(&dir, &opts).unwrap()).unwrap();
    assert!(html.contains("id=\"table-table2\"") && html.contains("id=\"table-table3\""));
    assert!(!html.contains("<svg"));
    fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn report_is_deterministic() {
    let dir = common::full_fixture("determinism");
    let a = fs::read(write_report(&dir, &ReportOptions::default()).unwrap()).unwrap();
    let b = fs::read(write_report(&dir, &ReportOptions::default()).unwrap()).unwrap();
    assert!(a == b, "two reports of the same folder differ");
    fs::remove_dir_all(&dir).unwrap();
}
