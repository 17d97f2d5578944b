//! The DEM in the workbench (`model = "dem"`) end to end on the small stalk: DEM measurements
//! with a hidden effect (`--synthesize`), a validation that runs the DEM, the run cache (a
//! second identical validation makes no run), the model file's refusals, `[observe]`, and
//! issue 17's hidden-effect test (the ranking of four DEM candidates, the null set; a few
//! minutes — the bench `cargo bench --bench dem_workbench` prints the same runs in full).

use crate::util::{fixtures, run_in, text};
use std::path::Path;

/// A model file in `dir` on the workbench fixtures: the cut at one angle and the tensile test,
/// `seeds` seeds, plus `extra` lines.
fn model_file(dir: &Path, seeds: usize, extra: &str) -> std::path::PathBuf {
    let wb = fixtures().join("workbench");
    let text = format!(
        "model = \"dem\"\nscenario_column = \"test\"\nseeds = {seeds}\nthreads = 1\njobs = 2\n\
         observables = [\"peak_radial_n\", \"peak_tangential_n\", \"peak_force_n\"]\n\
         {extra}\n\
         [scenarios]\ncut = \"{}\"\ntension = \"{}\"\n\
         [map]\nblade_angle_deg = \"tool.blade_angle_deg\"\n\
         [params.strength]\nscale = [\"bonds.*.normal_strength_pa\", \"bonds.*.shear_strength_pa\"]\n\
         value = 1\nlo = 0.3\nhi = 3\n",
        wb.join("cut.toml").display(),
        wb.join("tension.toml").display()
    );
    let p = dir.join("dem.toml");
    std::fs::write(&p, text).unwrap();
    p
}

fn report(dir: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(dir.join("report.json")).unwrap()).unwrap()
}

/// The notes' `DEM runs: N made, M found in the run cache, F failed` figures.
fn runs(r: &serde_json::Value) -> (usize, usize, usize) {
    let line = r["model_notes"]
        .as_array()
        .unwrap()
        .iter()
        .filter_map(|n| n.as_str())
        .find(|n| n.starts_with("DEM runs:"))
        .expect("a DEM runs note")
        .to_string();
    let nums: Vec<usize> = line
        .split(|c: char| !c.is_ascii_digit())
        .filter(|t| !t.is_empty())
        .map(|t| t.parse().unwrap())
        .collect();
    (nums[0], nums[1], nums[2])
}

/// The report of `validate` in `d` with `model` on `measured`, fitted without a candidate
/// search, through the run cache `cache`, into `out/`.
fn fit_only(d: &Path, model: &str, measured: &str, out: &str) -> serde_json::Value {
    let args = [
        "validate",
        "--model",
        model,
        "--measured",
        measured,
        "--cache",
        "cache",
        "--out",
        out,
        "--no-search",
        "--no-plots",
    ];
    let o = run_in(d, &args);
    assert!(o.status.success(), "{}", text(&o));
    report(&d.join(out))
}

/// DEM measurements in `d` for `conditions.csv` with `model` on packings 101 and 102 (plus
/// `extra` flags: a hidden effect), into `measured.csv` through the run cache `cache`.
fn synthesize(d: &Path, model: &str, extra: &[&str]) -> cutface::table::Table {
    synthesize_from(d, model, "conditions.csv", "101,102", "measured.csv", extra)
}

/// DEM measurements in `d` for the conditions file `conditions` with `model` on the packings
/// `seeds` (plus `extra` flags: a hidden effect), into `out` through the run cache `cache`.
fn synthesize_from(
    d: &Path,
    model: &str,
    conditions: &str,
    seeds: &str,
    out: &str,
    extra: &[&str],
) -> cutface::table::Table {
    let mut args = vec![
        "validate",
        "--model",
        model,
        "--synthesize",
        conditions,
        "--synth-seeds",
        seeds,
        "--synth-out",
        out,
        "--cache",
        "cache",
    ];
    args.extend(extra);
    let o = run_in(d, &args);
    assert!(o.status.success(), "{}", text(&o));
    cutface::table::Table::read_csv(&d.join(out)).unwrap()
}

#[test]
fn a_dem_validation_runs_the_dem_and_a_second_one_only_reads_the_cache() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    std::fs::write(
        d.join("conditions.csv"),
        "test,blade_angle_deg\ncut,30\ntension,\n",
    )
    .unwrap();
    let model = model_file(d, 2, "");
    let m = model.to_str().unwrap();
    // Measurements with axial bonds 3× stronger, on other packings than the model's.
    let t = synthesize(d, m, &["--hidden", "axial_strength=3"]);
    assert_eq!(t.rows.len(), 4, "2 conditions × 2 seeds");
    let col = |n: &str| t.columns.iter().position(|c| c == n).unwrap();
    let tension: Vec<f64> = t
        .rows
        .iter()
        .filter(|r| r[0] == "tension")
        .map(|r| r[col("peak_force_n")].parse().unwrap())
        .collect();
    // The small stalk's tensile peak is 6.2 N at ratio 1 (fixtures/workbench/tension.toml,
    // seed 1); axial bonds 3× stronger raise it ~2.5× (docs/dem.md).
    assert!(tension.iter().all(|&f| f > 11.0 && f < 20.0), "{tension:?}");

    let r1 = fit_only(d, m, "measured.csv", "v1");
    let (made, _, failed) = runs(&r1);
    assert!(made >= 4 && failed == 0, "{:?}", r1["model_notes"]);
    // The strength factor compensates for the missing axial strength: above 1.
    let s = r1["fit"]["params"][0]["value"].as_f64().unwrap();
    assert!(s > 1.1 && s < 3.0, "strength factor {s}");
    let chi = r1["error"]["overall"]["chi2"].as_f64().unwrap();

    // The same validation again: every run comes from the cache, the figures are the same.
    let r2 = fit_only(d, m, "measured.csv", "v2");
    let (made2, reused2, _) = runs(&r2);
    assert_eq!(made2, 0, "{:?}", r2["model_notes"]);
    assert!(reused2 >= 4);
    assert_eq!(r2["error"]["overall"]["chi2"].as_f64().unwrap(), chi);
    assert_eq!(r2["fit"]["params"][0]["value"].as_f64().unwrap(), s);
}

/// Runs `cutface` in `d` with `args`, checks it refused (exit 2) and returns its stderr.
fn refused(d: &Path, args: &[&str]) -> String {
    let o = run_in(d, args);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    String::from_utf8_lossy(&o.stderr).into_owned()
}

#[test]
fn a_dem_model_file_refuses_what_it_cannot_run() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    std::fs::write(
        d.join("m.csv"),
        "test,blade_angle_deg,rpm,peak_force_n\ntension,,300,6\ntension,,600,7\n",
    )
    .unwrap();
    let model = model_file(d, 2, "");
    let m = model.to_str().unwrap();
    // `rpm` varies but sets no scenario key.
    let e = refused(
        d,
        &[
            "validate",
            "--model",
            m,
            "--measured",
            "m.csv",
            "--condition",
            "test",
            "--condition",
            "rpm",
            "--cache",
            "c",
            "--no-search",
        ],
    );
    assert!(e.contains("`rpm` varies") && e.contains("[map] rpm"), "{e}");

    // A parameter key that matches nothing.
    let bad = model_file(d, 2, "").to_str().unwrap().to_string();
    let t = std::fs::read_to_string(&bad)
        .unwrap()
        .replace("bonds.*.shear_strength_pa", "bonds.*.nope");
    std::fs::write(&bad, t).unwrap();
    std::fs::write(d.join("t.csv"), "test,peak_force_n\ntension,6\n").unwrap();
    let e = refused(
        d,
        &[
            "validate",
            "--model",
            &bad,
            "--measured",
            "t.csv",
            "--cache",
            "c",
            "--no-search",
        ],
    );
    assert!(
        e.contains("params.strength") && e.contains("bonds.*.nope"),
        "{e}"
    );

    // Seeds on a stalk packed in rings would all be the same stalk.
    let rings = d.join("rings.toml");
    std::fs::write(
        &rings,
        format!(
            "model = \"dem\"\nseeds = 2\nscenario = \"{}\"\n[params.s]\nscale = [\"bonds.*.normal_strength_pa\"]\nvalue = 1\nlo = 0.5\nhi = 2\n",
            fixtures().join("scenarios/tension_small.toml").display()
        ),
    )
    .unwrap();
    let e = refused(
        d,
        &[
            "validate",
            "--model",
            rings.to_str().unwrap(),
            "--measured",
            "t.csv",
            "--cache",
            "c",
            "--no-search",
        ],
    );
    assert!(e.contains("packed in rings"), "{e}");

    // A DEM key in an analytic model file.
    std::fs::write(d.join("a.toml"), "model = \"analytic\"\nseeds = 3\n").unwrap();
    let e = refused(d, &["validate", "--model", "a.toml", "--measured", "t.csv"]);
    assert!(e.contains("a key of DEM models"), "{e}");
    // --cache with a model that runs nothing.
    let e = refused(d, &["validate", "--measured", "t.csv", "--cache", "c"]);
    assert!(e.contains("--cache"), "{e}");
}

/// `validate --plan`: no run is made; each round writes the runs the cache lacks as a sweep
/// plan (exit 3), two shards of `simulate --plan` make them, and the rounds end (exit 0) with
/// the report of a validation that made its runs itself; the same rounds again plan nothing.
#[test]
fn validate_plan_fans_its_runs_out_and_ends_with_the_direct_result() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    std::fs::write(
        d.join("t.csv"),
        "test,sample,peak_force_n\ntension,a,12\ntension,b,13\n",
    )
    .unwrap();
    let model = model_file(d, 2, "");
    let m = model.to_str().unwrap();
    let planned = [
        "validate",
        "--model",
        m,
        "--measured",
        "t.csv",
        "--cache",
        "planned",
        "--plan",
        "p.json",
        "--out",
        "vp",
        "--no-search",
        "--no-plots",
    ];
    let mut rounds = 0;
    let mut runs_planned = 0;
    loop {
        let o = run_in(d, &planned);
        if o.status.code() == Some(0) {
            break;
        }
        assert_eq!(o.status.code(), Some(3), "{}", text(&o));
        assert!(
            !d.join("vp/report.json").exists(),
            "no report while runs are pending"
        );
        let plan: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(d.join("p.json")).unwrap()).unwrap();
        assert_eq!(plan["made_by"], "validate");
        assert!(plan["out"].as_str().unwrap().ends_with("planned"));
        let n = plan["runs"].as_array().unwrap().len();
        // One condition × 2 seeds: the base point, then the Jacobian column, then steps.
        assert_eq!(n, 2, "{plan}");
        runs_planned += n;
        for shard in ["0/2", "1/2"] {
            let o = run_in(d, &["simulate", "--plan", "p.json", "--shard", shard]);
            assert!(o.status.success(), "{}", text(&o));
        }
        rounds += 1;
        assert!(rounds < 12, "the rounds do not end");
    }
    assert!(rounds >= 2, "{rounds} rounds");
    let rp = report(&d.join("vp"));
    assert_eq!(runs(&rp).0, 0, "a planned validation makes no run");

    let direct = [
        "validate",
        "--model",
        m,
        "--measured",
        "t.csv",
        "--cache",
        "direct",
        "--out",
        "vd",
        "--no-search",
        "--no-plots",
    ];
    let o = run_in(d, &direct);
    assert!(o.status.success(), "{}", text(&o));
    let rd = report(&d.join("vd"));
    assert_eq!(
        runs(&rd).0,
        runs_planned,
        "the direct validation made the planned runs"
    );
    assert_eq!(rp["fit"]["params"], rd["fit"]["params"]);
    assert_eq!(rp["error"], rd["error"]);

    // A plan option on a model that runs nothing, and a plan file that is not validate's own.
    let e = refused(
        d,
        &[
            "validate",
            "--measured",
            "t.csv",
            "--plan",
            "q.json",
            "--no-plots",
        ],
    );
    assert!(e.contains("--plan"), "{e}");
    std::fs::write(d.join("mine.json"), "{\"mine\": 1}\n").unwrap();
    let mut other = planned.to_vec();
    other[8] = "mine.json";
    let e = refused(d, &other);
    assert!(e.contains("--plan") && e.contains("mine.json"), "{e}");
    assert_eq!(
        std::fs::read_to_string(d.join("mine.json")).unwrap(),
        "{\"mine\": 1}\n"
    );
}

/// `[observe]` reads an observable from a result column of another name: the study's 0/1
/// failure flags from the run's share of faces the scorer flagged (`h1_tip_breakage_frac`),
/// fitted by their binomial likelihood, and face Ra_c in px from the run's `ra_c_px` — the
/// report's predictions are exactly the cached run's cells. A column no run writes is refused.
#[test]
fn observe_reads_failure_flags_and_face_roughness_from_the_runs_result_columns() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let wb = fixtures().join("workbench");
    let model = |observe: &str| {
        format!(
            "model = \"dem\"\nscenario_column = \"test\"\nthreads = 1\n\
             observables = [\"ra_c_px\"]\n\
             [observe]\n{observe}\n\
             [scenarios]\ncut = \"{}\"\ntension = \"{}\"\n\
             [map]\nblade_angle_deg = \"tool.blade_angle_deg\"\n\
             [params.strength]\nscale = [\"bonds.*.normal_strength_pa\"]\n\
             value = 1\nlo = 0.3\nhi = 3\nfree = false\n",
            wb.join("cut.toml").display(),
            wb.join("tension.toml").display()
        )
    };
    std::fs::write(
        d.join("dem.toml"),
        model("h1_tip_breakage = \"h1_tip_breakage_frac\"\nh3_oblique = \"h3_oblique_frac\""),
    )
    .unwrap();
    // Ten cuts at 30°, three of them flagged H1, one H3; a mean Ra_c of 4 px.
    let mut csv =
        String::from("test,blade_angle_deg,sample,h1_tip_breakage,h3_oblique,ra_c_px,ra_c_px_sd\n");
    for k in 0..10 {
        let ra = if k == 0 { "4,0.4" } else { "," };
        csv += &format!("cut,30,c{k},{},{},{ra}\n", k < 3, k == 9);
    }
    std::fs::write(d.join("m.csv"), csv).unwrap();
    let r = fit_only(d, "dem.toml", "m.csv", "v");
    assert_eq!(
        runs(&r).0,
        1,
        "one condition, one seed: {:?}",
        r["model_notes"]
    );
    // The one run's own cells.
    let runs_dir = d.join("cache/runs");
    let run = std::fs::read_dir(&runs_dir)
        .unwrap()
        .next()
        .unwrap()
        .unwrap()
        .path();
    let result: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(run.join("result.json")).unwrap()).unwrap();
    let cell = |c: &str| -> f64 { result["row"][c].as_str().unwrap().parse().unwrap() };
    let conds = r["worst"].as_array().expect("conditions × observables");
    let predicted = |obs: &str| -> f64 {
        conds
            .iter()
            .find(|c| c["observable"] == obs)
            .unwrap_or_else(|| panic!("no {obs} in {conds:?}"))["predicted"]
            .as_f64()
            .unwrap()
    };
    assert_eq!(predicted("h1_tip_breakage"), cell("h1_tip_breakage_frac"));
    assert_eq!(predicted("h3_oblique"), cell("h3_oblique_frac"));
    assert_eq!(predicted("ra_c_px"), cell("ra_c_px"));
    let noise = r["noise"].as_array().unwrap();
    let method = |obs: &str| {
        noise.iter().find(|n| n["observable"] == obs).unwrap()["method"]
            .as_str()
            .unwrap()
            .to_string()
    };
    assert!(method("h1_tip_breakage").contains("binomial"), "{noise:?}");
    // The flags are fitted against the run's simulated rate by the beta-binomial likelihood
    // over its faces: χ² of H1 is −2 ln B(k + a, n − k + b)/B(a, b), a = m·N + ½,
    // b = (1 − m)·N + ½, N the faces the run scored, k = 3 of n = 10.
    let notes = format!("{}", r["model_notes"]);
    assert!(notes.contains("beta-binomial"), "{notes}");
    let faces: f64 = result["row"]["faces_scored"]
        .as_str()
        .and_then(|c| c.split('/').next())
        .unwrap()
        .parse()
        .unwrap();
    assert!(faces >= 2.0, "the small cut scores its faces: {faces}");
    let m = cell("h1_tip_breakage_frac");
    let (a, b) = (m * faces + 0.5, (1.0 - m) * faces + 0.5);
    use statrs::function::beta::ln_beta;
    let want = -2.0 * (ln_beta(3.0 + a, 7.0 + b) - ln_beta(a, b));
    let per_obs = r["error"]["per_observable"]
        .as_array()
        .expect("per observable");
    let h1 = per_obs
        .iter()
        .find(|o| o["observable"] == "h1_tip_breakage")
        .expect("h1");
    let got = h1["chi2_n"].as_f64().expect("chi2_n") * h1["n"].as_f64().expect("n");
    assert!(
        (got - want).abs() < 1e-9 * want,
        "χ² of H1 {got}, want {want}"
    );
    assert!(method("ra_c_px").contains("ra_c_px_sd"), "{noise:?}");

    // A column no run writes (a typo) is refused, naming the key.
    std::fs::write(d.join("bad.toml"), model("h1_tip_breakage = \"h1_frac\"")).unwrap();
    let e = refused(
        d,
        &[
            "validate",
            "--model",
            "bad.toml",
            "--measured",
            "m.csv",
            "--cache",
            "cache",
            "--no-search",
        ],
    );
    assert!(
        e.contains("observe.h1_tip_breakage") && e.contains("`h1_frac`"),
        "{e}"
    );
}

/// The shipped small-stalk model `fixtures/workbench/dem.toml` (the cut, the tensile and the
/// compression test) as `dem.toml` in `d`, its scenarios by absolute path.
fn small_model(d: &Path) {
    let wb = fixtures().join("workbench");
    let model = std::fs::read_to_string(wb.join("dem.toml")).unwrap();
    let model = ["cut.toml", "tension.toml", "compression.toml"]
        .iter()
        .fold(model, |m, f| {
            m.replace(
                &format!("\"{f}\""),
                &format!("\"{}\"", wb.join(f).display()),
            )
        });
    std::fs::write(d.join("dem.toml"), model).unwrap();
}

/// `--probe` on the DEM: measured tensile and compression tests of a stalk whose axial bonds
/// are 3× stronger (packings 101–103) do not tell `axial_strength` from `tension_shear_ratio`
/// (both raise the tensile peak and leave the compression's), so the cut, which neither test
/// measures, is predicted by both at their fits:
/// - the synthesized table leaves out the cut's force columns, which no tensile or
///   compression row has (a column without values is refused as a measurement);
/// - each probe row's and observable's z is |Δ| / √(SD₁² + SD₂²) of the two predictions'
///   seed SDs (by hand from the report), no measurement SD (the table measures no cut), the
///   most telling first;
/// - the probe costs 2 rows × 2 candidates × 2 seeds = 8 runs, and a second identical call
///   makes none and reports the same probes.
///
/// About 2 minutes on 2 cores (the cut runs are the slow part).
#[test]
fn a_dem_probe_predicts_the_rivals_where_the_tests_do_not_tell_them_apart() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    small_model(d);
    std::fs::write(
        d.join("tests.csv"),
        "test,blade_angle_deg\ntension,\ncompression,\n",
    )
    .unwrap();
    std::fs::write(
        d.join("probe.csv"),
        "test,blade_angle_deg\ncut,10\ncut,75\n",
    )
    .unwrap();
    let t = synthesize_from(
        d,
        "dem.toml",
        "tests.csv",
        "101,102,103",
        "measured.csv",
        &["--hidden", "axial_strength=3"],
    );
    assert_eq!(
        t.columns,
        ["test", "blade_angle_deg", "sample", "peak_force_n"],
        "the cut's force columns are left out"
    );
    assert_eq!(t.rows.len(), 6);
    let probe = |out: &str| {
        let o = run_in(
            d,
            &[
                "validate",
                "--model",
                "dem.toml",
                "--measured",
                "measured.csv",
                "--cache",
                "cache",
                "--out",
                out,
                "--no-plots",
                "--no-history",
                "--candidate",
                "axial_strength",
                "--candidate",
                "tension_shear_ratio",
                "--probe",
                "probe.csv",
            ],
        );
        assert!(o.status.success(), "{}", text(&o));
        report(&d.join(out))
    };
    let r = probe("v1");
    let c = &r["candidates"];
    assert_eq!(
        c["ranking"][0]["name"], "axial_strength",
        "{}",
        c["ranking"]
    );
    let rivals: Vec<&str> = c["not_told_apart"]
        .as_array()
        .unwrap()
        .iter()
        .map(|k| k["name"].as_str().unwrap())
        .collect();
    assert_eq!(rivals, ["tension_shear_ratio"]);
    let probes = c["probes"].as_array().unwrap();
    assert!(!probes.is_empty() && probes.len() <= 4, "{probes:?}");
    let mut last_z = f64::INFINITY;
    for p in probes {
        assert!(
            p["condition"].as_str().unwrap().starts_with("test=cut"),
            "{p}"
        );
        let obs = p["observable"].as_str().unwrap();
        assert!(obs == "peak_radial_n" || obs == "peak_tangential_n", "{p}");
        assert!(
            p["noise_sd"].is_null() && p["replicates_for_3sd"].is_null(),
            "{p}"
        );
        let f = |k: &str| p[k].as_f64().unwrap();
        let z = (f("first_value") - f("rival_value")).abs()
            / (f("first_sd").powi(2) + f("rival_sd").powi(2)).sqrt();
        assert!((f("z") - z).abs() <= 1e-9 * z, "{p}: z by hand {z}");
        assert!(f("z") <= last_z, "most telling first: {probes:?}");
        last_z = f("z");
    }
    let notes: Vec<&str> = c["probe_notes"]
        .as_array()
        .unwrap()
        .iter()
        .map(|n| n.as_str().unwrap())
        .collect();
    assert!(
        notes
            .iter()
            .any(|n| n.starts_with("--probe: 8 simulation runs for 2 probe rows × 2 candidates")),
        "{notes:?}"
    );
    let again = probe("v2");
    assert_eq!(runs(&again).0, 0, "{}", again["model_notes"]);
    assert_eq!(again["candidates"]["probes"], c["probes"]);
}

/// Issue 17's hidden-effect test on the small stalk (the bench `cargo bench --bench
/// dem_workbench` prints the same runs in full). "Measurements" are made by the DEM on
/// packings the model never runs (seeds 101–103) at the four conditions of
/// fixtures/workbench/conditions.csv (the cut at 10° and 75°, the tensile and the compression
/// test): once with axial bonds 3× stronger than transverse (`axial_strength` = 3), once with
/// no change. The workbench starts from the baseline (one free strength factor, two seeds) and
/// ranks four DEM candidates.
/// - Hidden axial_strength = 3: `axial_strength` ranks first and is supported; with it χ² is
///   within the noise (below the χ² distribution's 99th percentile for its dof, the
///   measurements' only noise being the packings' scatter), and r is within 2 SE of 3.
/// - Null set: no candidate is supported.
///
/// A few minutes on 2 cores (about 300 runs of 1–2 s).
#[test]
fn the_workbench_finds_a_hidden_dem_effect_and_none_in_a_null_set() {
    use statrs::distribution::{ChiSquared, ContinuousCDF};
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    small_model(d);
    let cond = fixtures().join("workbench").join("conditions.csv");
    let cands = [
        "axial_strength",
        "tension_shear_ratio",
        "layer_strength",
        "bond_stiffness",
    ];
    let validate = |name: &str, hidden: Option<&str>| -> serde_json::Value {
        let meas = format!("{name}.csv");
        let hidden: Vec<&str> = hidden.map_or(Vec::new(), |h| vec!["--hidden", h]);
        synthesize_from(
            d,
            "dem.toml",
            cond.to_str().unwrap(),
            "101,102,103",
            &meas,
            &hidden,
        );
        let out = format!("v_{name}");
        let mut a = vec![
            "validate",
            "--model",
            "dem.toml",
            "--measured",
            &meas,
            "--cache",
            "cache",
            "--out",
            &out,
            "--no-plots",
            "--no-history",
        ];
        for c in &cands {
            a.extend(["--candidate", c]);
        }
        let o = run_in(d, &a);
        assert!(o.status.success(), "{}", text(&o));
        let r = report(&d.join(&out));
        // Every candidate contains the base model (at its null value), so none fits worse
        // than the base (stop 30: an exact refit warm-started at the surrogate's optimum
        // ended on a ridge at χ² 105.7 against the base's 59.7).
        let base = r["error"]["overall"]["chi2"].as_f64().unwrap();
        for k in r["candidates"]["ranking"].as_array().unwrap() {
            let chi2 = k["chi2"].as_f64().unwrap();
            assert!(
                chi2 <= base * (1.0 + 1e-6),
                "{name}: {} χ² {chi2} above the base's {base}",
                k["name"]
            );
        }
        r
    };

    let r = validate("axial3", Some("axial_strength=3"));
    let c = &r["candidates"];
    let ranking = c["ranking"].as_array().unwrap();
    let names: Vec<&str> = ranking
        .iter()
        .map(|k| k["name"].as_str().unwrap())
        .collect();
    assert_eq!(names.len(), 4, "four candidates ranked: {names:?}");
    let top = &ranking[0];
    assert_eq!(top["name"], "axial_strength", "ranking {names:?}");
    assert_eq!(top["supported"], true, "{top}");
    let base = r["error"]["overall"]["chi2_dof"].as_f64().unwrap();
    let (chi2, chi2_dof) = (
        top["chi2"].as_f64().unwrap(),
        top["chi2_dof"].as_f64().unwrap(),
    );
    let dof = (chi2 / chi2_dof).round();
    let p99 = ChiSquared::new(dof).unwrap().inverse_cdf(0.99);
    assert!(
        chi2 < p99,
        "with axial_strength: χ² {chi2:.1} on {dof} dof (99th percentile {p99:.1}); base χ²/dof {base:.2}"
    );
    assert!(
        base > 3.0 * chi2_dof,
        "the base misfits: χ²/dof {base:.2} vs {chi2_dof:.2}"
    );
    let rp = top["params"]
        .as_array()
        .unwrap()
        .iter()
        .find(|p| p["name"] == "r")
        .expect("the effect's parameter r");
    let (v, se) = (rp["value"].as_f64().unwrap(), rp["se"].as_f64().unwrap());
    assert!((v - 3.0).abs() < 2.0 * se, "r = {v:.3} ± {se:.3} against 3");

    let r = validate("null", None);
    let ranking = r["candidates"]["ranking"].as_array().unwrap();
    let supported: Vec<String> = ranking
        .iter()
        .filter(|k| k["supported"] == true)
        .map(|k| format!("{} (χ²/dof {})", k["name"], k["chi2_dof"]))
        .collect();
    assert!(supported.is_empty(), "null set, supported: {supported:?}");
}

/// `validate --plan` of `model` on `measured` in `d` (the run cache `c`, 10 % noise, no
/// candidate search), plus `extra`: writes the runs it needs to `plan` and makes none.
fn plan_validate(
    d: &Path,
    model: &str,
    measured: &str,
    plan: &str,
    extra: &[&str],
) -> std::process::Output {
    let mut args = vec![
        "validate",
        "--model",
        model,
        "--measured",
        measured,
        "--cache",
        "c",
        "--plan",
        plan,
        "--sigma-rel",
        "0.1",
        "--no-search",
        "--no-plots",
    ];
    args.extend_from_slice(extra);
    run_in(d, &args)
}

/// The built-in DEM effects of issue 17 act where their keys exist: `blade_edge_radius` sets
/// `tool.edge_radius_m`, which only a cut's scenario has, so on a model of the cut and the
/// tensile test it is built in (the tensile test's runs are left as they are) and on the
/// tensile test alone it is refused, naming the effect and its key (as a search candidate it
/// is skipped with that reason); `clamp_compliance` sets `clamps.compliance_m_n`, which every
/// scenario has. Planned, not run (`--plan`: exit 3 with the runs the model needs).
#[test]
fn dem_effects_act_on_the_conditions_whose_scenarios_have_their_keys() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    std::fs::write(d.join("t.csv"), "test,peak_force_n\ntension,6\n").unwrap();
    std::fs::write(
        d.join("ct.csv"),
        "test,blade_angle_deg,peak_force_n\ncut,30,5\ntension,,6\n",
    )
    .unwrap();
    let model = model_file(d, 1, "");
    let m = model.to_str().unwrap();
    let validate = |measured: &str, with: &str, plan: &str| {
        plan_validate(d, m, measured, plan, &["--with", with])
    };
    let e = {
        let o = validate("t.csv", "blade_edge_radius", "p0.json");
        assert_eq!(o.status.code(), Some(2), "{}", text(&o));
        String::from_utf8_lossy(&o.stderr).into_owned()
    };
    assert!(
        e.contains("dem_effect.blade_edge_radius") && e.contains("tool.edge_radius_m"),
        "{e}"
    );
    let planned = |measured: &str, with: &str, plan: &str| -> serde_json::Value {
        let o = validate(measured, with, plan);
        assert_eq!(o.status.code(), Some(3), "{with}: {}", text(&o));
        serde_json::from_str(&std::fs::read_to_string(d.join(plan)).unwrap()).unwrap()
    };
    let p = planned("t.csv", "clamp_compliance", "p1.json");
    let runs = p["runs"].as_array().unwrap();
    assert_eq!(runs.len(), 1, "{p}");
    // At its null value: the rigid clamps, the key written as a number.
    assert_eq!(runs[0]["scenario"]["clamps"]["compliance_m_n"], 0.0);
    let p = planned("ct.csv", "blade_edge_radius", "p2.json");
    let runs = p["runs"].as_array().unwrap();
    assert_eq!(runs.len(), 2, "{p}");
    let cut = runs
        .iter()
        .find(|r| r["scenario"]["tool"].is_object())
        .expect("the cut's run");
    assert_eq!(cut["scenario"]["tool"]["edge_radius_m"], 0.0);
}

/// A DEM model's `[map]` columns are condition columns without `--condition`: two tensile
/// tests at 0.2 and 0.02 m/s (`pull_speed_m_s` mapped to `tension.pull_speed_m_s`, not one of
/// the usual condition names) are two conditions, each run at its own speed — not one test
/// measured twice and run at the scenario's speed. `--condition test` still overrides: then
/// the speed sets nothing (one run, the scenario's 0.2 m/s). Planned, not run.
#[test]
fn a_dem_models_map_columns_are_conditions() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    std::fs::write(
        d.join("m.csv"),
        "test,pull_speed_m_s,peak_force_n\ntension,0.2,6\ntension,0.02,5\n",
    )
    .unwrap();
    let model = model_file(d, 1, "");
    let text0 = std::fs::read_to_string(&model).unwrap();
    std::fs::write(
        &model,
        text0.replace(
            "[map]\n",
            "[map]\npull_speed_m_s = \"tension.pull_speed_m_s\"\n",
        ),
    )
    .unwrap();
    let m = model.to_str().unwrap();
    let planned = |plan: &str, extra: &[&str]| -> Vec<f64> {
        let o = plan_validate(d, m, "m.csv", plan, extra);
        assert_eq!(o.status.code(), Some(3), "{}", text(&o));
        let p: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(d.join(plan)).unwrap()).unwrap();
        let mut v: Vec<f64> = p["runs"]
            .as_array()
            .unwrap()
            .iter()
            .map(|r| r["scenario"]["tension"]["pull_speed_m_s"].as_f64().unwrap())
            .collect();
        v.sort_by(f64::total_cmp);
        v
    };
    assert_eq!(planned("p1.json", &[]), [0.02, 0.2]);
    assert_eq!(planned("p2.json", &["--condition", "test"]), [0.2]);
}

/// Evaluations of a DEM model side by side on a pool's worker, each needing new runs, finish
/// (stop 32: `validate --with rate_strength` hung for good). A worker that made runs held the
/// run lock while it waited for the model's run pool, and a worker waiting on a rayon pool
/// takes other jobs of its own pool meanwhile: it took a sibling evaluation, which waited for
/// the lock it held itself. On a one-thread pool every sibling is the same worker's, so the
/// old code hung here every time. Three strengths of the tensile test (one seed: 3 runs of
/// about a second); a watchdog fails the test after 300 s instead of hanging the suite.
#[test]
fn parallel_dem_evaluations_on_one_worker_do_not_deadlock() {
    use rayon::prelude::*;
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path().to_path_buf();
    std::fs::write(d.join("t.csv"), "test,peak_force_n\ntension,6\n").unwrap();
    let model = model_file(&d, 1, "");
    let (tx, rx) = std::sync::mpsc::channel();
    std::thread::spawn(move || {
        cutface::experiment::dem_model::register();
        let mut spec = cutface::model::ModelSpec::load(&model).unwrap();
        spec.set_dem_cache(&d.join("c")).unwrap();
        spec.set_dem_progress(false);
        let table = cutface::table::Table::read_csv(&d.join("t.csv")).unwrap();
        let roles = cutface::validate::Roles {
            model_conditions: spec.condition_columns(),
            ..Default::default()
        };
        let data = cutface::validate::Dataset::from_table(&table, &roles).unwrap();
        let mut m = spec.build();
        let mut vars = data.vars.clone();
        m.prepare(data.rows_view(&mut vars)).unwrap();
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(1)
            .build()
            .unwrap();
        let peaks: Vec<f64> = pool.install(|| {
            [0.8, 1.0, 1.2]
                .par_iter()
                .map(|&s| {
                    let out = m.evaluate(&[s]).unwrap();
                    out[2]
                })
                .collect()
        });
        let _ = tx.send(peaks);
    });
    let peaks = rx
        .recv_timeout(std::time::Duration::from_secs(300))
        .expect("three DEM evaluations did not finish in 300 s: deadlocked");
    // The tensile peak rises with the strength factor (each a real run).
    assert!(
        peaks.iter().all(|p| p.is_finite()) && peaks[0] < peaks[1] && peaks[1] < peaks[2],
        "{peaks:?}"
    );
}

/// A force test that ends its travel before anything ruptures has no strength in its "peak":
/// the small stalk's radial compression ruptures at about 0.68 mm of its 1.2 mm
/// (`fixtures/workbench/compression.toml`, `cutface simulate`), so stopped at 0.3 mm its
/// peak is the force at the travel limit. The runs' rows say so (`peak_at_travel_limit`) and
/// the validation's notes name the condition; the full travel is not flagged.
#[test]
fn a_force_test_that_ends_before_it_ruptures_is_flagged() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let full = fixtures().join("workbench/compression.toml");
    let scenario = std::fs::read_to_string(&full).unwrap();
    assert!(scenario.contains("max_travel_m = 1.2e-3"));
    std::fs::write(
        d.join("short.toml"),
        scenario.replace("max_travel_m = 1.2e-3", "max_travel_m = 0.3e-3"),
    )
    .unwrap();
    std::fs::write(
        d.join("dem.toml"),
        format!(
            "model = \"dem\"\nscenario_column = \"test\"\nseeds = 1\nthreads = 1\n\
             observables = [\"peak_force_n\", \"travel_at_peak_mm\"]\n\
             [scenarios]\ncompression = \"{}\"\nshort = \"short.toml\"\n\
             [params.strength]\nscale = [\"bonds.*.normal_strength_pa\", \"bonds.*.shear_strength_pa\"]\n\
             value = 1\nlo = 0.3\nhi = 3\n",
            full.display()
        ),
    )
    .unwrap();
    std::fs::write(d.join("conditions.csv"), "test\ncompression\nshort\n").unwrap();
    let t = synthesize(d, "dem.toml", &[]);
    let col = |n: &str| t.columns.iter().position(|c| c == n).unwrap();
    for r in &t.rows {
        let travel: f64 = r[col("travel_at_peak_mm")].parse().unwrap();
        if r[0] == "short" {
            assert!(travel > 0.285 && travel < 0.301, "{r:?}");
        } else {
            assert!(travel > 0.4 && travel < 1.0, "{r:?}");
        }
    }
    let notes: Vec<String> = fit_only(d, "dem.toml", "measured.csv", "v")["model_notes"]
        .as_array()
        .unwrap()
        .iter()
        .map(|n| n.as_str().unwrap().to_string())
        .collect();
    let flagged: Vec<&String> = notes
        .iter()
        .filter(|n| n.contains("at the travel limit"))
        .collect();
    assert_eq!(flagged.len(), 1, "{notes:?}");
    assert!(flagged[0].starts_with("test=short: "), "{}", flagged[0]);
    assert!(
        flagged[0].contains("runs peaked in the last 5 %"),
        "{}",
        flagged[0]
    );
    // Every run of the short test (the fit's and its Jacobian's) is flagged.
    let counts: Vec<usize> = flagged[0]
        .split(|c: char| !c.is_ascii_digit())
        .filter(|s| !s.is_empty())
        .take(2)
        .map(|s| s.parse().unwrap())
        .collect();
    assert!(counts[0] >= 1 && counts[0] == counts[1], "{}", flagged[0]);
}
