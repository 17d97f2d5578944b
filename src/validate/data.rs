//! Measurements in: any cutface table (scores, forces) or the user's CSV, split into
//! condition, covariate and observable columns.

use crate::error::{Error, Result};
use crate::model::{is_observable_name, norm_key, parse_value, RowsView, Vars};
use crate::table::Table;
use std::collections::HashMap;
use std::path::{Path, PathBuf};

/// Condition columns used when none are given and the table has them.
pub const DEFAULT_CONDITIONS: &[&str] = &["test", "tool", "blade_angle_deg", "feed_m_s", "rpm"];

/// Columns that are never covariates (bookkeeping of the scores and forces tables).
pub const BOOKKEEPING: &[&str] = &[
    "sample",
    // The count of values a summary row stands for (the study's 30 sections per tool).
    "n",
    "source",
    "path",
    "status",
    "error",
    "valid_columns",
    "crop_x0",
    "crop_y0",
    "crop_x1",
    "crop_y1",
    "piece",
    "event",
    "group",
    "rsk",
    "rku",
    "tilt_deg",
];

/// Which columns play which role. `None` means "the default".
#[derive(Debug, Clone, Default)]
pub struct Roles {
    /// Condition columns (default: those of [`DEFAULT_CONDITIONS`] the table has, then those
    /// of `model_conditions` it has).
    pub conditions: Option<Vec<String>>,
    /// Columns the model itself reads as conditions (a DEM model's scenario column and `[map]`
    /// columns: [`ModelSpec::condition_columns`](crate::model::ModelSpec::condition_columns)),
    /// added to the default conditions when the table has them — a table with
    /// `pull_speed_m_s` mapped to `tension.pull_speed_m_s` holds tensile tests at two speeds,
    /// not one test measured twice. Ignored when `conditions` is given.
    pub model_conditions: Vec<String>,
    /// Covariate columns (default: every other numeric column that is neither an observable,
    /// nor bookkeeping or a figure of the scores/forces tables, nor an uncertainty `*_sd`).
    pub covariates: Option<Vec<String>>,
    /// Observable columns (default: every column named like an observable).
    pub observables: Option<Vec<String>>,
}

/// Measured rows ready for validation.
#[derive(Debug, Clone)]
pub struct Dataset {
    /// The file, when read from one.
    pub path: Option<PathBuf>,
    /// Rows in the table.
    pub n_table_rows: usize,
    /// Rows with `status = failed`, excluded.
    pub failed_rows: usize,
    /// Rows excluded for other reasons: (file line, reason).
    pub excluded: Vec<(usize, String)>,
    /// File line of each kept row.
    pub lines: Vec<usize>,
    /// Condition column names.
    pub conditions: Vec<String>,
    /// Condition values (join keys) per condition id, `cond_keys[id][c]`: stored once per
    /// distinct condition, not per row (a large table has few conditions and many rows).
    pub cond_keys: Vec<Vec<String>>,
    /// Condition id per row.
    pub cond_index: Vec<usize>,
    /// Label per condition id (`tool=a blade_angle_deg=30 ...`).
    pub cond_labels: Vec<String>,
    /// Covariate column names.
    pub covariates: Vec<String>,
    /// Numeric conditions and covariates per row.
    pub vars: Vars,
    /// Observable columns present.
    pub observables: Vec<String>,
    /// Values per observable per row (NaN = empty cell).
    pub y: Vec<Vec<f64>>,
    /// Per-row uncertainty per observable, from a `<observable>_sd` column.
    pub sd: Vec<Option<Vec<f64>>>,
}

/// The kept rows of a table, by index.
struct Kept<'a, C: Cells> {
    t: &'a C,
    keep: &'a [usize],
}

impl<'a, C: Cells> Kept<'a, C> {
    fn rows(&self) -> impl Iterator<Item = Row<'a>> + '_ {
        self.keep.iter().map(|&i| self.t.row(i))
    }
}

/// Text cells by row and column: a [`Table`], or the compact store [`Dataset::read`] uses.
trait Cells {
    fn columns(&self) -> &[String];
    fn path(&self) -> Option<&Path>;
    fn n_rows(&self) -> usize;
    fn row(&self, i: usize) -> Row<'_>;
}

/// One row's cells, indexable by column (`r[c]` is the cell's text).
#[derive(Clone, Copy)]
enum Row<'a> {
    Strings(&'a [String]),
    /// `ends[c]` is the end of cell `c` in `buf`; cell 0 starts at `start`.
    Packed {
        buf: &'a str,
        start: usize,
        ends: &'a [usize],
    },
}

impl std::ops::Index<usize> for Row<'_> {
    type Output = str;
    fn index(&self, c: usize) -> &str {
        match *self {
            Row::Strings(r) => &r[c],
            Row::Packed { buf, start, ends } => {
                let s = if c == 0 { start } else { ends[c - 1] };
                &buf[s..ends[c]]
            }
        }
    }
}

impl Cells for Table {
    fn columns(&self) -> &[String] {
        &self.columns
    }
    fn path(&self) -> Option<&Path> {
        self.path.as_deref()
    }
    fn n_rows(&self) -> usize {
        self.rows.len()
    }
    fn row(&self, i: usize) -> Row<'_> {
        Row::Strings(&self.rows[i])
    }
}

/// A table's cells in one buffer (see [`Dataset::read`]).
struct Compact {
    path: PathBuf,
    columns: Vec<String>,
    buf: String,
    ends: Vec<usize>,
}

impl Cells for Compact {
    fn columns(&self) -> &[String] {
        &self.columns
    }
    fn path(&self) -> Option<&Path> {
        Some(&self.path)
    }
    fn n_rows(&self) -> usize {
        self.ends.len() / self.columns.len().max(1)
    }
    fn row(&self, i: usize) -> Row<'_> {
        let k = self.columns.len();
        let start = if i == 0 { 0 } else { self.ends[i * k - 1] };
        Row::Packed {
            buf: &self.buf,
            start,
            ends: &self.ends[i * k..(i + 1) * k],
        }
    }
}

fn col<C: Cells>(t: &C, name: &str) -> Option<usize> {
    t.columns().iter().position(|c| c == name)
}

fn require<C: Cells>(t: &C, name: &str) -> Result<usize> {
    col(t, name).ok_or_else(|| {
        Error::column(
            t.path(),
            name,
            format!("missing (the table has: {})", t.columns().join(", ")),
        )
    })
}

impl Dataset {
    /// Reads a table file.
    ///
    /// The cells are held compactly (one text buffer and an offset per cell, ≈ 8 bytes per
    /// cell beyond the text) rather than as a [`Table`] of strings (≈ 56 bytes per cell), so a
    /// large measurement file costs little more than its size.
    pub fn read(path: &Path, roles: &Roles) -> Result<Dataset> {
        let bytes = std::fs::read(path).map_err(|e| Error::io(path, e))?;
        let mut c = Compact {
            path: path.to_path_buf(),
            columns: Vec::new(),
            buf: String::new(),
            ends: Vec::new(),
        };
        c.columns = crate::table::parse_csv_records(path, &bytes, |rec| {
            for cell in rec.iter() {
                c.buf.push_str(cell.trim());
                c.ends.push(c.buf.len());
            }
        })?;
        drop(bytes);
        Self::build(&c, roles)
    }

    /// Splits `t` into roles.
    pub fn from_table(t: &Table, roles: &Roles) -> Result<Dataset> {
        Self::build(t, roles)
    }

    /// The unmeasured conditions of `validate --probe` (`Options::probe`): `t`'s rows as
    /// conditions only, with the measurements' covariates, every measured condition column
    /// required, and any other column the model reads as a condition (`model_conditions`: a
    /// DEM model's `[map]` column the measured tests lack, such as a cut's blade angle beside
    /// tensile tests). `conditions` are the user's condition columns, as for the measurements.
    pub fn probe_from(
        t: &Table,
        measured: &Dataset,
        conditions: Option<Vec<String>>,
        model_conditions: Vec<String>,
    ) -> Result<Dataset> {
        let roles = Roles {
            conditions,
            model_conditions,
            covariates: Some(measured.covariates.clone()),
            observables: Some(Vec::new()),
        };
        let probe = Self::from_table(t, &roles)?;
        if let Some(c) = measured
            .conditions
            .iter()
            .find(|c| !probe.conditions.contains(c))
        {
            return Err(Error::column(
                t.path.as_deref(),
                c,
                "is missing: a condition of the measurements, which every probe row needs",
            ));
        }
        Ok(probe)
    }

    fn build<C: Cells>(t: &C, roles: &Roles) -> Result<Dataset> {
        let path = t.path().map(Path::to_path_buf);
        let p = path.as_deref();
        let conditions: Vec<String> = match &roles.conditions {
            Some(c) => {
                for x in c {
                    require(t, x)?;
                }
                c.clone()
            }
            None => {
                let mut c: Vec<String> = Vec::new();
                for x in DEFAULT_CONDITIONS
                    .iter()
                    .copied()
                    .chain(roles.model_conditions.iter().map(String::as_str))
                {
                    if col(t, x).is_some() && !c.iter().any(|y| y == x) {
                        c.push(x.to_string());
                    }
                }
                c
            }
        };
        if conditions.is_empty() {
            return Err(Error::column(
                p,
                DEFAULT_CONDITIONS.join(", "),
                "no condition column (give --condition COLUMN)",
            ));
        }
        let observables: Vec<String> = match &roles.observables {
            Some(o) => {
                for x in o {
                    require(t, x)?;
                }
                o.clone()
            }
            None => t
                .columns()
                .iter()
                .filter(|c| is_observable_name(c))
                .cloned()
                .collect(),
        };
        // Which rows are kept.
        let status = col(t, "status");
        let mut failed = 0;
        let mut excluded = Vec::new();
        let mut keep = Vec::new();
        let cc: Vec<usize> = conditions
            .iter()
            .map(|c| col(t, c).expect("checked"))
            .collect();
        let test_col = conditions.iter().position(|c| c == "test").map(|k| cc[k]);
        for (i, r) in (0..t.n_rows()).map(|i| (i, t.row(i))) {
            if status.is_some_and(|s| r[s].trim().eq_ignore_ascii_case("failed")) {
                failed += 1;
                continue;
            }
            // With a `test` column (rows of several protocols, e.g. a DEM model's cut and
            // tensile test) an empty condition cell means "does not apply to this test".
            if let Some(&c) = cc
                .iter()
                .find(|&&c| r[c].trim().is_empty() && (test_col.is_none() || Some(c) == test_col))
            {
                excluded.push((i + 2, format!("empty condition `{}`", t.columns()[c])));
                continue;
            }
            keep.push(i);
        }
        // The kept rows by index: a copy of a large table would double the peak memory.
        let sub = Kept { t, keep: &keep };
        let lines: Vec<usize> = keep.iter().map(|i| i + 2).collect();
        let col_err = |name: &str, row: usize, cell: &str| {
            Error::column(
                p,
                name,
                format!("line {}: `{cell}` is not a number", lines[row]),
            )
        };
        let numeric = |name: &str| -> Result<Vec<f64>> {
            let c = require(sub.t, name)?;
            sub.rows()
                .enumerate()
                .map(|(i, r)| match parse_value(&r[c]) {
                    Ok(v) => Ok(v.unwrap_or(f64::NAN)),
                    Err(_) => Err(col_err(name, i, &r[c])),
                })
                .collect()
        };
        let is_num = |name: &str| {
            let c = col(sub.t, name).expect("column");
            let mut any = false;
            for r in sub.rows() {
                match crate::table::parse_cell(&r[c]) {
                    Ok(Some(_)) => any = true,
                    Ok(None) => {}
                    Err(_) => return false,
                }
            }
            any
        };
        let covariates: Vec<String> = match &roles.covariates {
            Some(c) => c.clone(),
            None => t
                .columns()
                .iter()
                .filter(|c| {
                    !conditions.contains(c)
                        && !observables.contains(c)
                        && !is_observable_name(c)
                        && !BOOKKEEPING.contains(&c.as_str())
                        && !crate::scores::FIGURE_COLUMNS.contains(&c.as_str())
                        && !super::forces::FORCE_COLUMNS.contains(&c.as_str())
                        && !c.ends_with("_sd")
                        && !c.ends_with("_se")
                        && is_num(c)
                })
                .cloned()
                .collect(),
        };
        let n = keep.len();
        let mut vars = Vars::new(n);
        for c in &conditions {
            if is_num(c) {
                vars.set(c, numeric(c)?);
            }
        }
        for c in &covariates {
            vars.set(c, numeric(c)?);
        }
        let mut y = Vec::new();
        let mut sd = Vec::new();
        for o in &observables {
            y.push(numeric(o)?);
            let sdc = format!("{o}_sd");
            sd.push(if col(t, &sdc).is_some() {
                Some(numeric(&sdc)?)
            } else {
                None
            });
        }
        let mut ids: HashMap<Vec<String>, usize> = HashMap::new();
        let mut cond_keys: Vec<Vec<String>> = Vec::new();
        let mut cond_labels = Vec::new();
        let mut key = Vec::with_capacity(cc.len());
        let cond_index = sub
            .rows()
            .map(|r| {
                key.clear();
                key.extend(cc.iter().map(|&c| norm_key(&r[c])));
                if let Some(&k) = ids.get(&key) {
                    return k;
                }
                let k = cond_keys.len();
                cond_labels.push(
                    conditions
                        .iter()
                        .zip(&key)
                        .map(|(c, x)| format!("{c}={x}"))
                        .collect::<Vec<_>>()
                        .join(" "),
                );
                cond_keys.push(key.clone());
                ids.insert(key.clone(), k);
                k
            })
            .collect();
        Ok(Dataset {
            path,
            n_table_rows: t.n_rows(),
            failed_rows: failed,
            excluded,
            lines,
            conditions,
            cond_keys,
            cond_index,
            cond_labels,
            covariates,
            vars,
            observables,
            y,
            sd,
        })
    }

    /// Number of kept rows.
    pub fn n_rows(&self) -> usize {
        self.lines.len()
    }

    /// Number of distinct conditions.
    pub fn n_conditions(&self) -> usize {
        self.cond_labels.len()
    }

    /// The rows as a model sees them when it is prepared, with `vars` (a copy of
    /// [`Dataset::vars`] the model may add to).
    pub fn rows_view<'a>(&'a self, vars: &'a mut Vars) -> RowsView<'a> {
        RowsView {
            vars,
            conditions: &self.conditions,
            cond_keys: &self.cond_keys,
            cond_index: &self.cond_index,
            lines: &self.lines,
        }
    }

    /// Index of observable `name`.
    pub fn observable(&self, name: &str) -> Option<usize> {
        self.observables.iter().position(|o| o == name)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn roles_from_a_scores_like_table() {
        let csv = "sample,source,path,tool,rpm,cut_index,moisture_pct,ra_c_um,h1_tip_breakage,status,error\n\
                   a,image,a.png,modular,600,1,80,2.5,false,ok,\n\
                   b,image,b.png,modular,600,2,,3.0,true,ok,\n\
                   c,image,c.png,conventional,600,3,82,,false,failed,no stalk\n\
                   d,image,d.png,,600,4,82,1.0,false,ok,\n";
        let t = Table::parse_csv(Path::new("s.csv"), csv.as_bytes()).unwrap();
        let d = Dataset::from_table(&t, &Roles::default()).unwrap();
        assert_eq!(d.conditions, ["tool", "rpm"]);
        assert_eq!(d.covariates, ["cut_index", "moisture_pct"]);
        assert_eq!(d.observables, ["ra_c_um", "h1_tip_breakage"]);
        assert_eq!(d.failed_rows, 1);
        assert_eq!(d.excluded, [(5, "empty condition `tool`".to_string())]);
        assert_eq!(d.n_rows(), 2);
        assert_eq!(d.n_conditions(), 1);
        assert_eq!(d.y[1], [0.0, 1.0]);
        assert!(d
            .vars
            .get(d.vars.index("moisture_pct").unwrap(), 1)
            .is_nan());
    }

    #[test]
    fn the_models_own_condition_columns_join_the_defaults_when_present() {
        let csv = "test,pull_speed_m_s,peak_force_n\ntension,0.2,6\ntension,0.02,5\n";
        let t = Table::parse_csv(Path::new("m.csv"), csv.as_bytes()).unwrap();
        let d = Dataset::from_table(&t, &Roles::default()).unwrap();
        assert_eq!(d.conditions, ["test"]);
        assert_eq!(d.n_conditions(), 1);
        let model = Roles {
            // `test` twice (a default and the model's scenario column), `feed_m_s` absent.
            model_conditions: vec!["test".into(), "pull_speed_m_s".into(), "feed_m_s".into()],
            ..Roles::default()
        };
        let d = Dataset::from_table(&t, &model).unwrap();
        assert_eq!(d.conditions, ["test", "pull_speed_m_s"]);
        assert_eq!(d.n_conditions(), 2);
        // `conditions` given: exactly those.
        let exact = Roles {
            conditions: Some(vec!["test".into()]),
            ..model
        };
        assert_eq!(
            Dataset::from_table(&t, &exact).unwrap().conditions,
            ["test"]
        );
    }

    #[test]
    fn figure_columns_of_the_scores_table_are_not_covariates() {
        let figs = crate::scores::FIGURE_COLUMNS;
        let mut header = vec!["sample", "source", "path", "tool", "moisture_pct"];
        header.extend(figs.iter());
        header.extend(["status", "error"]);
        let row: Vec<String> = header
            .iter()
            .map(|h| match *h {
                "tool" => "a".into(),
                "status" => "ok".into(),
                "sample" | "source" | "path" | "error" | "calibration" | "channel" | "polarity" => {
                    "x".into()
                }
                "h1_tip_breakage" | "h2_incomplete" | "h3_oblique" => "false".into(),
                _ => "1.5".into(),
            })
            .collect();
        let csv = format!("{}\n{}\n", header.join(","), row.join(","));
        let t = Table::parse_csv(Path::new("s.csv"), csv.as_bytes()).unwrap();
        let d = Dataset::from_table(&t, &Roles::default()).unwrap();
        assert_eq!(d.covariates, ["moisture_pct"]);
        assert!(d.observables.contains(&"ra_c_um".to_string()));
        assert!(d.observables.contains(&"h1_tip_breakage".to_string()));
    }

    #[test]
    fn bad_cell_names_line_and_column() {
        let csv = "tool,peak_radial_n\na,1\na,x\n";
        let t = Table::parse_csv(Path::new("f.csv"), csv.as_bytes()).unwrap();
        let e = Dataset::from_table(&t, &Roles::default())
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("f.csv") && e.contains("peak_radial_n") && e.contains("line 3"),
            "{e}"
        );
    }
}
