//! Colour-space conversion (the method's step 3): the channel on which the stalk is segmented.
//!
//! Scales follow OpenCV's 8-bit conventions so thresholds read the same: gray (BT.601 luma),
//! HSV with H in [0, 180) and S, V in [0, 255], CIE L*a*b* (D65, sRGB) with L·255/100 and
//! a + 128, b + 128, and ΔE76 — the Lab distance from the background colour — scaled ×2.55
//! (ΔE 100 → 255). Every channel is quantised to 8 bits (rounded, saturated) for Otsu.

use super::plane::{Plane, Rgb};
use crate::error::{Error, Result};
use image::GrayImage;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

/// The channel to segment on.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum Channel {
    /// BT.601 luma: 0.299 R + 0.587 G + 0.114 B.
    Gray,
    /// HSV hue (0–180, OpenCV scale). Circular; weak on gray plates.
    HsvH,
    /// HSV saturation (0–255).
    HsvS,
    /// HSV value = max(R, G, B).
    HsvV,
    /// CIE L* (×2.55).
    LabL,
    /// CIE a* (+128): green–red.
    LabA,
    /// CIE b* (+128): blue–yellow.
    LabB,
    /// ΔE76 from the background colour sampled in the crop (×2.55). The default: it separates a
    /// pale stalk from dark and light plates alike (see the README's channel measurements).
    #[default]
    DeltaE,
}

impl Channel {
    /// Every channel, in CLI order.
    pub const ALL: [Channel; 8] = [
        Channel::Gray,
        Channel::HsvH,
        Channel::HsvS,
        Channel::HsvV,
        Channel::LabL,
        Channel::LabA,
        Channel::LabB,
        Channel::DeltaE,
    ];

    /// The CLI / table name.
    pub fn name(self) -> &'static str {
        match self {
            Channel::Gray => "gray",
            Channel::HsvH => "hsv-h",
            Channel::HsvS => "hsv-s",
            Channel::HsvV => "hsv-v",
            Channel::LabL => "lab-l",
            Channel::LabA => "lab-a",
            Channel::LabB => "lab-b",
            Channel::DeltaE => "delta-e",
        }
    }

    /// Parses a CLI name (also accepts `h`, `s`, `v`, `l`, `a`, `b`, `de`, `grey`).
    pub fn parse(s: &str) -> Result<Channel> {
        let c = match s.to_ascii_lowercase().as_str() {
            "gray" | "grey" => Channel::Gray,
            "hsv-h" | "h" => Channel::HsvH,
            "hsv-s" | "s" => Channel::HsvS,
            "hsv-v" | "v" => Channel::HsvV,
            "lab-l" | "l" => Channel::LabL,
            "lab-a" | "a" => Channel::LabA,
            "lab-b" | "b" => Channel::LabB,
            "delta-e" | "de" | "deltae" => Channel::DeltaE,
            _ => {
                let names: Vec<_> = Channel::ALL.iter().map(|c| c.name()).collect();
                return Err(Error::param(
                    "channel",
                    format!("unknown channel `{s}` (one of: {})", names.join(", ")),
                ));
            }
        };
        Ok(c)
    }

    /// Whether the channel is a linear combination of R, G, B, so that blurring commutes
    /// with the conversion (the pipeline then converts first and blurs one plane).
    pub fn is_linear(self) -> bool {
        matches!(self, Channel::Gray)
    }
}

/// sRGB (0–255) to linear light (0–1), exactly.
fn srgb_to_linear_exact(v: f64) -> f64 {
    let c = (v / 255.0).clamp(0.0, 1.0);
    if c <= 0.04045 {
        c / 12.92
    } else {
        ((c + 0.055) / 1.055).powf(2.4)
    }
}

/// Entries of the sRGB → linear table: 16 per grey level.
const LUT_N: usize = 255 * 16 + 2;

fn linear_lut() -> &'static [f32; LUT_N] {
    static LUT: std::sync::OnceLock<Box<[f32; LUT_N]>> = std::sync::OnceLock::new();
    LUT.get_or_init(|| {
        let mut t = Box::new([0f32; LUT_N]);
        for (i, v) in t.iter_mut().enumerate() {
            *v = srgb_to_linear_exact(i as f64 / 16.0) as f32;
        }
        t
    })
}

/// sRGB (0–255) to linear light (0–1): a table at 1/16 grey level with linear interpolation
/// (error below 2·10⁻⁶ of full scale; blurred values are fractional, so a 256-entry table would
/// not do).
#[inline]
fn lin(lut: &[f32; LUT_N], v: f32) -> f32 {
    let t = v.clamp(0.0, 255.0) * 16.0;
    // t ≤ 4080, so the `min` never binds; it lets the compiler drop the bounds checks.
    let i = (t as usize).min(LUT_N - 2);
    let f = t - i as f32;
    lut[i] + f * (lut[i + 1] - lut[i])
}

#[cfg(test)]
fn srgb_to_linear(v: f32) -> f32 {
    lin(linear_lut(), v)
}

/// Cube root of a positive number: a bit-level first guess (within 3.5 %) refined by one Halley
/// step (cubic convergence: relative error below 5·10⁻⁵, i.e. < 0.006 in L*), far cheaper than
/// libm's `cbrtf`.
#[inline]
fn fast_cbrt(x: f32) -> f32 {
    let y = f32::from_bits(x.to_bits() / 3 + 709_921_077);
    let y3 = y * y * y;
    y * (y3 + 2.0 * x) / (2.0 * y3 + x)
}

#[inline]
fn lab_f(t: f32) -> f32 {
    const D: f32 = 6.0 / 29.0;
    if t > D * D * D {
        fast_cbrt(t)
    } else {
        t / (3.0 * D * D) + 4.0 / 29.0
    }
}

/// CIE L*a*b* (D65) of an sRGB colour on the 0–255 scale: (L in 0–100, a, b).
#[inline]
pub fn srgb_to_lab(r: f32, g: f32, b: f32) -> [f32; 3] {
    let lut = linear_lut();
    let (r, g, b) = (lin(lut, r), lin(lut, g), lin(lut, b));
    // sRGB → XYZ (D65), normalised by the white point (0.95047, 1, 1.08883) — folded into the
    // first and third rows.
    const WX: f32 = 1.0 / 0.950_47;
    const WZ: f32 = 1.0 / 1.088_83;
    let x = (0.412_456_4 * WX) * r + (0.357_576_1 * WX) * g + (0.180_437_5 * WX) * b;
    let y = 0.212_672_9 * r + 0.715_152_2 * g + 0.072_175 * b;
    let z = (0.019_333_9 * WZ) * r + (0.119_192 * WZ) * g + (0.950_304_1 * WZ) * b;
    let (fx, fy, fz) = (lab_f(x), lab_f(y), lab_f(z));
    [116.0 * fy - 16.0, 500.0 * (fx - fy), 200.0 * (fy - fz)]
}

/// `srgb_to_lab` of every pixel of three rows, into `out` — the same arithmetic in the same
/// order (so the same bits), eight pixels at a time so that the matrix and the cube roots run
/// in vector registers (the table look-ups stay scalar).
pub fn srgb_to_lab_row(r: &[f32], g: &[f32], b: &[f32], out: &mut [[f32; 3]]) {
    const L: usize = 8;
    const WX: f32 = 1.0 / 0.950_47;
    const WZ: f32 = 1.0 / 1.088_83;
    let n = out.len().min(r.len()).min(g.len()).min(b.len());
    let lut = linear_lut();
    let blocks = n / L;
    for k in 0..blocks {
        let o = k * L;
        let (mut lr, mut lg, mut lb) = ([0f32; L], [0f32; L], [0f32; L]);
        for i in 0..L {
            lr[i] = lin(lut, r[o + i]);
            lg[i] = lin(lut, g[o + i]);
            lb[i] = lin(lut, b[o + i]);
        }
        let (mut fx, mut fy, mut fz) = ([0f32; L], [0f32; L], [0f32; L]);
        for i in 0..L {
            let (r, g, b) = (lr[i], lg[i], lb[i]);
            fx[i] = lab_f((0.412_456_4 * WX) * r + (0.357_576_1 * WX) * g + (0.180_437_5 * WX) * b);
            fy[i] = lab_f(0.212_672_9 * r + 0.715_152_2 * g + 0.072_175 * b);
            fz[i] = lab_f((0.019_333_9 * WZ) * r + (0.119_192 * WZ) * g + (0.950_304_1 * WZ) * b);
        }
        for i in 0..L {
            out[o + i] = [
                116.0 * fy[i] - 16.0,
                500.0 * (fx[i] - fy[i]),
                200.0 * (fy[i] - fz[i]),
            ];
        }
    }
    for i in blocks * L..n {
        out[i] = srgb_to_lab(r[i], g[i], b[i]);
    }
}

/// HSV of an RGB colour (0–255): H in [0, 180), S and V in [0, 255] (OpenCV 8-bit scales).
#[inline]
pub fn rgb_to_hsv(r: f32, g: f32, b: f32) -> [f32; 3] {
    let v = r.max(g).max(b);
    let mn = r.min(g).min(b);
    let d = v - mn;
    let s = if v > 0.0 { 255.0 * d / v } else { 0.0 };
    let h = if d <= 0.0 {
        0.0
    } else if v == r {
        60.0 * (g - b) / d
    } else if v == g {
        120.0 + 60.0 * (b - r) / d
    } else {
        240.0 + 60.0 * (r - g) / d
    };
    let h = if h < 0.0 { h + 360.0 } else { h };
    [h / 2.0, s, v]
}

/// The value of `channel` for one RGB colour; `bg_lab` is the background colour for ΔE.
#[inline]
pub fn pixel_value(channel: Channel, r: f32, g: f32, b: f32, bg_lab: [f32; 3]) -> f32 {
    match channel {
        Channel::Gray => 0.299 * r + 0.587 * g + 0.114 * b,
        Channel::HsvH => rgb_to_hsv(r, g, b)[0],
        Channel::HsvS => rgb_to_hsv(r, g, b)[1],
        Channel::HsvV => r.max(g).max(b),
        Channel::LabL => srgb_to_lab(r, g, b)[0] * 2.55,
        Channel::LabA => srgb_to_lab(r, g, b)[1] + 128.0,
        Channel::LabB => srgb_to_lab(r, g, b)[2] + 128.0,
        Channel::DeltaE => {
            let l = srgb_to_lab(r, g, b);
            let (dl, da, db) = (l[0] - bg_lab[0], l[1] - bg_lab[1], l[2] - bg_lab[2]);
            (dl * dl + da * da + db * db).sqrt() * 2.55
        }
    }
}

/// Converts three planes to one channel (f32, channel scale as documented above).
pub fn convert(rgb: &Rgb, channel: Channel, bg_lab: [f32; 3]) -> Plane {
    let (w, h) = (rgb.width(), rgb.height());
    let mut out = vec![0f32; w * h];
    out.par_chunks_mut(w).enumerate().for_each(|(y, o)| {
        let (r, g, b) = (rgb.r.row(y), rgb.g.row(y), rgb.b.row(y));
        let lab_of = |f: &dyn Fn([f32; 3]) -> f32, o: &mut [f32]| {
            let mut lab = vec![[0f32; 3]; w];
            srgb_to_lab_row(r, g, b, &mut lab);
            for (o, l) in o.iter_mut().zip(&lab) {
                *o = f(*l);
            }
        };
        match channel {
            // The same expressions as `pixel_value`, on a row converted at once.
            Channel::LabL => lab_of(&|l| l[0] * 2.55, o),
            Channel::LabA => lab_of(&|l| l[1] + 128.0, o),
            Channel::LabB => lab_of(&|l| l[2] + 128.0, o),
            Channel::DeltaE => lab_of(
                &|l| {
                    let (dl, da, db) = (l[0] - bg_lab[0], l[1] - bg_lab[1], l[2] - bg_lab[2]);
                    (dl * dl + da * da + db * db).sqrt() * 2.55
                },
                o,
            ),
            _ => {
                for x in 0..w {
                    o[x] = pixel_value(channel, r[x], g[x], b[x], bg_lab);
                }
            }
        }
    });
    Plane {
        width: w,
        height: h,
        data: out,
    }
}

/// `v.round().clamp(0.0, 255.0) as u8` (round half away from zero, saturating, NaN → 0) without
/// the libm call `round` costs on baseline x86-64: truncation and the fraction are exact for
/// 0 ≤ v < 255, so the result is the same for every f32.
#[inline]
pub fn round_u8(v: f32) -> u8 {
    // NaN and v ≤ 0 both land here (a comparison with NaN is false).
    if v.is_nan() || v <= 0.0 {
        0
    } else if v >= 255.0 {
        255
    } else {
        let i = v as u32;
        (i + ((v - i as f32) >= 0.5) as u32) as u8
    }
}

/// Quantises a channel plane to 8 bits (rounded, saturated at 0 and 255).
pub fn quantise(p: &Plane) -> GrayImage {
    let data = p.data.iter().map(|v| round_u8(*v)).collect();
    GrayImage::from_raw(p.width as u32, p.height as u32, data).expect("size matches")
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The eight-at-a-time row conversion gives the scalar conversion's bits, on every grey
    /// level's fractions, saturated values and a tail shorter than a block.
    /// `round_u8` is `round().clamp(0, 255) as u8` on every f32 between −2 and 258 in steps
    /// of 2⁻¹⁰, at the halves and their neighbours, and on NaN and the infinities.
    #[test]
    fn round_u8_is_the_libm_expression() {
        let want = |v: f32| v.round().clamp(0.0, 255.0) as u8;
        let mut vals: Vec<f32> = (-2048..(258 * 1024)).map(|k| k as f32 / 1024.0).collect();
        for k in 0..256 {
            let h = k as f32 + 0.5;
            vals.extend([
                h,
                f32::from_bits(h.to_bits() - 1),
                f32::from_bits(h.to_bits() + 1),
            ]);
        }
        vals.extend([
            f32::NAN,
            f32::INFINITY,
            f32::NEG_INFINITY,
            -0.0,
            0.49999997,
            254.5,
        ]);
        for v in vals {
            assert_eq!(round_u8(v), want(v), "v = {v:e}");
        }
    }

    #[test]
    fn lab_row_is_bitwise_the_scalar_conversion() {
        let n = 4099;
        let v = |i: usize, k: usize| ((i * (7 + 3 * k)) % 4200) as f32 * 0.0625 - 5.0;
        let (r, g, b): (Vec<f32>, Vec<f32>, Vec<f32>) = (
            (0..n).map(|i| v(i, 0)).collect(),
            (0..n).map(|i| v(i, 1)).collect(),
            (0..n).map(|i| v(i, 2)).collect(),
        );
        let mut out = vec![[0f32; 3]; n];
        srgb_to_lab_row(&r, &g, &b, &mut out);
        for i in 0..n {
            let want = srgb_to_lab(r[i], g[i], b[i]);
            for c in 0..3 {
                assert_eq!(
                    out[i][c].to_bits(),
                    want[c].to_bits(),
                    "pixel {i} channel {c}"
                );
            }
        }
    }

    #[test]
    fn reference_colours() {
        // Values from the CIE formulas (and OpenCV's cvtColor on 8-bit input, which rounds):
        // white → L 100, a 0, b 0; black → 0; pure red sRGB → L 53.24, a 80.09, b 67.20.
        let w = srgb_to_lab(255.0, 255.0, 255.0);
        assert!(
            (w[0] - 100.0).abs() < 0.01 && w[1].abs() < 0.01 && w[2].abs() < 0.01,
            "{w:?}"
        );
        let k = srgb_to_lab(0.0, 0.0, 0.0);
        assert!(k[0].abs() < 1e-4);
        let r = srgb_to_lab(255.0, 0.0, 0.0);
        assert!(
            (r[0] - 53.24).abs() < 0.02
                && (r[1] - 80.09).abs() < 0.05
                && (r[2] - 67.20).abs() < 0.05,
            "{r:?}"
        );
        // HSV: pure green → H 60 (of 180), S 255, V 255; gray → S 0.
        assert_eq!(rgb_to_hsv(0.0, 255.0, 0.0), [60.0, 255.0, 255.0]);
        assert_eq!(rgb_to_hsv(90.0, 90.0, 90.0)[1], 0.0);
        // BT.601 luma of (100, 150, 200) = 29.9 + 88.05 + 22.8 = 140.75.
        assert!((pixel_value(Channel::Gray, 100.0, 150.0, 200.0, [0.0; 3]) - 140.75).abs() < 1e-3);
        // ΔE from itself is 0; from black to white it is 100 → 255.
        let de = pixel_value(Channel::DeltaE, 255.0, 255.0, 255.0, k);
        assert!((de - 255.0).abs() < 0.05, "{de}");
    }

    #[test]
    fn fast_paths_match_the_exact_formulas() {
        for i in 0..=2550 {
            let v = i as f32 / 10.0;
            let exact = srgb_to_linear_exact(v as f64);
            assert!((srgb_to_linear(v) as f64 - exact).abs() < 2e-6, "{v}");
        }
        for i in 1..10_000 {
            let x = i as f32 * 1e-4;
            assert!(
                (fast_cbrt(x) as f64 - (x as f64).cbrt()).abs() / (x as f64).cbrt() < 5e-5,
                "{x}"
            );
        }
    }

    #[test]
    fn parse_names() {
        for c in Channel::ALL {
            assert_eq!(Channel::parse(c.name()).unwrap(), c);
        }
        assert!(Channel::parse("ir")
            .unwrap_err()
            .to_string()
            .contains("delta-e"));
    }
}
