//! The particle scale of a rendered face: every face row says the diameter of the particles
//! that make the face (`particle_size_um`), and a face smoother than a flat cut through such
//! particles gets a `qc` warning (`render::resolvable_ra_c_um`).

use std::path::Path;

use cutface::render::{self, BatchParams, FileId, ParticleSnapshot};
use cutface::sim::{pairs_within, BandSpec, Sphere, StalkSpec, Vec3};

/// A 5.5 mm stalk of 0.25 mm spheres only (rings), 1.5 mm long.
fn fine_stalk() -> Vec<Sphere> {
    let length = 1.5e-3;
    let mut spec = StalkSpec {
        length_m: length,
        band: Some(BandSpec {
            center_z_m: Some(0.5 * length),
            half_width_m: 0.5 * length,
            sphere_diameter_m: 0.25e-3,
            ..BandSpec::default()
        }),
        ..StalkSpec::default()
    };
    for l in [&mut spec.el1, &mut spec.el2, &mut spec.ip] {
        l.count = (l.count as f64 * length / 26e-3).round() as usize;
    }
    spec.generate().unwrap()
}

/// The face of `spheres`, bonded as the simulator bonds them (centres closer than 1.3 (r₁ + r₂)):
/// rings one diameter apart do not touch across planes, so without bonds only the lowest
/// plane would be held.
fn face(spheres: &[&Sphere]) -> render::FaceResult {
    let pos: Vec<Vec3> = spheres.iter().map(|s| s.pos).collect();
    let rad: Vec<f64> = spheres.iter().map(|s| s.radius).collect();
    let bonds = pairs_within(&pos, &rad, 1.3, 0.0)
        .into_iter()
        .map(|[a, b]| render::Bond {
            a: FileId(a as u64 + 1),
            b: FileId(b as u64 + 1),
            intact: true,
        })
        .collect();
    let snap = ParticleSnapshot {
        ids: (0..spheres.len()).map(|i| FileId(i as u64 + 1)).collect(),
        positions: spheres.iter().map(|s| s.pos.to_array()).collect(),
        radii: spheres.iter().map(|s| s.radius).collect(),
        types: None,
        velocities: None,
        fixed: None,
        bonds: Some(bonds),
        timestep: None,
        time_s: None,
    };
    let bp = BatchParams {
        axis: Some(render::Axis::Z),
        ..BatchParams::default()
    };
    let mut f = render::batch::run_snapshots(Path::new("lattice"), &[snap], &bp);
    assert_eq!(f.len(), 1);
    f.remove(0)
}

#[test]
fn a_flat_cut_through_fine_spheres_is_flagged_and_a_rough_one_is_not() {
    let s = fine_stalk();
    // A plane cut: the face is the spheres' caps only.
    let flat: Vec<&Sphere> = s.iter().filter(|p| p.pos.z < 0.75e-3).collect();
    let f = face(&flat);
    assert!((f.particle_size_um.unwrap() - 250.0).abs() < 1e-6);
    let score = f.score.as_ref().unwrap();
    let ra = score.roughness.ra_c_px * 5.0;
    assert!(
        ra < render::resolvable_ra_c_um(250.0),
        "flat cut Ra_c {ra} µm"
    );
    assert!(
        score
            .qc
            .label()
            .contains("flat cut through 250 µm particles"),
        "{}",
        score.qc.label()
    );
    // A cut with 0.3 mm steps every millimetre across the face: far above the floor.
    let rough: Vec<&Sphere> = s
        .iter()
        .filter(|p| {
            p.pos.z
                < 0.6e-3
                    + if (p.pos.x * 1e3).floor() as i64 % 2 == 0 {
                        0.3e-3
                    } else {
                        0.0
                    }
        })
        .collect();
    let f = face(&rough);
    let score = f.score.as_ref().unwrap();
    assert!(score.roughness.ra_c_px * 5.0 > render::resolvable_ra_c_um(250.0));
    assert!(
        !score.qc.label().contains("flat cut"),
        "{}",
        score.qc.label()
    );
}
