//! Running a scenario: build it, step it to its end (the shear test ends by itself once the
//! force has dropped past the peak), record the mean tool force per sample interval, write
//! snapshots, and summarise (peak force, travel at peak, bonds broken, timings).

use std::path::Path;
use std::time::Instant;

use serde::Serialize;

use super::scenario::{build_system, Scenario};
use super::shear::{add_shear_fixture, ShearFixture};
use crate::error::{Error, Result};
use crate::sim::BreakMode;
use crate::sim::Reaction;
use crate::sim::System;
use crate::sim::TimeStepLimits;
use crate::sim::Vec3;
use crate::sim::WallId;
use crate::sim::{broken_bonds_table, names, SnapshotWriter};
use crate::sim::{StageTimers, Stepper};
use crate::table::{fmt_f64, Table};

/// What the run measures and when it ends.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Test {
    /// The shear test.
    Shear(ShearFixture),
    /// The cutting test (run by [`super::cut::run_cut`]; the generic [`run`] reports the
    /// tangential force and the feed travel).
    Cut(super::cut::CutFixture),
    /// Run for a fixed time, no measured tool.
    Free {
        /// End time, s.
        end_time_s: f64,
    },
}

impl Test {
    /// The planned end time, s.
    pub fn end_time_s(&self) -> f64 {
        match self {
            Test::Shear(f) => f.max_travel_m / f.speed_m_s,
            Test::Cut(f) => f.end_time_s,
            Test::Free { end_time_s } => *end_time_s,
        }
    }
    /// The measured tool, if any.
    pub fn tool(&self) -> Option<(WallId, Vec3, f64)> {
        match self {
            Test::Shear(f) => Some((f.blade, f.direction, f.speed_m_s)),
            Test::Cut(f) => Some((f.tool, Vec3::new(0.0, 1.0, 0.0), f.kinematics.feed_m_s)),
            Test::Free { .. } => None,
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
        (Some(cfg), _) => Test::Shear(add_shear_fixture(&mut system, &sc.stalk, cfg)),
        (None, Some(_)) => Test::Cut(super::cut::add_cut_fixture(&mut system, sc, base)?),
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

/// One force sample: means over its interval.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ForceSample {
    /// End of the interval, s.
    pub time_s: f64,
    /// Tool travel since t = 0, m.
    pub travel_m: f64,
    /// Tool resistance along its motion (the measured force), N.
    pub force_n: f64,
    /// Mean reaction of each wall.
    #[serde(skip)]
    pub walls: Vec<Reaction>,
    /// Force the stalk puts on the clamps (sum over clamped particles), N.
    #[serde(skip)]
    pub clamp_force: Vec3,
    /// Bonds broken so far.
    pub bonds_broken: usize,
    /// Kinetic energy at the end of the interval, J.
    pub kinetic_energy_j: f64,
}

/// How a run ended.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(rename_all = "snake_case", tag = "status", content = "detail")]
pub enum RunStatus {
    /// Reached its end.
    Completed,
    /// Stopped on non-finite state (the message names the particles).
    NonFinite(String),
    /// Stopped by the [`EnergyGuard`]: the kinetic energy outgrew the work done on the
    /// particles, i.e. the time step is unstable under the current load.
    Unstable(String),
}

impl RunStatus {
    /// The failure message, or `None` for a completed run.
    pub fn failure(&self) -> Option<&str> {
        match self {
            RunStatus::Completed => None,
            RunStatus::NonFinite(m) | RunStatus::Unstable(m) => Some(m),
        }
    }
}

/// Guards a run against numerical instability. The bonds form stress-free, so the particles'
/// kinetic energy can only come from the work of the walls and of gravity; an unstable time
/// step creates energy instead. The time-step limit is computed from the bond network as it
/// is formed, but under load the Hertz contacts between bonded neighbours stiffen with their
/// overlap (Sn = 2E*√(R*δ)) and raise the top frequency, so a step that is stable at rest can
/// go unstable at high force (the shear test at 0.8 of the limit did at about 18 N). The guard
/// stops the run when the kinetic energy exceeds twice the work done (plus 1 µJ).
#[derive(Debug, Clone)]
pub struct EnergyGuard {
    start: Vec<Vec3>,
}

impl EnergyGuard {
    /// Starts guarding `sys` from its present state.
    pub fn new(sys: &System) -> EnergyGuard {
        EnergyGuard {
            start: sys.particles.pos.clone(),
        }
    }

    /// The work of the walls over `dt_s` from their mean reactions (in `sys.walls` order), J.
    pub fn wall_work(sys: &System, walls: &[Reaction], dt_s: f64) -> f64 {
        sys.walls
            .iter()
            .zip(walls)
            .map(|(w, r)| {
                let v = Vec3::from_array(w.motion.velocity_m_s);
                let om = Vec3::from_array(w.motion.angular_velocity_rad_s);
                -(r.force.dot(v) + r.torque.dot(om)) * dt_s
            })
            .sum()
    }

    /// `None` while the kinetic energy is within twice `wall_work_j` plus gravity's work since
    /// the start (plus 1 µJ); otherwise the reason to stop.
    pub fn check(&self, sys: &System, wall_work_j: f64) -> Option<String> {
        let p = &sys.particles;
        let g = sys.params.gravity_m_s2;
        let mut gravity_j = 0.0;
        if g != Vec3::ZERO {
            for i in 0..p.len().min(self.start.len()) {
                if !p.fixed[i] {
                    gravity_j += p.mass[i] * g.dot(p.pos[i] - self.start[i]);
                }
            }
        }
        let ke = p.kinetic_energy();
        let work = wall_work_j + gravity_j;
        if ke > 2.0 * work.max(0.0) + 1e-6 {
            Some(format!(
                "numerical instability at t = {:.4e} s: the kinetic energy {ke:.3e} J exceeds twice the work done on the particles ({work:.3e} J); the time step {:.3e} s is too large for the contact stiffness under this load — lower simulation.dt_safety (or dt_s)",
                sys.time_s, sys.params.dt_s
            ))
        } else {
            None
        }
    }
}

/// A run's results.
#[derive(Debug, Clone, Serialize)]
pub struct RunResult {
    /// Force samples.
    pub samples: Vec<ForceSample>,
    /// Peak tool force, N.
    pub peak_force_n: f64,
    /// Tool travel at the peak, m.
    pub travel_at_peak_m: f64,
    /// Time of the peak, s.
    pub time_at_peak_s: f64,
    /// Bonds at the start.
    pub bonds_initial: usize,
    /// Bonds broken.
    pub bonds_broken: usize,
    /// Of which in tension.
    pub bonds_broken_tensile: usize,
    /// Of which in shear.
    pub bonds_broken_shear: usize,
    /// Particles.
    pub particles: usize,
    /// Clamped particles.
    pub particles_fixed: usize,
    /// Particles frozen on leaving the domain.
    pub particles_lost: usize,
    /// Steps taken.
    pub steps: u64,
    /// Time step, s.
    pub dt_s: f64,
    /// Simulated time, s.
    pub simulated_s: f64,
    /// Wall-clock time of the stepping, s.
    pub wall_s: f64,
    /// Particle-steps per wall-clock second.
    pub particle_steps_per_s: f64,
    /// Threads.
    pub threads: usize,
    /// Per-stage timings.
    pub timers: StageTimers,
    /// How it ended.
    pub status: RunStatus,
}

/// Options of [`run`].
pub struct RunOptions<'a> {
    /// Worker threads.
    pub threads: usize,
    /// Write snapshots here (none when `None`).
    pub snapshot_dir: Option<&'a Path>,
    /// Number of evenly spaced snapshots (besides the first and last).
    pub snapshots: usize,
    /// VTP files too.
    pub vtp: bool,
    /// Force sample interval, s.
    pub force_interval_s: f64,
    /// Called now and then with (simulated time, planned end time).
    pub progress: Option<&'a mut dyn FnMut(f64, f64)>,
}

impl<'a> RunOptions<'a> {
    /// Options from a scenario's `[simulation]` and `[output]`, no snapshots, no progress.
    pub fn from_scenario(sc: &Scenario) -> RunOptions<'a> {
        RunOptions {
            threads: sc.simulation.threads,
            snapshot_dir: None,
            snapshots: sc.output.snapshots,
            vtp: sc.output.vtp,
            force_interval_s: sc.output.force_interval_s,
            progress: None,
        }
    }
}

/// Steps a prepared scenario to its end. Non-finite state ends the run cleanly (status
/// `non_finite`, last good state kept and written as the final snapshot).
pub fn run(prep: &mut Prepared, opts: RunOptions<'_>) -> Result<RunResult> {
    let mut opts = opts;
    let sys = &mut prep.system;
    let mut stepper = Stepper::new(opts.threads)?;
    let dt = sys.params.dt_s;
    let end = prep.test.end_time_s();
    let total_steps = (end / dt).ceil() as u64;
    let sample_every = ((opts.force_interval_s / dt).round() as u64).max(1);
    let snap_every = if opts.snapshots > 0 {
        (total_steps / opts.snapshots as u64).max(1)
    } else {
        u64::MAX
    };
    let mut writer = match opts.snapshot_dir {
        Some(d) => Some(SnapshotWriter::new(d, opts.vtp)?),
        None => None,
    };
    if let Some(w) = writer.as_mut() {
        w.write(sys)?;
    }
    let bonds_initial = sys.bonds.len();
    for w in sys.walls.iter_mut() {
        w.take_mean_reaction();
    }
    let mut samples = Vec::new();
    let (mut peak, mut peak_travel, mut peak_time) = (0.0f64, 0.0, 0.0);
    let tool = prep.test.tool();
    let t_start = Instant::now();
    let mut status = RunStatus::Completed;
    let mut last_snap = sys.steps;
    let guard = EnergyGuard::new(sys);
    let (mut wall_work, mut last_sample_t) = (0.0, sys.time_s);
    while sys.steps < total_steps {
        // Step to the next sample or snapshot, whichever comes first, in one go.
        let next_sample = (sys.steps / sample_every + 1) * sample_every;
        let next_snap = if snap_every == u64::MAX {
            u64::MAX
        } else {
            (sys.steps / snap_every + 1) * snap_every
        };
        let target = next_sample.min(next_snap).min(total_steps);
        if let Err(nf) = stepper.steps(sys, target - sys.steps) {
            status = RunStatus::NonFinite(nf.to_error(sys).to_string());
            break;
        }
        if sys.steps.is_multiple_of(sample_every) || sys.steps == total_steps {
            let walls: Vec<Reaction> = sys
                .walls
                .iter_mut()
                .map(|w| w.take_mean_reaction())
                .collect();
            wall_work += EnergyGuard::wall_work(sys, &walls, sys.time_s - last_sample_t);
            last_sample_t = sys.time_s;
            let travel = tool.map_or(0.0, |(_, _, v)| v * sys.time_s);
            let force_n = tool.map_or(0.0, |(id, dir, _)| -walls[id.idx()].force.dot(dir));
            let p = &sys.particles;
            let mut clamp = Vec3::ZERO;
            for i in 0..p.len() {
                if p.fixed[i] {
                    clamp += p.force[i];
                }
            }
            let s = ForceSample {
                time_s: sys.time_s,
                travel_m: travel,
                force_n,
                walls,
                clamp_force: clamp,
                bonds_broken: sys.broken.len(),
                kinetic_energy_j: p.kinetic_energy(),
            };
            if s.force_n > peak {
                peak = s.force_n;
                peak_travel = travel;
                peak_time = s.time_s;
            }
            let done = match prep.test {
                Test::Shear(f) => {
                    peak > 0.0
                        && s.force_n < f.stop_fraction * peak
                        && travel > peak_travel + f.stop_after_peak_m
                }
                Test::Cut(_) | Test::Free { .. } => false,
            };
            samples.push(s);
            if let Some(cb) = opts.progress.as_mut() {
                cb(sys.time_s, end);
            }
            if let Some(m) = guard.check(sys, wall_work) {
                status = RunStatus::Unstable(m);
                break;
            }
            if done {
                break;
            }
        }
        if sys.steps.is_multiple_of(snap_every) && sys.steps < total_steps {
            if let Some(w) = writer.as_mut() {
                w.write(sys)?;
                last_snap = sys.steps;
            }
        }
    }
    let wall_s = t_start.elapsed().as_secs_f64();
    if let Some(mut w) = writer {
        if last_snap != sys.steps || sys.steps == 0 {
            w.write(sys)?;
        }
        w.finish()?;
    }
    let tensile = sys
        .broken
        .iter()
        .filter(|b| b.mode == BreakMode::Tensile)
        .count();
    let steps = stepper.timers.steps;
    // The reported peak is that of the force averaged over a travel window (single bond
    // failures make the raw force ragged; the bench's load cell averages too).
    if let Test::Shear(f) = prep.test {
        if let Some((k, v)) = smoothed_peak(&samples, f.peak_window_m) {
            peak = v;
            peak_travel = samples[k].travel_m;
            peak_time = samples[k].time_s;
        }
    }
    Ok(RunResult {
        samples,
        peak_force_n: peak,
        travel_at_peak_m: peak_travel,
        time_at_peak_s: peak_time,
        bonds_initial: bonds_initial.max(sys.bonds.len()),
        bonds_broken: sys.broken.len(),
        bonds_broken_tensile: tensile,
        bonds_broken_shear: sys.broken.len() - tensile,
        particles: sys.particles.len(),
        particles_fixed: sys.particles.fixed.iter().filter(|f| **f).count() - sys.lost.len(),
        particles_lost: sys.lost.len(),
        steps,
        dt_s: dt,
        simulated_s: sys.time_s,
        wall_s,
        particle_steps_per_s: steps as f64 * sys.particles.len() as f64 / wall_s.max(1e-12),
        threads: stepper.threads(),
        timers: stepper.timers,
        status,
    })
}

/// The largest mean of `force_n` over a trailing window of `window_m` of travel: (index of the
/// window's last sample, value).
pub fn smoothed_peak(samples: &[ForceSample], window_m: f64) -> Option<(usize, f64)> {
    let mut best: Option<(usize, f64)> = None;
    let (mut start, mut sum) = (0usize, 0.0);
    for (k, s) in samples.iter().enumerate() {
        sum += s.force_n;
        while samples[k].travel_m - samples[start].travel_m > window_m && start < k {
            sum -= samples[start].force_n;
            start += 1;
        }
        let mean = sum / (k - start + 1) as f64;
        if best.is_none_or(|(_, b)| mean > b) {
            best = Some((k, mean));
        }
    }
    best
}

/// The force–displacement table: `time_s, travel_m, force_n`, per wall
/// `{name}_fx_n … {name}_tz_nm, {name}_contacts`, `clamp_fx_n … clamp_fz_n`, `bonds_broken`,
/// `kinetic_energy_j`.
pub fn force_table(sys: &System, r: &RunResult) -> Table {
    let mut cols: Vec<String> = vec!["time_s".into(), "travel_m".into(), "force_n".into()];
    for w in &sys.walls {
        for c in [
            "fx_n", "fy_n", "fz_n", "tx_nm", "ty_nm", "tz_nm", "contacts",
        ] {
            cols.push(format!("{}_{c}", w.name));
        }
    }
    cols.extend(
        [
            "clamp_fx_n",
            "clamp_fy_n",
            "clamp_fz_n",
            "bonds_broken",
            "kinetic_energy_j",
        ]
        .map(String::from),
    );
    let mut t = Table::new(cols);
    for s in &r.samples {
        let mut row = vec![fmt_f64(s.time_s), fmt_f64(s.travel_m), fmt_f64(s.force_n)];
        for w in &s.walls {
            for v in [
                w.force.x, w.force.y, w.force.z, w.torque.x, w.torque.y, w.torque.z,
            ] {
                row.push(fmt_f64(v));
            }
            row.push(w.contacts.to_string());
        }
        for v in [s.clamp_force.x, s.clamp_force.y, s.clamp_force.z] {
            row.push(fmt_f64(v));
        }
        row.push(s.bonds_broken.to_string());
        row.push(fmt_f64(s.kinetic_energy_j));
        t.rows.push(row);
    }
    t
}

/// Writes `force.csv`, `summary.json` and `broken_bonds.csv` into `dir`.
pub fn write_results(dir: &Path, sc: &Scenario, prep: &Prepared, r: &RunResult) -> Result<()> {
    std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))?;
    force_table(&prep.system, r).write_csv(&dir.join(names::FORCE_CSV))?;
    broken_bonds_table(&prep.system).write_csv(&dir.join(names::BROKEN_BONDS_CSV))?;
    let mut result = serde_json::to_value(r).map_err(|e| Error::Sim(e.to_string()))?;
    if let Some(o) = result.as_object_mut() {
        o.remove("samples");
    }
    let summary = serde_json::json!({
        "scenario": sc,
        "time_step_limits": prep.limits,
        "result": result,
    });
    let text = serde_json::to_string_pretty(&summary).map_err(|e| Error::Sim(e.to_string()))?;
    crate::table::write_atomic(&dir.join(names::SUMMARY_JSON), text.as_bytes())
}

/// The halving check: peak force at the scenario's blade speed and at half of it.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct SpeedCheck {
    /// Blade speed of the scenario, m/s.
    pub speed_m_s: f64,
    /// Peak at that speed, N.
    pub peak_n: f64,
    /// Peak at half the speed, N.
    pub peak_half_n: f64,
    /// |peak − peak_half| / peak_half.
    pub relative_change: f64,
}

/// Runs the shear test at its speed and at half of it.
pub fn speed_check(sc: &Scenario, base: &Path, threads: usize) -> Result<SpeedCheck> {
    let Some(shear) = sc.shear else {
        return Err(Error::param(
            "shear",
            "the speed check needs a `[shear]` scenario",
        ));
    };
    let mut peaks = [0.0; 2];
    for (k, f) in [1.0, 0.5].into_iter().enumerate() {
        let mut s = sc.clone();
        s.shear = Some(super::scenario::ShearConfig {
            blade_speed_m_s: shear.blade_speed_m_s * f,
            ..shear
        });
        // Same sampling in travel, not in time.
        s.output.force_interval_s = sc.output.force_interval_s / f;
        let mut prep = prepare(&s, base)?;
        let mut o = RunOptions::from_scenario(&s);
        o.threads = threads;
        let r = run(&mut prep, o)?;
        if let Some(m) = r.status.failure() {
            return Err(Error::Sim(m.to_string()));
        }
        peaks[k] = r.peak_force_n;
    }
    Ok(SpeedCheck {
        speed_m_s: shear.blade_speed_m_s,
        peak_n: peaks[0],
        peak_half_n: peaks[1],
        relative_change: (peaks[0] - peaks[1]).abs() / peaks[1],
    })
}
