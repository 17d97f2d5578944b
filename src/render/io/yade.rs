//! Yade `export.text` / `export.textExt`: a `#format x_y_z_r[_matId|_attrs]` first line,
//! optional `# ` comment lines, then one tab-separated line per sphere in body order (6
//! significant digits). Yade writes no ids: a sphere's id is its 0-based line index, unless an
//! `_attrs` file's comment line names the columns and one is `id`. `matId` becomes the type; a
//! `fixed` (or `clamped`) attribute, 0/1 or true/false, marks the particles a clamp holds.
//! Yade has no unit system: lengths are in the units of the script (`--length-unit`).

use super::text::{bool_at, f64_at, i64_at, id_at};
use super::units::UnitSource;
use super::{FileId, ParticleSnapshot, RawSnapshot};
use crate::error::{Error, Result};
use std::path::Path;

/// Parses a Yade text export.
pub(crate) fn parse(path: &Path, text: &str) -> Result<RawSnapshot> {
    let mut lines = text
        .lines()
        .enumerate()
        .filter(|(_, l)| !l.trim().is_empty());
    let (_, first) = lines
        .next()
        .ok_or_else(|| Error::parse(path, None, "empty file"))?;
    let fmt = first
        .trim()
        .strip_prefix("#format")
        .map(str::trim)
        .ok_or_else(|| {
            Error::parse(
                path,
                Some(1),
                "a Yade export starts with `#format x_y_z_r...`",
            )
        })?;
    let base: Vec<String> = match fmt {
        "x_y_z_r" => vec!["x", "y", "z", "r"],
        "x_y_z_r_matId" => vec!["x", "y", "z", "r", "matId"],
        "x_y_z_r_attrs" => vec!["x", "y", "z", "r"],
        other => {
            return Err(Error::parse(
                path,
                Some(1),
                format!("unsupported Yade format `{other}` (expected x_y_z_r, x_y_z_r_matId or x_y_z_r_attrs)"),
            ))
        }
    }
    .into_iter()
    .map(String::from)
    .collect();
    let attrs = fmt == "x_y_z_r_attrs";
    let mut names: Option<Vec<String>> = None;
    let mut p = ParticleSnapshot::default();
    let mut types = Vec::new();
    let mut vels = Vec::new();
    let mut fixed = Vec::new();
    let mut ids_from_col = Vec::new();
    let mut cols: Option<Vec<String>> = None;
    for (i, line) in lines {
        let ln = i + 1;
        let l = line.trim();
        if let Some(c) = l.strip_prefix('#') {
            // A comment; in `_attrs` files it conventionally names the columns.
            if attrs && names.is_none() && cols.is_none() {
                let n: Vec<String> = c.split_whitespace().map(String::from).collect();
                if n.len() >= 4 && n[..4] == ["x", "y", "z", "r"] {
                    names = Some(n);
                }
            }
            continue;
        }
        let t: Vec<&str> = l.split_whitespace().collect();
        let cols = cols.get_or_insert_with(|| match &names {
            Some(n) if n.len() == t.len() => n.clone(),
            _ => {
                let mut c = base.clone();
                for k in c.len()..t.len() {
                    c.push(format!("attr{}", k - 3));
                }
                c
            }
        });
        if t.len() != cols.len() {
            return Err(Error::parse(
                path,
                Some(ln),
                format!(
                    "{} values, expected {} ({})",
                    t.len(),
                    cols.len(),
                    cols.join(" ")
                ),
            ));
        }
        let col = |n: &str| cols.iter().position(|c| c == n);
        let mut q = [0.0; 3];
        for d in 0..3 {
            q[d] = f64_at(path, ln, &cols[d], t[d])?;
        }
        let r = f64_at(path, ln, "r", t[3])?;
        if r <= 0.0 {
            return Err(Error::parse(
                path,
                Some(ln),
                format!("column `r`: {r} is not > 0"),
            ));
        }
        p.positions.push(q);
        p.radii.push(r);
        if let Some(j) = col("id") {
            ids_from_col.push(FileId(id_at(path, ln, "id", t[j])?));
        }
        if let Some(j) = col("matId").or_else(|| col("type")) {
            types.push(i64_at(path, ln, &cols[j], t[j])?);
        }
        if let Some(j) = col("fixed").or_else(|| col("clamped")) {
            fixed.push(bool_at(path, ln, &cols[j], t[j])?);
        }
        if let (Some(a), Some(b), Some(c)) = (col("vx"), col("vy"), col("vz")) {
            vels.push([
                f64_at(path, ln, "vx", t[a])?,
                f64_at(path, ln, "vy", t[b])?,
                f64_at(path, ln, "vz", t[c])?,
            ]);
        }
    }
    let n = p.positions.len();
    p.ids = if ids_from_col.len() == n && n > 0 {
        ids_from_col
    } else {
        (0..n as u64).map(FileId).collect()
    };
    if types.len() == n && n > 0 {
        p.types = Some(types);
    }
    if vels.len() == n && n > 0 {
        p.velocities = Some(vels);
    }
    if fixed.len() == n && n > 0 {
        p.fixed = Some(fixed);
    }
    Ok(RawSnapshot {
        particles: p,
        unit: UnitSource::Unspecified,
    })
}
