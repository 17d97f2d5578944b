//! Fracture-mode classification of a cut stalk from its bond network: is the stalk separated
//! (no chain of intact bonds joins the two clamped ends), where did it separate — at the blade
//! or near the clamps — and which particles float free.
//!
//! The *separating* bonds are the broken bonds whose two particles end up in different
//! fragments, one of them held by a clamp: together they are the fracture surfaces of the two
//! retained pieces. Their positions at failure (bond centres, from the broken-bond log) say
//! where the stalk came apart:
//! - `blade_shear`: most (≥ 60 %) lie in the blade's band (the blade's thickness plus two
//!   particle diameters above and below) — the cut the tool is meant to make;
//! - `clamp_tensile`: most lie near the clamps (the outer quarter of the free span at each end)
//!   — the stalk bent away from the tool and tore at its supports;
//! - `mixed`: neither;
//! - `incomplete`: the stalk is not separated (bonds still span the cut).
//!
//! The label is by location; the tensile/shear shares of the separating bonds (the mode of each
//! failure in the log) are reported beside it.

use serde::Serialize;

use crate::sim::BreakMode;
use crate::sim::System;
use crate::union_find::UnionFind;

/// The fracture classes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum FractureMode {
    /// Separated at the blade.
    BladeShear,
    /// Separated near the clamps.
    ClampTensile,
    /// Separated, neither mostly at the blade nor mostly near the clamps.
    Mixed,
    /// Not separated: intact bonds still join the two clamped ends.
    Incomplete,
}

impl FractureMode {
    /// The table value.
    pub fn name(self) -> &'static str {
        match self {
            FractureMode::BladeShear => "blade_shear",
            FractureMode::ClampTensile => "clamp_tensile",
            FractureMode::Mixed => "mixed",
            FractureMode::Incomplete => "incomplete",
        }
    }
}

/// Where along the stalk the classification looks.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Zones {
    /// The blade band (z lower, z upper), m.
    pub blade_band_m: (f64, f64),
    /// Bonds below this height are near the root clamp, m.
    pub clamp_min_until_m: f64,
    /// Bonds above this height are near the top clamp, m.
    pub clamp_max_from_m: f64,
    /// The cut plane used to count spanning bonds (the blade's mid-plane), m.
    pub cut_plane_m: f64,
}

impl Zones {
    /// The zones for a stalk from `z_lo` to `z_hi`, clamped over `clamp_m` at each end, cut by
    /// a blade occupying `blade` (z lower, upper), particles of median diameter `d`.
    pub fn new(z_lo: f64, z_hi: f64, clamp_m: f64, blade: (f64, f64), d: f64) -> Zones {
        let (a, b) = (z_lo + clamp_m, z_hi - clamp_m);
        let q = 0.25 * (b - a).max(0.0);
        Zones {
            blade_band_m: (blade.0 - 2.0 * d, blade.1 + 2.0 * d),
            clamp_min_until_m: a + q,
            clamp_max_from_m: b - q,
            cut_plane_m: 0.5 * (blade.0 + blade.1),
        }
    }
    fn at_blade(&self, z: f64) -> bool {
        z >= self.blade_band_m.0 && z <= self.blade_band_m.1
    }
    fn near_clamp(&self, z: f64) -> bool {
        z <= self.clamp_min_until_m || z >= self.clamp_max_from_m
    }
    /// `blade`, `clamp` or `between` for a height.
    pub fn region(&self, z: f64) -> &'static str {
        if self.at_blade(z) {
            "blade"
        } else if self.near_clamp(z) {
            "clamp"
        } else {
            "between"
        }
    }
}

/// The classification of one cut.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Fracture {
    /// The class.
    pub mode: FractureMode,
    /// No chain of intact bonds joins the two clamped ends.
    pub separated: bool,
    /// Intact bonds crossing the blade's mid-plane at the end.
    pub bonds_spanning_cut: usize,
    /// Broken bonds that separate a clamped piece from the rest.
    pub separating_bonds: usize,
    /// Share of the separating bonds in the blade band.
    pub separating_blade_frac: f64,
    /// Share of the separating bonds near the clamps.
    pub separating_clamp_frac: f64,
    /// Share of the separating bonds that failed in tension.
    pub separating_tensile_frac: f64,
    /// Median height of the first 5 % of failures (at least 1, at most 20), m.
    pub initiation_z_m: Option<f64>,
    /// Region of the initiation: `blade`, `clamp` or `between`.
    pub initiation: Option<&'static str>,
    /// Particles attached to no clamp by intact bonds (chips, debris, lost particles).
    pub floating_particles: usize,
    /// For each broken-bond log entry: its region and whether it is a separating bond.
    #[serde(skip)]
    pub log: Vec<(&'static str, bool)>,
    /// The zones used.
    pub zones: Zones,
}

/// The fragments of the intact-bond graph.
pub(crate) fn fragments(sys: &System) -> UnionFind {
    let mut g = UnionFind::new(sys.particles.len());
    for (l, s) in sys.bonds.links.iter().zip(sys.bonds.state.iter()) {
        if s.intact {
            g.union(l.i as usize, l.j as usize);
        }
    }
    g
}

/// Whether the intact bonds still join a particle of `min_clamp` to one of `max_clamp`.
pub fn joined(sys: &System, min_clamp: &[usize], max_clamp: &[usize]) -> bool {
    let mut g = fragments(sys);
    let roots: std::collections::HashSet<usize> = min_clamp.iter().map(|&i| g.find(i)).collect();
    max_clamp.iter().any(|&i| roots.contains(&g.find(i)))
}

/// Classifies the state of `sys` at the end of a cut; `min_clamp`, `max_clamp` are the
/// particles clamped at the root and the top end.
pub fn classify(sys: &System, min_clamp: &[usize], max_clamp: &[usize], zones: Zones) -> Fracture {
    let p = &sys.particles;
    let mut g = fragments(sys);
    let n = p.len();
    let root: Vec<usize> = (0..n).map(|i| g.find(i)).collect();
    let mut held = vec![false; n];
    let clamp_roots: std::collections::HashSet<usize> = min_clamp
        .iter()
        .chain(max_clamp)
        .map(|&i| root[i])
        .collect();
    for i in 0..n {
        held[i] = clamp_roots.contains(&root[i]);
    }
    let min_roots: std::collections::HashSet<usize> = min_clamp.iter().map(|&i| root[i]).collect();
    let separated = !max_clamp.iter().any(|&i| min_roots.contains(&root[i]));
    let floating = held.iter().filter(|h| !**h).count();
    let mut spanning = 0;
    for (l, s) in sys.bonds.links.iter().zip(sys.bonds.state.iter()) {
        if s.intact {
            let (za, zb) = (p.pos[l.i as usize].z, p.pos[l.j as usize].z);
            if (za - zones.cut_plane_m) * (zb - zones.cut_plane_m) < 0.0 {
                spanning += 1;
            }
        }
    }
    let mut log = Vec::with_capacity(sys.broken.len());
    let (mut sep, mut at_blade, mut at_clamp, mut tensile) = (0usize, 0usize, 0usize, 0usize);
    for b in &sys.broken {
        let (i, j) = (b.particles[0].idx(), b.particles[1].idx());
        let z = b.position.z;
        let separating = root[i] != root[j] && (held[i] || held[j]);
        log.push((zones.region(z), separating));
        if separating {
            sep += 1;
            if zones.at_blade(z) {
                at_blade += 1;
            } else if zones.near_clamp(z) {
                at_clamp += 1;
            }
            if b.mode == BreakMode::Tensile {
                tensile += 1;
            }
        }
    }
    let frac = |k: usize| if sep > 0 { k as f64 / sep as f64 } else { 0.0 };
    let mode = if !separated {
        FractureMode::Incomplete
    } else if frac(at_blade) >= 0.6 {
        FractureMode::BladeShear
    } else if frac(at_clamp) >= 0.6 {
        FractureMode::ClampTensile
    } else {
        FractureMode::Mixed
    };
    let first = (sys.broken.len() / 20).clamp(1, 20).min(sys.broken.len());
    let initiation_z_m = if first > 0 {
        let mut zs: Vec<f64> = sys.broken[..first].iter().map(|b| b.position.z).collect();
        zs.sort_by(f64::total_cmp);
        Some(zs[zs.len() / 2])
    } else {
        None
    };
    Fracture {
        mode,
        separated,
        bonds_spanning_cut: spanning,
        separating_bonds: sep,
        separating_blade_frac: frac(at_blade),
        separating_clamp_frac: frac(at_clamp),
        separating_tensile_frac: frac(tensile),
        initiation: initiation_z_m.map(|z| zones.region(z)),
        initiation_z_m,
        floating_particles: floating,
        log,
        zones,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::{BondFormation, MaterialTable, Particles, SimParams, Vec3};

    /// A column of 10 bonded spheres along z (z = 0.5, 1.5, ... mm).
    fn column() -> System {
        let mut p = Particles::default();
        for k in 0..10 {
            p.push(
                k + 1,
                Vec3::new(0.0, 0.0, (k as f64 + 0.5) * 1e-3),
                0.5e-3,
                1000.0,
                0,
            );
        }
        let mats = MaterialTable::new(
            vec![crate::sim::Material::default(); 4],
            [crate::sim::BondParams::default(); 3],
        );
        let mut s = System::new(p, mats, SimParams::default());
        s.form_bonds(&BondFormation::default());
        s
    }

    fn break_bond(s: &mut System, k: usize) {
        s.bonds.state.break_bond(k);
        let l = s.bonds.links[k];
        s.broken.push(crate::sim::BrokenBond {
            bond: crate::sim::BondId(k as u32),
            particles: [crate::sim::ParticleId(l.i), crate::sim::ParticleId(l.j)],
            time_s: 0.0,
            position: (s.particles.pos[l.i as usize] + s.particles.pos[l.j as usize]) * 0.5,
            mode: BreakMode::Shear,
            sigma_pa: 0.0,
            tau_pa: 0.0,
            normal_force_n: 0.0,
            energy_j: 0.0,
        });
    }

    #[test]
    fn classes_follow_where_the_column_broke() {
        let zones = Zones::new(0.0, 10e-3, 1e-3, (4.8e-3, 5.2e-3), 1e-3);
        let (lo, hi) = (vec![0usize], vec![9usize]);
        let mut s = column();
        assert_eq!(s.bonds.len(), 9);
        let f = classify(&s, &lo, &hi, zones);
        assert_eq!(f.mode, FractureMode::Incomplete);
        assert_eq!(f.bonds_spanning_cut, 1);
        // Break at the blade (the bond between z = 4.5 and 5.5 mm).
        break_bond(&mut s, 4);
        let f = classify(&s, &lo, &hi, zones);
        assert_eq!(f.mode, FractureMode::BladeShear);
        assert_eq!((f.separating_bonds, f.floating_particles), (1, 0));
        // Break next to the root clamp as well: particles 2..=4 float between two cracks.
        let mut s = column();
        break_bond(&mut s, 1);
        break_bond(&mut s, 8);
        let f = classify(&s, &lo, &hi, zones);
        assert_eq!(f.mode, FractureMode::ClampTensile);
        assert_eq!(f.floating_particles, 7);
        assert_eq!(f.initiation, Some("clamp"));
    }
}
