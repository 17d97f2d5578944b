//! Tables, the contract between modules (design.md, "Tables"): CSV in and out, JSON out,
//! atomic writes.
//!
//! A [`Table`] is a header plus rows of text cells. Every command that writes a table writes it
//! through [`Table::write_csv`] / [`Table::write_json`] (temp file + rename), and every command
//! that takes a table reads it with [`Table::read_csv`], so any table can be read back by any
//! command.

use crate::error::{Error, Result};
use std::io::Write;
use std::path::{Path, PathBuf};

/// A table of text cells with named columns.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Table {
    /// Column names, in order.
    pub columns: Vec<String>,
    /// Rows; each has exactly `columns.len()` cells.
    pub rows: Vec<Vec<String>>,
    /// The file it was read from, for error messages.
    pub path: Option<PathBuf>,
}

impl Table {
    /// Tables with the union of their columns (first-seen order, `status, error` last), rows in
    /// order, missing cells empty.
    pub fn unite(tables: &[Table]) -> Table {
        let tail = ["status", "error"];
        let mut cols: Vec<String> = Vec::new();
        for t in tables {
            for c in &t.columns {
                if !cols.contains(c) && !tail.contains(&c.as_str()) {
                    cols.push(c.clone());
                }
            }
        }
        if tables
            .iter()
            .any(|t| t.columns.iter().any(|c| tail.contains(&c.as_str())))
        {
            cols.extend(tail.iter().map(|s| s.to_string()));
        }
        let mut out = Table::new(cols.clone());
        for t in tables {
            let map: Vec<Option<usize>> = cols.iter().map(|c| t.col(c)).collect();
            for r in &t.rows {
                out.rows.push(
                    map.iter()
                        .map(|m| m.map(|i| r[i].clone()).unwrap_or_default())
                        .collect(),
                );
            }
        }
        out
    }

    /// An empty table with the given columns.
    pub fn new<S: Into<String>>(columns: impl IntoIterator<Item = S>) -> Self {
        Table {
            columns: columns.into_iter().map(Into::into).collect(),
            rows: Vec::new(),
            path: None,
        }
    }

    /// Reads a CSV file with a header row. Header names are trimmed; a row with a different
    /// number of cells than the header is an error naming the file and line; a UTF-8 BOM is
    /// skipped; blank lines are ignored.
    pub fn read_csv(path: &Path) -> Result<Table> {
        let bytes = std::fs::read(path).map_err(|e| Error::io(path, e))?;
        Self::parse_csv(path, &bytes)
    }

    /// Parses CSV bytes (see [`Table::read_csv`]); `path` is used only in messages.
    pub fn parse_csv(path: &Path, bytes: &[u8]) -> Result<Table> {
        let mut rows = Vec::new();
        let columns = parse_csv_records(path, bytes, |rec| {
            rows.push(rec.iter().map(|c| c.trim().to_string()).collect());
        })?;
        Ok(Table {
            columns,
            rows,
            path: Some(path.to_path_buf()),
        })
    }

    /// Index of column `name`.
    pub fn col(&self, name: &str) -> Option<usize> {
        self.columns.iter().position(|c| c == name)
    }

    /// Index of column `name`, or an error naming the table and the column.
    pub fn require(&self, name: &str) -> Result<usize> {
        self.col(name).ok_or_else(|| {
            Error::column(
                self.path.as_deref(),
                name,
                format!("missing (the table has: {})", self.columns.join(", ")),
            )
        })
    }

    /// The cell at `row`, column `name` (None when the column does not exist).
    pub fn get(&self, row: usize, name: &str) -> Option<&str> {
        self.col(name).map(|c| self.rows[row][c].as_str())
    }

    /// Appends a column filled with `fill`; returns its index. An existing column is reused.
    pub fn add_column(&mut self, name: &str, fill: &str) -> usize {
        if let Some(i) = self.col(name) {
            return i;
        }
        self.columns.push(name.to_string());
        for r in &mut self.rows {
            r.push(fill.to_string());
        }
        self.columns.len() - 1
    }

    /// Appends a row given as (column, value) pairs; columns not named are left empty and
    /// names not in the table are an error (a programming error, so it panics).
    ///
    /// # Panics
    /// When a name is not a column of the table.
    pub fn push_named(&mut self, cells: &[(&str, String)]) {
        let mut row = vec![String::new(); self.columns.len()];
        for (k, v) in cells {
            let i = self
                .col(k)
                .unwrap_or_else(|| panic!("push_named: no column `{k}`"));
            row[i] = v.clone();
        }
        self.rows.push(row);
    }

    /// Parses column `name` as numbers: an empty cell (or `NA`) is `None`;
    /// anything else that is not a finite number is an error naming the column, the line and
    /// the cell.
    pub fn f64_column(&self, name: &str) -> Result<Vec<Option<f64>>> {
        let c = self.require(name)?;
        self.rows
            .iter()
            .enumerate()
            .map(|(i, r)| {
                parse_cell(&r[c]).map_err(|_| {
                    Error::column(
                        self.path.as_deref(),
                        name,
                        format!("line {}: `{}` is not a number", i + 2, r[c]),
                    )
                })
            })
            .collect()
    }

    /// Whether every non-empty cell of column `name` parses as a number (and at least one does).
    pub fn is_numeric(&self, name: &str) -> bool {
        let Some(c) = self.col(name) else {
            return false;
        };
        let mut any = false;
        for r in &self.rows {
            match parse_cell(&r[c]) {
                Ok(Some(_)) => any = true,
                Ok(None) => {}
                Err(NotANumber) => return false,
            }
        }
        any
    }

    /// The table as CSV bytes (header + rows, `\n` line ends).
    pub fn to_csv_bytes(&self) -> Vec<u8> {
        let mut w = csv::WriterBuilder::new()
            .terminator(csv::Terminator::Any(b'\n'))
            .from_writer(Vec::new());
        w.write_record(&self.columns).expect("writing to memory");
        for r in &self.rows {
            w.write_record(r).expect("writing to memory");
        }
        w.into_inner().expect("writing to memory")
    }

    /// The table as a JSON array of objects; cells that parse as numbers become numbers,
    /// `true`/`false` become booleans, empty cells become `null`.
    pub fn to_json(&self) -> serde_json::Value {
        let rows = self
            .rows
            .iter()
            .map(|r| {
                let mut m = serde_json::Map::new();
                for (k, v) in self.columns.iter().zip(r) {
                    m.insert(k.clone(), json_cell(v));
                }
                serde_json::Value::Object(m)
            })
            .collect();
        serde_json::Value::Array(rows)
    }

    /// Writes the table as CSV, atomically.
    pub fn write_csv(&self, path: &Path) -> Result<()> {
        write_atomic(path, &self.to_csv_bytes())
    }

    /// Writes the table as pretty JSON, atomically.
    pub fn write_json(&self, path: &Path) -> Result<()> {
        let mut s = serde_json::to_string_pretty(&self.to_json()).expect("JSON of strings");
        s.push('\n');
        write_atomic(path, s.as_bytes())
    }
}

/// Parses CSV bytes with the rules of [`Table::read_csv`] (BOM skipped, header names trimmed and
/// unique, blank lines ignored, ragged rows refused naming the line), handing each row to `row`
/// as it is read; returns the header. `path` is used only in messages.
pub fn parse_csv_records(
    path: &Path,
    bytes: &[u8],
    mut row: impl FnMut(&csv::StringRecord),
) -> Result<Vec<String>> {
    let bytes = bytes.strip_prefix(b"\xEF\xBB\xBF").unwrap_or(bytes);
    if bytes.iter().all(|b| b.is_ascii_whitespace()) {
        return Err(Error::parse(path, None, "empty table (no header row)"));
    }
    let mut rdr = csv::ReaderBuilder::new()
        .has_headers(true)
        .flexible(true)
        .from_reader(bytes);
    let headers = rdr
        .headers()
        .map_err(|e| Error::parse(path, Some(1), format!("bad header: {e}")))?
        .iter()
        .map(|h| h.trim().to_string())
        .collect::<Vec<_>>();
    for (i, h) in headers.iter().enumerate() {
        if h.is_empty() {
            return Err(Error::parse(
                path,
                Some(1),
                format!("column {} has an empty name", i + 1),
            ));
        }
        if headers[..i].contains(h) {
            return Err(Error::parse(
                path,
                Some(1),
                format!("column `{h}` appears twice"),
            ));
        }
    }
    for rec in rdr.records() {
        let rec = rec.map_err(|e| {
            let line = e.position().map(|p| p.line() as usize);
            Error::parse(path, line, format!("bad CSV: {e}"))
        })?;
        let line = rec.position().map(|p| p.line() as usize);
        if rec.len() == 1 && rec.get(0).is_some_and(|c| c.trim().is_empty()) {
            continue;
        }
        if rec.len() != headers.len() {
            return Err(Error::parse(
                path,
                line,
                format!(
                    "row has {} cells, the header has {}",
                    rec.len(),
                    headers.len()
                ),
            ));
        }
        if let Some((c, cell)) = headers
            .iter()
            .zip(rec.iter())
            .find(|(_, cell)| is_non_finite(cell))
        {
            return Err(Error::column(
                Some(path),
                c.as_str(),
                format!(
                    "line {}: `{}` is not a finite number (leave the cell empty when there is no \
                     value)",
                    line.unwrap_or(0),
                    crate::error::clip_line(cell.trim(), 40)
                ),
            ));
        }
        row(&rec);
    }
    Ok(headers)
}

/// Whether a cell reads as a number that is not finite (`NaN`, `inf`, `-Infinity`, `1e999`):
/// in any table cutface reads that is an error naming the cell, never a missing value (an
/// empty cell, or `NA`, is the missing value; cutface writes non-finite figures as empty cells).
pub fn is_non_finite(cell: &str) -> bool {
    let t = cell.trim();
    // Cheap first test: a non-finite float spells n(an), i(nf) or has an exponent.
    t.bytes()
        .any(|b| matches!(b, b'n' | b'N' | b'i' | b'I' | b'e' | b'E'))
        && t.parse::<f64>().is_ok_and(|v| !v.is_finite())
}

/// A cell that is not a finite number (see [`parse_cell`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct NotANumber;

/// Parses one cell: `Ok(None)` for empty / NA, `Err` for non-numbers, NaN and infinities.
pub fn parse_cell(s: &str) -> std::result::Result<Option<f64>, NotANumber> {
    let t = s.trim();
    if t.is_empty() || t.eq_ignore_ascii_case("na") {
        return Ok(None);
    }
    match t.parse::<f64>() {
        Ok(v) if v.is_finite() => Ok(Some(v)),
        _ => Err(NotANumber),
    }
}

fn json_cell(v: &str) -> serde_json::Value {
    if v.is_empty() {
        return serde_json::Value::Null;
    }
    if v == "true" || v == "false" {
        return serde_json::Value::Bool(v == "true");
    }
    if let Ok(Some(x)) = parse_cell(v) {
        // Integers stay integers so ids and counts read naturally.
        if let Ok(i) = v.parse::<i64>() {
            return serde_json::Value::from(i);
        }
        if let Some(n) = serde_json::Number::from_f64(x) {
            return serde_json::Value::Number(n);
        }
    }
    serde_json::Value::String(v.to_string())
}

/// Formats a float for a table cell: shortest round-trip form (with an exponent below 10⁻⁴ and
/// from 10¹⁶ on), empty for non-finite values (a NaN is never written as if it were a result).
pub fn fmt_f64(v: f64) -> String {
    if !v.is_finite() {
        String::new()
    } else if v != 0.0 && (v.abs() < 1e-4 || v.abs() >= 1e16) {
        // Rust's plain `{}` never uses an exponent: 1e-24 would print 24 zeros.
        format!("{v:e}")
    } else {
        format!("{v}")
    }
}

/// Formats an optional float (None → empty cell).
pub fn fmt_opt(v: Option<f64>) -> String {
    v.map(fmt_f64).unwrap_or_default()
}

/// Writes `bytes` to `path` atomically: a temporary file in the same folder, flushed and
/// synced, then renamed over `path`. A reader never sees a half-written file, and a failure
/// leaves any previous file in place. Parent folders are created. The path is first checked by
/// the output guard ([`crate::safe_out::check`]: never an input, a link, a FIFO or a device;
/// never an existing file unless allowed), and the file gets the usual mode (0666 less the
/// umask).
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    crate::safe_out::check(path)?;
    let dir = match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    };
    std::fs::create_dir_all(&dir).map_err(|e| Error::io(&dir, e))?;
    let mut tmp = tempfile::Builder::new()
        .prefix(".cutface-")
        .suffix(".tmp")
        .tempfile_in(&dir)
        .map_err(|e| Error::io(&dir, e))?;
    tmp.write_all(bytes).map_err(|e| Error::io(path, e))?;
    persist_atomic(tmp, path)
}

/// Moves a finished temporary file (written in `path`'s folder) into place as [`write_atomic`]
/// does: the output guard first, the usual file mode (temporary files are created 0600),
/// synced, renamed.
pub fn persist_atomic(tmp: tempfile::NamedTempFile, path: &Path) -> Result<()> {
    crate::safe_out::check(path)?;
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        tmp.as_file()
            .set_permissions(std::fs::Permissions::from_mode(crate::safe_out::file_mode()))
            .map_err(|e| Error::io(path, e))?;
    }
    tmp.as_file().sync_all().map_err(|e| Error::io(path, e))?;
    tmp.persist(path).map_err(|e| Error::io(path, e.error))?;
    crate::safe_out::record(path);
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn csv_round_trip_and_json_types() {
        let mut t = Table::new(["a", "b", "c"]);
        t.rows.push(vec!["1".into(), "x,y".into(), String::new()]);
        t.rows.push(vec!["2.5".into(), "true".into(), "NA".into()]);
        let bytes = t.to_csv_bytes();
        let back = Table::parse_csv(Path::new("t.csv"), &bytes).unwrap();
        assert_eq!(back.columns, t.columns);
        assert_eq!(back.rows, t.rows);
        assert_eq!(back.f64_column("c").unwrap(), [None, None]);
        // A non-finite number in any cell is an error naming file, column and line.
        for bad in ["NaN", " -inf", "Infinity", "1e999"] {
            t.rows[1][2] = bad.into();
            let e = Table::parse_csv(Path::new("t.csv"), &t.to_csv_bytes())
                .unwrap_err()
                .to_string();
            let want = format!(
                "t.csv: column `c`: line 3: `{}` is not a finite number",
                bad.trim()
            );
            assert!(e.starts_with(&want), "{e}");
        }
        for fine in ["1e300", "nano", "info", "e", "NA"] {
            assert!(!is_non_finite(fine), "{fine}");
        }
        let j = t.to_json();
        assert_eq!(j[0]["a"], serde_json::json!(1));
        assert_eq!(j[0]["b"], serde_json::json!("x,y"));
        assert_eq!(j[0]["c"], serde_json::Value::Null);
        assert_eq!(j[1]["a"], serde_json::json!(2.5));
        assert_eq!(j[1]["b"], serde_json::json!(true));
    }

    #[test]
    fn numbers_round_trip_and_tiny_ones_use_an_exponent() {
        assert_eq!(fmt_f64(2.5), "2.5");
        assert_eq!(fmt_f64(1.4e-24), "1.4e-24");
        assert_eq!(fmt_f64(0.0), "0");
        assert_eq!(fmt_f64(f64::NAN), "");
        for v in [1.0 / 3.0, 6.02e23, -7.5e-9, 123456.789] {
            assert_eq!(fmt_f64(v).parse::<f64>().unwrap(), v);
        }
    }

    #[test]
    fn ragged_row_names_file_and_line() {
        let e = Table::parse_csv(Path::new("m.csv"), b"a,b\n1,2\n3\n").unwrap_err();
        assert_eq!(e.to_string(), "m.csv:3: row has 1 cells, the header has 2");
    }

    #[test]
    fn non_numeric_cell_names_column_and_line() {
        let t = Table::parse_csv(Path::new("m.csv"), b"x\n1\nabc\n").unwrap();
        let e = t.f64_column("x").unwrap_err().to_string();
        assert!(
            e.contains("m.csv") && e.contains("`x`") && e.contains("line 3") && e.contains("abc"),
            "{e}"
        );
        assert!(t.require("y").unwrap_err().to_string().contains("missing"));
    }

    #[test]
    fn atomic_write_replaces_and_leaves_no_temp() {
        let d = tempfile::tempdir().unwrap();
        let p = d.path().join("sub/out.csv");
        write_atomic(&p, b"one").unwrap();
        write_atomic(&p, b"two").unwrap();
        assert_eq!(std::fs::read(&p).unwrap(), b"two");
        let n = std::fs::read_dir(p.parent().unwrap()).unwrap().count();
        assert_eq!(n, 1);
    }
}
