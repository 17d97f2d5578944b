//! Generated particle stalks with a known face, and writers for the file formats cutface's
//! simulator emits (LAMMPS `dump custom` snapshots, `dump local` bonds). Shared by the tests
//! and the benchmark (`tests/bench/render.rs` includes this file).
#![allow(dead_code)]

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::fmt::Write as _;
use std::path::Path;

/// A sphere: centre (m) and radius (m).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sphere {
    pub c: [f64; 3],
    pub r: f64,
}

/// A packed cylinder along z, base at z = 0, `length` tall, of radius `radius`: a jittered FCC
/// lattice (nearest-neighbour distance 2·`r`), randomly rotated, radii `r`·(1 ± `spread`),
/// centres jittered by ± `jitter`·`r`. Deterministic for a seed.
pub fn packed_cylinder(
    radius: f64,
    length: f64,
    r: f64,
    spread: f64,
    jitter: f64,
    seed: u64,
) -> Vec<Sphere> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let a = 2.0 * std::f64::consts::SQRT_2 * r;
    // A random rotation (from a random unit quaternion).
    let (u1, u2, u3): (f64, f64, f64) = (rng.gen(), rng.gen(), rng.gen());
    let tau = std::f64::consts::TAU;
    let q = [
        (1.0 - u1).sqrt() * (tau * u2).sin(),
        (1.0 - u1).sqrt() * (tau * u2).cos(),
        u1.sqrt() * (tau * u3).sin(),
        u1.sqrt() * (tau * u3).cos(),
    ];
    let [x, y, z, w] = q;
    let m = [
        [
            1.0 - 2.0 * (y * y + z * z),
            2.0 * (x * y - z * w),
            2.0 * (x * z + y * w),
        ],
        [
            2.0 * (x * y + z * w),
            1.0 - 2.0 * (x * x + z * z),
            2.0 * (y * z - x * w),
        ],
        [
            2.0 * (x * z - y * w),
            2.0 * (y * z + x * w),
            1.0 - 2.0 * (x * x + y * y),
        ],
    ];
    let reach = (radius * radius + length * length).sqrt() + a;
    let n = (reach / a).ceil() as i64 + 1;
    let basis = [
        [0.0, 0.0, 0.0],
        [0.5, 0.5, 0.0],
        [0.5, 0.0, 0.5],
        [0.0, 0.5, 0.5],
    ];
    let mut out = Vec::new();
    let centre = [0.0, 0.0, 0.5 * length];
    for i in -n..=n {
        for j in -n..=n {
            for k in -n..=n {
                for b in &basis {
                    let l = [
                        (i as f64 + b[0]) * a,
                        (j as f64 + b[1]) * a,
                        (k as f64 + b[2]) * a,
                    ];
                    let mut p = [0.0; 3];
                    for d in 0..3 {
                        p[d] = centre[d] + m[d][0] * l[0] + m[d][1] * l[1] + m[d][2] * l[2];
                    }
                    if p[0] * p[0] + p[1] * p[1] > (radius - r) * (radius - r)
                        || p[2] < r
                        || p[2] > length - r
                    {
                        continue;
                    }
                    for c in p.iter_mut() {
                        *c += jitter * r * (2.0 * rng.gen::<f64>() - 1.0);
                    }
                    let rr = r * (1.0 + spread * (2.0 * rng.gen::<f64>() - 1.0));
                    out.push(Sphere { c: p, r: rr });
                }
            }
        }
    }
    // A canonical order, so the same seed gives the same file.
    out.sort_by(|a, b| {
        a.c[2]
            .total_cmp(&b.c[2])
            .then(a.c[0].total_cmp(&b.c[0]))
            .then(a.c[1].total_cmp(&b.c[1]))
    });
    out
}

/// Keeps the spheres whose centre lies at or below the face `top(x, y)`.
pub fn cut(s: &[Sphere], top: impl Fn(f64, f64) -> f64) -> Vec<Sphere> {
    s.iter()
        .copied()
        .filter(|p| p.c[2] <= top(p.c[0], p.c[1]))
        .collect()
}

/// Writes a LAMMPS `dump custom` file in cutface-simulator style (`id type x y z radius vx vy
/// vz`, SI, `ITEM: UNITS si` first), one snapshot per entry of `snaps` (time step, spheres).
pub fn write_dump(path: &Path, snaps: &[(u64, &[Sphere])]) {
    let mut t = String::new();
    for (ts, s) in snaps {
        let _ = write!(
            t,
            "ITEM: UNITS\nsi\nITEM: TIMESTEP\n{ts}\nITEM: NUMBER OF ATOMS\n{}\n",
            s.len()
        );
        t.push_str("ITEM: BOX BOUNDS ff ff ff\n-0.01 0.01\n-0.01 0.01\n-0.01 0.03\n");
        t.push_str("ITEM: ATOMS id type x y z radius vx vy vz\n");
        for (i, p) in s.iter().enumerate() {
            let ty = if p.c[0].hypot(p.c[1]) > 0.8 * 1.5e-3 {
                1
            } else {
                3
            };
            let _ = writeln!(
                t,
                "{} {ty} {:.9e} {:.9e} {:.9e} {:.9e} 0 0 0",
                i + 1,
                p.c[0],
                p.c[1],
                p.c[2],
                p.r
            );
        }
    }
    std::fs::write(path, t).unwrap();
}

/// Writes a `dump local` bonds file (`batom1 batom2 btype`) for one time step; ids are 1-based
/// indices into the dumped spheres.
pub fn write_bonds(path: &Path, ts: u64, pairs: &[(usize, usize)]) {
    let mut t = format!(
        "ITEM: TIMESTEP\n{ts}\nITEM: NUMBER OF ENTRIES\n{}\nITEM: BOX BOUNDS ff ff ff\n-0.01 0.01\n-0.01 0.01\n-0.01 0.03\nITEM: ENTRIES batom1 batom2 btype\n",
        pairs.len()
    );
    for (a, b) in pairs {
        let _ = writeln!(t, "{} {} 1", a + 1, b + 1);
    }
    std::fs::write(path, t).unwrap();
}

/// Pairs whose surface gap is ≤ `tol`·mean radius (brute force; fine for tests).
pub fn touching(s: &[Sphere], tol: f64) -> Vec<(usize, usize)> {
    let mut out = Vec::new();
    for i in 0..s.len() {
        for j in i + 1..s.len() {
            let d = ((s[i].c[0] - s[j].c[0]).powi(2)
                + (s[i].c[1] - s[j].c[1]).powi(2)
                + (s[i].c[2] - s[j].c[2]).powi(2))
            .sqrt();
            if d - s[i].r - s[j].r <= tol * 0.5 * (s[i].r + s[j].r) {
                out.push((i, j));
            }
        }
    }
    out
}

/// As `cutface::render::ParticleSnapshot`.
pub fn particles(s: &[Sphere]) -> cutface::render::ParticleSnapshot {
    cutface::render::ParticleSnapshot {
        ids: (0..s.len() as u64)
            .map(|i| cutface::render::FileId(i + 1))
            .collect(),
        positions: s.iter().map(|p| p.c).collect(),
        radii: s.iter().map(|p| p.r).collect(),
        ..Default::default()
    }
}
