//! The cutting test of the source study: the stalk (axis along world Z, root end at the
//! smallest z) clamped at both end cross-sections, cut by a tool turning about its own axis
//! (parallel to Z) at ω while it feeds along +X at v ([`kinematics`](super::kinematics)). The
//! stalk sits ahead of the tool on +X, so where the blade meets it the tool's radius is +X and
//! the blade moves along +Y: the reaction on the tool resolves into the **radial** force
//! F_n = −F·X̂ (the stalk pushed outward, compressive), the **tangential** force F_t = −F·Ŷ (the
//! cutting resistance) and their resultant F = √(F_t² + F_n²) — the study's X/Y resolution —
//! plus the axial force and the resisting torque about the tool axis.
//!
//! Per run: the force–time table, peaks (of the force averaged over a short window) and time to
//! peak, the energy the tool put in (∫ −(F·v + T·ω) dt), the broken-bond log with the fracture
//! mode ([`fracture`](super::fracture)), floating particles, and the retained root piece's face
//! handed to [`crate::render`] and scored by the same `section::score` call and `Params` as
//! photos (scores rows with `source = dem`).

pub mod fracture;
pub mod kinematics;
pub mod tool;

use std::path::{Path, PathBuf};
use std::time::Instant;

use serde::{Deserialize, Serialize};

use self::fracture::{Fracture, Zones};
use self::kinematics::{
    phase_for_gap, rpm_to_rad_s, sweep_times, Footprint, Kinematics, SweepTimes,
};
use self::tool::{mesh_triangles, write_stl, ToolConfig};
use super::driver::{prepare, EnergyGuard, Prepared, RunOptions, RunStatus, Test};
use super::scenario::{Scenario, ScenarioFile};
use super::shear::TOOL_MATERIAL;
use crate::error::{Error, Result};
use crate::render::{self, Axis, End};
use crate::scores::{scores_table, CalibrationSource, ScoreRow, Source, Summary};
use crate::section;
use crate::sim::System;
use crate::sim::Vec3;
use crate::sim::Wall;
use crate::sim::WallId;
use crate::sim::{broken_bonds_table, names, SnapshotWriter};
use crate::sim::{StageTimers, Stepper};
use crate::table::{fmt_f64, write_atomic, Table};

/// `[cut]`: kinematics, start, end of the cutting test, and how the face is scored.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct CutConfig {
    /// Tool speed, rev/min, > 0 (counter-clockwise seen from +Z). Default 300 (the study).
    pub rpm: f64,
    /// Feed speed along +X, m/s. Default 0.3 (the study).
    pub feed_m_s: f64,
    /// Radius on the modular tool at which it meets the stalk's axis, m; default the middle of
    /// the exposed blade.
    pub cut_radius_m: Option<f64>,
    /// Tool-axis position (x, y) at t = 0, m; default from the tool (modular: `cut_radius_m`
    /// behind the stalk's axis; conventional: the disc's rim `start_gap_m` before the stalk);
    /// required for an STL tool.
    pub start_position_m: Option<[f64; 2]>,
    /// Rotation of the tool about its axis at t = 0, degrees; default the phase at which the
    /// tool stands `start_gap_m` before the stalk (0 for the disc).
    pub phase_deg: Option<f64>,
    /// Gap between the tool and the stalk's surface at t = 0, m. Default 0.2e-3.
    pub start_gap_m: f64,
    /// Simulated time after the tool has swept the whole stalk cross-section (or the stalk
    /// has separated), s: the residual phase of friction with the retained stalk; a stalk
    /// still whole and still touched by the tool then is pushed on until it separates, the
    /// tool leaves it, or `max_time_s`. Default 1e-3.
    pub residual_s: f64,
    /// Longest simulated time, s. Default 0.04.
    pub max_time_s: f64,
    /// The peaks are those of the forces averaged over this window, s. Default 5e-5.
    pub peak_window_s: f64,
    /// End the run `residual_s` after the stalk separated, if that comes before the sweep is
    /// complete. Default true.
    pub stop_when_separated: bool,
    /// `[cut.face]`: rendering and scoring of the retained face.
    pub face: FaceConfig,
}

impl Default for CutConfig {
    fn default() -> Self {
        CutConfig {
            rpm: 300.0,
            feed_m_s: 0.3,
            cut_radius_m: None,
            start_position_m: None,
            phase_deg: None,
            start_gap_m: 0.2e-3,
            residual_s: 1e-3,
            max_time_s: 0.04,
            peak_window_s: 5e-5,
            stop_when_separated: true,
            face: FaceConfig::default(),
        }
    }
}

/// `[cut.face]`: how the retained piece's face is rendered (`crate::render`); the section
/// pipeline's parameters are those of `cutface score` (its flags).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct FaceConfig {
    /// Render scale, µm per pixel. Default 5.
    pub um_per_px: f64,
    /// Azimuths of the side views, degrees. Default [0, 90, 180, 270].
    pub azimuths_deg: Vec<f64>,
    /// `microscope` or `plain`. Default `microscope`.
    pub appearance: String,
    /// Stage plate: `dark` or `light`. Default `dark`.
    pub plate: String,
    /// Loose particles on the face: `keep` or `drop`. Default `keep`.
    pub loose: String,
    /// Piece scored: `min` (the root end), `max` or `both`. Default `min`.
    pub base: String,
    /// Seed of the appearance model. Default 0.
    pub seed: u64,
    /// Save the rendered sections as PNG. Default true.
    pub images: bool,
    /// Score the face at all. Default true.
    pub enabled: bool,
}

impl Default for FaceConfig {
    fn default() -> Self {
        FaceConfig {
            um_per_px: 5.0,
            azimuths_deg: vec![0.0, 90.0, 180.0, 270.0],
            appearance: "microscope".into(),
            plate: "dark".into(),
            loose: "keep".into(),
            base: "min".into(),
            seed: 0,
            images: true,
            enabled: true,
        }
    }
}

impl CutConfig {
    /// Checks the ranges; errors name the key.
    pub fn validate(&self) -> Result<()> {
        let pos = |k: &str, v: f64| {
            if v > 0.0 && v.is_finite() {
                Ok(())
            } else {
                Err(Error::param(k, format!("must be positive, got {v}")))
            }
        };
        pos("cut.rpm", self.rpm)?;
        if !(self.feed_m_s >= 0.0 && self.feed_m_s.is_finite()) {
            return Err(Error::param("cut.feed_m_s", "must be ≥ 0"));
        }
        if let Some(r) = self.cut_radius_m {
            pos("cut.cut_radius_m", r)?;
        }
        if let Some(p) = self.start_position_m {
            if !p.iter().all(|v| v.is_finite()) {
                return Err(Error::param("cut.start_position_m", "must be finite"));
            }
        }
        if let Some(p) = self.phase_deg {
            if !p.is_finite() {
                return Err(Error::param("cut.phase_deg", "must be finite"));
            }
        }
        pos("cut.start_gap_m", self.start_gap_m)?;
        if !(self.residual_s >= 0.0 && self.residual_s.is_finite()) {
            return Err(Error::param("cut.residual_s", "must be ≥ 0"));
        }
        pos("cut.max_time_s", self.max_time_s)?;
        pos("cut.peak_window_s", self.peak_window_s)?;
        self.face.batch_params(section::Params::default())?;
        Ok(())
    }
}

impl FaceConfig {
    /// The renderer's batch parameters with the section pipeline's `section` parameters.
    pub fn batch_params(&self, section: section::Params) -> Result<render::BatchParams> {
        let k = |s: &str| format!("cut.face.{s}");
        let look = self.appearance.parse::<render::Look>().map_err(|_| {
            Error::param(
                k("appearance"),
                format!("`{}` is not microscope or plain", self.appearance),
            )
        })?;
        let loose = self.loose.parse::<render::Loose>().map_err(|_| {
            Error::param(k("loose"), format!("`{}` is not keep or drop", self.loose))
        })?;
        let plate = match self.plate.as_str() {
            "dark" => crate::synth::appearance::Plate::Dark,
            "light" => crate::synth::appearance::Plate::Light,
            p => {
                return Err(Error::param(
                    k("plate"),
                    format!("`{p}` is not dark or light"),
                ))
            }
        };
        let ends = match self.base.as_str() {
            "min" => vec![End::Min],
            "max" => vec![End::Max],
            "both" => vec![End::Min, End::Max],
            b => {
                return Err(Error::param(
                    k("base"),
                    format!("`{b}` is not min, max or both"),
                ))
            }
        };
        if self.azimuths_deg.is_empty() || !self.azimuths_deg.iter().all(|a| a.is_finite()) {
            return Err(Error::param(
                k("azimuths_deg"),
                "needs at least one finite azimuth",
            ));
        }
        let view = render::ViewParams {
            um_per_px: self.um_per_px,
            ..render::ViewParams::default()
        };
        view.validate()
            .map_err(|e| Error::param(k("um_per_px"), e.to_string()))?;
        Ok(render::BatchParams {
            axis: Some(Axis::Z),
            ends,
            fragment: render::FragmentParams {
                loose,
                ..render::FragmentParams::default()
            },
            view,
            azimuths_deg: self.azimuths_deg.clone(),
            look,
            seed: self.seed,
            plate,
            section,
            ..render::BatchParams::default()
        })
    }
}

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
    if kinematics::overlaps(&fp, &kin, centre, stalk.radius_m, 0.0) {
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
    let id = sys.add_wall(Wall::new("tool", tool.mesh, kin.motion(), TOOL_MATERIAL));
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

/// One force sample: means over its interval.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct CutSample {
    /// End of the interval, s.
    pub time_s: f64,
    /// Tool rotation, degrees.
    pub tool_angle_deg: f64,
    /// Tool-axis x, m.
    pub tool_x_m: f64,
    /// Radial force F_n = −F_x on the tool (compressive > 0), N.
    pub radial_n: f64,
    /// Tangential force F_t = −F_y on the tool (cutting resistance > 0), N.
    pub tangential_n: f64,
    /// √(F_n² + F_t²), N.
    pub resultant_n: f64,
    /// Axial force −F_z on the tool (the stalk pushing it down > 0), N.
    pub axial_n: f64,
    /// Resisting torque about the tool axis, −T_z, N m.
    pub torque_nm: f64,
    /// Power the tool puts in, −(F·v + T·ω), W.
    pub power_w: f64,
    /// Work of the tool so far, J.
    pub energy_j: f64,
    /// Largest number of tool contacts in the interval.
    pub contacts: u32,
    /// Force of the stalk on the clamps, N.
    pub clamp_force_n: [f64; 3],
    /// Bonds broken so far.
    pub bonds_broken: usize,
    /// Kinetic energy, J.
    pub kinetic_energy_j: f64,
    /// The stalk is separated (no intact-bond path between the clamps).
    pub separated: bool,
}

/// Peaks of the window-averaged forces.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Default)]
pub struct Peaks {
    /// Peak radial force, N.
    pub radial_n: f64,
    /// Peak tangential force, N.
    pub tangential_n: f64,
    /// Peak resultant, N.
    pub resultant_n: f64,
    /// Peak resisting torque, N m.
    pub torque_nm: f64,
    /// Time of the resultant's peak, s.
    pub time_of_peak_s: f64,
    /// Time from the first tool contact to the resultant's peak, s.
    pub time_to_peak_s: f64,
    /// First sample with tool contacts, s.
    pub contact_s: f64,
}

/// Why the run ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Ending {
    /// The residual time after the tool swept the stalk's cross-section.
    Swept,
    /// The residual time after the stalk separated.
    Separated,
    /// The tool left the stalk after pushing it on past the sweep (still not separated).
    Pushing,
    /// `max_time_s`.
    MaxTime,
    /// Non-finite state.
    NonFinite,
    /// Stopped by the energy guard (unstable time step).
    Unstable,
}

/// A cut's results.
#[derive(Debug, Clone, Serialize)]
pub struct CutResult {
    /// Force samples.
    #[serde(skip)]
    pub samples: Vec<CutSample>,
    /// Peaks.
    pub peaks: Peaks,
    /// Work of the tool, J.
    pub energy_j: f64,
    /// The fracture classification.
    pub fracture: Fracture,
    /// When the stalk separated, s.
    pub separated_at_s: Option<f64>,
    /// Why the run ended.
    pub ending: Ending,
    /// Bonds at the start.
    pub bonds_initial: usize,
    /// Bonds broken.
    pub bonds_broken: usize,
    /// Of which in tension.
    pub bonds_broken_tensile: usize,
    /// Particles.
    pub particles: usize,
    /// Clamped particles at the root and top ends.
    pub particles_clamped: [usize; 2],
    /// Particles frozen on leaving the domain.
    pub particles_lost: usize,
    /// Steps taken.
    pub steps: u64,
    /// Time step, s.
    pub dt_s: f64,
    /// Simulated time, s.
    pub simulated_s: f64,
    /// Wall-clock time of the stepping, s.
    pub wall_s: f64,
    /// Particle-steps per wall-clock second.
    pub particle_steps_per_s: f64,
    /// Threads.
    pub threads: usize,
    /// Per-stage timings.
    pub timers: StageTimers,
    /// How it ended.
    pub status: RunStatus,
}

/// The clamped particles at the root (min z) and top (max z) ends.
fn clamp_sets(sys: &System, stalk: &StalkGeometry) -> (Vec<usize>, Vec<usize>) {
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

/// Runs a prepared cut to its end (see [`CutFixture`]); non-finite state ends it cleanly.
pub fn run_cut(prep: &mut Prepared, opts: RunOptions<'_>) -> Result<CutResult> {
    let Test::Cut(fx) = prep.test else {
        return Err(Error::param("tool", "the scenario is not a cutting test"));
    };
    let mut opts = opts;
    let sys = &mut prep.system;
    let (clamp_lo, clamp_hi) = clamp_sets(sys, &fx.stalk);
    if clamp_lo.is_empty() || clamp_hi.is_empty() {
        return Err(Error::param(
            "clamps.length_m",
            "the cutting test needs both stalk ends clamped (`[clamps] length_m`, `ends = \"both\"`)",
        ));
    }
    let mut stepper = Stepper::new(opts.threads)?;
    let dt = sys.params.dt_s;
    let total_steps = (fx.end_time_s / dt).ceil() as u64;
    let max_steps = ((fx.max_time_s / dt).ceil() as u64).max(total_steps);
    let sample_every = ((opts.force_interval_s / dt).round() as u64).max(1);
    let snap_every = if opts.snapshots > 0 {
        (total_steps / opts.snapshots as u64).max(1)
    } else {
        u64::MAX
    };
    let mut writer = match opts.snapshot_dir {
        Some(d) => Some(SnapshotWriter::new(d, opts.vtp)?),
        None => None,
    };
    if let Some(w) = writer.as_mut() {
        w.write(sys)?;
    }
    let bonds_initial = sys.bonds.len();
    for w in sys.walls.iter_mut() {
        w.take_mean_reaction();
    }
    let kin = fx.kinematics;
    let v = Vec3::new(kin.feed_m_s, 0.0, 0.0);
    let om = Vec3::new(0.0, 0.0, kin.omega_rad_s);
    let mut samples: Vec<CutSample> = Vec::new();
    let mut energy = 0.0;
    let mut last_t = sys.time_s;
    let mut separated_at = None;
    let mut end_steps = total_steps;
    let mut ending = if fx.sweep.swept_s.is_some() && fx.end_time_s > 0.0 {
        Ending::Swept
    } else {
        Ending::MaxTime
    };
    let mut status = RunStatus::Completed;
    let mut last_snap = sys.steps;
    let t_start = Instant::now();
    let guard = EnergyGuard::new(sys);
    while sys.steps < end_steps {
        let next_sample = (sys.steps / sample_every + 1) * sample_every;
        let next_snap = if snap_every == u64::MAX {
            u64::MAX
        } else {
            (sys.steps / snap_every + 1) * snap_every
        };
        let target = next_sample.min(next_snap).min(end_steps);
        if let Err(nf) = stepper.steps(sys, target - sys.steps) {
            status = RunStatus::NonFinite(nf.to_error(sys).to_string());
            ending = Ending::NonFinite;
            break;
        }
        if sys.steps.is_multiple_of(sample_every) || sys.steps == end_steps {
            let r = sys.walls[fx.tool.idx()].take_mean_reaction();
            for (k, w) in sys.walls.iter_mut().enumerate() {
                if k != fx.tool.idx() {
                    w.take_mean_reaction();
                }
            }
            let t = sys.time_s;
            let power = -(r.force.dot(v) + r.torque.dot(om));
            energy += power * (t - last_t);
            last_t = t;
            if let Some(m) = guard.check(sys, energy) {
                status = RunStatus::Unstable(m);
                ending = Ending::Unstable;
                break;
            }
            let p = &sys.particles;
            let mut clamp = Vec3::ZERO;
            for &i in clamp_lo.iter().chain(&clamp_hi) {
                clamp += p.force[i];
            }
            let joined = fracture::joined(sys, &clamp_lo, &clamp_hi);
            if !joined && separated_at.is_none() {
                separated_at = Some(t);
                let stop = (((t + fx.residual_s) / dt).ceil() as u64).max(sys.steps);
                if ending == Ending::Pushing {
                    // Separated while pushed on: the residual phase, then the end.
                    end_steps = stop.min(max_steps);
                    ending = Ending::Separated;
                } else if fx.stop_when_separated && stop < end_steps {
                    end_steps = stop;
                    ending = Ending::Separated;
                }
            }
            // Swept and the residual time done, but the stalk still whole and the tool still
            // on it (it bent away and is being pushed): go on until it separates or the tool
            // leaves it, at most until max_time_s.
            if sys.steps >= end_steps && joined && r.contacts > 0 && end_steps < max_steps {
                end_steps = (end_steps + sample_every).min(max_steps);
                ending = if end_steps == max_steps {
                    Ending::MaxTime
                } else {
                    Ending::Pushing
                };
            }
            let (fr, ft) = (-r.force.x, -r.force.y);
            samples.push(CutSample {
                time_s: t,
                tool_angle_deg: kin.angle_at(t).to_degrees(),
                tool_x_m: kin.axis_at(t)[0],
                radial_n: fr,
                tangential_n: ft,
                resultant_n: (fr * fr + ft * ft).sqrt(),
                axial_n: -r.force.z,
                torque_nm: -r.torque.z,
                power_w: power,
                energy_j: energy,
                contacts: r.contacts,
                clamp_force_n: clamp.to_array(),
                bonds_broken: sys.broken.len(),
                kinetic_energy_j: p.kinetic_energy(),
                separated: !joined,
            });
            if let Some(cb) = opts.progress.as_mut() {
                cb(t, end_steps as f64 * dt);
            }
        }
        if sys.steps.is_multiple_of(snap_every) && sys.steps < end_steps {
            if let Some(w) = writer.as_mut() {
                w.write(sys)?;
                last_snap = sys.steps;
            }
        }
    }
    let wall_s = t_start.elapsed().as_secs_f64();
    if let Some(mut w) = writer {
        if last_snap != sys.steps || sys.steps == 0 {
            w.write(sys)?;
        }
        w.finish()?;
    }
    let zones = Zones::new(
        fx.stalk.z_m.0,
        fx.stalk.z_m.1,
        fx.clamp_m,
        fx.blade_z_m,
        fx.stalk.particle_diameter_m,
    );
    let fracture = fracture::classify(sys, &clamp_lo, &clamp_hi, zones);
    let tensile = sys
        .broken
        .iter()
        .filter(|b| b.mode == crate::sim::BreakMode::Tensile)
        .count();
    let steps = stepper.timers.steps;
    Ok(CutResult {
        peaks: peaks(&samples, fx.peak_window_s),
        samples,
        energy_j: energy,
        fracture,
        separated_at_s: separated_at,
        ending,
        bonds_initial: bonds_initial.max(sys.bonds.len()),
        bonds_broken: sys.broken.len(),
        bonds_broken_tensile: tensile,
        particles: sys.particles.len(),
        particles_clamped: [clamp_lo.len(), clamp_hi.len()],
        particles_lost: sys.lost.len(),
        steps,
        dt_s: dt,
        simulated_s: sys.time_s,
        wall_s,
        particle_steps_per_s: steps as f64 * sys.particles.len() as f64 / wall_s.max(1e-12),
        threads: stepper.threads(),
        timers: stepper.timers,
        status,
    })
}

/// Trailing moving average of `f` over `window` seconds of samples.
fn smoothed(samples: &[CutSample], window: f64, f: impl Fn(&CutSample) -> f64) -> Vec<f64> {
    let mut out = Vec::with_capacity(samples.len());
    let (mut start, mut sum) = (0usize, 0.0);
    for (k, s) in samples.iter().enumerate() {
        sum += f(s);
        while start < k && s.time_s - samples[start].time_s > window {
            sum -= f(&samples[start]);
            start += 1;
        }
        out.push(sum / (k - start + 1) as f64);
    }
    out
}

/// The peaks of the forces averaged over `window` seconds (single bond failures make the raw
/// force ragged).
pub fn peaks(samples: &[CutSample], window: f64) -> Peaks {
    if samples.is_empty() {
        return Peaks::default();
    }
    let max = |v: Vec<f64>| v.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let res = smoothed(samples, window, |s| s.resultant_n);
    let (k, _) =
        res.iter().enumerate().fold(
            (0, f64::NEG_INFINITY),
            |b, (k, &v)| if v > b.1 { (k, v) } else { b },
        );
    let contact = samples
        .iter()
        .find(|s| s.contacts > 0)
        .map_or(samples[0].time_s, |s| s.time_s);
    Peaks {
        radial_n: max(smoothed(samples, window, |s| s.radial_n)),
        tangential_n: max(smoothed(samples, window, |s| s.tangential_n)),
        resultant_n: res[k],
        torque_nm: max(smoothed(samples, window, |s| s.torque_nm)),
        time_of_peak_s: samples[k].time_s,
        time_to_peak_s: (samples[k].time_s - contact).max(0.0),
        contact_s: contact,
    }
}

/// The force–time table (`force.csv` of a cut).
pub fn cut_force_table(r: &CutResult) -> Table {
    let mut t = Table::new(CUT_FORCE_COLUMNS.iter().copied());
    for s in &r.samples {
        t.rows.push(vec![
            fmt_f64(s.time_s),
            fmt_f64(s.tool_angle_deg),
            fmt_f64(s.tool_x_m),
            fmt_f64(s.radial_n),
            fmt_f64(s.tangential_n),
            fmt_f64(s.resultant_n),
            fmt_f64(s.axial_n),
            fmt_f64(s.torque_nm),
            fmt_f64(s.power_w),
            fmt_f64(s.energy_j),
            s.contacts.to_string(),
            fmt_f64(s.clamp_force_n[0]),
            fmt_f64(s.clamp_force_n[1]),
            fmt_f64(s.clamp_force_n[2]),
            s.bonds_broken.to_string(),
            fmt_f64(s.kinetic_energy_j),
            (s.separated as u8).to_string(),
        ]);
    }
    t
}

/// Columns of a cut's `force.csv`.
pub const CUT_FORCE_COLUMNS: [&str; 17] = [
    "time_s",
    "tool_angle_deg",
    "tool_x_m",
    "radial_n",
    "tangential_n",
    "resultant_n",
    "axial_n",
    "torque_nm",
    "power_w",
    "energy_j",
    "tool_contacts",
    "clamp_fx_n",
    "clamp_fy_n",
    "clamp_fz_n",
    "bonds_broken",
    "kinetic_energy_j",
    "separated",
];

/// The particles of `sys` as the renderer reads them, with their intact bonds; particles that
/// left the domain or lie beyond the stalk's ends (flung debris) are left out, so the clamped
/// ends are where the renderer looks for them.
pub fn render_particles(sys: &System, stalk: &StalkGeometry) -> render::Particles {
    let p = &sys.particles;
    let lost: std::collections::HashSet<usize> = sys.lost.iter().map(|i| i.idx()).collect();
    let keep: Vec<usize> = (0..p.len())
        .filter(|&i| {
            !lost.contains(&i)
                && p.pos[i].z - p.radius[i] >= stalk.z_m.0 - 1e-9
                && p.pos[i].z + p.radius[i] <= stalk.z_m.1 + 1e-9
        })
        .collect();
    let mut index = vec![usize::MAX; p.len()];
    for (k, &i) in keep.iter().enumerate() {
        index[i] = k;
    }
    let bonds = sys
        .bonds
        .links
        .iter()
        .zip(&sys.bonds.state)
        .filter(|(l, s)| {
            s.intact && index[l.i as usize] != usize::MAX && index[l.j as usize] != usize::MAX
        })
        .map(|(l, _)| render::Bond {
            a: render::ParticleId(p.tag[l.i as usize]),
            b: render::ParticleId(p.tag[l.j as usize]),
            intact: true,
        })
        .collect();
    render::Particles {
        ids: keep.iter().map(|&i| render::ParticleId(p.tag[i])).collect(),
        positions: keep.iter().map(|&i| p.pos[i].to_array()).collect(),
        radii: keep.iter().map(|&i| p.radius[i]).collect(),
        types: Some(keep.iter().map(|&i| p.material[i] as i64 + 1).collect()),
        velocities: Some(keep.iter().map(|&i| p.vel[i].to_array()).collect()),
        bonds: Some(bonds),
        timestep: Some(sys.steps),
        time_s: Some(sys.time_s),
    }
}

/// The faces of one cut, rendered and scored.
#[derive(Debug)]
pub struct FaceScores {
    /// Scores rows (`source = dem`), one per piece × azimuth.
    pub rows: Vec<ScoreRow>,
    /// The rendered faces (for images).
    pub faces: Vec<render::FaceResult>,
}

/// Renders the retained piece(s) of `sys` and scores them with `section` — the same call and
/// parameters as `cutface score` — into scores rows named `<name>_<piece>_az<azimuth>`, with
/// `conditions` as carried columns.
pub fn score_faces(
    sys: &System,
    fx: &CutFixture,
    face: &FaceConfig,
    section: &section::Params,
    name: &str,
    conditions: &[(String, String)],
) -> Result<FaceScores> {
    let bp = face.batch_params(section.clone())?;
    let snap = render_particles(sys, &fx.stalk);
    let path = PathBuf::from(format!("{name}/{}", names::PARTICLES_DUMP));
    let (lo, hi) = clamp_sets(sys, &fx.stalk);
    let faces = if fracture::joined(sys, &lo, &hi) {
        // Not cut through: there is no face to look at (the study's "incomplete cut").
        let spanning = fracture::classify(
            sys,
            &lo,
            &hi,
            Zones::new(
                fx.stalk.z_m.0,
                fx.stalk.z_m.1,
                fx.clamp_m,
                fx.blade_z_m,
                fx.stalk.particle_diameter_m,
            ),
        )
        .bonds_spanning_cut;
        bp.ends
            .iter()
            .flat_map(|&end| {
                bp.azimuths_deg.iter().map(move |&az| render::FaceResult {
                    timestep: Some(sys.steps),
                    time_s: Some(sys.time_s),
                    piece: end,
                    azimuth_deg: az,
                    particles: 0,
                    loose_particles: 0,
                    image: None,
                    view: None,
                    score: Err(Error::Section(format!(
                        "the stalk is not cut through ({spanning} intact bond(s) span the cut; fracture mode incomplete): no face"
                    ))),
                })
            })
            .collect()
    } else {
        render::batch::run_snapshots(&path, &[snap], &bp)
    };
    let rows = faces
        .iter()
        .map(|f| {
            let sample = format!(
                "{name}_{}_az{:03}",
                f.piece.name(),
                f.azimuth_deg.round() as i64
            );
            ScoreRow {
                sample: sample.clone(),
                source: Source::Dem,
                path: path.display().to_string(),
                manifest: conditions.to_vec(),
                extra: vec![
                    (
                        "timestep".into(),
                        f.timestep.map(|t| t.to_string()).unwrap_or_default(),
                    ),
                    ("time_s".into(), f.time_s.map(fmt_f64).unwrap_or_default()),
                    ("azimuth_deg".into(), fmt_f64(f.azimuth_deg)),
                    ("piece".into(), f.piece.name().into()),
                    ("particles".into(), f.particles.to_string()),
                    ("loose_particles".into(), f.loose_particles.to_string()),
                ],
                calibration: Some((face.um_per_px, CalibrationSource::Render)),
                outcome: f
                    .score
                    .as_ref()
                    .map(Summary::from)
                    .map_err(|e| format!("{sample}: {e}")),
            }
        })
        .collect();
    Ok(FaceScores { rows, faces })
}

/// The condition columns of a cut scenario: `tool, blade_angle_deg, bevel_angle_deg, rpm,
/// feed_m_s, tool_diameter_mm, tip_clearance_mm`.
pub fn conditions(sc: &Scenario) -> Vec<(String, String)> {
    let cut = sc.cut.clone().unwrap_or_default();
    let (kind, angle, bevel, d) = match &sc.tool {
        Some(ToolConfig::Modular(m)) => (
            "modular",
            Some(m.blade_angle_deg),
            Some(m.bevel_angle_deg),
            Some(m.diameter_m),
        ),
        Some(ToolConfig::Conventional(c)) => (
            "conventional",
            None,
            Some(c.bevel_angle_deg),
            Some(c.diameter_m),
        ),
        Some(ToolConfig::Stl(_)) => ("stl", None, None, None),
        None => ("none", None, None, None),
    };
    let o = |v: Option<f64>| v.map(fmt_f64).unwrap_or_default();
    vec![
        ("tool".into(), kind.into()),
        ("blade_angle_deg".into(), o(angle)),
        ("bevel_angle_deg".into(), o(bevel)),
        ("rpm".into(), fmt_f64(cut.rpm)),
        ("feed_m_s".into(), fmt_f64(cut.feed_m_s)),
        ("tool_diameter_mm".into(), o(d.map(|d| d * 1e3))),
        (
            "tip_clearance_mm".into(),
            o(sc.tool.as_ref().map(|t| t.tip_clearance_m() * 1e3)),
        ),
    ]
}

/// Columns of a results row after the conditions: forces (design.md's forces columns first),
/// fracture, faces, run.
pub const RESULT_COLUMNS: [&str; 44] = [
    "peak_radial_n",
    "peak_tangential_n",
    "peak_resultant_n",
    "time_to_peak_s",
    "energy_j",
    "peak_torque_nm",
    "contact_time_s",
    "fracture_mode",
    "separated",
    "separated_at_s",
    "bonds_spanning_cut",
    "separating_bonds",
    "separating_blade_frac",
    "separating_clamp_frac",
    "separating_tensile_frac",
    "initiation_z_mm",
    "initiation",
    "floating_particles",
    "loose_particles",
    "bonds_initial",
    "bonds_broken",
    "bonds_broken_tensile",
    "particles_lost",
    "faces_scored",
    "ra_c_px",
    "ra_c_um",
    "ra_um",
    "rq_um",
    "rz_um",
    "rt_um",
    "rsk",
    "rku",
    "tilt_deg",
    "h1_tip_breakage_frac",
    "h2_incomplete_frac",
    "h3_oblique_frac",
    "ending",
    "simulated_s",
    "steps",
    "dt_s",
    "wall_s",
    "particle_steps_per_s",
    "status",
    "error",
];

/// The result-column cells of a run (see [`RESULT_COLUMNS`]).
pub fn result_cells(r: &CutResult, faces: &FaceScores) -> Vec<(String, String)> {
    let f = &r.fracture;
    let ok: Vec<&Summary> = faces
        .rows
        .iter()
        .filter_map(|r| r.outcome.as_ref().ok())
        .collect();
    let mean = |g: &dyn Fn(&Summary) -> Option<f64>| -> String {
        let v: Vec<f64> = ok
            .iter()
            .filter_map(|s| g(s))
            .filter(|x| x.is_finite())
            .collect();
        if v.is_empty() {
            String::new()
        } else {
            fmt_f64(v.iter().sum::<f64>() / v.len() as f64)
        }
    };
    let um = faces.rows.first().and_then(|r| r.calibration).map(|c| c.0);
    let um_mean = |g: &dyn Fn(&Summary) -> f64| mean(&|s| um.map(|u| g(s) * u));
    let frac = |g: &dyn Fn(&Summary) -> Option<bool>| -> String {
        let v: Vec<bool> = ok.iter().filter_map(|s| g(s)).collect();
        if v.is_empty() {
            String::new()
        } else {
            fmt_f64(v.iter().filter(|b| **b).count() as f64 / v.len() as f64)
        }
    };
    let loose = faces
        .faces
        .iter()
        .map(|f| f.loose_particles)
        .max()
        .unwrap_or(0);
    let (status, error) = match &r.status {
        RunStatus::Completed => ("ok".to_string(), String::new()),
        RunStatus::NonFinite(m) | RunStatus::Unstable(m) => ("failed".to_string(), m.clone()),
    };
    let cells: Vec<String> = vec![
        fmt_f64(r.peaks.radial_n),
        fmt_f64(r.peaks.tangential_n),
        fmt_f64(r.peaks.resultant_n),
        fmt_f64(r.peaks.time_to_peak_s),
        fmt_f64(r.energy_j),
        fmt_f64(r.peaks.torque_nm),
        fmt_f64(r.peaks.contact_s),
        f.mode.name().into(),
        f.separated.to_string(),
        r.separated_at_s.map(fmt_f64).unwrap_or_default(),
        f.bonds_spanning_cut.to_string(),
        f.separating_bonds.to_string(),
        fmt_f64(f.separating_blade_frac),
        fmt_f64(f.separating_clamp_frac),
        fmt_f64(f.separating_tensile_frac),
        f.initiation_z_m
            .map(|z| fmt_f64(z * 1e3))
            .unwrap_or_default(),
        f.initiation.unwrap_or("").into(),
        f.floating_particles.to_string(),
        loose.to_string(),
        r.bonds_initial.to_string(),
        r.bonds_broken.to_string(),
        r.bonds_broken_tensile.to_string(),
        r.particles_lost.to_string(),
        format!("{}/{}", ok.len(), faces.rows.len()),
        mean(&|s| Some(s.roughness.ra_c_px)),
        um_mean(&|s| s.roughness.ra_c_px),
        um_mean(&|s| s.roughness.ra_px),
        um_mean(&|s| s.roughness.rq_px),
        um_mean(&|s| s.roughness.rz_px),
        um_mean(&|s| s.roughness.rt_px),
        mean(&|s| s.roughness.rsk),
        mean(&|s| s.roughness.rku),
        mean(&|s| Some(s.roughness.tilt_deg)),
        frac(&|s| s.defects.h1_tip_breakage),
        frac(&|s| s.defects.h2_incomplete),
        frac(&|s| Some(s.defects.h3_oblique)),
        serde_json::to_value(r.ending)
            .ok()
            .and_then(|v| v.as_str().map(String::from))
            .unwrap_or_default(),
        fmt_f64(r.simulated_s),
        r.steps.to_string(),
        fmt_f64(r.dt_s),
        fmt_f64(r.wall_s),
        fmt_f64(r.particle_steps_per_s),
        status,
        error,
    ];
    RESULT_COLUMNS
        .iter()
        .map(|c| c.to_string())
        .zip(cells)
        .collect()
}

/// Options of [`run_case`].
pub struct CaseOptions<'a> {
    /// Worker threads of the stepper.
    pub threads: usize,
    /// Section pipeline parameters (those of `cutface score`).
    pub section: section::Params,
    /// Called now and then with (simulated time, planned end time).
    pub progress: Option<&'a mut dyn FnMut(f64, f64)>,
}

/// What [`run_case`] produced.
#[derive(Debug)]
pub struct CaseOutcome {
    /// The run's row: conditions then [`RESULT_COLUMNS`].
    pub row: Vec<(String, String)>,
    /// The face scores rows.
    pub scores: Vec<ScoreRow>,
    /// The cut's results.
    pub result: CutResult,
    /// The fixture.
    pub fixture: CutFixture,
}

/// Runs one cutting scenario into `dir`: `force.csv`, `summary.json`, `broken_bonds.csv` (with
/// each failure's region and whether it separates the stalk), particle snapshots
/// (`particles.dump`, `bonds.dump`, VTP if asked), `tool_start.stl` (the tool at t = 0, metres,
/// world frame), the rendered faces (`faces/*.png`) and their `scores.csv`. `name` names the
/// run's rows; `conditions` lead its row and are carried into the scores rows.
pub fn run_case<'a>(
    sc: &Scenario,
    base: &Path,
    dir: &'a Path,
    name: &str,
    conditions: &[(String, String)],
    opts: CaseOptions<'a>,
) -> Result<CaseOutcome> {
    std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))?;
    let mut prep = prepare(sc, base)?;
    let Test::Cut(fx) = prep.test else {
        return Err(Error::param(
            "tool",
            "the scenario has no `[tool]`: not a cutting test",
        ));
    };
    // The tool at its start pose, for a look in any viewer next to the particles.
    let pose = prep.system.walls[fx.tool.idx()].motion.pose(0.0);
    write_stl(
        &dir.join("tool_start.stl"),
        &mesh_triangles(&prep.system.walls[fx.tool.idx()].mesh, |v| pose.to_world(v)),
        name,
        true,
        1.0,
    )?;
    let mut ro = RunOptions::from_scenario(sc);
    ro.threads = opts.threads;
    ro.snapshot_dir = Some(dir);
    ro.progress = opts.progress;
    let r = run_cut(&mut prep, ro)?;
    let cut = sc.cut.clone().unwrap_or_default();
    let faces = if cut.face.enabled {
        score_faces(
            &prep.system,
            &fx,
            &cut.face,
            &opts.section,
            name,
            conditions,
        )?
    } else {
        FaceScores {
            rows: Vec::new(),
            faces: Vec::new(),
        }
    };
    cut_force_table(&r).write_csv(&dir.join(names::FORCE_CSV))?;
    let mut bb = broken_bonds_table(&prep.system);
    bb.columns.push("region".into());
    bb.columns.push("separating".into());
    for (row, (region, sep)) in bb.rows.iter_mut().zip(&r.fracture.log) {
        row.push(region.to_string());
        row.push(sep.to_string());
    }
    bb.write_csv(&dir.join(names::BROKEN_BONDS_CSV))?;
    if cut.face.images {
        let fd = dir.join("faces");
        std::fs::create_dir_all(&fd).map_err(|e| Error::io(&fd, e))?;
        for (f, row) in faces.faces.iter().zip(&faces.rows) {
            if let Some(img) = &f.image {
                let mut buf = std::io::Cursor::new(Vec::new());
                img.write_to(&mut buf, image::ImageFormat::Png)
                    .map_err(|e| Error::image(fd.join(&row.sample), e.to_string()))?;
                write_atomic(&fd.join(format!("{}.png", row.sample)), buf.get_ref())?;
            }
        }
    }
    scores_table(&faces.rows).write_csv(&dir.join("scores.csv"))?;
    let mut row = conditions.to_vec();
    row.extend(result_cells(&r, &faces));
    let summary = serde_json::json!({
        "name": name,
        "scenario": sc,
        "time_step_limits": prep.limits,
        "plan": {
            "tool": fx.kind,
            "tool_diameter_m": fx.tool_diameter_m,
            "start_m": fx.kinematics.start_m,
            "phase_deg": fx.kinematics.phase_rad.to_degrees(),
            "omega_rad_s": fx.kinematics.omega_rad_s,
            "feed_m_s": fx.kinematics.feed_m_s,
            "stalk": fx.stalk,
            "blade_z_m": fx.blade_z_m,
            "sweep": fx.sweep,
            "end_time_s": fx.end_time_s,
        },
        "result": r,
        "row": row
            .iter()
            .map(|(k, v)| (k.clone(), serde_json::Value::String(v.clone())))
            .collect::<serde_json::Map<_, _>>(),
    });
    let text = serde_json::to_string_pretty(&summary).map_err(|e| Error::Sim(e.to_string()))?;
    write_atomic(&dir.join(names::SUMMARY_JSON), text.as_bytes())?;
    Ok(CaseOutcome {
        row,
        scores: faces.rows,
        result: r,
        fixture: fx,
    })
}

/// The demo's cut: the small stalk of `fixtures/scenarios/cut_small.toml` (built in, so it
/// runs anywhere) cut by the modular tool; writes the run's outputs into `out_dir` and returns
/// a text with the peaks, the fracture mode and the face's Ra_c. Takes a few seconds.
pub fn demo_cut(out_dir: &Path) -> Result<String> {
    let path = Path::new("cut_small.toml");
    let sc = Scenario::parse(path, DEMO_SCENARIO)?;
    let t = Instant::now();
    let cond = conditions(&sc);
    let o = run_case(
        &sc,
        Path::new("."),
        out_dir,
        "demo_cut",
        &cond,
        CaseOptions {
            threads: sc.simulation.threads,
            section: section::Params::default(),
            progress: None,
        },
    )?;
    let cell = |k: &str| {
        o.row
            .iter()
            .find(|(c, _)| c == k)
            .map(|(_, v)| v.clone())
            .unwrap_or_default()
    };
    Ok(format!(
        "cut of a {} particle stalk by the modular tool (blade edge angle {}°, {} rpm, {} m/s): peak radial {:.2} N, tangential {:.2} N, resultant {:.2} N at {:.2} ms after contact; energy {:.2} mJ; fracture {}; {} floating particles; face Ra_c {} µm ({} faces); {:.1} s",
        o.result.particles,
        cell("blade_angle_deg"),
        cell("rpm"),
        cell("feed_m_s"),
        o.result.peaks.radial_n,
        o.result.peaks.tangential_n,
        o.result.peaks.resultant_n,
        1e3 * o.result.peaks.time_to_peak_s,
        1e3 * o.result.energy_j,
        o.result.fracture.mode.name(),
        o.result.fracture.floating_particles,
        cell("ra_c_um"),
        cell("faces_scored"),
        t.elapsed().as_secs_f64()
    ))
}

/// The small cutting scenario (same text as `fixtures/scenarios/cut_small.toml`).
pub const DEMO_SCENARIO: &str = include_str!("../../../fixtures/scenarios/cut_small.toml");

/// Loads a cutting scenario file (a [`ScenarioFile`] whose scenario has a `[tool]`).
pub fn load(path: &Path) -> Result<ScenarioFile> {
    let sf = ScenarioFile::load(path)?;
    if sf.scenario.tool.is_none() {
        return Err(Error::parse(
            path,
            None,
            "not a cutting scenario: no `[tool]` section",
        ));
    }
    Ok(sf)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn documented_defaults_match_default() {
        let src = include_str!("mod.rs");
        use crate::experiment::scenario::doc_tests::check;
        check(src, "CutConfig", &CutConfig::default(), 6);
        check(src, "FaceConfig", &FaceConfig::default(), 2);
        FaceConfig::default()
            .batch_params(section::Params::default())
            .unwrap();
    }

    /// A particle that left the domain is frozen like a clamped one; it must not count as
    /// clamped (it made a separated stalk look joined and its face unscored).
    #[test]
    fn lost_particles_are_not_clamp_particles() {
        use crate::sim::{ParticleId, Particles};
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

    #[test]
    fn peaks_are_of_the_window_average() {
        let s = |t: f64, fr: f64, ft: f64, c: u32| CutSample {
            time_s: t,
            tool_angle_deg: 0.0,
            tool_x_m: 0.0,
            radial_n: fr,
            tangential_n: ft,
            resultant_n: (fr * fr + ft * ft).sqrt(),
            axial_n: 0.0,
            torque_nm: 0.0,
            power_w: 0.0,
            energy_j: 0.0,
            contacts: c,
            clamp_force_n: [0.0; 3],
            bonds_broken: 0,
            kinetic_energy_j: 0.0,
            separated: false,
        };
        // A one-sample spike of 10 N in a plateau of 3 N: over a 3-sample window the peak is
        // (3 + 3 + 10)/3.
        let v: Vec<CutSample> = (0..10)
            .map(|k| {
                let t = k as f64 * 1e-5;
                let f = if k == 6 {
                    10.0
                } else if k >= 2 {
                    3.0
                } else {
                    0.0
                };
                s(t, f, 0.0, (k >= 2) as u32)
            })
            .collect();
        let p = peaks(&v, 2.5e-5);
        assert!((p.radial_n - 16.0 / 3.0).abs() < 1e-12, "{p:?}");
        assert!((p.time_of_peak_s - 6e-5).abs() < 1e-12);
        assert!((p.time_to_peak_s - 4e-5).abs() < 1e-12);
    }
}
