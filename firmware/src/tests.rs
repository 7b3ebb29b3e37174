//! The controller, specified on scripted inputs (no plant: speeds are given by the test).
#![cfg(test)]
#![allow(clippy::arithmetic_side_effects)] // test arithmetic on small known values
extern crate std;
use std::vec::Vec;

use proptest::prelude::*;

use crate::*;

const D2_RATIO: f32 = 2.996295;
const D3_RATIO: f32 = 1.633803;

fn controller(period_ms: u32) -> Controller {
    Controller::new(Calibration::DEFAULT, CalSource::Flash, period_ms)
}

/// Inputs for a car rolling in D at `output_rpm` with the turbine at `turbine_rpm`.
fn rolling(output_rpm: f32, turbine_rpm: f32, throttle: f32) -> Inputs {
    Inputs {
        engine_speed_rpm: turbine_rpm * 1.05 + 50.0,
        turbine_speed_rpm: turbine_rpm,
        output_speed_rpm: output_rpm,
        throttle_pct: throttle,
        engine_torque_nm: 100.0,
        selector: Selector::D,
        ..Inputs::default()
    }
}

/// A forced D2→D3 at 30 % throttle; `turbine(t_ms, outputs)` scripts the turbine speed.
/// Returns the outputs of every tick.
fn run_d2d3(period_ms: u32, turbine: impl FnMut(u32, &Outputs) -> f32) -> Vec<Outputs> {
    run_d2d3_in(period_ms, Inputs::default().oil_temp_degc, turbine)
}

/// The same in oil at `oil_degc`.
fn run_d2d3_in(
    period_ms: u32,
    oil_degc: f32,
    mut turbine: impl FnMut(u32, &Outputs) -> f32,
) -> Vec<Outputs> {
    let mut c = controller(period_ms);
    c.assume_engaged(Gear::D2);
    let n_out = 700.0;
    let mut out = Vec::new();
    let mut last = c.step(&Inputs {
        gear_request: Some(Gear::D2),
        oil_temp_degc: oil_degc,
        ..rolling(n_out, n_out * D2_RATIO, 30.0)
    });
    let mut t = 0;
    while t < 4000 {
        let n_t = turbine(t, &last);
        last = c.step(&Inputs {
            gear_request: Some(Gear::D3),
            oil_temp_degc: oil_degc,
            ..rolling(n_out, n_t, 30.0)
        });
        out.push(last);
        t += period_ms;
        if last.shift.is_none() && t > 100 {
            break;
        }
    }
    out
}

fn phase_entry_ms(log: &[Outputs], phase: Phase, period_ms: u32) -> Option<u32> {
    log.iter()
        .position(|o| o.phase == phase)
        .map(|i| (i as u32 + 1) * period_ms)
}

#[test]
fn fill_is_fast_fill_then_kiss_point_on_the_on_coming() {
    let log = run_d2d3(1, |_, _| 700.0 * D2_RATIO);
    // D2D3's set is the same at every load.
    let u = Calibration::DEFAULT.upshift[1];
    let c3 = |i: usize| log[i].pressure(Element::C3);
    assert_eq!(log[0].phase, Phase::Fill);
    assert_eq!(log[0].shift.unwrap().kind, ShiftKind::PowerOnUpshift);
    assert_eq!(c3(10), u.fill_fast_pressure_bar[0]);
    assert_eq!(c3(199), u.fill_fast_pressure_bar[0]);
    assert_eq!(c3(210), u.fill_kiss_pressure_bar[0]);
    // Off-going B1 at its holding pressure from the start of the fill: kiss pressure plus
    // margin × B1's share (1.362) of the estimated turbine torque.
    let hold = log[10].pressure(Element::B1);
    assert!(hold > 1.2 && hold < 6.0, "hold {hold}");
    assert_eq!(log[250].pressure(Element::B1), hold);
    // C1 (in both gears) stays at line pressure; C2 and B2 stay exhausted.
    assert!(log
        .iter()
        .all(|o| o.pressure(Element::C2) == 0.0 && o.pressure(Element::B2) == 0.0));
    assert!(log
        .iter()
        .take(600)
        .all(|o| o.pressure(Element::C1) == 16.0));
    // A timed fill: KT ends it.
    assert_eq!(phase_entry_ms(&log, Phase::Torque, 1), Some(501));
}

#[test]
fn torque_phase_ramps_the_off_going_out_and_the_on_coming_in() {
    // In warm oil: no let-go wait after the ramps (SPOGLetGoTm is cold oil's, shift.rs).
    let log = run_d2d3_in(1, 80.0, |_, _| 700.0 * D2_RATIO);
    let tp: Vec<&Outputs> = log.iter().filter(|o| o.phase == Phase::Torque).collect();
    assert!(!tp.is_empty());
    let b1: Vec<f32> = tp.iter().map(|o| o.pressure(Element::B1)).collect();
    let c3: Vec<f32> = tp.iter().map(|o| o.pressure(Element::C3)).collect();
    assert!(
        b1.windows(2).all(|w| w[1] <= w[0]),
        "off-going must only fall"
    );
    assert!(
        c3.windows(2).all(|w| w[1] >= w[0] - 1e-6),
        "on-coming must only rise"
    );
    // Ramp 1 compensates: the off-going's pressure reaches the middle of its span in half of
    // TPTm, as the on-coming has taken half the torque; Ramp 2 (DP5) then brings it to its kiss
    // pressure. The torque phase lasts until both are done: the on-coming's TPTm (200 ms) and
    // the off-going's ramps.
    // D2D3's set is the same at every load.
    let u = Calibration::DEFAULT.upshift[1];
    let kiss = Calibration::DEFAULT.element(Element::B1).kiss_pressure_bar;
    let hold = log[250].pressure(Element::B1);
    let og_ms = 0.5 * u.tp_time_ms[0] + 0.5 * (hold - kiss) / u.tp_og_ramp2_bar_per_ms[0];
    let want = og_ms.max(u.tp_time_ms[0]);
    assert!(
        (tp.len() as f32 - want).abs() <= 3.0,
        "torque phase {} ms, want {want}",
        tp.len()
    );
    let half = b1[(0.5 * u.tp_time_ms[0]) as usize];
    assert!(
        (half - (kiss + 0.5 * (hold - kiss))).abs() < 0.02,
        "midpoint {half} at TPTm/2"
    );
    // The on-coming takes its full torque in TPTm and then holds it.
    assert!(
        (c3[200] - c3[tp.len() - 1]).abs() < 1e-3,
        "{} {}",
        c3[200],
        c3[tp.len() - 1]
    );
    // Ramp 2 is the calibrated slope of the lower half.
    let tail = &b1[b1.len() - 20..];
    let slope = (tail[0] - tail[tail.len() - 1]) / (tail.len() - 1) as f32;
    assert!((slope - 0.0075).abs() < 1e-4, "ramp 2 slope {slope}");
}

#[test]
fn a_speed_phase_that_never_synchronises_ends_at_t5() {
    let log = run_d2d3(1, |_, _| 700.0 * D2_RATIO);
    let sp_start = phase_entry_ms(&log, Phase::Speed, 1).unwrap();
    let er_start = phase_entry_ms(&log, Phase::RapidRamp, 1).unwrap();
    assert_eq!(
        er_start - sp_start,
        251,
        "T5 = 250 ms of speed phase, then the rapid ramp"
    );
    assert!(log.iter().any(|o| o.timeout == Some(Timeout::SpeedPhase)));
    // The turbine never left the old gear's speed and the car does not slow: the on-coming
    // has no capacity. Closing onto D3 would leave the car in neutral; the shift goes back to
    // D2, which holds whatever failed, and stays there.
    let last = log.last().unwrap();
    assert_eq!(last.fallback, Fallback::LimpHome(Fault::ShiftFlare));
    assert_eq!(last.gear, Gear::D2, "back in the old gear");
    let back = log
        .iter()
        .position(|o| o.fallback != Fallback::None)
        .unwrap();
    // `er_start` counts ticks from 1: the index of the tick after T5.
    assert_eq!(back, er_start as usize, "on the tick after T5");
}

/// T5 far from synchronism: the turbine 318 rpm above D3's speed but falling at 10 600 rpm/s
/// (its fall began 190 ms into the speed phase) has an on-coming with capacity — about 35 ms
/// from synchronism as the controller sees it (its speed filter lags), within T5_CLOSING_MS:
/// the rapid ramp finishes the shift into D3, no fault. Falling at 5 600 rpm/s from 150 ms on
/// (about 70 ms away) or at 2 400 rpm/s all along (145 ms away) it is an on-coming without
/// capacity: taken back to D2.
#[test]
fn a_speed_phase_at_t5_still_closing_fast_is_finished_not_taken_back() {
    let (old, new) = (700.0 * D2_RATIO, 700.0 * D3_RATIO);
    let run = |from_ms: u32, over_ms: u32| {
        let mut sp_t0 = None;
        run_d2d3(1, move |t, o| {
            if o.phase >= Phase::Speed {
                let t0 = *sp_t0.get_or_insert(t);
                let x = (t - t0).saturating_sub(from_ms) as f32 / over_ms as f32;
                old + (new - old) * x.min(1.0)
            } else {
                old
            }
        })
    };
    let late_and_fast = run(190, 90);
    assert!(late_and_fast
        .iter()
        .any(|o| o.timeout == Some(Timeout::SpeedPhase)));
    assert!(late_and_fast.iter().all(|o| o.fallback == Fallback::None));
    assert_eq!(late_and_fast.last().unwrap().gear, Gear::D3);
    for (from_ms, over_ms) in [(150, 170), (0, 395)] {
        let slow = run(from_ms, over_ms);
        assert!(slow.iter().any(|o| o.timeout == Some(Timeout::SpeedPhase)));
        let last = slow.last().unwrap();
        assert_eq!(
            last.fallback,
            Fallback::LimpHome(Fault::ShiftFlare),
            "{over_ms} ms from {from_ms}"
        );
        assert_eq!(last.gear, Gear::D2, "back in the old gear");
    }
}

#[test]
fn a_synchronised_speed_phase_goes_through_shift_end() {
    // The turbine follows the speed phase down to the new gear's speed in 150 ms.
    let mut sp_t0 = None;
    let log = run_d2d3(1, |t, o| {
        let (old, new) = (700.0 * D2_RATIO, 700.0 * D3_RATIO);
        if o.phase >= Phase::Speed {
            let t0 = *sp_t0.get_or_insert(t);
            let x = ((t - t0) as f32 / 150.0).min(1.0);
            old + (new - old) * x
        } else {
            old
        }
    });
    assert!(log.iter().any(|o| o.phase == Phase::ShiftEnd));
    assert!(log.iter().all(|o| o.timeout.is_none()));
    assert_eq!(log.last().unwrap().gear, Gear::D3);
    assert_eq!(log.last().unwrap().pressure(Element::C3), 16.0);
}

#[test]
fn a_10_ms_task_gives_the_same_phase_timing() {
    let a = run_d2d3(1, |_, _| 700.0 * D2_RATIO);
    let b = run_d2d3(10, |_, _| 700.0 * D2_RATIO);
    let entries = |log: &[Outputs], period: u32| -> Vec<i32> {
        [Phase::Fill, Phase::Torque, Phase::Speed, Phase::RapidRamp]
            .iter()
            .map(|p| phase_entry_ms(log, *p, period).unwrap() as i32)
            .collect()
    };
    let (ea, eb) = (entries(&a, 1), entries(&b, 10));
    // Each phase ends on the first tick past its condition, so its length can move by up to a
    // period either way: the phases last the same to within two periods.
    for k in 0..3 {
        let (da, db) = (ea[k + 1] - ea[k], eb[k + 1] - eb[k]);
        assert!(
            (da - db).abs() <= 20,
            "phase {k}: {da} ms at 1 ms vs {db} ms at 10 ms ({ea:?} / {eb:?})"
        );
    }
}

#[test]
fn garage_shift_fills_then_applies_c1() {
    let mut c = controller(1);
    let idle = Inputs {
        engine_speed_rpm: 850.0,
        engine_torque_nm: 30.0,
        ..Inputs::default()
    };
    assert_eq!(c.step(&idle).gear, Gear::N);
    let mut log = Vec::new();
    for _ in 0..3000 {
        log.push(c.step(&Inputs {
            selector: Selector::D,
            ..idle
        }));
    }
    assert_eq!(log[0].shift.unwrap().kind, ShiftKind::Garage);
    assert_eq!(log[50].pressure(Element::C1), 2.4);
    assert!(log.iter().all(|o| o.pressure(Element::C2)
        + o.pressure(Element::C3)
        + o.pressure(Element::B1)
        + o.pressure(Element::B2)
        == 0.0));
    let done = log.iter().position(|o| o.shift.is_none()).unwrap();
    assert!(done < 2500, "garage shift took {done} ms");
    assert_eq!(log[done].gear, Gear::D1);
}

#[test]
fn reverse_is_refused_while_rolling_forward() {
    let mut c = controller(1);
    c.assume_engaged(Gear::D3);
    let o = c.step(&Inputs {
        selector: Selector::R,
        ..rolling(800.0, 800.0 * D3_RATIO, 0.0)
    });
    assert_eq!(o.gear, Gear::N);
    assert_eq!(o.pressure_bar, [0.0; 5]);
}

#[test]
fn a_lost_speed_signal_holds_the_gear_and_says_so() {
    let mut c = controller(1);
    c.assume_engaged(Gear::D2);
    let mut i = rolling(900.0, 900.0 * D2_RATIO, 30.0);
    let o = c.step(&i);
    assert_eq!(o.fallback, Fallback::None);
    i.output_speed_rpm = f32::NAN;
    for _ in 0..2000 {
        let o = c.step(&i);
        assert_eq!(o.fallback, Fallback::HoldGear(Fault::OutputSpeed));
        assert_eq!(o.gear, Gear::D2);
        assert!(
            o.shift.is_none(),
            "no shifts while a speed signal is implausible"
        );
    }
    i.output_speed_rpm = 900.0;
    let healed = (1..=1000)
        .find(|_| c.step(&i).fallback == Fallback::None)
        .expect("recovers when the signal returns");
    // The fault heals after HEAL_MS of plausible signal, at 1 ms per tick.
    assert_eq!(healed, crate::diagnosis::HEAL_MS as usize);
    let r = c.fault_memory().records()[0];
    assert_eq!(
        (r.fault, r.active, r.occurrences),
        (Fault::OutputSpeed, false, 1)
    );
    assert!(
        r.freeze.output_rpm.is_nan(),
        "the freeze frame holds the raw reading"
    );
}

#[test]
fn a_slipping_gear_latches_limp_home_in_a_gear_that_avoids_a_suspect() {
    // D5 (C2 + C3) slips and no shift applied either: both are suspect. Only D2 (C1 + B1)
    // avoids both, and at 1500 rpm output its turbine (4494 rpm) is above LimpMaxSpd (4000);
    // rather than roll in neutral, the first gear that avoids one of them and fits is taken:
    // D3 (C1 + C3, 2451 rpm).
    let mut c = controller(1);
    c.assume_engaged(Gear::D5);
    let mut i = rolling(1500.0, 1500.0 * 0.842157 + 600.0, 30.0);
    i.gear_request = Some(Gear::D5);
    let mut when = None;
    for t in 0..260 {
        let o = c.step(&i);
        if o.fallback == Fallback::LimpHome(Fault::RatioMismatch) && when.is_none() {
            when = Some(t);
            assert_eq!(o.gear, Gear::D3);
            assert_eq!(o.pressure(Element::C1), 16.0);
            assert_eq!(o.pressure(Element::C3), 16.0);
            assert_eq!(o.pressure(Element::C2), 0.0);
        }
    }
    let when = when.expect("limp home");
    assert!(
        (199..=201).contains(&when),
        "after the 200 ms debounce, at {when}"
    );
    let r = c.fault_memory().records()[0];
    assert_eq!(
        (r.fault, r.freeze.gear, r.active),
        (Fault::RatioMismatch, Gear::D5, true)
    );
    // D3 holds: the turbine follows D3's ratio, and it stays.
    let d3 = rolling(1500.0, 1500.0 * D3_RATIO, 30.0);
    for _ in 0..2000 {
        let o = c.step(&d3);
        assert_eq!(
            (o.gear, o.fallback),
            (Gear::D3, Fallback::LimpHome(Fault::RatioMismatch))
        );
    }
}

#[test]
fn a_refused_image_runs_the_defaults() {
    let c = Controller::from_region(&[0u8; 16], 1);
    assert!(matches!(c.calibration_source(), CalSource::Defaults(_)));
    assert_eq!(c.calibration(), &Calibration::DEFAULT);
    let c = Controller::from_region(&crate::calibration::DEFAULT_REGION, 10);
    assert_eq!(c.calibration_source(), CalSource::Flash);
    assert_eq!(c.period_ms(), 10);
}

// --- Invariants over random input sequences -------------------------------------------------

fn any_speed() -> impl Strategy<Value = f32> {
    prop_oneof![
        8 => 0.0f32..7000.0,
        1 => Just(f32::NAN),
        1 => Just(-500.0f32),
        1 => Just(1.0e9f32),
        1 => Just(f32::INFINITY),
    ]
}

fn any_inputs() -> impl Strategy<Value = Inputs> {
    (
        any_speed(),
        any_speed(),
        any_speed(),
        prop_oneof![8 => 0.0f32..100.0, 1 => Just(f32::NAN), 1 => Just(-40.0f32), 1 => Just(400.0f32)],
        prop_oneof![8 => -50.0f32..350.0, 1 => Just(f32::NAN), 1 => Just(1.0e7f32)],
        prop_oneof![1 => Just(Selector::P), 1 => Just(Selector::R), 1 => Just(Selector::N), 6 => Just(Selector::D)],
        prop_oneof![6 => Just(None), 1 => (1i8..=6).prop_map(Gear::forward)],
        any::<bool>(),
        prop_oneof![8 => 0u8..20, 1 => any::<u8>()],
        prop_oneof![8 => 20.0f32..110.0, 1 => Just(f32::NAN), 1 => Just(-50.0f32), 1 => Just(300.0f32)],
    )
        .prop_map(|(e, t, o, thr, trq, sel, req, brake, age, oil)| Inputs {
            engine_speed_rpm: e,
            turbine_speed_rpm: t,
            output_speed_rpm: o,
            throttle_pct: thr,
            brake,
            selector: sel,
            engine_torque_nm: trq,
            oil_temp_degc: oil,
            engine_frame_age_ms: age,
            gear_request: req,
        })
}

/// Each input is held for a random number of ticks, so shifts get time to run.
fn any_sequence() -> impl Strategy<Value = Vec<(Inputs, u16)>> {
    proptest::collection::vec((any_inputs(), 1u16..400), 1..40)
}

/// Cases of the sequence properties: 96 in every test run; the long run sets
/// `PROPTEST_CASES=100000` (README, "Long runs").
fn cases(default: u32) -> u32 {
    std::env::var("PROPTEST_CASES")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(default)
}

proptest! {
    #![proptest_config(ProptestConfig { cases: cases(96), ..ProptestConfig::default() })]

    #[test]
    fn outputs_are_always_safe(
        seq in any_sequence(),
        period in prop_oneof![Just(1u32), Just(10u32)],
        engine_led in any::<bool>(),
    ) {
        let mut cal = Calibration::DEFAULT;
        if engine_led {
            let [s] = &mut cal.shift_ctl;
            s.sp_engine_lead_pct = 100.0;
        }
        let mut c = Controller::new(cal, CalSource::Flash, period);
        let shift_max = cal.other().shift_max_ms.max(cal.other().garage_max_ms) as u32;
        let mut shift_ms = 0u32;
        for (inputs, ticks) in seq {
            for _ in 0..ticks {
                let o = c.step(&inputs);
                for e in Element::ALL {
                    let p = o.pressure(e);
                    prop_assert!(p.is_finite() && p >= 0.0 && p <= cal.element(e).max_pressure_bar, "{e:?} {p}");
                }
                prop_assert!(o.torque_reduction_nm.is_finite() && o.torque_reduction_nm >= 0.0);
                // Only the elements the situation needs carry pressure.
                let allowed = |e: Element| match (o.fallback, o.shift) {
                    (Fallback::LimpHome(_), _) => o.gear.engages(e),
                    (_, Some(s)) => s.from.engages(e) || s.to.engages(e),
                    (_, None) => o.gear.engages(e),
                };
                for e in Element::ALL {
                    prop_assert!(o.pressure(e) == 0.0 || allowed(e), "{e:?} pressurised in {o:?}");
                }
                let pressurised = Element::ALL.iter().filter(|e| o.pressure(**e) > 0.0).count();
                prop_assert!(pressurised <= 3, "{o:?}");
                // Every shift ends within its bound.
                shift_ms = if o.shift.is_some() { shift_ms + period } else { 0 };
                prop_assert!(shift_ms <= shift_max + period, "shift running {shift_ms} ms");
                // A fault shows in the outputs.
                let bad = |x: f32| !x.is_finite() || x.abs() > 8000.0;
                if bad(inputs.turbine_speed_rpm) || bad(inputs.output_speed_rpm) || bad(inputs.engine_speed_rpm) {
                    prop_assert!(o.fallback != Fallback::None, "implausible speed without fallback");
                }
            }
        }
    }
}

#[test]
fn a_reset_clears_the_learned_offsets_and_the_next_write_carries_the_zeros() {
    use crate::adaptation::{encode_region, AdaptReset, AdaptSource, Learned};
    use calibration_map::image::ADAPT_REGION_SIZE;
    let mut l = Learned::ZERO;
    l.cell[0].kiss_bar[2] = 0.1;
    let mut c = controller(1);
    assert_eq!(
        c.load_adaptation(&encode_region(&l, 7)),
        AdaptSource::Flash { writes: 7 }
    );
    assert_ne!(c.effective_calibration(), c.calibration());
    let mut out = [0u8; ADAPT_REGION_SIZE];
    // Nothing learned yet: nothing to write.
    assert!(!c.write_adaptation(&mut out));
    c.reset_adaptation();
    assert_eq!(*c.learned(), Learned::ZERO);
    assert_eq!(
        c.adaptation_source(),
        AdaptSource::Zero(AdaptReset::Requested)
    );
    assert_eq!(c.effective_calibration(), c.calibration());
    assert!(c.write_adaptation(&mut out));
    assert_eq!(out, encode_region(&Learned::ZERO, 8));
    assert!(!c.write_adaptation(&mut out), "written once per change");
}

#[test]
fn between_shifts_the_shifts_run_on_the_load_cells_of_the_throttle() {
    use crate::adaptation::{encode_region, AdaptSource, Learned};
    let mut l = Learned::ZERO;
    l.cell[0].kiss_bar[2] = 0.05;
    l.cell[2].kiss_bar[2] = 0.1;
    let mut c = controller(1);
    assert_eq!(
        c.load_adaptation(&encode_region(&l, 1)),
        AdaptSource::Flash { writes: 1 }
    );
    // Rolling in second at light throttle, clear of the shift lines: the light-load cell.
    c.assume_engaged(Gear::D2);
    let d2 = 2.996295;
    let part = l.apply(c.calibration(), 0, 0.0);
    let high = l.apply(c.calibration(), 0, 2.0);
    assert_ne!(part, high);
    c.step(&rolling(400.0, 400.0 * d2, 10.0));
    assert_eq!(*c.effective_calibration(), part, "the light-load cell");
    // At 50 %: the high-load cell's kiss point; at 40 % halfway between it and the part-load
    // cell's (AdptLoadAxis 15 / 30 / 50 %; nothing learned there); back at 10 %, the light-load
    // one.
    c.step(&rolling(400.0, 400.0 * d2, 50.0));
    assert_eq!(*c.effective_calibration(), high, "the high-load cell");
    c.step(&rolling(400.0, 400.0 * d2, 40.0));
    let kiss = c.effective_calibration().element[2].kiss_pressure_bar;
    let base = c.calibration().element[2].kiss_pressure_bar;
    assert!((kiss - base - 0.05).abs() < 1e-6, "{kiss} bar");
    c.step(&rolling(400.0, 400.0 * d2, 10.0));
    assert_eq!(
        *c.effective_calibration(),
        part,
        "the light-load cell again"
    );
}
