//! Validation of raw region bytes: the one check the firmware runs at start-up and the tools run
//! before they write or accept an image.
//!
//! Order: region length, magic, layout id, payload length, CRC, erased tail, then every word of
//! every parameter (finite, in range), then the rules between parameters (axes strictly
//! increasing, downshift lines below upshift lines, kiss below maximum pressure).
//! **Contract:** if [`validate_region`] returns `Ok`, every value of the calibration is finite
//! and inside its declared range, so nothing downstream needs to re-check or can divide by a
//! zero that the table forbids.

use core::fmt;

use crate::desc::{params, word, Kind, Param};
use crate::image::{payload_of, Header, CAL_REGION_SIZE, ERASED, IMAGE_LEN, LAYOUT_ID, MAGIC};
use crate::table::{Calibration, PAYLOAD_LEN};
use crate::{crc32, find};

/// Why an image is refused.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum ImageError {
    /// The region is not [`CAL_REGION_SIZE`] bytes long.
    RegionLength { found: usize },
    /// The first word is not `"SCAL"` (erased or foreign flash).
    BadMagic { found: u32 },
    /// The image was built for another parameter table.
    LayoutMismatch { found: u32, expected: u32 },
    /// The header's payload length is not this table's.
    PayloadLength { found: u32, expected: u32 },
    /// The payload does not match its CRC.
    CrcMismatch { stored: u32, computed: u32 },
    /// A byte after the image is not erased flash.
    NotErased { offset: usize, found: u8 },
    /// A word is NaN or infinite.
    NotFinite {
        param: Param,
        index: usize,
        value: f32,
    },
    /// A word is outside the declared range.
    OutOfRange {
        param: Param,
        index: usize,
        value: f32,
    },
    /// Axis breakpoints must rise strictly.
    AxisNotIncreasing { param: Param, index: usize },
    /// A relation between two parameters does not hold at `index`.
    Inconsistent {
        param: Param,
        other: Param,
        index: usize,
        rule: Rule,
    },
}

/// A rule between parameters.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Rule {
    /// A downshift line must lie at least SchedHystMin below its upshift line.
    DownshiftBelowUpshift,
    /// The kiss pressure must lie below the maximum pressure.
    KissBelowMax,
}

impl fmt::Display for Rule {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Rule::DownshiftBelowUpshift => "must lie at least scmwf_rpm_SchedHystMin below",
            Rule::KissBelowMax => "must be below",
        })
    }
}

impl fmt::Display for ImageError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match *self {
            ImageError::RegionLength { found } => {
                write!(f, "region is {found} bytes, expected {CAL_REGION_SIZE}")
            }
            ImageError::BadMagic { found } => {
                write!(f, "bad magic 0x{found:08X} (expected 0x{MAGIC:08X} \"SCAL\"): not a calibration image")
            }
            ImageError::LayoutMismatch { found, expected } => write!(
                f,
                "layout id 0x{found:08X} does not match this firmware's parameter table 0x{expected:08X}"
            ),
            ImageError::PayloadLength { found, expected } => {
                write!(f, "payload length {found} bytes, expected {expected}")
            }
            ImageError::CrcMismatch { stored, computed } => {
                write!(f, "payload CRC-32 0x{computed:08X} does not match the header's 0x{stored:08X}")
            }
            ImageError::NotErased { offset, found } => write!(
                f,
                "byte 0x{found:02X} at region offset 0x{offset:04X} after the image: expected erased 0x{ERASED:02X}"
            ),
            ImageError::NotFinite { param, index, value } => {
                write!(f, "{}{}: value {value} is not finite", param, Index(param, index))
            }
            ImageError::OutOfRange { param, index, value } => write!(
                f,
                "{}{}: value {value} is outside the allowed range [{}, {}] {}",
                param,
                Index(param, index),
                param.item.min,
                param.item.max,
                param.item.unit.display()
            ),
            ImageError::AxisNotIncreasing { param, index } => write!(
                f,
                "{}[{index}]: axis breakpoints must increase strictly",
                param
            ),
            ImageError::Inconsistent { param, other, index, rule } => {
                write!(f, "{}{} {rule} {}{}", param, Index(param, index), other, Index(other, index))
            }
        }
    }
}

/// Prints `[i]` for multi-word parameters only.
struct Index(Param, usize);
impl fmt::Display for Index {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if self.0.item.len > 1 {
            write!(f, "[{}]", self.1)
        } else {
            Ok(())
        }
    }
}

impl ImageError {
    /// The parameter concerned, if the error is about one.
    pub fn param(&self) -> Option<Param> {
        match *self {
            ImageError::NotFinite { param, .. }
            | ImageError::OutOfRange { param, .. }
            | ImageError::AxisNotIncreasing { param, .. }
            | ImageError::Inconsistent { param, .. } => Some(param),
            _ => None,
        }
    }
}

/// Checks a whole region and returns its calibration.
pub fn validate_region(region: &[u8]) -> Result<Calibration, ImageError> {
    if region.len() != CAL_REGION_SIZE {
        return Err(ImageError::RegionLength {
            found: region.len(),
        });
    }
    let header = Header::read(region).ok_or(ImageError::RegionLength {
        found: region.len(),
    })?;
    if header.magic != MAGIC {
        return Err(ImageError::BadMagic {
            found: header.magic,
        });
    }
    if header.layout_id != LAYOUT_ID {
        return Err(ImageError::LayoutMismatch {
            found: header.layout_id,
            expected: LAYOUT_ID,
        });
    }
    if header.payload_len != PAYLOAD_LEN as u32 {
        return Err(ImageError::PayloadLength {
            found: header.payload_len,
            expected: PAYLOAD_LEN as u32,
        });
    }
    let payload = payload_of(region).ok_or(ImageError::RegionLength {
        found: region.len(),
    })?;
    let computed = crc32::crc32(payload);
    if computed != header.payload_crc {
        return Err(ImageError::CrcMismatch {
            stored: header.payload_crc,
            computed,
        });
    }
    let tail = region.get(IMAGE_LEN..).unwrap_or(&[]);
    if let Some((i, &b)) = tail.iter().enumerate().find(|(_, &b)| b != ERASED) {
        return Err(ImageError::NotErased {
            offset: IMAGE_LEN.saturating_add(i),
            found: b,
        });
    }
    validate_payload(payload)
}

/// Checks payload bytes (values and rules) and returns the calibration.
pub fn validate_payload(payload: &[u8]) -> Result<Calibration, ImageError> {
    if payload.len() != PAYLOAD_LEN {
        return Err(ImageError::PayloadLength {
            found: payload.len() as u32,
            expected: PAYLOAD_LEN as u32,
        });
    }
    for p in params() {
        check_param(payload, p)?;
    }
    check_rules(payload)?;
    Ok(Calibration::decode_unchecked(payload))
}

/// Range and shape checks of one parameter.
pub fn check_param(payload: &[u8], p: Param) -> Result<(), ImageError> {
    let mut prev = f32::NEG_INFINITY;
    for index in 0..p.item.len {
        let value = word(payload, p, index);
        if !value.is_finite() {
            return Err(ImageError::NotFinite {
                param: p,
                index,
                value,
            });
        }
        if value < p.item.min || value > p.item.max {
            return Err(ImageError::OutOfRange {
                param: p,
                index,
                value,
            });
        }
        if p.item.kind == Kind::Axis && value <= prev {
            return Err(ImageError::AxisNotIncreasing { param: p, index });
        }
        prev = value;
    }
    Ok(())
}

/// Schedule line pairs (downshift, upshift) by name: the rule is stated over names so the
/// error can name both parameters.
const LINE_PAIRS: [(&str, &str); 5] = [
    ("scmwf_rpm_D2D1DnLine", "scmwf_rpm_D1D2UpLine"),
    ("scmwf_rpm_D3D2DnLine", "scmwf_rpm_D2D3UpLine"),
    ("scmwf_rpm_D4D3DnLine", "scmwf_rpm_D3D4UpLine"),
    ("scmwf_rpm_D5D4DnLine", "scmwf_rpm_D4D5UpLine"),
    ("scmwf_rpm_D6D5DnLine", "scmwf_rpm_D5D6UpLine"),
];

fn check_rules(payload: &[u8]) -> Result<(), ImageError> {
    if let Some(hyst) = find("scmwf_rpm_SchedHystMin") {
        let gap = word(payload, hyst, 0);
        for (dn, up) in LINE_PAIRS {
            let (Some(dn), Some(up)) = (find(dn), find(up)) else {
                continue;
            };
            for index in 0..dn.item.len.min(up.item.len) {
                if word(payload, dn, index) + gap > word(payload, up, index) {
                    return Err(ImageError::Inconsistent {
                        param: dn,
                        other: up,
                        index,
                        rule: Rule::DownshiftBelowUpshift,
                    });
                }
            }
        }
    }
    for p in params().filter(|p| p.item.suffix == "KissP") {
        let max = params().find(|q| {
            q.item.suffix == "MaxP" && q.group.field == p.group.field && q.instance == p.instance
        });
        if let Some(max) = max {
            if word(payload, p, 0) >= word(payload, max, 0) {
                return Err(ImageError::Inconsistent {
                    param: p,
                    other: max,
                    index: 0,
                    rule: Rule::KissBelowMax,
                });
            }
        }
    }
    Ok(())
}
