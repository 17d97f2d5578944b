//! `render`: what `cutface render FILE …` computes for one particle file (read, keep the
//! clamped piece, render each azimuth, score it with the section pipeline): its scores rows
//! and the rendered section images (what `--images` writes), with the command's defaults.

use crate::convert::table_rows;
use crate::params::{section_params, Kwargs, SECTION_KEYS};
use cutface::render::batch::{self, BatchParams};
use cutface::render::io::{ColumnMap, Format, LengthUnit, ReadOptions, TimestepSel};
use cutface::render::{face_row, failed_row, Axis, FragmentParams, Look, Loose, Pieces};
use cutface::render::{RowSource, ViewParams};
use cutface::scores::scores_table;
use cutface::synth::appearance::Plate;
use numpy::ndarray::Array3;
use numpy::IntoPyArray;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyTuple};
use std::path::{Path, PathBuf};

/// The keywords of `render` besides the section ones: the flags of `cutface render` for one
/// file, without its output files.
const KEYS: [&str; 16] = [
    "um_per_px",
    "azimuths",
    "timestep",
    "format",
    "bonds",
    "bond_columns",
    "columns",
    "length_unit",
    "axis",
    "base",
    "loose",
    "gap_tol",
    "clamp_depth",
    "appearance",
    "seed",
    "plate",
];

/// The command's `resolve`: keywords to batch parameters, validated without I/O.
fn resolve(kw: &mut Kwargs<'_>) -> PyResult<(BatchParams, Option<String>)> {
    let e = crate::err;
    let d = BatchParams::default();
    let azimuths = kw.f64s("azimuths")?.unwrap_or(d.azimuths_deg.clone());
    if let Some(a) = azimuths.iter().find(|a| !a.is_finite()) {
        return Err(crate::error(format!(
            "invalid parameter `azimuths`: `{a}` is not a number"
        )));
    }
    let format = match kw.str("format")?.as_deref() {
        None | Some("auto") => None,
        Some(f) => Some(Format::from_name(f).ok_or_else(|| {
            crate::error(format!(
                "invalid parameter `format`: `{f}` is not auto or one of {}",
                Format::NAMES.join(", ")
            ))
        })?),
    };
    let bond_columns = match kw.strs("bond_columns")?.as_slice() {
        [] => None,
        [x, y] => Some((x.trim().to_string(), y.trim().to_string())),
        [s] => match s.split_once(',') {
            Some((x, y)) if !x.trim().is_empty() && !y.trim().is_empty() => {
                Some((x.trim().to_string(), y.trim().to_string()))
            }
            _ => {
                return Err(crate::error(format!(
                    "invalid parameter `bond_columns`: `{s}` is not A,B"
                )))
            }
        },
        more => {
            return Err(crate::error(format!(
                "invalid parameter `bond_columns`: {} names; give two",
                more.len()
            )))
        }
    };
    let read = ReadOptions {
        format,
        timestep: kw
            .str("timestep")?
            .map(|t| t.parse::<TimestepSel>())
            .transpose()
            .map_err(e)?
            .unwrap_or(d.read.timestep),
        length_unit: kw
            .str("length_unit")?
            .map(|u| u.parse::<LengthUnit>())
            .transpose()
            .map_err(e)?,
        columns: kw
            .str("columns")?
            .map(|c| c.parse::<ColumnMap>())
            .transpose()
            .map_err(e)?
            .unwrap_or_default(),
        bond_columns,
    };
    let ends = match kw.str("base")? {
        Some(b) => b.parse::<Pieces>().map_err(e)?.ends(),
        None => d.ends.clone(),
    };
    let mut fragment = FragmentParams::default();
    if let Some(g) = kw.f64("gap_tol")? {
        fragment.gap_tolerance = g;
    }
    if let Some(c) = kw.f64("clamp_depth")? {
        fragment.clamp_depth = c;
    }
    if let Some(l) = kw.str("loose")? {
        fragment.loose = l.parse::<Loose>().map_err(e)?;
    }
    fragment.validate().map_err(e)?;
    let mut view = ViewParams::default();
    if let Some(u) = kw.f64("um_per_px")? {
        view.um_per_px = u;
    }
    view.validate().map_err(e)?;
    let axis = kw
        .str("axis")?
        .map(|a| a.parse::<Axis>())
        .transpose()
        .map_err(e)?;
    let look = match kw.str("appearance")? {
        Some(a) => a.parse::<Look>().map_err(e)?,
        None => d.look,
    };
    let seed = kw.u64("seed")?.unwrap_or(d.seed);
    let plate = match kw.str("plate")?.as_deref() {
        None => d.plate,
        Some("dark") => Plate::Dark,
        Some("light") => Plate::Light,
        Some(p) => {
            return Err(crate::error(format!(
                "invalid parameter `plate`: `{p}` is not dark or light"
            )))
        }
    };
    let bonds = kw.str("bonds")?;
    let section = section_params(kw)?;
    Ok((
        BatchParams {
            read,
            axis,
            ends,
            fragment,
            view,
            azimuths_deg: azimuths,
            look,
            seed,
            plate,
            section,
        },
        bonds,
    ))
}

/// Renders and scores one particle file; returns `(rows, images)`: the scores rows (dicts, as
/// the command's table) and each rendered face's image (H×W×3 uint8) by sample name.
#[pyfunction]
#[pyo3(signature = (path, **kwargs))]
pub fn render<'py>(
    py: Python<'py>,
    path: PathBuf,
    kwargs: Option<&Bound<'py, PyDict>>,
) -> PyResult<Bound<'py, PyTuple>> {
    let mut kw = Kwargs::new(kwargs)?;
    let (params, bonds) = resolve(&mut kw)?;
    let known: Vec<&str> = KEYS.iter().chain(SECTION_KEYS.iter()).copied().collect();
    kw.finish(&known)?;
    if path.is_dir() {
        return Err(crate::error(format!(
            "{}: is a folder; render takes one particle file",
            path.display()
        )));
    }
    let (rows, images) = crate::detached(py, move || Ok(render_file(&path, bonds, &params)))?;
    let table = scores_table(&rows);
    let imgs = PyDict::new(py);
    for (name, img) in images {
        let (w, h) = (img.width() as usize, img.height() as usize);
        let a = Array3::from_shape_vec((h, w, 3), img.into_raw()).expect("RGB buffer");
        imgs.set_item(name, a.into_pyarray(py))?;
    }
    PyTuple::new(py, [table_rows(py, &table)?.into_any(), imgs.into_any()])
}

type Rendered = (
    Vec<cutface::scores::ScoreRow>,
    Vec<(String, image::RgbImage)>,
);

/// The command's `render_file` for a lone file (its sample base is the file's stem), keeping
/// the images instead of writing them.
fn render_file(path: &Path, bonds: Option<String>, params: &BatchParams) -> Rendered {
    let base = path
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "input".into());
    let mut src = RowSource {
        base: &base,
        path,
        carried: &[],
        um_per_px: params.view.um_per_px,
        several_snapshots: false,
    };
    let bonds = bonds.as_deref().map(|t| batch::bonds_path(t, path));
    let snaps = match batch::open(path, bonds.as_deref(), &params.read) {
        Ok(s) => s,
        Err(e) => return (vec![failed_row(&src, e.to_string())], Vec::new()),
    };
    src.several_snapshots = snaps.len() > 1;
    let (mut rows, mut images) = (Vec::new(), Vec::new());
    for s in snaps {
        let s = match s {
            Ok(s) => s,
            Err(e) => {
                rows.push(failed_row(&src, e.to_string()));
                break;
            }
        };
        for f in batch::run_snapshots(path, std::slice::from_ref(&s), params) {
            let row = face_row(&src, &f);
            if let Some(img) = f.image {
                images.push((row.sample.clone(), img));
            }
            rows.push(row);
        }
    }
    (rows, images)
}
