//! `cutface simulate`: run a DEM scenario from a TOML file and write its outputs — the shear
//! test, a free run, or the cutting test; with `--sweep` (or several `--config`) a parameter
//! sweep of cutting runs.

use std::io::IsTerminal;
use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::{bail, Context};
use cutface::experiment;
use cutface::experiment::cut::{self, CaseOptions};
use cutface::experiment::sweep::{self as sw, SweepAxis, SweepOptions};
use cutface::experiment::{RunOptions, RunStatus, ScenarioFile};
use cutface::section::Params;
use cutface::sim::names;

/// Arguments of `cutface simulate`.
#[derive(clap::Args, Debug)]
pub struct SimulateArgs {
    /// Scenario file (TOML), e.g. fixtures/scenarios/shear.toml or cut.toml; repeat it to
    /// sweep several cutting scenarios together (e.g. cut.toml and cut_conventional.toml).
    #[arg(long, required = true)]
    config: Vec<PathBuf>,
    /// Output folder (created): force.csv, summary.json, broken_bonds.csv, particles.dump,
    /// bonds.dump, particles.pvd, vtp/.
    #[arg(long, default_value = "sim-out")]
    out: PathBuf,
    /// Worker threads (overrides `[simulation] threads`).
    #[arg(long)]
    threads: Option<usize>,
    /// Instead of one run: the shear test at its blade speed and at half of it; passes when
    /// the peak force changes by less than 3 %. Writes speed_check.json.
    #[arg(long)]
    speed_check: bool,
    /// Sweep a numeric parameter of the cutting scenario(s): `KEY=START:STOP:STEP` or
    /// `KEY=V1,V2,...`; KEY is a field name found once in the scenario (`blade_angle_deg`) or
    /// a dotted path (`cut.rpm`). Repeat for a grid. Runs go into OUT/runs/<name>/; finished
    /// runs are skipped when the sweep is run again.
    #[arg(long)]
    sweep: Vec<String>,
    /// Runs at a time in a sweep (default: the cores divided by the threads per run).
    #[arg(long)]
    jobs: Option<usize>,
    /// Re-run finished runs of a sweep instead of skipping them.
    #[arg(long)]
    no_resume: bool,
    /// Instead of a run: write the scenario's particles and bonds (as built at t = 0) to
    /// OUT/particles.txt and OUT/bonds.txt, the tables `[geometry] format = "table"` reads —
    /// the same stalk for another code (tests/bench/blade_yade.py) or a later run.
    #[arg(long)]
    write_geometry: bool,
    /// Run even when the estimate asks for confirmation (over 10⁹ steps, or more threads
    /// than the machine has cores).
    #[arg(long)]
    yes: bool,
    /// The section pipeline's parameters for scoring the cut faces: the same flags, defaults
    /// and meaning as `score`.
    #[command(flatten)]
    section: super::score::SectionArgs,
}

pub fn run(a: SimulateArgs) -> anyhow::Result<ExitCode> {
    if a.threads == Some(0) {
        bail!("--threads must be at least 1");
    }
    let section = a.section.to_params()?;
    let axes: Vec<SweepAxis> = a
        .sweep
        .iter()
        .map(|s| s.parse::<SweepAxis>())
        .collect::<Result<_, _>>()?;
    if a.jobs == Some(0) {
        bail!("--jobs must be at least 1");
    }
    super::util::protect(a.config.iter().map(PathBuf::as_path));
    let is_sweep = !axes.is_empty() || a.config.len() > 1;
    if is_sweep && !a.no_resume && a.out.join("runs").is_dir() {
        // A sweep folder is the sweep's own: run again, it skips the finished runs and
        // rewrites its merged tables (README: resuming a sweep).
        cutface::safe_out::check_dir(&a.out, "--out")?;
        cutface::safe_out::own_dir(&a.out);
    } else {
        // Checked before the run, not after it: a finished run is never replaced by accident.
        cutface::safe_out::check_run_dir(&a.out)?;
    }
    if is_sweep {
        if a.speed_check {
            bail!("--speed-check runs one shear scenario; it does not combine with --sweep or several --config");
        }
        return sweep(&a, &axes, section);
    }
    let config = a.config[0].clone();
    let sf = ScenarioFile::load(&config)?;
    if a.write_geometry {
        let built = experiment::build_system(&sf.scenario, &sf.base_dir())
            .with_context(|| format!("{}", config.display()))?;
        let (atoms, bonds) = cutface::sim::geometry_tables(&built.system);
        std::fs::create_dir_all(&a.out).with_context(|| format!("creating {}", a.out.display()))?;
        cutface::table::write_atomic(&a.out.join("particles.txt"), atoms.as_bytes())?;
        cutface::table::write_atomic(&a.out.join("bonds.txt"), bonds.as_bytes())?;
        println!(
            "wrote {} particles and {} bonds to {}",
            built.system.particles.len(),
            built.system.bonds.intact_count(),
            a.out.display()
        );
        return Ok(ExitCode::SUCCESS);
    }
    let threads = a.threads.unwrap_or(sf.scenario.simulation.threads);
    let est = experiment::preflight(&sf.scenario, &sf.base_dir(), threads, a.yes)
        .map_err(yes_flag)
        .with_context(|| format!("{}", config.display()))?;
    eprintln!("{}: {est}", config.display());
    if sf.scenario.tool.is_some() {
        if a.speed_check {
            bail!(
                "--speed-check is for the shear test; {} is a cutting scenario",
                config.display()
            );
        }
        return cut_once(&sf, &a.out, threads, section);
    }
    if a.speed_check {
        let c = experiment::speed_check(&sf.scenario, &sf.base_dir(), threads)?;
        println!(
            "blade {:.4} m/s: peak {:.3} N; {:.4} m/s: peak {:.3} N; change {:.2} % ({})",
            c.speed_m_s,
            c.peak_n,
            0.5 * c.speed_m_s,
            c.peak_half_n,
            100.0 * c.relative_change,
            if c.relative_change < 0.03 {
                "< 3 %: the speed may be used"
            } else {
                "≥ 3 %: too fast"
            }
        );
        std::fs::create_dir_all(&a.out).with_context(|| format!("creating {}", a.out.display()))?;
        let text = serde_json::to_string_pretty(&c)?;
        cutface::table::write_atomic(&a.out.join("speed_check.json"), text.as_bytes())?;
        return Ok(if c.relative_change < 0.03 {
            ExitCode::SUCCESS
        } else {
            ExitCode::from(1)
        });
    }
    let mut prep = experiment::prepare(&sf.scenario, &sf.base_dir())?;
    let bar = std::io::stderr().is_terminal().then(|| {
        let b = indicatif::ProgressBar::new(1_000_000);
        b.set_style(
            indicatif::ProgressStyle::with_template(
                "{elapsed_precise} [{wide_bar}] {msg} ETA {eta}",
            )
            .expect("valid template"),
        );
        b
    });
    let mut cb = |t: f64, end: f64| {
        if let Some(b) = &bar {
            b.set_position((1e6 * t / end).min(1e6) as u64);
            b.set_message(format!("t = {:.3} ms / {:.3} ms", 1e3 * t, 1e3 * end));
        }
    };
    let mut opts = RunOptions::from_scenario(&sf.scenario);
    opts.threads = threads;
    opts.snapshot_dir = Some(&a.out);
    opts.progress = Some(&mut cb);
    eprintln!(
        "{}: {} particles, {} bonds, {} walls, dt = {:.3e} s (limit {:.3e} s), {} thread(s)",
        config.display(),
        prep.system.particles.len(),
        prep.system.bonds.len(),
        prep.system.walls.len(),
        prep.system.params.dt_s,
        prep.limits.limit_s(),
        threads
    );
    let r = experiment::run(&mut prep, opts)?;
    if let Some(b) = &bar {
        b.finish_and_clear();
    }
    experiment::write_results(&a.out, &sf.scenario, &prep, &r)?;
    println!(
        "peak force {:.3} N at travel {:.4} mm (t = {:.3} ms); bonds broken {} of {} ({} tensile, {} shear)",
        r.peak_force_n,
        1e3 * r.travel_at_peak_m,
        1e3 * r.time_at_peak_s,
        r.run.bonds_broken,
        r.run.bonds_initial,
        r.run.bonds_broken_tensile,
        r.bonds_broken_shear
    );
    println!(
        "{} steps in {:.2} s: {:.3e} particle-steps/s; outputs in {} ({}, {}, {}, {}, {})",
        r.run.steps,
        r.run.wall_s,
        r.run.particle_steps_per_s,
        a.out.display(),
        names::FORCE_CSV,
        names::SUMMARY_JSON,
        names::BROKEN_BONDS_CSV,
        names::PARTICLES_DUMP,
        names::BONDS_DUMP
    );
    match r.run.status {
        RunStatus::Completed => Ok(ExitCode::SUCCESS),
        RunStatus::NonFinite(m) | RunStatus::Unstable(m) => {
            eprintln!("cutface: {m}");
            Ok(ExitCode::from(1))
        }
    }
}

fn progress_bar() -> Option<indicatif::ProgressBar> {
    std::io::stderr().is_terminal().then(|| {
        let b = indicatif::ProgressBar::new(1_000_000);
        b.set_style(
            indicatif::ProgressStyle::with_template(
                "{elapsed_precise} [{wide_bar}] {msg} ETA {eta}",
            )
            .expect("valid template"),
        );
        b
    })
}

fn cell<'a>(row: &'a [(String, String)], k: &str) -> &'a str {
    row.iter()
        .find(|(c, _)| c == k)
        .map(|(_, v)| v.as_str())
        .unwrap_or("")
}

/// One cutting run into `out`.
fn cut_once(
    sf: &ScenarioFile,
    out: &std::path::Path,
    threads: usize,
    section: Params,
) -> anyhow::Result<ExitCode> {
    let name = sf
        .path
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "cut".into());
    let bar = progress_bar();
    let mut cb = |t: f64, end: f64| {
        if let Some(b) = &bar {
            b.set_position((1e6 * t / end).min(1e6) as u64);
            b.set_message(format!("t = {:.3} ms / {:.3} ms", 1e3 * t, 1e3 * end));
        }
    };
    let conditions = cut::conditions(&sf.scenario);
    eprintln!("{}: cutting test, {} thread(s)", sf.path.display(), threads);
    let o = cut::run_case(
        &sf.scenario,
        &sf.base_dir(),
        out,
        &name,
        &conditions,
        CaseOptions {
            threads,
            section,
            progress: Some(&mut cb),
        },
    )?;
    if let Some(b) = &bar {
        b.finish_and_clear();
    }
    let r = &o.result;
    println!(
        "{} tool, {} particles, {} bonds, dt = {:.3e} s: peak radial {:.3} N, tangential {:.3} N, resultant {:.3} N at {:.3} ms after contact; energy {:.4} J",
        o.fixture.kind,
        r.run.particles,
        r.run.bonds_initial,
        r.run.dt_s,
        r.peaks.radial_n,
        r.peaks.tangential_n,
        r.peaks.resultant_n,
        1e3 * r.peaks.time_to_peak_s,
        r.energy_j
    );
    println!(
        "fracture {} (separating bonds {}: {:.0} % at the blade, {:.0} % near the clamps); bonds broken {} of {}; {} floating particles, {} loose on the face; face Ra_c {} µm ({} faces scored)",
        r.fracture.mode.name(),
        r.fracture.separating_bonds,
        100.0 * r.fracture.separating_blade_frac,
        100.0 * r.fracture.separating_clamp_frac,
        r.run.bonds_broken,
        r.run.bonds_initial,
        r.fracture.floating_particles,
        cell(&o.row, "loose_particles"),
        short(cell(&o.row, "ra_c_um")),
        cell(&o.row, "faces_scored"),
    );
    println!(
        "{} steps in {:.2} s: {:.3e} particle-steps/s; outputs in {} ({}, {}, {}, scores.csv, faces/, {}, {})",
        r.run.steps,
        r.run.wall_s,
        r.run.particle_steps_per_s,
        out.display(),
        names::FORCE_CSV,
        names::SUMMARY_JSON,
        names::BROKEN_BONDS_CSV,
        names::PARTICLES_DUMP,
        names::BONDS_DUMP
    );
    let failed_faces = o.scores.iter().filter(|s| s.outcome.is_err()).count();
    for s in o.scores.iter().filter_map(|s| s.outcome.as_ref().err()) {
        eprintln!("cutface: face not scored: {s}");
    }
    match &r.run.status {
        RunStatus::Completed if failed_faces == 0 => Ok(ExitCode::SUCCESS),
        RunStatus::Completed => Ok(ExitCode::from(1)),
        RunStatus::NonFinite(m) | RunStatus::Unstable(m) => {
            eprintln!("cutface: {m}");
            Ok(ExitCode::from(1))
        }
    }
}

/// A sweep of cutting runs into `a.out`.
fn sweep(a: &SimulateArgs, axes: &[SweepAxis], section: Params) -> anyhow::Result<ExitCode> {
    let configs = a
        .config
        .iter()
        .map(|p| ScenarioFile::load(p))
        .collect::<Result<Vec<_>, _>>()?;
    let cases = sw::expand(&configs, axes)?;
    let threads = a.threads.unwrap_or(1);
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    let jobs = a.jobs.unwrap_or((cores / threads).max(1));
    let mut total_s = 0.0;
    for c in &cases {
        let base = c
            .config
            .parent()
            .map(std::path::Path::to_path_buf)
            .unwrap_or_default();
        let est = experiment::preflight(&c.scenario, &base, threads * jobs.min(cases.len()), a.yes)
            .map_err(yes_flag)
            .with_context(|| format!("sweep run {}", c.name))?;
        total_s += est.wall_s;
    }
    eprintln!(
        "sweep estimate: {} run(s), about {:.0} s of run time in all at {} thread(s) per run",
        cases.len(),
        total_s,
        threads
    );
    eprintln!(
        "sweep: {} run(s) of {} scenario file(s), {} at a time, {} thread(s) each; outputs in {}",
        cases.len(),
        configs.len(),
        jobs.min(cases.len()),
        threads,
        a.out.display()
    );
    let report = |c: &sw::CaseReport| {
        let r = &c.row;
        if let Some(e) = &c.error {
            eprintln!("[{}/{}] {}: FAILED: {e}", c.index + 1, c.total, c.name);
        } else {
            eprintln!(
                "[{}/{}] {}{}: peak radial {} N, tangential {} N, resultant {} N; {}; Ra_c {} µm ({:.1} s)",
                c.index + 1,
                c.total,
                c.name,
                if c.skipped { " (finished earlier, skipped)" } else { "" },
                short(cell(r, "peak_radial_n")),
                short(cell(r, "peak_tangential_n")),
                short(cell(r, "peak_resultant_n")),
                cell(r, "fracture_mode"),
                short(cell(r, "ra_c_um")),
                c.wall_s
            );
        }
    };
    let rep = sw::run_sweep(
        &cases,
        axes,
        &SweepOptions {
            out: a.out.clone(),
            jobs,
            threads,
            section,
            resume: !a.no_resume,
            on_done: Some(&report),
        },
    )?;
    let failed = rep.cases.iter().filter(|c| c.error.is_some()).count();
    let skipped = rep.cases.iter().filter(|c| c.skipped).count();
    println!(
        "{} run(s) ({} skipped as finished, {} failed) in {:.1} s; results in {}, {}; figures {}",
        rep.cases.len(),
        skipped,
        failed,
        rep.wall_s,
        a.out.join("results.csv").display(),
        a.out.join("scores.csv").display(),
        rep.figures
            .iter()
            .map(|p| p.display().to_string())
            .collect::<Vec<_>>()
            .join(", ")
    );
    Ok(if failed == 0 {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(1)
    })
}

/// A number cell shortened to 3 decimals for the progress lines.
fn short(s: &str) -> String {
    s.parse::<f64>()
        .map(|v| format!("{v:.3}"))
        .unwrap_or_else(|_| s.to_string())
}

/// The preflight's "confirm to run it anyway" names the flag that confirms.
fn yes_flag(e: cutface::Error) -> anyhow::Error {
    match e {
        cutface::Error::Param { key, msg } if key == "simulation" => {
            anyhow::anyhow!("{msg} (pass --yes)")
        }
        e => e.into(),
    }
}
