//! `cutface render` end to end: the real binary on the real-tool fixture files, on generated
//! simulator-style dumps with bonds, and on malformed files.

use super::stalk::{self, Sphere};
use crate::util;
use cutface::table::Table;
use std::path::{Path, PathBuf};

fn fx(name: &str) -> String {
    util::fixtures()
        .join("formats")
        .join(name)
        .display()
        .to_string()
}

fn run(dir: &Path, args: &[&str]) -> (std::process::Output, Option<Table>) {
    // The tests rerun into one scores.csv: replacing it is asked for (docs/reliability.md).
    let mut args = args.to_vec();
    args.push("--force");
    let o = util::run_in(dir, &args);
    let t = Table::read_csv(&dir.join("scores.csv")).ok();
    (o, t)
}

const REAL: &[&str] = &[
    "lammps_dump_custom_example.txt",
    "lammps_dump_custom_default_format.txt",
    "liggghts_dump_custom_example.txt",
    "liggghts_dump_0.vtk",
    "yade_export_text.txt",
    "yade_export_textExt_attrs.txt",
    "yade_export_textExt_matId.txt",
    "yade_export_textExt_xyzr.txt",
    "yade_vtkexporter-spheres-00000000.vtk",
    "particles_example.vtp",
];

#[test]
fn every_real_tool_file_becomes_scores_rows() {
    let d = tempfile::tempdir().unwrap();
    let files: Vec<String> = REAL.iter().map(|f| fx(f)).collect();
    let mut args = vec![
        "render",
        "--azimuths",
        "0,90",
        "--out",
        "scores.csv",
        "--images",
        "img",
        "--overlays",
        "ov",
    ];
    args.extend(files.iter().map(String::as_str));
    let (o, t) = run(d.path(), &args);
    assert!(o.status.success(), "{}", util::text(&o));
    let t = t.unwrap();
    assert_eq!(t.rows.len(), 2 * REAL.len());
    for r in 0..t.rows.len() {
        assert_eq!(t.get(r, "source"), Some("dem"));
        assert_eq!(t.get(r, "status"), Some("ok"), "{:?}", t.rows[r]);
        assert_eq!(t.get(r, "particles"), Some("3"));
        assert_eq!(t.get(r, "loose_particles"), Some("0"));
        // Three spheres are no cut face; the figures only have to exist.
        let ra: f64 = t.get(r, "ra_c_um").unwrap().parse().unwrap();
        assert!(ra.is_finite() && ra > 0.0, "{ra}");
        assert_eq!(t.get(r, "calibration"), Some("render"));
        assert_eq!(t.get(r, "um_per_px"), Some("5"));
    }
    // The LAMMPS files give their time step; the last snapshot by default.
    let ts: Vec<&str> = (0..t.rows.len())
        .map(|r| t.get(r, "timestep").unwrap())
        .collect();
    assert_eq!(&ts[..6], &["20", "20", "20", "20", "10", "10"]);
    assert!(d.path().join("img/liggghts_dump_0_min_az090.png").is_file());
    assert!(d
        .path()
        .join("ov/particles_example_min_az000.png")
        .is_file());
}

#[test]
fn bonds_from_dump_local_and_vtp() {
    let d = tempfile::tempdir().unwrap();
    let (o, t) = run(
        d.path(),
        &[
            "render",
            &fx("lammps_dump_custom_example.txt"),
            "--bonds",
            &fx("lammps_dump_local_example.txt"),
            "--axis",
            "y",
            "--out",
            "scores.csv",
        ],
    );
    assert!(o.status.success(), "{}", util::text(&o));
    let t = t.unwrap();
    // Along y, 1 and 2 (y = 0) are held by the base clamp and bonded; 3 (y = 0.48 mm, the
    // far end) touches 1 (gap 5 µm) but is unbonded, so it belongs to the other end's piece.
    assert_eq!(
        (t.get(0, "particles"), t.get(0, "loose_particles")),
        (Some("2"), Some("0")),
        "{:?}",
        t.rows[0]
    );
    // Without the bonds file the proximity graph joins all three.
    let (o, t) = run(
        d.path(),
        &[
            "render",
            &fx("lammps_dump_custom_example.txt"),
            "--axis",
            "y",
            "--out",
            "scores.csv",
        ],
    );
    assert!(o.status.success(), "{}", util::text(&o));
    assert_eq!(t.unwrap().get(0, "particles"), Some("3"));
    // VTP bonds: 0–1 intact, 0–2 broken.
    let (o, t) = run(
        d.path(),
        &[
            "render",
            &fx("particles_example.vtp"),
            "--bonds",
            &fx("bonds_example.vtp"),
            "--axis",
            "y",
            "--out",
            "scores.csv",
        ],
    );
    assert!(o.status.success(), "{}", util::text(&o));
    assert_eq!(t.unwrap().get(0, "particles"), Some("2"));
}

fn simulator_run(dir: &Path) -> (PathBuf, usize, usize) {
    // A cut stalk: the retained base, the cut-off top resting on the face (touching it, bonds
    // across the cut broken), and one loose particle lying on the face.
    // Equal radii and small jitter: every lattice neighbour is within the contact tolerance,
    // so each piece is one bonded cluster.
    let cyl = stalk::packed_cylinder(1.0e-3, 6e-3, 0.12e-3, 0.0, 0.02, 3);
    let base: Vec<Sphere> = stalk::cut(&cyl, |_, _| 3.0e-3);
    let top: Vec<Sphere> = cyl
        .iter()
        .filter(|p| p.c[2] > 3.0e-3 + 0.2e-3)
        .copied()
        .collect();
    let hi = base
        .iter()
        .filter(|p| p.c[0].hypot(p.c[1]) < 0.3e-3)
        .max_by(|a, b| a.c[2].total_cmp(&b.c[2]))
        .copied()
        .unwrap();
    let mut all = base.clone();
    let loose_at = all.len();
    all.push(Sphere {
        c: [hi.c[0], hi.c[1], hi.c[2] + hi.r + 0.12e-3],
        r: 0.12e-3,
    });
    all.extend(top.iter().copied());
    // Bonds: within the base and within the top, never across (the cut broke them).
    let nb = base.len();
    let bonds: Vec<(usize, usize)> = stalk::touching(&all, 0.1)
        .into_iter()
        .filter(|&(i, j)| (i < nb && j < nb) || (i > loose_at && j > loose_at))
        .collect();
    let f = dir.join("run1.dump");
    stalk::write_dump(&f, &[(1000, &all[..])]);
    stalk::write_bonds(&dir.join("run1.bonds"), 1000, &bonds);
    (f, nb, top.len())
}

#[test]
fn simulator_dump_with_bonds_both_pieces_and_manifest() {
    let d = tempfile::tempdir().unwrap();
    let (f, nb, ntop) = simulator_run(d.path());
    std::fs::write(
        d.path().join("runs.csv"),
        "path,tool,blade_angle_deg,um_per_px\nrun1.dump,modular,30,4\n",
    )
    .unwrap();
    let (o, t) = run(
        d.path(),
        &[
            "render",
            "run1.dump",
            "--bonds",
            "{dir}/{stem}.bonds",
            "--base",
            "both",
            "--azimuths",
            "0,90",
            "--manifest",
            "runs.csv",
            "--out",
            "scores.csv",
            "--appearance",
            "plain",
        ],
    );
    assert!(o.status.success(), "{}", util::text(&o));
    let t = t.unwrap();
    assert_eq!(t.rows.len(), 4);
    let _ = f;
    for r in 0..4 {
        assert_eq!(t.get(r, "tool"), Some("modular"));
        assert_eq!(t.get(r, "blade_angle_deg"), Some("30"));
        assert_eq!(t.get(r, "timestep"), Some("1000"));
        // The manifest's um_per_px sets this file's render scale.
        assert_eq!(
            (t.get(r, "um_per_px"), t.get(r, "calibration")),
            (Some("4"), Some("render"))
        );
        assert_eq!(t.get(r, "status"), Some("ok"), "{:?}", t.rows[r]);
    }
    assert_eq!(t.get(0, "sample"), Some("run1_min_az000"));
    assert_eq!(t.get(0, "piece"), Some("min"));
    assert_eq!(
        t.get(0, "particles"),
        Some((nb + 1).to_string().as_str()),
        "{:?}",
        t.rows[0]
    );
    assert_eq!(t.get(0, "loose_particles"), Some("1"));
    assert_eq!(t.get(2, "piece"), Some("max"));
    // The loose particle also touches the cut-off top: it counts as loose on that face too.
    assert_eq!(t.get(2, "particles"), Some((ntop + 1).to_string().as_str()));
    assert_eq!(t.get(2, "loose_particles"), Some("1"));
    // Dropping it.
    let (o, t) = run(
        d.path(),
        &[
            "render",
            "run1.dump",
            "--bonds",
            "{dir}/{stem}.bonds",
            "--loose",
            "drop",
            "--out",
            "scores.csv",
            "--appearance",
            "plain",
        ],
    );
    assert!(o.status.success(), "{}", util::text(&o));
    let t = t.unwrap();
    assert_eq!(
        (t.get(0, "particles"), t.get(0, "loose_particles")),
        (Some(nb.to_string().as_str()), Some("1"))
    );
    // Without bonds the top (resting on the face) would merge with the base: the proximity
    // graph cannot separate touching pieces, and `both` says so.
    let (o, t) = run(
        d.path(),
        &[
            "render",
            "run1.dump",
            "--base",
            "both",
            "--out",
            "scores.csv",
            "--appearance",
            "plain",
        ],
    );
    assert_eq!(o.status.code(), Some(1), "{}", util::text(&o));
    let t = t.unwrap();
    assert!(
        t.get(0, "error").unwrap().contains("not cut through"),
        "{:?}",
        t.rows[0]
    );
}

#[test]
fn malformed_file_fails_its_row_and_the_rest_go_on() {
    let d = tempfile::tempdir().unwrap();
    let t = std::fs::read_to_string(fx("lammps_dump_custom_example.txt")).unwrap();
    let cut: String = t.lines().take(34).map(|l| format!("{l}\n")).collect();
    std::fs::write(d.path().join("broken.dump"), cut).unwrap();
    let (o, t) = run(
        d.path(),
        &[
            "render",
            "broken.dump",
            &fx("yade_export_text.txt"),
            "--out",
            "scores.csv",
        ],
    );
    assert_eq!(o.status.code(), Some(1), "{}", util::text(&o));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("broken.dump:34: truncated snapshot at timestep 20"),
        "{err}"
    );
    let t = t.unwrap();
    assert_eq!(t.rows.len(), 2);
    assert_eq!(t.get(0, "status"), Some("failed"));
    assert!(t.get(0, "error").unwrap().contains("broken.dump:34:"));
    assert_eq!(t.get(1, "status"), Some("ok"));
}

#[test]
fn bad_arguments_exit_2() {
    let d = tempfile::tempdir().unwrap();
    for args in [
        vec!["render", "x.dump", "--axis", "w"],
        vec!["render", "x.dump", "--base", "top"],
        vec!["render", "x.dump", "--timestep", "first"],
        vec!["render", "x.dump", "--um-per-px", "0"],
        vec!["render", "x.dump", "--length-unit", "ft"],
        vec!["render", "x.dump", "--azimuths", "0,a"],
    ] {
        let o = util::run_in(d.path(), &args);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {}", util::text(&o));
        let e = String::from_utf8_lossy(&o.stderr);
        assert_eq!(e.trim().lines().count(), 1, "one line: {e}");
    }
}

#[test]
fn generated_4500_particle_stalk_scores_at_four_azimuths() {
    let d = tempfile::tempdir().unwrap();
    let mut s = stalk::packed_cylinder(1.5e-3, 6e-3, 0.1e-3, 0.1, 0.05, 11);
    s.sort_by(|a, b| a.c[2].total_cmp(&b.c[2]));
    s.truncate(4500);
    stalk::write_dump(
        &d.path().join("cut4500.dump"),
        &[(0, &s[..4000]), (5000, &s[..])],
    );
    let (o, t) = run(
        d.path(),
        &[
            "render",
            "cut4500.dump",
            "--um-per-px",
            "5",
            "--azimuths",
            "0,90,180,270",
            "--out",
            "scores.csv",
            "--images",
            "img",
        ],
    );
    assert!(o.status.success(), "{}", util::text(&o));
    let t = t.unwrap();
    assert_eq!(t.rows.len(), 4);
    for r in 0..4 {
        assert_eq!(t.get(r, "status"), Some("ok"), "{:?}", t.rows[r]);
        assert_eq!(t.get(r, "timestep"), Some("5000"));
        assert_eq!(t.get(r, "particles"), Some("4500"));
        let ra: f64 = t.get(r, "ra_c_um").unwrap().parse().unwrap();
        // A flat cut through 0.1 mm particles: relief of a fraction of a particle radius.
        assert!(ra > 1.0 && ra < 50.0, "Ra_c {ra} µm");
    }
    let img = image::open(d.path().join("img/cut4500_min_az090.png")).unwrap();
    assert!(img.width() > 600 && img.height() > 300);
}

#[test]
fn rendered_rows_join_photo_rows_in_one_table() {
    let d = tempfile::tempdir().unwrap();
    let o = util::run_in(
        d.path(),
        &[
            "synth", "--out", "photos", "--n", "3", "--width", "800", "--height", "600", "--group",
            "photo",
        ],
    );
    assert!(o.status.success(), "{}", util::text(&o));
    let o = util::run_in(
        d.path(),
        &[
            "score",
            "photos",
            "--um-per-px",
            "5",
            "--out",
            "photos.csv",
            "--quiet",
        ],
    );
    assert!(o.status.success(), "{}", util::text(&o));
    // Two simulated cuts (two packings): each is one unit in `compare` whatever its azimuths.
    for (name, seed) in [("sim.dump", 5), ("sim2.dump", 6)] {
        let mut s = stalk::packed_cylinder(1.0e-3, 4e-3, 0.1e-3, 0.1, 0.05, seed);
        s.sort_by(|a, b| a.c[2].total_cmp(&b.c[2]));
        s.truncate(1500);
        stalk::write_dump(&d.path().join(name), &[(100, &s[..])]);
    }
    let o = util::run_in(
        d.path(),
        &[
            "render",
            "sim.dump",
            "sim2.dump",
            "--azimuths",
            "0,90,180",
            "--append",
            "photos.csv",
            "--out",
            "all.csv",
        ],
    );
    assert!(o.status.success(), "{}", util::text(&o));
    let t = Table::read_csv(&d.path().join("all.csv")).unwrap();
    let photos = Table::read_csv(&d.path().join("photos.csv")).unwrap();
    assert_eq!(t.rows.len(), photos.rows.len() + 6);
    let src: Vec<&str> = (0..t.rows.len())
        .map(|r| t.get(r, "source").unwrap())
        .collect();
    assert_eq!(
        src.iter().filter(|s| **s == "image").count(),
        photos.rows.len()
    );
    assert_eq!(src.iter().filter(|s| **s == "dem").count(), 6);
    assert_eq!(t.columns.last().map(String::as_str), Some("error"));
    for r in 0..t.rows.len() {
        assert_eq!(t.get(r, "status"), Some("ok"), "{:?}", t.rows[r]);
        assert!(t.get(r, "ra_c_um").unwrap().parse::<f64>().unwrap() > 0.0);
    }
    // The combined table goes straight into `compare`, photos against DEM faces.
    let o = util::run_in(
        d.path(),
        &[
            "compare", "all.csv", "--by", "source", "--metric", "ra_c_um", "--out", "cmp.csv",
            "--quiet",
        ],
    );
    assert!(o.status.success(), "{}", util::text(&o));
}

#[test]
fn output_does_not_depend_on_the_thread_count() {
    let d = tempfile::tempdir().unwrap();
    let (_, _, _) = simulator_run(d.path());
    let mut outs = Vec::new();
    for threads in ["1", "2"] {
        let out = format!("s{threads}.csv");
        let o = util::run_in(
            d.path(),
            &[
                "render",
                "run1.dump",
                &fx("liggghts_dump_0.vtk"),
                "--azimuths",
                "0,45,90",
                "--threads",
                threads,
                "--seed",
                "3",
                "--out",
                &out,
            ],
        );
        assert!(o.status.success(), "{}", util::text(&o));
        outs.push(std::fs::read(d.path().join(&out)).unwrap());
    }
    assert_eq!(outs[0], outs[1]);
}

/// A sweep's `runs/*/particles.dump` share a file name: their samples are named by the path
/// below the common folder, and rendering them again with `--append` replaces their rows
/// rather than duplicating them (issue: "render refuses two inputs with the same file name";
/// "`--append X --out X` twice duplicates rows silently").
#[test]
fn same_file_names_in_different_folders_and_append_again() {
    let d = tempfile::tempdir().unwrap();
    for run in ["a", "b"] {
        let dir = d.path().join("runs").join(run);
        std::fs::create_dir_all(&dir).unwrap();
        std::fs::copy(
            fx("lammps_dump_custom_example.txt"),
            dir.join("particles.dump"),
        )
        .unwrap();
    }
    let args = [
        "render",
        "runs/a/particles.dump",
        "runs/b/particles.dump",
        "--out",
        "scores.csv",
    ];
    let (o, t) = run(d.path(), &args);
    assert!(o.status.success(), "{}", util::text(&o));
    let t = t.unwrap();
    let samples: Vec<&str> = (0..t.rows.len())
        .map(|r| t.get(r, "sample").unwrap())
        .collect();
    assert_eq!(samples, ["a/particles_min_az000", "b/particles_min_az000"]);
    // Each row carries its cut's identity (one unit whatever the azimuths).
    assert_eq!(t.get(0, "cut_id"), Some("a/particles"));
    assert_eq!(t.get(1, "cut_id"), Some("b/particles"));
    // Again, appending to the table it wrote: still two rows, and it says so.
    let o = util::run_in(
        d.path(),
        &[
            "render",
            "runs/a/particles.dump",
            "runs/b/particles.dump",
            "--append",
            "scores.csv",
            "--out",
            "scores2.csv",
        ],
    );
    assert!(o.status.success(), "{}", util::text(&o));
    let t2 = Table::read_csv(&d.path().join("scores2.csv")).unwrap();
    assert_eq!(t2.rows.len(), 2, "{:?}", t2.rows);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("replaced the old rows of 2 sample(s) rendered again"),
        "{err}"
    );
}

/// The Yade case in miniature: a bonded stalk sheared through (two halves, each bonded
/// inside, no bond across the cut), a 22-sphere chip bonded to itself lying beside the stalk at
/// the min end, a few 2-sphere fragments beside it at mid-height, and one lone sphere that
/// strayed beyond the max end; written as Yade `export.textExt` with `id` (offset by 1000, so
/// ids are not row numbers) and `fixed` attributes, and the intact bonds as a plain `id1 id2`
/// table. `render --base both` must score the two halves — the particle counts of the halves
/// exactly, chips, fragments and the stray sphere ignored — with bonds and without.
#[test]
fn sheared_yade_stalk_with_a_plain_bond_table_scores_both_halves() {
    use std::fmt::Write as _;
    let d = tempfile::tempdir().unwrap();
    // 9 mm long (about 2 100 spheres), so the 20-sphere chip is under 1 % of the snapshot, as
    // in the Yade file (22 of about 4 400).
    let cyl = stalk::packed_cylinder(1.0e-3, 9e-3, 0.12e-3, 0.0, 0.02, 5);
    let lower: Vec<Sphere> = stalk::cut(&cyl, |x, _| 2.8e-3 + 0.15 * x);
    let upper: Vec<Sphere> = cyl
        .iter()
        .filter(|p| p.c[2] > 3.2e-3 + 0.15 * p.c[0])
        .copied()
        .collect();
    // The chip: 20 spheres of the lattice near the cut, moved 1.6 mm sideways to the min end.
    let chip: Vec<Sphere> = cyl
        .iter()
        .filter(|p| p.c[2] > 2.9e-3 && p.c[2] < 3.1e-3)
        .take(20)
        .map(|p| Sphere {
            c: [p.c[0] + 2.6e-3, p.c[1], p.c[2] - 2.9e-3],
            r: p.r,
        })
        .collect();
    let frags: Vec<Sphere> = (0..3)
        .flat_map(|k| {
            let z = 2.0e-3 + k as f64 * 1.0e-3;
            [0.0, 0.24e-3].map(|dx| Sphere {
                c: [-2.5e-3 + dx, 0.0, z],
                r: 0.12e-3,
            })
        })
        .collect();
    let stray = Sphere {
        c: [0.0, 0.0, 10.2e-3],
        r: 0.12e-3,
    };
    let mut all: Vec<Sphere> = Vec::new();
    let mut group: Vec<u8> = Vec::new(); // 0 lower, 1 upper, 2 chip, 3 fragment, 4 stray
    for (g, set) in [(0u8, &lower), (1, &upper), (2, &chip), (3, &frags)] {
        all.extend(set.iter().copied());
        group.extend(std::iter::repeat_n(g, set.len()));
    }
    all.push(stray);
    group.push(4);
    assert_eq!(chip.len(), 20);
    assert!(20 * 100 < all.len(), "{} spheres", all.len());
    let mut t = String::from("#format x_y_z_r_attrs\n# x y z r id fixed\n");
    for (i, p) in all.iter().enumerate() {
        let fixed = (group[i] < 2 && (p.c[2] < 0.3e-3 || p.c[2] > 8.7e-3)) as u8;
        let _ = writeln!(
            t,
            "{:.9e}\t{:.9e}\t{:.9e}\t{:.9e}\t{}\t{fixed}",
            p.c[0],
            p.c[1],
            p.c[2],
            p.r,
            1000 + i
        );
    }
    std::fs::write(d.path().join("sheared.txt"), t).unwrap();
    // Intact bonds: touching pairs within one group (fragments pairwise), none across the cut.
    let mut b = String::from("id1 id2\n");
    for (i, j) in stalk::touching(&all, 0.1) {
        if group[i] == group[j] && group[i] < 4 {
            let _ = writeln!(b, "{} {}", 1000 + i, 1000 + j);
        }
    }
    std::fs::write(d.path().join("bonds.txt"), b).unwrap();
    for bonds in [true, false] {
        let mut args = vec![
            "render",
            "sheared.txt",
            "--base",
            "both",
            "--axis",
            "z",
            "--out",
            "scores.csv",
            "--appearance",
            "plain",
        ];
        if bonds {
            args.extend(["--bonds", "bonds.txt"]);
        }
        let (o, t) = run(d.path(), &args);
        assert!(o.status.success(), "bonds {bonds}: {}", util::text(&o));
        let t = t.unwrap();
        assert_eq!(t.rows.len(), 2);
        for (r, want) in [(0, lower.len()), (1, upper.len())] {
            assert_eq!(t.get(r, "status"), Some("ok"), "{:?}", t.rows[r]);
            assert_eq!(
                t.get(r, "particles"),
                Some(want.to_string().as_str()),
                "bonds {bonds}, piece {:?}",
                t.get(r, "piece")
            );
            let ra: f64 = t.get(r, "ra_c_um").unwrap().parse().unwrap();
            assert!(ra.is_finite() && ra > 0.0);
        }
    }
}

/// Writes `s` as a Yade `export.textExt` file with `id` (1000 + row) and, when given, a
/// `fixed` attribute.
fn write_yade(path: &Path, s: &[Sphere], fixed: Option<&[bool]>) {
    use std::fmt::Write as _;
    let mut t = String::from("#format x_y_z_r_attrs\n# x y z r id");
    t.push_str(if fixed.is_some() { " fixed\n" } else { "\n" });
    for (i, p) in s.iter().enumerate() {
        let _ = write!(
            t,
            "{:.9e}\t{:.9e}\t{:.9e}\t{:.9e}\t{}",
            p.c[0],
            p.c[1],
            p.c[2],
            p.r,
            1000 + i
        );
        match fixed {
            Some(f) => {
                let _ = writeln!(t, "\t{}", f[i] as u8);
            }
            None => t.push('\n'),
        }
    }
    std::fs::write(path, t).unwrap();
}

/// Yade's `fixed` attribute decides the held piece. A sheared stalk (9 mm, two halves across a
/// tilted cut) with a 60-sphere chip lying beside its lower end — a slab of the stalk's own
/// lattice moved 2.6 mm sideways, bonded within itself, fixed nowhere. The chip is more than
/// `min_piece_frac` = 1 % of the snapshot and reaches the min end region, so without the
/// attribute the end-region rule counts it into the min piece (lower half + 60); with the
/// clamps' particles marked fixed (the 0.3 mm at each end of the two halves) the min piece is
/// exactly the lower half and the max piece exactly the upper half.
#[test]
fn yade_fixed_attribute_picks_the_held_piece_over_a_chip_at_the_clamp() {
    use std::fmt::Write as _;
    let d = tempfile::tempdir().unwrap();
    let cyl = stalk::packed_cylinder(1.0e-3, 9e-3, 0.12e-3, 0.0, 0.02, 7);
    let lower: Vec<Sphere> = stalk::cut(&cyl, |x, _| 4.3e-3 + 0.15 * x);
    let upper: Vec<Sphere> = cyl
        .iter()
        .filter(|p| p.c[2] > 4.7e-3 + 0.15 * p.c[0])
        .copied()
        .collect();
    let chip: Vec<Sphere> = cyl
        .iter()
        .filter(|p| p.c[2] < 0.7e-3 && p.c[0] > 0.0)
        .take(60)
        .map(|p| Sphere {
            c: [p.c[0] + 2.6e-3, p.c[1], p.c[2]],
            r: p.r,
        })
        .collect();
    assert_eq!(chip.len(), 60);
    let mut all: Vec<Sphere> = Vec::new();
    let mut group: Vec<u8> = Vec::new(); // 0 lower, 1 upper, 2 chip
    for (g, set) in [(0u8, &lower), (1, &upper), (2, &chip)] {
        all.extend(set.iter().copied());
        group.extend(std::iter::repeat_n(g, set.len()));
    }
    assert!(
        60 * 100 > all.len(),
        "the chip is ≥ 1 %: {} spheres",
        all.len()
    );
    let fixed: Vec<bool> = all
        .iter()
        .zip(&group)
        .map(|(p, g)| *g < 2 && (p.c[2] < 0.3e-3 || p.c[2] > 8.7e-3))
        .collect();
    let mut b = String::from("# intact bonds\n");
    for (i, j) in stalk::touching(&all, 0.1) {
        if group[i] == group[j] {
            let _ = writeln!(b, "{} {}", 1000 + i, 1000 + j);
        }
    }
    std::fs::write(d.path().join("bonds.txt"), b).unwrap();
    for with_fixed in [true, false] {
        write_yade(
            &d.path().join("sheared.txt"),
            &all,
            with_fixed.then_some(&fixed[..]),
        );
        let (o, t) = run(
            d.path(),
            &[
                "render",
                "sheared.txt",
                "--base",
                "both",
                "--axis",
                "z",
                "--bonds",
                "bonds.txt",
                "--out",
                "scores.csv",
                "--appearance",
                "plain",
            ],
        );
        assert!(o.status.success(), "fixed {with_fixed}: {}", util::text(&o));
        let t = t.unwrap();
        assert_eq!(t.rows.len(), 2);
        let min_want = if with_fixed {
            lower.len()
        } else {
            lower.len() + chip.len()
        };
        assert_eq!(
            t.get(0, "particles"),
            Some(min_want.to_string().as_str()),
            "fixed {with_fixed}: {:?}",
            t.rows[0]
        );
        assert_eq!(
            t.get(1, "particles"),
            Some(upper.len().to_string().as_str())
        );
        if with_fixed {
            for r in 0..2 {
                assert_eq!(t.get(r, "status"), Some("ok"), "{:?}", t.rows[r]);
            }
        }
    }
}
