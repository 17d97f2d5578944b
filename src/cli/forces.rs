//! `cutface forces`: raw bench force logs → per-cut rows of the forces table.

use anyhow::bail;
use clap::Args;
use cutface::table::Table;
use cutface::validate::forces::{forces_table, ForceParams};
use std::path::PathBuf;
use std::process::ExitCode;

/// Arguments of `cutface forces`.
#[derive(Args, Debug)]
pub struct ForcesArgs {
    /// Force logs (CSV: time plus force channels) or folders of them (every `*.csv`).
    #[arg(required = true, value_name = "LOGS")]
    logs: Vec<PathBuf>,
    /// Manifest (CSV with `path` plus condition/covariate columns) matched to the logs by path
    /// or file name; its columns lead each row.
    #[arg(long, value_name = "FILE")]
    manifest: Option<PathBuf>,
    /// Output table (CSV; `.json` for JSON).
    #[arg(long, short, value_name = "FILE", default_value = "forces.csv")]
    out: PathBuf,
    /// Time column (default: the first named `time…` or `t`).
    #[arg(long, value_name = "COLUMN")]
    time_column: Option<String>,
    /// Radial (normal) force column.
    #[arg(long, value_name = "COLUMN")]
    radial: Option<String>,
    /// Tangential (cutting-direction) force column.
    #[arg(long, value_name = "COLUMN")]
    tangential: Option<String>,
    /// Displacement column (for the energy).
    #[arg(long, value_name = "COLUMN")]
    displacement: Option<String>,
    /// Time unit when the header gives none: s, ms, us.
    #[arg(long, value_name = "UNIT")]
    time_unit: Option<String>,
    /// Force unit when the header gives none: N, mN, kN, lbf.
    #[arg(long, value_name = "UNIT")]
    force_unit: Option<String>,
    /// Pre-contact baseline length in seconds (default: the first 10 % of each log).
    #[arg(long, value_name = "S")]
    baseline_s: Option<f64>,
    /// Low-pass filter cut-off in Hz (zero-phase 2nd-order Butterworth; default: none).
    #[arg(long, value_name = "HZ")]
    lowpass: Option<f64>,
    /// Contact threshold in baseline noise SDs.
    #[arg(long, default_value_t = 8.0, value_name = "K")]
    threshold_sd: f64,
    /// Contacts closer than this (s) are one cut.
    #[arg(long, default_value_t = 0.005, value_name = "S")]
    min_gap_s: f64,
    /// Cutting speed (m/s) for the energy when the log has no displacement column (or a
    /// manifest column `cutting_speed_m_s`).
    #[arg(long, value_name = "M_S")]
    speed: Option<f64>,
}

pub fn run(a: ForcesArgs) -> anyhow::Result<ExitCode> {
    super::util::protect(a.logs.iter().map(PathBuf::as_path));
    super::util::protect(a.manifest.as_deref());
    super::util::check_outputs(&[("--out", Some(a.out.as_path()))])?;
    if a.threshold_sd.is_nan() || a.threshold_sd <= 0.0 {
        bail!("--threshold-sd: must be positive, got {}", a.threshold_sd);
    }
    if a.min_gap_s.is_nan() || a.min_gap_s < 0.0 {
        bail!("--min-gap-s: must be ≥ 0, got {}", a.min_gap_s);
    }
    if let Some(s) = a.speed {
        if s.is_nan() || s <= 0.0 {
            bail!("--speed: must be positive, got {s}");
        }
    }
    let mut logs = Vec::new();
    for p in &a.logs {
        if p.is_dir() {
            let mut v: Vec<PathBuf> = std::fs::read_dir(p)
                .map_err(|e| cutface::Error::io(p, e))?
                .filter_map(|e| e.ok().map(|e| e.path()))
                .filter(|f| f.extension().is_some_and(|x| x.eq_ignore_ascii_case("csv")))
                .collect();
            v.sort();
            if v.is_empty() {
                bail!("{}: no .csv log in this folder", p.display());
            }
            logs.extend(v);
        } else {
            logs.push(p.clone());
        }
    }
    let manifest = a.manifest.as_deref().map(Table::read_csv).transpose()?;
    let params = ForceParams {
        time_column: a.time_column,
        radial: a.radial,
        tangential: a.tangential,
        displacement: a.displacement,
        time_unit: a.time_unit,
        force_unit: a.force_unit,
        baseline_s: a.baseline_s,
        lowpass_hz: a.lowpass,
        threshold_sd: a.threshold_sd,
        min_gap_s: a.min_gap_s,
        cutting_speed_m_s: a.speed,
    };
    let (table, failed, unmatched) = forces_table(&logs, manifest.as_ref(), &params)?;
    if a.out
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("json"))
    {
        table.write_json(&a.out)?;
    } else {
        table.write_csv(&a.out)?;
    }
    for u in &unmatched {
        eprintln!("cutface: warning: {u} is not in the manifest (its condition columns are empty)");
    }
    let st = table.col("status").expect("forces table has status");
    let err = table.col("error").expect("forces table has error");
    for r in table.rows.iter().filter(|r| r[st] == "failed") {
        eprintln!("cutface: failed: {}", r[err]);
    }
    println!(
        "{} log(s), {} cut(s), {} failed → {}",
        logs.len(),
        table.rows.iter().filter(|r| r[st] == "ok").count(),
        failed,
        a.out.display()
    );
    Ok(if failed > 0 {
        ExitCode::from(1)
    } else {
        ExitCode::SUCCESS
    })
}
