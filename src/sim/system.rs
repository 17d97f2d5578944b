//! The simulated system as plain data: particles, bonds, walls, materials, parameters, the
//! contact history and the clock. The [`Stepper`](super::Stepper) advances it.

use serde::{Deserialize, Serialize};

use super::anchor::Anchor;
use super::bond::{
    axial_weight, bond_energy, bond_section, BondLink, Bonds, BreakCriterion, BrokenBond,
};
use super::contact::{contact_energy, ContactLaw};
use super::ids::{BondId, ParticleId, WallId};
use super::material::MaterialTable;
use super::neighbour::{pairs_within, PairList};
use super::particles::Particles;
use super::vec3::Vec3;
use super::wall::{Wall, WallContacts};

/// Parameters of the integration and of the interaction laws.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SimParams {
    /// Time step, s.
    pub dt_s: f64,
    /// Contact law for sphere–sphere and sphere–wall contacts.
    pub contact_law: ContactLaw,
    /// Restitution dashpots on contacts and bonds.
    pub viscous_damping: bool,
    /// Cundall local damping coefficient α (0 = off; 0.7 is PFC's quasi-static default).
    pub local_damping: f64,
    /// Body acceleration (gravity), m/s².
    pub gravity_m_s2: Vec3,
    /// Neighbour-list skin, m.
    pub skin_m: f64,
    /// Bond failure criterion.
    pub break_criterion: BreakCriterion,
}

impl Default for SimParams {
    fn default() -> Self {
        SimParams {
            dt_s: 1e-7,
            contact_law: ContactLaw::HertzMindlin,
            viscous_damping: true,
            local_damping: 0.0,
            gravity_m_s2: Vec3::ZERO,
            skin_m: 5e-5,
            break_criterion: BreakCriterion::Stress,
        }
    }
}

/// How bonds form between neighbouring particles (EDEM: between particles whose contact
/// spheres overlap).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct BondFormation {
    /// Bond radius multiplier λ: R_B = λ·min(r₁, r₂); 0 < λ ≤ 1. Default 1.0 (Potyondy &
    /// Cundall 2004 use λ = 1).
    pub radius_multiplier: f64,
    /// Contact-radius factor f: a bond forms between particles whose centres are closer than
    /// f·(r₁ + r₂) (EDEM's contact radius is f·r); ≥ 1. Default 1.3.
    pub contact_radius_factor: f64,
    /// Time at which the bonds form, s. Default 0.
    pub form_time_s: f64,
}

impl Default for BondFormation {
    fn default() -> Self {
        BondFormation {
            radius_multiplier: 1.0,
            contact_radius_factor: 1.3,
            form_time_s: 0.0,
        }
    }
}

/// Energy of the system, J.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize)]
pub struct Energy {
    /// Translational + rotational kinetic energy.
    pub kinetic_j: f64,
    /// Elastic energy in intact bonds.
    pub bond_j: f64,
    /// Elastic energy in sphere–sphere contacts.
    pub contact_j: f64,
}

impl Energy {
    /// Sum of all parts.
    pub fn total_j(&self) -> f64 {
        self.kinetic_j + self.bond_j + self.contact_j
    }
}

/// The whole simulated state.
#[derive(Debug, Clone)]
pub struct System {
    /// Particles.
    pub particles: Particles,
    /// Bonds (empty until formed).
    pub bonds: Bonds,
    /// Walls and tools.
    pub walls: Vec<Wall>,
    /// Materials and bond parameters.
    pub materials: MaterialTable,
    /// Integration and law parameters.
    pub params: SimParams,
    /// Bond formation settings, applied at `form_time_s` unless bonds were given.
    pub formation: Option<BondFormation>,
    /// Neighbour pairs and their contact history.
    pub pairs: PairList,
    /// Wall contacts of the last step and their history.
    pub wall_contacts: WallContacts,
    /// Broken-bond log, in order of failure.
    pub broken: Vec<BrokenBond>,
    /// Simulation domain (min, max corners), m: a particle that leaves it leaves the
    /// simulation, as EDEM deletes such particles — frozen where it is, listed in `lost`, its
    /// bonds gone (not counted as broken) and in no contact. `None`: unbounded.
    pub domain: Option<(Vec3, Vec3)>,
    /// Particles frozen on leaving the domain, in order.
    pub lost: Vec<ParticleId>,
    /// Compliant clamps: clamped (`fixed`) particles held by a spring to an anchor point
    /// instead of rigidly, at most one per particle (see [`Anchor`]). Empty: every clamp is
    /// rigid.
    pub anchors: Vec<Anchor>,
    /// Simulated time, s.
    pub time_s: f64,
    /// Steps taken.
    pub steps: u64,
    /// Work done against Cundall local damping so far (the energy it took out), J.
    pub local_damping_work_j: f64,
}

impl System {
    /// A system of `particles` with no bonds and no walls.
    pub fn new(particles: Particles, materials: MaterialTable, params: SimParams) -> System {
        System {
            particles,
            bonds: Bonds::default(),
            walls: Vec::new(),
            materials,
            params,
            formation: None,
            pairs: PairList::default(),
            wall_contacts: WallContacts::default(),
            broken: Vec::new(),
            domain: None,
            lost: Vec::new(),
            anchors: Vec::new(),
            time_s: 0.0,
            steps: 0,
            local_damping_work_j: 0.0,
        }
    }

    /// Grows the domain (when there is one) by `by`: its upper corner by the positive
    /// components, its lower by the negative ones. A test whose tool drives the stalk a long
    /// way (three-point bending to 10 mm) must not have the driven particles leave the domain
    /// — they would leave the simulation mid-test.
    pub fn grow_domain(&mut self, by: Vec3) {
        if let Some((lo, hi)) = &mut self.domain {
            *lo = lo.min(*lo + by);
            *hi = hi.max(*hi + by);
        }
    }

    /// Per particle, whether it left the domain (is in [`System::lost`]); empty while none
    /// has.
    pub fn lost_mask(&self) -> Vec<bool> {
        let mut mask = vec![
            false;
            if self.lost.is_empty() {
                0
            } else {
                self.particles.len()
            }
        ];
        for id in &self.lost {
            mask[id.idx()] = true;
        }
        mask
    }

    /// Adds a wall, returns its id.
    pub fn add_wall(&mut self, wall: Wall) -> WallId {
        self.walls.push(wall);
        WallId(self.walls.len() as u32 - 1)
    }

    /// Forms stress-free bonds between all pairs closer than f·(r₁ + r₂) now, returns how
    /// many were added.
    pub fn form_bonds(&mut self, f: &BondFormation) -> usize {
        let p = &self.particles;
        let pairs = pairs_within(&p.pos, &p.radius, f.contact_radius_factor, 0.0);
        for &[a, b] in &pairs {
            self.add_bond(ParticleId(a), ParticleId(b), f.radius_multiplier);
        }
        pairs.len()
    }

    /// Adds one stress-free bond with radius λ·min(r₁, r₂) (λ·2r₁r₂/(r₁ + r₂) for a class
    /// marked `MaterialTable::harmonic_radius`); the class follows the materials,
    /// the direction weight cos²θ the axis now (θ its angle to the stalk axis +Z); its damping
    /// is fixed now (stiffnesses and strengths are looked up each step).
    pub fn add_bond(&mut self, a: ParticleId, b: ParticleId, radius_multiplier: f64) -> BondId {
        let p = &self.particles;
        let (ia, ib) = (a.idx(), b.idx());
        let class = self.materials.bond_class(p.material[ia], p.material[ib]);
        let (ra, rb) = (p.radius[ia], p.radius[ib]);
        let r = if self.materials.harmonic_radius[class as usize] {
            radius_multiplier * 2.0 * ra * rb / (ra + rb)
        } else {
            radius_multiplier * ra.min(rb)
        };
        let d = p.pos[ib] - p.pos[ia];
        let n = d.norm();
        let axis = if n > 0.0 {
            d / n
        } else {
            Vec3::new(1.0, 0.0, 0.0)
        };
        let beta = self.materials.pair(p.material[ia], p.material[ib]).beta;
        let link = BondLink::new(
            a.0,
            b.0,
            class,
            r,
            axial_weight(axis),
            &self.materials.bonds[class as usize],
            [p.mass[ia], p.mass[ib]],
            [p.inertia[ia], p.inertia[ib]],
            beta,
        );
        self.bonds.push(link, axis)
    }

    /// Kinetic and elastic energy (for conservation checks).
    pub fn energy(&self) -> Energy {
        let p = &self.particles;
        let mut bond_j = 0.0;
        for (l, s) in self.bonds.links.iter().zip(self.bonds.state.iter()) {
            if s.intact {
                let bp = &self.materials.bonds[l.class as usize];
                bond_j += bond_energy(
                    l.radius,
                    l.axial_weight,
                    bp,
                    s.normal_force,
                    s.shear_force,
                    s.twist_moment,
                    s.bend_moment,
                );
            }
        }
        let mut contact_j = 0.0;
        for (k, &[a, b]) in self.pairs.pairs.iter().enumerate() {
            let (a, b) = (a as usize, b as usize);
            let d = (p.pos[b] - p.pos[a]).norm();
            let ov = p.radius[a] + p.radius[b] - d;
            if ov > 0.0 {
                let rs = p.radius[a] * p.radius[b] / (p.radius[a] + p.radius[b]);
                let pc = self.materials.pair(p.material[a], p.material[b]);
                contact_j += contact_energy(self.params.contact_law, ov, rs, pc, self.pairs.xi[k]);
            }
        }
        Energy {
            kinetic_j: p.kinetic_energy(),
            bond_j,
            contact_j,
        }
    }

    /// The anchor holding particle `i`, if it is held by a compliant clamp.
    pub fn anchor_of(&self, i: ParticleId) -> Option<&Anchor> {
        self.anchors.iter().find(|a| a.particle == i)
    }

    /// The force clamped particle `i` puts on its clamp, N: on a rigid clamp the sum of the
    /// forces on it (the clamp holds it against them), on a compliant one the pull on its
    /// anchor spring (minus the spring's force on it).
    pub fn clamp_force(&self, i: ParticleId) -> Vec3 {
        match self.anchor_of(i) {
            Some(a) => -a.force_n,
            None => self.particles.force[i.idx()],
        }
    }

    /// Moves clamped particle `i` at the prescribed velocity `v` from now on, not turning: a
    /// rigid clamp moves the particle itself, a compliant one its anchor point.
    pub fn move_clamp(&mut self, i: ParticleId, v: Vec3) {
        let t = self.time_s;
        self.particles.vel[i.idx()] = v;
        self.particles.omega[i.idx()] = Vec3::ZERO;
        if let Some(a) = self.anchors.iter_mut().find(|a| a.particle == i) {
            a.set_velocity(v, t);
        }
    }

    /// Bond cross-section area of bond `b`, m².
    pub fn bond_area(&self, b: BondId) -> f64 {
        bond_section(self.bonds.links[b.idx()].radius).0
    }

    /// The link of bond `b`.
    pub fn bond(&self, b: BondId) -> &BondLink {
        &self.bonds.links[b.idx()]
    }
}
