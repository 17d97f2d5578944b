//! The page: summary first, then group statistics, failure rates, the section gallery, sweep
//! curves, validation steps and the provenance block, as one self-contained HTML string (no
//! network: styles and script inline, figures inline SVG, images `data:` URIs).

use super::html::{data_uri, escape, num, pval, table};
use super::inputs::{Hashes, Input, Scores, Sweep, Validate};
use super::svg::{bars, points, Bar, Series};
use crate::table::{parse_cell, Table};
use serde_json::Value;
use std::fmt::Write;

/// Where the report came from: shown in its provenance block.
#[derive(Debug, Clone, Default)]
pub struct Provenance {
    /// The cutface version.
    pub version: String,
    /// The command line that made the report (or the command that wrote it with `--report`).
    pub command: String,
    /// Every input file and its SHA-256.
    pub hashes: Hashes,
}

const STYLE: &str = "body{font-family:system-ui,sans-serif;margin:0 auto;max-width:1100px;padding:0 1em 3em;color:#222;line-height:1.4}\
h1{margin-bottom:0}h2{border-bottom:2px solid #0072B2;padding-bottom:2px;margin-top:2em}\
table{border-collapse:collapse;margin:.5em 0 1em;font-size:14px}th,td{border:1px solid #ccc;padding:3px 8px;text-align:left}\
th{background:#eef3f8}td.num{text-align:right}.warn{color:#D55E00;font-weight:bold}.muted{color:#666}\
.figs{display:flex;flex-wrap:wrap;gap:12px}svg.fig{background:#fff;border:1px solid #ddd;width:520px;max-width:100%;height:auto}\
.gallery{display:flex;flex-wrap:wrap;gap:10px}.card{margin:0;border:1px solid #ccc;padding:6px;width:240px;font-size:13px;background:#fafafa}\
.card[data-qc=warn]{border-color:#E69F00;border-width:2px}.card[data-qc=failed]{border-color:#D55E00;border-width:2px}\
.card img{width:240px;display:block}.noimg{height:80px;display:flex;align-items:center;justify-content:center;background:#eee;color:#666}\
.lightbox{display:none;position:fixed;inset:0;background:rgba(0,0,0,.85);z-index:9;align-items:center;justify-content:center;flex-direction:column}\
.lightbox:target{display:flex}.lightbox img{max-width:95vw;max-height:88vh}.lightbox a{color:#fff}\
.controls{margin:.5em 0;display:flex;gap:1em;align-items:center;flex-wrap:wrap}\
img.png{max-width:540px;border:1px solid #ddd}#js-status{font-size:12px;color:#666}#js-status[data-state=error]{color:#D55E00}\
code{background:#f3f3f3;padding:1px 3px}";

/// The gallery's script: filter by group and quality flag, sort by Ra_c; the filter can be set
/// from the query (`?group=modular&qc=warn&sort=desc`). It marks `#js-status` when it ran
/// without an exception, and `window.onerror` marks it when one was thrown.
const SCRIPT: &str = r#"window.onerror=function(m){var s=document.getElementById('js-status');if(s){s.dataset.state='error';s.textContent='script error: '+m;}};
function cfApply(){var g=document.getElementById('f-group'),q=document.getElementById('f-qc'),c=0,t=0;
document.querySelectorAll('.card').forEach(function(e){t++;var ok=(!g||g.value===''||e.dataset.group===g.value)&&(!q||q.value===''||e.dataset.qc===q.value);e.hidden=!ok;if(ok)c++;});
var n=document.getElementById('g-count');if(n)n.textContent=c+' of '+t+' sections shown';}
function cfSort(dir){var box=document.getElementById('gallery-cards');if(!box)return;var cs=Array.prototype.slice.call(box.children);
cs.sort(function(a,b){var x=parseFloat(a.dataset.rac),y=parseFloat(b.dataset.rac);if(isNaN(x))return 1;if(isNaN(y))return -1;return dir==='desc'?y-x:x-y;});
cs.forEach(function(e){box.appendChild(e);});var s=document.getElementById('f-sort');if(s)s.value=dir;}
document.addEventListener('DOMContentLoaded',function(){var p=new URLSearchParams(location.search);
var g=document.getElementById('f-group'),q=document.getElementById('f-qc'),s=document.getElementById('f-sort');
if(g){if(p.has('group'))g.value=p.get('group');g.addEventListener('change',cfApply);}
if(q){if(p.has('qc'))q.value=p.get('qc');q.addEventListener('change',cfApply);}
if(s){s.addEventListener('change',function(){cfSort(s.value);});if(p.has('sort'))cfSort(p.get('sort'));}
cfApply();var st=document.getElementById('js-status');st.dataset.state='ok';st.textContent='page script ran';});"#;

/// A metric column in words with its unit: the figures' labels ([`crate::plot::style::label`]),
/// or, with a unit given, the metric's words and that unit.
pub fn metric_label(name: &str, unit: Option<&str>) -> String {
    match unit {
        Some(u) if !u.is_empty() => {
            let words = crate::plot::style::label(name);
            let stem = words.split(" (").next().unwrap_or(&words).to_string();
            format!("{stem} ({u})")
        }
        _ => crate::plot::style::label(name),
    }
}

fn f(v: &Value) -> Option<f64> {
    v.as_f64()
}

fn s(v: &Value) -> String {
    match v {
        Value::String(s) => s.clone(),
        Value::Null => String::new(),
        v => v.to_string(),
    }
}

/// Kind of a scores row for the gallery filter: `failed`, `warn` (a quality-check warning) or
/// `ok`.
fn row_flag(t: &Table, r: usize) -> &'static str {
    if t.get(r, "status").unwrap_or("ok") != "ok" {
        "failed"
    } else if t.get(r, "qc").unwrap_or("").starts_with("warn") {
        "warn"
    } else {
        "ok"
    }
}

fn group_col(t: &Table) -> Option<&'static str> {
    ["tool", "group", "condition", "source"]
        .into_iter()
        .find(|c| t.col(c).is_some())
}

/// Ra_c column of a scores table: µm when calibrated rows have it, else px.
fn rac_col(t: &Table) -> &'static str {
    let um = t.col("ra_c_um").is_some()
        && (0..t.rows.len()).any(|r| t.get(r, "ra_c_um").is_some_and(|v| !v.is_empty()));
    if um {
        "ra_c_um"
    } else {
        "ra_c_px"
    }
}

fn cell_f64(t: &Table, r: usize, c: &str) -> Option<f64> {
    t.get(r, c).and_then(|v| parse_cell(v).ok().flatten())
}

/// Builds the report page from loaded inputs. Pure: no file is read or written.
pub fn build(inputs: &[Input], prov: &Provenance) -> String {
    let scores: Vec<&Scores> = inputs
        .iter()
        .filter_map(|i| match i {
            Input::Scores(s) => Some(s),
            _ => None,
        })
        .collect();
    let mut compares: Vec<(String, Value)> = inputs
        .iter()
        .filter_map(|i| match i {
            Input::Compare { path, json } => Some((path.display().to_string(), json.clone())),
            _ => None,
        })
        .collect();
    let mut computed_note = None;
    if compares.is_empty() {
        // A scores table alone still gets its group statistics: `cutface compare` with its
        // defaults (by tool, Ra_c), computed here.
        if let Some(sc) = scores.first() {
            match crate::stats::compare(&sc.table, &crate::stats::CompareConfig::default()) {
                Ok(r) => {
                    compares.push((format!("{} (computed)", sc.path.display()), r.to_json()));
                    computed_note = Some(format!(
                        "computed from {} with the defaults of `cutface compare` (by tool, Ra_c)",
                        sc.path.display()
                    ));
                }
                Err(e) => computed_note = Some(format!("no group statistics: {e}")),
            }
        }
    }
    let validates: Vec<&Validate> = inputs
        .iter()
        .filter_map(|i| match i {
            Input::Validate(v) => Some(v),
            _ => None,
        })
        .collect();
    let sweeps: Vec<&Sweep> = inputs
        .iter()
        .filter_map(|i| match i {
            Input::Sweep(s) => Some(s),
            _ => None,
        })
        .collect();

    let mut h = String::new();
    let _ = write!(
        h,
        "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">\
         <meta name=\"viewport\" content=\"width=device-width, initial-scale=1\">\
         <title>cutface report</title><style>{STYLE}</style><script>{SCRIPT}</script></head><body>\n\
         <h1>cutface report</h1><p class=\"muted\">Cut faces of crop stalks: the roughness of each \
         section (Ra_c, the mean deviation of the cut edge from its mean height, the study's definition; \
         with `--detrend line` from its fitted line), the \
         failure modes H1 tip breakage, H2 incomplete cut, H3 oblique cut, and what the model and \
         the simulated cuts say. <span id=\"js-status\" data-state=\"not-run\">page script did not run</span></p>\n"
    );
    h.push_str("<nav>Sections: <a href=\"#summary\">summary</a>");
    for (id, on) in [
        ("groups", !compares.is_empty()),
        ("failures", !compares.is_empty()),
        ("gallery", !scores.is_empty()),
        ("sweep", !sweeps.is_empty()),
        ("validation", !validates.is_empty()),
        ("provenance", true),
    ] {
        if on {
            let _ = write!(h, " · <a href=\"#{id}\">{id}</a>");
        }
    }
    h.push_str("</nav>\n");

    summary(&mut h, &scores, &compares, &validates, &sweeps);
    if !compares.is_empty() {
        groups(&mut h, &compares, computed_note.as_deref());
        failures(&mut h, &compares);
    }
    for (i, sc) in scores.iter().enumerate() {
        gallery(&mut h, sc, i);
    }
    for sw in &sweeps {
        sweep(&mut h, sw);
    }
    for v in &validates {
        validation(&mut h, v);
    }
    provenance(&mut h, prov);
    h.push_str("</body></html>\n");
    h
}

fn summary(
    h: &mut String,
    scores: &[&Scores],
    compares: &[(String, Value)],
    validates: &[&Validate],
    sweeps: &[&Sweep],
) {
    h.push_str("<h2 id=\"summary\">Summary</h2><ul>\n");
    let mut problems: Vec<Vec<String>> = Vec::new();
    for sc in scores {
        let t = &sc.table;
        let n = t.rows.len();
        let failed = (0..n).filter(|&r| row_flag(t, r) == "failed").count();
        let warned = (0..n).filter(|&r| row_flag(t, r) == "warn").count();
        let mut groups: Vec<(String, usize)> = Vec::new();
        if let Some(g) = group_col(t) {
            for r in 0..n {
                let v = t.get(r, g).unwrap_or("").to_string();
                match groups.iter_mut().find(|(k, _)| *k == v) {
                    Some(e) => e.1 += 1,
                    None => groups.push((v, 1)),
                }
            }
        }
        let gtext = groups
            .iter()
            .map(|(g, c)| format!("{} {}", escape(g), c))
            .collect::<Vec<_>>()
            .join(", ");
        let _ = writeln!(
            h,
            "<li><b>{n} sections</b> scored in <code>{}</code>, measured: {}{}: \
             <span class=\"{}\">{failed} failed</span>, <span class=\"{}\">{warned} with quality-check warnings</span>.</li>",
            escape(&sc.path.display().to_string()),
            metric_label(rac_col(t), None),
            if gtext.is_empty() { String::new() } else { format!("; groups: {gtext}") },
            if failed > 0 { "warn" } else { "" },
            if warned > 0 { "warn" } else { "" },
        );
        for r in 0..n {
            let flag = row_flag(t, r);
            if flag != "ok" {
                let why = if flag == "failed" {
                    t.get(r, "error").unwrap_or("")
                } else {
                    t.get(r, "qc").unwrap_or("")
                };
                problems.push(vec![
                    t.get(r, "sample").unwrap_or("").to_string(),
                    flag.to_string(),
                    why.to_string(),
                ]);
            }
        }
    }
    for (p, c) in compares {
        let metrics: Vec<String> = c["metrics"]
            .as_array()
            .map(|m| m.iter().map(|m| s(&m["metric"])).collect())
            .unwrap_or_default();
        let groups = c["groups"].as_array().map(|g| g.len()).unwrap_or(0);
        let _ = writeln!(
            h,
            "<li>Group comparison <code>{}</code>: {groups} groups by {}, metrics {}.</li>",
            escape(p),
            escape(
                &c["config"]["by"]
                    .as_array()
                    .map(|b| b.iter().map(s).collect::<Vec<_>>().join("/"))
                    .unwrap_or_default()
            ),
            escape(&metrics.join(", ")),
        );
    }
    for sw in sweeps {
        let _ = writeln!(
            h,
            "<li>Parameter sweep <code>{}</code>: {} simulated cuts, {} failed.</li>",
            escape(&sw.path.display().to_string()),
            sw.results.rows.len(),
            (0..sw.results.rows.len())
                .filter(|&r| sw.results.get(r, "status").unwrap_or("ok") != "ok")
                .count()
        );
    }
    for v in validates {
        let last = v.runs.last();
        let _ = writeln!(
            h,
            "<li>Model validation <code>{}</code>: {} steps; last misfit χ²/dof = {} (1 means the model is at the noise level).</li>",
            escape(&v.path.display().to_string()),
            v.runs.len(),
            num(last.and_then(|r| f(&r["errors"]["chi2_dof"]))),
        );
    }
    h.push_str("</ul>\n");
    if !problems.is_empty() {
        h.push_str("<p class=\"warn\">Sections that failed or carry a quality-check warning:</p>");
        h.push_str(&table(&["sample", "flag", "why"], &problems, "problems"));
    }
}

fn groups(h: &mut String, compares: &[(String, Value)], note: Option<&str>) {
    h.push_str("<h2 id=\"groups\">Group statistics</h2>\n");
    if let Some(n) = note {
        let _ = writeln!(h, "<p class=\"muted\">{}</p>", escape(n));
    }
    for (_, c) in compares {
        for m in c["metrics"].as_array().into_iter().flatten() {
            let metric = s(&m["metric"]);
            let unit = m["unit"].as_str();
            let label = metric_label(&metric, unit);
            let _ = writeln!(h, "<h3>{}</h3>", escape(&label));
            let mut rows = Vec::new();
            let mut bs = Vec::new();
            for g in m["groups"].as_array().into_iter().flatten() {
                rows.push(vec![
                    s(&g["group"]),
                    s(&g["n"]),
                    num(f(&g["mean"])),
                    format!(
                        "{} – {}",
                        num(f(&g["mean_ci_low"])),
                        num(f(&g["mean_ci_high"]))
                    ),
                    num(f(&g["sd"])),
                    num(f(&g["median"])),
                    format!("{} – {}", num(f(&g["min"])), num(f(&g["max"]))),
                    pval(f(&g["shapiro"]["p"])),
                ]);
                if let Some(mean) = f(&g["mean"]) {
                    bs.push(Bar {
                        label: s(&g["group"]),
                        value: mean,
                        interval: f(&g["mean_ci_low"]).zip(f(&g["mean_ci_high"])),
                    });
                }
            }
            h.push_str(&table(
                &[
                    "group",
                    "n",
                    "mean",
                    "95 % CI of the mean",
                    "SD",
                    "median",
                    "range",
                    "Shapiro–Wilk p",
                ],
                &rows,
                "stats",
            ));
            h.push_str("<div class=\"figs\">");
            h.push_str(&bars(
                &format!("Mean {label} by group"),
                "group (error bars: 95 % CI of the mean)",
                &label,
                &bs,
            ));
            h.push_str("</div>");
            let mut cmp = Vec::new();
            for k in m["comparisons"].as_array().into_iter().flatten() {
                cmp.push(vec![
                    format!("{} vs {}", s(&k["group"]), s(&k["reference"])),
                    num(f(&k["diff_mean"])),
                    num(f(&k["change_pct"])),
                    format!(
                        "{} ({} – {})",
                        num(f(&k["bootstrap"]["ratio"]["estimate"])),
                        num(f(&k["bootstrap"]["ratio"]["low"])),
                        num(f(&k["bootstrap"]["ratio"]["high"]))
                    ),
                    pval(f(&k["welch_p_holm"])),
                    pval(f(&k["mann_whitney_p_holm"])),
                    num(f(&k["hedges_g"]["g"])),
                ]);
            }
            if !cmp.is_empty() {
                h.push_str(&table(
                    &[
                        "comparison",
                        "difference of means",
                        "change (%)",
                        "ratio of means (95 % bootstrap CI)",
                        "Welch p (Holm)",
                        "Mann–Whitney p (Holm)",
                        "Hedges g",
                    ],
                    &cmp,
                    "comparisons",
                ));
            }
        }
        let notes: Vec<String> = c["notes"]
            .as_array()
            .map(|n| n.iter().map(s).collect())
            .unwrap_or_default();
        if !notes.is_empty() {
            h.push_str("<p><b>What the numbers say:</b></p><ul class=\"notes\">");
            for n in notes {
                let _ = write!(h, "<li>{}</li>", escape(&n));
            }
            h.push_str("</ul>\n");
        }
    }
}

fn failures(h: &mut String, compares: &[(String, Value)]) {
    h.push_str("<h2 id=\"failures\">Failure rates</h2>\n<p class=\"muted\">Share of sections with each failure mode per group, with 95 % Wilson intervals; differences tested with Fisher's exact test (Holm-adjusted).</p>\n<div class=\"figs\">");
    let mut rows = Vec::new();
    for (_, c) in compares {
        for m in c["failure"]["modes"].as_array().into_iter().flatten() {
            let name = format!("{} {}", s(&m["mode"]["key"]), s(&m["mode"]["name"]));
            let mut bs = Vec::new();
            for r in m["rates"].as_array().into_iter().flatten() {
                rows.push(vec![
                    name.clone(),
                    s(&r["group"]),
                    format!("{} / {}", s(&r["count"]), s(&r["n"])),
                    num(f(&r["rate_pct"])),
                    format!(
                        "{} – {}",
                        num(f(&r["ci_low_pct"])),
                        num(f(&r["ci_high_pct"]))
                    ),
                ]);
                bs.push(Bar {
                    label: s(&r["group"]),
                    value: f(&r["rate_pct"]).unwrap_or(0.0),
                    interval: f(&r["ci_low_pct"]).zip(f(&r["ci_high_pct"])),
                });
            }
            h.push_str(&bars(
                &name,
                "group (error bars: 95 % Wilson interval)",
                "sections with the failure (%)",
                &bs,
            ));
        }
    }
    h.push_str("</div>");
    h.push_str(&table(
        &[
            "failure mode",
            "group",
            "sections",
            "rate (%)",
            "95 % Wilson interval (%)",
        ],
        &rows,
        "rates",
    ));
}

fn gallery(h: &mut String, sc: &Scores, k: usize) {
    let t = &sc.table;
    let rac = rac_col(t);
    let gcol = group_col(t);
    let mut gvals: Vec<String> = Vec::new();
    if let Some(g) = gcol {
        for r in 0..t.rows.len() {
            let v = t.get(r, g).unwrap_or("").to_string();
            if !gvals.contains(&v) {
                gvals.push(v);
            }
        }
    }
    let id = if k == 0 {
        "gallery".to_string()
    } else {
        format!("gallery-{k}")
    };
    let _ = writeln!(
        h,
        "<h2 id=\"{id}\">Section gallery</h2><p class=\"muted\">Each section's overlay (the detected cut edge on the photo) from <code>{}</code>; click a picture for the full size. Orange frame: quality-check warning; red: failed.</p>",
        escape(&sc.path.display().to_string())
    );
    if k == 0 {
        h.push_str("<div class=\"controls\"><label>group <select id=\"f-group\"><option value=\"\">all</option>");
        for g in &gvals {
            let _ = write!(h, "<option value=\"{0}\">{0}</option>", escape(g));
        }
        let _ = writeln!(
            h,
            "</select></label><label>quality <select id=\"f-qc\"><option value=\"\">all</option>\
             <option value=\"ok\">ok</option><option value=\"warn\">qc warning</option><option value=\"failed\">failed</option></select></label>\
             <label>order <select id=\"f-sort\"><option value=\"\">as scored</option><option value=\"asc\">{0} ascending</option>\
             <option value=\"desc\">{0} descending</option></select></label><span id=\"g-count\"></span></div>",
            escape(&metric_label(rac, None))
        );
    }
    let _ = write!(h, "<div class=\"gallery\" id=\"{id}-cards\">");
    for r in 0..t.rows.len() {
        let sample = t.get(r, "sample").unwrap_or("");
        let group = gcol.and_then(|g| t.get(r, g)).unwrap_or("");
        let flag = row_flag(t, r);
        let v = cell_f64(t, r, rac);
        let _ = write!(
            h,
            "<figure class=\"card\" data-group=\"{}\" data-qc=\"{flag}\" data-rac=\"{}\">",
            escape(group),
            v.map(|v| v.to_string()).unwrap_or_default()
        );
        match &sc.overlays[r] {
            Some(o) => {
                let _ = write!(
                    h,
                    "<a href=\"#full-{k}-{r}\"><img alt=\"overlay of {a}\" src=\"{}\"></a>\
                     <div class=\"lightbox\" id=\"full-{k}-{r}\"><img alt=\"overlay of {a}\" src=\"{}\"><a href=\"#{id}\">close ✕</a></div>",
                    data_uri("image/png", &o.thumb_png),
                    data_uri("image/jpeg", &o.full_jpeg),
                    a = escape(sample)
                );
            }
            None => h.push_str("<div class=\"noimg\">no overlay</div>"),
        }
        let detail = if flag == "failed" {
            t.get(r, "error").unwrap_or("")
        } else {
            t.get(r, "qc").unwrap_or("")
        };
        let _ = write!(
            h,
            "<figcaption><b>{}</b><br>{} · Ra_c {} {} · <span class=\"{}\">{}</span></figcaption></figure>",
            escape(sample),
            escape(group),
            num(v),
            if rac == "ra_c_um" { "µm" } else { "px" },
            if flag == "ok" { "" } else { "warn" },
            escape(detail),
        );
    }
    h.push_str("</div>\n");
}

fn swept(t: &Table) -> Vec<&'static str> {
    let cands = [
        "blade_angle_deg",
        "bevel_angle_deg",
        "rpm",
        "feed_m_s",
        "tool_diameter_mm",
        "tip_clearance_mm",
    ];
    let present: Vec<&str> = cands.into_iter().filter(|c| t.col(c).is_some()).collect();
    let varying: Vec<&str> = present
        .iter()
        .copied()
        .filter(|c| {
            let mut vals: Vec<&str> = (0..t.rows.len()).filter_map(|r| t.get(r, c)).collect();
            vals.sort();
            vals.dedup();
            vals.len() > 1
        })
        .collect();
    if varying.is_empty() {
        present.into_iter().take(1).collect()
    } else {
        varying
    }
}

fn sweep(h: &mut String, sw: &Sweep) {
    let t = &sw.results;
    let _ = writeln!(
        h,
        "<h2 id=\"sweep\">Sweep curves</h2><p class=\"muted\">Simulated cuts of <code>{}</code>: each marker is one simulated run; points are not joined because the settings between them were not run.</p><div class=\"figs\">",
        escape(&sw.path.display().to_string())
    );
    for x in swept(t) {
        for y in ["peak_resultant_n", "ra_c_um", "energy_j"] {
            if t.col(y).is_none() {
                continue;
            }
            let pts: Vec<(f64, f64)> = (0..t.rows.len())
                .filter_map(|r| cell_f64(t, r, x).zip(cell_f64(t, r, y)))
                .collect();
            if pts.is_empty() {
                continue;
            }
            h.push_str(&points(
                &format!("{} vs {}", metric_label(y, None), metric_label(x, None)),
                &metric_label(x, None),
                &metric_label(y, None),
                &[Series {
                    name: String::new(),
                    points: pts,
                }],
            ));
        }
    }
    h.push_str("</div>");
    let cols = [
        "run",
        "blade_angle_deg",
        "peak_resultant_n",
        "ra_c_um",
        "fracture_mode",
        "ending",
        "status",
    ];
    let cols: Vec<&str> = cols.into_iter().filter(|c| t.col(c).is_some()).collect();
    let rows: Vec<Vec<String>> = (0..t.rows.len())
        .map(|r| {
            cols.iter()
                .map(|c| {
                    let v = t.get(r, c).unwrap_or("");
                    match parse_cell(v) {
                        Ok(Some(x)) if *c != "run" => num(Some(x)),
                        _ => v.to_string(),
                    }
                })
                .collect()
        })
        .collect();
    let heads: Vec<String> = cols.iter().map(|c| metric_label(c, None)).collect();
    let heads: Vec<&str> = heads.iter().map(|s| s.as_str()).collect();
    h.push_str(&table(&heads, &rows, "sweep"));
    figures(h, &sw.figures, "The sweep's own figures");
}

fn figures(h: &mut String, figs: &[super::inputs::Figure], what: &str) {
    if figs.is_empty() {
        return;
    }
    let _ = write!(
        h,
        "<details><summary>{} ({} PNG files)</summary><div class=\"figs\">",
        escape(what),
        figs.len()
    );
    for fg in figs {
        let _ = write!(
            h,
            "<figure><img class=\"png\" alt=\"{0}\" src=\"{1}\"><figcaption>{0}</figcaption></figure>",
            escape(&fg.name),
            data_uri("image/png", &fg.png)
        );
    }
    h.push_str("</div></details>\n");
}

fn validation(h: &mut String, v: &Validate) {
    let _ = writeln!(
        h,
        "<h2 id=\"validation\">Validation steps</h2><p class=\"muted\">The model held against the measurements in <code>{}</code>, one step per added effect. χ²/dof near 1 means the misfit is at the measurement noise.</p>",
        escape(&v.path.display().to_string())
    );
    let mut rows = Vec::new();
    let mut bs = Vec::new();
    for r in &v.runs {
        let effects: Vec<String> = r["effects"]
            .as_array()
            .map(|e| e.iter().map(s).collect())
            .unwrap_or_default();
        let model = if effects.is_empty() {
            format!("{} (baseline)", s(&r["model"]))
        } else {
            format!("{} + {}", s(&r["model"]), effects.join(" + "))
        };
        let supported: Vec<String> = r["supported"]
            .as_array()
            .map(|e| e.iter().map(s).collect())
            .unwrap_or_default();
        rows.push(vec![
            s(&r["run"]),
            model,
            num(f(&r["errors"]["chi2_dof"])),
            num(f(&r["errors"]["rel_rmse"]).map(|x| x * 100.0)),
            num(f(&r["errors"]["bic"])),
            if supported.is_empty() {
                "none".into()
            } else {
                supported.join(", ")
            },
        ]);
        if let Some(c) = f(&r["errors"]["chi2_dof"]) {
            bs.push(Bar {
                label: format!("step {}", s(&r["run"])),
                value: c,
                interval: None,
            });
        }
    }
    h.push_str(&table(
        &[
            "step",
            "model + effects",
            "χ²/dof",
            "relative error (%)",
            "BIC",
            "effects the data support next",
        ],
        &rows,
        "validation",
    ));
    h.push_str("<div class=\"figs\">");
    h.push_str(&bars(
        "Misfit after each step",
        "validation step",
        "χ²/dof (1 = noise level)",
        &bs,
    ));
    h.push_str("</div>");
    figures(h, &v.figures, "The validation's own plots");
}

fn provenance(h: &mut String, p: &Provenance) {
    let _ = write!(
        h,
        "<h2 id=\"provenance\">Provenance</h2><p>cutface {} · command: <code>{}</code></p>",
        escape(&p.version),
        escape(&p.command)
    );
    let rows: Vec<Vec<String>> = p
        .hashes
        .0
        .iter()
        .map(|(f, hsh)| vec![f.display().to_string(), hsh.clone()])
        .collect();
    h.push_str(&table(&["input file", "SHA-256"], &rows, "hashes"));
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::report::inputs::Overlay;
    use std::path::PathBuf;

    fn scores(sample: &str, tool: &str) -> Scores {
        let mut t = Table::new(["sample", "tool", "ra_c_px", "qc", "status", "error"]);
        t.rows.push(vec![
            sample.into(),
            tool.into(),
            "2.5".into(),
            "ok".into(),
            "ok".into(),
            String::new(),
        ]);
        t.rows.push(vec![
            "b".into(),
            tool.into(),
            "3.5".into(),
            "warn: low contrast".into(),
            "ok".into(),
            String::new(),
        ]);
        t.rows.push(vec![
            "c".into(),
            "<i>x</i>".into(),
            String::new(),
            String::new(),
            "failed".into(),
            "c.png: cannot decode".into(),
        ]);
        Scores {
            path: PathBuf::from("<script>alert(1)</script>.csv"),
            table: t,
            overlays: vec![
                Some(Overlay {
                    thumb_png: vec![1, 2, 3],
                    full_jpeg: vec![4],
                }),
                None,
                None,
            ],
        }
    }

    #[test]
    fn no_string_from_a_file_reaches_the_page_unescaped() {
        let inputs = [Input::Scores(scores(
            "<script>alert(1)</script>",
            "<img src=x onerror=alert(2)>",
        ))];
        let prov = Provenance {
            version: "0.1.0".into(),
            command: "cutface report '<script>alert(3)</script>.csv'".into(),
            hashes: Hashes(vec![(
                PathBuf::from("<script>alert(4)</script>.png"),
                "00".into(),
            )]),
        };
        let page = build(&inputs, &prov);
        // The page's own script is the only <script> element.
        assert_eq!(page.matches("<script>").count(), 1, "{page}");
        assert!(!page.contains("<img src=x"));
        assert!(!page.contains("<i>x</i>"));
        assert!(page.contains("&lt;script&gt;alert(1)&lt;/script&gt;"));
        assert!(page.contains("&lt;script&gt;alert(4)&lt;/script&gt;.png"));
    }

    #[test]
    fn gallery_cards_carry_group_flag_and_ra_c() {
        let page = build(
            &[Input::Scores(scores("a", "modular"))],
            &Provenance::default(),
        );
        assert_eq!(page.matches("<figure class=\"card\"").count(), 3);
        assert!(page.contains("data-group=\"modular\" data-qc=\"ok\" data-rac=\"2.5\""));
        assert!(page.contains("data-qc=\"warn\" data-rac=\"3.5\""));
        assert!(
            page.contains("data-group=\"&lt;i&gt;x&lt;/i&gt;\" data-qc=\"failed\" data-rac=\"\"")
        );
        // base64 of [1, 2, 3] = "AQID" (RFC 4648).
        assert!(page.contains("data:image/png;base64,AQID"));
        assert!(page.contains("1 failed") && page.contains("1 with quality-check warnings"));
        // No reference to anything outside the file.
        assert!(
            !page.contains("http://")
                || page.matches("http://").count()
                    == page.matches("http://www.w3.org/2000/svg").count()
        );
        assert!(!page.contains("https://"));
    }
}
