//! The `flatloops` binary against hostile surroundings: special files where
//! outputs go, a closed stdout, resumes with changed inputs, concurrent
//! sweeps, long names and stale temporaries. Each case ran against the
//! binary as a process, on temporary folders.

mod common;

use common::*;
use std::path::{Path, PathBuf};
use std::process::{Command, ExitStatus, Output, Stdio};
use std::time::{Duration, Instant};

/// Edits that are refused, and what the message says.
const CASES: &str = include_str!("cases/robust.toml");

fn scenario() -> String {
    test1_short()
}

/// The short scenario with the flight named `name`.
fn scenario_named(name: &str) -> String {
    scenario().replace("name = \"test1\"", &format!("name = \"{name}\""))
}

/// A fresh folder `name` holding the short scenario as `s.toml` and the
/// output folder `out` with its `flights` folder: (folder, file, output).
fn scenario_and_out(name: &str) -> (Scratch, PathBuf, PathBuf) {
    let d = tmp(name);
    let file = write_in(&d, "s.toml", scenario());
    let out = d.join("out");
    std::fs::create_dir_all(out.join("flights")).unwrap();
    (d, file, out)
}

/// `flatloops run FILE --no-report --out OUT`, run (at most 120 s).
fn run_no_report(file: &Path, out: &Path) -> Output {
    output_within(
        bin()
            .arg("run")
            .arg(file)
            .arg("--no-report")
            .arg("--out")
            .arg(out),
        120,
    )
}

const RESULT_LINE: &str =
    "{\"index\":0,\"seed\":1,\"params\":{},\"status\":\"ok\",\"metrics\":{}}\n";

// ---- 3: special files are never replaced --------------------------------

#[test]
fn merge_into_a_fifo_or_a_link_to_one_exits_2_and_leaves_it() {
    let d = tmp("merge-fifo");
    let input = write_in(&d, "in.jsonl", RESULT_LINE);
    let fifo = d.join("pipe");
    mkfifo(&fifo);
    let link = d.join("link");
    std::os::unix::fs::symlink(&fifo, &link).unwrap();
    for target in [&fifo, &link] {
        let o = output_within(bin().arg("merge").arg(target).arg(&input), 30);
        let err = stderr(&o);
        assert_eq!(o.status.code(), Some(2), "{}: {err}", target.display());
        assert!(err.contains("not a regular file"), "{err}");
    }
    assert!(is_fifo(&fifo), "the FIFO must still be there");
    assert!(std::fs::symlink_metadata(&link)
        .unwrap()
        .file_type()
        .is_symlink());
    let mut names: Vec<_> = std::fs::read_dir(&d)
        .unwrap()
        .map(|e| e.unwrap().file_name().into_string().unwrap())
        .collect();
    names.sort();
    assert_eq!(names, ["in.jsonl", "link", "pipe"], "nothing else written");
}

#[test]
fn run_with_a_fifo_where_an_output_goes_exits_2_before_flying() {
    let (_d, file, out) = scenario_and_out("run-fifo");
    let fifo = out.join("flights").join("test1.csv");
    mkfifo(&fifo);
    let o = output_within(bin().arg("run").arg(&file).arg("--out").arg(&out), 60);
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(
        err.contains("test1.csv") && err.contains("not a regular file"),
        "{err}"
    );
    assert!(is_fifo(&fifo));
    assert_eq!(std::fs::read_dir(out.join("flights")).unwrap().count(), 1);
    assert_eq!(
        std::fs::read_dir(&out).unwrap().count(),
        1,
        "nothing written"
    );
}

#[test]
fn compare_with_a_folder_where_its_table_goes_exits_2_before_flying() {
    let d = tmp("compare-dir");
    let out = d.join("out");
    std::fs::create_dir_all(out.join("compare.csv").join("inside")).unwrap();
    let o = output_within(
        bin().args(["compare", "--no-report", "--out"]).arg(&out),
        60,
    );
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(
        err.contains("compare.csv") && err.contains("not a regular file"),
        "{err}"
    );
    assert_eq!(
        std::fs::read_dir(&out).unwrap().count(),
        1,
        "nothing written"
    );
}

// ---- 4: a closed stdout loses nothing -----------------------------------

/// Runs `args` with stdout a pipe whose reading end is closed at once.
fn with_closed_stdout(args: &[&std::ffi::OsStr]) -> (ExitStatus, String) {
    let mut child = bin()
        .args(args)
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    drop(child.stdout.take());
    let mut err = child.stderr.take().unwrap();
    let reader = std::thread::spawn(move || {
        let mut s = String::new();
        std::io::Read::read_to_string(&mut err, &mut s).unwrap();
        s
    });
    let status = wait_for(child, 600);
    (status, reader.join().unwrap())
}

/// Runs `args` then `--out out` with a closed stdout: it exits 0, does not
/// panic, and writes each of `files` into `out`. The stderr, for more checks.
fn assert_closed_stdout_writes(args: &[&std::ffi::OsStr], out: &Path, files: &[&str]) -> String {
    let mut args = args.to_vec();
    args.extend(["--out".as_ref(), out.as_os_str()]);
    let (status, err) = with_closed_stdout(&args);
    assert_eq!(status.code(), Some(0), "{err}");
    assert!(!err.contains("panicked"), "{err}");
    for f in files {
        assert!(out.join(f).is_file(), "{f} missing; stderr: {err}");
    }
    err
}

/// `reproduce`, `compare` and `run` each with a closed stdout: every file
/// written, exit 0.
#[test]
fn commands_with_a_closed_stdout_write_everything_and_exit_0() {
    let d = tmp("epipe");
    let file = write_in(&d, "s.toml", scenario());
    let reproduce = ["table2.csv", "table3.csv", "table3.md", "report.html"];
    let commands: [(&[&std::ffi::OsStr], &[&str]); 3] = [
        (&["reproduce".as_ref()], &reproduce),
        (
            &["compare".as_ref()],
            &["compare.csv", "compare.md", "report.html"],
        ),
        (&["run".as_ref(), file.as_os_str()], &["report.html"]),
    ];
    for (args, files) in commands {
        assert_closed_stdout_writes(args, &d.join(args[0]), files);
    }
    let out = d.join("reproduce");
    assert_eq!(std::fs::read_dir(out.join("flights")).unwrap().count(), 30);
    assert!(std::fs::read_dir(out.join("figures")).unwrap().count() > 0);
}

// ---- 2: a resume with changed inputs is refused -------------------------

#[test]
fn a_resume_with_another_base_file_or_changed_contents_is_refused() {
    let d = tmp("resume-inputs");
    let spec = write_in(&d, "s.toml", SMALL);
    let base = write_in(&d, "base.toml", compare_text());
    let out = d.join("out");
    let results = out.join("results.jsonl");
    let sweep = |out: &Path| output_within(&mut sweep_cmd::<&str>(&spec, out, &[]), 300);
    // The built-in base file but for the drag model.
    let position_drag =
        || compare_text().replace("drag_model = \"velocity\"", "drag_model = \"position\"");

    let o = sweep(&out);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let before = std::fs::read(&results).unwrap();

    // Another base file than the first invocation's (the built-in one).
    let other = write_in(&d, "other.toml", position_drag());
    refused(&sweep_with_base(&spec, &out, &other), &["--compare"]);
    assert_eq!(
        std::fs::read(&results).unwrap(),
        before,
        "results untouched"
    );

    // Started with a base file whose contents then change.
    let out2 = d.join("out2");
    let o = sweep_with_base(&spec, &out2, &base);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let before2 = std::fs::read(out2.join("results.jsonl")).unwrap();
    std::fs::write(&base, position_drag()).unwrap();
    refused(
        &sweep_with_base(&spec, &out2, &base),
        &["--compare", "base.toml"],
    );
    assert_eq!(std::fs::read(out2.join("results.jsonl")).unwrap(), before2);

    // A spec whose runs keep their parameters but not their result.
    std::fs::write(&spec, SMALL.replace("duration = 1.0", "duration = 1.5")).unwrap();
    refused(&sweep(&out), &["sweep spec"]);
    assert_eq!(std::fs::read(&results).unwrap(), before);

    // The same inputs resume (nothing left to fly), and so does a copy of
    // the built-in base file: the same contents give the same results.
    std::fs::write(&spec, SMALL).unwrap();
    let o = sweep(&out);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    std::fs::write(&base, compare_text()).unwrap();
    let o = sweep_with_base(&spec, &out, &base);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    assert_eq!(std::fs::read(&results).unwrap(), before);
}

// ---- 9: one sweep per output folder at a time ---------------------------

#[test]
fn a_second_sweep_on_the_same_out_is_refused_while_the_first_runs() {
    let d = tmp("lock");
    // Twelve one-minute flights, flown one at a time.
    let long = r#"
seed = 3
[fixed]
duration = 60.0
[grid.parameters]
controller = ["flatness", "pid"]
ky = [0.0, 10.0, 20.0, 30.0, 40.0, 50.0]
"#;
    let spec = write_in(&d, "s.toml", long);
    let out = d.join("out");
    let results = out.join("results.jsonl");
    let mut first = sweep_cmd(&spec, &out, &["--threads", "1"])
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let end = Instant::now() + Duration::from_secs(120);
    while !results.exists() {
        assert!(Instant::now() < end, "the first sweep never started");
        std::thread::sleep(Duration::from_millis(10));
    }
    let running = first.try_wait().unwrap().is_none();
    let o = output_within(&mut sweep_cmd::<&str>(&spec, &out, &[]), 300);
    let status = wait_for(first, 600);
    assert!(
        running,
        "the first sweep ended before the second started: the test spec is too small"
    );
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(
        err.contains("in use") && err.contains("results.jsonl"),
        "{err}"
    );
    assert!(status.success());
    let text = std::fs::read_to_string(&results).unwrap();
    assert_eq!(text.lines().count(), 12, "each run once");
}

// ---- 6: name lengths are checked up front -------------------------------

#[test]
fn a_name_too_long_for_its_longest_file_exits_2_before_flying() {
    let d = tmp("long-name");
    for len in [241, 245, 255, 300] {
        let (o, out) = run_text(&d, &scenario_named(&"n".repeat(len)));
        let err = stderr(&o);
        assert_eq!(o.status.code(), Some(2), "{len}: {err}");
        assert!(err.contains("name") && err.contains("255"), "{err}");
        assert!(!out.exists(), "{len}: nothing may be written");
    }
}

#[test]
fn the_longest_name_allowed_writes_every_file() {
    // The longest file written for a flight is figures/<name>_states_7_12.svg.
    let name = "n".repeat(255 - "_states_7_12.svg".len());
    let d = tmp("longest-name");
    let (o, out) = run_text(&d, &scenario_named(&name));
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    assert!(out.join("flights").join(format!("{name}.csv")).is_file());
    assert!(out
        .join("figures")
        .join(format!("{name}_states_7_12.svg"))
        .is_file());
    assert!(out.join("report.html").is_file());
}

// ---- 8: stale temporaries are swept -------------------------------------

fn dead_pid() -> u32 {
    let mut c = Command::new("true").spawn().unwrap();
    let id = c.id();
    c.wait().unwrap();
    id
}

#[test]
fn stale_temporaries_of_dead_processes_are_swept_on_the_next_start() {
    let (_d, file, out) = scenario_and_out("stale");
    let dead = dead_pid();
    let stale = [
        out.join(format!(".flatloops-{dead}-0.tmp")),
        out.join("flights").join(format!(".test1.csv.tmp-{dead}-7")),
        out.join(format!(".table3.csv.tmp-{dead}-2")),
    ];
    let alive = out.join(format!(".flatloops-{}-0.tmp", std::process::id()));
    let other = out.join(".notes.tmp");
    for p in stale.iter().chain([&alive, &other]) {
        std::fs::write(p, "x").unwrap();
    }
    let o = run_no_report(&file, &out);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    for p in &stale {
        assert!(!p.exists(), "{} should be swept", p.display());
    }
    assert!(alive.exists(), "a live process's temporary is left alone");
    assert!(other.exists(), "files not of this tool are left alone");
}

// ---- 1: a flight through theta = +-90 deg stops as singular -------------

fn paper_form_through_the_singularity(rates: &str) -> Output {
    let d = tmp(&format!("singular-{}", rates.len()));
    let text = scenario()
        .replace(
            "position = [0.05, -0.04, 0.0] # m",
            &format!("position = [0.05, -0.04, 0.0]\nattitude = [0.0, 3.0, 0.0]\nrates = {rates}"),
        )
        .replace(
            "k1 = [2.0, 2.0, 2.0, 2.0, 2.0, 2.0]",
            "k1 = [2.0, 2.0, 2.0, 2.0, 10.0, 2.0]",
        )
        .replace(
            "k2 = [2.0, 2.0, 2.0, 2.0, 2.0, 2.0]",
            "k2 = [2.0, 2.0, 2.0, 2.0, 10.0, 2.0]",
        );
    let file = write_in(&d, "s.toml", text);
    run_no_report(&file, &d.join("out"))
}

fn stop_angle(err: &str) -> f64 {
    // The message names the pitch at the stop: "... theta = <value> ...".
    let at = err
        .find("theta = ")
        .unwrap_or_else(|| panic!("no theta in {err}"))
        + 8;
    err[at..]
        .split(|c: char| !(c.is_ascii_digit() || c == '.' || c == '-' || c == 'e'))
        .next()
        .unwrap()
        .parse()
        .unwrap_or_else(|_| panic!("no angle in {err}"))
}

#[test]
fn a_pitch_passing_90_degrees_between_evaluations_stops_as_singular() {
    for rates in ["[0.0, 0.0, 0.0]", "[0.0, 50.0, 0.0]"] {
        let o = paper_form_through_the_singularity(rates);
        let err = stderr(&o);
        assert_eq!(o.status.code(), Some(1), "rates {rates}: {err}");
        assert!(err.contains("singular") && err.contains("t = "), "{err}");
        let theta = stop_angle(&err);
        // Stopped at the first crossing reachable from 3.0 (pi/2 or
        // 3 pi/2), and no further past it than a step's turn.
        let half_pi = std::f64::consts::FRAC_PI_2;
        let near = [half_pi, 3.0 * half_pi]
            .iter()
            .any(|c| (theta - c).abs() < 0.1);
        assert!(near, "rates {rates}: stopped at theta = {theta}: {err}");
    }
}

/// A 256 KiB tmpfs at `dir`, or `None` (with the reason printed) where this
/// machine does not allow mounting one.
struct SmallDisk(PathBuf);

impl SmallDisk {
    fn mount(dir: &Path) -> Option<SmallDisk> {
        std::fs::create_dir_all(dir).unwrap();
        match Command::new("mount")
            .args(["-t", "tmpfs", "-o", "size=256k", "tmpfs"])
            .arg(dir)
            .output()
        {
            Ok(o) if o.status.success() => Some(SmallDisk(dir.to_path_buf())),
            Ok(o) => {
                println!("skipped: cannot mount a tmpfs: {}", stderr(&o).trim());
                None
            }
            Err(e) => {
                println!("skipped: cannot run mount: {e}");
                None
            }
        }
    }
}

impl Drop for SmallDisk {
    fn drop(&mut self) {
        let _ = Command::new("umount").arg(&self.0).status();
    }
}

#[test]
fn writes_that_fail_on_a_full_disk_leave_no_temporaries() {
    let d = tmp("full-disk");
    let Some(disk) = SmallDisk::mount(&d.join("disk")) else {
        return;
    };
    // More than the disk holds.
    let input = d.join("in.jsonl");
    let mut text = String::new();
    for i in 0..10_000 {
        text.push_str(&format!(
            "{{\"index\":{i},\"seed\":1,\"params\":{{}},\"status\":\"ok\",\"metrics\":{{}}}}\n"
        ));
    }
    std::fs::write(&input, text).unwrap();
    let target = disk.0.join("merged.jsonl");
    for _ in 0..2 {
        let o = output_within(bin().arg("merge").arg(&target).arg(&input), 60);
        assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
        let left: Vec<_> = std::fs::read_dir(&disk.0)
            .unwrap()
            .map(|e| e.unwrap().file_name())
            .collect();
        assert!(left.is_empty(), "left behind: {left:?}");
    }
    // A flight's files on the full disk: a 20 s series does not fit.
    let file = write_in(
        &d,
        "s.toml",
        scenario().replace("duration = 2.0", "duration = 20.0"),
    );
    let out = disk.0.join("out");
    let o = run_no_report(&file, &out);
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(1), "{err}");
    // 12: the message names the file that could not be written.
    assert!(
        err.contains(&format!("{}", out.join("flights").join("test1.").display())),
        "{err}"
    );
    let left: Vec<_> = std::fs::read_dir(out.join("flights"))
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .filter(|n| n.to_string_lossy().starts_with('.'))
        .collect();
    assert!(left.is_empty(), "left behind: {left:?}");
    drop(disk);
}

// ---- 11: unknown fields are errors, in [limits] too ----------------------

#[test]
fn a_typo_in_limits_exits_2_naming_the_field_and_the_metrics() {
    let d = tmp("limits-typo");
    let typo = SMALL.replace("max_tilt = 50.0", "max_tlit = 50.0");
    let spec = write_in(&d, "s.toml", typo);
    let out = d.join("out");
    let o = output_within(&mut sweep_cmd::<&str>(&spec, &out, &[]), 120);
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(
        err.contains("limits.max_tlit") && err.contains("max_tilt"),
        "{err}"
    );
    assert!(!out.exists(), "nothing may be written");
}

// ---- 13: exit statuses --------------------------------------------------

#[test]
fn out_under_a_regular_file_exits_2_before_flying() {
    assert_out_refused(
        "out-under-file",
        &scenario(),
        |taken| taken.join("sub").join("out"),
        &["--out", "taken"],
    );
}

#[test]
fn report_on_a_folder_without_results_exits_2() {
    let d = tmp("report-empty");
    let o = output_within(bin().arg("report").arg(&d), 60);
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert_eq!(std::fs::read_dir(&d).unwrap().count(), 0, "nothing written");
}

#[test]
fn an_input_that_is_not_a_regular_file_exits_2_without_reading_it() {
    let d = tmp("input-special");
    let fifo = d.join("spec.toml");
    mkfifo(&fifo);
    let paper = d.join("paper");
    std::fs::create_dir_all(&paper).unwrap();
    mkfifo(&paper.join("reproduce.toml"));
    let out = d.join("out");
    for args in [
        vec!["run".as_ref(), fifo.as_os_str()],
        vec!["compare".as_ref(), fifo.as_os_str()],
        vec!["sweep".as_ref(), fifo.as_os_str()],
        vec![
            "reproduce".as_ref(),
            "--scenarios".as_ref(),
            paper.as_os_str(),
        ],
    ] {
        let o = output_within(bin().args(&args).arg("--out").arg(&out), 20);
        let err = stderr(&o);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
        assert!(err.contains("not a regular file"), "{args:?}: {err}");
        assert!(!out.exists(), "nothing written");
    }
}

// ---- 5: no inf in any output; inputs bounded at validation ---------------

/// One hover of 0.5 s by the flatness controller, with `extra` lines
/// at the top and `disturbance` lines in its one disturbance.
fn hover_spec(extra: &str, disturbance: &str) -> String {
    format!(
        "vehicle = \"paper\"\ndrag_model = \"velocity\"\ncontrollers = [\"flatness\"]\n\
         duration = 0.5\n{extra}\n[[flights]]\nname = \"hover\"\n\
         path = {{ kind = \"hover\", position = [0.0, 0.0, 1.0] }}\n\
         [[disturbances]]\nname = \"d\"\n{disturbance}\n"
    )
}

#[test]
fn huge_sensor_biases_and_winds_exit_2_naming_the_file_the_field_and_the_range() {
    let d = tmp("huge-inputs");
    let compare = |spec: &Path, out: &Path| compare_no_report(spec, out, &[]);
    let base = hover_spec("", "");
    let file = (&*d, "spec.toml");
    let errs = assert_edits_refused(CASES, "huge_inputs", &base, file, &["spec.toml"], compare);
    assert_eq!(errs.len(), 6);
    for err in errs {
        assert!(!err.contains("00000000000"), "a number in full: {err}");
    }
}

#[test]
fn huge_initial_errors_and_mismatches_of_a_scenario_exit_2() {
    let d = tmp("huge-scenario");
    let mut text = scenario();
    if !text.contains("[initial_error]") {
        text = text.replace("[gains]", "[initial_error]\n[gains]");
    }
    let errs = assert_edits_refused(CASES, "huge_scenario", &text, (&d, "s.toml"), &[], run_file);
    assert_eq!(errs.len(), 2);
    for err in errs {
        assert!(err.contains("e30"), "exponent form: {err}");
    }
}

// ---- 7: the plant after [mismatch] is checked ----------------------------

#[test]
fn a_plant_made_invalid_by_its_mismatch_exits_2_naming_the_field_and_the_mismatch() {
    let d = tmp("plant-mismatch");
    let text = scenario().replace("[gains]", "[mismatch]\nmass = 100.0\n[gains]");
    let text = text.replacen("[vehicle]", "[vehicle]\nmass = 9000.0", 1);
    let (o, out) = run_text(&d, &text);
    refused(
        &o,
        &[
            "vehicle.mass",
            "mismatch.mass = 100",
            "plant's mass = 18000",
        ],
    );
    assert!(!out.exists());
    // The issue's case: 1e308 kg is refused before any mismatch, shown short.
    let text = text.replace("mass = 9000.0", "mass = 1e308");
    let (o, _) = run_text(&d, &text);
    let err = refused(&o, &["vehicle.mass", "1e308"]);
    assert!(!err.contains("000000"), "{err}");
}

// ---- 10: a sweep of 1e9 runs is walked, not listed ------------------------

fn rss_mib(pid: u32) -> Option<u64> {
    let status = std::fs::read_to_string(format!("/proc/{pid}/status")).ok()?;
    let line = status.lines().find(|l| l.starts_with("VmRSS:"))?;
    let kib: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kib / 1024)
}

#[test]
fn a_sweep_of_a_billion_runs_starts_flying_without_listing_them() {
    let d = tmp("billion");
    let spec = d.join("spec.toml");
    let values: Vec<String> = (0..1000).map(|i| format!("{}.0", i % 50)).collect();
    let values = values.join(", ");
    std::fs::write(
        &spec,
        format!(
            "seed = 1\n[fixed]\nduration = 0.01\n[grid.parameters]\n\
             mass = [{values}]\nixx = [{values}]\niyy = [{values}]\n"
        ),
    )
    .unwrap();
    let out = d.join("out");
    let mut child = sweep_cmd(&spec, &out, &["--threads", "1"])
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let results = out.join("results.jsonl");
    let end = Instant::now() + Duration::from_secs(120);
    let mut peak = 0;
    let started = loop {
        if let Some(mib) = rss_mib(child.id()) {
            peak = peak.max(mib);
        }
        let lines = std::fs::read_to_string(&results).map_or(0, |t| t.lines().count());
        if lines >= 3 {
            break true;
        }
        if child.try_wait().unwrap().is_some() || Instant::now() > end {
            break false;
        }
        std::thread::sleep(Duration::from_millis(20));
    };
    // Ends the child we started, by its id.
    let _ = Command::new("kill").arg(child.id().to_string()).status();
    let _ = child.wait();
    assert!(started, "the sweep did not start flying");
    assert!(peak < 1024, "{peak} MiB resident: the runs were listed");
}

// ---- 12: messages --------------------------------------------------------

#[test]
fn messages_say_missing_text_and_flag_for_what_they_are() {
    let d = tmp("messages");
    // A parameter with neither a value nor a preset is missing, not "none".
    let text = scenario().replace("preset = \"paper\"", "mass = 40.0");
    let (o, _) = run_text(&d, &text);
    let err = refused(&o, &["vehicle.gravity", "missing", "preset"]);
    assert!(!err.contains("none"), "{err}");
    // Text where a number goes is a type problem.
    let spec = write_in(
        &d,
        "sweep.toml",
        "seed = 1\n[fixed]\nduration = 0.1\n[grid.parameters]\nmass = [\"10\"]\n",
    );
    let o = output_within(&mut sweep_cmd::<&str>(&spec, &d.join("o1"), &[]), 60);
    refused(&o, &["`mass`", "\"10\"", "text, not a number"]);
    // --shard is a flag.
    std::fs::write(
        &spec,
        "seed = 1\n[fixed]\nduration = 0.1\n[grid.parameters]\nmass = [10.0]\n",
    )
    .unwrap();
    for shard in ["0/3", "4/3", "x"] {
        let o = output_within(
            &mut sweep_cmd(&spec, &d.join("o2"), &["--shard", shard]),
            60,
        );
        let err = refused(&o, &["--shard", "K/N"]);
        assert!(!err.contains("sweep spec"), "{err}");
    }
    assert!(!d.join("o1").exists() && !d.join("o2").exists());
}

#[test]
fn compare_names_the_stopped_flights_time_and_state() {
    let d = tmp("compare-stop");
    let spec = hover_spec("", "").replace(
        "path = { kind = \"hover\", position = [0.0, 0.0, 1.0] }",
        "path = { kind = \"helix\", center = [0.0, 0.0], semi_axes = [1e5, 1e5], \
         period = 0.01, phase = 0.0, climb_rate = 0.0, start_height = 1.0 }",
    );
    let (o, out) = compare_in(&d, &spec, &[]);
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(
        err.contains("`hover`") && err.contains("t = ") && err.contains("state"),
        "{err}"
    );
    let csv = std::fs::read_to_string(out.join("compare.csv")).unwrap();
    for bad in ["inf", "NaN"] {
        assert!(!csv.contains(bad), "{csv}");
    }
}

// ---- 13: a sweep in which nothing finished --------------------------------

#[test]
fn a_sweep_whose_runs_all_diverge_says_so_and_exits_1() {
    let d = tmp("all-diverge");
    let base = write_in(
        &d,
        "base.toml",
        hover_spec("", "").replace(
            "path = { kind = \"hover\", position = [0.0, 0.0, 1.0] }",
            "path = { kind = \"helix\", center = [0.0, 0.0], semi_axes = [1e5, 1e5], \
             period = 0.01, phase = 0.0, climb_rate = 0.0, start_height = 1.0 }",
        ),
    );
    let spec = write_in(
        &d,
        "spec.toml",
        "seed = 1\n[fixed]\nduration = 0.2\n[grid.parameters]\nmass = [0.0, 10.0]\n",
    );
    let out = d.join("out");
    let o = output_within(
        &mut sweep_cmd(&spec, &out, &["--compare".as_ref(), base.as_os_str()]),
        120,
    );
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(
        err.contains("No run finished: 2 of 2 runs diverged"),
        "{err}"
    );
    let summary = std::fs::read_to_string(out.join("summary.md")).unwrap();
    assert!(summary.contains("No run finished"), "{summary}");
    for line in lines(&out.join("results.jsonl")) {
        let message = line["message"].as_str().unwrap();
        assert!(message.contains("state"), "{message}");
    }
}

// ---- merge creates the folder of its output -------------------------------

#[test]
fn merge_creates_the_folder_of_its_output() {
    let d = tmp("merge-folder");
    let input = write_in(&d, "in.jsonl", RESULT_LINE);
    let target = d.join("new").join("deeper").join("merged.jsonl");
    let o = output_within(bin().arg("merge").arg(&target).arg(&input), 30);
    ok(&o);
    assert_eq!(std::fs::read_to_string(&target).unwrap(), RESULT_LINE);
}

// ---- random bytes at process level ---------------------------------------

/// Three files of seeded random bytes (xorshift64), each fed to `run`,
/// `compare`, `sweep` and `merge`: 12 cases, each exit 2 with a message and
/// nothing written (the bulk of such cases runs in-process, in
/// `crates/flatloops-experiments/tests/parsers_prop.rs`).
#[test]
fn random_bytes_given_to_any_command_exit_2_and_write_nothing() {
    let d = tmp("random-bytes");
    let mut x: u64 = 0x9e37_79b9_7f4a_7c15;
    for case in 0..3 {
        let bytes: Vec<u8> = (0..200 + 100 * case)
            .map(|_| {
                x ^= x << 13;
                x ^= x >> 7;
                x ^= x << 17;
                (x >> 56) as u8
            })
            .collect();
        let file = write_in(&d, format!("junk{case}"), &bytes);
        let out = d.join("out");
        for args in [
            vec![
                "run".as_ref(),
                file.as_os_str(),
                "--out".as_ref(),
                out.as_os_str(),
            ],
            vec![
                "compare".as_ref(),
                file.as_os_str(),
                "--out".as_ref(),
                out.as_os_str(),
            ],
            vec![
                "sweep".as_ref(),
                file.as_os_str(),
                "--out".as_ref(),
                out.as_os_str(),
            ],
            vec![
                "merge".as_ref(),
                out.join("m.jsonl").as_os_str(),
                file.as_os_str(),
            ],
        ] {
            let o = output_within(bin().args(&args), 60);
            let err = refused(&o, &[&file.display().to_string()]);
            assert!(!out.exists(), "{args:?} wrote something: {err}");
        }
    }
}
