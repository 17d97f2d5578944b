//! Cutting tools as triangle meshes (`[tool]` in a scenario): the parametric **modular** tool
//! of the source study — a replaceable flat blade held in a U-shaped frame at the end of an arm
//! on a hub — the parametric **conventional** rotary tool (a flat disc blade with a bevelled
//! rim), and any tool read from an STL file (ASCII or binary). Meshes can be written back as
//! STL so the geometry can be inspected in any viewer.
//!
//! The tool frame: the rotation axis is the local z axis, z = 0 is the lower face of the blade
//! (the tool is placed with it at `tip_clearance_m` above the ground, the stalk's root end), the
//! tool turns counter-clockwise seen from +z, so the leading side of a blade is its +θ side.
//!
//! Modular blade: a plate of thickness t between the tip circle R₀ = D₀/2 and R₀ − width (plus
//! the part gripped by the frame). Its leading (cutting) edge makes the **blade edge angle** α
//! with the tool radius at every point — a logarithmic spiral θ(r) = θ_m − tan α · ln(r/r_m),
//! swept back so that the edge's normal points forward and outward, and the classical constant
//! sliding-cut-angle edge of rotary cutters. α = 0 is a radial edge that chops; a larger α
//! slices and pushes the stalk outward (the radial force). The edge is sharpened by a single
//! bevel of wedge angle β on the top face (the lower face, which passes over the retained
//! stubble, is flat). The trailing edge is the leading spiral turned back by the chord.
//!
//! Edge radius (`edge_radius_m` = ρ, both parametric tools): the wedge's apex is replaced by
//! the circular arc of radius ρ tangent to the lower face and to the bevel — its axis is the
//! edge moved back by ρ/tan(β/2) and up by ρ, it spans π − β and is made of
//! ⌈(π − β)/15°⌉ facets (one per at most 15° of arc: the facets' chords stay within
//! ρ(1 − cos 7.5°) < 0.9 % of ρ of the arc). The faces keep their places, so the rounded edge
//! lies ρ(1/tan(β/2) − 1) behind the sharp one. ρ = 0 is the sharp edge, the mesh unchanged.

use std::io::Write as _;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};
use crate::sim::TriMesh;
use crate::sim::Vec3;

/// `[tool]`: which tool, with its parameters (`kind = "modular" | "conventional" | "stl"`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum ToolConfig {
    /// The modular tool: blade in a U-frame.
    Modular(ModularTool),
    /// The conventional rotary tool: a disc blade.
    Conventional(DiscTool),
    /// A tool from an STL file.
    Stl(StlTool),
}

impl Default for ToolConfig {
    fn default() -> Self {
        ToolConfig::Modular(ModularTool::default())
    }
}

/// The parametric modular tool: one or more flat blades, each held in a U-shaped frame at the
/// end of an arm on a hub.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ModularTool {
    /// Tool diameter D₀: the circle traced by the blade tips, m. Default 0.15.
    pub diameter_m: f64,
    /// Blade edge angle α between the cutting edge and the tool radius, in the blade plane,
    /// degrees, 0 ≤ α ≤ 80 (0: a radial edge that chops; larger: the edge slices and pushes
    /// the stalk outward). Default 30.
    pub blade_angle_deg: f64,
    /// Wedge angle β of the edge's single top bevel, degrees, 5 ≤ β ≤ 90 (90: a square edge).
    /// Default 30.
    pub bevel_angle_deg: f64,
    /// Edge radius ρ: the cutting edge rounded by an arc of radius ρ tangent to the lower face
    /// and the bevel (see the module doc), m, 0 ≤ ρ ≤ 0.9 t/(1 + cos β) (the arc ends on the
    /// bevel below the top face). Default 0 (a sharp edge).
    pub edge_radius_m: f64,
    /// Blade thickness, m. Default 1.0e-3.
    pub blade_thickness_m: f64,
    /// Exposed blade width along the radius, from the U-frame to the tip circle, m.
    /// Default 20e-3.
    pub blade_width_m: f64,
    /// Blade body width between its leading and trailing edges, along the circle at mid-width,
    /// m. Default 12e-3.
    pub blade_chord_m: f64,
    /// Height of the blade's lower face above the ground (the stalk's root end), m.
    /// Default 12.5e-3.
    pub tip_clearance_m: f64,
    /// Radial length of the blade held inside the U-frame, m. Default 4e-3.
    pub frame_grip_m: f64,
    /// Wall thickness of the U-frame (its two cheeks and its web), m. Default 1.5e-3.
    pub frame_wall_m: f64,
    /// How far the U-frame reaches beyond the gripped blade on each side, m. Default 2e-3.
    pub frame_margin_m: f64,
    /// Width of the arm from the hub to the U-frame, m. Default 10e-3.
    pub arm_width_m: f64,
    /// Hub radius, m. Default 20e-3.
    pub hub_radius_m: f64,
    /// Number of blades, evenly spaced around the hub. Default 2.
    pub blades: usize,
    /// Radial stations along the blade (mesh resolution of the edge). Default 48.
    pub edge_segments: usize,
}

impl Default for ModularTool {
    fn default() -> Self {
        ModularTool {
            diameter_m: 0.15,
            blade_angle_deg: 30.0,
            bevel_angle_deg: 30.0,
            edge_radius_m: 0.0,
            blade_thickness_m: 1.0e-3,
            blade_width_m: 20e-3,
            blade_chord_m: 12e-3,
            tip_clearance_m: 12.5e-3,
            frame_grip_m: 4e-3,
            frame_wall_m: 1.5e-3,
            frame_margin_m: 2e-3,
            arm_width_m: 10e-3,
            hub_radius_m: 20e-3,
            blades: 2,
            edge_segments: 48,
        }
    }
}

/// The parametric conventional rotary tool: a flat disc blade whose rim is sharpened by a
/// single top bevel, on a hub; the rim cuts the stalk as the disc feeds into it while it turns.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct DiscTool {
    /// Disc diameter D₀, m. Default 0.15.
    pub diameter_m: f64,
    /// Disc thickness, m. Default 1.0e-3.
    pub thickness_m: f64,
    /// Wedge angle of the rim's top bevel, degrees, 5 ≤ β ≤ 90. Default 30.
    pub bevel_angle_deg: f64,
    /// Edge radius ρ of the rim: its apex rounded by an arc of radius ρ tangent to the lower
    /// face and the bevel (see the module doc), m, 0 ≤ ρ ≤ 0.9 t/(1 + cos β). Default 0 (a
    /// sharp rim).
    pub edge_radius_m: f64,
    /// Height of the disc's lower face above the ground (the stalk's root end), m.
    /// Default 12.5e-3.
    pub tip_clearance_m: f64,
    /// Hub radius, m. Default 20e-3.
    pub hub_radius_m: f64,
    /// Facets around the disc. Default 360.
    pub segments: usize,
}

impl Default for DiscTool {
    fn default() -> Self {
        DiscTool {
            diameter_m: 0.15,
            thickness_m: 1.0e-3,
            bevel_angle_deg: 30.0,
            edge_radius_m: 0.0,
            tip_clearance_m: 12.5e-3,
            hub_radius_m: 20e-3,
            segments: 360,
        }
    }
}

/// A tool from an STL file. Its local z axis is the rotation axis and z = 0 is placed at
/// `tip_clearance_m` above the ground.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StlTool {
    /// The STL file (ASCII or binary), relative to the scenario file.
    pub file: PathBuf,
    /// Metres per file unit. Default 1e-3 (files in mm).
    #[serde(default = "default_stl_scale")]
    pub scale: f64,
    /// Added to every vertex after scaling, m. Default [0, 0, 0].
    #[serde(default)]
    pub offset_m: [f64; 3],
    /// Height of the tool frame's z = 0 above the ground, m. Default 12.5e-3.
    #[serde(default = "default_clearance")]
    pub tip_clearance_m: f64,
}

fn default_stl_scale() -> f64 {
    1e-3
}
fn default_clearance() -> f64 {
    12.5e-3
}

/// A tool ready for the simulation.
#[derive(Debug, Clone)]
pub struct ToolMesh {
    /// `modular`, `conventional` or `stl` (the `tool` column of the results).
    pub kind: &'static str,
    /// The mesh in the tool frame.
    pub mesh: TriMesh,
    /// Diameter of the circle through the farthest vertex from the axis, m.
    pub diameter_m: f64,
    /// The cutting slab in the tool frame (lower, upper z of the blade), m.
    pub blade_z_m: (f64, f64),
    /// Height of the tool frame's z = 0 above the ground, m.
    pub tip_clearance_m: f64,
}

impl ToolConfig {
    /// `modular`, `conventional` or `stl`.
    pub fn kind(&self) -> &'static str {
        match self {
            ToolConfig::Modular(_) => "modular",
            ToolConfig::Conventional(_) => "conventional",
            ToolConfig::Stl(_) => "stl",
        }
    }

    /// Height of the tool frame's z = 0 (the blade's lower face) above the ground, m.
    pub fn tip_clearance_m(&self) -> f64 {
        match self {
            ToolConfig::Modular(m) => m.tip_clearance_m,
            ToolConfig::Conventional(d) => d.tip_clearance_m,
            ToolConfig::Stl(s) => s.tip_clearance_m,
        }
    }

    /// The blade edge angle, degrees (modular tool only).
    pub fn blade_angle_deg(&self) -> Option<f64> {
        match self {
            ToolConfig::Modular(m) => Some(m.blade_angle_deg),
            _ => None,
        }
    }

    /// Checks the parameters; errors name the TOML key.
    pub fn validate(&self) -> Result<()> {
        match self {
            ToolConfig::Modular(m) => m.validate(),
            ToolConfig::Conventional(d) => d.validate(),
            ToolConfig::Stl(s) => {
                if !(s.scale > 0.0 && s.scale.is_finite()) {
                    return Err(Error::param("tool.scale", "must be positive"));
                }
                if !s.offset_m.iter().all(|v| v.is_finite()) {
                    return Err(Error::param("tool.offset_m", "must be finite"));
                }
                finite_nonneg("tool.tip_clearance_m", s.tip_clearance_m)
            }
        }
    }

    /// Builds the mesh; `base` is the folder a relative STL path starts from.
    pub fn build(&self, base: &Path) -> Result<ToolMesh> {
        self.validate()?;
        match self {
            ToolConfig::Modular(m) => {
                let mesh = m.mesh()?;
                Ok(ToolMesh {
                    kind: "modular",
                    diameter_m: reach(&mesh) * 2.0,
                    mesh,
                    blade_z_m: (0.0, m.blade_thickness_m),
                    tip_clearance_m: m.tip_clearance_m,
                })
            }
            ToolConfig::Conventional(d) => {
                let mesh = d.mesh()?;
                Ok(ToolMesh {
                    kind: "conventional",
                    diameter_m: reach(&mesh) * 2.0,
                    mesh,
                    blade_z_m: (0.0, d.thickness_m),
                    tip_clearance_m: d.tip_clearance_m,
                })
            }
            ToolConfig::Stl(s) => {
                let path = base.join(&s.file);
                let off = Vec3::from_array(s.offset_m);
                let soup: Vec<[Vec3; 3]> = read_stl(&path)?
                    .into_iter()
                    .map(|t| t.map(|v| v * s.scale + off))
                    .collect();
                let (lo, hi) = soup_bounds(&soup);
                let tol = 1e-9 * (hi - lo).norm().max(1e-9);
                let mesh = TriMesh::from_soup(&soup, tol).map_err(|e| {
                    Error::parse(&path, None, format!("not a usable tool mesh: {e}"))
                })?;
                let r = reach(&mesh);
                // The cutting slab: the z range of the vertices in the outer fifth.
                let (mut zl, mut zh) = (f64::INFINITY, f64::NEG_INFINITY);
                for v in &mesh.vertices {
                    if (v.x * v.x + v.y * v.y).sqrt() >= 0.8 * r {
                        zl = zl.min(v.z);
                        zh = zh.max(v.z);
                    }
                }
                Ok(ToolMesh {
                    kind: "stl",
                    diameter_m: 2.0 * r,
                    mesh,
                    blade_z_m: (zl, zh),
                    tip_clearance_m: s.tip_clearance_m,
                })
            }
        }
    }
}

fn reach(mesh: &TriMesh) -> f64 {
    mesh.vertices
        .iter()
        .map(|v| (v.x * v.x + v.y * v.y).sqrt())
        .fold(0.0, f64::max)
}

fn soup_bounds(soup: &[[Vec3; 3]]) -> (Vec3, Vec3) {
    let mut lo = Vec3::new(f64::INFINITY, f64::INFINITY, f64::INFINITY);
    let mut hi = -lo;
    for t in soup {
        for v in t {
            lo = lo.min(*v);
            hi = hi.max(*v);
        }
    }
    (lo, hi)
}

fn finite_pos(key: &str, v: f64) -> Result<()> {
    if v > 0.0 && v.is_finite() {
        Ok(())
    } else {
        Err(Error::param(key, format!("must be positive, got {v}")))
    }
}

fn finite_nonneg(key: &str, v: f64) -> Result<()> {
    if v >= 0.0 && v.is_finite() {
        Ok(())
    } else {
        Err(Error::param(key, format!("must be ≥ 0, got {v}")))
    }
}

fn bevel_ok(key: &str, b: f64) -> Result<()> {
    if (5.0..=90.0).contains(&b) {
        Ok(())
    } else {
        Err(Error::param(
            key,
            format!("must be in [5, 90] degrees, got {b}"),
        ))
    }
}

/// The largest arc of degrees an edge facet spans (the facet count rule of the rounded edge).
pub const EDGE_FACET_DEG: f64 = 15.0;

/// The rounded edge of a wedge of angle `beta_deg` (lower face z = 0 and a bevel rising at β,
/// apex at the origin) with radius `rho`, in the plane across the edge: (u, z) with u the
/// distance behind the sharp apex. Points from the tangent point on the lower face round the
/// front to the tangent point on the bevel, ⌈(180° − β)/15°⌉ facets; `[(0, 0)]` (the apex)
/// for ρ = 0.
pub fn rounded_edge(beta_deg: f64, rho: f64) -> Vec<(f64, f64)> {
    if rho <= 0.0 {
        return vec![(0.0, 0.0)];
    }
    let beta = beta_deg.to_radians();
    let span = std::f64::consts::PI - beta;
    let n = edge_facets(beta_deg);
    let uc = rho / (0.5 * beta).tan();
    (0..=n)
        .map(|j| {
            // From straight below the arc's axis (3π/2) back to the bevel's normal (π/2 + β).
            let phi = 1.5 * std::f64::consts::PI - span * j as f64 / n as f64;
            (uc + rho * phi.cos(), rho + rho * phi.sin())
        })
        .collect()
}

/// The facets of a rounded edge of wedge angle `beta_deg`: one per at most
/// [`EDGE_FACET_DEG`] of its arc of 180° − β.
pub fn edge_facets(beta_deg: f64) -> usize {
    (((180.0 - beta_deg) / EDGE_FACET_DEG).ceil() as usize).max(1)
}

/// How far behind the sharp apex the rounded edge leaves the lower face, ρ/tan(β/2), m.
pub fn edge_setback_m(beta_deg: f64, rho: f64) -> f64 {
    if rho <= 0.0 {
        0.0
    } else {
        rho / (0.5 * beta_deg.to_radians()).tan()
    }
}

/// Checks an edge radius against its blade: ≥ 0, and the arc must end on the bevel below the
/// top face with room to spare, ρ(1 + cos β) ≤ 0.9 t.
fn edge_radius_ok(rho: f64, thickness_m: f64, beta_deg: f64) -> Result<()> {
    finite_nonneg("tool.edge_radius_m", rho)?;
    let max = 0.9 * thickness_m / (1.0 + beta_deg.to_radians().cos());
    if rho > max {
        return Err(Error::param(
            "tool.edge_radius_m",
            format!(
                "{rho} m is too large for a {thickness_m} m blade with a {beta_deg}° bevel: the arc must end on the bevel below the top face, ρ ≤ 0.9 t/(1 + cos β) = {max:.4e} m"
            ),
        ));
    }
    Ok(())
}

impl ModularTool {
    /// Inner radius of the exposed blade, m.
    pub fn exposed_inner_radius_m(&self) -> f64 {
        0.5 * self.diameter_m - self.blade_width_m
    }

    /// Radius of the middle of the exposed blade, m (where the stalk is met by default).
    pub fn mid_radius_m(&self) -> f64 {
        0.5 * self.diameter_m - 0.5 * self.blade_width_m
    }

    /// Width of the bevel, measured in the blade plane perpendicular to the edge, m.
    pub fn bevel_width_m(&self) -> f64 {
        if self.bevel_angle_deg >= 90.0 {
            0.0
        } else {
            self.blade_thickness_m / self.bevel_angle_deg.to_radians().tan()
        }
    }

    /// Checks the parameters; errors name the TOML key.
    pub fn validate(&self) -> Result<()> {
        finite_pos("tool.diameter_m", self.diameter_m)?;
        let a = self.blade_angle_deg;
        if !(0.0..=80.0).contains(&a) {
            return Err(Error::param(
                "tool.blade_angle_deg",
                format!("must be in [0, 80] degrees, got {a}"),
            ));
        }
        bevel_ok("tool.bevel_angle_deg", self.bevel_angle_deg)?;
        finite_pos("tool.blade_thickness_m", self.blade_thickness_m)?;
        edge_radius_ok(
            self.edge_radius_m,
            self.blade_thickness_m,
            self.bevel_angle_deg,
        )?;
        finite_pos("tool.blade_width_m", self.blade_width_m)?;
        finite_pos("tool.blade_chord_m", self.blade_chord_m)?;
        finite_nonneg("tool.tip_clearance_m", self.tip_clearance_m)?;
        finite_pos("tool.frame_grip_m", self.frame_grip_m)?;
        finite_pos("tool.frame_wall_m", self.frame_wall_m)?;
        finite_nonneg("tool.frame_margin_m", self.frame_margin_m)?;
        finite_pos("tool.arm_width_m", self.arm_width_m)?;
        finite_pos("tool.hub_radius_m", self.hub_radius_m)?;
        if self.blades == 0 || self.blades > 12 {
            return Err(Error::param("tool.blades", "must be 1 to 12"));
        }
        if self.edge_segments < 4 || self.edge_segments > 10_000 {
            return Err(Error::param("tool.edge_segments", "must be 4 to 10000"));
        }
        let r_lo = self.exposed_inner_radius_m() - self.frame_grip_m;
        if r_lo - self.frame_wall_m <= self.hub_radius_m + self.frame_wall_m {
            return Err(Error::param(
                "tool.blade_width_m",
                format!(
                    "the blade ({} m wide, gripped {} m) and its U-frame do not fit between the hub (radius {} m) and the tip circle (radius {} m)",
                    self.blade_width_m,
                    self.frame_grip_m,
                    self.hub_radius_m,
                    0.5 * self.diameter_m
                ),
            ));
        }
        // The top face must keep some width behind the bevel (and the lower face behind the
        // rounded edge) at the narrowest station.
        let behind = self
            .bevel_width_m()
            .max(edge_setback_m(self.bevel_angle_deg, self.edge_radius_m));
        let along = behind / a.to_radians().cos();
        let narrowest = self.blade_chord_m * r_lo / self.mid_radius_m();
        if along >= 0.9 * narrowest {
            return Err(Error::param(
                "tool.blade_chord_m",
                format!(
                    "{} m is too narrow for a {} m bevel at a {a}° edge (the bevel spans {:.4} m along the circle; need the chord ≥ {:.4} m)",
                    self.blade_chord_m,
                    self.bevel_width_m(),
                    along,
                    along / 0.9 * self.mid_radius_m() / r_lo
                ),
            ));
        }
        Ok(())
    }

    /// Angle of the leading edge at radius `r` (blade 0), rad: the logarithmic spiral with the
    /// edge angle α to the radius, through +chord/2 at mid-width.
    pub fn leading_angle(&self, r: f64) -> f64 {
        let rm = self.mid_radius_m();
        0.5 * self.blade_chord_m / rm - self.blade_angle_deg.to_radians().tan() * (r / rm).ln()
    }

    /// The mesh in the tool frame.
    pub fn mesh(&self) -> Result<TriMesh> {
        self.validate()?;
        let mut b = MeshBuilder::default();
        let r0 = 0.5 * self.diameter_m;
        let r_in = self.exposed_inner_radius_m();
        let r_lo = r_in - self.frame_grip_m;
        let rm = self.mid_radius_m();
        let t = self.blade_thickness_m;
        let wall = self.frame_wall_m;
        let chord_angle = self.blade_chord_m / rm;
        let bevel_angle_at =
            |r: f64| self.bevel_width_m() / self.blade_angle_deg.to_radians().cos() / r;
        let n = self.edge_segments;
        let edge = rounded_edge(self.bevel_angle_deg, self.edge_radius_m);
        let cos_a = self.blade_angle_deg.to_radians().cos();
        for k in 0..self.blades {
            let phi = 2.0 * std::f64::consts::PI * k as f64 / self.blades as f64;
            let polar =
                |r: f64, th: f64, z: f64| Vec3::new(r * (th + phi).cos(), r * (th + phi).sin(), z);
            // The blade: sections at radial stations, each (leading bottom — or the rounded
            // edge's arc, a distance u behind the edge across it is u/cos α along the
            // circle —, bevel top, trailing top, trailing bottom).
            let sections: Vec<Vec<Vec3>> = (0..=n)
                .map(|i| {
                    let r = r_lo + (r0 - r_lo) * i as f64 / n as f64;
                    let th = self.leading_angle(r);
                    let mut sec: Vec<Vec3> = if self.edge_radius_m > 0.0 {
                        edge.iter()
                            .map(|&(u, z)| polar(r, th - u / cos_a / r, z))
                            .collect()
                    } else {
                        vec![polar(r, th, 0.0)]
                    };
                    sec.extend([
                        polar(r, th - bevel_angle_at(r), t),
                        polar(r, th - chord_angle, t),
                        polar(r, th - chord_angle, 0.0),
                    ]);
                    sec
                })
                .collect();
            b.loft(&sections, false);
            // The U-frame around the gripped root, aligned with the root's mid-angle.
            let th_root = 0.5 * (self.leading_angle(r_in) + self.leading_angle(r_lo))
                - 0.5 * chord_angle
                + phi;
            let (c, s) = (th_root.cos(), th_root.sin());
            let to_root = |v: Vec3| Vec3::new(c * v.x + s * v.y, -s * v.x + c * v.y, v.z);
            // Half-width over the gripped stations only (r ≤ r_in).
            let mut half_w: f64 = 0.0;
            for (i, sec) in sections.iter().enumerate() {
                let r = r_lo + (r0 - r_lo) * i as f64 / n as f64;
                if r <= r_in + 1e-12 {
                    for v in sec {
                        half_w = half_w.max(to_root(*v).y.abs());
                    }
                }
            }
            let hw = half_w + self.frame_margin_m;
            let x0 = r_lo - wall;
            // The cheeks end inside the circle r = r_in, so the frame never reaches further out
            // than the exposed blade's inner edge.
            let x1 = (r_in * r_in - hw * hw)
                .max(0.0)
                .sqrt()
                .max(r_lo + 0.5 * wall);
            b.box_rot([x0, -hw, -wall], [x1, hw, 0.0], th_root); // lower cheek
            b.box_rot([x0, -hw, t], [x1, hw, t + wall], th_root); // upper cheek
            b.box_rot([x0, -hw, 0.0], [r_lo, hw, t], th_root); // web
            let ha = 0.5 * self.arm_width_m;
            b.box_rot(
                [self.hub_radius_m - wall, -ha, -wall],
                [x0, ha, t + wall],
                th_root,
            ); // arm
        }
        b.cylinder(self.hub_radius_m, -wall, t + wall, 48);
        b.finish()
    }
}

impl DiscTool {
    /// Width of the rim's bevel, m.
    pub fn bevel_width_m(&self) -> f64 {
        if self.bevel_angle_deg >= 90.0 {
            0.0
        } else {
            self.thickness_m / self.bevel_angle_deg.to_radians().tan()
        }
    }

    /// Checks the parameters; errors name the TOML key.
    pub fn validate(&self) -> Result<()> {
        finite_pos("tool.diameter_m", self.diameter_m)?;
        finite_pos("tool.thickness_m", self.thickness_m)?;
        bevel_ok("tool.bevel_angle_deg", self.bevel_angle_deg)?;
        edge_radius_ok(self.edge_radius_m, self.thickness_m, self.bevel_angle_deg)?;
        finite_nonneg("tool.tip_clearance_m", self.tip_clearance_m)?;
        finite_pos("tool.hub_radius_m", self.hub_radius_m)?;
        if self.segments < 8 || self.segments > 100_000 {
            return Err(Error::param("tool.segments", "must be 8 to 100000"));
        }
        let behind = self
            .bevel_width_m()
            .max(edge_setback_m(self.bevel_angle_deg, self.edge_radius_m));
        if 0.5 * self.diameter_m - behind <= self.hub_radius_m {
            return Err(Error::param(
                "tool.diameter_m",
                "the disc (less its bevel) must be larger than the hub",
            ));
        }
        Ok(())
    }

    /// The mesh in the tool frame.
    pub fn mesh(&self) -> Result<TriMesh> {
        self.validate()?;
        let mut b = MeshBuilder::default();
        let r0 = 0.5 * self.diameter_m;
        let t = self.thickness_m;
        let ri = 0.8 * self.hub_radius_m;
        let n = self.segments;
        let edge = rounded_edge(self.bevel_angle_deg, self.edge_radius_m);
        let sections: Vec<Vec<Vec3>> = (0..n)
            .map(|k| {
                let th = 2.0 * std::f64::consts::PI * k as f64 / n as f64;
                let p = |r: f64, z: f64| Vec3::new(r * th.cos(), r * th.sin(), z);
                let mut sec = vec![p(ri, 0.0)];
                if self.edge_radius_m > 0.0 {
                    // The rim's rounded edge: u behind the apex is u inward along the radius.
                    sec.extend(edge.iter().map(|&(u, z)| p(r0 - u, z)));
                } else {
                    sec.push(p(r0, 0.0));
                }
                sec.extend([p(r0 - self.bevel_width_m(), t), p(ri, t)]);
                sec
            })
            .collect();
        b.loft(&sections, true);
        let h = 1.5e-3;
        b.cylinder(self.hub_radius_m, -h, t + h, 48);
        b.finish()
    }
}

/// Builds closed solids triangle by triangle, each oriented outward (away from a point inside
/// its solid).
#[derive(Default)]
struct MeshBuilder {
    v: Vec<Vec3>,
    t: Vec<[u32; 3]>,
}

impl MeshBuilder {
    fn vertex(&mut self, p: Vec3) -> u32 {
        self.v.push(p);
        (self.v.len() - 1) as u32
    }

    fn tri(&mut self, a: u32, b: u32, c: u32, inside: Vec3) {
        let (pa, pb, pc) = (self.v[a as usize], self.v[b as usize], self.v[c as usize]);
        let n = (pb - pa).cross(pc - pa);
        let centre = (pa + pb + pc) / 3.0;
        if n.dot(centre - inside) >= 0.0 {
            self.t.push([a, b, c]);
        } else {
            self.t.push([a, c, b]);
        }
    }

    /// Quad a–b–c–d (in order around it) as two triangles.
    fn quad(&mut self, a: u32, b: u32, c: u32, d: u32, inside: Vec3) {
        self.tri(a, b, c, inside);
        self.tri(a, c, d, inside);
    }

    /// Lofts convex sections (same number of points, in order around each) into a solid; an
    /// open loft is capped at both ends, a closed one joins the last section to the first.
    fn loft(&mut self, sections: &[Vec<Vec3>], closed: bool) {
        let m = sections[0].len();
        let ids: Vec<Vec<u32>> = sections
            .iter()
            .map(|s| s.iter().map(|&p| self.vertex(p)).collect())
            .collect();
        let centre = |s: &[Vec3]| s.iter().fold(Vec3::ZERO, |a, &p| a + p) / s.len() as f64;
        let n = sections.len();
        let spans = if closed { n } else { n - 1 };
        for k in 0..spans {
            let k1 = (k + 1) % n;
            let inside = (centre(&sections[k]) + centre(&sections[k1])) * 0.5;
            for j in 0..m {
                let j1 = (j + 1) % m;
                self.quad(ids[k][j], ids[k][j1], ids[k1][j1], ids[k1][j], inside);
            }
        }
        if !closed {
            for (cap, next) in [(0, 1), (n - 1, n - 2)] {
                let inside = centre(&sections[next]);
                for j in 1..m - 1 {
                    self.tri(ids[cap][0], ids[cap][j], ids[cap][j + 1], inside);
                }
            }
        }
    }

    /// An axis-aligned box [lo, hi] in a frame turned by `angle` about z.
    fn box_rot(&mut self, lo: [f64; 3], hi: [f64; 3], angle: f64) {
        let (c, s) = (angle.cos(), angle.sin());
        let rot = |x: f64, y: f64, z: f64| Vec3::new(c * x - s * y, s * x + c * y, z);
        let bottom = vec![
            rot(lo[0], lo[1], lo[2]),
            rot(hi[0], lo[1], lo[2]),
            rot(hi[0], hi[1], lo[2]),
            rot(lo[0], hi[1], lo[2]),
        ];
        let top: Vec<Vec3> = bottom.iter().map(|p| Vec3::new(p.x, p.y, hi[2])).collect();
        self.loft(&[bottom, top], false);
    }

    /// A cylinder about the z axis.
    fn cylinder(&mut self, r: f64, z0: f64, z1: f64, n: usize) {
        let ring = |z: f64| -> Vec<Vec3> {
            (0..n)
                .map(|k| {
                    let th = 2.0 * std::f64::consts::PI * k as f64 / n as f64;
                    Vec3::new(r * th.cos(), r * th.sin(), z)
                })
                .collect()
        };
        self.loft(&[ring(z0), ring(z1)], false);
    }

    fn finish(self) -> Result<TriMesh> {
        TriMesh::new(self.v, self.t)
    }
}

/// Reads the triangles of an STL file, ASCII or binary (told apart by the binary layout: an
/// 80-byte header, a triangle count and 50 bytes per triangle), in file units.
pub fn read_stl(path: &Path) -> Result<Vec<[Vec3; 3]>> {
    let bytes = std::fs::read(path).map_err(|e| Error::io(path, e))?;
    if bytes.len() >= 84 {
        let n = u32::from_le_bytes([bytes[80], bytes[81], bytes[82], bytes[83]]) as usize;
        if bytes.len() == 84 + 50 * n {
            return read_binary(path, &bytes, n);
        }
    }
    let text = std::str::from_utf8(&bytes).map_err(|_| {
        Error::parse(
            path,
            None,
            "not an STL file: not ASCII text, and the size does not match a binary STL's triangle count",
        )
    })?;
    if !text.trim_start().starts_with("solid") {
        return Err(Error::parse(
            path,
            Some(1),
            "not an STL file: an ASCII STL starts with `solid`, and the size does not match a binary STL's triangle count",
        ));
    }
    read_ascii(path, text)
}

fn read_binary(path: &Path, bytes: &[u8], n: usize) -> Result<Vec<[Vec3; 3]>> {
    if n == 0 {
        return Err(Error::parse(path, None, "the STL file has no triangles"));
    }
    let f = |o: usize| f32::from_le_bytes([bytes[o], bytes[o + 1], bytes[o + 2], bytes[o + 3]]);
    let mut out = Vec::with_capacity(n);
    for k in 0..n {
        let base = 84 + 50 * k + 12;
        let mut tri = [Vec3::ZERO; 3];
        for (j, v) in tri.iter_mut().enumerate() {
            let o = base + 12 * j;
            *v = Vec3::new(f(o) as f64, f(o + 4) as f64, f(o + 8) as f64);
            if !v.is_finite() {
                return Err(Error::parse(
                    path,
                    None,
                    format!("triangle {} has a non-finite vertex", k + 1),
                ));
            }
        }
        out.push(tri);
    }
    Ok(out)
}

fn read_ascii(path: &Path, text: &str) -> Result<Vec<[Vec3; 3]>> {
    let mut out = Vec::new();
    let mut cur: Vec<Vec3> = Vec::new();
    let mut in_facet = false;
    for (ln, line) in text.lines().enumerate() {
        let ln = ln + 1;
        let mut w = line.split_whitespace();
        let Some(word) = w.next() else { continue };
        match word {
            "solid" | "endsolid" | "outer" | "endloop" => {}
            "facet" => {
                if in_facet {
                    return Err(Error::parse(path, Some(ln), "`facet` inside a facet"));
                }
                in_facet = true;
                cur.clear();
            }
            "vertex" => {
                if !in_facet {
                    return Err(Error::parse(path, Some(ln), "`vertex` outside a facet"));
                }
                let mut c = [0.0; 3];
                for v in c.iter_mut() {
                    let tok = w.next().ok_or_else(|| {
                        Error::parse(path, Some(ln), "`vertex` needs three coordinates")
                    })?;
                    *v = tok
                        .parse::<f64>()
                        .ok()
                        .filter(|x| x.is_finite())
                        .ok_or_else(|| {
                            Error::parse(path, Some(ln), format!("`{tok}` is not a finite number"))
                        })?;
                }
                cur.push(Vec3::from_array(c));
            }
            "endfacet" => {
                if cur.len() != 3 {
                    return Err(Error::parse(
                        path,
                        Some(ln),
                        format!("a facet has {} vertices, not 3", cur.len()),
                    ));
                }
                out.push([cur[0], cur[1], cur[2]]);
                in_facet = false;
            }
            other => {
                return Err(Error::parse(
                    path,
                    Some(ln),
                    format!("unexpected `{other}` in an ASCII STL"),
                ))
            }
        }
    }
    if in_facet {
        return Err(Error::parse(path, None, "the file ends inside a facet"));
    }
    if out.is_empty() {
        return Err(Error::parse(path, None, "the STL file has no triangles"));
    }
    Ok(out)
}

/// The triangles of a mesh as a soup, each vertex transformed by `f`.
pub fn mesh_triangles(mesh: &TriMesh, f: impl Fn(Vec3) -> Vec3) -> Vec<[Vec3; 3]> {
    mesh.triangles
        .iter()
        .map(|t| t.map(|v| f(mesh.vertices[v as usize])))
        .collect()
}

/// Writes triangles as STL (binary or ASCII), each vertex divided by `unit_m` (1e-3 writes
/// millimetres), atomically.
pub fn write_stl(
    path: &Path,
    tris: &[[Vec3; 3]],
    name: &str,
    binary: bool,
    unit_m: f64,
) -> Result<()> {
    let normal = |t: &[Vec3; 3]| {
        let n = (t[1] - t[0]).cross(t[2] - t[0]);
        let l = n.norm();
        if l > 0.0 {
            n / l
        } else {
            Vec3::ZERO
        }
    };
    let s = 1.0 / unit_m;
    let bytes = if binary {
        let mut b = Vec::with_capacity(84 + 50 * tris.len());
        let mut header = [b' '; 80];
        let h = format!("cutface tool {name}");
        let hb = h.as_bytes();
        header[..hb.len().min(80)].copy_from_slice(&hb[..hb.len().min(80)]);
        // A binary header must not start with "solid" (readers would take it for ASCII).
        b.extend_from_slice(&header);
        b.extend_from_slice(&(tris.len() as u32).to_le_bytes());
        for t in tris {
            let n = normal(t);
            for v in [n.x, n.y, n.z] {
                b.extend_from_slice(&(v as f32).to_le_bytes());
            }
            for p in t {
                for v in [p.x * s, p.y * s, p.z * s] {
                    b.extend_from_slice(&(v as f32).to_le_bytes());
                }
            }
            b.extend_from_slice(&0u16.to_le_bytes());
        }
        b
    } else {
        let mut b = Vec::new();
        let name = name.replace(char::is_whitespace, "_");
        let _ = writeln!(b, "solid {name}");
        for t in tris {
            let n = normal(t);
            let _ = writeln!(b, "  facet normal {:e} {:e} {:e}", n.x, n.y, n.z);
            let _ = writeln!(b, "    outer loop");
            for p in t {
                let _ = writeln!(b, "      vertex {:e} {:e} {:e}", p.x * s, p.y * s, p.z * s);
            }
            let _ = writeln!(b, "    endloop");
            let _ = writeln!(b, "  endfacet");
        }
        let _ = writeln!(b, "endsolid {name}");
        b
    };
    crate::table::write_atomic(path, &bytes)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::ContactScratch;

    /// Signed volume of a closed mesh (divergence theorem); positive when every triangle faces
    /// outward.
    fn volume(m: &TriMesh) -> f64 {
        m.triangles
            .iter()
            .map(|t| {
                let [a, b, c] = t.map(|v| m.vertices[v as usize]);
                a.dot(b.cross(c)) / 6.0
            })
            .sum()
    }

    #[test]
    fn disc_volume_matches_the_solid_of_revolution() {
        let d = DiscTool {
            segments: 2000,
            ..DiscTool::default()
        };
        let m = d.mesh().unwrap();
        // Annulus of the disc (0.8 r_hub … r0 − bevel full thickness, then the bevel's
        // triangle revolved: Pappus) plus the hub cylinder, minus their overlap.
        let (r0, t, b, rh) = (0.075, 1e-3, d.bevel_width_m(), 0.02);
        let ri = 0.8 * rh;
        let pi = std::f64::consts::PI;
        let annulus = pi * ((r0 - b).powi(2) - ri * ri) * t;
        let bevel = 0.5 * b * t * 2.0 * pi * (r0 - b + b / 3.0);
        let hub = pi * rh * rh * (t + 3e-3);
        let expected = annulus + bevel + hub; // the two solids overlap inside the hub
        let overlap = pi * (rh * rh - ri * ri) * t;
        let v = volume(&m);
        assert!(
            (v - (expected)).abs() / expected < 0.01 + overlap / expected,
            "volume {v} vs {expected}"
        );
        assert!(v > 0.0, "outward faces");
    }

    #[test]
    fn modular_blade_edge_makes_the_blade_angle_with_the_radius() {
        for a in [10.0, 45.0, 75.0] {
            let t = ModularTool {
                blade_angle_deg: a,
                ..ModularTool::default()
            };
            // Two nearby edge points: the angle between their chord and the radius is α.
            let r = t.mid_radius_m();
            let dr = 1e-5;
            let p = |r: f64| {
                let th = t.leading_angle(r);
                Vec3::new(r * th.cos(), r * th.sin(), 0.0)
            };
            let (p0, p1) = (p(r), p(r + dr));
            let chord = (p1 - p0) / (p1 - p0).norm();
            let radial = p0 / p0.norm();
            let ang = chord.dot(radial).acos().to_degrees();
            assert!((ang - a).abs() < 0.05, "{a}: {ang}");
            // Swept back: outer edge points trail (smaller angle), so the normal points out.
            assert!(t.leading_angle(r + dr) <= t.leading_angle(r));
            let m = t.mesh().unwrap();
            assert!(volume(&m) > 0.0);
            let (lo, hi) = m.bounds();
            let rmax = m
                .vertices
                .iter()
                .map(|v| (v.x * v.x + v.y * v.y).sqrt())
                .fold(0.0, f64::max);
            let _ = (lo, hi);
            assert!((rmax - 0.075).abs() < 1e-6, "tip circle {rmax}");
            // Frame, arm and hub (everything off the blade's slab) stay inside r_in.
            let r_in = t.exposed_inner_radius_m();
            for v in &m.vertices {
                if v.z < -1e-12 || v.z > t.blade_thickness_m + 1e-12 {
                    assert!(
                        (v.x * v.x + v.y * v.y).sqrt() <= r_in + 1e-9,
                        "{a}: frame vertex {v:?}"
                    );
                }
            }
        }
    }

    /// The rounded rim of the disc by hand, in the plane through the axis: the arc's axis is
    /// the circle r_c = r0 − ρ/tan(β/2), z = ρ; each section's ⌈(180° − β)/15°⌉ + 1 arc
    /// vertices lie at ρ from it; its ends are tangent to the faces (the lower one straight
    /// below the axis, the bevel one on the bevel's line and along its normal); the mesh is
    /// closed; and it lost the volume of revolution of the rounded-off corner (Pappus:
    /// ρ²(1/tan(β/2) − (π − β)/2) about r ≈ r0, less the facets' sagitta).
    #[test]
    fn a_rounded_disc_rim_is_the_arc_tangent_to_both_faces() {
        for beta in [30.0, 60.0, 90.0] {
            let rho = 0.1e-3;
            let sharp = DiscTool {
                bevel_angle_deg: beta,
                segments: 720,
                ..DiscTool::default()
            };
            let d = DiscTool {
                edge_radius_m: rho,
                ..sharp
            };
            let m = d.mesh().unwrap();
            assert!(m.is_closed(), "{beta}");
            let (r0, t) = (0.5 * d.diameter_m, d.thickness_m);
            let b = beta.to_radians();
            let uc = rho / (0.5 * b).tan();
            let (rc, zc) = (r0 - uc, rho);
            let z_top = rho * (1.0 + b.cos());
            let nf = edge_facets(beta);
            assert_eq!(nf, ((180.0 - beta) / 15.0_f64).ceil() as usize);
            let arc: Vec<(f64, f64)> = m
                .vertices
                .iter()
                .map(|v| ((v.x * v.x + v.y * v.y).sqrt(), v.z))
                .filter(|&(r, z)| r >= rc - 1e-12 && z <= z_top + 1e-12)
                .collect();
            assert_eq!(arc.len(), d.segments * (nf + 1), "{beta}");
            for &(r, z) in &arc {
                let dist = ((r - rc).powi(2) + (z - zc).powi(2)).sqrt();
                assert!((dist - rho).abs() < 1e-9 * rho, "{beta}: {dist} vs {rho}");
            }
            // Tangent to the lower face: a vertex straight below the axis, on the face.
            assert!(arc.iter().any(|&(r, z)| (r - rc).abs() < 1e-15 && z == 0.0));
            // Tangent to the bevel: a vertex on the bevel's line, z = (r0 − r) tan β, and
            // along its outward normal (−sin β, cos β) in (u, z) seen from the axis.
            let on_bevel = arc
                .iter()
                .find(|&&(_, z)| (z - z_top).abs() < 1e-12 * t)
                .expect("the bevel's tangent point");
            let (u, z) = (r0 - on_bevel.0, on_bevel.1);
            if beta < 90.0 {
                assert!((z - u * b.tan()).abs() < 1e-9 * t, "{beta}: {u} {z}");
            } else {
                assert!(u.abs() < 1e-12, "{beta}: {u}");
            }
            assert!((((u - uc) / rho) + b.sin()).abs() < 1e-9, "{beta}");
            assert!((((z - zc) / rho) - b.cos()).abs() < 1e-9, "{beta}");
            // The corner's volume of revolution is gone, and the facets' circular segments
            // (ρ²/2 (Δ − sin Δ) each, Δ the arc of a facet) with it.
            let span = std::f64::consts::PI - b;
            let facet = span / nf as f64;
            let corner = rho * rho * (1.0 / (0.5 * b).tan() - 0.5 * span)
                + nf as f64 * 0.5 * rho * rho * (facet - facet.sin());
            let lost = volume(&sharp.mesh().unwrap()) - volume(&m);
            let expect = 2.0 * std::f64::consts::PI * r0 * corner;
            assert!(
                (lost - expect).abs() < 0.01 * expect,
                "{beta}: lost {lost:e} vs {expect:e}"
            );
        }
        // ρ = 0 (the default) is the sharp rim: four vertices a section, and the hub's rings.
        let d = DiscTool::default();
        assert_eq!(d.mesh().unwrap().vertices.len(), 4 * d.segments + 2 * 48);
    }

    /// A sphere pressed against the rounded rim (centre in a section's plane, on a ray from
    /// the arc's axis at angle φ across the arc, at ρ + R − δ from it) overlaps it by δ, less at
    /// most the facets' sagitta ρ(1 − cos(Δ/2)) (Δ the arc per facet) — where a sharp rim would
    /// reach into it by more than the whole corner.
    #[test]
    fn a_sphere_pressed_against_the_rounded_rim_meets_the_arc() {
        let rho = 0.1e-3;
        let beta = 30.0_f64;
        let d = DiscTool {
            edge_radius_m: rho,
            bevel_angle_deg: beta,
            ..DiscTool::default()
        };
        let m = d.mesh().unwrap();
        let sharp = DiscTool {
            edge_radius_m: 0.0,
            ..d
        }
        .mesh()
        .unwrap();
        let b = beta.to_radians();
        let r0 = 0.5 * d.diameter_m;
        let uc = rho / (0.5 * b).tan();
        let span = std::f64::consts::PI - b;
        let facet = span / edge_facets(beta) as f64;
        let sagitta = rho * (1.0 - (0.5 * facet).cos());
        let (radius, delta) = (0.2e-3, 5e-6);
        let mut scratch = ContactScratch::default();
        for k in 0..=16 {
            // Across the arc's open side, from the lower face's normal to the bevel's.
            let phi = 1.5 * std::f64::consts::PI - span * k as f64 / 16.0;
            let dist = rho + radius - delta;
            let (u, z) = (uc + dist * phi.cos(), rho + dist * phi.sin());
            let p = Vec3::new(r0 - u, 0.0, z);
            let mut hits = Vec::new();
            m.sphere_contacts(p, radius, &mut scratch, &mut hits);
            let ov = hits.iter().map(|h| h.overlap).fold(0.0, f64::max);
            assert!(
                ov <= delta + 1e-12 && ov >= delta - sagitta - 1e-12,
                "φ = {:.1}°: overlap {ov:e} vs δ = {delta:e} (sagitta {sagitta:e})",
                phi.to_degrees()
            );
        }
        // On the wedge's bisector the sharp apex, ρ/sin(β/2) from the arc's axis, reaches
        // ρ(1/sin(β/2) − 1) deeper into the same sphere.
        // (A sphere large enough that its centre lies beyond the apex.)
        let phi = std::f64::consts::PI + 0.5 * b;
        let big = 1e-3;
        let dist = rho + big - delta;
        let p = Vec3::new(r0 - (uc + dist * phi.cos()), 0.0, rho + dist * phi.sin());
        let deepest = |mesh: &TriMesh, scratch: &mut ContactScratch| {
            let mut hits = Vec::new();
            mesh.sphere_contacts(p, big, scratch, &mut hits);
            hits.iter().map(|h| h.overlap).fold(0.0, f64::max)
        };
        let expect = delta + rho * (1.0 / (0.5 * b).sin() - 1.0);
        let ovs = deepest(&sharp, &mut scratch);
        assert!(
            (ovs - expect).abs() < 1e-9 * expect,
            "sharp {ovs:e} vs {expect:e}"
        );
        let ov = deepest(&m, &mut scratch);
        assert!((ov - delta).abs() <= sagitta, "rounded {ov:e} vs {delta:e}");
    }

    /// The modular blade's rounded edge, station by station: across the edge (u = the distance
    /// along the circle × cos α behind it), each station's arc vertices lie at ρ from the
    /// arc's axis (u_c = ρ/tan(β/2), z = ρ), its first on the lower face below the axis, its
    /// last on the bevel; the mesh stays closed. Too large a radius is refused naming the key.
    #[test]
    fn a_rounded_modular_edge_is_the_arc_at_every_station() {
        let rho = 0.08e-3;
        let t = ModularTool {
            edge_radius_m: rho,
            blades: 1,
            edge_segments: 8,
            ..ModularTool::default()
        };
        let m = t.mesh().unwrap();
        assert!(m.is_closed());
        assert!(volume(&m) > 0.0);
        let b = t.bevel_angle_deg.to_radians();
        let cos_a = t.blade_angle_deg.to_radians().cos();
        let uc = rho / (0.5 * b).tan();
        let nf = edge_facets(t.bevel_angle_deg);
        let r_lo = t.exposed_inner_radius_m() - t.frame_grip_m;
        let r0 = 0.5 * t.diameter_m;
        let mut seen = 0;
        let station = |r: f64| {
            let i = ((r - r_lo) / (r0 - r_lo) * t.edge_segments as f64).round();
            (0.0..=t.edge_segments as f64).contains(&i)
                && (r - (r_lo + (r0 - r_lo) * i / t.edge_segments as f64)).abs() < 1e-12
        };
        for v in &m.vertices {
            if v.z > rho * (1.0 + b.cos()) + 1e-12 || v.z < 0.0 {
                continue;
            }
            let r = (v.x * v.x + v.y * v.y).sqrt();
            if !station(r) {
                continue;
            }
            let u = (t.leading_angle(r) - v.y.atan2(v.x)) * r * cos_a;
            if u > uc + 1e-9 {
                continue;
            }
            let dist = ((u - uc).powi(2) + (v.z - rho).powi(2)).sqrt();
            assert!((dist - rho).abs() < 1e-6 * rho, "{v:?}: {dist} vs {rho}");
            seen += 1;
        }
        assert_eq!(seen, (t.edge_segments + 1) * (nf + 1));
        let e = ModularTool {
            edge_radius_m: 0.6e-3,
            ..ModularTool::default()
        }
        .validate()
        .unwrap_err()
        .to_string();
        assert!(
            e.contains("tool.edge_radius_m") && e.lines().count() == 1,
            "{e}"
        );
        let e = DiscTool {
            edge_radius_m: -1e-6,
            ..DiscTool::default()
        }
        .validate()
        .unwrap_err()
        .to_string();
        assert!(e.contains("tool.edge_radius_m"), "{e}");
    }

    #[test]
    fn validation_names_the_key() {
        let bad = ModularTool {
            blade_angle_deg: 85.0,
            ..ModularTool::default()
        };
        assert!(bad
            .validate()
            .unwrap_err()
            .to_string()
            .contains("blade_angle_deg"));
        let narrow = ModularTool {
            blade_angle_deg: 80.0,
            blade_chord_m: 5e-3,
            ..ModularTool::default()
        };
        assert!(narrow
            .validate()
            .unwrap_err()
            .to_string()
            .contains("blade_chord_m"));
        let big = ModularTool {
            blade_width_m: 0.07,
            ..ModularTool::default()
        };
        assert!(big
            .validate()
            .unwrap_err()
            .to_string()
            .contains("blade_width_m"));
    }

    #[test]
    fn stl_round_trips_ascii_and_binary() {
        let d = tempfile::tempdir().unwrap();
        let m = ModularTool::default().mesh().unwrap();
        let tris = mesh_triangles(&m, |v| v);
        for binary in [false, true] {
            let p = d.path().join(if binary { "b.stl" } else { "a.stl" });
            write_stl(&p, &tris, "modular", binary, 1e-3).unwrap();
            let back = read_stl(&p).unwrap();
            assert_eq!(back.len(), tris.len());
            for (a, b) in back.iter().zip(&tris) {
                for k in 0..3 {
                    // f32 in mm for binary: ~1e-7 relative.
                    assert!((a[k] * 1e-3 - b[k]).norm() < 1e-8, "{binary}");
                }
            }
        }
        let bad = d.path().join("bad.stl");
        std::fs::write(
            &bad,
            "solid x\n facet normal 0 0 1\n outer loop\n vertex 0 0 nan\n",
        )
        .unwrap();
        let e = read_stl(&bad).unwrap_err().to_string();
        assert!(e.contains("bad.stl:4") && e.contains("nan"), "{e}");
        std::fs::write(&bad, "hello").unwrap();
        assert!(read_stl(&bad)
            .unwrap_err()
            .to_string()
            .contains("not an STL"));
    }
}
