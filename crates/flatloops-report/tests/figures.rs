//! Figures drawn from a synthetic results folder: every expected file is
//! written, the SVG files are well-formed SVG of the declared size with
//! their axis labels and legend text, and the PNG files carry a valid
//! signature and the expected width and height in their IHDR chunk.

mod common;

use std::fs;
use std::path::Path;

use flatloops_report::{write_figures, Figure, Results};

/// Width and height declared on the root `<svg>` element.
fn svg_size(svg: &str) -> (u32, u32) {
    let start = svg.find("<svg").expect("no <svg> root element");
    let before = &svg[..start];
    assert!(
        before.trim().is_empty() || before.trim_start().starts_with("<?xml"),
        "content before the root element: {before:?}"
    );
    let tag = &svg[start..start + svg[start..].find('>').unwrap()];
    let attr = |name: &str| -> u32 {
        let key = format!(" {name}=\"");
        let i = tag
            .find(&key)
            .unwrap_or_else(|| panic!("no {name} in {tag}"))
            + key.len();
        tag[i..i + tag[i..].find('"').unwrap()].parse().unwrap()
    };
    assert!(svg.trim_end().ends_with("</svg>"), "SVG not closed");
    (attr("width"), attr("height"))
}

/// Width and height from a PNG's IHDR chunk, after checking the signature.
fn png_size(bytes: &[u8]) -> (u32, u32) {
    assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n", "PNG signature");
    assert_eq!(&bytes[12..16], b"IHDR", "first chunk is IHDR");
    let be = |i: usize| u32::from_be_bytes(bytes[i..i + 4].try_into().unwrap());
    (be(16), be(20))
}

fn text_of(p: &Path) -> String {
    fs::read_to_string(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

#[test]
fn every_figure_is_written_as_valid_svg_and_png_of_its_size() {
    let dir = common::full_fixture("figures");
    let files = write_figures(&dir).unwrap();
    let res = Results::load(&dir).unwrap();
    let figs = flatloops_report::all_figures(&res, 2000);
    // test1 and real1 each: states 1-6, 7-12, inputs, 3-D, XY, Lyapunov;
    // compare: pos_rmse, att_rmse, peak_thrust (seed is not a metric).
    assert_eq!(
        figs.len(),
        2 * 6 + 3,
        "{:?}",
        figs.iter().map(|f| &f.stem).collect::<Vec<_>>()
    );
    assert_eq!(files.len(), 2 * figs.len());
    for f in &figs {
        let svg = dir.join("figures").join(format!("{}.svg", f.stem));
        let png = dir.join("figures").join(format!("{}.png", f.stem));
        assert_eq!(svg_size(&text_of(&svg)), f.size, "{}", svg.display());
        assert_eq!(
            png_size(&fs::read(&png).unwrap()),
            f.size,
            "{}",
            png.display()
        );
    }
    for stem in [
        "test1_states_1_6",
        "real1_inputs",
        "compare_pos_rmse",
        "test1_path_3d",
    ] {
        assert!(
            dir.join("figures").join(format!("{stem}.svg")).is_file(),
            "{stem}"
        );
    }
    // No temporary files are left behind.
    for e in fs::read_dir(dir.join("figures")).unwrap() {
        let n = e.unwrap().file_name().to_string_lossy().into_owned();
        assert!(!n.starts_with('.'), "left over: {n}");
    }
    if std::env::var_os("FLATLOOPS_REPORT_KEEP").is_none() {
        fs::remove_dir_all(&dir).unwrap();
    } else {
        eprintln!("figures kept in {}", dir.display());
    }
}

#[test]
fn svg_figures_carry_axis_labels_units_and_legends() {
    let dir = common::full_fixture("labels");
    write_figures(&dir).unwrap();
    let f = |stem: &str| text_of(&dir.join("figures").join(format!("{stem}.svg")));
    let labels: [(&str, &[&str]); 7] = [
        (
            "test1_states_1_6",
            &[
                "t [s]", "x [m]", "φ [rad]", "ψ [rad]", "setpoint", "actual", "x1 = x", "x6 = ψ",
            ],
        ),
        (
            "test1_states_7_12",
            &[
                "dx/dt [m/s]",
                "dψ/dt [rad/s]",
                "setpoint",
                "actual",
                "reference rate",
            ],
        ),
        ("test1_inputs", &["v1 [m/s²]", "τψ [N·m]"]),
        ("real1_inputs", &["U1 [N]", "τz [N·m]"]),
        (
            "test1_lyapunov",
            &[
                "V (log scale)",
                "bound",
                "V(t)",
                "bound exceeded at t =",
                "bound held",
            ],
        ),
        ("test1_path_xy", &["x [m]", "y [m]", "reference", "actual"]),
        ("test1_path_3d", &["x [m]", "y [m]", "z [m]", "reference"]),
    ];
    for (stem, wanted) in labels {
        let svg = f(stem);
        for s in wanted {
            assert!(svg.contains(s), "{stem} lacks {s:?}");
        }
    }
    let cmp = f("compare_pos_rmse");
    for s in [
        "pos_rmse",
        "flatness",
        "pid",
        "se3",
        "wind 5 m/s",
        "mass +20%",
        "disturbance",
    ] {
        assert!(
            cmp.contains(&flatloops_report::html::esc(s)) || cmp.contains(s),
            "compare lacks {s:?}"
        );
    }
    fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn partial_flights_draw_only_what_their_columns_allow() {
    // Only time, x1 and its setpoint, and an unknown column.
    let mut s = String::from("t,x1,x1_ref,extra\n");
    for i in 0..100 {
        s += &format!("{},{},{},7\n", i as f64 * 0.01, i as f64, i as f64 + 1.0);
    }
    let dir = common::one_flight("partial", "bare", &s);
    fs::write(dir.join("flights/orphan.json"), "{}").unwrap();
    let files = write_figures(&dir).unwrap();
    let names: Vec<String> = files
        .iter()
        .map(|p| p.file_name().unwrap().to_string_lossy().into_owned())
        .collect();
    assert_eq!(names, ["bare_states_1_6.svg", "bare_states_1_6.png"]);
    fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_flight_with_constant_or_non_finite_values_still_draws() {
    let mut s = String::from("t,x1,x1_ref,x2,x2_ref,x3,x3_ref,v_paper,v_paper_bound\n");
    for i in 0..10 {
        let nan = if i == 5 { "NaN" } else { "1" };
        s += &format!("{},{nan},1,0,0,0,0,0,0\n", i as f64);
    }
    let dir = common::one_flight("degenerate", "flat", &s);
    let files = write_figures(&dir).unwrap();
    assert_eq!(files.len(), 2 * 4, "{files:?}");
    fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_bad_csv_cell_is_reported_with_file_row_and_column() {
    let dir = common::one_flight("badcell", "bad", "t,x1\n0,1\n0.1,oops\n");
    let e = write_figures(&dir).unwrap_err().to_string();
    assert!(
        e.contains("bad.csv") && e.contains("row 3") && e.contains("x1") && e.contains("oops"),
        "{e}"
    );
    fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn an_empty_folder_is_an_error_not_an_empty_report() {
    let dir = common::temp_dir("empty");
    let e = write_figures(&dir).unwrap_err();
    assert!(
        matches!(e, flatloops_report::ReportError::Empty { .. }),
        "{e}"
    );
    fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn decimation_keeps_peaks_and_ends() {
    let t: Vec<f64> = (0..10_000).map(|i| i as f64).collect();
    let mut y = vec![0.0; 10_000];
    y[4321] = 5.0;
    y[777] = -3.0;
    let d = flatloops_report::figure::decimate(&t, &y, 500);
    assert!(d.len() <= 520, "{}", d.len());
    assert!(d.contains(&(4321.0, 5.0)) && d.contains(&(777.0, -3.0)));
    assert_eq!(d.first(), Some(&(0.0, 0.0)));
    assert_eq!(d.last(), Some(&(9999.0, 0.0)));
    let _ = Figure::for_compare; // the API used by the report
}

#[test]
fn a_chain_instance_flight_gets_plain_state_panels_and_no_paths() {
    // A flexible-joint flight's block states x1…x4 (angles and rates of one
    // link and its motor): x1–x3 are not a position, so no path is drawn;
    // the summary's `conditions.state_order` says what the states are.
    let mut s = String::from("t,x1,x2,x3,x4,x1_ref,x2_ref,x3_ref,x4_ref,u1\n");
    for i in 0..50 {
        let t = i as f64 * 0.02;
        s += &format!("{t},{t},1,{t},1,{t},1,{t},1,0.5\n");
    }
    let dir = common::one_flight("chain", "arm", &s);
    fs::write(
        dir.join("flights/arm.json"),
        r#"{"conditions": {"state_order": "x = [q1, dq1/dt, q2, dq2/dt]"}}"#,
    )
    .unwrap();
    let files = write_figures(&dir).unwrap();
    let names: Vec<String> = files
        .iter()
        .map(|p| p.file_name().unwrap().to_string_lossy().into_owned())
        .collect();
    assert_eq!(
        names,
        [
            "arm_states_1_6.svg",
            "arm_states_1_6.png",
            "arm_inputs.svg",
            "arm_inputs.png"
        ]
    );
    let svg = fs::read_to_string(dir.join("figures/arm_states_1_6.svg"))
        .or_else(|_| fs::read_to_string(&files[0]))
        .unwrap();
    assert!(svg.contains("x1") && !svg.contains("φ"), "plain names");
    fs::remove_dir_all(&dir).unwrap();
}
