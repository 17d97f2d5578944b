//! The subcommands. Each file parses its raw arguments (validated without I/O), resolves them
//! into a library configuration, calls the library and prints/writes the results.
//!
//! Exit status: 0 when everything succeeded, 1 when some inputs failed (a batch that went on),
//! 2 when the command could not run at all (bad arguments, unreadable manifest, unwritable output).

mod calibrate;
mod compare;
mod demo;
mod forces;
mod render;
pub(crate) mod report;
mod score;
mod simulate;
mod slurm;
mod synth;
mod tool;
pub(crate) mod util;
mod validate;

use clap::{Parser, Subcommand};
use std::process::ExitCode;

/// cutface: score cut faces of crop stalks from microscope images and DEM simulations.
#[derive(Parser, Debug)]
#[command(name = "cutface", version, about, long_about = None)]
pub struct Cli {
    #[command(subcommand)]
    command: Command,
    /// Replace existing output files (never an input of the command, a link or a device):
    /// without it, a command refuses to overwrite any file it did not write in this run.
    #[arg(long, global = true)]
    force: bool,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// Compare tool groups: summaries, tests, effect sizes, failure rates, plots.
    Compare(Box<compare::CompareArgs>),
    /// Run the main job on the shipped fixtures and print the results.
    Demo(demo::DemoArgs),
    /// Score microscope images of cut faces (files or folders) into a scores table.
    Score(score::ScoreArgs),
    /// Render DEM particle files (LAMMPS/LIGGGHTS, Yade, VTK, VTP, EDEM) into sections and
    /// score them like photos (`source = dem`).
    Render(Box<render::RenderArgs>),
    /// One self-contained HTML report (figures, overlays, statistics, provenance) from any mix
    /// of scores, compare, validate and sweep outputs.
    Report(report::ReportArgs),
    /// Generate synthetic sections with a known profile (images + JSON ground truth).
    Synth(synth::SynthArgs),
    /// Run a bonded-particle DEM scenario (the shear test or the cutting test) from a TOML
    /// file; `--sweep` runs a parameter sweep of cuts.
    Simulate(simulate::SimulateArgs),
    /// Write a sweep plan as a Slurm job array (one task per shard) plus a dependent merge
    /// job, as one `sbatch` script.
    Slurm(slurm::SlurmArgs),
    /// Build a cutting tool (modular or conventional, or a scenario's `[tool]`) and export it
    /// as STL.
    Tool(tool::ToolArgs),
    /// Tune the bond strengths until the shear test's peak force meets a target.
    Calibrate(calibrate::CalibrateArgs),
    /// Compare a model with measurements: error, where it fails, which effect is missing.
    Validate(validate::ValidateArgs),
    /// Turn raw bench force logs into per-cut rows (peaks, time to peak, impulse, energy).
    Forces(forces::ForcesArgs),
}

/// Runs the parsed command.
pub fn run(cli: Cli) -> anyhow::Result<ExitCode> {
    // The demo owns its folder and reruns into it; every other command keeps existing files.
    let demo = matches!(cli.command, Command::Demo(_));
    cutface::safe_out::set_no_clobber(!(cli.force || demo));
    match cli.command {
        Command::Compare(a) => compare::run(*a),
        Command::Demo(a) => demo::run(a),
        Command::Score(a) => score::run(a),
        Command::Synth(a) => synth::run(a),
        Command::Simulate(a) => simulate::run(a),
        Command::Calibrate(a) => calibrate::run(a),
        Command::Validate(a) => validate::run(a),
        Command::Forces(a) => forces::run(a),
        Command::Render(a) => render::run(*a),
        Command::Report(a) => report::run(a),
        Command::Tool(a) => tool::run(a),
        Command::Slurm(a) => slurm::run(a),
    }
}
