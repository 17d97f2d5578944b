//! LAMMPS / LIGGGHTS `dump custom` text: snapshots one after another, each a set of `ITEM:`
//! blocks in any order (LAMMPS writes `UNITS` and `TIME` before `TIMESTEP`) closed by
//! `ITEM: ATOMS <columns>` and `NUMBER OF ATOMS` rows. Rows are keyed on `id`, in any order;
//! coordinates are `x y z`, unwrapped `xu yu zu`, or scaled `xs ys zs` / `xsu ysu zsu`
//! mapped through the (orthogonal or triclinic) box; sizes are `radius` or `diameter`.
//! LIGGGHTS ends every line with a space, which is ignored.
//!
//! The structure parser ([`blocks`]) is shared with `dump local` ([`super::lammps_local`]).

use super::lines::{FileLines, LineSource, Slice};
use super::text::{f64_at, i64_at, id_at};
use super::units::{lammps_style, UnitSource};
use super::{FileId, ParticleSnapshot, RawSnapshot, TimestepSel};
use crate::error::{Error, Result};
use std::path::Path;

/// The simulation box of one snapshot (`ITEM: BOX BOUNDS`), with triclinic tilts.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub(crate) struct DumpBox {
    pub lo: [f64; 3],
    pub hi: [f64; 3],
    /// Tilt factors xy, xz, yz (zero for orthogonal boxes).
    pub tilt: [f64; 3],
}

impl DumpBox {
    /// Maps scaled (fractional) coordinates to box coordinates.
    pub fn unscale(&self, s: [f64; 3]) -> [f64; 3] {
        let l = [
            self.hi[0] - self.lo[0],
            self.hi[1] - self.lo[1],
            self.hi[2] - self.lo[2],
        ];
        let [xy, xz, yz] = self.tilt;
        [
            self.lo[0] + s[0] * l[0] + s[1] * xy + s[2] * xz,
            self.lo[1] + s[1] * l[1] + s[2] * yz,
            self.lo[2] + s[2] * l[2],
        ]
    }
}

/// One snapshot's header and where its rows are.
#[derive(Debug, Clone, Default)]
pub(crate) struct Block {
    pub timestep: Option<u64>,
    pub time: Option<f64>,
    pub units: Option<String>,
    pub bbox: Option<DumpBox>,
    /// Column names of the `ATOMS` / `ENTRIES` header.
    pub columns: Vec<String>,
    /// 1-based line of the `ITEM: ATOMS` / `ITEM: ENTRIES` header.
    pub header_line: usize,
    /// 0-based index of the first row line, and the row count.
    pub first_row: usize,
    pub count: usize,
    /// Byte offset of the first row line (for reading the rows in a second pass).
    pub offset: u64,
}

/// Splits a dump file into snapshots. `data_item` is `ATOMS` or `ENTRIES`, `count_item`
/// `NUMBER OF ATOMS` or `NUMBER OF ENTRIES`. Checks the structure (counts, truncation) of every
/// snapshot, not the numbers. Walks the lines forward once, releasing them as it goes, so a
/// [`FileLines`](super::lines::FileLines) source holds a few lines at a time.
pub(crate) fn blocks(
    path: &Path,
    lines: &mut dyn LineSource,
    data_item: &str,
    count_item: &str,
) -> Result<Vec<Block>> {
    let mut out = Vec::new();
    let mut cur = Block::default();
    let mut count: Option<(usize, usize)> = None; // (count, line)
    let mut i = 0;
    let value_line = |lines: &mut dyn LineSource, i: usize, what: &str| -> Result<String> {
        match lines.line(i)? {
            Some(l) if !l.trim_start().starts_with("ITEM:") && !l.trim().is_empty() => {
                Ok(l.trim().to_string())
            }
            Some(_) => Err(Error::parse(
                path,
                Some(i + 1),
                format!("missing the value of `ITEM: {what}`"),
            )),
            None => Err(Error::parse(
                path,
                Some(lines.count()),
                format!("truncated: the file ends where the value of `ITEM: {what}` should be"),
            )),
        }
    };
    while let Some(line) = lines.line(i)? {
        let line = line.trim().to_string();
        lines.release(i);
        if line.is_empty() {
            i += 1;
            continue;
        }
        let Some(item) = line.strip_prefix("ITEM:") else {
            return Err(Error::parse(
                path,
                Some(i + 1),
                format!("expected an `ITEM:` line, found `{}`", clip(&line)),
            ));
        };
        let item = item.trim();
        if item == "TIMESTEP" {
            let v = value_line(lines, i + 1, item)?;
            cur.timestep = Some(v.parse().map_err(|_| {
                Error::parse(
                    path,
                    Some(i + 2),
                    format!("TIMESTEP `{}` is not a non-negative integer", clip(&v)),
                )
            })?);
            i += 2;
        } else if item == "TIME" {
            let v = value_line(lines, i + 1, item)?;
            cur.time = Some(f64_at(path, i + 2, "TIME", &v)?);
            i += 2;
        } else if item == "UNITS" {
            let v = value_line(lines, i + 1, item)?;
            if !super::units::LAMMPS_STYLES.contains(&v.as_str()) {
                return Err(Error::parse(
                    path,
                    Some(i + 2),
                    format!(
                        "UNITS `{}` is not a LAMMPS unit style ({})",
                        clip(&v),
                        super::units::LAMMPS_STYLES.join(", ")
                    ),
                ));
            }
            cur.units = Some(v);
            i += 2;
        } else if item == count_item {
            let v = value_line(lines, i + 1, item)?;
            let c = v.parse::<usize>().map_err(|_| {
                Error::parse(
                    path,
                    Some(i + 2),
                    format!("{count_item} `{}` is not a non-negative integer", clip(&v)),
                )
            })?;
            count = Some((c, i + 2));
            i += 2;
        } else if let Some(rest) = item.strip_prefix("BOX BOUNDS") {
            let triclinic = rest.split_whitespace().any(|w| w == "xy");
            let mut lo = [0.0; 3];
            let mut hi = [0.0; 3];
            let mut tilt = [0.0; 3];
            for d in 0..3 {
                let v = value_line(lines, i + 1 + d, "BOX BOUNDS")?;
                let t: Vec<&str> = v.split_whitespace().collect();
                let want = if triclinic { 3 } else { 2 };
                if t.len() < want {
                    return Err(Error::parse(
                        path,
                        Some(i + 2 + d),
                        format!("BOX BOUNDS line has {} values, expected {want}", t.len()),
                    ));
                }
                lo[d] = f64_at(path, i + 2 + d, "BOX BOUNDS", t[0])?;
                hi[d] = f64_at(path, i + 2 + d, "BOX BOUNDS", t[1])?;
                if triclinic {
                    tilt[d] = f64_at(path, i + 2 + d, "BOX BOUNDS", t[2])?;
                }
            }
            if triclinic {
                // The file gives bounding-box bounds; recover the box (LAMMPS `dump` doc).
                let [xy, xz, yz] = tilt;
                lo[0] -= 0f64.min(xy).min(xz).min(xy + xz);
                hi[0] -= 0f64.max(xy).max(xz).max(xy + xz);
                lo[1] -= 0f64.min(yz);
                hi[1] -= 0f64.max(yz);
            }
            cur.bbox = Some(DumpBox { lo, hi, tilt });
            i += 4;
        } else if let Some(rest) = item.strip_prefix(data_item) {
            let Some((c, _)) = count else {
                return Err(Error::parse(
                    path,
                    Some(i + 1),
                    format!("`ITEM: {data_item}` before any `ITEM: {count_item}`"),
                ));
            };
            cur.columns = rest.split_whitespace().map(str::to_string).collect();
            if cur.columns.is_empty() {
                return Err(Error::parse(
                    path,
                    Some(i + 1),
                    format!("`ITEM: {data_item}` names no columns"),
                ));
            }
            cur.header_line = i + 1;
            cur.first_row = i + 1;
            cur.count = c;
            let what = if data_item == "ATOMS" {
                "atom"
            } else {
                "entry"
            };
            for k in 0..c {
                let j = i + 1 + k;
                let bad = match lines.line(j)? {
                    None => {
                        return Err(Error::parse(
                            path,
                            Some(lines.count()),
                            format!(
                                "truncated snapshot{}: {count_item} is {c} but the file ends after {k} {what} rows",
                                ts(cur.timestep)
                            ),
                        ))
                    }
                    Some(l) => l.trim_start().starts_with("ITEM:") || l.trim().is_empty(),
                };
                if bad {
                    return Err(Error::parse(
                        path,
                        Some(j + 1),
                        format!(
                            "wrong {what} count in snapshot{}: {count_item} is {c} but only {k} rows follow the header",
                            ts(cur.timestep)
                        ),
                    ));
                }
                if k == 0 {
                    cur.offset = lines.offset(j);
                }
                lines.release(j);
            }
            let next = i + 1 + c;
            if let Some(l) = lines.line(next)? {
                let l = l.trim();
                if !l.is_empty() && !l.starts_with("ITEM:") {
                    return Err(Error::parse(
                        path,
                        Some(next + 1),
                        format!(
                            "wrong {what} count in snapshot{}: {count_item} is {c} but more rows follow",
                            ts(cur.timestep)
                        ),
                    ));
                }
            }
            // `ITEM: UNITS` is written with the first snapshot only; it holds for the rest.
            let units = cur.units.clone();
            out.push(std::mem::take(&mut cur));
            cur.units = units;
            count = None;
            i = next;
        } else {
            // An item we do not use (e.g. `ELAPSED`): skip its value lines.
            i += 1;
            while lines
                .line(i)?
                .is_some_and(|l| !l.trim_start().starts_with("ITEM:"))
            {
                lines.release(i);
                i += 1;
            }
        }
    }
    let n = lines.count();
    if count.is_some() || cur.timestep.is_some() || cur.time.is_some() {
        return Err(Error::parse(
            path,
            Some(n),
            format!(
                "truncated snapshot{}: the file ends before `ITEM: {data_item}`",
                ts(cur.timestep)
            ),
        ));
    }
    if out.is_empty() {
        return Err(Error::parse(
            path,
            None,
            format!("no `ITEM: {data_item}` snapshot in the file"),
        ));
    }
    Ok(out)
}

fn ts(t: Option<u64>) -> String {
    t.map(|t| format!(" at timestep {t}")).unwrap_or_default()
}

pub(crate) fn clip(s: &str) -> String {
    if s.chars().count() > 40 {
        format!("{}…", s.chars().take(40).collect::<String>())
    } else {
        s.to_string()
    }
}

/// Picks snapshots by time step.
pub(crate) fn select<'a>(
    path: &Path,
    blocks: &'a [Block],
    sel: TimestepSel,
) -> Result<Vec<&'a Block>> {
    Ok(match sel {
        TimestepSel::All => blocks.iter().collect(),
        TimestepSel::Last => vec![blocks.last().expect("blocks() returns at least one")],
        TimestepSel::Step(t) => match blocks.iter().find(|b| b.timestep == Some(t)) {
            Some(b) => vec![b],
            None => {
                let have: Vec<String> = blocks
                    .iter()
                    .filter_map(|b| b.timestep.map(|t| t.to_string()))
                    .take(10)
                    .collect();
                return Err(Error::parse(
                    path,
                    None,
                    format!(
                        "no snapshot at timestep {t} (the file has: {})",
                        have.join(", ")
                    ),
                ));
            }
        },
    })
}

/// Parses the selected snapshots of a `dump custom` text (lengths in file units).
pub(crate) fn parse(path: &Path, text: &str, sel: TimestepSel) -> Result<Vec<RawSnapshot>> {
    let lines: Vec<&str> = text.lines().collect();
    let all = blocks(path, &mut Slice(&lines), "ATOMS", "NUMBER OF ATOMS")?;
    select(path, &all, sel)?
        .into_iter()
        .map(|b| snapshot(path, &lines[b.first_row..b.first_row + b.count], b))
        .collect()
}

/// The selected snapshots of a `dump custom` file, parsed one at a time: a first pass checks
/// the structure of every snapshot (as [`parse`] does) and keeps only each one's header and
/// byte offset; each snapshot's rows are then read when it is asked for. Memory is one
/// snapshot, whatever the number in the file.
pub(crate) struct DumpSnapshots {
    path: std::path::PathBuf,
    selected: std::vec::IntoIter<Block>,
}

impl DumpSnapshots {
    /// Checks the structure of `path` and selects its snapshots.
    pub fn open(path: &Path, sel: TimestepSel) -> Result<Self> {
        let all = blocks(
            path,
            &mut FileLines::open(path)?,
            "ATOMS",
            "NUMBER OF ATOMS",
        )?;
        let selected: Vec<Block> = select(path, &all, sel)?.into_iter().cloned().collect();
        Ok(DumpSnapshots {
            path: path.to_path_buf(),
            selected: selected.into_iter(),
        })
    }

    /// Snapshots not yet returned.
    pub fn remaining(&self) -> usize {
        self.selected.len()
    }
}

impl Iterator for DumpSnapshots {
    type Item = Result<RawSnapshot>;
    fn next(&mut self) -> Option<Self::Item> {
        let b = self.selected.next()?;
        Some(
            super::lines::read_lines_at(&self.path, b.offset, b.count).and_then(|rows| {
                let rows: Vec<&str> = rows.iter().map(String::as_str).collect();
                snapshot(&self.path, &rows, &b)
            }),
        )
    }
}

/// One snapshot from its block header and its row lines (`rows[k]` is file line
/// `b.first_row + k + 1`).
fn snapshot(path: &Path, rows: &[&str], b: &Block) -> Result<RawSnapshot> {
    let col = |names: &[&str]| -> Option<usize> {
        names
            .iter()
            .find_map(|n| b.columns.iter().position(|c| c == n))
    };
    let hl = Some(b.header_line);
    let cols = b.columns.join(" ");
    let id = col(&["id"])
        .ok_or_else(|| Error::parse(path, hl, format!("no `id` column in `ITEM: ATOMS {cols}`")))?;
    // Coordinates: plain, unwrapped, scaled, scaled-unwrapped (first found wins).
    let sets: [(&[&str; 3], bool); 4] = [
        (&["x", "y", "z"], false),
        (&["xu", "yu", "zu"], false),
        (&["xs", "ys", "zs"], true),
        (&["xsu", "ysu", "zsu"], true),
    ];
    let (xyz, scaled) = sets
        .iter()
        .find_map(|(names, scaled)| {
            let c: Option<Vec<usize>> = names.iter().map(|n| col(&[n])).collect();
            c.map(|c| ([c[0], c[1], c[2]], *scaled))
        })
        .ok_or_else(|| {
            Error::parse(
                path,
                hl,
                format!(
                    "no coordinate columns (x y z, xu yu zu or xs ys zs) in `ITEM: ATOMS {cols}`"
                ),
            )
        })?;
    let (rcol, diameter) = match (col(&["radius"]), col(&["diameter"])) {
        (Some(r), _) => (r, false),
        (None, Some(d)) => (d, true),
        _ => {
            return Err(Error::parse(
                path,
                hl,
                format!("no `radius` or `diameter` column in `ITEM: ATOMS {cols}`"),
            ))
        }
    };
    let bbox = if scaled {
        let bx = b.bbox.ok_or_else(|| {
            Error::parse(
                path,
                hl,
                "scaled coordinates but no `ITEM: BOX BOUNDS` in the snapshot",
            )
        })?;
        // Scaled coordinates through a box of no size would put every particle on one plane
        // or point.
        if let Some(d) =
            (0..3).find(|&d| !(bx.hi[d] - bx.lo[d] > 0.0 && (bx.hi[d] - bx.lo[d]).is_finite()))
        {
            return Err(Error::parse(
                path,
                hl,
                format!(
                    "scaled coordinates but the box has no size along {} ({} to {})",
                    ["x", "y", "z"][d],
                    bx.lo[d],
                    bx.hi[d]
                ),
            ));
        }
        Some(bx)
    } else {
        None
    };
    let tcol = col(&["type"]);
    let vcol: Option<Vec<usize>> = ["vx", "vy", "vz"].iter().map(|n| col(&[n])).collect();
    let nc = b.columns.len();
    let mut p = ParticleSnapshot {
        timestep: b.timestep,
        time_s: b.time,
        types: tcol.map(|_| Vec::with_capacity(b.count)),
        velocities: vcol.as_ref().map(|_| Vec::with_capacity(b.count)),
        ..ParticleSnapshot::default()
    };
    let mut toks: Vec<&str> = Vec::with_capacity(nc);
    let mut seen = std::collections::HashSet::with_capacity(b.count);
    debug_assert_eq!(rows.len(), b.count, "one line per row");
    for (k, row) in rows.iter().enumerate() {
        let ln = b.first_row + k + 1; // 1-based line number
        toks.clear();
        toks.extend(row.split_whitespace());
        if toks.len() != nc {
            return Err(Error::parse(
                path,
                Some(ln),
                format!(
                    "{} values, but `ITEM: ATOMS` names {nc} columns",
                    toks.len()
                ),
            ));
        }
        let name = |c: usize| b.columns[c].as_str();
        let pid = FileId(id_at(path, ln, "id", toks[id])?);
        if !seen.insert(pid) {
            return Err(Error::parse(
                path,
                Some(ln),
                format!("atom id {} appears twice in the snapshot", pid.0),
            ));
        }
        p.ids.push(pid);
        let mut q = [0.0; 3];
        for d in 0..3 {
            q[d] = f64_at(path, ln, name(xyz[d]), toks[xyz[d]])?;
        }
        if let Some(bx) = &bbox {
            q = bx.unscale(q);
        }
        p.positions.push(q);
        let r = f64_at(path, ln, name(rcol), toks[rcol])?;
        if r <= 0.0 {
            return Err(Error::parse(
                path,
                Some(ln),
                format!("column `{}`: {r} is not > 0", name(rcol)),
            ));
        }
        p.radii.push(if diameter { r / 2.0 } else { r });
        if let (Some(t), Some(tc)) = (p.types.as_mut(), tcol) {
            t.push(i64_at(path, ln, "type", toks[tc])?);
        }
        if let (Some(v), Some(vc)) = (p.velocities.as_mut(), vcol.as_ref()) {
            let mut w = [0.0; 3];
            for d in 0..3 {
                w[d] = f64_at(path, ln, name(vc[d]), toks[vc[d]])?;
            }
            v.push(w);
        }
    }
    let unit = b
        .units
        .as_deref()
        .map(lammps_style)
        .unwrap_or(UnitSource::Unspecified);
    Ok(RawSnapshot { particles: p, unit })
}

#[cfg(test)]
mod tests {
    use super::*;

    const TRI: &str =
        "ITEM: TIMESTEP\n5\nITEM: NUMBER OF ATOMS\n1\nITEM: BOX BOUNDS xy xz yz pp pp pp\n\
        0 2 1\n0 1 0\n0 1 0\nITEM: ATOMS id xs ys zs diameter\n1 0.5 1 0 0.2\n";

    #[test]
    fn triclinic_scaled_coordinates() {
        // Box: xlo_bound = 0 (min(0, xy=1, 0, 1) = 0), xhi_bound = 2 → xhi = 2 − 1 = 1; lx = 1.
        // x = 0 + 0.5·1 + 1·xy(=1) = 1.5; y = 1.
        let s = parse(Path::new("t"), TRI, TimestepSel::Last).unwrap();
        let p = &s[0].particles;
        assert_eq!(p.positions[0], [1.5, 1.0, 0.0]);
        assert_eq!(p.radii[0], 0.1);
        assert_eq!(p.timestep, Some(5));
    }

    /// A dump of `frames` snapshots of 30 atoms, atom `i` of frame `t` at (i, t, 0) µm·10.
    fn many(frames: usize) -> String {
        let mut s = String::new();
        for t in 0..frames {
            s.push_str(&format!(
                "ITEM: TIMESTEP\n{}\nITEM: NUMBER OF ATOMS\n30\nITEM: BOX BOUNDS pp pp pp\n\
                 0 1\n0 1\n0 1\nITEM: ATOMS id x y z radius\n",
                10 * t
            ));
            for i in 0..30 {
                s.push_str(&format!("{} {}e-5 {}e-5 0 2.5e-4\n", i + 1, i, t));
            }
        }
        s
    }

    #[test]
    fn streamed_snapshots_equal_the_parsed_ones_and_hold_a_few_lines() {
        let text = many(50);
        let dir = tempfile::tempdir().unwrap();
        let f = dir.path().join("m.dump");
        std::fs::write(&f, &text).unwrap();
        for sel in [TimestepSel::All, TimestepSel::Last, TimestepSel::Step(120)] {
            let whole = parse(&f, &text, sel).unwrap();
            let d = DumpSnapshots::open(&f, sel).unwrap();
            assert_eq!(d.remaining(), whole.len());
            let streamed: Vec<RawSnapshot> = d.collect::<Result<_>>().unwrap();
            assert_eq!(streamed.len(), whole.len());
            for (a, b) in streamed.iter().zip(&whole) {
                let (a, b) = (&a.particles, &b.particles);
                assert_eq!(a.timestep, b.timestep);
                assert_eq!(a.ids, b.ids);
                assert_eq!(a.positions, b.positions);
                assert_eq!(a.radii, b.radii);
            }
        }
        // The structure pass over 50 × 39 lines holds a few lines at a time (at most an item
        // line and the values after it: 4 for BOX BOUNDS, plus the next), not the file.
        let mut src = FileLines::new(&f, text.as_bytes());
        assert_eq!(
            blocks(&f, &mut src, "ATOMS", "NUMBER OF ATOMS")
                .unwrap()
                .len(),
            50
        );
        assert!(src.peak_held() <= 5, "{}", src.peak_held());
        // A row that is not a number in snapshot 40 is that snapshot's error, naming its line;
        // the 39 before it are read.
        let bad = text.replacen("1 0e-5 39e-5 0 2.5e-4", "1 0e-5 x 0 2.5e-4", 1);
        std::fs::write(&f, &bad).unwrap();
        let got: Vec<Result<RawSnapshot>> =
            DumpSnapshots::open(&f, TimestepSel::All).unwrap().collect();
        assert!(got[..39].iter().all(|r| r.is_ok()));
        let e = got[39].as_ref().unwrap_err().to_string();
        assert!(e.contains(&format!(":{}:", 39 * 39 + 10)), "{e}");
    }
}
