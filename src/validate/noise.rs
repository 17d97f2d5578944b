//! The measurement noise of each observable, estimated once from the data (independently of
//! any model) so that χ² means the same in every run and "the noise level" is a number.
//!
//! The estimate is the classical *pure error* of a lack-of-fit test, extended to covariates:
//! the scatter left after a flexible empirical fit, per-condition means plus shared linear and
//! quadratic trends in each covariate (on the log scale for positive observables, i.e.
//! relative noise). With no covariates it is the pooled replicate SD. Flags (0/1) get the
//! binomial SD of their condition's rate.

use super::data::Dataset;
use crate::error::{Error, Result};
use nalgebra::{DMatrix, DVector};
use serde::Serialize;

/// How the noise is obtained.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub enum NoiseSpec {
    /// Estimated from replicates (pure error), see the module doc.
    #[default]
    Estimate,
    /// A stated relative SD (fraction of the value).
    Relative(f64),
    /// A stated absolute SD (observable's unit).
    Absolute(f64),
}

/// The noise of one observable.
#[derive(Debug, Clone, Serialize)]
pub struct ObsNoise {
    /// The observable.
    pub observable: String,
    /// How it was obtained (one line).
    pub method: String,
    /// 0/1 flags: fitted by the binomial likelihood (each row's deviance residual against the
    /// predicted rate), not by σ; `sigma` is then the binomial SD of the measured rate, for
    /// the plots and the descriptive figures.
    pub binomial: bool,
    /// Relative SD (fraction) when `relative`, else absolute SD in the observable's unit.
    pub scale: f64,
    /// Whether `scale` is relative.
    pub relative: bool,
    /// Degrees of freedom of the estimate (0 when stated or read from a column).
    pub dof: usize,
    /// SD per data row (NaN where the value is missing).
    #[serde(skip)]
    pub sigma: Vec<f64>,
}

impl ObsNoise {
    /// The SD of one new measurement of value `y` (a condition not in the table): the noise
    /// model's relative or absolute SD; with per-row SDs read from a `<observable>_sd` column,
    /// which model nothing, the median of the rows' SDs. None for a 0/1 flag, or with no SD.
    pub fn sd_at(&self, y: f64) -> Option<f64> {
        if self.binomial {
            return None;
        }
        if self.scale.is_finite() {
            return Some(if self.relative {
                self.scale * y.abs()
            } else {
                self.scale
            });
        }
        super::stats::upper_median(self.sigma.iter().copied().filter(|x| x.is_finite()))
    }
}

struct Reference {
    fitted: Vec<f64>,
    s: f64,
    dof: usize,
    used_covariates: Vec<String>,
}

/// Per-condition means plus shared covariate trends; `z` on rows `rows`.
fn reference_fit(data: &Dataset, rows: &[usize], z: &[f64], with_cov: bool) -> Option<Reference> {
    let n = rows.len();
    let mut groups: Vec<Vec<usize>> = vec![Vec::new(); data.n_conditions()];
    for (k, &r) in rows.iter().enumerate() {
        groups[data.cond_index[r]].push(k);
    }
    let n_groups = groups.iter().filter(|g| !g.is_empty()).count();
    let mut feats: Vec<Vec<f64>> = Vec::new();
    let mut used = Vec::new();
    if with_cov {
        for c in &data.covariates {
            let v = data.vars.index(c).expect("covariate in vars");
            let x: Vec<f64> = rows.iter().map(|&r| data.vars.get(v, r)).collect();
            if x.iter().any(|v| !v.is_finite()) {
                continue;
            }
            let m = x.iter().sum::<f64>() / n as f64;
            let sd = (x.iter().map(|v| (v - m).powi(2)).sum::<f64>() / n as f64).sqrt();
            if sd <= 0.0 {
                continue;
            }
            let s: Vec<f64> = x.iter().map(|v| (v - m) / sd).collect();
            feats.push(s.iter().map(|v| v * v).collect());
            feats.push(s);
            used.push(c.clone());
        }
    }
    let demean = |v: &[f64]| -> Vec<f64> {
        let mut out = v.to_vec();
        for g in &groups {
            if g.is_empty() {
                continue;
            }
            let m = g.iter().map(|&k| v[k]).sum::<f64>() / g.len() as f64;
            for &k in g {
                out[k] -= m;
            }
        }
        out
    };
    let zt = demean(z);
    let xt: Vec<Vec<f64>> = feats.iter().map(|f| demean(f)).collect();
    let (resid, rank) = if xt.is_empty() {
        (zt.clone(), 0)
    } else {
        let a = DMatrix::from_fn(n, xt.len(), |i, j| xt[j][i]);
        let b = DVector::from_vec(zt.clone());
        let svd = a.clone().svd(true, true);
        let tol = svd.singular_values.max() * 1e-9;
        let rank = svd.singular_values.iter().filter(|&&s| s > tol).count();
        let beta = svd.solve(&b, tol).ok()?;
        let r = b - a * beta;
        (r.iter().copied().collect(), rank)
    };
    let dof = n.checked_sub(n_groups + rank)?;
    if dof == 0 {
        return None;
    }
    let rss: f64 = resid.iter().map(|r| r * r).sum();
    Some(Reference {
        fitted: z.iter().zip(&resid).map(|(z, r)| z - r).collect(),
        s: (rss / dof as f64).sqrt(),
        dof,
        used_covariates: used,
    })
}

/// The noise of observable `o` of `data`.
pub fn estimate(data: &Dataset, o: usize, spec: NoiseSpec) -> Result<ObsNoise> {
    let name = data.observables[o].clone();
    let y = &data.y[o];
    let rows: Vec<usize> = (0..data.n_rows()).filter(|&r| y[r].is_finite()).collect();
    let mut sigma = vec![f64::NAN; data.n_rows()];
    if rows.is_empty() {
        return Err(Error::column(
            data.path.as_deref(),
            &name,
            "has no values (every cell is empty)",
        ));
    }
    if let Some(sd) = &data.sd[o] {
        if rows.iter().all(|&r| sd[r].is_finite() && sd[r] > 0.0) {
            for &r in &rows {
                sigma[r] = sd[r];
            }
            return Ok(ObsNoise {
                observable: name.clone(),
                method: format!("per-row SD from column `{name}_sd`"),
                binomial: false,
                scale: f64::NAN,
                relative: false,
                dof: 0,
                sigma,
            });
        }
        return Err(Error::column(
            data.path.as_deref(),
            format!("{name}_sd"),
            "needs a positive number in every row that has a value",
        ));
    }
    let flags = rows.iter().all(|&r| y[r] == 0.0 || y[r] == 1.0);
    if flags {
        // Binomial SD of the condition's rate, with a half-count shrink so 0/n is not 0.
        let mut k = vec![0.0; data.n_conditions()];
        let mut n = vec![0.0; data.n_conditions()];
        for &r in &rows {
            k[data.cond_index[r]] += y[r];
            n[data.cond_index[r]] += 1.0;
        }
        for &r in &rows {
            let c = data.cond_index[r];
            let p = (k[c] + 0.5) / (n[c] + 1.0);
            sigma[r] = (p * (1.0 - p)).sqrt();
        }
        return Ok(ObsNoise {
            observable: name,
            method: "binomial likelihood (deviance residuals against the predicted rate; σ shown: the binomial SD of each condition's rate)".into(),
            binomial: true,
            scale: f64::NAN,
            relative: false,
            dof: 0,
            sigma,
        });
    }
    let log = rows.iter().all(|&r| y[r] > 0.0);
    let z: Vec<f64> = rows
        .iter()
        .map(|&r| if log { y[r].ln() } else { y[r] })
        .collect();
    let reference = reference_fit(data, &rows, &z, true)
        .filter(|f| f.dof >= 5)
        .or_else(|| reference_fit(data, &rows, &z, false));
    let level = |k: usize, f: &Option<Reference>| -> f64 {
        match f {
            Some(f) if log => f.fitted[k].exp(),
            Some(f) => f.fitted[k].abs(),
            None => y[rows[k]].abs(),
        }
    };
    let (method, scale, relative, dof) = match spec {
        NoiseSpec::Relative(s) => {
            for (k, &r) in rows.iter().enumerate() {
                sigma[r] = s * level(k, &reference);
            }
            ("stated relative SD".to_string(), s, true, 0)
        }
        NoiseSpec::Absolute(s) => {
            for &r in &rows {
                sigma[r] = s;
            }
            ("stated absolute SD".to_string(), s, false, 0)
        }
        NoiseSpec::Estimate => {
            let Some(f) = &reference else {
                return Err(Error::Stats(format!(
                    "cannot estimate the noise of `{name}`: no condition has two rows (no \
                     replicates); give --sigma-rel or --sigma-abs"
                )));
            };
            for (k, &r) in rows.iter().enumerate() {
                sigma[r] = if log { f.s * f.fitted[k].exp() } else { f.s };
            }
            let trends = if f.used_covariates.is_empty() {
                String::new()
            } else {
                format!(" and quadratic trends in {}", f.used_covariates.join(", "))
            };
            (
                format!(
                    "pure error: {} residual SD after condition means{trends}",
                    if log {
                        "relative (log-scale)"
                    } else {
                        "absolute"
                    }
                ),
                f.s,
                log,
                f.dof,
            )
        }
    };
    Ok(ObsNoise {
        binomial: false,
        observable: name,
        method,
        scale,
        relative,
        dof,
        sigma,
    })
}

#[cfg(test)]
mod tests {
    use super::ObsNoise;

    fn noise(scale: f64, relative: bool, binomial: bool, sigma: Vec<f64>) -> ObsNoise {
        ObsNoise {
            observable: "peak_force_n".into(),
            method: String::new(),
            binomial,
            scale,
            relative,
            dof: 0,
            sigma,
        }
    }

    /// One new measurement's SD: relative × |y|, absolute as stated, per-row SDs by their
    /// median (hand values), none for a flag.
    #[test]
    fn the_sd_of_a_new_measurement_follows_the_noise_model() {
        assert_eq!(noise(0.1, true, false, vec![]).sd_at(-20.0), Some(2.0));
        assert_eq!(noise(0.5, false, false, vec![]).sd_at(20.0), Some(0.5));
        let rows = vec![0.3, f64::NAN, 0.1, 0.2];
        assert_eq!(noise(f64::NAN, false, false, rows).sd_at(20.0), Some(0.2));
        assert_eq!(
            noise(f64::NAN, false, false, vec![f64::NAN]).sd_at(1.0),
            None
        );
        assert_eq!(noise(f64::NAN, false, true, vec![0.5]).sd_at(0.5), None);
    }
}
