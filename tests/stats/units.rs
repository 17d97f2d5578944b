//! Comparisons that cannot mislead (issue 14): the experimental unit (`--unit`), row filters
//! (`--where`), the notes that name flagged rows, and tables from several tools that fit
//! together (`synth` writes `tool`, `score` takes several manifests).

use crate::util::{run_in, text};
use cutface::stats::{compare, welch_t, CompareConfig};
use cutface::table::Table;
use std::path::Path;

/// One rendered face per cut seen at 4 azimuths (mirror pairs 0/180 and 90/270 give the same
/// value up to ±0.05): per cut `base(tool, i) ± 0.05`, so the four rows of a cut are one
/// sample, not four.
fn azimuth_table(with_azimuth: bool) -> Table {
    let mut cols = vec!["sample", "tool", "cut_index", "ra_c_um", "status"];
    if with_azimuth {
        cols.push("azimuth_deg");
    }
    let mut t = Table::new(cols);
    for (tool, centre) in [("conventional", 6.0), ("modular", 5.6)] {
        for i in 1..=6 {
            // Cut-to-cut spread ±0.6 µm (deterministic), far larger than the azimuth spread.
            let base = centre + 0.6 * ((i as f64) * 1.7).sin();
            for (k, az) in [0, 90, 180, 270].iter().enumerate() {
                let v = base + if k % 2 == 0 { 0.05 } else { -0.05 };
                let mut row = vec![
                    format!("{tool}_cut{i}_az{az}"),
                    tool.to_string(),
                    i.to_string(),
                    format!("{v}"),
                    "ok".to_string(),
                ];
                if with_azimuth {
                    row.push(az.to_string());
                }
                t.rows.push(row);
            }
        }
    }
    t
}

fn cut_means(t: &Table, tool: &str) -> Vec<f64> {
    // The reference: the mean of each cut's 4 rows, by hand from the table.
    (1..=6)
        .map(|i| {
            let v: Vec<f64> = t
                .rows
                .iter()
                .filter(|r| r[1] == tool && r[2] == i.to_string())
                .map(|r| r[3].parse::<f64>().unwrap())
                .collect();
            assert_eq!(v.len(), 4);
            v.iter().sum::<f64>() / 4.0
        })
        .collect()
}

#[test]
fn one_face_at_four_azimuths_is_one_unit() {
    let t = azimuth_table(true);
    let r = compare(&t, &CompareConfig::default()).unwrap();
    let u = r.units.as_ref().expect("unit detected");
    assert_eq!((u.column.as_str(), u.rows, u.units), ("cut_index", 48, 12));
    assert!(u.detected);
    let m = &r.metrics[0];
    assert_eq!(m.groups[0].summary.n, 6);
    assert_eq!(m.groups[1].summary.n, 6);
    // Welch on the per-cut means (computed by hand above) is what compare reports.
    let want = welch_t(&cut_means(&t, "modular"), &cut_means(&t, "conventional")).unwrap();
    let got = m.comparisons[0].welch.ok().unwrap();
    assert!((got.p - want.p).abs() < 1e-12, "{} vs {}", got.p, want.p);
    assert!(
        r.notes
            .iter()
            .any(|n| n.contains("one value per `cut_index`") && n.contains("48 rows → 12")),
        "{:?}",
        r.notes
    );
    // Counting the 48 rows as samples gives a far smaller p: the pseudo-replication.
    let rows = compare(
        &t,
        &CompareConfig {
            unit: Some("none".into()),
            ..CompareConfig::default()
        },
    )
    .unwrap();
    assert_eq!(rows.metrics[0].groups[0].summary.n, 24);
    assert!(rows.metrics[0].comparisons[0].welch.ok().unwrap().p < got.p);
}

#[test]
fn repeated_cut_index_without_azimuths_is_a_warning_naming_the_column() {
    let t = azimuth_table(false);
    let r = compare(&t, &CompareConfig::default()).unwrap();
    assert!(r.units.is_none());
    assert!(
        r.notes
            .iter()
            .any(|n| n.contains("share `cut_index`") && n.contains("--unit cut_index")),
        "{:?}",
        r.notes
    );
    // Given explicitly, it aggregates.
    let r = compare(
        &t,
        &CompareConfig {
            unit: Some("cut_index".into()),
            ..CompareConfig::default()
        },
    )
    .unwrap();
    assert_eq!(r.metrics[0].groups[0].summary.n, 6);
    assert!(!r.units.unwrap().detected);
}

/// 60 sections (30 per tool) with known true roughness, 9 of them oblique cuts (H3) whose
/// study-style Ra_c carries the tilt (×10); the tilt-removed Ra_c (`ra_c_line_um`) is the true
/// value for every row.
fn h3_table() -> (Table, f64) {
    let mut t = Table::new([
        "sample",
        "tool",
        "ra_c_um",
        "ra_c_line_um",
        "h3_oblique",
        "qc",
        "status",
    ]);
    let mut truth = [Vec::new(), Vec::new()];
    for (g, (tool, centre, sd)) in [("conventional", 6.03, 0.6), ("modular", 2.78, 0.3)]
        .into_iter()
        .enumerate()
    {
        for i in 0..30 {
            let v = centre + sd * ((i as f64) * 2.3 + g as f64).sin();
            truth[g].push(v);
            // 9 H3 rows, all in the modular group (every third of its first 27).
            let h3 = g == 1 && i % 3 == 0 && i < 27;
            let ra_c = if h3 { 10.0 * v } else { v };
            t.rows.push(vec![
                format!("{tool}_{i:02}"),
                tool.into(),
                format!("{ra_c}"),
                format!("{v}"),
                h3.to_string(),
                if h3 { "warn: tilt 12°" } else { "ok" }.into(),
                "ok".into(),
            ]);
        }
    }
    let mean = |v: &Vec<f64>| v.iter().sum::<f64>() / v.len() as f64;
    // The true change, modular vs conventional, from the planted values.
    let change = (mean(&truth[1]) - mean(&truth[0])) / mean(&truth[0]) * 100.0;
    (t, change)
}

#[test]
fn planted_h3_rows_are_named_and_the_advice_gives_the_tilt_removed_conclusion() {
    let (t, change) = h3_table();
    assert!((change + 53.9).abs() < 2.0, "{change}");
    let r = compare(&t, &CompareConfig::default()).unwrap();
    let c = &r.metrics[0].comparisons[0];
    // The default metric is swamped: far from the true change.
    assert!(
        (c.change_pct.unwrap() - change).abs() > 40.0,
        "{:?}",
        c.change_pct
    );
    let notes = r.notes.join("\n");
    assert!(
        notes.contains("modular_00 = ") && notes.contains("[H3 oblique, qc warn: tilt 12°]"),
        "{notes}"
    );
    assert!(
        notes.contains("9 row(s) are oblique cuts") && notes.contains("--metric ra_c_line_um"),
        "{notes}"
    );
    // Following the advice: the tilt-removed metric gives the true change and a clear test.
    let r = compare(
        &t,
        &CompareConfig {
            metrics: vec!["ra_c_line_um".into()],
            ..CompareConfig::default()
        },
    )
    .unwrap();
    let c = &r.metrics[0].comparisons[0];
    assert!((c.change_pct.unwrap() - change).abs() < 1e-9);
    assert!(c.welch.ok().unwrap().p < 1e-15);
    // Or leaving the H3 rows out (the other advice): 21 modular rows, close to the truth.
    let r = compare(
        &t,
        &CompareConfig {
            filters: vec!["h3_oblique == false".into()],
            ..CompareConfig::default()
        },
    )
    .unwrap();
    assert_eq!(r.metrics[0].groups[1].summary.n, 21);
    assert_eq!(r.filtered_out, vec![("h3_oblique == false".to_string(), 9)]);
    let c = &r.metrics[0].comparisons[0];
    assert!(
        (c.change_pct.unwrap() - change).abs() < 3.0,
        "{:?}",
        c.change_pct
    );
}

#[test]
fn cli_where_and_unit_flags() {
    let d = tempfile::tempdir().unwrap();
    let (t, _) = h3_table();
    t.write_csv(&d.path().join("s.csv")).unwrap();
    let o = run_in(d.path(), &["compare", "s.csv", "--where", "qc == ok"]);
    assert!(o.status.success(), "{}", text(&o));
    let s = String::from_utf8_lossy(&o.stdout);
    assert!(s.contains("--where `qc == ok`: 9 row(s) left out"), "{s}");
    // A filter on a column the table lacks: one line, exit 2, the columns listed.
    let o = run_in(d.path(), &["compare", "s.csv", "--where", "tilt == 0"]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    let e = String::from_utf8_lossy(&o.stderr);
    assert_eq!(e.trim().lines().count(), 1, "{e}");
    assert!(e.contains("`tilt`") && e.contains("h3_oblique"), "{e}");
    // A malformed filter is caught before reading the table.
    let o = run_in(d.path(), &["compare", "nope.csv", "--where", "qc ~ ok"]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(String::from_utf8_lossy(&o.stderr).contains("--where"));
    // --unit on the azimuth table.
    azimuth_table(true)
        .write_csv(&d.path().join("az.csv"))
        .unwrap();
    let o = run_in(d.path(), &["compare", "az.csv", "--unit", "none"]);
    assert!(o.status.success(), "{}", text(&o));
    assert!(!String::from_utf8_lossy(&o.stdout).contains("averaged"));
    let o = run_in(d.path(), &["compare", "az.csv"]);
    assert!(String::from_utf8_lossy(&o.stdout).contains("48 rows → 12"));
}

fn synth_folder(dir: &Path, name: &str, group: &str, seed: &str) {
    let o = run_in(
        dir,
        &[
            "synth", "--out", name, "--n", "3", "--width", "480", "--height", "360", "--group",
            group, "--seed", seed,
        ],
    );
    assert!(o.status.success(), "{}", text(&o));
}

#[test]
fn two_synth_folders_score_in_one_call_and_compare_by_tool() {
    let d = tempfile::tempdir().unwrap();
    let p = d.path();
    synth_folder(p, "a", "conventional", "1");
    synth_folder(p, "b", "modular", "2");
    let m = Table::read_csv(&p.join("a/manifest.csv")).unwrap();
    assert!(m.col("tool").is_some() && m.rows[0][m.col("tool").unwrap()] == "conventional");
    let o = run_in(
        p,
        &[
            "score",
            "--manifest",
            "a/manifest.csv",
            "--manifest",
            "b/manifest.csv",
            "--out",
            "scores.csv",
            "--quiet",
        ],
    );
    assert!(o.status.success(), "{}", text(&o));
    let s = Table::read_csv(&p.join("scores.csv")).unwrap();
    assert_eq!(s.rows.len(), 6);
    let tc = s.col("tool").unwrap();
    let tools: Vec<&str> = s.rows.iter().map(|r| r[tc].as_str()).collect();
    assert_eq!(tools.iter().filter(|t| **t == "modular").count(), 3);
    // compare's default --by tool now works on synth output.
    let o = run_in(p, &["compare", "scores.csv", "--metric", "ra_c_px"]);
    assert!(o.status.success(), "{}", text(&o));
    // The same file in two manifests is an error naming both.
    std::fs::copy(p.join("a/manifest.csv"), p.join("a/again.csv")).unwrap();
    let o = run_in(
        p,
        &[
            "score",
            "--manifest",
            "a/manifest.csv",
            "--manifest",
            "a/again.csv",
        ],
    );
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(
        e.contains("again.csv:2") && e.contains("manifest.csv line 2"),
        "{e}"
    );
}
