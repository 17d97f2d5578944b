//! Evaluation of a model with a stack of effects, with the model's evaluations cached.

use super::effect::{BoundEffect, Effect};
use super::{Model, Param, Vars};
use crate::error::{Error, Result};
use std::collections::HashMap;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};

/// A cache of model evaluations keyed by the exact model parameter vector (bit pattern).
/// Shared by every fit of one validation run, so a fit that changes only effect parameters
/// (a candidate's, a cross-validation fold's warm start) costs no model evaluation.
#[derive(Debug, Default)]
pub struct BaseCache {
    map: Mutex<HashMap<Vec<u64>, Arc<Vec<f64>>>>,
    misses: AtomicUsize,
    hits: AtomicUsize,
}

/// Entries kept before the cache is cleared (a bound on memory for large row counts).
const CACHE_CAP: usize = 4096;

impl BaseCache {
    /// An empty cache.
    pub fn new() -> Self {
        Self::default()
    }

    /// The model's outputs at `theta`, evaluated once per distinct `theta`.
    pub fn get(&self, model: &dyn Model, theta: &[f64]) -> Result<Arc<Vec<f64>>> {
        let key: Vec<u64> = theta.iter().map(|v| v.to_bits()).collect();
        if let Some(v) = self.map.lock().expect("cache lock").get(&key) {
            self.hits.fetch_add(1, Ordering::Relaxed);
            return Ok(v.clone());
        }
        // Evaluated outside the lock so other threads (other Jacobian columns) proceed.
        let v = Arc::new(model.evaluate(theta)?);
        self.misses.fetch_add(1, Ordering::Relaxed);
        let mut m = self.map.lock().expect("cache lock");
        if m.len() >= CACHE_CAP {
            m.clear();
        }
        m.insert(key, v.clone());
        Ok(v)
    }

    /// Model evaluations done (cache misses).
    pub fn evaluations(&self) -> usize {
        self.misses.load(Ordering::Relaxed)
    }

    /// Evaluations answered from the cache.
    pub fn hits(&self) -> usize {
        self.hits.load(Ordering::Relaxed)
    }
}

/// A model plus effects, bound to prepared rows: maps a full parameter vector (the model's,
/// then each effect's) to predictions for every row.
pub struct Evaluator<'a> {
    model: &'a dyn Model,
    vars: &'a Vars,
    cache: &'a BaseCache,
    effects: Vec<BoundEffect>,
    ranges: Vec<std::ops::Range<usize>>,
    params: Vec<Param>,
    /// Which effect (index into the list given to `new`) owns each parameter; None = model.
    owner: Vec<Option<usize>>,
}

impl<'a> Evaluator<'a> {
    /// Binds `effects` (in order) on top of `model`. An effect parameter whose name occurs
    /// more than once (in the model or in several effects) is qualified as `effect.param`
    /// everywhere, so no `a` stands beside an `other.a`.
    pub fn new(
        model: &'a dyn Model,
        vars: &'a Vars,
        cache: &'a BaseCache,
        effects: &[&Effect],
    ) -> Result<Self> {
        let mut params: Vec<Param> = model.params().to_vec();
        let mut owner = vec![None; params.len()];
        let mut ranges = Vec::new();
        let mut bound = Vec::new();
        let count = |name: &str| {
            params.iter().filter(|q| q.name == name).count()
                + effects
                    .iter()
                    .flat_map(|e| e.params.iter())
                    .filter(|q| q.name == name)
                    .count()
        };
        let clashing: Vec<bool> = effects
            .iter()
            .flat_map(|e| e.params.iter())
            .map(|p| count(&p.name) > 1)
            .collect();
        let mut clash = clashing.into_iter();
        for (ei, e) in effects.iter().enumerate() {
            bound.push(e.bind(model, vars)?);
            let start = params.len();
            for p in &e.params {
                let mut p = p.clone();
                if clash.next().expect("one per parameter") {
                    p.name = format!("{}.{}", e.name, p.name);
                }
                params.push(p);
                owner.push(Some(ei));
            }
            ranges.push(start..params.len());
        }
        Ok(Evaluator {
            model,
            vars,
            cache,
            effects: bound,
            ranges,
            params,
            owner,
        })
    }

    /// All parameters: the model's, then each effect's.
    pub fn params(&self) -> &[Param] {
        &self.params
    }

    /// The effect owning each parameter (None: the model).
    pub fn owner(&self) -> &[Option<usize>] {
        &self.owner
    }

    /// Number of outputs per row.
    pub fn n_outputs(&self) -> usize {
        self.model.observables().len()
    }

    /// Predictions at `theta` for every row, row-major (`n_rows × n_outputs`).
    pub fn predict(&self, theta: &[f64]) -> Result<Vec<f64>> {
        assert_eq!(theta.len(), self.params.len(), "parameter vector length");
        let nm = self.model.params().len();
        let base = self.cache.get(self.model, &theta[..nm])?;
        let no = self.n_outputs();
        if base.len() != self.vars.n_rows * no {
            return Err(Error::Model(format!(
                "model `{}` returned {} values for {} rows × {} outputs",
                self.model.name(),
                base.len(),
                self.vars.n_rows,
                no
            )));
        }
        let mut out = base.as_ref().clone();
        let derived = (0..no).any(|i| self.model.is_derived(i));
        for row in 0..self.vars.n_rows {
            let o = &mut out[row * no..(row + 1) * no];
            for (e, r) in self.effects.iter().zip(&self.ranges) {
                if !e.post {
                    e.apply(self.vars, row, &theta[r.clone()], o);
                }
            }
            if derived {
                self.model.derive(o);
            }
            for (e, r) in self.effects.iter().zip(&self.ranges) {
                if e.post {
                    e.apply(self.vars, row, &theta[r.clone()], o);
                }
            }
        }
        Ok(out)
    }
}
