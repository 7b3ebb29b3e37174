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
    assert_eq!(
        cal.upshift(Upshift::D2D3).tp_og_ramp1_bar_per_ms,
        [0.0075; 2]
    );
    let (_, i) = run_shift(Upshift::D2D3, 30.0, cal, 1).unwrap();
    // On our unit the paper's calibration meets every goal: the fill reaches the kiss point in
    // time without dragging, the torque phase's sag stays within 30 rpm of the car's speed,
    // the output shaft within 10 rpm of its line over the torque phase, synchronism within T5.
    assert!(i.all_goals(), "{i:?}");
    // The paper's HIL: Δω_Turb-OG 20 rpm (ours the sag, negative), Δω_out 9 rpm, t_delay
    // 700 ms; our Ramp 1 of 7.5e-3 bar/ms, set explicitly, holds the off-going some 180 ms
    // past the on-coming's take-over, so the delay is longer.
    // Measured −21.4 rpm: the sag of a torque phase handed over in TPTm (the paper's HIL
    // reads 20 rpm); pinned to the indicator's resolution (1 rpm).
    assert!(
        (i.turbine_og_rpm + 21.4).abs() <= 1.0,
        "Δω_Turb-OG {}",
        i.turbine_og_rpm
    );
    // t_delay is the timed fill (FT 200 + KT 300 ms), the hand-over (TPTm), then Ramp 2
    // until the off-going lets go: it cannot end before fill and hand-over, and it is pinned
    // at 878 ms within the step-size convergence tolerance (2 %).
    assert!(
        i.t_delay_ms >= 500.0 + i.torque_phase_ms,
        "t_delay {} before fill and hand-over ended ({} ms)",
        i.t_delay_ms,
        500.0 + i.torque_phase_ms
    );
    assert!(
        (i.t_delay_ms - 878.0).abs() <= 0.02 * 878.0,
        "t_delay {}",
        i.t_delay_ms
    );
    // The whole-shift output peak-to-peak — reported beside jerk, no Table 5 goal — is far
    // above 10 rpm: about one straight line it holds the change from D2's to D3's acceleration
    // and the half-shafts' wind-up under the speed phase's torque hump (docs/evaluation.md).
    assert!(i.output_pp_shift_rpm > 20.0, "{i:?}");
    assert!(
        i.output_pp_shift_rpm <= i.output_rigid_pp_rpm + i.output_windup_pp_rpm + 1e-9,
        "p-p about a line is sub-additive: {i:?}"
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
        assert!(i.goals().t_sp_ms, "{:?}: {i:?}", span.info);
        // How well the drawing's calibration suits this unit is the calibration's business
        // (docs/evaluation.md has the table); the D2D3 it was drawn for meets every goal.
        if span.info.from == Gear::D2 {
            assert!(i.all_goals(), "{:?}: {i:?}", span.info);
        }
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
/// 15, 30 or 50 % throttle and the friction work never rises — the engine's energy leaves as
/// reduced torque instead of as heat in the on-coming. With the DP8-ramp speed phase it no
/// longer lowers the jerk: the turbine reaches synchronism sooner and locks harder (measured in
/// docs/evaluation.md), so it stays off by default.
#[test]
fn an_engine_led_speed_phase_saves_friction_work_without_firing_a_limit() {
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
            assert!(!on.timed_out, "{at}: {on:?}");
            assert!(
                on.friction_work_kj <= off.friction_work_kj + 1e-3,
                "{at}: W_f {} → {}",
                off.friction_work_kj,
                on.friction_work_kj
            );
            if u == Upshift::D2D3 && th == 30.0 {
                assert!(on.friction_work_kj < 0.95 * off.friction_work_kj, "{on:?}");
                assert!(on.t_sp_ms < off.t_sp_ms, "{on:?}");
            }
        }
    }
}

/// Every Table 5 indicator converges with the plant's step: at the 1 ms we use, each is within
/// 2 % (or its resolution) of the value at 0.1 ms — lags are discretised exactly, a lock or a
/// release falls inside its step, events fall on the same instant whatever the step.
#[test]
fn the_indicators_do_not_depend_on_the_step_size() {
    use host_sim::evaluate::INDICATORS;
    for (u, th, cal) in [
        (Upshift::D2D3, 30.0, Calibration::DEFAULT),
        (Upshift::D2D3, 30.0, papers_final_calibration()),
        (Upshift::D1D2, 50.0, Calibration::DEFAULT),
        (Upshift::D4D5, 15.0, Calibration::DEFAULT),
    ] {
        let rows = host_sim::cli::convergence(u, th, cal).unwrap();
        let (coarse, fine) = (rows[0].1.values(), rows[rows.len() - 1].1.values());
        for (k, d) in INDICATORS.iter().enumerate() {
            let diff = (coarse[k] - fine[k]).abs();
            assert!(
                diff <= d.resolution || diff <= 0.02 * fine[k].abs(),
                "{} at {th} %: {} {} at 1 ms vs {} at 0.1 ms",
                u.name(),
                d.name,
                coarse[k],
                fine[k]
            );
        }
    }
}

/// The controller sees the plant as a TCU does: tone-wheel speeds are a mean over the last
/// few milliseconds of edges (and the firmware filters them again, SpdFiltTc), so in the speed
/// phase — the turbine falling at some 6 000 rpm/s — the readings it gets trail the plant by a
/// few milliseconds (4 ms measured); engine torque arrives over CAN every 10 ms, off the truth
/// by the engine controller's error (+4 % and +3 N·m on this unit).
#[test]
fn the_controller_sees_the_plant_through_tone_wheels_and_can() {
    let cal = Calibration::DEFAULT;
    let scenario = Scenario::forced_upshift(Upshift::D2D3, 30.0, &cal);
    let plant = PlantParams::default();
    let mut l = mil::Loop::new(&scenario, cal, CalSource::Flash, &plant);
    let mut worst_lag_ms = 0.0f64;
    let mut torque_ratio = Vec::new();
    let mut expected_ratio = Vec::new();
    let mut history: Vec<(f64, f64)> = Vec::new();
    while l.time_s() < scenario.duration_s {
        let before = (
            l.time_s(),
            l.plant.turbine_rpm(),
            l.plant.engine_torque_nm(),
        );
        history.push((before.0, before.1));
        let s = l.step(&scenario);
        let Some(i) = l.tick_inputs else { continue };
        torque_ratio.push(f64::from(i.engine_torque_nm) / before.2.max(1.0));
        // What the engine controller's error alone makes of the true torque now.
        expected_ratio.push(1.04 + 3.0 / before.2.max(1.0));
        if s.phase == firmware::Phase::Speed {
            // How long ago was the plant's turbine at the speed the TCU reads now?
            let seen = f64::from(i.turbine_speed_rpm);
            if let Some(k) = history.iter().rposition(|(_, n)| *n >= seen) {
                worst_lag_ms = worst_lag_ms.max((before.0 - history[k].0) * 1e3);
            }
        }
    }
    // Half the 4 ms span the speed is averaged over (2 ms), up to one tooth period at the
    // speed phase's turbine (36 teeth at ≥ 1500 rpm: ≤ 1.1 ms) and the 1 ms step: 2–4.1 ms.
    assert!(
        (2.0..=4.1).contains(&worst_lag_ms),
        "the tone wheel trails by {worst_lag_ms} ms"
    );
    let mean = torque_ratio.iter().sum::<f64>() / torque_ratio.len() as f64;
    let want = expected_ratio.iter().sum::<f64>() / expected_ratio.len() as f64;
    // The engine controller's +4 % and +3 N·m, averaged over the run; the rest is the frame's
    // age (up to 12 ms) and its 0.5 N·m resolution while the torque moves in the shift.
    assert!(
        (mean - want).abs() < 0.002,
        "the engine controller reads {mean}, its error alone gives {want}"
    );
}

/// At 50 % throttle the off-going B1 holds through D2D3's torque phase, so Δω_Turb-OG there is
/// the half-shaft unwinding as the output torque falls — the turbine, locked to the output,
/// against the car — and only a slower hand-over makes it smaller (TPTrqRate). Checked a second
/// way, from the torque instead of the speeds: the shafts unwind at their torque's rate of
/// change over their stiffness, i_old × fd² × dT_out/dt / k at the turbine.
#[test]
fn at_high_load_the_torque_phase_follows_the_output_torque_rate_the_driveline_takes() {
    let rate_off = |cal: &Calibration| {
        let mut c = *cal;
        if let Some(u) = c.upshift.get_mut(Upshift::D2D3 as usize) {
            u.tp_rate_nm_per_ms = [0.0; 2];
        }
        c
    };
    let ratio = Calibration::DEFAULT.gear(Gear::D2).unwrap().ratio as f64;
    let d = PlantParams::default().driveline;
    // Over the shift while B1 is locked: the largest turbine speed off the output × the old
    // ratio (clutch slip), and the fastest unwinding the output torque's rate asks for (its
    // change over ±5 ms, one sample a millisecond).
    let decompose = |run: &mil::Run| {
        let locked: Vec<usize> = (5..run.samples.len().saturating_sub(5))
            .filter(|&i| {
                let s = &run.samples[i];
                s.shift.is_some() && s.slip_rpm[3].abs() < 1.0
            })
            .collect();
        let slip = locked
            .iter()
            .map(|&i| (run.samples[i].turbine_rpm - ratio * run.samples[i].output_rpm).abs())
            .fold(0.0_f64, f64::max);
        let unwinding = locked
            .iter()
            .map(|&i| {
                let rate = (run.samples[i + 5].output_torque_nm
                    - run.samples[i - 5].output_torque_nm)
                    / 0.010;
                ratio * d.final_drive * d.final_drive * rate / d.halfshaft_stiffness_nm_per_rad
                    * 60.0
                    / (2.0 * std::f64::consts::PI)
            })
            .fold(0.0_f64, f64::min);
        (slip, unwinding)
    };
    // Measured: TPTm alone −34.9 rpm in a 213 ms hand-over; at 0.85 N·m/ms 292 ms and −24.1 rpm.
    let (run_off, off) =
        run_shift(Upshift::D2D3, 50.0, rate_off(&Calibration::DEFAULT), 1).unwrap();
    let (run_on, on) = run_shift(Upshift::D2D3, 50.0, Calibration::DEFAULT, 1).unwrap();
    assert!(
        off.turbine_og_rpm < -30.0 && on.turbine_og_rpm > -30.0,
        "{off:?}\n{on:?}"
    );
    assert!(on.torque_phase_ms > off.torque_phase_ms + 50.0, "{on:?}");
    for (run, ind) in [(&run_off, &off), (&run_on, &on)] {
        let (slip, unwinding) = decompose(run);
        assert!(slip < 1.0, "B1 slipped {slip} rpm");
        assert!(
            (unwinding - ind.turbine_og_rpm).abs() < 0.1 * ind.turbine_og_rpm.abs(),
            "the shafts' {unwinding} rpm against Δω_Turb-OG {}",
            ind.turbine_og_rpm
        );
    }
    // At 30 % the step over the rate is shorter than TPTm: the same shift, sample for sample.
    let (part_off, _) = run_shift(Upshift::D2D3, 30.0, rate_off(&Calibration::DEFAULT), 1).unwrap();
    let (part_on, _) = run_shift(Upshift::D2D3, 30.0, Calibration::DEFAULT, 1).unwrap();
    assert_eq!(part_off.samples, part_on.samples);
}
