//! Helpers shared by subcommands.

use cutface::safe_out;
use std::path::{Path, PathBuf};

/// Registers the command's inputs with the output guard (files, and folders with everything
/// below them): no output may replace one.
pub fn protect<'a>(inputs: impl IntoIterator<Item = &'a Path>) {
    for p in inputs {
        safe_out::protect(p);
    }
}

/// Checks the command's output files before any work is done (the guard checks again at the
/// write): each may be created or replaced (see `cutface::safe_out`), and no two flags name the
/// same file.
pub fn check_outputs(outs: &[(&str, Option<&Path>)]) -> anyhow::Result<()> {
    let mut seen: Vec<(&str, PathBuf)> = Vec::new();
    for (flag, p) in outs {
        let Some(p) = p else { continue };
        safe_out::check(p)?;
        let n = cutface::manifest::normalise(p);
        if let Some((other, _)) = seen.iter().find(|(_, q)| *q == n) {
            anyhow::bail!(
                "{flag} and {other} name the same file {}; give two different files",
                p.display()
            );
        }
        seen.push((flag, n));
    }
    Ok(())
}
