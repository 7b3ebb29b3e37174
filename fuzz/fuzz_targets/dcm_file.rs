//! DCM files as `calib hex --values F.dcm` and `host-sim --values F.dcm` meet them (a file
//! another tool wrote). Parsing never panics, and a file it accepts always makes an image the
//! firmware accepts.
#![no_main]

use calibration_map::{dcm, encode_region, validate_region};
use libfuzzer_sys::fuzz_target;

fuzz_target!(|text: &str| {
    if let Ok(cal) = dcm::parse("fuzz.dcm", text) {
        assert!(validate_region(&encode_region(&cal)).is_ok());
    }
});
