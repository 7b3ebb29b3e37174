//! `cargo xtask`: the calibration pipeline (values → HEX, A2L, read-back, verify, diff, docs),
//! target builds and QEMU runs of the firmware, the benchmark report, and the long runs of
//! properties and fuzz targets.
//!
//! Only this crate and `host-sim` do I/O; both write their outputs all or none
//! (`host_sim::outfile::Outputs`), so an error never leaves a partial or clobbered file.

pub mod a2l;
pub mod calib;
pub mod docs;
pub mod firmware;
/// Intel HEX, shared with host-sim (which writes adaptation images).
pub use host_sim::hexfile;
pub mod long_runs;
pub mod pil;
