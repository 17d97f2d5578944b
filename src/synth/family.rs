//! The broadened generator (`cutface synth --family broad`): sections drawn over the conditions
//! that break a scorer tuned to one appearance, each rendered with the physical optics family
//! ([`super::optics`]) from parameters drawn in physical ranges.
//!
//! Section `i` of a set gets condition `CONDITIONS[i % 10]`, the plate `dark` for even
//! `(i / 10)` and `light` for odd (a low-contrast plate is drawn by its ΔE instead), and group
//! `A` (Ra_c 30 µm, the study's conventional tool at 5 µm/px: 6.03 px) for even `(i / 20)`, `B`
//! (13.9 µm: 2.78 px) for odd — so 40 consecutive sections cover every condition on both plates
//! in both groups. Every section also gets a rotation up to ±2°, a few dust specks and a scale
//! bar, as photos do.

use super::generate::{section_seed, PlateChoice, SynthParams};
use super::optics::{plate_at_delta_e, Optics};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

/// The conditions of the broadened family.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Condition {
    /// Near-even light (ramp ≤ 10 %, vignetting ≤ 10 %): the baseline.
    Even,
    /// An illumination ramp that drops by 30–80 % across the frame, and vignetting 0.2–0.5.
    Ramp,
    /// A plate 3–10 ΔE76 from the tissue (half of them a pale, low-chroma stalk).
    LowContrast,
    /// Translucent tissue: a glow band under the face, 20–60 % towards white, decaying over
    /// 10–60 px.
    Glow,
    /// 3–8 specular highlights on the wet face.
    Specular,
    /// A soft shadow (20–50 % of the light, penumbra σ 5–20 px) cast 15–60 px beyond the face.
    Shadow,
    /// Defocus: a point-spread σ of 2–4 px.
    Defocus,
    /// Small images: 150–320 px wide at the same field of view (so 25–53 µm/px).
    Small,
    /// The face 1–8 % of the height below the top border.
    NearTop,
    /// Moderate amounts of all of the above at once (full-size).
    Mixed,
    /// The issue's edge case: the light falls by 80 % across the frame, vignetting 0.5
    /// (`synth --family issue`, not part of the broad set).
    IssueRamp,
    /// The issue's edge case: pale, low-chroma tissue on a near-white plate.
    IssuePale,
    /// The issue's edge case: a 200×150 px image of the same field of view (40 µm/px).
    IssueSmall,
}

/// The issue's three generated edge cases (`synth --family issue`), in set order.
pub const ISSUE_CASES: [Condition; 3] = [
    Condition::IssueRamp,
    Condition::IssuePale,
    Condition::IssueSmall,
];

/// Every condition, in set order.
pub const CONDITIONS: [Condition; 10] = [
    Condition::Even,
    Condition::Ramp,
    Condition::LowContrast,
    Condition::Glow,
    Condition::Specular,
    Condition::Shadow,
    Condition::Defocus,
    Condition::Small,
    Condition::NearTop,
    Condition::Mixed,
];

impl Condition {
    /// Table name.
    pub fn name(self) -> &'static str {
        match self {
            Condition::Even => "even",
            Condition::Ramp => "ramp",
            Condition::LowContrast => "low-contrast",
            Condition::Glow => "glow",
            Condition::Specular => "specular",
            Condition::Shadow => "shadow",
            Condition::Defocus => "defocus",
            Condition::Small => "small",
            Condition::NearTop => "near-top",
            Condition::Mixed => "mixed",
            Condition::IssueRamp => "issue-ramp",
            Condition::IssuePale => "issue-pale",
            Condition::IssueSmall => "issue-small",
        }
    }
}

/// What was drawn for one section of the family (written to the manifest).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Drawn {
    /// The condition.
    pub condition: Condition,
    /// Group label (`A` or `B`).
    pub group: &'static str,
    /// ΔE76 between plate and tissue colours.
    pub plate_de: f64,
}

/// Group roughness in µm: A = the study's conventional tool (6.03 px at 5 µm/px), B = the
/// modular tool (2.78 px).
pub const GROUP_RA_UM: [(&str, f64); 2] = [("A", 30.15), ("B", 13.9)];

/// The generator parameters of section `index` of a broad set with `seed` (`base` gives the
/// full-size image, calibration and the options not drawn here).
pub fn broad_params(base: &SynthParams, seed: u64, index: usize) -> (SynthParams, Drawn) {
    let rng = ChaCha8Rng::seed_from_u64(section_seed(seed ^ 0xB40A_D0F7_11E5, index));
    let condition = CONDITIONS[index % CONDITIONS.len()];
    let light = (index / CONDITIONS.len()) % 2 == 1;
    let group = GROUP_RA_UM[(index / (2 * CONDITIONS.len())) % 2];
    draw(base, condition, light, group, rng)
}

/// The generator parameters of section `index` of the issue's edge cases (`synth --family
/// issue`): case `ISSUE_CASES[index % 3]`, a dark plate for even `⌊index / 3⌋` and light for
/// odd (the pale case is always on a near-white plate), group A for even `⌊index / 6⌋` and B
/// for odd; the other draws (rotation, dust, scale bar, colours, noise) as in the broad set.
pub fn issue_params(base: &SynthParams, seed: u64, index: usize) -> (SynthParams, Drawn) {
    let rng = ChaCha8Rng::seed_from_u64(section_seed(seed ^ 0x155E_0013_ED6E, index));
    let condition = ISSUE_CASES[index % ISSUE_CASES.len()];
    let light = (index / ISSUE_CASES.len()) % 2 == 1;
    let group = GROUP_RA_UM[(index / (2 * ISSUE_CASES.len())) % 2];
    draw(base, condition, light, group, rng)
}

fn draw(
    base: &SynthParams,
    condition: Condition,
    light: bool,
    (group, ra_um): (&'static str, f64),
    mut rng: ChaCha8Rng,
) -> (SynthParams, Drawn) {
    let mut p = base.clone();
    p.rotation_deg = 2.0;
    p.dust = rng.gen_range(2..8);
    p.scale_bar = true;
    p.ra_sd_px = 0.0;
    let tissue = [
        rng.gen_range(185.0..225.0f32),
        rng.gen_range(205.0..235.0f32),
        rng.gen_range(140.0..195.0f32),
    ];
    let plate = if light {
        let v = rng.gen_range(200.0..235.0f32);
        [v, v, v + rng.gen_range(0.0..6.0)]
    } else {
        let v = rng.gen_range(15.0..45.0f32);
        [v, v, v + rng.gen_range(0.0..6.0)]
    };
    let mut o = Optics {
        plate_rgb: plate,
        tissue_rgb: tissue,
        streak_amp: rng.gen_range(0.02..0.07),
        ramp: rng.gen_range(0.0..0.1),
        ramp_angle_deg: rng.gen_range(0.0..360.0),
        vignetting: rng.gen_range(0.0..0.1),
        defocus_px: rng.gen_range(0.5..1.5),
        read_noise: rng.gen_range(0.3..1.2),
        shot_noise: rng.gen_range(0.2..0.8),
        ..Default::default()
    };
    let shadow_dir = |rng: &mut ChaCha8Rng| {
        // Cast away from an oblique lamp: mostly upward past the face, some sideways.
        let len = rng.gen_range(15.0..60.0f64);
        let ang = rng.gen_range(-50.0..50.0f64).to_radians();
        (len * ang.sin(), -len * ang.cos())
    };
    match condition {
        Condition::Even => {}
        Condition::Ramp => {
            o.ramp = rng.gen_range(0.3..0.8);
            o.vignetting = rng.gen_range(0.2..0.5);
        }
        Condition::LowContrast => {
            if rng.gen::<bool>() {
                // A pale stalk: nearly white, little chroma.
                let v = rng.gen_range(215.0..240.0f32);
                o.tissue_rgb = [v - 4.0, v, v - rng.gen_range(6.0..18.0)];
            }
            let tissue = o.tissue_rgb;
            let de = rng.gen_range(3.0..10.0);
            o.plate_rgb = plate_at_delta_e(tissue, de, &mut rng).0;
        }
        Condition::Glow => {
            o.glow = rng.gen_range(0.2..0.6);
            o.glow_depth_px = rng.gen_range(10.0..60.0);
        }
        Condition::Specular => o.speculars = rng.gen_range(3..9),
        Condition::Shadow => {
            o.shadow = rng.gen_range(0.2..0.5);
            o.shadow_offset_px = shadow_dir(&mut rng);
            o.shadow_soft_px = rng.gen_range(5.0..20.0);
        }
        Condition::Defocus => o.defocus_px = rng.gen_range(2.0..4.0),
        Condition::Small => {
            let w = rng.gen_range(150..=320u32);
            let f = base.width as f64 / w as f64;
            p.width = w;
            p.height = ((base.height as f64 / f).round() as u32).max(112);
            p.um_per_px = base.um_per_px * f;
            p.min_wavelength_px = (base.min_wavelength_px / f).max(10.0);
            p.corner_radius_px = (base.corner_radius_px.0 / f, base.corner_radius_px.1 / f);
            p.dust = 0;
            o.defocus_px = rng.gen_range(0.3..0.8);
        }
        Condition::NearTop => p.face_row_frac = (0.01, 0.08),
        Condition::Mixed => {
            o.ramp = rng.gen_range(0.15..0.4);
            o.vignetting = rng.gen_range(0.1..0.3);
            o.glow = rng.gen_range(0.1..0.3);
            o.glow_depth_px = rng.gen_range(10.0..40.0);
            o.speculars = rng.gen_range(1..4);
            o.shadow = rng.gen_range(0.1..0.25);
            o.shadow_offset_px = shadow_dir(&mut rng);
            o.shadow_soft_px = rng.gen_range(5.0..15.0);
            o.defocus_px = rng.gen_range(1.0..2.0);
        }
        Condition::IssueRamp => {
            o.ramp = 0.8;
            o.vignetting = 0.5;
        }
        Condition::IssuePale => {
            // Pale, low-chroma tissue (a little yellow) and a near-white, neutral plate a few
            // levels lighter: ΔE76 about 4–9.
            let v = rng.gen_range(228.0..240.0f32);
            o.tissue_rgb = [v - 3.0, v, v - rng.gen_range(5.0..10.0)];
            let w = (v + rng.gen_range(5.0..10.0f32)).min(250.0);
            o.plate_rgb = [w, w, w + rng.gen_range(0.0..2.0)];
        }
        Condition::IssueSmall => {
            let f = base.width as f64 / 200.0;
            p.width = 200;
            p.height = 150;
            p.um_per_px = base.um_per_px * f;
            p.min_wavelength_px = (base.min_wavelength_px / f).max(10.0);
            p.corner_radius_px = (base.corner_radius_px.0 / f, base.corner_radius_px.1 / f);
            p.dust = 0;
            o.defocus_px = rng.gen_range(0.3..0.8);
        }
    }
    p.ra_px = ra_um / p.um_per_px;
    let tl = crate::section::colour::srgb_to_lab(o.tissue_rgb[0], o.tissue_rgb[1], o.tissue_rgb[2]);
    let pl = crate::section::colour::srgb_to_lab(o.plate_rgb[0], o.plate_rgb[1], o.plate_rgb[2]);
    let plate_de = (((tl[0] - pl[0]).powi(2) + (tl[1] - pl[1]).powi(2) + (tl[2] - pl[2]).powi(2))
        as f64)
        .sqrt();
    let lum = 0.299 * o.plate_rgb[0] + 0.587 * o.plate_rgb[1] + 0.114 * o.plate_rgb[2];
    p.plate = if lum > 128.0 {
        PlateChoice::Light
    } else {
        PlateChoice::Dark
    };
    p.optics = Some(o);
    (
        p,
        Drawn {
            condition,
            group,
            plate_de,
        },
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn forty_sections_cover_every_condition_plate_and_group() {
        let base = SynthParams::default();
        let mut seen = std::collections::HashSet::new();
        for i in 0..40 {
            let (p, d) = broad_params(&base, 7, i);
            p.validate().unwrap();
            seen.insert((d.condition.name(), p.plate == PlateChoice::Light, d.group));
            if d.condition == Condition::LowContrast {
                assert!((2.7..10.3).contains(&d.plate_de), "{}", d.plate_de);
            }
            // The roughness is the group's in µm whatever the image scale.
            let ra_um = p.ra_px * p.um_per_px;
            assert!(
                ra_um == 30.15
                    || ra_um == 13.9
                    || (ra_um - 30.15).abs() < 1e-9
                    || (ra_um - 13.9).abs() < 1e-9
            );
        }
        // 10 conditions × 2 groups, the plate alternating (low-contrast plates are drawn by ΔE).
        assert!(seen.len() >= 38, "{}", seen.len());
    }
}
