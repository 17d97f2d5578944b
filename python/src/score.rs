//! `score` (one image: a file or an array), `load_image` and `score_folder`: the calls
//! `cutface score` makes (`batch::score_one` / `score_batch`, then `scores::scores_table`), so a
//! row here is the command's row.

use crate::convert::table_rows;
use crate::params::{section_params, Kwargs, SECTION_KEYS};
use cutface::batch::{self, BatchOptions, Input};
use cutface::manifest::Manifest;
use cutface::profile::Profile;
use cutface::scores::{scores_table, CalibrationSource, ScoreRow, Source, Summary};
use cutface::section;
use numpy::ndarray::{Array1, Array3};
use numpy::{IntoPyArray, PyReadonlyArrayDyn};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use std::path::PathBuf;

fn check_um_per_px(u: Option<f64>) -> PyResult<()> {
    match u {
        Some(u) if !(u.is_finite() && u > 0.0) => Err(crate::error(format!(
            "um_per_px must be a positive number, got {u}"
        ))),
        _ => Ok(()),
    }
}

/// The profile as arrays named like the `--profiles` CSV columns
/// (`cutface::scores::PROFILE_COLUMNS`); an empty CSV cell is NaN here.
fn profile_arrays<'py>(
    py: Python<'py>,
    p: &Profile,
    image_height: u32,
) -> PyResult<Bound<'py, PyDict>> {
    let n = p.len();
    let pts: Vec<f64> = p.valid_points().map(|(_, h)| h).collect();
    let mean = if pts.is_empty() {
        f64::NAN
    } else {
        pts.iter().sum::<f64>() / pts.len() as f64
    };
    let u = p.um_per_px.unwrap_or(f64::NAN);
    let h: Array1<f64> = p
        .heights_px
        .iter()
        .zip(&p.valid)
        .map(|(h, ok)| if *ok { *h } else { f64::NAN })
        .collect();
    let x: Array1<f64> = (0..n).map(|i| i as f64).collect();
    let d = PyDict::new(py);
    let column: Array1<i64> = (0..n).map(|i| (p.x0 + i) as i64).collect();
    d.set_item("column", column.into_pyarray(py))?;
    d.set_item("x_px", x.clone().into_pyarray(py))?;
    d.set_item("x_um", (x * u).into_pyarray(py))?;
    d.set_item("height_px", h.clone().into_pyarray(py))?;
    d.set_item("height_um", (&h * u).into_pyarray(py))?;
    d.set_item("valid", Array1::from(p.valid.clone()).into_pyarray(py))?;
    d.set_item("mean_px", Array1::from_elem(n, mean).into_pyarray(py))?;
    d.set_item("mean_um", Array1::from_elem(n, mean * u).into_pyarray(py))?;
    d.set_item("row_px", (image_height as f64 - h).into_pyarray(py))?;
    Ok(d)
}

/// One scored row as the command's table row (a dict), with its profile; a failed row is an
/// error with the row's message.
fn row_dict<'py>(py: Python<'py>, row: ScoreRow) -> PyResult<Bound<'py, PyDict>> {
    let profile = match &row.outcome {
        Err(e) => return Err(crate::error(e.clone())),
        Ok(s) => s.profile.clone().map(|p| (p, s.height)),
    };
    let t = scores_table(std::slice::from_ref(&row));
    let d = table_rows(py, &t)?.get_item(0)?.cast_into::<PyDict>()?;
    match profile {
        Some((p, h)) => d.set_item("profile", profile_arrays(py, &p, h)?)?,
        None => d.set_item("profile", py.None())?,
    }
    Ok(d)
}

/// `score(path)`: as `cutface score PATH [--um-per-px U] [section flags]` scores it.
#[pyfunction]
#[pyo3(signature = (path, um_per_px=None, **kwargs))]
pub fn score_path<'py>(
    py: Python<'py>,
    path: PathBuf,
    um_per_px: Option<f64>,
    kwargs: Option<&Bound<'py, PyDict>>,
) -> PyResult<Bound<'py, PyDict>> {
    let mut kw = Kwargs::new(kwargs)?;
    let params = section_params(&mut kw)?;
    kw.finish(&SECTION_KEYS)?;
    check_um_per_px(um_per_px)?;
    if path.is_dir() {
        return Err(crate::error(format!(
            "{}: is a folder; score_folder scores folders",
            path.display()
        )));
    }
    let row = crate::detached(py, move || {
        let input = batch::collect_inputs(std::slice::from_ref(&path))
            .pop()
            .expect("one input per file");
        let opts = BatchOptions {
            um_per_px,
            keep_profiles: true,
            ..BatchOptions::default()
        };
        Ok(batch::score_one(&input, None, &params, &opts))
    })?;
    row_dict(py, row)
}

/// An H×W×3 (RGB) or H×W (gray) uint8 array as an image.
fn array_image(a: &PyReadonlyArrayDyn<'_, u8>) -> PyResult<image::DynamicImage> {
    let v = a.as_array();
    let sh = v.shape().to_vec();
    let pixels: Vec<u8> = v.iter().copied().collect();
    let bad = || {
        crate::error(format!(
            "image array: expected shape (height, width, 3) or (height, width), got {sh:?}"
        ))
    };
    let too_big = |_| crate::error("image array: too large");
    match sh.as_slice() {
        [h, w, 3] => {
            let (w, h) = (
                u32::try_from(*w).map_err(too_big)?,
                u32::try_from(*h).map_err(too_big)?,
            );
            image::RgbImage::from_raw(w, h, pixels)
                .map(image::DynamicImage::ImageRgb8)
                .ok_or_else(bad)
        }
        [h, w] => {
            let (w, h) = (
                u32::try_from(*w).map_err(too_big)?,
                u32::try_from(*h).map_err(too_big)?,
            );
            image::GrayImage::from_raw(w, h, pixels)
                .map(image::DynamicImage::ImageLuma8)
                .ok_or_else(bad)
        }
        _ => Err(bad()),
    }
}

/// `score(array)`: the pipeline on pixels in memory (what `cutface score` does after
/// decoding); the row's `sample` is `sample`, its `path` empty.
#[pyfunction]
#[pyo3(signature = (array, um_per_px=None, sample="array".to_string(), **kwargs))]
pub fn score_array<'py>(
    py: Python<'py>,
    array: PyReadonlyArrayDyn<'py, u8>,
    um_per_px: Option<f64>,
    sample: String,
    kwargs: Option<&Bound<'py, PyDict>>,
) -> PyResult<Bound<'py, PyDict>> {
    let mut kw = Kwargs::new(kwargs)?;
    let params = section_params(&mut kw)?;
    kw.finish(&SECTION_KEYS)?;
    check_um_per_px(um_per_px)?;
    let img = array_image(&array)?;
    let row = crate::detached(py, move || {
        let outcome = section::score(&img, &params, um_per_px)
            .map(|s| {
                let mut sum = Summary::from(&s);
                sum.profile = Some(s.profile);
                sum
            })
            .map_err(|e| e.to_string());
        Ok(ScoreRow {
            sample,
            source: Source::Image,
            path: String::new(),
            manifest: Vec::new(),
            extra: Vec::new(),
            calibration: um_per_px.map(|u| (u, CalibrationSource::Flag)),
            outcome,
        })
    })?;
    row_dict(py, row)
}

/// The pixels of an image file as `cutface score` decodes it (same loader and limits), as
/// an H×W×3 uint8 array (8-bit RGB).
#[pyfunction]
pub fn load_image<'py>(py: Python<'py>, path: PathBuf) -> PyResult<Bound<'py, PyAny>> {
    let img = crate::detached(py, move || {
        section::load(&path, section::load::DEFAULT_MAX_PIXELS)
            .map(|l| l.image.to_rgb8())
            .map_err(|e| e.to_string())
    })?;
    let (w, h) = (img.width() as usize, img.height() as usize);
    let a = Array3::from_shape_vec((h, w, 3), img.into_raw()).expect("RGB buffer");
    Ok(a.into_pyarray(py).into_any())
}

/// `score_folder`: `cutface score [FOLDER…] [--manifest M…] …`, the whole scores table (failed
/// rows included, as the command writes them).
#[pyfunction]
#[pyo3(signature = (inputs, manifests, **kwargs))]
pub fn score_folder<'py>(
    py: Python<'py>,
    inputs: Vec<PathBuf>,
    manifests: Vec<PathBuf>,
    kwargs: Option<&Bound<'py, PyDict>>,
) -> PyResult<Bound<'py, pyo3::types::PyList>> {
    const OWN: [&str; 6] = [
        "um_per_px",
        "threads",
        "follow_links",
        "max_pixels",
        "max_decode_bytes",
        "memory_budget_mb",
    ];
    let mut kw = Kwargs::new(kwargs)?;
    let um_per_px = kw.f64("um_per_px")?;
    let threads = kw.u64("threads")?;
    let follow_links = kw.bool("follow_links")?.unwrap_or(false);
    let max_pixels = kw
        .u64("max_pixels")?
        .unwrap_or(section::load::DEFAULT_MAX_PIXELS);
    let max_decode_bytes = kw
        .u64("max_decode_bytes")?
        .unwrap_or(cutface::limits::DEFAULT_MAX_DECODE_BYTES);
    let budget_mb = kw.u64("memory_budget_mb")?;
    let params = section_params(&mut kw)?;
    let known: Vec<&str> = OWN.iter().chain(SECTION_KEYS.iter()).copied().collect();
    kw.finish(&known)?;
    check_um_per_px(um_per_px)?;
    if inputs.is_empty() && manifests.is_empty() {
        return Err(crate::error(
            "nothing to score: give a folder (or image files), or a manifest",
        ));
    }
    if threads == Some(0) {
        return Err(crate::error("threads must be at least 1"));
    }
    let table = crate::detached(py, move || {
        let s = |e: cutface::Error| e.to_string();
        let manifest = if manifests.is_empty() {
            None
        } else {
            let parts = manifests
                .iter()
                .map(|p| Manifest::read(p))
                .collect::<cutface::Result<Vec<_>>>()
                .map_err(s)?;
            Some(Manifest::merge(parts).map_err(s)?)
        };
        let walk = batch::WalkOptions { follow_links };
        let found: Vec<Input> = match (&manifest, inputs.is_empty()) {
            (Some(m), true) => batch::collect_inputs_with(&m.paths(), &walk),
            _ => batch::collect_inputs_with(&inputs, &walk),
        };
        if found.is_empty() {
            return Err(
                "no images found (png, jpg/jpeg, tif/tiff, bmp) in the given inputs".to_string(),
            );
        }
        let opts = BatchOptions {
            um_per_px,
            max_pixels,
            max_decode_bytes,
            budget: Some(std::sync::Arc::new(cutface::limits::Budget::new(
                budget_mb
                    .map(|m| m.saturating_mul(1 << 20))
                    .unwrap_or_else(cutface::limits::default_budget_bytes),
            ))),
            ..BatchOptions::default()
        };
        let mut b = rayon::ThreadPoolBuilder::new();
        if let Some(n) = threads {
            b = b.num_threads(n as usize);
        }
        let pool = b.build().map_err(|e| e.to_string())?;
        let rows =
            pool.install(|| batch::score_batch(&found, manifest.as_ref(), &params, &opts, &|| {}));
        let warnings = manifest
            .as_ref()
            .map(|m| cutface::manifest::scoring_warnings(m, &rows, &manifests))
            .unwrap_or_default();
        Ok((scores_table(&rows), warnings))
    })?;
    let (table, warnings) = table;
    for w in warnings {
        PyErr::warn(
            py,
            py.get_type::<pyo3::exceptions::PyUserWarning>().as_any(),
            &std::ffi::CString::new(w).expect("no NUL in a message"),
            2,
        )?;
    }
    table_rows(py, &table)
}
