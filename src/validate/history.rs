//! The history of runs: one JSON object per line (time, model, effects, parameters, errors),
//! appended by every run, printed and plotted by `cutface validate --history`.

use super::report::{num, Report};
use crate::error::{Error, Result};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::fmt::Write;
use std::path::Path;

/// A parameter as recorded.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct HistParam {
    /// Value.
    pub value: f64,
    /// Standard error (null when not available).
    pub se: Option<f64>,
    /// Unit.
    pub unit: String,
}

/// Errors as recorded.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct HistErrors {
    /// χ²/dof.
    pub chi2_dof: f64,
    /// χ².
    pub chi2: f64,
    /// Points.
    pub n: usize,
    /// RMS relative error.
    pub rel_rmse: f64,
    /// AIC.
    pub aic: f64,
    /// BIC.
    pub bic: f64,
    /// Weighted RMSE per observable.
    pub wrmse: BTreeMap<String, f64>,
}

/// One run.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct HistoryEntry {
    /// 1-based run number in this history.
    pub run: usize,
    /// UTC time, RFC 3339.
    pub time: String,
    /// Measurements file.
    pub measured: String,
    /// Model label.
    pub model: String,
    /// Effects in the model.
    pub effects: Vec<String>,
    /// Parameters.
    pub parameters: BTreeMap<String, HistParam>,
    /// Errors.
    pub errors: HistErrors,
    /// Candidates declared supported in this run, best first.
    pub supported: Vec<String>,
}

/// UTC now as `YYYY-MM-DDTHH:MM:SSZ`.
pub fn now_rfc3339() -> String {
    let secs = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.as_secs() as i64)
        .unwrap_or(0);
    let (days, rem) = (secs.div_euclid(86_400), secs.rem_euclid(86_400));
    // Civil date from days since 1970-01-01 (H. Hinnant's algorithm).
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z - era * 146_097;
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let d = doy - (153 * mp + 2) / 5 + 1;
    let m = if mp < 10 { mp + 3 } else { mp - 9 };
    let y = yoe + era * 400 + i64::from(m <= 2);
    format!(
        "{y:04}-{m:02}-{d:02}T{:02}:{:02}:{:02}Z",
        rem / 3600,
        rem % 3600 / 60,
        rem % 60
    )
}

/// Reads a history file (missing file: empty history). A bad line is an error naming it.
pub fn read(path: &Path) -> Result<Vec<HistoryEntry>> {
    let text = match std::fs::read_to_string(path) {
        Ok(t) => t,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(Vec::new()),
        Err(e) => return Err(Error::io(path, e)),
    };
    text.lines()
        .enumerate()
        .filter(|(_, l)| !l.trim().is_empty())
        .map(|(i, l)| {
            serde_json::from_str(l).map_err(|e| Error::parse(path, Some(i + 1), e.to_string()))
        })
        .collect()
}

/// The entry a report makes (run number set by [`append`]).
pub fn entry(report: &Report) -> HistoryEntry {
    let e = &report.error.overall;
    HistoryEntry {
        run: 0,
        time: now_rfc3339(),
        measured: report.measured.clone(),
        model: report.model.clone(),
        effects: report.effects.clone(),
        parameters: report
            .fit
            .params
            .iter()
            .map(|p| {
                (
                    p.name.clone(),
                    HistParam {
                        value: p.value,
                        se: p.se.is_finite().then_some(p.se),
                        unit: p.unit.clone(),
                    },
                )
            })
            .collect(),
        errors: HistErrors {
            chi2_dof: e.chi2_dof,
            chi2: e.chi2,
            n: e.n,
            rel_rmse: e.rel_rmse,
            aic: e.aic,
            bic: e.bic,
            wrmse: report
                .error
                .per_observable
                .iter()
                .map(|o| (o.observable.clone(), o.wrmse))
                .collect(),
        },
        supported: report
            .candidates
            .as_ref()
            .map(|c| {
                c.ranking
                    .iter()
                    .filter(|k| k.supported)
                    .map(|k| k.name.clone())
                    .collect()
            })
            .unwrap_or_default(),
    }
}

/// Appends the report's entry to the history at `path` (atomically: the whole file is
/// rewritten through a temporary file) and returns it.
pub fn append(path: &Path, report: &Report) -> Result<HistoryEntry> {
    let mut all = read(path)?;
    let mut e = entry(report);
    e.run = all.last().map(|l| l.run + 1).unwrap_or(1);
    all.push(e.clone());
    let mut s = String::new();
    for x in &all {
        s.push_str(&serde_json::to_string(x).expect("history entry is JSON"));
        s.push('\n');
    }
    crate::table::write_atomic(path, s.as_bytes())?;
    Ok(e)
}

fn label(e: &HistoryEntry) -> String {
    if e.effects.is_empty() {
        format!("{} (baseline)", e.model)
    } else {
        format!("{} + {}", e.model, e.effects.join(" + "))
    }
}

/// The history as a table for the terminal.
pub fn text(entries: &[HistoryEntry]) -> String {
    let mut s = String::new();
    if entries.is_empty() {
        s.push_str("no runs recorded yet\n");
        return s;
    }
    let _ = writeln!(
        s,
        "{:>3}  {:<20}  {:>9}  {:>9}  {:>10}  model + effects  [supported next]",
        "run", "time", "χ²/dof", "rel err", "BIC"
    );
    for e in entries {
        let sup = if e.supported.is_empty() {
            String::new()
        } else {
            format!("  [{}]", e.supported.join(", "))
        };
        let _ = writeln!(
            s,
            "{:>3}  {:<20}  {:>9}  {:>8} %  {:>10}  {}{sup}",
            e.run,
            e.time,
            num(e.errors.chi2_dof),
            num(100.0 * e.errors.rel_rmse),
            num(e.errors.bic),
            label(e)
        );
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn time_format_is_rfc3339() {
        let t = now_rfc3339();
        assert_eq!(t.len(), 20, "{t}");
        assert!(t.starts_with("20") && t.ends_with('Z') && &t[10..11] == "T");
    }

    #[test]
    fn bad_history_line_is_named() {
        let d = tempfile::tempdir().unwrap();
        let p = d.path().join("h.jsonl");
        std::fs::write(&p, "\n{oops\n").unwrap();
        let e = read(&p).unwrap_err().to_string();
        assert!(e.contains("h.jsonl:2:"), "{e}");
        assert!(read(&d.path().join("none.jsonl")).unwrap().is_empty());
    }
}
