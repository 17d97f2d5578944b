//! The hidden-effect test of the DEM in the workbench (issue 17), on the small stalk: DEM
//! "measurements" with a physical change the baseline model does not have, on three packings
//! the model never runs (seeds 101–103), and null sets (no change); the workbench, started
//! from the baseline (one free strength factor, two seeds), ranks four DEM candidates. Prints
//! the ranking, χ²/dof with and without the top candidate, the recovered parameter ± SE
//! against the truth, the runs each step cost, the supported candidates' test on held-out
//! packings (seeds 1001, 1002), and checks that a second identical validation makes no new run.
//!
//! Cases (`BENCH_CASES`, comma-separated; default the four small-stalk ones):
//! - `axial3`: axial bonds 3× stronger than transverse (`axial_strength` = 3) on the four
//!   conditions of `fixtures/workbench/conditions.csv`; candidates axial_strength,
//!   tension_shear_ratio, layer_strength, bond_stiffness. `null`: the same, no change.
//! - `rate`: a rate-dependent strength (`rate_strength` = 0.2) on the five conditions of
//!   `conditions_rates.csv` (the tensile test at 0.2 and 0.02 m/s added); candidates
//!   rate_strength, axial_strength, tension_shear_ratio, bond_stiffness. `null_rates`: the
//!   same, no change.
//! - `full_axial3`, `full_null`: as `axial3` and `null` on the study's stalk
//!   (`fixtures/workbench/full/`: the cut on the 5.5 mm × 26 mm stalk of about 4,500 spheres,
//!   the tensile and compression tests on a 12 mm piece of it; runs of 14–60 s, so hours).
//! - `full_tests_axial3`, `full_tests_null`: the same hidden effect and null set on the study's
//!   stalk's calibration tests alone (`fixtures/workbench/full/dem_tests.toml`: the tensile
//!   and compression tests of the 12 mm piece and the tensile test of its pith core, peak force
//!   and travel at the peak; runs of 6–16 s): the tests that tell the three effects of
//!   `full_axial3` apart (stop 34).
//!
//! Commands:
//!
//!     cargo bench --bench dem_workbench            # ~30 min on 2 cores
//!     BENCH_CASES=rate,null_rates cargo bench --bench dem_workbench
//!     BENCH_CASES=full_axial3,full_null cargo bench --bench dem_workbench   # ~2–3 h
//!     BENCH_CASES=full_tests_axial3,full_tests_null cargo bench --bench dem_workbench
//!
//! Env: CUTFACE_BENCH_DIR keeps the cache between runs (default: a temporary folder).

use std::path::{Path, PathBuf};
use std::process::Command;

fn bin() -> PathBuf {
    PathBuf::from(env!("CARGO_BIN_EXE_cutface"))
}

fn cutface(dir: &Path, args: &[&str]) -> String {
    let o = Command::new(bin())
        .args(args)
        .current_dir(dir)
        .output()
        .expect("run cutface");
    let text = String::from_utf8_lossy(&o.stdout).into_owned();
    assert!(
        o.status.success(),
        "{text}\n{}",
        String::from_utf8_lossy(&o.stderr)
    );
    text
}

/// One hidden-effect validation: its model file (in the bench folder), the conditions file
/// (in fixtures/workbench), the hidden DEM effect (None: a null set) and the four candidates.
struct Case {
    name: &'static str,
    model: &'static str,
    conditions: &'static str,
    hidden: Option<&'static str>,
    candidates: [&'static str; 4],
}

fn main() {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let keep = std::env::var_os("CUTFACE_BENCH_DIR").map(PathBuf::from);
    let tmp = tempfile::tempdir().expect("temp dir");
    let d = keep.unwrap_or_else(|| tmp.path().to_path_buf());
    std::fs::create_dir_all(&d).expect("bench dir");
    let wb = root.join("fixtures/workbench");
    // The model file of `dir` (small stalk: fixtures/workbench; the study's stalk: its
    // `full/`) written into the bench folder as `file`, its scenarios by absolute path.
    let write_model = |dir: &Path, src: &str, file: &str| {
        let mut model = std::fs::read_to_string(dir.join(src)).expect("model file");
        for s in [
            "cut.toml",
            "tension.toml",
            "compression.toml",
            "tension_pith.toml",
        ] {
            model = model.replace(
                &format!("\"{s}\""),
                &format!("\"{}\"", dir.join(s).display()),
            );
        }
        std::fs::write(d.join(file), model).expect("model");
    };
    write_model(&wb, "dem.toml", "dem.toml");
    write_model(&wb.join("full"), "dem.toml", "dem_full.toml");
    write_model(&wb.join("full"), "dem_tests.toml", "dem_full_tests.toml");
    let four = [
        "axial_strength",
        "tension_shear_ratio",
        "layer_strength",
        "bond_stiffness",
    ];
    let rates = [
        "rate_strength",
        "axial_strength",
        "tension_shear_ratio",
        "bond_stiffness",
    ];
    let case = |name, model, conditions, hidden, candidates| Case {
        name,
        model,
        conditions,
        hidden,
        candidates,
    };
    let cases = [
        case(
            "axial3",
            "dem.toml",
            "conditions.csv",
            Some("axial_strength=3"),
            four,
        ),
        case("null", "dem.toml", "conditions.csv", None, four),
        case(
            "rate",
            "dem.toml",
            "conditions_rates.csv",
            Some("rate_strength=0.2"),
            rates,
        ),
        case(
            "null_rates",
            "dem.toml",
            "conditions_rates.csv",
            None,
            rates,
        ),
        case(
            "full_axial3",
            "dem_full.toml",
            "conditions.csv",
            Some("axial_strength=3"),
            four,
        ),
        case("full_null", "dem_full.toml", "conditions.csv", None, four),
        case(
            "full_tests_axial3",
            "dem_full_tests.toml",
            "full/conditions_tests.csv",
            Some("axial_strength=3"),
            four,
        ),
        case(
            "full_tests_null",
            "dem_full_tests.toml",
            "full/conditions_tests.csv",
            None,
            four,
        ),
    ];
    let chosen =
        std::env::var("BENCH_CASES").unwrap_or_else(|_| "axial3,null,rate,null_rates".into());
    for Case {
        name,
        model,
        conditions,
        hidden,
        candidates,
    } in cases
    {
        if !chosen.split(',').any(|x| x.trim() == name) {
            continue;
        }
        let cond = wb.join(conditions);
        let c = cond.to_str().unwrap();
        let cands: Vec<&str> = candidates.iter().flat_map(|k| ["--candidate", k]).collect();
        let meas = format!("{name}.csv");
        if !d.join(&meas).exists() {
            let mut a = vec![
                "validate",
                "--model",
                model,
                "--synthesize",
                c,
                "--synth-seeds",
                "101,102,103",
                "--synth-out",
                &meas,
                "--cache",
                "cache",
            ];
            if let Some(h) = hidden {
                a.extend(["--hidden", h]);
            }
            cutface(&d, &a);
        }
        let t0 = std::time::Instant::now();
        let out = format!("v_{name}");
        let mut a = vec![
            "validate",
            "--model",
            model,
            "--measured",
            &meas,
            "--cache",
            "cache",
            "--out",
            &out,
            "--no-plots",
            "--no-history",
        ];
        a.extend(&cands);
        let text = cutface(&d, &a);
        println!(
            "=== {name} (hidden: {}), {:.0} s",
            hidden.unwrap_or("none"),
            t0.elapsed().as_secs_f64()
        );
        for l in text.lines().filter(|l| {
            l.starts_with("model: DEM runs")
                || l.starts_with("misfit")
                || l.starts_with("  strength")
                || l.trim_start().starts_with(|c: char| c.is_ascii_digit())
                || l.starts_with("  -    (model")
                || l.starts_with("missing effect")
                || l.starts_with("  NOT TOLD APART")
                || l.starts_with("  - ")
                || l.starts_with("no candidate effect")
                || l.starts_with("  held out:")
        }) {
            println!("{l}");
        }
        // The cache: the same validation again makes no run.
        let again = cutface(&d, &a);
        let line = again
            .lines()
            .find(|l| l.starts_with("model: DEM runs"))
            .unwrap_or("")
            .to_string();
        println!("second identical validation: {line}");
    }
}
