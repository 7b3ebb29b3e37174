//! A `no_std`, heap-free XCP slave (ASAM MCD-1 XCP 1.x): what CANape, INCA or pyxcp talk to
//! when they calibrate and measure a running ECU.
//!
//! # Layers
//! - [`eth`]: XCP on Ethernet (UDP/TCP) framing — each packet behind a LEN/CTR header, any
//!   number of packets in one datagram.
//! - [`codes`]: command codes, error codes and checksum types as the standard numbers them.
//! - [`daq`]: dynamic DAQ — lists, ODTs and entries allocated by the master, sampled at an
//!   event into DTOs.
//! - [`slave`]: the command processor: a [`slave::Slave`] answers one command packet (CTO)
//!   at a time, over a [`slave::Target`] that gives memory access and calibration pages.
//!
//! # Contract
//! No allocation, no panicking path (same lints as `firmware`): for any bytes in — garbage,
//! truncated packets, packets of another master — the slave answers what the standard
//! defines (a positive response, an error packet, or nothing while not connected) within
//! bounded work; every buffer is a fixed array of [`slave::MAX_CTO`] bytes.
//!
#![no_std]
#![deny(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::panic,
    clippy::indexing_slicing,
    clippy::arithmetic_side_effects
)]

pub mod codes;
pub mod daq;
pub mod eth;
pub mod slave;

pub use slave::{MemError, Slave, Target};
