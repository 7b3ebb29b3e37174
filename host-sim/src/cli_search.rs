//! `host-sim sweep | optimize | robust | adapt`: the search commands, as testable functions.

use std::path::{Path, PathBuf};

use calibration_map::Upshift;
use serde_json::{json, Value};

use crate::batch::ShiftCase;
use crate::cli::{check_throttle, check_throttle_of, load_values, parse_upshift, Result};
use crate::evaluate::Indicators;
use crate::limits::{at_most, read_input, MAX_BUDGET, MAX_SAMPLES, MAX_SWEEP_POINTS};
use crate::outfile::Outputs;
use crate::search::adapt::{
    drive_population, population, summarise as summarise_adapt, trace_cycle, Drive, Wear,
};
use crate::search::campaign::Campaign;
use crate::search::optimize::{optimize_in, Aggregate, Optimum};
use crate::search::robust::{summarise, variations};
use crate::search::sweep::sweep;
use crate::search::{knob, values_file, Knob};
use crate::{plot, report};

/// Options shared by the search commands.
#[derive(Clone, Debug, Default)]
pub struct Common {
    pub threads: usize,
    pub json: bool,
    pub runs: Option<PathBuf>,
    pub progress: bool,
}

fn runs_path(c: &Common, default: String) -> PathBuf {
    c.runs
        .clone()
        .unwrap_or_else(|| PathBuf::from("runs").join(default))
}

fn finite(name: &str, v: f64) -> Result<()> {
    if v.is_finite() {
        Ok(())
    } else {
        Err(format!("{name} {v}: not a finite number"))
    }
}

/// The outputs of a search command: the runs file (its default directory created at commit)
/// and any other outputs, checked against the inputs before any work.
fn search_outputs(
    common: &Common,
    runs: &Path,
    inputs: &[Option<&Path>],
    others: &[Option<&Path>],
) -> Result<Outputs> {
    let mut out = Outputs::new();
    for i in inputs {
        out.input(*i);
    }
    if common.runs.is_some() {
        out.output(Some(runs));
    } else {
        out.output_in_new_dir(runs);
    }
    for o in others {
        out.output(*o);
    }
    out.check()?;
    Ok(out)
}

/// The plant population a robustness or adaptation command runs on: the throttle, the base
/// calibration, how many plant samples and their seed.
#[derive(Clone, Copy, Debug)]
pub struct Population<'a> {
    pub throttle: f64,
    pub values: Option<&'a Path>,
    pub samples: usize,
    pub seed: u64,
}

impl Population<'_> {
    /// Throttle and sample count checked.
    fn check(&self) -> Result<()> {
        check_throttle(self.throttle)?;
        check_samples(self.samples)
    }
}

/// A count of drive cycles per sample under `flag`: at least one, at most
/// [`MAX_ADAPT_SHIFTS`].
fn check_cycles(flag: &str, n: usize, what: &str) -> Result<()> {
    if n == 0 {
        return Err(format!("{flag} 0: at least one {what} is needed"));
    }
    at_most(flag, n, MAX_ADAPT_SHIFTS, &format!("{what}s per sample"))
}

/// `--wear` (%): finite, 0..=50 %.
fn check_wear(wear_pct: f64) -> Result<Wear> {
    finite("--wear", wear_pct)?;
    if !(0.0..=50.0).contains(&wear_pct) {
        return Err(format!("--wear {wear_pct}: must be within 0..=50 %"));
    }
    Ok(Wear::of(wear_pct / 100.0))
}

/// `--throttles`: at least one, each within 0..=100 %, none twice (a cell run twice would
/// write runs no one could tell apart).
fn check_throttles(throttles: &[f64]) -> Result<()> {
    if throttles.is_empty() {
        return Err("--throttles: at least one throttle is needed".into());
    }
    for (k, t) in throttles.iter().enumerate() {
        check_throttle_of("--throttles", *t)?;
        if throttles[..k].contains(t) {
            return Err(format!("--throttles: {t} given twice"));
        }
    }
    Ok(())
}

/// `--samples`: at least one plant sample, at most [`MAX_SAMPLES`].
fn check_samples(samples: usize) -> Result<()> {
    if samples == 0 {
        return Err("--samples 0: at least one plant sample is needed".into());
    }
    at_most("--samples", samples, MAX_SAMPLES, "plant samples")
}

/// `host-sim shift`'s unit of a population and its learning before the shift.
#[derive(Clone, Copy, Debug)]
pub struct UnitShift {
    /// Plant sample of `robust`'s and `adapt`'s draw (`None`: the nominal unit), of a draw of
    /// `samples` (64) with `seed` (1).
    pub unit: Option<usize>,
    pub samples: Option<usize>,
    pub seed: Option<u64>,
    /// Learning shifts before the traced one.
    pub adapted: usize,
    /// The sequence the wear is spread over (`None`: `adapted` + 1, the traced shift its last).
    pub shifts: Option<usize>,
    /// Wear over it (%; `None`: 5, `adapt`'s default).
    pub wear_pct: Option<f64>,
}

impl UnitShift {
    /// Whether a unit or learning was asked for (else the nominal unit, unadapted; the draw's
    /// and the wear's options alone are refused by [`unit_shift`]).
    pub fn asked(&self) -> bool {
        self.unit.is_some()
            || self.adapted > 0
            || self.shifts.is_some()
            || self.samples.is_some()
            || self.seed.is_some()
            || self.wear_pct.is_some()
    }
}

/// `host-sim shift --unit N --adapted K …`: the shift of cycle K + 1 of `adapt`'s sequence for
/// plant sample N (the same run as there), with its trace, the offsets it ran on, what it
/// taught, and the same shift on an erased region beside it.
pub fn unit_shift(
    name: &str,
    throttle: f64,
    values: Option<&Path>,
    as_json: bool,
    files: crate::cli::TraceFiles<'_>,
    w: UnitShift,
) -> Result<String> {
    let u = parse_upshift(name)?;
    check_throttle(throttle)?;
    if w.unit.is_none() {
        if let Some(flag) = [w.samples.map(|_| "--samples"), w.seed.map(|_| "--seed")]
            .into_iter()
            .flatten()
            .next()
        {
            return Err(format!(
                "{flag} picks the draw of --unit N: give --unit too"
            ));
        }
    }
    if w.wear_pct.is_some() && w.adapted == 0 && w.shifts.is_none() {
        return Err(
            "--wear is spread over the learning shifts: give --adapted K or --shifts M too".into(),
        );
    }
    let (samples, seed) = (w.samples.unwrap_or(64), w.seed.unwrap_or(1));
    let wear_pct = w.wear_pct.unwrap_or(5.0);
    check_samples(samples)?;
    if let Some(n) = w.unit {
        if n >= samples {
            return Err(format!(
                "--unit {n}: the draw has units 0..={} (--samples {samples})",
                samples - 1
            ));
        }
    }
    at_most(
        "--adapted",
        w.adapted,
        MAX_ADAPT_SHIFTS - 1,
        "learning shifts",
    )?;
    let shifts = w.shifts.unwrap_or(w.adapted + 1);
    check_cycles("--shifts", shifts, "shift")?;
    if shifts <= w.adapted {
        return Err(format!(
            "--shifts {shifts}: the sequence must reach the traced shift, after --adapted {} (at least {})",
            w.adapted,
            w.adapted + 1
        ));
    }
    let wear = check_wear(wear_pct)?;
    let out = crate::cli::trace_outputs(&[values], files)?;
    let cal = load_values(values)?;
    let plant = match w.unit {
        Some(n) => variations(samples, seed)
            .into_iter()
            .nth(n)
            .ok_or("no such unit")?,
        None => crate::scenario::PlantVariation::default(),
    };
    let t = trace_cycle(u, throttle, &cal, &plant, w.adapted, shifts, wear);
    let ind = t.cycle.indicators.clone()?;
    let who = match w.unit {
        Some(n) => format!("unit #{n} of {samples} (seed {seed})"),
        None => "the nominal unit".to_string(),
    };
    let title = format!(
        "{} power-on upshift at {throttle} % throttle, {who}, shift {} of {shifts} (wear {} % over them)",
        u.name(),
        w.adapted + 1,
        wear_pct
    );
    crate::cli::write_trace(out, &t.samples, &title, &cal, files)?;
    let ran = t.ran_on.mixed(t.cycle.share);
    let band = t.cycle.step.map(|s| s.band);
    // The off-going's learned release in the shift's band (none on D1D2's one-way clutch).
    let release = u
        .off_going()
        .and_then(|_| band.and_then(|b| u.pick(&ran.release_bar).get(b).copied()));
    let ran_on = json!({
        "fill_time_ms": band.and_then(|b| u.pick(&ran.fill_time_ms).get(b).copied()),
        "band": band,
        "kiss_bar": u.on_coming().pick(&ran.kiss_bar),
        "gain_pct": u.pick(&ran.gain_pct),
        "release_bar": release,
    });
    if as_json {
        let mut v = report::json(&ind);
        v["shift"] = json!(u.name());
        v["throttle_pct"] = json!(throttle);
        v["unit"] = json!(w.unit);
        v["seed"] = json!(seed);
        v["samples"] = json!(samples);
        v["adapted_shifts"] = json!(w.adapted);
        v["shifts"] = json!(shifts);
        v["wear_pct"] = json!(wear_pct);
        v["plant"] = json!(t.plant);
        v["ran_on"] = ran_on;
        v["learned"] = learned_json(u, &t.cycle);
        v["unadapted"] = match &t.unadapted {
            Ok(i) => report::json(i),
            Err(e) => json!({ "error": e }),
        };
        return Ok(serde_json::to_string_pretty(&v).map_err(|e| e.to_string())? + "\n");
    }
    let src = values.map_or("built-in defaults".to_string(), |p| p.display().to_string());
    let mut text = report::table(&format!("{title} (calibration: {src})"), &ind);
    let p = &t.plant;
    text.push_str(&format!(
        "  the unit: friction x{:.3}, return springs {:+.3} bar, fill volume x{:.3}, torque estimate {:+.1} %, oil {:.1} degC, tone wheels at {:.3} turns\n",
        p.mu_scale.unwrap_or(1.0),
        p.spring_offset_bar.unwrap_or(0.0),
        p.fill_volume_scale.unwrap_or(1.0),
        100.0 * p.torque_estimate_error.unwrap_or(0.0),
        p.oil_temp_degc.unwrap_or(crate::plant::params::PlantParams::default().hydraulics.oil_temp_degc),
        p.tone_wheel_turns.unwrap_or(0.0),
    ));
    text.push_str(&format!(
        "  ran on, after {} learning shifts: fill time {} ms, {} kiss point {:+.3} bar, gain {:+.2} %{}\n",
        w.adapted,
        band.and_then(|b| u.pick(&ran.fill_time_ms).get(b).copied())
            .map_or("-".to_string(), |x| format!("{x:+.2}")),
        u.on_coming().name(),
        u.on_coming().pick(&ran.kiss_bar),
        u.pick(&ran.gain_pct),
        match (u.off_going(), release) {
            (Some(og), Some(r)) => format!(", {} release {r:+.3} bar", og.name()),
            _ => String::new(),
        },
    ));
    text.push_str(&match t.cycle.step {
        Some(st) => match st.skipped {
            Some(why) => format!("  taught nothing: {}\n", why.name()),
            None => format!(
                "  taught: fill time {:+.2} ms, kiss point {:+.3} bar, gain {:+.2} %, release {:+.3} bar\n",
                st.fill_time_ms, st.kiss_bar, st.gain_pct, st.release_bar
            ),
        },
        None => "  the monitor saw no power-on upshift\n".to_string(),
    });
    text.push_str(&match &t.unadapted {
        Ok(i) => {
            let g = i.goals();
            format!(
                "  unadapted (the same shift on an erased region): t_sp {:.0} ms, dw_Turb-OG {:.2} rpm, dw_out {:.2} rpm, dw_Turb-SP {:.1} rpm; Table 5 {}\n",
                i.t_sp_ms,
                i.turbine_og_rpm,
                i.output_pp_rpm,
                i.turbine_sp_rpm,
                if g.table5() { "met" } else { "not met" }
            )
        }
        Err(e) => format!("  unadapted: {e}\n"),
    });
    for f in files.all() {
        text.push_str(&format!("  wrote {}\n", f.display()));
    }
    Ok(text)
}

fn indicator_fields(i: &Indicators) -> Value {
    report::json(i)
}

/// A sweep as asked for: the upshift, throttle, parameter, interval and base values.
pub struct SweepSpec<'a> {
    pub shift: &'a str,
    pub throttle: f64,
    pub param: &'a str,
    pub from: Option<f64>,
    pub to: Option<f64>,
    pub step: Option<f64>,
    pub values: Option<&'a Path>,
}

/// A sweep resolved: its knob and interval.
pub struct SweepSetup {
    pub upshift: Upshift,
    pub knob: Knob,
    pub from: f64,
    pub to: f64,
    pub step: f64,
}

impl SweepSpec<'_> {
    /// Table 6's interval and the paper's step unless given; each checked (finite, a positive
    /// step, a non-empty interval inside the parameter's range, at most [`MAX_SWEEP_POINTS`]
    /// points).
    pub fn resolve(&self) -> Result<SweepSetup> {
        let u = parse_upshift(self.shift)?;
        check_throttle(self.throttle)?;
        let k = knob(u, self.param)?;
        let (from, to, step) = (
            self.from.unwrap_or(f64::from(k.lo)),
            self.to.unwrap_or(f64::from(k.hi)),
            self.step.unwrap_or(f64::from(k.step)),
        );
        finite("--from", from)?;
        finite("--to", to)?;
        finite("--step", step)?;
        if step <= 0.0 {
            return Err(format!("--step {step}: must be greater than 0"));
        }
        if from >= to {
            return Err(format!(
                "--from {from} --to {to}: the interval is empty or inverted"
            ));
        }
        for (flag, v) in [("--from", from), ("--to", to)] {
            if !k.param.accepts(v as f32) {
                return Err(format!(
                    "{flag} {v}: {} allows only [{}, {}] {}",
                    k.param,
                    k.param.item.min,
                    k.param.item.max,
                    k.param.item.unit.display()
                ));
            }
        }
        if (to - from) / step > MAX_SWEEP_POINTS as f64 {
            return Err(format!(
                "--step {step}: more than {MAX_SWEEP_POINTS} points between {from} and {to} (the limit of one sweep)"
            ));
        }
        Ok(SweepSetup {
            upshift: u,
            knob: k,
            from,
            to,
            step,
        })
    }
}

/// `host-sim sweep`.
pub fn sweep_cmd(
    spec: &SweepSpec<'_>,
    plot_path: Option<&Path>,
    common: &Common,
) -> Result<String> {
    let SweepSetup {
        upshift: u,
        knob: k,
        from,
        to,
        step,
    } = spec.resolve()?;
    let (values, throttle) = (spec.values, spec.throttle);
    let runs = runs_path(
        common,
        format!("sweep-{}-{throttle}-{}.jsonl", u.name(), k.short),
    );
    let mut out = search_outputs(common, &runs, &[values], &[plot_path])?;
    let base = load_values(values)?;
    let c = Campaign::new(
        "sweep",
        vec![ShiftCase::new(u, throttle)],
        base,
        common.threads,
        common.progress,
    )?;
    let s = sweep(&c, 0, &base, &k, from as f32, to as f32, step as f32);
    // Render first, write after: an error leaves nothing behind.
    let svg = match plot_path {
        Some(_) => {
            let ok: Vec<&crate::search::sweep::Point> =
                s.points.iter().filter(|p| p.indicators.is_some()).collect();
            let xs: Vec<f64> = ok.iter().map(|p| f64::from(p.value)).collect();
            let col = |f: &dyn Fn(&Indicators) -> f64| {
                ok.iter()
                    .filter_map(|p| p.indicators.as_ref().map(f))
                    .collect::<Vec<f64>>()
            };
            let series = vec![
                ("dw_Turb-OG (rpm)", col(&|i| i.turbine_og_rpm), Some(30.0)),
                ("fill dip (m/s2)", col(&|i| i.fill_dip_m_s2), None),
                ("t_delay (ms)", col(&|i| i.t_delay_ms), None),
                ("dw_out (rpm)", col(&|i| i.output_pp_rpm), Some(10.0)),
                ("dw_Turb-SP (rpm)", col(&|i| i.turbine_sp_rpm), Some(250.0)),
                ("t_sp (ms)", col(&|i| i.t_sp_ms), None),
                ("jerk (m/s3)", col(&|i| i.jerk_m_s3), None),
                ("W_f (kJ)", col(&|i| i.friction_work_kj), None),
                (
                    "phase score",
                    ok.iter().map(|p| p.score.unwrap_or(f64::NAN)).collect(),
                    None,
                ),
            ];
            let title = format!("{} {} sweep at {throttle} % throttle", u.name(), k.short);
            Some(plot::tendency(
                &title,
                &format!("{} ({})", k.param, s.unit),
                &xs,
                &series,
            )?)
        }
        None => None,
    };
    out.stage(&runs, c.jsonl());
    if let (Some(p), Some(svg)) = (plot_path, svg) {
        out.stage(p, svg);
    }
    out.commit()?;
    if common.json {
        let points: Vec<Value> = s
            .points
            .iter()
            .map(|p| {
                let mut v = p.indicators.as_ref().map_or(json!({}), indicator_fields);
                v["value"] = json!(p.value);
                v["phase_goals"] = json!(p.phase_goals);
                v["score"] = json!(p.score);
                if let Some(e) = &p.error {
                    v["error"] = json!(e);
                }
                v
            })
            .collect();
        let out = json!({
            "shift": u.name(), "throttle_pct": throttle, "param": s.param, "short": s.short, "unit": s.unit,
            "phase": s.phase, "phase_goals": s.goals, "points": points, "refined": s.refined, "best": s.best,
            "runs_file": runs.display().to_string(),
        });
        return Ok(serde_json::to_string_pretty(&out).map_err(|e| e.to_string())? + "\n");
    }
    let mut t = format!(
        "{} sweep of {} ({}) at {throttle} % throttle: {} points, phase goals {:?}\n",
        u.name(),
        s.param,
        s.unit,
        s.points.len(),
        s.goals
    );
    t.push_str(
        "      value  t_delay    t_sp  dw_TurbOG   dip  late  dw_out  dw_TurbSP   jerk    W_f  goals  score\n",
    );
    for p in &s.points {
        match &p.indicators {
            Some(i) => t.push_str(&format!(
                "{:>11.5} {:>8.0} {:>7.0} {:>10.1} {:>5.2} {:>5.0} {:>7.1} {:>10.1} {:>6.2} {:>6.2}  {:>5}  {}\n",
                p.value,
                i.t_delay_ms,
                i.t_sp_ms,
                i.turbine_og_rpm,
                i.fill_dip_m_s2,
                i.fill_late_ms,
                i.output_pp_rpm,
                i.turbine_sp_rpm,
                i.jerk_m_s3,
                i.friction_work_kj,
                if p.phase_goals { "pass" } else { "FAIL" },
                p.score.map_or("-".into(), |s| format!("{s:.4}"))
            )),
            None => t.push_str(&format!(
                "{:>11.5}  error: {}\n",
                p.value,
                p.error.as_deref().unwrap_or("")
            )),
        }
    }
    match s.refined {
        Some([a, b]) => t.push_str(&format!("refined interval: [{a}, {b}] {}\n", s.unit)),
        None => t.push_str("refined interval: none (the phase goals hold at no swept value)\n"),
    }
    if let Some(b) = s.best {
        t.push_str(&format!("lowest score at {b} {}\n", s.unit));
    }
    t.push_str(&format!("{} runs saved to {}\n", c.runs(), runs.display()));
    if let Some(p) = plot_path {
        t.push_str(&format!("wrote {}\n", p.display()));
    }
    Ok(t)
}

/// Throttles `--all` optimises over.
pub const ALL_THROTTLES: [f64; 3] = [15.0, 30.0, 50.0];

fn optimum_json(u: Upshift, o: &Optimum, c: &Campaign) -> Value {
    let values: serde_json::Map<String, Value> = o
        .best
        .values
        .iter()
        .map(|(p, v)| (p.to_string(), json!(v)))
        .collect();
    let per_case: Vec<Value> = o
        .best
        .per_case
        .iter()
        .zip(&c.cases)
        .map(|(r, case)| {
            let mut v = r.indicators.as_ref().map_or(
                json!({"error": r.indicators.as_ref().err()}),
                indicator_fields,
            );
            v["throttle_pct"] = json!(case.case.throttle_pct);
            v["plant"] = json!(case.case.plant);
            v["objective"] = json!(r.objective.value);
            v
        })
        .collect();
    json!({
        "shift": u.name(),
        "values": values,
        "objective": o.best.value,
        "evaluations": o.evaluations,
        "runs": c.runs(),
        "cases": per_case,
        "sensitivity": o.sensitivity,
    })
}

fn optimum_text(u: Upshift, o: &Optimum, c: &Campaign, default: &[Option<Indicators>]) -> String {
    let mut t = format!(
        "{}: best objective {:.4} after {} points ({} runs on {} thread(s))\n",
        u.name(),
        o.best.value,
        o.evaluations,
        c.runs(),
        c.threads()
    );
    for (p, v) in &o.best.values {
        t.push_str(&format!("  {p} = {v}\n"));
    }
    for (k, (r, case)) in o.best.per_case.iter().zip(&c.cases).enumerate() {
        let label = format!(
            "  at {} % throttle{}",
            case.case.throttle_pct,
            if case.case.plant == Default::default() {
                String::new()
            } else {
                " (varied plant)".into()
            }
        );
        match &r.indicators {
            Ok(i) => {
                t.push_str(&report::table(&label, i));
                if let Some(Some(d)) = default.get(k) {
                    t.push_str(&format!(
                        "  defaults there: dw_out {:.1} rpm, dw_Turb-OG {:.1} rpm, t_sp {:.0} ms, jerk {:.1} m/s^3\n",
                        d.output_pp_rpm, d.turbine_og_rpm, d.t_sp_ms, d.jerk_m_s3
                    ));
                }
            }
            Err(e) => t.push_str(&format!("{label}: {e}\n")),
        }
    }
    if let Some(s) = &o.sensitivity {
        t.push_str(&format!(
            "  sensitivity (quadratic surface on {} design points, R² {:.2}):\n    main:",
            s.samples, s.r_squared
        ));
        for (n, v) in s.main.iter().take(8) {
            t.push_str(&format!(" {n} {:.0}%", v * 100.0));
        }
        t.push_str("\n    interactions:");
        for (a, b, v) in s.interactions.iter().take(5) {
            t.push_str(&format!(" {a}×{b} {:.1}%", v * 100.0));
        }
        t.push('\n');
    }
    t
}

/// `host-sim optimize`.
#[allow(clippy::too_many_arguments)]
pub fn optimize_cmd(
    shift: Option<&str>,
    all: bool,
    throttle: f64,
    budget: usize,
    seed: u64,
    robust: bool,
    samples: usize,
    values: Option<&Path>,
    box_file: Option<&Path>,
    out: Option<&Path>,
    common: &Common,
) -> Result<String> {
    check_throttle(throttle)?;
    check_budget(budget, "points per upshift")?;
    if robust && samples == 0 {
        return Err("--samples 0: a robust optimum needs at least one plant sample".into());
    }
    at_most("--samples", samples, MAX_SAMPLES, "plant samples")?;
    let shifts: Vec<Upshift> = match (shift, all) {
        (_, true) => Upshift::ALL.to_vec(),
        (Some(s), false) => vec![parse_upshift(s)?],
        (None, false) => return Err("give --shift D2D3 (or another upshift) or --all".into()),
    };
    let runs = runs_path(
        common,
        format!(
            "optimize-{}{}.jsonl",
            if all {
                "all".into()
            } else {
                shifts_name(shift)
            },
            if robust { "-robust" } else { "" }
        ),
    );
    let mut outputs = search_outputs(common, &runs, &[values, box_file], &[out])?;
    let entries = box_entries(box_file)?;
    let base = load_values(values)?;
    let mut cal = base;
    let mut reports = Vec::new();
    let mut text = String::new();
    let mut campaigns = Vec::new();
    for u in shifts {
        let throttles: Vec<f64> = if all {
            ALL_THROTTLES.to_vec()
        } else {
            vec![throttle]
        };
        let mut cases: Vec<ShiftCase> = throttles.iter().map(|t| ShiftCase::new(u, *t)).collect();
        let agg = if robust {
            let nominal = cases.clone();
            for v in variations(samples, seed ^ 0x5EED) {
                for c in &nominal {
                    cases.push(ShiftCase {
                        plant: v.clone(),
                        ..c.clone()
                    });
                }
            }
            Aggregate::Worst
        } else {
            Aggregate::Mean
        };
        let c = Campaign::new(
            &format!("optimize {}", u.name()),
            cases,
            cal,
            common.threads,
            common.progress,
        )?;
        let defaults: Vec<Option<Indicators>> = c
            .run_all_cases(&cal, &[vec![]])
            .first()
            .map_or(Vec::new(), |r| {
                r.iter().map(|x| x.indicators.clone().ok()).collect()
            });
        let knobs = crate::search::search_box(u, &entries)?;
        let o = optimize_in(&c, &cal, &knobs, budget, seed, agg)?;
        cal = o.calibration;
        text.push_str(&optimum_text(u, &o, &c, &defaults));
        reports.push(optimum_json(u, &o, &c));
        campaigns.push(c);
    }
    let header = format!(
        "Written by `host-sim optimize` ({}{}, budget {budget}, seed {seed}); values that differ from the defaults.",
        if all { "all upshifts at 15/30/50 %".to_string() } else { format!("{} at {throttle} %", shifts_name(shift)) },
        if robust { format!(", worst case over {samples} plant samples") } else { String::new() }
    );
    let values_text = values_file(&cal, &header);
    // The run log and the values file land together or not at all.
    let all_records: String = campaigns.iter().map(Campaign::jsonl).collect();
    outputs.stage(&runs, all_records);
    if let Some(p) = out {
        outputs.stage(p, values_text.clone());
    }
    outputs.commit()?;
    if common.json {
        let v = json!({"optima": reports, "values_file": out.map(|p| p.display().to_string()), "runs_file": runs.display().to_string()});
        return Ok(serde_json::to_string_pretty(&v).map_err(|e| e.to_string())? + "\n");
    }
    text.push_str(&format!("runs saved to {}\n", runs.display()));
    match out {
        Some(p) => text.push_str(&format!(
            "wrote {} (feed it to `cargo xtask calib hex --values`)\n",
            p.display()
        )),
        None => text.push_str(&format!(
            "best calibration as a values file:\n{values_text}"
        )),
    }
    Ok(text)
}

fn shifts_name(shift: Option<&str>) -> String {
    shift
        .and_then(Upshift::parse)
        .map_or("?".into(), |u| u.name().to_string())
}

/// `host-sim robust`; with `adapted` > 0 each sample is judged on its shift after that many
/// learning shifts (one per drive cycle, the adaptation region carried over).
pub fn robust_cmd(
    shift: &str,
    pop: &Population<'_>,
    adapted: usize,
    learned_at: Option<f64>,
    common: &Common,
) -> Result<String> {
    let Population {
        throttle,
        values,
        samples,
        seed,
    } = *pop;
    let u = parse_upshift(shift)?;
    pop.check()?;
    at_most("--adapted", adapted, MAX_ADAPT_SHIFTS, "learning shifts")?;
    if let Some(t) = learned_at {
        check_throttle_of("--learned-at", t)?;
        if adapted == 0 {
            return Err("--learned-at needs --adapted K (learning shifts)".into());
        }
    }
    let runs = runs_path(
        common,
        match learned_at {
            Some(t) => format!("robust-{}-{throttle}-learned-at-{t}.jsonl", u.name()),
            None => format!("robust-{}-{throttle}.jsonl", u.name()),
        },
    );
    let mut out = search_outputs(common, &runs, &[values], &[])?;
    let cal = load_values(values)?;
    let vars = variations(samples, seed);
    let (inds, jsonl): (Vec<std::result::Result<Indicators, String>>, String) = if adapted > 0 {
        let pool = thread_pool(common.threads)?;
        let drive = match learned_at {
            Some(t) => Drive {
                judged_at: Some(throttle),
                ..Drive::at(t)
            },
            None => Drive::at(throttle),
        };
        let seqs = population(u, drive, &cal, &vars, adapted + 1, Wear::NONE, &pool);
        let inds: Vec<_> = seqs
            .iter()
            .map(|s| {
                s.cycles
                    .last()
                    .map_or(Err("no shift".to_string()), |c| c.indicators.clone())
            })
            .collect();
        let mut text = String::new();
        for (k, (v, r)) in vars.iter().zip(&inds).enumerate() {
            let mut x = r
                .as_ref()
                .map_or_else(|e| json!({"error": e}), indicator_fields);
            x["run"] = json!(k);
            x["shift"] = json!(u.name());
            x["throttle_pct"] = json!(throttle);
            x["plant"] = json!(v);
            x["adapted_shifts"] = json!(adapted);
            if let Some(t) = learned_at {
                x["learned_at_pct"] = json!(t);
            }
            text.push_str(&x.to_string());
            text.push('\n');
        }
        (inds, text)
    } else {
        let cases: Vec<ShiftCase> = vars
            .iter()
            .map(|v| ShiftCase {
                plant: v.clone(),
                ..ShiftCase::new(u, throttle)
            })
            .collect();
        let c = Campaign::new("robust", cases, cal, common.threads, common.progress)?;
        let results: Vec<_> = c
            .run_all_cases(&cal, &[vec![]])
            .into_iter()
            .next()
            .unwrap_or_default();
        (
            results.iter().map(|r| r.indicators.clone()).collect(),
            c.jsonl(),
        )
    };
    let s = summarise(&inds);
    out.stage(&runs, jsonl);
    out.commit()?;
    if common.json {
        let per: Vec<Value> = vars
            .iter()
            .zip(&inds)
            .map(|(v, r)| {
                let mut x = r
                    .as_ref()
                    .map_or_else(|e| json!({"error": e}), indicator_fields);
                x["plant"] = json!(v);
                x
            })
            .collect();
        let v = json!({"shift": u.name(), "throttle_pct": throttle, "learned_at_pct": learned_at, "summary": s, "samples": per, "runs_file": runs.display().to_string()});
        return Ok(serde_json::to_string_pretty(&v).map_err(|e| e.to_string())? + "\n");
    }
    let mut t = format!(
        "{} at {throttle} % throttle over {samples} plant samples (mu ±20 %, spring ±0.2 bar, fill volume ±15 %, torque estimate ±10 %, oil 20–100 °C){}\n",
        u.name(),
        if adapted > 0 {
            format!(
                ", each after {adapted} learning shifts{}",
                learned_at.map_or(String::new(), |t| format!(" at {t} %"))
            )
        } else {
            String::new()
        }
    );
    t.push_str(&format!(
        "  every goal (Table 5's, the fill's, no phase limit) met in {:.0} % of samples; failed runs: {}\n",
        s.all_goals * 100.0,
        s.failed_runs
    ));
    for (g, f) in s.per_goal {
        t.push_str(&format!("  {g:<15} met in {:>5.1} %\n", f * 100.0));
    }
    if let Some(w) = &s.worst {
        t.push_str(&report::table("  worst case of each indicator", w));
    }
    t.push_str(&format!("runs saved to {}\n", runs.display()));
    Ok(t)
}

/// Most learning shifts per sample (`--shifts`, `--adapted`).
pub const MAX_ADAPT_SHIFTS: usize = 1000;

fn thread_pool(threads: usize) -> Result<rayon::ThreadPool> {
    at_most("--threads", threads, crate::limits::MAX_THREADS, "threads")?;
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .map_err(|e| format!("thread pool: {e}"))
}

/// `host-sim adapt`: per plant sample, `shifts` drive cycles with one upshift each, the learned
/// offsets carried over, the plant wearing by `wear_pct` % over the sequence.
#[allow(clippy::too_many_arguments)]
pub fn adapt_cmd(
    shift: &str,
    pop: &Population<'_>,
    shifts: usize,
    wear_pct: f64,
    judged_at: Option<f64>,
    also_at: Option<f64>,
    plot_path: Option<&Path>,
    common: &Common,
) -> Result<String> {
    let Population {
        throttle,
        values,
        samples,
        seed,
    } = *pop;
    let u = parse_upshift(shift)?;
    pop.check()?;
    for (flag, t) in [("--judged-at", judged_at), ("--also-at", also_at)] {
        if let Some(t) = t {
            check_throttle_of(flag, t)?;
        }
    }
    check_cycles("--shifts", shifts, "shift")?;
    let wear = check_wear(wear_pct)?;
    at_most(
        "--samples × (--shifts + 1, the unadapted reference)",
        samples.saturating_mul(shifts.saturating_add(1)),
        crate::limits::MAX_BUDGET,
        "shift runs",
    )?;
    let runs = runs_path(
        common,
        format!(
            "adapt-{}-{throttle}{}{}.jsonl",
            u.name(),
            also_at.map_or(String::new(), |t| format!("-also-at-{t}")),
            judged_at.map_or(String::new(), |t| format!("-judged-at-{t}"))
        ),
    );
    let mut out = search_outputs(common, &runs, &[values], &[plot_path])?;
    let cal = load_values(values)?;
    let vars = variations(samples, seed);
    let pool = thread_pool(common.threads)?;
    let drive = Drive {
        throttle,
        judged_at,
        also_at,
    };
    let seqs = population(u, drive, &cal, &vars, shifts, wear, &pool);
    let s = summarise_adapt(u, &seqs, &cal);
    let mut tag = json!({"throttle_pct": throttle, "wear_pct": wear_pct});
    if let Some(t) = judged_at {
        tag["judged_at_pct"] = json!(t);
    }
    if let Some(t) = also_at {
        tag["also_at_pct"] = json!(t);
    }
    out.stage(&runs, adapt_runs(u, &seqs, &tag));
    if let Some(p) = plot_path {
        let xs: Vec<f64> = (1..=shifts).map(|k| k as f64).collect();
        let median = |f: &dyn Fn(&Indicators) -> f64| -> Vec<f64> {
            (0..shifts)
                .map(|k| {
                    let mut v: Vec<f64> = seqs
                        .iter()
                        .filter_map(|q| q.cycles[k].indicators.as_ref().ok().map(f))
                        .collect();
                    v.sort_by(f64::total_cmp);
                    v.get(v.len() / 2).copied().unwrap_or(f64::NAN)
                })
                .collect()
        };
        let svg = plot::tendency(
            &format!(
                "{} at {throttle} %: adaptation over {shifts} shifts, {samples} plant samples",
                u.name()
            ),
            "shift",
            &xs,
            &[
                (
                    "every goal met (% of samples)",
                    s.all_goals.iter().map(|x| x * 100.0).collect(),
                    None,
                ),
                (
                    "Table 5's four met (% of samples)",
                    s.table5.iter().map(|x| x * 100.0).collect(),
                    None,
                ),
                (
                    "median |dw_Turb-OG| (rpm)",
                    median(&|i| i.turbine_og_rpm.abs()),
                    Some(crate::evaluate::GOAL_TURBINE_OG_RPM),
                ),
                (
                    "median fill late (ms)",
                    median(&|i| i.fill_late_ms),
                    Some(crate::evaluate::FILL_LATE_TOL_MS),
                ),
                (
                    "median |dw_out| (rpm)",
                    median(&|i| i.output_pp_rpm.abs()),
                    Some(crate::evaluate::GOAL_OUTPUT_PP_RPM),
                ),
            ],
        )?;
        out.stage(p, svg);
    }
    out.commit()?;
    if common.json {
        let per: Vec<Value> = seqs
            .iter()
            .map(|q| {
                json!({
                    "plant": q.plant,
                    "shifts": q.cycles.iter().map(|c| {
                        let mut x = c.indicators.as_ref().map_or_else(|e| json!({"error": e}), indicator_fields);
                        x["learned"] = learned_json(u, c);
                        x
                    }).collect::<Vec<_>>(),
                    "unadapted_last": q.unadapted_last.as_ref().map(|r| r.as_ref().map_or_else(|e| json!({"error": e}), indicator_fields)),
                })
            })
            .collect();
        let v = json!({"shift": u.name(), "throttle_pct": throttle, "judged_at_pct": judged_at, "also_at_pct": also_at, "wear_pct": wear_pct, "summary": s, "samples": per});
        return Ok(serde_json::to_string_pretty(&v).map_err(|e| e.to_string())? + "\n");
    }
    let mut t = format!(
        "{} at {throttle} % throttle{}{}: {samples} plant samples (mu ±20 %, spring ±0.2 bar, fill volume ±15 %, torque estimate ±10 %, oil 20–100 °C) × {shifts} shifts, wear {wear_pct} % (mu down, fill volume up) over the sequence\n",
        u.name(),
        also_at.map_or(String::new(), |t| format!(", learning at {t} % too in every cycle")),
        judged_at.map_or(String::new(), |t| format!(", each shift judged at {t} % on the offsets learned so far"))
    );
    t.push_str("  every goal (Table 5's, the fill's, no phase limit) met, by shift:\n   ");
    for (k, f) in s.all_goals.iter().enumerate() {
        t.push_str(&format!(" {}:{:.0}%", k + 1, f * 100.0));
    }
    t.push('\n');
    t.push_str("  Table 5's four goals met, by shift:\n   ");
    for (k, f) in s.table5.iter().enumerate() {
        t.push_str(&format!(" {}:{:.0}%", k + 1, f * 100.0));
    }
    t.push('\n');
    t.push_str("  goal            shift 1   last shift\n");
    for ((g, a), (_, b)) in s.per_goal_first.iter().zip(&s.per_goal_last) {
        t.push_str(&format!(
            "  {g:<15} {:>6.1} %  {:>6.1} %\n",
            a * 100.0,
            b * 100.0
        ));
    }
    t.push_str(&format!(
        "  worse at the last shift on a goal met at shift 1: {} of {samples} samples{}\n",
        s.regressions.len(),
        units_and_goals(&s.regressions)
    ));
    t.push_str(&format!(
        "  worse at the last shift than the same shift unadapted (its wear and tone-wheel angle, the region erased): {} of {samples} samples{}\n",
        s.regressions_unadapted.len(),
        units_and_goals(&s.regressions_unadapted)
    ));
    t.push_str(&format!(
        "  offsets settled over the last five shifts: {} of {samples} samples{}\n",
        s.settled,
        approach_note(&s)
    ));
    t.push_str(&format!(
        "  an offset alternating over the last ten shifts (its step reversed {} times or more): {} of {samples} samples{}\n",
        crate::search::adapt::REVERSALS,
        s.alternating.len(),
        unit_list(&s.alternating)
    ));
    t.push_str(&format!(
        "  learned at the last shift: fill time {:+.0}..{:+.0} ms, kiss point {:+.3}..{:+.3} bar, torque gain {:+.1}..{:+.1} %, off-going release {:+.3}..{:+.3} bar\n",
        s.fill_time_ms.0, s.fill_time_ms.1, s.kiss_bar.0, s.kiss_bar.1, s.gain_pct.0, s.gain_pct.1,
        s.release_bar.0, s.release_bar.1
    ));
    if let Some(p) = plot_path {
        t.push_str(&format!("wrote {}\n", p.display()));
    }
    Ok(t)
}

/// `adapt-drive`: per plant sample, whole drives (NP→D, up through D6 on the schedule at one
/// throttle), every power-on upshift teaching, the region carried from drive to drive.
pub fn adapt_drive_cmd(
    pop: &Population<'_>,
    cycles: usize,
    wear_pct: f64,
    common: &Common,
) -> Result<String> {
    let Population {
        throttle,
        values,
        samples,
        seed,
    } = *pop;
    pop.check()?;
    check_cycles("--cycles", cycles, "drive")?;
    let wear = check_wear(wear_pct)?;
    at_most(
        "--samples × (--cycles + 1, the unadapted reference) × 5 upshifts",
        samples
            .saturating_mul(cycles.saturating_add(1))
            .saturating_mul(Upshift::ALL.len()),
        crate::limits::MAX_BUDGET,
        "shift runs",
    )?;
    let runs = runs_path(common, format!("adapt-drive-{throttle}.jsonl"));
    let mut out = search_outputs(common, &runs, &[values], &[])?;
    let cal = load_values(values)?;
    let vars = variations(samples, seed);
    let pool = thread_pool(common.threads)?;
    let per = drive_population(&cal, &vars, throttle, cycles, wear, &pool);
    let tag = json!({"throttle_pct": throttle, "wear_pct": wear_pct, "whole_drive": true});
    out.stage(
        &runs,
        Upshift::ALL
            .iter()
            .zip(&per)
            .map(|(u, seqs)| adapt_runs(*u, seqs, &tag))
            .collect::<String>(),
    );
    out.commit()?;
    let sums: Vec<_> = Upshift::ALL
        .iter()
        .zip(&per)
        .map(|(u, seqs)| (*u, summarise_adapt(*u, seqs, &cal), seqs))
        .collect();
    let unjudged = |seqs: &[crate::search::adapt::Sequence], k: usize| {
        seqs.iter()
            .filter(|q| q.cycles.get(k).is_some_and(|c| c.indicators.is_err()))
            .count()
    };
    if common.json {
        let ups: Vec<Value> = sums
            .iter()
            .map(|(u, s, seqs)| {
                json!({
                    "shift": u.name(),
                    "learns": cal.adapt_shift(*u).enabled,
                    "summary": s,
                    "worse_on_table5": s.table5_regressions(),
                    "worse_on_table5_than_unadapted": s.table5_regressions_unadapted(),
                    "unjudged_first": unjudged(seqs, 0),
                    "unjudged_last": unjudged(seqs, cycles - 1),
                })
            })
            .collect();
        let v = json!({"throttle_pct": throttle, "wear_pct": wear_pct, "samples": samples, "drives": cycles, "upshifts": ups});
        return Ok(serde_json::to_string_pretty(&v).map_err(|e| e.to_string())? + "\n");
    }
    let mut t = format!(
        "whole drives at {throttle} % throttle (NP→D, D1..D6 on the schedule, every power-on upshift teaching): {samples} plant samples × {cycles} drives, wear {wear_pct} % over the sequence\n"
    );
    for (u, s, seqs) in &sums {
        let by = |v: &[f64]| {
            v.iter()
                .enumerate()
                .map(|(k, f)| format!(" {}:{:.0}%", k + 1, f * 100.0))
                .collect::<String>()
        };
        let lost = s.table5_regressions();
        let on = cal
            .adapt_shift(*u)
            .enabled
            .map(|x| if x >= 0.5 { "on" } else { "off" });
        let learns = firmware::adaptation::LOAD_WORDS
            .iter()
            .zip(on)
            .map(|(load, on)| format!("{load} {on}"))
            .collect::<Vec<_>>()
            .join(", ");
        t.push_str(&format!(
            "  {} (learns: {learns})\n    Table 5's four met, by drive:{}\n    every goal met, by drive:{}\n",
            u.name(),
            by(&s.table5),
            by(&s.all_goals)
        ));
        t.push_str(&format!(
            "    worse at the last drive on a Table 5 goal met at the first: {} of {samples}{}; not judged (not reached, or no speed phase): {} at the first drive, {} at the last; offsets settled: {} of {samples}{}; alternating: {} of {samples}{}\n",
            lost.len(),
            units_and_goals(&lost),
            unjudged(seqs, 0),
            unjudged(seqs, cycles - 1),
            s.settled,
            approach_note(s),
            s.alternating.len(),
            unit_list(&s.alternating)
        ));
        let lost = s.table5_regressions_unadapted();
        t.push_str(&format!(
            "    worse at the last drive on a Table 5 goal than the same drive unadapted (its wear and tone-wheel angle, the region erased): {} of {samples}{}\n",
            lost.len(),
            units_and_goals(&lost)
        ));
    }
    Ok(t)
}

/// What `adapt-table` runs: every power-on upshift at each of `throttles`, on one population.
#[derive(Clone, Debug)]
pub struct AdaptTable<'a> {
    pub throttles: &'a [f64],
    pub values: Option<&'a Path>,
    pub samples: usize,
    pub seed: u64,
    pub shifts: usize,
    pub wear_pct: f64,
    /// The shift at which a cell's share is read against the target (the 10).
    pub at_shift: usize,
}

/// The share a cell must reach by [`AdaptTable::at_shift`] (Table 5's four goals).
const TABLE_TARGET: f64 = 0.95;

/// `host-sim adapt-table`: `adapt` for every power-on upshift at each throttle, one table and
/// the targets read off it: Table 5's four on at least 95 % of the units by the given shift, no
/// unit worse on a Table 5 goal than the same shift unadapted, every unit's offsets settled.
pub fn adapt_table_cmd(spec: &AdaptTable<'_>, common: &Common) -> Result<String> {
    let AdaptTable {
        throttles,
        values,
        samples,
        seed,
        shifts,
        wear_pct,
        at_shift,
    } = *spec;
    check_throttles(throttles)?;
    check_samples(samples)?;
    check_cycles("--shifts", shifts, "shift")?;
    if at_shift == 0 || at_shift > shifts {
        return Err(format!(
            "--at {at_shift}: must be within 1..={shifts} (--shifts)"
        ));
    }
    let wear = check_wear(wear_pct)?;
    at_most(
        "--samples × (--shifts + 1, the unadapted reference) × 5 upshifts × --throttles",
        samples
            .saturating_mul(shifts.saturating_add(1))
            .saturating_mul(Upshift::ALL.len())
            .saturating_mul(throttles.len()),
        MAX_BUDGET,
        "shift runs",
    )?;
    let runs = runs_path(common, "adapt-table.jsonl".into());
    let mut out = search_outputs(common, &runs, &[values], &[])?;
    let cal = load_values(values)?;
    let vars = variations(samples, seed);
    let pool = thread_pool(common.threads)?;
    let mut cells = Vec::new();
    let mut lines = String::new();
    for u in Upshift::ALL {
        for &throttle in throttles {
            let seqs = population(u, Drive::at(throttle), &cal, &vars, shifts, wear, &pool);
            let tag = json!({"throttle_pct": throttle, "wear_pct": wear_pct});
            lines.push_str(&adapt_runs(u, &seqs, &tag));
            let s = summarise_adapt(u, &seqs, &cal);
            // Whether the cell learns, as the controller decided it (not a second copy of
            // `learn`'s conditions): some shift of it taught, its step not skipped.
            let learns = seqs
                .iter()
                .flat_map(|q| &q.cycles)
                .any(|c| c.step.is_some_and(|st| st.skipped.is_none()));
            cells.push((u, throttle, learns, s));
        }
    }
    out.stage(&runs, lines);
    let k = at_shift - 1;
    // Units, not rounded shares: at other sample counts a share just short of the target must
    // not print as the target.
    let units = |share: f64| (share * samples as f64).round() as usize;
    let short: Vec<String> = cells
        .iter()
        .filter(|(_, _, _, s)| s.table5[k] < TABLE_TARGET)
        .map(|(u, t, _, s)| format!("{} {t} % {} of {samples}", u.name(), units(s.table5[k])))
        .collect();
    let worse: Vec<String> = cells
        .iter()
        .filter_map(|(u, t, _, s)| {
            let w = s.table5_regressions_unadapted();
            (!w.is_empty()).then(|| format!("{} {t} %{}", u.name(), units_and_goals(&w)))
        })
        .collect();
    let unsettled: Vec<String> = cells
        .iter()
        .filter(|(_, _, _, s)| s.settled < samples)
        .map(|(u, t, _, s)| {
            format!(
                "{} {t} % {} of {samples}{}",
                u.name(),
                s.settled,
                approach_note(s)
            )
        })
        .collect();
    let alternating: Vec<String> = cells
        .iter()
        .filter(|(_, _, _, s)| !s.alternating.is_empty())
        .map(|(u, t, _, s)| {
            format!(
                "{} {t} % {} of {samples}{}",
                u.name(),
                s.alternating.len(),
                unit_list(&s.alternating)
            )
        })
        .collect();
    if common.json {
        let per: Vec<Value> = cells
            .iter()
            .map(|(u, t, learns, s)| {
                let worse = s.table5_regressions_unadapted();
                json!({
                    "shift": u.name(),
                    "throttle_pct": t,
                    "learns": learns,
                    "summary": s,
                    "worse_on_table5": s.table5_regressions(),
                    "meets_target": s.table5[k] >= TABLE_TARGET
                        && worse.is_empty()
                        && s.settled == samples,
                    "worse_on_table5_than_unadapted": worse,
                })
            })
            .collect();
        let v = json!({
            "samples": samples, "seed": seed, "shifts": shifts, "wear_pct": wear_pct,
            "at_shift": at_shift, "target_share": TABLE_TARGET, "cells": per,
            "runs_file": runs.display().to_string(),
        });
        // The report first, then the runs file: nothing fails after an output is replaced.
        let text = serde_json::to_string_pretty(&v).map_err(|e| e.to_string())? + "\n";
        out.commit()?;
        return Ok(text);
    }
    let mut t = format!(
        "every power-on upshift, each forced at one throttle: {samples} plant samples (seed {seed}) × {shifts} shifts, wear {wear_pct} % over the sequence\n\
         | upshift | throttle | learns | Table 5's four at shift 1 → {at_shift} → {shifts} | every goal at {shifts} | worse on Table 5 than at shift 1 | than unadapted | settled |\n\
         |---|---|---|---|---|---|---|---|\n"
    );
    for (u, throttle, learns, s) in &cells {
        let pct = |x: f64| format!("{:.0}", x * 100.0);
        t.push_str(&format!(
            "| {} | {throttle} % | {} | {} → {} → {} % | {} % | {} | {} | {} of {samples} |\n",
            u.name(),
            if *learns { "on" } else { "off" },
            pct(s.table5[0]),
            pct(s.table5[k]),
            pct(s.table5[shifts - 1]),
            pct(s.all_goals[shifts - 1]),
            s.table5_regressions().len(),
            s.table5_regressions_unadapted().len(),
            s.settled,
        ));
    }
    let list = |v: &[String]| {
        if v.is_empty() {
            "every cell".to_string()
        } else {
            format!("all but {}", v.join("; "))
        }
    };
    t.push_str(&format!(
        "Table 5's four on ≥ {:.0} % by shift {at_shift}: {}\n",
        TABLE_TARGET * 100.0,
        list(&short)
    ));
    t.push_str(&format!(
        "no unit worse on a Table 5 goal than the same shift unadapted: {}\n",
        list(&worse)
    ));
    t.push_str(&format!(
        "every unit's offsets settled over the last five shifts: {}\n",
        list(&unsettled)
    ));
    // Not one of the targets (the convergence is the settled check): what it passes.
    t.push_str(&format!(
        "no offset alternating over the last ten shifts (its step reversed {} times or more): {}\n",
        crate::search::adapt::REVERSALS,
        list(&alternating)
    ));
    t.push_str(&format!("runs saved to {}\n", runs.display()));
    out.commit()?;
    Ok(t)
}

/// " (still approaching, every step one way: #…; not one way: #…)" for the units not settled;
/// empty when every unit settled.
fn approach_note(s: &crate::search::adapt::Summary) -> String {
    let list = |v: Vec<usize>| units(&v);
    let (one_way, other): (Vec<usize>, Vec<usize>) =
        s.unsettled.iter().partition(|k| s.approaching.contains(k));
    let mut parts = Vec::new();
    if !one_way.is_empty() {
        parts.push(format!(
            "still approaching, every step one way: {}",
            list(one_way)
        ));
    }
    if !other.is_empty() {
        parts.push(format!("not one way: {}", list(other)));
    }
    if parts.is_empty() {
        String::new()
    } else {
        format!(" ({})", parts.join("; "))
    }
}

/// " (#k, #k, …)" for a list of samples; empty for none.
fn unit_list(r: &[usize]) -> String {
    if r.is_empty() {
        return String::new();
    }
    format!(" ({})", units(r))
}

/// "#k, #k, …".
fn units(r: &[usize]) -> String {
    let each: Vec<String> = r.iter().map(|k| format!("#{k}")).collect();
    each.join(", ")
}

/// " (#k: goal, goal; …)" for a list of samples and the goals each lost; empty for none.
fn units_and_goals(r: &[(usize, Vec<&'static str>)]) -> String {
    if r.is_empty() {
        return String::new();
    }
    let each: Vec<String> = r
        .iter()
        .map(|(k, g)| format!("#{k}: {}", g.join(", ")))
        .collect();
    format!(" ({})", each.join("; "))
}

/// Every shift of a population's sequences as JSON lines: the sample (`run`), the cycle, the
/// shift, `tag`'s fields, the plant, its indicators (or error) and what it taught.
fn adapt_runs(u: Upshift, seqs: &[crate::search::adapt::Sequence], tag: &Value) -> String {
    let mut text = String::new();
    for (k, q) in seqs.iter().enumerate() {
        // One shift's line: its indicators (or error), whose it is, and `tag`'s fields.
        let line = |r: &Result<crate::evaluate::Indicators>, cycle: usize| {
            let mut x = r
                .as_ref()
                .map_or_else(|e| json!({"error": e}), indicator_fields);
            x["run"] = json!(k);
            x["cycle"] = json!(cycle);
            x["shift"] = json!(u.name());
            if let (Some(obj), Some(t)) = (x.as_object_mut(), tag.as_object()) {
                obj.extend(t.clone());
            }
            x["plant"] = json!(q.plant);
            x
        };
        for (c, cycle) in q.cycles.iter().enumerate() {
            let mut x = line(&cycle.indicators, c + 1);
            x["learned"] = learned_json(u, cycle);
            text.push_str(&x.to_string());
            text.push('\n');
        }
        // The last cycle once more, unlearned: what "worse than unadapted" is judged against.
        if let Some(r) = &q.unadapted_last {
            let mut x = line(r, q.cycles.len());
            x["unadapted_reference"] = json!(true);
            text.push_str(&x.to_string());
            text.push('\n');
        }
    }
    text
}

fn learned_json(u: Upshift, c: &crate::search::adapt::Cycle) -> Value {
    let e = u.on_coming();
    let l = c.learned.mixed(c.share);
    json!({
        "fill_time_ms": u.pick(&l.fill_time_ms),
        "kiss_bar": e.pick(&l.kiss_bar),
        "off_going_kiss_bar": u.off_going().map(|g| *g.pick(&l.kiss_bar)),
        "gain_pct": u.pick(&l.gain_pct),
        "release_bar": u.off_going().map(|_| u.pick(&l.release_bar)),
        "band": c.step.map(|s| s.band),
        "load": firmware::adaptation::nearest(c.share),
        "load_share": c.share,
        "skipped": c.step.and_then(|s| s.skipped).map(|s| s.name()),
        "observed": c.observation.map(|o| json!({
            "level_rpm_s": o.level_rpm_s, "fast_dip_rpm_s": o.fast_dip_rpm_s,
            "kiss_dip_rpm_s": o.kiss_dip_rpm_s, "fill_tie_rpm": o.fill_tie_rpm, "tp_dip_rpm_s": o.tp_dip_rpm_s,
            "tp_end_dip_rpm_s": o.tp_end_dip_rpm_s,
            "flare_rpm": o.flare_rpm, "fast_sag_rpm": o.fast_sag_rpm, "sp_ms": o.sp_ms,
            "approach_rpm_s": o.approach_rpm_s, "sp_lag_ms": o.sp_lag_ms,
            "sp_target_ms": o.sp_target_ms,
            "sp_trim_pct": o.sp_trim_pct(), "timeout": o.timeout,
        })),
    })
}

/// Writes a plan file (refusing to replace an input).
fn write_plan(plan: &crate::plan::Plan, values: Option<&Path>, out_path: &Path) -> Result<String> {
    let mut out = Outputs::new();
    out.input(values).output(Some(out_path));
    out.check()?;
    out.stage(out_path, plan.jsonl());
    out.commit()?;
    Ok(format!(
        "wrote {} (plan {}, {} cases)\n",
        out_path.display(),
        plan.id,
        plan.cases.len()
    ))
}

/// `host-sim plan sweep`: the sweep's grid (no refinement: each point a case).
pub fn plan_sweep(spec: &SweepSpec<'_>, out_path: &Path) -> Result<String> {
    let g = spec.resolve()?;
    let base = load_values(spec.values)?;
    let grid = crate::search::sweep::grid(g.from as f32, g.to as f32, g.step as f32);
    let shift = ShiftCase::new(g.upshift, spec.throttle);
    let plan = crate::plan::sweep_plan(base, shift, g.knob.param, &grid);
    write_plan(&plan, spec.values, out_path)
}

/// `host-sim plan robust`: one case per plant variant, as `robust` draws them.
pub fn plan_robust(
    shift: &str,
    throttle: f64,
    samples: usize,
    seed: u64,
    values: Option<&Path>,
    out_path: &Path,
) -> Result<String> {
    let u = parse_upshift(shift)?;
    check_throttle(throttle)?;
    check_samples(samples)?;
    let base = load_values(values)?;
    let plan = crate::plan::robust_plan(
        base,
        &ShiftCase::new(u, throttle),
        &variations(samples, seed),
    );
    write_plan(&plan, values, out_path)
}

/// The entries of a search-box file (none: Table 6's box).
fn box_entries(box_file: Option<&Path>) -> Result<Vec<crate::search::BoxEntry>> {
    match box_file {
        Some(p) => crate::search::parse_box(&p.display().to_string(), &read_input(p)?),
        None => Ok(Vec::new()),
    }
}

/// What a plan of optimiser starts or of a design searches: one upshift's box on a base
/// calibration, with its seed and the plan's file.
pub struct BoxPlan<'a> {
    pub shift: &'a str,
    pub throttle: f64,
    pub seed: u64,
    pub box_file: Option<&'a Path>,
    pub values: Option<&'a Path>,
    pub out: &'a Path,
}

impl BoxPlan<'_> {
    /// The shift case, the box's knobs and the base calibration, each checked.
    fn resolve(
        &self,
    ) -> Result<(
        ShiftCase,
        Vec<crate::search::Knob>,
        calibration_map::Calibration,
    )> {
        let u = parse_upshift(self.shift)?;
        check_throttle(self.throttle)?;
        let knobs = crate::search::search_box(u, &box_entries(self.box_file)?)?;
        Ok((
            ShiftCase::new(u, self.throttle),
            knobs,
            load_values(self.values)?,
        ))
    }
}

/// `host-sim plan optimize`: `starts` independent optimiser starts, a case each.
pub fn plan_optimize(b: &BoxPlan<'_>, budget: usize, starts: usize) -> Result<String> {
    at_most("--budget", budget, MAX_BUDGET, "evaluations")?;
    at_most("--starts", starts, MAX_SAMPLES, "starts")?;
    if budget == 0 || starts == 0 {
        return Err("--budget and --starts: at least one each".into());
    }
    let (shift, knobs, base) = b.resolve()?;
    let plan = crate::plan::optimize_plan(base, shift, &knobs, budget, starts, b.seed);
    write_plan(&plan, b.values, b.out)
}

/// `host-sim plan design`: a Latin hypercube over the search box, a point per case.
pub fn plan_design(b: &BoxPlan<'_>, points: usize) -> Result<String> {
    at_most("--points", points, crate::plan::MAX_CASES, "points")?;
    if points == 0 {
        return Err("--points 0: at least one point".into());
    }
    let (shift, knobs, base) = b.resolve()?;
    let plan = crate::plan::design_plan(base, shift, &knobs, points, b.seed);
    write_plan(&plan, b.values, b.out)
}

/// `host-sim plan all`: every power-on upshift at every throttle — design, plant variants and
/// (with `sweeps`) the paper's sweeps — in one plan.
pub fn plan_all(
    spec: &crate::plan::AllSpec,
    values: Option<&Path>,
    out_path: &Path,
) -> Result<String> {
    check_throttles(&spec.throttles)?;
    at_most("--points", spec.points, crate::plan::MAX_CASES, "points")?;
    check_samples(spec.samples.max(1))?;
    if spec.points == 0 && spec.samples == 0 && !spec.sweeps {
        return Err("--points 0 --samples 0 without --sweeps: the plan would be empty".into());
    }
    let base = load_values(values)?;
    let plan = crate::plan::all_plan(base, spec)?;
    write_plan(&plan, values, out_path)
}

/// `host-sim exec`.
pub fn exec(
    plan_path: &Path,
    shard: &str,
    out_path: Option<&Path>,
    common: &Common,
) -> Result<String> {
    let (k, n) = crate::plan::parse_shard(shard)?;
    let default = PathBuf::from(format!("{}.part-{k}-of-{n}.jsonl", plan_path.display()));
    let out_path = out_path.unwrap_or(&default);
    let mut out = Outputs::new();
    out.input(Some(plan_path)).output(Some(out_path));
    out.check()?;
    let plan = crate::plan::Plan::parse(
        &plan_path.display().to_string(),
        &crate::limits::read_campaign_file(plan_path)?,
    )?;
    let text = crate::plan::exec(&plan, k, n, common.threads, common.progress)?;
    out.stage(out_path, text);
    out.commit()?;
    Ok(format!(
        "wrote {} (plan {}, shard {k}/{n}: {} of {} cases)\n",
        out_path.display(),
        plan.id,
        crate::plan::shard_cases(plan.cases.len(), k, n).len(),
        plan.cases.len()
    ))
}

/// `host-sim merge`; with `best` (and the plan) also the values file of the best record.
pub fn merge(parts: &[PathBuf], out_path: &Path, best: Option<(&Path, &Path)>) -> Result<String> {
    let mut out = Outputs::new();
    for p in parts {
        out.input(Some(p));
    }
    out.output(Some(out_path));
    if let Some((plan, values)) = best {
        out.input(Some(plan)).output(Some(values));
    }
    out.check()?;
    let mut texts = Vec::new();
    for p in parts {
        texts.push((
            p.display().to_string(),
            crate::limits::read_campaign_file(p)?,
        ));
    }
    let merged = crate::plan::merge(&texts)?;
    let n = merged.lines().count();
    let mut said = format!(
        "wrote {} ({n} records from {} part(s))\n",
        out_path.display(),
        parts.len()
    );
    if let Some((plan_path, values_path)) = best {
        let plan = crate::plan::Plan::parse(
            &plan_path.display().to_string(),
            &crate::limits::read_campaign_file(plan_path)?,
        )?;
        let (cal, chosen, dropped) = crate::plan::best(&plan, &merged)?;
        let which = chosen
            .iter()
            .map(|b| {
                let (r, mean, n) = (&b.record, b.mean_objective, b.throttles);
                let over = if n > 1 {
                    format!("mean objective over {n} throttles {mean}")
                } else {
                    format!("objective {mean}")
                };
                format!(
                    "{} case {}, {over}",
                    r["shift"].as_str().unwrap_or("?"),
                    r["case"]
                )
            })
            .collect::<Vec<_>>()
            .join("; ");
        let header = format!(
            "Written by `host-sim merge --best` from plan {} (the best: {which}); values that differ from the defaults.",
            plan.id
        );
        out.stage(values_path, values_file(&cal, &header));
        said.push_str(&format!(
            "wrote {} (the best: {which})\n",
            values_path.display()
        ));
        if !dropped.is_empty() {
            said.push_str(&format!("not in it: {}\n", dropped.join(", ")));
        }
    }
    out.stage(out_path, merged);
    out.commit()?;
    Ok(said)
}

/// `--budget`: at least one point, at most [`MAX_BUDGET`] `what`.
fn check_budget(budget: usize, what: &str) -> Result<()> {
    if budget == 0 {
        return Err("--budget 0: at least one run is needed".into());
    }
    at_most("--budget", budget, MAX_BUDGET, what)
}

/// `host-sim ceiling`: per plant sample, a calibration of its own (the joint search on that
/// sample alone, the on-coming's gain and kiss pressure among the knobs) — the share of samples
/// any learning of these offsets could bring to the goals.
pub fn ceiling_cmd(
    shift: &str,
    pop: &Population<'_>,
    budget: usize,
    box_file: Option<&Path>,
    common: &Common,
) -> Result<String> {
    let Population {
        throttle,
        values,
        samples,
        seed,
    } = *pop;
    let u = parse_upshift(shift)?;
    pop.check()?;
    check_budget(budget, "points per sample")?;
    let runs = runs_path(common, format!("ceiling-{}-{throttle}.jsonl", u.name()));
    let mut out = search_outputs(common, &runs, &[values, box_file], &[])?;
    let entries = box_entries(box_file)?;
    let cal = load_values(values)?;
    let knobs = crate::search::ceiling::with_element_model(
        u,
        &cal,
        crate::search::search_box(u, &entries)?,
    )?;
    let vars = variations(samples, seed);
    let pool = thread_pool(common.threads)?;
    let mut records = String::new();
    let reach = crate::search::ceiling::ceiling(
        u,
        throttle,
        &cal,
        &knobs,
        &vars,
        budget,
        seed,
        &pool,
        &mut records,
    )?;
    out.stage(&runs, records);
    out.commit()?;
    let count =
        |f: &dyn Fn(&crate::search::ceiling::Reach) -> bool| reach.iter().filter(|r| f(r)).count();
    let given = |f: &dyn Fn(&Indicators) -> bool| {
        reach
            .iter()
            .filter(|r| r.given.as_ref().is_ok_and(f))
            .count()
    };
    let (t5, all) = (count(&|r| r.table5()), count(&|r| r.all_goals()));
    let (g5, gall) = (
        given(&|i| i.goals().table5()),
        given(&Indicators::all_goals),
    );
    let names: Vec<String> = knobs.iter().map(|k| k.param.to_string()).collect();
    if common.json {
        let per: Vec<Value> = vars
            .iter()
            .zip(&reach)
            .enumerate()
            .map(|(k, (v, r))| {
                let ind = |x: &std::result::Result<Indicators, String>| {
                    x.as_ref()
                        .map_or_else(|e| json!({"error": e}), indicator_fields)
                };
                let vals: serde_json::Map<String, Value> = r
                    .values
                    .iter()
                    .map(|(p, x)| (p.to_string(), json!(x)))
                    .collect();
                json!({"run": k, "plant": v, "given": ind(&r.given), "own": ind(&r.best),
                       "own_values": vals, "table5": r.table5(), "all_goals": r.all_goals()})
            })
            .collect();
        let v = json!({"shift": u.name(), "throttle_pct": throttle, "budget": budget,
                       "knobs": names, "table5_given": g5, "all_goals_given": gall,
                       "table5_reachable": t5, "all_goals_reachable": all, "samples": per,
                       "runs_file": runs.display().to_string()});
        return Ok(serde_json::to_string_pretty(&v).map_err(|e| e.to_string())? + "\n");
    }
    let pct = |n: usize| 100.0 * n as f64 / samples.max(1) as f64;
    let mut t = format!(
        "{} at {throttle} % throttle over {samples} plant samples: a calibration of its own for each (the joint search on that sample alone, {budget} points, over {})\n",
        u.name(),
        names.join(", ")
    );
    t.push_str(&format!(
        "  Table 5's four goals: as given {g5} ({:.0} %), within reach {t5} ({:.0} %)\n",
        pct(g5),
        pct(t5)
    ));
    t.push_str(&format!(
        "  every goal (Table 5's, the fill's, no phase limit): as given {gall} ({:.0} %), within reach {all} ({:.0} %)\n",
        pct(gall),
        pct(all)
    ));
    let out_of_reach: Vec<String> = reach
        .iter()
        .enumerate()
        .filter(|(_, r)| !r.table5())
        .map(|(k, r)| match &r.best {
            Ok(i) => {
                let g = i.goals();
                let missed: Vec<&str> = [
                    ("turbine_og_rpm", g.turbine_og_rpm),
                    ("output_pp_rpm", g.output_pp_rpm),
                    ("turbine_sp_rpm", g.turbine_sp_rpm),
                    ("t_sp_ms", g.t_sp_ms),
                ]
                .into_iter()
                .filter(|(_, ok)| !ok)
                .map(|(n, _)| n)
                .collect();
                format!("#{k}: {}", missed.join(", "))
            }
            Err(e) => format!("#{k}: {e}"),
        })
        .collect();
    if !out_of_reach.is_empty() {
        t.push_str(&format!(
            "  out of reach on Table 5 (the best point's misses): {}\n",
            out_of_reach.join("; ")
        ));
    }
    t.push_str(&format!("runs saved to {}\n", runs.display()));
    Ok(t)
}
