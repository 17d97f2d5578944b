//! Manifests (design.md, "Tables"): a CSV with a `path` column (relative to the manifest's own
//! folder) plus condition and covariate columns, looked up by input file.
//!
//! Columns with a meaning to scoring are consumed rather than carried: `um_per_px` (the row's
//! calibration), `crop_x0, crop_y0, crop_x1, crop_y1` (the row's crop box) and `sample` (the
//! row's sample name). Every other column is carried into the scores table unchanged.

use crate::error::{Error, Result};
use crate::table::Table;
use std::collections::HashMap;
use std::path::{Path, PathBuf};

/// Columns consumed by scoring (not carried through).
pub const CONSUMED: [&str; 7] = [
    "path",
    "sample",
    "um_per_px",
    "crop_x0",
    "crop_y0",
    "crop_x1",
    "crop_y1",
];

/// A manifest read from a file.
#[derive(Debug, Clone)]
pub struct Manifest {
    /// The table as read.
    pub table: Table,
    /// The folder manifest paths are relative to.
    pub dir: PathBuf,
    index: HashMap<PathBuf, usize>,
    /// Per row: the file it was read from and its 1-based line (several manifests merged).
    origin: Vec<(PathBuf, usize)>,
}

pub use crate::safe_out::normalise;

/// Refuses a cell anywhere in `t` that reads as a non-finite number (`NaN`, `inf`,
/// `-Infinity`): a manifest value that is no number must not silently become "no value".
pub fn check_finite(t: &Table) -> Result<()> {
    for (i, r) in t.rows.iter().enumerate() {
        for (c, cell) in t.columns.iter().zip(r) {
            if cell.trim().parse::<f64>().is_ok_and(|v| !v.is_finite()) {
                return Err(Error::column(
                    t.path.as_deref(),
                    c.as_str(),
                    format!(
                        "line {}: `{}` is not a finite number (leave the cell empty when there \
                         is no value)",
                        i + 2,
                        crate::error::clip_line(cell, 40)
                    ),
                ));
            }
        }
    }
    Ok(())
}

impl Manifest {
    /// Reads a manifest; errors name the file and line (missing `path` column, a path listed
    /// twice, an empty path).
    pub fn read(path: &Path) -> Result<Manifest> {
        let table = Table::read_csv(path)?;
        let pc = table.require("path")?;
        let dir = path.parent().map(Path::to_path_buf).unwrap_or_default();
        check_finite(&table)?;
        let mut index = HashMap::new();
        for (i, r) in table.rows.iter().enumerate() {
            if r[pc].is_empty() {
                return Err(Error::parse(path, Some(i + 2), "empty `path`"));
            }
            let key = normalise(&dir.join(&r[pc]));
            if let Some(prev) = index.insert(key, i) {
                return Err(Error::parse(
                    path,
                    Some(i + 2),
                    format!("`{}` is listed twice (also on line {})", r[pc], prev + 2),
                ));
            }
        }
        let origin = (0..table.rows.len())
            .map(|i| (path.to_path_buf(), i + 2))
            .collect();
        Ok(Manifest {
            table,
            dir,
            index,
            origin,
        })
    }

    /// Several manifests as one (e.g. two `synth` folders): the union of their columns (a
    /// column one lacks is empty in its rows), every `path` resolved against its own
    /// manifest's folder. A file listed in two manifests is an error naming both lines.
    pub fn merge(parts: Vec<Manifest>) -> Result<Manifest> {
        if parts.len() == 1 {
            return Ok(parts.into_iter().next().expect("one"));
        }
        let mut columns: Vec<String> = Vec::new();
        for p in &parts {
            for c in &p.table.columns {
                if !columns.contains(c) {
                    columns.push(c.clone());
                }
            }
        }
        let mut table = Table::new(columns.iter().map(String::as_str));
        table.path = parts.first().and_then(|p| p.table.path.clone());
        let pc = table.col("path").expect("every manifest has one");
        let mut index = HashMap::new();
        let mut origin: Vec<(PathBuf, usize)> = Vec::new();
        for p in &parts {
            for i in 0..p.table.rows.len() {
                let mut row: Vec<String> = columns
                    .iter()
                    .map(|c| p.table.get(i, c).unwrap_or("").to_string())
                    .collect();
                let full = p.dir.join(&row[pc]);
                let key = normalise(&full);
                let here = p.origin[i].clone();
                if let Some(prev) = index.insert(key, origin.len()) {
                    let (f, l) = &origin[prev];
                    return Err(Error::parse(
                        &here.0,
                        Some(here.1),
                        format!("`{}` is also listed in {} line {l}", row[pc], f.display()),
                    ));
                }
                row[pc] = full.to_string_lossy().into_owned();
                table.rows.push(row);
                origin.push(here);
            }
        }
        Ok(Manifest {
            table,
            dir: PathBuf::new(),
            index,
            origin,
        })
    }

    /// Where row `row` came from: its file and 1-based line.
    pub fn origin(&self, row: usize) -> (&Path, usize) {
        let (p, l) = &self.origin[row];
        (p, *l)
    }

    /// The row for input file `file`, if listed.
    pub fn lookup(&self, file: &Path) -> Option<usize> {
        self.index.get(&normalise(file)).copied()
    }

    /// The listed files, resolved against the manifest's folder, in manifest order.
    pub fn paths(&self) -> Vec<PathBuf> {
        let pc = self.table.col("path").expect("checked on read");
        self.table
            .rows
            .iter()
            .map(|r| self.dir.join(&r[pc]))
            .collect()
    }

    /// The carried (not consumed) columns, in manifest order.
    pub fn carried_columns(&self) -> Vec<String> {
        self.table
            .columns
            .iter()
            .filter(|c| !CONSUMED.contains(&c.as_str()))
            .cloned()
            .collect()
    }

    /// (column, value) of the carried columns of `row`.
    pub fn carried(&self, row: usize) -> Vec<(String, String)> {
        self.table
            .columns
            .iter()
            .zip(&self.table.rows[row])
            .filter(|(c, _)| !CONSUMED.contains(&c.as_str()))
            .map(|(c, v)| (c.clone(), v.clone()))
            .collect()
    }

    /// A numeric cell (`None` when the column is absent or the cell empty), with an error naming
    /// the file, column and line for a non-number.
    pub fn number(&self, row: usize, column: &str) -> Result<Option<f64>> {
        let Some(c) = self.table.col(column) else {
            return Ok(None);
        };
        let cell = &self.table.rows[row][c];
        crate::table::parse_cell(cell).map_err(|_| {
            let (file, line) = self.origin(row);
            Error::column(
                Some(file),
                column,
                format!("line {line}: `{cell}` is not a number"),
            )
        })
    }

    /// The row's crop box from `crop_x0..crop_y1`, when all four are present.
    pub fn crop(&self, row: usize) -> Result<Option<crate::section::CropBox>> {
        let v: Vec<Option<f64>> = ["crop_x0", "crop_y0", "crop_x1", "crop_y1"]
            .iter()
            .map(|c| self.number(row, c))
            .collect::<Result<_>>()?;
        match v.as_slice() {
            [Some(a), Some(b), Some(c), Some(d)] => {
                if [*a, *b, *c, *d]
                    .iter()
                    .any(|x| *x < 0.0 || x.fract() != 0.0)
                    || c <= a
                    || d <= b
                {
                    let (file, line) = self.origin(row);
                    return Err(Error::column(
                        Some(file),
                        "crop_x0..crop_y1",
                        format!("line {line}: need whole pixels with x0 < x1 and y0 < y1"),
                    ));
                }
                Ok(Some(crate::section::CropBox {
                    x0: *a as u32,
                    y0: *b as u32,
                    x1: *c as u32,
                    y1: *d as u32,
                }))
            }
            [None, None, None, None] => Ok(None),
            _ => {
                let (file, line) = self.origin(row);
                Err(Error::column(
                    Some(file),
                    "crop_x0..crop_y1",
                    format!("line {line}: give all four crop columns or none"),
                ))
            }
        }
    }

    /// The row's `sample` cell, when the column exists and is not empty.
    pub fn sample(&self, row: usize) -> Option<String> {
        self.table
            .get(row, "sample")
            .filter(|s| !s.is_empty())
            .map(str::to_string)
    }
}

/// The warnings about a manifest and the images scored, in words (without the command's
/// `cutface: warning:` prefix): images the manifest does not list (naming the manifest
/// `files`), and manifest rows naming files that were not scored. `score` prints them; the
/// Python package raises them as warnings.
pub fn scoring_warnings(
    m: &Manifest,
    rows: &[crate::scores::ScoreRow],
    files: &[PathBuf],
) -> Vec<String> {
    let mut out = Vec::new();
    let unmatched = rows
        .iter()
        .filter(|r| m.lookup(Path::new(&r.path)).is_none())
        .count();
    if unmatched > 0 {
        let names: Vec<String> = files.iter().map(|p| p.display().to_string()).collect();
        out.push(format!(
            "{unmatched} image(s) are not listed in {}",
            names.join(", ")
        ));
    }
    let scored: std::collections::HashSet<_> =
        rows.iter().map(|r| normalise(Path::new(&r.path))).collect();
    let missing = m
        .paths()
        .iter()
        .filter(|p| !scored.contains(&normalise(p)))
        .count();
    if missing > 0 {
        out.push(format!(
            "{missing} manifest row(s) name files that were not scored"
        ));
    }
    out
}
