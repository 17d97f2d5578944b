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

#[path = "common.rs"]
mod common;

fn main() {
    if std::env::args().any(|a| a == "--list") {
        return;
    }
    let mut extra = Vec::new();
    for (var, flag) in [("LAMMPS_LMP", "--lmp"), ("LAMMPS_MPIRUN", "--mpirun")] {
        if let Ok(v) = std::env::var(var) {
            extra.extend([flag.to_string(), v]);
        }
    }
    common::run_peer_script("blade_lammps.py", "blade-lammps-out", &extra);
}
