//! The image path (particles → coverage → image → `section::score`) against the exact top
//! envelope of the discs, on generated stalks with a known face.
//!
//! The per-column and Ra_c checks run the section pipeline with its smoothing off (σ = 0,
//! no opening/closing, integer scanline) and a fixed crop over the inner 80 % of the stalk, so
//! that they test the renderer's geometry; with the default σ = 5 px and 3 px closing the pipeline rounds the
//! cusps between particles (as it does on photos), which the last test bounds and reports.

use super::stalk::{self, Sphere};
use cutface::render::{self, Axis, End, FragmentParams, Look, View, ViewParams};
use cutface::section::{self, CropBox, CropMode, Params, SectionScore};
use cutface::synth::appearance::Plate;

/// The section parameters with the pipeline's smoothing switched off and the study's integer
/// scanline (the sub-pixel refinement interpolates along the column, which on a near-vertical
/// disc edge is not the column-centre envelope).
fn exact_params() -> Params {
    let mut p = Params::default();
    p.blur.sigma_px = 0.0;
    p.morph.radius_px = 0;
    p.edge = cutface::section::scanline::Edge::Pixel;
    p
}

/// A crop over the inner `frac` of the stalk's width (rows: the whole image).
fn inner_crop(v: &View, frac: f64) -> CropMode {
    let cols: Vec<usize> = (0..v.envelope_px.len())
        .filter(|&i| v.envelope_px[i].is_some())
        .collect();
    let (a, b) = (cols[0] as f64, *cols.last().unwrap() as f64 + 1.0);
    let m = 0.5 * (1.0 - frac) * (b - a);
    CropMode::Fixed(CropBox {
        x0: (a + m) as u32,
        y0: 0,
        x1: (b - m) as u32,
        y1: v.coverage.height(),
    })
}

fn view(s: &[Sphere], um_per_px: f64, az: f64, end: End) -> View {
    let p = stalk::particles(s);
    let piece = render::pieces(&p, Some(Axis::Z), &[end], &FragmentParams::default())
        .remove(0)
        .unwrap();
    let vp = ViewParams {
        um_per_px,
        azimuth_deg: az,
        ..ViewParams::default()
    };
    render::render_piece(&p, &piece, &vp).unwrap()
}

/// Scores the plain-look image of `v`; returns the score and, per profile column, (image
/// height, exact envelope height), both px upward from the image bottom.
/// Per profile column: (image height, exact envelope height).
type Columns = Vec<(Option<f64>, Option<f64>)>;

fn score(v: &View, params: &Params) -> (SectionScore, Columns) {
    score_look(v, params, Look::Plain)
}

fn score_look(v: &View, params: &Params, look: Look) -> (SectionScore, Columns) {
    let img = image::DynamicImage::ImageRgb8(render::picture(&v.coverage, look, Plate::Dark, 0));
    let sc = section::score(&img, params, Some(v.um_per_px)).unwrap();
    let h = v.coverage.height() as f64;
    let pr = &sc.profile;
    let cols = (0..pr.len())
        .map(|k| {
            (
                pr.valid[k].then_some(pr.heights_px[k]),
                v.envelope_px[pr.x0 + k].map(|e| h - e),
            )
        })
        .collect();
    (sc, cols)
}

fn ra(v: impl Iterator<Item = Option<f64>>) -> f64 {
    let y: Vec<f64> = v.flatten().collect();
    cutface::roughness::ra_c(&y)
}

/// Asserts every column within 1 px and Ra_c within 5 %; returns (Ra_c image, Ra_c exact) px.
fn check_geometry(name: &str, v: &View) -> (f64, f64) {
    let mut params = exact_params();
    params.crop = inner_crop(v, 0.8);
    let (sc, cols) = score(v, &params);
    for (k, (g, w)) in cols.iter().enumerate() {
        let (g, w) = (
            g.unwrap_or_else(|| panic!("{name}: column {k} invalid")),
            w.unwrap(),
        );
        assert!(
            (g - w).abs() <= 1.0,
            "{name}: column {}: image {g} vs exact {w:.3}",
            sc.profile.x0 + k
        );
    }
    let (ri, re) = (ra(cols.iter().map(|c| c.0)), ra(cols.iter().map(|c| c.1)));
    assert!(
        (ri - re).abs() <= 0.05 * re,
        "{name}: Ra_c image {ri:.4} vs exact {re:.4} px"
    );
    assert!(
        (sc.roughness.ra_c_px - ri).abs() < 1e-9,
        "{name}: the score's Ra_c is the profile's"
    );
    (ri, re)
}

const R_STALK: f64 = 1.5e-3;
const R_PART: f64 = 0.15e-3;

fn cylinder() -> Vec<Sphere> {
    stalk::packed_cylinder(R_STALK, 4e-3, R_PART, 0.1, 0.05, 7)
}

#[test]
fn flat_cut_matches_the_exact_envelope() {
    let s = stalk::cut(&cylinder(), |_, _| 3.0e-3);
    let (ri, re) = check_geometry("flat", &view(&s, 5.0, 0.0, End::Min));
    assert!(re > 1.0, "the face has relief: Ra_c {re} px");
    let _ = ri;
}

#[test]
fn stepped_face_matches_the_exact_envelope() {
    // Left half cut 0.4 mm (80 px) lower than the right half.
    let s = stalk::cut(&cylinder(), |x, _| if x < 0.0 { 2.6e-3 } else { 3.0e-3 });
    let (_, re) = check_geometry("step", &view(&s, 5.0, 0.0, End::Min));
    // A two-level profile of step 80 px has Ra_c ≈ 40 px (half the step).
    assert!((30.0..50.0).contains(&re), "Ra_c {re}");
}

#[test]
fn protruding_particle_matches_the_exact_envelope() {
    let mut s = stalk::cut(&cylinder(), |_, _| 3.0e-3);
    // One particle resting on the face near the axis, touching the highest particle there.
    let top = s
        .iter()
        .filter(|p| p.c[0].hypot(p.c[1]) < 0.3e-3)
        .max_by(|a, b| a.c[2].total_cmp(&b.c[2]))
        .copied()
        .unwrap();
    s.push(Sphere {
        c: [top.c[0], top.c[1], top.c[2] + top.r + R_PART * 0.98],
        r: R_PART,
    });
    let v = view(&s, 5.0, 0.0, End::Min);
    let (_, re) = check_geometry("protruding", &v);
    let flat = view(&stalk::cut(&cylinder(), |_, _| 3.0e-3), 5.0, 0.0, End::Min);
    let (_, re_flat) = check_geometry("flat", &flat);
    assert!(
        re > re_flat,
        "the protrusion raises Ra_c: {re} vs {re_flat}"
    );
}

#[test]
fn two_scales_give_the_same_ra_c_in_um() {
    let s = stalk::cut(&cylinder(), |_, _| 3.0e-3);
    // The same physical crop (the inner 80 % of the stalk) at both scales.
    let mut out = Vec::new();
    for um in [5.0, 2.5] {
        let v = view(&s, um, 0.0, End::Min);
        let mut params = exact_params();
        params.crop = inner_crop(&v, 0.8);
        let (sc, cols) = score(&v, &params);
        out.push((sc.roughness.ra_c_px * um, ra(cols.iter().map(|c| c.1)) * um));
    }
    let (a, b) = (out[0].0, out[1].0);
    assert!(
        (a - b).abs() <= 0.05 * b,
        "Ra_c {a:.3} µm at 5 µm/px vs {b:.3} µm at 2.5 µm/px"
    );
    // And the exact envelopes agree to well under that.
    assert!((out[0].1 - out[1].1).abs() <= 0.02 * out[1].1, "{out:?}");
}

#[test]
fn detached_top_and_chip_are_not_part_of_the_face() {
    let cyl = cylinder();
    let bottom = stalk::cut(&cyl, |_, _| 3.0e-3);
    let mut all = bottom.clone();
    // The cut-off top: a gap of 0.1 mm (≫ the contact tolerance) above the face.
    all.extend(
        cyl.iter()
            .filter(|p| p.c[2] > 3.0e-3 + 4.0 * R_PART + 0.1e-3)
            .copied(),
    );
    // A chip hovering 0.05 mm above the face, attached to nothing.
    let top = bottom.iter().map(|p| p.c[2] + p.r).fold(0.0, f64::max);
    all.push(Sphere {
        c: [0.0, 0.0, top + 0.05e-3 + R_PART],
        r: R_PART,
    });
    all.push(Sphere {
        c: [2.0 * R_PART, 0.0, top + 0.05e-3 + R_PART],
        r: R_PART,
    });
    let p = stalk::particles(&all);
    let piece = render::pieces(&p, Some(Axis::Z), &[End::Min], &FragmentParams::default())
        .remove(0)
        .unwrap();
    assert_eq!(
        piece.fragment.indices,
        (0..bottom.len()).collect::<Vec<_>>()
    );
    assert!(!piece.fragment.reaches_other_end);
    let a = view(&all, 5.0, 0.0, End::Min);
    let b = view(&bottom, 5.0, 0.0, End::Min);
    assert_eq!(a.coverage, b.coverage);
    // The top piece, as seen from its own clamp.
    let top_piece = render::pieces(&p, Some(Axis::Z), &[End::Max], &FragmentParams::default())
        .remove(0)
        .unwrap();
    // Everything but the bottom piece and the two loose spheres, less the 6-sphere fragment
    // touching the top end: under 1 % of the particles, it is a chip, not part of the piece
    // held by the clamp (issue 13: the retained piece is the large fragment at that end).
    assert_eq!(
        top_piece.fragment.indices.len(),
        all.len() - bottom.len() - 2 - 6
    );
}

#[test]
fn azimuths_of_a_symmetric_face_agree() {
    // A 4-fold symmetric stalk: one quadrant of the packing, turned by 0°, 90°, 180°, 270°.
    let q: Vec<Sphere> = stalk::cut(&cylinder(), |_, _| 3.0e-3)
        .into_iter()
        .filter(|p| p.c[1] >= 0.0 && p.c[0] > 0.0)
        .collect();
    let mut s = Vec::new();
    for k in 0..4 {
        let (c, si) = match k {
            0 => (1.0, 0.0),
            1 => (0.0, 1.0),
            2 => (-1.0, 0.0),
            _ => (0.0, -1.0),
        };
        s.extend(q.iter().map(|p| Sphere {
            c: [c * p.c[0] - si * p.c[1], si * p.c[0] + c * p.c[1], p.c[2]],
            r: p.r,
        }));
    }
    let mut ras = Vec::new();
    for az in [0.0, 90.0, 180.0, 270.0] {
        let v = view(&s, 5.0, az, End::Min);
        let (sc, _) = score(&v, &Params::default());
        ras.push(sc.roughness.ra_c_px);
    }
    for r in &ras {
        assert!((r - ras[0]).abs() <= 1e-6 * ras[0].max(1.0), "{ras:?}");
    }
}

#[test]
fn base_at_max_is_the_same_view_turned_over() {
    // Turning the stalk 180° about x puts the base at the top; `--base max` turns it back.
    let s = stalk::cut(&cylinder(), |_, _| 3.0e-3);
    let t: Vec<Sphere> = s
        .iter()
        .map(|p| Sphere {
            c: [p.c[0], -p.c[1], 10e-3 - p.c[2]],
            r: p.r,
        })
        .collect();
    let a = view(&s, 5.0, 30.0, End::Min);
    let b = view(&t, 5.0, 30.0, End::Max);
    assert_eq!(a.coverage.dimensions(), b.coverage.dimensions());
    let d = a
        .coverage
        .pixels()
        .zip(b.coverage.pixels())
        .map(|(x, y)| (x.0[0] - y.0[0]).abs())
        .fold(0.0, f32::max);
    assert!(d < 1e-3, "max coverage difference {d}");
}

#[test]
fn default_pipeline_smoothing_is_bounded() {
    // With σ = 5 px and the 3 px closing the pipeline fills the cusps between particles a
    // little (image above the exact envelope on average) and lowers Ra_c; at 30 px particle
    // radius that costs < 15 % (measured: −6.7 % at 5 µm/px, −2.1 % at 2.5 µm/px, seed 7).
    // The microscope look (streaks, shading, defocus, noise) stays within the same bound.
    let s = stalk::cut(&cylinder(), |_, _| 3.0e-3);
    for (um, look) in [
        (5.0, Look::Plain),
        (2.5, Look::Plain),
        (5.0, Look::Microscope),
        (2.5, Look::Microscope),
    ] {
        let v = view(&s, um, 0.0, End::Min);
        let (sc, cols) = score_look(&v, &Params::default(), look);
        let re = ra(cols.iter().map(|c| c.1));
        let ri = sc.roughness.ra_c_px;
        assert!(
            ri < re && ri > 0.85 * re,
            "{um} µm/px: Ra_c image {ri:.3} vs exact {re:.3}"
        );
        let mean: f64 = cols
            .iter()
            .filter_map(|(g, w)| Some(g.as_ref()? - w.as_ref()?))
            .sum::<f64>()
            / cols.len() as f64;
        eprintln!("{look:?} {um} µm/px: Ra_c image {ri:.3} px, exact {re:.3} px, mean offset {mean:.3} px");
        assert!(mean.abs() < 1.0, "mean offset {mean}");
    }
}
