//! The workbench's figures: measured vs predicted (condition means ± SE), standardised
//! residuals vs the top-ranked variables, and the error history.

use super::history::HistoryEntry;
use super::{CondObs, ResidualPanel, Run};
use crate::error::Result;
use crate::plot::{chart_err, save, style, Chart, FONT};
use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::{Path, PathBuf};

fn span(v: impl Iterator<Item = f64>) -> (f64, f64) {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for x in v.filter(|x| x.is_finite()) {
        lo = lo.min(x);
        hi = hi.max(x);
    }
    if !lo.is_finite() {
        return (0.0, 1.0);
    }
    let pad = ((hi - lo) * 0.06).max(1e-9 * hi.abs().max(1.0));
    (lo - pad, hi + pad)
}

struct MeasuredVsPredicted<'a> {
    title: String,
    observables: Vec<String>,
    rows: &'a [CondObs],
}

impl Chart for MeasuredVsPredicted<'_> {
    fn draw<DB: DrawingBackend>(&self, area: &DrawingArea<DB, Shift>) -> Result<()> {
        let vals = self
            .rows
            .iter()
            .flat_map(|c| [c.predicted, c.mean - c.se, c.mean + c.se]);
        let (lo, hi) = span(vals);
        let mut ch = ChartBuilder::on(area)
            .caption(&self.title, (FONT, 18))
            .margin(12)
            .x_label_area_size(40)
            .y_label_area_size(55)
            .build_cartesian_2d(lo..hi, lo..hi)
            .map_err(chart_err)?;
        // One unit on the axes when every observable shares it (forces in N…).
        let units: Vec<Option<String>> = self.observables.iter().map(|o| style::unit(o)).collect();
        let unit = match units.first() {
            Some(Some(u)) if units.iter().all(|v| v.as_deref() == Some(u.as_str())) => u.clone(),
            _ => "each observable's unit".to_string(),
        };
        let (xd, yd) = (
            format!("predicted, condition mean ({unit})"),
            format!("measured, condition mean ± SE ({unit})"),
        );
        ch.configure_mesh()
            .x_desc(xd.as_str())
            .y_desc(yd.as_str())
            .light_line_style(style::GRID)
            .label_style((FONT, style::TICK))
            .axis_desc_style((FONT, style::AXIS))
            .draw()
            .map_err(chart_err)?;
        ch.draw_series(LineSeries::new([(lo, lo), (hi, hi)], BLACK.mix(0.5)))
            .map_err(chart_err)?
            .label("1:1")
            .legend(|(x, y)| PathElement::new([(x, y), (x + 16, y)], BLACK.mix(0.5)));
        for (k, o) in self.observables.iter().enumerate() {
            let col = style::colour(k);
            let rows: Vec<&CondObs> = self.rows.iter().filter(|c| &c.observable == o).collect();
            ch.draw_series(rows.iter().map(|c| {
                ErrorBar::new_vertical(
                    c.predicted,
                    c.mean - c.se,
                    c.mean,
                    c.mean + c.se,
                    col.filled(),
                    5,
                )
            }))
            .map_err(chart_err)?;
            ch.draw_series(
                rows.iter()
                    .map(|c| Circle::new((c.predicted, c.mean), 3, col.filled())),
            )
            .map_err(chart_err)?
            .label(style::label(o))
            .legend(move |(x, y)| Circle::new((x + 8, y), 4, col.filled()));
        }
        ch.configure_series_labels()
            .position(SeriesLabelPosition::UpperLeft)
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK.mix(0.3))
            .label_font((FONT, style::LEGEND))
            .draw()
            .map_err(chart_err)?;
        Ok(())
    }
}

struct Residuals<'a> {
    observables: &'a [String],
    panels: &'a [ResidualPanel],
}

impl Chart for Residuals<'_> {
    fn draw<DB: DrawingBackend>(&self, area: &DrawingArea<DB, Shift>) -> Result<()> {
        let n = self.panels.len().max(1);
        let parts = area.split_evenly((1, n));
        for (pa, (var, pts, rels)) in parts.iter().zip(self.panels) {
            let (x0, x1) = span(pts.iter().map(|p| p.1));
            let (y0, y1) = span(pts.iter().map(|p| p.2.clamp(-12.0, 12.0)));
            let mut ch = ChartBuilder::on(pa)
                .caption(format!("residuals vs {}", style::label(var)), (FONT, 16))
                .margin(10)
                .x_label_area_size(46)
                .y_label_area_size(58)
                .build_cartesian_2d(x0..x1, y0..y1)
                .map_err(chart_err)?;
            let xd = style::label(var);
            ch.configure_mesh()
                .x_desc(xd.as_str())
                .y_desc("standardised residual (y − ŷ)/σ (–)")
                .light_line_style(style::GRID)
                .label_style((FONT, style::TICK))
                .axis_desc_style((FONT, style::AXIS))
                .draw()
                .map_err(chart_err)?;
            ch.draw_series(LineSeries::new([(x0, 0.0), (x1, 0.0)], BLACK.mix(0.4)))
                .map_err(chart_err)?;
            for (k, o) in self.observables.iter().enumerate() {
                let col = style::colour(k);
                ch.draw_series(pts.iter().filter(|p| p.0 == k).map(|p| {
                    Circle::new((p.1, p.2.clamp(-12.0, 12.0)), 2, col.mix(0.45).filled())
                }))
                .map_err(chart_err)?
                .label(style::label(o))
                .legend(move |(x, y)| Circle::new((x + 8, y), 4, col.filled()));
                if let Some(r) = rels.iter().find(|r| &r.observable == o) {
                    ch.draw_series(LineSeries::new(
                        r.curve.iter().copied(),
                        col.stroke_width(2),
                    ))
                    .map_err(chart_err)?;
                }
            }
            ch.configure_series_labels()
                .position(SeriesLabelPosition::UpperRight)
                .background_style(WHITE.mix(0.85))
                .border_style(BLACK.mix(0.3))
                .label_font((FONT, style::NOTE))
                .draw()
                .map_err(chart_err)?;
        }
        Ok(())
    }
}

/// The error history figure: χ²/dof per run (log scale) and the relative error.
pub struct HistoryPlot {
    /// (run number, χ²/dof, relative error, label of the model's effects).
    pub runs: Vec<(usize, f64, f64, String)>,
}

impl Chart for HistoryPlot {
    fn draw<DB: DrawingBackend>(&self, area: &DrawingArea<DB, Shift>) -> Result<()> {
        let n = self.runs.len().max(1) as f64;
        let c: Vec<f64> = self.runs.iter().map(|r| r.1.max(1e-3)).collect();
        let hi = c.iter().copied().fold(2.0, f64::max) * 1.6;
        let lo = c.iter().copied().fold(0.5, f64::min) * 0.7;
        let mut ch = ChartBuilder::on(area)
            .caption("error per run (χ²/dof; 1 = noise level)", (FONT, 18))
            .margin(14)
            .x_label_area_size(40)
            .y_label_area_size(55)
            .build_cartesian_2d(0.5..n + 0.9, (lo..hi).log_scale())
            .map_err(chart_err)?;
        ch.configure_mesh()
            .x_desc("validation run (in the order made)")
            .y_desc("χ²/dof (–; 1 = noise level)")
            .x_labels(self.runs.len().clamp(2, 12))
            .x_label_formatter(&|x| format!("{}", x.round() as i64))
            .light_line_style(style::GRID)
            .label_style((FONT, style::TICK))
            .axis_desc_style((FONT, style::AXIS))
            .draw()
            .map_err(chart_err)?;
        ch.draw_series(LineSeries::new(
            [(0.5, 1.0), (n + 0.9, 1.0)],
            BLACK.mix(0.4),
        ))
        .map_err(chart_err)?;
        let pts: Vec<(f64, f64)> = self
            .runs
            .iter()
            .map(|r| (r.0 as f64, r.1.max(1e-3)))
            .collect();
        ch.draw_series(LineSeries::new(
            pts.clone(),
            style::colour(0).stroke_width(2),
        ))
        .map_err(chart_err)?;
        ch.draw_series(
            pts.iter()
                .map(|&p| Circle::new(p, 5, style::colour(0).filled())),
        )
        .map_err(chart_err)?;
        for (r, &(x, y)) in self.runs.iter().zip(&pts) {
            let label = format!("{}  ({:.1} %)", r.3, 100.0 * r.2);
            ch.draw_series(std::iter::once(Text::new(
                label,
                (x, y * 1.15),
                (FONT, 12).into_font(),
            )))
            .map_err(chart_err)?;
        }
        Ok(())
    }
}

/// Writes the run's figures into `dir` (`measured_vs_predicted.EXT`, `residuals.EXT`,
/// EXT = `png` or `svg`) and returns their paths.
pub fn save_plots(run: &Run, dir: &Path, ext: &str) -> Result<Vec<PathBuf>> {
    let r = &run.report;
    let effects = if r.effects.is_empty() {
        String::new()
    } else {
        format!(" + {}", r.effects.join(" + "))
    };
    let mvp = dir.join(format!("measured_vs_predicted.{ext}"));
    save(
        &mvp,
        820,
        720,
        &MeasuredVsPredicted {
            title: format!(
                "{}{effects}: χ²/dof = {:.2}",
                r.model, r.error.overall.chi2_dof
            ),
            observables: r.data.observables.clone(),
            rows: &r.worst,
        },
    )?;
    let res = dir.join(format!("residuals.{ext}"));
    save(
        &res,
        480 * run.residual_points.len().max(1) as u32,
        460,
        &Residuals {
            observables: &r.data.observables,
            panels: &run.residual_points,
        },
    )?;
    Ok(vec![mvp, res])
}

/// Plots the history (χ²/dof per run) to `path` (PNG or SVG).
pub fn save_history_plot(entries: &[HistoryEntry], path: &Path) -> Result<()> {
    let fig = HistoryPlot {
        runs: entries
            .iter()
            .enumerate()
            .map(|(i, e)| {
                // Label each run by what changed since the one before.
                let prev: &[String] = if i > 0 { &entries[i - 1].effects } else { &[] };
                let added: Vec<&str> = e
                    .effects
                    .iter()
                    .filter(|x| !prev.contains(x))
                    .map(|x| x.as_str())
                    .collect();
                let removed: Vec<String> = prev
                    .iter()
                    .filter(|x| !e.effects.contains(x))
                    .map(|x| format!("− {x}"))
                    .collect();
                let mut l: Vec<String> = added.iter().map(|a| format!("+ {a}")).collect();
                l.extend(removed);
                let l = if e.effects.is_empty() {
                    "baseline".to_string()
                } else if l.is_empty() {
                    "(same effects)".into()
                } else {
                    l.join(", ")
                };
                (e.run, e.errors.chi2_dof, e.errors.rel_rmse, l)
            })
            .collect(),
    };
    save(path, 900, 520, &fig)
}
