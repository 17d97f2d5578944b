//! Writing a [`CompareReport`]: the terminal text, one flat table (CSV) with a row per
//! summary, comparison, rate, rate comparison, agreement and note, and JSON. Nothing undefined
//! is ever printed as a number: missing values are empty cells, `null`, or words.

use super::compare::{CompareReport, Comparison, MetricReport, Outcome};
use super::failure::FailureReport;
use super::format::fmt_p;
use super::mann_whitney::MwuMethod;
use crate::error::Result;
use crate::table::Table;
use std::fmt::Write as _;
use std::path::Path;

/// Decimals that show about four significant digits of numbers around `scale`.
fn decimals_for(scale: f64) -> usize {
    if !(scale.is_finite() && scale > 0.0) {
        return 3;
    }
    (3 - scale.log10().floor() as i64).clamp(0, 6) as usize
}

fn num(x: f64, d: usize) -> String {
    if x.is_finite() {
        format!("{x:.d$}")
    } else {
        "n/a".into()
    }
}

/// A general number with about four significant digits (statistics such as t, g, F).
fn stat(x: f64) -> String {
    num(x, decimals_for(x.abs().max(1e-12)).min(4))
}

/// A human name for a metric column, e.g. `ra_c_um` → `Ra_c`.
pub fn metric_label(metric: &str) -> String {
    let unit_free = [
        "_um", "_px", "_mm", "_deg", "_pct", "_n", "_s", "_j", "_pa", "_m_s",
    ]
    .iter()
    .find_map(|s| metric.strip_suffix(s))
    .unwrap_or(metric);
    match unit_free {
        "ra_c" => "Ra_c".into(),
        "ra_c_line" => "Ra_c, tilt removed".into(),
        "ra_c_mean" => "Ra_c about the mean line".into(),
        "tilt" => "face tilt".into(),
        "ra" => "Ra".into(),
        "rq" => "Rq".into(),
        "rz" => "Rz".into(),
        "rt" => "Rt".into(),
        "rp" => "Rp".into(),
        "rv" => "Rv".into(),
        "rsk" => "Rsk".into(),
        "rku" => "Rku".into(),
        "rsm" => "RSm".into(),
        "rdq" => "Rdq".into(),
        other => other.replace('_', " "),
    }
}

/// The axis label of a metric: `Ra_c (µm)`.
pub fn axis_label(m: &MetricReport) -> String {
    match &m.unit {
        Some(u) => format!("{} ({u})", metric_label(&m.metric)),
        None => metric_label(&m.metric),
    }
}

impl CompareReport {
    /// The report as text for a terminal: per metric a table of group summaries and, per pair,
    /// the study-style comparison with every test; then failure rates, agreement and notes.
    pub fn to_text(&self) -> String {
        let mut s = String::new();
        let by = self.config.by.join("/");
        let _ = writeln!(
            s,
            "cutface compare{}",
            self.table
                .as_ref()
                .map(|t| format!(": {t}"))
                .unwrap_or_default()
        );
        let groups: Vec<String> = self
            .groups
            .iter()
            .map(|g| {
                let mut x = format!("{} ({} rows", g.name, g.rows);
                if g.failed > 0 {
                    let _ = write!(x, ", {} failed", g.failed);
                }
                if g.flagged > 0 {
                    let _ = write!(x, ", {} flagged by qc", g.flagged);
                }
                if self.reference.as_deref() == Some(g.name.as_str()) {
                    x.push_str(if self.reference_is_default {
                        ", reference: first group"
                    } else {
                        ", reference"
                    });
                }
                x.push(')');
                x
            })
            .collect();
        let _ = writeln!(s, "groups by {by}: {}", groups.join(", "));
        let _ = writeln!(
            s,
            "intervals: {:.0} %; bootstrap: BCa, {} resamples, seed {}",
            self.config.level * 100.0,
            self.config.resamples,
            self.config.seed
        );
        let holm_n = |f: fn(&Comparison) -> bool| -> usize {
            self.metrics
                .iter()
                .flat_map(|m| &m.comparisons)
                .filter(|c| f(c))
                .count()
        };
        let welch_n = holm_n(|c| c.welch.ok().is_some());
        let mwu_n = holm_n(|c| c.mann_whitney.ok().is_some());
        let bf_n = holm_n(|c| c.brown_forsythe.ok().is_some());
        for m in &self.metrics {
            s.push('\n');
            metric_text(&mut s, m, self.config.level, (welch_n, mwu_n, bf_n));
        }
        if let Some(f) = &self.failure {
            s.push('\n');
            failure_text(&mut s, f, self.config.level, self.config.alpha);
        }
        if !self.notes.is_empty() {
            s.push_str("\nNotes\n");
            for n in &self.notes {
                let _ = writeln!(s, "  - {n}");
            }
        }
        s
    }

    /// The report as one flat table: a `kind` column (`summary`, `comparison`, `rate`,
    /// `rate_comparison`, `agreement`, `note`) and a column per figure. Means, SDs, quantiles
    /// and differences are in the metric's unit (the `unit` column, also the suffix of the
    /// metric's name); `_pct` columns are percent, `_points` percentage points.
    pub fn to_table(&self) -> Table {
        let mut t = Table::new(CSV_COLUMNS.iter().copied());
        for m in &self.metrics {
            let unit = m.unit.clone().unwrap_or_default();
            for g in &m.groups {
                let s = &g.summary;
                let mut row = vec![
                    ("kind", "summary".to_string()),
                    ("metric", m.metric.clone()),
                    ("unit", unit.clone()),
                    ("group", g.group.clone()),
                    ("n", s.n.to_string()),
                    ("missing", g.missing.to_string()),
                    ("mean", fmt_f64(s.mean)),
                    ("sd", fmt_f64(s.sd)),
                    ("sem", fmt_f64(s.sem)),
                    ("mean_ci_low", fmt_f64(s.mean_ci_low)),
                    ("mean_ci_high", fmt_f64(s.mean_ci_high)),
                    ("median", fmt_f64(s.median)),
                    ("q1", fmt_f64(s.q1)),
                    ("q3", fmt_f64(s.q3)),
                    ("iqr", fmt_f64(s.iqr)),
                    ("min", fmt_f64(s.min)),
                    ("max", fmt_f64(s.max)),
                ];
                match &g.shapiro {
                    Outcome::Ok(w) => {
                        row.push(("shapiro_w", fmt_f64(w.w)));
                        row.push(("shapiro_p", fmt_f64(w.p)));
                    }
                    Outcome::Unavailable { unavailable } => {
                        row.push(("note", format!("Shapiro–Wilk: {unavailable}")))
                    }
                }
                if let Some(info) = self.groups.iter().find(|i| i.name == g.group) {
                    row.push(("failed", info.failed.to_string()));
                }
                t.push_named(&row);
            }
            for c in &m.comparisons {
                t.push_named(&comparison_row(m, &unit, c));
            }
        }
        if let Some(f) = &self.failure {
            failure_rows(&mut t, f);
        }
        for n in &self.notes {
            t.push_named(&[("kind", "note".to_string()), ("note", n.clone())]);
        }
        t
    }

    /// The report as JSON: the whole structure (configuration, groups, per-metric summaries and
    /// comparisons, failure rates, notes) plus a `methods` object naming each method.
    pub fn to_json(&self) -> serde_json::Value {
        let mut v = serde_json::to_value(self).expect("report serialises");
        v["methods"] = serde_json::json!({
            "mean_ci": "t interval: mean ± t(1 − α/2, n − 1) · SD/√n",
            "quantiles": "linear interpolation between order statistics (numpy default, type 7)",
            "welch": "Welch's t-test, Welch–Satterthwaite df, two-sided (scipy.stats.ttest_ind equal_var=False)",
            "mann_whitney": "two-sided; exact when there are no ties and a group has ≤ 8 values, otherwise normal approximation with tie and continuity correction (scipy.stats.mannwhitneyu method='auto')",
            "hedges_g": "J·(mean_a − mean_b)/s_pooled with exact J; CI by normal approximation with the Hedges–Olkin variance",
            "bootstrap": "BCa, each group resampled on its own, jackknife acceleration (Efron & Tibshirani 1993 eq. 15.36)",
            "brown_forsythe": "Levene's test on absolute deviations from the group medians (scipy.stats.levene center='median')",
            "shapiro_wilk": "Royston's AS R94 (scipy.stats.shapiro)",
            "holm": "Holm step-down over every test of one kind in the report (metrics × pairs; failure modes × pairs)",
            "wilson": "Wilson score interval (statsmodels proportion_confint method='wilson')",
            "fisher": "Fisher's exact test, two-sided: sum over tables no more likely than the observed (scipy.stats.fisher_exact)",
            "kappa": "Cohen's kappa of automatic vs human labels on rows with both",
        });
        v
    }

    /// Writes the flat table as CSV (atomically).
    pub fn write_csv(&self, path: &Path) -> Result<()> {
        self.to_table().write_csv(path)
    }

    /// Writes the JSON report (atomically).
    pub fn write_json(&self, path: &Path) -> Result<()> {
        let mut s = serde_json::to_string_pretty(&self.to_json()).expect("JSON");
        s.push('\n');
        crate::table::write_atomic(path, s.as_bytes())
    }
}

/// Columns of [`CompareReport::to_table`], in order.
pub const CSV_COLUMNS: &[&str] = &[
    "kind",
    "metric",
    "unit",
    "mode",
    "group",
    "reference",
    "n",
    "missing",
    "failed",
    "mean",
    "sd",
    "sem",
    "mean_ci_low",
    "mean_ci_high",
    "median",
    "q1",
    "q3",
    "iqr",
    "min",
    "max",
    "shapiro_w",
    "shapiro_p",
    "diff_mean",
    "diff_ci_low",
    "diff_ci_high",
    "ratio_mean",
    "ratio_ci_low",
    "ratio_ci_high",
    "change_pct",
    "improvement_pct",
    "sd_ratio",
    "welch_t",
    "welch_df",
    "welch_p",
    "welch_p_holm",
    "mwu_u",
    "mwu_p",
    "mwu_p_holm",
    "mwu_method",
    "hedges_g",
    "hedges_g_ci_low",
    "hedges_g_ci_high",
    "bf_f",
    "bf_df1",
    "bf_df2",
    "bf_p",
    "bf_p_holm",
    "count",
    "rate_pct",
    "rate_ci_low_pct",
    "rate_ci_high_pct",
    "human_labels",
    "unlabelled",
    "rate_change_pct",
    "rate_diff_points",
    "fisher_p",
    "fisher_p_holm",
    "odds_ratio",
    "supported",
    "both_yes",
    "auto_only",
    "human_only",
    "both_no",
    "agreement_pct",
    "kappa",
    "note",
];

/// A table cell: shortest round-trip digits, with an exponent for tiny magnitudes (p-values)
/// so they stay readable; empty for a non-finite value.
pub fn fmt_f64(x: f64) -> String {
    if x != 0.0 && x.is_finite() && x.abs() < 1e-4 {
        format!("{x:e}")
    } else {
        crate::table::fmt_f64(x)
    }
}

fn opt(v: Option<f64>) -> String {
    v.map(fmt_f64).unwrap_or_default()
}

fn comparison_row(m: &MetricReport, unit: &str, c: &Comparison) -> Vec<(&'static str, String)> {
    let mut row = vec![
        ("kind", "comparison".to_string()),
        ("metric", m.metric.clone()),
        ("unit", unit.to_string()),
        ("group", c.group.clone()),
        ("reference", c.reference.clone()),
        ("diff_mean", fmt_f64(c.diff_mean)),
        ("ratio_mean", opt(c.ratio_mean)),
        ("change_pct", opt(c.change_pct)),
        ("improvement_pct", opt(c.improvement_pct)),
        ("sd_ratio", opt(c.sd_ratio)),
        ("welch_p_holm", opt(c.welch_p_holm)),
        ("mwu_p_holm", opt(c.mann_whitney_p_holm)),
        ("bf_p_holm", opt(c.brown_forsythe_p_holm)),
    ];
    let mut why = Vec::new();
    let mut note = |name: &str, r: &str| why.push(format!("{name}: {r}"));
    match &c.bootstrap {
        Outcome::Ok(b) => {
            row.push(("diff_ci_low", fmt_f64(b.diff.low)));
            row.push(("diff_ci_high", fmt_f64(b.diff.high)));
            if let Some(r) = &b.ratio {
                row.push(("ratio_ci_low", fmt_f64(r.low)));
                row.push(("ratio_ci_high", fmt_f64(r.high)));
            }
        }
        Outcome::Unavailable { unavailable } => note("bootstrap", unavailable),
    }
    match &c.welch {
        Outcome::Ok(w) => {
            row.push(("welch_t", fmt_f64(w.t)));
            row.push(("welch_df", fmt_f64(w.df)));
            row.push(("welch_p", fmt_f64(w.p)));
        }
        Outcome::Unavailable { unavailable } => note("Welch", unavailable),
    }
    match &c.mann_whitney {
        Outcome::Ok(u) => {
            row.push(("mwu_u", fmt_f64(u.u)));
            row.push(("mwu_p", fmt_f64(u.p)));
            row.push(("mwu_method", u.method.as_str().to_string()));
        }
        Outcome::Unavailable { unavailable } => note("Mann–Whitney", unavailable),
    }
    match &c.hedges_g {
        Outcome::Ok(g) => {
            row.push(("hedges_g", fmt_f64(g.g)));
            row.push(("hedges_g_ci_low", fmt_f64(g.ci_low)));
            row.push(("hedges_g_ci_high", fmt_f64(g.ci_high)));
        }
        Outcome::Unavailable { unavailable } => note("Hedges' g", unavailable),
    }
    match &c.brown_forsythe {
        Outcome::Ok(f) => {
            row.push(("bf_f", fmt_f64(f.f)));
            row.push(("bf_df1", fmt_f64(f.df1)));
            row.push(("bf_df2", fmt_f64(f.df2)));
            row.push(("bf_p", fmt_f64(f.p)));
        }
        Outcome::Unavailable { unavailable } => note("Brown–Forsythe", unavailable),
    }
    if !why.is_empty() {
        row.push(("note", why.join("; ")));
    }
    row
}

fn failure_rows(t: &mut Table, f: &FailureReport) {
    for m in &f.modes {
        let mode = format!("{} {}", m.mode.key, m.mode.name);
        for r in &m.rates {
            t.push_named(&[
                ("kind", "rate".to_string()),
                ("mode", mode.clone()),
                ("metric", m.mode.auto_column.to_string()),
                ("group", r.group.clone()),
                ("n", r.n.to_string()),
                ("count", r.count.to_string()),
                ("rate_pct", fmt_f64(r.rate_pct)),
                ("rate_ci_low_pct", fmt_f64(r.ci_low_pct)),
                ("rate_ci_high_pct", fmt_f64(r.ci_high_pct)),
                ("human_labels", r.human_labels.to_string()),
                ("unlabelled", r.unlabelled.to_string()),
                ("note", format!("labels: {}", m.source)),
            ]);
        }
        for c in &m.comparisons {
            t.push_named(&[
                ("kind", "rate_comparison".to_string()),
                ("mode", mode.clone()),
                ("metric", m.mode.auto_column.to_string()),
                ("group", c.group.clone()),
                ("reference", c.reference.clone()),
                ("rate_change_pct", opt(c.change_pct)),
                ("rate_diff_points", fmt_f64(c.diff_points)),
                ("fisher_p", fmt_f64(c.fisher.p)),
                ("fisher_p_holm", fmt_f64(c.fisher_p_holm)),
                ("odds_ratio", opt(c.fisher.odds_ratio)),
                ("supported", c.supported.to_string()),
            ]);
        }
        if let Some(a) = &m.agreement {
            t.push_named(&[
                ("kind", "agreement".to_string()),
                ("mode", mode.clone()),
                ("metric", m.mode.auto_column.to_string()),
                (
                    "n",
                    (a.both_yes + a.auto_only + a.human_only + a.both_no).to_string(),
                ),
                ("both_yes", a.both_yes.to_string()),
                ("auto_only", a.auto_only.to_string()),
                ("human_only", a.human_only.to_string()),
                ("both_no", a.both_no.to_string()),
                ("agreement_pct", fmt_f64(a.agreement_pct)),
                ("kappa", opt(a.kappa)),
            ]);
        }
    }
}

fn with_holm(p: f64, holm: Option<f64>, family: usize) -> String {
    match holm {
        Some(h) if family > 1 => format!("p = {} (Holm over {family}: {})", fmt_p(p), fmt_p(h)),
        _ => format!("p = {}", fmt_p(p)),
    }
}

fn metric_text(s: &mut String, m: &MetricReport, level: f64, family: (usize, usize, usize)) {
    let unit = m.unit.as_deref().unwrap_or("");
    let u = |x: String| {
        if unit.is_empty() {
            x
        } else if unit == "°" || unit == "%" {
            format!("{x}{unit}")
        } else {
            format!("{x} {unit}")
        }
    };
    let scale = m
        .groups
        .iter()
        .map(|g| g.summary.mean.abs().max(g.summary.median.abs()))
        .fold(0.0, f64::max);
    let d = decimals_for(scale);
    let _ = writeln!(
        s,
        "{} [{}{}]",
        metric_label(&m.metric),
        m.metric,
        if unit.is_empty() {
            String::new()
        } else {
            format!(", {unit}")
        }
    );
    let pct = format!("{:.0} %", level * 100.0);
    let width = m
        .groups
        .iter()
        .map(|g| g.group.chars().count())
        .max()
        .unwrap_or(5)
        .max(5);
    let header = [
        format!("{:<width$}", "group"),
        format!("{:>4}", "n"),
        format!("{:>9}", "mean"),
        format!("{:>9}", "SD"),
        format!("{:>9}", "SEM"),
        format!("{:>21}", format!("{pct} CI of mean")),
        format!("{:>9}", "median"),
        format!("{:>27}", "IQR (q1 - q3)"),
        format!("{:>9}", "min"),
        format!("{:>9}", "max"),
        "  Shapiro–Wilk".to_string(),
    ];
    let _ = writeln!(s, "  {}", header.join(" "));
    for g in &m.groups {
        let x = &g.summary;
        let shapiro = match &g.shapiro {
            Outcome::Ok(w) => format!("W = {:.3}, p = {}", w.w, fmt_p(w.p)),
            Outcome::Unavailable { .. } if x.sd == 0.0 => "n/a (all values equal)".into(),
            Outcome::Unavailable { unavailable } => format!("n/a: {unavailable}"),
        };
        let cells = [
            format!("{:<width$}", g.group),
            format!("{:>4}", x.n),
            format!("{:>9}", num(x.mean, d)),
            format!("{:>9}", num(x.sd, d)),
            format!("{:>9}", num(x.sem, d)),
            format!(
                "{:>21}",
                format!("[{}, {}]", num(x.mean_ci_low, d), num(x.mean_ci_high, d))
            ),
            format!("{:>9}", num(x.median, d)),
            format!(
                "{:>27}",
                format!("{} ({} - {})", num(x.iqr, d), num(x.q1, d), num(x.q3, d))
            ),
            format!("{:>9}", num(x.min, d)),
            format!("{:>9}", num(x.max, d)),
            format!("  {shapiro}"),
        ];
        let _ = writeln!(s, "  {}", cells.join(" "));
    }
    for c in &m.comparisons {
        let g = m.groups.iter().find(|g| g.group == c.group).expect("group");
        let r = m
            .groups
            .iter()
            .find(|g| g.group == c.reference)
            .expect("ref");
        let _ = writeln!(s, "\n  {} vs {} (reference)", c.group, c.reference);
        let mut line = format!(
            "    means {} vs {}: difference {}",
            num(g.summary.mean, d),
            u(num(r.summary.mean, d)),
            u(num(c.diff_mean, d))
        );
        match &c.bootstrap {
            Outcome::Ok(b) => {
                let _ = write!(
                    line,
                    ", {pct} CI [{}, {}] (BCa bootstrap)",
                    num(b.diff.low, d),
                    num(b.diff.high, d)
                );
            }
            Outcome::Unavailable { unavailable } => {
                let _ = write!(line, " (no bootstrap CI: {unavailable})");
            }
        }
        let _ = writeln!(s, "{line}");
        if let Some(ratio) = c.ratio_mean {
            let mut line = format!("    ratio {:.3}", ratio);
            if let Some(b) = c.bootstrap.ok().and_then(|b| b.ratio.as_ref()) {
                let _ = write!(line, ", {pct} CI [{:.3}, {:.3}]", b.low, b.high);
            }
            if let (Some(ch), Some(im)) = (c.change_pct, c.improvement_pct) {
                let _ = write!(line, "; change {ch:+.1} % (improvement {im:.1} %)");
            }
            let _ = writeln!(s, "{line}");
        }
        let _ = match &c.welch {
            Outcome::Ok(w) => writeln!(
                s,
                "    Welch's t        t = {}, df = {:.1}, {}",
                stat(w.t),
                w.df,
                with_holm(w.p, c.welch_p_holm, family.0)
            ),
            Outcome::Unavailable { unavailable } => {
                writeln!(s, "    Welch's t        n/a: {unavailable}")
            }
        };
        let _ = match &c.mann_whitney {
            Outcome::Ok(t) => writeln!(
                s,
                "    Mann–Whitney U   U = {}, {}; {}",
                fmt_f64(t.u),
                with_holm(t.p, c.mann_whitney_p_holm, family.1),
                match t.method {
                    MwuMethod::Exact => "exact p",
                    MwuMethod::Asymptotic => "normal approximation, tie + continuity corrected",
                }
            ),
            Outcome::Unavailable { unavailable } => {
                writeln!(s, "    Mann–Whitney U   n/a: {unavailable}")
            }
        };
        let _ = match &c.hedges_g {
            Outcome::Ok(h) => writeln!(
                s,
                "    Hedges' g        g = {}, {pct} CI [{}, {}]",
                stat(h.g),
                stat(h.ci_low),
                stat(h.ci_high)
            ),
            Outcome::Unavailable { unavailable } => {
                writeln!(s, "    Hedges' g        n/a: {unavailable}")
            }
        };
        let sd = format!(
            "SD {} vs {}{}",
            num(g.summary.sd, d),
            num(r.summary.sd, d),
            c.sd_ratio
                .map(|x| format!(" (ratio {x:.2})"))
                .unwrap_or_default()
        );
        let _ = match &c.brown_forsythe {
            Outcome::Ok(f) => writeln!(
                s,
                "    Brown–Forsythe   F({}, {}) = {}, {}; {sd}",
                f.df1,
                f.df2,
                stat(f.f),
                with_holm(f.p, c.brown_forsythe_p_holm, family.2)
            ),
            Outcome::Unavailable { unavailable } => {
                writeln!(s, "    Brown–Forsythe   n/a: {unavailable}; {sd}")
            }
        };
    }
}

fn failure_text(s: &mut String, f: &FailureReport, level: f64, alpha: f64) {
    let pct = format!("{:.0} %", level * 100.0);
    let _ = writeln!(s, "Failure modes");
    let width = f
        .modes
        .iter()
        .flat_map(|m| m.rates.iter().map(|r| r.group.chars().count()))
        .max()
        .unwrap_or(5)
        .max(5);
    let _ = writeln!(
        s,
        "  {:<19} {:<width$} {:>9} {:>7}   {pct} CI (Wilson)",
        "mode", "group", "failures", "rate"
    );
    let family: usize = f.modes.iter().map(|m| m.comparisons.len()).sum();
    for m in &f.modes {
        let mode = format!("{} {}", m.mode.key, m.mode.name);
        for (i, r) in m.rates.iter().enumerate() {
            let _ = writeln!(
                s,
                "  {:<19} {:<width$} {:>9} {:>5.1} %   [{:.1}, {:.1}] %",
                if i == 0 { mode.as_str() } else { "" },
                r.group,
                format!("{}/{}", r.count, r.n),
                r.rate_pct,
                r.ci_low_pct,
                r.ci_high_pct
            );
        }
        for c in &m.comparisons {
            let change = c
                .change_pct
                .map(|x| format!("{x:+.0} %"))
                .unwrap_or_else(|| "change n/a (reference 0)".into());
            let _ = writeln!(
                s,
                "  {:<19} {} vs {}: {change} ({:+.1} points), Fisher {}{}",
                "",
                c.group,
                c.reference,
                c.diff_points,
                with_holm(c.fisher.p, Some(c.fisher_p_holm), family),
                if c.supported {
                    " - supported"
                } else if c.fisher.p < alpha {
                    " - not supported after Holm"
                } else {
                    " - not supported"
                }
            );
        }
        let _ = writeln!(s, "  {:<19} labels: {}", "", m.source);
    }
    let with_agreement: Vec<_> = f.modes.iter().filter(|m| m.agreement.is_some()).collect();
    if !with_agreement.is_empty() {
        let _ = writeln!(
            s,
            "\nAgreement of automatic and human labels (rows with both)"
        );
        for m in with_agreement {
            let a = m.agreement.as_ref().expect("filtered");
            let n = a.both_yes + a.auto_only + a.human_only + a.both_no;
            let _ = writeln!(
                s,
                "  {} {}: {n} rows; both yes {}, automatic only {}, human only {}, both no {}; \
                 {:.1} % agree, kappa = {}",
                m.mode.key,
                m.mode.name,
                a.both_yes,
                a.auto_only,
                a.human_only,
                a.both_no,
                a.agreement_pct,
                a.kappa
                    .map(|k| format!("{k:.3}"))
                    .unwrap_or_else(|| "n/a (no variation in the labels)".into())
            );
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn p_values_read_naturally() {
        assert_eq!(fmt_p(0.5547), "0.555");
        assert_eq!(fmt_p(0.0103007), "0.0103");
        assert_eq!(fmt_p(4.9497e-15), "4.9e-15");
        assert_eq!(fmt_p(1.0), "1.000");
        assert_eq!(fmt_p(f64::NAN), "n/a");
    }

    #[test]
    fn labels() {
        assert_eq!(metric_label("ra_c_um"), "Ra_c");
        assert_eq!(metric_label("peak_radial_n"), "peak radial");
        assert_eq!(metric_label("rsk"), "Rsk");
    }
}
