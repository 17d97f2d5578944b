//! From a scenario to a system ready to run: the engine's system built from the file
//! ([`build_system`]) with the fixture of the test the scenario selects — the shear test
//! (`[shear]`), the cut (`[tool]` + `[cut]`) or a free run (neither).

use std::path::Path;

use super::cut::{add_cut_fixture, CutFixture};
use super::scenario::{build_system, Scenario};
use super::shear::{add_shear_fixture, ShearFixture};
use crate::error::Result;
use crate::sim::{System, TimeStepLimits};

/// The test a scenario selects, with its fixture in the system.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Test {
    /// The shear test ([`super::shear::ForceTest`]).
    Shear(ShearFixture),
    /// The cutting test ([`super::cut::run_cut`]).
    Cut(CutFixture),
    /// Run for a fixed time, no measured tool.
    Free {
        /// End time, s.
        end_time_s: f64,
    },
}

/// A scenario ready to run.
#[derive(Debug, Clone)]
pub struct Prepared {
    /// The system at t = 0.
    pub system: System,
    /// Its stability limits.
    pub limits: TimeStepLimits,
    /// The test.
    pub test: Test,
}

/// Builds the system of a scenario and its test fixture.
pub fn prepare(sc: &Scenario, base: &Path) -> Result<Prepared> {
    let built = build_system(sc, base)?;
    let mut system = built.system;
    let test = match (&sc.shear, &sc.tool) {
        (Some(cfg), _) => Test::Shear(add_shear_fixture(&mut system, &sc.stalk, cfg)?),
        (None, Some(_)) => Test::Cut(add_cut_fixture(&mut system, sc, base)?),
        (None, None) => Test::Free {
            end_time_s: sc.simulation.end_time_s,
        },
    };
    Ok(Prepared {
        system,
        limits: built.limits,
        test,
    })
}
