//! VTK legacy ASCII files, version 3.0 (Yade `VTKExporter.exportSpheres`: points plus
//! `SCALARS radius`, no `VERTICES`, a trailing dot in the header) and 5.1 (LIGGGHTS
//! `dump custom/vtk`: the VTK-9 cell layout with `OFFSETS`/`CONNECTIVITY`, per-point fields in
//! a `FIELD` block). Datasets `POLYDATA` and `UNSTRUCTURED_GRID`.
//!
//! Particles are the points; the radius is a point array `radius` (or `diameter`), the id an
//! `id` array (else the 0-based point index), the type `type`, the velocity `v`/`vel`/`velocity`.
//! Two-point `LINES` cells are bonds, with an `intact` or `broken` cell array when present.
//! VTK has no unit system (`--length-unit`).

use super::text::{f64_at, i64_at, id_at};
use super::units::UnitSource;
use super::{Bond, FileId, LengthUnit, ParticleSnapshot, RawSnapshot};
use crate::error::{Error, Result};
use std::path::Path;

/// A named array of text tokens (with their 1-based lines), parsed on use so that a
/// non-finite value in an array cutface does not read is no error.
#[derive(Debug, Clone)]
pub(crate) struct Array<'a> {
    pub name: String,
    pub ncomp: usize,
    pub toks: Vec<(&'a str, usize)>,
}

impl Array<'_> {
    pub fn tuples(&self) -> usize {
        self.toks.len() / self.ncomp.max(1)
    }
    pub fn f64s(&self, path: &Path) -> Result<Vec<f64>> {
        self.toks
            .iter()
            .map(|(t, l)| f64_at(path, *l, &self.name, t))
            .collect()
    }
}

/// Points, point/cell arrays and line cells of a VTK dataset (legacy or XML).
#[derive(Debug, Clone, Default)]
pub(crate) struct Mesh<'a> {
    pub points: Option<Array<'a>>,
    pub point_data: Vec<Array<'a>>,
    pub cell_data: Vec<Array<'a>>,
    /// Two-point line cells: (point a, point b, cell index in the cell-data order).
    pub lines: Vec<(usize, usize, usize)>,
    /// Total cells (for checking cell-data sizes).
    pub cells: usize,
    /// 1-based line of the dataset, for messages.
    pub line: usize,
}

fn find<'b, 'a>(arrs: &'b [Array<'a>], names: &[&str]) -> Option<&'b Array<'a>> {
    names
        .iter()
        .find_map(|n| arrs.iter().find(|a| a.name.eq_ignore_ascii_case(n)))
}

impl<'a> Mesh<'a> {
    /// The points as a snapshot, their two-point line cells as bonds (file length units);
    /// shared by the legacy VTK and the VTP reader, which differ only in how they find the
    /// arrays.
    pub fn snapshot(&self, path: &Path) -> Result<RawSnapshot> {
        let mut p = self.particles(path)?;
        if !self.lines.is_empty() {
            let lb = self.line_bonds(path)?;
            let n = p.len();
            if let Some(&(a, b, _)) = lb.iter().find(|&&(a, b, _)| a >= n || b >= n) {
                return Err(Error::parse(
                    path,
                    None,
                    format!("a bond line names point {} beyond the {n} points", a.max(b)),
                ));
            }
            p.bonds = Some(
                lb.into_iter()
                    .map(|(a, b, intact)| Bond {
                        a: p.ids[a],
                        b: p.ids[b],
                        intact,
                    })
                    .collect(),
            );
        }
        Ok(RawSnapshot {
            particles: p,
            unit: UnitSource::Unspecified,
        })
    }
    fn point_positions(&self, path: &Path) -> Result<Vec<[f64; 3]>> {
        let pts = self
            .points
            .as_ref()
            .ok_or_else(|| Error::parse(path, None, "no points in the file"))?;
        let v = pts.f64s(path)?;
        Ok(v.chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect())
    }

    /// The points as particles (file length units).
    pub fn particles(&self, path: &Path) -> Result<ParticleSnapshot> {
        let positions = self.point_positions(path)?;
        let n = positions.len();
        let sized = |a: &Array, ncomp: usize| -> Result<()> {
            if a.ncomp != ncomp || a.tuples() != n || a.toks.len() != ncomp * n {
                return Err(Error::parse(
                    path,
                    a.toks.first().map(|t| t.1),
                    format!(
                        "point array `{}` has {} values, expected {} ({n} points × {ncomp})",
                        a.name,
                        a.toks.len(),
                        n * ncomp
                    ),
                ));
            }
            Ok(())
        };
        let (ra, diameter) = match (
            find(&self.point_data, &["radius", "radii"]),
            find(&self.point_data, &["diameter"]),
        ) {
            (Some(a), _) => (a, false),
            (None, Some(a)) => (a, true),
            _ => {
                let have: Vec<&str> = self.point_data.iter().map(|a| a.name.as_str()).collect();
                return Err(Error::parse(
                    path,
                    Some(self.line),
                    format!(
                        "no `radius` or `diameter` point array (the file has: {})",
                        have.join(", ")
                    ),
                ));
            }
        };
        sized(ra, 1)?;
        let mut radii = Vec::with_capacity(n);
        for (t, l) in &ra.toks {
            let r = f64_at(path, *l, &ra.name, t)?;
            if r <= 0.0 {
                return Err(Error::parse(
                    path,
                    Some(*l),
                    format!("`{}` value {r} is not > 0", ra.name),
                ));
            }
            radii.push(if diameter { r / 2.0 } else { r });
        }
        let ids = match find(&self.point_data, &["id"]) {
            Some(a) => {
                sized(a, 1)?;
                a.toks
                    .iter()
                    .map(|(t, l)| id_at(path, *l, "id", t).map(FileId))
                    .collect::<Result<Vec<_>>>()?
            }
            None => (0..n as u64).map(FileId).collect(),
        };
        let types = match find(&self.point_data, &["type"]) {
            Some(a) => {
                sized(a, 1)?;
                Some(
                    a.toks
                        .iter()
                        .map(|(t, l)| i64_at(path, *l, "type", t))
                        .collect::<Result<Vec<_>>>()?,
                )
            }
            None => None,
        };
        let velocities = match find(&self.point_data, &["v", "vel", "velocity"]) {
            Some(a) if a.ncomp == 3 => {
                sized(a, 3)?;
                let v = a.f64s(path)?;
                Some(v.chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect())
            }
            _ => None,
        };
        Ok(ParticleSnapshot {
            ids,
            positions,
            radii,
            types,
            velocities,
            ..ParticleSnapshot::default()
        })
    }

    /// The line cells as bonds between point indices, with their intact flags.
    pub fn line_bonds(&self, path: &Path) -> Result<Vec<(usize, usize, bool)>> {
        let flag = find(&self.cell_data, &["intact"])
            .map(|a| (a, false))
            .or_else(|| find(&self.cell_data, &["broken"]).map(|a| (a, true)));
        let vals = match flag {
            Some((a, _)) => {
                if a.toks.len() != self.cells {
                    return Err(Error::parse(
                        path,
                        a.toks.first().map(|t| t.1),
                        format!(
                            "cell array `{}` has {} values for {} cells",
                            a.name,
                            a.toks.len(),
                            self.cells
                        ),
                    ));
                }
                Some(a.f64s(path)?)
            }
            None => None,
        };
        Ok(self
            .lines
            .iter()
            .map(|&(a, b, c)| {
                let intact = match (&vals, flag) {
                    (Some(v), Some((_, broken))) => (v[c] != 0.0) != broken,
                    _ => true,
                };
                (a, b, intact)
            })
            .collect())
    }

    /// Bonds of `particles` from this file's lines: ends mapped by the file's `id` array, else
    /// by matching point positions to particle centres.
    pub fn bonds_for(
        &self,
        path: &Path,
        particles: &ParticleSnapshot,
        factor: f64,
    ) -> Result<Vec<Bond>> {
        let lb = self.line_bonds(path)?;
        if lb.is_empty() {
            return Err(Error::parse(
                path,
                None,
                "no two-point line cells (bonds) in the file",
            ));
        }
        let ids: Vec<FileId> = match find(&self.point_data, &["id"]) {
            Some(a) => a
                .toks
                .iter()
                .map(|(t, l)| id_at(path, *l, "id", t).map(FileId))
                .collect::<Result<Vec<_>>>()?,
            None => {
                let pts: Vec<[f64; 3]> = self
                    .point_positions(path)?
                    .into_iter()
                    .map(|p| [p[0] * factor, p[1] * factor, p[2] * factor])
                    .collect();
                super::match_points(path, &pts, particles)?
            }
        };
        lb.into_iter()
            .map(|(a, b, intact)| match (ids.get(a), ids.get(b)) {
                (Some(&a), Some(&b)) => Ok(Bond { a, b, intact }),
                _ => Err(Error::parse(
                    path,
                    None,
                    format!(
                        "a line names point {} beyond the {} points",
                        a.max(b),
                        ids.len()
                    ),
                )),
            })
            .collect()
    }
}

/// Section keywords: one inside a run of values means a count was wrong.
const KEYWORDS: &[&str] = &[
    "POINTS",
    "VERTICES",
    "LINES",
    "POLYGONS",
    "TRIANGLE_STRIPS",
    "CELLS",
    "CELL_TYPES",
    "OFFSETS",
    "CONNECTIVITY",
    "POINT_DATA",
    "CELL_DATA",
    "SCALARS",
    "VECTORS",
    "NORMALS",
    "TENSORS",
    "TEXTURE_COORDINATES",
    "COLOR_SCALARS",
    "FIELD",
    "LOOKUP_TABLE",
    "METADATA",
];

struct Toks<'a, 'p> {
    t: Vec<(&'a str, usize)>,
    i: usize,
    path: &'p Path,
    last_line: usize,
}

impl<'a> Toks<'a, '_> {
    fn next(&mut self, what: &str) -> Result<(&'a str, usize)> {
        let r = self.t.get(self.i).copied().ok_or_else(|| {
            Error::parse(
                self.path,
                Some(self.last_line),
                format!("truncated: the file ends where {what} should be"),
            )
        })?;
        self.i += 1;
        Ok(r)
    }
    fn peek(&self) -> Option<&'a str> {
        self.t.get(self.i).map(|t| t.0)
    }
    fn count(&mut self, what: &str) -> Result<usize> {
        let (t, l) = self.next(what)?;
        t.parse::<usize>()
            .map_err(|_| Error::parse(self.path, Some(l), format!("{what}: `{t}` is not a count")))
    }
    /// `a × b` values, refused (not wrapped) when the product overflows.
    fn product(&self, a: usize, b: usize, what: &str) -> Result<usize> {
        a.checked_mul(b).ok_or_else(|| {
            Error::parse(
                self.path,
                Some(self.last_line),
                format!("{what}: {a} × {b} values is more than any file holds"),
            )
        })
    }
    /// The next `n` tokens; a count beyond the tokens left is refused before anything is
    /// allocated (the count comes from the file).
    fn take(&mut self, n: usize, what: &str) -> Result<Vec<(&'a str, usize)>> {
        if n > self.t.len() - self.i {
            return Err(Error::parse(
                self.path,
                Some(self.last_line),
                format!(
                    "truncated: {what} needs {n} values, the file ends after {}",
                    self.t.len() - self.i
                ),
            ));
        }
        // A keyword inside a value run means the count was wrong.
        let v = self.t[self.i..self.i + n].to_vec();
        if let Some((t, l)) = v.iter().find(|(t, _)| KEYWORDS.contains(t)) {
            return Err(Error::parse(
                self.path,
                Some(*l),
                format!("{what}: expected {n} values, found `{t}` after fewer"),
            ));
        }
        self.i += n;
        Ok(v)
    }
    fn ints(&mut self, n: usize, what: &str) -> Result<Vec<usize>> {
        self.take(n, what)?
            .into_iter()
            .map(|(t, l)| {
                t.parse::<usize>().map_err(|_| {
                    Error::parse(
                        self.path,
                        Some(l),
                        format!("{what}: `{t}` is not a non-negative integer"),
                    )
                })
            })
            .collect()
    }
}

/// Reads cells (`VERTICES`/`LINES`/`POLYGONS`/`CELLS`) in either layout, returning each cell's
/// point list.
fn cells(tk: &mut Toks, what: &str) -> Result<Vec<Vec<usize>>> {
    let a = tk.count(what)?;
    let b = tk.count(what)?;
    if tk.peek() == Some("OFFSETS") {
        // VTK 5.x: `<what> nOffsets nConn`, `OFFSETS type` + offsets, `CONNECTIVITY type` + ids.
        tk.next("OFFSETS")?;
        tk.next("the OFFSETS type")?;
        let off = tk.ints(a, "OFFSETS")?;
        let (kw, l) = tk.next("CONNECTIVITY")?;
        if kw != "CONNECTIVITY" {
            return Err(Error::parse(
                tk.path,
                Some(l),
                format!("expected CONNECTIVITY after OFFSETS, found `{kw}`"),
            ));
        }
        tk.next("the CONNECTIVITY type")?;
        let conn = tk.ints(b, "CONNECTIVITY")?;
        let mut out = Vec::new();
        for w in off.windows(2) {
            if w[1] < w[0] || w[1] > conn.len() {
                return Err(Error::parse(
                    tk.path,
                    Some(l),
                    "OFFSETS are not increasing within CONNECTIVITY",
                ));
            }
            out.push(conn[w[0]..w[1]].to_vec());
        }
        Ok(out)
    } else {
        // Legacy: `<what> nCells size`, then per cell `k id1 .. idk`.
        let v = tk.ints(b, what)?;
        // `a` comes from the file: never more cells than values read.
        let mut out = Vec::with_capacity(a.min(v.len()));
        let mut k = 0;
        while k < v.len() {
            let m = v[k];
            if m >= v.len() - k {
                return Err(Error::parse(
                    tk.path,
                    Some(tk.last_line),
                    format!("{what}: cell sizes exceed the declared size {b}"),
                ));
            }
            out.push(v[k + 1..k + 1 + m].to_vec());
            k += 1 + m;
        }
        if out.len() != a {
            return Err(Error::parse(
                tk.path,
                Some(tk.last_line),
                format!("{what}: {} cells, declared {a}", out.len()),
            ));
        }
        Ok(out)
    }
}

/// Parses the dataset of a legacy VTK file into a [`Mesh`].
pub(crate) fn mesh<'a>(path: &Path, text: &'a str) -> Result<Mesh<'a>> {
    let lines: Vec<&str> = text.lines().collect();
    let h = lines.first().map(|l| l.trim()).unwrap_or("");
    if !h.to_ascii_lowercase().starts_with("# vtk datafile version") {
        return Err(Error::parse(
            path,
            Some(1),
            "not a legacy VTK file (no `# vtk DataFile Version` header)",
        ));
    }
    match lines.get(2).map(|l| l.trim().to_ascii_uppercase()) {
        Some(m) if m == "ASCII" => {}
        Some(m) if m == "BINARY" => {
            return Err(Error::parse(
                path,
                Some(3),
                "binary VTK files are not supported; write ASCII",
            ))
        }
        _ => return Err(Error::parse(path, Some(3), "expected `ASCII` on line 3")),
    }
    // Tokens after the three header lines; `METADATA` sections run to the next blank line.
    let mut t = Vec::new();
    let mut in_meta = false;
    for (i, l) in lines.iter().enumerate().skip(3) {
        let s = l.trim();
        if in_meta {
            in_meta = !s.is_empty();
            continue;
        }
        if s == "METADATA" {
            in_meta = true;
            continue;
        }
        t.extend(s.split_whitespace().map(|w| (w, i + 1)));
    }
    let mut tk = Toks {
        t,
        i: 0,
        path,
        last_line: lines.len(),
    };
    let (kw, l) = tk.next("DATASET")?;
    let (ds, _) = tk.next("the dataset type")?;
    if kw != "DATASET" || !(ds == "POLYDATA" || ds == "UNSTRUCTURED_GRID") {
        return Err(Error::parse(
            path,
            Some(l),
            format!(
                "expected `DATASET POLYDATA` or `DATASET UNSTRUCTURED_GRID`, found `{kw} {ds}`"
            ),
        ));
    }
    let mut m = Mesh {
        line: l,
        ..Mesh::default()
    };
    // Cells in cell-data order: POLYDATA puts vertices, lines, polygons, strips in that order.
    let mut groups: Vec<(&str, Vec<Vec<usize>>)> = Vec::new();
    let mut cell_types: Option<Vec<usize>> = None;
    #[derive(PartialEq)]
    enum Target {
        None,
        Point,
        Cell,
    }
    let mut target = Target::None;
    let mut nattr = 0usize;
    while let Some(kw) = tk.peek() {
        let (kw, l) = (kw, tk.next(kw)?.1);
        match kw {
            "POINTS" => {
                let n = tk.count("POINTS")?;
                tk.next("the POINTS type")?;
                let v = tk.take(tk.product(3, n, "POINTS")?, "POINTS")?;
                m.points = Some(Array {
                    name: "POINTS".into(),
                    ncomp: 3,
                    toks: v,
                });
            }
            "VERTICES" | "LINES" | "POLYGONS" | "TRIANGLE_STRIPS" | "CELLS" => {
                let c = cells(&mut tk, kw)?;
                groups.push((kw, c));
            }
            "CELL_TYPES" => {
                let n = tk.count("CELL_TYPES")?;
                cell_types = Some(tk.ints(n, "CELL_TYPES")?);
            }
            "POINT_DATA" | "CELL_DATA" => {
                nattr = tk.count(kw)?;
                target = if kw == "POINT_DATA" {
                    Target::Point
                } else {
                    Target::Cell
                };
            }
            "SCALARS"
            | "VECTORS"
            | "NORMALS"
            | "TENSORS"
            | "TEXTURE_COORDINATES"
            | "COLOR_SCALARS"
            | "FIELD" => {
                if target == Target::None {
                    return Err(Error::parse(
                        path,
                        Some(l),
                        format!("`{kw}` before POINT_DATA or CELL_DATA"),
                    ));
                }
                let mut arrays = Vec::new();
                let (name, _) = tk.next("the array name")?;
                match kw {
                    "SCALARS" => {
                        tk.next("the SCALARS type")?;
                        let mut ncomp = 1;
                        if let Some(p) = tk.peek() {
                            if let Ok(c) = p.parse::<usize>() {
                                ncomp = c;
                                tk.next("")?;
                            }
                        }
                        if tk.peek() == Some("LOOKUP_TABLE") {
                            tk.next("")?;
                            tk.next("the LOOKUP_TABLE name")?;
                        }
                        let what = format!("SCALARS {name}");
                        let v = tk.take(tk.product(ncomp, nattr, &what)?, &what)?;
                        arrays.push(Array {
                            name: name.into(),
                            ncomp,
                            toks: v,
                        });
                    }
                    "VECTORS" | "NORMALS" | "TENSORS" => {
                        tk.next("the data type")?;
                        let c = if kw == "TENSORS" { 9 } else { 3 };
                        let what = format!("{kw} {name}");
                        let v = tk.take(tk.product(c, nattr, &what)?, &what)?;
                        arrays.push(Array {
                            name: name.into(),
                            ncomp: c,
                            toks: v,
                        });
                    }
                    "TEXTURE_COORDINATES" => {
                        let c = tk.count("the dimension")?;
                        tk.next("the data type")?;
                        let what = format!("{kw} {name}");
                        let v = tk.take(tk.product(c, nattr, &what)?, &what)?;
                        arrays.push(Array {
                            name: name.into(),
                            ncomp: c,
                            toks: v,
                        });
                    }
                    "COLOR_SCALARS" => {
                        let c = tk.count("the number of values")?;
                        let what = format!("{kw} {name}");
                        let v = tk.take(tk.product(c, nattr, &what)?, &what)?;
                        arrays.push(Array {
                            name: name.into(),
                            ncomp: c,
                            toks: v,
                        });
                    }
                    _ => {
                        // FIELD name k: k × (arrayName ncomp ntuples type values...)
                        let k = tk.count("the FIELD array count")?;
                        for _ in 0..k {
                            let (an, _) = tk.next("a FIELD array name")?;
                            let c = tk.count(&format!("the components of `{an}`"))?;
                            let nt = tk.count(&format!("the tuples of `{an}`"))?;
                            tk.next(&format!("the type of `{an}`"))?;
                            let what = format!("FIELD array `{an}`");
                            let v = tk.take(tk.product(c, nt, &what)?, &what)?;
                            arrays.push(Array {
                                name: an.into(),
                                ncomp: c,
                                toks: v,
                            });
                        }
                    }
                }
                match target {
                    Target::Point => m.point_data.extend(arrays),
                    _ => m.cell_data.extend(arrays),
                }
            }
            "LOOKUP_TABLE" => {
                tk.next("the table name")?;
                let n = tk.count("the table size")?;
                tk.take(tk.product(4, n, "LOOKUP_TABLE")?, "LOOKUP_TABLE")?;
            }
            other => {
                return Err(Error::parse(
                    path,
                    Some(l),
                    format!(
                        "unexpected `{}` in the VTK dataset",
                        super::lammps::clip(other)
                    ),
                ));
            }
        }
    }
    // Lines as bonds, with their index in cell-data order.
    let order = ["VERTICES", "LINES", "POLYGONS", "TRIANGLE_STRIPS", "CELLS"];
    let mut base = 0;
    for kw in order {
        for (g, cs) in groups.iter().filter(|(g, _)| *g == kw) {
            for (k, c) in cs.iter().enumerate() {
                let is_line = match *g {
                    "LINES" => true,
                    "CELLS" => cell_types.as_ref().and_then(|t| t.get(base + k)) == Some(&3),
                    _ => false,
                };
                if is_line && c.len() == 2 {
                    m.lines.push((c[0], c[1], base + k));
                }
            }
            base += cs.len();
        }
    }
    m.cells = base;
    Ok(m)
}

/// Parses a legacy VTK particle file (file length units).
pub(crate) fn parse(path: &Path, text: &str) -> Result<RawSnapshot> {
    mesh(path, text)?.snapshot(path)
}

/// Bonds from a legacy VTK file's lines.
pub(crate) fn parse_bonds(
    path: &Path,
    text: &str,
    particles: &ParticleSnapshot,
    unit: Option<LengthUnit>,
) -> Result<Vec<Bond>> {
    mesh(path, text)?.bonds_for(path, particles, unit.map_or(1.0, LengthUnit::factor))
}
