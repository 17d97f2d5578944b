//! Synthetic stereo-microscope sections with a known face profile.
//!
//! The scene, in the stalk's own frame (u across, v down, px; equal to image coordinates when the
//! stalk is not rotated): a stalk of width `D` whose sides are vertical lines and whose top is
//! `top(u) = v_face − p(u) − tilt(u) + corner(u) + chunk(u) − strand(u)`, where
//!
//! * `p(u)` is the face roughness — a sum of random sinusoids at wavelengths from
//!   `min_wavelength_px` (default 200) to half the face width (longer waves would be form, not roughness), plus a little fine texture (15–60 px,
//!   1.5 % of the variance) — scaled so that its Ra_c over the nominal evaluation columns equals
//!   the requested value. The method's σ = 5 px image blur passes a fraction exp(−2π²σ²/λ²) of a
//!   wave of length λ (98.8 % at 200 px, 96.6 % at 120 px, 76 % at 40 px): roughness finer than
//!   the blur is invisible to the method by design, so the default truth is one it can measure;
//! * `corner(u)` rounds the two top corners with radius `rc`;
//! * the optional defects: `tilt` (H3 oblique cut, 6–12°), `strand` (H2, a narrow uncut strand
//!   standing 250–600 µm above the face), `chunk` (H1, a missing piece 12–22 % of the width at a
//!   corner, 500–1200 µm deep).
//!
//! The stalk is rotated by a small angle about the image centre, rasterised with exact-enough
//! anti-aliasing (4×4 samples at edges), detached fragments float above the face, dust specks lie
//! on the plate, a scale bar is burned in, and the appearance model makes the photo.
//!
//! The ground truth is the true top boundary per image column (continuous rows, at column
//! centres) and the Ra_c over the *nominal evaluation columns*: the visible stalk inset by 12 %
//! of its visible width on each side (the automatic crop's rule, [`EVAL_INSET`]).

use super::appearance::{render_with_marks, Appearance, Coverage, Mark, Plate};
use crate::roughness::ra_c;
use image::{Luma, Rgb, RgbImage};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};
use serde::{Deserialize, Serialize};

/// Inset of the nominal evaluation columns from the stalk's visible side edges, fraction of the
/// visible width — the default of the automatic crop (`CropParams::inset_frac`).
pub const EVAL_INSET: f64 = 0.12;

/// Which plate each section gets.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum PlateChoice {
    /// Every section on a dark plate (default).
    #[default]
    Dark,
    /// Every section on a light plate.
    Light,
    /// Alternating: even indices dark, odd light.
    Mixed,
}

/// Probabilities of planting each failure mode in a section (0 = never, 1 = always).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
pub struct DefectPlan {
    /// H1 tip breakage.
    pub h1: f64,
    /// H2 incomplete cut (a strand).
    pub h2: f64,
    /// H3 oblique cut.
    pub h3: f64,
}

/// Parameters of the generator. Lengths in image px unless the name says otherwise.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SynthParams {
    /// Image width (default 1600).
    pub width: u32,
    /// Image height (default 1200).
    pub height: u32,
    /// Calibration written to the sidecar, µm/px (default 5).
    pub um_per_px: f64,
    /// Target Ra_c of the face roughness, px (default 2.78, the study's modular tool).
    pub ra_px: f64,
    /// Standard deviation of the per-section Ra_c around `ra_px`, px (default 0).
    pub ra_sd_px: f64,
    /// Plate choice (default dark).
    pub plate: PlateChoice,
    /// Stalk width range, fraction of the image width (default 0.55–0.70).
    pub stalk_width_frac: (f64, f64),
    /// Corner radius range (default 35–80).
    pub corner_radius_px: (f64, f64),
    /// Face row range, fraction of the image height (default 0.22–0.34).
    pub face_row_frac: (f64, f64),
    /// Shortest wavelength of the face's main roughness, px (default 200; the σ = 5 px image
    /// blur passes exp(−2π²σ²/λ²) = 98.8 % of it, so the truth is measurable by the method).
    pub min_wavelength_px: f64,
    /// Largest rotation of the stalk, degrees; each section draws uniformly in ±this (default 0).
    pub rotation_deg: f64,
    /// Dust specks on the plate (default 0).
    pub dust: usize,
    /// Burn in a 1 mm scale bar (default false).
    pub scale_bar: bool,
    /// Detached fragments floating above the face (default 0).
    pub fragments: usize,
    /// Push the stalk over the left or right image border (default false).
    pub border_contact: bool,
    /// Failure modes to plant.
    pub defects: DefectPlan,
    /// Appearance template (the plate is set per section).
    pub appearance: Appearance,
    /// Render with the physical optics family instead of `appearance` (default None).
    pub optics: Option<super::optics::Optics>,
}

impl Default for SynthParams {
    fn default() -> Self {
        SynthParams {
            width: 1600,
            height: 1200,
            um_per_px: 5.0,
            ra_px: 2.78,
            ra_sd_px: 0.0,
            plate: PlateChoice::Dark,
            stalk_width_frac: (0.55, 0.70),
            corner_radius_px: (35.0, 80.0),
            face_row_frac: (0.22, 0.34),
            min_wavelength_px: 200.0,
            rotation_deg: 0.0,
            dust: 0,
            scale_bar: false,
            fragments: 0,
            border_contact: false,
            defects: DefectPlan::default(),
            appearance: Appearance::default(),
            optics: None,
        }
    }
}

impl SynthParams {
    /// Checks the parameters (errors name the parameter).
    pub fn validate(&self) -> crate::Result<()> {
        use crate::Error;
        if self.width < 150 || self.height < 110 {
            return Err(Error::param(
                "width/height",
                "sections must be at least 150×110 px",
            ));
        }
        if (self.width as u64) * (self.height as u64) > 100_000_000 {
            return Err(Error::param("width/height", "at most 100 megapixels"));
        }
        if !(self.um_per_px > 0.0 && self.um_per_px.is_finite()) {
            return Err(Error::param("um_per_px", "must be positive"));
        }
        if !(self.ra_px > 0.0 && self.ra_px < 200.0) {
            return Err(Error::param(
                "ra_px",
                format!("must lie in (0, 200) px, got {}", self.ra_px),
            ));
        }
        if self.ra_sd_px.is_nan() || self.ra_sd_px < 0.0 {
            return Err(Error::param("ra_sd_px", "must be ≥ 0"));
        }
        if self.min_wavelength_px.is_nan() || self.min_wavelength_px < 10.0 {
            return Err(Error::param("min_wavelength_px", "must be at least 10 px"));
        }
        if !(0.0..=10.0).contains(&self.rotation_deg) {
            return Err(Error::param("rotation_deg", "must lie in [0, 10]"));
        }
        for (k, v) in [
            ("h1", self.defects.h1),
            ("h2", self.defects.h2),
            ("h3", self.defects.h3),
        ] {
            if !(0.0..=1.0).contains(&v) {
                return Err(Error::param(
                    format!("defect rate {k}"),
                    "must lie in [0, 1]",
                ));
            }
        }
        Ok(())
    }
}

/// Which failure modes a section really has.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
pub struct TrueDefects {
    /// H1 tip breakage planted.
    pub h1: bool,
    /// H2 strand planted.
    pub h2: bool,
    /// H3 oblique cut planted.
    pub h3: bool,
}

/// The ground truth of one generated section (written as the JSON sidecar).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Truth {
    /// Index of the section in its set.
    pub index: usize,
    /// The set's seed.
    pub seed: u64,
    /// Image size.
    pub width: u32,
    /// Image size.
    pub height: u32,
    /// Calibration, µm/px.
    pub um_per_px: f64,
    /// Plate.
    pub plate: Plate,
    /// Requested Ra_c of the face roughness, px.
    pub target_ra_px: f64,
    /// True Ra_c over the evaluation columns (the image's profile: includes rotation and any
    /// planted defect), px.
    pub ra_c_px: f64,
    /// The same in µm.
    pub ra_c_um: f64,
    /// Rotation of the stalk, degrees.
    pub rotation_deg: f64,
    /// Tilt of the face in the stalk frame (H3), degrees.
    pub face_tilt_deg: f64,
    /// Tilt of the true profile's least-squares line over the evaluation columns in the image
    /// (heights upward; rotation, face tilt and the roughness's own slope together), degrees.
    pub tilt_deg: f64,
    /// Face extent (between the corner roundings), image columns, half-open.
    pub face_x: (u32, u32),
    /// Nominal evaluation columns (visible stalk inset by [`EVAL_INSET`]; a broken tip ends them
    /// 3 % of the width inside its edge), half-open.
    pub eval_x: (u32, u32),
    /// Planted failure modes.
    pub defects: TrueDefects,
    /// True top boundary per image column (image rows, continuous, at the column centre);
    /// `None` where the column has no stalk.
    pub top_rows: Vec<Option<f64>>,
}

impl Truth {
    /// True Ra_c (px) over image columns `[x0, x1)` — to compare with a measurement made over
    /// exactly those columns. `None` if any of them has no stalk.
    pub fn ra_c_over(&self, x0: usize, x1: usize) -> Option<f64> {
        let v: Option<Vec<f64>> = self
            .top_rows
            .get(x0..x1)?
            .iter()
            .map(|t| t.map(|y| -y))
            .collect();
        v.filter(|v| !v.is_empty()).map(|v| ra_c(&v))
    }
    /// The rows (px, down) of the face's highest and lowest point over columns `[x0, x1)`, for
    /// a crop box made from the truth; `None` if no column there has stalk.
    pub fn face_rows(&self, x0: usize, x1: usize) -> Option<(f64, f64)> {
        let rows = self.top_rows.get(x0..x1)?.iter().flatten();
        let top = rows.clone().cloned().fold(f64::INFINITY, f64::min);
        let bot = rows.cloned().fold(0.0, f64::max);
        top.is_finite().then_some((top, bot))
    }
}

/// A generated section: the photo and its truth.
#[derive(Debug, Clone)]
pub struct Section {
    /// The photo.
    pub image: RgbImage,
    /// The ground truth.
    pub truth: Truth,
}

/// Seed of section `index` of a set with `seed` (SplitMix64 of both).
pub fn section_seed(seed: u64, index: usize) -> u64 {
    let mut z = seed.wrapping_add(0x9E37_79B9_7F4A_7C15u64.wrapping_mul(index as u64 + 1));
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// Sampled top curve of the stalk in its own frame.
struct TopCurve {
    u0: f64,
    du: f64,
    v: Vec<f64>,
    /// Per 1-px cell from u0: (min, max) of v.
    cells: Vec<(f64, f64)>,
    ul: f64,
    ur: f64,
}

impl TopCurve {
    fn at(&self, u: f64) -> f64 {
        if u < self.ul || u > self.ur {
            return f64::INFINITY;
        }
        let t = ((u - self.u0) / self.du).clamp(0.0, (self.v.len() - 1) as f64);
        let i = (t as usize).min(self.v.len() - 2);
        let f = t - i as f64;
        self.v[i] * (1.0 - f) + self.v[i + 1] * f
    }
    fn range(&self, a: f64, b: f64) -> (f64, f64) {
        let c0 = ((a - self.u0).floor().max(0.0)) as usize;
        let c1 = (((b - self.u0).floor().max(0.0)) as usize).min(self.cells.len() - 1);
        let mut r = (f64::INFINITY, f64::NEG_INFINITY);
        for c in c0.min(self.cells.len() - 1)..=c1 {
            r.0 = r.0.min(self.cells[c].0);
            r.1 = r.1.max(self.cells[c].1);
        }
        r
    }
}

/// The roughness as sinusoids (wavenumber, phase, amplitude): 12 main components at
/// log-uniform wavelengths in [`lmin`, max(face/2, 1.5·lmin)], then 16 fine ones (15–60 px) whose
/// total variance is 1.5 % of the main part's variance *as realised over the evaluation columns*
/// `cols` (a sum of a few waves over a short window can be far from its ensemble variance).
fn roughness_components(
    rng: &mut ChaCha8Rng,
    face_w: f64,
    lmin: f64,
    cols: &[f64],
) -> Vec<(f64, f64, f64)> {
    let mut comps = Vec::new();
    let lmax = (0.5 * face_w).max(1.5 * lmin);
    for _ in 0..12 {
        let lam = (lmin.ln() + rng.gen::<f64>() * (lmax.ln() - lmin.ln())).exp();
        let amp = (lam / lmax).powf(0.6) * (0.5 + rng.gen::<f64>());
        comps.push((
            2.0 * std::f64::consts::PI / lam,
            rng.gen_range(0.0..std::f64::consts::TAU),
            amp,
        ));
    }
    let main: Vec<f64> = cols.iter().map(|u| eval_comps(&comps, *u)).collect();
    let mean = main.iter().sum::<f64>() / main.len().max(1) as f64;
    let var = main.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / main.len().max(1) as f64;
    let n_fine = 16;
    let fine_amp = (0.015 * var / (n_fine as f64 / 2.0)).sqrt();
    for _ in 0..n_fine {
        let lam = rng.gen_range(15.0..60.0);
        comps.push((
            2.0 * std::f64::consts::PI / lam,
            rng.gen_range(0.0..std::f64::consts::TAU),
            fine_amp,
        ));
    }
    comps
}

fn eval_comps(comps: &[(f64, f64, f64)], u: f64) -> f64 {
    comps.iter().map(|(k, p, a)| a * (k * u + p).sin()).sum()
}

/// Generates section `index` of a set.
pub fn generate(p: &SynthParams, seed: u64, index: usize) -> Section {
    let s = section_seed(seed, index);
    let mut rng = ChaCha8Rng::seed_from_u64(s);
    let (w, h) = (p.width as f64, p.height as f64);
    let plate = match p.plate {
        PlateChoice::Dark => Plate::Dark,
        PlateChoice::Light => Plate::Light,
        PlateChoice::Mixed => {
            if index.is_multiple_of(2) {
                Plate::Dark
            } else {
                Plate::Light
            }
        }
    };
    // Geometry.
    let d = w * rng.gen_range(p.stalk_width_frac.0..=p.stalk_width_frac.1);
    // Corners stay outside the evaluation columns (radius ≤ 80 % of the inset).
    let rc = rng
        .gen_range(p.corner_radius_px.0..=p.corner_radius_px.1)
        .min(0.8 * EVAL_INSET * d);
    let xc = if p.border_contact {
        if rng.gen::<bool>() {
            d / 2.0 - rng.gen_range(40.0..120.0)
        } else {
            w - d / 2.0 + rng.gen_range(40.0..120.0)
        }
    } else {
        w / 2.0 + rng.gen_range(-0.04..0.04) * w
    };
    let (ul, ur) = (xc - d / 2.0, xc + d / 2.0);
    let v_face = h * rng.gen_range(p.face_row_frac.0..=p.face_row_frac.1);
    let theta = if p.rotation_deg > 0.0 {
        rng.gen_range(-p.rotation_deg..=p.rotation_deg).to_radians()
    } else {
        0.0
    };
    let target = if p.ra_sd_px > 0.0 {
        // Lognormal around ra_px with the requested SD (stays positive).
        let cv2 = (p.ra_sd_px / p.ra_px).powi(2);
        let sig = (1.0 + cv2).ln().sqrt();
        let mu = p.ra_px.ln() - sig * sig / 2.0;
        Normal::new(mu, sig).expect("finite").sample(&mut rng).exp()
    } else {
        p.ra_px
    };
    let truth_defects = TrueDefects {
        h1: rng.gen::<f64>() < p.defects.h1,
        h2: rng.gen::<f64>() < p.defects.h2,
        h3: rng.gen::<f64>() < p.defects.h3,
    };

    // Face extent (between the corner roundings) and nominal evaluation columns: the visible
    // stalk inset by EVAL_INSET of its visible width (the automatic crop's rule), in u (= image
    // columns when unrotated).
    let face_u = (
        ul.max(0.0) + if ul > 0.0 { rc } else { 0.0 },
        ur.min(w) - if ur < w { rc } else { 0.0 },
    );
    let tilt = if truth_defects.h3 {
        let a: f64 = rng.gen_range(6.0..12.0);
        if rng.gen::<bool>() {
            a
        } else {
            -a
        }
    } else {
        0.0
    };
    let um = p.um_per_px;
    let strand = truth_defects.h2.then(|| {
        let width = rng.gen_range(60.0..150.0) / um;
        let height = rng.gen_range(250.0..600.0) / um;
        let centre = face_u.0 + (face_u.1 - face_u.0) * rng.gen_range(0.2..0.8);
        (centre, width, height)
    });
    let chunk = truth_defects.h1.then(|| {
        let frac = rng.gen_range(0.12..0.22);
        let depth = rng.gen_range(500.0..1200.0) / um;
        // Break a side that is inside the frame.
        let left = if ul <= 0.0 {
            false
        } else if ur >= w {
            true
        } else {
            rng.gen::<bool>()
        };
        (left, frac * d, depth)
    });

    let vis = (ul.max(0.0), ur.min(w));
    let inset = EVAL_INSET * (vis.1 - vis.0);
    let mut eval_u = ((vis.0 + inset).ceil(), (vis.1 - inset).floor());
    // A broken tip ends the face further in: evaluate from 3 % of the width inside its edge
    // (the automatic crop's rule for a face end).
    if let Some((left, cw, _)) = chunk {
        let extra = 0.03 * (vis.1 - vis.0);
        if left {
            eval_u.0 = eval_u.0.max((ul + cw + extra).ceil());
        } else {
            eval_u.1 = eval_u.1.min((ur - cw - extra).floor());
        }
    }

    // Roughness p(u), scaled on column centres of the evaluation span.
    let cols: Vec<f64> = ((eval_u.0 as i64)..(eval_u.1 as i64))
        .map(|c| c as f64 + 0.5)
        .collect();
    let comps = roughness_components(&mut rng, face_u.1 - face_u.0, p.min_wavelength_px, &cols);
    let centres: Vec<f64> = ((eval_u.0 as i64)..(eval_u.1 as i64))
        .map(|c| eval_comps(&comps, c as f64 + 0.5))
        .collect();
    let scale = target / ra_c(&centres);

    let top_fn = |u: f64| -> f64 {
        let mut v = v_face - scale * eval_comps(&comps, u) - (u - xc) * tilt.to_radians().tan();
        let dist = (u - ul).min(ur - u);
        if dist < rc && ((u - ul < ur - u && ul > 0.0) || (u - ul >= ur - u && ur < w)) {
            let e = rc - dist;
            v += rc - (rc * rc - e * e).max(0.0).sqrt();
        }
        if let Some((left, cw, depth)) = chunk {
            let from_side = if left { u - ul } else { ur - u };
            let ramp = 0.3 * cw;
            if from_side < cw {
                let f = if from_side < cw - ramp {
                    1.0
                } else {
                    (cw - from_side) / ramp
                };
                v += depth * f;
            }
        }
        if let Some((c, sw, sh)) = strand {
            let x = (u - c) / (sw / 2.0);
            if x.abs() < 1.0 {
                // Rounded top, steep sides.
                v -= sh * (1.0 - x.powi(8)).sqrt();
            }
        }
        v
    };
    let du = 0.25;
    let u0 = ul - 2.0;
    let n = ((ur - ul + 4.0) / du).ceil() as usize + 1;
    let vs: Vec<f64> = (0..n)
        .map(|i| top_fn((u0 + i as f64 * du).clamp(ul, ur)))
        .collect();
    let ncell = ((ur - ul + 4.0).ceil() as usize) + 1;
    let mut cells = vec![(f64::INFINITY, f64::NEG_INFINITY); ncell];
    for (i, v) in vs.iter().enumerate() {
        let c = ((i as f64 * du).floor() as usize).min(ncell - 1);
        cells[c].0 = cells[c].0.min(*v);
        cells[c].1 = cells[c].1.max(*v);
    }
    let curve = TopCurve {
        u0,
        du,
        v: vs,
        cells,
        ul,
        ur,
    };

    // Rasterise the stalk (image → stalk frame: rotate by −θ about the image centre).
    let (cx, cy) = (w / 2.0, h / 2.0);
    let (ct, st) = (theta.cos(), theta.sin());
    let to_stalk = |x: f64, y: f64| {
        (
            cx + (x - cx) * ct + (y - cy) * st,
            cy - (x - cx) * st + (y - cy) * ct,
        )
    };
    let inside = |x: f64, y: f64| {
        let (u, v) = to_stalk(x, y);
        u >= ul && u <= ur && v >= curve.at(u)
    };
    let mut cov = Coverage::new(p.width, p.height);
    for y in 0..p.height {
        for x in 0..p.width {
            let (u, v) = to_stalk(x as f64 + 0.5, y as f64 + 0.5);
            let c = if u < ul - 1.5 || u > ur + 1.5 {
                0.0
            } else {
                let (lo, hi) = curve.range(u - 1.5, u + 1.5);
                let near_side = (u - ul).abs() < 1.5 || (u - ur).abs() < 1.5;
                if !near_side && v > hi + 1.5 {
                    1.0
                } else if !near_side && v < lo - 1.5 {
                    0.0
                } else {
                    let mut k = 0;
                    for sy in 0..4 {
                        for sx in 0..4 {
                            if inside(
                                x as f64 + (sx as f64 + 0.5) / 4.0,
                                y as f64 + (sy as f64 + 0.5) / 4.0,
                            ) {
                                k += 1;
                            }
                        }
                    }
                    k as f32 / 16.0
                }
            };
            cov.put_pixel(x, y, Luma([c as f32]));
        }
    }

    // True top boundary per image column: the boundary polyline mapped to the image.
    let to_image = |u: f64, v: f64| {
        (
            cx + (u - cx) * ct - (v - cy) * st,
            cy + (u - cx) * st + (v - cy) * ct,
        )
    };
    let mut top_rows: Vec<Option<f64>> = vec![None; p.width as usize];
    let mut pts: Vec<(f64, f64)> = Vec::with_capacity(curve.v.len());
    let mut u = ul;
    while u <= ur {
        pts.push(to_image(u, curve.at(u)));
        u += du;
    }
    for s in pts.windows(2) {
        let ((xa, ya), (xb, yb)) = (s[0], s[1]);
        let (lo, hi) = if xa <= xb { (xa, xb) } else { (xb, xa) };
        let c0 = (lo - 0.5).ceil().max(0.0) as i64;
        let c1 = ((hi - 0.5).floor() as i64).min(p.width as i64 - 1);
        for c in c0..=c1 {
            let xcen = c as f64 + 0.5;
            let t = if (xb - xa).abs() < 1e-12 {
                0.0
            } else {
                (xcen - xa) / (xb - xa)
            };
            let y = ya + t * (yb - ya);
            let slot = &mut top_rows[c as usize];
            *slot = Some(slot.map_or(y, |o: f64| o.min(y)));
        }
    }

    // Detached fragments above the face.
    let face_top = top_rows
        .iter()
        .flatten()
        .cloned()
        .fold(f64::INFINITY, f64::min);
    for _ in 0..p.fragments {
        let size = rng.gen_range(25.0..70.0);
        let gap = rng.gen_range(40.0..90.0);
        let fy = face_top - gap - size;
        if fy - size < 5.0 {
            continue;
        }
        let fx = rng.gen_range(ul.max(0.0) + size..ur.min(w) - size);
        let (a, b, rot): (f64, f64, f64) = (
            size,
            size * rng.gen_range(0.4..0.8),
            rng.gen_range(0.0..std::f64::consts::PI),
        );
        let harm: Vec<(f64, f64)> = (2..5)
            .map(|k| {
                (
                    rng.gen_range(0.0..0.12) / k as f64,
                    rng.gen_range(0.0..std::f64::consts::TAU),
                )
            })
            .collect();
        let r_at = |ang: f64| {
            1.0 + harm
                .iter()
                .enumerate()
                .map(|(k, (am, ph))| am * ((k as f64 + 2.0) * ang + ph).sin())
                .sum::<f64>()
        };
        let x0 = (fx - size * 1.5).max(0.0) as u32;
        let x1 = ((fx + size * 1.5) as u32).min(p.width);
        let y0 = (fy - size * 1.5).max(0.0) as u32;
        let y1 = ((fy + size * 1.5) as u32).min(p.height);
        for y in y0..y1 {
            for x in x0..x1 {
                let mut k = 0;
                for sy in 0..4 {
                    for sx in 0..4 {
                        let (dx, dy) = (
                            x as f64 + (sx as f64 + 0.5) / 4.0 - fx,
                            y as f64 + (sy as f64 + 0.5) / 4.0 - fy,
                        );
                        let (rx, ry) = (
                            dx * rot.cos() + dy * rot.sin(),
                            -dx * rot.sin() + dy * rot.cos(),
                        );
                        let ang = ry.atan2(rx);
                        if (rx / a).powi(2) + (ry / b).powi(2) <= r_at(ang).powi(2) {
                            k += 1;
                        }
                    }
                }
                if k > 0 {
                    let old = cov.get_pixel(x, y).0[0];
                    cov.put_pixel(x, y, Luma([old.max(k as f32 / 16.0)]));
                }
            }
        }
    }

    // Dust specks on the plate, away from the face contour.
    let mut marks = Vec::new();
    let mut tries = 0;
    while marks.len() < p.dust && tries < 100 * p.dust {
        tries += 1;
        let (x, y) = (rng.gen_range(0.0..w), rng.gen_range(0.0..h));
        let col = x as usize;
        let clear = match top_rows[col.min(top_rows.len() - 1)] {
            Some(t) => y < t - 30.0,
            None => true,
        };
        if !clear {
            continue;
        }
        let r: f64 = rng.gen_range(1.5..5.0);
        let n = (2.0 * r).ceil() as u32 + 2;
        let mc = Coverage::from_fn(n, n, |mx, my| {
            let (dx, dy) = (
                mx as f64 + 0.5 - n as f64 / 2.0,
                my as f64 + 0.5 - n as f64 / 2.0,
            );
            Luma([((r + 0.5 - (dx * dx + dy * dy).sqrt()).clamp(0.0, 1.0)) as f32])
        });
        let rgb = match plate {
            Plate::Dark => [
                rng.gen_range(120.0..200.0),
                rng.gen_range(110.0..180.0),
                rng.gen_range(90.0..150.0),
            ],
            Plate::Light => [
                rng.gen_range(40.0..100.0),
                rng.gen_range(35.0..90.0),
                rng.gen_range(30.0..80.0),
            ],
        };
        marks.push(Mark {
            x0: (x - n as f64 / 2.0) as i64,
            y0: (y - n as f64 / 2.0) as i64,
            coverage: mc,
            rgb,
        });
    }

    let app = Appearance {
        plate,
        ..p.appearance.clone()
    };
    let mut image = match &p.optics {
        Some(o) => super::optics::render(&cov, &marks, &top_rows, o, s),
        None => render_with_marks(&cov, &marks, &app, s),
    };
    if p.scale_bar {
        draw_scale_bar(&mut image, um, plate, (ul, ur));
    }

    let eval_x = (
        eval_u.0.max(0.0) as u32,
        (eval_u.1.max(0.0) as u32).min(p.width),
    );
    let face_x = (
        face_u.0.max(0.0).round() as u32,
        (face_u.1.round() as u32).min(p.width),
    );
    let mut t = Truth {
        index,
        seed,
        width: p.width,
        height: p.height,
        um_per_px: um,
        plate,
        target_ra_px: target,
        ra_c_px: 0.0,
        ra_c_um: 0.0,
        rotation_deg: theta.to_degrees(),
        face_tilt_deg: tilt,
        tilt_deg: 0.0,
        face_x,
        eval_x,
        defects: truth_defects,
        top_rows,
    };
    t.ra_c_px = t
        .ra_c_over(eval_x.0 as usize, eval_x.1 as usize)
        .unwrap_or(f64::NAN);
    t.ra_c_um = t.ra_c_px * um;
    let pts: Vec<(f64, f64)> = (eval_x.0 as usize..eval_x.1 as usize)
        .filter_map(|x| t.top_rows.get(x).copied().flatten().map(|y| (x as f64, -y)))
        .collect();
    if pts.len() >= 2 {
        t.tilt_deg = crate::roughness::fit_line(&pts).0.atan().to_degrees();
    }
    Section { image, truth: t }
}

/// Burns in a 1 mm scale bar with its label in a bottom corner clear of the stalk.
fn draw_scale_bar(img: &mut RgbImage, um_per_px: f64, plate: Plate, stalk: (f64, f64)) {
    let (w, h) = img.dimensions();
    let len = (1000.0 / um_per_px).round() as u32;
    let margin = 30;
    let colour = match plate {
        Plate::Dark => Rgb([245u8, 245, 245]),
        Plate::Light => Rgb([10u8, 10, 10]),
    };
    let right_x0 = w.saturating_sub(margin + len);
    let x0 = if (right_x0 as f64) > stalk.1 + 20.0 {
        right_x0
    } else if (margin + len) as f64 + 20.0 < stalk.0 {
        margin
    } else {
        return;
    };
    let y0 = h.saturating_sub(margin + 8);
    imageproc::drawing::draw_filled_rect_mut(
        img,
        imageproc::rect::Rect::at(x0 as i32, y0 as i32).of_size(len, 8),
        colour,
    );
    let font = ab_glyph::FontRef::try_from_slice(crate::plot::FONT_BYTES).expect("embedded font");
    let scale = 28.0;
    imageproc::drawing::draw_text_mut(
        img,
        colour,
        (x0 + len / 2) as i32 - 28,
        y0 as i32 - 34,
        scale,
        &font,
        "1 mm",
    );
}

#[cfg(test)]
mod tests {
    use super::*;

    fn small() -> SynthParams {
        SynthParams {
            width: 400,
            height: 300,
            ..Default::default()
        }
    }

    #[test]
    fn truth_hits_the_target_and_is_deterministic() {
        let p = small();
        let a = generate(&p, 5, 0);
        assert!(
            (a.truth.ra_c_px - p.ra_px).abs() < 1e-3 * p.ra_px,
            "{}",
            a.truth.ra_c_px
        );
        let b = generate(&p, 5, 0);
        assert_eq!(a.image, b.image);
        assert_eq!(a.truth, b.truth);
        let c = generate(&p, 5, 1);
        assert_ne!(a.image, c.image);
    }

    #[test]
    fn top_rows_match_the_coverage() {
        // With the plain appearance, green = plate + coverage × (tissue − plate), so the column
        // sum of coverage is the stalk's length in that column: height − true top row.
        let p = SynthParams {
            appearance: Appearance::plain(Plate::Dark),
            ..small()
        };
        let s = generate(&p, 1, 0);
        let (x0, x1) = s.truth.eval_x;
        let (bg, fg) = (27.0, 224.0);
        for x in x0..x1 {
            let t = s.truth.top_rows[x as usize].unwrap();
            let covered: f64 = (0..p.height)
                .map(|y| (s.image.get_pixel(x, y).0[1] as f64 - bg) / (fg - bg))
                .sum();
            assert!(
                (covered - (p.height as f64 - t)).abs() < 0.25,
                "column {x}: {covered} vs {}",
                p.height as f64 - t
            );
        }
    }
}
