//! `cutface synth`: generate synthetic sections with a known profile.

use anyhow::Context;
use clap::Args;
use cutface::synth::{self, DefectPlan, PlateChoice, SynthParams};
use cutface::table::{fmt_f64, Table};
use rayon::prelude::*;
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(Args, Debug)]
pub struct SynthArgs {
    /// Output folder (created).
    #[arg(long)]
    out: PathBuf,
    /// Number of sections.
    #[arg(long, default_value_t = 30)]
    n: usize,
    /// Target Ra_c of each face, px.
    #[arg(long, default_value_t = 2.78)]
    ra_px: f64,
    /// Standard deviation of the per-section Ra_c, px.
    #[arg(long, default_value_t = 0.0)]
    ra_sd_px: f64,
    /// Seed (same seed → same files).
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Stage plate: dark, light or mixed (alternating).
    #[arg(long, default_value = "dark")]
    plate: String,
    /// Image width, px.
    #[arg(long, default_value_t = 1600)]
    width: u32,
    /// Image height, px.
    #[arg(long, default_value_t = 1200)]
    height: u32,
    /// Calibration, µm per pixel (written to the sidecars and the manifest).
    #[arg(long, default_value_t = 5.0)]
    um_per_px: f64,
    /// Image format: png, png16, gray-png, rgba-png, jpg, gray-jpg, tif, bmp.
    #[arg(long, default_value = "png")]
    format: String,
    /// JPEG quality (1–100).
    #[arg(long, default_value_t = 90)]
    jpeg_quality: u8,
    /// Largest rotation of the stalk, degrees (each section draws in ±this).
    #[arg(long, default_value_t = 0.0)]
    rotate_deg: f64,
    /// Dust specks per image.
    #[arg(long, default_value_t = 0)]
    dust: usize,
    /// Burn in a 1 mm scale bar.
    #[arg(long)]
    scale_bar: bool,
    /// Detached fragments above the face per image.
    #[arg(long, default_value_t = 0)]
    fragments: usize,
    /// Push the stalk over a side border of the image.
    #[arg(long)]
    border_contact: bool,
    /// Plant failure modes: e.g. `h1=0.3,h2=0.2,h3=0.1` (probability per section).
    #[arg(long, default_value = "")]
    defects: String,
    /// File-name prefix of the sections.
    #[arg(long, default_value = "s")]
    prefix: String,
    /// Value of the manifest's `tool` column (what `compare` groups by) and of a `group` column
    /// with the same value.
    #[arg(long)]
    group: Option<String>,
    /// Appearance family: `plain` (the default generator) or `broad` (the physical optics
    /// family over ten conditions — even, ramp, low-contrast, glow, specular, shadow, defocus,
    /// small, near-top, mixed — on dark and light plates in two groups A and B; see
    /// docs/scoring-qc.md), or `issue` (the same optics family on issue 13's three edge cases
    /// in turn: an 80 % ramp with vignetting 0.5, pale tissue on a near-white plate, a 200×150 px
    /// image). With `broad` and `issue`, --ra-px, --plate, --rotate-deg, --dust and
    /// --scale-bar are drawn per section.
    #[arg(long, default_value = "plain")]
    family: String,
}

fn parse_defects(s: &str) -> anyhow::Result<DefectPlan> {
    let mut d = DefectPlan::default();
    for part in s.split(',').map(str::trim).filter(|p| !p.is_empty()) {
        let (k, v) = part
            .split_once('=')
            .with_context(|| format!("--defects: `{part}` is not NAME=RATE"))?;
        let v: f64 = v
            .parse()
            .with_context(|| format!("--defects: `{v}` is not a number"))?;
        match k {
            "h1" => d.h1 = v,
            "h2" => d.h2 = v,
            "h3" => d.h3 = v,
            _ => anyhow::bail!("--defects: unknown failure mode `{k}` (h1, h2 or h3)"),
        }
    }
    Ok(d)
}

pub fn run(a: SynthArgs) -> anyhow::Result<ExitCode> {
    let plate = match a.plate.as_str() {
        "dark" => PlateChoice::Dark,
        "light" => PlateChoice::Light,
        "mixed" => PlateChoice::Mixed,
        other => anyhow::bail!("--plate: `{other}` is not one of dark, light, mixed"),
    };
    let format = synth::Format::parse(&a.format)?;
    if !(1..=100).contains(&a.jpeg_quality) {
        anyhow::bail!("--jpeg-quality must lie in 1..=100");
    }
    let p = SynthParams {
        width: a.width,
        height: a.height,
        um_per_px: a.um_per_px,
        ra_px: a.ra_px,
        ra_sd_px: a.ra_sd_px,
        plate,
        rotation_deg: a.rotate_deg,
        dust: a.dust,
        scale_bar: a.scale_bar,
        fragments: a.fragments,
        border_contact: a.border_contact,
        defects: parse_defects(&a.defects)?,
        ..Default::default()
    };
    p.validate()?;
    let broad = match a.family.as_str() {
        "plain" => false,
        "broad" => true,
        "issue" => true,
        other => anyhow::bail!("--family: `{other}` is not one of plain, broad, issue"),
    };
    let digits = (a.n.max(1) as f64).log10().floor() as usize + 1;
    let digits = digits.max(3);
    // Every file the run writes is checked before the first is generated: existing photos
    // (or anything else of those names) are never replaced without --force.
    cutface::safe_out::check_dir(&a.out, "--out")?;
    cutface::safe_out::check(&a.out.join("manifest.csv"))?;
    for i in 0..a.n {
        let stem = format!("{}{:0digits$}", a.prefix, i + 1);
        cutface::safe_out::check(&a.out.join(format!("{stem}.{}", format.extension())))?;
        cutface::safe_out::check(&a.out.join(format!("{stem}.json")))?;
    }
    std::fs::create_dir_all(&a.out)
        .with_context(|| format!("cannot create {}", a.out.display()))?;
    let rows: Vec<anyhow::Result<Vec<String>>> = (0..a.n)
        .into_par_iter()
        .map(|i| {
            let (sp, drawn) = if broad {
                let (sp, d) = if a.family == "issue" {
                    synth::issue_params(&p, a.seed, i)
                } else {
                    synth::broad_params(&p, a.seed, i)
                };
                (sp, Some(d))
            } else {
                (p.clone(), None)
            };
            let s = synth::generate(&sp, a.seed, i);
            let stem = format!("{}{:0digits$}", a.prefix, i + 1);
            let path = synth::write_section(&a.out, &stem, &s, format, a.jpeg_quality)?;
            let t = &s.truth;
            let group = match (&a.group, &drawn) {
                (Some(g), _) => g.clone(),
                (None, Some(d)) => d.group.to_string(),
                (None, None) => String::new(),
            };
            Ok(vec![
                path.file_name().unwrap().to_string_lossy().into_owned(),
                group.clone(),
                group,
                drawn
                    .as_ref()
                    .map(|d| d.condition.name().to_string())
                    .unwrap_or_default(),
                drawn
                    .as_ref()
                    .map(|d| fmt_f64(d.plate_de))
                    .unwrap_or_default(),
                fmt_f64(t.um_per_px),
                fmt_f64(t.ra_c_px),
                fmt_f64(t.ra_c_um),
                t.plate.name().to_string(),
                t.defects.h1.to_string(),
                t.defects.h2.to_string(),
                t.defects.h3.to_string(),
            ])
        })
        .collect();
    let mut table = Table::new([
        "path",
        "tool",
        "group",
        "condition",
        "plate_de",
        "um_per_px",
        "true_ra_c_px",
        "true_ra_c_um",
        "plate",
        "true_h1",
        "true_h2",
        "true_h3",
    ]);
    for r in rows {
        table.rows.push(r?);
    }
    let mut drop = vec![];
    if !broad {
        drop.extend(["condition", "plate_de"]);
        if a.group.is_none() {
            drop.extend(["group", "tool"]);
        }
    }
    for name in drop {
        let g = table.col(name).unwrap();
        table.columns.remove(g);
        for r in &mut table.rows {
            r.remove(g);
        }
    }
    table.write_csv(&a.out.join("manifest.csv"))?;
    let mean = table
        .rows
        .iter()
        .map(|r| {
            r[table.col("true_ra_c_px").unwrap()]
                .parse::<f64>()
                .unwrap_or(0.0)
        })
        .sum::<f64>()
        / a.n.max(1) as f64;
    println!(
        "wrote {} sections to {} (true Ra_c mean {:.3} px; manifest.csv and a JSON sidecar per image)",
        a.n,
        a.out.display(),
        mean
    );
    Ok(ExitCode::SUCCESS)
}
