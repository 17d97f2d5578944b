//! `cutface._native`: the Python bindings of the cutface library (PyO3, numpy through
//! `ndarray`). Each function makes the library calls the matching `cutface` command makes, so
//! its figures equal the command's; the thin Python layer (`python/cutface/__init__.py`) turns
//! tables into pandas DataFrames. Errors are `cutface.Error` (a `ValueError`) with the
//! library's one-line message; a panic inside the library becomes one too, never a crash.

mod compare;
mod convert;
mod params;
mod render;
mod score;
mod validate;

use pyo3::prelude::*;

pyo3::create_exception!(
    cutface,
    Error,
    pyo3::exceptions::PyValueError,
    "A cutface error: bad input, a file that cannot be read or scored, an invalid parameter. \
     The message is the one line the `cutface` command prints."
);

/// Longest error message, as the command prints it (`src/main.rs`): the rest is counted, not
/// shown (a 1 MB token in a file must not become a 1 MB message).
const MAX_ERROR_CHARS: usize = 600;

/// A message as a [`Error`], clipped as the command clips it.
pub(crate) fn error(msg: impl Into<String>) -> PyErr {
    Error::new_err(cutface::error::clip_line(&msg.into(), MAX_ERROR_CHARS))
}

/// A library error as a Python exception.
pub(crate) fn err(e: impl std::fmt::Display) -> PyErr {
    error(e.to_string())
}

/// Runs `f` with the GIL released; a panic in it becomes a [`Error`] naming it a bug.
pub(crate) fn detached<T: Send>(
    py: Python<'_>,
    f: impl FnOnce() -> Result<T, String> + Send,
) -> PyResult<T> {
    py.detach(|| {
        std::panic::catch_unwind(std::panic::AssertUnwindSafe(f)).unwrap_or_else(|p| {
            Err(format!(
                "internal error (a bug, please report it): {}",
                cutface::batch::panic_text(&p)
            ))
        })
    })
    .map_err(error)
}

#[pymodule]
fn _native(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("Error", m.py().get_type::<Error>())?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add("SECTION_PARAMS", params::SECTION_KEYS.to_vec())?;
    m.add_function(wrap_pyfunction!(score::score_path, m)?)?;
    m.add_function(wrap_pyfunction!(score::score_array, m)?)?;
    m.add_function(wrap_pyfunction!(score::load_image, m)?)?;
    m.add_function(wrap_pyfunction!(score::score_folder, m)?)?;
    m.add_function(wrap_pyfunction!(compare::compare, m)?)?;
    m.add_function(wrap_pyfunction!(render::render, m)?)?;
    m.add_function(wrap_pyfunction!(validate::validate, m)?)?;
    Ok(())
}
