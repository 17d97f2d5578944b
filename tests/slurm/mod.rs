//! The sweep on a real Slurm: `cluster.sh` starts a one-node cluster (slurmctld + slurmd from
//! the system's slurm-wlm, configured in a temp folder, loopback only, auth/none), submits a
//! 4-run plan as an array of 4 tasks plus the dependent merge job, cancels task 1 mid-run and
//! resubmits it; this test then checks the merged tables against a single-process run of the
//! same plan. Without Slurm (or without root, which slurmd needs to start jobs) it prints that
//! it was skipped and why; `CUTFACE_REQUIRE_SLURM=1` (set by `.ci/run` after installing
//! slurm-wlm) turns a skip into a failure.

use std::path::Path;
use std::process::Command;

use crate::plan::{assert_same_merged, write_plan};
use crate::util;
use cutface::table::Table;

#[test]
fn a_sweep_as_a_slurm_array_of_4_merges_to_the_single_process_tables() {
    let d = tempfile::tempdir().unwrap();
    let sweep = "blade_angle_deg=30,45,60,75";
    write_plan(d.path(), "single", sweep);
    let plan = write_plan(d.path(), "array", sweep);
    let work = d.path().join("cluster");
    std::fs::create_dir(&work).unwrap();
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/slurm/cluster.sh");
    // Shard 1 of 4 is index 1, the 45° run.
    let kill = "cut_small__blade_angle_deg_45";
    let o = Command::new("bash")
        .arg(&script)
        .arg(util::bin())
        .arg(&plan)
        .arg(d.path().join("array"))
        .arg(&work)
        .arg(kill)
        .output()
        .expect("run bash");
    let text = util::text(&o);
    if o.status.code() == Some(77) {
        let why = String::from_utf8_lossy(&o.stdout).trim().to_string();
        assert!(
            std::env::var_os("CUTFACE_REQUIRE_SLURM").is_none(),
            "Slurm test required but {why}"
        );
        // Written past the test harness's capture, so a skip is seen even when the test passes.
        use std::io::Write;
        let _ = writeln!(
            std::io::stderr(),
            "\nslurm::a_sweep_as_a_slurm_array_of_4_merges_to_the_single_process_tables {why}"
        );
        return;
    }
    assert!(o.status.success(), "{text}");
    println!("{text}");
    // After the cancel, the merge job listed the run as missing and counted only the others.
    let m: serde_json::Value =
        serde_json::from_slice(&std::fs::read(work.join("merge_after_kill.json")).unwrap())
            .unwrap();
    assert_eq!(m["missing"], serde_json::json!([kill]), "{m}\n{text}");
    assert_eq!(m["complete"].as_array().unwrap().len(), 3, "{m}");
    // After the resubmission, every run once.
    let res = Table::read_csv(&d.path().join("array/results.csv")).unwrap();
    assert_eq!(res.rows.len(), 4);
    let sc = Table::read_csv(&d.path().join("array/scores.csv")).unwrap();
    assert_eq!(sc.rows.len(), 8, "4 runs × 2 azimuths, none twice");
    // The runs were made by the array's tasks (shards of 4), not by one process.
    let tm = Table::read_csv(&d.path().join("array/timings.csv")).unwrap();
    assert_eq!(
        (0..4)
            .map(|k| tm.get(k, "ran_as").unwrap())
            .collect::<Vec<_>>(),
        ["shard 0/4", "shard 1/4", "shard 2/4", "shard 3/4"]
    );
    // The Slurm logs: 4 tasks, the resubmitted task, two merge jobs.
    let logs: Vec<String> = std::fs::read_dir(d.path().join("array/slurm"))
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    assert_eq!(
        logs.iter()
            .filter(|l| l.starts_with("cfxtest-merge_"))
            .count(),
        2,
        "{logs:?}"
    );
    assert_eq!(
        logs.iter().filter(|l| l.starts_with("cfxtest_")).count(),
        5,
        "{logs:?}"
    );
    // And the single-process run of the same plan: the same bytes.
    let o = util::run_in(d.path(), &["simulate", "--plan", "single.json"]);
    assert!(o.status.success(), "{}", util::text(&o));
    assert_same_merged(&d.path().join("single"), &d.path().join("array"));
}
