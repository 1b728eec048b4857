//! `flatloops claims --quick`: every claim on the page and in the verdict
//! table, the page written elsewhere with links into the folder, and the
//! report leading with the verdicts; a bad `--page` exits 2 writing nothing.

mod common;

use common::{bin, stderr, tmp};
use flatloops_experiments::claims::LABELS;

/// `flatloops claims --quick --out OUT --page PAGE`.
fn quick_claims(out: &std::path::Path, page: &std::path::Path) -> std::process::Output {
    bin()
        .arg("claims")
        .arg("--quick")
        .arg("--out")
        .arg(out)
        .arg("--page")
        .arg(page)
        .output()
        .unwrap()
}

#[test]
fn a_quick_run_writes_the_page_the_verdicts_and_the_report() {
    let d = tmp("quick");
    let out = d.join("claims");
    let page = d.join("claims.md");
    let o = quick_claims(&out, &page);
    assert!(o.status.success(), "{}", stderr(&o));
    let md = std::fs::read_to_string(&page).unwrap();
    let csv = std::fs::read_to_string(out.join("claims.csv")).unwrap();
    assert_eq!(csv.lines().next(), Some("claim,place,verdict,measured"));
    assert_eq!(csv.lines().count(), 1 + LABELS.len());
    for label in LABELS {
        let heading = md
            .lines()
            .find(|l| l.starts_with(&format!("## {label}: ")))
            .unwrap_or_else(|| panic!("{label} missing: {md}"));
        let verdict = heading.split(": ").last().unwrap();
        assert!(
            ["holds", "holds with conditions", "does not hold"].contains(&verdict),
            "{heading}"
        );
    }
    assert!(md.contains("](claims/roa.md)"), "links into the folder");
    // The report leads with the verdict table, then the rest and the figures.
    let html = std::fs::read_to_string(out.join("report.html")).unwrap();
    let claims = html.find("id=\"table-claims\"").expect("verdict table");
    let first_figure = html.find("<figure").expect("figures");
    assert!(claims < first_figure);
    assert!(claims < html.find("id=\"flights\"").unwrap());
    assert!(out.join("figures/roa_fraction.svg").is_file());
    assert!(out.join("figures/test1_lyapunov.svg").is_file());
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn a_page_that_is_a_folder_exits_2_before_flying() {
    let d = tmp("badpage");
    let out = d.join("claims");
    let o = quick_claims(&out, &d);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("--page"), "{}", stderr(&o));
    assert!(!out.exists());
    let _ = std::fs::remove_dir_all(&d);
}
