//! Models that predict observables for rows of conditions, and effects that modify them
//! (docs/design.md, "Model validation").
//!
//! A [`Model`] maps each measured row (its conditions and covariates) to predicted
//! observables given parameters; an [`Effect`] is a named, physically described modification
//! of some of those observables with its own parameters. The [`Evaluator`] combines a model
//! with a stack of effects, caches the model's evaluations (so fitting an effect's parameters
//! never re-runs the model) and is safe to call from many threads at once.

mod analytic;
mod config;
mod dem;
mod effect;
mod eval;
mod formula;
mod library;
mod linearized;
mod mode;
mod table_model;

pub use analytic::{Analytic, AnalyticInputs, Branch, ToolInputs};
pub use config::{
    dem_builtin, dem_builtins, load_effects_file, parse_effects_toml, ModelFactory, ModelKind,
    ModelSpec,
};
pub use dem::{
    build_dem, register_dem_builder, DemAction, DemBuilder, DemConfig, DemEffectDef, DemParam,
    BUILTIN_DEM_EFFECTS, DEM_OBSERVABLES,
};
pub use effect::{builtin, library, BoundEffect, Effect, EffectKind};
pub use eval::{BaseCache, Evaluator};
pub use formula::{Formula, FUNCTIONS};
pub use library::{builtin_names, Builtin};
pub use linearized::Linearized;
pub use mode::Mode;
pub use table_model::TableModel;

use crate::error::Result;
use serde::{Deserialize, Serialize};

/// A model or effect parameter: value, bounds, unit, and whether fits may change it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Param {
    /// Name (snake_case, unit suffix where it has one, e.g. `p_pa`).
    pub name: String,
    /// Initial (or fixed) value, in `unit`.
    pub value: f64,
    /// Lower bound.
    pub lo: f64,
    /// Upper bound.
    pub hi: f64,
    /// Unit (`Pa`, `1`, `1/%`, ...).
    pub unit: String,
    /// Whether fits may change it.
    pub free: bool,
    /// One-line meaning.
    pub description: String,
}

impl Param {
    /// A free parameter.
    pub fn free(name: &str, value: f64, lo: f64, hi: f64, unit: &str, description: &str) -> Self {
        Param {
            name: name.into(),
            value,
            lo,
            hi,
            unit: unit.into(),
            free: true,
            description: description.into(),
        }
    }
    /// The same parameter, fixed.
    pub fn fixed(mut self) -> Self {
        self.free = false;
        self
    }
}

/// Per-row numeric variables (numeric conditions, covariates, and variables a model derives
/// such as the cutting speed), column by column; a missing value is NaN.
#[derive(Debug, Clone, Default)]
pub struct Vars {
    /// Variable names.
    pub names: Vec<String>,
    /// `columns[v][row]`.
    pub columns: Vec<Vec<f64>>,
    /// Number of rows.
    pub n_rows: usize,
}

impl Vars {
    /// Empty variables for `n_rows` rows.
    pub fn new(n_rows: usize) -> Self {
        Vars {
            n_rows,
            ..Default::default()
        }
    }
    /// Index of variable `name`.
    pub fn index(&self, name: &str) -> Option<usize> {
        self.names.iter().position(|n| n == name)
    }
    /// Value of variable `v` in `row`.
    pub fn get(&self, v: usize, row: usize) -> f64 {
        self.columns[v][row]
    }
    /// Adds (or replaces) a column.
    ///
    /// # Panics
    /// When `values.len()` differs from the number of rows.
    pub fn set(&mut self, name: &str, values: Vec<f64>) -> usize {
        assert_eq!(values.len(), self.n_rows, "column `{name}` length");
        match self.index(name) {
            Some(i) => {
                self.columns[i] = values;
                i
            }
            None => {
                self.names.push(name.into());
                self.columns.push(values);
                self.names.len() - 1
            }
        }
    }
}

/// What a model sees of the measured rows when it is prepared.
pub struct RowsView<'a> {
    /// Numeric variables per row; the model may add derived ones.
    pub vars: &'a mut Vars,
    /// Condition column names.
    pub conditions: &'a [String],
    /// Condition values (text, numbers normalised) per condition id, `cond_keys[id][c]`.
    pub cond_keys: &'a [Vec<String>],
    /// Condition id of each row.
    pub cond_index: &'a [usize],
    /// 1-based line of each row in its file (for messages).
    pub lines: &'a [usize],
}

impl RowsView<'_> {
    /// The condition values of `row` (one per condition column).
    pub fn cond_values(&self, row: usize) -> &[String] {
        &self.cond_keys[self.cond_index[row]]
    }
}

/// A model: predicts named observables for every prepared row.
///
/// Built to suit an expensive model too (the DEM): [`Model::evaluate`] is called on the whole
/// batch of rows, so a model can simulate each distinct condition once and run them in
/// parallel; the [`Evaluator`] caches evaluations by parameter vector, and the fits evaluate
/// the model only when one of *its* parameters changes.
pub trait Model: Send + Sync {
    /// Short name (`analytic`, `table`).
    fn name(&self) -> &str;
    /// The observables it predicts, in output order.
    fn observables(&self) -> &[String];
    /// Whether output `i` is computed from the others after the effects (e.g. the resultant
    /// from its components). Effects act on the primary outputs.
    fn is_derived(&self, _i: usize) -> bool {
        false
    }
    /// Recomputes derived outputs from the primary ones (after the effects).
    fn derive(&self, _out: &mut [f64]) {}
    /// Its parameters (initial values, bounds, units).
    fn params(&self) -> &[Param];
    /// Binds the model to the rows: resolves its inputs, adds derived variables to
    /// `rows.vars`, and returns, per row, why it cannot be predicted (None = fine).
    fn prepare(&mut self, rows: RowsView<'_>) -> Result<Vec<Option<String>>>;
    /// Predictions for every prepared row: `n_rows × observables().len()`, row-major; NaN
    /// where a row could not be predicted.
    fn evaluate(&self, theta: &[f64]) -> Result<Vec<f64>>;
    /// Row variables the model reads (so covariate diagnostics can say "used by the model").
    fn uses(&self) -> Vec<String> {
        Vec::new()
    }
    /// Whether one evaluation is expensive (a simulation): the workbench then searches
    /// candidate effects on a linearised surrogate ([`Linearized`]) and refits only the
    /// supported ones with the model itself.
    fn expensive(&self) -> bool {
        false
    }
    /// What the last [`Model::prepare`] decided that the user should know (the branch of an
    /// equation, an input that was capped, a default assumed), one sentence each.
    fn notes(&self) -> Vec<String> {
        Vec::new()
    }
    /// Predicted conditions that matched no measured row (for the report).
    fn unmatched(&self) -> Vec<String> {
        Vec::new()
    }
    /// The forward-difference step of Jacobians as a fraction of a parameter's scale. None:
    /// the fits' own (1e-7, the surrogate's 1e-6). A simulation answers a change in steps (a
    /// bond breaks or not) and needs a macroscopic step.
    fn fd_step(&self) -> Option<f64> {
        None
    }
    /// The variance of each prediction (same layout as [`Model::evaluate`]) from the model's
    /// own scatter — for the DEM, SD² over the seeds / their number; None for an exact model.
    /// The workbench adds it to every measured value's variance.
    fn prediction_variance(&self, _theta: &[f64]) -> Result<Option<Vec<f64>>> {
        Ok(None)
    }
    /// The number of Bernoulli trials behind each predicted rate (same layout as
    /// [`Model::evaluate`]): a simulated rate is a share of few outcomes (the DEM's faces over
    /// its seeds), uncertain itself, and the workbench fits a 0/1 flag against it by the
    /// beta-binomial likelihood. None (or a non-positive entry): the rate is exact.
    fn rate_trials(&self, _theta: &[f64]) -> Result<Option<Vec<f64>>> {
        Ok(None)
    }
    /// Whether it runs a simulation that DEM effects can change.
    fn takes_dem_effects(&self) -> bool {
        false
    }
    /// This model with the DEM effect `e` built in: its parameters are this model's, then
    /// `e`'s. None when the model takes no DEM effects.
    fn with_dem_effect(&self, _e: &Effect) -> Option<Result<Box<dyn Model>>> {
        None
    }
    /// Simulation runs so far: (made, found in the cache, failed). None for a model that runs
    /// none.
    fn run_counts(&self) -> Option<(usize, usize, usize)> {
        None
    }
    /// The same model (its effects built in, prepared for the same rows) on packings it has
    /// not been fitted on: a simulation whose response to a parameter is chaotic can fit its
    /// own packings' scatter, and a candidate is confirmed only when its improvement holds on
    /// these. None for a deterministic model.
    fn on_held_out_packings(&self) -> Option<HeldOutPackings> {
        None
    }
}

/// A model on held-out packings ([`Model::on_held_out_packings`]).
pub struct HeldOutPackings {
    /// The model on the held-out packings alone.
    pub held: Box<dyn Model>,
    /// The model on its own and the held-out packings together: its
    /// [`Model::prediction_variance`] is the packings' scatter with the dof of both.
    pub pooled: Box<dyn Model>,
    /// Held-out packings per condition.
    pub held_count: usize,
    /// Packings of `pooled` per condition.
    pub pooled_count: usize,
    /// Which packings (`packing seeds 1001, 1002`).
    pub label: String,
}

/// Whether `name` matches `pattern` (`*` matches any run of characters).
pub fn glob_match(pattern: &str, name: &str) -> bool {
    fn go(p: &[u8], n: &[u8]) -> bool {
        match p.split_first() {
            None => n.is_empty(),
            Some((b'*', rest)) => (0..=n.len()).any(|i| go(rest, &n[i..])),
            Some((c, rest)) => n.first() == Some(c) && go(rest, &n[1..]),
        }
    }
    go(pattern.as_bytes(), name.as_bytes())
}

/// Column-name patterns of observables (what models predict and measurements record).
pub const OBSERVABLE_PATTERNS: &[&str] = &[
    "peak_*_n",
    "ra_c_*",
    "ra_um",
    "rq_um",
    "rz_um",
    "rt_um",
    "h1_tip_breakage",
    "h2_incomplete",
    "h3_oblique",
    "time_to_peak_s",
    "travel_at_peak_mm",
    "energy_j",
    "impulse_n_s",
];

/// Whether `name` is an observable column name (see [`OBSERVABLE_PATTERNS`]).
pub fn is_observable_name(name: &str) -> bool {
    OBSERVABLE_PATTERNS.iter().any(|p| glob_match(p, name))
}

/// A cell that is neither empty nor a finite number (nor a boolean).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct BadCell;

impl std::fmt::Display for BadCell {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("not a number")
    }
}

/// Parses a cell as a number: `true`/`false` (and `yes`/`no`) are 1/0, empty or `NA` is
/// `None`, anything else that is not a finite number is `Err`.
pub fn parse_value(s: &str) -> std::result::Result<Option<f64>, BadCell> {
    let t = s.trim();
    if t.eq_ignore_ascii_case("true") || t.eq_ignore_ascii_case("yes") {
        return Ok(Some(1.0));
    }
    if t.eq_ignore_ascii_case("false") || t.eq_ignore_ascii_case("no") {
        return Ok(Some(0.0));
    }
    crate::table::parse_cell(t).map_err(|_| BadCell)
}

/// A condition cell as a join key: numbers in shortest form (`0.50` → `0.5`), text trimmed.
pub fn norm_key(s: &str) -> String {
    match crate::table::parse_cell(s) {
        Ok(Some(v)) => crate::table::fmt_f64(v),
        _ => s.trim().to_string(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn glob() {
        assert!(glob_match("peak_*_n", "peak_radial_n"));
        assert!(glob_match("*", "x"));
        assert!(!glob_match("peak_*_n", "peak_radial_s"));
        assert!(glob_match("ra_c_um", "ra_c_um"));
    }
}
