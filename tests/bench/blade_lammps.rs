//! Benchmark entry of the LAMMPS peer: runs tests/bench/blade_lammps.py (the problem of the
//! Yade agreement — a box blade pressing the bonded 4,471-sphere stalk between two anvils,
//! force-only bonds, linear contacts, Cundall damping 0.2, dt 5e-7 s — in LAMMPS with the BPM
//! and GRANULAR packages and in cutface, on the same particles and bonds) with the release
//! binary, and passes on its report: both force–displacement curves compared (pre-peak and
//! peak), both codes' work counts, and particle-steps/s at 1 and 2 threads (LAMMPS: MPI ranks),
//! run alternately. Prints "skipped: …" without a LAMMPS that has `bond_style bpm/rotational`.
//!
//! `cargo build --release && cargo bench --bench blade_lammps` (env: BENCH_OUT, the output
//! folder, default target/blade-lammps-out/; LAMMPS_LMP, the `lmp` to run, default the one on
//! PATH; LAMMPS_MPIRUN, its `mpirun`, default the one beside it). docs/performance.md says how
//! to install a LAMMPS with BPM (the Debian package has none).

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
        .unwrap_or_else(|_| root.join("target/blade-lammps-out"));
    let mut cmd = Command::new("python3");
    cmd.current_dir(&root)
        .arg(root.join("tests/bench/blade_lammps.py"))
        .arg("--out")
        .arg(&out)
        .arg("--cutface")
        .arg(&exe);
    if let Ok(l) = std::env::var("LAMMPS_LMP") {
        cmd.arg("--lmp").arg(l);
    }
    if let Ok(m) = std::env::var("LAMMPS_MPIRUN") {
        cmd.arg("--mpirun").arg(m);
    }
    let status = cmd.status().expect("python3 runs");
    std::process::exit(status.code().unwrap_or(1));
}
