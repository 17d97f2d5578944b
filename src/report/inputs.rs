//! Reading the report's inputs: each path's kind is told from its content (a scores table, a
//! `compare` JSON, a `validate` folder, a sweep folder or its `results.csv`), every file read is
//! hashed (SHA-256, FIPS 180-4) for the provenance block, and overlays are embedded as a
//! downscaled PNG thumbnail plus a full-size JPEG.

use crate::error::{Error, Result};
use crate::table::Table;
use sha2::{Digest, Sha256};
use std::path::{Path, PathBuf};

/// Width of a gallery thumbnail (px).
pub const THUMB_W: u32 = 240;
/// Widest full-size overlay embedded (px); wider overlays are downscaled to it.
pub const FULL_W: u32 = 1600;

/// One overlay, ready to embed.
#[derive(Debug, Clone)]
pub struct Overlay {
    /// Thumbnail, PNG, [`THUMB_W`] wide.
    pub thumb_png: Vec<u8>,
    /// The overlay at full size (at most [`FULL_W`] wide), JPEG.
    pub full_jpeg: Vec<u8>,
}

/// A scores table (`cutface score` or `render`) and the overlays of its rows.
#[derive(Debug, Clone)]
pub struct Scores {
    /// Where it was read.
    pub path: PathBuf,
    /// The table.
    pub table: Table,
    /// Per row, its overlay when one was found (column `overlay`, else `overlays/<sample>.png`
    /// beside the table).
    pub overlays: Vec<Option<Overlay>>,
}

/// A figure file (PNG) found in a folder.
#[derive(Debug, Clone)]
pub struct Figure {
    /// Its path relative to the input folder.
    pub name: String,
    /// The PNG bytes.
    pub png: Vec<u8>,
}

/// A `cutface validate` folder: its history and plots.
#[derive(Debug, Clone)]
pub struct Validate {
    /// The folder.
    pub path: PathBuf,
    /// The runs of `history.jsonl`, in order.
    pub runs: Vec<serde_json::Value>,
    /// `history.png` and the `run*/` plots.
    pub figures: Vec<Figure>,
}

/// A sweep (`cutface simulate --sweep`): its results table and figures.
#[derive(Debug, Clone)]
pub struct Sweep {
    /// The folder.
    pub path: PathBuf,
    /// `results.csv`.
    pub results: Table,
    /// The PNG figures in the folder.
    pub figures: Vec<Figure>,
}

/// One input of the report.
#[derive(Debug, Clone)]
#[allow(clippy::large_enum_variant)]
pub enum Input {
    /// A scores table.
    Scores(Scores),
    /// A `compare --json` output.
    Compare {
        /// Where it was read.
        path: PathBuf,
        /// The JSON.
        json: serde_json::Value,
    },
    /// A validate folder.
    Validate(Validate),
    /// A sweep folder.
    Sweep(Sweep),
}

/// Every file read and its SHA-256 (hex), in reading order.
#[derive(Debug, Clone, Default)]
pub struct Hashes(pub Vec<(PathBuf, String)>);

impl Hashes {
    /// Reads `path` and records its hash.
    pub fn read(&mut self, path: &Path) -> Result<Vec<u8>> {
        let bytes = std::fs::read(path).map_err(|e| Error::io(path, e))?;
        let h = Sha256::digest(&bytes);
        let hex = h.iter().map(|b| format!("{b:02x}")).collect::<String>();
        self.0.push((path.to_path_buf(), hex));
        Ok(bytes)
    }
}

/// SHA-256 of `bytes`, hex.
pub fn sha256_hex(bytes: &[u8]) -> String {
    Sha256::digest(bytes)
        .iter()
        .map(|b| format!("{b:02x}"))
        .collect()
}

/// Reads `path` and tells its kind from its content.
///
/// A folder with `history.jsonl` is a validate folder, one with `results.csv` a sweep; a file
/// whose first non-blank byte is `{` is a compare JSON (keys `metrics` and `groups`); a CSV
/// with `sample` and `status` columns is a scores table, one with `run` and `fracture_mode` a
/// sweep's results.
pub fn load(path: &Path, hashes: &mut Hashes) -> Result<Input> {
    if path.is_dir() {
        if path.join("history.jsonl").is_file() {
            return load_validate(path, hashes).map(Input::Validate);
        }
        if path.join("results.csv").is_file() {
            return load_sweep(path, hashes).map(Input::Sweep);
        }
        return Err(Error::parse(
            path,
            None,
            "a folder with neither history.jsonl (a validate folder) nor results.csv (a sweep)",
        ));
    }
    let bytes = hashes.read(path)?;
    let first = bytes.iter().find(|b| !b.is_ascii_whitespace());
    if first == Some(&b'{') {
        let json: serde_json::Value = serde_json::from_slice(&bytes)
            .map_err(|e| Error::parse(path, Some(e.line()), format!("not JSON: {e}")))?;
        if json.get("metrics").is_some() && json.get("groups").is_some() {
            return Ok(Input::Compare {
                path: path.to_path_buf(),
                json,
            });
        }
        return Err(Error::parse(
            path,
            None,
            "JSON without `metrics` and `groups`: not a `cutface compare --json` output",
        ));
    }
    let table = Table::parse_csv(path, &bytes)?;
    if table.col("run").is_some() && table.col("fracture_mode").is_some() {
        let dir = path.parent().unwrap_or(Path::new("."));
        let figures = figures_in(dir, hashes)?;
        return Ok(Input::Sweep(Sweep {
            path: path.to_path_buf(),
            results: table,
            figures,
        }));
    }
    if table.col("sample").is_some() && table.col("status").is_some() {
        let overlays = load_overlays(path, &table, hashes)?;
        return Ok(Input::Scores(Scores {
            path: path.to_path_buf(),
            table,
            overlays,
        }));
    }
    Err(Error::parse(
        path,
        Some(1),
        "neither a scores table (columns sample, status) nor a sweep's results (run, fracture_mode)",
    ))
}

fn load_overlays(path: &Path, table: &Table, hashes: &mut Hashes) -> Result<Vec<Option<Overlay>>> {
    let dir = path.parent().unwrap_or(Path::new("."));
    let paths: Vec<PathBuf> = (0..table.rows.len())
        .map(
            |r| match table.get(r, "overlay").filter(|s| !s.is_empty()) {
                Some(o) => {
                    let p = PathBuf::from(o);
                    if p.is_absolute() {
                        p
                    } else {
                        dir.join(p)
                    }
                }
                None => {
                    let s = table.get(r, "sample").unwrap_or("");
                    dir.join("overlays").join(crate::batch::overlay_name(s))
                }
            },
        )
        .collect();
    embed_overlays(&paths, hashes)
}

/// Reads the overlay PNG of each row (a path that is no file gives `None`: the gallery says
/// "no overlay"), as thumbnail and full size.
pub fn embed_overlays(paths: &[PathBuf], hashes: &mut Hashes) -> Result<Vec<Option<Overlay>>> {
    paths
        .iter()
        .map(|p| {
            if p.is_file() {
                embed_overlay(p, hashes).map(Some)
            } else {
                Ok(None)
            }
        })
        .collect()
}

fn embed_overlay(p: &Path, hashes: &mut Hashes) -> Result<Overlay> {
    let bytes = hashes.read(p)?;
    let img = image::load_from_memory(&bytes)
        .map_err(|e| Error::image(p, format!("cannot decode the overlay: {e}")))?
        .to_rgb8();
    let fit = |w: u32| {
        let (iw, ih) = img.dimensions();
        if iw <= w {
            img.clone()
        } else {
            let h = ((ih as f64 * w as f64 / iw as f64).round() as u32).max(1);
            image::imageops::resize(&img, w, h, image::imageops::FilterType::Triangle)
        }
    };
    let mut thumb = std::io::Cursor::new(Vec::new());
    fit(THUMB_W)
        .write_to(&mut thumb, image::ImageFormat::Png)
        .map_err(|e| Error::image(p, format!("cannot encode the thumbnail: {e}")))?;
    let mut full = std::io::Cursor::new(Vec::new());
    image::codecs::jpeg::JpegEncoder::new_with_quality(&mut full, 85)
        .encode_image(&fit(FULL_W))
        .map_err(|e| Error::image(p, format!("cannot encode the overlay: {e}")))?;
    Ok(Overlay {
        thumb_png: thumb.into_inner(),
        full_jpeg: full.into_inner(),
    })
}

/// The PNG files of `dir` (not below it), sorted by name.
fn figures_in(dir: &Path, hashes: &mut Hashes) -> Result<Vec<Figure>> {
    figures_under(dir, dir, hashes)
}

fn figures_under(root: &Path, dir: &Path, hashes: &mut Hashes) -> Result<Vec<Figure>> {
    let mut names: Vec<PathBuf> = std::fs::read_dir(dir)
        .map_err(|e| Error::io(dir, e))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.is_file() && p.extension().is_some_and(|x| x.eq_ignore_ascii_case("png")))
        .collect();
    names.sort();
    let mut out = Vec::new();
    for p in names {
        let png = hashes.read(&p)?;
        let name = p.strip_prefix(root).unwrap_or(&p).display().to_string();
        out.push(Figure { name, png });
    }
    Ok(out)
}

fn load_validate(dir: &Path, hashes: &mut Hashes) -> Result<Validate> {
    let hp = dir.join("history.jsonl");
    let bytes = hashes.read(&hp)?;
    let text = String::from_utf8_lossy(&bytes);
    let mut runs = Vec::new();
    for (i, line) in text.lines().enumerate() {
        if line.trim().is_empty() {
            continue;
        }
        let v: serde_json::Value = serde_json::from_str(line)
            .map_err(|e| Error::parse(&hp, Some(i + 1), format!("not JSON: {e}")))?;
        runs.push(v);
    }
    let mut figures = figures_in(dir, hashes)?;
    let mut subs: Vec<PathBuf> = std::fs::read_dir(dir)
        .map_err(|e| Error::io(dir, e))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| {
            p.is_dir()
                && p.file_name()
                    .and_then(|n| n.to_str())
                    .is_some_and(|n| n.starts_with("run"))
        })
        .collect();
    subs.sort_by_key(|p| {
        let n = p.file_name().and_then(|n| n.to_str()).unwrap_or("");
        (
            n.trim_start_matches("run")
                .parse::<u64>()
                .unwrap_or(u64::MAX),
            n.to_string(),
        )
    });
    for s in subs {
        figures.extend(figures_under(dir, &s, hashes)?);
    }
    Ok(Validate {
        path: dir.to_path_buf(),
        runs,
        figures,
    })
}

fn load_sweep(dir: &Path, hashes: &mut Hashes) -> Result<Sweep> {
    let rp = dir.join("results.csv");
    let bytes = hashes.read(&rp)?;
    let results = Table::parse_csv(&rp, &bytes)?;
    results.require("run")?;
    Ok(Sweep {
        path: dir.to_path_buf(),
        results,
        figures: figures_in(dir, hashes)?,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sha256_matches_fips_180_2_example() {
        // FIPS 180-2 appendix B.1: SHA-256("abc").
        assert_eq!(
            sha256_hex(b"abc"),
            "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad"
        );
    }

    #[test]
    fn kinds_are_told_from_content() {
        let d = tempfile::tempdir().unwrap();
        let mut h = Hashes::default();
        let j = d.path().join("x.dat");
        std::fs::write(&j, "{\"groups\": [], \"metrics\": []}").unwrap();
        assert!(matches!(load(&j, &mut h), Ok(Input::Compare { .. })));
        let c = d.path().join("s.csv");
        std::fs::write(&c, "sample,status,ra_c_px\na,ok,1\n").unwrap();
        assert!(matches!(load(&c, &mut h), Ok(Input::Scores(_))));
        let other = d.path().join("o.csv");
        std::fs::write(&other, "a,b\n1,2\n").unwrap();
        let e = load(&other, &mut h).unwrap_err().to_string();
        assert!(e.contains("o.csv") && e.contains("neither"), "{e}");
        assert!(load(d.path(), &mut h)
            .unwrap_err()
            .to_string()
            .contains("history.jsonl"));
        assert_eq!(h.0.len(), 3);
    }
}
