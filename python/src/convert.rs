//! Values across the boundary: library tables and JSON reports to Python objects, and Python
//! tables (a CSV path, or columns plus rows from a DataFrame or a list of dicts) to the
//! library's [`Table`] of text cells, written as the `cutface` command writes its CSV cells.

use cutface::table::{fmt_f64, Table};
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyDict, PyFloat, PyInt, PyList, PyString};
use serde_json::Value;

/// A JSON value as the Python object `json.loads` would give (dicts keep the JSON's key
/// order as serde_json holds it).
pub fn json_to_py<'py>(py: Python<'py>, v: &Value) -> PyResult<Bound<'py, PyAny>> {
    Ok(match v {
        Value::Null => py.None().into_bound(py),
        Value::Bool(b) => PyBool::new(py, *b).to_owned().into_any(),
        Value::Number(n) => match (n.as_i64(), n.as_u64()) {
            (Some(i), _) => i.into_pyobject(py)?.into_any(),
            (None, Some(u)) => u.into_pyobject(py)?.into_any(),
            _ => PyFloat::new(py, n.as_f64().unwrap_or(f64::NAN)).into_any(),
        },
        Value::String(s) => PyString::new(py, s).into_any(),
        Value::Array(a) => {
            let l = PyList::empty(py);
            for x in a {
                l.append(json_to_py(py, x)?)?;
            }
            l.into_any()
        }
        Value::Object(m) => {
            let d = PyDict::new(py);
            for (k, x) in m {
                d.set_item(k, json_to_py(py, x)?)?;
            }
            d.into_any()
        }
    })
}

/// The table's rows as dicts in column order, each cell typed as in the command's `--json`
/// output ([`Table::to_json`]: numbers, booleans, `None` for an empty cell, else text).
pub fn table_rows<'py>(py: Python<'py>, t: &Table) -> PyResult<Bound<'py, PyList>> {
    let json = t.to_json();
    let out = PyList::empty(py);
    for obj in json.as_array().into_iter().flatten() {
        let d = PyDict::new(py);
        for c in &t.columns {
            d.set_item(c, json_to_py(py, obj.get(c).unwrap_or(&Value::Null))?)?;
        }
        out.append(d)?;
    }
    Ok(out)
}

/// A table given from Python: a CSV file (read by the library's reader, as the command reads
/// it) or columns and rows of Python values.
#[derive(FromPyObject)]
pub enum TableArg<'py> {
    /// A CSV file.
    Path(std::path::PathBuf),
    /// Column names and rows of cells.
    Cells(Vec<String>, Vec<Vec<Bound<'py, PyAny>>>),
}

impl TableArg<'_> {
    /// The library table: a file is read as the command reads it; cells are written as the
    /// command writes them (empty for `None` and NaN, `true`/`false`, integers plain, floats in
    /// the shortest form that reads back to the same number).
    pub fn to_table(&self) -> PyResult<Table> {
        match self {
            TableArg::Path(p) => Table::read_csv(p).map_err(crate::err),
            TableArg::Cells(cols, rows) => {
                let mut t = Table::new(cols.iter().cloned());
                for (i, r) in rows.iter().enumerate() {
                    if r.len() != cols.len() {
                        return Err(crate::error(format!(
                            "table row {}: {} cells for {} columns",
                            i + 1,
                            r.len(),
                            cols.len()
                        )));
                    }
                    t.rows.push(r.iter().map(cell).collect::<PyResult<_>>()?);
                }
                Ok(t)
            }
        }
    }
}

fn cell(v: &Bound<'_, PyAny>) -> PyResult<String> {
    if v.is_none() {
        Ok(String::new())
    } else if let Ok(b) = v.cast::<PyBool>() {
        Ok(b.is_true().to_string())
    } else if v.is_instance_of::<PyInt>() {
        Ok(v.str()?.to_string())
    } else if let Ok(f) = v.cast::<PyFloat>() {
        Ok(fmt_f64(f.value()))
    } else {
        Ok(v.str()?.to_string().trim().to_string())
    }
}
