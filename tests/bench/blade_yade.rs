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

#[path = "common.rs"]
mod common;

fn main() {
    if std::env::args().any(|a| a == "--list") {
        return;
    }
    common::run_peer_script("blade_yade.py", "blade-yade-out", &[]);
}
