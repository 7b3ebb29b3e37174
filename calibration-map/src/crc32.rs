//! CRC-32 (IEEE 802.3: reflected polynomial 0xEDB88320, init and final XOR 0xFFFFFFFF), the
//! checksum zlib, PNG and most flash tools compute. Table-driven and `const`.

#[allow(clippy::indexing_slicing)] // const evaluation, i < 256
const fn make_table() -> [u32; 256] {
    let mut table = [0u32; 256];
    let mut i = 0;
    while i < 256 {
        let mut c = i as u32;
        let mut k = 0;
        while k < 8 {
            c = if c & 1 != 0 {
                0xEDB8_8320 ^ (c >> 1)
            } else {
                c >> 1
            };
            k += 1;
        }
        table[i] = c;
        i += 1;
    }
    table
}

const TABLE: [u32; 256] = make_table();

#[allow(clippy::indexing_slicing)] // i < len, and the table index is masked to 0..=255
/// Feeds `bytes` into a running CRC state (start with [`INIT`], finish with [`finish`]).
pub const fn update(mut state: u32, bytes: &[u8]) -> u32 {
    let mut i = 0;
    while i < bytes.len() {
        let idx = ((state ^ bytes[i] as u32) & 0xFF) as usize;
        state = TABLE[idx] ^ (state >> 8);
        i += 1;
    }
    state
}

/// Initial state.
pub const INIT: u32 = 0xFFFF_FFFF;

/// Final XOR.
pub const fn finish(state: u32) -> u32 {
    state ^ 0xFFFF_FFFF
}

/// CRC-32 of `bytes`.
pub const fn crc32(bytes: &[u8]) -> u32 {
    finish(update(INIT, bytes))
}

#[cfg(test)]
mod tests {
    #[test]
    fn standard_check_value() {
        // The catalogued check value of CRC-32/ISO-HDLC.
        assert_eq!(super::crc32(b"123456789"), 0xCBF4_3926);
        assert_eq!(super::crc32(b""), 0);
    }

    #[test]
    fn incremental_equals_one_shot() {
        let s = super::update(super::INIT, b"12345");
        let s = super::update(s, b"6789");
        assert_eq!(super::finish(s), 0xCBF4_3926);
    }
}
