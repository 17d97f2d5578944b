//! `cutface compare` end to end: the real binary on generated scores-like and forces-like
//! tables in temp folders, and the library on the same tables.

use crate::util::{run_in, text};
use cutface::stats::{compare, mann_whitney, welch_t, CompareConfig};
use cutface::table::Table;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};
use std::path::Path;

/// One tool group of a generated scores table.
struct Tool {
    name: &'static str,
    n: usize,
    mean_um: f64,
    sd_um: f64,
    /// Sections flagged H1, H2, H3 (the first ones of the group).
    flags: [usize; 3],
    /// Rows with status = failed (the last ones of the group).
    failed: usize,
}

const SCORE_COLUMNS: &[&str] = &[
    "sample",
    "source",
    "path",
    "tool",
    "blade_angle_deg",
    "ra_c_px",
    "ra_c_um",
    "ra_um",
    "rq_um",
    "rz_um",
    "rt_um",
    "rsk",
    "rku",
    "tilt_deg",
    "valid_columns",
    "crop_x0",
    "crop_y0",
    "crop_x1",
    "crop_y1",
    "h1_tip_breakage",
    "h2_incomplete",
    "h3_oblique",
    "status",
    "error",
];

/// A table shaped like `cutface score` output (µm per px = 1.5), with normal Ra_c values.
fn scores(tools: &[Tool], seed: u64) -> Table {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut t = Table::new(SCORE_COLUMNS.iter().copied());
    for tool in tools {
        let d = Normal::new(tool.mean_um, tool.sd_um).unwrap();
        for i in 0..tool.n {
            let failed = i >= tool.n - tool.failed;
            let ra: f64 = d.sample(&mut rng).max(0.2);
            let ok = |s: String| if failed { String::new() } else { s };
            let flag = |k: usize| ok(if i < tool.flags[k] { "true" } else { "false" }.into());
            t.rows.push(vec![
                format!("{}_{i:02}", tool.name),
                "image".into(),
                format!("img/{}_{i:02}.png", tool.name),
                tool.name.into(),
                if i % 2 == 0 { "30" } else { "45" }.into(),
                ok(format!("{:.5}", ra / 1.5)),
                ok(format!("{ra:.5}")),
                ok(format!("{:.5}", ra * 0.97)),
                ok(format!("{:.5}", ra * 1.2)),
                ok(format!("{:.5}", ra * 4.0)),
                ok(format!("{:.5}", ra * 5.0)),
                ok(format!("{:.4}", rng.gen_range(-0.5..0.5))),
                ok(format!("{:.4}", rng.gen_range(2.5..3.5))),
                ok(format!("{:.3}", rng.gen_range(-3.0..3.0))),
                ok("780".into()),
                "10".into(),
                "0".into(),
                "790".into(),
                "600".into(),
                flag(0),
                flag(1),
                flag(2),
                if failed { "failed" } else { "ok" }.into(),
                if failed { "no stalk found" } else { "" }.into(),
            ]);
        }
    }
    t
}

fn study_tools() -> Vec<Tool> {
    vec![
        Tool {
            name: "conventional",
            n: 32,
            mean_um: 6.03,
            sd_um: 1.3,
            flags: [12, 2, 3],
            failed: 2,
        },
        Tool {
            name: "modular",
            n: 31,
            mean_um: 2.78,
            sd_um: 0.6,
            flags: [3, 1, 4],
            failed: 1,
        },
    ]
}

fn write(dir: &Path, name: &str, t: &Table) {
    t.write_csv(&dir.join(name)).unwrap();
}

fn stdout(o: &std::process::Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned()
}

fn stderr(o: &std::process::Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// No NaN or infinity is ever written as a result.
#[track_caller]
fn no_nan(what: &str, s: &str) {
    let l = s.to_ascii_lowercase();
    for bad in ["nan", "inf"] {
        // "info" / "inference" are not in our vocabulary; any "nan"/"inf" token is a bug.
        assert!(
            !l.split(|c: char| !c.is_ascii_alphanumeric())
                .any(|w| w == bad || w == "-inf"),
            "{what} contains {bad}:\n{s}"
        );
    }
}

fn ok_values(t: &Table, tool: &str, col: &str) -> Vec<f64> {
    let (ti, ci, si) = (
        t.col("tool").unwrap(),
        t.col(col).unwrap(),
        t.col("status").unwrap(),
    );
    t.rows
        .iter()
        .filter(|r| r[ti] == tool && r[si] == "ok")
        .map(|r| r[ci].parse().unwrap())
        .collect()
}

/// The "done when": 30 + 30 scored sections give the study-style comparison with all
/// tests, the outputs, and both plots.
#[test]
fn study_style_comparison_with_every_output() {
    let d = tempfile::tempdir().unwrap();
    let table = scores(&study_tools(), 11);
    write(d.path(), "scores.csv", &table);
    let o = run_in(
        d.path(),
        &[
            "compare",
            "scores.csv",
            "--by",
            "tool",
            "--reference",
            "conventional",
            "--plot",
            "ra.png",
            "--plot",
            "ra.svg",
            "--rates-plot",
            "rates.png",
            "--rates-plot",
            "rates.svg",
            "--out",
            "stats.csv",
            "--json",
            "stats.json",
        ],
    );
    assert!(o.status.success(), "{}", text(&o));
    let out = stdout(&o);
    for want in [
        "Ra_c [ra_c_um, µm]",
        "modular vs conventional (reference)",
        "improvement",
        "Welch's t",
        "Mann–Whitney U",
        "Hedges' g",
        "Brown–Forsythe",
        "Shapiro–Wilk",
        "BCa bootstrap",
        "H1 tip breakage",
        "Wilson",
        "Fisher",
        "3 row(s) with status = failed",
    ] {
        assert!(out.contains(want), "missing `{want}`:\n{out}");
    }
    no_nan("stdout", &out);
    // The failed rows are out: 30 + 30 values.
    assert!(
        out.contains("conventional   30") && out.contains("modular        30"),
        "{out}"
    );

    // CSV: readable back, and its Welch p is scipy-equivalent Welch on the same values.
    let csv = Table::read_csv(&d.path().join("stats.csv")).unwrap();
    no_nan("stats.csv", &String::from_utf8(csv.to_csv_bytes()).unwrap());
    let kind = csv.col("kind").unwrap();
    let cmp = csv.rows.iter().find(|r| r[kind] == "comparison").unwrap();
    let get = |r: &Vec<String>, c: &str| r[csv.col(c).unwrap()].parse::<f64>().unwrap();
    let a = ok_values(&table, "modular", "ra_c_um");
    let b = ok_values(&table, "conventional", "ra_c_um");
    let w = welch_t(&a, &b).unwrap();
    assert_eq!(get(cmp, "welch_t"), w.t);
    assert_eq!(get(cmp, "welch_p"), w.p);
    assert_eq!(get(cmp, "mwu_u"), mann_whitney(&a, &b).unwrap().u);
    let imp = get(cmp, "improvement_pct");
    let ma = a.iter().sum::<f64>() / a.len() as f64;
    let mb = b.iter().sum::<f64>() / b.len() as f64;
    assert!((imp - (mb - ma) / mb * 100.0).abs() < 1e-9);
    assert!(get(cmp, "diff_ci_low") < get(cmp, "diff_mean"));
    assert!(get(cmp, "diff_mean") < get(cmp, "diff_ci_high"));
    let rates: Vec<_> = csv.rows.iter().filter(|r| r[kind] == "rate").collect();
    assert_eq!(rates.len(), 6);
    let h1_conv = rates
        .iter()
        .find(|r| {
            r[csv.col("mode").unwrap()].starts_with("H1")
                && r[csv.col("group").unwrap()] == "conventional"
        })
        .unwrap();
    // 12 of the 30 scored sections (2 failed rows carry no label).
    assert_eq!(get(h1_conv, "count"), 12.0);
    assert_eq!(get(h1_conv, "n"), 30.0);
    assert_eq!(get(h1_conv, "rate_pct"), 40.0);

    // JSON: the same figures, no NaN.
    let js = std::fs::read_to_string(d.path().join("stats.json")).unwrap();
    no_nan("stats.json", &js);
    let j: serde_json::Value = serde_json::from_str(&js).unwrap();
    // (serde_json's default float parser may be off by one ulp)
    let jp = j["metrics"][0]["comparisons"][0]["welch"]["p"]
        .as_f64()
        .unwrap();
    assert!((jp / w.p - 1.0).abs() < 1e-14, "{jp} vs {}", w.p);
    assert_eq!(j["reference"], "conventional");
    assert!(j["methods"]["bootstrap"].as_str().unwrap().contains("BCa"));

    // Plots: PNGs decode at the figure size with drawing on them; SVGs have text.
    for p in ["ra.png", "rates.png"] {
        let img = image::open(d.path().join(p)).unwrap().to_rgb8();
        assert_eq!(img.dimensions(), cutface::plot::FIGURE_SIZE);
        let ink = img.pixels().filter(|p| p.0 != [255, 255, 255]).count();
        assert!(ink > 20_000, "{p}: only {ink} non-white pixels");
    }
    let svg = std::fs::read_to_string(d.path().join("ra.svg")).unwrap();
    assert!(svg.contains("<svg") && svg.contains("conventional") && svg.contains("Ra_c"));
    let svg = std::fs::read_to_string(d.path().join("rates.svg")).unwrap();
    assert!(svg.contains("H2 incomplete cut") && svg.contains("12/30"));
    if let Ok(keep) = std::env::var("CUTFACE_KEEP_PLOTS") {
        for p in ["ra.png", "rates.png"] {
            std::fs::copy(
                d.path().join(p),
                Path::new(&keep).join(format!("stats_{p}")),
            )
            .unwrap();
        }
    }
}

#[test]
fn same_inputs_and_seed_give_identical_outputs() {
    let d = tempfile::tempdir().unwrap();
    write(d.path(), "s.csv", &scores(&study_tools(), 3));
    let run = |out: &str, seed: &str| {
        let o = run_in(
            d.path(),
            // Reruns into a.json: replacing it is asked for.
            &[
                "compare", "s.csv", "--json", out, "--seed", seed, "-q", "--force",
            ],
        );
        assert!(o.status.success(), "{}", text(&o));
        assert!(o.stdout.is_empty());
        std::fs::read(d.path().join(out)).unwrap()
    };
    assert_eq!(run("a.json", "5"), run("b.json", "5"));
    assert_ne!(run("a.json", "5"), run("c.json", "6"));
    // Comparisons run in parallel, each on its own random stream: one thread, same bytes.
    let mut tools = study_tools();
    tools.push(Tool {
        name: "third",
        n: 20,
        mean_um: 4.0,
        sd_um: 1.0,
        flags: [1, 1, 1],
        failed: 0,
    });
    write(d.path(), "s3.csv", &scores(&tools, 3));
    let threads = |n: &str, out: &str| {
        let o = std::process::Command::new(crate::util::bin())
            .args([
                "compare",
                "s3.csv",
                "--all-pairs",
                "--metric",
                "ra_c_um",
                "--metric",
                "rq_um",
            ])
            .args(["-q", "--json", out])
            .env("RAYON_NUM_THREADS", n)
            .current_dir(d.path())
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", text(&o));
        std::fs::read(d.path().join(out)).unwrap()
    };
    assert_eq!(threads("1", "t1.json"), threads("4", "t4.json"));
}

#[test]
fn uncalibrated_tables_default_to_pixels() {
    let d = tempfile::tempdir().unwrap();
    let mut t = scores(&study_tools(), 4);
    let um = t.col("ra_c_um").unwrap();
    for r in &mut t.rows {
        r[um].clear();
    }
    write(d.path(), "s.csv", &t);
    let o = run_in(d.path(), &["compare", "s.csv"]);
    assert!(o.status.success(), "{}", text(&o));
    assert!(stdout(&o).contains("Ra_c [ra_c_px, px]"), "{}", stdout(&o));
    // No --reference: the first group is the reference, and the text says so.
    assert!(stdout(&o).contains("reference: first group"));
}

#[test]
fn several_metrics_pairs_and_by_columns() {
    let d = tempfile::tempdir().unwrap();
    let mut tools = study_tools();
    tools.push(Tool {
        name: "serrated",
        n: 30,
        mean_um: 4.0,
        sd_um: 0.9,
        flags: [5, 0, 2],
        failed: 0,
    });
    write(d.path(), "s.csv", &scores(&tools, 5));
    let o = run_in(
        d.path(),
        &[
            "compare",
            "s.csv",
            "--all-pairs",
            "--metric",
            "ra_c_um",
            "--metric",
            "rq_um",
            "--plot",
            "box.png",
            "--out",
            "o.csv",
        ],
    );
    assert!(o.status.success(), "{}", text(&o));
    let out = stdout(&o);
    // 3 pairs × 2 metrics = 6 tests per family.
    assert!(out.contains("Holm over 6"), "{out}");
    assert!(out.contains("serrated vs conventional") && out.contains("serrated vs modular"));
    assert!(d.path().join("box_ra_c_um.png").exists() && d.path().join("box_rq_um.png").exists());
    let csv = Table::read_csv(&d.path().join("o.csv")).unwrap();
    let kind = csv.col("kind").unwrap();
    assert_eq!(
        csv.rows.iter().filter(|r| r[kind] == "comparison").count(),
        6
    );

    // Two grouping columns: labels joined with '/'.
    let o = run_in(
        d.path(),
        &[
            "compare",
            "s.csv",
            "--by",
            "tool",
            "--by",
            "blade_angle_deg",
            "--reference",
            "modular/30",
        ],
    );
    assert!(o.status.success(), "{}", text(&o));
    assert!(
        stdout(&o).contains("conventional/45 vs modular/30"),
        "{}",
        stdout(&o)
    );
}

#[test]
fn forces_tables_compare_any_numeric_column() {
    let d = tempfile::tempdir().unwrap();
    let mut t = Table::new(["tool", "cut_index", "peak_radial_n", "energy_j"]);
    let mut rng = ChaCha8Rng::seed_from_u64(9);
    for (tool, f) in [("conventional", 14.0), ("modular", 11.0)] {
        for i in 0..12 {
            t.rows.push(vec![
                tool.into(),
                i.to_string(),
                format!("{:.4}", f + rng.gen_range(-2.0..2.0)),
                format!("{:.5}", 0.1 + rng.gen_range(0.0..0.02)),
            ]);
        }
    }
    write(d.path(), "forces.csv", &t);
    let o = run_in(
        d.path(),
        &["compare", "forces.csv", "--metric", "peak_radial_n"],
    );
    assert!(o.status.success(), "{}", text(&o));
    let out = stdout(&o);
    assert!(out.contains("peak radial [peak_radial_n, N]"), "{out}");
    assert!(!out.contains("Failure modes"));
    // A rates plot needs failure columns.
    let o = run_in(
        d.path(),
        &[
            "compare",
            "forces.csv",
            "--metric",
            "energy_j",
            "--rates-plot",
            "r.png",
        ],
    );
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(stderr(&o).contains("failure-mode"), "{}", text(&o));
}

/// Human labels override the automatic call for the rates, and agreement is reported.
#[test]
fn human_labels_override_and_agreement_is_reported() {
    let d = tempfile::tempdir().unwrap();
    let mut t = scores(&study_tools(), 6);
    let h = t.add_column("h1", "");
    let auto = t.col("h1_tip_breakage").unwrap();
    let tool = t.col("tool").unwrap();
    // conventional: rows 0..12 are auto-true. A human labels rows 0..20: agrees except rows
    // 10, 11 (human says no) and 15 (human says yes).
    let mut conv = 0;
    for r in &mut t.rows {
        if r[tool] != "conventional" {
            continue;
        }
        if conv < 20 {
            let yes = (conv < 12 && conv != 10 && conv != 11) || conv == 15;
            r[h] = if yes { "1" } else { "0" }.into();
        }
        conv += 1;
    }
    write(d.path(), "s.csv", &t);
    let report = compare(
        &Table::read_csv(&d.path().join("s.csv")).unwrap(),
        &CompareConfig::default(),
    )
    .unwrap();
    let h1 = &report.failure.as_ref().unwrap().modes[0];
    assert_eq!(h1.source, "automatic, human overrides");
    let conv_rate = &h1.rates[0];
    // Automatic 12 of 30; the human removes 2 and adds 1 → 11.
    assert_eq!(
        (conv_rate.count, conv_rate.n, conv_rate.human_labels),
        (11, 30, 20)
    );
    let a = h1.agreement.unwrap();
    assert_eq!(
        (a.both_yes, a.auto_only, a.human_only, a.both_no),
        (10, 2, 1, 7)
    );
    // κ by hand: po = 17/20, pe = (12·11 + 8·9)/400 = 0.51, κ = (0.85 − 0.51)/0.49.
    assert!((a.kappa.unwrap() - 0.34 / 0.49).abs() < 1e-12);
    let _ = auto;
    let o = run_in(d.path(), &["compare", "s.csv"]);
    assert!(
        stdout(&o).contains("Agreement of automatic and human labels"),
        "{}",
        text(&o)
    );
}

/// Bad input: one clear line naming the column or group, exit status 2, nothing written.
#[test]
fn bad_input_names_the_column_or_group() {
    let d = tempfile::tempdir().unwrap();
    let good = scores(&study_tools(), 7);
    write(d.path(), "s.csv", &good);

    let mut text_cell = good.clone();
    let c = text_cell.col("ra_c_um").unwrap();
    text_cell.rows[4][c] = "rough".into();
    write(d.path(), "text.csv", &text_cell);

    let mut one = good.clone();
    let tool = one.col("tool").unwrap();
    one.rows[0][tool] = "lonely".into();
    write(d.path(), "one.csv", &one);

    let mut flat = good.clone();
    let c = flat.col("ra_c_um").unwrap();
    for r in &mut flat.rows {
        if !r[c].is_empty() {
            r[c] = "2.5".into();
        }
    }
    write(d.path(), "flat.csv", &flat);

    let mut bad_flag = good.clone();
    let c = bad_flag.col("h2_incomplete").unwrap();
    bad_flag.rows[3][c] = "maybe".into();
    write(d.path(), "flag.csv", &bad_flag);

    let cases: &[(&[&str], &[&str])] = &[
        (
            &["compare", "s.csv", "--metric", "ra_x_um"],
            &["ra_x_um", "missing"],
        ),
        (
            &["compare", "s.csv", "--by", "blade"],
            &["blade", "missing"],
        ),
        (&["compare", "text.csv"], &["ra_c_um", "line 6", "rough"]),
        (
            &["compare", "one.csv"],
            &["ra_c_um", "lonely", "at least 2"],
        ),
        (
            &["compare", "flat.csv"],
            &["ra_c_um", "all 60 values are equal"],
        ),
        (
            &["compare", "s.csv", "--reference", "laser"],
            &["laser", "tool", "conventional, modular"],
        ),
        (
            &["compare", "flag.csv"],
            &["h2_incomplete", "line 5", "maybe"],
        ),
        (
            &["compare", "s.csv", "--metric", "tool"],
            &["tool", "not a number"],
        ),
        (
            &["compare", "s.csv", "--plot", "ra.gif"],
            &["ra.gif", ".png or .svg"],
        ),
        (&["compare", "s.csv", "--resamples", "10"], &["resamples"]),
        (&["compare", "nope.csv"], &["nope.csv"]),
    ];
    for (args, wants) in cases {
        let o = run_in(d.path(), args);
        assert_eq!(o.status.code(), Some(2), "{args:?}\n{}", text(&o));
        let err = stderr(&o);
        assert_eq!(err.trim().lines().count(), 1, "{args:?}: one line\n{err}");
        for w in *wants {
            assert!(err.contains(w), "{args:?}: `{w}` not in\n{err}");
        }
        assert!(o.stdout.is_empty(), "{args:?}");
    }
    let o = run_in(
        d.path(),
        &["compare", "s.csv", "--reference", "modular", "--all-pairs"],
    );
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(!d.path().join("ra.gif").exists());
}

/// A group whose values are all equal is a valid comparison (one test vector of the issue):
/// the statistics that are undefined say so in words, never as NaN.
#[test]
fn zero_variance_group_prints_words_not_nan() {
    let d = tempfile::tempdir().unwrap();
    let mut t = Table::new(["tool", "ra_c_um", "h1_tip_breakage"]);
    for v in [2.5; 6] {
        t.rows.push(vec!["a".into(), v.to_string(), "false".into()]);
    }
    for v in [1.9, 2.7, 3.4, 2.2, 3.0, 2.8, 3.6] {
        t.rows.push(vec!["b".into(), v.to_string(), "false".into()]);
    }
    write(d.path(), "z.csv", &t);
    let o = run_in(
        d.path(),
        &[
            "compare",
            "z.csv",
            "--reference",
            "b",
            "--out",
            "z_out.csv",
            "--json",
            "z.json",
            "--rates-plot",
            "r.png",
        ],
    );
    assert!(o.status.success(), "{}", text(&o));
    let out = stdout(&o);
    no_nan("stdout", &out);
    assert!(out.contains("n/a (all values equal)"), "{out}");
    assert!(out.contains("kappa") || !out.contains("Agreement"));
    for f in ["z_out.csv", "z.json"] {
        no_nan(f, &std::fs::read_to_string(d.path().join(f)).unwrap());
    }
    let j: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(d.path().join("z.json")).unwrap()).unwrap();
    let g = &j["metrics"][0]["groups"][0];
    assert_eq!(g["group"], "a");
    assert!(g["shapiro"]["unavailable"]
        .as_str()
        .unwrap()
        .contains("equal"));
    // No failures anywhere: rates of 0 with a defined Wilson interval, change undefined.
    let c = &j["failure"]["modes"][0]["comparisons"][0];
    assert!(c["change_pct"].is_null());
    assert_eq!(c["fisher"]["p"].as_f64(), Some(1.0));
}
