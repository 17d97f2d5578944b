//! The scores table (design.md, "Tables"): one row per section, photo or rendered face, with
//! fixed snake_case column names that carry their unit.
//!
//! Column order: `sample, source, path`, the carried manifest columns, any extra columns of the
//! producer (e.g. the renderer's `timestep, azimuth_deg, particles, loose_particles, piece`), then
//! the figures ([`FIGURE_COLUMNS`]), then `qc, status, error`. µm columns are empty without a
//! calibration; failed rows have only `status = failed` and a one-line `error` (a row failed by
//! a quality check also keeps its `qc` and `qc_contrast`).

use crate::profile::Profile;
use crate::roughness::Roughness;
use crate::section::{Channel, CropBox, Defects, Polarity, Qc, SectionScore};
use crate::table::{fmt_f64, fmt_opt, Table};

/// Columns of a profile export ([`profile_table`]).
pub const PROFILE_COLUMNS: [&str; 9] = [
    "column",
    "x_px",
    "x_um",
    "height_px",
    "height_um",
    "valid",
    "mean_px",
    "mean_um",
    "row_px",
];

/// One section's extracted profile as a table (one row per crop column): `column` (image
/// column), `x_px`/`x_um` (distance from the first column), `height_px`/`height_um` (the face
/// height measured upward from the image's bottom edge; empty for an invalid column), `valid`,
/// `mean_px`/`mean_um` (the mean line *a* of the valid heights, the study's Eq. 8 reference),
/// `row_px` (the edge's image row, `image_height − height`). µm columns are empty without a
/// calibration.
pub fn profile_table(p: &Profile, image_height: u32) -> Table {
    let mut t = Table::new(PROFILE_COLUMNS);
    let pts: Vec<f64> = p.valid_points().map(|(_, h)| h).collect();
    let mean = (!pts.is_empty()).then(|| pts.iter().sum::<f64>() / pts.len() as f64);
    let um = |v: f64| p.um_per_px.map(|u| fmt_f64(v * u)).unwrap_or_default();
    for (i, (h, ok)) in p.heights_px.iter().zip(&p.valid).enumerate() {
        t.rows.push(vec![
            (p.x0 + i).to_string(),
            i.to_string(),
            um(i as f64),
            if *ok { fmt_f64(*h) } else { String::new() },
            if *ok { um(*h) } else { String::new() },
            ok.to_string(),
            fmt_opt(mean),
            mean.map(um).unwrap_or_default(),
            if *ok {
                fmt_f64(image_height as f64 - h)
            } else {
                String::new()
            },
        ]);
    }
    t
}

/// The profile as a JSON object of arrays (`column`, `height_px`, `valid`, plus `mean_px` and
/// `um_per_px`), for `--json-profiles`.
pub fn profile_json(p: &Profile) -> serde_json::Value {
    let pts: Vec<f64> = p.valid_points().map(|(_, h)| h).collect();
    let mean = (!pts.is_empty()).then(|| pts.iter().sum::<f64>() / pts.len() as f64);
    serde_json::json!({
        "column": (0..p.len()).map(|i| p.x0 + i).collect::<Vec<_>>(),
        "height_px": p.heights_px.iter().zip(&p.valid)
            .map(|(h, v)| if *v { serde_json::json!(h) } else { serde_json::Value::Null })
            .collect::<Vec<_>>(),
        "valid": p.valid,
        "mean_px": mean,
        "um_per_px": p.um_per_px,
    })
}

/// Where a row comes from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Source {
    /// A photographed section.
    Image,
    /// A rendered DEM face.
    Dem,
}

impl Source {
    /// The table value.
    pub fn name(self) -> &'static str {
        match self {
            Source::Image => "image",
            Source::Dem => "dem",
        }
    }
}

/// Where the calibration of a row came from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CalibrationSource {
    /// The `--um-per-px` flag.
    Flag,
    /// The manifest's `um_per_px` column.
    Manifest,
    /// The TIFF resolution tags.
    Tiff,
    /// Given by the producer (e.g. the renderer's pixel size).
    Render,
}

impl CalibrationSource {
    /// The table value.
    pub fn name(self) -> &'static str {
        match self {
            CalibrationSource::Flag => "flag",
            CalibrationSource::Manifest => "manifest",
            CalibrationSource::Tiff => "tiff",
            CalibrationSource::Render => "render",
        }
    }
}

/// The figures of a scored section, without the bulky mask and profile (so a batch of any size
/// keeps only these in memory).
#[derive(Debug, Clone)]
pub struct Summary {
    /// Image width, px.
    pub width: u32,
    /// Image height, px.
    pub height: u32,
    /// The crop used.
    pub crop: CropBox,
    /// Roughness figures, px.
    pub roughness: Roughness,
    /// Failure modes.
    pub defects: Defects,
    /// Columns in the crop without foreground.
    pub invalid_columns: usize,
    /// Channel segmented on.
    pub channel: Channel,
    /// Threshold level.
    pub level: u8,
    /// Polarity used.
    pub polarity: Polarity,
    /// Quality checks.
    pub qc: Qc,
    /// The extracted profile, kept only when asked for (`--json-profiles`).
    pub profile: Option<Profile>,
}

impl From<&SectionScore> for Summary {
    fn from(s: &SectionScore) -> Self {
        Summary {
            width: s.width,
            height: s.height,
            crop: s.crop,
            roughness: s.roughness.clone(),
            defects: s.defects,
            invalid_columns: s.profile.len() - s.profile.valid_count(),
            channel: s.channel,
            level: s.level,
            polarity: s.polarity,
            qc: s.qc.clone(),
            profile: None,
        }
    }
}

/// One row of the scores table before formatting.
#[derive(Debug, Clone)]
pub struct ScoreRow {
    /// Sample name.
    pub sample: String,
    /// Photo or DEM.
    pub source: Source,
    /// The input path as given.
    pub path: String,
    /// Carried manifest columns (name, value).
    pub manifest: Vec<(String, String)>,
    /// Producer-specific columns (name, value).
    pub extra: Vec<(String, String)>,
    /// Calibration and its source.
    pub calibration: Option<(f64, CalibrationSource)>,
    /// The figures, or the one-line reason the section failed.
    pub outcome: Result<Summary, String>,
}

/// The figure columns, in order (between the carried/extra columns and `status, error`).
pub const FIGURE_COLUMNS: [&str; 42] = [
    "ra_c_px",
    "ra_c_um",
    "ra_um",
    "rq_um",
    "rz_um",
    "rt_um",
    "rsk",
    "rku",
    "tilt_deg",
    "valid_columns",
    "crop_x0",
    "crop_y0",
    "crop_x1",
    "crop_y1",
    "h1_tip_breakage",
    "h2_incomplete",
    "h3_oblique",
    "ra_c_mean_px",
    "ra_c_line_px",
    "ra_c_line_um",
    "ra_px",
    "rq_px",
    "rz_px",
    "rt_px",
    "rp_px",
    "rv_px",
    "rp_um",
    "rv_um",
    "rsm_px",
    "rsm_um",
    "rdq",
    "invalid_columns",
    "um_per_px",
    "calibration",
    "h1_drop_um",
    "h2_excursion_um",
    "channel",
    "threshold_level",
    "polarity",
    "width_px",
    "height_px",
    "qc_contrast",
];

/// Columns a manifest cannot carry through under their own name (they are inputs of scoring or
/// outputs of it); a carried column with one of these names, or a figure column's name, is
/// renamed `manifest_<name>`.
pub const RESERVED: [&str; 6] = ["sample", "source", "path", "qc", "status", "error"];

fn is_reserved(name: &str) -> bool {
    RESERVED.contains(&name) || FIGURE_COLUMNS.contains(&name)
}

/// The name a carried column gets in the table.
pub fn carried_name(name: &str) -> String {
    if is_reserved(name) {
        format!("manifest_{name}")
    } else {
        name.to_string()
    }
}

fn figures(s: &Summary, cal: Option<f64>) -> Vec<String> {
    let r = &s.roughness;
    let um = |v: f64| cal.map(|u| fmt_f64(v * u)).unwrap_or_default();
    let umo = |v: Option<f64>| match (v, cal) {
        (Some(v), Some(u)) => fmt_f64(v * u),
        _ => String::new(),
    };
    let b = |v: Option<bool>| v.map(|b| b.to_string()).unwrap_or_default();
    vec![
        fmt_f64(r.ra_c_px),
        um(r.ra_c_px),
        um(r.ra_px),
        um(r.rq_px),
        um(r.rz_px),
        um(r.rt_px),
        fmt_opt(r.rsk),
        fmt_opt(r.rku),
        fmt_f64(r.tilt_deg),
        r.valid_columns.to_string(),
        s.crop.x0.to_string(),
        s.crop.y0.to_string(),
        s.crop.x1.to_string(),
        s.crop.y1.to_string(),
        b(s.defects.h1_tip_breakage),
        b(s.defects.h2_incomplete),
        s.defects.h3_oblique.to_string(),
        fmt_f64(r.ra_c_mean_px),
        fmt_f64(r.ra_c_line_px),
        um(r.ra_c_line_px),
        fmt_f64(r.ra_px),
        fmt_f64(r.rq_px),
        fmt_f64(r.rz_px),
        fmt_f64(r.rt_px),
        fmt_f64(r.rp_px),
        fmt_f64(r.rv_px),
        um(r.rp_px),
        um(r.rv_px),
        fmt_opt(r.rsm_px),
        umo(r.rsm_px),
        fmt_opt(r.rdq),
        s.invalid_columns.to_string(),
        String::new(), // um_per_px, filled by the caller
        String::new(), // calibration, filled by the caller
        umo(s.defects.h1_drop_px),
        umo(s.defects.h2_excursion_px),
        s.channel.name().to_string(),
        s.level.to_string(),
        s.polarity.name().to_string(),
        s.width.to_string(),
        s.height.to_string(),
        fmt_opt(s.qc.contrast_de),
    ]
}

impl ScoreRow {
    /// Why the row is failed: the scoring error, or the quality check the section failed
    /// badly; `None` for an ok row.
    pub fn failure(&self) -> Option<String> {
        match &self.outcome {
            Err(e) => Some(e.clone()),
            Ok(s) => {
                s.qc.failure
                    .as_ref()
                    .map(|f| format!("{}: qc failed: {f}", self.path))
            }
        }
    }
}

/// Builds the scores table from rows (in the given order).
pub fn scores_table(rows: &[ScoreRow]) -> Table {
    let mut carried: Vec<String> = Vec::new();
    let mut extra: Vec<String> = Vec::new();
    for r in rows {
        for (k, _) in &r.manifest {
            let k = carried_name(k);
            if !carried.contains(&k) {
                carried.push(k);
            }
        }
        for (k, _) in &r.extra {
            if !extra.contains(k) && !carried.contains(k) {
                extra.push(k.clone());
            }
        }
    }
    let mut cols: Vec<String> = vec!["sample".into(), "source".into(), "path".into()];
    cols.extend(carried.iter().cloned());
    cols.extend(extra.iter().cloned());
    let fig0 = cols.len();
    cols.extend(FIGURE_COLUMNS.iter().map(|s| s.to_string()));
    cols.push("qc".into());
    cols.push("status".into());
    cols.push("error".into());
    let mut t = Table::new(cols);
    let idx_um = fig0
        + FIGURE_COLUMNS
            .iter()
            .position(|c| *c == "um_per_px")
            .unwrap();
    let idx_cal = fig0
        + FIGURE_COLUMNS
            .iter()
            .position(|c| *c == "calibration")
            .unwrap();
    for r in rows {
        let mut row = vec![String::new(); t.columns.len()];
        row[0] = r.sample.clone();
        row[1] = r.source.name().to_string();
        row[2] = r.path.clone();
        for (k, v) in &r.manifest {
            let i = t.col(&carried_name(k)).expect("carried column");
            row[i] = v.clone();
        }
        for (k, v) in &r.extra {
            let i = t.col(k).expect("extra column");
            row[i] = v.clone();
        }
        let n = t.columns.len();
        let idx_con = fig0 + FIGURE_COLUMNS.len() - 1;
        match &r.outcome {
            Ok(s) if s.qc.failure.is_some() => {
                row[idx_con] = fmt_opt(s.qc.contrast_de);
                row[n - 3] = s.qc.label();
                row[n - 2] = "failed".into();
                row[n - 1] = format!("qc failed: {}", s.qc.failure.as_deref().unwrap_or(""))
                    .replace(['\n', '\r'], " ");
            }
            Ok(s) => {
                for (j, v) in figures(s, r.calibration.map(|c| c.0))
                    .into_iter()
                    .enumerate()
                {
                    row[fig0 + j] = v;
                }
                row[n - 3] = s.qc.label();
                row[n - 2] = "ok".into();
            }
            Err(e) => {
                row[n - 2] = "failed".into();
                row[n - 1] = e.replace(['\n', '\r'], " ");
            }
        }
        if let Some((u, src)) = r.calibration {
            row[idx_um] = fmt_f64(u);
            row[idx_cal] = src.name().to_string();
        } else {
            row[idx_cal] = "none".into();
        }
        t.rows.push(row);
    }
    t
}
