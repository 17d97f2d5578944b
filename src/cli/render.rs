//! `cutface render`: DEM particle files → rendered sections → scores rows (`source = dem`),
//! scored by the same `section` code and parameters as `cutface score`.

use anyhow::{bail, Context};
use cutface::manifest::Manifest;
use cutface::render::batch::{self, BatchParams, FaceResult};
use cutface::render::io::{ColumnMap, Format, LengthUnit, ReadOptions, TimestepSel};
use cutface::render::{Axis, End, FragmentParams, Look, Loose, ViewParams};
use cutface::scores::{scores_table, CalibrationSource, ScoreRow, Source, Summary};
use cutface::synth::appearance::Plate;
use cutface::table::{fmt_f64, write_atomic, Table};
use rayon::prelude::*;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

/// Raw arguments of `cutface render`.
#[derive(clap::Args, Debug)]
pub struct RenderArgs {
    /// Particle files (LAMMPS/LIGGGHTS dump custom, Yade text, VTK, VTP, EDEM CSV) or folders
    /// of them.
    #[arg(required = true)]
    pub inputs: Vec<PathBuf>,
    /// Image scale, µm per pixel.
    #[arg(long, default_value_t = 5.0)]
    pub um_per_px: f64,
    /// Azimuths around the stalk axis, degrees, comma-separated.
    #[arg(long, default_value = "0")]
    pub azimuths: String,
    /// Snapshot of multi-snapshot files: a time step, `last` or `all`.
    #[arg(long, default_value = "last")]
    pub timestep: String,
    /// File format: auto, lammps, lammps-local, yade, vtk, vtp, edem.
    #[arg(long, default_value = "auto")]
    pub format: String,
    /// Bonds file (dump local / VTK / VTP with lines); `{stem}`, `{name}`, `{dir}` are
    /// replaced per input (e.g. `{dir}/{stem}.bonds`).
    #[arg(long)]
    pub bonds: Option<String>,
    /// The two particle-id columns of a dump local bonds file, e.g. `c_pp[1],c_pp[2]`.
    #[arg(long)]
    pub bond_columns: Option<String>,
    /// EDEM column mapping, e.g. `id=Particle ID,radius=R [mm]`.
    #[arg(long)]
    pub columns: Option<String>,
    /// Length unit of files that do not state one: m, mm, um.
    #[arg(long)]
    pub length_unit: Option<String>,
    /// Stalk axis: x, y, z (default: the particles' long axis).
    #[arg(long)]
    pub axis: Option<String>,
    /// Clamped end whose piece is scored: min, max or both.
    #[arg(long, default_value = "min")]
    pub base: String,
    /// Loose particles resting on the face: keep or drop.
    #[arg(long, default_value = "keep")]
    pub loose: String,
    /// Contact tolerance: surface gap ≤ this fraction of the mean radius of the pair.
    #[arg(long, default_value_t = 0.1)]
    pub gap_tol: f64,
    /// Clamp depth: particles within this many median diameters of an end are clamped.
    #[arg(long, default_value_t = 1.0)]
    pub clamp_depth: f64,
    /// Appearance of the rendered section: plain or microscope.
    #[arg(long, default_value = "microscope")]
    pub appearance: String,
    /// Seed of the appearance model.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Stage plate of the rendered picture: dark or light.
    #[arg(long, default_value = "dark")]
    pub plate: String,
    /// Manifest CSV: `path` (relative to the manifest's folder) plus condition columns, carried
    /// into the scores table; a row's `um_per_px` sets that file's render scale.
    #[arg(long)]
    pub manifest: Option<PathBuf>,
    /// Write the scores table as CSV here (default: print it to stdout).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Also write the scores table as JSON here.
    #[arg(long)]
    pub json: Option<PathBuf>,
    /// Start from this scores table (e.g. `cutface score`'s photo rows) and add the rendered
    /// rows after it, so photos and DEM faces share one table (columns are united).
    #[arg(long)]
    pub append: Option<PathBuf>,
    /// Worker threads (default: all cores).
    #[arg(long)]
    pub threads: Option<usize>,
    /// Folder for the rendered images (PNG).
    #[arg(long)]
    pub images: Option<PathBuf>,
    /// Folder for overlays (profile and crop drawn on the image), named like `score`'s.
    #[arg(long)]
    pub overlays: Option<PathBuf>,
    /// The section pipeline's parameters: the same flags, defaults and meaning as `score`.
    #[command(flatten)]
    pub section: super::score::SectionArgs,
}

/// Validated configuration (no I/O done yet).
struct Config {
    inputs: Vec<PathBuf>,
    bonds: Option<String>,
    batch: BatchParams,
    manifest: Option<PathBuf>,
    out: Option<PathBuf>,
    json: Option<PathBuf>,
    append: Option<PathBuf>,
    threads: Option<usize>,
    images: Option<PathBuf>,
    overlays: Option<PathBuf>,
}

fn resolve(a: RenderArgs) -> anyhow::Result<Config> {
    let azimuths: Vec<f64> = a
        .azimuths
        .split(',')
        .map(|t| {
            t.trim()
                .parse::<f64>()
                .ok()
                .filter(|v| v.is_finite())
                .with_context(|| format!("invalid parameter `--azimuths`: `{t}` is not a number"))
        })
        .collect::<anyhow::Result<_>>()?;
    let format = match a.format.as_str() {
        "auto" => None,
        f => Some(Format::from_name(f).with_context(|| {
            format!(
                "invalid parameter `--format`: `{f}` is not auto or one of {}",
                Format::NAMES.join(", ")
            )
        })?),
    };
    let bond_columns = match &a.bond_columns {
        None => None,
        Some(s) => match s.split_once(',') {
            Some((x, y)) if !x.trim().is_empty() && !y.trim().is_empty() => {
                Some((x.trim().to_string(), y.trim().to_string()))
            }
            _ => bail!("invalid parameter `--bond-columns`: `{s}` is not A,B"),
        },
    };
    let read = ReadOptions {
        format,
        timestep: a.timestep.parse::<TimestepSel>()?,
        length_unit: a
            .length_unit
            .as_deref()
            .map(str::parse::<LengthUnit>)
            .transpose()?,
        columns: a
            .columns
            .as_deref()
            .map(str::parse::<ColumnMap>)
            .transpose()?
            .unwrap_or_default(),
        bond_columns,
    };
    let ends = match a.base.as_str() {
        "min" => vec![End::Min],
        "max" => vec![End::Max],
        "both" => vec![End::Min, End::Max],
        b => bail!("invalid parameter `--base`: `{b}` is not min, max or both"),
    };
    let fragment = FragmentParams {
        gap_tolerance: a.gap_tol,
        clamp_depth: a.clamp_depth,
        loose: a.loose.parse::<Loose>()?,
        ..FragmentParams::default()
    };
    fragment.validate()?;
    let view = ViewParams {
        um_per_px: a.um_per_px,
        ..ViewParams::default()
    };
    view.validate()?;
    let section = a.section.to_params()?;
    let plate = match a.plate.as_str() {
        "dark" => Plate::Dark,
        "light" => Plate::Light,
        p => bail!("invalid parameter `--plate`: `{p}` is not dark or light"),
    };
    // Two inputs with the same stem would write the same image names.
    let mut stems = std::collections::HashSet::new();
    for p in &a.inputs {
        if p.is_file() || !p.is_dir() {
            let s = stem(p);
            if !stems.insert(s.clone()) {
                bail!("two inputs are named `{s}`; rename one (image and sample names come from the file stem)");
            }
        }
    }
    Ok(Config {
        inputs: a.inputs,
        bonds: a.bonds,
        batch: BatchParams {
            read,
            axis: a.axis.as_deref().map(str::parse::<Axis>).transpose()?,
            ends,
            fragment,
            view,
            azimuths_deg: azimuths,
            look: a.appearance.parse::<Look>()?,
            seed: a.seed,
            plate,
            section,
        },
        manifest: a.manifest,
        out: a.out,
        json: a.json,
        append: a.append,
        threads: a.threads,
        images: a.images,
        overlays: a.overlays,
    })
}

fn stem(p: &Path) -> String {
    p.file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "input".into())
}

/// Files of the inputs: files as given, folders expanded (sorted, not recursive).
fn expand(inputs: &[PathBuf]) -> anyhow::Result<Vec<PathBuf>> {
    let mut out = Vec::new();
    for p in inputs {
        if p.is_dir() {
            let mut v: Vec<PathBuf> = std::fs::read_dir(p)
                .with_context(|| format!("{}: cannot list folder", p.display()))?
                .filter_map(|e| e.ok().map(|e| e.path()))
                .filter(|q| q.is_file())
                .collect();
            v.sort();
            out.extend(v);
        } else {
            out.push(p.clone());
        }
    }
    Ok(out)
}

fn az_name(a: f64) -> String {
    if a.fract() == 0.0 {
        format!("{:03}", a as i64)
    } else {
        format!("{a}")
    }
}

/// The sample name of a face: `<base>[_t<timestep>][_<piece>]_az<azimuth>`, where the base is
/// the manifest's `sample` or the file stem.
fn sample_name(base: &str, f: &FaceResult, both: bool) -> String {
    let mut s = base.to_string();
    if let Some(t) = f.timestep {
        s.push_str(&format!("_t{t}"));
    }
    if both {
        s.push('_');
        s.push_str(f.piece.name());
    }
    s.push_str(&format!("_az{}", az_name(f.azimuth_deg)));
    s
}

/// Runs `cutface render`.
pub fn run(a: RenderArgs) -> anyhow::Result<ExitCode> {
    // Phase 1: validate the arguments without touching files.
    let cfg = resolve(a)?;
    let pool = super::score::pool(cfg.threads)?;
    // Phase 2: resolve files, then render and score.
    let files = expand(&cfg.inputs)?;
    if files.is_empty() {
        bail!("no input files");
    }
    let manifest = cfg.manifest.as_deref().map(Manifest::read).transpose()?;
    let before = cfg.append.as_deref().map(Table::read_csv).transpose()?;
    for d in [&cfg.images, &cfg.overlays].into_iter().flatten() {
        std::fs::create_dir_all(d).with_context(|| format!("cannot create {}", d.display()))?;
    }
    let both = cfg.batch.ends.len() > 1;
    let per_file: Vec<anyhow::Result<Vec<ScoreRow>>> = pool.install(|| {
        files
            .par_iter()
            .map(|f| render_file(f, manifest.as_ref(), &cfg, both))
            .collect()
    });
    let mut rows = Vec::new();
    for r in per_file {
        rows.extend(r?);
    }
    let mut table = scores_table(&rows);
    if let Some(b) = before {
        table = unite(b, table);
    }
    match &cfg.out {
        Some(p) => table.write_csv(p)?,
        None => {
            use std::io::Write;
            std::io::stdout().write_all(&table.to_csv_bytes())?;
        }
    }
    if let Some(p) = &cfg.json {
        table.write_json(p)?;
    }
    let failed: Vec<&String> = rows
        .iter()
        .filter_map(|r| r.outcome.as_ref().err())
        .collect();
    for e in &failed {
        eprintln!("cutface: failed: {e}");
    }
    Ok(if failed.is_empty() {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(1)
    })
}

/// Reads, renders and scores one file into rows (failures are failed rows); `Err` only when an
/// output file cannot be written.
fn render_file(
    path: &Path,
    manifest: Option<&Manifest>,
    cfg: &Config,
    both: bool,
) -> anyhow::Result<Vec<ScoreRow>> {
    let mrow = manifest.and_then(|m| m.lookup(path));
    let carried = match (manifest, mrow) {
        (Some(m), Some(r)) => m.carried(r),
        _ => Vec::new(),
    };
    let base = mrow
        .and_then(|r| manifest.unwrap().sample(r))
        .unwrap_or_else(|| stem(path));
    let row = |sample: String,
               extra: Vec<(String, String)>,
               um: f64,
               outcome: Result<Summary, String>| ScoreRow {
        sample,
        source: Source::Dem,
        path: path.display().to_string(),
        manifest: carried.clone(),
        extra,
        calibration: Some((um, CalibrationSource::Render)),
        outcome,
    };
    let mut params = cfg.batch.clone();
    if let (Some(m), Some(r)) = (manifest, mrow) {
        match m.number(r, "um_per_px") {
            Ok(Some(u)) if u.is_finite() && u > 0.0 => params.view.um_per_px = u,
            Ok(Some(u)) => {
                return Ok(vec![row(
                    base,
                    no_extra(),
                    params.view.um_per_px,
                    Err(format!("manifest um_per_px {u} is not a positive number")),
                )])
            }
            Ok(None) => {}
            Err(e) => {
                return Ok(vec![row(
                    base,
                    no_extra(),
                    params.view.um_per_px,
                    Err(e.to_string()),
                )])
            }
        }
        // As for photos, a row's crop_x0..crop_y1 fix the crop (rendered image px).
        match m.crop(r) {
            Ok(Some(b)) => params.section.crop = cutface::section::CropMode::Fixed(b),
            Ok(None) => {}
            Err(e) => {
                return Ok(vec![row(
                    base,
                    no_extra(),
                    params.view.um_per_px,
                    Err(e.to_string()),
                )])
            }
        }
    }
    let um = params.view.um_per_px;
    let bonds = cfg.bonds.as_deref().map(|t| batch::bonds_path(t, path));
    let snaps = match batch::read(path, bonds.as_deref(), &params.read) {
        Ok(s) => s,
        Err(e) => return Ok(vec![row(base, no_extra(), um, Err(e.to_string()))]),
    };
    let mut out = Vec::new();
    for f in batch::run_snapshots(path, &snaps, &params) {
        let name = sample_name(&base, &f, both);
        if let (Some(d), Some(img)) = (&cfg.images, &f.image) {
            save_png(
                &d.join(format!("{}.png", name.replace(['/', '\\'], "__"))),
                img,
            )?;
        }
        if let (Some(d), Some(img)) = (&cfg.overlays, &f.image) {
            let ov = match &f.score {
                Ok(sc) => cutface::section::overlay::draw(
                    &image::DynamicImage::ImageRgb8(img.clone()),
                    sc,
                ),
                Err(e) => {
                    let mut i = img.clone();
                    let msg = e.to_string();
                    cutface::section::overlay::caption(
                        &mut i,
                        &format!("FAILED: {}", msg.rsplit(": ").next().unwrap_or("")),
                    );
                    i
                }
            };
            save_png(&d.join(cutface::batch::overlay_name(&name)), &ov)?;
        }
        let extra = vec![
            (
                "timestep".to_string(),
                f.timestep.map(|t| t.to_string()).unwrap_or_default(),
            ),
            (
                "time_s".to_string(),
                f.time_s.map(fmt_f64).unwrap_or_default(),
            ),
            (EXTRA[2].to_string(), fmt_f64(f.azimuth_deg)),
            (EXTRA[3].to_string(), f.piece.name().to_string()),
            (EXTRA[4].to_string(), f.particles.to_string()),
            (EXTRA[5].to_string(), f.loose_particles.to_string()),
        ];
        let outcome = f
            .score
            .as_ref()
            .map(Summary::from)
            .map_err(|e| format!("{}: {name}: {e}", path.display()));
        out.push(row(name, extra, um, outcome));
    }
    Ok(out)
}

/// `a`'s rows then `b`'s, over `a`'s columns followed by `b`'s new ones (`status, error`
/// kept last); cells a table lacks are empty.
fn unite(a: Table, b: Table) -> Table {
    let tail = ["status", "error"];
    let mut cols: Vec<String> = a
        .columns
        .iter()
        .filter(|c| !tail.contains(&c.as_str()))
        .cloned()
        .collect();
    for c in &b.columns {
        if !cols.contains(c) && !tail.contains(&c.as_str()) {
            cols.push(c.clone());
        }
    }
    cols.extend(tail.iter().map(|s| s.to_string()));
    let mut t = Table::new(cols.clone());
    for src in [&a, &b] {
        let map: Vec<Option<usize>> = cols.iter().map(|c| src.col(c)).collect();
        for r in &src.rows {
            t.rows.push(
                map.iter()
                    .map(|m| m.map(|i| r[i].clone()).unwrap_or_default())
                    .collect(),
            );
        }
    }
    t
}

/// The renderer's extra columns of the scores table.
const EXTRA: [&str; 6] = [
    "timestep",
    "time_s",
    "azimuth_deg",
    "piece",
    "particles",
    "loose_particles",
];

/// The extra columns, empty (a file that could not be read), so every table has them.
fn no_extra() -> Vec<(String, String)> {
    EXTRA
        .iter()
        .map(|c| (c.to_string(), String::new()))
        .collect()
}

fn save_png(path: &Path, img: &image::RgbImage) -> anyhow::Result<()> {
    let mut buf = std::io::Cursor::new(Vec::new());
    img.write_to(&mut buf, image::ImageFormat::Png)?;
    write_atomic(path, buf.get_ref())?;
    Ok(())
}
