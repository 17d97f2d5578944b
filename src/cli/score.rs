//! `cutface score`: score photos (files or folders) into the scores table.

use anyhow::Context;
use clap::Args;
use cutface::batch::{self, BatchOptions};
use cutface::manifest::Manifest;
use cutface::roughness::Detrend;
use cutface::scores::scores_table;
use cutface::section::{Channel, CropMode, Level, Params, Polarity};
use std::io::IsTerminal;
use std::path::PathBuf;
use std::process::ExitCode;

/// The flags that set the section pipeline's parameters; shared by every command that scores
/// sections (`score`, `render`, `simulate`), so photos and rendered faces use the same values.
#[derive(Args, Debug, Clone)]
pub struct SectionArgs {
    /// Crop: `auto` (find the cut face) or an explicit box `x0,y0,x1,y1` in pixels (half-open).
    /// A manifest row's crop_x0..crop_y1 columns override it for that row.
    #[arg(long, default_value = "auto")]
    pub crop: String,
    /// Inset of the automatic crop from the stalk's side edges, fraction of its visible width.
    #[arg(long, default_value_t = 0.12)]
    pub inset_frac: f64,
    /// Gaussian filter σ, pixels (kernel radius ⌈3σ⌉; 0 disables).
    #[arg(long, default_value_t = 5.0)]
    pub sigma: f64,
    /// Channel: delta-e (default), gray, hsv-h, hsv-s, hsv-v, lab-l, lab-a, lab-b.
    #[arg(long, default_value = "delta-e")]
    pub channel: String,
    /// Fixed threshold level on the channel's 8-bit scale (default: Otsu).
    #[arg(long)]
    pub threshold: Option<u8>,
    /// Stalk polarity in the channel: auto, bright, dark.
    #[arg(long, default_value = "auto")]
    pub polarity: String,
    /// Radius of the opening/closing disk, pixels (0 disables).
    #[arg(long, default_value_t = 3)]
    pub morph_radius: u8,
    /// Do not fill holes in the stalk mask.
    #[arg(long)]
    pub no_fill_holes: bool,
    /// Reference line of the primary ra_c: none (the study's mean height) or line (tilt removed).
    #[arg(long, default_value = "none")]
    pub detrend: String,
    /// Edge per column: subpixel (the topmost stalk pixel refined to the half-way crossing of the
    /// column's plate and tissue colours) or pixel (the study's integer topmost pixel).
    #[arg(long, default_value = "subpixel")]
    pub edge: String,
    /// ISO 16610-21 Gaussian profile filter cut-off λc for the ISO set, µm (needs a calibration).
    #[arg(long)]
    pub lambda_c_um: Option<f64>,
    /// H3: face tilt above which a cut is oblique, degrees.
    #[arg(long, default_value_t = 5.0)]
    pub h3_tilt_deg: f64,
    /// H2: height of an uncut strand above the face, µm.
    #[arg(long, default_value_t = 150.0)]
    pub h2_height_um: f64,
    /// H2: widest excursion still called a strand, µm.
    #[arg(long, default_value_t = 600.0)]
    pub h2_max_width_um: f64,
    /// H1: drop below the face line at a corner, µm.
    #[arg(long, default_value_t = 400.0)]
    pub h1_drop_um: f64,
    /// Flat-field correction fitted to the plate pixels: on (applied when the fitted
    /// illumination varies by more than 4 % over the frame) or off (the study's pipeline).
    #[arg(long, default_value = "on")]
    pub flat_field: String,
    /// Width of the column bands with their own Otsu level, pixels (0: one global level).
    #[arg(long, default_value_t = 256)]
    pub threshold_bands: u32,
    /// Hysteresis: extend each column's edge upward through pixels at least this fraction of
    /// the way from the plate to the threshold (1 disables).
    #[arg(long, default_value_t = 0.5)]
    pub hysteresis: f64,
    /// QC: face contrast (ΔE76) below which a row warns.
    #[arg(long, default_value_t = 6.0)]
    pub qc_warn_contrast: f64,
    /// QC: face contrast (ΔE76) below which a row fails.
    #[arg(long, default_value_t = 2.0)]
    pub qc_fail_contrast: f64,
}

impl SectionArgs {
    /// Validates the flags (no I/O) into pipeline parameters.
    pub fn to_params(&self) -> anyhow::Result<Params> {
        let mut p = Params {
            crop: CropMode::parse(&self.crop)?,
            ..Default::default()
        };
        p.crop_params.inset_frac = self.inset_frac;
        p.blur.sigma_px = self.sigma;
        p.channel = Channel::parse(&self.channel)?;
        p.segment.level = self.threshold.map(Level::Fixed).unwrap_or(Level::Otsu);
        p.segment.polarity = Polarity::parse(&self.polarity)?;
        p.morph.radius_px = self.morph_radius;
        p.morph.fill_holes = !self.no_fill_holes;
        p.roughness.detrend = match self.detrend.as_str() {
            "none" => Detrend::None,
            "line" => Detrend::Line,
            other => anyhow::bail!("--detrend: `{other}` is not one of none, line"),
        };
        p.edge = cutface::section::Edge::parse(&self.edge)?;
        p.lambda_c_um = self.lambda_c_um;
        p.defects.h3_tilt_deg = self.h3_tilt_deg;
        p.defects.h2_height_um = self.h2_height_um;
        p.defects.h2_max_width_um = self.h2_max_width_um;
        p.defects.h1_drop_um = self.h1_drop_um;
        p.flat_field.enabled = match self.flat_field.as_str() {
            "on" => true,
            "off" => false,
            other => anyhow::bail!("--flat-field: `{other}` is not one of on, off"),
        };
        p.segment.band_px = self.threshold_bands;
        p.segment.hysteresis = self.hysteresis;
        p.qc.warn_contrast_de = self.qc_warn_contrast;
        p.qc.fail_contrast_de = self.qc_fail_contrast;
        p.validate()?;
        Ok(p)
    }
}

#[derive(Args, Debug)]
pub struct ScoreArgs {
    /// Image files and folders (searched recursively for png, jpg/jpeg, tif/tiff, bmp). With
    /// none, the manifest's paths are scored.
    inputs: Vec<PathBuf>,
    /// Manifest CSV: `path` (relative to the manifest's folder) plus condition columns, carried
    /// into the scores table. Repeatable: several manifests (e.g. two synth folders) are read
    /// as one, the union of their columns.
    #[arg(long)]
    manifest: Vec<PathBuf>,
    /// Write the scores table as CSV here (default: print it to stdout).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Also write the scores table as JSON here.
    #[arg(long)]
    json: Option<PathBuf>,
    /// Also write a self-contained HTML report (statistics, failure rates, the gallery of
    /// overlays when --overlays is given) here, after the other outputs.
    #[arg(long, value_name = "FILE")]
    report: Option<PathBuf>,
    /// Write an overlay PNG per image (crop box and extracted profile) into this folder.
    #[arg(long)]
    overlays: Option<PathBuf>,
    /// Write each section's extracted profile as CSV into this folder (column, x and height in
    /// px and µm, valid flag, mean line).
    #[arg(long)]
    profiles: Option<PathBuf>,
    /// Carry each section's profile in the JSON output (`profile`: column, height_px, valid,
    /// mean_px); needs --json.
    #[arg(long)]
    json_profiles: bool,
    /// Calibration for every image, µm per pixel (a manifest row's um_per_px overrides it; TIFF
    /// resolution tags are used when neither is given).
    #[arg(long)]
    um_per_px: Option<f64>,
    /// Worker threads (default: all cores).
    #[arg(long)]
    threads: Option<usize>,
    /// Largest image accepted, pixels.
    #[arg(long, default_value_t = 200_000_000)]
    max_pixels: u64,
    /// Largest decoded image accepted, bytes (checked from the header before decoding).
    #[arg(long, default_value_t = cutface::limits::DEFAULT_MAX_DECODE_BYTES)]
    max_decode_bytes: u64,
    /// Memory the workers may hold for images at once, MB; fewer images are scored at a time
    /// when they are large (default: CUTFACE_MEMORY_BUDGET bytes, else 60 % of the memory
    /// available).
    #[arg(long)]
    memory_budget_mb: Option<u64>,
    /// Exit with status 0 even when some images failed.
    #[arg(long)]
    allow_failures: bool,
    /// No progress bar and no summary on stderr.
    #[arg(long)]
    quiet: bool,
    /// Follow symbolic links that lead out of a folder given (links inside it are followed;
    /// link loops are always detected).
    #[arg(long)]
    follow_links: bool,
    #[command(flatten)]
    section: SectionArgs,
}

/// A rayon pool with `threads` workers (all cores by default).
pub fn pool(threads: Option<usize>) -> anyhow::Result<rayon::ThreadPool> {
    if threads == Some(0) {
        anyhow::bail!("--threads must be at least 1");
    }
    let mut b = rayon::ThreadPoolBuilder::new();
    if let Some(n) = threads {
        b = b.num_threads(n);
    }
    Ok(b.build()?)
}

/// A progress bar on stderr when stdout is a terminal and not quiet; hidden otherwise.
pub fn progress(len: usize, quiet: bool, what: &str) -> indicatif::ProgressBar {
    if quiet || !std::io::stdout().is_terminal() {
        return indicatif::ProgressBar::hidden();
    }
    let pb = indicatif::ProgressBar::new(len as u64);
    pb.set_style(
        indicatif::ProgressStyle::with_template(&format!(
            "{{bar:40}} {{pos}}/{{len}} {what} ({{per_sec}}, ETA {{eta}})"
        ))
        .expect("template"),
    );
    pb
}

pub fn run(a: ScoreArgs) -> anyhow::Result<ExitCode> {
    // Phase 1: validate the arguments without touching files.
    let params = a.section.to_params()?;
    if let Some(u) = a.um_per_px {
        if !(u.is_finite() && u > 0.0) {
            anyhow::bail!("--um-per-px must be a positive number, got {u}");
        }
    }
    if a.json_profiles && a.json.is_none() {
        anyhow::bail!("--json-profiles needs --json FILE");
    }
    if a.inputs.is_empty() && a.manifest.is_empty() {
        anyhow::bail!("nothing to score: give image files or folders, or --manifest");
    }
    let pool = pool(a.threads)?;

    // Phase 2: resolve files.
    let manifest = if a.manifest.is_empty() {
        None
    } else {
        let parts = a
            .manifest
            .iter()
            .map(|p| Manifest::read(p))
            .collect::<cutface::Result<Vec<_>>>()?;
        Some(Manifest::merge(parts)?)
    };
    let walk = batch::WalkOptions {
        follow_links: a.follow_links,
    };
    let inputs = if a.inputs.is_empty() {
        batch::collect_inputs_with(&manifest.as_ref().unwrap().paths(), &walk)
    } else {
        batch::collect_inputs_with(&a.inputs, &walk)
    };
    if inputs.is_empty() {
        anyhow::bail!("no images found (png, jpg/jpeg, tif/tiff, bmp) in the given inputs");
    }
    // Nothing the command reads may be replaced by what it writes.
    super::util::protect(a.inputs.iter().map(PathBuf::as_path));
    super::util::protect(a.manifest.iter().map(PathBuf::as_path));
    super::util::protect(inputs.iter().map(|i| i.path.as_path()));
    if let Some(r) = &a.report {
        super::report::check_html(r, "--report")?;
    }
    super::util::check_outputs(&[
        ("--out", a.out.as_deref()),
        ("--json", a.json.as_deref()),
        ("--report", a.report.as_deref()),
    ])?;
    if let Some(dir) = &a.overlays {
        cutface::safe_out::check_dir(dir, "--overlays")?;
        // Every overlay checked before the first image is scored: a refusal costs nothing.
        for n in batch::overlay_files(&inputs, manifest.as_ref()) {
            cutface::safe_out::check(&dir.join(n))?;
        }
        std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
    }
    if let Some(dir) = &a.profiles {
        std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
    }
    let opts = BatchOptions {
        um_per_px: a.um_per_px,
        max_pixels: a.max_pixels,
        overlays: a.overlays.clone(),
        max_decode_bytes: a.max_decode_bytes,
        budget: Some(std::sync::Arc::new(cutface::limits::Budget::new(
            a.memory_budget_mb
                .map(|m| m.saturating_mul(1 << 20))
                .unwrap_or_else(cutface::limits::default_budget_bytes),
        ))),
        profiles: a.profiles.clone(),
        keep_profiles: a.json_profiles,
    };

    let pb = progress(inputs.len(), a.quiet, "images");
    let rows = pool
        .install(|| batch::score_batch(&inputs, manifest.as_ref(), &params, &opts, &|| pb.inc(1)));
    pb.finish_and_clear();

    if let Some(m) = &manifest {
        if !a.quiet {
            for w in cutface::manifest::scoring_warnings(m, &rows, &a.manifest) {
                eprintln!("cutface: warning: {w}");
            }
        }
    }

    let table = scores_table(&rows);
    match &a.out {
        Some(p) => table.write_csv(p)?,
        None => {
            use std::io::Write;
            std::io::stdout().write_all(&table.to_csv_bytes())?;
        }
    }
    if let Some(p) = &a.json {
        if a.json_profiles {
            let mut v = table.to_json();
            if let serde_json::Value::Array(objs) = &mut v {
                for (o, r) in objs.iter_mut().zip(&rows) {
                    let prof = r
                        .outcome
                        .as_ref()
                        .ok()
                        .and_then(|s| s.profile.as_ref())
                        .map(cutface::scores::profile_json)
                        .unwrap_or(serde_json::Value::Null);
                    if let serde_json::Value::Object(m) = o {
                        m.insert("profile".into(), prof);
                    }
                }
            }
            let mut s = serde_json::to_string_pretty(&v)?;
            s.push('\n');
            cutface::table::write_atomic(p, s.as_bytes())?;
        } else {
            table.write_json(p)?;
        }
    }
    if let Some(rp) = &a.report {
        let mut hashes = cutface::report::Hashes::default();
        let paths: Vec<PathBuf> = match &a.overlays {
            Some(dir) => batch::overlay_files(&inputs, manifest.as_ref())
                .iter()
                .map(|n| dir.join(n))
                .collect(),
            None => vec![PathBuf::new(); rows.len()],
        };
        let overlays = cutface::report::embed_overlays(&paths, &mut hashes)?;
        for i in &inputs {
            hashes.read(&i.path).ok();
        }
        let scores = cutface::report::Scores {
            path: a.out.clone().unwrap_or_else(|| PathBuf::from("(stdout)")),
            table: table.clone(),
            overlays,
        };
        super::report::write_loaded(&[cutface::report::Input::Scores(scores)], hashes, rp)?;
    }
    let failed: Vec<String> = rows.iter().filter_map(|r| r.failure()).collect();
    let flagged = rows
        .iter()
        .filter(|r| matches!(&r.outcome, Ok(s) if !s.qc.is_ok() && s.qc.failure.is_none()))
        .count();
    if !a.quiet {
        eprintln!(
            "cutface: scored {} of {} image(s), {} failed, {flagged} flagged by qc",
            rows.len() - failed.len(),
            rows.len(),
            failed.len()
        );
        for e in &failed {
            eprintln!("  failed: {e}");
        }
    }
    Ok(if failed.is_empty() || a.allow_failures {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(1)
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::Parser;

    #[derive(Parser)]
    struct Wrap {
        #[command(flatten)]
        s: SectionArgs,
    }

    #[test]
    fn flag_defaults_are_the_library_defaults() {
        let w = Wrap::try_parse_from(["x"]).unwrap();
        assert_eq!(w.s.to_params().unwrap(), Params::default());
    }
}
