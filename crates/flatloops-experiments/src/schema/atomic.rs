//! Atomic file writes: a temporary file beside the target, then a rename.
//!
//! The one writer of every output file, so its rules hold everywhere:
//! only a regular file (or nothing) is ever replaced, a failed write leaves
//! no temporary behind, and temporaries have a fixed short name, so a file
//! name's length limit is that of the target alone.

use std::fs;
use std::io::{self, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

static COUNTER: AtomicU64 = AtomicU64::new(0);

/// A target that is there but is not a regular file (a FIFO, a device, a
/// folder, a socket, or a link to one): the writers refuse to replace it.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct NotRegularFile {
    /// The target.
    pub path: PathBuf,
    /// What is there, e.g. `a FIFO`.
    pub found: &'static str,
}

impl std::fmt::Display for NotRegularFile {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "{}: not a regular file ({}); refusing to replace it (allowed: a regular file, or nothing there)",
            self.path.display(),
            self.found
        )
    }
}

impl std::error::Error for NotRegularFile {}

impl NotRegularFile {
    /// The refusal carried by `e`, if it is one.
    pub fn of(e: &io::Error) -> Option<&NotRegularFile> {
        e.get_ref().and_then(|inner| inner.downcast_ref())
    }
}

fn what(t: &fs::FileType) -> &'static str {
    #[cfg(unix)]
    {
        use std::os::unix::fs::FileTypeExt;
        if t.is_fifo() {
            return "a FIFO";
        }
        if t.is_char_device() {
            return "a character device";
        }
        if t.is_block_device() {
            return "a block device";
        }
        if t.is_socket() {
            return "a socket";
        }
    }
    if t.is_dir() {
        "a folder"
    } else if t.is_symlink() {
        "a link to nothing"
    } else {
        "not a regular file"
    }
}

/// Checks that `path` may be replaced by a writer: nothing is there, or a
/// regular file (directly or through a link). Anything else is refused with
/// a [`NotRegularFile`] inside an error of kind
/// [`io::ErrorKind::AlreadyExists`]; nothing is touched.
pub fn check_replaceable(path: &Path) -> io::Result<()> {
    let refuse = |found| {
        Err(io::Error::new(
            io::ErrorKind::AlreadyExists,
            NotRegularFile {
                path: path.to_path_buf(),
                found,
            },
        ))
    };
    match fs::metadata(path) {
        Ok(m) if m.is_file() => Ok(()),
        Ok(m) => refuse(what(&m.file_type())),
        Err(e) if e.kind() == io::ErrorKind::NotFound => match fs::symlink_metadata(path) {
            // A dangling link: replacing it would hide where it pointed.
            Ok(m) => refuse(what(&m.file_type())),
            Err(_) => Ok(()),
        },
        Err(e) => Err(e),
    }
}

/// Writes `bytes` to `path` so that `path` never holds a half-written file:
/// the bytes go to a hidden temporary file in the same folder (unique per
/// process and call, named by [`temporary_name`]), which is flushed and then
/// renamed over `path`. Creates the parent folder; removes the temporary file
/// if anything fails. Refuses (see [`check_replaceable`]) to replace
/// anything but a regular file.
///
/// ```
/// let dir = std::env::temp_dir().join(format!("flatloops-atomic-doc-{}", std::process::id()));
/// let path = dir.join("a.txt");
/// flatloops_experiments::schema::write_atomic(&path, b"hello").unwrap();
/// assert_eq!(std::fs::read(&path).unwrap(), b"hello");
/// # std::fs::remove_dir_all(&dir).unwrap();
/// ```
pub fn write_atomic(path: &Path, bytes: &[u8]) -> io::Result<()> {
    check_replaceable(path)?;
    let parent = match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    };
    fs::create_dir_all(parent)?;
    let tmp = parent.join(temporary_name(
        std::process::id(),
        COUNTER.fetch_add(1, Ordering::Relaxed),
    ));
    let result = (|| {
        let mut f = fs::File::create(&tmp)?;
        f.write_all(bytes)?;
        f.sync_all()?;
        drop(f);
        fs::rename(&tmp, path)
    })();
    if result.is_err() {
        let _ = fs::remove_file(&tmp);
    }
    result
}

/// [`write_atomic`], its error naming the file (a refusal to replace a
/// special file names it already): for writers whose callers only know the
/// folder.
pub fn write_atomic_named(path: &Path, bytes: &[u8]) -> io::Result<()> {
    write_atomic(path, bytes).map_err(|e| {
        if NotRegularFile::of(&e).is_some() {
            e
        } else {
            io::Error::new(e.kind(), format!("{}: {e}", path.display()))
        }
    })
}

/// The name of the `n`-th temporary file of process `pid`:
/// `.flatloops-<pid>-<n>.tmp`, at most [`TEMPORARY_NAME_MAX`] bytes whatever
/// the target's name.
pub fn temporary_name(pid: u32, n: u64) -> String {
    format!(".flatloops-{pid}-{n}.tmp")
}

/// The longest name [`temporary_name`] gives.
pub const TEMPORARY_NAME_MAX: usize = ".flatloops-".len() + 10 + 1 + 20 + ".tmp".len();

/// The process id in a temporary file's name, for names of this tool's
/// temporaries: `.flatloops-<pid>-<n>.tmp`, and `.<name>.tmp-<pid>-<n>` as
/// earlier versions named them.
pub fn temporary_owner(file_name: &str) -> Option<u32> {
    let digits = |s: &str| !s.is_empty() && s.bytes().all(|b| b.is_ascii_digit());
    let pid_n = if let Some(rest) = file_name
        .strip_prefix(".flatloops-")
        .and_then(|r| r.strip_suffix(".tmp"))
    {
        rest
    } else {
        let at = file_name.rfind(".tmp-")?;
        if !file_name.starts_with('.') || at == 0 {
            return None;
        }
        &file_name[at + ".tmp-".len()..]
    };
    let (pid, n) = pid_n.split_once('-')?;
    (digits(pid) && digits(n)).then(|| pid.parse().ok())?
}

/// Removes this tool's temporaries in `dir` (not in its subfolders) left by
/// processes that are no longer running, e.g. after a kill or a full disk;
/// returns how many. Where it cannot tell whether a process runs (no
/// `/proc`), it removes nothing.
pub fn sweep_stale_temporaries(dir: &Path) -> usize {
    let proc_fs = Path::new("/proc/self");
    if !proc_fs.exists() {
        return 0;
    }
    let Ok(entries) = fs::read_dir(dir) else {
        return 0;
    };
    let mut removed = 0;
    for e in entries.flatten() {
        let name = e.file_name();
        let Some(pid) = name.to_str().and_then(temporary_owner) else {
            continue;
        };
        let alive = pid == std::process::id() || Path::new(&format!("/proc/{pid}")).exists();
        let regular = e.file_type().is_ok_and(|t| t.is_file());
        if !alive && regular && fs::remove_file(e.path()).is_ok() {
            removed += 1;
        }
    }
    removed
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn writes_and_replaces_without_leaving_temporaries() {
        let dir = std::env::temp_dir().join(format!("flatloops-atomic-{}", std::process::id()));
        let path = dir.join("sub").join("a.txt");
        write_atomic(&path, b"one").unwrap();
        write_atomic(&path, b"two").unwrap();
        assert_eq!(fs::read(&path).unwrap(), b"two");
        let names: Vec<_> = fs::read_dir(path.parent().unwrap())
            .unwrap()
            .map(|e| e.unwrap().file_name())
            .collect();
        assert_eq!(names.len(), 1, "{names:?}");
        fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn a_failed_write_leaves_no_temporary() {
        let dir =
            std::env::temp_dir().join(format!("flatloops-atomic-fail-{}", std::process::id()));
        // The target is an existing folder: the rename fails.
        let target = dir.join("taken");
        fs::create_dir_all(target.join("inside")).unwrap();
        assert!(write_atomic(&target, b"x").is_err());
        let names: Vec<_> = fs::read_dir(&dir)
            .unwrap()
            .map(|e| e.unwrap().file_name())
            .collect();
        assert_eq!(names, ["taken"], "{names:?}");
        fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn special_files_and_links_to_them_are_not_replaced() {
        let dir =
            std::env::temp_dir().join(format!("flatloops-atomic-special-{}", std::process::id()));
        let _ = fs::remove_dir_all(&dir);
        fs::create_dir_all(&dir).unwrap();
        let fifo = dir.join("pipe");
        assert!(std::process::Command::new("mkfifo")
            .arg(&fifo)
            .status()
            .unwrap()
            .success());
        let link = dir.join("link");
        std::os::unix::fs::symlink(&fifo, &link).unwrap();
        let dangling = dir.join("dangling");
        std::os::unix::fs::symlink(dir.join("nothing"), &dangling).unwrap();
        for (target, found) in [
            (&fifo, "a FIFO"),
            (&link, "a FIFO"),
            (&dangling, "a link to nothing"),
            (&dir, "a folder"),
        ] {
            let e = write_atomic(target, b"x").unwrap_err();
            let refusal = NotRegularFile::of(&e).expect("a refusal");
            assert_eq!(refusal.found, found, "{}", target.display());
        }
        use std::os::unix::fs::FileTypeExt;
        assert!(fs::metadata(&fifo).unwrap().file_type().is_fifo());
        assert_eq!(fs::read_dir(&dir).unwrap().count(), 3, "no temporaries");
        fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn temporaries_are_recognised_by_name() {
        assert_eq!(temporary_owner(&temporary_name(42, 7)), Some(42));
        assert_eq!(temporary_owner(".base.csv.tmp-12-0"), Some(12));
        assert_eq!(temporary_owner(".notes.tmp"), None);
        assert_eq!(temporary_owner("a.tmp-1-2"), None);
        assert_eq!(temporary_owner(".flatloops-x-1.tmp"), None);
        assert!(temporary_name(u32::MAX, u64::MAX).len() <= TEMPORARY_NAME_MAX);
    }
}
