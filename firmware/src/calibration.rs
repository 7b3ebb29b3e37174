//! Choosing the calibration at start-up.
//!
//! The firmware carries the default image in its `.calibration` section (the linker script puts
//! that section at [`calibration_map::CAL_BASE_ADDRESS`]); the region can be reflashed on its
//! own. At start-up the region is validated exactly as the tools validate it; if it is refused,
//! the built-in defaults run and the reason is kept, so a bad flash never runs unchecked values.

use calibration_map::{validate_region, Calibration, CAL_REGION_SIZE};

use crate::io::CalSource;

/// The region as built: header, default payload, erased fill. On the target it lives in
/// `.calibration`; a reflash replaces it in flash, so read the region through its address
/// (volatile), not through this symbol.
#[cfg_attr(target_os = "none", link_section = ".calibration")]
#[used]
pub static DEFAULT_REGION: [u8; CAL_REGION_SIZE] =
    *include_bytes!(concat!(env!("OUT_DIR"), "/default_region.bin"));

/// Validates the region; falls back to the built-in defaults with the reason.
pub fn select(region: &[u8]) -> (Calibration, CalSource) {
    match validate_region(region) {
        Ok(cal) => (cal, CalSource::Flash),
        Err(e) => {
            crate::log::image_refused(&e);
            (Calibration::DEFAULT, CalSource::Defaults(e))
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use calibration_map::ImageError;

    #[test]
    fn the_built_in_region_validates_to_the_defaults() {
        assert_eq!(
            select(&DEFAULT_REGION),
            (Calibration::DEFAULT, CalSource::Flash)
        );
    }

    #[test]
    fn a_bad_region_runs_the_defaults_and_says_why() {
        let mut bad = DEFAULT_REGION;
        bad[40] ^= 0x10;
        let (cal, src) = select(&bad);
        assert_eq!(cal, Calibration::DEFAULT);
        assert!(matches!(
            src,
            CalSource::Defaults(ImageError::CrcMismatch { .. })
        ));
        let (_, src) = select(&[0xFF; CAL_REGION_SIZE]);
        assert!(matches!(
            src,
            CalSource::Defaults(ImageError::BadMagic { .. })
        ));
    }
}
