//! The tool-group comparison behind `cutface compare`: group summaries of numeric columns,
//! pairwise tests against a reference group (or all pairs), Holm correction, and failure-rate
//! statistics — one [`CompareReport`] computed from any cutface [`Table`].

use super::bootstrap::{bootstrap_means, MeanBootstrap};
use super::brown_forsythe::{brown_forsythe, FTest};
use super::describe::{summarize, Summary};
use super::failure::{failure_report, FailureReport};
use super::hedges::{hedges_g, HedgesG};
use super::holm::holm;
use super::mann_whitney::{mann_whitney, MannWhitney};
use super::shapiro_wilk::{shapiro_wilk, ShapiroWilk};
use super::welch::{welch_t, WelchT};
use crate::error::{Error, Result};
use crate::table::Table;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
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

/// A statistic, or why it could not be computed for these data (never a NaN).
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(untagged)]
pub enum Outcome<T> {
    /// The computed value.
    Ok(T),
    /// Why there is no value.
    Unavailable {
        /// The reason, in words.
        unavailable: String,
    },
}

impl<T> Outcome<T> {
    /// The value, if there is one.
    pub fn ok(&self) -> Option<&T> {
        match self {
            Outcome::Ok(v) => Some(v),
            Outcome::Unavailable { .. } => None,
        }
    }
    fn from_result(r: Result<T>) -> Self {
        match r {
            Ok(v) => Outcome::Ok(v),
            Err(e) => Outcome::Unavailable {
                unavailable: e.to_string(),
            },
        }
    }
}

/// One group as found in the table.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct GroupInfo {
    /// The group's label.
    pub name: String,
    /// Rows of the table in this group.
    pub rows: usize,
    /// Of those, rows with `status = failed` (left out of every metric).
    pub failed: usize,
    /// Of the rows not failed, those flagged by the quality checks (`qc = warn: …`); left out
    /// of every metric with `exclude_qc`.
    pub flagged: usize,
}

/// The summary of one group for one metric.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct GroupSummary {
    /// The group's label.
    pub group: String,
    /// Descriptive statistics.
    #[serde(flatten)]
    pub summary: Summary,
    /// Rows of the group (not failed) with an empty cell in this metric.
    pub missing: usize,
    /// Shapiro–Wilk test of normality for this group.
    pub shapiro: Outcome<ShapiroWilk>,
    /// The values, for plots (not written to JSON).
    #[serde(skip)]
    pub values: Vec<f64>,
}

/// One group compared with a reference group on one metric (`group` minus `reference`).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Comparison {
    /// The group compared.
    pub group: String,
    /// The reference group.
    pub reference: String,
    /// mean(group) − mean(reference), in the metric's unit.
    pub diff_mean: f64,
    /// mean(group) / mean(reference); `None` when the reference mean is 0.
    pub ratio_mean: Option<f64>,
    /// (mean(group) − mean(reference)) / mean(reference) × 100.
    pub change_pct: Option<f64>,
    /// The study's "improvement", (mean(reference) − mean(group)) / mean(reference) × 100.
    pub improvement_pct: Option<f64>,
    /// SD(group) / SD(reference); `None` when the reference SD is 0.
    pub sd_ratio: Option<f64>,
    /// BCa bootstrap intervals of the difference and ratio of means.
    pub bootstrap: Outcome<MeanBootstrap>,
    /// Welch's t-test.
    pub welch: Outcome<WelchT>,
    /// Holm-adjusted Welch p-value over every Welch test in the report.
    pub welch_p_holm: Option<f64>,
    /// Mann–Whitney U test.
    pub mann_whitney: Outcome<MannWhitney>,
    /// Holm-adjusted Mann–Whitney p-value over every Mann–Whitney test in the report.
    pub mann_whitney_p_holm: Option<f64>,
    /// Hedges' g with its confidence interval.
    pub hedges_g: Outcome<HedgesG>,
    /// Brown–Forsythe test of equal variances.
    pub brown_forsythe: Outcome<FTest>,
    /// Holm-adjusted Brown–Forsythe p-value over every Brown–Forsythe test in the report.
    pub brown_forsythe_p_holm: Option<f64>,
}

/// Everything computed for one metric.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct MetricReport {
    /// The column.
    pub metric: String,
    /// Its unit, from the column name's suffix (`µm`, `px`, `°`, `N`, …), if known.
    pub unit: Option<String>,
    /// Per-group summaries, in group order.
    pub groups: Vec<GroupSummary>,
    /// Pairwise comparisons.
    pub comparisons: Vec<Comparison>,
}

/// The whole comparison: what [`compare`] returns and every output is written from.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CompareReport {
    /// The table's file, when known.
    pub table: Option<String>,
    /// The configuration used (with the resolved metrics and reference).
    pub config: CompareConfig,
    /// Groups in table order.
    pub groups: Vec<GroupInfo>,
    /// The reference group, when comparisons are against one.
    pub reference: Option<String>,
    /// Whether the reference was chosen by default (first group) rather than given.
    pub reference_is_default: bool,
    /// Rows left out because a `by` cell is empty.
    pub ungrouped_rows: usize,
    /// One entry per metric.
    pub metrics: Vec<MetricReport>,
    /// Failure-mode rates, when the table has failure-mode columns.
    pub failure: Option<FailureReport>,
    /// Plain-language notes: where the data cannot support a claim, which test to trust.
    pub notes: Vec<String>,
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

fn group_rows(table: &Table, by: &[String], exclude_qc: bool) -> Result<Grouping> {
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
fn pairs(names: &[String], reference: Option<usize>, all_pairs: bool) -> Vec<(usize, usize)> {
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

fn default_metric(table: &Table) -> Result<String> {
    for m in ["ra_c_um", "ra_c_px"] {
        if table.col(m).is_some() && table.f64_column(m)?.iter().any(Option::is_some) {
            return Ok(m.to_string());
        }
    }
    Err(Error::column(
        table.path.as_deref(),
        "ra_c_um",
        "no metric given (--metric) and the table has no values in ra_c_um or ra_c_px",
    ))
}

/// The unit of a column from its name's suffix, e.g. `ra_c_um` → `µm`.
pub fn unit_of(column: &str) -> Option<&'static str> {
    const UNITS: &[(&str, &str)] = &[
        ("_m_s", "m/s"),
        ("_um", "µm"),
        ("_px", "px"),
        ("_mm", "mm"),
        ("_deg", "°"),
        ("_pct", "%"),
        ("_n", "N"),
        ("_s", "s"),
        ("_j", "J"),
        ("_pa", "Pa"),
        ("_kg", "kg"),
        ("_rpm", "rpm"),
    ];
    UNITS
        .iter()
        .find(|(suffix, _)| column.ends_with(suffix))
        .map(|(_, u)| *u)
}

/// Compares the groups of `table` as `cfg` says.
///
/// Rows with `status = failed` are left out of every metric and counted in
/// [`GroupInfo::failed`]; empty cells are left out and counted in [`GroupSummary::missing`].
///
/// # Errors
/// A missing `by` or metric column, a non-numeric cell in a metric, fewer than two groups, a
/// group with fewer than 2 values, a metric whose values are all equal, or a reference group
/// that does not exist — each message names the column or group.
pub fn compare(table: &Table, cfg: &CompareConfig) -> Result<CompareReport> {
    cfg.validate()?;
    let path = table.path.as_deref();
    let grouping = group_rows(table, &cfg.by, cfg.exclude_qc)?;
    let names = &grouping.names;
    let by_label = cfg.by.join("/");
    if names.len() < 2 {
        return Err(Error::column(
            path,
            &by_label,
            match names.first() {
                Some(n) => format!("only one group (`{n}`); nothing to compare"),
                None => "no rows with a group label; nothing to compare".to_string(),
            },
        ));
    }
    let reference = match &cfg.reference {
        Some(r) => Some(names.iter().position(|n| n == r).ok_or_else(|| {
            Error::param(
                "reference",
                format!(
                    "no group `{r}` in column `{by_label}` (groups: {})",
                    names.join(", ")
                ),
            )
        })?),
        None if cfg.all_pairs => None,
        None => Some(0),
    };
    let pair_idx = pairs(names, reference, cfg.all_pairs);
    let mut groups: Vec<GroupInfo> = names
        .iter()
        .map(|n| GroupInfo {
            name: n.clone(),
            rows: 0,
            failed: 0,
            flagged: 0,
        })
        .collect();
    let mut ungrouped_rows = 0;
    for ((g, f), w) in grouping
        .of_row
        .iter()
        .zip(&grouping.failed)
        .zip(&grouping.flagged)
    {
        match g {
            Some(g) => {
                groups[*g].rows += 1;
                groups[*g].failed += usize::from(*f && !*w);
                groups[*g].flagged += usize::from(*w);
            }
            None => ungrouped_rows += 1,
        }
    }
    let metric_names = if cfg.metrics.is_empty() {
        vec![default_metric(table)?]
    } else {
        cfg.metrics.clone()
    };
    let mut notes = Vec::new();
    let mut metrics = Vec::new();
    for (mi, metric) in metric_names.iter().enumerate() {
        metrics.push(metric_report(
            table, cfg, &grouping, metric, &pair_idx, mi, &mut notes,
        )?);
    }
    apply_holm(&mut metrics);
    for m in &metrics {
        comparison_notes(m, cfg.alpha, &mut notes);
    }
    let failure = failure_report(table, &grouping, &pair_idx, cfg, &mut notes)?;
    let failed: usize = groups.iter().map(|g| g.failed).sum();
    if failed > 0 {
        let per: Vec<String> = groups
            .iter()
            .filter(|g| g.failed > 0)
            .map(|g| format!("{} {}", g.name, g.failed))
            .collect();
        notes.insert(
            0,
            format!(
                "{failed} row(s) with status = failed are left out of every metric ({}).",
                per.join(", ")
            ),
        );
    }
    let flagged: usize = groups.iter().map(|g| g.flagged).sum();
    if flagged > 0 {
        let per: Vec<String> = groups
            .iter()
            .map(|g| format!("{} {} of {}", g.name, g.flagged, g.rows))
            .collect();
        notes.insert(
            0,
            format!(
                "{flagged} row(s) flagged by the quality checks (qc = warn) are {} ({}).",
                if cfg.exclude_qc {
                    "left out of every metric (--exclude-qc)"
                } else {
                    "included; --exclude-qc leaves them out"
                },
                per.join(", ")
            ),
        );
    }
    if ungrouped_rows > 0 {
        notes.insert(
            0,
            format!("{ungrouped_rows} row(s) have an empty `{by_label}` cell and are left out."),
        );
    }
    let mut config = cfg.clone();
    config.metrics = metric_names;
    Ok(CompareReport {
        table: table.path.as_ref().map(|p| p.display().to_string()),
        config,
        groups,
        reference: reference.map(|r| names[r].clone()),
        reference_is_default: cfg.reference.is_none() && reference.is_some(),
        ungrouped_rows,
        metrics,
        failure,
        notes,
    })
}

fn metric_report(
    table: &Table,
    cfg: &CompareConfig,
    grouping: &Grouping,
    metric: &str,
    pair_idx: &[(usize, usize)],
    metric_index: usize,
    notes: &mut Vec<String>,
) -> Result<MetricReport> {
    let path = table.path.as_deref();
    let column = table.f64_column(metric)?;
    let k = grouping.names.len();
    let mut values: Vec<Vec<f64>> = vec![Vec::new(); k];
    let mut missing = vec![0usize; k];
    for ((v, g), failed) in column.iter().zip(&grouping.of_row).zip(&grouping.failed) {
        let (Some(g), false) = (g, failed) else {
            continue;
        };
        match v {
            Some(x) => values[*g].push(*x),
            None => missing[*g] += 1,
        }
    }
    for (name, v) in grouping.names.iter().zip(&values) {
        if v.len() < 2 {
            return Err(Error::column(
                path,
                metric,
                format!(
                    "group `{name}` has {} value(s); every group needs at least 2",
                    v.len()
                ),
            ));
        }
    }
    let first = values[0][0];
    if values.iter().flatten().all(|&x| x == first) {
        let n: usize = values.iter().map(Vec::len).sum();
        return Err(Error::column(
            path,
            metric,
            format!("all {n} values are equal ({first}); nothing to compare"),
        ));
    }
    let mut groups = Vec::with_capacity(k);
    for ((name, v), miss) in grouping.names.iter().zip(&values).zip(&missing) {
        let summary = summarize(v, cfg.level)?;
        if summary.sd == 0.0 {
            notes.push(format!(
                "{metric}: every value in group `{name}` is {} (SD 0).",
                crate::table::fmt_f64(v[0])
            ));
        }
        if *miss > 0 {
            notes.push(format!(
                "{metric}: {miss} row(s) of group `{name}` have no value and are left out."
            ));
        }
        groups.push(GroupSummary {
            group: name.clone(),
            summary,
            missing: *miss,
            shapiro: Outcome::from_result(shapiro_wilk(v)),
            values: v.clone(),
        });
    }
    // Each comparison has its own random stream, so running them in parallel changes nothing
    // in the result.
    let comparisons = pair_idx
        .par_iter()
        .enumerate()
        .map(|(pi, &(g, r))| {
            let stream = (metric_index * pair_idx.len() + pi) as u64;
            compare_pair(&groups[g], &groups[r], cfg, stream)
        })
        .collect();
    Ok(MetricReport {
        metric: metric.to_string(),
        unit: unit_of(metric).map(str::to_string),
        groups,
        comparisons,
    })
}

fn compare_pair(
    g: &GroupSummary,
    r: &GroupSummary,
    cfg: &CompareConfig,
    stream: u64,
) -> Comparison {
    let (a, b) = (&g.values[..], &r.values[..]);
    let (ma, mb) = (g.summary.mean, r.summary.mean);
    let nonzero_ref = mb != 0.0;
    let mut rng = ChaCha8Rng::seed_from_u64(cfg.seed);
    rng.set_stream(stream);
    Comparison {
        group: g.group.clone(),
        reference: r.group.clone(),
        diff_mean: ma - mb,
        ratio_mean: nonzero_ref.then(|| ma / mb),
        change_pct: nonzero_ref.then(|| (ma - mb) / mb * 100.0),
        improvement_pct: nonzero_ref.then(|| (mb - ma) / mb * 100.0),
        sd_ratio: (r.summary.sd > 0.0).then(|| g.summary.sd / r.summary.sd),
        bootstrap: Outcome::from_result(bootstrap_means(a, b, cfg.resamples, cfg.level, &mut rng)),
        welch: Outcome::from_result(welch_t(a, b)),
        welch_p_holm: None,
        mann_whitney: Outcome::from_result(mann_whitney(a, b)),
        mann_whitney_p_holm: None,
        hedges_g: Outcome::from_result(hedges_g(a, b, cfg.level)),
        brown_forsythe: Outcome::from_result(brown_forsythe(&[a, b])),
        brown_forsythe_p_holm: None,
    }
}

/// Holm over every available p-value of one test across all metrics and pairs.
fn apply_holm(metrics: &mut [MetricReport]) {
    type Get = fn(&Comparison) -> Option<f64>;
    type Set = fn(&mut Comparison, f64);
    let families: [(Get, Set); 3] = [
        (
            |c| c.welch.ok().map(|w| w.p),
            |c, p| c.welch_p_holm = Some(p),
        ),
        (
            |c| c.mann_whitney.ok().map(|m| m.p),
            |c, p| c.mann_whitney_p_holm = Some(p),
        ),
        (
            |c| c.brown_forsythe.ok().map(|f| f.p),
            |c, p| c.brown_forsythe_p_holm = Some(p),
        ),
    ];
    for (get, set) in families {
        let mut at = Vec::new();
        let mut ps = Vec::new();
        for (mi, m) in metrics.iter().enumerate() {
            for (ci, c) in m.comparisons.iter().enumerate() {
                if let Some(p) = get(c) {
                    at.push((mi, ci));
                    ps.push(p);
                }
            }
        }
        for ((mi, ci), p) in at.into_iter().zip(holm(&ps)) {
            set(&mut metrics[mi].comparisons[ci], p);
        }
    }
}

fn comparison_notes(m: &MetricReport, alpha: f64, notes: &mut Vec<String>) {
    let metric = &m.metric;
    for g in &m.groups {
        if let Some(s) = g.shapiro.ok() {
            if s.p < alpha {
                notes.push(format!(
                    "{metric}: group `{}` does not look normal (Shapiro–Wilk p = {}); trust \
                     the Mann–Whitney test and the bootstrap intervals over Welch's t.",
                    g.group,
                    super::report::fmt_p(s.p)
                ));
            }
        }
        if g.summary.n < 8 {
            notes.push(format!(
                "{metric}: group `{}` has only {} values; tests have little power and \
                 Shapiro–Wilk rarely rejects at this size.",
                g.group, g.summary.n
            ));
        }
    }
    for c in &m.comparisons {
        let (Some(w), Some(u)) = (c.welch.ok(), c.mann_whitney.ok()) else {
            continue;
        };
        if (w.p < alpha) != (u.p < alpha) {
            notes.push(format!(
                "{metric}, {} vs {}: Welch (p = {}) and Mann–Whitney (p = {}) disagree at \
                 α = {alpha}; the difference is not robust.",
                c.group,
                c.reference,
                super::report::fmt_p(w.p),
                super::report::fmt_p(u.p)
            ));
        }
        if let (Some(p), Some(h)) = (Some(w.p), c.welch_p_holm) {
            if p < alpha && h >= alpha {
                notes.push(format!(
                    "{metric}, {} vs {}: Welch p = {} is significant only before the Holm \
                     correction (p_holm = {}).",
                    c.group,
                    c.reference,
                    super::report::fmt_p(p),
                    super::report::fmt_p(h)
                ));
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Each field's doc states its default; this keeps the docs and `Default` in step.
    #[test]
    fn config_docs_match_default() {
        let src = include_str!("compare.rs");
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
        assert_eq!(checked, 9);
    }

    #[test]
    fn units_from_names() {
        assert_eq!(unit_of("ra_c_um"), Some("µm"));
        assert_eq!(unit_of("ra_c_px"), Some("px"));
        assert_eq!(unit_of("peak_radial_n"), Some("N"));
        assert_eq!(unit_of("feed_m_s"), Some("m/s"));
        assert_eq!(unit_of("rsk"), None);
    }

    #[test]
    fn all_pairs_orientation() {
        let names: Vec<String> = ["a", "b", "c"].iter().map(|s| s.to_string()).collect();
        assert_eq!(pairs(&names, None, true), vec![(1, 0), (2, 0), (2, 1)]);
        assert_eq!(pairs(&names, Some(2), true), vec![(1, 0), (0, 2), (1, 2)]);
        assert_eq!(pairs(&names, Some(1), false), vec![(0, 1), (2, 1)]);
    }
}
