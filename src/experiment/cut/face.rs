//! The retained piece(s) of a cut, rendered by [`crate::render`] and scored by the same
//! `section::score` call and parameters as photos.

use std::path::PathBuf;

use super::config::FaceConfig;
use super::fixture::{clamp_sets, CutFixture, StalkGeometry};
use super::fracture::{self, Zones};
use crate::error::{Error, Result};
use crate::render;
use crate::scores::ScoreRow;
use crate::section;
use crate::sim::{names, System};

/// The particles of `sys` as the renderer reads them, with their intact bonds; particles that
/// left the domain or lie beyond the stalk's ends (flung debris) are left out, so the clamped
/// ends are where the renderer looks for them.
pub fn render_particles(sys: &System, stalk: &StalkGeometry) -> render::ParticleSnapshot {
    let p = &sys.particles;
    let lost: std::collections::HashSet<usize> = sys.lost.iter().map(|i| i.idx()).collect();
    let keep: Vec<usize> = (0..p.len())
        .filter(|&i| {
            !lost.contains(&i)
                && p.pos[i].z - p.radius[i] >= stalk.z_m.0 - 1e-9
                && p.pos[i].z + p.radius[i] <= stalk.z_m.1 + 1e-9
        })
        .collect();
    let mut index = vec![usize::MAX; p.len()];
    for (k, &i) in keep.iter().enumerate() {
        index[i] = k;
    }
    let bonds = sys
        .bonds
        .links
        .iter()
        .zip(sys.bonds.state.iter())
        .filter(|(l, s)| {
            s.intact && index[l.i as usize] != usize::MAX && index[l.j as usize] != usize::MAX
        })
        .map(|(l, _)| render::Bond {
            a: render::FileId(p.tag[l.i as usize]),
            b: render::FileId(p.tag[l.j as usize]),
            intact: true,
        })
        .collect();
    render::ParticleSnapshot {
        ids: keep.iter().map(|&i| render::FileId(p.tag[i])).collect(),
        positions: keep.iter().map(|&i| p.pos[i].to_array()).collect(),
        radii: keep.iter().map(|&i| p.radius[i]).collect(),
        types: Some(keep.iter().map(|&i| p.material[i] as i64 + 1).collect()),
        velocities: Some(keep.iter().map(|&i| p.vel[i].to_array()).collect()),
        fixed: None,
        bonds: Some(bonds),
        timestep: Some(sys.steps),
        time_s: Some(sys.time_s),
    }
}

/// The faces of one cut, rendered and scored.
#[derive(Debug)]
pub struct FaceScores {
    /// Scores rows (`source = dem`), one per piece × azimuth.
    pub rows: Vec<ScoreRow>,
    /// The rendered faces (for images).
    pub faces: Vec<render::FaceResult>,
}

/// Renders the retained piece(s) of `sys` and scores them with `section` — the same call and
/// parameters as `cutface score` — into scores rows named by [`render::sample_name`], with
/// `conditions` as carried columns.
pub fn score_faces(
    sys: &System,
    fx: &CutFixture,
    face: &FaceConfig,
    section: &section::Params,
    name: &str,
    conditions: &[(String, String)],
) -> Result<FaceScores> {
    let bp = face.batch_params(section.clone())?;
    let snap = render_particles(sys, &fx.stalk);
    let path = PathBuf::from(format!("{name}/{}", names::PARTICLES_DUMP));
    let (lo, hi) = clamp_sets(sys, &fx.stalk);
    let faces = if fracture::joined(sys, &lo, &hi) {
        // Not cut through: there is no face to look at (the study's "incomplete cut").
        let spanning = fracture::classify(
            sys,
            &lo,
            &hi,
            Zones::new(
                fx.stalk.z_m.0,
                fx.stalk.z_m.1,
                fx.clamp_m,
                fx.blade_z_m,
                fx.stalk.particle_diameter_m,
            ),
        )
        .bonds_spanning_cut;
        bp.ends
            .iter()
            .flat_map(|&end| {
                bp.azimuths_deg.iter().map(move |&az| render::FaceResult {
                    timestep: Some(sys.steps),
                    time_s: Some(sys.time_s),
                    piece: end,
                    azimuth_deg: az,
                    particles: 0,
                    loose_particles: 0,
                    particle_size_um: None,
                    image: None,
                    view: None,
                    score: Err(Error::Section(format!(
                        "the stalk is not cut through ({spanning} intact bond(s) span the cut; fracture mode incomplete): no face"
                    ))),
                })
            })
            .collect()
    } else {
        render::batch::run_snapshots(&path, &[snap], &bp)
    };
    let src = render::RowSource {
        base: name,
        path: &path,
        carried: conditions,
        um_per_px: face.um_per_px,
        several_snapshots: false,
    };
    let rows = faces.iter().map(|f| render::face_row(&src, f)).collect();
    Ok(FaceScores { rows, faces })
}
