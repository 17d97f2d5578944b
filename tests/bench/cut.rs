//! Benchmark: the full cutting sweep of the source study — the modular tool at blade edge
//! angles 10°, 15°, …, 75° (14 runs) plus the conventional rotary tool — with the 4,471-sphere
//! stalk (fixtures/scenarios/cut.toml, cut_conventional.toml), run as `cutface simulate
//! --sweep` runs it: runs in parallel on the rayon-free worker threads of `sweep::run_sweep`,
//! faces rendered and scored. Target: the whole sweep in ≤ 10 minutes on 2 cores.
//!
//! Reports the wall time of the sweep, per run the simulated time, steps, wall time and
//! particle-steps per second, and the aggregate particle-steps per second; the peak RSS.
//!
//! `cargo bench --bench cut` (env: BENCH_JOBS (default 2), BENCH_THREADS (per run, default 1),
//! BENCH_ANGLES (default 10:75:5), BENCH_OUT (keep the outputs there instead of a temp dir)).

#[path = "common.rs"]
mod common;

use std::path::PathBuf;
use std::time::Instant;

use cutface::experiment::sweep::{self, SweepAxis, SweepOptions};
use cutface::experiment::ScenarioFile;

fn cpu_pressure() -> String {
    std::fs::read_to_string("/proc/pressure/cpu")
        .ok()
        .and_then(|s| s.lines().next().map(str::to_string))
        .unwrap_or_else(|| "n/a".into())
}

fn main() {
    if std::env::args().any(|a| a == "--list") {
        return;
    }
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("fixtures/scenarios");
    let configs = vec![
        ScenarioFile::load(&dir.join("cut.toml")).expect("cut.toml"),
        ScenarioFile::load(&dir.join("cut_conventional.toml")).expect("cut_conventional.toml"),
    ];
    let angles = std::env::var("BENCH_ANGLES").unwrap_or_else(|_| "10:75:5".into());
    let axes = vec![format!("blade_angle_deg={angles}")
        .parse::<SweepAxis>()
        .expect("BENCH_ANGLES")];
    let cases = sweep::expand(&configs, &axes).expect("expand");
    let jobs = common::env_or("BENCH_JOBS", 2usize);
    let threads = common::env_or("BENCH_THREADS", 1usize);
    let tmp = tempfile::tempdir().expect("temp dir");
    let out = std::env::var("BENCH_OUT")
        .map(PathBuf::from)
        .unwrap_or_else(|_| tmp.path().to_path_buf());
    println!(
        "cut sweep: {} runs (modular {} angles + conventional), {} at a time, {} thread(s) each; cores {}; load: {}",
        cases.len(),
        axes[0].values.len(),
        jobs,
        threads,
        std::thread::available_parallelism().map_or(0, |n| n.get()),
        std::fs::read_to_string("/proc/loadavg").unwrap_or_default().trim()
    );
    println!("cpu pressure before: {}", cpu_pressure());
    let t = Instant::now();
    let rep = sweep::run_sweep(
        &cases,
        &axes,
        &SweepOptions {
            out: out.clone(),
            jobs,
            threads,
            section: cutface::section::Params::default(),
            resume: false,
            on_done: None,
            ran_as: "all".into(),
            progress: None,
        },
    )
    .expect("sweep");
    let wall = t.elapsed().as_secs_f64();
    println!("cpu pressure after:  {}", cpu_pressure());
    let res = &rep.results;
    let col = |k: usize, c: &str| res.get(k, c).unwrap_or("").to_string();
    let num = |k: usize, c: &str| col(k, c).parse::<f64>().unwrap_or(f64::NAN);
    println!(
        "{:<34} {:>9} {:>8} {:>8} {:>12} {:>8} {:>8} {:>8}  fracture",
        "run", "sim (ms)", "steps", "wall (s)", "p-steps/s", "Fr (N)", "Ft (N)", "F (N)",
    );
    let (mut psteps, mut run_wall) = (0.0, 0.0);
    for k in 0..res.rows.len() {
        let steps = num(k, "steps");
        // Timings are in their own table (the results are the same bytes on any machine).
        let tnum = |c: &str| {
            rep.timings
                .get(k, c)
                .and_then(|v| v.parse::<f64>().ok())
                .unwrap_or(f64::NAN)
        };
        let w = tnum("wall_s");
        let pps = tnum("particle_steps_per_s");
        psteps += pps * w;
        run_wall += w;
        println!(
            "{:<34} {:>9.3} {:>8} {:>8.1} {:>12.3e} {:>8.3} {:>8.3} {:>8.3}  {}",
            col(k, "run"),
            1e3 * num(k, "simulated_s"),
            steps,
            w,
            pps,
            num(k, "peak_radial_n"),
            num(k, "peak_tangential_n"),
            num(k, "peak_resultant_n"),
            col(k, "fracture_mode")
        );
    }
    let n = res.rows.len() as f64;
    println!(
        "sweep wall time {:.1} s ({:.2} min) for {} runs: {:.1} s per run; stepping {:.1} s of run time in all (mean {:.1} s per run)",
        wall,
        wall / 60.0,
        res.rows.len(),
        wall / n,
        run_wall,
        run_wall / n
    );
    println!(
        "particle-steps: {:.3e} in all; aggregate {:.3e} particle-steps/s over the sweep's wall time; per run (mean) {:.3e}",
        psteps,
        psteps / wall,
        psteps / run_wall
    );
    let target = 600.0;
    if wall <= target {
        println!(
            "target ≤ 10 min on 2 cores: met ({:.0} % of it)",
            100.0 * wall / target
        );
    } else {
        println!(
            "target ≤ 10 min on 2 cores: NOT met, {:.2}× the target ({:.1} min over)",
            wall / target,
            (wall - target) / 60.0
        );
    }
    println!(
        "peak RSS {:.1} MB; figures: {:?}",
        common::peak_rss_mb(),
        rep.figures
    );
}
