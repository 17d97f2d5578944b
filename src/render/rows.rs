//! One way from a rendered face to a scores row, used by `cutface render` and by the cut alike:
//! the sample-naming rule, the renderer's columns (`cut_id, timestep, time_s, azimuth_deg,
//! piece, particles, loose_particles, particle_size_um`) and the outcome (the figures, or
//! `<path>: <sample>: <reason>`). `cut_id` is the cut's identity — one experimental unit
//! whatever the number of azimuths and pieces rendered from it (`compare` aggregates by it).

use std::path::Path;

use super::batch::FaceResult;
use crate::scores::{CalibrationSource, ScoreRow, Source, Summary};
use crate::table::fmt_f64;

/// The renderer's columns of a scores row, in order.
pub const FACE_COLUMNS: [&str; 8] = [
    "cut_id",
    "timestep",
    "time_s",
    "azimuth_deg",
    "piece",
    "particles",
    "loose_particles",
    "particle_size_um",
];

/// What the rows of one rendered source share.
#[derive(Debug, Clone, Copy)]
pub struct RowSource<'a> {
    /// The name the samples start from: the manifest's `sample`, the file's name, or the run's.
    pub base: &'a str,
    /// The source file, as given (the `path` column).
    pub path: &'a Path,
    /// Carried manifest or condition columns.
    pub carried: &'a [(String, String)],
    /// Render scale, µm per pixel.
    pub um_per_px: f64,
    /// Several snapshots of the source are rendered (the time step joins the name).
    pub several_snapshots: bool,
}

/// An azimuth in a sample name: `000`-padded when whole, as written otherwise.
pub fn azimuth_name(a: f64) -> String {
    if a.fract() == 0.0 {
        format!("{:03}", a as i64)
    } else {
        format!("{a}")
    }
}

/// The identity of the cut a face shows: `<base>[_t<timestep>]` (the time step only when several
/// snapshots of the source are rendered: each snapshot is a state of its own).
pub fn cut_id(src: &RowSource<'_>, f: &FaceResult) -> String {
    let mut s = src.base.to_string();
    if let (true, Some(t)) = (src.several_snapshots, f.timestep) {
        s.push_str(&format!("_t{t}"));
    }
    s
}

/// The sample name of a face — the one rule: `<cut_id>_<piece>_az<azimuth>` with
/// [`cut_id`] = `<base>[_t<timestep>]`.
pub fn sample_name(src: &RowSource<'_>, f: &FaceResult) -> String {
    let mut s = cut_id(src, f);
    s.push('_');
    s.push_str(f.piece.name());
    s.push_str(&format!("_az{}", azimuth_name(f.azimuth_deg)));
    s
}

/// The scores row of a rendered face (named by [`sample_name`]).
pub fn face_row(src: &RowSource<'_>, f: &FaceResult) -> ScoreRow {
    let name = sample_name(src, f);
    let cells = [
        cut_id(src, f),
        f.timestep.map(|t| t.to_string()).unwrap_or_default(),
        f.time_s.map(fmt_f64).unwrap_or_default(),
        fmt_f64(f.azimuth_deg),
        f.piece.name().to_string(),
        f.particles.to_string(),
        f.loose_particles.to_string(),
        f.particle_size_um.map(fmt_f64).unwrap_or_default(),
    ];
    let extra = FACE_COLUMNS
        .iter()
        .map(|c| c.to_string())
        .zip(cells)
        .collect();
    let outcome = f
        .score
        .as_ref()
        .map(Summary::from)
        .map_err(|e| format!("{}: {name}: {e}", src.path.display()));
    row(src, name, extra, outcome)
}

/// A failed row for a source that gave no face (unreadable file, bad manifest row): the
/// renderer's columns empty, so every table has them.
pub fn failed_row(src: &RowSource<'_>, reason: String) -> ScoreRow {
    let extra = FACE_COLUMNS
        .iter()
        .map(|&c| {
            let v = if c == "cut_id" { src.base } else { "" };
            (c.to_string(), v.to_string())
        })
        .collect();
    row(src, src.base.to_string(), extra, Err(reason))
}

fn row(
    src: &RowSource<'_>,
    sample: String,
    extra: Vec<(String, String)>,
    outcome: Result<Summary, String>,
) -> ScoreRow {
    ScoreRow {
        sample,
        source: Source::Dem,
        path: src.path.display().to_string(),
        manifest: src.carried.to_vec(),
        extra,
        calibration: Some((src.um_per_px, CalibrationSource::Render)),
        outcome,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::error::Error;
    use crate::render::End;

    fn face(timestep: Option<u64>, piece: End, az: f64) -> FaceResult {
        FaceResult {
            timestep,
            time_s: None,
            piece,
            azimuth_deg: az,
            particles: 3,
            loose_particles: 0,
            particle_size_um: None,
            image: None,
            view: None,
            score: Err(Error::Section("no stalk".into())),
        }
    }

    #[test]
    fn one_naming_rule_for_every_rendered_face() {
        let src = RowSource {
            base: "run_a",
            path: Path::new("runs/a/particles.dump"),
            carried: &[],
            um_per_px: 5.0,
            several_snapshots: false,
        };
        assert_eq!(
            sample_name(&src, &face(Some(40), End::Min, 0.0)),
            "run_a_min_az000"
        );
        assert_eq!(
            sample_name(&src, &face(None, End::Max, 22.5)),
            "run_a_max_az22.5"
        );
        let all = RowSource {
            several_snapshots: true,
            ..src
        };
        assert_eq!(
            sample_name(&all, &face(Some(40), End::Min, 90.0)),
            "run_a_t40_min_az090"
        );
        let r = face_row(&src, &face(Some(40), End::Min, 90.0));
        assert_eq!(r.extra[0], ("cut_id".to_string(), "run_a".to_string()));
        assert_eq!(
            r.outcome.unwrap_err(),
            "runs/a/particles.dump: run_a_min_az090: no stalk"
        );
    }
}
