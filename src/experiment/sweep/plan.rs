//! A sweep as a pure plan: the swept parameters ([`SweepAxis`]), the scenario with a parameter
//! set by its dotted key, and the expanded list of runs ([`Case`]), each with its name and a
//! fingerprint of its full configuration — nothing runs here, so a plan can be split.

use std::path::PathBuf;

use crate::error::{Error, Result};
use crate::experiment::cut::CutConfig;
use crate::experiment::scenario::{Scenario, ScenarioFile};
use crate::section;
use crate::table::fmt_f64;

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

/// FNV-1a 64 of the run's configuration: the scenario, the section parameters and the name.
pub fn fingerprint(case: &Case, section: &section::Params) -> String {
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
