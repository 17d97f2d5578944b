//! Parallel bonds (Potyondy & Cundall 2004, Int. J. Rock Mech. Min. Sci. 41:1329, eqs. 9–14;
//! EDEM "Bonding" model): a cylinder of radius R_B = λ·min(r₁, r₂) between two spheres that
//! carries normal and shear force and twisting and bending moment, updated incrementally from
//! the relative motion, stress-free at formation, and broken when
//! σ = Fn/A + |Mb|R_B/I ≥ σc or τ = |Fs|/A + |Mt|R_B/J ≥ τc (A = πR_B², I = πR_B⁴/4,
//! J = πR_B⁴/2), or — Yade `CohFrictMat`'s force criterion — when Fn/A ≥ σc or |Fs|/A ≥ τc.
//!
//! Transversely isotropic about the stalk axis +Z: a bond whose axis at formation makes the
//! angle θ with +Z has the class's (transverse) stiffnesses times 1 + (a_k − 1)·cos²θ and its
//! strengths times 1 + (a_s − 1)·cos²θ, a_k and a_s the class's `axial_stiffness_ratio` and
//! `axial_strength_ratio` ([`axial_factor`]); cos²θ is kept per bond (`BondLink::axial_weight`).

use serde::{Deserialize, Serialize};

use super::ids::{BondId, ParticleId};
use super::material::BondParams;
use super::vec3::Vec3;

/// How bond failure is decided.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum BreakCriterion {
    /// Potyondy & Cundall: maximum tensile and shear stress including the moments.
    #[default]
    Stress,
    /// Forces alone (Yade CohFrict): Fn/A ≥ σc or |Fs|/A ≥ τc.
    Force,
}

/// How a bond failed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum BreakMode {
    /// σ reached σc first (relative to its strength).
    Tensile,
    /// τ reached τc first.
    Shear,
}

impl BreakMode {
    /// `tensile` or `shear`.
    pub fn as_str(self) -> &'static str {
        match self {
            BreakMode::Tensile => "tensile",
            BreakMode::Shear => "shear",
        }
    }
}

/// One entry of the broken-bond log.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BrokenBond {
    /// The bond.
    pub bond: BondId,
    /// Its two particles.
    pub particles: [ParticleId; 2],
    /// Simulated time of failure, s.
    pub time_s: f64,
    /// Bond centre at failure, m.
    pub position: Vec3,
    /// Failure mode.
    pub mode: BreakMode,
    /// Normal stress σ at failure, Pa.
    pub sigma_pa: f64,
    /// Shear stress τ at failure, Pa.
    pub tau_pa: f64,
    /// Normal (tensile positive) bond force at failure, N.
    pub normal_force_n: f64,
    /// Elastic energy the bond held when it failed (released by the failure), J.
    pub energy_j: f64,
}

/// The fixed part of a bond (one cache line): its particles, class, radius, direction weight
/// and the dashpot constants derived at formation. Stiffnesses and strengths are looked up by
/// class every step (and scaled by the direction weight), so a calibration can change them
/// without re-forming the bonds.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BondLink {
    /// First particle.
    pub i: u32,
    /// Second particle.
    pub j: u32,
    /// Bond class (0 EL–EL, 1 EL–IP, 2 IP–IP): index into `MaterialTable::bonds`.
    pub class: u32,
    /// Direction weight w = cos²θ = (n₀·ẑ)² of the unit axis n₀ at formation
    /// ([`axial_weight`]): 1 along the stalk axis, 0 across it.
    pub axial_weight: f32,
    /// Bond radius R_B, m.
    pub radius: f64,
    /// 1/R_B, 1/m.
    pub inv_radius: f64,
    /// Dashpot constants (normal N s/m, shear N s/m, twist N m s, bend N m s) at |β| of
    /// critical damping of each bond mode.
    pub damping: [f64; 4],
}

/// The direction weight w = cos²θ = (n·ẑ)² of a bond with unit axis `axis` (θ its angle to
/// the stalk axis +Z), as [`BondLink::axial_weight`] keeps it.
#[inline]
pub fn axial_weight(axis: Vec3) -> f32 {
    (axis.z * axis.z).min(1.0) as f32
}

/// The direction factor f(w) = 1 + (ratio − 1)·w of a bond with direction weight `w` = cos²θ
/// for the class's axial ÷ transverse `ratio`: `ratio` along the stalk axis (w = 1), exactly 1
/// across it (w = 0) and, for `ratio` = 1, exactly 1 at any angle (the cos² interpolation of
/// transversely isotropic bonds; `docs/dem.md`).
#[inline(always)]
pub fn axial_factor(ratio: f64, w: f32) -> f64 {
    1.0 + (ratio - 1.0) * w as f64
}

/// The rate factor g = 1 + C·ln(ε̇/ε̇₀) of both strengths of a bond whose ends move apart at
/// |v_rel| = √`vrel2` over its length `dist` (ε̇ = |v_rel|/L), for ε̇ above ε̇₀ =
/// `rate_reference_per_s`; 1 below (C = `rate_strength_coeff`; the Johnson–Cook form).
#[inline(always)]
pub fn rate_factor(p: &BondParams, vrel2: f64, dist: f64) -> f64 {
    let x = vrel2.sqrt() / dist / p.rate_reference_per_s;
    if x > 1.0 {
        1.0 + p.rate_strength_coeff * x.ln()
    } else {
        1.0
    }
}

/// The strength limits (σc·A, τc·A) `lim` of a bond of class `p` times its [`rate_factor`];
/// unchanged (the same bits) for a rate-independent class (C = 0). `vrel2` is called only
/// then, so the rate-independent update pays nothing for it.
#[inline(always)]
fn rated_limits(
    p: &BondParams,
    vrel2: impl FnOnce() -> f64,
    dist: f64,
    lim: (f64, f64),
) -> (f64, f64) {
    if p.rate_strength_coeff == 0.0 {
        return lim;
    }
    let g = rate_factor(p, vrel2(), dist);
    (lim.0 * g, lim.1 * g)
}

/// The lever arms (aᵢ, aⱼ) from two centres to the contact point midway in the gap of a bond of
/// length `dist` between radii `r`: c = xᵢ + aᵢ·n = xⱼ − aⱼ·n.
#[inline(always)]
fn contact_arms(dist: f64, r: [f64; 2]) -> (f64, f64) {
    let gap_half = 0.5 * (dist - r[0] - r[1]);
    (r[0] + gap_half, r[1] + gap_half)
}

/// Velocity of j's material relative to i's at the contact point: vⱼ − vᵢ − (aⱼωⱼ + aᵢωᵢ) × n.
#[inline(always)]
fn rel_velocity(v: [Vec3; 2], w: [Vec3; 2], (ai, aj): (f64, f64), n: Vec3) -> Vec3 {
    v[1] - v[0] - (w[1] * aj + w[0] * ai).cross(n)
}

/// Stiffnesses of one bond of radius `radius` and direction weight `w` (see [`axial_weight`]):
/// (k̄n·A, k̄s·A, k̄s·J, k̄n·I)·f in N/m and N m/rad, f the stiffness [`axial_factor`]; the last
/// two are 0 for a force-only bond (`BondParams::moments` false), which then never carries a
/// moment.
#[inline(always)]
pub fn bond_stiffness(radius: f64, w: f32, p: &BondParams) -> (f64, f64, f64, f64) {
    let (a, ib, jb) = bond_section(radius);
    let m = if p.moments { 1.0 } else { 0.0 };
    let f = axial_factor(p.axial_stiffness_ratio, w);
    let (kn, ks) = (p.normal_stiffness_n_m3 * f, p.shear_stiffness_n_m3 * f);
    (kn * a, ks * a, m * ks * jb, m * kn * ib)
}

impl BondLink {
    #[allow(clippy::too_many_arguments)]
    /// A bond of radius `radius` and direction weight `axial_weight` ([`axial_weight`] of its
    /// axis) with parameters `p`, between bodies of masses `m` and inertias `inertia`, with
    /// dashpots at the fraction `-beta` of critical damping of its stiffnesses.
    pub fn new(
        i: u32,
        j: u32,
        class: u32,
        radius: f64,
        axial_weight: f32,
        p: &BondParams,
        m: [f64; 2],
        inertia: [f64; 2],
        beta: f64,
    ) -> BondLink {
        let (kn_a, ks_a, ks_j, kn_i) = bond_stiffness(radius, axial_weight, p);
        let m_star = m[0] * m[1] / (m[0] + m[1]);
        let i_star = inertia[0] * inertia[1] / (inertia[0] + inertia[1]);
        let c = -2.0 * beta;
        BondLink {
            i,
            j,
            class,
            axial_weight,
            radius,
            inv_radius: 1.0 / radius,
            damping: [
                c * (kn_a * m_star).sqrt(),
                c * (ks_a * m_star).sqrt(),
                c * (ks_j * i_star).sqrt(),
                c * (kn_i * i_star).sqrt(),
            ],
        }
    }
}

/// The evolving part of a bond (compact, one cache line and a half).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BondState {
    /// Normal force, tension positive, N.
    pub normal_force: f64,
    /// Twisting moment on particle i about the bond axis, N m.
    pub twist_moment: f64,
    /// Shear force acting on particle i, N.
    pub shear_force: Vec3,
    /// Bending moment on particle i, N m.
    pub bend_moment: Vec3,
    /// Bond axis (unit, i → j) at the last update.
    pub axis: Vec3,
    /// Still carrying load.
    pub intact: bool,
}

/// All bonds; broken bonds stay in place (`intact = false`) so ids are stable. Index `k` of
/// both is [`BondId`]`(k)`.
#[derive(Debug, Clone, Default)]
pub struct Bonds {
    /// Particles, class and radius of each bond.
    pub links: Vec<BondLink>,
    /// Forces, moments and status of each bond.
    pub state: BondStates,
}

impl Bonds {
    /// Number of bonds, broken or not.
    pub fn len(&self) -> usize {
        self.links.len()
    }
    /// True when there are no bonds.
    pub fn is_empty(&self) -> bool {
        self.links.is_empty()
    }
    /// Number of intact bonds.
    pub fn intact_count(&self) -> usize {
        self.state.iter().filter(|b| b.intact).count()
    }
    /// Adds a stress-free bond `link` with current axis `axis`.
    pub fn push(&mut self, link: BondLink, axis: Vec3) -> BondId {
        let id = BondId(self.links.len() as u32);
        self.links.push(link);
        self.state.push(BondState {
            normal_force: 0.0,
            twist_moment: 0.0,
            shear_force: Vec3::ZERO,
            bend_moment: Vec3::ZERO,
            axis,
            intact: true,
        });
        id
    }
}

/// The state of [`BATCH`] consecutive bonds, one array per scalar: the layout the update
/// kernel works in, so that it reads and writes the state in place, across bonds in SIMD
/// lanes, with no gather or scatter. Lanes past the last bond are zero and not intact.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct StateBlock {
    normal: Lanes,
    twist: Lanes,
    shear: [Lanes; 3],
    bend: [Lanes; 3],
    axis: [Lanes; 3],
    intact: [bool; BATCH],
}

impl StateBlock {
    fn zero() -> StateBlock {
        let z = [0.0; BATCH];
        StateBlock {
            normal: z,
            twist: z,
            shear: [z; 3],
            bend: [z; 3],
            axis: [z; 3],
            intact: [false; BATCH],
        }
    }

    fn get(&self, k: usize) -> BondState {
        BondState {
            normal_force: self.normal[k],
            twist_moment: self.twist[k],
            shear_force: get(&self.shear, k),
            bend_moment: get(&self.bend, k),
            axis: get(&self.axis, k),
            intact: self.intact[k],
        }
    }

    /// Lane `k`'s forces, moments and axis from `from` (not its status).
    fn copy_lane(&mut self, from: &StateBlock, k: usize) {
        self.normal[k] = from.normal[k];
        self.twist[k] = from.twist[k];
        for c in 0..3 {
            self.shear[c][k] = from.shear[c][k];
            self.bend[c][k] = from.bend[c][k];
            self.axis[c][k] = from.axis[c][k];
        }
    }

    /// [`StateBlock::copy_lane`] for lanes `0..m`.
    fn copy_lanes(&mut self, from: &StateBlock, m: usize) {
        self.normal[..m].copy_from_slice(&from.normal[..m]);
        self.twist[..m].copy_from_slice(&from.twist[..m]);
        for c in 0..3 {
            self.shear[c][..m].copy_from_slice(&from.shear[c][..m]);
            self.bend[c][..m].copy_from_slice(&from.bend[c][..m]);
            self.axis[c][..m].copy_from_slice(&from.axis[c][..m]);
        }
    }

    fn set(&mut self, k: usize, s: &BondState) {
        self.normal[k] = s.normal_force;
        self.twist[k] = s.twist_moment;
        put(&mut self.shear, k, s.shear_force);
        put(&mut self.bend, k, s.bend_moment);
        put(&mut self.axis, k, s.axis);
        self.intact[k] = s.intact;
    }
}

/// The evolving state of every bond, kept in blocks of [`BATCH`] bonds as a structure of
/// arrays ([`StateBlock`]); [`BondStates::get`] reads one bond's as a [`BondState`].
#[derive(Debug, Clone, Default, PartialEq)]
pub struct BondStates {
    blocks: Vec<StateBlock>,
    len: usize,
}

impl BondStates {
    /// Number of bonds.
    pub fn len(&self) -> usize {
        self.len
    }
    /// True when there are none.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }
    /// Bond `k`'s state. Panics when `k` is out of range.
    pub fn get(&self, k: usize) -> BondState {
        assert!(k < self.len, "bond {k} of {}", self.len);
        self.blocks[k / BATCH].get(k % BATCH)
    }
    /// Replaces bond `k`'s state. Panics when `k` is out of range.
    pub fn set(&mut self, k: usize, s: &BondState) {
        assert!(k < self.len, "bond {k} of {}", self.len);
        self.blocks[k / BATCH].set(k % BATCH, s)
    }
    /// Whether bond `k` still carries load.
    pub fn intact(&self, k: usize) -> bool {
        assert!(k < self.len, "bond {k} of {}", self.len);
        self.blocks[k / BATCH].intact[k % BATCH]
    }
    /// Marks bond `k` broken (it then carries nothing).
    pub fn break_bond(&mut self, k: usize) {
        assert!(k < self.len, "bond {k} of {}", self.len);
        self.blocks[k / BATCH].intact[k % BATCH] = false;
    }
    /// Every bond's state, in order.
    pub fn iter(&self) -> impl Iterator<Item = BondState> + '_ {
        (0..self.len).map(|k| self.blocks[k / BATCH].get(k % BATCH))
    }
    /// Appends a bond with state `s`.
    pub fn push(&mut self, s: BondState) {
        if self.len.is_multiple_of(BATCH) {
            self.blocks.push(StateBlock::zero());
        }
        self.len += 1;
        self.set(self.len - 1, &s);
    }
    /// The blocks, for the update ([`update_bonds`]): bond `k` is lane `k % BATCH` of block
    /// `k / BATCH`.
    pub(crate) fn blocks_mut(&mut self) -> &mut [StateBlock] {
        &mut self.blocks
    }
}

/// Section properties of a bond of radius `r`: (A, I, J).
#[inline(always)]
pub fn bond_section(r: f64) -> (f64, f64, f64) {
    let r2 = r * r;
    let a = std::f64::consts::PI * r2;
    let i = a * r2 / 4.0;
    (a, i, 2.0 * i)
}

/// The two particles' kinematic state as a bond sees it.
#[derive(Debug, Clone, Copy)]
pub struct BondEnds {
    /// Centres, m.
    pub x: [Vec3; 2],
    /// Velocities, m/s.
    pub v: [Vec3; 2],
    /// Angular velocities, rad/s.
    pub w: [Vec3; 2],
    /// Radii, m.
    pub r: [f64; 2],
}

/// What one bond does this step.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct BondOutput {
    /// Force on i (j gets the opposite), N.
    pub force: Vec3,
    /// Torque on i, N m.
    pub torque_i: Vec3,
    /// Torque on j, N m.
    pub torque_j: Vec3,
    /// Set when the bond failed this step (then the forces are zero).
    pub broke: Option<(BreakMode, f64, f64)>,
    /// Bond centre at failure (zero while intact), m.
    pub centre: Vec3,
}

/// Updates one bond by one step and decides failure (Potyondy & Cundall 2004, eqs. 9–14).
/// With `viscous` the bond's dashpots act (they do not count towards failure).
#[inline(always)]
pub fn bond_update(
    e: &BondEnds,
    l: &BondLink,
    p: &BondParams,
    criterion: BreakCriterion,
    viscous: bool,
    dt: f64,
    s: &mut BondState,
) -> BondOutput {
    let d = e.x[1] - e.x[0];
    let dist = d.norm();
    if !has_axis(dist) {
        return BondOutput::default();
    }
    let g = advance(d, dist, 1.0 / dist, e.v, e.w, e.r, l, p, dt, s);
    let (fs, mb) = (s.shear_force.norm(), s.bend_moment.norm());
    finish(e.x[0], &g, fs, mb, l, p, criterion, viscous, s)
}

/// Whether a bond of axis length `dist` has an axis. Coincident centres have none: the bond
/// carries nothing rather than NaN; the finiteness check and the geometry validation catch how
/// this came about.
#[inline(always)]
fn has_axis(dist: f64) -> bool {
    !(dist.is_nan() || dist <= 0.0)
}

/// What the middle of the update leaves for the failure check and the forces.
#[derive(Debug, Clone, Copy, Default)]
struct Kin {
    n: Vec3,
    dist: f64,
    vrel2: f64,
    vn: f64,
    vt: Vec3,
    wn: f64,
    wb: Vec3,
    ai: f64,
    aj: f64,
}

/// The middle of [`bond_update`]: the frame rotation of the stored shear force and bending
/// moment, the relative motion at the contact point and the increments, for the axis `d` of
/// length `dist` (`inv` = 1/`dist`) between ends moving with velocities `v` and spins `w`.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn advance(
    d: Vec3,
    dist: f64,
    inv: f64,
    v: [Vec3; 2],
    w: [Vec3; 2],
    r: [f64; 2],
    l: &BondLink,
    p: &BondParams,
    dt: f64,
    s: &mut BondState,
) -> Kin {
    let n = d * inv;
    // Carry the stored shear force and bending moment with the bond frame: rotate them by
    // the tilt of the axis plus the mean spin about it (first order, Yade ScGeom::rotate),
    // then drop any component along the new axis.
    let theta = s.axis.cross(n) + n * (0.5 * (w[0] + w[1]).dot(n) * dt);
    let rot = |v: Vec3| -> Vec3 {
        let u = v + theta.cross(v);
        u - n * u.dot(n)
    };
    s.shear_force = rot(s.shear_force);
    s.bend_moment = rot(s.bend_moment);
    s.axis = n;

    let (ai, aj) = contact_arms(dist, r);
    let v_rel = rel_velocity(v, w, (ai, aj), n);
    let vn = v_rel.dot(n);
    let vt = v_rel - n * vn;
    let w_rel = w[1] - w[0];
    let wn = w_rel.dot(n);
    let wb = w_rel - n * wn;

    let (kn_a, ks_a, ks_j, kn_i) = bond_stiffness(l.radius, l.axial_weight, p);
    s.normal_force += kn_a * vn * dt;
    s.shear_force += vt * (ks_a * dt);
    s.twist_moment += ks_j * wn * dt;
    s.bend_moment += wb * (kn_i * dt);
    Kin {
        n,
        dist,
        vrel2: v_rel.dot(v_rel),
        vn,
        vt,
        wn,
        wb,
        ai,
        aj,
    }
}

/// The end of [`bond_update`]: failure against the strengths (with `fs` = |Fs| and `mb` =
/// |Mb| of the updated state), else the force and the torques; `x0` is particle i's centre.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn finish(
    x0: Vec3,
    g: &Kin,
    fs: f64,
    mb: f64,
    l: &BondLink,
    p: &BondParams,
    criterion: BreakCriterion,
    viscous: bool,
    s: &mut BondState,
) -> BondOutput {
    // σ·A = Fn + |Mb|·R·A/I = Fn + 4|Mb|/R and τ·A = |Fs| + 2|Mt|/R, compared with σc·A, τc·A.
    let area = std::f64::consts::PI * l.radius * l.radius;
    let (sig_a, tau_a) = match criterion {
        BreakCriterion::Stress => (
            s.normal_force + 4.0 * mb * l.inv_radius,
            fs + 2.0 * s.twist_moment.abs() * l.inv_radius,
        ),
        BreakCriterion::Force => (s.normal_force, fs),
    };
    let f = axial_factor(p.axial_strength_ratio, l.axial_weight);
    let (lim_n, lim_s) = rated_limits(
        p,
        || g.vrel2,
        g.dist,
        (
            p.normal_strength_pa * f * area,
            p.shear_strength_pa * f * area,
        ),
    );
    if sig_a >= lim_n || tau_a >= lim_s {
        let mode = if sig_a / lim_n >= tau_a / lim_s {
            BreakMode::Tensile
        } else {
            BreakMode::Shear
        };
        s.intact = false;
        return BondOutput {
            broke: Some((mode, sig_a / area, tau_a / area)),
            centre: x0 + g.n * g.ai,
            ..BondOutput::default()
        };
    }

    let n = g.n;
    let mut force = n * s.normal_force + s.shear_force;
    let mut moment = n * s.twist_moment + s.bend_moment;
    if viscous {
        let [cn, cs, ct, cb] = l.damping;
        force += n * (cn * g.vn) + g.vt * cs;
        moment += n * (ct * g.wn) + g.wb * cb;
    }
    // Torques of the force at c: (c − xᵢ) × F = aᵢ n × F, (c − xⱼ) × (−F) = aⱼ n × F.
    let nf = n.cross(force);
    BondOutput {
        force,
        torque_i: nf * g.ai + moment,
        torque_j: nf * g.aj - moment,
        broke: None,
        centre: Vec3::ZERO,
    }
}

/// The particle arrays a bond stage reads.
#[derive(Debug, Clone, Copy)]
pub struct BondParticles<'a> {
    /// Centres, m.
    pub pos: &'a [Vec3],
    /// Velocities, m/s.
    pub vel: &'a [Vec3],
    /// Angular velocities, rad/s.
    pub omega: &'a [Vec3],
    /// Radii, m.
    pub radius: &'a [f64],
}

/// Bonds per batch of [`update_bonds`] and per [`StateBlock`]: the batch's scratch (~12 kB)
/// and the block (~3 kB) stay in L1.
pub(crate) const BATCH: usize = 32;

type Lanes = [f64; BATCH];

/// One batch of bonds' particle data, constants and outputs as a structure of arrays, one
/// array per scalar, so that the update's arithmetic runs across bonds in SIMD lanes (2
/// doubles a register with SSE2, 4 with AVX), next to the bonds' [`StateBlock`], which the
/// kernel updates in place.
struct Batch {
    /// Axis vector xⱼ − xᵢ.
    d: [Lanes; 3],
    v0: [Lanes; 3],
    v1: [Lanes; 3],
    w0: [Lanes; 3],
    w1: [Lanes; 3],
    r0: Lanes,
    r1: Lanes,
    radius: Lanes,
    inv_radius: Lanes,
    weight: Lanes,
    kn: Lanes,
    ks: Lanes,
    k_ratio: Lanes,
    moments: Lanes,
    sc: Lanes,
    tc: Lanes,
    s_ratio: Lanes,
    damping: [Lanes; 4],
    dist: Lanes,
    ai: Lanes,
    sig: Lanes,
    tau: Lanes,
    lim_n: Lanes,
    lim_s: Lanes,
    force: [Lanes; 3],
    ti: [Lanes; 3],
    tj: [Lanes; 3],
    /// The updated state of every lane.
    next: StateBlock,
}

impl Batch {
    fn new() -> Box<Batch> {
        let z = [0.0; BATCH];
        let z3 = [z; 3];
        Box::new(Batch {
            d: z3,
            v0: z3,
            v1: z3,
            w0: z3,
            w1: z3,
            r0: z,
            r1: z,
            radius: z,
            inv_radius: z,
            weight: z,
            kn: z,
            ks: z,
            k_ratio: z,
            moments: z,
            sc: z,
            tc: z,
            s_ratio: z,
            damping: [z; 4],
            dist: z,
            ai: z,
            sig: z,
            tau: z,
            lim_n: z,
            lim_s: z,
            force: z3,
            ti: z3,
            tj: z3,
            next: StateBlock::zero(),
        })
    }
}

#[inline(always)]
fn get(a: &[Lanes; 3], k: usize) -> Vec3 {
    Vec3::new(a[0][k], a[1][k], a[2][k])
}

#[inline(always)]
fn put(a: &mut [Lanes; 3], k: usize, v: Vec3) {
    a[0][k] = v.x;
    a[1][k] = v.y;
    a[2][k] = v.z;
}

/// [`advance`] and [`finish`] for every lane of `b` and its bonds' state `s`, operation for
/// operation (so bitwise equal), without the branches: every lane is computed, the updated
/// state goes to `b.next` (the caller keeps it for the live lanes: intact, with an axis), and
/// the caller decides failure from `sig`, `tau`, `lim_n`, `lim_s`. No fused multiply-adds
/// (none are enabled), so every instruction set gives the same bits.
#[inline(always)]
fn kernel<const STRESS: bool, const VISCOUS: bool>(b: &mut Batch, s: &StateBlock, dt: f64) {
    use std::f64::consts::PI;
    for k in 0..BATCH {
        let d = get(&b.d, k);
        let dist = d.norm();
        let n = d * (1.0 / dist);
        let (w0, w1) = (get(&b.w0, k), get(&b.w1, k));
        let theta = get(&s.axis, k).cross(n) + n * (0.5 * (w0 + w1).dot(n) * dt);
        let rot = |v: Vec3| -> Vec3 {
            let u = v + theta.cross(v);
            u - n * u.dot(n)
        };
        let mut shear = rot(get(&s.shear, k));
        let mut bend = rot(get(&s.bend, k));
        let (ai, aj) = contact_arms(dist, [b.r0[k], b.r1[k]]);
        let v_rel = rel_velocity([get(&b.v0, k), get(&b.v1, k)], [w0, w1], (ai, aj), n);
        let vn = v_rel.dot(n);
        let vt = v_rel - n * vn;
        let w_rel = w1 - w0;
        let wn = w_rel.dot(n);
        let wb = w_rel - n * wn;
        // bond_stiffness and bond_section.
        let r = b.radius[k];
        let r2 = r * r;
        let a = PI * r2;
        let ib = a * r2 / 4.0;
        let jb = 2.0 * ib;
        let m = b.moments[k];
        let f = 1.0 + (b.k_ratio[k] - 1.0) * b.weight[k];
        let (kn, ks) = (b.kn[k] * f, b.ks[k] * f);
        let (kn_a, ks_a, ks_j, kn_i) = (kn * a, ks * a, m * ks * jb, m * kn * ib);
        let normal = s.normal[k] + kn_a * vn * dt;
        shear += vt * (ks_a * dt);
        let twist = s.twist[k] + ks_j * wn * dt;
        bend += wb * (kn_i * dt);
        // finish.
        let (fs, mb) = (shear.norm(), bend.norm());
        let area = PI * r * r;
        let (sig, tau) = if STRESS {
            (
                normal + 4.0 * mb * b.inv_radius[k],
                fs + 2.0 * twist.abs() * b.inv_radius[k],
            )
        } else {
            (normal, fs)
        };
        let fst = 1.0 + (b.s_ratio[k] - 1.0) * b.weight[k];
        let mut force = n * normal + shear;
        let mut moment = n * twist + bend;
        if VISCOUS {
            let (cn, cs, ct, cb) = (
                b.damping[0][k],
                b.damping[1][k],
                b.damping[2][k],
                b.damping[3][k],
            );
            force += n * (cn * vn) + vt * cs;
            moment += n * (ct * wn) + wb * cb;
        }
        let nf = n.cross(force);
        b.dist[k] = dist;
        b.ai[k] = ai;
        b.sig[k] = sig;
        b.tau[k] = tau;
        b.lim_n[k] = b.sc[k] * fst * area;
        b.lim_s[k] = b.tc[k] * fst * area;
        let next = &mut b.next;
        next.normal[k] = normal;
        next.twist[k] = twist;
        put(&mut next.axis, k, n);
        put(&mut next.shear, k, shear);
        put(&mut next.bend, k, bend);
        put(&mut b.force, k, force);
        put(&mut b.ti, k, nf * ai + moment);
        put(&mut b.tj, k, nf * aj - moment);
    }
}

#[inline(always)]
fn kernel_dispatch(
    b: &mut Batch,
    s: &StateBlock,
    dt: f64,
    criterion: BreakCriterion,
    viscous: bool,
) {
    match (criterion, viscous) {
        (BreakCriterion::Stress, true) => kernel::<true, true>(b, s, dt),
        (BreakCriterion::Stress, false) => kernel::<true, false>(b, s, dt),
        (BreakCriterion::Force, true) => kernel::<false, true>(b, s, dt),
        (BreakCriterion::Force, false) => kernel::<false, false>(b, s, dt),
    }
}

/// The kernel compiled for AVX (4 doubles a register); the same operations as the portable
/// build, so the same bits.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx")]
unsafe fn kernel_avx(
    b: &mut Batch,
    s: &StateBlock,
    dt: f64,
    criterion: BreakCriterion,
    viscous: bool,
) {
    kernel_dispatch(b, s, dt, criterion, viscous)
}

/// Which build of the kernel [`update_bonds`] runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Isa {
    /// The portable build (SSE2 on x86-64).
    Portable,
    /// AVX, when the CPU has it.
    #[cfg(target_arch = "x86_64")]
    Avx,
}

impl Isa {
    fn detect() -> Isa {
        #[cfg(target_arch = "x86_64")]
        if std::arch::is_x86_feature_detected!("avx") {
            return Isa::Avx;
        }
        Isa::Portable
    }

    fn run(self, b: &mut Batch, s: &StateBlock, dt: f64, criterion: BreakCriterion, viscous: bool) {
        match self {
            Isa::Portable => kernel_dispatch(b, s, dt, criterion, viscous),
            // SAFETY: `Avx` is only chosen when the CPU has AVX (`detect`).
            #[cfg(target_arch = "x86_64")]
            Isa::Avx => unsafe { kernel_avx(b, s, dt, criterion, viscous) },
        }
    }
}

/// [`bond_update`] for every bond of `links` and its state in `states` (bond `k` is lane
/// `k % BATCH` of block `k / BATCH`), calling `emit(k, out, broken)` once per bond in
/// ascending `k`; `broken` is the bond's state after the update when it failed this step (a
/// broken bond gets the zero output).
///
/// The same operations as [`bond_update`], so results are bitwise equal (the test below holds
/// it to that), but over batches of bonds laid out as a structure of arrays: the bonds'
/// particle data are gathered into the batch, the update runs across bonds in SIMD lanes on
/// the state in place (AVX when the CPU has it, detected at run time; the portable build
/// otherwise — the same bits either way, as neither fuses multiply-adds), and the outputs are
/// read back.
#[allow(clippy::too_many_arguments)]
#[inline]
pub(crate) fn update_bonds<F: FnMut(usize, &BondOutput, Option<&BondState>)>(
    p: BondParticles<'_>,
    links: &[BondLink],
    states: &mut [StateBlock],
    params: &[BondParams],
    criterion: BreakCriterion,
    viscous: bool,
    dt: f64,
    emit: F,
) {
    update_bonds_with(
        Isa::detect(),
        p,
        links,
        states,
        params,
        criterion,
        viscous,
        dt,
        emit,
    )
}

#[allow(clippy::too_many_arguments)]
#[inline]
fn update_bonds_with<F: FnMut(usize, &BondOutput, Option<&BondState>)>(
    isa: Isa,
    p: BondParticles<'_>,
    links: &[BondLink],
    states: &mut [StateBlock],
    params: &[BondParams],
    criterion: BreakCriterion,
    viscous: bool,
    dt: f64,
    mut emit: F,
) {
    assert_eq!(
        states.len(),
        links.len().div_ceil(BATCH),
        "one state block per {BATCH} bonds"
    );
    // A rate-dependent class needs the rate factor's |v_rel|² (below); without one the limits
    // are the kernel's.
    let rated = params.iter().any(|c| c.rate_strength_coeff != 0.0);
    let mut b = Batch::new();
    for (bi, blk) in states.iter_mut().enumerate() {
        let start = bi * BATCH;
        let m = BATCH.min(links.len() - start);
        let ls = &links[start..start + m];
        // 1. Gather (lanes past `m` keep stale values; they are computed and ignored, and
        // their state, never intact, is kept).
        for (k, l) in ls.iter().enumerate() {
            let (i, j) = (l.i as usize, l.j as usize);
            let c = &params[l.class as usize];
            put(&mut b.d, k, p.pos[j] - p.pos[i]);
            put(&mut b.v0, k, p.vel[i]);
            put(&mut b.v1, k, p.vel[j]);
            put(&mut b.w0, k, p.omega[i]);
            put(&mut b.w1, k, p.omega[j]);
            b.r0[k] = p.radius[i];
            b.r1[k] = p.radius[j];
            b.radius[k] = l.radius;
            b.inv_radius[k] = l.inv_radius;
            b.weight[k] = l.axial_weight as f64;
            b.kn[k] = c.normal_stiffness_n_m3;
            b.ks[k] = c.shear_stiffness_n_m3;
            b.k_ratio[k] = c.axial_stiffness_ratio;
            b.moments[k] = if c.moments { 1.0 } else { 0.0 };
            b.sc[k] = c.normal_strength_pa;
            b.tc[k] = c.shear_strength_pa;
            b.s_ratio[k] = c.axial_strength_ratio;
            if viscous {
                for q in 0..4 {
                    b.damping[q][k] = l.damping[q];
                }
            }
        }
        // 2. The update, across bonds, into `b.next`; kept for the live lanes (all of them,
        // but for a bond broken before or one without an axis). Plain copies: a masked store
        // is slow on some CPUs (microcoded on AMD Zen).
        isa.run(&mut b, blk, dt, criterion, viscous);
        let live = |blk: &StateBlock, k: usize| blk.intact[k] && has_axis(b.dist[k]);
        if (0..m).all(|k| live(blk, k)) {
            // (the common case)
            blk.copy_lanes(&b.next, m);
        } else {
            for k in 0..m {
                if live(blk, k) {
                    blk.copy_lane(&b.next, k);
                }
            }
        }
        // 3. Failure and the outputs of the live bonds.
        for k in 0..m {
            if !live(blk, k) {
                emit(start + k, &BondOutput::default(), None);
                continue;
            }
            let (sig_a, tau_a) = (b.sig[k], b.tau[k]);
            let (lim_n, lim_s) = if rated {
                // The rate factor's |v_rel|² from the batch's lanes, the kernel's operations
                // (so the single update's bits), only for a rate-dependent class: the kernel
                // itself stays as it is for every run.
                let dist = b.dist[k];
                let vrel2 = || {
                    let n = get(&blk.axis, k);
                    let arms = contact_arms(dist, [b.r0[k], b.r1[k]]);
                    let v = [get(&b.v0, k), get(&b.v1, k)];
                    let w = [get(&b.w0, k), get(&b.w1, k)];
                    let v_rel = rel_velocity(v, w, arms, n);
                    v_rel.dot(v_rel)
                };
                rated_limits(
                    &params[ls[k].class as usize],
                    vrel2,
                    dist,
                    (b.lim_n[k], b.lim_s[k]),
                )
            } else {
                (b.lim_n[k], b.lim_s[k])
            };
            if sig_a >= lim_n || tau_a >= lim_s {
                let l = &ls[k];
                let area = std::f64::consts::PI * l.radius * l.radius;
                let mode = if sig_a / lim_n >= tau_a / lim_s {
                    BreakMode::Tensile
                } else {
                    BreakMode::Shear
                };
                blk.intact[k] = false;
                let out = BondOutput {
                    broke: Some((mode, sig_a / area, tau_a / area)),
                    centre: p.pos[l.i as usize] + get(&blk.axis, k) * b.ai[k],
                    ..BondOutput::default()
                };
                emit(start + k, &out, Some(&blk.get(k)));
            } else {
                let out = BondOutput {
                    force: get(&b.force, k),
                    torque_i: get(&b.ti, k),
                    torque_j: get(&b.tj, k),
                    broke: None,
                    centre: Vec3::ZERO,
                };
                emit(start + k, &out, None);
            }
        }
    }
}

/// Elastic energy stored in an intact bond of radius `radius` and direction weight `w`, J.
pub fn bond_energy(
    radius: f64,
    w: f32,
    p: &BondParams,
    fn_: f64,
    fs: Vec3,
    mt: f64,
    mb: Vec3,
) -> f64 {
    let (a, i_b, j_b) = bond_section(radius);
    let f = axial_factor(p.axial_stiffness_ratio, w);
    let (kn, ks) = (p.normal_stiffness_n_m3 * f, p.shear_stiffness_n_m3 * f);
    fn_ * fn_ / (2.0 * kn * a)
        + fs.norm2() / (2.0 * ks * a)
        + mt * mt / (2.0 * ks * j_b)
        + mb.norm2() / (2.0 * kn * i_b)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A small deterministic generator for the equivalence test.
    fn lcg(state: &mut u64) -> f64 {
        *state = state
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((*state >> 11) as f64) / ((1u64 << 53) as f64) - 0.5
    }

    #[test]
    fn batched_bonds_equal_the_single_bond_update_bit_for_bit() {
        // 300 bonds (several batches and a partial one) over a jiggling chain of spheres, 40
        // steps, both criteria, with and without dashpots; weak bonds so that some break, one
        // pair of coincident centres and one NaN position; the chain zigzags in z, so the bonds
        // lie at several angles to the stalk axis, and class 1 is direction-dependent (the
        // strength and stiffness factors apply). Reference: bond_update per bond.
        let mut seed = 7u64;
        let n = 120;
        let r = 2.5e-4;
        let mut pos: Vec<Vec3> = (0..n)
            .map(|i| {
                Vec3::new(
                    i as f64 * 4.8e-4,
                    (i % 3) as f64 * 1e-4,
                    (i % 4) as f64 * 1.2e-4,
                )
            })
            .collect();
        pos[50] = pos[49];
        pos[90] = Vec3::new(f64::NAN, 0.0, 0.0);
        let radius = vec![r; n];
        let mut params = vec![BondParams::default(); 2];
        params[1].normal_strength_pa *= 1e-3;
        params[1].shear_strength_pa *= 1e-3;
        params[1].axial_strength_ratio = 2.5;
        params[1].axial_stiffness_ratio = 1.7;
        params[1].rate_strength_coeff = 0.3;
        params[1].rate_reference_per_s = 1e-3;
        let axis0 = |i: u32, j: u32, pos: &[Vec3]| {
            let d = pos[j as usize] - pos[i as usize];
            let nn = d.norm();
            if nn > 0.0 {
                d * (1.0 / nn)
            } else {
                Vec3::new(1.0, 0.0, 0.0)
            }
        };
        for criterion in [BreakCriterion::Stress, BreakCriterion::Force] {
            for viscous in [false, true] {
                let mut links = Vec::new();
                for k in 0..300u32 {
                    let i = k % (n as u32 - 3);
                    let j = i + 1 + k % 3;
                    links.push(BondLink::new(
                        i,
                        j,
                        k % 2,
                        r * 0.8,
                        axial_weight(axis0(i, j, &pos)),
                        &params[(k % 2) as usize],
                        [1e-7; 2],
                        [1e-15; 2],
                        -0.1,
                    ));
                }
                // The reference's state, one `BondState` a bond.
                let mut a = Bonds::default();
                for l in &links {
                    a.push(*l, axis0(l.i, l.j, &pos));
                }
                let mut ref_state: Vec<BondState> = a.state.iter().collect();
                // One copy of the bonds per build of the kernel (portable, and AVX where
                // the CPU has it): each must match the reference bit for bit.
                let mut isas = vec![Isa::Portable];
                if Isa::detect() != Isa::Portable {
                    isas.push(Isa::detect());
                }
                let mut bs = vec![a.state.clone(); isas.len()];
                let mut broke = 0;
                for _ in 0..40 {
                    let vel: Vec<Vec3> = (0..n)
                        .map(|_| Vec3::new(lcg(&mut seed), lcg(&mut seed), lcg(&mut seed)) * 0.5)
                        .collect();
                    let omega: Vec<Vec3> = (0..n)
                        .map(|_| Vec3::new(lcg(&mut seed), lcg(&mut seed), lcg(&mut seed)) * 2e3)
                        .collect();
                    let mut want = Vec::new();
                    for (l, s) in links.iter().zip(ref_state.iter_mut()) {
                        if !s.intact {
                            want.push(BondOutput::default());
                            continue;
                        }
                        let (i, j) = (l.i as usize, l.j as usize);
                        let e = BondEnds {
                            x: [pos[i], pos[j]],
                            v: [vel[i], vel[j]],
                            w: [omega[i], omega[j]],
                            r: [radius[i], radius[j]],
                        };
                        want.push(bond_update(
                            &e,
                            l,
                            &params[l.class as usize],
                            criterion,
                            viscous,
                            1e-6,
                            s,
                        ));
                    }
                    broke += want.iter().filter(|o| o.broke.is_some()).count();
                    for (isa, b) in isas.iter().zip(bs.iter_mut()) {
                        let mut got = Vec::new();
                        let bp = BondParticles {
                            pos: &pos,
                            vel: &vel,
                            omega: &omega,
                            radius: &radius,
                        };
                        update_bonds_with(
                            *isa,
                            bp,
                            &links,
                            b.blocks_mut(),
                            &params,
                            criterion,
                            viscous,
                            1e-6,
                            |k, o, st| {
                                assert_eq!(k, got.len());
                                assert_eq!(st.is_some(), o.broke.is_some(), "bond {k}");
                                if let Some(st) = st {
                                    assert_eq!(*st, ref_state[k], "bond {k}'s state at failure");
                                }
                                got.push(*o);
                            },
                        );
                        // Bitwise: compare through the bits, so NaN = NaN and -0 ≠ +0.
                        let bits = |o: &BondOutput| {
                            let v = [o.force, o.torque_i, o.torque_j, o.centre];
                            (
                                v.map(|x| x.to_array().map(f64::to_bits)),
                                o.broke.map(|(m, s, t)| (m, s.to_bits(), t.to_bits())),
                            )
                        };
                        assert_eq!(
                            got.iter().map(bits).collect::<Vec<_>>(),
                            want.iter().map(bits).collect::<Vec<_>>(),
                            "{isa:?}"
                        );
                        let sb = |s: &BondState| {
                            (
                                s.normal_force.to_bits(),
                                s.twist_moment.to_bits(),
                                [s.shear_force, s.bend_moment, s.axis]
                                    .map(|x| x.to_array().map(f64::to_bits)),
                                s.intact,
                            )
                        };
                        assert_eq!(
                            ref_state.iter().map(sb).collect::<Vec<_>>(),
                            b.iter().map(|s| sb(&s)).collect::<Vec<_>>(),
                            "{isa:?}"
                        );
                    }
                    for (x, v) in pos.iter_mut().zip(&vel) {
                        *x += *v * 1e-6;
                    }
                }
                assert!(broke > 0, "some bonds must break ({criterion:?})");
                assert!(broke < links.len(), "not all");
            }
        }
    }

    #[test]
    fn bond_link_stays_within_one_cache_line() {
        // The direction weight took the 4 spare bytes after the three u32s.
        assert!(
            std::mem::size_of::<BondLink>() <= 64,
            "BondLink is {} bytes",
            std::mem::size_of::<BondLink>()
        );
    }

    #[test]
    fn direction_factor_is_the_ratio_along_the_axis_one_across_and_one_for_ratio_one() {
        assert_eq!(axial_factor(3.0, 1.0), 3.0);
        assert_eq!(axial_factor(3.0, 0.0), 1.0);
        assert_eq!(axial_factor(3.0, 0.5), 2.0); // 45°: 1 + 2·0.5
        assert_eq!(axial_factor(0.5, 1.0), 0.5);
        // Ratio 1 gives exactly 1 at every angle: the isotropic results are unchanged.
        for w in [0.0f32, 1e-7, 0.25, 0.5, 0.999_999, 1.0] {
            assert_eq!(axial_factor(1.0, w).to_bits(), 1.0f64.to_bits(), "w = {w}");
        }
        let h = std::f64::consts::FRAC_1_SQRT_2;
        assert_eq!(axial_weight(Vec3::new(0.0, 0.0, 1.0)), 1.0);
        assert_eq!(axial_weight(Vec3::new(0.0, 0.0, -1.0)), 1.0);
        assert_eq!(axial_weight(Vec3::new(1.0, 0.0, 0.0)), 0.0);
        assert_eq!(axial_weight(Vec3::new(0.0, 1.0, 0.0)), 0.0);
        assert_eq!(axial_weight(Vec3::new(h, 0.0, h)), 0.5);
    }

    /// The tension of a bond of radius 2.5e-4 m with unit axis `n` after one step stretching it
    /// by δ = 1e-9 m, its elastic energy then, and its normal dashpot constant.
    fn stretched(n: Vec3, p: &BondParams) -> (f64, f64, f64) {
        let r = 2.5e-4;
        let link = BondLink::new(0, 1, 0, r, axial_weight(n), p, [1e-7; 2], [1e-15; 2], -0.1);
        let mut b = Bonds::default();
        b.push(link, n);
        let e = BondEnds {
            x: [Vec3::ZERO, n * (2.0 * r)],
            v: [Vec3::ZERO, n * 1e-3],
            w: [Vec3::ZERO; 2],
            r: [r; 2],
        };
        let mut st = b.state.get(0);
        bond_update(&e, &link, p, BreakCriterion::Force, false, 1e-6, &mut st);
        let energy = bond_energy(
            r,
            link.axial_weight,
            p,
            st.normal_force,
            st.shear_force,
            st.twist_moment,
            st.bend_moment,
        );
        (st.normal_force, energy, link.damping[0])
    }

    #[test]
    fn axial_stiffness_ratio_two_doubles_the_tension_of_a_bond_along_the_axis() {
        // By hand: k̄n = 2e10 N/m³, A = π(2.5e-4)² = 1.963495e-7 m², k̄n·A = 3926.991 N/m;
        // δ = 1e-3 m/s · 1e-6 s = 1e-9 m: across (x) k̄n·A·δ = 3.926991e-6 N, along (z)
        // 2·k̄n·A·δ = 7.853982e-6 N, at 45° 1.5·k̄n·A·δ = 5.890486e-6 N. Energy ½·k·δ².
        let p = BondParams {
            axial_stiffness_ratio: 2.0,
            ..BondParams::default()
        };
        let h = std::f64::consts::FRAC_1_SQRT_2;
        let close = |a: f64, b: f64| (a - b).abs() <= 1e-6 * b.abs();
        let (fx, ex, cx) = stretched(Vec3::new(1.0, 0.0, 0.0), &p);
        let (fz, ez, cz) = stretched(Vec3::new(0.0, 0.0, 1.0), &p);
        let (f45, _, _) = stretched(Vec3::new(h, 0.0, h), &p);
        assert!(close(fx, 3.926_991e-6), "across: {fx} N");
        assert!(close(fz, 7.853_982e-6), "along: {fz} N");
        assert!(close(f45, 5.890_486e-6), "45°: {f45} N");
        assert!(close(ex, 0.5 * 3926.991 * 1e-18), "energy across {ex} J");
        assert!(close(ez, 0.5 * 7853.982 * 1e-18), "energy along {ez} J");
        // The dashpot is set from the stiffness at formation: √2 times along the axis.
        assert!(close(cz, std::f64::consts::SQRT_2 * cx), "{cz} vs {cx}");
        // The default (ratio 1) is bitwise the transverse value along any axis.
        let d = BondParams::default();
        let (gx, _, _) = stretched(Vec3::new(1.0, 0.0, 0.0), &d);
        let (gz, _, _) = stretched(Vec3::new(0.0, 0.0, 1.0), &d);
        assert_eq!(gx.to_bits(), fx.to_bits());
        assert_eq!(gz.to_bits(), fx.to_bits());
    }

    #[test]
    fn section_properties() {
        let (a, i, j) = bond_section(2.0);
        assert!((a - 4.0 * std::f64::consts::PI).abs() < 1e-12);
        assert!((i - 4.0 * std::f64::consts::PI).abs() < 1e-12); // π·16/4
        assert!((j - 8.0 * std::f64::consts::PI).abs() < 1e-12); // π·16/2
    }

    #[test]
    fn stretching_builds_tension_k_a_du() {
        let p = BondParams::default();
        let mut b = Bonds::default();
        let link = BondLink::new(0, 1, 0, 2.5e-4, 0.0, &p, [1e-7; 2], [1e-15; 2], 0.0);
        b.push(link, Vec3::new(1.0, 0.0, 0.0));
        let mut st = b.state.get(0);
        let e = BondEnds {
            x: [Vec3::ZERO, Vec3::new(5e-4, 0.0, 0.0)],
            v: [Vec3::ZERO, Vec3::new(1e-3, 0.0, 0.0)],
            w: [Vec3::ZERO; 2],
            r: [2.5e-4; 2],
        };
        let out = bond_update(&e, &link, &p, BreakCriterion::Stress, false, 1e-6, &mut st);
        b.state.set(0, &st);
        let (a, _, _) = bond_section(2.5e-4);
        let expect = p.normal_stiffness_n_m3 * a * 1e-3 * 1e-6;
        assert!((b.state.get(0).normal_force - expect).abs() < 1e-15);
        // Tension pulls i towards j (+x).
        assert!((out.force.x - expect).abs() < 1e-15);
    }
}
