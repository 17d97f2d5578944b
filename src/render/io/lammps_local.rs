//! LAMMPS / LIGGGHTS `dump local`: per-snapshot lists of pairs (`ITEM: NUMBER OF ENTRIES`,
//! `ITEM: ENTRIES <columns>`). cutface's simulator writes its intact bonds as
//! `ITEM: ENTRIES batom1 batom2 btype`; `compute property/local patom1 patom2` gives contact
//! pairs, often dumped as `c_pp[1] c_pp[2]`. The two id columns are named by the user
//! (`--bond-columns`) or found: `batom1 batom2`, `patom1 patom2`, `atom1 atom2`, else the first
//! two columns when they are `c_X[1] c_X[2]` of one compute.
//!
//! A bond is broken when a `broken` column is non-zero, an `intact` column is zero, or a
//! `btype`/`type` column is ≤ 0 (LAMMPS sets a broken bond's type to 0); otherwise intact.

use super::lammps::{blocks, Block};
use super::text::{f64_at, id_at};
use super::{Bond, FileId};
use crate::error::{Error, Result};
use std::path::Path;

/// The two id columns of `b` (indices).
fn id_columns(path: &Path, b: &Block, chosen: Option<&(String, String)>) -> Result<(usize, usize)> {
    let pos = |n: &str| b.columns.iter().position(|c| c == n);
    let cols = b.columns.join(" ");
    if let Some((a, c)) = chosen {
        return match (pos(a), pos(c)) {
            (Some(i), Some(j)) => Ok((i, j)),
            _ => Err(Error::parse(
                path,
                Some(b.header_line),
                format!("--bond-columns {a},{c}: not both in `ITEM: ENTRIES {cols}`"),
            )),
        };
    }
    for (a, c) in [
        ("batom1", "batom2"),
        ("patom1", "patom2"),
        ("atom1", "atom2"),
    ] {
        if let (Some(i), Some(j)) = (pos(a), pos(c)) {
            return Ok((i, j));
        }
    }
    if b.columns.len() >= 2 {
        let (a, c) = (&b.columns[0], &b.columns[1]);
        if let (Some(sa), Some(sc)) = (a.strip_suffix("[1]"), c.strip_suffix("[2]")) {
            if sa == sc && sa.starts_with("c_") {
                return Ok((0, 1));
            }
        }
    }
    Err(Error::parse(
        path,
        Some(b.header_line),
        format!("cannot tell which columns of `ITEM: ENTRIES {cols}` are the two particle ids; pass --bond-columns A,B"),
    ))
}

/// Parses the bonds of the snapshot at `timestep` (or the only snapshot when the particles
/// have no time step).
pub(crate) fn parse(
    path: &Path,
    text: &str,
    chosen: Option<&(String, String)>,
    timestep: Option<u64>,
) -> Result<Vec<Bond>> {
    let lines: Vec<&str> = text.lines().collect();
    let all = blocks(
        path,
        &mut super::lines::Slice(&lines),
        "ENTRIES",
        "NUMBER OF ENTRIES",
    )?;
    let b = match timestep {
        Some(t) => all.iter().find(|b| b.timestep == Some(t)).ok_or_else(|| {
            let have: Vec<String> = all
                .iter()
                .filter_map(|b| b.timestep.map(|t| t.to_string()))
                .take(10)
                .collect();
            Error::parse(
                path,
                None,
                format!(
                    "no bonds snapshot at the particles' timestep {t} (the file has: {})",
                    have.join(", ")
                ),
            )
        })?,
        None if all.len() == 1 => &all[0],
        None => {
            return Err(Error::parse(
                path,
                None,
                format!(
                    "{} bond snapshots but the particle file has no time step to match",
                    all.len()
                ),
            ))
        }
    };
    let (ia, ib) = id_columns(path, b, chosen)?;
    let pos = |n: &str| b.columns.iter().position(|c| c == n);
    let broken = pos("broken");
    let intact = pos("intact");
    let btype = pos("btype").or_else(|| pos("type"));
    let nc = b.columns.len();
    let mut out = Vec::with_capacity(b.count);
    for k in 0..b.count {
        let ln = b.first_row + k + 1;
        let t: Vec<&str> = lines[b.first_row + k].split_whitespace().collect();
        if t.len() != nc {
            return Err(Error::parse(
                path,
                Some(ln),
                format!("{} values, but `ITEM: ENTRIES` names {nc} columns", t.len()),
            ));
        }
        let a = FileId(id_at(path, ln, &b.columns[ia], t[ia])?);
        let c = FileId(id_at(path, ln, &b.columns[ib], t[ib])?);
        let ok = if let Some(j) = broken {
            f64_at(path, ln, "broken", t[j])? == 0.0
        } else if let Some(j) = intact {
            f64_at(path, ln, "intact", t[j])? != 0.0
        } else if let Some(j) = btype {
            f64_at(path, ln, &b.columns[j], t[j])? > 0.0
        } else {
            true
        };
        out.push(Bond {
            a,
            b: c,
            intact: ok,
        });
    }
    Ok(out)
}
