"""The Python package against the `cutface` command on the shipped fixtures: every function
must give the command's figures (the same library calls), and its errors the command's
messages.

The command is `$CUTFACE_BIN`, else `target/release/cutface` (under `$CARGO_TARGET_DIR` when
set), else `cargo run --release --`. The tests run from the repository root, so paths in the
tables read alike.
"""

import csv
import json
import math
import os
import struct
import subprocess
import zlib
from pathlib import Path

import numpy as np
import pytest

import cutface

ROOT = Path(__file__).resolve().parents[2]
SECTION = "fixtures/sections/modular/modu_001_dark_ra_2_64px.jpg"
MANIFEST = "fixtures/sections/manifest.csv"

try:
    import pandas as pd
except ImportError:  # pragma: no cover
    pd = None


def cutface_cmd():
    if os.environ.get("CUTFACE_BIN"):
        return [os.environ["CUTFACE_BIN"]]
    target = Path(os.environ.get("CARGO_TARGET_DIR") or ROOT / "target")
    if not target.is_absolute():
        target = ROOT / target
    exe = target / "release" / "cutface"
    if exe.exists():
        return [str(exe)]
    return ["cargo", "run", "--release", "--quiet", "--manifest-path", str(ROOT / "Cargo.toml"), "--"]


def cli(*args, ok=True):
    """Runs the command from the repository root; returns (exit code, stdout, stderr)."""
    p = subprocess.run(
        cutface_cmd() + [str(a) for a in args], cwd=ROOT, capture_output=True, text=True
    )
    if ok:
        assert p.returncode == 0, p.stderr
    return p.returncode, p.stdout, p.stderr


@pytest.fixture(autouse=True)
def at_root(monkeypatch):
    monkeypatch.chdir(ROOT)


def same(a, b, path="", rel=1e-12):
    """Deep equality; floats equal to `rel` relative (they are expected to be identical)."""
    if isinstance(a, float) and isinstance(b, float):
        assert math.isclose(a, b, rel_tol=rel, abs_tol=0.0) or (a != a and b != b), (path, a, b)
    elif isinstance(a, dict) and isinstance(b, dict):
        assert list(sorted(a)) == list(sorted(b)), (path, sorted(set(a) ^ set(b)))
        for k in a:
            same(a[k], b[k], f"{path}.{k}", rel)
    elif isinstance(a, list) and isinstance(b, list):
        assert len(a) == len(b), (path, len(a), len(b))
        for i, (x, y) in enumerate(zip(a, b)):
            same(x, y, f"{path}[{i}]", rel)
    else:
        assert a == b and type(a) is type(b), (path, a, b)


def write_png(path, pixels):
    """A minimal PNG writer (no imaging library needed): H×W×3 as RGB, H×W as gray."""
    h, w = pixels.shape[:2]
    raw = b"".join(b"\x00" + pixels[y].tobytes() for y in range(h))

    def chunk(kind, data):
        crc = zlib.crc32(kind + data) & 0xFFFFFFFF
        return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", crc)

    ihdr = struct.pack(">IIBBBBB", w, h, 8, 2 if pixels.ndim == 3 else 0, 0, 0, 0)
    Path(path).write_bytes(
        b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", ihdr) + chunk(b"IDAT", zlib.compress(raw)) + chunk(b"IEND", b"")
    )


def without(d, *keys):
    return {k: v for k, v in d.items() if k not in keys}


# --- score -------------------------------------------------------------------------------


def test_score_equals_cli_row(tmp_path):
    cli("score", SECTION, "--um-per-px", "7.5", "--json", tmp_path / "s.json", "--out", tmp_path / "s.csv", "--quiet")
    want = json.loads((tmp_path / "s.json").read_text())[0]
    got = cutface.score(SECTION, um_per_px=7.5)
    same(without(got, "profile"), want)
    assert list(without(got, "profile")) == (tmp_path / "s.csv").read_text().splitlines()[0].split(",")
    assert got["status"] == "ok" and got["ra_c_um"] > 0


def test_score_section_params_equal_cli_flags(tmp_path):
    flags = ["--edge", "pixel", "--sigma", "3", "--channel", "gray", "--morph-radius", "2", "--flat-field", "off"]
    cli("score", SECTION, *flags, "--json", tmp_path / "s.json", "--quiet")
    want = json.loads((tmp_path / "s.json").read_text())[0]
    got = cutface.score(SECTION, edge="pixel", sigma=3, channel="gray", morph_radius=2, flat_field=False)
    same(without(got, "profile"), want)
    assert got["channel"] == "gray"
    # A crop box as four integers is the flag's x0,y0,x1,y1; flat_field takes "on"/"off" too.
    cli("score", SECTION, "--crop", "300,200,850,400", "--flat-field", "on", "--json", tmp_path / "c.json", "--quiet")
    want = json.loads((tmp_path / "c.json").read_text())[0]
    got = cutface.score(SECTION, crop=[300, 200, 850, 400], flat_field="on")
    same(without(got, "profile"), want)
    assert (got["crop_x0"], got["crop_y0"], got["crop_x1"], got["crop_y1"]) == (300, 200, 850, 400)


def test_profile_equals_cli_profiles_csv(tmp_path):
    cli("score", SECTION, "--um-per-px", "7.5", "--profiles", tmp_path / "prof", "--out", tmp_path / "s.csv", "--quiet")
    (csv_file,) = (tmp_path / "prof").iterdir()
    lines = csv_file.read_text().splitlines()
    header = lines[0].split(",")
    prof = cutface.score(SECTION, um_per_px=7.5)["profile"]
    assert list(prof.dtype.names) == header
    assert len(prof) == len(lines) - 1
    for line, rec in zip(lines[1:], prof):
        for name, cell in zip(header, line.split(",")):
            v = rec[name]
            if name == "valid":
                assert bool(v) == (cell == "true")
            elif cell == "":
                assert math.isnan(v), (name, v)
            else:
                assert float(v) == float(cell), (name, v, cell)


def test_array_input_equals_png_file(tmp_path):
    rgb = cutface.load_image(SECTION)
    assert rgb.dtype == np.uint8 and rgb.ndim == 3 and rgb.shape[2] == 3
    png = tmp_path / "section.png"
    write_png(png, rgb)
    from_file = cutface.score(str(png), um_per_px=7.5)
    from_array = cutface.score(rgb, um_per_px=7.5, sample="section")
    same(without(from_array, "profile", "path"), without(from_file, "profile", "path"))
    assert from_array["path"] is None  # an empty cell, as in --json
    for name in from_file["profile"].dtype.names:
        np.testing.assert_array_equal(from_array["profile"][name], from_file["profile"][name])
    # The decoded JPEG as an array scores as the JPEG does.
    same(
        without(cutface.score(rgb), "profile", "path", "sample"),
        without(cutface.score(SECTION), "profile", "path", "sample"),
    )


def cli_row(tmp_path, image, *flags):
    """The command's JSON row for one image file (its outputs named after the image)."""
    out = tmp_path / Path(image).stem
    cli("score", image, *flags, "--json", f"{out}.json", "--out", f"{out}.csv", "--quiet")
    return json.loads(Path(f"{out}.json").read_text())[0]


def test_gray_and_strided_arrays_equal_cli_on_their_png(tmp_path):
    rgb = cutface.load_image(SECTION)
    # A gray array scores as the command scores the same pixels in a gray PNG.
    gray = np.ascontiguousarray(rgb[:, :, 1])
    write_png(tmp_path / "gray.png", gray)
    want = cli_row(tmp_path, tmp_path / "gray.png", "--channel", "gray")
    got = cutface.score(gray, channel="gray", sample="gray")
    same(without(got, "profile", "path"), without(want, "path"))
    assert got["channel"] == "gray" and got["width_px"] == rgb.shape[1]
    # A strided view (mirrored columns) is read as the values it shows.
    flipped = rgb[:, ::-1, :]
    assert not flipped.flags["C_CONTIGUOUS"]
    write_png(tmp_path / "flipped.png", flipped)
    want = cli_row(tmp_path, tmp_path / "flipped.png", "--um-per-px", "7.5")
    got = cutface.score(flipped, um_per_px=7.5, sample="flipped")
    same(without(got, "profile", "path"), without(want, "path"))


def test_qc_failed_section_is_returned_as_the_cli_row(tmp_path):
    """A section the quality check fails is a row (`status == "failed"`), not an exception."""
    flags = ["--qc-fail-contrast", "500", "--qc-warn-contrast", "600"]
    code, _, _ = cli("score", SECTION, *flags, "--json", tmp_path / "s.json", "--out", tmp_path / "s.csv", ok=False)
    assert code == 1
    want = json.loads((tmp_path / "s.json").read_text())[0]
    got = cutface.score(SECTION, qc_fail_contrast=500, qc_warn_contrast=600)
    same(without(got, "profile"), want)
    assert got["status"] == "failed" and got["error"].startswith("qc failed: ")


def test_bad_arrays_raise():
    rgb = cutface.load_image(SECTION)
    with pytest.raises(cutface.Error, match="dtype uint8"):
        cutface.score(rgb.astype(np.float32))
    with pytest.raises(cutface.Error, match=r"expected shape \(height, width, 3\) or \(height, width\), got \[10, 10, 4\]"):
        cutface.score(np.zeros((10, 10, 4), np.uint8))
    with pytest.raises(TypeError, match="file path or a numpy uint8 array"):
        cutface.score(3.5)


# --- errors ------------------------------------------------------------------------------


def test_missing_file_raises_the_cli_message():
    code, _, err = cli("score", "fixtures/sections/nope.jpg", ok=False)
    assert code == 1
    with pytest.raises(cutface.Error) as e:
        cutface.score("fixtures/sections/nope.jpg")
    assert str(e.value) == "fixtures/sections/nope.jpg: no such file or directory"
    assert f"failed: {e.value}" in err
    assert isinstance(e.value, ValueError)


def test_truncated_jpeg_raises_the_cli_message(tmp_path):
    bad = tmp_path / "cut.jpg"
    data = (ROOT / SECTION).read_bytes()
    bad.write_bytes(data[: len(data) // 2])
    _, _, err = cli("score", bad, ok=False)
    with pytest.raises(cutface.Error) as e:
        cutface.score(bad)
    assert f"failed: {e.value}" in err
    assert str(bad) in str(e.value)


def test_bad_value_raises_the_cli_message():
    _, _, err = cli("score", SECTION, "--channel", "purple", ok=False)
    with pytest.raises(cutface.Error) as e:
        cutface.score(SECTION, channel="purple")
    assert err.strip() == f"cutface: error: {e.value}"


def test_bad_keyword_names_it():
    with pytest.raises(cutface.Error, match="unknown keyword argument `colour`"):
        cutface.score(SECTION, colour="gray")
    with pytest.raises(ValueError, match="`sigma`: expected a number"):
        cutface.score(SECTION, sigma="wide")
    with pytest.raises(cutface.Error, match="um_per_px must be a positive number"):
        cutface.score(SECTION, um_per_px=-1)


# --- score_folder ------------------------------------------------------------------------


@pytest.fixture(scope="module")
def folder_scores(tmp_path_factory):
    """The CLI's scores of the shipped sections with their manifest: (csv path, JSON rows)."""
    d = tmp_path_factory.mktemp("scores")
    os.chdir(ROOT)
    cli("score", "--manifest", MANIFEST, "--out", d / "scores.csv", "--json", d / "scores.json", "--quiet")
    return d / "scores.csv", json.loads((d / "scores.json").read_text())


def test_score_folder_equals_cli_table(folder_scores):
    csv_file, want = folder_scores
    got = cutface.score_folder(manifest=MANIFEST, as_frame=False)
    same(got, want)
    assert list(got[0]) == csv_file.read_text().splitlines()[0].split(",")
    assert len(got) == 16


def test_score_folder_of_a_folder_equals_cli(tmp_path):
    folder = "fixtures/sections/modular"
    cli("score", folder, "--um-per-px", "7.5", "--json", tmp_path / "s.json", "--out", tmp_path / "s.csv", "--quiet")
    want = json.loads((tmp_path / "s.json").read_text())
    same(cutface.score_folder(folder, um_per_px=7.5, as_frame=False), want)


def test_score_folder_warns_as_the_cli(tmp_path):
    """Two listed images, one image not listed, one row naming a missing file."""
    header, *rows = (ROOT / MANIFEST).read_text().splitlines()
    listed = []
    for line in rows[:2]:
        path, rest = line.split(",", 1)
        src = ROOT / "fixtures/sections" / path
        (tmp_path / src.name).write_bytes(src.read_bytes())
        listed.append(f"{src.name},{rest}")
    listed.append("missing.jpg," + rows[2].split(",", 1)[1])
    m = tmp_path / "manifest.csv"
    m.write_text("\n".join([header] + listed) + "\n")
    (tmp_path / "extra.jpg").write_bytes((ROOT / SECTION).read_bytes())
    _, _, err = cli("score", tmp_path, "--manifest", m, "--out", tmp_path / "s.csv", ok=False)
    with pytest.warns(UserWarning) as w:
        rows = cutface.score_folder(tmp_path, manifest=m, as_frame=False)
    got = [str(x.message) for x in w]
    assert got == [l.removeprefix("cutface: warning: ") for l in err.splitlines() if "warning" in l]
    assert len(got) == 2 and len(rows) == 3


@pytest.mark.skipif(pd is None, reason="pandas not installed")
def test_score_folder_dataframe(folder_scores):
    csv_file, want = folder_scores
    df = cutface.score_folder(manifest=MANIFEST)
    assert isinstance(df, pd.DataFrame)
    assert list(df.columns) == csv_file.read_text().splitlines()[0].split(",")
    assert df["ra_c_um"].tolist() == [r["ra_c_um"] for r in want]


# --- compare -----------------------------------------------------------------------------


def test_compare_equals_cli_json(folder_scores, tmp_path):
    csv_file, rows = folder_scores
    cli("compare", csv_file, "--by", "tool", "--metric", "ra_c_um", "--json", tmp_path / "c.json", "--quiet")
    want = json.loads((tmp_path / "c.json").read_text())
    same(cutface.compare(str(csv_file), by="tool", metric="ra_c_um"), want)
    # A table in memory has no file to name; every figure is the same.
    from_rows = cutface.compare(rows, by="tool", metric="ra_c_um")
    assert from_rows["table"] is None
    same(without(from_rows, "table"), without(want, "table"))
    if pd is not None:
        from_frame = cutface.compare(cutface.score_folder(manifest=MANIFEST), by="tool", metric="ra_c_um")
        same(without(from_frame, "table"), without(want, "table"))


def test_compare_options_equal_cli(folder_scores, tmp_path):
    csv_file, rows = folder_scores
    cli(
        "compare", csv_file, "--metric", "ra_c_px", "--metric", "rq_um", "--unit", "none",
        "--where", "qc == ok", "--resamples", "2000", "--seed", "7", "--json", tmp_path / "c.json", "--quiet",
    )
    want = json.loads((tmp_path / "c.json").read_text())
    got = cutface.compare(rows, metric=["ra_c_px", "rq_um"], unit="none", where="qc == ok", resamples=2000, seed=7)
    same(without(got, "table"), without(want, "table"))


def test_compare_errors_are_the_cli_messages(folder_scores):
    csv_file, rows = folder_scores
    _, _, err = cli("compare", csv_file, "--by", "blade", ok=False)
    with pytest.raises(cutface.Error) as e:
        cutface.compare(str(csv_file), by="blade")
    assert err.strip() == f"cutface: error: {e.value}"
    with pytest.raises(cutface.Error, match="unknown keyword argument `group`"):
        cutface.compare(rows, group="tool")


# --- render ------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def particles(tmp_path_factory):
    """The particle dump of the shipped small shear test (fixtures/scenarios/shear_small.toml)."""
    d = tmp_path_factory.mktemp("sim")
    os.chdir(ROOT)
    cli("simulate", "--config", "fixtures/scenarios/shear_small.toml", "--out", d)
    return d


def test_render_equals_cli(particles, tmp_path):
    dump, bonds = particles / "particles.dump", particles / "bonds.dump"
    args = ["--bonds", bonds, "--axis", "z", "--um-per-px", "5", "--azimuths", "0,90"]
    cli("render", dump, *args, "--json", tmp_path / "r.json", "--out", tmp_path / "r.csv", "--images", tmp_path / "img")
    want = json.loads((tmp_path / "r.json").read_text())
    got = cutface.render(dump, bonds=str(bonds), axis="z", um_per_px=5, azimuths=[0, 90], as_frame=False)
    same(got["scores"], want)
    assert [r["sample"] for r in want] == list(got["images"])
    for name, img in got["images"].items():
        png = tmp_path / "img" / f"{name}.png"
        assert png.exists()
        np.testing.assert_array_equal(img, cutface.load_image(png))


def test_render_failed_file_is_a_failed_row(tmp_path):
    bad = tmp_path / "bad.dump"
    bad.write_text("ITEM: TIMESTEP\nnot a number\n")
    code, _, _ = cli("render", bad, "--json", tmp_path / "r.json", "--out", tmp_path / "r.csv", ok=False)
    assert code == 1
    want = json.loads((tmp_path / "r.json").read_text())
    got = cutface.render(bad, as_frame=False)
    same(got["scores"], want)
    assert got["scores"][0]["status"] == "failed" and got["images"] == {}
    with pytest.raises(cutface.Error, match="`plate`"):
        cutface.render(bad, plate="grey")


# --- validate ----------------------------------------------------------------------------

BENCH = "fixtures/validate/bench.csv"
MODEL = "fixtures/validate/model.toml"
EFFECTS = "fixtures/validate/effects.toml"


def test_validate_equals_cli_json(tmp_path):
    _, out, _ = cli(
        "validate", "--measured", BENCH, "--model", MODEL, "--effects", EFFECTS,
        "--with", "rate_strengthening", "--out", tmp_path / "v", "--json", "--no-plots", "--no-history",
    )
    want = json.loads(out)
    got = cutface.validate(BENCH, MODEL, effects=EFFECTS, with_="rate_strengthening")
    same(got, want)
    if pd is not None:
        from_frame = cutface.validate(pd.read_csv(BENCH), MODEL, effects=EFFECTS, with_="rate_strengthening")
        same(without(from_frame, "measured"), without(want, "measured"))


def test_validate_writes_the_cli_files(tmp_path):
    """With `out`, the command's files: the same report, history and plot bytes (only the
    folder in the plot paths and the history's clock time differ)."""
    _, text, _ = cli("validate", "--measured", BENCH, "--model", MODEL, "--effects", EFFECTS,
                     "--out", tmp_path / "cli", "--json")
    want = json.loads(text)
    out = tmp_path / "py"
    r = cutface.validate(BENCH, MODEL, effects=[EFFECTS], out=out)
    same(json.loads((out / "report.json").read_text()), r)
    assert r["history_entry"]["run"] == 1
    assert [Path(p).name for p in r["plots"]] == [Path(p).name for p in want["plots"]]
    assert r["plots"] and all(p.startswith(str(out)) for p in r["plots"])
    for p in want["plots"]:
        assert (out / Path(p).name).read_bytes() == Path(p).read_bytes(), p
    same(without(r, "plots", "history_entry"), without(want, "plots", "history_entry"))
    same(without(r["history_entry"], "time"), without(want["history_entry"], "time"))
    (got_line,) = (out / "history.jsonl").read_text().splitlines()
    (want_line,) = (tmp_path / "cli" / "history.jsonl").read_text().splitlines()
    same(without(json.loads(got_line), "time"), without(json.loads(want_line), "time"))


def test_validate_probe_equals_cli_and_names_where_rivals_part(tmp_path):
    """Forces softened linearly with temperature (1 - 0.012 (T - 20)) over the bench's
    12-30 °C: a linear and an exponential softening both fit and are not told apart; the
    probe at 25, 50 and 80 °C is as `--probe` reports it, and 80 °C parts them most (by hand:
    the fitted 1 - 60c against exp(60b), c ≈ -b ≈ 0.012: about 0.30 against 0.49)."""
    rows = list(csv.DictReader(open(ROOT / BENCH)))
    for r in rows:
        if r["status"] == "ok":
            f = 1 - 0.012 * (float(r["temperature_c"]) - 20)
            for k in ("peak_radial_n", "peak_tangential_n", "peak_resultant_n"):
                r[k] = repr(float(r[k]) * f)
    warm, probe, eff = tmp_path / "warm.csv", tmp_path / "probe.csv", tmp_path / "soft.toml"
    for path, table in ((warm, rows), (probe, [dict(rows[0], temperature_c=t) for t in ("25", "50", "80")])):
        with open(path, "w", newline="") as f:
            w = csv.DictWriter(f, fieldnames=list(rows[0]))
            w.writeheader()
            w.writerows(table)
    eff.write_text(
        '[effect.linear_softening]\nfactor = "1 - c * (temperature_c - 20)"\n'
        'params.c = { value = 0, lo = -0.04, hi = 0.04 }\n'
        '[effect.exp_softening]\nfactor = "exp(b * (temperature_c - 20))"\n'
        'params.b = { value = 0, lo = -0.2, hi = 0.2 }\n'
    )
    flags = dict(effects=eff, with_=["rate_strengthening", "edge_wear"],
                 candidate=["linear_softening", "exp_softening"])
    _, out, _ = cli(
        "validate", "--measured", warm, "--model", MODEL, "--effects", eff,
        "--with", "rate_strengthening", "--with", "edge_wear", "--candidate", "linear_softening",
        "--candidate", "exp_softening", "--probe", probe, "--out", tmp_path / "v", "--json",
        "--no-plots", "--no-history",
    )
    want = json.loads(out)
    got = cutface.validate(warm, MODEL, effects=str(eff), with_=flags["with_"],
                           candidate=flags["candidate"], probe=probe)
    same(got, want)
    probes = got["candidates"]["probes"]
    assert len(probes) == 9, probes
    assert all("temperature_c=80" in p["condition"] and p["z"] > 10 for p in probes[:3]), probes[:3]
    fitted = {k["name"]: {q["name"]: q["value"] for q in k["params"]} for k in got["candidates"]["ranking"]}
    c, b = fitted["linear_softening"]["c"], fitted["exp_softening"]["b"]
    assert abs(c - 0.012) < 0.001 and abs(b + 0.012) < 0.001, (c, b)
    for p in probes[:3]:
        # The strengths refitted with each effect differ by a little: 3 %.
        assert math.isclose(p["first_value"] / p["rival_value"], (1 - 60 * c) / math.exp(60 * b), rel_tol=0.03), p
    if pd is not None:
        from_frame = cutface.validate(warm, MODEL, effects=str(eff), with_=flags["with_"],
                                      candidate=flags["candidate"], probe=pd.read_csv(probe))
        same(from_frame["candidates"]["probes"], probes)
    with pytest.raises(cutface.Error, match="temperature_c|tool"):
        cutface.validate(warm, MODEL, effects=str(eff), with_=flags["with_"],
                         candidate=flags["candidate"], probe=[{"temperature_c": 80}])


def test_validate_errors_are_the_cli_messages(tmp_path):
    _, _, err = cli("validate", "--measured", BENCH, "--model", MODEL, "--with", "no_such_effect",
                    "--out", tmp_path / "v", ok=False)
    with pytest.raises(cutface.Error) as e:
        cutface.validate(BENCH, MODEL, with_="no_such_effect")
    assert str(e.value).replace("with_", "--with") in err
    with pytest.raises(cutface.Error, match="folds: needs at least 2"):
        cutface.validate(BENCH, MODEL, folds=1)
