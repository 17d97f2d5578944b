//! The stalk generator: a cylinder along +Z (from z = 0 to the length), centred on the Z axis,
//! built of three concentric layers of spheres — two epidermal layers (EL1 outside, EL2) and
//! the inner parenchyma (IP) filling to the axis — packed in ordered rings or at random
//! (seeded), without overlaps.
//!
//! Defaults are the source study's stalk: 5.5 mm × 26 mm, EL1/EL2 of 0.5 mm spheres (about
//! 2,700 together), IP of 0.45 mm spheres (about 1,800).
//!
//! A **multi-resolution stalk** ([`BandSpec`], `[stalk.band]`) replaces the spheres of every
//! layer in a slab across the axis (the band around the cutting plane) by fine spheres of one
//! diameter, packed the same way (rings or seeded random) at the layer's own solid fraction,
//! so the band has the layer's density; the rest keeps the study's sizes. How the bonds across
//! the size interface stay consistent is the scenario's business (`docs/dem.md`).

use rand::{Rng, SeedableRng};
use serde::{Deserialize, Serialize};

use super::material::positive;
use super::neighbour::pairs_within;
use super::particles::Layer;
use super::vec3::Vec3;
use crate::error::{Error, Result};

/// How the spheres of a layer are arranged.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum Packing {
    /// Rings of equally spaced spheres in planes along the axis, alternate planes rotated by
    /// half a spacing.
    #[default]
    Rings,
    /// Uniformly random positions in each layer's shell, then pushed apart until no two
    /// spheres overlap (seeded, deterministic).
    Random,
}

/// One layer of the stalk.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LayerSpec {
    /// Sphere diameter, m.
    pub sphere_diameter_m: f64,
    /// Radial thickness of the layer, m (ignored for IP, which fills to the axis).
    pub thickness_m: f64,
    /// Target number of spheres (the rings packing rounds to whole rings).
    pub count: usize,
}

impl LayerSpec {
    /// An epidermal layer left out: thickness 0 and no spheres.
    pub fn is_peeled(&self) -> bool {
        self.thickness_m == 0.0 && self.count == 0
    }
}

/// `[stalk.band]`: a band of fine spheres across the stalk (a multi-resolution stalk).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct BandSpec {
    /// Axial position of the band's mid-plane, m; default the test's cutting plane (the
    /// scenario resolves it: the cut's blade slab, the shear blade, the bending blade), or the
    /// stalk's middle.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub center_z_m: Option<f64>,
    /// Half the band's length along the axis, m. Default 1.0e-3.
    pub half_width_m: f64,
    /// Diameter of the fine spheres, in every layer, m. Default 0.1e-3.
    pub sphere_diameter_m: f64,
    /// How the band's bond strengths follow their size. Default `toughness`.
    pub strength: BandStrength,
}

/// How the strengths of a band's bonds follow the particle size (`[stalk.band] strength`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum BandStrength {
    /// σc, τc × √((R₁ + R₂)/(r₁ + r₂)): the bonded model's fracture toughness, ∝ σc√R
    /// (Potyondy & Cundall 2004), stays the layers' — what keeps the shear box's peak.
    #[default]
    Toughness,
    /// σc, τc unchanged: the same stress at every size.
    Stress,
}

impl Default for BandSpec {
    fn default() -> Self {
        BandSpec {
            center_z_m: None,
            half_width_m: 1.0e-3,
            sphere_diameter_m: 0.1e-3,
            strength: BandStrength::Toughness,
        }
    }
}

/// The stalk's geometry.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct StalkSpec {
    /// Outer diameter, m. Default 5.5e-3 (the study).
    pub diameter_m: f64,
    /// Length along Z, m. Default 26e-3 (the study).
    pub length_m: f64,
    /// Packing. Default `rings`.
    pub packing: Packing,
    /// Seed of the random packing. Default 1.
    pub seed: u64,
    /// Outer epidermal layer. Default 0.5 mm spheres, 0.5 mm thick, 1,400 spheres (27 per
    /// ring × 52 rings). An epidermal layer with `thickness_m = 0` and `count = 0` is absent
    /// (peeled): with both, the stalk is its parenchyma core, a test of the pith alone.
    pub el1: LayerSpec,
    /// Second epidermal layer. Default 0.5 mm spheres, 0.5 mm thick, 1,300 spheres (25 per
    /// ring, the most that fit, × 52 rings).
    pub el2: LayerSpec,
    /// Parenchyma. Default 0.45 mm spheres, 1,800 spheres.
    pub ip: LayerSpec,
    /// A band of fine spheres across the stalk. Default none.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub band: Option<BandSpec>,
}

impl Default for StalkSpec {
    fn default() -> Self {
        let el = |count| LayerSpec {
            sphere_diameter_m: 0.5e-3,
            thickness_m: 0.5e-3,
            count,
        };
        StalkSpec {
            diameter_m: 5.5e-3,
            length_m: 26e-3,
            packing: Packing::Rings,
            seed: 1,
            el1: el(1400),
            el2: el(1300),
            ip: LayerSpec {
                sphere_diameter_m: 0.45e-3,
                thickness_m: 0.0,
                count: 1800,
            },
            band: None,
        }
    }
}

/// A generated sphere.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sphere {
    /// Centre, m.
    pub pos: Vec3,
    /// Radius, m.
    pub radius: f64,
    /// Layer.
    pub layer: Layer,
    /// One of the band's fine spheres.
    pub fine: bool,
}

impl StalkSpec {
    /// The layers with their shells `(layer, spec, r_in, r_out)`, outside in; a peeled
    /// epidermal layer ([`LayerSpec::is_peeled`]) is left out.
    fn shells(&self) -> Vec<(Layer, LayerSpec, f64, f64)> {
        let r = 0.5 * self.diameter_m;
        let r1 = r - self.el1.thickness_m;
        let r2 = r1 - self.el2.thickness_m;
        [
            (Layer::El1, self.el1, r1, r),
            (Layer::El2, self.el2, r2, r1),
            (Layer::Ip, self.ip, 0.0, r2),
        ]
        .into_iter()
        .filter(|(layer, l, ..)| *layer == Layer::Ip || !l.is_peeled())
        .collect()
    }

    /// Checks the geometry; errors name the TOML key.
    pub fn validate(&self) -> Result<()> {
        positive("stalk.diameter_m", self.diameter_m)?;
        positive("stalk.length_m", self.length_m)?;
        for (layer, l) in [(Layer::El1, self.el1), (Layer::El2, self.el2)] {
            if l.thickness_m == 0.0 && l.count != 0 {
                return Err(Error::param(
                    format!("stalk.{}.count", layer.key()),
                    format!(
                        "a layer of thickness 0 is absent (peeled): its count must be 0, got {}",
                        l.count
                    ),
                ));
            }
        }
        for (layer, l, r_in, r_out) in self.shells() {
            let k = format!("stalk.{}", layer.key());
            positive(&format!("{k}.sphere_diameter_m"), l.sphere_diameter_m)?;
            if layer != Layer::Ip {
                positive(&format!("{k}.thickness_m"), l.thickness_m)?;
            }
            if r_out - r_in < l.sphere_diameter_m * (1.0 - 1e-9) {
                return Err(Error::param(
                    format!("{k}.sphere_diameter_m"),
                    format!(
                        "spheres of {:.3e} m do not fit in the layer's {:.3e} m",
                        l.sphere_diameter_m,
                        r_out - r_in
                    ),
                ));
            }
            if l.sphere_diameter_m > self.length_m {
                return Err(Error::param(
                    format!("{k}.sphere_diameter_m"),
                    "is longer than the stalk",
                ));
            }
            if l.count == 0 {
                return Err(Error::param(format!("{k}.count"), "must be at least 1"));
            }
        }
        self.validate_band()
    }

    /// Generates the spheres (outer layer first, then by plane and ring).
    pub fn generate(&self) -> Result<Vec<Sphere>> {
        self.validate()?;
        match self.packing {
            Packing::Rings => self.rings(),
            Packing::Random => self.random(),
        }
    }

    /// The band's axial extent (lower, upper z), m, if the stalk has one; an unresolved
    /// centre is the stalk's middle.
    pub fn band_z_m(&self) -> Option<(f64, f64)> {
        self.band.map(|b| {
            let c = b.center_z_m.unwrap_or(0.5 * self.length_m);
            (c - b.half_width_m, c + b.half_width_m)
        })
    }

    fn validate_band(&self) -> Result<()> {
        let Some(b) = self.band else { return Ok(()) };
        positive("stalk.band.half_width_m", b.half_width_m)?;
        positive("stalk.band.sphere_diameter_m", b.sphere_diameter_m)?;
        if let Some(c) = b.center_z_m {
            if !c.is_finite() {
                return Err(Error::param("stalk.band.center_z_m", "must be finite"));
            }
        }
        let smallest = self
            .shells()
            .iter()
            .map(|(_, l, ..)| l.sphere_diameter_m)
            .fold(f64::INFINITY, f64::min);
        if b.sphere_diameter_m > smallest * (1.0 + 1e-9) {
            return Err(Error::param(
                "stalk.band.sphere_diameter_m",
                format!(
                    "{:.3e} m is coarser than the layers' spheres (smallest {smallest:.3e} m): the band is the fine part",
                    b.sphere_diameter_m
                ),
            ));
        }
        if 2.0 * b.half_width_m < b.sphere_diameter_m {
            return Err(Error::param(
                "stalk.band.half_width_m",
                "the band must be at least one fine sphere long (2 × half_width_m ≥ sphere_diameter_m)",
            ));
        }
        if self.packing == Packing::Rings {
            // Rings one fine diameter apart fill an epidermal layer only when it is a whole
            // number of them thick; otherwise a gap wider than the bond reach is left at the
            // layer's inner side and the layers come apart (measured: 0.18 mm in 0.5 mm).
            for (layer, l) in [(Layer::El1, self.el1), (Layer::El2, self.el2)] {
                if l.is_peeled() {
                    continue;
                }
                let k = (l.thickness_m / b.sphere_diameter_m).round().max(1.0);
                if (l.thickness_m - k * b.sphere_diameter_m).abs() > 0.02 * b.sphere_diameter_m {
                    return Err(Error::param(
                        "stalk.band.sphere_diameter_m",
                        format!(
                            "rings of {:.3e} m spheres do not fill the {:.3e} m thick {} layer: use a whole fraction of it ({:.4e} or {:.4e} m)",
                            b.sphere_diameter_m,
                            l.thickness_m,
                            layer.key(),
                            l.thickness_m / k,
                            l.thickness_m / (k + 1.0)
                        ),
                    ));
                }
            }
        }
        let (lo, hi) = self.band_z_m().expect("has a band");
        if lo < -1e-12 || hi > self.length_m + 1e-12 {
            return Err(Error::param(
                "stalk.band.center_z_m",
                format!(
                    "the band z {lo:.4e} … {hi:.4e} m must lie inside the stalk (0 … {:.4e} m)",
                    self.length_m
                ),
            ));
        }
        Ok(())
    }

    fn rings(&self) -> Result<Vec<Sphere>> {
        let mut out = Vec::new();
        let band = self.band_z_m();
        for (layer, l, r_in, r_out) in self.shells() {
            let r = 0.5 * l.sphere_diameter_m;
            let key = format!("stalk.{}.count", layer.key());
            let planes = ((self.length_m / (2.0 * r)).floor() as usize).max(1);
            let pitch = self.length_m / planes as f64;
            let per_plane = l.count as f64 / planes as f64;
            let rings = ring_radii(layer, r, r_in, r_out, false, per_plane)
                .map_err(|n| too_few(&key, l.count, n, planes, r))?;
            let cap: usize = rings.iter().map(|&x| capacity(r, x)).sum();
            if per_plane > cap as f64 + 0.5 {
                return Err(Error::param(
                    format!("stalk.{}.count", layer.key()),
                    format!(
                        "{} spheres do not fit in rings: at most {} ({} planes × {cap})",
                        l.count,
                        planes * cap,
                        planes
                    ),
                ));
            }
            let counts = ring_counts(r, &rings, per_plane / cap as f64);
            // The band takes the planes it touches; its fine spheres fill the gap between the
            // coarse planes left on either side.
            let (mut gap_lo, mut gap_hi) = (0.0f64, self.length_m);
            for m in 0..planes {
                let z = (m as f64 + 0.5) * pitch;
                if let Some((lo, hi)) = band {
                    if z + r > lo && z - r < hi {
                        continue;
                    }
                    if z < 0.5 * (lo + hi) {
                        gap_lo = gap_lo.max(z + r);
                    } else {
                        gap_hi = gap_hi.min(z - r);
                    }
                }
                push_plane(&mut out, layer, r, &rings, &counts, m, z, false);
            }
            if let (Some(b), Some(_)) = (self.band, band) {
                let rf = 0.5 * b.sphere_diameter_m;
                // The layer's solid fraction, kept in the band (so is its density).
                let n_c: usize = counts.iter().sum();
                let shell = std::f64::consts::PI * (r_out * r_out - r_in * r_in);
                let phi = n_c as f64 * sphere_volume(r) / (pitch * shell);
                let planes_f = (((gap_hi - gap_lo) / (2.0 * rf)).floor() as usize).max(1);
                let pitch_f = (gap_hi - gap_lo) / planes_f as f64;
                let per_plane_f = phi * pitch_f * shell / sphere_volume(rf);
                let fine = ring_radii(layer, rf, r_in, r_out, true, per_plane_f).map_err(|n| {
                    let want = (per_plane_f * planes_f as f64).round() as usize;
                    too_few("stalk.band.sphere_diameter_m", want, n, planes_f, rf)
                })?;
                let cap_f: usize = fine.iter().map(|&x| capacity(rf, x)).sum();
                let counts_f = ring_counts(rf, &fine, (per_plane_f / cap_f as f64).min(1.0));
                for m in 0..planes_f {
                    let z = gap_lo + (m as f64 + 0.5) * pitch_f;
                    push_plane(&mut out, layer, rf, &fine, &counts_f, m, z, true);
                }
            }
        }
        Ok(out)
    }

    fn random(&self) -> Result<Vec<Sphere>> {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(self.seed);
        let mut out = Vec::new();
        let mut bounds = Vec::new();
        let band = self.band_z_m();
        for (layer, l, r_in, r_out) in self.shells() {
            let r = 0.5 * l.sphere_diameter_m;
            let (lo, hi) = (if r_in > 0.0 { r_in + r } else { 0.0 }, r_out - r);
            // The axial intervals the layer's coarse centres may take, and how many go there.
            let (spans, count) = match band {
                None => (vec![(r, self.length_m - r)], l.count),
                Some((b0, b1)) => {
                    let spans: Vec<(f64, f64)> = [(r, b0 - r), (b1 + r, self.length_m - r)]
                        .into_iter()
                        .filter(|(a, b)| b > a)
                        .collect();
                    let kept = 1.0 - (b1 - b0) / self.length_m;
                    (spans, (l.count as f64 * kept).round() as usize)
                }
            };
            let total: f64 = spans.iter().map(|(a, b)| b - a).sum();
            for _ in 0..if spans.is_empty() { 0 } else { count } {
                let u: f64 = rng.gen();
                let rho = (lo * lo + u * (hi * hi - lo * lo)).sqrt();
                let th = rng.gen::<f64>() * 2.0 * std::f64::consts::PI;
                let (z, span) = if band.is_none() {
                    (r + rng.gen::<f64>() * (self.length_m - 2.0 * r), spans[0])
                } else {
                    let mut t = rng.gen::<f64>() * total;
                    let mut pick = spans[spans.len() - 1];
                    for &sp in &spans {
                        if t <= sp.1 - sp.0 {
                            pick = sp;
                            break;
                        }
                        t -= sp.1 - sp.0;
                    }
                    ((pick.0 + t).min(pick.1), pick)
                };
                out.push(Sphere {
                    pos: Vec3::new(rho * th.cos(), rho * th.sin(), z),
                    radius: r,
                    layer,
                    fine: false,
                });
                bounds.push((lo, hi, span.0, span.1));
            }
            if let (Some(b), Some((b0, b1))) = (self.band, band) {
                // The band at the layer's solid fraction: the same count per volume, in spheres
                // of the fine size.
                let rf = 0.5 * b.sphere_diameter_m;
                let (flo, fhi) = (if r_in > 0.0 { r_in + rf } else { 0.0 }, r_out - rf);
                let n = (l.count as f64 * (b1 - b0) / self.length_m * (r / rf).powi(3)).round()
                    as usize;
                for _ in 0..n {
                    let u: f64 = rng.gen();
                    let rho = (flo * flo + u * (fhi * fhi - flo * flo)).sqrt();
                    let th = rng.gen::<f64>() * 2.0 * std::f64::consts::PI;
                    let z = b0 + rf + rng.gen::<f64>() * (b1 - b0 - 2.0 * rf);
                    out.push(Sphere {
                        pos: Vec3::new(rho * th.cos(), rho * th.sin(), z),
                        radius: rf,
                        layer,
                        fine: true,
                    });
                    bounds.push((flo, fhi, b0 + rf, b1 - rf));
                }
            }
        }
        // Push overlapping pairs apart (half the overlap each), project back into the shells.
        let radius: Vec<f64> = out.iter().map(|s| s.radius).collect();
        let rmin = radius.iter().cloned().fold(f64::INFINITY, f64::min);
        let mut pos: Vec<Vec3> = out.iter().map(|s| s.pos).collect();
        let mut worst = f64::INFINITY;
        // Relaxation converges geometrically but slowly on a dense fine band (a 0.125 mm band
        // of the full stalk, 14k spheres, halves its worst overlap every ~500 sweeps: below the
        // 1 % accepted after ~2,500, below the 0.01 % stop after ~6,000). It stops when the
        // overlaps are gone; past 2,000 sweeps (where it used to stop: packings that converged
        // before are unchanged) when 500 sweeps no longer cut the worst by a tenth (jammed: too
        // many spheres); or at 20,000.
        let mut checkpoint = f64::INFINITY;
        for sweep in 0..20_000 {
            let pairs = pairs_within(&pos, &radius, 1.0, 0.0);
            let mut shift = vec![Vec3::ZERO; pos.len()];
            worst = 0.0f64;
            for [a, b] in pairs {
                let (a, b) = (a as usize, b as usize);
                let d = pos[b] - pos[a];
                let dist = d.norm().max(1e-12 * rmin);
                let ov = radius[a] + radius[b] - dist;
                worst = worst.max(ov);
                let n = d / dist;
                shift[a] -= n * (0.5 * ov * 1.01);
                shift[b] += n * (0.5 * ov * 1.01);
            }
            if worst < 1e-4 * rmin {
                break;
            }
            if sweep >= 2_000 && sweep % 500 == 499 {
                if worst > 0.9 * checkpoint {
                    break;
                }
                checkpoint = worst;
            }
            for (i, p) in pos.iter_mut().enumerate() {
                let q = *p + shift[i];
                let (lo, hi, zlo, zhi) = bounds[i];
                let rho = (q.x * q.x + q.y * q.y).sqrt();
                let rc = rho.clamp(lo, hi);
                let s = if rho > 0.0 { rc / rho } else { 1.0 };
                *p = Vec3::new(q.x * s, q.y * s, q.z.clamp(zlo, zhi));
            }
        }
        if worst >= 1e-2 * rmin {
            return Err(Error::param(
                "stalk.packing",
                format!("random packing could not remove overlaps (largest {worst:.2e} m): too many spheres for the layers"),
            ));
        }
        for (s, p) in out.iter_mut().zip(pos) {
            s.pos = p;
        }
        Ok(out)
    }
}

fn sphere_volume(r: f64) -> f64 {
    4.0 / 3.0 * std::f64::consts::PI * r * r * r
}

/// Ring radii of a layer's shell from the outside in, one sphere diameter apart: one ring for
/// an epidermal layer at the study's size, as many as fit when `all` (the band) and for IP,
/// which also gets a sphere on the axis when there is room.
///
/// Every ring takes at least one sphere a plane, so a layer with more rings than 1.1 ×
/// `per_plane` (its spheres a plane) would get over a tenth more spheres than its count: then
/// `Err` with the
/// number of rings it would have had (worked out, not built: a metre-wide stalk of
/// millimetre spheres has a million).
fn ring_radii(
    layer: Layer,
    r: f64,
    r_in: f64,
    r_out: f64,
    all: bool,
    per_plane: f64,
) -> std::result::Result<Vec<f64>, f64> {
    let many = layer == Layer::Ip || all;
    if many {
        let n = ((r_out - r - (r_in + r)) / (2.0 * r)).floor().max(0.0) + 1.0;
        if n > 1.1 * per_plane {
            return Err(n);
        }
    }
    let mut rings = Vec::new();
    let mut rho = r_out - r;
    while rho >= r_in + r - 1e-12 {
        rings.push(rho);
        rho -= 2.0 * r;
        if layer != Layer::Ip && !all {
            break;
        }
    }
    if layer == Layer::Ip && rho > -r && rings.last().is_none_or(|&last| last >= 3.0 * r) {
        rings.push(0.0); // the axis
    }
    if rings.len() as f64 > 1.1 * per_plane {
        return Err(rings.len() as f64);
    }
    Ok(rings)
}

/// The error of a layer whose count is too small for its rings ([`ring_radii`]): `rings`
/// rings of spheres of radius `r` on each of `planes` planes.
fn too_few(key: &str, count: usize, rings: f64, planes: usize, r: f64) -> Error {
    Error::param(
        key,
        format!(
            "{count} spheres are too few to fill rings: {rings:.0} ring(s) of {:.3e} m spheres on each of \
             {planes} planes take at least {:.0}, one a ring; give at least that many, larger \
             spheres, or `stalk.packing = \"random\"`",
            2.0 * r,
            rings * planes as f64
        ),
    )
}

/// Spheres of radius `r` that fit on a ring of radius `rho`.
fn capacity(r: f64, rho: f64) -> usize {
    if rho < r {
        1
    } else {
        (std::f64::consts::PI / (r / rho).min(1.0).asin()).floor() as usize
    }
}

/// Spheres per ring at the fraction `frac` of each ring's capacity (at least one).
fn ring_counts(r: f64, rings: &[f64], frac: f64) -> Vec<usize> {
    let frac = frac.min(1.0);
    rings
        .iter()
        .map(|&x| ((frac * capacity(r, x) as f64).round() as usize).clamp(1, capacity(r, x)))
        .collect()
}

/// The spheres of plane `m` at height `z`.
#[allow(clippy::too_many_arguments)]
fn push_plane(
    out: &mut Vec<Sphere>,
    layer: Layer,
    r: f64,
    rings: &[f64],
    counts: &[usize],
    m: usize,
    z: f64,
    fine: bool,
) {
    for (k, (&rho, &n)) in rings.iter().zip(counts).enumerate() {
        let dth = 2.0 * std::f64::consts::PI / n as f64;
        // Stagger alternate planes; shift inner rings so they do not line up.
        let th0 = if m % 2 == 1 { 0.5 * dth } else { 0.0 } + 0.37 * k as f64;
        for q in 0..n {
            let th = th0 + q as f64 * dth;
            out.push(Sphere {
                pos: Vec3::new(rho * th.cos(), rho * th.sin(), z),
                radius: r,
                layer,
                fine,
            });
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn default_stalk_has_about_the_studys_counts_and_no_overlaps() {
        let s = StalkSpec::default().generate().unwrap();
        let el = s.iter().filter(|p| p.layer != Layer::Ip).count();
        let ip = s.iter().filter(|p| p.layer == Layer::Ip).count();
        assert!((el as f64 - 2700.0).abs() < 0.05 * 2700.0, "EL {el}");
        assert!((ip as f64 - 1800.0).abs() < 0.05 * 1800.0, "IP {ip}");
        let pos: Vec<Vec3> = s.iter().map(|p| p.pos).collect();
        let rad: Vec<f64> = s.iter().map(|p| p.radius * (1.0 - 1e-9)).collect();
        assert!(pairs_within(&pos, &rad, 1.0, 0.0).is_empty());
        for p in &s {
            assert!((p.pos.x.hypot(p.pos.y) + p.radius) <= 2.75e-3 * (1.0 + 1e-12));
            assert!(p.pos.z - p.radius >= -1e-12 && p.pos.z + p.radius <= 26e-3 + 1e-12);
        }
    }

    /// Rings give each ring at least one sphere a plane; a count too small for a layer's
    /// rings used to be rounded up silently (a 1 m wide stalk asked for 24 pith spheres got
    /// millions, built for minutes). It is refused, naming the key, without building the rings.
    #[test]
    fn rings_refuse_a_count_too_small_for_the_layer() {
        let err = |spec: StalkSpec| spec.generate().unwrap_err().to_string();
        // 1 m across: the pith's 0.499 m radius holds 1,108 rings of 0.45 mm spheres a plane;
        // 26 mm long, 57 planes; 1,800 spheres are 31.6 a plane.
        let wide = StalkSpec {
            diameter_m: 1.0,
            el1: LayerSpec {
                count: 100_000,
                ..StalkSpec::default().el1
            },
            el2: LayerSpec {
                count: 100_000,
                ..StalkSpec::default().el2
            },
            ..StalkSpec::default()
        };
        let e = err(wide);
        assert!(e.contains("stalk.ip.count"), "{e}");
        assert!(e.contains("1800 spheres are too few"), "{e}");
        assert!(e.contains("1108 ring(s)") && e.contains("57 planes"), "{e}");
        // Enough for the rings: built, one ring or more a sphere's count each.
        let ok = StalkSpec {
            diameter_m: 20e-3,
            length_m: 2e-3,
            el1: LayerSpec {
                count: 200,
                ..StalkSpec::default().el1
            },
            el2: LayerSpec {
                count: 200,
                ..StalkSpec::default().el2
            },
            ip: LayerSpec {
                count: 200,
                ..StalkSpec::default().ip
            },
            ..StalkSpec::default()
        };
        let s = ok.generate().unwrap();
        let ip = s.iter().filter(|p| p.layer == Layer::Ip).count();
        assert!((ip as f64 - 200.0).abs() <= 0.1 * 200.0, "IP {ip}");
        // About 20 rings of 0.45 mm spheres in the 9 mm pith, on 4 planes.
        let e = err(StalkSpec {
            ip: LayerSpec { count: 60, ..ok.ip },
            ..ok
        });
        assert!(
            e.contains("stalk.ip.count") && e.contains("60 spheres are too few"),
            "{e}"
        );
        // An epidermal layer has one ring, so fewer spheres than planes is too few: a 1 m
        // long stalk has 2,000 planes of 0.5 mm spheres.
        let e = err(StalkSpec {
            length_m: 1.0,
            ..StalkSpec::default()
        });
        assert!(
            e.contains("stalk.el1.count") && e.contains("1400 spheres"),
            "{e}"
        );
    }

    /// A stalk with both epidermal layers peeled is its parenchyma core: only IP spheres, as
    /// many as asked for, inside the core's radius and overlap-free; a layer of thickness 0
    /// that still asks for spheres is refused, naming its count.
    #[test]
    fn peeled_epidermal_layers_leave_the_pith_core() {
        let peeled = LayerSpec {
            sphere_diameter_m: 0.5e-3,
            thickness_m: 0.0,
            count: 0,
        };
        let spec = StalkSpec {
            diameter_m: 3.5e-3,
            length_m: 4e-3,
            packing: Packing::Random,
            seed: 3,
            el1: peeled,
            el2: peeled,
            ip: LayerSpec {
                count: 250,
                ..StalkSpec::default().ip
            },
            ..StalkSpec::default()
        };
        let s = spec.generate().unwrap();
        assert_eq!(s.len(), 250);
        assert!(s.iter().all(|p| p.layer == Layer::Ip));
        let r_max = s
            .iter()
            .map(|p| p.pos.x.hypot(p.pos.y) + p.radius)
            .fold(0.0, f64::max);
        assert!(r_max <= 1.75e-3 * (1.0 + 1e-9), "{r_max}");
        let pos: Vec<Vec3> = s.iter().map(|p| p.pos).collect();
        let rad: Vec<f64> = s.iter().map(|p| p.radius * 0.99).collect();
        assert!(pairs_within(&pos, &rad, 1.0, 0.0).is_empty());
        // The rings packing too: one peeled layer, the other kept.
        let rings = StalkSpec {
            packing: Packing::Rings,
            el2: LayerSpec {
                count: 170,
                ..StalkSpec::default().el2
            },
            diameter_m: 4.5e-3,
            ..spec
        };
        let s = rings.generate().unwrap();
        assert!(s.iter().all(|p| p.layer != Layer::El1));
        assert!(s.iter().any(|p| p.layer == Layer::El2));
        let bad = StalkSpec {
            el1: LayerSpec {
                count: 10,
                ..peeled
            },
            ..spec
        };
        let e = bad.generate().unwrap_err().to_string();
        assert!(e.contains("stalk.el1.count") && e.contains("absent"), "{e}");
    }

    #[test]
    fn random_packing_is_seeded_and_overlap_free() {
        let spec = StalkSpec {
            length_m: 4e-3,
            packing: Packing::Random,
            seed: 7,
            el1: LayerSpec {
                count: 180,
                ..StalkSpec::default().el1
            },
            el2: LayerSpec {
                count: 150,
                ..StalkSpec::default().el2
            },
            ip: LayerSpec {
                count: 250,
                ..StalkSpec::default().ip
            },
            ..StalkSpec::default()
        };
        let a = spec.generate().unwrap();
        let b = spec.generate().unwrap();
        assert_eq!(a, b);
        let pos: Vec<Vec3> = a.iter().map(|p| p.pos).collect();
        let rad: Vec<f64> = a.iter().map(|p| p.radius * 0.99).collect();
        assert!(pairs_within(&pos, &rad, 1.0, 0.0).is_empty());
    }

    /// The full stalk with a random 0.25 mm band ±0.5 mm at its root face (z = 12.5 mm, the
    /// packing's seed 1) needs about 11,300 relaxation sweeps (counted once with a temporary
    /// print): the 2,000-sweep limit before stop 28 refused it. It packs now, overlap-free to
    /// 1 %.
    #[test]
    fn a_dense_random_band_packs_past_the_old_sweep_limit() {
        let spec = StalkSpec {
            packing: Packing::Random,
            seed: 1,
            band: Some(BandSpec {
                center_z_m: Some(12.5e-3),
                half_width_m: 0.5e-3,
                sphere_diameter_m: 0.25e-3,
                ..BandSpec::default()
            }),
            ..StalkSpec::default()
        };
        let s = spec.generate().unwrap();
        assert_eq!(s.len(), 5562);
        let fine = s.iter().filter(|p| p.fine).count();
        assert!(fine > 1000, "{fine} fine spheres");
        let pos: Vec<Vec3> = s.iter().map(|p| p.pos).collect();
        let rad: Vec<f64> = s.iter().map(|p| p.radius * 0.99).collect();
        assert!(pairs_within(&pos, &rad, 1.0, 0.0).is_empty());
    }

    /// The small stalk of the shear tests (3 mm × 4 mm) with a band of 0.25 mm spheres.
    fn banded(packing: Packing) -> StalkSpec {
        let d = StalkSpec::default();
        StalkSpec {
            diameter_m: 3e-3,
            length_m: 4e-3,
            packing,
            el1: LayerSpec {
                count: 120,
                ..d.el1
            },
            el2: LayerSpec { count: 72, ..d.el2 },
            ip: LayerSpec { count: 24, ..d.ip },
            band: Some(BandSpec {
                center_z_m: Some(2e-3),
                half_width_m: 1e-3,
                sphere_diameter_m: 0.25e-3,
                ..BandSpec::default()
            }),
            ..d
        }
    }

    #[test]
    fn a_band_replaces_each_layer_by_fine_spheres_at_its_solid_fraction() {
        let spec = banded(Packing::Rings);
        let s = spec.generate().unwrap();
        let pos: Vec<Vec3> = s.iter().map(|p| p.pos).collect();
        let rad: Vec<f64> = s.iter().map(|p| p.radius * (1.0 - 1e-9)).collect();
        assert!(pairs_within(&pos, &rad, 1.0, 0.0).is_empty(), "overlaps");
        let (lo, hi) = spec.band_z_m().unwrap();
        for p in &s {
            if p.fine {
                // The band grows to the coarse planes next to it (IP's 0.45 mm planes end
                // 0.025 mm short of the band), never further than one coarse sphere.
                assert_eq!(p.radius, 0.125e-3);
                assert!(p.pos.z - p.radius >= lo - 0.45e-3 && p.pos.z + p.radius <= hi + 0.45e-3);
            } else {
                assert!(p.pos.z + p.radius <= lo + 1e-12 || p.pos.z - p.radius >= hi - 1e-12);
            }
        }
        // Each layer's solid volume per length is the same inside the band and outside it
        // (the band here takes exactly four of the eight coarse planes).
        for layer in Layer::ALL {
            let vol = |fine: bool| -> f64 {
                s.iter()
                    .filter(|p| p.layer == layer && p.fine == fine)
                    .map(|p| sphere_volume(p.radius))
                    .sum()
            };
            let (band, rest) = (vol(true) / (hi - lo), vol(false) / (4e-3 - (hi - lo)));
            assert!(
                (band / rest - 1.0).abs() < 0.2,
                "{layer:?}: band {band:.3e} vs rest {rest:.3e} m³/m"
            );
        }
        let fine = s.iter().filter(|p| p.fine).count();
        assert!(fine > 500 && fine < 1000, "{fine} fine spheres");
        // Without a band, nothing is fine and the stalk is the one it always was.
        let plain = StalkSpec { band: None, ..spec }.generate().unwrap();
        assert!(plain.iter().all(|p| !p.fine));
        assert_eq!(plain.len(), 216);
    }

    #[test]
    fn a_random_band_is_seeded_and_overlap_free() {
        let mut spec = banded(Packing::Random);
        spec.band = Some(BandSpec {
            sphere_diameter_m: 0.1e-3,
            ..spec.band.unwrap()
        });
        // Half the small stalk's counts per length: its EL1 covers 86 % of its cylinder, near
        // the limit of a random packing, and with a band its spheres lose the band's length.
        spec.length_m = 3e-3;
        for l in [&mut spec.el1, &mut spec.el2, &mut spec.ip] {
            l.count = l.count * 3 / 8;
        }
        spec.band.as_mut().unwrap().center_z_m = Some(1.5e-3);
        spec.band.as_mut().unwrap().half_width_m = 0.15e-3;
        let a = spec.generate().unwrap();
        assert_eq!(a, spec.generate().unwrap());
        assert!(a.iter().any(|p| p.fine));
        let pos: Vec<Vec3> = a.iter().map(|p| p.pos).collect();
        let rad: Vec<f64> = a.iter().map(|p| p.radius * 0.99).collect();
        assert!(pairs_within(&pos, &rad, 1.0, 0.0).is_empty());
    }

    #[test]
    fn bad_band_values_are_refused_naming_the_key() {
        let err = |f: &dyn Fn(&mut BandSpec)| {
            let mut spec = banded(Packing::Rings);
            f(spec.band.as_mut().unwrap());
            spec.validate().unwrap_err().to_string()
        };
        assert!(err(&|b| b.sphere_diameter_m = 0.5e-3).contains("stalk.band.sphere_diameter_m"));
        assert!(err(&|b| b.sphere_diameter_m = -1.0).contains("stalk.band.sphere_diameter_m"));
        assert!(err(&|b| b.sphere_diameter_m = 0.18e-3).contains("do not fill"));
        assert!(err(&|b| b.half_width_m = 0.0).contains("stalk.band.half_width_m"));
        assert!(err(&|b| b.half_width_m = 0.05e-3).contains("stalk.band.half_width_m"));
        assert!(err(&|b| b.center_z_m = Some(3.5e-3)).contains("stalk.band.center_z_m"));
        assert!(err(&|b| b.center_z_m = Some(f64::NAN)).contains("stalk.band.center_z_m"));
    }
}
