//! Scoring throughput and peak memory of `cutface score --crop auto`, side by side in one run
//! with an OpenCV/numpy implementation of the same pipeline (`tests/bench/score_opencv.py`, the
//! peer) on the same files (issue 2, item 7).
//!
//! ```text
//! cargo bench --bench score
//! ```
//!
//! `cargo bench` builds the release binary `target/release/cutface` (the bench profile inherits
//! `release`); the bench runs that binary as a user would, `cutface score DIR --quiet --out F
//! --threads T`, under `/usr/bin/time` for the peak RSS, and the peer as `python3
//! tests/bench/score_opencv.py DIR --out F`. What it does:
//!
//! 1. generates `N` (default 60) 1600×1200 sections with `cutface synth` into a temp folder: half
//!    PNG, half JPEG (quality 90), each half split between Ra_c 6.03 px and 2.78 px (the study's
//!    two tools), dark and light plates alternating;
//! 2. links every image 10 times into a second folder (600 images) for the memory check;
//! 3. one untimed warm-up run of each program, then `REPEATS` (default 5) rounds of cutface at
//!    `--threads 2`, cutface at `--threads 1` and the peer, the order reversed every other round
//!    (the machine is shared and noisy), and reports medians: images per second, CPU time per
//!    image, the ratio cutface / OpenCV (median of the per-round ratios);
//! 4. compares Ra_c of the two per image (largest relative difference; target ≤ 2 %) and with the
//!    generator's ground truth;
//! 5. peak RSS of cutface for N and 10·N images at 2 and 1 threads (target: independent of the
//!    number of images);
//! 6. a per-stage time breakdown of cutface in-process (the library's stage functions, one
//!    thread) next to the peer's own per-stage timing.
//!
//! Options (environment variables): `CUTFACE_BENCH_N` (60), `CUTFACE_BENCH_REPEATS` (5),
//! `CUTFACE_BENCH_COPIES` (10; 0 skips the large folder), `CUTFACE_BENCH_PYTHON` (`python3`),
//! `CUTFACE_BENCH_STAGES` (1; 0 skips the in-process breakdown), `CUTFACE_BENCH_KEEP` (a folder:
//! keep the images and outputs there instead of a temp folder).
//!
//! Without python3, cv2 or numpy the bench says so and reports cutface's own figures.

use cutface::section::plane::{Pixels, Plane, Rgb};
use cutface::section::{
    self, blur, colour, crop, defects, morph, scanline, segment, CropBox, Level, Params,
};
use cutface::table::Table;
use std::collections::BTreeMap;
use std::ffi::OsString;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Instant;

const BIN: &str = env!("CARGO_BIN_EXE_cutface");
const PEER: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/bench/score_opencv.py");
const TIME: &str = "/usr/bin/time";

/// The four generated groups: (folder, format, Ra_c px, seed).
const GROUPS: [(&str, &str, f64, u64); 4] = [
    ("png_ra6.03", "png", 6.03, 101),
    ("png_ra2.78", "png", 2.78, 102),
    ("jpg_ra6.03", "jpg", 6.03, 103),
    ("jpg_ra2.78", "jpg", 2.78, 104),
];

fn env_usize(name: &str, default: usize) -> usize {
    match std::env::var(name) {
        Ok(v) => v.trim().parse().unwrap_or_else(|_| {
            eprintln!("bench: {name}=`{v}` is not a whole number; using {default}");
            default
        }),
        Err(_) => default,
    }
}

/// One measured process run.
#[derive(Debug, Clone, Default)]
struct Run {
    /// Wall time of the process, s (measured here).
    wall_s: f64,
    /// User + system CPU time, s (from /usr/bin/time).
    cpu_s: Option<f64>,
    /// Peak resident set size, KiB (from /usr/bin/time).
    max_rss_kb: Option<u64>,
    /// The peer's own timing of its loop over the files, s.
    loop_s: Option<f64>,
    /// The peer's CPU time inside the loop, s.
    loop_cpu_s: Option<f64>,
    /// The peer's per-stage times: (stage, wall s, CPU s).
    stages: Vec<(String, f64, f64)>,
    /// The peer's decode CPU time by file extension: (extension, s, images).
    load_by_ext: Vec<(String, f64, f64)>,
    /// The peer's OpenCV / numpy versions and thread count.
    peer_info: Option<String>,
}

/// Runs `program args`, under /usr/bin/time when it exists. Err: a one-line reason.
fn run(program: &str, args: &[OsString], work: &Path) -> Result<(Run, String), String> {
    let have_time = Path::new(TIME).exists();
    let tfile = work.join("time.txt");
    let mut cmd = if have_time {
        let mut c = Command::new(TIME);
        c.arg("-f").arg("%e %U %S %M").arg("-o").arg(&tfile);
        c.arg(program);
        c
    } else {
        Command::new(program)
    };
    cmd.args(args);
    let t0 = Instant::now();
    let out = cmd
        .output()
        .map_err(|e| format!("cannot run {program}: {e}"))?;
    let wall_s = t0.elapsed().as_secs_f64();
    let stdout = String::from_utf8_lossy(&out.stdout).into_owned();
    if !out.status.success() {
        let err = String::from_utf8_lossy(&out.stderr);
        let line = err.lines().find(|l| !l.trim().is_empty()).unwrap_or("");
        return Err(format!("{program} exited with {}: {line}", out.status));
    }
    let mut r = Run {
        wall_s,
        ..Default::default()
    };
    if have_time {
        if let Ok(t) = std::fs::read_to_string(&tfile) {
            // The last line holds the figures (a first line may report a non-zero status).
            let v: Vec<f64> = t
                .lines()
                .last()
                .unwrap_or("")
                .split_whitespace()
                .filter_map(|s| s.parse().ok())
                .collect();
            if v.len() == 4 {
                r.cpu_s = Some(v[1] + v[2]);
                r.max_rss_kb = Some(v[3] as u64);
            }
        }
    }
    if let Some(line) = stdout.lines().find_map(|l| l.strip_prefix("PEER_JSON ")) {
        if let Ok(j) = serde_json::from_str::<serde_json::Value>(line) {
            r.loop_s = j["wall_s"].as_f64();
            r.loop_cpu_s = j["cpu_s"].as_f64();
            if let Some(order) = j["stage_order"].as_array() {
                let get = |key: &str, k: &str| j[key][k].as_f64().unwrap_or(f64::NAN);
                r.stages = order
                    .iter()
                    .filter_map(|k| k.as_str())
                    .map(|k| (k.to_string(), get("stages_s", k), get("stages_cpu_s", k)))
                    .collect();
            }
            if let Some(m) = j["load_cpu_by_ext"].as_object() {
                r.load_by_ext = m
                    .iter()
                    .map(|(k, v)| {
                        let f = |i: usize| v[i].as_f64().unwrap_or(f64::NAN);
                        (k.clone(), f(0), f(1))
                    })
                    .collect();
            }
            r.peer_info = Some(format!(
                "OpenCV {}, numpy {}, cv2.getNumThreads() = {}",
                j["cv2"].as_str().unwrap_or("?"),
                j["numpy"].as_str().unwrap_or("?"),
                j["cv2_threads"]
            ));
        }
    }
    Ok((r, stdout))
}

fn os(v: &[&str]) -> Vec<OsString> {
    v.iter().map(OsString::from).collect()
}

fn cutface_args(dir: &Path, out: &Path, threads: usize) -> Vec<OsString> {
    let mut a = os(&["score"]);
    a.push(dir.into());
    a.extend(os(&["--crop", "auto", "--quiet", "--out"]));
    a.push(out.into());
    // Every round rewrites the same table (the overwrite guard wants --force).
    a.extend(os(&["--threads", &threads.to_string(), "--force"]));
    a
}

fn peer_args(dir: &Path, out: &Path) -> Vec<OsString> {
    let mut a = vec![OsString::from(PEER), dir.into(), "--out".into()];
    a.push(out.into());
    a.push("--json-line".into());
    a
}

fn median(v: &[f64]) -> f64 {
    let mut s: Vec<f64> = v.iter().copied().filter(|x| x.is_finite()).collect();
    if s.is_empty() {
        return f64::NAN;
    }
    s.sort_by(f64::total_cmp);
    let n = s.len();
    if n % 2 == 1 {
        s[n / 2]
    } else {
        0.5 * (s[n / 2 - 1] + s[n / 2])
    }
}

fn mib(kb: Option<u64>) -> String {
    kb.map(|k| format!("{:.1} MiB", k as f64 / 1024.0))
        .unwrap_or_else(|| "n/a".into())
}

/// Ra_c per path from a scores CSV (`path`, `ra_c_px`, `status`), failed rows as None.
fn ra_by_path(path: &Path) -> BTreeMap<String, Option<f64>> {
    let t = Table::read_csv(path).unwrap_or_else(|e| panic!("bench: {e}"));
    let ra = t
        .f64_column("ra_c_px")
        .unwrap_or_else(|e| panic!("bench: {e}"));
    (0..t.rows.len())
        .map(|i| {
            let ok = t.get(i, "status").unwrap_or("ok") == "ok";
            (
                t.get(i, "path").unwrap_or("").to_string(),
                if ok { ra[i] } else { None },
            )
        })
        .collect()
}

/// Crop box and threshold level per path (`crop_x0..crop_y1`, `threshold_level`), as text.
fn steps_by_path(path: &Path) -> BTreeMap<String, String> {
    let t = Table::read_csv(path).unwrap_or_else(|e| panic!("bench: {e}"));
    let cols = [
        "crop_x0",
        "crop_y0",
        "crop_x1",
        "crop_y1",
        "threshold_level",
    ];
    (0..t.rows.len())
        .map(|i| {
            let v: Vec<&str> = cols.iter().map(|c| t.get(i, c).unwrap_or("")).collect();
            (t.get(i, "path").unwrap_or("").to_string(), v.join(","))
        })
        .collect()
}

/// The generator's true Ra_c per image path.
fn truth(data: &Path) -> BTreeMap<String, f64> {
    let mut out = BTreeMap::new();
    for (g, ..) in GROUPS {
        let m = data.join(g).join("manifest.csv");
        let Ok(t) = Table::read_csv(&m) else { continue };
        let v = t.f64_column("true_ra_c_px").expect("true_ra_c_px");
        for (i, tv) in v.iter().enumerate() {
            let p = data.join(g).join(t.get(i, "path").unwrap_or(""));
            out.insert(p.display().to_string(), tv.unwrap_or(f64::NAN));
        }
    }
    out
}

fn generate(data: &Path, n: usize) {
    let t0 = Instant::now();
    for (k, (g, fmt, ra, seed)) in GROUPS.iter().enumerate() {
        let count = n / 4 + usize::from(k < n % 4);
        if count == 0 {
            continue;
        }
        let out = Command::new(BIN)
            .arg("synth")
            .arg("--out")
            .arg(data.join(g))
            .args(["--n", &count.to_string(), "--ra-px", &ra.to_string()])
            .args([
                "--format",
                fmt,
                "--plate",
                "mixed",
                "--seed",
                &seed.to_string(),
            ])
            .args(["--width", "1600", "--height", "1200"])
            .args(["--prefix", &format!("{}_", &g[..3])])
            .output()
            .expect("run cutface synth");
        assert!(
            out.status.success(),
            "cutface synth failed: {}",
            String::from_utf8_lossy(&out.stderr)
        );
    }
    println!(
        "generated {n} sections (1600×1200; half PNG, half JPEG q90; Ra_c 6.03 and 2.78 px; \
         dark and light plates) in {:.1} s",
        t0.elapsed().as_secs_f64()
    );
}

/// Links every image of `data` `copies` times into `big` (copy{k}/group/file); hard links, or
/// copies where the file system has none.
fn replicate(data: &Path, big: &Path, copies: usize) -> usize {
    let mut n = 0;
    for k in 0..copies {
        for (g, ..) in GROUPS {
            let src = data.join(g);
            let Ok(rd) = std::fs::read_dir(&src) else {
                continue;
            };
            let dst = big.join(format!("copy{k:02}")).join(g);
            std::fs::create_dir_all(&dst).expect("create big folder");
            for e in rd.flatten() {
                let p = e.path();
                if section::load::is_image_path(&p) {
                    let q = dst.join(e.file_name());
                    if std::fs::hard_link(&p, &q).is_err() {
                        std::fs::copy(&p, &q).expect("copy image");
                    }
                    n += 1;
                }
            }
        }
    }
    n
}

fn image_files(dir: &Path, out: &mut Vec<PathBuf>) {
    let mut rd: Vec<_> = std::fs::read_dir(dir)
        .map(|r| r.flatten().collect())
        .unwrap_or_default();
    rd.sort_by_key(|e| e.file_name());
    for e in rd {
        let p = e.path();
        if p.is_dir() {
            image_files(&p, out);
        } else if section::load::is_image_path(&p) {
            out.push(p);
        }
    }
}

const CF_STAGES: [&str; 12] = [
    "load",
    "coarse",
    "flat-field",
    "blur",
    "colour",
    "segment",
    "band levels",
    "morph",
    "scanline",
    "hysteresis",
    "roughness",
    "qc",
];

/// CPU time of the calling thread, s (the machine is shared: wall time per stage would count the
/// time other processes hold the core).
fn thread_cpu_s() -> f64 {
    let mut ts = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: `ts` is a valid, writable timespec; the clock id is a constant Linux supports.
    let rc = unsafe { libc::clock_gettime(libc::CLOCK_THREAD_CPUTIME_ID, &mut ts) };
    if rc != 0 {
        return f64::NAN;
    }
    ts.tv_sec as f64 + ts.tv_nsec as f64 * 1e-9
}

/// A wall + thread-CPU stopwatch.
#[derive(Clone, Copy)]
struct Stamp(Instant, f64);

impl Stamp {
    fn now() -> Self {
        Stamp(Instant::now(), thread_cpu_s())
    }
    /// (wall, cpu) seconds since `self`.
    fn since(self) -> [f64; 2] {
        [self.0.elapsed().as_secs_f64(), thread_cpu_s() - self.1]
    }
}

/// Per-stage seconds of cutface's pipeline, and two parts of the coarse pass timed on their own.
struct CfStages {
    /// [wall, CPU] seconds per stage ([`CF_STAGES`]).
    total: [[f64; 2]; 12],
    /// The coarse pass's box downsample and its L*a*b* conversion, [wall, CPU] s (timed
    /// separately).
    coarse_parts: [[f64; 2]; 2],
    /// Decode CPU time by file extension: s, images.
    load_by_ext: BTreeMap<String, (f64, usize)>,
    /// Largest |Ra_c| difference between this replica and `section::score`, px.
    drift: f64,
}

/// cutface's pipeline (`section::score` with the default parameters, as in pipeline.rs) stage by
/// stage, timed, on one thread.
fn cutface_stages(files: &[PathBuf]) -> CfStages {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .expect("pool");
    pool.install(|| {
        let p = Params::default();
        let mut st = CfStages {
            total: [[0.0; 2]; 12],
            coarse_parts: [[0.0; 2]; 2],
            load_by_ext: BTreeMap::new(),
            drift: 0.0,
        };
        let mut hyst = [0.0f64; 2];
        for f in files {
            let mut clock = Stamp::now();
            let mut lap = |i: usize, clock: &mut Stamp| {
                let d = clock.since();
                st.total[i][0] += d[0];
                st.total[i][1] += d[1];
                *clock = Stamp::now();
            };
            let loaded = section::load(f, section::load::DEFAULT_MAX_PIXELS).expect("load");
            let load_cpu = thread_cpu_s() - clock.1;
            lap(0, &mut clock);
            let img = &loaded.image;
            let pix = Pixels::new(img);
            let (w, h) = (pix.width(), pix.height());
            let r = blur::radius(p.blur.sigma_px) as u32;
            // The coarse pass includes its flat-field fit and, when the gain is significant, the
            // retry on the corrected frame.
            let c = crop::coarse_with(&pix, &p.crop_params, &p.flat_field).expect("coarse");
            let cbox = crop::auto_box(&c, w, h, &p.crop_params, 2 * r + 2).expect("crop");
            lap(1, &mut clock);
            let ext = CropBox {
                x0: cbox.x0.saturating_sub(r),
                y0: cbox.y0.saturating_sub(r),
                x1: (cbox.x1 + r).min(w),
                y1: (cbox.y1 + r).min(h),
            };
            let (ox, oy) = ((cbox.x0 - ext.x0) as usize, (cbox.y0 - ext.y0) as usize);
            let (cw, ch) = (cbox.width() as usize, cbox.height() as usize);
            let mut rgb = pix.extract(ext);
            if let Some(g) = &c.gain {
                g.apply(&mut rgb, ext.x0, ext.y0, 1);
            }
            lap(2, &mut clock);
            let bl = |q: &Plane| blur::gaussian_blur(q, &p.blur).sub(ox, oy, cw, ch);
            let b = Rgb {
                r: bl(&rgb.r),
                g: bl(&rgb.g),
                b: bl(&rgb.b),
            };
            lap(3, &mut clock);
            let bg = crop::sample_background(&b, cbox, &c).unwrap_or(c.bg_lab);
            let chan = colour::convert(&b, p.channel, bg);
            let q = colour::quantise(&chan);
            lap(4, &mut clock);
            let pol = segment::resolve_polarity(&q, p.segment.polarity);
            let level = match p.segment.level {
                Level::Otsu => segment::otsu_level(&q),
                Level::Fixed(v) => v,
            };
            lap(5, &mut clock);
            let levels = segment::column_levels(&q, level, &p.segment);
            let mask = segment::threshold_columns(&q, &levels, pol);
            lap(6, &mut clock);
            let mask = morph::enhance(&mask, &p.morph).expect("morph");
            lap(7, &mut clock);
            let mut prof = scanline::scan(&mask, cbox, h, None);
            let t_scan = Stamp::now();
            if let Some(plate) = segment::plate_level(&q, &mask) {
                scanline::extend_up(
                    &mut prof,
                    &q,
                    plate,
                    &levels,
                    p.segment.hysteresis,
                    p.segment.hysteresis_max_px,
                    cbox,
                    h,
                );
            }
            let dh = t_scan.since();
            scanline::refine(&mut prof, &[&b.r, &b.g, &b.b], cbox, h, p.blur.sigma_px);
            lap(8, &mut clock);
            // The hysteresis is timed inside the scanline stage and moved to its own line
            // after the loop.
            for (h, d) in hyst.iter_mut().zip(dh) {
                *h += d;
            }
            let rough = cutface::roughness::evaluate(&prof, &p.roughness).expect("roughness");
            let outline = c.outline(w);
            let dfx = defects::classify(&prof, &rough, Some(&outline), w as usize, &p.defects);
            lap(10, &mut clock);
            let colours = section::qc::edge_colours(
                &prof,
                &[&b.r, &b.g, &b.b],
                cbox,
                h,
                p.blur.sigma_px,
                Some(bg),
            );
            let _ = section::qc::check(
                &section::qc::QcInput {
                    profile: &prof,
                    crop: cbox,
                    size: (w, h),
                    outline: Some(&outline),
                    coarse_factor: c.factor,
                    stalk_width_px: Some(((c.extent.1 - c.extent.0) * c.factor) as f64),
                    um_per_px: None,
                    colours: &colours,
                    defects: &dfx,
                    sigma_px: p.blur.sigma_px,
                },
                &p.qc,
            );
            lap(11, &mut clock);
            // Two parts of the coarse pass on their own.
            let s0 = Stamp::now();
            let small = pix.downsample(c.factor);
            let d0 = s0.since();
            let s1 = Stamp::now();
            let lab: Vec<[f32; 3]> = (0..small.r.data.len())
                .map(|i| colour::srgb_to_lab(small.r.data[i], small.g.data[i], small.b.data[i]))
                .collect();
            let d1 = s1.since();
            for k in 0..2 {
                st.coarse_parts[0][k] += d0[k];
                st.coarse_parts[1][k] += d1[k];
            }
            std::hint::black_box(&lab);
            let ext = f
                .extension()
                .map(|e| e.to_string_lossy().to_lowercase())
                .unwrap_or_default();
            let e = st.load_by_ext.entry(ext).or_default();
            e.0 += load_cpu;
            e.1 += 1;
            let whole = section::score(img, &p, None).expect("score");
            st.drift = st
                .drift
                .max((whole.roughness.ra_c_px - rough.ra_c_px).abs());
        }
        for (k, h) in hyst.iter().enumerate() {
            st.total[8][k] -= h;
            st.total[9][k] += h;
        }
        st
    })
}

fn machine() -> String {
    let cpu = std::fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with("model name"))
                .and_then(|l| l.split(':').nth(1))
                .map(|s| s.trim().to_string())
        })
        .unwrap_or_else(|| "unknown CPU".into());
    let cores = std::thread::available_parallelism()
        .map(|n| n.get())
        .unwrap_or(0);
    format!("{cpu}, {cores} cores available")
}

fn loadavg() -> String {
    std::fs::read_to_string("/proc/loadavg")
        .map(|s| s.split_whitespace().take(3).collect::<Vec<_>>().join(" "))
        .unwrap_or_else(|_| "n/a".into())
}

fn main() {
    let n = env_usize("CUTFACE_BENCH_N", 60).max(1);
    let repeats = env_usize("CUTFACE_BENCH_REPEATS", 5).max(1);
    let copies = env_usize("CUTFACE_BENCH_COPIES", 10);
    let stages = env_usize("CUTFACE_BENCH_STAGES", 1) != 0;
    let python = std::env::var("CUTFACE_BENCH_PYTHON").unwrap_or_else(|_| "python3".into());
    let tmp = tempfile::tempdir().expect("temp dir");
    let root = match std::env::var_os("CUTFACE_BENCH_KEEP") {
        Some(k) => {
            let p = PathBuf::from(k);
            let _ = std::fs::remove_dir_all(&p);
            std::fs::create_dir_all(&p).expect("create CUTFACE_BENCH_KEEP folder");
            std::fs::canonicalize(&p).expect("canonical path")
        }
        None => tmp.path().to_path_buf(),
    };
    let data = root.join("sections");
    let big = root.join("sections_x10");
    let outs = root.join("out");
    std::fs::create_dir_all(&outs).expect("out folder");

    println!("cutface score benchmark (issue 2, item 7)");
    println!("binary: {BIN} (built by `cargo bench` with the release profile)");
    println!(
        "machine: {}; load average at start {}",
        machine(),
        loadavg()
    );
    if !Path::new(TIME).exists() {
        println!("note: {TIME} not found: no peak-memory or CPU-time figures");
    }
    generate(&data, n);
    let n_big = if copies > 0 {
        replicate(&data, &big, copies)
    } else {
        0
    };

    // Is the peer runnable?
    let peer_ok = match Command::new(&python)
        .args(["-c", "import cv2, numpy"])
        .output()
    {
        Ok(o) if o.status.success() => Ok(()),
        Ok(o) => Err(format!(
            "{python} cannot import cv2/numpy ({})",
            String::from_utf8_lossy(&o.stderr)
                .lines()
                .last()
                .unwrap_or("")
                .trim()
        )),
        Err(e) => Err(format!("{python} not found ({e})")),
    };
    if let Err(e) = &peer_ok {
        println!("OpenCV peer unavailable: {e}; reporting cutface's own figures only");
    }
    let run_peer = |out: &Path| -> Result<Run, String> {
        let mut a = peer_args(&data, out);
        a.insert(0, OsString::from("-u"));
        run(&python, &a, &outs).map(|r| r.0)
    };
    let run_cf = |dir: &Path, out: &Path, t: usize| -> Run {
        run(BIN, &cutface_args(dir, out, t), &outs)
            .unwrap_or_else(|e| panic!("bench: {e}"))
            .0
    };

    // Warm-up (page cache, lazy loading) — also the outputs compared below.
    let cf_csv = outs.join("cutface_t2.csv");
    let cf1_csv = outs.join("cutface_t1.csv");
    let peer_csv = outs.join("opencv.csv");
    run_cf(&data, &cf_csv, 2);
    let mut peer_ok = peer_ok;
    if peer_ok.is_ok() {
        if let Err(e) = run_peer(&peer_csv) {
            println!("OpenCV peer failed: {e}; reporting cutface's own figures only");
            peer_ok = Err(e);
        }
    }
    let have_peer = peer_ok.is_ok();

    // Timed rounds, alternating the order.
    let (mut c2, mut c1, mut py): (Vec<Run>, Vec<Run>, Vec<Run>) = Default::default();
    for r in 0..repeats {
        let order: [u8; 3] = if r % 2 == 0 { [2, 1, 0] } else { [0, 1, 2] };
        for who in order {
            match who {
                2 => c2.push(run_cf(&data, &cf_csv, 2)),
                1 => c1.push(run_cf(&data, &cf1_csv, 1)),
                _ if have_peer => match run_peer(&peer_csv) {
                    Ok(x) => py.push(x),
                    Err(e) => println!("OpenCV peer failed in round {r}: {e}"),
                },
                _ => {}
            }
        }
    }
    let same_bytes = std::fs::read(&cf_csv).ok() == std::fs::read(&cf1_csv).ok();

    // Peak memory at 10·N.
    let (b2, b1) = if n_big > 0 {
        let o = outs.join("cutface_big.csv");
        (Some(run_cf(&big, &o, 2)), Some(run_cf(&big, &o, 1)))
    } else {
        (None, None)
    };

    // Agreement.
    let cf = ra_by_path(&cf_csv);
    let tr = truth(&data);
    let cf_failed = cf.values().filter(|v| v.is_none()).count();
    let err_vs_truth = |m: &BTreeMap<String, Option<f64>>| -> (f64, f64) {
        let e: Vec<f64> = m
            .iter()
            .filter_map(|(p, v)| Some((v.as_ref()? / tr.get(p)? - 1.0).abs() * 100.0))
            .collect();
        (
            e.iter().copied().fold(0.0, f64::max),
            e.iter().sum::<f64>() / e.len().max(1) as f64,
        )
    };

    // Report.
    let ips = |runs: &[Run], loop_time: bool| -> Vec<f64> {
        runs.iter()
            .map(|r| {
                let t = if loop_time {
                    r.loop_s.unwrap_or(r.wall_s)
                } else {
                    r.wall_s
                };
                n as f64 / t
            })
            .collect()
    };
    let cpu_ms = |runs: &[Run], loop_cpu: bool| -> f64 {
        median(
            &runs
                .iter()
                .map(|r| {
                    let c = if loop_cpu {
                        r.loop_cpu_s.or(r.cpu_s)
                    } else {
                        r.cpu_s
                    };
                    c.map(|c| 1e3 * c / n as f64).unwrap_or(f64::NAN)
                })
                .collect::<Vec<_>>(),
        )
    };
    let rng = |v: &[f64]| {
        let lo = v.iter().copied().fold(f64::INFINITY, f64::min);
        let hi = v.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        format!("{lo:.2}–{hi:.2}")
    };
    let (i2, i1) = (ips(&c2, false), ips(&c1, false));
    let (ip, ipw) = (ips(&py, true), ips(&py, false));
    println!();
    println!(
        "## {n} images, {repeats} rounds (medians; range over rounds in brackets); load average now {}",
        loadavg()
    );
    println!();
    println!("| | cutface --threads 2 | cutface --threads 1 | OpenCV peer |");
    println!("|---|---|---|---|");
    let peer_cell = |s: String| if have_peer { s } else { "n/a".into() };
    println!(
        "| images/s | {:.2} ({}) | {:.2} ({}) | {} |",
        median(&i2),
        rng(&i2),
        median(&i1),
        rng(&i1),
        peer_cell(format!(
            "{:.2} ({}) in its loop; {:.2} whole process",
            median(&ip),
            rng(&ip),
            median(&ipw)
        ))
    );
    println!(
        "| CPU time per image | {:.1} ms | {:.1} ms | {} |",
        cpu_ms(&c2, false),
        cpu_ms(&c1, false),
        peer_cell(format!(
            "{:.1} ms in its loop; {:.1} ms whole process",
            cpu_ms(&py, true),
            cpu_ms(&py, false)
        ))
    );
    // Cores actually obtained (CPU time / wall time): on a shared machine another busy session
    // can hold this below the thread count (Linux's autogroup scheduling shares the CPU between
    // sessions, not threads).
    let cores = |runs: &[Run], loop_time: bool| {
        median(
            &runs
                .iter()
                .map(|r| {
                    let (c, w) = if loop_time {
                        (r.loop_cpu_s.or(r.cpu_s), r.loop_s.unwrap_or(r.wall_s))
                    } else {
                        (r.cpu_s, r.wall_s)
                    };
                    c.map(|c| c / w).unwrap_or(f64::NAN)
                })
                .collect::<Vec<_>>(),
        )
    };
    let (k2, k1) = (cores(&c2, false), cores(&c1, false));
    println!(
        "| cores obtained (CPU / wall) | {k2:.2} | {k1:.2} | {} |",
        peer_cell(format!("{:.2}", cores(&py, true)))
    );
    let rss = |runs: &[Run]| runs.iter().filter_map(|r| r.max_rss_kb).max();
    println!(
        "| peak RSS, {n} images | {} | {} | {} |",
        mib(rss(&c2)),
        mib(rss(&c1)),
        peer_cell(mib(rss(&py)))
    );
    if let (Some(b2), Some(b1)) = (&b2, &b1) {
        println!(
            "| peak RSS, {n_big} images | {} | {} | (not run) |",
            mib(b2.max_rss_kb),
            mib(b1.max_rss_kb)
        );
        println!(
            "| images/s, {n_big} images (one run) | {:.2} | {:.2} | (not run) |",
            n_big as f64 / b2.wall_s,
            n_big as f64 / b1.wall_s
        );
    }
    println!();
    if k2 < 1.5 {
        let autogroup = std::fs::read_to_string("/proc/sys/kernel/sched_autogroup_enabled")
            .map(|v| v.trim() == "1")
            .unwrap_or(false);
        println!(
            "note: cutface --threads 2 obtained only {k2:.2} cores on average — the machine is \
             busy{}, so this run cannot show the 2-thread speed-up; the CPU-time figures are the \
             load-independent comparison",
            if autogroup {
                " and the kernel shares the CPU between sessions (sched_autogroup), not threads"
            } else {
                ""
            }
        );
    }
    if have_peer && !py.is_empty() {
        // Per-round ratios (the rounds share the machine's momentary load).
        let k = py.len().min(c2.len()).min(c1.len());
        let r2: Vec<f64> = (0..k).map(|i| i2[i] / ip[i]).collect();
        let r1: Vec<f64> = (0..k).map(|i| i1[i] / ip[i]).collect();
        let ratio2 = median(&r2);
        println!(
            "throughput ratio cutface / OpenCV: {ratio2:.2}× at --threads 2 ({}), {:.2}× at \
             --threads 1 ({}) — median of per-round ratios, the peer timed in its own loop; \
             target ≥ 2× at 2 threads with the robust stages (issue 13): {}; issue 2's ≥ 3×: {}",
            rng(&r2),
            median(&r1),
            rng(&r1),
            if ratio2 >= 2.0 { "MET" } else { "NOT MET" },
            if ratio2 >= 3.0 { "MET" } else { "NOT MET" }
        );
        let cpu_ratio = cpu_ms(&py, true) / cpu_ms(&c1, false);
        println!(
            "CPU time ratio OpenCV / cutface (per image, peer's loop vs cutface --threads 1 \
             process): {cpu_ratio:.2}×"
        );
        println!(
            "idle-machine upper bound of the 2-thread ratio (cutface scaling perfectly over 2 \
             cores, the peer gaining nothing from OpenCV's threads): 2 × {cpu_ratio:.2} = {:.2}× \
             — {}",
            2.0 * cpu_ratio,
            if 2.0 * cpu_ratio >= 3.0 {
                "3× is within reach on an idle machine, but not shown by this run"
            } else {
                "even on an idle machine 3× is out of reach"
            }
        );
        let pe = ra_by_path(&peer_csv);
        let mut diffs: Vec<(f64, String)> = Vec::new();
        let mut missing = 0;
        for (p, v) in &cf {
            match (v, pe.get(p).copied().flatten()) {
                (Some(a), Some(b)) => diffs.push(((b / a - 1.0).abs() * 100.0, p.clone())),
                _ => missing += 1,
            }
        }
        diffs.sort_by(|a, b| b.0.total_cmp(&a.0));
        let worst = diffs.first().cloned().unwrap_or((f64::NAN, String::new()));
        let over = diffs.iter().filter(|d| d.0 > 2.0).count();
        let mean = diffs.iter().map(|d| d.0).sum::<f64>() / diffs.len().max(1) as f64;
        println!(
            "Ra_c agreement over {} images: largest per-image difference {:.4} % ({}), mean \
             {:.4} %, {over} above 2 %, {missing} scored by only one side; target ≤ 2 %: {}",
            diffs.len(),
            worst.0,
            Path::new(&worst.1)
                .strip_prefix(&data)
                .unwrap_or(Path::new(&worst.1))
                .display(),
            mean,
            if over == 0 && missing == 0 && !diffs.is_empty() {
                "MET"
            } else {
                "NOT MET"
            }
        );
        let (sc, sp) = (steps_by_path(&cf_csv), steps_by_path(&peer_csv));
        let same = sc.iter().filter(|(p, v)| sp.get(*p) == Some(v)).count();
        println!(
            "identical crop box and Otsu level in {same} of {} images (the rest differ by one \
             grey level or one coarse column: the two L*a*b* conversions differ in the last digits)",
            sc.len()
        );
        let (pm, pa) = err_vs_truth(&pe);
        println!("OpenCV peer vs the generator's truth: largest |error| {pm:.2} %, mean {pa:.2} %");
    }
    let (cm, ca) = err_vs_truth(&cf);
    println!(
        "cutface vs the generator's truth: largest |error| {cm:.2} %, mean {ca:.2} % \
         ({cf_failed} failed); --threads 1 and 2 outputs byte-identical: {same_bytes}"
    );
    if let (Some(b2), Some(b1)) = (&b2, &b1) {
        let pairs = [(rss(&c2), b2.max_rss_kb), (rss(&c1), b1.max_rss_kb)];
        // Growth per extra image, KiB: what the batch keeps per image (its row of the scores
        // table); one decoded 1600×1200 RGB image is 5625 KiB.
        let growth: Vec<Option<f64>> = pairs
            .iter()
            .map(|(a, b)| Some((b.as_ref()? - a.as_ref()?) as f64 / (n_big - n) as f64))
            .collect();
        let indep = growth.iter().all(|g| g.is_some_and(|g| g <= 16.0));
        let kib = |g: Option<f64>| g.map(|g| format!("{g:+.1} KiB")).unwrap_or("n/a".into());
        println!(
            "peak memory {n} → {n_big} images: {} → {} at 2 threads, {} → {} at 1 thread, i.e. \
             {} and {} per extra image (one decoded image is 5625 KiB); target independent of \
             the number of images (≤ 16 KiB per extra image: no image data kept, only its table \
             row): {}",
            mib(pairs[0].0),
            mib(pairs[0].1),
            mib(pairs[1].0),
            mib(pairs[1].1),
            kib(growth[0]),
            kib(growth[1]),
            if indep { "MET" } else { "NOT MET" }
        );
    }

    // Where the time goes.
    if let Some(p) = py.last() {
        println!();
        println!(
            "OpenCV peer per stage (its own timers, medians over the rounds; CPU = process CPU, \
             OpenCV's worker threads included; {}):",
            p.peer_info.clone().unwrap_or_default()
        );
        let med = |f: &dyn Fn(&Run) -> Option<f64>| {
            median(
                &py.iter()
                    .map(|r| f(r).unwrap_or(f64::NAN))
                    .collect::<Vec<_>>(),
            )
        };
        let total_cpu = med(&|r| r.loop_cpu_s);
        println!(
            "  {:<18} {:>13} {:>13} {:>9}",
            "stage", "CPU ms/image", "wall ms/image", "% of CPU"
        );
        for (name, ..) in &p.stages {
            let stage = |r: &Run| r.stages.iter().find(|s| &s.0 == name).cloned();
            let wall = med(&|r| stage(r).map(|s| s.1));
            let cpu = med(&|r| stage(r).map(|s| s.2));
            println!(
                "  {name:<18} {:13.1} {:13.1} {:9.1}",
                1e3 * cpu / n as f64,
                1e3 * wall / n as f64,
                100.0 * cpu / total_cpu
            );
        }
        println!(
            "  {:<18} {:13.1} {:13.1}",
            "total (loop)",
            1e3 * total_cpu / n as f64,
            1e3 * med(&|r| r.loop_s) / n as f64
        );
        let by_ext: Vec<String> = p
            .load_by_ext
            .iter()
            .map(|(e, ..)| {
                let v = med(&|r| {
                    let x = r.load_by_ext.iter().find(|x| &x.0 == e)?;
                    Some(1e3 * x.1 / x.2)
                });
                format!("{e} {v:.1} ms")
            })
            .collect();
        println!(
            "  (load = cv2.imread, CPU per image by format: {})",
            by_ext.join(", ")
        );
    }
    if stages {
        let mut files = Vec::new();
        image_files(&data, &mut files);
        let st = cutface_stages(&files);
        let total: [f64; 2] = [0, 1].map(|k| st.total.iter().map(|t| t[k]).sum());
        let per = |v: f64| 1e3 * v / files.len() as f64;
        println!();
        println!(
            "cutface per stage (in-process: the library's stage functions in pipeline.rs's order, \
             1 thread; replica vs section::score Ra_c max |Δ| {:.1e} px):",
            st.drift
        );
        println!(
            "  {:<18} {:>13} {:>13} {:>9}",
            "stage", "CPU ms/image", "wall ms/image", "% of CPU"
        );
        for (name, v) in CF_STAGES.iter().zip(st.total) {
            println!(
                "  {name:<18} {:13.1} {:13.1} {:9.1}",
                per(v[1]),
                per(v[0]),
                100.0 * v[1] / total[1]
            );
        }
        println!(
            "  {:<18} {:13.1} {:13.1}",
            "total",
            per(total[1]),
            per(total[0])
        );
        let by_ext: Vec<String> = st
            .load_by_ext
            .iter()
            .map(|(e, (t, k))| format!("{e} {:.1} ms", 1e3 * t / *k as f64))
            .collect();
        println!(
            "  (load = section::load, CPU per image by format: {})",
            by_ext.join(", ")
        );
        println!(
            "  (coarse, of which timed separately: box downsample {:.1} ms CPU, L*a*b* of the \
             coarse image {:.1} ms CPU)",
            per(st.coarse_parts[0][1]),
            per(st.coarse_parts[1][1])
        );
    }
    println!();
    println!("load average at the end: {}", loadavg());
    if std::env::var_os("CUTFACE_BENCH_KEEP").is_some() {
        println!("kept: {}", root.display());
    }
}
