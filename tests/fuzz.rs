//! Fuzzing that keeps running in CI: seeded mutations of the shipped seed files through every
//! reader of outside input (particle formats, bond files, manifests and tables, scenario TOML,
//! formulas), bounded in time; plus the crashing inputs of issue 12, rebuilt from its
//! description, as regression files under `tests/fuzz_regressions/`.
//!
//! A reader may refuse any mutated input, but it must return (an `Err` is fine): no panic, no
//! abort on a giant allocation, no hang. `CUTFACE_FUZZ_CASES` sets the mutations per seed
//! (default 120; a long local run: `CUTFACE_FUZZ_CASES=20000 cargo test --release --test main
//! fuzz::`). A crash leaves its input in `target/fuzz-crashes/` for a regression file.

use cutface::experiment::Scenario;
use cutface::manifest::Manifest;
use cutface::model::Formula;
use cutface::render::io::{read_bonds, read_particles, ParticleSnapshot, ReadOptions};
use cutface::table::Table;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

fn regressions() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/fuzz_regressions")
}

fn cases() -> usize {
    std::env::var("CUTFACE_FUZZ_CASES")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(120)
}

/// Tokens that broke readers before: extreme counts, non-finite and huge numbers, keywords
/// out of place, nothing.
const SPECIAL: &[&str] = &[
    "18446744073709551615",
    "18446744073709551616",
    "9223372036854775807",
    "100000000000000",
    "4294967296",
    "-1",
    "0",
    "nan",
    "inf",
    "-inf",
    "1e309",
    "1e-320",
    "",
    "POINTS",
    "LINES",
    "CELL_DATA",
    "ITEM:",
    "ITEM: ATOMS id x y z radius",
    "ITEM: NUMBER OF ATOMS",
    "\"",
    "<",
    "[",
    "=",
    "(",
    "))",
];

/// One seeded mutation of `text`: replace a token by a special one, delete / duplicate / swap
/// lines, truncate, or flip a byte to a printable character.
fn mutate(text: &str, rng: &mut ChaCha8Rng) -> String {
    let mut lines: Vec<String> = text.lines().map(str::to_string).collect();
    if lines.is_empty() {
        lines.push(String::new());
    }
    let rounds = rng.gen_range(1..=3);
    for _ in 0..rounds {
        let li = rng.gen_range(0..lines.len());
        match rng.gen_range(0..7) {
            0 | 1 => {
                let mut toks: Vec<String> =
                    lines[li].split_whitespace().map(str::to_string).collect();
                let s = SPECIAL[rng.gen_range(0..SPECIAL.len())].to_string();
                if toks.is_empty() {
                    toks.push(s);
                } else {
                    let k = rng.gen_range(0..toks.len());
                    toks[k] = s;
                }
                lines[li] = toks.join(" ");
            }
            2 => {
                if lines.len() > 1 {
                    lines.remove(li);
                }
            }
            3 => {
                let l = lines[li].clone();
                lines.insert(li, l);
            }
            4 => {
                let lj = rng.gen_range(0..lines.len());
                lines.swap(li, lj);
            }
            5 => lines.truncate(li.max(1)),
            _ => {
                let mut b = lines[li].clone().into_bytes();
                if !b.is_empty() {
                    let k = rng.gen_range(0..b.len());
                    b[k] = rng.gen_range(0x20u8..0x7f);
                }
                lines[li] = String::from_utf8_lossy(&b).into_owned();
            }
        }
    }
    let mut s = lines.join("\n");
    if rng.gen_bool(0.8) {
        s.push('\n');
    }
    s
}

/// Runs `f` on `n` mutations of `seed`, failing (with the input saved) on a panic; returns the
/// number of inputs accepted.
fn fuzz(name: &str, seed: &str, n: usize, mut f: impl FnMut(&str)) -> usize {
    let mut rng = ChaCha8Rng::seed_from_u64(name.bytes().fold(1469598103934665603u64, |h, b| {
        (h ^ b as u64).wrapping_mul(1099511628211)
    }));
    let mut ok = 0;
    for i in 0..n {
        let m = mutate(seed, &mut rng);
        if catch_unwind(AssertUnwindSafe(|| f(&m))).is_err() {
            let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("target/fuzz-crashes");
            std::fs::create_dir_all(&dir).unwrap();
            let p = dir.join(format!("{name}-{i}"));
            std::fs::write(&p, &m).unwrap();
            panic!(
                "{name}: mutation {i} panicked; input saved to {}",
                p.display()
            );
        }
        ok += 1;
    }
    ok
}

fn seeds(dir: &Path) -> Vec<PathBuf> {
    let mut v: Vec<PathBuf> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| {
            p.is_file() && !p.ends_with("README.md") && !p.to_string_lossy().contains("in.")
        })
        .collect();
    v.sort();
    v
}

/// Every particle reader (LAMMPS/LIGGGHTS dump, Yade text, VTK legacy, VTP, EDEM via
/// detection) on mutations of the shipped real-tool files and the regression files.
#[test]
fn particle_readers_survive_mutations_of_the_seed_files() {
    let t0 = Instant::now();
    let d = tempfile::tempdir().unwrap();
    let mut files = seeds(&crate::util::fixtures().join("formats"));
    files.extend(
        seeds(&regressions())
            .into_iter()
            .filter(|p| !p.extension().is_some_and(|e| e == "txt" || e == "csv")),
    );
    let mut total = 0;
    for f in &files {
        let seed = std::fs::read_to_string(f).unwrap();
        let name = f.file_name().unwrap().to_string_lossy().into_owned();
        let target = d.path().join(&name);
        total += fuzz(&name, &seed, cases(), |m| {
            std::fs::write(&target, m).unwrap();
            let _ = read_particles(&target, &ReadOptions::default());
        });
    }
    assert!(total >= files.len() * cases());
    // Bounded: CI must stay fast (≈ 1 s here for 120 cases per seed).
    assert!(
        t0.elapsed() < Duration::from_secs(60) || cases() > 120,
        "{:?}",
        t0.elapsed()
    );
}

/// Bond readers (dump local, VTP/VTK lines) on mutations of the shipped bond files.
#[test]
fn bond_readers_survive_mutations() {
    let d = tempfile::tempdir().unwrap();
    let f = crate::util::fixtures().join("formats");
    // Particles with every id a bond file could name (the examples use small ids).
    let particles = ParticleSnapshot {
        ids: (0..64).map(cutface::render::io::FileId).collect(),
        positions: (0..64).map(|i| [i as f64 * 1e-3, 0.0, 0.0]).collect(),
        radii: vec![5e-4; 64],
        ..ParticleSnapshot::default()
    };
    for name in [
        "lammps_dump_local_example.txt",
        "bonds_example.vtp",
        "liggghts_dump_0.vtk",
    ] {
        let seed = std::fs::read_to_string(f.join(name)).unwrap();
        let target = d.path().join(name);
        fuzz(&format!("bonds-{name}"), &seed, cases(), |m| {
            std::fs::write(&target, m).unwrap();
            let _ = read_bonds(&target, &ReadOptions::default(), &particles);
        });
    }
}

/// Manifests and tables: the shipped manifest and scores tables, mutated.
#[test]
fn manifest_and_table_readers_survive_mutations() {
    let d = tempfile::tempdir().unwrap();
    let fx = crate::util::fixtures();
    for (name, path) in [
        ("manifest", fx.join("sections/manifest.csv")),
        ("golden", fx.join("sections/golden_scores.csv")),
    ] {
        let seed = std::fs::read_to_string(&path).unwrap();
        let target = d.path().join(format!("{name}.csv"));
        fuzz(name, &seed, cases(), |m| {
            let _ = Table::parse_csv(&target, m.as_bytes());
            std::fs::write(&target, m).unwrap();
            if let Ok(man) = Manifest::read(&target) {
                for r in 0..man.table.rows.len() {
                    let _ = man.crop(r);
                    let _ = man.number(r, "um_per_px");
                }
            }
        });
    }
}

/// Scenario TOML through the public parser (`Scenario::parse` validates too).
#[test]
fn scenario_parser_survives_mutations() {
    let dir = crate::util::fixtures().join("scenarios");
    for name in [
        "shear.toml",
        "cut.toml",
        "cut_small.toml",
        "geometry_table.toml",
    ] {
        let p = dir.join(name);
        let seed = std::fs::read_to_string(&p).unwrap();
        fuzz(name, &seed, cases(), |m| {
            let _ = Scenario::parse(&p, m);
        });
    }
}

/// Formulas: parsed and, when they parse, evaluated on ones.
#[test]
fn formula_parser_survives_mutations() {
    let seeds = [
        "1 + 0.02 * (temp_c - 20)",
        "if(moisture_pct > 60, 1.1, 0.9) * exp(-0.5 * (feed_m_s / 2)^2)",
        "sqrt(abs(x)) / max(1e-9, min(y, 3)) + ln(2) * pow(x, 2)",
        "((((a))))",
    ];
    for (i, s) in seeds.iter().enumerate() {
        // Formulas are one line: mutate a spaced-out copy so token edits hit operators too.
        let spaced = s.replace('(', " ( ").replace(')', " ) ");
        fuzz(&format!("formula-{i}"), &spaced, cases() * 4, |m| {
            let text = m.replace('\n', " ");
            if let Ok(f) = Formula::parse(&text, "fuzz") {
                let v = vec![1.0; f.names.len()];
                let _ = f.eval(&v);
            }
        });
    }
}

fn read_err(name: &str) -> String {
    let p = regressions().join(name);
    match read_particles(&p, &ReadOptions::default()) {
        Ok(s) => panic!("{name}: accepted ({} snapshot(s))", s.len()),
        Err(e) => e.to_string(),
    }
}

/// Issue 12, point 3: a count of u64::MAX in any VTK section panicked (`i + n > len`
/// overflowed; "capacity overflow"), `LINES 100000000000000 3` aborted on a 2.4 PB
/// allocation. Each is now an error naming the file and line, checked before allocating.
#[test]
fn vtk_counts_of_u64_max_are_errors_not_panics() {
    for name in [
        "vtk_points_u64max.vtk",
        "vtk_point_data_u64max.vtk",
        "vtk_scalars_ncomp_u64max.vtk",
        "vtk_field_u64max.vtk",
        "vtk_field_count_u64max.vtk",
        "vtk_vertices_u64max.vtk",
        "vtk_lines_u64max.vtk",
        "vtk_lines_2_4_petabytes.vtk",
        "vtk_line_cell_size_u64max.vtk",
        "vtk_cell_data_u64max.vtk",
        "vtk_cell_types_u64max.vtk",
        "vtk_lookup_table_u64max.vtk",
        "vtk_cells_u64max.vtk",
        "vtk_cells_size_u64max.vtk",
        "vtk_offsets_u64max.vtk",
        "vtp_points_u64max.vtp",
    ] {
        let e = read_err(name);
        assert!(e.contains(name), "{name}: {e}");
        assert!(e.len() < 300, "{name}: {e}");
    }
}

/// Issue 12, point 3: bond lines past the points, a scaled LAMMPS box of zero size, all
/// particles on one point were accepted; point 8: unknown LAMMPS `UNITS` ignored silently.
#[test]
fn degenerate_particle_files_are_refused_with_the_cause() {
    for (name, want) in [
        (
            "vtk_bond_past_points.vtk",
            "names point 7 beyond the 2 points",
        ),
        ("vtp_bond_past_points.vtp", "names point 7 beyond"),
        (
            "lammps_scaled_box_zero_size.dump",
            "box has no size along x",
        ),
        (
            "lammps_all_on_one_point.dump",
            "all 3 particles are at one point",
        ),
        (
            "lammps_unknown_units.dump",
            "UNITS `furlongs` is not a LAMMPS unit style",
        ),
    ] {
        let e = read_err(name);
        assert!(e.contains(want), "{name}: {e}");
    }
}

/// Issue 12, point 6: a formula with 20,000 nested parentheses overflowed the stack.
#[test]
fn deeply_nested_formula_is_an_error() {
    let text =
        std::fs::read_to_string(regressions().join("formula_20000_parentheses.txt")).unwrap();
    let e = Formula::parse(text.trim(), "effects.toml: effect.x.factor")
        .expect_err("refused")
        .to_string();
    assert!(
        e.contains("40001 characters long, above the limit of 2000"),
        "{e}"
    );
    // Nesting within the length limit: 33 levels refused at the 33rd `(`, 32 accepted.
    let deep = |n: usize| format!("{}x{}", "(".repeat(n), ")".repeat(n));
    let e = Formula::parse(&deep(33), "k").err().unwrap().to_string();
    assert!(e.contains("deeper than 32 levels (at column 33)"), "{e}");
    assert_eq!(Formula::parse(&deep(32), "k").unwrap().eval(&[2.5]), 2.5);
    // A long flat chain at the length limit (1000 additions) parses and evaluates: the limits
    // keep recursion shallow without refusing ordinary formulas.
    let chain = vec!["x"; 1000].join("+");
    let f = Formula::parse(&chain, "k").unwrap();
    assert_eq!(f.eval(&[1.0]), 1000.0);
    let too_long = "x+".repeat(1001) + "x";
    let e = Formula::parse(&too_long, "k").err().unwrap().to_string();
    assert!(e.contains("above the limit of 2000"), "{e}");
}

/// Issue 12, point 5: a manifest `um_per_px = NaN` silently became "no calibration".
#[test]
fn manifest_nan_is_an_error_naming_the_cell() {
    let e = Manifest::read(&regressions().join("manifest_um_per_px_nan.csv"))
        .expect_err("refused")
        .to_string();
    assert!(
        e.contains("manifest_um_per_px_nan.csv")
            && e.contains("`um_per_px`")
            && e.contains("line 2")
            && e.contains("`NaN`"),
        "{e}"
    );
}

/// Issue 12, point 6: `compare` with values ≥ ~1e80 panicked inside statrs (Welch's degrees
/// of freedom overflowed to NaN).
#[test]
fn compare_refuses_values_too_large_for_the_statistics() {
    let t = Table::read_csv(&regressions().join("compare_values_1e80.csv")).unwrap();
    let cfg = cutface::stats::CompareConfig {
        metrics: vec!["ra_c_px".into()],
        resamples: 1000,
        ..Default::default()
    };
    let r = catch_unwind(AssertUnwindSafe(|| cutface::stats::compare(&t, &cfg)));
    let e = r.expect("no panic").expect_err("refused").to_string();
    assert!(
        e.contains("too large to compare") && e.contains("1e80"),
        "{e}"
    );
    // Just under the limit the figures are finite: 1e59-scale groups compare fine.
    let mut ok = t.clone();
    for r in ok.rows.iter_mut().take(3) {
        r[1] = r[1].replace("e80", "e59");
    }
    let rep = cutface::stats::compare(&ok, &cfg).unwrap();
    assert!(rep.to_text().contains("ra_c_px"));
}
