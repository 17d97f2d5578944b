//! `cutface tool`: build a cutting tool from its parameters (a scenario's `[tool]`, or the
//! defaults of a tool kind, with `--set` overrides) and export it as STL for any viewer.

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::{bail, Context};
use cutface::experiment;
use cutface::experiment::cut::tool::{
    mesh_triangles, write_stl, DiscTool, ModularTool, ToolConfig,
};
use cutface::experiment::sweep::{resolve_key, set_parameter};

use cutface::experiment::{Scenario, ScenarioFile};

/// Arguments of `cutface tool`.
#[derive(clap::Args, Debug)]
pub struct ToolArgs {
    /// Write the tool's mesh here (STL).
    #[arg(long)]
    export: PathBuf,
    /// Take the tool from this scenario's `[tool]` (default: the defaults of `--kind`).
    #[arg(long)]
    config: Option<PathBuf>,
    /// Tool kind when no --config is given: modular or conventional.
    #[arg(long, default_value = "modular")]
    kind: String,
    /// Override a numeric parameter, `KEY=VALUE` (e.g. `blade_angle_deg=45`, `tool.blades=1`);
    /// repeatable.
    #[arg(long = "set")]
    set: Vec<String>,
    /// Write ASCII STL (default binary).
    #[arg(long)]
    ascii: bool,
    /// Length unit of the STL coordinates: mm or m.
    #[arg(long, default_value = "mm")]
    unit: String,
    /// Frame: `tool` (the tool frame: rotation axis z, blade lower face at z = 0) or `start`
    /// (the world frame at t = 0 of the scenario's cut, with the stalk along Z at the origin).
    #[arg(long, default_value = "tool")]
    pose: String,
}

pub fn run(a: ToolArgs) -> anyhow::Result<ExitCode> {
    super::util::protect(a.config.as_deref());
    super::util::check_outputs(&[("--export", Some(a.export.as_path()))])?;
    // Phase 1: arguments without I/O.
    let unit_m = match a.unit.as_str() {
        "mm" => 1e-3,
        "m" => 1.0,
        u => bail!("invalid parameter `--unit`: `{u}` is not mm or m"),
    };
    let start = match a.pose.as_str() {
        "tool" => false,
        "start" => true,
        p => bail!("invalid parameter `--pose`: `{p}` is not tool or start"),
    };
    let sets: Vec<(String, f64)> = a
        .set
        .iter()
        .map(|s| {
            let (k, v) = s
                .split_once('=')
                .with_context(|| format!("invalid parameter `--set`: `{s}` is not KEY=VALUE"))?;
            let v: f64 = v
                .trim()
                .parse()
                .ok()
                .filter(|x: &f64| x.is_finite())
                .with_context(|| format!("invalid parameter `--set`: `{v}` is not a number"))?;
            Ok((k.trim().to_string(), v))
        })
        .collect::<anyhow::Result<_>>()?;
    // Phase 2: the scenario, the overrides, the mesh.
    let (mut sc, base) = match &a.config {
        Some(p) => {
            let sf = ScenarioFile::load(p)?;
            if sf.scenario.tool.is_none() {
                bail!("{}: no `[tool]` section", p.display());
            }
            let base = sf.base_dir();
            (sf.scenario, base)
        }
        None => {
            let tool = match a.kind.as_str() {
                "modular" => ToolConfig::Modular(ModularTool::default()),
                "conventional" => ToolConfig::Conventional(DiscTool::default()),
                k => bail!("invalid parameter `--kind`: `{k}` is not modular or conventional"),
            };
            (
                Scenario {
                    tool: Some(tool),
                    ..Scenario::default()
                },
                PathBuf::from("."),
            )
        }
    };
    for (k, v) in &sets {
        let path = resolve_key(&sc, k)?.with_context(|| {
            format!("invalid parameter `--set`: the scenario has no numeric `{k}`")
        })?;
        sc = set_parameter(&sc, &path, *v)?;
    }
    let tool = sc.tool.clone().expect("checked above");
    let built = tool.build(&base)?;
    let tris = if start {
        let prep = experiment::prepare(&sc, &base)?;
        let experiment::Test::Cut(fx) = prep.test else {
            bail!("not a cutting scenario");
        };
        let pose = prep.system.walls[fx.tool.idx()].motion.pose(0.0);
        mesh_triangles(&prep.system.walls[fx.tool.idx()].mesh, |v| pose.to_world(v))
    } else {
        mesh_triangles(&built.mesh, |v| v)
    };
    write_stl(&a.export, &tris, built.kind, !a.ascii, unit_m)?;
    let (lo, hi) = built.mesh.bounds();
    println!(
        "{} tool: {} triangles, diameter {:.1} mm{}, blade z {:.2}…{:.2} mm (tool frame), bounding box {:.1}×{:.1}×{:.1} mm; wrote {} ({}, {})",
        built.kind,
        tris.len(),
        built.diameter_m * 1e3,
        tool.blade_angle_deg()
            .map(|x| format!(", blade edge angle {x}°"))
            .unwrap_or_default(),
        built.blade_z_m.0 * 1e3,
        built.blade_z_m.1 * 1e3,
        (hi.x - lo.x) * 1e3,
        (hi.y - lo.y) * 1e3,
        (hi.z - lo.z) * 1e3,
        a.export.display(),
        if a.ascii { "ASCII" } else { "binary" },
        a.unit
    );
    Ok(ExitCode::SUCCESS)
}
