//! The sweep's runner: runs a plan's cases in parallel, each into its own folder, skipping runs
//! whose `result.json` matches their fingerprint (resume), and unites the rows into the results
//! and scores tables; the figures are made from the merged results afterwards.

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;
use std::time::Instant;

use super::figures;
use super::plan::{fingerprint, Case, SweepAxis};
use crate::error::{Error, Result};
use crate::experiment::cut::{self, CaseOptions, RESULT_COLUMNS};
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

/// What a sweep produced.
#[derive(Debug)]
pub struct SweepReport {
    /// The results table (one row per run).
    pub results: Table,
    /// Every rendered face's scores row.
    pub scores: Table,
    /// Per run, in sweep order.
    pub cases: Vec<CaseReport>,
    /// Figures written.
    pub figures: Vec<PathBuf>,
    /// Wall time of the sweep, s.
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

fn row_table(row: &[(String, String)]) -> Table {
    let mut t = Table::new(row.iter().map(|(k, _)| k.clone()));
    t.rows.push(row.iter().map(|(_, v)| v.clone()).collect());
    t
}

/// Runs `cases` (see [`expand`]) into `opts.out`.
pub fn run_sweep(
    cases: &[Case],
    axes: &[SweepAxis],
    opts: &SweepOptions<'_>,
) -> Result<SweepReport> {
    if opts.jobs == 0 || opts.threads == 0 {
        return Err(Error::param("jobs", "jobs and threads must be at least 1"));
    }
    let t0 = Instant::now();
    let runs = opts.out.join("runs");
    std::fs::create_dir_all(&runs).map_err(|e| Error::io(&runs, e))?;
    let axis_keys: Vec<String> = axes.iter().map(|a| a.key.clone()).collect();
    let next = AtomicUsize::new(0);
    let done: Mutex<Vec<Option<(CaseReport, Table)>>> = Mutex::new(vec![None; cases.len()]);
    let total = cases.len();
    let worker = || loop {
        let k = next.fetch_add(1, Ordering::SeqCst);
        if k >= total {
            break;
        }
        let case = &cases[k];
        let dir = runs.join(&case.name);
        let fp = fingerprint(case, &opts.section);
        let t = Instant::now();
        let cond = case_conditions(case, &axis_keys);
        let prior = if opts.resume {
            finished(&dir, &fp)
        } else {
            None
        };
        let (report, scores) = match prior {
            Some((row, scores)) => (
                CaseReport {
                    index: k,
                    total,
                    name: case.name.clone(),
                    row,
                    skipped: true,
                    error: None,
                    wall_s: t.elapsed().as_secs_f64(),
                },
                scores,
            ),
            None => {
                let _ = std::fs::remove_file(dir.join(RESULT_JSON));
                let out = cut::run_case(
                    &case.scenario,
                    &case.base,
                    &dir,
                    &case.name,
                    &cond,
                    CaseOptions {
                        threads: opts.threads,
                        section: opts.section.clone(),
                        progress: None,
                    },
                )
                .and_then(|o| {
                    let text = serde_json::to_string_pretty(&serde_json::json!({
                        "fingerprint": fp,
                        "row": o.row.iter().map(|(k, v)| (k.clone(), serde_json::Value::String(v.clone()))).collect::<serde_json::Map<_, _>>(),
                        "columns": o.row.iter().map(|(k, _)| k.clone()).collect::<Vec<_>>(),
                    }))
                    .map_err(|e| Error::Sim(e.to_string()))?;
                    write_atomic(&dir.join(RESULT_JSON), text.as_bytes())?;
                    Ok(o)
                });
                match out {
                    Ok(o) => (
                        CaseReport {
                            index: k,
                            total,
                            name: case.name.clone(),
                            row: o.row,
                            skipped: false,
                            error: None,
                            wall_s: t.elapsed().as_secs_f64(),
                        },
                        crate::scores::scores_table(&o.scores),
                    ),
                    Err(e) => {
                        let mut row = cond.clone();
                        for c in RESULT_COLUMNS {
                            let v = match c {
                                "status" => "failed".to_string(),
                                "error" => format!("{}: {e}", case.name),
                                _ => String::new(),
                            };
                            row.push((c.to_string(), v));
                        }
                        (
                            CaseReport {
                                index: k,
                                total,
                                name: case.name.clone(),
                                row,
                                skipped: false,
                                error: Some(e.to_string()),
                                wall_s: t.elapsed().as_secs_f64(),
                            },
                            Table::new(Vec::<String>::new()),
                        )
                    }
                }
            }
        };
        if let Some(cb) = opts.on_done {
            cb(&report);
        }
        done.lock().expect("no panics while holding the lock")[k] = Some((report, scores));
    };
    std::thread::scope(|s| {
        for _ in 0..opts.jobs.min(total.max(1)) {
            s.spawn(worker);
        }
    });
    let done = done.into_inner().expect("workers finished");
    let mut reports = Vec::new();
    let mut rows = Vec::new();
    let mut scores = Vec::new();
    for d in done.into_iter().flatten() {
        rows.push(row_table(&d.0.row));
        scores.push(d.1);
        reports.push(d.0);
    }
    let results = Table::unite(&rows);
    let scores = Table::unite(&scores);
    results.write_csv(&opts.out.join("results.csv"))?;
    results.write_json(&opts.out.join("results.json"))?;
    scores.write_csv(&opts.out.join("scores.csv"))?;
    let figures = figures::sweep_figures(&opts.out, cases, axes, &results)?;
    Ok(SweepReport {
        results,
        scores,
        cases: reports,
        figures,
        wall_s: t0.elapsed().as_secs_f64(),
    })
}

/// The marker of a finished run.
pub const RESULT_JSON: &str = "result.json";

/// The row and scores of a finished run in `dir` whose fingerprint is `fp`.
fn finished(dir: &Path, fp: &str) -> Option<(Vec<(String, String)>, Table)> {
    let text = std::fs::read_to_string(dir.join(RESULT_JSON)).ok()?;
    let v: serde_json::Value = serde_json::from_str(&text).ok()?;
    if v["fingerprint"].as_str()? != fp {
        return None;
    }
    let cols = v["columns"].as_array()?;
    let row = cols
        .iter()
        .map(|c| {
            let c = c.as_str()?.to_string();
            let val = v["row"][&c].as_str()?.to_string();
            Some((c, val))
        })
        .collect::<Option<Vec<_>>>()?;
    let scores = Table::read_csv(&dir.join("scores.csv")).ok()?;
    Some((row, scores))
}
