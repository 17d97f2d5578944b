//! `validate`: what `cutface validate --measured TABLE --model MODEL …` computes
//! (`validate::validate` on the table and the model), its report as a dict; with `out`, the
//! command's files too (plots, `history.jsonl`, `report.json`).

use crate::convert::{json_to_py, TableArg};
use crate::params::Kwargs;
use cutface::model::{load_effects_file, ModelSpec};
use cutface::stats::RowFilter;
use cutface::validate::{history, save_plots, validate as run_validate, Dataset, NoiseSpec};
use cutface::validate::{Options, Roles};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use std::path::{Path, PathBuf};

/// The keywords of `validate`: the flags of `cutface validate` (`--with` is `with_`).
const KEYS: [&str; 20] = [
    "with_",
    "relations",
    "probe",
    "cache",
    "effects",
    "candidate",
    "no_search",
    "condition",
    "covariate",
    "observable",
    "where",
    "folds",
    "level",
    "seed",
    "sigma_rel",
    "sigma_abs",
    "out",
    "plot_format",
    "no_plots",
    "no_history",
];

/// A library error with its parameter key replaced by the keyword that sets it (the CLI does
/// the same with its flags).
fn as_keywords(e: cutface::Error) -> String {
    match e {
        cutface::Error::Param { key, msg } => {
            let (head, tail) = key.split_once(": ").unwrap_or((&key, ""));
            let kw = match head {
                "alpha" => "level",
                "with" => "with_",
                "observables" => "observable",
                "candidates" => "candidate",
                other => other,
            };
            let key = if tail.is_empty() {
                kw.to_string()
            } else {
                format!("{kw} {tail}")
            };
            cutface::Error::Param { key, msg }.to_string()
        }
        other => other.to_string(),
    }
}

#[pyfunction]
#[pyo3(signature = (measured, model, **kwargs))]
pub fn validate<'py>(
    py: Python<'py>,
    measured: TableArg<'py>,
    model: String,
    kwargs: Option<&Bound<'py, PyDict>>,
) -> PyResult<Bound<'py, PyAny>> {
    let mut kw = Kwargs::new(kwargs)?;
    let with = kw.strs("with_")?;
    let effects: Vec<PathBuf> = kw.strs("effects")?.into_iter().map(PathBuf::from).collect();
    let candidate = kw.strs("candidate")?;
    let no_search = kw.bool("no_search")?.unwrap_or(false);
    let condition = kw.strs("condition")?;
    let covariate = kw.strs("covariate")?;
    let observable = kw.strs("observable")?;
    let filters = kw.strs("where")?;
    let folds = kw.u64("folds")?.unwrap_or(5) as usize;
    let level = kw.f64("level")?.unwrap_or(0.01);
    let seed = kw.u64("seed")?.unwrap_or(1);
    let sigma_rel = kw.f64("sigma_rel")?;
    let sigma_abs = kw.f64("sigma_abs")?;
    let out = kw.path("out")?;
    let plot_format = kw.str("plot_format")?.unwrap_or_else(|| "png".into());
    let no_plots = kw.bool("no_plots")?.unwrap_or(false);
    let no_history = kw.bool("no_history")?.unwrap_or(false);
    let relations = kw.path("relations")?;
    let probe = kw.table("probe")?.map(|t| t.to_table()).transpose()?;
    let cache = kw.path("cache")?;
    kw.finish(&KEYS)?;
    // Phase 1: the checks `cutface validate` makes before any I/O, in its words.
    let fail = |m: String| Err(crate::error(m));
    if folds < 2 {
        return fail(format!("folds: needs at least 2, got {folds}"));
    }
    if !(level > 0.0 && level < 1.0) {
        return fail(format!("level: must lie in (0, 1), got {level}"));
    }
    if let Some(s) = sigma_rel {
        if !(s > 0.0 && s.is_finite()) {
            return fail(format!("sigma_rel: must be a positive fraction, got {s}"));
        }
    }
    if let Some(s) = sigma_abs {
        if !(s > 0.0 && s.is_finite()) {
            return fail(format!("sigma_abs: must be positive, got {s}"));
        }
        if sigma_rel.is_some() {
            return fail("sigma_rel and sigma_abs state the noise two ways; give one".into());
        }
    }
    if plot_format != "png" && plot_format != "svg" {
        return fail(format!(
            "plot_format: `{plot_format}` is not one of png, svg"
        ));
    }
    for f in &filters {
        RowFilter::parse(f, "where").map_err(crate::err)?;
    }
    let table = measured.to_table()?;
    let report = crate::detached(py, move || {
        let s = |e: cutface::Error| e.to_string();
        if let Some(out) = &out {
            cutface::safe_out::check_dir(out, "out").map_err(s)?;
            if out.join("report.json").is_file() || out.join("history.jsonl").is_file() {
                cutface::safe_out::own_dir(out);
            }
            cutface::safe_out::check(&out.join("report.json")).map_err(s)?;
        }
        // Phase 2: the data, the model and its effects, as the command resolves them.
        let mut table = table;
        let mut filtered_out = Vec::new();
        for f in &filters {
            let (t, dropped) = RowFilter::parse(f, "where")
                .and_then(|r| r.apply(&table))
                .map_err(s)?;
            filtered_out.push((f.clone(), dropped));
            table = t;
        }
        // `model = "dem"` files run the DEM: its constructor lives in the experiment layer.
        cutface::experiment::dem_model::register();
        let mut spec = match model.as_str() {
            "analytic" => ModelSpec::analytic(),
            m if m.starts_with("table:") => ModelSpec::table(Path::new(&m[6..])).map_err(s)?,
            m => ModelSpec::load(Path::new(m)).map_err(s)?,
        };
        let roles = Roles {
            conditions: (!condition.is_empty()).then(|| condition.clone()),
            model_conditions: spec.condition_columns(),
            covariates: (!covariate.is_empty()).then(|| covariate.clone()),
            observables: None,
        };
        let data = Dataset::from_table(&table, &roles).map_err(s)?;
        for f in &effects {
            spec.add_user_effects(load_effects_file(f).map_err(s)?)
                .map_err(s)?;
        }
        if let Some(c) = &cache {
            spec.set_dem_cache(c).map_err(as_keywords)?;
        }
        for w in &with {
            spec.effect(w).map_err(as_keywords)?;
        }
        let probe = match &probe {
            Some(t) => Some(
                Dataset::probe_from(
                    t,
                    &data,
                    (!condition.is_empty()).then(|| condition.clone()),
                    spec.condition_columns(),
                )
                .map_err(s)?,
            ),
            None => None,
        };
        let relations = match &relations {
            Some(p) => cutface::validate::read_relations(p).map_err(s)?,
            None => Vec::new(),
        };
        let opts = Options {
            probe,
            relations,
            with: with.clone(),
            candidates: (!candidate.is_empty()).then(|| candidate.clone()),
            search: !no_search,
            folds,
            alpha: level,
            seed,
            noise: match (sigma_rel, sigma_abs) {
                (Some(r), _) => NoiseSpec::Relative(r),
                (_, Some(a)) => NoiseSpec::Absolute(a),
                _ => NoiseSpec::Estimate,
            },
            observables: (!observable.is_empty()).then(|| observable.clone()),
            ..Options::default()
        };
        let mut run = run_validate(&data, &spec, &opts)
            .map_err(|e| format!("validate: {}", as_keywords(e)))?;
        run.report.data.filtered_out = filtered_out;
        let Some(out) = &out else {
            return serde_json::to_value(&run.report).map_err(|e| e.to_string());
        };
        // The command's outputs: plots, the history, report.json.
        if !no_plots {
            for p in save_plots(&run, out, &plot_format).map_err(s)? {
                run.report.plots.push(p.display().to_string());
            }
        }
        let entry = if no_history {
            None
        } else {
            Some(history::append(&out.join("history.jsonl"), &run.report).map_err(s)?)
        };
        let mut json = serde_json::to_value(&run.report).map_err(|e| e.to_string())?;
        if let Some(e) = &entry {
            json["history_entry"] = serde_json::to_value(e).map_err(|e| e.to_string())?;
        }
        let mut text = serde_json::to_string_pretty(&json).map_err(|e| e.to_string())?;
        text.push('\n');
        cutface::table::write_atomic(&out.join("report.json"), text.as_bytes()).map_err(s)?;
        Ok(json)
    })?;
    json_to_py(py, &report)
}
