//! A sweep as a pure plan: the swept parameters ([`SweepAxis`]), the scenario with a parameter
//! set by its dotted key, and the expanded list of runs ([`Case`]), each with its name and a
//! fingerprint of its full configuration — nothing runs here, so a plan can be split.

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};
use crate::experiment::cut::CutConfig;
use crate::experiment::scenario::{Scenario, ScenarioFile};
use crate::section;
use crate::table::fmt_f64;

/// One swept parameter: a key (a dotted TOML path, or a field name found once in the
/// scenario) and its values.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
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
        let bad = |m: String| Error::param("sweep axis", format!("`{s}`: {m}"));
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
pub fn full_value(sc: &Scenario) -> Result<toml::Value> {
    let mut sc = sc.clone();
    if sc.tool.is_some() && sc.cut.is_none() {
        sc.cut = Some(CutConfig::default());
    }
    toml::Value::try_from(&sc).map_err(|e| Error::Sim(format!("scenario as TOML: {e}")))
}

/// The dotted paths of every numeric leaf of `v` (tables only; arrays are not entered).
pub fn leaves(v: &toml::Value, prefix: &str, out: &mut Vec<String>) {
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
            key,
            format!("is ambiguous: {}; give the full path", hits.join(", ")),
        )),
    }
}

/// `sc` with the parameter at `path` (dotted) set to `value`, validated.
pub fn set_parameter(sc: &Scenario, path: &str, value: f64) -> Result<Scenario> {
    fn set(t: &mut toml::Table, parts: &[&str], path: &str, value: f64) -> Result<()> {
        let (head, rest) = (parts[0], &parts[1..]);
        if rest.is_empty() {
            let new = number_value(t.get(head), path, value)?;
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

/// The numeric keys of `full` (a scenario's [`full_value`]) that match `pattern`, a dotted
/// path whose parts may be `*` (any one table key), e.g. `bonds.*.normal_strength_pa`.
pub fn matching_keys(full: &toml::Value, pattern: &str) -> Vec<String> {
    let want: Vec<&str> = pattern.split('.').collect();
    let mut all = Vec::new();
    leaves(full, "", &mut all);
    all.into_iter()
        .filter(|k| {
            let parts: Vec<&str> = k.split('.').collect();
            parts.len() == want.len() && parts.iter().zip(&want).all(|(a, b)| *b == "*" || a == b)
        })
        .collect()
}

/// The number at the dotted `path` of a TOML value (None when absent or not a number).
pub fn get_number(v: &toml::Value, path: &str) -> Option<f64> {
    let mut cur = v;
    for part in path.split('.') {
        cur = cur.get(part)?;
    }
    match cur {
        toml::Value::Float(f) => Some(*f),
        toml::Value::Integer(i) => Some(*i as f64),
        _ => None,
    }
}

/// Sets the number at the dotted `path` of a TOML value (an integer field takes whole numbers
/// only); the path's tables must exist.
pub fn set_number(v: &mut toml::Value, path: &str, value: f64) -> Result<()> {
    let parts: Vec<&str> = path.split('.').collect();
    let (last, head) = parts.split_last().expect("split gives one part");
    let mut cur = v;
    for part in head {
        cur = cur
            .get_mut(*part)
            .ok_or_else(|| Error::param(path, format!("the scenario has no `{part}`")))?;
    }
    let t = cur
        .as_table_mut()
        .ok_or_else(|| Error::param(path, "is not inside a table"))?;
    let new = number_value(t.get(*last), path, value)?;
    t.insert(last.to_string(), new);
    Ok(())
}

/// `value` as the TOML value replacing `old` at `path`: an integer field takes whole numbers
/// only, a float field (or a new one) any number, anything else is not a number.
fn number_value(old: Option<&toml::Value>, path: &str, value: f64) -> Result<toml::Value> {
    match old {
        Some(toml::Value::Integer(_)) => {
            if value.fract() != 0.0 {
                return Err(Error::param(
                    path,
                    format!("takes whole numbers, not {value}"),
                ));
            }
            Ok(toml::Value::Integer(value as i64))
        }
        Some(toml::Value::Float(_)) | None => Ok(toml::Value::Float(value)),
        Some(_) => Err(Error::param(path, "is not a number")),
    }
}

/// The scenario of a TOML value, validated; `what` names the change in messages.
pub fn from_value(v: toml::Value, what: &str) -> Result<Scenario> {
    let sc: Scenario = v
        .try_into()
        .map_err(|e: toml::de::Error| Error::param(what, e.message().trim().to_string()))?;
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
                    Error::parse(&sf.path, None, format!("sweep {}={v}: {e}", axes[k].key))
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
            axes[k].key.clone(),
            "no scenario of the sweep has this numeric parameter",
        ));
    }
    Ok(cases)
}

fn fnv1a(text: &str) -> String {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for b in text.bytes() {
        h ^= b as u64;
        h = h.wrapping_mul(0x0100_0000_01b3);
    }
    format!("{h:016x}")
}

/// FNV-1a 64 of the run's configuration: the scenario, the section parameters and the name.
/// A run folder is complete for a case only when its `result.json` carries this value.
pub fn fingerprint(case: &Case, section: &section::Params) -> String {
    fnv1a(&format!(
        "{}\n{:?}\n{}",
        serde_json::to_string(&case.scenario).unwrap_or_default(),
        section,
        case.name
    ))
}

/// FNV-1a 64 of the full scenario (every field, defaults filled in) and the section parameters,
/// without the run's name: the key of the run cache (two runs with this value compute the same
/// bytes, whatever they are called; see `docs/cluster.md`).
pub fn scenario_fingerprint(sc: &Scenario, section: &section::Params) -> String {
    let full = full_value(sc)
        .ok()
        .and_then(|v| serde_json::to_string(&v).ok())
        .unwrap_or_default();
    fnv1a(&format!("{full}\n{section:?}"))
}

/// The plan file's format tag (first key of `plan.json`).
pub const PLAN_FORMAT: &str = "cutface sweep plan 1";

/// One run of a [`Plan`]: the case, addressable by `index`, with its fingerprints and folder.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct PlannedRun {
    /// Position in the plan, from 0 (`--index`).
    pub index: usize,
    /// Run name: folder `runs/<name>/` of the plan's output folder and row label.
    pub name: String,
    /// [`fingerprint`] of the run.
    pub fingerprint: String,
    /// [`scenario_fingerprint`] of the run: the run-cache key.
    pub scenario_fingerprint: String,
    /// The scenario file it came from (absolute).
    pub config: PathBuf,
    /// Folder its relative paths start from (absolute).
    pub base: PathBuf,
    /// Swept (key as given, value) pairs.
    pub swept: Vec<(String, f64)>,
    /// The full scenario with the swept values applied (the plan runs this, not the file).
    pub scenario: Scenario,
}

/// A sweep written down: the expanded, fingerprinted runs, the section parameters that score
/// their faces and the shared output folder. Running a plan (whole, a shard or one index) and
/// merging it need nothing else, so it can be split across machines.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Plan {
    /// [`PLAN_FORMAT`].
    pub format: String,
    /// The shared output folder (absolute): `runs/<name>/`, the merged tables and figures.
    pub out: PathBuf,
    /// Section pipeline parameters.
    pub section: section::Params,
    /// The swept axes (the first is the figures' x axis).
    pub axes: Vec<SweepAxis>,
    /// The runs, in sweep order.
    pub runs: Vec<PlannedRun>,
    /// `validate` for the runs a DEM validation needs (`validate --plan`; its next round
    /// replaces the file); absent for a sweep.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub made_by: Option<String>,
}

impl Plan {
    /// The plan of `cases` (see [`expand`]) into `out` (made absolute).
    pub fn new(cases: &[Case], axes: &[SweepAxis], section: &section::Params, out: &Path) -> Plan {
        let abs = |p: &Path| crate::safe_out::normalise(p);
        Plan {
            format: PLAN_FORMAT.to_string(),
            out: abs(out),
            section: section.clone(),
            axes: axes.to_vec(),
            runs: cases
                .iter()
                .enumerate()
                .map(|(index, c)| PlannedRun {
                    index,
                    name: c.name.clone(),
                    fingerprint: fingerprint(c, section),
                    scenario_fingerprint: scenario_fingerprint(&c.scenario, section),
                    config: abs(&c.config),
                    base: abs(&c.base),
                    swept: c.swept.clone(),
                    scenario: c.scenario.clone(),
                })
                .collect(),
            made_by: None,
        }
    }

    /// The runs as cases (for the runner and the figures).
    pub fn cases(&self) -> Vec<Case> {
        self.runs
            .iter()
            .map(|r| Case {
                name: r.name.clone(),
                config: r.config.clone(),
                base: r.base.clone(),
                scenario: r.scenario.clone(),
                swept: r.swept.clone(),
            })
            .collect()
    }

    /// The plan as pretty JSON (deterministic: same sweep, same bytes).
    pub fn to_json(&self) -> Result<String> {
        serde_json::to_string_pretty(self)
            .map(|s| s + "\n")
            .map_err(|e| Error::Sim(format!("plan as JSON: {e}")))
    }

    /// Reads and checks a plan file: its format, that indexes count from 0, that names are
    /// unique folder names, and that every fingerprint matches its run (an edited plan, or one
    /// written by another version of cutface, is refused rather than run under a wrong key).
    pub fn read(path: &Path) -> Result<Plan> {
        let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
        let bad = |m: String| Error::parse(path, None, m);
        let v: serde_json::Value = serde_json::from_str(&text)
            .map_err(|e| Error::parse(path, Some(e.line()), e.to_string()))?;
        match v.get("format").and_then(|f| f.as_str()) {
            Some(PLAN_FORMAT) => {}
            Some(f) => return Err(bad(format!("`format` is `{f}`, expected `{PLAN_FORMAT}`"))),
            None => {
                return Err(bad(format!(
                    "not a sweep plan (no `format`: `{PLAN_FORMAT}`); write one with \
                     `cutface simulate --config … --sweep … --plan FILE`"
                )))
            }
        }
        let plan: Plan = serde_json::from_value(v).map_err(|e| bad(e.to_string()))?;
        if !plan.out.is_absolute() {
            return Err(bad(format!(
                "`out` ({}) must be an absolute path",
                plan.out.display()
            )));
        }
        let mut names = std::collections::HashSet::new();
        for (k, r) in plan.runs.iter().enumerate() {
            let at = |m: String| bad(format!("runs[{k}] ({}): {m}", r.name));
            if r.index != k {
                return Err(at(format!("`index` is {}, expected {k}", r.index)));
            }
            if r.name.is_empty()
                || r.name.starts_with('.')
                || !r
                    .name
                    .chars()
                    .all(|c| c.is_ascii_alphanumeric() || matches!(c, '.' | '-' | '_'))
            {
                return Err(at(
                    "`name` must be a plain folder name (letters, digits, . - _)".into(),
                ));
            }
            if !names.insert(r.name.clone()) {
                return Err(at("`name` appears twice".into()));
            }
            r.scenario.validate().map_err(|e| at(e.to_string()))?;
            let case = Case {
                name: r.name.clone(),
                config: r.config.clone(),
                base: r.base.clone(),
                scenario: r.scenario.clone(),
                swept: r.swept.clone(),
            };
            if fingerprint(&case, &plan.section) != r.fingerprint
                || scenario_fingerprint(&r.scenario, &plan.section) != r.scenario_fingerprint
            {
                return Err(at(
                    "its fingerprint does not match its scenario (the plan was edited, or \
                     written by another version of cutface); write the plan again"
                        .into(),
                ));
            }
        }
        Ok(plan)
    }

    /// The indexes of the runs `sel` picks: all, a shard's share (every N-th run from K), or
    /// one index.
    pub fn select(&self, sel: Selection) -> Result<Vec<usize>> {
        let n = self.runs.len();
        match sel {
            Selection::All => Ok((0..n).collect()),
            Selection::Shard { k, n: shards } => Ok((0..n).filter(|i| i % shards == k).collect()),
            Selection::Index(i) if i < n => Ok(vec![i]),
            Selection::Index(i) => Err(Error::param(
                "--index",
                format!(
                    "{i} is past the plan's last run ({} runs: 0…{})",
                    n,
                    n.saturating_sub(1)
                ),
            )),
        }
    }
}

/// Which runs of a plan a process runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Selection {
    /// Every run.
    All,
    /// Shard `k` of `n` (from 0, like `$SLURM_ARRAY_TASK_ID` of `--array=0-(n-1)`): the runs
    /// whose index is `k` modulo `n`, so neighbouring grid points spread over the shards.
    Shard {
        /// This shard, 0 ≤ k < n.
        k: usize,
        /// Number of shards.
        n: usize,
    },
    /// The run of this index.
    Index(usize),
}

impl Selection {
    /// Parses `K/N` (`--shard`).
    pub fn parse_shard(s: &str) -> Result<Selection> {
        let bad = |m: &str| Error::param("--shard", format!("`{s}`: {m}"));
        let (k, n) = s
            .split_once('/')
            .ok_or_else(|| bad("expected K/N, e.g. 0/4"))?;
        let k: usize = k
            .trim()
            .parse()
            .map_err(|_| bad("K is not a whole number"))?;
        let n: usize = n
            .trim()
            .parse()
            .map_err(|_| bad("N is not a whole number"))?;
        if n == 0 {
            return Err(bad("N must be at least 1"));
        }
        if k >= n {
            return Err(bad(
                "K counts from 0, so it must be below N (shards 0/N … (N-1)/N)",
            ));
        }
        Ok(Selection::Shard { k, n })
    }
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
    fn shards_split_the_plan_without_overlap() {
        assert_eq!(
            Selection::parse_shard("1/4").unwrap(),
            Selection::Shard { k: 1, n: 4 }
        );
        for bad in ["4/4", "1", "a/2", "0/0", "-1/2"] {
            assert!(Selection::parse_shard(bad).is_err(), "{bad}");
        }
        let sc = Scenario::parse(
            std::path::Path::new("cut_small.toml"),
            crate::experiment::cut::DEMO_SCENARIO,
        )
        .unwrap();
        let sf = ScenarioFile {
            scenario: sc,
            path: "cut_small.toml".into(),
            text: String::new(),
        };
        let axes = vec!["blade_angle_deg=20,30,40,50,60".parse().unwrap()];
        let cases = expand(&[sf], &axes).unwrap();
        let plan = Plan::new(
            &cases,
            &axes,
            &section::Params::default(),
            Path::new("/tmp/x"),
        );
        // Every index in exactly one of 3 shards, round robin (hand-enumerated).
        let shards: Vec<Vec<usize>> = (0..3)
            .map(|k| plan.select(Selection::Shard { k, n: 3 }).unwrap())
            .collect();
        assert_eq!(shards, vec![vec![0, 3], vec![1, 4], vec![2]]);
        assert_eq!(plan.select(Selection::Index(4)).unwrap(), vec![4]);
        assert!(plan.select(Selection::Index(5)).is_err());
        // The cache key ignores the name, the run fingerprint does not.
        let mut c2 = cases[0].clone();
        c2.name = "other".into();
        let p = section::Params::default();
        assert_ne!(fingerprint(&c2, &p), fingerprint(&cases[0], &p));
        assert_eq!(
            scenario_fingerprint(&c2.scenario, &p),
            plan.runs[0].scenario_fingerprint
        );
        assert_ne!(
            plan.runs[0].scenario_fingerprint,
            plan.runs[1].scenario_fingerprint
        );
        // JSON round trip keeps every fingerprint.
        let d = tempfile::tempdir().unwrap();
        let f = d.path().join("plan.json");
        std::fs::write(&f, plan.to_json().unwrap()).unwrap();
        let back = Plan::read(&f).unwrap();
        assert_eq!(back.to_json().unwrap(), plan.to_json().unwrap());
        // An edited scenario is caught by its fingerprint.
        let edited = plan
            .to_json()
            .unwrap()
            .replacen("\"rpm\": 300.0", "\"rpm\": 301.0", 1);
        assert_ne!(edited, plan.to_json().unwrap());
        std::fs::write(&f, edited).unwrap();
        let e = Plan::read(&f).unwrap_err().to_string();
        assert!(e.contains("fingerprint") && e.contains("plan.json"), "{e}");
    }

    #[test]
    fn keys_resolve_and_values_are_set_and_checked() {
        let sc = Scenario::parse(
            std::path::Path::new("cut_small.toml"),
            crate::experiment::cut::DEMO_SCENARIO,
        )
        .unwrap();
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
