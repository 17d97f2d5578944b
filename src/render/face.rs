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
