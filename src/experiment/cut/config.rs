//! `[cut]` and `[cut.face]`: the cutting test's kinematics, start and end, and how the retained
//! face is rendered and scored.

use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};
use crate::render::{self, Axis, Look, Loose, Pieces};
use crate::section;
use crate::synth::appearance::Plate;

/// `[cut]`: kinematics, start, end of the cutting test, and how the face is scored.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct CutConfig {
    /// Tool speed, rev/min, > 0 (counter-clockwise seen from +Z). Default 300 (the study).
    pub rpm: f64,
    /// Feed speed along +X, m/s. Default 0.3 (the study).
    pub feed_m_s: f64,
    /// Radius on the modular tool at which it meets the stalk's axis, m; default the middle of
    /// the exposed blade.
    pub cut_radius_m: Option<f64>,
    /// Tool-axis position (x, y) at t = 0, m; default from the tool (modular: `cut_radius_m`
    /// behind the stalk's axis; conventional: the disc's rim `start_gap_m` before the stalk);
    /// required for an STL tool.
    pub start_position_m: Option<[f64; 2]>,
    /// Rotation of the tool about its axis at t = 0, degrees; default the phase at which the
    /// tool stands `start_gap_m` before the stalk (0 for the disc).
    pub phase_deg: Option<f64>,
    /// Gap between the tool and the stalk's surface at t = 0, m. Default 0.2e-3.
    pub start_gap_m: f64,
    /// Simulated time after the tool has swept the whole stalk cross-section (or the stalk
    /// has separated), s: the residual phase of friction with the retained stalk; a stalk
    /// still whole and still touched by the tool then is pushed on until it separates, the
    /// tool leaves it, or `max_time_s`. Default 1e-3.
    pub residual_s: f64,
    /// Longest simulated time, s. Default 0.04.
    pub max_time_s: f64,
    /// The peaks are those of the forces averaged over this window, s. Default 5e-5.
    pub peak_window_s: f64,
    /// End the run `residual_s` after the stalk separated, if that comes before the sweep is
    /// complete. Default true.
    pub stop_when_separated: bool,
    /// `[cut.face]`: rendering and scoring of the retained face.
    pub face: FaceConfig,
}

impl Default for CutConfig {
    fn default() -> Self {
        CutConfig {
            rpm: 300.0,
            feed_m_s: 0.3,
            cut_radius_m: None,
            start_position_m: None,
            phase_deg: None,
            start_gap_m: 0.2e-3,
            residual_s: 1e-3,
            max_time_s: 0.04,
            peak_window_s: 5e-5,
            stop_when_separated: true,
            face: FaceConfig::default(),
        }
    }
}

/// `[cut.face]`: how the retained piece's face is rendered (`crate::render`); the section
/// pipeline's parameters are those of `cutface score` (its flags).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct FaceConfig {
    /// Render scale, µm per pixel. Default 5.
    pub um_per_px: f64,
    /// Azimuths of the side views, degrees. Default [0, 90, 180, 270].
    pub azimuths_deg: Vec<f64>,
    /// `microscope` or `plain`. Default `microscope`.
    pub appearance: Look,
    /// Stage plate: `dark` or `light`. Default `dark`.
    pub plate: Plate,
    /// Loose particles on the face: `keep` or `drop`. Default `keep`.
    pub loose: Loose,
    /// Piece scored: `min` (the root end), `max` or `both`. Default `min`.
    pub base: Pieces,
    /// Seed of the appearance model. Default 0.
    pub seed: u64,
    /// Save the rendered sections as PNG. Default true.
    pub images: bool,
    /// Score the face at all. Default true.
    pub enabled: bool,
}

impl Default for FaceConfig {
    fn default() -> Self {
        FaceConfig {
            um_per_px: 5.0,
            azimuths_deg: vec![0.0, 90.0, 180.0, 270.0],
            appearance: Look::Microscope,
            plate: Plate::Dark,
            loose: Loose::Keep,
            base: Pieces::Min,
            seed: 0,
            images: true,
            enabled: true,
        }
    }
}

impl CutConfig {
    /// Checks the ranges; errors name the key.
    pub fn validate(&self) -> Result<()> {
        let pos = |k: &str, v: f64| {
            if v > 0.0 && v.is_finite() {
                Ok(())
            } else {
                Err(Error::param(k, format!("must be positive, got {v}")))
            }
        };
        pos("cut.rpm", self.rpm)?;
        if !(self.feed_m_s >= 0.0 && self.feed_m_s.is_finite()) {
            return Err(Error::param("cut.feed_m_s", "must be ≥ 0"));
        }
        if let Some(r) = self.cut_radius_m {
            pos("cut.cut_radius_m", r)?;
        }
        if let Some(p) = self.start_position_m {
            if !p.iter().all(|v| v.is_finite()) {
                return Err(Error::param("cut.start_position_m", "must be finite"));
            }
        }
        if let Some(p) = self.phase_deg {
            if !p.is_finite() {
                return Err(Error::param("cut.phase_deg", "must be finite"));
            }
        }
        pos("cut.start_gap_m", self.start_gap_m)?;
        if !(self.residual_s >= 0.0 && self.residual_s.is_finite()) {
            return Err(Error::param("cut.residual_s", "must be ≥ 0"));
        }
        pos("cut.max_time_s", self.max_time_s)?;
        pos("cut.peak_window_s", self.peak_window_s)?;
        self.face.batch_params(section::Params::default())?;
        Ok(())
    }
}

impl FaceConfig {
    /// The renderer's batch parameters with the section pipeline's `section` parameters.
    pub fn batch_params(&self, section: section::Params) -> Result<render::BatchParams> {
        let k = |s: &str| format!("cut.face.{s}");
        if self.azimuths_deg.is_empty() || !self.azimuths_deg.iter().all(|a| a.is_finite()) {
            return Err(Error::param(
                k("azimuths_deg"),
                "needs at least one finite azimuth",
            ));
        }
        let view = render::ViewParams {
            um_per_px: self.um_per_px,
            ..render::ViewParams::default()
        };
        view.validate()
            .map_err(|e| Error::param(k("um_per_px"), e.to_string()))?;
        Ok(render::BatchParams {
            axis: Some(Axis::Z),
            ends: self.base.ends(),
            fragment: render::FragmentParams {
                loose: self.loose,
                ..render::FragmentParams::default()
            },
            view,
            azimuths_deg: self.azimuths_deg.clone(),
            look: self.appearance,
            seed: self.seed,
            plate: self.plate,
            section,
            ..render::BatchParams::default()
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn default_face_config_is_valid() {
        FaceConfig::default()
            .batch_params(section::Params::default())
            .unwrap();
    }
}
