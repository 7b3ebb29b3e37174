//! `cargo xtask`: the calibration pipeline (values → HEX, A2L, read-back, verify, diff, docs),
//! target builds and QEMU runs of the firmware, and the benchmark report.
//!
//! Only this crate and `host-sim` do I/O; both write every output file atomically (temporary
//! file beside it, then rename), so an error never leaves a partial or clobbered file.

pub mod a2l;
pub mod calib;
pub mod docs;
pub mod firmware;
pub mod hexfile;
