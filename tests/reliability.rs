//! Issue 12, "nothing lost, nothing panics": each refusal or bound as a user meets it, with
//! the real binary on temp folders. See docs/reliability.md for the guarantees.

use crate::util::{bin, run_in, text};
use cutface::table::Table;
use std::path::Path;
use std::process::Command;

fn stderr(o: &std::process::Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// Three small synthetic photos in `dir/photos` (s001..s003.png + json + manifest.csv).
fn photos(dir: &Path) {
    let o = run_in(
        dir,
        &[
            "synth", "--out", "photos", "--n", "3", "--width", "400", "--height", "300",
        ],
    );
    assert!(o.status.success(), "{}", text(&o));
}

fn snapshot(dir: &Path) -> Vec<(String, Vec<u8>)> {
    let mut v: Vec<_> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| {
            let e = e.unwrap();
            (
                e.file_name().to_string_lossy().into_owned(),
                std::fs::read(e.path()).unwrap_or_default(),
            )
        })
        .collect();
    v.sort();
    v
}

/// Point 1: `score photos --overlays photos` replaced every photo by its overlay (exit 0).
#[test]
fn overlays_into_the_input_folder_are_refused_and_photos_survive() {
    let d = tempfile::tempdir().unwrap();
    photos(d.path());
    let before = snapshot(&d.path().join("photos"));
    let o = run_in(
        d.path(),
        &["score", "photos", "--overlays", "photos", "--quiet"],
    );
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(
        stderr(&o).contains("inside the input folder"),
        "{}",
        text(&o)
    );
    assert_eq!(snapshot(&d.path().join("photos")), before);
    // Photos listed by a manifest, overlays into their folder: an overlay that would have
    // the photo's own name is refused before anything is scored.
    let o = run_in(
        d.path(),
        &[
            "score",
            "--manifest",
            "photos/manifest.csv",
            "--overlays",
            "photos",
            "--quiet",
        ],
    );
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(
        stderr(&o).contains("is an input of this command"),
        "{}",
        text(&o)
    );
    assert_eq!(snapshot(&d.path().join("photos")), before);
}

/// Point 1: `score in.png --out in.png`, `render p.dump --out p.dump`, `compare t.csv --out
/// t.csv` overwrote their input — also through a hard link.
#[test]
fn an_output_naming_an_input_is_refused() {
    let d = tempfile::tempdir().unwrap();
    let p = d.path();
    photos(p);
    let png = std::fs::read(p.join("photos/s001.png")).unwrap();
    let o = run_in(p, &["score", "photos/s001.png", "--out", "photos/s001.png"]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(
        stderr(&o).contains("is an input of this command"),
        "{}",
        text(&o)
    );
    assert_eq!(std::fs::read(p.join("photos/s001.png")).unwrap(), png);
    std::fs::hard_link(p.join("photos/s001.png"), p.join("hard.csv")).unwrap();
    let o = run_in(
        p,
        &["score", "photos/s001.png", "--out", "hard.csv", "--force"],
    );
    assert!(
        stderr(&o).contains("is an input"),
        "--force never replaces an input: {}",
        text(&o)
    );

    let dump = crate::util::fixtures().join("formats/lammps_dump_custom_example.txt");
    std::fs::copy(&dump, p.join("p.dump")).unwrap();
    let o = run_in(p, &["render", "p.dump", "--out", "p.dump"]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(stderr(&o).contains("p.dump: is an input"), "{}", text(&o));
    assert_eq!(
        std::fs::read(p.join("p.dump")).unwrap(),
        std::fs::read(&dump).unwrap()
    );

    std::fs::write(p.join("t.csv"), "tool,ra_c_px\na,1\na,2\nb,3\nb,4\n").unwrap();
    let o = run_in(
        p,
        &["compare", "t.csv", "--metric", "ra_c_px", "--out", "t.csv"],
    );
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(stderr(&o).contains("t.csv: is an input"), "{}", text(&o));
    assert!(std::fs::read_to_string(p.join("t.csv"))
        .unwrap()
        .starts_with("tool,ra_c_px\n"));
}

/// Point 1: `--out` naming a symlink, a FIFO or a device replaced the node by a regular file;
/// an existing file was replaced silently; `synth --out` overwrote existing photos.
#[cfg(unix)]
#[test]
fn links_fifos_devices_and_existing_files_are_never_replaced() {
    let d = tempfile::tempdir().unwrap();
    let p = d.path();
    photos(p);
    std::os::unix::fs::symlink("target.csv", p.join("link.csv")).unwrap();
    let o = run_in(p, &["score", "photos", "--out", "link.csv", "--quiet"]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(
        stderr(&o).contains("link.csv: is a symbolic link"),
        "{}",
        text(&o)
    );
    assert!(std::fs::symlink_metadata(p.join("link.csv"))
        .unwrap()
        .file_type()
        .is_symlink());
    assert!(!p.join("target.csv").exists());

    let fifo = p.join("fifo");
    assert!(Command::new("mkfifo")
        .arg(&fifo)
        .status()
        .unwrap()
        .success());
    let o = run_in(p, &["score", "photos", "--out", "fifo", "--quiet"]);
    assert!(stderr(&o).contains("fifo: is a FIFO"), "{}", text(&o));
    let o = run_in(
        p,
        &[
            "score",
            "photos",
            "--out",
            "/dev/null",
            "--quiet",
            "--force",
        ],
    );
    assert!(
        stderr(&o).contains("/dev/null: is a device"),
        "{}",
        text(&o)
    );

    // An existing file: refused without --force (nothing written), replaced with it.
    std::fs::write(p.join("s.csv"), "mine\n").unwrap();
    let o = run_in(p, &["score", "photos", "--out", "s.csv", "--quiet"]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(
        stderr(&o).contains("s.csv: already exists; --force replaces it"),
        "{}",
        text(&o)
    );
    assert_eq!(std::fs::read_to_string(p.join("s.csv")).unwrap(), "mine\n");
    let o = run_in(
        p,
        &["score", "photos", "--out", "s.csv", "--quiet", "--force"],
    );
    assert!(o.status.success(), "{}", text(&o));
    assert!(std::fs::read_to_string(p.join("s.csv"))
        .unwrap()
        .starts_with("sample,"));

    // synth over existing photos: refused before the first file is generated.
    let before = snapshot(&p.join("photos"));
    let o = run_in(
        p,
        &[
            "synth", "--out", "photos", "--n", "3", "--seed", "9", "--width", "400", "--height",
            "300",
        ],
    );
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(stderr(&o).contains("already exists"), "{}", text(&o));
    assert_eq!(snapshot(&p.join("photos")), before);
}

/// Point 8: `particles.dump`/`bonds.dump` were written 0600; every output gets 0666 less
/// the umask (checked under umask 027 → 0640).
#[cfg(unix)]
#[test]
fn outputs_get_the_usual_mode_under_the_umask() {
    use std::os::unix::fs::PermissionsExt;
    let d = tempfile::tempdir().unwrap();
    let p = d.path();
    photos(p);
    let cmd = format!(
        "umask 027; exec '{}' score photos --out s.csv --quiet",
        bin().display()
    );
    let st = Command::new("sh")
        .arg("-c")
        .arg(&cmd)
        .current_dir(p)
        .status()
        .unwrap();
    assert!(st.success());
    let mode = std::fs::metadata(p.join("s.csv"))
        .unwrap()
        .permissions()
        .mode()
        & 0o777;
    assert_eq!(mode, 0o640, "{mode:o}");
}

/// Point 2: two links forming a loop walked forever (440 MB after 20 s). Now each folder is
/// walked once, and a link out of the tree is a failed row unless `--follow-links`.
#[cfg(unix)]
#[test]
fn link_loops_end_and_links_out_of_the_tree_are_reported() {
    let d = tempfile::tempdir().unwrap();
    let p = d.path();
    photos(p);
    std::fs::create_dir(p.join("tree")).unwrap();
    std::fs::copy(p.join("photos/s001.png"), p.join("tree/a.png")).unwrap();
    std::os::unix::fs::symlink("../loop2", p.join("tree/loop1")).unwrap();
    std::os::unix::fs::symlink("tree/loop1", p.join("loop2")).unwrap();
    std::os::unix::fs::symlink("..", p.join("tree/up")).unwrap();
    std::os::unix::fs::symlink("../photos/s002.png", p.join("tree/out.png")).unwrap();
    let mut child = Command::new(bin())
        .args(["score", "tree", "--out", "s.csv", "--quiet"])
        .current_dir(p)
        .spawn()
        .unwrap();
    let t0 = std::time::Instant::now();
    let status = loop {
        if let Some(s) = child.try_wait().unwrap() {
            break s;
        }
        if t0.elapsed() > std::time::Duration::from_secs(60) {
            child.kill().unwrap();
            panic!("score on a link loop did not end in 60 s");
        }
        std::thread::sleep(std::time::Duration::from_millis(50));
    };
    assert_eq!(status.code(), Some(1));
    let t = Table::read_csv(&p.join("s.csv")).unwrap();
    let status_of = |s: &str| {
        let r = t
            .rows
            .iter()
            .position(|r| r[0] == s)
            .unwrap_or_else(|| panic!("{s}: {t:?}"));
        (
            t.get(r, "status").unwrap().to_string(),
            t.get(r, "error").unwrap().to_string(),
        )
    };
    assert_eq!(status_of("a").0, "ok");
    let (st, err) = status_of("out");
    assert_eq!(st, "failed");
    assert!(
        err.contains("leads out of the folder") && err.contains("--follow-links follows it"),
        "{err}"
    );
    // `up` leads out of the tree (to the temp dir), the loop ends in a broken/looping link.
    assert!(t.rows.len() <= 4, "{:?}", t.rows);
    let o = run_in(
        p,
        &[
            "score",
            "tree",
            "--out",
            "f.csv",
            "--quiet",
            "--follow-links",
        ],
    );
    let t = Table::read_csv(&p.join("f.csv")).unwrap();
    let r = t.rows.iter().position(|r| r[0] == "out").unwrap();
    assert_eq!(t.get(r, "status"), Some("ok"), "{}", text(&o));
}

/// Point 8: two images that map to one overlay name (`a/b` vs `a__b`) overwrote each other.
#[test]
fn overlay_names_are_unique_per_sample() {
    let d = tempfile::tempdir().unwrap();
    let p = d.path();
    photos(p);
    std::fs::create_dir_all(p.join("in/a")).unwrap();
    std::fs::copy(p.join("photos/s001.png"), p.join("in/a/b.png")).unwrap();
    std::fs::copy(p.join("photos/s002.png"), p.join("in/a__b.png")).unwrap();
    let o = run_in(
        p,
        &[
            "score",
            "in",
            "--overlays",
            "ov",
            "--out",
            "s.csv",
            "--quiet",
        ],
    );
    assert!(o.status.success(), "{}", text(&o));
    let names: Vec<String> = snapshot(&p.join("ov"))
        .into_iter()
        .map(|(n, _)| n)
        .collect();
    assert_eq!(names.len(), 2, "{names:?}");
    assert!(
        names
            .iter()
            .all(|n| n.starts_with("a__b-") && n.ends_with(".png")),
        "{names:?}"
    );
    // Deterministic: a second run names them the same.
    let o = run_in(
        p,
        &[
            "score",
            "in",
            "--overlays",
            "ov2",
            "--out",
            "s2.csv",
            "--quiet",
        ],
    );
    assert!(o.status.success());
    let again: Vec<String> = snapshot(&p.join("ov2"))
        .into_iter()
        .map(|(n, _)| n)
        .collect();
    assert_eq!(names, again);
}

/// Point 3: one bad VTK file in a batch lost the whole batch (exit 101, no table). Now it is
/// a failed row naming it, and the good file is scored.
#[test]
fn a_hostile_particle_file_is_a_failed_row_and_the_batch_goes_on() {
    let d = tempfile::tempdir().unwrap();
    let p = d.path();
    let reg = std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/fuzz_regressions");
    std::fs::copy(reg.join("vtk_lines_2_4_petabytes.vtk"), p.join("bad.vtk")).unwrap();
    std::fs::copy(
        crate::util::fixtures().join("formats/lammps_dump_custom_example.txt"),
        p.join("good.dump"),
    )
    .unwrap();
    let o = run_in(p, &["render", "bad.vtk", "good.dump", "--out", "r.csv"]);
    assert_ne!(o.status.code(), Some(101), "{}", text(&o));
    let t = Table::read_csv(&p.join("r.csv")).unwrap();
    let bad = t.rows.iter().position(|r| r[0] == "bad").unwrap();
    assert_eq!(t.get(bad, "status"), Some("failed"));
    assert!(
        t.get(bad, "error").unwrap().contains("bad.vtk:"),
        "{:?}",
        t.rows[bad]
    );
    assert!(t.rows.iter().any(|r| r[0].starts_with("good")));
}

/// Point 4: decode limits in bytes as well as pixels, and a memory budget: an image above
/// either is a failed row with the flag to change, never an abort (small limits stand in
/// for huge files; the measured peaks are in docs/reliability.md).
#[test]
fn decode_bytes_and_memory_budget_limits_fail_the_row() {
    let d = tempfile::tempdir().unwrap();
    let p = d.path();
    photos(p);
    // 400 × 300 RGB8 = 360 000 bytes decoded.
    let o = run_in(
        p,
        &[
            "score",
            "photos/s001.png",
            "--max-decode-bytes",
            "359999",
            "--out",
            "a.csv",
        ],
    );
    assert_eq!(o.status.code(), Some(1), "{}", text(&o));
    let t = Table::read_csv(&p.join("a.csv")).unwrap();
    let e = t.get(0, "error").unwrap();
    assert!(
        e.contains("0 MB decoded") && e.contains("--max-decode-bytes"),
        "{e}"
    );
    let o = run_in(
        p,
        &[
            "score",
            "photos/s001.png",
            "--max-decode-bytes",
            "360000",
            "--out",
            "b.csv",
        ],
    );
    assert!(
        o.status.success(),
        "exactly at the limit passes: {}",
        text(&o)
    );
    // Scoring needs ≈ 360 000 + 14 × 120 000 bytes ≈ 2 MB: a 1 MB budget refuses it.
    let o = run_in(
        p,
        &[
            "score",
            "photos",
            "--memory-budget-mb",
            "1",
            "--out",
            "c.csv",
        ],
    );
    assert_eq!(o.status.code(), Some(1), "{}", text(&o));
    let t = Table::read_csv(&p.join("c.csv")).unwrap();
    assert!(t
        .get(0, "error")
        .unwrap()
        .contains("above the memory budget of 1 MB"));
    let o = run_in(
        p,
        &[
            "score",
            "photos",
            "--memory-budget-mb",
            "3",
            "--threads",
            "2",
            "--out",
            "e.csv",
        ],
    );
    assert!(
        o.status.success(),
        "a budget for one image at a time still scores all: {}",
        text(&o)
    );
}

/// Point 5: a JPEG cut to 25 % of its bytes scored `ok` (Ra_c 10.1 px against 2.75 px).
#[test]
fn truncated_jpeg_is_failed_truncated() {
    let d = tempfile::tempdir().unwrap();
    let p = d.path();
    let o = run_in(
        p,
        &[
            "synth", "--out", "j", "--n", "1", "--width", "400", "--height", "300", "--format",
            "jpg",
        ],
    );
    assert!(o.status.success(), "{}", text(&o));
    let whole = std::fs::read(p.join("j/s001.jpg")).unwrap();
    std::fs::write(p.join("cut.jpg"), &whole[..whole.len() / 4]).unwrap();
    let o = run_in(p, &["score", "j/s001.jpg", "cut.jpg", "--out", "s.csv"]);
    assert_eq!(o.status.code(), Some(1), "{}", text(&o));
    let t = Table::read_csv(&p.join("s.csv")).unwrap();
    let r = t.rows.iter().position(|r| r[0] == "cut").unwrap();
    assert_eq!(t.get(r, "status"), Some("failed"));
    assert!(
        t.get(r, "error").unwrap().contains("truncated"),
        "{:?}",
        t.rows[r]
    );
    let w = t.rows.iter().position(|r| r[0] == "s001").unwrap();
    assert_eq!(t.get(w, "status"), Some("ok"));
}

/// Point 5: manifest `um_per_px = NaN` is an error naming the file, column and line.
#[test]
fn manifest_nan_stops_the_command_naming_the_cell() {
    let d = tempfile::tempdir().unwrap();
    let p = d.path();
    photos(p);
    std::fs::write(p.join("m.csv"), "path,um_per_px\nphotos/s001.png,NaN\n").unwrap();
    let o = run_in(p, &["score", "--manifest", "m.csv", "--quiet"]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    let e = stderr(&o);
    assert!(
        e.contains("m.csv: column `um_per_px`: line 2: `NaN` is not a finite number"),
        "{e}"
    );
}

/// Point 6: `compare` with a value ≥ ~1e80 panicked inside statrs.
#[test]
fn compare_with_huge_values_is_a_clear_error() {
    let d = tempfile::tempdir().unwrap();
    let p = d.path();
    std::fs::write(
        p.join("t.csv"),
        "tool,ra_c_px\na,1e80\na,2e80\na,3e80\nb,1\nb,2\nb,3\n",
    )
    .unwrap();
    let o = run_in(p, &["compare", "t.csv", "--metric", "ra_c_px"]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(stderr(&o).contains("too large to compare"), "{}", text(&o));
}

/// Point 8: OS causes printed twice; an error line of 989 KB; a failed `--json` left the CSV
/// written with exit 2.
#[test]
fn error_lines_are_single_bounded_and_a_failed_output_writes_nothing() {
    let d = tempfile::tempdir().unwrap();
    let p = d.path();
    let o = run_in(p, &["score", "--manifest", "missing.csv"]);
    let e = stderr(&o);
    assert_eq!(e.matches("No such file or directory").count(), 1, "{e}");
    // A 1 MB path listed twice: the message is cut, with the count of the rest.
    let long = "x".repeat(1_000_000);
    std::fs::write(p.join("m.csv"), format!("path\n{long}.png\n{long}.png\n")).unwrap();
    let o = run_in(p, &["score", "--manifest", "m.csv"]);
    let e = stderr(&o);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        e.len() < 1000 && e.contains("more characters)"),
        "{} bytes",
        e.len()
    );
    // --json into a folder: refused before the CSV is written.
    photos(p);
    std::fs::create_dir(p.join("dir.json")).unwrap();
    let o = run_in(
        p,
        &[
            "score", "photos", "--out", "s.csv", "--json", "dir.json", "--quiet",
        ],
    );
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(stderr(&o).contains("dir.json: is a folder"), "{}", text(&o));
    assert!(!p.join("s.csv").exists());
}

/// Point 8: non-UTF-8 paths were written lossily into the table (pointing at no file).
#[cfg(target_os = "linux")]
#[test]
fn non_utf8_file_names_are_failed_rows_not_lossy_paths() {
    use std::os::unix::ffi::OsStrExt;
    let d = tempfile::tempdir().unwrap();
    let p = d.path();
    photos(p);
    std::fs::create_dir(p.join("in")).unwrap();
    let name = std::ffi::OsStr::from_bytes(b"bad\xff.png");
    std::fs::copy(p.join("photos/s001.png"), p.join("in").join(name)).unwrap();
    std::fs::copy(p.join("photos/s002.png"), p.join("in/good.png")).unwrap();
    let o = run_in(p, &["score", "in", "--out", "s.csv", "--quiet"]);
    assert_eq!(o.status.code(), Some(1), "{}", text(&o));
    let t = Table::read_csv(&p.join("s.csv")).unwrap();
    let bad = t.rows.iter().position(|r| r[0].starts_with("bad")).unwrap();
    assert!(t.get(bad, "error").unwrap().contains("not valid UTF-8"));
}

/// A `cutface` run in `dir` with `CUTFACE_TEST_PANIC_ON` set to `on` (the test hook that makes
/// processing an input whose path contains `on` panic, as a bug would).
fn run_with_panic_on(dir: &Path, on: &str, args: &[&str]) -> std::process::Output {
    Command::new(bin())
        .args(args)
        .current_dir(dir)
        .env(cutface::batch::TEST_PANIC_ENV, on)
        .output()
        .expect("run cutface")
}

/// Point 3: a panic while scoring one photo of a batch becomes that photo's failed row naming
/// it, and the other photos are scored and written. Without the isolation the panic ends the
/// process (exit 101) and no table is written.
#[test]
fn a_panic_on_one_photo_is_its_failed_row_and_the_batch_is_written() {
    let d = tempfile::tempdir().unwrap();
    let p = d.path();
    photos(p);
    let o = run_with_panic_on(p, "s002", &["score", "photos", "--out", "s.csv", "--quiet"]);
    assert_eq!(o.status.code(), Some(1), "{}", text(&o));
    let t = Table::read_csv(&p.join("s.csv")).unwrap();
    assert_eq!(t.rows.len(), 3, "{:?}", t.rows);
    for i in 0..3 {
        let (sample, status) = (t.get(i, "sample").unwrap(), t.get(i, "status").unwrap());
        if sample == "s002" {
            assert_eq!(status, "failed");
            let e = t.get(i, "error").unwrap();
            assert!(
                e.contains("s002.png") && e.contains("internal error (a bug"),
                "{e}"
            );
        } else {
            assert_eq!(status, "ok", "{:?}", t.rows[i]);
        }
    }
}

/// Point 3, for `render`: a panic while rendering one particle file is its failed row; the
/// other file's rows are written.
#[test]
fn a_panic_on_one_particle_file_is_its_failed_row_and_the_batch_is_written() {
    let d = tempfile::tempdir().unwrap();
    let p = d.path();
    let dump = crate::util::fixtures().join("formats/lammps_dump_custom_example.txt");
    std::fs::copy(&dump, p.join("a.dump")).unwrap();
    std::fs::copy(&dump, p.join("b.dump")).unwrap();
    let o = run_with_panic_on(
        p,
        "b.dump",
        &["render", "a.dump", "b.dump", "--out", "r.csv"],
    );
    assert_ne!(o.status.code(), Some(101), "{}", text(&o));
    let t = Table::read_csv(&p.join("r.csv")).unwrap();
    let b: Vec<usize> = (0..t.rows.len())
        .filter(|&i| t.get(i, "path") == Some("b.dump"))
        .collect();
    assert_eq!(b.len(), 1, "{:?}", t.rows);
    assert_eq!(t.get(b[0], "status"), Some("failed"));
    assert!(
        t.get(b[0], "error")
            .unwrap()
            .contains("b.dump: internal error (a bug"),
        "{:?}",
        t.rows[b[0]]
    );
    assert!(
        (0..t.rows.len()).any(|i| t.get(i, "path") == Some("a.dump")),
        "{:?}",
        t.rows
    );
}

/// Point 5: a non-finite value in a table other than a manifest (validate's measurements,
/// compare's input) read as an empty cell; now it stops the command naming file, column and
/// line. An empty cell (or `NA`) is still a missing value.
#[test]
fn non_finite_cells_in_any_table_are_errors_naming_the_cell() {
    let d = tempfile::tempdir().unwrap();
    let p = d.path();
    let header = "tool,blade_angle_deg,peak_radial_n\n";
    let mut rows = String::new();
    for i in 0..12 {
        rows.push_str(&format!("a,30,{}\n", 10 + i));
    }
    for (cell, line) in [("NaN", 4), ("inf", 4), ("-Infinity", 4), ("1e999", 4)] {
        let body = rows.replacen("a,30,12\n", &format!("a,30,{cell}\n"), 1);
        std::fs::write(p.join("m.csv"), format!("{header}{body}")).unwrap();
        let o = run_in(
            p,
            &[
                "validate",
                "--measured",
                "m.csv",
                "--no-plots",
                "--no-history",
                "--json",
            ],
        );
        assert_eq!(o.status.code(), Some(2), "{cell}: {}", text(&o));
        let want =
            format!("m.csv: column `peak_radial_n`: line {line}: `{cell}` is not a finite number");
        assert!(stderr(&o).contains(&want), "{cell}: {}", text(&o));
        let o = run_in(p, &["compare", "m.csv", "--metric", "peak_radial_n"]);
        assert_eq!(o.status.code(), Some(2), "{cell}: {}", text(&o));
        assert!(stderr(&o).contains(&want), "{cell}: {}", text(&o));
    }
    // `NA` and an empty cell are missing values, not errors.
    let body = rows
        .replacen("a,30,12\n", "a,30,NA\n", 1)
        .replacen("a,30,13\n", "a,30,\n", 1);
    std::fs::write(p.join("m.csv"), format!("{header}{body}")).unwrap();
    let o = run_in(
        p,
        &[
            "validate",
            "--measured",
            "m.csv",
            "--no-plots",
            "--no-history",
            "--json",
            "--no-search",
        ],
    );
    let e = stderr(&o);
    assert!(!e.contains("finite"), "{}", text(&o));
}

/// A `dump custom` text of `frames` snapshots of a 12 × 12 × 20 cube of particles.
fn cube_dump(frames: usize) -> String {
    let r = 2.5e-4;
    let mut s = String::new();
    for t in 0..frames {
        s.push_str(&format!(
            "ITEM: TIMESTEP\n{}\nITEM: NUMBER OF ATOMS\n{}\nITEM: BOX BOUNDS ff ff ff\n\
             -0.01 0.01\n-0.01 0.01\n-0.001 0.02\nITEM: ATOMS id type x y z radius\n",
            t * 100,
            12 * 12 * 20
        ));
        let mut id = 1;
        for k in 0..20 {
            for j in 0..12 {
                for i in 0..12 {
                    let dx = 1e-6 * t as f64;
                    s.push_str(&format!(
                        "{id} 1 {:e} {:e} {:e} {r:e}\n",
                        (i as f64 - 5.5) * 2.0 * r + dx,
                        (j as f64 - 5.5) * 2.0 * r,
                        k as f64 * 2.0 * r
                    ));
                    id += 1;
                }
            }
        }
    }
    s
}

/// Point 4: `render --timestep all` reads one snapshot at a time. Every snapshot of a
/// generated dump gives its rows, the same as rendering that time step alone; a snapshot with
/// a bad value further on is that snapshot's failed row (naming its line) after the rows of
/// the snapshots before it. (The memory figure is in docs/reliability.md.)
#[test]
fn render_timestep_all_streams_the_snapshots() {
    let d = tempfile::tempdir().unwrap();
    let p = d.path();
    std::fs::write(p.join("c.dump"), cube_dump(4)).unwrap();
    let o = run_in(
        p,
        &[
            "render",
            "c.dump",
            "--timestep",
            "all",
            "--azimuths",
            "0",
            "--out",
            "all.csv",
        ],
    );
    assert_ne!(o.status.code(), Some(101), "{}", text(&o));
    let all = Table::read_csv(&p.join("all.csv")).unwrap();
    let steps: Vec<&str> = all
        .rows
        .iter()
        .map(|r| r[all.col("timestep").unwrap()].as_str())
        .collect();
    for t in ["0", "100", "200", "300"] {
        assert!(steps.contains(&t), "{steps:?}");
        // The rows of one step equal those of rendering that step alone (but for the name).
        let out = format!("t{t}.csv");
        let o = run_in(
            p,
            &[
                "render",
                "c.dump",
                "--timestep",
                t,
                "--azimuths",
                "0",
                "--out",
                &out,
            ],
        );
        assert_ne!(o.status.code(), Some(101), "{}", text(&o));
        let one = Table::read_csv(&p.join(&out)).unwrap();
        let figs = |tb: &Table, i: usize| -> Vec<String> {
            [
                "ra_c_px",
                "particles",
                "piece",
                "status",
                "crop_x0",
                "crop_x1",
            ]
            .iter()
            .map(|c| tb.get(i, c).unwrap_or("").to_string())
            .collect()
        };
        let mine: Vec<Vec<String>> = (0..all.rows.len())
            .filter(|&i| steps[i] == t)
            .map(|i| figs(&all, i))
            .collect();
        let alone: Vec<Vec<String>> = (0..one.rows.len()).map(|i| figs(&one, i)).collect();
        assert_eq!(mine, alone, "timestep {t}");
    }
    // Snapshot 3 of 4 has a bad radius: snapshots 1 and 2 keep their rows, then a failed row.
    let text3 = cube_dump(4);
    let header = "ITEM: ATOMS id type x y z radius\n";
    let third = text3.match_indices(header).nth(2).unwrap().0 + header.len();
    let mut bad = text3.clone();
    let end = third + bad[third..].find('\n').unwrap();
    let line_no = bad[..third].matches('\n').count() + 1;
    bad.replace_range(third..end, "1 1 0 0 0 x");
    std::fs::write(p.join("bad.dump"), bad).unwrap();
    let o = run_in(
        p,
        &[
            "render",
            "bad.dump",
            "--timestep",
            "all",
            "--azimuths",
            "0",
            "--out",
            "bad.csv",
        ],
    );
    assert_eq!(o.status.code(), Some(1), "{}", text(&o));
    let t = Table::read_csv(&p.join("bad.csv")).unwrap();
    let st = t.col("status").unwrap();
    let last = t.rows.last().unwrap();
    assert_eq!(last[st], "failed");
    let e = &last[t.col("error").unwrap()];
    assert!(e.contains(&format!("bad.dump:{line_no}:")), "{e}");
    let ts = t.col("timestep").unwrap();
    let before: Vec<&str> = t.rows[..t.rows.len() - 1]
        .iter()
        .map(|r| r[ts].as_str())
        .collect();
    assert!(
        before.contains(&"0") && before.contains(&"100"),
        "{:?}",
        t.rows
    );
    assert!(
        !before.contains(&"200") && !before.contains(&"300"),
        "{:?}",
        t.rows
    );
}
