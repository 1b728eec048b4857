//! Printing that a closed stdout or stderr cannot stop.
//!
//! `println!` panics when stdout is a pipe whose reader has gone (`| head
//! -1`), which would end a command before it writes its files. These
//! macros print the same text but treat a closed pipe as a reader who has
//! seen enough: the command goes on, writes every file, prints nothing more
//! and exits with the status it would have had anyway (0 on success; the
//! closed pipe is not a failure, as for `cat file | head -1`). Any other
//! error of the stream (e.g. a full disk behind `> file`) is remembered and
//! makes the command fail with status 1 at its end.

use std::io::{self, Write};
use std::sync::Mutex;

static ERROR: Mutex<Option<String>> = Mutex::new(None);

fn note(stream: &str, e: io::Error) {
    if e.kind() == io::ErrorKind::BrokenPipe {
        return;
    }
    let mut slot = ERROR.lock().unwrap_or_else(|p| p.into_inner());
    slot.get_or_insert_with(|| format!("writing to {stream}: {e}"));
}

/// Writes to stdout; see the module's documentation.
pub fn stdout(args: std::fmt::Arguments<'_>) {
    let mut out = io::stdout().lock();
    if let Err(e) = out.write_fmt(args) {
        note("stdout", e);
    }
}

/// Writes to stderr, ignoring a closed stderr.
pub fn stderr(args: std::fmt::Arguments<'_>) {
    let _ = io::stderr().lock().write_fmt(args);
}

/// Flushes stdout and returns the first error other than a closed pipe.
pub fn finish() -> Option<String> {
    if let Err(e) = io::stdout().lock().flush() {
        note("stdout", e);
    }
    ERROR.lock().unwrap_or_else(|p| p.into_inner()).take()
}

/// `print!` that a closed stdout does not stop.
macro_rules! say {
    ($($t:tt)*) => { $crate::say::stdout(format_args!($($t)*)) };
}

/// `println!` that a closed stdout does not stop.
macro_rules! sayln {
    () => { $crate::say::stdout(format_args!("\n")) };
    ($($t:tt)*) => { $crate::say::stdout(format_args!("{}\n", format_args!($($t)*))) };
}

pub(crate) use {say, sayln};
