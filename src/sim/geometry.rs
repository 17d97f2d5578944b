//! Explicit particle sets from files, so a geometry built by another code runs as it is:
//! a whitespace table (`id type x y z radius [fixed]` with a header line, `#` comments; an
//! optional bond table `id1 id2`), or a LAMMPS data file with `atom_style hybrid sphere bond`
//! (Atoms lines `id type x y z diameter density molecule`, a `Bonds` section `id type a1 a2`;
//! LAMMPS `read_data` documentation). Units are SI. Types are particle materials: 1 EL1, 2 EL2, 3 IP, then the scenario's further
//! materials.

use std::collections::HashMap;
use std::path::Path;

use super::neighbour::pairs_within;
use super::vec3::Vec3;
use crate::error::{Error, Result};

/// One particle read from a file.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FileParticle {
    /// The file's id.
    pub tag: u64,
    /// The file's particle type (≥ 1): the scenario's particle material type − 1 (1 EL1,
    /// 2 EL2, 3 IP, then further materials).
    pub type_id: u32,
    /// Centre, m.
    pub pos: Vec3,
    /// Radius, m.
    pub radius: f64,
    /// Density from the file (LAMMPS), kg/m³; else the layer material's.
    pub density: Option<f64>,
    /// Clamped.
    pub fixed: bool,
}

/// Particles and, when the file has them, bonds (by file id).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct FileGeometry {
    /// Particles in file order.
    pub particles: Vec<FileParticle>,
    /// Bonds as pairs of file ids; `None` when the file has no bond list (bonds then form by
    /// the contact-radius rule).
    pub bonds: Option<Vec<[u64; 2]>>,
}

fn read(path: &Path) -> Result<String> {
    std::fs::read_to_string(path).map_err(|e| Error::io(path, e))
}

fn num<T: std::str::FromStr>(path: &Path, line: usize, what: &str, s: &str) -> Result<T> {
    s.parse::<T>()
        .map_err(|_| Error::parse(path, Some(line), format!("{what}: `{s}` is not a number")))
}

/// Reads a whitespace table of particles (and optionally one of bonds).
pub fn read_table(path: &Path, bonds: Option<&Path>) -> Result<FileGeometry> {
    let text = read(path)?;
    let mut header: Option<Vec<String>> = None;
    let mut cols = HashMap::new();
    let mut particles = Vec::new();
    for (ln, raw) in text.lines().enumerate() {
        let line = ln + 1;
        let l = raw.split('#').next().unwrap_or("").trim();
        if l.is_empty() {
            continue;
        }
        let f: Vec<&str> = l.split_whitespace().collect();
        let Some(h) = &header else {
            let h: Vec<String> = f.iter().map(|s| s.to_ascii_lowercase()).collect();
            for need in ["id", "type", "x", "y", "z", "radius"] {
                if !h.iter().any(|c| c == need) {
                    return Err(Error::parse(
                        path,
                        Some(line),
                        format!("header lacks column `{need}` (need id type x y z radius [fixed])"),
                    ));
                }
            }
            for (k, c) in h.iter().enumerate() {
                cols.insert(c.clone(), k);
            }
            header = Some(h);
            continue;
        };
        if f.len() != h.len() {
            return Err(Error::parse(
                path,
                Some(line),
                format!("{} fields, header has {}", f.len(), h.len()),
            ));
        }
        let g = |c: &str| f[cols[c]];
        let t: i64 = num(path, line, "type", g("type"))?;
        let type_id = type_of(path, line, t)?;
        let fixed = match cols.get("fixed") {
            Some(&k) => num::<i64>(path, line, "fixed", f[k])? != 0,
            None => false,
        };
        particles.push(FileParticle {
            tag: num(path, line, "id", g("id"))?,
            type_id,
            pos: Vec3::new(
                num(path, line, "x", g("x"))?,
                num(path, line, "y", g("y"))?,
                num(path, line, "z", g("z"))?,
            ),
            radius: num(path, line, "radius", g("radius"))?,
            density: None,
            fixed,
        });
        check_particle(path, line, particles.last().expect("just pushed"))?;
    }
    if header.is_none() {
        return Err(Error::parse(path, None, "empty particle table"));
    }
    let bonds = match bonds {
        None => None,
        Some(bp) => {
            let text = read(bp)?;
            let mut out = Vec::new();
            for (ln, raw) in text.lines().enumerate() {
                let l = raw.split('#').next().unwrap_or("").trim();
                if l.is_empty() {
                    continue;
                }
                let f: Vec<&str> = l.split_whitespace().collect();
                if f.len() >= 2 && f[0].parse::<u64>().is_err() {
                    continue; // a header line such as `id1 id2`
                }
                if f.len() < 2 {
                    return Err(Error::parse(
                        bp,
                        Some(ln + 1),
                        "a bond needs two particle ids",
                    ));
                }
                out.push([num(bp, ln + 1, "id1", f[0])?, num(bp, ln + 1, "id2", f[1])?]);
            }
            Some(out)
        }
    };
    let g = FileGeometry { particles, bonds };
    validate(path, &g)?;
    Ok(g)
}

/// Reads a LAMMPS data file with `atom_style hybrid sphere bond`.
pub fn read_lammps_data(path: &Path) -> Result<FileGeometry> {
    let text = read(path)?;
    let lines: Vec<&str> = text.lines().collect();
    let mut natoms = None;
    let mut nbonds = 0usize;
    let mut k = 1; // the first line is a title
                   // Header: counts and box until the first section keyword.
    let is_section = |s: &str| {
        let w = s.split('#').next().unwrap_or("").trim();
        matches!(
            w,
            "Atoms"
                | "Bonds"
                | "Velocities"
                | "Masses"
                | "Angles"
                | "Dihedrals"
                | "Impropers"
                | "Pair Coeffs"
                | "Bond Coeffs"
                | "Ellipsoids"
                | "Lines"
                | "Triangles"
                | "Bodies"
        )
    };
    while k < lines.len() && !is_section(lines[k]) {
        let l = lines[k].split('#').next().unwrap_or("").trim();
        let f: Vec<&str> = l.split_whitespace().collect();
        if f.len() == 2 && f[1] == "atoms" {
            natoms = Some(num::<usize>(path, k + 1, "atoms", f[0])?);
        } else if f.len() == 2 && f[1] == "bonds" {
            nbonds = num(path, k + 1, "bonds", f[0])?;
        }
        k += 1;
    }
    let natoms =
        natoms.ok_or_else(|| Error::parse(path, None, "no `N atoms` line in the header"))?;
    let mut particles = Vec::new();
    let mut bonds = Vec::new();
    let mut seen_atoms = false;
    while k < lines.len() {
        let raw = lines[k];
        let (name, comment) = match raw.split_once('#') {
            Some((a, b)) => (a.trim(), b.trim()),
            None => (raw.trim(), ""),
        };
        if !is_section(raw) {
            k += 1;
            continue;
        }
        let sec_line = k + 1;
        k += 1;
        // Body: after one blank line, until the next blank line followed by a keyword/EOF.
        while k < lines.len() && lines[k].trim().is_empty() {
            k += 1;
        }
        let start = k;
        while k < lines.len() && !lines[k].trim().is_empty() {
            k += 1;
        }
        let body = &lines[start..k];
        match name {
            "Atoms" => {
                let hybrid = comment.contains("hybrid")
                    && comment.contains("sphere")
                    && comment.contains("bond");
                if !comment.is_empty() && !hybrid {
                    return Err(Error::parse(
                        path,
                        Some(sec_line),
                        format!("Atoms are `{comment}`; need `hybrid sphere bond`"),
                    ));
                }
                seen_atoms = true;
                for (o, l) in body.iter().enumerate() {
                    let line = start + o + 1;
                    let f: Vec<&str> = l
                        .split('#')
                        .next()
                        .unwrap_or("")
                        .split_whitespace()
                        .collect();
                    if f.len() < 8 {
                        return Err(Error::parse(path, Some(line), format!("{} fields; hybrid sphere bond needs id type x y z diameter density molecule", f.len())));
                    }
                    let t: i64 = num(path, line, "type", f[1])?;
                    let type_id = type_of(path, line, t)?;
                    let d: f64 = num(path, line, "diameter", f[5])?;
                    let rho: f64 = num(path, line, "density", f[6])?;
                    if rho.is_nan() || rho <= 0.0 {
                        return Err(Error::parse(
                            path,
                            Some(line),
                            format!("density {rho} must be positive"),
                        ));
                    }
                    particles.push(FileParticle {
                        tag: num(path, line, "id", f[0])?,
                        type_id,
                        pos: Vec3::new(
                            num(path, line, "x", f[2])?,
                            num(path, line, "y", f[3])?,
                            num(path, line, "z", f[4])?,
                        ),
                        radius: 0.5 * d,
                        density: Some(rho),
                        fixed: false,
                    });
                    check_particle(path, line, particles.last().expect("just pushed"))?;
                }
            }
            "Bonds" => {
                for (o, l) in body.iter().enumerate() {
                    let line = start + o + 1;
                    let f: Vec<&str> = l
                        .split('#')
                        .next()
                        .unwrap_or("")
                        .split_whitespace()
                        .collect();
                    if f.len() < 4 {
                        return Err(Error::parse(
                            path,
                            Some(line),
                            "a bond line needs id type atom1 atom2",
                        ));
                    }
                    bonds.push([
                        num(path, line, "atom1", f[2])?,
                        num(path, line, "atom2", f[3])?,
                    ]);
                }
            }
            _ => {}
        }
    }
    if !seen_atoms {
        return Err(Error::parse(path, None, "no Atoms section"));
    }
    if particles.len() != natoms {
        return Err(Error::parse(
            path,
            None,
            format!(
                "header says {natoms} atoms, Atoms section has {}",
                particles.len()
            ),
        ));
    }
    if bonds.len() != nbonds {
        return Err(Error::parse(
            path,
            None,
            format!(
                "header says {nbonds} bonds, Bonds section has {}",
                bonds.len()
            ),
        ));
    }
    let g = FileGeometry {
        particles,
        bonds: (nbonds > 0).then_some(bonds),
    };
    validate(path, &g)?;
    Ok(g)
}

fn check_particle(path: &Path, line: usize, p: &FileParticle) -> Result<()> {
    if !(p.radius > 0.0 && p.radius.is_finite()) {
        return Err(Error::parse(
            path,
            Some(line),
            format!("particle {}: radius {} must be positive", p.tag, p.radius),
        ));
    }
    if !p.pos.is_finite() {
        return Err(Error::parse(
            path,
            Some(line),
            format!("particle {}: position is not finite", p.tag),
        ));
    }
    Ok(())
}

/// Unique ids, no overlapping duplicates (centres closer than half the sum of radii), bonds
/// between existing, distinct particles.
fn validate(path: &Path, g: &FileGeometry) -> Result<()> {
    let mut ids = HashMap::new();
    for (k, p) in g.particles.iter().enumerate() {
        if ids.insert(p.tag, k).is_some() {
            return Err(Error::parse(
                path,
                None,
                format!("particle id {} appears twice", p.tag),
            ));
        }
    }
    let pos: Vec<Vec3> = g.particles.iter().map(|p| p.pos).collect();
    let rad: Vec<f64> = g.particles.iter().map(|p| p.radius).collect();
    if let Some([a, b]) = pairs_within(&pos, &rad, 0.5, 0.0).first() {
        let (pa, pb) = (&g.particles[*a as usize], &g.particles[*b as usize]);
        return Err(Error::parse(
            path,
            None,
            format!(
                "particles {} and {} overlap by more than half their radii (centres {:.3e} m apart): duplicates?",
                pa.tag,
                pb.tag,
                (pa.pos - pb.pos).norm()
            ),
        ));
    }
    if let Some(bonds) = &g.bonds {
        for (k, [a, b]) in bonds.iter().enumerate() {
            for id in [a, b] {
                if !ids.contains_key(id) {
                    return Err(Error::parse(
                        path,
                        None,
                        format!(
                            "bond {} refers to particle {id}, which does not exist",
                            k + 1
                        ),
                    ));
                }
            }
            if a == b {
                return Err(Error::parse(
                    path,
                    None,
                    format!("bond {} joins particle {a} to itself", k + 1),
                ));
            }
        }
    }
    Ok(())
}

/// A particle type read from a file: a positive integer (1 EL1, 2 EL2, 3 IP, then further
/// materials of the scenario).
fn type_of(path: &Path, line: usize, t: i64) -> Result<u32> {
    u32::try_from(t)
        .ok()
        .filter(|&t| (1..=256).contains(&t))
        .ok_or_else(|| {
            Error::parse(
                path,
                Some(line),
                format!("type {t}: must be 1 (EL1), 2 (EL2), 3 (IP) or a further material's type, at most 256"),
            )
        })
}
/// The particles of `sys` as the whitespace table [`read_table`] reads (`id type x y z radius
/// fixed`, type = material + 1, full precision), and its intact bonds as the bond table
/// (`id1 id2`, by file id): a geometry written by cutface for another code or a later run.
pub fn geometry_tables(sys: &super::System) -> (String, String) {
    use std::fmt::Write;
    let p = &sys.particles;
    let mut atoms = String::from("id type x y z radius fixed\n");
    for i in 0..p.len() {
        let x = p.pos[i];
        let _ = writeln!(
            atoms,
            "{} {} {:e} {:e} {:e} {:e} {}",
            p.tag[i],
            p.material[i] as u32 + 1,
            x.x,
            x.y,
            x.z,
            p.radius[i],
            u8::from(p.fixed[i])
        );
    }
    let mut bonds = String::from("id1 id2\n");
    for (l, s) in sys.bonds.links.iter().zip(sys.bonds.state.iter()) {
        if s.intact {
            let _ = writeln!(bonds, "{} {}", p.tag[l.i as usize], p.tag[l.j as usize]);
        }
    }
    (atoms, bonds)
}
