//! XCP on Ethernet: every packet behind a 4-byte header — LEN (u16 little-endian, the
//! packet's length without the header) and CTR (u16, the sender's counter) — and as many such
//! messages in one UDP datagram as fit.

/// Header length.
pub const HEADER_LEN: usize = 4;

/// Why a datagram's remainder is no message.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FrameError {
    /// Fewer than four bytes left for a header.
    ShortHeader { at: usize },
    /// LEN says more bytes than the datagram holds.
    Truncated { at: usize, len: usize },
    /// LEN is zero: no packet identifier.
    Empty { at: usize },
}

/// The messages of one datagram, in order.
#[derive(Clone, Debug)]
pub struct Messages<'a> {
    rest: &'a [u8],
    at: usize,
    failed: bool,
}

/// Splits a datagram into its messages `(ctr, packet)`; a malformed remainder ends the list
/// with its error (what came before it stands).
pub fn messages(datagram: &[u8]) -> Messages<'_> {
    Messages {
        rest: datagram,
        at: 0,
        failed: false,
    }
}

impl<'a> Iterator for Messages<'a> {
    type Item = Result<(u16, &'a [u8]), FrameError>;

    fn next(&mut self) -> Option<Self::Item> {
        if self.rest.is_empty() || self.failed {
            return None;
        }
        let at = self.at;
        let Some((head, body)) = self.rest.split_first_chunk::<HEADER_LEN>() else {
            self.failed = true;
            return Some(Err(FrameError::ShortHeader { at }));
        };
        let len = usize::from(u16::from_le_bytes([head[0], head[1]]));
        let ctr = u16::from_le_bytes([head[2], head[3]]);
        if len == 0 {
            self.failed = true;
            return Some(Err(FrameError::Empty { at }));
        }
        let Some((packet, rest)) = body.split_at_checked(len) else {
            self.failed = true;
            return Some(Err(FrameError::Truncated { at, len }));
        };
        self.rest = rest;
        self.at = at.saturating_add(HEADER_LEN).saturating_add(len);
        Some(Ok((ctr, packet)))
    }
}

/// Writes one message (header and packet) at the start of `out`; returns its length, or 0 if
/// it does not fit or the packet is longer than LEN can say.
pub fn encode(ctr: u16, packet: &[u8], out: &mut [u8]) -> usize {
    let Ok(len) = u16::try_from(packet.len()) else {
        return 0;
    };
    let total = HEADER_LEN.saturating_add(packet.len());
    let Some(dst) = out.get_mut(..total) else {
        return 0;
    };
    let (head, body) = dst.split_at_mut(HEADER_LEN);
    head.copy_from_slice(&[
        len.to_le_bytes()[0],
        len.to_le_bytes()[1],
        ctr.to_le_bytes()[0],
        ctr.to_le_bytes()[1],
    ]);
    body.copy_from_slice(packet);
    total
}

#[cfg(test)]
#[allow(clippy::indexing_slicing, clippy::arithmetic_side_effects)]
mod tests {
    use super::*;

    #[test]
    fn a_datagram_carries_several_messages_each_behind_len_and_ctr() {
        let d = [2, 0, 7, 0, 0xFF, 0x00, 1, 0, 8, 0, 0xFD];
        let m: [_; 2] = core::array::from_fn(|_| None);
        let mut it = messages(&d);
        let got = m.map(|_: Option<()>| it.next());
        assert_eq!(got[0], Some(Ok((7, &[0xFF, 0x00][..]))));
        assert_eq!(got[1], Some(Ok((8, &[0xFD][..]))));
        assert_eq!(it.next(), None);
    }

    #[test]
    fn truncated_short_and_empty_messages_end_the_list_with_their_error() {
        let mut it = messages(&[2, 0, 1, 0, 0xFF]);
        assert_eq!(
            it.next(),
            Some(Err(FrameError::Truncated { at: 0, len: 2 }))
        );
        assert_eq!(it.next(), None);
        let mut it = messages(&[1, 0, 1, 0, 0xFD, 9, 9]);
        assert_eq!(it.next(), Some(Ok((1, &[0xFD][..]))));
        assert_eq!(it.next(), Some(Err(FrameError::ShortHeader { at: 5 })));
        let mut it = messages(&[0, 0, 1, 0]);
        assert_eq!(it.next(), Some(Err(FrameError::Empty { at: 0 })));
    }

    #[test]
    fn encode_writes_the_header_and_refuses_what_does_not_fit() {
        let mut out = [0u8; 8];
        assert_eq!(encode(0x0102, &[0xFF, 1, 2], &mut out), 7);
        assert_eq!(out[..7], [3, 0, 2, 1, 0xFF, 1, 2]);
        assert_eq!(encode(1, &[0; 5], &mut out), 0);
    }
}
