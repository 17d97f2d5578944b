//! The DEM as a model of the workbench (`model = "dem"`): each measured condition runs its
//! scenario (chosen by a condition column, with condition columns mapped onto scenario keys)
//! once per seed, with the model's parameters and the DEM effects built in set on scenario
//! keys; the prediction is the mean over the seeds and its variance (SD² / seeds) is the
//! simulation's own scatter. Every run goes through the run cache — the sweep's run store
//! (`runs/<name>/result.json`, see `experiment::sweep::store`), keyed by the fingerprint of
//! the full scenario — so a refit, a candidate search or a second validation never runs a
//! scenario twice.

use super::sweep::{
    fingerprint, from_value, full_value, get_number, matching_keys, resolve_key,
    scenario_fingerprint, set_number, store, store_run, Case, Plan, PlannedRun, PLAN_FORMAT,
};
use super::{cut, Scenario, ScenarioFile};
use crate::error::{Error, Result};
use crate::model::{
    DemAction, DemConfig, Effect, EffectKind, HeldOutPackings, Model, Param, RowsView,
};
use crate::section;
use crate::sim::Packing;
use crate::table::{fmt_f64, Table};
use rayon::prelude::*;
use std::collections::{BTreeMap, BTreeSet, HashMap};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};

/// The result columns of a force test's run (the bench, tensile, compression and shear
/// tests; [`super::sweep::run_one`]): the peak force and the loading body's travel at it.
pub const FORCE_TEST_COLUMNS: &[&str] = &["peak_force_n", "travel_at_peak_mm"];

/// The held-out packings of a DEM model are its seeds plus this (seeds 1, 2 → 1001, 1002):
/// packings neither the fits nor, unless a user picks such seeds, the measurements used.
pub const HELD_OUT_SEED_OFFSET: u64 = 1000;

/// Default run-cache folder name, beside the model file.
pub const DEFAULT_CACHE: &str = "dem-cache";

/// The faces scored of a cut's `faces_scored` cell, "scored/rendered" (NaN: none or not a
/// cut).
fn faces_scored(cell: Option<&str>) -> f64 {
    cell.and_then(|c| c.split('/').next())
        .and_then(|k| k.trim().parse::<f64>().ok())
        .unwrap_or(f64::NAN)
}

/// The result columns that are shares of a run's scored faces (the photos' classifier on each
/// rendered face): a rate from them rests on every face scored.
pub const FACE_RATE_COLUMNS: &[&str] = &[
    "h1_tip_breakage_frac",
    "h2_incomplete_frac",
    "h3_oblique_frac",
];

/// One measured condition, ready to run.
#[derive(Debug, Clone)]
struct Cond {
    label: String,
    /// Scenario file stem (run names start with it).
    stem: String,
    /// The scenario file.
    config: PathBuf,
    /// Folder its relative paths start from.
    base: PathBuf,
    /// The full scenario (every field) with the mapped condition values set.
    value: toml::Value,
    /// The condition's numeric row variables, by `Prepared::var_names`.
    vars: Vec<f64>,
}

#[derive(Debug, Default)]
struct Prepared {
    conds: Vec<Cond>,
    /// Condition of each row (None: the row cannot be predicted).
    row_cond: Vec<Option<usize>>,
    var_names: Vec<String>,
    notes: Vec<String>,
}

/// What all variants of one DEM model share: the cache, the counters, the runs in memory.
struct Shared {
    cache: PathBuf,
    jobs: usize,
    /// Scenario fingerprint → the run's observables (None: the run failed).
    memo: Mutex<HashMap<String, Option<Vec<f64>>>>,
    /// Held while runs are made, so concurrent evaluations (Jacobian columns, candidates)
    /// never run one scenario twice or oversubscribe the cores.
    running: Mutex<()>,
    /// The pool the runs go on (`jobs` threads).
    pool: rayon::ThreadPool,
    made: AtomicUsize,
    reused: AtomicUsize,
    failed: AtomicUsize,
    errors: Mutex<Vec<String>>,
    /// Plan mode: the runs needed and not in the cache, by name.
    pending: Mutex<BTreeMap<String, Run>>,
    /// Per condition (label): the force-test runs read so far whose peak is at the end of
    /// their travel, and all its runs that say (scenario fingerprints).
    at_limit: Mutex<BTreeMap<String, AtLimit>>,
}

/// A condition's force-test runs (scenario fingerprints): those whose peak is at the end of
/// their travel, and all that say.
type AtLimit = (BTreeSet<String>, BTreeSet<String>);

/// One run of a condition at a parameter set: the case (named `<stem>__<scenario
/// fingerprint>`), its fingerprint as a plan's run and its scenario fingerprint (the cache key).
#[derive(Debug, Clone)]
struct Run {
    case: Case,
    fp: String,
    sfp: String,
}

/// The DEM model (see the module doc).
#[derive(Clone)]
pub struct DemModel {
    cfg: Arc<DemConfig>,
    /// DEM effects built in, in order; their parameters follow the model's.
    effects: Vec<Effect>,
    params: Vec<Param>,
    prep: Arc<Prepared>,
    shared: Arc<Shared>,
}

fn cores() -> usize {
    std::thread::available_parallelism()
        .map(|n| n.get())
        .unwrap_or(1)
}

/// Registers [`DemModel`] as the model of `model = "dem"` files (see
/// `model::register_dem_builder`); call once before validating with a DEM model.
pub fn register() {
    crate::model::register_dem_builder(|cfg| Box::new(DemModel::new(cfg)));
}

impl std::fmt::Debug for DemModel {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("DemModel")
            .field("cfg", &self.cfg)
            .field(
                "effects",
                &self.effects.iter().map(|e| &e.name).collect::<Vec<_>>(),
            )
            .field("cache", &self.shared.cache)
            .finish()
    }
}

impl DemModel {
    /// A model of `cfg` (nothing is read or run until [`Model::prepare`]).
    pub fn new(cfg: Arc<DemConfig>) -> DemModel {
        let cache = cfg.cache.clone().unwrap_or_else(|| {
            cfg.path
                .parent()
                .unwrap_or(Path::new("."))
                .join(DEFAULT_CACHE)
        });
        let jobs = cfg.jobs.unwrap_or_else(|| (cores() / cfg.threads).max(1));
        DemModel {
            params: cfg.model_params(),
            effects: Vec::new(),
            prep: Arc::new(Prepared::default()),
            shared: Arc::new(Shared {
                cache,
                jobs,
                memo: Mutex::new(HashMap::new()),
                running: Mutex::new(()),
                pool: rayon::ThreadPoolBuilder::new()
                    .num_threads(jobs)
                    .thread_name(|i| format!("dem-run-{i}"))
                    .build()
                    .expect("a thread pool"),
                made: AtomicUsize::new(0),
                reused: AtomicUsize::new(0),
                failed: AtomicUsize::new(0),
                errors: Mutex::new(Vec::new()),
                pending: Mutex::new(BTreeMap::new()),
                at_limit: Mutex::new(BTreeMap::new()),
            }),
            cfg,
        }
    }

    /// The run-cache folder.
    pub fn cache_dir(&self) -> &Path {
        &self.shared.cache
    }

    /// The scenario of condition `c` and `seed` at parameters `theta`.
    fn scenario(&self, c: &Cond, theta: &[f64], seed: u64) -> Result<Scenario> {
        let mut v = c.value.clone();
        let np = self.cfg.params.len();
        for (j, p) in self.cfg.params.iter().enumerate() {
            for pat in &p.keys {
                for k in matching_keys(&c.value, pat) {
                    let new = match p.action {
                        DemAction::Set => theta[j],
                        DemAction::Scale => get_number(&c.value, &k).unwrap_or(f64::NAN) * theta[j],
                    };
                    set_number(&mut v, &k, new)?;
                }
            }
        }
        let mut at = np;
        for e in &self.effects {
            let EffectKind::Dem(def) = &e.kind else {
                unreachable!("only DEM effects are built in")
            };
            let th = &theta[at..at + e.params.len()];
            at += e.params.len();
            for (pat, f) in &def.sets {
                for k in matching_keys(&v, pat) {
                    let current = get_number(&v, &k).unwrap_or(f64::NAN);
                    let vals: Vec<f64> = f
                        .names
                        .iter()
                        .map(|n| {
                            if n == "value" {
                                current
                            } else if let Some(i) = e.params.iter().position(|p| &p.name == n) {
                                th[i]
                            } else {
                                self.prep
                                    .var_names
                                    .iter()
                                    .position(|x| x == n)
                                    .map(|i| c.vars[i])
                                    .unwrap_or(f64::NAN)
                            }
                        })
                        .collect();
                    let new = f.eval(&vals);
                    if !new.is_finite() {
                        return Err(Error::param(
                            format!("dem_effect.{}.set.{pat}", e.name),
                            format!("`{}` is not finite ({new}) for {}", f.text, c.label),
                        ));
                    }
                    set_number(&mut v, &k, new)?;
                }
            }
        }
        if self.cfg.seeds.len() > 1 || self.cfg.seeds[0] != 1 {
            set_number(&mut v, "stalk.seed", seed as f64)?;
        }
        from_value(v, &c.label)
    }

    /// Every (condition, seed) run at `theta`, made or found in the cache.
    fn runs_at(&self, theta: &[f64]) -> Result<Vec<Vec<Run>>> {
        let section = section::Params::default();
        // Every (condition, seed) run.
        let mut keys: Vec<Vec<Run>> = Vec::new();
        for c in &self.prep.conds {
            let mut per = Vec::new();
            for &s in &self.cfg.seeds {
                let scenario = self.scenario(c, theta, s)?;
                let sfp = scenario_fingerprint(&scenario, &section);
                let case = Case {
                    name: format!("{}__{sfp}", c.stem),
                    config: c.config.clone(),
                    base: c.base.clone(),
                    scenario,
                    swept: Vec::new(),
                };
                let fp = fingerprint(&case, &section);
                per.push(Run { case, fp, sfp });
            }
            keys.push(per);
        }
        self.run_missing(&keys)?;
        Ok(keys)
    }

    /// Spreads per-condition values (`no` a condition) over the rows.
    fn per_row(&self, cond: &[f64], no: usize) -> Vec<f64> {
        let rows = self.prep.row_cond.len();
        let mut out = vec![f64::NAN; rows * no];
        for (r, c) in self.prep.row_cond.iter().enumerate() {
            if let Some(c) = c {
                out[r * no..(r + 1) * no].copy_from_slice(&cond[c * no..(c + 1) * no]);
            }
        }
        out
    }

    /// Per row and observable at `theta`: the mean over the seeds, the variance of that mean,
    /// and the outcomes behind it as a rate — a face flag's share ([`FACE_RATE_COLUMNS`])
    /// counts every face scored over the seeds, any other column one outcome a seed (the runs
    /// whose value is a number).
    fn stats(&self, theta: &[f64]) -> Result<(Vec<f64>, Vec<f64>, Vec<f64>)> {
        let no = self.cfg.observables.len();
        let keys = self.runs_at(theta)?;
        let memo = self.shared.memo.lock().expect("memo lock");
        let mut at_limit = self.shared.at_limit.lock().expect("at-limit lock");
        let mut cond_mean = vec![f64::NAN; self.prep.conds.len() * no];
        let mut cond_var = vec![f64::NAN; self.prep.conds.len() * no];
        let mut cond_trials = vec![f64::NAN; self.prep.conds.len() * no];
        for (ci, per) in keys.iter().enumerate() {
            let mut runs: Vec<&Vec<f64>> = Vec::with_capacity(per.len());
            for r in per {
                let Some(v) = memo.get(&r.sfp).and_then(|v| v.as_ref()) else {
                    continue;
                };
                // A force test's "peak at the end of its travel" flag (NaN: the row does not say).
                let flag = v.get(no + 1).copied().unwrap_or(f64::NAN);
                if flag.is_finite() {
                    let e = at_limit
                        .entry(self.prep.conds[ci].label.clone())
                        .or_default();
                    e.1.insert(r.sfp.clone());
                    if flag == 1.0 {
                        e.0.insert(r.sfp.clone());
                    }
                }
                runs.push(v);
            }
            for (o, col) in self.cfg.columns.iter().enumerate() {
                let finite: Vec<&Vec<f64>> =
                    runs.iter().copied().filter(|v| v[o].is_finite()).collect();
                cond_trials[ci * no + o] = if FACE_RATE_COLUMNS.contains(&col.as_str()) {
                    finite
                        .iter()
                        .map(|v| v.get(no).copied().unwrap_or(f64::NAN))
                        .filter(|f| f.is_finite())
                        .sum()
                } else {
                    finite.len() as f64
                };
                if finite.is_empty() {
                    continue;
                }
                let n = finite.len() as f64;
                let m = finite.iter().map(|v| v[o]).sum::<f64>() / n;
                cond_mean[ci * no + o] = m;
                cond_var[ci * no + o] = if finite.len() > 1 {
                    finite.iter().map(|v| (v[o] - m).powi(2)).sum::<f64>() / (n - 1.0) / n
                } else {
                    0.0
                };
            }
        }
        Ok((
            self.per_row(&cond_mean, no),
            self.per_row(&cond_var, no),
            self.per_row(&cond_trials, no),
        ))
    }

    /// Runs (or finds in the cache) every run of `keys` not in memory yet; in plan mode, writes
    /// those the cache does not hold into the plan instead and stops with
    /// [`Error::Pending`].
    fn run_missing(&self, keys: &[Vec<Run>]) -> Result<()> {
        let _guard = self.shared.running.lock().expect("run lock");
        let mut todo: Vec<&Run> = Vec::new();
        {
            let mut memo = self.shared.memo.lock().expect("memo lock");
            for run in keys.iter().flatten() {
                if memo.contains_key(&run.sfp) || todo.iter().any(|t| t.sfp == run.sfp) {
                    continue;
                }
                if let Some(v) = self.cached(run) {
                    self.shared.reused.fetch_add(1, Ordering::Relaxed);
                    memo.insert(run.sfp.clone(), v);
                    continue;
                }
                todo.push(run);
            }
        }
        if todo.is_empty() {
            return Ok(());
        }
        if let Some(plan) = &self.cfg.plan {
            return Err(self.plan_runs(plan, &todo));
        }
        if self.cfg.progress {
            let (made, reused, _) = self.run_counts().expect("counts");
            eprintln!(
                "dem: {} new run(s) ({} made and {} from the cache so far)",
                todo.len(),
                made,
                reused
            );
        }
        std::fs::create_dir_all(self.shared.cache.join("runs"))
            .map_err(|e| Error::io(&self.shared.cache, e))?;
        // The runs go on the model's own pool: a run's own parallel stages (the faces'
        // scoring) then never wait for the global pool, whose workers may all be here,
        // evaluating Jacobian columns or candidates. They are handed to it from a plain
        // thread, which this one joins: a rayon worker waiting on another pool's `install`
        // takes jobs of its own pool meanwhile, and a sibling evaluation taken so, while the
        // run lock is held, would wait for that lock forever (`validate --with
        // rate_strength` hung so; test `parallel_dem_evaluations_on_one_worker_do_not_deadlock`).
        let results: Vec<(String, Option<Vec<f64>>)> = std::thread::scope(|s| {
            s.spawn(|| {
                self.shared.pool.install(|| {
                    todo.par_iter()
                        .map(|run| (run.sfp.clone(), self.make(run)))
                        .collect()
                })
            })
            .join()
            .unwrap_or_else(|e| std::panic::resume_unwind(e))
        });
        let mut memo = self.shared.memo.lock().expect("memo lock");
        for (fp, v) in results {
            memo.insert(fp, v);
        }
        Ok(())
    }

    /// Plan mode: adds `todo` to the runs pending, writes them all (in name order) as the plan
    /// file and returns the error that stops the evaluation.
    fn plan_runs(&self, path: &Path, todo: &[&Run]) -> Error {
        let mut pending = self.shared.pending.lock().expect("pending lock");
        for r in todo {
            pending.insert(r.case.name.clone(), (*r).clone());
        }
        let abs = crate::safe_out::normalise;
        let plan = Plan {
            format: PLAN_FORMAT.to_string(),
            out: abs(&self.shared.cache),
            section: section::Params::default(),
            axes: Vec::new(),
            runs: pending
                .values()
                .enumerate()
                .map(|(index, r)| PlannedRun {
                    index,
                    name: r.case.name.clone(),
                    fingerprint: r.fp.clone(),
                    scenario_fingerprint: r.sfp.clone(),
                    config: abs(&r.case.config),
                    base: abs(&r.case.base),
                    swept: Vec::new(),
                    scenario: r.case.scenario.clone(),
                })
                .collect(),
            made_by: Some("validate".to_string()),
        };
        let written = plan
            .to_json()
            .and_then(|text| crate::table::write_atomic(path, text.as_bytes()));
        if let Err(e) = written {
            return e;
        }
        let (_, reused, _) = self.run_counts().expect("counts");
        Error::Pending(format!(
            "{} DEM run(s) this validation needs are not in the run cache {} ({} found there): \
             wrote them as the plan {}; make them with `cutface simulate --plan {}` (or on Slurm: \
             `cutface slurm --plan {} --out job.sh` and `sbatch job.sh`), then run this \
             validate again: it continues from the cache",
            plan.runs.len(),
            self.shared.cache.display(),
            reused,
            path.display(),
            path.display(),
            path.display()
        ))
    }

    /// The observables of a stored run (None inside: it failed), or None when not stored.
    fn cached(&self, run: &Run) -> Option<Option<Vec<f64>>> {
        let cache = &self.shared.cache;
        // Made as a plan's run or by this model (the fingerprint of the run), or by an
        // earlier version (which keyed its runs by the scenario fingerprint alone).
        for fp in [&run.fp, &run.sfp] {
            match store::lookup(cache, &run.case.name, fp) {
                store::Stored::Complete { row, .. } => return Some(self.values(&row)),
                store::Stored::Failed { .. } => return Some(None),
                store::Stored::Missing => {}
            }
        }
        // A run made under another name (a sweep or a plan in the same folder).
        let row = store::cached_row(cache, &run.sfp)?;
        Some(self.values(&row))
    }

    /// The observables of a results row (None when the run did not end well), then the count
    /// of its faces scored (NaN when it has none: not a cut), which [`Model::rate_trials`]
    /// reads, then whether a force test peaked at the end of its travel (1 or 0; NaN when the
    /// row does not say: a cut, or a run stored before stop 34).
    fn values(&self, row: &[(String, String)]) -> Option<Vec<f64>> {
        let cell = |k: &str| row.iter().find(|(c, _)| c == k).map(|(_, v)| v.as_str());
        if cell("status").is_some_and(|s| s != "ok") {
            return None;
        }
        let num = |k: &str| {
            cell(k)
                .and_then(|s| crate::model::parse_value(s).ok().flatten())
                .unwrap_or(f64::NAN)
        };
        Some(
            self.cfg
                .columns
                .iter()
                .map(|o| num(o))
                .chain(std::iter::once(faces_scored(cell("faces_scored"))))
                .chain(std::iter::once(match cell("peak_at_travel_limit") {
                    Some("true") => 1.0,
                    Some("false") => 0.0,
                    _ => f64::NAN,
                }))
                .collect(),
        )
    }

    /// Makes one run into the cache, as a plan's run would be made; its observables, or None
    /// when it failed.
    fn make(&self, run: &Run) -> Option<Vec<f64>> {
        let made = store_run(
            &self.shared.cache,
            &run.case,
            &[],
            self.cfg.threads,
            &section::Params::default(),
            &store::RanBy::here("validate"),
            None,
        );
        self.shared.made.fetch_add(1, Ordering::Relaxed);
        let v = match made {
            Ok(row) => self.values(&row),
            Err((e, _)) => {
                self.shared
                    .errors
                    .lock()
                    .expect("errors lock")
                    .push(format!("{}: {e}", run.case.name));
                None
            }
        };
        if v.is_none() {
            self.shared.failed.fetch_add(1, Ordering::Relaxed);
        }
        v
    }

    /// Checks that every observable's result column is an output of some test: a cut writes
    /// [`cut::RESULT_COLUMNS`], the force tests (bench, tensile, compression, shear) their peak
    /// force `peak_force_n` (see [`super::sweep::run_one`]). A name no run can write (a typo,
    /// or a column of another table) would otherwise be a silent gap in every prediction. An
    /// observable that these conditions' tests do not write (a cut's column on the tensile
    /// test's rows) is left to the prediction: it has no value there.
    fn check_columns(&self) -> Result<()> {
        for (o, col) in self.cfg.observables.iter().zip(&self.cfg.columns) {
            if FORCE_TEST_COLUMNS.contains(&col.as_str())
                || cut::RESULT_COLUMNS.contains(&col.as_str())
            {
                continue;
            }
            let key = if o == col {
                format!("{}: observables", self.cfg.path.display())
            } else {
                format!("{}: observe.{o}", self.cfg.path.display())
            };
            let outputs: Vec<&str> = cut::RESULT_COLUMNS
                .iter()
                .copied()
                .filter(|c| {
                    !matches!(
                        *c,
                        "status" | "error" | "ending" | "fracture_mode" | "initiation"
                    )
                })
                .collect();
            return Err(Error::param(
                key,
                format!(
                    "`{o}` is read from the result column `{col}`, which no run writes (a cut: {}; a force test: {}); map it with `[observe] {o} = \"column\"`",
                    outputs.join(", "),
                    FORCE_TEST_COLUMNS.join(", ")
                ),
            ));
        }
        Ok(())
    }

    /// Checks that every key pattern of the parameters matches a numeric key of every
    /// condition's scenario, and every pattern of a DEM effect one of at least one: an effect
    /// acts where its keys exist and leaves the other conditions as they are (a blade's edge
    /// radius has no meaning in a tensile test), but one that can act on no condition is
    /// refused (a typo, or a built-in that does not apply: it is then skipped as a
    /// candidate, with this reason).
    fn check_keys(&self) -> Result<()> {
        for c in &self.prep.conds {
            for p in &self.cfg.params {
                for pat in &p.keys {
                    if matching_keys(&c.value, pat).is_empty() {
                        return Err(Error::param(
                            format!("{}: params.{}", self.cfg.path.display(), p.param.name),
                            format!(
                                "`{pat}` matches no numeric key of the scenario of {}",
                                c.label
                            ),
                        ));
                    }
                }
            }
        }
        for e in &self.effects {
            if let EffectKind::Dem(def) = &e.kind {
                for (pat, _) in &def.sets {
                    let somewhere = self
                        .prep
                        .conds
                        .iter()
                        .any(|c| !matching_keys(&c.value, pat).is_empty());
                    if !somewhere && !self.prep.conds.is_empty() {
                        return Err(Error::param(
                            format!("dem_effect.{}", e.name),
                            format!(
                                "`{pat}` matches no numeric key of the scenario of any condition ({})",
                                self.prep
                                    .conds
                                    .iter()
                                    .map(|c| c.label.as_str())
                                    .collect::<Vec<_>>()
                                    .join(", ")
                            ),
                        ));
                    }
                }
            }
        }
        Ok(())
    }
}

impl Model for DemModel {
    fn name(&self) -> &str {
        "dem"
    }
    fn observables(&self) -> &[String] {
        &self.cfg.observables
    }
    fn params(&self) -> &[Param] {
        &self.params
    }
    fn expensive(&self) -> bool {
        true
    }
    fn fd_step(&self) -> Option<f64> {
        Some(self.cfg.fd_step)
    }
    fn takes_dem_effects(&self) -> bool {
        true
    }
    fn prepare(&mut self, rows: RowsView<'_>) -> Result<Vec<Option<String>>> {
        let cfg = &self.cfg;
        let key = |k: &str| format!("{}: {k}", cfg.path.display());
        let n = rows.vars.n_rows;
        let col = |name: &str| rows.conditions.iter().position(|c| c == name);
        let has_default = cfg.scenarios.iter().any(|(v, _)| v == "*");
        let sel = if cfg.scenarios.iter().any(|(v, _)| v != "*") {
            Some(col(&cfg.scenario_column).ok_or_else(|| {
                Error::param(
                    key("scenarios"),
                    format!(
                        "chooses the scenario by `{}`, which is not a condition column of the measurements (conditions: {})",
                        cfg.scenario_column,
                        rows.conditions.join(", ")
                    ),
                )
            })?)
        } else {
            None
        };
        let mut mapped = Vec::new();
        let mut notes = Vec::new();
        for (c, k) in &cfg.map {
            match col(c) {
                Some(i) => mapped.push((i, c.clone(), k.clone())),
                None => notes.push(format!(
                    "map: `{c}` is not a condition column of the measurements: `{k}` keeps the scenario's value"
                )),
            }
        }
        // A condition column the model ignores must not vary: it would be averaged over.
        for (i, c) in rows.conditions.iter().enumerate() {
            if Some(i) == sel || mapped.iter().any(|m| m.0 == i) {
                continue;
            }
            let mut vals: Vec<&str> = rows.cond_keys.iter().map(|k| k[i].as_str()).collect();
            vals.sort();
            vals.dedup();
            if vals.len() > 1 {
                return Err(Error::param(
                    key("map"),
                    format!(
                        "the condition `{c}` varies in the measurements ({}) but sets no scenario key: add `[map] {c} = \"section.key\"` (or leave it out of the conditions)",
                        vals.join(", ")
                    ),
                ));
            }
            notes.push(format!(
                "condition `{c}` = {} is not mapped onto the scenario (one value in every row)",
                vals.first().copied().unwrap_or("")
            ));
        }
        let mut files: BTreeMap<PathBuf, ScenarioFile> = BTreeMap::new();
        let mut conds = Vec::new();
        let mut cond_of_id: Vec<Result<usize, String>> = Vec::new();
        for (id, ck) in rows.cond_keys.iter().enumerate() {
            let label = rows
                .conditions
                .iter()
                .zip(ck)
                .map(|(c, v)| format!("{c}={v}"))
                .collect::<Vec<_>>()
                .join(" ");
            let file = match sel {
                Some(i) => cfg
                    .scenarios
                    .iter()
                    .find(|(v, _)| v == &ck[i])
                    .or_else(|| cfg.scenarios.iter().find(|(v, _)| v == "*")),
                None => cfg.scenarios.first(),
            };
            let Some((_, file)) = file else {
                let known: Vec<&str> = cfg.scenarios.iter().map(|(v, _)| v.as_str()).collect();
                cond_of_id.push(Err(format!(
                    "no scenario for {} = {} (the model has {}{})",
                    cfg.scenario_column,
                    ck[sel.expect("a selector")],
                    known.join(", "),
                    if has_default {
                        ""
                    } else {
                        "; add `\"*\"` for the others"
                    }
                )));
                continue;
            };
            if !files.contains_key(file) {
                files.insert(file.clone(), ScenarioFile::load(file)?);
            }
            let sf = &files[file];
            if cfg.seeds.len() > 1
                && sf.scenario.geometry.is_none()
                && sf.scenario.stalk.packing != Packing::Random
            {
                return Err(Error::param(
                    key("seeds"),
                    format!(
                        "{}: seeds vary `stalk.seed`, but this stalk is packed in rings (every seed is the same stalk); set `[stalk] packing = \"random\"`",
                        file.display()
                    ),
                ));
            }
            let mut value = full_value(&sf.scenario)?;
            for (i, c, k) in &mapped {
                // An empty cell leaves the scenario's own value (e.g. no blade angle for the
                // tensile test's rows).
                if ck[*i].trim().is_empty() {
                    continue;
                }
                let x = crate::table::parse_cell(&ck[*i])
                    .ok()
                    .flatten()
                    .ok_or_else(|| {
                        Error::param(
                            key(&format!("map.{c}")),
                            format!(
                                "`{c}` = `{}` is not a number (row condition {label})",
                                ck[*i]
                            ),
                        )
                    })?;
                let path = resolve_key(&sf.scenario, k)?.ok_or_else(|| {
                    Error::param(
                        key(&format!("map.{c}")),
                        format!("`{k}` is not a numeric key of {}", file.display()),
                    )
                })?;
                if get_number(&value, &path).is_none() {
                    return Err(Error::param(
                        key(&format!("map.{c}")),
                        format!("`{path}` is not a numeric key of {}", file.display()),
                    ));
                }
                set_number(&mut value, &path, x)?;
            }
            from_value(value.clone(), &format!("{} with {label}", file.display()))?;
            let first_row = (0..n).find(|&r| rows.cond_index[r] == id);
            let vars = rows
                .vars
                .names
                .iter()
                .enumerate()
                .map(|(v, _)| first_row.map(|r| rows.vars.get(v, r)).unwrap_or(f64::NAN))
                .collect();
            conds.push(Cond {
                label,
                config: sf.path.clone(),
                stem: sf
                    .path
                    .file_stem()
                    .map(|s| s.to_string_lossy().into_owned())
                    .unwrap_or_else(|| "run".into()),
                base: sf.base_dir(),
                value,
                vars,
            });
            cond_of_id.push(Ok(conds.len() - 1));
        }
        let mut why = vec![None; n];
        let mut row_cond = vec![None; n];
        for r in 0..n {
            match &cond_of_id[rows.cond_index[r]] {
                Ok(c) => row_cond[r] = Some(*c),
                Err(w) => why[r] = Some(w.clone()),
            }
        }
        notes.insert(
            0,
            format!(
                "DEM: {} condition(s) × {} seed(s) = {} runs per parameter set ({} at a time, {} thread(s) each); scenarios {}; run cache {}",
                conds.len(),
                cfg.seeds.len(),
                conds.len() * cfg.seeds.len(),
                self.shared.jobs,
                cfg.threads,
                files.keys().map(|p| p.display().to_string()).collect::<Vec<_>>().join(", "),
                self.shared.cache.display()
            ),
        );
        self.prep = Arc::new(Prepared {
            conds,
            row_cond,
            var_names: rows.vars.names.clone(),
            notes,
        });
        self.check_keys()?;
        self.check_columns()?;
        Ok(why)
    }
    fn evaluate(&self, theta: &[f64]) -> Result<Vec<f64>> {
        Ok(self.stats(theta)?.0)
    }
    fn prediction_variance(&self, theta: &[f64]) -> Result<Option<Vec<f64>>> {
        Ok(Some(self.stats(theta)?.1))
    }
    fn rate_trials(&self, theta: &[f64]) -> Result<Option<Vec<f64>>> {
        Ok(Some(self.stats(theta)?.2))
    }
    fn with_dem_effect(&self, e: &Effect) -> Option<Result<Box<dyn Model>>> {
        if !e.is_dem() {
            return None;
        }
        let mut m = self.clone();
        for p in &e.params {
            let mut p = p.clone();
            if m.params.iter().any(|q| q.name == p.name) {
                p.name = format!("{}.{}", e.name, p.name);
            }
            m.params.push(p);
        }
        m.effects.push(e.clone());
        Some(m.check_keys().map(|_| Box::new(m) as Box<dyn Model>))
    }
    fn on_held_out_packings(&self) -> Option<HeldOutPackings> {
        let held: Vec<u64> = self
            .cfg
            .seeds
            .iter()
            .map(|s| s + HELD_OUT_SEED_OFFSET)
            .collect();
        let on = |seeds: Vec<u64>| {
            let mut cfg = (*self.cfg).clone();
            cfg.seeds = seeds;
            let mut m = self.clone();
            m.cfg = Arc::new(cfg);
            Box::new(m) as Box<dyn Model>
        };
        let label = format!(
            "packing seeds {}",
            held.iter()
                .map(|s| s.to_string())
                .collect::<Vec<_>>()
                .join(", ")
        );
        let pooled: Vec<u64> = self.cfg.seeds.iter().chain(&held).copied().collect();
        Some(HeldOutPackings {
            held_count: held.len(),
            pooled_count: pooled.len(),
            held: on(held),
            pooled: on(pooled),
            label,
        })
    }
    fn run_counts(&self) -> Option<(usize, usize, usize)> {
        Some((
            self.shared.made.load(Ordering::Relaxed),
            self.shared.reused.load(Ordering::Relaxed),
            self.shared.failed.load(Ordering::Relaxed),
        ))
    }
    fn notes(&self) -> Vec<String> {
        let mut n = self.prep.notes.clone();
        for (label, (flagged, all)) in self.shared.at_limit.lock().expect("at-limit lock").iter() {
            if !flagged.is_empty() {
                n.push(format!(
                    "{label}: {} of {} runs peaked in the last {:.0} % of their travel without rupturing before its end: their peak_force_n is the force at the travel limit, not a strength (lengthen `max_travel_m` to see the rupture)",
                    flagged.len(),
                    all.len(),
                    100.0 * super::calibrate::AT_LIMIT_SHARE
                ));
            }
        }
        if !self.effects.is_empty() {
            n.push(format!(
                "DEM effects built in: {}",
                self.effects
                    .iter()
                    .map(|e| e.name.as_str())
                    .collect::<Vec<_>>()
                    .join(", ")
            ));
        }
        let (made, reused, failed) = self.run_counts().expect("a DEM model counts runs");
        n.push(format!(
            "DEM runs: {made} made, {reused} found in the run cache, {failed} failed"
        ));
        for e in self
            .shared
            .errors
            .lock()
            .expect("errors lock")
            .iter()
            .take(5)
        {
            n.push(format!("DEM run failed: {e}"));
        }
        n
    }
}

/// "Measurements" made by the DEM itself, for hidden-effect tests and for trying a design
/// before the bench: for every row of `conditions` (its columns are the condition columns)
/// and every seed of `seeds`, one row — the conditions, `sample` (`seed<N>`) and the model's
/// observables — at the model's initial parameters with the DEM effects of `hidden` built in
/// at the given values, each value then multiplied by 1 + `noise_rel`·N(0, 1) (seeded by
/// `noise_seed`). An observable no row's test gives (a cut's forces when the conditions are
/// tensile tests alone) is left out of the table: a measurement column with no value is
/// refused by `validate`, so the table the command writes reads back. The runs go through
/// the model's run cache like any other.
pub fn synthesize(
    spec: &crate::model::ModelSpec,
    conditions: &Table,
    hidden: &[(String, Vec<f64>)],
    seeds: &[u64],
    noise_rel: f64,
    noise_seed: u64,
) -> Result<Table> {
    use rand::SeedableRng;
    use rand_distr::{Distribution, Normal};
    let crate::model::ModelKind::Dem(cfg) = &spec.kind else {
        return Err(Error::param(
            "model",
            "DEM measurements need a DEM model (`model = \"dem\"`)",
        ));
    };
    if seeds.is_empty() {
        return Err(Error::param("seeds", "needs at least one seed"));
    }
    if !(noise_rel >= 0.0 && noise_rel.is_finite()) {
        return Err(Error::param(
            "noise_rel",
            format!("must be ≥ 0, got {noise_rel}"),
        ));
    }
    let n = conditions.rows.len();
    let cols = &conditions.columns;
    let mut cond_keys: Vec<Vec<String>> = Vec::new();
    let mut cond_index = Vec::with_capacity(n);
    for row in &conditions.rows {
        let k: Vec<String> = row.iter().map(|c| crate::model::norm_key(c)).collect();
        let id = cond_keys.iter().position(|x| x == &k).unwrap_or_else(|| {
            cond_keys.push(k);
            cond_keys.len() - 1
        });
        cond_index.push(id);
    }
    let mut vars = crate::model::Vars::new(n);
    for (c, name) in cols.iter().enumerate() {
        let v: Vec<f64> = conditions
            .rows
            .iter()
            .map(|r| {
                crate::model::parse_value(&r[c])
                    .ok()
                    .flatten()
                    .unwrap_or(f64::NAN)
            })
            .collect();
        if v.iter().any(|x| x.is_finite()) {
            vars.set(name, v);
        }
    }
    let lines: Vec<usize> = (2..n + 2).collect();
    let effects: Vec<(Effect, &Vec<f64>)> = hidden
        .iter()
        .map(|(name, v)| {
            let e = spec.effect(name)?;
            if !e.is_dem() {
                return Err(Error::param(
                    format!("hidden {name}"),
                    "is not a DEM effect (it changes outputs, not the simulation)",
                ));
            }
            if v.len() != e.params.len() {
                return Err(Error::param(
                    format!("hidden {name}"),
                    format!("takes {} value(s), got {}", e.params.len(), v.len()),
                ));
            }
            Ok((e, v))
        })
        .collect::<Result<_>>()?;
    let mut out_cols = cols.clone();
    out_cols.push("sample".into());
    out_cols.extend(cfg.observables.iter().cloned());
    let mut table = Table::new(out_cols);
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(noise_seed);
    let normal = Normal::new(0.0, 1.0).expect("unit normal");
    let mut per_seed = Vec::new();
    for &s in seeds {
        let mut c = (**cfg).clone();
        c.seeds = vec![s];
        let mut m = DemModel::new(Arc::new(c));
        let mut vv = vars.clone();
        let why = m.prepare(RowsView {
            vars: &mut vv,
            conditions: cols,
            cond_keys: &cond_keys,
            cond_index: &cond_index,
            lines: &lines,
        })?;
        if let Some((r, w)) = why
            .iter()
            .enumerate()
            .find_map(|(r, w)| w.as_ref().map(|w| (r, w)))
        {
            return Err(Error::param(format!("conditions row {}", r + 2), w.clone()));
        }
        let mut model: Box<dyn Model> = Box::new(m);
        let mut theta: Vec<f64> = model.params().iter().map(|p| p.value).collect();
        for (e, v) in &effects {
            model = model.with_dem_effect(e).expect("a DEM model")?;
            theta.extend(v.iter());
        }
        per_seed.push((s, model.evaluate(&theta)?));
    }
    let no = cfg.observables.len();
    for r in 0..n {
        for (s, pred) in &per_seed {
            let mut row = conditions.rows[r].clone();
            row.push(format!("seed{s}"));
            for o in 0..no {
                let v = pred[r * no + o];
                let noisy = v * (1.0 + noise_rel * normal.sample(&mut rng));
                row.push(if v.is_finite() {
                    fmt_f64(noisy)
                } else {
                    String::new()
                });
            }
            table.rows.push(row);
        }
    }
    // Leave out the observables no row has a value of (the noise was drawn for every cell, so
    // the others keep their values).
    let keep: Vec<usize> = (0..table.columns.len())
        .filter(|&c| c < cols.len() + 1 || table.rows.iter().any(|r| !r[c].is_empty()))
        .collect();
    if keep.len() < table.columns.len() {
        let pick = |v: &[String]| keep.iter().map(|&c| v[c].clone()).collect::<Vec<_>>();
        let mut t = Table::new(pick(&table.columns));
        t.rows = table.rows.iter().map(|r| pick(r)).collect();
        table = t;
    }
    Ok(table)
}
