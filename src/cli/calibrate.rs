//! `cutface calibrate`: tune the bond strengths until the shear test's peak force meets a
//! target; prints each run and writes the calibrated scenario.

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::{bail, Context};
use cutface::experiment;

use cutface::experiment::{Adjust, CalibrationOptions, ScenarioFile};
use cutface::table::{fmt_f64, Table};

/// Which strengths to adjust.
#[derive(clap::ValueEnum, Clone, Copy, Debug)]
enum AdjustArg {
    /// σc and τc together.
    Both,
    /// σc only.
    Normal,
    /// τc only.
    Shear,
}

/// Arguments of `cutface calibrate`.
#[derive(clap::Args, Debug)]
pub struct CalibrateArgs {
    /// Scenario file (TOML) with a `[shear]` test; its strengths are the starting point.
    #[arg(long)]
    config: PathBuf,
    /// Target peak force, N (the study's bench: 27.82).
    #[arg(long)]
    target_force: f64,
    /// Relative tolerance.
    #[arg(long, default_value_t = 0.05)]
    tolerance: f64,
    /// Which strengths to scale.
    #[arg(long, value_enum, default_value = "both")]
    adjust: AdjustArg,
    /// Largest number of shear-test runs.
    #[arg(long, default_value_t = 10)]
    max_runs: usize,
    /// Worker threads (overrides `[simulation] threads`).
    #[arg(long)]
    threads: Option<usize>,
    /// Output folder: calibrated.toml, calibration.csv.
    #[arg(long, default_value = "calibration")]
    out: PathBuf,
}

pub fn run(a: CalibrateArgs) -> anyhow::Result<ExitCode> {
    if !(a.target_force > 0.0 && a.target_force.is_finite()) {
        bail!(
            "--target-force must be a positive number of newtons, got {}",
            a.target_force
        );
    }
    if !(a.tolerance > 0.0 && a.tolerance < 1.0) {
        bail!("--tolerance must be in (0, 1), got {}", a.tolerance);
    }
    if a.max_runs == 0 || a.threads == Some(0) {
        bail!("--max-runs and --threads must be at least 1");
    }
    // Checked before hours of runs, not after them.
    super::util::protect([a.config.as_path()]);
    cutface::safe_out::check_dir(&a.out, "--out")?;
    super::util::check_outputs(&[
        ("--out", Some(&a.out.join("calibrated.toml"))),
        ("--out", Some(&a.out.join("calibration.csv"))),
    ])?;
    let sf = ScenarioFile::load(&a.config)?;
    let opts = CalibrationOptions {
        target_n: a.target_force,
        tolerance: a.tolerance,
        adjust: match a.adjust {
            AdjustArg::Both => Adjust::Both,
            AdjustArg::Normal => Adjust::Normal,
            AdjustArg::Shear => Adjust::Shear,
        },
        max_runs: a.max_runs,
        threads: a.threads.unwrap_or(sf.scenario.simulation.threads),
    };
    println!("run  scale      σc EL–EL (Pa)  τc EL–EL (Pa)  peak (N)   error");
    let c = experiment::calibrate(&sf.scenario, &sf.base_dir(), &opts, &mut |it| {
        println!(
            "{:>3}  {:<9.4}  {:<13.4e}  {:<13.4e}  {:<9.3}  {:+.2} %  ({:.0} s)",
            it.run,
            it.scale,
            it.normal_strength_pa[0],
            it.shear_strength_pa[0],
            it.peak_n,
            100.0 * it.error,
            it.wall_s
        );
    })?;
    std::fs::create_dir_all(&a.out).with_context(|| format!("creating {}", a.out.display()))?;
    let text = experiment::rewrite_strengths(&sf.text, &c.scenario, &sf.path)?;
    cutface::table::write_atomic(&a.out.join("calibrated.toml"), text.as_bytes())?;
    let mut t = Table::new([
        "run",
        "scale",
        "normal_strength_el_el_pa",
        "normal_strength_el_ip_pa",
        "normal_strength_ip_ip_pa",
        "shear_strength_el_el_pa",
        "shear_strength_el_ip_pa",
        "shear_strength_ip_ip_pa",
        "peak_force_n",
        "error",
        "wall_s",
    ]);
    for it in &c.iterations {
        let mut row = vec![it.run.to_string(), fmt_f64(it.scale)];
        row.extend(it.normal_strength_pa.iter().map(|v| fmt_f64(*v)));
        row.extend(it.shear_strength_pa.iter().map(|v| fmt_f64(*v)));
        row.extend([fmt_f64(it.peak_n), fmt_f64(it.error), fmt_f64(it.wall_s)]);
        t.rows.push(row);
    }
    t.write_csv(&a.out.join("calibration.csv"))?;
    let last = c.last();
    println!(
        "{} after {} run(s): peak {:.3} N vs target {:.3} N ({:+.2} %); wrote {}",
        if c.converged {
            "converged"
        } else {
            "NOT converged"
        },
        c.iterations.len(),
        last.peak_n,
        a.target_force,
        100.0 * last.error,
        a.out.join("calibrated.toml").display()
    );
    Ok(if c.converged {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(1)
    })
}
