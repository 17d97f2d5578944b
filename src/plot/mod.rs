//! Figures as PNG or SVG with an embedded font (DejaVu Sans, Bitstream Vera licence), so no
//! plot depends on system fonts or libraries at run time.
//!
//! A figure implements [`Chart`] once, generically over the plotters backend; [`save`] picks
//! PNG or SVG from the file extension and writes the file atomically. The figures of the
//! comparison ([`compare`]) and of the workbench ([`validate`]) live here too, so every plot
//! shares one set of helpers and one error type.

mod compare;
pub mod style;

pub use compare::{path_for_metric, BoxPlot, RatesPlot, FIGURE_SIZE};

use crate::error::{Error, Result};
use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::Path;
use std::sync::Once;

/// The embedded font's bytes (DejaVu Sans 2.37).
pub static FONT_BYTES: &[u8] = include_bytes!("DejaVuSans.ttf");

/// The font family name under which [`FONT_BYTES`] is registered; use it in `TextStyle`s.
pub const FONT: &str = "sans-serif";

/// Registers the embedded font with plotters (idempotent, thread-safe).
pub fn register_fonts() {
    static ONCE: Once = Once::new();
    ONCE.call_once(|| {
        for style in [
            FontStyle::Normal,
            FontStyle::Bold,
            FontStyle::Italic,
            FontStyle::Oblique,
        ] {
            plotters::style::register_font(FONT, style, FONT_BYTES)
                .unwrap_or_else(|_| panic!("embedded font is valid"));
        }
    });
}

/// Something that can draw itself on any plotters backend.
pub trait Chart {
    /// Draws the figure on `area` (already filled white by [`save`]).
    ///
    /// # Errors
    /// A drawing error ([`chart_err`]); [`save`] names the file in it.
    fn draw<DB: DrawingBackend>(&self, area: &DrawingArea<DB, Shift>) -> Result<()>;
}

/// Converts a plotters drawing error to the crate's error ([`save`] fills in the file).
pub fn chart_err<E: std::error::Error + Send + Sync>(e: DrawingAreaErrorKind<E>) -> Error {
    Error::Plot {
        path: std::path::PathBuf::new(),
        msg: e.to_string(),
    }
}

/// Output format of a figure file.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Format {
    /// Portable Network Graphics (raster).
    Png,
    /// Scalable Vector Graphics.
    Svg,
}

impl Format {
    /// The format from a path's extension (`.png` or `.svg`, case-insensitive).
    pub fn from_path(path: &Path) -> Result<Format> {
        match path
            .extension()
            .and_then(|e| e.to_str())
            .map(str::to_ascii_lowercase)
            .as_deref()
        {
            Some("png") => Ok(Format::Png),
            Some("svg") => Ok(Format::Svg),
            _ => Err(Error::Plot {
                path: path.to_path_buf(),
                msg: "extension must be .png or .svg".into(),
            }),
        }
    }
}

/// Draws `fig` at `width`×`height` pixels and writes it to `path` (PNG or SVG by extension),
/// atomically.
pub fn save(path: &Path, width: u32, height: u32, fig: &impl Chart) -> Result<()> {
    register_fonts();
    let perr = |msg: String| Error::Plot {
        path: path.to_path_buf(),
        msg,
    };
    // A figure's own drawing error carries no file; name it here.
    let named = |e: Error| match e {
        Error::Plot { msg, .. } => perr(msg),
        other => other,
    };
    let bytes = match Format::from_path(path)? {
        Format::Png => {
            let mut buf = vec![0u8; width as usize * height as usize * 3];
            {
                let root =
                    BitMapBackend::with_buffer(&mut buf, (width, height)).into_drawing_area();
                root.fill(&WHITE).map_err(|e| perr(e.to_string()))?;
                fig.draw(&root).map_err(named)?;
                root.present().map_err(|e| perr(e.to_string()))?;
            }
            let img = image::RgbImage::from_raw(width, height, buf).expect("buffer size");
            let mut out = std::io::Cursor::new(Vec::new());
            img.write_to(&mut out, image::ImageFormat::Png)
                .map_err(|e| perr(e.to_string()))?;
            out.into_inner()
        }
        Format::Svg => {
            let mut s = String::new();
            {
                let root = SVGBackend::with_string(&mut s, (width, height)).into_drawing_area();
                root.fill(&WHITE).map_err(|e| perr(e.to_string()))?;
                fig.draw(&root).map_err(named)?;
                root.present().map_err(|e| perr(e.to_string()))?;
            }
            s.into_bytes()
        }
    };
    crate::table::write_atomic(path, &bytes)
}

#[cfg(test)]
mod tests {
    use super::*;

    struct Line;
    impl Chart for Line {
        fn draw<DB: DrawingBackend>(&self, area: &DrawingArea<DB, Shift>) -> Result<()> {
            let mut c = ChartBuilder::on(area)
                .caption("test", (FONT, 20))
                .x_label_area_size(30)
                .y_label_area_size(30)
                .build_cartesian_2d(0f64..1f64, 0f64..1f64)
                .map_err(chart_err)?;
            c.configure_mesh().draw().map_err(chart_err)?;
            c.draw_series(LineSeries::new([(0.0, 0.0), (1.0, 1.0)], &BLUE))
                .map_err(chart_err)?;
            Ok(())
        }
    }

    #[test]
    fn png_and_svg_are_written_with_text() {
        let d = tempfile::tempdir().unwrap();
        let png = d.path().join("a.png");
        save(&png, 200, 150, &Line).unwrap();
        let img = image::open(&png).unwrap().to_rgb8();
        assert_eq!(img.dimensions(), (200, 150));
        // Something other than white was drawn (axes, text, line).
        assert!(img.pixels().any(|p| p.0 != [255, 255, 255]));
        let svg = d.path().join("a.svg");
        save(&svg, 200, 150, &Line).unwrap();
        let s = std::fs::read_to_string(&svg).unwrap();
        assert!(s.contains("<svg") && s.contains("test"));
        assert!(save(&d.path().join("a.gif"), 10, 10, &Line).is_err());
        if let Ok(dir) = std::env::var("CUTFACE_KEEP_PLOTS") {
            save(&Path::new(&dir).join("plot_test.png"), 200, 150, &Line).unwrap();
        }
    }
}
