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
///
/// Bounded in entries and in bytes ([`CACHE_CAP`], [`CACHE_BYTES`]); past either bound the
/// least recently used entry goes. Each entry holds a prediction for every row, so on a large
/// table (500 000 rows × 5 outputs = 20 MB an entry) the byte bound is what holds memory down;
/// what is reused is the current iterate of each running fit, which an LRU order keeps.
#[derive(Debug)]
pub struct BaseCache {
    inner: Mutex<CacheInner>,
    misses: AtomicUsize,
    hits: AtomicUsize,
    max_entries: usize,
    max_bytes: usize,
}

impl Default for BaseCache {
    fn default() -> Self {
        Self::with_limits(CACHE_CAP, CACHE_BYTES)
    }
}

#[derive(Debug, Default)]
struct CacheInner {
    map: HashMap<Vec<u64>, CacheEntry>,
    /// Bytes of predictions held.
    bytes: usize,
    /// Use counter: an entry's `used` is the counter at its last use.
    clock: u64,
}

#[derive(Debug)]
struct CacheEntry {
    value: Arc<Vec<f64>>,
    used: u64,
}

/// Entries kept at most (the bound that matters for small tables).
pub const CACHE_CAP: usize = 4096;

/// Bytes of cached predictions kept at most, 128 MiB (the bound that matters for large
/// tables: with a `Vec<f64>` per entry of rows × outputs, 4096 entries of a 500 000-row table
/// would be 80 GB).
pub const CACHE_BYTES: usize = 128 << 20;

impl CacheInner {
    fn insert(
        &mut self,
        key: Vec<u64>,
        value: Arc<Vec<f64>>,
        max_entries: usize,
        max_bytes: usize,
    ) {
        self.clock += 1;
        let bytes = value.len() * std::mem::size_of::<f64>();
        let entry = CacheEntry {
            value,
            used: self.clock,
        };
        if let Some(old) = self.map.insert(key, entry) {
            self.bytes -= old.value.len() * std::mem::size_of::<f64>();
        }
        self.bytes += bytes;
        // The newest entry stays even when it alone is over the byte bound.
        while self.map.len() > 1 && (self.map.len() > max_entries || self.bytes > max_bytes) {
            let oldest = self
                .map
                .iter()
                .min_by_key(|(_, e)| e.used)
                .map(|(k, _)| k.clone())
                .expect("non-empty");
            let e = self.map.remove(&oldest).expect("present");
            self.bytes -= e.value.len() * std::mem::size_of::<f64>();
        }
    }
}

impl BaseCache {
    /// An empty cache with the default bounds ([`CACHE_CAP`] entries, [`CACHE_BYTES`]).
    pub fn new() -> Self {
        Self::default()
    }

    /// An empty cache holding at most `max_entries` entries and `max_bytes` bytes of
    /// predictions (but always the newest entry).
    pub fn with_limits(max_entries: usize, max_bytes: usize) -> Self {
        BaseCache {
            inner: Mutex::default(),
            misses: AtomicUsize::new(0),
            hits: AtomicUsize::new(0),
            max_entries,
            max_bytes,
        }
    }

    /// Entries and bytes of predictions held now.
    pub fn held(&self) -> (usize, usize) {
        let m = self.inner.lock().expect("cache lock");
        (m.map.len(), m.bytes)
    }

    /// The model's outputs at `theta`, evaluated once per distinct `theta` (while it stays in
    /// the cache).
    pub fn get(&self, model: &dyn Model, theta: &[f64]) -> Result<Arc<Vec<f64>>> {
        let key: Vec<u64> = theta.iter().map(|v| v.to_bits()).collect();
        {
            let mut m = self.inner.lock().expect("cache lock");
            m.clock += 1;
            let now = m.clock;
            if let Some(e) = m.map.get_mut(&key) {
                e.used = now;
                self.hits.fetch_add(1, Ordering::Relaxed);
                return Ok(e.value.clone());
            }
        }
        // Evaluated outside the lock so other threads (other Jacobian columns) proceed.
        let v = Arc::new(model.evaluate(theta)?);
        self.misses.fetch_add(1, Ordering::Relaxed);
        self.inner.lock().expect("cache lock").insert(
            key,
            v.clone(),
            self.max_entries,
            self.max_bytes,
        );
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::RowsView;

    /// `rows` rows, one output: the sum of the parameters.
    struct Sum {
        rows: usize,
        params: Vec<Param>,
        outputs: Vec<String>,
    }

    impl Model for Sum {
        fn name(&self) -> &str {
            "sum"
        }
        fn observables(&self) -> &[String] {
            &self.outputs
        }
        fn params(&self) -> &[Param] {
            &self.params
        }
        fn prepare(&mut self, _rows: RowsView<'_>) -> Result<Vec<Option<String>>> {
            Ok(vec![None; self.rows])
        }
        fn evaluate(&self, theta: &[f64]) -> Result<Vec<f64>> {
            Ok(vec![theta.iter().sum(); self.rows])
        }
    }

    #[test]
    fn cache_keeps_its_byte_bound_and_the_recently_used_entries() {
        // 1 000 rows × 1 output × 8 bytes = 8 000 bytes an entry; a 20 000-byte bound holds 2.
        let m = Sum {
            rows: 1000,
            params: vec![Param::free("a", 0.0, -10.0, 10.0, "1", "")],
            outputs: vec!["y".into()],
        };
        let c = BaseCache::with_limits(100, 20_000);
        assert_eq!(c.get(&m, &[1.0]).unwrap()[0], 1.0);
        c.get(&m, &[2.0]).unwrap();
        assert_eq!(c.held(), (2, 16_000));
        // Using 1.0 again makes 2.0 the least recently used: 3.0 evicts it, not 1.0.
        c.get(&m, &[1.0]).unwrap();
        c.get(&m, &[3.0]).unwrap();
        assert_eq!(c.held(), (2, 16_000));
        assert_eq!((c.evaluations(), c.hits()), (3, 1));
        c.get(&m, &[1.0]).unwrap();
        assert_eq!((c.evaluations(), c.hits()), (3, 2), "1.0 was kept");
        c.get(&m, &[2.0]).unwrap();
        assert_eq!((c.evaluations(), c.hits()), (4, 2), "2.0 was evicted");
        // An entry alone above the bound is still kept (the newest always is).
        let one = BaseCache::with_limits(100, 10);
        one.get(&m, &[1.0]).unwrap();
        one.get(&m, &[1.0]).unwrap();
        assert_eq!((one.held(), one.hits()), ((1, 8_000), 1));
        // The entry bound: 3 entries at most.
        let few = BaseCache::with_limits(3, usize::MAX);
        for k in 0..10 {
            few.get(&m, &[k as f64]).unwrap();
        }
        assert_eq!(few.held(), (3, 24_000));
    }
}
