//! The cutting test on a small stalk (fixtures/scenarios/cut_small.toml, 327 spheres, a few
//! seconds per cut): a complete cut separates the stalk, the force curve rises, peaks and
//! drops, a large blade edge angle gives a higher radial peak than a small one, results are
//! byte-identical at 1 and 2 threads; the sweep from the CLI (results, figures, resume), tool
//! export and STL import, the shipped scenarios and bad input.

use std::path::{Path, PathBuf};

use cutface::experiment;
use cutface::experiment::cut::{self, CaseOptions};
use cutface::experiment::sweep::set_parameter;
use cutface::experiment::{RunOptions, Scenario, ScenarioFile};
use cutface::sim;

use crate::util;

fn scenarios() -> PathBuf {
    util::fixtures().join("scenarios")
}

fn small() -> ScenarioFile {
    ScenarioFile::load(&scenarios().join("cut_small.toml")).expect("cut_small.toml")
}

fn with_angle(sc: &Scenario, a: f64) -> Scenario {
    set_parameter(sc, "tool.blade_angle_deg", a).unwrap()
}

/// Runs a cut of `sc` and returns the system at the end and the result.
fn cut_run(
    sc: &Scenario,
    threads: usize,
) -> (sim::System, experiment::CutResult, experiment::CutFixture) {
    let mut prep = experiment::prepare(sc, &scenarios()).unwrap();
    let experiment::Test::Cut(fx) = prep.test else {
        panic!("a cut")
    };
    let mut o = RunOptions::from_scenario(sc);
    o.threads = threads;
    let r = experiment::run_cut(&mut prep, o).unwrap();
    assert_eq!(r.run.status, experiment::RunStatus::Completed);
    (prep.system, r, fx)
}

#[test]
fn a_complete_cut_separates_the_stalk_at_the_blade() {
    // The small stalk (6 mm, clamped over 0.6 mm at both ends) with the calibrated bonds is cut
    // through at the blade by a large edge angle; smaller angles bend it until it tears at a
    // clamp (docs/cutting.md, "Against the study").
    let sf = small();
    let (sys, r, _fx) = cut_run(&with_angle(&sf.scenario, 75.0), 2);
    // Checked independently of the classifier: no chain of intact bonds joins a particle of
    // the root clamp to one of the top clamp (union–find over the intact bonds).
    let p = &sys.particles;
    let mut parent: Vec<usize> = (0..p.len()).collect();
    fn find(parent: &mut [usize], mut i: usize) -> usize {
        while parent[i] != i {
            parent[i] = parent[parent[i]];
            i = parent[i];
        }
        i
    }
    for (l, s) in sys.bonds.links.iter().zip(sys.bonds.state.iter()) {
        if s.intact {
            let (a, b) = (
                find(&mut parent, l.i as usize),
                find(&mut parent, l.j as usize),
            );
            parent[a] = b;
        }
    }
    let zmid = p.pos.iter().map(|x| x.z).sum::<f64>() / p.len() as f64;
    let lost: std::collections::HashSet<usize> = sys.lost.iter().map(|id| id.idx()).collect();
    let clamp = |low: bool| -> Vec<usize> {
        (0..p.len())
            .filter(|&i| p.fixed[i] && !lost.contains(&i) && (p.pos[i].z < zmid) == low)
            .collect()
    };
    let (lo, hi) = (clamp(true), clamp(false));
    assert!(!lo.is_empty() && !hi.is_empty());
    let roots: std::collections::HashSet<usize> =
        lo.iter().map(|&i| find(&mut parent, i)).collect();
    assert!(
        hi.iter().all(|&i| !roots.contains(&find(&mut parent, i))),
        "an intact chain of bonds still joins the two clamps"
    );
    assert!(r.fracture.separated);
    assert_eq!(r.fracture.mode.name(), "blade_shear", "{:?}", r.fracture);
    assert!(r.fracture.separating_blade_frac >= 0.6, "{:?}", r.fracture);
    assert!(r.separated_at_s.is_some());
    assert!(r.run.bonds_broken > 0 && r.energy_j > 0.0);
}

#[test]
fn the_force_curve_rises_peaks_and_drops() {
    let sf = small();
    let (_, r, fx) = cut_run(&with_angle(&sf.scenario, 25.0), 2);
    let s = &r.samples;
    let pk = r.peaks.resultant_n;
    assert!(pk > 1.0, "peak {pk} N");
    // Nothing before the tool arrives; contact at the planned time (to a few samples).
    assert!(s
        .iter()
        .take_while(|x| x.time_s < fx.sweep.contact_s)
        .all(|x| x.resultant_n == 0.0));
    assert!(
        (r.peaks.contact_s - fx.sweep.contact_s).abs() < 1.5e-4,
        "{:?} vs {:?}",
        r.peaks,
        fx.sweep
    );
    // Rise: the force a fifth of the way to the peak is well below it.
    let t_rise = r.peaks.contact_s + 0.2 * r.peaks.time_to_peak_s;
    let early = s.iter().find(|x| x.time_s >= t_rise).unwrap();
    assert!(
        early.resultant_n < 0.6 * pk,
        "{} vs peak {pk}",
        early.resultant_n
    );
    // Peak inside the run, then a drop to a residual below half the peak.
    assert!(r.peaks.time_to_peak_s > 0.0 && r.peaks.time_of_peak_s < r.run.simulated_s);
    let tail: Vec<f64> = s.iter().rev().take(10).map(|x| x.resultant_n).collect();
    let residual = tail.iter().sum::<f64>() / tail.len() as f64;
    assert!(residual < 0.5 * pk, "residual {residual} vs peak {pk}");
    // Energy is the integral of the tool's power.
    let e: f64 = s
        .windows(2)
        .map(|w| w[1].power_w * (w[1].time_s - w[0].time_s))
        .sum::<f64>()
        + s[0].power_w * s[0].time_s;
    assert!((e - r.energy_j).abs() < 1e-9 * r.energy_j.max(1e-12));
}

#[test]
fn a_large_edge_angle_gives_a_higher_radial_peak_than_a_small_one() {
    let sf = small();
    let (_, sharp, _) = cut_run(&with_angle(&sf.scenario, 10.0), 2);
    let (_, blunt, _) = cut_run(&with_angle(&sf.scenario, 70.0), 2);
    assert!(
        blunt.peaks.radial_n > 1.3 * sharp.peaks.radial_n,
        "radial peak at 70°: {} N, at 10°: {} N",
        blunt.peaks.radial_n,
        sharp.peaks.radial_n
    );
}

fn read(p: &Path) -> Vec<u8> {
    std::fs::read(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

#[test]
fn a_cut_gives_the_same_bytes_at_one_and_two_threads() {
    let sf = small();
    let d = tempfile::tempdir().unwrap();
    let cond = cut::conditions(&sf.scenario);
    for (t, sub) in [(1, "t1"), (2, "t2")] {
        cut::run_case(
            &sf.scenario,
            &sf.base_dir(),
            &d.path().join(sub),
            "same",
            &cond,
            CaseOptions {
                threads: t,
                section: cutface::section::Params::default(),
                progress: None,
            },
        )
        .unwrap();
    }
    for f in [
        "force.csv",
        "broken_bonds.csv",
        "scores.csv",
        "particles.dump",
        "bonds.dump",
        "faces/same_min_az000.png",
    ] {
        assert!(
            read(&d.path().join("t1").join(f)) == read(&d.path().join("t2").join(f)),
            "{f} differs between 1 and 2 threads"
        );
    }
    // The energy budget too (summary.json also holds the timings, so compare its budget).
    let budget = |sub: &str| -> serde_json::Value {
        let text = std::fs::read_to_string(d.path().join(sub).join("summary.json")).unwrap();
        let v: serde_json::Value = serde_json::from_str(&text).unwrap();
        v["result"]["budget"].clone()
    };
    assert!(budget("t1").is_object(), "{}", budget("t1"));
    assert_eq!(budget("t1"), budget("t2"), "the energy budget differs");
}

#[test]
fn simulate_sweeps_the_blade_angle_writes_tables_and_figures_and_resumes() {
    let d = tempfile::tempdir().unwrap();
    let cfg = scenarios().join("cut_small.toml");
    let cfg = cfg.to_str().unwrap();
    let args = [&sweep_20_60(cfg)[..], &["--progress-every", "0"]].concat();
    let o = util::run_in(d.path(), &args);
    assert!(o.status.success(), "{}", util::text(&o));
    // Each running cut reports its progress on stderr, named (every force sample with
    // --progress-every 0): the simulated time, the force so far and an ETA.
    let err = String::from_utf8_lossy(&o.stderr);
    for r in [
        "cut_small__blade_angle_deg_20",
        "cut_small__blade_angle_deg_60",
    ] {
        util::progress_lines(&err, &format!("progress: {r}: t = "), 10);
    }
    let out = d.path().join("sw");
    let t = cutface::table::Table::read_csv(&out.join("results.csv")).unwrap();
    assert_eq!(t.rows.len(), 2);
    for c in [
        "run",
        "tool",
        "blade_angle_deg",
        "rpm",
        "feed_m_s",
        "peak_radial_n",
        "peak_tangential_n",
        "peak_resultant_n",
        "time_to_peak_s",
        "energy_j",
        "fracture_mode",
        "floating_particles",
        "ra_c_um",
        "status",
    ] {
        t.require(c).unwrap();
    }
    assert_eq!(t.get(0, "blade_angle_deg"), Some("20"));
    assert_eq!(t.get(1, "blade_angle_deg"), Some("60"));
    assert!(t
        .f64_column("peak_resultant_n")
        .unwrap()
        .iter()
        .all(|v| v.unwrap() > 0.0));
    // The faces through the scores pipeline: source = dem, ra_c in µm, the failure modes.
    let s = cutface::table::Table::read_csv(&out.join("scores.csv")).unwrap();
    assert_eq!(s.rows.len(), 4, "2 runs × 2 azimuths");
    for c in [
        "ra_c_um",
        "h1_tip_breakage",
        "h2_incomplete",
        "h3_oblique",
        "blade_angle_deg",
        "loose_particles",
    ] {
        s.require(c).unwrap();
    }
    // Every face is a DEM row; a face the section checks cannot stand behind (at 20° this
    // small stalk tears at a clamp and its ragged face runs into the crop's top) is failed
    // with its qc reason, never reported as ok.
    for k in 0..4 {
        assert_eq!(s.get(k, "source"), Some("dem"));
        let ok = s.get(k, "status") == Some("ok");
        let qc_failed = s.get(k, "error").is_some_and(|e| e.contains("qc failed"));
        assert!(ok || qc_failed, "{:?}", s.rows[k]);
    }
    assert!(
        (0..4).any(|k| s.get(k, "status") == Some("ok")),
        "the 60° faces score"
    );
    for f in ["force_curves.png", "peak_forces.png", "face_ra_c.png"] {
        let img = image::open(out.join(f)).unwrap();
        assert!(img.width() > 500);
    }
    for r in [
        "cut_small__blade_angle_deg_20",
        "cut_small__blade_angle_deg_60",
    ] {
        for f in [
            "result.json",
            "force.csv",
            "summary.json",
            "broken_bonds.csv",
            "scores.csv",
        ] {
            assert!(out.join("runs").join(r).join(f).is_file(), "{r}/{f}");
        }
    }
    // Again: both runs are finished, so nothing runs and the tables come out the same.
    let before = read(&out.join("results.csv"));
    let o = util::run_in(d.path(), &args);
    assert!(o.status.success(), "{}", util::text(&o));
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(err.matches("skipped").count(), 2, "{err}");
    assert!(read(&out.join("results.csv")) == before);
    // The forces table can be read by the forces/validate tools' column names.
    let f =
        cutface::table::Table::read_csv(&out.join("runs/cut_small__blade_angle_deg_20/force.csv"))
            .unwrap();
    for c in [
        "time_s",
        "radial_n",
        "tangential_n",
        "resultant_n",
        "torque_nm",
    ] {
        f.require(c).unwrap();
    }
}

#[test]
fn tool_export_writes_stl_that_reads_back_and_an_stl_tool_cuts() {
    let d = tempfile::tempdir().unwrap();
    let o = util::run_in(d.path(), &["tool", "--export", "m.stl"]);
    assert!(o.status.success(), "{}", util::text(&o));
    let tris = experiment::cut::tool::read_stl(&d.path().join("m.stl")).unwrap();
    let r = tris
        .iter()
        .flat_map(|t| t.iter())
        .map(|v| (v.x * v.x + v.y * v.y).sqrt())
        .fold(0.0, f64::max);
    assert!((r - 75.0).abs() < 1e-3, "tip circle radius {r} mm");
    let o = util::run_in(
        d.path(),
        &[
            "tool",
            "--kind",
            "conventional",
            "--export",
            "c.stl",
            "--ascii",
            "--unit",
            "m",
        ],
    );
    assert!(o.status.success(), "{}", util::text(&o));
    assert!(std::fs::read_to_string(d.path().join("c.stl"))
        .unwrap()
        .starts_with("solid"));
    let cfg = scenarios().join("cut_small.toml");
    let o = util::run_in(
        d.path(),
        &[
            "tool",
            "--config",
            cfg.to_str().unwrap(),
            "--set",
            "blade_angle_deg=50",
            "--export",
            "s.stl",
            "--pose",
            "start",
        ],
    );
    assert!(o.status.success(), "{}", util::text(&o));
    assert!(String::from_utf8_lossy(&o.stdout).contains("blade edge angle 50°"));
    let o = util::run_in(
        d.path(),
        &["tool", "--set", "no_such=1", "--export", "x.stl"],
    );
    assert_eq!(o.status.code(), Some(2), "{}", util::text(&o));

    // The modular tool as an STL file (mm), placed like the parametric one, cuts the stalk too.
    let sf = small();
    let o = util::run_in(
        d.path(),
        &[
            "tool",
            "--export",
            "tool_mm.stl",
            "--set",
            "blade_angle_deg=25",
        ],
    );
    assert!(o.status.success(), "{}", util::text(&o));
    let stl_scenario = cut::DEMO_SCENARIO
        .replace(
            "kind = \"modular\"\nblade_angle_deg = 30.0",
            &format!(
                "kind = \"stl\"\nfile = \"{}\"\nscale = 1e-3",
                d.path().join("tool_mm.stl").display()
            ),
        )
        .replace("[cut]\n", "[cut]\nstart_position_m = [-0.065, 0.0]\n");
    assert!(stl_scenario.contains("kind = \"stl\""));
    let sc = Scenario::parse(Path::new("stl.toml"), &stl_scenario).unwrap();
    let (_, stl, _) = cut_run(&sc, 2);
    let (_, par, _) = cut_run(&with_angle(&sf.scenario, 25.0), 2);
    assert!(stl.fracture.separated);
    let rel = (stl.peaks.resultant_n - par.peaks.resultant_n).abs() / par.peaks.resultant_n;
    assert!(
        rel < 0.25,
        "STL {} N vs parametric {} N",
        stl.peaks.resultant_n,
        par.peaks.resultant_n
    );
}

#[test]
fn the_cut_scenarios_use_the_calibrated_shear_model() {
    let shear = ScenarioFile::load(&scenarios().join("shear.toml"))
        .unwrap()
        .scenario;
    for f in ["cut.toml", "cut_conventional.toml"] {
        let sc = ScenarioFile::load(&scenarios().join(f)).unwrap().scenario;
        assert_eq!(sc.simulation, shear.simulation, "{f} [simulation]");
        assert_eq!(sc.stalk, shear.stalk, "{f} [stalk]");
        assert_eq!(sc.materials, shear.materials, "{f} [materials]");
        assert_eq!(sc.bonds, shear.bonds, "{f} [bonds]");
        assert_eq!(sc.clamps, shear.clamps, "{f} [clamps]");
        let c = sc.cut.clone().unwrap();
        assert_eq!(
            (c.rpm, c.feed_m_s),
            (300.0, 0.3),
            "{f}: the study's 300 rpm, 0.3 m/s"
        );
        // The planned run is short enough for the benchmark: the tool sweeps the stalk in
        // milliseconds, not the whole max time.
        let prep = experiment::prepare(&sc, &scenarios()).unwrap();
        assert_eq!(prep.system.particles.len(), 4471);
        let experiment::Test::Cut(fx) = prep.test else {
            panic!()
        };
        assert!(
            fx.sweep.swept_s.is_some() && fx.end_time_s < 0.025,
            "{f}: {:?}",
            fx.sweep
        );
    }
}

#[test]
fn the_demo_cut_prints_peaks_and_ra_c() {
    let d = tempfile::tempdir().unwrap();
    let text = cut::demo_cut(d.path()).unwrap();
    assert!(
        text.contains("peak radial") && text.contains("Ra_c") && text.contains("fracture"),
        "{text}"
    );
    assert!(d.path().join("scores.csv").is_file());
}

fn parse_err(text: &str) -> String {
    Scenario::parse(Path::new("bad.toml"), text)
        .unwrap_err()
        .to_string()
}

#[test]
fn bad_cut_input_is_refused_with_a_clear_message() {
    let base = cut::DEMO_SCENARIO;
    let e = parse_err("[cut]\nrpm = 300.0\n");
    assert!(
        e.contains("bad.toml") && e.contains("`cut`") && e.contains("[tool]"),
        "{e}"
    );
    let e = parse_err(&base.replace(
        "blade_angle_deg = 30.0",
        "blade_angle_deg = 30.0\nblade_colour = 1",
    ));
    assert!(e.contains("bad.toml") && e.contains("blade_colour"), "{e}");
    let e = parse_err(&base.replace("kind = \"modular\"", "kind = \"laser\""));
    assert!(e.contains("laser"), "{e}");
    let e = parse_err(&base.replace("blade_angle_deg = 30.0", "blade_angle_deg = 85.0"));
    assert!(e.contains("tool.blade_angle_deg"), "{e}");
    let e = parse_err(&base.replace("rpm = 300.0", "rpm = -3.0"));
    assert!(e.contains("cut.rpm"), "{e}");
    let e = parse_err(&format!("{base}\n[shear]\nblade_speed_m_s = 0.1\n"));
    assert!(e.contains("not both"), "{e}");
    // Blade outside the free span.
    let sc = Scenario::parse(
        Path::new("x.toml"),
        &base.replace("tip_clearance_m = 2.5e-3", "tip_clearance_m = 5.5e-3"),
    )
    .unwrap();
    let e = experiment::prepare(&sc, &scenarios())
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("tool.tip_clearance_m") && e.contains("between the clamps"),
        "{e}"
    );
    // An STL tool needs a start position; a missing file names the file.
    let stl = base.replace(
        "kind = \"modular\"\nblade_angle_deg = 30.0",
        "kind = \"stl\"\nfile = \"nope.stl\"",
    );
    let sc = Scenario::parse(Path::new("x.toml"), &stl).unwrap();
    let e = experiment::prepare(&sc, &scenarios())
        .unwrap_err()
        .to_string();
    assert!(e.contains("nope.stl"), "{e}");
    // From the CLI: a sweep of an unknown parameter, a bad range.
    let d = tempfile::tempdir().unwrap();
    let cfg = scenarios().join("cut_small.toml");
    for (sweep, msg) in [
        ("no_such=1:2:1", "no_such"),
        ("blade_angle_deg=75:10:5", "STOP"),
    ] {
        let o = util::run_in(
            d.path(),
            &[
                "simulate",
                "--config",
                cfg.to_str().unwrap(),
                "--sweep",
                sweep,
                "--out",
                "x",
            ],
        );
        assert_eq!(o.status.code(), Some(2), "{}", util::text(&o));
        assert!(
            String::from_utf8_lossy(&o.stderr).contains(msg),
            "{}",
            util::text(&o)
        );
    }
}

/// The small stalk's cut at 20° and 60° into `sw/`: the sweep of the resume test and the one
/// the failure tests block.
fn sweep_20_60(cfg: &str) -> [&str; 7] {
    [
        "simulate",
        "--config",
        cfg,
        "--sweep",
        "blade_angle_deg=20,60",
        "--out",
        "sw",
    ]
}

/// A sweep whose every run fails still writes tables that read back: the results with each
/// run's error, and a scores table with its header and no rows (it was once written as `""`,
/// which the table reader refuses).
#[test]
fn a_sweep_whose_runs_all_fail_writes_tables_that_read_back() {
    let d = tempfile::tempdir().unwrap();
    let cfg = scenarios().join("cut_small.toml");
    std::fs::create_dir_all(d.path().join("sw/runs")).unwrap();
    for a in [20, 60] {
        let blocker = d
            .path()
            .join(format!("sw/runs/cut_small__blade_angle_deg_{a}"));
        std::fs::write(&blocker, "not a folder").unwrap();
    }
    let o = util::run_in(d.path(), &sweep_20_60(cfg.to_str().unwrap()));
    assert_eq!(o.status.code(), Some(1), "{}", util::text(&o));
    let t = cutface::table::Table::read_csv(&d.path().join("sw/results.csv")).unwrap();
    assert_eq!(t.rows.len(), 2);
    assert!((0..2).all(|k| t.get(k, "status") == Some("failed")));
    let s = cutface::table::Table::read_csv(&d.path().join("sw/scores.csv")).unwrap();
    assert_eq!(s.rows.len(), 0);
    assert_eq!(s.columns, vec!["sample".to_string()]);
    for f in ["summary.csv", "timings.csv"] {
        cutface::table::Table::read_csv(&d.path().join("sw").join(f))
            .unwrap_or_else(|e| panic!("{f}: {e}"));
    }
}

/// A run that fails (here: its output folder cannot be made, a file is in the way) is reported
/// in the results table as failed with its error; the other runs finish and the exit status
/// is 1. Run again once the obstacle is gone, only the failed run is redone.
#[test]
fn a_failed_run_in_a_sweep_is_reported_and_the_others_finish() {
    let d = tempfile::tempdir().unwrap();
    let cfg = scenarios().join("cut_small.toml");
    let args = sweep_20_60(cfg.to_str().unwrap());
    std::fs::create_dir_all(d.path().join("sw/runs")).unwrap();
    let blocker = d.path().join("sw/runs/cut_small__blade_angle_deg_60");
    std::fs::write(&blocker, "not a folder").unwrap();
    let o = util::run_in(d.path(), &args);
    assert_eq!(o.status.code(), Some(1), "{}", util::text(&o));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("cut_small__blade_angle_deg_60: FAILED"),
        "{err}"
    );
    let t = cutface::table::Table::read_csv(&d.path().join("sw/results.csv")).unwrap();
    assert_eq!(t.rows.len(), 2);
    assert_eq!(t.get(0, "status"), Some("ok"));
    assert!(
        t.get(0, "peak_resultant_n")
            .unwrap()
            .parse::<f64>()
            .unwrap()
            > 0.0
    );
    assert_eq!(t.get(1, "status"), Some("failed"));
    assert!(t.get(1, "error").unwrap().contains("blade_angle_deg_60"));
    std::fs::remove_file(&blocker).unwrap();
    let o = util::run_in(d.path(), &args);
    assert!(o.status.success(), "{}", util::text(&o));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("cut_small__blade_angle_deg_20 (finished earlier, skipped)"),
        "{err}"
    );
    let t = cutface::table::Table::read_csv(&d.path().join("sw/results.csv")).unwrap();
    assert_eq!(t.get(1, "status"), Some("ok"));
}

/// The cut's energy budget closes: with the dashpots off and no friction between spheres (the
/// two sinks it does not count), the tool's work is the sum of what it lists — sliding at the
/// tool, bond fracture, local damping, and the kinetic and elastic energy gained — to 1 % (the
/// tool's work is integrated from interval-mean reactions). Measured 0.2 % (stop 29).
#[test]
fn the_cut_energy_budget_adds_up_to_the_tools_work() {
    let text = std::fs::read_to_string(scenarios().join("cut_small.toml")).unwrap();
    let text = text.replace(
        "local_damping = 0.7",
        "local_damping = 0.7\nviscous_damping = false",
    ) + "\n[[contacts.pairs]]\nmaterials = [\"tissue\", \"tissue\"]\nparams = { friction = 0.0 }\n";
    let sc = Scenario::parse(&scenarios().join("cut_small.toml"), &text).unwrap();
    assert!(!sc.simulation.viscous_damping);
    let (_, r, _) = cut_run(&sc, 2);
    let b = r.budget;
    assert_eq!(b.tool_j, r.energy_j);
    for (name, part) in [
        ("sliding at the tool", b.friction_j),
        ("fracture", b.fracture_j),
        ("damping", b.damping_j),
        ("elastic", b.elastic_j),
    ] {
        assert!(part > 0.02 * b.tool_j, "{name}: {part} J of {b:?}");
    }
    assert!(
        b.rest_j().abs() < 0.01 * b.tool_j,
        "unaccounted {} J of {} J: {b:?}",
        b.rest_j(),
        b.tool_j
    );
}
