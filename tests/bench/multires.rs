//! Benchmark: the multi-resolution stalk (issue 16 item 5) — four measurements, each printed as
//! a table for `docs/dem.md`:
//!
//! * `floor` — the face Ra_c of a flat cut through packings of one sphere size (rings and
//!   seeded random; several cut heights within one sphere, four azimuths), rendered and scored
//!   with the default view and section parameters: the particle-scale floor behind the `qc`
//!   rule (`render::FLAT_CUT_RA_C_UM_PER_MM2`);
//! * `shear` — the shear box's peak on the small stalk at the study's sizes and with a band of
//!   fine spheres across both shear planes (`shear_small.toml`, `shear_small_band.toml` and
//!   the same band at other sizes): does the calibrated force depend on the resolution?
//! * `bend` — the same for the study's calibration test, the bending test on the small stalk
//!   (`bend_small.toml`, the band ±0.5 mm at mid-span, where the tension side ruptures): is the
//!   rupture set by the strength (no change with the band) or by a crack's toughness (× √d)?
//! * `faces` — the cut with a band of fine spheres around the blade at each particle size
//!   (particle count, steps, wall time, face Ra_c over azimuths and seeds): does Ra_c converge?
//!
//! `cargo bench --bench multires -- floor|shear|bend|faces` (all four without an argument). Env:
//! `BENCH_SIZES_UM` (band sphere diameters, default `0,250,125,100`; `0` = no band), `BENCH_STALK`
//! (`small` = cut_small.toml, default, or `full` = cut.toml), `BENCH_ANGLES` (default
//! `10,25,45,75`; the disc is added with `BENCH_DISC=1`, the default for the full stalk),
//! `BENCH_SEEDS` (random-packing seeds per case, default 1 = the rings packing),
//! `BENCH_HALF_WIDTH_MM` (the band's half-width, default 0.5 for the faces and the bending
//! test, 1.0 for the shear box), `BENCH_CENTER_MM` (the faces' band centre, default the root face: 2.5 or 12.5), `BENCH_JOBS` (default 2),
//! `BENCH_STRENGTH` (`stress` or `toughness`, the band's strength rule; default the scenario
//! default, toughness), `BENCH_SCENARIO_DIR` (where the faces' `cut.toml` and
//! `cut_conventional.toml` come from; default `fixtures/scenarios`), `BENCH_OUT` (keep the
//! outputs).

#[path = "common.rs"]
mod common;

use std::path::{Path, PathBuf};
use std::time::Instant;

use cutface::experiment::sweep::{self, SweepAxis, SweepOptions};
use cutface::experiment::{self, RunOptions, ScenarioFile};
use cutface::render::{self, BatchParams, FileId, ParticleSnapshot};
use cutface::sim::{pairs_within, BandSpec, Packing, StalkSpec, Vec3};

fn mean_sd(v: &[f64]) -> (f64, f64) {
    let n = v.len() as f64;
    let m = v.iter().sum::<f64>() / n;
    let var = if v.len() > 1 {
        v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (n - 1.0)
    } else {
        0.0
    };
    (m, var.sqrt())
}

/// Flat cuts through one-size packings of the study's 5.5 mm cross-section.
fn floor() {
    println!("flat-cut floor: Ra_c of a plane cut through one-size packings (5 µm/px, σ = 5 px, 4 azimuths)");
    println!(
        "{:>8} {:>7} {:>9} {:>10} {:>12} {:>12} {:>10}",
        "d (µm)", "packing", "spheres", "faces", "Ra_c mean", "Ra_c SD", "(m+2SD)/d²"
    );
    let mut worst: f64 = 0.0;
    // 0 = the study's stalk itself (EL 0.5 mm, IP 0.45 mm); otherwise one size everywhere.
    for d_um in [0.0, 250.0, 125.0, 100.0] {
        for packing in [Packing::Rings, Packing::Random] {
            let d: f64 = if d_um > 0.0 { d_um * 1e-6 } else { 0.5e-3 };
            let length = (6.0 * d).max(1.5e-3);
            let mut spec = StalkSpec {
                length_m: length,
                packing,
                seed: 3,
                // The whole stalk is the band: one sphere size, each layer at its solid fraction.
                band: (d_um > 0.0).then_some(BandSpec {
                    center_z_m: Some(0.5 * length),
                    half_width_m: 0.5 * length,
                    sphere_diameter_m: d,
                    ..BandSpec::default()
                }),
                ..StalkSpec::default()
            };
            // The study's counts per unit length.
            for l in [&mut spec.el1, &mut spec.el2, &mut spec.ip] {
                l.count = ((l.count as f64) * length / 26e-3).round().max(1.0) as usize;
            }
            let t = Instant::now();
            let spheres = match spec.generate() {
                Ok(s) => s,
                Err(e) => {
                    println!("{d_um:>8.0} {packing:?}: no packing ({e})");
                    continue;
                }
            };
            let mut ra = Vec::new();
            let mut size = Vec::new();
            for k in 0..4 {
                let z_cut = 0.5 * length + 0.25 * k as f64 * d;
                let keep: Vec<_> = spheres.iter().filter(|s| s.pos.z < z_cut).collect();
                // Bonded as the simulator bonds (1.3 (r₁ + r₂)): ring planes one diameter apart
                // do not touch, so without bonds only the lowest plane would be held.
                let pos: Vec<Vec3> = keep.iter().map(|s| s.pos).collect();
                let rad: Vec<f64> = keep.iter().map(|s| s.radius).collect();
                let bonds = pairs_within(&pos, &rad, 1.3, 0.0)
                    .into_iter()
                    .map(|[a, b]| render::Bond {
                        a: FileId(a as u64 + 1),
                        b: FileId(b as u64 + 1),
                        intact: true,
                    })
                    .collect();
                let snap = ParticleSnapshot {
                    ids: (0..keep.len()).map(|i| FileId(i as u64 + 1)).collect(),
                    positions: keep.iter().map(|s| s.pos.to_array()).collect(),
                    radii: keep.iter().map(|s| s.radius).collect(),
                    types: None,
                    velocities: None,
                    fixed: None,
                    bonds: Some(bonds),
                    timestep: Some(k as u64),
                    time_s: None,
                };
                let bp = BatchParams {
                    axis: Some(render::Axis::Z),
                    azimuths_deg: vec![0.0, 90.0, 180.0, 270.0],
                    ..BatchParams::default()
                };
                for f in render::batch::run_snapshots(Path::new("flat"), &[snap], &bp) {
                    if let Ok(s) = &f.score {
                        ra.push(s.roughness.ra_c_px * 5.0);
                        size.extend(f.particle_size_um);
                    }
                }
            }
            let (m, sd) = mean_sd(&ra);
            let d_um = d * 1e6;
            let per_mm2 = (m + 2.0 * sd) / (d * 1e3).powi(2);
            worst = worst.max(per_mm2);
            println!(
                "{:>8.0} {:>7} {:>9} {:>10} {:>12.2} {:>12.2} {:>10.1}   (face particles {:.0} µm; {:.1} s)",
                d_um,
                format!("{packing:?}").to_lowercase(),
                spheres.len(),
                ra.len(),
                m,
                sd,
                per_mm2,
                common::median(size.clone()),
                t.elapsed().as_secs_f64()
            );
        }
    }
    println!(
        "largest (mean + 2 SD)/d²: {worst:.1} µm/mm² (shipped FLAT_CUT_RA_C_UM_PER_MM2 {})",
        render::FLAT_CUT_RA_C_UM_PER_MM2
    );
}

/// A scenario text with a band of `d_um` µm spheres (`None`: the text as it is), centred at
/// `center_m` (`None`: the scenario's default, the test's cutting plane).
fn with_band(text: &str, d_um: Option<f64>, half_width_m: f64, center_m: Option<f64>) -> String {
    match d_um {
        None => text.to_string(),
        Some(d) => format!(
            "{text}\n[stalk.band]\n{}half_width_m = {half_width_m:e}\nsphere_diameter_m = {:e}\n{}",
            center_m.map_or(String::new(), |c| format!("center_z_m = {c:e}\n")),
            d * 1e-6,
            std::env::var("BENCH_STRENGTH")
                .map_or(String::new(), |v| format!("strength = \"{v}\"\n"))
        ),
    }
}

fn sizes() -> Vec<Option<f64>> {
    std::env::var("BENCH_SIZES_UM")
        .unwrap_or_else(|_| "0,250,125,100".into())
        .split(',')
        .map(|s| s.trim().parse::<f64>().expect("BENCH_SIZES_UM"))
        .map(|d| (d > 0.0).then_some(d))
        .collect()
}

/// A strength test on the small stalk with and without a band around its failure plane: the
/// shear box (`shear_small.toml`, the band across both shear planes) or the study's bending
/// test (`bend_small.toml`, the band at mid-span, where the tension side ruptures). The
/// stiffness is compared at `at_m` of travel, before the first failures.
fn strength_test(dir: &Path, file: &str, what: &str, half_default_mm: f64, at_m: f64) {
    let path = dir.join(file);
    let text = std::fs::read_to_string(&path).expect(file);
    let half = common::env_or("BENCH_HALF_WIDTH_MM", half_default_mm) * 1e-3;
    println!(
        "{what}, small stalk ({file}), band ±{:.2} mm around the failure plane",
        half * 1e3
    );
    println!(
        "{:>10} {:>9} {:>9} {:>12} {:>10} {:>10} {:>12} {:>8} {:>9} {:>9}",
        "band (µm)",
        "spheres",
        "bonds",
        format!("F@{:.2}mm (N)", at_m * 1e3),
        "peak (N)",
        "vs none",
        "at (mm)",
        "broken",
        "steps",
        "wall (s)"
    );
    let mut base = None;
    // (ln d, ln peak) for the exponent: the band's d, or without a band the epidermis' 0.5 mm
    // (the study's EL size; the IP spheres are 0.45 mm).
    let mut law = Vec::new();
    for d in sizes() {
        let t = with_band(&text, d, half, None);
        let sc = cutface::experiment::Scenario::parse(&path, &t).expect("scenario");
        let mut prep = experiment::prepare(&sc, dir).expect("prepare");
        let n = prep.system.particles.len();
        let nb = prep.system.bonds.len();
        let w = Instant::now();
        let r = experiment::run(
            &mut prep,
            RunOptions {
                threads: 2,
                ..RunOptions::from_scenario(&sc)
            },
        )
        .expect("run");
        let peak = r.peak_force_n;
        let b = *base.get_or_insert(peak);
        law.push(((d.unwrap_or(500.0) * 1e-6).ln(), peak.ln()));
        let early = r
            .samples
            .iter()
            .find(|s| s.travel_m >= at_m)
            .map_or(f64::NAN, |s| s.force_n);
        println!(
            "{:>10} {:>9} {:>9} {:>12.3} {:>10.3} {:>+9.1}% {:>12.3} {:>8} {:>9} {:>9.1}",
            d.map_or("none".into(), |d| format!("{d:.0}")),
            n,
            nb,
            early,
            peak,
            100.0 * (peak / b - 1.0),
            r.travel_at_peak_m * 1e3,
            r.run.bonds_broken,
            r.run.steps,
            w.elapsed().as_secs_f64()
        );
    }
    if law.len() >= 2 {
        println!(
            "peak ∝ d^{:.2} (least squares over the {} sizes; 0 = set by the strength, 0.5 = by a crack's toughness σc√d)",
            slope(&law),
            law.len()
        );
    }
}

/// The least-squares slope of y on x.
fn slope(p: &[(f64, f64)]) -> f64 {
    let n = p.len() as f64;
    let (mx, my) = (
        p.iter().map(|q| q.0).sum::<f64>() / n,
        p.iter().map(|q| q.1).sum::<f64>() / n,
    );
    let sxy: f64 = p.iter().map(|q| (q.0 - mx) * (q.1 - my)).sum();
    let sxx: f64 = p.iter().map(|q| (q.0 - mx).powi(2)).sum();
    sxy / sxx
}

/// The cut with a band around the blade at each size: particle counts, cost, face Ra_c.
fn faces(fixtures: &Path) {
    // The scenarios may come from elsewhere: the study bench's calibrated ones, for instance
    // (`BENCH_SCENARIO_DIR=target/bench-study-k4/scenarios`).
    let dir = &std::env::var("BENCH_SCENARIO_DIR").map_or(fixtures.to_path_buf(), PathBuf::from);
    let full = std::env::var("BENCH_STALK").is_ok_and(|s| s == "full");
    let stem = if full { "cut" } else { "cut_small" };
    let text = std::fs::read_to_string(dir.join(format!("{stem}.toml"))).expect("cut scenario");
    let conv = std::fs::read_to_string(dir.join("cut_conventional.toml")).expect("disc");
    let angles = std::env::var("BENCH_ANGLES").unwrap_or_else(|_| "10,25,45,75".into());
    let disc = common::env_or("BENCH_DISC", u8::from(full)) == 1;
    let seeds = common::env_or("BENCH_SEEDS", 1usize);
    let half = common::env_or("BENCH_HALF_WIDTH_MM", 0.5) * 1e-3;
    // The band around the root piece's face (the blade's lower face), which is the face scored.
    let center = common::env_or("BENCH_CENTER_MM", if full { 12.5 } else { 2.5 }) * 1e-3;
    let jobs = common::env_or("BENCH_JOBS", 2usize);
    let tmp = tempfile::tempdir().expect("temp dir");
    let out = std::env::var("BENCH_OUT")
        .map(PathBuf::from)
        .unwrap_or_else(|_| tmp.path().to_path_buf());
    std::fs::create_dir_all(&out).expect("out");
    println!(
        "faces: {}/{stem}.toml, angles {angles}{}, band ±{:.2} mm around z = {:.2} mm (the root face), {} seed(s)",
        dir.display(),
        if disc { " + the disc" } else { "" },
        half * 1e3,
        center * 1e3,
        seeds
    );
    println!(
        "{:>10} {:>14} {:>9} {:>9} {:>9} {:>8} {:>9} {:>16} {:>7}  fracture",
        "band (µm)",
        "run",
        "spheres",
        "face (µm)",
        "steps",
        "wall (s)",
        "Ft (N)",
        "Ra_c (µm) m ± SD",
        "qc warn"
    );
    for d in sizes() {
        let tag = d.map_or("none".to_string(), |d| format!("{d:.0}um"));
        let mut files = Vec::new();
        let seeded = |t: &str| {
            if seeds > 1 {
                t.replace("[stalk]\n", "[stalk]\npacking = \"random\"\n")
            } else {
                t.to_string()
            }
        };
        let write = |name: &str, t: &str| -> ScenarioFile {
            let p = out.join(format!("{name}_{tag}.toml"));
            std::fs::write(&p, with_band(&seeded(t), d, half, Some(center))).expect("write");
            // Relative paths (an STL tool) would start from the fixtures; these have none.
            ScenarioFile::load(&p).expect("scenario")
        };
        if disc {
            let c = if full {
                conv.clone()
            } else {
                // The disc on the small stalk: cut_small's stalk, clamps and cut, the disc.
                text.replace(
                    "kind = \"modular\"\nblade_angle_deg = 30.0\n",
                    "kind = \"conventional\"\n",
                )
            };
            files.push(write("disc", &c));
        }
        // The disc first: on the full stalk it is the longest run, so the jobs end together.
        files.push(write(stem, &text));
        let mut axes = vec![format!("blade_angle_deg={angles}")
            .parse::<SweepAxis>()
            .expect("angles")];
        if seeds > 1 {
            let list: Vec<String> = (1..=seeds).map(|s| s.to_string()).collect();
            axes.push(
                format!("stalk.seed={}", list.join(","))
                    .parse::<SweepAxis>()
                    .expect("seeds"),
            );
        }
        let cases = sweep::expand(&files, &axes).expect("expand");
        let w = Instant::now();
        let rep = sweep::run_sweep(
            &cases,
            &axes,
            &SweepOptions {
                out: out.join(&tag),
                jobs,
                threads: 1,
                section: cutface::section::Params::default(),
                resume: true,
                on_done: None,
                ran_as: "all".into(),
                progress: None,
            },
        )
        .expect("sweep");
        let res = &rep.results;
        let scores = cutface::table::Table::read_csv(&out.join(&tag).join("scores.csv"))
            .expect("scores.csv");
        for k in 0..res.rows.len() {
            let col = |c: &str| res.get(k, c).unwrap_or("").to_string();
            let run = col("run");
            let mut ra = Vec::new();
            let mut warn = 0;
            for j in 0..scores.rows.len() {
                if scores.get(j, "cut_id") == Some(run.as_str()) {
                    if let Some(v) = scores.get(j, "ra_c_um").and_then(|v| v.parse::<f64>().ok()) {
                        ra.push(v);
                    }
                    warn += usize::from(
                        scores
                            .get(j, "qc")
                            .is_some_and(|q| q.contains("flat cut through")),
                    );
                }
            }
            let (m, sd) = if ra.is_empty() {
                (f64::NAN, f64::NAN)
            } else {
                mean_sd(&ra)
            };
            let wall = rep
                .timings
                .get(k, "wall_s")
                .and_then(|v| v.parse::<f64>().ok())
                .unwrap_or(f64::NAN);
            println!(
                "{:>10} {:>14} {:>9} {:>9} {:>9} {:>8.1} {:>9} {:>8.1} ± {:>5.1} {:>7}  {}",
                tag,
                run.chars()
                    .rev()
                    .take(14)
                    .collect::<String>()
                    .chars()
                    .rev()
                    .collect::<String>(),
                col("particles"),
                col("particle_size_um"),
                col("steps"),
                wall,
                col("peak_tangential_n"),
                m,
                sd,
                format!("{warn}/{}", ra.len()),
                col("fracture_mode")
            );
        }
        println!(
            "{tag}: sweep wall {:.1} s; results {}",
            w.elapsed().as_secs_f64(),
            out.join(&tag).display()
        );
    }
}

fn main() {
    if std::env::args().any(|a| a == "--list") {
        return;
    }
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("fixtures/scenarios");
    let what: Vec<String> = std::env::args()
        .skip(1)
        .filter(|a| ["floor", "shear", "bend", "faces"].contains(&a.as_str()))
        .collect();
    let all = what.is_empty();
    let on = |w: &str| all || what.iter().any(|a| a == w);
    println!(
        "cores {}; load: {}",
        std::thread::available_parallelism().map_or(0, |n| n.get()),
        std::fs::read_to_string("/proc/loadavg")
            .unwrap_or_default()
            .trim()
    );
    if on("floor") {
        floor();
    }
    if on("shear") {
        strength_test(&dir, "shear_small.toml", "shear box", 1.0, 0.3e-3);
    }
    if on("bend") {
        strength_test(&dir, "bend_small.toml", "bending test", 0.5, 0.5e-3);
    }
    if on("faces") {
        faces(&dir);
    }
    println!("peak RSS {:.1} MB", common::peak_rss_mb());
}
