//! Statistics for comparing tool groups (issue 3): group summaries, two-sample tests, effect
//! sizes, bootstrap intervals, multiple-test correction, failure-rate statistics, and the
//! comparison report with its text, CSV and JSON (its figures are in [`crate::plot`]).
//!
//! Every test matches its scipy.stats / statsmodels counterpart (see docs/statistics.md's
//! "cross-checks"); distributions come from `statrs`.
//!
//! ```
//! use cutface::stats::{compare, CompareConfig};
//! use cutface::table::Table;
//! let mut t = Table::new(["tool", "ra_c_um"]);
//! for (tool, v) in [("a", "6.1"), ("a", "5.2"), ("a", "7.0"), ("b", "2.9"), ("b", "2.5"), ("b", "3.1")] {
//!     t.rows.push(vec![tool.into(), v.into()]);
//! }
//! let report = compare(&t, &CompareConfig::default())?;
//! assert_eq!(report.reference.as_deref(), Some("a"));
//! assert!(report.to_text().contains("Welch"));
//! # Ok::<(), cutface::Error>(())
//! ```

mod bootstrap;
mod brown_forsythe;
mod compare;
mod describe;
pub mod dist;
mod failure;
mod filter;
mod format;
mod grouping;
mod hedges;
mod holm;
mod mann_whitney;
mod proportion;
mod report;
mod shapiro_wilk;
mod welch;

pub use bootstrap::{bca, bootstrap_means, BootstrapCi, MeanBootstrap};
pub use brown_forsythe::{brown_forsythe, FTest};
pub use compare::{
    compare, split_unit, unit_of, CompareReport, Comparison, GroupInfo, GroupSummary, MetricReport,
    Outcome,
};
pub use describe::{mean, quantile_sorted, sorted, summarize, variance, Descriptives};
pub use failure::{
    FailureMode, FailureReport, GroupRate, ModeReport, RateComparison, FAILURE_MODES,
};
pub use filter::{aggregate_units, detect_unit, RowFilter, Units, UNIT_COLUMNS};
pub use format::fmt_p;
pub use grouping::CompareConfig;
pub use hedges::{hedges_g, hedges_j, HedgesG};
pub use holm::holm;
pub use mann_whitney::{mann_whitney, MannWhitney, MwuMethod};
pub use proportion::{
    agreement, agreement_from_table, fisher_exact, wilson_ci, Agreement, FisherExact,
};
pub use report::{axis_label, metric_label, CSV_COLUMNS};
pub use shapiro_wilk::{shapiro_wilk, ShapiroWilk};
pub use welch::{welch_t, WelchT};
