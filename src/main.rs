//! The `cutface` command line: parse, run, map the result to an exit code, print the error once.

mod cli;

use clap::Parser;
use std::process::ExitCode;

/// Longest error line printed; the rest is counted, not printed (a 1 MB token in a file must
/// not become a 1 MB message).
const MAX_ERROR_CHARS: usize = 600;

/// The error chain on one line, each cause once: a cause whose text the message already holds
/// (an `Io` error prints its OS cause itself) is not repeated.
fn one_line(e: &anyhow::Error) -> String {
    let mut s = String::new();
    for c in e.chain() {
        let t = c.to_string();
        if s.contains(&t) {
            continue;
        }
        if !s.is_empty() {
            s.push_str(": ");
        }
        s.push_str(&t);
    }
    cutface::error::clip_line(&s, MAX_ERROR_CHARS)
}

fn main() -> ExitCode {
    // Die quietly on a closed pipe (`cutface score dir | head`) like other command-line tools,
    // instead of panicking inside `print!`.
    #[cfg(unix)]
    // SAFETY: restoring the default disposition of SIGPIPE before any thread starts.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
    let args = cli::Cli::parse();
    match cli::run(args) {
        Ok(code) => code,
        Err(e) => {
            eprintln!("cutface: error: {}", one_line(&e));
            ExitCode::from(2)
        }
    }
}
