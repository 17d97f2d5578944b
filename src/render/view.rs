//! The orthographic side view of a retained stalk, as under the microscope: stalk axis
//! vertical, cut face up, seen from azimuth θ around the axis; spheres project to discs.
//! The image window puts a background margin above the face and at both sides, and ends at
//! the bottom inside the stalk, so that the stalk reaches the bottom border like in a photo.
//! The window's width is the piece's diameter about its axis (its largest radial extent,
//! twice), not its projected width at this azimuth, so every azimuth gives the same width.

use super::fragment::{Axis, End};
use super::io::ParticleSnapshot;
use super::raster::{self, Coverage, Disc};
use crate::error::{Error, Result};

/// Parameters of one view.
#[derive(Debug, Clone, PartialEq)]
pub struct ViewParams {
    /// Image scale (µm per pixel). Default 5.0.
    pub um_per_px: f64,
    /// Azimuth around the stalk axis (degrees). Default 0.
    pub azimuth_deg: f64,
    /// Background margin above the face and at each side, as a fraction of the stalk's
    /// diameter about its axis (dimensionless). Default 0.12 (and never less than 16 px).
    pub margin: f64,
    /// How far below the face's lowest point the image reaches, as a fraction of the stalk's
    /// diameter about its axis (dimensionless); the image never extends below the stalk. Default 0.4.
    pub depth: f64,
    /// Largest image side allowed (px). Default 16000.
    pub max_side_px: u32,
}

impl Default for ViewParams {
    fn default() -> Self {
        ViewParams {
            um_per_px: 5.0,
            azimuth_deg: 0.0,
            margin: 0.12,
            depth: 0.4,
            max_side_px: 16000,
        }
    }
}

impl ViewParams {
    /// Checks the ranges.
    pub fn validate(&self) -> Result<()> {
        if !(self.um_per_px > 0.0 && self.um_per_px.is_finite()) {
            return Err(Error::param("--um-per-px", "must be a finite number > 0"));
        }
        if !self.azimuth_deg.is_finite() {
            return Err(Error::param("--azimuths", "must be finite"));
        }
        if !(self.margin >= 0.0
            && self.margin.is_finite()
            && self.depth > 0.0
            && self.depth.is_finite())
        {
            return Err(Error::param(
                "margin/depth",
                "must be finite, margin ≥ 0, depth > 0",
            ));
        }
        Ok(())
    }
}

/// A rendered side view.
#[derive(Debug, Clone)]
pub struct View {
    /// Coverage image (1 = stalk, 0 = background), cut face at the top.
    pub coverage: Coverage,
    /// Exact top envelope of the discs at each column centre (px from the image top); `None`
    /// where no disc reaches. For checking the image path, not reported.
    pub envelope_px: Vec<Option<f64>>,
    /// Image scale (µm per pixel).
    pub um_per_px: f64,
    /// Discs in pixel coordinates (those inside the window).
    pub discs: Vec<Disc>,
}

/// Projects particles `sel` of `p` to discs in the view plane (metres): (u, s, r), with s up
/// (towards the cut face) and u across.
pub fn project(
    p: &ParticleSnapshot,
    sel: &[usize],
    axis: Axis,
    base: End,
    azimuth_deg: f64,
) -> Vec<(f64, f64, f64)> {
    let a = axis.index();
    let (e1, e2) = ((a + 1) % 3, (a + 2) % 3);
    let th = azimuth_deg.to_radians();
    let (c, s) = (th.cos(), th.sin());
    // Base at max: turn the stalk 180° about e1 (s → −s, e2 → −e2), a rotation, not a mirror.
    let sign = match base {
        End::Min => 1.0,
        End::Max => -1.0,
    };
    sel.iter()
        .map(|&i| {
            let q = p.positions[i];
            (c * q[e1] + s * sign * q[e2], sign * q[a], p.radii[i])
        })
        .collect()
}

/// The view-plane coordinate u of the point (e1, e2) = (`q1`, `q2`), as [`project`] maps it.
fn project_point(q1: f64, q2: f64, base: End, azimuth_deg: f64) -> f64 {
    let th = azimuth_deg.to_radians();
    let sign = match base {
        End::Min => 1.0,
        End::Max => -1.0,
    };
    th.cos() * q1 + th.sin() * sign * q2
}

/// Renders particles `sel` of `p` seen from the side.
pub fn render(
    p: &ParticleSnapshot,
    sel: &[usize],
    axis: Axis,
    base: End,
    params: &ViewParams,
) -> Result<View> {
    params.validate()?;
    if sel.is_empty() {
        return Err(Error::Section(
            "the retained fragment has no particles".into(),
        ));
    }
    let px = params.um_per_px * 1e-6;
    let d = project(p, sel, axis, base, params.azimuth_deg);
    let umin = d.iter().map(|t| t.0 - t.2).fold(f64::INFINITY, f64::min);
    let umax = d
        .iter()
        .map(|t| t.0 + t.2)
        .fold(f64::NEG_INFINITY, f64::max);
    let smax = d
        .iter()
        .map(|t| t.1 + t.2)
        .fold(f64::NEG_INFINITY, f64::max);
    let smin = d.iter().map(|t| t.1 - t.2).fold(f64::INFINITY, f64::min);
    let width = umax - umin;
    // The window is the same at every azimuth: as wide as the piece's largest radial extent
    // about its axis (the centre of its cross-section's bounding box), centred on the axis,
    // so faces seen from several sides share one size and scale and can be set side by side.
    let a = axis.index();
    let (e1, e2) = ((a + 1) % 3, (a + 2) % 3);
    let bb = |e: usize| {
        sel.iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &i| {
                let v = p.positions[i][e];
                (lo.min(v), hi.max(v))
            })
    };
    let ((a1, b1), (a2, b2)) = (bb(e1), bb(e2));
    let (c1, c2) = (0.5 * (a1 + b1), 0.5 * (a2 + b2));
    let radial = sel
        .iter()
        .map(|&i| {
            let q = p.positions[i];
            (q[e1] - c1).hypot(q[e2] - c2) + p.radii[i]
        })
        .fold(0.0f64, f64::max);
    let uc = project_point(c1, c2, base, params.azimuth_deg);
    let (vmin, vmax) = ((uc - radial).min(umin), (uc + radial).max(umax));
    let span = vmax - vmin;
    let margin = (params.margin * span).max(16.0 * px);
    let w = ((span + 2.0 * margin) / px).ceil();
    if w > params.max_side_px as f64 {
        return Err(Error::param(
            "--um-per-px",
            format!(
                "the image would be {w} px wide (max {}); use a coarser scale",
                params.max_side_px
            ),
        ));
    }
    let w = w as u32;
    let u0 = vmin - margin;
    let s_top = smax + margin;
    // The face's lowest point: the exact envelope over the inner 80 % of the width.
    let pre: Vec<Disc> = d
        .iter()
        .map(|&(u, s, r)| Disc {
            x: (u - u0) / px,
            y: (s_top - s) / px,
            r: r / px,
        })
        .collect();
    let env = raster::envelope(&pre, w);
    let (c0, c1) = (
        ((umin + 0.1 * width - u0) / px) as usize,
        (((umax - 0.1 * width - u0) / px) as usize).min(w as usize),
    );
    let lowest = env[c0..c1.max(c0 + 1).min(w as usize)]
        .iter()
        .flatten()
        .fold(f64::NEG_INFINITY, |a, &b| a.max(b));
    let lowest = if lowest.is_finite() {
        lowest
    } else {
        (smax - smin) / px
    };
    let bottom = (lowest + params.depth * span / px).min((s_top - smin) / px);
    let h = bottom.ceil().max(1.0);
    if h > params.max_side_px as f64 {
        return Err(Error::param(
            "--um-per-px",
            format!(
                "the image would be {h} px tall (max {}); use a coarser scale",
                params.max_side_px
            ),
        ));
    }
    let h = h as u32;
    // Discs that reach into the window.
    let discs: Vec<Disc> = pre.into_iter().filter(|c| c.y - c.r < h as f64).collect();
    let coverage = raster::coverage(&discs, w, h);
    // Discs wholly below the window cannot be the top of a column inside it.
    let envelope_px = env
        .into_iter()
        .map(|e| e.filter(|&e| e < h as f64))
        .collect();
    Ok(View {
        coverage,
        envelope_px,
        um_per_px: params.um_per_px,
        discs,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn field_docs_state_the_defaults() {
        let src = include_str!("view.rs");
        let d = ViewParams::default();
        assert!(src.contains(&format!(
            "Image scale (µm per pixel). Default {:.1}.",
            d.um_per_px
        )));
        assert!(src.contains(&format!(
            "Azimuth around the stalk axis (degrees). Default {}.",
            d.azimuth_deg
        )));
        assert!(src.contains(&format!(
            "(dimensionless). Default {} (and never less than 16 px)",
            d.margin
        )));
        assert!(src.contains(&format!(
            "(dimensionless); the image never extends below the stalk. Default {}.",
            d.depth
        )));
        assert!(src.contains(&format!(
            "Largest image side allowed (px). Default {}.",
            d.max_side_px
        )));
    }
}
