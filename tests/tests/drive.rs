//! The shifts besides power-on upshifts, in the loop with the plant: each kind completes
//! through the same phase machine without a phase limit firing, onto the right gear.
use calibration_map::{Calibration, Gear};
use firmware::{CalSource, ShiftKind};
use host_sim::evaluate::shifts;
use host_sim::mil::{self, Run};
use host_sim::plant::params::PlantParams;
use host_sim::scenario::{Event, PlantVariation, Scenario, Start};

fn scenario(start: &str, kph: f64, throttle: f64, events: Vec<Event>, duration_s: f64) -> Scenario {
    Scenario {
        name: "t".into(),
        duration_s,
        period_ms: 10,
        start: Start {
            gear: start.into(),
            speed_kph: kph,
            throttle_pct: throttle,
        },
        events,
        plant: PlantVariation::default(),
        faults: Vec::new(),
    }
}

fn run(s: &Scenario) -> Run {
    s.check().unwrap();
    mil::run(
        s,
        Calibration::DEFAULT,
        CalSource::Flash,
        &PlantParams::default(),
    )
}

fn ev(t_s: f64) -> Event {
    Event {
        t_s,
        ..Event::default()
    }
}

fn kinds(r: &Run) -> Vec<(ShiftKind, Gear, Gear, bool)> {
    shifts(&r.samples)
        .iter()
        .map(|s| {
            let timed_out = r.samples[s.start..=s.end]
                .iter()
                .any(|x| x.timeout.is_some());
            (s.info.kind, s.info.from, s.info.to, timed_out)
        })
        .collect()
}

#[test]
fn a_kickdown_is_a_power_on_downshift_that_the_off_going_slips_through() {
    let s = scenario(
        "D4",
        45.0,
        20.0,
        vec![
            Event {
                throttle_pct: Some(20.0),
                selector: Some("D".into()),
                ..ev(0.0)
            },
            Event {
                throttle_pct: Some(80.0),
                ..ev(1.0)
            },
        ],
        3.0,
    );
    let r = run(&s);
    let k = kinds(&r);
    assert_eq!(
        k.first().map(|x| (x.0, x.1, x.2)),
        Some((ShiftKind::PowerOnDownshift, Gear::D4, Gear::D3)),
        "{k:?}"
    );
    assert!(!k[0].3, "a phase limit fired: {k:?}");
    let end = r.samples.last().unwrap();
    let ratio = end.turbine_rpm / end.output_rpm;
    assert!(
        (ratio - 1.633803).abs() < 0.01,
        "ratio after the kickdown {ratio}"
    );
}

#[test]
fn lifting_off_gives_power_off_upshifts_and_braking_coast_downshifts() {
    let s = scenario(
        "D3",
        40.0,
        0.0,
        vec![
            Event {
                throttle_pct: Some(0.0),
                selector: Some("D".into()),
                ..ev(0.0)
            },
            Event {
                brake: Some(0.5),
                ..ev(4.0)
            },
        ],
        14.0,
    );
    let r = run(&s);
    let k = kinds(&r);
    assert!(
        k.iter()
            .any(|x| x.0 == ShiftKind::PowerOffUpshift && x.1 == Gear::D3 && x.2 == Gear::D4),
        "{k:?}"
    );
    assert!(k.iter().any(|x| x.0 == ShiftKind::CoastDownshift), "{k:?}");
    assert!(k.iter().all(|x| !x.3), "a phase limit fired: {k:?}");
    assert!(r.samples.last().unwrap().vehicle_speed_m_s < 1.0);
}

#[test]
fn reverse_engages_from_neutral_and_the_car_backs_up() {
    let s = scenario(
        "N",
        0.0,
        0.0,
        vec![
            Event {
                selector: Some("N".into()),
                brake: Some(0.6),
                throttle_pct: Some(0.0),
                ..ev(0.0)
            },
            Event {
                selector: Some("R".into()),
                ..ev(0.5)
            },
            Event {
                brake: Some(0.0),
                throttle_pct: Some(20.0),
                ..ev(2.5)
            },
        ],
        6.0,
    );
    let r = run(&s);
    let k = kinds(&r);
    assert_eq!(
        k.first().map(|x| (x.0, x.1, x.2, x.3)),
        Some((ShiftKind::Garage, Gear::N, Gear::R, false)),
        "{k:?}"
    );
    let end = r.samples.last().unwrap();
    assert_eq!(end.gear, Gear::R);
    assert!(
        end.vehicle_speed_m_s < -1.0,
        "backing up at {} m/s",
        end.vehicle_speed_m_s
    );
    // B2 and C3 hold; the ratio is the kinematic one (speeds are magnitudes to the TCU).
    assert!((end.turbine_rpm / end.output_rpm + 3.381592).abs() < 0.01);
}
