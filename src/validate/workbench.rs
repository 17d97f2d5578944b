//! The workbench: join measurements and predictions, fit, measure the error, find where and
//! why the model fails, and rank candidate effects.

use super::data::Dataset;
use super::diagnose::{rank_variables, Relation};
use super::fit::{levenberg_marquardt, FitOutcome, LmOptions};
use super::noise::{estimate, NoiseSpec, ObsNoise};
use super::report::*;
use super::stats::{chi2_sf, holm};
use crate::error::{Error, Result};
use crate::model::{
    library, BaseCache, Effect, Evaluator, Linearized, Model, ModelSpec, Param, Vars,
};
use rand::seq::SliceRandom;
use rand::SeedableRng;
use rayon::prelude::*;

/// Options of a validation run.
#[derive(Debug, Clone)]
pub struct Options {
    /// Effects to add to the model (besides those its file includes).
    pub with: Vec<String>,
    /// Candidate effects to try (None: every library and user effect not in the model).
    pub candidates: Option<Vec<String>>,
    /// Whether to search candidates at all. Default true.
    pub search: bool,
    /// Folds of the cross-validation. Default 5.
    pub folds: usize,
    /// Level of the likelihood-ratio test after Holm's correction. Default 0.01.
    pub alpha: f64,
    /// Seed of the fold assignment. Default 1.
    pub seed: u64,
    /// Noise model. Default: estimated (pure error).
    pub noise: NoiseSpec,
    /// Observables to compare (None: all that the model predicts and the table has).
    pub observables: Option<Vec<String>>,
    /// Fit options.
    pub lm: LmOptions,
    /// Search candidates on a linearised model (one model evaluation per free model
    /// parameter, then supported candidates are refitted exactly). None: when the model says
    /// it is expensive.
    pub linearize: Option<bool>,
    /// Inequality observations (a direction, not a number), scored as hinge terms.
    pub relations: Vec<RelationSpec>,
    /// Conditions not measured (`validate --probe FILE`: rows with the measured table's
    /// condition and covariate columns): when supported candidates are not told apart, the
    /// first and each rival are predicted there at their fits, and the report says which
    /// condition and observable would tell them apart ([`Probe`]).
    pub probe: Option<Dataset>,
}

/// An inequality observation: the observable is larger (`>`) or smaller (`<`) in the left
/// condition than in the right one. Conditions are `col=value` words joined by spaces, matched
/// against the measured rows' condition values (the rows may have no measured value).
#[derive(Debug, Clone, PartialEq)]
pub struct RelationSpec {
    /// The observable.
    pub observable: String,
    /// The left condition.
    pub left: String,
    /// `>` or `<`.
    pub relation: String,
    /// The right condition.
    pub right: String,
    /// Where it comes from (one line).
    pub provenance: String,
}

/// A relation bound to rows and an output: residual 0 when it holds, else the violation / σ.
#[derive(Debug, Clone, Copy)]
struct Rel {
    out: usize,
    /// (larger, smaller) rows.
    rows: (usize, usize),
    sigma: f64,
}

impl Rel {
    fn residual(&self, pred: &[f64], no: usize) -> f64 {
        let d = pred[self.rows.0 * no + self.out] - pred[self.rows.1 * no + self.out];
        if d >= 0.0 {
            0.0
        } else if d.is_finite() {
            d / self.sigma
        } else {
            f64::INFINITY
        }
    }
}

impl Default for Options {
    fn default() -> Self {
        Options {
            with: Vec::new(),
            candidates: None,
            search: true,
            folds: 5,
            alpha: 0.01,
            seed: 1,
            noise: NoiseSpec::Estimate,
            observables: None,
            lm: LmOptions::default(),
            linearize: None,
            relations: Vec::new(),
            probe: None,
        }
    }
}

/// Standardised residuals against one variable: (variable, points (observable index, x, r),
/// the fitted relations per observable).
pub type ResidualPanel = (String, Vec<(usize, f64, f64)>, Vec<Relation>);

/// A run's report plus what the plots need.
#[derive(Debug, Clone)]
pub struct Run {
    /// The report.
    pub report: Report,
    /// Standardised residuals vs the top variables: (variable, observable index, x, r).
    pub residual_points: Vec<ResidualPanel>,
}

/// One measured value: 32 bytes (a large table has millions), hence the narrow integers;
/// [`validate`] checks the row, fold and output counts fit them.
#[derive(Debug, Clone, Copy)]
struct Point {
    y: f64,
    sigma: f64,
    row: u32,
    out: u16,
    obs: u16,
    fold: u16,
    /// Whether it enters χ² and the fits (a derived observable whose components are all
    /// compared is reported, not fitted: it carries no independent information).
    fit: bool,
    /// A 0/1 flag, fitted by the binomial likelihood ([`Point::resid`]).
    binom: bool,
    /// A 0/1 flag against a simulated rate: its index in the [`RateGroup`]s ([`NO_GROUP`]: an
    /// exact rate).
    group: u32,
}

/// [`Point::group`] of a point that is not a flag against a simulated rate.
const NO_GROUP: u32 = u32::MAX;

/// The 0/1 flags of one condition and observable against a simulated rate: the model's rate
/// m is the share of `trials` outcomes of its own (faces over seeds), uncertain itself. With
/// Jeffreys' prior the rate behind it is Beta(m·N + ½, (1 − m)·N + ½), and the `n` measured
/// rows, `k` of them true, have the beta-binomial likelihood
/// B(k + a, n − k + b) / B(a, b) — which stays finite where the simulated share is 0 or 1
/// and the measurements are not, and tends to the binomial one as N grows.
#[derive(Debug, Clone, Copy)]
struct RateGroup {
    k: f64,
    n: f64,
    trials: f64,
}

impl RateGroup {
    /// −2 ln of the group's beta-binomial likelihood at the predicted rate `m`.
    fn deviance(&self, m: f64) -> f64 {
        use statrs::function::beta::ln_beta;
        let q = m.clamp(0.0, 1.0);
        let (a, b) = (q * self.trials + 0.5, (1.0 - q) * self.trials + 0.5);
        (-2.0 * (ln_beta(self.k + a, self.n - self.k + b) - ln_beta(a, b))).max(0.0)
    }
}

/// Assigns every 0/1 flag of `points` whose predicted rate rests on a positive number of the
/// model's own outcomes (`trials`, one a row and output, `no` outputs a row) to its group of
/// (condition, observable); the others get [`NO_GROUP`]. Returns the groups.
fn rate_groups(
    points: &mut [Point],
    trials: Option<&[f64]>,
    cond_index: &[usize],
    no: usize,
) -> Vec<RateGroup> {
    let mut groups: Vec<RateGroup> = Vec::new();
    let mut index: std::collections::HashMap<(usize, usize), u32> = Default::default();
    for p in points.iter_mut() {
        p.group = NO_GROUP;
        let Some(t) = trials.map(|t| t[p.row() * no + p.out()]) else {
            continue;
        };
        if !(p.binom && t.is_finite() && t > 0.0) {
            continue;
        }
        let g = *index
            .entry((cond_index[p.row()], p.obs()))
            .or_insert_with(|| {
                groups.push(RateGroup {
                    k: 0.0,
                    n: 0.0,
                    trials: t,
                });
                (groups.len() - 1) as u32
            });
        let gr = &mut groups[g as usize];
        gr.n += 1.0;
        gr.k += p.y;
        p.group = g;
    }
    groups
}

impl Point {
    fn row(&self) -> usize {
        self.row as usize
    }
    /// The model output.
    fn out(&self) -> usize {
        self.out as usize
    }
    /// The observable (index into the compared ones).
    fn obs(&self) -> usize {
        self.obs as usize
    }
    fn fold(&self) -> usize {
        self.fold as usize
    }
    /// Its standardised residual against the prediction `m`: (y − m)/σ; for a 0/1 flag the
    /// binomial deviance residual sign(y − m)·√(−2 ln P(y | m)), m the predicted rate
    /// (clamped to [1e-9, 1 − 1e-9]), so that Σ r² is −2 ln L and a χ² difference is the
    /// likelihood ratio. A flag against a simulated rate (in a [`RateGroup`]) has its share
    /// of the group's beta-binomial deviance, ±√(D/n) (+ for a true flag), so that Σ r² over the group
    /// is D.
    fn resid(&self, m: f64, groups: &[RateGroup]) -> f64 {
        if !self.binom {
            return (self.y - m) / self.sigma;
        }
        if !m.is_finite() {
            return f64::NAN;
        }
        if let Some(g) = groups.get(self.group as usize) {
            let sign = if self.y >= 0.5 { 1.0 } else { -1.0 };
            return sign * (g.deviance(m) / g.n).sqrt();
        }
        let q = m.clamp(1e-9, 1.0 - 1e-9);
        let p = if self.y >= 0.5 { q } else { 1.0 - q };
        (self.y - q).signum() * (-2.0 * p.ln()).sqrt()
    }
}

struct Ctx<'a> {
    model: &'a dyn Model,
    vars: &'a Vars,
    cache: &'a BaseCache,
    /// Every point; the fits use those with `fit`.
    points: &'a [Point],
    /// The flags' groups against simulated rates ([`Point::group`]).
    groups: &'a [RateGroup],
    /// Inequality observations: always in the fits (every fold's training), never tested.
    rels: &'a [Rel],
    lm: LmOptions,
}

struct Fitted {
    theta: Vec<f64>,
    params: Vec<Param>,
    owner: Vec<Option<usize>>,
    out: FitOutcome,
}

impl Ctx<'_> {
    /// Fits the free parameters of model + `effects` from `start` on the points where
    /// `train` holds (all when None).
    fn fit(&self, effects: &[&Effect], start: &[f64], train: Option<usize>) -> Result<Fitted> {
        let ev = Evaluator::new(self.model, self.vars, self.cache, effects)?;
        let params = ev.params().to_vec();
        let free: Vec<usize> = (0..params.len()).filter(|&i| params[i].free).collect();
        let names: Vec<String> = free.iter().map(|&i| params[i].name.clone()).collect();
        let x0: Vec<f64> = free.iter().map(|&i| start[i]).collect();
        let lo: Vec<f64> = free.iter().map(|&i| params[i].lo).collect();
        let hi: Vec<f64> = free.iter().map(|&i| params[i].hi).collect();
        let no = ev.n_outputs();
        let full = |x: &[f64]| {
            let mut t = start.to_vec();
            for (k, &i) in free.iter().enumerate() {
                t[i] = x[k];
            }
            t
        };
        let resid = |x: &[f64]| -> Result<Vec<f64>> {
            let pred = ev.predict(&full(x))?;
            Ok(self.residuals(&pred, no, train).collect())
        };
        let out = levenberg_marquardt(&names, &x0, &lo, &hi, resid, self.lm)?;
        let theta = full(&out.x);
        Ok(Fitted {
            theta,
            owner: ev.owner().to_vec(),
            params,
            out,
        })
    }

    fn predict(&self, effects: &[&Effect], theta: &[f64]) -> Result<Vec<f64>> {
        Evaluator::new(self.model, self.vars, self.cache, effects)?.predict(theta)
    }

    /// The standardised residuals of the predictions `pred` (`no` outputs a row) that a fit
    /// minimises: the fitted points (those outside fold `train` when given), then the
    /// relations.
    fn residuals<'b>(
        &'b self,
        pred: &'b [f64],
        no: usize,
        train: Option<usize>,
    ) -> impl Iterator<Item = f64> + 'b {
        self.points
            .iter()
            .filter(move |p| p.fit && train.is_none_or(|k| p.fold() != k))
            .map(move |p| p.resid(pred[p.row() * no + p.out()], self.groups))
            .chain(self.rels.iter().map(move |r| r.residual(pred, no)))
    }

    /// χ² of model + `effects` at `theta`: the fitted points and the relations.
    fn chi2_at(&self, effects: &[&Effect], theta: &[f64]) -> Result<f64> {
        let pred = self.predict(effects, theta)?;
        let no = self.model.observables().len();
        let s: f64 = self.residuals(&pred, no, None).map(|r| r * r).sum();
        Ok(if s.is_finite() { s } else { f64::INFINITY })
    }

    /// K-fold cross-validated mean squared standardised residual, warm-started at `theta`.
    fn cv(&self, effects: &[&Effect], theta: &[f64], folds: usize) -> Result<f64> {
        let no = self.model.observables().len();
        let parts: Vec<Result<(f64, usize)>> = (0..folds)
            .into_par_iter()
            .map(|k| {
                let f = self.fit(effects, theta, Some(k))?;
                let pred = self.predict(effects, &f.theta)?;
                let mut s = 0.0;
                let mut n = 0;
                for p in self.points.iter().filter(|p| p.fit && p.fold() == k) {
                    let r = p.resid(pred[p.row() * no + p.out()], self.groups);
                    s += r * r;
                    n += 1;
                }
                Ok((s, n))
            })
            .collect();
        let mut s = 0.0;
        let mut n = 0;
        for p in parts {
            let (a, b) = p?;
            s += a;
            n += b;
        }
        Ok(if n > 0 { s / n as f64 } else { f64::NAN })
    }
}

fn param_results(f: &Fitted, effects: &[&Effect]) -> Vec<ParamResult> {
    let free: Vec<usize> = (0..f.params.len()).filter(|&i| f.params[i].free).collect();
    f.params
        .iter()
        .enumerate()
        .map(|(i, p)| {
            let k = free.iter().position(|&j| j == i);
            ParamResult {
                name: p.name.clone(),
                owner: f.owner[i]
                    .map(|e| effects[e].name.clone())
                    .unwrap_or_else(|| "model".into()),
                value: f.theta[i],
                se: k.map(|k| f.out.se[k]).unwrap_or(f64::NAN),
                lo: p.lo,
                hi: p.hi,
                unit: p.unit.clone(),
                free: p.free,
                flag: k.and_then(|k| f.out.flags[k].clone()),
            }
        })
        .collect()
}

/// Exact refits of candidates, at most, when the model runs a simulation (each costs runs);
/// the others keep their surrogate figures.
pub const MAX_EXACT_REFITS: usize = 2;

/// Share of the residual variance above which a variable no candidate uses is worth an effect
/// of its own (fraction).
pub const SUGGEST_EXPLAINED: f64 = 0.2;

/// When no candidate is supported but one variable explains a large share of the residuals
/// and no tried candidate reads it: what to write (an effects-file template on that variable,
/// centred on its mean, bounds ±2 over its range).
fn suggest_effect(
    covariates: &[crate::validate::VariableRank],
    tried: &[&Effect],
    alpha: f64,
    vars: &Vars,
    usable: &[bool],
) -> Option<Suggestion> {
    let top = covariates.first()?;
    let r = &top.strongest;
    if !(r.explained >= SUGGEST_EXPLAINED && r.p_holm < alpha) {
        return None;
    }
    let group: Vec<&String> = std::iter::once(&top.variable)
        .chain(top.aliases.iter())
        .collect();
    if tried
        .iter()
        .any(|e| e.variables.iter().any(|v| group.contains(&v)))
    {
        return None;
    }
    let v = &top.variable;
    let i = vars.index(v)?;
    let xs: Vec<f64> = (0..vars.n_rows)
        .filter(|&r| usable[r])
        .map(|r| vars.get(i, r))
        .filter(|x| x.is_finite())
        .collect();
    let mean = xs.iter().sum::<f64>() / xs.len().max(1) as f64;
    let lo = xs.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = xs.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let range = hi - lo;
    if !(range.is_finite() && range > 0.0) {
        return None;
    }
    let sig = |x: f64| {
        format!("{:.3}", x)
            .trim_end_matches('0')
            .trim_end_matches('.')
            .to_string()
    };
    let bound = crate::validate::num(2.0 / range);
    let name = format!("{v}_effect");
    let template = format!(
        "[effect.{name}]\n\
         description = \"forces change linearly with {v}\"\n\
         factor = \"1 + a * ({v} - {})\"\n\
         on = [\"{}\"]\n\
         params.a = {{ value = 0, lo = -{bound}, hi = {bound} }}\n",
        sig(mean),
        r.observable_pattern()
    );
    Some(Suggestion {
        variable: v.clone(),
        explained: r.explained,
        template,
    })
}

fn error_stats(points: &[&Point], r: &[f64], pred: &[f64], no: usize, k: usize) -> ErrorStats {
    let n = points.len();
    let chi2: f64 = r.iter().map(|v| v * v).sum();
    let dof = n.saturating_sub(k);
    let rel: Vec<f64> = points
        .iter()
        .map(|p| (p.y - pred[p.row() * no + p.out()]) / p.y)
        .filter(|v| v.is_finite())
        .collect();
    let rel_rmse = (rel.iter().map(|v| v * v).sum::<f64>() / rel.len().max(1) as f64).sqrt();
    ErrorStats {
        n,
        chi2,
        dof,
        chi2_dof: if dof > 0 { chi2 / dof as f64 } else { f64::NAN },
        rel_rmse,
        aic: chi2 + 2.0 * k as f64,
        bic: chi2 + k as f64 * (n.max(1) as f64).ln(),
    }
}

/// Adds a model's own scatter to each point's variance: σ² = σ₀² + var × `factor` × m, σ₀ the
/// point's measured σ (`measured`), var the variance of the model's prediction for it and m
/// the points of its condition and observable. The model's error is common to the m rows of a
/// condition, so each row carries it m times and the condition's mean has the variance s²/m +
/// var — rows treated as independent would count it m times over. A point whose var is not a
/// positive number keeps σ₀. Returns σ/σ₀ of every point that changed.
fn add_model_scatter(
    points: &mut [Point],
    measured: &[f64],
    var: &[f64],
    factor: f64,
    cond_index: &[usize],
    no: usize,
) -> Vec<f64> {
    let mut m: std::collections::HashMap<(usize, usize), f64> = Default::default();
    for p in points.iter() {
        *m.entry((cond_index[p.row()], p.out())).or_default() += 1.0;
    }
    let mut ratios = Vec::new();
    for (p, &s0) in points.iter_mut().zip(measured) {
        // A 0/1 flag's residual is its binomial deviance, which has no σ to widen: the
        // model's scatter of a predicted rate is not in its likelihood (docs/workbench.md).
        if p.binom {
            p.sigma = s0;
            continue;
        }
        let v = var[p.row() * no + p.out()] * factor * m[&(cond_index[p.row()], p.out())];
        p.sigma = if v.is_finite() && v > 0.0 {
            let s = (s0 * s0 + v).sqrt();
            ratios.push(s / s0);
            s
        } else {
            s0
        };
    }
    ratios
}

/// The rows of `data` whose condition values match `spec` (`col=value` words), usable ones.
fn matching_rows(data: &Dataset, spec: &str, usable: &[bool]) -> Result<Vec<usize>> {
    let mut want = Vec::new();
    for w in spec.split_whitespace() {
        let (c, v) = w.split_once('=').ok_or_else(|| {
            Error::param("relations", format!("`{w}` in `{spec}` is not col=value"))
        })?;
        let i = data.conditions.iter().position(|x| x == c).ok_or_else(|| {
            Error::param(
                "relations",
                format!(
                    "`{c}` in `{spec}` is not a condition column (conditions: {})",
                    data.conditions.join(", ")
                ),
            )
        })?;
        want.push((i, crate::model::norm_key(v)));
    }
    Ok((0..data.n_rows())
        .filter(|&r| usable[r])
        .filter(|&r| {
            let k = &data.cond_keys[data.cond_index[r]];
            want.iter().all(|(i, v)| &k[*i] == v)
        })
        .collect())
}

/// Binds the inequality observations to rows and model outputs; the σ of each is the median σ
/// of the observable's measured values.
fn resolve_relations(
    specs: &[RelationSpec],
    data: &Dataset,
    model: &dyn Model,
    points: &[Point],
    usable: &[bool],
) -> Result<Vec<Rel>> {
    specs
        .iter()
        .map(|r| {
            let name = format!("{} {} {} {}", r.observable, r.left, r.relation, r.right);
            let out = model
                .observables()
                .iter()
                .position(|o| o == &r.observable)
                .ok_or_else(|| {
                    Error::param(
                        "relations",
                        format!("`{name}`: the model does not predict {}", r.observable),
                    )
                })?;
            let pick = |spec: &str| -> Result<usize> {
                matching_rows(data, spec, usable)?.first().copied().ok_or_else(|| {
                    Error::param(
                        "relations",
                        format!("`{name}`: no usable measured row has {spec} (add one, its values may be empty)"),
                    )
                })
            };
            let (l, rr) = (pick(&r.left)?, pick(&r.right)?);
            let rows = match r.relation.as_str() {
                ">" => (l, rr),
                "<" => (rr, l),
                other => {
                    return Err(Error::param(
                        "relations",
                        format!("`{name}`: the relation is `>` or `<`, not `{other}`"),
                    ))
                }
            };
            let sigma = super::stats::upper_median(
                points.iter().filter(|p| p.out() == out).map(|p| p.sigma),
            )
            .ok_or_else(|| {
                Error::param(
                    "relations",
                    format!("`{name}`: no measured value of {} sets its scale", r.observable),
                )
            })?;
            Ok(Rel { out, rows, sigma })
        })
        .collect()
}

/// Reads inequality observations from a CSV: `observable,left,relation,right[,provenance]`.
pub fn read_relations(path: &std::path::Path) -> Result<Vec<RelationSpec>> {
    let t = crate::table::Table::read_csv(path)?;
    let col = |n: &str| {
        t.columns.iter().position(|c| c == n).ok_or_else(|| {
            Error::column(Some(path), n, "missing (observable, left, relation, right)")
        })
    };
    let (o, l, r, rt) = (
        col("observable")?,
        col("left")?,
        col("relation")?,
        col("right")?,
    );
    let pv = t.columns.iter().position(|c| c == "provenance");
    Ok(t.rows
        .iter()
        .map(|row| RelationSpec {
            observable: row[o].trim().to_string(),
            left: row[l].trim().to_string(),
            relation: row[r].trim().to_string(),
            right: row[rt].trim().to_string(),
            provenance: pv.map(|i| row[i].clone()).unwrap_or_default(),
        })
        .collect())
}

/// A model bound to rows: the model, its variables, why each row cannot be predicted.
type Prepared = (Box<dyn Model>, Vars, Vec<Option<String>>);

/// The model of `spec` bound to the rows of `data` (its variables: the data's and those the
/// model derives; why each row cannot be predicted), with the DEM effects `dem` built into its
/// simulation — each checked first, the error naming `with: NAME`.
fn prepared_model(spec: &ModelSpec, data: &Dataset, dem: &[Effect]) -> Result<Prepared> {
    let mut model = spec.build();
    let mut vars = data.vars.clone();
    let why = model.prepare(data.rows_view(&mut vars))?;
    for e in dem {
        if let Some(why) = e.applicable(model.as_ref(), &vars) {
            return Err(Error::param(format!("with: {}", e.name), why));
        }
        model = model
            .with_dem_effect(e)
            .expect("a model that takes DEM effects builds them in")?;
    }
    Ok((model, vars, why))
}

/// What [`probe_rivals`] needs of a validation.
struct ProbeCtx<'a> {
    probe: &'a Dataset,
    spec: &'a ModelSpec,
    /// The model's own DEM effects (built into the simulation).
    dem_in: &'a [Effect],
    /// The model's other effects.
    effects: &'a [&'a Effect],
    /// The candidates tried.
    tried: &'a [&'a Effect],
    ranking: &'a [Candidate],
    rivals: &'a [Rival],
    /// The compared observables and their noise models, in the same order.
    obs: &'a [String],
    noise: &'a [ObsNoise],
}

/// Predicts the first supported candidate and each of its rivals at their fits on the probe
/// rows, and measures how far apart each observable would put them ([`Probe`]): a supported
/// candidate's model on rows it was not fitted on, as the held-out test does (a simulation
/// runs there: the runs are counted in a note). Returns the probes (per rival, the most
/// telling first) and the notes (rows that cannot be predicted, the runs made).
fn probe_rivals(c: &ProbeCtx) -> Result<(Vec<Probe>, Vec<String>)> {
    let mut notes = Vec::new();
    let p = c.probe;
    if p.n_rows() == 0 {
        notes.push("--probe: the file has no usable row, nothing predicted".into());
        return Ok((Vec::new(), notes));
    }
    let (model, vars, why) = prepared_model(c.spec, p, c.dem_in)?;
    for (r, w) in why.iter().enumerate() {
        if let Some(w) = w {
            notes.push(format!("--probe line {}: not predicted ({w})", p.lines[r]));
        }
    }
    // A simulation's variants share its run counter.
    let runs_of = |m: &dyn Model| m.run_counts().map(|c| c.0).unwrap_or(0);
    let runs_before = runs_of(model.as_ref());
    let names: Vec<String> = model.observables().to_vec();
    let no = names.len();
    // One candidate's predictions and their variances (the model's own scatter) on the rows.
    let predict = |name: &str| -> Result<(Vec<f64>, Vec<f64>)> {
        let cand = c.ranking.iter().find(|k| k.name == name).expect("ranked");
        let eff = *c.tried.iter().find(|e| e.name == name).expect("tried");
        let theta: Vec<f64> = cand.params.iter().map(|q| q.value).collect();
        let cache = BaseCache::new();
        let (pred, var) = if eff.is_dem() {
            let v = model
                .with_dem_effect(eff)
                .expect("a model that takes DEM effects builds them in")?;
            let pred = Evaluator::new(v.as_ref(), &vars, &cache, c.effects)?.predict(&theta)?;
            let nv = v.params().len();
            let var = v.prediction_variance(&theta[..nv])?;
            (pred, var)
        } else {
            let mut stack = c.effects.to_vec();
            stack.push(eff);
            let pred = Evaluator::new(model.as_ref(), &vars, &cache, &stack)?.predict(&theta)?;
            let nm = model.params().len();
            (pred, model.prediction_variance(&theta[..nm])?)
        };
        let var = var.unwrap_or_else(|| vec![0.0; pred.len()]);
        Ok((pred, var))
    };
    // A row's label: its condition, and the covariates that differ between the probe rows.
    let varying: Vec<(&str, usize)> = p
        .covariates
        .iter()
        .filter_map(|n| {
            let i = p.vars.index(n)?;
            let v0 = p.vars.get(i, 0).to_bits();
            (0..p.n_rows())
                .any(|r| p.vars.get(i, r).to_bits() != v0)
                .then_some((n.as_str(), i))
        })
        .collect();
    let label = |r: usize| {
        let mut l = p.cond_labels[p.cond_index[r]].clone();
        for (n, i) in &varying {
            l.push_str(&format!(
                " {n}={}",
                crate::table::fmt_f64(p.vars.get(*i, r))
            ));
        }
        l
    };
    let first = c.ranking.iter().find(|k| k.supported).expect("a first");
    let (fp, fv) = predict(&first.name)?;
    let mut out = Vec::new();
    for rv in c.rivals {
        let (rp, rvv) = predict(&rv.name)?;
        let mut mine = Vec::new();
        for (r, w) in why.iter().enumerate() {
            if w.is_some() {
                continue;
            }
            for (k, name) in names.iter().enumerate() {
                let i = r * no + k;
                let (a, b) = (fp[i], rp[i]);
                if !a.is_finite() || !b.is_finite() {
                    continue;
                }
                let noise = c.obs.iter().position(|o| o == name).map(|j| &c.noise[j]);
                if noise.is_some_and(|n| n.binomial) {
                    continue;
                }
                let noise_sd = noise.and_then(|n| n.sd_at(a));
                let (va, vb) = (fv[i].max(0.0), rvv[i].max(0.0));
                let s = noise_sd.unwrap_or(0.0).powi(2) + va + vb;
                if s <= 0.0 {
                    continue;
                }
                let d = (a - b).abs();
                let room = (d / 3.0).powi(2) - va - vb;
                let replicates = match noise_sd {
                    Some(sd) if room > 0.0 => Some(((sd * sd / room).ceil() as usize).max(1)),
                    _ => None,
                };
                mine.push(Probe {
                    rival: rv.name.clone(),
                    first: first.name.clone(),
                    condition: label(r),
                    observable: name.clone(),
                    first_value: a,
                    first_sd: va.sqrt(),
                    rival_value: b,
                    rival_sd: vb.sqrt(),
                    noise_sd,
                    z: d / s.sqrt(),
                    replicates_for_3sd: replicates,
                });
            }
        }
        mine.sort_by(|x, y| y.z.total_cmp(&x.z));
        out.extend(mine);
    }
    let runs = runs_of(model.as_ref()) - runs_before;
    if runs > 0 {
        notes.push(format!(
            "--probe: {runs} simulation runs for {} probe rows × {} candidates (the first and its rivals, at their fits)",
            p.n_rows(),
            c.rivals.len() + 1
        ));
    }
    Ok((out, notes))
}

/// Runs the workbench on `data` with the model of `spec`.
pub fn validate(data: &Dataset, spec: &ModelSpec, opts: &Options) -> Result<Run> {
    if opts.folds < 2 {
        return Err(Error::param(
            "folds",
            format!("needs at least 2 folds, got {}", opts.folds),
        ));
    }
    if opts.folds > usize::from(u16::MAX) {
        return Err(Error::param(
            "folds",
            format!("at most {} folds, got {}", u16::MAX, opts.folds),
        ));
    }
    if !(opts.alpha > 0.0 && opts.alpha < 1.0) {
        return Err(Error::param(
            "alpha",
            format!("must lie in (0, 1), got {}", opts.alpha),
        ));
    }
    // Effects in the model.
    let mut with: Vec<String> = spec.with.clone();
    for w in &opts.with {
        if !with.contains(w) {
            with.push(w.clone());
        }
    }
    let in_model_all: Vec<Effect> = with.iter().map(|n| spec.effect(n)).collect::<Result<_>>()?;
    // DEM effects in the model change the simulation: they are built into the model.
    let (dem_in, in_model): (Vec<Effect>, Vec<Effect>) =
        in_model_all.into_iter().partition(|e| e.is_dem());
    let (model, vars, why) = prepared_model(spec, data, &dem_in)?;
    let model: &dyn Model = model.as_ref();
    if data.n_rows() > u32::MAX as usize || model.observables().len() > usize::from(u16::MAX) {
        return Err(Error::Stats(format!(
            "{} rows and {} model outputs: at most {} rows and {} outputs",
            data.n_rows(),
            model.observables().len(),
            u32::MAX,
            u16::MAX
        )));
    }
    let mut warnings = Vec::new();
    let mut extra_notes = Vec::new();
    // A coarse model (a simulation) gets its own difference step and stops at its resolution.
    let mut lm = opts.lm;
    if let Some(h) = model.fd_step() {
        lm.fd_step = lm.fd_step.max(h);
        lm.min_step = lm.min_step.max(h / 2.0);
        lm.max_iter = lm.max_iter.min(20);
        lm.tol = lm.tol.max(1e-4);
    }
    for e in &in_model {
        if let Some(why) = e.applicable(model, &vars) {
            return Err(Error::param(format!("with: {}", e.name), why));
        }
    }

    // Usable rows.
    let n = data.n_rows();
    let mut excluded: Vec<(usize, String)> = data.excluded.clone();
    let mut usable = vec![true; n];
    for r in 0..n {
        if let Some(w) = &why[r] {
            usable[r] = false;
            excluded.push((data.lines[r], w.clone()));
            continue;
        }
        for e in &in_model {
            if let Some(v) = e
                .variables
                .iter()
                .find(|v| vars.index(v).is_some_and(|i| !vars.get(i, r).is_finite()))
            {
                usable[r] = false;
                excluded.push((
                    data.lines[r],
                    format!("empty `{v}` (needed by effect {})", e.name),
                ));
                break;
            }
        }
    }
    excluded.sort();

    // Observables compared.
    let obs: Vec<String> = match &opts.observables {
        Some(list) => {
            for o in list {
                if !model.observables().contains(o) {
                    return Err(Error::param(
                        "observables",
                        format!(
                            "`{o}` is not predicted by the model (it predicts {})",
                            model.observables().join(", ")
                        ),
                    ));
                }
                if data.observable(o).is_none() {
                    return Err(Error::column(
                        data.path.as_deref(),
                        o,
                        "not in the measurements",
                    ));
                }
            }
            list.clone()
        }
        None => model
            .observables()
            .iter()
            .filter(|o| data.observable(o).is_some())
            .cloned()
            .collect(),
    };
    if obs.is_empty() {
        return Err(Error::column(
            data.path.as_deref(),
            model.observables().join(", "),
            format!(
                "the model predicts these, the measurements have none of them (they have: {})",
                if data.observables.is_empty() {
                    "no observable column".into()
                } else {
                    data.observables.join(", ")
                }
            ),
        ));
    }
    let noise: Vec<ObsNoise> = obs
        .iter()
        .map(|o| estimate(data, data.observable(o).expect("checked"), opts.noise))
        .collect::<Result<_>>()?;

    // Folds by row, seeded.
    let mut order: Vec<usize> = (0..n).filter(|&r| usable[r]).collect();
    order.shuffle(&mut rand_chacha::ChaCha8Rng::seed_from_u64(opts.seed));
    let mut fold = vec![0u16; n];
    for (i, &r) in order.iter().enumerate() {
        fold[r] = (i % opts.folds) as u16;
    }
    let primaries_all_in = (0..model.observables().len())
        .filter(|&i| !model.is_derived(i))
        .all(|i| obs.contains(&model.observables()[i]));
    let n_usable = usable.iter().filter(|&&u| u).count();
    let mut points = Vec::with_capacity(n_usable * obs.len());
    for (k, o) in obs.iter().enumerate() {
        let od = data.observable(o).expect("checked");
        let out = model
            .observables()
            .iter()
            .position(|m| m == o)
            .expect("checked");
        let fit = opts.observables.is_some() || !model.is_derived(out) || !primaries_all_in;
        let mut empty = 0;
        for r in 0..n {
            if !usable[r] {
                continue;
            }
            let (y, s) = (data.y[od][r], noise[k].sigma[r]);
            if y.is_finite() && s.is_finite() && s > 0.0 {
                points.push(Point {
                    row: r as u32,
                    out: out as u16,
                    obs: k as u16,
                    y,
                    sigma: s,
                    fold: fold[r],
                    fit,
                    binom: noise[k].binomial,
                    group: NO_GROUP,
                });
            } else {
                empty += 1;
            }
        }
        if empty > 0 {
            warnings.push(format!(
                "{empty} row(s) have no value of {o} (empty or NaN cell) and were skipped for it"
            ));
        }
    }
    if points.is_empty() {
        return Err(Error::Stats(
            "no usable measurement: every row was excluded".into(),
        ));
    }
    // The fits read the fitted points from `points` (a filtered copy would cost 32 bytes a
    // point more).
    let n_fit = points.iter().filter(|p| p.fit).count();
    let not_fitted: Vec<&str> = obs
        .iter()
        .enumerate()
        .filter(|(k, _)| !points.iter().any(|p| p.obs() == *k && p.fit))
        .map(|(_, o)| o.as_str())
        .collect();
    let cache = BaseCache::new();
    let effects: Vec<&Effect> = in_model.iter().collect();
    let start: Vec<f64> = Evaluator::new(model, &vars, &cache, &effects)?
        .params()
        .iter()
        .map(|p| p.value)
        .collect();
    // A model with its own scatter (the DEM over its seeds): its prediction's variance adds
    // to the measurement's, once, at the initial parameters.
    let nm = model.params().len();
    // The measured σ of each point before a model's scatter is added to it.
    let measured_sigma: Vec<f64> = points.iter().map(|p| p.sigma).collect();
    // A 0/1 flag against a simulated rate is fitted by the beta-binomial likelihood of the
    // model's outcomes behind the rate (counted once, at the initial parameters).
    let groups = rate_groups(
        &mut points,
        model.rate_trials(&start[..nm])?.as_deref(),
        &data.cond_index,
        model.observables().len(),
    );
    if !groups.is_empty() {
        let mut t: Vec<f64> = groups.iter().map(|g| g.trials).collect();
        t.sort_by(f64::total_cmp);
        extra_notes.push(format!(
            "{} 0/1 flag(s) are fitted against simulated rates: each rate is the share of the model's own outcomes (faces over its seeds; median {} a condition, {}–{}), uncertain itself, so the flags of a condition are fitted by the beta-binomial likelihood of Beta(m·N + ½, (1 − m)·N + ½) (Jeffreys' prior), which stays finite where the simulated share is 0 or 1",
            points.iter().filter(|p| p.group != NO_GROUP).count(),
            crate::table::fmt_f64(t[t.len() / 2]),
            crate::table::fmt_f64(t[0]),
            crate::table::fmt_f64(t[t.len() - 1]),
        ));
    }
    if let Some(var) = model.prediction_variance(&start[..nm])? {
        let no = model.observables().len();
        let mut ratios = add_model_scatter(
            &mut points,
            &measured_sigma,
            &var,
            1.0,
            &data.cond_index,
            no,
        );
        ratios.sort_by(f64::total_cmp);
        let flags = points.iter().filter(|p| p.binom).count();
        let not_flags = if flags > 0 {
            format!("; not to the {flags} 0/1 flag(s), fitted by their (beta-)binomial likelihood, which has no σ")
        } else {
            String::new()
        };
        extra_notes.push(if flags == points.len() {
            format!("the model's own scatter (SD² over its seeds) is not added{not_flags}")
        } else {
            format!(
                "the model's own scatter (SD² over its seeds / seeds, times the rows of the condition) is added to each value's variance: σ grew by a median factor {:.3} ({} of {} values){not_flags}",
                ratios.get(ratios.len() / 2).copied().unwrap_or(1.0),
                ratios.len(),
                points.len(),
            )
        });
    }
    let rels = resolve_relations(&opts.relations, data, model, &points, &usable)?;
    let ctx = Ctx {
        model,
        vars: &vars,
        cache: &cache,
        points: &points,
        groups: &groups,
        rels: &rels,
        lm,
    };
    let base = ctx.fit(&effects, &start, None)?;
    if !base.out.converged {
        warnings.push(format!(
            "the fit did not converge ({}); the figures below are at the last parameters",
            base.out.message
        ));
    }
    let no = model.observables().len();
    let pred = ctx.predict(&effects, &base.theta)?;
    let k_free = base.params.iter().filter(|p| p.free).count();
    let resid: Vec<f64> = points
        .iter()
        .map(|p| p.resid(pred[p.row() * no + p.out()], &groups))
        .collect();
    let fitted_idx: Vec<usize> = (0..points.len()).filter(|&i| points[i].fit).collect();
    let overall = error_stats(
        &fitted_idx.iter().map(|&i| &points[i]).collect::<Vec<_>>(),
        &fitted_idx.iter().map(|&i| resid[i]).collect::<Vec<_>>(),
        &pred,
        no,
        k_free,
    );
    drop(fitted_idx);

    let per_observable: Vec<ObsError> = obs
        .iter()
        .enumerate()
        .map(|(k, o)| {
            let idx: Vec<usize> = (0..points.len())
                .filter(|&i| points[i].obs() == k)
                .collect();
            let ps: Vec<&Point> = idx.iter().map(|&i| &points[i]).collect();
            let rs: Vec<f64> = idx.iter().map(|&i| resid[i]).collect();
            let st = error_stats(&ps, &rs, &pred, no, 0);
            let (mut sw, mut swe) = (0.0, 0.0);
            let mut bias = 0.0;
            for p in &ps {
                let e = p.y - pred[p.row() * no + p.out()];
                let w = 1.0 / (p.sigma * p.sigma);
                sw += w;
                swe += w * e * e;
                bias += e / p.y;
            }
            ObsError {
                observable: o.clone(),
                n: ps.len(),
                chi2_n: st.chi2 / ps.len().max(1) as f64,
                wrmse: (swe / sw).sqrt(),
                rel_rmse: st.rel_rmse,
                bias_rel: bias / ps.len().max(1) as f64,
            }
        })
        .collect();

    // Per condition, and conditions × observables.
    let nc = data.n_conditions();
    let mut per_condition = Vec::new();
    let mut worst = Vec::new();
    let mut used_conditions = 0;
    let mut single = 0;
    for c in 0..nc {
        let idx: Vec<usize> = (0..points.len())
            .filter(|&i| data.cond_index[points[i].row()] == c)
            .collect();
        if idx.is_empty() {
            continue;
        }
        used_conditions += 1;
        let ps: Vec<&Point> = idx.iter().map(|&i| &points[i]).collect();
        let rs: Vec<f64> = idx.iter().map(|&i| resid[i]).collect();
        let st = error_stats(&ps, &rs, &pred, no, 0);
        per_condition.push(CondError {
            condition: data.cond_labels[c].clone(),
            n: ps.len(),
            chi2_n: st.chi2 / ps.len() as f64,
            rel_rmse: st.rel_rmse,
        });
        let mut single_here = false;
        for (k, o) in obs.iter().enumerate() {
            let sel: Vec<usize> = idx
                .iter()
                .copied()
                .filter(|&i| points[i].obs() == k)
                .collect();
            if sel.is_empty() {
                continue;
            }
            let m = sel.len() as f64;
            let mean = sel.iter().map(|&i| points[i].y).sum::<f64>() / m;
            let predicted = sel
                .iter()
                .map(|&i| pred[points[i].row() * no + points[i].out()])
                .sum::<f64>()
                / m;
            let sd = if sel.len() > 1 {
                (sel.iter()
                    .map(|&i| (points[i].y - mean).powi(2))
                    .sum::<f64>()
                    / (m - 1.0))
                    .sqrt()
            } else {
                f64::NAN
            };
            let se_assumed = sel.len() == 1;
            single_here |= se_assumed;
            let se = if se_assumed {
                points[sel[0]].sigma
            } else {
                sd / m.sqrt()
            };
            let z = sel.iter().map(|&i| resid[i]).sum::<f64>() / m.sqrt();
            worst.push(CondObs {
                condition: data.cond_labels[c].clone(),
                observable: o.clone(),
                n: sel.len(),
                mean,
                sd,
                se,
                se_assumed,
                predicted,
                z,
            });
        }
        single += single_here as usize;
    }
    worst.sort_by(|a, b| b.z.abs().total_cmp(&a.z.abs()));
    per_condition.sort_by(|a, b| b.chi2_n.total_cmp(&a.chi2_n));
    // A 0/1 flag whose predicted rate is 0 (or 1) where the measurements have the other
    // outcome: its binomial likelihood is clamped (rate 1e-9, a deviance of 41 per such row),
    // so any change that moves the prediction off 0 dominates χ² — a simulation's rate from a
    // few faces moves in steps, and its candidates' support on it cannot be trusted.
    // A flag against a simulated rate has the beta-binomial likelihood, which is not clamped.
    let grouped: std::collections::HashSet<(usize, usize)> = points
        .iter()
        .filter(|p| p.group != NO_GROUP)
        .map(|p| (data.cond_index[p.row()], p.obs()))
        .collect();
    for w in &worst {
        let k = obs.iter().position(|o| o == &w.observable);
        if !k.is_some_and(|k| noise[k].binomial) {
            continue;
        }
        let c = data.cond_labels.iter().position(|l| l == &w.condition);
        if c.is_some_and(|c| grouped.contains(&(c, k.expect("a flag")))) {
            continue;
        }
        let (p, y) = (w.predicted, w.mean);
        if (p <= 1e-9 && y > 0.0) || (p >= 1.0 - 1e-9 && y < 1.0) {
            warnings.push(format!(
                "{} {}: the model predicts a rate of {} where {:.0} of {} are measured {}: its binomial likelihood is clamped at 1e-9 (a deviance of 41 a row), so any change that moves the predicted rate dominates χ² and a candidate's support on this observable cannot be trusted; a simulated rate needs more seeds or faces to be resolved",
                w.observable,
                w.condition,
                if p <= 1e-9 { "0" } else { "1" },
                if p <= 1e-9 { y * w.n as f64 } else { (1.0 - y) * w.n as f64 },
                w.n,
                if p <= 1e-9 { "true" } else { "false" }
            ));
        }
    }

    // Residuals vs every variable.
    let lib = library();
    let dem_lib: &[Effect] = if model.takes_dem_effects() {
        crate::model::dem_builtins()
    } else {
        &[]
    };
    let all_effects: Vec<&Effect> = lib
        .iter()
        .chain(dem_lib.iter())
        .chain(spec.user_effects.iter())
        .collect();
    let mut used = model.uses();
    for e in &in_model {
        used.extend(e.variables.iter().cloned());
    }
    let series: Vec<(String, Vec<usize>, Vec<f64>)> = obs
        .iter()
        .enumerate()
        .map(|(k, o)| {
            let idx: Vec<usize> = (0..points.len())
                .filter(|&i| points[i].obs() == k)
                .collect();
            (
                o.clone(),
                idx.iter().map(|&i| points[i].row()).collect(),
                idx.iter().map(|&i| resid[i]).collect(),
            )
        })
        .collect();
    let covariates = rank_variables(
        &vars.names,
        &series,
        |v, row| vars.get(v, row),
        &used,
        |v| {
            all_effects
                .iter()
                .filter(|e| e.variables.iter().any(|x| x == v))
                .map(|e| e.name.clone())
                .collect()
        },
    );
    drop(series);

    // Candidates.
    let candidates = if opts.search {
        let pool: Vec<&Effect> = all_effects
            .iter()
            .copied()
            .filter(|e| !with.contains(&e.name))
            .collect();
        if let Some(list) = &opts.candidates {
            for c in list {
                if !all_effects.iter().any(|e| &e.name == c) {
                    return Err(spec.effect(c).map(|_| ()).unwrap_err());
                }
            }
        }
        let mut skipped = Vec::new();
        let mut untestable = Vec::new();
        let mut tried: Vec<&Effect> = Vec::new();
        let mut variants: Vec<(String, Box<dyn Model>)> = Vec::new();
        for e in pool {
            if opts
                .candidates
                .as_ref()
                .is_some_and(|l| !l.contains(&e.name))
            {
                continue;
            }
            if let Some(w) = e.applicable(model, &vars) {
                skipped.push((e.name.clone(), w));
                continue;
            }
            let missing = e.variables.iter().find_map(|v| {
                let i = vars.index(v)?;
                let k = (0..n)
                    .filter(|&r| usable[r] && !vars.get(i, r).is_finite())
                    .count();
                (k > 0).then(|| format!("`{v}` is empty in {k} used row(s)"))
            });
            if let Some(m) = missing {
                skipped.push((e.name.clone(), m));
                continue;
            }
            // A variable that never changes in these rows cannot show its effect: the
            // parameter would only trade off against the model's own.
            let constant = e.variables.iter().find_map(|v| {
                let i = vars.index(v)?;
                let mut vals = (0..n).filter(|&r| usable[r]).map(|r| vars.get(i, r));
                let first = vals.next()?;
                vals.all(|x| x == first).then(|| {
                    format!(
                        "`{v}` is {} in every used row",
                        crate::table::fmt_f64(first)
                    )
                })
            });
            if let Some(c) = constant {
                untestable.push((e.name.clone(), c));
                continue;
            }
            if e.is_dem() {
                match model.with_dem_effect(e) {
                    Some(Ok(v)) => {
                        variants.push((e.name.clone(), v));
                        tried.push(e);
                    }
                    Some(Err(err)) => skipped.push((e.name.clone(), err.to_string())),
                    None => skipped.push((e.name.clone(), "the model runs no simulation".into())),
                }
                continue;
            }
            if let Err(err) = e.bind(model, &vars) {
                // A user's formula that does not bind is a mistake in the file (a typo in a
                // column name), not a candidate to pass over.
                if matches!(e.kind, crate::model::EffectKind::Formula(..)) {
                    return Err(err);
                }
                skipped.push((e.name.clone(), err.to_string()));
                continue;
            }
            tried.push(e);
        }
        let linear = opts.linearize.unwrap_or_else(|| model.expensive());
        let nm = model.params().len();
        let lin = if linear {
            Some(Linearized::new(model, &cache, &base.theta[..nm])?)
        } else {
            None
        };
        let lin_cache = BaseCache::new();
        let ctx_c = match &lin {
            Some(l) => Ctx {
                model: l,
                vars: &vars,
                cache: &lin_cache,
                points: &points,
                groups: &groups,
                rels: &rels,
                lm,
            },
            None => Ctx {
                model,
                vars: &vars,
                cache: &cache,
                points: &points,
                groups: &groups,
                rels: &rels,
                lm,
            },
        };
        let base_cv = ctx_c.cv(&effects, &base.theta, opts.folds)?;
        let variant_of = |name: &str| -> Option<&dyn Model> {
            variants
                .iter()
                .find(|(n, _)| n == name)
                .map(|(_, v)| v.as_ref())
        };
        let runs_made = || model.run_counts().map(|c| c.0).unwrap_or(0);
        // A candidate as fitted: its statistics against the base fit.
        let scored = |cand: &Effect,
                      f: &Fitted,
                      cv: f64,
                      stack: &[&Effect],
                      runs: Option<usize>|
         -> Candidate {
            let kc = cand.params.iter().filter(|p| p.free).count();
            let dof = n_fit.saturating_sub(k_free + kc);
            // The likelihood-ratio statistic, scaled by the lack of fit that remains with
            // the candidate (quasi-likelihood): with a model far from the data every
            // change lowers χ² a little, and that alone must not make an effect supported.
            // At the noise level the scale is 1 and this is the plain LRT.
            let phi = (f.out.chi2 / dof.max(1) as f64).max(1.0);
            let lrt = (base.out.chi2 - f.out.chi2).max(0.0) / phi;
            let nn = n_fit as f64;
            let mut params = param_results(f, stack);
            if cand.is_dem() {
                // A DEM effect's parameters follow the model's in the variant model.
                for p in params.iter_mut().skip(nm).take(cand.params.len()) {
                    p.owner = cand.name.clone();
                }
            }
            Candidate {
                name: cand.name.clone(),
                description: cand.description.clone(),
                source: cand.source.clone(),
                k: kc,
                chi2: f.out.chi2,
                chi2_dof: f.out.chi2 / dof.max(1) as f64,
                delta_aic: f.out.chi2 - base.out.chi2 + 2.0 * kc as f64,
                delta_bic: f.out.chi2 - base.out.chi2 + kc as f64 * nn.ln(),
                lrt,
                lrt_p: chi2_sf(lrt, kc as f64),
                lrt_p_holm: f64::NAN,
                cv,
                converged: f.out.converged,
                supported: false,
                params,
                runs,
                held_out: None,
                note: None,
                exact: !linear,
                dof,
            }
        };
        // A DEM candidate: the model with the effect built in, started at the base fit and
        // the effect's null value, fitted on the variant's own surrogate (or exactly).
        let dem_start = |cand: &Effect| -> Vec<f64> {
            let mut start = base.theta[..nm].to_vec();
            start.extend(cand.params.iter().map(|p| p.value));
            start.extend_from_slice(&base.theta[nm..]);
            start
        };
        // Any candidate's start: the base fit with the effect at its declared (null) value,
        // where a nested candidate is the base model itself (an effect on the outputs comes
        // after the base's effects; a DEM effect's parameters after the model's).
        let null_start = |cand: &Effect| -> Vec<f64> {
            if cand.is_dem() {
                return dem_start(cand);
            }
            let mut start = base.theta.clone();
            start.extend(cand.params.iter().map(|p| p.value));
            start
        };
        let dem_candidate = |cand: &Effect, variant: &dyn Model| -> Result<Candidate> {
            let before = runs_made();
            let start = dem_start(cand);
            let nv = variant.params().len();
            let vcache = BaseCache::new();
            let lin = if linear {
                let profiled: Vec<usize> = (nm..nv).collect();
                Some(Linearized::with_profiles(
                    variant,
                    &vcache,
                    &start[..nv],
                    &profiled,
                )?)
            } else {
                None
            };
            // The fits' own cache: of the surrogate, or of the variant itself.
            let lc = BaseCache::new();
            let c = Ctx {
                model: lin.as_ref().map_or(variant, |l| l as &dyn Model),
                vars: &vars,
                cache: &lc,
                points: &points,
                groups: &groups,
                rels: &rels,
                lm,
            };
            let f = c.fit(&effects, &start, None)?;
            let cv = c.cv(&effects, &f.theta, opts.folds)?;
            Ok(scored(cand, &f, cv, &effects, Some(runs_made() - before)))
        };
        let output_results: Vec<Option<Result<Candidate>>> = tried
            .par_iter()
            .map(|cand| {
                if cand.is_dem() {
                    return None;
                }
                let mut stack = effects.clone();
                stack.push(cand);
                let start = null_start(cand);
                Some((|| {
                    let f = ctx_c.fit(&stack, &start, None)?;
                    let cv = ctx_c.cv(&stack, &f.theta, opts.folds)?;
                    Ok(scored(cand, &f, cv, &stack, None))
                })())
            })
            .collect();
        // DEM candidates one after the other: each spreads its runs over the cores, and the
        // runs it made are its cost.
        let results: Vec<Result<Candidate>> = tried
            .iter()
            .zip(output_results)
            .map(|(cand, r)| match r {
                Some(r) => r,
                None => dem_candidate(
                    cand,
                    variant_of(&cand.name).expect("a variant per DEM candidate"),
                ),
            })
            .collect();
        let mut ranking = Vec::new();
        let mut pending = None;
        for (r, e) in results.into_iter().zip(&tried) {
            match r {
                Ok(c) => ranking.push(c),
                // Runs written down for another process (`--plan`): every candidate has
                // written its own, and the search stops until they are made.
                Err(err @ Error::Pending(_)) => pending = Some(err),
                Err(err) => skipped.push((e.name.clone(), format!("fit failed: {err}"))),
            }
        }
        if let Some(err) = pending {
            return Err(err);
        }
        let adj = holm(&ranking.iter().map(|c| c.lrt_p).collect::<Vec<_>>());
        for (c, a) in ranking.iter_mut().zip(adj) {
            c.lrt_p_holm = a;
            c.supported = c.converged && a < opts.alpha && c.cv < base_cv;
        }
        ranking.sort_by(|a, b| {
            a.cv.total_cmp(&b.cv)
                .then(a.delta_bic.total_cmp(&b.delta_bic))
        });
        if linear {
            // Refit the top candidate and every supported one with the model itself, warm
            // started at the surrogate's optimum; the test is then redone on exact χ².
            // A simulation pays for every exact refit in runs: at most the best
            // [`MAX_EXACT_REFITS`] of the top and supported candidates are refitted.
            let cap = if model.run_counts().is_some() {
                MAX_EXACT_REFITS
            } else {
                usize::MAX
            };
            let mut refits = 0;
            for i in 0..ranking.len() {
                // The top candidate, the next one when every one above it was refitted and
                // found nothing, and every supported one.
                let top = ranking[..i].iter().all(|d| d.note.is_some());
                if !top && !ranking[i].supported {
                    continue;
                }
                if refits == cap {
                    break;
                }
                refits += 1;
                let c = &mut ranking[i];
                let cand = *tried.iter().find(|e| e.name == c.name).expect("tried");
                let start: Vec<f64> = c.params.iter().map(|p| p.value).collect();
                let null_start = null_start(cand);
                let before = runs_made();
                let vcache = BaseCache::new();
                let dem_cx;
                let (cx, stack) = if cand.is_dem() {
                    dem_cx = Ctx {
                        model: variant_of(&cand.name).expect("a variant per DEM candidate"),
                        vars: &vars,
                        cache: &vcache,
                        points: &points,
                        groups: &groups,
                        rels: &rels,
                        lm,
                    };
                    (&dem_cx, effects.clone())
                } else {
                    let mut stack = effects.clone();
                    stack.push(cand);
                    (&ctx, stack)
                };
                let mut f = cx.fit(&stack, &start, None)?;
                // Warm-started at the surrogate's optimum, the exact fit can end on a ridge
                // worse than the base fit (a strength of 2.4 with the rate effect at its null:
                // χ² 105.7 against the base's 59.7, the stop-30 study run). The candidate
                // contains the base model, so it must do at least as well: refit from the
                // base fit with the effect at its null and keep the better.
                if f.out.chi2 > base.out.chi2 * (1.0 + 1e-9) && null_start != start {
                    let g = cx.fit(&stack, &null_start, None)?;
                    if g.out.chi2 < f.out.chi2 {
                        f = g;
                    }
                }
                if let Some(r) = c.runs.as_mut() {
                    *r += runs_made() - before;
                }
                let dof = n_fit.saturating_sub(k_free + c.k);
                let phi = (f.out.chi2 / dof.max(1) as f64).max(1.0);
                c.chi2 = f.out.chi2;
                c.chi2_dof = f.out.chi2 / dof.max(1) as f64;
                c.delta_aic = f.out.chi2 - base.out.chi2 + 2.0 * c.k as f64;
                c.delta_bic = f.out.chi2 - base.out.chi2 + c.k as f64 * (n_fit as f64).ln();
                c.lrt = (base.out.chi2 - f.out.chi2).max(0.0) / phi;
                c.lrt_p = chi2_sf(c.lrt, c.k as f64);
                c.converged = f.out.converged;
                c.exact = true;
                c.dof = dof;
                if f.out.chi2 >= base.out.chi2 * (1.0 - 1e-9) {
                    c.note = Some(format!(
                        "the exact refit found no improvement on the base model (χ² {:.2} \
                         against {:.2}): its CV is the surrogate's, which the simulation does \
                         not bear out; ranked after the candidates that improve",
                        f.out.chi2, base.out.chi2
                    ));
                }
                c.params = param_results(&f, &stack);
                if cand.is_dem() {
                    for p in c.params.iter_mut().skip(nm).take(cand.params.len()) {
                        p.owner = cand.name.clone();
                    }
                }
            }
            let adj = holm(&ranking.iter().map(|c| c.lrt_p).collect::<Vec<_>>());
            for (c, a) in ranking.iter_mut().zip(adj) {
                c.lrt_p_holm = a;
                c.supported = c.converged && a < opts.alpha && c.cv < base_cv && c.note.is_none();
            }
            // A refit that found nothing goes after the others (stable: the CV order stays).
            ranking.sort_by_key(|c| c.note.is_some());
        }
        // A simulation answers a parameter change with a new pattern of breaking bonds on each
        // packing, so a fit can tune a parameter to its own packings' scatter (the null set of
        // the hidden-effect bench: a 5× bond stiffness "supported"). A supported candidate is
        // therefore run again on held-out packings, base and candidate each at its fitted
        // parameters, and stays supported only when the improvement holds there (Holm over
        // the candidates tested). The held-out points' σ: the measured σ plus the scatter of
        // the held-out mean, estimated on all the model's packings (its own and the held-out
        // ones: twice the dof of its own two seeds, which were close by chance in that null
        // set).
        if ranking.iter().any(|c| c.supported) {
            if let Some(h) = model.on_held_out_packings() {
                let before = runs_made();
                let mut held_points = points.clone();
                let held_groups = rate_groups(
                    &mut held_points,
                    h.held.rate_trials(&base.theta[..nm])?.as_deref(),
                    &data.cond_index,
                    no,
                );
                if let Some(var) = h.pooled.prediction_variance(&base.theta[..nm])? {
                    let scale = h.pooled_count as f64 / h.held_count as f64;
                    add_model_scatter(
                        &mut held_points,
                        &measured_sigma,
                        &var,
                        scale,
                        &data.cond_index,
                        no,
                    );
                }
                let hb_cache = BaseCache::new();
                let hb = Ctx {
                    model: h.held.as_ref(),
                    vars: &vars,
                    cache: &hb_cache,
                    points: &held_points,
                    groups: &held_groups,
                    rels: &rels,
                    lm,
                };
                let chi2_base = hb.chi2_at(&effects, &base.theta)?;
                let mut base_runs = runs_made() - before;
                let mut tested = Vec::new();
                for (i, c) in ranking.iter_mut().enumerate().filter(|(_, c)| c.supported) {
                    let before = runs_made();
                    let cand = *tried.iter().find(|e| e.name == c.name).expect("tried");
                    let theta: Vec<f64> = c.params.iter().map(|p| p.value).collect();
                    let chi2 = if cand.is_dem() {
                        let v = variant_of(&cand.name)
                            .expect("a variant per DEM candidate")
                            .on_held_out_packings()
                            .expect("a variant of a simulation");
                        let vc = BaseCache::new();
                        Ctx {
                            model: v.held.as_ref(),
                            cache: &vc,
                            ..hb
                        }
                        .chi2_at(&effects, &theta)?
                    } else {
                        let mut stack = effects.clone();
                        stack.push(cand);
                        hb.chi2_at(&stack, &theta)?
                    };
                    let phi = c.chi2_dof.max(1.0);
                    let lrt = (chi2_base - chi2).max(0.0) / phi;
                    let runs = runs_made() - before + std::mem::take(&mut base_runs);
                    if let Some(r) = c.runs.as_mut() {
                        *r += runs;
                    }
                    c.held_out = Some(HeldOut {
                        packings: h.label.clone(),
                        chi2_base,
                        chi2,
                        lrt,
                        p: chi2_sf(lrt, c.k as f64),
                        p_holm: f64::NAN,
                        runs,
                    });
                    tested.push(i);
                }
                let ps: Vec<f64> = tested
                    .iter()
                    .map(|&i| ranking[i].held_out.as_ref().expect("tested").p)
                    .collect();
                for (&i, a) in tested.iter().zip(holm(&ps)) {
                    let c = &mut ranking[i];
                    c.held_out.as_mut().expect("tested").p_holm = a;
                    c.supported = a < opts.alpha;
                }
            }
        }
        let strategy = if linear && model.run_counts().is_some() {
            format!("linearised model (a forward difference of {} per parameter) for the search and the cross-validation; the best {MAX_EXACT_REFITS} of the top and supported candidates refitted exactly with the simulation", lm.fd_step)
        } else if linear {
            "linearised model for the search and the cross-validation; top and supported candidates refitted exactly".into()
        } else {
            "exact model for every fit".into()
        };
        let suggestion = if ranking.iter().any(|c| c.supported) {
            None
        } else {
            suggest_effect(&covariates, &tried, opts.alpha, &vars, &usable)
        };
        let not_told_apart = rivals(&ranking);
        let (probes, probe_notes) = match &opts.probe {
            Some(p) if !not_told_apart.is_empty() => probe_rivals(&ProbeCtx {
                probe: p,
                spec,
                dem_in: &dem_in,
                effects: &effects,
                tried: &tried,
                ranking: &ranking,
                rivals: &not_told_apart,
                obs: &obs,
                noise: &noise,
            })?,
            Some(_) => (
                Vec::new(),
                vec!["--probe: no candidates to tell apart, nothing predicted".into()],
            ),
            None => (Vec::new(), Vec::new()),
        };
        Some(CandidateSummary {
            not_told_apart,
            probes,
            probe_notes,
            folds: opts.folds,
            alpha: opts.alpha,
            base_cv,
            ranking,
            skipped,
            untestable,
            suggestion,
            strategy,
        })
    } else {
        None
    };

    // The plots' points, made after the search (and without the model cache) so they do not
    // add to its memory.
    let model_evaluations = (cache.evaluations(), cache.hits());
    drop(cache);
    let residual_points = covariates
        .iter()
        .take(3)
        .map(|v| {
            let vi = vars.index(&v.variable).expect("ranked variable");
            let pts = points
                .iter()
                .zip(&resid)
                .map(|(p, &r)| (p.obs(), vars.get(vi, p.row()), r))
                .filter(|(_, x, _)| x.is_finite())
                .collect();
            (v.variable.clone(), pts, v.per_observable.clone())
        })
        .collect();

    let unmeasured = model.unmatched();
    let report = Report {
        measured: data
            .path
            .as_ref()
            .map(|p| p.display().to_string())
            .unwrap_or_else(|| "(table)".into()),
        model: spec.label.clone(),
        model_kind: model.name().into(),
        effects: with.clone(),
        data: DataSummary {
            rows_in_table: data.n_table_rows,
            rows_used: usable.iter().filter(|&&u| u).count(),
            failed_rows: data.failed_rows,
            n_excluded: excluded.len(),
            excluded: excluded.iter().take(50).cloned().collect(),
            conditions: data.conditions.clone(),
            n_conditions: used_conditions,
            single_replicate_conditions: single,
            covariates: data.covariates.clone(),
            observables: obs.clone(),
            reported_not_fitted: not_fitted.iter().map(|s| s.to_string()).collect(),
            unmeasured_predictions: unmeasured,
            filtered_out: Vec::new(),
        },
        noise,
        fit: FitSummary {
            method: "bounded weighted least squares (Levenberg–Marquardt)".into(),
            converged: base.out.converged,
            message: base.out.message.clone(),
            iterations: base.out.iterations,
            params: param_results(&base, &effects),
        },
        error: ErrorSummary {
            overall,
            per_observable,
            per_condition,
        },
        worst,
        covariates,
        candidates,
        model_evaluations,
        model_notes: model.notes().into_iter().chain(extra_notes).collect(),
        warnings,
        plots: Vec::new(),
        relations: opts
            .relations
            .iter()
            .zip(&rels)
            .map(|(spec, r)| {
                let no = model.observables().len();
                let (a, b) = (pred[r.rows.0 * no + r.out], pred[r.rows.1 * no + r.out]);
                let res = r.residual(&pred, no);
                let (left, right) = if spec.relation == ">" { (a, b) } else { (b, a) };
                RelationResult {
                    observable: spec.observable.clone(),
                    left: spec.left.clone(),
                    relation: spec.relation.clone(),
                    right: spec.right.clone(),
                    predicted: (left, right),
                    holds: res == 0.0,
                    chi2: res * res,
                    provenance: spec.provenance.clone(),
                }
            })
            .collect(),
    };
    Ok(Run {
        report,
        residual_points,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The beta-binomial likelihood E[p^k (1 − p)^(n−k)] under Beta(a, b), by quadrature:
    /// p = sin²θ removes Jeffreys' singularities at the ends (the density's p^(a−1) with
    /// a = ½), Simpson's rule on 20,000 intervals of θ ∈ [0, π/2].
    fn by_quadrature(k: f64, n: f64, a: f64, b: f64) -> f64 {
        let f = |t: f64| {
            let (s, c) = (t.sin(), t.cos());
            let p = s * s;
            // p^(a−1)(1−p)^(b−1) dp = 2 s^(2a−1) c^(2b−1) dθ
            let w = 2.0 * s.powf(2.0 * a - 1.0) * c.powf(2.0 * b - 1.0);
            (w * p.powf(k) * (1.0 - p).powf(n - k), w)
        };
        let m = 20_000;
        let h = std::f64::consts::FRAC_PI_2 / m as f64;
        let (mut num, mut den) = (0.0, 0.0);
        for i in 0..=m {
            let wt = if i == 0 || i == m {
                1.0
            } else if i % 2 == 1 {
                4.0
            } else {
                2.0
            };
            let (x, y) = f(i as f64 * h);
            num += wt * x;
            den += wt * y;
        }
        num / den
    }

    fn flag(row: u32, y: f64) -> Point {
        Point {
            y,
            sigma: 0.5,
            row,
            out: 0,
            obs: 0,
            fold: 0,
            fit: true,
            binom: true,
            group: NO_GROUP,
        }
    }

    /// The study's H1 case against the small-stalk DEM: 12 of 50 cuts flagged where the
    /// model's 12 faces show none. The binomial likelihood of a rate 0 is clamped (a deviance
    /// of 41 a flagged row); the beta-binomial one is finite and is the quadrature's.
    #[test]
    fn flags_against_a_simulated_rate_of_zero_have_the_beta_binomial_deviance() {
        let mut points: Vec<Point> = (0..50).map(|r| flag(r, f64::from(r < 12))).collect();
        let trials = vec![12.0; 50];
        let groups = rate_groups(&mut points, Some(&trials), &[0; 50], 1);
        assert_eq!(groups.len(), 1);
        assert_eq!((groups[0].k, groups[0].n), (12.0, 50.0));
        let d: f64 = points.iter().map(|p| p.resid(0.0, &groups).powi(2)).sum();
        let want = -2.0 * by_quadrature(12.0, 50.0, 0.5, 12.5).ln();
        assert!((d - want).abs() < 1e-6 * want, "{d} vs {want}");
        // A flagged row has a positive residual, an unflagged one a negative.
        assert!(points[0].resid(0.0, &groups) > 0.0 && points[40].resid(0.0, &groups) < 0.0);
        // The binomial deviance of the same rows, clamped: 12 × 41.4.
        let clamped: f64 = points.iter().map(|p| p.resid(0.0, &[]).powi(2)).sum();
        assert!(
            clamped > 490.0 && d < clamped / 5.0,
            "clamped {clamped}, beta-binomial {d}"
        );
        // A rate between: the quadrature again, at m = 0.25 of 40 faces.
        let trials = vec![40.0; 50];
        let groups = rate_groups(&mut points, Some(&trials), &[0; 50], 1);
        let d: f64 = points.iter().map(|p| p.resid(0.25, &groups).powi(2)).sum();
        let want = -2.0 * by_quadrature(12.0, 50.0, 10.5, 30.5).ln();
        assert!((d - want).abs() < 1e-6 * want, "{d} vs {want}");
    }

    /// As the model's outcomes grow, the beta-binomial deviance tends to the binomial one,
    /// −2 [k ln m + (n − k) ln(1 − m)]; two conditions make two groups; an exact rate (no
    /// trials, or a non-flag) makes none.
    #[test]
    fn many_simulated_outcomes_give_the_binomial_deviance_and_groups_follow_conditions() {
        let mut points: Vec<Point> = (0..20).map(|r| flag(r, f64::from(r % 4 == 0))).collect();
        let cond: Vec<usize> = (0..20).map(|r| r / 10).collect();
        let groups = rate_groups(&mut points, Some(&[1e7; 20]), &cond, 1);
        assert_eq!(groups.len(), 2);
        let (k, n) = (groups[0].k, groups[0].n);
        assert_eq!((k, n), (3.0, 10.0), "rows 0, 4, 8 of the first condition");
        let m: f64 = 0.3;
        let binomial = -2.0 * (k * m.ln() + (n - k) * (1.0 - m).ln());
        assert!((groups[0].deviance(m) - binomial).abs() < 1e-4 * binomial);
        assert!(rate_groups(&mut points, None, &cond, 1).is_empty());
        assert!(points.iter().all(|p| p.group == NO_GROUP));
        points[0].binom = false;
        let groups = rate_groups(&mut points, Some(&[5.0; 20]), &cond, 1);
        assert_eq!(
            groups[0].n, 9.0,
            "the non-flag is not in its condition's group"
        );
    }
}
