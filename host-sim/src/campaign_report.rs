//! `host-sim report`: one self-contained HTML page of a campaign, from its runs files.
//!
//! Every figure is derived again from the records, with the functions the commands use:
//! sweeps (records that set one parameter) give the tendency plots and the refined intervals
//! ([`crate::search::sweep::refined_interval`]) beside the paper's; an optimisation's records
//! give its optimum (the lowest objective, as `optimize` picks it) against Table 5, and from its
//! design points (tagged with their box) the sensitivity ([`crate::search::sensitivity`]);
//! `robust`'s records (one per plant variant) give the robustness distribution. No script, no link out: the page
//! opens with no network.

use std::collections::BTreeMap;
use std::fmt::Write as _;

use calibration_map::Upshift;
use serde_json::Value;

use crate::evaluate::{
    Indicators, GOAL_OUTPUT_PP_RPM, GOAL_TURBINE_OG_RPM, GOAL_TURBINE_SP_RPM, GOAL_T_SP_MS,
};
use crate::search::optimize::Evaluated;
use crate::search::sensitivity::sensitivity;
use crate::search::sweep::{holds, refined_interval};
use crate::search::{knob, Knob};

/// The refined intervals the paper reports for D2D3 at low throttle (its §5), by short name.
const PAPER_INTERVALS: [(&str, Option<f32>, Option<f32>); 5] = [
    ("FP", Some(2.3), Some(2.6)),
    ("FT", Some(190.0), Some(215.0)),
    ("KP", Some(1.3), Some(1.8)),
    ("DP5", None, Some(0.0075)),
    ("DP8", Some(-0.00125), Some(-0.00075)),
];

/// One record of a runs file, with the file it came from.
pub struct Record {
    pub file: String,
    pub line: usize,
    pub value: Value,
}

/// Reads runs files (JSON Lines); a line that is not a JSON object is an error naming it.
pub fn read(file: &str, text: &str) -> Result<Vec<Record>, String> {
    let mut out = Vec::new();
    for (k, line) in text.lines().enumerate() {
        if line.trim().is_empty() {
            continue;
        }
        let v: Value = serde_json::from_str(line)
            .map_err(|e| format!("{file}:{}: not a JSON record: {e}", k + 1))?;
        if !v.is_object() {
            return Err(format!("{file}:{}: not a JSON object", k + 1));
        }
        out.push(Record {
            file: file.to_string(),
            line: k + 1,
            value: v,
        });
    }
    Ok(out)
}

fn esc(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

/// The indicators of a record: nested (sweeps, optimisations) or flat (robustness).
fn indicators(v: &Value) -> Option<Indicators> {
    let src = v.get("indicators").unwrap_or(v);
    serde_json::from_value(src.clone()).ok()
}

fn params(v: &Value) -> Vec<(String, f64)> {
    v.get("params")
        .and_then(Value::as_object)
        .map(|m| {
            m.iter()
                .filter_map(|(k, x)| x.as_f64().map(|x| (k.clone(), x)))
                .collect()
        })
        .unwrap_or_default()
}

/// A design's or an optimiser's record (tagged so), whatever the number of parameters it sets.
fn is_design(v: &Value) -> bool {
    matches!(
        v.get("stage").and_then(Value::as_str),
        Some("design" | "search")
    )
}

/// A runs file of `robust`: every record a plant variant's run with no parameter set.
fn is_robustness_file(records: &[Record], file: &str) -> bool {
    let mine = || records.iter().filter(|r| r.file == file);
    mine().next().is_some()
        && mine().all(|r| {
            params(&r.value).is_empty() && r.value.get("plant").is_some_and(Value::is_object)
        })
}

/// The Table 5 rows: label, value, goal text, met.
fn table5(i: &Indicators) -> Vec<(&'static str, f64, String, bool)> {
    let g = i.goals();
    vec![
        (
            "&Delta;&omega;<sub>Turb-OG</sub> (rpm)",
            i.turbine_og_rpm,
            format!("|x| &lt; {GOAL_TURBINE_OG_RPM}"),
            g.turbine_og_rpm,
        ),
        (
            "&Delta;&omega;<sub>out</sub> (rpm)",
            i.output_pp_rpm,
            format!("|x| &lt; {GOAL_OUTPUT_PP_RPM}"),
            g.output_pp_rpm,
        ),
        (
            "&Delta;&omega;<sub>Turb-SP</sub> (rpm)",
            i.turbine_sp_rpm,
            format!("|x| &lt; {GOAL_TURBINE_SP_RPM}"),
            g.turbine_sp_rpm,
        ),
        (
            "t<sub>sp</sub> (ms)",
            i.t_sp_ms,
            format!("&le; {GOAL_T_SP_MS}"),
            g.t_sp_ms,
        ),
        (
            "t<sub>delay</sub> (ms)",
            i.t_delay_ms,
            "minimum".into(),
            true,
        ),
        ("jerk (m/s&sup3;)", i.jerk_m_s3, "minimum".into(), true),
        (
            "W<sub>f</sub> (kJ)",
            i.friction_work_kj,
            "minimum".into(),
            true,
        ),
        (
            "fill late (ms)",
            i.fill_late_ms,
            "&le; 10".into(),
            g.fill_complete,
        ),
    ]
}

/// A horizontal bar chart (SVG) of labelled shares in 0..=1.
fn bars(title: &str, items: &[(String, f64)]) -> String {
    let h = 24 * items.len() + 40;
    let mut s = format!(
        "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"720\" height=\"{h}\" role=\"img\" aria-label=\"{}\">",
        esc(title)
    );
    let _ = write!(
        s,
        "<text x=\"8\" y=\"18\" font-size=\"14\">{}</text>",
        esc(title)
    );
    for (k, (label, x)) in items.iter().enumerate() {
        let y = 30 + 24 * k;
        let w = (x.clamp(0.0, 1.0) * 400.0).round();
        let _ = write!(
            s,
            "<text x=\"8\" y=\"{}\" font-size=\"12\">{}</text><rect x=\"260\" y=\"{y}\" width=\"{w}\" height=\"16\" fill=\"#3b6ea5\"/><text x=\"{}\" y=\"{}\" font-size=\"12\">{:.1} %</text>",
            y + 12,
            esc(label),
            266.0 + w,
            y + 12,
            x * 100.0
        );
    }
    s.push_str("</svg>");
    s
}

/// A histogram (SVG) of `xs` with the goal's limit(s) marked.
fn histogram(title: &str, xs: &[f64], limit: Option<(f64, bool)>) -> String {
    let (mut lo, mut hi) = xs
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| {
            (a.min(*x), b.max(*x))
        });
    if let Some((l, two_sided)) = limit {
        hi = hi.max(l);
        if two_sided {
            lo = lo.min(-l);
        }
    }
    if !(lo.is_finite() && hi.is_finite()) {
        return String::new();
    }
    if hi - lo < 1e-9 {
        hi = lo + 1.0;
    }
    let n_bins = 20usize;
    let mut counts = vec![0usize; n_bins];
    for x in xs {
        let k = (((x - lo) / (hi - lo)) * n_bins as f64).floor() as usize;
        counts[k.min(n_bins - 1)] += 1;
    }
    let top = counts.iter().copied().max().unwrap_or(1).max(1) as f64;
    let (w, h, left, bottom) = (480.0, 160.0, 40.0, 30.0);
    let mut s = format!(
        "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{}\" height=\"{}\" role=\"img\" aria-label=\"{}\">",
        w + left + 10.0,
        h + bottom + 24.0,
        esc(title)
    );
    let _ = write!(
        s,
        "<text x=\"4\" y=\"16\" font-size=\"13\">{}</text>",
        esc(title)
    );
    let bw = w / n_bins as f64;
    for (k, c) in counts.iter().enumerate() {
        let bh = *c as f64 / top * h;
        let _ = write!(
            s,
            "<rect x=\"{:.1}\" y=\"{:.1}\" width=\"{:.1}\" height=\"{bh:.1}\" fill=\"#6a9fd4\"/>",
            left + k as f64 * bw,
            24.0 + h - bh,
            bw - 1.0
        );
    }
    let xpix = |x: f64| left + (x - lo) / (hi - lo) * w;
    if let Some((l, two_sided)) = limit {
        let ls: Vec<f64> = if two_sided { vec![-l, l] } else { vec![l] };
        for x in ls {
            let _ = write!(
                s,
                "<line x1=\"{0:.1}\" x2=\"{0:.1}\" y1=\"24\" y2=\"{1:.1}\" stroke=\"#c0392b\" stroke-width=\"2\"/>",
                xpix(x),
                24.0 + h
            );
        }
    }
    let _ = write!(
        s,
        "<text x=\"{left}\" y=\"{:.0}\" font-size=\"11\">{lo:.1}</text><text x=\"{:.0}\" y=\"{:.0}\" font-size=\"11\" text-anchor=\"end\">{hi:.1}</text><text x=\"4\" y=\"{:.0}\" font-size=\"11\">{}</text>",
        24.0 + h + 16.0,
        left + w,
        24.0 + h + 16.0,
        24.0 + 10.0,
        top as usize
    );
    s.push_str("</svg>");
    s
}

/// A sweep series: shift, throttle and the parameter it sets.
type SeriesKey = (String, String, String);

/// The whole page.
pub fn html(records: &[Record], sources: &[String]) -> Result<String, String> {
    let mut sweeps: BTreeMap<SeriesKey, Vec<(f64, Option<Indicators>)>> = BTreeMap::new();
    // Optimisations' and designs' records, and plant variants, by shift and throttle.
    let mut multi: BTreeMap<(String, String), Vec<&Record>> = BTreeMap::new();
    let mut variants: BTreeMap<(String, String), Vec<Indicators>> = BTreeMap::new();
    let robustness_files: Vec<&str> = records
        .iter()
        .map(|r| r.file.as_str())
        .collect::<std::collections::BTreeSet<_>>()
        .into_iter()
        .filter(|f| is_robustness_file(records, f))
        .collect();
    for r in records {
        let v = &r.value;
        let shift = v
            .get("shift")
            .and_then(Value::as_str)
            .unwrap_or("")
            .to_string();
        let thr = v
            .get("throttle_pct")
            .and_then(Value::as_f64)
            .unwrap_or(f64::NAN);
        let ps = params(v);
        let robust_stage = v.get("stage").and_then(Value::as_str) == Some("robust");
        if robust_stage || robustness_files.contains(&r.file.as_str()) {
            if let Some(i) = indicators(v) {
                variants
                    .entry((shift, format!("{thr}")))
                    .or_default()
                    .push(i);
            }
        } else if ps.len() == 1 && !is_design(v) {
            sweeps
                .entry((shift, format!("{thr}"), ps[0].0.clone()))
                .or_default()
                .push((ps[0].1, indicators(v)));
        } else if !ps.is_empty() {
            multi.entry((shift, format!("{thr}"))).or_default().push(r);
        }
    }
    let mut body = String::new();
    let mut toc = Vec::new();

    // Sweeps.
    if !sweeps.is_empty() {
        toc.push(("sweeps", "Tendencies and refined intervals"));
        body.push_str("<section id=\"sweeps\"><h2>Tendencies and refined intervals</h2>\n");
        body.push_str("<table><tr><th>shift</th><th>throttle (%)</th><th>parameter</th><th>points</th><th>refined interval</th><th>the paper's (D2D3, low throttle)</th></tr>\n");
        let mut plots = String::new();
        for ((shift, thr, name), pts) in &mut sweeps {
            pts.sort_by(|a, b| a.0.total_cmp(&b.0));
            let u = Upshift::ALL
                .iter()
                .copied()
                .find(|u| u.name() == shift.as_str());
            let k: Option<Knob> = u.and_then(|u| knob(u, name).ok());
            let unit = k.map_or("", |k| k.param.item.unit.display());
            let refined = k.and_then(|k| {
                refined_interval(
                    &pts.iter()
                        .map(|(x, i)| (*x as f32, i.is_some_and(|i| holds(k.phase, &i))))
                        .collect::<Vec<_>>(),
                )
            });
            let paper = k
                .filter(|_| shift == "D2D3")
                .and_then(|k| PAPER_INTERVALS.iter().find(|(s, _, _)| *s == k.short))
                .map_or("&ndash;".to_string(), |(_, a, b)| {
                    let f = |x: &Option<f32>| x.map_or("&ndash;".to_string(), |x| format!("{x}"));
                    format!("[{}, {}] {}", f(a), f(b), esc(unit))
                });
            let short = k.map_or(name.as_str(), |k| k.short);
            let _ = writeln!(
                body,
                "<tr><td>{}</td><td>{}</td><td>{} <small>({})</small></td><td>{}</td><td>{}</td><td>{paper}</td></tr>",
                esc(shift),
                esc(thr),
                esc(short),
                esc(name),
                pts.len(),
                refined.map_or("none meets the phase's goals".to_string(), |[a, b]| format!("[{a}, {b}] {}", esc(unit)))
            );
            let xs: Vec<f64> = pts.iter().map(|p| p.0).collect();
            let col = |f: fn(&Indicators) -> f64| -> Vec<f64> {
                pts.iter()
                    .map(|p| p.1.map_or(f64::NAN, |i| f(&i)))
                    .collect()
            };
            let svg = crate::plot::tendency(
                &format!("{shift} at {thr} %: sweep of {short}"),
                &format!("{short} ({unit})"),
                &xs,
                &[
                    (
                        "dw_Turb-OG (rpm)",
                        col(|i| i.turbine_og_rpm),
                        Some(GOAL_TURBINE_OG_RPM),
                    ),
                    (
                        "dw_out (rpm)",
                        col(|i| i.output_pp_rpm),
                        Some(GOAL_OUTPUT_PP_RPM),
                    ),
                    (
                        "dw_Turb-SP (rpm)",
                        col(|i| i.turbine_sp_rpm),
                        Some(GOAL_TURBINE_SP_RPM),
                    ),
                    ("t_sp (ms)", col(|i| i.t_sp_ms), Some(GOAL_T_SP_MS)),
                    ("fill late (ms)", col(|i| i.fill_late_ms), Some(10.0)),
                ],
            )?;
            let _ = writeln!(plots, "<figure>{svg}</figure>");
        }
        body.push_str("</table>\n");
        body.push_str(&plots);
        body.push_str("</section>\n");
    }

    // Optimum and sensitivity, for each shift and throttle.
    if !multi.is_empty() {
        toc.push(("optimum", "The optimum against Table 5"));
        body.push_str("<section id=\"optimum\"><h2>The optimum against Table 5</h2>\n");
        for (key, recs) in &multi {
            group_heading(&mut body, multi.len(), key);
            optimum(&mut body, recs);
        }
        body.push_str("</section>\n");
        toc.push(("sensitivity", "Sensitivity"));
        body.push_str("<section id=\"sensitivity\"><h2>Sensitivity</h2>\n");
        for (key, recs) in &multi {
            group_heading(&mut body, multi.len(), key);
            // The design points, tagged with the box they were drawn in.
            let design: Vec<&Record> = recs
                .iter()
                .copied()
                .filter(|r| r.value.get("stage").and_then(Value::as_str) == Some("design"))
                .collect();
            sensitivity_section(&mut body, &design);
        }
        body.push_str("</section>\n");
    }

    // Robustness, for each shift and throttle.
    if !variants.is_empty() {
        toc.push(("robustness", "Robustness over plant variants"));
        body.push_str("<section id=\"robustness\"><h2>Robustness over plant variants</h2>\n");
        for (key, vs) in &variants {
            group_heading(&mut body, variants.len(), key);
            robustness(&mut body, vs);
        }
        body.push_str("</section>\n");
    }

    if toc.is_empty() {
        return Err("the runs hold no sweep, optimisation or robustness records".into());
    }
    let mut page = String::new();
    page.push_str("<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n<title>Shift calibration campaign</title>\n");
    page.push_str("<style>body{font-family:sans-serif;max-width:1040px;margin:1em auto;color:#222}table{border-collapse:collapse;margin:.5em 0}td,th{border:1px solid #bbb;padding:2px 8px;text-align:left}.pass{color:#1e7b34}.fail{color:#b03a2e;font-weight:bold}figure{margin:.5em 0}</style>\n</head>\n<body>\n");
    page.push_str("<h1>Shift calibration campaign</h1>\n");
    let _ = writeln!(
        page,
        "<p>{} records from {}.</p>\n<nav><ul>{}</ul></nav>",
        records.len(),
        sources
            .iter()
            .map(|s| format!("<code>{}</code>", esc(s)))
            .collect::<Vec<_>>()
            .join(", "),
        toc.iter()
            .map(|(id, t)| format!("<li><a href=\"#{id}\">{t}</a></li>"))
            .collect::<String>()
    );
    page.push_str(&body);
    page.push_str("</body>\n</html>\n");
    Ok(page)
}

/// A shift-and-throttle group's heading, when a section holds more than one group.
fn group_heading(body: &mut String, groups: usize, (shift, thr): &(String, String)) {
    if groups > 1 {
        let _ = writeln!(body, "<h3>{} at {} %</h3>", esc(shift), esc(thr));
    }
}

/// The lowest objective of an optimisation's (or a design's) records, against Table 5.
fn optimum(body: &mut String, recs: &[&Record]) {
    let Some(best) = recs.iter().min_by(|a, b| {
        let o = |r: &Record| {
            r.value
                .get("objective")
                .and_then(Value::as_f64)
                .unwrap_or(f64::INFINITY)
        };
        o(a).total_cmp(&o(b))
    }) else {
        return;
    };
    let _ = writeln!(
        body,
        "<p>The lowest objective of {} evaluations ({}, line {}): {:.4}.</p>",
        recs.len(),
        esc(&best.file),
        best.line,
        best.value
            .get("objective")
            .and_then(Value::as_f64)
            .unwrap_or(f64::NAN)
    );
    body.push_str("<table><tr><th>parameter</th><th>value</th></tr>\n");
    for (n, x) in params(&best.value) {
        let _ = writeln!(body, "<tr><td>{}</td><td>{x}</td></tr>", esc(&n));
    }
    body.push_str("</table>\n");
    if let Some(i) = indicators(&best.value) {
        body.push_str("<table><tr><th>indicator</th><th>value</th><th>goal (Table 5)</th><th>verdict</th></tr>\n");
        for (label, x, goal, met) in table5(&i) {
            let _ = writeln!(
                body,
                "<tr><td>{label}</td><td>{x:.3}</td><td>{goal}</td><td class=\"{}\">{}</td></tr>",
                if met { "pass" } else { "fail" },
                if met { "pass" } else { "FAIL" }
            );
        }
        body.push_str("</table>\n");
    }
}

/// The sensitivity of a design's tagged records, or why there is none.
fn sensitivity_section(body: &mut String, design: &[&Record]) {
    match sensitivity_of(design) {
        Some(s) => {
            let _ = writeln!(
                body,
                "<p>Quadratic response surface of log(objective) on the {} design points, R&sup2; {:.2}: the share of its variance each parameter's own terms carry, and each pair's interaction.</p>",
                s.samples, s.r_squared
            );
            let mut items: Vec<(String, f64)> =
                s.main.iter().map(|(n, x)| (n.clone(), *x)).collect();
            items.extend(
                s.interactions
                    .iter()
                    .take(6)
                    .map(|(a, b, x)| (format!("{a} x {b}"), *x)),
            );
            body.push_str(&bars("share of variance", &items));
        }
        None => body.push_str("<p>No sensitivity: the runs hold no single-case design tagged with its box (written by <code>host-sim optimize --runs</code>, <code>plan design</code> or <code>plan all</code>), or too few points for the surface (a quadratic in d parameters needs more than 1 + 2d + d(d&minus;1)/2).</p>\n"),
    }
}

/// The shares of plant variants meeting each goal and each indicator's distribution.
fn robustness(body: &mut String, variants: &[Indicators]) {
    let n = variants.len() as f64;
    let share =
        |f: &dyn Fn(&Indicators) -> bool| variants.iter().filter(|i| f(i)).count() as f64 / n;
    let items = vec![
        ("every goal".to_string(), share(&|i| i.all_goals())),
        ("Table 5's four".to_string(), share(&|i| i.goals().table5())),
        (
            "dw_Turb-OG".to_string(),
            share(&|i| i.goals().turbine_og_rpm),
        ),
        ("dw_out".to_string(), share(&|i| i.goals().output_pp_rpm)),
        (
            "dw_Turb-SP".to_string(),
            share(&|i| i.goals().turbine_sp_rpm),
        ),
        ("t_sp".to_string(), share(&|i| i.goals().t_sp_ms)),
        (
            "fill complete".to_string(),
            share(&|i| i.goals().fill_complete),
        ),
        ("no phase limit".to_string(), share(&|i| !i.timed_out)),
    ];
    let _ = writeln!(body, "<p>{} plant variants.</p>", variants.len());
    body.push_str(&bars("share of variants meeting each goal", &items));
    let col = |f: fn(&Indicators) -> f64| -> Vec<f64> { variants.iter().map(f).collect() };
    for (title, xs, lim) in [
        (
            "dw_Turb-OG (rpm)",
            col(|i| i.turbine_og_rpm),
            Some((GOAL_TURBINE_OG_RPM, true)),
        ),
        (
            "dw_out (rpm)",
            col(|i| i.output_pp_rpm),
            Some((GOAL_OUTPUT_PP_RPM, true)),
        ),
        (
            "dw_Turb-SP (rpm)",
            col(|i| i.turbine_sp_rpm),
            Some((GOAL_TURBINE_SP_RPM, true)),
        ),
        ("t_sp (ms)", col(|i| i.t_sp_ms), Some((GOAL_T_SP_MS, false))),
        (
            "fill late (ms)",
            col(|i| i.fill_late_ms),
            Some((10.0, false)),
        ),
    ] {
        let _ = writeln!(body, "<figure>{}</figure>", histogram(title, &xs, lim));
    }
}

/// The sensitivity of an optimisation's design, fitted again from its tagged records.
fn sensitivity_of(design: &[&Record]) -> Option<crate::search::sensitivity::Sensitivity> {
    let first = design.first()?;
    let bx = first.value.get("box")?.as_object()?;
    let u = Upshift::ALL
        .iter()
        .copied()
        .find(|u| Some(u.name()) == first.value.get("shift").and_then(Value::as_str))?;
    let mut knobs = Vec::new();
    for (name, b) in bx {
        let mut k = knob(u, name).ok()?;
        k.lo = b.get(0)?.as_f64()? as f32;
        k.hi = b.get(1)?.as_f64()? as f32;
        knobs.push(k);
    }
    // One record per design point: a multi-case design (several records per point) has an
    // aggregate objective the records do not carry.
    let mut seen = std::collections::BTreeSet::new();
    let mut pts = Vec::new();
    for r in design {
        let ps = params(&r.value);
        let key = format!("{ps:?}");
        if !seen.insert(key) {
            return None;
        }
        let unit: Option<Vec<f64>> = knobs
            .iter()
            .map(|k| {
                let x = ps.iter().find(|(n, _)| *n == k.param.to_string())?.1;
                Some((x - f64::from(k.lo)) / (f64::from(k.hi) - f64::from(k.lo)))
            })
            .collect();
        pts.push(Evaluated {
            unit: unit?,
            values: Vec::new(),
            per_case: Vec::new(),
            value: r.value.get("objective")?.as_f64()?,
        });
    }
    sensitivity(&knobs, &pts, |e| e.value)
}
