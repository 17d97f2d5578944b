//! Helpers shared by the integration tests: temp dirs, running the real binary.
#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// Path of the `cutface` binary built for these tests.
pub fn bin() -> PathBuf {
    PathBuf::from(env!("CARGO_BIN_EXE_cutface"))
}

/// Runs `cutface` with `args` in `dir`, returns its output.
pub fn run_in(dir: &Path, args: &[&str]) -> Output {
    Command::new(bin())
        .args(args)
        .current_dir(dir)
        .output()
        .expect("run cutface")
}

/// The repository's `fixtures/` folder.
pub fn fixtures() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("fixtures")
}

/// Stdout and stderr as text, for assertion messages.
pub fn text(o: &Output) -> String {
    format!(
        "status {:?}\n--- stdout\n{}\n--- stderr\n{}",
        o.status.code(),
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    )
}

/// The progress lines of `stderr` that start with `prefix` (`progress: t = ` for one run,
/// `progress: <run>: t = ` in a sweep); asserts there are at least `min` and that each shows
/// the force so far, its peak and an ETA.
pub fn progress_lines<'a>(stderr: &'a str, prefix: &str, min: usize) -> Vec<&'a str> {
    let lines: Vec<&str> = stderr.lines().filter(|l| l.starts_with(prefix)).collect();
    assert!(lines.len() >= min, "{prefix}: {stderr}");
    assert!(
        lines
            .iter()
            .all(|l| l.contains(" N (peak ") && l.contains("ETA")),
        "{stderr}"
    );
    lines
}
