//! From a scenario to a system ready to run: the engine's system built from the file
//! ([`build_system`]) with the fixture of the test the scenario selects — the shear test
//! (`[shear]`), the cut (`[tool]` + `[cut]`) or a free run (neither).

use std::path::Path;

use super::bend::{add_bend_fixture, add_compression_fixture, BendFixture};
use super::cut::{add_cut_fixture, CutFixture, StalkGeometry};
use super::scenario::{build_system, Scenario};
use super::shear::{add_shear_fixture, ShearFixture};
use super::tension::{add_tension_fixture, TensionFixture};
use crate::error::{Error, Result};
use crate::sim::{System, TimeStepLimits, Vec3};

/// The test a scenario selects, with its fixture in the system.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Test {
    /// The shear test ([`super::shear::ForceTest`]).
    Shear(ShearFixture),
    /// The study's calibration test, three-point bending (`[bend]`).
    Bend(BendFixture),
    /// The axial tensile test (`[tension]`).
    Tension(TensionFixture),
    /// The radial compression test between two platens (`[compression]`).
    Compression(ShearFixture),
    /// The cutting test ([`super::cut::run_cut`]).
    Cut(CutFixture),
    /// Run for a fixed time, no measured tool.
    Free {
        /// End time, s.
        end_time_s: f64,
    },
}

impl Test {
    /// Its loading body's travel limit and speed `(max_travel_m, speed_m_s)` (None: a cut or a
    /// free run, which end by time).
    pub fn travel_limit(&self) -> Option<(f64, f64)> {
        match self {
            Test::Shear(f) | Test::Compression(f) => Some((f.max_travel_m, f.speed_m_s)),
            Test::Bend(b) => Some((b.press.max_travel_m, b.press.speed_m_s)),
            Test::Tension(t) => Some((t.max_travel_m, t.speed_m_s)),
            Test::Cut(_) | Test::Free { .. } => None,
        }
    }

    /// How far its tool drives the stalk over the whole test, along the load (None: a cut or a
    /// free run, whose flung debris is what the domain is for).
    fn load_travel(&self) -> Option<Vec3> {
        let press = |f: &ShearFixture| f.direction * (f.max_travel_m + f.start_gap_m);
        match self {
            Test::Shear(f) | Test::Compression(f) => Some(press(f)),
            Test::Bend(b) => Some(press(&b.press)),
            Test::Tension(t) => Some(Vec3::new(0.0, 0.0, t.max_travel_m)),
            Test::Cut(_) | Test::Free { .. } => None,
        }
    }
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
        (Some(cfg), _) => {
            // The generated stalk's nominal cylinder, or that of the particles read from a file.
            let of_particles = StalkGeometry::of(&system);
            let stalk = match sc.geometry {
                None => StalkGeometry {
                    centre_m: [0.0, 0.0],
                    radius_m: 0.5 * sc.stalk.diameter_m,
                    z_m: (0.0, sc.stalk.length_m),
                    ..of_particles
                },
                Some(_) => of_particles,
            };
            Test::Shear(add_shear_fixture(&mut system, &stalk, cfg)?)
        }
        (None, Some(_)) => Test::Cut(add_cut_fixture(&mut system, sc, base)?),
        (None, None) if sc.compression.is_some() => {
            let cfg = sc.compression.as_ref().expect("checked");
            let stalk = StalkGeometry::of(&system);
            Test::Compression(add_compression_fixture(&mut system, &stalk, cfg)?)
        }
        (None, None) if sc.tension.is_some() => {
            let cfg = sc.tension.as_ref().expect("checked");
            Test::Tension(add_tension_fixture(&mut system, cfg)?)
        }
        (None, None) if sc.bend.is_some() => {
            let cfg = sc.bend.as_ref().expect("checked");
            let stalk = StalkGeometry::of(&system);
            Test::Bend(add_bend_fixture(&mut system, &stalk, cfg)?)
        }
        (None, None) => Test::Free {
            end_time_s: sc.simulation.end_time_s,
        },
    };
    // A pressing or pulling test's driven stalk stays in the domain over the whole travel (the
    // bending test at 10 mm left the default 5 mm margin, and its particles the simulation).
    if let Some(by) = test.load_travel() {
        system.grow_domain(by);
    }
    Ok(Prepared {
        system,
        limits: built.limits,
        test,
    })
}

/// Runs above this many steps ask for confirmation (`cutface simulate --yes`).
pub const MAX_STEPS_UNCONFIRMED: u64 = 1_000_000_000;

/// A rough throughput for the estimate, particle-steps per second per thread (the 4.5k-sphere
/// shear test runs at 1.6–3.5 × 10⁶ on one thread of the 2-core development machine).
pub const PARTICLE_STEPS_PER_THREAD_S: f64 = 2.0e6;

/// What a run will cost, before it starts.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Estimate {
    /// Steps of the planned run (the cut: up to its `max_time_s`).
    pub steps: u64,
    /// Particles.
    pub particles: usize,
    /// Worker threads asked for.
    pub threads: usize,
    /// The machine's cores.
    pub cores: usize,
    /// Rough wall-clock time at [`PARTICLE_STEPS_PER_THREAD_S`], s.
    pub wall_s: f64,
}

impl Estimate {
    /// The estimate for `prep` on `threads` threads.
    pub fn of(prep: &Prepared, threads: usize) -> Estimate {
        let end = match prep.test {
            Test::Cut(f) => f.max_time_s.max(f.end_time_s),
            Test::Free { end_time_s } => end_time_s,
            t => {
                let (travel, speed) = t.travel_limit().expect("a force test's travel limit");
                travel / speed
            }
        };
        let steps_f = (end / prep.system.params.dt_s).ceil();
        let steps = if steps_f.is_finite() && steps_f < u64::MAX as f64 {
            steps_f as u64
        } else {
            u64::MAX
        };
        let particles = prep.system.particles.len();
        let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
        let used = threads.clamp(1, cores) as f64;
        Estimate {
            steps,
            particles,
            threads,
            cores,
            wall_s: steps as f64 * particles as f64 / (PARTICLE_STEPS_PER_THREAD_S * used),
        }
    }

    /// Why the run should be confirmed before it starts (over [`MAX_STEPS_UNCONFIRMED`] steps,
    /// more threads than cores), if it should.
    pub fn needs_confirmation(&self) -> Option<String> {
        let mut why = Vec::new();
        if self.steps > MAX_STEPS_UNCONFIRMED {
            why.push(format!(
                "{} steps (over {MAX_STEPS_UNCONFIRMED}; about {:.1e} s of wall time) — check simulation.dt_s and the test's speed and travel",
                self.steps, self.wall_s
            ));
        }
        if self.threads > self.cores {
            why.push(format!(
                "{} threads on a machine with {} cores",
                self.threads, self.cores
            ));
        }
        (!why.is_empty()).then(|| why.join("; "))
    }
}

impl std::fmt::Display for Estimate {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "estimate: {} steps × {} particles on {} thread(s) ≈ {} of wall time",
            self.steps,
            self.particles,
            self.threads,
            human_seconds(self.wall_s)
        )
    }
}

fn human_seconds(s: f64) -> String {
    if !s.is_finite() || s > 3.15e9 {
        "more than a century".into()
    } else if s >= 7200.0 {
        format!("{:.1} h", s / 3600.0)
    } else if s >= 120.0 {
        format!("{:.1} min", s / 60.0)
    } else {
        format!("{s:.1} s")
    }
}

/// Refuses, before any step, a prepared run that cannot measure anything: every particle
/// clamped, or more snapshots than steps. (An empty scenario is refused when parsed.)
pub fn check_runnable(sc: &Scenario, prep: &Prepared) -> Result<()> {
    let p = &prep.system.particles;
    if !p.is_empty() && p.fixed.iter().all(|f| *f) {
        return Err(Error::param(
            "clamps.length_m",
            format!(
                "every one of the {} particles is clamped (clamps of {} m at each end cover the whole stalk): nothing can move",
                p.len(),
                sc.clamps.length_m
            ),
        ));
    }
    let est = Estimate::of(prep, 1);
    if sc.output.snapshots as u64 > est.steps {
        return Err(Error::param(
            "output.snapshots",
            format!(
                "{} snapshots but the run has only {} steps",
                sc.output.snapshots, est.steps
            ),
        ));
    }
    Ok(())
}

/// Before a run: builds it, refuses what cannot run ([`check_runnable`]), estimates its cost
/// and, unless `confirmed`, refuses a run that needs confirmation
/// ([`Estimate::needs_confirmation`]). Returns the estimate to show the user.
pub fn preflight(sc: &Scenario, base: &Path, threads: usize, confirmed: bool) -> Result<Estimate> {
    let prep = prepare(sc, base)?;
    check_runnable(sc, &prep)?;
    let est = Estimate::of(&prep, threads);
    if let (false, Some(why)) = (confirmed, est.needs_confirmation()) {
        return Err(Error::param(
            "simulation",
            format!("{why}; confirm to run it anyway"),
        ));
    }
    Ok(est)
}
