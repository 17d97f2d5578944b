//! Calibration of the bond strengths on a test's peak force — generic over the protocol: the
//! shear test's peak ([`super::shear::ForceTest`]) or the cut's peak resultant
//! ([`super::cut::CutTest`]), or any measurement a caller passes to [`calibrate_by`]. The strengths of all layer pairs are
//! scaled by one factor s (σc and τc jointly, or only one of them) and s is found by a
//! bracketing root find on ln(peak force) − ln(target) over ln s — secant steps until the
//! target is bracketed, then the Illinois variant of regula falsi — until the peak is within
//! the tolerance (the study's procedure: tune the bonds until the simulated failure force is
//! within 5 % of the bench's 27.82 N).

use std::path::Path;

use serde::{Deserialize, Serialize};

use super::cut::run_cut;
use super::driver::{RunOptions, RunStatus};
use super::scenario::Scenario;
use super::setup::{prepare, Test};
use super::shear::run;
use crate::error::{Error, Result};

/// What one calibration run measured.
#[derive(Debug, Clone, PartialEq)]
pub struct Measured {
    /// The peak force the calibration aims at, N.
    pub peak_n: f64,
    /// The loading body's travel at that peak, m (a tensile test: the elongation at the
    /// peak); NaN for a cut, whose path is not one travel.
    pub travel_at_peak_m: f64,
    /// A force test that ran to the end of its travel with its peak in the last
    /// [`AT_LIMIT_SHARE`] of it: nothing ruptured within the travel, so the "peak" is the
    /// force at the travel limit, not a strength. False for a cut.
    pub peak_at_travel_limit: bool,
    /// Wall-clock time of the run, s.
    pub wall_s: f64,
    /// How the run ended.
    pub status: RunStatus,
}

/// The last share of a force test's travel in which a peak counts as "at the travel limit"
/// ([`Measured::peak_at_travel_limit`]).
pub const AT_LIMIT_SHARE: f64 = 0.05;

/// Runs the test `sc` selects and measures its peak force: the shear test's peak of the
/// travel-averaged blade force, or the cut's peak resultant.
pub fn measure_peak(sc: &Scenario, base: &Path, threads: usize) -> Result<Measured> {
    let mut prep = prepare(sc, base)?;
    let mut opts = RunOptions::from_scenario(sc);
    opts.threads = threads;
    match prep.test {
        Test::Shear(_) | Test::Bend(_) | Test::Tension(_) | Test::Compression(_) => {
            let max_travel = prep.test.travel_limit().map_or(f64::INFINITY, |(t, _)| t);
            let r = run(&mut prep, opts)?;
            let end = r.samples.last().map_or(0.0, |s| s.travel_m);
            Ok(Measured {
                peak_n: r.peak_force_n,
                travel_at_peak_m: r.travel_at_peak_m,
                peak_at_travel_limit: end >= max_travel * (1.0 - 1e-6)
                    && r.travel_at_peak_m >= (1.0 - AT_LIMIT_SHARE) * max_travel,
                wall_s: r.run.wall_s,
                status: r.run.status,
            })
        }
        Test::Cut(_) => {
            let r = run_cut(&mut prep, opts)?;
            Ok(Measured {
                peak_n: r.peaks.resultant_n,
                travel_at_peak_m: f64::NAN,
                peak_at_travel_limit: false,
                wall_s: r.run.wall_s,
                status: r.run.status,
            })
        }
        Test::Free { .. } => Err(Error::param(
            "shear",
            "calibration needs a test with a measured force: a `[shear]`, `[bend]`, `[tension]`, `[compression]` or `[tool]` scenario",
        )),
    }
}

/// Which strengths the factor scales.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum Adjust {
    /// σc and τc together.
    #[default]
    Both,
    /// σc only.
    Normal,
    /// τc only.
    Shear,
}

/// Options of [`calibrate`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CalibrationOptions {
    /// Target peak force, N.
    pub target_n: f64,
    /// Relative tolerance (0.05 = ±5 %).
    pub tolerance: f64,
    /// Which strengths to scale.
    pub adjust: Adjust,
    /// Largest number of shear-test runs.
    pub max_runs: usize,
    /// Worker threads.
    pub threads: usize,
}

/// One calibration run.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Iteration {
    /// Run number (1-based).
    pub run: usize,
    /// Strength factor relative to the scenario's strengths.
    pub scale: f64,
    /// σc of each bond class (EL–EL, EL–IP, IP–IP, then `[[bonds.pairs]]`), Pa.
    pub normal_strength_pa: Vec<f64>,
    /// τc of each bond class, Pa.
    pub shear_strength_pa: Vec<f64>,
    /// Peak force, N.
    pub peak_n: f64,
    /// (peak − target) / target.
    pub error: f64,
    /// Wall-clock time of the run, s.
    pub wall_s: f64,
}

/// The outcome.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Calibration {
    /// Every run in order.
    pub iterations: Vec<Iteration>,
    /// The scenario with the calibrated strengths.
    #[serde(skip)]
    pub scenario: Scenario,
    /// Whether the last run is within tolerance.
    pub converged: bool,
}

impl Calibration {
    /// The last (best) run.
    pub fn last(&self) -> &Iteration {
        self.iterations.last().expect("at least one run")
    }
}

/// `sc` with its strengths scaled by `s` as `adjust` says.
pub fn scaled(sc: &Scenario, adjust: Adjust, s: f64) -> Scenario {
    let mut out = sc.clone();
    for p in out.bonds.params_mut() {
        if adjust != Adjust::Shear {
            p.normal_strength_pa *= s;
        }
        if adjust != Adjust::Normal {
            p.shear_strength_pa *= s;
        }
    }
    out
}

/// Runs the calibration on the peak force of the test `sc` selects ([`measure_peak`]);
/// `on_run` sees each run as it finishes.
pub fn calibrate(
    sc: &Scenario,
    base: &Path,
    o: &CalibrationOptions,
    on_run: &mut dyn FnMut(&Iteration),
) -> Result<Calibration> {
    if sc.shear.is_none()
        && sc.bend.is_none()
        && sc.tension.is_none()
        && sc.compression.is_none()
        && sc.tool.is_none()
    {
        return Err(Error::param(
            "shear",
            "calibration needs a test with a measured force: a `[shear]`, `[bend]`, `[tension]`, `[compression]` or `[tool]` scenario",
        ));
    }
    let threads = o.threads;
    calibrate_by(sc, o, on_run, &mut |trial| {
        measure_peak(trial, base, threads)
    })
}

/// The calibration loop over any measurement: `measure` runs a trial scenario (the strengths
/// scaled) and returns its peak force.
pub fn calibrate_by(
    sc: &Scenario,
    o: &CalibrationOptions,
    on_run: &mut dyn FnMut(&Iteration),
    measure: &mut dyn FnMut(&Scenario) -> Result<Measured>,
) -> Result<Calibration> {
    if !(o.target_n > 0.0 && o.target_n.is_finite()) {
        return Err(Error::param(
            "target_n",
            "must be a positive number of newtons",
        ));
    }
    if !(o.tolerance > 0.0 && o.tolerance < 1.0) {
        return Err(Error::param("tolerance", "must be in (0, 1)"));
    }
    let mut iterations: Vec<Iteration> = Vec::new();
    let mut eval = |s: f64, iterations: &mut Vec<Iteration>| -> Result<f64> {
        let trial = scaled(sc, o.adjust, s);
        let r = measure(&trial)?;
        if let Some(m) = r.status.failure() {
            return Err(Error::Sim(format!(
                "run {} (scale {s:.4}): {m}",
                iterations.len() + 1
            )));
        }
        if r.peak_n.is_nan() || r.peak_n <= 0.0 {
            return Err(Error::Sim("the test saw no force".into()));
        }
        let it = Iteration {
            run: iterations.len() + 1,
            scale: s,
            normal_strength_pa: trial
                .bonds
                .params()
                .iter()
                .map(|p| p.normal_strength_pa)
                .collect(),
            shear_strength_pa: trial
                .bonds
                .params()
                .iter()
                .map(|p| p.shear_strength_pa)
                .collect(),
            peak_n: r.peak_n,
            error: (r.peak_n - o.target_n) / o.target_n,
            wall_s: r.wall_s,
        };
        on_run(&it);
        iterations.push(it);
        Ok((r.peak_n / o.target_n).ln())
    };
    let within = |y: f64| (y.exp() - 1.0).abs() <= o.tolerance;
    // (x = ln s, y = ln F/target) pairs.
    let mut a = (0.0, eval(1.0, &mut iterations)?);
    let mut converged = within(a.1);
    if !converged && o.max_runs > 1 {
        // Proportional first guess (F ∝ s for a strength-controlled failure).
        let mut b = (-a.1, eval((-a.1).exp(), &mut iterations)?);
        converged = within(b.1);
        let mut side = 0i8;
        while !converged && iterations.len() < o.max_runs {
            let x = if a.1 * b.1 < 0.0 {
                // Bracketed: regula falsi.
                (a.0 * b.1 - b.0 * a.1) / (b.1 - a.1)
            } else {
                // Not yet: secant in log–log, slope kept sane, steps at most ×4.
                let mut k = (b.1 - a.1) / (b.0 - a.0);
                if !(k > 0.1 && k.is_finite()) {
                    k = 1.0;
                }
                b.0 + (-b.1 / k).clamp(-4f64.ln(), 4f64.ln())
            };
            let y = eval(x.exp(), &mut iterations)?;
            converged = within(y);
            if a.1 * b.1 < 0.0 {
                // Keep the bracket; Illinois: halve the stale end's y when it stays twice.
                if y * b.1 < 0.0 {
                    a = b;
                    b = (x, y);
                    side = 0;
                } else {
                    b = (x, y);
                    if side == 1 {
                        a.1 *= 0.5;
                    }
                    side = 1;
                }
            } else {
                a = b;
                b = (x, y);
            }
        }
    }
    let best = iterations.last().expect("at least one run").scale;
    Ok(Calibration {
        scenario: scaled(sc, o.adjust, best),
        iterations,
        converged,
    })
}

/// One test of a joint calibration: its scenario (its own fixture; the strengths are the
/// calibration's), the target peak force and which strengths it sets.
#[derive(Debug, Clone)]
pub struct JointTarget {
    /// A name for reports (the scenario file's).
    pub name: String,
    /// The test's scenario.
    pub scenario: Scenario,
    /// Target peak force, N.
    pub target_n: f64,
    /// The strengths this test calibrates (e.g. σc on the bending or tensile test, τc on the
    /// shear box).
    pub adjust: Adjust,
}

/// One round's calibration of one test.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct JointStep {
    /// Round (1-based).
    pub round: usize,
    /// The test's name.
    pub test: String,
    /// The test's runs in this round (the first is at the strengths the round started with).
    pub iterations: Vec<Iteration>,
}

/// The outcome of a joint calibration.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct JointCalibration {
    /// Every test's calibration, round by round.
    pub steps: Vec<JointStep>,
    /// Per test (in order): (name, peak at the final strengths, its relative error). When
    /// converged these are the last round's first runs, all at the final strengths.
    pub errors: Vec<(String, f64, f64)>,
    /// The strengths every test agrees with: the first test's scenario with them.
    #[serde(skip)]
    pub scenario: Scenario,
    /// Whether every test is within tolerance at the same strengths.
    pub converged: bool,
}

/// `dst` with the bond strengths of `src` (class by class).
pub fn with_strengths(dst: &Scenario, src: &Scenario) -> Scenario {
    let mut out = dst.clone();
    for (d, s) in out.bonds.params_mut().into_iter().zip(src.bonds.params()) {
        d.normal_strength_pa = s.normal_strength_pa;
        d.shear_strength_pa = s.shear_strength_pa;
    }
    out
}

/// Calibrates one set of bond strengths on several tests at once: round by round, each test in
/// turn tunes the strengths it names (its [`Adjust`]) to its target with the others held
/// ([`calibrate_by`]); the calibration has converged when, in a whole round, every test's first
/// run — at the strengths the previous tests left — is already within `tolerance`: then one
/// set of strengths meets every target. `measure(k, scenario)` runs test `k`.
pub fn calibrate_joint(
    targets: &[JointTarget],
    tolerance: f64,
    max_rounds: usize,
    max_runs_per_test: usize,
    on_run: &mut dyn FnMut(&str, usize, &Iteration),
    measure: &mut dyn FnMut(usize, &Scenario) -> Result<Measured>,
) -> Result<JointCalibration> {
    let first = targets
        .first()
        .ok_or_else(|| Error::param("config", "a joint calibration needs at least one test"))?;
    let classes = first.scenario.bonds.params().len();
    for t in targets {
        if t.scenario.bonds.params().len() != classes {
            return Err(Error::param(
                "config",
                format!(
                    "{}: its bond classes differ from {}'s ({} against {}); the tests of a joint calibration share one set of strengths",
                    t.name,
                    first.name,
                    t.scenario.bonds.params().len(),
                    classes
                ),
            ));
        }
    }
    let mut strengths = first.scenario.clone();
    // A test at strengths it already ran gives the same peak (runs are deterministic): the
    // confirming round reuses them instead of running them again.
    let mut seen: Vec<(usize, Vec<u64>, Measured)> = Vec::new();
    let key = |sc: &Scenario| -> Vec<u64> {
        sc.bonds
            .params()
            .iter()
            .flat_map(|p| {
                [
                    p.normal_strength_pa.to_bits(),
                    p.shear_strength_pa.to_bits(),
                ]
            })
            .collect()
    };
    let mut steps = Vec::new();
    let mut errors = Vec::new();
    let mut converged = false;
    for round in 1..=max_rounds.max(1) {
        errors.clear();
        let mut all_first_within = true;
        for (k, t) in targets.iter().enumerate() {
            let sc = with_strengths(&t.scenario, &strengths);
            let o = CalibrationOptions {
                target_n: t.target_n,
                tolerance,
                adjust: t.adjust,
                max_runs: max_runs_per_test,
                threads: 1,
            };
            let c = calibrate_by(
                &sc,
                &o,
                &mut |it| on_run(&t.name, round, it),
                &mut |trial| {
                    let kb = key(trial);
                    if let Some((_, _, m)) = seen.iter().find(|(j, b, _)| *j == k && *b == kb) {
                        // Reused: it took no time now.
                        return Ok(Measured {
                            wall_s: 0.0,
                            ..m.clone()
                        });
                    }
                    let m = measure(k, trial)?;
                    seen.push((k, kb, m.clone()));
                    Ok(m)
                },
            )?;
            let first_run = &c.iterations[0];
            all_first_within &= first_run.error.abs() <= tolerance;
            errors.push((t.name.clone(), first_run.peak_n, first_run.error));
            strengths = with_strengths(&strengths, &c.scenario);
            steps.push(JointStep {
                round,
                test: t.name.clone(),
                iterations: c.iterations,
            });
        }
        if all_first_within {
            converged = true;
            break;
        }
    }
    Ok(JointCalibration {
        steps,
        errors,
        scenario: strengths,
        converged,
    })
}

/// The scenario file's text with the bond strengths replaced by `sc`'s (comments and layout
/// kept; missing keys added).
pub fn rewrite_strengths(text: &str, sc: &Scenario, path: &Path) -> Result<String> {
    let mut doc: toml_edit::DocumentMut = text
        .parse()
        .map_err(|e: toml_edit::TomlError| Error::parse(path, None, e.message().to_string()))?;
    let keys = ["el_el", "el_ip", "ip_ip"];
    let bonds = doc
        .entry("bonds")
        .or_insert_with(toml_edit::table)
        .as_table_like_mut()
        .ok_or_else(|| Error::parse(path, None, "`bonds` is not a table"))?;
    for (k, p) in keys.iter().zip(sc.bonds.params()) {
        let t = bonds
            .entry(k)
            .or_insert(toml_edit::table())
            .as_table_like_mut()
            .ok_or_else(|| Error::parse(path, None, format!("`bonds.{k}` is not a table")))?;
        t.insert(
            "normal_strength_pa",
            toml_edit::value(round_sig(p.normal_strength_pa)),
        );
        t.insert(
            "shear_strength_pa",
            toml_edit::value(round_sig(p.shear_strength_pa)),
        );
    }
    if !sc.bonds.pairs.is_empty() {
        let pairs = bonds
            .get_mut("pairs")
            .and_then(|p| p.as_array_of_tables_mut())
            .ok_or_else(|| Error::parse(path, None, "`bonds.pairs` is not an array of tables"))?;
        for (k, (t, p)) in pairs.iter_mut().zip(&sc.bonds.pairs).enumerate() {
            let params = t
                .entry("params")
                .or_insert(toml_edit::table())
                .as_table_like_mut()
                .ok_or_else(|| {
                    Error::parse(
                        path,
                        None,
                        format!("`bonds.pairs[{k}].params` is not a table"),
                    )
                })?;
            params.insert(
                "normal_strength_pa",
                toml_edit::value(round_sig(p.params.normal_strength_pa)),
            );
            params.insert(
                "shear_strength_pa",
                toml_edit::value(round_sig(p.params.shear_strength_pa)),
            );
        }
    }
    Ok(doc.to_string())
}

/// Four significant digits: the calibration's precision, not the float's.
fn round_sig(v: f64) -> f64 {
    if v == 0.0 {
        return 0.0;
    }
    let e = v.abs().log10().floor() as i32 - 3;
    let m = 10f64.powi(e);
    (v / m).round() * m
}

#[cfg(test)]
mod tests {

    /// Two tests sharing σc and τc, each peak a mix of both (a bending-like test mostly σc, a
    /// shear-like one mostly τc): the joint calibration finds the one pair that meets both
    /// targets, by hand 10σ + 2τ = 30 and σ + 8τ = 20 (σ, τ the strengths in MPa): σ = 200/78,
    /// τ = 170/78.
    #[test]
    fn a_joint_calibration_meets_two_targets_with_one_set_of_strengths() {
        let mut sc = Scenario::default();
        for p in sc.bonds.params_mut() {
            p.normal_strength_pa = 1.0e6;
            p.shear_strength_pa = 1.0e6;
        }
        let targets = [
            JointTarget {
                name: "bend".into(),
                scenario: sc.clone(),
                target_n: 30.0,
                adjust: Adjust::Normal,
            },
            JointTarget {
                name: "shear".into(),
                scenario: sc.clone(),
                target_n: 20.0,
                adjust: Adjust::Shear,
            },
        ];
        let mut runs = 0;
        let c = calibrate_joint(
            &targets,
            0.01,
            20,
            10,
            &mut |_, _, _| {},
            &mut |k, trial| {
                runs += 1;
                let p = trial.bonds.params()[0];
                let (s, t) = (p.normal_strength_pa / 1e6, p.shear_strength_pa / 1e6);
                let peak = if k == 0 {
                    10.0 * s + 2.0 * t
                } else {
                    s + 8.0 * t
                };
                Ok(Measured {
                    peak_n: peak,
                    travel_at_peak_m: f64::NAN,
                    peak_at_travel_limit: false,
                    wall_s: 0.0,
                    status: RunStatus::Completed,
                })
            },
        )
        .unwrap();
        assert!(c.converged, "{:?}", c.errors);
        for (_, _, e) in &c.errors {
            assert!(e.abs() <= 0.01, "{:?}", c.errors);
        }
        let p = c.scenario.bonds.params()[0];
        let (s, t) = (p.normal_strength_pa / 1e6, p.shear_strength_pa / 1e6);
        assert!((s - 200.0 / 78.0).abs() < 0.03 * 200.0 / 78.0, "σ {s}");
        assert!((t - 170.0 / 78.0).abs() < 0.03 * 170.0 / 78.0, "τ {t}");
        // Every class carries the same strengths (the scale applies to all).
        for q in c.scenario.bonds.params() {
            assert_eq!(q.normal_strength_pa, p.normal_strength_pa);
        }
        assert!(runs < 40, "{runs} runs");
        // No test ran twice at the same strengths (the confirming round reuses its runs).
        let distinct: usize = c.steps.iter().map(|st| st.iterations.len()).sum();
        assert!(runs < distinct, "{runs} runs for {distinct} iterations");
    }

    use super::*;

    #[test]
    fn rewrite_keeps_comments_and_sets_strengths() {
        let text = "# stalk\n[shear]\n[bonds]\n# EL\n[bonds.el_el]\nnormal_strength_pa = 1.0e6 # old\n[[bonds.pairs]]\nmaterials = [\"el1\", \"el1\"]\n";
        let mut sc = Scenario::default();
        sc.bonds.el_el.normal_strength_pa = 2.5e6;
        // A class of its own for EL1–EL1 bonds is rewritten too.
        sc.bonds.pairs.push(crate::experiment::BondPairConfig {
            materials: ["el1".into(), "el1".into()],
            params: crate::sim::BondParams {
                shear_strength_pa: 7.5e5,
                ..Default::default()
            },
        });
        let out = rewrite_strengths(text, &sc, Path::new("x.toml")).unwrap();
        assert!(out.contains("# stalk") && out.contains("# EL"), "{out}");
        let back = Scenario::parse(Path::new("x.toml"), &out).unwrap();
        assert_eq!(back.bonds.el_el.normal_strength_pa, 2.5e6);
        assert_eq!(back.bonds.pairs[0].params.shear_strength_pa, 7.5e5);
        assert_eq!(
            back.bonds.ip_ip.shear_strength_pa,
            sc.bonds.ip_ip.shear_strength_pa
        );
    }
}
