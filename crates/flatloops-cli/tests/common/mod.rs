//! What the process-level tests share: the binary, temporary folders,
//! bounded waits, the shipped files they start from, and reading outputs.
//! Each test file uses part of it.
#![allow(dead_code)]

#[path = "../../../flatloops-experiments/tests/common/edits.rs"]
pub mod edits;

use std::path::{Path, PathBuf};
use std::process::{Child, Command, ExitStatus, Output, Stdio};
use std::time::{Duration, Instant};

/// Four one-second flights.
pub const SMALL: &str = r#"
seed = 11
[fixed]
duration = 1.0
[grid.parameters]
controller = ["flatness", "pid"]
ky = [0.0, 40.0]
[limits]
max_tilt = 50.0
"#;

/// The `flatloops` binary under test.
pub fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_flatloops"))
}

/// A fresh, empty temporary folder for the test `name` of this test file,
/// removed when the test ends, kept when it fails (to look into).
pub fn tmp(name: &str) -> Scratch {
    let d = std::env::temp_dir().join(format!(
        "flatloops-{}-{}-{name}",
        env!("CARGO_CRATE_NAME"),
        std::process::id()
    ));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    Scratch(d)
}

/// A temporary folder that removes itself on drop unless the test panics.
#[derive(Debug)]
pub struct Scratch(PathBuf);

impl std::ops::Deref for Scratch {
    type Target = Path;
    fn deref(&self) -> &Path {
        &self.0
    }
}

impl AsRef<Path> for Scratch {
    fn as_ref(&self) -> &Path {
        &self.0
    }
}

impl AsRef<std::ffi::OsStr> for Scratch {
    fn as_ref(&self) -> &std::ffi::OsStr {
        self.0.as_os_str()
    }
}

impl Drop for Scratch {
    fn drop(&mut self) {
        if !std::thread::panicking() {
            let _ = std::fs::remove_dir_all(&self.0);
        }
    }
}

/// Writes `text` to `dir/name`; returns the path.
pub fn write_in(dir: &Path, name: impl AsRef<Path>, text: impl AsRef<[u8]>) -> PathBuf {
    let path = dir.join(name);
    std::fs::write(&path, text).unwrap();
    path
}

/// A shipped file of `scenarios/`, by its path there.
pub fn shipped(path: &str) -> String {
    let p = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../scenarios")
        .join(path);
    std::fs::read_to_string(&p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

/// The paper's test 1, shortened to 2 s.
pub fn test1_short() -> String {
    shipped("paper/test1.toml").replace("duration = 40.0", "duration = 2.0")
}

/// The built-in comparison spec, `scenarios/compare.toml`.
pub fn compare_text() -> String {
    shipped("compare.toml")
}

/// Standard error as text.
pub fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// Standard output as text, after asserting the command succeeded.
pub fn ok(o: &Output) -> String {
    assert!(
        o.status.success(),
        "{}\n{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    );
    String::from_utf8_lossy(&o.stdout).into_owned()
}

/// Asserts exit status 2 with every one of `must_mention` in the message;
/// returns the message.
pub fn refused(o: &Output, must_mention: &[&str]) -> String {
    let err = stderr(o);
    assert_eq!(o.status.code(), Some(2), "{err}");
    for m in must_mention {
        assert!(err.contains(m), "message lacks {m:?}: {err}");
    }
    err
}

/// For each case of `[[name]]` in the case file `cases`: `base` so edited
/// is written to `dir/file`, and `run(file, out)`, with `out` a fresh path
/// in `dir`, exits 2 with a message that says each of the case's `says` and
/// of `also`, and writes nothing. Returns the messages, one a case.
pub fn assert_edits_refused(
    cases: &str,
    name: &str,
    base: &str,
    (dir, file): (&Path, &str),
    also: &[&str],
    run: impl Fn(&Path, &Path) -> Output,
) -> Vec<String> {
    let mut messages = Vec::new();
    edits::check(cases, name, base, |e, text| {
        let spec = write_in(dir, file, text);
        let out = dir.join(format!("out{}", messages.len()));
        let says: Vec<&str> = e
            .says
            .iter()
            .map(String::as_str)
            .chain(also.iter().copied())
            .collect();
        let err = refused(&run(&spec, &out), &says);
        assert!(!out.exists(), "{}: nothing may be written; {err}", e.to);
        messages.push(err);
    });
    messages
}

/// The names in folder `d`, sorted (nothing when it is not there).
pub fn names(d: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(d)
        .map(|r| {
            r.map(|e| e.unwrap().file_name().into_string().unwrap())
                .collect()
        })
        .unwrap_or_default();
    v.sort();
    v
}

/// `flatloops run FILE --out OUT` on `text` written to `dir/s.toml`, with
/// `dir/out` as OUT (at most 300 s).
pub fn run_text(dir: &Path, text: &str) -> (Output, PathBuf) {
    let file = write_in(dir, "s.toml", text);
    let out = dir.join("out");
    (run_file(&file, &out), out)
}

/// `flatloops run FILE --out OUT`, run (at most 300 s).
pub fn run_file(file: &Path, out: &Path) -> Output {
    output_within(bin().arg("run").arg(file).arg("--out").arg(out), 300)
}

/// `flatloops sweep SPEC --out OUT --compare BASE`, run (at most 300 s).
pub fn sweep_with_base(spec: &Path, out: &Path, base: &Path) -> Output {
    output_within(
        &mut sweep_cmd(spec, out, &["--compare".as_ref(), base.as_os_str()]),
        300,
    )
}

/// `flatloops compare SPEC EXTRA… --out OUT`, not yet run.
pub fn compare_cmd(spec: &Path, out: &Path, extra: &[&str]) -> Command {
    let mut c = bin();
    c.arg("compare").arg(spec).args(extra).arg("--out").arg(out);
    c
}

/// `flatloops compare DIR/spec.toml EXTRA… --out DIR/out --no-report` on
/// `spec` written there (at most 120 s).
pub fn compare_in(d: &Path, spec: &str, extra: &[&str]) -> (Output, PathBuf) {
    let file = write_in(d, "spec.toml", spec);
    let out = d.join("out");
    (compare_no_report(&file, &out, extra), out)
}

/// `flatloops compare SPEC EXTRA… --out OUT --no-report`, run (at most
/// 120 s).
pub fn compare_no_report(spec: &Path, out: &Path, extra: &[&str]) -> Output {
    output_within(compare_cmd(spec, out, extra).arg("--no-report"), 120)
}

/// `run`, `reproduce` and `compare` with `--out` at `out_at(taken)`, where
/// `taken` is a regular file in a fresh folder `name`: each exits 2 before
/// flying (a scenario `scenario` for `run`), naming every one of
/// `must_mention`, and leaves the file as it was.
pub fn assert_out_refused(
    name: &str,
    scenario: &str,
    out_at: impl Fn(&Path) -> PathBuf,
    must_mention: &[&str],
) {
    let d = tmp(name);
    let file = write_in(&d, "s.toml", scenario);
    let taken = write_in(&d, "taken", "keep me");
    let out = out_at(&taken);
    for args in [
        vec!["run".as_ref(), file.as_os_str()],
        vec!["reproduce".as_ref()],
        vec!["compare".as_ref()],
    ] {
        let o = output_within(bin().args(&args).arg("--out").arg(&out), 120);
        let err = stderr(&o);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
        assert!(must_mention.iter().all(|m| err.contains(m)), "{err}");
        assert_eq!(std::fs::read_to_string(&taken).unwrap(), "keep me");
    }
}

/// `flatloops sweep SPEC --out OUT EXTRA…`, not yet run.
pub fn sweep_cmd<S: AsRef<std::ffi::OsStr>>(spec: &Path, out: &Path, extra: &[S]) -> Command {
    let mut c = bin();
    c.arg("sweep").arg(spec).arg("--out").arg(out).args(extra);
    c
}

/// A results file's lines as JSON, sorted by run index.
pub fn lines(path: &Path) -> Vec<serde_json::Value> {
    let mut v: Vec<serde_json::Value> = std::fs::read_to_string(path)
        .unwrap()
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    v.sort_by_key(|r| r["index"].as_u64().unwrap());
    v
}

/// Waits for `child` at most `secs`; kills it and fails the test after that
/// (a writer that opened a FIFO would block forever).
pub fn wait_for(mut child: Child, secs: u64) -> ExitStatus {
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

/// Runs `cmd` with its output captured, failing the test (and killing the
/// child, by its id) if it takes more than `secs`.
pub fn output_within(cmd: &mut Command, secs: u64) -> Output {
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
            let _ = Command::new("kill").arg("-9").arg(id.to_string()).status();
            let _ = waiter.join();
            panic!("the command did not finish within {secs} s");
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    waiter.join().unwrap()
}

/// Makes a FIFO at `path`.
pub fn mkfifo(path: &Path) {
    let s = Command::new("mkfifo").arg(path).status().unwrap();
    assert!(s.success(), "mkfifo {}", path.display());
}

/// Whether `path` is a FIFO (not following a link).
pub fn is_fifo(path: &Path) -> bool {
    use std::os::unix::fs::FileTypeExt;
    std::fs::symlink_metadata(path)
        .map(|m| m.file_type().is_fifo())
        .unwrap_or(false)
}
