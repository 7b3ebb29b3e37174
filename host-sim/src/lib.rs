//! Host side of the shift-calibration toolchain.
//!
//! - [`plant`]: the physical six-speed automatic powertrain.
//! - [`sensors`]: the TCU's view of the plant; [`faults`]: what breaks in it.
//! - [`scenario`]: runs as data (TOML or built in).
//! - [`mil`]: the firmware controller and the plant in one loop.
//! - [`evaluate`]: objective shift-quality indicators (paper Table 5) and batch scores.
//! - [`ahp`]: analytic hierarchy process weights and consistency.
//! - [`report`], [`outfile`]: tables, JSON, CSV; atomic output files.
pub mod ahp;
pub mod batch;
pub mod bench;
pub mod campaign_report;
pub mod cli;
pub mod cli_search;
pub mod evaluate;
pub mod fault_matrix;
pub mod faults;
pub mod hexfile;
pub mod limits;
pub mod mdf;
pub mod mil;
pub mod outfile;
pub mod plan;
pub mod plant;
pub mod plot;
pub mod report;
pub mod scenario;
pub mod search;
pub mod sensors;
pub mod xcp_ecu;
