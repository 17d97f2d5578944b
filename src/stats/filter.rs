//! Row filters (`--where`) and experimental units (`--unit`): which rows of a table are
//! tested, and which rows are one sample.
//!
//! A filter is one or more clauses `COLUMN OP VALUE` joined by `&&` (or `and`); OP is one of
//! `==`, `!=`, `<`, `<=`, `>`, `>=`. A clause compares numbers when the value is a number,
//! booleans when it is `true`/`false` (cells `true/false/yes/no/1/0`), and text otherwise
//! (`==`/`!=` only; a cell `warn: reasons` also equals `warn`, its word before the colon).
//! Quotes around a text value are optional.

use crate::error::{Error, Result};
use crate::table::Table;

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Op {
    Eq,
    Ne,
    Lt,
    Le,
    Gt,
    Ge,
}

#[derive(Debug, Clone, PartialEq)]
enum Value {
    Num(f64),
    Bool(bool),
    Text(String),
}

#[derive(Debug, Clone, PartialEq)]
struct Clause {
    column: String,
    op: Op,
    value: Value,
}

/// A parsed row filter.
#[derive(Debug, Clone, PartialEq)]
pub struct RowFilter {
    /// The expression as given.
    pub text: String,
    clauses: Vec<Clause>,
}

fn bool_cell(s: &str) -> Option<bool> {
    match s.trim().to_ascii_lowercase().as_str() {
        "true" | "yes" | "1" => Some(true),
        "false" | "no" | "0" => Some(false),
        _ => None,
    }
}

impl RowFilter {
    /// Parses `text`; `key` names where it came from in messages (e.g. `--where`).
    ///
    /// # Errors
    /// A clause without a column, operator or value, or an ordering operator on text.
    pub fn parse(text: &str, key: &str) -> Result<RowFilter> {
        let mut clauses = Vec::new();
        let norm = text.replace(" and ", " && ");
        for part in norm.split("&&") {
            let part = part.trim();
            let bad = |why: &str| Error::param(key, format!("`{text}`: clause `{part}`: {why}"));
            let ops = [
                ("==", Op::Eq),
                ("!=", Op::Ne),
                ("<=", Op::Le),
                (">=", Op::Ge),
                ("<", Op::Lt),
                (">", Op::Gt),
                ("=", Op::Eq),
            ];
            let Some((at, sym, op)) = ops
                .iter()
                .filter_map(|(s, o)| part.find(s).map(|i| (i, *s, *o)))
                .min_by_key(|(i, s, _)| (*i, usize::MAX - s.len()))
            else {
                return Err(bad("needs COLUMN OP VALUE with OP one of == != < <= > >="));
            };
            let column = part[..at].trim().to_string();
            let raw = part[at + sym.len()..]
                .trim()
                .trim_matches(|c| c == '"' || c == '\'')
                .to_string();
            if column.is_empty() || column.contains(char::is_whitespace) {
                return Err(bad("needs a column name before the operator"));
            }
            if raw.is_empty() {
                return Err(bad("needs a value after the operator"));
            }
            let value = match (raw.parse::<f64>(), raw.as_str()) {
                (Ok(v), _) if v.is_finite() => Value::Num(v),
                (_, "true") => Value::Bool(true),
                (_, "false") => Value::Bool(false),
                _ => Value::Text(raw),
            };
            if matches!(value, Value::Text(_) | Value::Bool(_)) && !matches!(op, Op::Eq | Op::Ne) {
                return Err(bad("< <= > >= need a number"));
            }
            clauses.push(Clause { column, op, value });
        }
        Ok(RowFilter {
            text: text.trim().to_string(),
            clauses,
        })
    }

    /// The rows of `table` that pass, and how many did not.
    ///
    /// # Errors
    /// A column the table lacks (the message lists the table's columns), or a cell that does
    /// not parse as the clause's kind of value (file, column and line named).
    pub fn apply(&self, table: &Table) -> Result<(Table, usize)> {
        let cols: Vec<usize> = self
            .clauses
            .iter()
            .map(|c| {
                table.col(&c.column).ok_or_else(|| {
                    Error::column(
                        table.path.as_deref(),
                        &c.column,
                        format!(
                            "filter `{}`: no such column (the table has {})",
                            self.text,
                            table.columns.join(", ")
                        ),
                    )
                })
            })
            .collect::<Result<_>>()?;
        let mut out = Table::new(table.columns.iter().map(String::as_str));
        out.path = table.path.clone();
        let mut dropped = 0;
        for (i, row) in table.rows.iter().enumerate() {
            let mut keep = true;
            for (c, &ci) in self.clauses.iter().zip(&cols) {
                let cell = row[ci].trim();
                let line = i + 2;
                let pass = match &c.value {
                    Value::Num(v) => {
                        if cell.is_empty() {
                            false
                        } else {
                            let x: f64 = cell.parse().map_err(|_| {
                                Error::column(
                                    table.path.as_deref(),
                                    &c.column,
                                    format!(
                                        "line {line}: `{cell}` is not a number (filter `{}`)",
                                        self.text
                                    ),
                                )
                            })?;
                            match c.op {
                                Op::Eq => x == *v,
                                Op::Ne => x != *v,
                                Op::Lt => x < *v,
                                Op::Le => x <= *v,
                                Op::Gt => x > *v,
                                Op::Ge => x >= *v,
                            }
                        }
                    }
                    Value::Bool(b) => {
                        let x = if cell.is_empty() {
                            None
                        } else {
                            Some(bool_cell(cell).ok_or_else(|| {
                                Error::column(
                                    table.path.as_deref(),
                                    &c.column,
                                    format!(
                                        "line {line}: `{cell}` is not true/false (filter `{}`)",
                                        self.text
                                    ),
                                )
                            })?)
                        };
                        match c.op {
                            Op::Eq => x == Some(*b),
                            _ => x != Some(*b),
                        }
                    }
                    Value::Text(t) => {
                        let head = cell.split(':').next().unwrap_or("").trim();
                        let eq = cell == t || head == t;
                        match c.op {
                            Op::Eq => eq,
                            _ => !eq,
                        }
                    }
                };
                keep &= pass;
            }
            if keep {
                out.rows.push(row.clone());
            } else {
                dropped += 1;
            }
        }
        Ok((out, dropped))
    }
}

/// Columns that name the experimental unit, in the order the default looks for them.
pub const UNIT_COLUMNS: [&str; 3] = ["cut_id", "sample", "cut_index"];

/// How a table's rows were turned into experimental units.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Units {
    /// The unit column.
    pub column: String,
    /// Whether it was detected (no `--unit` given).
    pub detected: bool,
    /// Rows before aggregation.
    pub rows: usize,
    /// Units after aggregation.
    pub units: usize,
}

/// The unit column to use by default: `cut_id` when present (a cut's identity by the tables'
/// contract); else `sample` when rows of one group share a sample name (one section seen
/// several times); else `cut_index` when rows of one group share it and the table has
/// `azimuth_deg` (one rendered face seen at several azimuths). Returns the column, or `None`
/// and, when `cut_index`/`sample` repeat within a group without telling that they are views of
/// one cut, a warning naming the column.
pub fn detect_unit(table: &Table, group_of: &[Option<usize>]) -> (Option<String>, Option<String>) {
    if table.col("cut_id").is_some() {
        return (Some("cut_id".into()), None);
    }
    let repeat = |name: &str| -> Option<(String, usize)> {
        let c = table.col(name)?;
        let mut seen: std::collections::BTreeMap<(usize, &str), usize> = Default::default();
        for (row, g) in table.rows.iter().zip(group_of) {
            let (Some(g), v) = (g, row[c].trim()) else {
                continue;
            };
            if !v.is_empty() {
                *seen.entry((*g, v)).or_default() += 1;
            }
        }
        seen.into_iter()
            .filter(|(_, n)| *n > 1)
            .max_by_key(|(_, n)| *n)
            .map(|((_, v), n)| (v.to_string(), n))
    };
    if repeat("sample").is_some() {
        return (Some("sample".into()), None);
    }
    if let Some((v, n)) = repeat("cut_index") {
        if table.col("azimuth_deg").is_some() {
            return (Some("cut_index".into()), None);
        }
        return (
            None,
            Some(format!(
                "rows share `cut_index` within a group (e.g. {n} rows with cut_index = {v}); if \
                 they are one cut seen several times, pass --unit cut_index; here every row \
                 counts as a sample"
            )),
        );
    }
    (None, None)
}

/// One row per (group, unit): numeric cells are the mean over the unit's rows that did not
/// fail, true/false cells are `true` when any of them is, other cells are the first's. A row
/// with an empty unit cell is its own unit; `status` is `failed` only when every row failed.
/// Adds `unit_rows` (rows per unit).
///
/// # Errors
/// A unit column the table lacks.
pub fn aggregate_units(table: &Table, column: &str, group_of: &[Option<usize>]) -> Result<Table> {
    let uc = table.require(column)?;
    let status = table.col("status");
    let failed = |r: &[String]| status.is_some_and(|s| r[s].eq_ignore_ascii_case("failed"));
    let mut order: Vec<Vec<usize>> = Vec::new();
    let mut index: std::collections::HashMap<(Option<usize>, String), usize> = Default::default();
    for (i, row) in table.rows.iter().enumerate() {
        let v = row[uc].trim();
        let key = (
            group_of[i],
            if v.is_empty() {
                format!("\u{0}{i}")
            } else {
                v.to_string()
            },
        );
        match index.get(&key) {
            Some(&k) => order[k].push(i),
            None => {
                index.insert(key, order.len());
                order.push(vec![i]);
            }
        }
    }
    let ncol = table.columns.len();
    let numeric: Vec<bool> = (0..ncol)
        .map(|c| {
            c != uc
                && table.rows.iter().any(|r| !r[c].trim().is_empty())
                && table.rows.iter().all(|r| {
                    let t = r[c].trim();
                    t.is_empty() || t.parse::<f64>().is_ok_and(f64::is_finite)
                })
        })
        .collect();
    let boolean: Vec<bool> = (0..ncol)
        .map(|c| {
            !numeric[c]
                && table.rows.iter().any(|r| !r[c].trim().is_empty())
                && table
                    .rows
                    .iter()
                    .all(|r| r[c].trim().is_empty() || bool_cell(&r[c]).is_some())
        })
        .collect();
    let mut out = Table::new(
        table
            .columns
            .iter()
            .map(String::as_str)
            .chain(std::iter::once("unit_rows")),
    );
    out.path = table.path.clone();
    for members in order {
        let ok: Vec<usize> = members
            .iter()
            .copied()
            .filter(|&i| !failed(&table.rows[i]))
            .collect();
        let use_rows = if ok.is_empty() { &members } else { &ok };
        let first = &table.rows[use_rows[0]];
        let mut row: Vec<String> = Vec::with_capacity(ncol + 1);
        for c in 0..ncol {
            let cells = use_rows.iter().map(|&i| table.rows[i][c].trim());
            let cell = if numeric[c] {
                let v: Vec<f64> = cells.filter_map(|t| t.parse::<f64>().ok()).collect();
                if v.is_empty() {
                    String::new()
                } else {
                    crate::table::fmt_f64(v.iter().sum::<f64>() / v.len() as f64)
                }
            } else if boolean[c] {
                let v: Vec<bool> = cells.filter_map(bool_cell).collect();
                if v.is_empty() {
                    String::new()
                } else {
                    v.iter().any(|&b| b).to_string()
                }
            } else {
                first[c].clone()
            };
            row.push(cell);
        }
        row.push(use_rows.len().to_string());
        out.rows.push(row);
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn t() -> Table {
        let mut t = Table::new(["tool", "h3_oblique", "qc", "ra"]);
        for r in [
            ["a", "false", "ok", "1.5"],
            ["a", "true", "warn: tilt 9°", "12"],
            ["b", "false", "ok", ""],
            ["b", "no", "warn: few columns", "3"],
        ] {
            t.rows.push(r.iter().map(|s| s.to_string()).collect());
        }
        t
    }

    #[test]
    fn clauses_by_hand() {
        // Row by row: h3 false/true/false/no; qc ok/warn/ok/warn; ra 1.5/12/—/3.
        let f = RowFilter::parse("h3_oblique == false", "--where").unwrap();
        assert_eq!(f.apply(&t()).unwrap().1, 1);
        let f = RowFilter::parse("qc == ok", "--where").unwrap();
        assert_eq!(f.apply(&t()).unwrap().0.rows.len(), 2);
        let f = RowFilter::parse("qc != warn", "--where").unwrap();
        assert_eq!(f.apply(&t()).unwrap().0.rows.len(), 2);
        let f = RowFilter::parse("ra < 5 and tool == 'b'", "--where").unwrap();
        let (kept, dropped) = f.apply(&t()).unwrap();
        assert_eq!((kept.rows.len(), dropped), (1, 3));
        assert_eq!(kept.rows[0][3], "3");
    }

    #[test]
    fn bad_filters_say_why() {
        let e = RowFilter::parse("tool ~ a", "--where")
            .unwrap_err()
            .to_string();
        assert!(e.contains("--where") && e.contains("OP"), "{e}");
        let e = RowFilter::parse("qc > ok", "--where")
            .unwrap_err()
            .to_string();
        assert!(e.contains("need a number"), "{e}");
        let f = RowFilter::parse("nope == 1", "--where").unwrap();
        let e = f.apply(&t()).unwrap_err().to_string();
        assert!(
            e.contains("`nope`") && e.contains("tool, h3_oblique"),
            "{e}"
        );
        let f = RowFilter::parse("tool > 1", "--where").unwrap();
        let e = f.apply(&t()).unwrap_err().to_string();
        assert!(e.contains("line 2") && e.contains("not a number"), "{e}");
    }
}
