//! Figures of a cutting sweep: the force–time curves of every run (radial, tangential and
//! resultant, from the first tool contact; like the study's Fig. 10), the peak forces against
//! the first swept parameter (Fig. 11), and the face roughness Ra_c with the fracture mode.

use std::path::{Path, PathBuf};

use plotters::coord::Shift;
use plotters::prelude::*;

use super::{Case, SweepAxis};
use crate::error::Result;
use crate::plot::{chart_err, save, Chart, FONT};
use crate::table::Table;

/// One run's curve: label and (time from contact ms, radial, tangential, resultant) in N.
struct Curve {
    label: String,
    /// Position along the colour scale, 0–1; `None`: a reference run (drawn dashed, black).
    shade: Option<f64>,
    pts: Vec<[f64; 4]>,
}

fn colour(shade: Option<f64>) -> RGBColor {
    match shade {
        None => RGBColor(20, 20, 20),
        Some(s) => {
            // A blue → green → orange → red ramp (perceptually ordered enough for 15 lines).
            let stops = [
                (0.0, (49.0, 54.0, 149.0)),
                (0.33, (26.0, 152.0, 80.0)),
                (0.66, (253.0, 174.0, 97.0)),
                (1.0, (215.0, 48.0, 39.0)),
            ];
            let s = s.clamp(0.0, 1.0);
            let k = stops
                .iter()
                .rposition(|(x, _)| *x <= s)
                .unwrap_or(0)
                .min(stops.len() - 2);
            let (x0, c0) = stops[k];
            let (x1, c1) = stops[k + 1];
            let f = (s - x0) / (x1 - x0);
            let m = |a: f64, b: f64| (a + (b - a) * f).round() as u8;
            RGBColor(m(c0.0, c1.0), m(c0.1, c1.1), m(c0.2, c1.2))
        }
    }
}

struct ForceCurves {
    title: String,
    curves: Vec<Curve>,
}

impl Chart for ForceCurves {
    fn draw<DB: DrawingBackend>(&self, area: &DrawingArea<DB, Shift>) -> Result<()> {
        let (top, rest) = area.split_vertically(36);
        top.draw(&Text::new(
            self.title.as_str(),
            (12, 8),
            (FONT, 18).into_font(),
        ))
        .map_err(chart_err)?;
        let (plots, legend) = rest.split_horizontally(rest.dim_in_pixel().0 as i32 - 170);
        let panels = plots.split_evenly((3, 1));
        let tmax = self
            .curves
            .iter()
            .flat_map(|c| c.pts.iter().map(|p| p[0]))
            .fold(0.1f64, f64::max);
        let names = [
            "radial force F_n (N)",
            "tangential force F_t (N)",
            "resultant F (N)",
        ];
        for (k, pa) in panels.iter().enumerate() {
            let (lo, hi) = self
                .curves
                .iter()
                .flat_map(|c| c.pts.iter().map(move |p| p[k + 1]))
                .fold((0.0f64, 0.0f64), |(a, b), v| (a.min(v), b.max(v)));
            let hi = hi.max(lo + 1e-3) * 1.05;
            let mut ch = ChartBuilder::on(pa)
                .margin(8)
                .x_label_area_size(if k == 2 { 34 } else { 18 })
                .y_label_area_size(52)
                .build_cartesian_2d(0.0..tmax, lo.min(0.0)..hi)
                .map_err(chart_err)?;
            let mut mesh = ch.configure_mesh();
            mesh.y_desc(names[k])
                .light_line_style(RGBColor(238, 238, 238))
                .label_style((FONT, 11))
                .axis_desc_style((FONT, 12));
            if k == 2 {
                mesh.x_desc("time from first contact (ms)");
            }
            mesh.draw().map_err(chart_err)?;
            for c in &self.curves {
                let col = colour(c.shade);
                let style =
                    ShapeStyle::from(&col).stroke_width(if c.shade.is_none() { 2 } else { 1 });
                ch.draw_series(LineSeries::new(
                    c.pts.iter().map(|p| (p[0], p[k + 1])),
                    style,
                ))
                .map_err(chart_err)?;
            }
        }
        // Legend.
        for (j, c) in self.curves.iter().enumerate() {
            let y = 10 + 16 * j as i32;
            let col = colour(c.shade);
            legend
                .draw(&PathElement::new(
                    vec![(6, y + 6), (30, y + 6)],
                    ShapeStyle::from(&col).stroke_width(2),
                ))
                .map_err(chart_err)?;
            legend
                .draw(&Text::new(
                    c.label.as_str(),
                    (36, y),
                    (FONT, 12).into_font(),
                ))
                .map_err(chart_err)?;
        }
        Ok(())
    }
}

/// A named, coloured series of (x, y) points.
type Series = (String, RGBColor, Vec<(f64, f64)>);

/// A series of points against the swept parameter, with reference runs as horizontal lines.
struct Trend {
    title: String,
    x_desc: String,
    y_desc: String,
    /// (name, colour, points (x, y)).
    series: Vec<Series>,
    /// (name, colour, y) drawn as dashed horizontal lines.
    refs: Vec<(String, RGBColor, f64)>,
    /// Text labels at points (x, y, text).
    notes: Vec<(f64, f64, String)>,
}

impl Chart for Trend {
    fn draw<DB: DrawingBackend>(&self, area: &DrawingArea<DB, Shift>) -> Result<()> {
        let xs = self.series.iter().flat_map(|s| s.2.iter().map(|p| p.0));
        let (x0, x1) = xs.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
            (a.min(v), b.max(v))
        });
        let (x0, x1) = if x0.is_finite() { (x0, x1) } else { (0.0, 1.0) };
        let pad = ((x1 - x0) * 0.06).max(0.5);
        let ys = self
            .series
            .iter()
            .flat_map(|s| s.2.iter().map(|p| p.1))
            .chain(self.refs.iter().map(|r| r.2));
        let (y0, y1) = ys.fold((0.0f64, 0.0f64), |(a, b), v| (a.min(v), b.max(v)));
        let y1 = y1.max(y0 + 1e-6) * 1.15;
        let mut ch = ChartBuilder::on(area)
            .caption(self.title.as_str(), (FONT, 17))
            .margin(12)
            .x_label_area_size(40)
            .y_label_area_size(55)
            .build_cartesian_2d((x0 - pad)..(x1 + pad), y0.min(0.0)..y1)
            .map_err(chart_err)?;
        ch.configure_mesh()
            .x_desc(self.x_desc.as_str())
            .y_desc(self.y_desc.as_str())
            .light_line_style(RGBColor(238, 238, 238))
            .label_style((FONT, 12))
            .axis_desc_style((FONT, 13))
            .draw()
            .map_err(chart_err)?;
        for (name, col, pts) in &self.series {
            let col = *col;
            ch.draw_series(LineSeries::new(
                pts.iter().copied(),
                ShapeStyle::from(&col).stroke_width(2),
            ))
            .map_err(chart_err)?
            .label(name.as_str())
            .legend(move |(x, y)| {
                PathElement::new(
                    [(x, y), (x + 18, y)],
                    ShapeStyle::from(&col).stroke_width(2),
                )
            });
            ch.draw_series(pts.iter().map(|&p| Circle::new(p, 4, col.filled())))
                .map_err(chart_err)?;
        }
        for (name, col, y) in &self.refs {
            let col = *col;
            let (a, b) = (x0 - pad, x1 + pad);
            let n = 40;
            let dashes = (0..n).step_by(2).map(move |k| {
                let xa = a + (b - a) * k as f64 / n as f64;
                let xb = a + (b - a) * (k + 1) as f64 / n as f64;
                PathElement::new(
                    vec![(xa, *y), (xb, *y)],
                    ShapeStyle::from(&col).stroke_width(2),
                )
            });
            let anno = ch.draw_series(dashes).map_err(chart_err)?;
            if !name.is_empty() {
                anno.label(name.as_str()).legend(move |(x, y)| {
                    PathElement::new([(x, y), (x + 7, y)], ShapeStyle::from(&col).stroke_width(2))
                });
            }
        }
        for (x, y, t) in &self.notes {
            ch.draw_series(std::iter::once(Text::new(
                t.clone(),
                (*x, *y),
                (FONT, 10).into_font(),
            )))
            .map_err(chart_err)?;
        }
        ch.configure_series_labels()
            .position(SeriesLabelPosition::UpperLeft)
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK.mix(0.3))
            .label_font((FONT, 12))
            .draw()
            .map_err(chart_err)?;
        Ok(())
    }
}

fn num(t: &Table, row: usize, col: &str) -> Option<f64> {
    t.get(row, col)
        .and_then(|s| s.parse::<f64>().ok())
        .filter(|v| v.is_finite())
}

/// Trailing moving average over `window` seconds.
fn smooth(t: &[f64], y: &[f64], window: f64) -> Vec<f64> {
    let mut out = Vec::with_capacity(y.len());
    let (mut s, mut sum) = (0usize, 0.0);
    for k in 0..y.len() {
        sum += y[k];
        while s < k && t[k] - t[s] > window {
            sum -= y[s];
            s += 1;
        }
        out.push(sum / (k - s + 1) as f64);
    }
    out
}

/// Writes `force_curves.png`, `peak_forces.png` and `face_ra_c.png` for a finished sweep into
/// `out` and returns their paths. The curves are read back from each run's `force.csv`.
pub fn sweep_figures(
    out: &Path,
    cases: &[Case],
    axes: &[SweepAxis],
    results: &Table,
) -> Result<Vec<PathBuf>> {
    let axis = axes.first();
    let axis_name = axis.map(|a| a.key.clone()).unwrap_or_default();
    let xval =
        |c: &Case| axis.and_then(|a| c.swept.iter().find(|(k, _)| *k == a.key).map(|(_, v)| *v));
    let (xmin, xmax) = cases
        .iter()
        .filter_map(xval)
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
            (a.min(v), b.max(v))
        });
    let mut curves = Vec::new();
    for (k, c) in cases.iter().enumerate() {
        let Ok(t) = Table::read_csv(&out.join("runs").join(&c.name).join("force.csv")) else {
            continue;
        };
        let col = |n: &str| -> Vec<f64> {
            t.f64_column(n)
                .map(|v| v.into_iter().map(|x| x.unwrap_or(0.0)).collect())
                .unwrap_or_default()
        };
        let (time, fr, ft, contacts) = (
            col("time_s"),
            col("radial_n"),
            col("tangential_n"),
            col("tool_contacts"),
        );
        if time.is_empty() {
            continue;
        }
        let window = c.scenario.cut.as_ref().map_or(5e-5, |cc| cc.peak_window_s);
        let (fr, ft) = (smooth(&time, &fr, window), smooth(&time, &ft, window));
        let t0 = time
            .iter()
            .zip(&contacts)
            .find(|(_, n)| **n > 0.0)
            .map_or(time[0], |(t, _)| *t);
        let pts: Vec<[f64; 4]> = time
            .iter()
            .zip(fr.iter().zip(&ft))
            .filter(|(t, _)| **t >= t0)
            .map(|(t, (r, g))| [(t - t0) * 1e3, *r, *g, (r * r + g * g).sqrt()])
            .collect();
        let x = xval(c);
        let label = match x {
            Some(v) => format!(
                "{} {}",
                results.get(k, "tool").unwrap_or(""),
                crate::table::fmt_f64(v)
            ),
            None => results.get(k, "run").unwrap_or(&c.name).to_string(),
        };
        let shade = x.map(|v| {
            if xmax > xmin {
                (v - xmin) / (xmax - xmin)
            } else {
                0.5
            }
        });
        curves.push(Curve { label, shade, pts });
    }
    let mut written = Vec::new();
    let p = out.join("force_curves.png");
    save(
        &p,
        1100,
        900,
        &ForceCurves {
            title: format!(
                "Cutting force vs time (window-averaged) per run{}",
                if axis_name.is_empty() {
                    String::new()
                } else {
                    format!(", by {axis_name}")
                }
            ),
            curves,
        },
    )?;
    written.push(p);
    // Peaks and face roughness vs the first swept parameter; unswept runs as reference lines.
    let blue = RGBColor(31, 119, 180);
    let red = RGBColor(214, 39, 40);
    let green = RGBColor(44, 160, 44);
    let mut pk: Vec<Series> = vec![
        ("peak radial F_n".into(), blue, vec![]),
        ("peak tangential F_t".into(), red, vec![]),
        ("peak resultant F".into(), green, vec![]),
    ];
    let mut refs = Vec::new();
    let mut ra = vec![("Ra_c (mean of azimuths)".to_string(), blue, vec![])];
    let mut ra_refs = Vec::new();
    let mut notes = Vec::new();
    for (k, c) in cases.iter().enumerate() {
        let vals =
            ["peak_radial_n", "peak_tangential_n", "peak_resultant_n"].map(|n| num(results, k, n));
        let rac = num(results, k, "ra_c_um");
        let mode = results.get(k, "fracture_mode").unwrap_or("").to_string();
        match xval(c) {
            Some(x) => {
                for (s, v) in pk.iter_mut().zip(vals) {
                    if let Some(v) = v {
                        s.2.push((x, v));
                    }
                }
                if let Some(r) = rac {
                    ra[0].2.push((x, r));
                    notes.push((x, r, mode.replace('_', " ")));
                }
            }
            None => {
                let name = results.get(k, "run").unwrap_or(&c.name).to_string();
                for ((_, col, _), v) in pk.iter().zip(vals) {
                    if let Some(v) = v {
                        refs.push((name.clone(), *col, v));
                    }
                }
                if let Some(r) = rac {
                    ra_refs.push((format!("{name} ({mode})"), RGBColor(20, 20, 20), r));
                }
            }
        }
    }
    // Name each reference line once in the legend.
    let mut seen = std::collections::HashSet::new();
    for r in refs.iter_mut() {
        if !seen.insert(r.0.clone()) {
            r.0 = String::new();
        }
    }
    let refs: Vec<_> = refs
        .into_iter()
        .map(|(n, c, y)| {
            (
                if n.is_empty() {
                    String::new()
                } else {
                    format!("{n} (dashed)")
                },
                c,
                y,
            )
        })
        .collect();
    let p = out.join("peak_forces.png");
    save(
        &p,
        900,
        600,
        &Trend {
            title: "Peak cutting forces".into(),
            x_desc: if axis_name.is_empty() {
                "run".into()
            } else {
                axis_name.clone()
            },
            y_desc: "peak force (N, window-averaged)".into(),
            series: pk,
            refs,
            notes: Vec::new(),
        },
    )?;
    written.push(p);
    let p = out.join("face_ra_c.png");
    save(
        &p,
        900,
        600,
        &Trend {
            title: "Rendered face roughness and fracture mode".into(),
            x_desc: if axis_name.is_empty() {
                "run".into()
            } else {
                axis_name
            },
            y_desc: "Ra_c (µm)".into(),
            series: ra,
            refs: ra_refs,
            notes,
        },
    )?;
    written.push(p);
    Ok(written)
}
