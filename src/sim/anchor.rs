//! Compliant clamps: a clamped particle held by a spring–dashpot to an anchor point that moves
//! at a constant velocity, instead of being moved rigidly with it.
//!
//! The spring acts on the particle's centre in all three axes, F = k (a(t) − x) + c (ȧ − v),
//! a(t) = a₀ + ȧ t; it exerts no torque, and the particle's rotation stays held as a rigid
//! clamp holds it (the jaws grip the surface: what gives is the pad under them, in
//! translation). A clamp end of total stiffness K spread over n particles gives each k = K/n;
//! the experiment layer chooses the dashpot (`experiment::scenario`, `[clamps]
//! compliance_m_n`).

use super::ids::ParticleId;
use super::vec3::Vec3;

/// One anchored particle.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Anchor {
    /// The particle held (it is also `fixed`: a clamped particle).
    pub particle: ParticleId,
    /// The anchor point at t = 0, m.
    pub origin_m: Vec3,
    /// The anchor point's velocity, m/s.
    pub velocity_m_s: Vec3,
    /// Spring stiffness, N/m, the same along every axis.
    pub stiffness_n_m: f64,
    /// Dashpot constant, N s/m.
    pub damping_n_s_m: f64,
    /// The spring–dashpot force on the particle at the last step, N.
    pub force_n: Vec3,
}

impl Anchor {
    /// An anchor of `particle` at rest at `at`.
    pub fn new(particle: ParticleId, at: Vec3, stiffness_n_m: f64, damping_n_s_m: f64) -> Anchor {
        Anchor {
            particle,
            origin_m: at,
            velocity_m_s: Vec3::ZERO,
            stiffness_n_m,
            damping_n_s_m,
            force_n: Vec3::ZERO,
        }
    }

    /// The anchor point at time `t_s`, m.
    pub fn position(&self, t_s: f64) -> Vec3 {
        self.origin_m + self.velocity_m_s * t_s
    }

    /// The force on a particle at `x` moving at `v` at time `t_s`, N.
    #[inline]
    pub fn force(&self, x: Vec3, v: Vec3, t_s: f64) -> Vec3 {
        (self.position(t_s) - x) * self.stiffness_n_m + (self.velocity_m_s - v) * self.damping_n_s_m
    }

    /// Sets the anchor moving at `v` from time `t_s` on, where it is now.
    pub fn set_velocity(&mut self, v: Vec3, t_s: f64) {
        let here = self.position(t_s);
        self.velocity_m_s = v;
        self.origin_m = here - v * t_s;
    }

    /// Elastic energy of the spring with the particle at `x` at time `t_s`, J.
    pub fn energy_j(&self, x: Vec3, t_s: f64) -> f64 {
        0.5 * self.stiffness_n_m * (self.position(t_s) - x).norm2()
    }
}

/// No anchor: the marker of a particle's entry in a per-particle anchor index.
pub const NO_ANCHOR: u32 = u32::MAX;

/// The per-particle index of `anchors` (`NO_ANCHOR` where none) into `out`, `n` particles.
///
/// # Panics
/// When an anchor names a particle beyond `n` or two anchors name the same particle.
pub fn anchor_index(anchors: &[Anchor], n: usize, out: &mut Vec<u32>) {
    out.clear();
    out.resize(n, NO_ANCHOR);
    for (k, a) in anchors.iter().enumerate() {
        let slot = &mut out[a.particle.idx()];
        assert!(
            *slot == NO_ANCHOR,
            "two anchors on particle {}",
            a.particle.0
        );
        *slot = k as u32;
    }
}
