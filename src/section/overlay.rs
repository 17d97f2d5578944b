//! Overlays for checking a section by eye: the photo with the crop box (yellow), the extracted
//! profile (red), its mean line (cyan) and the stalk outline of the coarse pass (blue, drawn
//! as 3×3 dots every other column so it shows on any plate), and a caption with the sample
//! name, Ra_c, the H1/H2/H3 calls and the quality-check reasons.

use super::pipeline::SectionScore;
use image::{DynamicImage, Rgb, RgbImage};
use imageproc::drawing::{draw_filled_rect_mut, draw_hollow_rect_mut, draw_text_mut};
use imageproc::rect::Rect;

/// Draws the overlay of `s` on `img` (caption without a sample name).
pub fn draw(img: &DynamicImage, s: &SectionScore) -> RgbImage {
    draw_named(img, s, "")
}

/// Draws the overlay of `s` on `img`, naming the sample `name` in the caption.
pub fn draw_named(img: &DynamicImage, s: &SectionScore, name: &str) -> RgbImage {
    let mut out = img.to_rgb8();
    let (w, h) = out.dimensions();
    let c = s.crop;
    let yellow = Rgb([255u8, 220, 0]);
    for k in 0..2u32 {
        if c.width() > 2 * k && c.height() > 2 * k {
            let r = Rect::at((c.x0 + k) as i32, (c.y0 + k) as i32)
                .of_size(c.width() - 2 * k, c.height() - 2 * k);
            draw_hollow_rect_mut(&mut out, r, yellow);
        }
    }
    if let Some(o) = &s.outline {
        for (x, t) in o.iter().enumerate().step_by(2) {
            if let Some(t) = t {
                let y = t.round() as i64;
                for dy in -1..=1i64 {
                    for dx in -1..=1i64 {
                        let (xx, yy) = (x as i64 + dx, y + dy);
                        if xx >= 0 && yy >= 0 && (xx as u32) < w && (yy as u32) < h {
                            out.put_pixel(xx as u32, yy as u32, Rgb([40, 110, 255]));
                        }
                    }
                }
            }
        }
    }
    // Mean line of the profile.
    let pts: Vec<(usize, f64)> = s.profile.valid_points().collect();
    if !pts.is_empty() {
        let mean = pts.iter().map(|p| p.1).sum::<f64>() / pts.len() as f64;
        let y = (h as f64 - mean).round() as i64;
        if y >= 0 && (y as u32) < h {
            for x in (c.x0..c.x1).filter(|x| (x / 6) % 2 == 0) {
                out.put_pixel(x, y as u32, Rgb([0, 230, 230]));
            }
        }
    }
    let red = Rgb([255u8, 30, 30]);
    for (i, hgt) in &pts {
        let x = (s.profile.x0 + i) as u32;
        let y = (h as f64 - hgt).round() as i64;
        for dy in -1..=0i64 {
            let yy = y + dy;
            if yy >= 0 && (yy as u32) < h && x < w {
                out.put_pixel(x, yy as u32, red);
            }
        }
    }
    let um = s
        .profile
        .um_per_px
        .map(|u| format!(" = {:.2} µm", s.roughness.ra_c_px * u))
        .unwrap_or_default();
    let call = |v: Option<bool>| match v {
        Some(true) => "yes",
        Some(false) => "no",
        None => "n/a",
    };
    let head = if name.is_empty() {
        String::new()
    } else {
        format!("{name}   ")
    };
    let lines = vec![
        format!(
            "{head}Ra_c {:.2} px{um}   tilt {:.2}°   {} valid columns",
            s.roughness.ra_c_px, s.roughness.tilt_deg, s.roughness.valid_columns
        ),
        format!(
            "H1 tip breakage {}   H2 incomplete {}   H3 oblique {}",
            call(s.defects.h1_tip_breakage),
            call(s.defects.h2_incomplete),
            call(Some(s.defects.h3_oblique))
        ),
        format!(
            "qc: {}{}",
            if s.qc.failure.is_some() {
                "FAILED "
            } else {
                ""
            },
            s.qc.label()
        ),
    ];
    caption_lines(&mut out, &lines);
    out
}

/// Writes `lines` in a dark box at the top-left corner, one below the other.
pub fn caption_lines(img: &mut RgbImage, lines: &[String]) {
    let font = ab_glyph::FontRef::try_from_slice(crate::plot::FONT_BYTES).expect("embedded font");
    let scale = (img.height() as f32 / 40.0).clamp(12.0, 36.0);
    let longest = lines.iter().map(|l| l.chars().count()).max().unwrap_or(0);
    let bw = ((longest as f32) * scale * 0.55) as u32 + 12;
    let lh = (scale * 1.3) as u32;
    let bh = lh * lines.len() as u32 + (scale * 0.2) as u32;
    draw_filled_rect_mut(
        img,
        Rect::at(0, 0).of_size(bw.min(img.width()).max(1), bh.min(img.height()).max(1)),
        Rgb([20, 20, 20]),
    );
    for (i, l) in lines.iter().enumerate() {
        draw_text_mut(
            img,
            Rgb([255, 255, 255]),
            6,
            (scale * 0.15) as i32 + (i as u32 * lh) as i32,
            scale,
            &font,
            l,
        );
    }
}

/// Writes `text` in a dark box at the top-left corner.
pub fn caption(img: &mut RgbImage, text: &str) {
    let font = ab_glyph::FontRef::try_from_slice(crate::plot::FONT_BYTES).expect("embedded font");
    let scale = (img.height() as f32 / 40.0).clamp(12.0, 36.0);
    let bw = ((text.chars().count() as f32) * scale * 0.55) as u32 + 12;
    let bh = (scale * 1.4) as u32;
    draw_filled_rect_mut(
        img,
        Rect::at(0, 0).of_size(bw.min(img.width()), bh.min(img.height())),
        Rgb([20, 20, 20]),
    );
    draw_text_mut(
        img,
        Rgb([255, 255, 255]),
        6,
        (scale * 0.15) as i32,
        scale,
        &font,
        text,
    );
}

/// The longest "round" length (1, 2 or 5 × 10ⁿ µm) that is at most `max_um`.
pub fn scale_bar_um(max_um: f64) -> f64 {
    if !(max_um.is_finite() && max_um > 0.0) {
        return 0.0;
    }
    let p = 10f64.powf(max_um.log10().floor());
    [5.0, 2.0, 1.0]
        .into_iter()
        .map(|m| m * p)
        .find(|&v| v <= max_um * (1.0 + 1e-12))
        .unwrap_or(p)
}

/// A scale-bar label: `500 µm`, `1 mm`, `2.5 mm`.
fn length_words(um: f64) -> String {
    if um >= 1000.0 {
        format!("{} mm", um / 1000.0)
    } else {
        format!("{um} µm")
    }
}

/// `img` with a white band added below it holding `caption` (left) and a scale bar (right, a
/// round length of at most a quarter of the width at `um_per_px`, labelled). The image's own
/// pixels are not touched, so the picture above the band is the one that was scored.
pub fn with_scale_band(img: &RgbImage, caption: &str, um_per_px: f64) -> RgbImage {
    let (w, h) = img.dimensions();
    let scale = (w as f32 / 45.0).clamp(13.0, 26.0);
    let band = (scale * 2.4).ceil() as u32;
    let mut out = RgbImage::from_pixel(w, h + band, Rgb([255, 255, 255]));
    image::imageops::replace(&mut out, img, 0, 0);
    let font = ab_glyph::FontRef::try_from_slice(crate::plot::FONT_BYTES).expect("embedded font");
    let black = Rgb([15u8, 15, 15]);
    let len_um = scale_bar_um(0.25 * w as f64 * um_per_px);
    let len_px = (len_um / um_per_px).round() as u32;
    let label = length_words(len_um);
    let right = w.saturating_sub(12);
    if len_px >= 4 && len_px + 24 < w {
        let x0 = right - len_px;
        let yb = h + band / 2 + 2;
        draw_filled_rect_mut(
            &mut out,
            Rect::at(x0 as i32, yb as i32).of_size(len_px, (scale / 3.0).max(4.0) as u32),
            black,
        );
        let tw = imageproc::drawing::text_size(scale, &font, &label).0;
        draw_text_mut(
            &mut out,
            black,
            (x0 + len_px / 2) as i32 - tw as i32 / 2,
            (yb as f32 - scale * 1.05) as i32,
            scale,
            &font,
            &label,
        );
    }
    // The caption, shortened with an ellipsis so it never runs under the bar.
    let room = w.saturating_sub(len_px + 48);
    let fits = |t: &str| imageproc::drawing::text_size(scale, &font, t).0 <= room;
    let mut text = caption.to_string();
    if !fits(&text) {
        let chars: Vec<char> = caption.chars().collect();
        text = (0..chars.len())
            .rev()
            .map(|n| format!("{}…", chars[..n].iter().collect::<String>().trim_end()))
            .find(|t| fits(t))
            .unwrap_or_default();
    }
    draw_text_mut(
        &mut out,
        black,
        10,
        (h as f32 + (band as f32 - scale) / 2.0) as i32,
        scale,
        &font,
        &text,
    );
    out
}

#[cfg(test)]
mod band_tests {
    use super::*;

    #[test]
    fn scale_bar_lengths_are_round_and_fit() {
        assert_eq!(scale_bar_um(999.0), 500.0);
        assert_eq!(scale_bar_um(1000.0), 1000.0);
        assert_eq!(scale_bar_um(2400.0), 2000.0);
        assert_eq!(scale_bar_um(7.0), 5.0);
        assert_eq!(scale_bar_um(0.0), 0.0);
        assert_eq!(length_words(2000.0), "2 mm");
        assert_eq!(length_words(500.0), "500 µm");
    }

    #[test]
    fn band_keeps_the_picture_and_draws_a_bar_of_the_right_length() {
        let img = RgbImage::from_pixel(800, 300, Rgb([40, 40, 40]));
        // 5 µm/px: a quarter of 800 px is 1000 µm → a 1 mm bar of 200 px.
        let out = with_scale_band(&img, "a face", 5.0);
        assert_eq!(out.width(), 800);
        assert!(out.height() > 300);
        for (x, y, p) in img.enumerate_pixels() {
            assert_eq!(out.get_pixel(x, y), p);
        }
        // The bar's row: the longest run of dark pixels in the band.
        let best = (300..out.height())
            .map(|y| {
                let (mut run, mut best) = (0u32, 0u32);
                for x in 0..800 {
                    if out.get_pixel(x, y)[0] < 60 {
                        run += 1;
                        best = best.max(run);
                    } else {
                        run = 0;
                    }
                }
                best
            })
            .max()
            .unwrap();
        assert_eq!(best, 200);
    }
}
