//! The commands behind the `host-sim` binary, as functions returning their output text (so
//! they are testable). Every output file is written atomically and only after the run has
//! succeeded.

use std::path::Path;

use calibration_map::image::{ADAPT_BASE_ADDRESS, ADAPT_REGION_SIZE};
use calibration_map::{values, Calibration, Gear, Upshift};
use firmware::CalSource;
use serde_json::json;

use crate::ahp::Judgments;
use crate::evaluate::{evaluate, shifts, Indicators};
use crate::mil::{self, Run};
use crate::outfile::Outputs;
use crate::plant::params::PlantParams;
use crate::plant::{Plant, PlantInputs};
use crate::scenario::Scenario;
use crate::{plot, report};

pub type Result<T> = std::result::Result<T, String>;

fn read(path: &Path) -> Result<String> {
    crate::limits::read_input(path)
}

/// A values file on top of the defaults, through the firmware's own validation.
pub fn load_values(path: Option<&Path>) -> Result<Calibration> {
    match path {
        None => Ok(Calibration::DEFAULT),
        Some(p) => {
            values::parse_file(&p.display().to_string(), &read(p)?).map_err(|e| e.to_string())
        }
    }
}

/// Checks a throttle argument.
pub fn check_throttle(t: f64) -> Result<()> {
    check_throttle_of("--throttle", t)
}

/// [`check_throttle`] for a throttle given by another flag (named in the refusal).
pub fn check_throttle_of(flag: &str, t: f64) -> Result<()> {
    if t.is_finite() && (0.0..=100.0).contains(&t) {
        Ok(())
    } else {
        Err(format!("{flag} {t}: must be a number within 0..=100 %"))
    }
}

/// Parses a shift name.
pub fn parse_upshift(s: &str) -> Result<Upshift> {
    Upshift::parse(s).ok_or_else(|| {
        let all: Vec<&str> = Upshift::ALL.iter().map(|u| u.name()).collect();
        format!("unknown shift \"{s}\": expected one of {}", all.join(", "))
    })
}

/// The files a traced run may write: a Fig. 15-style plot, the CSV trace, the MDF4 file.
#[derive(Clone, Copy, Debug, Default)]
pub struct TraceFiles<'a> {
    pub plot: Option<&'a Path>,
    pub csv: Option<&'a Path>,
    pub mdf: Option<&'a Path>,
}

impl TraceFiles<'_> {
    pub(crate) fn all(&self) -> impl Iterator<Item = &Path> {
        [self.plot, self.csv, self.mdf].into_iter().flatten()
    }
}

/// The outputs of a traced run, checked against its inputs before any work.
pub(crate) fn trace_outputs(inputs: &[Option<&Path>], files: TraceFiles<'_>) -> Result<Outputs> {
    let mut out = Outputs::new();
    for i in inputs {
        out.input(*i);
    }
    out.output(files.plot).output(files.csv).output(files.mdf);
    out.check()?;
    Ok(out)
}

/// An adaptation image (Intel HEX at the adaptation region's address). Its contents are the
/// controller's to judge: a corrupt or foreign region starts from zero offsets, with the reason.
pub fn read_adaptation(path: &Path) -> Result<Vec<u8>> {
    let text = read(path)?;
    crate::hexfile::decode_at(&text, ADAPT_BASE_ADDRESS, ADAPT_REGION_SIZE)
        .map_err(|e| format!("{}: {e}", path.display()))
}

/// Renders the plot, the CSV and the MDF4 file, then writes all or none.
pub(crate) fn write_trace(
    mut out: Outputs,
    samples: &[crate::mil::Sample],
    title: &str,
    cal: &Calibration,
    files: TraceFiles<'_>,
) -> Result<()> {
    if let Some(path) = files.plot {
        out.stage(path, plot::fig15(samples, title)?);
    }
    if let Some(path) = files.csv {
        out.stage(path, report::csv(samples));
    }
    if let Some(path) = files.mdf {
        let comment = crate::mdf::calibration_comment(title, cal);
        out.stage(path, crate::mdf::trace(samples, &comment)?);
    }
    out.commit()
}

/// Runs one forced upshift on the nominal plant and evaluates it.
pub fn run_shift(
    u: Upshift,
    throttle: f64,
    cal: Calibration,
    period_ms: u32,
) -> Result<(Run, Indicators)> {
    run_shift_on(u, throttle, cal, period_ms, &PlantParams::default())
}

/// Runs one forced upshift on `plant` and evaluates it.
pub fn run_shift_on(
    u: Upshift,
    throttle: f64,
    cal: Calibration,
    period_ms: u32,
    plant: &PlantParams,
) -> Result<(Run, Indicators)> {
    let mut scenario = Scenario::forced_upshift(u, throttle, &cal);
    scenario.period_ms = period_ms;
    scenario.check()?;
    if mil::steps_per_tick(period_ms, plant.step_s).is_none() {
        return Err(format!(
            "a plant step of {} ms does not divide the {period_ms} ms task period",
            plant.step_s * 1e3
        ));
    }
    let run = mil::run(&scenario, cal, CalSource::Flash, plant);
    let spans = shifts(&run.samples);
    let span = spans
        .iter()
        .find(|s| s.info.from == u.from_gear() && s.info.to == u.to_gear())
        .ok_or_else(|| format!("{}: the controller did not shift", u.name()))?;
    let ind = evaluate(&run.samples, span, &cal).ok_or("the shift has no speed phase")?;
    Ok((run, ind))
}

/// `host-sim shift`.
pub fn shift(
    name: &str,
    throttle: f64,
    values_file: Option<&Path>,
    period_ms: u32,
    as_json: bool,
    files: TraceFiles<'_>,
) -> Result<String> {
    let u = parse_upshift(name)?;
    check_throttle(throttle)?;
    if !(1..=50).contains(&period_ms) {
        return Err(format!("--period-ms {period_ms}: must be within 1..=50"));
    }
    let out = trace_outputs(&[values_file], files)?;
    let cal = load_values(values_file)?;
    let (run, ind) = run_shift(u, throttle, cal, period_ms)?;
    let title = format!("{} power-on upshift at {throttle} % throttle", u.name());
    write_trace(out, &run.samples, &title, &cal, files)?;
    if as_json {
        let mut v = report::json(&ind);
        v["shift"] = json!(u.name());
        v["throttle_pct"] = json!(throttle);
        v["period_ms"] = json!(period_ms);
        Ok(serde_json::to_string_pretty(&v).map_err(|e| e.to_string())? + "\n")
    } else {
        let src = values_file.map_or("built-in defaults".to_string(), |p| p.display().to_string());
        let mut out = report::table(
            &format!("{title} (calibration: {src}, task {period_ms} ms)"),
            &ind,
        );
        for p in files.all() {
            out.push_str(&format!("  wrote {}\n", p.display()));
        }
        Ok(out)
    }
}

/// Plant steps of the convergence table (s), coarsest first; the last is the reference.
pub const CONVERGENCE_STEPS_S: [f64; 4] = [1e-3, 5e-4, 2.5e-4, 1e-4];

/// One shift at every step of [`CONVERGENCE_STEPS_S`].
pub fn convergence(u: Upshift, throttle: f64, cal: Calibration) -> Result<Vec<(f64, Indicators)>> {
    CONVERGENCE_STEPS_S
        .iter()
        .map(|&h| {
            let plant = PlantParams {
                step_s: h,
                ..PlantParams::default()
            };
            run_shift_on(u, throttle, cal, 1, &plant).map(|(_, i)| (h, i))
        })
        .collect()
}

/// `host-sim converge`.
pub fn converge(
    name: &str,
    throttle: f64,
    values_file: Option<&Path>,
    as_json: bool,
) -> Result<String> {
    use crate::evaluate::INDICATORS;
    let u = parse_upshift(name)?;
    check_throttle(throttle)?;
    let cal = load_values(values_file)?;
    let rows = convergence(u, throttle, cal)?;
    let finest = rows.last().map(|r| r.1.values()).ok_or("no runs")?;
    if as_json {
        let v: Vec<serde_json::Value> = rows
            .iter()
            .map(|(h, i)| {
                let mut o = report::json(i);
                o["step_ms"] = json!(h * 1e3);
                o
            })
            .collect();
        return Ok(serde_json::to_string_pretty(&v).map_err(|e| e.to_string())? + "\n");
    }
    let mut s = format!(
        "{} at {throttle} % throttle, task 1 ms: each indicator at plant steps of 1, 0.5, 0.25 and 0.1 ms,\nand its difference from the 0.1 ms value (in % of it, or in resolutions where that is larger)\n",
        u.name()
    );
    s.push_str(&format!("{:<18}", "indicator"));
    for (h, _) in &rows {
        s.push_str(&format!(" {:>10}", format!("{} ms", h * 1e3)));
    }
    s.push_str("   1 ms vs 0.1 ms\n");
    for (k, d) in INDICATORS.iter().enumerate() {
        let name = d.name;
        s.push_str(&format!("{name:<18}"));
        for (_, i) in &rows {
            s.push_str(&format!(" {:>10.3}", i.values()[k]));
        }
        let (a, b) = (rows[0].1.values()[k], finest[k]);
        let diff = (a - b).abs();
        let rel = if b.abs() > 0.0 {
            100.0 * diff / b.abs()
        } else if diff > 0.0 {
            f64::INFINITY
        } else {
            0.0
        };
        let verdict = if diff <= d.resolution || rel <= 2.0 {
            "ok"
        } else {
            "OFF"
        };
        s.push_str(&format!(
            "   {diff:.3} ({rel:.1} %, {:.1} res.) {verdict}\n",
            diff / d.resolution
        ));
    }
    Ok(s)
}

/// `host-sim run`.
#[allow(clippy::too_many_arguments)]
pub fn run(
    path: &Path,
    values_file: Option<&Path>,
    as_json: bool,
    files: TraceFiles<'_>,
    adapt_in: Option<&Path>,
    adapt_out: Option<&Path>,
) -> Result<String> {
    let mut out = trace_outputs(&[Some(path), values_file, adapt_in], files)?;
    out.output(adapt_out);
    out.check()?;
    let scenario = Scenario::from_toml(&path.display().to_string(), &read(path)?)?;
    let cal = load_values(values_file)?;
    let region = match adapt_in {
        Some(p) => Some(read_adaptation(p)?),
        None => None,
    };
    let run = mil::run_adapted(
        &scenario,
        cal,
        CalSource::Flash,
        &PlantParams::default(),
        region.as_deref(),
    );
    if let Some(p) = adapt_out {
        out.stage(
            p,
            crate::hexfile::encode_at(ADAPT_BASE_ADDRESS, &run.adaptation.region),
        );
    }
    write_trace(out, &run.samples, &scenario.name, &cal, files)?;
    let spans = shifts(&run.samples);
    let mut items = Vec::new();
    let mut text = format!(
        "{} ({} s, task {} ms): {} shift(s)\n",
        scenario.name,
        scenario.duration_s,
        scenario.period_ms,
        spans.len()
    );
    for s in &spans {
        let t0 = run.samples[s.start].t_s;
        let label = format!(
            "{:?} {}→{} at {t0:.3} s",
            s.info.kind,
            s.info.from.name(),
            s.info.to.name()
        );
        match evaluate(&run.samples, s, &cal) {
            Some(ind) => {
                text.push_str(&report::table(&label, &ind));
                let mut v = report::json(&ind);
                v["kind"] = json!(format!("{:?}", s.info.kind));
                v["from"] = json!(s.info.from.name());
                v["to"] = json!(s.info.to.name());
                v["t_start_s"] = json!(t0);
                items.push(v);
            }
            None => {
                let dur = (run.samples[s.end].t_s - t0) * 1e3;
                let kind = format!("{:?}", s.info.kind);
                if s.info.kind == firmware::ShiftKind::Garage {
                    text.push_str(&format!("{label}: engagement, {dur:.0} ms\n"));
                } else {
                    // No speed phase: the shift was taken back (a fault) or abandoned.
                    let back = run.samples[s.end].gear.name();
                    text.push_str(&format!(
                        "{label}: not completed after {dur:.0} ms (no speed phase), in {back}\n"
                    ));
                }
                items.push(json!({"kind": kind, "completed": false, "from": s.info.from.name(), "to": s.info.to.name(), "t_start_s": t0, "duration_ms": dur}));
            }
        }
    }
    let last = run.samples.last().ok_or("empty run")?;
    text.push_str(&format!(
        "end: {} at {:.1} km/h, engine {:.0} rpm\n",
        last.gear.name(),
        last.vehicle_speed_m_s * 3.6,
        last.engine_rpm
    ));
    text.push_str(&report::fault_memory(&run.faults));
    text.push_str(&report::adaptation(&run.adaptation));
    if let Some(p) = adapt_out {
        text.push_str(&format!(
            "wrote {} (adaptation region at 0x{ADAPT_BASE_ADDRESS:08X}{})\n",
            p.display(),
            if run.adaptation.written {
                ", rewritten at the end of the drive cycle"
            } else {
                ", unchanged: nothing learned"
            }
        ));
    }
    if as_json {
        let v = json!({"scenario": scenario.name, "shifts": items, "end_gear": last.gear.name(), "end_speed_kph": last.vehicle_speed_m_s * 3.6, "faults": report::fault_memory_json(&run.faults), "adaptation": report::adaptation_json(&run.adaptation)});
        Ok(serde_json::to_string_pretty(&v).map_err(|e| e.to_string())? + "\n")
    } else {
        Ok(text)
    }
}

#[derive(serde::Deserialize)]
#[serde(deny_unknown_fields)]
struct MatrixFile {
    matrix: Vec<Vec<f64>>,
    labels: Option<Vec<String>>,
}

/// `host-sim ahp`.
pub fn ahp(path: &Path, as_json: bool) -> Result<String> {
    let file = path.display().to_string();
    let m: MatrixFile = toml::from_str(&read(path)?).map_err(|e| format!("{file}: {e}"))?;
    let n = m.matrix.len();
    let labels = m
        .labels
        .unwrap_or_else(|| (1..=n).map(|i| format!("C{i}")).collect());
    if labels.len() != n {
        return Err(format!(
            "{file}: {} labels for a {n}×{n} matrix",
            labels.len()
        ));
    }
    let j = Judgments::new(m.matrix).map_err(|e| format!("{file}: {e}"))?;
    let all = j.all();
    if as_json {
        return Ok(serde_json::to_string_pretty(&all).map_err(|e| e.to_string())? + "\n");
    }
    let mut s = format!("{:<12}", "method");
    for l in &labels {
        s.push_str(&format!(" {l:>8}"));
    }
    s.push_str("   lambda_max       CI       CR\n");
    for w in &all {
        s.push_str(&format!("{:<12}", w.method));
        for x in &w.weights {
            s.push_str(&format!(" {x:>8.4}"));
        }
        let ok = if w.cr < 0.1 {
            "consistent"
        } else {
            "INCONSISTENT (CR >= 0.1)"
        };
        s.push_str(&format!(
            "   {:>10.4} {:>8.4} {:>8.4}  {ok}\n",
            w.lambda_max, w.ci, w.cr
        ));
    }
    Ok(s)
}

/// Steady-state ratio of a gear held at full pressure with the car rolling.
pub fn simulated_ratio(g: Gear) -> Option<f64> {
    if g == Gear::N {
        return None;
    }
    let line = 16.0;
    let speed = if g == Gear::R { -3.0 } else { 12.0 };
    let mut plant = Plant::rolling(PlantParams::default(), g, speed, 20.0, line);
    let mut pressure = [0.0; 5];
    for e in g.elements() {
        pressure[e.index()] = line;
    }
    let inp = PlantInputs {
        throttle_pct: 20.0,
        pressure_bar: pressure,
        ..PlantInputs::default()
    };
    let (mut t, mut o) = (0.0, 0.0);
    for k in 0..2000 {
        plant.step(&inp);
        if k >= 1500 {
            t += plant.turbine_rpm();
            o += plant.output_rpm();
        }
    }
    Some(t / o)
}

/// `host-sim gears`.
pub fn gears(as_json: bool) -> Result<String> {
    let plant = Plant::new(PlantParams::default());
    let gs = plant.gear_set();
    let rows: Vec<serde_json::Value> = Gear::ALL
        .iter()
        .map(|&g| {
            let elements: Vec<&str> = g.elements().iter().map(|e| e.name()).collect();
            json!({
                "gear": if g == Gear::N { "N" } else { g.name() },
                "elements": elements,
                "ratio_kinematic": gs.ratio(g),
                "ratio_simulated": simulated_ratio(g),
            })
        })
        .collect();
    if as_json {
        return Ok(serde_json::to_string_pretty(&rows).map_err(|e| e.to_string())? + "\n");
    }
    let t = gs.teeth;
    let mut s = format!(
        "Lepelletier 6AT: front ring {} / sun {} ({} planets); Ravigneaux ring {}, small sun {}, large sun {} ({} planet sets)\n",
        t.front_ring, t.front_sun, t.front_planets, t.rav_ring, t.small_sun, t.large_sun, t.rav_planets
    );
    s.push_str("gear  elements   kinematic  simulated\n");
    for r in rows {
        let els: Vec<String> = r["elements"]
            .as_array()
            .map(|a| {
                a.iter()
                    .filter_map(|x| x.as_str().map(String::from))
                    .collect()
            })
            .unwrap_or_default();
        let f = |v: &serde_json::Value| v.as_f64().map_or("-".to_string(), |x| format!("{x:.4}"));
        s.push_str(&format!(
            "{:<5} {:<10} {:>9} {:>10}\n",
            r["gear"].as_str().unwrap_or(""),
            els.join("+"),
            f(&r["ratio_kinematic"]),
            f(&r["ratio_simulated"])
        ));
    }
    Ok(s)
}

/// `host-sim faults`: the fault matrix and its safety figures.
pub fn faults(as_json: bool, threads: usize) -> Result<String> {
    use crate::fault_matrix::{self as fm, Cell};
    crate::limits::at_most("--threads", threads, crate::limits::MAX_THREADS, "threads")?;
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .map_err(|e| format!("thread pool: {e}"))?;
    let cells: Vec<Cell> = pool.install(|| fm::matrix(|_, _, _| true))?;
    if as_json {
        return Ok(serde_json::to_string_pretty(&cells).map_err(|e| e.to_string())? + "\n");
    }
    Ok(fault_table(&cells))
}

/// The fault matrix as text: one line per cell, then the safety summary.
pub fn fault_table(cells: &[crate::fault_matrix::Cell]) -> String {
    use crate::fault_matrix as fm;
    let mut s = format!(
        "Fault matrix: {} runs. Limits: tie-up (3 elements engaged) <= {} ms, engine <= {} rpm, neutral above {} km/h <= {} ms, no gear engaged with its turbine above {} rpm\n",
        cells.len(),
        fm::TIE_UP_LIMIT_MS,
        fm::RED_LINE_RPM,
        fm::NEUTRAL_MIN_KPH,
        fm::NEUTRAL_LIMIT_MS,
        fm::RED_LINE_RPM
    );
    s.push_str(&format!(
        "{:<14} {:>4} {:<32} {:<34} {:>7} {:>6} {:>6} {:>6} {:>4} {:>6}  safe\n",
        "manoeuvre",
        "thr",
        "fault",
        "detected (reaction)",
        "det ms",
        "tie ms",
        "eng",
        "neu ms",
        "end",
        "km/h"
    ));
    for c in cells {
        let det = if c.detected.is_empty() {
            "-".to_string()
        } else {
            c.detected
                .iter()
                .map(|(code, r)| format!("{code} ({r})"))
                .collect::<Vec<_>>()
                .join(", ")
        };
        let flags = [
            (c.safe.no_tie_up, "TIE-UP"),
            (c.safe.no_over_rev, "OVER-REV"),
            (c.safe.no_unintended_neutral, "NEUTRAL"),
            (c.safe.no_dangerous_gear, "DANGER-GEAR"),
        ]
        .iter()
        .filter(|(ok, _)| !ok)
        .map(|(_, n)| *n)
        .collect::<Vec<_>>();
        s.push_str(&format!(
            "{:<14} {:>4} {:<32} {:<34} {:>7} {:>6.0} {:>6.0} {:>6.0} {:>4} {:>6.1}  {}\n",
            c.manoeuvre.name(),
            c.throttle_pct,
            c.fault,
            det,
            c.detect_ms.map_or("-".into(), |d| format!("{d:.0}")),
            c.tie_up_ms,
            c.max_engine_rpm,
            c.neutral_ms,
            c.end_gear,
            c.end_kph,
            if flags.is_empty() {
                "yes".to_string()
            } else {
                flags.join(" ")
            }
        ));
    }
    let unsafe_cells = cells.iter().filter(|c| !c.safe.all()).count();
    let count = |f: fn(&fm::Safety) -> bool| cells.iter().filter(|c| !f(&c.safe)).count();
    s.push_str(&format!(
        "summary: {} of {} cells safe; tie-up {}, over-rev {}, unintended neutral {}, dangerous gear {}\n",
        cells.len() - unsafe_cells,
        cells.len(),
        count(|x| x.no_tie_up),
        count(|x| x.no_over_rev),
        count(|x| x.no_unintended_neutral),
        count(|x| x.no_dangerous_gear),
    ));
    s
}

/// `host-sim serve`.
pub fn serve(
    address: std::net::SocketAddr,
    values_file: Option<&Path>,
    scenario_file: Option<&Path>,
    speed: f64,
    linger_s: f64,
) -> Result<String> {
    if !(speed.is_finite() && (0.0..=1000.0).contains(&speed)) {
        return Err(format!("--speed {speed}: must be within 0..=1000"));
    }
    if !(linger_s.is_finite() && (0.0..=3600.0).contains(&linger_s)) {
        return Err(format!("--linger {linger_s}: must be within 0..=3600 s"));
    }
    let cal = load_values(values_file)?;
    let scenario = match scenario_file {
        Some(p) => Scenario::from_toml(&p.display().to_string(), &read(p)?)?,
        None => Scenario::forced_upshift(Upshift::D2D3, 30.0, &cal),
    };
    scenario.check()?;
    let opts = crate::xcp_ecu::ServeOptions {
        address,
        speed,
        linger_s,
    };
    // Ctrl-C (SIGINT; SIGTERM and SIGHUP too) ends the session: the master is told, the report printed.
    static STOP: std::sync::atomic::AtomicBool = std::sync::atomic::AtomicBool::new(false);
    ctrlc::set_handler(|| STOP.store(true, std::sync::atomic::Ordering::SeqCst))
        .map_err(|e| format!("cannot catch Ctrl-C: {e}"))?;
    let stop = || STOP.load(std::sync::atomic::Ordering::SeqCst);
    let r = crate::xcp_ecu::serve(
        &scenario,
        cal,
        &opts,
        |a| {
            use std::io::Write as _;
            println!(
                "serving XCP on UDP {a}: {} ({} s, ×{speed}), A2L {}",
                scenario.name,
                scenario.duration_s,
                crate::xcp_ecu::A2L_NAME
            );
            let _ = std::io::stdout().flush();
        },
        stop,
    )?;
    let mut t = format!(
        "{} {:.3} s: {} datagrams, {} answered; working pages taken {}",
        if r.interrupted {
            "interrupted (Ctrl-C) after serving"
        } else {
            "served"
        },
        r.sim_s,
        r.datagrams,
        r.answers,
        r.taken
    );
    if !r.refused.is_empty() {
        t.push_str(&format!(
            ", refused {} ({})",
            r.refused.len(),
            r.refused.join("; ")
        ));
    }
    t.push('\n');
    Ok(t)
}

/// `host-sim report`.
pub fn report(runs: &[std::path::PathBuf], out_path: &Path) -> Result<String> {
    let mut out = Outputs::new();
    for r in runs {
        out.input(Some(r));
    }
    out.output(Some(out_path));
    out.check()?;
    let mut records = Vec::new();
    let mut sources = Vec::new();
    for r in runs {
        let name = r.display().to_string();
        records.extend(crate::campaign_report::read(
            &name,
            &crate::limits::read_campaign_file(r)?,
        )?);
        sources.push(name);
    }
    let page = crate::campaign_report::html(&records, &sources)?;
    out.stage(out_path, page);
    out.commit()?;
    Ok(format!(
        "wrote {} ({} records from {} file(s))\n",
        out_path.display(),
        records.len(),
        runs.len()
    ))
}
