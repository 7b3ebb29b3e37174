//! Adaptation as a specification: what a unit that differs from the drawing teaches the
//! controller, what teaches nothing, what a broken adaptation region does, and the population
//! figure in CI size (the full 64-sample figures: docs/adaptation.md).

use calibration_map::image::{ADAPT_REGION_SIZE, ERASED};
use calibration_map::{Calibration, Element, Upshift};
use firmware::adaptation::{
    decode_region, encode_region, learn, AdaptReset, AdaptSource, Learned, Observation, Skip,
};
use firmware::CalSource;
use host_sim::faults::FaultSpec;
use host_sim::mil;
use host_sim::plant::params::PlantParams;
use host_sim::scenario::{Event, PlantVariation, Scenario};
use host_sim::search::adapt::{
    drive_population, population, sequence, summarise, Drive, Sequence, Summary, Wear,
};
use host_sim::search::robust::variations;

const U: Upshift = Upshift::D2D3;

fn unit(fill_volume_scale: f64) -> PlantVariation {
    PlantVariation {
        fill_volume_scale: Some(fill_volume_scale),
        ..PlantVariation::default()
    }
}

/// D2D3's learned fill time in oil band `band` at part load (30 %, where these tests drive).
fn fill_time(l: &Learned, band: usize) -> f32 {
    U.pick(&l.cell[1].fill_time_ms)[band]
}

#[test]
fn a_larger_fill_volume_teaches_a_longer_fill_until_the_fill_is_complete() {
    // +15 % volume: the piston still strokes when the torque phase begins (79 ms late on the
    // first shift); it bites into the torque phase, and the controller sees the bite.
    let cal = Calibration::default();
    let s = sequence(U, Drive::at(30.0), &cal, &unit(1.15), 12, Wear::NONE);
    let first = s.cycles[0].indicators.as_ref().unwrap();
    assert!(first.fill_late_ms > 50.0, "{}", first.fill_late_ms);
    let band = s.cycles[0].step.unwrap().band;
    let last = s.cycles.last().unwrap();
    assert!(fill_time(&last.learned, band) > 0.0, "{:?}", last.learned);
    let i = last.indicators.as_ref().unwrap();
    assert!(i.fill_late_ms <= 10.0 && i.all_goals(), "{i:?}");
    // The fill time grew step by step, each within AdptFtStep.
    let steps: Vec<f32> = s
        .cycles
        .iter()
        .map(|c| c.step.unwrap().fill_time_ms)
        .collect();
    assert!(steps.iter().all(|d| d.abs() <= cal.adapt().fill_step_ms));
}

#[test]
fn a_smaller_fill_volume_teaches_a_shorter_fill_until_the_tie_up_is_gone() {
    // −15 %: the fast fill reaches the plates at FP, the car feels the on-coming grip early.
    let cal = Calibration::default();
    let s = sequence(U, Drive::at(30.0), &cal, &unit(0.85), 12, Wear::NONE);
    let first = s.cycles[0].indicators.as_ref().unwrap();
    assert!(
        first.turbine_og_rpm < -30.0 && first.fill_dip_m_s2 > 0.4,
        "{first:?}"
    );
    let band = s.cycles[0].step.unwrap().band;
    let last = s.cycles.last().unwrap();
    assert!(fill_time(&last.learned, band) < -20.0, "{:?}", last.learned);
    let i = last.indicators.as_ref().unwrap();
    assert!(i.turbine_og_rpm.abs() < 30.0 && i.all_goals(), "{i:?}");
}

#[test]
fn in_hot_oil_the_turbine_s_sag_teaches_d5d6_the_shorter_fill_the_output_does_not_show() {
    // At 15 % throttle in oil at 83 °C D5D6's fast fill grips at FP and C3 slips under it: the
    // turbine falls ≈ 300 rpm below the old gear, a Δω_Turb-OG of −300 rpm, while the output's
    // slope falls by less than AdptFastDip says "pressed" once the fill is 60 ms shorter (76
    // rpm/s) — the tie-up stays at −113 rpm. The sag reading (AdptSagTol) takes it to −9.
    // Unit 35 of `variations(64, 1)`.
    let hot = PlantVariation {
        oil_temp_degc: Some(82.6),
        mu_scale: Some(1.079),
        spring_offset_bar: Some(-0.028),
        fill_volume_scale: Some(1.037),
        torque_estimate_error: Some(-0.0001),
        ..PlantVariation::default()
    };
    let at = |values: &str| {
        let cal = calibration_map::values::parse("test", values).unwrap();
        sequence(Upshift::D5D6, Drive::at(15.0), &cal, &hot, 6, Wear::NONE)
    };
    let og = |s: &Sequence, k: usize| s.cycles[k].indicators.as_ref().unwrap().turbine_og_rpm;
    let read = at("");
    assert!(og(&read, 0) < -250.0, "{}", og(&read, 0));
    let last = read.cycles.last().unwrap();
    assert!(
        og(&read, 5).abs() < 30.0 && last.all_goals(),
        "{:?}",
        last.indicators
    );
    let band = read.cycles[0].step.unwrap().band;
    assert!(Upshift::D5D6.pick(&last.learned.cell[0].fill_time_ms)[band] <= -50.0);
    let unread = at("scmwf_rpm_D5D6AdptSagTol = 500\n");
    assert!(og(&unread, 5) < -60.0, "{}", og(&unread, 5));
}

#[test]
fn the_unit_the_calibration_was_made_on_stays_where_it_is() {
    // Nothing to learn but a first settling step: every shift meets every goal and the
    // offsets stay within one step. Each cycle starts its tone wheels at another angle, and the
    // torque phase's 20 ms slopes still carry the pitch pattern: measured, torque-phase dips
    // of 108–169 rpm/s from one shift to the next put C3's kiss point 0.03 bar up after ten
    // shifts (three of its smallest steps), the fill time within 7.5 ms.
    let cal = Calibration::default();
    let s = sequence(
        U,
        Drive::at(30.0),
        &cal,
        &PlantVariation::default(),
        10,
        Wear::NONE,
    );
    for c in &s.cycles {
        assert!(c.all_goals(), "{:?}", c.indicators);
    }
    let l = s.cycles.last().unwrap().learned.cell[1];
    assert!(l
        .fill_time_ms
        .iter()
        .flatten()
        .all(|x| x.abs() <= cal.adapt().fill_step_ms));
    assert!(
        l.kiss_bar
            .iter()
            .all(|x| x.abs() <= cal.adapt().kiss_step_bar),
        "{:?}",
        l.kiss_bar
    );
}

/// Unit `n` of the 64 (seed 1), D2D3 forced at `throttle` for `shifts` drive cycles on the
/// defaults with `values` on top, no wear: the last shift's Δω_Turb-OG and what it had learned.
/// D2D3's let-go wait off (SPOGLetGoTm): in cold oil it mends the tie-up at the speed
/// phase's start that several tests below read a rule against, and with it the unit meets the
/// goal with the rule and without. Those tests hold their rule on its own.
const LET_GO_OFF: &str = "scmwf_ms_D2D3SPOGLetGoTm = [0, 0]\n";

fn last_of(n: usize, throttle: f64, values: &str, shifts: usize) -> (f64, Learned) {
    let cal = calibration_map::values::parse("test", values).unwrap();
    let plant = &variations(64, 1)[n];
    let s = sequence(U, Drive::at(throttle), &cal, plant, shifts, Wear::NONE);
    let c = s.cycles.last().unwrap();
    (c.indicators.as_ref().unwrap().turbine_og_rpm, c.learned)
}

#[test]
fn a_weak_spring_s_ratio_change_begun_in_the_kiss_stage_teaches_b1_s_kiss_point_down() {
    // Unit #29 of seed 4's 64 at D1D2's 15 %: spring 0.18 bar weak, μ +12 %, the torque
    // estimate 9 % low, fill volume +9 %, 40 °C. Its fill is late for the first shifts and the
    // torque phase reads bites, which step B1's kiss point up; with its weak spring the kiss
    // stage then presses 0.55 bar above it, B1 takes the reaction there, and the turbine drifts
    // off first gear 50–100 ms before the speed phase sees it — the lag. Read as a pressing
    // kiss stage (AdptLagPress, 50 ms), B1's kiss point steps down and every goal holds from
    // shift 7. Measured at shift 10: kiss point −0.08 bar, Δω_Turb-OG −26.3 rpm, t_sp 224 ms;
    // with the lag never read (100) +0.07 bar and −34.9 rpm (t_sp 227 ms; with wear 5 % the
    // same unit's t_sp crawled to 271–450 ms).
    let at_ten = |values: &str| {
        let cal = calibration_map::values::parse("test", values).unwrap();
        let plant = &variations(64, 4)[29];
        let s = sequence(Upshift::D1D2, Drive::at(15.0), &cal, plant, 10, Wear::NONE);
        let c = s.cycles.last().unwrap();
        let ind = c.indicators.as_ref().unwrap();
        let kiss = *Element::B1.pick(&c.learned.cell[0].kiss_bar);
        (ind.turbine_og_rpm, ind.t_sp_ms, kiss)
    };
    let (og, t_sp, kiss) = at_ten("");
    let (og_never, t_sp_never, kiss_never) = at_ten("scmwf_ms_AdptLagPress = 100\n");
    assert!(
        og.abs() < 30.0 && t_sp <= 250.0 && kiss < -0.05,
        "default: Δω_Turb-OG {og} rpm, t_sp {t_sp} ms, kiss point {kiss} bar"
    );
    assert!(
        og_never < -30.0 && kiss_never > 0.0,
        "never read: Δω_Turb-OG {og_never} rpm, t_sp {t_sp_never} ms, kiss point {kiss_never} bar"
    );
}

#[test]
fn an_on_coming_stronger_than_believed_learns_its_gain_before_the_hand_over_ties_up() {
    // Unit #40 of the 64 (seed 1): cold oil (29 °C), μ +2 %, the torque estimate 6 % high. C3
    // takes more than the new gear needs at the hand-over's end, B1 slips with ≈ 30 N·m the
    // wrong way and its clamping lasts into the speed phase: Δω_Turb-OG past its goal, with
    // the output's slope in the torque phase as on units that meet it. What the controller
    // does see is its speed-phase trim, 6.4 % against D2D3's reference of 10 %: inside
    // AdptSpTrimTol (4) but not inside AdptSpTrimTolLo (2), toward less pressure per N·m.
    // Measured at shift 10: C3's gain +4.5 %, Δω_Turb-OG −27.5 rpm; with the symmetric
    // tolerance (AdptSpTrimTolLo = 4) +2.0 % and −34.9 rpm. The let-go wait at part load mends
    // the hand-over's cold tie-up either way (−21.9 rpm with the symmetric tolerance): the rule
    // is held with it off, and the default meets the goal too.
    let at_ten = |values: &str| {
        let (og, l) = last_of(40, 30.0, values, 10);
        (og, *Upshift::D2D3.pick(&l.cell[1].gain_pct))
    };
    let (og, gain) = at_ten(LET_GO_OFF);
    let (og_sym, gain_sym) = at_ten(&format!("{LET_GO_OFF}scmwf_pct_AdptSpTrimTolLo = 4\n"));
    assert!(og.abs() < 30.0, "the rule: Δω_Turb-OG {og} rpm");
    assert!(og_sym < -30.0, "symmetric: Δω_Turb-OG {og_sym} rpm");
    let (og_default, _) = at_ten("");
    assert!(
        og_default.abs() < 30.0,
        "default: Δω_Turb-OG {og_default} rpm"
    );
    assert!(
        gain >= gain_sym + 1.0,
        "C3 gain {gain} % against {gain_sym} %"
    );
}

#[test]
fn a_fill_whose_kiss_stage_ended_at_the_plates_is_not_read_late_from_the_torque_phase() {
    // Unit #2 of the 64 (seed 1) at 30 %: cold oil (24 °C), fill volume −9 %, spring +0.18 bar.
    // Its fill is late until shift 8 and its kiss point and fill time grow; at shift 9 the kiss
    // stage ends at the plates (kiss dip 12 rpm/s, above AdptBiteTouch's 9.5) and the torque
    // phase dips 143 rpm/s, past AdptTpDipTol's 130. Read as a bite, that stepped the kiss
    // point and the fill time up once more and shift 10 dragged: Δω_Turb-OG −31.4 rpm. With the
    // kiss dip saying the stroke was done, nothing moves: −27.9 rpm. The let-go wait at part
    // load mends the drag either way (−22.1 rpm with every dip read): the rule is held with it
    // off, and the default meets the goal too.
    let at_ten = |values: &str| {
        let (og, l) = last_of(2, 30.0, values, 10);
        (og, fill_time(&l, 0))
    };
    let (og, ft) = at_ten(LET_GO_OFF);
    let (og_read, ft_read) = at_ten(&format!(
        "{LET_GO_OFF}scmwf_rpmps_D2D3AdptBiteTouch = [2000, 2000, 2000]\n"
    ));
    assert!(og.abs() < 30.0, "the rule: Δω_Turb-OG {og} rpm");
    assert!(og_read < -30.0, "every dip read: Δω_Turb-OG {og_read} rpm");
    let (og_default, _) = at_ten("");
    assert!(
        og_default.abs() < 30.0,
        "default: Δω_Turb-OG {og_default} rpm"
    );
    assert!(ft < ft_read, "fill time {ft} ms against {ft_read} ms");
}

#[test]
fn at_high_load_an_on_time_fill_s_torque_phase_dip_does_not_walk_the_kiss_point_up() {
    // Unit #48 of the 64 (seed 1) at 50 %: cold oil (28 °C), μ −15 %, the torque estimate 9 %
    // high. Its first shift flares (a short fill); once the fill is on time (shift 9), its
    // torque-phase dips read 106–148 rpm/s — the larger output-torque step at high load, not a
    // bite. Against the part-load cell's 130 rpm/s several of them read as a late fill and step
    // C3's kiss point up, and at 50 % the kiss-dip tolerance (60) hardly pulls it back: the
    // on-coming drags against B1 and Δω_Turb-OG, met at shift 1 (−27.5 rpm), ends at −31.2
    // (kiss point +0.10 bar; −40.8 and +0.13 before a speed phase at T5 that still closed on
    // synchronism was finished instead of taken back). With the high-load cell's 150: −27.1 rpm
    // (+0.08 bar; −28.3, +0.09 before). Both
    // without the hand-over's end read (AdptTpEndTol off), which since steps C3's gain up on
    // this unit and hides the kiss point's walk (−27.7 rpm with 130 in both cells), and without
    // a dip read as a late fill for certain (AdptBiteSure off), which since moves the fill time
    // by the whole step on the dips just past 150, and without the let-go wait, with which
    // the unit meets the goal either way (−23.0 / −21.8 rpm): this test holds the dip's
    // tolerance on its own.
    const END_AND_SURE_OFF: &str =
        "scmwf_rpmps_D2D3AdptTpEndTol = [5000, 5000, 5000]\nscmwf_rpmps_D2D3AdptBiteSure = [5000, 5000, 5000]\nscmwf_ms_D2D3SPOGLetGoTm = [0, 0]\n";
    let (og_first, _) = last_of(48, 50.0, "", 1);
    assert!(og_first.abs() < 30.0, "shift 1: Δω_Turb-OG {og_first} rpm");
    let at_twenty = |values: &str| {
        let (og, l) = last_of(48, 50.0, &format!("{END_AND_SURE_OFF}{values}"), 20);
        (og, *Element::C3.pick(&l.cell[2].kiss_bar))
    };
    let (og, kiss) = at_twenty("");
    let (og_one, kiss_one) = at_twenty("scmwf_rpmps_D2D3AdptTpDipTol = [130, 130, 130]\n");
    assert!(
        og.abs() < 30.0,
        "the rule on its own: Δω_Turb-OG {og} rpm, kiss {kiss} bar"
    );
    assert!(
        og_one < -30.0,
        "130 in both cells: Δω_Turb-OG {og_one} rpm, kiss {kiss_one} bar"
    );
    // At least one more step of a tolerance's worth (AdptKpStep's 0.04 bar, half per
    // tolerance).
    assert!(
        kiss_one >= kiss + 0.015,
        "C3 kiss point {kiss} bar against {kiss_one} bar"
    );
}

#[test]
fn at_high_load_a_hand_over_whose_end_pulls_the_output_down_learns_the_gain_toward_less_pressure() {
    // Unit #20 of the 64 (seed 1) at 50 %: 38 °C, μ +7 %. Its fills are on time, and C3 takes
    // more than the input torque as the torque phase ends: the output's slope over the phase's
    // last quarter falls past AdptTpEndTol (148 rpm/s below the level) while the speed phase's
    // trim stays below its reference — the speed phase alone teaches C3's gain too little for
    // the hand-over. Reading the hand-over's end, C3's gain is higher by shift 10 and
    // Δω_Turb-OG meets its goal; without it (5000 in both cells) it does not. Without the
    // let-go wait: with it (the default) the unit meets the goal either way (−23.7 / −25.0 rpm).
    let at_ten = |values: &str| {
        let (og, l) = last_of(20, 50.0, &format!("{LET_GO_OFF}{values}"), 10);
        (og, *Upshift::D2D3.pick(&l.cell[2].gain_pct))
    };
    let (og, gain) = at_ten("");
    let (og_off, gain_off) = at_ten("scmwf_rpmps_D2D3AdptTpEndTol = [5000, 5000, 5000]\n");
    assert!(
        og.abs() < 30.0,
        "the rule on its own: Δω_Turb-OG {og} rpm, C3 gain {gain} %"
    );
    assert!(
        og_off < -30.0,
        "unread: Δω_Turb-OG {og_off} rpm, C3 gain {gain_off} %"
    );
    assert!(
        gain >= gain_off + 2.0,
        "C3 gain {gain} % against {gain_off} %"
    );
}

/// The forced D2D3 upshift of the batch engine, as a scenario one can add events and faults to.
fn d2d3() -> Scenario {
    Scenario::forced_upshift(U, 30.0, &Calibration::default())
}

fn run(s: &Scenario, region: Option<&[u8]>) -> mil::Run {
    s.check().unwrap();
    mil::run_adapted(
        s,
        Calibration::default(),
        CalSource::Flash,
        &PlantParams::default(),
        region,
    )
}

/// A unit that teaches something (fill volume +15 %) — unless the shift is spoiled.
fn teaching(mut s: Scenario) -> Scenario {
    s.plant = unit(1.15);
    s
}

#[test]
fn a_kickdown_or_a_sensor_fault_during_the_shift_teaches_nothing() {
    // The same unit teaches when the shift is clean.
    let clean = run(&teaching(d2d3()), None);
    assert!(clean.adaptation.written, "{:?}", clean.adaptation.steps);

    // A tip-in during the fill: throttle not steady.
    let mut kick = teaching(d2d3());
    kick.events.push(Event {
        t_s: Scenario::SETTLE_S + 0.2,
        throttle_pct: Some(60.0),
        ..Event::default()
    });
    let r = run(&kick, None);
    let (_, _, step) = r.adaptation.steps.first().expect("the shift was judged");
    assert_eq!(step.skipped, Some(Skip::ThrottleMoved));
    assert_eq!(r.adaptation.learned, Learned::ZERO);
    assert!(!r.adaptation.written);

    // Output-speed dropouts during the shift: a signal fault, nothing learned.
    let mut faulty = teaching(d2d3());
    faulty.faults.push(FaultSpec {
        target: "output_speed".into(),
        kind: "loss".into(),
        t_s: Scenario::SETTLE_S + 0.1,
        until_s: Some(Scenario::SETTLE_S + 0.5),
        value: None,
        burst_s: None,
        every_s: None,
    });
    let r = run(&faulty, None);
    assert!(!r.faults.is_empty());
    let (_, obs, step) = r.adaptation.steps.first().expect("the shift was judged");
    assert!(obs.fault);
    assert_eq!(step.skipped, Some(Skip::Fault));
    assert_eq!(
        (step.fill_time_ms, step.kiss_bar, step.gain_pct),
        (0.0, 0.0, 0.0)
    );
    // The controller held the gear and shifted again once the signal healed: that clean shift
    // may teach (and does, on this unit).
    assert!(r.adaptation.steps.len() >= 2, "{:?}", r.adaptation.steps);
}

#[test]
fn a_corrupted_adaptation_region_gives_zero_offsets_the_reason_and_the_flashed_calibration() {
    let cal = Calibration::default();
    let mut l = Learned::ZERO;
    for k in [0, 1] {
        *U.pick_mut(&mut l.cell[k].fill_time_ms) = [40.0; 3];
        l.cell[k].kiss_bar[Element::C3.index()] = 0.2;
    }
    let good = encode_region(&l, 5);
    let mut bad = good;
    bad[30] ^= 0x01;
    assert_eq!(
        decode_region(&bad, cal.adapt()),
        (Learned::ZERO, AdaptSource::Zero(AdaptReset::Crc))
    );
    // In the loop: the shift on the corrupted region is the shift on erased flash, bit for bit,
    // and the reason is reported.
    let s = d2d3();
    let on_bad = run(&s, Some(&bad));
    let on_erased = run(&s, Some(&[ERASED; ADAPT_REGION_SIZE]));
    assert_eq!(on_bad.adaptation.source, AdaptSource::Zero(AdaptReset::Crc));
    assert_eq!(on_bad.samples, on_erased.samples);
    // The sound region is taken and changes the shift.
    let on_good = run(&s, Some(&good));
    assert_eq!(on_good.adaptation.source, AdaptSource::Flash { writes: 5 });
    assert_ne!(on_good.samples, on_erased.samples);
    // The flashed calibration is never written: a controller on either region reports it.
    let mut c = firmware::Controller::new(cal, CalSource::Flash, 1);
    c.load_adaptation(&good);
    assert_eq!(*c.calibration(), cal);
    assert_ne!(*c.effective_calibration(), cal);
}

#[test]
fn the_region_a_drive_cycle_writes_is_where_the_next_one_starts() {
    let s = teaching(d2d3());
    let first = run(&s, None);
    assert!(first.adaptation.written);
    let second = run(&s, Some(&first.adaptation.region));
    assert_eq!(second.adaptation.source, AdaptSource::Flash { writes: 1 });
    assert_eq!(
        U.pick(&second.adaptation.learned.cell[1].shifts),
        &2,
        "both cycles' shifts counted"
    );
}

#[test]
fn over_a_population_adaptation_lifts_the_share_meeting_every_goal_ci_size() {
    // CI size: 16 of the 64 samples, 10 drive cycles, no wear (docs/adaptation.md has the
    // full figures). Measured: Table 5's four goals 6 % (1 sample) at shift 1 → 94 % (15) at
    // shift 10; every goal (the fill complete too) 6 % → 88 % (14); the bounds leave one
    // sample's room on Table 5 and two on every goal.
    let s = ci_population(U, 30.0, "");
    assert!(s.table5[0] <= 0.2, "{:?}", s.table5);
    assert!(s.table5[9] >= 14.0 / 16.0, "{:?}", s.table5);
    assert!(s.all_goals[0] <= 0.2, "{:?}", s.all_goals);
    assert!(s.all_goals[9] >= 12.0 / 16.0, "{:?}", s.all_goals);
    // No sample is worse on a Table 5 goal it met unadapted (the fill's completeness, which
    // no speed shows, may be).
    assert!(
        s.table5_regressions().is_empty(),
        "{:?}",
        s.table5_regressions()
    );
    assert!(s.settled >= 14, "{}", s.settled);
}

#[test]
fn d4d5s_kiss_dip_no_longer_jumps_with_the_fill_time_ci_size() {
    // Read over fixed windows, D4D5's kiss dip jumped for the whole population with a few ms
    // of fill time (3 ↔ 25 rpm/s at 30 %) and hardly with the spring: the tone wheel's pitch
    // errors, every shift beginning at the same tooth. With D2D3's tolerance (15 rpm/s) the
    // first fill-time step made every later shift read "pressing" and the kiss point walked
    // down until the fill was late (every goal 6 → 2 of 16, 11 samples worse), which is why
    // D4D5 has a tolerance of its own (60). Read over whole revolutions, with each shift at
    // its own angle, D2D3's tolerance teaches D4D5 as its own does. Measured (16 samples, 10
    // cycles), both: Table 5's four 7 → 16 of 16, every goal 6 → 16, no sample worse.
    let share = |values: &str| ci_population(Upshift::D4D5, 30.0, values);
    let borrow = "scmwf_rpmps_D4D5AdptKissDipTol = [15, 15, 15]\n";
    let own = share("");
    let borrowed = share(borrow);
    // The values file does reach the tolerance (and the default is not it already).
    let tol = |values: &str| {
        calibration_map::values::parse("test", values)
            .unwrap()
            .adapt_shift(Upshift::D4D5)
            .kiss_dip_tol_rpm_s
    };
    assert_eq!(tol(borrow), [15.0, 15.0, 15.0]);
    assert_eq!(tol(""), [60.0, 60.0, 60.0]);
    for s in [&own, &borrowed] {
        assert!(s.table5[9] >= 15.0 / 16.0, "{:?}", s.table5);
        assert!(s.all_goals[9] >= 14.0 / 16.0, "{:?}", s.all_goals);
        assert!(s.regressions.is_empty(), "{:?}", s.regressions);
    }
}

/// CI size: `u` forced at `throttle` on 16 units (seed 1) × 10 cycles, no wear, on the defaults
/// with `values` on top: the units' sequences and the calibration.
fn ci_sequences(u: Upshift, throttle: f64, values: &str) -> (Vec<Sequence>, Calibration) {
    let pool = rayon::ThreadPoolBuilder::new().build().unwrap();
    let cal = calibration_map::values::parse("test", values).unwrap();
    let plants = variations(16, 1);
    let seqs = population(u, Drive::at(throttle), &cal, &plants, 10, Wear::NONE, &pool);
    (seqs, cal)
}

/// [`ci_sequences`], summarised.
fn ci_population(u: Upshift, throttle: f64, values: &str) -> Summary {
    let (seqs, cal) = ci_sequences(u, throttle, values);
    summarise(u, &seqs, &cal)
}

#[test]
fn at_high_load_d3d4_d4d5_and_d5d6_learn_in_their_own_cell_ci_size() {
    // At 50 % throttle (the high-load cell) the built-in calibration meets Table 5 on about half
    // of the units; each upshift learns there with its high-load thresholds (D3D4's kiss dip reads
    // 15-20 rpm/s on every unit at 50 %: tolerance 60), and low-friction units whose speed phase
    // runs to T5 and is taken back on a flare learn the gain. Measured (16 samples, 10 cycles):
    // D3D4 Table 5 8 → 16 of 16, every goal 5 → 15; D4D5 7 → 15, every goal 4 → 15; none worse.
    // D5D6 learns here too: 11 → 16 of 16, none worse on a Table 5 goal (one on the fill's
    // completeness). With D3D4's learning off at high load its shifts
    // stay where they were (8 of 16).
    let run = |u: Upshift, values: &str| ci_population(u, 50.0, values);
    for (u, table5, every) in [(Upshift::D3D4, 15.0, 14.0), (Upshift::D4D5, 14.0, 14.0)] {
        let s = run(u, "");
        assert!(s.table5[0] <= 8.0 / 16.0, "{u:?} {:?}", s.table5);
        assert!(s.table5[9] >= table5 / 16.0, "{u:?} {:?}", s.table5);
        assert!(s.all_goals[9] >= every / 16.0, "{u:?} {:?}", s.all_goals);
        assert!(s.regressions.is_empty(), "{u:?} {:?}", s.regressions);
    }
    let s = run(Upshift::D5D6, "");
    assert!(
        s.table5[0] <= 12.0 / 16.0 && s.table5[9] >= 15.0 / 16.0,
        "{:?}",
        s.table5
    );
    assert!(s.table5_regressions().is_empty(), "{:?}", s.regressions);
    let (off, cal) = ci_sequences(
        Upshift::D3D4,
        50.0,
        "scmwf_fac_D3D4AdptShiftOn = [1, 1, 0]\n",
    );
    for c in off.iter().flat_map(|s| &s.cycles) {
        assert_eq!(
            c.step.and_then(|s| s.skipped),
            Some(Skip::UpshiftOff),
            "{:?}",
            c.step
        );
    }
    let off = summarise(Upshift::D3D4, &off, &cal);
    assert_eq!(off.table5[9], off.table5[0], "{:?}", off.table5);
}

#[test]
fn d5d6_learns_at_part_load_on_a_speed_phase_planned_with_room_for_its_release_ci_size() {
    // D5D6's t_sp runs from C3's release to B1's lock: at part load 10–110 ms of it lie outside
    // the planned speed phase (C3 lets go before the torque phase ends on units of stiffer
    // springs). Measured (16 samples, 10 cycles), Table 5's four at shift 1 → 10: SPOC1TrgTm 170
    // ms, 15 %: 4 → 16 of 16, 30 %: 10 → 16, none worse; with 200 ms at 15 % the adapted units'
    // speed phases end past 250 ms (64 units: 33 % at shift 10, against none on 170). At 30 %
    // 200 ms holds too since DP8 eases no more than the inertia's part (64 units: 3 % past 250
    // ms; before, 20 %).
    for throttle in [15.0, 30.0] {
        let s = ci_population(Upshift::D5D6, throttle, "");
        assert!(s.table5[0] <= 10.0 / 16.0, "{throttle} {:?}", s.table5);
        assert!(s.table5[9] >= 15.0 / 16.0, "{throttle} {:?}", s.table5);
        assert!(s.table5_regressions().is_empty(), "{:?}", s.regressions);
    }
    let planned_200 = ci_population(Upshift::D5D6, 15.0, "scmwf_ms_D5D6SPOC1TrgTm = 200\n");
    assert!(
        planned_200.table5[9] <= 13.0 / 16.0,
        "{:?}",
        planned_200.table5
    );
}

#[test]
fn at_high_load_d2d3_learns_once_its_torque_phase_follows_the_driveline_ci_size() {
    // At 50 % D2D3's hand-over in TPTm's 200 ms unwinds the half-shaft past Δω_Turb-OG's goal on
    // the nominal unit already (−35 rpm), and what the units learn cannot undo it: measured (16
    // samples, 10 cycles) Table 5's four 2 → 0 of 16, two units worse on Δω_Turb-OG. With the
    // torque phase stretched to the output-torque rate the driveline takes (TPTrqRate 0.85
    // N·m/ms, ≈ 290 ms there): 2 → 11 of 16, none worse (10 with AdptTpDipTol's 130 at high
    // load as at part load, 9 with the gain learned up on the trim's wider tolerance too,
    // AdptSpTrimTolLo = 4); with the late fills and the hand-over's end learned as now (the
    // test below), 2 → 16.
    let run = |values: &str| ci_population(Upshift::D2D3, 50.0, values);
    let on = run("");
    assert!(
        on.table5[9] >= 8.0 / 16.0 && on.table5[9] >= on.table5[0] + 4.0 / 16.0,
        "{:?}",
        on.table5
    );
    assert!(on.regressions.is_empty(), "{:?}", on.regressions);
    let off = run("scmwf_nmpms_D2D3TPTrqRate = 0\n");
    assert!(off.table5[9] <= 1.0 / 16.0, "{:?}", off.table5);
}

#[test]
fn at_high_load_d2d3_s_late_fills_and_weak_springs_are_learned_within_ten_shifts_ci_size() {
    // At 50 % D2D3's fills in cold oil or of large volume stay late for 5–18 shifts when a bite
    // moves the fill time a quarter as fast as the kiss point, and springs 0.12–0.2 bar weaker
    // than drawn press the plates unseen under a kiss-dip tolerance of 60 rpm/s: the on-coming
    // drags against B1 and Δω_Turb-OG stays past −30 rpm. With a bite past AdptBiteSure (at
    // high load the cell's AdptTpDipTol, 150) growing the fill time by the whole step after a
    // fast fill clear of the plates, and the kiss-dip tolerance 35 at high load: measured (16
    // samples, 10 cycles) Table 5's four 2 → 16 of 16, none worse; with AdptBiteSure never and
    // the tolerance 60 (as before) 2 → 13 (64 units: 95 against 92 % at shift 10, seed 1).
    // Both without the let-go wait, which lifts the rules' absence to 15 of 16 too; with it
    // (the default) 16 of 16, none worse.
    let default = ci_population(Upshift::D2D3, 50.0, "");
    assert!(default.table5[9] >= 15.0 / 16.0, "{:?}", default.table5);
    assert!(default.regressions.is_empty(), "{:?}", default.regressions);
    let on = ci_population(Upshift::D2D3, 50.0, LET_GO_OFF);
    let before = ci_population(
        Upshift::D2D3,
        50.0,
        &format!(
            "{LET_GO_OFF}scmwf_rpmps_D2D3AdptBiteSure = [5000, 5000, 5000]\n\
             scmwf_rpmps_D2D3AdptKissDipTol = [15, 15, 60]\n\
             scmwf_rpmps_D2D3AdptBiteTouch = [9.5, 9.5, 60]\n"
        ),
    );
    assert!(on.table5[9] >= 15.0 / 16.0, "{:?}", on.table5);
    assert!(on.regressions.is_empty(), "{:?}", on.regressions);
    assert!(
        on.table5[9] >= before.table5[9] + 2.0 / 16.0,
        "{:?} against {:?}",
        on.table5,
        before.table5
    );
}

#[test]
fn halfway_between_the_load_cells_a_shift_learns_on_interpolated_thresholds_ci_size() {
    // At 40 % (halfway along AdptLoadAxis 30 / 50 %) the shifts run on both cells' offsets,
    // half each, on thresholds halfway too (D3D4's kiss-dip tolerance 37.5 rpm/s): measured (16
    // samples, 10 cycles) Table 5's four D3D4 10 → 16 of 16, D2D3 3 → 13, none worse. On the
    // nearest cell's (part load at 40 %: its tolerance of 15 below what D3D4's kiss dip reads
    // there) D3D4 fell 10 → 8 with 5 units worse and D2D3 had 3 worse.
    for (u, at_least) in [(Upshift::D3D4, 15.0), (Upshift::D2D3, 8.0)] {
        let s = ci_population(u, 40.0, "");
        assert!(s.table5[9] >= at_least / 16.0, "{u:?} {:?}", s.table5);
        assert!(
            s.table5_regressions().is_empty(),
            "{u:?} {:?}",
            s.regressions
        );
    }
}

#[test]
fn every_power_on_upshift_at_15_30_and_50_percent_learns_toward_the_targets_ci_size() {
    // The three targets for every power-on upshift at 15 / 30 / 50 % (`host-sim
    // adapt-table`; docs/adaptation.md has the 64-unit table), in CI size: 16 units × 30 cycles,
    // no wear. Measured, units meeting Table 5's four at shift 10 of 16 (shift 1 in brackets):
    // D1D2 15 (9), 15 (6), 0 (0); D2D3 14 (3), 15 (1), 16 (2); D3D4 16 (10), 16 (10), 16 (8);
    // D4D5 16 (5), 16 (7), 15 (7); D5D6 16 (4), 16 (10), 16 (11); at shift 30 the same or more
    // (D2D3 15 % and 30 %, D4D5 50 %: 16). The bounds leave one unit's room. At shift 30 no unit
    // is worse on a Table 5 goal than the same shift unadapted, and every unit's offsets have
    // settled (over 10 cycles 13–16 of 16 had: the last five shifts are still learning).
    // D1D2 at 50 % is out of reach of any calibration of its own (`host-sim ceiling`: its
    // lock-up past Δω_Turb-SP's 250 rpm within t_sp's 250 ms) and does not learn there.
    let at_10: [(Upshift, [f64; 3]); 5] = [
        (Upshift::D1D2, [15.0, 15.0, 0.0]),
        (Upshift::D2D3, [14.0, 15.0, 16.0]),
        (Upshift::D3D4, [16.0, 16.0, 16.0]),
        (Upshift::D4D5, [16.0, 16.0, 15.0]),
        (Upshift::D5D6, [16.0, 16.0, 16.0]),
    ];
    let pool = rayon::ThreadPoolBuilder::new().build().unwrap();
    let cal = Calibration::default();
    let plants = variations(16, 1);
    for (u, measured) in at_10 {
        for (throttle, units) in [15.0, 30.0, 50.0].into_iter().zip(measured) {
            let seqs = population(u, Drive::at(throttle), &cal, &plants, 30, Wear::NONE, &pool);
            let s = summarise(u, &seqs, &cal);
            let cell = format!("{} at {throttle} %", u.name());
            let bound = (units - 1.0).max(0.0) / 16.0;
            assert!(s.table5[9] >= bound, "{cell}: {:?}", s.table5);
            assert!(
                s.table5[29] >= s.table5[9].min(bound),
                "{cell}: {:?}",
                s.table5
            );
            assert!(s.table5[9] >= s.table5[0], "{cell}: {:?}", s.table5);
            // On no unit is the adapted shift worse on a Table 5 goal than the same shift
            // unadapted (its last cycle run again on an erased region).
            assert!(
                s.table5_regressions_unadapted().is_empty(),
                "{cell}: {:?}",
                s.regressions_unadapted
            );
            assert_eq!(s.settled, 16, "{cell}");
            if u == Upshift::D1D2 {
                // No offset whose step reverses three times over the last ten shifts: the
                // ratio change's slow rule and its near-slow band (at 30 %, 2 of 16 before,
                // the gain taken back and forth between the slow rule and the trim's step).
                assert!(s.alternating.is_empty(), "{cell}: {:?}", s.alternating);
            }
            if units == 0.0 {
                // Out of reach: nothing learned, nothing moved.
                for c in seqs.iter().flat_map(|q| &q.cycles) {
                    assert_eq!(
                        c.step.and_then(|s| s.skipped),
                        Some(Skip::UpshiftOff),
                        "{cell}"
                    );
                }
                assert_eq!(s.table5[29], 0.0, "{cell}");
            }
        }
    }
}

/// Whole drives (NP→D, up through D6 on the schedule), 16 units × 6 drives: per upshift, the
/// units meeting Table 5's four at each drive, and those worse at the last drive on a Table 5
/// goal they met at the first.
fn drives(throttle: f64) -> Vec<(Upshift, Vec<usize>, usize)> {
    let pool = rayon::ThreadPoolBuilder::new().build().unwrap();
    let cal = Calibration::default();
    let per = drive_population(&cal, &variations(16, 1), throttle, 6, Wear::NONE, &pool);
    Upshift::ALL
        .into_iter()
        .zip(&per)
        .map(|(u, seqs)| {
            let s = summarise(u, seqs, &cal);
            let met = s
                .table5
                .iter()
                .map(|x| (x * 16.0).round() as usize)
                .collect();
            let worse = s.table5_regressions().len();
            (u, met, worse)
        })
        .collect()
}

#[test]
fn in_whole_drives_at_part_load_every_learning_upshift_lifts_its_share_ci_size() {
    // The upshifts share their elements (C3: D2D3's and D4D5's on-coming, D3D4's and D5D6's
    // off-going), and each drive's later upshifts run on what its earlier ones taught; each
    // upshift's on-coming on its own gain. Measured (16 units, 6 drives at 30 %), Table 5's
    // four: D2D3 2 → 15, D3D4 10 → 15, D4D5 9 → 14, D5D6 8 → 14; none worse on a Table 5 goal
    // (one gain per element: D2D3 2 → 14, D5D6 9 → 14 with one unit worse; D1D2 not learning:
    // D2D3 1 → 15, D5D6 9 → 15, none worse; on the earlier defaults, D5D6 planning 200 ms
    // and not learning at part load: D2D3 1 → 13, D4D5 7 → 12 with one unit worse on t_sp, D5D6
    // 7 → 11 with one worse on Δω_Turb-OG).
    // D1D2, learning on its part-load set: 6 → 12, one unit worse (#14, on Δω_Turb-OG; 64
    // units, 20 drives: 25 → 86 %, none worse). With one gain per element, B1's, D5D6 took it
    // 4.6–17.4 points above where D1D2 alone takes it and D1D2's speed phase ran past 250 ms:
    // 6 → 11 with 4 worse (64 units: 6 worse). With D1D2 on the high-load set at every load and
    // not learning (calibrations/d1d2-fixed-set.toml) it met Table 5 on no unit.
    let d = drives(30.0);
    for (u, at_least) in [
        (Upshift::D2D3, 13),
        (Upshift::D3D4, 14),
        (Upshift::D4D5, 13),
        (Upshift::D5D6, 14),
    ] {
        let (_, met, worse) = d.iter().find(|x| x.0 == u).unwrap();
        assert!(met[0] + 3 <= met[5] && met[5] >= at_least, "{u:?} {met:?}");
        assert!(*worse <= 1, "{u:?}: {worse} worse");
    }
    let others: usize = d.iter().filter(|x| x.0 != Upshift::D1D2).map(|x| x.2).sum();
    assert!(others <= 1, "{d:?}");
    let (_, met, worse) = d.iter().find(|x| x.0 == Upshift::D1D2).unwrap();
    assert!(met[0] + 3 <= met[5] && met[5] >= 11, "D1D2 {met:?}");
    assert!(*worse <= 1, "D1D2: {worse} worse");
}

#[test]
fn in_whole_drives_at_high_load_the_units_leave_limp_home_and_learn_ci_size() {
    // At 50 % some units flare out of D2→D3 into limp-home (P0780) on their first drive: the
    // drive never reaches D3D4. D2D3's learning in the high-load cell takes them out of it, and
    // D3D4 and D4D5 learn there. Measured (16 units, 6 drives, one gain per element): Table
    // 5's four D3D4 9 → 15, D4D5 7 → 14 (2 and 3 units not reaching them at the first drive,
    // none at the last); D2D3, its torque phase stretched to the driveline's rate (TPTrqRate),
    // 2 → 10 of 16 (9 with AdptTpDipTol's 130 at high load), none worse (with
    // TPTm alone it stayed at 0-1 and two units ended worse on Δω_Turb-OG); D5D6, learning at
    // high load, 12 → 15. Each upshift's on-coming on its own gain: D2D3 2 → 11, none worse;
    // D4D5 7 → 13, no longer on the C3 gain D2D3 teaches in the same drive (with one gain per
    // element 7 → 14; 64 units, 20 drives: 95 / 95 % at drive 10 / 20 then, 91 / 95 % now).
    // One unit's D1D2 lock-up, #3, ends past Δω_Turb-SP's limit (a D1D2 meeting Table 5 on no
    // unit at 50 %).
    let d = drives(50.0);
    for (u, at_least) in [
        (Upshift::D3D4, 14),
        (Upshift::D4D5, 13),
        (Upshift::D5D6, 14),
    ] {
        let (_, met, worse) = d.iter().find(|x| x.0 == u).unwrap();
        assert!(met[0] <= 12 && met[5] >= at_least, "{u:?} {met:?}");
        assert_eq!(*worse, 0, "{u:?}");
    }
    let (_, _, worse) = d.iter().find(|x| x.0 == Upshift::D1D2).unwrap();
    assert!(*worse <= 1, "{d:?}");
    let (_, met, worse) = d.iter().find(|x| x.0 == Upshift::D2D3).unwrap();
    assert!(met[5] >= met[0] + 3, "{met:?}");
    assert_eq!(*worse, 0, "{d:?}");
}

mod props {
    use super::*;
    use proptest::prelude::*;

    fn reading() -> impl Strategy<Value = f32> {
        prop_oneof![
            -1.0e4f32..1.0e4,
            Just(f32::NAN),
            Just(f32::INFINITY),
            Just(f32::NEG_INFINITY),
            Just(f32::MAX),
            Just(-f32::MAX),
        ]
    }

    fn observation() -> impl Strategy<Value = Observation> {
        (
            (reading(), reading(), reading(), reading(), reading()),
            (reading(), reading(), reading(), reading(), reading()),
            (
                0u32..2000,
                any::<bool>(),
                any::<bool>(),
                any::<bool>(),
                0usize..3,
            ),
            // The position on the load axis: its points, between them, beyond them, not a
            // number.
            prop_oneof![
                Just(0.0f32),
                Just(1.0f32),
                Just(2.0f32),
                0.0f32..2.0,
                reading()
            ],
            reading(),
            // The lock-up's approach, whether the phase ran into T5, the lag before it, and the
            // upshift (D1D2's one-way clutch reads the lag, the others ignore it).
            (
                reading(),
                any::<bool>(),
                reading(),
                proptest::sample::select(Upshift::ALL.to_vec()),
            ),
        )
            .prop_map(
                |(
                    (fd, kd, td, fl, thr),
                    (trim, ff, oil, span, sag),
                    (sp, to, ab, fo, band),
                    load,
                    end,
                    (approach, sp_to, lag, upshift),
                )| {
                    Observation {
                        upshift: Some(upshift),
                        band,
                        load,
                        oil_temp_degc: oil,
                        throttle_pct: thr,
                        throttle_span_pct: span,
                        fast_dip_rpm_s: fd,
                        kiss_dip_rpm_s: kd,
                        tp_dip_rpm_s: td,
                        tp_end_dip_rpm_s: end,
                        flare_rpm: fl,
                        fast_sag_rpm: sag,
                        sp_ms: sp,
                        sp_target_ms: 200.0,
                        sp_hold_ms: 250.0,
                        sp_trim_bar: trim,
                        sp_ff_bar: ff,
                        timeout: to,
                        aborted: ab,
                        flared_out: fo,
                        approach_rpm_s: approach,
                        sp_timeout: sp_to,
                        sp_lag_ms: lag,
                        ..Observation::default()
                    }
                },
            )
    }

    proptest! {
        /// Whatever the monitor measured — NaN, infinities, extremes, in any order — every
        /// offset stays finite and within its limit, and the region it is written to is taken
        /// back unchanged.
        #[test]
        fn offsets_stay_within_their_limits(obs in proptest::collection::vec(observation(), 1..60)) {
            let mut cal = Calibration::default();
            cal.adapt[0].throttle_window_pct = [0.0, 100.0];
            // Every upshift learning in every load cell (at any share, and beyond them).
            // And the lock-up's rules acting in every cell.
            for s in cal.adapt_shift.iter_mut() {
                s.enabled = [1.0; 3];
                s.sync_rate_rpm_s = [7000.0; 3];
            }
            let a = *cal.adapt();
            let mut l = Learned::ZERO;
            for o in &obs {
                let before = l;
                let step = learn(&mut l, o, &cal);
                prop_assert!(step.fill_time_ms.abs() <= a.fill_step_ms);
                prop_assert!(step.kiss_bar.abs() <= a.kiss_step_bar);
                prop_assert!(step.gain_pct.abs() <= a.gain_step_pct);
                prop_assert!(l.within(&a), "{l:?}");
                // Every cell, the one the step reports and the other, moves by at most a step.
                for (new, old) in l.cell.iter().zip(&before.cell) {
                    let moved = |x: &[f32], y: &[f32]| {
                        x.iter().zip(y).map(|(p, q)| (p - q).abs()).fold(0.0f32, f32::max)
                    };
                    let fill = moved(
                        new.fill_time_ms.as_flattened(),
                        old.fill_time_ms.as_flattened(),
                    );
                    prop_assert!(fill <= a.fill_step_ms * 1.0001);
                    prop_assert!(moved(&new.kiss_bar, &old.kiss_bar) <= a.kiss_step_bar * 1.0001);
                    prop_assert!(moved(&new.gain_pct, &old.gain_pct) <= a.gain_step_pct * 1.0001);
                }
            }
            let r = encode_region(&l, 1);
            prop_assert_eq!(decode_region(&r, &a), (l, AdaptSource::Flash { writes: 1 }));
            // Applied at any share, between the cells too, every parameter stays in its range.
            for share in [0.0, 0.3, 0.5, 1.0, f32::NAN] {
                let c = l.apply(&cal, 1, share);
                let region = calibration_map::encode_region(&c);
                prop_assert!(calibration_map::validate_region(&region).is_ok());
            }
        }
    }
}

#[test]
fn d1d2_learns_on_its_part_load_set_to_30_percent_and_runs_its_high_load_set_from_35_ci_size() {
    // D1D2's Table 2 set follows the load (UpLoadAxis 30 / 35 %). Its part-load set (a long
    // torque phase, an eased lock-up, its own thresholds and a 10 ms fill-time probe) meets
    // every goal on the nominal unit at 15 and 30 % (Δω_Turb-OG −17.5 / −20.5 rpm) and learns
    // there. Measured (16 samples, 10 cycles), Table 5's four at shift 1 → 10: 15 %: 9 → 15
    // of 16, 30 %: 6 → 15, none worse (64 units: 59 → 100 %, 25 → 95 %). The high-load set at
    // every load fails the nominal unit and does not learn (64 units: 2 / 0 %).
    // calibrations/d1d2-fixed-set.toml: the high-load set at every load, learning off.
    let high_text = include_str!("../../calibrations/d1d2-fixed-set.toml");
    let high_everywhere = calibration_map::values::parse("fixed", high_text).unwrap();
    for throttle in [15.0, 30.0] {
        let (_, i) =
            host_sim::cli::run_shift(Upshift::D1D2, throttle, Calibration::DEFAULT, 1).unwrap();
        assert!(i.all_goals(), "{throttle} %: {i:?}");
        assert!(i.turbine_og_rpm > -25.0, "{throttle} %: {i:?}");
        let s = ci_population(Upshift::D1D2, throttle, "");
        assert!(s.table5[0] <= 10.0 / 16.0, "{throttle} {:?}", s.table5);
        assert!(s.table5[9] >= 14.0 / 16.0, "{throttle} {:?}", s.table5);
        assert!(s.table5_regressions().is_empty(), "{:?}", s.regressions);
        let before = ci_population(Upshift::D1D2, throttle, high_text);
        assert!(
            before.table5[9] <= 1.0 / 16.0,
            "{throttle} {:?}",
            before.table5
        );
    }
    // From the high-load point on, the shift is the high-load set's to the last indicator: its
    // part-load set halfway to 50 % ran 16 of 64 units into T5 at 35 and 40 % (2 and 5 on
    // this set).
    for throttle in [35.0, 50.0] {
        let run = |cal| {
            host_sim::cli::run_shift(Upshift::D1D2, throttle, cal, 1)
                .unwrap()
                .1
        };
        assert_eq!(
            run(Calibration::DEFAULT),
            run(high_everywhere),
            "{throttle} %"
        );
    }
}
