//! `cutface report`: one self-contained HTML page from scores, compare, validate and sweep
//! outputs; and [`write_report`], which `score`, `compare`, `validate` and `simulate --sweep`
//! call for `--report FILE`.

use cutface::report::{build, load, Hashes, Input, Provenance};
use std::path::{Path, PathBuf};
use std::process::ExitCode;

/// Raw arguments of `cutface report`.
#[derive(clap::Args, Debug)]
pub struct ReportArgs {
    /// Inputs, any mix: a scores table (CSV from `score`/`render`, overlays from its `overlay`
    /// column or `overlays/` beside it), a `compare --json` output, a `validate` output folder,
    /// a sweep folder (or its results.csv). The kind is told from the content.
    #[arg(required = true, value_name = "INPUT")]
    pub inputs: Vec<PathBuf>,
    /// The HTML file to write.
    #[arg(long, value_name = "FILE")]
    pub out: PathBuf,
    /// Print nothing on success.
    #[arg(long, short)]
    pub quiet: bool,
}

/// The command line as typed, for the provenance block.
pub fn command_line() -> String {
    std::env::args()
        .map(|a| {
            if a.is_empty() || a.contains(|c: char| c.is_whitespace() || "'\"$\\".contains(c)) {
                format!("'{}'", a.replace('\'', "'\\''"))
            } else {
                a
            }
        })
        .collect::<Vec<_>>()
        .join(" ")
}

/// Reads `inputs`, builds the page and writes it to `out` (atomically, through the output
/// guard).
pub fn write_report(inputs: &[PathBuf], out: &Path) -> anyhow::Result<()> {
    let mut hashes = Hashes::default();
    let mut loaded = Vec::with_capacity(inputs.len());
    for p in inputs {
        loaded.push(load(p, &mut hashes)?);
    }
    write_loaded(&loaded, hashes, out)
}

/// Builds the page from inputs already in memory (a command's own results) and writes it.
pub fn write_loaded(loaded: &[Input], hashes: Hashes, out: &Path) -> anyhow::Result<()> {
    let prov = Provenance {
        version: env!("CARGO_PKG_VERSION").to_string(),
        command: command_line(),
        hashes,
    };
    let page = build(loaded, &prov);
    cutface::table::write_atomic(out, page.as_bytes())?;
    Ok(())
}

/// Runs `cutface report`.
pub fn run(a: ReportArgs) -> anyhow::Result<ExitCode> {
    check_html(&a.out, "--out")?;
    super::util::protect(a.inputs.iter().map(|p| p.as_path()));
    super::util::check_outputs(&[("--out", Some(a.out.as_path()))])?;
    write_report(&a.inputs, &a.out)?;
    if !a.quiet {
        println!("wrote {}", a.out.display());
    }
    Ok(ExitCode::SUCCESS)
}

/// Refuses a report file not named `*.html` / `*.htm` (checked before any work).
pub fn check_html(p: &Path, flag: &str) -> anyhow::Result<()> {
    let ext = p
        .extension()
        .and_then(|e| e.to_str())
        .map(|e| e.to_ascii_lowercase());
    if !matches!(ext.as_deref(), Some("html" | "htm")) {
        anyhow::bail!(
            "{flag} {}: the report is HTML; name the file *.html",
            p.display()
        );
    }
    Ok(())
}
