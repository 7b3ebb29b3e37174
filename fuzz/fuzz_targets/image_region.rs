//! Flash regions as the firmware meets them at start-up: any bytes, any length. Validation
//! never panics, and whatever it accepts encodes back to the very same region — the firmware
//! never runs on a calibration other than the one flashed.
#![no_main]

use calibration_map::{encode_region, validate_region};
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    if let Ok(cal) = validate_region(data) {
        assert_eq!(&encode_region(&cal)[..], data);
    }
});
