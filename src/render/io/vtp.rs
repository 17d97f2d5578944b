//! VTK XML PolyData (`.vtp`) with ASCII data arrays: points, `Verts`, `Lines` (bonds) and
//! `PointData`/`CellData` arrays, in one or more `Piece`s (concatenated). The same array names
//! as the legacy reader ([`super::vtk`]); binary and appended data are not supported.

use super::vtk::{Array, Mesh};
use super::{Bond, LengthUnit, ParticleSnapshot, RawSnapshot};
use crate::error::{Error, Result};
use std::path::Path;

fn line_of(doc: &roxmltree::Document, pos: usize) -> usize {
    doc.text_pos_at(pos).row as usize
}

/// Tokens of a `DataArray`'s text with their 1-based lines.
fn array<'a>(
    path: &Path,
    doc: &roxmltree::Document<'a>,
    node: roxmltree::Node<'a, 'a>,
) -> Result<Array<'a>> {
    let l0 = line_of(doc, node.range().start);
    let name = node.attribute("Name").unwrap_or("").to_string();
    let fmt = node.attribute("format").unwrap_or("ascii");
    if fmt != "ascii" {
        return Err(Error::parse(
            path,
            Some(l0),
            format!("DataArray `{name}` has format=\"{fmt}\"; only ASCII VTP is supported"),
        ));
    }
    let ncomp = match node.attribute("NumberOfComponents") {
        Some(c) => c.parse::<usize>().map_err(|_| {
            Error::parse(
                path,
                Some(l0),
                format!("DataArray `{name}`: NumberOfComponents `{c}` is not a count"),
            )
        })?,
        None => 1,
    };
    let mut toks = Vec::new();
    for child in node.children().filter(|c| c.is_text()) {
        let text = child.text().unwrap_or("");
        let mut line = line_of(doc, child.range().start);
        for (k, piece) in text.split('\n').enumerate() {
            if k > 0 {
                line += 1;
            }
            toks.extend(piece.split_whitespace().map(|w| (w, line)));
        }
    }
    Ok(Array { name, ncomp, toks })
}

fn ints(path: &Path, a: &Array) -> Result<Vec<usize>> {
    a.toks
        .iter()
        .map(|(t, l)| {
            t.parse::<usize>().map_err(|_| {
                Error::parse(
                    path,
                    Some(*l),
                    format!("`{}`: `{t}` is not a non-negative integer", a.name),
                )
            })
        })
        .collect()
}

/// Parses the VTP document into one [`Mesh`] (pieces concatenated).
fn mesh<'a>(path: &Path, doc: &'a roxmltree::Document<'a>) -> Result<Mesh<'a>> {
    let root = doc.root_element();
    if root.tag_name().name() != "VTKFile" || root.attribute("type") != Some("PolyData") {
        return Err(Error::parse(
            path,
            Some(1),
            "not a VTK PolyData XML file (expected <VTKFile type=\"PolyData\">)",
        ));
    }
    let mut m = Mesh {
        line: 1,
        ..Mesh::default()
    };
    let mut pts: Vec<(&str, usize)> = Vec::new();
    let mut npoints_total = 0usize;
    let mut ncells_total = 0usize;
    for piece in root.descendants().filter(|n| n.has_tag_name("Piece")) {
        let pl = line_of(doc, piece.range().start);
        let attr = |k: &str| -> Result<usize> {
            let n: usize = match piece.attribute(k) {
                None => 0,
                Some(v) => v.parse().map_err(|_| {
                    Error::parse(path, Some(pl), format!("Piece {k}=\"{v}\" is not a count"))
                })?,
            };
            // No file holds more items than bytes; this also keeps the sums and products
            // below far from overflowing.
            if n > doc.input_text().len() {
                return Err(Error::parse(
                    path,
                    Some(pl),
                    format!("Piece {k}=\"{n}\" is more than the file can hold"),
                ));
            }
            Ok(n)
        };
        let np = attr("NumberOfPoints")?;
        let nv = attr("NumberOfVerts")?;
        let nl = attr("NumberOfLines")?;
        let ncells = nv + nl + attr("NumberOfStrips")? + attr("NumberOfPolys")?;
        for sect in piece.children().filter(|n| n.is_element()) {
            let arrays: Vec<Array> = sect
                .children()
                .filter(|n| n.has_tag_name("DataArray"))
                .map(|n| array(path, doc, n))
                .collect::<Result<_>>()?;
            match sect.tag_name().name() {
                "Points" => {
                    let a = arrays.into_iter().next().ok_or_else(|| {
                        Error::parse(
                            path,
                            Some(line_of(doc, sect.range().start)),
                            "<Points> has no DataArray",
                        )
                    })?;
                    if a.toks.len() != 3 * np {
                        return Err(Error::parse(
                            path,
                            a.toks.first().map(|t| t.1).or(Some(pl)),
                            format!(
                                "{} point coordinates for NumberOfPoints=\"{np}\" (expected {})",
                                a.toks.len(),
                                3 * np
                            ),
                        ));
                    }
                    pts.extend(a.toks);
                }
                "PointData" | "CellData" => {
                    let want = if sect.tag_name().name() == "PointData" {
                        np
                    } else {
                        ncells
                    };
                    for a in arrays {
                        if a.toks.len() != want * a.ncomp {
                            return Err(Error::parse(
                                path,
                                a.toks.first().map(|t| t.1).or(Some(pl)),
                                format!(
                                    "array `{}` has {} values, expected {}",
                                    a.name,
                                    a.toks.len(),
                                    want * a.ncomp
                                ),
                            ));
                        }
                        let into = if sect.tag_name().name() == "PointData" {
                            &mut m.point_data
                        } else {
                            &mut m.cell_data
                        };
                        match into.iter_mut().find(|b| b.name == a.name) {
                            Some(b) => b.toks.extend(a.toks),
                            None => into.push(a),
                        }
                    }
                }
                "Lines" => {
                    let conn = arrays.iter().find(|a| a.name == "connectivity");
                    let off = arrays.iter().find(|a| a.name == "offsets");
                    let (Some(conn), Some(off)) = (conn, off) else {
                        return Err(Error::parse(
                            path,
                            Some(line_of(doc, sect.range().start)),
                            "<Lines> needs `connectivity` and `offsets`",
                        ));
                    };
                    let c = ints(path, conn)?;
                    let o = ints(path, off)?;
                    let mut start = 0;
                    for (k, &end) in o.iter().enumerate() {
                        if end < start || end > c.len() {
                            return Err(Error::parse(
                                path,
                                off.toks.get(k).map(|t| t.1),
                                "line offsets are not increasing within connectivity",
                            ));
                        }
                        if end - start == 2 {
                            let (a, b) = (c[start], c[start + 1]);
                            if a >= np || b >= np {
                                return Err(Error::parse(
                                    path,
                                    conn.toks.get(start).map(|t| t.1),
                                    format!(
                                        "a line names point {} beyond the piece's {np} points",
                                        a.max(b)
                                    ),
                                ));
                            }
                            m.lines.push((
                                npoints_total + a,
                                npoints_total + b,
                                ncells_total + nv + k,
                            ));
                        }
                        start = end;
                    }
                }
                _ => {}
            }
        }
        npoints_total += np;
        ncells_total += ncells;
    }
    m.cells = ncells_total;
    if !pts.is_empty() {
        m.points = Some(Array {
            name: "Points".into(),
            ncomp: 3,
            toks: pts,
        });
    }
    Ok(m)
}

fn document<'a>(path: &Path, text: &'a str) -> Result<roxmltree::Document<'a>> {
    roxmltree::Document::parse(text).map_err(|e| {
        let p = e.pos();
        Error::parse(path, Some(p.row as usize), format!("bad XML: {e}"))
    })
}

/// Parses a VTP particle file (file length units).
pub(crate) fn parse(path: &Path, text: &str) -> Result<RawSnapshot> {
    let doc = document(path, text)?;
    mesh(path, &doc)?.snapshot(path)
}

/// Bonds from a VTP file's lines (e.g. `bonds_example.vtp`).
pub(crate) fn parse_bonds(
    path: &Path,
    text: &str,
    particles: &ParticleSnapshot,
    unit: Option<LengthUnit>,
) -> Result<Vec<Bond>> {
    let doc = document(path, text)?;
    mesh(path, &doc)?.bonds_for(path, particles, unit.map_or(1.0, LengthUnit::factor))
}
