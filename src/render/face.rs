//! From a snapshot to section images: pick the retained piece(s), render each side view, and
//! turn coverage into an RGB image with the appearance model — ready for the same
//! `section::score` call as photos.

use super::fragment::{retained, Axis, End, Fragment, FragmentParams};
use super::io::ParticleSnapshot;
use super::view::{self, View, ViewParams};
use crate::error::{Error, Result};
use crate::synth::appearance::{self, Appearance, Plate};
use image::RgbImage;

/// How coverage becomes a picture.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Look {
    /// The appearance model's plain preset ([`Appearance::plain`]): flat tissue colour on a
    /// flat plate, mixed by coverage; no streaks, shading, illumination, blur or noise.
    Plain,
    /// The synthetic-section appearance model (tissue colour, streaks, illumination, noise,
    /// blur). Default.
    #[default]
    Microscope,
}

impl std::str::FromStr for Look {
    type Err = Error;
    fn from_str(s: &str) -> Result<Self> {
        match s {
            "plain" => Ok(Look::Plain),
            "microscope" => Ok(Look::Microscope),
            _ => Err(Error::param(
                "appearance",
                format!("`{s}` is not plain or microscope"),
            )),
        }
    }
}

/// Turns coverage into a section photo with `look` on `plate`, seeded by `seed`: the same
/// appearance model (`synth::appearance::render`) that makes the synthetic photos.
pub fn picture(cov: &super::raster::Coverage, look: Look, plate: Plate, seed: u64) -> RgbImage {
    let app = match look {
        Look::Plain => Appearance::plain(plate),
        Look::Microscope => Appearance {
            plate,
            ..Appearance::default()
        },
    };
    appearance::render(cov, &app, seed)
}

/// One retained piece of a snapshot.
#[derive(Debug, Clone, PartialEq)]
pub struct Piece {
    /// The clamped end it is attached to.
    pub end: End,
    /// The stalk axis used.
    pub axis: Axis,
    /// The fragment.
    pub fragment: Fragment,
}

/// The retained piece at each end in `ends`; `axis` `None` takes the particles' long axis.
/// When two requested pieces are one fragment (the cut did not go through), that is an error
/// for both.
pub fn pieces(
    p: &ParticleSnapshot,
    axis: Option<Axis>,
    ends: &[End],
    fp: &FragmentParams,
) -> Vec<Result<Piece>> {
    let axis = axis.unwrap_or_else(|| Axis::longest(p));
    let frags: Vec<Fragment> = ends.iter().map(|&e| retained(p, axis, e, fp)).collect();
    ends.iter()
        .zip(frags.iter())
        .map(|(&end, f)| {
            if ends.len() > 1 && f.reaches_other_end {
                return Err(Error::Section(format!(
                    "pieces min and max are one fragment along {} (the stalk is not cut through)",
                    axis.name()
                )));
            }
            if f.indices.is_empty() {
                return Err(Error::Section(format!(
                    "no particles attached to the {} end",
                    end.name()
                )));
            }
            let min = (fp.min_piece_frac * p.len() as f64).ceil() as usize;
            if f.indices.len() < min {
                return Err(Error::Section(format!(
                    "the piece at the {} end has only {} of {} particles (< {:.0} %): a chip or a lone particle, not a retained stalk",
                    end.name(),
                    f.indices.len(),
                    p.len(),
                    100.0 * fp.min_piece_frac
                )));
            }
            Ok(Piece {
                end,
                axis,
                fragment: f.clone(),
            })
        })
        .collect()
}

/// Renders `piece` of `p` at `params` (its azimuth included).
pub fn render_piece(p: &ParticleSnapshot, piece: &Piece, params: &ViewParams) -> Result<View> {
    view::render(p, &piece.fragment.indices, piece.axis, piece.end, params)
}

/// The diameter of the particles that make the face, µm: over the image columns, the median
/// diameter of the disc whose top is the column's top (the owner of the exact envelope). Where
/// a band of fine spheres carries the face it is their size; `None` for an empty view.
pub fn face_particle_size_um(view: &View) -> Option<f64> {
    let w = view.coverage.width() as usize;
    let mut top = vec![(f64::INFINITY, 0.0f64); w];
    for d in &view.discs {
        let i0 = ((d.x - d.r - 0.5).ceil().max(0.0)) as usize;
        let i1 = (d.x + d.r - 0.5).floor();
        if i1 < 0.0 || i0 >= w {
            continue;
        }
        let i1 = (i1 as usize).min(w - 1);
        for (i, slot) in top.iter_mut().enumerate().take(i1 + 1).skip(i0) {
            let dx = i as f64 + 0.5 - d.x;
            let t = d.y - (d.r * d.r - dx * dx).max(0.0).sqrt();
            if t < slot.0 {
                *slot = (t, 2.0 * d.r);
            }
        }
    }
    let mut sizes: Vec<f64> = top
        .iter()
        .filter(|t| t.0.is_finite())
        .map(|t| t.1 * view.um_per_px)
        .collect();
    if sizes.is_empty() {
        return None;
    }
    sizes.sort_by(f64::total_cmp);
    // To 0.001 µm: the px round trip leaves 500.00000000000006.
    Some((sizes[sizes.len() / 2] * 1e3).round() / 1e3)
}

/// The flat-cut floor: Ra_c (µm) of a plane cut through a packing of spheres of diameter d,
/// per mm² of d². A retained piece cut exactly on a plane still shows its spheres' caps; seen
/// from the side the face is the highest cap along each line of sight, and the σ = 5 px blur
/// takes out the short waves of small caps, so the floor falls as d² rather than d.
/// Measured (`cargo bench --bench multires -- floor`, `docs/dem.md`): flat cuts through seeded
/// random packings at 5 µm/px with the default section parameters, mean + 2 SD over four cut
/// heights and four azimuths, 65.7 µm at the study's sizes (0.5/0.45 mm), 4.1 µm at 0.125 mm,
/// 2.3 µm at 0.1 mm (ring packings are smoother: 13.4, 0.07 and 0.06 µm); 66 µm / 0.25 mm².
pub const FLAT_CUT_RA_C_UM_PER_MM2: f64 = 264.0;

/// The smallest face Ra_c (µm) that particles of diameter `particle_size_um` can resolve,
/// [`FLAT_CUT_RA_C_UM_PER_MM2`] × d²: a face whose Ra_c is below it cannot be told from a flat
/// cut through such particles, and gets a `qc` warning.
pub fn resolvable_ra_c_um(particle_size_um: f64) -> f64 {
    let d_mm = 1e-3 * particle_size_um;
    FLAT_CUT_RA_C_UM_PER_MM2 * d_mm * d_mm
}
