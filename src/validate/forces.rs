//! Bench force logs → per-cut rows of the forces table (docs/design.md, "Tables").
//!
//! A log is a CSV of time plus force channels with units in the header (`time_ms`,
//! `radial (N)`, `Ft [mN]`) or given as parameters. Each channel's zero offset is removed
//! using the pre-contact baseline; an optional zero-phase 2nd-order Butterworth low-pass
//! filters it; contact events are where the resultant rises above the baseline noise; each
//! event gives a row: radial, tangential and resultant peaks, time from contact to the
//! resultant's peak, impulse ∫|F| dt, and energy (work of the tangential force, ∫ F_t ds,
//! from a displacement channel or a cutting speed).

use crate::error::{Error, Result};
use crate::table::{fmt_f64, Table};
use std::path::{Path, PathBuf};

/// How force logs are read and analysed.
#[derive(Debug, Clone, PartialEq)]
pub struct ForceParams {
    /// Time column (default: the first column named `time…` or `t`).
    pub time_column: Option<String>,
    /// Radial (normal, compressive) force column (default: a column named like `radial`,
    /// `fr`, `fn`, `normal`).
    pub radial: Option<String>,
    /// Tangential (cutting-direction) force column (default: `tangential`, `ft`, `shear`).
    pub tangential: Option<String>,
    /// Displacement column for the energy (default: a column named like `disp`, `position`,
    /// `x_mm`; none: use `cutting_speed_m_s`).
    pub displacement: Option<String>,
    /// Time unit when the header has none (`s`, `ms`, `us`). Default: from the header, else s.
    pub time_unit: Option<String>,
    /// Force unit when the header has none (`N`, `mN`, `kN`, `lbf`). Default: header, else N.
    pub force_unit: Option<String>,
    /// Pre-contact baseline length, s. Default: none = the first 10 % of the record.
    pub baseline_s: Option<f64>,
    /// Low-pass cut-off, Hz. Default: none (no filter).
    pub lowpass_hz: Option<f64>,
    /// Contact threshold in baseline noise SDs (the threshold is also at least 2 % of the
    /// record's peak). Default 8.
    pub threshold_sd: f64,
    /// Contact events closer than this merge, s. Default 0.005.
    pub min_gap_s: f64,
    /// Cutting speed for the energy when there is no displacement column, m/s. Default none.
    pub cutting_speed_m_s: Option<f64>,
}

impl Default for ForceParams {
    fn default() -> Self {
        ForceParams {
            time_column: None,
            radial: None,
            tangential: None,
            displacement: None,
            time_unit: None,
            force_unit: None,
            baseline_s: None,
            lowpass_hz: None,
            threshold_sd: 8.0,
            min_gap_s: 0.005,
            cutting_speed_m_s: None,
        }
    }
}

/// One cut found in a log.
#[derive(Debug, Clone, PartialEq)]
pub struct CutForces {
    /// 1-based event number within the log.
    pub event: usize,
    /// Peak |radial force|, N.
    pub peak_radial_n: f64,
    /// Peak |tangential force|, N.
    pub peak_tangential_n: f64,
    /// Peak resultant √(F_r² + F_t²), N.
    pub peak_resultant_n: f64,
    /// Time from contact onset to the resultant's peak, s.
    pub time_to_peak_s: f64,
    /// ∫ resultant dt over the contact, N·s.
    pub impulse_n_s: f64,
    /// ∫ |F_t| ds over the contact, J (NaN without displacement or speed).
    pub energy_j: f64,
    /// Contact duration, s.
    pub contact_s: f64,
    /// Baseline noise SD of the resultant, N.
    pub baseline_noise_n: f64,
}

/// A log's channels in SI.
#[derive(Debug, Clone, PartialEq)]
pub struct ForceLog {
    /// Time, s.
    pub time_s: Vec<f64>,
    /// Radial force, N.
    pub radial_n: Vec<f64>,
    /// Tangential force, N.
    pub tangential_n: Vec<f64>,
    /// Displacement, m, when the log has it.
    pub displacement_m: Option<Vec<f64>>,
}

/// Splits a header like `time (ms)`, `Fr [mN]`, `radial_n` into (name, unit).
fn name_unit(h: &str) -> (String, Option<String>) {
    let h = h.trim();
    for (o, c) in [('(', ')'), ('[', ']')] {
        if let (Some(a), Some(b)) = (h.find(o), h.rfind(c)) {
            if a < b {
                return (
                    h[..a].trim().to_ascii_lowercase(),
                    Some(h[a + 1..b].trim().to_string()),
                );
            }
        }
    }
    let l = h.to_ascii_lowercase();
    if let Some(i) = l.rfind('_') {
        let u = &l[i + 1..];
        if ["s", "ms", "us", "n", "mn", "kn", "lbf", "m", "mm", "um"].contains(&u) {
            return (l[..i].to_string(), Some(h[i + 1..].to_string()));
        }
    }
    (l, None)
}

fn time_factor(u: &str) -> Option<f64> {
    Some(match u.to_ascii_lowercase().as_str() {
        "s" | "sec" => 1.0,
        "ms" => 1e-3,
        "us" | "µs" | "μs" => 1e-6,
        _ => return None,
    })
}

fn force_factor(u: &str) -> Option<f64> {
    Some(match u.to_ascii_lowercase().as_str() {
        "n" => 1.0,
        "mn" => 1e-3,
        "kn" => 1e3,
        "lbf" => 4.448_221_615_260_5,
        _ => return None,
    })
}

fn length_factor(u: &str) -> Option<f64> {
    Some(match u.to_ascii_lowercase().as_str() {
        "m" => 1.0,
        "mm" => 1e-3,
        "um" | "µm" | "μm" => 1e-6,
        _ => return None,
    })
}

fn find_col(
    t: &Table,
    given: &Option<String>,
    names: &[&str],
    what: &str,
) -> Result<Option<usize>> {
    if let Some(g) = given {
        return t.require(g).map(Some);
    }
    let hits: Vec<usize> = (0..t.columns.len())
        .filter(|&i| {
            let (n, _) = name_unit(&t.columns[i]);
            names
                .iter()
                .any(|k| n == *k || (k.len() > 3 && n.contains(k)))
        })
        .collect();
    match hits.as_slice() {
        [] => Ok(None),
        [i] => Ok(Some(*i)),
        _ => Err(Error::column(
            t.path.as_deref(),
            hits.iter()
                .map(|&i| t.columns[i].clone())
                .collect::<Vec<_>>()
                .join(", "),
            format!("several columns look like the {what} channel: name one with --{what}"),
        )),
    }
}

/// Reads a force log (see the module doc).
pub fn read_log(path: &Path, p: &ForceParams) -> Result<ForceLog> {
    let t = Table::read_csv(path)?;
    let tc = find_col(&t, &p.time_column, &["time", "t"], "time")?.ok_or_else(|| {
        Error::column(
            Some(path),
            "time",
            format!("no time column (the log has: {})", t.columns.join(", ")),
        )
    })?;
    let rc = find_col(
        &t,
        &p.radial,
        &["radial", "fr", "f_r", "fn", "f_n", "normal"],
        "radial",
    )?;
    let gc = find_col(
        &t,
        &p.tangential,
        &["tangential", "ft", "f_t", "shear", "cutting"],
        "tangential",
    )?;
    let (Some(rc), Some(gc)) = (rc, gc) else {
        return Err(Error::column(
            Some(path),
            t.columns.join(", "),
            "cannot tell the radial and tangential channels: name them with --radial and --tangential",
        ));
    };
    let dc = find_col(
        &t,
        &p.displacement,
        &["disp", "displacement", "position", "x"],
        "displacement",
    )?;
    let unit_of = |c: usize,
                   given: &Option<String>,
                   f: fn(&str) -> Option<f64>,
                   dflt: &str,
                   what: &str|
     -> Result<f64> {
        let (_, hu) = name_unit(&t.columns[c]);
        let u = given.clone().or(hu).unwrap_or_else(|| dflt.to_string());
        f(&u).ok_or_else(|| {
            Error::column(
                Some(path),
                &t.columns[c],
                format!("unknown {what} unit `{u}`"),
            )
        })
    };
    let ft = unit_of(tc, &p.time_unit, time_factor, "s", "time")?;
    let fr = unit_of(rc, &p.force_unit, force_factor, "N", "force")?;
    let fg = unit_of(gc, &p.force_unit, force_factor, "N", "force")?;
    let col = |c: usize, f: f64| -> Result<Vec<f64>> {
        t.rows
            .iter()
            .enumerate()
            .map(|(i, r)| match crate::table::parse_cell(&r[c]) {
                Ok(Some(v)) => Ok(v * f),
                _ => Err(Error::column(
                    Some(path),
                    &t.columns[c],
                    format!("line {}: `{}` is not a number", i + 2, r[c]),
                )),
            })
            .collect()
    };
    let time_s = col(tc, ft)?;
    if time_s.len() < 10 {
        return Err(Error::parse(
            path,
            None,
            format!("only {} samples (need ≥ 10)", time_s.len()),
        ));
    }
    if let Some(i) = time_s.windows(2).position(|w| w[1] <= w[0]) {
        return Err(Error::parse(path, Some(i + 3), "time does not increase"));
    }
    let displacement_m = match dc {
        Some(c) => {
            let (_, hu) = name_unit(&t.columns[c]);
            let u = hu.unwrap_or_else(|| "m".into());
            let f = length_factor(&u).ok_or_else(|| {
                Error::column(
                    Some(path),
                    &t.columns[c],
                    format!("unknown length unit `{u}`"),
                )
            })?;
            Some(col(c, f)?)
        }
        None => None,
    };
    Ok(ForceLog {
        time_s,
        radial_n: col(rc, fr)?,
        tangential_n: col(gc, fg)?,
        displacement_m,
    })
}

/// Zero-phase 2nd-order Butterworth low-pass (forward then backward), cut-off `fc` Hz at
/// sampling rate `fs` Hz.
pub fn lowpass(x: &[f64], fc: f64, fs: f64) -> Vec<f64> {
    let k = (std::f64::consts::PI * fc / fs).tan();
    let s2 = std::f64::consts::SQRT_2;
    let norm = 1.0 / (1.0 + s2 * k + k * k);
    let b0 = k * k * norm;
    let (b1, b2) = (2.0 * b0, b0);
    let a1 = 2.0 * (k * k - 1.0) * norm;
    let a2 = (1.0 - s2 * k + k * k) * norm;
    let pass = |v: &[f64]| -> Vec<f64> {
        let mut y = vec![0.0; v.len()];
        // Start in steady state at the first sample, so the offset does not ring.
        let (mut x1, mut x2) = (v[0], v[0]);
        let (mut y1, mut y2) = (v[0], v[0]);
        for (i, &xi) in v.iter().enumerate() {
            let yi = b0 * xi + b1 * x1 + b2 * x2 - a1 * y1 - a2 * y2;
            x2 = x1;
            x1 = xi;
            y2 = y1;
            y1 = yi;
            y[i] = yi;
        }
        y
    };
    let f = pass(x);
    let mut r: Vec<f64> = f.into_iter().rev().collect();
    r = pass(&r);
    r.reverse();
    r
}

fn mean_sd(v: &[f64]) -> (f64, f64) {
    let n = v.len() as f64;
    let m = v.iter().sum::<f64>() / n;
    let s = (v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (n - 1.0).max(1.0)).sqrt();
    (m, s)
}

/// Finds the cuts in a log.
pub fn analyse(log: &ForceLog, p: &ForceParams, path: &Path) -> Result<Vec<CutForces>> {
    let t = &log.time_s;
    let n = t.len();
    let dt = {
        let mut d: Vec<f64> = t.windows(2).map(|w| w[1] - w[0]).collect();
        d.sort_by(f64::total_cmp);
        d[d.len() / 2]
    };
    let fs = 1.0 / dt;
    let nb = match p.baseline_s {
        Some(b) if b > 0.0 => t.iter().take_while(|&&x| x - t[0] < b).count(),
        Some(b) => {
            return Err(Error::param(
                "baseline_s",
                format!("must be positive, got {b}"),
            ))
        }
        None => n / 10,
    };
    if nb < 5 {
        return Err(Error::param(
            "baseline_s",
            format!(
                "{}: the baseline has {nb} samples (need ≥ 5 before contact)",
                path.display()
            ),
        ));
    }
    let mut fr = log.radial_n.clone();
    let mut ft = log.tangential_n.clone();
    if let Some(fc) = p.lowpass_hz {
        if !(fc > 0.0 && fc < fs / 2.0) {
            return Err(Error::param(
                "lowpass_hz",
                format!(
                    "{}: cut-off {fc} Hz must lie in (0, {} Hz) (half the sampling rate)",
                    path.display(),
                    fs / 2.0
                ),
            ));
        }
        fr = lowpass(&fr, fc, fs);
        ft = lowpass(&ft, fc, fs);
    }
    let (mr, sr) = mean_sd(&fr[..nb]);
    let (mt, st) = mean_sd(&ft[..nb]);
    for v in &mut fr {
        *v -= mr;
    }
    for v in &mut ft {
        *v -= mt;
    }
    let res: Vec<f64> = fr.iter().zip(&ft).map(|(a, b)| a.hypot(*b)).collect();
    let noise = sr.hypot(st);
    let peak_all = res.iter().copied().fold(0.0, f64::max);
    let thr = (p.threshold_sd * noise).max(0.02 * peak_all);
    // Contact intervals [a, b] (inclusive) above the threshold, merged across short gaps.
    let mut events: Vec<(usize, usize)> = Vec::new();
    let mut i = nb;
    while i < n {
        if res[i] > thr {
            let a = i;
            while i + 1 < n && res[i + 1] > thr {
                i += 1;
            }
            match events.last_mut() {
                Some(last) if t[a] - t[last.1] < p.min_gap_s => last.1 = i,
                _ => events.push((a, i)),
            }
        }
        i += 1;
    }
    events.retain(|(a, b)| b - a >= 2);
    if events.is_empty() {
        return Err(Error::Stats(format!(
            "{}: no contact found (the resultant never exceeds {:.3} N = {} × baseline noise)",
            path.display(),
            thr,
            p.threshold_sd
        )));
    }
    let floor = 3.0 * noise;
    let mut out = Vec::new();
    for (k, &(a, b)) in events.iter().enumerate() {
        // Onset and end: where the resultant is back within the noise.
        let mut a0 = a;
        while a0 > nb && res[a0 - 1] > floor {
            a0 -= 1;
        }
        let mut b1 = b;
        while b1 + 1 < n && res[b1 + 1] > floor {
            b1 += 1;
        }
        let seg = a0..=b1;
        let ipk = seg
            .clone()
            .max_by(|&x, &y| res[x].total_cmp(&res[y]))
            .expect("non-empty");
        let mut impulse = 0.0;
        let mut energy = 0.0;
        for j in a0..b1 {
            let h = t[j + 1] - t[j];
            impulse += 0.5 * (res[j] + res[j + 1]) * h;
            let ds = match (&log.displacement_m, p.cutting_speed_m_s) {
                (Some(x), _) => (x[j + 1] - x[j]).abs(),
                (None, Some(v)) => v * h,
                (None, None) => f64::NAN,
            };
            energy += 0.5 * (ft[j].abs() + ft[j + 1].abs()) * ds;
        }
        out.push(CutForces {
            event: k + 1,
            peak_radial_n: seg.clone().map(|j| fr[j].abs()).fold(0.0, f64::max),
            peak_tangential_n: seg.clone().map(|j| ft[j].abs()).fold(0.0, f64::max),
            peak_resultant_n: res[ipk],
            time_to_peak_s: t[ipk] - t[a0],
            impulse_n_s: impulse,
            energy_j: energy,
            contact_s: t[b1] - t[a0],
            baseline_noise_n: noise,
        });
    }
    Ok(out)
}

/// Columns the forces table adds after the manifest's.
pub const FORCE_COLUMNS: &[&str] = &[
    "event",
    "peak_radial_n",
    "peak_tangential_n",
    "peak_resultant_n",
    "time_to_peak_s",
    "impulse_n_s",
    "energy_j",
    "contact_s",
    "baseline_noise_n",
    "status",
    "error",
];

/// The forces table of `logs`: one row per cut; manifest columns (matched on `path`, by the
/// path as given or its file name) first. A log that cannot be read gives a `failed` row.
/// Returns the table, the number of failed logs, and logs not found in the manifest.
pub fn forces_table(
    logs: &[PathBuf],
    manifest: Option<&Table>,
    p: &ForceParams,
) -> Result<(Table, usize, Vec<String>)> {
    let mcols: Vec<String> = match manifest {
        Some(m) => {
            m.require("path")?;
            m.columns.clone()
        }
        None => vec!["path".into()],
    };
    let mut cols = mcols.clone();
    for c in FORCE_COLUMNS {
        if !cols.iter().any(|x| x == c) {
            cols.push(c.to_string());
        }
    }
    let mut table = Table::new(cols.clone());
    let mut failed = 0;
    let mut unmatched = Vec::new();
    let file_name = |s: &str| {
        Path::new(s)
            .file_name()
            .map(|f| f.to_string_lossy().into_owned())
    };
    for log in logs {
        let shown = log.display().to_string();
        let mrow: Option<&Vec<String>> = manifest.and_then(|m| {
            let pc = m.col("path").expect("required");
            m.rows.iter().find(|r| r[pc] == shown).or_else(|| {
                m.rows
                    .iter()
                    .find(|r| file_name(&r[pc]) == file_name(&shown))
            })
        });
        if manifest.is_some() && mrow.is_none() {
            unmatched.push(shown.clone());
        }
        let mut params = p.clone();
        if params.cutting_speed_m_s.is_none() {
            if let (Some(m), Some(r)) = (manifest, mrow) {
                if let Some(c) = m.col("cutting_speed_m_s") {
                    params.cutting_speed_m_s = crate::table::parse_cell(&r[c]).ok().flatten();
                }
            }
        }
        let base: Vec<(String, String)> = mcols
            .iter()
            .enumerate()
            .map(|(i, c)| {
                let v = match mrow {
                    Some(r) => r[i].clone(),
                    None if c == "path" => shown.clone(),
                    None => String::new(),
                };
                (c.clone(), v)
            })
            .collect();
        let push = |table: &mut Table, extra: Vec<(&str, String)>| {
            let mut cells: Vec<(&str, String)> =
                base.iter().map(|(k, v)| (k.as_str(), v.clone())).collect();
            cells.extend(extra);
            table.push_named(&cells);
        };
        match read_log(log, &params).and_then(|l| analyse(&l, &params, log)) {
            Ok(cuts) => {
                for c in cuts {
                    push(
                        &mut table,
                        vec![
                            ("event", c.event.to_string()),
                            ("peak_radial_n", fmt_f64(c.peak_radial_n)),
                            ("peak_tangential_n", fmt_f64(c.peak_tangential_n)),
                            ("peak_resultant_n", fmt_f64(c.peak_resultant_n)),
                            ("time_to_peak_s", fmt_f64(c.time_to_peak_s)),
                            ("impulse_n_s", fmt_f64(c.impulse_n_s)),
                            ("energy_j", fmt_f64(c.energy_j)),
                            ("contact_s", fmt_f64(c.contact_s)),
                            ("baseline_noise_n", fmt_f64(c.baseline_noise_n)),
                            ("status", "ok".into()),
                        ],
                    );
                }
            }
            Err(e) => {
                failed += 1;
                push(
                    &mut table,
                    vec![("status", "failed".into()), ("error", e.to_string())],
                );
            }
        }
    }
    Ok((table, failed, unmatched))
}

/// A synthetic bench log: baseline noise, then one half-sine force pulse per cut.
/// `cuts[i] = (start_s, duration_s, peak_radial_n, peak_tangential_n)`. Written with
/// `time_ms, radial_n, tangential_n` columns; offsets `offset_n` are added to both channels.
pub fn synthetic_log(
    rate_hz: f64,
    length_s: f64,
    cuts: &[(f64, f64, f64, f64)],
    offset_n: (f64, f64),
    noise_n: f64,
    seed: u64,
) -> Table {
    use rand::SeedableRng;
    use rand_distr::{Distribution, Normal};
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let nd = Normal::new(0.0, noise_n).expect("noise ≥ 0");
    let mut t = Table::new(["time_ms", "radial_n", "tangential_n"]);
    let n = (length_s * rate_hz).round() as usize;
    for i in 0..n {
        let ts = i as f64 / rate_hz;
        let (mut r, mut g) = (offset_n.0, offset_n.1);
        for &(s, d, pr, pt) in cuts {
            if ts >= s && ts <= s + d {
                let w = (std::f64::consts::PI * (ts - s) / d).sin();
                r += pr * w;
                g += pt * w;
            }
        }
        r += nd.sample(&mut rng);
        g += nd.sample(&mut rng);
        t.rows.push(vec![
            format!("{:.3}", ts * 1e3),
            format!("{r:.4}"),
            format!("{g:.4}"),
        ]);
    }
    t
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn header_units() {
        assert_eq!(name_unit("time (ms)"), ("time".into(), Some("ms".into())));
        assert_eq!(name_unit("Fr [mN]"), ("fr".into(), Some("mN".into())));
        assert_eq!(name_unit("radial_n"), ("radial".into(), Some("n".into())));
        assert_eq!(name_unit("tangential"), ("tangential".into(), None));
    }

    #[test]
    fn half_sine_pulse_by_hand() {
        // One cut: half-sine of 40 N radial, 30 N tangential over 20 ms starting at 100 ms,
        // offsets 1.5 N / −0.7 N, no noise: peaks 40, 30, 50 N; time to peak 10 ms;
        // impulse = 50 N · (2/π) · 0.02 s = 0.63662 N·s; energy at 2 m/s =
        // 30 N · (2/π) · 0.02 s · 2 m/s = 0.763944 J.
        let t = synthetic_log(
            10_000.0,
            0.3,
            &[(0.1, 0.02, 40.0, 30.0)],
            (1.5, -0.7),
            0.0,
            1,
        );
        let d = tempfile::tempdir().unwrap();
        let p = d.path().join("log.csv");
        t.write_csv(&p).unwrap();
        let params = ForceParams {
            cutting_speed_m_s: Some(2.0),
            ..Default::default()
        };
        let log = read_log(&p, &params).unwrap();
        assert!((log.time_s[1] - 1e-4).abs() < 1e-12);
        let cuts = analyse(&log, &params, &p).unwrap();
        assert_eq!(cuts.len(), 1);
        let c = &cuts[0];
        assert!((c.peak_radial_n - 40.0).abs() < 1e-3, "{c:?}");
        assert!((c.peak_tangential_n - 30.0).abs() < 1e-3);
        assert!((c.peak_resultant_n - 50.0).abs() < 1e-3);
        assert!((c.time_to_peak_s - 0.010).abs() < 2e-4, "{c:?}");
        assert!(
            (c.impulse_n_s - 50.0 * std::f64::consts::FRAC_2_PI * 0.02).abs() < 2e-3,
            "{c:?}"
        );
        assert!(
            (c.energy_j - 30.0 * std::f64::consts::FRAC_2_PI * 0.02 * 2.0).abs() < 3e-3,
            "{c:?}"
        );
    }

    #[test]
    fn two_cuts_and_filter() {
        let t = synthetic_log(
            20_000.0,
            0.5,
            &[(0.1, 0.02, 20.0, 10.0), (0.3, 0.03, 30.0, 12.0)],
            (0.0, 0.0),
            0.3,
            7,
        );
        let d = tempfile::tempdir().unwrap();
        let p = d.path().join("log.csv");
        t.write_csv(&p).unwrap();
        let params = ForceParams {
            lowpass_hz: Some(1000.0),
            ..Default::default()
        };
        let cuts = analyse(&read_log(&p, &params).unwrap(), &params, &p).unwrap();
        assert_eq!(cuts.len(), 2, "{cuts:?}");
        assert!((cuts[0].peak_radial_n - 20.0).abs() < 0.5, "{cuts:?}");
        assert!((cuts[1].peak_radial_n - 30.0).abs() < 0.5);
        assert!(cuts[0].energy_j.is_nan());
        let e = analyse(
            &read_log(&p, &params).unwrap(),
            &ForceParams {
                lowpass_hz: Some(20_000.0),
                ..Default::default()
            },
            &p,
        )
        .unwrap_err()
        .to_string();
        assert!(e.contains("half the sampling rate"), "{e}");
    }

    #[test]
    fn lowpass_passes_dc_and_cuts_high_frequency() {
        let fs = 1000.0;
        let x: Vec<f64> = (0..2000)
            .map(|i| 2.0 + (2.0 * std::f64::consts::PI * 200.0 * i as f64 / fs).sin())
            .collect();
        let y = lowpass(&x, 10.0, fs);
        let mid = &y[500..1500];
        assert!(
            mid.iter().all(|v| (v - 2.0).abs() < 0.01),
            "{:?}",
            &mid[..5]
        );
    }
}
