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
