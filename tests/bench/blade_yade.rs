//! Benchmark entry of the Yade agreement: runs tests/bench/blade_yade.py (a box blade pressing
//! the bonded 4,471-sphere stalk between two anvils, in Yade 2023 and in cutface on the same
//! particles, bonds and dt; force-only bonds, linear contacts, Cundall damping 0.2) with the
//! release binary, and passes on its report: the force–displacement curves' pre-peak
//! differences and peaks at two bond strengths, both codes' interaction counts, and their wall
//! time and particle-steps/s at 1 and 2 threads, run alternately. Prints "skipped: yade not
//! installed" without Yade.
//!
//! `cargo build --release && cargo bench --bench blade_yade` (env: BENCH_OUT, the output folder,
//! default blade-yade-out/ in the target folder; the plot is BENCH_OUT/blade_yade.png).

use std::path::PathBuf;
use std::process::Command;

fn main() {
    if std::env::args().any(|a| a == "--list") {
        return;
    }
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let exe = root.join("target/release/cutface");
    if !exe.is_file() {
        eprintln!("build the binary first: cargo build --release");
        std::process::exit(1);
    }
    let out = std::env::var("BENCH_OUT")
        .map(PathBuf::from)
        .unwrap_or_else(|_| root.join("target/blade-yade-out"));
    let status = Command::new("python3")
        .current_dir(&root)
        .arg(root.join("tests/bench/blade_yade.py"))
        .arg("--out")
        .arg(&out)
        .arg("--cutface")
        .arg(&exe)
        .status()
        .expect("python3 runs");
    std::process::exit(status.code().unwrap_or(1));
}
