//! Inline SVG figures for the report: bars with intervals and measured points, with axes,
//! ticks, axis titles in words with units, and the Okabe–Ito palette (safe for colour-blind
//! readers; Okabe & Ito 2008, "Color Universal Design").
//!
//! Every label is escaped: group and file names come from the user's files.

use super::html::escape;
use std::fmt::Write;

/// The Okabe–Ito palette, in order of use.
pub const PALETTE: [&str; 7] = [
    "#0072B2", "#E69F00", "#009E73", "#CC79A7", "#56B4E9", "#D55E00", "#000000",
];

const W: f64 = 560.0;
const H: f64 = 300.0;
const L: f64 = 70.0;
const R: f64 = 20.0;
const T: f64 = 34.0;
const B: f64 = 58.0;

/// One bar: its value and an optional interval (drawn as an error bar).
#[derive(Debug, Clone)]
pub struct Bar {
    /// Label under the bar.
    pub label: String,
    /// Height.
    pub value: f64,
    /// Interval (low, high), e.g. a 95 % confidence interval.
    pub interval: Option<(f64, f64)>,
}

/// A series of measured points.
#[derive(Debug, Clone)]
pub struct Series {
    /// Legend entry.
    pub name: String,
    /// (x, y) points.
    pub points: Vec<(f64, f64)>,
}

/// Tick positions covering `[lo, hi]`: 1, 2 or 5 × 10^k steps, about five of them.
pub fn ticks(lo: f64, hi: f64) -> Vec<f64> {
    let span = (hi - lo).max(f64::MIN_POSITIVE);
    let raw = span / 5.0;
    let mag = 10f64.powf(raw.log10().floor());
    let step = [1.0, 2.0, 5.0, 10.0]
        .iter()
        .map(|m| m * mag)
        .find(|s| span / s <= 6.0)
        .unwrap_or(10.0 * mag);
    let mut t = (lo / step).ceil() * step;
    let mut out = Vec::new();
    while t <= hi + step * 1e-9 {
        out.push(if t.abs() < step * 1e-9 { 0.0 } else { t });
        t += step;
    }
    out
}

/// Axis range of values: padded by 8 %, and one unit either side when all values are equal
/// (a one-point sweep gets a readable axis, not 59.5–60.5).
fn range(vals: impl Iterator<Item = f64>, from_zero: bool) -> (f64, f64) {
    let (mut lo, mut hi) = vals
        .filter(|v| v.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
            (a.min(v), b.max(v))
        });
    if !lo.is_finite() {
        return (0.0, 1.0);
    }
    if from_zero {
        lo = lo.min(0.0);
        hi = hi.max(0.0);
    }
    if hi - lo < 1e-12 {
        let d = if hi.abs() > 0.0 { hi.abs() * 0.1 } else { 1.0 };
        return (lo - d, hi + d);
    }
    let pad = (hi - lo) * 0.08;
    (if from_zero && lo >= 0.0 { lo } else { lo - pad }, hi + pad)
}

fn tick_label(v: f64) -> String {
    let s = format!("{v:.6}");
    let s = s.trim_end_matches('0').trim_end_matches('.');
    if s == "-0" {
        "0".into()
    } else {
        s.to_string()
    }
}

fn frame(s: &mut String, title: &str, x_label: &str, y_label: &str, y: (f64, f64)) {
    let _ = write!(
        s,
        "<svg xmlns=\"http://www.w3.org/2000/svg\" class=\"fig\" viewBox=\"0 0 {W} {H}\" \
         width=\"{W}\" height=\"{H}\" role=\"img\" aria-label=\"{t}\">\
         <text x=\"{cx}\" y=\"20\" text-anchor=\"middle\" font-size=\"15\" font-weight=\"bold\">{t}</text>\
         <text x=\"{cx}\" y=\"{xl}\" text-anchor=\"middle\" font-size=\"13\">{xt}</text>\
         <text transform=\"translate(16 {cy}) rotate(-90)\" text-anchor=\"middle\" font-size=\"13\">{yt}</text>\
         <line x1=\"{L}\" y1=\"{yb}\" x2=\"{xr}\" y2=\"{yb}\" stroke=\"#333\"/>\
         <line x1=\"{L}\" y1=\"{T}\" x2=\"{L}\" y2=\"{yb}\" stroke=\"#333\"/>",
        t = escape(title),
        cx = L + (W - L - R) / 2.0,
        xl = H - 10.0,
        xt = escape(x_label),
        cy = T + (H - T - B) / 2.0,
        yt = escape(y_label),
        yb = H - B,
        xr = W - R,
    );
    for t in ticks(y.0, y.1) {
        let py = ymap(t, y);
        let _ = write!(
            s,
            "<line x1=\"{a}\" y1=\"{py:.1}\" x2=\"{xr}\" y2=\"{py:.1}\" stroke=\"#ddd\"/>\
             <text x=\"{tx}\" y=\"{ty:.1}\" text-anchor=\"end\" font-size=\"12\">{l}</text>",
            a = L,
            xr = W - R,
            tx = L - 6.0,
            ty = py + 4.0,
            l = tick_label(t)
        );
    }
}

fn ymap(v: f64, y: (f64, f64)) -> f64 {
    (H - B) - (v - y.0) / (y.1 - y.0) * (H - B - T)
}

fn xmap(v: f64, x: (f64, f64)) -> f64 {
    L + (v - x.0) / (x.1 - x.0) * (W - L - R)
}

/// A bar chart with intervals: one bar per entry, labelled below, the value above.
pub fn bars(title: &str, x_label: &str, y_label: &str, bars: &[Bar]) -> String {
    let y = range(
        bars.iter().flat_map(|b| {
            let (lo, hi) = b.interval.unwrap_or((b.value, b.value));
            [b.value, lo, hi]
        }),
        true,
    );
    let mut s = String::new();
    frame(&mut s, title, x_label, y_label, y);
    let n = bars.len().max(1) as f64;
    let slot = (W - L - R) / n;
    for (i, b) in bars.iter().enumerate() {
        let cx = L + slot * (i as f64 + 0.5);
        let bw = (slot * 0.6).min(80.0);
        let top = ymap(b.value.max(y.0), y);
        let base = ymap(0f64.max(y.0), y);
        let _ = write!(
            s,
            "<rect class=\"bar\" x=\"{x:.1}\" y=\"{yt:.1}\" width=\"{bw:.1}\" height=\"{h:.1}\" fill=\"{c}\" opacity=\"0.85\"/>\
             <text x=\"{cx:.1}\" y=\"{ly}\" text-anchor=\"middle\" font-size=\"12\">{l}</text>\
             <text x=\"{vx:.1}\" y=\"{vy:.1}\" font-size=\"11\" fill=\"#333\">{v}</text>",
            vx = cx + 8.0,
            vy = top.min(base) - 3.0,
            v = super::html::num(Some(b.value)),
            x = cx - bw / 2.0,
            yt = top.min(base),
            h = (base - top).abs(),
            c = PALETTE[i % PALETTE.len()],
            ly = H - B + 16.0,
            l = escape(&b.label),
        );
        if let Some((lo, hi)) = b.interval {
            let (pl, ph) = (ymap(lo, y), ymap(hi, y));
            let _ = write!(
                s,
                "<path d=\"M{cx:.1} {pl:.1}V{ph:.1}M{a:.1} {pl:.1}H{b2:.1}M{a:.1} {ph:.1}H{b2:.1}\" stroke=\"#000\" stroke-width=\"1.5\" fill=\"none\"/>",
                a = cx - 6.0,
                b2 = cx + 6.0
            );
        }
    }
    s.push_str("</svg>\n");
    s
}

/// Measured points (one marker each, no connecting lines: the values between the points were
/// not measured), one colour and marker shape per series, with a legend.
pub fn points(title: &str, x_label: &str, y_label: &str, series: &[Series]) -> String {
    let all = || series.iter().flat_map(|s| s.points.iter());
    let x = range(all().map(|p| p.0), false);
    let y = range(all().map(|p| p.1), false);
    let mut s = String::new();
    frame(&mut s, title, x_label, y_label, y);
    for t in ticks(x.0, x.1) {
        let px = xmap(t, x);
        let _ = write!(
            s,
            "<line x1=\"{px:.1}\" y1=\"{yb}\" x2=\"{px:.1}\" y2=\"{yt}\" stroke=\"#333\"/>\
             <text x=\"{px:.1}\" y=\"{ty}\" text-anchor=\"middle\" font-size=\"12\">{l}</text>",
            yb = H - B,
            yt = H - B + 5.0,
            ty = H - B + 19.0,
            l = tick_label(t)
        );
    }
    for (i, se) in series.iter().enumerate() {
        let c = PALETTE[i % PALETTE.len()];
        for &(px, py) in &se.points {
            if !(px.is_finite() && py.is_finite()) {
                continue;
            }
            let (cx, cy) = (xmap(px, x), ymap(py, y));
            let _ = match i % 3 {
                0 => write!(s, "<circle class=\"pt\" cx=\"{cx:.1}\" cy=\"{cy:.1}\" r=\"5\" fill=\"{c}\"/>"),
                1 => write!(s, "<rect class=\"pt\" x=\"{:.1}\" y=\"{:.1}\" width=\"9\" height=\"9\" fill=\"{c}\"/>", cx - 4.5, cy - 4.5),
                _ => write!(s, "<path class=\"pt\" d=\"M{cx:.1} {:.1}L{:.1} {:.1}H{:.1}Z\" fill=\"{c}\"/>", cy - 6.0, cx + 5.5, cy + 4.0, cx - 5.5),
            };
        }
        if series.len() > 1 {
            let ly = T + 14.0 * i as f64 + 4.0;
            let _ = write!(
                s,
                "<circle cx=\"{lx}\" cy=\"{ly}\" r=\"4\" fill=\"{c}\"/><text x=\"{tx}\" y=\"{ty}\" font-size=\"12\">{n}</text>",
                lx = W - R - 120.0,
                tx = W - R - 112.0,
                ty = ly + 4.0,
                n = escape(&se.name)
            );
        }
    }
    s.push_str("</svg>\n");
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ticks_are_round_and_cover_the_range() {
        assert_eq!(ticks(0.0, 10.0), vec![0.0, 2.0, 4.0, 6.0, 8.0, 10.0]);
        assert_eq!(
            ticks(0.0, 1.0),
            vec![0.0, 0.2, 0.4, 0.6000000000000001, 0.8, 1.0]
        );
        let t = ticks(27.0, 78.0);
        assert_eq!(t.first(), Some(&30.0));
        assert_eq!(t.last(), Some(&70.0));
    }

    #[test]
    fn a_single_value_gets_a_readable_axis() {
        // One sweep point at 60°: ±10 % of the value, not ±0.5.
        assert_eq!(range([60.0].into_iter(), false), (54.0, 66.0));
    }

    #[test]
    fn labels_in_figures_are_escaped() {
        let b = bars(
            "t",
            "x",
            "y",
            &[Bar {
                label: "<script>alert(1)</script>".into(),
                value: 1.0,
                interval: Some((0.5, 1.5)),
            }],
        );
        assert!(!b.contains("<script>"));
        assert_eq!(b.matches("class=\"bar\"").count(), 1);
        let p = points(
            "t",
            "x",
            "y",
            &[Series {
                name: "<img>".into(),
                points: vec![(1.0, 2.0), (2.0, 3.0)],
            }],
        );
        assert_eq!(p.matches("class=\"pt\"").count(), 2);
    }
}
