//! The sweep's runner: runs a plan's cases (all, or a shard's share) in parallel, each into its
//! own folder of the run store ([`super::store`]), skipping runs already complete (resume);
//! [`merge`] then builds the results, scores and timings tables and the figures from whatever
//! the store holds. A single-process sweep is the two in a row, so it and a merge of the same
//! runs made by shards on other machines write the same bytes.

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;
use std::time::Instant;

use super::figures;
use super::plan::{fingerprint, scenario_fingerprint, Case, SweepAxis};
use super::store::{self, RanBy, Stored, TIMING_COLUMNS};
use crate::error::{Error, Result};
use crate::experiment::cut::{self, CaseOptions, RESULT_COLUMNS};
use crate::experiment::{Progress, ProgressThrottle};
use crate::section;
use crate::table::{fmt_f64, write_atomic, Table};

/// Options of [`run_sweep`].
pub struct SweepOptions<'a> {
    /// Output folder: `runs/<name>/` per run, `results.csv`/`.json`, `scores.csv`, figures.
    pub out: PathBuf,
    /// Runs at a time.
    pub jobs: usize,
    /// Stepper threads per run.
    pub threads: usize,
    /// Section pipeline parameters (those of `cutface score`).
    pub section: section::Params,
    /// Skip runs whose `result.json` matches their configuration.
    pub resume: bool,
    /// Called as each run finishes (from the worker that ran it).
    pub on_done: Option<&'a (dyn Fn(&CaseReport) + Sync)>,
    /// What this process runs (`all`, a shard `K/N`, an index), recorded in `timings.csv`.
    pub ran_as: String,
    /// A running cut's progress (its name, and the simulated time, force and ETA so far),
    /// from the worker that runs it, at most every [`RunProgress::every_s`] of wall time.
    pub progress: Option<RunProgress<'a>>,
}

/// How a sweep reports its running cuts' progress (see [`SweepOptions::progress`]).
#[derive(Clone, Copy)]
pub struct RunProgress<'a> {
    /// Wall-clock seconds between two reports of one run; the first comes after as long.
    pub every_s: f64,
    /// Called with the run's name and its progress.
    pub report: &'a (dyn Fn(&str, &Progress) + Sync),
}

/// How one run of a sweep went.
#[derive(Debug, Clone)]
pub struct CaseReport {
    /// Its index in the sweep.
    pub index: usize,
    /// Number of runs in the sweep.
    pub total: usize,
    /// Run name.
    pub name: String,
    /// Its results row (conditions, results).
    pub row: Vec<(String, String)>,
    /// Skipped: already finished.
    pub skipped: bool,
    /// Why it failed, if it did.
    pub error: Option<String>,
    /// Wall time, s.
    pub wall_s: f64,
}

/// What a sweep (or a merge) produced.
#[derive(Debug)]
pub struct SweepReport {
    /// The results table: one row per complete or failed run, in plan order; no timings.
    pub results: Table,
    /// Every rendered face's scores row.
    pub scores: Table,
    /// `run`, `wall_s`, `particle_steps_per_s`, `host`, `ran_as` per run in `results`.
    pub timings: Table,
    /// Per run run by this process, in sweep order (empty for a merge).
    pub cases: Vec<CaseReport>,
    /// Names of the runs complete.
    pub complete: Vec<String>,
    /// Names of the runs that failed.
    pub failed: Vec<String>,
    /// Names of the runs with no result (not run, running, killed).
    pub missing: Vec<String>,
    /// Figures written.
    pub figures: Vec<PathBuf>,
    /// Wall time, s.
    pub wall_s: f64,
}

/// The condition cells of a case: run, config, the scenario's conditions, then the swept keys
/// that are not among them.
fn case_conditions(case: &Case, axes: &[String]) -> Vec<(String, String)> {
    let mut c = vec![
        ("run".to_string(), case.name.clone()),
        (
            "config".to_string(),
            case.config
                .file_name()
                .map(|s| s.to_string_lossy().into_owned())
                .unwrap_or_default(),
        ),
    ];
    c.extend(cut::conditions(&case.scenario));
    for a in axes {
        if c.iter().any(|(k, _)| k == a) {
            continue;
        }
        let v = case
            .swept
            .iter()
            .find(|(k, _)| k == a)
            .map(|(_, v)| fmt_f64(*v))
            .unwrap_or_default();
        c.push((a.clone(), v));
    }
    c
}

/// The key `--seeds` sweeps: runs that differ only in it are replicates of one condition.
pub const SEED_KEY: &str = "stalk.seed";

/// The per-condition summary of a sweep, `summary.csv`.
pub const SUMMARY_CSV: &str = "summary.csv";

/// Result columns that describe the run rather than measure the stalk.
const BOOKKEEPING: [&str; 4] = ["steps", "dt_s", "simulated_s", "bonds_initial"];

/// One row per condition (the rows of `results` sharing the values of `conditions`; seeds are
/// replicates), in order of first appearance: the condition cells, `runs` (rows), `n` (rows
/// with `status` ok), then for every numeric result column its `_mean` and `_sd` (sample SD,
/// empty with one run) over the ok rows, and `fracture_modes` (each mode with its count).
pub fn condition_summary(results: &Table, conditions: &[String]) -> Table {
    let ok = |r: usize| results.get(r, "status") == Some("ok");
    // The numeric result columns: not a condition, not bookkeeping, and a number in every ok
    // row that has a value.
    let measures: Vec<&String> = results
        .columns
        .iter()
        .filter(|c| {
            !conditions.contains(c)
                && c.as_str() != "run"
                && c.as_str() != SEED_KEY
                && !BOOKKEEPING.contains(&c.as_str())
        })
        .filter(|c| {
            let vals: Vec<&str> = (0..results.rows.len())
                .filter(|&r| ok(r))
                .filter_map(|r| results.get(r, c))
                .filter(|v| !v.is_empty())
                .collect();
            !vals.is_empty()
                && vals
                    .iter()
                    .all(|v| matches!(crate::table::parse_cell(v), Ok(Some(x)) if x.is_finite()))
        })
        .collect();
    let mut cols: Vec<String> = conditions.to_vec();
    cols.push("runs".into());
    cols.push("n".into());
    for m in &measures {
        cols.push(format!("{m}_mean"));
        cols.push(format!("{m}_sd"));
    }
    let has_modes = results.col("fracture_mode").is_some();
    if has_modes {
        cols.push("fracture_modes".into());
    }
    let mut groups: Vec<(Vec<String>, Vec<usize>)> = Vec::new();
    for r in 0..results.rows.len() {
        let key: Vec<String> = conditions
            .iter()
            .map(|c| results.get(r, c).unwrap_or("").to_string())
            .collect();
        match groups.iter_mut().find(|(k, _)| *k == key) {
            Some((_, rows)) => rows.push(r),
            None => groups.push((key, vec![r])),
        }
    }
    let mut t = Table::new(cols);
    for (key, rows) in groups {
        let good: Vec<usize> = rows.iter().copied().filter(|&r| ok(r)).collect();
        let mut row = key;
        row.push(rows.len().to_string());
        row.push(good.len().to_string());
        for m in &measures {
            let v: Vec<f64> = good
                .iter()
                .filter_map(|&r| results.get(r, m))
                .filter_map(|c| crate::table::parse_cell(c).ok().flatten())
                .collect();
            let n = v.len() as f64;
            if v.is_empty() {
                row.push(String::new());
                row.push(String::new());
                continue;
            }
            let mean = v.iter().sum::<f64>() / n;
            row.push(fmt_f64(mean));
            row.push(if v.len() > 1 {
                let ss: f64 = v.iter().map(|x| (x - mean).powi(2)).sum();
                fmt_f64((ss / (n - 1.0)).sqrt())
            } else {
                String::new()
            });
        }
        if has_modes {
            let mut modes: Vec<(String, usize)> = Vec::new();
            for &r in &good {
                let m = results.get(r, "fracture_mode").unwrap_or("").to_string();
                match modes.iter_mut().find(|(k, _)| *k == m) {
                    Some((_, n)) => *n += 1,
                    None => modes.push((m, 1)),
                }
            }
            modes.sort();
            row.push(
                modes
                    .iter()
                    .map(|(m, n)| format!("{m} {n}"))
                    .collect::<Vec<_>>()
                    .join("; "),
            );
        }
        t.rows.push(row);
    }
    t
}

fn row_table(row: &[(String, String)]) -> Table {
    let mut t = Table::new(row.iter().map(|(k, _)| k.clone()));
    t.rows.push(row.iter().map(|(_, v)| v.clone()).collect());
    t
}

/// The failed row of a case: its conditions, `status` failed, the error.
fn failed_row(
    case: &Case,
    cond: &[(String, String)],
    e: &Error,
    wall_s: f64,
) -> Vec<(String, String)> {
    let mut row = cond.to_vec();
    for c in RESULT_COLUMNS {
        let v = match c {
            "status" => "failed".to_string(),
            "error" => format!("{}: {e}", case.name),
            "wall_s" => fmt_f64(wall_s),
            _ => String::new(),
        };
        row.push((c.to_string(), v));
    }
    row
}

/// Runs `cases` (see [`expand`](super::expand)) into `opts.out` and merges them: the
/// single-process sweep.
pub fn run_sweep(
    cases: &[Case],
    axes: &[SweepAxis],
    opts: &SweepOptions<'_>,
) -> Result<SweepReport> {
    let t0 = Instant::now();
    let all: Vec<usize> = (0..cases.len()).collect();
    let reports = run_cases(cases, axes, &all, opts)?;
    let mut rep = merge(&opts.out, cases, axes, &opts.section)?;
    rep.cases = reports;
    rep.wall_s = t0.elapsed().as_secs_f64();
    Ok(rep)
}

/// Runs the cases of `indices` into the run store of `opts.out`, `opts.jobs` at a time, and
/// returns their reports in the order of `indices`; writes no merged table. A run complete
/// under its fingerprint is skipped when `opts.resume`; any other is cleared and run, and
/// marked complete (or failed) only at its end.
pub fn run_cases(
    cases: &[Case],
    axes: &[SweepAxis],
    indices: &[usize],
    opts: &SweepOptions<'_>,
) -> Result<Vec<CaseReport>> {
    if opts.jobs == 0 || opts.threads == 0 {
        return Err(Error::param("jobs", "jobs and threads must be at least 1"));
    }
    let runs = opts.out.join("runs");
    std::fs::create_dir_all(&runs).map_err(|e| Error::io(&runs, e))?;
    let axis_keys: Vec<String> = axes.iter().map(|a| a.key.clone()).collect();
    let ran = RanBy::here(&opts.ran_as);
    let next = AtomicUsize::new(0);
    let done: Mutex<Vec<Option<CaseReport>>> = Mutex::new(vec![None; indices.len()]);
    let total = cases.len();
    let worker = || loop {
        let j = next.fetch_add(1, Ordering::SeqCst);
        if j >= indices.len() {
            break;
        }
        let k = indices[j];
        let case = &cases[k];
        let fp = fingerprint(case, &opts.section);
        let t = Instant::now();
        let report =
            |row: Vec<(String, String)>, skipped: bool, error: Option<String>| CaseReport {
                index: k,
                total,
                name: case.name.clone(),
                row,
                skipped,
                error,
                wall_s: t.elapsed().as_secs_f64(),
            };
        let prior = if opts.resume {
            store::lookup(&opts.out, &case.name, &fp)
        } else {
            Stored::Missing
        };
        let rep = match prior {
            Stored::Complete { row, .. } => report(row, true, None),
            Stored::Failed { .. } | Stored::Missing => {
                let cond = case_conditions(case, &axis_keys);
                match store_run(
                    &opts.out,
                    case,
                    &cond,
                    opts.threads,
                    &opts.section,
                    &ran,
                    opts.progress,
                ) {
                    Ok(row) => report(row, false, None),
                    Err((e, row)) => report(row, false, Some(e.to_string())),
                }
            }
        };
        if let Some(cb) = opts.on_done {
            cb(&rep);
        }
        done.lock().expect("no panics while holding the lock")[j] = Some(rep);
    };
    std::thread::scope(|s| {
        for _ in 0..opts.jobs.min(indices.len().max(1)) {
            s.spawn(worker);
        }
    });
    Ok(done
        .into_inner()
        .expect("workers finished")
        .into_iter()
        .flatten()
        .collect())
}

/// A results row: (column, value) pairs.
pub type Row = Vec<(String, String)>;

/// Makes run `case` in the run store `out`: clears its folder, runs it ([`run_one`]) and marks
/// it complete under its fingerprints; a run that fails is marked failed with its failed row
/// (best effort: a run whose folder cannot be written may not be able to leave its marker
/// either; a merge then lists it as missing). Its results row, or the error and the failed row.
/// `progress`: how to report a cut's progress while it runs (none: silent).
pub fn store_run(
    out: &Path,
    case: &Case,
    cond: &[(String, String)],
    threads: usize,
    section: &section::Params,
    ran: &RanBy,
    progress: Option<RunProgress<'_>>,
) -> std::result::Result<Row, (Error, Row)> {
    let t = Instant::now();
    let fp = fingerprint(case, section);
    let sfp = scenario_fingerprint(&case.scenario, section);
    store::clear(out, &case.name);
    let dir = store::run_dir(out, &case.name);
    let made = run_one(case, &dir, cond, threads, section, progress).and_then(|row| {
        store::mark_complete(out, &case.name, &fp, &sfp, &row, ran)?;
        Ok(row)
    });
    made.map_err(|e| {
        let row = failed_row(case, cond, &e, t.elapsed().as_secs_f64());
        let _ = store::mark_failed(out, &case.name, &fp, &sfp, &row, ran);
        (e, row)
    })
}

/// Runs one case into `dir` and returns its results row: a cutting scenario through
/// [`cut::run_case`] (its faces scored with `section`), any other (the bench, tensile,
/// compression or shear test — a DEM model's runs, planned by `validate --plan`) to its peak
/// force, with an empty faces table. `progress`: how to report a cut's progress while it runs
/// (the other tests run silent).
pub fn run_one(
    case: &Case,
    dir: &Path,
    cond: &[(String, String)],
    threads: usize,
    section: &section::Params,
    progress: Option<RunProgress<'_>>,
) -> Result<Vec<(String, String)>> {
    if case.scenario.tool.is_some() {
        let mut throttle = progress.map(|rp| (rp, ProgressThrottle::new(rp.every_s)));
        let mut report = |p: &Progress| {
            if let Some((rp, th)) = throttle.as_mut() {
                if th.due(p) {
                    (rp.report)(&case.name, p);
                }
            }
        };
        return cut::run_case(
            &case.scenario,
            &case.base,
            dir,
            &case.name,
            cond,
            CaseOptions {
                threads,
                section: section.clone(),
                progress: progress
                    .is_some()
                    .then_some(&mut report as &mut dyn FnMut(&Progress)),
            },
        )
        .map(|o| o.row);
    }
    std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))?;
    let m = crate::experiment::calibrate::measure_peak(&case.scenario, &case.base, threads)?;
    no_faces().write_csv(&dir.join("scores.csv"))?;
    let status = match m.status.failure() {
        None => "ok".to_string(),
        Some(f) => format!("failed: {f}"),
    };
    let mut row = cond.to_vec();
    row.extend([
        ("peak_force_n".to_string(), fmt_f64(m.peak_n)),
        (
            "travel_at_peak_mm".to_string(),
            fmt_f64(1e3 * m.travel_at_peak_m),
        ),
        (
            "peak_at_travel_limit".to_string(),
            m.peak_at_travel_limit.to_string(),
        ),
        ("wall_s".to_string(), fmt_f64(m.wall_s)),
        ("status".to_string(), status),
    ]);
    Ok(row)
}

/// The scores table of a run, or a sweep, with no face: its key column and no rows.
fn no_faces() -> Table {
    Table::new(["sample"])
}

/// Builds the merged outputs in `out` from the run store, in plan order: `results.csv` and
/// `results.json` (one row per complete or failed run, without the timing columns),
/// `scores.csv` (every face of the complete runs), `timings.csv`, `merge.json` (the complete,
/// failed and missing runs) and the figures. The bytes depend only on the runs' results, never
/// on which process or machine made them.
pub fn merge(
    out: &Path,
    cases: &[Case],
    axes: &[SweepAxis],
    section: &section::Params,
) -> Result<SweepReport> {
    let t0 = Instant::now();
    let (mut rows, mut scores, mut timings) = (Vec::new(), Vec::new(), Vec::new());
    let mut shown = Vec::new();
    let (mut complete, mut failed, mut missing) = (Vec::new(), Vec::new(), Vec::new());
    for case in cases {
        let fp = fingerprint(case, section);
        let (row, ran) = match store::lookup(out, &case.name, &fp) {
            Stored::Complete {
                row,
                scores: s,
                ran,
            } => {
                complete.push(case.name.clone());
                scores.push(s);
                (row, ran)
            }
            Stored::Failed { row, ran } => {
                failed.push(case.name.clone());
                (row, ran)
            }
            Stored::Missing => {
                missing.push(case.name.clone());
                continue;
            }
        };
        let cell = |k: &str| {
            row.iter()
                .find(|(c, _)| c == k)
                .map(|(_, v)| v.clone())
                .unwrap_or_default()
        };
        timings.push(row_table(&[
            ("run".to_string(), case.name.clone()),
            ("wall_s".to_string(), cell("wall_s")),
            (
                "particle_steps_per_s".to_string(),
                cell("particle_steps_per_s"),
            ),
            ("host".to_string(), ran.host),
            ("ran_as".to_string(), ran.selection),
        ]));
        let kept: Vec<(String, String)> = row
            .into_iter()
            .filter(|(k, _)| !TIMING_COLUMNS.contains(&k.as_str()))
            .collect();
        rows.push(row_table(&kept));
        shown.push(case.clone());
    }
    let results = Table::unite(&rows);
    // No face scored (every run failed, or none renders faces): the table a run without faces
    // writes, so the file reads back as a table.
    let scores = if scores.is_empty() {
        no_faces()
    } else {
        Table::unite(&scores)
    };
    let timings = Table::unite(&timings);
    std::fs::create_dir_all(out).map_err(|e| Error::io(out, e))?;
    results.write_csv(&out.join("results.csv"))?;
    results.write_json(&out.join("results.json"))?;
    let axis_keys: Vec<String> = axes.iter().map(|a| a.key.clone()).collect();
    let conditions: Vec<String> = cases
        .first()
        .map(|c| {
            case_conditions(c, &axis_keys)
                .into_iter()
                .map(|(k, _)| k)
                .filter(|k| k != "run" && k != SEED_KEY)
                .collect()
        })
        .unwrap_or_default();
    condition_summary(&results, &conditions).write_csv(&out.join(SUMMARY_CSV))?;
    scores.write_csv(&out.join("scores.csv"))?;
    timings.write_csv(&out.join("timings.csv"))?;
    let status = serde_json::json!({
        "runs": cases.len(),
        "complete": complete,
        "failed": failed,
        "missing": missing,
    });
    let text = serde_json::to_string_pretty(&status).map_err(|e| Error::Sim(e.to_string()))?;
    write_atomic(&out.join("merge.json"), text.as_bytes())?;
    let figures = figures::sweep_figures(out, &shown, axes, &results)?;
    Ok(SweepReport {
        results,
        scores,
        timings,
        cases: Vec::new(),
        complete,
        failed,
        missing,
        figures,
        wall_s: t0.elapsed().as_secs_f64(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Two conditions with seeds as replicates, one failed run: the summary's n, means, sample
    /// SDs and mode counts, by hand.
    #[test]
    fn the_condition_summary_averages_the_seeds_of_each_condition() {
        let mut t = Table::new([
            "run",
            "tool",
            "blade_angle_deg",
            SEED_KEY,
            "peak_radial_n",
            "fracture_mode",
            "steps",
            "status",
        ]);
        for (run, angle, seed, f, mode, status) in [
            ("a", "30", "1", "2.0", "blade_shear", "ok"),
            ("b", "30", "2", "4.0", "mixed", "ok"),
            ("c", "30", "3", "", "", "failed"),
            ("d", "70", "1", "5.0", "blade_shear", "ok"),
            ("e", "70", "2", "7.0", "blade_shear", "ok"),
            ("f", "70", "3", "9.0", "blade_shear", "ok"),
        ] {
            t.rows.push(
                [run, "modular", angle, seed, f, mode, "100", status]
                    .map(String::from)
                    .to_vec(),
            );
        }
        let s = condition_summary(&t, &["tool".into(), "blade_angle_deg".into()]);
        assert_eq!(
            s.columns,
            [
                "tool",
                "blade_angle_deg",
                "runs",
                "n",
                "peak_radial_n_mean",
                "peak_radial_n_sd",
                "fracture_modes"
            ]
        );
        assert_eq!(s.rows.len(), 2);
        assert_eq!(s.get(0, "runs"), Some("3"));
        assert_eq!(s.get(0, "n"), Some("2"));
        assert_eq!(s.get(0, "peak_radial_n_mean"), Some("3"));
        // Sample SD of 2 and 4: √2.
        let sd: f64 = s.get(0, "peak_radial_n_sd").unwrap().parse().unwrap();
        assert!((sd - 2f64.sqrt()).abs() < 1e-12);
        assert_eq!(s.get(0, "fracture_modes"), Some("blade_shear 1; mixed 1"));
        assert_eq!(s.get(1, "peak_radial_n_mean"), Some("7"));
        assert_eq!(s.get(1, "peak_radial_n_sd"), Some("2"));
        assert_eq!(s.get(1, "fracture_modes"), Some("blade_shear 3"));
    }
}
