//! A plan as a Slurm job array: the `sbatch` script of [`job_script`] runs one shard of the
//! plan per array task (`$SLURM_ARRAY_TASK_ID` → `--shard K/N`, `$SLURM_CPUS_PER_TASK` → the
//! stepper threads) and submits, from its first task, the merge job that waits for every task
//! of the array (`--dependency=afterany`, so it also runs after a failed or cancelled task and
//! lists what is missing). Slurm's sbatch manual: <https://slurm.schedmd.com/sbatch.html>.

use std::path::{Path, PathBuf};

use super::plan::Plan;
use crate::error::{Error, Result};

/// Options of [`job_script`].
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct SlurmOptions {
    /// Array tasks (shards), 1 to the plan's runs. Default 1 (`cutface slurm`: one per run).
    pub shards: usize,
    /// CPUs per task (`--cpus-per-task`), the threads of each run. Default 1.
    pub cpus: usize,
    /// Partition (`--partition`); none: the cluster's default.
    pub partition: Option<String>,
    /// Time limit per task (`--time`, Slurm's `[D-]HH:MM:SS`, `MM`, …); none: the partition's.
    pub time: Option<String>,
    /// The cutface binary the tasks run (absolute; on a shared file system). Default
    /// `cutface`, which [`job_script`] refuses (`cutface slurm`: the running binary).
    pub cutface: PathBuf,
    /// Job name (`--job-name`); the merge job gets `-merge` appended. Default `cutface`.
    pub job_name: String,
}

impl Default for SlurmOptions {
    fn default() -> Self {
        SlurmOptions {
            shards: 1,
            cpus: 1,
            partition: None,
            time: None,
            cutface: PathBuf::from("cutface"),
            job_name: "cutface".to_string(),
        }
    }
}

/// The folder below the plan's output folder that the tasks' logs go to
/// (`<job>_<array job>_<task>.out`, `<job>-merge_<job>.out`).
pub fn log_dir(plan: &Plan) -> PathBuf {
    plan.out.join("slurm")
}

/// A word quoted for the shell (POSIX single quotes).
fn sh(s: &str) -> String {
    format!("'{}'", s.replace('\'', r"'\''"))
}

fn sh_path(p: &Path) -> Result<String> {
    p.to_str().map(sh).ok_or_else(|| {
        Error::param(
            "slurm",
            format!(
                "{} is not valid UTF-8; a job script cannot name it",
                p.display()
            ),
        )
    })
}

/// Checks the options against the plan; errors name the flag.
fn check(plan: &Plan, o: &SlurmOptions) -> Result<()> {
    let n = plan.runs.len();
    if n == 0 {
        return Err(Error::param("--plan", "the plan has no runs"));
    }
    if o.shards == 0 || o.shards > n {
        return Err(Error::param(
            "--shards",
            format!(
                "{} shards for {n} run(s): give 1…{n} (a shard without runs would idle)",
                o.shards
            ),
        ));
    }
    if o.cpus == 0 {
        return Err(Error::param("--cpus", "must be at least 1"));
    }
    let plain = |flag: &str, v: &str, ok: &dyn Fn(char) -> bool, what: &str| {
        if v.is_empty() || !v.chars().all(ok) {
            Err(Error::param(flag, format!("`{v}`: {what}")))
        } else {
            Ok(())
        }
    };
    if let Some(p) = &o.partition {
        plain(
            "--partition",
            p,
            &|c| c.is_ascii_alphanumeric() || matches!(c, '_' | '-' | '.' | ','),
            "a partition name is letters, digits and _ - . (a comma between several)",
        )?;
    }
    if let Some(t) = &o.time {
        plain(
            "--time",
            t,
            &|c| c.is_ascii_digit() || matches!(c, ':' | '-'),
            "a Slurm time is MM, MM:SS, HH:MM:SS, D-HH, D-HH:MM or D-HH:MM:SS",
        )?;
    }
    plain(
        "--job-name",
        &o.job_name,
        &|c| c.is_ascii_alphanumeric() || matches!(c, '_' | '-' | '.'),
        "a job name is letters, digits and _ - .",
    )?;
    if !o.cutface.is_absolute() {
        return Err(Error::param(
            "--cutface",
            format!("{} must be an absolute path", o.cutface.display()),
        ));
    }
    Ok(())
}

/// The `sbatch` script of `plan` (read from `plan_path`, absolute) as an array of
/// `o.shards` tasks plus the dependent merge job. Deterministic: same inputs, same bytes.
pub fn job_script(plan_path: &Path, plan: &Plan, o: &SlurmOptions) -> Result<String> {
    check(plan, o)?;
    if !plan_path.is_absolute() {
        return Err(Error::param(
            "--plan",
            format!("{} must be an absolute path", plan_path.display()),
        ));
    }
    let bin = sh_path(&o.cutface)?;
    let pf = sh_path(plan_path)?;
    let logs = log_dir(plan);
    let mut common = Vec::new();
    if let Some(p) = &o.partition {
        common.push(format!("--partition={p}"));
    }
    if let Some(t) = &o.time {
        common.push(format!("--time={t}"));
    }
    let mut s = String::new();
    let mut line = |l: &str| {
        s.push_str(l);
        s.push('\n');
    };
    line("#!/bin/bash");
    line(&format!(
        "# Written by `cutface slurm` for the plan {} ({} run(s) in {} shard(s)).",
        plan_path.display(),
        plan.runs.len(),
        o.shards
    ));
    line("# Submit:   sbatch THIS_SCRIPT    (each array task runs one shard of the plan; the");
    line("#           first task submits the merge job, which waits for every task)");
    line("# Redo one shard (killed, timed out): sbatch --array=K THIS_SCRIPT");
    line(&format!(
        "# Merge by hand at any time: {} simulate --plan {} --merge",
        o.cutface.display(),
        plan_path.display()
    ));
    line(&format!("#SBATCH --job-name={}", o.job_name));
    line(&format!("#SBATCH --array=0-{}", o.shards - 1));
    line("#SBATCH --ntasks=1");
    line(&format!("#SBATCH --cpus-per-task={}", o.cpus));
    for c in &common {
        line(&format!("#SBATCH {c}"));
    }
    line(&format!(
        "#SBATCH --output={}",
        logs.join("%x_%A_%a.out").display()
    ));
    line("set -euo pipefail");
    line(&format!("CUTFACE={bin}"));
    line(&format!("PLAN={pf}"));
    line(&format!("SHARDS={}", o.shards));
    // The merge job is submitted once per submission: by the array's lowest task on its first
    // start (a requeued task does not submit it again). It runs `afterany`, so it also reports
    // on an array with failed or cancelled tasks.
    let merge_cmd = format!("{bin} simulate --plan {pf} --merge");
    let mut sub = vec![
        "sbatch".to_string(),
        "--parsable".to_string(),
        format!("--job-name={}-merge", o.job_name),
        "--dependency=afterany:\"${SLURM_ARRAY_JOB_ID}\"".to_string(),
        "--ntasks=1".to_string(),
        "--cpus-per-task=1".to_string(),
    ];
    sub.extend(common.iter().cloned());
    sub.push(format!(
        "--output={}",
        sh(&logs.join("%x_%j.out").display().to_string())
    ));
    sub.push(format!("--wrap={}", sh(&merge_cmd)));
    line(
        "if [ \"${SLURM_ARRAY_TASK_ID}\" = \"${SLURM_ARRAY_TASK_MIN}\" ] && \
         [ \"${SLURM_RESTART_COUNT:-0}\" = 0 ]; then",
    );
    line(&format!(
        "  {} || echo \"cutface: could not submit the merge job; merge by hand\" >&2",
        sub.join(" ")
    ));
    line("fi");
    line(
        "exec \"$CUTFACE\" simulate --plan \"$PLAN\" --shard \"${SLURM_ARRAY_TASK_ID}/${SHARDS}\" \
         --threads \"${SLURM_CPUS_PER_TASK:-1}\" --jobs 1",
    );
    Ok(s)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::experiment::sweep::{expand, Plan};
    use crate::experiment::{Scenario, ScenarioFile};

    fn plan(runs: usize) -> Plan {
        let sc = Scenario::parse(
            Path::new("cut_small.toml"),
            crate::experiment::cut::DEMO_SCENARIO,
        )
        .unwrap();
        let sf = ScenarioFile {
            scenario: sc,
            path: "cut_small.toml".into(),
            text: String::new(),
        };
        let values = (0..runs)
            .map(|k| format!("{}", 30 + 5 * k))
            .collect::<Vec<_>>();
        let axes = vec![format!("blade_angle_deg={}", values.join(","))
            .parse()
            .unwrap()];
        let cases = expand(&[sf], &axes).unwrap();
        Plan::new(
            &cases,
            &axes,
            &crate::section::Params::default(),
            Path::new("/shared/sweep"),
        )
    }

    #[test]
    fn the_job_script_maps_array_tasks_to_shards_and_submits_one_merge() {
        let p = plan(6);
        let o = SlurmOptions {
            shards: 4,
            cpus: 2,
            partition: Some("short".into()),
            time: Some("0-01:30:00".into()),
            cutface: "/opt/cutface/bin/cutface".into(),
            job_name: "blade".into(),
        };
        let s = job_script(Path::new("/shared/plan.json"), &p, &o).unwrap();
        for want in [
            "#SBATCH --array=0-3\n",
            "#SBATCH --cpus-per-task=2\n",
            "#SBATCH --partition=short\n",
            "#SBATCH --time=0-01:30:00\n",
            "#SBATCH --output=/shared/sweep/slurm/%x_%A_%a.out\n",
            "--shard \"${SLURM_ARRAY_TASK_ID}/${SHARDS}\"",
            "--threads \"${SLURM_CPUS_PER_TASK:-1}\"",
            "SHARDS=4\n",
            "PLAN='/shared/plan.json'\n",
            "--dependency=afterany:\"${SLURM_ARRAY_JOB_ID}\"",
            "--wrap=''\\''/opt/cutface/bin/cutface'\\'' simulate --plan '\\''/shared/plan.json'\\'' --merge'",
        ] {
            assert!(s.contains(want), "{want}\n---\n{s}");
        }
        assert_eq!(s.matches("sbatch --parsable").count(), 1);
        // Same inputs, same bytes.
        assert_eq!(
            s,
            job_script(Path::new("/shared/plan.json"), &p, &o).unwrap()
        );
    }

    #[test]
    fn bad_slurm_options_name_their_flag() {
        let p = plan(2);
        let ok = SlurmOptions {
            shards: 2,
            cutface: "/bin/cutface".into(),
            ..SlurmOptions::default()
        };
        let pf = Path::new("/p.json");
        assert!(job_script(pf, &p, &ok).is_ok());
        for (o, flag) in [
            (
                SlurmOptions {
                    shards: 3,
                    ..ok.clone()
                },
                "--shards",
            ),
            (
                SlurmOptions {
                    shards: 0,
                    ..ok.clone()
                },
                "--shards",
            ),
            (
                SlurmOptions {
                    cpus: 0,
                    ..ok.clone()
                },
                "--cpus",
            ),
            (
                SlurmOptions {
                    partition: Some("a b".into()),
                    ..ok.clone()
                },
                "--partition",
            ),
            (
                SlurmOptions {
                    time: Some("1h; rm -rf /".into()),
                    ..ok.clone()
                },
                "--time",
            ),
            (
                SlurmOptions {
                    cutface: "cutface".into(),
                    ..ok.clone()
                },
                "--cutface",
            ),
        ] {
            let e = job_script(pf, &p, &o).unwrap_err().to_string();
            assert!(e.contains(flag), "{flag}: {e}");
        }
        assert!(job_script(Path::new("p.json"), &p, &ok).is_err());
    }

    #[test]
    fn quoting_survives_quotes_in_paths() {
        assert_eq!(sh("a'b"), r"'a'\''b'");
        assert_eq!(sh("/x y/z"), "'/x y/z'");
    }
}
