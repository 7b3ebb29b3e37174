//! What the controller reads and writes each task tick.

use calibration_map::{Element, Gear};

/// Selector lever position.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum Selector {
    P,
    R,
    N,
    D,
}

/// Sensor and CAN inputs, in the units a TCU receives them.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Inputs {
    pub engine_speed_rpm: f32,
    pub turbine_speed_rpm: f32,
    pub output_speed_rpm: f32,
    /// Accelerator pedal, 0–100 %.
    pub throttle_pct: f32,
    pub brake: bool,
    pub selector: Selector,
    /// Engine torque estimate from the engine controller (N·m at the crankshaft).
    pub engine_torque_nm: f32,
    pub oil_temp_degc: f32,
    /// Manual-mode / tester request for a forward gear in D (`None`: follow the schedule).
    /// The controller walks toward it one single-step shift at a time.
    pub gear_request: Option<Gear>,
}

impl Default for Inputs {
    fn default() -> Self {
        Inputs {
            engine_speed_rpm: 0.0,
            turbine_speed_rpm: 0.0,
            output_speed_rpm: 0.0,
            throttle_pct: 0.0,
            brake: false,
            selector: Selector::N,
            engine_torque_nm: 0.0,
            oil_temp_degc: 40.0,
            gear_request: None,
        }
    }
}

/// The kind of shift under way: decides the order of torque and speed phase and which
/// element closes the loop on turbine speed.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum ShiftKind {
    /// Power-on upshift: torque hand-over (two off-going ramps), then the on-coming pulls the
    /// turbine down (paper Fig. 5).
    PowerOnUpshift,
    /// Power-off upshift: the off-going is released, the on-coming closes the speed phase.
    PowerOffUpshift,
    /// Power-on downshift: the off-going slips to let the engine raise the turbine, the
    /// on-coming takes over at synchronism.
    PowerOnDownshift,
    /// Coast downshift: the off-going is released, the on-coming pulls the turbine up.
    CoastDownshift,
    /// Engagement from neutral (N→D, N→R).
    Garage,
}

/// Phase of a shift, named as in the paper (FILL, TP, SP, SE, ER, end).
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum Phase {
    /// No shift under way.
    Idle,
    /// On-coming fill: fast fill at FP, then the kiss point at KP.
    Fill,
    /// Torque phase: hand-over between off-going and on-coming (apply ramp for garage shifts).
    Torque,
    /// Speed (inertia) phase: closed loop on turbine speed toward the new gear.
    Speed,
    /// Shift end: synchronised, confirming.
    ShiftEnd,
    /// Rapid ramp of the on-coming to full pressure.
    RapidRamp,
}

impl Phase {
    /// Short domain name for logs and plots.
    pub const fn name(self) -> &'static str {
        match self {
            Phase::Idle => "idle",
            Phase::Fill => "FILL",
            Phase::Torque => "TP",
            Phase::Speed => "SP",
            Phase::ShiftEnd => "SE",
            Phase::RapidRamp => "ER",
        }
    }
}

/// A hard limit that closed a phase early.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum Timeout {
    /// Torque phase reached TPMaxTm.
    TorquePhase,
    /// Speed phase reached T5 without synchronism.
    SpeedPhase,
    /// The whole shift reached ShiftMaxTm.
    Shift,
    /// Garage shift reached GarMaxTm.
    Garage,
}

/// Why the controller left normal operation.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum Fault {
    /// A speed signal is NaN, negative or above SpdMaxPlaus.
    SpeedSignal,
    /// Throttle, torque or temperature signal not finite.
    LoadSignal,
    /// Turbine and output speed disagree with the engaged gear's ratio for PlausDebTm.
    RatioMismatch,
}

/// The defined reaction to a fault, visible in the outputs.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum Fallback {
    /// Normal operation.
    None,
    /// Stay in the present gear, no shifts, until the signals are plausible again.
    HoldGear(Fault),
    /// Static limp-home: D3's elements at full pressure, all others exhausted, until restart.
    LimpHome(Fault),
}

/// Where the running calibration came from.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum CalSource {
    /// The flashed image validated.
    Flash,
    /// Built-in defaults, because the flashed image was refused for this reason.
    Defaults(calibration_map::ImageError),
}

/// The shift under way.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct ShiftInfo {
    pub kind: ShiftKind,
    pub from: Gear,
    pub to: Gear,
    pub off_going: Option<Element>,
    pub on_coming: Option<Element>,
}

/// Everything the controller commands and reports after a tick.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Outputs {
    /// Pressure command per element (bar), indexed by [`Element::index`]; always finite and
    /// within [0, MaxP of that element].
    pub pressure_bar: [f32; 5],
    /// Engine torque reduction requested (N·m, ≥ 0).
    pub torque_reduction_nm: f32,
    /// The gear whose elements are engaged (the old gear during a shift).
    pub gear: Gear,
    /// The gear being aimed at (equals `gear` when no shift is under way).
    pub target_gear: Gear,
    pub shift: Option<ShiftInfo>,
    pub phase: Phase,
    /// Set on the tick a hard limit closed a phase.
    pub timeout: Option<Timeout>,
    pub fallback: Fallback,
}

impl Outputs {
    /// Pressure command of one element.
    pub fn pressure(&self, e: Element) -> f32 {
        *e.pick(&self.pressure_bar)
    }
}
