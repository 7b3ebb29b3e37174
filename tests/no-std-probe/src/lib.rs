//! A `#![no_std]` static library with its own `#[panic_handler]`: if std comes in through any
//! dependency of `firmware` or `calibration-map`, std's panic handler collides with this one
//! and the build fails ("duplicate lang item").
#![no_std]

#[cfg(feature = "leak-std")]
extern crate std;

use firmware::{CalSource, Calibration, Controller, Inputs};

/// Keeps the controller and the image validation in the library.
#[no_mangle]
pub extern "C" fn probe_step(region: *const u8, len: usize) -> f32 {
    let region = if region.is_null() {
        &[][..]
    } else {
        // SAFETY: the caller passes a readable buffer of `len` bytes (probe only).
        unsafe { core::slice::from_raw_parts(region, len) }
    };
    let mut c = Controller::from_region(region, 10);
    let _ = CalSource::Flash;
    let _ = Calibration::DEFAULT;
    c.step(&Inputs::default()).pressure_bar[0]
}

#[panic_handler]
fn panic(_: &core::panic::PanicInfo) -> ! {
    loop {}
}
