//! The fault matrix as a specification: every injected fault in D2D3, D4D5, a kickdown and a
//! coast-down at 15 and 50 % throttle, each with what the controller must detect and how the
//! car must come out of it. The safety figures come from the plant (`fault_matrix`).

use host_sim::fault_matrix::{self as fm, Cell, Manoeuvre};

fn all() -> Vec<Cell> {
    fm::matrix(|_, _, _| true).unwrap()
}

fn find<'a>(cells: &'a [Cell], m: Manoeuvre, throttle: f64, fault: &str) -> &'a Cell {
    cells
        .iter()
        .find(|c| c.manoeuvre == m && c.throttle_pct == throttle && c.fault == fault)
        .unwrap_or_else(|| panic!("no cell {m:?} {throttle} {fault}"))
}

fn codes(c: &Cell) -> Vec<&str> {
    c.detected.iter().map(|(code, _)| code.as_str()).collect()
}

#[test]
fn without_a_fault_nothing_is_detected_and_every_manoeuvre_is_safe() {
    let cells = fm::matrix(|_, _, f| f.is_none()).unwrap();
    assert_eq!(cells.len(), 8);
    for c in &cells {
        assert!(c.detected.is_empty(), "false alarm: {c:?}");
        assert!(c.safe.all(), "{c:?}");
    }
}

#[test]
fn lost_signals_are_detected_with_their_own_code_and_hold_the_gear() {
    let cells = all();
    for m in [Manoeuvre::D2D3, Manoeuvre::D4D5] {
        for t in fm::THROTTLES {
            // A tone wheel's open circuit: found within PlausDebTm (200 ms) of the fault, the
            // shift not made, the old gear held on a substitute speed.
            for (fault, code) in [
                ("turbine_speed loss", "P0715"),
                ("output_speed loss", "P0720"),
            ] {
                let c = find(&cells, m, t, fault);
                assert_eq!(codes(c), [code], "{c:?}");
                assert_eq!(c.detected[0].1, "hold gear");
                assert!(c.detect_ms.unwrap() <= 201.0, "{c:?}");
                assert_eq!(c.end_gear, if m == Manoeuvre::D2D3 { "D2" } else { "D4" });
            }
            // The engine controller's frame lost: its age passes CanTmo (50 ms) before the
            // shift; hold gear.
            for fault in ["engine_speed loss", "engine_torque loss"] {
                let c = find(&cells, m, t, fault);
                assert_eq!(codes(c), ["U0100"], "{c:?}");
                assert!(c.detect_ms.unwrap() <= 60.0, "{c:?}");
            }
            // An open oil-temperature sensor: substituted, the shift goes on.
            let c = find(&cells, m, t, "oil_temp loss");
            assert_eq!(codes(c), ["P0710"]);
            assert_eq!(c.detected[0].1, "substitute signal");
            assert_eq!(c.end_gear, if m == Manoeuvre::D2D3 { "D3" } else { "D5" });
        }
    }
}

#[test]
fn an_on_coming_that_cannot_take_the_torque_sends_the_shift_back() {
    let cells = all();
    for t in fm::THROTTLES {
        // D2D3 with C3 stuck exhausted: no D3; the shift is taken back to D2 (which holds
        // whatever failed) instead of being closed onto a gear that is not there.
        let c = find(&cells, Manoeuvre::D2D3, t, "C3 stuck_exhausted");
        assert!(codes(c).contains(&"P0780"), "{c:?}");
        assert_eq!(c.end_gear, "D2");
        assert!(c.safe.all(), "{c:?}");
        // The kickdown D5→D4 with C1 stuck exhausted: the engine flares; back to D5.
        let c = find(&cells, Manoeuvre::Kickdown, t, "C1 stuck_exhausted");
        assert!(codes(c).contains(&"P0780"), "{c:?}");
        assert_eq!(c.end_gear, "D5");
        assert!(c.safe.no_over_rev, "{c:?}");
    }
}

#[test]
fn an_off_going_that_will_not_release_is_found_and_the_old_gear_taken_back() {
    let cells = all();
    for t in fm::THROTTLES {
        // D2D3 with B1 stuck at 8 bar: the gear set ties up; the controller keeps B1 (D2).
        // At T5 the turbine has not left D2's speed: a tie-up while the car slows (P0700), or
        // a shift that did not complete (P0780) where the car holds its speed; either way the
        // shift goes back to D2, within the tie-up limit.
        let c = find(&cells, Manoeuvre::D2D3, t, "B1 stuck_at 8");
        assert!(
            codes(c).iter().all(|x| ["P0700", "P0780"].contains(x)) && !c.detected.is_empty(),
            "{c:?}"
        );
        assert_eq!(c.end_gear, "D2", "{c:?}");
        assert!(c.safe.all(), "{c:?}");
    }
}

/// The matrix's verdicts as measured: every cell safe but the coast-down with its off-going
/// (C2) stuck at 8 bar, where the driver is braking, the deceleration does not tell a tie-up
/// from the brake, and the car is stopped in a tie-up of 1.3 s (docs/faults.md).
#[test]
fn the_matrix_is_safe_but_for_the_tie_up_under_the_brake() {
    let cells = all();
    let unsafe_cells: Vec<(&str, f64, &str)> = cells
        .iter()
        .filter(|c| !c.safe.all())
        .map(|c| (c.manoeuvre.name(), c.throttle_pct, c.fault.as_str()))
        .collect();
    assert_eq!(
        unsafe_cells,
        [
            ("coast-down D4", 15.0, "C2 stuck_at 8"),
            ("coast-down D4", 50.0, "C2 stuck_at 8")
        ]
    );
    for c in &cells {
        assert!(c.safe.no_over_rev && c.safe.no_dangerous_gear, "{c:?}");
    }
}

#[test]
fn disturbances_within_the_checks_tolerance_raise_no_alarm() {
    let cells = all();
    // Noise and offsets the checks are sized to ride through, and signals no check can see
    // (a stuck engine-torque value is plausible): no code, the shift completes.
    for m in [Manoeuvre::D2D3, Manoeuvre::D4D5] {
        for t in fm::THROTTLES {
            for fault in [
                "output_speed noise 60",
                "engine_torque noise 40",
                "engine_torque stuck",
                "oil_temp noise 10",
            ] {
                let c = find(&cells, m, t, fault);
                assert!(c.detected.is_empty(), "{c:?}");
                assert!(c.safe.all(), "{c:?}");
            }
        }
    }
}

mod props {
    use calibration_map::{Calibration, Element, Upshift};
    use firmware::CalSource;
    use host_sim::faults::FaultSpec;
    use host_sim::mil;
    use host_sim::plant::params::PlantParams;
    use host_sim::scenario::Scenario;
    use proptest::prelude::*;

    fn any_fault() -> impl Strategy<Value = FaultSpec> {
        let target = prop_oneof![
            Just("turbine_speed"),
            Just("output_speed"),
            Just("engine_speed"),
            Just("engine_torque"),
            Just("oil_temp"),
            Just("C1"),
            Just("C2"),
            Just("C3"),
            Just("B1"),
            Just("B2"),
            Just("supply"),
        ];
        (target, 0u8..5, 0.0f64..2.5, 0.05f64..2.0, -500.0f64..500.0).prop_map(
            |(target, k, t_s, len, v)| {
                // Oil temperature's disturbances are bounded to ±100 °C.
                let v = if target == "oil_temp" { v / 5.0 } else { v };
                let (kind, value, burst) = match (target, k) {
                    ("supply", _) => ("low", Some(v.abs() % 16.0), false),
                    ("C1" | "C2" | "C3" | "B1" | "B2", 0) => ("stuck_exhausted", None, false),
                    ("C1" | "C2" | "C3" | "B1" | "B2", 1) => {
                        ("slow", Some(1.0 + v.abs() % 20.0), false)
                    }
                    ("C1" | "C2" | "C3" | "B1" | "B2", _) => {
                        ("stuck_at", Some(v.abs() % 16.0), false)
                    }
                    (_, 0) => ("loss", None, false),
                    (_, 1) => ("stuck", None, false),
                    (_, 2) => ("noise", Some(v.abs()), false),
                    (_, 3) => ("offset", Some(v), false),
                    (_, _) => ("dropout", None, true),
                };
                FaultSpec {
                    target: target.into(),
                    kind: kind.into(),
                    t_s,
                    until_s: Some(t_s + len),
                    value,
                    burst_s: burst.then_some(0.02),
                    every_s: burst.then_some(0.2),
                }
            },
        )
    }

    proptest! {
        #![proptest_config(ProptestConfig { cases: 48, ..ProptestConfig::default() })]

        /// Whatever breaks, and however many things at once, the loop runs to its end and the
        /// controller commands only finite pressures within [0, MaxP], on at most three
        /// elements.
        #[test]
        fn any_faults_leave_the_commands_bounded(
            faults in proptest::collection::vec(any_fault(), 1..4),
            throttle in 10.0f64..60.0,
        ) {
            let cal = Calibration::DEFAULT;
            let mut s = Scenario::forced_upshift(Upshift::D2D3, throttle, &cal);
            s.faults = faults;
            prop_assert!(s.check().is_ok(), "{:?}", s.check());
            let run = mil::run(&s, cal, CalSource::Flash, &PlantParams::default());
            prop_assert!(run.samples.len() as f64 >= s.duration_s / 1e-3 - 1.0);
            for x in &run.samples {
                for e in Element::ALL {
                    let p = x.cmd_bar[e.index()];
                    prop_assert!(p.is_finite() && p >= 0.0 && p <= f64::from(cal.element(e).max_pressure_bar));
                }
                prop_assert!(x.cmd_bar.iter().filter(|p| **p > 0.0).count() <= 3);
            }
        }
    }
}

/// No false alarm where the car only does what a healthy car does: slowing on a grade under
/// drive, starting cold, a shift at either end of the throttle range.
#[test]
fn a_healthy_car_on_a_grade_or_cold_raises_no_fault() {
    use calibration_map::{Calibration, Upshift};
    use firmware::CalSource;
    use host_sim::mil;
    use host_sim::plant::params::PlantParams;
    use host_sim::scenario::Scenario;
    let cal = Calibration::DEFAULT;
    for (u, throttle, grade, oil) in [
        (Upshift::D2D3, 15.0, 0.1, None),
        (Upshift::D2D3, 15.0, 0.2, None),
        (Upshift::D4D5, 20.0, 0.1, None),
        (Upshift::D1D2, 80.0, 0.0, None),
        (Upshift::D2D3, 30.0, -0.1, None),
        (Upshift::D3D4, 30.0, 0.0, Some(20.0)),
    ] {
        let mut s = Scenario::forced_upshift(u, throttle, &cal);
        s.plant.grade = Some(grade);
        s.plant.oil_temp_degc = oil;
        s.check().unwrap();
        let run = mil::run(&s, cal, CalSource::Flash, &PlantParams::default());
        assert!(
            run.faults.is_empty(),
            "{u:?} at {throttle} % on grade {grade}: {:?}",
            run.faults
        );
    }
}
