//! The report in a real browser: headless Chromium (from the system packages) opens a report
//! made by the CLI from scores (with overlays and a hostile sample name), a compare JSON, a
//! validate history and a sweep table, and we check the page's script ran without an exception
//! or console message, the tables and figures are there, the gallery filter from the query
//! works, no injected markup ran, and a screenshot is saved for a person to look at.
//!
//! With no Chromium the test says `SKIPPED: no chromium` on stderr; `CUTFACE_REQUIRE_CHROMIUM=1`
//! (set by `.ci/run` after installing it) turns the skip into a failure.

use crate::util;
use std::path::{Path, PathBuf};
use std::process::Command;

fn chromium() -> Option<PathBuf> {
    let path = std::env::var_os("PATH")?;
    for name in [
        "chromium",
        "chromium-browser",
        "google-chrome",
        "google-chrome-stable",
    ] {
        for dir in std::env::split_paths(&path) {
            let p = dir.join(name);
            if p.is_file() {
                return Some(p);
            }
        }
    }
    None
}

/// Runs headless Chromium on `url` with `extra` arguments; returns (stdout, stderr).
fn browse(chrome: &Path, profile: &Path, url: &str, extra: &[&str]) -> (String, String) {
    let o = Command::new(chrome)
        .args([
            "--headless",
            "--no-sandbox",
            "--disable-gpu",
            "--no-first-run",
            "--enable-logging=stderr",
            "--v=0",
            "--virtual-time-budget=3000",
        ])
        .arg(format!("--user-data-dir={}", profile.display()))
        .args(extra)
        .arg(url)
        .output()
        .expect("run chromium");
    (
        String::from_utf8_lossy(&o.stdout).into_owned(),
        String::from_utf8_lossy(&o.stderr).into_owned(),
    )
}

/// Builds the inputs and the report with the real binary; returns the report's path.
fn make_report(d: &Path) -> PathBuf {
    let fx = util::fixtures().join("sections");
    let imgs = d.join("imgs");
    std::fs::create_dir_all(&imgs).unwrap();
    // Two sections of each tool, plus one whose file and sample names are markup.
    let picks = [
        (
            "conventional/conv_001_dark_ra_5_11px.jpg",
            "conventional",
            "conv_001",
        ),
        (
            "conventional/conv_002_light_ra_6_22px.jpg",
            "conventional",
            "conv_002",
        ),
        ("modular/modu_001_dark_ra_2_64px.jpg", "modular", "modu_001"),
        (
            "modular/modu_002_light_ra_2_58px.jpg",
            "modular",
            "modu_002",
        ),
    ];
    let mut manifest = String::from("path,tool,sample,um_per_px\n");
    for (src, tool, sample) in picks {
        let name = Path::new(src)
            .file_name()
            .unwrap()
            .to_str()
            .unwrap()
            .to_string();
        std::fs::copy(fx.join(src), imgs.join(&name)).unwrap();
        manifest.push_str(&format!("{name},{tool},{sample},7.5\n"));
    }
    let hostile = "<img src=x onerror=document.title='pwned'>.jpg";
    std::fs::copy(fx.join(picks[2].0), imgs.join(hostile)).unwrap();
    manifest.push_str(&format!(
        "\"{hostile}\",modular,\"<script>document.title='pwned'</script>\",7.5\n"
    ));
    std::fs::write(imgs.join("manifest.csv"), manifest).unwrap();
    let out = d.join("out");
    let o = util::run_in(
        d,
        &[
            "score",
            "--manifest",
            "imgs/manifest.csv",
            "--out",
            "out/scores.csv",
            "--overlays",
            "out/overlays",
            "--quiet",
        ],
    );
    assert!(o.status.success(), "{}", util::text(&o));
    let o = util::run_in(
        d,
        &[
            "compare",
            "out/scores.csv",
            "--json",
            "out/stats.json",
            "--resamples",
            "1000",
            "-q",
        ],
    );
    assert!(o.status.success(), "{}", util::text(&o));
    // A validate history and a sweep table, hand-written in the formats the commands write.
    let v = out.join("validate");
    std::fs::create_dir_all(&v).unwrap();
    std::fs::write(
        v.join("history.jsonl"),
        concat!(
            r#"{"run":1,"model":"model.toml","effects":[],"errors":{"chi2_dof":6.2,"rel_rmse":0.124,"bic":6172.0},"supported":["edge_wear"]}"#,
            "\n",
            r#"{"run":2,"model":"model.toml","effects":["edge_wear"],"errors":{"chi2_dof":0.99,"rel_rmse":0.05,"bic":1008.0},"supported":[]}"#,
            "\n"
        ),
    )
    .unwrap();
    let s = out.join("sweep");
    std::fs::create_dir_all(&s).unwrap();
    std::fs::write(
        s.join("results.csv"),
        "run,blade_angle_deg,peak_resultant_n,ra_c_um,fracture_mode,status\n\
         a30,30,6.29,8.03,mixed,ok\na70,70,4.35,7.96,blade_shear,ok\n",
    )
    .unwrap();
    let o = util::run_in(
        d,
        &[
            "report",
            "out/scores.csv",
            "out/stats.json",
            "out/validate",
            "out/sweep",
            "--out",
            "out/report.html",
        ],
    );
    assert!(o.status.success(), "{}", util::text(&o));
    out.join("report.html")
}

#[test]
fn report_opens_in_headless_chromium_with_working_filter_and_no_errors() {
    let Some(chrome) = chromium() else {
        assert!(
            std::env::var_os("CUTFACE_REQUIRE_CHROMIUM").is_none(),
            "browser test required but no chromium on PATH"
        );
        use std::io::Write;
        let _ = writeln!(
            std::io::stderr(),
            "\nbrowser::report_opens_in_headless_chromium_with_working_filter_and_no_errors SKIPPED: no chromium"
        );
        return;
    };
    let d = tempfile::tempdir().unwrap();
    let report = make_report(d.path());
    let profile = d.path().join("chrome-profile");
    let url = format!("file://{}?group=modular", report.display());
    let (dom, log) = browse(&chrome, &profile, &url, &["--dump-dom"]);

    // The page's script ran to its end, and nothing threw or logged.
    assert!(
        dom.contains("id=\"js-status\" data-state=\"ok\""),
        "script did not run:\n{log}"
    );
    let console: Vec<&str> = log.lines().filter(|l| l.contains(":CONSOLE")).collect();
    assert!(console.is_empty(), "console messages: {console:?}");
    // The injected names stayed text: the title is untouched, the only script is the page's.
    assert!(
        dom.contains("<title>cutface report</title>"),
        "title changed"
    );
    assert_eq!(dom.matches("<script>").count(), 1);
    assert!(!dom.contains("<img src=\"x\""));
    assert!(dom.contains("&lt;script&gt;document.title='pwned'"));
    // Tables and figures.
    for class in [
        "stats",
        "comparisons",
        "rates",
        "sweep",
        "validation",
        "hashes",
    ] {
        assert!(
            dom.contains(&format!("<table class=\"{class}\"")),
            "table {class} missing"
        );
    }
    // Figures: mean by group, one per failure mode compare reported, 2 sweep curves (force,
    // Ra_c), the validation misfit.
    let stats: serde_json::Value =
        serde_json::from_slice(&std::fs::read(d.path().join("out/stats.json")).unwrap()).unwrap();
    let modes = stats["failure"]["modes"].as_array().unwrap().len();
    let titles: Vec<&str> = dom
        .split("aria-label=\"")
        .skip(1)
        .map(|s| &s[..s.find('"').unwrap()])
        .collect();
    assert_eq!(
        titles.len(),
        1 + modes + 2 + 1,
        "inline SVG figures: {titles:?}"
    );
    assert_eq!(titles[0], "Mean Ra_c (µm) by group");
    // The filter from the query: 3 modular sections of 5 shown (2 copies + the hostile one).
    assert!(dom.contains("3 of 5 sections shown"), "filter count");
    let cards: Vec<&str> = dom.split("<figure class=\"card\"").skip(1).collect();
    assert_eq!(cards.len(), 5);
    for c in &cards {
        let head = &c[..c.find('>').unwrap()];
        let modular = head.contains("data-group=\"modular\"");
        assert_eq!(head.contains("hidden"), !modular, "card {head}");
    }
    // Sorting from the query: ascending Ra_c order of the shown cards.
    let (dom2, _) = browse(
        &chrome,
        &profile,
        &format!("{url}&sort=asc"),
        &["--dump-dom"],
    );
    let racs: Vec<f64> = dom2
        .split("data-rac=\"")
        .skip(1)
        .filter_map(|s| s[..s.find('"').unwrap()].parse().ok())
        .collect();
    assert_eq!(racs.len(), 5);
    assert!(
        racs.windows(2).all(|w| w[0] <= w[1]),
        "not sorted: {racs:?}"
    );

    // A screenshot to look at, kept under target/ (CARGO_TARGET_TMPDIR).
    let shot = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("report-screenshot.png");
    let _ = std::fs::remove_file(&shot);
    let (_, log) = browse(
        &chrome,
        &profile,
        &format!("file://{}", report.display()),
        &[
            &format!("--screenshot={}", shot.display()),
            "--window-size=1200,2600",
            "--hide-scrollbars",
        ],
    );
    let png = std::fs::read(&shot).unwrap_or_else(|_| panic!("no screenshot:\n{log}"));
    assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n");
    println!("screenshot: {}", shot.display());
}

/// Without a browser: `score --report` writes a page with one card per section and its
/// overlays embedded; `report` refuses an input of no known kind and a non-HTML output, each
/// with one line naming the file.
#[test]
fn score_report_flag_and_bad_report_inputs() {
    let d = tempfile::tempdir().unwrap();
    let fx = util::fixtures().join("sections");
    let o = util::run_in(
        d.path(),
        &[
            "score",
            &fx.join("modular/modu_001_dark_ra_2_64px.jpg")
                .display()
                .to_string(),
            &fx.join("modular/modu_002_light_ra_2_58px.jpg")
                .display()
                .to_string(),
            "--out",
            "s.csv",
            "--overlays",
            "ov",
            "--report",
            "r.html",
            "--quiet",
        ],
    );
    assert!(o.status.success(), "{}", util::text(&o));
    let page = std::fs::read_to_string(d.path().join("r.html")).unwrap();
    assert_eq!(page.matches("<figure class=\"card\"").count(), 2);
    assert_eq!(
        page.matches("data:image/png;base64,").count(),
        2,
        "thumbnails"
    );
    assert_eq!(
        page.matches("data:image/jpeg;base64,").count(),
        2,
        "full size"
    );
    assert!(!page.contains("src=\"http") && !page.contains("href=\"http"));
    // Provenance: both images and both overlays hashed.
    let hashes = &page[page.find("class=\"hashes\"").unwrap()..];
    assert_eq!(hashes.matches("<tr><td>").count(), 4, "{hashes}");

    std::fs::write(d.path().join("other.csv"), "a,b\n1,2\n").unwrap();
    let o = util::run_in(d.path(), &["report", "other.csv", "--out", "x.html"]);
    assert_eq!(o.status.code(), Some(2), "{}", util::text(&o));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("other.csv") && err.contains("neither"),
        "{err}"
    );
    assert_eq!(err.lines().count(), 1, "{err}");
    let o = util::run_in(d.path(), &["report", "s.csv", "--out", "x.txt"]);
    assert_eq!(o.status.code(), Some(2), "{}", util::text(&o));
    assert!(String::from_utf8_lossy(&o.stderr).contains("x.txt"));
    // An existing page is not replaced without --force.
    let o = util::run_in(d.path(), &["report", "s.csv", "--out", "r.html"]);
    assert_eq!(o.status.code(), Some(2), "{}", util::text(&o));
    assert!(!d.path().join("x.html").exists());
}
