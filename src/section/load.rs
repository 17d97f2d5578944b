//! Reading a photo: format sniffing, a pixel-count limit checked from the header before any
//! pixel is decoded, clear one-line errors for empty, truncated, corrupt or non-image files, and
//! the calibration from a TIFF's resolution tags.

use crate::error::{Error, Result};
use image::{DynamicImage, ImageFormat, ImageReader};
use std::path::Path;

/// A decoded photo.
#[derive(Debug)]
pub struct Loaded {
    /// The pixels as decoded (8- or 16-bit, gray, RGB or RGBA).
    pub image: DynamicImage,
    /// µm per pixel from the TIFF resolution tags (XResolution + ResolutionUnit inch or cm),
    /// when the file is a TIFF that has them.
    pub tiff_um_per_px: Option<f64>,
}

/// Default limit on the pixel count (200 megapixels).
pub const DEFAULT_MAX_PIXELS: u64 = 200_000_000;

/// Image file extensions the scorer picks up in folders (lower case).
pub const EXTENSIONS: [&str; 6] = ["png", "jpg", "jpeg", "tif", "tiff", "bmp"];

fn reader(path: &Path) -> Result<ImageReader<std::io::BufReader<std::fs::File>>> {
    let meta = std::fs::metadata(path).map_err(|e| Error::io(path, e))?;
    if meta.len() == 0 {
        return Err(Error::image(path, "empty file (0 bytes)"));
    }
    // Judge by content, not by name: a text file called `.jpg` is not an image.
    let mut head = [0u8; 32];
    let n = {
        use std::io::Read;
        let mut f = std::fs::File::open(path).map_err(|e| Error::io(path, e))?;
        f.read(&mut head).map_err(|e| Error::io(path, e))?
    };
    let format = image::guess_format(&head[..n]).map_err(|_| {
        Error::image(
            path,
            "not an image (the content is not PNG, JPEG, TIFF or BMP)",
        )
    })?;
    if !matches!(
        format,
        ImageFormat::Png | ImageFormat::Jpeg | ImageFormat::Tiff | ImageFormat::Bmp
    ) {
        return Err(Error::image(
            path,
            format!("unsupported image format {format:?} (PNG, JPEG, TIFF or BMP)"),
        ));
    }
    let mut r = ImageReader::open(path).map_err(|e| Error::io(path, e))?;
    r.set_format(format);
    Ok(r)
}

/// What an image's header says, checked against the limits before any pixel is decoded.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Probe {
    /// Width, pixels.
    pub width: u32,
    /// Height, pixels.
    pub height: u32,
    /// Size of the decoded pixels, bytes (width × height × bytes per pixel).
    pub decoded_bytes: u64,
}

impl Probe {
    /// Pixels.
    pub fn pixels(&self) -> u64 {
        self.width as u64 * self.height as u64
    }
}

/// Reads `path`'s header and refuses an image of more than `max_pixels` pixels or whose
/// decoded pixels would take more than `max_decode_bytes` bytes.
pub fn probe(path: &Path, max_pixels: u64, max_decode_bytes: u64) -> Result<Probe> {
    use image::ImageDecoder;
    let dec = reader(path)?
        .into_decoder()
        .map_err(|e| Error::image(path, format!("cannot read the image header: {e}")))?;
    let (w, h) = dec.dimensions();
    let n = w as u64 * h as u64;
    if n == 0 {
        return Err(Error::image(path, format!("image has no pixels ({w}×{h})")));
    }
    if n > max_pixels {
        return Err(Error::image(
            path,
            format!(
                "image is {w}×{h} = {:.1} megapixels, above the limit of {:.1} (--max-pixels)",
                n as f64 / 1e6,
                max_pixels as f64 / 1e6
            ),
        ));
    }
    let bytes = dec.total_bytes();
    if bytes > max_decode_bytes {
        return Err(Error::image(
            path,
            format!(
                "image is {w}×{h} {:?}: {} MB decoded, above the limit of {} MB \
                 (--max-decode-bytes)",
                dec.color_type(),
                bytes >> 20,
                max_decode_bytes >> 20
            ),
        ));
    }
    Ok(Probe {
        width: w,
        height: h,
        decoded_bytes: bytes,
    })
}

/// Loads `path`, refusing images with more than `max_pixels` pixels before decoding them (and
/// decoded sizes above [`crate::limits::DEFAULT_MAX_DECODE_BYTES`]).
pub fn load(path: &Path, max_pixels: u64) -> Result<Loaded> {
    load_with(path, max_pixels, crate::limits::DEFAULT_MAX_DECODE_BYTES)
}

/// [`load`] with a limit on the decoded size in bytes. A JPEG that ends before its end-of-image
/// marker is refused as truncated (the decoder would fill the missing part with gray and the
/// face would be scored on it).
pub fn load_with(path: &Path, max_pixels: u64, max_decode_bytes: u64) -> Result<Loaded> {
    let pr = probe(path, max_pixels, max_decode_bytes)?;
    let mut r = reader(path)?;
    let format = r.format();
    if format == Some(ImageFormat::Jpeg) {
        let bytes = std::fs::read(path).map_err(|e| Error::io(path, e))?;
        if let Err(at) = jpeg_complete(&bytes) {
            return Err(Error::image(
                path,
                format!(
                    "truncated: the JPEG data ends at byte {at} of {} without its end-of-image \
                     marker",
                    bytes.len()
                ),
            ));
        }
    }
    let mut limits = image::Limits::default();
    limits.max_image_width = Some(pr.width);
    limits.max_image_height = Some(pr.height);
    // Decoders allocate beyond the pixels (TIFF strips, PNG rows): the old bound of 16 bytes
    // per pixel, already capped by the decode limit above.
    limits.max_alloc = Some(
        pr.decoded_bytes
            .saturating_mul(2)
            .max(pr.pixels().saturating_mul(16))
            .max(1 << 20),
    );
    r.limits(limits);
    let image = r
        .decode()
        .map_err(|e| Error::image(path, format!("cannot decode: {e}")))?;
    let tiff_um_per_px = if format == Some(ImageFormat::Tiff) {
        tiff_calibration(path)
    } else {
        None
    };
    Ok(Loaded {
        image,
        tiff_um_per_px,
    })
}

/// Walks a JPEG's marker segments and entropy-coded scans (ITU T.81 B.1: in scan data `FF` is
/// followed only by a stuffed `00` or a restart marker `D0`–`D7`); `Ok` when the walk reaches
/// the end-of-image marker `FF D9`, `Err(offset)` where the data runs out. An embedded
/// thumbnail's markers sit inside an APP segment and are skipped with it.
pub fn jpeg_complete(b: &[u8]) -> std::result::Result<(), usize> {
    if b.len() < 2 || b[0] != 0xFF || b[1] != 0xD8 {
        return Err(0);
    }
    let mut i = 2;
    loop {
        // Next marker: FF (fill bytes FF allowed) then a code.
        if i >= b.len() || b[i] != 0xFF {
            return Err(i.min(b.len()));
        }
        while i < b.len() && b[i] == 0xFF {
            i += 1;
        }
        let Some(&code) = b.get(i) else {
            return Err(b.len());
        };
        i += 1;
        match code {
            0xD9 => return Ok(()),
            0x01 | 0xD0..=0xD7 => continue,
            _ => {}
        }
        let len = match b.get(i..i + 2) {
            Some(l) => u16::from_be_bytes([l[0], l[1]]) as usize,
            None => return Err(b.len()),
        };
        if len < 2 || i + len > b.len() {
            return Err(b.len());
        }
        i += len;
        if code == 0xDA {
            // Entropy-coded data up to the next marker that is not a stuffing or a restart.
            loop {
                match b.get(i) {
                    None => return Err(b.len()),
                    Some(0xFF) => match b.get(i + 1) {
                        None => return Err(b.len()),
                        Some(0x00) | Some(0xD0..=0xD7) => i += 2,
                        Some(0xFF) => i += 1,
                        Some(_) => break,
                    },
                    Some(_) => i += 1,
                }
            }
        }
    }
}

/// µm per pixel from a TIFF's XResolution (pixels per unit) and ResolutionUnit (2 = inch,
/// 3 = cm); `None` when the tags are missing, the unit is 1 (none) or the value is unusable.
pub fn tiff_calibration(path: &Path) -> Option<f64> {
    use tiff::tags::Tag;
    let f = std::fs::File::open(path).ok()?;
    let mut d = tiff::decoder::Decoder::new(std::io::BufReader::new(f)).ok()?;
    use tiff::decoder::ifd::Value;
    let xres = match d.find_tag(Tag::XResolution).ok()?? {
        Value::Rational(n, den) if den != 0 => n as f64 / den as f64,
        Value::Float(v) => v as f64,
        Value::Double(v) => v,
        Value::Unsigned(v) => v as f64,
        Value::Short(v) => v as f64,
        _ => return None,
    };
    let unit = d
        .find_tag_unsigned::<u16>(Tag::ResolutionUnit)
        .ok()
        .flatten()
        .unwrap_or(2);
    let um_per_unit = match unit {
        2 => 25_400.0,
        3 => 10_000.0,
        _ => return None,
    };
    (xres.is_finite() && xres > 0.0).then(|| um_per_unit / xres)
}

/// Whether `path` has one of the [`EXTENSIONS`].
pub fn is_image_path(path: &Path) -> bool {
    path.extension()
        .and_then(|e| e.to_str())
        .map(|e| EXTENSIONS.contains(&e.to_ascii_lowercase().as_str()))
        .unwrap_or(false)
}
