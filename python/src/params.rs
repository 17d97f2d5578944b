//! Keyword arguments: typed getters whose errors name the keyword, and the section pipeline's
//! keywords mapped to [`Params`] exactly as `cutface score` maps its flags (`src/cli/score.rs`,
//! `SectionArgs::to_params`): each keyword is the flag without its dashes (`--morph-radius` is
//! `morph_radius`), and a keyword not given keeps the flag's default, which is
//! `Params::default()` (the CLI tests that its defaults are the library's).

use cutface::roughness::Detrend;
use cutface::section::{Channel, CropMode, Edge, Level, Params, Polarity};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyString};

/// The section pipeline's keywords (the flags `score`, `render` and `simulate` share).
pub const SECTION_KEYS: [&str; 20] = [
    "crop",
    "inset_frac",
    "sigma",
    "channel",
    "threshold",
    "polarity",
    "morph_radius",
    "no_fill_holes",
    "detrend",
    "edge",
    "lambda_c_um",
    "h3_tilt_deg",
    "h2_height_um",
    "h2_max_width_um",
    "h1_drop_um",
    "flat_field",
    "threshold_bands",
    "hysteresis",
    "qc_warn_contrast",
    "qc_fail_contrast",
];

/// Keyword arguments being consumed; [`Kwargs::finish`] refuses the ones nobody took.
pub struct Kwargs<'py> {
    items: Vec<(String, Bound<'py, PyAny>)>,
}

fn bad(key: &str, what: &str, v: &Bound<'_, PyAny>) -> PyErr {
    let got = v
        .repr()
        .map(|r| cutface::error::clip_line(&r.to_string(), 80))
        .unwrap_or_else(|_| "?".into());
    crate::err(cutface::Error::param(
        key,
        format!("expected {what}, got {got}"),
    ))
}

impl<'py> Kwargs<'py> {
    /// The keywords of a call (none when `d` is `None`).
    pub fn new(d: Option<&Bound<'py, PyDict>>) -> PyResult<Self> {
        let mut items = Vec::new();
        if let Some(d) = d {
            for (k, v) in d.iter() {
                items.push((k.extract::<String>()?, v));
            }
        }
        Ok(Kwargs { items })
    }

    /// Takes `key`; a value of `None` counts as not given (the default).
    fn take(&mut self, key: &str) -> Option<Bound<'py, PyAny>> {
        let i = self.items.iter().position(|(k, _)| k == key)?;
        let (_, v) = self.items.remove(i);
        (!v.is_none()).then_some(v)
    }

    /// A number.
    pub fn f64(&mut self, key: &str) -> PyResult<Option<f64>> {
        self.take(key)
            .map(|v| v.extract::<f64>().map_err(|_| bad(key, "a number", &v)))
            .transpose()
    }

    /// A non-negative integer.
    pub fn u64(&mut self, key: &str) -> PyResult<Option<u64>> {
        self.take(key)
            .map(|v| {
                v.extract::<u64>()
                    .map_err(|_| bad(key, "a non-negative integer", &v))
            })
            .transpose()
    }

    /// An integer in 0..=`max`.
    fn small(&mut self, key: &str, max: u64) -> PyResult<Option<u64>> {
        let what = format!("an integer from 0 to {max}");
        self.take(key)
            .map(|v| match v.extract::<u64>() {
                Ok(n) if n <= max => Ok(n),
                _ => Err(bad(key, &what, &v)),
            })
            .transpose()
    }

    /// A boolean.
    pub fn bool(&mut self, key: &str) -> PyResult<Option<bool>> {
        self.take(key)
            .map(|v| {
                v.extract::<bool>()
                    .map_err(|_| bad(key, "True or False", &v))
            })
            .transpose()
    }

    /// A string.
    pub fn str(&mut self, key: &str) -> PyResult<Option<String>> {
        self.take(key)
            .map(|v| v.extract::<String>().map_err(|_| bad(key, "a string", &v)))
            .transpose()
    }

    /// A path (a string or `os.PathLike`).
    pub fn path(&mut self, key: &str) -> PyResult<Option<std::path::PathBuf>> {
        self.take(key)
            .map(|v| {
                v.extract::<std::path::PathBuf>()
                    .map_err(|_| bad(key, "a path", &v))
            })
            .transpose()
    }

    /// A table: a CSV path, or the columns and rows `_table_arg` makes of a DataFrame or a
    /// list of dicts.
    pub fn table(&mut self, key: &str) -> PyResult<Option<crate::convert::TableArg<'py>>> {
        self.take(key)
            .map(|v| {
                v.extract::<crate::convert::TableArg<'py>>()
                    .map_err(|_| bad(key, "a CSV path, a DataFrame or a list of dicts", &v))
            })
            .transpose()
    }

    /// A string or a sequence of them (a repeatable flag); empty when not given.
    pub fn strs(&mut self, key: &str) -> PyResult<Vec<String>> {
        let Some(v) = self.take(key) else {
            return Ok(Vec::new());
        };
        if let Ok(s) = v.cast::<PyString>() {
            return Ok(vec![s.to_string()]);
        }
        v.extract::<Vec<String>>()
            .map_err(|_| bad(key, "a string or a list of strings", &v))
    }

    /// Numbers: one, or a sequence of them.
    pub fn f64s(&mut self, key: &str) -> PyResult<Option<Vec<f64>>> {
        let Some(v) = self.take(key) else {
            return Ok(None);
        };
        if let Ok(x) = v.extract::<f64>() {
            return Ok(Some(vec![x]));
        }
        v.extract::<Vec<f64>>()
            .map(Some)
            .map_err(|_| bad(key, "a number or a list of numbers", &v))
    }

    /// Refuses every keyword not taken, naming it and the keywords `known`.
    pub fn finish(self, known: &[&str]) -> PyResult<()> {
        match self.items.first() {
            None => Ok(()),
            Some((k, _)) => Err(crate::error(format!(
                "unknown keyword argument `{k}` (known: {})",
                known.join(", ")
            ))),
        }
    }
}

/// Takes the section keywords from `kw` into pipeline parameters, validated; errors name the
/// keyword, with the library's message for a bad value.
pub fn section_params(kw: &mut Kwargs<'_>) -> PyResult<Params> {
    let e = crate::err;
    let mut p = Params::default();
    if let Some(v) = kw.take("crop") {
        let text = match v.extract::<String>() {
            Ok(s) => s,
            Err(_) => match v.extract::<[u32; 4]>() {
                Ok(b) => format!("{},{},{},{}", b[0], b[1], b[2], b[3]),
                Err(_) => return Err(bad("crop", "\"auto\", \"x0,y0,x1,y1\" or 4 integers", &v)),
            },
        };
        p.crop = CropMode::parse(&text).map_err(e)?;
    }
    if let Some(v) = kw.f64("inset_frac")? {
        p.crop_params.inset_frac = v;
    }
    if let Some(v) = kw.f64("sigma")? {
        p.blur.sigma_px = v;
    }
    if let Some(v) = kw.str("channel")? {
        p.channel = Channel::parse(&v).map_err(e)?;
    }
    if let Some(v) = kw.small("threshold", 255)? {
        p.segment.level = Level::Fixed(v as u8);
    }
    if let Some(v) = kw.str("polarity")? {
        p.segment.polarity = Polarity::parse(&v).map_err(e)?;
    }
    if let Some(v) = kw.small("morph_radius", 255)? {
        p.morph.radius_px = v as u8;
    }
    if let Some(v) = kw.bool("no_fill_holes")? {
        p.morph.fill_holes = !v;
    }
    if let Some(v) = kw.str("detrend")? {
        p.roughness.detrend = match v.as_str() {
            "none" => Detrend::None,
            "line" => Detrend::Line,
            other => {
                return Err(crate::error(format!(
                    "detrend: `{other}` is not one of none, line"
                )))
            }
        };
    }
    if let Some(v) = kw.str("edge")? {
        p.edge = Edge::parse(&v).map_err(e)?;
    }
    p.lambda_c_um = kw.f64("lambda_c_um")?;
    if let Some(v) = kw.f64("h3_tilt_deg")? {
        p.defects.h3_tilt_deg = v;
    }
    if let Some(v) = kw.f64("h2_height_um")? {
        p.defects.h2_height_um = v;
    }
    if let Some(v) = kw.f64("h2_max_width_um")? {
        p.defects.h2_max_width_um = v;
    }
    if let Some(v) = kw.f64("h1_drop_um")? {
        p.defects.h1_drop_um = v;
    }
    if let Some(v) = kw.take("flat_field") {
        p.flat_field.enabled = match (v.extract::<bool>(), v.extract::<String>()) {
            (Ok(b), _) => b,
            (_, Ok(s)) if s == "on" => true,
            (_, Ok(s)) if s == "off" => false,
            (_, Ok(other)) => {
                return Err(crate::error(format!(
                    "flat_field: `{other}` is not one of on, off"
                )))
            }
            _ => return Err(bad("flat_field", "\"on\", \"off\", True or False", &v)),
        };
    }
    if let Some(v) = kw.small("threshold_bands", u32::MAX as u64)? {
        p.segment.band_px = v as u32;
    }
    if let Some(v) = kw.f64("hysteresis")? {
        p.segment.hysteresis = v;
    }
    if let Some(v) = kw.f64("qc_warn_contrast")? {
        p.qc.warn_contrast_de = v;
    }
    if let Some(v) = kw.f64("qc_fail_contrast")? {
        p.qc.fail_contrast_de = v;
    }
    p.validate().map_err(e)?;
    Ok(p)
}
