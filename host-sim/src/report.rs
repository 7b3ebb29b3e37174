//! Human and machine output of evaluated shifts: the indicator table, JSON, CSV of the trace.

use std::fmt::Write as _;

use serde_json::{json, Value};

use crate::evaluate::{
    Indicators, GOAL_OUTPUT_PP_RPM, GOAL_TURBINE_OG_RPM, GOAL_TURBINE_SP_RPM, GOAL_T_SP_MS,
};
use crate::mil::Sample;

fn mark(ok: bool) -> &'static str {
    if ok {
        "pass"
    } else {
        "FAIL"
    }
}

/// The evaluation table of one shift.
pub fn table(title: &str, i: &Indicators) -> String {
    let g = i.goals();
    let mut s = String::new();
    let _ = writeln!(s, "{title}");
    let _ = writeln!(
        s,
        "  {:<34} {:>10}  {:<14}",
        "indicator", "value", "goal (Table 5)"
    );
    let rows: [(&str, f64, &str, String, Option<bool>); 8] = [
        (
            "t_delay    shift delay",
            i.t_delay_ms,
            "ms",
            "minimum".into(),
            None,
        ),
        (
            "t_sp       speed-phase time",
            i.t_sp_ms,
            "ms",
            format!("<= {GOAL_T_SP_MS}"),
            Some(g.t_sp_ms),
        ),
        (
            "dw_Turb-OG turbine vs car, old gear",
            i.turbine_og_rpm,
            "rpm",
            format!("|x| < {GOAL_TURBINE_OG_RPM}"),
            Some(g.turbine_og_rpm),
        ),
        (
            "fill dip   acceleration in the fill",
            i.fill_dip_m_s2,
            "m/s^2",
            "minimum".into(),
            None,
        ),
        (
            "dw_out     output p-p, torque phase",
            i.output_pp_rpm,
            "rpm",
            format!("|x| < {GOAL_OUTPUT_PP_RPM}"),
            Some(g.output_pp_rpm),
        ),
        (
            "dw_Turb-SP turbine vs car at sync",
            i.turbine_sp_rpm,
            "rpm",
            format!("|x| < {GOAL_TURBINE_SP_RPM}"),
            Some(g.turbine_sp_rpm),
        ),
        (
            "j          jerk (10 Hz)",
            i.jerk_m_s3,
            "m/s^3",
            "minimum".into(),
            None,
        ),
        (
            "W_f        friction work",
            i.friction_work_kj,
            "kJ",
            "minimum".into(),
            None,
        ),
    ];
    for (name, v, unit, goal, ok) in rows {
        let verdict = ok.map_or("", mark);
        let _ = writeln!(s, "  {name:<34} {v:>10.3} {unit:<6} {goal:<14} {verdict}");
    }
    let _ = writeln!(
        s,
        "  fill late   kiss point after TP start  {:>9.3} ms     <= {:<11} {}",
        i.fill_late_ms,
        crate::evaluate::FILL_LATE_TOL_MS,
        mark(g.fill_complete)
    );
    let _ = writeln!(
        s,
        "  (dw_Turb-OG against the turbine's pre-shift trend: {:.3} rpm; torque phase {:.0} ms, until the off-going has handed its torque over or begun to slip)",
        i.turbine_og_trend_rpm, i.torque_phase_ms
    );
    let _ = writeln!(
        s,
        "  (output p-p over the whole shift, a comfort figure: {:.3} rpm = {:.3} rpm on a rigid driveline (the car's own speed about the line) with {:.3} rpm p-p half-shaft wind-up)",
        i.output_pp_shift_rpm, i.output_rigid_pp_rpm, i.output_windup_pp_rpm
    );
    let _ = writeln!(
        s,
        "  shift time {:.0} ms{}; every goal (Table 5's, the fill's, no phase limit): {}",
        i.shift_time_ms,
        if i.timed_out {
            ", a phase limit fired"
        } else {
            ""
        },
        mark(i.all_goals())
    );
    s
}

/// The JSON object of one shift (keys as the issue names them).
pub fn json(i: &Indicators) -> Value {
    let g = i.goals();
    json!({
        "t_delay_ms": i.t_delay_ms,
        "t_sp_ms": i.t_sp_ms,
        "turbine_og_rpm": i.turbine_og_rpm,
        "turbine_og_trend_rpm": i.turbine_og_trend_rpm,
        "fill_dip_m_s2": i.fill_dip_m_s2,
        "fill_late_ms": i.fill_late_ms,
        "output_pp_rpm": i.output_pp_rpm,
        "output_pp_shift_rpm": i.output_pp_shift_rpm,
        "turbine_sp_rpm": i.turbine_sp_rpm,
        "jerk_m_s3": i.jerk_m_s3,
        "friction_work_kj": i.friction_work_kj,
        "output_rigid_pp_rpm": i.output_rigid_pp_rpm,
        "output_windup_pp_rpm": i.output_windup_pp_rpm,
        "torque_phase_ms": i.torque_phase_ms,
        "shift_time_ms": i.shift_time_ms,
        "timed_out": i.timed_out,
        "goals": {
            "t_sp_ms": g.t_sp_ms,
            "turbine_og_rpm": g.turbine_og_rpm,
            "output_pp_rpm": g.output_pp_rpm,
            "turbine_sp_rpm": g.turbine_sp_rpm,
            "fill_complete": g.fill_complete,
        },
        "all_goals": i.all_goals(),
    })
}

/// One numeric signal of the trace: its CSV name, unit, the decimals the CSV prints and where
/// a logged step has it. The CSV and the MDF4 file ([`crate::mdf`]) are written from this list.
pub struct TraceColumn {
    pub name: &'static str,
    pub unit: &'static str,
    pub decimals: usize,
    pub get: fn(&Sample) -> f64,
}

/// The numeric columns of the trace, in the CSV's order (time first).
#[rustfmt::skip]
pub const TRACE_COLUMNS: [TraceColumn; 31] = [
    TraceColumn { name: "t_s", unit: "s", decimals: 3, get: |s| s.t_s },
    TraceColumn { name: "throttle_pct", unit: "%", decimals: 2, get: |s| s.throttle_pct },
    TraceColumn { name: "engine_rpm", unit: "rpm", decimals: 3, get: |s| s.engine_rpm },
    TraceColumn { name: "turbine_rpm", unit: "rpm", decimals: 3, get: |s| s.turbine_rpm },
    TraceColumn { name: "output_rpm", unit: "rpm", decimals: 3, get: |s| s.output_rpm },
    TraceColumn { name: "wheel_output_rpm", unit: "rpm", decimals: 3, get: |s| s.wheel_output_rpm },
    TraceColumn { name: "vehicle_speed_m_s", unit: "m/s", decimals: 5, get: |s| s.vehicle_speed_m_s },
    TraceColumn { name: "accel_m_s2", unit: "m/s^2", decimals: 5, get: |s| s.accel_m_s2 },
    TraceColumn { name: "engine_torque_nm", unit: "Nm", decimals: 3, get: |s| s.engine_torque_nm },
    TraceColumn { name: "output_torque_nm", unit: "Nm", decimals: 3, get: |s| s.output_torque_nm },
    TraceColumn { name: "C1_cmd_bar", unit: "bar", decimals: 4, get: |s| s.cmd_bar[0] },
    TraceColumn { name: "C1_chamber_bar", unit: "bar", decimals: 4, get: |s| s.chamber_bar[0] },
    TraceColumn { name: "C1_torque_nm", unit: "Nm", decimals: 3, get: |s| s.torque_nm[0] },
    TraceColumn { name: "C1_slip_rpm", unit: "rpm", decimals: 3, get: |s| s.slip_rpm[0] },
    TraceColumn { name: "C2_cmd_bar", unit: "bar", decimals: 4, get: |s| s.cmd_bar[1] },
    TraceColumn { name: "C2_chamber_bar", unit: "bar", decimals: 4, get: |s| s.chamber_bar[1] },
    TraceColumn { name: "C2_torque_nm", unit: "Nm", decimals: 3, get: |s| s.torque_nm[1] },
    TraceColumn { name: "C2_slip_rpm", unit: "rpm", decimals: 3, get: |s| s.slip_rpm[1] },
    TraceColumn { name: "C3_cmd_bar", unit: "bar", decimals: 4, get: |s| s.cmd_bar[2] },
    TraceColumn { name: "C3_chamber_bar", unit: "bar", decimals: 4, get: |s| s.chamber_bar[2] },
    TraceColumn { name: "C3_torque_nm", unit: "Nm", decimals: 3, get: |s| s.torque_nm[2] },
    TraceColumn { name: "C3_slip_rpm", unit: "rpm", decimals: 3, get: |s| s.slip_rpm[2] },
    TraceColumn { name: "B1_cmd_bar", unit: "bar", decimals: 4, get: |s| s.cmd_bar[3] },
    TraceColumn { name: "B1_chamber_bar", unit: "bar", decimals: 4, get: |s| s.chamber_bar[3] },
    TraceColumn { name: "B1_torque_nm", unit: "Nm", decimals: 3, get: |s| s.torque_nm[3] },
    TraceColumn { name: "B1_slip_rpm", unit: "rpm", decimals: 3, get: |s| s.slip_rpm[3] },
    TraceColumn { name: "B2_cmd_bar", unit: "bar", decimals: 4, get: |s| s.cmd_bar[4] },
    TraceColumn { name: "B2_chamber_bar", unit: "bar", decimals: 4, get: |s| s.chamber_bar[4] },
    TraceColumn { name: "B2_torque_nm", unit: "Nm", decimals: 3, get: |s| s.torque_nm[4] },
    TraceColumn { name: "B2_slip_rpm", unit: "rpm", decimals: 3, get: |s| s.slip_rpm[4] },
    TraceColumn { name: "friction_j", unit: "J", decimals: 3, get: |s| s.friction_j },
];

/// The trace's text columns, in order.
pub const TRACE_TEXTS: [&str; 3] = ["shift", "timeout", "fallback"];

/// A logged step's text columns ([`TRACE_TEXTS`]): the shift under way (`D2D3`, empty when
/// none), the phase limit that fired, the fault reaction.
pub fn trace_texts(x: &Sample) -> [String; 3] {
    [
        x.shift.map_or(String::new(), |i| {
            format!("{}{}", i.from.name(), i.to.name())
        }),
        x.timeout.map_or(String::new(), |t| format!("{t:?}")),
        format!("{:?}", x.fallback),
    ]
}

/// The trace as CSV: one row per plant step, Fig. 15's signals and more.
pub fn csv(samples: &[Sample]) -> String {
    let mut s = String::with_capacity(samples.len() * 256);
    let names: Vec<&str> = TRACE_COLUMNS.iter().map(|c| c.name).collect();
    s.push_str(&names.join(","));
    s.push_str(",gear,target_gear,phase,");
    s.push_str(&TRACE_TEXTS.join(","));
    s.push('\n');
    for x in samples {
        for (k, c) in TRACE_COLUMNS.iter().enumerate() {
            if k > 0 {
                s.push(',');
            }
            let _ = write!(s, "{:.*}", c.decimals, (c.get)(x));
        }
        let [shift, timeout, fallback] = trace_texts(x);
        let _ = writeln!(
            s,
            ",{},{},{},{shift},{timeout},{fallback}",
            x.gear.name(),
            x.target_gear.name(),
            x.phase.name(),
        );
    }
    s
}

/// The controller's fault memory as text: one line per record with its freeze frame.
pub fn fault_memory(records: &[crate::mil::FaultRecord]) -> String {
    if records.is_empty() {
        return "fault memory: empty\n".into();
    }
    let mut s = String::from("fault memory:\n");
    for r in records {
        let f = &r.freeze;
        s.push_str(&format!(
            "  {} {} -> {}; {} (x{}), first at {:.3} s: {} -> {} {}, engine {:.0} / turbine {:.0} / output {:.0} rpm, throttle {:.0} %, torque {:.0} N·m, oil {:.0} °C\n",
            r.fault.code(),
            r.fault.name(),
            r.reaction.name(),
            if r.active { "active" } else { "healed" },
            r.occurrences,
            f64::from(f.time_ms) * 1e-3,
            f.gear.name(),
            f.target_gear.name(),
            f.phase.name(),
            f.engine_rpm,
            f.turbine_rpm,
            f.output_rpm,
            f.throttle_pct,
            f.engine_torque_nm,
            f.oil_temp_degc
        ));
    }
    s
}

/// The fault memory as JSON (non-finite readings of the freeze frame as null).
pub fn fault_memory_json(records: &[crate::mil::FaultRecord]) -> serde_json::Value {
    let num = |x: f32| {
        if x.is_finite() {
            serde_json::json!(x)
        } else {
            serde_json::Value::Null
        }
    };
    records
        .iter()
        .map(|r| {
            let f = &r.freeze;
            serde_json::json!({
                "code": r.fault.code(),
                "fault": r.fault.name(),
                "reaction": r.reaction.name(),
                "active": r.active,
                "occurrences": r.occurrences,
                "first_s": f64::from(f.time_ms) * 1e-3,
                "last_s": f64::from(r.last_ms) * 1e-3,
                "freeze_frame": {
                    "gear": f.gear.name(), "target_gear": f.target_gear.name(), "phase": f.phase.name(),
                    "engine_rpm": num(f.engine_rpm), "turbine_rpm": num(f.turbine_rpm), "output_rpm": num(f.output_rpm),
                    "throttle_pct": num(f.throttle_pct), "engine_torque_nm": num(f.engine_torque_nm),
                    "oil_temp_degc": num(f.oil_temp_degc), "pressure_bar": f.pressure_bar.iter().map(|p| num(*p)).collect::<Vec<_>>(),
                },
            })
        })
        .collect()
}

fn adapt_source(s: firmware::adaptation::AdaptSource) -> String {
    match s {
        firmware::adaptation::AdaptSource::Flash { writes } => {
            format!("the adaptation region (written {writes} times)")
        }
        firmware::adaptation::AdaptSource::Zero(r) => format!("zero ({})", r.name()),
    }
}

/// The non-zero learned offsets, by name (the load cell in the name: part or high load).
pub fn learned_offsets(l: &firmware::adaptation::Learned) -> Vec<(String, f32, &'static str)> {
    use calibration_map::{Element, Upshift};
    use firmware::adaptation::{BAND_NAMES, LOAD_WORDS};
    let mut v = Vec::new();
    for (cell, load) in l.cell.iter().zip(LOAD_WORDS) {
        for u in Upshift::ALL {
            for (x, band) in u.pick(&cell.fill_time_ms).iter().zip(BAND_NAMES) {
                if *x != 0.0 {
                    let band = band.to_lowercase();
                    v.push((
                        format!("{} fill time ({band} oil, {load})", u.name()),
                        *x,
                        "ms",
                    ));
                }
            }
        }
        for e in Element::ALL {
            let x = *e.pick(&cell.kiss_bar);
            if x != 0.0 {
                v.push((format!("{} kiss point ({load})", e.name()), x, "bar"));
            }
        }
        for u in Upshift::ALL {
            let x = *u.pick(&cell.gain_pct);
            if x != 0.0 {
                let what = format!("{}'s torque gain on {}", u.name(), u.on_coming().name());
                v.push((format!("{what} ({load})"), x, "%"));
            }
        }
        for u in Upshift::ALL {
            let Some(og) = u.off_going() else { continue };
            for (x, band) in u.pick(&cell.release_bar).iter().zip(BAND_NAMES) {
                if *x != 0.0 {
                    let band = band.to_lowercase();
                    let what = format!("{}'s release of {}", u.name(), og.name());
                    v.push((format!("{what} ({band} oil, {load})"), *x, "bar"));
                }
            }
        }
    }
    v
}

/// What the controller learned in a run, as text.
pub fn adaptation(a: &crate::mil::Adaptation) -> String {
    let mut s = format!("adaptation: started from {}\n", adapt_source(a.source));
    for (t, o, st) in &a.steps {
        let Some(u) = st.upshift else { continue };
        let trim = o
            .sp_trim_pct()
            .map_or("not read".to_string(), |x| format!("{x:+.1} %"));
        let speed = if o.sp_ms == 0 {
            "no speed phase".to_string()
        } else {
            format!(
                "speed phase {} ms (lag before it {:.0} ms), trim {trim}, approach {:.0} rpm/s",
                o.sp_ms, o.sp_lag_ms, o.approach_rpm_s
            )
        };
        let seen = format!(
            "fast-fill dip {:.0}, kiss dip {:.0}, torque-phase dip {:.0}, hand-over's end {:.0} \
             rpm/s, flare {:.0}, fast-fill sag {:.0}, the fill's tie-up {:.0} rpm; {speed}",
            o.fast_dip_rpm_s,
            o.kiss_dip_rpm_s,
            o.tp_dip_rpm_s,
            o.tp_end_dip_rpm_s,
            o.flare_rpm,
            o.fast_sag_rpm,
            o.fill_tie_rpm
        );
        match st.skipped {
            Some(why) => s.push_str(&format!(
                "  {} ending {t:.3} s: nothing learned ({}); {seen}\n",
                u.name(),
                why.name()
            )),
            None => s.push_str(&format!(
                "  {} ending {t:.3} s (oil {:.0} °C, {}): fill time {:+.1} ms, kiss point {:+.3} bar, torque gain {:+.1} %, release {:+.3} bar; {seen}\n",
                u.name(),
                o.oil_temp_degc,
                firmware::adaptation::LOAD_WORDS
                    .get(st.load)
                    .copied()
                    .unwrap_or("?"),
                st.fill_time_ms,
                st.kiss_bar,
                st.gain_pct,
                st.release_bar
            )),
        }
    }
    let offs = learned_offsets(&a.learned);
    if offs.is_empty() {
        s.push_str("  learned offsets: none\n");
    } else {
        s.push_str("  learned offsets:");
        for (name, x, unit) in offs {
            s.push_str(&format!(" {name} {x:+.3} {unit};"));
        }
        s.push('\n');
    }
    s
}

/// What the controller learned in a run, as JSON.
pub fn adaptation_json(a: &crate::mil::Adaptation) -> serde_json::Value {
    serde_json::json!({
        "source": adapt_source(a.source),
        "written": a.written,
        "steps": a.steps.iter().map(|(t, o, st)| serde_json::json!({
            "t_s": t,
            "shift": st.upshift.map(|u| u.name()),
            "skipped": st.skipped.map(|w| w.name()),
            "band": st.band, "load": st.load,
            "fill_time_ms": st.fill_time_ms, "kiss_bar": st.kiss_bar, "gain_pct": st.gain_pct,
            "release_bar": st.release_bar,
            "observed": {
                "oil_temp_degc": o.oil_temp_degc, "fast_dip_rpm_s": o.fast_dip_rpm_s,
                "kiss_dip_rpm_s": o.kiss_dip_rpm_s, "fill_tie_rpm": o.fill_tie_rpm, "tp_dip_rpm_s": o.tp_dip_rpm_s,
            "tp_end_dip_rpm_s": o.tp_end_dip_rpm_s,
                "flare_rpm": o.flare_rpm, "fast_sag_rpm": o.fast_sag_rpm, "sp_ms": o.sp_ms,
                "approach_rpm_s": o.approach_rpm_s, "sp_lag_ms": o.sp_lag_ms,
                "sp_target_ms": o.sp_target_ms, "sp_trim_pct": o.sp_trim_pct(),
                "timeout": o.timeout,
            },
        })).collect::<Vec<_>>(),
        "learned": learned_offsets(&a.learned).into_iter().map(|(n, x, u)| serde_json::json!({"name": n, "value": x, "unit": u})).collect::<Vec<_>>(),
    })
}
