//! Flat-field (background) correction: a smooth illumination gain fitted to the plate pixels,
//! divided out before segmentation.
//!
//! A microscope's light is uneven (a ramp across the frame from an oblique lamp, vignetting
//! towards the corners), and the camera records reflectance × illumination. The stage plate is
//! one material, so its pixels sample the illumination field directly: a bivariate polynomial
//! of degree `degree` (default 3: a linear ramp times a radial vignetting fall-off is a cubic)
//! is fitted by least squares to the plate's luma on the coarse image, refitted twice without
//! pixels more than 3 robust σ away (dust, scale bars, a shadow, stalk pixels the first coarse
//! segmentation mistook for plate). Dividing every pixel by the fitted gain (normalised to 1 at
//! the plate's median) makes the plate uniform and restores tissue and plate to the same
//! relative contrast all across the face — the standard flat-field correction (e.g.
//! Russ & Neal, *The Image Processing Handbook*, 7th ed., §4.2 "Correcting nonuniform
//! illumination", fitting a polynomial to background points).
//!
//! The correction is applied only when the fitted gain varies by more than `min_ramp` over the
//! frame, so an evenly lit photo goes through the study's pipeline unchanged.

use super::plane::Rgb;
use serde::{Deserialize, Serialize};

/// Parameters of the flat-field correction.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct FlatFieldParams {
    /// Fit and apply the correction (default true; `--flat-field off` disables it).
    pub enabled: bool,
    /// Degree of the bivariate polynomial gain, 1–4 (default 3).
    pub degree: u32,
    /// Smallest variation of the fitted gain over the frame, (max − min)/median, below which
    /// no correction is applied (dimensionless, default 0.04).
    pub min_ramp: f64,
}

impl Default for FlatFieldParams {
    fn default() -> Self {
        FlatFieldParams {
            enabled: true,
            degree: 3,
            min_ramp: 0.04,
        }
    }
}

impl FlatFieldParams {
    /// Checks the parameters.
    pub fn validate(&self) -> crate::Result<()> {
        if !(1..=4).contains(&self.degree) {
            return Err(crate::Error::param(
                "flat_field.degree",
                format!("must lie in 1..=4, got {}", self.degree),
            ));
        }
        if !(self.min_ramp.is_finite() && self.min_ramp >= 0.0) {
            return Err(crate::Error::param("flat_field.min_ramp", "must be ≥ 0"));
        }
        Ok(())
    }
}

/// A fitted illumination gain over an image `width`×`height` px (full resolution).
#[derive(Debug, Clone, PartialEq)]
pub struct Gain {
    /// Polynomial coefficients of terms uᵃvᵇ, a + b ≤ degree, in [`terms`] order; u, v are the
    /// image coordinates scaled to [−1, 1].
    pub coef: Vec<f64>,
    /// Degree.
    pub degree: u32,
    /// Image size the coordinates are scaled by, px.
    pub size: (u32, u32),
    /// (max − min)/1 of the gain over the frame (the gain is 1 at the plate median).
    pub ramp: f64,
    /// Plate pixels used in the final fit.
    pub used: usize,
}

/// The exponents (a, b) of the terms uᵃvᵇ with a + b ≤ `degree`.
pub fn terms(degree: u32) -> Vec<(u32, u32)> {
    let mut t = Vec::new();
    for d in 0..=degree {
        for b in 0..=d {
            t.push((d - b, b));
        }
    }
    t
}

fn basis(degree: u32, u: f64, v: f64, out: &mut Vec<f64>) {
    out.clear();
    for (a, b) in terms(degree) {
        out.push(u.powi(a as i32) * v.powi(b as i32));
    }
}

impl Gain {
    /// The gain at image pixel (x, y) (pixel centres).
    pub fn at(&self, x: f64, y: f64) -> f64 {
        let (u, v) = self.uv(x, y);
        let mut b = Vec::with_capacity(self.coef.len());
        basis(self.degree, u, v, &mut b);
        b.iter().zip(&self.coef).map(|(a, c)| a * c).sum()
    }

    fn uv(&self, x: f64, y: f64) -> (f64, f64) {
        (
            2.0 * (x + 0.5) / self.size.0 as f64 - 1.0,
            2.0 * (y + 0.5) / self.size.1 as f64 - 1.0,
        )
    }

    /// Whether the gain varies enough to correct.
    pub fn significant(&self, p: &FlatFieldParams) -> bool {
        self.ramp > p.min_ramp
    }

    /// Divides the three planes of `rgb` by the gain; pixel (i, j) of `rgb` is image pixel
    /// (x0 + i·step + (step − 1)/2, y0 + j·step + (step − 1)/2) — `step` > 1 for a reduced image
    /// whose pixels are `step`×`step` blocks.
    pub fn apply(&self, rgb: &mut Rgb, x0: u32, y0: u32, step: u32) {
        use rayon::prelude::*;
        let (w, h) = (rgb.width(), rgb.height());
        let half = (step as f64 - 1.0) / 2.0;
        let terms = terms(self.degree);
        // Per row: the polynomial in u with v fixed, as coefficients of u⁰..u^degree.
        let rows: Vec<Vec<f64>> = (0..h)
            .map(|j| {
                let (_, v) = self.uv(0.0, y0 as f64 + (j as u32 * step) as f64 + half);
                let mut c = vec![0.0; self.degree as usize + 1];
                for ((a, b), k) in terms.iter().zip(&self.coef) {
                    c[*a as usize] += k * v.powi(*b as i32);
                }
                c
            })
            .collect();
        let us: Vec<f64> = (0..w)
            .map(|i| self.uv(x0 as f64 + (i as u32 * step) as f64 + half, 0.0).0)
            .collect();
        // The gain once per pixel, for the three planes a row at a time.
        let Rgb { r, g, b } = rgb;
        r.data
            .par_chunks_mut(w)
            .zip(g.data.par_chunks_mut(w))
            .zip(b.data.par_chunks_mut(w))
            .enumerate()
            .for_each(|(j, ((rr, gr), br))| {
                let c = &rows[j];
                for (x, u) in us.iter().enumerate() {
                    let k = c.iter().rev().fold(0.0, |acc, k| acc * u + k).max(0.05) as f32;
                    rr[x] /= k;
                    gr[x] /= k;
                    br[x] /= k;
                }
            });
    }
}

fn median(v: &mut [f64]) -> f64 {
    if v.is_empty() {
        return 0.0;
    }
    let m = v.len() / 2;
    *v.select_nth_unstable_by(m, |a, b| a.total_cmp(b)).1
}

/// Largest number of plate pixels the fit samples (a regular sub-grid of the coarse image).
const MAX_FIT_POINTS: usize = 16_384;

/// Fits the gain to the plate pixels of a reduced image `small` (each pixel a `factor`×`factor`
/// block of an image `size` px): `plate[i]` marks pixel i as plate; at most about 16 384 of
/// them, on a regular sub-grid, are used. Returns `None` when fewer than 4 × (number of terms)
/// + 16 plate pixels are sampled or the fit is degenerate.
pub fn fit(
    small: &Rgb,
    plate: &[bool],
    factor: u32,
    size: (u32, u32),
    p: &FlatFieldParams,
) -> Option<Gain> {
    let (w, h) = (small.width(), small.height());
    let nt = terms(p.degree).len();
    let half = (factor as f64 - 1.0) / 2.0;
    // At most about MAX_FIT_POINTS plate pixels, on a regular sub-grid of the coarse image:
    // ten coefficients of a smooth surface need thousands of samples, not the full frame, and
    // the fit is the coarse pass's dearest step otherwise.
    let n_plate = plate.iter().filter(|v| **v).count();
    let stride = ((n_plate as f64 / MAX_FIT_POINTS as f64).sqrt().ceil() as usize).max(1);
    let mut pts: Vec<(f64, f64, f64)> = Vec::new();
    for j in (0..h).step_by(stride) {
        for i in (0..w).step_by(stride) {
            let k = j * w + i;
            if plate[k] {
                let y = 0.299 * small.r.data[k] + 0.587 * small.g.data[k] + 0.114 * small.b.data[k];
                let x = (i as u32 * factor) as f64 + half;
                let yy = (j as u32 * factor) as f64 + half;
                pts.push((
                    2.0 * (x + 0.5) / size.0 as f64 - 1.0,
                    2.0 * (yy + 0.5) / size.1 as f64 - 1.0,
                    y as f64,
                ));
            }
        }
    }
    if pts.len() < 4 * nt + 16 {
        return None;
    }
    let mut keep = vec![true; pts.len()];
    let mut coef = vec![0.0; nt];
    let tm = terms(p.degree);
    // The basis of every point, computed once (nt ≤ 15 values per point).
    let bases: Vec<f64> = pts
        .iter()
        .flat_map(|q| {
            tm.iter()
                .map(move |&(a, b)| q.0.powi(a as i32) * q.1.powi(b as i32))
        })
        .collect();
    let mut used = 0;
    for _ in 0..3 {
        // Normal equations (nt ≤ 15; the basis is well conditioned on [−1, 1]²), upper
        // triangle accumulated and mirrored.
        let mut ata = [0.0f64; 15 * 15];
        let mut atb = [0.0f64; 15];
        used = 0;
        for ((q, k), b) in pts.iter().zip(&keep).zip(bases.chunks_exact(nt)) {
            if !k {
                continue;
            }
            used += 1;
            for r in 0..nt {
                atb[r] += b[r] * q.2;
                let row = &mut ata[r * 15..r * 15 + 15];
                for c in r..nt {
                    row[c] += b[r] * b[c];
                }
            }
        }
        if used < 4 * nt {
            return None;
        }
        let ata = nalgebra::DMatrix::<f64>::from_fn(nt, nt, |r, c| {
            let (r, c) = if r <= c { (r, c) } else { (c, r) };
            ata[r * 15 + c]
        });
        let atb = nalgebra::DVector::<f64>::from_fn(nt, |r, _| atb[r]);
        let sol = ata.lu().solve(&atb)?;
        coef = sol.iter().copied().collect();
        let mut res: Vec<f64> = pts
            .iter()
            .zip(bases.chunks_exact(nt))
            .map(|(q, b)| (q.2 - b.iter().zip(&coef).map(|(x, c)| x * c).sum::<f64>()).abs())
            .collect();
        let lim = (3.0 * 1.4826 * median(&mut res.clone())).max(1.0);
        for (k, r) in keep.iter_mut().zip(res.iter_mut()) {
            *k = *r <= lim;
        }
    }
    // Normalise to 1 at the plate's median fitted value.
    let mut fitted: Vec<f64> = bases
        .chunks_exact(nt)
        .zip(&keep)
        .filter(|(_, k)| **k)
        .map(|(b, _)| b.iter().zip(&coef).map(|(x, c)| x * c).sum::<f64>())
        .collect();
    let m = median(&mut fitted);
    if !(m.is_finite() && m > 1.0) {
        return None;
    }
    for c in &mut coef {
        *c /= m;
    }
    let mut g = Gain {
        coef,
        degree: p.degree,
        size,
        ramp: 0.0,
        used,
    };
    // Variation over the frame, sampled on a 17×17 grid.
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for j in 0..17 {
        for i in 0..17 {
            let v = g.at(
                i as f64 / 16.0 * (size.0 as f64 - 1.0),
                j as f64 / 16.0 * (size.1 as f64 - 1.0),
            );
            lo = lo.min(v);
            hi = hi.max(v);
        }
    }
    if !(lo.is_finite() && lo > 0.05) {
        return None;
    }
    g.ramp = hi - lo;
    Some(g)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::section::plane::Plane;

    #[test]
    fn recovers_a_ramp_times_vignetting_and_flattens_it() {
        // Plate 100 × gain, gain = (1 + 0.4u)(1 − 0.2(u² + v²)) — a cubic, exactly representable
        // at degree 3; the middle third of the columns below the top quarter is "stalk" (200,
        // not plate). The fit must recover the gain to 1e-6 and the correction flatten the plate.
        let (w, h) = (60usize, 40usize);
        let g = |x: f64, y: f64| {
            let (u, v) = (
                2.0 * (x + 0.5) / w as f64 - 1.0,
                2.0 * (y + 0.5) / h as f64 - 1.0,
            );
            (1.0 + 0.4 * u) * (1.0 - 0.2 * (u * u + v * v))
        };
        let stalk = |x: usize, y: usize| y > h / 4 && x > w / 3 && x < 2 * w / 3;
        let mut pl = Plane::filled(w, h, 0.0);
        for y in 0..h {
            for x in 0..w {
                let base = if stalk(x, y) { 200.0 } else { 100.0 };
                pl.data[y * w + x] = (base * g(x as f64, y as f64)) as f32;
            }
        }
        let mut rgb = Rgb {
            r: pl.clone(),
            g: pl.clone(),
            b: pl,
        };
        let plate: Vec<bool> = (0..w * h).map(|i| !stalk(i % w, i / w)).collect();
        let gain = fit(
            &rgb,
            &plate,
            1,
            (w as u32, h as u32),
            &FlatFieldParams::default(),
        )
        .unwrap();
        // Normalised at the plate's median, so compare ratios.
        let r0 = gain.at(10.0, 5.0) / g(10.0, 5.0);
        for (x, y) in [(0.0, 0.0), (59.0, 39.0), (30.0, 20.0)] {
            assert!((gain.at(x, y) / g(x, y) - r0).abs() < 1e-5);
        }
        assert!(gain.significant(&FlatFieldParams::default()));
        gain.apply(&mut rgb, 0, 0, 1);
        let p0 = rgb.g.get(0, 0);
        assert!((rgb.g.get(59, 0) - p0).abs() < 1e-3 * p0);
        assert!((rgb.g.get(30, 30) / p0 - 2.0).abs() < 1e-3);
    }

    #[test]
    fn an_even_plate_needs_no_correction() {
        let pl = Plane::filled(40, 30, 80.0);
        let rgb = Rgb {
            r: pl.clone(),
            g: pl.clone(),
            b: pl,
        };
        let g = fit(
            &rgb,
            &[true; 1200],
            2,
            (80, 60),
            &FlatFieldParams::default(),
        )
        .unwrap();
        assert!(g.ramp < 1e-9, "{}", g.ramp);
        assert!(!g.significant(&FlatFieldParams::default()));
    }
}
