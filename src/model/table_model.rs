//! A model whose predictions are read from a table (a DEM sweep's results, EDEM's export, any
//! cutface table): one prediction per condition, the mean of the table's rows for it. It has
//! no parameters; effects on top of it can still be fitted.

use super::{is_observable_name, norm_key, parse_value, Model, Param, RowsView};
use crate::error::{Error, Result};
use crate::table::Table;
use std::collections::HashMap;

/// Predictions from a table, joined on condition columns.
#[derive(Debug, Clone)]
pub struct TableModel {
    table: Table,
    obs: Vec<String>,
    on: Option<Vec<String>>,
    /// Per key (joined condition values) the mean predicted values.
    by_key: HashMap<Vec<String>, Vec<f64>>,
    /// Per prepared row, the key's predictions (None when unmatched).
    rows: Vec<Option<usize>>,
    keyed: Vec<Vec<f64>>,
    /// Condition keys that have predictions but no measured row.
    pub unmeasured: Vec<String>,
}

impl TableModel {
    /// Predictions from `table`. `observables`: the columns it predicts (default: every
    /// column named like an observable, e.g. `peak_*_n`, `ra_c_um`, `h1_tip_breakage`).
    /// `on`: the join columns (default: the measured condition columns it has).
    pub fn new(
        table: Table,
        observables: Option<Vec<String>>,
        on: Option<Vec<String>>,
    ) -> Result<Self> {
        let obs = match observables {
            Some(o) => {
                for c in &o {
                    table.require(c)?;
                }
                o
            }
            None => table
                .columns
                .iter()
                .filter(|c| is_observable_name(c))
                .cloned()
                .collect(),
        };
        if obs.is_empty() {
            return Err(Error::column(
                table.path.as_deref(),
                "peak_*_n / ra_c_* / h*_...",
                "the predictions table has no observable column",
            ));
        }
        Ok(TableModel {
            table,
            obs,
            on,
            by_key: HashMap::new(),
            rows: Vec::new(),
            keyed: Vec::new(),
            unmeasured: Vec::new(),
        })
    }
}

impl Model for TableModel {
    fn name(&self) -> &str {
        "table"
    }
    fn observables(&self) -> &[String] {
        &self.obs
    }
    fn params(&self) -> &[Param] {
        &[]
    }
    fn unmatched(&self) -> Vec<String> {
        self.unmeasured.clone()
    }

    fn prepare(&mut self, rows: RowsView<'_>) -> Result<Vec<Option<String>>> {
        let keys: Vec<String> = match &self.on {
            Some(k) => k.clone(),
            None => rows
                .conditions
                .iter()
                .filter(|c| self.table.col(c).is_some())
                .cloned()
                .collect(),
        };
        if keys.is_empty() {
            return Err(Error::column(
                self.table.path.as_deref(),
                rows.conditions.join(", "),
                "the predictions table has none of the condition columns to join on",
            ));
        }
        let mut pos_in_data = Vec::new();
        for k in &keys {
            self.table.require(k)?;
            let Some(p) = rows.conditions.iter().position(|c| c == k) else {
                return Err(Error::param(
                    "on",
                    format!("join column `{k}` is not a condition column of the measurements"),
                ));
            };
            pos_in_data.push(p);
        }
        let kc: Vec<usize> = keys
            .iter()
            .map(|k| self.table.col(k).expect("required"))
            .collect();
        let oc: Vec<usize> = self
            .obs
            .iter()
            .map(|o| self.table.col(o).expect("required"))
            .collect();
        let mut sums: HashMap<Vec<String>, (Vec<f64>, Vec<usize>)> = HashMap::new();
        let mut order = Vec::new();
        for (li, r) in self.table.rows.iter().enumerate() {
            let key: Vec<String> = kc.iter().map(|&c| norm_key(&r[c])).collect();
            let e = sums.entry(key.clone()).or_insert_with(|| {
                order.push(key.clone());
                (vec![0.0; oc.len()], vec![0; oc.len()])
            });
            for (j, &c) in oc.iter().enumerate() {
                match parse_value(&r[c]) {
                    Ok(Some(v)) => {
                        e.0[j] += v;
                        e.1[j] += 1;
                    }
                    Ok(None) => {}
                    Err(_) => {
                        return Err(Error::column(
                            self.table.path.as_deref(),
                            &self.obs[j],
                            format!("line {}: `{}` is not a number", li + 2, r[c]),
                        ))
                    }
                }
            }
        }
        self.by_key = sums
            .into_iter()
            .map(|(k, (s, n))| {
                let m = s
                    .iter()
                    .zip(&n)
                    .map(|(s, &n)| if n > 0 { s / n as f64 } else { f64::NAN })
                    .collect();
                (k, m)
            })
            .collect();
        let mut index: HashMap<Vec<String>, usize> = HashMap::new();
        self.keyed.clear();
        let mut why = Vec::with_capacity(rows.vars.n_rows);
        self.rows.clear();
        let mut seen = std::collections::HashSet::new();
        for cv in rows.cond_index.iter().map(|&i| &rows.cond_keys[i]) {
            let key: Vec<String> = pos_in_data.iter().map(|&p| cv[p].clone()).collect();
            match self.by_key.get(&key) {
                Some(v) => {
                    seen.insert(key.clone());
                    let n = index.len();
                    let i = *index.entry(key).or_insert_with(|| {
                        self.keyed.push(v.clone());
                        n
                    });
                    self.rows.push(Some(i));
                    why.push(None);
                }
                None => {
                    self.rows.push(None);
                    let label: Vec<String> = keys
                        .iter()
                        .zip(&key)
                        .map(|(k, v)| format!("{k}={v}"))
                        .collect();
                    why.push(Some(format!(
                        "condition {} has no prediction in the table",
                        label.join(" ")
                    )));
                }
            }
        }
        self.unmeasured = order
            .into_iter()
            .filter(|k| !seen.contains(k))
            .map(|k| {
                keys.iter()
                    .zip(&k)
                    .map(|(a, b)| format!("{a}={b}"))
                    .collect::<Vec<_>>()
                    .join(" ")
            })
            .collect();
        Ok(why)
    }

    fn evaluate(&self, _theta: &[f64]) -> Result<Vec<f64>> {
        let n = self.obs.len();
        let mut out = Vec::with_capacity(self.rows.len() * n);
        for r in &self.rows {
            match r {
                Some(i) => out.extend_from_slice(&self.keyed[*i]),
                None => out.extend(std::iter::repeat_n(f64::NAN, n)),
            }
        }
        Ok(out)
    }
}
