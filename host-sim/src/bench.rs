//! Speed figures, measured (wall clock, best of several repetitions) and printed as
//! `key: value` lines by `host-sim bench` and `cargo xtask bench`. Not a timed test: the
//! figures are reported, never asserted.

use std::time::Instant;

use calibration_map::{Calibration, Element, Gear, Upshift};
use firmware::CalSource;

use crate::batch::{Prepared, ShiftCase};
use crate::mil;
use crate::plant::params::PlantParams;
use crate::plant::{Plant, PlantInputs};
use crate::scenario::Scenario;
use crate::search::campaign::Campaign;
use crate::search::design::latin_hypercube;
use crate::search::{knob, sweep, Knob, SHORT_NAMES};

fn best_of<T>(reps: usize, mut f: impl FnMut() -> T) -> (f64, T) {
    let mut best = f64::INFINITY;
    let mut last = None;
    for _ in 0..reps.max(1) {
        let t = Instant::now();
        let r = f();
        best = best.min(t.elapsed().as_secs_f64());
        last = Some(r);
    }
    match last {
        Some(r) => (best, r),
        None => unreachable!("at least one repetition"),
    }
}

/// A plant mid-shift: C1 holding, B1 and C3 both slipping below their loads (the turbine
/// settles between the D2 and D3 speeds), so the solver runs with sliding friction throughout.
pub fn mid_shift_plant() -> (Plant, PlantInputs) {
    let p = Plant::rolling(PlantParams::default(), Gear::D2, 7.0, 30.0, 16.0);
    let mut pr = [0.0; 5];
    pr[Element::C1.index()] = 16.0;
    pr[Element::B1.index()] = 1.9;
    pr[Element::C3.index()] = 1.9;
    (
        p,
        PlantInputs {
            throttle_pct: 30.0,
            pressure_bar: pr,
            ..PlantInputs::default()
        },
    )
}

/// Plant steps per second on one thread, elements slipping.
/// Measured over the first 800 ms, where both stay slipping; returns the rate and the mean
/// number of slipping elements per step.
pub fn plant_steps_per_s(batches: usize, reps: usize) -> (f64, f64) {
    const STEPS: usize = 800;
    let (plant, inp) = mid_shift_plant();
    let mut slipping = 0usize;
    let (t, _) = best_of(reps, || {
        slipping = 0;
        for _ in 0..batches {
            let mut p = plant.clone();
            for _ in 0..STEPS {
                p.step(&inp);
                slipping += Element::ALL
                    .iter()
                    .filter(|e| p.element(**e).mode == crate::plant::friction::Mode::Slipping)
                    .count();
            }
        }
    });
    let steps = (batches * STEPS) as f64;
    (steps / t, slipping as f64 / steps)
}

fn all_knobs(u: Upshift) -> Vec<Knob> {
    SHORT_NAMES.iter().filter_map(|s| knob(u, s).ok()).collect()
}

/// The report.
pub fn report(quick: bool) -> Result<String, String> {
    let reps = if quick { 2 } else { 5 };
    let mut out = String::new();
    let (rate, slipping) = plant_steps_per_s(if quick { 25 } else { 250 }, reps);
    out.push_str(&format!("plant_steps_per_s: {rate:.0}\n"));
    out.push_str(&format!(
        "plant_bench_mean_elements_slipping: {slipping:.2}\n"
    ));

    // One whole D2D3 scenario in the loop, settling included.
    let cal = Calibration::DEFAULT;
    let s = Scenario::forced_upshift(Upshift::D2D3, 30.0, &cal);
    let (t, run) = best_of(reps, || {
        mil::run(&s, cal, CalSource::Flash, &PlantParams::default())
    });
    let simulated = run.samples.len() as f64 * PlantParams::default().step_s;
    out.push_str(&format!(
        "closed_loop_realtime_factor: {:.0}\n",
        simulated / t
    ));

    // The shift itself from the settled state, with its evaluation.
    let prep = Prepared::new(ShiftCase::new(Upshift::D2D3, 30.0), cal);
    let (t, r) = best_of(reps * 4, || prep.run(&cal));
    r?;
    out.push_str(&format!("shift_ms: {:.3}\n", t * 1e3));

    // The paper's whole one-at-a-time sweep (Table 6 at its steps) on every core.
    let (t, n) = best_of(reps, || {
        let c = match Campaign::new(
            "bench",
            vec![ShiftCase::new(Upshift::D2D3, 30.0)],
            cal,
            0,
            false,
        ) {
            Ok(c) => c,
            Err(_) => return 0,
        };
        for short in ["FP", "FT", "KP", "DP5", "DP8"] {
            if let Ok(k) = knob(Upshift::D2D3, short) {
                sweep::sweep(&c, 0, &cal, &k, k.lo, k.hi, k.step);
            }
        }
        c.runs()
    });
    out.push_str(&format!("table6_sweep_s: {t:.4}\ntable6_sweep_runs: {n}\n"));

    // A space-filling design over all eight parameters, on 1, 2 and all threads.
    let n_design = if quick { 200 } else { 2000 };
    let knobs = all_knobs(Upshift::D2D3);
    let points: Vec<Vec<_>> = latin_hypercube(n_design, knobs.len(), 1)
        .into_iter()
        .map(|u| {
            knobs
                .iter()
                .zip(u)
                .map(|(k, x)| (k.param, k.lo + (k.hi - k.lo) * x as f32))
                .collect()
        })
        .collect();
    let campaigns = [1usize, 2, 0]
        .into_iter()
        .map(|threads| {
            Campaign::new(
                "bench",
                vec![ShiftCase::new(Upshift::D2D3, 30.0)],
                cal,
                threads,
                false,
            )
        })
        .collect::<Result<Vec<_>, _>>()?;
    // The thread counts take turns, best of each kept: on a shared machine a slow spell then
    // hits every count alike instead of skewing the scaling.
    let mut best_s = [f64::INFINITY; 3];
    for _ in 0..if quick { 1 } else { 3 } {
        for (c, b) in campaigns.iter().zip(best_s.iter_mut()) {
            let (t, _) = best_of(1, || c.run_case(0, &cal, &points));
            *b = b.min(t);
        }
    }
    let rates: Vec<(usize, f64)> = campaigns
        .iter()
        .zip(best_s)
        .map(|(c, t)| (c.threads(), n_design as f64 / t))
        .collect();
    let (cores, all) = rates[2];
    out.push_str(&format!(
        "batch_shifts_per_s: {all:.0}\nbatch_threads: {cores}\n"
    ));
    out.push_str(&format!("batch_shifts_per_s_1_thread: {:.0}\n", rates[0].1));
    out.push_str(&format!(
        "thread_scaling_1_to_2: {:.2}\n",
        rates[1].1 / rates[0].1
    ));
    out.push_str(&format!("design_10000_runs_s: {:.1}\n", 10_000.0 / all));
    out.push_str(&campaign_scale(quick, rates[0].1)?);
    let (rtt_us, daq_rate, daq_lost) = xcp_loopback(if quick { 3.0 } else { 10.0 })?;
    out.push_str(&format!(
        "xcp_round_trip_us: {rtt_us:.0}\nxcp_daq_samples_per_s: {daq_rate:.0}\nxcp_daq_lost: {daq_lost}\n"
    ));
    Ok(out)
}

/// Campaigns beyond one machine: a robustness plan's cases (each plant variant settled first)
/// through `exec` on every core, the merge of a large synthetic set of parts, and the full
/// campaign's projection from the measured per-core rate `per_core` (shifts/s on one thread).
fn campaign_scale(quick: bool, per_core: f64) -> Result<String, String> {
    use crate::plan::{exec, merge, robust_plan};
    let cal = Calibration::DEFAULT;
    let n = if quick { 16 } else { 128 };
    let plan = robust_plan(
        cal,
        &ShiftCase::new(Upshift::D2D3, 30.0),
        &crate::search::robust::variations(n, 1),
    );
    let (t, part) = best_of(if quick { 1 } else { 3 }, || exec(&plan, 1, 1, 0, false));
    let part = part?;
    let mut out = format!("plan_exec_variants_per_s: {:.0}\n", n as f64 / t);
    // Parts of 8 shards, each record a real one renumbered: what merge reads is the lines.
    let record = part.lines().next().ok_or("exec wrote no record")?;
    let v: serde_json::Value = serde_json::from_str(record).map_err(|e| e.to_string())?;
    let total = if quick { 2_000 } else { 20_000 };
    let shards = 8;
    let parts: Vec<(String, String)> = (1..=shards)
        .map(|k| {
            let mine = crate::plan::shard_cases(total, k, shards);
            let mut text = String::new();
            for i in &mine {
                let mut r = v.clone();
                r["case"] = serde_json::json!(i);
                text.push_str(&r.to_string());
                text.push('\n');
            }
            text.push_str(
                &serde_json::json!({"plan": plan.id, "shard": format!("{k}/{shards}"), "cases": total, "done": mine})
                    .to_string(),
            );
            text.push('\n');
            (format!("part-{k}"), text)
        })
        .collect();
    let bytes: usize = parts.iter().map(|(_, t)| t.len()).sum();
    let (t, merged) = best_of(if quick { 1 } else { 3 }, || merge(&parts));
    let lines = merged?.lines().count();
    if lines != total {
        return Err(format!("merge wrote {lines} of {total} records"));
    }
    let mb_s = bytes as f64 / 1e6 / t;
    out.push_str(&format!(
        "merge_records_per_s: {:.0}\nmerge_mb_per_s: {mb_s:.0}\nrecord_bytes: {}\n",
        total as f64 / t,
        bytes / total
    ));
    // 5 upshifts × 3 throttles × 64 plant variants × 1 000 design points.
    let shifts = 960_000.0;
    let core_s = shifts / per_core;
    let merge_s = shifts * (bytes / total) as f64 / 1e6 / mb_s;
    out.push_str(&format!(
        "campaign_960000_shifts_core_s: {core_s:.0}\ncampaign_960000_shifts_16_nodes_x2_s: {:.0}\ncampaign_960000_merge_s: {merge_s:.1}\n",
        core_s / 32.0
    ));
    Ok(out)
}

/// `host-sim serve` on loopback: the mean round trip of a 4-byte SHORT_UPLOAD, and a DAQ list
/// of three signals at the controller event with the loop served `speed` times faster than
/// real time — samples received per second and samples lost (gaps in the timestamps).
pub fn xcp_loopback(speed: f64) -> Result<(f64, f64, u64), String> {
    use std::net::UdpSocket;
    use std::time::{Duration, Instant};

    use crate::xcp_ecu::{measurement_address, serve, ServeOptions};
    let cal = calibration_map::Calibration::default();
    let mut scenario = crate::scenario::Scenario::forced_upshift(Upshift::D2D3, 30.0, &cal);
    scenario.duration_s = 30.0;
    let (tx, rx) = std::sync::mpsc::channel();
    let server = std::thread::spawn(move || {
        let opts = ServeOptions {
            address: "127.0.0.1:0".parse().map_err(|e| format!("{e}"))?,
            speed,
            linger_s: 0.2,
        };
        serve(
            &scenario,
            cal,
            &opts,
            |a| {
                let _ = tx.send(a);
            },
            || false,
        )
    });
    let addr = rx.recv().map_err(|e| format!("serve: {e}"))?;
    let m = UdpSocket::bind("127.0.0.1:0").map_err(|e| e.to_string())?;
    m.connect(addr).map_err(|e| e.to_string())?;
    m.set_read_timeout(Some(Duration::from_millis(300)))
        .map_err(|e| e.to_string())?;
    let mut buf = [0u8; 4096];
    let mut ctr = 0u16;
    let mut ask = |c: &[u8]| -> Result<Vec<u8>, String> {
        let mut d = (c.len() as u16).to_le_bytes().to_vec();
        d.extend_from_slice(&ctr.to_le_bytes());
        d.extend_from_slice(c);
        ctr = ctr.wrapping_add(1);
        m.send(&d).map_err(|e| e.to_string())?;
        // Answers only: DTOs (PID below 0xFC) are skipped.
        loop {
            let n = m.recv(&mut buf).map_err(|e| format!("no answer: {e}"))?;
            if n > 4 && buf[4] >= 0xFC {
                return Ok(buf[4..n].to_vec());
            }
        }
    };
    ask(&[0xFF, 0])?;
    let a = measurement_address("turbine_rpm")
        .unwrap_or(0)
        .to_le_bytes();
    let up = [0xF4, 4, 0, 0, a[0], a[1], a[2], a[3]];
    let n = 500;
    let t0 = Instant::now();
    for _ in 0..n {
        ask(&up)?;
    }
    let rtt_us = t0.elapsed().as_secs_f64() / n as f64 * 1e6;
    let mut cmds: Vec<Vec<u8>> = vec![
        vec![0xD6],
        vec![0xD5, 0, 1, 0],
        vec![0xD4, 0, 0, 0, 1],
        vec![0xD3, 0, 0, 0, 0, 3],
        vec![0xE2, 0, 0, 0, 0, 0],
    ];
    for s in ["turbine_rpm", "output_rpm", "cmd_c3_bar"] {
        let a = measurement_address(s).unwrap_or(0).to_le_bytes();
        cmds.push(vec![0xE1, 0xFF, 4, 0, a[0], a[1], a[2], a[3]]);
    }
    cmds.push(vec![0xE0, 0x10, 0, 0, 0, 0, 1, 0]);
    cmds.push(vec![0xDE, 1, 0, 0]);
    for c in &cmds {
        if ask(c)?.first() != Some(&0xFF) {
            return Err(format!("DAQ set-up refused at {c:x?}"));
        }
    }
    let (mut got, mut lost, mut last) = (0u64, 0u64, None::<u32>);
    let t0 = Instant::now();
    while let Ok(n) = m.recv(&mut buf) {
        let mut at = 0;
        while at + 4 <= n {
            let len = usize::from(u16::from_le_bytes([buf[at], buf[at + 1]]));
            if at + 4 + len > n {
                break;
            }
            if len == 17 && buf[at + 4] == 0 {
                let ts = u32::from_le_bytes([buf[at + 5], buf[at + 6], buf[at + 7], buf[at + 8]]);
                if let Some(l) = last {
                    lost += u64::from((ts.saturating_sub(l) / 1000).saturating_sub(1));
                }
                last = Some(ts);
                got += 1;
            }
            at += 4 + len;
        }
    }
    let wall = t0.elapsed().as_secs_f64() - 0.3;
    server.join().map_err(|_| "serve panicked".to_string())??;
    Ok((rtt_us, got as f64 / wall.max(1e-3), lost))
}
