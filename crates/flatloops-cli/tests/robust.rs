//! The `flatloops` binary against hostile surroundings: special files where
//! outputs go, a closed stdout, resumes with changed inputs, concurrent
//! sweeps, long names and stale temporaries. Each case ran against the
//! binary as a process, on temporary folders.

use std::path::{Path, PathBuf};
use std::process::{Child, Command, ExitStatus, Output, Stdio};
use std::time::{Duration, Instant};

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_flatloops"))
}

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("flatloops-robust-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// Waits for `child` at most `secs`; kills it and fails the test after that
/// (a writer that opened a FIFO would block forever).
fn wait_for(mut child: Child, secs: u64) -> ExitStatus {
    let end = Instant::now() + Duration::from_secs(secs);
    loop {
        if let Some(s) = child.try_wait().unwrap() {
            return s;
        }
        if Instant::now() > end {
            let _ = child.kill();
            let _ = child.wait();
            panic!("the command did not finish within {secs} s");
        }
        std::thread::sleep(Duration::from_millis(20));
    }
}

fn output_within(cmd: &mut Command, secs: u64) -> Output {
    let child = cmd
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let id = child.id();
    let waiter = std::thread::spawn(move || child.wait_with_output().unwrap());
    let end = Instant::now() + Duration::from_secs(secs);
    while !waiter.is_finished() {
        if Instant::now() > end {
            // Ends the child we started, by its id.
            let _ = Command::new("kill").arg("-9").arg(id.to_string()).status();
            let _ = waiter.join();
            panic!("the command did not finish within {secs} s");
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    waiter.join().unwrap()
}

fn mkfifo(path: &Path) {
    let s = Command::new("mkfifo").arg(path).status().unwrap();
    assert!(s.success(), "mkfifo {}", path.display());
}

fn is_fifo(path: &Path) -> bool {
    use std::os::unix::fs::FileTypeExt;
    std::fs::symlink_metadata(path)
        .map(|m| m.file_type().is_fifo())
        .unwrap_or(false)
}

fn scenario() -> String {
    std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../scenarios/paper/test1.toml"
    ))
    .unwrap()
    .replace("duration = 40.0", "duration = 2.0")
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

const RESULT_LINE: &str =
    "{\"index\":0,\"seed\":1,\"params\":{},\"status\":\"ok\",\"metrics\":{}}\n";

// ---- 3: special files are never replaced --------------------------------

#[test]
fn merge_into_a_fifo_or_a_link_to_one_exits_2_and_leaves_it() {
    let d = tmp("merge-fifo");
    let input = d.join("in.jsonl");
    std::fs::write(&input, RESULT_LINE).unwrap();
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
    let d = tmp("run-fifo");
    let file = d.join("s.toml");
    std::fs::write(&file, scenario()).unwrap();
    let out = d.join("out");
    std::fs::create_dir_all(out.join("flights")).unwrap();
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

#[test]
fn reproduce_with_a_closed_stdout_writes_everything_and_exits_0() {
    let d = tmp("reproduce-epipe");
    let out = d.join("out");
    let (status, err) =
        with_closed_stdout(&["reproduce".as_ref(), "--out".as_ref(), out.as_os_str()]);
    assert_eq!(status.code(), Some(0), "{err}");
    assert!(!err.contains("panicked"), "{err}");
    for f in ["table2.csv", "table3.csv", "table3.md", "report.html"] {
        assert!(out.join(f).is_file(), "{f} missing; stderr: {err}");
    }
    assert_eq!(std::fs::read_dir(out.join("flights")).unwrap().count(), 30);
    assert!(std::fs::read_dir(out.join("figures")).unwrap().count() > 0);
}

#[test]
fn compare_and_run_with_a_closed_stdout_write_everything_and_exit_0() {
    let d = tmp("compare-epipe");
    let out = d.join("out");
    let (status, err) =
        with_closed_stdout(&["compare".as_ref(), "--out".as_ref(), out.as_os_str()]);
    assert_eq!(status.code(), Some(0), "{err}");
    assert!(!err.contains("panicked"), "{err}");
    for f in ["compare.csv", "compare.md", "report.html"] {
        assert!(out.join(f).is_file(), "{f} missing; stderr: {err}");
    }
    let file = d.join("s.toml");
    std::fs::write(&file, scenario()).unwrap();
    let out = d.join("run");
    let (status, err) = with_closed_stdout(&[
        "run".as_ref(),
        file.as_os_str(),
        "--out".as_ref(),
        out.as_os_str(),
    ]);
    assert_eq!(status.code(), Some(0), "{err}");
    assert!(out.join("report.html").is_file(), "{err}");
}

// ---- 2: a resume with changed inputs is refused -------------------------

/// Four one-second flights.
const SMALL: &str = r#"
seed = 11
[fixed]
duration = 1.0
[grid.parameters]
controller = ["flatness", "pid"]
ky = [0.0, 40.0]
[limits]
max_tilt = 50.0
"#;

fn base_text() -> String {
    std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../scenarios/compare.toml"
    ))
    .unwrap()
}

fn sweep_cmd(spec: &Path, out: &Path, extra: &[&std::ffi::OsStr]) -> Command {
    let mut c = bin();
    c.arg("sweep").arg(spec).arg("--out").arg(out).args(extra);
    c
}

#[test]
fn a_resume_with_another_base_file_or_changed_contents_is_refused() {
    let d = tmp("resume-inputs");
    let spec = d.join("s.toml");
    std::fs::write(&spec, SMALL).unwrap();
    let base = d.join("base.toml");
    std::fs::write(&base, base_text()).unwrap();
    let out = d.join("out");
    let results = out.join("results.jsonl");

    let o = output_within(&mut sweep_cmd(&spec, &out, &[]), 300);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let before = std::fs::read(&results).unwrap();

    // Another base file than the first invocation's (the built-in one): the
    // same but for the drag model.
    let other = d.join("other.toml");
    std::fs::write(
        &other,
        base_text().replace("drag_model = \"velocity\"", "drag_model = \"position\""),
    )
    .unwrap();
    let o = output_within(
        &mut sweep_cmd(&spec, &out, &["--compare".as_ref(), other.as_os_str()]),
        300,
    );
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains("--compare"), "{err}");
    assert_eq!(
        std::fs::read(&results).unwrap(),
        before,
        "results untouched"
    );

    // Started with a base file whose contents then change.
    let out2 = d.join("out2");
    let o = output_within(
        &mut sweep_cmd(&spec, &out2, &["--compare".as_ref(), base.as_os_str()]),
        300,
    );
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let before2 = std::fs::read(out2.join("results.jsonl")).unwrap();
    std::fs::write(
        &base,
        base_text().replace("drag_model = \"velocity\"", "drag_model = \"position\""),
    )
    .unwrap();
    let o = output_within(
        &mut sweep_cmd(&spec, &out2, &["--compare".as_ref(), base.as_os_str()]),
        300,
    );
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(
        err.contains("--compare") && err.contains("base.toml"),
        "{err}"
    );
    assert_eq!(std::fs::read(out2.join("results.jsonl")).unwrap(), before2);

    // A spec whose runs keep their parameters but not their result.
    std::fs::write(&spec, SMALL.replace("duration = 1.0", "duration = 1.5")).unwrap();
    let o = output_within(&mut sweep_cmd(&spec, &out, &[]), 300);
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains("sweep spec"), "{err}");
    assert_eq!(std::fs::read(&results).unwrap(), before);

    // The same inputs resume (nothing left to fly), and so does a copy of
    // the built-in base file: the same contents give the same results.
    std::fs::write(&spec, SMALL).unwrap();
    let o = output_within(&mut sweep_cmd(&spec, &out, &[]), 300);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    std::fs::write(&base, base_text()).unwrap();
    let o = output_within(
        &mut sweep_cmd(&spec, &out, &["--compare".as_ref(), base.as_os_str()]),
        300,
    );
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    assert_eq!(std::fs::read(&results).unwrap(), before);
}

// ---- 9: one sweep per output folder at a time ---------------------------

#[test]
fn a_second_sweep_on_the_same_out_is_refused_while_the_first_runs() {
    let d = tmp("lock");
    let spec = d.join("s.toml");
    std::fs::write(
        &spec,
        r#"
seed = 3
[fixed]
duration = 60.0
[grid.parameters]
controller = ["flatness", "pid"]
ky = [0.0, 10.0, 20.0, 30.0, 40.0, 50.0]
"#,
    )
    .unwrap();
    let out = d.join("out");
    let results = out.join("results.jsonl");
    let mut first = sweep_cmd(&spec, &out, &["--threads".as_ref(), "1".as_ref()])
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
    let o = output_within(&mut sweep_cmd(&spec, &out, &[]), 300);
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
    let file = d.join("s.toml");
    for len in [241, 245, 255, 300] {
        let name = "n".repeat(len);
        std::fs::write(
            &file,
            scenario().replace("name = \"test1\"", &format!("name = \"{name}\"")),
        )
        .unwrap();
        let out = d.join("out");
        let o = output_within(bin().arg("run").arg(&file).arg("--out").arg(&out), 60);
        let err = stderr(&o);
        assert_eq!(o.status.code(), Some(2), "{len}: {err}");
        assert!(err.contains("name") && err.contains("255"), "{err}");
        assert!(!out.exists(), "{len}: nothing may be written");
    }
}

#[test]
fn the_longest_name_allowed_writes_every_file() {
    let d = tmp("longest-name");
    let file = d.join("s.toml");
    // The longest file written for a flight is figures/<name>_states_7_12.svg.
    let name = "n".repeat(255 - "_states_7_12.svg".len());
    std::fs::write(
        &file,
        scenario().replace("name = \"test1\"", &format!("name = \"{name}\"")),
    )
    .unwrap();
    let out = d.join("out");
    let o = output_within(bin().arg("run").arg(&file).arg("--out").arg(&out), 300);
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
    let d = tmp("stale");
    let file = d.join("s.toml");
    std::fs::write(&file, scenario()).unwrap();
    let out = d.join("out");
    std::fs::create_dir_all(out.join("flights")).unwrap();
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
    let o = output_within(
        bin()
            .arg("run")
            .arg(&file)
            .arg("--no-report")
            .arg("--out")
            .arg(&out),
        120,
    );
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
    let file = d.join("s.toml");
    std::fs::write(&file, text).unwrap();
    output_within(
        bin()
            .arg("run")
            .arg(&file)
            .arg("--no-report")
            .arg("--out")
            .arg(d.join("out")),
        120,
    )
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
    let file = d.join("s.toml");
    std::fs::write(
        &file,
        scenario().replace("duration = 2.0", "duration = 20.0"),
    )
    .unwrap();
    let out = disk.0.join("out");
    let o = output_within(
        bin()
            .arg("run")
            .arg(&file)
            .arg("--no-report")
            .arg("--out")
            .arg(&out),
        120,
    );
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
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
    let spec = d.join("s.toml");
    std::fs::write(&spec, SMALL.replace("max_tilt = 50.0", "max_tlit = 50.0")).unwrap();
    let out = d.join("out");
    let o = output_within(&mut sweep_cmd(&spec, &out, &[]), 120);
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
    let d = tmp("out-under-file");
    let file = d.join("s.toml");
    std::fs::write(&file, scenario()).unwrap();
    let taken = d.join("taken");
    std::fs::write(&taken, "keep me").unwrap();
    let out = taken.join("sub").join("out");
    for args in [
        vec!["run".as_ref(), file.as_os_str()],
        vec!["reproduce".as_ref()],
        vec!["compare".as_ref()],
    ] {
        let o = output_within(bin().args(&args).arg("--out").arg(&out), 120);
        let err = stderr(&o);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
        assert!(err.contains("--out") && err.contains("taken"), "{err}");
        assert_eq!(std::fs::read_to_string(&taken).unwrap(), "keep me");
    }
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
