//! Solid walls: a sphere pressed into a wall far deeper than its radius comes back out on the
//! side it entered — a closed box, a closed blade thinner than the sphere, an open sheet — and
//! the shipped small shear and cut scenarios never have a sphere centre inside a closed tool;
//! both protocols on particles and bonds read from a file, clamped by region.

use cutface::experiment::{self, RunOptions, Scenario};
use cutface::sim::{
    self, BondParams, Material, MaterialTable, Particles, RigidMotion, SimParams, Stepper, System,
    TriMesh, Vec3, Wall,
};

use crate::util;

const R: f64 = 2.5e-4;

/// One held (clamped) tissue sphere of radius R at `at`, a steel material for walls (index 3)
/// and a soft linear contact without dashpots: `base`'s other fields. The stiffness keeps a
/// sphere released from overlap 2R moderate: the stored energy ½k(2R)² = 1.25e-6 J at
/// k = 10 N/m.
fn held_sphere(at: Vec3, base: SimParams) -> System {
    let m = Material::default();
    let mut p = Particles::default();
    p.push(1, at, R, m.density_kg_m3, 0);
    p.fixed[0] = true;
    let mats = MaterialTable::new(vec![m, m, m, Material::steel()], [BondParams::default(); 3]);
    let params = SimParams {
        dt_s: 1e-7,
        contact_law: sim::ContactLaw::Linear {
            normal_stiffness_n_m: 10.0,
            shear_stiffness_n_m: 4.0,
        },
        viscous_damping: false,
        ..base
    };
    System::new(p, mats, params)
}

/// One sphere above a fixed wall whose top surface is the plane z = 0, driven down at 1 m/s
/// (clamped, prescribed velocity) until its centre is `depth` below that plane — an overlap of
/// R + depth — then released at rest. Returns the centre's z and velocity after `free_steps`.
fn press_and_release(mesh: TriMesh, wall_z: f64, depth: f64, free_steps: u64) -> (f64, f64) {
    let mut sys = held_sphere(Vec3::new(1e-5, 2e-5, R + 1e-6), SimParams::default());
    sys.particles.vel[0] = Vec3::new(0.0, 0.0, -1.0);
    sys.add_wall(Wall::new(
        "wall",
        mesh,
        RigidMotion::fixed_at([0.0, 0.0, wall_z]),
        3,
    ));
    let mut st = Stepper::new(1).unwrap();
    while sys.particles.pos[0].z > -depth {
        st.step(&mut sys).unwrap();
    }
    sys.particles.fixed[0] = false;
    sys.particles.vel[0] = Vec3::ZERO;
    st.steps(&mut sys, free_steps).unwrap();
    (sys.particles.pos[0].z, sys.particles.vel[0].z)
}

/// Reference: released with overlap 2R on a spring of k = 10 N/m, the sphere (m = ρ 4/3 π R³
/// = 6.545e-8 kg) leaves at v = 2R √(k/m) = 6.18 m/s and is clear of the wall (z > R) after a
/// quarter period, π/2 √(m/k) = 1.27e-4 s = 1,270 steps; 5,000 steps leave it ≈ 2.3 mm above.
/// Before the fix the box wall let the centre stay inside (no contact once deeper than R) and
/// the thin blade pushed it out below.
#[test]
fn a_sphere_pressed_into_a_box_to_twice_its_radius_comes_back_out_on_top() {
    let box_wall = TriMesh::cuboid(Vec3::new(2e-3, 2e-3, 1e-3));
    assert!(box_wall.is_closed());
    let (z, vz) = press_and_release(box_wall, -1e-3, R, 5_000);
    let mass = 1000.0 * 4.0 / 3.0 * std::f64::consts::PI * R.powi(3);
    let v_ref = 2.0 * R * (10.0 / mass).sqrt();
    assert!(z > R, "centre at z = {z} m: not back out on top");
    assert!(
        (vz - v_ref).abs() < 0.02 * v_ref,
        "leaves at {vz} m/s vs {v_ref} m/s"
    );
}

#[test]
fn a_sphere_pressed_through_a_thin_closed_blade_comes_back_the_way_it_came() {
    // A blade 0.2 R thick: at overlap 2R the centre is 0.8 R beyond its far face.
    let blade = TriMesh::cuboid(Vec3::new(2e-3, 2e-3, 0.1 * R));
    let (z, vz) = press_and_release(blade, -0.1 * R, R, 5_000);
    assert!(
        z > R && vz > 0.0,
        "z = {z} m, vz = {vz} m/s: went out the far side"
    );
    // A prism blade with a wedge edge (any winding of the profile is turned outwards).
    let wedge = TriMesh::prism(
        &[
            (-2e-3, -0.2 * R),
            (-2e-3, 0.0),
            (2e-3, 0.0),
            (2.5e-3, -0.1 * R),
            (2e-3, -0.2 * R),
        ],
        2e-3,
    )
    .unwrap();
    assert!(wedge.is_closed());
    let (z, vz) = press_and_release(wedge, 0.0, R, 5_000);
    assert!(z > R && vz > 0.0, "wedge: z = {z} m, vz = {vz} m/s");
}

#[test]
fn an_open_sheet_keeps_the_side_a_sphere_came_from() {
    let sheet = TriMesh::rectangle(2e-3, 2e-3);
    assert!(!sheet.is_closed());
    let (z, vz) = press_and_release(sheet.clone(), 0.0, R, 5_000);
    assert!(
        z > R && vz > 0.0,
        "z = {z} m, vz = {vz} m/s: flipped to the far side"
    );
    // Two-sided: a sphere released just below the sheet, touching it, is pushed down.
    let m = Material::default();
    let mut p = Particles::default();
    p.push(1, Vec3::new(0.0, 0.0, -0.5 * R), R, m.density_kg_m3, 0);
    let mats = MaterialTable::new(vec![m, m, m, Material::steel()], [BondParams::default(); 3]);
    let mut sys = System::new(p, mats, SimParams::default());
    sys.add_wall(Wall::new("sheet", sheet, RigidMotion::default(), 3));
    Stepper::new(1).unwrap().steps(&mut sys, 2_000).unwrap();
    assert!(sys.particles.vel[0].z < 0.0, "{:?}", sys.particles.vel[0]);
}

/// The particles of `file` (a shipped scenario) written as the geometry tables, unclamped, and
/// the scenario rewritten to read them with the clamps given as two slabs over the same ends.
fn from_file(file: &str, dir: &std::path::Path) -> (Scenario, Scenario) {
    let path = util::fixtures().join("scenarios").join(file);
    let text = std::fs::read_to_string(&path).unwrap();
    let sc = Scenario::parse(&path, &text).unwrap();
    let built = experiment::build_system(&sc, &util::fixtures().join("scenarios")).unwrap();
    let (atoms, bonds) = sim::geometry_tables(&built.system);
    // Unclamped in the file: the regions must find the clamped ends again.
    let atoms: String = atoms
        .lines()
        .map(|l| match l.strip_suffix(" 1") {
            Some(s) => format!("{s} 0\n"),
            None => format!("{l}\n"),
        })
        .collect();
    std::fs::write(dir.join("p.txt"), atoms).unwrap();
    std::fs::write(dir.join("b.txt"), bonds).unwrap();
    let (lo, hi) = built.system.particles.bounds();
    let l = sc.clamps.length_m;
    // The length rule clamps centres with z < lo + l or z > hi − l; a slab is inclusive, so
    // its inner bound is pulled in by 1 nm.
    let regions = format!(
        "[clamps]\n[[clamps.regions]]\naxis = \"z\"\nfrom_mm = -1.0\nto_mm = {}\n[[clamps.regions]]\naxis = \"z\"\nfrom_mm = {}\nto_mm = 100.0\n",
        (lo.z + l) * 1e3 - 1e-6,
        (hi.z - l) * 1e3 + 1e-6
    );
    let start = text.find("[clamps]").unwrap();
    let end = start + text[start..].find("\n\n").unwrap();
    let text = format!(
        "[geometry]\nfile = \"p.txt\"\nformat = \"table\"\nbonds_file = \"b.txt\"\n\n{}{}{}",
        &text[..start],
        regions,
        &text[end..]
    );
    (sc, Scenario::parse(&dir.join("f.toml"), &text).unwrap())
}

/// The shear protocol on particles and bonds read from a file, clamped by region: the same
/// particles, clamps, bonds and walls as the generated stalk, hence the same peak (the file
/// keeps the particle and bond order, so the run is the same one to rounding), and no sphere
/// centre inside a closed tool (support plates, blade) at any sample.
#[test]
fn the_shear_test_runs_on_file_geometry_with_clamps_by_region() {
    let dir = tempfile::tempdir().unwrap();
    let (gen, file) = from_file("shear_small.toml", dir.path());
    let mut a = experiment::prepare(&gen, &util::fixtures().join("scenarios")).unwrap();
    let mut b = experiment::prepare(&file, dir.path()).unwrap();
    assert_eq!(a.system.particles.fixed, b.system.particles.fixed);
    assert_eq!(a.system.bonds.len(), b.system.bonds.len());
    assert_eq!(a.system.walls.len(), b.system.walls.len());
    let ra = experiment::run(&mut a, RunOptions::from_scenario(&gen)).unwrap();
    let rb = experiment::run(&mut b, RunOptions::from_scenario(&file)).unwrap();
    assert!(ra.peak_force_n > 1.0, "{}", ra.peak_force_n);
    assert!(
        (ra.peak_force_n - rb.peak_force_n).abs() < 0.02 * ra.peak_force_n,
        "generated {} N vs file {} N",
        ra.peak_force_n,
        rb.peak_force_n
    );
    for r in [&ra, &rb] {
        assert_eq!(r.run.particles_inside_tools_max, 0);
        assert_eq!(r.run.particles_inside_tools, 0);
    }
}

/// The cutting protocol on file geometry clamped by region: it runs, cuts like the generated
/// stalk, and no sphere centre is ever inside the tool.
#[test]
fn the_cut_runs_on_file_geometry_with_clamps_by_region() {
    let dir = tempfile::tempdir().unwrap();
    let (gen, file) = from_file("cut_small.toml", dir.path());
    let mut a = experiment::prepare(&gen, &util::fixtures().join("scenarios")).unwrap();
    let mut b = experiment::prepare(&file, dir.path()).unwrap();
    assert_eq!(a.system.particles.fixed, b.system.particles.fixed);
    let ra = experiment::run_cut(&mut a, RunOptions::from_scenario(&gen)).unwrap();
    let rb = experiment::run_cut(&mut b, RunOptions::from_scenario(&file)).unwrap();
    assert_eq!(rb.run.status, experiment::RunStatus::Completed);
    let (pa, pb) = (ra.peaks.resultant_n, rb.peaks.resultant_n);
    assert!(
        pa > 0.1 && (pa - pb).abs() < 0.05 * pa,
        "generated {pa} N vs file {pb} N"
    );
    for r in [&ra, &rb] {
        assert_eq!(r.run.particles_inside_tools_max, 0);
    }
}

/// A clamp region that is neither a box nor a slab is refused naming its key.
#[test]
fn a_clamp_region_must_be_a_box_or_a_slab() {
    let text = "[simulation]\nend_time_s = 1e-4\n[[clamps.regions]]\naxis = \"z\"\nfrom_mm = 0.0\n";
    let e = Scenario::parse(std::path::Path::new("r.toml"), text)
        .unwrap_err()
        .to_string();
    assert!(e.contains("clamps.regions[0]") && e.contains("slab"), "{e}");
}

/// A bonded chain of three spheres along x (the first clamped), the last one outside the
/// domain, and a box swept down through that last sphere at 5 m/s. Returns the largest wall
/// force over the sweep, whether the last sphere's bond is intact at the end, the broken-bond
/// count, the spheres counted inside the box while it holds the last one's centre, and the lost
/// list.
fn sweep_box_through_the_chain_end(bounded: bool) -> (f64, bool, usize, usize, Vec<u32>) {
    let m = Material::default();
    let mut p = Particles::default();
    for k in 0..3 {
        p.push(
            k + 1,
            Vec3::new(2.0 * R * k as f64, 0.0, 0.0),
            R,
            m.density_kg_m3,
            0,
        );
    }
    p.fixed[0] = true;
    let mats = MaterialTable::new(vec![m, m, m, Material::steel()], [BondParams::default(); 3]);
    let mut sys = System::new(p, mats, SimParams::default());
    sys.form_bonds(&sim::BondFormation {
        contact_radius_factor: 1.01,
        ..Default::default()
    });
    assert_eq!(sys.bonds.len(), 2);
    if bounded {
        // The first two spheres inside, the third's centre (x = 4R) beyond x = 3R.
        sys.domain = Some((Vec3::new(-R, -R, -R), Vec3::new(3.0 * R, R, R)));
    }
    let half = Vec3::new(R, R, 2.0 * R);
    sys.add_wall(Wall::new(
        "box",
        TriMesh::cuboid(half),
        RigidMotion {
            position_m: [4.0 * R, 0.0, 4.0 * R],
            velocity_m_s: [0.0, 0.0, -5.0],
            ..RigidMotion::default()
        },
        3,
    ));
    sys.params.dt_s = 0.2 * sim::time_step_limits(&sys).limit_s();
    let mut st = Stepper::new(1).unwrap();
    let (mut fmax, mut inside) = (0.0_f64, 0);
    // Until the box's centre is 4R below the chain: it has passed the third sphere whole.
    while sys.time_s < 8.0 * R / 5.0 {
        st.step(&mut sys).unwrap();
        fmax = fmax.max(sys.walls[0].reaction.force.norm());
        let zc = 4.0 * R - 5.0 * sys.time_s;
        if zc.abs() < R {
            inside = inside.max(experiment::particles_inside_tools(&sys));
        }
    }
    (
        fmax,
        sys.bonds.state.intact(1),
        sys.broken.len(),
        inside,
        sys.lost.iter().map(|id| id.0).collect(),
    )
}

/// Regression (issue 16's study bench, the modular tool at 10°, seed 1: peak tangential
/// 241 N against 14–16 N for the other seeds, 28 sphere centres "inside" the tool). Spheres
/// flung out of the domain were frozen where they were, as immovable obstacles in the turning
/// tool's path; the tool ploughed into them. A sphere that leaves the domain now leaves the
/// simulation, as EDEM deletes it: a box swept through it feels nothing, its bond is gone
/// (not counted as broken), and it is not counted inside the box. The same sweep in an
/// unbounded system hits the sphere (the check can fail).
#[test]
fn a_sphere_that_left_the_domain_touches_nothing_and_holds_no_bond() {
    let (fmax, intact, broken, inside, lost) = sweep_box_through_the_chain_end(true);
    assert_eq!(lost, vec![2], "the third sphere is lost at the first step");
    assert_eq!(
        fmax, 0.0,
        "the box passed through the lost sphere without a force"
    );
    assert!(!intact, "the lost sphere's bond is gone");
    assert_eq!(broken, 0, "a lost sphere's bond is not counted as broken");
    assert_eq!(inside, 0, "a lost sphere is not counted inside a tool");
    let (fmax, _, _, _, lost) = sweep_box_through_the_chain_end(false);
    assert!(lost.is_empty());
    assert!(
        fmax > 1e-3,
        "unbounded, the box hits the third sphere: {fmax} N"
    );
}

/// The friction part of a wall's work: a held sphere pressed onto a plate that slides past it
/// at v = 0.1 m/s. Once the contact slides, the plate's tangential force on the sphere is
/// μ·F_n along the motion, so the power it puts in through friction is μ·F_n·v
/// (hand-computed, μ = 0.3 for tissue on steel; F_n the normal force the plate feels).
#[test]
fn a_sliding_plate_does_friction_work_mu_times_the_normal_force_times_the_speed() {
    let mut sys = held_sphere(
        Vec3::new(0.0, 0.0, 0.9 * R),
        SimParams {
            local_damping: 0.0,
            gravity_m_s2: Vec3::ZERO,
            ..SimParams::default()
        },
    );
    let v = 0.1;
    sys.add_wall(Wall::new(
        "plate",
        TriMesh::cuboid(Vec3::new(5e-3, 5e-3, 1e-3)),
        RigidMotion {
            position_m: [0.0, 0.0, -1e-3],
            velocity_m_s: [v, 0.0, 0.0],
            ..RigidMotion::default()
        },
        3,
    ));
    let mut st = Stepper::new(1).unwrap();
    // ξ reaches μ·F_n/k_s = 0.3·(10 N/m·0.1 R)/(4 N/m) = 1.9e-5 m after 190 µs: slide for
    // 300 µs. Before that the power is k_s·ξ·v, below μ·F_n·v.
    st.steps(&mut sys, 3_000).unwrap();
    let r = sys.walls[0].reaction;
    let fn_ = r.force.z.abs();
    let mu = sys.materials.pair(0, 3).friction;
    let expect = mu * fn_ * v;
    assert!(fn_ > 0.0 && r.contacts == 1, "{r:?}");
    assert!(
        (r.tangential_power_w - expect).abs() < 1e-6 * expect,
        "friction power {} W vs μ·F_n·v = {expect} W",
        r.tangential_power_w
    );
}
