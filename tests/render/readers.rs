//! The particle readers on the files real DEM tools wrote (`fixtures/formats/`, copied from
//! `shared/formats/`; expected values read off the files by hand) and on malformed variants.

use crate::util;
use cutface::render::io::{self, Format, LengthUnit, ReadOptions, TimestepSel};
use cutface::render::{FileId, ParticleSnapshot};
use std::path::{Path, PathBuf};

fn fx(name: &str) -> PathBuf {
    util::fixtures().join("formats").join(name)
}

fn read(name: &str, opts: &ReadOptions) -> Vec<ParticleSnapshot> {
    io::read_particles(&fx(name), opts).unwrap_or_else(|e| panic!("{name}: {e}"))
}

fn close(a: f64, b: f64) -> bool {
    (a - b).abs() <= 1e-12 + 1e-9 * b.abs()
}

fn ids(v: &[u64]) -> Vec<FileId> {
    v.iter().map(|&i| FileId(i)).collect()
}

#[test]
fn lammps_dump_custom_last_and_chosen_timestep() {
    let s = read("lammps_dump_custom_example.txt", &ReadOptions::default());
    assert_eq!(s.len(), 1);
    let p = &s[0];
    assert_eq!(p.timestep, Some(20));
    assert_eq!(p.ids, ids(&[1, 2, 3]));
    assert!(close(p.positions[0][0], -7.883722e-08));
    assert!(close(p.positions[1][0], 4.900788e-04));
    assert!(close(p.positions[2][1], 4.8e-4));
    assert_eq!(p.radii, vec![2.5e-4, 2.5e-4, 2.25e-4]);
    assert_eq!(p.types.as_deref(), Some(&[1, 1, 2][..]));
    assert!(close(p.velocities.as_ref().unwrap()[0][0], -7.852442e-02));
    let o = ReadOptions {
        timestep: TimestepSel::Step(10),
        ..ReadOptions::default()
    };
    let p = &read("lammps_dump_custom_example.txt", &o)[0];
    assert!(close(p.positions[0][0], -1.976781e-08));
    let o = ReadOptions {
        timestep: TimestepSel::All,
        ..ReadOptions::default()
    };
    let all = read("lammps_dump_custom_example.txt", &o);
    assert_eq!(
        all.iter().map(|p| p.timestep.unwrap()).collect::<Vec<_>>(),
        vec![0, 10, 20]
    );
    let o = ReadOptions {
        timestep: TimestepSel::Step(15),
        ..ReadOptions::default()
    };
    let e = io::read_particles(&fx("lammps_dump_custom_example.txt"), &o)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("no snapshot at timestep 15 (the file has: 0, 10, 20)"),
        "{e}"
    );
}

#[test]
fn lammps_scaled_coordinates_and_shuffled_rows() {
    // The last snapshot of the example rewritten as LAMMPS would with `xs ys zs diameter`:
    // xs = (x − xlo)/(xhi − xlo) in the box [−2, 2] mm, rows in reverse order.
    let t = "ITEM: TIMESTEP\n20\nITEM: NUMBER OF ATOMS\n3\nITEM: BOX BOUNDS ff ff ff\n\
             -2.0e-03 2.0e-03\n-2.0e-03 2.0e-03\n-2.0e-03 2.0e-03\nITEM: ATOMS id type xs ys zs diameter\n\
             3 2 0.5 0.62 0.5 4.5e-4\n2 1 0.622519700 0.5 0.5 5e-4\n1 1 0.49998029 0.5 0.5 5e-4\n";
    let d = tempfile::tempdir().unwrap();
    let f = d.path().join("scaled.dump");
    std::fs::write(&f, t).unwrap();
    let p = &io::read_particles(&f, &ReadOptions::default()).unwrap()[0];
    assert_eq!(p.ids, ids(&[3, 2, 1]));
    let by_id = p.index_of();
    let q = |id: u64| p.positions[by_id[&FileId(id)]];
    assert!((q(3)[1] - 4.8e-4).abs() < 1e-12);
    assert!((q(2)[0] - 4.900788e-4).abs() < 1e-12);
    assert!((q(1)[0] - -7.884e-8).abs() < 1e-14); // −2e-3 + 0.49998029 × 4e-3
    assert_eq!(p.radii[by_id[&FileId(3)]], 2.25e-4);
}

#[test]
fn lammps_units_and_time_before_timestep() {
    let p = &read(
        "lammps_dump_custom_default_format.txt",
        &ReadOptions::default(),
    )[0];
    assert_eq!(p.timestep, Some(20));
    assert_eq!(p.time_s, Some(2e-6));
    assert!(close(p.positions[0][0], -7.88372e-08));
    assert!(close(p.positions[1][0], 0.000490079));
    // The file says `si`; a contradicting flag is an error, a matching one is fine.
    let o = ReadOptions {
        length_unit: Some(LengthUnit::Mm),
        ..ReadOptions::default()
    };
    let e = io::read_particles(&fx("lammps_dump_custom_default_format.txt"), &o)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("`si`") && e.contains("--length-unit is mm"),
        "{e}"
    );
    let o = ReadOptions {
        length_unit: Some(LengthUnit::M),
        ..ReadOptions::default()
    };
    assert_eq!(read("lammps_dump_custom_default_format.txt", &o).len(), 1);
}

#[test]
fn liggghts_trailing_spaces() {
    let p = &read("liggghts_dump_custom_example.txt", &ReadOptions::default())[0];
    assert_eq!(p.timestep, Some(10));
    assert!(close(p.positions[0][0], -1.95284e-08));
    assert!(close(p.velocities.as_ref().unwrap()[1][0], 0.0387388));
    assert_eq!(p.radii[2], 0.000225);
}

#[test]
fn lammps_dump_local_pairs_by_compute_columns() {
    let p = &read("lammps_dump_custom_example.txt", &ReadOptions::default())[0];
    let b = io::read_bonds(
        &fx("lammps_dump_local_example.txt"),
        &ReadOptions::default(),
        p,
    )
    .unwrap();
    assert_eq!(b.len(), 1);
    assert_eq!((b[0].a, b[0].b, b[0].intact), (FileId(1), FileId(2), true));
    // Timestep 0 has no bonds snapshot.
    let o = ReadOptions {
        timestep: TimestepSel::Step(0),
        ..ReadOptions::default()
    };
    let p0 = &read("lammps_dump_custom_example.txt", &o)[0];
    let e = io::read_bonds(
        &fx("lammps_dump_local_example.txt"),
        &ReadOptions::default(),
        p0,
    )
    .unwrap_err()
    .to_string();
    assert!(
        e.contains("no bonds snapshot at the particles' timestep 0 (the file has: 10, 20)"),
        "{e}"
    );
    // Explicit columns that are not there.
    let o = ReadOptions {
        bond_columns: Some(("batom1".into(), "batom2".into())),
        ..ReadOptions::default()
    };
    let e = io::read_bonds(&fx("lammps_dump_local_example.txt"), &o, p)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("lammps_dump_local_example.txt:19:")
            && e.contains("--bond-columns batom1,batom2"),
        "{e}"
    );
    // A dump local file passed as particles says what it is.
    let e = io::read_particles(
        &fx("lammps_dump_local_example.txt"),
        &ReadOptions::default(),
    )
    .unwrap_err()
    .to_string();
    assert!(e.contains("--bonds"), "{e}");
}

#[test]
fn simulator_style_bonds_with_broken_type() {
    let d = tempfile::tempdir().unwrap();
    let f = d.path().join("bonds.dump");
    std::fs::write(
        &f,
        "ITEM: TIMESTEP\n20\nITEM: NUMBER OF ENTRIES\n2\nITEM: BOX BOUNDS ff ff ff\n0 1\n0 1\n0 1\n\
         ITEM: ENTRIES batom1 batom2 btype\n1 2 1\n1 3 0\n",
    )
    .unwrap();
    let p = &read("lammps_dump_custom_example.txt", &ReadOptions::default())[0];
    let b = io::read_bonds(&f, &ReadOptions::default(), p).unwrap();
    assert_eq!(
        b.iter().map(|b| b.intact).collect::<Vec<_>>(),
        vec![true, false]
    );
}

#[test]
fn liggghts_vtk_5_1() {
    let p = &read("liggghts_dump_0.vtk", &ReadOptions::default())[0];
    assert_eq!(p.ids, ids(&[1, 2, 3]));
    assert_eq!(p.types.as_deref(), Some(&[1, 1, 2][..]));
    assert_eq!(p.positions[1], [0.00049, 0.0, 0.0]);
    assert_eq!(p.radii, vec![0.00025, 0.00025, 0.000225]);
    assert_eq!(p.velocities.as_ref().unwrap()[0], [0.0; 3]);
}

#[test]
fn yade_vtk_3_0() {
    let p = &read(
        "yade_vtkexporter-spheres-00000000.vtk",
        &ReadOptions::default(),
    )[0];
    assert_eq!(p.ids, ids(&[0, 1, 2]));
    assert!(close(p.positions[0][0], -2.08644e-07));
    assert_eq!(p.radii, vec![0.00025, 0.00025, 0.000225]);
    assert!(close(p.velocities.as_ref().unwrap()[0][0], -0.377175));
}

#[test]
fn yade_text_exports() {
    for f in [
        "yade_export_text.txt",
        "yade_export_textExt_xyzr.txt",
        "yade_export_textExt_matId.txt",
        "yade_export_textExt_attrs.txt",
    ] {
        let p = &read(f, &ReadOptions::default())[0];
        assert_eq!(p.ids, ids(&[0, 1, 2]), "{f}");
        assert!(close(p.positions[0][0], -2.08644e-07), "{f}");
        assert!(close(p.positions[1][0], 0.000490209), "{f}");
        assert_eq!(p.radii, vec![0.00025, 0.00025, 0.000225], "{f}");
    }
    let p = &read("yade_export_textExt_matId.txt", &ReadOptions::default())[0];
    assert_eq!(p.types.as_deref(), Some(&[0, 0, 0][..]));
    let p = &read("yade_export_textExt_attrs.txt", &ReadOptions::default())[0];
    assert!(close(p.velocities.as_ref().unwrap()[1][0], 0.377175));
}

#[test]
fn vtp_particles_and_bonds_by_position() {
    let p = &read("particles_example.vtp", &ReadOptions::default())[0];
    assert_eq!(p.ids, ids(&[0, 1, 2]));
    assert_eq!(p.radii, vec![0.00025, 0.00025, 0.000225]);
    assert!(close(p.velocities.as_ref().unwrap()[0][0], -0.377));
    let b = io::read_bonds(&fx("bonds_example.vtp"), &ReadOptions::default(), p).unwrap();
    let got: Vec<(u64, u64, bool)> = b.iter().map(|b| (b.a.0, b.b.0, b.intact)).collect();
    assert_eq!(got, vec![(0, 1, true), (0, 2, false)]);
}

#[test]
fn formats_are_detected() {
    for (f, want) in [
        ("lammps_dump_custom_example.txt", Format::LammpsDump),
        ("lammps_dump_local_example.txt", Format::LammpsLocal),
        ("liggghts_dump_0.vtk", Format::Vtk),
        ("yade_export_text.txt", Format::Yade),
        ("particles_example.vtp", Format::Vtp),
    ] {
        let t = std::fs::read_to_string(fx(f)).unwrap();
        assert_eq!(Format::detect(&fx(f), &t).unwrap(), want, "{f}");
    }
}

// ---- malformed variants ----

/// Writes `text` as `name` in a temp dir and returns the read error.
fn err_of(name: &str, text: &str, opts: &ReadOptions) -> String {
    let d = tempfile::tempdir().unwrap();
    let f = d.path().join(name);
    std::fs::write(&f, text).unwrap();
    let e = io::read_particles(&f, opts)
        .expect_err("should fail")
        .to_string();
    assert!(!e.contains('\n'), "one line: {e}");
    assert!(e.contains(name), "names the file: {e}");
    e
}

fn fixture_text(name: &str) -> String {
    std::fs::read_to_string(fx(name)).unwrap()
}

fn lines_upto(t: &str, n: usize) -> String {
    t.lines().take(n).map(|l| format!("{l}\n")).collect()
}

#[test]
fn lammps_malformed() {
    let t = fixture_text("lammps_dump_custom_example.txt");
    let o = ReadOptions::default();
    // Snapshots: lines 1–12 (timestep 0), 13–24 (10), 25–36 (20); `ITEM: ATOMS` on lines
    // 9, 21, 33. Truncated: the file ends after the first atom row of the last snapshot.
    let e = err_of("trunc.dump", &lines_upto(&t, 34), &o);
    assert!(e.contains("trunc.dump:34: truncated snapshot at timestep 20: NUMBER OF ATOMS is 3 but the file ends after 1 atom rows"), "{e}");
    // Truncated inside the header items.
    let e = err_of("trunc2.dump", &lines_upto(&t, 27), &o);
    assert!(e.contains("trunc2.dump:27: truncated: the file ends where the value of `ITEM: NUMBER OF ATOMS` should be"), "{e}");
    // Wrong atom count, too many declared (the second snapshot says 4).
    let bad = t.replacen(
        "ITEM: TIMESTEP\n10\nITEM: NUMBER OF ATOMS\n3\n",
        "ITEM: TIMESTEP\n10\nITEM: NUMBER OF ATOMS\n4\n",
        1,
    );
    let e = err_of("count4.dump", &bad, &o);
    assert!(e.contains("count4.dump:25: wrong atom count in snapshot at timestep 10: NUMBER OF ATOMS is 4 but only 3 rows follow"), "{e}");
    // Too few declared.
    let bad = t.replacen(
        "ITEM: TIMESTEP\n10\nITEM: NUMBER OF ATOMS\n3\n",
        "ITEM: TIMESTEP\n10\nITEM: NUMBER OF ATOMS\n2\n",
        1,
    );
    let e = err_of("count2.dump", &bad, &o);
    assert!(e.contains("count2.dump:24: wrong atom count in snapshot at timestep 10: NUMBER OF ATOMS is 2 but more rows follow"), "{e}");
    // Missing radius column (header and values).
    let bad: String = t
        .lines()
        .map(|l| {
            let w: Vec<&str> = l.split(' ').collect();
            if l.starts_with("ITEM: ATOMS") {
                format!("{}\n", l.replace(" radius", ""))
            } else if w.len() == 15 {
                let mut w = w;
                w.remove(5);
                format!("{}\n", w.join(" "))
            } else {
                format!("{l}\n")
            }
        })
        .collect();
    let e = err_of("norad.dump", &bad, &o);
    assert!(
        e.contains(
            "norad.dump:33: no `radius` or `diameter` column in `ITEM: ATOMS id type x y z vx"
        ),
        "{e}"
    );
    // NaN and text in a number field (line 32: atom 1 of the last snapshot).
    let bad = t.replacen("1 1 -7.883722e-08", "1 1 nan", 1);
    let e = err_of("nan.dump", &bad, &o);
    assert!(
        e.contains("nan.dump:34: column `x`: `nan` is not a finite number"),
        "{e}"
    );
    let bad = t.replacen("3 2 0.000000e+00 4.800000e-04 0.000000e+00 2.250000e-04 0.000000e+00 0.000000e+00 0.000000e+00 0.000000e+00 0.000000e+00 0.000000e+00 0.000000e+00 0.000000e+00 0.000000e+00\nITEM: TIMESTEP\n10", "3 2 0.000000e+00 4.800000e-04 0.000000e+00 abc 0.000000e+00 0.000000e+00 0.000000e+00 0.000000e+00 0.000000e+00 0.000000e+00 0.000000e+00 0.000000e+00 0.000000e+00\nITEM: TIMESTEP\n10", 1);
    let o0 = ReadOptions {
        timestep: TimestepSel::Step(0),
        ..ReadOptions::default()
    };
    let e = err_of("text.dump", &bad, &o0);
    assert!(
        e.contains("text.dump:12: column `radius`: `abc` is not a number"),
        "{e}"
    );
    // A row with a missing value.
    let bad = t.replacen("2 1 4.900788e-04 0.000000e+00", "2 1 4.900788e-04", 1);
    let e = err_of("short.dump", &bad, &o);
    assert!(
        e.contains("short.dump:35: 14 values, but `ITEM: ATOMS` names 15 columns"),
        "{e}"
    );
    // Duplicate id.
    let bad = t.replacen("2 1 4.900788e-04", "1 1 4.900788e-04", 1);
    let e = err_of("dup.dump", &bad, &o);
    assert!(
        e.contains("dup.dump:35: atom id 1 appears twice in the snapshot"),
        "{e}"
    );
}

#[test]
fn yade_malformed() {
    let t = fixture_text("yade_export_textExt_attrs.txt");
    let o = ReadOptions::default();
    let e = err_of(
        "y.txt",
        &t.replacen(
            "0.000490209\t0\t0\t0.00025",
            "0.000490209\t0\tnan\t0.00025",
            1,
        ),
        &o,
    );
    assert!(
        e.contains("y.txt:4: column `z`: `nan` is not a finite number"),
        "{e}"
    );
    let e = err_of(
        "y.txt",
        &t.replacen("0\t0.00048\t0\t0.000225", "0\t0.00048\t0", 1),
        &o,
    );
    assert!(e.contains("y.txt:5: 10 values, expected 11"), "{e}");
    let e = err_of("y.txt", "#format x_y_z\n1\t2\t3\n", &o);
    assert!(
        e.contains("y.txt:1: unsupported Yade format `x_y_z`"),
        "{e}"
    );
    // Truncated last line (a half-written file).
    let e = err_of("y.txt", &t[..t.len() - 8], &o);
    assert!(e.contains("y.txt:5:"), "{e}");
}

#[test]
fn vtk_malformed() {
    let t = fixture_text("liggghts_dump_0.vtk");
    let o = ReadOptions::default();
    // Truncated inside the radius field.
    let cut = t.find("0.00025 0.00025 0.000225").unwrap() + 8;
    let e = err_of("t.vtk", &t[..cut], &o);
    assert!(
        e.contains("t.vtk:") && e.contains("truncated: FIELD array `radius` needs 3 values"),
        "{e}"
    );
    // Point count wrong (4 declared, 3 given).
    let e = err_of("n.vtk", &t.replace("POINTS 3 float", "POINTS 4 float"), &o);
    assert!(
        e.contains("n.vtk:8: POINTS: expected 12 values, found `VERTICES` after fewer"),
        "{e}"
    );
    // No radius array.
    let e = err_of(
        "r.vtk",
        &t.replace("radius 1 3 double", "rad 1 3 double"),
        &o,
    );
    assert!(
        e.contains(
            "r.vtk:4: no `radius` or `diameter` point array (the file has: id, type, v, f, rad)"
        ),
        "{e}"
    );
    // NaN in a position.
    let e = err_of(
        "nan.vtk",
        &t.replace("0 0 0 0.00049 0 0", "0 0 0 nan 0 0"),
        &o,
    );
    assert!(
        e.contains("nan.vtk:6: column `POINTS`: `nan` is not a finite number"),
        "{e}"
    );
    let y = fixture_text("yade_vtkexporter-spheres-00000000.vtk");
    let e = err_of("y.vtk", &y.replace("0.000225\n", "zz\n"), &o);
    assert!(
        e.contains("y.vtk:16: column `radius`: `zz` is not a number"),
        "{e}"
    );
}

#[test]
fn vtp_malformed() {
    let t = fixture_text("particles_example.vtp");
    let o = ReadOptions::default();
    let e = err_of(
        "a.vtp",
        &t.replace("0.00025 0.00025 0.000225", "0.00025 0.00025"),
        &o,
    );
    assert!(
        e.contains("a.vtp:7: array `radius` has 2 values, expected 3"),
        "{e}"
    );
    let e = err_of("b.vtp", &t.replace("Name=\"radius\"", "Name=\"size\""), &o);
    assert!(e.contains("b.vtp:1: no `radius` or `diameter` point array (the file has: id, size, velocity, force)"), "{e}");
    let e = err_of(
        "c.vtp",
        &t.replace("0.000490209 0 0", "0.000490209 NaN 0"),
        &o,
    );
    assert!(
        e.contains("c.vtp:12: column `Points`: `NaN` is not a finite number"),
        "{e}"
    );
    let e = err_of("d.vtp", &t[..t.len() / 2], &o);
    assert!(e.contains("d.vtp:") && e.contains("bad XML"), "{e}");
    let e = err_of(
        "e.vtp",
        &t.replace(
            "format=\"ascii\">-2.08644e-07",
            "format=\"binary\">-2.08644e-07",
        ),
        &o,
    );
    assert!(e.contains("only ASCII VTP"), "{e}");
}

// ---- EDEM (written from the format's description: no real EDEM file was available) ----

const EDEM: &str = "EDEM Export\n\nTime [s],ID,Position X [mm],Position Y [mm],Position Z [mm],Radius [mm],Velocity X [m/s],Velocity Y [m/s],Velocity Z [m/s],Type\n\
0.001,1,0,0,0,0.25,0,0,0,Leaf\n0.001,2,0.49,0,0,0.25,0,0,0,Leaf\n0.001,3,0,0.48,0,0.225,0,0,0,Stem\n\
0.002,1,-0.0001,0,0,0.25,-0.1,0,0,Leaf\n0.002,2,0.4901,0,0,0.25,0.1,0,0,Leaf\n0.002,3,0,0.48,0,0.225,0,0,0,Stem\n";

#[test]
fn edem_units_times_and_columns() {
    let d = tempfile::tempdir().unwrap();
    let f = d.path().join("edem.csv");
    std::fs::write(&f, EDEM).unwrap();
    let s = io::read_particles(&f, &ReadOptions::default()).unwrap();
    let p = &s[0];
    assert_eq!((p.timestep, p.time_s), (Some(1), Some(0.002)));
    assert!(close(p.positions[0][0], -1e-7));
    assert!(close(p.radii[2], 2.25e-4));
    assert_eq!(p.types.as_deref(), Some(&[1, 1, 2][..]));
    let o = ReadOptions {
        timestep: TimestepSel::Step(0),
        ..ReadOptions::default()
    };
    assert_eq!(io::read_particles(&f, &o).unwrap()[0].positions[0][0], 0.0);
    // One file per time step, renamed headers, no units → --length-unit.
    let g = d.path().join("step.csv");
    std::fs::write(
        &g,
        "Particle Index;X;Y;Z;Size\n1;0;0;0;0.5\n2;0.49;0;0;0.5\n",
    )
    .unwrap();
    let o = ReadOptions {
        columns: "id=Particle Index,diameter=Size".parse().unwrap(),
        length_unit: Some(LengthUnit::Mm),
        ..ReadOptions::default()
    };
    let p = &io::read_particles(&g, &o).unwrap()[0];
    assert_eq!(p.timestep, None);
    assert!(close(p.radii[0], 2.5e-4));
    assert!(close(p.positions[1][0], 4.9e-4));
    // Without --length-unit the radii (0.25 m) are implausible.
    let o2 = ReadOptions {
        columns: o.columns.clone(),
        ..ReadOptions::default()
    };
    let e = io::read_particles(&g, &o2).unwrap_err().to_string();
    assert!(e.contains("median particle radius 2.500e-1 m (lengths read as metres (the default)) is implausible"), "{e}");
}

#[test]
fn edem_malformed() {
    let o = ReadOptions::default();
    let e = err_of("e.csv", &EDEM.replace("0.002,2,0.4901", "0.002,2,NaN"), &o);
    assert!(
        e.contains("e.csv:8: column `Position X [mm]`: `NaN` is not a finite number"),
        "{e}"
    );
    let e = err_of("e.csv", &EDEM.replace(",Radius [mm]", ",Mass [kg]"), &o);
    assert!(
        e.contains("e.csv:3: no `Radius` or `Diameter` column"),
        "{e}"
    );
    let e = err_of("e.csv", &EDEM.replace("Radius [mm]", "Radius [ft]"), &o);
    assert!(
        e.contains("e.csv:3: column `Radius [ft]`: unknown unit `ft`"),
        "{e}"
    );
    let e = err_of("e.csv", &EDEM[..EDEM.len() - 12], &o);
    assert!(e.contains("e.csv:9: 6 cells, the header has 10"), "{e}");
}

#[test]
fn length_unit_flag_and_plausibility() {
    // Yade text in millimetres: implausible as metres, fine with --length-unit mm.
    let t = "#format x_y_z_r\n0\t0\t0\t0.25\n0.49\t0\t0\t0.25\n";
    let e = err_of("mm.txt", t, &ReadOptions::default());
    assert!(
        e.contains("implausible") && e.contains("--length-unit"),
        "{e}"
    );
    let d = tempfile::tempdir().unwrap();
    let f = d.path().join("mm.txt");
    std::fs::write(&f, t).unwrap();
    let o = ReadOptions {
        length_unit: Some(LengthUnit::Mm),
        ..ReadOptions::default()
    };
    let p = &io::read_particles(&f, &o).unwrap()[0];
    assert!(close(p.radii[0], 2.5e-4) && close(p.positions[1][0], 4.9e-4));
    // A LAMMPS file in `micro` units (µm) is converted from the file's own statement.
    let m = "ITEM: UNITS\nmicro\nITEM: TIMESTEP\n0\nITEM: NUMBER OF ATOMS\n1\nITEM: BOX BOUNDS ff ff ff\n0 1000\n0 1000\n0 1000\nITEM: ATOMS id x y z diameter\n1 10 20 30 500\n";
    let g = d.path().join("micro.dump");
    std::fs::write(&g, m).unwrap();
    let p = &io::read_particles(&g, &ReadOptions::default()).unwrap()[0];
    assert!(close(p.radii[0], 2.5e-4) && close(p.positions[0][2], 3e-5));
    let _ = Path::new("");
}
