//! Crop (the method's step 1): an explicit box, or one found automatically from a coarse
//! (downsampled) segmentation of the whole frame.
//!
//! The automatic crop keeps only the columns whose topmost stalk pixel lies on the cut face,
//! inset from the sides, with a band of rows around the face: including the rounded or sloping
//! sides of the stalk inflates Ra_c by several hundred per cent, so this is the step that matters
//! most. The coarse pass:
//!
//! 1. reduce the frame by box averaging so its longer side is about `coarse_size_px`;
//! 2. estimate the plate colour as the per-channel median L\*a\*b\* of the frame's top, left and
//!    right border pixels, segment by ΔE from it with Otsu's level, then re-estimate the plate
//!    colour from every pixel classified as background and segment once more (this works on dark
//!    and light plates alike and is not fooled by a stalk touching a side border);
//! 3. open with a 1-px disk (dust), keep the largest region reaching the bottom edge (the
//!    retained stalk; a scale bar, specks and detached fragments are other regions), fill holes;
//! 4. take the stalk's topmost pixel per column, fit a robust line through the central half of the
//!    columns, and walk outwards from the centre until the contour falls more than
//!    `face_tol_px` (or 5 robust σ of the central residuals, if larger) below that line for a
//!    run of columns — that is where the face ends and a rounded side (or a broken tip) begins;
//! 5. columns: inset from the stalk's visible side edges (or the image border it touches) by
//!    `inset_frac` of its visible width — this clears the rounded corners — and, where the face
//!    ends further in (a broken tip, an unusually round corner), stay another 3 % of the width
//!    inside that end; rows: from `band_above_px` above the highest face pixel in those columns
//!    to `band_below_px` below the lowest.

use super::colour::srgb_to_lab;
use super::flatfield::{self, FlatFieldParams, Gain};
use super::plane::{CropBox, Pixels, Rgb};
use crate::error::{Error, Result};
use image::{GrayImage, Luma};
use serde::{Deserialize, Serialize};

/// Crop mode.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum CropMode {
    /// Found from a coarse segmentation of the frame (default).
    #[default]
    Auto,
    /// An explicit box in image pixels (half-open).
    Fixed(CropBox),
}

impl CropMode {
    /// Parses `auto` or `x0,y0,x1,y1`.
    pub fn parse(s: &str) -> Result<CropMode> {
        if s == "auto" {
            return Ok(CropMode::Auto);
        }
        let v: Vec<u32> = s
            .split(',')
            .map(|t| t.trim().parse::<u32>())
            .collect::<std::result::Result<_, _>>()
            .map_err(|_| {
                Error::param(
                    "crop",
                    format!("`{s}` is not `auto` or `x0,y0,x1,y1` (pixels)"),
                )
            })?;
        if v.len() != 4 {
            return Err(Error::param(
                "crop",
                format!("`{s}` needs four numbers x0,y0,x1,y1"),
            ));
        }
        let b = CropBox {
            x0: v[0],
            y0: v[1],
            x1: v[2],
            y1: v[3],
        };
        if b.x1 <= b.x0 || b.y1 <= b.y0 {
            return Err(Error::param(
                "crop",
                format!("`{s}`: need x0 < x1 and y0 < y1"),
            ));
        }
        Ok(CropMode::Fixed(b))
    }
}

/// Parameters of the automatic crop.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct CropParams {
    /// Longer side of the coarse image, px (default 400).
    pub coarse_size_px: u32,
    /// Inset from each visible side edge of the stalk, fraction of its visible width (default
    /// 0.12, which clears corners rounded up to about a tenth of the width).
    pub inset_frac: f64,
    /// How far below the face line the contour may fall before the face ends, full-resolution
    /// px (default 40, i.e. 200 µm at 5 µm/px: ordinary roughness stays inside it, a broken tip — H1 calls start at 400 µm — does not).
    pub face_tol_px: f64,
    /// Rows kept above the highest face pixel, px (default 48).
    pub band_above_px: u32,
    /// Rows kept below the lowest face pixel, px (default 64).
    pub band_below_px: u32,
    /// Smallest stalk region accepted, as a fraction of the frame's area (default 0.02).
    pub min_area_frac: f64,
    /// Smallest colour difference between stalk and plate, ΔE76 (default 4).
    pub min_contrast_de: f64,
}

impl Default for CropParams {
    fn default() -> Self {
        CropParams {
            coarse_size_px: 400,
            inset_frac: 0.12,
            face_tol_px: 40.0,
            band_above_px: 48,
            band_below_px: 64,
            min_area_frac: 0.02,
            min_contrast_de: 4.0,
        }
    }
}

impl CropParams {
    /// Checks the parameters.
    pub fn validate(&self) -> Result<()> {
        if self.coarse_size_px < 32 {
            return Err(Error::param("coarse_size_px", "must be at least 32"));
        }
        if !(0.0..0.45).contains(&self.inset_frac) {
            return Err(Error::param(
                "inset_frac",
                format!("must lie in [0, 0.45), got {}", self.inset_frac),
            ));
        }
        if self.face_tol_px.is_nan() || self.face_tol_px <= 0.0 {
            return Err(Error::param("face_tol_px", "must be positive"));
        }
        Ok(())
    }
}

/// The result of the coarse pass.
#[derive(Debug, Clone)]
pub struct Coarse {
    /// Reduction factor (full-resolution px per coarse px).
    pub factor: u32,
    /// The stalk region at coarse resolution (255 = stalk, holes filled).
    pub stalk: GrayImage,
    /// The plate colour, CIE L\*a\*b\*.
    pub bg_lab: [f32; 3],
    /// Per coarse column: the stalk's topmost coarse row, if the column has stalk.
    pub top: Vec<Option<u32>>,
    /// Face extent in coarse columns, half-open (where the contour stays near the face line).
    pub face: (u32, u32),
    /// The stalk's visible column extent in coarse columns, half-open.
    pub extent: (u32, u32),
    /// Median ΔE76 of the stalk region from the plate.
    pub contrast_de: f64,
    /// The illumination gain divided out before this segmentation (None: none was needed).
    pub gain: Option<Gain>,
}

impl Coarse {
    /// The stalk's topmost row per full-resolution column of an image `width` px wide
    /// (image rows; the centre of the coarse pixel), `None` where there is no stalk.
    pub fn outline(&self, width: u32) -> Vec<Option<f64>> {
        let f = self.factor;
        (0..width)
            .map(|x| self.top[(x / f) as usize].map(|t| (t as f64 + 0.5) * f as f64 - 0.5))
            .collect()
    }

    /// Face extent in full-resolution columns `[x0, x1)`.
    pub fn face_full(&self, width: u32) -> (u32, u32) {
        (
            (self.face.0 * self.factor).min(width),
            (self.face.1 * self.factor).min(width),
        )
    }
}

fn median(v: &mut [f32]) -> f32 {
    if v.is_empty() {
        return 0.0;
    }
    let m = v.len() / 2;
    *v.select_nth_unstable_by(m, |a, b| a.total_cmp(b)).1
}

fn median_lab(lab: &[[f32; 3]], take: impl Fn(usize) -> bool) -> Option<[f32; 3]> {
    // Keys ordered as `f32::total_cmp` orders the values (integer compares select faster), the
    // transform its own inverse: the same median element as `median`.
    let key = |v: f32| {
        let k = v.to_bits() as i32;
        k ^ ((((k >> 31) as u32) >> 1) as i32)
    };
    let mut ch: [Vec<i32>; 3] = Default::default();
    for (i, l) in lab.iter().enumerate() {
        if take(i) {
            for c in 0..3 {
                ch[c].push(key(l[c]));
            }
        }
    }
    if ch[0].is_empty() {
        return None;
    }
    let med = |v: &mut Vec<i32>| {
        let m = v.len() / 2;
        f32::from_bits(key(f32::from_bits(*v.select_nth_unstable(m).1 as u32)) as u32)
    };
    Some([med(&mut ch[0]), med(&mut ch[1]), med(&mut ch[2])])
}

fn delta_e_mask(lab: &[[f32; 3]], w: u32, h: u32, bg: [f32; 3]) -> (GrayImage, Vec<f32>) {
    let de: Vec<f32> = lab
        .iter()
        .map(|l| ((l[0] - bg[0]).powi(2) + (l[1] - bg[1]).powi(2) + (l[2] - bg[2]).powi(2)).sqrt())
        .collect();
    let q = GrayImage::from_raw(
        w,
        h,
        de.iter()
            .map(|v| super::colour::round_u8(v * 2.55))
            .collect(),
    )
    .expect("size");
    let t = imageproc::contrast::otsu_level(&q);
    let m = imageproc::contrast::threshold(&q, t, imageproc::contrast::ThresholdType::Binary);
    (m, de)
}

/// A robust line fit `row = a + b·col` (least squares, then twice refitted without points more
/// than 3 robust σ away — so a strand standing on the face does not tilt the line).
fn robust_line(pts: &[(f64, f64)]) -> (f64, f64) {
    let mut use_pts: Vec<(f64, f64)> = pts.to_vec();
    let mut line = crate::roughness::fit_line(&use_pts);
    for _ in 0..2 {
        let mut res: Vec<f32> = pts
            .iter()
            .map(|(x, y)| (y - (line.0 * x + line.1)).abs() as f32)
            .collect();
        let mad = median(&mut res) as f64;
        let lim = (3.0 * 1.4826 * mad).max(1.0);
        use_pts = pts
            .iter()
            .copied()
            .filter(|(x, y)| (y - (line.0 * x + line.1)).abs() <= lim)
            .collect();
        if use_pts.len() < 2 {
            break;
        }
        line = crate::roughness::fit_line(&use_pts);
    }
    line
}

/// The coarse pass (steps 1–4 above) on a whole frame, with the default flat-field correction.
pub fn coarse(pix: &Pixels, p: &CropParams) -> Result<Coarse> {
    coarse_with(pix, p, &FlatFieldParams::default())
}

/// The coarse pass with flat-field parameters `ff`: segment the reduced frame; fit the
/// illumination gain to the plate pixels it found (at least 3 coarse px from the stalk; the
/// frame's borders when it found none); when the gain is significant, correct the reduced frame
/// and segment again — the retry with the corrected background.
pub fn coarse_with(pix: &Pixels, p: &CropParams, ff: &FlatFieldParams) -> Result<Coarse> {
    p.validate()?;
    ff.validate()?;
    let (w, h) = (pix.width(), pix.height());
    let factor = w.max(h).div_ceil(p.coarse_size_px).max(1);
    let small: Rgb = pix.downsample(factor);
    let (cw, ch) = (small.width() as u32, small.height() as u32);
    if cw < 8 || ch < 8 {
        return Err(Error::Section(format!(
            "image {w}×{h} px is too small to find a stalk in"
        )));
    }
    let first = segment_small(&small, factor, p);
    if !ff.enabled {
        return first;
    }
    let plate: Vec<bool> = match &first {
        Ok(c) => {
            let near = imageproc::morphology::dilate(
                &c.stalk,
                imageproc::distance_transform::Norm::LInf,
                3,
            );
            near.as_raw().iter().map(|v| *v == 0).collect()
        }
        Err(_) => (0..(cw * ch) as usize)
            .map(|i| {
                let (x, y) = ((i as u32) % cw, (i as u32) / cw);
                y < ch * 9 / 10 && (y < ch / 4 || x < cw / 8 || x >= cw - cw / 8)
            })
            .collect(),
    };
    match flatfield::fit(&small, &plate, factor, (w, h), ff) {
        Some(g) if g.significant(ff) => {
            let mut corr = small.clone();
            g.apply(&mut corr, 0, 0, factor);
            match segment_small(&corr, factor, p) {
                Ok(mut c) => {
                    c.gain = Some(g);
                    Ok(c)
                }
                Err(e) => first.or(Err(e)),
            }
        }
        _ => first,
    }
}

/// Steps 2–4 on the reduced frame `small` (`factor` full-resolution px per pixel).
fn segment_small(small: &Rgb, factor: u32, p: &CropParams) -> Result<Coarse> {
    let (cw, ch) = (small.width() as u32, small.height() as u32);
    let mut lab = vec![[0f32; 3]; small.r.data.len()];
    super::colour::srgb_to_lab_row(&small.r.data, &small.g.data, &small.b.data, &mut lab);
    // Plate colour from the top, left and right borders (2 coarse px thick, bottom 10 % excluded).
    let border = |i: usize| {
        let (x, y) = ((i as u32) % cw, (i as u32) / cw);
        y < ch * 9 / 10 && (y < 2 || x < 2 || x + 2 >= cw)
    };
    let bg0 = median_lab(&lab, border).expect("border pixels exist");
    let (m0, _) = delta_e_mask(&lab, cw, ch, bg0);
    let bg = median_lab(&lab, |i| m0.as_raw()[i] == 0).unwrap_or(bg0);
    let (m1, de) = delta_e_mask(&lab, cw, ch, bg);
    let opened = super::morph::dilate(&super::morph::erode(&m1, 1), 1);
    let stalk = super::morph::keep_stalk(&opened).map_err(|_| {
        bands(&opened).unwrap_or_else(|| {
            Error::Section(
                "no stalk found: no region that differs from the plate reaches the bottom edge"
                    .into(),
            )
        })
    })?;
    let stalk = super::morph::fill_holes(&stalk);
    if let Some(e) = bands(&opened) {
        return Err(e);
    }
    let area = stalk.as_raw().iter().filter(|v| **v != 0).count();
    let frac = area as f64 / (cw as f64 * ch as f64);
    if frac < p.min_area_frac {
        return Err(Error::Section(format!(
            "no stalk found: the largest region reaching the bottom edge covers only {:.1} % of the frame",
            100.0 * frac
        )));
    }
    let mut de_stalk: Vec<f32> = de
        .iter()
        .zip(stalk.as_raw())
        .filter(|(_, m)| **m != 0)
        .map(|(d, _)| *d)
        .collect();
    let contrast = median(&mut de_stalk) as f64;
    if contrast < p.min_contrast_de {
        return Err(Error::Section(format!(
            "no stalk found: no region differs from the plate (median ΔE {contrast:.1} < {})",
            p.min_contrast_de
        )));
    }
    // Topmost stalk row per coarse column.
    let top: Vec<Option<u32>> = (0..cw)
        .map(|x| (0..ch).find(|&y| stalk.get_pixel(x, y).0[0] != 0))
        .collect();
    let cols: Vec<u32> = (0..cw).filter(|&x| top[x as usize].is_some()).collect();
    let (lc, rc) = (
        *cols.first().expect("area > 0"),
        *cols.last().expect("area > 0"),
    );
    let width = rc - lc + 1;
    if width < 4 {
        return Err(Error::Section(
            "no stalk found: the region is too narrow to have a face".into(),
        ));
    }
    let centre: Vec<(f64, f64)> = (lc + width / 4..=rc - width / 4)
        .filter_map(|x| top[x as usize].map(|t| (x as f64, t as f64)))
        .collect();
    let (b, a) = robust_line(&centre);
    // The tolerance grows with the face's own roughness (4 robust σ of the central residuals),
    // so the deep valleys of a rough face do not end it.
    let mut res: Vec<f32> = centre
        .iter()
        .map(|(x, y)| (y - (a + b * x)).abs() as f32)
        .collect();
    let rsd = 1.4826 * median(&mut res) as f64;
    let tol = (p.face_tol_px / factor as f64).max(5.0 * rsd).max(1.5);
    let run = ((width as f64) * 0.02).ceil().max(2.0) as u32;
    let below = |x: u32| match top[x as usize] {
        Some(t) => t as f64 - (a + b * x as f64) > tol,
        None => true,
    };
    let mid = (lc + rc) / 2;
    // Walk left: the face ends at the first column of a run of `run` columns below the line.
    let mut left = lc;
    let mut count = 0;
    for x in (lc..=mid).rev() {
        if below(x) {
            count += 1;
            if count >= run {
                left = x + count;
                break;
            }
        } else {
            count = 0;
        }
    }
    let mut right = rc + 1;
    count = 0;
    for x in mid..=rc {
        if below(x) {
            count += 1;
            if count >= run {
                right = x + 1 - count;
                break;
            }
        } else {
            count = 0;
        }
    }
    if right <= left + 2 || ((right - left) as f64) < 0.25 * width as f64 {
        return Err(Error::Section(format!(
            "no cut face found: the stalk's top contour is flat over only {} of its {} px width",
            (right.saturating_sub(left)) * factor,
            width * factor
        )));
    }
    // A face that runs into the top edge of the frame cannot be measured.
    let at_top = (left..right)
        .filter(|&x| top[x as usize] == Some(0))
        .count();
    if at_top * 2 > (right - left) as usize {
        return Err(Error::Section(
            "the cut face touches the top edge of the image".into(),
        ));
    }
    Ok(Coarse {
        factor,
        stalk,
        bg_lab: bg,
        top,
        face: (left, right),
        extent: (lc, rc + 1),
        contrast_de: contrast,
        gain: None,
    })
}

/// A side view that breaks into horizontal bands: two or more regions of `mask` each at least
/// half as wide as the widest region and stacked one above the other (their column spans
/// overlap by half). A photographed stalk is one region (fragments, dust and scale bars are far
/// narrower); a rendered uncut stalk whose particle layers leave gaps is several.
fn bands(mask: &GrayImage) -> Option<Error> {
    let boxes = super::morph::component_boxes(mask);
    let widest = boxes.iter().map(|b| b.2 - b.0 + 1).max()?;
    let mut wide: Vec<(u32, u32, u32, u32)> = boxes
        .into_iter()
        .filter(|b| (b.2 - b.0 + 1) * 2 >= widest && widest >= 8)
        .collect();
    if wide.len() < 2 {
        return None;
    }
    wide.sort_by_key(|b| b.1);
    let stacked = wide.windows(2).all(|p| {
        let ov = p[0].2.min(p[1].2) as i64 - p[0].0.max(p[1].0) as i64 + 1;
        let wmin = (p[0].2 - p[0].0 + 1).min(p[1].2 - p[1].0 + 1) as i64;
        p[1].1 > p[0].3 && ov * 2 >= wmin
    });
    stacked.then(|| {
        Error::Section(format!(
            "the stalk's side view breaks into {} horizontal bands with gaps between them (a rendered face with gaps between particle layers?): no single stalk to score",
            wide.len()
        ))
    })
}

/// The automatic crop box (step 5 above) for a `width`×`height` image, at least `min_side` px
/// in each direction where the image allows it.
pub fn auto_box(
    c: &Coarse,
    width: u32,
    height: u32,
    p: &CropParams,
    min_side: u32,
) -> Result<CropBox> {
    let f = c.factor;
    let (l, r) = ((c.extent.0 * f).min(width), (c.extent.1 * f).min(width));
    let wv = (r - l) as f64;
    let inset = (wv * p.inset_frac).round() as u32;
    let extra = (wv * 0.03).round() as u32;
    let (fl, fr) = c.face_full(width);
    let x0 = (l + inset).max(fl + extra);
    let x1 = (r.saturating_sub(inset)).min(fr.saturating_sub(extra));
    if x1 <= x0 + min_side {
        return Err(Error::Section(format!(
            "the cut face is too narrow to crop ({} px)",
            fr.saturating_sub(fl)
        )));
    }
    let (mut tmin, mut tmax) = (u32::MAX, 0);
    for cx in x0 / f..=(x1 - 1) / f {
        if let Some(t) = c.top[cx as usize] {
            tmin = tmin.min(t);
            tmax = tmax.max(t);
        }
    }
    let y0 = (tmin * f).saturating_sub(p.band_above_px);
    let mut y1 = ((tmax + 1) * f + p.band_below_px).min(height);
    if y1 < y0 + min_side {
        y1 = (y0 + min_side).min(height);
    }
    Ok(CropBox { x0, y0, x1, y1 })
}

/// Checks an explicit box against the image size.
pub fn check_box(b: CropBox, width: u32, height: u32) -> Result<CropBox> {
    if b.x1 > width || b.y1 > height || b.x0 >= b.x1 || b.y0 >= b.y1 {
        return Err(Error::param(
            "crop",
            format!(
                "box {},{},{},{} does not lie inside the {width}×{height} image",
                b.x0, b.y0, b.x1, b.y1
            ),
        ));
    }
    Ok(b)
}

/// The plate colour sampled in the crop: the median L\*a\*b\* of the (blurred) crop pixels that
/// the coarse pass classed as plate, at least 2 coarse px from the stalk; `None` when fewer than
/// 64 such pixels exist.
pub fn sample_background(rgb: &Rgb, crop: CropBox, c: &Coarse) -> Option<[f32; 3]> {
    let f = c.factor;
    let near =
        imageproc::morphology::dilate(&c.stalk, imageproc::distance_transform::Norm::LInf, 2);
    let (w, h) = (rgb.width(), rgb.height());
    let mut lab = Vec::new();
    let step = 2;
    for y in (0..h).step_by(step) {
        let cy = (crop.y0 + y as u32) / f;
        for x in (0..w).step_by(step) {
            let cx = (crop.x0 + x as u32) / f;
            if cx < near.width() && cy < near.height() && near.get_pixel(cx, cy) == &Luma([0]) {
                let i = y * w + x;
                lab.push(srgb_to_lab(rgb.r.data[i], rgb.g.data[i], rgb.b.data[i]));
            }
        }
    }
    if lab.len() < 64 {
        return None;
    }
    median_lab(&lab, |_| true)
}

/// The plate colour from the crop's top band (5 % of its rows, at least 2): the fallback when no
/// coarse segmentation is available (explicit crop on an image the coarse pass cannot read).
pub fn top_band_background(rgb: &Rgb) -> [f32; 3] {
    let band = (rgb.height() / 20).max(2).min(rgb.height());
    let lab: Vec<[f32; 3]> = (0..band * rgb.width())
        .map(|i| srgb_to_lab(rgb.r.data[i], rgb.g.data[i], rgb.b.data[i]))
        .collect();
    median_lab(&lab, |_| true).expect("non-empty")
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The integer-key median is `median` (total order) per channel, negatives and −0 included.
    #[test]
    fn median_lab_keys_give_the_float_median() {
        let lab: Vec<[f32; 3]> = (0..1001)
            .map(|i| {
                let x = ((i * 7919) % 1001) as f32 - 500.25;
                [x, -x * 0.5, if i % 3 == 0 { -0.0 } else { x.sin() }]
            })
            .collect();
        let got = median_lab(&lab, |i| i % 4 != 1).unwrap();
        for c in 0..3 {
            let mut v: Vec<f32> = (0..lab.len())
                .filter(|i| i % 4 != 1)
                .map(|i| lab[i][c])
                .collect();
            assert_eq!(got[c].to_bits(), median(&mut v).to_bits(), "channel {c}");
        }
    }

    #[test]
    fn stacked_bands_are_named_and_one_stalk_is_not() {
        // Three 60-px-wide bands 10 rows tall with 4-row gaps (an uncut rendered stalk whose
        // layers separate), against one stalk with a narrow fragment and a speck above it.
        let banded = GrayImage::from_fn(100, 60, |x, y| {
            Luma([if (20..80).contains(&x) && y % 14 < 10 {
                255
            } else {
                0
            }])
        });
        let e = bands(&banded).unwrap().to_string();
        assert!(e.contains("breaks into 5 horizontal bands"), "{e}");
        let one = GrayImage::from_fn(100, 60, |x, y| {
            let stalk = (20..80).contains(&x) && y >= 30;
            let frag = (40..50).contains(&x) && (10..16).contains(&y);
            Luma([if stalk || frag || (x == 5 && y == 5) {
                255
            } else {
                0
            }])
        });
        assert!(bands(&one).is_none());
    }
}
