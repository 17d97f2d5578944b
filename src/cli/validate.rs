//! `cutface validate`: hold a model against measurements (see `cutface::validate`).

use anyhow::{bail, Context};
use clap::Args;
use cutface::model::{load_effects_file, ModelSpec};
use cutface::validate::save_plots;
use cutface::validate::{history, validate, Dataset, NoiseSpec, Options, Roles};
use std::path::PathBuf;
use std::process::ExitCode;

/// Arguments of `cutface validate`.
#[derive(Args, Debug)]
pub struct ValidateArgs {
    /// Measurements: any cutface table (scores, forces) or a CSV with condition, covariate
    /// and observable columns.
    #[arg(long, value_name = "FILE", required_unless_present_any = ["history", "synthesize"])]
    measured: Option<PathBuf>,
    /// The model: a model TOML file, `analytic` (the default), or `table:FILE` (predictions
    /// read from a table, e.g. a DEM sweep).
    #[arg(
        long,
        value_name = "FILE|analytic|table:FILE",
        default_value = "analytic"
    )]
    model: String,
    /// Add an effect to the model (built-in or declared in a model/effects file); repeatable.
    #[arg(long = "with", value_name = "NAME")]
    with: Vec<String>,
    /// A TOML file of user effects (`[effect.NAME]` with `factor = "..."` or `add = "..."`);
    /// they become candidates. Repeatable.
    #[arg(long, value_name = "FILE")]
    effects: Vec<PathBuf>,
    /// Try only these candidate effects (default: every effect not in the model). Repeatable.
    #[arg(long, value_name = "NAME")]
    candidate: Vec<String>,
    /// Do not search candidate effects.
    #[arg(long)]
    no_search: bool,
    /// Condition column (the join key); repeatable. Default: test, tool, blade_angle_deg, feed_m_s,
    /// rpm (those present).
    #[arg(long, value_name = "COLUMN")]
    condition: Vec<String>,
    /// Covariate column; repeatable. Default: every other numeric column that is not an
    /// observable or bookkeeping.
    #[arg(long, value_name = "COLUMN")]
    covariate: Vec<String>,
    /// Observable to compare; repeatable. Default: all the model predicts and the table has
    /// (a derived one, e.g. the resultant, is reported but not fitted).
    #[arg(long, value_name = "COLUMN")]
    observable: Vec<String>,
    /// Use only the rows where EXPR holds (`COLUMN OP VALUE` clauses joined by `&&`, e.g.
    /// "qc == ok"); repeatable, all must hold.
    #[arg(long = "where", value_name = "EXPR")]
    filter: Vec<String>,
    /// Folds of the cross-validation.
    #[arg(long, default_value_t = 5)]
    folds: usize,
    /// Level of the likelihood-ratio test (Holm-adjusted over the candidates).
    #[arg(long, default_value_t = 0.01)]
    level: f64,
    /// Seed of the fold assignment.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// State the noise as a relative SD (e.g. 0.05) instead of estimating it from replicates.
    #[arg(long, value_name = "FRACTION", conflicts_with = "sigma_abs")]
    sigma_rel: Option<f64>,
    /// State the noise as an absolute SD (in each observable's unit).
    #[arg(long, value_name = "VALUE")]
    sigma_abs: Option<f64>,
    /// Inequality observations (CSV: observable, left, relation, right, provenance), e.g.
    /// `peak_radial_n, tool=conventional blade_angle_deg=30, >, tool=modular
    /// blade_angle_deg=30`: scored as a hinge term in χ² (0 when the model meets it). Both
    /// conditions must be rows of the measurements (their values may be empty).
    #[arg(long, value_name = "FILE")]
    relations: Option<PathBuf>,
    /// Conditions not measured, to predict (CSV with the measured table's condition and
    /// covariate columns, no observables): when the supported candidates are not told apart,
    /// the report predicts the first and each rival there at their fits and says which
    /// condition and observable would tell them apart, and with how many measurements. A DEM
    /// model runs its simulation there (counted in the report).
    #[arg(long, value_name = "FILE", conflicts_with_all = ["synthesize", "history"])]
    probe: Option<PathBuf>,
    /// DEM models: instead of a validation, make "measurements" with the DEM itself for the
    /// conditions of this CSV (its columns are the condition columns), one row per condition
    /// and seed of `--synth-seeds`, with the `--hidden` DEM effects built in; written to
    /// `--synth-out`. For hidden-effect tests and for trying a design.
    #[arg(long, value_name = "CONDITIONS", requires = "synth_out")]
    synthesize: Option<PathBuf>,
    /// With --synthesize: a DEM effect and its parameter value(s) the measurements have and
    /// the model is not told about, `NAME=V1[,V2...]`; repeatable.
    #[arg(long, value_name = "NAME=VALUES", requires = "synthesize")]
    hidden: Vec<String>,
    /// With --synthesize: the packing seeds of the measurements (other seeds than the
    /// model's, so the model cannot reproduce their packings).
    #[arg(
        long,
        value_name = "LIST",
        default_value = "101,102,103",
        requires = "synthesize"
    )]
    synth_seeds: String,
    /// With --synthesize: relative measurement noise added on top of the packings' scatter.
    #[arg(
        long,
        value_name = "FRACTION",
        default_value_t = 0.0,
        requires = "synthesize"
    )]
    synth_noise: f64,
    /// With --synthesize: the measurements table to write (CSV).
    #[arg(long, value_name = "FILE", requires = "synthesize")]
    synth_out: Option<PathBuf>,
    /// DEM models: the run cache folder (default: the model file's `cache`, else `dem-cache`
    /// beside it). Runs are kept there by the fingerprint of their full scenario, so a second
    /// validation, a refit or a candidate search reuses every run already made.
    #[arg(long, value_name = "DIR")]
    cache: Option<PathBuf>,
    /// DEM models: make no run; write the runs the validation needs and the cache does not
    /// hold as a sweep plan into FILE (run it with `cutface simulate --plan FILE` or `cutface
    /// slurm --plan FILE`) and exit with status 3; run the same command again when they are
    /// made, until it finishes (status 0). Each round plans the runs the workbench can know it
    /// needs at that point (a Jacobian's columns, every candidate's profile points).
    #[arg(long, value_name = "FILE", conflicts_with_all = ["synthesize", "history"])]
    plan: Option<PathBuf>,
    /// Output folder for plots and the report (report.json).
    #[arg(long, value_name = "DIR", default_value = "validate_out")]
    out: PathBuf,
    /// Plot format.
    #[arg(long, value_parser = ["png", "svg"], default_value = "png")]
    plot_format: String,
    /// Do not write plots.
    #[arg(long)]
    no_plots: bool,
    /// History file (JSONL). Default: OUT/history.jsonl.
    #[arg(long, value_name = "FILE")]
    history_file: Option<PathBuf>,
    /// Do not append this run to the history.
    #[arg(long)]
    no_history: bool,
    /// Print the history of runs (error per run) and plot it, then exit.
    #[arg(long)]
    history: bool,
    /// Print the report as JSON (every figure) instead of text.
    #[arg(long)]
    json: bool,
    /// Worker threads (default: all cores).
    #[arg(long, value_name = "N")]
    threads: Option<usize>,
    /// Also write a self-contained HTML report of OUT (its history and plots) here, after the
    /// other outputs; needs the history in OUT/history.jsonl.
    #[arg(long, value_name = "FILE")]
    report: Option<PathBuf>,
}

/// Phase 1: checks that need no I/O.
fn check(a: &ValidateArgs) -> anyhow::Result<()> {
    if let Some(r) = &a.report {
        super::report::check_html(r, "--report")?;
    }
    if a.folds < 2 {
        bail!("--folds: needs at least 2, got {}", a.folds);
    }
    if !(a.level > 0.0 && a.level < 1.0) {
        bail!("--level: must lie in (0, 1), got {}", a.level);
    }
    if let Some(s) = a.sigma_rel {
        if !(s > 0.0 && s.is_finite()) {
            bail!("--sigma-rel: must be a positive fraction, got {s}");
        }
    }
    if let Some(s) = a.sigma_abs {
        if !(s > 0.0 && s.is_finite()) {
            bail!("--sigma-abs: must be positive, got {s}");
        }
    }
    if a.threads == Some(0) {
        bail!("--threads: must be at least 1");
    }
    for f in &a.filter {
        cutface::stats::RowFilter::parse(f, "--where")?;
    }
    Ok(())
}

/// The flag of a library parameter key (the library names its own keys, `folds`, `alpha`,
/// `with: NAME`; the user typed flags).
fn flag_of(key: &str) -> Option<String> {
    let (head, tail) = key.split_once(": ").unwrap_or((key, ""));
    let flag = match head {
        "folds" => "--folds",
        "alpha" => "--level",
        "with" => "--with",
        "observables" => "--observable",
        "candidates" => "--candidate",
        "cache" => "--cache",
        "plan" => "--plan",
        _ => return None,
    };
    Some(if tail.is_empty() {
        flag.to_string()
    } else {
        format!("{flag} {tail}")
    })
}

/// A library error with its parameter key replaced by the CLI flag that sets it.
fn as_flags(e: cutface::Error) -> cutface::Error {
    match e {
        cutface::Error::Param { key, msg } => match flag_of(&key) {
            Some(flag) => cutface::Error::Param { key: flag, msg },
            None => cutface::Error::Param { key, msg },
        },
        other => other,
    }
}

/// Each `--where` filter and the rows it left out.
type Filtered = Vec<(String, usize)>;

/// Phase 2: resolve files into the library configuration.
fn resolve(a: &ValidateArgs) -> anyhow::Result<(Dataset, ModelSpec, Options, Filtered)> {
    let measured = a.measured.as_ref().expect("required by clap");
    let mut table = cutface::table::Table::read_csv(measured)?;
    let mut filtered_out = Vec::new();
    for f in &a.filter {
        let (t, dropped) = cutface::stats::RowFilter::parse(f, "--where")?.apply(&table)?;
        filtered_out.push((f.clone(), dropped));
        table = t;
    }
    let mut spec = match a.model.as_str() {
        "analytic" => ModelSpec::analytic(),
        m if m.starts_with("table:") => ModelSpec::table(std::path::Path::new(&m[6..]))?,
        m => ModelSpec::load(std::path::Path::new(m))?,
    };
    let roles = Roles {
        conditions: (!a.condition.is_empty()).then(|| a.condition.clone()),
        model_conditions: spec.condition_columns(),
        covariates: (!a.covariate.is_empty()).then(|| a.covariate.clone()),
        observables: None,
    };
    let data = Dataset::from_table(&table, &roles)?;
    for f in &a.effects {
        spec.add_user_effects(load_effects_file(f)?)?;
    }
    if let Some(c) = &a.cache {
        spec.set_dem_cache(c).map_err(as_flags)?;
    }
    if let Some(p) = &a.plan {
        spec.set_dem_plan(p).map_err(as_flags)?;
    }
    spec.set_dem_progress(!a.json);
    for w in &a.with {
        spec.effect(w).map_err(as_flags)?;
    }
    // The probe's conditions: the measurements' and any other the model reads (a DEM model's
    // `[map]` column the measured tests lack: a cut's blade angle beside tensile tests).
    let probe = match &a.probe {
        Some(p) => Some(Dataset::probe_from(
            &cutface::table::Table::read_csv(p)?,
            &data,
            (!a.condition.is_empty()).then(|| a.condition.clone()),
            spec.condition_columns(),
        )?),
        None => None,
    };
    let opts = Options {
        probe,
        with: a.with.clone(),
        candidates: (!a.candidate.is_empty()).then(|| a.candidate.clone()),
        search: !a.no_search,
        folds: a.folds,
        alpha: a.level,
        seed: a.seed,
        noise: match (a.sigma_rel, a.sigma_abs) {
            (Some(r), _) => NoiseSpec::Relative(r),
            (_, Some(s)) => NoiseSpec::Absolute(s),
            _ => NoiseSpec::Estimate,
        },
        observables: (!a.observable.is_empty()).then(|| a.observable.clone()),
        relations: match &a.relations {
            Some(p) => cutface::validate::read_relations(p)?,
            None => Vec::new(),
        },
        ..Options::default()
    };
    Ok((data, spec, opts, filtered_out))
}

pub fn run(a: ValidateArgs) -> anyhow::Result<ExitCode> {
    check(&a)?;
    cutface::experiment::dem_model::register();
    if let Some(n) = a.threads {
        // Fails only when a pool already exists, which is harmless here.
        let _ = rayon::ThreadPoolBuilder::new()
            .num_threads(n)
            .build_global();
    }
    let hist = a
        .history_file
        .clone()
        .unwrap_or_else(|| a.out.join("history.jsonl"));
    if let Some(c) = &a.synthesize {
        return synthesize(&a, c);
    }
    if a.history {
        let entries = history::read(&hist)?;
        if a.json {
            println!("{}", serde_json::to_string_pretty(&entries)?);
        } else {
            print!("{}", history::text(&entries));
        }
        if !entries.is_empty() && !a.no_plots {
            let p = a.out.join(format!("history.{}", a.plot_format));
            cutface::validate::save_history_plot(&entries, &p)?;
            if !a.json {
                println!("wrote {}", p.display());
            }
        }
        return Ok(ExitCode::SUCCESS);
    }
    // Inputs are never replaced; the output folder is validate's own workspace when it holds
    // a previous run (report.json or history.jsonl): its report and plots are replaced and
    // the history appended to, run after run.
    super::util::protect(a.measured.as_deref());
    super::util::protect(a.effects.iter().map(PathBuf::as_path));
    super::util::protect(a.relations.as_deref());
    let model_file = a.model.strip_prefix("table:").unwrap_or(&a.model);
    if model_file != "analytic" {
        super::util::protect([std::path::Path::new(model_file)]);
    }
    cutface::safe_out::check_dir(&a.out, "--out")?;
    if a.out.join("report.json").is_file() || a.out.join("history.jsonl").is_file() {
        cutface::safe_out::own_dir(&a.out);
    }
    cutface::safe_out::check(&a.out.join("report.json"))?;
    super::util::check_outputs(&[("--report", a.report.as_deref())])?;
    if let Some(p) = &a.plan {
        check_plan_file(p)?;
    }
    let (data, spec, opts, filtered_out) = resolve(&a)?;
    let mut run = match validate(&data, &spec, &opts) {
        Ok(r) => r,
        // The runs are written down: not an error, not finished either.
        Err(cutface::Error::Pending(msg)) => {
            println!("validate: {msg}");
            return Ok(ExitCode::from(PENDING_EXIT));
        }
        Err(e) => return Err(anyhow::Error::from(as_flags(e)).context("validate")),
    };
    run.report.data.filtered_out = filtered_out;
    if !a.no_plots {
        for p in save_plots(&run, &a.out, &a.plot_format)? {
            run.report.plots.push(p.display().to_string());
        }
    }
    let entry = if a.no_history {
        None
    } else {
        Some(history::append(&hist, &run.report)?)
    };
    let mut json = serde_json::to_value(&run.report)?;
    if let Some(e) = &entry {
        json["history_entry"] = serde_json::to_value(e)?;
    }
    let mut text = serde_json::to_string_pretty(&json)?;
    text.push('\n');
    cutface::table::write_atomic(&a.out.join("report.json"), text.as_bytes())?;
    if a.json {
        print!("{text}");
    } else {
        print!("{}", run.report.text());
        if let Some(e) = entry {
            println!(
                "history: run {} appended to {} (cutface validate --history --out {})",
                e.run,
                hist.display(),
                a.out.display()
            );
        }
    }
    if let Some(r) = &a.report {
        super::report::write_report(std::slice::from_ref(&a.out), r)?;
        if !a.json {
            println!("wrote {}", r.display());
        }
    }
    Ok(ExitCode::SUCCESS)
}

/// Exit status of `validate --plan` when runs are pending (0: finished, 2: an error).
pub const PENDING_EXIT: u8 = 3;

/// `--plan FILE`: a new file, or the plan an earlier round of `validate --plan` wrote (which
/// the next round replaces); never an input or any other existing file.
fn check_plan_file(p: &std::path::Path) -> anyhow::Result<()> {
    let earlier_round = std::fs::read_to_string(p)
        .ok()
        .and_then(|t| serde_json::from_str::<serde_json::Value>(&t).ok())
        .is_some_and(|v| {
            v["format"].as_str() == Some(cutface::experiment::sweep::PLAN_FORMAT)
                && v["made_by"].as_str() == Some("validate")
        });
    if earlier_round {
        cutface::safe_out::record(p);
    }
    cutface::safe_out::check(p).map_err(|e| {
        anyhow::anyhow!(
            "--plan: {e}{}",
            if p.is_file() && !earlier_round {
                " (it is not a plan written by `validate --plan`)"
            } else {
                ""
            }
        )
    })?;
    cutface::safe_out::check_dir(
        p.parent().unwrap_or(std::path::Path::new(".")),
        "--plan's folder",
    )?;
    Ok(())
}

/// `--synthesize`: DEM measurements for the conditions of `conditions`.
fn synthesize(a: &ValidateArgs, conditions: &std::path::Path) -> anyhow::Result<ExitCode> {
    let out = a.synth_out.as_ref().expect("required by clap");
    super::util::protect([conditions, std::path::Path::new(&a.model)]);
    cutface::safe_out::check(out)?;
    let seeds: Vec<u64> = a
        .synth_seeds
        .split(',')
        .map(|t| {
            t.trim()
                .parse::<u64>()
                .map_err(|_| anyhow::anyhow!("--synth-seeds: `{t}` is not a whole number"))
        })
        .collect::<anyhow::Result<_>>()?;
    let mut hidden = Vec::new();
    for h in &a.hidden {
        let (name, vals) = h
            .split_once('=')
            .ok_or_else(|| anyhow::anyhow!("--hidden: `{h}`: expected NAME=V1[,V2...]"))?;
        let v: Vec<f64> = vals
            .split(',')
            .map(|t| {
                t.trim()
                    .parse::<f64>()
                    .ok()
                    .filter(|x| x.is_finite())
                    .ok_or_else(|| anyhow::anyhow!("--hidden {name}: `{t}` is not a number"))
            })
            .collect::<anyhow::Result<_>>()?;
        hidden.push((name.trim().to_string(), v));
    }
    let mut spec = ModelSpec::load(std::path::Path::new(&a.model))?;
    for f in &a.effects {
        spec.add_user_effects(load_effects_file(f)?)?;
    }
    if let Some(c) = &a.cache {
        spec.set_dem_cache(c).map_err(as_flags)?;
    }
    let cond = cutface::table::Table::read_csv(conditions)?;
    let t = cutface::experiment::dem_model::synthesize(
        &spec,
        &cond,
        &hidden,
        &seeds,
        a.synth_noise,
        a.seed,
    )
    .context("validate --synthesize")?;
    t.write_csv(out)?;
    println!(
        "wrote {} ({} rows: {} condition(s) × {} seed(s){})",
        out.display(),
        t.rows.len(),
        cond.rows.len(),
        seeds.len(),
        if hidden.is_empty() {
            String::new()
        } else {
            format!(", hidden {}", a.hidden.join(" "))
        }
    );
    Ok(ExitCode::SUCCESS)
}
