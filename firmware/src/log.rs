//! Event logging: `defmt` when the feature is on, nothing otherwise (host tests run without it).
//! Events are phase transitions, timeouts, fallbacks and refused images.

use crate::io::{Fallback, Fault, Phase, ShiftInfo, Timeout};

#[cfg(feature = "defmt")]
pub fn phase(info: &ShiftInfo, phase: Phase) {
    defmt::info!(
        "shift {} {}->{}: {}",
        info.kind,
        info.from,
        info.to,
        phase.name()
    );
}
#[cfg(not(feature = "defmt"))]
pub fn phase(_info: &ShiftInfo, _phase: Phase) {}

#[cfg(feature = "defmt")]
pub fn timeout(info: &ShiftInfo, t: Timeout) {
    defmt::warn!("shift {}->{}: timeout {}", info.from, info.to, t);
}
#[cfg(not(feature = "defmt"))]
pub fn timeout(_info: &ShiftInfo, _t: Timeout) {}

#[cfg(feature = "defmt")]
pub fn fallback(f: Fallback) {
    defmt::error!("fallback {}", f);
}
#[cfg(not(feature = "defmt"))]
pub fn fallback(_f: Fallback) {}

#[cfg(feature = "defmt")]
pub fn image_refused(e: &calibration_map::ImageError) {
    match e.param() {
        Some(p) => defmt::error!(
            "calibration refused at {=str}{=str}{=str}: running defaults",
            p.item.unit.tag(),
            p.instance_name(),
            p.item.suffix
        ),
        None => defmt::error!("calibration image refused (header/CRC): running defaults"),
    }
}
#[cfg(not(feature = "defmt"))]
pub fn image_refused(_e: &calibration_map::ImageError) {}

#[cfg(feature = "defmt")]
pub fn fault(f: Fault, reaction: Fallback) {
    defmt::error!(
        "fault {=str} ({=str}): {=str}",
        f.code(),
        f.name(),
        reaction.name()
    );
}
#[cfg(not(feature = "defmt"))]
pub fn fault(_f: Fault, _reaction: Fallback) {}
