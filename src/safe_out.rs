//! The output guard: no input and no existing file is ever overwritten unless the user asks.
//!
//! Every file the crate writes goes through [`crate::table::write_atomic`], which calls
//! [`check`] first and [`record`] after. The rules (documented in `docs/reliability.md`):
//!
//! - a path that is (through links and hard links, by device and inode) one of the command's
//!   inputs, registered with [`protect`], is refused;
//! - a path that is a symbolic link, a FIFO, a device, a socket or a folder is refused — it is
//!   never replaced by a regular file and never written through;
//! - with [`set_no_clobber`]`(true)` (every CLI command, unless `--force`), an existing regular
//!   file that this process did not write is refused; a file the process wrote itself (a
//!   series rewritten as a run goes) may be replaced.
//!
//! The policy is process-wide because the outputs are written from many places (tables,
//! overlays, simulation results); a library user who never calls [`protect`] or
//! [`set_no_clobber`] gets only the node-type rule.

use crate::error::{Error, Result};
use std::collections::HashSet;
use std::path::{Path, PathBuf};
use std::sync::{Mutex, MutexGuard};

#[derive(Debug, Default)]
struct Policy {
    /// (device, inode) of every protected input file.
    inputs: HashSet<(u64, u64)>,
    /// Canonical paths of protected input folders.
    input_dirs: Vec<PathBuf>,
    /// Refuse replacing existing files not written by this process.
    no_clobber: bool,
    /// Files written by this process (as given to `write_atomic`).
    written: HashSet<PathBuf>,
    /// Folders recognised as earlier outputs of the running command (normalised): files below
    /// them may be replaced.
    owned: Vec<PathBuf>,
}

static POLICY: Mutex<Option<Policy>> = Mutex::new(None);

fn policy() -> MutexGuard<'static, Option<Policy>> {
    // A panic while holding the lock cannot leave the sets inconsistent (each update is one
    // insert), so a poisoned lock is still usable.
    POLICY.lock().unwrap_or_else(|e| e.into_inner())
}

fn with<R>(f: impl FnOnce(&mut Policy) -> R) -> R {
    let mut g = policy();
    f(g.get_or_insert_with(Policy::default))
}

#[cfg(unix)]
fn identity(m: &std::fs::Metadata) -> (u64, u64) {
    use std::os::unix::fs::MetadataExt;
    (m.dev(), m.ino())
}

#[cfg(not(unix))]
fn identity(_m: &std::fs::Metadata) -> (u64, u64) {
    (0, 0)
}

/// Registers `path` (a file, or a folder and so everything below it) as an input of the
/// running command: no output may be it. Paths that do not exist are ignored.
pub fn protect(path: &Path) {
    let Ok(m) = std::fs::metadata(path) else {
        return;
    };
    if m.is_dir() {
        if let Ok(c) = std::fs::canonicalize(path) {
            with(|p| p.input_dirs.push(c));
        }
    } else {
        with(|p| p.inputs.insert(identity(&m)));
    }
}

/// Turns the "no replacing of files this process did not write" rule on (the CLI, unless
/// `--force`) or off.
pub fn set_no_clobber(on: bool) {
    with(|p| p.no_clobber = on);
}

/// Whether the no-clobber rule is on.
pub fn no_clobber() -> bool {
    with(|p| p.no_clobber)
}

/// Declares `dir` an earlier output of the running command (the command recognised it by
/// its own marker file, e.g. validate's `report.json`): files below it may be replaced, unless
/// they are inputs, links or devices.
pub fn own_dir(dir: &Path) {
    let n = normalise(dir);
    with(|p| p.owned.push(n));
}

/// Notes that this process wrote `path` (it may replace it again).
pub fn record(path: &Path) {
    with(|p| p.written.insert(path.to_path_buf()));
}

fn kind(ft: &std::fs::FileType) -> &'static str {
    #[cfg(unix)]
    {
        use std::os::unix::fs::FileTypeExt;
        if ft.is_fifo() {
            return "a FIFO";
        }
        if ft.is_char_device() || ft.is_block_device() {
            return "a device";
        }
        if ft.is_socket() {
            return "a socket";
        }
    }
    if ft.is_dir() {
        "a folder"
    } else {
        "not a regular file"
    }
}

/// Checks that `path` may be written (created or replaced) under the rules of the module doc.
pub fn check(path: &Path) -> Result<()> {
    let refuse = |msg: String| Err(Error::output(path, msg));
    let meta = match std::fs::symlink_metadata(path) {
        Ok(m) => m,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(()),
        Err(e) => return Err(Error::io(path, e)),
    };
    let ft = meta.file_type();
    if ft.is_symlink() {
        return refuse(
            "is a symbolic link; cutface neither replaces nor writes through links (name the \
             target itself)"
                .into(),
        );
    }
    if !ft.is_file() {
        return refuse(format!(
            "is {}; outputs are only written as regular files",
            kind(&ft)
        ));
    }
    let id = identity(&meta);
    let owned = with(|p| !p.owned.is_empty())
        && with(|p| p.owned.clone())
            .iter()
            .any(|d| normalise(path).starts_with(d));
    with(|p| {
        if p.inputs.contains(&id) {
            return refuse("is an input of this command; refusing to overwrite it".into());
        }
        if p.no_clobber && !owned && !p.written.contains(path) {
            return refuse("already exists; --force replaces it".into());
        }
        Ok(())
    })
}

/// Checks a folder that outputs (overlays, images) will be written into: not a link or other
/// non-folder node, and neither a protected input folder nor inside one (the outputs would be
/// read as inputs by the next run, or replace them).
pub fn check_dir(dir: &Path, flag: &str) -> Result<()> {
    if let Ok(m) = std::fs::symlink_metadata(dir) {
        if !m.is_dir() {
            return Err(Error::output(
                dir,
                format!("{flag} must be a folder, this is {}", kind(&m.file_type())),
            ));
        }
    }
    let abs = normalise(dir);
    with(|p| match p.input_dirs.iter().find(|d| abs.starts_with(d)) {
        Some(d) => Err(Error::output(
            dir,
            format!(
                "{flag} is inside the input folder {}; its files would replace or join the \
                     inputs (choose a folder outside it)",
                d.display()
            ),
        )),
        None => Ok(()),
    })
}

/// Checks a folder output of a long run (simulate, calibrate) before the run starts: it may
/// be absent or empty; with files in it, only with `--force` (so a finished run is never
/// replaced by accident after hours of work).
pub fn check_run_dir(dir: &Path) -> Result<()> {
    check_dir(dir, "--out")?;
    if !no_clobber() {
        return Ok(());
    }
    match std::fs::read_dir(dir) {
        Ok(mut it) => match it.next() {
            None => Ok(()),
            Some(_) => Err(Error::output(
                dir,
                "is not empty (a previous run's results?); --force replaces them",
            )),
        },
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(()),
        Err(e) => Err(Error::io(dir, e)),
    }
}

/// The file mode a new output gets: 0666 less the process's umask (0644 under the usual 022).
#[cfg(unix)]
pub fn file_mode() -> u32 {
    static MODE: std::sync::OnceLock<u32> = std::sync::OnceLock::new();
    *MODE.get_or_init(|| {
        // Linux reports the umask without changing it; elsewhere set-and-restore (once, at the
        // first write).
        let from_proc = std::fs::read_to_string("/proc/self/status")
            .ok()
            .and_then(|s| {
                s.lines()
                    .find_map(|l| l.strip_prefix("Umask:"))
                    .and_then(|v| u32::from_str_radix(v.trim(), 8).ok())
            });
        let mask = from_proc.unwrap_or_else(|| {
            // SAFETY: umask only swaps the process's mask; restored at once.
            unsafe {
                let m = libc::umask(0o022);
                libc::umask(m);
                m as u32
            }
        });
        0o666 & !mask
    })
}

/// An absolute, lexically normalised form of `p` (canonical when the file exists), for matching.
pub fn normalise(p: &std::path::Path) -> std::path::PathBuf {
    if let Ok(c) = std::fs::canonicalize(p) {
        return c;
    }
    let abs = if p.is_absolute() {
        p.to_path_buf()
    } else {
        std::env::current_dir().unwrap_or_default().join(p)
    };
    let mut out = std::path::PathBuf::new();
    for c in abs.components() {
        match c {
            std::path::Component::CurDir => {}
            std::path::Component::ParentDir => {
                out.pop();
            }
            other => out.push(other.as_os_str()),
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    // The policy is process-wide, so these tests only use what no other unit test sets: the
    // node-type rule (always on) and the mode.
    #[cfg(unix)]
    #[test]
    fn links_fifos_and_folders_are_refused_regular_files_pass() {
        let d = tempfile::tempdir().unwrap();
        let f = d.path().join("f.csv");
        std::fs::write(&f, "x").unwrap();
        let l = d.path().join("l.csv");
        std::os::unix::fs::symlink(&f, &l).unwrap();
        assert!(check(&d.path().join("new.csv")).is_ok());
        let e = check(&l).unwrap_err().to_string();
        assert!(e.contains("symbolic link"), "{e}");
        let e = check(d.path()).unwrap_err().to_string();
        assert!(e.contains("a folder"), "{e}");
        let e = check(Path::new("/dev/null")).unwrap_err().to_string();
        assert!(e.contains("a device"), "{e}");
    }

    #[cfg(unix)]
    #[test]
    fn mode_is_0666_less_umask() {
        let m = file_mode();
        // Whatever the umask, owner read/write survive any sane one and no execute bit is set.
        assert_eq!(m & 0o111, 0);
        assert!(m & 0o600 == 0o600, "{m:o}");
    }
}
