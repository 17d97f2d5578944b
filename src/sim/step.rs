//! The simulation step: velocity Verlet around an explicit sequence of force stages
//! (neighbours → contacts → bonds → tools → integrate), each timed.
//!
//! Parallel and deterministic: every pair, bond and particle–wall contact is evaluated on its
//! own into a buffer slot (work split in fixed-size chunks), and each particle then sums its
//! contributions in a fixed order (pairs, then bonds, then walls, each in ascending index, then
//! its anchor spring if a compliant clamp holds it). No
//! floating-point sum depends on how the work was scheduled, so results are bitwise identical
//! for any thread count.

use std::time::{Duration, Instant};

use rayon::prelude::*;

use super::anchor::{anchor_index, NO_ANCHOR};
use super::bond::{
    bond_energy, update_bonds, BondLink, BondParticles, BrokenBond, StateBlock, BATCH,
};
use super::contact::{contact_force, ContactInput};
use super::ids::{BondId, ParticleId, WallId};
use super::material::MaterialTable;
use super::mesh::{ContactScratch, MeshHit};
use super::neighbour::{build_csr, NeighbourScratch, PARTICLE_CHUNK};
use super::particles::Particles;
use super::system::SimParams;
use super::system::System;
use super::vec3::Vec3;
use super::wall::{Pose, Wall, WallContacts, WallKey};
use crate::error::{Error, Result};

/// Pairs or bonds per parallel task: small enough that two threads share the ~17k bonds of
/// the 4.5k-particle stalk evenly (33 tasks), large enough that a task costs far more than
/// handing it out.
const PAIR_CHUNK: usize = 512;
// The bond stage splits the state blocks with the links.
const _: () = assert!(PAIR_CHUNK.is_multiple_of(BATCH));

/// Wall time spent in each stage, and counts.
#[derive(Debug, Clone, Copy, Default, PartialEq, serde::Serialize)]
pub struct StageTimers {
    /// Pair-list rebuilds and bond formation.
    #[serde(serialize_with = "secs")]
    pub neighbours: Duration,
    /// Sphere–sphere contacts.
    #[serde(serialize_with = "secs")]
    pub contacts: Duration,
    /// Bonds.
    #[serde(serialize_with = "secs")]
    pub bonds: Duration,
    /// Walls and tools.
    #[serde(serialize_with = "secs")]
    pub tools: Duration,
    /// Force sums, damping, velocity Verlet.
    #[serde(serialize_with = "secs")]
    pub integrate: Duration,
    /// Steps taken.
    pub steps: u64,
    /// Of them, steps the stepper ran on one thread because one thread had been the faster
    /// (a loaded machine: [`Stepper::steps`]).
    pub steps_on_one_thread: u64,
    /// Pair-list builds.
    pub neighbour_builds: u64,
    /// Builds of every chunk's wall candidate list (a wall moved far, or the particles or
    /// walls changed).
    pub wall_builds: u64,
    /// Builds of one particle chunk's wall candidate list alone (one of its particles moved
    /// more than half the skin).
    pub wall_chunk_builds: u64,
}

fn secs<S: serde::Serializer>(d: &Duration, s: S) -> std::result::Result<S::Ok, S::Error> {
    s.serialize_f64(d.as_secs_f64())
}

impl StageTimers {
    /// Total of all stages.
    pub fn total(&self) -> Duration {
        self.neighbours + self.contacts + self.bonds + self.tools + self.integrate
    }
}

/// The state went non-finite; the step was undone (positions and velocities are those before
/// it, to rounding) and these particles had a non-finite position, velocity, force or torque.
#[derive(Debug, Clone, PartialEq)]
pub struct NonFinite {
    /// The step that failed (1-based count of steps).
    pub step: u64,
    /// Simulated time of the failed step, s.
    pub time_s: f64,
    /// The offending particles (all of them).
    pub particles: Vec<ParticleId>,
}

impl NonFinite {
    /// As the library error, naming up to ten particles by their file id.
    pub fn to_error(&self, sys: &System) -> Error {
        let tags: Vec<String> = self
            .particles
            .iter()
            .take(10)
            .map(|p| sys.particles.tag[p.idx()].to_string())
            .collect();
        Error::Sim(format!(
            "state went non-finite at step {} (t = {:.6e} s) in {} particle(s): id {}{}; the last good state is kept",
            self.step,
            self.time_s,
            self.particles.len(),
            tags.join(", "),
            if self.particles.len() > 10 { ", ..." } else { "" }
        ))
    }
}

/// What a pair or bond does: the force on its first particle (the second gets −f) and the
/// torque on each particle.
#[derive(Debug, Clone, Copy, Default)]
struct Out3 {
    f: Vec3,
    t: [Vec3; 2],
}

#[derive(Debug, Clone, Copy)]
struct WallOut {
    key: WallKey,
    xi: Vec3,
    roll: Vec3,
    /// Force and torque on the particle.
    f: Vec3,
    t: Vec3,
    /// Torque on the wall about its origin.
    tw: Vec3,
    /// The side the particle touches the wall from (mesh frame; see `TriMesh::contacts_among`).
    side: Vec3,
    /// Power lost to friction in the contact: its tangential force times the slip, F_t·v_rel
    /// (W; with the little the tangential spring stores).
    pt: f64,
}

/// With more than one thread, which pool runs the next batch of steps: the stepper measures
/// the wall time per step on each and uses the faster, probing the other now and then.
///
/// On a machine where another process holds a core, a per-step fork–join over two threads
/// waits whenever the operating system parks one of them mid-stage, and two threads can be
/// slower than one. The outputs are the same bits on any number of threads (the work is split
/// in fixed chunks and summed in a fixed order), so switching between the pools changes only
/// the wall time.
struct ThreadChoice {
    /// The one-thread pool.
    one: std::sync::Arc<rayon::ThreadPool>,
    /// Smoothed wall seconds per step: [all threads, one thread] (NaN: not measured yet).
    per_step: [f64; 2],
    /// Batches since the last probe of the pool not in use.
    since_probe: u32,
    /// Batches between probes: doubles (to [`MAX_PROBE_INTERVAL`]) while a probe loses, back
    /// to [`MIN_PROBE_INTERVAL`] when the choice changes.
    probe_every: u32,
}

const MIN_PROBE_INTERVAL: u32 = 8;
const MAX_PROBE_INTERVAL: u32 = 256;

impl ThreadChoice {
    /// Index of the pool to use for the next batch: 0 all threads, 1 one thread.
    fn pick(&mut self) -> usize {
        let best = self.best();
        self.since_probe += 1;
        if self.since_probe >= self.probe_every
            || self.per_step[1 - best].is_nan() && self.since_probe > 1
        {
            self.since_probe = 0;
            1 - best
        } else {
            best
        }
    }

    fn best(&self) -> usize {
        usize::from(
            self.per_step[1] < self.per_step[0]
                || self.per_step[0].is_nan() && !self.per_step[1].is_nan(),
        )
    }

    /// Records a batch of `n` steps on pool `k` that took `secs`.
    fn record(&mut self, k: usize, n: u64, secs: f64) {
        if n == 0 {
            return;
        }
        let before = self.best();
        let was_probe = k != before;
        let x = secs / n as f64;
        let e = &mut self.per_step[k];
        *e = if e.is_nan() { x } else { 0.5 * *e + 0.5 * x };
        if self.best() != before {
            self.probe_every = MIN_PROBE_INTERVAL;
        } else if was_probe {
            self.probe_every = (self.probe_every * 2).min(MAX_PROBE_INTERVAL);
        }
    }
}

/// Advances a [`System`]; owns only scratch buffers and the thread pools.
pub struct Stepper {
    pool: std::sync::Arc<rayon::ThreadPool>,
    /// With more than one thread: the one-thread pool and the choice between them.
    choice: Option<ThreadChoice>,
    threads: usize,
    nb: NeighbourScratch,
    pair_out: Vec<Out3>,
    pair_active: Vec<bool>,
    bond_out: Vec<Out3>,
    bond_start: Vec<u32>,
    bond_csr: Vec<u32>,
    bond_csr_len: usize,
    bond_breaks: Vec<Vec<BrokenBond>>,
    tools: ToolScratch,
    force_new: Vec<Vec3>,
    torque_new: Vec<Vec3>,
    vel_new: Vec<Vec3>,
    omega_new: Vec<Vec3>,
    /// Per particle, its anchor in `System::anchors` (`NO_ANCHOR`: none).
    anchor_of: Vec<u32>,
    /// Each anchor's force of this step.
    anchor_force: Vec<Vec3>,
    bad: Vec<bool>,
    /// Per chunk, the power local damping took out this step, W.
    damp_work: Vec<f64>,
    /// Per particle, whether it left the domain ([`System::lost`]); empty while none has.
    lost: Vec<bool>,
    built: bool,
    /// Time spent per stage since creation.
    pub timers: StageTimers,
}

impl Stepper {
    /// A stepper with its own pool of `threads` worker threads.
    pub fn new(threads: usize) -> Result<Stepper> {
        if threads == 0 {
            return Err(Error::param("threads", "must be at least 1"));
        }
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .map_err(|e| Error::Sim(format!("cannot start {threads} threads: {e}")))?;
        let choice = if threads > 1 {
            let one = rayon::ThreadPoolBuilder::new()
                .num_threads(1)
                .build()
                .map_err(|e| Error::Sim(format!("cannot start a thread: {e}")))?;
            Some(ThreadChoice {
                one: std::sync::Arc::new(one),
                per_step: [f64::NAN; 2],
                since_probe: 0,
                probe_every: MIN_PROBE_INTERVAL,
            })
        } else {
            None
        };
        Ok(Stepper {
            pool: std::sync::Arc::new(pool),
            choice,
            threads,
            nb: NeighbourScratch::default(),
            pair_out: Vec::new(),
            pair_active: Vec::new(),
            bond_out: Vec::new(),
            bond_start: Vec::new(),
            bond_csr: Vec::new(),
            bond_csr_len: usize::MAX,
            bond_breaks: Vec::new(),
            tools: ToolScratch::default(),
            force_new: Vec::new(),
            torque_new: Vec::new(),
            vel_new: Vec::new(),
            omega_new: Vec::new(),
            anchor_of: Vec::new(),
            anchor_force: Vec::new(),
            bad: Vec::new(),
            damp_work: Vec::new(),
            lost: Vec::new(),
            built: false,
            timers: StageTimers::default(),
        })
    }

    /// This stepper always uses all its threads, never one on a loaded machine (for
    /// measuring the fork–join itself).
    pub fn always_all_threads(mut self) -> Stepper {
        self.choice = None;
        self
    }

    /// Worker threads.
    pub fn threads(&self) -> usize {
        self.threads
    }

    /// Advances `sys` by one time step. On non-finite state the step is undone and the
    /// offending particles are returned.
    pub fn step(&mut self, sys: &mut System) -> std::result::Result<(), NonFinite> {
        self.steps(sys, 1)
    }

    /// Advances `sys` by `n` steps inside one entry into a thread pool (cheaper than `n`
    /// calls of [`Stepper::step`]); stops at the first non-finite step.
    ///
    /// With more than one thread, the batch runs on all of them or on one, whichever has
    /// taken less wall time per step lately (`ThreadChoice`; the outputs are the same bits
    /// either way); [`StageTimers::steps_on_one_thread`] counts the steps run on one.
    pub fn steps(&mut self, sys: &mut System, n: u64) -> std::result::Result<(), NonFinite> {
        let k = self.choice.as_mut().map_or(0, |c| c.pick());
        let pool = match (&self.choice, k) {
            (Some(c), 1) => c.one.clone(),
            _ => self.pool.clone(),
        };
        let (t0, s0) = (Instant::now(), sys.steps);
        let r = pool.install(|| {
            for _ in 0..n {
                self.step_inner(sys)?;
            }
            Ok(())
        });
        let done = sys.steps.saturating_sub(s0);
        if k == 1 {
            self.timers.steps_on_one_thread += done;
        }
        if let Some(c) = self.choice.as_mut() {
            c.record(k, done, t0.elapsed().as_secs_f64());
        }
        r
    }

    fn step_inner(&mut self, sys: &mut System) -> std::result::Result<(), NonFinite> {
        let dt = sys.params.dt_s;
        let n = sys.particles.len();

        // Integrate, first half of velocity Verlet: v(t+½dt) = v(t) + a(t)·½dt, then
        // x(t+dt) = x(t) + v(t+½dt)·dt. Clamped particles keep their prescribed velocity
        // (those of a compliant clamp, their rotation only).
        let t0 = Instant::now();
        anchor_index(&sys.anchors, n, &mut self.anchor_of);
        let moved_far = predict(sys, dt, &self.anchor_of);
        sys.time_s += dt;
        sys.steps += 1;
        let t1 = Instant::now();
        self.timers.integrate += t1 - t0;

        // 1. Neighbours: form the bonds when their time has come; rebuild the pair list when
        //    a particle moved more than half the skin; re-index the bonds when they changed.
        if let Some(f) = sys.formation {
            if sys.time_s >= f.form_time_s {
                sys.form_bonds(&f);
                sys.formation = None;
            }
        }
        let pairs_rebuilt = moved_far || !self.built || sys.pairs.ref_pos.len() != n;
        if pairs_rebuilt {
            self.built = true;
            // Particles that left the domain are frozen where they are and leave the
            // simulation (EDEM deletes them): their bonds are gone (not counted as broken), and
            // they touch nothing — a frozen sphere would be an immovable obstacle in the
            // tool's path (a 10° cut jammed on 28 of them at 241 N, its spheres "inside" the
            // tool).
            let lost_before = sys.lost.len();
            if let Some((lo, hi)) = sys.domain {
                let p = &mut sys.particles;
                for i in 0..n {
                    let x = p.pos[i];
                    if !p.fixed[i]
                        && (x.x < lo.x
                            || x.y < lo.y
                            || x.z < lo.z
                            || x.x > hi.x
                            || x.y > hi.y
                            || x.z > hi.z)
                    {
                        p.fixed[i] = true;
                        p.vel[i] = Vec3::ZERO;
                        p.omega[i] = Vec3::ZERO;
                        sys.lost.push(ParticleId(i as u32));
                    }
                }
            }
            if sys.lost.len() != lost_before || (!sys.lost.is_empty() && self.lost.len() != n) {
                self.lost = sys.lost_mask();
                for (k, l) in sys.bonds.links.iter().enumerate() {
                    if self.lost[l.i as usize] || self.lost[l.j as usize] {
                        sys.bonds.state.break_bond(k);
                    }
                }
            }
            sys.pairs.rebuild(
                &sys.particles.pos,
                &sys.particles.radius,
                sys.params.skin_m,
                &self.lost,
                &mut self.nb,
            );
            self.timers.neighbour_builds += 1;
        }
        if self.bond_csr_len != sys.bonds.len() || self.bond_start.len() != n + 1 {
            let links: Vec<[u32; 2]> = sys.bonds.links.iter().map(|l| [l.i, l.j]).collect();
            build_csr(n, &links, &mut self.bond_start, &mut self.bond_csr);
            self.bond_csr_len = sys.bonds.len();
        }
        let t2 = Instant::now();
        self.timers.neighbours += t2 - t1;

        // 2. Contacts: every listed pair on its own; pairs not touching reset their history.
        // 3. Bonds: incremental update, failure check, log of failures in bond order.
        // 4. Tools: sphere–mesh contacts at the walls' poses at t+dt, and their reactions.
        // The three are independent (disjoint outputs), so they run side by side, in one
        // parallel region: a step has one barrier fewer to wait at.
        let (tc, tb, tt) = self.forces(sys, dt, pairs_rebuilt);
        self.timers.wall_builds = self.tools.builds;
        self.timers.wall_chunk_builds = self.tools.chunk_builds;
        self.timers.contacts += tc;
        self.timers.bonds += tb;
        self.timers.tools += tt;
        let t5 = Instant::now();

        // 5. Integrate: per-particle sums in a fixed order, body force, local damping, the
        //    finiteness check, then the second half-kick v(t+dt) = v(t+½dt) + a(t+dt)·½dt.
        let r = self.integrate(sys, dt);
        self.timers.integrate += t5.elapsed();
        self.timers.steps += 1;
        r
    }

    /// Contacts, bonds and tools side by side; returns the time each took.
    fn forces(
        &mut self,
        sys: &mut System,
        dt: f64,
        pairs_rebuilt: bool,
    ) -> (Duration, Duration, Duration) {
        let np = sys.pairs.pairs.len();
        self.pair_out.resize(np, Out3::default());
        self.pair_active.resize(np, false);
        let nb = sys.bonds.len();
        self.bond_out.resize(nb, Out3::default());
        self.bond_breaks
            .resize_with(nb.div_ceil(PAIR_CHUNK), Vec::new);
        let p = &sys.particles;
        let mats = &sys.materials;
        let params = sys.params;
        let time = sys.time_s;
        sys.pairs.roll.resize(np, Vec3::ZERO);
        let (pairs, xi, roll) = (&sys.pairs.pairs, &mut sys.pairs.xi, &mut sys.pairs.roll);
        let (links, states) = (&sys.bonds.links, sys.bonds.state.blocks_mut());
        let (pair_out, pair_active) = (&mut self.pair_out, &mut self.pair_active);
        let (bond_out, bond_breaks) = (&mut self.bond_out, &mut self.bond_breaks);
        let tool_sys = ToolSys {
            particles: p,
            walls: &mut sys.walls,
            wall_contacts: &mut sys.wall_contacts,
            params: &params,
            materials: mats,
            time_s: time,
            lost: &self.lost,
        };
        let tools = &mut self.tools;
        let ((tc, tb), tt) = rayon::join(
            || {
                rayon::join(
                    || {
                        let t = Instant::now();
                        contacts(p, mats, &params, dt, pairs, xi, roll, pair_out, pair_active);
                        t.elapsed()
                    },
                    || {
                        let t = Instant::now();
                        bonds(
                            p,
                            mats,
                            &params,
                            dt,
                            time,
                            links,
                            states,
                            bond_out,
                            bond_breaks,
                        );
                        t.elapsed()
                    },
                )
            },
            || {
                let t = Instant::now();
                tools.run(tool_sys, dt, pairs_rebuilt);
                t.elapsed()
            },
        );
        for b in &self.bond_breaks {
            sys.broken.extend_from_slice(b);
        }
        (tc, tb, tt)
    }
}

/// What the tool stage reads and writes of the [`System`].
struct ToolSys<'a> {
    particles: &'a Particles,
    walls: &'a mut Vec<Wall>,
    wall_contacts: &'a mut WallContacts,
    params: &'a SimParams,
    materials: &'a MaterialTable,
    time_s: f64,
    /// The particles that left the simulation (empty: none), which touch no wall.
    lost: &'a [bool],
}

/// The tool stage's scratch: wall Verlet lists, poses, per-chunk outputs and their
/// per-particle index for the force sums.
#[derive(Default)]
struct ToolScratch {
    wall_chunks: Vec<Vec<WallOut>>,
    wall_out: Vec<WallOut>,
    wall_start: Vec<u32>,
    poses: Vec<Pose>,
    wall_cand: Vec<Vec<(u32, u32, u32)>>,
    wall_reach: Vec<f64>,
    wall_built_t: f64,
    /// Builds of every chunk's candidate list so far.
    builds: u64,
    /// Builds of one chunk's list alone (a particle of it moved far) so far.
    chunk_builds: u64,
    /// Each particle's position when its chunk's list was built.
    wall_ref: Vec<Vec3>,
    /// The largest radius plus the skin, at the last full build.
    reach_max: f64,
    /// Particles that had left the simulation at the last full build.
    lost_seen: usize,
    /// Tests: build every list every step (the reference the chunk rule must equal).
    #[cfg(test)]
    every_step: bool,
}

impl ToolScratch {
    fn run(&mut self, mut sys: ToolSys<'_>, dt: f64, pairs_rebuilt: bool) {
        let n = sys.particles.len();
        self.wall_out.clear();
        self.wall_start.clear();
        self.wall_start.resize(n + 1, 0);
        for w in sys.walls.iter_mut() {
            w.reaction = Default::default();
        }
        if sys.walls.is_empty() {
            sys.wall_contacts.keys.clear();
            sys.wall_contacts.xi.clear();
            sys.wall_contacts.roll.clear();
            sys.wall_contacts.side.clear();
            return;
        }
        self.poses.clear();
        self.poses
            .extend(sys.walls.iter().map(|w| w.motion.pose(sys.time_s)));
        let p = &sys.particles;
        let skin = sys.params.skin_m;
        let nchunks = n.div_ceil(PARTICLE_CHUNK);
        // Wall Verlet lists: (particle, wall, triangle) within r + skin, one list per particle
        // chunk. A list holds every contact while neither its particles nor the walls have
        // moved more than half the skin since it was built: all lists are rebuilt when a wall
        // has moved that far (or the particles or walls changed), and a chunk's list alone when
        // one of its particles has. A fast fragment thus rebuilds its own chunk's list, not
        // every list with the pair list (which it rebuilds every few dozen steps once bonds
        // break). The lists are sorted by particle, wall and triangle, so a list built later
        // only has other far triangles in it: the contacts, and every output bit, are the same.
        let wall_moved = sys.walls.iter().enumerate().any(|(w, wall)| {
            let dt_b = sys.time_s - self.wall_built_t;
            let v = Vec3::from_array(wall.motion.velocity_m_s).norm();
            let om = Vec3::from_array(wall.motion.angular_velocity_rad_s).norm();
            let rmax = self.wall_reach.get(w).copied().unwrap_or(f64::INFINITY);
            (v + om * rmax) * dt_b > 0.5 * skin
        });
        let lost_now = if pairs_rebuilt {
            sys.lost.iter().filter(|&&l| l).count()
        } else {
            self.lost_seen
        };
        #[cfg(test)]
        let every_step = self.every_step;
        #[cfg(not(test))]
        let every_step = false;
        let full = wall_moved
            || self.wall_cand.len() != nchunks
            || self.wall_ref.len() != n
            || self.wall_reach.len() != sys.walls.len()
            || lost_now != self.lost_seen
            || every_step;
        if full {
            self.wall_reach.clear();
            self.wall_reach.extend(
                sys.walls
                    .iter()
                    .map(|w| w.mesh.vertices.iter().map(|v| v.norm()).fold(0.0, f64::max)),
            );
            self.wall_built_t = sys.time_s;
            self.builds += 1;
            self.lost_seen = lost_now;
            self.reach_max = p.radius.iter().cloned().fold(0.0, f64::max) + skin;
            self.wall_cand.resize_with(nchunks, Vec::new);
            self.wall_ref.clear();
            self.wall_ref.resize(n, Vec3::ZERO);
        }
        {
            let walls = &sys.walls;
            let poses = &self.poses;
            let lost = sys.lost;
            let rmax = self.reach_max;
            // Cheap cull: each wall's world bounding box, grown by the largest reach.
            let boxes: Vec<(Vec3, Vec3)> = walls
                .iter()
                .zip(poses)
                .map(|(w, pose)| {
                    let (lo, hi) = w.mesh.bounds();
                    let mut blo = Vec3::new(f64::INFINITY, f64::INFINITY, f64::INFINITY);
                    let mut bhi = -blo;
                    for k in 0..8 {
                        let c = Vec3::new(
                            if k & 1 == 0 { lo.x } else { hi.x },
                            if k & 2 == 0 { lo.y } else { hi.y },
                            if k & 4 == 0 { lo.z } else { hi.z },
                        );
                        let wc = pose.to_world(c);
                        blo = blo.min(wc);
                        bhi = bhi.max(wc);
                    }
                    let g = Vec3::new(rmax, rmax, rmax);
                    (blo - g, bhi + g)
                })
                .collect();
            let half2 = (0.5 * skin) * (0.5 * skin);
            let rebuilt: usize = self
                .wall_cand
                .par_iter_mut()
                .zip(self.wall_ref.par_chunks_mut(PARTICLE_CHUNK))
                .enumerate()
                .map(|(c, (out, refs))| {
                    let i0 = c * PARTICLE_CHUNK;
                    let moved = |k: usize| (p.pos[i0 + k] - refs[k]).norm2() > half2;
                    if !full && !(0..refs.len()).any(moved) {
                        return 0;
                    }
                    out.clear();
                    let mut scratch = ContactScratch::default();
                    let mut tris = Vec::new();
                    for (k, r) in refs.iter_mut().enumerate() {
                        let i = i0 + k;
                        *r = p.pos[i];
                        if lost.get(i).copied().unwrap_or(false) {
                            continue;
                        }
                        let x = p.pos[i];
                        for (w, wall) in walls.iter().enumerate() {
                            let (lo, hi) = boxes[w];
                            if x.x < lo.x
                                || x.y < lo.y
                                || x.z < lo.z
                                || x.x > hi.x
                                || x.y > hi.y
                                || x.z > hi.z
                            {
                                continue;
                            }
                            tris.clear();
                            wall.mesh.triangles_near(
                                poses[w].to_local(x),
                                p.radius[i] + skin,
                                &mut scratch,
                                &mut tris,
                            );
                            out.extend(tris.iter().map(|&t| (i as u32, w as u32, t)));
                        }
                    }
                    1
                })
                .sum();
            if !full {
                self.chunk_builds += rebuilt as u64;
            }
        }
        let mats = &sys.materials;
        let law = sys.params.contact_law;
        let viscous = sys.params.viscous_damping;
        let walls = &sys.walls;
        let poses = &self.poses;
        let old = &sys.wall_contacts;
        self.wall_chunks.resize_with(nchunks, Vec::new);
        self.wall_chunks
            .par_iter_mut()
            .zip(self.wall_cand.par_iter())
            .for_each(|(out, cands)| {
                out.clear();
                let mut scratch = ContactScratch::default();
                let mut hits: Vec<MeshHit> = Vec::new();
                let mut tris: Vec<u32> = Vec::new();
                let mut k = 0;
                while k < cands.len() {
                    // One run of candidates per (particle, wall).
                    let (i, w, _) = cands[k];
                    tris.clear();
                    while k < cands.len() && cands[k].0 == i && cands[k].1 == w {
                        tris.push(cands[k].2);
                        k += 1;
                    }
                    let (i, w) = (i as usize, w as usize);
                    let (x, r) = (p.pos[i], p.radius[i]);
                    let pose = &poses[w];
                    let wall = &walls[w];
                    hits.clear();
                    let side = old.side_of(i as u32, WallId(w as u32));
                    let local = pose.to_local(x);
                    // The cheap reject: a sphere that did not touch this solid last step and is
                    // clear of its listed triangles now has no contact (`TriMesh::clear_of`).
                    if side.is_none()
                        && wall.mesh.is_closed()
                        && wall.mesh.clear_of(local, r, &tris)
                    {
                        continue;
                    }
                    let side = wall
                        .mesh
                        .contacts_among(local, r, &tris, side, &mut scratch, &mut hits)
                        .unwrap_or(Vec3::ZERO);
                    for h in &hits {
                        let nw = pose.rotation.mul_vec(h.normal); // wall → particle
                        let q = pose.to_world(h.point);
                        let cpt = q + nw * (0.5 * h.overlap);
                        let v_rel = pose.velocity_at(cpt) - (p.vel[i] + p.omega[i].cross(cpt - x));
                        let key = (i as u32, WallId(w as u32), h.key);
                        let (mut xi, mut roll) = old.full_history(key);
                        let input = ContactInput {
                            overlap: h.overlap,
                            normal: -nw,
                            v_rel,
                            omega_rel: p.omega[i] - pose.omega,
                            r_star: r,
                            m_star: p.mass[i],
                            pair: mats.pair(p.material[i], wall.material),
                            dt,
                            viscous,
                        };
                        let o = contact_force(law, &input, &mut xi, &mut roll);
                        out.push(WallOut {
                            key,
                            xi,
                            roll,
                            f: o.force,
                            t: (cpt - x).cross(o.tangential) + o.rolling_torque,
                            tw: (cpt - pose.origin).cross(-o.force) - o.rolling_torque,
                            side,
                            pt: o.tangential.dot(v_rel),
                        });
                    }
                }
            });
        // Gather in particle order: the new history, the reactions, the per-particle index.
        let wc = &mut sys.wall_contacts;
        wc.keys.clear();
        wc.xi.clear();
        wc.roll.clear();
        wc.side.clear();
        for chunk in &self.wall_chunks {
            for o in chunk {
                wc.keys.push(o.key);
                wc.xi.push(o.xi);
                wc.roll.push(o.roll);
                wc.side.push(o.side);
                let r = &mut sys.walls[o.key.1.idx()].reaction;
                r.force -= o.f;
                r.torque += o.tw;
                r.tangential_power_w += o.pt;
                r.contacts += 1;
                self.wall_start[o.key.0 as usize + 1] += 1;
                self.wall_out.push(*o);
            }
        }
        for i in 0..n {
            self.wall_start[i + 1] += self.wall_start[i];
        }
        for w in sys.walls.iter_mut() {
            w.reaction_sum.force += w.reaction.force;
            w.reaction_sum.torque += w.reaction.torque;
            w.reaction_sum.tangential_power_w += w.reaction.tangential_power_w;
            w.reaction_sum.contacts = w.reaction_sum.contacts.max(w.reaction.contacts);
            w.reaction_steps += 1;
        }
    }
}

impl Stepper {
    fn integrate(&mut self, sys: &mut System, dt: f64) -> std::result::Result<(), NonFinite> {
        let n = sys.particles.len();
        self.force_new.resize(n, Vec3::ZERO);
        self.torque_new.resize(n, Vec3::ZERO);
        self.vel_new.resize(n, Vec3::ZERO);
        self.omega_new.resize(n, Vec3::ZERO);
        let nchunks = n.div_ceil(PARTICLE_CHUNK);
        self.bad.clear();
        self.bad.resize(nchunks, false);
        self.damp_work.clear();
        self.damp_work.resize(nchunks, 0.0);
        let g = sys.params.gravity_m_s2;
        let alpha = sys.params.local_damping;
        let half = 0.5 * dt;
        // Anchor springs at x(t+dt), their dashpots at v(t+½dt) (as the contacts' and bonds').
        self.anchor_force.clear();
        for a in &sys.anchors {
            let i = a.particle.idx();
            self.anchor_force
                .push(a.force(sys.particles.pos[i], sys.particles.vel[i], sys.time_s));
        }
        let (anchor_of, anchor_force) = (&self.anchor_of, &self.anchor_force);
        let (pair_out, pair_active, bond_out, wall_out) = (
            &self.pair_out,
            &self.pair_active,
            &self.bond_out,
            &self.tools.wall_out,
        );
        let (ps, pc) = (&self.nb.csr_start, &self.nb.csr);
        let (bs, bc) = (&self.bond_start, &self.bond_csr);
        let ws = &self.tools.wall_start;
        let p = &mut sys.particles;
        let (pos, vel, omega, ext, mass, inertia, fixed) = (
            &p.pos,
            &p.vel,
            &p.omega,
            &p.ext_force,
            &p.mass,
            &p.inertia,
            &p.fixed,
        );
        // New velocities go to scratch and replace the old ones only when all is finite.
        self.force_new
            .par_chunks_mut(PARTICLE_CHUNK)
            .zip(self.torque_new.par_chunks_mut(PARTICLE_CHUNK))
            .zip(self.vel_new.par_chunks_mut(PARTICLE_CHUNK))
            .zip(self.omega_new.par_chunks_mut(PARTICLE_CHUNK))
            .zip(self.bad.par_iter_mut())
            .zip(self.damp_work.par_iter_mut())
            .enumerate()
            .for_each(|(c, (((((fs, ts), vs), ws_), bad), damp))| {
                // Power taken out by local damping in this chunk, W (α·Σ|F_c||v_c|).
                let mut dp = 0.0;
                for k in 0..fs.len() {
                    let i = c * PARTICLE_CHUNK + k;
                    vs[k] = vel[i];
                    ws_[k] = omega[i];
                    // Sum in a fixed order: pairs, bonds, walls, each by ascending index, anchor.
                    let mut f = ext[i] + g * mass[i];
                    let mut t = Vec3::ZERO;
                    // Entry e = 2·index + role; role 1 (second particle) takes −f.
                    for &e in &pc[ps[i] as usize..ps[i + 1] as usize] {
                        let q = (e >> 1) as usize;
                        if !pair_active[q] {
                            continue;
                        }
                        let (o, r) = (&pair_out[q], (e & 1) as usize);
                        f += o.f * (1.0 - 2.0 * r as f64);
                        t += o.t[r];
                    }
                    for &e in &bc[bs[i] as usize..bs[i + 1] as usize] {
                        let (o, r) = (&bond_out[(e >> 1) as usize], (e & 1) as usize);
                        f += o.f * (1.0 - 2.0 * r as f64);
                        t += o.t[r];
                    }
                    for o in &wall_out[ws[i] as usize..ws[i + 1] as usize] {
                        f += o.f;
                        t += o.t;
                    }
                    let anchor = anchor_of[i];
                    if anchor != NO_ANCHOR {
                        f += anchor_force[anchor as usize];
                    }
                    if !fixed[i] {
                        if alpha > 0.0 {
                            // Cundall local damping: each component loses α|F| against its velocity.
                            let (fd, pf) = local_damp(f, vs[k], alpha);
                            let (td, pt) = local_damp(t, ws_[k], alpha);
                            (f, t) = (fd, td);
                            dp += pf + pt;
                        }
                        // Second half-kick: v(t+dt) = v(t+½dt) + a(t+dt)·½dt.
                        vs[k] += f * (half / mass[i]);
                        ws_[k] += t * (half / inertia[i]);
                    } else if anchor != NO_ANCHOR {
                        // A compliant clamp's particle: free in translation, rotation held.
                        if alpha > 0.0 {
                            let (fd, pf) = local_damp(f, vs[k], alpha);
                            f = fd;
                            dp += pf;
                        }
                        vs[k] += f * (half / mass[i]);
                    }
                    if !(f.is_finite()
                        && t.is_finite()
                        && pos[i].is_finite()
                        && vs[k].is_finite()
                        && ws_[k].is_finite())
                    {
                        *bad = true;
                    }
                    fs[k] = f;
                    ts[k] = t;
                }
                *damp = dp;
            });
        if self.bad.iter().any(|b| *b) {
            let mut ids = Vec::new();
            for i in 0..n {
                let (f, t) = (self.force_new[i], self.torque_new[i]);
                if !(f.is_finite()
                    && t.is_finite()
                    && p.pos[i].is_finite()
                    && self.vel_new[i].is_finite()
                    && self.omega_new[i].is_finite())
                {
                    ids.push(ParticleId(i as u32));
                }
            }
            let err = NonFinite {
                step: sys.steps,
                time_s: sys.time_s,
                particles: ids,
            };
            // Undo this step's drift: back to the last good state (to rounding).
            unpredict(sys, dt, &self.anchor_of);
            sys.time_s -= dt;
            sys.steps -= 1;
            return Err(err);
        }
        // Summed in chunk order: the same bits at any thread count.
        sys.local_damping_work_j += self.damp_work.iter().sum::<f64>() * dt;
        std::mem::swap(&mut p.force, &mut self.force_new);
        std::mem::swap(&mut p.torque, &mut self.torque_new);
        std::mem::swap(&mut p.vel, &mut self.vel_new);
        std::mem::swap(&mut p.omega, &mut self.omega_new);
        for (a, f) in sys.anchors.iter_mut().zip(&self.anchor_force) {
            a.force_n = *f;
        }
        Ok(())
    }
}

/// Stage 2: sphere–sphere contacts of the listed pairs.
#[allow(clippy::too_many_arguments)]
fn contacts(
    p: &Particles,
    mats: &MaterialTable,
    params: &SimParams,
    dt: f64,
    pairs: &[[u32; 2]],
    xi: &mut [Vec3],
    roll: &mut [Vec3],
    pair_out: &mut [Out3],
    pair_active: &mut [bool],
) {
    let law = params.contact_law;
    let viscous = params.viscous_damping;
    pairs
        .par_chunks(PAIR_CHUNK)
        .zip(xi.par_chunks_mut(PAIR_CHUNK))
        .zip(roll.par_chunks_mut(PAIR_CHUNK))
        .zip(pair_out.par_chunks_mut(PAIR_CHUNK))
        .zip(pair_active.par_chunks_mut(PAIR_CHUNK))
        .for_each(|((((pairs, xis), rolls), outs), active)| {
            for k in 0..pairs.len() {
                let [a, b] = pairs[k];
                let (a, b) = (a as usize, b as usize);
                let (xa, xb) = (p.pos[a], p.pos[b]);
                let (ra, rb) = (p.radius[a], p.radius[b]);
                let d = xb - xa;
                let rs = ra + rb;
                let dist2 = d.norm2();
                if dist2 >= rs * rs || dist2 == 0.0 {
                    xis[k] = Vec3::ZERO;
                    rolls[k] = Vec3::ZERO;
                    active[k] = false;
                    continue;
                }
                let dist = dist2.sqrt();
                let nrm = d / dist;
                let overlap = rs - dist;
                let c = xa + nrm * (ra - 0.5 * overlap);
                let (wa, wb) = (p.omega[a], p.omega[b]);
                let v_rel = (p.vel[b] + wb.cross(c - xb)) - (p.vel[a] + wa.cross(c - xa));
                let (ma, mb) = (p.mass[a], p.mass[b]);
                let input = ContactInput {
                    overlap,
                    normal: nrm,
                    v_rel,
                    omega_rel: wa - wb,
                    r_star: ra * rb / rs,
                    m_star: ma * mb / (ma + mb),
                    pair: mats.pair(p.material[a], p.material[b]),
                    dt,
                    viscous,
                };
                let o = contact_force(law, &input, &mut xis[k], &mut rolls[k]);
                active[k] = true;
                outs[k] = Out3 {
                    f: o.force,
                    t: [
                        (c - xa).cross(o.tangential) + o.rolling_torque,
                        (c - xb).cross(-o.tangential) - o.rolling_torque,
                    ],
                };
            }
        });
}

/// Stage 3: parallel bonds, with failures logged per chunk.
#[allow(clippy::too_many_arguments)]
fn bonds(
    p: &Particles,
    mats: &MaterialTable,
    params: &SimParams,
    dt: f64,
    time: f64,
    links: &[BondLink],
    states: &mut [StateBlock],
    bond_out: &mut [Out3],
    bond_breaks: &mut [Vec<BrokenBond>],
) {
    let crit = params.break_criterion;
    let viscous = params.viscous_damping;
    links
        .par_chunks(PAIR_CHUNK)
        .zip(states.par_chunks_mut(PAIR_CHUNK / BATCH))
        .zip(bond_out.par_chunks_mut(PAIR_CHUNK))
        .zip(bond_breaks.par_iter_mut())
        .enumerate()
        .for_each(|(c, (((links, states), outs), breaks))| {
            breaks.clear();
            let bp = BondParticles {
                pos: &p.pos,
                vel: &p.vel,
                omega: &p.omega,
                radius: &p.radius,
            };
            update_bonds(
                bp,
                links,
                states,
                &mats.bonds,
                crit,
                viscous,
                dt,
                |k, o, st| {
                    if let (Some((mode, sigma, tau)), Some(st)) = (o.broke, st) {
                        let l = &links[k];
                        breaks.push(BrokenBond {
                            bond: BondId((c * PAIR_CHUNK + k) as u32),
                            particles: [ParticleId(l.i), ParticleId(l.j)],
                            time_s: time,
                            position: o.centre,
                            mode,
                            sigma_pa: sigma,
                            tau_pa: tau,
                            normal_force_n: st.normal_force,
                            energy_j: bond_energy(
                                l.radius,
                                l.axial_weight,
                                &mats.bonds[l.class as usize],
                                st.normal_force,
                                st.shear_force,
                                st.twist_moment,
                                st.bend_moment,
                            ),
                        });
                    }
                    outs[k] = Out3 {
                        f: o.force,
                        t: [o.torque_i, o.torque_j],
                    };
                },
            );
        });
}

/// Cundall local damping of a body with force (or torque) `f` and velocity (or angular
/// velocity) `v`: the damped force, each component less α|f_c| against its velocity, and the
/// power that takes out, α·Σ|f_c||v_c| (W).
#[inline(always)]
fn local_damp(f: Vec3, v: Vec3, alpha: f64) -> (Vec3, f64) {
    let d = |f: f64, v: f64| f - alpha * f.abs() * sign(v);
    let power = alpha * (f.x.abs() * v.x.abs() + f.y.abs() * v.y.abs() + f.z.abs() * v.z.abs());
    (Vec3::new(d(f.x, v.x), d(f.y, v.y), d(f.z, v.z)), power)
}

#[inline(always)]
fn sign(v: f64) -> f64 {
    if v > 0.0 {
        1.0
    } else if v < 0.0 {
        -1.0
    } else {
        0.0
    }
}

/// First half of velocity Verlet; returns true when some particle is now more than half the
/// skin away from where it was at the last pair-list build. `anchor_of`: each particle's
/// anchor (a compliant clamp's particle moves under its forces, its rotation held).
fn predict(sys: &mut System, dt: f64, anchor_of: &[u32]) -> bool {
    let half = 0.5 * dt;
    let lim = 0.25 * sys.params.skin_m * sys.params.skin_m;
    let p = &mut sys.particles;
    let refs = &sys.pairs.ref_pos;
    let have_ref = refs.len() == p.pos.len();
    let (force, torque, mass, inertia, fixed) =
        (&p.force, &p.torque, &p.mass, &p.inertia, &p.fixed);
    p.pos
        .par_chunks_mut(PARTICLE_CHUNK)
        .zip(p.vel.par_chunks_mut(PARTICLE_CHUNK))
        .zip(p.omega.par_chunks_mut(PARTICLE_CHUNK))
        .enumerate()
        .map(|(c, ((xs, vs), ws))| {
            let mut far = false;
            for k in 0..xs.len() {
                let i = c * PARTICLE_CHUNK + k;
                if !fixed[i] {
                    vs[k] += force[i] * (half / mass[i]);
                    ws[k] += torque[i] * (half / inertia[i]);
                } else if anchor_of[i] != NO_ANCHOR {
                    vs[k] += force[i] * (half / mass[i]);
                }
                xs[k] += vs[k] * dt;
                far |= have_ref && (xs[k] - refs[i]).norm2() > lim;
            }
            far
        })
        .reduce(|| false, |a, b| a || b)
}

/// Undoes [`predict`] (to rounding) after a failed step.
fn unpredict(sys: &mut System, dt: f64, anchor_of: &[u32]) {
    let half = 0.5 * dt;
    let p = &mut sys.particles;
    for (i, &anchor) in anchor_of.iter().enumerate().take(p.len()) {
        p.pos[i] -= p.vel[i] * dt;
        if !p.fixed[i] {
            p.vel[i] -= p.force[i] * (half / p.mass[i]);
            p.omega[i] -= p.torque[i] * (half / p.inertia[i]);
        } else if anchor != NO_ANCHOR {
            p.vel[i] -= p.force[i] * (half / p.mass[i]);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn choice() -> ThreadChoice {
        ThreadChoice {
            one: std::sync::Arc::new(
                rayon::ThreadPoolBuilder::new()
                    .num_threads(1)
                    .build()
                    .unwrap(),
            ),
            per_step: [f64::NAN; 2],
            since_probe: 0,
            probe_every: MIN_PROBE_INTERVAL,
        }
    }

    /// Runs `batches` batches of 50 steps, pool k taking `cost[k]` s a step; the share of
    /// batches on one thread.
    fn run(c: &mut ThreadChoice, cost: [f64; 2], batches: usize) -> f64 {
        let mut one = 0;
        for _ in 0..batches {
            let k = c.pick();
            one += k;
            c.record(k, 50, 50.0 * cost[k]);
        }
        one as f64 / batches as f64
    }

    #[test]
    fn the_stepper_runs_on_the_faster_pool_and_probes_the_other_less_and_less() {
        let mut c = choice();
        // Quiet machine: two threads at 0.6 of one thread's time a step. The one-thread pool
        // is probed on the second batch, then every 8, 16, … up to 256 batches.
        let share = run(&mut c, [0.6e-3, 1.0e-3], 1000);
        assert_eq!(c.best(), 0);
        assert_eq!(c.probe_every, MAX_PROBE_INTERVAL);
        assert!(
            share > 0.0 && share < 0.02,
            "one thread on {share} of the batches"
        );
        // The machine gets loaded: two threads now take 1.5× one thread's time. The next
        // probe finds it and the stepper stays on one thread.
        let share = run(&mut c, [1.5e-3, 1.0e-3], 1000);
        assert_eq!(c.best(), 1);
        assert!(share > 0.7, "one thread on {share} of the batches");
        // Quiet again: the probes of the two-thread pool find it faster and it takes over.
        let share = run(&mut c, [0.6e-3, 1.0e-3], 1000);
        assert_eq!(c.best(), 0);
        assert!(share < 0.3, "one thread on {share} of the batches");
    }

    /// A sphere shot at 5 m/s into a resting closed box rebuilds its own chunk's wall list
    /// every 50 steps (half the skin), while 600 others drift off the box's top and a second
    /// box, moving at 0.4 m/s, pushes into their first row: the run is bit for bit the one
    /// that builds every list every step, with 4 whole builds in 3,000 steps.
    #[test]
    fn a_fast_sphere_rebuilds_its_chunks_wall_list_and_changes_no_bit() {
        use crate::sim::{BondParams, Material, MaterialTable, RigidMotion, TriMesh, Wall};
        let r = 1e-4;
        let build = || {
            let m = Material::default();
            let mut p = Particles::default();
            // 3 chunks: a 24 × 25 layer resting 1 % of r into the box top at z = 0, then the
            // fast sphere, 0.5 mm above the top and on its way down.
            for k in 0..600 {
                let (x, y) = ((k % 24) as f64, (k / 24) as f64);
                p.push(
                    k,
                    Vec3::new(2.5 * r * x, 2.5 * r * y, 0.99 * r),
                    r,
                    1000.0,
                    0,
                );
            }
            p.push(600, Vec3::new(1e-3, 1e-3, 1.4e-3), r, 1000.0, 0);
            p.vel[600] = Vec3::new(0.0, 0.0, -5.0);
            let mats =
                MaterialTable::new(vec![m, m, m, Material::steel()], [BondParams::default(); 3]);
            let params = SimParams {
                dt_s: 1e-7,
                skin_m: 5e-5,
                ..SimParams::default()
            };
            let mut sys = System::new(p, mats, params);
            sys.add_wall(Wall::new(
                "box",
                TriMesh::cuboid(Vec3::new(4e-3, 4e-3, 1e-3)),
                RigidMotion::fixed_at([2e-3, 2e-3, -1e-3]),
                3,
            ));
            sys.add_wall(Wall::new(
                "sweeper",
                TriMesh::cuboid(Vec3::new(2e-4, 4e-3, 2e-4)),
                RigidMotion {
                    position_m: [-3.2e-4, 2e-3, 2e-4],
                    velocity_m_s: [0.4, 0.0, 0.0],
                    ..RigidMotion::default()
                },
                3,
            ));
            sys
        };
        let bits = |sys: &System| -> Vec<u64> {
            let p = &sys.particles;
            (0..p.len())
                .flat_map(|i| [p.pos[i], p.vel[i], p.omega[i]])
                .flat_map(|v| v.to_array())
                .map(f64::to_bits)
                .collect()
        };
        let (mut a, mut b) = (build(), build());
        let mut st_a = Stepper::new(1).unwrap();
        let mut st_b = Stepper::new(1).unwrap();
        st_b.tools.every_step = true;
        for _ in 0..30 {
            st_a.steps(&mut a, 100).unwrap();
            st_b.steps(&mut b, 100).unwrap();
            assert_eq!(bits(&a), bits(&b), "at step {}", a.steps);
        }
        // The fast sphere reached the box and came back up; the sweeper pushed the first row.
        assert!(a.particles.vel[600].z > 0.0, "{:?}", a.particles.vel[600]);
        assert!(a.particles.vel[0].x > 0.05, "{:?}", a.particles.vel[0]);
        let (ta, tb) = (st_a.timers, st_b.timers);
        assert_eq!(tb.wall_builds, 3000);
        // The sweeper moves half the skin in 625 steps: 4 whole builds; the fast sphere half
        // the skin in 50, about 12 builds of its chunk between two whole ones (without them
        // it would pass 0.3 mm between two builds and miss the box: the bits would differ).
        assert!(ta.wall_builds <= 6, "{ta:?}");
        assert!(ta.wall_chunk_builds >= 30, "{ta:?}");
    }
}
