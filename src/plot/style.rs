//! One style for every figure: a palette that readers with colour-vision deficiencies can tell
//! apart (Okabe & Ito 2008, "Color universal design"), one set of font sizes, axis titles in
//! words with units instead of column names, axis ranges that make sense for one point, and the
//! rule for lines: measured points get markers, and a line joins two points only where the data
//! are continuous (neighbours on the sweep's grid), never across values that were not run.

use plotters::style::RGBColor;

/// Okabe–Ito colours, in the order series take them (blue, orange, bluish green, vermillion,
/// reddish purple, sky blue, black, a darkened yellow that shows on white).
pub const PALETTE: [RGBColor; 8] = [
    RGBColor(0, 114, 178),
    RGBColor(230, 159, 0),
    RGBColor(0, 158, 115),
    RGBColor(213, 94, 0),
    RGBColor(204, 121, 167),
    RGBColor(86, 180, 233),
    RGBColor(0, 0, 0),
    RGBColor(181, 166, 0),
];

/// Title, axis title, tick label, legend and note sizes (px) of a ~900 px wide figure.
pub const TITLE: u32 = 19;
/// Axis titles.
pub const AXIS: u32 = 16;
/// Tick labels.
pub const TICK: u32 = 14;
/// Legend entries.
pub const LEGEND: u32 = 14;
/// Small notes on a figure.
pub const NOTE: u32 = 12;
/// Grid lines.
pub const GRID: RGBColor = RGBColor(232, 232, 232);

/// The colour of series `i` of a categorical set (cycles after 8).
pub fn colour(i: usize) -> RGBColor {
    PALETTE[i % PALETTE.len()]
}

/// A dash pattern per series beyond the palette's 8 colours, so that series 0 and 8 differ:
/// (dash, gap) in px; `None` is a solid line.
pub fn dash(i: usize) -> Option<(u32, u32)> {
    match (i / PALETTE.len()) % 3 {
        0 => None,
        1 => Some((10, 5)),
        _ => Some((3, 4)),
    }
}

/// An axis title in words with its unit, for a column or scenario key: `blade_angle_deg` →
/// "blade edge angle (°)", `ra_c_line_um` → "Ra_c, tilt removed (µm)". Unknown names keep their
/// words (underscores as spaces) and get the unit their suffix names.
pub fn label(key: &str) -> String {
    let last = key.rsplit('.').next().unwrap_or(key);
    let known: &[(&str, &str)] = &[
        ("blade_angle_deg", "blade edge angle (°)"),
        ("tool.blade_angle_deg", "blade edge angle (°)"),
        ("azimuth_deg", "azimuth around the stalk (°)"),
        ("ra_c_um", "Ra_c (µm)"),
        ("ra_c_px", "Ra_c (px)"),
        ("ra_c_line_um", "Ra_c, tilt removed (µm)"),
        ("ra_c_line_px", "Ra_c, tilt removed (px)"),
        ("ra_c_mean_px", "Ra_c about the mean line (px)"),
        ("tilt_deg", "face tilt (°)"),
        ("peak_radial_n", "peak radial force F_n (N)"),
        ("peak_tangential_n", "peak tangential force F_t (N)"),
        ("peak_resultant_n", "peak resultant force F (N)"),
        ("peak_force_n", "peak force (N)"),
        ("particle_size_um", "particle diameter (µm)"),
        ("rotation_speed_rpm", "rotation speed (rpm)"),
        ("feed_speed_m_s", "feed speed (m/s)"),
        ("normal_strength_pa", "bond normal strength (Pa)"),
        ("shear_strength_pa", "bond shear strength (Pa)"),
        ("friction", "friction coefficient (–)"),
        ("time_ms", "time (ms)"),
        ("time_s", "time (s)"),
        ("valid_columns", "valid columns (count)"),
        ("energy_j", "cutting energy (J)"),
        ("bevel_angle_deg", "bevel angle (°)"),
        ("rpm", "tool speed (rpm)"),
        ("feed_m_s", "feed speed (m/s)"),
        ("tool_diameter_mm", "tool diameter (mm)"),
        ("tip_clearance_mm", "tip clearance (mm)"),
    ];
    if let Some((_, l)) = known.iter().find(|(k, _)| *k == key || *k == last) {
        return (*l).to_string();
    }
    if let Some((stem, unit)) = crate::stats::split_unit(last) {
        return format!("{} ({unit})", crate::stats::metric_label(stem));
    }
    crate::stats::metric_label(last)
}

/// The unit of a column or key as `label` names it (`peak_radial_n` → `N`), if it has one.
pub fn unit(key: &str) -> Option<String> {
    let l = label(key);
    let open = l.rfind(" (")?;
    l.strip_suffix(')').map(|x| x[open + 2..].to_string())
}

/// An axis range around data from `lo` to `hi`: 6 % padding, and for a single value (or equal
/// values) ±10 % of it (at least ±1), so one point does not get a 59.5–60.5 axis.
pub fn padded(lo: f64, hi: f64) -> (f64, f64) {
    if !(lo.is_finite() && hi.is_finite()) {
        return (0.0, 1.0);
    }
    if hi - lo <= 1e-9 * hi.abs().max(1.0) {
        let p = (0.1 * lo.abs()).max(1.0);
        return (lo - p, hi + p);
    }
    let p = 0.06 * (hi - lo);
    (lo - p, hi + p)
}

/// Splits points sorted by x into runs that a line may join: a gap wider than 1.5 × the
/// smallest spacing between distinct x values (the sweep's grid step) ends a run, so a line
/// never bridges values that were not run. Points sharing an x (replicates) stay in one run.
pub fn continuous_runs(pts: &[(f64, f64)]) -> Vec<Vec<(f64, f64)>> {
    let mut p: Vec<(f64, f64)> = pts.to_vec();
    p.sort_by(|a, b| a.0.total_cmp(&b.0));
    let step = p
        .windows(2)
        .map(|w| w[1].0 - w[0].0)
        .filter(|d| *d > 1e-12)
        .fold(f64::INFINITY, f64::min);
    let mut runs: Vec<Vec<(f64, f64)>> = Vec::new();
    for q in p {
        match runs.last_mut() {
            Some(r) if q.0 - r.last().expect("non-empty").0 <= 1.5 * step + 1e-12 => r.push(q),
            _ => runs.push(vec![q]),
        }
    }
    runs
}

/// Mean, sample SD and count of the y values at each distinct x (replicates: seeds, azimuths),
/// sorted by x.
pub fn by_x(pts: &[(f64, f64)]) -> Vec<(f64, f64, f64, usize)> {
    let mut p: Vec<(f64, f64)> = pts.to_vec();
    p.sort_by(|a, b| a.0.total_cmp(&b.0));
    let mut out: Vec<(f64, f64, f64, usize)> = Vec::new();
    let mut i = 0;
    while i < p.len() {
        let mut j = i;
        while j < p.len() && (p[j].0 - p[i].0).abs() <= 1e-9 * p[i].0.abs().max(1.0) {
            j += 1;
        }
        let ys: Vec<f64> = p[i..j].iter().map(|q| q.1).collect();
        let n = ys.len();
        let mean = ys.iter().sum::<f64>() / n as f64;
        let sd = if n > 1 {
            (ys.iter().map(|y| (y - mean).powi(2)).sum::<f64>() / (n - 1) as f64).sqrt()
        } else {
            0.0
        };
        out.push((p[i].0, mean, sd, n));
        i = j;
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn labels_are_words_with_units() {
        assert_eq!(label("blade_angle_deg"), "blade edge angle (°)");
        assert_eq!(label("tool.blade_angle_deg"), "blade edge angle (°)");
        assert_eq!(label("ra_c_line_um"), "Ra_c, tilt removed (µm)");
        assert_eq!(label("rz_um"), "Rz (µm)");
        assert_eq!(
            label("bonds.ip.normal_strength_pa"),
            "bond normal strength (Pa)"
        );
        assert_eq!(label("cutter_speed_mm"), "cutter speed (mm)");
        assert_eq!(label("rsk"), "Rsk");
    }

    #[test]
    fn one_point_gets_a_readable_range() {
        assert_eq!(padded(60.0, 60.0), (54.0, 66.0));
        assert_eq!(padded(0.0, 0.0), (-1.0, 1.0));
        let (a, b) = padded(10.0, 20.0);
        assert!((a - 9.4).abs() < 1e-12 && (b - 20.6).abs() < 1e-12);
    }

    #[test]
    fn lines_break_where_values_were_not_run() {
        // 10, 15, 20, 25, 30 run; 35–65 missing; 70, 75 run.
        let xs = [10.0, 15.0, 20.0, 25.0, 30.0, 70.0, 75.0];
        let pts: Vec<(f64, f64)> = xs.iter().map(|x| (*x, 1.0)).collect();
        let runs = continuous_runs(&pts);
        assert_eq!(runs.len(), 2);
        assert_eq!(runs[0].len(), 5);
        assert_eq!(runs[1], vec![(70.0, 1.0), (75.0, 1.0)]);
        // Replicates at one x stay together; one point is one run.
        assert_eq!(continuous_runs(&[(5.0, 1.0), (5.0, 2.0)]).len(), 1);
        assert_eq!(continuous_runs(&[(5.0, 1.0)]).len(), 1);
    }

    #[test]
    fn replicates_give_mean_and_sd() {
        let s = by_x(&[(20.0, 1.0), (10.0, 2.0), (20.0, 3.0)]);
        assert_eq!(s.len(), 2);
        assert_eq!(s[0], (10.0, 2.0, 0.0, 1));
        assert_eq!(s[1].0, 20.0);
        assert_eq!(s[1].1, 2.0);
        assert!((s[1].2 - 2f64.sqrt()).abs() < 1e-12);
        assert_eq!(s[1].3, 2);
    }

    #[test]
    fn neighbouring_series_differ() {
        // 15 sweep lines: no two share both colour and dash.
        let mut seen = std::collections::HashSet::new();
        for i in 0..15 {
            let c = colour(i);
            assert!(seen.insert((c.0, c.1, c.2, dash(i))), "series {i}");
        }
    }
}
