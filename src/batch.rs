//! Scoring many photos: collecting inputs from files and folders, matching them to a manifest,
//! scoring in parallel with a bounded memory footprint, writing overlays.
//!
//! Each worker loads one image, scores it, draws its overlay if asked, and keeps only the
//! figures ([`Summary`]) — so peak memory depends on the thread count and image size, not on
//! the number of images.

use crate::error::Error;
use crate::manifest::{normalise, Manifest};
use crate::scores::{CalibrationSource, ScoreRow, Source, Summary};
use crate::section::{self, load, CropMode, Params};
use rayon::prelude::*;
use std::path::{Path, PathBuf};

/// One input file.
#[derive(Debug, Clone)]
pub struct Input {
    /// The file.
    pub path: PathBuf,
    /// The sample name: the path below the folder it was found in, without extension (or the
    /// file stem for a file given directly).
    pub sample: String,
    /// A problem found while collecting (e.g. the path does not exist).
    pub error: Option<String>,
}

/// Options of a batch.
#[derive(Debug, Clone)]
pub struct BatchOptions {
    /// Calibration for every image (`--um-per-px`), below a manifest row's own `um_per_px`.
    pub um_per_px: Option<f64>,
    /// Largest image accepted, pixels.
    pub max_pixels: u64,
    /// Folder for overlays.
    pub overlays: Option<PathBuf>,
    /// Folder for profile CSVs (one per section, [`crate::scores::profile_table`]).
    pub profiles: Option<PathBuf>,
    /// Keep each section's profile in its row (for `--json-profiles`).
    pub keep_profiles: bool,
}

impl Default for BatchOptions {
    fn default() -> Self {
        BatchOptions {
            um_per_px: None,
            max_pixels: load::DEFAULT_MAX_PIXELS,
            overlays: None,
            profiles: None,
            keep_profiles: false,
        }
    }
}

fn walk(dir: &Path, root: &Path, out: &mut Vec<Input>) -> std::io::Result<()> {
    let mut entries: Vec<_> = std::fs::read_dir(dir)?.collect::<std::io::Result<_>>()?;
    entries.sort_by_key(|e| e.file_name());
    for e in entries {
        let name = e.file_name();
        if name.to_string_lossy().starts_with('.') {
            continue;
        }
        let p = e.path();
        if p.is_dir() {
            walk(&p, root, out)?;
        } else if load::is_image_path(&p) {
            let rel = p.strip_prefix(root).unwrap_or(&p).with_extension("");
            let sample = rel
                .components()
                .map(|c| c.as_os_str().to_string_lossy())
                .collect::<Vec<_>>()
                .join("/");
            out.push(Input {
                path: p,
                sample,
                error: None,
            });
        }
    }
    Ok(())
}

/// Collects the inputs: folders are searched recursively for png, jpg/jpeg, tif/tiff and bmp
/// files (hidden files skipped); files are taken as given (whatever their extension); a path
/// that does not exist becomes an input with an error. Sorted by path, duplicates removed.
pub fn collect_inputs(args: &[PathBuf]) -> Vec<Input> {
    let mut out = Vec::new();
    for a in args {
        if a.is_dir() {
            if let Err(e) = walk(a, a, &mut out) {
                out.push(Input {
                    path: a.clone(),
                    sample: a.display().to_string(),
                    error: Some(format!("cannot read folder: {e}")),
                });
            }
        } else {
            let sample = a
                .file_stem()
                .map(|s| s.to_string_lossy().into_owned())
                .unwrap_or_default();
            let error = (!a.exists()).then(|| "no such file or directory".to_string());
            out.push(Input {
                path: a.clone(),
                sample,
                error,
            });
        }
    }
    out.sort_by(|a, b| a.path.cmp(&b.path));
    let mut seen = std::collections::HashSet::new();
    out.retain(|i| seen.insert(normalise(&i.path)));
    out
}

/// Overlay file name for a sample (path separators become `__`).
pub fn overlay_name(sample: &str) -> String {
    format!("{}.png", sample.replace(['/', '\\'], "__"))
}

/// Profile file name for a sample (path separators become `__`).
pub fn profile_name(sample: &str) -> String {
    format!("{}.csv", sample.replace(['/', '\\'], "__"))
}

/// Scores one input (never panics on bad input: every failure is a failed row).
pub fn score_one(
    input: &Input,
    manifest: Option<&Manifest>,
    params: &Params,
    opts: &BatchOptions,
) -> ScoreRow {
    let mrow = manifest.and_then(|m| m.lookup(&input.path));
    let mut row = ScoreRow {
        sample: mrow
            .and_then(|r| manifest.unwrap().sample(r))
            .unwrap_or_else(|| input.sample.clone()),
        source: Source::Image,
        path: input.path.display().to_string(),
        manifest: match (manifest, mrow) {
            (Some(m), Some(r)) => m.carried(r),
            _ => Vec::new(),
        },
        extra: Vec::new(),
        calibration: None,
        outcome: Err(String::new()),
    };
    let result = (|| -> Result<Summary, Error> {
        if let Some(e) = &input.error {
            return Err(Error::image(&input.path, e.clone()));
        }
        let mut p = params.clone();
        let mut cal = opts.um_per_px.map(|u| (u, CalibrationSource::Flag));
        if let (Some(m), Some(r)) = (manifest, mrow) {
            if let Some(b) = m.crop(r)? {
                p.crop = CropMode::Fixed(b);
            }
            if let Some(u) = m.number(r, "um_per_px")? {
                if u.is_nan() || u <= 0.0 {
                    return Err(Error::column(
                        m.table.path.as_deref(),
                        "um_per_px",
                        format!("line {}: must be positive", r + 2),
                    ));
                }
                cal = Some((u, CalibrationSource::Manifest));
            }
        }
        let loaded = load::load(&input.path, opts.max_pixels)?;
        if cal.is_none() {
            cal = loaded.tiff_um_per_px.map(|u| (u, CalibrationSource::Tiff));
        }
        row.calibration = cal;
        let scored = section::score(&loaded.image, &p, cal.map(|c| c.0)).map_err(|e| match e {
            Error::Section(m) => Error::image(&input.path, m),
            other => other,
        });
        if let Some(dir) = &opts.overlays {
            let img = match &scored {
                Ok(s) => section::overlay::draw_named(&loaded.image, s, &row.sample),
                Err(e) => {
                    let mut img = loaded.image.to_rgb8();
                    section::overlay::caption(
                        &mut img,
                        &format!(
                            "FAILED: {}",
                            e.to_string().rsplit(": ").next().unwrap_or("")
                        ),
                    );
                    img
                }
            };
            let mut buf = std::io::Cursor::new(Vec::new());
            image::DynamicImage::ImageRgb8(img)
                .write_to(&mut buf, image::ImageFormat::Png)
                .map_err(|e| Error::image(dir, e.to_string()))?;
            crate::table::write_atomic(&dir.join(overlay_name(&row.sample)), &buf.into_inner())?;
        }
        let scored = scored?;
        if let Some(dir) = &opts.profiles {
            let t = crate::scores::profile_table(&scored.profile, scored.height);
            t.write_csv(&dir.join(profile_name(&row.sample)))?;
        }
        let mut sum = Summary::from(&scored);
        if opts.keep_profiles {
            sum.profile = Some(scored.profile.clone());
        }
        Ok(sum)
    })();
    row.outcome = result.map_err(|e| e.to_string());
    row
}

/// Scores every input in parallel (on the current rayon pool), calling `tick` after each; rows
/// come back in input order.
pub fn score_batch(
    inputs: &[Input],
    manifest: Option<&Manifest>,
    params: &Params,
    opts: &BatchOptions,
    tick: &(dyn Fn() + Sync),
) -> Vec<ScoreRow> {
    inputs
        .par_iter()
        .with_max_len(1)
        .map(|i| {
            let r = score_one(i, manifest, params, opts);
            tick();
            r
        })
        .collect()
}
