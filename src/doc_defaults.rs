//! The one crate-level check that the documented defaults of parameter structs equal their
//! `Default` (the rapier `integration_parameters.rs` lesson: a doc said 0.001 where the code
//! said 0.005). Every numeric field whose doc says "Default X" (or "Default: X", "(default X") is held to the
//! struct's `Default`; each struct must document at least the stated number of fields, so a
//! struct whose docs lose their defaults fails too.

use serde::Serialize;

/// (field, documented default) for each numeric `pub` field of `strukt` in `src`.
pub(crate) fn documented(src: &str, strukt: &str) -> Vec<(String, f64)> {
    let start = src
        .find(&format!("pub struct {strukt} {{"))
        .unwrap_or_else(|| panic!("`pub struct {strukt}` not in its source"));
    let end = src[start..]
        .find("\n}\n")
        .map(|e| start + e)
        .expect("struct end");
    let mut out = Vec::new();
    let mut doc = String::new();
    for line in src[start..end].lines().skip(1).map(str::trim) {
        if let Some(d) = line.strip_prefix("///") {
            doc.push_str(d);
            doc.push(' ');
        } else if let Some((name, ty)) = line.strip_prefix("pub ").and_then(|r| r.split_once(':')) {
            let ty = ty.trim().trim_end_matches(',');
            let numeric = ["f64", "f32", "usize", "u64", "u32", "u8", "i64"].contains(&ty);
            if let (true, Some(k)) = (numeric, doc.find("Default").or_else(|| doc.find("default")))
            {
                let rest = doc[k + 7..].trim_start_matches([':', ' ']);
                let num: String = rest
                    .chars()
                    .take_while(|c| c.is_ascii_digit() || matches!(c, '.' | 'e' | '-' | '+'))
                    .collect();
                if let Ok(v) = num.trim_end_matches('.').parse::<f64>() {
                    out.push((name.trim().to_string(), v));
                }
            }
            doc.clear();
        } else if !line.starts_with("#[") {
            doc.clear();
        }
    }
    out
}

/// Holds the documented defaults of `strukt` (source `src`) to `value` (its `Default`); at least
/// `min_fields` must be documented.
pub(crate) fn check<T: Serialize>(src: &str, strukt: &str, value: &T, min_fields: usize) {
    let json = serde_json::to_value(value).expect("serializable");
    check_fields(src, strukt, min_fields, &|field| json[field].as_f64());
}

/// As [`check`], for a struct that is not `Serialize`: `get` gives a field's default.
pub(crate) fn check_fields(
    src: &str,
    strukt: &str,
    min_fields: usize,
    get: &dyn Fn(&str) -> Option<f64>,
) {
    let docs = documented(src, strukt);
    assert!(
        docs.len() >= min_fields,
        "{strukt}: only {} documented defaults ({docs:?})",
        docs.len()
    );
    for (field, v) in docs {
        let actual = get(&field).unwrap_or_else(|| panic!("{strukt}.{field}: not a number"));
        assert!(
            (actual - v).abs() <= 1e-12 * v.abs().max(1e-300),
            "{strukt}.{field}: doc says {v}, Default is {actual}"
        );
    }
}

#[test]
fn documented_defaults_match_default() {
    use crate::experiment as ex;
    use crate::sim;
    let material = include_str!("sim/material.rs");
    check(material, "Material", &sim::Material::default(), 6);
    check(material, "BondParams", &sim::BondParams::default(), 6);
    let system = include_str!("sim/system.rs");
    check(system, "BondFormation", &sim::BondFormation::default(), 3);
    check(
        include_str!("sim/stalk.rs"),
        "BandSpec",
        &sim::BandSpec::default(),
        2,
    );
    let scenario = include_str!("experiment/scenario.rs");
    check(
        scenario,
        "SimulationConfig",
        &ex::SimulationConfig::default(),
        7,
    );
    check(scenario, "ShearConfig", &ex::ShearConfig::default(), 7);
    check(scenario, "OutputConfig", &ex::OutputConfig::default(), 2);
    check(scenario, "BondsConfig", &ex::BondsConfig::default(), 3);
    check(scenario, "ClampConfig", &ex::ClampConfig::default(), 2);
    check(
        include_str!("experiment/sweep/slurm.rs"),
        "SlurmOptions",
        &ex::sweep::SlurmOptions::default(),
        2,
    );
    let cut = include_str!("experiment/cut/config.rs");
    check(cut, "CutConfig", &ex::CutConfig::default(), 6);
    check(cut, "FaceConfig", &ex::FaceConfig::default(), 2);
    let tool = include_str!("experiment/cut/tool.rs");
    check(
        tool,
        "ModularTool",
        &ex::cut::tool::ModularTool::default(),
        15,
    );
    check(tool, "DiscTool", &ex::cut::tool::DiscTool::default(), 7);
    // The section pipeline's stages (their flags' defaults are checked against these in
    // `cli::score`).
    check(
        include_str!("section/crop.rs"),
        "CropParams",
        &crate::section::CropParams::default(),
        7,
    );
    check(
        include_str!("section/blur.rs"),
        "BlurParams",
        &crate::section::BlurParams::default(),
        1,
    );
    check(
        include_str!("section/morph.rs"),
        "MorphParams",
        &crate::section::MorphParams::default(),
        1,
    );
    check(
        include_str!("section/defects.rs"),
        "DefectParams",
        &crate::section::DefectParams::default(),
        7,
    );
    check(
        include_str!("roughness.rs"),
        "RoughnessParams",
        &crate::roughness::RoughnessParams::default(),
        3,
    );
    let v = crate::render::ViewParams::default();
    check_fields(
        include_str!("render/view.rs"),
        "ViewParams",
        5,
        &|f| match f {
            "um_per_px" => Some(v.um_per_px),
            "azimuth_deg" => Some(v.azimuth_deg),
            "margin" => Some(v.margin),
            "depth" => Some(v.depth),
            "max_side_px" => Some(v.max_side_px as f64),
            _ => None,
        },
    );
    let fr = crate::render::FragmentParams::default();
    check_fields(
        include_str!("render/fragment.rs"),
        "FragmentParams",
        3,
        &|f| match f {
            "gap_tolerance" => Some(fr.gap_tolerance),
            "clamp_depth" => Some(fr.clamp_depth),
            "min_piece_frac" => Some(fr.min_piece_frac),
            _ => None,
        },
    );
    // A non-numeric default: the loose-particle choice, documented as an enum value.
    assert_eq!(fr.loose, crate::render::Loose::Keep);
    assert!(include_str!("render/fragment.rs")
        .contains("Keep or drop loose particles. Default [`Loose::Keep`]."));
    // The workbench.
    let o = crate::validate::Options::default();
    check_fields(
        include_str!("validate/workbench.rs"),
        "Options",
        3,
        &|f| match f {
            "folds" => Some(o.folds as f64),
            "alpha" => Some(o.alpha),
            "seed" => Some(o.seed as f64),
            _ => None,
        },
    );
    let l = crate::validate::LmOptions::default();
    check_fields(
        include_str!("validate/fit.rs"),
        "LmOptions",
        2,
        &|f| match f {
            "max_iter" => Some(l.max_iter as f64),
            "tol" => Some(l.tol),
            "fd_step" => Some(l.fd_step),
            "min_step" => Some(l.min_step),
            _ => None,
        },
    );
    let fp = crate::validate::forces::ForceParams::default();
    check_fields(
        include_str!("validate/forces.rs"),
        "ForceParams",
        2,
        &|f| match f {
            "threshold_sd" => Some(fp.threshold_sd),
            "min_gap_s" => Some(fp.min_gap_s),
            _ => None,
        },
    );
    let d = crate::validate::synth::Design::default();
    check_fields(
        include_str!("validate/synth.rs"),
        "Design",
        7,
        &|f| match f {
            "feed_m_s" => Some(d.feed_m_s),
            "p_pa" => Some(d.p_pa),
            "tau" => Some(d.tau),
            "k" => Some(d.k),
            "cuts_per_blade" => Some(d.cuts_per_blade as f64),
            "blocks" => Some(d.blocks as f64),
            "noise_rel" => Some(d.noise_rel),
            _ => None,
        },
    );
    let t = crate::model::ToolInputs::default();
    check_fields(
        include_str!("model/analytic.rs"),
        "ToolInputs",
        2,
        &|f| match f {
            "blades" => Some(t.blades),
            "blade_diameter_mm" => Some(t.blade_diameter_mm),
            _ => None,
        },
    );
}
