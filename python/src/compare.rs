//! `compare`: what `cutface compare TABLE --json FILE` computes (`stats::compare` on the
//! table), its JSON report as a dict.

use crate::convert::{json_to_py, TableArg};
use crate::params::Kwargs;
use cutface::stats::{compare as run_compare, CompareConfig, RowFilter};
use pyo3::prelude::*;
use pyo3::types::PyDict;

/// The keywords of `compare`: the flags of `cutface compare` that set figures.
const KEYS: [&str; 9] = [
    "by",
    "metric",
    "reference",
    "all_pairs",
    "where",
    "unit",
    "resamples",
    "seed",
    "exclude_qc",
];

#[pyfunction]
#[pyo3(signature = (table, **kwargs))]
pub fn compare<'py>(
    py: Python<'py>,
    table: TableArg<'py>,
    kwargs: Option<&Bound<'py, PyDict>>,
) -> PyResult<Bound<'py, PyAny>> {
    let mut kw = Kwargs::new(kwargs)?;
    let mut by = kw.strs("by")?;
    if by.is_empty() {
        by = vec!["tool".to_string()];
    }
    let config = CompareConfig {
        by,
        metrics: kw.strs("metric")?,
        reference: kw.str("reference")?,
        all_pairs: kw.bool("all_pairs")?.unwrap_or(false),
        filters: kw.strs("where")?,
        unit: kw.str("unit")?,
        resamples: kw.u64("resamples")?.map_or(10_000, |n| n as usize),
        seed: kw.u64("seed")?.unwrap_or(1),
        exclude_qc: kw.bool("exclude_qc")?.unwrap_or(false),
        ..CompareConfig::default()
    };
    kw.finish(&KEYS)?;
    if config.all_pairs && config.reference.is_some() {
        return Err(crate::error(
            "all_pairs compares every pair of groups; it cannot be given with reference",
        ));
    }
    for f in &config.filters {
        RowFilter::parse(f, "where").map_err(crate::err)?;
    }
    config.validate().map_err(crate::err)?;
    let t = table.to_table()?;
    let json = crate::detached(py, move || {
        run_compare(&t, &config)
            .map(|r| r.to_json())
            .map_err(|e| e.to_string())
    })?;
    json_to_py(py, &json)
}
