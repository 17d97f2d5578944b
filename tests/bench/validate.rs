//! Benchmark (issue 5, item 7): one validate run with 8 candidate effects over 2,000 measured
//! rows, target < 2 s. Prints medians side by side (rows, threads) and the ratio to the target.
//!
//! Then (issue 12) the peak memory of `cutface validate` on a large measurement table, target
//! under 1 GB for 50 MB: the table is the shipped `fixtures/validate/bench.csv` (500 cuts)
//! repeated with renamed samples until it reaches `CUTFACE_BENCH_VALIDATE_MB` (default 50;
//! 0 skips it), and the binary runs on it under `/usr/bin/time` (peak RSS), with the candidate
//! search and with `--no-search`. About 2 minutes on 2 cores.
//!
//!     cargo bench --bench validate
//!     CUTFACE_BENCH_VALIDATE_MB=0 cargo bench --bench validate   # timings only

#[path = "common.rs"]
mod common;

use cutface::model::{parse_effects_toml, ModelSpec};
use cutface::validate::synth::{self, Design};
use cutface::validate::{validate, Dataset, Options, Roles};
use std::path::Path;
use std::time::Instant;

/// `bench.csv` repeated (samples renamed `c<k>_<n>`) until it is at least `mb` MB; returns
/// the rows written.
fn big_table(path: &Path, mb: usize) -> usize {
    let src = std::fs::read_to_string(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("fixtures/validate/bench.csv"),
    )
    .unwrap();
    let mut lines = src.lines();
    let header = lines.next().unwrap();
    let body: Vec<&str> = lines.collect();
    let mut out = String::with_capacity(mb * 1_000_000 + 100_000);
    out.push_str(header);
    out.push('\n');
    let mut rows = 0;
    let mut k = 1;
    while out.len() < mb * 1_000_000 {
        for l in &body {
            // `cut00001,...` -> `c<k>_00001,...`
            out.push_str(&format!("c{k}_{}\n", l.strip_prefix("cut").unwrap_or(l)));
            rows += 1;
        }
        k += 1;
    }
    std::fs::write(path, out).unwrap();
    rows
}

/// Peak RSS (MB) and wall time (s) of `cutface validate` on `table`, and its report.
fn validate_peak(table: &Path, extra: &[&str]) -> (f64, f64, String) {
    let dir = table.parent().unwrap();
    let tfile = dir.join("time.txt");
    let out = dir.join("out");
    let _ = std::fs::remove_dir_all(&out);
    let t0 = Instant::now();
    let mut args: Vec<&std::ffi::OsStr> = vec!["validate".as_ref(), "--measured".as_ref()];
    args.push(table.as_os_str());
    args.extend(["--no-plots", "--no-history", "--json", "--out"].map(std::ffi::OsStr::new));
    args.push(out.as_os_str());
    args.extend(extra.iter().map(std::ffi::OsStr::new));
    let (o, mb) = common::cutface_peak_mb(&args, &tfile);
    let wall = t0.elapsed().as_secs_f64();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    (mb, wall, String::from_utf8_lossy(&o.stdout).into_owned())
}

const USER_EFFECTS: &str = r#"
[effect.temperature_softening]
factor = "1 - a * (temperature_c - 20)"
params.a = { value = 0, lo = -0.05, hi = 0.05, unit = "1/K" }

[effect.diameter_curvature]
factor = "1 + q * (diameter_mm - 8)^2"
params.q = { value = 0, lo = -0.05, hi = 0.05, unit = "1/mm2" }
"#;

fn main() {
    let reps = 7;
    let mut results = Vec::new();
    for blocks in [1usize, 4] {
        let d = Design {
            blocks,
            ..Design::default()
        };
        let t = synth::generate(
            &d,
            &[synth::hidden_builtin("rate_strengthening").unwrap()],
            7,
        )
        .unwrap();
        let data = Dataset::from_table(&t, &Roles::default()).unwrap();
        let mut spec: ModelSpec = d.model();
        spec.add_user_effects(parse_effects_toml(USER_EFFECTS, Path::new("bench.toml")).unwrap())
            .unwrap();
        for (threads, linearize) in [(1usize, false), (2, false), (2, true)] {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap();
            let opts = Options {
                linearize: Some(linearize),
                ..Options::default()
            };
            let mut times = Vec::new();
            let mut last = None;
            for _ in 0..reps {
                let t0 = Instant::now();
                let run = pool.install(|| validate(&data, &spec, &opts).unwrap());
                times.push(t0.elapsed().as_secs_f64());
                last = Some(run);
            }
            let r = last.unwrap().report;
            let c = r.candidates.as_ref().unwrap();
            assert_eq!(c.ranking.len(), 8, "8 candidates");
            assert_eq!(c.ranking[0].name, "rate_strengthening");
            results.push((
                data.n_rows(),
                threads,
                linearize,
                common::median(times),
                r.model_evaluations.0,
            ));
        }
    }
    println!(
        "validate: one run, 8 candidates (6 built-in + 2 formula), 5-fold CV, median of {reps}"
    );
    println!(
        "{:>6} {:>8} {:>12} {:>12} {:>14} {:>18}",
        "rows", "threads", "search on", "median s", "vs 2 s target", "model evaluations"
    );
    for (n, th, lin, m, ev) in results {
        let how = if lin { "linearised" } else { "exact" };
        println!(
            "{n:>6} {th:>8} {how:>12} {m:>12.3} {:>13.3}x {ev:>18}",
            m / 2.0
        );
    }

    let mb: usize = common::env_or("CUTFACE_BENCH_VALIDATE_MB", 50);
    if mb == 0 {
        return;
    }
    if !Path::new("/usr/bin/time").exists() {
        println!("validate memory: /usr/bin/time not found, skipped");
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let table = dir.path().join("big.csv");
    let rows = big_table(&table, mb);
    let size = std::fs::metadata(&table).unwrap().len() as f64 / 1e6;
    println!("\nvalidate memory: {size:.1} MB table, {rows} rows (bench.csv repeated)");
    println!(
        "{:>14} {:>14} {:>10} {:>16}",
        "run", "peak RSS MB", "wall s", "vs 1 GB target"
    );
    for (name, extra) in [("search", &[][..]), ("--no-search", &["--no-search"][..])] {
        let (peak, wall, report) = validate_peak(&table, extra);
        assert!(report.contains("\"rows_used\""), "a report");
        println!(
            "{name:>14} {peak:>14.0} {wall:>10.1} {:>15.2}x",
            peak / 1000.0
        );
    }
}
