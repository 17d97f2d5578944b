//! Orchestration for `cutface render`: for one particle file, read the selected snapshots (and
//! their bonds), choose the retained piece(s), render each azimuth, make the image with the
//! appearance model and score it with the **same** `section::score` call and `Params` as
//! photos.

use super::face::{self, Look, Piece};
use super::fragment::{Axis, End, FragmentParams};
use super::io::{self, ParticleSnapshot, ReadOptions};
use super::view::{View, ViewParams};
use crate::error::{Error, Result};
use crate::section::{self, SectionScore};
use crate::synth::appearance::Plate;
use image::{DynamicImage, RgbImage};
use rayon::prelude::*;
use std::path::{Path, PathBuf};

/// Everything `cutface render` needs besides the file list.
#[derive(Debug, Clone)]
pub struct BatchParams {
    /// How to read the files.
    pub read: ReadOptions,
    /// Stalk axis; `None` takes each snapshot's long axis. Default `None`.
    pub axis: Option<Axis>,
    /// The clamped end(s) whose piece is scored. Default `[End::Min]`.
    pub ends: Vec<End>,
    /// Fragment choice.
    pub fragment: FragmentParams,
    /// View parameters (the azimuth is taken from `azimuths_deg`).
    pub view: ViewParams,
    /// Azimuths (degrees). Default `[0]`.
    pub azimuths_deg: Vec<f64>,
    /// Appearance. Default [`Look::Microscope`].
    pub look: Look,
    /// Seed of the appearance model's randomness. Default 0.
    pub seed: u64,
    /// Stage plate of the picture. Default dark.
    pub plate: Plate,
    /// Section parameters: the same as `cutface score` uses.
    pub section: section::Params,
}

impl Default for BatchParams {
    fn default() -> Self {
        BatchParams {
            read: ReadOptions::default(),
            axis: None,
            ends: vec![End::Min],
            fragment: FragmentParams::default(),
            view: ViewParams::default(),
            azimuths_deg: vec![0.0],
            look: Look::Microscope,
            seed: 0,
            plate: Plate::Dark,
            section: section::Params::default(),
        }
    }
}

/// One rendered and scored face (one snapshot × piece × azimuth).
#[derive(Debug)]
pub struct FaceResult {
    /// Time step of the snapshot, when known.
    pub timestep: Option<u64>,
    /// Simulated time (s), when known.
    pub time_s: Option<f64>,
    /// The piece (clamped end).
    pub piece: End,
    /// Azimuth (degrees).
    pub azimuth_deg: f64,
    /// Particles rendered (retained fragment, plus loose ones when kept).
    pub particles: usize,
    /// Loose particles found on the face.
    pub loose_particles: usize,
    /// Diameter of the particles that make the face, µm ([`face::face_particle_size_um`]),
    /// when rendered.
    pub particle_size_um: Option<f64>,
    /// The rendered image (when rendering succeeded).
    pub image: Option<RgbImage>,
    /// The exact envelope and coverage (when rendering succeeded).
    pub view: Option<View>,
    /// The score, or why the face could not be rendered or scored.
    pub score: Result<SectionScore>,
}

impl FaceResult {
    /// The face as a figure for a person: the rendered picture with a band below it naming
    /// `name`, the azimuth, the scale and Ra_c, and a scale bar (`None` when it was not
    /// rendered). The picture's pixels are the scored ones; only the band is added.
    pub fn figure(&self, name: &str) -> Option<RgbImage> {
        let img = self.image.as_ref()?;
        let um = self.view.as_ref().map(|v| v.um_per_px)?;
        let score = match &self.score {
            Ok(s) => format!("Ra_c {:.1} µm", s.roughness.ra_c_px * um),
            Err(_) => "not scored".to_string(),
        };
        // The figures first: a long run name is what the ellipsis shortens.
        let caption = format!(
            "{score} · azimuth {}° · {um} µm/px · DEM face {name}",
            self.azimuth_deg
        );
        Some(crate::section::overlay::with_scale_band(img, &caption, um))
    }
}

/// The seed of one face: the batch seed mixed with the face's place, so that images differ
/// between faces but a face's image does not depend on the others (determinism under threads).
pub fn face_seed(
    seed: u64,
    path: &Path,
    timestep: Option<u64>,
    piece: End,
    azimuth_deg: f64,
) -> u64 {
    // FNV-1a over the identifying parts.
    let mut h: u64 = 0xcbf2_9ce4_8422_2325 ^ seed;
    let mut eat = |b: &[u8]| {
        for &x in b {
            h ^= x as u64;
            h = h.wrapping_mul(0x0100_0000_01b3);
        }
    };
    eat(path.to_string_lossy().as_bytes());
    eat(&timestep.unwrap_or(u64::MAX).to_le_bytes());
    eat(piece.name().as_bytes());
    eat(&azimuth_deg.to_bits().to_le_bytes());
    h
}

/// The bonds file of `path` from a template: `{stem}` → the file's stem, `{dir}` → its folder,
/// `{name}` → its file name. A template without placeholders names one file for all inputs.
pub fn bonds_path(template: &str, path: &Path) -> PathBuf {
    let stem = path
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    let name = path
        .file_name()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    let dir = path
        .parent()
        .map(|d| d.to_string_lossy().into_owned())
        .unwrap_or_default();
    let dir = if dir.is_empty() { ".".to_string() } else { dir };
    PathBuf::from(
        template
            .replace("{stem}", &stem)
            .replace("{name}", &name)
            .replace("{dir}", &dir),
    )
}

/// Reads `path` (and its bonds file) and returns its snapshots with bonds attached.
pub fn read(
    path: &Path,
    bonds: Option<&Path>,
    opts: &ReadOptions,
) -> Result<Vec<ParticleSnapshot>> {
    open(path, bonds, opts)?.collect()
}

/// Opens `path` (and its bonds file) to read its snapshots one at a time, bonds attached (see
/// [`io::Snapshots`]: one snapshot in memory at a time for a LAMMPS dump).
pub fn open<'a>(
    path: &Path,
    bonds: Option<&'a Path>,
    opts: &'a ReadOptions,
) -> Result<impl ExactSizeIterator<Item = Result<ParticleSnapshot>> + 'a> {
    let snaps = io::open_particles(path, opts)?;
    Ok(WithBonds { snaps, bonds, opts })
}

struct WithBonds<'a> {
    snaps: io::Snapshots,
    bonds: Option<&'a Path>,
    opts: &'a ReadOptions,
}

impl Iterator for WithBonds<'_> {
    type Item = Result<ParticleSnapshot>;
    fn next(&mut self) -> Option<Self::Item> {
        let s = self.snaps.next()?;
        Some(s.and_then(|mut s| {
            if let Some(b) = self.bonds {
                let mut bs = io::read_bonds(b, self.opts, &s)?;
                if let Some(own) = s.bonds.take() {
                    bs.extend(own);
                }
                s.bonds = Some(bs);
            }
            Ok(s)
        }))
    }
    fn size_hint(&self) -> (usize, Option<usize>) {
        let n = self.snaps.remaining();
        (n, Some(n))
    }
}

impl ExactSizeIterator for WithBonds<'_> {}

/// Renders and scores every snapshot × piece × azimuth of already-read snapshots.
pub fn run_snapshots(
    path: &Path,
    snaps: &[ParticleSnapshot],
    params: &BatchParams,
) -> Vec<FaceResult> {
    let mut out = Vec::new();
    for s in snaps {
        let pieces = face::pieces(s, params.axis, &params.ends, &params.fragment);
        for (k, piece) in pieces.into_iter().enumerate() {
            let end = params.ends[k];
            match piece {
                Err(e) => {
                    let msg = e.to_string();
                    for &az in &params.azimuths_deg {
                        out.push(FaceResult {
                            timestep: s.timestep,
                            time_s: s.time_s,
                            piece: end,
                            azimuth_deg: az,
                            particles: 0,
                            loose_particles: 0,
                            particle_size_um: None,
                            image: None,
                            view: None,
                            score: Err(Error::Section(msg.clone())),
                        });
                    }
                }
                Ok(piece) => {
                    // Azimuths in parallel; each face's seed depends only on its own place, and
                    // `collect` keeps the order, so the output is independent of threads.
                    let faces: Vec<FaceResult> = params
                        .azimuths_deg
                        .par_iter()
                        .map(|&az| one_face(path, s, &piece, az, params))
                        .collect();
                    out.extend(faces);
                }
            }
        }
    }
    out
}

fn one_face(
    path: &Path,
    s: &ParticleSnapshot,
    piece: &Piece,
    az: f64,
    params: &BatchParams,
) -> FaceResult {
    let vp = ViewParams {
        azimuth_deg: az,
        ..params.view.clone()
    };
    let mut r = FaceResult {
        timestep: s.timestep,
        time_s: s.time_s,
        piece: piece.end,
        azimuth_deg: az,
        particles: piece.fragment.indices.len(),
        loose_particles: piece.fragment.loose,
        particle_size_um: None,
        image: None,
        view: None,
        score: Err(Error::Section(String::new())),
    };
    let view = match face::render_piece(s, piece, &vp) {
        Ok(v) => v,
        Err(e) => {
            r.score = Err(e);
            return r;
        }
    };
    let seed = face_seed(params.seed, path, s.timestep, piece.end, az);
    let img = face::picture(&view.coverage, params.look, params.plate, seed);
    let dynimg = DynamicImage::ImageRgb8(img);
    r.score = section::score(&dynimg, &params.section, Some(vp.um_per_px));
    r.particle_size_um = face::face_particle_size_um(&view);
    if let (Ok(score), Some(d)) = (r.score.as_mut(), r.particle_size_um) {
        // A face smoother than a flat cut through its particles measures the particles.
        let (ra, floor) = (
            score.roughness.ra_c_px * vp.um_per_px,
            face::resolvable_ra_c_um(d),
        );
        if ra < floor {
            score.qc.warnings.push(format!(
                "Ra_c {ra:.1} µm below the {floor:.1} µm a flat cut through {d:.0} µm particles shows"
            ));
        }
    }
    r.image = Some(match dynimg {
        DynamicImage::ImageRgb8(i) => i,
        other => other.to_rgb8(),
    });
    r.view = Some(view);
    r
}
