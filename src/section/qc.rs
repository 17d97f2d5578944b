//! Quality checks on a scored section: every row says `ok` or `warn: <reasons>`, and a section
//! that fails a check badly is failed with its reason rather than reported as a number
//! (design.md: "A number the method cannot stand behind is flagged (`qc`) or failed").
//!
//! The checks, each with its reason text (see `docs/scoring-qc.md`):
//!
//! * **contrast** — the median ΔE76 between the plate just above the face and the tissue just
//!   below it, measured per column on the blurred (and flat-field corrected) crop: below
//!   `warn_contrast_de` warns `low contrast ΔE x`, below `fail_contrast_de` fails;
//! * **plate** — the plate just above the face differs from the plate colour used for the
//!   segmentation by more than `plate_shift_de`, or from the plate a few dozen rows higher by
//!   more than `plate_gradient_de` (a shadow or glare along the face):
//!   `plate not uniform above the face`;
//! * **shadow** — in most columns the band just below the edge has the plate's chromaticity
//!   (linear-light r:g:b) but is darker, while the stalk at the crop's bottom has its own: the
//!   edge found is a shadow's on the plate, not the face (a shadow scales the plate's light by
//!   one factor in every channel, so it keeps the plate's chromaticity; tissue does not):
//!   `the band under the edge is the plate in shadow`;
//! * **jumps** — neighbouring valid columns whose heights differ by more than
//!   max(`jump_min_px`, `jump_sigma` robust σ of the neighbour differences), not explained by an
//!   H2 strand: `profile jumps`;
//! * **crop edges** — the face within `edge_margin_px` of the crop's top or bottom row in some
//!   columns warns; in more than `fail_touch_frac` of them fails (the crop holds no face);
//! * **valid columns** — fewer than `min_valid_frac` of the crop's columns valid warns; fewer
//!   than `min_valid_columns` fails;
//! * **outline** — the face's median distance from the coarse pass's outline above
//!   `outline_tol_px` (plus one coarse pixel) warns: the fine segmentation followed something
//!   the coarse one did not (a ramp, a glow, the plate);
//! * **calibration** — a stalk whose visible width at the given µm/px lies outside
//!   `stalk_width_mm` warns (`--um-per-px 0.0075` typed in mm, `7500` for a 7 m stalk);
//! * **small image** — a face narrower than `min_face_sigmas` blur σ warns;
//! * **border** — the crop touching the image's left or right border warns (the stalk runs out
//!   of the frame: its sides and corners are not seen).

use super::colour::srgb_to_lab;
use super::defects::Defects;
use super::plane::{CropBox, Plane};
use crate::error::{Error, Result};
use crate::profile::Profile;
use serde::{Deserialize, Serialize};

/// Thresholds of the quality checks.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct QcParams {
    /// Face contrast below which a row warns, ΔE76 (default 6).
    pub warn_contrast_de: f64,
    /// Face contrast below which a row fails, ΔE76 (default 2).
    pub fail_contrast_de: f64,
    /// Largest ΔE76 between the plate just above the face and the segmentation's plate colour
    /// before a row warns (default 8).
    pub plate_shift_de: f64,
    /// Largest ΔE76 between the plate just above the face and the plate 2(a + m) rows higher
    /// (the refinement's windows, ≈ 40 px at σ = 5) before a row warns (default 3): a shadow
    /// or glare along the face changes the plate's colour near it.
    pub plate_gradient_de: f64,
    /// Shadow check: a column's band below the edge counts as the plate in shadow when its
    /// chromaticity distance from the plate above is below this fraction of the stalk's
    /// (dimensionless, default 0.25) and it is darker than the plate.
    pub shadow_chroma_frac: f64,
    /// Share of the sampled columns that look like the plate in shadow above which a row warns
    /// (dimensionless, default 0.5).
    pub shadow_columns_frac: f64,
    /// Smallest neighbour step counted as a jump, px (default 3).
    pub jump_min_px: f64,
    /// A jump also exceeds this many robust σ of the neighbour differences (default 10).
    pub jump_sigma: f64,
    /// Distance from the crop's top or bottom row within which the face touches it, px
    /// (default 1).
    pub edge_margin_px: u32,
    /// Share of the columns touching the crop's top or bottom above which the row fails
    /// (dimensionless, default 0.2).
    pub fail_touch_frac: f64,
    /// Share of valid columns below which a row warns (dimensionless, default 0.9).
    pub min_valid_frac: f64,
    /// Valid columns below which a row fails (default 32).
    pub min_valid_columns: usize,
    /// Median distance of the face from the coarse outline above which a row warns, px, plus
    /// one coarse pixel (default 6).
    pub outline_tol_px: f64,
    /// Plausible visible stalk width, mm (default 1–20).
    pub stalk_width_mm: (f64, f64),
    /// Narrowest face, in units of the blur σ, below which a row warns (default 60): the
    /// fixed σ-px blur passes a fraction exp(−2π²σ²/λ²) of a wave of length λ, so on a face
    /// only a few dozen σ wide it removes much of the roughness (a small image).
    pub min_face_sigmas: f64,
}

impl Default for QcParams {
    fn default() -> Self {
        QcParams {
            warn_contrast_de: 6.0,
            fail_contrast_de: 2.0,
            plate_shift_de: 8.0,
            plate_gradient_de: 3.0,
            shadow_chroma_frac: 0.25,
            shadow_columns_frac: 0.5,
            jump_min_px: 3.0,
            jump_sigma: 10.0,
            edge_margin_px: 1,
            fail_touch_frac: 0.2,
            min_valid_frac: 0.9,
            min_valid_columns: 32,
            outline_tol_px: 6.0,
            stalk_width_mm: (1.0, 20.0),
            min_face_sigmas: 60.0,
        }
    }
}

impl QcParams {
    /// Checks the parameters.
    pub fn validate(&self) -> Result<()> {
        let pos = |k: &str, v: f64| {
            if v.is_finite() && v >= 0.0 {
                Ok(())
            } else {
                Err(Error::param(format!("qc.{k}"), "must be a number ≥ 0"))
            }
        };
        pos("warn_contrast_de", self.warn_contrast_de)?;
        pos("fail_contrast_de", self.fail_contrast_de)?;
        pos("plate_shift_de", self.plate_shift_de)?;
        pos("plate_gradient_de", self.plate_gradient_de)?;
        pos("jump_min_px", self.jump_min_px)?;
        pos("jump_sigma", self.jump_sigma)?;
        pos("outline_tol_px", self.outline_tol_px)?;
        pos("min_face_sigmas", self.min_face_sigmas)?;
        if !(0.0..=1.0).contains(&self.fail_touch_frac)
            || !(0.0..=1.0).contains(&self.min_valid_frac)
            || !(0.0..=1.0).contains(&self.shadow_chroma_frac)
            || !(0.0..=1.0).contains(&self.shadow_columns_frac)
        {
            return Err(Error::param("qc", "fractions must lie in [0, 1]"));
        }
        let (a, b) = self.stalk_width_mm;
        if !(a > 0.0 && b > a) {
            return Err(Error::param("qc.stalk_width_mm", "need 0 < min < max"));
        }
        Ok(())
    }
}

/// The outcome of the checks.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Qc {
    /// Face contrast: median ΔE76 between plate and tissue across the edge (None when no
    /// column could be measured).
    pub contrast_de: Option<f64>,
    /// The failed checks that only warn, in check order.
    pub warnings: Vec<String>,
    /// The reason the row fails (the first check failed badly), if any.
    pub failure: Option<String>,
}

impl Qc {
    /// The `qc` column: `ok`, or `warn: ` and the reasons joined by `; ` (a failed row lists
    /// its failure first).
    pub fn label(&self) -> String {
        let mut all: Vec<&str> = Vec::new();
        if let Some(f) = &self.failure {
            all.push(f);
        }
        all.extend(self.warnings.iter().map(String::as_str));
        if all.is_empty() {
            "ok".into()
        } else {
            format!("warn: {}", all.join("; "))
        }
    }
    /// Whether nothing was flagged.
    pub fn is_ok(&self) -> bool {
        self.warnings.is_empty() && self.failure.is_none()
    }
}

/// Plate and tissue colours across the edge, sampled per column.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct EdgeColours {
    /// Median ΔE76 between the plate above and the tissue below the edge.
    pub contrast_de: Option<f64>,
    /// Median ΔE76 between the plate above the edge and the segmentation's plate colour.
    pub plate_shift_de: Option<f64>,
    /// Median ΔE76 between the plate just above the edge and the plate 2(a + m) rows higher.
    pub plate_gradient_de: Option<f64>,
    /// Per sampled column where the stalk at the crop's bottom is chromatically distinct from
    /// the plate: the chromaticity distance of the band below the edge from the plate above,
    /// as a fraction of the stalk's, and the band's luminance over the plate's (linear light).
    /// Empty for a gray image.
    pub below_vs_plate: Vec<(f64, f64)>,
}

fn median(v: &mut [f64]) -> Option<f64> {
    if v.is_empty() {
        return None;
    }
    let m = v.len() / 2;
    Some(*v.select_nth_unstable_by(m, |a, b| a.total_cmp(b)).1)
}

/// Smallest chromaticity distance between the stalk and the plate for the shadow check to
/// apply: below it tissue and a shadowed plate cannot be told apart by colour.
const MIN_STALK_CHROMA: f64 = 0.01;

/// Linear-light luminance sum and rg chromaticity of an sRGB (0–255) colour.
fn chromaticity(c: [f32; 3]) -> (f64, [f64; 2]) {
    let lin = |v: f32| {
        let v = (v as f64 / 255.0).clamp(0.0, 1.0);
        if v <= 0.04045 {
            v / 12.92
        } else {
            ((v + 0.055) / 1.055).powf(2.4)
        }
    };
    let l = [lin(c[0]), lin(c[1]), lin(c[2])];
    let s = (l[0] + l[1] + l[2]).max(1e-9);
    (s, [l[0] / s, l[1] / s])
}

fn de(a: [f32; 3], b: [f32; 3]) -> f64 {
    (((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)) as f64).sqrt()
}

/// Samples every 4th valid column of `profile` (from the crop `crop` of an image
/// `image_height` rows tall): the mean colour of `planes` (blurred R, G, B — or one gray plane)
/// over `m` rows ending `a` rows above the edge and over `m` rows starting `a` rows below it
/// (`a = ⌈2.5σ⌉ + 1`, `m = max(3, ⌈σ⌉)`, the refinement's windows), compared in L\*a\*b\*;
/// with three planes also the band below the edge against the crop's last `m` rows (the stalk)
/// in linear-light chromaticity, for the shadow check.
pub fn edge_colours(
    profile: &Profile,
    planes: &[&Plane],
    crop: CropBox,
    image_height: u32,
    sigma: f64,
    bg_lab: Option<[f32; 3]>,
) -> EdgeColours {
    let a = (2.5 * sigma).ceil() as isize + 1;
    let m = (sigma.ceil() as isize).max(3);
    let h = planes[0].height as isize;
    let lab = |c: [f32; 3]| srgb_to_lab(c[0], c[1], c[2]);
    let (mut con, mut shift, mut grad) = (Vec::new(), Vec::new(), Vec::new());
    let mut below = Vec::new();
    for (x, (ht, ok)) in profile
        .heights_px
        .iter()
        .zip(&profile.valid)
        .enumerate()
        .step_by(4)
    {
        if !ok {
            continue;
        }
        let t = (image_height as f64 - ht - crop.y0 as f64).round() as isize;
        let mean = |y0: isize, y1: isize| -> Option<[f32; 3]> {
            let (y0, y1) = (y0.max(0), y1.min(h));
            if y1 - y0 < 2 {
                return None;
            }
            let mut c = [0f32; 3];
            for (j, p) in planes.iter().enumerate().take(3) {
                c[j] = (y0..y1).map(|y| p.get(x, y as usize)).sum::<f32>() / (y1 - y0) as f32;
            }
            if planes.len() == 1 {
                c = [c[0]; 3];
            }
            Some(c)
        };
        let (Some(b), Some(f)) = (mean(t - a - m, t - a), mean(t + a + 1, t + a + m + 1)) else {
            continue;
        };
        let (lb, lf) = (lab(b), lab(f));
        con.push(de(lb, lf));
        let up = 2 * (a + m);
        if t - a - m - up >= 0 {
            if let Some(far) = mean(t - a - m - up, t - a - up) {
                grad.push(de(lb, lab(far)));
            }
        }
        if let Some(bg) = bg_lab {
            shift.push(de(lb, bg));
        }
        if planes.len() >= 3 && t + a + m + 1 < h - m {
            if let Some(d) = mean(h - m, h) {
                let ((yb, cb), (yf, cf), (_, cd)) =
                    (chromaticity(b), chromaticity(f), chromaticity(d));
                let dist = |p: [f64; 2], q: [f64; 2]| (p[0] - q[0]).hypot(p[1] - q[1]);
                let stalk = dist(cd, cb);
                if stalk > MIN_STALK_CHROMA {
                    below.push((dist(cf, cb) / stalk, yf / yb));
                }
            }
        }
    }
    EdgeColours {
        contrast_de: median(&mut con),
        plate_shift_de: median(&mut shift),
        plate_gradient_de: median(&mut grad),
        below_vs_plate: below,
    }
}

/// Everything the checks look at.
#[derive(Debug, Clone, Copy)]
pub struct QcInput<'a> {
    /// The face profile.
    pub profile: &'a Profile,
    /// The crop used.
    pub crop: CropBox,
    /// Image size, px.
    pub size: (u32, u32),
    /// The coarse outline per image column (image rows), when the coarse pass ran.
    pub outline: Option<&'a [Option<f64>]>,
    /// Full-resolution px per coarse px.
    pub coarse_factor: u32,
    /// Visible stalk width, px (the coarse pass's extent), when known.
    pub stalk_width_px: Option<f64>,
    /// Calibration, µm/px.
    pub um_per_px: Option<f64>,
    /// Colours across the edge.
    pub colours: &'a EdgeColours,
    /// Failure-mode calls (an H2 strand explains jumps).
    pub defects: &'a Defects,
    /// The Gaussian blur's σ, px.
    pub sigma_px: f64,
}

/// Runs the checks.
pub fn check(i: &QcInput, p: &QcParams) -> Qc {
    let mut q = Qc {
        contrast_de: i.colours.contrast_de,
        ..Default::default()
    };
    let fail = |q: &mut Qc, s: String| {
        if q.failure.is_none() {
            q.failure = Some(s);
        } else {
            q.warnings.push(s);
        }
    };
    let prof = i.profile;
    let n = prof.len();
    let valid = prof.valid_count();
    // Valid columns.
    if valid < p.min_valid_columns {
        fail(
            &mut q,
            format!("too few valid columns ({valid} < {})", p.min_valid_columns),
        );
    } else if (valid as f64) < p.min_valid_frac * n as f64 {
        q.warnings
            .push(format!("too few valid columns ({valid} of {n})"));
    }
    // Contrast.
    match i.colours.contrast_de {
        Some(c) if c < p.fail_contrast_de => {
            fail(&mut q, format!("no contrast at the face (ΔE {c:.1})"))
        }
        Some(c) if c < p.warn_contrast_de => q.warnings.push(format!("low contrast ΔE {c:.1}")),
        _ => {}
    }
    let shift = i.colours.plate_shift_de.filter(|s| *s > p.plate_shift_de);
    let grad = i
        .colours
        .plate_gradient_de
        .filter(|g| *g > p.plate_gradient_de);
    if shift.is_some() || grad.is_some() {
        q.warnings.push(format!(
            "plate not uniform above the face (ΔE {:.1} from the plate colour, {:.1} across the rows above)",
            i.colours.plate_shift_de.unwrap_or(0.0),
            i.colours.plate_gradient_de.unwrap_or(0.0)
        ));
    }
    // The band under the edge is the plate in shadow: the plate's chromaticity, darker. Needs
    // a majority of the columns where the stalk has a colour of its own (at least 8 of them).
    let sh = &i.colours.below_vs_plate;
    if sh.len() >= 8 {
        let k = sh
            .iter()
            .filter(|(c, y)| *c < p.shadow_chroma_frac && *y < 1.0)
            .count();
        if k as f64 > p.shadow_columns_frac * sh.len() as f64 {
            let mut ys: Vec<f64> = sh.iter().map(|v| v.1).collect();
            q.warnings.push(format!(
                "the band under the edge is the plate in shadow ({:.0} % of the columns: the plate's colour at {:.0} % of its light), the face may lie lower",
                100.0 * k as f64 / sh.len() as f64,
                100.0 * median(&mut ys).unwrap_or(0.0)
            ));
        }
    }
    // Face touching the crop's top or bottom.
    let h = i.size.1 as f64;
    let (top_row, bot_row) = (i.crop.y0 as f64, i.crop.y1 as f64 - 1.0);
    let m = p.edge_margin_px as f64;
    let (mut at_top, mut at_bot) = (0usize, 0usize);
    for (_, ht) in prof.valid_points() {
        let row = h - ht;
        if row <= top_row + m + 0.5 {
            at_top += 1;
        }
        if row >= bot_row - m - 0.5 {
            at_bot += 1;
        }
    }
    for (k, what) in [(at_top, "top"), (at_bot, "bottom")] {
        if k == 0 {
            continue;
        }
        let s = format!("face touches the crop's {what} in {k} columns");
        if (k as f64) > p.fail_touch_frac * valid.max(1) as f64 {
            fail(&mut q, s);
        } else {
            q.warnings.push(s);
        }
    }
    // Jumps between neighbouring valid columns.
    let pts: Vec<(usize, f64)> = prof.valid_points().collect();
    let d: Vec<f64> = pts
        .windows(2)
        .filter(|w| w[1].0 == w[0].0 + 1)
        .map(|w| (w[1].1 - w[0].1).abs())
        .collect();
    if !d.is_empty() && i.defects.h2_incomplete != Some(true) {
        let sd = 1.4826 * median(&mut d.clone()).unwrap_or(0.0);
        let lim = p.jump_min_px.max(p.jump_sigma * sd);
        let k = d.iter().filter(|v| **v > lim).count();
        if k > 0 {
            q.warnings.push(format!(
                "profile jumps ({k} steps > {lim:.1} px between neighbouring columns)"
            ));
        }
    }
    // Agreement with the coarse outline.
    if let Some(o) = i.outline {
        let mut dist: Vec<f64> = pts
            .iter()
            .filter_map(|(c, ht)| {
                o.get(prof.x0 + c)
                    .copied()
                    .flatten()
                    .map(|r| ((h - ht) - r).abs())
            })
            .collect();
        if let Some(md) = median(&mut dist) {
            let tol = p.outline_tol_px + i.coarse_factor as f64;
            if md > tol {
                q.warnings.push(format!(
                    "face {md:.0} px from the coarse outline (> {tol:.0})"
                ));
            }
        }
    }
    // Calibration.
    if let (Some(u), Some(wpx)) = (i.um_per_px, i.stalk_width_px) {
        let mm = wpx * u / 1000.0;
        let (lo, hi) = p.stalk_width_mm;
        if !(lo..=hi).contains(&mm) {
            q.warnings.push(format!(
                "calibration implausible: the stalk is {} mm wide at {u} µm/px (expected {lo}–{hi} mm)",
                fmt_mm(mm)
            ));
        }
    }
    // A face too narrow for the blur.
    let fw = i.crop.width() as f64;
    if i.sigma_px > 0.0 && fw < p.min_face_sigmas * i.sigma_px {
        q.warnings.push(format!(
            "small image: the face is {fw:.0} px wide, {:.0} σ of the {} px blur (< {:.0} σ), so fine roughness is lost",
            fw / i.sigma_px,
            i.sigma_px,
            p.min_face_sigmas
        ));
    }
    // Crop at the image border.
    if i.crop.x0 == 0 || i.crop.x1 >= i.size.0 {
        q.warnings.push("crop at the image border".into());
    }
    q
}

fn fmt_mm(mm: f64) -> String {
    if (0.1..10_000.0).contains(&mm) {
        format!("{mm:.1}")
    } else {
        format!("{mm:.2e}")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn input<'a>(p: &'a Profile, d: &'a Defects, c: &'a EdgeColours) -> QcInput<'a> {
        QcInput {
            profile: p,
            crop: CropBox {
                x0: 10,
                y0: 20,
                x1: 10 + p.len() as u32,
                y1: 120,
            },
            size: (400, 200),
            outline: None,
            coarse_factor: 1,
            stalk_width_px: Some(300.0),
            um_per_px: Some(5.0),
            colours: c,
            defects: d,
            sigma_px: 1.0,
        }
    }

    #[test]
    fn a_clean_face_is_ok_and_each_check_names_its_reason() {
        // A smooth face at rows 60 ± 2 (heights 140 ± 2 in a 200-row image), 300 px × 5 µm =
        // 1.5 mm stalk: every check passes.
        let d = Defects::default();
        let c = EdgeColours {
            contrast_de: Some(40.0),
            plate_shift_de: Some(1.0),
            plate_gradient_de: Some(0.5),
            // A stalk chromatically distinct from the plate, the band under the edge like the
            // stalk (relative distance 1) and darker than the plate.
            below_vs_plate: vec![(1.0, 0.7); 50],
        };
        let hs: Vec<f64> = (0..200)
            .map(|i| 140.0 + 2.0 * (i as f64 / 20.0).sin())
            .collect();
        let p = Profile::from_heights(10, hs.clone(), Some(5.0));
        let q = check(&input(&p, &d, &c), &QcParams::default());
        assert!(q.is_ok(), "{q:?}");
        assert_eq!(q.label(), "ok");
        // Typed in mm: 300 px × 0.005 µm/px = 0.0015 mm.
        let mut i = input(&p, &d, &c);
        i.um_per_px = Some(0.005);
        let q = check(&i, &QcParams::default());
        assert!(
            q.label().contains("calibration implausible"),
            "{}",
            q.label()
        );
        assert!(q.failure.is_none());
        // Low contrast warns, none fails.
        i.um_per_px = Some(5.0);
        let low = EdgeColours {
            contrast_de: Some(4.0),
            ..c.clone()
        };
        i.colours = &low;
        assert!(check(&i, &QcParams::default())
            .label()
            .contains("low contrast ΔE 4.0"));
        let none = EdgeColours {
            contrast_de: Some(1.0),
            ..c.clone()
        };
        i.colours = &none;
        assert!(check(&i, &QcParams::default()).failure.is_some());
        // The band under the edge with the plate's chromaticity (5 % of the stalk's distance)
        // at 70 % of its light in 30 of 50 columns: a shadow; in 20 of 50, not flagged.
        let mut below = vec![(1.0, 0.7); 20];
        below.extend(vec![(0.05, 0.7); 30]);
        let shadow = EdgeColours {
            below_vs_plate: below.clone(),
            ..c.clone()
        };
        i.colours = &shadow;
        let l = check(&i, &QcParams::default()).label();
        assert!(l.contains("plate in shadow (60 % of the columns"), "{l}");
        below.truncate(40); // 20 shadow-like columns of 40: not a majority
        let half = EdgeColours {
            below_vs_plate: below,
            ..c.clone()
        };
        i.colours = &half;
        assert!(check(&i, &QcParams::default()).is_ok());
        // Lighter than the plate (a glow band on a pale plate) is not a shadow.
        let glow = EdgeColours {
            below_vs_plate: vec![(0.05, 1.2); 50],
            ..c.clone()
        };
        i.colours = &glow;
        assert!(check(&i, &QcParams::default()).is_ok());
        // A 10 px step half-way: a jump.
        let mut hs2 = hs.clone();
        for h in &mut hs2[100..] {
            *h -= 10.0;
        }
        let p2 = Profile::from_heights(10, hs2, Some(5.0));
        let q = check(&input(&p2, &d, &c), &QcParams::default());
        assert!(
            q.label().contains("profile jumps (1 steps"),
            "{}",
            q.label()
        );
        // Face at the crop's top row (row 20 = height 180) in every column: fails.
        let p3 = Profile::from_heights(10, vec![180.0; 200], Some(5.0));
        let q = check(&input(&p3, &d, &c), &QcParams::default());
        assert!(
            q.failure
                .as_deref()
                .unwrap()
                .contains("crop's top in 200 columns"),
            "{q:?}"
        );
    }
}
