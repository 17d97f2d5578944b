//! The bench shear test as a DEM fixture: a double-shear box. The stalk (along Z) passes
//! through the round holes of three steel plates: two fixed plates hold its two ends, the
//! middle plate — the blade, of the given thickness — sits between them with the given axial
//! clearance on each side and moves transversely (+X) at constant speed, shearing the stalk
//! across two planes. The holes are the stalk's diameter plus a radial clearance; the ends
//! can also be clamped (`[clamps]`). The measured force is the blade's resistance along its
//! motion; X plays the part of the bench's vertical.

use super::scenario::ShearConfig;
use crate::sim::StalkSpec;
use crate::sim::System;
use crate::sim::TriMesh;
use crate::sim::Vec3;
use crate::sim::WallId;
use crate::sim::{RigidMotion, Wall};

/// Material index of the tools in the scenario's material table.
pub const TOOL_MATERIAL: u8 = 3;

/// The shear fixture in a system.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ShearFixture {
    /// The moving blade.
    pub blade: WallId,
    /// The two supports (at smaller z, at larger z).
    pub supports: [WallId; 2],
    /// Unit direction of the blade's motion.
    pub direction: Vec3,
    /// Blade speed, m/s.
    pub speed_m_s: f64,
    /// Travel at which the test ends, m.
    pub max_travel_m: f64,
    /// Stop rule: force below this fraction of the peak...
    pub stop_fraction: f64,
    /// ...and this far past the peak, m.
    pub stop_after_peak_m: f64,
    /// Gap between blade and stalk at t = 0, m (travel counts from t = 0).
    pub start_gap_m: f64,
    /// Travel window of the force average whose maximum is the peak, m.
    pub peak_window_m: f64,
}

/// Facets of the plates' holes.
const HOLE_SEGMENTS: usize = 48;

/// Adds the blade and the two supports around a stalk built by `stalk`.
pub fn add_shear_fixture(sys: &mut System, stalk: &StalkSpec, cfg: &ShearConfig) -> ShearFixture {
    let r = 0.5 * stalk.diameter_m;
    let len = stalk.length_m;
    let zb = cfg.blade_z_m.unwrap_or(0.5 * len);
    let hole = r + cfg.hole_clearance_m;
    let outer = r + 3.0e-3;
    let ht = 0.5 * cfg.blade_thickness_m;
    let ring = |half: f64| {
        TriMesh::ring(hole, outer, half, HOLE_SEGMENTS)
            .expect("plates with positive sizes are valid rings")
    };
    let blade = Wall::new(
        "blade",
        ring(ht),
        RigidMotion {
            position_m: [0.0, 0.0, zb],
            velocity_m_s: [cfg.blade_speed_m_s, 0.0, 0.0],
            ..RigidMotion::default()
        },
        TOOL_MATERIAL,
    );
    let slot = ht + cfg.clearance_m;
    let overhang = 1.0e-3;
    let support = |name: &str, z0: f64, z1: f64| {
        Wall::new(
            name,
            ring(0.5 * (z1 - z0)),
            RigidMotion::fixed_at([0.0, 0.0, 0.5 * (z0 + z1)]),
            TOOL_MATERIAL,
        )
    };
    let blade = sys.add_wall(blade);
    let s0 = sys.add_wall(support("support_min", -overhang, zb - slot));
    let s1 = sys.add_wall(support("support_max", zb + slot, len + overhang));
    ShearFixture {
        blade,
        supports: [s0, s1],
        direction: Vec3::new(1.0, 0.0, 0.0),
        speed_m_s: cfg.blade_speed_m_s,
        max_travel_m: cfg.max_travel_m.unwrap_or(stalk.diameter_m),
        stop_fraction: cfg.stop_fraction,
        stop_after_peak_m: cfg.stop_after_peak_m,
        start_gap_m: cfg.hole_clearance_m,
        peak_window_m: cfg.peak_window_m,
    }
}
