//! One way from a rendered face to a scores row, used by `cutface render` and by the cut alike:
//! the sample-naming rule, the renderer's columns (`timestep, time_s, azimuth_deg, piece,
//! particles, loose_particles`) and the outcome (the figures, or `<path>: <sample>: <reason>`).

use std::path::Path;

use super::batch::FaceResult;
use crate::scores::{CalibrationSource, ScoreRow, Source, Summary};
use crate::table::fmt_f64;

/// The renderer's columns of a scores row, in order.
pub const FACE_COLUMNS: [&str; 6] = [
    "timestep",
    "time_s",
    "azimuth_deg",
    "piece",
    "particles",
    "loose_particles",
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

/// The sample name of a face — the one rule: `<base>[_t<timestep>]_<piece>_az<azimuth>`, the
/// time step only when several snapshots of the source are rendered.
pub fn sample_name(src: &RowSource<'_>, f: &FaceResult) -> String {
    let mut s = src.base.to_string();
    if let (true, Some(t)) = (src.several_snapshots, f.timestep) {
        s.push_str(&format!("_t{t}"));
    }
    s.push('_');
    s.push_str(f.piece.name());
    s.push_str(&format!("_az{}", azimuth_name(f.azimuth_deg)));
    s
}

/// The scores row of a rendered face (named by [`sample_name`]).
pub fn face_row(src: &RowSource<'_>, f: &FaceResult) -> ScoreRow {
    let name = sample_name(src, f);
    let extra = vec![
        (
            FACE_COLUMNS[0].to_string(),
            f.timestep.map(|t| t.to_string()).unwrap_or_default(),
        ),
        (
            FACE_COLUMNS[1].to_string(),
            f.time_s.map(fmt_f64).unwrap_or_default(),
        ),
        (FACE_COLUMNS[2].to_string(), fmt_f64(f.azimuth_deg)),
        (FACE_COLUMNS[3].to_string(), f.piece.name().to_string()),
        (FACE_COLUMNS[4].to_string(), f.particles.to_string()),
        (FACE_COLUMNS[5].to_string(), f.loose_particles.to_string()),
    ];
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
        .map(|c| (c.to_string(), String::new()))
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
        assert_eq!(
            r.outcome.unwrap_err(),
            "runs/a/particles.dump: run_a_min_az090: no stalk"
        );
    }
}
