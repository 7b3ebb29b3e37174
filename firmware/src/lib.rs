//! The TCU shift controller: `no_std`, no heap, no panicking paths.
//!
//! # Layers
//! - [`adaptation`]: the shift monitor, the learned offsets (fill time, kiss point, torque gain)
//!   and their flash region.
//! - [`calibration`]: start-up selection of the flashed calibration region (validated exactly as
//!   the tools validate it) or the built-in defaults, with the reason.
//! - [`io`]: the tick's [`Inputs`] and [`Outputs`] and the domain enums (phases, shift kinds,
//!   faults, fallbacks).
//! - [`schedule`]: upshift/downshift lines with hysteresis.
//! - [`shift`]: the one phase machine behind every shift kind (paper Fig. 5 for power-on
//!   upshifts: fill, torque phase, speed phase, shift end, rapid ramp).
//! - [`controller`]: the [`Controller`] struct that owns all state and is stepped every task
//!   period (1 ms or 10 ms; the period is a parameter, never baked into a ramp).
//! - [`diagnosis`]: debounced checks and the fault memory (codes, reactions, freeze frames).
//! - [`filter`]: the first-order low-pass on the measured speeds (micromath's exp for its gain).
//! - [`link`]: the processor-in-the-loop frames (sequence number, CRC-32) and the outputs'
//!   codec, the same on host and target.
//! - [`xcp_pages`]: the calibration region as an XCP slave offers it (reference and working
//!   page, writes checked per parameter), for the host's virtual ECU and the target alike.
//! - [`math`]: helpers that give the same f32 result on the host and on the target.
//!
//! # Contract
//! For any inputs — NaN, negative, absurd — [`Controller::step`] returns pressure commands
//! that are finite and within [0, MaxP] of each element, pressurises only elements of the old
//! and new gear, ends every shift within `ShiftMaxTm`, and shows any fallback in the outputs.
#![no_std]
#![deny(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::panic,
    clippy::indexing_slicing,
    clippy::arithmetic_side_effects
)]

pub mod adaptation;
pub mod calibration;
pub mod controller;
pub mod diagnosis;
pub mod filter;
pub mod io;
pub mod link;
mod log;
pub mod math;
pub mod replay;
pub mod schedule;
pub mod shift;
pub mod xcp_pages;

pub use calibration_map::{Calibration, Element, Gear, Upshift};
pub use controller::Controller;
pub use io::{
    CalSource, Fallback, Fault, Inputs, Outputs, Phase, Selector, ShiftInfo, ShiftKind, Timeout,
};

#[cfg(test)]
mod tests;
