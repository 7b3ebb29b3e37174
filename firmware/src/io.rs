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
    /// Time since the engine controller's last frame arrived (ms; the CAN driver's counter,
    /// saturating at 255): engine speed and torque are that old.
    pub engine_frame_age_ms: u8,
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
            engine_frame_age_ms: 0,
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

/// What the controller's diagnosis found: one code per cause a TCU can tell apart. The
/// OBD-style code in [`Fault::code`] is the usual one for the cause.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum Fault {
    /// Turbine speed out of range, or far below what any engaged ratio allows.
    TurbineSpeed,
    /// Output speed out of range, or changing faster than the car can.
    OutputSpeed,
    /// Engine speed out of range, or below the turbine while the engine drives.
    EngineSpeed,
    /// No frame from the engine controller for CanTmo.
    EngineFrameLost,
    /// Engine torque estimate not finite or beyond any engine this controller drives.
    EngineTorque,
    /// Accelerator pedal signal not finite.
    ThrottleSignal,
    /// Oil temperature outside the sensor's range (open or short circuit).
    OilTemp,
    /// Turbine and output speed disagree with the engaged gear's ratio for PlausDebTm: an
    /// element of the gear slips.
    RatioMismatch,
    /// The on-coming element has no capacity: the turbine flared by FlareTol (above the old
    /// gear in a power-on upshift, above the new in a power-on downshift), or the speed phase
    /// ran into T5 that far from synchronism with the car not slowing.
    ShiftFlare,
    /// Two gears engaged: the output decelerates with the brake off as only a tie-up makes it,
    /// or a shift's turbine never left the old gear while the car slowed.
    TieUp,
}

impl Fault {
    /// Every fault, in code order.
    pub const ALL: [Fault; 10] = [
        Fault::TurbineSpeed,
        Fault::OutputSpeed,
        Fault::EngineSpeed,
        Fault::EngineFrameLost,
        Fault::EngineTorque,
        Fault::ThrottleSignal,
        Fault::OilTemp,
        Fault::RatioMismatch,
        Fault::ShiftFlare,
        Fault::TieUp,
    ];

    /// The diagnostic trouble code usually given to this cause.
    pub const fn code(self) -> &'static str {
        match self {
            Fault::TurbineSpeed => "P0715",
            Fault::OutputSpeed => "P0720",
            Fault::EngineSpeed => "P0725",
            Fault::EngineFrameLost => "U0100",
            Fault::EngineTorque => "U0401",
            Fault::ThrottleSignal => "P2135",
            Fault::OilTemp => "P0710",
            Fault::RatioMismatch => "P0730",
            Fault::ShiftFlare => "P0780",
            Fault::TieUp => "P0700",
        }
    }

    /// Short name for logs and reports.
    pub const fn name(self) -> &'static str {
        match self {
            Fault::TurbineSpeed => "turbine speed signal",
            Fault::OutputSpeed => "output speed signal",
            Fault::EngineSpeed => "engine speed signal",
            Fault::EngineFrameLost => "engine frame lost",
            Fault::EngineTorque => "engine torque signal",
            Fault::ThrottleSignal => "pedal signal",
            Fault::OilTemp => "oil temperature signal",
            Fault::RatioMismatch => "gear ratio (element slips)",
            Fault::ShiftFlare => "shift not completed (on-coming without capacity)",
            Fault::TieUp => "tie-up (element will not release)",
        }
    }
}

/// The defined reaction to a fault, visible in the outputs.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum Fallback {
    /// Normal operation.
    None,
    /// Normal operation on a substitute value of the faulty signal.
    Substitute(Fault),
    /// Stay in the present gear, no shifts, on substitute signals, until the signals are
    /// plausible again.
    HoldGear(Fault),
    /// Static limp-home: one gear chosen to avoid the suspect element (and to keep the turbine
    /// below LimpMaxSpd), until restart.
    LimpHome(Fault),
    /// Every element exhausted (neutral) until restart: no gear is safe to hold.
    SafeNeutral(Fault),
}

impl Fallback {
    /// The fault behind the reaction.
    pub const fn fault(self) -> Option<Fault> {
        match self {
            Fallback::None => None,
            Fallback::Substitute(f)
            | Fallback::HoldGear(f)
            | Fallback::LimpHome(f)
            | Fallback::SafeNeutral(f) => Some(f),
        }
    }

    /// How far the reaction goes: the worse one wins when two faults are active.
    pub const fn severity(self) -> u8 {
        match self {
            Fallback::None => 0,
            Fallback::Substitute(_) => 1,
            Fallback::HoldGear(_) => 2,
            Fallback::LimpHome(_) => 3,
            Fallback::SafeNeutral(_) => 4,
        }
    }

    /// The reaction's name for logs and reports.
    pub const fn name(self) -> &'static str {
        match self {
            Fallback::None => "none",
            Fallback::Substitute(_) => "substitute signal",
            Fallback::HoldGear(_) => "hold gear",
            Fallback::LimpHome(_) => "limp-home gear",
            Fallback::SafeNeutral(_) => "safe exhaust (neutral)",
        }
    }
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
