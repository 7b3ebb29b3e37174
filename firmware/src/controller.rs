//! The controller: one struct holding all state, stepped once per task tick.

use calibration_map::{Calibration, Element, Gear};

use crate::filter::LowPass;
use crate::io::{CalSource, Fallback, Fault, Inputs, Outputs, Phase, Selector, ShiftKind};
use crate::math::{abs, clamp, finite_or, interp};
use crate::schedule;
use crate::shift::{pump_torque_nm, Shift, Tick};

/// Task periods the controller accepts (ms); others are clamped into this range.
pub const PERIOD_MS_MIN: u32 = 1;
pub const PERIOD_MS_MAX: u32 = 50;
/// Output speed below which the vehicle counts as stopped for selector logic (rpm).
const STANDSTILL_OUTPUT_RPM: f32 = 60.0;
/// Output speed below which ratio monitoring is skipped: sensors are coarse there (rpm).
const RATIO_CHECK_MIN_OUTPUT_RPM: f32 = 150.0;
/// Time in a gear before ratio monitoring starts (ms): lets a just-closed shift settle.
const RATIO_CHECK_SETTLE_MS: u32 = 300;
/// Bound on the turbine-torque estimate (N·m): far beyond any engine this controller drives.
const TURBINE_TORQUE_LIMIT_NM: f32 = 3000.0;
/// The gear of the static limp-home.
pub const LIMP_HOME_GEAR: Gear = Gear::D3;

/// The TCU shift controller.
///
/// Build it from a validated calibration ([`Controller::new`]) or straight from the flashed
/// region ([`Controller::from_region`]), then call [`Controller::step`] every task period.
#[derive(Clone, Debug)]
pub struct Controller {
    cal: Calibration,
    source: CalSource,
    st: State,
}

/// Everything that changes from tick to tick (kept apart from the calibration so both can be
/// borrowed at once).
#[derive(Clone, Debug)]
struct State {
    period_ms: u32,
    gear: Gear,
    shift: Option<Shift>,
    time_in_gear_ms: u32,
    fallback: Fallback,
    ratio_fault_ms: u32,
    /// Last plausible speeds, used while a signal is implausible.
    last_turbine_rpm: f32,
    last_output_rpm: f32,
    last_engine_rpm: f32,
    last_phase: Phase,
    /// The speed filter on turbine and output speed (SpdFiltTc).
    turbine_filter: LowPass,
    output_filter: LowPass,
}

/// Inputs after plausibility checks, always finite.
#[derive(Clone, Copy, Debug)]
struct Clean {
    engine_rpm: f32,
    turbine_rpm: f32,
    output_rpm: f32,
    throttle_pct: f32,
    engine_torque_nm: f32,
    fault: Option<Fault>,
}

impl Controller {
    /// A controller on `cal` (which must come from validation) at a task period in ms.
    pub fn new(cal: Calibration, source: CalSource, period_ms: u32) -> Controller {
        let period_ms = period_ms.clamp(PERIOD_MS_MIN, PERIOD_MS_MAX);
        let filter = LowPass::new(cal.plausibility().speed_filter_ms, period_ms);
        Controller {
            cal,
            source,
            st: State {
                period_ms,
                gear: Gear::N,
                shift: None,
                time_in_gear_ms: 0,
                fallback: Fallback::None,
                ratio_fault_ms: 0,
                last_turbine_rpm: 0.0,
                last_output_rpm: 0.0,
                last_engine_rpm: 0.0,
                last_phase: Phase::Idle,
                turbine_filter: filter,
                output_filter: filter,
            },
        }
    }

    /// Validates the flashed region and starts on it, or on the built-in defaults if refused.
    pub fn from_region(region: &[u8], period_ms: u32) -> Controller {
        let (cal, source) = crate::calibration::select(region);
        Controller::new(cal, source, period_ms)
    }

    /// The running calibration.
    pub fn calibration(&self) -> &Calibration {
        &self.cal
    }

    /// Where the running calibration came from.
    pub fn calibration_source(&self) -> CalSource {
        self.source
    }

    /// The task period (ms).
    pub fn period_ms(&self) -> u32 {
        self.st.period_ms
    }

    /// The shift under way, if any.
    pub fn shift(&self) -> Option<&Shift> {
        self.st.shift.as_ref()
    }

    /// Starts the controller in a gear as if it had been engaged for a long time (for a run that
    /// begins rolling, e.g. a model-in-the-loop scenario settled in D2).
    pub fn assume_engaged(&mut self, gear: Gear) {
        self.st.gear = gear;
        self.st.shift = None;
        self.st.time_in_gear_ms = u32::MAX / 2;
    }

    /// One task tick.
    pub fn step(&mut self, inputs: &Inputs) -> Outputs {
        self.st.step(&self.cal, inputs)
    }
}

impl State {
    fn clean(&mut self, cal: &Calibration, i: &Inputs) -> Clean {
        let vmax = cal.plausibility().speed_max_rpm;
        // Speed sensors do not see direction: a speed is its magnitude. Implausible (not
        // finite, or beyond SpdMaxPlaus) holds its last plausible value and raises the fault.
        let plausible = |x: f32| x.is_finite() && abs(x) <= vmax;
        let mut fault = None;
        let mut speed = |x: f32, last: &mut f32| {
            if plausible(x) {
                *last = abs(x);
            } else {
                fault = Some(Fault::SpeedSignal);
            }
            *last
        };
        let engine_rpm = speed(i.engine_speed_rpm, &mut self.last_engine_rpm);
        let turbine_rpm = self
            .turbine_filter
            .step(speed(i.turbine_speed_rpm, &mut self.last_turbine_rpm));
        let output_rpm = self
            .output_filter
            .step(speed(i.output_speed_rpm, &mut self.last_output_rpm));
        if fault.is_none() && !(i.throttle_pct.is_finite() && i.engine_torque_nm.is_finite()) {
            fault = Some(Fault::LoadSignal);
        }
        Clean {
            engine_rpm,
            turbine_rpm,
            output_rpm,
            throttle_pct: clamp(finite_or(i.throttle_pct, 0.0), 0.0, 100.0),
            engine_torque_nm: clamp(finite_or(i.engine_torque_nm, 0.0), -1000.0, 1000.0),
            fault,
        }
    }

    fn ratio_check(&mut self, cal: &Calibration, c: &Clean) -> Option<Fault> {
        let steady = self.shift.is_none() && self.time_in_gear_ms >= RATIO_CHECK_SETTLE_MS;
        match cal.gear(self.gear).map(|g| g.ratio) {
            Some(r) if steady && c.output_rpm > RATIO_CHECK_MIN_OUTPUT_RPM => {
                let err = abs(c.turbine_rpm - c.output_rpm * abs(r));
                if err > cal.plausibility().ratio_error_rpm {
                    self.ratio_fault_ms = self.ratio_fault_ms.saturating_add(self.period_ms);
                } else {
                    self.ratio_fault_ms = 0;
                }
            }
            _ => self.ratio_fault_ms = 0,
        }
        (self.ratio_fault_ms as f32 >= cal.plausibility().debounce_ms)
            .then_some(Fault::RatioMismatch)
    }

    fn set_fallback(&mut self, f: Fallback) {
        if self.fallback != f {
            self.fallback = f;
            crate::log::fallback(f);
        }
    }

    /// The kind of a shift from the present gear to `to` under the present load.
    fn kind(&self, cal: &Calibration, to: Gear, c: &Clean, input_torque_nm: f32) -> ShiftKind {
        let power = c.throttle_pct >= cal.other().power_on_throttle_pct && input_torque_nm > 0.0;
        match (to.number() > self.gear.number(), power) {
            (true, true) => ShiftKind::PowerOnUpshift,
            (true, false) => ShiftKind::PowerOffUpshift,
            (false, true) => ShiftKind::PowerOnDownshift,
            (false, false) => ShiftKind::CoastDownshift,
        }
    }

    /// The gear the driver and the schedule want now.
    fn wanted(&self, cal: &Calibration, i: &Inputs, c: &Clean) -> Gear {
        let stopped = c.output_rpm < STANDSTILL_OUTPUT_RPM;
        match i.selector {
            Selector::P | Selector::N => Gear::N,
            // Reverse only from (near) standstill; otherwise stay in neutral.
            Selector::R if stopped || self.gear == Gear::R => Gear::R,
            Selector::R => Gear::N,
            Selector::D => {
                let request = i.gear_request.filter(|g| g.number() >= 1);
                if self.gear == Gear::N || self.gear == Gear::R {
                    return request
                        .unwrap_or_else(|| schedule::gear_for(cal, c.output_rpm, c.throttle_pct));
                }
                if let Some(req) = request {
                    return match req.number().cmp(&self.gear.number()) {
                        core::cmp::Ordering::Greater => self.gear.up().unwrap_or(self.gear),
                        core::cmp::Ordering::Less => self.gear.down().unwrap_or(self.gear),
                        core::cmp::Ordering::Equal => self.gear,
                    };
                }
                if (self.time_in_gear_ms as f32) < cal.schedule().min_gear_time_ms {
                    return self.gear;
                }
                schedule::decide(cal, self.gear, c.output_rpm, c.throttle_pct).unwrap_or(self.gear)
            }
        }
    }

    fn step(&mut self, cal: &Calibration, inputs: &Inputs) -> Outputs {
        let c = self.clean(cal, inputs);
        let (input_torque_nm, turbine_torque_nm) = torque_estimates(cal, &c);
        let tick = Tick {
            cal,
            dt_ms: self.period_ms,
            engine_rpm: c.engine_rpm,
            turbine_rpm: c.turbine_rpm,
            output_rpm: c.output_rpm,
            input_torque_nm,
            turbine_torque_nm,
            engine_torque_nm: c.engine_torque_nm,
        };

        // A speed or load signal fault holds the gear while it lasts; a ratio mismatch latches
        // the static limp-home.
        if !matches!(self.fallback, Fallback::LimpHome(_)) {
            if let Some(f) = self.ratio_check(cal, &c) {
                self.set_fallback(Fallback::LimpHome(f));
            } else if let Some(f) = c.fault {
                self.set_fallback(Fallback::HoldGear(f));
            } else {
                self.set_fallback(Fallback::None);
            }
        }

        let mut timeout = None;
        let mut torque_reduction_nm = 0.0;
        let pressure_bar = if let Fallback::LimpHome(_) = self.fallback {
            self.shift = None;
            self.gear = if inputs.selector == Selector::D {
                LIMP_HOME_GEAR
            } else {
                Gear::N
            };
            gear_pressures(cal, self.gear)
        } else {
            let wanted = self.wanted(cal, inputs, &c);
            let hold = matches!(self.fallback, Fallback::HoldGear(_));
            // Selector to N/P: drop any shift and exhaust everything at once.
            if wanted == Gear::N && (self.gear != Gear::N || self.shift.is_some()) {
                self.shift = None;
                self.gear = Gear::N;
                self.time_in_gear_ms = 0;
            }
            if let Some(s) = self.shift {
                if hold {
                    // Signals lost mid-shift: up to the torque phase the old gear still holds,
                    // so go back; later, finish onto the new gear.
                    self.gear = if s.phase <= Phase::Torque {
                        s.info.from
                    } else {
                        s.info.to
                    };
                    self.shift = None;
                    self.time_in_gear_ms = 0;
                }
            } else if !hold && wanted != self.gear {
                let garage = self.gear == Gear::N || wanted == Gear::R || self.gear == Gear::R;
                let (kind, from) = if garage {
                    (ShiftKind::Garage, Gear::N)
                } else {
                    (self.kind(cal, wanted, &c, input_torque_nm), self.gear)
                };
                self.gear = from;
                self.shift = Some(Shift::start(kind, from, wanted, &tick));
            }
            match self.shift.as_mut() {
                Some(s) => {
                    s.step(&tick);
                    timeout = s.timeout;
                    if let Some(t) = s.timeout {
                        crate::log::timeout(&s.info, t);
                    }
                    if s.phase != self.last_phase {
                        crate::log::phase(&s.info, s.phase);
                    }
                    torque_reduction_nm = s.torque_reduction_nm();
                    if s.done {
                        let to = s.info.to;
                        self.shift = None;
                        self.gear = to;
                        self.time_in_gear_ms = 0;
                        gear_pressures(cal, to)
                    } else {
                        s.pressures(&tick)
                    }
                }
                None => gear_pressures(cal, self.gear),
            }
        };
        self.time_in_gear_ms = self.time_in_gear_ms.saturating_add(self.period_ms);
        let shift = self.shift.map(|s| s.info);
        let phase = self.shift.map_or(Phase::Idle, |s| s.phase);
        self.last_phase = phase;
        Outputs {
            pressure_bar: sanitise(cal, pressure_bar),
            torque_reduction_nm: clamp(torque_reduction_nm, 0.0, 1000.0),
            gear: self.gear,
            target_gear: shift.map_or(self.gear, |s| s.to),
            shift,
            phase,
            timeout,
            fallback: self.fallback,
        }
    }
}

/// Speed ratio above which the pump-torque estimate moves from the converter's capacity
/// factor to the engine controller's estimate (the capacity is infinite at coupling, so near it
/// a small speed error would mean a large torque error), and the width of that blend.
const SR_BLEND_START: f32 = 0.9;
const SR_BLEND_WIDTH: f32 = 0.08;

/// The two turbine-torque estimates (N·m): `(input, dynamic)`.
///
/// - `input`: the engine controller's torque estimate times the converter's torque ratio
///   TR(SR) — the driver-demanded torque that holding pressures and the torque hand-over are
///   sized for. It does not follow the gear set's own disturbances, so an on-coming element
///   that takes capacity early shows as off-going slip rather than being hidden by it.
/// - `dynamic`: the pump torque from the converter's capacity factor, T_p = (n_e/K(SR))², times
///   TR(SR): it includes the engine's inertia torque when the turbine is pulled down in the
///   speed phase. Blended into `input` toward coupling, where K is infinite.
///
/// Coasting or overrunning, both are the engine torque estimate.
fn torque_estimates(cal: &Calibration, c: &Clean) -> (f32, f32) {
    let conv = cal.converter();
    let sr = if c.engine_rpm > 1.0 {
        clamp(c.turbine_rpm / c.engine_rpm, 0.0, 2.0)
    } else {
        0.0
    };
    let limit = |x: f32| clamp(x, -TURBINE_TORQUE_LIMIT_NM, TURBINE_TORQUE_LIMIT_NM);
    if c.engine_torque_nm <= 0.0 || sr >= 1.0 {
        return (limit(c.engine_torque_nm), limit(c.engine_torque_nm));
    }
    let tr = interp(&conv.sr_axis, &conv.torque_ratio, sr);
    let pump_from_speeds = pump_torque_nm(cal, c.engine_rpm, c.turbine_rpm);
    let w = clamp((sr - SR_BLEND_START) / SR_BLEND_WIDTH, 0.0, 1.0);
    let pump = pump_from_speeds * (1.0 - w) + c.engine_torque_nm * w;
    (limit(c.engine_torque_nm * tr), limit(pump * tr))
}

/// Full pressure on a gear's elements, none elsewhere.
fn gear_pressures(cal: &Calibration, g: Gear) -> [f32; 5] {
    let mut out = [0.0; 5];
    for e in g.elements() {
        *e.pick_mut(&mut out) = cal.element(*e).max_pressure_bar;
    }
    out
}

/// The last line of defence: finite and within [0, MaxP].
fn sanitise(cal: &Calibration, mut p: [f32; 5]) -> [f32; 5] {
    for e in Element::ALL {
        let v = e.pick_mut(&mut p);
        *v = clamp(*v, 0.0, cal.element(e).max_pressure_bar);
    }
    p
}
