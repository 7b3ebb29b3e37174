//! Event logging: `defmt` when the feature is on, nothing otherwise (host tests run without it).
//! Events are phase transitions, timeouts, fallbacks, refused images and what adaptation learned.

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

#[cfg(feature = "defmt")]
pub fn adaptation(s: &crate::adaptation::Step) {
    match (s.upshift, s.skipped) {
        (Some(u), None) => defmt::info!(
            "adapt {=str} band {=usize} load {=usize}: fill {=f32} ms, kiss {=f32} bar, gain {=f32} %, release {=f32} bar",
            u.name(),
            s.band,
            s.load,
            s.fill_time_ms,
            s.kiss_bar,
            s.gain_pct,
            s.release_bar
        ),
        (Some(u), Some(why)) => defmt::info!(
            "adapt {=str}: nothing learned ({=str})",
            u.name(),
            why.name()
        ),
        (None, _) => {}
    }
}
#[cfg(not(feature = "defmt"))]
pub fn adaptation(_s: &crate::adaptation::Step) {}

#[cfg(feature = "defmt")]
pub fn adaptation_reset(r: crate::adaptation::AdaptReset) {
    defmt::warn!(
        "adaptation region not taken ({=str}): offsets zero",
        r.name()
    );
}
#[cfg(not(feature = "defmt"))]
pub fn adaptation_reset(_r: crate::adaptation::AdaptReset) {}
