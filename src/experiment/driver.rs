//! The one time loop every experiment runs on: a [`Protocol`] (the shear test, the cut, a free
//! run, …) says what to sample and when to stop; [`drive`] steps the engine to each sample or
//! snapshot in one go, writes the snapshots, guards against numerical instability
//! ([`EnergyGuard`]) and non-finite state, and hands the protocol the shared run statistics
//! ([`RunStats`]) to build its result from.
//!
//! A new test is one file implementing [`Protocol`], never a new loop (the rapier lesson: one
//! `PhysicsPipeline::step`, what is simulated is data and hooks).

use std::path::Path;
use std::time::Instant;

use serde::Serialize;

use crate::error::Result;
use crate::sim::{BreakMode, Reaction, SnapshotWriter, StageTimers, Stepper, System, Vec3};

/// The sampling plan of a run, as the driver follows it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Schedule {
    /// Steps between samples.
    pub sample_every: u64,
    /// The step at which the run ends; a protocol may move it at a sample (the cut goes on
    /// while the tool still pushes an unseparated stalk).
    pub end_step: u64,
}

/// What a protocol tells the driver after a sample.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Control {
    /// Go on to the next sample.
    Continue,
    /// End the run now (the protocol's stop rule is met).
    Stop,
}

/// An experiment on the engine: its fixture is already in the [`System`]; the protocol records
/// what it measures at each sample, decides when to stop and builds its result.
pub trait Protocol {
    /// The run's result.
    type Output;
    /// The planned end, s (the run takes ⌈end / dt⌉ steps unless the protocol stops it or
    /// moves [`Schedule::end_step`]).
    fn end_time_s(&self) -> f64;
    /// At each sample point, with each wall's mean reaction over the interval (in
    /// `sys.walls` order): record the sample, maybe move `schedule.end_step`, say whether to go
    /// on. Not called once the run stopped on instability or non-finite state.
    fn sample(&mut self, sys: &System, walls: Vec<Reaction>, schedule: &mut Schedule) -> Control;
    /// The result, from the final state and the run's statistics.
    fn finish(self, sys: &System, run: RunStats) -> Result<Self::Output>;
    /// The force the protocol measures at its last sample, N, when it is not a wall's (the
    /// tensile test's pull on its moving clamp): the progress line shows it.
    fn measured_force_n(&self) -> Option<f64> {
        None
    }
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

/// What every run reports, whatever its protocol.
#[derive(Debug, Clone, Serialize)]
pub struct RunStats {
    /// Bonds at the start (or formed later).
    pub bonds_initial: usize,
    /// Bonds broken.
    pub bonds_broken: usize,
    /// Of which in tension.
    pub bonds_broken_tensile: usize,
    /// Particles.
    pub particles: usize,
    /// Particles frozen on leaving the domain.
    pub particles_lost: usize,
    /// Particles whose centre is inside a closed wall or tool at the end
    /// ([`particles_inside_tools`]); 0 when the walls are solid.
    pub particles_inside_tools: usize,
    /// The largest such count at any sample of the run.
    pub particles_inside_tools_max: usize,
    /// The largest sphere–sphere overlap at any force sample (and the end), as a fraction of
    /// the smaller radius. Above `time_step_limits.reference_overlap` the Hertz contacts were
    /// stiffer than the time step was derived for (`overlap_above_reference` in the summary).
    pub max_overlap: f64,
    /// Sphere–sphere pairs touching (overlap > 0) at the end.
    pub contacts_end: usize,
    /// Candidate pairs in the Verlet list at the end (within the skin; Yade's "virtual"
    /// interactions are the like).
    pub pair_list_end: usize,
    /// Particle–wall contacts at the end.
    pub wall_contacts_end: usize,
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

    /// The work of the clamps that move (clamped particles with a prescribed velocity, the
    /// tensile test's pulled end) over `dt_s`, from their forces now, J: a rigid clamp holding
    /// a particle against the force `f` on it pushes with −f; a compliant clamp's anchor,
    /// moving at ȧ, does F·ȧ with its spring's force F on the particle (what the spring
    /// stores is not kinetic energy, so the guard stays a bound).
    pub fn clamp_work(sys: &System, dt_s: f64) -> f64 {
        let p = &sys.particles;
        let rigid: f64 = if sys.anchors.is_empty() {
            (0..p.len())
                .filter(|&i| p.fixed[i])
                .map(|i| -p.force[i].dot(p.vel[i]) * dt_s)
                .sum()
        } else {
            let mut anchored = vec![false; p.len()];
            for a in &sys.anchors {
                anchored[a.particle.idx()] = true;
            }
            (0..p.len())
                .filter(|&i| p.fixed[i] && !anchored[i])
                .map(|i| -p.force[i].dot(p.vel[i]) * dt_s)
                .sum()
        };
        let anchors: f64 = sys
            .anchors
            .iter()
            .map(|a| a.force_n.dot(a.velocity_m_s) * dt_s)
            .sum();
        rigid + anchors
    }

    /// `None` while the kinetic energy is within twice `wall_work_j` plus gravity's work since
    /// the start (plus 1 µJ); otherwise the reason to stop.
    pub fn check(&self, sys: &System, wall_work_j: f64) -> Option<String> {
        let p = &sys.particles;
        let g = sys.params.gravity_m_s2;
        let mut gravity_j = 0.0;
        if g != Vec3::ZERO {
            let mut anchored = vec![false; p.len()];
            for a in &sys.anchors {
                anchored[a.particle.idx()] = true;
            }
            let n = p.len().min(self.start.len());
            for (i, &held) in anchored.iter().enumerate().take(n) {
                if !p.fixed[i] || held {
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

/// The particles whose centre lies inside a closed wall or tool of `sys` (at its pose now): a
/// sphere that tunnelled into a blade, an anvil or a support plate. Counted at every sample and
/// at the end of a run ([`RunStats::particles_inside_tools`]). A particle that left the domain
/// has left the simulation and touches nothing: it is not counted.
pub fn particles_inside_tools(sys: &System) -> usize {
    let poses: Vec<_> = sys
        .walls
        .iter()
        .map(|w| w.motion.pose(sys.time_s))
        .collect();
    let p = &sys.particles;
    let lost = sys.lost_mask();
    (0..p.len())
        .filter(|&i| !lost.get(i).copied().unwrap_or(false))
        .filter(|&i| {
            sys.walls
                .iter()
                .zip(&poses)
                .any(|(w, pose)| w.mesh.is_closed() && w.mesh.contains(pose.to_local(p.pos[i])))
        })
        .count()
}

/// The largest overlap of the listed sphere pairs now, as a fraction of the smaller radius.
pub fn max_overlap(sys: &System) -> f64 {
    let p = &sys.particles;
    sys.pairs
        .pairs
        .iter()
        .map(|&[a, b]| {
            let (a, b) = (a as usize, b as usize);
            let r = p.radius[a].min(p.radius[b]);
            (p.radius[a] + p.radius[b] - (p.pos[b] - p.pos[a]).norm()) / r
        })
        .fold(0.0, f64::max)
}

/// The listed sphere pairs that overlap now.
fn touching_pairs(sys: &System) -> usize {
    let p = &sys.particles;
    sys.pairs
        .pairs
        .iter()
        .filter(|&&[a, b]| {
            let (a, b) = (a as usize, b as usize);
            (p.pos[b] - p.pos[a]).norm() < p.radius[a] + p.radius[b]
        })
        .count()
}

/// Options of [`drive`].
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
    /// Called at every force sample with the run's [`Progress`].
    pub progress: Option<&'a mut dyn FnMut(&Progress)>,
}

/// Where a run stands, as a progress display shows it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Progress {
    /// Simulated time so far, s.
    pub time_s: f64,
    /// Planned end, s (a protocol may move it).
    pub end_s: f64,
    /// The largest wall reaction (magnitude) at this sample, N — on a test with one loaded
    /// tool, the force on it.
    pub force_n: f64,
    /// The largest such force so far, N.
    pub peak_force_n: f64,
    /// Wall-clock time since the run started, s.
    pub wall_s: f64,
}

impl Progress {
    /// The fraction done, 0–1.
    pub fn fraction(&self) -> f64 {
        if self.end_s > 0.0 {
            (self.time_s / self.end_s).clamp(0.0, 1.0)
        } else {
            1.0
        }
    }
    /// Estimated wall-clock time to the planned end, s (`None` before any progress).
    pub fn eta_s(&self) -> Option<f64> {
        let f = self.fraction();
        (f > 0.0).then(|| self.wall_s * (1.0 - f) / f)
    }
    /// One line: `t = 1.200 / 3.000 ms (40 %), force 12.31 N (peak 20.05 N), ETA 37 s`.
    pub fn line(&self) -> String {
        let eta = match self.eta_s() {
            Some(e) if e >= 120.0 => format!("{:.0} min", e / 60.0),
            Some(e) => format!("{e:.0} s"),
            None => "?".into(),
        };
        format!(
            "t = {:.3} / {:.3} ms ({:.0} %), force {:.2} N (peak {:.2} N), ETA {eta}",
            1e3 * self.time_s,
            1e3 * self.end_s,
            100.0 * self.fraction(),
            self.force_n,
            self.peak_force_n
        )
    }
}

/// When a run's next progress line is due: the first after `every_s` of the run's wall time,
/// then one every `every_s` (0: at every sample).
#[derive(Debug, Clone, Copy)]
pub struct ProgressThrottle {
    every_s: f64,
    /// When the last line was due (`None`: none yet).
    last: Option<Instant>,
}

impl ProgressThrottle {
    /// A throttle of one line every `every_s` wall-clock seconds.
    pub fn new(every_s: f64) -> ProgressThrottle {
        ProgressThrottle {
            every_s,
            last: None,
        }
    }

    /// Whether a line is due at `p`; when it is, the next one is `every_s` from now.
    pub fn due(&mut self, p: &Progress) -> bool {
        let due = match self.last {
            Some(t) => t.elapsed().as_secs_f64() >= self.every_s,
            None => p.wall_s >= self.every_s,
        };
        if due {
            self.last = Some(Instant::now());
        }
        due
    }
}

impl<'a> RunOptions<'a> {
    /// Options from a scenario's `[simulation]` and `[output]`, no snapshots, no progress.
    pub fn from_scenario(sc: &super::Scenario) -> RunOptions<'a> {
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

/// Runs `protocol` on `sys` to its end: steps to the next sample or snapshot, whichever comes
/// first, in one go; at each sample takes the walls' mean reactions, checks the energy guard,
/// then lets the protocol record and decide. Non-finite state or an unstable step ends the run
/// cleanly (the status says why; the last good state is written as the final snapshot).
pub fn drive<P: Protocol>(
    sys: &mut System,
    mut protocol: P,
    opts: RunOptions<'_>,
) -> Result<P::Output> {
    let mut opts = opts;
    let mut stepper = Stepper::new(opts.threads)?;
    let dt = sys.params.dt_s;
    let planned = (protocol.end_time_s() / dt).ceil() as u64;
    let mut schedule = Schedule {
        sample_every: ((opts.force_interval_s / dt).round() as u64).max(1),
        end_step: planned,
    };
    let snap_every = if opts.snapshots > 0 {
        (planned / opts.snapshots as u64).max(1)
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
    let t_start = Instant::now();
    let mut status = RunStatus::Completed;
    let mut last_snap = sys.steps;
    let guard = EnergyGuard::new(sys);
    let (mut wall_work, mut last_sample_t) = (0.0, sys.time_s);
    let mut peak_force = 0.0f64;
    let mut inside_max = particles_inside_tools(sys);
    let mut overlap_max = max_overlap(sys);
    while sys.steps < schedule.end_step {
        let every = schedule.sample_every;
        let next_sample = (sys.steps / every + 1) * every;
        let next_snap = if snap_every == u64::MAX {
            u64::MAX
        } else {
            (sys.steps / snap_every + 1) * snap_every
        };
        let target = next_sample.min(next_snap).min(schedule.end_step);
        if let Err(nf) = stepper.steps(sys, target - sys.steps) {
            status = RunStatus::NonFinite(nf.to_error(sys).to_string());
            break;
        }
        if sys.steps.is_multiple_of(every) || sys.steps == schedule.end_step {
            let walls: Vec<Reaction> = sys
                .walls
                .iter_mut()
                .map(|w| w.take_mean_reaction())
                .collect();
            wall_work += EnergyGuard::wall_work(sys, &walls, sys.time_s - last_sample_t)
                + EnergyGuard::clamp_work(sys, sys.time_s - last_sample_t);
            last_sample_t = sys.time_s;
            if let Some(m) = guard.check(sys, wall_work) {
                status = RunStatus::Unstable(m);
                break;
            }
            let wall_force = walls.iter().map(|r| r.force.norm()).fold(0.0, f64::max);
            inside_max = inside_max.max(particles_inside_tools(sys));
            overlap_max = overlap_max.max(max_overlap(sys));
            let control = protocol.sample(sys, walls, &mut schedule);
            let force_n = protocol.measured_force_n().unwrap_or(wall_force);
            peak_force = peak_force.max(force_n);
            if let Some(cb) = opts.progress.as_mut() {
                cb(&Progress {
                    time_s: sys.time_s,
                    end_s: schedule.end_step as f64 * dt,
                    force_n,
                    peak_force_n: peak_force,
                    wall_s: t_start.elapsed().as_secs_f64(),
                });
            }
            if control == Control::Stop {
                break;
            }
        }
        if sys.steps.is_multiple_of(snap_every) && sys.steps < schedule.end_step {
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
    let stats = RunStats {
        bonds_initial: bonds_initial.max(sys.bonds.len()),
        bonds_broken: sys.broken.len(),
        bonds_broken_tensile: tensile,
        particles: sys.particles.len(),
        particles_lost: sys.lost.len(),
        particles_inside_tools: particles_inside_tools(sys),
        particles_inside_tools_max: inside_max.max(particles_inside_tools(sys)),
        max_overlap: overlap_max.max(max_overlap(sys)),
        contacts_end: touching_pairs(sys),
        pair_list_end: sys.pairs.pairs.len(),
        wall_contacts_end: sys.wall_contacts.keys.len(),
        steps,
        dt_s: dt,
        simulated_s: sys.time_s,
        wall_s,
        particle_steps_per_s: steps as f64 * sys.particles.len() as f64 / wall_s.max(1e-12),
        threads: stepper.threads(),
        timers: stepper.timers,
        status,
    };
    protocol.finish(sys, stats)
}

#[cfg(test)]
mod progress_tests {
    use super::{Progress, ProgressThrottle};

    #[test]
    fn a_throttle_is_due_first_after_its_interval_of_the_run_then_not_again_at_once() {
        let at = |wall_s: f64| Progress {
            time_s: 1e-3,
            end_s: 2e-3,
            force_n: 1.0,
            peak_force_n: 2.0,
            wall_s,
        };
        let mut th = ProgressThrottle::new(5.0);
        assert!(!th.due(&at(4.9)), "not before 5 s of the run");
        assert!(th.due(&at(5.0)), "the first line at 5 s");
        assert!(
            !th.due(&at(60.0)),
            "the next 5 s of wall clock from now, not of the run"
        );
        let mut every = ProgressThrottle::new(0.0);
        assert!((0..3).all(|_| every.due(&at(0.0))), "0: every sample");
    }

    #[test]
    fn progress_line_fraction_and_eta() {
        // 1.2 of 3 ms simulated in 10 s of wall time: 40 %, so 15 s to go.
        let p = Progress {
            time_s: 1.2e-3,
            end_s: 3e-3,
            force_n: 12.314,
            peak_force_n: 20.049,
            wall_s: 10.0,
        };
        assert!((p.fraction() - 0.4).abs() < 1e-12);
        assert!((p.eta_s().unwrap() - 15.0).abs() < 1e-9);
        assert_eq!(
            p.line(),
            "t = 1.200 / 3.000 ms (40 %), force 12.31 N (peak 20.05 N), ETA 15 s"
        );
        let start = Progress { time_s: 0.0, ..p };
        assert_eq!(start.eta_s(), None);
        let long = Progress { wall_s: 200.0, ..p };
        assert!(long.line().ends_with("ETA 5 min"), "{}", long.line()); // 300 s
    }
}
