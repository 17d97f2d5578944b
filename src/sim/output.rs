//! Output files: particle snapshots as LAMMPS `dump custom` text (read by the renderer, OVITO
//! and LAMMPS tools) with the intact bonds of the same step as a LAMMPS `dump local` file, the
//! same as VTK PolyData (`.vtp`, with a `.pvd` time series for ParaView), and the broken-bond
//! log. All SI units. Files appear atomically when the run ends.

use std::fmt::Write as _;
use std::io::Write as _;
use std::path::{Path, PathBuf};

use super::system::System;
use crate::error::{Error, Result};
use crate::table::{fmt_f64, persist_atomic, write_atomic, Table};

/// File names inside the output folder.
pub mod names {
    /// Force–displacement samples.
    pub const FORCE_CSV: &str = "force.csv";
    /// Run summary.
    pub const SUMMARY_JSON: &str = "summary.json";
    /// Broken-bond log.
    pub const BROKEN_BONDS_CSV: &str = "broken_bonds.csv";
    /// Particle snapshots (all, one after another), LAMMPS `dump custom`.
    pub const PARTICLES_DUMP: &str = "particles.dump";
    /// Intact bonds of the same snapshots, LAMMPS `dump local`.
    pub const BONDS_DUMP: &str = "bonds.dump";
    /// ParaView time series of the VTP snapshots.
    pub const PVD: &str = "particles.pvd";
    /// Folder of the VTP snapshots (`particles_<step>.vtp`, `bonds_<step>.vtp`).
    pub const VTP_DIR: &str = "vtp";
}

/// Writes snapshots while a run goes; [`SnapshotWriter::finish`] moves them into place.
pub struct SnapshotWriter {
    dir: PathBuf,
    particles: tempfile::NamedTempFile,
    bonds: tempfile::NamedTempFile,
    vtp: bool,
    series: Vec<(f64, u64)>,
    buf: String,
}

fn io(path: &Path) -> impl Fn(std::io::Error) -> Error + '_ {
    move |e| Error::io(path, e)
}

impl SnapshotWriter {
    /// Starts writing into `dir` (created if needed); `vtp` adds VTP files.
    pub fn new(dir: &Path, vtp: bool) -> Result<SnapshotWriter> {
        std::fs::create_dir_all(dir).map_err(io(dir))?;
        if vtp {
            let v = dir.join(names::VTP_DIR);
            std::fs::create_dir_all(&v).map_err(io(&v))?;
        }
        let particles = tempfile::NamedTempFile::new_in(dir).map_err(io(dir))?;
        let bonds = tempfile::NamedTempFile::new_in(dir).map_err(io(dir))?;
        Ok(SnapshotWriter {
            dir: dir.to_path_buf(),
            particles,
            bonds,
            vtp,
            series: Vec::new(),
            buf: String::new(),
        })
    }

    /// Appends the current state.
    pub fn write(&mut self, sys: &System) -> Result<()> {
        let p = &sys.particles;
        let (lo, hi) = p.bounds();
        let mut nb = vec![0u32; p.len()];
        for (l, s) in sys.bonds.links.iter().zip(sys.bonds.state.iter()) {
            if s.intact {
                nb[l.i as usize] += 1;
                nb[l.j as usize] += 1;
            }
        }
        let b = &mut self.buf;
        b.clear();
        let bounds = |b: &mut String| {
            for k in 0..3 {
                let _ = writeln!(b, "{:.16e} {:.16e}", lo.get(k), hi.get(k));
            }
        };
        let _ = write!(
            b,
            "ITEM: UNITS\nsi\nITEM: TIME\n{:.16e}\nITEM: TIMESTEP\n{}\nITEM: NUMBER OF ATOMS\n{}\nITEM: BOX BOUNDS ff ff ff\n",
            sys.time_s,
            sys.steps,
            p.len()
        );
        bounds(b);
        b.push_str(
            "ITEM: ATOMS id type x y z radius vx vy vz omegax omegay omegaz fx fy fz fixed bonds\n",
        );
        for (i, &nbi) in nb.iter().enumerate() {
            let (x, v, w, f) = (p.pos[i], p.vel[i], p.omega[i], p.force[i]);
            let _ = writeln!(
                b,
                "{} {} {:.9e} {:.9e} {:.9e} {:.9e} {:.6e} {:.6e} {:.6e} {:.6e} {:.6e} {:.6e} {:.6e} {:.6e} {:.6e} {} {}",
                p.tag[i],
                p.material[i] as u32 + 1,
                x.x,
                x.y,
                x.z,
                p.radius[i],
                v.x,
                v.y,
                v.z,
                w.x,
                w.y,
                w.z,
                f.x,
                f.y,
                f.z,
                p.fixed[i] as u8,
                nbi
            );
        }
        let path = self.particles.path().to_path_buf();
        self.particles.write_all(b.as_bytes()).map_err(io(&path))?;
        b.clear();
        let intact = sys.bonds.state.iter().filter(|s| s.intact).count();
        let _ = write!(
            b,
            "ITEM: TIMESTEP\n{}\nITEM: NUMBER OF ENTRIES\n{}\nITEM: BOX BOUNDS ff ff ff\n",
            sys.steps, intact
        );
        bounds(b);
        b.push_str("ITEM: ENTRIES batom1 batom2 btype\n");
        for (l, s) in sys.bonds.links.iter().zip(sys.bonds.state.iter()) {
            if s.intact {
                let _ = writeln!(
                    b,
                    "{} {} {}",
                    p.tag[l.i as usize],
                    p.tag[l.j as usize],
                    l.class + 1
                );
            }
        }
        let path = self.bonds.path().to_path_buf();
        self.bonds.write_all(b.as_bytes()).map_err(io(&path))?;
        if self.vtp {
            let d = self.dir.join(names::VTP_DIR);
            write_atomic(
                &d.join(format!("particles_{:09}.vtp", sys.steps)),
                particles_vtp(sys, &nb).as_bytes(),
            )?;
            write_atomic(
                &d.join(format!("bonds_{:09}.vtp", sys.steps)),
                bonds_vtp(sys).as_bytes(),
            )?;
        }
        self.series.push((sys.time_s, sys.steps));
        Ok(())
    }

    /// Moves the dump files into place and writes the `.pvd` series.
    pub fn finish(self) -> Result<()> {
        persist_atomic(self.particles, &self.dir.join(names::PARTICLES_DUMP))?;
        persist_atomic(self.bonds, &self.dir.join(names::BONDS_DUMP))?;
        if self.vtp {
            let mut s = String::from("<?xml version=\"1.0\"?>\n<VTKFile type=\"Collection\" version=\"0.1\" byte_order=\"LittleEndian\">\n  <Collection>\n");
            for (t, step) in &self.series {
                let _ = writeln!(s, "    <DataSet timestep=\"{t:.9e}\" part=\"0\" file=\"{}/particles_{step:09}.vtp\"/>", names::VTP_DIR);
                let _ = writeln!(s, "    <DataSet timestep=\"{t:.9e}\" part=\"1\" file=\"{}/bonds_{step:09}.vtp\"/>", names::VTP_DIR);
            }
            s.push_str("  </Collection>\n</VTKFile>\n");
            write_atomic(&self.dir.join(names::PVD), s.as_bytes())?;
        }
        Ok(())
    }
}

fn join<T>(it: impl Iterator<Item = T>, f: impl Fn(&mut String, T)) -> String {
    let mut s = String::new();
    for (k, x) in it.enumerate() {
        if k > 0 {
            s.push(' ');
        }
        f(&mut s, x);
    }
    s
}

fn points(sys: &System) -> String {
    join(sys.particles.pos.iter(), |s, p| {
        let _ = write!(s, "{:.9e} {:.9e} {:.9e}", p.x, p.y, p.z);
    })
}

fn particles_vtp(sys: &System, nb: &[u32]) -> String {
    let p = &sys.particles;
    let n = p.len();
    let ints = |f: &dyn Fn(usize) -> u64| {
        join(0..n, |s, i| {
            let _ = write!(s, "{}", f(i));
        })
    };
    let vecs = |v: &[super::vec3::Vec3]| {
        join(v.iter(), |s, x| {
            let _ = write!(s, "{:.6e} {:.6e} {:.6e}", x.x, x.y, x.z);
        })
    };
    format!(
        "<?xml version=\"1.0\"?>\n<VTKFile type=\"PolyData\" version=\"0.1\" byte_order=\"LittleEndian\">\n  <PolyData>\n    <Piece NumberOfPoints=\"{n}\" NumberOfVerts=\"{n}\" NumberOfLines=\"0\" NumberOfStrips=\"0\" NumberOfPolys=\"0\">\n      <PointData Scalars=\"radius\" Vectors=\"velocity\">\n        <DataArray type=\"Int64\" Name=\"id\" format=\"ascii\">{}</DataArray>\n        <DataArray type=\"Int32\" Name=\"type\" format=\"ascii\">{}</DataArray>\n        <DataArray type=\"Float64\" Name=\"radius\" format=\"ascii\">{}</DataArray>\n        <DataArray type=\"Float64\" Name=\"velocity\" NumberOfComponents=\"3\" format=\"ascii\">{}</DataArray>\n        <DataArray type=\"Float64\" Name=\"force\" NumberOfComponents=\"3\" format=\"ascii\">{}</DataArray>\n        <DataArray type=\"Int32\" Name=\"fixed\" format=\"ascii\">{}</DataArray>\n        <DataArray type=\"Int32\" Name=\"bonds\" format=\"ascii\">{}</DataArray>\n      </PointData>\n      <Points>\n        <DataArray type=\"Float64\" NumberOfComponents=\"3\" format=\"ascii\">{}</DataArray>\n      </Points>\n      <Verts>\n        <DataArray type=\"Int32\" Name=\"connectivity\" format=\"ascii\">{}</DataArray>\n        <DataArray type=\"Int32\" Name=\"offsets\" format=\"ascii\">{}</DataArray>\n      </Verts>\n    </Piece>\n  </PolyData>\n</VTKFile>\n",
        ints(&|i| p.tag[i]),
        ints(&|i| p.material[i] as u64 + 1),
        join(p.radius.iter(), |s, r| {
            let _ = write!(s, "{r:.9e}");
        }),
        vecs(&p.vel),
        vecs(&p.force),
        ints(&|i| p.fixed[i] as u64),
        ints(&|i| nb[i] as u64),
        points(sys),
        ints(&|i| i as u64),
        ints(&|i| i as u64 + 1),
    )
}

fn bonds_vtp(sys: &System) -> String {
    let n = sys.particles.len();
    let intact: Vec<_> = sys
        .bonds
        .links
        .iter()
        .zip(sys.bonds.state.iter())
        .filter(|(_, s)| s.intact)
        .collect();
    let m = intact.len();
    format!(
        "<?xml version=\"1.0\"?>\n<VTKFile type=\"PolyData\" version=\"0.1\" byte_order=\"LittleEndian\">\n  <PolyData>\n    <Piece NumberOfPoints=\"{n}\" NumberOfVerts=\"0\" NumberOfLines=\"{m}\" NumberOfStrips=\"0\" NumberOfPolys=\"0\">\n      <Points>\n        <DataArray type=\"Float64\" NumberOfComponents=\"3\" format=\"ascii\">{}</DataArray>\n      </Points>\n      <Lines>\n        <DataArray type=\"Int32\" Name=\"connectivity\" format=\"ascii\">{}</DataArray>\n        <DataArray type=\"Int32\" Name=\"offsets\" format=\"ascii\">{}</DataArray>\n      </Lines>\n      <CellData>\n        <DataArray type=\"Int32\" Name=\"btype\" format=\"ascii\">{}</DataArray>\n        <DataArray type=\"Float64\" Name=\"normal_force\" format=\"ascii\">{}</DataArray>\n      </CellData>\n    </Piece>\n  </PolyData>\n</VTKFile>\n",
        points(sys),
        join(intact.iter(), |s, (l, _)| {
            let _ = write!(s, "{} {}", l.i, l.j);
        }),
        join(0..m, |s, k| {
            let _ = write!(s, "{}", 2 * (k + 1));
        }),
        join(intact.iter(), |s, (l, _)| {
            let _ = write!(s, "{}", l.class + 1);
        }),
        join(intact.iter(), |s, (_, st)| {
            let _ = write!(s, "{:.6e}", st.normal_force);
        }),
    )
}

/// The broken-bond log as a table: `time_s, bond, id1, id2, x_m, y_m, z_m, mode, sigma_pa,
/// tau_pa, normal_force_n, energy_j`.
pub fn broken_bonds_table(sys: &System) -> Table {
    let mut t = Table::new([
        "time_s",
        "bond",
        "id1",
        "id2",
        "x_m",
        "y_m",
        "z_m",
        "mode",
        "sigma_pa",
        "tau_pa",
        "normal_force_n",
        "energy_j",
    ]);
    for b in &sys.broken {
        let tag = |p: super::ids::ParticleId| sys.particles.tag[p.idx()].to_string();
        t.rows.push(vec![
            fmt_f64(b.time_s),
            b.bond.0.to_string(),
            tag(b.particles[0]),
            tag(b.particles[1]),
            fmt_f64(b.position.x),
            fmt_f64(b.position.y),
            fmt_f64(b.position.z),
            b.mode.as_str().to_string(),
            fmt_f64(b.sigma_pa),
            fmt_f64(b.tau_pa),
            fmt_f64(b.normal_force_n),
            fmt_f64(b.energy_j),
        ]);
    }
    t
}
