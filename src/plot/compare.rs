//! The comparison's figures, sized and lettered for a paper: a box plot per metric with every
//! value and the mean ± confidence interval per group, and a bar chart of failure rates with
//! Wilson intervals. Both draw on any plotters backend ([`super::Chart`]) and are saved
//! as PNG or SVG by [`super::save`].

use super::{chart_err, save, style, Chart, FONT};
use crate::error::{Error, Result};
use crate::stats::{axis_label, sorted, CompareReport, FailureReport, MetricReport};
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use std::path::{Path, PathBuf};

/// Default size of the comparison figures, pixels (width, height).
pub const FIGURE_SIZE: (u32, u32) = (1200, 900);

/// The shared palette (Okabe–Ito, [`style::PALETTE`]).
fn colour(i: usize) -> RGBColor {
    style::colour(i)
}

/// Box plot of one metric: per group a box (quartiles, median line, whiskers to the most
/// extreme values within 1.5 IQR), every value as a dot (spread sideways deterministically),
/// and the mean with its confidence interval as a black diamond with an error bar.
pub struct BoxPlot<'a> {
    /// The metric's summaries (values included).
    pub metric: &'a MetricReport,
    /// Confidence level of the mean's interval, for the legend.
    pub level: f64,
    /// The reference group, marked in its label.
    pub reference: Option<&'a str>,
    /// The x-axis title: what the groups are (`group (tool)`).
    pub x_title: String,
}

impl Chart for BoxPlot<'_> {
    fn draw<DB: DrawingBackend>(&self, area: &DrawingArea<DB, Shift>) -> Result<()> {
        let m = self.metric;
        let k = m.groups.len();
        let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
        for g in &m.groups {
            lo = lo.min(g.summary.min).min(g.summary.mean_ci_low);
            hi = hi.max(g.summary.max).max(g.summary.mean_ci_high);
        }
        let pad = ((hi - lo) * 0.08).max(hi.abs().max(1e-9) * 1e-3);
        let (ylo, yhi) = (lo - pad, hi + pad);
        let mut chart = ChartBuilder::on(area)
            .margin_top(20)
            .margin_left(20)
            .margin_right(30)
            .caption(
                format!(
                    "{} by group: box = quartiles, ◆ = mean ± {:.0} % CI",
                    axis_label(m),
                    self.level * 100.0
                ),
                (FONT, 30),
            )
            .x_label_area_size(130)
            .y_label_area_size(110)
            .build_cartesian_2d(-0.5f64..(k as f64 - 0.5), ylo..yhi)
            .map_err(chart_err)?;
        chart
            .configure_mesh()
            .disable_x_mesh()
            .x_labels(0)
            .x_label_formatter(&|_| String::new())
            .x_desc(self.x_title.as_str())
            .y_desc(axis_label(m))
            .axis_desc_style((FONT, 30))
            .label_style((FONT, 24))
            .light_line_style(WHITE)
            .bold_line_style(RGBColor(215, 215, 215))
            .draw()
            .map_err(chart_err)?;
        let box_x = -0.1; // box and dots left of centre, mean ± CI right of it
        let half = 0.2;
        for (i, g) in m.groups.iter().enumerate() {
            let c = colour(i);
            let x = i as f64;
            let s = &g.summary;
            let vals = sorted(&g.values);
            let (q1, q3) = (s.q1, s.q3);
            let fence_lo = q1 - 1.5 * s.iqr;
            let fence_hi = q3 + 1.5 * s.iqr;
            let w_lo = vals.iter().copied().find(|&v| v >= fence_lo).unwrap_or(q1);
            let w_hi = vals
                .iter()
                .rev()
                .copied()
                .find(|&v| v <= fence_hi)
                .unwrap_or(q3);
            let (x0, x1) = (x + box_x - half, x + box_x + half);
            let xc = x + box_x;
            let line = ShapeStyle::from(&BLACK.mix(0.8)).stroke_width(2);
            chart
                .draw_series([Rectangle::new([(x0, q1), (x1, q3)], c.mix(0.22).filled())])
                .map_err(chart_err)?;
            chart
                .draw_series([Rectangle::new([(x0, q1), (x1, q3)], c.stroke_width(3))])
                .map_err(chart_err)?;
            chart
                .draw_series([
                    PathElement::new(vec![(x0, s.median), (x1, s.median)], c.stroke_width(5)),
                    PathElement::new(vec![(xc, q3), (xc, w_hi)], line),
                    PathElement::new(vec![(xc, q1), (xc, w_lo)], line),
                    PathElement::new(vec![(xc - 0.08, w_hi), (xc + 0.08, w_hi)], line),
                    PathElement::new(vec![(xc - 0.08, w_lo), (xc + 0.08, w_lo)], line),
                ])
                .map_err(chart_err)?;
            // Dots: a deterministic low-discrepancy sideways spread (golden-ratio sequence).
            chart
                .draw_series(g.values.iter().enumerate().map(|(j, &v)| {
                    let u = (j as f64 * 0.618_033_988_75).fract() - 0.5;
                    Circle::new((xc + u * 1.5 * half, v), 6, c.mix(0.75).filled())
                }))
                .map_err(chart_err)?;
            // Mean ± CI.
            let xm = x + 0.3;
            let bar = ShapeStyle::from(&BLACK).stroke_width(3);
            chart
                .draw_series([
                    PathElement::new(vec![(xm, s.mean_ci_low), (xm, s.mean_ci_high)], bar),
                    PathElement::new(
                        vec![(xm - 0.05, s.mean_ci_low), (xm + 0.05, s.mean_ci_low)],
                        bar,
                    ),
                    PathElement::new(
                        vec![(xm - 0.05, s.mean_ci_high), (xm + 0.05, s.mean_ci_high)],
                        bar,
                    ),
                ])
                .map_err(chart_err)?;
            let root = area.get_base_pixel();
            let (px, py) = chart.backend_coord(&(xm, s.mean));
            let (px, py) = (px - root.0, py - root.1);
            let r = 11;
            area.draw(&Polygon::new(
                vec![(px, py - r), (px + r, py), (px, py + r), (px - r, py)],
                BLACK.filled(),
            ))
            .map_err(chart_err)?;
            // Group label and n below the axis, in pixels of the whole figure.
            let (lx, ly) = chart.backend_coord(&(x, ylo));
            let name = if self.reference == Some(g.group.as_str()) {
                format!("{} (ref.)", g.group)
            } else {
                g.group.clone()
            };
            let centre = Pos::new(HPos::Center, VPos::Top);
            area.draw(&Text::new(
                name,
                (lx - root.0, ly - root.1 + 14),
                TextStyle::from((FONT, 28).into_font()).pos(centre),
            ))
            .map_err(chart_err)?;
            area.draw(&Text::new(
                format!("n = {}", s.n),
                (lx - root.0, ly - root.1 + 50),
                TextStyle::from((FONT, 22).into_font())
                    .color(&RGBColor(90, 90, 90))
                    .pos(centre),
            ))
            .map_err(chart_err)?;
        }
        Ok(())
    }
}

/// Bar chart of failure rates: per mode one bar per group with its Wilson interval and the
/// count `k/n` above it.
pub struct RatesPlot<'a> {
    /// The failure-rate statistics.
    pub failure: &'a FailureReport,
    /// Confidence level of the intervals, for the title.
    pub level: f64,
}

impl Chart for RatesPlot<'_> {
    fn draw<DB: DrawingBackend>(&self, area: &DrawingArea<DB, Shift>) -> Result<()> {
        let modes = &self.failure.modes;
        let nm = modes.len();
        let groups: Vec<&str> = modes
            .first()
            .map(|m| m.rates.iter().map(|r| r.group.as_str()).collect())
            .unwrap_or_default();
        let k = groups.len().max(1);
        let top = modes
            .iter()
            .flat_map(|m| m.rates.iter().map(|r| r.ci_high_pct))
            .fold(5.0f64, f64::max);
        // Room above the tallest interval for the count labels and the legend.
        let yhi = (top * 1.3).min(100.0).max(top + 4.0);
        let mut chart = ChartBuilder::on(area)
            .margin_top(20)
            .margin_left(20)
            .margin_right(30)
            .caption(
                format!(
                    "Failure rates with {:.0} % Wilson confidence intervals",
                    self.level * 100.0
                ),
                (FONT, 30),
            )
            .x_label_area_size(110)
            .y_label_area_size(100)
            .build_cartesian_2d(-0.5f64..(nm as f64 - 0.5), 0f64..yhi)
            .map_err(chart_err)?;
        chart
            .configure_mesh()
            .disable_x_mesh()
            .x_labels(0)
            .x_label_formatter(&|_| String::new())
            .y_desc("failure rate (%)")
            .y_label_formatter(&|v| format!("{v:.0}"))
            .axis_desc_style((FONT, 30))
            .label_style((FONT, 24))
            .light_line_style(WHITE)
            .bold_line_style(RGBColor(215, 215, 215))
            .draw()
            .map_err(chart_err)?;
        let span = 0.8;
        let bw = span / k as f64;
        let root = area.get_base_pixel();
        for (mi, m) in modes.iter().enumerate() {
            for (gi, r) in m.rates.iter().enumerate() {
                let x0 = mi as f64 - span / 2.0 + gi as f64 * bw + 0.08 * bw;
                let x1 = x0 + bw * 0.84;
                let xc = (x0 + x1) / 2.0;
                let c = colour(gi);
                chart
                    .draw_series([
                        Rectangle::new([(x0, 0.0), (x1, r.rate_pct)], c.mix(0.85).filled()),
                        Rectangle::new([(x0, 0.0), (x1, r.rate_pct)], c.stroke_width(2)),
                    ])
                    .map_err(chart_err)?;
                let bar = ShapeStyle::from(&BLACK).stroke_width(3);
                let cap = bw * 0.18;
                chart
                    .draw_series([
                        PathElement::new(vec![(xc, r.ci_low_pct), (xc, r.ci_high_pct)], bar),
                        PathElement::new(
                            vec![(xc - cap, r.ci_low_pct), (xc + cap, r.ci_low_pct)],
                            bar,
                        ),
                        PathElement::new(
                            vec![(xc - cap, r.ci_high_pct), (xc + cap, r.ci_high_pct)],
                            bar,
                        ),
                    ])
                    .map_err(chart_err)?;
                let (px, py) = chart.backend_coord(&(xc, r.ci_high_pct));
                area.draw(&Text::new(
                    format!("{}/{}", r.count, r.n),
                    (px - root.0, py - root.1 - 8),
                    TextStyle::from((FONT, 22).into_font())
                        .pos(Pos::new(HPos::Center, VPos::Bottom)),
                ))
                .map_err(chart_err)?;
            }
            let (lx, ly) = chart.backend_coord(&(mi as f64, 0.0));
            area.draw(&Text::new(
                format!("{} {}", m.mode.key, m.mode.name),
                (lx - root.0, ly - root.1 + 14),
                TextStyle::from((FONT, 28).into_font()).pos(Pos::new(HPos::Center, VPos::Top)),
            ))
            .map_err(chart_err)?;
        }
        // Legend: one row under the mode labels, centred on the plotting area, so it never
        // covers a bar.
        let style = TextStyle::from((FONT, 24).into_font());
        let widths: Vec<i32> = groups
            .iter()
            .map(|g| {
                area.estimate_text_size(g, &style)
                    .map(|(w, _)| w as i32)
                    .unwrap_or(100)
            })
            .collect();
        let (box_w, gap, pad) = (26, 10, 40);
        let total: i32 = widths.iter().map(|w| box_w + gap + w + pad).sum::<i32>() - pad;
        let (left, bottom) = chart.backend_coord(&(-0.5, 0.0));
        let (right, _) = chart.backend_coord(&(nm as f64 - 0.5, 0.0));
        let mut x = (left + right) / 2 - root.0 - total / 2;
        let y = bottom - root.1 + 62;
        for (gi, g) in groups.iter().enumerate() {
            area.draw(&Rectangle::new(
                [(x, y), (x + box_w, y + 24)],
                colour(gi).mix(0.85).filled(),
            ))
            .map_err(chart_err)?;
            area.draw(&Text::new(
                g.to_string(),
                (x + box_w + gap, y + 12),
                style.pos(Pos::new(HPos::Left, VPos::Center)),
            ))
            .map_err(chart_err)?;
            x += box_w + gap + widths[gi] + pad;
        }
        Ok(())
    }
}

/// The box-plot path for `metric` when several metrics share one `--plot` path:
/// `ra.png` → `ra_ra_c_um.png`.
pub fn path_for_metric(path: &Path, metric: &str) -> PathBuf {
    let stem = path
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    let ext = path
        .extension()
        .map(|e| format!(".{}", e.to_string_lossy()))
        .unwrap_or_default();
    path.with_file_name(format!("{stem}_{metric}{ext}"))
}

impl CompareReport {
    /// Writes the box plot of every metric to each of `box_paths` (PNG or SVG by extension;
    /// with several metrics the metric's name is added to the file name, see
    /// [`path_for_metric`]) and the failure-rate chart to each of `rates_paths`. Returns the
    /// files written.
    ///
    /// # Errors
    /// A bad extension, an unwritable file, or `rates_paths` given for a table without
    /// failure-mode columns.
    pub fn write_plots(
        &self,
        box_paths: &[PathBuf],
        rates_paths: &[PathBuf],
    ) -> Result<Vec<PathBuf>> {
        let mut written = Vec::new();
        for p in box_paths {
            for m in &self.metrics {
                let path = if self.metrics.len() > 1 {
                    path_for_metric(p, &m.metric)
                } else {
                    p.clone()
                };
                let fig = BoxPlot {
                    metric: m,
                    level: self.config.level,
                    reference: self.reference.as_deref(),
                    x_title: format!("group ({})", self.config.by.join(" × ")),
                };
                save(&path, FIGURE_SIZE.0, FIGURE_SIZE.1, &fig)?;
                written.push(path);
            }
        }
        if !rates_paths.is_empty() {
            let Some(f) = &self.failure else {
                return Err(Error::Plot {
                    path: rates_paths[0].clone(),
                    msg: "the table has no failure-mode labels (h1_tip_breakage, h2_incomplete, \
                          h3_oblique or h1, h2, h3)"
                        .into(),
                });
            };
            for p in rates_paths {
                save(
                    p,
                    FIGURE_SIZE.0,
                    FIGURE_SIZE.1,
                    &RatesPlot {
                        failure: f,
                        level: self.config.level,
                    },
                )?;
                written.push(p.clone());
            }
        }
        Ok(written)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn metric_paths() {
        assert_eq!(
            path_for_metric(Path::new("out/ra.png"), "ra_c_um"),
            PathBuf::from("out/ra_ra_c_um.png")
        );
    }
}
