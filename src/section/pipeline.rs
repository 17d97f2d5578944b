//! The whole section pipeline, photo or rendered face alike: crop (coarse pass, flat-field fit
//! and retry) → flat-field correction → Gaussian filter → colour conversion → segmentation
//! (Otsu, per-band levels) → morphology → column scanline (hysteresis, sub-pixel refinement) →
//! roughness and failure modes → quality checks.

use super::blur::{self, BlurParams};
use super::colour::{self, Channel};
use super::crop::{self, Coarse, CropMode, CropParams};
use super::defects::{self, DefectParams, Defects};
use super::flatfield::FlatFieldParams;
use super::morph::{self, MorphParams};
use super::plane::{CropBox, Pixels};
use super::qc::{self, Qc, QcParams};
use super::scanline::{self, Edge};
use super::segment::{self, Level, Polarity, SegmentParams};
use crate::error::{Error, Result};
use crate::profile::Profile;
use crate::roughness::{self, Roughness, RoughnessParams};
use image::{DynamicImage, GrayImage};
use serde::{Deserialize, Serialize};

/// Every parameter of the pipeline. The same value scores photos and rendered DEM faces.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
pub struct Params {
    /// Crop: automatic (default) or an explicit box.
    pub crop: CropMode,
    /// Parameters of the automatic crop (also used to find the stalk outline for H1).
    pub crop_params: CropParams,
    /// Gaussian filter (σ = 5 px by default).
    pub blur: BlurParams,
    /// Channel to segment on (default ΔE from the plate colour).
    pub channel: Channel,
    /// Threshold level and polarity (default Otsu, automatic).
    pub segment: SegmentParams,
    /// Opening/closing disk and hole filling (default radius 3 px, fill).
    pub morph: MorphParams,
    /// Edge location in each column (default: sub-pixel half-contrast refinement).
    pub edge: Edge,
    /// Roughness evaluation (default: the study's Ra_c, no λc filter).
    pub roughness: RoughnessParams,
    /// ISO 16610-21 cut-off λc in µm (default none); needs a calibration, and overrides
    /// `roughness.lambda_c_px` for the image.
    pub lambda_c_um: Option<f64>,
    /// Failure-mode thresholds.
    pub defects: DefectParams,
    /// Flat-field correction fitted to the plate (default on, degree 3, applied above a 4 %
    /// ramp).
    pub flat_field: FlatFieldParams,
    /// Quality-check thresholds (the `qc` column).
    pub qc: QcParams,
}

impl Params {
    /// Checks every parameter (errors name the parameter).
    pub fn validate(&self) -> Result<()> {
        self.crop_params.validate()?;
        blur::check_size(usize::MAX, usize::MAX, self.blur.sigma_px)?;
        self.roughness.validate()?;
        self.defects.validate()?;
        self.segment.validate()?;
        self.flat_field.validate()?;
        self.qc.validate()?;
        if let Some(l) = self.lambda_c_um {
            if !(l.is_finite() && l > 0.0) {
                return Err(Error::param(
                    "lambda_c_um",
                    format!("must be positive, got {l}"),
                ));
            }
        }
        Ok(())
    }
}

/// Wall time spent in each stage of one [`score`] call, seconds.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct StageTimes {
    /// Coarse pass (with its flat-field fit and retry) and crop box.
    pub crop: f64,
    /// Flat-field correction of the crop.
    pub flat_field: f64,
    /// Gaussian filter (including extracting the crop).
    pub blur: f64,
    /// Colour conversion and quantisation (including the plate colour sample).
    pub colour: f64,
    /// Threshold.
    pub segment: f64,
    /// Morphology.
    pub morph: f64,
    /// Scanline and sub-pixel refinement.
    pub scanline: f64,
    /// Roughness and failure modes.
    pub metrics: f64,
    /// Quality checks.
    pub qc: f64,
}

/// Everything the pipeline found for one section.
#[derive(Debug, Clone)]
pub struct SectionScore {
    /// Image width, px.
    pub width: u32,
    /// Image height, px.
    pub height: u32,
    /// The crop used (image px, half-open).
    pub crop: CropBox,
    /// The face profile over the crop's columns.
    pub profile: Profile,
    /// Roughness figures (px).
    pub roughness: Roughness,
    /// Failure-mode calls.
    pub defects: Defects,
    /// Channel segmented on.
    pub channel: Channel,
    /// Threshold level used (channel's 8-bit scale).
    pub level: u8,
    /// Polarity used (resolved).
    pub polarity: Polarity,
    /// Plate colour used for ΔE (CIE L\*a\*b\*).
    pub bg_lab: [f32; 3],
    /// The final stalk mask of the crop (255 = stalk).
    pub mask: GrayImage,
    /// The stalk's topmost row per image column from the coarse pass (None off the stalk), when
    /// the coarse pass succeeded.
    pub outline: Option<Vec<Option<f64>>>,
    /// Visible stalk width from the coarse pass, px (None without it).
    pub stalk_width_px: Option<f64>,
    /// Variation of the illumination gain that was divided out ((max − min) over the frame),
    /// None when no flat-field correction was applied.
    pub flat_field_ramp: Option<f64>,
    /// Columns whose edge the hysteresis extended upward.
    pub extended_columns: usize,
    /// Quality checks.
    pub qc: Qc,
    /// Time per stage.
    pub times: StageTimes,
}

/// Scores one section image with `params`; `um_per_px` is its calibration, if known.
pub fn score(img: &DynamicImage, params: &Params, um_per_px: Option<f64>) -> Result<SectionScore> {
    params.validate()?;
    if let Some(u) = um_per_px {
        if !(u.is_finite() && u > 0.0) {
            return Err(Error::param(
                "um_per_px",
                format!("must be positive, got {u}"),
            ));
        }
    }
    let pix = Pixels::new(img);
    let (w, h) = (pix.width(), pix.height());
    let r = blur::radius(params.blur.sigma_px) as u32;
    let min_side = 2 * r + 2;
    if w < 2 * min_side || h < 2 * min_side {
        return Err(Error::Section(format!(
            "image {w}×{h} px is too small to score with σ = {} px (needs at least {} px per side)",
            params.blur.sigma_px,
            2 * min_side
        )));
    }

    let mut times = StageTimes::default();
    let mut clock = std::time::Instant::now();
    let mut lap = |slot: &mut f64| {
        let now = std::time::Instant::now();
        *slot = (now - clock).as_secs_f64();
        clock = now;
    };
    // 1. Crop (the coarse pass also gives the plate colour and the outline for H1).
    let coarse: Option<Coarse> = match params.crop {
        CropMode::Auto => Some(crop::coarse_with(
            &pix,
            &params.crop_params,
            &params.flat_field,
        )?),
        CropMode::Fixed(_) => crop::coarse_with(&pix, &params.crop_params, &params.flat_field).ok(),
    };
    let cbox = match params.crop {
        CropMode::Auto => crop::auto_box(
            coarse.as_ref().expect("auto"),
            w,
            h,
            &params.crop_params,
            min_side,
        )?,
        CropMode::Fixed(b) => crop::check_box(b, w, h)?,
    };
    blur::check_size(
        cbox.width() as usize,
        cbox.height() as usize,
        params.blur.sigma_px,
    )?;
    lap(&mut times.crop);
    // The blur reads a margin of real pixels around the crop (reflect-101 only at the image's
    // own borders), so the crop's edge columns see their true neighbourhood.
    let ext = CropBox {
        x0: cbox.x0.saturating_sub(r),
        y0: cbox.y0.saturating_sub(r),
        x1: (cbox.x1 + r).min(w),
        y1: (cbox.y1 + r).min(h),
    };
    let (ox, oy) = ((cbox.x0 - ext.x0) as usize, (cbox.y0 - ext.y0) as usize);
    let (cw, ch) = (cbox.width() as usize, cbox.height() as usize);
    let blur_cut =
        |p: &super::plane::Plane| blur::gaussian_blur(p, &params.blur).sub(ox, oy, cw, ch);
    let mut rgb = pix.extract(ext);
    let gain = coarse.as_ref().and_then(|c| c.gain.as_ref());
    if let Some(g) = gain {
        g.apply(&mut rgb, ext.x0, ext.y0, 1);
    }
    lap(&mut times.flat_field);

    // 2–3. Gaussian filter and colour conversion. Gray is linear in R, G, B, so converting
    // first and blurring one plane gives the same result as blurring three.
    let mut blurred_rgb = None;
    let (chan, bg_lab) = if params.channel.is_linear() {
        let c = colour::convert(&rgb, params.channel, [0.0; 3]);
        (blur_cut(&c), [0.0; 3])
    } else {
        let b = super::plane::Rgb {
            r: blur_cut(&rgb.r),
            g: blur_cut(&rgb.g),
            b: blur_cut(&rgb.b),
        };
        lap(&mut times.blur);
        let bg = coarse
            .as_ref()
            .and_then(|c| crop::sample_background(&b, cbox, c))
            .or_else(|| coarse.as_ref().map(|c| c.bg_lab))
            .unwrap_or_else(|| crop::top_band_background(&b));
        let c = colour::convert(&b, params.channel, bg);
        blurred_rgb = Some(b);
        (c, bg)
    };
    let q = colour::quantise(&chan);
    if params.channel.is_linear() {
        lap(&mut times.blur);
    } else {
        lap(&mut times.colour);
    }

    // 4. Segmentation.
    let polarity = segment::resolve_polarity(&q, params.segment.polarity);
    let (level, levels) = match params.segment.level {
        // `--edge pixel` is the study's scanline: one global level, no hysteresis.
        Level::Otsu if params.edge == Edge::Subpixel => {
            let t = segment::otsu_level(&q);
            (t, segment::column_levels(&q, t, &params.segment))
        }
        Level::Otsu => {
            let t = segment::otsu_level(&q);
            (t, vec![t; q.width() as usize])
        }
        Level::Fixed(t) => (t, vec![t; q.width() as usize]),
    };
    let mask = segment::threshold_columns(&q, &levels, polarity);
    lap(&mut times.segment);

    // 5. Morphology.
    let mask = morph::enhance(&mask, &params.morph)?;
    lap(&mut times.morph);

    // 6. Scanline.
    let mut profile = scanline::scan(&mask, cbox, h, um_per_px);
    let plate = segment::plate_level(&q, &mask).filter(|_| params.edge == Edge::Subpixel);
    let extended = match plate {
        Some(plate) => scanline::extend_up(
            &mut profile,
            &q,
            plate,
            &levels,
            params.segment.hysteresis,
            params.segment.hysteresis_max_px,
            cbox,
            h,
        ),
        None => 0,
    };
    // Refine on linear planes: the blurred RGB, or the (linear) gray channel itself.
    let planes: Vec<&super::plane::Plane> = match &blurred_rgb {
        Some(b) => vec![&b.r, &b.g, &b.b],
        None => vec![&chan],
    };
    if params.edge == Edge::Subpixel {
        scanline::refine(&mut profile, &planes, cbox, h, params.blur.sigma_px);
    }
    lap(&mut times.scanline);

    // 7. Roughness and failure modes.
    let mut rp = params.roughness.clone();
    if let Some(l) = params.lambda_c_um {
        let u = um_per_px.ok_or_else(|| {
            Error::param(
                "lambda_c_um",
                "a cut-off in µm needs a calibration (--um-per-px)",
            )
        })?;
        rp.lambda_c_px = Some(l / u);
    }
    let rough = roughness::evaluate(&profile, &rp)?;
    let outline = coarse.as_ref().map(|c| c.outline(w));
    let defects = defects::classify(
        &profile,
        &rough,
        outline.as_deref(),
        w as usize,
        &params.defects,
    );
    lap(&mut times.metrics);
    let colours = qc::edge_colours(
        &profile,
        &planes,
        cbox,
        h,
        params.blur.sigma_px,
        blurred_rgb.as_ref().map(|_| bg_lab),
    );
    let stalk_width_px = coarse
        .as_ref()
        .map(|c| ((c.extent.1 - c.extent.0) * c.factor).min(w) as f64);
    let qc = qc::check(
        &qc::QcInput {
            profile: &profile,
            crop: cbox,
            size: (w, h),
            outline: outline.as_deref(),
            coarse_factor: coarse.as_ref().map_or(1, |c| c.factor),
            stalk_width_px,
            um_per_px,
            colours: &colours,
            defects: &defects,
            sigma_px: params.blur.sigma_px,
        },
        &params.qc,
    );
    lap(&mut times.qc);
    Ok(SectionScore {
        width: w,
        height: h,
        crop: cbox,
        profile,
        roughness: rough,
        defects,
        channel: params.channel,
        level,
        polarity,
        bg_lab,
        mask,
        outline,
        stalk_width_px,
        flat_field_ramp: gain.map(|g| g.ramp),
        extended_columns: extended,
        qc,
        times,
    })
}
