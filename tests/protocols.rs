//! The calibration tests end to end through `cutface simulate`: the study's three-point bending
//! (`[bend]`) — a bonded lattice beam against beam theory, where a stalk breaks, the same output
//! at 1 and 2 threads — and the axial tensile test (`[tension]`) — a bonded bar's stiffness and
//! its breaking force against the bond law by hand.

use crate::util;
use cutface::table::Table;
use std::fmt::Write;
use std::path::Path;

/// Sphere radius, m.
const R: f64 = 2.5e-4;
/// Lattice spacing: 2 % more than touching, so bonded neighbours carry their load through the
/// bond alone (no contact adds stiffness on the compressed side at these strains).
const D: f64 = 2.0 * R * 1.02;
/// Bond normal and shear stiffness per area, N/m³ (kn = k̄n·π·R², R_B = R).
const KN_BAR: f64 = 2.0e10;
const KS_BAR: f64 = 1.0e10;

/// Writes a simple cubic lattice beam of `nx` × `ny` × `nz` spheres (x is the load's
/// direction, z the beam's axis) and a `[bend]` scenario pressing it at mid-span over supports
/// `span_cells` spacings apart.
fn write_beam(dir: &Path, nx: usize, ny: usize, nz: usize, span_cells: usize) {
    write_lattice(dir, nx, ny, nz);
    let kn = bond_kn();
    let ks = bond_ks();
    let scenario = format!(
        r#"{head}
{bonds}
[[contacts.pairs]]
materials = ["el1", "tool"]
params = {{ normal_stiffness_n_m = {kn:e}, shear_stiffness_n_m = {ks:e} }}

[bend]
span_m = {span:e}
support_radius_m = 1.0e-3
tip_radius_m = 0.5e-3
blade_speed_m_s = 0.01
start_gap_m = 0.01e-3
max_travel_m = 0.26e-3

[output]
force_interval_s = 1.0e-4
snapshots = 0
vtp = false
"#,
        head = HEAD,
        bonds = bond_class(1.0e12),
        span = span_cells as f64 * D
    );
    std::fs::write(dir.join("beam.toml"), scenario).unwrap();
}

/// The scenario's shared head: linear contacts, no dashpots, quasi-static damping, the lattice
/// from its files, force-only bonds.
const HEAD: &str = r#"[simulation]
contact_law = "linear"
viscous_damping = false
local_damping = 0.7
threads = 2

[geometry]
file = "beam.txt"
format = "table"
bonds_file = "beam_bonds.txt"

[bonds]
criterion = "force"
moments = false
"#;

/// Writes `beam.txt` and `beam_bonds.txt`: a simple cubic lattice of `nx` × `ny` × `nz`
/// spheres at spacing `D`, a bond between every pair of nearest neighbours.
fn write_lattice(dir: &Path, nx: usize, ny: usize, nz: usize) {
    let id = |i: usize, j: usize, k: usize| 1 + i + nx * (j + ny * k);
    let mut parts = String::from("id type x y z radius fixed\n");
    let mut bonds = String::from("id1 id2\n");
    let c = |n: usize, i: usize| (i as f64 - 0.5 * (n as f64 - 1.0)) * D;
    for k in 0..nz {
        for j in 0..ny {
            for i in 0..nx {
                let _ = writeln!(
                    parts,
                    "{} 1 {:e} {:e} {:e} {R:e} 0",
                    id(i, j, k),
                    c(nx, i),
                    c(ny, j),
                    k as f64 * D + R
                );
                if i + 1 < nx {
                    let _ = writeln!(bonds, "{} {}", id(i, j, k), id(i + 1, j, k));
                }
                if j + 1 < ny {
                    let _ = writeln!(bonds, "{} {}", id(i, j, k), id(i, j + 1, k));
                }
                if k + 1 < nz {
                    let _ = writeln!(bonds, "{} {}", id(i, j, k), id(i, j, k + 1));
                }
            }
        }
    }
    std::fs::write(dir.join("beam.txt"), parts).unwrap();
    std::fs::write(dir.join("beam_bonds.txt"), bonds).unwrap();
}

/// Bond normal and shear stiffness of the lattice's bonds, N/m (k̄·π·R², R_B = R).
fn bond_kn() -> f64 {
    KN_BAR * std::f64::consts::PI * R * R
}

fn bond_ks() -> f64 {
    KS_BAR * std::f64::consts::PI * R * R
}

/// The lattice's bond class: its stiffnesses, the normal strength given, an unbreakable shear
/// strength.
fn bond_class(normal_strength_pa: f64) -> String {
    format!(
        "[bonds.el_el]\nnormal_stiffness_n_m3 = {KN_BAR:e}\nshear_stiffness_n_m3 = {KS_BAR:e}\n\
         normal_strength_pa = {normal_strength_pa:e}\nshear_strength_pa = 1.0e12\n"
    )
}

/// Runs `cutface simulate --config CONFIG --out out --yes` in `dir`, which must succeed; its
/// stdout and `out/summary.json`.
fn simulate(dir: &Path, config: &str) -> (String, serde_json::Value) {
    let o = util::run_in(
        dir,
        &["simulate", "--config", config, "--out", "out", "--yes"],
    );
    assert!(o.status.success(), "{}", util::text(&o));
    let summary = std::fs::read(dir.join("out/summary.json")).unwrap();
    (
        String::from_utf8_lossy(&o.stdout).into_owned(),
        serde_json::from_slice(&summary).unwrap(),
    )
}

/// (travel, force) of every sample of a run's `force.csv`.
fn force_curve(path: &Path) -> Vec<(f64, f64)> {
    let t = Table::read_csv(path).unwrap();
    let (tr, fc) = (
        t.require("travel_m").unwrap(),
        t.require("force_n").unwrap(),
    );
    t.rows
        .iter()
        .map(|r| (r[tr].parse().unwrap(), r[fc].parse().unwrap()))
        .collect()
}

/// The slope of a force–travel curve between 20 % and 90 % of `f_break`, before its first
/// point above 90 % (the elastic range of a bar pulled to rupture).
fn elastic_slope(pts: &[(f64, f64)], f_break: f64) -> f64 {
    let elastic: Vec<(f64, f64)> = pts
        .iter()
        .copied()
        .take_while(|p| p.1 < 0.9 * f_break)
        .filter(|p| p.1 > 0.2 * f_break)
        .collect();
    assert!(elastic.len() >= 5, "{elastic:?}");
    slope(&elastic)
}

/// Least-squares slope of y on x.
fn slope(pts: &[(f64, f64)]) -> f64 {
    let n = pts.len() as f64;
    let (mx, my) = pts
        .iter()
        .fold((0.0, 0.0), |(a, b), p| (a + p.0 / n, b + p.1 / n));
    let sxy: f64 = pts.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum();
    let sxx: f64 = pts.iter().map(|p| (p.0 - mx).powi(2)).sum();
    sxy / sxx
}

/// A bonded lattice beam (4 × 4 spheres across, 48 long, supports 40 spacings apart) in
/// three-point bending: its stiffness F/δ against Timoshenko beam theory within 15 %.
///
/// Reference (by hand, from the lattice): each chain of bonds along the axis carries the area
/// d², so E = kn/d; I = Σ over chains of d²·x² (x from the neutral axis: 4 chains at each of
/// ±0.5d, ±1.5d, i.e. I = 20 d⁴); A = 16 d². Shear: the bonds resist tangential displacement at
/// the contact point with ks, and the spheres are free to turn (no bond moments), which halves
/// the lattice's shear stiffness — in simple shear γ the axial bonds see γd − dθ and the
/// transverse ones dθ, minimised at θ = γ/2 — so G = ks/(2d), with κ = 5/6. The contacts of the
/// tip (one row of 4 spheres) and the supports (4 each, half the load) add 1/(4kc) + 1/(8kc).
/// δ/F = L³/(48EI) + L/(4κGA) + 3/(8kc).
#[test]
fn a_lattice_beam_in_three_point_bending_follows_beam_theory() {
    let d = tempfile::tempdir().unwrap();
    let (nx, ny, nz, span) = (4, 4, 48, 40);
    write_beam(d.path(), nx, ny, nz, span);
    let (_, s) = simulate(d.path(), "beam.toml");
    let pts = force_curve(&d.path().join("out/force.csv"));
    let f_end = pts.last().unwrap().1;
    assert!(f_end > 0.0, "the blade pressed the beam: {pts:?}");
    let linear: Vec<(f64, f64)> = pts
        .iter()
        .copied()
        .filter(|p| p.1 > 0.2 * f_end && p.1 < 0.9 * f_end)
        .collect();
    assert!(linear.len() >= 8, "{linear:?}");
    let measured = slope(&linear);
    let kn = bond_kn();
    let ks = bond_ks();
    let e = kn / D;
    let g = ks / (2.0 * D);
    let i_moment = 20.0 * D.powi(4);
    let area = (nx * ny) as f64 * D * D;
    let l = span as f64 * D;
    let compliance =
        l.powi(3) / (48.0 * e * i_moment) + l / (4.0 * (5.0 / 6.0) * g * area) + 3.0 / (8.0 * kn);
    let theory = 1.0 / compliance;
    let rel = (measured - theory) / theory;
    println!(
        "lattice beam: F/δ = {measured:.4} N/m, beam theory {theory:.4} N/m ({:+.1} %)",
        100.0 * rel
    );
    assert!(
        rel.abs() < 0.15,
        "F/δ {measured} N/m vs theory {theory} N/m ({rel:+.3})"
    );
    // Nothing broke, no sphere entered a tool, and the summary says where bonds broke (none).
    assert_eq!(s["result"]["bonds_broken"], 0);
    assert_eq!(s["result"]["particles_inside_tools_max"], 0);
    assert_eq!(s["result"]["bend_failure"]["location"], "none");
}

/// The small stalk on two supports breaks as the study describes its test: on the tension
/// side (away from the blade) at mid-span, in tension; the run is the same at 1 and 2 threads.
#[test]
fn a_stalk_in_bending_breaks_on_the_tension_side_at_mid_span_the_same_on_1_and_2_threads() {
    let d = tempfile::tempdir().unwrap();
    let cfg = util::fixtures().join("scenarios/bend_small.toml");
    let cfg = cfg.to_str().unwrap();
    let mut forces = Vec::new();
    for threads in ["1", "2"] {
        let out = format!("out{threads}");
        let o = util::run_in(
            d.path(),
            &[
                "simulate",
                "--config",
                cfg,
                "--out",
                &out,
                "--threads",
                threads,
            ],
        );
        assert!(o.status.success(), "{}", util::text(&o));
        let stdout = String::from_utf8_lossy(&o.stdout);
        assert!(
            stdout.contains("bending: bonds broke mostly tension side mid span"),
            "{stdout}"
        );
        let s: serde_json::Value = serde_json::from_slice(
            &std::fs::read(d.path().join(&out).join("summary.json")).unwrap(),
        )
        .unwrap();
        let f = &s["result"]["bend_failure"];
        assert_eq!(f["location"], "tension_side_mid_span", "{f}");
        assert!(f["tensile_share"].as_f64().unwrap() > 0.8, "{f}");
        let n_tension = f["tension_side_mid_span"].as_u64().unwrap();
        let n_tip = f["under_the_tip"].as_u64().unwrap();
        assert!(n_tension > 2 * n_tip, "{f}");
        assert!(s["result"]["peak_force_n"].as_f64().unwrap() > 0.5);
        assert_eq!(s["result"]["particles_inside_tools_max"], 0);
        forces.push(std::fs::read(d.path().join(&out).join("force.csv")).unwrap());
    }
    assert!(
        forces[0] == forces[1],
        "force.csv differs between 1 and 2 threads"
    );
}

/// A bending scenario with supports beyond the stalk, or with a second test, is refused with
/// one line naming the key.
#[test]
fn bad_bending_scenarios_are_refused_naming_the_key() {
    let d = tempfile::tempdir().unwrap();
    let base = std::fs::read_to_string(util::fixtures().join("scenarios/bend_small.toml")).unwrap();
    for (edit, key) in [
        (
            base.replace("span_m = 8.0e-3", "span_m = 30.0e-3"),
            "bend.span_m",
        ),
        (
            format!("{base}\n[shear]\nblade_speed_m_s = 0.1\n"),
            "`bend`",
        ),
        (
            base.replace("tip_radius_m = 0.2e-3", "tip_radius_m = -1.0"),
            "bend.tip_radius_m",
        ),
    ] {
        std::fs::write(d.path().join("b.toml"), edit).unwrap();
        let o = util::run_in(d.path(), &["simulate", "--config", "b.toml", "--out", "o"]);
        assert!(!o.status.success(), "{}", util::text(&o));
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(err.contains(key), "{key}: {err}");
        assert_eq!(err.trim().lines().count(), 1, "{err}");
    }
}

/// A bonded bar (3 × 3 chains of 20 spheres) pulled apart by its clamped ends: its stiffness is
/// that of 9 chains of springs in series, and it breaks at the bonds' strength times their
/// area, 9·σc·π·R² (force criterion, no moments: a chain's bond carries the chain's whole
/// tension), within 2 %.
#[test]
fn a_bonded_bar_in_tension_is_as_stiff_as_its_chains_and_breaks_at_sigma_times_area() {
    let d = tempfile::tempdir().unwrap();
    let (nx, ny, nz) = (3, 3, 20);
    write_lattice(d.path(), nx, ny, nz);
    let sigma = 1.0e5;
    let scenario = format!(
        r#"{HEAD}
{bonds}
[clamps]
length_m = 0.8e-3
ends = "both"

[tension]
pull_speed_m_s = 0.005
max_travel_m = 0.2e-3
stop_after_peak_m = 0.02e-3
peak_window_m = 0.0

[output]
force_interval_s = 2.0e-5
snapshots = 0
vtp = false
"#,
        bonds = bond_class(sigma)
    );
    std::fs::write(d.path().join("bar.toml"), scenario).unwrap();
    let (stdout, s) = simulate(d.path(), "bar.toml");
    assert!(stdout.contains("tension: gauge length"), "{stdout}");
    let res = &s["result"];
    // The clamps: whole layers at each end.
    let fixed = res["particles_fixed"].as_u64().unwrap() as usize;
    assert_eq!(fixed % (2 * nx * ny), 0, "{fixed}");
    let c = fixed / (2 * nx * ny);
    assert!(c >= 1 && 2 * c < nz, "{c}");
    assert_eq!(res["tension"]["moving_particles"], (c * nx * ny) as u64);
    // Stiffness: each chain has nz − 2c + 1 bonds in series between the clamps.
    let kn = bond_kn();
    let bonds_in_series = (nz - 2 * c + 1) as f64;
    let k_theory = (nx * ny) as f64 * kn / bonds_in_series;
    let pts = force_curve(&d.path().join("out/force.csv"));
    let f_break = (nx * ny) as f64 * sigma * std::f64::consts::PI * R * R;
    let k = elastic_slope(&pts, f_break);
    let rel_k = (k - k_theory) / k_theory;
    let peak = res["peak_force_n"].as_f64().unwrap();
    let rel_f = (peak - f_break) / f_break;
    println!(
        "bar in tension: stiffness {k:.3} N/m vs {k_theory:.3} ({:+.2} %), peak {peak:.5} N vs 9·σc·πR² = {f_break:.5} N ({:+.2} %)",
        100.0 * rel_k,
        100.0 * rel_f
    );
    assert!(rel_k.abs() < 0.02, "stiffness {k} vs {k_theory}");
    assert!(rel_f.abs() < 0.02, "peak {peak} vs {f_break}");
    // It broke, in tension, and every chain broke (at least 9 bonds).
    let broken = res["bonds_broken"].as_u64().unwrap();
    assert!(broken >= (nx * ny) as u64, "{broken}");
    assert_eq!(res["bonds_broken_tensile"], broken);
}

/// The bar of [`a_bonded_bar_in_tension_is_as_stiff_as_its_chains_and_breaks_at_sigma_times_area`]
/// (3 × 3 chains of 20 spheres), its clamps of compliance `compliance` m/N (`None`: the key
/// left out), pulled until it breaks at σc = 1e5 Pa.
fn bar_scenario(compliance: Option<f64>) -> String {
    let key = compliance.map_or(String::new(), |c| format!("compliance_m_n = {c:e}\n"));
    format!(
        r#"{HEAD}
{bonds}
[clamps]
length_m = 0.8e-3
ends = "both"
{key}
[tension]
pull_speed_m_s = 0.005
max_travel_m = 0.4e-3
stop_after_peak_m = 0.02e-3
peak_window_m = 0.0

[output]
force_interval_s = 2.0e-5
snapshots = 1
vtp = false
"#,
        bonds = bond_class(1.0e5)
    )
}

/// The bar between compliant clamps (`clamps.compliance_m_n` = c): each end is a spring of
/// 1/c shared by its 9·L particles (L layers), so the bar's stiffness is that of its chains
/// and the two clamp springs in series, within 2 %. By hand, per chain: an end of L spheres,
/// each anchored by k = 1/(c·9L), bonded to one another by kn, seen from the specimen, is
/// k_end = k + (kn ∥ (k + (kn ∥ …))) with a ∥ b = ab/(a + b) (the load enters at the inner
/// layer and reaches the outer ones through the clamp's own bonds); the chain is k_end, the
/// nz − 2L + 1 free bonds and k_end in series, the bar 9 chains. The same bar on 1 and 2
/// threads writes the same bytes, and with c = 0 written out it writes the bytes of the
/// rigid clamps it was before the key existed (the key left out).
#[test]
fn a_bonded_bar_between_compliant_clamps_is_its_chains_and_two_clamp_springs_in_series() {
    let (nx, ny, nz) = (3usize, 3usize, 20usize);
    let c = 2.0e-4; // m/N: each clamp 5 kN/m, the bar between them 2.1 kN/m
    let run = |name: &str, compliance: Option<f64>, threads: &str| {
        let d = tempfile::tempdir().unwrap();
        write_lattice(d.path(), nx, ny, nz);
        std::fs::write(d.path().join("bar.toml"), bar_scenario(compliance)).unwrap();
        let o = util::run_in(
            d.path(),
            &[
                "simulate",
                "--config",
                "bar.toml",
                "--out",
                "out",
                "--yes",
                "--threads",
                threads,
            ],
        );
        assert!(o.status.success(), "{name}: {}", util::text(&o));
        let summary: serde_json::Value =
            serde_json::from_slice(&std::fs::read(d.path().join("out/summary.json")).unwrap())
                .unwrap();
        let bytes = |f: &str| std::fs::read(d.path().join("out").join(f)).unwrap();
        (
            summary,
            force_curve(&d.path().join("out/force.csv")),
            [
                bytes("force.csv"),
                bytes("particles.dump"),
                bytes("broken_bonds.csv"),
            ],
        )
    };
    let (s, pts, out2) = run("compliant", Some(c), "2");
    let res = &s["result"];
    assert_eq!(res["status"]["status"], "completed", "{res}");
    let fixed = res["particles_fixed"].as_u64().unwrap() as usize;
    let layers = fixed / (2 * nx * ny);
    assert_eq!(fixed, 2 * layers * nx * ny);
    let kn = bond_kn();
    let k_anchor = 1.0 / (c * (layers * nx * ny) as f64);
    let series = |a: f64, b: f64| a * b / (a + b);
    let mut k_end = k_anchor;
    for _ in 1..layers {
        k_end = k_anchor + series(kn, k_end);
    }
    let free_bonds = (nz - 2 * layers + 1) as f64;
    let k_chain = 1.0 / (2.0 / k_end + free_bonds / kn);
    let k_theory = (nx * ny) as f64 * k_chain;
    let k_rigid = (nx * ny) as f64 * kn / free_bonds;
    let f_break = (nx * ny) as f64 * 1.0e5 * std::f64::consts::PI * R * R;
    let k = elastic_slope(&pts, f_break);
    let rel = (k - k_theory) / k_theory;
    // The plain series of the bar and two springs of 1/c, for the record.
    let k_plain = 1.0 / (1.0 / k_rigid + 2.0 * c);
    println!(
        "bar between compliant clamps (c = {c:e} m/N, {layers} layers each): stiffness {k:.2} N/m vs {k_theory:.2} by hand ({:+.2} %; bar and two clamp springs {k_plain:.2}, rigid clamps {k_rigid:.2})",
        100.0 * rel
    );
    assert!(rel.abs() < 0.02, "stiffness {k} vs {k_theory}");
    assert!(k < 0.6 * k_rigid, "the clamps give: {k} vs rigid {k_rigid}");
    // It still breaks at the bonds' strength, in tension.
    let peak = res["peak_force_n"].as_f64().unwrap();
    assert!(
        (peak - f_break).abs() < 0.02 * f_break,
        "peak {peak} vs {f_break}"
    );
    // Bitwise the same on one thread.
    let (_, _, out1) = run("compliant, 1 thread", Some(c), "1");
    assert!(out1 == out2, "1 and 2 threads differ");
    // c = 0 is the rigid clamp of before, byte for byte.
    let (_, _, rigid) = run("rigid", None, "2");
    let (_, _, zero) = run("c = 0", Some(0.0), "2");
    assert!(rigid == zero, "c = 0 differs from rigid clamps");
    assert!(rigid != out2);
}

/// A tensile test needs both ends clamped.
#[test]
fn a_tensile_test_without_two_clamps_is_refused() {
    let d = tempfile::tempdir().unwrap();
    write_lattice(d.path(), 2, 2, 8);
    let scenario = format!(
        "{HEAD}\n[clamps]\nlength_m = 0.8e-3\nends = \"min\"\n\n[tension]\npull_speed_m_s = 0.01\n"
    );
    std::fs::write(d.path().join("bar.toml"), scenario).unwrap();
    let o = util::run_in(
        d.path(),
        &["simulate", "--config", "bar.toml", "--out", "out"],
    );
    assert!(!o.status.success(), "{}", util::text(&o));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("clamp both ends"), "{err}");
    assert_eq!(err.trim().lines().count(), 1, "{err}");
}

/// A bonded block (4 spheres across the load, 3 × 6 chains) pressed between the two platens of
/// the radial compression test: its stiffness is that of 18 chains, each 3 bonds and the two
/// platen contacts in series, 1/(3/kn + 2/kc), within 2 %. (The lattice has no Poisson effect,
/// so only the bonds along the load carry it; the spacing leaves bonded neighbours apart, so no
/// contact joins them at this strain.)
#[test]
fn a_bonded_block_in_radial_compression_is_as_stiff_as_its_chains_and_contacts() {
    let d = tempfile::tempdir().unwrap();
    let (nx, ny, nz) = (4, 3, 6);
    write_lattice(d.path(), nx, ny, nz);
    let kn = bond_kn();
    let kc = 2.0 * kn;
    let scenario = format!(
        r#"{HEAD}
{bonds}
[[contacts.pairs]]
materials = ["el1", "tool"]
params = {{ normal_stiffness_n_m = {kc:e}, shear_stiffness_n_m = {kn:e} }}

[compression]
platen_speed_m_s = 0.005
start_gap_m = 0.002e-3
max_travel_m = 0.012e-3

[output]
force_interval_s = 1.0e-5
snapshots = 0
vtp = false
"#,
        bonds = bond_class(1.0e12)
    );
    std::fs::write(d.path().join("block.toml"), scenario).unwrap();
    let (_, s) = simulate(d.path(), "block.toml");
    let pts = force_curve(&d.path().join("out/force.csv"));
    let f_end = pts.last().unwrap().1;
    assert!(f_end > 0.0, "{pts:?}");
    let linear: Vec<(f64, f64)> = pts
        .iter()
        .copied()
        .filter(|p| p.1 > 0.2 * f_end && p.1 < 0.95 * f_end)
        .collect();
    assert!(linear.len() >= 5, "{linear:?}");
    let k = slope(&linear);
    let chains = (ny * nz) as f64;
    let k_theory = chains / ((nx - 1) as f64 / kn + 2.0 / kc);
    let rel = (k - k_theory) / k_theory;
    println!(
        "block in compression: {k:.2} N/m vs {k_theory:.2} N/m ({:+.2} %)",
        100.0 * rel
    );
    assert!(rel.abs() < 0.02, "{k} vs {k_theory}");
    assert_eq!(s["result"]["particles_inside_tools_max"], 0);
}

/// `calibrate` on two tests at once: σc on the bending test and τc on the shear box, one set of
/// strengths meeting both targets (each within the 5 % tolerance), written into each file; a
/// target missing for a config is refused in one line.
#[test]
fn a_joint_calibration_on_the_bending_test_and_the_shear_box_meets_both_targets() {
    let d = tempfile::tempdir().unwrap();
    let bend = util::fixtures().join("scenarios/bend_small.toml");
    let shear = util::fixtures().join("scenarios/shear_small.toml");
    let (bend, shear) = (bend.to_str().unwrap(), shear.to_str().unwrap());
    let o = util::run_in(
        d.path(),
        &[
            "calibrate",
            "--config",
            bend,
            "--target-force",
            "3.5",
            "--adjust",
            "normal",
            "--config",
            shear,
            "--target-force",
            "14",
            "--adjust",
            "shear",
            "--out",
            "cal",
        ],
    );
    assert!(o.status.success(), "{}", util::text(&o));
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(stdout.contains("converged after"), "{stdout}");
    let t = Table::read_csv(&d.path().join("cal/calibration.csv")).unwrap();
    let last_round = t.get(t.rows.len() - 1, "round").unwrap().to_string();
    // The last round's first run of each test is within tolerance at the final strengths.
    for test in ["bend_small", "shear_small"] {
        let r = (0..t.rows.len())
            .find(|&r| {
                t.get(r, "round") == Some(last_round.as_str())
                    && t.get(r, "test") == Some(test)
                    && t.get(r, "run") == Some("1")
            })
            .unwrap_or_else(|| panic!("{test} in round {last_round}"));
        let e: f64 = t.get(r, "error").unwrap().parse().unwrap();
        assert!(e.abs() <= 0.05, "{test}: {e}");
    }
    // Both files carry the same calibrated σc.
    let sigma = |f: &str| {
        let text = std::fs::read_to_string(d.path().join("cal").join(f)).unwrap();
        let v: toml::Value = toml::from_str(&text).unwrap();
        v["bonds"]["el_el"]["normal_strength_pa"]
            .as_float()
            .unwrap()
    };
    let (a, b) = (
        sigma("calibrated_bend_small.toml"),
        sigma("calibrated_shear_small.toml"),
    );
    assert_eq!(a, b);
    assert!(a > 1.0e6, "σc rose to meet the bending target: {a}");
    let o = util::run_in(
        d.path(),
        &[
            "calibrate",
            "--config",
            bend,
            "--target-force",
            "3.5",
            "--config",
            shear,
            "--out",
            "cal2",
        ],
    );
    assert_eq!(o.status.code(), Some(2), "{}", util::text(&o));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("--target-force: give one per --config"),
        "{err}"
    );
    assert_eq!(err.trim().lines().count(), 1, "{err}");
}

/// `fixtures/scenarios/{name}.toml` with `axial_strength_ratio` = `ratio` on the three bond
/// classes and the `(table, key, value)` overrides, written to `dir/{name}_{ratio}.toml`; its
/// file name.
fn small_stalk(dir: &Path, name: &str, ratio: f64, overrides: &[(&str, &str, f64)]) -> String {
    let path = util::fixtures().join(format!("scenarios/{name}.toml"));
    let text = std::fs::read_to_string(path).unwrap();
    let mut doc: toml_edit::DocumentMut = text.parse().unwrap();
    for class in ["el_el", "el_ip", "ip_ip"] {
        doc["bonds"][class]["axial_strength_ratio"] = toml_edit::value(ratio);
    }
    for &(table, key, v) in overrides {
        doc[table][key] = toml_edit::value(v);
    }
    let file = format!("{name}_{ratio}.toml");
    std::fs::write(dir.join(&file), doc.to_string()).unwrap();
    file
}

/// The force at which the radial compression starts to collapse: the largest force while
/// fewer than 5 % of the bonds have broken, N.
fn onset_force(dir: &Path, bonds_initial: f64) -> f64 {
    let t = Table::read_csv(&dir.join("out/force.csv")).unwrap();
    let (fc, bc) = (
        t.require("force_n").unwrap(),
        t.require("bonds_broken").unwrap(),
    );
    t.rows
        .iter()
        .map(|r| (r[fc].parse::<f64>().unwrap(), r[bc].parse::<f64>().unwrap()))
        .take_while(|&(_, b)| b < 0.05 * bonds_initial)
        .map(|(f, _)| f)
        .fold(0.0, f64::max)
}

/// Direction-dependent bonds on the small stalk: `axial_strength_ratio` = 3 on all three
/// classes makes the axial tensile test much stronger but leaves the radial compression's
/// collapse nearly where it was, since that one is decided by the bonds across the axis.
///
/// Measured (the fixtures, tension at 0.3 m/s — 6× the fixture's, the peaks within 0.6 % of
/// it — and up to 4 mm, compression up to 0.8 mm): tension peak 9.492 N → 24.381 N, ratio
/// 2.569 (at the fixture's 0.05 m/s 9.436 N → 24.329 N, 2.578) — the stalk's axial bonds lie at
/// cos²θ ≈ 0.78 (the rings are staggered), so their factor is 1 + 2·0.78 = 2.56; compression
/// onset (largest force before 5 % of the bonds broke) 32.83 N → 35.06 N, ratio 1.068 (1.021
/// at 2 %, 1.107 at 10 %). The compression test's own `peak_force_n` is not that figure once
/// the axial bonds are stronger: over the fixture's 1.5 mm travel it goes 32.46 N → 81.14 N
/// (×2.50), reached at the travel limit, because the axial bonds hold the cracked rings
/// together and the force climbs as the section compacts instead of collapsing. Bounds:
/// tension > 1.8, compression onset < 1.3, and the two at least 0.5 apart.
#[test]
fn a_stronger_axial_bond_raises_the_tensile_peak_much_more_than_the_radial_collapse() {
    let d = tempfile::tempdir().unwrap();
    let mut tension = Vec::new();
    let mut compression = Vec::new();
    for ratio in [1.0, 3.0] {
        let dir = d.path().join(format!("tension_{ratio}"));
        std::fs::create_dir(&dir).unwrap();
        let t = small_stalk(
            &dir,
            "tension_small",
            ratio,
            &[
                ("tension", "pull_speed_m_s", 0.3),
                ("tension", "max_travel_m", 4.0e-3),
            ],
        );
        let (_, s) = simulate(&dir, &t);
        tension.push(s["result"]["peak_force_n"].as_f64().unwrap());
        let dir = d.path().join(format!("compression_{ratio}"));
        std::fs::create_dir(&dir).unwrap();
        let c = small_stalk(
            &dir,
            "compression_small",
            ratio,
            &[("compression", "max_travel_m", 0.8e-3)],
        );
        let (_, s) = simulate(&dir, &c);
        let bonds = s["result"]["bonds_initial"].as_f64().unwrap();
        compression.push(onset_force(&dir, bonds));
    }
    let rt = tension[1] / tension[0];
    let rc = compression[1] / compression[0];
    println!(
        "axial_strength_ratio 3: tension peak {:.3} → {:.3} N (×{rt:.3}), compression onset {:.3} → {:.3} N (×{rc:.3})",
        tension[0], tension[1], compression[0], compression[1]
    );
    assert!(rt > 1.8, "tension ×{rt}");
    assert!(rc < 1.3, "compression ×{rc}");
    assert!(rt > rc + 0.5, "tension ×{rt} vs compression ×{rc}");
}
