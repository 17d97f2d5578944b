"""cutface from Python: score cut faces of crop stalks, compare tool groups, render DEM
particle files into sections and hold models against measurements.

Every function makes the library calls the matching ``cutface`` command makes, so its figures
equal the command's (``docs/python.md``). Tables come back as pandas DataFrames when pandas is
installed (``as_frame=False`` gives a list of dicts, as does a machine without pandas). Errors
raise :class:`cutface.Error` (a ``ValueError``) with the command's one-line message.

Example::

    import cutface
    r = cutface.score("fixtures/sections/modular/modu_001_dark_ra_2_64px.jpg", um_per_px=7.5)
    r["ra_c_um"], r["profile"]["height_px"]
"""

import os

import numpy as np

from . import _native
from ._native import SECTION_PARAMS, Error, __version__

try:  # pandas is optional: without it tables are lists of dicts.
    import pandas as _pd
except ImportError:  # pragma: no cover - exercised on machines without pandas
    _pd = None

__all__ = [
    "Error",
    "SECTION_PARAMS",
    "__version__",
    "compare",
    "load_image",
    "render",
    "score",
    "score_folder",
    "validate",
]


def _frame(rows, as_frame):
    """A table (list of dicts in column order) as a DataFrame, or as it is."""
    if as_frame is None:
        as_frame = _pd is not None
    if not as_frame:
        return rows
    if _pd is None:
        raise ImportError("as_frame=True needs pandas (pip install pandas)")
    columns = list(rows[0]) if rows else None
    return _pd.DataFrame.from_records(rows, columns=columns)


def _profile(arrays):
    """The profile's arrays as one numpy record array (one record per crop column)."""
    if arrays is None:
        return None
    names = list(arrays)
    return np.rec.fromarrays([arrays[n] for n in names], names=names)


def _cell(v):
    if v is None:
        return None
    if isinstance(v, np.generic):
        v = v.item()
    if isinstance(v, float) and v != v:
        return None
    if _pd is not None and (v is _pd.NA or v is _pd.NaT):
        return None
    return v


def _table_arg(table):
    """A path to a CSV file (read by the library, as the command reads it), or columns and
    rows of plain Python values from a DataFrame or a list of dicts."""
    if isinstance(table, (str, os.PathLike)):
        return os.fspath(table)
    if _pd is not None and isinstance(table, _pd.DataFrame):
        columns = [str(c) for c in table.columns]
        rows = [[_cell(v) for v in r] for r in table.itertuples(index=False, name=None)]
        return (columns, rows)
    if isinstance(table, (list, tuple)) and all(isinstance(r, dict) for r in table):
        columns = []
        for r in table:
            columns.extend(str(k) for k in r if str(k) not in columns)
        rows = [[_cell(r.get(c)) for c in columns] for r in table]
        return (columns, rows)
    raise TypeError(
        "expected a CSV path, a pandas DataFrame or a list of dicts, got "
        + type(table).__name__
    )


def score(image, um_per_px=None, **section_params):
    """Scores one section, as ``cutface score FILE`` scores it.

    ``image`` is a file path (decoded by the library's loader, with its checks) or a numpy
    uint8 array, H×W×3 (RGB) or H×W (gray); an array's row is named by ``sample=`` (default
    ``"array"``) and its ``path`` is ``None`` (an empty cell). ``um_per_px`` is the calibration (µm columns are
    ``None`` without it). ``section_params`` are the section flags of ``cutface score``
    without their dashes (``cutface.SECTION_PARAMS``: ``crop``, ``sigma``, ``channel``,
    ``edge``, ``morph_radius``, ...).

    Returns the scores-table row as a dict (the CSV's column names, typed as in ``--json``)
    plus ``profile``: a numpy record array with the ``--profiles`` CSV columns (``column``,
    ``x_px``, ``x_um``, ``height_px``, ``height_um``, ``valid``, ``mean_px``, ``mean_um``,
    ``row_px``; NaN where the CSV cell is empty). A section that cannot be scored raises
    :class:`Error`; a row failed by a quality check is returned (``status == "failed"``).
    """
    if isinstance(image, np.ndarray):
        if image.dtype != np.uint8:
            raise Error(f"image array: expected dtype uint8, got {image.dtype}")
        row = _native.score_array(np.ascontiguousarray(image), um_per_px, **section_params)
    elif isinstance(image, (str, os.PathLike)):
        row = _native.score_path(os.fspath(image), um_per_px, **section_params)
    else:
        raise TypeError(
            "score() takes a file path or a numpy uint8 array, got " + type(image).__name__
        )
    row["profile"] = _profile(row["profile"])
    return row


def load_image(path):
    """The pixels of an image file as ``cutface score`` decodes it, as an H×W×3 uint8 array
    (8-bit RGB: a 16-bit or RGBA file is converted)."""
    return _native.load_image(os.fspath(path))


def _paths(p):
    if p is None:
        return []
    if isinstance(p, (str, os.PathLike)):
        return [os.fspath(p)]
    return [os.fspath(x) for x in p]


def score_folder(folder=None, manifest=None, *, as_frame=None, **options):
    """Scores folders of photos into the scores table, as
    ``cutface score FOLDER --manifest MANIFEST ...`` does (failed rows included).

    ``folder``: a folder, an image file, or a list of them (searched recursively for png,
    jpg/jpeg, tif/tiff, bmp); ``None`` scores the manifest's paths. ``manifest``: a manifest
    CSV or a list of them (read as one). ``options``: ``um_per_px``, ``threads``,
    ``follow_links``, ``max_pixels``, ``max_decode_bytes``, ``memory_budget_mb`` and the
    section parameters of :func:`score`. Returns a DataFrame (a list of dicts without pandas
    or with ``as_frame=False``). The command's warnings about the manifest (images it does not
    list, rows naming files not scored) are issued as :class:`UserWarning`.
    """
    rows = _native.score_folder(_paths(folder), _paths(manifest), **options)
    return _frame(rows, as_frame)


def compare(table, by="tool", metric=None, **options):
    """The statistics of ``cutface compare TABLE --by BY --metric METRIC --json FILE``, as
    the JSON report's dict (groups, summaries, tests, effect sizes, failure rates, notes).

    ``table``: a DataFrame, a list of dicts (e.g. :func:`score_folder`'s) or a CSV path. ``by``
    and ``metric`` take a name or a list of names; ``metric=None`` is the command's default
    (``ra_c_um``, or ``ra_c_px`` without a calibration). ``options``: ``reference``,
    ``all_pairs``, ``where`` (a filter or a list of them, e.g. ``"qc == ok"``), ``unit``,
    ``resamples``, ``seed``, ``exclude_qc``.
    """
    return _native.compare(_table_arg(table), by=by, metric=metric, **options)


def render(particle_file, *, as_frame=None, **options):
    """Renders and scores one DEM particle file, as ``cutface render FILE`` does.

    ``options``: the flags of ``cutface render`` without dashes (``um_per_px`` (default 5),
    ``azimuths`` (a number or a list), ``timestep``, ``format``, ``bonds``, ``bond_columns``,
    ``columns``, ``length_unit``, ``axis``, ``base``, ``loose``, ``gap_tol``, ``clamp_depth``,
    ``appearance``, ``seed``, ``plate``) and the section parameters of :func:`score`.

    Returns ``{"scores": table, "images": {sample: array}}``: the scores rows (``source =
    dem``; a DataFrame or a list of dicts) and each rendered section as an H×W×3 uint8 array
    (what ``--images`` writes as PNG). A file that cannot be read gives a failed row, as in
    the command.
    """
    rows, images = _native.render(os.fspath(particle_file), **options)
    return {"scores": _frame(rows, as_frame), "images": images}


def validate(measured, model="analytic", **options):
    """Holds a model against measurements, as
    ``cutface validate --measured MEASURED --model MODEL --json`` does; returns the report
    as a dict.

    ``measured``: a DataFrame, a list of dicts or a CSV path. ``model``: a model TOML file,
    ``"analytic"`` or ``"table:FILE"``. ``options``: the flags of ``cutface validate``
    without dashes — ``with_`` (``--with``; a name or a list), ``effects``, ``candidate``,
    ``no_search``, ``condition``, ``covariate``, ``observable``, ``where``, ``folds``,
    ``level``, ``seed``, ``sigma_rel``, ``sigma_abs``, ``relations`` (a CSV path of
    inequality observations), ``cache`` (a DEM model's run cache folder) and ``probe``
    (unmeasured conditions, as ``measured``: where the first candidate and its rivals are
    predicted, under ``report["candidates"]["probes"]``) — and ``out``: a folder for the
    command's files (plots in ``plot_format``, ``"png"`` or ``"svg"``, unless ``no_plots``;
    ``history.jsonl`` unless ``no_history``; ``report.json``); without ``out`` nothing is
    written.
    """
    if "with" in options:
        options["with_"] = options.pop("with")
    if options.get("probe") is not None:
        options["probe"] = _table_arg(options["probe"])
    for key in ("relations", "cache"):
        if options.get(key) is not None:
            options[key] = os.fspath(options[key])
    if "out" in options and options["out"] is not None:
        options["out"] = os.fspath(options["out"])
    return _native.validate(_table_arg(measured), os.fspath(model), **options)
