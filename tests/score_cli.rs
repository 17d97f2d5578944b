//! `cutface score` and `cutface synth` as a user runs them: the real binary on temp folders.

use crate::util::{fixtures, run_in, text};
use cutface::table::Table;
use std::path::Path;

fn read(p: &Path) -> Table {
    Table::read_csv(p).unwrap_or_else(|e| panic!("{e}"))
}

fn num(t: &Table, row: usize, col: &str) -> f64 {
    t.get(row, col)
        .unwrap_or_else(|| panic!("no column {col}"))
        .parse()
        .unwrap_or_else(|_| panic!("{col} row {row}"))
}

/// The "done when": 30 + 30 generated sections of two groups (Ra_c means 6.03 px and
/// 2.78 px), dark and light plates, automatic cropping: each section within 5 % of its true
/// Ra_c and each group's mean within 2 %.
#[test]
fn two_groups_of_thirty_reproduce_the_truth() {
    let d = tempfile::tempdir().unwrap();
    for (g, ra, sd, seed) in [
        ("conventional", "6.03", "1.2", "101"),
        ("modular", "2.78", "0.5", "102"),
    ] {
        let o = run_in(
            d.path(),
            &[
                "synth",
                "--out",
                g,
                "--n",
                "30",
                "--ra-px",
                ra,
                "--ra-sd-px",
                sd,
                "--seed",
                seed,
                "--plate",
                "mixed",
                "--group",
                g,
            ],
        );
        assert!(o.status.success(), "{}", text(&o));
    }
    // One manifest for both folders (paths relative to it).
    let mut m = Table::new(["path", "tool", "true_ra_c_px"]);
    for g in ["conventional", "modular"] {
        let t = read(&d.path().join(g).join("manifest.csv"));
        for i in 0..t.rows.len() {
            m.rows.push(vec![
                format!("{g}/{}", t.get(i, "path").unwrap()),
                g.into(),
                t.get(i, "true_ra_c_px").unwrap().into(),
            ]);
        }
    }
    m.write_csv(&d.path().join("samples.csv")).unwrap();
    let o = run_in(
        d.path(),
        &[
            "score",
            "conventional",
            "modular",
            "--manifest",
            "samples.csv",
            "--um-per-px",
            "5",
            "--out",
            "scores.csv",
            "--quiet",
        ],
    );
    assert!(o.status.success(), "{}", text(&o));
    let s = read(&d.path().join("scores.csv"));
    assert_eq!(s.rows.len(), 60);
    for g in ["conventional", "modular"] {
        let (mut sum_m, mut sum_t, mut n) = (0.0, 0.0, 0.0);
        for i in (0..60).filter(|&i| s.get(i, "tool") == Some(g)) {
            assert_eq!(s.get(i, "status"), Some("ok"), "{:?}", s.rows[i]);
            let (m, t) = (num(&s, i, "ra_c_px"), num(&s, i, "true_ra_c_px"));
            assert!(
                (m - t).abs() <= 0.05 * t,
                "{g} {}: {m:.3} vs true {t:.3}",
                s.get(i, "sample").unwrap()
            );
            assert!((num(&s, i, "ra_c_um") - 5.0 * m).abs() < 1e-9);
            sum_m += m;
            sum_t += t;
            n += 1.0;
        }
        assert_eq!(n, 30.0);
        let (mm, mt) = (sum_m / n, sum_t / n);
        assert!(
            (mm - mt).abs() <= 0.02 * mt,
            "{g}: mean {mm:.3} vs true mean {mt:.3}"
        );
    }
}

#[test]
fn bad_files_get_failed_rows_and_the_batch_goes_on() {
    let d = tempfile::tempdir().unwrap();
    let p = d.path();
    let o = run_in(
        p,
        &[
            "synth", "--out", "in", "--n", "2", "--width", "800", "--height", "600",
        ],
    );
    assert!(o.status.success(), "{}", text(&o));
    let good = std::fs::read(p.join("in/s001.png")).unwrap();
    std::fs::write(p.join("in/empty.png"), b"").unwrap();
    std::fs::write(p.join("in/truncated.png"), &good[..good.len() / 3]).unwrap();
    std::fs::write(p.join("in/notes.jpg"), b"this is not an image at all").unwrap();
    let mut corrupt = good.clone();
    for b in corrupt.iter_mut().skip(200).step_by(7) {
        *b ^= 0x5a;
    }
    std::fs::write(p.join("in/corrupt.png"), &corrupt).unwrap();
    // An image with no stalk: only a plate, dust and a scale bar.
    let mut plate = image::RgbImage::from_pixel(640, 480, image::Rgb([25, 25, 28]));
    for x in 400..600 {
        for y in 440..448 {
            plate.put_pixel(x, y, image::Rgb([240, 240, 240]));
        }
    }
    plate.put_pixel(100, 100, image::Rgb([200, 190, 170]));
    plate.save(p.join("in/plate_only.png")).unwrap();
    image::RgbImage::from_pixel(20, 20, image::Rgb([9, 9, 9]))
        .save(p.join("in/tiny.png"))
        .unwrap();

    let o = run_in(
        p,
        &[
            "score",
            "in",
            "--out",
            "scores.csv",
            "--json",
            "scores.json",
            "--um-per-px",
            "5",
        ],
    );
    assert_eq!(o.status.code(), Some(1), "{}", text(&o));
    let s = read(&p.join("scores.csv"));
    assert_eq!(s.rows.len(), 8, "every file has a row");
    let row = |name: &str| {
        (0..s.rows.len())
            .find(|&i| s.get(i, "path").unwrap().ends_with(name))
            .unwrap()
    };
    for (name, needle) in [
        ("empty.png", "empty file"),
        ("truncated.png", "cannot decode"),
        ("notes.jpg", "not an image"),
        ("corrupt.png", "cannot decode"),
        ("plate_only.png", "no stalk"),
        ("tiny.png", "too small"),
    ] {
        let i = row(name);
        assert_eq!(s.get(i, "status"), Some("failed"), "{name}");
        let e = s.get(i, "error").unwrap();
        assert!(
            e.contains(needle) && e.contains(name) && !e.contains('\n'),
            "{name}: {e}"
        );
        assert_eq!(s.get(i, "ra_c_px"), Some(""), "no figures on a failed row");
    }
    for name in ["s001.png", "s002.png"] {
        assert_eq!(s.get(row(name), "status"), Some("ok"), "{name}");
    }
    // The JSON has the same rows, failed figures as null.
    let j: serde_json::Value =
        serde_json::from_slice(&std::fs::read(p.join("scores.json")).unwrap()).unwrap();
    assert_eq!(j.as_array().unwrap().len(), 8);
    // stderr names each failure once.
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("6 failed") && err.contains("empty.png"),
        "{err}"
    );
    // --allow-failures → 0; --max-pixels refuses big images before decoding.
    let o = run_in(
        p,
        &[
            "score",
            "in",
            "--out",
            "s2.csv",
            "--allow-failures",
            "--quiet",
            "--max-pixels",
            "100000",
        ],
    );
    assert_eq!(o.status.code(), Some(0), "{}", text(&o));
    let s2 = read(&p.join("s2.csv"));
    let i = (0..s2.rows.len())
        .find(|&i| s2.get(i, "path").unwrap().ends_with("s001.png"))
        .unwrap();
    assert!(
        s2.get(i, "error").unwrap().contains("above the limit"),
        "{:?}",
        s2.rows[i]
    );
}

#[test]
fn usage_errors_exit_2_and_write_nothing() {
    let d = tempfile::tempdir().unwrap();
    for args in [
        vec!["score"],
        vec!["score", "x.png", "--crop", "1,2,3"],
        vec!["score", "x.png", "--channel", "infrared"],
        vec!["score", "x.png", "--um-per-px", "-3"],
        vec!["score", "x.png", "--threads", "0"],
        vec!["score", "x.png", "--manifest", "missing.csv"],
        vec!["score", "--sigma", "abc", "x.png"],
    ] {
        let o = run_in(d.path(), &args);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {}", text(&o));
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(err.contains("error"), "{args:?}: {err}");
    }
    assert_eq!(std::fs::read_dir(d.path()).unwrap().count(), 0);
}

#[test]
fn same_bytes_with_one_and_two_threads() {
    let d = tempfile::tempdir().unwrap();
    let p = d.path();
    let o = run_in(
        p,
        &[
            "synth", "--out", "in", "--n", "6", "--plate", "mixed", "--width", "900", "--height",
            "700", "--seed", "9",
        ],
    );
    assert!(o.status.success(), "{}", text(&o));
    for t in ["1", "2"] {
        let o = run_in(
            p,
            &[
                "score",
                "in",
                "--threads",
                t,
                "--out",
                &format!("t{t}.csv"),
                "--json",
                &format!("t{t}.json"),
                "--quiet",
            ],
        );
        assert!(o.status.success(), "{}", text(&o));
    }
    assert_eq!(
        std::fs::read(p.join("t1.csv")).unwrap(),
        std::fs::read(p.join("t2.csv")).unwrap()
    );
    assert_eq!(
        std::fs::read(p.join("t1.json")).unwrap(),
        std::fs::read(p.join("t2.json")).unwrap()
    );
    // synth is deterministic too.
    let o = run_in(
        p,
        &[
            "synth", "--out", "again", "--n", "6", "--plate", "mixed", "--width", "900",
            "--height", "700", "--seed", "9",
        ],
    );
    assert!(o.status.success());
    for f in ["s001.png", "s006.png", "s003.json", "manifest.csv"] {
        assert_eq!(
            std::fs::read(p.join("in").join(f)).unwrap(),
            std::fs::read(p.join("again").join(f)).unwrap(),
            "{f}"
        );
    }
}

#[test]
fn manifest_columns_calibration_and_crop_per_row() {
    let d = tempfile::tempdir().unwrap();
    let p = d.path();
    let o = run_in(
        p,
        &[
            "synth", "--out", "data/img", "--n", "3", "--width", "900", "--height", "700",
            "--format", "tif",
        ],
    );
    assert!(o.status.success(), "{}", text(&o));
    // Manifest in data/, paths relative to it; row 2 has its own calibration, row 3 a crop box.
    std::fs::write(
        p.join("data/runs.csv"),
        "path,tool,blade_angle_deg,um_per_px,crop_x0,crop_y0,crop_x1,crop_y1,operator\n\
         img/s001.tif,modular,30,,,,,,ann\n\
         img/s002.tif,modular,30,4.5,,,,,bo\n\
         img/s003.tif,conventional,,,300,100,600,400,cy\n",
    )
    .unwrap();
    let o = run_in(
        p,
        &[
            "score",
            "--manifest",
            "data/runs.csv",
            "--out",
            "s.csv",
            "--quiet",
        ],
    );
    assert!(o.status.success(), "{}", text(&o));
    let s = read(&p.join("s.csv"));
    assert_eq!(s.rows.len(), 3);
    // Carried columns, in manifest order, right after sample/source/path.
    assert_eq!(
        &s.columns[..6],
        &[
            "sample",
            "source",
            "path",
            "tool",
            "blade_angle_deg",
            "operator"
        ]
    );
    assert_eq!(s.get(0, "operator"), Some("ann"));
    assert_eq!(s.get(2, "tool"), Some("conventional"));
    // Calibration: TIFF tags (synth writes 5 µm/px), the manifest's own value on row 2.
    assert_eq!(s.get(0, "calibration"), Some("tiff"));
    assert!((num(&s, 0, "um_per_px") - 5.0).abs() < 1e-6);
    assert_eq!(s.get(1, "calibration"), Some("manifest"));
    assert_eq!(num(&s, 1, "um_per_px"), 4.5);
    assert!((num(&s, 1, "ra_c_um") - 4.5 * num(&s, 1, "ra_c_px")).abs() < 1e-9);
    // Explicit crop on row 3.
    assert_eq!(
        [
            num(&s, 2, "crop_x0"),
            num(&s, 2, "crop_y0"),
            num(&s, 2, "crop_x1"),
            num(&s, 2, "crop_y1")
        ],
        [300.0, 100.0, 600.0, 400.0]
    );
    // Without a calibration the µm columns are empty, never guessed.
    let o = run_in(
        p,
        &[
            "synth", "--out", "png", "--n", "1", "--width", "900", "--height", "700",
        ],
    );
    assert!(o.status.success());
    let o = run_in(p, &["score", "png", "--out", "nocal.csv", "--quiet"]);
    assert!(o.status.success(), "{}", text(&o));
    let s = read(&p.join("nocal.csv"));
    assert_eq!(s.get(0, "calibration"), Some("none"));
    for c in [
        "ra_c_um",
        "ra_um",
        "rq_um",
        "rz_um",
        "rt_um",
        "um_per_px",
        "h1_tip_breakage",
        "h2_incomplete",
    ] {
        assert_eq!(s.get(0, c), Some(""), "{c}");
    }
    assert!(num(&s, 0, "ra_c_px") > 0.0);
    assert!(matches!(
        s.get(0, "h3_oblique"),
        Some("false") | Some("true")
    ));
}

#[test]
fn overlays_are_written_for_every_image() {
    let d = tempfile::tempdir().unwrap();
    let p = d.path();
    let o = run_in(
        p,
        &[
            "synth", "--out", "in/sub", "--n", "2", "--width", "800", "--height", "600",
        ],
    );
    assert!(o.status.success());
    std::fs::write(p.join("in/bad.png"), b"").unwrap();
    let o = run_in(
        p,
        &[
            "score",
            "in",
            "--overlays",
            "qc",
            "--out",
            "s.csv",
            "--quiet",
        ],
    );
    assert_eq!(o.status.code(), Some(1));
    for name in ["sub__s001.png", "sub__s002.png"] {
        let img = image::open(p.join("qc").join(name)).unwrap();
        assert_eq!((img.width(), img.height()), (800, 600));
    }
    // Sample names are the path below the folder, without extension.
    let s = read(&p.join("s.csv"));
    assert_eq!(s.get(1, "sample"), Some("sub/s001"));
    // No temp files left anywhere.
    for dir in [p.join("qc"), p.to_path_buf()] {
        for e in std::fs::read_dir(dir).unwrap() {
            assert!(!e.unwrap().file_name().to_string_lossy().ends_with(".tmp"));
        }
    }
}

#[test]
fn shipped_fixture_sections_score_within_tolerance() {
    // Golden check on the curated fixtures (fixtures/sections): every section within 5 % of the
    // truth written by `cutface synth` into the manifest, and every figure within 1e-6 of the
    // stored scores (regenerate with CUTFACE_REGEN=1 and review the diff).
    let d = tempfile::tempdir().unwrap();
    let man = fixtures().join("sections/manifest.csv");
    let out = d.path().join("scores.csv");
    let o = run_in(
        d.path(),
        &[
            "score",
            "--manifest",
            man.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--quiet",
        ],
    );
    assert!(o.status.success(), "{}", text(&o));
    let s = read(&out);
    let n = Table::read_csv(&man).unwrap().rows.len();
    assert_eq!(s.rows.len(), n);
    for i in 0..n {
        let (m, t) = (num(&s, i, "ra_c_px"), num(&s, i, "true_ra_c_px"));
        assert!(
            (m - t).abs() <= 0.05 * t,
            "{}: {m} vs {t}",
            s.get(i, "sample").unwrap()
        );
    }
    let golden = fixtures().join("sections/golden_scores.csv");
    // Paths differ between machines; compare everything else.
    let strip = |t: &Table| -> Table {
        let mut t = t.clone();
        let c = t.col("path").unwrap();
        for r in &mut t.rows {
            r[c] = Path::new(&r[c])
                .file_name()
                .unwrap()
                .to_string_lossy()
                .into_owned();
        }
        t
    };
    let got = strip(&s);
    if std::env::var_os("CUTFACE_REGEN").is_some() {
        got.write_csv(&golden).unwrap();
    }
    let want = read(&golden);
    assert_eq!(got.columns, want.columns);
    for (r, (a, b)) in got.rows.iter().zip(&want.rows).enumerate() {
        for (c, (x, y)) in a.iter().zip(b).enumerate() {
            match (x.parse::<f64>(), y.parse::<f64>()) {
                (Ok(x), Ok(y)) => assert!(
                    (x - y).abs() <= 1e-6 * y.abs().max(1.0),
                    "row {r} {}: {x} vs {y}",
                    got.columns[c]
                ),
                _ => assert_eq!(x, y, "row {r} {}", got.columns[c]),
            }
        }
    }
}

/// The broadened generator through the CLI, and what a user gets back: a `qc` and a
/// `qc_contrast` on every row, the small images flagged, `--profiles` CSVs from which the
/// study's Ra_c (Eq. 7–8, recomputed here from the exported heights) gives the table's
/// `ra_c_px`, the same profile in the JSON with `--json-profiles`, and `compare` counting and
/// (with `--exclude-qc`) leaving out the flagged rows.
#[test]
fn broad_family_profiles_qc_columns_and_compare_exclude_qc() {
    let d = tempfile::tempdir().unwrap();
    let o = run_in(
        d.path(),
        &[
            "synth",
            "--out",
            "set",
            "--n",
            "20",
            "--seed",
            "31",
            "--family",
            "broad",
            "--width",
            "800",
            "--height",
            "600",
            "--um-per-px",
            "10",
            "--format",
            "jpg",
        ],
    );
    assert!(o.status.success(), "{}", text(&o));
    let m = read(&d.path().join("set/manifest.csv"));
    assert_eq!(m.rows.len(), 20);
    assert!(m.col("condition").is_some() && m.col("plate_de").is_some());
    let o = run_in(
        d.path(),
        &[
            "score",
            "--manifest",
            "set/manifest.csv",
            "--out",
            "scores.csv",
            "--json",
            "scores.json",
            "--json-profiles",
            "--profiles",
            "prof",
            "--overlays",
            "ov",
            "--allow-failures",
            "--quiet",
        ],
    );
    assert!(o.status.success(), "{}", text(&o));
    let t = read(&d.path().join("scores.csv"));
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(d.path().join("scores.json")).unwrap())
            .unwrap();
    let mut profiles = 0;
    for i in 0..t.rows.len() {
        let status = t.get(i, "status").unwrap();
        let qc = t.get(i, "qc").unwrap();
        if t.get(i, "condition").unwrap() == "small" {
            assert!(qc.contains("small image"), "row {i}: {qc}");
        }
        if status == "failed" {
            continue;
        }
        assert!(qc == "ok" || qc.starts_with("warn: "), "{qc}");
        assert!(num(&t, i, "qc_contrast") > 0.0);
        // Ra_c from the exported profile.
        let sample = t.get(i, "sample").unwrap();
        let p = read(&d.path().join("prof").join(format!("{sample}.csv")));
        let h: Vec<f64> = (0..p.rows.len())
            .filter(|&r| p.get(r, "valid").unwrap() == "true")
            .map(|r| num(&p, r, "height_px"))
            .collect();
        let a = h.iter().sum::<f64>() / h.len() as f64;
        let ra = h.iter().map(|v| (v - a).abs()).sum::<f64>() / h.len() as f64;
        let want = num(&t, i, "ra_c_px");
        assert!(
            (ra - want).abs() <= 1e-4 * want.max(1.0),
            "{sample}: {ra} vs {want}"
        );
        assert!((num(&p, 0, "mean_px") - a).abs() < 1e-3);
        assert_eq!(h.len() as f64, num(&t, i, "valid_columns"));
        // µm columns follow the calibration of the manifest (10 µm/px × the family's scale).
        let u = num(&t, i, "um_per_px");
        assert!((num(&p, 0, "height_um") - u * num(&p, 0, "height_px")).abs() < 1e-3 * u);
        let jp = &json[i]["profile"];
        assert_eq!(jp["height_px"].as_array().unwrap().len(), p.rows.len());
        profiles += 1;
        assert!(d.path().join("ov").join(format!("{sample}.png")).exists());
    }
    assert!(profiles >= 15, "{profiles}");
    let flagged = (0..t.rows.len())
        .filter(|&i| t.get(i, "qc").unwrap().starts_with("warn"))
        .count();
    assert!(flagged >= 2, "the small images at least");
    for (flag, note) in [
        (None, "included; --exclude-qc leaves them out"),
        (
            Some("--exclude-qc"),
            "left out of every metric (--exclude-qc)",
        ),
    ] {
        let mut args = vec![
            "compare",
            "scores.csv",
            "--by",
            "plate",
            "--resamples",
            "1000",
        ];
        args.extend(flag);
        let o = run_in(d.path(), &args);
        assert!(o.status.success(), "{}", text(&o));
        let out = String::from_utf8_lossy(&o.stdout);
        assert!(out.contains(&format!("{flagged} row(s) flagged")), "{out}");
        assert!(out.contains(note), "{out}");
    }
}
