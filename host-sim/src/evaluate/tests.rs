//! Indicator definitions on synthetic traces whose answers are known.
use super::*;
use crate::plant::friction::Mode;
use firmware::{Element, Fallback};

const R2: f64 = 2.996295;
const R3: f64 = 1.633803;

fn sample(t: f64) -> Sample {
    Sample {
        t_s: t,
        throttle_pct: 30.0,
        engine_rpm: 0.0,
        turbine_rpm: 0.0,
        output_rpm: 0.0,
        wheel_output_rpm: 0.0,
        vehicle_speed_m_s: 0.0,
        accel_m_s2: 0.0,
        engine_torque_nm: 0.0,
        output_torque_nm: 0.0,
        cmd_bar: [0.0; 5],
        chamber_bar: [0.0; 5],
        torque_nm: [0.0; 5],
        slip_rpm: [0.0; 5],
        mode: [Mode::Open; 5],
        friction_j: 0.0,
        gear: Gear::D2,
        target_gear: Gear::D2,
        phase: Phase::Idle,
        shift: None,
        timeout: None,
        fallback: Fallback::None,
        torque_reduction_nm: 0.0,
    }
}

/// A D2→D3 from 1.0 s: fill to 1.3, torque phase to 1.5, speed phase to 1.75, shift end to
/// 1.8, rapid ramp to 2.0. Output speed: ramp plus a ±4 rpm wiggle; turbine: +20 rpm flare at
/// 1.2 s, −40 rpm undershoot after synchronism; acceleration 0.5·sin(2π·2t); 1.5 kJ of slip.
fn synthetic() -> Vec<Sample> {
    let info = ShiftInfo {
        kind: ShiftKind::PowerOnUpshift,
        from: Gear::D2,
        to: Gear::D3,
        off_going: Some(Element::B1),
        on_coming: Some(Element::C3),
    };
    (0..3000)
        .map(|k| {
            let t = (k + 1) as f64 * 1e-3;
            let mut s = sample(t);
            s.wheel_output_rpm = 600.0 + 50.0 * t;
            s.output_rpm =
                s.wheel_output_rpm + 4.0 * (2.0 * std::f64::consts::PI * 3.0 * (t - 1.0)).cos();
            s.accel_m_s2 = 0.5 * (2.0 * std::f64::consts::PI * 2.0 * t).sin();
            let in_shift = (1.0..2.0).contains(&t);
            s.phase = match t {
                _ if !in_shift => Phase::Idle,
                t if t < 1.3 => Phase::Fill,
                t if t < 1.5 => Phase::Torque,
                t if t < 1.75 => Phase::Speed,
                t if t < 1.8 => Phase::ShiftEnd,
                _ => Phase::RapidRamp,
            };
            s.shift = in_shift.then_some(info);
            let bump = |c: f64, w: f64| (-(t - c).powi(2) / (2.0 * w * w)).exp();
            s.turbine_rpm = if t < 1.5 {
                s.output_rpm * R2 + 20.0 * bump(1.2, 0.02)
            } else if t < 1.75 {
                let x = (t - 1.5) / 0.25;
                s.output_rpm * (R2 + (R3 - R2) * x)
            } else {
                s.output_rpm * R3 - 40.0 * bump(1.85, 0.02)
            };
            s.friction_j = 1500.0 * ((t - 1.0) / 1.0).clamp(0.0, 1.0);
            s
        })
        .collect()
}

#[test]
fn indicators_of_a_synthetic_shift_are_the_known_ones() {
    let samples = synthetic();
    let spans = shifts(&samples);
    assert_eq!(spans.len(), 1);
    let i = evaluate(&samples, &spans[0], &Calibration::DEFAULT).unwrap();
    assert!(
        (i.t_delay_ms - 500.0).abs() <= 1.0,
        "t_delay {}",
        i.t_delay_ms
    );
    assert!((i.t_sp_ms - 250.0).abs() <= 1.0, "t_sp {}", i.t_sp_ms);
    assert!(
        (i.turbine_og_rpm - 20.0).abs() < 0.5,
        "og {}",
        i.turbine_og_rpm
    );
    assert!(
        (i.turbine_sp_rpm + 40.0).abs() < 0.5,
        "sp {}",
        i.turbine_sp_rpm
    );
    // ±4 rpm about the trend (a cosine of whole periods does not tilt the fitted line).
    assert!(
        (i.output_pp_rpm - 8.0).abs() < 0.3,
        "output pp {}",
        i.output_pp_rpm
    );
    // The wiggle is all wind-up; the wheels' straight line leaves nothing on a rigid driveline.
    assert!(
        (i.output_windup_pp_rpm - 8.0).abs() < 1e-9,
        "wind-up {}",
        i.output_windup_pp_rpm
    );
    assert!(
        i.output_rigid_pp_rpm < 1e-6,
        "rigid-driveline Δω_out {}",
        i.output_rigid_pp_rpm
    );
    // 0.5·2π·2 = 6.283 m/s³, barely touched by a 10 Hz filter.
    assert!(
        (i.jerk_m_s3 - std::f64::consts::TAU).abs() < 0.05,
        "jerk {}",
        i.jerk_m_s3
    );
    assert!(
        (i.friction_work_kj - 1.5).abs() < 0.01,
        "W_f {}",
        i.friction_work_kj
    );
    assert!(!i.timed_out);
    let g = i.goals();
    assert!(g.turbine_og_rpm && g.output_pp_rpm && g.turbine_sp_rpm && g.t_sp_ms);
}

/// A flawless D2→D3 at 30 % on a rigid driveline: no wind-up, no transient, only the change
/// of acceleration the ratio step makes (146 → 87 rpm/s at the output shaft, as our car at
/// 30 % throttle) half-way through the speed phase. Δω_out about one straight line still
/// misses 10 rpm: that much of it is the definition's own, and the split shows it.
#[test]
fn a_flawless_shift_misses_the_delta_omega_out_goal_by_the_straight_line_alone() {
    let mut samples = synthetic();
    for s in &mut samples {
        let t = s.t_s;
        let kink = 1.6;
        s.output_rpm = 600.0 + 146.0 * t.min(kink) + 87.0 * (t - kink).max(0.0);
        s.wheel_output_rpm = s.output_rpm;
    }
    let spans = shifts(&samples);
    let i = evaluate(&samples, &spans[0], &Calibration::DEFAULT).unwrap();
    assert!(
        i.output_windup_pp_rpm < 1e-9,
        "wind-up {}",
        i.output_windup_pp_rpm
    );
    assert!(
        (i.output_pp_rpm - i.output_rigid_pp_rpm).abs() < 1e-9,
        "all of Δω_out is the car's own: {} vs {}",
        i.output_pp_rpm,
        i.output_rigid_pp_rpm
    );
    // 59 rpm/s kink at 0.6 of a 1 s window: ≈ 59·1·0.6·0.4 = 14.2 about the endpoints'
    // line, 15.3 about the best one.
    assert!(
        (i.output_pp_rpm - 15.27).abs() < 0.05,
        "a kinked line of 59 rpm/s over 1 s: {} rpm",
        i.output_pp_rpm
    );
    assert!(i.output_pp_rpm > GOAL_OUTPUT_PP_RPM);
    assert!(!i.goals().output_pp_rpm);
}

/// A flare that starts as the off-going lets go, i.e. just after the controller's torque phase
/// has ended, is still a flare: the turbine above the old gear's speed in an upshift.
#[test]
fn a_flare_just_after_the_torque_phase_counts_for_delta_omega_turb_og() {
    let mut samples = synthetic();
    for s in &mut samples {
        let t = s.t_s;
        if (1.5..1.75).contains(&t) {
            // 45 rpm above the old gear's speed 20 ms into the speed phase, then the fall.
            let x = (t - 1.5) / 0.25;
            let flare = 45.0 * (-(t - 1.52).powi(2) / (2.0 * 0.01f64.powi(2))).exp();
            s.turbine_rpm = s.output_rpm * (R2 + (R3 - R2) * x * x) + flare;
        }
    }
    let spans = shifts(&samples);
    let i = evaluate(&samples, &spans[0], &Calibration::DEFAULT).unwrap();
    // The flare's peak sits where the fall has barely begun: (R3 − R2)·0.08²·n_out ≈ −5 rpm.
    assert!(
        i.turbine_og_rpm > 38.0 && i.turbine_og_rpm < 45.5,
        "og {}",
        i.turbine_og_rpm
    );
    assert!(!i.goals().turbine_og_rpm);
    // The speed phase's own fall toward the new gear is no tie-up: the synthetic without the
    // flare reads only its fill-phase flare (+20 rpm, the first test).
}

#[test]
fn the_jerk_filter_passes_dc_and_stops_high_frequencies() {
    let n = 4000;
    let dc = zero_phase_lowpass(&vec![2.0; n], 10.0, 1e-3);
    assert!(dc.iter().all(|y| (y - 2.0).abs() < 1e-12));
    let hf: Vec<f64> = (0..n)
        .map(|k| (2.0 * std::f64::consts::PI * 100.0 * k as f64 * 1e-3).sin())
        .collect();
    let y = zero_phase_lowpass(&hf, 10.0, 1e-3);
    let amp = y[1000..3000].iter().fold(0.0f64, |m, v| m.max(v.abs()));
    // Two passes of a second-order filter at a decade above cut-off: about 1e-4.
    assert!(amp < 2e-4, "{amp}");
}

#[test]
fn batch_scores_follow_eq_2_and_the_weights() {
    let base = Indicators {
        t_delay_ms: 500.0,
        t_sp_ms: 200.0,
        turbine_og_rpm: -10.0,
        output_pp_rpm: 5.0,
        turbine_sp_rpm: 30.0,
        jerk_m_s3: 3.0,
        friction_work_kj: 2.0,
        output_pp_tp_rpm: 3.0,
        output_rigid_pp_rpm: 2.0,
        output_windup_pp_rpm: 4.0,
        shift_time_ms: 900.0,
        timed_out: false,
    };
    let worse = Indicators {
        turbine_og_rpm: 40.0,
        t_delay_ms: 600.0,
        jerk_m_s3: 6.0,
        ..base
    };
    let s = score_batch(&[base, worse], &PhaseWeights::default());
    assert_eq!(s[0].fill, 0.0);
    assert_eq!(s[1].fill, 1.0);
    assert_eq!(s[1].torque, 0.5);
    let w = PhaseWeights::default();
    assert!(
        (s[1].speed - w.speed[1]).abs() < 1e-12,
        "only jerk differs in the speed phase"
    );
}
