//! EDEM CSV exports. **Written from the format's description, not from a real EDEM file**:
//! a header row with names such as `Time [s]`, `ID`, `Position X [m]`, `Radius [mm]`,
//! `Velocity X [m/s]`, units in brackets (or parentheses) converted to SI; lines before the
//! header (export preambles) are skipped; `,`, `;` or tab separated. One file with a `Time`
//! column holds several time steps (rows grouped by time, in file order), or there is one
//! file per time step. Headers that differ are mapped with [`ColumnMap`] (`--columns`).

use super::text::{f64_at, i64_at, id_at};
use super::units::{parse_length, UnitSource};
use super::{FileId, ParticleSnapshot, RawSnapshot, TimestepSel};
use crate::error::{Error, Result};
use std::path::Path;

/// The quantities an EDEM export can have, by `--columns` key.
pub const KEYS: &[&str] = &[
    "id", "x", "y", "z", "radius", "diameter", "type", "vx", "vy", "vz", "time",
];

/// Default header names (compared without unit, case, spaces, `_` and `.`).
fn aliases(key: &str) -> &'static [&'static str] {
    match key {
        "id" => &["id", "particleid"],
        "x" => &["positionx", "posx", "x"],
        "y" => &["positiony", "posy", "y"],
        "z" => &["positionz", "posz", "z"],
        "radius" => &["radius", "physicalradius", "r"],
        "diameter" => &["diameter", "physicaldiameter"],
        "type" => &["type", "particletype", "typeid"],
        "vx" => &["velocityx", "velx", "vx"],
        "vy" => &["velocityy", "vely", "vy"],
        "vz" => &["velocityz", "velz", "vz"],
        "time" => &["time", "t"],
        _ => &[],
    }
}

/// `--columns` mapping: key (see [`KEYS`]) → the header name to use (with or without its unit).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct ColumnMap(pub Vec<(String, String)>);

impl std::str::FromStr for ColumnMap {
    type Err = Error;
    /// Parses `key=Header,key=Header` (e.g. `id=Particle Index,radius=R`).
    fn from_str(s: &str) -> Result<Self> {
        let mut v = Vec::new();
        for part in s.split(',').map(str::trim).filter(|p| !p.is_empty()) {
            let (k, h) = part
                .split_once('=')
                .ok_or_else(|| Error::param("--columns", format!("`{part}` is not key=Header")))?;
            let k = k.trim();
            if !KEYS.contains(&k) {
                return Err(Error::param(
                    "--columns",
                    format!("unknown key `{k}` (keys: {})", KEYS.join(", ")),
                ));
            }
            v.push((k.to_string(), h.trim().to_string()));
        }
        Ok(ColumnMap(v))
    }
}

fn norm(s: &str) -> String {
    s.chars()
        .filter(|c| !matches!(c, ' ' | '_' | '.' | '"' | '\t'))
        .flat_map(char::to_lowercase)
        .collect()
}

/// Splits `Position X [mm]` into (`Position X`, Some(`mm`)).
fn split_unit(h: &str) -> (&str, Option<&str>) {
    let h = h.trim();
    for (o, c) in [('[', ']'), ('(', ')')] {
        if let (Some(a), true) = (h.rfind(o), h.ends_with(c)) {
            return (h[..a].trim(), Some(h[a + 1..h.len() - 1].trim()));
        }
    }
    (h, None)
}

struct Col {
    idx: usize,
    header: String,
    /// Factor to SI for this column's unit (length, velocity or time), when it has one.
    factor: Option<f64>,
}

fn unit_factor(path: &Path, line: usize, key: &str, header: &str, unit: &str) -> Result<f64> {
    let bad = || {
        Error::parse(
            path,
            Some(line),
            format!("column `{header}`: unknown unit `{unit}` for {key}"),
        )
    };
    match key {
        "x" | "y" | "z" | "radius" | "diameter" => parse_length(unit).ok_or_else(bad),
        "vx" | "vy" | "vz" => {
            let (l, t) = unit.split_once('/').ok_or_else(bad)?;
            let t = match t.trim() {
                "s" => 1.0,
                "ms" => 1e-3,
                _ => return Err(bad()),
            };
            Ok(parse_length(l).ok_or_else(bad)? / t)
        }
        "time" => match unit {
            "s" => Ok(1.0),
            "ms" => Ok(1e-3),
            "us" | "µs" => Ok(1e-6),
            _ => Err(bad()),
        },
        _ => Ok(1.0),
    }
}

/// Parses an EDEM CSV export; snapshots are the distinct `Time` values (or the whole file).
pub(crate) fn parse(
    path: &Path,
    text: &str,
    map: &ColumnMap,
    sel: TimestepSel,
) -> Result<Vec<RawSnapshot>> {
    let lines: Vec<&str> = text.lines().collect();
    // The header: the first line naming an x position column (default or mapped).
    let x_names: Vec<String> = match map.0.iter().find(|(k, _)| k == "x") {
        Some((_, h)) => vec![norm(split_unit(h).0)],
        None => aliases("x").iter().map(|s| s.to_string()).collect(),
    };
    let mut found = None;
    for (i, l) in lines.iter().enumerate().take(200) {
        let delim = [',', ';', '\t']
            .into_iter()
            .max_by_key(|d| l.matches(*d).count())
            .unwrap_or(',');
        let cells: Vec<&str> = l.split(delim).collect();
        if cells
            .iter()
            .any(|c| x_names.contains(&norm(split_unit(c).0)))
        {
            found = Some((i, delim, cells));
            break;
        }
    }
    let Some((hl, delim, headers)) = found else {
        return Err(Error::parse(
            path,
            None,
            "no header row with a position column (`Position X [m]`); map the columns with --columns x=...,y=...",
        ));
    };
    let hline = hl + 1;
    let lookup = |key: &str| -> Result<Option<Col>> {
        let want: Vec<String> = match map.0.iter().find(|(k, _)| k == key) {
            Some((_, h)) => vec![norm(h), norm(split_unit(h).0)],
            None => aliases(key).iter().map(|s| s.to_string()).collect(),
        };
        let hit = headers
            .iter()
            .enumerate()
            .find(|(_, h)| want.contains(&norm(h)) || want.contains(&norm(split_unit(h).0)));
        match hit {
            Some((idx, h)) => {
                let (_, unit) = split_unit(h);
                let factor = match unit {
                    Some(u) if !u.is_empty() => Some(unit_factor(path, hline, key, h.trim(), u)?),
                    _ => None,
                };
                Ok(Some(Col {
                    idx,
                    header: h.trim().to_string(),
                    factor,
                }))
            }
            None if map.0.iter().any(|(k, _)| k == key) => Err(Error::parse(
                path,
                Some(hline),
                format!(
                    "--columns {key}=...: no such header (the header has: {})",
                    headers.join(", ")
                ),
            )),
            None => Ok(None),
        }
    };
    let need = |key: &str, c: Option<Col>| -> Result<Col> {
        c.ok_or_else(|| {
            Error::parse(
                path,
                Some(hline),
                format!(
                    "no `{key}` column in the header ({}); map it with --columns {key}=<header>",
                    headers.join(", ")
                ),
            )
        })
    };
    let id = need("id", lookup("id")?)?;
    let x = need("x", lookup("x")?)?;
    let y = need("y", lookup("y")?)?;
    let z = need("z", lookup("z")?)?;
    let (rc, diameter) = match (lookup("radius")?, lookup("diameter")?) {
        (Some(c), _) => (c, false),
        (None, Some(c)) => (c, true),
        _ => {
            return Err(Error::parse(
                path,
                Some(hline),
                format!("no `Radius` or `Diameter` column in the header ({}); map it with --columns radius=<header>", headers.join(", ")),
            ))
        }
    };
    let ty = lookup("type")?;
    let vel = match (lookup("vx")?, lookup("vy")?, lookup("vz")?) {
        (Some(a), Some(b), Some(c)) => Some([a, b, c]),
        _ => None,
    };
    let time = lookup("time")?;
    // Lengths: a unit stated on every length column converts to metres; none stated → the user's
    // --length-unit; a mix is ambiguous.
    let lens = [&x, &y, &z, &rc];
    let stated = lens.iter().filter(|c| c.factor.is_some()).count();
    let unit = if stated == 4 {
        UnitSource::File {
            factor: 1.0,
            name: "header units".into(),
            velocity: Some(1.0),
        }
    } else if stated == 0 {
        UnitSource::Unspecified
    } else {
        return Err(Error::parse(
            path,
            Some(hline),
            "some length columns state a unit and some do not; give every position and size column a unit",
        ));
    };
    let lf = |c: &Col| c.factor.unwrap_or(1.0);
    let ncols = headers.len();
    // Snapshots in order of first appearance of their time.
    let mut snaps: Vec<(Option<f64>, ParticleSnapshot, Vec<String>)> = Vec::new();
    for (i, l) in lines.iter().enumerate().skip(hl + 1) {
        let ln = i + 1;
        if l.trim().is_empty() {
            continue;
        }
        let cells: Vec<&str> = l.split(delim).map(|c| c.trim().trim_matches('"')).collect();
        if cells.len() < ncols {
            return Err(Error::parse(
                path,
                Some(ln),
                format!("{} cells, the header has {ncols}", cells.len()),
            ));
        }
        let t = match &time {
            Some(c) => Some(f64_at(path, ln, &c.header, cells[c.idx])? * lf(c)),
            None => None,
        };
        let k = match snaps.iter().position(|(st, _, _)| *st == t) {
            Some(k) => k,
            None => {
                snaps.push((
                    t,
                    ParticleSnapshot {
                        time_s: t,
                        ..ParticleSnapshot::default()
                    },
                    Vec::new(),
                ));
                snaps.len() - 1
            }
        };
        let (_, p, type_names) = &mut snaps[k];
        p.ids
            .push(FileId(id_at(path, ln, &id.header, cells[id.idx])?));
        p.positions.push([
            f64_at(path, ln, &x.header, cells[x.idx])? * lf(&x),
            f64_at(path, ln, &y.header, cells[y.idx])? * lf(&y),
            f64_at(path, ln, &z.header, cells[z.idx])? * lf(&z),
        ]);
        let r = f64_at(path, ln, &rc.header, cells[rc.idx])? * lf(&rc);
        if r <= 0.0 {
            return Err(Error::parse(
                path,
                Some(ln),
                format!("column `{}`: {r} is not > 0", rc.header),
            ));
        }
        p.radii.push(if diameter { r / 2.0 } else { r });
        if let Some(c) = &ty {
            // EDEM types are often names: numbered 1, 2, ... in order of first appearance.
            let cell = cells[c.idx];
            let v = match i64_at(path, ln, &c.header, cell) {
                Ok(v) => v,
                Err(_) => match type_names.iter().position(|n| n == cell) {
                    Some(j) => j as i64 + 1,
                    None => {
                        type_names.push(cell.to_string());
                        type_names.len() as i64
                    }
                },
            };
            p.types.get_or_insert_with(Vec::new).push(v);
        }
        if let Some([a, b, c]) = &vel {
            p.velocities.get_or_insert_with(Vec::new).push([
                f64_at(path, ln, &a.header, cells[a.idx])? * lf(a),
                f64_at(path, ln, &b.header, cells[b.idx])? * lf(b),
                f64_at(path, ln, &c.header, cells[c.idx])? * lf(c),
            ]);
        }
    }
    if snaps.is_empty() {
        return Err(Error::parse(
            path,
            Some(hline),
            "no data rows after the header",
        ));
    }
    let multi = time.is_some() && snaps.len() > 1;
    let mut out: Vec<RawSnapshot> = snaps
        .into_iter()
        .enumerate()
        .map(|(k, (_, mut p, _))| {
            if multi {
                p.timestep = Some(k as u64);
            }
            RawSnapshot {
                particles: p,
                unit: unit.clone(),
            }
        })
        .collect();
    Ok(match sel {
        TimestepSel::All => out,
        TimestepSel::Last => vec![out.pop().expect("non-empty")],
        TimestepSel::Step(s) if multi => {
            let n = out.len();
            vec![out.into_iter().nth(s as usize).ok_or_else(|| {
                Error::parse(
                    path,
                    None,
                    format!("no time index {s}: the file has {n} times (0..{})", n - 1),
                )
            })?]
        }
        // One snapshot per file: the selector names no time of its own.
        TimestepSel::Step(_) => out,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn units_in_brackets_are_converted() {
        let t = "EDEM export\nTime [s],ID,Position X [mm],Position Y [mm],Position Z [mm],Radius [mm],Velocity X [mm/s],Velocity Y [mm/s],Velocity Z [mm/s]\n\
                 0.1,5,1,2,3,0.25,1000,0,0\n0.1,6,1.5,2,3,0.25,0,0,0\n0.2,5,1,2,3.5,0.25,0,0,0\n0.2,6,1.5,2,3,0.25,0,0,0\n";
        let s = parse(
            Path::new("e.csv"),
            t,
            &ColumnMap::default(),
            TimestepSel::All,
        )
        .unwrap();
        assert_eq!(s.len(), 2);
        let p = &s[1].particles;
        assert_eq!(p.timestep, Some(1));
        assert_eq!(p.time_s, Some(0.2));
        assert!((p.positions[0][2] - 3.5e-3).abs() < 1e-15);
        assert!((p.radii[0] - 2.5e-4).abs() < 1e-15);
        assert!((s[0].particles.velocities.as_ref().unwrap()[0][0] - 1.0).abs() < 1e-12);
    }

    #[test]
    fn column_mapping() {
        let t = "PID;PX;PY;PZ;D\n1;0;0;0;0.5\n";
        let m: ColumnMap = "id=PID,x=PX,y=PY,z=PZ,diameter=D".parse().unwrap();
        let s = parse(Path::new("e.csv"), t, &m, TimestepSel::Last).unwrap();
        assert_eq!(s[0].particles.radii, vec![0.25]);
        assert_eq!(s[0].unit, UnitSource::Unspecified);
        assert!("bogus=1".parse::<ColumnMap>().is_err());
    }
}
