//! End to end in a real browser: `report.html` is opened in headless
//! Chromium. `--dump-dom` shows the tables and every figure are in the
//! document and laid out with a real size; `--screenshot` shows the page
//! is not blank and that the figures' curves (the paper's blue and red)
//! are painted.
//!
//! Without a Chromium binary the test prints why and passes, unless
//! `FLATLOOPS_REQUIRE_CHROMIUM=1` (set in CI after `.ci/install-chromium.sh`),
//! in which case it fails. `FLATLOOPS_CHROMIUM` names the binary to use
//! (and only that one).

mod common;

use std::fs;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use flatloops_report::{all_figures, write_figures, write_report, ReportOptions, Results};

fn find_chromium() -> Option<PathBuf> {
    if let Some(p) = std::env::var_os("FLATLOOPS_CHROMIUM") {
        // An explicit choice is the only one tried.
        let p = PathBuf::from(p);
        return p.is_file().then_some(p);
    }
    let path = std::env::var_os("PATH").unwrap_or_default();
    let mut dirs: Vec<PathBuf> = std::env::split_paths(&path).collect();
    dirs.push("/usr/bin".into());
    for name in [
        "chromium",
        "chromium-browser",
        "google-chrome",
        "google-chrome-stable",
    ] {
        for d in &dirs {
            let p = d.join(name);
            if p.is_file() {
                return Some(p);
            }
        }
    }
    None
}

/// Runs Chromium headless on `url` with `extra` flags, killing it after
/// two minutes. Returns its standard output.
fn chromium(bin: &Path, profile: &Path, extra: &[String], url: &str) -> String {
    let mut args: Vec<String> = [
        "--headless",
        "--no-sandbox",
        "--disable-gpu",
        "--no-first-run",
        "--disable-background-networking",
        "--disable-component-update",
        "--disable-sync",
        "--disable-dev-shm-usage",
        "--hide-scrollbars",
        "--force-device-scale-factor=1",
    ]
    .iter()
    .map(|s| s.to_string())
    .collect();
    args.push(format!("--user-data-dir={}", profile.display()));
    args.extend(extra.iter().cloned());
    args.push(url.to_owned());
    let out_path = profile.with_extension("stdout");
    let out_file = fs::File::create(&out_path).unwrap();
    let mut child = Command::new(bin)
        .args(&args)
        .stdin(Stdio::null())
        .stdout(out_file)
        .stderr(Stdio::null())
        .spawn()
        .unwrap_or_else(|e| panic!("cannot start {}: {e}", bin.display()));
    let start = Instant::now();
    loop {
        if let Some(status) = child.try_wait().unwrap() {
            assert!(status.success(), "chromium {extra:?} exited with {status}");
            break;
        }
        if start.elapsed() > Duration::from_secs(120) {
            let _ = child.kill();
            let _ = child.wait();
            panic!("chromium {extra:?} did not finish within 120 s");
        }
        std::thread::sleep(Duration::from_millis(100));
    }
    fs::read_to_string(&out_path).unwrap()
}

/// A copy of the report with a measuring script appended: it writes the
/// laid-out size of every figure's SVG and every table, and the page height,
/// into the document, which `--dump-dom` then prints. The report itself
/// carries no script.
fn probe_copy(report: &Path) -> PathBuf {
    let html = fs::read_to_string(report).unwrap();
    let script = r#"<script>
(function () {
  var out = [];
  document.querySelectorAll('figure.plot').forEach(function (f) {
    var s = f.querySelector('svg');
    var r = s ? s.getBoundingClientRect() : {width: 0, height: 0};
    var st = s ? getComputedStyle(s) : {display: 'none', visibility: 'hidden'};
    out.push('F ' + f.id + ' ' + Math.round(r.width) + ' ' + Math.round(r.height) + ' ' + st.display + ' ' + st.visibility);
  });
  document.querySelectorAll('table.data').forEach(function (t) {
    var r = t.getBoundingClientRect();
    out.push('T ' + t.id + ' ' + Math.round(r.width) + ' ' + Math.round(r.height) + ' ' + t.rows.length);
  });
  out.push('H ' + document.documentElement.scrollHeight);
  var pre = document.createElement('pre');
  pre.id = 'probe';
  pre.textContent = out.join('\n');
  document.body.appendChild(pre);
})();
</script>"#;
    let probed = html.replace("</body>", &format!("{script}\n</body>"));
    let p = report.with_file_name("probe.html");
    fs::write(&p, probed).unwrap();
    p
}

fn file_url(p: &Path) -> String {
    format!("file://{}", p.canonicalize().unwrap().display())
}

#[test]
fn report_opens_in_headless_chromium_with_tables_and_every_figure_visible() {
    let Some(bin) = find_chromium() else {
        let msg = "chromium not found (looked for FLATLOOPS_CHROMIUM, chromium, chromium-browser, google-chrome); \
                   install it with .ci/install-chromium.sh";
        if std::env::var("FLATLOOPS_REQUIRE_CHROMIUM").as_deref() == Ok("1") {
            panic!("{msg}, and FLATLOOPS_REQUIRE_CHROMIUM=1");
        }
        println!("SKIPPED: {msg}");
        eprintln!("SKIPPED: {msg}");
        return;
    };
    let dir = common::full_fixture("browser");
    write_figures(&dir).unwrap();
    let report = write_report(&dir, &ReportOptions::default()).unwrap();
    let res = Results::load(&dir).unwrap();
    let figures: Vec<String> = all_figures(&res, 0).into_iter().map(|f| f.stem).collect();
    let profile = dir.join("chromium-profile");

    // 1. The DOM as the browser parsed it: tables and figures present.
    let dom = chromium(&bin, &profile, &["--dump-dom".into()], &file_url(&report));
    assert!(dom.contains("<table"), "no table in the DOM");
    for id in ["flights", "conditions", "table2", "table3", "compare"] {
        assert!(
            dom.contains(&format!("id=\"table-{id}\"")),
            "table {id} missing from DOM"
        );
    }
    for stem in &figures {
        assert!(
            dom.contains(&format!("id=\"fig-{stem}\"")),
            "figure {stem} missing from DOM"
        );
    }
    assert_eq!(
        dom.matches("<svg").count(),
        figures.len(),
        "inline SVG count"
    );

    // 2. Layout: every figure and table has a real size and is displayed.
    let probe = probe_copy(&report);
    let dom = chromium(&bin, &profile, &["--dump-dom".into()], &file_url(&probe));
    let start = dom
        .find("<pre id=\"probe\">")
        .expect("probe output missing (script did not run)");
    let body = &dom[start + 16..start + dom[start..].find("</pre>").unwrap()];
    let mut seen = 0;
    let mut height = 0u32;
    for line in body.lines() {
        let w: Vec<&str> = line.split_whitespace().collect();
        match w.first() {
            Some(&"F") => {
                let (width, h): (u32, u32) = (w[2].parse().unwrap(), w[3].parse().unwrap());
                assert!(
                    width >= 600 && h >= 300,
                    "figure {} laid out {width}×{h}",
                    w[1]
                );
                assert!(
                    w[4] != "none" && w[5] == "visible",
                    "figure {} hidden: {line}",
                    w[1]
                );
                seen += 1;
            }
            Some(&"T") => {
                let (width, h, rows): (u32, u32, u32) = (
                    w[2].parse().unwrap(),
                    w[3].parse().unwrap(),
                    w[4].parse().unwrap(),
                );
                assert!(width > 100 && h > 20 && rows >= 2, "table {}: {line}", w[1]);
            }
            Some(&"H") => height = w[1].parse().unwrap(),
            _ => {}
        }
    }
    assert_eq!(seen, figures.len(), "figures measured");
    assert!(height > 2000, "page height {height}");

    // 3. A screenshot of the whole page (capped): not blank, and the
    //    curves' colours are painted.
    let shot = dir.join("screenshot.png");
    let h = height.min(16_000);
    let _ = chromium(
        &bin,
        &profile,
        &[
            format!("--screenshot={}", shot.display()),
            format!("--window-size=1280,{h}"),
        ],
        &file_url(&report),
    );
    let (w, ph, rgb) = decode_rgb(&shot);
    assert_eq!((w, ph), (1280, h), "screenshot size");
    let n = (w * ph) as usize;
    let non_white = (0..n)
        .filter(|&i| rgb[3 * i..3 * i + 3].iter().any(|&c| c < 235))
        .count();
    let near =
        |i: usize, c: [u8; 3]| (0..3).all(|k| (rgb[3 * i + k] as i32 - c[k] as i32).abs() < 30);
    let blue = (0..n).filter(|&i| near(i, [31, 119, 180])).count();
    let red = (0..n).filter(|&i| near(i, [214, 39, 40])).count();
    assert!(
        non_white > n / 50,
        "screenshot nearly blank: {non_white} of {n} pixels not white"
    );
    assert!(
        blue > 5_000 && red > 5_000,
        "curves not painted: {blue} blue, {red} red pixels"
    );
    println!(
        "chromium: {} figures, page {height} px, {non_white} ink pixels, {blue} blue, {red} red",
        seen
    );
    if std::env::var_os("FLATLOOPS_REPORT_KEEP").is_none() {
        fs::remove_dir_all(&dir).unwrap();
    } else {
        println!("kept {}", dir.display());
    }
}

/// Decodes a PNG screenshot into 8-bit RGB.
fn decode_rgb(p: &Path) -> (u32, u32, Vec<u8>) {
    let dec =
        png::Decoder::new(fs::File::open(p).unwrap_or_else(|e| panic!("{}: {e}", p.display())));
    let mut reader = dec.read_info().unwrap();
    let mut buf = vec![0; reader.output_buffer_size()];
    let info = reader.next_frame(&mut buf).unwrap();
    let (w, h) = (info.width, info.height);
    let ch = match info.color_type {
        png::ColorType::Rgb => 3,
        png::ColorType::Rgba => 4,
        other => panic!("unexpected screenshot colour type {other:?}"),
    };
    assert_eq!(info.bit_depth, png::BitDepth::Eight);
    let rgb = buf[..info.buffer_size()]
        .chunks(ch)
        .flat_map(|px| [px[0], px[1], px[2]])
        .collect();
    (w, h, rgb)
}
