//! Where the model fails: residuals against every recorded variable, ranked by how much of
//! their variance each explains (Spearman's rank correlation; linear, quadratic and
//! saturating least-squares fits; F-test p-values with Holm's correction).

use super::stats::{f_sf, holm, r2_fit, spearman};
use serde::Serialize;

/// One variable's relation to the residuals of one observable.
#[derive(Debug, Clone, Serialize)]
pub struct Relation {
    /// The variable.
    pub variable: String,
    /// The observable whose residuals were analysed.
    pub observable: String,
    /// Points used.
    pub n: usize,
    /// Spearman's ρ and its p-value.
    pub spearman_rho: f64,
    /// Spearman p-value (two-sided).
    pub spearman_p: f64,
    /// R² of a linear fit.
    pub r2_linear: f64,
    /// R² of a quadratic fit (NaN with fewer than 3 distinct values).
    pub r2_quadratic: f64,
    /// R² of the best saturating fit a + b·exp(−(x − x_min)/s) over a grid of s.
    pub r2_saturating: f64,
    /// The fit with the highest adjusted R².
    pub best: String,
    /// Adjusted R² of the best fit: the share of residual variance the variable explains.
    pub explained: f64,
    /// F-test p-value of the best fit against a constant.
    pub p: f64,
    /// `p` after Holm's correction over every (variable, observable) pair.
    pub p_holm: f64,
    /// Best fit's values at the sorted x (for plotting): (x, fitted).
    #[serde(skip)]
    pub curve: Vec<(f64, f64)>,
}

/// One variable in the ranking (its strongest observable).
#[derive(Debug, Clone, Serialize)]
pub struct VariableRank {
    /// The variable.
    pub variable: String,
    /// Variables that carry the same ordering of rows (|ρ| > 0.999 with it), reported as one.
    pub aliases: Vec<String>,
    /// Whether the model (or an effect in it) reads it.
    pub used_by_model: bool,
    /// Library and user effects that depend on it.
    pub effects: Vec<String>,
    /// The strongest relation.
    pub strongest: Relation,
    /// Relations for every observable.
    pub per_observable: Vec<Relation>,
}

fn adj(r2: f64, n: usize, k: usize) -> f64 {
    if !r2.is_finite() || n <= k + 1 {
        return f64::NAN;
    }
    1.0 - (1.0 - r2) * (n as f64 - 1.0) / (n as f64 - k as f64 - 1.0)
}

impl Relation {
    /// The `on = [...]` pattern of an effect on this relation's observable: force components
    /// share one pattern (`peak_*_n`), other observables are named as they are.
    pub fn observable_pattern(&self) -> String {
        if crate::model::glob_match("peak_*_n", &self.observable) {
            "peak_*_n".into()
        } else {
            self.observable.clone()
        }
    }
}

/// Relation of residuals `r` to variable values `x` (same length, all finite).
pub fn relate(variable: &str, observable: &str, x: &[f64], r: &[f64]) -> Option<Relation> {
    let n = x.len();
    let mut distinct: Vec<f64> = x.to_vec();
    distinct.sort_by(f64::total_cmp);
    distinct.dedup();
    if n < 8 || distinct.len() < 2 {
        return None;
    }
    let (rho, sp) = spearman(x, r);
    let lin = r2_fit(&[x.to_vec()], r);
    let quad = if distinct.len() >= 3 {
        let m = x.iter().sum::<f64>() / n as f64;
        let c: Vec<f64> = x.iter().map(|v| v - m).collect();
        r2_fit(&[c.clone(), c.iter().map(|v| v * v).collect()], r)
    } else {
        None
    };
    let (xmin, xmax) = (distinct[0], distinct[distinct.len() - 1]);
    let range = xmax - xmin;
    let mut sat: Option<(f64, Vec<f64>)> = None;
    if distinct.len() >= 3 {
        for f in [0.05, 0.1, 0.2, 0.35, 0.5, 0.75, 1.0, 1.5, 2.0, 3.0] {
            let s = f * range;
            let b: Vec<f64> = x.iter().map(|v| (-(v - xmin) / s).exp()).collect();
            if let Some(fit) = r2_fit(&[b], r) {
                if sat.as_ref().is_none_or(|best| fit.0 > best.0) {
                    sat = Some(fit);
                }
            }
        }
    }
    let cands = [
        ("linear", &lin, 1usize),
        ("quadratic", &quad, 2),
        ("saturating", &sat, 3),
    ];
    let mut best: Option<(&str, f64, usize, &Vec<f64>)> = None;
    for (name, fit, k) in cands {
        if let Some((r2, fitted)) = fit {
            let a = adj(*r2, n, k);
            if a.is_finite() && best.as_ref().is_none_or(|b| a > b.1) {
                best = Some((name, a, k, fitted));
            }
        }
    }
    let (bname, explained, k, fitted) = best?;
    let r2b = 1.0 - (1.0 - explained) * (n as f64 - k as f64 - 1.0) / (n as f64 - 1.0);
    let fstat = (r2b / k as f64) / ((1.0 - r2b).max(1e-300) / (n as f64 - k as f64 - 1.0));
    let p = f_sf(fstat, k as f64, (n - k - 1) as f64);
    let mut curve: Vec<(f64, f64)> = x.iter().copied().zip(fitted.iter().copied()).collect();
    curve.sort_by(|a, b| a.0.total_cmp(&b.0));
    curve.dedup_by(|a, b| a.0 == b.0);
    // A few distinct x in many rows: without this the curve keeps room for every row.
    curve.shrink_to_fit();
    Some(Relation {
        variable: variable.into(),
        observable: observable.into(),
        n,
        spearman_rho: rho,
        spearman_p: sp,
        r2_linear: lin.map(|f| f.0).unwrap_or(f64::NAN),
        r2_quadratic: quad.map(|f| f.0).unwrap_or(f64::NAN),
        r2_saturating: sat.map(|f| f.0).unwrap_or(f64::NAN),
        best: bname.into(),
        explained,
        p,
        p_holm: p,
        curve,
    })
}

/// Ranks variables. `series[o] = (observable, rows, residuals)`; `value(v, row)` gives
/// variable `v`'s value.
pub fn rank_variables(
    variables: &[String],
    series: &[(String, Vec<usize>, Vec<f64>)],
    value: impl Fn(usize, usize) -> f64,
    used: &[String],
    effects_on: impl Fn(&str) -> Vec<String>,
) -> Vec<VariableRank> {
    let mut rels: Vec<Vec<Relation>> = Vec::new();
    for (v, name) in variables.iter().enumerate() {
        let mut per = Vec::new();
        for (obs, rows, res) in series {
            let (x, r): (Vec<f64>, Vec<f64>) = rows
                .iter()
                .zip(res)
                .map(|(&row, &r)| (value(v, row), r))
                .filter(|(x, r)| x.is_finite() && r.is_finite())
                .unzip();
            if let Some(rel) = relate(name, obs, &x, &r) {
                per.push(rel);
            }
        }
        rels.push(per);
    }
    let all: Vec<f64> = rels.iter().flatten().map(|r| r.p).collect();
    let adj = holm(&all);
    let mut k = 0;
    for per in &mut rels {
        for r in per.iter_mut() {
            r.p_holm = adj[k];
            k += 1;
        }
    }
    let mut ranks: Vec<(usize, VariableRank)> = rels
        .into_iter()
        .enumerate()
        .filter(|(_, per)| !per.is_empty())
        .map(|(v, per)| {
            let strongest = per
                .iter()
                .max_by(|a, b| a.explained.total_cmp(&b.explained))
                .expect("non-empty")
                .clone();
            (
                v,
                VariableRank {
                    variable: variables[v].clone(),
                    aliases: Vec::new(),
                    used_by_model: used.contains(&variables[v]),
                    effects: effects_on(&variables[v]),
                    strongest,
                    per_observable: per,
                },
            )
        })
        .collect();
    ranks.sort_by(|a, b| {
        b.1.strongest
            .explained
            .total_cmp(&a.1.strongest.explained)
            .then(a.0.cmp(&b.0))
    });
    // Merge variables that order the rows identically (e.g. rpm and cutting speed with one
    // blade radius): the data cannot tell them apart.
    let rows0: Vec<usize> = series.first().map(|s| s.1.clone()).unwrap_or_default();
    let mut kept: Vec<(usize, VariableRank)> = Vec::new();
    for (v, r) in ranks {
        let alias_of = kept.iter().position(|(w, _)| {
            let (a, b): (Vec<f64>, Vec<f64>) = rows0
                .iter()
                .map(|&row| (value(v, row), value(*w, row)))
                .filter(|(a, b)| a.is_finite() && b.is_finite())
                .unzip();
            a.len() > 2 && spearman(&a, &b).0.abs() > 0.999
        });
        match alias_of {
            Some(i) => {
                let k = &mut kept[i].1;
                k.aliases.push(r.variable.clone());
                k.used_by_model |= r.used_by_model;
                for e in r.effects {
                    if !k.effects.contains(&e) {
                        k.effects.push(e);
                    }
                }
            }
            None => kept.push((v, r)),
        }
    }
    // A group of aliases is named by its first variable in column order, whichever of them
    // happened to explain a hair more: the name is then the same from run to run.
    kept.into_iter()
        .map(|(v, mut r)| {
            let mut members: Vec<(usize, String)> = std::iter::once((v, r.variable.clone()))
                .chain(r.aliases.iter().map(|a| {
                    let i = variables.iter().position(|x| x == a).expect("a variable");
                    (i, a.clone())
                }))
                .collect();
            members.sort();
            r.variable = members[0].1.clone();
            r.aliases = members[1..].iter().map(|m| m.1.clone()).collect();
            r
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_trend_ranks_above_noise_and_aliases_merge() {
        // Residuals = 0.5·x1 + small deterministic wiggle; x2 unrelated; x3 = 2·x1 (alias).
        let n = 60;
        let x1: Vec<f64> = (0..n).map(|i| i as f64 / 10.0).collect();
        let x2: Vec<f64> = (0..n).map(|i| ((i * 37) % 17) as f64).collect();
        let x3: Vec<f64> = x1.iter().map(|v| 2.0 * v + 1.0).collect();
        let r: Vec<f64> = (0..n)
            .map(|i| 0.5 * x1[i] + 0.1 * ((i * 13 % 7) as f64 - 3.0))
            .collect();
        let cols = [x1, x2, x3];
        let vars = vec!["x1".to_string(), "x2".into(), "x3".into()];
        let rows: Vec<usize> = (0..n).collect();
        let ranked = rank_variables(
            &vars,
            &[("obs".into(), rows, r)],
            |v, row| cols[v][row],
            &[],
            |v| if v == "x1" { vec!["e1".into()] } else { vec![] },
        );
        assert_eq!(ranked[0].variable, "x1");
        assert_eq!(ranked[0].aliases, ["x3"]);
        assert_eq!(ranked[0].effects, ["e1"]);
        assert!(ranked[0].strongest.explained > 0.9);
        assert!(ranked[0].strongest.p_holm < 1e-10);
        assert_eq!(ranked.len(), 2);
        assert!(ranked[1].strongest.p_holm > 1e-3);
    }
}
