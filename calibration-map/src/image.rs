//! The calibration region: **API Boundary** between the tools that write images and the
//! firmware that runs them.
//!
//! ```text
//! CAL_BASE_ADDRESS ──► +0   magic        u32 LE  "SCAL"
//!                      +4   layout id    u32 LE  CRC-32 over the parameter table
//!                      +8   payload len  u32 LE  = PAYLOAD_LEN
//!                      +12  payload CRC  u32 LE  CRC-32 of the payload bytes
//!                      +16  payload      repr(C) Calibration, f32 little-endian
//!                      …    0xFF         erased flash up to CAL_REGION_SIZE
//! ```
//! The region is flashed on its own; the rest of flash never changes when calibration does.
//! Memory map (shared by a TM4C123-class Cortex-M4F and QEMU's `mps2-an386`): flash from
//! 0x0000_0000, the last 4 KiB of the first 256 KiB hold calibration, RAM at 0x2000_0000. The
//! controller's learned offsets live apart, in one data-flash sector at [`ADAPT_BASE_ADDRESS`]
//! (their layout: `firmware::adaptation`).

use crate::crc32;
use crate::desc::{params, GroupDesc, Kind};
use crate::table::{Calibration, GROUPS, PAYLOAD_LEN};

/// Flash address of the calibration region (the linker script is generated from this).
pub const CAL_BASE_ADDRESS: u32 = 0x0003_F000;
/// Size of the calibration region in bytes (one 4 KiB erase block's worth).
pub const CAL_REGION_SIZE: usize = 0x1000;
/// Address of the adaptation region: one sector of data flash (an S32K1's FlexNVM starts
/// here), apart from program flash and the calibration — the only flash the controller
/// itself writes (its learned offsets, at the end of a drive cycle), so that a calibration
/// flash never erases what the unit learned and a learning write never touches calibration.
pub const ADAPT_BASE_ADDRESS: u32 = 0x1000_0000;
/// Size of the adaptation region in bytes (one 2 KiB data-flash sector).
pub const ADAPT_REGION_SIZE: usize = 0x800;
/// Start of application flash.
pub const FLASH_BASE_ADDRESS: u32 = 0x0000_0000;
/// Application flash below the calibration region.
pub const APP_FLASH_SIZE: usize = CAL_BASE_ADDRESS as usize;
/// Start and size of RAM.
pub const RAM_BASE_ADDRESS: u32 = 0x2000_0000;
pub const RAM_SIZE: usize = 32 * 1024;

/// `"SCAL"` read as a little-endian u32.
pub const MAGIC: u32 = u32::from_le_bytes(*b"SCAL");
/// Header length in bytes.
pub const HEADER_LEN: usize = 16;
/// Header plus payload.
pub const IMAGE_LEN: usize = HEADER_LEN + PAYLOAD_LEN;
/// Value of erased flash.
pub const ERASED: u8 = 0xFF;

const _: () = assert!(
    IMAGE_LEN <= CAL_REGION_SIZE,
    "calibration does not fit its region"
);
const _: () = assert!(PAYLOAD_LEN % 4 == 0);

const fn hash_str(state: u32, s: &str) -> u32 {
    // Length first, so that ("ab","c") and ("a","bc") differ.
    crc32::update(
        crc32::update(state, &(s.len() as u32).to_le_bytes()),
        s.as_bytes(),
    )
}

const fn hash_u32(state: u32, v: u32) -> u32 {
    crc32::update(state, &v.to_le_bytes())
}

#[allow(clippy::indexing_slicing)] // loop indices stay below the lengths
const fn hash_group(mut h: u32, g: &GroupDesc) -> u32 {
    h = hash_str(h, g.field);
    h = hash_u32(h, g.offset as u32);
    h = hash_u32(h, g.stride as u32);
    let mut i = 0;
    while i < g.instances.len() {
        h = hash_str(h, g.instances[i]);
        i += 1;
    }
    let mut k = 0;
    while k < g.items.len() {
        let it = &g.items[k];
        h = hash_str(h, it.suffix);
        h = hash_str(h, it.unit.tag());
        h = match it.kind {
            Kind::Value => hash_u32(h, 0),
            Kind::Axis => hash_u32(h, 1),
            Kind::Curve { axis } => hash_str(hash_u32(h, 2), axis),
        };
        h = hash_u32(h, it.len as u32);
        h = hash_u32(h, it.offset as u32);
        h = hash_u32(h, it.min.to_bits());
        h = hash_u32(h, it.max.to_bits());
        k += 1;
    }
    h
}

/// The layout id of a parameter table (see [`LAYOUT_ID`]).
#[allow(clippy::indexing_slicing)] // loop indices stay below the lengths
pub const fn layout_id_of(groups: &[GroupDesc], payload_len: usize) -> u32 {
    let mut h = hash_u32(crc32::INIT, HEADER_LEN as u32);
    h = hash_u32(h, payload_len as u32);
    let mut g = 0;
    while g < groups.len() {
        h = hash_group(h, &groups[g]);
        g += 1;
    }
    crc32::finish(h)
}

/// Identifies the parameter table: names, units, kinds, sizes, offsets and ranges. Any change
/// to the table changes it, so an image built for another table is refused.
pub const LAYOUT_ID: u32 = layout_id_of(GROUPS, PAYLOAD_LEN);

/// The decoded header.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Header {
    pub magic: u32,
    pub layout_id: u32,
    pub payload_len: u32,
    pub payload_crc: u32,
}

impl Header {
    /// Reads the header from the start of a region (None if shorter than a header).
    pub fn read(region: &[u8]) -> Option<Header> {
        let word = |at: usize| -> Option<u32> {
            match region.get(at..at.checked_add(4)?) {
                Some(&[a, b, c, d]) => Some(u32::from_le_bytes([a, b, c, d])),
                _ => None,
            }
        };
        Some(Header {
            magic: word(0)?,
            layout_id: word(4)?,
            payload_len: word(8)?,
            payload_crc: word(12)?,
        })
    }

    fn write(&self, out: &mut [u8; HEADER_LEN]) {
        let words = [
            self.magic,
            self.layout_id,
            self.payload_len,
            self.payload_crc,
        ];
        for (dst, w) in out.chunks_exact_mut(4).zip(words) {
            dst.copy_from_slice(&w.to_le_bytes());
        }
    }
}

/// A whole region's bytes.
pub type Region = [u8; CAL_REGION_SIZE];

/// Encodes a calibration into a region: header, payload, erased fill. Does not check ranges;
/// tools validate before they write (see [`crate::validate::validate_region`]).
pub fn encode_region(cal: &Calibration) -> Region {
    let mut payload = [0u8; PAYLOAD_LEN];
    cal.encode(&mut payload);
    region_from_payload(&payload)
}

/// Wraps payload bytes into a region with a fresh header.
pub fn region_from_payload(payload: &[u8; PAYLOAD_LEN]) -> Region {
    let mut region = [ERASED; CAL_REGION_SIZE];
    let header = Header {
        magic: MAGIC,
        layout_id: LAYOUT_ID,
        payload_len: PAYLOAD_LEN as u32,
        payload_crc: crc32::crc32(payload),
    };
    let mut h = [0u8; HEADER_LEN];
    header.write(&mut h);
    if let Some(dst) = region.get_mut(..HEADER_LEN) {
        dst.copy_from_slice(&h);
    }
    if let Some(dst) = region.get_mut(HEADER_LEN..IMAGE_LEN) {
        dst.copy_from_slice(payload);
    }
    region
}

/// The payload part of a region, if the region is long enough.
pub fn payload_of(region: &[u8]) -> Option<&[u8]> {
    region.get(HEADER_LEN..IMAGE_LEN)
}

/// Address in flash of a payload byte offset.
pub const fn payload_address(offset: usize) -> u32 {
    CAL_BASE_ADDRESS + (HEADER_LEN + offset) as u32
}

/// Number of parameters in the table.
pub fn param_count() -> usize {
    params().count()
}
