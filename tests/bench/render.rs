//! Benchmark: render and score one 4,500-particle cut face at 5 µm/px at four azimuths, side by
//! side with scoring one 1600×1200 synthetic photo (`cutface::synth`, default parameters) per
//! azimuth — the target is "no slower". Both sides run their four items on the rayon
//! pool, as `cutface render` and `cutface score` do. Medians over `CUTFACE_BENCH_REPS`
//! repetitions (default 7), measured alternately in the same run.
//!
//! Run: `cargo bench --bench render` (`CUTFACE_BENCH_PHASES=1` also prints the stages of one
//! rendered face).
//!
//! Then (issue 12) the peak memory of `cutface render --timestep all --images DIR` on a
//! generated LAMMPS dump of 1 and of `CUTFACE_BENCH_RENDER_FRAMES` snapshots (default 60; 0
//! skips it) of 7 880 particles each, under `/usr/bin/time` (peak RSS): one snapshot at a
//! time, the peak must not grow with the number of snapshots. About 40 s.

#[path = "common.rs"]
mod common;

#[path = "../render/stalk.rs"]
mod stalk;

use cutface::render::batch::{self, BatchParams};
use cutface::render::{End, Look};
use cutface::section::{self, Params};
use cutface::synth::{generate, SynthParams};
use rayon::prelude::*;
use std::time::Instant;

/// A `dump custom` file of `frames` snapshots: a 4 mm-radius cylinder of 0.25 mm particles
/// on a square lattice, 40 layers (7 880 particles), shifted a little from frame to frame.
fn write_dump(path: &std::path::Path, frames: usize) {
    use std::io::Write;
    let r = 2.5e-4;
    let mut pts = Vec::new();
    for iz in 0..40 {
        for ix in -16i32..=16 {
            for iy in -16i32..=16 {
                let (x, y) = (ix as f64 * 2.0 * r, iy as f64 * 2.0 * r);
                if x * x + y * y <= 4e-3 * 4e-3 {
                    pts.push([x, y, iz as f64 * 2.0 * r]);
                }
            }
        }
    }
    let mut f = std::io::BufWriter::new(std::fs::File::create(path).unwrap());
    for t in 0..frames {
        write!(
            f,
            "ITEM: TIMESTEP\n{}\nITEM: NUMBER OF ATOMS\n{}\nITEM: BOX BOUNDS ff ff ff\n\
             -0.01 0.01\n-0.01 0.01\n-0.001 0.05\nITEM: ATOMS id type x y z radius vx vy vz\n",
            t * 100,
            pts.len()
        )
        .unwrap();
        for (i, p) in pts.iter().enumerate() {
            writeln!(
                f,
                "{} 1 {:.6e} {:.6e} {:.6e} {r:.6e} 0 0 {:.3e}",
                i + 1,
                p[0] + 1e-6 * t as f64,
                p[1],
                p[2],
                1e-3 * t as f64
            )
            .unwrap();
        }
    }
}

/// Peak RSS (MB) of `cutface render FILE --timestep all --images DIR`.
fn render_peak_mb(dump: &std::path::Path) -> f64 {
    let dir = dump.parent().unwrap();
    let tfile = dir.join("time.txt");
    let imgs = dir.join(format!(
        "img_{}",
        dump.file_stem().unwrap().to_string_lossy()
    ));
    let out = dir.join(format!(
        "{}.csv",
        dump.file_stem().unwrap().to_string_lossy()
    ));
    let (o, mb) = common::cutface_peak_mb(
        &[
            "render".as_ref(),
            dump.as_os_str(),
            "--timestep".as_ref(),
            "all".as_ref(),
            "--force".as_ref(),
            "--images".as_ref(),
            imgs.as_os_str(),
            "--out".as_ref(),
            out.as_os_str(),
        ],
        &tfile,
    );
    assert!(
        o.status.code() != Some(101),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    mb
}

fn ms(f: &mut dyn FnMut()) -> f64 {
    let t = Instant::now();
    f();
    t.elapsed().as_secs_f64() * 1e3
}

fn main() {
    let reps: usize = std::env::var("CUTFACE_BENCH_REPS")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(7)
        .max(1);
    let azimuths = vec![0.0, 90.0, 180.0, 270.0];
    // A flat cut through a packed stalk of 0.1 mm particles (3 mm diameter): its lowest 4,500.
    let mut s = stalk::packed_cylinder(1.5e-3, 6e-3, 0.1e-3, 0.1, 0.05, 11);
    s.sort_by(|a, b| a.c[2].total_cmp(&b.c[2]));
    s.truncate(4500);
    let p = stalk::particles(&s);
    let path = std::path::Path::new("bench.dump");
    let params = |look| BatchParams {
        azimuths_deg: azimuths.clone(),
        ends: vec![End::Min],
        look,
        ..BatchParams::default()
    };
    let (pm, pp) = (params(Look::Microscope), params(Look::Plain));
    let photos: Vec<image::DynamicImage> = (0..azimuths.len())
        .map(|k| {
            image::DynamicImage::ImageRgb8(generate::generate(&SynthParams::default(), 1, k).image)
        })
        .collect();
    if std::env::var("CUTFACE_BENCH_PHASES").is_ok() {
        phases(&p, &photos[0]);
    }
    // The same photos as PNG and JPEG files, scored from disk as `cutface score` does (decode
    // included): the other reading of "scoring one photo".
    let dir = tempfile::tempdir().expect("temp dir");
    let files = |ext: &str| -> Vec<std::path::PathBuf> {
        photos
            .iter()
            .enumerate()
            .map(|(k, img)| {
                let f = dir.path().join(format!("photo{k}.{ext}"));
                img.save(&f).expect("write photo");
                f
            })
            .collect()
    };
    let (pngs, jpgs) = (files("png"), files("jpg"));
    let score_files = |fs: &[std::path::PathBuf]| {
        fs.par_iter().for_each(|f| {
            let l = section::load(f, u64::MAX).expect("photo loads");
            section::score(&l.image, &Params::default(), Some(5.0)).expect("photo scores");
        });
    };
    let (mut tm, mut tp, mut tf) = (Vec::new(), Vec::new(), Vec::new());
    let (mut tpng, mut tjpg) = (Vec::new(), Vec::new());
    let mut dims = (0, 0);
    for _ in 0..reps {
        tm.push(ms(&mut || {
            let r = batch::run_snapshots(path, std::slice::from_ref(&p), &pm);
            assert!(r.iter().all(|f| f.score.is_ok()), "rendered faces score");
            dims = r[0].image.as_ref().unwrap().dimensions();
        }));
        tp.push(ms(&mut || {
            let r = batch::run_snapshots(path, std::slice::from_ref(&p), &pp);
            assert!(r.iter().all(|f| f.score.is_ok()));
        }));
        tf.push(ms(&mut || {
            photos.par_iter().for_each(|img| {
                section::score(img, &Params::default(), Some(5.0)).expect("photo scores");
            });
        }));
        tpng.push(ms(&mut || score_files(&pngs)));
        tjpg.push(ms(&mut || score_files(&jpgs)));
    }
    let (d_png, d_jpg) = (common::median(tpng), common::median(tjpg));
    let (a, b, c) = (common::median(tm), common::median(tp), common::median(tf));
    println!(
        "render bench: {} particles, 4 azimuths at 5 µm/px (rendered {}×{} px) vs 4 photos 1600×1200; {} threads, {reps} reps, medians",
        p.len(),
        dims.0,
        dims.1,
        rayon::current_num_threads()
    );
    println!("  render + score, microscope look: {a:8.1} ms");
    println!("  render + score, plain look:      {b:8.1} ms");
    println!("  score 4 synthetic photos:        {c:8.1} ms");
    println!("  load + score 4 PNG photos:       {d_png:8.1} ms");
    println!("  load + score 4 JPEG photos:      {d_jpg:8.1} ms");
    println!(
        "  ratio render/photo (decoded photos in memory): microscope {:.2}, plain {:.2}",
        a / c,
        b / c
    );
    println!(
        "  ratio render/photo (photos loaded from PNG / JPEG files, as `cutface score`): microscope {:.2} / {:.2}, plain {:.2} / {:.2}",
        a / d_png,
        a / d_jpg,
        b / d_png,
        b / d_jpg
    );

    let frames: usize = common::env_or("CUTFACE_BENCH_RENDER_FRAMES", 60);
    if frames > 0 && std::path::Path::new("/usr/bin/time").exists() {
        let dir = tempfile::tempdir().unwrap();
        let (one, many) = (dir.path().join("one.dump"), dir.path().join("many.dump"));
        write_dump(&one, 1);
        write_dump(&many, frames);
        let mb = |p: &std::path::Path| std::fs::metadata(p).unwrap().len() as f64 / 1e6;
        let (a, b) = (render_peak_mb(&one), render_peak_mb(&many));
        println!("render --timestep all, peak RSS (one snapshot in memory at a time):");
        println!("  1 snapshot ({:.1} MB file):        {a:8.0} MB", mb(&one));
        println!(
            "  {frames} snapshots ({:.1} MB file):      {b:8.0} MB",
            mb(&many)
        );
    }
}

/// The stages of one face, single-threaded (medians of 9).
fn phases(p: &cutface::render::ParticleSnapshot, photo: &image::DynamicImage) {
    use cutface::render::{self, Axis, FragmentParams, ViewParams};
    use cutface::synth::appearance::Plate;
    let med = |f: &mut dyn FnMut()| common::median((0..9).map(|_| ms(f)).collect());
    let fp = FragmentParams::default();
    let piece = render::pieces(p, Some(Axis::Z), &[End::Min], &fp)
        .remove(0)
        .unwrap();
    let v = render::render_piece(p, &piece, &ViewParams::default()).unwrap();
    let img = image::DynamicImage::ImageRgb8(render::picture(
        &v.coverage,
        Look::Microscope,
        Plate::Dark,
        0,
    ));
    if let Ok(stage) = std::env::var("CUTFACE_BENCH_LOOP") {
        // For profiling one stage: `CUTFACE_BENCH_LOOP=view|appearance perf record ...`.
        for _ in 0..200 {
            match stage.as_str() {
                "view" => drop(render::render_piece(p, &piece, &ViewParams::default()).unwrap()),
                _ => drop(render::picture(
                    &v.coverage,
                    Look::Microscope,
                    Plate::Dark,
                    0,
                )),
            }
        }
    }
    println!("phases (ms, one face):");
    println!(
        "  fragment {:.1}",
        med(&mut || drop(render::pieces(p, Some(Axis::Z), &[End::Min], &fp)))
    );
    println!(
        "  view + coverage {:.1}",
        med(&mut || drop(render::render_piece(p, &piece, &ViewParams::default()).unwrap()))
    );
    println!(
        "  appearance {:.1}",
        med(&mut || drop(render::picture(
            &v.coverage,
            Look::Microscope,
            Plate::Dark,
            0
        )))
    );
    println!(
        "  score rendered {:.1}",
        med(&mut || drop(section::score(&img, &Params::default(), Some(5.0)).unwrap()))
    );
    println!(
        "  score photo {:.1}",
        med(&mut || drop(section::score(photo, &Params::default(), Some(5.0)).unwrap()))
    );
}
