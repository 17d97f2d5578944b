//! Helpers shared by the bench binaries (each includes this file with
//! `#[path = "common.rs"] mod common;`; not every bench uses every helper).
#![allow(dead_code)]

/// The environment variable `name` parsed as `T`, or `default` when it is unset or not a `T`.
pub fn env_or<T: std::str::FromStr>(name: &str, default: T) -> T {
    std::env::var(name)
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(default)
}

/// This process's peak resident set (VmHWM), MB; NaN where /proc is not there.
pub fn peak_rss_mb() -> f64 {
    let s = std::fs::read_to_string("/proc/self/status").unwrap_or_default();
    s.lines()
        .find(|l| l.starts_with("VmHWM:"))
        .and_then(|l| l.split_whitespace().nth(1))
        .and_then(|v| v.parse::<f64>().ok())
        .map_or(f64::NAN, |kb| kb / 1024.0)
}

/// The median of `v` (for an even count the upper of the two middle values).
pub fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

/// CPU time this process has used so far (user + system, all its threads), s; NaN where
/// /proc is not there. From `/proc/self/stat` (fields 14 and 15, in clock ticks of 1/100 s:
/// Linux's user-visible `USER_HZ`), so it resolves 10 ms. On a shared machine it is steadier
/// than the wall clock: a thread the scheduler parks costs wall time, not CPU time.
pub fn cpu_seconds() -> f64 {
    let s = std::fs::read_to_string("/proc/self/stat").unwrap_or_default();
    // The command name (field 2) is in parentheses and may hold spaces: count after it.
    let Some(rest) = s.rfind(')').map(|k| &s[k + 1..]) else {
        return f64::NAN;
    };
    let f: Vec<&str> = rest.split_whitespace().collect();
    // `rest` starts at field 3 (state): utime is field 14, stime 15.
    match (
        f.get(11).and_then(|v| v.parse::<f64>().ok()),
        f.get(12).and_then(|v| v.parse::<f64>().ok()),
    ) {
        (Some(u), Some(k)) => (u + k) / 100.0,
        _ => f64::NAN,
    }
}

/// This process's resident set now (VmRSS), MB; NaN where /proc is not there.
pub fn rss_mb() -> f64 {
    let s = std::fs::read_to_string("/proc/self/status").unwrap_or_default();
    s.lines()
        .find(|l| l.starts_with("VmRSS:"))
        .and_then(|l| l.split_whitespace().nth(1))
        .and_then(|v| v.parse::<f64>().ok())
        .map_or(f64::NAN, |kb| kb / 1024.0)
}

/// Runs this build's `cutface` with `args` under `/usr/bin/time -f %M -o time_file` and
/// returns its output and its peak resident set, MB.
pub fn cutface_peak_mb(
    args: &[&std::ffi::OsStr],
    time_file: &std::path::Path,
) -> (std::process::Output, f64) {
    let o = std::process::Command::new("/usr/bin/time")
        .args(["-f", "%M", "-o"])
        .arg(time_file)
        .arg(env!("CARGO_BIN_EXE_cutface"))
        .args(args)
        .output()
        .expect("run /usr/bin/time cutface");
    let kb: f64 = std::fs::read_to_string(time_file)
        .expect("/usr/bin/time's output")
        .lines()
        .last()
        .and_then(|l| l.trim().parse().ok())
        .expect("a peak in KB on the time file's last line");
    (o, kb / 1024.0)
}

/// Runs a peer-comparison script, `python3 tests/bench/SCRIPT --out OUT --cutface EXE` plus
/// `extra` arguments, from the source tree with the release binary (which must be built:
/// `cargo build --release`), and exits with its status. OUT is `$BENCH_OUT`, else
/// `target/DEFAULT_OUT`. The benches that compare cutface with Yade and LAMMPS are these scripts.
pub fn run_peer_script(script: &str, default_out: &str, extra: &[String]) -> ! {
    let root = std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let exe = root.join("target/release/cutface");
    if !exe.is_file() {
        eprintln!("build the binary first: cargo build --release");
        std::process::exit(1);
    }
    let out = std::env::var("BENCH_OUT")
        .map(std::path::PathBuf::from)
        .unwrap_or_else(|_| root.join("target").join(default_out));
    let status = std::process::Command::new("python3")
        .current_dir(&root)
        .arg(root.join("tests/bench").join(script))
        .arg("--out")
        .arg(&out)
        .arg("--cutface")
        .arg(&exe)
        .args(extra)
        .status()
        .expect("python3 runs");
    std::process::exit(status.code().unwrap_or(1));
}
