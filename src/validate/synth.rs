//! A seeded generator of "measured" cutting forces: the analytic model plus effects the
//! workbench is not told about, plus relative noise, over a realistic design (blade angles
//! 10–75°, three rotor speeds, 50 cuts per blade, stalk diameter and moisture drawn per stalk).
//! Used by the hidden-effect tests, the benchmark and the shipped walkthrough data.

use super::data::{Dataset, Roles};
use crate::error::{Error, Result};
use crate::model::{
    builtin, AnalyticInputs, BaseCache, Effect, Evaluator, ModelKind, ModelSpec, ToolInputs,
};
use crate::table::Table;
use rand::{Rng, SeedableRng};
use rand_distr::{Distribution, Normal};

/// The experimental design and the true model.
#[derive(Debug, Clone, PartialEq)]
pub struct Design {
    /// Tools and their blade geometry. Default: `conventional` (4 blades, blade diameter
    /// D0 = 240 mm) and `modular` (4 blades, D0 = 180 mm).
    pub tools: Vec<(String, ToolInputs)>,
    /// Blade (wedge) angles, degrees. Default 10, 25, 40, 55, 75.
    pub blade_angles_deg: Vec<f64>,
    /// Rotor speeds, rpm, cycled along the cut order. Default 1200, 1800, 2400.
    pub rpm: Vec<f64>,
    /// Feed speed, m/s. Default 0.2.
    pub feed_m_s: f64,
    /// Cuts per blade (tool × angle); `cut_index` runs 1..=this. Default 50.
    pub cuts_per_blade: usize,
    /// Replicate blocks: the whole design repeated (a new blade each time). Default 1.
    pub blocks: usize,
    /// Relative noise SD of each force component. Default 0.05.
    pub noise_rel: f64,
    /// True p (Pa). Default 1e5, i.e. 0.1 MPa (F_n = p·k·D0·d ≈ 30 N for D0 = 240 mm, d = 2.5 mm).
    pub p_pa: f64,
    /// True τ, Pa·m^-½ (the D0 ≫ R branch of Eq. 5). Default 5e6 (F_t ≈ 12 N at d = 2.5 mm).
    pub tau: f64,
    /// k (fixed, the model's default 0.5).
    pub k: f64,
    /// Stalk diameter, mm: mean, SD, clipped to [min, max]. Default 8, 1, 5.5, 11.
    pub diameter_mm: (f64, f64, f64, f64),
    /// Moisture, %: mean, SD, min, max. Default 85, 4, 72, 95.
    pub moisture_pct: (f64, f64, f64, f64),
    /// Air temperature at the cut, °C, uniform in [a, b]. Default 12–30.
    pub temperature_c: (f64, f64),
}

impl Default for Design {
    fn default() -> Self {
        Design {
            tools: vec![
                (
                    "conventional".into(),
                    ToolInputs {
                        blades: 4.0,
                        blade_diameter_mm: 240.0,
                    },
                ),
                (
                    "modular".into(),
                    ToolInputs {
                        blades: 4.0,
                        blade_diameter_mm: 180.0,
                    },
                ),
            ],
            blade_angles_deg: vec![10.0, 25.0, 40.0, 55.0, 75.0],
            rpm: vec![1200.0, 1800.0, 2400.0],
            feed_m_s: 0.2,
            cuts_per_blade: 50,
            blocks: 1,
            noise_rel: 0.05,
            p_pa: 1.0e5,
            tau: 5.0e6,
            k: 0.5,
            diameter_mm: (8.0, 1.0, 5.5, 11.0),
            moisture_pct: (85.0, 4.0, 72.0, 95.0),
            temperature_c: (12.0, 30.0),
        }
    }
}

/// The value each built-in effect is hidden with in the tests and the walkthrough data.
pub fn default_truth(effect: &str) -> Option<f64> {
    Some(match effect {
        "wedge_angle" => 0.8,
        "rate_strengthening" => 0.25,
        "edge_wear" => 0.6,
        "diameter_scaling" => 0.6,
        "moisture_softening" => 0.02,
        "friction" => 0.6,
        _ => return None,
    })
}

impl Design {
    /// The analytic model as the experimenter knows it: the right tool geometry, default
    /// parameters, no effect.
    pub fn model(&self) -> ModelSpec {
        let mut inputs = AnalyticInputs::default();
        for (name, t) in &self.tools {
            inputs.tools.insert(name.clone(), *t);
        }
        let mut spec = ModelSpec::analytic();
        spec.kind = ModelKind::Analytic(crate::model::Analytic::new(inputs));
        spec.label = "analytic".into();
        spec
    }

    /// Model-file text equivalent to [`Design::model`].
    pub fn model_toml(&self) -> String {
        let mut s = String::from("# The analytic model (Eq. 1–5) with the bench's tool geometry: D0 is the blade diameter\n# (the study's definition), the stalk's size comes from the table's diameter_mm.\nmodel = \"analytic\"\n");
        for (name, t) in &self.tools {
            s.push_str(&format!(
                "\n[tools.{name}]\nblades = {}\nblade_diameter_mm = {}\n",
                t.blades, t.blade_diameter_mm
            ));
        }
        s
    }
}

fn clipped(rng: &mut impl Rng, (m, sd, lo, hi): (f64, f64, f64, f64)) -> f64 {
    let n = Normal::new(m, sd).expect("sd ≥ 0");
    n.sample(rng).clamp(lo, hi)
}

fn round(v: f64, digits: i32) -> f64 {
    let f = 10f64.powi(digits);
    (v * f).round() / f
}

/// Generates a forces table: `sample, tool, blade_angle_deg, feed_m_s, rpm, cut_index,
/// diameter_mm, moisture_pct, temperature_c, peak_radial_n, peak_tangential_n,
/// peak_resultant_n, time_to_peak_s, energy_j`, with `hidden` effects (effect, parameter
/// values) applied to the truth.
pub fn generate(design: &Design, hidden: &[(Effect, Vec<f64>)], seed: u64) -> Result<Table> {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let mut t = Table::new([
        "sample",
        "tool",
        "blade_angle_deg",
        "feed_m_s",
        "rpm",
        "cut_index",
        "diameter_mm",
        "moisture_pct",
        "temperature_c",
    ]);
    let mut k = 0;
    for _ in 0..design.blocks.max(1) {
        for (tool, _) in &design.tools {
            for &angle in &design.blade_angles_deg {
                for cut in 1..=design.cuts_per_blade {
                    k += 1;
                    let rpm = design.rpm[(cut - 1) % design.rpm.len()];
                    let d = round(clipped(&mut rng, design.diameter_mm), 2);
                    let m = round(clipped(&mut rng, design.moisture_pct), 1);
                    let temp = round(
                        rng.gen_range(design.temperature_c.0..=design.temperature_c.1),
                        1,
                    );
                    t.rows.push(vec![
                        format!("cut{k:05}"),
                        tool.clone(),
                        format!("{angle}"),
                        format!("{}", design.feed_m_s),
                        format!("{rpm}"),
                        format!("{cut}"),
                        format!("{d}"),
                        format!("{m}"),
                        format!("{temp}"),
                    ]);
                }
            }
        }
    }
    // Truth through the same model code the workbench fits with.
    let data = Dataset::from_table(&t, &Roles::default())?;
    let spec = design.model();
    let mut model = spec.build();
    let mut vars = data.vars.clone();
    let why = model.prepare(data.rows_view(&mut vars))?;
    if let Some(w) = why.iter().flatten().next() {
        return Err(Error::param("design", w.clone()));
    }
    let effects: Vec<&Effect> = hidden.iter().map(|(e, _)| e).collect();
    let cache = BaseCache::new();
    let ev = Evaluator::new(model.as_ref(), &vars, &cache, &effects)?;
    let mut theta = vec![design.p_pa, design.tau, design.k];
    for (e, v) in hidden {
        if v.len() != e.params.len() {
            return Err(Error::param(
                format!("hidden effect {}", e.name),
                format!("needs {} parameter value(s)", e.params.len()),
            ));
        }
        theta.extend_from_slice(v);
    }
    let pred = ev.predict(&theta)?;
    let no = model.observables().len();
    let noise = Normal::new(0.0, design.noise_rel).expect("noise ≥ 0");
    let cols = [
        "peak_radial_n",
        "peak_tangential_n",
        "peak_resultant_n",
        "time_to_peak_s",
        "energy_j",
    ];
    for c in cols {
        t.add_column(c, "");
    }
    let speed = vars
        .index("cutting_speed_m_s")
        .expect("analytic derives it");
    for (i, row) in t.rows.iter_mut().enumerate() {
        let fr = pred[i * no] * (1.0 + noise.sample(&mut rng));
        let ft = pred[i * no + 1] * (1.0 + noise.sample(&mut rng));
        let fres = fr.hypot(ft);
        // The stalk's diameter: the edge reaches its mid-plane at the peak.
        let stalk = data
            .vars
            .get(data.vars.index("diameter_mm").expect("column"), i)
            * 1e-3;
        let v = vars.get(speed, i);
        let ttp = 0.5 * stalk / v * (1.0 + noise.sample(&mut rng));
        let energy = 0.5 * fres * stalk * (1.0 + noise.sample(&mut rng));
        let n = row.len();
        row[n - 5] = format!("{}", round(fr, 4));
        row[n - 4] = format!("{}", round(ft, 4));
        row[n - 3] = format!("{}", round(fres, 4));
        row[n - 2] = format!("{:.3e}", ttp);
        row[n - 1] = format!("{}", round(energy, 6));
    }
    Ok(t)
}

/// A built-in effect hidden at its [`default_truth`].
pub fn hidden_builtin(name: &str) -> Result<(Effect, Vec<f64>)> {
    let e =
        builtin(name).ok_or_else(|| Error::param("hidden", format!("unknown effect `{name}`")))?;
    let v = default_truth(name).ok_or_else(|| Error::param("hidden", name.to_string()))?;
    Ok((e, vec![v]))
}

/// Seed of the shipped walkthrough data.
pub const WALKTHROUGH_SEED: u64 = 2024;

/// Effects hidden in the shipped walkthrough data: strain-rate strengthening and edge wear.
pub const WALKTHROUGH_HIDDEN: &[&str] = &["rate_strengthening", "edge_wear"];

/// The user effects file shipped with the walkthrough (an effect the library does not have).
pub const WALKTHROUGH_EFFECTS_TOML: &str = r#"# User-defined effects: a formula over condition/covariate columns and fitted parameters.
# No Rust needed: `cutface validate --effects effects.toml` makes them candidates,
# `--with temperature_softening` adds one to the model.

[effect.temperature_softening]
description = "warm tissue is softer: forces fall by a per kelvin above 20 °C"
factor = "1 - a * (temperature_c - 20)"
on = ["peak_*_n"]
params.a = { value = 0.0, lo = -0.05, hi = 0.05, unit = "1/K" }
"#;

/// The shipped walkthrough data: (bench forces table, model TOML). The table has the
/// [`WALKTHROUGH_HIDDEN`] effects at their [`default_truth`], 5 % noise, and three cuts whose
/// force log failed (`status = failed`, no forces) to show that they are excluded.
pub fn walkthrough_data() -> Result<(Table, String)> {
    let d = Design::default();
    let hidden: Vec<(Effect, Vec<f64>)> = WALKTHROUGH_HIDDEN
        .iter()
        .map(|n| hidden_builtin(n))
        .collect::<Result<_>>()?;
    let mut t = generate(&d, &hidden, WALKTHROUGH_SEED)?;
    t.add_column("status", "ok");
    t.add_column("error", "");
    let force_cols: Vec<usize> = [
        "peak_radial_n",
        "peak_tangential_n",
        "peak_resultant_n",
        "time_to_peak_s",
        "energy_j",
    ]
    .iter()
    .map(|c| t.col(c).expect("generated"))
    .collect();
    let (st, er) = (
        t.col("status").expect("added"),
        t.col("error").expect("added"),
    );
    for i in [17, 203, 388] {
        for &c in &force_cols {
            t.rows[i][c].clear();
        }
        t.rows[i][st] = "failed".into();
        t.rows[i][er] = "no contact found in the force log".into();
    }
    Ok((t, d.model_toml()))
}

/// Every file shipped in `fixtures/validate/`, as (relative path, bytes): the walkthrough's
/// bench table, model and effects files, and two small bench force logs with their manifest.
/// A test checks the shipped files against this (and rewrites them with `CUTFACE_REGEN=1`).
pub fn shipped_fixtures() -> Result<Vec<(String, Vec<u8>)>> {
    let (bench, model) = walkthrough_data()?;
    let mut out = vec![
        ("bench.csv".to_string(), bench.to_csv_bytes()),
        ("model.toml".to_string(), model.into_bytes()),
        (
            "effects.toml".to_string(),
            WALKTHROUGH_EFFECTS_TOML.as_bytes().to_vec(),
        ),
    ];
    // Two logs at 2 kHz: one cut (radial 31 N, tangential 14 N over 12 ms) and a log with
    // two cuts; offsets and 0.2 N noise as a charge amplifier gives them.
    let logs = [
        (
            "logs/cut_001.csv",
            vec![(0.08, 0.012, 31.0, 14.0)],
            (0.8, -0.4),
            11,
        ),
        (
            "logs/cut_002.csv",
            vec![(0.06, 0.012, 24.0, 11.0), (0.16, 0.015, 27.0, 12.5)],
            (-0.3, 0.5),
            12,
        ),
    ];
    for (name, cuts, off, seed) in logs {
        let t = super::forces::synthetic_log(2000.0, 0.22, &cuts, off, 0.2, seed);
        out.push((name.to_string(), t.to_csv_bytes()));
    }
    let manifest = "path,tool,blade_angle_deg,feed_m_s,rpm,cut_index,diameter_mm,moisture_pct,cutting_speed_m_s\n\
                    logs/cut_001.csv,modular,25,0.2,1800,1,8.1,84.2,17.0\n\
                    logs/cut_002.csv,modular,25,0.2,1800,2,7.6,86.0,17.0\n";
    out.push((
        "logs_manifest.csv".to_string(),
        manifest.as_bytes().to_vec(),
    ));
    Ok(out)
}
