//! The command processor: one command packet (CTO) in, its response out.
//!
//! The slave keeps only what the protocol needs between commands: whether a master is
//! connected, the memory transfer address (MTA) and its own message counter. Memory, pages and
//! identification are the [`Target`]'s: the slave checks lengths and syntax, the target checks
//! addresses, ranges and write protection, and both answer with the standard's error codes.

use crate::codes::*;
use crate::daq::{Daq, Event};
use crate::eth;

/// Largest command or response packet (bytes): XCP on Ethernet allows up to 255.
pub const MAX_CTO: usize = 255;
/// Largest data packet the slave sends (bytes), announced at CONNECT.
pub const MAX_DTO: u16 = 1024;
/// Largest block BUILD_CHECKSUM sums (bytes): the work per command stays bounded.
pub const MAX_CHECKSUM_BLOCK: u32 = 1 << 20;
/// Chunk BUILD_CHECKSUM reads at a time (bytes).
const CHECKSUM_CHUNK: usize = 64;
/// Protocol and transport layer versions announced at CONNECT (1.x).
pub const PROTOCOL_LAYER_VERSION: u8 = 1;
pub const TRANSPORT_LAYER_VERSION: u8 = 1;
/// COMM_MODE_BASIC: Intel byte order, byte granularity, no slave block mode, GET_COMM_MODE_INFO
/// available (OPTIONAL bit).
const COMM_MODE_BASIC: u8 = 0x80;

/// Why a memory access was refused, as the target sees it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum MemError {
    /// Outside any memory the target gives access to, or a value a checked write refuses.
    OutOfRange,
    /// Read-only memory (the reference page, flash).
    WriteProtected,
    /// Not accessible now.
    AccessDenied,
}

impl MemError {
    pub const fn code(self) -> u8 {
        match self {
            MemError::OutOfRange => ERR_OUT_OF_RANGE,
            MemError::WriteProtected => ERR_WRITE_PROTECTED,
            MemError::AccessDenied => ERR_ACCESS_DENIED,
        }
    }
}

/// A calibration segment: its address, length and number of pages.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Segment {
    pub address: u32,
    pub length: u32,
    pub pages: u8,
}

/// What the slave reaches through: memory, identification, calibration pages.
pub trait Target {
    /// Reads `out.len()` bytes at `address` (with its extension) as the master sees memory now
    /// (through the page selected for XCP access).
    fn read(&mut self, address: u32, ext: u8, out: &mut [u8]) -> Result<(), MemError>;
    /// Writes `data` at `address`; the target decides what may be written and checks it.
    fn write(&mut self, address: u32, ext: u8, data: &[u8]) -> Result<(), MemError>;
    /// The identification of GET_ID's `kind` ([`ID_ASAM_MC2_FILENAME`]: the A2L's name).
    fn id(&self, kind: u8) -> &[u8];
    /// Calibration segment `n`, if there is one.
    fn segment(&self, n: u8) -> Option<Segment>;
    /// Number of segments.
    fn segments(&self) -> u8;
    /// Page properties (GET_PAGE_INFO), `None` for a page that does not exist.
    fn page_properties(&self, segment: u8, page: u8) -> Option<u8>;
    /// Selects `page` of `segment` for the ECU and/or XCP access (`mode` bits).
    fn set_page(&mut self, mode: u8, segment: u8, page: u8) -> Result<(), u8>;
    /// The page selected for the ECU (`CAL_PAGE_ECU`) or XCP (`CAL_PAGE_XCP`) access.
    fn page(&self, mode: u8, segment: u8) -> Result<u8, u8>;
    /// Copies a page over another.
    fn copy_page(&mut self, from: (u8, u8), to: (u8, u8)) -> Result<(), u8>;
}

/// The slave's session state.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Slave {
    connected: bool,
    mta: u32,
    mta_ext: u8,
    /// Counter of the messages the slave sends (XCP on Ethernet's CTR).
    tx_ctr: u16,
    daq: Daq,
    events: &'static [Event],
    /// The slave's clock (µs), as its timestamps and GET_DAQ_CLOCK give it.
    clock_us: u32,
}

impl Default for Slave {
    fn default() -> Slave {
        Slave::new(&[])
    }
}

/// A response being built in a CTO buffer.
struct Res<'a> {
    buf: &'a mut [u8; MAX_CTO],
    len: usize,
}

impl Res<'_> {
    fn push(&mut self, bytes: &[u8]) {
        let end = self.len.saturating_add(bytes.len());
        if let Some(dst) = self.buf.get_mut(self.len..end) {
            dst.copy_from_slice(bytes);
            self.len = end;
        }
    }
}

/// A command's fields: little-endian (the byte order CONNECT announces), 0 past its end (the
/// callers check the length first).
pub(crate) fn u16_at(cmd: &[u8], at: usize) -> u16 {
    match cmd.get(at..at.saturating_add(2)) {
        Some([a, b]) => u16::from_le_bytes([*a, *b]),
        _ => 0,
    }
}

pub(crate) fn u32_at(cmd: &[u8], at: usize) -> u32 {
    match cmd.get(at..at.saturating_add(4)) {
        Some([a, b, c, d]) => u32::from_le_bytes([*a, *b, *c, *d]),
        _ => 0,
    }
}

pub(crate) fn byte(cmd: &[u8], at: usize) -> u8 {
    cmd.get(at).copied().unwrap_or(0)
}

impl Slave {
    /// A slave whose DAQ lists may be assigned to `events`.
    pub fn new(events: &'static [Event]) -> Slave {
        Slave {
            connected: false,
            mta: 0,
            mta_ext: 0,
            tx_ctr: 0,
            daq: Daq::default(),
            events,
            clock_us: 0,
        }
    }

    /// Sets the slave's clock (µs): the timestamp of the next samples.
    pub fn set_clock_us(&mut self, us: u32) {
        self.clock_us = us;
    }

    /// Whether any DAQ list is running.
    pub fn daq_running(&self) -> bool {
        self.daq.running()
    }

    /// An occurrence of `event`: every running DAQ list assigned to it is sampled through the
    /// target, its DTOs framed into `out` (one datagram); returns the bytes written.
    pub fn daq_event<T: Target>(&mut self, t: &mut T, event: u16, out: &mut [u8]) -> usize {
        if !self.connected {
            return 0;
        }
        let mut written = 0usize;
        let ctr = &mut self.tx_ctr;
        self.daq.sample(
            event,
            self.clock_us,
            &mut |a, e, b| t.read(a, e, b).is_ok(),
            &mut |dto| {
                if let Some(dst) = out.get_mut(written..) {
                    let k = eth::encode(*ctr, dto, dst);
                    if k > 0 {
                        *ctr = ctr.wrapping_add(1);
                        written = written.saturating_add(k);
                    }
                }
            },
        );
        written
    }

    pub fn connected(&self) -> bool {
        self.connected
    }

    /// The slave ends the session (e.g. it is shutting down): an EV_SESSION_TERMINATED event
    /// packet framed into `out` for the master, DAQ stopped and freed, disconnected. Returns
    /// the bytes written (0 when no master was connected).
    pub fn terminate_session(&mut self, out: &mut [u8]) -> usize {
        if !self.connected {
            return 0;
        }
        self.connected = false;
        self.daq = Daq::default();
        let k = eth::encode(self.tx_ctr, &[PID_EV, EV_SESSION_TERMINATED], out);
        if k > 0 {
            self.tx_ctr = self.tx_ctr.wrapping_add(1);
        }
        k
    }

    /// The memory transfer address and its extension.
    pub fn mta(&self) -> (u32, u8) {
        (self.mta, self.mta_ext)
    }

    /// Answers every message of a datagram into `out` (each behind its header, the slave's
    /// counter); returns the bytes written. A malformed remainder is dropped (the transport
    /// layer has no answer for it); a command that gets no answer (not connected) adds nothing.
    pub fn datagram<T: Target>(&mut self, t: &mut T, datagram: &[u8], out: &mut [u8]) -> usize {
        let mut written = 0usize;
        for m in eth::messages(datagram) {
            let Ok((_ctr, packet)) = m else { break };
            let mut res = [0u8; MAX_CTO];
            let n = self.command(t, packet, &mut res);
            if n == 0 {
                continue;
            }
            let Some(dst) = out.get_mut(written..) else {
                break;
            };
            let k = eth::encode(self.tx_ctr, res.get(..n).unwrap_or(&[]), dst);
            if k == 0 {
                break;
            }
            self.tx_ctr = self.tx_ctr.wrapping_add(1);
            written = written.saturating_add(k);
        }
        written
    }

    /// Answers one command packet into `res`; returns the response's length (0: no answer).
    pub fn command<T: Target>(&mut self, t: &mut T, cmd: &[u8], res: &mut [u8; MAX_CTO]) -> usize {
        let Some(&code) = cmd.first() else { return 0 };
        if !self.connected && code != CONNECT {
            // The standard: a slave that is not connected answers nothing but CONNECT.
            return 0;
        }
        let mut r = Res { buf: res, len: 0 };
        match self.run(t, code, cmd, &mut r) {
            Ok(()) => {}
            Err(e) => {
                r.len = 0;
                r.push(&[PID_ERR, e]);
            }
        }
        r.len
    }

    fn run<T: Target>(
        &mut self,
        t: &mut T,
        code: u8,
        cmd: &[u8],
        r: &mut Res<'_>,
    ) -> Result<(), u8> {
        let need = |n: usize| {
            if cmd.len() >= n {
                Ok(())
            } else {
                Err(ERR_CMD_SYNTAX)
            }
        };
        match code {
            CONNECT => {
                need(2)?;
                self.connected = true;
                self.mta = 0;
                self.mta_ext = 0;
                let dto = MAX_DTO.to_le_bytes();
                r.push(&[
                    PID_RES,
                    RESOURCE_CAL_PAG | RESOURCE_DAQ,
                    COMM_MODE_BASIC,
                    MAX_CTO as u8,
                    dto[0],
                    dto[1],
                    PROTOCOL_LAYER_VERSION,
                    TRANSPORT_LAYER_VERSION,
                ]);
            }
            DISCONNECT => {
                self.connected = false;
                self.daq = Daq::default();
                r.push(&[PID_RES]);
            }
            GET_STATUS => r.push(&[PID_RES, 0, 0, 0, 0, 0]),
            SYNCH => return Err(ERR_CMD_SYNCH),
            GET_COMM_MODE_INFO => r.push(&[PID_RES, 0, 0, 0, 0, 0, 0, 0x10]),
            GET_ID => {
                need(2)?;
                let id = t.id(byte(cmd, 1));
                let len = u32::try_from(id.len()).map_err(|_| ERR_OUT_OF_RANGE)?;
                if id.len().saturating_add(8) > MAX_CTO {
                    return Err(ERR_OUT_OF_RANGE);
                }
                let l = len.to_le_bytes();
                // Mode 1: the identification follows in this response.
                r.push(&[PID_RES, 1, 0, 0, l[0], l[1], l[2], l[3]]);
                r.push(id);
            }
            SET_MTA => {
                need(8)?;
                self.mta_ext = byte(cmd, 3);
                self.mta = u32_at(cmd, 4);
                r.push(&[PID_RES]);
            }
            UPLOAD => {
                need(2)?;
                let n = usize::from(byte(cmd, 1));
                self.upload(t, n, r)?;
            }
            SHORT_UPLOAD => {
                need(8)?;
                let n = usize::from(byte(cmd, 1));
                if n == 0 || n > MAX_CTO.saturating_sub(1) {
                    return Err(ERR_OUT_OF_RANGE);
                }
                self.mta_ext = byte(cmd, 3);
                self.mta = u32_at(cmd, 4);
                self.upload(t, n, r)?;
            }
            BUILD_CHECKSUM => {
                need(8)?;
                let block = u32_at(cmd, 4);
                if block == 0 || block > MAX_CHECKSUM_BLOCK {
                    return Err(ERR_OUT_OF_RANGE);
                }
                let crc = self.checksum(t, block)?;
                let c = crc.to_le_bytes();
                r.push(&[PID_RES, XCP_CRC_32, 0, 0, c[0], c[1], c[2], c[3]]);
            }
            DOWNLOAD => {
                need(2)?;
                let n = usize::from(byte(cmd, 1));
                if n == 0 || n > MAX_CTO.saturating_sub(2) {
                    return Err(ERR_OUT_OF_RANGE);
                }
                let data = cmd.get(2..n.saturating_add(2)).ok_or(ERR_CMD_SYNTAX)?;
                self.download(t, data)?;
                r.push(&[PID_RES]);
            }
            SHORT_DOWNLOAD => {
                need(8)?;
                let n = usize::from(byte(cmd, 1));
                if n == 0 || n > MAX_CTO.saturating_sub(8) {
                    return Err(ERR_OUT_OF_RANGE);
                }
                let data = cmd.get(8..n.saturating_add(8)).ok_or(ERR_CMD_SYNTAX)?;
                self.mta_ext = byte(cmd, 3);
                self.mta = u32_at(cmd, 4);
                self.download(t, data)?;
                r.push(&[PID_RES]);
            }
            SET_CAL_PAGE => {
                need(4)?;
                t.set_page(byte(cmd, 1), byte(cmd, 2), byte(cmd, 3))?;
                r.push(&[PID_RES]);
            }
            GET_CAL_PAGE => {
                need(3)?;
                let p = t.page(byte(cmd, 1), byte(cmd, 2))?;
                r.push(&[PID_RES, 0, 0, p]);
            }
            GET_PAG_PROCESSOR_INFO => r.push(&[PID_RES, t.segments(), 0]),
            GET_SEGMENT_INFO => {
                need(5)?;
                let seg = t.segment(byte(cmd, 2)).ok_or(ERR_SEGMENT_NOT_VALID)?;
                match byte(cmd, 1) {
                    0 => {
                        let v = match byte(cmd, 3) {
                            0 => seg.address,
                            1 => seg.length,
                            _ => return Err(ERR_OUT_OF_RANGE),
                        }
                        .to_le_bytes();
                        r.push(&[PID_RES, 0, 0, 0, v[0], v[1], v[2], v[3]]);
                    }
                    // Standard info: pages, address extension, mappings, no compression or
                    // encryption.
                    1 => r.push(&[PID_RES, seg.pages, 0, 0, 0, 0]),
                    2 => r.push(&[PID_RES, 0, 0, 0, 0, 0, 0, 0]),
                    _ => return Err(ERR_MODE_NOT_VALID),
                }
            }
            GET_PAGE_INFO => {
                need(4)?;
                let seg = byte(cmd, 2);
                if t.segment(seg).is_none() {
                    return Err(ERR_SEGMENT_NOT_VALID);
                }
                let props = t
                    .page_properties(seg, byte(cmd, 3))
                    .ok_or(ERR_PAGE_NOT_VALID)?;
                r.push(&[PID_RES, props, 0]);
            }
            COPY_CAL_PAGE => {
                need(5)?;
                t.copy_page((byte(cmd, 1), byte(cmd, 2)), (byte(cmd, 3), byte(cmd, 4)))?;
                r.push(&[PID_RES]);
            }
            GET_DAQ_CLOCK => {
                let c = self.clock_us.to_le_bytes();
                r.push(&[PID_RES, 0, 0, 0, c[0], c[1], c[2], c[3]]);
            }
            _ => {
                let events = self.events;
                match self.daq.command(cmd, events, &mut |b| r.push(b)) {
                    Some(result) => result?,
                    None => return Err(ERR_CMD_UNKNOWN),
                }
            }
        }
        Ok(())
    }

    fn upload<T: Target>(&mut self, t: &mut T, n: usize, r: &mut Res<'_>) -> Result<(), u8> {
        if n == 0 || n > MAX_CTO.saturating_sub(1) {
            return Err(ERR_OUT_OF_RANGE);
        }
        let mut data = [0u8; MAX_CTO];
        let dst = data.get_mut(..n).ok_or(ERR_OUT_OF_RANGE)?;
        t.read(self.mta, self.mta_ext, dst)
            .map_err(MemError::code)?;
        r.push(&[PID_RES]);
        r.push(dst);
        self.mta = self.mta.wrapping_add(n as u32);
        Ok(())
    }

    fn download<T: Target>(&mut self, t: &mut T, data: &[u8]) -> Result<(), u8> {
        t.write(self.mta, self.mta_ext, data)
            .map_err(MemError::code)?;
        self.mta = self.mta.wrapping_add(data.len() as u32);
        Ok(())
    }

    /// XCP_CRC_32 (the CRC-32 of zlib and Ethernet) of `block` bytes from the MTA, read in
    /// chunks; the MTA moves past the block.
    fn checksum<T: Target>(&mut self, t: &mut T, block: u32) -> Result<u32, u8> {
        let mut crc = 0xFFFF_FFFFu32;
        let mut done = 0u32;
        let mut chunk = [0u8; CHECKSUM_CHUNK];
        while done < block {
            let n = (block.saturating_sub(done)).min(CHECKSUM_CHUNK as u32) as usize;
            let dst = chunk.get_mut(..n).ok_or(ERR_OUT_OF_RANGE)?;
            t.read(self.mta.wrapping_add(done), self.mta_ext, dst)
                .map_err(MemError::code)?;
            for b in dst.iter() {
                crc ^= u32::from(*b);
                for _ in 0..8 {
                    let mask = 0u32.wrapping_sub(crc & 1);
                    crc = (crc >> 1) ^ (0xEDB8_8320 & mask);
                }
            }
            done = done.saturating_add(n as u32);
        }
        self.mta = self.mta.wrapping_add(block);
        Ok(!crc)
    }
}

#[cfg(test)]
#[allow(
    clippy::indexing_slicing,
    clippy::arithmetic_side_effects,
    clippy::unwrap_used
)]
mod tests {
    use super::*;

    /// Two pages of one 64-byte segment at 0x1000: page 0 the read-only reference, page 1 the
    /// working page; bytes above 100 are refused as out of range by the "checked" write.
    struct Mock {
        pages: [[u8; 64]; 2],
        ecu: u8,
        xcp: u8,
    }

    const BASE: u32 = 0x1000;
    const EVENTS: &[Event] = &[Event {
        name: "task",
        cycle_ms: 1,
    }];

    impl Mock {
        fn new() -> Mock {
            let mut reference = [0u8; 64];
            for (i, b) in reference.iter_mut().enumerate() {
                *b = i as u8;
            }
            Mock {
                pages: [reference, reference],
                ecu: 1,
                xcp: 1,
            }
        }
    }

    impl Target for Mock {
        fn read(&mut self, address: u32, _ext: u8, out: &mut [u8]) -> Result<(), MemError> {
            let at = address.checked_sub(BASE).ok_or(MemError::OutOfRange)? as usize;
            let page = &self.pages[usize::from(self.xcp)];
            let src = page.get(at..at + out.len()).ok_or(MemError::OutOfRange)?;
            out.copy_from_slice(src);
            Ok(())
        }
        fn write(&mut self, address: u32, _ext: u8, data: &[u8]) -> Result<(), MemError> {
            if self.xcp == 0 {
                return Err(MemError::WriteProtected);
            }
            if data.iter().any(|b| *b > 100) {
                return Err(MemError::OutOfRange);
            }
            let at = address.checked_sub(BASE).ok_or(MemError::OutOfRange)? as usize;
            let dst = self.pages[1]
                .get_mut(at..at + data.len())
                .ok_or(MemError::OutOfRange)?;
            dst.copy_from_slice(data);
            Ok(())
        }
        fn id(&self, kind: u8) -> &[u8] {
            if kind == ID_ASAM_MC2_FILENAME {
                b"TcuShiftCalibration"
            } else {
                b"tcu"
            }
        }
        fn segment(&self, n: u8) -> Option<Segment> {
            (n == 0).then_some(Segment {
                address: BASE,
                length: 64,
                pages: 2,
            })
        }
        fn segments(&self) -> u8 {
            1
        }
        fn page_properties(&self, segment: u8, page: u8) -> Option<u8> {
            match (segment, page) {
                (0, 0) => Some(0x0F),
                (0, 1) => Some(0x3F),
                _ => None,
            }
        }
        fn set_page(&mut self, mode: u8, segment: u8, page: u8) -> Result<(), u8> {
            if segment != 0 {
                return Err(ERR_SEGMENT_NOT_VALID);
            }
            if page > 1 {
                return Err(ERR_PAGE_NOT_VALID);
            }
            if mode & (CAL_PAGE_ECU | CAL_PAGE_XCP) == 0 {
                return Err(ERR_MODE_NOT_VALID);
            }
            if mode & CAL_PAGE_ECU != 0 {
                self.ecu = page;
            }
            if mode & CAL_PAGE_XCP != 0 {
                self.xcp = page;
            }
            Ok(())
        }
        fn page(&self, mode: u8, segment: u8) -> Result<u8, u8> {
            match (mode, segment) {
                (CAL_PAGE_ECU, 0) => Ok(self.ecu),
                (CAL_PAGE_XCP, 0) => Ok(self.xcp),
                (_, 0) => Err(ERR_MODE_NOT_VALID),
                _ => Err(ERR_SEGMENT_NOT_VALID),
            }
        }
        fn copy_page(&mut self, from: (u8, u8), to: (u8, u8)) -> Result<(), u8> {
            match (from, to) {
                ((0, f), (0, 1)) if f <= 1 => {
                    self.pages[1] = self.pages[usize::from(f)];
                    Ok(())
                }
                ((0, _), (0, 0)) => Err(ERR_WRITE_PROTECTED),
                _ => Err(ERR_SEGMENT_NOT_VALID),
            }
        }
    }

    fn ask(s: &mut Slave, t: &mut Mock, cmd: &[u8]) -> std::vec::Vec<u8> {
        let mut res = [0u8; MAX_CTO];
        let n = s.command(t, cmd, &mut res);
        res[..n].to_vec()
    }

    extern crate std;

    fn connected() -> (Slave, Mock) {
        let mut s = Slave::new(EVENTS);
        let mut t = Mock::new();
        assert_eq!(
            ask(&mut s, &mut t, &[CONNECT, 0]),
            [
                0xFF,
                RESOURCE_CAL_PAG | RESOURCE_DAQ,
                0x80,
                255,
                0x00,
                0x04,
                1,
                1
            ]
        );
        (s, t)
    }

    #[test]
    fn before_connect_nothing_is_answered_and_connect_announces_the_sizes() {
        let mut s = Slave::new(EVENTS);
        let mut t = Mock::new();
        assert!(ask(&mut s, &mut t, &[GET_STATUS]).is_empty());
        assert!(ask(&mut s, &mut t, &[UPLOAD, 4]).is_empty());
        let (mut s, mut t) = connected();
        assert_eq!(ask(&mut s, &mut t, &[GET_STATUS]), [0xFF, 0, 0, 0, 0, 0]);
        assert_eq!(ask(&mut s, &mut t, &[DISCONNECT]), [0xFF]);
        assert!(ask(&mut s, &mut t, &[GET_STATUS]).is_empty());
    }

    #[test]
    fn exactly_the_listed_optional_commands_are_known() {
        // The A2L's OPTIONAL_CMD list is `OPTIONAL_COMMANDS`: a tool that trusts it must find
        // each command answered, and every other code ERR_CMD_UNKNOWN.
        let mandatory = [CONNECT, DISCONNECT, GET_STATUS, SYNCH];
        for code in 0xC0..=0xFFu8 {
            if mandatory.contains(&code) {
                continue;
            }
            let (mut s, mut t) = connected();
            // A long enough packet of zeros: any command's fields are present.
            let mut cmd = [0u8; 8];
            cmd[0] = code;
            let r = ask(&mut s, &mut t, &cmd);
            let listed = OPTIONAL_COMMANDS.iter().any(|(c, _)| *c == code);
            let unknown = r == [PID_ERR, ERR_CMD_UNKNOWN];
            assert_eq!(listed, !unknown, "command 0x{code:02X}: answer {r:02X?}");
        }
    }

    #[test]
    fn terminating_the_session_tells_the_master_and_disconnects() {
        let (mut s, mut t) = connected();
        let mut out = [0u8; 16];
        let k = s.terminate_session(&mut out);
        assert_eq!(out[..k], [2, 0, 0, 0, PID_EV, EV_SESSION_TERMINATED]);
        assert!(!s.connected());
        assert!(ask(&mut s, &mut t, &[GET_STATUS]).is_empty());
        assert_eq!(s.terminate_session(&mut out), 0, "nobody left to tell");
    }

    #[test]
    fn get_id_answers_the_a2l_name_in_the_response() {
        let (mut s, mut t) = connected();
        let r = ask(&mut s, &mut t, &[GET_ID, ID_ASAM_MC2_FILENAME]);
        assert_eq!(r[..8], [0xFF, 1, 0, 0, 19, 0, 0, 0]);
        assert_eq!(&r[8..], b"TcuShiftCalibration");
    }

    #[test]
    fn upload_reads_from_the_mta_and_moves_it() {
        let (mut s, mut t) = connected();
        assert_eq!(
            ask(&mut s, &mut t, &[SET_MTA, 0, 0, 0, 0x04, 0x10, 0, 0]),
            [0xFF]
        );
        assert_eq!(ask(&mut s, &mut t, &[UPLOAD, 3]), [0xFF, 4, 5, 6]);
        assert_eq!(ask(&mut s, &mut t, &[UPLOAD, 2]), [0xFF, 7, 8]);
        assert_eq!(s.mta(), (0x1009, 0));
        assert_eq!(
            ask(&mut s, &mut t, &[SHORT_UPLOAD, 2, 0, 0, 0x3E, 0x10, 0, 0]),
            [0xFF, 62, 63]
        );
        // Past the segment's end, or outside it: out of range.
        assert_eq!(
            ask(&mut s, &mut t, &[SHORT_UPLOAD, 3, 0, 0, 0x3E, 0x10, 0, 0]),
            [0xFE, ERR_OUT_OF_RANGE]
        );
        assert_eq!(ask(&mut s, &mut t, &[UPLOAD, 0]), [0xFE, ERR_OUT_OF_RANGE]);
    }

    #[test]
    fn download_writes_the_working_page_and_a_refused_value_changes_nothing() {
        let (mut s, mut t) = connected();
        ask(&mut s, &mut t, &[SET_MTA, 0, 0, 0, 0x00, 0x10, 0, 0]);
        assert_eq!(ask(&mut s, &mut t, &[DOWNLOAD, 2, 50, 51]), [0xFF]);
        assert_eq!(&t.pages[1][..3], [50, 51, 2]);
        assert_eq!(
            ask(
                &mut s,
                &mut t,
                &[SHORT_DOWNLOAD, 2, 0, 0, 0x10, 0x10, 0, 0, 200, 1]
            ),
            [0xFE, ERR_OUT_OF_RANGE]
        );
        assert_eq!(t.pages[1][16..18], [16, 17]);
        // The reference page is read-only: switch XCP access to it and write.
        assert_eq!(
            ask(&mut s, &mut t, &[SET_CAL_PAGE, CAL_PAGE_XCP, 0, 0]),
            [0xFF]
        );
        assert_eq!(
            ask(
                &mut s,
                &mut t,
                &[SHORT_DOWNLOAD, 1, 0, 0, 0x00, 0x10, 0, 0, 9]
            ),
            [0xFE, ERR_WRITE_PROTECTED]
        );
        // A DOWNLOAD shorter than its count is a syntax error.
        assert_eq!(
            ask(&mut s, &mut t, &[DOWNLOAD, 4, 1]),
            [0xFE, ERR_CMD_SYNTAX]
        );
    }

    #[test]
    fn pages_switch_copy_and_report_as_a_calibration_tool_expects() {
        let (mut s, mut t) = connected();
        assert_eq!(ask(&mut s, &mut t, &[GET_PAG_PROCESSOR_INFO]), [0xFF, 1, 0]);
        assert_eq!(
            ask(&mut s, &mut t, &[GET_CAL_PAGE, CAL_PAGE_ECU, 0]),
            [0xFF, 0, 0, 1]
        );
        assert_eq!(
            ask(
                &mut s,
                &mut t,
                &[SET_CAL_PAGE, CAL_PAGE_ECU | CAL_PAGE_XCP, 0, 0]
            ),
            [0xFF]
        );
        assert_eq!(
            ask(&mut s, &mut t, &[GET_CAL_PAGE, CAL_PAGE_XCP, 0]),
            [0xFF, 0, 0, 0]
        );
        assert_eq!(
            ask(&mut s, &mut t, &[SET_CAL_PAGE, CAL_PAGE_XCP, 0, 7]),
            [0xFE, ERR_PAGE_NOT_VALID]
        );
        assert_eq!(
            ask(&mut s, &mut t, &[SET_CAL_PAGE, CAL_PAGE_XCP, 3, 0]),
            [0xFE, ERR_SEGMENT_NOT_VALID]
        );
        t.pages[1][0] = 99;
        assert_eq!(ask(&mut s, &mut t, &[COPY_CAL_PAGE, 0, 0, 0, 1]), [0xFF]);
        assert_eq!(t.pages[1][0], 0);
        assert_eq!(
            ask(&mut s, &mut t, &[COPY_CAL_PAGE, 0, 1, 0, 0]),
            [0xFE, ERR_WRITE_PROTECTED]
        );
        assert_eq!(
            ask(&mut s, &mut t, &[GET_PAGE_INFO, 0, 0, 1]),
            [0xFF, 0x3F, 0]
        );
        assert_eq!(
            ask(&mut s, &mut t, &[GET_SEGMENT_INFO, 0, 0, 1, 0]),
            [0xFF, 0, 0, 0, 64, 0, 0, 0]
        );
        assert_eq!(
            ask(&mut s, &mut t, &[GET_SEGMENT_INFO, 1, 0, 0, 0]),
            [0xFF, 2, 0, 0, 0, 0]
        );
    }

    #[test]
    fn build_checksum_is_the_crc_32_of_the_block() {
        let (mut s, mut t) = connected();
        ask(&mut s, &mut t, &[SET_MTA, 0, 0, 0, 0x00, 0x10, 0, 0]);
        let r = ask(&mut s, &mut t, &[BUILD_CHECKSUM, 0, 0, 0, 9, 0, 0, 0]);
        // CRC-32 of the bytes 0..9 ("\x00\x01…\x08"), as zlib computes it.
        assert_eq!(r[..4], [0xFF, XCP_CRC_32, 0, 0]);
        assert_eq!(u32::from_le_bytes([r[4], r[5], r[6], r[7]]), 0xBCE1_4302);
        assert_eq!(s.mta(), (0x1009, 0));
        assert_eq!(
            ask(&mut s, &mut t, &[BUILD_CHECKSUM, 0, 0, 0, 0, 0, 0x20, 0]),
            [0xFE, ERR_OUT_OF_RANGE]
        );
    }

    #[test]
    fn unknown_truncated_and_synch_commands_get_their_errors() {
        let (mut s, mut t) = connected();
        assert_eq!(ask(&mut s, &mut t, &[0x42]), [0xFE, ERR_CMD_UNKNOWN]);
        assert_eq!(
            ask(&mut s, &mut t, &[SET_MTA, 0, 0]),
            [0xFE, ERR_CMD_SYNTAX]
        );
        assert_eq!(ask(&mut s, &mut t, &[SYNCH]), [0xFE, ERR_CMD_SYNCH]);
        assert!(ask(&mut s, &mut t, &[]).is_empty());
    }

    #[test]
    fn a_datagram_of_several_commands_gets_their_answers_with_the_slaves_counter() {
        let mut s = Slave::new(EVENTS);
        let mut t = Mock::new();
        let mut d = [0u8; 64];
        let mut n = eth::encode(100, &[CONNECT, 0], &mut d);
        n += eth::encode(101, &[GET_STATUS], &mut d[n..]);
        n += eth::encode(7, &[0x42], &mut d[n..]);
        let mut out = [0u8; 128];
        let k = s.datagram(&mut t, &d[..n], &mut out);
        let answers: std::vec::Vec<_> = eth::messages(&out[..k]).collect();
        assert_eq!(answers.len(), 3);
        assert_eq!(answers[0], Ok((0, &[0xFF, 5, 0x80, 255, 0, 4, 1, 1][..])));
        assert_eq!(answers[1], Ok((1, &[0xFF, 0, 0, 0, 0, 0][..])));
        assert_eq!(answers[2], Ok((2, &[0xFE, ERR_CMD_UNKNOWN][..])));
        // Garbage after a valid message: the valid one is answered, the rest dropped.
        let k = s.datagram(&mut t, &[1, 0, 0, 0, GET_STATUS, 9, 9], &mut out);
        assert_eq!(eth::messages(&out[..k]).count(), 1);
    }

    #[test]
    fn a_daq_list_samples_its_entries_at_its_event_with_a_timestamp() {
        let (mut s, mut t) = connected();
        let ok = [0xFFu8];
        let cmds: [&[u8]; 9] = [
            &[FREE_DAQ],
            &[ALLOC_DAQ, 0, 1, 0],
            &[ALLOC_ODT, 0, 0, 0, 1],
            &[ALLOC_ODT_ENTRY, 0, 0, 0, 0, 2],
            &[SET_DAQ_PTR, 0, 0, 0, 0, 0],
            &[WRITE_DAQ, 0xFF, 2, 0, 0x04, 0x10, 0, 0],
            &[WRITE_DAQ, 0xFF, 1, 0, 0x20, 0x10, 0, 0],
            &[
                SET_DAQ_LIST_MODE,
                crate::daq::MODE_TIMESTAMP,
                0,
                0,
                0,
                0,
                1,
                0,
            ],
            &[START_STOP_DAQ_LIST, 2, 0, 0],
        ];
        for c in cmds {
            let r = ask(&mut s, &mut t, c);
            assert_eq!(r[0], ok[0], "{c:?}: {r:?}");
        }
        assert_eq!(ask(&mut s, &mut t, &[START_STOP_SYNCH, 1]), [0xFF]);
        assert!(s.daq_running());
        s.set_clock_us(1234);
        let mut out = [0u8; 64];
        let n = s.daq_event(&mut t, 0, &mut out);
        let dtos: std::vec::Vec<_> = eth::messages(&out[..n]).collect();
        assert_eq!(dtos.len(), 1);
        let (_, p) = dtos[0].unwrap();
        // PID 0, timestamp 1234 µs, bytes 4 and 5, byte 32.
        assert_eq!(p, [0, 0xD2, 0x04, 0, 0, 4, 5, 32]);
        // Another event: nothing. Stopped: nothing.
        assert_eq!(s.daq_event(&mut t, 1, &mut out), 0);
        assert_eq!(ask(&mut s, &mut t, &[START_STOP_SYNCH, 0]), [0xFF]);
        assert_eq!(s.daq_event(&mut t, 0, &mut out), 0);
        // Out of order and beyond the bounds.
        assert_eq!(
            ask(&mut s, &mut t, &[ALLOC_DAQ, 0, 1, 0]),
            [0xFE, ERR_SEQUENCE]
        );
        ask(&mut s, &mut t, &[FREE_DAQ]);
        assert_eq!(
            ask(&mut s, &mut t, &[ALLOC_ODT, 0, 0, 0, 1]),
            [0xFE, ERR_SEQUENCE]
        );
        assert_eq!(
            ask(&mut s, &mut t, &[ALLOC_DAQ, 0, 200, 0]),
            [0xFE, ERR_MEMORY_OVERFLOW]
        );
        let info = ask(&mut s, &mut t, &[GET_DAQ_PROCESSOR_INFO]);
        assert_eq!(info[..6], [0xFF, 0x13, 8, 0, 1, 0]);
    }

    mod props {
        use super::*;
        use proptest::prelude::*;

        proptest! {
            /// Any bytes as a datagram, connected or not: no panic, and every answer is a
            /// well-formed message holding a positive response or an error packet.
            #[test]
            fn any_datagram_gets_well_formed_answers(
                connect in any::<bool>(),
                bytes in proptest::collection::vec(any::<u8>(), 0..600),
            ) {
                let mut s = Slave::new(EVENTS);
                let mut t = Mock::new();
                if connect {
                    let mut res = [0u8; MAX_CTO];
                    s.command(&mut t, &[CONNECT, 0], &mut res);
                }
                let mut out = [0u8; 4096];
                let k = s.datagram(&mut t, &bytes, &mut out);
                for m in eth::messages(&out[..k]) {
                    let (_, p) = m.unwrap();
                    prop_assert!(p[0] == PID_RES || p[0] == PID_ERR);
                    prop_assert!(p.len() <= MAX_CTO);
                }
            }
        }
    }
}
