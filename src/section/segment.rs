//! Region segmentation (the method's step 4): a threshold level (Otsu's method by default, or
//! fixed) and the stalk/background polarity, then the binary mask (255 = stalk).

use crate::error::{Error, Result};
use image::GrayImage;
use imageproc::contrast::ThresholdType;
use serde::{Deserialize, Serialize};

/// How the threshold level is chosen.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum Level {
    /// Otsu's method on the crop's 8-bit channel histogram (default).
    #[default]
    Otsu,
    /// A fixed level on the channel's 8-bit scale (`--threshold N`).
    Fixed(u8),
}

/// Whether the stalk is brighter or darker than the background in the chosen channel.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum Polarity {
    /// Decided per image: the stalk side is the crop's bottom band, the background its top band
    /// (default).
    #[default]
    Auto,
    /// Stalk pixels are above the level.
    Bright,
    /// Stalk pixels are at or below the level.
    Dark,
}

impl Polarity {
    /// Parses `auto`, `bright` or `dark`.
    pub fn parse(s: &str) -> Result<Polarity> {
        match s {
            "auto" => Ok(Polarity::Auto),
            "bright" => Ok(Polarity::Bright),
            "dark" => Ok(Polarity::Dark),
            _ => Err(Error::param(
                "polarity",
                format!("`{s}` is not one of auto, bright, dark"),
            )),
        }
    }
    /// The name used in tables.
    pub fn name(self) -> &'static str {
        match self {
            Polarity::Auto => "auto",
            Polarity::Bright => "bright",
            Polarity::Dark => "dark",
        }
    }
}

/// Parameters of the segmentation.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SegmentParams {
    /// Threshold level (default Otsu).
    pub level: Level,
    /// Stalk polarity (default auto).
    pub polarity: Polarity,
    /// Width of the column bands that get their own Otsu level, px (default 256; 0 = one global
    /// level; not used with `Edge::Pixel`, the study's scanline). A band keeps its own level only where its histogram is clearly two-class
    /// (between-class variance ≥ `band_separation` of the total, each class ≥ 5 % of its
    /// pixels); levels are interpolated linearly between band centres.
    pub band_px: u32,
    /// Smallest between-class share of the variance for a band's own level (dimensionless,
    /// default 0.6).
    pub band_separation: f64,
    /// Hysteresis: a column's foreground is extended upward through pixels that lie at least
    /// this fraction of the way from the plate's level to the threshold (dimensionless, default
    /// 0.5; 1 = no extension; not used with `Edge::Pixel`) — so a paler band of translucent tissue just under the face stays
    /// part of the stalk.
    pub hysteresis: f64,
    /// Longest upward extension per column, px (default 64).
    pub hysteresis_max_px: u32,
}

impl Default for SegmentParams {
    fn default() -> Self {
        SegmentParams {
            level: Level::Otsu,
            polarity: Polarity::Auto,
            band_px: 256,
            band_separation: 0.6,
            hysteresis: 0.5,
            hysteresis_max_px: 64,
        }
    }
}

impl SegmentParams {
    /// Checks the parameters.
    pub fn validate(&self) -> Result<()> {
        if !(0.0..=1.0).contains(&self.band_separation) {
            return Err(Error::param("band_separation", "must lie in [0, 1]"));
        }
        if !(self.hysteresis > 0.0 && self.hysteresis <= 1.0) {
            return Err(Error::param(
                "hysteresis",
                format!("must lie in (0, 1], got {}", self.hysteresis),
            ));
        }
        Ok(())
    }
}

/// Otsu's level of a 256-bin histogram and the between-class share of the variance (0 for a
/// one-valued histogram).
pub fn otsu_hist(hist: &[u64; 256]) -> (u8, f64) {
    let n: u64 = hist.iter().sum();
    if n == 0 {
        return (0, 0.0);
    }
    let total: f64 = hist
        .iter()
        .enumerate()
        .map(|(i, c)| i as f64 * *c as f64)
        .sum();
    let mean = total / n as f64;
    let var: f64 = hist
        .iter()
        .enumerate()
        .map(|(i, c)| (i as f64 - mean).powi(2) * *c as f64)
        .sum::<f64>()
        / n as f64;
    let (mut w0, mut s0) = (0f64, 0f64);
    let (mut best, mut level) = (-1.0, 0u8);
    for (t, c) in hist.iter().enumerate().take(255) {
        w0 += *c as f64;
        s0 += t as f64 * *c as f64;
        let w1 = n as f64 - w0;
        if w0 == 0.0 || w1 == 0.0 {
            continue;
        }
        let (m0, m1) = (s0 / w0, (total - s0) / w1);
        let b = w0 * w1 * (m0 - m1).powi(2);
        if b > best {
            best = b;
            level = t as u8;
        }
    }
    let share = if var > 0.0 {
        (best / (n as f64 * n as f64)) / var
    } else {
        0.0
    };
    (level, share.clamp(0.0, 1.0))
}

/// Per-column threshold levels: `global` everywhere, or (with `band_px` > 0) each band's own
/// Otsu level where its histogram is clearly two-class (see [`SegmentParams::band_px`]),
/// interpolated linearly between band centres.
pub fn column_levels(img: &GrayImage, global: u8, p: &SegmentParams) -> Vec<u8> {
    let (w, h) = (img.width() as usize, img.height() as usize);
    let bw = p.band_px as usize;
    if bw == 0 || w < 2 * bw {
        return vec![global; w];
    }
    let nb = w.div_ceil(bw);
    let raw = img.as_raw();
    let mut centres = Vec::with_capacity(nb);
    let mut levels = Vec::with_capacity(nb);
    for k in 0..nb {
        let (x0, x1) = (k * w / nb, (k + 1) * w / nb);
        let mut hist = [0u64; 256];
        for y in 0..h {
            for v in &raw[y * w + x0..y * w + x1] {
                hist[*v as usize] += 1;
            }
        }
        let (t, share) = otsu_hist(&hist);
        let n = ((x1 - x0) * h) as u64;
        let below: u64 = hist[..=t as usize].iter().sum();
        let balanced = below * 20 >= n && (n - below) * 20 >= n;
        centres.push((x0 + x1) as f64 / 2.0);
        levels.push(if share >= p.band_separation && balanced {
            t as f64
        } else {
            global as f64
        });
    }
    (0..w)
        .map(|x| {
            let c = x as f64 + 0.5;
            let v = if c <= centres[0] {
                levels[0]
            } else if c >= centres[nb - 1] {
                levels[nb - 1]
            } else {
                let k = centres.iter().position(|m| *m > c).expect("inside") - 1;
                let f = (c - centres[k]) / (centres[k + 1] - centres[k]);
                levels[k] * (1.0 - f) + levels[k + 1] * f
            };
            v.round().clamp(0.0, 255.0) as u8
        })
        .collect()
}

/// The binary stalk mask with one level per column (see [`threshold`]).
///
/// # Panics
/// When `polarity` is `Auto`, or `levels` does not have one entry per column.
pub fn threshold_columns(img: &GrayImage, levels: &[u8], polarity: Polarity) -> GrayImage {
    assert_eq!(levels.len(), img.width() as usize);
    if levels.iter().all(|l| *l == levels[0]) {
        return threshold(img, levels[0], polarity);
    }
    let bright = match polarity {
        Polarity::Bright => true,
        Polarity::Dark => false,
        Polarity::Auto => panic!("threshold: resolve the polarity first"),
    };
    let w = img.width() as usize;
    let data = img
        .as_raw()
        .iter()
        .enumerate()
        .map(|(i, v)| {
            let fg = if bright {
                *v > levels[i % w]
            } else {
                *v <= levels[i % w]
            };
            if fg {
                255
            } else {
                0
            }
        })
        .collect();
    GrayImage::from_raw(img.width(), img.height(), data).expect("size")
}

/// The plate's level: the median channel value of the pixels `mask` marks as background.
pub fn plate_level(img: &GrayImage, mask: &GrayImage) -> Option<u8> {
    let mut hist = [0u64; 256];
    let mut n = 0u64;
    for (v, m) in img.as_raw().iter().zip(mask.as_raw()) {
        if *m == 0 {
            hist[*v as usize] += 1;
            n += 1;
        }
    }
    if n == 0 {
        return None;
    }
    let mut acc = 0;
    for (v, c) in hist.iter().enumerate() {
        acc += c;
        if acc * 2 >= n {
            return Some(v as u8);
        }
    }
    None
}

/// Otsu's threshold level of an 8-bit image (pixels above it form one class).
pub fn otsu_level(img: &GrayImage) -> u8 {
    imageproc::contrast::otsu_level(img)
}

fn median_of_rows(img: &GrayImage, rows: std::ops::Range<u32>) -> f64 {
    let mut hist = [0u64; 256];
    let mut n = 0u64;
    for y in rows {
        for x in 0..img.width() {
            hist[img.get_pixel(x, y).0[0] as usize] += 1;
            n += 1;
        }
    }
    let mut acc = 0;
    for (v, c) in hist.iter().enumerate() {
        acc += c;
        if acc * 2 >= n {
            return v as f64;
        }
    }
    255.0
}

/// Decides an automatic polarity: the crop's bottom band (10 % of its rows, at least one) is
/// stalk and its top band background, so the stalk is `Bright` when the bottom band's median is
/// higher. A fixed polarity is returned unchanged.
pub fn resolve_polarity(img: &GrayImage, p: Polarity) -> Polarity {
    if p != Polarity::Auto {
        return p;
    }
    let h = img.height();
    let band = (h / 10).max(1);
    let top = median_of_rows(img, 0..band);
    let bottom = median_of_rows(img, h - band..h);
    if bottom >= top {
        Polarity::Bright
    } else {
        Polarity::Dark
    }
}

/// The binary stalk mask: 255 where the pixel is on the stalk side of `level`.
///
/// # Panics
/// When `polarity` is `Auto` (resolve it first).
pub fn threshold(img: &GrayImage, level: u8, polarity: Polarity) -> GrayImage {
    match polarity {
        Polarity::Bright => imageproc::contrast::threshold(img, level, ThresholdType::Binary),
        Polarity::Dark => imageproc::contrast::threshold(img, level, ThresholdType::BinaryInverted),
        Polarity::Auto => panic!("threshold: resolve the polarity first"),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn otsu_splits_two_levels_and_polarity_follows_bands() {
        // Top half 40, bottom half 200: Otsu's level lies in [40, 200).
        let img = GrayImage::from_fn(10, 20, |_, y| image::Luma([if y < 10 { 40 } else { 200 }]));
        let t = otsu_level(&img);
        assert!((40..200).contains(&t), "{t}");
        assert_eq!(resolve_polarity(&img, Polarity::Auto), Polarity::Bright);
        let m = threshold(&img, t, Polarity::Bright);
        assert_eq!(m.get_pixel(0, 0).0[0], 0);
        assert_eq!(m.get_pixel(0, 19).0[0], 255);
        // Light plate: stalk darker → Dark, and the mask still marks the bottom.
        let inv = GrayImage::from_fn(10, 20, |_, y| image::Luma([if y < 10 { 220 } else { 90 }]));
        assert_eq!(resolve_polarity(&inv, Polarity::Auto), Polarity::Dark);
        let m = threshold(&inv, otsu_level(&inv), Polarity::Dark);
        assert_eq!(m.get_pixel(3, 19).0[0], 255);
        assert_eq!(m.get_pixel(3, 0).0[0], 0);
    }
}
