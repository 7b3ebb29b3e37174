//! Flash regions as Intel HEX (I32HEX): extended linear address records wherever the upper 16
//! address bits change, 32-byte data records, one end-of-file record. The calibration region
//! ([`encode`], [`decode`]) and the adaptation region ([`encode_at`], [`decode_at`] with its
//! address) are written and read the same way.
//!
//! Reading accepts any record size, extended segment or linear addressing and any order, but
//! refuses data outside the region and conflicting duplicates; bytes a file omits read as
//! erased flash (0xFF), which is what a flasher leaves after erasing the region.

use std::collections::BTreeMap;
use std::fmt;

use calibration_map::image::{Region, ERASED};
use calibration_map::{CAL_BASE_ADDRESS, CAL_REGION_SIZE};
use ihex::Record;

const RECORD_BYTES: usize = 32;

/// Encodes a whole calibration region at [`CAL_BASE_ADDRESS`].
pub fn encode(region: &Region) -> String {
    encode_at(CAL_BASE_ADDRESS, region)
}

/// Encodes `region` at flash address `base`.
pub fn encode_at(base: u32, region: &[u8]) -> String {
    let mut records = Vec::new();
    let mut upper: Option<u16> = None;
    let mut offset = 0usize;
    while offset < region.len() {
        let addr = base as usize + offset;
        let hi = (addr >> 16) as u16;
        if upper != Some(hi) {
            records.push(Record::ExtendedLinearAddress(hi));
            upper = Some(hi);
        }
        // A record must not cross a 64 KiB boundary: its offset field is 16 bits.
        let to_boundary = 0x1_0000 - (addr & 0xFFFF);
        let n = RECORD_BYTES.min(region.len() - offset).min(to_boundary);
        records.push(Record::Data {
            offset: (addr & 0xFFFF) as u16,
            value: region[offset..offset + n].to_vec(),
        });
        offset += n;
    }
    records.push(Record::EndOfFile);
    match ihex::create_object_file_representation(&records) {
        Ok(s) => s + "\n",
        // Every record above is well-formed (≤ 255 bytes, one EOF, last).
        Err(e) => unreachable!("ihex writer refused generated records: {e}"),
    }
}

/// Why a HEX file cannot be read as a region.
#[derive(Debug, PartialEq)]
pub enum HexError {
    Syntax {
        line: usize,
        message: String,
    },
    /// Data outside the region `base..=end`.
    OutsideRegion {
        line: usize,
        address: u32,
        base: u32,
        end: u32,
    },
    Conflict {
        line: usize,
        address: u32,
    },
    NoEndOfFile,
    AfterEndOfFile {
        line: usize,
    },
}

impl fmt::Display for HexError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            HexError::Syntax { line, message } => write!(f, "line {line}: not an Intel HEX record: {message}"),
            HexError::OutsideRegion { line, address, base, end } => write!(
                f,
                "line {line}: data at 0x{address:08X} lies outside the {} region 0x{base:08X}..=0x{end:08X}",
                if *base == CAL_BASE_ADDRESS { "calibration" } else { "flash" }
            ),
            HexError::Conflict { line, address } => {
                write!(f, "line {line}: address 0x{address:08X} is written twice with different data")
            }
            HexError::NoEndOfFile => write!(f, "no end-of-file record: the file is truncated"),
            HexError::AfterEndOfFile { line } => write!(f, "line {line}: records after the end-of-file record"),
        }
    }
}

impl std::error::Error for HexError {}

/// Decodes a HEX file into calibration region bytes (no image validation: see
/// `validate_region`).
pub fn decode(text: &str) -> Result<Region, HexError> {
    let bytes = decode_at(text, CAL_BASE_ADDRESS, CAL_REGION_SIZE)?;
    let mut region = [ERASED; CAL_REGION_SIZE];
    region.copy_from_slice(&bytes);
    Ok(region)
}

/// Decodes a HEX file into the `size` bytes of the region at `base`.
pub fn decode_at(text: &str, base_address: u32, size: usize) -> Result<Vec<u8>, HexError> {
    let end = base_address.wrapping_add(size.saturating_sub(1) as u32);
    let mut bytes: BTreeMap<u32, u8> = BTreeMap::new();
    let mut base: u32 = 0;
    let mut eof = false;
    for (i, raw) in text.lines().enumerate() {
        let line = i + 1;
        let raw = raw.trim();
        if raw.is_empty() {
            continue;
        }
        if eof {
            return Err(HexError::AfterEndOfFile { line });
        }
        let record = raw.parse::<Record>().map_err(|e| HexError::Syntax {
            line,
            message: e.to_string(),
        })?;
        match record {
            Record::Data { offset, value } => {
                for (k, b) in value.iter().enumerate() {
                    let address = base.wrapping_add(u32::from(offset)).wrapping_add(k as u32);
                    let inside =
                        address >= base_address && ((address - base_address) as usize) < size;
                    if !inside {
                        return Err(HexError::OutsideRegion {
                            line,
                            address,
                            base: base_address,
                            end,
                        });
                    }
                    if let Some(old) = bytes.insert(address, *b) {
                        if old != *b {
                            return Err(HexError::Conflict { line, address });
                        }
                    }
                }
            }
            Record::ExtendedLinearAddress(hi) => base = u32::from(hi) << 16,
            Record::ExtendedSegmentAddress(seg) => base = u32::from(seg) << 4,
            Record::StartLinearAddress(_) | Record::StartSegmentAddress { .. } => {}
            Record::EndOfFile => eof = true,
        }
    }
    if !eof {
        return Err(HexError::NoEndOfFile);
    }
    let mut region = vec![ERASED; size];
    for (address, b) in bytes {
        region[(address - base_address) as usize] = b;
    }
    Ok(region)
}

#[cfg(test)]
mod tests {
    use super::*;
    use calibration_map::{encode_region, Calibration};

    #[test]
    fn encode_then_decode_is_identity() {
        let region = encode_region(&Calibration::DEFAULT);
        let text = encode(&region);
        assert!(text.starts_with(":020000040003F7"), "{}", &text[..40]);
        assert!(text.trim_end().ends_with(":00000001FF"));
        assert_eq!(decode(&text), Ok(region));
    }

    #[test]
    fn omitted_bytes_read_as_erased() {
        let region = encode_region(&Calibration::DEFAULT);
        let text = encode(&region);
        // Drop every all-0xFF data record, as fill-stripping tools do.
        let stripped: String = text
            .lines()
            .filter(|l| {
                !(l.len() > 9 && &l[7..9] == "00" && l[9..l.len() - 2].chars().all(|c| c == 'F'))
            })
            .map(|l| format!("{l}\n"))
            .collect();
        assert!(stripped.len() < text.len());
        assert_eq!(decode(&stripped), Ok(region));
    }

    #[test]
    fn foreign_and_broken_files_are_refused() {
        assert_eq!(
            decode(":020000040003F7\n:04F00000DEADBEEFD4\n"),
            Err(HexError::NoEndOfFile)
        );
        assert!(matches!(
            decode(":0400000001020304F2\n:00000001FF\n"),
            Err(HexError::OutsideRegion {
                line: 1,
                address: 0,
                ..
            })
        ));
        assert!(matches!(decode(":020000040003F7\n:04F00000DEADBEEFD4\n:04F00000DEADBEEFD4\n:04F00000DEADBEEED5\n:00000001FF\n"), Err(HexError::Conflict { line: 4, .. })));
        assert!(matches!(
            decode(":0400000001020304F3\n:00000001FF\n"),
            Err(HexError::Syntax { line: 1, .. })
        ));
        assert!(matches!(
            decode(":00000001FF\n:00000001FF\n"),
            Err(HexError::AfterEndOfFile { line: 2 })
        ));
    }

    #[test]
    fn a_region_elsewhere_round_trips_at_its_own_address() {
        let bytes: Vec<u8> = (0..300u32).map(|x| (x * 7) as u8).collect();
        let text = encode_at(0x1000_0000, &bytes);
        assert!(text.starts_with(":020000041000EA"), "{}", &text[..40]);
        assert_eq!(decode_at(&text, 0x1000_0000, 300), Ok(bytes));
        // The same file is not a calibration image.
        assert!(matches!(decode(&text), Err(HexError::OutsideRegion { .. })));
    }

    mod props {
        use super::*;
        use proptest::prelude::*;

        proptest! {
            /// Any region survives encode → decode; the fuzz target `hex_file` drives decoding
            /// with arbitrary text.
            #[test]
            fn any_region_round_trips(bytes in proptest::collection::vec(any::<u8>(), CAL_REGION_SIZE)) {
                let mut region = [ERASED; CAL_REGION_SIZE];
                region.copy_from_slice(&bytes);
                prop_assert_eq!(decode(&encode(&region)), Ok(region));
            }

            /// Mangled files (bytes of a real one replaced or lines dropped) never panic; what
            /// still decodes re-encodes to itself.
            #[test]
            fn mangled_files_are_refused_or_round_trip(
                edits in proptest::collection::vec((any::<usize>(), any::<char>()), 0..8),
                drop_line in any::<usize>(),
            ) {
                let mut text: Vec<char> = encode(&encode_region(&Calibration::DEFAULT)).chars().collect();
                for (at, c) in edits {
                    let k = at % text.len();
                    text[k] = c;
                }
                let text: String = text.into_iter().collect();
                let lines: Vec<&str> = text.lines().collect();
                let k = drop_line % (lines.len() + 1);
                let text: String = lines
                    .iter()
                    .enumerate()
                    .filter(|(i, _)| *i != k)
                    .map(|(_, l)| format!("{l}\n"))
                    .collect();
                if let Ok(region) = decode(&text) {
                    prop_assert_eq!(decode(&encode(&region)), Ok(region));
                }
            }
        }
    }
}
