//! Column-wise scanline (the method's step 6): for each column of the mask, the topmost
//! foreground pixel gives the face height there — optionally refined to the sub-pixel row where
//! the blurred colour crosses half-way between the column's own plate and tissue colours.
//!
//! Why refine: the global threshold (Otsu) meets a blurred edge at a height that depends on the
//! local contrast, so smooth brightness changes across the face (the stalk's cylindrical shading,
//! uneven light) bend the extracted profile by a fraction of σ — enough to move Ra_c by 5–8 % on
//! generated sections with σ = 5 px. The half-way crossing of a blurred step, measured on a
//! quantity linear in the pixel values, is at the edge whatever the contrast, so the refined
//! profile is unbiased (README, "Edge"). `Edge::Pixel` keeps the study's integer scanline exactly.

use super::plane::{CropBox, Plane};
use crate::profile::Profile;
use image::GrayImage;
use serde::{Deserialize, Serialize};

/// How the edge row of a column is located.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum Edge {
    /// The topmost foreground pixel, refined to the half-contrast crossing of the blurred channel
    /// (default).
    #[default]
    Subpixel,
    /// The topmost foreground pixel (the study's definition).
    Pixel,
}

impl Edge {
    /// Parses `subpixel` or `pixel`.
    pub fn parse(s: &str) -> crate::Result<Edge> {
        match s {
            "subpixel" => Ok(Edge::Subpixel),
            "pixel" => Ok(Edge::Pixel),
            _ => Err(crate::Error::param(
                "edge",
                format!("`{s}` is not one of subpixel, pixel"),
            )),
        }
    }
    /// Table name.
    pub fn name(self) -> &'static str {
        match self {
            Edge::Subpixel => "subpixel",
            Edge::Pixel => "pixel",
        }
    }
}

/// The profile of `mask` (the crop `crop` of an image `image_height` rows tall): height of
/// column `x` = `image_height − (crop.y0 + t)`, where `t` is the topmost foreground row — i.e.
/// measured upward from the image's bottom edge, in px. Columns without foreground are invalid.
pub fn scan(mask: &GrayImage, crop: CropBox, image_height: u32, um_per_px: Option<f64>) -> Profile {
    let (w, h) = mask.dimensions();
    let raw = mask.as_raw();
    let mut heights = vec![0.0; w as usize];
    let mut valid = vec![false; w as usize];
    let mut remaining = w as usize;
    // Row-major scan from the top: each column's first hit is its topmost pixel.
    for y in 0..h as usize {
        let row = &raw[y * w as usize..(y + 1) * w as usize];
        for (x, v) in row.iter().enumerate() {
            if *v != 0 && !valid[x] {
                valid[x] = true;
                heights[x] = (image_height as f64) - (crop.y0 as f64 + y as f64);
                remaining -= 1;
            }
        }
        if remaining == 0 {
            break;
        }
    }
    Profile {
        x0: crop.x0 as usize,
        heights_px: heights,
        valid,
        um_per_px,
    }
}

/// Refines `profile` (from [`scan`] of the same crop) in place. `planes` are the blurred,
/// *linear* colour planes of the crop (R, G, B — or the single gray plane): in each valid column
/// the plate colour `B` is the mean over `m` rows ending `a` rows above the topmost pixel, the
/// tissue colour `F` the mean over `m` rows starting `a` rows below it (`a = ⌈2.5σ⌉ + 1`,
/// `m = max(3, ⌈σ⌉)`); the tissue fraction of row `y` is `α(y) = (c(y) − B)·(F − B)/|F − B|²`,
/// which is linear in the blurred pixel values and so exactly 0.5 at a blurred step's edge; the
/// edge is the linearly interpolated row, within `a` of the topmost pixel, where α crosses 0.5
/// (pixel-centre convention). Columns where a window leaves the crop, `|F − B|` is below 4 grey
/// levels, or no crossing is found keep the integer row.
pub fn refine(
    profile: &mut Profile,
    planes: &[&Plane],
    crop: CropBox,
    image_height: u32,
    sigma: f64,
) {
    let a = (2.5 * sigma).ceil() as isize + 1;
    let m = (sigma.ceil() as isize).max(3);
    let h = planes[0].height as isize;
    let k = planes.len();
    for (x, (ht, ok)) in profile
        .heights_px
        .iter_mut()
        .zip(&profile.valid)
        .enumerate()
    {
        if !ok {
            continue;
        }
        let t = (image_height as f64 - *ht - crop.y0 as f64).round() as isize;
        let (b0, f1) = (t - a - m, t + a + m);
        if b0 < 0 || f1 >= h {
            continue;
        }
        let mut bg = [0f32; 3];
        let mut fg = [0f32; 3];
        for (j, p) in planes.iter().enumerate() {
            bg[j] = (b0..t - a).map(|y| p.get(x, y as usize)).sum::<f32>() / m as f32;
            fg[j] = (t + a + 1..=f1).map(|y| p.get(x, y as usize)).sum::<f32>() / m as f32;
        }
        let d: Vec<f32> = (0..k).map(|j| fg[j] - bg[j]).collect();
        let d2: f32 = d.iter().map(|v| v * v).sum();
        if d2 < 16.0 {
            continue;
        }
        let alpha = |y: isize| -> f32 {
            (0..k)
                .map(|j| (planes[j].get(x, y as usize) - bg[j]) * d[j])
                .sum::<f32>()
                / d2
        };
        // The 0.5 crossing nearest to t.
        let mut best: Option<f64> = None;
        let mut v0 = alpha(t - a);
        for y in t - a..t + a {
            let v1 = alpha(y + 1);
            if v0 < 0.5 && v1 >= 0.5 {
                let sub = y as f64 + ((0.5 - v0) / (v1 - v0)) as f64;
                if best.is_none_or(|b| (sub - t as f64).abs() < (b - t as f64).abs()) {
                    best = Some(sub);
                }
            }
            v0 = v1;
        }
        if let Some(sub) = best {
            // Row `sub` is where pixel centres cross half-way; the integer scanline's row t has
            // its centre half a pixel below the edge on average, so the heights agree in mean.
            *ht = image_height as f64 - (crop.y0 as f64 + sub + 0.5);
        }
    }
}

/// Hysteresis (the segmentation's second level): extends each valid column of `profile`
/// (from [`scan`] of the crop `crop` of an image `image_height` rows tall) upward through the
/// contiguous pixels of the quantised channel `q` that lie at least `frac` of the way from the
/// plate's level `plate` to the column's threshold `levels[x]` — at most `max_px` rows. A run
/// that would go further, or reach the crop's top row, is not a paler band under the face but
/// something else standing there (a shadow, the plate itself), and the column keeps its edge.
/// Returns the number of columns extended.
#[allow(clippy::too_many_arguments)]
pub fn extend_up(
    profile: &mut Profile,
    q: &GrayImage,
    plate: u8,
    levels: &[u8],
    frac: f64,
    max_px: u32,
    crop: CropBox,
    image_height: u32,
) -> usize {
    if frac >= 1.0 {
        return 0;
    }
    let w = q.width() as usize;
    let raw = q.as_raw();
    let mut n = 0;
    for (x, (ht, ok)) in profile
        .heights_px
        .iter_mut()
        .zip(&profile.valid)
        .enumerate()
    {
        if !ok {
            continue;
        }
        let t = (image_height as f64 - *ht - crop.y0 as f64).round() as i64;
        let (p, l) = (plate as f64, levels[x] as f64);
        if (l - p).abs() < 2.0 {
            continue;
        }
        let low = p + frac * (l - p);
        let pass = |v: u8| {
            if l > p {
                v as f64 > low
            } else {
                (v as f64) < low
            }
        };
        let mut top = t;
        let mut stopped = false;
        while top > 0 && t - top < max_px as i64 {
            if pass(raw[(top - 1) as usize * w + x]) {
                top -= 1;
            } else {
                stopped = true;
                break;
            }
        }
        if stopped && top < t {
            *ht += (t - top) as f64;
            n += 1;
        }
    }
    n
}

#[cfg(test)]
mod tests {
    use super::*;
    use image::Luma;

    #[test]
    fn topmost_pixel_per_column() {
        // Column 0: top at row 1; column 1: empty; column 2: top at row 3.
        let m = GrayImage::from_fn(3, 4, |x, y| {
            Luma([if (x == 0 && y >= 1) || (x == 2 && y == 3) {
                255
            } else {
                0
            }])
        });
        let crop = CropBox {
            x0: 10,
            y0: 5,
            x1: 13,
            y1: 9,
        };
        let p = scan(&m, crop, 100, None);
        assert_eq!(p.x0, 10);
        assert_eq!(p.valid, vec![true, false, true]);
        assert_eq!(p.heights_px[0], 100.0 - 6.0);
        assert_eq!(p.heights_px[2], 100.0 - 8.0);
        assert_eq!(p.valid_count(), 2);
    }

    #[test]
    fn refinement_finds_the_half_contrast_row_whatever_the_contrast() {
        // A blurred step whose 50 % point lies at row 20.3 (boundary at 20.8 in continuous
        // coordinates), with tissue levels 100 and 200 in two columns; a global threshold of 80
        // would put the two edges at different rows, the refinement puts both at 20.3.
        let sigma = 2.0;
        let erf_step = |y: f64| 0.5 * (1.0 + libm_erf((y - 20.3) / (sigma * 2f64.sqrt())));
        let (w, hgt) = (2usize, 60usize);
        let mut data = vec![0f32; w * hgt];
        for y in 0..hgt {
            data[y * w] = (10.0 + 90.0 * erf_step(y as f64)) as f32;
            data[y * w + 1] = (10.0 + 190.0 * erf_step(y as f64)) as f32;
        }
        let plane = Plane {
            width: w,
            height: hgt,
            data,
        };
        let mask = GrayImage::from_fn(2, 60, |x, y| {
            Luma([if plane.get(x as usize, y as usize) > 80.0 {
                255
            } else {
                0
            }])
        });
        let crop = CropBox {
            x0: 0,
            y0: 0,
            x1: 2,
            y1: 60,
        };
        let mut p = scan(&mask, crop, 100, None);
        assert_ne!(p.heights_px[0], p.heights_px[1], "the integer edges differ");
        refine(&mut p, &[&plane], crop, 100, sigma);
        for hgt in &p.heights_px {
            assert!((hgt - (100.0 - 20.8)).abs() < 0.02, "{hgt}");
        }
    }

    /// erf by Abramowitz–Stegun 7.1.26 (|error| < 1.5e-7), enough for a test signal.
    fn libm_erf(x: f64) -> f64 {
        let t = 1.0 / (1.0 + 0.3275911 * x.abs());
        let y = 1.0
            - (((((1.061405429 * t - 1.453152027) * t) + 1.421413741) * t - 0.284496736) * t
                + 0.254829592)
                * t
                * (-x * x).exp();
        if x >= 0.0 {
            y
        } else {
            -y
        }
    }
}
