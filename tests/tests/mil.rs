//! The model-in-the-loop harness end to end: firmware controller, plant, evaluation.
use std::path::PathBuf;

use calibration_map::{values, Calibration, Gear, Upshift};
use firmware::CalSource;
use host_sim::cli::run_shift;
use host_sim::evaluate::{evaluate, shifts};
use host_sim::mil;
use host_sim::plant::params::PlantParams;
use host_sim::scenario::Scenario;

fn paper_data() -> toml::Table {
    let path =
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../shared/reference/paper-data.toml");
    toml::from_str(
        &std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display())),
    )
    .unwrap()
}

/// The paper's final D2D3 calibration (§6) as a values file, exactly as printed.
fn papers_final_calibration() -> Calibration {
    let t = paper_data();
    let cal = t["final_calibration_d2d3_30pct_throttle"]
        .as_table()
        .unwrap();
    let text: String = cal.iter().map(|(k, v)| format!("{k} = {v}\n")).collect();
    values::parse("paper-data.toml", &text).unwrap()
}

#[test]
fn the_papers_final_calibration_runs_and_is_judged_against_table_5() {
    let cal = papers_final_calibration();
    assert_eq!(cal.upshift(Upshift::D2D3).tp_og_ramp1_bar_per_ms, 0.0075);
    let (_, i) = run_shift(Upshift::D2D3, 30.0, cal, 1).unwrap();
    let g = i.goals();
    // What holds on our plant: no flare or tie-up, synchronism within T5, no overshoot.
    assert!(
        g.turbine_og_rpm && g.t_sp_ms && g.turbine_sp_rpm && !i.timed_out,
        "{i:?}"
    );
    // What does not: the output shaft's peak-to-peak speed about one straight line over the
    // whole shift. The line cannot follow the change from D2's to D3's acceleration (14–18 rpm
    // by itself), and the compliant half-shafts wind up with every change of output torque
    // (Δn_out = i_fd·ΔT/(k·Δt)) in the torque-phase sag and speed-phase hump (docs/evaluation.md).
    assert!(
        !g.output_pp_rpm && i.output_pp_rpm > 10.0 && i.output_pp_rpm < 120.0,
        "{i:?}"
    );
    // Over the torque phase alone — where the paper's Table 3 puts this indicator — it holds.
    assert!(
        i.output_pp_tp_rpm < 10.0,
        "torque-phase output p-p {}",
        i.output_pp_tp_rpm
    );
    // The split: the car's own speed (a rigid driveline's Δω_out) already misses the goal about
    // one straight line, and the wind-up bounds the rest (p-p about a line is sub-additive).
    assert!(
        i.output_rigid_pp_rpm > 10.0,
        "rigid-driveline Δω_out {}",
        i.output_rigid_pp_rpm
    );
    assert!(
        i.output_pp_rpm <= i.output_rigid_pp_rpm + i.output_windup_pp_rpm + 1e-9,
        "{i:?}"
    );
    // The paper's HIL result, for orientation: t_delay 700 ms, t_sp 250 ms.
    assert!(
        (500.0..1000.0).contains(&i.t_delay_ms),
        "t_delay {}",
        i.t_delay_ms
    );
}

#[test]
fn a_launch_through_d6_at_25_percent_evaluates_every_shift_without_timeouts() {
    let s = Scenario::launch(25.0, 60.0);
    let cal = Calibration::DEFAULT;
    let run = mil::run(&s, cal, CalSource::Flash, &PlantParams::default());
    let spans = shifts(&run.samples);
    let ups: Vec<(Gear, Gear)> = spans
        .iter()
        .filter(|s| s.info.to.number() > s.info.from.number() && s.info.from != Gear::N)
        .map(|s| (s.info.from, s.info.to))
        .collect();
    assert_eq!(
        ups,
        [
            (Gear::D1, Gear::D2),
            (Gear::D2, Gear::D3),
            (Gear::D3, Gear::D4),
            (Gear::D4, Gear::D5),
            (Gear::D5, Gear::D6)
        ]
    );
    for span in spans.iter().filter(|s| s.info.from != Gear::N) {
        let i = evaluate(&run.samples, span, &cal).expect("every upshift has a speed phase");
        assert!(!i.timed_out, "{:?}: a phase limit fired: {i:?}", span.info);
        assert!(
            i.goals().t_sp_ms && i.goals().turbine_og_rpm,
            "{:?}: {i:?}",
            span.info
        );
    }
    // Paper Fig. 4: from about 850 rpm idle into 1000–2500 rpm while upshifting.
    let idle = run.samples[400].engine_rpm;
    assert!((820.0..880.0).contains(&idle), "idle {idle}");
    let drive = run
        .samples
        .iter()
        .filter(|s| s.t_s > 3.5)
        .map(|s| s.engine_rpm);
    let (lo, hi) = drive.fold((f64::INFINITY, 0.0f64), |(a, b), x| (a.min(x), b.max(x)));
    assert!(lo >= 1000.0 && hi <= 2500.0, "engine {lo:.0}..{hi:.0} rpm");
    assert_eq!(run.samples.last().unwrap().gear, Gear::D6);
}

#[test]
fn a_10_ms_task_gives_results_close_to_1_ms() {
    let cal = Calibration::DEFAULT;
    let (_, a) = run_shift(Upshift::D2D3, 30.0, cal, 1).unwrap();
    let (_, b) = run_shift(Upshift::D2D3, 30.0, cal, 10).unwrap();
    // Phase boundaries are quantised to the task period; the speed phase is closed-loop.
    assert!(
        (a.t_delay_ms - b.t_delay_ms).abs() <= 20.0,
        "{} vs {}",
        a.t_delay_ms,
        b.t_delay_ms
    );
    assert!(
        (a.t_sp_ms - b.t_sp_ms).abs() <= 30.0,
        "{} vs {}",
        a.t_sp_ms,
        b.t_sp_ms
    );
    assert!(
        (a.friction_work_kj - b.friction_work_kj).abs() <= 0.15 * a.friction_work_kj,
        "{a:?} {b:?}"
    );
    assert!(
        (a.turbine_sp_rpm - b.turbine_sp_rpm).abs() <= 40.0,
        "{a:?} {b:?}"
    );
    assert!(!b.timed_out && b.goals().t_sp_ms);
}

#[test]
fn runs_are_bit_identical() {
    let cal = Calibration::DEFAULT;
    let (r1, _) = run_shift(Upshift::D3D4, 30.0, cal, 1).unwrap();
    let (r2, _) = run_shift(Upshift::D3D4, 30.0, cal, 1).unwrap();
    assert_eq!(r1.samples.len(), r2.samples.len());
    for (a, b) in r1.samples.iter().zip(&r2.samples) {
        assert_eq!(a.turbine_rpm.to_bits(), b.turbine_rpm.to_bits());
        assert_eq!(a.accel_m_s2.to_bits(), b.accel_m_s2.to_bits());
    }
}

#[test]
fn the_table_4_weights_come_from_row_sums() {
    let t = paper_data();
    let ahp = t["table4_ahp_speed_phase"].as_table().unwrap();
    let m: Vec<Vec<f64>> = ahp["matrix"]
        .as_array()
        .unwrap()
        .iter()
        .map(|r| {
            r.as_array()
                .unwrap()
                .iter()
                .map(|x| x.as_float().unwrap())
                .collect()
        })
        .collect();
    let want: Vec<f64> = ahp["weights_reported"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_float().unwrap())
        .collect();
    let cr = ahp["consistency_ratio_reported"].as_float().unwrap();
    let j = host_sim::ahp::Judgments::new(m).unwrap();
    let w = j.weights(host_sim::ahp::Method::RowSum);
    for (g, e) in w.weights.iter().zip(&want) {
        assert!((g - e).abs() < 5e-5, "{:?} vs {want:?}", w.weights);
    }
    assert!((w.cr - cr).abs() < 5e-5);
    let e = j.weights(host_sim::ahp::Method::Eigen);
    assert!(
        (e.weights[2] - want[2]).abs() > 5e-3,
        "the eigenvector does not reproduce Table 4"
    );
}

#[test]
fn every_parameter_range_holds_table_6_and_the_final_calibration() {
    let t = paper_data();
    let t6 = t["table6_initial_intervals"].as_table().unwrap();
    let pair = |k: &str| {
        let a = t6[k].as_array().unwrap();
        (
            a[0].as_float()
                .or(a[0].as_integer().map(|i| i as f64))
                .unwrap(),
            a[1].as_float()
                .or(a[1].as_integer().map(|i| i as f64))
                .unwrap(),
        )
    };
    for u in Upshift::ALL {
        let s = u.name();
        for (name, key) in [
            ("bar_{}FillOC1FP", "FP_bar"),
            ("ms_{}FillOC1FT", "FT_ms"),
            ("bar_{}FillOC1KP", "KP_bar"),
            ("bardt_{}TPOG1P2Ramp", "DP5_bar_per_ms"),
            ("bardt_{}SPOC1Ramp", "DP8_bar_per_ms"),
        ] {
            let p = calibration_map::find(&format!("scmwf_{}", name.replace("{}", s))).unwrap();
            let (lo, hi) = pair(key);
            assert!(
                p.accepts(lo as f32) && p.accepts(hi as f32),
                "{p}: Table 6 [{lo}, {hi}]"
            );
        }
    }
    let _ = papers_final_calibration();
}

/// The engine-led speed phase (`SPEngLead`) on every power-on upshift: no phase limit fires at
/// 15, 30 or 50 % throttle, friction work never rises, and at 30 and 50 % the jerk does not
/// either; on D2D3 at 30 % it cuts the jerk by more than a quarter and the half-shaft wind-up by
/// more than a sixth — the converter no longer pours the engine's inertia into the output.
#[test]
fn an_engine_led_speed_phase_costs_nothing_and_calms_the_low_gears() {
    let mut led = Calibration::DEFAULT;
    {
        let [s] = &mut led.shift_ctl;
        s.sp_engine_lead_pct = 100.0;
    }
    for u in Upshift::ALL {
        for th in [15.0, 30.0, 50.0] {
            let (_, off) = run_shift(u, th, Calibration::DEFAULT, 1).unwrap();
            let (_, on) = run_shift(u, th, led, 1).unwrap();
            let at = format!("{} at {th} %", u.name());
            assert!(!on.timed_out && on.goals().t_sp_ms, "{at}: {on:?}");
            assert!(
                on.friction_work_kj <= off.friction_work_kj + 1e-3,
                "{at}: W_f {} → {}",
                off.friction_work_kj,
                on.friction_work_kj
            );
            if th >= 30.0 {
                assert!(
                    on.jerk_m_s3 <= off.jerk_m_s3 * 1.02,
                    "{at}: jerk {} → {}",
                    off.jerk_m_s3,
                    on.jerk_m_s3
                );
            }
            if u == Upshift::D2D3 && th == 30.0 {
                assert!(on.jerk_m_s3 < 0.75 * off.jerk_m_s3, "{on:?}");
                assert!(
                    on.output_windup_pp_rpm < 0.85 * off.output_windup_pp_rpm,
                    "{on:?}"
                );
            }
        }
    }
}
