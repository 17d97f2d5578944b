//! The section pipeline end to end on generated sections with a known profile, and each stage
//! against reference values.

use cutface::section::{self, Params};
use cutface::synth::{self, DefectPlan, PlateChoice, SynthParams};
use image::DynamicImage;
use std::path::Path;

/// Generated sections are 1200×900 px at 7.5 µm/px in these tests (a 5.4 mm stalk fills about
/// 60 % of the width, as in the shipped fixtures); the benchmark uses 1600×1200.
fn params(ra: f64, plate: PlateChoice) -> SynthParams {
    SynthParams {
        width: 1200,
        height: 900,
        um_per_px: 7.5,
        ra_px: ra,
        plate,
        ..Default::default()
    }
}

/// Scores `img` with the default parameters and returns (measured Ra_c, true Ra_c over the same
/// columns, the score).
fn measure(
    img: &DynamicImage,
    truth: &synth::Truth,
    p: &Params,
) -> (f64, f64, section::SectionScore) {
    let s = section::score(img, p, Some(truth.um_per_px)).expect("scored");
    let t = truth
        .ra_c_over(s.crop.x0 as usize, s.crop.x1 as usize)
        .expect("crop inside the stalk");
    (s.roughness.ra_c_px, t, s)
}

/// The issue's tolerance: 5 % or 0.2 px, whichever is larger.
fn within(measured: f64, truth: f64) -> bool {
    (measured - truth).abs() <= (0.05 * truth).max(0.2)
}

fn check_set(
    name: &str,
    sp: &SynthParams,
    n: usize,
    seed: u64,
    encode: impl Fn(&image::RgbImage) -> DynamicImage,
) {
    let p = Params::default();
    for i in 0..n {
        let s = synth::generate(sp, seed, i);
        let img = encode(&s.image);
        let (m, t, sc) = measure(&img, &s.truth, &p);
        assert!(
            within(m, t),
            "{name} #{i}: measured Ra_c {m:.3} px vs true {t:.3} px (crop {:?})",
            sc.crop
        );
    }
}

fn rgb(img: &image::RgbImage) -> DynamicImage {
    DynamicImage::ImageRgb8(img.clone())
}

fn via(format: synth::Format, quality: u8) -> impl Fn(&image::RgbImage) -> DynamicImage {
    move |img| {
        let bytes = synth::encode(img, format, quality, 7.5).unwrap();
        image::load_from_memory(&bytes).unwrap()
    }
}

#[test]
fn dark_and_light_plates_both_roughness_levels() {
    for (plate, name) in [(PlateChoice::Dark, "dark"), (PlateChoice::Light, "light")] {
        for ra in [2.78, 6.03] {
            check_set(&format!("{name} Ra {ra}"), &params(ra, plate), 4, 11, rgb);
        }
    }
}

#[test]
fn jpeg_sixteen_bit_gray_and_rgba_inputs() {
    let sp = params(2.78, PlateChoice::Mixed);
    check_set("jpeg q85", &sp, 3, 21, via(synth::Format::Jpeg, 85));
    check_set("png16", &sp, 2, 22, via(synth::Format::Png16, 0));
    check_set("rgba png", &sp, 2, 23, via(synth::Format::RgbaPng, 0));
    check_set(
        // A pale stalk on a light plate has almost no contrast in gray: gray photos use a dark plate.
        "gray png",
        &params(6.03, PlateChoice::Dark),
        2,
        24,
        via(synth::Format::GrayPng, 0),
    );
    check_set(
        "gray jpeg",
        &params(6.03, PlateChoice::Dark),
        2,
        25,
        via(synth::Format::GrayJpeg, 90),
    );
    check_set("tiff", &sp, 1, 26, via(synth::Format::Tiff, 0));
    check_set("bmp", &sp, 1, 27, via(synth::Format::Bmp, 0));
}

#[test]
fn palette_png_is_scored() {
    // A palette PNG: quantise to a 6×6×6 colour cube (216 entries) and write an indexed PNG
    // with the png crate; the decoder expands it to RGB.
    let s = synth::generate(&params(6.03, PlateChoice::Dark), 31, 0);
    let (w, h) = s.image.dimensions();
    let level = |v: u8| ((v as u32 * 5 + 127) / 255) as u8;
    let mut palette = Vec::new();
    for r in 0..6u32 {
        for g in 0..6u32 {
            for b in 0..6u32 {
                palette.extend_from_slice(&[(r * 51) as u8, (g * 51) as u8, (b * 51) as u8]);
            }
        }
    }
    let idx: Vec<u8> = s
        .image
        .pixels()
        .map(|p| level(p[0]) * 36 + level(p[1]) * 6 + level(p[2]))
        .collect();
    let mut bytes = Vec::new();
    {
        let mut enc = png::Encoder::new(&mut bytes, w, h);
        enc.set_color(png::ColorType::Indexed);
        enc.set_depth(png::BitDepth::Eight);
        enc.set_palette(palette);
        enc.write_header().unwrap().write_image_data(&idx).unwrap();
    }
    let img = image::load_from_memory(&bytes).unwrap();
    let (m, t, _) = measure(&img, &s.truth, &Params::default());
    // Posterised to 6 levels per channel the face edge is coarser; the tolerance still holds.
    assert!(within(m, t), "palette: {m} vs {t}");
}

#[test]
fn rotation_fragments_dust_scale_bar_and_border_contact() {
    let base = params(2.78, PlateChoice::Mixed);
    check_set(
        "rotated ≤ 1°",
        &SynthParams {
            rotation_deg: 1.0,
            ..base.clone()
        },
        3,
        41,
        rgb,
    );
    check_set(
        "fragments, dust, scale bar",
        &SynthParams {
            fragments: 2,
            dust: 12,
            scale_bar: true,
            ..base.clone()
        },
        3,
        42,
        rgb,
    );
    check_set(
        "border contact",
        &SynthParams {
            border_contact: true,
            ..params(6.03, PlateChoice::Mixed)
        },
        3,
        43,
        rgb,
    );
}

#[test]
fn auto_crop_keeps_to_the_face() {
    // The crop stays within the nominal evaluation columns (visible stalk inset by 12 %), give
    // or take the coarse pass's resolution, on every kind of section.
    let sp = SynthParams {
        fragments: 1,
        dust: 5,
        scale_bar: true,
        rotation_deg: 0.5,
        ..params(6.03, PlateChoice::Mixed)
    };
    for i in 0..6 {
        let s = synth::generate(&sp, 51, i);
        let sc = section::score(&rgb(&s.image), &Params::default(), Some(7.5)).unwrap();
        let (e0, e1) = s.truth.eval_x;
        assert!(
            (sc.crop.x0 as i64 - e0 as i64).abs() <= 12,
            "#{i}: x0 {} vs {e0}",
            sc.crop.x0
        );
        assert!(
            (sc.crop.x1 as i64 - e1 as i64).abs() <= 12,
            "#{i}: x1 {} vs {e1}",
            sc.crop.x1
        );
        // The band holds the face with plate above it.
        let face_top = s.truth.top_rows[e0 as usize..e1 as usize]
            .iter()
            .flatten()
            .cloned()
            .fold(f64::INFINITY, f64::min);
        assert!((sc.crop.y0 as f64) < face_top - 10.0);
    }
}

#[test]
fn side_columns_would_inflate_ra_c() {
    // Why the automatic crop matters: including the rounded sides inflates Ra_c (here, corners
    // rounded to ≤ 10 % of the width, at least by half; on real stalks with sloping sides, by
    // several hundred per cent).
    let s = synth::generate(&params(2.78, PlateChoice::Dark), 61, 0);
    let auto = section::score(&rgb(&s.image), &Params::default(), Some(7.5)).unwrap();
    let stalk: Vec<usize> = (0..s.truth.top_rows.len())
        .filter(|&x| s.truth.top_rows[x].is_some())
        .collect();
    let whole = section::CropBox {
        x0: *stalk.first().unwrap() as u32,
        y0: auto.crop.y0,
        x1: *stalk.last().unwrap() as u32 + 1,
        y1: auto.crop.y1 + 150,
    };
    let p = Params {
        crop: section::CropMode::Fixed(whole),
        ..Default::default()
    };
    let wide = section::score(&rgb(&s.image), &p, Some(7.5)).unwrap();
    assert!(
        wide.roughness.ra_c_px > 1.5 * auto.roughness.ra_c_px,
        "whole width {} vs face {}",
        wide.roughness.ra_c_px,
        auto.roughness.ra_c_px
    );
}

#[test]
fn detrend_line_removes_a_small_rotation() {
    // A smooth face (Ra_c 0.6 px) rotated by 0.5–1°: the study's Ra_c more than doubles, the
    // tilt-removed value matches the tilt-removed truth.
    let sp = SynthParams {
        rotation_deg: 1.0,
        ..params(0.6, PlateChoice::Dark)
    };
    let mut seen = 0;
    for i in 0..6 {
        let s = synth::generate(&sp, 71, i);
        if s.truth.rotation_deg.abs() < 0.5 {
            continue;
        }
        seen += 1;
        let sc = section::score(&rgb(&s.image), &Params::default(), Some(7.5)).unwrap();
        let r = &sc.roughness;
        assert!(
            r.ra_c_mean_px > 2.0 * r.ra_c_line_px,
            "#{i}: rotation {}°: {r:?}",
            s.truth.rotation_deg
        );
        // The truth's tilt is over the nominal columns, the measurement over the crop's.
        assert!(
            (r.tilt_deg - s.truth.tilt_deg).abs() < 0.05,
            "#{i}: tilt {} vs {}",
            r.tilt_deg,
            s.truth.tilt_deg
        );
        let mut p = Params::default();
        p.roughness.detrend = cutface::roughness::Detrend::Line;
        let d = section::score(&rgb(&s.image), &p, Some(7.5)).unwrap();
        assert_eq!(d.roughness.ra_c_px, d.roughness.ra_c_line_px);
        // Tilt-removed truth over the crop's columns.
        let pts: Vec<(f64, f64)> = (d.crop.x0 as usize..d.crop.x1 as usize)
            .map(|x| (x as f64, -s.truth.top_rows[x].unwrap()))
            .collect();
        let (b, a) = cutface::roughness::fit_line(&pts);
        let res: Vec<f64> = pts.iter().map(|(x, y)| y - (a + b * x)).collect();
        let t = cutface::roughness::ra_c(&res);
        assert!(
            within(d.roughness.ra_c_px, t),
            "#{i}: detrended {} vs {t}",
            d.roughness.ra_c_px
        );
    }
    assert!(seen >= 2);
}

#[test]
fn failure_modes_are_found_on_generated_defects() {
    // 60 sections, each mode planted with probability 0.3: sensitivity and specificity ≥ 90 %.
    let sp = SynthParams {
        ra_px: 4.0,
        ra_sd_px: 1.5,
        dust: 3,
        defects: DefectPlan {
            h1: 0.3,
            h2: 0.3,
            h3: 0.3,
        },
        ..params(4.0, PlateChoice::Mixed)
    };
    let mut counts = [[0usize; 4]; 3]; // per mode: tp, fn, tn, fp
    for i in 0..60 {
        let s = synth::generate(&sp, 81, i);
        let sc = section::score(&rgb(&s.image), &Params::default(), Some(7.5)).unwrap();
        let d = &sc.defects;
        let calls = [
            d.h1_tip_breakage.unwrap(),
            d.h2_incomplete.unwrap(),
            d.h3_oblique,
        ];
        let truth = [s.truth.defects.h1, s.truth.defects.h2, s.truth.defects.h3];
        for m in 0..3 {
            let k = match (truth[m], calls[m]) {
                (true, true) => 0,
                (true, false) => 1,
                (false, false) => 2,
                (false, true) => 3,
            };
            counts[m][k] += 1;
        }
    }
    for (m, c) in counts.iter().enumerate() {
        let sens = c[0] as f64 / (c[0] + c[1]) as f64;
        let spec = c[2] as f64 / (c[2] + c[3]) as f64;
        assert!(c[0] + c[1] >= 8, "mode {m}: too few planted ({c:?})");
        assert!(
            sens >= 0.9 && spec >= 0.9,
            "mode H{}: sensitivity {sens:.2}, specificity {spec:.2} ({c:?})",
            m + 1
        );
    }
}

#[test]
fn blur_agrees_with_opencv_within_one_grey_level() {
    // Reference images from OpenCV 5.1's GaussianBlur(img, (0,0), σ) — see fixtures/blur/README.md.
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("fixtures/blur");
    let cases = [
        (
            "noise_gray_97x61.png",
            "noise_gray_97x61_opencv_gaussian_sigma5.png",
            5.0,
        ),
        (
            "noise_gray_97x61.png",
            "noise_gray_97x61_opencv_gaussian_sigma2.png",
            2.0,
        ),
        (
            "noise_bgr_80x50.png",
            "noise_bgr_80x50_opencv_gaussian_sigma5.png",
            5.0,
        ),
    ];
    for (input, want, sigma) in cases {
        let a = image::open(dir.join(input)).unwrap().to_rgb8();
        let b = image::open(dir.join(want)).unwrap().to_rgb8();
        let planes =
            section::plane::Pixels::Rgb8(&a).extract(section::CropBox::full(a.width(), a.height()));
        let bp = section::BlurParams { sigma_px: sigma };
        let out = [&planes.r, &planes.g, &planes.b].map(|p| section::blur::gaussian_blur(p, &bp));
        let mut worst = 0i32;
        for (i, px) in b.pixels().enumerate() {
            for c in 0..3 {
                let ours = out[c].data[i].round() as i32;
                worst = worst.max((ours - px[c] as i32).abs());
            }
        }
        assert!(worst <= 1, "{input} σ={sigma}: off by {worst} grey levels");
    }
}

#[test]
fn no_stalk_and_tiny_images_are_errors_not_panics() {
    use image::{Rgb, RgbImage};
    let p = Params::default();
    // Only a plate with dust specks and a scale bar.
    let mut plate = RgbImage::from_pixel(800, 600, Rgb([30, 30, 32]));
    for (x, y) in [(100, 100), (400, 300), (700, 50)] {
        for dy in 0..4 {
            for dx in 0..4 {
                plate.put_pixel(x + dx, y + dy, Rgb([180, 170, 150]));
            }
        }
    }
    for x in 550..750 {
        for y in 560..568 {
            plate.put_pixel(x, y, Rgb([245, 245, 245]));
        }
    }
    let e = section::score(&rgb(&plate), &p, None)
        .unwrap_err()
        .to_string();
    assert!(e.contains("no stalk"), "{e}");
    // Uniform image.
    let flat = RgbImage::from_pixel(400, 300, Rgb([200, 200, 200]));
    assert!(section::score(&rgb(&flat), &p, None)
        .unwrap_err()
        .to_string()
        .contains("no stalk"));
    // Too small for anything.
    let tiny = RgbImage::from_pixel(12, 10, Rgb([0, 0, 0]));
    assert!(section::score(&rgb(&tiny), &p, None).is_err());
    // A fixed crop smaller than the blur needs.
    let s = synth::generate(&params(2.78, PlateChoice::Dark), 91, 0);
    let fp = Params {
        crop: section::CropMode::Fixed(section::CropBox {
            x0: 500,
            y0: 200,
            x1: 510,
            y1: 400,
        }),
        ..Default::default()
    };
    let e = section::score(&rgb(&s.image), &fp, None)
        .unwrap_err()
        .to_string();
    assert!(e.contains("too small for the σ = 5 px blur"), "{e}");
    // A crop outside the image.
    let fp = Params {
        crop: section::CropMode::Fixed(section::CropBox {
            x0: 500,
            y0: 200,
            x1: 5000,
            y1: 400,
        }),
        ..Default::default()
    };
    assert!(section::score(&rgb(&s.image), &fp, None)
        .unwrap_err()
        .to_string()
        .contains("does not lie inside"));
}

#[test]
fn pixel_edge_is_the_study_scanline() {
    // With Edge::Pixel every height is a whole number of pixels (the topmost foreground pixel).
    let s = synth::generate(&params(2.78, PlateChoice::Dark), 95, 0);
    let p = Params {
        edge: section::Edge::Pixel,
        ..Default::default()
    };
    let sc = section::score(&rgb(&s.image), &p, Some(7.5)).unwrap();
    assert!(sc.profile.valid_points().all(|(_, h)| h.fract() == 0.0));
    let t = s
        .truth
        .ra_c_over(sc.crop.x0 as usize, sc.crop.x1 as usize)
        .unwrap();
    // Coarser than the refined edge, still close on this section.
    assert!(
        (sc.roughness.ra_c_px - t).abs() < 0.15 * t,
        "{} vs {t}",
        sc.roughness.ra_c_px
    );
}

/// Each parameter field's doc says "(default X)"; check X against `Default` for every parameter
/// struct of the pipeline (numbers and booleans; enum defaults by name).
#[test]
fn parameter_docs_state_the_real_defaults() {
    use serde_json::Value;
    let src_dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let structs: Vec<(&str, &str, Value)> = vec![
        (
            "section/crop.rs",
            "CropParams",
            serde_json::to_value(section::CropParams::default()).unwrap(),
        ),
        (
            "section/blur.rs",
            "BlurParams",
            serde_json::to_value(section::BlurParams::default()).unwrap(),
        ),
        (
            "section/morph.rs",
            "MorphParams",
            serde_json::to_value(section::MorphParams::default()).unwrap(),
        ),
        (
            "section/defects.rs",
            "DefectParams",
            serde_json::to_value(section::DefectParams::default()).unwrap(),
        ),
        (
            "roughness.rs",
            "RoughnessParams",
            serde_json::to_value(cutface::roughness::RoughnessParams::default()).unwrap(),
        ),
        (
            "synth/generate.rs",
            "SynthParams",
            serde_json::to_value(SynthParams::default()).unwrap(),
        ),
        (
            "synth/appearance.rs",
            "Appearance",
            serde_json::to_value(synth::Appearance::default()).unwrap(),
        ),
        (
            "synth/optics.rs",
            "Optics",
            serde_json::to_value(synth::Optics::default()).unwrap(),
        ),
        (
            "section/flatfield.rs",
            "FlatFieldParams",
            serde_json::to_value(section::FlatFieldParams::default()).unwrap(),
        ),
        (
            "section/segment.rs",
            "SegmentParams",
            serde_json::to_value(section::SegmentParams::default()).unwrap(),
        ),
        (
            "section/qc.rs",
            "QcParams",
            serde_json::to_value(section::QcParams::default()).unwrap(),
        ),
    ];
    let mut checked = 0;
    for (file, name, defaults) in structs {
        let src = std::fs::read_to_string(src_dir.join(file)).unwrap();
        let start = src
            .find(&format!("pub struct {name} {{"))
            .unwrap_or_else(|| panic!("{name} in {file}"));
        let body = &src[start..start + src[start..].find("\n}").unwrap()];
        let mut doc = String::new();
        for line in body.lines().map(str::trim) {
            if let Some(d) = line.strip_prefix("///") {
                doc.push_str(d);
                doc.push(' ');
                continue;
            }
            if let Some(field) = line.strip_prefix("pub ").and_then(|l| l.split(':').next()) {
                let value = &defaults[field];
                if let Some(i) = doc.find("(default ") {
                    let stated: String = doc[i + 9..]
                        .chars()
                        .take_while(|c| !matches!(c, ')' | ',' | ';' | ' '))
                        .collect();
                    let stated = stated.trim_end_matches('.');
                    match value {
                        Value::Number(n) => {
                            if let Ok(x) = stated.parse::<f64>() {
                                assert!(
                                    (x - n.as_f64().unwrap()).abs() < 1e-12,
                                    "{name}.{field}: doc {x}, Default {n}"
                                );
                                checked += 1;
                            }
                        }
                        Value::Bool(b) => {
                            if let Ok(x) = stated.parse::<bool>() {
                                assert_eq!(x, *b, "{name}.{field}");
                                checked += 1;
                            }
                        }
                        Value::String(s) if stated.chars().all(|c| c.is_ascii_alphabetic()) => {
                            assert_eq!(
                                stated.to_ascii_lowercase(),
                                s.to_ascii_lowercase(),
                                "{name}.{field}"
                            );
                            checked += 1;
                        }
                        _ => {}
                    }
                }
                doc.clear();
            }
        }
    }
    assert!(checked >= 45, "only {checked} defaults checked");
}

/// Scores section `i` of a broad set (JPEG q90, automatic crop) and returns (relative error
/// against the truth over the measured columns, the score), or the error message.
fn broad_one(
    seed: u64,
    i: usize,
) -> (
    synth::Condition,
    Result<(f64, section::SectionScore), String>,
) {
    let (sp, d) = synth::broad_params(&SynthParams::default(), seed, i);
    let s = synth::generate(&sp, seed, i);
    let img = via(synth::Format::Jpeg, 90)(&s.image);
    let r = section::score(&img, &Params::default(), Some(sp.um_per_px))
        .map(|sc| {
            let t = s
                .truth
                .ra_c_over(sc.crop.x0 as usize, sc.crop.x1 as usize)
                .expect("crop inside the stalk");
            ((sc.roughness.ra_c_px - t) / t, sc)
        })
        .map_err(|e| e.to_string());
    (d.condition, r)
}

/// The issue's bar on the broadened generator (`synth --family broad`), one test per condition
/// on a dark and a light plate (sections `c` and `c + 10` of seed 8128, a seed the scorer was
/// not developed on): every section within 5 % of its truth or flagged, none more than 10 % off
/// with `qc = ok`; where the condition should be measurable (all but small images and
/// low-contrast plates) within 5 % and `qc = ok`.
fn broad_condition(c: usize, expect_clean: bool) {
    use rayon::prelude::*;
    let res: Vec<_> = [c, c + 10, c + 20, c + 30]
        .into_par_iter()
        .map(|i| (i, broad_one(8128, i)))
        .collect();
    for (i, (cond, r)) in res {
        assert_eq!(cond, synth::CONDITIONS[c]);
        match r {
            Err(e) => assert!(!expect_clean, "{} #{i}: failed: {e}", cond.name()),
            Ok((err, sc)) => {
                let label = sc.qc.label();
                if sc.qc.failure.is_none() && sc.qc.is_ok() {
                    assert!(
                        err.abs() <= 0.05,
                        "{} #{i}: {:+.1} % with qc ok",
                        cond.name(),
                        100.0 * err
                    );
                } else {
                    assert!(
                        !expect_clean,
                        "{} #{i}: flagged {label} ({:+.1} %)",
                        cond.name(),
                        100.0 * err
                    );
                }
            }
        }
    }
}

#[test]
fn broad_even_light() {
    broad_condition(0, true);
}

#[test]
fn broad_illumination_ramp_and_vignetting() {
    broad_condition(1, true);
    // The ramp drops the light by 30–80 % across the frame: the flat-field correction is fitted
    // and applied on every one of these sections.
    for i in [1, 11] {
        let (_, r) = broad_one(8128, i);
        assert!(r.unwrap().1.flat_field_ramp.is_some());
    }
}

#[test]
fn broad_low_contrast_plates_are_measured_or_flagged() {
    broad_condition(2, false);
}

#[test]
fn broad_translucent_tissue_with_a_glow_band() {
    broad_condition(3, true);
}

#[test]
fn broad_specular_highlights() {
    broad_condition(4, true);
}

#[test]
fn broad_soft_shadows() {
    // A shadow along the face on a light plate can move the edge; such sections must be
    // flagged (`plate not uniform above the face`), the rest within 5 %.
    broad_condition(5, false);
}

#[test]
fn broad_defocus() {
    broad_condition(6, true);
}

#[test]
fn broad_small_images_are_flagged() {
    broad_condition(7, false);
    for i in [7, 17, 27, 37] {
        let (_, r) = broad_one(8128, i);
        let sc = r.expect("a small image is scored, with a flag").1;
        assert!(sc.qc.label().contains("small image"), "{}", sc.qc.label());
    }
}

#[test]
fn broad_faces_near_the_top_border() {
    broad_condition(8, true);
}

#[test]
fn broad_all_conditions_at_once() {
    // Includes a shadow: flagged or within 5 %.
    broad_condition(9, false);
}

/// The issue's own failure: an 80 % illumination ramp with vignetting 0.5 made the profile dive
/// into the stalk. Here on the first (sRGB) appearance family, both plates, with the study's
/// stages only and with the flat-field correction: the corrected run is within 5 %.
#[test]
fn strong_ramp_and_vignetting_on_the_first_family() {
    for (k, plate) in [PlateChoice::Dark, PlateChoice::Light]
        .into_iter()
        .enumerate()
    {
        let mut sp = params(2.78, plate);
        sp.appearance.gradient = 0.8;
        sp.appearance.vignetting = 0.5;
        let s = synth::generate(&sp, 4242, k);
        let (m, t, sc) = measure(&rgb(&s.image), &s.truth, &Params::default());
        assert!(sc.flat_field_ramp.is_some());
        assert!(
            (m - t).abs() <= 0.05 * t || !sc.qc.is_ok(),
            "{plate:?}: {m:.3} vs {t:.3}, qc {}",
            sc.qc.label()
        );
    }
}

/// "The crop box lies entirely on the plate" was reported as `status = ok` with Ra_c 179 px: a
/// box given above the face must fail its quality checks instead.
#[test]
fn a_crop_on_the_plate_fails_its_checks() {
    let s = synth::generate(&params(2.78, PlateChoice::Light), 77, 0);
    let top = s
        .truth
        .top_rows
        .iter()
        .flatten()
        .cloned()
        .fold(f64::INFINITY, f64::min);
    let (x0, x1) = s.truth.eval_x;
    let p = Params {
        crop: section::CropMode::Fixed(section::CropBox {
            x0,
            y0: 0,
            x1,
            y1: (top - 40.0) as u32,
        }),
        ..Default::default()
    };
    match section::score(&rgb(&s.image), &p, Some(7.5)) {
        Err(_) => {}
        Ok(sc) => assert!(sc.qc.failure.is_some(), "qc {}", sc.qc.label()),
    }
}

/// Calibration typed in mm (0.0075) or far too large (7500): a 5.4 mm stalk becomes 5 µm or
/// 5 m wide, and the row warns; the right value (7.5) does not.
#[test]
fn implausible_calibrations_warn() {
    let s = synth::generate(&params(2.78, PlateChoice::Dark), 78, 0);
    for (u, warn) in [(7.5, false), (0.0075, true), (7500.0, true)] {
        let sc = section::score(&rgb(&s.image), &Params::default(), Some(u)).unwrap();
        assert_eq!(
            sc.qc.label().contains("calibration implausible"),
            warn,
            "{u}: {}",
            sc.qc.label()
        );
    }
}

/// The quality checks leave the existing, clean sections alone: `qc = ok` on the first family.
#[test]
fn clean_sections_are_qc_ok() {
    for (k, plate) in [PlateChoice::Dark, PlateChoice::Light]
        .into_iter()
        .enumerate()
    {
        let s = synth::generate(&params(6.03, plate), 79, k);
        let sc = section::score(&rgb(&s.image), &Params::default(), Some(7.5)).unwrap();
        assert!(sc.qc.is_ok(), "{plate:?}: {}", sc.qc.label());
        assert!(sc.qc.contrast_de.unwrap() > 10.0);
    }
}

/// Section `i` of the issue's edge cases (`synth --family issue`, seed 13, JPEG q90), scored
/// with the true crop box (as the issue's figures were: the generator's evaluation columns,
/// from 48 px above the face's highest point to 64 px below its lowest) or the automatic crop.
/// Returns the condition, the section and (relative error against the truth over the measured
/// columns, the score) or the error message.
fn issue_one(
    i: usize,
    truth_crop: bool,
) -> (
    synth::Condition,
    synth::Section,
    Result<(f64, section::SectionScore), String>,
) {
    let (sp, d) = synth::issue_params(&SynthParams::default(), 13, i);
    let s = synth::generate(&sp, 13, i);
    let bytes = synth::encode(&s.image, synth::Format::Jpeg, 90, sp.um_per_px).unwrap();
    let img = image::load_from_memory(&bytes).unwrap();
    let mut p = Params::default();
    if truth_crop {
        let (x0, x1) = s.truth.eval_x;
        let (top, bot) = s
            .truth
            .face_rows(x0 as usize, x1 as usize)
            .expect("stalk in the evaluated columns");
        p.crop = section::CropMode::Fixed(section::CropBox {
            x0,
            y0: (top - 48.0).max(0.0) as u32,
            x1,
            y1: ((bot + 64.0) as u32).min(sp.height),
        });
    }
    let r = section::score(&img, &p, Some(sp.um_per_px))
        .map(|sc| {
            let t = s
                .truth
                .ra_c_over(sc.crop.x0 as usize, sc.crop.x1 as usize)
                .expect("crop inside the stalk");
            ((sc.roughness.ra_c_px - t) / t, sc)
        })
        .map_err(|e| e.to_string());
    (d.condition, s, r)
}

/// The issue's bar on one edge case: within 5 % of the truth, or flagged, or failed.
fn within_or_flagged(what: &str, r: &Result<(f64, section::SectionScore), String>) {
    if let Ok((err, sc)) = r {
        assert!(
            err.abs() <= 0.05 || !sc.qc.is_ok(),
            "{what}: {:+.1} % with qc ok",
            100.0 * err
        );
    }
}

/// Issue 13's edge case "strong illumination gradient plus vignetting (brightness ramps by up to
/// 80 % across the frame, vignetting 0.5)", reported +390 % with `status = ok`: on generated
/// sections with exactly that light (the optics family: irradiance falling by 80 % along a
/// random direction times a vignetting fall-off to 0.5 at the corners), dark and light plates,
/// the true crop box given. The flat-field correction is fitted and applied, and each section
/// is within 5 % with `qc = ok` (`CUTFACE_ROBUST_FAMILY=issue` in the robustness bench: 20 of
/// 20 over five seeds).
#[test]
fn issue_edge_case_ramp_of_80_percent_with_vignetting() {
    use rayon::prelude::*;
    [0usize, 3, 6, 9].into_par_iter().for_each(|i| {
        let (c, _, r) = issue_one(i, true);
        assert_eq!(c, synth::Condition::IssueRamp);
        let (err, sc) = r.unwrap_or_else(|e| panic!("#{i}: {e}"));
        assert!(
            sc.flat_field_ramp.is_some(),
            "#{i}: no flat-field correction"
        );
        assert!(
            err.abs() <= 0.05 && sc.qc.is_ok(),
            "#{i}: {:+.1} %, qc {}",
            100.0 * err,
            sc.qc.label()
        );
    });
}

/// Issue 13's edge case "a stalk barely distinguishable from a light plate (the tissue is pale
/// and the plate near-white)", reported +683 % with `status = ok`: pale low-chroma tissue on a
/// near-white plate 4–9 ΔE76 from it, the true crop box given. Each section is within 5 % of its
/// truth or flagged (`low contrast ΔE x` below ΔE 6); none is more than 5 % off with `qc = ok`.
#[test]
fn issue_edge_case_pale_tissue_on_a_near_white_plate() {
    use rayon::prelude::*;
    [1usize, 4, 7, 10].into_par_iter().for_each(|i| {
        let (c, _, r) = issue_one(i, true);
        assert_eq!(c, synth::Condition::IssuePale);
        within_or_flagged(&format!("#{i}"), &r);
        if let Ok((_, sc)) = &r {
            let de = sc.qc.contrast_de.expect("contrast measured");
            assert!(de < 12.0, "#{i}: ΔE {de:.1} is not a low-contrast plate");
            if de < 6.0 {
                assert!(sc.qc.label().contains("low contrast"), "{}", sc.qc.label());
            }
        }
    });
}

/// Issue 13's edge case "a 200×150 px image", reported +113 % with `status = ok`: the same
/// field of view at 40 µm/px, the true crop box given. The σ = 5 px blur removes much of the
/// roughness of a face ~100 px wide, so the row must be scored with the `small image` flag (or
/// refused), never `qc = ok` off by more than 5 %.
#[test]
fn issue_edge_case_a_200_by_150_px_image() {
    for i in [2usize, 5] {
        let (c, s, r) = issue_one(i, true);
        assert_eq!(c, synth::Condition::IssueSmall);
        assert_eq!((s.truth.width, s.truth.height), (200, 150));
        within_or_flagged(&format!("#{i}"), &r);
        if let Ok((_, sc)) = &r {
            assert!(sc.qc.label().contains("small image"), "{}", sc.qc.label());
        }
    }
}

/// Issue 13's edge case "with the automatic crop the low-contrast section's crop box lies
/// entirely on the plate (Ra_c 179 px against 3.0, tilt 39°)": the pale-tissue sections with the
/// automatic crop. Each is refused (`no stalk found`), failed by a check, or scored with a crop
/// that holds the true face in at least 90 % of its columns — and then within 5 % or flagged.
#[test]
fn issue_edge_case_automatic_crop_on_a_low_contrast_section() {
    use rayon::prelude::*;
    let scored: usize = [1usize, 4, 7, 10]
        .into_par_iter()
        .map(|i| {
            let (c, s, r) = issue_one(i, false);
            assert_eq!(c, synth::Condition::IssuePale);
            let Ok((_, sc)) = &r else { return 0 };
            if sc.qc.failure.is_some() {
                return 0;
            }
            let cols = &s.truth.top_rows[sc.crop.x0 as usize..sc.crop.x1 as usize];
            let inside = cols
                .iter()
                .flatten()
                .filter(|r| **r >= sc.crop.y0 as f64 && **r < sc.crop.y1 as f64)
                .count();
            assert!(
                inside as f64 >= 0.9 * cols.len() as f64,
                "#{i}: the crop {:?} holds the face in {inside} of {} columns (qc {})",
                sc.crop,
                cols.len(),
                sc.qc.label()
            );
            assert!(sc.roughness.ra_c_px < 20.0 && sc.roughness.tilt_deg.abs() < 10.0);
            within_or_flagged(&format!("#{i}"), &r);
            1
        })
        .sum();
    // Seed 13: sections 4 and 10 are scored (ΔE 6.5 and 5.7), 1 and 7 refused (ΔE 4.5).
    assert!(scored >= 2, "only {scored} of 4 scored");
}
