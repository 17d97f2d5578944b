//! `cutface render`: DEM particle files → rendered sections → scores rows (`source = dem`),
//! scored by the same `section` code and parameters as `cutface score`.

use anyhow::{bail, Context};
use cutface::manifest::Manifest;
use cutface::render::batch::{self, BatchParams};
use cutface::render::io::{ColumnMap, Format, LengthUnit, ReadOptions, TimestepSel};
use cutface::render::{
    face_row, failed_row, Axis, FragmentParams, Look, Loose, Pieces, RowSource, ViewParams,
};
use cutface::scores::{scores_table, ScoreRow};
use cutface::synth::appearance::Plate;
use cutface::table::{write_atomic, Table};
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
    /// rows after it, so photos and DEM faces share one table (columns are united); rows of a
    /// sample rendered again replace its old rows (the command says which).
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
    let ends = a.base.parse::<Pieces>()?.ends();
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

/// The name each file's samples start from: its path below the folder all the files share,
/// without the extension, `/`-separated (`runs/a/particles.dump` and `runs/b/particles.dump` give
/// `a/particles` and `b/particles`; a lone file gives its stem), as `score` names photos.
fn sample_bases(files: &[PathBuf]) -> Vec<String> {
    let parents: Vec<Vec<std::path::Component<'_>>> = files
        .iter()
        .map(|f| f.parent().map_or(Vec::new(), |p| p.components().collect()))
        .collect();
    let mut common = parents.first().cloned().unwrap_or_default();
    for p in &parents[1.min(parents.len())..] {
        let n = common.iter().zip(p).take_while(|(a, b)| a == b).count();
        common.truncate(n);
    }
    files
        .iter()
        .map(|f| {
            let rel: Vec<String> = f
                .with_extension("")
                .components()
                .skip(common.len())
                .map(|c| c.as_os_str().to_string_lossy().into_owned())
                .collect();
            if rel.is_empty() {
                "input".to_string()
            } else {
                rel.join("/")
            }
        })
        .collect()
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
    // A file given twice is rendered once.
    let mut seen = std::collections::HashSet::new();
    out.retain(|p| seen.insert(p.clone()));
    Ok(out)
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
    // Nothing the command reads may be replaced by what it writes.
    super::util::protect(cfg.inputs.iter().map(PathBuf::as_path));
    super::util::protect(files.iter().map(PathBuf::as_path));
    super::util::protect(cfg.manifest.as_deref());
    super::util::protect(cfg.append.as_deref());
    if let Some(t) = cfg.bonds.as_deref() {
        let b: Vec<PathBuf> = files.iter().map(|f| batch::bonds_path(t, f)).collect();
        super::util::protect(b.iter().map(PathBuf::as_path));
    }
    super::util::check_outputs(&[
        ("--out", cfg.out.as_deref()),
        ("--json", cfg.json.as_deref()),
    ])?;
    for (flag, d) in [("--images", &cfg.images), ("--overlays", &cfg.overlays)] {
        if let Some(d) = d {
            cutface::safe_out::check_dir(d, flag)?;
            std::fs::create_dir_all(d).with_context(|| format!("cannot create {}", d.display()))?;
        }
    }
    // Samples named by the path below the common folder (or the manifest's `sample`).
    let bases: Vec<String> = sample_bases(&files)
        .into_iter()
        .zip(&files)
        .map(|(b, f)| {
            manifest
                .as_ref()
                .and_then(|m| m.lookup(f).and_then(|r| m.sample(r)))
                .unwrap_or(b)
        })
        .collect();
    // Image and overlay names unique per file: two bases that map to one file name (`a/b` and
    // `a__b`) get a hash of their path.
    let named: Vec<(String, String)> = bases
        .iter()
        .zip(&files)
        .map(|(b, f)| (b.clone(), f.display().to_string()))
        .collect();
    let tags: Vec<String> = cutface::batch::unique_names(&named)
        .into_iter()
        .map(|n| n.trim_end_matches(".png").to_string())
        .collect();
    let per_file: Vec<anyhow::Result<Vec<ScoreRow>>> = pool.install(|| {
        files
            .par_iter()
            .zip(bases.par_iter())
            .zip(tags.par_iter())
            .map(|((f, base), tag)| {
                // A bug on one file becomes its failed row; the batch and its table survive.
                std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
                    render_file(f, base, tag, manifest.as_ref(), &cfg)
                }))
                .unwrap_or_else(|p| {
                    let src = RowSource {
                        base,
                        path: f,
                        carried: &[],
                        um_per_px: cfg.batch.view.um_per_px,
                        several_snapshots: false,
                    };
                    Ok(vec![failed_row(
                        &src,
                        format!(
                            "{}: internal error (a bug, please report it): {}",
                            f.display(),
                            cutface::batch::panic_text(&p)
                        ),
                    )])
                })
            })
            .collect()
    });
    let mut rows = Vec::new();
    for r in per_file {
        rows.extend(r?);
    }
    let mut table = scores_table(&rows);
    if let Some(mut b) = before {
        let new: std::collections::HashSet<&str> = rows.iter().map(|r| r.sample.as_str()).collect();
        if let Some(k) = b.col("sample") {
            let mut replaced: Vec<String> = Vec::new();
            b.rows.retain(|r| {
                let again = new.contains(r[k].as_str());
                if again && !replaced.contains(&r[k]) {
                    replaced.push(r[k].clone());
                }
                !again
            });
            if !replaced.is_empty() {
                eprintln!(
                    "cutface: replaced the old rows of {} sample(s) rendered again: {}",
                    replaced.len(),
                    replaced.join(", ")
                );
            }
        }
        table = Table::unite(&[b, table]);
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
    base: &str,
    tag: &str,
    manifest: Option<&Manifest>,
    cfg: &Config,
) -> anyhow::Result<Vec<ScoreRow>> {
    cutface::batch::test_panic_hook(path);
    let mrow = manifest.and_then(|m| m.lookup(path));
    let carried = match (manifest, mrow) {
        (Some(m), Some(r)) => m.carried(r),
        _ => Vec::new(),
    };
    let mut src = RowSource {
        base,
        path,
        carried: &carried,
        um_per_px: cfg.batch.view.um_per_px,
        several_snapshots: false,
    };
    let mut params = cfg.batch.clone();
    if let (Some(m), Some(r)) = (manifest, mrow) {
        match m.number(r, "um_per_px") {
            Ok(Some(u)) if u.is_finite() && u > 0.0 => params.view.um_per_px = u,
            Ok(Some(u)) => {
                return Ok(vec![failed_row(
                    &src,
                    format!("manifest um_per_px {u} is not a positive number"),
                )])
            }
            Ok(None) => {}
            Err(e) => return Ok(vec![failed_row(&src, e.to_string())]),
        }
        // As for photos, a row's crop_x0..crop_y1 fix the crop (rendered image px).
        match m.crop(r) {
            Ok(Some(b)) => params.section.crop = cutface::section::CropMode::Fixed(b),
            Ok(None) => {}
            Err(e) => return Ok(vec![failed_row(&src, e.to_string())]),
        }
    }
    src.um_per_px = params.view.um_per_px;
    let bonds = cfg.bonds.as_deref().map(|t| batch::bonds_path(t, path));
    let snaps = match batch::open(path, bonds.as_deref(), &params.read) {
        Ok(s) => s,
        Err(e) => return Ok(vec![failed_row(&src, e.to_string())]),
    };
    src.several_snapshots = snaps.len() > 1;
    let mut out = Vec::new();
    // One snapshot at a time: it is read, rendered, its images written and dropped before the
    // next is read (`--timestep all` on a long dump holds one snapshot, not the file). A
    // snapshot that cannot be read is a failed row; the snapshots before it keep their rows.
    for s in snaps {
        let s = match s {
            Ok(s) => s,
            Err(e) => {
                out.push(failed_row(&src, e.to_string()));
                break;
            }
        };
        for f in batch::run_snapshots(path, std::slice::from_ref(&s), &params) {
            out.push(render_face(&src, base, tag, cfg, &f)?);
        }
    }
    Ok(out)
}

/// A rendered face's row, its image and overlay written.
fn render_face(
    src: &RowSource,
    base: &str,
    tag: &str,
    cfg: &Config,
    f: &cutface::render::FaceResult,
) -> anyhow::Result<ScoreRow> {
    let row = face_row(src, f);
    // The file name: the file's unique tag, then what the face adds to the base name.
    let file = format!("{tag}{}.png", &row.sample[base.len()..]);
    if let (Some(d), Some(img)) = (&cfg.images, &f.image) {
        save_png(&d.join(&file), img)?;
    }
    if let (Some(d), Some(img)) = (&cfg.overlays, &f.image) {
        let ov = match &f.score {
            Ok(sc) => {
                cutface::section::overlay::draw(&image::DynamicImage::ImageRgb8(img.clone()), sc)
            }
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
        // A band below with the caption and a scale bar (the overlay above is unchanged).
        let ov = match f.view.as_ref().map(|v| v.um_per_px) {
            Some(um) => cutface::section::overlay::with_scale_band(
                &ov,
                &format!(
                    "azimuth {}° · {um} µm/px · DEM face {}",
                    f.azimuth_deg, row.sample
                ),
                um,
            ),
            None => ov,
        };
        save_png(&d.join(&file), &ov)?;
    }
    Ok(row)
}

fn save_png(path: &Path, img: &image::RgbImage) -> anyhow::Result<()> {
    let mut buf = std::io::Cursor::new(Vec::new());
    img.write_to(&mut buf, image::ImageFormat::Png)?;
    write_atomic(path, buf.get_ref())?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::Parser;

    #[derive(Parser)]
    struct Wrap {
        #[command(flatten)]
        r: RenderArgs,
    }

    /// Every flag left at its clap default gives the library's `BatchParams::default()`.
    #[test]
    fn flag_defaults_are_the_library_defaults() {
        let w = Wrap::try_parse_from(["x", "in.dump"]).unwrap();
        let cfg = resolve(w.r).unwrap();
        let (got, want) = (cfg.batch, BatchParams::default());
        assert_eq!(got.axis, want.axis);
        assert_eq!(got.ends, want.ends);
        assert_eq!(got.fragment, want.fragment);
        assert_eq!(got.view, want.view);
        assert_eq!(got.azimuths_deg, want.azimuths_deg);
        assert_eq!(got.look, want.look);
        assert_eq!(got.seed, want.seed);
        assert_eq!(got.plate, want.plate);
        assert_eq!(got.section, want.section);
    }
}
