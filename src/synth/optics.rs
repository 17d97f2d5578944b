//! A second appearance family for generated sections, built from physical parameters and
//! independent of the one the section pipeline was developed on ([`super::appearance`]).
//!
//! Everything is computed in *linear light* (reflectance × irradiance), as a camera sees it,
//! and only the sensor output is gamma-encoded to sRGB — whereas the first family works on
//! sRGB values directly. In order:
//!
//! 1. reflectance: tissue of a drawn base colour with fibre streaks; **translucency** — light
//!    entering the cut face scatters under it, so the tissue is lighter (towards white) by
//!    `glow·exp(−d/glow_depth_px)` at depth `d` below the face (a glow band that fades
//!    downward); the plate's reflectance, darkened by the stalk's **soft shadow** (the
//!    silhouette offset by `shadow_offset_px` and blurred by `shadow_soft_px`, depth `shadow`);
//!    coverage mixes the two; dust marks on top;
//! 2. **specular highlights**: small bright spots on the wet face near its top;
//! 3. **defocus**: a Gaussian point-spread function of `defocus_px`, applied to linear light;
//! 4. irradiance: a linear **ramp** (falling by the fraction `ramp` across the frame, direction
//!    `ramp_angle_deg`) times **vignetting** (a quadratic fall-off reaching `1 − vignetting` at
//!    the corners);
//! 5. sensor: shot noise (variance ∝ signal) and read noise in linear units, sRGB encoding,
//!    8-bit quantisation.
//!
//! Low-contrast plates are drawn by their colour difference from the tissue
//! ([`plate_at_delta_e`]).

use super::appearance::{Coverage, Mark};
use crate::section::blur::{gaussian_blur, BlurParams};
use crate::section::colour::srgb_to_lab;
use crate::section::plane::Plane;
use image::RgbImage;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};
use serde::{Deserialize, Serialize};

/// Physical parameters of the optics family. Colours are the sRGB (0–255) appearance under
/// even, unit irradiance.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Optics {
    /// Plate colour (default [30, 30, 33], a dark plate).
    pub plate_rgb: [f32; 3],
    /// Tissue base colour (default [205, 222, 172]).
    pub tissue_rgb: [f32; 3],
    /// Relative amplitude of the fibre streaks in reflectance (default 0.05).
    pub streak_amp: f64,
    /// Relative irradiance drop across the frame along the ramp: the far side gets `1 − ramp`
    /// of the light of the near side (default 0; 0.8 = a five-fold ramp).
    pub ramp: f64,
    /// Direction of the ramp, degrees from the image's x axis (default 0).
    pub ramp_angle_deg: f64,
    /// Irradiance fall-off at the frame corners, fraction (default 0).
    pub vignetting: f64,
    /// Subsurface glow at the face: fraction of the way to white (default 0).
    pub glow: f64,
    /// Decay length of the glow below the face, px (default 30).
    pub glow_depth_px: f64,
    /// Number of specular highlights on the face (default 0).
    pub speculars: usize,
    /// Shadow depth on the plate: fraction of the light removed (default 0).
    pub shadow: f64,
    /// Offset of the shadow from the silhouette, px (x, y; default (0, −30): above the face).
    pub shadow_offset_px: (f64, f64),
    /// Penumbra: Gaussian σ of the shadow's edge, px (default 10).
    pub shadow_soft_px: f64,
    /// Defocus point-spread σ, px (default 1).
    pub defocus_px: f64,
    /// Read noise, linear units ×255 (default 0.6).
    pub read_noise: f64,
    /// Shot noise: variance per unit linear signal, linear units ×255 (default 0.4).
    pub shot_noise: f64,
}

impl Default for Optics {
    fn default() -> Self {
        Optics {
            plate_rgb: [30.0, 30.0, 33.0],
            tissue_rgb: [205.0, 222.0, 172.0],
            streak_amp: 0.05,
            ramp: 0.0,
            ramp_angle_deg: 0.0,
            vignetting: 0.0,
            glow: 0.0,
            glow_depth_px: 30.0,
            speculars: 0,
            shadow: 0.0,
            shadow_offset_px: (0.0, -30.0),
            shadow_soft_px: 10.0,
            defocus_px: 1.0,
            read_noise: 0.6,
            shot_noise: 0.4,
        }
    }
}

fn to_lin(v: f32) -> f32 {
    let c = (v / 255.0).clamp(0.0, 1.0);
    if c <= 0.04045 {
        c / 12.92
    } else {
        ((c + 0.055) / 1.055).powf(2.4)
    }
}

fn to_srgb(l: f32) -> f32 {
    let l = l.clamp(0.0, 1.0);
    255.0
        * if l <= 0.003_130_8 {
            12.92 * l
        } else {
            1.055 * l.powf(1.0 / 2.4) - 0.055
        }
}

/// sRGB (0–255) of a CIE L\*a\*b\* (D65) colour, clipped to the gamut.
pub fn lab_to_srgb(lab: [f32; 3]) -> [f32; 3] {
    let fy = (lab[0] + 16.0) / 116.0;
    let fx = fy + lab[1] / 500.0;
    let fz = fy - lab[2] / 200.0;
    let inv = |f: f32| {
        let d = 6.0 / 29.0;
        if f > d {
            f * f * f
        } else {
            3.0 * d * d * (f - 4.0 / 29.0)
        }
    };
    let (x, y, z) = (inv(fx) * 0.950_47, inv(fy), inv(fz) * 1.088_83);
    let r = 3.240_454_2 * x - 1.537_138_5 * y - 0.498_531_4 * z;
    let g = -0.969_266 * x + 1.876_010_8 * y + 0.041_556 * z;
    let b = 0.055_643_4 * x - 0.204_025_9 * y + 1.057_225_2 * z;
    [to_srgb(r), to_srgb(g), to_srgb(b)]
}

/// A plate colour about `de` (ΔE76) from `tissue`, in a random direction that keeps it in
/// gamut; returns the colour and its exact ΔE after rounding to the gamut.
pub fn plate_at_delta_e(tissue: [f32; 3], de: f64, rng: &mut ChaCha8Rng) -> ([f32; 3], f64) {
    let t = srgb_to_lab(tissue[0], tissue[1], tissue[2]);
    let mut best = (tissue, 0.0);
    for _ in 0..64 {
        // Mostly lighter or darker and less yellow: plates are near-neutral.
        let dir = [
            rng.gen_range(-1.0f32..1.0),
            rng.gen_range(-0.3f32..0.3),
            rng.gen_range(-1.0f32..0.2),
        ];
        let n = (dir[0] * dir[0] + dir[1] * dir[1] + dir[2] * dir[2])
            .sqrt()
            .max(1e-3);
        let lab = [
            t[0] + de as f32 * dir[0] / n,
            t[1] + de as f32 * dir[1] / n,
            t[2] + de as f32 * dir[2] / n,
        ];
        let rgb = lab_to_srgb(lab);
        let back = srgb_to_lab(rgb[0], rgb[1], rgb[2]);
        let got = (((back[0] - t[0]).powi(2) + (back[1] - t[1]).powi(2) + (back[2] - t[2]).powi(2))
            as f64)
            .sqrt();
        if (got - de).abs() < 0.25 {
            return (rgb, got);
        }
        if (got - de).abs() < (best.1 - de).abs() {
            best = (rgb, got);
        }
    }
    best
}

/// Renders the scene (`coverage`, `marks`; `top_rows` the true face row per column) with the
/// optics family (see the module doc). Deterministic in `seed`.
pub fn render(
    coverage: &Coverage,
    marks: &[Mark],
    top_rows: &[Option<f64>],
    o: &Optics,
    seed: u64,
) -> RgbImage {
    use rayon::prelude::*;
    let (w, h) = coverage.dimensions();
    let (wu, hu) = (w as usize, h as usize);
    let mut rng = ChaCha8Rng::seed_from_u64(seed ^ 0x0971_C5F4_A111_7E50);
    // Fibre streaks along x: a few sinusoids, unit RMS.
    let comps: Vec<(f64, f64, f64)> = (0..16)
        .map(|_| {
            (
                std::f64::consts::TAU / rng.gen_range(5.0..80.0),
                rng.gen_range(0.0..std::f64::consts::TAU),
                rng.gen_range(0.3..1.0),
            )
        })
        .collect();
    let mut streak: Vec<f32> = (0..wu)
        .map(|x| {
            comps
                .iter()
                .map(|(k, p, a)| a * (k * x as f64 + p).sin())
                .sum::<f64>() as f32
        })
        .collect();
    let rms = (streak.iter().map(|v| v * v).sum::<f32>() / wu.max(1) as f32)
        .sqrt()
        .max(1e-6);
    for v in &mut streak {
        *v /= rms;
    }
    let tissue = o.tissue_rgb.map(to_lin);
    let plate = o.plate_rgb.map(to_lin);
    // Shadow: the silhouette shifted by the offset, blurred by the penumbra.
    let shadow: Option<Plane> = (o.shadow > 0.0).then(|| {
        let (dx, dy) = (
            o.shadow_offset_px.0.round() as i64,
            o.shadow_offset_px.1.round() as i64,
        );
        let mut s = Plane::filled(wu, hu, 0.0);
        for y in 0..hu as i64 {
            for x in 0..wu as i64 {
                let (sx, sy) = (x - dx, y - dy);
                // Beyond the bottom edge the stalk continues (it is cut off by the frame).
                let sy = sy.min(hu as i64 - 1);
                if sx >= 0 && sy >= 0 && (sx as usize) < wu {
                    s.data[y as usize * wu + x as usize] =
                        coverage.get_pixel(sx as u32, sy as u32).0[0];
                }
            }
        }
        if o.shadow_soft_px > 0.0 && wu > 8 && hu > 8 {
            gaussian_blur(
                &s,
                &BlurParams {
                    sigma_px: o.shadow_soft_px.min((wu.min(hu) / 8) as f64),
                },
            )
        } else {
            s
        }
    });
    let glow_depth = o.glow_depth_px.max(0.5) as f32;
    let mut planes = [
        Plane::filled(wu, hu, 0.0),
        Plane::filled(wu, hu, 0.0),
        Plane::filled(wu, hu, 0.0),
    ];
    for y in 0..hu {
        for x in 0..wu {
            let i = y * wu + x;
            let c = coverage.as_raw()[i].clamp(0.0, 1.0);
            let sh = shadow.as_ref().map_or(0.0, |s| s.data[i]) * o.shadow as f32;
            let st = 1.0 + o.streak_amp as f32 * streak[x];
            let g = match top_rows[x] {
                Some(t) if o.glow > 0.0 => {
                    let d = (y as f64 + 0.5 - t).max(0.0) as f32;
                    o.glow as f32 * (-d / glow_depth).exp()
                }
                _ => 0.0,
            };
            for (k, p) in planes.iter_mut().enumerate() {
                let tv = (tissue[k] * st).min(1.0);
                let tv = tv + g * (0.95 - tv).max(0.0);
                let pv = plate[k] * (1.0 - sh);
                p.data[i] = c * tv + (1.0 - c) * pv;
            }
        }
    }
    for m in marks {
        let (mw, mh) = m.coverage.dimensions();
        let col = m.rgb.map(to_lin);
        for my in 0..mh {
            for mx in 0..mw {
                let (x, y) = (m.x0 + mx as i64, m.y0 + my as i64);
                if x < 0 || y < 0 || x >= w as i64 || y >= h as i64 {
                    continue;
                }
                let a = m.coverage.get_pixel(mx, my).0[0].clamp(0.0, 1.0);
                let i = y as usize * wu + x as usize;
                for (p, c) in planes.iter_mut().zip(col) {
                    p.data[i] = p.data[i] * (1.0 - a) + c * a;
                }
            }
        }
    }
    // Specular highlights: elongated Gaussian spots on the face, 15–150 px below its top.
    let cols: Vec<usize> = (0..wu).filter(|&x| top_rows[x].is_some()).collect();
    for _ in 0..o.speculars {
        if cols.len() < 10 {
            break;
        }
        let x = cols[rng.gen_range(cols.len() / 5..cols.len() * 4 / 5)];
        let t = top_rows[x].expect("stalk column");
        let yc = t + rng.gen_range(15.0..150.0f64).min(hu as f64 * 0.3);
        let (sx, sy) = (rng.gen_range(3.0..12.0f64), rng.gen_range(1.5..5.0f64));
        let amp = rng.gen_range(0.3..0.9f32);
        let r = (3.0 * sx).ceil() as i64;
        for yy in (yc as i64 - r)..=(yc as i64 + r) {
            for xx in (x as i64 - r)..=(x as i64 + r) {
                if xx < 0 || yy < 0 || xx >= w as i64 || yy >= h as i64 {
                    continue;
                }
                let i = yy as usize * wu + xx as usize;
                let c = coverage.as_raw()[i];
                let (dx, dy) = ((xx as f64 - x as f64) / sx, (yy as f64 - yc) / sy);
                let s = amp * (-(dx * dx + dy * dy) / 2.0).exp() as f32 * c;
                for p in planes.iter_mut() {
                    p.data[i] += s * (1.0 - p.data[i]).max(0.0);
                }
            }
        }
    }
    if o.defocus_px > 0.0 && wu > 16 && hu > 16 {
        let bp = BlurParams {
            sigma_px: o.defocus_px,
        };
        for p in planes.iter_mut() {
            *p = gaussian_blur(p, &bp);
        }
    }
    // Irradiance: ramp × vignetting; sensor noise; sRGB encoding.
    let a = o.ramp_angle_deg.to_radians();
    let (ca, sa) = (a.cos(), a.sin());
    let smax = 0.5 * (ca.abs() + sa.abs());
    let normal = Normal::new(0.0, 1.0).expect("unit normal");
    let row_seeds: Vec<u64> = (0..hu).map(|_| rng.gen()).collect();
    let mut out = vec![0u8; wu * hu * 3];
    out.par_chunks_mut(wu * 3).enumerate().for_each(|(y, row)| {
        let mut r = ChaCha8Rng::seed_from_u64(row_seeds[y]);
        let fy = (y as f64 + 0.5) / h as f64 - 0.5;
        for x in 0..wu {
            let fx = (x as f64 + 0.5) / w as f64 - 0.5;
            let s = (fx * ca + fy * sa) / (2.0 * smax);
            let e = (1.0 - o.ramp * (s + 0.5)) * (1.0 - o.vignetting * (fx * fx + fy * fy) * 2.0);
            for k in 0..3 {
                let v = planes[k].data[y * wu + x] as f64 * e;
                let sd =
                    ((o.read_noise / 255.0).powi(2) + o.shot_noise / 255.0 * v.max(0.0)).sqrt();
                let n: f64 = normal.sample(&mut r);
                row[3 * x + k] = (to_srgb((v + sd * n) as f32) + 0.5).clamp(0.0, 255.0) as u8;
            }
        }
    });
    RgbImage::from_raw(w, h, out).expect("size")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lab_round_trip_and_plate_at_a_given_contrast() {
        // srgb → Lab → srgb returns the colour (to 0.05 grey level).
        for c in [
            [205.0, 222.0, 172.0],
            [30.0, 30.0, 33.0],
            [214.0, 214.0, 218.0],
        ] {
            let l = srgb_to_lab(c[0], c[1], c[2]);
            let b = lab_to_srgb(l);
            for k in 0..3 {
                assert!((b[k] - c[k]).abs() < 0.05, "{c:?} → {b:?}");
            }
        }
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        for de in [3.0, 6.0, 10.0] {
            let (_, got) = plate_at_delta_e([205.0, 222.0, 172.0], de, &mut rng);
            assert!((got - de).abs() < 0.25, "{de}: {got}");
        }
    }

    #[test]
    fn even_light_reproduces_the_colours() {
        // No noise, no defocus, no streaks: a pixel deep in the plate and one deep in the
        // tissue come back as the given sRGB colours (±1 grey level of quantisation).
        let cov = Coverage::from_fn(64, 48, |_, y| {
            image::Luma([if y >= 24 { 1.0 } else { 0.0 }])
        });
        let top = vec![Some(24.0); 64];
        let o = Optics {
            streak_amp: 0.0,
            defocus_px: 0.0,
            read_noise: 0.0,
            shot_noise: 0.0,
            ..Default::default()
        };
        let img = render(&cov, &[], &top, &o, 1);
        assert_eq!(img.get_pixel(5, 5).0, [30, 30, 33]);
        assert_eq!(img.get_pixel(5, 40).0, [205, 222, 172]);
    }
}
