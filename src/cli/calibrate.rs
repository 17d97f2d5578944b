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
    /// Scenario file (TOML) with a test (`[shear]`, `[bend]`, `[tension]`, `[compression]` or a
    /// cut); its strengths are the starting point. Repeat it, each with its own
    /// `--target-force` and `--adjust`, for a joint calibration of one set of strengths on
    /// several tests (the first file's strengths are the start).
    #[arg(long, required = true)]
    config: Vec<PathBuf>,
    /// Target peak force, N (the study's bench: 27.82); one per `--config`, in order.
    #[arg(long, required = true)]
    target_force: Vec<f64>,
    /// Relative tolerance.
    #[arg(long, default_value_t = 0.05)]
    tolerance: f64,
    /// Which strengths to scale (default both); with several `--config`, one per test, in
    /// order (e.g. `normal` on the bending test, `shear` on the shear box).
    #[arg(long, value_enum)]
    adjust: Vec<AdjustArg>,
    /// Largest number of runs (per test and round in a joint calibration).
    #[arg(long, default_value_t = 10)]
    max_runs: usize,
    /// Largest number of rounds of a joint calibration (each test in turn).
    #[arg(long, default_value_t = 6)]
    max_rounds: usize,
    /// Worker threads (overrides `[simulation] threads`).
    #[arg(long)]
    threads: Option<usize>,
    /// Output folder: calibrated.toml, calibration.csv.
    #[arg(long, default_value = "calibration")]
    out: PathBuf,
}

fn adjust_of(a: AdjustArg) -> Adjust {
    match a {
        AdjustArg::Both => Adjust::Both,
        AdjustArg::Normal => Adjust::Normal,
        AdjustArg::Shear => Adjust::Shear,
    }
}

pub fn run(a: CalibrateArgs) -> anyhow::Result<ExitCode> {
    for f in &a.target_force {
        if !(*f > 0.0 && f.is_finite()) {
            bail!("--target-force must be a positive number of newtons, got {f}");
        }
    }
    if a.target_force.len() != a.config.len() {
        bail!(
            "--target-force: give one per --config ({} config(s), {} target(s))",
            a.config.len(),
            a.target_force.len()
        );
    }
    if !(a.adjust.is_empty() || a.adjust.len() == a.config.len()) {
        bail!(
            "--adjust: give one per --config ({} config(s), {} --adjust), or none for both",
            a.config.len(),
            a.adjust.len()
        );
    }
    if a.config.len() > 1 {
        return joint(a);
    }
    if !(a.tolerance > 0.0 && a.tolerance < 1.0) {
        bail!("--tolerance must be in (0, 1), got {}", a.tolerance);
    }
    if a.max_runs == 0 || a.threads == Some(0) {
        bail!("--max-runs and --threads must be at least 1");
    }
    // Checked before hours of runs, not after them.
    super::util::protect([a.config[0].as_path()]);
    cutface::safe_out::check_dir(&a.out, "--out")?;
    super::util::check_outputs(&[
        ("--out", Some(&a.out.join("calibrated.toml"))),
        ("--out", Some(&a.out.join("calibration.csv"))),
    ])?;
    let sf = ScenarioFile::load(&a.config[0])?;
    let opts = CalibrationOptions {
        target_n: a.target_force[0],
        tolerance: a.tolerance,
        adjust: a.adjust.first().copied().map_or(Adjust::Both, adjust_of),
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
        a.target_force[0],
        100.0 * last.error,
        a.out.join("calibrated.toml").display()
    );
    Ok(if c.converged {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(1)
    })
}

/// Several `--config`: one set of strengths calibrated on every test
/// ([`experiment::calibrate_joint`]); writes `calibrated_<stem>.toml` per test and one
/// `calibration.csv` (round, test, run).
fn joint(a: CalibrateArgs) -> anyhow::Result<ExitCode> {
    super::util::protect(a.config.iter().map(|p| p.as_path()));
    cutface::safe_out::check_dir(&a.out, "--out")?;
    let files = a
        .config
        .iter()
        .map(|p| ScenarioFile::load(p))
        .collect::<Result<Vec<_>, _>>()?;
    let names: Vec<String> = files
        .iter()
        .map(|f| {
            f.path
                .file_stem()
                .map(|s| s.to_string_lossy().into_owned())
                .unwrap_or_default()
        })
        .collect();
    let mut outputs: Vec<PathBuf> = names
        .iter()
        .map(|n| a.out.join(format!("calibrated_{n}.toml")))
        .collect();
    outputs.push(a.out.join("calibration.csv"));
    let checks: Vec<(&str, Option<&std::path::Path>)> = outputs
        .iter()
        .map(|p| ("--out", Some(p.as_path())))
        .collect();
    super::util::check_outputs(&checks)?;
    let targets: Vec<experiment::JointTarget> = files
        .iter()
        .zip(&names)
        .enumerate()
        .map(|(k, (f, n))| experiment::JointTarget {
            name: n.clone(),
            scenario: f.scenario.clone(),
            target_n: a.target_force[k],
            adjust: a.adjust.get(k).copied().map_or(Adjust::Both, adjust_of),
        })
        .collect();
    println!("round  test          run  σc EL–EL (Pa)  τc EL–EL (Pa)  peak (N)   error");
    let c = experiment::calibrate_joint(
        &targets,
        a.tolerance,
        a.max_rounds,
        a.max_runs,
        &mut |test, round, it| {
            println!(
                "{round:>5}  {test:<12}  {:>3}  {:<13.4e}  {:<13.4e}  {:<9.3}  {:+.2} %  ({:.0} s)",
                it.run,
                it.normal_strength_pa[0],
                it.shear_strength_pa[0],
                it.peak_n,
                100.0 * it.error,
                it.wall_s
            );
        },
        &mut |k, trial| {
            let threads = a.threads.unwrap_or(trial.simulation.threads);
            cutface::experiment::calibrate::measure_peak(trial, &files[k].base_dir(), threads)
        },
    )?;
    std::fs::create_dir_all(&a.out).with_context(|| format!("creating {}", a.out.display()))?;
    for (k, f) in files.iter().enumerate() {
        let sc = experiment::calibrate::with_strengths(&f.scenario, &c.scenario);
        let text = experiment::rewrite_strengths(&f.text, &sc, &f.path)?;
        cutface::table::write_atomic(&outputs[k], text.as_bytes())?;
    }
    let mut t = Table::new([
        "round",
        "test",
        "run",
        "scale",
        "normal_strength_el_el_pa",
        "shear_strength_el_el_pa",
        "peak_force_n",
        "error",
        "wall_s",
    ]);
    for st in &c.steps {
        for it in &st.iterations {
            t.rows.push(vec![
                st.round.to_string(),
                st.test.clone(),
                it.run.to_string(),
                fmt_f64(it.scale),
                fmt_f64(it.normal_strength_pa[0]),
                fmt_f64(it.shear_strength_pa[0]),
                fmt_f64(it.peak_n),
                fmt_f64(it.error),
                fmt_f64(it.wall_s),
            ]);
        }
    }
    t.write_csv(outputs.last().expect("the csv"))?;
    let p = c.scenario.bonds.params()[0];
    println!(
        "{} after {} round(s): σc {:.4e} Pa, τc {:.4e} Pa (EL–EL); {}",
        if c.converged {
            "converged"
        } else {
            "NOT converged"
        },
        c.steps.last().map_or(0, |s| s.round),
        p.normal_strength_pa,
        p.shear_strength_pa,
        c.errors
            .iter()
            .map(|(n, f, e)| format!("{n} {f:.3} N ({:+.2} %)", 100.0 * e))
            .collect::<Vec<_>>()
            .join(", ")
    );
    Ok(if c.converged {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(1)
    })
}
