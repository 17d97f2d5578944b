//! The workbench's result: every figure (serialised as `--json`), and the terminal report.

use super::diagnose::VariableRank;
use super::noise::ObsNoise;
use crate::table::fmt_f64;
use serde::Serialize;
use std::fmt::Write;

/// A fitted (or fixed) parameter.
#[derive(Debug, Clone, Serialize)]
pub struct ParamResult {
    /// Name.
    pub name: String,
    /// `model` or the effect's name.
    pub owner: String,
    /// Value.
    pub value: f64,
    /// Standard error (NaN: fixed, or not identifiable).
    pub se: f64,
    /// Lower bound.
    pub lo: f64,
    /// Upper bound.
    pub hi: f64,
    /// Unit.
    pub unit: String,
    /// Whether it was fitted.
    pub free: bool,
    /// Why the data do not pin it down, if they do not.
    pub flag: Option<String>,
}

/// The fit of the model's (and its effects') free parameters.
#[derive(Debug, Clone, Serialize)]
pub struct FitSummary {
    /// Method.
    pub method: String,
    /// Whether it converged.
    pub converged: bool,
    /// Why it stopped.
    pub message: String,
    /// Iterations.
    pub iterations: usize,
    /// Parameters.
    pub params: Vec<ParamResult>,
}

/// Error figures over a set of points.
#[derive(Debug, Clone, Serialize)]
pub struct ErrorStats {
    /// Points (row × observable).
    pub n: usize,
    /// χ² = Σ ((y − ŷ)/σ)².
    pub chi2: f64,
    /// Degrees of freedom (n − free parameters).
    pub dof: usize,
    /// χ²/dof (1 = at the noise level).
    pub chi2_dof: f64,
    /// RMS of (y − ŷ)/y.
    pub rel_rmse: f64,
    /// AIC = χ² + 2k (σ known, constants dropped).
    pub aic: f64,
    /// BIC = χ² + k·ln n.
    pub bic: f64,
}

/// Error per observable.
#[derive(Debug, Clone, Serialize)]
pub struct ObsError {
    /// Observable.
    pub observable: String,
    /// Points.
    pub n: usize,
    /// χ²/n.
    pub chi2_n: f64,
    /// Weighted RMSE √(Σ w e² / Σ w), w = 1/σ², in the observable's unit.
    pub wrmse: f64,
    /// RMS relative error.
    pub rel_rmse: f64,
    /// Mean relative residual (y − ŷ)/y (sign: + = model too low).
    pub bias_rel: f64,
}

/// Error per condition.
#[derive(Debug, Clone, Serialize)]
pub struct CondError {
    /// Condition label.
    pub condition: String,
    /// Points.
    pub n: usize,
    /// χ²/n.
    pub chi2_n: f64,
    /// RMS relative error.
    pub rel_rmse: f64,
}

/// Aggregated replicates of one condition and observable, against the prediction.
#[derive(Debug, Clone, Serialize)]
pub struct CondObs {
    /// Condition label.
    pub condition: String,
    /// Observable.
    pub observable: String,
    /// Replicates.
    pub n: usize,
    /// Mean measured.
    pub mean: f64,
    /// SD of the replicates (NaN for one replicate).
    pub sd: f64,
    /// Standard error of the mean: SD/√n, or for one replicate the noise estimate.
    pub se: f64,
    /// Whether `se` was assumed (one replicate).
    pub se_assumed: bool,
    /// Mean predicted.
    pub predicted: f64,
    /// Standardised mean residual Σ r/√n (r = (y − ŷ)/σ).
    pub z: f64,
}

/// The error block.
#[derive(Debug, Clone, Serialize)]
pub struct ErrorSummary {
    /// Overall.
    pub overall: ErrorStats,
    /// Per observable.
    pub per_observable: Vec<ObsError>,
    /// Per condition.
    pub per_condition: Vec<CondError>,
}

/// A candidate effect, fitted with the model.
#[derive(Debug, Clone, Serialize)]
pub struct Candidate {
    /// Effect name.
    pub name: String,
    /// Physical description.
    pub description: String,
    /// `built-in` or its file.
    pub source: String,
    /// Its free parameters.
    pub k: usize,
    /// χ² with it.
    pub chi2: f64,
    /// χ²/dof with it.
    pub chi2_dof: f64,
    /// AIC(with) − AIC(base).
    pub delta_aic: f64,
    /// BIC(with) − BIC(base).
    pub delta_bic: f64,
    /// Likelihood-ratio statistic (χ²(base) − χ²(with))/φ, φ = max(1, χ²/dof with the
    /// candidate) (quasi-likelihood scaling for a model that is still far from the data).
    pub lrt: f64,
    /// Its p-value (χ² with k dof).
    pub lrt_p: f64,
    /// Holm-adjusted over the candidates.
    pub lrt_p_holm: f64,
    /// K-fold cross-validated mean squared standardised residual.
    pub cv: f64,
    /// Whether the fit converged.
    pub converged: bool,
    /// LRT (Holm) below the level and CV better than the base.
    pub supported: bool,
    /// Its parameters (and the model's), as fitted.
    pub params: Vec<ParamResult>,
    /// Simulation runs its search and refit made (a DEM effect); None for an effect on the
    /// outputs, which costs no run.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub runs: Option<usize>,
    /// A simulation's candidate that passed the test on the model's own packings, tested
    /// again on held-out ones; `supported` needs both.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub held_out: Option<HeldOut>,
    /// Set when the exact refit (a simulation's candidate, searched on a surrogate) found no
    /// improvement on the base model: its CV is the surrogate's, and it is ranked after the
    /// candidates that improve.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub note: Option<String>,
    /// Whether χ² and the parameters are the model's own fit (false: a linearised surrogate's,
    /// the candidate not refitted with the simulation).
    pub exact: bool,
    /// Degrees of freedom of its fit.
    pub dof: usize,
}

/// A supported candidate the data do not tell apart from the first one.
#[derive(Debug, Clone, Serialize)]
pub struct Rival {
    /// Effect name.
    pub name: String,
    /// Why it is not ruled out.
    pub why: String,
}

/// The supported candidates of `ranking` (best first) that the data do not tell apart from
/// the first supported one. Nothing in the measurements then says which one is missing, so the
/// report must not name one alone. A supported candidate is a rival when
/// - its AIC is within [`AIC_APART`] of the first's (ΔAIC < 4: an Akaike weight at least
///   e⁻² ≈ 1/7.4 of the first's; it may even fit better, the ranking being by CV), or
/// - its fit is a linearised surrogate's only (not refitted with the simulation) and its χ²
///   lies within the noise (below the 99th percentile of χ² on its dof): the surrogate's χ²
///   is an estimate, so a candidate that already explains the data on it is not ruled out.
pub fn rivals(ranking: &[Candidate]) -> Vec<Rival> {
    let Some(first) = ranking.iter().find(|c| c.supported) else {
        return Vec::new();
    };
    ranking
        .iter()
        .filter(|c| c.supported && c.name != first.name)
        .filter_map(|c| {
            let d = c.delta_aic - first.delta_aic;
            let p = super::stats::chi2_sf(c.chi2, c.dof.max(1) as f64);
            let fits = format!("χ²/dof {} against {}", num(c.chi2_dof), num(first.chi2_dof));
            let why = if d < 0.0 {
                format!(
                    "fits better than the first (AIC {:.2} lower, {fits}): the CV and the AIC \
                     disagree on which comes first",
                    -d
                )
            } else if d < AIC_APART {
                format!(
                    "AIC only {d:.2} above the first's ({AIC_APART} would tell them apart; {fits})"
                )
            } else if !c.exact && p >= 0.01 {
                format!(
                    "fitted on the linearised model only (not refitted with the simulation), and \
                     that fit is already within the noise (χ² {} on {} dof, p = {})",
                    num(c.chi2),
                    c.dof,
                    pval(p)
                )
            } else {
                return None;
            };
            Some(Rival {
                name: c.name.clone(),
                why,
            })
        })
        .collect()
}

/// The probes' lines: per rival its three most telling conditions and observables.
fn write_probes(w: &mut String, probes: &[Probe], rivals: &[Rival]) {
    let _ = writeln!(
        w,
        "  where a measurement would tell them apart (--probe; SD of one measurement from the \
         noise model, the predictions' ± from the seeds):"
    );
    for r in rivals {
        let mine: Vec<&Probe> = probes.iter().filter(|p| p.rival == r.name).collect();
        if mine.is_empty() {
            let _ = writeln!(
                w,
                "    {}: no probe row predicts an observable for both",
                r.name
            );
            continue;
        }
        for p in mine.iter().take(3) {
            let noise = match p.noise_sd {
                Some(s) => format!("one measurement ±{}", num(s)),
                None => "not measured: the seeds' scatter only".into(),
            };
            let need = match (p.noise_sd, p.replicates_for_3sd) {
                (Some(_), Some(n)) => format!("; {n} measurement(s) for 3 SD"),
                (Some(_), None) => {
                    "; the seeds' scatter alone keeps them within 3 SD: more seeds".into()
                }
                (None, _) => String::new(),
            };
            let _ = writeln!(
                w,
                "    {} vs {}: {} {}: {} ± {} vs {} ± {} ({noise}): {} SD apart{need}",
                p.first,
                p.rival,
                p.condition,
                p.observable,
                num(p.first_value),
                num(p.first_sd),
                num(p.rival_value),
                num(p.rival_sd),
                num(p.z)
            );
        }
    }
}

/// The AIC difference below which two candidates are not told apart.
pub const AIC_APART: f64 = 4.0;

/// A candidate's improvement on packings the fits did not use: the base and the candidate,
/// each at its fitted parameters, run on other seeds.
#[derive(Debug, Clone, Serialize)]
pub struct HeldOut {
    /// Which packings (`packing seeds 1001, 1002`).
    pub packings: String,
    /// χ² of the base model there.
    pub chi2_base: f64,
    /// χ² with the candidate there.
    pub chi2: f64,
    /// (χ²(base) − χ²(with))/φ, the LRT's φ.
    pub lrt: f64,
    /// Its p-value (χ² with k dof).
    pub p: f64,
    /// Holm-adjusted over the candidates tested on held-out packings; the improvement is
    /// confirmed when below the level.
    pub p_holm: f64,
    /// Runs it cost.
    pub runs: usize,
}

/// The candidate search.
#[derive(Debug, Clone, Serialize)]
pub struct CandidateSummary {
    /// Folds of the cross-validation.
    pub folds: usize,
    /// Level of the likelihood-ratio test (after Holm).
    pub alpha: f64,
    /// Cross-validated error of the model as it is.
    pub base_cv: f64,
    /// Ranked by cross-validated error (best first).
    pub ranking: Vec<Candidate>,
    /// Candidates not tried, and why.
    pub skipped: Vec<(String, String)>,
    /// Candidates that cannot be tested on these rows (their variable is constant), and why.
    pub untestable: Vec<(String, String)>,
    /// With no candidate supported: the effect to write on a variable that explains much of
    /// the residuals and that no candidate uses.
    pub suggestion: Option<Suggestion>,
    /// How the candidates were fitted (exact or on a linearised model).
    pub strategy: String,
    /// Supported candidates the data do not tell apart from the first supported one
    /// ([`rivals`]); empty when it stands out.
    pub not_told_apart: Vec<Rival>,
    /// With `--probe`: the probe rows' predictions of the first and each rival, per rival the
    /// most telling first ([`Probe`]).
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub probes: Vec<Probe>,
    /// What the probe did not predict, and the runs it made.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub probe_notes: Vec<String>,
}

/// A condition the measurements do not have (`validate --probe FILE`) where the first
/// supported candidate and a rival, each at its fit, predict an observable differently: how
/// many SD apart one measurement there would put them, and how many measurements would put
/// them 3 SD apart.
#[derive(Debug, Clone, Serialize)]
pub struct Probe {
    /// The first supported candidate.
    pub first: String,
    /// The rival.
    pub rival: String,
    /// The probe row's condition (`test=tension_pith`).
    pub condition: String,
    /// The observable.
    pub observable: String,
    /// The first's prediction.
    pub first_value: f64,
    /// Its SD from the model's own scatter (a simulation's seeds; 0 for an exact model).
    pub first_sd: f64,
    /// The rival's prediction.
    pub rival_value: f64,
    /// Its SD from the model's own scatter.
    pub rival_sd: f64,
    /// SD of one measurement there: the observable's noise model at the first's prediction;
    /// None when the observable is not measured (then `z` is the simulations' scatter only).
    pub noise_sd: Option<f64>,
    /// |first − rival| / √(noise_sd² + first_sd² + rival_sd²).
    pub z: f64,
    /// Measurements there that put the two 3 SD apart (their mean's SD noise_sd/√n); None
    /// when the noise is unknown or the predictions' own scatter alone keeps them closer
    /// (more seeds needed).
    pub replicates_for_3sd: Option<usize>,
}

/// An effect the user should write: the variable, the share of residual variance it explains,
/// and an effects-file template.
#[derive(Debug, Clone, Serialize)]
pub struct Suggestion {
    /// The variable.
    pub variable: String,
    /// Share of the residual variance it explains (fraction).
    pub explained: f64,
    /// `[effect.NAME]` text to paste into an effects file.
    pub template: String,
}

/// What went into the run.
#[derive(Debug, Clone, Serialize)]
pub struct DataSummary {
    /// Rows in the table.
    pub rows_in_table: usize,
    /// Rows used in the fit.
    pub rows_used: usize,
    /// Rows with `status = failed`, excluded.
    pub failed_rows: usize,
    /// Rows excluded for another reason (count).
    pub n_excluded: usize,
    /// The first excluded rows: (file line, reason).
    pub excluded: Vec<(usize, String)>,
    /// Condition columns.
    pub conditions: Vec<String>,
    /// Distinct conditions used.
    pub n_conditions: usize,
    /// Conditions with a single replicate.
    pub single_replicate_conditions: usize,
    /// Covariates.
    pub covariates: Vec<String>,
    /// Observables compared.
    pub observables: Vec<String>,
    /// Observables compared but not fitted (derived from fitted ones, e.g. the resultant).
    pub reported_not_fitted: Vec<String>,
    /// Predicted conditions without measurements (table models).
    pub unmeasured_predictions: Vec<String>,
    /// Row filters applied before the run (`--where`) and the rows each left out.
    pub filtered_out: Vec<(String, usize)>,
}

/// Everything a run found.
#[derive(Debug, Clone, Serialize)]
pub struct Report {
    /// Measurements file.
    pub measured: String,
    /// Model label.
    pub model: String,
    /// Model kind (`analytic`, `table`).
    pub model_kind: String,
    /// Effects in the model.
    pub effects: Vec<String>,
    /// Data.
    pub data: DataSummary,
    /// Noise per observable.
    pub noise: Vec<ObsNoise>,
    /// Fit.
    pub fit: FitSummary,
    /// Error.
    pub error: ErrorSummary,
    /// Conditions × observables, ranked by |z| (where it fails).
    pub worst: Vec<CondObs>,
    /// Residuals against variables, ranked.
    pub covariates: Vec<VariableRank>,
    /// Candidate effects (None when the search was turned off).
    pub candidates: Option<CandidateSummary>,
    /// Model evaluations (cache misses) and cache hits.
    pub model_evaluations: (usize, usize),
    /// What the model decided on these rows (the branch of Eq. 5, caps, defaults assumed).
    pub model_notes: Vec<String>,
    /// Warnings.
    pub warnings: Vec<String>,
    /// Plot files written.
    pub plots: Vec<String>,
    /// The inequality observations (`--relations`), as the fitted model meets them.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub relations: Vec<RelationResult>,
}

/// An inequality observation ("the conventional tool's radial force is higher") as the fitted
/// model meets it.
#[derive(Debug, Clone, Serialize)]
pub struct RelationResult {
    /// The observable.
    pub observable: String,
    /// The left condition (`col=value ...`).
    pub left: String,
    /// `>` or `<`.
    pub relation: String,
    /// The right condition.
    pub right: String,
    /// Predicted left and right values at the fit.
    pub predicted: (f64, f64),
    /// Whether the prediction satisfies it.
    pub holds: bool,
    /// Its χ² term: 0 when it holds, else (violation/σ)², σ the observable's median σ.
    pub chi2: f64,
    /// Where it comes from.
    pub provenance: String,
}

/// A number for the terminal: 4 significant digits, no NaN.
pub fn num(v: f64) -> String {
    if !v.is_finite() {
        return "—".into();
    }
    let a = v.abs();
    if a != 0.0 && !(1e-3..1e5).contains(&a) {
        format!("{v:.3e}")
    } else {
        let digits = if a == 0.0 {
            0
        } else {
            (3 - a.log10().floor() as i32).max(0) as usize
        };
        format!("{v:.digits$}")
    }
}

/// A p-value for the terminal.
pub fn pval(p: f64) -> String {
    if !p.is_finite() {
        "—".into()
    } else if p < 1e-300 {
        "<1e-300".into()
    } else if p < 1e-3 {
        format!("{p:.1e}")
    } else {
        format!("{p:.3}")
    }
}

fn param_line(p: &ParamResult) -> String {
    let se = if p.free && p.se.is_finite() {
        format!("± {}", num(p.se))
    } else if p.free {
        "± —".into()
    } else {
        "(fixed)".into()
    };
    let flag = p
        .flag
        .as_ref()
        .map(|f| format!("  ! {f}"))
        .unwrap_or_default();
    format!(
        "  {:<22} {:>12} {:<14} {:<14} [{}]{flag}",
        p.name,
        num(p.value),
        se,
        p.unit,
        p.owner
    )
}

impl Report {
    /// The terminal report.
    pub fn text(&self) -> String {
        let mut s = String::new();
        let w = &mut s;
        let effects = if self.effects.is_empty() {
            String::new()
        } else {
            format!(" + {}", self.effects.join(" + "))
        };
        let _ = writeln!(
            w,
            "cutface validate: model {}{effects} vs {}",
            self.model, self.measured
        );
        let d = &self.data;
        let _ = writeln!(
            w,
            "data: {} rows used of {} ({} failed excluded, {} excluded otherwise), {} conditions ({}), observables {}",
            d.rows_used,
            d.rows_in_table,
            d.failed_rows,
            d.n_excluded,
            d.n_conditions,
            d.conditions.join(", "),
            d.observables.join(", ")
        );
        for (f, n) in &d.filtered_out {
            let _ = writeln!(w, "  --where `{f}`: {n} row(s) left out before the run");
        }
        if !d.reported_not_fitted.is_empty() {
            let _ = writeln!(
                w,
                "  {} derived from the fitted components: reported, not fitted (choose with --observable)",
                d.reported_not_fitted.join(", ")
            );
        }
        for (line, why) in d.excluded.iter().take(5) {
            let _ = writeln!(w, "  excluded line {line}: {why}");
        }
        if d.n_excluded > 5 {
            let _ = writeln!(
                w,
                "  ... and {} more excluded rows (see --json)",
                d.n_excluded - 5
            );
        }
        if d.single_replicate_conditions > 0 {
            let _ = writeln!(
                w,
                "  {} condition(s) have one replicate: their SE is assumed equal to the noise estimate",
                d.single_replicate_conditions
            );
        }
        if !d.unmeasured_predictions.is_empty() {
            let _ = writeln!(
                w,
                "  {} predicted condition(s) have no measurement: {}",
                d.unmeasured_predictions.len(),
                d.unmeasured_predictions
                    .iter()
                    .take(3)
                    .cloned()
                    .collect::<Vec<_>>()
                    .join("; ")
            );
        }
        for x in &self.model_notes {
            let _ = writeln!(w, "model: {x}");
        }
        let _ = writeln!(w, "noise:");
        for n in &self.noise {
            let level = if n.relative {
                format!("{:.2} %", 100.0 * n.scale)
            } else if n.scale.is_finite() {
                num(n.scale)
            } else {
                "per row".into()
            };
            let dof = if n.dof > 0 {
                format!(", {} dof", n.dof)
            } else {
                String::new()
            };
            let _ = writeln!(w, "  {:<20} {level} ({}{dof})", n.observable, n.method);
        }
        let f = &self.fit;
        let _ = writeln!(
            w,
            "\nfit: {}, {} iterations, {} ({}); {} model evaluations, {} cached",
            f.method,
            f.iterations,
            if f.converged {
                "converged"
            } else {
                "DID NOT CONVERGE"
            },
            f.message,
            self.model_evaluations.0,
            self.model_evaluations.1
        );
        for p in &f.params {
            let _ = writeln!(w, "{}", param_line(p));
        }
        let e = &self.error.overall;
        let _ = writeln!(
            w,
            "\nmisfit: χ²/dof = {} (χ² = {}, dof = {}), relative error {} %, AIC {}, BIC {}",
            num(e.chi2_dof),
            num(e.chi2),
            e.dof,
            num(100.0 * e.rel_rmse),
            num(e.aic),
            num(e.bic)
        );
        for o in &self.error.per_observable {
            let _ = writeln!(
                w,
                "  {:<20} wRMSE {:>9}  rel {:>6} %  bias {:>+7} %  χ²/n {:>8}  (n = {})",
                o.observable,
                num(o.wrmse),
                num(100.0 * o.rel_rmse),
                num(100.0 * o.bias_rel),
                num(o.chi2_n),
                o.n
            );
        }
        let _ = writeln!(
            w,
            "\nwhere it fails (conditions × observables by |standardised mean residual|):"
        );
        for c in self.worst.iter().take(8) {
            let se = if c.se_assumed { " (SE assumed)" } else { "" };
            let _ = writeln!(
                w,
                "  z = {:>+8}  {:<20} {}: measured {} ± {} (n = {}){se}, predicted {}",
                num(c.z),
                c.observable,
                c.condition,
                num(c.mean),
                num(c.se),
                c.n,
                num(c.predicted)
            );
        }
        let _ = writeln!(w, "worst conditions overall (χ²/n over their observables):");
        for c in self.error.per_condition.iter().take(3) {
            let _ = writeln!(
                w,
                "  χ²/n = {:>8}  rel {:>6} %  {}",
                num(c.chi2_n),
                num(100.0 * c.rel_rmse),
                c.condition
            );
        }
        let _ = writeln!(
            w,
            "\nresiduals follow (share of residual variance explained; Holm-adjusted p):"
        );
        for (i, v) in self.covariates.iter().take(8).enumerate() {
            let r = &v.strongest;
            let alias = if v.aliases.is_empty() {
                String::new()
            } else {
                format!(" (= {})", v.aliases.join(", "))
            };
            let used = if v.used_by_model {
                " [used by model]"
            } else {
                ""
            };
            let eff = if v.effects.is_empty() {
                String::new()
            } else {
                format!("  effects: {}", v.effects.join(", "))
            };
            let _ = writeln!(
                w,
                "  {:>2}. {}{alias}{used}: {} % ({}, {}), ρ = {}, p = {}{eff}",
                i + 1,
                v.variable,
                num(100.0 * r.explained.max(0.0)),
                r.best,
                r.observable,
                num(r.spearman_rho),
                pval(r.p_holm)
            );
        }
        if !self.relations.is_empty() {
            let _ = writeln!(
                w,
                "\ninequality observations (a hinge term in χ²: 0 when it holds):"
            );
            for r in &self.relations {
                let _ = writeln!(
                    w,
                    "  {} {} {} {} {}: predicted {} vs {}, χ² {}",
                    if r.holds { "holds   " } else { "VIOLATED" },
                    r.observable,
                    r.left,
                    r.relation,
                    r.right,
                    num(r.predicted.0),
                    num(r.predicted.1),
                    num(r.chi2)
                );
            }
        }
        if let Some(c) = &self.candidates {
            let _ = writeln!(
                w,
                "\ncandidate effects (each fitted with the model; {}-fold CV; supported = LRT p (Holm) < {} and CV better{}):",
                c.folds,
                c.alpha,
                if c.ranking.iter().any(|k| k.held_out.is_some()) {
                    ", and confirmed on held-out packings"
                } else {
                    ""
                }
            );
            let _ = writeln!(
                w,
                "  {:<4} {:<24} {:>10} {:>10} {:>10} {:>10} {:>10}  supported  fitted",
                "rank", "effect", "CV", "χ²/dof", "ΔAIC", "ΔBIC", "p (Holm)"
            );
            let _ = writeln!(
                w,
                "  {:<4} {:<24} {:>10}",
                "-",
                "(model as it is)",
                num(c.base_cv)
            );
            for (i, k) in c.ranking.iter().enumerate() {
                let own: Vec<String> = k
                    .params
                    .iter()
                    .filter(|p| p.owner == k.name)
                    .map(|p| format!("{} = {} ± {}", p.name, num(p.value), num(p.se)))
                    .collect();
                let _ = writeln!(
                    w,
                    "  {:<4} {:<24} {:>10} {:>10} {:>10} {:>10} {:>10}  {:<9}  {}{}",
                    i + 1,
                    k.name,
                    num(k.cv),
                    num(k.chi2_dof),
                    num(k.delta_aic),
                    num(k.delta_bic),
                    pval(k.lrt_p_holm),
                    if k.supported { "YES" } else { "no" },
                    own.join(", "),
                    if k.converged {
                        ""
                    } else {
                        " (did not converge)"
                    }
                );
            }
            for k in &c.ranking {
                if let Some(h) = &k.held_out {
                    let _ = writeln!(
                        w,
                        "  held out: {} on {}: χ² {} → {} (base → with it), p (Holm) = {}: {} ({} runs)",
                        k.name,
                        h.packings,
                        num(h.chi2_base),
                        num(h.chi2),
                        pval(h.p_holm),
                        if h.p_holm < c.alpha {
                            "confirmed"
                        } else {
                            "NOT confirmed: the improvement was the fitted packings' scatter"
                        },
                        h.runs
                    );
                }
            }
            for k in &c.ranking {
                if let Some(n) = &k.note {
                    let _ = writeln!(w, "  note: {}: {n}", k.name);
                }
            }
            for (n, why) in &c.skipped {
                let _ = writeln!(w, "  skipped {n}: {why}");
            }
            for (n, why) in &c.untestable {
                let _ = writeln!(w, "  not testable here: {n} ({why})");
            }
            match c.ranking.iter().find(|k| k.supported) {
                Some(k) if !c.not_told_apart.is_empty() => {
                    let names: Vec<&str> =
                        c.not_told_apart.iter().map(|r| r.name.as_str()).collect();
                    let _ = writeln!(
                        w,
                        "\nmissing effect: {} — {}\n  NOT TOLD APART from {}: the data are \
                         explained about as well by each, so they do not say which effect is \
                         missing; {} is first by CV only.",
                        k.name,
                        k.description,
                        names.join(", "),
                        k.name
                    );
                    for r in &c.not_told_apart {
                        let _ = writeln!(w, "  - {}: {}", r.name, r.why);
                    }
                    if c.probes.is_empty() {
                        let _ = writeln!(
                            w,
                            "  Measure a condition where their predictions differ (give candidate \
                             conditions with --probe FILE to see which), then validate again; \
                             add one: --with {}",
                            k.name
                        );
                    } else {
                        write_probes(w, &c.probes, &c.not_told_apart);
                    }
                    for n in &c.probe_notes {
                        let _ = writeln!(w, "  ({n})");
                    }
                }
                Some(k) => {
                    let _ = writeln!(
                        w,
                        "\nmissing effect: {} — {}\n  add it: --with {}",
                        k.name, k.description, k.name
                    );
                }
                None => {
                    let _ = writeln!(w, "\nno candidate effect is supported at this level.");
                    if let Some(g) = &c.suggestion {
                        let _ = writeln!(
                            w,
                            "but `{}` explains {} % of the residual variance and no candidate uses it: \
                             write an effect on it, e.g. in effects.toml:",
                            g.variable,
                            num(100.0 * g.explained)
                        );
                        for l in g.template.lines() {
                            let _ = writeln!(w, "    {l}");
                        }
                        let _ = writeln!(w, "  then run again with --effects effects.toml");
                    }
                }
            }
        }
        for x in &self.warnings {
            let _ = writeln!(w, "warning: {x}");
        }
        for p in &self.plots {
            let _ = writeln!(w, "wrote {p}");
        }
        s
    }
}

/// Formats a value for a history/JSON cell.
pub fn cell(v: f64) -> String {
    fmt_f64(v)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cand(name: &str, chi2: f64, dof: usize, exact: bool, supported: bool) -> Candidate {
        // One parameter each, against a base χ² of 100: ΔAIC = χ² − 100 + 2.
        Candidate {
            name: name.into(),
            description: String::new(),
            source: "built-in".into(),
            k: 1,
            chi2,
            chi2_dof: chi2 / dof as f64,
            delta_aic: chi2 - 100.0 + 2.0,
            delta_bic: f64::NAN,
            lrt: f64::NAN,
            lrt_p: f64::NAN,
            lrt_p_holm: f64::NAN,
            cv: f64::NAN,
            converged: true,
            supported,
            params: Vec::new(),
            runs: None,
            held_out: None,
            note: None,
            exact,
            dof,
        }
    }

    /// The full-stalk hidden-effect bench's ranking (stop 33, `BENCH_CASES=full_axial3`): the
    /// first by CV (χ² 13.96) is beaten in χ² by the second (9.32, ΔAIC −4.64 against it), and
    /// the third, the hidden effect, was not refitted and its surrogate's χ² 23.12 on 16 dof is
    /// within the noise (p = 0.11); the fourth is not supported. Reference values: ΔAIC by
    /// hand; p = P(χ²₁₆ > 23.12) = 0.1106 (the closed form for even dof, e^(−x/2) Σ_{i<8} (x/2)^i / i!).
    #[test]
    fn rivals_are_the_supported_candidates_the_data_do_not_tell_apart() {
        let ranking = [
            cand("bond_stiffness", 13.96, 16, true, true),
            cand("layer_strength", 9.32, 16, true, true),
            cand("axial_strength", 23.12, 16, false, true),
            cand("tension_shear_ratio", 39.36, 16, false, false),
        ];
        let r = rivals(&ranking);
        let names: Vec<&str> = r.iter().map(|x| x.name.as_str()).collect();
        assert_eq!(names, ["layer_strength", "axial_strength"]);
        assert!(r[0].why.contains("AIC 4.64 lower"), "{}", r[0].why);
        assert!(r[1].why.contains("p = 0.111"), "{}", r[1].why);
        // Refitted exactly, the same χ² is 9.16 above the first's AIC: told apart.
        let mut exact = ranking.clone();
        exact[2].exact = true;
        assert_eq!(rivals(&exact).len(), 1);
        // A surrogate fit outside the noise (χ² 40 on 16 dof: p = 7.7e-4) is ruled out.
        exact[2] = cand("axial_strength", 40.0, 16, false, true);
        assert_eq!(rivals(&exact).len(), 1);
        // AIC 4.04 apart (χ² 18 against 13.96): told apart; 3.94: not.
        let two = |c2: f64| {
            rivals(&[
                cand("a", 13.96, 16, true, true),
                cand("b", c2, 16, true, true),
            ])
            .len()
        };
        assert_eq!(two(18.0), 0);
        assert_eq!(two(17.9), 1);
        assert!(rivals(&[
            cand("a", 13.96, 16, true, true),
            cand("b", 17.9, 16, true, true)
        ])[0]
            .why
            .contains("AIC only 3.94 above"));
        // Unsupported rivals, or no supported candidate, give none.
        assert!(rivals(&[cand("a", 5.0, 16, true, false)]).is_empty());
        assert!(rivals(&[
            cand("a", 13.0, 16, true, true),
            cand("b", 12.0, 16, true, false)
        ])
        .is_empty());
    }
}
