//! Accuracy and quality flags on the broadened generator (`cutface synth --family broad`): the
//! physical optics family over ten conditions, dark and light plates, two groups, JPEG q85–95,
//! with the automatic crop. Reports per condition: sections, failed, flagged, within 5 % of the
//! truth over the measured columns, the worst error among `qc = ok` rows, and the rows more
//! than 10 % off with `qc = ok` (the issue's bar: none); then the group means.
//!
//! `cargo bench --bench robustness` (env `CUTFACE_ROBUST_SEEDS`, comma-separated, default
//! `101,202,303,404,505` — seeds not used while developing; `CUTFACE_ROBUST_N`, sections per
//! seed, default 40 = every condition × plate × group once; `CUTFACE_ROBUST_CROP=truth` gives
//! the scorer the true evaluation columns instead of the automatic crop;
//! `CUTFACE_ROBUST_STAGES=off` turns the flat-field, band-threshold and hysteresis stages off,
//! to measure what they add; `CUTFACE_ROBUST_FAMILY=issue` scores the issue's three generated
//! edge cases (`synth --family issue`: 80 % ramp with vignetting 0.5, pale tissue on a
//! near-white plate, 200×150 px) instead of the broad set, default 12 sections per seed;
//! `CUTFACE_ROBUST_LIST=1` lists every section).
//!
//! Besides the flags it reports per condition the median and the worst error of every scored
//! row whatever its flag (how wrong the numbers are), and the rows whose crop misses the true
//! face (more than half of the crop's columns have the true face outside the crop's rows: the
//! crop lies on the plate or inside the stalk).

#[path = "common.rs"]
mod common;

use cutface::section::{self, CropBox, CropMode, Params};
use cutface::synth::{self, SynthParams, CONDITIONS, ISSUE_CASES};
use rayon::prelude::*;

struct Row {
    condition: &'static str,
    group: &'static str,
    light: bool,
    failed: Option<String>,
    qc: String,
    crop_misses: bool,
    err: f64,
    measured: f64,
    truth: f64,
}

fn main() {
    let seeds: Vec<u64> = std::env::var("CUTFACE_ROBUST_SEEDS")
        .unwrap_or_else(|_| "101,202,303,404,505".into())
        .split(',')
        .filter_map(|s| s.trim().parse().ok())
        .collect();
    let issue = std::env::var("CUTFACE_ROBUST_FAMILY").as_deref() == Ok("issue");
    let n: usize = common::env_or("CUTFACE_ROBUST_N", if issue { 12 } else { 40 });
    let truth_crop = std::env::var("CUTFACE_ROBUST_CROP").as_deref() == Ok("truth");
    let stages_off = std::env::var("CUTFACE_ROBUST_STAGES").as_deref() == Ok("off");
    let t0 = std::time::Instant::now();
    let jobs: Vec<(u64, usize)> = seeds
        .iter()
        .flat_map(|s| (0..n).map(move |i| (*s, i)))
        .collect();
    let rows: Vec<Row> = jobs
        .par_iter()
        .map(|&(seed, i)| {
            let (sp, d) = if issue {
                synth::issue_params(&SynthParams::default(), seed, i)
            } else {
                synth::broad_params(&SynthParams::default(), seed, i)
            };
            let s = synth::generate(&sp, seed, i);
            let q = 85 + (synth::generate::section_seed(seed, i) % 11) as u8;
            let bytes = synth::encode(&s.image, synth::Format::Jpeg, q, sp.um_per_px).unwrap();
            let img = image::load_from_memory(&bytes).unwrap();
            let mut p = Params::default();
            if stages_off {
                p.flat_field.enabled = false;
                p.segment.band_px = 0;
                p.segment.hysteresis = 1.0;
            }
            if truth_crop {
                let (x0, x1) = s.truth.eval_x;
                let (top, bot) = s
                    .truth
                    .face_rows(x0 as usize, x1 as usize)
                    .expect("stalk in the evaluated columns");
                p.crop = CropMode::Fixed(CropBox {
                    x0,
                    y0: (top - 48.0).max(0.0) as u32,
                    x1,
                    y1: ((bot + 64.0) as u32).min(sp.height),
                });
            }
            let (failed, qc, crop_misses, err, measured, truth) =
                match section::score(&img, &p, Some(sp.um_per_px)) {
                    Err(e) => (
                        Some(e.to_string()),
                        String::new(),
                        false,
                        f64::NAN,
                        f64::NAN,
                        f64::NAN,
                    ),
                    Ok(sc) => {
                        let t = s
                            .truth
                            .ra_c_over(sc.crop.x0 as usize, sc.crop.x1 as usize)
                            .unwrap_or(f64::NAN);
                        let m = sc.roughness.ra_c_px;
                        let cols = &s.truth.top_rows[sc.crop.x0 as usize..sc.crop.x1 as usize];
                        let outside = cols
                            .iter()
                            .filter(|r| {
                                r.is_none_or(|r| r < sc.crop.y0 as f64 || r >= sc.crop.y1 as f64)
                            })
                            .count();
                        (
                            sc.qc.failure.clone(),
                            sc.qc.label(),
                            2 * outside > cols.len(),
                            (m - t) / t,
                            m * sp.um_per_px,
                            t * sp.um_per_px,
                        )
                    }
                };
            Row {
                condition: d.condition.name(),
                group: d.group,
                light: sp.plate == synth::PlateChoice::Light,
                failed,
                qc,
                crop_misses,
                err,
                measured,
                truth,
            }
        })
        .collect();
    let secs = t0.elapsed().as_secs_f64();
    println!(
        "{}: {} sections (seeds {:?}, {} per seed), JPEG q85–95, {} crop, {}, {:.0} s",
        if issue {
            "issue edge cases"
        } else {
            "robustness"
        },
        rows.len(),
        seeds,
        n,
        if truth_crop { "true" } else { "automatic" },
        if stages_off {
            "flat-field, bands and hysteresis off"
        } else {
            "default stages"
        },
        secs
    );
    println!(
        "{:<13} {:>4} {:>6} {:>7} {:>9} {:>11} {:>12} {:>13} {:>8} {:>9} {:>6}",
        "condition",
        "n",
        "failed",
        "flagged",
        "within5%",
        "ok-within5%",
        "worst ok err",
        "ok & >10% off",
        "med err",
        "worst err",
        "crop×"
    );
    let mut all_bad = 0;
    let mut all_unflagged_out = 0;
    let names: Vec<&str> = if issue {
        ISSUE_CASES.iter().map(|c| c.name()).collect()
    } else {
        CONDITIONS.iter().map(|c| c.name()).collect()
    };
    for name in names.iter().copied().chain(std::iter::once("all")) {
        let sel: Vec<&Row> = rows
            .iter()
            .filter(|r| name == "all" || r.condition == name)
            .collect();
        let failed = sel.iter().filter(|r| r.failed.is_some()).count();
        let scored: Vec<&&Row> = sel.iter().filter(|r| r.failed.is_none()).collect();
        let flagged = scored.iter().filter(|r| r.qc != "ok").count();
        let within = scored.iter().filter(|r| r.err.abs() <= 0.05).count();
        let ok: Vec<&&&Row> = scored.iter().filter(|r| r.qc == "ok").collect();
        let ok_within = ok.iter().filter(|r| r.err.abs() <= 0.05).count();
        let worst = ok.iter().map(|r| r.err.abs()).fold(0.0, f64::max);
        let bad = ok
            .iter()
            .filter(|r| r.err.is_nan() || r.err.abs() > 0.10)
            .count();
        let unflagged_out = ok
            .iter()
            .filter(|r| r.err.is_nan() || r.err.abs() > 0.05)
            .count();
        let mut errs: Vec<f64> = scored
            .iter()
            .map(|r| r.err)
            .filter(|e| e.is_finite())
            .collect();
        errs.sort_by(|a, b| a.abs().total_cmp(&b.abs()));
        let med = errs.get(errs.len() / 2).copied().unwrap_or(f64::NAN);
        let worst_any = errs.last().copied().unwrap_or(f64::NAN);
        let misses = scored.iter().filter(|r| r.crop_misses).count();
        if name != "all" {
            all_bad += bad;
            all_unflagged_out += unflagged_out;
        }
        println!(
            "{:<13} {:>4} {:>6} {:>7} {:>9} {:>11} {:>11.1}% {:>13} {:>+7.1}% {:>+8.1}% {:>6}",
            name,
            sel.len(),
            failed,
            flagged,
            within,
            format!("{ok_within}/{}", ok.len()),
            100.0 * worst,
            bad,
            100.0 * med,
            100.0 * worst_any,
            misses
        );
    }
    println!(
        "sections neither within 5 % nor flagged: {all_unflagged_out}; more than 10 % off with qc = ok: {all_bad}"
    );
    for g in ["A", "B"] {
        for (label, pick) in [
            (
                "qc = ok",
                Box::new(|r: &Row| r.qc == "ok") as Box<dyn Fn(&Row) -> bool>,
            ),
            ("not failed", Box::new(|r: &Row| r.failed.is_none())),
        ] {
            let sel: Vec<&Row> = rows
                .iter()
                .filter(|r| r.group == g && pick(r) && r.truth.is_finite())
                .collect();
            let m = sel.iter().map(|r| r.measured).sum::<f64>() / sel.len().max(1) as f64;
            let t = sel.iter().map(|r| r.truth).sum::<f64>() / sel.len().max(1) as f64;
            // Group means in µm: sections of one group have one roughness in µm at every scale.
            println!(
                "group {g} ({label}, n = {}): group mean off by {:+.2} % (measured {:.2} µm vs true {:.2} µm)",
                sel.len(),
                100.0 * (m - t) / t,
                m,
                t
            );
        }
    }
    if std::env::var("CUTFACE_ROBUST_LIST").is_ok() {
        for (r, (seed, i)) in rows.iter().zip(&jobs) {
            println!(
                "{seed} {i:3} {:<12} {} {} err {:+7.2}% m {:.2}um t {:.2}um{} {} {}",
                r.condition,
                r.group,
                if r.light { "light" } else { "dark " },
                100.0 * r.err,
                r.measured,
                r.truth,
                if r.crop_misses {
                    " crop misses the face"
                } else {
                    ""
                },
                r.failed.as_deref().unwrap_or(""),
                r.qc
            );
        }
    }
}
