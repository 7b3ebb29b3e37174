//! Replay of a recorded input sequence: the same code on the host and on the target, so that
//! their output checksums can be compared bit for bit.
//!
//! A record is [`RECORD_LEN`] bytes, little-endian: engine, turbine and output speed (rpm),
//! throttle (%), engine torque (N·m), oil temperature (°C) as f32, then selector, brake and
//! gear request (0 = none, else the gear number) and the engine frame's age (ms) as one byte
//! each.

use calibration_map::{crc32, Element, Gear};

use crate::io::{Fallback, Inputs, Outputs, Phase, Selector, ShiftKind, Timeout};

/// Bytes per recorded tick.
pub const RECORD_LEN: usize = 28;

fn f32_at(r: &[u8; RECORD_LEN], at: usize) -> f32 {
    match r.get(at..at.saturating_add(4)) {
        Some(&[a, b, c, d]) => f32::from_le_bytes([a, b, c, d]),
        _ => f32::NAN,
    }
}

fn byte_at(r: &[u8; RECORD_LEN], at: usize) -> u8 {
    r.get(at).copied().unwrap_or(0)
}

/// Decodes one record.
pub fn decode(r: &[u8; RECORD_LEN]) -> Inputs {
    let selector = match byte_at(r, 24) {
        0 => Selector::P,
        1 => Selector::R,
        2 => Selector::N,
        _ => Selector::D,
    };
    let gear_request = match byte_at(r, 26) {
        0 => None,
        n => Gear::forward(n as i8),
    };
    Inputs {
        engine_speed_rpm: f32_at(r, 0),
        turbine_speed_rpm: f32_at(r, 4),
        output_speed_rpm: f32_at(r, 8),
        throttle_pct: f32_at(r, 12),
        engine_torque_nm: f32_at(r, 16),
        oil_temp_degc: f32_at(r, 20),
        selector,
        brake: byte_at(r, 25) != 0,
        engine_frame_age_ms: byte_at(r, 27),
        gear_request,
    }
}

/// Encodes one record (the host writes the sequence with this).
pub fn encode(i: &Inputs) -> [u8; RECORD_LEN] {
    let mut r = [0u8; RECORD_LEN];
    let words = [
        i.engine_speed_rpm,
        i.turbine_speed_rpm,
        i.output_speed_rpm,
        i.throttle_pct,
        i.engine_torque_nm,
        i.oil_temp_degc,
    ];
    for (dst, w) in r.chunks_exact_mut(4).zip(words) {
        dst.copy_from_slice(&w.to_le_bytes());
    }
    let sel = match i.selector {
        Selector::P => 0,
        Selector::R => 1,
        Selector::N => 2,
        Selector::D => 3,
    };
    if let Some(b) = r.get_mut(24) {
        *b = sel;
    }
    if let Some(b) = r.get_mut(25) {
        *b = u8::from(i.brake);
    }
    if let Some(b) = r.get_mut(26) {
        *b = i.gear_request.map_or(0, |g| g.number().unsigned_abs());
    }
    if let Some(b) = r.get_mut(27) {
        *b = i.engine_frame_age_ms;
    }
    r
}

/// The phase as one byte (the checksum's and the PIL link's).
pub const fn phase_code(p: Phase) -> u8 {
    match p {
        Phase::Idle => 0,
        Phase::Fill => 1,
        Phase::Torque => 2,
        Phase::Speed => 3,
        Phase::ShiftEnd => 4,
        Phase::RapidRamp => 5,
    }
}

/// The shift kind as one byte (0: no shift).
pub const fn kind_code(k: Option<ShiftKind>) -> u8 {
    match k {
        None => 0,
        Some(ShiftKind::PowerOnUpshift) => 1,
        Some(ShiftKind::PowerOffUpshift) => 2,
        Some(ShiftKind::PowerOnDownshift) => 3,
        Some(ShiftKind::CoastDownshift) => 4,
        Some(ShiftKind::Garage) => 5,
    }
}

/// The timeout as one byte (0: none).
pub const fn timeout_code(t: Option<Timeout>) -> u8 {
    match t {
        None => 0,
        Some(Timeout::TorquePhase) => 2,
        Some(Timeout::SpeedPhase) => 3,
        Some(Timeout::Shift) => 4,
        Some(Timeout::Garage) => 5,
    }
}

/// The fallback's kind as one byte (its fault apart).
pub const fn fallback_code(f: Fallback) -> u8 {
    match f {
        Fallback::None => 0,
        Fallback::HoldGear(_) => 1,
        Fallback::LimpHome(_) => 2,
        Fallback::Substitute(_) => 3,
        Fallback::SafeNeutral(_) => 4,
    }
}

/// Folds one tick's outputs into a running CRC-32 state: every pressure's bit pattern, the
/// torque reduction, gears, phase, shift kind, timeout and fallback.
pub fn fold(state: u32, o: &Outputs) -> u32 {
    let mut s = state;
    for e in Element::ALL {
        s = crc32::update(s, &o.pressure(e).to_bits().to_le_bytes());
    }
    s = crc32::update(s, &o.torque_reduction_nm.to_bits().to_le_bytes());
    let tags = [
        o.gear.number() as u8,
        o.target_gear.number() as u8,
        phase_code(o.phase),
        kind_code(o.shift.map(|s| s.kind)),
        timeout_code(o.timeout),
        fallback_code(o.fallback),
    ];
    crc32::update(s, &tags)
}

/// Initial checksum state.
pub const CHECKSUM_INIT: u32 = crc32::INIT;

/// Final checksum value.
pub fn finish(state: u32) -> u32 {
    crc32::finish(state)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn records_round_trip() {
        let i = Inputs {
            engine_speed_rpm: 2134.5,
            turbine_speed_rpm: f32::NAN,
            output_speed_rpm: -3.0,
            throttle_pct: 30.0,
            brake: true,
            selector: Selector::R,
            engine_torque_nm: 99.25,
            oil_temp_degc: 61.0,
            engine_frame_age_ms: 37,
            gear_request: Some(Gear::D4),
        };
        let back = decode(&encode(&i));
        assert_eq!(back.engine_speed_rpm, 2134.5);
        assert!(back.turbine_speed_rpm.is_nan());
        assert_eq!(back.selector, Selector::R);
        assert_eq!(back.gear_request, Some(Gear::D4));
        assert!(back.brake);
        assert_eq!(encode(&back), encode(&i));
    }
}
