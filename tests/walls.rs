//! Solid walls: a sphere pressed into a wall far deeper than its radius comes back out on the
//! side it entered — a closed box, a closed blade thinner than the sphere, an open sheet — and
//! the shipped scenarios end with no sphere centre inside a closed tool.

use cutface::sim::{
    self, BondParams, Material, MaterialTable, Particles, RigidMotion, SimParams, Stepper, System,
    TriMesh, Vec3, Wall,
};

const R: f64 = 2.5e-4;

/// One sphere above a fixed wall whose top surface is the plane z = 0, driven down at 1 m/s
/// (clamped, prescribed velocity) until its centre is `depth` below that plane — an overlap of
/// R + depth — then released at rest. Returns the centre's z and velocity after `free_steps`.
fn press_and_release(mesh: TriMesh, wall_z: f64, depth: f64, free_steps: u64) -> (f64, f64) {
    let m = Material::default();
    let mut p = Particles::default();
    p.push(1, Vec3::new(1e-5, 2e-5, R + 1e-6), R, m.density_kg_m3, 0);
    p.fixed[0] = true;
    p.vel[0] = Vec3::new(0.0, 0.0, -1.0);
    let mats = MaterialTable::new(vec![m, m, m, Material::steel()], [BondParams::default(); 3]);
    // A soft linear contact so the released sphere leaves at a moderate speed: the stored
    // energy ½k(2R)² = 1.25e-6 J at k = 10 N/m.
    let params = SimParams {
        dt_s: 1e-7,
        contact_law: sim::ContactLaw::Linear {
            normal_stiffness_n_m: 10.0,
            shear_stiffness_n_m: 4.0,
        },
        viscous_damping: false,
        ..SimParams::default()
    };
    let mut sys = System::new(p, mats, params);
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
