use super::*;

/// A quick run judges every claim, and writes a page and a verdict table
/// holding each of them with one of the three verdicts.
#[test]
fn a_quick_run_writes_every_claim() {
    let run = run_claims(&ClaimsOptions { quick: true }, None).unwrap();
    let labels: Vec<&str> = run.claims.iter().map(|c| c.label).collect();
    assert_eq!(labels, LABELS);
    let dir = std::env::temp_dir().join(format!("flatloops-claims-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let page = dir.join("page.md");
    let out = dir.join("out");
    write_claims(&out, &run, Some(&page)).unwrap();
    let md = std::fs::read_to_string(out.join("claims.md")).unwrap();
    let csv = std::fs::read_to_string(out.join("claims.csv")).unwrap();
    assert_eq!(csv.lines().count(), 1 + 7);
    for c in &run.claims {
        assert!(
            md.contains(&format!("## {}: {}", c.label, c.verdict.text())),
            "{md}"
        );
        assert!(csv.contains(c.verdict.text()));
        for f in &c.tables {
            assert!(out.join(f).is_file(), "{f} is written");
        }
    }
    // The page elsewhere links into the folder.
    let moved = std::fs::read_to_string(&page).unwrap();
    assert!(moved.contains("](out/roa.md)"), "{moved}");
    assert!(md.contains("](roa.md)"));
    let files = [
        "table2.md",
        "compare.csv",
        "roa.csv",
        "roa_flights.csv",
        "flights/test1.csv",
    ];
    let missing: Vec<&str> = files
        .into_iter()
        .filter(|f| !out.join(f).is_file())
        .collect();
    assert!(missing.is_empty(), "not written: {missing:?}");
    // The exact-model numbers do not depend on the cut: eq. (38) fails on
    // every Table II flight (the errata's cross term), and the rows of
    // Table II agree far closer than the paper's.
    assert_eq!(run.claims[0].verdict, Verdict::DoesNotHold);
    assert_eq!(run.claims[1].verdict, Verdict::DoesNotHold);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn relative_prefixes() {
    assert_eq!(
        relative_prefix(Path::new("docs/claims.md"), Path::new("docs/claims")),
        "claims/"
    );
    assert_eq!(
        relative_prefix(Path::new("claims.md"), Path::new("out")),
        "out/"
    );
    assert_eq!(
        relative_prefix(Path::new("a/claims.md"), Path::new("/tmp/x")),
        "/tmp/x/"
    );
}
