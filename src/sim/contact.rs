//! Contact laws between two spheres or a sphere and a wall, as pure functions of the overlap,
//! the relative velocity and the stored tangential displacement.
//!
//! Hertz–Mindlin (no slip) as the EDEM Theory Reference Guide defines it: Fn = (4/3)E*√R* δ^1.5,
//! Sn = 2E*√(R*δ), St = 8G*√(R*δ), dashpots −2√(5/6)β√(S m*) v, Coulomb limit μs·Fn; the
//! tangential spring stores the tangential displacement ξ (LIGGGHTS `tangential history`), which
//! is rotated into the current tangent plane every step and truncated on slip. The linear
//! spring–dashpot law (PFC "linear", Yade `FrictPhys`) uses constant stiffnesses and the exact
//! linear dashpot 2|β|√(k m*), for which the coefficient of restitution equals e.
//!
//! Rolling resistance is the elastic–plastic spring model (Ai, Chen, Rotter & Ooi 2011, Powder
//! Technol. 206:269, "model C"; EDEM's "Type C", LIGGGHTS `epsd2`): a rolling torque
//! M_r −= k_r Δθ_r with k_r = 2.25 kₙ μr² R*² (kₙ the normal contact stiffness), Δθ_r the
//! relative rolling rotation of the step, capped at μr R* Fn. The constant directional torque
//! (model A, −μr Fn R* ω̂) was dropped: at rest its direction flips every step, and the resulting
//! spin jitter loaded the bonds of a stalk held at constant blade position until they broke.

use serde::{Deserialize, Serialize};

use super::material::PairConstants;
use super::vec3::Vec3;

/// Which contact law acts between touching spheres and between spheres and walls.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case", deny_unknown_fields)]
pub enum ContactLaw {
    /// Hertz–Mindlin (no slip), EDEM's default.
    #[default]
    HertzMindlin,
    /// Linear spring–dashpot with constant normal and tangential stiffness (N/m).
    Linear {
        /// Normal stiffness, N/m.
        normal_stiffness_n_m: f64,
        /// Tangential stiffness, N/m.
        shear_stiffness_n_m: f64,
    },
}

/// The geometry and kinematics of one contact.
#[derive(Debug, Clone, Copy)]
pub struct ContactInput<'a> {
    /// Overlap δ > 0, m.
    pub overlap: f64,
    /// Unit normal from body i to body j.
    pub normal: Vec3,
    /// Velocity of body j relative to body i at the contact point, m/s.
    pub v_rel: Vec3,
    /// Angular velocity of body i relative to body j, rad/s (rolling resistance; its part in
    /// the tangent plane is the rolling rate).
    pub omega_rel: Vec3,
    /// Effective radius R*, m.
    pub r_star: f64,
    /// Effective mass m*, kg.
    pub m_star: f64,
    /// Material pair constants.
    pub pair: &'a PairConstants,
    /// Time step, s.
    pub dt: f64,
    /// Whether the restitution dashpots act.
    pub viscous: bool,
}

/// What a contact does to body i (body j gets `-force` and `torque_j` separately).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct ContactOutput {
    /// Total force on body i, N.
    pub force: Vec3,
    /// Tangential force on body i (for the torque about each centre), N.
    pub tangential: Vec3,
    /// Rolling-resistance torque on body i (body j gets the opposite), N m.
    pub rolling_torque: Vec3,
    /// Magnitude of the elastic normal force, N.
    pub normal_elastic: f64,
}

const SQRT_5_6: f64 = 0.912_870_929_175_276_9;

/// Evaluates the contact law, updating the stored tangential displacement `xi` (m) and the
/// rolling-spring torque on body i `roll` (N m).
#[inline(always)]
pub fn contact_force(
    law: ContactLaw,
    c: &ContactInput<'_>,
    xi: &mut Vec3,
    roll: &mut Vec3,
) -> ContactOutput {
    let n = c.normal;
    let d = c.overlap;
    let (fn_el, kn_damp, kt, kt_damp, damp_factor) = match law {
        ContactLaw::HertzMindlin => {
            let sqrt_rd = (c.r_star * d).sqrt();
            let sn = 2.0 * c.pair.e_star * sqrt_rd;
            let st = 8.0 * c.pair.g_star * sqrt_rd;
            // Fn = (4/3) E* √R* δ^1.5 = (2/3) Sn δ.
            (2.0 / 3.0 * sn * d, sn, st, st, 2.0 * SQRT_5_6)
        }
        ContactLaw::Linear {
            normal_stiffness_n_m: kn,
            shear_stiffness_n_m: ks,
        } => {
            // A pair may set its own stiffnesses (`[[contacts.pairs]]`); 0 = the law's.
            let kn = if c.pair.normal_stiffness_n_m > 0.0 {
                c.pair.normal_stiffness_n_m
            } else {
                kn
            };
            let ks = if c.pair.shear_stiffness_n_m > 0.0 {
                c.pair.shear_stiffness_n_m
            } else {
                ks
            };
            (kn * d, kn, ks, ks, 2.0)
        }
    };
    let vn = c.v_rel.dot(n);
    let vt = c.v_rel - n * vn;
    let (cn, ct) = if c.viscous && c.pair.beta != 0.0 {
        let b = -c.pair.beta * damp_factor;
        (
            b * (kn_damp * c.m_star).sqrt(),
            b * (kt_damp * c.m_star).sqrt(),
        )
    } else {
        (0.0, 0.0)
    };
    // Normal: the spring pushes i away from j (−n); the dashpot opposes the approach speed.
    let fn_total = fn_el - cn * vn;
    let force_n = n * (-fn_total);

    // Tangential: keep ξ in the current tangent plane (with its length), then add this step's
    // slip; the spring pulls i along with j.
    let xn = xi.dot(n);
    if xn != 0.0 {
        let len = xi.norm();
        let mut p = *xi - n * xn;
        let lp = p.norm();
        if lp > 0.0 {
            p = p * (len / lp);
        }
        *xi = p;
    }
    *xi += vt * c.dt;
    let ft_el = *xi * kt;
    let limit = c.pair.friction * fn_total.max(0.0);
    let ft_el_norm = ft_el.norm();
    let tangential = if ft_el_norm > limit {
        // Slip: Coulomb force along the spring, ξ truncated to match (LIGGGHTS convention).
        let s = if ft_el_norm > 0.0 {
            limit / ft_el_norm
        } else {
            0.0
        };
        *xi = *xi * s;
        ft_el * s
    } else {
        ft_el + vt * ct
    };
    // Rolling: an elastic–plastic spring on the relative rolling rotation (model C), kept in
    // the tangent plane like ξ, capped at the rolling limit μr R* Fn.
    let rolling_torque = if c.pair.rolling_friction > 0.0 {
        let rn = roll.dot(n);
        if rn != 0.0 {
            let len = roll.norm();
            let mut p = *roll - n * rn;
            let lp = p.norm();
            if lp > 0.0 {
                p = p * (len / lp);
            }
            *roll = p;
        }
        let mr = c.pair.rolling_friction * c.r_star;
        let kr = 2.25 * kn_damp * mr * mr;
        let w_roll = c.omega_rel - n * c.omega_rel.dot(n);
        *roll -= w_roll * (kr * c.dt);
        let limit = mr * fn_el.max(0.0);
        let m = roll.norm();
        if m > limit {
            *roll = if m > 0.0 {
                *roll * (limit / m)
            } else {
                Vec3::ZERO
            };
        }
        *roll
    } else {
        *roll = Vec3::ZERO;
        Vec3::ZERO
    };
    ContactOutput {
        force: force_n + tangential,
        tangential,
        rolling_torque,
        normal_elastic: fn_el,
    }
}

/// Elastic energy stored in a contact (normal spring + tangential spring), J.
pub fn contact_energy(
    law: ContactLaw,
    overlap: f64,
    r_star: f64,
    pair: &PairConstants,
    xi: Vec3,
) -> f64 {
    match law {
        ContactLaw::HertzMindlin => {
            let sqrt_rd = (r_star * overlap).sqrt();
            let fnel = 4.0 / 3.0 * pair.e_star * sqrt_rd * overlap;
            let st = 8.0 * pair.g_star * sqrt_rd;
            0.4 * fnel * overlap + 0.5 * st * xi.norm2()
        }
        ContactLaw::Linear {
            normal_stiffness_n_m: kn,
            shear_stiffness_n_m: ks,
        } => {
            let kn = if pair.normal_stiffness_n_m > 0.0 {
                pair.normal_stiffness_n_m
            } else {
                kn
            };
            let ks = if pair.shear_stiffness_n_m > 0.0 {
                pair.shear_stiffness_n_m
            } else {
                ks
            };
            0.5 * kn * overlap * overlap + 0.5 * ks * xi.norm2()
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hertz_normal_force_matches_formula() {
        let pair = PairConstants {
            e_star: 5.0e6,
            g_star: 2.0e6,
            beta: 0.0,
            friction: 0.5,
            rolling_friction: 0.0,
            ..PairConstants::default()
        };
        let c = ContactInput {
            overlap: 1e-5,
            normal: Vec3::new(1.0, 0.0, 0.0),
            v_rel: Vec3::ZERO,
            omega_rel: Vec3::ZERO,
            r_star: 1.25e-4,
            m_star: 1e-8,
            pair: &pair,
            dt: 1e-7,
            viscous: true,
        };
        let (mut xi, mut roll) = (Vec3::ZERO, Vec3::ZERO);
        let out = contact_force(ContactLaw::HertzMindlin, &c, &mut xi, &mut roll);
        // (4/3) * 5e6 * sqrt(1.25e-4) * (1e-5)^1.5 = 2.357e-3 N (hand computed).
        let expect = 4.0 / 3.0 * 5.0e6 * 1.25e-4f64.sqrt() * 1e-5f64.powf(1.5);
        assert!((out.force.x + expect).abs() < 1e-12 * expect.max(1.0));
        assert!((expect - 2.357_022_6e-3).abs() < 1e-9);
    }
    /// Model C rolling resistance: under a constant relative rolling rate the torque grows
    /// linearly, M = k_r ω Δt per step with k_r = 2.25 Sn (μr R*)², Sn = 2E*√(R*δ) (hand
    /// formula), opposes the rolling, stops at μr R* Fn, and — the reason model A was dropped —
    /// stays put (no sign flip) once the rolling stops.
    #[test]
    fn rolling_spring_grows_caps_and_holds_at_rest() {
        let pair = PairConstants {
            e_star: 5.0e7,
            g_star: 2.0e7,
            beta: 0.0,
            friction: 0.5,
            rolling_friction: 0.05,
            ..PairConstants::default()
        };
        let (r_star, overlap, dt, w) = (1.25e-4, 1e-5, 1e-7, 2.0);
        let mut c = ContactInput {
            overlap,
            normal: Vec3::new(1.0, 0.0, 0.0),
            v_rel: Vec3::ZERO,
            omega_rel: Vec3::new(0.0, 0.0, w),
            r_star,
            m_star: 1e-8,
            pair: &pair,
            dt,
            viscous: false,
        };
        let sn = 2.0 * pair.e_star * (r_star * overlap).sqrt();
        let mr = pair.rolling_friction * r_star;
        let kr = 2.25 * sn * mr * mr;
        let fn_el = 2.0 / 3.0 * sn * overlap;
        let limit = mr * fn_el;
        let (mut xi, mut roll) = (Vec3::ZERO, Vec3::ZERO);
        let o = contact_force(ContactLaw::HertzMindlin, &c, &mut xi, &mut roll);
        let first = kr * w * dt;
        assert!(first < limit, "one step stays below the cap");
        assert!(
            (o.rolling_torque.z + first).abs() < 1e-12 * first,
            "{:?}",
            o.rolling_torque
        );
        assert_eq!((o.rolling_torque.x, o.rolling_torque.y), (0.0, 0.0));
        // Steps to the cap: ceil(limit / first); after them the torque is exactly the cap.
        let n_cap = (limit / first).ceil() as usize;
        let mut last = o.rolling_torque;
        for _ in 0..n_cap + 10 {
            last = contact_force(ContactLaw::HertzMindlin, &c, &mut xi, &mut roll).rolling_torque;
        }
        assert!(
            (last.z + limit).abs() < 1e-12 * limit,
            "capped at μr R* Fn: {last:?} vs {limit}"
        );
        // At rest the stored torque holds (static rolling resistance), with no sign flips.
        c.omega_rel = Vec3::ZERO;
        for _ in 0..100 {
            let m = contact_force(ContactLaw::HertzMindlin, &c, &mut xi, &mut roll).rolling_torque;
            assert_eq!(m, last);
        }
        // Rolling back unloads it along the same spring.
        c.omega_rel = Vec3::new(0.0, 0.0, -w);
        let m = contact_force(ContactLaw::HertzMindlin, &c, &mut xi, &mut roll).rolling_torque;
        assert!((m.z - (last.z + first)).abs() < 1e-12 * limit);
        // Without rolling friction there is no torque and no stored state.
        let none = PairConstants {
            rolling_friction: 0.0,
            ..pair
        };
        c.pair = &none;
        let m = contact_force(ContactLaw::HertzMindlin, &c, &mut xi, &mut roll).rolling_torque;
        assert_eq!((m, roll), (Vec3::ZERO, Vec3::ZERO));
    }
}
