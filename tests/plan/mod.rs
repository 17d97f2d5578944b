//! Sweeps as plans: a plan file, shards and single indexes of it run in separate processes into
//! one shared folder, a merge byte-identical to the single-process run, a shard killed mid-run
//! and run again (nothing counted twice), and the CLI's refusals. The Slurm job array of the
//! same plan is in `tests/slurm/`.

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use crate::util;
use cutface::table::Table;

/// The merged outputs that must be the same bytes whoever made the runs (timings.csv records
/// the machine and the shard, so it is the one that differs).
pub const MERGED: [&str; 7] = [
    "results.csv",
    "results.json",
    "scores.csv",
    "merge.json",
    "force_curves.png",
    "peak_forces.png",
    "face_ra_c.png",
];

/// Writes the plan `<name>.json` of the small stalk's sweep `sweep` into `dir`, output folder
/// `dir/<name>`.
pub fn write_plan(dir: &Path, name: &str, sweep: &str) -> PathBuf {
    let cfg = util::fixtures().join("scenarios/cut_small.toml");
    let plan = format!("{name}.json");
    let o = util::run_in(
        dir,
        &[
            "simulate",
            "--config",
            cfg.to_str().unwrap(),
            "--sweep",
            sweep,
            "--plan",
            &plan,
            "--out",
            name,
        ],
    );
    assert!(o.status.success(), "{}", util::text(&o));
    dir.join(plan)
}

fn read(p: &Path) -> Vec<u8> {
    std::fs::read(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

/// Asserts that every merged output of `a` is the same bytes in `b`.
pub fn assert_same_merged(a: &Path, b: &Path) {
    for f in MERGED {
        assert!(
            read(&a.join(f)) == read(&b.join(f)),
            "{f} differs between {} and {}",
            a.display(),
            b.display()
        );
    }
}

fn run_ok(dir: &Path, args: &[&str]) -> String {
    let o = util::run_in(dir, args);
    assert!(o.status.success(), "{args:?}: {}", util::text(&o));
    format!(
        "{}{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    )
}

/// Plan of 3 runs; one process runs all of it, another set of processes runs shard 0/2,
/// then index 1 and index 2 (each its own process, in the other plan's folder); their merge
/// is the single-process run's bytes. The plan's rows are the sweep's (same names, same
/// order as `--config --sweep` run directly; checked against a direct sweep too).
#[test]
fn shards_and_indexes_merge_to_the_single_process_bytes() {
    let d = tempfile::tempdir().unwrap();
    let sweep = "blade_angle_deg=30,50,75";
    let a = write_plan(d.path(), "a", sweep);
    write_plan(d.path(), "b", sweep);
    // The plan: 3 runs addressable by index, each with its two fingerprints.
    let v: serde_json::Value = serde_json::from_slice(&read(&a)).unwrap();
    assert_eq!(v["format"], "cutface sweep plan 1");
    let runs = v["runs"].as_array().unwrap();
    assert_eq!(runs.len(), 3);
    for (k, r) in runs.iter().enumerate() {
        assert_eq!(r["index"], k);
        assert_eq!(r["fingerprint"].as_str().unwrap().len(), 16);
        assert_eq!(r["scenario_fingerprint"].as_str().unwrap().len(), 16);
    }
    assert_eq!(runs[1]["name"], "cut_small__blade_angle_deg_50");
    assert_eq!(
        Path::new(v["out"].as_str().unwrap()),
        cutface::safe_out::normalise(&d.path().join("a"))
    );
    // Nothing ran.
    assert!(!d.path().join("a/runs").exists());
    let all = run_ok(d.path(), &["simulate", "--plan", "a.json"]);
    assert!(
        all.contains("3 run(s) (0 skipped as finished, 0 failed)"),
        "{all}"
    );
    let s0 = run_ok(
        d.path(),
        &["simulate", "--plan", "b.json", "--shard", "0/2"],
    );
    // Shard 0 of 2 is indexes 0 and 2 (round robin).
    assert!(s0.contains("[1/3] cut_small__blade_angle_deg_30"), "{s0}");
    assert!(s0.contains("[3/3] cut_small__blade_angle_deg_75"), "{s0}");
    assert!(!s0.contains("deg_50"), "{s0}");
    assert!(
        !d.path().join("b/results.csv").exists(),
        "a shard merges nothing"
    );
    // A merge now has the two runs and lists the third as missing (exit 1).
    let o = util::run_in(d.path(), &["simulate", "--plan", "b.json", "--merge"]);
    assert_eq!(o.status.code(), Some(1), "{}", util::text(&o));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("missing run cut_small__blade_angle_deg_50"),
        "{err}"
    );
    let t = Table::read_csv(&d.path().join("b/results.csv")).unwrap();
    assert_eq!(t.rows.len(), 2);
    let m: serde_json::Value =
        serde_json::from_slice(&read(&d.path().join("b/merge.json"))).unwrap();
    assert_eq!(
        m["missing"],
        serde_json::json!(["cut_small__blade_angle_deg_50"])
    );
    // Index 1 runs the missing one; index 2 is already complete, so it is skipped.
    run_ok(d.path(), &["simulate", "--plan", "b.json", "--index", "1"]);
    let i2 = run_ok(d.path(), &["simulate", "--plan", "b.json", "--index", "2"]);
    assert!(i2.contains("(finished earlier, skipped)"), "{i2}");
    let merged = run_ok(
        d.path(),
        &[
            "simulate", "--plan", "b.json", "--merge", "--report", "b.html",
        ],
    );
    assert!(
        merged.contains("3 of 3 run(s) complete, 0 failed, 0 missing"),
        "{merged}"
    );
    // --report with --merge writes the sweep's page (it was once ignored without a word).
    let html = String::from_utf8(read(&d.path().join("b.html"))).unwrap();
    for run in ["deg_30", "deg_50", "deg_75"] {
        assert!(
            html.contains(&format!("cut_small__blade_angle_{run}")),
            "{run}"
        );
    }
    assert!(html.contains("<svg"), "the sweep's figures are inline SVG");
    assert_same_merged(&d.path().join("a"), &d.path().join("b"));
    // Who ran what is in timings.csv, not in the results.
    let tm = Table::read_csv(&d.path().join("b/timings.csv")).unwrap();
    assert_eq!(
        (0..3)
            .map(|k| tm.get(k, "ran_as").unwrap())
            .collect::<Vec<_>>(),
        ["shard 0/2", "index 1", "shard 0/2"]
    );
    let res = Table::read_csv(&d.path().join("b/results.csv")).unwrap();
    assert!(res.require("wall_s").is_err(), "no timings in the results");
    // The same sweep run directly (no plan) writes the same tables.
    let cfg = util::fixtures().join("scenarios/cut_small.toml");
    run_ok(
        d.path(),
        &[
            "simulate",
            "--config",
            cfg.to_str().unwrap(),
            "--sweep",
            sweep,
            "--out",
            "c",
        ],
    );
    assert_same_merged(&d.path().join("a"), &d.path().join("c"));
}

/// The "done when": a shard killed (SIGKILL) in the middle of a run leaves no result
/// that a merge would count; run again, the shard redoes only that run, and the merge has
/// every run exactly once, the same bytes as the single-process run.
#[test]
fn a_shard_killed_mid_run_and_run_again_completes_the_sweep_with_nothing_counted_twice() {
    let d = tempfile::tempdir().unwrap();
    let sweep = "blade_angle_deg=30,75";
    write_plan(d.path(), "a", sweep);
    write_plan(d.path(), "b", sweep);
    run_ok(d.path(), &["simulate", "--plan", "a.json"]);
    run_ok(
        d.path(),
        &["simulate", "--plan", "b.json", "--shard", "0/2"],
    );
    // Shard 1/2 is the 75° run: kill it once its folder has its first file.
    let killed = "cut_small__blade_angle_deg_75";
    let mut child = Command::new(util::bin())
        .args(["simulate", "--plan", "b.json", "--shard", "1/2"])
        .current_dir(d.path())
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let started = d.path().join("b/runs").join(killed).join("tool_start.stl");
    let t = Instant::now();
    while !started.exists() {
        assert!(
            t.elapsed() < Duration::from_secs(120),
            "the shard never started"
        );
        std::thread::sleep(Duration::from_millis(20));
    }
    child.kill().unwrap();
    child.wait().unwrap();
    let dir = d.path().join("b/runs").join(killed);
    assert!(dir.is_dir(), "the killed run left its folder");
    assert!(
        !dir.join("result.json").exists(),
        "killed before its end (the run takes seconds)"
    );
    let o = util::run_in(d.path(), &["simulate", "--plan", "b.json", "--merge"]);
    assert_eq!(o.status.code(), Some(1), "{}", util::text(&o));
    let t1 = Table::read_csv(&d.path().join("b/results.csv")).unwrap();
    assert_eq!(t1.rows.len(), 1, "the half run is not counted");
    assert_eq!(t1.get(0, "run"), Some("cut_small__blade_angle_deg_30"));
    let s1 = Table::read_csv(&d.path().join("b/scores.csv")).unwrap();
    assert_eq!(s1.rows.len(), 2, "one run × 2 azimuths");
    // Both shards again: shard 0 skips its finished run, shard 1 redoes the killed one.
    let again0 = run_ok(
        d.path(),
        &["simulate", "--plan", "b.json", "--shard", "0/2"],
    );
    assert!(again0.contains("1 skipped as finished"), "{again0}");
    let again1 = run_ok(
        d.path(),
        &["simulate", "--plan", "b.json", "--shard", "1/2"],
    );
    assert!(
        again1.contains("0 skipped as finished, 0 failed"),
        "{again1}"
    );
    run_ok(d.path(), &["simulate", "--plan", "b.json", "--merge"]);
    let t2 = Table::read_csv(&d.path().join("b/results.csv")).unwrap();
    assert_eq!(t2.rows.len(), 2);
    let s2 = Table::read_csv(&d.path().join("b/scores.csv")).unwrap();
    assert_eq!(s2.rows.len(), 4, "2 runs × 2 azimuths, none twice");
    assert_same_merged(&d.path().join("a"), &d.path().join("b"));
}

/// Bad uses of plans are refused with one line naming the flag or the file.
#[test]
fn bad_plan_use_is_refused_with_a_clear_message() {
    let d = tempfile::tempdir().unwrap();
    write_plan(d.path(), "a", "blade_angle_deg=30,75");
    let cfg = util::fixtures().join("scenarios/cut_small.toml");
    let cfg = cfg.to_str().unwrap();
    std::fs::write(d.path().join("not_a_plan.json"), "{\"runs\": []}").unwrap();
    for (args, msg) in [
        (
            vec!["simulate", "--plan", "a.json", "--shard", "2/2"],
            "--shard",
        ),
        (
            vec!["simulate", "--plan", "a.json", "--shard", "x"],
            "expected K/N",
        ),
        (
            vec!["simulate", "--plan", "a.json", "--index", "2"],
            "past the plan's last run",
        ),
        (
            vec!["simulate", "--plan", "a.json", "--out", "x"],
            "a plan fixes its runs",
        ),
        (
            vec!["simulate", "--config", cfg, "--shard", "0/2"],
            "need --plan",
        ),
        (
            vec!["simulate", "--config", cfg, "--plan", "p.json", "--merge"],
            "without --config",
        ),
        (
            vec![
                "simulate", "--config", cfg, "--seeds", "2", "--plan", "p.json",
            ],
            "packed in rings",
        ),
        (
            vec!["simulate", "--plan", "not_a_plan.json"],
            "not a sweep plan",
        ),
        (vec!["simulate", "--plan", "missing.json"], "missing.json"),
        (
            vec![
                "simulate", "--plan", "a.json", "--shard", "0/2", "--report", "r.html",
            ],
            "give --report with",
        ),
        (
            vec![
                "simulate",
                "--config",
                cfg,
                "--sweep",
                "blade_angle_deg=30,75",
                "--plan",
                "p.json",
                "--report",
                "r.html",
            ],
            "nothing to report yet",
        ),
        (
            vec![
                "slurm", "--plan", "a.json", "--out", "j.sh", "--shards", "3",
            ],
            "--shards",
        ),
        (
            vec!["slurm", "--plan", "a.json", "--out", "j.sh", "--time", "1h"],
            "--time",
        ),
    ] {
        let o = util::run_in(d.path(), &args);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {}", util::text(&o));
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(err.contains(msg), "{args:?}: {err}");
        assert_eq!(err.trim().lines().count(), 1, "{args:?}: {err}");
    }
    // A plan already written is not replaced without --force.
    let o = util::run_in(
        d.path(),
        &[
            "simulate",
            "--config",
            cfg,
            "--sweep",
            "blade_angle_deg=30",
            "--plan",
            "a.json",
            "--out",
            "a",
        ],
    );
    assert_eq!(o.status.code(), Some(2), "{}", util::text(&o));
    assert!(String::from_utf8_lossy(&o.stderr).contains("--force"));
    // The job script of a good plan: 2 tasks by default (one per run).
    let out = run_ok(d.path(), &["slurm", "--plan", "a.json", "--out", "job.sh"]);
    assert!(out.contains("2 array task(s) over 2 run(s)"), "{out}");
    let s = std::fs::read_to_string(d.path().join("job.sh")).unwrap();
    assert!(s.contains("#SBATCH --array=0-1\n"), "{s}");
    assert!(d.path().join("a/slurm").is_dir(), "the log folder is made");
}
