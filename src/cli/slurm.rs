//! `cutface slurm`: a sweep plan as a Slurm job array (one task per shard) plus the dependent
//! merge job, written as one `sbatch` script.

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::Context;
use cutface::experiment::sweep::{self as sw, slurm, SlurmOptions};

/// Arguments of `cutface slurm`.
#[derive(clap::Args, Debug)]
pub struct SlurmArgs {
    /// The plan (written by `cutface simulate --config … --sweep … --plan FILE`).
    #[arg(long)]
    plan: PathBuf,
    /// The job script to write; submit it with `sbatch FILE`.
    #[arg(long)]
    out: PathBuf,
    /// Array tasks, one shard each (default: one per run of the plan).
    #[arg(long)]
    shards: Option<usize>,
    /// CPUs per task: the threads of each run.
    #[arg(long, default_value_t = 1)]
    cpus: usize,
    /// Partition (default: the cluster's default partition).
    #[arg(long)]
    partition: Option<String>,
    /// Time limit per task, in Slurm's format (`HH:MM:SS`, `D-HH:MM:SS`, minutes).
    #[arg(long)]
    time: Option<String>,
    /// Job name (default: `cutface-` and the plan file's stem).
    #[arg(long)]
    job_name: Option<String>,
    /// The cutface binary the tasks run (default: this one). It and the plan's folders must
    /// be on a file system every node sees, under the same path.
    #[arg(long)]
    cutface: Option<PathBuf>,
}

pub fn run(a: SlurmArgs) -> anyhow::Result<ExitCode> {
    if a.cpus == 0 {
        anyhow::bail!("--cpus must be at least 1");
    }
    if a.shards == Some(0) {
        anyhow::bail!("--shards must be at least 1");
    }
    cutface::safe_out::protect(&a.plan);
    let plan = sw::Plan::read(&a.plan)?;
    let plan_path = std::path::absolute(&a.plan)
        .with_context(|| format!("{}: its absolute path", a.plan.display()))?;
    let cutface = match &a.cutface {
        Some(p) => std::path::absolute(p).with_context(|| format!("--cutface {}", p.display()))?,
        None => std::env::current_exe().context("the path of this cutface binary")?,
    };
    let stem = a
        .plan
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "plan".into());
    let job_name = a.job_name.clone().unwrap_or_else(|| {
        let safe: String = stem
            .chars()
            .map(|c| {
                if c.is_ascii_alphanumeric() || matches!(c, '_' | '-' | '.') {
                    c
                } else {
                    '_'
                }
            })
            .collect();
        format!("cutface-{safe}")
    });
    let opts = SlurmOptions {
        shards: a.shards.unwrap_or(plan.runs.len()),
        cpus: a.cpus,
        partition: a.partition.clone(),
        time: a.time.clone(),
        cutface,
        job_name,
    };
    let script = sw::job_script(&plan_path, &plan, &opts)?;
    let logs = slurm::log_dir(&plan);
    // sbatch does not make the folder of --output; a task without it would log nowhere.
    cutface::safe_out::check_dir(&logs, "the log folder")?;
    std::fs::create_dir_all(&logs).with_context(|| format!("creating {}", logs.display()))?;
    cutface::table::write_atomic(&a.out, script.as_bytes())?;
    println!(
        "{}: {} array task(s) over {} run(s), {} CPU(s) each, then a merge job; submit with \
         `sbatch {}`; logs in {}",
        a.out.display(),
        opts.shards,
        plan.runs.len(),
        opts.cpus,
        a.out.display(),
        logs.display()
    );
    Ok(ExitCode::SUCCESS)
}
