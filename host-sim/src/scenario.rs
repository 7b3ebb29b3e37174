//! Scenarios as data: where the car starts, what the driver does and when, and any plant
//! variation. Read from TOML (`host-sim run FILE.toml`) or built in (the forced single shift,
//! the NP→D launch of the paper's Fig. 4, the D2-D3-D4-D5 sequence of its vehicle test).
//!
//! ```toml
//! name = "D2D3 power-on at 30 % throttle"
//! duration_s = 3.5
//! period_ms = 1                 # controller task period (1 or 10 ms, …)
//! [start]
//! gear = "D2"                   # "N": standing, engine idling
//! speed_kph = 21.8
//! throttle_pct = 30             # balances engine and converter at the start
//! [[events]]                    # driver commands, each held until the next
//! t_s = 0.0
//! throttle_pct = 30
//! selector = "D"
//! gear_request = "D2"           # manual/tester request; "auto" follows the schedule
//! [[events]]
//! t_s = 1.0
//! gear_request = "D3"
//! [plant]                       # optional variation of the nominal plant
//! mu_scale = 1.0
//! ```

use calibration_map::{Gear, Upshift};
use firmware::Selector;
use serde::{Deserialize, Serialize};

use crate::faults::{Fault, FaultSpec};
use crate::limits::{MAX_DURATION_S, MAX_EVENTS};
use crate::plant::params::PlantParams;

/// Highest turbine speed a rolling start may ask for (rpm): above it the engine would start
/// beyond its limiter.
const START_TURBINE_MAX_RPM: f64 = 6500.0;
/// Longest scenario name (characters): it titles plots and reports.
const NAME_MAX_CHARS: usize = 200;

/// How the run starts.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Start {
    /// "N" (standing still, engine idling) or a gear the car is rolling in.
    pub gear: String,
    #[serde(default)]
    pub speed_kph: f64,
    #[serde(default)]
    pub throttle_pct: f64,
}

/// A driver command from `t_s` on; absent fields keep their previous value.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Event {
    pub t_s: f64,
    pub throttle_pct: Option<f64>,
    pub brake: Option<f64>,
    /// "P", "R", "N" or "D".
    pub selector: Option<String>,
    /// A forward gear ("D3") or "auto".
    pub gear_request: Option<String>,
}

/// Variations of the nominal plant (robustness studies, temperature).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PlantVariation {
    /// Scale on every friction coefficient.
    pub mu_scale: Option<f64>,
    /// Offset on every return-spring pressure (bar).
    pub spring_offset_bar: Option<f64>,
    /// Scale on every fill volume.
    pub fill_volume_scale: Option<f64>,
    /// Oil temperature (°C).
    pub oil_temp_degc: Option<f64>,
    /// Relative error of the engine torque estimate the TCU receives, on top of the nominal
    /// unit's own.
    pub torque_estimate_error: Option<f64>,
    /// Road grade (rise over run).
    pub grade: Option<f64>,
    /// Where the tone wheels stand at the start, as a fraction of a revolution (0–1): the
    /// pitch pattern a speed reading carries at a given moment follows from it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub tone_wheel_turns: Option<f64>,
}

/// A whole scenario.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scenario {
    pub name: String,
    pub duration_s: f64,
    #[serde(default = "default_period")]
    pub period_ms: u32,
    pub start: Start,
    pub events: Vec<Event>,
    #[serde(default)]
    pub plant: PlantVariation,
    /// Faults injected between plant and controller ([`crate::faults`]).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub faults: Vec<FaultSpec>,
}

fn default_period() -> u32 {
    1
}

/// Driver state resolved at one instant.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DriverState {
    pub throttle_pct: f64,
    pub brake: f64,
    pub selector: Selector,
    pub gear_request: Option<Gear>,
}

/// Parses a selector name.
pub fn parse_selector(s: &str) -> Option<Selector> {
    match s {
        "P" => Some(Selector::P),
        "R" => Some(Selector::R),
        "N" => Some(Selector::N),
        "D" => Some(Selector::D),
        _ => None,
    }
}

fn parse_request(s: &str) -> Result<Option<Gear>, String> {
    if s == "auto" {
        return Ok(None);
    }
    match Gear::parse(s) {
        Some(g) if g.number() >= 1 => Ok(Some(g)),
        _ => Err(format!("\"{s}\": expected D1..D6 or \"auto\"")),
    }
}

/// The line of a field (`events[2].throttle_pct`) in a scenario's text: its key's line, or
/// the line of the nearest table that holds it.
pub fn line_of_field(text: &str, field: &str) -> Option<usize> {
    let doc: toml_edit::ImDocument<String> = text.to_string().parse().ok()?;
    let line = |offset: usize| {
        text.get(..offset)
            .map(|s| s.bytes().filter(|&b| b == b'\n').count() + 1)
    };
    let mut table: &dyn toml_edit::TableLike = doc.as_table();
    let mut at: Option<usize> = None;
    for seg in field.split('.') {
        let (key, index) = match seg.split_once('[') {
            Some((k, rest)) => (k, rest.trim_end_matches(']').parse::<usize>().ok()),
            None => (seg, None),
        };
        let Some((k, item)) = table.get_key_value(key) else {
            break;
        };
        at = k.span().map(|s| s.start).or(at);
        match (index, item) {
            (Some(i), toml_edit::Item::ArrayOfTables(a)) => match a.get(i) {
                Some(t) => {
                    at = t.span().map(|s| s.start).or(at);
                    table = t;
                }
                None => break,
            },
            (None, toml_edit::Item::Table(t)) => table = t,
            (None, toml_edit::Item::Value(toml_edit::Value::InlineTable(t))) => table = t,
            _ => break,
        }
    }
    at.and_then(line)
}

impl Scenario {
    /// Reads and checks a scenario file's text; an error names file, line and field.
    pub fn from_toml(file: &str, text: &str) -> Result<Scenario, String> {
        let s: Scenario = toml::from_str(text).map_err(|e| format!("{file}: {e}"))?;
        s.check_fields()
            .map_err(|(field, msg)| match line_of_field(text, &field) {
                Some(line) => format!("{file}:{line}: {field} {msg}"),
                None => format!("{file}: {field} {msg}"),
            })?;
        Ok(s)
    }

    /// Every field within its meaning; the message names what is wrong.
    pub fn check(&self) -> Result<(), String> {
        self.check_fields().map_err(|(f, m)| format!("{f} {m}"))
    }

    /// The injected faults, checked.
    pub fn checked_faults(&self) -> Result<Vec<Fault>, String> {
        self.faults
            .iter()
            .enumerate()
            .map(|(i, f)| {
                f.check(self.duration_s)
                    .map_err(|(field, m)| format!("faults[{i}].{field} {m}"))
            })
            .collect()
    }

    /// Every field within its meaning: `Err((field, what is wrong))`, the field as a path
    /// (`events[2].throttle_pct`).
    pub fn check_fields(&self) -> Result<(), (String, String)> {
        type Check = Result<(), (String, String)>;
        let bad = |field: &str, msg: String| -> Check { Err((field.to_string(), msg)) };
        let within = |field: &str, v: f64, lo: f64, hi: f64, unit: &str| -> Check {
            if !v.is_finite() {
                return bad(field, format!("= {v} is not a finite number"));
            }
            if !(lo..=hi).contains(&v) {
                return bad(field, format!("= {v} must be within {lo}..={hi}{unit}"));
            }
            Ok(())
        };
        if self.name.chars().count() > NAME_MAX_CHARS {
            return bad(
                "name",
                format!("is longer than {NAME_MAX_CHARS} characters"),
            );
        }
        within(
            "duration_s",
            self.duration_s,
            0.0,
            MAX_DURATION_S,
            " s (MAX_DURATION_S)",
        )?;
        if self.duration_s == 0.0 {
            return bad("duration_s", "= 0: a run needs some time".into());
        }
        if !(1..=50).contains(&self.period_ms) {
            return bad(
                "period_ms",
                format!("= {} must be within 1..=50", self.period_ms),
            );
        }
        let start = match Gear::parse(&self.start.gear) {
            Some(g) if g != Gear::R => g,
            _ => {
                return bad(
                    "start.gear",
                    format!("\"{}\": expected N or D1..D6", self.start.gear),
                )
            }
        };
        within("start.speed_kph", self.start.speed_kph, 0.0, 250.0, " km/h")?;
        within(
            "start.throttle_pct",
            self.start.throttle_pct,
            0.0,
            100.0,
            " %",
        )?;
        if start == Gear::N && self.start.speed_kph != 0.0 {
            return bad(
                "start.speed_kph",
                "must be 0: start.gear = \"N\" starts standing".into(),
            );
        }
        if let Some(g) = calibration_map::Calibration::DEFAULT.gear(start) {
            let p = PlantParams::default();
            let output_rpm = self.start.speed_kph / 3.6 / p.vehicle.wheel_radius_m
                * p.driveline.final_drive
                * 60.0
                / (2.0 * std::f64::consts::PI);
            let turbine = output_rpm * f64::from(g.ratio).abs();
            if turbine > START_TURBINE_MAX_RPM {
                return bad(
                    "start.speed_kph",
                    format!(
                        "= {}: in {} the turbine would turn at {turbine:.0} rpm, above {START_TURBINE_MAX_RPM}",
                        self.start.speed_kph,
                        start.name()
                    ),
                );
            }
        }
        if self.events.is_empty() {
            return bad("events", "needs at least one driver event".into());
        }
        if self.events.len() + self.faults.len() > MAX_EVENTS {
            return bad(
                "events",
                format!("and faults: at most {MAX_EVENTS} in one scenario (MAX_EVENTS)"),
            );
        }
        let mut last = f64::NEG_INFINITY;
        for (i, e) in self.events.iter().enumerate() {
            let f = |name: &str| format!("events[{i}].{name}");
            within(
                &f("t_s"),
                e.t_s,
                0.0,
                self.duration_s,
                " s (the scenario's duration)",
            )?;
            if e.t_s < last {
                return bad(
                    &f("t_s"),
                    format!("= {} comes before the previous event", e.t_s),
                );
            }
            last = e.t_s;
            if let Some(t) = e.throttle_pct {
                within(&f("throttle_pct"), t, 0.0, 100.0, " %")?;
            }
            if let Some(b) = e.brake {
                within(&f("brake"), b, 0.0, 1.0, "")?;
            }
            if let Some(s) = &e.selector {
                if parse_selector(s).is_none() {
                    return bad(&f("selector"), format!("\"{s}\": expected P, R, N or D"));
                }
            }
            if let Some(r) = &e.gear_request {
                parse_request(r).map_err(|m| (f("gear_request"), m))?;
            }
        }
        let v = &self.plant;
        for (name, x, lo, hi) in [
            ("plant.mu_scale", v.mu_scale, 0.3, 3.0),
            ("plant.spring_offset_bar", v.spring_offset_bar, -1.0, 1.0),
            ("plant.fill_volume_scale", v.fill_volume_scale, 0.3, 3.0),
            ("plant.oil_temp_degc", v.oil_temp_degc, -40.0, 150.0),
            (
                "plant.torque_estimate_error",
                v.torque_estimate_error,
                -0.5,
                0.5,
            ),
            ("plant.grade", v.grade, -0.3, 0.3),
            ("plant.tone_wheel_turns", v.tone_wheel_turns, 0.0, 1.0),
        ] {
            if let Some(x) = x {
                within(name, x, lo, hi, "")?;
            }
        }
        for (i, fs) in self.faults.iter().enumerate() {
            fs.check(self.duration_s)
                .map_err(|(field, m)| (format!("faults[{i}].{field}"), m))?;
        }
        Ok(())
    }

    /// The start gear (checked).
    pub fn start_gear(&self) -> Gear {
        Gear::parse(&self.start.gear).unwrap_or(Gear::N)
    }

    /// Driver commands in force at `t_s`.
    pub fn driver_at(&self, t_s: f64) -> DriverState {
        let mut d = DriverState {
            throttle_pct: 0.0,
            brake: 0.0,
            selector: if self.start_gear() == Gear::N {
                Selector::N
            } else {
                Selector::D
            },
            gear_request: None,
        };
        for e in self.events.iter().take_while(|e| e.t_s <= t_s) {
            if let Some(t) = e.throttle_pct {
                d.throttle_pct = t;
            }
            if let Some(b) = e.brake {
                d.brake = b;
            }
            if let Some(s) = e.selector.as_deref().and_then(parse_selector) {
                d.selector = s;
            }
            if let Some(r) = &e.gear_request {
                d.gear_request = parse_request(r).unwrap_or(None);
            }
        }
        d
    }

    /// The nominal plant with this scenario's variations applied.
    pub fn plant_params(&self, base: &PlantParams) -> PlantParams {
        let mut p = base.clone();
        let v = &self.plant;
        if let Some(x) = v.mu_scale {
            p.friction.mu_scale = x;
        }
        if let Some(x) = v.spring_offset_bar {
            p.hydraulics.spring_offset_bar = x;
        }
        if let Some(x) = v.fill_volume_scale {
            p.hydraulics.fill_volume_scale = x;
        }
        if let Some(x) = v.oil_temp_degc {
            p.hydraulics.oil_temp_degc = x;
        }
        if let Some(x) = v.grade {
            p.vehicle.grade = x;
        }
        if let Some(x) = v.torque_estimate_error {
            p.sensors.torque_estimate_gain_error += x;
        }
        if let Some(x) = v.tone_wheel_turns {
            p.sensors.start_turns = x;
        }
        p
    }

    /// Time to settle before a forced shift (s).
    pub const SETTLE_S: f64 = 0.6;
    /// Time recorded after a forced shift's command (s).
    pub const SHIFT_WINDOW_S: f64 = 2.4;

    /// A forced single upshift: settled in the old gear at the speed where the schedule would
    /// shift at this throttle, then the request for the new gear.
    pub fn forced_upshift(
        u: Upshift,
        throttle_pct: f64,
        cal: &calibration_map::Calibration,
    ) -> Scenario {
        let s = cal.schedule();
        let line = firmware::math::interp(&s.throttle_axis_pct, s.up_line(u), throttle_pct as f32);
        let p = PlantParams::default();
        // Output rpm → vehicle speed.
        let speed_m_s = f64::from(line) / 60.0 * 2.0 * std::f64::consts::PI
            / p.driveline.final_drive
            * p.vehicle.wheel_radius_m;
        let from = u.from_gear().name().to_string();
        let to = u.to_gear().name().to_string();
        Scenario {
            name: format!("{} power-on upshift at {throttle_pct} % throttle", u.name()),
            duration_s: Self::SETTLE_S + Self::SHIFT_WINDOW_S,
            period_ms: 1,
            start: Start {
                gear: from.clone(),
                speed_kph: speed_m_s * 3.6,
                throttle_pct,
            },
            events: vec![
                Event {
                    t_s: 0.0,
                    throttle_pct: Some(throttle_pct),
                    selector: Some("D".into()),
                    gear_request: Some(from),
                    ..Event::default()
                },
                Event {
                    t_s: Self::SETTLE_S,
                    gear_request: Some(to),
                    ..Event::default()
                },
            ],
            plant: PlantVariation::default(),
            faults: Vec::new(),
        }
    }

    /// Standing in N with the brake held, D at 0.5 s, brake off and `throttle_pct` at 2.5 s.
    fn launch_events(throttle_pct: f64) -> Vec<Event> {
        vec![
            Event {
                t_s: 0.0,
                selector: Some("N".into()),
                throttle_pct: Some(0.0),
                brake: Some(0.6),
                ..Event::default()
            },
            Event {
                t_s: 0.5,
                selector: Some("D".into()),
                ..Event::default()
            },
            Event {
                t_s: 2.5,
                throttle_pct: Some(throttle_pct),
                brake: Some(0.0),
                ..Event::default()
            },
        ]
    }

    /// NP→D at constant throttle, upshifting on the schedule through D6 (paper Fig. 4).
    pub fn launch(throttle_pct: f64, duration_s: f64) -> Scenario {
        Scenario {
            name: format!("NP->D launch at {throttle_pct} % throttle"),
            duration_s,
            period_ms: 1,
            start: Start {
                gear: "N".into(),
                speed_kph: 0.0,
                throttle_pct: 0.0,
            },
            events: Self::launch_events(throttle_pct),
            plant: PlantVariation::default(),
            faults: Vec::new(),
        }
    }

    /// A whole drive for the target replay: NP→D, up through D6 at 35 % throttle, then coasting
    /// and braking down through the gears to a stop, then neutral.
    pub fn d1_to_d6_and_back(period_ms: u32) -> Scenario {
        Scenario {
            name: "NP->D, D1..D6 at 35 %, coast and brake to a stop".into(),
            duration_s: 60.0,
            period_ms,
            start: Start {
                gear: "N".into(),
                speed_kph: 0.0,
                throttle_pct: 0.0,
            },
            events: Self::launch_events(35.0)
                .into_iter()
                .chain([
                    Event {
                        t_s: 38.0,
                        throttle_pct: Some(0.0),
                        ..Event::default()
                    },
                    Event {
                        t_s: 42.0,
                        brake: Some(0.25),
                        ..Event::default()
                    },
                    Event {
                        t_s: 57.0,
                        selector: Some("N".into()),
                        brake: Some(1.0),
                        ..Event::default()
                    },
                ])
                .collect(),
            plant: PlantVariation::default(),
            faults: Vec::new(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(text: &str) -> Result<Scenario, String> {
        Scenario::from_toml("s.toml", text)
    }

    const GOOD: &str = r#"
name = "t"
duration_s = 2
[start]
gear = "D2"
speed_kph = 20
[[events]]
t_s = 0
throttle_pct = 30
gear_request = "D2"
[[events]]
t_s = 1
gear_request = "D3"
"#;

    #[test]
    fn a_scenario_reads_and_resolves_events() {
        let s = parse(GOOD).unwrap();
        assert_eq!(s.driver_at(0.5).gear_request, Some(Gear::D2));
        assert_eq!(s.driver_at(1.5).gear_request, Some(Gear::D3));
        assert_eq!(s.driver_at(1.5).throttle_pct, 30.0);
        assert_eq!(s.driver_at(1.5).selector, Selector::D);
    }

    #[test]
    fn bad_scenarios_say_file_line_and_field() {
        let e = parse(&GOOD.replace("throttle_pct = 30", "throttle_pct = 130")).unwrap_err();
        assert_eq!(
            e,
            "s.toml:9: events[0].throttle_pct = 130 must be within 0..=100 %"
        );
        // The issue's case: a start throttle of 500 % is refused, on its line.
        let e = parse(&GOOD.replace("speed_kph = 20", "speed_kph = 20\nthrottle_pct = 500"))
            .unwrap_err();
        assert_eq!(
            e,
            "s.toml:7: start.throttle_pct = 500 must be within 0..=100 %"
        );
        let e = parse(&GOOD.replace("gear = \"D2\"", "gear = \"D9\"")).unwrap_err();
        assert_eq!(e, "s.toml:5: start.gear \"D9\": expected N or D1..D6");
        let e = parse(&GOOD.replace("duration_s = 2", "duration_s = nan")).unwrap_err();
        assert_eq!(e, "s.toml:3: duration_s = NaN is not a finite number");
        let e = parse(&GOOD.replace("duration_s = 2", "duration_s = 1e9")).unwrap_err();
        assert!(e.contains("MAX_DURATION_S"), "{e}");
        let e = parse(&GOOD.replace("t_s = 1", "t_s = -1")).unwrap_err();
        assert_eq!(
            e,
            "s.toml:12: events[1].t_s = -1 must be within 0..=2 s (the scenario's duration)"
        );
        let e = parse(&GOOD.replace("t_s = 1", "t_s = 1.5\n[[events]]\nt_s = 0.5")).unwrap_err();
        assert_eq!(
            e,
            "s.toml:14: events[2].t_s = 0.5 comes before the previous event"
        );
        let e = parse(&GOOD.replace("gear_request = \"D3\"", "gear_request = \"R\"")).unwrap_err();
        assert_eq!(
            e,
            "s.toml:13: events[1].gear_request \"R\": expected D1..D6 or \"auto\""
        );
        let e = parse(&GOOD.replace("speed_kph = 20", "speed_kph = 240")).unwrap_err();
        assert!(
            e.starts_with("s.toml:6: start.speed_kph = 240: in D2 the turbine"),
            "{e}"
        );
        let e = parse(&format!(
            "{GOOD}[[faults]]\ntarget = \"C3\"\nkind = \"slow\"\nt_s = 0.5\nvalue = 500\n"
        ))
        .unwrap_err();
        assert_eq!(e, "s.toml:18: faults[0].value = 500 must be within 1..=100");
        let e = parse(&format!("{GOOD}\nbogus = 1\n")).unwrap_err();
        assert!(e.contains("bogus"), "{e}");
    }

    mod props {
        use super::*;
        use proptest::prelude::*;

        proptest! {
            /// A scenario file with any of its values replaced by arbitrary text is read or
            /// refused with a message, never a panic (the fuzz target `scenario_file` drives
            /// arbitrary text).
            #[test]
            fn mangled_scenarios_never_panic(
                field in 0usize..64,
                junk in "[ -~]{0,12}",
            ) {
                let lines: Vec<&str> = GOOD.lines().collect();
                let k = field % lines.len();
                let text: String = lines
                    .iter()
                    .enumerate()
                    .map(|(i, l)| match (i == k, l.split_once('=')) {
                        (true, Some((key, _))) => format!("{key}= {junk}\n"),
                        _ => format!("{l}\n"),
                    })
                    .collect();
                if let Ok(s) = parse(&text) {
                    let _ = s.driver_at(0.5);
                }
            }
        }
    }
}
