//! Open-loop behaviour of the plant under scripted pressures (no controller).
use calibration_map::{Element, Gear};

use super::params::PlantParams;
use super::{Plant, PlantInputs};

const LINE_BAR: f64 = 16.0;

fn gear_pressures(g: Gear) -> [f64; 5] {
    let mut p = [0.0; 5];
    for e in g.elements() {
        p[e.index()] = LINE_BAR;
    }
    p
}

/// An open-loop clutch-to-clutch upshift script, the kind a bench engineer would start from.
#[derive(Clone, Copy, Debug)]
struct Script {
    fill_bar: f64,
    fill_ms: f64,
    kiss_bar: f64,
    kiss_ms: f64,
    /// Off-going holding torque over the torque it carries at the shift start, and the
    /// hand-over ramp time.
    og_margin: f64,
    handover_ms: f64,
    /// On-coming pressure above its spring reached at the end of the hand-over.
    oc_end_above_bar: f64,
}

const SCRIPT: Script = Script {
    fill_bar: 2.4,
    fill_ms: 200.0,
    kiss_bar: 1.4,
    kiss_ms: 150.0,
    og_margin: 1.2,
    handover_ms: 250.0,
    oc_end_above_bar: 2.5,
};

/// Pressures `t_ms` after the start of an upshift from `from` to `to` begun at turbine torque
/// `turbine_nm`; None when finished.
fn script_pressures(
    s: &Script,
    from: Gear,
    to: Gear,
    t_ms: f64,
    p: &PlantParams,
    turbine_nm: f64,
) -> Option<[f64; 5]> {
    let og = Element::ALL
        .into_iter()
        .find(|e| from.engages(*e) && !to.engages(*e));
    let oc = Element::ALL
        .into_iter()
        .find(|e| to.engages(*e) && !from.engages(*e))?;
    let mut out = [0.0; 5];
    for e in from.elements() {
        if to.engages(*e) {
            out[e.index()] = LINE_BAR;
        }
    }
    let fill_end = s.fill_ms + s.kiss_ms;
    let ho_end = fill_end + s.handover_ms;
    let spring = |e: Element| p.elements[e.index()].spring_bar;
    let x = ((t_ms - fill_end) / s.handover_ms).clamp(0.0, 1.0);
    out[oc.index()] = if t_ms < s.fill_ms {
        s.fill_bar
    } else if t_ms < fill_end {
        s.kiss_bar
    } else if t_ms < ho_end {
        s.kiss_bar + (spring(oc) + s.oc_end_above_bar - s.kiss_bar) * x
    } else {
        let y = ((t_ms - ho_end) / 400.0).clamp(0.0, 1.0);
        spring(oc) + s.oc_end_above_bar + (LINE_BAR - spring(oc) - s.oc_end_above_bar) * y
    };
    if let Some(og) = og {
        let gs = super::gearset::GearSet::new(p.driveline.teeth);
        let share = gs.torque_factors(from)[og.index()] * turbine_nm.max(0.0);
        let k = og.index();
        let hold_above =
            s.og_margin * share / (p.friction.mu_kinetic_inf * p.elements[k].geometry_nm_per_bar());
        // The off-going drops to its holding pressure as the fill starts: an on-coming that
        // gains capacity early then shows as off-going slip, not as a hidden tie-up.
        out[og.index()] = if t_ms < fill_end {
            spring(og) + hold_above
        } else {
            ((spring(og) + hold_above) * (1.0 - x)).max(0.0)
        };
    }
    (t_ms < ho_end + 400.0).then_some(out)
}

#[derive(Clone, Debug, Default)]
struct Trace {
    t: Vec<f64>,
    engine: Vec<f64>,
    turbine: Vec<f64>,
    output: Vec<f64>,
    /// Wheel speed × final drive: the car's speed at the output shaft.
    car: Vec<f64>,
    speed: Vec<f64>,
    out_torque: Vec<f64>,
}

impl Trace {
    fn push(&mut self, p: &Plant) {
        self.t.push(p.time_s());
        self.engine.push(p.engine_rpm());
        self.turbine.push(p.turbine_rpm());
        self.output.push(p.output_rpm());
        self.car
            .push(p.wheel_rpm() * p.params().driveline.final_drive);
        self.speed.push(p.vehicle_speed_m_s());
        self.out_torque.push(p.output_torque_nm());
    }
}

/// A D2→D3 at 30 % throttle with the script `s`, from 25 km/h settled in D2; returns the trace
/// of the shift (from the shift command) and the plant.
fn scripted_d2d3(s: &Script) -> (Trace, Plant) {
    let params = PlantParams::default();
    let mut p = Plant::rolling(params.clone(), Gear::D2, 7.0, 30.0, LINE_BAR);
    let settle = PlantInputs {
        throttle_pct: 30.0,
        pressure_bar: gear_pressures(Gear::D2),
        ..Default::default()
    };
    for _ in 0..1000 {
        p.step(&settle);
    }
    let mut tr = Trace::default();
    let mut t_ms = 0.0;
    let tt = p.turbine_torque_nm();
    while let Some(pr) = script_pressures(s, Gear::D2, Gear::D3, t_ms, &params, tt) {
        p.step(&PlantInputs {
            throttle_pct: 30.0,
            pressure_bar: pr,
            ..Default::default()
        });
        tr.push(&p);
        t_ms += 1.0;
    }
    (tr, p)
}

/// Turbine-speed deviation from the speed the car gives in the old gear: its minimum over the
/// fill (tie-up) and its maximum over fill and hand-over (flare), and the minimum output torque
/// during the fill.
fn d2d3_signature(s: &Script, tr: &Trace) -> (f64, f64, f64) {
    let r2 = 2.996295;
    let fill_end = (s.fill_ms + s.kiss_ms) as usize;
    let ho_end = fill_end + s.handover_ms as usize;
    let dev = |i: usize| tr.turbine[i] - tr.car[i] * r2;
    let tie = (0..fill_end).map(dev).fold(0.0, f64::min);
    let flare = (0..ho_end).map(dev).fold(0.0, f64::max);
    let sag = (0..fill_end)
        .map(|i| tr.out_torque[i])
        .fold(f64::INFINITY, f64::min);
    (tie, flare, sag)
}

/// NP→D at 25 % throttle with scripted engagements up through D6 (paper Fig. 4). Returns the
/// trace and, per upshift, (start index, end index, new gear).
fn scripted_launch() -> (Trace, Vec<(usize, usize, Gear)>) {
    let params = PlantParams::default();
    let mut p = Plant::new(params.clone());
    let cal = calibration_map::Calibration::DEFAULT;
    let sched = cal.schedule();
    let up_lines: Vec<f64> = calibration_map::Upshift::ALL
        .iter()
        .map(|u| f64::from(sched.up_line(*u)[2]))
        .collect();
    let mut tr = Trace::default();
    let mut gear = Gear::N;
    let mut shifts = Vec::new();
    let mut shift: Option<(Gear, Gear, f64, usize, f64)> = None;
    let mut garage_t: f64 = 0.0;
    for k in 0..150_000 {
        let t = k as f64 * 1e-3;
        let throttle = if t >= 1.0 { 25.0 } else { 0.0 };
        let mut pr = gear_pressures(gear);
        if gear == Gear::N && t >= 0.5 {
            // Garage shift: fill C1, then ramp it in.
            garage_t += 1.0;
            pr = [0.0; 5];
            pr[0] = if garage_t < 200.0 {
                2.4
            } else if garage_t < 300.0 {
                1.5
            } else {
                (1.5 + (garage_t - 300.0) * 0.02).min(LINE_BAR)
            };
            if pr[0] >= LINE_BAR {
                gear = Gear::D1;
            }
        }
        if let Some((from, to, t0, i0, tt)) = shift {
            match script_pressures(&SCRIPT, from, to, t * 1e3 - t0, &params, tt) {
                Some(s) => pr = s,
                None => {
                    gear = to;
                    shift = None;
                    shifts.push((i0, tr.t.len(), to));
                    pr = gear_pressures(gear);
                }
            }
        } else if let Some(next) = gear.up() {
            let n = gear.number() as usize - 1;
            if gear.number() >= 1 && p.output_rpm() > up_lines[n] {
                shift = Some((gear, next, t * 1e3, tr.t.len(), p.turbine_torque_nm()));
            }
        }
        p.step(&PlantInputs {
            throttle_pct: throttle,
            pressure_bar: pr,
            ..Default::default()
        });
        tr.push(&p);
        if gear == Gear::D6 && t > 2.0 + shifts.last().map_or(0.0, |s| tr.t[s.1]) {
            break;
        }
    }
    (tr, shifts)
}

fn energy_error(p: &Plant, stored_at_start: f64) -> (f64, f64) {
    let e = p.energy();
    let sinks = (p.stored_energy_j() - stored_at_start)
        + e.friction_j.iter().sum::<f64>()
        + e.owc_j
        + e.converter_loss_j
        + e.spin_loss_j
        + e.road_load_j
        + e.brake_j
        + e.halfshaft_damping_j;
    (e.engine_j, sinks)
}

#[test]
fn each_gear_held_runs_at_its_kinematic_ratio() {
    for g in Gear::RATIO_GEARS {
        let v = if g == Gear::R { -3.0 } else { 10.0 };
        let mut p = Plant::rolling(PlantParams::default(), g, v, 20.0, LINE_BAR);
        let inp = PlantInputs {
            throttle_pct: 20.0,
            pressure_bar: gear_pressures(g),
            ..Default::default()
        };
        for _ in 0..2000 {
            p.step(&inp);
        }
        let kin = p.gear_set().ratio(g).unwrap();
        let sim = p.turbine_rpm() / p.output_rpm();
        assert!(
            (sim / kin - 1.0).abs() < 1e-9,
            "{g:?}: simulated {sim} kinematic {kin}"
        );
        for e in g.elements() {
            assert_eq!(
                p.element(*e).mode,
                super::friction::Mode::Locked,
                "{g:?} {e:?}"
            );
        }
        assert_eq!(p.owc_locked(), g == Gear::D1, "{g:?}: one-way clutch");
    }
}

#[test]
fn np_to_d_at_25_percent_throttle_behaves_like_the_papers_fig_4() {
    let (tr, shifts) = scripted_launch();
    assert!(
        (840.0..=870.0).contains(&tr.engine[400]),
        "idle {}",
        tr.engine[400]
    );
    let drive = &tr.engine[1500..];
    let (lo, hi) = drive
        .iter()
        .fold((f64::INFINITY, 0.0f64), |(a, b), &x| (a.min(x), b.max(x)));
    assert!(lo >= 1000.0 && hi <= 2500.0, "engine {lo:.0}..{hi:.0} rpm");
    let gears: Vec<Gear> = shifts.iter().map(|s| s.2).collect();
    assert_eq!(gears, [Gear::D2, Gear::D3, Gear::D4, Gear::D5, Gear::D6]);
    let gs = super::gearset::GearSet::new(PlantParams::default().driveline.teeth);
    for &(a, b, g) in &shifts {
        // Vehicle speed nearly continuous: no step in any millisecond (10 m/s² would be a
        // crash, not a shift), no loss over the shift.
        let dv = (a..b)
            .map(|i| (tr.speed[i + 1] - tr.speed[i]).abs())
            .fold(0.0, f64::max);
        assert!(dv < 1e-2, "{g:?}: speed step {dv} m/s in 1 ms");
        assert!(
            tr.speed[b] > tr.speed[a] - 0.05,
            "{g:?}: speed {} -> {}",
            tr.speed[a],
            tr.speed[b]
        );
        // Engine falls toward the new gear's speed; turbine synchronised with it.
        assert!(
            tr.engine[b] < tr.engine[a],
            "{g:?}: engine {} -> {}",
            tr.engine[a],
            tr.engine[b]
        );
        let sync = tr.turbine[b] - tr.output[b] * gs.ratio(g).unwrap();
        assert!(
            sync.abs() < 1.0,
            "{g:?}: turbine off the new gear by {sync} rpm"
        );
    }
}

#[test]
fn overfill_ties_up_and_underfill_flares_on_their_own() {
    let overfill = Script {
        fill_bar: 3.0,
        fill_ms: 260.0,
        ..SCRIPT
    };
    let underfill = Script {
        fill_bar: 1.9,
        fill_ms: 120.0,
        kiss_bar: 1.2,
        ..SCRIPT
    };
    let (tr, _) = scripted_d2d3(&SCRIPT);
    let (tie, flare, sag) = d2d3_signature(&SCRIPT, &tr);
    let start = tr.out_torque[0];
    assert!(
        tie > -30.0 && flare < 30.0 && sag > 0.6 * start,
        "nominal: {tie} {flare} {sag}"
    );
    let (tr, _) = scripted_d2d3(&overfill);
    let (tie, _, sag) = d2d3_signature(&overfill, &tr);
    assert!(
        tie < -100.0,
        "overfill: turbine {tie:.0} rpm against the old gear"
    );
    assert!(
        sag < 0.3 * start,
        "overfill: output torque sags to {sag:.0} from {start:.0} N·m"
    );
    let (tr, _) = scripted_d2d3(&underfill);
    let (_, flare, _) = d2d3_signature(&underfill, &tr);
    assert!(flare > 60.0, "underfill: turbine flares {flare:.0} rpm");
}

#[test]
fn energy_balances_within_one_percent() {
    // Over a shift (slipping clutches, lock-up impacts, shuffle) and over a whole launch.
    let params = PlantParams::default();
    let mut p = Plant::rolling(params.clone(), Gear::D2, 7.0, 30.0, LINE_BAR);
    let stored = p.stored_energy_j();
    let mut t_ms = 0.0;
    let tt = p.turbine_torque_nm();
    while let Some(pr) = script_pressures(&SCRIPT, Gear::D2, Gear::D3, t_ms, &params, tt) {
        p.step(&PlantInputs {
            throttle_pct: 30.0,
            pressure_bar: pr,
            ..Default::default()
        });
        t_ms += 1.0;
    }
    let (engine, sinks) = energy_error(&p, stored);
    assert!(
        p.energy().friction_j.iter().sum::<f64>() > 1000.0,
        "a shift dissipates in its clutches"
    );
    eprintln!("energy over a shift: engine {engine:.1} J, sinks {sinks:.1} J");
    assert!(
        ((engine - sinks) / engine).abs() < 0.01,
        "shift: engine {engine:.1} J vs {sinks:.1} J"
    );

    let mut p = Plant::new(params);
    let stored = p.stored_energy_j();
    for k in 0..5000 {
        let c1 = if k < 200 {
            2.4
        } else {
            (1.5 + (k as f64 - 200.0) * 0.01).min(LINE_BAR)
        };
        let pr = [c1, 0.0, 0.0, 0.0, 0.0];
        p.step(&PlantInputs {
            throttle_pct: if k > 1000 { 40.0 } else { 0.0 },
            pressure_bar: pr,
            ..Default::default()
        });
    }
    let (engine, sinks) = energy_error(&p, stored);
    eprintln!("energy over a launch: engine {engine:.1} J, sinks {sinks:.1} J");
    assert!(
        ((engine - sinks) / engine).abs() < 0.01,
        "launch: engine {engine:.1} J vs {sinks:.1} J"
    );
}

#[test]
fn stick_slip_breaks_away_above_capacity_and_relocks_below_without_chatter() {
    use super::friction::Mode;
    let mut p = Plant::rolling(PlantParams::default(), Gear::D3, 8.0, 40.0, LINE_BAR);
    let mut pr = gear_pressures(Gear::D3);
    let inp = |pr: [f64; 5]| PlantInputs {
        throttle_pct: 40.0,
        pressure_bar: pr,
        ..Default::default()
    };
    for _ in 0..500 {
        p.step(&inp(pr));
    }
    // C3 carries ≈ 0.74 × turbine torque; at 1.5 bar its capacity is a fraction of that.
    pr[Element::C3.index()] = 1.5;
    let mut switches = 0;
    let mut last = p.element(Element::C3).mode;
    let mut slipped = false;
    for _ in 0..1000 {
        p.step(&inp(pr));
        let m = p.element(Element::C3).mode;
        slipped |= m == Mode::Slipping;
        switches += usize::from(m != last);
        last = m;
    }
    assert!(
        slipped && last == Mode::Slipping,
        "C3 must slip below its load"
    );
    assert!(p.element(Element::C3).slip_rpm.abs() > 50.0);
    // Back to line pressure: the slip closes and the element locks for good.
    pr[Element::C3.index()] = LINE_BAR;
    for _ in 0..1500 {
        p.step(&inp(pr));
        let m = p.element(Element::C3).mode;
        switches += usize::from(m != last);
        last = m;
    }
    assert_eq!(last, Mode::Locked);
    assert!(switches <= 4, "{switches} mode switches in 2.5 s: chatter");
    // Near the boundary, a capacity just above the demand holds without switching.
    let held = p.element(Element::C3).torque_nm;
    let c = PlantParams::default();
    let geo = c.elements[Element::C3.index()].geometry_nm_per_bar() * c.friction.mu_static;
    pr[Element::C3.index()] = c.elements[Element::C3.index()].spring_bar + 1.05 * held / geo;
    let mut switches = 0;
    for _ in 0..1000 {
        p.step(&inp(pr));
        let m = p.element(Element::C3).mode;
        switches += usize::from(m != last);
        last = m;
    }
    assert!(switches <= 2, "{switches} switches at the boundary");
}

#[test]
fn the_one_way_clutch_holds_in_drive_and_overruns_in_coast() {
    let mut p = Plant::rolling(PlantParams::default(), Gear::D1, 3.0, 30.0, LINE_BAR);
    let pr = gear_pressures(Gear::D1);
    for _ in 0..500 {
        p.step(&PlantInputs {
            throttle_pct: 30.0,
            pressure_bar: pr,
            ..Default::default()
        });
    }
    assert!(p.owc_locked() && p.owc_torque_nm() > 10.0);
    for _ in 0..1500 {
        p.step(&PlantInputs {
            throttle_pct: 0.0,
            pressure_bar: pr,
            ..Default::default()
        });
    }
    assert!(!p.owc_locked(), "coasting: the carrier overruns");
    assert!(p.carrier_rpm() > 1.0);
}

#[test]
fn simulations_are_bit_identical() {
    let a = scripted_d2d3(&SCRIPT).1.speeds_rad_s();
    let b = scripted_d2d3(&SCRIPT).1.speeds_rad_s();
    assert_eq!(a.map(f64::to_bits), b.map(f64::to_bits));
}

#[test]
fn the_shuffle_mode_of_the_whole_car_sits_at_a_few_hertz() {
    // Engine and gearbox reflected to the wheels against the car, through the half-shaft spring
    // (the lock-up view of the field notes); with the converter open the engine drops out and
    // the mode moves up, which the second range checks.
    let p = PlantParams::default();
    let plant = Plant::new(p.clone());
    let gs = plant.gear_set();
    let wheel_side =
        p.vehicle.mass_kg * p.vehicle.wheel_radius_m.powi(2) + p.vehicle.wheel_inertia_kgm2;
    let k = p.driveline.halfshaft_stiffness_nm_per_rad;
    let m = super::gearset::mass_matrix(gs, &p.driveline, p.engine.inertia_kgm2, wheel_side);
    for (g, whole, open) in [
        (Gear::D1, 2.0..=4.0, 3.0..=7.0),
        (Gear::D2, 3.0..=6.0, 6.0..=10.0),
        (Gear::D3, 5.0..=8.0, 9.0..=15.0),
    ] {
        let (t, c) = gs.speeds_in_gear(g, 1.0).unwrap();
        let freq = |engine: f64| {
            let n = nalgebra::SVector::<f64, 5>::from([engine * t, t, c, 1.0, 0.0]);
            let j_wheel = (n.transpose() * m * n)[0] * p.driveline.final_drive.powi(2);
            (k * (1.0 / j_wheel + 1.0 / wheel_side)).sqrt() / (2.0 * std::f64::consts::PI)
        };
        let (fw, fo) = (freq(1.0), freq(0.0));
        assert!(whole.contains(&fw), "{g:?}: whole car {fw:.1} Hz");
        assert!(open.contains(&fo), "{g:?}: converter open {fo:.1} Hz");
    }
}

/// The controller does not know its plant: the calibration's nominal figures describe the
/// drawing, and the unit we simulate is off the drawing by `THIS_UNIT`, each deviation within
/// its part-to-part tolerance.
#[test]
fn the_nominal_plant_is_one_unit_off_the_calibrations_drawing() {
    use super::params::THIS_UNIT;
    let cal = calibration_map::Calibration::DEFAULT;
    let (design, unit) = (PlantParams::design(), PlantParams::default());
    for e in Element::ALL {
        let k = e.index();
        let (d, u) = (design.elements[k], unit.elements[k]);
        let c = cal.element(e);
        // The drawing: torque gain = a mid-slip μ_k of 0.12 × geometry, kiss = return spring.
        let gain = 0.12 * d.geometry_nm_per_bar();
        assert!(
            (f64::from(c.torque_gain_nm_per_bar) / gain - 1.0).abs() < 2e-3,
            "{e:?}: TrqGain {} vs drawing {gain}",
            c.torque_gain_nm_per_bar
        );
        assert!(
            (f64::from(c.kiss_pressure_bar) - d.spring_bar).abs() < 1e-6,
            "{e:?}"
        );
        // The unit: off by the stated amounts, within tolerance.
        assert!((u.mu_factor - THIS_UNIT.mu_factor[k]).abs() < 1e-12);
        assert!((u.spring_bar - d.spring_bar - THIS_UNIT.spring_offset_bar[k]).abs() < 1e-12);
        assert!(
            (u.fill_volume_m3() / d.fill_volume_m3() - THIS_UNIT.fill_volume_factor[k]).abs()
                < 1e-12
        );
        assert!((u.valve_gain - THIS_UNIT.valve_gain[k]).abs() < 1e-12);
        assert!((u.valve_offset_bar - THIS_UNIT.valve_offset_bar[k]).abs() < 1e-12);
        assert!((u.mu_factor - 1.0).abs() <= 0.08, "{e:?}: μ ±8 %");
        assert!(u.spring_bar != d.spring_bar && (u.spring_bar - d.spring_bar).abs() <= 0.065);
        assert!((u.fill_volume_m3() / d.fill_volume_m3() - 1.0).abs() <= 0.10);
        assert!((u.valve_gain - 1.0).abs() <= 0.03 && u.valve_offset_bar.abs() <= 0.05);
    }
    // The converter: the calibration's K curve is the drawing's datasheet, the unit's is 3 %
    // looser; the engine controller reports more torque than there is.
    let conv = cal.converter();
    for (sr, k) in conv.sr_axis.iter().zip(conv.k_factor) {
        let drawn = super::engine::lookup(
            &design.converter.speed_ratio,
            &design.converter.k_factor,
            f64::from(*sr),
        );
        let built = super::engine::lookup(
            &unit.converter.speed_ratio,
            &unit.converter.k_factor,
            f64::from(*sr),
        );
        assert!(
            (f64::from(k) - drawn).abs() < 0.5,
            "K at {sr}: {k} vs {drawn}"
        );
        assert!((built / drawn - THIS_UNIT.converter_k_factor).abs() < 1e-9);
    }
    assert!(unit.sensors.torque_estimate_gain_error > 0.0);
    assert!(unit.sensors.torque_estimate_offset_nm > 0.0);
}
