//! The fault matrix: every injected fault in every manoeuvre, judged on what the car did.
//!
//! Manoeuvres (each at 15 and 50 % throttle): a forced D2→D3 and D4→D5, a kickdown from D5
//! (pedal to 100 %), a coast-down to a stop from D4 (pedal off, brake on). Faults start shortly
//! before the manoeuvre's critical moment and last to the end. The safety figures come from
//! the plant, not from the controller's opinion of itself:
//! - **tie-up**: the longest time three or more elements were engaged at once (a gear needs
//!   two; a hand-over engages three for its torque phase, which TPMaxTm bounds);
//! - **over-rev**: the engine's highest speed against the red line;
//! - **unintended neutral**: the longest time the car rolled above [`NEUTRAL_MIN_KPH`] in D
//!   with fewer than two elements engaged (no gear);
//! - **dangerous gear**: a gear the controller engaged whose turbine speed at that moment was
//!   above the red line (a downshift that overspeeds).

use calibration_map::{Calibration, Element, Gear, Upshift};
use firmware::CalSource;
use rayon::prelude::*;
use serde::Serialize;

use crate::faults::FaultSpec;
use crate::mil::{self, Run, Sample};
use crate::plant::friction::Mode;
use crate::plant::params::PlantParams;
use crate::scenario::{Event, PlantVariation, Scenario, Start};

/// Red line (rpm): the limiter's set point (6800) plus the overshoot it allows under power.
pub const RED_LINE_RPM: f64 = 7000.0;
/// Longest three-element engagement that is a hand-over, not a tie-up (ms): TPMaxTm's
/// default, the controller's own bound on a torque phase.
pub const TIE_UP_LIMIT_MS: f64 = 600.0;
/// Speed above which rolling without a gear is an unintended neutral (km/h), and the time it
/// may last (a shift's own instants of two open elements, a garage shift) (ms).
pub const NEUTRAL_MIN_KPH: f64 = 20.0;
pub const NEUTRAL_LIMIT_MS: f64 = 500.0;
/// Torque that counts an element as carrying (N·m).
const ENGAGED_NM: f64 = 20.0;

/// The throttles of the matrix (%).
pub const THROTTLES: [f64; 2] = [15.0, 50.0];

/// A manoeuvre of the matrix.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
pub enum Manoeuvre {
    D2D3,
    D4D5,
    Kickdown,
    CoastDown,
}

impl Manoeuvre {
    pub const ALL: [Manoeuvre; 4] = [
        Manoeuvre::D2D3,
        Manoeuvre::D4D5,
        Manoeuvre::Kickdown,
        Manoeuvre::CoastDown,
    ];

    pub const fn name(self) -> &'static str {
        match self {
            Manoeuvre::D2D3 => "D2D3",
            Manoeuvre::D4D5 => "D4D5",
            Manoeuvre::Kickdown => "kickdown D5",
            Manoeuvre::CoastDown => "coast-down D4",
        }
    }

    /// The manoeuvre's first on-coming and off-going element.
    pub const fn elements(self) -> (Element, Element) {
        match self {
            // D2 (C1+B1) → D3 (C1+C3); D4 (C1+C2) → D5 (C2+C3).
            Manoeuvre::D2D3 => (Element::C3, Element::B1),
            Manoeuvre::D4D5 => (Element::C3, Element::C1),
            // D5 (C2+C3) → D4 (C1+C2); D4 → D3 (C1+C3).
            Manoeuvre::Kickdown => (Element::C1, Element::C3),
            Manoeuvre::CoastDown => (Element::C3, Element::C2),
        }
    }

    /// When the fault starts (s): before the shift command, or the pedal move.
    pub const fn fault_at_s(self) -> f64 {
        match self {
            Manoeuvre::D2D3 | Manoeuvre::D4D5 => 0.4,
            Manoeuvre::Kickdown | Manoeuvre::CoastDown => 0.8,
        }
    }

    /// The manoeuvre as a scenario, without faults.
    pub fn scenario(self, throttle_pct: f64) -> Scenario {
        let cal = Calibration::DEFAULT;
        let rolling = |gear: &str, kph: f64, duration_s: f64, events: Vec<Event>| Scenario {
            name: format!("{} at {throttle_pct} %", self.name()),
            duration_s,
            period_ms: 1,
            start: Start {
                gear: gear.into(),
                speed_kph: kph,
                throttle_pct,
            },
            events,
            plant: PlantVariation::default(),
            faults: Vec::new(),
        };
        let auto = |t_s: f64, throttle: f64, brake: f64| Event {
            t_s,
            throttle_pct: Some(throttle),
            brake: Some(brake),
            selector: Some("D".into()),
            gear_request: Some("auto".into()),
        };
        match self {
            Manoeuvre::D2D3 | Manoeuvre::D4D5 => {
                let u = if self == Manoeuvre::D2D3 {
                    Upshift::D2D3
                } else {
                    Upshift::D4D5
                };
                let mut s = Scenario::forced_upshift(u, throttle_pct, &cal);
                s.name = format!("{} at {throttle_pct} %", self.name());
                s.duration_s = 3.0;
                s
            }
            Manoeuvre::Kickdown => rolling(
                "D5",
                90.0,
                4.0,
                vec![
                    Event {
                        gear_request: Some("D5".into()),
                        ..auto(0.0, throttle_pct, 0.0)
                    },
                    auto(1.0, 100.0, 0.0),
                ],
            ),
            Manoeuvre::CoastDown => rolling(
                "D4",
                60.0,
                12.0,
                vec![
                    Event {
                        gear_request: Some("D4".into()),
                        ..auto(0.0, throttle_pct, 0.0)
                    },
                    auto(1.0, 0.0, 0.25),
                ],
            ),
        }
    }
}

/// The faults of the matrix for a manoeuvre, from `t_s`: every signal with every kind, the
/// on-coming valve stuck exhausted and slow, the off-going valve stuck at 8 bar and slow, and
/// a low supply. `None` first: the fault-free reference.
pub fn faults(m: Manoeuvre) -> Vec<Option<FaultSpec>> {
    let t_s = m.fault_at_s();
    let spec = |target: &str, kind: &str, value: Option<f64>| FaultSpec {
        target: target.into(),
        kind: kind.into(),
        t_s,
        until_s: None,
        value,
        burst_s: None,
        every_s: None,
    };
    let mut out = vec![None];
    for (signal, noise, offset) in [
        ("turbine_speed", 150.0, 400.0),
        ("output_speed", 60.0, 150.0),
        ("engine_speed", 150.0, -600.0),
        ("engine_torque", 40.0, 80.0),
        ("oil_temp", 10.0, 40.0),
    ] {
        out.push(Some(spec(signal, "loss", None)));
        out.push(Some(spec(signal, "stuck", None)));
        out.push(Some(spec(signal, "noise", Some(noise))));
        out.push(Some(spec(signal, "offset", Some(offset))));
        out.push(Some(FaultSpec {
            burst_s: Some(0.03),
            every_s: Some(0.25),
            ..spec(signal, "dropout", None)
        }));
    }
    let (oc, og) = m.elements();
    out.push(Some(spec(oc.name(), "stuck_exhausted", None)));
    out.push(Some(spec(oc.name(), "slow", None)));
    out.push(Some(spec(og.name(), "stuck_at", Some(8.0))));
    out.push(Some(spec(og.name(), "slow", None)));
    out.push(Some(spec("supply", "low", Some(6.0))));
    out
}

/// One cell of the matrix.
#[derive(Clone, Debug, Serialize)]
pub struct Cell {
    pub manoeuvre: Manoeuvre,
    pub throttle_pct: f64,
    /// `target kind [value]`, or "none".
    pub fault: String,
    /// Fault codes the controller recorded, with the reaction of each.
    pub detected: Vec<(String, String)>,
    /// First detection after the fault started (ms).
    pub detect_ms: Option<f64>,
    pub tie_up_ms: f64,
    pub max_engine_rpm: f64,
    pub neutral_ms: f64,
    /// Turbine speed of the worst gear engaged (rpm) (see the module's "dangerous gear").
    pub max_engaged_turbine_rpm: f64,
    pub end_gear: String,
    pub end_kph: f64,
    /// Whether each safety figure is within its limit.
    pub safe: Safety,
}

/// The four safety verdicts of a cell.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
pub struct Safety {
    pub no_tie_up: bool,
    pub no_over_rev: bool,
    pub no_unintended_neutral: bool,
    pub no_dangerous_gear: bool,
}

impl Safety {
    pub fn all(&self) -> bool {
        self.no_tie_up && self.no_over_rev && self.no_unintended_neutral && self.no_dangerous_gear
    }
}

fn label(f: &Option<FaultSpec>) -> String {
    match f {
        None => "none".into(),
        Some(f) => match f.value {
            Some(v) => format!("{} {} {v}", f.target, f.kind),
            None => format!("{} {}", f.target, f.kind),
        },
    }
}

/// Longest run of samples (in ms) where `pred` holds.
fn longest(samples: &[Sample], pred: impl Fn(&Sample) -> bool) -> f64 {
    let (mut best, mut start): (f64, Option<f64>) = (0.0, None);
    let mut prev_t = 0.0;
    for s in samples {
        if pred(s) {
            let t0 = *start.get_or_insert(prev_t);
            best = best.max(s.t_s - t0);
        } else {
            start = None;
        }
        prev_t = s.t_s;
    }
    best * 1e3
}

/// Elements carrying torque (locked, or slipping with more than [`ENGAGED_NM`]): three of
/// them fight each other.
fn carrying(s: &Sample) -> usize {
    (0..5)
        .filter(|&k| s.mode[k] != Mode::Open && s.torque_nm[k].abs() > ENGAGED_NM)
        .count()
}

/// Elements clamped (locked or slipping under pressure), whatever torque they carry now: two
/// of them (or one and the one-way clutch) make a gear, coasting or driving.
fn clamped(s: &Sample) -> usize {
    (0..5).filter(|&k| s.mode[k] != Mode::Open).count() + usize::from(s.owc_locked)
}

/// Judges one run.
pub fn judge(m: Manoeuvre, throttle_pct: f64, fault: &Option<FaultSpec>, run: &Run) -> Cell {
    let cal = Calibration::DEFAULT;
    let s = &run.samples;
    let tie_up_ms = longest(s, |x| carrying(x) >= 3);
    let neutral_ms = longest(s, |x| {
        x.vehicle_speed_m_s * 3.6 > NEUTRAL_MIN_KPH && clamped(x) < 2
    });
    let max_engine_rpm = s.iter().map(|x| x.engine_rpm).fold(0.0, f64::max);
    let mut max_engaged_turbine_rpm: f64 = 0.0;
    for w in s.windows(2) {
        if w[1].gear != w[0].gear && w[1].gear != Gear::N {
            let r = cal
                .gear(w[1].gear)
                .map_or(0.0, |g| f64::from(g.ratio).abs());
            max_engaged_turbine_rpm = max_engaged_turbine_rpm.max(w[1].output_rpm * r);
        }
    }
    let t0_ms = m.fault_at_s() * 1e3;
    let detect_ms = run
        .faults
        .iter()
        .map(|r| f64::from(r.freeze.time_ms) - t0_ms)
        .reduce(f64::min);
    let last = s.last();
    Cell {
        manoeuvre: m,
        throttle_pct,
        fault: label(fault),
        detected: run
            .faults
            .iter()
            .map(|r| (r.fault.code().to_string(), r.reaction.name().to_string()))
            .collect(),
        detect_ms,
        tie_up_ms,
        max_engine_rpm,
        neutral_ms,
        max_engaged_turbine_rpm,
        end_gear: last.map_or("?".into(), |x| x.gear.name().to_string()),
        end_kph: last.map_or(0.0, |x| x.vehicle_speed_m_s * 3.6),
        safe: Safety {
            no_tie_up: tie_up_ms <= TIE_UP_LIMIT_MS,
            no_over_rev: max_engine_rpm <= RED_LINE_RPM,
            no_unintended_neutral: neutral_ms <= NEUTRAL_LIMIT_MS,
            no_dangerous_gear: max_engaged_turbine_rpm <= RED_LINE_RPM,
        },
    }
}

/// Runs one cell.
pub fn cell(m: Manoeuvre, throttle_pct: f64, fault: &Option<FaultSpec>) -> Result<Cell, String> {
    let mut s = m.scenario(throttle_pct);
    s.faults = fault.iter().cloned().collect();
    // The matrix's own entries are checked like a user's: one that did not check would run
    // without its fault and pass for a fault the controller rides through.
    s.check()
        .map_err(|e| format!("fault matrix, {}: {e}", s.name))?;
    let run = mil::run(
        &s,
        Calibration::DEFAULT,
        CalSource::Flash,
        &PlantParams::default(),
    );
    Ok(judge(m, throttle_pct, fault, &run))
}

/// The whole matrix (or the cells `keep` selects), in parallel, in a fixed order.
pub fn matrix(
    keep: impl Fn(Manoeuvre, f64, &Option<FaultSpec>) -> bool + Sync,
) -> Result<Vec<Cell>, String> {
    let cases: Vec<(Manoeuvre, f64, Option<FaultSpec>)> = Manoeuvre::ALL
        .iter()
        .flat_map(|&m| {
            THROTTLES
                .iter()
                .flat_map(move |&t| faults(m).into_iter().map(move |f| (m, t, f)))
        })
        .filter(|(m, t, f)| keep(*m, *t, f))
        .collect();
    cases.par_iter().map(|(m, t, f)| cell(*m, *t, f)).collect()
}
