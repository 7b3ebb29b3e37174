//! Intel HEX files as `cargo xtask calib read/verify` meet them. Decoding never panics; a
//! decoded region re-encodes to a file that decodes to the same bytes; validation of whatever
//! was decoded never panics either.
#![no_main]

use calibration_map::validate_region;
use libfuzzer_sys::fuzz_target;
use xtask::hexfile::{decode, encode};

fuzz_target!(|text: &str| {
    if let Ok(region) = decode(text) {
        assert_eq!(decode(&encode(&region)), Ok(region));
        let _ = validate_region(&region);
    }
});
