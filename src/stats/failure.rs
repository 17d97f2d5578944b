//! Failure-mode rates per group: the count of sections flagged H1/H2/H3, the rate with its
//! Wilson interval, Fisher's exact test and the relative change against the reference, and
//! the agreement between the automatic classifier and human labels.
//!
//! A row's label for a mode is its human label (`h1`, `h2`, `h3`) when that cell is filled,
//! otherwise the automatic call (`h1_tip_breakage`, `h2_incomplete`, `h3_oblique`) of a row
//! whose `status` is not `failed`. Rows with neither are not counted (they are reported as
//! unlabelled).

use super::format::fmt_p;
use super::grouping::{CompareConfig, Grouping};
use super::holm::holm;
use super::proportion::{agreement, fisher_exact, wilson_ci, Agreement, FisherExact};
use crate::error::{Error, Result};
use crate::table::Table;
use serde::Serialize;

/// One failure mode of the study.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub struct FailureMode {
    /// Short name: `H1`, `H2`, `H3`.
    pub key: &'static str,
    /// Description.
    pub name: &'static str,
    /// Column of the automatic call in the scores table.
    pub auto_column: &'static str,
    /// Column of the human label (overrides the automatic call).
    pub human_column: &'static str,
}

/// The three failure modes of the study, in order.
pub const FAILURE_MODES: [FailureMode; 3] = [
    FailureMode {
        key: "H1",
        name: "tip breakage",
        auto_column: "h1_tip_breakage",
        human_column: "h1",
    },
    FailureMode {
        key: "H2",
        name: "incomplete cut",
        auto_column: "h2_incomplete",
        human_column: "h2",
    },
    FailureMode {
        key: "H3",
        name: "oblique cut",
        auto_column: "h3_oblique",
        human_column: "h3",
    },
];

/// The rate of one mode in one group.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct GroupRate {
    /// The group.
    pub group: String,
    /// Sections with the failure.
    pub count: u64,
    /// Sections with a label (automatic or human).
    pub n: u64,
    /// count / n × 100.
    pub rate_pct: f64,
    /// Lower end of the Wilson interval, in %.
    pub ci_low_pct: f64,
    /// Upper end of the Wilson interval, in %.
    pub ci_high_pct: f64,
    /// Of the n labels, how many are human labels.
    pub human_labels: u64,
    /// Rows of the group without any label for this mode.
    pub unlabelled: u64,
}

/// One group's rate compared with the reference's.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RateComparison {
    /// The group compared.
    pub group: String,
    /// The reference group.
    pub reference: String,
    /// Fisher's exact test of the 2×2 table (group, reference) × (failure, none).
    pub fisher: FisherExact,
    /// Holm-adjusted Fisher p-value over every mode and pair.
    pub fisher_p_holm: f64,
    /// (rate − reference rate) / reference rate × 100; `None` when the reference rate is 0.
    pub change_pct: Option<f64>,
    /// rate − reference rate, in percentage points.
    pub diff_points: f64,
    /// Whether the counts support a difference at the configured α after Holm.
    pub supported: bool,
}

/// Everything computed for one failure mode.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ModeReport {
    /// The mode.
    pub mode: FailureMode,
    /// Where the labels come from: `automatic`, `human`, or `automatic, human overrides`.
    pub source: String,
    /// Rates per group, in group order.
    pub rates: Vec<GroupRate>,
    /// Pairwise comparisons.
    pub comparisons: Vec<RateComparison>,
    /// Agreement of automatic and human labels on rows that have both.
    pub agreement: Option<Agreement>,
}

/// Failure-rate statistics for the modes the table has columns for.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FailureReport {
    /// One entry per mode present.
    pub modes: Vec<ModeReport>,
}

/// Parses a failure-flag cell: `true`/`false`, `1`/`0`, `yes`/`no` (any case); empty → `None`.
pub(crate) fn parse_flag(cell: &str) -> std::result::Result<Option<bool>, ()> {
    let c = cell.trim();
    if c.is_empty() || c.eq_ignore_ascii_case("na") {
        return Ok(None);
    }
    match c.to_ascii_lowercase().as_str() {
        "true" | "1" | "yes" | "1.0" => Ok(Some(true)),
        "false" | "0" | "no" | "0.0" => Ok(Some(false)),
        _ => Err(()),
    }
}

fn flag_column(table: &Table, name: &str) -> Result<Option<Vec<Option<bool>>>> {
    let Some(c) = table.col(name) else {
        return Ok(None);
    };
    table
        .rows
        .iter()
        .enumerate()
        .map(|(i, r)| {
            parse_flag(&r[c]).map_err(|_| {
                Error::column(
                    table.path.as_deref(),
                    name,
                    format!(
                        "line {}: `{}` is not a failure flag (true/false or 1/0)",
                        i + 2,
                        r[c]
                    ),
                )
            })
        })
        .collect::<Result<Vec<_>>>()
        .map(Some)
}

pub(crate) fn failure_report(
    table: &Table,
    grouping: &Grouping,
    pairs: &[(usize, usize)],
    cfg: &CompareConfig,
    notes: &mut Vec<String>,
) -> Result<Option<FailureReport>> {
    let k = grouping.names.len();
    let mut modes = Vec::new();
    for mode in FAILURE_MODES {
        let auto = flag_column(table, mode.auto_column)?;
        let human = flag_column(table, mode.human_column)?;
        if auto.is_none() && human.is_none() {
            continue;
        }
        let source = match (&auto, &human) {
            (Some(_), Some(_)) => "automatic, human overrides",
            (Some(_), None) => "automatic",
            _ => "human",
        };
        let (mut count, mut n, mut humans, mut unlabelled) =
            (vec![0u64; k], vec![0u64; k], vec![0u64; k], vec![0u64; k]);
        let mut both = Vec::new();
        for (row, g) in grouping.of_row.iter().enumerate() {
            let Some(g) = *g else { continue };
            let a = auto
                .as_ref()
                .and_then(|c| c[row])
                .filter(|_| !grouping.failed[row]);
            let h = human.as_ref().and_then(|c| c[row]);
            if let (Some(a), Some(h)) = (a, h) {
                both.push((a, h));
            }
            match h.or(a) {
                Some(flag) => {
                    n[g] += 1;
                    count[g] += u64::from(flag);
                    humans[g] += u64::from(h.is_some());
                }
                None => unlabelled[g] += 1,
            }
        }
        if n.iter().all(|&x| x == 0) {
            notes.push(format!(
                "{} {}: no row has a label in {} or {}; no rates for this mode.",
                mode.key, mode.name, mode.auto_column, mode.human_column
            ));
            continue;
        }
        if let Some(g) = (0..k).find(|&g| n[g] == 0) {
            notes.push(format!(
                "{} {}: group `{}` has no label ({} or {}) on any row; no rates for this mode.",
                mode.key, mode.name, grouping.names[g], mode.auto_column, mode.human_column
            ));
            continue;
        }
        let mut rates = Vec::with_capacity(k);
        for g in 0..k {
            let (lo, hi) = wilson_ci(count[g], n[g], cfg.level)?;
            rates.push(GroupRate {
                group: grouping.names[g].clone(),
                count: count[g],
                n: n[g],
                rate_pct: 100.0 * count[g] as f64 / n[g] as f64,
                ci_low_pct: 100.0 * lo,
                ci_high_pct: 100.0 * hi,
                human_labels: humans[g],
                unlabelled: unlabelled[g],
            });
        }
        let comparisons = pairs
            .iter()
            .map(|&(g, r)| {
                let fisher =
                    fisher_exact([[count[g], n[g] - count[g]], [count[r], n[r] - count[r]]]);
                let (rg, rr) = (rates[g].rate_pct, rates[r].rate_pct);
                RateComparison {
                    group: grouping.names[g].clone(),
                    reference: grouping.names[r].clone(),
                    fisher,
                    fisher_p_holm: fisher.p,
                    change_pct: (count[r] > 0).then(|| (rg - rr) / rr * 100.0),
                    diff_points: rg - rr,
                    supported: false,
                }
            })
            .collect();
        let agreement = if both.is_empty() {
            None
        } else {
            Some(agreement(both)?)
        };
        modes.push(ModeReport {
            mode,
            source: source.to_string(),
            rates,
            comparisons,
            agreement,
        });
    }
    if modes.is_empty() {
        return Ok(None);
    }
    // Holm over every mode × pair.
    let ps: Vec<f64> = modes
        .iter()
        .flat_map(|m| m.comparisons.iter().map(|c| c.fisher.p))
        .collect();
    let mut adj = holm(&ps).into_iter();
    for m in &mut modes {
        for c in &mut m.comparisons {
            c.fisher_p_holm = adj.next().expect("one adjusted p per test");
            c.supported = c.fisher_p_holm < cfg.alpha;
        }
    }
    for m in &modes {
        rate_notes(m, cfg.alpha, notes);
    }
    Ok(Some(FailureReport { modes }))
}

/// Plain words where the counts cannot carry the claim the rates suggest.
fn rate_notes(m: &ModeReport, alpha: f64, notes: &mut Vec<String>) {
    let rate = |g: &str| m.rates.iter().find(|r| r.group == g).expect("group rate");
    for c in &m.comparisons {
        let (a, b) = (rate(&c.group), rate(&c.reference));
        let change = c
            .change_pct
            .map(|x| format!("{x:+.0} %"))
            .unwrap_or_else(|| "relative change undefined: the reference has no events".into());
        let events = a.count + b.count;
        let head = format!(
            "{} {}, {} {}/{} vs {} {}/{} ({change})",
            m.mode.key, m.mode.name, c.group, a.count, a.n, c.reference, b.count, b.n
        );
        let p = fmt_p(c.fisher.p);
        if c.fisher.p >= alpha {
            let mut s = format!("{head}: Fisher p = {p}; these counts cannot support a difference");
            if events < 10 {
                s.push_str(&format!(
                    " (only {events} events in all; a real difference of this size needs many \
                     more cuts to show)"
                ));
            }
            s.push('.');
            notes.push(s);
        } else if !c.supported {
            notes.push(format!(
                "{head}: Fisher p = {p}, but {} after the Holm correction over all modes and \
                 pairs; treat it as a hint, not a finding.",
                fmt_p(c.fisher_p_holm)
            ));
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn flags_accept_words_and_digits() {
        assert_eq!(parse_flag("true"), Ok(Some(true)));
        assert_eq!(parse_flag("FALSE"), Ok(Some(false)));
        assert_eq!(parse_flag("1"), Ok(Some(true)));
        assert_eq!(parse_flag("0"), Ok(Some(false)));
        assert_eq!(parse_flag(""), Ok(None));
        assert!(parse_flag("maybe").is_err());
    }
}
