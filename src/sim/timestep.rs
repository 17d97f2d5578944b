//! The stable time step: the Rayleigh limit of the contacts and the critical step of the bond
//! network, and a guard that refuses a step above them.
//!
//! Rayleigh (EDEM; Li et al. 2005): T_R = πr√(ρ/G) / (0.1631ν + 0.8766). Bonds: velocity
//! Verlet is stable for ω·dt < 2 (ω·dt < 2(√(1+ζ²) − ζ) with damping ratio ζ); the highest
//! frequency ω of the bond network is found by power iteration on its mass-normalised
//! stiffness matrix (translation and rotation, the linearised parallel-bond law, and the
//! anchor springs of compliant clamps on their particles' translation), with 2 %
//! margin, times (1 + α) for Cundall local damping. Contacts: the linear law's stiffness, or
//! the Hertz–Mindlin law's at a reference overlap — its stiffness grows as √δ, so a step stable
//! for the bonded network at rest can go unstable under load, when the contacts are pressed
//! (the shear test at 0.8 of the bond limit did at 18 N) — six contacts on the lightest particle
//! in either case.

use serde::Serialize;

use super::bond::bond_stiffness;
use super::contact::ContactLaw;
use super::system::System;
use super::vec3::Vec3;
use crate::error::{Error, Result};

/// The stability limits of a system, s.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct TimeStepLimits {
    /// Rayleigh time step of the smallest / softest particle.
    pub rayleigh_s: f64,
    /// Critical step of the stiffest bonded particle (infinite without bonds).
    pub bond_s: f64,
    /// Critical step of the linear contact law (infinite for Hertz–Mindlin).
    pub linear_contact_s: f64,
    /// Critical step of the Hertz–Mindlin contacts at the reference overlap (infinite for the
    /// linear law): normal stiffness 2E*√(R*δ) and tangential 8G*√(R*δ), with δ =
    /// `reference_overlap` × the smallest radius, R* that radius (a sphere on a wall, the
    /// stiffer case), the stiffest pair of materials that can touch.
    pub hertz_contact_s: f64,
    /// The overlap `hertz_contact_s` is taken at, as a fraction of the smallest radius.
    pub reference_overlap: f64,
}

/// The default reference overlap of the Hertz–Mindlin contact limit (fraction of the smallest
/// radius; `[simulation] reference_overlap`): 5 %, above the overlaps of the shipped tests at
/// their peak forces, where DEM practice keeps overlaps around 1 %.
pub const DEFAULT_REFERENCE_OVERLAP: f64 = 0.05;

impl TimeStepLimits {
    /// The binding limit.
    pub fn limit_s(&self) -> f64 {
        self.rayleigh_s
            .min(self.bond_s)
            .min(self.linear_contact_s)
            .min(self.hertz_contact_s)
    }
}

/// Computes the limits of `sys` (bonds as they are now; call after forming them), the
/// Hertz–Mindlin contacts at [`DEFAULT_REFERENCE_OVERLAP`].
pub fn time_step_limits(sys: &System) -> TimeStepLimits {
    time_step_limits_at(sys, DEFAULT_REFERENCE_OVERLAP)
}

/// As [`time_step_limits`], the Hertz–Mindlin contacts at `reference_overlap` × the smallest
/// radius.
pub fn time_step_limits_at(sys: &System, reference_overlap: f64) -> TimeStepLimits {
    let p = &sys.particles;
    let mut rayleigh = f64::INFINITY;
    for i in 0..p.len() {
        let m = &sys.materials.materials[p.material[i] as usize];
        let rho = p.mass[i] / (4.0 / 3.0 * std::f64::consts::PI * p.radius[i].powi(3));
        let t = std::f64::consts::PI * p.radius[i] * (rho / m.shear_modulus_pa()).sqrt()
            / (0.1631 * m.poisson_ratio + 0.8766);
        rayleigh = rayleigh.min(t);
    }
    // Largest damping ratio |β| of any pair, which lowers the critical step.
    let zeta = if sys.params.viscous_damping {
        let n = sys.materials.materials.len() as u8;
        let mut z: f64 = 0.0;
        for a in 0..n {
            for b in 0..n {
                z = z.max(-sys.materials.pair(a, b).beta);
            }
        }
        z
    } else {
        0.0
    };
    let damp = (1.0 + zeta * zeta).sqrt() - zeta;
    // Highest natural frequency of the bond network, by power iteration on the
    // mass-normalised stiffness matrix M^-1/2 K M^-1/2 (K applied bond by bond, exactly as the
    // linearised bond law acts), 2 % margin; the damping ratio of that mode from the bond
    // dashpots (when on); local damping stiffens a mode by up to (1 + α).
    let (lambda, zeta_mode) = bond_network_top_mode(sys);
    let w = ((1.0 + sys.params.local_damping) * lambda * 1.02).sqrt();
    // The anchors' dashpots act whether or not the bonds' do.
    let zb = if sys.params.viscous_damping {
        zeta_mode.max(zeta)
    } else if !sys.anchors.is_empty() {
        zeta_mode
    } else {
        0.0
    };
    let bond = if w > 0.0 {
        2.0 * ((1.0 + zb * zb).sqrt() - zb) / w
    } else {
        f64::INFINITY
    };
    let linear_contact = match sys.params.contact_law {
        ContactLaw::HertzMindlin => f64::INFINITY,
        ContactLaw::Linear {
            normal_stiffness_n_m: kn,
            shear_stiffness_n_m: ks,
        } => {
            // Up to six simultaneous contacts on the lightest particle.
            let mmin = p.mass.iter().cloned().fold(f64::INFINITY, f64::min);
            let k = kn.max(ks).max(sys.materials.max_pair_linear_stiffness());
            2.0 * damp / ((1.0 + sys.params.local_damping) * 2.0 * 6.0 * k / mmin).sqrt()
        }
    };
    let hertz_contact = match sys.params.contact_law {
        ContactLaw::Linear { .. } => f64::INFINITY,
        ContactLaw::HertzMindlin if p.is_empty() => f64::INFINITY,
        ContactLaw::HertzMindlin => {
            let rmin = p.radius.iter().cloned().fold(f64::INFINITY, f64::min);
            let mmin = p.mass.iter().cloned().fold(f64::INFINITY, f64::min);
            // The pairs that can touch: a particle's material with any material (another
            // particle's, or a wall's — the tools are added after the limits are taken).
            let mut pm: Vec<u8> = p.material.clone();
            pm.sort_unstable();
            pm.dedup();
            let n = sys.materials.materials.len() as u8;
            let sqrt_rd = (rmin * reference_overlap * rmin).sqrt();
            let mut k: f64 = 0.0;
            for &a in &pm {
                for b in 0..n {
                    let c = sys.materials.pair(a, b);
                    k = k
                        .max(2.0 * c.e_star * sqrt_rd)
                        .max(8.0 * c.g_star * sqrt_rd);
                }
            }
            if k > 0.0 {
                2.0 * damp / ((1.0 + sys.params.local_damping) * 2.0 * 6.0 * k / mmin).sqrt()
            } else {
                f64::INFINITY
            }
        }
    };
    TimeStepLimits {
        rayleigh_s: rayleigh,
        bond_s: bond,
        linear_contact_s: linear_contact,
        hertz_contact_s: hertz_contact,
        reference_overlap,
    }
}

/// Refuses a time step above the stability limit.
pub fn check_time_step(dt_s: f64, limits: &TimeStepLimits) -> Result<()> {
    let lim = limits.limit_s();
    if !(dt_s > 0.0 && dt_s.is_finite()) {
        return Err(Error::param(
            "simulation.dt_s",
            format!("must be a positive number, got {dt_s}"),
        ));
    }
    if dt_s > lim {
        return Err(Error::param(
            "simulation.dt_s",
            format!(
                "{dt_s:.3e} s is above the stability limit {lim:.3e} s (Rayleigh {:.3e} s, bonds {:.3e} s{}{}); use at most {lim:.3e} s",
                limits.rayleigh_s,
                limits.bond_s,
                if limits.linear_contact_s.is_finite() {
                    format!(", linear contacts {:.3e} s", limits.linear_contact_s)
                } else {
                    String::new()
                },
                if limits.hertz_contact_s.is_finite() {
                    format!(
                        ", Hertz contacts at {} % overlap {:.3e} s",
                        limits.reference_overlap * 100.0,
                        limits.hertz_contact_s
                    )
                } else {
                    String::new()
                }
            ),
        ));
    }
    Ok(())
}

/// Applies M^-1/2 A M^-1/2 to `y` for the bond network and the anchor springs, where A is the
/// stiffness matrix or (`damping`) the dashpot matrix; the bonds' dashpots count only with
/// `bond_dashpots` (the anchors' always). `anchor[i]`: the (stiffness, dashpot) of particle
/// i's anchor; a clamped particle without one is held.
#[allow(clippy::too_many_arguments)]
fn network_apply(
    sys: &System,
    sm: &[f64],
    si: &[f64],
    anchor: &[Option<(f64, f64)>],
    y: &[[Vec3; 2]],
    out: &mut [[Vec3; 2]],
    damping: bool,
    bond_dashpots: bool,
) {
    let p = &sys.particles;
    out.iter_mut().for_each(|o| *o = [Vec3::ZERO; 2]);
    for (l, s) in sys.bonds.links.iter().zip(sys.bonds.state.iter()) {
        if !s.intact || (damping && !bond_dashpots) {
            continue;
        }
        let (i, j) = (l.i as usize, l.j as usize);
        let d = p.pos[j] - p.pos[i];
        let dist = d.norm();
        if dist == 0.0 {
            continue;
        }
        let nrm = d / dist;
        let gap_half = 0.5 * (dist - p.radius[i] - p.radius[j]);
        let (ai, aj) = (p.radius[i] + gap_half, p.radius[j] + gap_half);
        let (ui, ti) = (y[i][0] / sm[i], y[i][1] / si[i]);
        let (uj, tj) = (y[j][0] / sm[j], y[j][1] / si[j]);
        let [kn_a, ks_a, ks_j, kn_i] = if damping {
            l.damping
        } else {
            let k = bond_stiffness(
                l.radius,
                l.axial_weight,
                &sys.materials.bonds[l.class as usize],
            );
            [k.0, k.1, k.2, k.3]
        };
        // Relative displacement of the contact point and relative rotation.
        let du = uj - ui - (tj * aj + ti * ai).cross(nrm);
        let dun = du.dot(nrm);
        let f = nrm * (kn_a * dun) + (du - nrm * dun) * ks_a;
        let dth = tj - ti;
        let dtn = dth.dot(nrm);
        let m = nrm * (ks_j * dtn) + (dth - nrm * dtn) * kn_i;
        let nf = nrm.cross(f);
        // A q is minus the generalised bond force on each body.
        out[i][0] -= f;
        out[i][1] -= nf * ai + m;
        out[j][0] += f;
        out[j][1] -= nf * aj - m;
    }
    for i in 0..p.len() {
        if let Some((k, c)) = anchor[i] {
            // Translation on its anchor spring; rotation held.
            let a = if damping { c } else { k };
            out[i][0] = (out[i][0] + y[i][0] * (a / sm[i])) * (1.0 / sm[i]);
            out[i][1] = Vec3::ZERO;
        } else if p.fixed[i] {
            out[i] = [Vec3::ZERO; 2];
        } else {
            out[i][0] = out[i][0] * (1.0 / sm[i]);
            out[i][1] = out[i][1] * (1.0 / si[i]);
        }
    }
}

/// The largest eigenvalue λ of M^-1/2 K M^-1/2 of the intact bonds and the anchor springs
/// (rigidly clamped particles held, anchored ones free in translation), rad²/s², and the
/// damping ratio of its mode (the bonds' dashpots when `viscous_damping` is on, the anchors'
/// always); power iteration from a fixed start, so the result is deterministic.
fn bond_network_top_mode(sys: &System) -> (f64, f64) {
    let p = &sys.particles;
    let n = p.len();
    if sys.bonds.is_empty() && sys.anchors.is_empty() {
        return (0.0, 0.0);
    }
    let mut anchor: Vec<Option<(f64, f64)>> = vec![None; n];
    for a in &sys.anchors {
        anchor[a.particle.idx()] = Some((a.stiffness_n_m, a.damping_n_s_m));
    }
    let sm: Vec<f64> = p.mass.iter().map(|m| m.sqrt()).collect();
    let si: Vec<f64> = p.inertia.iter().map(|m| m.sqrt()).collect();
    // y = (√m u, √I θ) per particle.
    let mut y: Vec<[Vec3; 2]> = (0..n)
        .map(|i| {
            let h = |k: u64| {
                (((i as u64 * 6 + k).wrapping_mul(0x9E37_79B9_7F4A_7C15) >> 11) as f64
                    / (1u64 << 53) as f64)
                    - 0.5
            };
            if anchor[i].is_some() {
                [Vec3::new(h(0), h(1), h(2)), Vec3::ZERO]
            } else if p.fixed[i] {
                [Vec3::ZERO; 2]
            } else {
                [Vec3::new(h(0), h(1), h(2)), Vec3::new(h(3), h(4), h(5))]
            }
        })
        .collect();
    let mut out = vec![[Vec3::ZERO; 2]; n];
    let normalise = |y: &mut [[Vec3; 2]]| -> bool {
        let norm: f64 = y
            .iter()
            .map(|v| v[0].norm2() + v[1].norm2())
            .sum::<f64>()
            .sqrt();
        if norm == 0.0 {
            return false;
        }
        for v in y.iter_mut() {
            v[0] = v[0] / norm;
            v[1] = v[1] / norm;
        }
        true
    };
    let dot = |a: &[[Vec3; 2]], b: &[[Vec3; 2]]| -> f64 {
        a.iter()
            .zip(b)
            .map(|(x, y)| x[0].dot(y[0]) + x[1].dot(y[1]))
            .sum()
    };
    let mut lambda = 0.0;
    for _ in 0..300 {
        if !normalise(&mut y) {
            return (0.0, 0.0);
        }
        network_apply(sys, &sm, &si, &anchor, &y, &mut out, false, false);
        lambda = dot(&out, &y);
        std::mem::swap(&mut y, &mut out);
    }
    if !normalise(&mut y) || lambda <= 0.0 {
        return (lambda.max(0.0), 0.0);
    }
    let bond_dashpots = sys.params.viscous_damping;
    network_apply(sys, &sm, &si, &anchor, &y, &mut out, true, bond_dashpots);
    let zeta = dot(&out, &y) / (2.0 * lambda.sqrt());
    (lambda, zeta.max(0.0))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::{
        Anchor, BondParams, Material, MaterialTable, ParticleId, Particles, SimParams,
    };

    /// One clamped sphere on an anchor spring k with the dashpot 2√(km) (damping ratio 1), no
    /// bonds: the critical step is that of the spring, 2(√2 − 1)/ω with ω² = 1.02 k/m (the
    /// 2 % margin), whether or not the bonds' dashpots are on.
    #[test]
    fn an_anchor_spring_sets_the_step_of_its_particle() {
        let mut p = Particles::default();
        p.push(1, Vec3::ZERO, 2.5e-4, 1000.0, 0);
        p.fixed[0] = true;
        let m = p.mass[0];
        let mats = MaterialTable::new(vec![Material::default(); 4], [BondParams::default(); 3]);
        for viscous in [true, false] {
            let params = SimParams {
                viscous_damping: viscous,
                ..SimParams::default()
            };
            let mut sys = System::new(p.clone(), mats.clone(), params);
            // Rigidly clamped and alone: no limit from the network.
            assert_eq!(time_step_limits(&sys).bond_s, f64::INFINITY);
            let k = 1.0e3;
            sys.anchors = vec![Anchor::new(
                ParticleId(0),
                Vec3::ZERO,
                k,
                2.0 * (k * m).sqrt(),
            )];
            let lim = time_step_limits(&sys).bond_s;
            let expect = 2.0 * (2f64.sqrt() - 1.0) / (1.02 * k / m).sqrt();
            assert!(
                (lim - expect).abs() < 1e-9 * expect,
                "{viscous}: {lim} vs {expect}"
            );
        }
    }
}
