//! The validation workbench (design.md, "Model validation"): hold a model against
//! measurements, see where it fails, find the missing physical effect, add it, and watch the
//! error fall.
//!
//! [`Dataset`] reads any cutface table (scores, forces) or a user CSV; [`validate`] fits the
//! model, measures the error against the noise level, ranks conditions and covariates by how
//! badly the model misses them, and ranks candidate effects by cross-validated error with a
//! likelihood-ratio test guarding against effects that only fit noise. [`history`] keeps the
//! error of every run; [`forces`] turns raw bench force logs into per-cut rows; [`synth`]
//! generates data with a hidden effect, for tests and the walkthrough.

mod data;
mod diagnose;
mod fit;
pub mod forces;
pub mod history;
mod noise;
mod report;
mod stats;
pub mod synth;
mod walkthrough;
mod workbench;

pub use data::{Dataset, Roles, BOOKKEEPING, DEFAULT_CONDITIONS};
pub use diagnose::{Relation, VariableRank};
pub use fit::{levenberg_marquardt, FitOutcome, LmOptions};
pub use noise::{estimate as estimate_noise, NoiseSpec, ObsNoise};
pub use report::*;
pub use stats::{chi2_sf, f_sf, holm, spearman};
pub use walkthrough::walkthrough;
pub use workbench::{validate, Options, ResidualPanel, Run};

#[cfg(test)]
mod doc_default_tests {
    //! The docs of parameter fields state their defaults ("Default 8."); these tests check
    //! them against `Default`, so a changed default cannot leave a stale doc.

    /// (field, the number after "Default" in its doc) for every field of `strukt` in `src`.
    fn doc_defaults(src: &str, strukt: &str) -> Vec<(String, f64)> {
        let start = src
            .find(&format!("pub struct {strukt} {{"))
            .expect("struct");
        let body = &src[start..src[start..].find("\n}").map(|e| start + e).expect("end")];
        let mut out = Vec::new();
        let mut doc = String::new();
        for line in body.lines().skip(1) {
            let l = line.trim();
            if let Some(d) = l.strip_prefix("///") {
                doc.push_str(d);
                doc.push(' ');
            } else if let Some(f) = l.strip_prefix("pub ") {
                let name = f.split(':').next().expect("field").trim().to_string();
                if let Some(i) = doc.find("Default") {
                    let rest = doc[i + 7..].trim_start_matches([':', ' ']);
                    let tok: String = rest
                        .chars()
                        .take_while(|c| c.is_ascii_digit() || ".e-".contains(*c))
                        .collect();
                    if let Ok(v) = tok.trim_end_matches('.').parse::<f64>() {
                        out.push((name, v));
                    }
                }
                doc.clear();
            }
        }
        out
    }

    fn check(src: &str, strukt: &str, actual: &[(&str, f64)]) {
        let docs = doc_defaults(src, strukt);
        for (f, v) in actual {
            let d = docs
                .iter()
                .find(|(n, _)| n == f)
                .unwrap_or_else(|| panic!("{strukt}.{f}: no default in its doc"));
            assert!(
                (d.1 - v).abs() <= 1e-12 * v.abs(),
                "{strukt}.{f}: doc {} vs Default {v}",
                d.1
            );
        }
    }

    #[test]
    fn documented_defaults_match() {
        let o = super::Options::default();
        check(
            include_str!("workbench.rs"),
            "Options",
            &[
                ("folds", o.folds as f64),
                ("alpha", o.alpha),
                ("seed", o.seed as f64),
            ],
        );
        let l = super::LmOptions::default();
        check(
            include_str!("fit.rs"),
            "LmOptions",
            &[("max_iter", l.max_iter as f64), ("tol", l.tol)],
        );
        let f = super::forces::ForceParams::default();
        check(
            include_str!("forces.rs"),
            "ForceParams",
            &[("threshold_sd", f.threshold_sd), ("min_gap_s", f.min_gap_s)],
        );
        let d = super::synth::Design::default();
        check(
            include_str!("synth.rs"),
            "Design",
            &[
                ("feed_m_s", d.feed_m_s),
                ("cuts_per_blade", d.cuts_per_blade as f64),
                ("blocks", d.blocks as f64),
                ("noise_rel", d.noise_rel),
            ],
        );
        let t = crate::model::ToolInputs::default();
        check(
            include_str!("../model/analytic.rs"),
            "ToolInputs",
            &[
                ("blades", t.blades),
                ("blade_diameter_mm", t.blade_diameter_mm),
            ],
        );
    }
}
