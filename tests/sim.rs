//! The bonded-particle DEM: physics checks on small systems against analytic values, the
//! time-step guard, determinism, the shear test and calibration from the CLI, geometry files
//! and bad input.

use std::path::{Path, PathBuf};

use cutface::experiment;
use cutface::experiment::ScenarioFile;
use cutface::sim::{
    self, BondParams, Material, MaterialTable, ParticleId, Particles, SimParams, Stepper, System,
    Vec3,
};

use crate::util;

const R: f64 = 2.5e-4;

fn scenarios() -> PathBuf {
    util::fixtures().join("scenarios")
}

/// A material table with the given tissue material for all layers and default bonds.
fn table(m: Material, bonds: BondParams) -> MaterialTable {
    MaterialTable::new(vec![m, m, m, Material::steel()], [bonds; 3])
}

fn undamped(dt: f64) -> SimParams {
    SimParams {
        dt_s: dt,
        viscous_damping: false,
        local_damping: 0.0,
        ..SimParams::default()
    }
}

/// Two equal spheres colliding head on at relative speed `v`; returns (contact duration s,
/// coefficient of restitution).
fn impact(m: Material, params: SimParams, v: f64) -> (f64, f64) {
    let mut p = Particles::default();
    p.push(1, Vec3::new(0.0, 0.0, 0.0), R, m.density_kg_m3, 0);
    p.push(
        2,
        Vec3::new(2.0 * R + 1e-7, 0.0, 0.0),
        R,
        m.density_kg_m3,
        0,
    );
    p.vel[0] = Vec3::new(0.5 * v, 0.0, 0.0);
    p.vel[1] = Vec3::new(-0.5 * v, 0.0, 0.0);
    let mut sys = System::new(p, table(m, BondParams::default()), params);
    let mut st = Stepper::new(1).unwrap();
    let mut steps_in_contact = 0u64;
    for _ in 0..200_000 {
        st.step(&mut sys).unwrap();
        let d = (sys.particles.pos[1] - sys.particles.pos[0]).norm();
        if d < 2.0 * R {
            steps_in_contact += 1;
        } else if steps_in_contact > 0 {
            break;
        }
    }
    let v_after = (sys.particles.vel[1] - sys.particles.vel[0]).x;
    (steps_in_contact as f64 * params.dt_s, v_after / v)
}

#[test]
fn hertz_impact_duration_and_restitution_match_analytic() {
    let m = Material {
        restitution: 1.0,
        ..Material::default()
    };
    let v = 0.2;
    // Hertz (Johnson, Contact Mechanics §11.4): δmax = (15 m* v² / (16 E* √R*))^(2/5),
    // t_c = 2.9432 δmax / v, e = 1 for elastic spheres.
    let e_star = m.youngs_modulus_pa / (2.0 * (1.0 - m.poisson_ratio.powi(2)));
    let mass = m.density_kg_m3 * 4.0 / 3.0 * std::f64::consts::PI * R.powi(3);
    let (m_star, r_star) = (0.5 * mass, 0.5 * R);
    let dmax = (15.0 * m_star * v * v / (16.0 * e_star * r_star.sqrt())).powf(0.4);
    let tc = 2.9432 * dmax / v;
    let (t, e) = impact(m, undamped(tc / 2000.0), v);
    assert!(
        (t - tc).abs() < 0.02 * tc,
        "duration {t:.4e} s vs Hertz {tc:.4e} s"
    );
    assert!((e - 1.0).abs() < 0.02, "restitution {e}");

    // Damped (EDEM dashpot −2√(5/6)β√(Sn m*) v): the reference is the 1-D contact ODE
    // m* δ'' = −(4/3)E*√R* δ^1.5 − 2√(5/6)β√(2E*√(R*δ) m*) δ' integrated by RK4 at 1/20 of the
    // DEM step (no DEM code involved).
    let m = Material {
        restitution: 0.5,
        ..Material::default()
    };
    let beta = sim::beta_from_restitution(0.5);
    let dt_ref = tc / 40_000.0;
    let acc = |d: f64, dv: f64| -> f64 {
        if d <= 0.0 {
            return 0.0;
        }
        let sn = 2.0 * e_star * (r_star * d).sqrt();
        (-(4.0 / 3.0) * e_star * r_star.sqrt() * d.powf(1.5)
            + 2.0 * (5.0f64 / 6.0).sqrt() * beta * (sn * m_star).sqrt() * dv)
            / m_star
    };
    let (mut d, mut dv, mut t_ref) = (0.0f64, v, 0.0);
    loop {
        let k1 = (dv, acc(d, dv));
        let k2 = (
            dv + 0.5 * dt_ref * k1.1,
            acc(d + 0.5 * dt_ref * k1.0, dv + 0.5 * dt_ref * k1.1),
        );
        let k3 = (
            dv + 0.5 * dt_ref * k2.1,
            acc(d + 0.5 * dt_ref * k2.0, dv + 0.5 * dt_ref * k2.1),
        );
        let k4 = (
            dv + dt_ref * k3.1,
            acc(d + dt_ref * k3.0, dv + dt_ref * k3.1),
        );
        d += dt_ref / 6.0 * (k1.0 + 2.0 * k2.0 + 2.0 * k3.0 + k4.0);
        dv += dt_ref / 6.0 * (k1.1 + 2.0 * k2.1 + 2.0 * k3.1 + k4.1);
        t_ref += dt_ref;
        if d <= 0.0 {
            break;
        }
    }
    let e_ref = -dv / v;
    let params = SimParams {
        viscous_damping: true,
        ..undamped(tc / 2000.0)
    };
    let (t, e) = impact(m, params, v);
    assert!(
        (e - e_ref).abs() < 0.02 * e_ref,
        "restitution {e:.4} vs ODE {e_ref:.4}"
    );
    assert!(
        (t - t_ref).abs() < 0.02 * t_ref,
        "duration {t:.4e} vs ODE {t_ref:.4e}"
    );
}

#[test]
fn linear_spring_dashpot_restitution_is_exactly_e() {
    // Linear law with the exact dashpot 2|β|√(k m*): e_measured = e, t_c = π/ω_d with
    // ω_d = √(k/m*)·√(1−β²) (standard damped oscillator, e.g. Schwager & Pöschel 2007).
    let m = Material {
        restitution: 0.6,
        ..Material::default()
    };
    let k = 500.0;
    let mass = m.density_kg_m3 * 4.0 / 3.0 * std::f64::consts::PI * R.powi(3);
    let beta = sim::beta_from_restitution(0.6);
    let wd = (k / (0.5 * mass)).sqrt() * (1.0 - beta * beta).sqrt();
    let tc = std::f64::consts::PI / wd;
    let params = SimParams {
        contact_law: sim::ContactLaw::Linear {
            normal_stiffness_n_m: k,
            shear_stiffness_n_m: 0.4 * k,
        },
        viscous_damping: true,
        ..undamped(tc / 2000.0)
    };
    let (t, e) = impact(m, params, 0.1);
    assert!((e - 0.6).abs() < 0.02 * 0.6, "restitution {e}");
    assert!((t - tc).abs() < 0.02 * tc, "duration {t:.4e} vs {tc:.4e}");
}

#[test]
fn bonded_pair_in_tension_breaks_at_sigma_c_times_area() {
    let bp = BondParams::default();
    let m = Material::default();
    let mut p = Particles::default();
    p.push(1, Vec3::ZERO, R, 1000.0, 0);
    p.push(2, Vec3::new(2.0 * R, 0.0, 0.0), R, 1000.0, 0);
    p.fixed[0] = true;
    p.fixed[1] = true;
    p.vel[1] = Vec3::new(1e-2, 0.0, 0.0); // the clamp pulls at 10 mm/s
    let mut sys = System::new(p, table(m, bp), undamped(1e-7));
    sys.add_bond(ParticleId(0), ParticleId(1), 1.0);
    let mut st = Stepper::new(1).unwrap();
    let mut max_force: f64 = 0.0;
    while sys.broken.is_empty() && sys.steps < 2_000_000 {
        st.step(&mut sys).unwrap();
        if sys.bonds.state.intact(0) {
            max_force = max_force.max(sys.bonds.state.get(0).normal_force);
        }
    }
    let expect = bp.normal_strength_pa * std::f64::consts::PI * R * R;
    assert_eq!(sys.broken.len(), 1);
    assert_eq!(sys.broken[0].mode, sim::BreakMode::Tensile);
    let f = sys.broken[0].normal_force_n;
    assert!(
        (f - expect).abs() < 0.01 * expect,
        "broke at {f} N, σc·A = {expect} N"
    );
    assert!(max_force <= expect, "carried {max_force} N > σc·A");
    // The energy it released: pure tension, so F²/(2·k̄n·A) with F the force at failure
    // (hand-computed from the bond law; ≈ (σc·A)²/(2·k̄n·A) = 2.87e-9 J for the defaults).
    let a = std::f64::consts::PI * R * R;
    let e_ref = f * f / (2.0 * bp.normal_stiffness_n_m3 * a);
    let e = sys.broken[0].energy_j;
    assert!(
        (e - e_ref).abs() < 1e-3 * e_ref,
        "released {e} J vs F²/(2 k̄n A) = {e_ref} J"
    );
    assert!(e > 0.0);
}

/// Local damping's work: a free sphere pushed by a constant force F with damping α moves
/// under (1 − α)·F, so its kinetic energy is (1 − α)·F·d and the damping takes α·F·d: their
/// ratio α/(1 − α) (hand-computed; the first half-step, at v = 0, is undamped: O(1/N)).
#[test]
fn local_damping_takes_alpha_of_the_work_of_a_steady_push() {
    let m = Material::default();
    let mut p = Particles::default();
    p.push(1, Vec3::ZERO, R, 1000.0, 0);
    p.ext_force[0] = Vec3::new(1e-6, 0.0, 0.0);
    let alpha = 0.3;
    let params = SimParams {
        local_damping: alpha,
        gravity_m_s2: Vec3::ZERO,
        ..undamped(1e-6)
    };
    let mut sys = System::new(p, table(m, BondParams::default()), params);
    let mut st = Stepper::new(1).unwrap();
    st.steps(&mut sys, 10_000).unwrap();
    let ke = sys.particles.kinetic_energy();
    let w = sys.local_damping_work_j;
    let ratio = w / ke;
    let expect = alpha / (1.0 - alpha);
    assert!(
        (ratio - expect).abs() < 2e-3 * expect,
        "damping work {w} J, kinetic {ke} J: ratio {ratio} vs α/(1 − α) = {expect}"
    );
    // Work of the force = F·d = kinetic + damping.
    let d = sys.particles.pos[0].x;
    let fd = 1e-6 * d;
    assert!(
        (ke + w - fd).abs() < 2e-3 * fd,
        "{ke} + {w} J vs F·d = {fd} J"
    );
}

/// A bond between two spheres of radius R, the second at `2R·n`, pulled along `n` at 50 mm/s
/// with the force criterion and no moments, until it breaks; the tensile force at failure, N.
fn breaking_force_along(n: Vec3, bp: BondParams) -> f64 {
    breaking_force_at(n, bp, 5e-2).0
}

/// [`breaking_force_along`] at `speed` m/s; also the bond's length at failure, m.
fn breaking_force_at(n: Vec3, bp: BondParams, speed: f64) -> (f64, f64) {
    let m = Material::default();
    let mut p = Particles::default();
    p.push(1, Vec3::ZERO, R, 1000.0, 0);
    p.push(2, n * (2.0 * R), R, 1000.0, 0);
    p.fixed[0] = true;
    p.fixed[1] = true;
    p.vel[1] = n * speed;
    let params = SimParams {
        break_criterion: sim::BreakCriterion::Force,
        ..undamped(1e-7)
    };
    let bp = BondParams {
        moments: false,
        ..bp
    };
    let mut sys = System::new(p, table(m, bp), params);
    sys.add_bond(ParticleId(0), ParticleId(1), 1.0);
    let mut st = Stepper::new(1).unwrap();
    while sys.broken.is_empty() && sys.steps < 2_000_000 {
        st.step(&mut sys).unwrap();
    }
    assert_eq!(sys.broken.len(), 1, "{n:?}: did not break");
    assert_eq!(sys.broken[0].mode, sim::BreakMode::Tensile);
    let len = (sys.particles.pos[1] - sys.particles.pos[0]).norm();
    (sys.broken[0].normal_force_n, len)
}

/// Rate-dependent strength: a bond pulled apart at speed v deforms at ε̇ = v/L and breaks at
/// σc·πR²·(1 + C·ln(ε̇/ε̇₀)) above the reference rate ε̇₀, at σc·πR² below it. By hand with
/// C = 0.2, ε̇₀ = 1 /s: at 50 mm/s the bond (L₀ = 0.5 mm) is g·σc/(k̄n·L₀) = g·13.5 % longer
/// at failure, so solving g = 1 + 0.2·ln(v/(L₀·(1 + 0.135·g))) it deforms at ≈ 79.7 /s and
/// breaks at ×1.876; at 5 mm/s at ≈ 8.39 /s, ×1.425; with ε̇₀ =
/// 1000 /s (above both rates) at σc·πR², as with C = 0. The factor is taken from the length at
/// failure, so the bound (0.1 %) is the step's force increment, as in the direction test.
#[test]
fn a_bond_pulled_faster_breaks_at_the_rate_factor_times_sigma_c_area() {
    let n = Vec3::new(1.0, 0.0, 0.0);
    let bp = BondParams {
        rate_strength_coeff: 0.2,
        rate_reference_per_s: 1.0,
        ..BondParams::default()
    };
    let static_f = bp.normal_strength_pa * std::f64::consts::PI * R * R;
    let mut seen = Vec::new();
    for speed in [5e-2, 5e-3] {
        let (f, len) = breaking_force_at(n, bp, speed);
        let g = 1.0 + 0.2 * (speed / len / 1.0).ln();
        println!(
            "{speed} m/s: rate {:.1} /s, broke at {f:.6} N vs {g:.4}·σc·πR² = {:.6} N",
            speed / len,
            g * static_f
        );
        assert!(
            (f - g * static_f).abs() < 1e-3 * g * static_f,
            "{speed} m/s: broke at {f} N, expected {} N",
            g * static_f
        );
        seen.push(g);
    }
    assert!(
        (seen[0] - 1.876).abs() < 0.002 && (seen[1] - 1.425).abs() < 0.002,
        "{seen:?}"
    );
    // Below the reference rate, and without the coefficient: the static strength.
    for bp in [
        BondParams {
            rate_reference_per_s: 1000.0,
            ..bp
        },
        BondParams::default(),
    ] {
        let (f, _) = breaking_force_at(n, bp, 5e-2);
        assert!((f - static_f).abs() < 1e-3 * static_f, "{f} vs {static_f}");
    }
}

/// Transversely isotropic bonds: with `axial_strength_ratio` = 3 a bond along the stalk axis
/// (+Z) breaks at 3·σc·πR_B², one across it (X, Y) at σc·πR_B², one at 45° at (1 + 2·½)·σc·πR_B²
/// = 2·σc·πR_B². By hand: σc = 1.352 MPa, R_B = R = 0.25 mm, σc·πR² = 0.265 46 N. A step adds
/// k̄n·πR²·v·dt = 2.0e-5 N (7.4e-5 of the across value), so the bound is 0.1 %.
#[test]
fn a_bond_along_the_stalk_axis_breaks_at_the_axial_strength_ratio_times_sigma_c_area() {
    let bp = BondParams {
        axial_strength_ratio: 3.0,
        ..BondParams::default()
    };
    let across = bp.normal_strength_pa * std::f64::consts::PI * R * R;
    assert!((across - 0.265_46).abs() < 1e-5, "{across}");
    let h = std::f64::consts::FRAC_1_SQRT_2;
    for (n, factor) in [
        (Vec3::new(1.0, 0.0, 0.0), 1.0),
        (Vec3::new(0.0, 1.0, 0.0), 1.0),
        (Vec3::new(0.0, 0.0, 1.0), 3.0),
        (Vec3::new(h, 0.0, h), 2.0),
    ] {
        let f = breaking_force_along(n, bp);
        let expect = factor * across;
        println!(
            "bond along {n:?}: broke at {f:.6} N vs {factor}·σc·πR² = {expect:.6} N ({:+.4} %)",
            100.0 * (f - expect) / expect
        );
        assert!(
            (f - expect).abs() < 1e-3 * expect,
            "{n:?}: broke at {f} N, expected {factor}·σc·A = {expect} N"
        );
    }
    // The default ratio (1): the same force along the axis as across it.
    let iso = breaking_force_along(Vec3::new(0.0, 0.0, 1.0), BondParams::default());
    assert!((iso - across).abs() < 1e-3 * across, "{iso} vs {across}");
}

/// The stiffer axial bonds shorten the stable step: a pair bonded along +Z with
/// `axial_stiffness_ratio` = 4 has twice the bond network's frequency, so half the bond step
/// (the dashpots scale with √k too, so the damping ratio is the same); across (X) it is
/// unchanged.
#[test]
fn the_bond_time_step_follows_the_axial_stiffness() {
    let step = |n: Vec3, ratio: f64| {
        let bp = BondParams {
            axial_stiffness_ratio: ratio,
            ..BondParams::default()
        };
        let mut p = Particles::default();
        p.push(1, Vec3::ZERO, R, 1000.0, 0);
        p.push(2, n * (2.0 * R), R, 1000.0, 0);
        let mut sys = System::new(p, table(Material::default(), bp), SimParams::default());
        sys.add_bond(ParticleId(0), ParticleId(1), 1.0);
        sim::time_step_limits(&sys).bond_s
    };
    let (z, x) = (Vec3::new(0.0, 0.0, 1.0), Vec3::new(1.0, 0.0, 0.0));
    let base = step(z, 1.0);
    let r = step(z, 4.0) / base;
    println!("bond step along +Z, stiffness ratio 4 / ratio 1: {r:.5} (hand 0.5)");
    assert!((r - 0.5).abs() < 0.01, "along the axis: {r}");
    assert_eq!(step(x, 4.0), step(x, 1.0));
}

#[test]
fn bonded_cantilever_deflects_as_euler_bernoulli() {
    // 11 touching spheres in a line, the first clamped, a tip load P. Effective beam: E = k̄n·2r,
    // I = πR_B⁴/4, L = 10·2r; Euler–Bernoulli tip deflection P L³ / (3 E I).
    let bp = BondParams::default();
    let m = Material::default();
    let n = 11;
    let mut p = Particles::default();
    for k in 0..n {
        p.push(
            k as u64 + 1,
            Vec3::new(2.0 * R * k as f64, 0.0, 0.0),
            R,
            1000.0,
            0,
        );
    }
    p.fixed[0] = true;
    let load = 1e-4;
    p.ext_force[n - 1] = Vec3::new(0.0, 0.0, -load);
    let mut params = undamped(1.0);
    params.viscous_damping = true;
    params.local_damping = 0.7;
    let mut sys = System::new(p, table(m, bp), params);
    sys.form_bonds(&sim::BondFormation {
        contact_radius_factor: 1.01,
        ..Default::default()
    });
    assert_eq!(sys.bonds.len(), n - 1);
    sys.params.dt_s = 0.5 * sim::time_step_limits(&sys).limit_s();
    let mut st = Stepper::new(1).unwrap();
    let mut last = 0.0;
    for _ in 0..400 {
        st.steps(&mut sys, 500).unwrap();
        let z = sys.particles.pos[n - 1].z;
        if (z - last).abs() < 1e-6 * z.abs() {
            break;
        }
        last = z;
    }
    let defl = -sys.particles.pos[n - 1].z;
    let e_eff = bp.normal_stiffness_n_m3 * 2.0 * R;
    let i = std::f64::consts::PI * R.powi(4) / 4.0;
    let l = 2.0 * R * (n - 1) as f64;
    let eb = load * l.powi(3) / (3.0 * e_eff * i);
    assert!(
        (defl - eb).abs() < 0.15 * eb,
        "tip deflection {defl:.4e} m vs Euler–Bernoulli {eb:.4e} m"
    );
}

/// A cubic lattice of spheres `k`³, spacing `gap_factor`·2r, bonded to nearest neighbours,
/// time step `dt_fraction` of the stability limit.
fn lattice(k: usize, gap_factor: f64, params: SimParams, m: Material, dt_fraction: f64) -> System {
    let mut p = Particles::default();
    let a = 2.0 * R * gap_factor;
    for x in 0..k {
        for y in 0..k {
            for z in 0..k {
                let tag = (p.len() + 1) as u64;
                p.push(
                    tag,
                    Vec3::new(a * x as f64, a * y as f64, a * z as f64),
                    R,
                    1000.0,
                    0,
                );
            }
        }
    }
    let strong = BondParams {
        normal_strength_pa: 1e12,
        shear_strength_pa: 1e12,
        ..BondParams::default()
    };
    let mut sys = System::new(p, table(m, strong), params);
    sys.form_bonds(&sim::BondFormation {
        contact_radius_factor: gap_factor * 1.05,
        ..Default::default()
    });
    sys.params.dt_s = dt_fraction * sim::time_step_limits(&sys).limit_s();
    sys
}

fn jiggle(sys: &mut System, v: f64, seed: u64) {
    use rand::{Rng, SeedableRng};
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    for i in 0..sys.particles.len() {
        sys.particles.vel[i] = Vec3::new(
            rng.gen_range(-v..v),
            rng.gen_range(-v..v),
            rng.gen_range(-v..v),
        );
        sys.particles.omega[i] = Vec3::new(
            rng.gen_range(-1.0..1.0),
            rng.gen_range(-1.0..1.0),
            rng.gen_range(-1.0..1.0),
        ) * (v / R);
    }
}

#[test]
fn undamped_bonded_cluster_conserves_energy_over_ten_thousand_steps() {
    let m = Material {
        restitution: 1.0,
        ..Material::default()
    };
    let mut sys = lattice(4, 1.02, undamped(1.0), m, 0.1);
    jiggle(&mut sys, 1e-3, 11);
    let e0 = sys.energy().total_j();
    let mut st = Stepper::new(2).unwrap();
    let mut worst: f64 = 0.0;
    for _ in 0..100 {
        st.steps(&mut sys, 100).unwrap();
        worst = worst.max((sys.energy().total_j() - e0).abs() / e0);
    }
    assert_eq!(sys.steps, 10_000);
    assert!(sys.broken.is_empty());
    assert!(sys.energy().bond_j > 0.01 * e0, "the bonds must be loaded");
    assert!(worst < 0.005, "energy drift {:.3} %", 100.0 * worst);
}

#[test]
fn momentum_is_conserved_without_walls() {
    let m = Material {
        rolling_friction: 0.0,
        ..Material::default()
    };
    let params = SimParams {
        dt_s: 1.0,
        viscous_damping: false,
        local_damping: 0.0,
        ..SimParams::default()
    };
    let mut sys = lattice(4, 1.0, params, m, 0.3);
    // Two halves thrown at each other hard enough to make contacts and break bonds.
    // Strength below the bonds' oscillation load (about kn·A·v/ω ≈ 5 mN here).
    let weak = BondParams {
        normal_strength_pa: 1e4,
        shear_strength_pa: 1e4,
        ..BondParams::default()
    };
    sys.materials.bonds = vec![weak; 3];
    jiggle(&mut sys, 0.3, 5);
    let p0 = sys.particles.momentum();
    let l0 = sys.particles.angular_momentum();
    let scale_p: f64 = (0..sys.particles.len())
        .map(|i| sys.particles.mass[i] * sys.particles.vel[i].norm())
        .sum();
    let scale_l: f64 = (0..sys.particles.len())
        .map(|i| sys.particles.pos[i].norm() * sys.particles.mass[i] * sys.particles.vel[i].norm())
        .sum();
    let mut st = Stepper::new(2).unwrap();
    st.steps(&mut sys, 3000).unwrap();
    assert!(
        !sys.broken.is_empty(),
        "the test should break bonds (dt {:e}, bonds {}, max Fn {:e})",
        sys.params.dt_s,
        sys.bonds.len(),
        sys.bonds
            .state
            .iter()
            .map(|s| s.normal_force.abs())
            .fold(0.0, f64::max)
    );
    let dp = (sys.particles.momentum() - p0).norm();
    let dl = (sys.particles.angular_momentum() - l0).norm();
    assert!(
        dp < 1e-12 * scale_p,
        "momentum changed by {dp:e} (scale {scale_p:e})"
    );
    assert!(
        dl < 1e-9 * scale_l,
        "angular momentum changed by {dl:e} (scale {scale_l:e})"
    );
}

#[test]
fn time_step_guard_rejects_an_unstable_step() {
    let sys = lattice(3, 1.0, undamped(1.0), Material::default(), 0.3);
    let lim = sim::time_step_limits(&sys);
    assert!(sim::check_time_step(0.9 * lim.limit_s(), &lim).is_ok());
    let e = sim::check_time_step(1.5 * lim.limit_s(), &lim)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("stability limit") && e.contains("simulation.dt_s"),
        "{e}"
    );
    // The same through a scenario file.
    let dir = tempfile::tempdir().unwrap();
    let f = dir.path().join("s.toml");
    std::fs::write(&f, "[simulation]\ndt_s = 1.0e-3\n[shear]\n").unwrap();
    let sf = ScenarioFile::load(&f).unwrap();
    let e = experiment::prepare(&sf.scenario, dir.path())
        .unwrap_err()
        .to_string();
    assert!(e.contains("stability limit"), "{e}");
}

fn small_shear() -> (ScenarioFile, PathBuf) {
    let path = scenarios().join("shear_small.toml");
    (ScenarioFile::load(&path).unwrap(), scenarios())
}

fn positions_bits(sys: &System) -> Vec<u64> {
    sys.particles
        .pos
        .iter()
        .flat_map(|p| [p.x.to_bits(), p.y.to_bits(), p.z.to_bits()])
        .collect()
}

#[test]
fn shear_run_is_bitwise_repeatable_and_independent_of_thread_count() {
    let (sf, base) = small_shear();
    let run = |threads: usize| {
        let mut prep = experiment::prepare(&sf.scenario, &base).unwrap();
        let mut st = Stepper::new(threads).unwrap();
        st.steps(&mut prep.system, 6000).unwrap();
        (
            positions_bits(&prep.system),
            prep.system.broken.len(),
            prep.system.walls[0].reaction.force.x.to_bits(),
        )
    };
    let a = run(2);
    assert_eq!(a, run(2), "two runs at 2 threads differ");
    assert_eq!(a, run(1), "1 and 2 threads differ");
}

#[test]
fn non_finite_state_stops_cleanly_and_names_the_particle() {
    let mut p = Particles::default();
    p.push(7, Vec3::ZERO, R, 1000.0, 0);
    p.push(8, Vec3::new(1e-2, 0.0, 0.0), R, 1000.0, 0);
    p.ext_force[1] = Vec3::new(f64::NAN, 0.0, 0.0);
    let mut sys = System::new(
        p,
        table(Material::default(), BondParams::default()),
        undamped(1e-7),
    );
    let mut st = Stepper::new(1).unwrap();
    let before = sys.particles.pos.clone();
    let e = st.step(&mut sys).unwrap_err();
    assert_eq!(e.particles, vec![ParticleId(1)]);
    assert_eq!(sys.steps, 0);
    assert_eq!(sys.particles.pos, before);
    assert!(e.to_error(&sys).to_string().contains("id 8"));
}

fn run_ok(dir: &Path, args: &[&str]) -> std::process::Output {
    let o = util::run_in(dir, args);
    assert!(o.status.success(), "{}", util::text(&o));
    o
}

#[test]
fn simulate_writes_force_summary_snapshots_and_bond_log() {
    let dir = tempfile::tempdir().unwrap();
    let cfg = scenarios().join("shear_small.toml");
    let o = run_ok(
        dir.path(),
        &[
            "simulate",
            "--config",
            cfg.to_str().unwrap(),
            "--out",
            "out",
            "--progress-every",
            "0",
        ],
    );
    let out = dir.path().join("out");
    let force = cutface::table::Table::read_csv(&out.join("force.csv")).unwrap();
    for c in [
        "time_s",
        "travel_m",
        "force_n",
        "blade_fx_n",
        "clamp_fx_n",
        "bonds_broken",
    ] {
        force.require(c).unwrap();
    }
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    let peak = summary["result"]["peak_force_n"].as_f64().unwrap();
    assert!(peak > 0.0);
    // Not a terminal: progress lines on stderr (every sample with --progress-every 0), with the
    // simulated time, the force so far and an ETA; the last names the run's peak wall force,
    // which is at least the blade's peak (the clamps carry the same load).
    let err = String::from_utf8_lossy(&o.stderr);
    let lines = util::progress_lines(&err, "progress: t = ", 10);
    let last_peak: f64 = lines
        .last()
        .unwrap()
        .split("(peak ")
        .nth(1)
        .unwrap()
        .split(' ')
        .next()
        .unwrap()
        .parse()
        .unwrap();
    assert!(
        last_peak >= 0.99 * peak,
        "progress peak {last_peak} vs blade peak {peak}"
    );
    assert!(summary["result"]["particle_steps_per_s"].as_f64().unwrap() > 0.0);
    assert!(summary["result"]["timers"]["bonds"].as_f64().is_some());
    let broken = cutface::table::Table::read_csv(&out.join("broken_bonds.csv")).unwrap();
    assert!(!broken.rows.is_empty(), "the blade should break bonds");
    // LAMMPS dump custom: header items and one line per atom; bonds dump matches its ids.
    let dump = std::fs::read_to_string(out.join("particles.dump")).unwrap();
    assert!(dump.starts_with("ITEM: UNITS\nsi\nITEM: TIME\n"));
    assert!(dump.contains("ITEM: BOX BOUNDS ff ff ff\n"));
    assert!(dump.contains("ITEM: ATOMS id type x y z radius vx vy vz"));
    let natoms: usize = dump
        .lines()
        .skip_while(|l| *l != "ITEM: NUMBER OF ATOMS")
        .nth(1)
        .unwrap()
        .parse()
        .unwrap();
    let bonds = std::fs::read_to_string(out.join("bonds.dump")).unwrap();
    assert!(bonds.contains("ITEM: ENTRIES batom1 batom2 btype\n"));
    let last = bonds
        .rsplit("ITEM: ENTRIES batom1 batom2 btype\n")
        .next()
        .unwrap();
    for l in last.lines() {
        let f: Vec<usize> = l.split_whitespace().map(|x| x.parse().unwrap()).collect();
        assert!(
            f[0] >= 1 && f[0] <= natoms && f[1] >= 1 && f[1] <= natoms && (1..=3).contains(&f[2]),
            "{l}"
        );
    }
    assert!(out.join("particles.pvd").exists());
    assert!(std::fs::read_dir(out.join("vtp")).unwrap().count() >= 4);
}

#[test]
fn calibrate_reaches_a_target_and_writes_the_toml() {
    let dir = tempfile::tempdir().unwrap();
    let cfg = scenarios().join("shear_small.toml");
    // A reachable target above the small stalk's own peak: first run the shipped strengths to
    // learn the peak. (The 216-sphere stalk's peak rises in steps with the strengths — one
    // bond more or less — so a target far up, e.g. 1.6×, can sit in a gap between steps.)
    let sf = ScenarioFile::load(&cfg).unwrap();
    let mut prep = experiment::prepare(&sf.scenario, &scenarios()).unwrap();
    let r = experiment::run(
        &mut prep,
        experiment::RunOptions::from_scenario(&sf.scenario),
    )
    .unwrap();
    let target = format!("{:.4}", 1.2 * r.peak_force_n);
    let o = run_ok(
        dir.path(),
        &[
            "calibrate",
            "--config",
            cfg.to_str().unwrap(),
            "--target-force",
            &target,
            "--tolerance",
            "0.05",
            "--out",
            "cal",
        ],
    );
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(text.contains("converged after"), "{text}");
    let cal = ScenarioFile::load(&dir.path().join("cal/calibrated.toml")).unwrap();
    let s =
        cal.scenario.bonds.el_el.normal_strength_pa / sf.scenario.bonds.el_el.normal_strength_pa;
    assert!(s > 1.0, "strengths should go up, factor {s}");
    assert!(
        cutface::table::Table::read_csv(&dir.path().join("cal/calibration.csv"))
            .unwrap()
            .rows
            .len()
            >= 2
    );
}

#[test]
fn speed_check_reports_both_peaks() {
    let dir = tempfile::tempdir().unwrap();
    let cfg = scenarios().join("shear_small.toml");
    let o = util::run_in(
        dir.path(),
        &[
            "simulate",
            "--config",
            cfg.to_str().unwrap(),
            "--speed-check",
            "--out",
            "sc",
        ],
    );
    assert!(
        matches!(o.status.code(), Some(0) | Some(1)),
        "{}",
        util::text(&o)
    );
    let v: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(dir.path().join("sc/speed_check.json")).unwrap(),
    )
    .unwrap();
    assert!(v["peak_n"].as_f64().unwrap() > 0.0 && v["peak_half_n"].as_f64().unwrap() > 0.0);
}

#[test]
fn geometry_from_lammps_data_and_table_runs() {
    for cfg in ["geometry_lammps.toml", "geometry_table.toml"] {
        let dir = tempfile::tempdir().unwrap();
        let path = scenarios().join(cfg);
        run_ok(
            dir.path(),
            &[
                "simulate",
                "--config",
                path.to_str().unwrap(),
                "--out",
                "out",
            ],
        );
        let s: serde_json::Value = serde_json::from_str(
            &std::fs::read_to_string(dir.path().join("out/summary.json")).unwrap(),
        )
        .unwrap();
        assert_eq!(s["result"]["particles"].as_u64().unwrap(), 12, "{cfg}");
        assert_eq!(s["result"]["bonds_initial"].as_u64().unwrap(), 11, "{cfg}");
        assert_eq!(s["result"]["status"]["status"], "completed");
    }
}

/// Runs `simulate` on a scenario written to a temp dir (plus extra files) and returns stderr.
fn bad(scenario: &str, files: &[(&str, &str)]) -> String {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("s.toml"), scenario).unwrap();
    for (name, text) in files {
        std::fs::write(dir.path().join(name), text).unwrap();
    }
    let o = util::run_in(
        dir.path(),
        &["simulate", "--config", "s.toml", "--out", "out"],
    );
    assert_eq!(o.status.code(), Some(2), "{}", util::text(&o));
    assert!(!dir.path().join("out/force.csv").exists());
    String::from_utf8_lossy(&o.stderr).into_owned()
}

#[test]
fn bad_input_is_refused_before_the_run_with_a_clear_message() {
    let e = bad("[simulation]\nthreds = 2\n", &[]);
    assert!(e.contains("s.toml") && e.contains("threds"), "{e}");
    let e = bad("[materials.ip]\npoisson_ratio = 0.5\n", &[]);
    assert!(e.contains("materials.ip.poisson_ratio"), "{e}");
    let e = bad("[materials.el1]\ndensity_kg_m3 = 0.0\n", &[]);
    assert!(e.contains("materials.el1.density_kg_m3"), "{e}");
    let e = bad("[bonds.el_el]\naxial_strength_ratio = 0\n", &[]);
    assert!(e.contains("bonds.el_el.axial_strength_ratio"), "{e}");
    assert_eq!(e.trim().lines().count(), 1, "{e}");
    let e = bad("[bonds.el_ip]\nrate_strength_coeff = -0.1\n", &[]);
    assert!(e.contains("bonds.el_ip.rate_strength_coeff"), "{e}");
    let e = bad("[bonds.el_el]\nrate_reference_per_s = 0\n", &[]);
    assert!(e.contains("bonds.el_el.rate_reference_per_s"), "{e}");
    let e = bad("[bonds.ip_ip]\naxial_stiffness_ratio = -1.0\n", &[]);
    assert!(e.contains("bonds.ip_ip.axial_stiffness_ratio"), "{e}");
    assert_eq!(e.trim().lines().count(), 1, "{e}");
    let e = bad("[bonds]\nradius_multiplier = 1.5\n", &[]);
    assert!(
        e.contains("bonds.radius_multiplier") && e.contains("larger than the particle"),
        "{e}"
    );
    let e = bad(
        "[stalk.el1]\nsphere_diameter_m = -0.5e-3\nthickness_m = 0.5e-3\ncount = 10\n",
        &[],
    );
    assert!(e.contains("stalk.el1.sphere_diameter_m"), "{e}");
    let geo = "[simulation]\nend_time_s = 1.0e-4\n[geometry]\nfile = \"p.txt\"\nformat = \"table\"\nbonds_file = \"b.txt\"\n";
    let e = bad(
        geo,
        &[
            ("p.txt", "id type x y z radius\n1 1 0 0 0 -2.5e-4\n"),
            ("b.txt", ""),
        ],
    );
    assert!(e.contains("p.txt:2") && e.contains("radius"), "{e}");
    let e = bad(
        geo,
        &[
            (
                "p.txt",
                "id type x y z radius\n1 1 0 0 0 2.5e-4\n2 1 1e-6 0 0 2.5e-4\n",
            ),
            ("b.txt", ""),
        ],
    );
    assert!(e.contains("particles 1 and 2 overlap"), "{e}");
    let e = bad(
        geo,
        &[
            (
                "p.txt",
                "id type x y z radius\n1 1 0 0 0 2.5e-4\n2 1 5e-4 0 0 2.5e-4\n",
            ),
            ("b.txt", "id1 id2\n1 3\n"),
        ],
    );
    assert!(e.contains("particle 3, which does not exist"), "{e}");
}

/// The energy guard: kinetic energy that no work paid for means an unstable step. A particle
/// set moving with 4 µJ and no wall work is caught; the same with 10 µJ of wall work is not;
/// gravity's work counts (a particle that fell 10 m under g has earned 10 m g).
#[test]
fn energy_guard_catches_kinetic_energy_no_work_paid_for() {
    let mut p = Particles::default();
    p.push(1, Vec3::ZERO, R, 1000.0, 0);
    let mut sys = System::new(
        p,
        table(Material::default(), BondParams::default()),
        undamped(1e-7),
    );
    let guard = experiment::EnergyGuard::new(&sys);
    let m = sys.particles.mass[0];
    // ½ m v² = 4 µJ.
    let v = (2.0 * 4e-6 / m).sqrt();
    sys.particles.vel[0] = Vec3::new(v, 0.0, 0.0);
    let msg = guard
        .check(&sys, 0.0)
        .expect("unpaid kinetic energy is caught");
    assert!(
        msg.contains("numerical instability") && msg.contains("dt_safety"),
        "{msg}"
    );
    assert!(
        guard.check(&sys, 10e-6).is_none(),
        "paid for by 10 µJ of wall work"
    );
    // Gravity: the particle fell 10 m, so 10 m g of work was done on it.
    sys.params.gravity_m_s2 = Vec3::new(0.0, 0.0, -9.81);
    sys.particles.pos[0] = Vec3::new(0.0, 0.0, -10.0);
    let ke = 0.5 * m * v * v;
    assert!(10.0 * m * 9.81 > ke, "the fall pays for it");
    assert!(guard.check(&sys, 0.0).is_none());
}

/// A shear test with unbreakable bonds at the full stability limit (dt_safety 1.0) goes
/// unstable; the run stops with the guard's message instead of running on with exploding
/// particles, and `simulate` exits 1.
#[test]
fn an_unstable_step_stops_the_run_with_a_clear_message() {
    let dir = tempfile::tempdir().unwrap();
    let text = std::fs::read_to_string(scenarios().join("shear_small.toml"))
        .unwrap()
        .replace("dt_safety = 0.5", "dt_safety = 1.0")
        .replace("_strength_pa = 1.0e6", "_strength_pa = 1.0e9");
    assert!(text.contains("dt_safety = 1.0") && text.contains("1.0e9"));
    let cfg = dir.path().join("unstable.toml");
    std::fs::write(&cfg, text).unwrap();
    let o = util::run_in(
        dir.path(),
        &["simulate", "--config", cfg.to_str().unwrap(), "--out", "o"],
    );
    assert_eq!(o.status.code(), Some(1), "{}", util::text(&o));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("numerical instability"), "{err}");
    assert!(dir.path().join("o/force.csv").is_file(), "outputs kept");
}

/// The Hertz–Mindlin contacts' limit at the reference overlap, by hand: δ = f·r, tangent
/// stiffnesses 2E*√(rδ) and 8G*√(rδ) of the stiffest pair a particle can touch (tissue on the
/// steel of the tools, material 3, even with no wall yet), six contacts on the lightest
/// particle: dt = 2(√(1+ζ²) − ζ)/√(12 k / m). It scales as f^(-1/4), binds when it is the
/// smallest, and is infinite for the linear law.
#[test]
fn the_hertz_contact_limit_is_the_stiffest_pair_at_the_reference_overlap() {
    let m = Material::default();
    let mut p = Particles::default();
    p.push(1, Vec3::new(0.0, 0.0, 0.0), R, m.density_kg_m3, 0);
    p.push(2, Vec3::new(4.0 * R, 0.0, 0.0), R, m.density_kg_m3, 0);
    let sys = System::new(p, table(m, BondParams::default()), undamped(1e-7));
    let (ts, tt) = (sys.materials.pair(0, 3), sys.materials.pair(0, 0));
    assert!(ts.e_star > tt.e_star, "tissue on steel is the stiffer pair");
    let f = 0.05;
    let sqrt_rd = (R * f * R).sqrt();
    let k = (2.0 * ts.e_star * sqrt_rd).max(8.0 * ts.g_star * sqrt_rd);
    let mass = m.density_kg_m3 * 4.0 / 3.0 * std::f64::consts::PI * R.powi(3);
    let hand = 2.0 / (12.0 * k / mass).sqrt();
    let lim = sim::time_step_limits_at(&sys, f);
    assert!(
        (lim.hertz_contact_s / hand - 1.0).abs() < 1e-9,
        "{} vs {hand}",
        lim.hertz_contact_s
    );
    assert_eq!(lim.reference_overlap, f);
    let deeper = sim::time_step_limits_at(&sys, 16.0 * f).hertz_contact_s;
    assert!(
        (deeper / lim.hertz_contact_s - 0.5).abs() < 1e-9,
        "16× deeper: half the step"
    );
    // No bonds: the contact limit binds unless Rayleigh's is smaller.
    assert_eq!(lim.limit_s(), lim.hertz_contact_s.min(lim.rayleigh_s));
    let linear = System::new(
        sys.particles.clone(),
        table(m, BondParams::default()),
        SimParams {
            contact_law: sim::ContactLaw::Linear {
                normal_stiffness_n_m: 1e3,
                shear_stiffness_n_m: 4e2,
            },
            ..undamped(1e-7)
        },
    );
    assert!(sim::time_step_limits(&linear).hertz_contact_s.is_infinite());
    // Out of range in a scenario: one line naming the key.
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("s.toml");
    std::fs::write(&file, "[simulation]\nreference_overlap = 0.9\n[shear]\n").unwrap();
    let e = ScenarioFile::load(&file).unwrap_err().to_string();
    assert!(e.contains("simulation.reference_overlap"), "{e}");
}

/// The small shear stalk with and without its band of 0.25 mm spheres, stopped at `travel_m`
/// (`None`: the test's own end, past the peak): (peak force over the travel, particles).
fn shear_band_force(band: bool, travel_m: Option<f64>) -> (f64, usize) {
    let name = if band {
        "shear_small_band.toml"
    } else {
        "shear_small.toml"
    };
    let mut sc = ScenarioFile::load(&scenarios().join(name))
        .unwrap()
        .scenario;
    if travel_m.is_some() {
        sc.shear.as_mut().unwrap().max_travel_m = travel_m;
    }
    let mut prep = experiment::prepare(&sc, &scenarios()).unwrap();
    let n = prep.system.particles.len();
    let r = experiment::run(
        &mut prep,
        experiment::RunOptions {
            threads: 2,
            ..experiment::RunOptions::from_scenario(&sc)
        },
    )
    .unwrap();
    (r.peak_force_n, n)
}

/// Resolution consistency on a small stalk: a band of fine spheres across both shear planes
/// (0.25 mm where the study's are 0.45–0.5 mm, bonds scaled by the band rule) leaves the shear
/// box's force up to 0.4 mm of travel — the elastic rise, before the first bonds break —
/// within 5 % of the stalk at the study's sizes.
#[test]
fn a_fine_band_keeps_the_stiffness_of_the_studys_sizes_in_the_shear_box() {
    let (coarse, n0) = shear_band_force(false, Some(0.4e-3));
    let (fine, n1) = shear_band_force(true, Some(0.4e-3));
    assert!(
        n1 > 4 * n0,
        "the band has {n1} particles, the plain stalk {n0}"
    );
    assert!(
        (fine / coarse - 1.0).abs() < 0.05,
        "force at 0.4 mm: band {fine:.3} N vs study sizes {coarse:.3} N"
    );
}

/// Resolution consistency of the calibrated force: with the toughness rule for the band's
/// strengths (σc, τc × √f) the shear box's peak with a band of 0.25 mm spheres across both
/// shear planes is within 5 % of the study's sizes (measured +4.4 %: 12.56 vs 12.04 N; at the
/// same stress it was −27 %, the √d of the model's fracture toughness; docs/dem.md).
#[test]
fn the_shear_peak_with_a_fine_band_is_within_5_percent_of_the_studys_sizes() {
    let (coarse, _) = shear_band_force(false, None);
    let (fine, _) = shear_band_force(true, None);
    assert!(
        (fine / coarse - 1.0).abs() < 0.05,
        "shear peak: band {fine:.3} N vs study sizes {coarse:.3} N"
    );
}

/// The band's bonds: stiffness per area scales with f = (R₁ + R₂)/(r₁ + r₂) from the layers'
/// sizes (fine–fine ×2, EL–fine ×0.5/0.375), so every bond's modulus k̄n·(r₁ + r₂) is the
/// class's, and strengths with √f (the toughness rule); the fine spheres are materials 4–6.
#[test]
fn band_bonds_keep_the_strength_and_the_bond_modulus_of_their_class() {
    let sf = ScenarioFile::load(&scenarios().join("shear_small_band.toml")).unwrap();
    let built = experiment::build_system(&sf.scenario, &scenarios()).unwrap();
    let sys = &built.system;
    let names = sf.scenario.particle_material_names();
    assert_eq!(names[3..], ["el1_fine", "el2_fine", "ip_fine"]);
    let idx = |n: &str| sys.materials.index(n).unwrap();
    let class =
        |a: &str, b: &str| &sys.materials.bonds[sys.materials.bond_class(idx(a), idx(b)) as usize];
    let base = class("el1", "el1");
    for (a, b, factor) in [
        ("el1_fine", "el1_fine", 2.0),
        ("el1", "el1_fine", 0.5e-3 / 0.375e-3),
        ("el2_fine", "ip_fine", (0.25e-3 + 0.225e-3) / 0.25e-3),
    ] {
        let c = class(a, b);
        assert!(
            (c.normal_stiffness_n_m3 / base.normal_stiffness_n_m3 - factor).abs() < 1e-12,
            "{a}-{b}"
        );
        assert!(
            (c.shear_stiffness_n_m3 / base.shear_stiffness_n_m3 - factor).abs() < 1e-12,
            "{a}-{b}"
        );
        let s = factor.sqrt();
        assert!(
            (c.normal_strength_pa / base.normal_strength_pa - s).abs() < 1e-12,
            "{a}-{b}"
        );
        assert!(
            (c.shear_strength_pa / base.shear_strength_pa - s).abs() < 1e-12,
            "{a}-{b}"
        );
    }
    // Bonds form across the size interface.
    let p = &sys.particles;
    let fine = |i: u32| p.material[i as usize] >= 3;
    let across = sys
        .bonds
        .links
        .iter()
        .filter(|l| fine(l.i) != fine(l.j))
        .count();
    assert!(across > 100, "{across} bonds across the interface");
    // Across the interface a bond's radius is λ·2r₁r₂/(r₁ + r₂); elsewhere λ·min(r₁, r₂).
    for l in &sys.bonds.links {
        let (a, b) = (p.radius[l.i as usize], p.radius[l.j as usize]);
        let want = if fine(l.i) != fine(l.j) {
            2.0 * a * b / (a + b)
        } else {
            a.min(b)
        };
        assert!((l.radius - want).abs() < 1e-15, "bond {}-{}", l.i, l.j);
    }
    // A calibration's strength factor reaches the band's classes.
    let mut sc = sf.scenario.clone();
    for b in sc.bonds.params_mut() {
        b.normal_strength_pa *= 2.0;
    }
    let t = sc.material_table().unwrap();
    let k = t.bond_class(t.index("el1_fine").unwrap(), t.index("el1").unwrap());
    // (×2 from the calibration, × √(0.5/0.375) from the toughness rule.)
    let want = 2.0 * base.normal_strength_pa * (0.5e-3f64 / 0.375e-3).sqrt();
    assert!((t.bonds[k as usize].normal_strength_pa / want - 1.0).abs() < 1e-12);
}

#[test]
fn the_band_centre_defaults_to_the_tests_cutting_plane() {
    let text = std::fs::read_to_string(scenarios().join("cut_small.toml")).unwrap()
        + "\n[stalk.band]\nhalf_width_m = 0.5e-3\nsphere_diameter_m = 0.25e-3\n";
    let sc = experiment::Scenario::parse(Path::new("cut_small_band.toml"), &text).unwrap();
    // cut_small: the blade's lower face 2.5 mm above the root end, 1 mm thick.
    let spec = sc.stalk_spec(&scenarios()).unwrap();
    assert!((spec.band.unwrap().center_z_m.unwrap() - 3.0e-3).abs() < 1e-12);
    let shear = ScenarioFile::load(&scenarios().join("shear_small_band.toml")).unwrap();
    let spec = shear.scenario.stalk_spec(&scenarios()).unwrap();
    assert!((spec.band.unwrap().center_z_m.unwrap() - 2.0e-3).abs() < 1e-12);
    // A bad value is refused at parse time with the key.
    let bad = text.replace("half_width_m = 0.5e-3", "half_width_m = -1.0");
    let e = experiment::Scenario::parse(Path::new("bad.toml"), &bad)
        .unwrap_err()
        .to_string();
    assert!(e.contains("stalk.band.half_width_m"), "{e}");
}
