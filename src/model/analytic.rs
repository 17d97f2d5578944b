//! The study's analytic cutting-force model (Eq. 1–5), read with the study's own definitions:
//! "The blade has a diameter of D0"; "k is a proportional coefficient, D0 is the blade diameter
//! (mm), and d is the cutting depth (mm)"; R is the stalk's size.
//!
//! F_cut = √(F_t² + F_n²) (Eq. 1), F_n = p·A_c (Eq. 2), A_c = k·D0·d (Eq. 3), F_t = τ·A_s
//! (Eq. 4), with the shear area (Eq. 5)
//! A_s = (d²π/4)·√D0 when D0 ≫ R, and A_s = d·√((D0/2)² − (D0/2 − d)²) when D0 ≪ R.
//!
//! D0 is the blade diameter (a `blade_diameter_mm` column, or the tool's `[tools.NAME]`
//! geometry), d the cutting depth per blade pass (a `cut_depth_mm` column, or the kinematics
//! d = 60·v_f/(n·z) from feed speed v_f, rpm n and z blades), R the stalk radius
//! (`diameter_mm`/2). The branch of Eq. 5 is chosen per row by D0 vs R (D0 > R: "D0 ≫ R"), and
//! every row of one run must fall in the same branch, because τ has a different unit in each:
//! Pa·m^-½ when D0 ≫ R (A_s in m^2.5), Pa when D0 ≪ R. The depth is capped where the formula
//! stops making sense — at the stalk diameter 2R when D0 ≫ R (the blade cannot cut deeper than
//! the stalk), at D0/2 when D0 ≪ R (the chord is largest there) — and each cap is reported.
//! Radial force = F_n, tangential = F_t, resultant = F_cut. SI inside: m, Pa, N.

use super::{Model, Param, RowsView};
use crate::error::{Error, Result};
use std::collections::BTreeMap;

/// Blade geometry of one tool.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ToolInputs {
    /// Blades on the rotor z (count). Default 4.
    pub blades: f64,
    /// Blade diameter D0, mm (the study's D0). Default 200 mm.
    pub blade_diameter_mm: f64,
}

impl Default for ToolInputs {
    fn default() -> Self {
        ToolInputs {
            blades: 4.0,
            blade_diameter_mm: 200.0,
        }
    }
}

/// Inputs of the analytic model that are not fitted.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct AnalyticInputs {
    /// Geometry for rows whose tool is not listed in `tools` (the model file's `[inputs]`
    /// `blades`, `blade_diameter_mm`). Default: none — such a row is an error naming the known
    /// tools; with `tools` empty too, [`ToolInputs::default`] is used and the run says so.
    pub default_tool: Option<ToolInputs>,
    /// Geometry per value of the `tool` column. Default: empty.
    pub tools: BTreeMap<String, ToolInputs>,
    /// Stalk diameter 2R (mm) for a table without a `diameter_mm` column. Default: none (rows
    /// without a diameter cannot be predicted). Given while the table has the column: an error.
    pub diameter_mm: Option<f64>,
    /// Feed speed (m/s) for a table without `feed_m_s`. Default: none. Same rule.
    pub feed_m_s: Option<f64>,
    /// Rotor speed (rpm) for a table without `rpm`. Default: none. Same rule.
    pub rpm: Option<f64>,
}

/// Which branch of Eq. 5 a row falls in.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Branch {
    /// D0 ≫ R: A_s = (d²π/4)·√D0, τ in Pa·m^-½.
    BladeLarge,
    /// D0 ≪ R: A_s = d·√((D0/2)² − (D0/2 − d)²), τ in Pa.
    BladeSmall,
}

impl Branch {
    /// The branch for blade diameter `d0` and stalk radius `r` (same unit): D0 > R is D0 ≫ R.
    pub fn of(d0: f64, r: f64) -> Branch {
        if d0 > r {
            Branch::BladeLarge
        } else {
            Branch::BladeSmall
        }
    }
    /// The unit of τ in this branch.
    pub fn tau_unit(self) -> &'static str {
        match self {
            Branch::BladeLarge => "Pa·m^-½",
            Branch::BladeSmall => "Pa",
        }
    }
    fn formula(self) -> &'static str {
        match self {
            Branch::BladeLarge => "D0 ≫ R: A_s = (d²π/4)·√D0",
            Branch::BladeSmall => "D0 ≪ R: A_s = d·√((D0/2)² − (D0/2 − d)²)",
        }
    }
}

/// The analytic model of Eq. 1–5.
#[derive(Debug, Clone)]
pub struct Analytic {
    inputs: AnalyticInputs,
    params: Vec<Param>,
    obs: Vec<String>,
    /// Per prepared row: (D0·d, A_s) in m² and m² or m^2.5 (NaN when unusable).
    geom: Vec<(f64, f64)>,
    /// What the last [`Model::prepare`] read and decided, for the report.
    notes: Vec<String>,
    uses: Vec<String>,
}

impl Analytic {
    /// The model with default parameters: p = 0.1 MPa, τ = 1e6 free; k = 0.5 fixed (only the
    /// product p·k is identifiable from forces).
    pub fn new(inputs: AnalyticInputs) -> Self {
        Analytic {
            inputs,
            params: vec![
                Param::free(
                    "p_pa",
                    1.0e5,
                    1.0e3,
                    1.0e9,
                    "Pa",
                    "compressive stress under the blade edge",
                ),
                Param::free(
                    "tau",
                    1.0e6,
                    1.0e3,
                    1.0e9,
                    Branch::BladeLarge.tau_unit(),
                    "tissue shear strength (Eq. 4; its unit follows the branch of Eq. 5)",
                ),
                Param::free(
                    "k",
                    0.5,
                    1.0e-3,
                    10.0,
                    "1",
                    "compressed-area coefficient, A_c = k·D0·d",
                )
                .fixed(),
            ],
            obs: vec![
                "peak_radial_n".into(),
                "peak_tangential_n".into(),
                "peak_resultant_n".into(),
            ],
            geom: Vec::new(),
            notes: Vec::new(),
            uses: Vec::new(),
        }
    }

    /// Mutable parameters (to change initial values, bounds, free/fixed).
    pub fn params_mut(&mut self) -> &mut Vec<Param> {
        &mut self.params
    }

    /// The cut depth after the cap of `branch` (all lengths in one unit): at most the stalk
    /// diameter 2R when D0 ≫ R, at most D0/2 when D0 ≪ R.
    pub fn capped_depth(d0: f64, depth: f64, r: f64, branch: Branch) -> f64 {
        match branch {
            Branch::BladeLarge => depth.min(2.0 * r),
            Branch::BladeSmall => depth.min(d0 / 2.0),
        }
    }

    /// The geometry of one cut: blade diameter D0 (m), cut depth d (m, already capped), and
    /// the branch → (D0·d, A_s).
    pub fn geometry(d0: f64, d: f64, branch: Branch) -> (f64, f64) {
        let a_s = match branch {
            Branch::BladeLarge => d * d * std::f64::consts::PI / 4.0 * d0.sqrt(),
            Branch::BladeSmall => {
                let h = d0 / 2.0;
                d * (h * h - (h - d) * (h - d)).max(0.0).sqrt()
            }
        };
        (d0 * d, a_s)
    }

    /// Forces (radial, tangential) for geometry `(D0·d, A_s)` and `p`, `τ`, `k`.
    pub fn forces(geom: (f64, f64), p: f64, tau: f64, k: f64) -> (f64, f64) {
        (p * k * geom.0, tau * geom.1)
    }
}

fn span(v: &[f64]) -> String {
    let lo = v.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = v.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let f = |x: f64| crate::table::fmt_f64((x * 1e3).round() / 1e3);
    if lo == hi {
        f(lo)
    } else {
        format!("{}–{}", f(lo), f(hi))
    }
}

impl Model for Analytic {
    fn name(&self) -> &str {
        "analytic"
    }
    fn observables(&self) -> &[String] {
        &self.obs
    }
    fn is_derived(&self, i: usize) -> bool {
        i == 2
    }
    fn derive(&self, out: &mut [f64]) {
        out[2] = out[0].hypot(out[1]);
    }
    fn params(&self) -> &[Param] {
        &self.params
    }
    fn uses(&self) -> Vec<String> {
        if self.uses.is_empty() {
            [
                "blade_diameter_mm",
                "diameter_mm",
                "feed_m_s",
                "rpm",
                "cut_depth_mm",
            ]
            .iter()
            .map(|s| s.to_string())
            .collect()
        } else {
            self.uses.clone()
        }
    }
    fn notes(&self) -> Vec<String> {
        self.notes.clone()
    }

    fn prepare(&mut self, rows: RowsView<'_>) -> Result<Vec<Option<String>>> {
        let vars = rows.vars;
        let n = vars.n_rows;
        // A given input that the table also has is ambiguous: say so rather than pick one.
        for (key, given) in [
            ("diameter_mm", self.inputs.diameter_mm),
            ("feed_m_s", self.inputs.feed_m_s),
            ("rpm", self.inputs.rpm),
        ] {
            if let (Some(v), Some(_)) = (given, vars.index(key)) {
                return Err(Error::param(
                    format!("inputs.{key}"),
                    format!(
                        "is given ({v}) but the measurements have a `{key}` column, which would \
                         override it; remove one of the two"
                    ),
                ));
            }
        }
        let col = |name: &str| vars.index(name).map(|i| vars.columns[i].clone());
        let blade_col = col("blade_diameter_mm");
        let dia = col("diameter_mm");
        let feed = col("feed_m_s");
        let rpm = col("rpm");
        let depth = col("cut_depth_mm");
        let tool_c = rows.conditions.iter().position(|c| c == "tool");
        let pick = |v: &Option<Vec<f64>>, i: usize, dflt: Option<f64>| {
            v.as_ref().map(|c| c[i]).filter(|x| x.is_finite()).or(dflt)
        };
        let fallback = match self.inputs.default_tool {
            Some(t) => Some(t),
            None if self.inputs.tools.is_empty() => Some(ToolInputs::default()),
            None => None,
        };
        let mut notes = Vec::new();
        let mut used_default = 0usize;
        let mut why = vec![None; n];
        let mut geom = vec![(f64::NAN, f64::NAN); n];
        let mut depth_out = vec![f64::NAN; n];
        let mut speed_out = vec![f64::NAN; n];
        let (mut from_depth_col, mut from_kinematics) = (0usize, 0usize);
        let mut capped = 0usize;
        let mut branch_rows: [Vec<usize>; 2] = [Vec::new(), Vec::new()];
        let (mut d0s, mut rs) = (Vec::new(), Vec::new());
        let mut close = 0usize;
        for i in 0..n {
            let tool_name = tool_c.map(|c| rows.cond_keys[rows.cond_index[i]][c].as_str());
            let listed = tool_name.and_then(|t| self.inputs.tools.get(t)).copied();
            let row_d0 = pick(&blade_col, i, None);
            let tool = match (listed, fallback) {
                (Some(t), _) => Some(t),
                (None, Some(t)) => {
                    if row_d0.is_none() {
                        used_default += 1;
                    }
                    Some(t)
                }
                (None, None) => None,
            };
            let Some(tool) = tool.or_else(|| {
                // A blade_diameter_mm column gives D0; the blade count is needed only when
                // the depth comes from the kinematics.
                row_d0.map(|d| ToolInputs {
                    blades: f64::NAN,
                    blade_diameter_mm: d,
                })
            }) else {
                let known: Vec<&str> = self.inputs.tools.keys().map(String::as_str).collect();
                return Err(Error::param(
                    format!("tools.{}", tool_name.unwrap_or("?")),
                    format!(
                        "line {}: tool `{}` has no [tools.{}] geometry (known: {}) and the row \
                         has no blade_diameter_mm",
                        rows.lines.get(i).copied().unwrap_or(0),
                        tool_name.unwrap_or(""),
                        tool_name.unwrap_or("NAME"),
                        known.join(", ")
                    ),
                ));
            };
            let d0 = row_d0.unwrap_or(tool.blade_diameter_mm) * 1e-3;
            let Some(stalk) = pick(&dia, i, self.inputs.diameter_mm) else {
                why[i] = Some(
                    "no diameter_mm (the stalk's; give the column or `diameter_mm` in [inputs])"
                        .into(),
                );
                continue;
            };
            let r = stalk * 1e-3 / 2.0;
            let n_rpm = pick(&rpm, i, self.inputs.rpm);
            if let Some(n_rpm) = n_rpm {
                speed_out[i] = std::f64::consts::PI * d0 * n_rpm / 60.0;
            }
            let bite = match pick(&depth, i, None) {
                Some(d) => {
                    from_depth_col += 1;
                    d * 1e-3
                }
                None => match (pick(&feed, i, self.inputs.feed_m_s), n_rpm) {
                    (Some(v), Some(n_rpm)) if n_rpm > 0.0 && tool.blades > 0.0 => {
                        from_kinematics += 1;
                        60.0 * v / (n_rpm * tool.blades)
                    }
                    _ => {
                        why[i] = Some(
                            "no cut depth: needs cut_depth_mm, or feed_m_s, rpm and the tool's \
                             blades"
                                .into(),
                        );
                        continue;
                    }
                },
            };
            if !(d0 > 0.0 && r > 0.0 && bite > 0.0) {
                why[i] = Some(format!(
                    "blade diameter {} mm, stalk diameter {} mm and cut depth {} mm must be positive",
                    d0 * 1e3,
                    r * 2e3,
                    bite * 1e3
                ));
                continue;
            }
            let branch = Branch::of(d0, r);
            branch_rows[usize::from(branch == Branch::BladeSmall)].push(i);
            let ratio = d0 / r;
            if (0.1..10.0).contains(&ratio) {
                close += 1;
            }
            let d = Analytic::capped_depth(d0, bite, r, branch);
            if d < bite {
                capped += 1;
            }
            geom[i] = Analytic::geometry(d0, d, branch);
            depth_out[i] = d * 1e3;
            d0s.push(d0 * 1e3);
            rs.push(r * 1e3);
        }
        if !branch_rows[0].is_empty() && !branch_rows[1].is_empty() {
            let line = |i: usize| rows.lines.get(i).copied().unwrap_or(0);
            return Err(Error::param(
                "model",
                format!(
                    "rows fall in both branches of Eq. 5 ({} rows D0 ≫ R, e.g. line {}; {} rows \
                     D0 ≪ R, e.g. line {}), where τ has different units (Pa·m^-½, Pa); \
                     validate them separately",
                    branch_rows[0].len(),
                    line(branch_rows[0][0]),
                    branch_rows[1].len(),
                    line(branch_rows[1][0])
                ),
            ));
        }
        let branch = if branch_rows[1].is_empty() {
            Branch::BladeLarge
        } else {
            Branch::BladeSmall
        };
        self.params[1].unit = branch.tau_unit().into();
        if !d0s.is_empty() {
            notes.push(format!(
                "Eq. 5 branch {} for all {} predicted rows (blade diameter D0 {} mm vs stalk \
                 radius R {} mm); τ in {}",
                branch.formula(),
                d0s.len(),
                span(&d0s),
                span(&rs),
                branch.tau_unit()
            ));
        }
        if close > 0 {
            notes.push(format!(
                "{close} row(s) have D0/R between 0.1 and 10: neither D0 ≫ R nor D0 ≪ R holds well"
            ));
        }
        if used_default > 0 {
            let t = fallback.expect("used");
            notes.push(format!(
                "{used_default} row(s) use the default tool geometry ({} blades, D0 = {} mm){}",
                t.blades,
                t.blade_diameter_mm,
                if self.inputs.default_tool.is_some() {
                    " from [inputs]"
                } else {
                    ": no [tools.NAME] or blade_diameter_mm given"
                }
            ));
        }
        if capped > 0 {
            notes.push(format!(
                "{capped} row(s) have the cut depth capped at {} (Eq. 5 {})",
                match branch {
                    Branch::BladeLarge => "the stalk diameter 2R",
                    Branch::BladeSmall => "D0/2",
                },
                branch.formula()
            ));
        }
        let mut uses: Vec<String> = vec!["diameter_mm".into()];
        if blade_col.is_some() {
            uses.push("blade_diameter_mm".into());
        }
        if from_depth_col > 0 {
            uses.push("cut_depth_mm".into());
        }
        if from_kinematics > 0 {
            uses.extend(["feed_m_s".to_string(), "rpm".to_string()]);
        }
        if from_depth_col > 0 && (feed.is_some() || rpm.is_some()) {
            notes.push(format!(
                "cut depth from the cut_depth_mm column for {from_depth_col} row(s): feed_m_s and \
                 rpm are not used for the depth there{}",
                if from_kinematics > 0 {
                    format!(" (d = 60·v_f/(n·z) for the other {from_kinematics})")
                } else {
                    String::new()
                }
            ));
        }
        if depth.is_none() {
            vars.set("cut_depth_mm", depth_out);
        }
        if vars.index("cutting_speed_m_s").is_none() {
            vars.set("cutting_speed_m_s", speed_out);
        }
        self.geom = geom;
        self.notes = notes;
        self.uses = uses;
        Ok(why)
    }

    fn evaluate(&self, theta: &[f64]) -> Result<Vec<f64>> {
        let (p, tau, k) = (theta[0], theta[1], theta[2]);
        let mut out = Vec::with_capacity(self.geom.len() * 3);
        for &g in &self.geom {
            let (fr, ft) = Analytic::forces(g, p, tau, k);
            out.extend_from_slice(&[fr, ft, fr.hypot(ft)]);
        }
        Ok(out)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn equations_by_hand() {
        // Blade D0 = 240 mm, stalk R = 4 mm, d = 2.5 mm: D0 ≫ R.
        // A_c/k = 0.24·2.5e-3 = 6e-4 m²; A_s = (2.5e-3)²·π/4·√0.24 = 4.9087e-6·0.4899 = 2.4047e-6.
        let b = Branch::of(0.24, 4e-3);
        assert_eq!(b, Branch::BladeLarge);
        assert_eq!(b.tau_unit(), "Pa·m^-½");
        let g = Analytic::geometry(0.24, 2.5e-3, b);
        assert!((g.0 - 6e-4).abs() < 1e-15);
        assert!((g.1 - 2.404_7e-6).abs() < 1e-10, "{}", g.1);
        // F_n = p·k·A_c/k = 2e6·0.5·6e-4 = 600 N; F_t = 5e6·2.4047e-6 = 12.02 N.
        let (fr, ft) = Analytic::forces(g, 2e6, 5e6, 0.5);
        assert!((fr - 600.0).abs() < 1e-9);
        assert!((ft - 12.0235).abs() < 1e-3, "{ft}");
        // D0 ≫ R: the depth is capped at the stalk diameter 2R = 8 mm.
        assert_eq!(Analytic::capped_depth(0.24, 9e-3, 4e-3, b), 8e-3);
        // D0 ≪ R: blade D0 = 8 mm, stalk R = 100 mm, d = 2 mm: A_s = 2e-3·√(4e-3² − 2e-3²)
        // = 2e-3·√1.2e-5 = 6.9282e-6 m², τ in Pa.
        let b = Branch::of(8e-3, 0.1);
        assert_eq!(b, Branch::BladeSmall);
        assert_eq!(b.tau_unit(), "Pa");
        let g = Analytic::geometry(8e-3, 2e-3, b);
        assert!((g.1 - 6.928203e-6).abs() < 1e-11, "{}", g.1);
        // Depth capped at D0/2 = 4 mm: A_s = 4e-3·√(16e-6) = 1.6e-5.
        let d = Analytic::capped_depth(8e-3, 9e-3, 0.1, b);
        let g = Analytic::geometry(8e-3, d, b);
        assert!((g.0 - 3.2e-5).abs() < 1e-18 && (g.1 - 1.6e-5).abs() < 1e-15);
    }
}
