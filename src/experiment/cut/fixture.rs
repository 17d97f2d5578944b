//! The cutting test's fixture: the stalk as the cut sees it, the tool placed and set in motion,
//! the plan of the run (when the tool meets and has swept the stalk), the clamp sets.

use std::path::Path;

use serde::Serialize;

use super::kinematics::{
    phase_for_gap, rpm_to_rad_s, sweep_times, Footprint, Kinematics, SweepTimes,
};
use super::tool::ToolConfig;
use crate::error::{Error, Result};
use crate::experiment::scenario::tool_material;
use crate::experiment::scenario::Scenario;
use crate::sim::{System, Wall, WallId};

/// The stalk as the cut sees it: a cylinder along Z.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct StalkGeometry {
    /// Axis position (x, y), m.
    pub centre_m: [f64; 2],
    /// Outer radius (farthest particle surface from the axis), m.
    pub radius_m: f64,
    /// Lowest and highest particle surface along Z (the root end is the lowest), m.
    pub z_m: (f64, f64),
    /// Median particle diameter, m.
    pub particle_diameter_m: f64,
}

impl StalkGeometry {
    /// The stalk of the particles of `sys`.
    pub fn of(sys: &System) -> StalkGeometry {
        let p = &sys.particles;
        let n = p.len().max(1) as f64;
        let (mut cx, mut cy) = (0.0, 0.0);
        for x in &p.pos {
            cx += x.x;
            cy += x.y;
        }
        let (cx, cy) = (cx / n, cy / n);
        let mut r: f64 = 0.0;
        let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
        for (x, &ri) in p.pos.iter().zip(&p.radius) {
            r = r.max(((x.x - cx).powi(2) + (x.y - cy).powi(2)).sqrt() + ri);
            lo = lo.min(x.z - ri);
            hi = hi.max(x.z + ri);
        }
        let mut d: Vec<f64> = p.radius.iter().map(|r| 2.0 * r).collect();
        d.sort_by(f64::total_cmp);
        StalkGeometry {
            centre_m: [cx, cy],
            radius_m: r,
            z_m: (lo, hi),
            particle_diameter_m: d.get(d.len() / 2).copied().unwrap_or(0.0),
        }
    }
}

/// The cutting test in a system: the tool, its motion and the plan of the run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CutFixture {
    /// The tool's wall.
    pub tool: WallId,
    /// `modular`, `conventional` or `stl`.
    pub kind: &'static str,
    /// Its motion.
    pub kinematics: Kinematics,
    /// Tool diameter, m.
    pub tool_diameter_m: f64,
    /// The stalk.
    pub stalk: StalkGeometry,
    /// The blade's slab in the world (z lower, upper), m.
    pub blade_z_m: (f64, f64),
    /// Clamp length at each end, m.
    pub clamp_m: f64,
    /// When the tool first touches and has swept the stalk's cross-section.
    pub sweep: SweepTimes,
    /// Planned end: swept + residual, at most `max_time_s`, s.
    pub end_time_s: f64,
    /// Residual time, s.
    pub residual_s: f64,
    /// Peak window, s.
    pub peak_window_s: f64,
    /// Stop `residual_s` after separation.
    pub stop_when_separated: bool,
    /// Longest simulated time, s.
    pub max_time_s: f64,
}

/// Adds the tool of `sc` (`[tool]`, `[cut]`) to `sys`, places it and plans the run.
pub fn add_cut_fixture(sys: &mut System, sc: &Scenario, base: &Path) -> Result<CutFixture> {
    let tool_cfg = sc
        .tool
        .as_ref()
        .ok_or_else(|| Error::param("tool", "the cutting test needs a `[tool]` section"))?;
    let cfg = sc.cut.clone().unwrap_or_default();
    let tool = tool_cfg.build(base)?;
    let stalk = StalkGeometry::of(sys);
    let [cx, cy] = stalk.centre_m;
    let z0 = stalk.z_m.0 + tool.tip_clearance_m;
    let blade_z = (z0 + tool.blade_z_m.0, z0 + tool.blade_z_m.1);
    if blade_z.0 < stalk.z_m.0 + sc.clamps.length_m || blade_z.1 > stalk.z_m.1 - sc.clamps.length_m
    {
        return Err(Error::param(
            "tool.tip_clearance_m",
            format!(
                "the blade (z {:.4e} … {:.4e} m) must pass between the clamps (free stalk z {:.4e} … {:.4e} m)",
                blade_z.0,
                blade_z.1,
                stalk.z_m.0 + sc.clamps.length_m,
                stalk.z_m.1 - sc.clamps.length_m
            ),
        ));
    }
    let r0 = 0.5 * tool.diameter_m;
    let start = match (cfg.start_position_m, tool_cfg) {
        (Some(p), _) => p,
        (None, ToolConfig::Modular(m)) => {
            let rc = cfg.cut_radius_m.unwrap_or_else(|| m.mid_radius_m());
            [cx - rc, cy]
        }
        (None, ToolConfig::Conventional(_)) => [cx - (r0 + stalk.radius_m + cfg.start_gap_m), cy],
        (None, ToolConfig::Stl(_)) => {
            return Err(Error::param(
                "cut.start_position_m",
                "an STL tool needs its start position (x, y of the tool axis at t = 0)",
            ))
        }
    };
    let mut kin = Kinematics {
        omega_rad_s: rpm_to_rad_s(cfg.rpm),
        feed_m_s: cfg.feed_m_s,
        start_m: [start[0], start[1], z0],
        phase_rad: cfg.phase_deg.unwrap_or(0.0).to_radians(),
    };
    let fp = Footprint::new(&tool.mesh, stalk.z_m.0 - z0, stalk.z_m.1 - z0).ok_or_else(|| {
        Error::param(
            "tool.tip_clearance_m",
            "no part of the tool is at the height of the stalk",
        )
    })?;
    let centre = stalk.centre_m;
    if cfg.phase_deg.is_none() && !matches!(tool_cfg, ToolConfig::Conventional(_)) {
        kin.phase_rad = phase_for_gap(&fp, &kin, centre, stalk.radius_m, cfg.start_gap_m)
            .ok_or_else(|| {
                Error::param(
                    "cut.start_position_m",
                    "at no phase does the turning tool reach the stalk from this position (check cut_radius_m / start_position_m)",
                )
            })?;
    }
    if super::kinematics::overlaps(&fp, &kin, centre, stalk.radius_m, 0.0) {
        return Err(Error::param(
            "cut.phase_deg",
            "the tool starts inside the stalk; change the phase or the start position",
        ));
    }
    let sweep =
        sweep_times(&fp, &kin, centre, stalk.radius_m, 1e-5, cfg.max_time_s).ok_or_else(|| {
            Error::param(
                "cut.start_position_m",
                format!(
                    "the tool does not reach the stalk within max_time_s = {} s",
                    cfg.max_time_s
                ),
            )
        })?;
    let end = sweep
        .swept_s
        .map_or(cfg.max_time_s, |s| s + cfg.residual_s)
        .min(cfg.max_time_s);
    let steel = tool_material(sys)?;
    let id = sys.add_wall(Wall::new("tool", tool.mesh, kin.motion(), steel));
    Ok(CutFixture {
        tool: id,
        kind: tool.kind,
        kinematics: kin,
        tool_diameter_m: tool.diameter_m,
        stalk,
        blade_z_m: blade_z,
        clamp_m: sc.clamps.length_m,
        sweep,
        end_time_s: end,
        residual_s: cfg.residual_s,
        peak_window_s: cfg.peak_window_s,
        stop_when_separated: cfg.stop_when_separated,
        max_time_s: cfg.max_time_s,
    })
}

/// The clamped particles at the root (min z) and top (max z) ends.
pub(crate) fn clamp_sets(sys: &System, stalk: &StalkGeometry) -> (Vec<usize>, Vec<usize>) {
    let mid = 0.5 * (stalk.z_m.0 + stalk.z_m.1);
    let p = &sys.particles;
    // Particles that left the domain are frozen (`fixed`) too: they are not clamped.
    let mut lost = vec![false; p.len()];
    for id in &sys.lost {
        lost[id.idx()] = true;
    }
    let (mut lo, mut hi) = (Vec::new(), Vec::new());
    for (i, &gone) in lost.iter().enumerate() {
        if p.fixed[i] && !gone {
            if p.pos[i].z < mid {
                lo.push(i);
            } else {
                hi.push(i);
            }
        }
    }
    (lo, hi)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A particle that left the domain is frozen like a clamped one; it must not count as
    /// clamped (it made a separated stalk look joined and its face unscored).
    #[test]
    fn lost_particles_are_not_clamp_particles() {
        use crate::sim::{ParticleId, Particles, Vec3};
        let mut p = Particles::default();
        for k in 0..4u64 {
            p.push(
                k + 1,
                Vec3::new(0.0, 0.0, k as f64 * 1e-3),
                0.5e-3,
                1000.0,
                0,
            );
        }
        p.fixed[0] = true; // the root clamp
        p.fixed[3] = true; // the top clamp
        p.fixed[1] = true; // frozen because it left the domain
        let mats = crate::sim::MaterialTable::new(
            vec![crate::sim::Material::default(); 4],
            [crate::sim::BondParams::default(); 3],
        );
        let mut sys = System::new(p, mats, crate::sim::SimParams::default());
        sys.lost.push(ParticleId(1));
        let stalk = StalkGeometry {
            centre_m: [0.0, 0.0],
            radius_m: 0.5e-3,
            z_m: (-0.5e-3, 3.5e-3),
            particle_diameter_m: 1e-3,
        };
        assert_eq!(clamp_sets(&sys, &stalk), (vec![0], vec![3]));
    }
}
