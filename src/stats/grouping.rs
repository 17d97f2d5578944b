//! How rows form groups: the comparison's configuration ([`CompareConfig`]) and the sorting
//! of a table's rows into groups and pairs, shared by the metric comparison and the
//! failure-rate statistics.

use crate::error::{Error, Result};
use crate::table::Table;
use serde::Serialize;

/// What to compare and how. Every field's default is given in its doc; `Default` implements
/// them.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CompareConfig {
    /// Columns whose values define the groups (one or more; several are joined with `/` into
    /// one label such as `modular/30`). Default: `["tool"]`.
    pub by: Vec<String>,
    /// Numeric columns to compare. Default: empty, meaning `ra_c_um`, or `ra_c_px` when the
    /// table has no calibrated values.
    pub metrics: Vec<String>,
    /// The reference group's label; every other group is compared with it. Default: `None`,
    /// meaning the first group in table order (unless `all_pairs`).
    pub reference: Option<String>,
    /// Compare every pair of groups (the earlier group in table order acts as the reference of
    /// a pair, unless it involves `reference`). Default: `false`.
    pub all_pairs: bool,
    /// Confidence level of every interval (fraction). Default: 0.95.
    pub level: f64,
    /// Bootstrap resamples per comparison. Default: 10 000.
    pub resamples: usize,
    /// Seed of the bootstrap random stream. Default: 1.
    pub seed: u64,
    /// Significance level used only for the plain-language notes (fraction). Default: 0.05.
    pub alpha: f64,
    /// Row filters (`COLUMN OP VALUE`, see [`super::RowFilter`]); a row is compared when it
    /// passes every one. Default: empty.
    pub filters: Vec<String>,
    /// Column naming the experimental unit: rows sharing a value within a group are averaged
    /// into one sample before any test; `none` tests rows as they are. Default: None, meaning
    /// detected (see [`super::detect_unit`]).
    pub unit: Option<String>,
    /// Leave out rows flagged by the section quality checks (`qc` starting with `warn`), as
    /// failed rows are. Default: `false`.
    pub exclude_qc: bool,
}

impl Default for CompareConfig {
    fn default() -> Self {
        CompareConfig {
            by: vec!["tool".into()],
            metrics: Vec::new(),
            reference: None,
            all_pairs: false,
            level: 0.95,
            resamples: 10_000,
            seed: 1,
            alpha: 0.05,
            filters: Vec::new(),
            unit: None,
            exclude_qc: false,
        }
    }
}

impl CompareConfig {
    /// Checks the configuration on its own (no table needed).
    pub fn validate(&self) -> Result<()> {
        if self.by.is_empty() || self.by.iter().any(|c| c.trim().is_empty()) {
            return Err(Error::param(
                "by",
                "give at least one non-empty column name",
            ));
        }
        if !(self.level > 0.5 && self.level < 1.0) {
            return Err(Error::param(
                "level",
                format!("{} is not a confidence level in (0.5, 1)", self.level),
            ));
        }
        if !(self.alpha > 0.0 && self.alpha < 0.5) {
            return Err(Error::param(
                "alpha",
                format!("{} is not a significance level in (0, 0.5)", self.alpha),
            ));
        }
        if self.resamples < 1000 {
            return Err(Error::param(
                "resamples",
                format!(
                    "{} bootstrap resamples are too few (at least 1000)",
                    self.resamples
                ),
            ));
        }
        Ok(())
    }
}

/// The rows of a table sorted into groups.
pub(crate) struct Grouping {
    /// Group labels in table order.
    pub names: Vec<String>,
    /// For each row, its group index (`None`: empty `by` cell).
    pub of_row: Vec<Option<usize>>,
    /// For each row, whether it has `status = failed` (or, with `exclude_qc`, is flagged).
    pub failed: Vec<bool>,
    /// For each row not failed, whether its `qc` is a warning.
    pub flagged: Vec<bool>,
}

pub(crate) fn group_rows(table: &Table, by: &[String], exclude_qc: bool) -> Result<Grouping> {
    let cols = by
        .iter()
        .map(|c| table.require(c))
        .collect::<Result<Vec<_>>>()?;
    let status = table.col("status");
    let mut names: Vec<String> = Vec::new();
    let mut of_row = Vec::with_capacity(table.rows.len());
    let qc = table.col("qc");
    let mut failed = Vec::with_capacity(table.rows.len());
    let mut flagged = Vec::with_capacity(table.rows.len());
    for row in &table.rows {
        let f = status.is_some_and(|s| row[s].eq_ignore_ascii_case("failed"));
        let w = !f && qc.is_some_and(|q| row[q].trim_start().starts_with("warn"));
        failed.push(f || (exclude_qc && w));
        flagged.push(w);
        let parts: Vec<&str> = cols.iter().map(|&c| row[c].as_str()).collect();
        if parts.iter().any(|p| p.is_empty()) {
            of_row.push(None);
            continue;
        }
        let label = parts.join("/");
        let i = match names.iter().position(|n| *n == label) {
            Some(i) => i,
            None => {
                names.push(label);
                names.len() - 1
            }
        };
        of_row.push(Some(i));
    }
    Ok(Grouping {
        names,
        of_row,
        failed,
        flagged,
    })
}

/// The pairs (group, reference) to compare, as group indices.
pub(crate) fn pairs(
    names: &[String],
    reference: Option<usize>,
    all_pairs: bool,
) -> Vec<(usize, usize)> {
    let mut out = Vec::new();
    if all_pairs {
        for i in 0..names.len() {
            for j in i + 1..names.len() {
                out.push(if Some(j) == reference { (i, j) } else { (j, i) });
            }
        }
    } else if let Some(r) = reference {
        out.extend((0..names.len()).filter(|&g| g != r).map(|g| (g, r)));
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Each field's doc states its default; this keeps the docs and `Default` in step.
    #[test]
    fn config_docs_match_default() {
        let src = include_str!("grouping.rs");
        let start = src.find("pub struct CompareConfig {").unwrap();
        let body = &src[start + 26..start + src[start..].find("\n}").unwrap()];
        let defaults = serde_json::to_value(CompareConfig::default()).unwrap();
        let mut doc = String::new();
        let mut checked = 0;
        for line in body.lines().map(str::trim) {
            if let Some(d) = line.strip_prefix("///") {
                doc.push_str(d);
                doc.push(' ');
            } else if let Some(field) = line.strip_prefix("pub ").and_then(|l| l.split(':').next())
            {
                let at = doc
                    .find("Default: ")
                    .unwrap_or_else(|| panic!("{field}: no default in doc"));
                let stated = doc[at + 9..]
                    .split([',', ';'])
                    .next()
                    .unwrap()
                    .trim()
                    .trim_end_matches('.')
                    .replace(['`', ' '], "");
                let stated = match stated.as_str() {
                    "empty" => "[]".to_string(),
                    "None" => "null".to_string(),
                    other => other.to_string(),
                };
                let actual = defaults[field].to_string();
                assert_eq!(
                    stated, actual,
                    "doc of `{field}` says {stated}, Default is {actual}"
                );
                checked += 1;
                doc.clear();
            }
        }
        assert_eq!(checked, 11);
    }

    #[test]
    fn all_pairs_orientation() {
        let names: Vec<String> = ["a", "b", "c"].iter().map(|s| s.to_string()).collect();
        assert_eq!(pairs(&names, None, true), vec![(1, 0), (2, 0), (2, 1)]);
        assert_eq!(pairs(&names, Some(2), true), vec![(1, 0), (0, 2), (1, 2)]);
        assert_eq!(pairs(&names, Some(1), false), vec![(0, 1), (2, 1)]);
    }
}
