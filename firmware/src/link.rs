//! The processor-in-the-loop link: frames between the host's plant and the target's
//! controller, the same code on both ends.
//!
//! A frame is `[0xA5, kind, seq (u32 LE), len, payload (len bytes), CRC-32 (u32 LE)]`, the CRC
//! over everything before it. Kinds:
//! - [`HELLO`] (target → host, seq 0): where the calibration came from — 0 flash, 1 defaults —
//!   then the region header's layout id and CRC as found, the reason code of a refusal, and
//!   SysTick counts per 1000 instructions (u32);
//! - [`TICK`] (host → target): one tick's inputs as a [`crate::replay`] record;
//! - [`ANSWER`] (target → host, the tick's seq): the tick's outputs ([`encode_outputs`]) and
//!   the SysTick counts the step took;
//! - [`START`] (host → target, seq 0, first of all): the task period (u32 ms) and the gear the
//!   run starts engaged in (i8, 0: neutral);
//! - [`END`] (host → target): stop.
//!
//! Lockstep: the host sends tick `n` only after answer `n − 1`; a frame out of sequence or with
//! a bad CRC ends the run on either side.

use calibration_map::{crc32, Element, Gear};

use crate::io::{Fallback, Fault, Outputs, Phase, ShiftInfo, ShiftKind, Timeout};
use crate::replay;

/// First byte of every frame.
pub const MAGIC: u8 = 0xA5;
pub const HELLO: u8 = 1;
pub const TICK: u8 = 2;
pub const ANSWER: u8 = 3;
pub const END: u8 = 4;
/// Host → target, first: the task period (u32 ms) and the start gear (i8).
pub const START: u8 = 5;
/// Largest payload.
pub const MAX_PAYLOAD: usize = 64;
/// Bytes of a frame around its payload.
pub const OVERHEAD: usize = 11;
/// Bytes of an encoded [`Outputs`].
pub const OUTPUTS_LEN: usize = 36;

/// A frame's parts.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Frame {
    pub kind: u8,
    pub seq: u32,
    pub len: usize,
    pub payload: [u8; MAX_PAYLOAD],
}

impl Frame {
    /// A frame of `kind` and `seq` carrying `payload` (cut to [`MAX_PAYLOAD`]).
    pub fn new(kind: u8, seq: u32, payload: &[u8]) -> Frame {
        let mut p = [0u8; MAX_PAYLOAD];
        let len = payload.len().min(MAX_PAYLOAD);
        for (d, s) in p.iter_mut().zip(payload.iter().take(len)) {
            *d = *s;
        }
        Frame {
            kind,
            seq,
            len,
            payload: p,
        }
    }

    /// The payload's bytes.
    pub fn data(&self) -> &[u8] {
        self.payload.get(..self.len).unwrap_or(&[])
    }

    /// The frame's bytes into `out`; returns how many (0 if `out` is too small).
    pub fn encode(&self, out: &mut [u8]) -> usize {
        let n = self.len.saturating_add(OVERHEAD);
        let Some(buf) = out.get_mut(..n) else {
            return 0;
        };
        let seq = self.seq.to_le_bytes();
        let head = [
            MAGIC,
            self.kind,
            seq[0],
            seq[1],
            seq[2],
            seq[3],
            self.len as u8,
        ];
        let mut k = 0usize;
        for b in head.iter().chain(self.data()) {
            if let Some(slot) = buf.get_mut(k) {
                *slot = *b;
            }
            k = k.saturating_add(1);
        }
        let crc = crc32::finish(crc32::update(crc32::INIT, buf.get(..k).unwrap_or(&[])));
        for b in crc.to_le_bytes() {
            if let Some(slot) = buf.get_mut(k) {
                *slot = b;
            }
            k = k.saturating_add(1);
        }
        n
    }
}

/// Why bytes are not a frame.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum LinkError {
    /// The first byte is not [`MAGIC`].
    Magic(u8),
    /// The length byte is beyond [`MAX_PAYLOAD`].
    Length(u8),
    /// The CRC does not match.
    Crc { stored: u32, computed: u32 },
}

/// Assembles frames from bytes as they arrive.
#[derive(Clone, Debug)]
pub struct Receiver {
    buf: [u8; MAX_PAYLOAD + OVERHEAD],
    have: usize,
}

impl Default for Receiver {
    fn default() -> Self {
        Receiver {
            buf: [0; MAX_PAYLOAD + OVERHEAD],
            have: 0,
        }
    }
}

impl Receiver {
    /// Takes one byte; a whole frame (or why it is not one) when this byte completed it.
    pub fn push(&mut self, b: u8) -> Option<Result<Frame, LinkError>> {
        if self.have == 0 && b != MAGIC {
            return Some(Err(LinkError::Magic(b)));
        }
        if let Some(slot) = self.buf.get_mut(self.have) {
            *slot = b;
        }
        self.have = self.have.saturating_add(1);
        if self.have == 7 {
            let len = self.buf.get(6).copied().unwrap_or(0);
            if usize::from(len) > MAX_PAYLOAD {
                self.have = 0;
                return Some(Err(LinkError::Length(len)));
            }
        }
        let len = usize::from(self.buf.get(6).copied().unwrap_or(0));
        if self.have < 7 || self.have < len.saturating_add(OVERHEAD) {
            return None;
        }
        self.have = 0;
        let body = len.saturating_add(7);
        let computed = crc32::finish(crc32::update(
            crc32::INIT,
            self.buf.get(..body).unwrap_or(&[]),
        ));
        let stored = u32_at(&self.buf, body);
        if stored != computed {
            return Some(Err(LinkError::Crc { stored, computed }));
        }
        Some(Ok(Frame::new(
            self.buf.get(1).copied().unwrap_or(0),
            u32_at(&self.buf, 2),
            self.buf.get(7..body).unwrap_or(&[]),
        )))
    }
}

/// A refusal's reason as one byte for the hello frame (0: none).
pub fn refusal_code(e: &calibration_map::ImageError) -> u8 {
    use calibration_map::ImageError as E;
    match e {
        E::RegionLength { .. } => 1,
        E::BadMagic { .. } => 2,
        E::LayoutMismatch { .. } => 3,
        E::PayloadLength { .. } => 4,
        E::CrcMismatch { .. } => 5,
        E::NotErased { .. } => 6,
        E::NotFinite { .. } => 7,
        E::OutOfRange { .. } => 8,
        E::AxisNotIncreasing { .. } => 9,
        E::Inconsistent { .. } => 10,
    }
}

/// What a refusal code says.
pub const fn refusal_name(code: u8) -> &'static str {
    match code {
        0 => "none",
        1 => "region length",
        2 => "no calibration magic (erased or foreign flash)",
        3 => "built for another parameter table (layout id)",
        4 => "payload length",
        5 => "payload CRC mismatch",
        6 => "flash after the image not erased",
        7 => "a value not finite",
        8 => "a value out of range",
        9 => "an axis not increasing",
        10 => "parameters inconsistent",
        _ => "unknown",
    }
}

/// The hello frame's payload: calibration source, the header's layout id and CRC as found,
/// the refusal's code.
pub fn hello_payload(region: &[u8], source: crate::io::CalSource) -> [u8; 10] {
    let (src, why) = match source {
        crate::io::CalSource::Flash => (0, 0),
        crate::io::CalSource::Defaults(e) => (1, refusal_code(&e)),
    };
    let layout = u32_at(region, 4).to_le_bytes();
    let crc = u32_at(region, 12).to_le_bytes();
    [
        src, layout[0], layout[1], layout[2], layout[3], crc[0], crc[1], crc[2], crc[3], why,
    ]
}

/// A hello payload read back: (from flash, layout id, CRC, refusal code).
pub fn read_hello(p: &[u8]) -> (bool, u32, u32, u8) {
    (
        p.first().copied() == Some(0),
        u32_at(p, 1),
        u32_at(p, 5),
        p.get(9).copied().unwrap_or(0),
    )
}

fn u32_at(b: &[u8], at: usize) -> u32 {
    match b.get(at..at.saturating_add(4)) {
        Some(&[a, b, c, d]) => u32::from_le_bytes([a, b, c, d]),
        _ => 0,
    }
}

fn f32_at(b: &[u8], at: usize) -> f32 {
    f32::from_bits(u32_at(b, at))
}

fn gear_code(g: Gear) -> u8 {
    g.number() as u8
}

fn gear_of(b: u8) -> Gear {
    match b as i8 {
        -1 => Gear::R,
        n => Gear::forward(n).unwrap_or(Gear::N),
    }
}

fn element_code(e: Option<Element>) -> u8 {
    e.map_or(0, |e| (e.index() as u8).saturating_add(1))
}

fn element_of(b: u8) -> Option<Element> {
    Element::ALL.get(usize::from(b).checked_sub(1)?).copied()
}

fn fault_code(f: Fault) -> u8 {
    Fault::ALL
        .iter()
        .position(|x| *x == f)
        .map_or(0, |k| k as u8)
}

fn fault_of(b: u8) -> Fault {
    Fault::ALL
        .get(usize::from(b))
        .copied()
        .unwrap_or(Fault::RatioMismatch)
}

/// A tick's outputs as [`OUTPUTS_LEN`] bytes, every field (floats by their bits).
pub fn encode_outputs(o: &Outputs) -> [u8; OUTPUTS_LEN] {
    let mut r = [0u8; OUTPUTS_LEN];
    let words = [
        o.pressure_bar[0],
        o.pressure_bar[1],
        o.pressure_bar[2],
        o.pressure_bar[3],
        o.pressure_bar[4],
        o.torque_reduction_nm,
    ];
    for (dst, w) in r.chunks_exact_mut(4).zip(words) {
        dst.copy_from_slice(&w.to_bits().to_le_bytes());
    }
    let (from, to, og, oc) = match o.shift {
        None => (0, 0, 0, 0),
        Some(s) => (
            gear_code(s.from),
            gear_code(s.to),
            element_code(s.off_going),
            element_code(s.on_coming),
        ),
    };
    let tags = [
        gear_code(o.gear),
        gear_code(o.target_gear),
        replay::phase_code(o.phase),
        replay::kind_code(o.shift.map(|s| s.kind)),
        from,
        to,
        og,
        oc,
        replay::timeout_code(o.timeout),
        replay::fallback_code(o.fallback),
        o.fallback.fault().map_or(0, fault_code),
    ];
    for (d, t) in r.iter_mut().skip(24).zip(tags) {
        *d = t;
    }
    r
}

/// The outputs [`encode_outputs`] wrote.
pub fn decode_outputs(r: &[u8]) -> Outputs {
    let b = |k: usize| r.get(k).copied().unwrap_or(0);
    let phase = match b(26) {
        1 => Phase::Fill,
        2 => Phase::Torque,
        3 => Phase::Speed,
        4 => Phase::ShiftEnd,
        5 => Phase::RapidRamp,
        _ => Phase::Idle,
    };
    let kind = match b(27) {
        1 => Some(ShiftKind::PowerOnUpshift),
        2 => Some(ShiftKind::PowerOffUpshift),
        3 => Some(ShiftKind::PowerOnDownshift),
        4 => Some(ShiftKind::CoastDownshift),
        5 => Some(ShiftKind::Garage),
        _ => None,
    };
    let shift = kind.map(|kind| ShiftInfo {
        kind,
        from: gear_of(b(28)),
        to: gear_of(b(29)),
        off_going: element_of(b(30)),
        on_coming: element_of(b(31)),
    });
    let timeout = match b(32) {
        2 => Some(Timeout::TorquePhase),
        3 => Some(Timeout::SpeedPhase),
        4 => Some(Timeout::Shift),
        5 => Some(Timeout::Garage),
        _ => None,
    };
    let f = fault_of(b(34));
    let fallback = match b(33) {
        1 => Fallback::HoldGear(f),
        2 => Fallback::LimpHome(f),
        3 => Fallback::Substitute(f),
        4 => Fallback::SafeNeutral(f),
        _ => Fallback::None,
    };
    Outputs {
        pressure_bar: [
            f32_at(r, 0),
            f32_at(r, 4),
            f32_at(r, 8),
            f32_at(r, 12),
            f32_at(r, 16),
        ],
        torque_reduction_nm: f32_at(r, 20),
        gear: gear_of(b(24)),
        target_gear: gear_of(b(25)),
        shift,
        phase,
        timeout,
        fallback,
    }
}

#[cfg(test)]
mod tests {
    extern crate std;
    use super::*;
    use std::vec::Vec;

    fn frame_bytes(f: &Frame) -> Vec<u8> {
        let mut buf = [0u8; MAX_PAYLOAD + OVERHEAD];
        let n = f.encode(&mut buf);
        buf[..n].to_vec()
    }

    #[test]
    fn a_frame_survives_the_link_and_a_flipped_bit_does_not() {
        let f = Frame::new(TICK, 77, &[1, 2, 3, 250]);
        let bytes = frame_bytes(&f);
        assert_eq!(bytes.len(), 4 + OVERHEAD);
        let mut rx = Receiver::default();
        let got: Vec<_> = bytes.iter().filter_map(|b| rx.push(*b)).collect();
        assert_eq!(got, [Ok(f)]);
        for k in 1..bytes.len() {
            let mut bad = bytes.clone();
            bad[k] ^= 0x10;
            let mut rx = Receiver::default();
            let got: Vec<_> = bad.iter().filter_map(|b| rx.push(*b)).collect();
            assert!(
                got.iter().all(|r| r.is_err()) || got.is_empty(),
                "byte {k}: {got:?}"
            );
        }
    }

    #[test]
    fn outputs_round_trip_bit_for_bit() {
        let o = Outputs {
            pressure_bar: [16.0, 0.0, 1.25, f32::from_bits(0x3F80_0001), 0.0],
            torque_reduction_nm: 12.5,
            gear: Gear::D2,
            target_gear: Gear::D3,
            shift: Some(ShiftInfo {
                kind: ShiftKind::PowerOnUpshift,
                from: Gear::D2,
                to: Gear::D3,
                off_going: Some(Element::B1),
                on_coming: Some(Element::C3),
            }),
            phase: Phase::Torque,
            timeout: Some(Timeout::SpeedPhase),
            fallback: Fallback::LimpHome(Fault::ShiftFlare),
        };
        let back = decode_outputs(&encode_outputs(&o));
        assert_eq!(back, o);
        assert_eq!(back.pressure_bar[3].to_bits(), 0x3F80_0001);
        let r = Outputs {
            gear: Gear::R,
            shift: None,
            fallback: Fallback::None,
            ..o
        };
        assert_eq!(decode_outputs(&encode_outputs(&r)), r);
    }
}
