//! A first-order surrogate of an expensive model around fitted parameters: f(θ) ≈ f(θ̂) +
//! J·(θ − θ̂), with J by forward differences (one model evaluation per free parameter). The
//! workbench fits candidates and cross-validation folds on it, so searching effects costs no
//! further evaluation of the model (the DEM); supported candidates are then refitted exactly.

use super::eval::BaseCache;
use super::{Model, Param, RowsView};
use crate::error::Result;

/// The linearised model.
pub struct Linearized<'a> {
    inner: &'a dyn Model,
    theta0: Vec<f64>,
    base: std::sync::Arc<Vec<f64>>,
    cols: Vec<(usize, Vec<f64>)>,
    /// Profiled parameters: (index, its sample values ascending, the model's outputs there);
    /// the outputs are interpolated piecewise linearly between the samples (in ln θ when the
    /// bounds are positive) instead of following a tangent.
    profiles: Vec<Profile>,
}

/// A profiled parameter: its index, its sample values (ascending), the outputs there.
type Profile = (usize, Vec<f64>, Vec<std::sync::Arc<Vec<f64>>>);

/// The sample values of a profiled parameter: its value and two points half-way (in ln θ when
/// the bounds are positive, else linearly) to each bound.
fn profile_points(p: &Param, v0: f64) -> Vec<f64> {
    let (a, b) = if p.lo > 0.0 && v0 > 0.0 {
        (v0 * (p.lo / v0).sqrt(), v0 * (p.hi / v0).sqrt())
    } else {
        (0.5 * (v0 + p.lo), 0.5 * (v0 + p.hi))
    };
    let mut v = vec![a, v0, b];
    v.dedup();
    v
}

impl<'a> Linearized<'a> {
    /// Linearises `inner` at `theta0` (its full parameter vector), evaluating it through
    /// `cache` (so evaluations already done are reused).
    pub fn new(inner: &'a dyn Model, cache: &BaseCache, theta0: &[f64]) -> Result<Self> {
        Self::with_profiles(inner, cache, theta0, &[])
    }

    /// As [`Linearized::new`], but the parameters of `profiled` follow the model through
    /// samples at their value and half-way to each bound ([`profile_points`]) — two model
    /// evaluations each — so a candidate whose effect is far from linear (a strength ratio of
    /// 3 found from a start at 1) is not judged on a tangent. The others stay linear, and the
    /// two are added (no cross terms).
    pub fn with_profiles(
        inner: &'a dyn Model,
        cache: &BaseCache,
        theta0: &[f64],
        profiled: &[usize],
    ) -> Result<Self> {
        let params = inner.params();
        let base = cache.get(inner, theta0);
        let at = |j: usize, v: f64| {
            let mut t = theta0.to_vec();
            t[j] = v;
            cache.get(inner, &t)
        };
        // Every evaluation first, then the first error (see `all_or_first_error`).
        let mut steps = Vec::new();
        let mut columns = Vec::new();
        let mut profiles = Vec::new();
        for (j, p) in params.iter().enumerate().filter(|(_, p)| p.free) {
            if profiled.contains(&j) {
                let pts = profile_points(p, theta0[j]);
                let outs = pts.iter().map(|&v| at(j, v)).collect::<Vec<_>>();
                profiles.push((j, pts, outs));
            } else {
                let scale = p.value.abs().max(1e-2 * (p.hi - p.lo)).max(1e-12);
                let mut h = inner.fd_step().unwrap_or(1e-6) * theta0[j].abs().max(scale);
                if theta0[j] + h > p.hi {
                    h = -h;
                }
                steps.push((j, h));
                columns.push(at(j, theta0[j] + h));
            }
        }
        let base = base?;
        let columns = all_or_first_error(columns)?;
        let profiles = profiles
            .into_iter()
            .map(|(j, pts, outs)| Ok((j, pts, all_or_first_error(outs)?)))
            .collect::<Result<Vec<_>>>()?;
        let cols = steps
            .iter()
            .zip(columns)
            .map(|(&(j, h), f)| {
                let col = f
                    .iter()
                    .zip(base.iter())
                    .map(|(a, b)| {
                        let d = (a - b) / h;
                        if d.is_finite() {
                            d
                        } else {
                            0.0
                        }
                    })
                    .collect();
                (j, col)
            })
            .collect();
        Ok(Linearized {
            inner,
            theta0: theta0.to_vec(),
            base,
            cols,
            profiles,
        })
    }
}

/// The values, or the first error — after every evaluation was made: a model that writes its
/// missing runs down instead of making them (`validate --plan`) then writes all of them, the
/// same set whatever the evaluation order.
fn all_or_first_error<T>(items: Vec<Result<T>>) -> Result<Vec<T>> {
    items.into_iter().collect()
}

/// Piecewise-linear interpolation (linear extrapolation past the ends) of the outputs at `x`
/// between samples `xs` (ascending) in the variable `tr`.
fn interpolate(
    xs: &[f64],
    ys: &[std::sync::Arc<Vec<f64>>],
    x: f64,
    log: bool,
    out: &mut [f64],
    base: &[f64],
) {
    let tr = |v: f64| if log { v.ln() } else { v };
    if xs.len() < 2 {
        return;
    }
    let k = match xs.iter().position(|&v| v >= x) {
        Some(0) => 0,
        Some(k) => k - 1,
        None => xs.len() - 2,
    };
    let (x0, x1) = (tr(xs[k]), tr(xs[k + 1]));
    let w = (tr(x) - x0) / (x1 - x0);
    for (i, o) in out.iter_mut().enumerate() {
        let y = ys[k][i] + w * (ys[k + 1][i] - ys[k][i]);
        let d = y - base[i];
        if d.is_finite() {
            *o += d;
        }
    }
}

impl Model for Linearized<'_> {
    fn name(&self) -> &str {
        self.inner.name()
    }
    fn observables(&self) -> &[String] {
        self.inner.observables()
    }
    fn is_derived(&self, i: usize) -> bool {
        self.inner.is_derived(i)
    }
    fn derive(&self, out: &mut [f64]) {
        self.inner.derive(out)
    }
    fn params(&self) -> &[Param] {
        self.inner.params()
    }
    fn prepare(&mut self, rows: RowsView<'_>) -> Result<Vec<Option<String>>> {
        Ok(vec![None; rows.vars.n_rows])
    }
    fn evaluate(&self, theta: &[f64]) -> Result<Vec<f64>> {
        let mut out = self.base.as_ref().clone();
        for (j, xs, ys) in &self.profiles {
            if theta[*j] != self.theta0[*j] {
                let log = self.inner.params()[*j].lo > 0.0 && theta[*j] > 0.0;
                interpolate(xs, ys, theta[*j], log, &mut out, &self.base);
            }
        }
        for (j, col) in &self.cols {
            let d = theta[*j] - self.theta0[*j];
            if d != 0.0 {
                for (o, c) in out.iter_mut().zip(col) {
                    *o += c * d;
                }
            }
        }
        Ok(out)
    }
}
