//! Readers for DEM particle files: one file per format, each returning [`Particles`] snapshots
//! (positions and radii in metres) and, where the file has them, [`Bond`]s.
//!
//! Formats: LAMMPS/LIGGGHTS `dump custom` ([`lammps`]) and `dump local` ([`lammps_local`]),
//! Yade `export.text`/`export.textExt` ([`yade`]), VTK legacy 3.0/5.1 ([`vtk`]), ASCII VTP
//! ([`vtp`]) and EDEM CSV exports ([`edem`]). [`read_particles`] picks the reader (by
//! [`Format::detect`] unless told), selects snapshots, converts lengths to metres and checks
//! that the radii are plausible for a stalk particle.

pub mod edem;
pub mod lammps;
pub mod lammps_local;
mod lines;
pub mod pairs;
mod text;
pub mod units;
pub mod vtk;
pub mod vtp;
pub mod yade;

pub use edem::ColumnMap;
pub use units::{LengthUnit, UnitSource};

use crate::error::{Error, Result};
use std::collections::HashMap;
use std::path::Path;

/// A particle's id as written in the file (LAMMPS `id`, EDEM `ID`; the 0-based row/point index
/// for formats without ids: Yade, VTK and VTP files without an `id` array).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct FileId(pub u64);

/// A bond (or contact) between two particles.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Bond {
    /// One end.
    pub a: FileId,
    /// The other end.
    pub b: FileId,
    /// `false` for a broken bond (kept in some outputs with a flag); only intact bonds connect.
    pub intact: bool,
}

/// One snapshot of particles. All lengths in metres, velocities in m/s where the file's unit
/// system is known (else in file length units per second).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct ParticleSnapshot {
    /// Ids, one per particle, unique.
    pub ids: Vec<FileId>,
    /// Centres (m).
    pub positions: Vec<[f64; 3]>,
    /// Radii (m), all > 0.
    pub radii: Vec<f64>,
    /// Type / layer / material id per particle, when the file has one (cutface's simulator:
    /// 1 = EL1, 2 = EL2, 3 = IP).
    pub types: Option<Vec<i64>>,
    /// Velocities, when the file has them.
    pub velocities: Option<Vec<[f64; 3]>>,
    /// Whether each particle is held fixed (clamped), when the file says (a Yade
    /// `export.textExt` `fixed` attribute): the retained piece at an end is then the fragment
    /// holding the fixed particles there.
    pub fixed: Option<Vec<bool>>,
    /// Bonds, when the file (or a bonds file) has them.
    pub bonds: Option<Vec<Bond>>,
    /// The snapshot's time step (LAMMPS `ITEM: TIMESTEP`; the 0-based time index of an EDEM
    /// file with a `Time` column), when known.
    pub timestep: Option<u64>,
    /// The snapshot's simulated time (s), when the file says.
    pub time_s: Option<f64>,
}

impl ParticleSnapshot {
    /// Number of particles.
    pub fn len(&self) -> usize {
        self.ids.len()
    }
    /// `true` when there are no particles.
    pub fn is_empty(&self) -> bool {
        self.ids.is_empty()
    }
    /// Map from id to index.
    pub fn index_of(&self) -> HashMap<FileId, usize> {
        self.ids
            .iter()
            .enumerate()
            .map(|(i, &id)| (id, i))
            .collect()
    }
    /// The particles at `keep` (indices, in the order given); bonds are kept when both ends
    /// are kept.
    pub fn subset(&self, keep: &[usize]) -> ParticleSnapshot {
        let ids: Vec<FileId> = keep.iter().map(|&i| self.ids[i]).collect();
        let bonds = self.bonds.as_ref().map(|bs| {
            let set: std::collections::HashSet<FileId> = ids.iter().copied().collect();
            bs.iter()
                .filter(|b| set.contains(&b.a) && set.contains(&b.b))
                .copied()
                .collect()
        });
        ParticleSnapshot {
            positions: keep.iter().map(|&i| self.positions[i]).collect(),
            radii: keep.iter().map(|&i| self.radii[i]).collect(),
            types: self
                .types
                .as_ref()
                .map(|t| keep.iter().map(|&i| t[i]).collect()),
            velocities: self
                .velocities
                .as_ref()
                .map(|v| keep.iter().map(|&i| v[i]).collect()),
            fixed: self
                .fixed
                .as_ref()
                .map(|f| keep.iter().map(|&i| f[i]).collect()),
            ids,
            bonds,
            timestep: self.timestep,
            time_s: self.time_s,
        }
    }
}

/// A particle file format.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Format {
    /// LAMMPS/LIGGGHTS `dump custom` text.
    LammpsDump,
    /// LAMMPS/LIGGGHTS `dump local` text (bond or contact pairs).
    LammpsLocal,
    /// Yade `export.text` / `export.textExt`.
    Yade,
    /// VTK legacy (3.0 or 5.1, ASCII).
    Vtk,
    /// VTK XML PolyData (ASCII).
    Vtp,
    /// EDEM CSV export.
    Edem,
}

impl Format {
    /// The names accepted by `--format`.
    pub const NAMES: &'static [&'static str] =
        &["lammps", "lammps-local", "yade", "vtk", "vtp", "edem"];

    /// Parses a `--format` name.
    pub fn from_name(s: &str) -> Option<Format> {
        Some(match s {
            "lammps" | "liggghts" | "dump" => Format::LammpsDump,
            "lammps-local" | "local" => Format::LammpsLocal,
            "yade" => Format::Yade,
            "vtk" => Format::Vtk,
            "vtp" => Format::Vtp,
            "edem" | "csv" => Format::Edem,
            _ => return None,
        })
    }

    /// The format's name.
    pub fn name(self) -> &'static str {
        match self {
            Format::LammpsDump => "lammps",
            Format::LammpsLocal => "lammps-local",
            Format::Yade => "yade",
            Format::Vtk => "vtk",
            Format::Vtp => "vtp",
            Format::Edem => "edem",
        }
    }

    /// Detects the format from the file's first non-blank line, then its extension.
    pub fn detect(path: &Path, text: &str) -> Result<Format> {
        let first = text
            .lines()
            .map(str::trim)
            .find(|l| !l.is_empty())
            .unwrap_or("");
        if first.starts_with("ITEM:") {
            // A dump file: local when its first data header is `ENTRIES`.
            for l in text.lines() {
                let l = l.trim();
                if l.starts_with("ITEM: ATOMS") {
                    return Ok(Format::LammpsDump);
                }
                if l.starts_with("ITEM: ENTRIES") || l.starts_with("ITEM: NUMBER OF ENTRIES") {
                    return Ok(Format::LammpsLocal);
                }
            }
            return Ok(Format::LammpsDump);
        }
        if first.starts_with("#format") {
            return Ok(Format::Yade);
        }
        if first.to_ascii_lowercase().starts_with("# vtk datafile") {
            return Ok(Format::Vtk);
        }
        if first.starts_with("<?xml") || first.starts_with("<VTKFile") {
            return Ok(Format::Vtp);
        }
        let ext = path
            .extension()
            .and_then(|e| e.to_str())
            .map(str::to_ascii_lowercase);
        match ext.as_deref() {
            Some("vtp") => Ok(Format::Vtp),
            Some("vtk") => Ok(Format::Vtk),
            Some("csv") => Ok(Format::Edem),
            _ => Err(Error::parse(
                path,
                Some(1),
                format!(
                    "cannot tell the particle format from the content or extension; pass --format ({})",
                    Format::NAMES.join("|")
                ),
            )),
        }
    }
}

/// Which snapshots of a multi-snapshot file to use.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum TimestepSel {
    /// The last snapshot (default).
    #[default]
    Last,
    /// The snapshot with this time step (LAMMPS `ITEM: TIMESTEP`; EDEM: the 0-based time index).
    Step(u64),
    /// Every snapshot.
    All,
}

impl std::str::FromStr for TimestepSel {
    type Err = Error;
    fn from_str(s: &str) -> Result<Self> {
        match s {
            "last" => Ok(TimestepSel::Last),
            "all" => Ok(TimestepSel::All),
            _ => s.parse::<u64>().map(TimestepSel::Step).map_err(|_| {
                Error::param(
                    "--timestep",
                    format!("`{s}` is not `last`, `all` or a non-negative integer"),
                )
            }),
        }
    }
}

/// How to read a particle file.
#[derive(Debug, Clone, Default)]
pub struct ReadOptions {
    /// The format; `None` detects it ([`Format::detect`]). Default `None`.
    pub format: Option<Format>,
    /// Snapshot selection. Default [`TimestepSel::Last`].
    pub timestep: TimestepSel,
    /// The unit of lengths in files that do not say (`--length-unit`); `None` means metres,
    /// and a file that states its unit wins over metres. Default `None`.
    pub length_unit: Option<LengthUnit>,
    /// EDEM column mapping (`--columns`). Default: the usual EDEM header names.
    pub columns: ColumnMap,
    /// The two id columns of a `dump local` file (`--bond-columns`); `None` picks
    /// `batom1 batom2`, `patom1 patom2`, `atom1 atom2` or a compute's `c_X[1] c_X[2]`.
    /// Default `None`.
    pub bond_columns: Option<(String, String)>,
}

/// A snapshot as a reader returns it, in the file's length unit.
#[derive(Debug, Clone, Default)]
pub(crate) struct RawSnapshot {
    pub particles: ParticleSnapshot,
    /// Factor to metres stated by the file, with the unit's name.
    pub unit: UnitSource,
}

/// Reads `path` and returns the selected snapshots, in metres, checked.
///
/// ```
/// # fn main() -> cutface::Result<()> {
/// use cutface::render::io::{read_particles, ReadOptions};
/// let dir = tempfile::tempdir().unwrap();
/// let f = dir.path().join("spheres.txt");
/// std::fs::write(&f, "#format x_y_z_r\n0\t0\t0\t0.00025\n0.00049\t0\t0\t0.00025\n").unwrap();
/// let p = &read_particles(&f, &ReadOptions::default())?[0];
/// assert_eq!(p.radii, vec![0.00025, 0.00025]);
/// # Ok(())
/// # }
/// ```
pub fn read_particles(path: &Path, opts: &ReadOptions) -> Result<Vec<ParticleSnapshot>> {
    open_particles(path, opts)?.collect()
}

/// The selected snapshots of a particle file, read, converted to metres and checked one at a
/// time as the iterator is advanced: for a LAMMPS dump (the multi-snapshot format of long
/// runs) only one snapshot is in memory at a time, after a first pass has checked the
/// structure of every snapshot. Other formats are read whole when opened.
pub struct Snapshots {
    path: std::path::PathBuf,
    length_unit: Option<LengthUnit>,
    source: SnapshotSource,
}

enum SnapshotSource {
    Read(std::vec::IntoIter<RawSnapshot>),
    Dump(lammps::DumpSnapshots),
}

impl Snapshots {
    /// Snapshots not yet returned.
    pub fn remaining(&self) -> usize {
        match &self.source {
            SnapshotSource::Read(v) => v.len(),
            SnapshotSource::Dump(d) => d.remaining(),
        }
    }
}

impl Iterator for Snapshots {
    type Item = Result<ParticleSnapshot>;
    fn next(&mut self) -> Option<Self::Item> {
        let raw = match &mut self.source {
            SnapshotSource::Read(v) => Ok(v.next()?),
            SnapshotSource::Dump(d) => d.next()?,
        };
        Some(raw.and_then(|raw| to_metres(&self.path, raw, self.length_unit)))
    }
}

/// Opens `path` for reading its selected snapshots one at a time (see [`Snapshots`]); format,
/// structure and selection errors are returned here, errors inside a snapshot by the iterator.
pub fn open_particles(path: &Path, opts: &ReadOptions) -> Result<Snapshots> {
    let streamed = match opts.format {
        Some(f) => f == Format::LammpsDump,
        None => dump_by_content(path)? == Some(Format::LammpsDump),
    };
    let source = if streamed {
        SnapshotSource::Dump(lammps::DumpSnapshots::open(path, opts.timestep)?)
    } else {
        let text = read_text(path)?;
        let format = match opts.format {
            Some(f) => f,
            None => Format::detect(path, &text)?,
        };
        let raws = match format {
            Format::LammpsDump => lammps::parse(path, &text, opts.timestep)?,
            Format::LammpsLocal => return Err(Error::parse(
                path,
                None,
                "this is a `dump local` file (bond/contact pairs, no particles); pass it with --bonds",
            )),
            Format::Yade => vec![yade::parse(path, &text)?],
            Format::Vtk => vec![vtk::parse(path, &text)?],
            Format::Vtp => vec![vtp::parse(path, &text)?],
            Format::Edem => edem::parse(path, &text, &opts.columns, opts.timestep)?,
        };
        SnapshotSource::Read(raws.into_iter())
    };
    Ok(Snapshots {
        path: path.to_path_buf(),
        length_unit: opts.length_unit,
        source,
    })
}

/// [`Format::detect`]'s answer for a file whose first non-blank line is an `ITEM:` line (a
/// LAMMPS dump, custom or local), read line by line up to its first data header; `None` for
/// any other file.
fn dump_by_content(path: &Path) -> Result<Option<Format>> {
    use lines::LineSource;
    let mut src = lines::FileLines::open(path)?;
    let mut i = 0;
    let first = loop {
        match src.line(i)? {
            None => return Ok(None),
            Some(l) if l.trim().is_empty() => {}
            Some(l) => break l.trim().to_string(),
        }
        src.release(i);
        i += 1;
    };
    if !first.starts_with("ITEM:") {
        return Ok(None);
    }
    while let Some(l) = src.line(i)? {
        let l = l.trim();
        if l.starts_with("ITEM: ATOMS") {
            return Ok(Some(Format::LammpsDump));
        }
        if l.starts_with("ITEM: ENTRIES") || l.starts_with("ITEM: NUMBER OF ENTRIES") {
            return Ok(Some(Format::LammpsLocal));
        }
        src.release(i);
        i += 1;
    }
    Ok(Some(Format::LammpsDump))
}

/// A reader's snapshot in metres, checked.
fn to_metres(
    path: &Path,
    raw: RawSnapshot,
    length_unit: Option<LengthUnit>,
) -> Result<ParticleSnapshot> {
    let factor = units::resolve(path, &raw.unit, length_unit)?;
    let mut p = raw.particles;
    if factor != 1.0 {
        for q in &mut p.positions {
            for c in q.iter_mut() {
                *c *= factor;
            }
        }
        for r in &mut p.radii {
            *r *= factor;
        }
        if let (Some(v), Some(vf)) = (p.velocities.as_mut(), raw.unit.velocity_factor(factor)) {
            for q in v.iter_mut() {
                for c in q.iter_mut() {
                    *c *= vf;
                }
            }
        }
    }
    check(path, &p, &raw.unit, length_unit)?;
    Ok(p)
}

/// Reads the bonds of `particles` from a bonds file (`dump local`, or a VTK/VTP file with
/// lines). A `dump local` file with several snapshots must have one at the particles' time step.
pub fn read_bonds(
    path: &Path,
    opts: &ReadOptions,
    particles: &ParticleSnapshot,
) -> Result<Vec<Bond>> {
    let text = read_text(path)?;
    let format = match opts.format {
        Some(Format::LammpsLocal) | None => match Format::detect(path, &text) {
            Ok(f) => f,
            // A plain whitespace table of id pairs has no signature of its own.
            Err(_) if pairs::looks_like_pairs(&text) => {
                return check_bond_ids(path, pairs::parse(path, &text)?, particles)
            }
            Err(e) => return Err(e),
        },
        Some(f) => f,
    };
    if format == Format::Edem && pairs::looks_like_pairs(&text) {
        return check_bond_ids(path, pairs::parse(path, &text)?, particles);
    }
    let bonds = match format {
        Format::LammpsLocal => {
            lammps_local::parse(path, &text, opts.bond_columns.as_ref(), particles.timestep)?
        }
        Format::Vtp => vtp::parse_bonds(path, &text, particles, opts.length_unit)?,
        Format::Vtk => vtk::parse_bonds(path, &text, particles, opts.length_unit)?,
        f => {
            return Err(Error::parse(
                path,
                None,
                format!(
                    "a bonds file must be a `dump local`, VTK or VTP file with lines, or a plain table of id pairs (`id1 id2` per line), not {}",
                    f.name()
                ),
            ))
        }
    };
    check_bond_ids(path, bonds, particles)
}

/// Checks that every bond names particles of the snapshot.
fn check_bond_ids(
    path: &Path,
    bonds: Vec<Bond>,
    particles: &ParticleSnapshot,
) -> Result<Vec<Bond>> {
    let idx = particles.index_of();
    for b in &bonds {
        for id in [b.a, b.b] {
            if !idx.contains_key(&id) {
                return Err(Error::parse(
                    path,
                    None,
                    format!(
                        "bond {}–{} names particle {} which is not in the particle snapshot",
                        b.a.0, b.b.0, id.0
                    ),
                ));
            }
        }
    }
    Ok(bonds)
}

/// Maps points of a bonds file to particle ids by position: each point must lie within a
/// tenth of a radius of one particle centre.
pub(crate) fn match_points(
    path: &Path,
    pts: &[[f64; 3]],
    particles: &ParticleSnapshot,
) -> Result<Vec<FileId>> {
    let rmax = particles.radii.iter().copied().fold(0.0, f64::max);
    let grid = crate::render::grid::Grid::new(&particles.positions, rmax.max(1e-12));
    pts.iter()
        .enumerate()
        .map(|(k, p)| {
            let mut best: Option<(f64, usize)> = None;
            grid.near(p, rmax, |j| {
                let q = particles.positions[j];
                let d = ((p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2) + (p[2] - q[2]).powi(2)).sqrt();
                if d <= 0.1 * particles.radii[j] && best.is_none_or(|(bd, _)| d < bd) {
                    best = Some((d, j));
                }
            });
            best.map(|(_, j)| particles.ids[j]).ok_or_else(|| {
                Error::parse(
                    path,
                    None,
                    format!(
                        "bond point {k} at ({:.6e}, {:.6e}, {:.6e}) m is at no particle centre (give the file an `id` array)",
                        p[0], p[1], p[2]
                    ),
                )
            })
        })
        .collect()
}

fn read_text(path: &Path) -> Result<String> {
    let bytes = std::fs::read(path).map_err(|e| Error::io(path, e))?;
    String::from_utf8(bytes).map_err(|e| {
        let upto = &e.as_bytes()[..e.utf8_error().valid_up_to()];
        let line = upto.iter().filter(|&&b| b == b'\n').count() + 1;
        Error::parse(
            path,
            Some(line),
            "not UTF-8 text (binary files are not supported)",
        )
    })
}

/// The radius range a stalk particle can have (m): 1 µm to 10 mm.
pub const PLAUSIBLE_RADIUS_M: (f64, f64) = (1e-6, 1e-2);

/// Checks ids are unique, radii positive, and the median radius plausible.
fn check(
    path: &Path,
    p: &ParticleSnapshot,
    unit: &UnitSource,
    flag: Option<LengthUnit>,
) -> Result<()> {
    if p.is_empty() {
        return Err(Error::parse(path, None, "the snapshot has no particles"));
    }
    let mut seen = std::collections::HashSet::with_capacity(p.len());
    for id in &p.ids {
        if !seen.insert(*id) {
            return Err(Error::parse(
                path,
                None,
                format!("particle id {} appears twice in one snapshot", id.0),
            ));
        }
    }
    for (i, &r) in p.radii.iter().enumerate() {
        if !(r > 0.0 && r.is_finite()) {
            return Err(Error::parse(
                path,
                None,
                format!("particle {} has radius {r} (must be > 0)", p.ids[i].0),
            ));
        }
    }
    if let Some(i) = p
        .positions
        .iter()
        .position(|q| q.iter().any(|c| !c.is_finite()))
    {
        return Err(Error::parse(
            path,
            None,
            format!("particle {} has a non-finite position", p.ids[i].0),
        ));
    }
    if p.len() > 1 && p.positions.iter().all(|q| *q == p.positions[0]) {
        return Err(Error::parse(
            path,
            None,
            format!(
                "all {} particles are at one point ({:e}, {:e}, {:e}); no stalk to render",
                p.len(),
                p.positions[0][0],
                p.positions[0][1],
                p.positions[0][2]
            ),
        ));
    }
    let mut rs = p.radii.clone();
    rs.sort_by(f64::total_cmp);
    let med = rs[rs.len() / 2];
    let (lo, hi) = PLAUSIBLE_RADIUS_M;
    if !(lo..=hi).contains(&med) {
        let how = match (unit, flag) {
            (UnitSource::File { name, .. }, _) => format!("the file's unit `{name}`"),
            (_, Some(u)) => format!("--length-unit {}", u.name()),
            _ => "metres (the default)".to_string(),
        };
        return Err(Error::parse(
            path,
            None,
            format!(
                "median particle radius {med:.3e} m (lengths read as {how}) is implausible for a stalk particle \
                 (expected 1 µm to 10 mm); pass --length-unit m|mm|um to give the file's unit"
            ),
        ));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn timestep_sel_parses() {
        assert_eq!("last".parse::<TimestepSel>().unwrap(), TimestepSel::Last);
        assert_eq!("all".parse::<TimestepSel>().unwrap(), TimestepSel::All);
        assert_eq!("20".parse::<TimestepSel>().unwrap(), TimestepSel::Step(20));
        assert!("-1".parse::<TimestepSel>().is_err());
    }

    #[test]
    fn detect_by_content_and_extension() {
        let p = Path::new("a.txt");
        assert_eq!(
            Format::detect(p, "ITEM: TIMESTEP\n0\nITEM: NUMBER OF ATOMS\n").unwrap(),
            Format::LammpsDump
        );
        assert_eq!(
            Format::detect(p, "ITEM: TIMESTEP\n0\nITEM: NUMBER OF ENTRIES\n").unwrap(),
            Format::LammpsLocal
        );
        assert_eq!(
            Format::detect(p, "#format x_y_z_r\n").unwrap(),
            Format::Yade
        );
        assert_eq!(
            Format::detect(p, "# vtk DataFile Version 3.0.\n").unwrap(),
            Format::Vtk
        );
        assert_eq!(
            Format::detect(Path::new("a.csv"), "ID,Position X [m]\n").unwrap(),
            Format::Edem
        );
        assert!(Format::detect(p, "hello\n").is_err());
    }
}
