//! Compound rotary–linear tool motion: rotation about the tool's own z axis at ω plus a
//! translation along the feed direction +X at v, from a start position and phase — and the
//! planning that goes with it: the phase (or position) at which the tool starts a given gap
//! from the stalk, when it first touches the stalk, and when it has swept the whole stalk
//! cross-section.
//!
//! Planning works on the tool's *footprint*: the projection onto the plane z = const of the
//! mesh triangles whose height range meets the stalk. A point of the stalk's cross-section
//! counts as swept once it has been under the footprint. The same test serves the parametric
//! tools and any STL tool.

use crate::sim::RigidMotion;
use crate::sim::TriMesh;
use crate::sim::Vec3;

/// Tool motion: ω about the tool's z axis (parallel to the world Z), v along +X.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Kinematics {
    /// Angular velocity about +Z, rad/s (> 0: counter-clockwise seen from +Z).
    pub omega_rad_s: f64,
    /// Feed speed along +X, m/s.
    pub feed_m_s: f64,
    /// World position of the tool frame's origin (on the tool axis) at t = 0, m.
    pub start_m: [f64; 3],
    /// Rotation of the tool about its axis at t = 0, rad.
    pub phase_rad: f64,
}

/// rev/min → rad/s.
pub fn rpm_to_rad_s(rpm: f64) -> f64 {
    rpm * 2.0 * std::f64::consts::PI / 60.0
}

impl Kinematics {
    /// The prescribed motion of the tool's wall.
    pub fn motion(&self) -> RigidMotion {
        RigidMotion {
            position_m: self.start_m,
            rotation_rad: [0.0, 0.0, self.phase_rad],
            velocity_m_s: [self.feed_m_s, 0.0, 0.0],
            angular_velocity_rad_s: [0.0, 0.0, self.omega_rad_s],
        }
    }
    /// Tool rotation at `t`, rad.
    pub fn angle_at(&self, t: f64) -> f64 {
        self.phase_rad + self.omega_rad_s * t
    }
    /// Tool-axis position at `t` (x, y), m.
    pub fn axis_at(&self, t: f64) -> [f64; 2] {
        [self.start_m[0] + self.feed_m_s * t, self.start_m[1]]
    }
    /// The world point `p` (x, y) in the tool's plan frame at time `t`.
    pub fn to_tool(&self, p: [f64; 2], t: f64) -> [f64; 2] {
        let [ax, ay] = self.axis_at(t);
        let (dx, dy) = (p[0] - ax, p[1] - ay);
        let (s, c) = self.angle_at(t).sin_cos();
        [c * dx + s * dy, -s * dx + c * dy]
    }
}

/// The plan-view footprint of a tool: its triangles projected onto the x–y plane of the tool
/// frame, binned in a uniform grid.
#[derive(Debug, Clone)]
pub struct Footprint {
    tris: Vec<[[f64; 2]; 3]>,
    vertices: Vec<[f64; 2]>,
    lo: [f64; 2],
    h: f64,
    dims: [usize; 2],
    start: Vec<u32>,
    items: Vec<u32>,
}

impl Footprint {
    /// The footprint of the triangles of `mesh` whose z range (tool frame) meets
    /// [`z_lo`, `z_hi`]; `None` when there are none.
    pub fn new(mesh: &TriMesh, z_lo: f64, z_hi: f64) -> Option<Footprint> {
        let mut tris = Vec::new();
        let mut vertices = Vec::new();
        for t in &mesh.triangles {
            let [a, b, c] = t.map(|v| mesh.vertices[v as usize]);
            let (zl, zh) = (a.z.min(b.z).min(c.z), a.z.max(b.z).max(c.z));
            if zh < z_lo || zl > z_hi {
                continue;
            }
            let p = |v: Vec3| [v.x, v.y];
            let tri = [p(a), p(b), p(c)];
            let area = (tri[1][0] - tri[0][0]) * (tri[2][1] - tri[0][1])
                - (tri[2][0] - tri[0][0]) * (tri[1][1] - tri[0][1]);
            if area.abs() < 1e-18 {
                continue; // vertical faces project to segments
            }
            tris.push(tri);
            vertices.extend_from_slice(&tri);
        }
        if tris.is_empty() {
            return None;
        }
        let mut lo = [f64::INFINITY; 2];
        let mut hi = [f64::NEG_INFINITY; 2];
        for v in &vertices {
            for k in 0..2 {
                lo[k] = lo[k].min(v[k]);
                hi[k] = hi[k].max(v[k]);
            }
        }
        let ext = [(hi[0] - lo[0]).max(1e-9), (hi[1] - lo[1]).max(1e-9)];
        let h = (ext[0] * ext[1] / tris.len() as f64).sqrt().max(1e-6);
        let dims = [(ext[0] / h) as usize + 1, (ext[1] / h) as usize + 1];
        let cell = |v: f64, o: f64, d: usize| (((v - o) / h).max(0.0) as usize).min(d - 1);
        let mut cells: Vec<Vec<u32>> = vec![Vec::new(); dims[0] * dims[1]];
        for (k, t) in tris.iter().enumerate() {
            let (mut l, mut u) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
            for v in t {
                for d in 0..2 {
                    l[d] = l[d].min(v[d]);
                    u[d] = u[d].max(v[d]);
                }
            }
            for y in cell(l[1], lo[1], dims[1])..=cell(u[1], lo[1], dims[1]) {
                for x in cell(l[0], lo[0], dims[0])..=cell(u[0], lo[0], dims[0]) {
                    cells[y * dims[0] + x].push(k as u32);
                }
            }
        }
        let mut start = vec![0u32];
        let mut items = Vec::new();
        for c in cells {
            items.extend(c);
            start.push(items.len() as u32);
        }
        vertices.sort_by(|a, b| a.partial_cmp(b).expect("finite"));
        vertices.dedup();
        Some(Footprint {
            tris,
            vertices,
            lo,
            h,
            dims,
            start,
            items,
        })
    }

    /// Whether the plan point `p` (tool frame) lies under the footprint.
    pub fn contains(&self, p: [f64; 2]) -> bool {
        let (x, y) = (
            ((p[0] - self.lo[0]) / self.h).floor(),
            ((p[1] - self.lo[1]) / self.h).floor(),
        );
        if x < 0.0 || y < 0.0 || x >= self.dims[0] as f64 || y >= self.dims[1] as f64 {
            return false;
        }
        let c = y as usize * self.dims[0] + x as usize;
        self.items[self.start[c] as usize..self.start[c + 1] as usize]
            .iter()
            .any(|&k| in_triangle(p, &self.tris[k as usize]))
    }

    /// Whether any footprint vertex lies within `r` of `centre` (tool frame).
    fn vertex_within(&self, centre: [f64; 2], r: f64) -> bool {
        let r2 = r * r;
        self.vertices
            .iter()
            .any(|v| (v[0] - centre[0]).powi(2) + (v[1] - centre[1]).powi(2) < r2)
    }
}

fn in_triangle(p: [f64; 2], t: &[[f64; 2]; 3]) -> bool {
    let s =
        |a: [f64; 2], b: [f64; 2]| (b[0] - a[0]) * (p[1] - a[1]) - (b[1] - a[1]) * (p[0] - a[0]);
    let (d0, d1, d2) = (s(t[0], t[1]), s(t[1], t[2]), s(t[2], t[0]));
    (d0 >= 0.0 && d1 >= 0.0 && d2 >= 0.0) || (d0 <= 0.0 && d1 <= 0.0 && d2 <= 0.0)
}

/// Sample points of a stalk cross-section: its centre and `n` points on its circle.
pub fn section_points(centre: [f64; 2], radius: f64, n: usize) -> Vec<[f64; 2]> {
    let mut v = vec![centre];
    for k in 0..n {
        let th = 2.0 * std::f64::consts::PI * k as f64 / n as f64;
        v.push([centre[0] + radius * th.cos(), centre[1] + radius * th.sin()]);
    }
    v
}

/// Whether the tool (footprint `fp`, motion `kin`) overlaps the disc of `radius` about `centre`
/// (world plan coordinates) at time `t`.
pub fn overlaps(fp: &Footprint, kin: &Kinematics, centre: [f64; 2], radius: f64, t: f64) -> bool {
    let c = kin.to_tool(centre, t);
    section_points(centre, radius, 96)
        .into_iter()
        .any(|p| fp.contains(kin.to_tool(p, t)))
        || fp.vertex_within(c, radius)
}

/// The phase (rad) at which the rotating tool, with its axis at `kin.start_m`, stands `gap`
/// before the stalk (cross-section disc of `radius` about `centre`) and will reach it by
/// turning forward (counter-clockwise). `None` when no phase brings the tool onto the stalk.
pub fn phase_for_gap(
    fp: &Footprint,
    kin: &Kinematics,
    centre: [f64; 2],
    radius: f64,
    gap: f64,
) -> Option<f64> {
    let grown = radius + gap;
    let at = |phi: f64| {
        let k = Kinematics {
            phase_rad: phi,
            ..*kin
        };
        overlaps(fp, &k, centre, grown, 0.0)
    };
    let n = 1440;
    let step = 2.0 * std::f64::consts::PI / n as f64;
    // Scan from −π/2 so that, of several blades, the one near the tool's +x axis is found.
    let hit = (0..n)
        .map(|k| -0.5 * std::f64::consts::PI + k as f64 * step)
        .find(|&p| at(p))?;
    // Walk back (against the rotation) to the first free phase, then bisect.
    let mut free = hit;
    let mut k = 0;
    while at(free) {
        free -= step;
        k += 1;
        if k > n {
            return None; // overlaps at every phase (an axisymmetric tool too close)
        }
    }
    let (mut a, mut b) = (free, free + step);
    for _ in 0..40 {
        let m = 0.5 * (a + b);
        if at(m) {
            b = m;
        } else {
            a = m;
        }
    }
    Some(a)
}

/// When the tool first touches the stalk cross-section and when it has swept all of it.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct SweepTimes {
    /// First time the footprint reaches the section, s.
    pub contact_s: f64,
    /// First time every point of the section has been under the footprint, s (`None`: not
    /// within the horizon).
    pub swept_s: Option<f64>,
}

/// Steps time by `dt` up to `horizon` and finds [`SweepTimes`] for the stalk cross-section
/// (disc of `radius` about `centre`); `None` when the tool never touches it.
pub fn sweep_times(
    fp: &Footprint,
    kin: &Kinematics,
    centre: [f64; 2],
    radius: f64,
    dt: f64,
    horizon: f64,
) -> Option<SweepTimes> {
    let pts = section_points(centre, radius, 96);
    let mut swept = vec![false; pts.len()];
    let mut left = pts.len();
    let mut contact = None;
    let steps = (horizon / dt).ceil() as usize;
    for k in 0..=steps {
        let t = k as f64 * dt;
        for (i, p) in pts.iter().enumerate() {
            if !swept[i] && fp.contains(kin.to_tool(*p, t)) {
                swept[i] = true;
                left -= 1;
            }
        }
        if contact.is_none() && (left < pts.len() || overlaps(fp, kin, centre, radius, t)) {
            contact = Some(t);
        }
        if left == 0 {
            return Some(SweepTimes {
                contact_s: contact.unwrap_or(t),
                swept_s: Some(t),
            });
        }
    }
    contact.map(|c| SweepTimes {
        contact_s: c,
        swept_s: None,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn motion_turns_and_feeds() {
        let k = Kinematics {
            omega_rad_s: rpm_to_rad_s(300.0),
            feed_m_s: 0.3,
            start_m: [-0.065, 0.0, 0.0125],
            phase_rad: 0.1,
        };
        assert!((k.omega_rad_s - 10.0 * std::f64::consts::PI).abs() < 1e-12);
        let m = k.motion();
        let pose = m.pose(0.01);
        // Origin fed 3 mm; a point on the local x axis is turned by phase + ωt.
        assert!((pose.origin.x - (-0.062)).abs() < 1e-12);
        let p = pose.to_world(Vec3::new(0.065, 0.0, 0.0)) - pose.origin;
        let ang = p.y.atan2(p.x);
        assert!((ang - (0.1 + 0.1 * std::f64::consts::PI)).abs() < 1e-12);
        // to_tool inverts the pose in plan.
        let q = k.to_tool(
            [
                pose.to_world(Vec3::new(0.01, 0.02, 0.0)).x,
                pose.to_world(Vec3::new(0.01, 0.02, 0.0)).y,
            ],
            0.01,
        );
        assert!((q[0] - 0.01).abs() < 1e-12 && (q[1] - 0.02).abs() < 1e-12);
    }

    #[test]
    fn a_radial_bar_is_phased_to_the_gap_and_sweeps_the_section() {
        // A bar along local +x from r = 50 to 80 mm, 4 mm wide (|y| ≤ 2 mm), the stalk of
        // radius 2.75 mm at the origin, the tool axis at x = −65 mm.
        let m = TriMesh::cuboid(Vec3::new(0.015, 0.002, 0.0005));
        let shifted = TriMesh::new(
            m.vertices
                .iter()
                .map(|v| *v + Vec3::new(0.065, 0.0, 0.0))
                .collect(),
            m.triangles.clone(),
        )
        .unwrap();
        let fp = Footprint::new(&shifted, -1.0, 1.0).unwrap();
        let kin = Kinematics {
            omega_rad_s: 10.0,
            feed_m_s: 0.0,
            start_m: [-0.065, 0.0, 0.0],
            phase_rad: 0.0,
        };
        let (r, gap) = (2.75e-3, 0.2e-3);
        let phi = phase_for_gap(&fp, &kin, [0.0, 0.0], r, gap).unwrap();
        // The bar's leading face (y = +2 mm) is tangent to the grown circle: by geometry the
        // leading face line at angle φ is at distance 65 mm·sin(−φ) − 2 mm from the origin.
        let expected = -((r + gap + 0.002) / 0.065_f64).asin();
        assert!((phi - expected).abs() < 1e-3, "{phi} vs {expected}");
        let k2 = Kinematics {
            phase_rad: phi,
            ..kin
        };
        let st = sweep_times(&fp, &k2, [0.0, 0.0], r, 1e-6, 0.05).unwrap();
        // Contact after turning through the gap; swept when the trailing face passes the far side.
        let t_contact = (-((r + 0.002) / 0.065_f64).asin() - phi) / 10.0;
        let t_swept = (((r - 0.002) / 0.065_f64).asin() - phi) / 10.0;
        assert!(
            (st.contact_s - t_contact).abs() < 3e-6,
            "{:?} vs {t_contact}",
            st
        );
        assert!(
            (st.swept_s.unwrap() - t_swept).abs() < 3e-6,
            "{:?} vs {t_swept}",
            st
        );
    }
}
