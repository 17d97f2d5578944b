//! The walkthrough: the research loop on the shipped data (a forces table with hidden
//! effects): the baseline error, where it fails, the ranking of candidate effects, adding the
//! top one, and the error falling to the noise level, with the history plotted.

use super::data::{Dataset, Roles};
use super::history;
use super::plots::save_plots;
use super::report::{num, pval};
use super::workbench::{validate, Options};
use crate::error::Result;
use crate::model::{parse_effects_toml, ModelSpec};
use crate::table::{write_atomic, Table};
use std::fmt::Write;
use std::path::Path;

/// The shipped data (`fixtures/validate/`), embedded so the walkthrough runs anywhere.
pub const BENCH_CSV: &str = include_str!("../../fixtures/validate/bench.csv");
/// The shipped model file.
pub const MODEL_TOML: &str = include_str!("../../fixtures/validate/model.toml");
/// The shipped user effects file.
pub const EFFECTS_TOML: &str = include_str!("../../fixtures/validate/effects.toml");

/// Runs the loop on the shipped data in `out_dir` (the data files are written there too, so
/// the printed commands can be repeated) and returns the printed report. At most three
/// effects are added, each the top-ranked supported candidate of the run before.
pub fn walkthrough(out_dir: &Path) -> Result<String> {
    let bench = out_dir.join("bench.csv");
    let model = out_dir.join("model.toml");
    let effects = out_dir.join("effects.toml");
    write_atomic(&bench, BENCH_CSV.as_bytes())?;
    write_atomic(&model, MODEL_TOML.as_bytes())?;
    write_atomic(&effects, EFFECTS_TOML.as_bytes())?;
    let hist = out_dir.join("history.jsonl");
    if hist.exists() {
        std::fs::remove_file(&hist).map_err(|e| crate::Error::io(&hist, e))?;
    }
    let table = Table::parse_csv(&bench, BENCH_CSV.as_bytes())?;
    let data = Dataset::from_table(&table, &Roles::default())?;
    let mut spec = ModelSpec::parse(MODEL_TOML, &model)?;
    spec.add_user_effects(parse_effects_toml(EFFECTS_TOML, &effects)?)?;
    let mut s = String::new();
    let _ = writeln!(
        s,
        "== validation walkthrough: the analytic model (Eq. 1–5) against bench forces with hidden effects ==\n"
    );
    let mut with: Vec<String> = Vec::new();
    let mut prev = f64::NAN;
    for step in 1..=4 {
        let cmd = format!(
            "cutface validate --measured bench.csv --model model.toml --effects effects.toml{} --out .",
            with.iter().map(|w| format!(" --with {w}")).collect::<String>()
        );
        let opts = Options {
            with: with.clone(),
            ..Options::default()
        };
        let mut run = validate(&data, &spec, &opts)?;
        let dir = out_dir.join(format!("run{step}"));
        for p in save_plots(&run, &dir, "png")? {
            run.report.plots.push(p.display().to_string());
        }
        history::append(&hist, &run.report)?;
        let r = &run.report;
        let _ = writeln!(s, "-- step {step}: $ {cmd}");
        if step == 1 {
            s.push_str(&r.text());
        } else {
            let e = &r.error.overall;
            let _ = writeln!(
                s,
                "misfit: χ²/dof = {}, relative error {} % (step {}: χ²/dof = {})",
                num(e.chi2_dof),
                num(100.0 * e.rel_rmse),
                step - 1,
                num(prev)
            );
            for p in r.fit.params.iter().filter(|p| p.owner != "model") {
                let _ = writeln!(
                    s,
                    "  fitted {} = {} ± {} {} [{}]",
                    p.name,
                    num(p.value),
                    num(p.se),
                    p.unit,
                    p.owner
                );
            }
            if let Some(c) = &r.candidates {
                for (i, k) in c.ranking.iter().take(3).enumerate() {
                    let _ = writeln!(
                        s,
                        "  candidate {}: {:<22} CV {:>7} (model as it is {}), p (Holm) {}, supported: {}",
                        i + 1,
                        k.name,
                        num(k.cv),
                        num(c.base_cv),
                        pval(k.lrt_p_holm),
                        if k.supported { "YES" } else { "no" }
                    );
                }
            }
        }
        prev = r.error.overall.chi2_dof;
        let next = r
            .candidates
            .as_ref()
            .and_then(|c| c.ranking.iter().find(|k| k.supported))
            .map(|k| k.name.clone());
        match next {
            Some(n) if step < 4 => {
                let _ = writeln!(s, "\n=> the data support `{n}`: add it and run again.\n");
                with.push(n);
            }
            _ => {
                let _ = writeln!(
                    s,
                    "\n=> no further effect is supported: the model is at the noise level (χ²/dof = {}).\n",
                    num(r.error.overall.chi2_dof)
                );
                break;
            }
        }
    }
    let entries = history::read(&hist)?;
    let plot = out_dir.join("history.png");
    crate::validate::save_history_plot(&entries, &plot)?;
    let _ = writeln!(s, "-- the history: $ cutface validate --history --out .");
    s.push_str(&history::text(&entries));
    let _ = writeln!(
        s,
        "wrote {} and per-run plots in {}/run*/",
        plot.display(),
        out_dir.display()
    );
    Ok(s)
}
