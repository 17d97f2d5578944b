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
    /// Largest decoded image accepted, bytes (default
    /// [`crate::limits::DEFAULT_MAX_DECODE_BYTES`], 2 GiB).
    pub max_decode_bytes: u64,
    /// Memory budget shared by the workers (default none: no waiting). Each worker reserves
    /// the image's estimated scoring memory ([`crate::limits::scoring_bytes`]) before decoding.
    pub budget: Option<std::sync::Arc<crate::limits::Budget>>,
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
            max_decode_bytes: crate::limits::DEFAULT_MAX_DECODE_BYTES,
            budget: None,
            profiles: None,
            keep_profiles: false,
        }
    }
}

/// How folders are walked.
#[derive(Debug, Clone, Default)]
pub struct WalkOptions {
    /// Follow symbolic links that lead out of the folder given (default: such a link becomes a
    /// failed row naming it). Links inside the tree are always followed, and a link loop is
    /// always detected (each folder is walked once).
    pub follow_links: bool,
}

/// Deepest folder nesting walked (deeper is reported, not walked).
pub const MAX_DEPTH: usize = 64;

struct Walk<'a> {
    root: &'a Path,
    root_canon: PathBuf,
    opts: &'a WalkOptions,
    /// Canonical folders already walked: a link back to one of them is a loop (or a second
    /// way to the same files) and is not walked again.
    seen: std::collections::HashSet<PathBuf>,
    out: Vec<Input>,
}

impl Walk<'_> {
    fn failed(&mut self, p: PathBuf, msg: String) {
        let sample = self.sample(&p);
        self.out.push(Input {
            path: p,
            sample,
            error: Some(msg),
        });
    }

    fn sample(&self, p: &Path) -> String {
        let rel = p.strip_prefix(self.root).unwrap_or(p).with_extension("");
        rel.components()
            .map(|c| c.as_os_str().to_string_lossy())
            .collect::<Vec<_>>()
            .join("/")
    }

    fn dir(&mut self, dir: &Path, depth: usize) -> std::io::Result<()> {
        if depth > MAX_DEPTH {
            self.failed(
                dir.to_path_buf(),
                format!("folder nested deeper than {MAX_DEPTH} levels; not walked"),
            );
            return Ok(());
        }
        let mut entries: Vec<_> = std::fs::read_dir(dir)?.collect::<std::io::Result<_>>()?;
        entries.sort_by_key(|e| e.file_name());
        for e in entries {
            let name = e.file_name();
            if name.to_string_lossy().starts_with('.') {
                continue;
            }
            let p = e.path();
            let ft = e.file_type()?;
            let (is_dir, canon) = if ft.is_symlink() {
                let Ok(c) = std::fs::canonicalize(&p) else {
                    if load::is_image_path(&p) {
                        self.failed(p, "broken or looping symbolic link".into());
                    }
                    continue;
                };
                let is_dir = c.is_dir();
                if !is_dir && !load::is_image_path(&p) {
                    continue;
                }
                if !self.opts.follow_links && !c.starts_with(&self.root_canon) {
                    self.failed(
                        p,
                        format!(
                            "symbolic link leads out of the folder (to {}); --follow-links follows it",
                            c.display()
                        ),
                    );
                    continue;
                }
                (is_dir, Some(c))
            } else {
                (ft.is_dir(), None)
            };
            if is_dir {
                let c = match canon {
                    Some(c) => c,
                    None => std::fs::canonicalize(&p)?,
                };
                if self.seen.insert(c) {
                    if let Err(err) = self.dir(&p, depth + 1) {
                        self.failed(p, format!("cannot read folder: {err}"));
                    }
                }
            } else if load::is_image_path(&p) {
                let sample = self.sample(&p);
                self.out.push(Input {
                    path: p,
                    sample,
                    error: None,
                });
            }
        }
        Ok(())
    }
}

/// Collects the inputs: folders are searched recursively for png, jpg/jpeg, tif/tiff and bmp
/// files (hidden files skipped; links as [`WalkOptions`] says, each folder once, so a link loop
/// ends); files are taken as given (whatever their extension); a path that does not exist
/// becomes an input with an error. Sorted by path, duplicates removed.
pub fn collect_inputs(args: &[PathBuf]) -> Vec<Input> {
    collect_inputs_with(args, &WalkOptions::default())
}

/// [`collect_inputs`] with walk options.
pub fn collect_inputs_with(args: &[PathBuf], opts: &WalkOptions) -> Vec<Input> {
    let mut out = Vec::new();
    for a in args {
        if a.is_dir() {
            let root_canon = std::fs::canonicalize(a).unwrap_or_else(|_| a.clone());
            let mut w = Walk {
                root: a,
                root_canon: root_canon.clone(),
                opts,
                seen: std::collections::HashSet::from([root_canon]),
                out: Vec::new(),
            };
            if let Err(e) = w.dir(a, 0) {
                w.out.push(Input {
                    path: a.clone(),
                    sample: a.display().to_string(),
                    error: Some(format!("cannot read folder: {e}")),
                });
            }
            out.extend(w.out);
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

/// FNV-1a, 32 bits: a short, stable fingerprint for file names.
fn fnv32(s: &str) -> u32 {
    s.bytes().fold(0x811c_9dc5u32, |h, b| {
        (h ^ b as u32).wrapping_mul(0x0100_0193)
    })
}

/// Unique overlay (or image) file names for `(sample, path)` pairs: [`overlay_name`], except
/// that names two samples share (compared without case, for case-insensitive file systems;
/// `a/b` and `a__b`, or one sample name found in two folders) get `-` and 8 hex digits of a
/// hash of the input path before `.png`. Deterministic: the same inputs give the same names.
pub fn unique_names(items: &[(String, String)]) -> Vec<String> {
    let plain: Vec<String> = items.iter().map(|(s, _)| overlay_name(s)).collect();
    let mut count = std::collections::HashMap::new();
    for n in &plain {
        *count.entry(n.to_lowercase()).or_insert(0usize) += 1;
    }
    plain
        .iter()
        .zip(items)
        .map(|(n, (s, p))| {
            if count[&n.to_lowercase()] > 1 {
                let stem = n.strip_suffix(".png").unwrap_or(n);
                format!("{stem}-{:08x}.png", fnv32(&format!("{s}\0{p}")))
            } else {
                n.clone()
            }
        })
        .collect()
}

/// The overlay file name of each input (unique, see [`unique_names`]), as [`score_batch`]
/// writes them into [`BatchOptions::overlays`].
pub fn overlay_files(inputs: &[Input], manifest: Option<&Manifest>) -> Vec<String> {
    let items: Vec<(String, String)> = inputs
        .iter()
        .map(|i| (sample_of(i, manifest), i.path.display().to_string()))
        .collect();
    unique_names(&items)
}

/// The sample name of an input: the manifest row's `sample`, else the walk's name.
fn sample_of(input: &Input, manifest: Option<&Manifest>) -> String {
    manifest
        .and_then(|m| m.lookup(&input.path).and_then(|r| m.sample(r)))
        .unwrap_or_else(|| input.sample.clone())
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
    let name = overlay_name(&sample_of(input, manifest));
    score_one_named(input, manifest, params, opts, &name)
}

fn score_one_named(
    input: &Input,
    manifest: Option<&Manifest>,
    params: &Params,
    opts: &BatchOptions,
    overlay_file: &str,
) -> ScoreRow {
    test_panic_hook(&input.path);
    let mrow = manifest.and_then(|m| m.lookup(&input.path));
    let mut row = score_one_failed(input, manifest);
    let result = (|| -> Result<Summary, Error> {
        if let Some(e) = &input.error {
            return Err(Error::image(&input.path, e.clone()));
        }
        if input.path.to_str().is_none() {
            // The table holds text: a lossy name would point at no file.
            return Err(Error::image(
                &input.path,
                "the file name is not valid UTF-8 (shown here with replacement characters); \
                 rename the file",
            ));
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
        let probe = load::probe(&input.path, opts.max_pixels, opts.max_decode_bytes)?;
        // Held until the image and its buffers are gone (end of this closure).
        let _mem = match &opts.budget {
            Some(b) => Some(b.reserve(
                &input.path,
                crate::limits::scoring_bytes(probe.pixels(), probe.decoded_bytes),
            )?),
            None => None,
        };
        let loaded = load::load_with(&input.path, opts.max_pixels, opts.max_decode_bytes)?;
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
            crate::table::write_atomic(&dir.join(overlay_file), &buf.into_inner())?;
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
    let names = overlay_files(inputs, manifest);
    inputs
        .par_iter()
        .zip(names.par_iter())
        .with_max_len(1)
        .map(|(i, name)| {
            // A bug on one input (a panic in a decoder or a stage) becomes that input's failed
            // row; the batch and its table survive.
            let r = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
                score_one_named(i, manifest, params, opts, name)
            }))
            .unwrap_or_else(|panic| {
                let mut row = score_one_failed(i, manifest);
                row.outcome = Err(format!(
                    "{}: internal error (a bug, please report it): {}",
                    i.path.display(),
                    panic_text(&panic)
                ));
                row
            });
            tick();
            r
        })
        .collect()
}

/// The environment variable of the panic-isolation test hook (see [`test_panic_hook`]).
pub const TEST_PANIC_ENV: &str = "CUTFACE_TEST_PANIC_ON";

/// Test hook: processing an input whose path contains the (non-empty) value of the
/// environment variable [`TEST_PANIC_ENV`] panics, as a bug in a decoder or a stage would.
/// It lets the tests show, on the real binary, that such a panic becomes that input's failed
/// row and the rest of the batch is written (docs/reliability.md). Unset, it does nothing.
pub fn test_panic_hook(path: &std::path::Path) {
    if let Some(v) = std::env::var_os(TEST_PANIC_ENV) {
        let v = v.to_string_lossy();
        if !v.is_empty() && path.to_string_lossy().contains(v.as_ref()) {
            panic!(
                "test hook {TEST_PANIC_ENV}: a panic while processing {}",
                path.display()
            );
        }
    }
}

/// The text of a caught panic.
pub fn panic_text(p: &Box<dyn std::any::Any + Send>) -> String {
    p.downcast_ref::<&str>()
        .map(|s| s.to_string())
        .or_else(|| p.downcast_ref::<String>().cloned())
        .unwrap_or_else(|| "panic".into())
}

/// A failed row for `input` (no figures), carrying its manifest columns.
fn score_one_failed(input: &Input, manifest: Option<&Manifest>) -> ScoreRow {
    let mrow = manifest.and_then(|m| m.lookup(&input.path));
    ScoreRow {
        sample: sample_of(input, manifest),
        source: Source::Image,
        path: input.path.display().to_string(),
        manifest: match (manifest, mrow) {
            (Some(m), Some(r)) => m.carried(r),
            _ => Vec::new(),
        },
        extra: Vec::new(),
        calibration: None,
        outcome: Err(String::new()),
    }
}
