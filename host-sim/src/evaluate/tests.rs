//! Indicator definitions on synthetic traces whose answers are known.
use super::*;
use crate::plant::friction::Mode;
use firmware::{Element, Fallback};

const R2: f64 = 2.996295;
const R3: f64 = 1.633803;
const TAU: f64 = std::f64::consts::TAU;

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
        stroked: [false; 5],
        owc_locked: false,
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

/// The controller's phase at `t` of a shift commanded at 1.0 s and over at 2.0 s: the fill,
/// torque phase, speed phase and shift end each until its `ends` (s), the rapid ramp after.
fn phase_at(t: f64, ends: [f64; 4]) -> Phase {
    let [fill, torque, speed, shift_end] = ends;
    match t {
        _ if !(1.0..2.0).contains(&t) => Phase::Idle,
        t if t < fill => Phase::Fill,
        t if t < torque => Phase::Torque,
        t if t < speed => Phase::Speed,
        t if t < shift_end => Phase::ShiftEnd,
        _ => Phase::RapidRamp,
    }
}

fn bump(t: f64, c: f64, w: f64) -> f64 {
    (-(t - c).powi(2) / (2.0 * w * w)).exp()
}

/// A D2→D3 commanded at 1.0 s: fill to 1.3 (C3 strokes at 1.25), torque phase to 1.5 (B1's
/// torque handed over linearly, its clamping gone at 1.5), speed phase to 1.75 (C3 locks),
/// shift end to 1.8, rapid ramp to 2.0. The car's speed rises at 50 rpm/s at the output
/// shaft; in the torque phase the output shaft swings 2·(cos(2π·5 Hz·t) − 1) rpm against it
/// (one whole period). The turbine flares +20 rpm at 1.2 s and swings −40 rpm about the car's
/// new-gear speed after synchronism; the acceleration holds 1 m/s² but for a 0.3 m/s² dip at
/// 1.15 s in the fill; 1.5 kJ of slip.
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
            let flare = 20.0 * bump(t, 1.2, 0.02);
            let mut s = sample(t);
            s.wheel_output_rpm = 600.0 + 50.0 * t;
            let swing = if (1.3..1.5).contains(&t) {
                2.0 * ((TAU * 5.0 * (t - 1.3)).cos() - 1.0)
            } else {
                0.0
            };
            s.output_rpm = s.wheel_output_rpm + swing;
            s.accel_m_s2 = 1.0 - 0.3 * bump(t, 1.15, 0.02);
            let in_shift = (1.0..2.0).contains(&t);
            s.phase = phase_at(t, [1.3, 1.5, 1.75, 1.8]);
            s.shift = in_shift.then_some(info);
            let b1 = Element::B1.index();
            let c3 = Element::C3.index();
            s.mode[b1] = if t < 1.5 { Mode::Locked } else { Mode::Open };
            s.torque_nm[b1] = if t < 1.3 {
                100.0
            } else if t < 1.5 {
                100.0 * (1.5 - t) / 0.2
            } else {
                0.0
            };
            s.stroked[c3] = t >= 1.25;
            s.mode[c3] = match t {
                t if t < 1.25 => Mode::Open,
                t if t < 1.75 => Mode::Slipping,
                _ => Mode::Locked,
            };
            s.turbine_rpm = turbine(&s) + flare;
            s.friction_j = 1500.0 * ((t - 1.0) / 1.0).clamp(0.0, 1.0);
            s
        })
        .collect()
}

/// The synthetic's turbine from its output speed: the old gear's ratio until the release at
/// 1.5 s, the ratio moving to the new gear's by 1.75 s, then −40 rpm at 1.85 s.
fn turbine(s: &Sample) -> f64 {
    let t = s.t_s;
    if t < 1.5 {
        s.output_rpm * R2
    } else if t < 1.75 {
        let x = (t - 1.5) / 0.25;
        s.output_rpm * (R2 + (R3 - R2) * x)
    } else {
        s.output_rpm * R3 - 40.0 * bump(t, 1.85, 0.02)
    }
}

/// `got` within `tol` of `want`, named in the failure.
fn assert_near(what: &str, got: f64, want: f64, tol: f64) {
    assert!(
        (got - want).abs() <= tol,
        "{what} {got}, want {want} ± {tol}"
    );
}

fn evaluate_all(samples: &[Sample]) -> Indicators {
    let spans = shifts(samples);
    assert_eq!(spans.len(), 1);
    evaluate(samples, &spans[0], &Calibration::DEFAULT).unwrap()
}

#[test]
fn indicators_of_a_synthetic_shift_are_the_known_ones() {
    let i = evaluate_all(&synthetic());
    // Command at 1.0 s (the first sample of the shift), B1 released at 1.5, C3 locked at 1.75.
    assert!(
        (i.t_delay_ms - 500.0).abs() <= 1.0,
        "t_delay {}",
        i.t_delay_ms
    );
    assert!((i.t_sp_ms - 250.0).abs() <= 1.0, "t_sp {}", i.t_sp_ms);
    // The torque phase ends as B1's torque is gone (2 % of its 100 N·m: 4 ms before 1.5 s).
    assert!(
        (i.torque_phase_ms - 196.0).abs() <= 1.0,
        "torque phase {}",
        i.torque_phase_ms
    );
    // The fill's flare against the car's speed; the torque phase's swing is 4 rpm × 3 = 12.
    assert!(
        (i.turbine_og_rpm - 20.0).abs() < 0.5,
        "og {}",
        i.turbine_og_rpm
    );
    assert!(
        (i.turbine_og_trend_rpm - 20.0).abs() < 0.5,
        "og trend {}",
        i.turbine_og_trend_rpm
    );
    assert!(
        (i.fill_dip_m_s2 - 0.3).abs() < 1e-3,
        "dip {}",
        i.fill_dip_m_s2
    );
    assert_eq!(i.fill_late_ms, 0.0);
    assert!(
        (i.turbine_sp_rpm + 40.0).abs() < 0.5,
        "sp {}",
        i.turbine_sp_rpm
    );
    // The swing over the torque phase: a cosine of one whole period does not tilt the line,
    // but the window ends 4 ms short of the period, which tilts it a little.
    assert!(
        (i.output_pp_rpm - 4.0).abs() < 0.1,
        "output pp {}",
        i.output_pp_rpm
    );
    // The swing is all wind-up; the wheels' straight line leaves nothing on a rigid driveline.
    assert!(
        (i.output_windup_pp_rpm - 4.0).abs() < 1e-9,
        "wind-up {}",
        i.output_windup_pp_rpm
    );
    assert!(
        i.output_rigid_pp_rpm < 1e-6,
        "rigid-driveline Δω_out {}",
        i.output_rigid_pp_rpm
    );
    assert!(
        (i.friction_work_kj - 1.5).abs() < 0.01,
        "W_f {}",
        i.friction_work_kj
    );
    assert!(!i.timed_out);
    assert!(i.goals().table5() && i.goals().fill_complete && i.all_goals());
}

#[test]
fn jerk_is_the_largest_slope_of_the_filtered_acceleration() {
    let mut samples = synthetic();
    for s in &mut samples {
        s.accel_m_s2 = 0.5 * (TAU * 2.0 * s.t_s).sin();
    }
    let i = evaluate_all(&samples);
    // 0.5·2π·2 = 6.283 m/s³, barely touched by a 10 Hz filter.
    assert!((i.jerk_m_s3 - TAU).abs() < 0.05, "jerk {}", i.jerk_m_s3);
}

/// The case the old reference could not see: the turbine locked to the output shaft through
/// the off-going while an early on-coming drags the gear set. The output shaft — and the turbine
/// with it — falls behind the car as the half-shafts unwind under the drag (45 rpm at the turbine,
/// 15 at the output), and the car itself loses speed against its own trend. Against
/// n_output·i_old the turbine reads exactly zero; against the car's speed it is a tie-up, and
/// against the turbine's own trend too.
#[test]
fn a_turbine_locked_to_the_output_shaft_while_the_car_decelerates_reads_as_a_tie_up() {
    let mut samples = synthetic();
    for s in &mut samples {
        let t = s.t_s;
        // The car: 50 rpm/s until the drag at 1.15 s takes 5 rpm off it, smoothly.
        let lost = 5.0 * (1.0 + ((t - 1.15) / 0.03).tanh()) / 2.0;
        s.wheel_output_rpm = 600.0 + 50.0 * t - lost;
        let unwind = 15.0 * bump(t, 1.16, 0.015);
        s.output_rpm = s.wheel_output_rpm - unwind;
        s.turbine_rpm = turbine(s);
        s.accel_m_s2 = 1.0;
    }
    let old: f64 = samples
        .iter()
        .filter(|s| s.phase == Phase::Fill)
        .map(|s| s.turbine_rpm - s.output_rpm * R2)
        .fold(0.0, |m, d| if d.abs() > m.abs() { d } else { m });
    // The old reference, computed here: zero on this trace by construction — the blindness.
    assert!(old.abs() < 1e-9, "n_output·i_old cannot see it: {old}");
    let i = evaluate_all(&samples);
    assert!(
        i.turbine_og_rpm < -30.0 && (i.turbine_og_rpm + 15.0 * R2).abs() < 2.0,
        "against the car: {}",
        i.turbine_og_rpm
    );
    assert!(
        i.turbine_og_trend_rpm < -30.0,
        "against the turbine's trend: {}",
        i.turbine_og_trend_rpm
    );
    assert!(!i.goals().turbine_og_rpm);
}

/// On a rigid driveline the same drag only slows the car: the turbine stays on the car's speed,
/// and what shows is the car's acceleration falling — the fill dip — and the turbine falling
/// behind its own pre-shift trend.
#[test]
fn on_a_rigid_driveline_a_fill_tie_up_shows_as_the_fill_dip_and_against_the_trend() {
    let mut samples = synthetic();
    for s in &mut samples {
        let t = s.t_s;
        let lost = 20.0 * (1.0 + ((t - 1.15) / 0.03).tanh()) / 2.0;
        s.wheel_output_rpm = 600.0 + 50.0 * t - lost;
        s.output_rpm = s.wheel_output_rpm;
        s.turbine_rpm = turbine(s);
        // d/dt of the lost speed (rpm/s at the output shaft), in m/s² at this car: 1 rpm/s
        // there is 0.317 m · 2π/60 / 3.2 per second.
        let sech2 = 1.0 / ((t - 1.15) / 0.03).cosh().powi(2);
        let drag_rpm_s = 20.0 / (2.0 * 0.03) * sech2;
        s.accel_m_s2 = 1.0 - drag_rpm_s * 0.317 * TAU / 60.0 / 3.2;
    }
    let i = evaluate_all(&samples);
    // (Zero but for the f32 ratio of the calibration against the f64 one here.)
    assert!(i.turbine_og_rpm.abs() < 1e-3, "{}", i.turbine_og_rpm);
    assert!(
        i.turbine_og_trend_rpm < -30.0 && (i.turbine_og_trend_rpm + 20.0 * R2).abs() < 3.0,
        "{}",
        i.turbine_og_trend_rpm
    );
    assert!(i.fill_dip_m_s2 > 0.1, "dip {}", i.fill_dip_m_s2);
}

/// A fill that leaves the on-coming short of its kiss point when the torque phase begins has
/// failed its purpose, even where nothing else shows it yet.
#[test]
fn a_fill_that_ends_short_of_the_kiss_point_is_late() {
    let mut samples = synthetic();
    let c3 = Element::C3.index();
    for s in &mut samples {
        s.stroked[c3] = s.t_s >= 1.35;
    }
    let i = evaluate_all(&samples);
    assert!((i.fill_late_ms - 50.0).abs() <= 1.0, "{}", i.fill_late_ms);
    assert!(!i.goals().fill_complete && !i.all_goals());
    assert!(i.goals().table5(), "no Table 5 goal is about it");
}

/// A flawless D2→D3 at 30 % on a rigid driveline: no wind-up, no transient, only the change
/// of acceleration the ratio step makes (146 → 87 rpm/s at the output shaft, as our car at
/// 30 % throttle) half-way through the speed phase. The whole-shift figure about one straight
/// line still reads 15 rpm: that much of it is the definition's own, which is why Table 5's
/// 10 rpm is judged over the torque phase and the whole shift is only reported.
#[test]
fn a_flawless_shift_reads_15_rpm_over_the_whole_shift_and_nothing_in_the_torque_phase() {
    let mut samples = synthetic();
    for s in &mut samples {
        let t = s.t_s;
        let kink = 1.6;
        s.output_rpm = 600.0 + 146.0 * t.min(kink) + 87.0 * (t - kink).max(0.0);
        s.wheel_output_rpm = s.output_rpm;
    }
    let i = evaluate_all(&samples);
    assert!(
        i.output_windup_pp_rpm < 1e-9,
        "wind-up {}",
        i.output_windup_pp_rpm
    );
    assert!(
        (i.output_pp_shift_rpm - i.output_rigid_pp_rpm).abs() < 1e-9,
        "all of the whole-shift figure is the car's own: {} vs {}",
        i.output_pp_shift_rpm,
        i.output_rigid_pp_rpm
    );
    // 59 rpm/s kink at 0.6 of a 1 s window: ≈ 59·1·0.6·0.4 = 14.2 about the endpoints'
    // line, 15.3 about the best one.
    assert!(
        (i.output_pp_shift_rpm - 15.27).abs() < 0.05,
        "a kinked line of 59 rpm/s over 1 s: {} rpm",
        i.output_pp_shift_rpm
    );
    assert!(i.output_pp_rpm < 1e-6, "{}", i.output_pp_rpm);
    assert!(i.goals().output_pp_rpm);
}

/// A flare that starts as the off-going lets go — after its clamping is gone, in the speed
/// phase — is still a flare: in an upshift the turbine must only fall.
#[test]
fn a_flare_after_the_release_counts_for_delta_omega_turb_og() {
    let mut samples = synthetic();
    for s in &mut samples {
        let t = s.t_s;
        if (1.5..1.75).contains(&t) {
            // 45 rpm above the old gear's speed 20 ms into the speed phase, then the fall.
            let x = (t - 1.5) / 0.25;
            s.turbine_rpm = s.output_rpm * (R2 + (R3 - R2) * x * x) + 45.0 * bump(t, 1.52, 0.01);
        } else if t < 1.5 {
            s.turbine_rpm = turbine(s);
        }
    }
    let i = evaluate_all(&samples);
    // The flare's peak sits where the fall has barely begun: (R3 − R2)·0.08²·n_out ≈ −5 rpm.
    assert!(
        i.turbine_og_rpm > 38.0 && i.turbine_og_rpm < 45.5,
        "og {}",
        i.turbine_og_rpm
    );
    assert!(!i.goals().turbine_og_rpm);
}

/// The synthetic D2→D3 whose off-going keeps 5 % of its torque (above the 2 % that says handed
/// over) until it slips at 1.48 s and lets go at 1.5, the output shaft surging 400 rpm/s from
/// the slip on (the speed phase's inertia torque), its ratio moving toward the new gear's: the
/// torque phase ends as the slip begins, and the surge is the speed phase's, not Δω_out's. The
/// same slip as a flare (the turbine rising) is the hand-over still under way.
#[test]
fn the_torque_phase_ends_when_the_off_going_begins_to_slip_for_good() {
    let b1 = Element::B1.index();
    let mut samples = synthetic();
    for s in &mut samples {
        let t = s.t_s;
        if (1.3..1.5).contains(&t) {
            s.torque_nm[b1] = 5.0 + 95.0 * (1.5 - t) / 0.2;
        }
        if (1.48..1.5).contains(&t) {
            s.mode[b1] = Mode::Slipping;
        }
        if (1.48..1.75).contains(&t) {
            s.output_rpm += 400.0 * (t - 1.48).min(0.02);
        }
        // The ratio moves toward the new gear's from the slip on.
        s.turbine_rpm = if (1.48..1.75).contains(&t) {
            s.output_rpm * (R2 + (R3 - R2) * (t - 1.48) / 0.27)
        } else {
            turbine(s)
        };
    }
    let i = evaluate_all(&samples);
    assert_near("torque_phase_ms", i.torque_phase_ms, 180.0, 1.0);
    // The swing alone (4 rpm; the window ends a tenth of its period short, which tilts the
    // line a little), not the surge's 8 rpm on top.
    assert_near("output_pp_rpm", i.output_pp_rpm, 4.0, 0.3);
    // t_sp still runs from the release.
    assert_near("t_sp_ms", i.t_sp_ms, 250.0, 1.0);
    for s in &mut samples {
        // The turbine 40 rpm above the old gear as the off-going lets go.
        if (1.48..1.51).contains(&s.t_s) {
            s.turbine_rpm = s.output_rpm * R2 + 2000.0 * (s.t_s - 1.48);
        }
    }
    let flare = evaluate_all(&samples);
    assert_near("torque_phase_ms", flare.torque_phase_ms, 200.0, 1.0);
}

/// A power-on D3→D2 commanded at 1.0 s slips its off-going first: C3 slips from 1.2 s (its
/// speed phase, the turbine rising to D2's speed by 1.5) while it still carries 60 N·m, then
/// hands that over to B1 by 1.7 and lets go. The slip toward the new gear is the downshift's
/// speed phase, not the end of a hand-over: its torque-phase window runs from 1.2 until C3's
/// torque is gone, not one sample.
#[test]
fn a_power_on_downshift_s_early_slip_does_not_end_its_torque_phase() {
    let info = ShiftInfo {
        kind: ShiftKind::PowerOnDownshift,
        from: Gear::D3,
        to: Gear::D2,
        off_going: Some(Element::C3),
        on_coming: Some(Element::B1),
    };
    let (b1, c3) = (Element::B1.index(), Element::C3.index());
    let samples: Vec<Sample> = (0..3000)
        .map(|k| {
            let t = (k + 1) as f64 * 1e-3;
            let mut s = sample(t);
            s.wheel_output_rpm = 600.0 + 50.0 * t;
            s.output_rpm = s.wheel_output_rpm;
            let in_shift = (1.0..2.0).contains(&t);
            s.phase = match t {
                _ if !in_shift => Phase::Idle,
                t if t < 1.2 => Phase::Fill,
                t if t < 1.5 => Phase::Speed,
                t if t < 1.7 => Phase::Torque,
                _ => Phase::RapidRamp,
            };
            s.shift = in_shift.then_some(info);
            s.mode[c3] = match t {
                t if t <= 1.2 => Mode::Locked,
                t if t < 1.7 => Mode::Slipping,
                _ => Mode::Open,
            };
            s.torque_nm[c3] = if t < 1.5 {
                60.0
            } else {
                (60.0 * (1.7 - t) / 0.2).max(0.0)
            };
            s.stroked[b1] = t >= 1.15;
            s.mode[b1] = if t < 1.5 { Mode::Open } else { Mode::Locked };
            let x = ((t - 1.2) / 0.3).clamp(0.0, 1.0);
            s.turbine_rpm = s.output_rpm * (R3 + (R2 - R3) * x);
            s
        })
        .collect();
    let i = evaluate_all(&samples);
    assert!(
        i.torque_phase_ms > 400.0,
        "torque phase {} ms",
        i.torque_phase_ms
    );
}

/// A D1→D2 commanded at 1.0 s whose one-way clutch overruns as B1 takes the reaction (its
/// torque crossing zero: the turbine 10 rpm below the old gear at 1.32 s) and catches again
/// at 1.34, then lets go for good at 1.45; the ratio moves to D2's by 1.70, where B1 locks.
/// The ratio changes from 1.45 only: t_sp 250 ms, t_delay 450 ms, and the dip before, with
/// the clutch holding again after it, is the torque phase's (Δω_Turb-OG −10 rpm).
#[test]
fn a_one_way_clutch_that_overruns_and_catches_again_has_not_released() {
    let r1 = ratio(&Calibration::DEFAULT, Gear::D1);
    let info = ShiftInfo {
        kind: ShiftKind::PowerOnUpshift,
        from: Gear::D1,
        to: Gear::D2,
        off_going: None,
        on_coming: Some(Element::B1),
    };
    let b1 = Element::B1.index();
    let samples: Vec<Sample> = (0..3000)
        .map(|k| {
            let t = (k + 1) as f64 * 1e-3;
            let mut s = sample(t);
            s.gear = Gear::D1;
            s.target_gear = Gear::D1;
            s.wheel_output_rpm = 300.0 + 50.0 * t;
            s.output_rpm = s.wheel_output_rpm;
            let in_shift = (1.0..2.0).contains(&t);
            s.phase = phase_at(t, [1.2, 1.5, 1.7, 1.75]);
            s.shift = in_shift.then_some(info);
            s.owc_locked = !((1.30..1.34).contains(&t) || t >= 1.45);
            s.stroked[b1] = t >= 1.15;
            s.mode[b1] = match t {
                t if t < 1.15 => Mode::Open,
                t if t < 1.70 => Mode::Slipping,
                _ => Mode::Locked,
            };
            let old = s.wheel_output_rpm * r1;
            s.turbine_rpm = match t {
                t if (1.30..1.34).contains(&t) => {
                    old - 10.0 * (std::f64::consts::PI * (t - 1.30) / 0.04).sin()
                }
                t if t < 1.45 => old,
                t if t < 1.70 => s.wheel_output_rpm * (r1 + (R2 - r1) * (t - 1.45) / 0.25),
                _ => s.wheel_output_rpm * R2,
            };
            s
        })
        .collect();
    let i = evaluate_all(&samples);
    assert_near("t_sp_ms", i.t_sp_ms, 250.0, 1.0);
    assert_near("t_delay_ms", i.t_delay_ms, 450.0, 1.0);
    // The torque phase runs to that release too (the clutch holds the old gear until then).
    assert_near("torque_phase_ms", i.torque_phase_ms, 250.0, 1.0);
    // A second reading of the same start, from the speeds alone: the last sample at the old
    // gear's speed before synchronism.
    let left = samples
        .iter()
        .filter(|s| s.t_s < 1.70 && (s.turbine_rpm - s.wheel_output_rpm * r1).abs() < 0.5)
        .map(|s| s.t_s)
        .fold(0.0, f64::max);
    assert_near(
        "t_sp from the speeds alone",
        (1.70 - left) * 1e3,
        i.t_sp_ms,
        1.5,
    );
    assert_near("turbine_og_rpm", i.turbine_og_rpm, -10.0, 0.1);
}

#[test]
fn the_jerk_filter_passes_dc_and_stops_high_frequencies() {
    let n = 4000;
    let dc = zero_phase_lowpass(&vec![2.0; n], 10.0, 1e-3);
    assert!(dc.iter().all(|y| (y - 2.0).abs() < 1e-12));
    let hf: Vec<f64> = (0..n)
        .map(|k| (TAU * 100.0 * k as f64 * 1e-3).sin())
        .collect();
    let y = zero_phase_lowpass(&hf, 10.0, 1e-3);
    let amp = y[1000..3000].iter().fold(0.0f64, |m, v| m.max(v.abs()));
    // Two passes of a second-order filter at a decade above cut-off: about 1e-4.
    assert!(amp < 2e-4, "{amp}");
}

fn base_indicators() -> Indicators {
    Indicators {
        t_delay_ms: 500.0,
        t_sp_ms: 200.0,
        turbine_og_rpm: -10.0,
        turbine_og_trend_rpm: -12.0,
        fill_dip_m_s2: 0.05,
        fill_late_ms: 0.0,
        output_pp_rpm: 5.0,
        output_pp_shift_rpm: 20.0,
        turbine_sp_rpm: 30.0,
        jerk_m_s3: 3.0,
        friction_work_kj: 2.0,
        output_rigid_pp_rpm: 2.0,
        output_windup_pp_rpm: 4.0,
        torque_phase_ms: 200.0,
        shift_time_ms: 900.0,
        timed_out: false,
    }
}

#[test]
fn batch_scores_follow_eq_2_and_the_weights() {
    let base = base_indicators();
    let worse = Indicators {
        turbine_og_rpm: 40.0,
        t_delay_ms: 600.0,
        jerk_m_s3: 6.0,
        ..base
    };
    let s = score_batch(&[base, worse], &PhaseWeights::default());
    let w = PhaseWeights::default();
    assert_eq!(s[0].fill, 0.0);
    assert!((s[1].fill - (w.fill[0] + w.fill[2])).abs() < 1e-12, "{s:?}");
    assert_eq!(s[1].torque, 0.5);
    assert!(
        (s[1].speed - w.speed[1]).abs() < 1e-12,
        "only jerk differs in the speed phase"
    );
}

/// The FP sweep's complaint: a spread of a few 1e-6 rpm made min–max normalisation call the
/// worst point the best. Below an indicator's resolution a spread ranks nothing.
#[test]
fn float_noise_does_not_rank_points() {
    let a = Indicators {
        turbine_og_rpm: 0.000_284,
        output_pp_rpm: 9.0,
        ..base_indicators()
    };
    let b = Indicators {
        turbine_og_rpm: 0.000_281,
        output_pp_rpm: 9.2,
        ..base_indicators()
    };
    let s = score_batch(&[a, b], &PhaseWeights::default());
    // Δω_Turb-OG differs by 3e-6 rpm (resolution 1 rpm), Δω_out by 0.2 (resolution 0.5).
    assert!(s[0].fill.abs() < 1e-5 && s[1].fill.abs() < 1e-5, "{s:?}");
    assert!((s[1].torque - 0.5 * 0.2 / 0.5).abs() < 1e-5, "{s:?}");
}
