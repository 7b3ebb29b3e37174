//! Fault injection: what breaks between the plant and the controller, as a scenario says.
//!
//! ```toml
//! [[faults]]
//! target = "turbine_speed"   # turbine_speed, output_speed, engine_speed, engine_torque,
//!                            # oil_temp; a valve C1, C2, C3, B1, B2; or "supply"
//! kind = "loss"              # signals: loss, stuck, noise, offset, dropout
//!                            # valves: stuck_at, stuck_exhausted, slow; supply: low
//! t_s = 1.0                  # from
//! until_s = 2.0              # to (absent: to the end)
//! value = 300                # stuck: the reading (absent: the reading when it sticks);
//!                            # noise: standard deviation; offset: added; stuck_at: bar;
//!                            # slow: lag factor (absent: 5); supply low: bar
//! burst_s = 0.02             # dropout: each burst's length …
//! every_s = 0.2              # … and their period
//! ```
//!
//! Where each acts, as on a car:
//! - tone wheels (turbine, output): *loss* is an open circuit (no edges: reads 0), *stuck* a
//!   reading frozen, *noise* and *offset* a disturbed reading, *dropout* short open circuits;
//! - the engine controller's frame (engine speed and torque share it): *loss* and *dropout*
//!   lose the frame on the bus (the TCU sees its age grow), *stuck*, *noise* and *offset* are
//!   wrong values in frames that do arrive;
//! - the oil-temperature sensor: *loss* an open circuit (reads −50 °C), the others as above;
//! - a valve: its spool *stuck at* a pressure or *stuck exhausted* delivers that whatever it is
//!   commanded; *slow* multiplies its lag;
//! - the supply: the line pressure every valve draws on is capped.

use calibration_map::Element;
use firmware::Inputs;
use serde::{Deserialize, Serialize};

use crate::plant::Plant;

/// A fault as written in a scenario.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FaultSpec {
    pub target: String,
    pub kind: String,
    pub t_s: f64,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub until_s: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub value: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub burst_s: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub every_s: Option<f64>,
}

/// A measured signal.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Signal {
    Turbine,
    Output,
    Engine,
    Torque,
    OilTemp,
}

impl Signal {
    pub const ALL: [Signal; 5] = [
        Signal::Turbine,
        Signal::Output,
        Signal::Engine,
        Signal::Torque,
        Signal::OilTemp,
    ];

    pub const fn name(self) -> &'static str {
        match self {
            Signal::Turbine => "turbine_speed",
            Signal::Output => "output_speed",
            Signal::Engine => "engine_speed",
            Signal::Torque => "engine_torque",
            Signal::OilTemp => "oil_temp",
        }
    }

    /// Largest disturbance (noise, offset) and stuck value accepted, in the signal's unit.
    const fn range(self) -> (f64, f64) {
        match self {
            Signal::Turbine | Signal::Output | Signal::Engine => (-20_000.0, 20_000.0),
            Signal::Torque => (-2000.0, 2000.0),
            Signal::OilTemp => (-100.0, 300.0),
        }
    }
}

/// What goes wrong.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Kind {
    Loss,
    Stuck(Option<f64>),
    Noise(f64),
    Offset(f64),
    Dropout { burst_s: f64, every_s: f64 },
    ValveStuck(f64),
    ValveSlow(f64),
    SupplyLow(f64),
}

/// Where it goes wrong.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Target {
    Signal(Signal),
    Valve(Element),
    Supply,
}

/// One checked fault.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Fault {
    pub target: Target,
    pub kind: Kind,
    pub from_s: f64,
    pub until_s: f64,
}

/// Lag factor of a slow valve when none is given.
pub const SLOW_VALVE_FACTOR: f64 = 5.0;
/// What an open-circuit oil-temperature sensor reads (°C).
pub const OIL_OPEN_CIRCUIT_DEGC: f64 = -50.0;

fn need(field: &str, v: Option<f64>) -> Result<f64, (String, String)> {
    v.ok_or_else(|| (field.to_string(), "is needed for this kind".to_string()))
}

fn within(field: &str, v: f64, lo: f64, hi: f64) -> Result<f64, (String, String)> {
    if v.is_finite() && (lo..=hi).contains(&v) {
        Ok(v)
    } else {
        Err((
            field.to_string(),
            format!("= {v} must be within {lo}..={hi}"),
        ))
    }
}

impl FaultSpec {
    /// The typed fault; an error names the field (relative to this entry) and what is wrong.
    pub fn check(&self, duration_s: f64) -> Result<Fault, (String, String)> {
        let from_s = within("t_s", self.t_s, 0.0, duration_s)?;
        let until_s = match self.until_s {
            Some(u) => {
                let u = within("until_s", u, 0.0, f64::MAX)?;
                if u <= from_s {
                    return Err((
                        "until_s".into(),
                        format!("= {u} must come after t_s = {from_s}"),
                    ));
                }
                u
            }
            None => f64::INFINITY,
        };
        let signal = Signal::ALL
            .iter()
            .copied()
            .find(|s| s.name() == self.target);
        let valve = Element::ALL
            .iter()
            .copied()
            .find(|e| e.name() == self.target);
        let target = match (signal, valve, self.target.as_str()) {
            (Some(s), _, _) => Target::Signal(s),
            (_, Some(e), _) => Target::Valve(e),
            (_, _, "supply") => Target::Supply,
            _ => {
                return Err((
                    "target".into(),
                    format!(
                        "\"{}\": expected turbine_speed, output_speed, engine_speed, engine_torque, oil_temp, C1, C2, C3, B1, B2 or supply",
                        self.target
                    ),
                ))
            }
        };
        let unused = |field: &str, v: Option<f64>| match v {
            Some(_) => Err((
                field.to_string(),
                format!("has no meaning for kind \"{}\"", self.kind),
            )),
            None => Ok(()),
        };
        let kind = match (target, self.kind.as_str()) {
            (Target::Signal(s), k) => {
                let (lo, hi) = s.range();
                if k != "dropout" {
                    unused("burst_s", self.burst_s)?;
                    unused("every_s", self.every_s)?;
                }
                match k {
                    "loss" => {
                        unused("value", self.value)?;
                        Kind::Loss
                    }
                    "stuck" => {
                        Kind::Stuck(self.value.map(|v| within("value", v, lo, hi)).transpose()?)
                    }
                    "noise" => Kind::Noise(within("value", need("value", self.value)?, 0.0, hi)?),
                    "offset" => Kind::Offset(within("value", need("value", self.value)?, lo, hi)?),
                    "dropout" => {
                        unused("value", self.value)?;
                        let every_s =
                            within("every_s", need("every_s", self.every_s)?, 0.002, 60.0)?;
                        let burst_s =
                            within("burst_s", need("burst_s", self.burst_s)?, 0.001, every_s)?;
                        Kind::Dropout { burst_s, every_s }
                    }
                    _ => {
                        return Err((
                            "kind".into(),
                            format!(
                            "\"{k}\": a signal's fault is loss, stuck, noise, offset or dropout"
                        ),
                        ))
                    }
                }
            }
            (Target::Valve(_), k) => {
                unused("burst_s", self.burst_s)?;
                unused("every_s", self.every_s)?;
                match k {
                    "stuck_at" => {
                        Kind::ValveStuck(within("value", need("value", self.value)?, 0.0, 30.0)?)
                    }
                    "stuck_exhausted" => {
                        unused("value", self.value)?;
                        Kind::ValveStuck(0.0)
                    }
                    "slow" => Kind::ValveSlow(within(
                        "value",
                        self.value.unwrap_or(SLOW_VALVE_FACTOR),
                        1.0,
                        100.0,
                    )?),
                    _ => {
                        return Err((
                            "kind".into(),
                            format!(
                                "\"{k}\": a valve's fault is stuck_at, stuck_exhausted or slow"
                            ),
                        ))
                    }
                }
            }
            (Target::Supply, "low") => {
                unused("burst_s", self.burst_s)?;
                unused("every_s", self.every_s)?;
                Kind::SupplyLow(within("value", need("value", self.value)?, 0.0, 30.0)?)
            }
            (Target::Supply, k) => {
                return Err(("kind".into(), format!("\"{k}\": the supply's fault is low")))
            }
        };
        Ok(Fault {
            target,
            kind,
            from_s,
            until_s,
        })
    }
}

impl Fault {
    fn active(&self, t_s: f64) -> bool {
        t_s >= self.from_s && t_s < self.until_s
    }

    /// Within a dropout burst (or any other active fault) at `t_s`.
    fn biting(&self, t_s: f64) -> bool {
        if !self.active(t_s) {
            return false;
        }
        match self.kind {
            Kind::Dropout { burst_s, every_s } => (t_s - self.from_s) % every_s < burst_s,
            _ => true,
        }
    }
}

/// The faults of one run and their state (stuck readings, the noise generator, which plant
/// faults are applied).
#[derive(Clone, Debug)]
pub struct Injector {
    faults: Vec<Fault>,
    stuck_at: Vec<Option<f64>>,
    applied: Vec<bool>,
    rng: u64,
}

impl Injector {
    pub fn new(faults: Vec<Fault>) -> Injector {
        let n = faults.len();
        Injector {
            faults,
            stuck_at: vec![None; n],
            applied: vec![false; n],
            rng: 0x9E37_79B9_7F4A_7C15,
        }
    }

    pub fn is_empty(&self) -> bool {
        self.faults.is_empty()
    }

    /// A deterministic standard normal deviate (Irwin–Hall, twelve uniforms).
    fn gauss(&mut self) -> f64 {
        let mut sum = 0.0;
        for _ in 0..12 {
            self.rng ^= self.rng << 13;
            self.rng ^= self.rng >> 7;
            self.rng ^= self.rng << 17;
            sum += (self.rng >> 11) as f64 / (1u64 << 53) as f64;
        }
        sum - 6.0
    }

    /// Valve and supply faults that begin or end at `t_s`: each valve and the supply are set
    /// from every fault active on them now (two on one valve combine; the supply is the lowest
    /// cap), so one fault ending does not undo another.
    pub fn plant(&mut self, plant: &mut Plant, t_s: f64) {
        let now: Vec<bool> = self
            .faults
            .iter()
            .map(|f| !matches!(f.target, Target::Signal(_)) && f.active(t_s))
            .collect();
        if now == self.applied {
            return;
        }
        self.applied = now;
        let active = || {
            self.faults
                .iter()
                .zip(&self.applied)
                .filter(|(_, on)| **on)
                .map(|(f, _)| f)
        };
        for e in Element::ALL {
            let mut stuck = None;
            let mut lag = 1.0;
            for f in active() {
                match (f.target, f.kind) {
                    (Target::Valve(x), Kind::ValveStuck(p)) if x == e => stuck = Some(p),
                    (Target::Valve(x), Kind::ValveSlow(k)) if x == e => lag *= k,
                    _ => {}
                }
            }
            plant.set_valve_fault(e, stuck, lag);
        }
        let supply = active()
            .filter_map(|f| match f.kind {
                Kind::SupplyLow(p) => Some(p),
                _ => None,
            })
            .fold(f64::INFINITY, f64::min);
        plant.set_supply_bar(supply);
    }

    /// Whether the engine controller's frames are lost on the bus at `t_s`.
    pub fn frames_lost(&self, t_s: f64) -> bool {
        self.faults.iter().any(|f| {
            matches!(
                f.target,
                Target::Signal(Signal::Engine) | Target::Signal(Signal::Torque)
            ) && matches!(f.kind, Kind::Loss | Kind::Dropout { .. })
                && f.biting(t_s)
        })
    }

    /// The readings as the faulty sensors give them at `t_s`.
    pub fn corrupt(&mut self, i: &mut Inputs, t_s: f64) {
        for k in 0..self.faults.len() {
            let f = self.faults[k];
            let Target::Signal(s) = f.target else {
                continue;
            };
            if !f.active(t_s) {
                continue;
            }
            let reading = match s {
                Signal::Turbine => &mut i.turbine_speed_rpm,
                Signal::Output => &mut i.output_speed_rpm,
                Signal::Engine => &mut i.engine_speed_rpm,
                Signal::Torque => &mut i.engine_torque_nm,
                Signal::OilTemp => &mut i.oil_temp_degc,
            };
            let can = matches!(s, Signal::Engine | Signal::Torque);
            let open = match s {
                Signal::OilTemp => OIL_OPEN_CIRCUIT_DEGC as f32,
                _ => 0.0,
            };
            match f.kind {
                // Lost frames are the bus's doing (frames_lost); the value stays the last one.
                Kind::Loss | Kind::Dropout { .. } if can => {}
                Kind::Loss => *reading = open,
                Kind::Dropout { .. } if f.biting(t_s) => *reading = open,
                Kind::Stuck(v) => {
                    let at = *self.stuck_at[k].get_or_insert(v.unwrap_or(f64::from(*reading)));
                    *reading = at as f32;
                }
                Kind::Noise(sd) => {
                    let n = self.gauss() * sd;
                    *reading = (f64::from(*reading) + n) as f32;
                    if !can && s != Signal::OilTemp {
                        // A tone wheel reads a magnitude.
                        *reading = reading.abs();
                    }
                }
                Kind::Offset(x) => {
                    *reading = (f64::from(*reading) + x) as f32;
                    if !can && s != Signal::OilTemp {
                        *reading = reading.max(0.0);
                    }
                }
                _ => {}
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn spec(target: &str, kind: &str) -> FaultSpec {
        FaultSpec {
            target: target.into(),
            kind: kind.into(),
            t_s: 1.0,
            until_s: None,
            value: None,
            burst_s: None,
            every_s: None,
        }
    }

    #[test]
    fn every_field_is_checked_and_named() {
        let e = spec("turbine", "loss").check(5.0).unwrap_err();
        assert_eq!(e.0, "target");
        let e = spec("C3", "loss").check(5.0).unwrap_err();
        assert!(e.0 == "kind" && e.1.contains("stuck_at"), "{e:?}");
        let e = spec("turbine_speed", "noise").check(5.0).unwrap_err();
        assert_eq!(e, ("value".into(), "is needed for this kind".into()));
        let e = FaultSpec {
            t_s: 9.0,
            ..spec("C3", "slow")
        }
        .check(5.0)
        .unwrap_err();
        assert!(e.0 == "t_s" && e.1.contains("0..=5"), "{e:?}");
        let e = FaultSpec {
            until_s: Some(0.5),
            ..spec("C3", "slow")
        }
        .check(5.0)
        .unwrap_err();
        assert_eq!(e.0, "until_s");
        let e = FaultSpec {
            value: Some(f64::NAN),
            ..spec("supply", "low")
        }
        .check(5.0)
        .unwrap_err();
        assert_eq!(e.0, "value");
        let e = FaultSpec {
            value: Some(1.0),
            ..spec("output_speed", "loss")
        }
        .check(5.0)
        .unwrap_err();
        assert!(e.1.contains("no meaning"), "{e:?}");
        let f = spec("C3", "slow").check(5.0).unwrap();
        assert_eq!(f.kind, Kind::ValveSlow(SLOW_VALVE_FACTOR));
    }

    #[test]
    fn a_dropout_bites_for_its_burst_in_every_period() {
        let f = FaultSpec {
            burst_s: Some(0.02),
            every_s: Some(0.2),
            ..spec("output_speed", "dropout")
        }
        .check(5.0)
        .unwrap();
        let mut inj = Injector::new(vec![f]);
        let read = |inj: &mut Injector, t: f64| {
            let mut i = Inputs {
                output_speed_rpm: 1000.0,
                ..Inputs::default()
            };
            inj.corrupt(&mut i, t);
            i.output_speed_rpm
        };
        assert_eq!(read(&mut inj, 0.99), 1000.0);
        assert_eq!(read(&mut inj, 1.01), 0.0);
        assert_eq!(read(&mut inj, 1.05), 1000.0);
        assert_eq!(read(&mut inj, 1.21), 0.0);
    }

    #[test]
    fn a_stuck_reading_freezes_at_its_value_when_it_sticks() {
        let f = spec("turbine_speed", "stuck").check(5.0).unwrap();
        let mut inj = Injector::new(vec![f]);
        let mut got = Vec::new();
        for (t, x) in [(1.0, 1500.0), (1.1, 1800.0), (1.2, 2100.0)] {
            let mut i = Inputs {
                turbine_speed_rpm: x,
                ..Inputs::default()
            };
            inj.corrupt(&mut i, t);
            got.push(i.turbine_speed_rpm);
        }
        assert_eq!(got, [1500.0, 1500.0, 1500.0]);
    }
}
