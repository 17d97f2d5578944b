//! Parameter sweeps of the cutting test: any numeric scenario parameter (`blade_angle_deg`,
//! `cut.rpm`, `bonds.el_el.normal_strength_pa`, ...) over a range or a list; several swept
//! parameters make a grid; several scenario files (e.g. the modular and the conventional tool)
//! join one sweep, each swept over the parameters it has. Runs go in parallel, each into its
//! own folder; a finished run (its `result.json` matches the run's configuration) is skipped
//! when the sweep is run again. One results table (conditions + forces + fracture + face
//! scores), one scores table of every rendered face, and the figures of [`figures`].

mod figures;

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;
use std::time::Instant;

use super::cut::{self, CaseOptions, CutConfig, RESULT_COLUMNS};
use super::scenario::{Scenario, ScenarioFile};
use crate::error::{Error, Result};
use crate::section;
use crate::table::{fmt_f64, write_atomic, Table};

/// One swept parameter: a key (a dotted TOML path, or a field name found once in the
/// scenario) and its values.
#[derive(Debug, Clone, PartialEq)]
pub struct SweepAxis {
    /// The key as given.
    pub key: String,
    /// The values, in order.
    pub values: Vec<f64>,
}

impl std::str::FromStr for SweepAxis {
    type Err = Error;
    /// `key=start:stop:step` (inclusive of `stop` to within half a step) or `key=v1,v2,...`.
    fn from_str(s: &str) -> Result<SweepAxis> {
        let bad = |m: String| Error::param("--sweep", format!("`{s}`: {m}"));
        let (key, spec) = s
            .split_once('=')
            .ok_or_else(|| bad("expected KEY=START:STOP:STEP or KEY=V1,V2,...".into()))?;
        let key = key.trim();
        if key.is_empty()
            || !key
                .chars()
                .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '.')
        {
            return Err(bad(format!("`{key}` is not a parameter name")));
        }
        let num = |t: &str| {
            t.trim()
                .parse::<f64>()
                .ok()
                .filter(|v| v.is_finite())
                .ok_or_else(|| bad(format!("`{t}` is not a number")))
        };
        let values = if spec.contains(':') {
            let parts: Vec<&str> = spec.split(':').collect();
            if parts.len() != 3 {
                return Err(bad("a range is START:STOP:STEP".into()));
            }
            let (a, b, h) = (num(parts[0])?, num(parts[1])?, num(parts[2])?);
            if h <= 0.0 || b < a {
                return Err(bad("a range needs STEP > 0 and STOP ≥ START".into()));
            }
            let n = ((b - a) / h + 0.5).floor() as usize;
            if n > 10_000 {
                return Err(bad(format!("{} values are too many", n + 1)));
            }
            // Rounded to 12 significant digits so 0.1 steps give 0.3, not 0.30000000000000004.
            (0..=n)
                .map(|k| {
                    let v = a + h * k as f64;
                    format!("{v:.12e}").parse::<f64>().unwrap_or(v)
                })
                .collect()
        } else {
            spec.split(',').map(num).collect::<Result<Vec<f64>>>()?
        };
        if values.is_empty() {
            return Err(bad("no values".into()));
        }
        Ok(SweepAxis {
            key: key.to_string(),
            values,
        })
    }
}

/// The scenario as a TOML value with every field present (defaults filled in; a cut scenario
/// gets its `[cut]` defaults).
fn full_value(sc: &Scenario) -> Result<toml::Value> {
    let mut sc = sc.clone();
    if sc.tool.is_some() && sc.cut.is_none() {
        sc.cut = Some(CutConfig::default());
    }
    toml::Value::try_from(&sc).map_err(|e| Error::Sim(format!("scenario as TOML: {e}")))
}

fn leaves(v: &toml::Value, prefix: &str, out: &mut Vec<String>) {
    if let toml::Value::Table(t) = v {
        for (k, x) in t {
            let p = if prefix.is_empty() {
                k.clone()
            } else {
                format!("{prefix}.{k}")
            };
            match x {
                toml::Value::Integer(_) | toml::Value::Float(_) => out.push(p),
                toml::Value::Table(_) => leaves(x, &p, out),
                _ => {}
            }
        }
    }
}

/// The full dotted path of `key` in `sc`: the key itself when it has dots, else the one numeric
/// field of that name. `Ok(None)` when the scenario has no such field; an error when the name
/// is ambiguous.
pub fn resolve_key(sc: &Scenario, key: &str) -> Result<Option<String>> {
    if key.contains('.') {
        return Ok(Some(key.to_string()));
    }
    let mut all = Vec::new();
    leaves(&full_value(sc)?, "", &mut all);
    let hits: Vec<String> = all
        .into_iter()
        .filter(|p| p.rsplit('.').next() == Some(key))
        .collect();
    match hits.len() {
        0 => Ok(None),
        1 => Ok(hits.into_iter().next()),
        _ => Err(Error::param(
            "--sweep",
            format!(
                "`{key}` is ambiguous: {}; give the full path",
                hits.join(", ")
            ),
        )),
    }
}

/// `sc` with the parameter at `path` (dotted) set to `value`, validated.
pub fn set_parameter(sc: &Scenario, path: &str, value: f64) -> Result<Scenario> {
    fn set(t: &mut toml::Table, parts: &[&str], path: &str, value: f64) -> Result<()> {
        let (head, rest) = (parts[0], &parts[1..]);
        if rest.is_empty() {
            let new = match t.get(head) {
                Some(toml::Value::Integer(_)) => {
                    if value.fract() != 0.0 {
                        return Err(Error::param(
                            path,
                            format!("takes whole numbers, not {value}"),
                        ));
                    }
                    toml::Value::Integer(value as i64)
                }
                Some(toml::Value::Float(_)) | None => toml::Value::Float(value),
                Some(_) => return Err(Error::param(path, "is not a number")),
            };
            t.insert(head.to_string(), new);
            return Ok(());
        }
        let e = t
            .entry(head.to_string())
            .or_insert_with(|| toml::Value::Table(Default::default()));
        match e {
            toml::Value::Table(inner) => set(inner, rest, path, value),
            _ => Err(Error::param(path, format!("`{head}` is not a table"))),
        }
    }
    let mut v = full_value(sc)?;
    let parts: Vec<&str> = path.split('.').collect();
    match &mut v {
        toml::Value::Table(t) => set(t, &parts, path, value)?,
        _ => return Err(Error::Sim("scenario is not a table".into())),
    }
    let sc: Scenario = v
        .try_into()
        .map_err(|e: toml::de::Error| Error::param(path, e.message().trim().to_string()))?;
    sc.validate()?;
    Ok(sc)
}

/// One run of a sweep.
#[derive(Debug, Clone)]
pub struct Case {
    /// Run name (folder name and row label), e.g. `cut__blade_angle_deg_25`.
    pub name: String,
    /// The scenario file it came from.
    pub config: PathBuf,
    /// Folder its relative paths start from.
    pub base: PathBuf,
    /// The scenario with the swept values applied.
    pub scenario: Scenario,
    /// Swept (key as given, value) pairs applied to this run.
    pub swept: Vec<(String, f64)>,
}

fn safe(s: &str) -> String {
    s.chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || matches!(c, '.' | '-' | '_') {
                c
            } else {
                '_'
            }
        })
        .collect()
}

/// The runs of a sweep: for each scenario file, the grid of the axes it has (a file without
/// any of the axes runs once). An axis no file has is an error (a typo would otherwise run
/// nothing).
pub fn expand(configs: &[ScenarioFile], axes: &[SweepAxis]) -> Result<Vec<Case>> {
    let mut cases = Vec::new();
    let mut used = vec![false; axes.len()];
    let mut stems = std::collections::HashSet::new();
    for sf in configs {
        if sf.scenario.tool.is_none() {
            return Err(Error::parse(
                &sf.path,
                None,
                "a sweep runs cutting scenarios; this one has no `[tool]`",
            ));
        }
        let stem = sf
            .path
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_else(|| "run".into());
        if !stems.insert(stem.clone()) {
            return Err(Error::param(
                "--config",
                format!("two scenario files are named `{stem}`; rename one (runs are named after the file)"),
            ));
        }
        let mut mine: Vec<(usize, String)> = Vec::new();
        for (k, a) in axes.iter().enumerate() {
            if let Some(p) = resolve_key(&sf.scenario, &a.key)? {
                used[k] = true;
                mine.push((k, p));
            }
        }
        // Cartesian product, the first axis varying slowest.
        let mut grid: Vec<Vec<(usize, f64)>> = vec![Vec::new()];
        for (k, _) in &mine {
            let mut next = Vec::new();
            for g in &grid {
                for &v in &axes[*k].values {
                    let mut h = g.clone();
                    h.push((*k, v));
                    next.push(h);
                }
            }
            grid = next;
        }
        for g in grid {
            let mut sc = sf.scenario.clone();
            let mut name = stem.clone();
            let mut swept = Vec::new();
            for (k, v) in g {
                let path = &mine.iter().find(|(j, _)| *j == k).expect("resolved").1;
                sc = set_parameter(&sc, path, v).map_err(|e| {
                    Error::parse(&sf.path, None, format!("--sweep {}={v}: {e}", axes[k].key))
                })?;
                name.push_str(&format!(
                    "__{}_{}",
                    safe(axes[k].key.rsplit('.').next().unwrap_or("")),
                    fmt_f64(v)
                ));
                swept.push((axes[k].key.clone(), v));
            }
            cases.push(Case {
                name: safe(&name),
                config: sf.path.clone(),
                base: sf.base_dir(),
                scenario: sc,
                swept,
            });
        }
    }
    if let Some(k) = used.iter().position(|u| !u) {
        return Err(Error::param(
            "--sweep",
            format!("no scenario has a numeric parameter `{}`", axes[k].key),
        ));
    }
    Ok(cases)
}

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

/// FNV-1a 64 of the run's configuration: the scenario, the section parameters and the name.
fn fingerprint(case: &Case, section: &section::Params) -> String {
    let text = format!(
        "{}\n{:?}\n{}",
        serde_json::to_string(&case.scenario).unwrap_or_default(),
        section,
        case.name
    );
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for b in text.bytes() {
        h ^= b as u64;
        h = h.wrapping_mul(0x0100_0000_01b3);
    }
    format!("{h:016x}")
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

/// Tables with the union of their columns (first-seen order, `status, error` last), rows in
/// order, missing cells empty.
pub fn unite(tables: &[Table]) -> Table {
    let tail = ["status", "error"];
    let mut cols: Vec<String> = Vec::new();
    for t in tables {
        for c in &t.columns {
            if !cols.contains(c) && !tail.contains(&c.as_str()) {
                cols.push(c.clone());
            }
        }
    }
    if tables
        .iter()
        .any(|t| t.columns.iter().any(|c| tail.contains(&c.as_str())))
    {
        cols.extend(tail.iter().map(|s| s.to_string()));
    }
    let mut out = Table::new(cols.clone());
    for t in tables {
        let map: Vec<Option<usize>> = cols.iter().map(|c| t.col(c)).collect();
        for r in &t.rows {
            out.rows.push(
                map.iter()
                    .map(|m| m.map(|i| r[i].clone()).unwrap_or_default())
                    .collect(),
            );
        }
    }
    out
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
        return Err(Error::param(
            "--jobs",
            "jobs and threads must be at least 1",
        ));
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
    let results = unite(&rows);
    let scores = unite(&scores);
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn axes_parse_ranges_and_lists() {
        let a: SweepAxis = "blade_angle_deg=10:75:5".parse().unwrap();
        assert_eq!(a.key, "blade_angle_deg");
        assert_eq!(a.values.len(), 14);
        assert_eq!((a.values[0], a.values[13]), (10.0, 75.0));
        let b: SweepAxis = "cut.feed_m_s=0.1:0.3:0.1".parse().unwrap();
        assert_eq!(b.values, vec![0.1, 0.2, 0.3]);
        let c: SweepAxis = "rpm=300,600".parse().unwrap();
        assert_eq!(c.values, vec![300.0, 600.0]);
        for bad in ["x", "=1", "a=1:2", "a=2:1:1", "a=1:2:0", "a=1,b", "a b=1"] {
            assert!(bad.parse::<SweepAxis>().is_err(), "{bad}");
        }
    }

    #[test]
    fn keys_resolve_and_values_are_set_and_checked() {
        let sc = Scenario::parse(Path::new("cut_small.toml"), cut::DEMO_SCENARIO).unwrap();
        assert_eq!(
            resolve_key(&sc, "blade_angle_deg").unwrap().as_deref(),
            Some("tool.blade_angle_deg")
        );
        assert_eq!(resolve_key(&sc, "rpm").unwrap().as_deref(), Some("cut.rpm"));
        assert_eq!(resolve_key(&sc, "no_such_key").unwrap(), None);
        // `normal_strength_pa` is in three bond classes.
        assert!(resolve_key(&sc, "normal_strength_pa")
            .unwrap_err()
            .to_string()
            .contains("ambiguous"));
        let s2 = set_parameter(&sc, "tool.blade_angle_deg", 55.0).unwrap();
        assert_eq!(s2.tool.as_ref().unwrap().blade_angle_deg(), Some(55.0));
        assert!(set_parameter(&sc, "tool.blade_angle_deg", 120.0).is_err());
        assert!(set_parameter(&sc, "tool.blades", 2.5)
            .unwrap_err()
            .to_string()
            .contains("whole"));
        assert!(set_parameter(&sc, "tool.no_such", 1.0).is_err());
        let s3 = set_parameter(&sc, "cut.cut_radius_m", 0.06).unwrap();
        assert_eq!(s3.cut.unwrap().cut_radius_m, Some(0.06));
    }
}
