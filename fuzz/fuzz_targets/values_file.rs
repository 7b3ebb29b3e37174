//! Values files as `calib hex`, `host-sim --values` and `optimize` meet them. Parsing never
//! panics, and a file it accepts always makes an image the firmware accepts: the tools never
//! hand over a calibration the controller would refuse.
#![no_main]

use calibration_map::{encode_region, validate_region, values};
use libfuzzer_sys::fuzz_target;

fuzz_target!(|text: &str| {
    if let Ok(cal) = values::parse("fuzz.toml", text) {
        assert!(validate_region(&encode_region(&cal)).is_ok());
    }
});
